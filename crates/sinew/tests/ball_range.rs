//! A ball joint's limit on its total rotation angle (MJCF `type="ball" range="0 max"`): read from
//! the file (degrees or radians, `limited`), refused when `range[0]` is not 0, kept by every
//! solver, and `within_limits` / clamping against the angle of the quaternion computed here.

use proptest::prelude::*;
use sinew::io::mjcf::{MjcfOptions, load_mjcf, parse_mjcf};
use sinew::kinematics::{Workspace, forward_kinematics};
use sinew::math::{Quat, Real, Vec3};
use sinew::method::{Method, names, solve_by};
use sinew::model::{JointKind, JointLimit, Model, ModelBuilder};
use sinew::solver::{Problem, SolveOptions, Status};
use sinew::task::goal::{Goal, Target};
use std::f64::consts::PI;

/// A ball joint at the world origin whose body has a site one unit along +x.
fn doc(compiler: &str, joint: &str) -> String {
    format!(
        r#"<mujoco model="ballrange"><compiler {compiler}/><worldbody>
             <body name="upper">
               <joint name="shoulder" type="ball" {joint}/>
               <site name="tip" pos="1 0 0"/>
             </body>
           </worldbody></mujoco>"#
    )
}

fn limit_of(xml: &str) -> Result<JointLimit, sinew::io::mjcf::MjcfError> {
    let l = parse_mjcf(xml, &MjcfOptions::default())?;
    let m = &l.model;
    Ok(m.joint(m.joint_id("shoulder").unwrap())
        .unwrap()
        .limit
        .clone())
}

/// The rotation angle of the quaternion `w x y z` (any scale), `2 acos(|w| / |q|)`.
fn angle_from_wxyz(w: Real, x: Real, y: Real, z: Real) -> Real {
    let n = (w * w + x * x + y * y + z * z).sqrt();
    2.0 * (w.abs() / n).min(1.0).acos()
}

/// The rotation angle of the ball joint `shoulder` in `q` (sinew's layout `x y z w`).
fn shoulder_angle(m: &Model, q: &[Real]) -> Real {
    let i = m.joint(m.joint_id("shoulder").unwrap()).unwrap().q_index;
    angle_from_wxyz(q[i + 3], q[i], q[i + 1], q[i + 2])
}

#[test]
fn the_range_of_a_ball_joint_is_a_limit_on_its_rotation_angle() {
    // Degrees: MJCF's default angle unit.
    let l = limit_of(&doc("", r#"range="0 30""#)).unwrap();
    let JointLimit::RotationAngle { max } = l else {
        panic!("{l:?}");
    };
    assert!((max - 30f64.to_radians()).abs() < 1e-15, "{max}");
    // Radians when the compiler says so.
    let l = limit_of(&doc(r#"angle="radian""#, r#"range="0 0.5""#)).unwrap();
    assert_eq!(l, JointLimit::RotationAngle { max: 0.5 });
    // limited="false": no limit; limited="true" needs no autolimits.
    let l = limit_of(&doc("", r#"range="0 30" limited="false""#)).unwrap();
    assert_eq!(l, JointLimit::None);
    let l = limit_of(&doc(
        r#"autolimits="false" angle="radian""#,
        r#"range="0 1" limited="true""#,
    ))
    .unwrap();
    assert_eq!(l, JointLimit::RotationAngle { max: 1.0 });
    // A range with limited="auto" while autolimits is off is refused, as for hinges.
    let e = limit_of(&doc(r#"autolimits="false""#, r#"range="0 30""#)).unwrap_err();
    assert!(e.to_string().contains("autolimits"), "{e}");
    // No range: no limit.
    assert_eq!(limit_of(&doc("", "")).unwrap(), JointLimit::None);
    // range[0] must be 0 (MuJoCo's rule), and the largest angle not negative.
    let e = limit_of(&doc("", r#"range="10 30""#)).unwrap_err();
    let s = e.to_string();
    assert!(
        s.contains("shoulder") && s.contains("must start at 0"),
        "{s}"
    );
    let e = limit_of(&doc("", r#"range="0 -30" limited="true""#)).unwrap_err();
    assert!(e.to_string().contains("not ordered"), "{e}");
    // As in MuJoCo: with limited="auto" an empty or reversed range is no limit; "0 0" (MuJoCo's
    // default range) with limited="true" locks the joint.
    assert_eq!(
        limit_of(&doc("", r#"range="0 0""#)).unwrap(),
        JointLimit::None
    );
    assert_eq!(
        limit_of(&doc("", r#"range="0 -30""#)).unwrap(),
        JointLimit::None
    );
    assert_eq!(
        limit_of(&doc("", r#"range="0 0" limited="true""#)).unwrap(),
        JointLimit::RotationAngle { max: 0.0 }
    );
    // The file's limit is not reported as ignored.
    let l = parse_mjcf(&doc("", r#"range="0 30""#), &MjcfOptions::default()).unwrap();
    assert!(
        l.ignored.iter().all(|s| !s.contains("range")),
        "{:?}",
        l.ignored
    );
}

#[test]
fn the_feature_models_ball_joint_has_its_files_range() {
    // data/mjcf/features.xml: <compiler angle="degree">, wrist_ball range="0 60".
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/mjcf/features.xml");
    let l = load_mjcf(&path, &MjcfOptions::default()).unwrap();
    let m = &l.model;
    let j = m.joint(m.joint_id("wrist_ball").unwrap()).unwrap();
    assert!(matches!(j.kind, JointKind::Spherical));
    let JointLimit::RotationAngle { max } = j.limit else {
        panic!("{:?}", j.limit);
    };
    assert!((max - 60f64.to_radians()).abs() < 1e-15);
}

#[test]
fn a_bad_ball_range_in_a_file_is_an_error_naming_the_file_and_line() {
    let dir = std::env::temp_dir().join(format!("sinew-ball-range-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bad_ball.xml");
    std::fs::write(&path, doc("", r#"range="10 30""#)).unwrap();
    let e = load_mjcf(&path, &MjcfOptions::default()).unwrap_err();
    let s = e.to_string();
    assert!(s.contains("bad_ball.xml"), "{s}");
    assert!(s.contains("line 3"), "{s}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn every_solver_keeps_a_ball_joint_within_its_rotation_angle() {
    // The tip at (1, 0, 0) turned by 60° about z would reach the target; the joint may turn 30°.
    let l = parse_mjcf(&doc("", r#"range="0 30""#), &MjcfOptions::default()).unwrap();
    let m = &l.model;
    let tip = m.frame("tip").unwrap();
    let target = Vec3::new(60f64.to_radians().cos(), 60f64.to_radians().sin(), 0.0);
    let max = 30f64.to_radians();
    // Any rotation by at most 30° moves the tip (on the unit sphere) by at most 30° of arc, so
    // the target stays at least 2 sin(15°) away; the rotation by 30° about z gets there.
    let best = 2.0 * 15f64.to_radians().sin();
    let mut ws = Workspace::new(m);
    let mut ran = 0;
    for name in names() {
        let method = Method::from_name(name).unwrap();
        let p = Problem::new(
            m,
            m.frame("world").unwrap(),
            vec![Goal::new(tip, Target::Position(target))],
            SolveOptions {
                max_iterations: method.default_max_iterations(),
                ..SolveOptions::default()
            },
        )
        .unwrap();
        let mut q = m.neutral();
        // Two-bone needs two bones; a refusal is a typed error, not a pose.
        let Ok(r) = solve_by(method, m, &p, &mut ws, &mut q) else {
            continue;
        };
        ran += 1;
        let a = shoulder_angle(m, &q);
        assert!(a <= max + 1e-9, "{name}: {}°", a.to_degrees());
        assert!(m.within_limits(&q, 1e-9).unwrap(), "{name}");
        forward_kinematics(m, &q, &mut ws).unwrap();
        let d = (ws.frame_position(m, tip).unwrap() - target).norm();
        eprintln!(
            "{name}: {:?}, angle {:.9}°, {d:.9} from the target (best {best:.9})",
            r.report.status,
            a.to_degrees()
        );
        assert!(
            d >= best - 1e-9,
            "{name}: {d} is nearer than the limit allows"
        );
        // And each gets to the best pose the limit leaves, to the solve's position tolerance.
        assert!(
            d <= best + p.options.position_tolerance,
            "{name}: {d} from the target"
        );
        assert_ne!(r.report.status, Status::Converged, "{name}");
        assert!(
            r.report.position_error >= best - 1e-9,
            "{name}: {:?}",
            r.report
        );
    }
    assert!(ran >= 10, "only {ran} methods ran");
}

#[test]
fn a_chain_of_limited_ball_joints_stays_within_its_limits_with_every_solver() {
    // Five ball joints, each limited to a rotation angle in [20°, 60°], bones 0.3 long along +y
    // (the middle one tilted), toward random targets in and out of reach.
    let mut b = ModelBuilder::new("balls");
    b.frame("base", None, sinew::math::Iso3::identity());
    let mut parent: Option<String> = None;
    for i in 0..5 {
        let name = format!("b{i}");
        let place = if i == 0 {
            sinew::math::Iso3::identity()
        } else {
            sinew::math::Iso3::from_parts(
                nalgebra::Translation3::new(0.0, 0.3, 0.0),
                Quat::from_scaled_axis(Vec3::new(0.0, 0.0, if i == 2 { 0.4 } else { 0.0 })),
            )
        };
        let max = (20.0 + 10.0 * i as Real).to_radians();
        b.joint_with_limit(
            &name,
            parent.as_deref(),
            JointKind::Spherical,
            place,
            JointLimit::RotationAngle { max },
        );
        parent = Some(name);
    }
    b.frame(
        "tip",
        parent.as_deref(),
        sinew::math::Iso3::translation(0.0, 0.3, 0.0),
    );
    let m = b.finish().unwrap();
    let tip = m.frame("tip").unwrap();
    let mut ws = Workspace::new(&m);
    let mut rng = sinew::math::Rng::new(15);
    for name in names() {
        let method = Method::from_name(name).unwrap();
        for _ in 0..8 {
            let t = Vec3::new(
                rng.range(-1.2, 1.2),
                rng.range(-0.5, 1.6),
                rng.range(-1.2, 1.2),
            );
            let p = Problem::new(
                &m,
                m.frame("base").unwrap(),
                vec![Goal::new(tip, Target::Position(t))],
                SolveOptions::default(),
            )
            .unwrap();
            let mut q = m.neutral();
            if solve_by(method, &m, &p, &mut ws, &mut q).is_err() {
                continue;
            }
            assert!(q.iter().all(|x| x.is_finite()), "{name}");
            for j in m.joints() {
                let i = j.q_index;
                let JointLimit::RotationAngle { max } = j.limit else {
                    unreachable!()
                };
                let a = angle_from_wxyz(q[i + 3], q[i], q[i + 1], q[i + 2]);
                assert!(
                    a <= max + 1e-9,
                    "{name}: {} at {}° > {}°",
                    j.name,
                    a.to_degrees(),
                    max.to_degrees()
                );
            }
        }
    }
}

/// A random unit axis and an angle in [0, pi), and the quaternion of that rotation built here.
fn rotation() -> impl Strategy<Value = (Vec3, Real)> {
    (-1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64, 0.0..(PI - 1e-6))
        .prop_filter("a non-zero axis", |(x, y, z, _)| {
            x * x + y * y + z * z > 1e-4
        })
        .prop_map(|(x, y, z, a)| (Vec3::new(x, y, z).normalize(), a))
}

fn one_ball(max: Real) -> Model {
    let mut b = ModelBuilder::new("ball");
    b.joint_with_limit(
        "shoulder",
        None,
        JointKind::Spherical,
        sinew::math::Iso3::identity(),
        JointLimit::RotationAngle { max },
    );
    b.frame(
        "tip",
        Some("shoulder"),
        sinew::math::Iso3::translation(1.0, 0.0, 0.0),
    );
    b.finish().unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn within_limits_and_clamping_agree_with_the_angle_of_the_quaternion(
        (axis, a) in rotation(),
        max in 0.01..PI,
        negate in any::<bool>(),
    ) {
        let m = one_ball(max);
        // The quaternion of the rotation by `a` about `axis`, either sign (both are the same
        // rotation): w = cos(a/2), v = axis sin(a/2); sinew's layout is x y z w.
        let s = if negate { -1.0 } else { 1.0 };
        let (h_sin, h_cos) = (a / 2.0).sin_cos();
        let mut q = vec![
            s * axis.x * h_sin,
            s * axis.y * h_sin,
            s * axis.z * h_sin,
            s * h_cos,
        ];
        let angle = angle_from_wxyz(q[3], q[0], q[1], q[2]);
        prop_assert!((angle - a).abs() < 1e-7);
        if (a - max).abs() > 1e-9 {
            prop_assert_eq!(m.within_limits(&q, 0.0).unwrap(), a <= max);
        }
        let before = q.clone();
        m.clamp_to_limits(&mut q).unwrap();
        let c = angle_from_wxyz(q[3], q[0], q[1], q[2]);
        prop_assert!(c <= max + 1e-9, "clamped to {c} > {max}");
        prop_assert!(m.within_limits(&q, 1e-9).unwrap());
        if a <= max {
            // Within the limit: untouched, bit for bit.
            prop_assert_eq!(&q, &before);
        } else {
            // Shrunk to the limit about the same axis: the angle is max, the axis kept.
            prop_assert!((c - max).abs() < 1e-9, "{c} vs {max}");
            let r = Quat::new_normalize(nalgebra::Quaternion::new(q[3], q[0], q[1], q[2]));
            let v = if r.w < 0.0 { -r.imag() } else { r.imag() };
            prop_assert!(v.normalize().dot(&axis) > 1.0 - 1e-9);
        }
    }
}

/// MuJoCo 4.0.0's own reading of joint ranges (data/mjcf/ranges.mujoco.json, recorded by
/// bench/peers/mujoco_ranges.py): `jnt_limited` and `jnt_range` of every joint of the MJCF
/// models in data/mjcf and of small models with one ball, hinge or slide joint and a range in
/// several forms (degrees and radians, `limited` true, false and auto, autolimits off).
fn mujoco_ranges() -> serde_json::Value {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/mjcf/ranges.mujoco.json");
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// The limit MuJoCo's `limited`, `range` and `qpos0` stand for, in sinew's terms: a ball joint's
/// range[1] is its largest rotation angle; a hinge's or slide's range is shifted by its `ref`
/// (MuJoCo's `qpos0`).
fn limit_from_mujoco(joint: &serde_json::Value) -> JointLimit {
    if !joint["limited"].as_bool().unwrap() {
        return JointLimit::None;
    }
    let r: Vec<Real> = joint["range"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    match joint["type"].as_str().unwrap() {
        "ball" => JointLimit::RotationAngle { max: r[1] },
        _ => {
            let q0 = joint["qpos0"].as_f64().unwrap_or(0.0);
            JointLimit::Range {
                lower: r[0] - q0,
                upper: r[1] - q0,
            }
        }
    }
}

fn close(a: &JointLimit, b: &JointLimit) -> bool {
    match (a, b) {
        (JointLimit::None, JointLimit::None) => true,
        (JointLimit::RotationAngle { max: x }, JointLimit::RotationAngle { max: y }) => {
            (x - y).abs() <= 1e-12
        }
        (
            JointLimit::Range {
                lower: l0,
                upper: u0,
            },
            JointLimit::Range {
                lower: l1,
                upper: u1,
            },
        ) => (l0 - l1).abs() <= 1e-12 && (u0 - u1).abs() <= 1e-12,
        _ => false,
    }
}

#[test]
fn the_limits_of_the_data_models_are_mujocos() {
    let rec = mujoco_ranges();
    assert_eq!(rec["mujoco"], "4.0.0");
    let models = rec["models"].as_object().unwrap();
    assert_eq!(models.len(), 3);
    let mut balls = 0;
    for (file, joints) in models {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../data/mjcf")
            .join(file);
        let l = load_mjcf(&path, &MjcfOptions::default()).unwrap();
        let joints = joints.as_array().unwrap();
        assert_eq!(joints.len(), l.joints.len(), "{file}");
        for (mj, ours) in joints.iter().zip(&l.joints) {
            assert_eq!(mj["name"].as_str().unwrap(), ours.name, "{file}");
            if mj["type"] == "free" {
                continue;
            }
            balls += usize::from(mj["type"] == "ball");
            let want = limit_from_mujoco(mj);
            let got = &l.model.joint(ours.joint).unwrap().limit;
            assert!(
                close(got, &want),
                "{file} {}: {got:?} vs MuJoCo {want:?}",
                ours.name
            );
        }
    }
    assert!(balls >= 1);
}

#[test]
fn ranges_and_limited_are_read_as_mujoco_reads_them() {
    let rec = mujoco_ranges();
    let cases = rec["cases"].as_array().unwrap();
    assert!(cases.len() >= 150);
    let (mut refused, mut limited) = (0, 0);
    for case in cases {
        let xml = case["xml"].as_str().unwrap();
        let ours = parse_mjcf(xml, &MjcfOptions::default());
        match (case.get("error"), ours) {
            // MuJoCo refuses: so does sinew.
            (Some(_), Err(_)) => refused += 1,
            (Some(e), Ok(_)) => panic!("MuJoCo refuses ({e}), sinew reads: {xml}"),
            (None, Ok(l)) => {
                let j = l.model.joint(l.model.joint_id("j").unwrap()).unwrap();
                let mut mj = case.clone();
                mj["type"] = match j.kind {
                    JointKind::Spherical => "ball".into(),
                    _ => "hinge".into(),
                };
                let want = limit_from_mujoco(&mj);
                limited += usize::from(want != JointLimit::None);
                assert!(
                    close(&j.limit, &want),
                    "{:?} vs MuJoCo {want:?}: {xml}",
                    j.limit
                );
            }
            // The one stricter rule: a limited ball joint whose largest angle is negative, a
            // limit no rotation meets, which MuJoCo takes.
            (None, Err(e)) => {
                assert!(
                    xml.contains(r#"type="ball""#)
                        && xml.contains(r#"limited="true""#)
                        && case["range"][1].as_f64().unwrap() < 0.0,
                    "MuJoCo reads, sinew refuses ({e}): {xml}"
                );
            }
        }
    }
    assert!(
        refused >= 20 && limited >= 40,
        "{refused} refused, {limited} limited"
    );
}
