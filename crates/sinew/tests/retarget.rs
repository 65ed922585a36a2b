//! Retargeting onto the G1 and onto the GAMES-105 character, checked against what the code under
//! test does not compute: the robot's link positions by a plain product of the URDF's per-joint
//! transforms (read here with urdf-rs), its limits and velocity limits as the file gives them,
//! foot slide and ground clearance of the URDF's own foot collision spheres.

use nalgebra::{Matrix3, Rotation3, Unit, UnitQuaternion, Vector3};
use sinew::humanoid::HumanoidMap;
use sinew::io::bvh::{Bvh, BvhOptions, load_bvh};
use sinew::retarget::{
    RetargetError, RetargetOptions, Retargeted, Source, Target, output, retarget,
};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").join(p)
}

fn g1_text() -> &'static str {
    sinew::io::builtin::builtin("g1").unwrap().text
}

fn g1() -> Target {
    Target::from_urdf(g1_text(), None).unwrap()
}

fn clip(name: &str) -> Bvh {
    load_bvh(&repo(&format!("data/bvh/{name}")), &BvhOptions::default()).unwrap()
}

/// Every clip of data/bvh (not the edge cases).
fn clips() -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(repo("data/bvh"))
        .unwrap()
        .filter_map(|e| {
            let p = e.unwrap().path();
            (p.extension().is_some_and(|x| x == "bvh"))
                .then(|| p.file_name().unwrap().to_string_lossy().into_owned())
        })
        .collect();
    v.sort();
    assert!(v.len() >= 7, "{v:?}");
    v
}

fn run(bvh: &Bvh, target: &Target, opts: &RetargetOptions) -> Retargeted {
    let map = HumanoidMap::detect(&bvh.model).unwrap();
    retarget(
        Source {
            model: &bvh.model,
            clip: &bvh.clip,
            map: &map,
        },
        target,
        opts,
    )
    .unwrap()
}

/// The URDF's joints as the file gives them, and forward kinematics as a plain product of
/// per-joint transforms from the root link.
struct UrdfFk {
    robot: urdf_rs::Robot,
}

fn rpy(r: &[f64; 3]) -> Matrix3<f64> {
    (Rotation3::from_axis_angle(&Vector3::z_axis(), r[2])
        * Rotation3::from_axis_angle(&Vector3::y_axis(), r[1])
        * Rotation3::from_axis_angle(&Vector3::x_axis(), r[0]))
    .into_inner()
}

impl UrdfFk {
    fn new(text: &str) -> UrdfFk {
        UrdfFk {
            robot: urdf_rs::read_from_string(text).unwrap(),
        }
    }
    /// World (rotation, position) of every link for a root pose and joint values by name.
    fn links(
        &self,
        root_p: Vector3<f64>,
        root_r: Matrix3<f64>,
        q: &HashMap<String, f64>,
    ) -> HashMap<String, (Matrix3<f64>, Vector3<f64>)> {
        let mut out = HashMap::new();
        out.insert("pelvis".to_string(), (root_r, root_p));
        let mut changed = true;
        while changed {
            changed = false;
            for j in &self.robot.joints {
                if out.contains_key(&j.child.link) {
                    continue;
                }
                let Some(&(r, p)) = out.get(&j.parent.link) else {
                    continue;
                };
                let o = &j.origin;
                let (ro, po) = (rpy(&o.rpy), Vector3::new(o.xyz[0], o.xyz[1], o.xyz[2]));
                let mut rj = Matrix3::identity();
                if let urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous = j.joint_type
                {
                    let a = Unit::new_normalize(Vector3::new(
                        j.axis.xyz[0],
                        j.axis.xyz[1],
                        j.axis.xyz[2],
                    ));
                    rj = Rotation3::from_axis_angle(&a, q[&j.name]).into_inner();
                }
                out.insert(j.child.link.clone(), (r * ro * rj, p + r * po));
                changed = true;
            }
        }
        out
    }
    fn joint(&self, name: &str) -> &urdf_rs::Joint {
        self.robot.joints.iter().find(|j| j.name == name).unwrap()
    }
    /// The foot link's collision spheres (centre, radius).
    fn spheres(&self, link: &str) -> Vec<(Vector3<f64>, f64)> {
        let l = self.robot.links.iter().find(|l| l.name == link).unwrap();
        l.collision
            .iter()
            .filter_map(|c| match c.geometry {
                urdf_rs::Geometry::Sphere { radius } => Some((
                    Vector3::new(c.origin.xyz[0], c.origin.xyz[1], c.origin.xyz[2]),
                    radius,
                )),
                _ => None,
            })
            .collect()
    }
}

/// One CSV row read back: the root position and rotation, and the joint values by name.
type CsvRow = (Vector3<f64>, Matrix3<f64>, HashMap<String, f64>);

/// The CSV written for `frames`, parsed back: per frame the root pose and joint values by name.
fn parse_csv(target: &Target, frames: &[Vec<f64>]) -> Vec<CsvRow> {
    let mut buf = Vec::new();
    output::write_csv(target, frames, true, &mut buf).unwrap();
    let text = String::from_utf8(buf).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(
        &header[..7],
        &[
            "root_x", "root_y", "root_z", "root_qx", "root_qy", "root_qz", "root_qw"
        ]
    );
    let rows: Vec<_> = lines
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            assert_eq!(v.len(), header.len());
            let p = Vector3::new(v[0], v[1], v[2]);
            let r =
                UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(v[6], v[3], v[4], v[5]))
                    .to_rotation_matrix()
                    .into_inner();
            let q = header[7..]
                .iter()
                .zip(&v[7..])
                .map(|(n, x)| (n.to_string(), *x))
                .collect();
            (p, r, q)
        })
        .collect();
    assert_eq!(rows.len(), frames.len());
    rows
}

/// Limits, velocity limits (the URDF's own numbers), planted feet that do not slide and soles
/// never below the ground, all by the independent forward kinematics.
fn check_robot(name: &str, target: &Target, r: &Retargeted, ground: f64) {
    let fk = UrdfFk::new(g1_text());
    let rows = parse_csv(target, &r.frames);
    let dt = 1.0 / r.fps;
    let feet = ["left_ankle_roll_link", "right_ankle_roll_link"];
    let spheres = feet.map(|f| fk.spheres(f));
    assert!(spheres.iter().all(|s| s.len() == 4));
    let mut last: [Option<Vector3<f64>>; 2] = [None, None];
    let mut worst_slide = 0.0f64;
    let mut lowest = f64::INFINITY;
    for (f, (p, rot, q)) in rows.iter().enumerate() {
        assert!(p.iter().all(|x| x.is_finite()), "{name} frame {f}");
        for (jn, v) in q {
            let j = fk.joint(jn);
            let tol = 1e-9;
            assert!(
                *v >= j.limit.lower - tol && *v <= j.limit.upper + tol,
                "{name} frame {f}: {jn} = {v} outside [{}, {}]",
                j.limit.lower,
                j.limit.upper
            );
            if f > 0 {
                let step = (v - rows[f - 1].2[jn]).abs();
                assert!(
                    step <= j.limit.velocity * dt * (1.0 + 1e-9) + 1e-12,
                    "{name} frame {f}: {jn} moves {step} rad in {dt} s, faster than {} rad/s",
                    j.limit.velocity
                );
            }
        }
        let links = fk.links(*p, *rot, q);
        for s in 0..2 {
            let (lr, lp) = links[feet[s]];
            for (c, rad) in &spheres[s] {
                lowest = lowest.min((lp + lr * c).z - rad - ground);
            }
            if r.planted[s][f] {
                if let Some(p0) = last[s] {
                    let d = lp - p0;
                    worst_slide = worst_slide.max((d.x * d.x + d.y * d.y).sqrt());
                }
                last[s] = Some(lp);
            } else {
                last[s] = None;
            }
        }
    }
    println!(
        "{name}: {} frames, slide max {:.3} mm/frame, lowest sole {:.4} mm, report {:?}",
        rows.len(),
        worst_slide * 1e3,
        lowest * 1e3,
        r.report
    );
    // Planted feet: below 1 mm per contact frame. Soles: never below the ground (1 µm for
    // rounding).
    assert!(
        worst_slide < 1e-3,
        "{name}: a planted foot slides {worst_slide} m in a frame"
    );
    assert!(
        lowest >= -1e-6,
        "{name}: a sole goes {lowest} m below the ground"
    );
    // Self-collision: no capsule pair closer than zero.
    let d = r.report.min_capsule_distance.expect("the G1 has capsules");
    assert!(d >= 0.0, "{name}: capsules {d} m apart");
    assert_eq!(r.report.limit_violations, 0, "{name}");
    assert_eq!(r.report.velocity_violations, 0, "{name}");
}

#[test]
fn g1_link_positions_are_those_of_an_independent_forward_kinematics() {
    let target = g1();
    let r = run(
        &clip("games105_walk60.bvh"),
        &target,
        &RetargetOptions::default(),
    );
    let fk = UrdfFk::new(g1_text());
    let rows = parse_csv(&target, &r.frames);
    let (names, pos) = output::body_positions(&target, &r.frames).unwrap();
    assert!(names.iter().any(|n| n == "left_ankle_roll_link"));
    let mut worst = 0.0f64;
    for (f, (p, rot, q)) in rows.iter().enumerate() {
        let links = fk.links(*p, *rot, q);
        for (k, n) in names.iter().enumerate() {
            let (_, lp) = links[n];
            let d = (lp - Vector3::from(pos[f][k])).norm();
            worst = worst.max(d);
        }
    }
    // The CSV prints shortest round-trip decimals: only rounding separates the two.
    assert!(worst < 1e-9, "largest link position difference {worst} m");
    // Planted frames exist on a walk, and the pelvis leaves its start.
    assert!(
        r.planted
            .iter()
            .all(|p| p.iter().filter(|&&x| x).count() > 20)
    );
    assert!((rows.last().unwrap().0 - rows[0].0).norm() > 0.5);
}

#[test]
fn every_clip_onto_g1_keeps_limits_feet_and_ground() {
    let target = g1();
    for name in clips() {
        let r = run(&clip(&name), &target, &RetargetOptions::default());
        check_robot(&name, &target, &r, 0.0);
    }
}

#[test]
fn a_raised_ground_and_a_lower_frame_rate_are_kept() {
    let target = g1();
    let opts = RetargetOptions {
        ground: 0.25,
        fps: Some(30.0),
        ..RetargetOptions::default()
    };
    let bvh = clip("games105_walk_and_turn_right.bvh");
    let r = run(&bvh, &target, &opts);
    assert_eq!(r.fps, 30.0);
    let duration = bvh.clip.frame_time * (bvh.clip.len() - 1) as f64;
    assert_eq!(
        r.frames.len(),
        (duration * 30.0 + 1e-9).floor() as usize + 1
    );
    check_robot(
        "walk_and_turn_right at 30 fps on a 0.25 m ground",
        &target,
        &r,
        0.25,
    );
}

#[test]
fn every_clip_onto_the_games105_character() {
    let hum = sinew::io::bvh::from_text(
        sinew::io::builtin::humanoid_bvh(),
        "humanoid",
        &BvhOptions::default(),
    )
    .unwrap();
    let target = Target::character(hum.clone(), None).unwrap();
    let up = target.up;
    for name in clips() {
        let r = run(&clip(&name), &target, &RetargetOptions::default());
        assert!(r.frames.iter().flatten().all(|x| x.is_finite()), "{name}");
        // Written in the character's own layout and read back frame for frame.
        let mut buf = Vec::new();
        output::write_bvh(&target, &r.frames, r.fps, &mut buf).unwrap();
        let back = sinew::io::bvh::from_text(
            std::str::from_utf8(&buf).unwrap(),
            "back",
            &BvhOptions::default(),
        )
        .unwrap();
        assert_eq!(back.clip.len(), r.frames.len(), "{name}");
        assert_eq!(back.header.num_channels(), hum.header.num_channels());
        // The feet's joints and End Sites (the character's own frames) never go below the
        // ground, and planted ankles do not slide (1 mm per frame, in the character's units).
        let m = &back.model;
        let map = HumanoidMap::detect(m).unwrap();
        let mut ws = sinew::kinematics::Workspace::new(m);
        let unit = map.length_unit().unwrap_or(1.0);
        let mut lowest = f64::INFINITY;
        let mut worst = 0.0f64;
        let mut last = [None, None];
        for (f, q) in back.clip.frames.iter().enumerate() {
            sinew::kinematics::forward_kinematics(m, q, &mut ws).unwrap();
            for (s, side) in sinew::humanoid::Side::BOTH.into_iter().enumerate() {
                let foot = map.get(sinew::humanoid::Role::Foot(side)).unwrap();
                let end = m.subtree_end(foot).unwrap();
                for (i, fr) in m.frames().iter().enumerate() {
                    if fr.joint.is_some_and(|j| j.0 >= foot.0 && j.0 < end) {
                        let p = ws.frame_position(m, sinew::model::FrameId(i)).unwrap();
                        lowest = lowest.min(p.dot(&up));
                    }
                }
                let a = ws.joint_pose(foot).unwrap().translation.vector;
                if r.planted[s][f] {
                    if let Some(p0) = last[s] {
                        let d: nalgebra::Vector3<f64> = a - p0;
                        let h = d - up * up.dot(&d);
                        worst = worst.max(h.norm() * unit);
                    }
                    last[s] = Some(a);
                } else {
                    last[s] = None;
                }
            }
        }
        println!(
            "{name} -> humanoid: lowest {lowest}, slide {worst} m, {:?}",
            r.report
        );
        // BVH text keeps 6 decimals: 1e-5 of the character's units for rounding.
        assert!(
            lowest >= -1e-5,
            "{name}: a foot point {lowest} below the ground"
        );
        assert!(
            worst < 1e-3,
            "{name}: a planted foot slides {worst} m in a frame"
        );
    }
}

#[test]
fn bad_targets_and_options_are_refused_naming_what_is_wrong() {
    // A robot arm has no legs.
    let panda = sinew::io::builtin::builtin("panda").unwrap().text;
    match Target::from_urdf(panda, None) {
        Err(RetargetError::MissingBodies { missing, .. }) => {
            for k in [
                "left_hip",
                "right_knee",
                "left_ankle",
                "right_shoulder",
                "left_wrist",
            ] {
                assert!(missing.iter().any(|m| m == k), "{missing:?}");
            }
        }
        other => panic!("{other:?}"),
    }
    // A fixed-root robot.
    let fixed = sinew::io::urdf::parse_urdf(g1_text(), &Default::default())
        .unwrap()
        .model;
    let e = Target::robot(&fixed, None, None).unwrap_err();
    assert!(matches!(e, RetargetError::NoFloatingBase(_)));
    assert!(e.to_string().contains("floating base"), "{e}");
    // A mapping file: an unknown key body, an unknown frame.
    let e = Target::from_urdf(g1_text(), Some(r#"{"left_foot": "pelvis"}"#)).unwrap_err();
    assert!(
        e.to_string().contains("unknown key body 'left_foot'"),
        "{e}"
    );
    let e = Target::from_urdf(g1_text(), Some(r#"{"left_ankle": "no_such_link"}"#)).unwrap_err();
    assert!(e.to_string().contains("no_such_link"), "{e}");
    // A mapping file that changes a key body is used.
    let t = Target::from_urdf(g1_text(), Some(r#"{"left_wrist": "left_wrist_yaw_link"}"#)).unwrap();
    assert_eq!(
        t.model
            .frame_info(
                t.map
                    .get(sinew::retarget::KeyBody::Wrist(sinew::humanoid::Side::Left))
                    .unwrap()
            )
            .unwrap()
            .name,
        "left_wrist_yaw_link"
    );
    // A frame rate of 0, a negative scale.
    for (opts, name) in [
        (
            RetargetOptions {
                fps: Some(0.0),
                ..Default::default()
            },
            "fps",
        ),
        (
            RetargetOptions {
                scale: Some(-1.0),
                ..Default::default()
            },
            "scale",
        ),
    ] {
        match opts.validate() {
            Err(RetargetError::BadOption { name: n, .. }) => assert_eq!(n, name),
            other => panic!("{other:?}"),
        }
    }
}

#[test]
fn urdf_floating_joints_load_as_free_joints_and_a_free_root_can_be_added() {
    let xml = r#"<robot name="hopper">
      <link name="world"/> <link name="body"/> <link name="leg"/>
      <joint name="float" type="floating"><parent link="world"/><child link="body"/>
        <origin xyz="0 0 1"/></joint>
      <joint name="hip" type="revolute"><parent link="body"/><child link="leg"/>
        <axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="2"/></joint>
    </robot>"#;
    let m = sinew::io::urdf::parse_urdf(xml, &Default::default())
        .unwrap()
        .model;
    assert_eq!(
        m.joint(m.joint_id("float").unwrap()).unwrap().kind,
        sinew::model::JointKind::Free
    );
    assert_eq!((m.nq(), m.nv()), (8, 7));
    assert!(m.has_floating_base());
    // The option leaves a floating file as it is, and adds a free root to a fixed one.
    let opts = sinew::io::urdf::UrdfOptions {
        floating_base: true,
        ..Default::default()
    };
    let same = sinew::io::urdf::parse_urdf(xml, &opts).unwrap().model;
    assert_eq!(same.nq(), 8);
    let g = sinew::io::urdf::parse_urdf(g1_text(), &opts).unwrap().model;
    let fixed = sinew::io::urdf::parse_urdf(g1_text(), &Default::default())
        .unwrap()
        .model;
    assert!(g.has_floating_base() && !fixed.has_floating_base());
    assert_eq!(g.nq(), fixed.nq() + 7);
    assert_eq!(g.joints()[0].name, sinew::model::FLOATING_BASE_JOINT);
    // The velocity limits are kept.
    let v = |m: &sinew::model::Model| {
        m.joint(m.joint_id("left_knee_joint").unwrap())
            .unwrap()
            .velocity_limit
    };
    assert_eq!(v(&g), Some(20.0));
    assert_eq!(v(&g), v(&fixed));
    // A model that floats already is refused.
    assert!(g.with_floating_base().is_err());
}
