//! Hard self-collision constraints of the retarget: a hand driven into the G1's chest (the
//! wrist's target placed inside the torso for a stretch of the walk clip) stays outside it.
//! Checked independently of the code under test: the link poses by a plain product of the
//! URDF's per-joint transforms (urdf-rs), the capsule distances by a segment-segment distance
//! written here (the minimum of a convex quadratic over the unit square: its interior critical
//! point or the clamped minimum along one of the four edges), the limits and velocity limits
//! from the URDF's own numbers.

use nalgebra::{Matrix3, Rotation3, Unit, UnitQuaternion, Vector3};
use sinew::humanoid::HumanoidMap;
use sinew::io::bvh::{BvhOptions, load_bvh};
use sinew::retarget::mapping::{BodyMap, KeyBody};
use sinew::retarget::plan::Plan;
use sinew::retarget::solve::FrameSolver;
use sinew::retarget::{RetargetOptions, Target};
use std::collections::HashMap;
use std::path::Path;

type V3 = Vector3<f64>;

fn rpy(r: &[f64; 3]) -> Matrix3<f64> {
    (Rotation3::from_axis_angle(&Vector3::z_axis(), r[2])
        * Rotation3::from_axis_angle(&Vector3::y_axis(), r[1])
        * Rotation3::from_axis_angle(&Vector3::x_axis(), r[0]))
    .into_inner()
}

/// World (rotation, position) of every link of the URDF for a root pose and joint values.
fn links(
    robot: &urdf_rs::Robot,
    root: (Matrix3<f64>, V3),
    q: &HashMap<String, f64>,
) -> HashMap<String, (Matrix3<f64>, V3)> {
    let mut out = HashMap::new();
    out.insert("pelvis".to_string(), root);
    let mut changed = true;
    while changed {
        changed = false;
        for j in &robot.joints {
            if out.contains_key(&j.child.link) {
                continue;
            }
            let Some(&(r, p)) = out.get(&j.parent.link) else {
                continue;
            };
            let o = &j.origin;
            let (ro, po) = (rpy(&o.rpy), V3::new(o.xyz[0], o.xyz[1], o.xyz[2]));
            let mut rj = Matrix3::identity();
            if let urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous = j.joint_type {
                let a = Unit::new_normalize(V3::new(j.axis.xyz[0], j.axis.xyz[1], j.axis.xyz[2]));
                rj = Rotation3::from_axis_angle(&a, q[&j.name]).into_inner();
            }
            out.insert(j.child.link.clone(), (r * ro * rj, p + r * po));
            changed = true;
        }
    }
    out
}

/// Distance between segments [p0, p1] and [q0, q1]: the minimum of |p(s) - q(t)|^2 over the
/// unit square, at the interior stationary point when there is one, else on an edge (each edge
/// a one-dimensional convex quadratic, minimised by clamping its stationary point).
fn segment_distance(p0: V3, p1: V3, q0: V3, q1: V3) -> f64 {
    let (u, v, w) = (p1 - p0, q1 - q0, p0 - q0);
    let at = |s: f64, t: f64| (p0 + u * s - q0 - v * t).norm();
    let mut best = f64::INFINITY;
    // Interior: grad = 0: [u.u, -u.v; -u.v, v.v] [s t] = [-u.w, v.w].
    let (a, b, c, d, e) = (u.dot(&u), u.dot(&v), v.dot(&v), u.dot(&w), v.dot(&w));
    let det = a * c - b * b;
    if det > 1e-14 * (a * c).max(1e-300) {
        let s = (b * e - c * d) / det;
        let t = (a * e - b * d) / det;
        if (0.0..=1.0).contains(&s) && (0.0..=1.0).contains(&t) {
            best = best.min(at(s, t));
        }
    }
    let clamp01 = |x: f64| {
        if x.is_finite() {
            x.clamp(0.0, 1.0)
        } else {
            0.0
        }
    };
    for s in [0.0, 1.0] {
        // t minimising |w + u s - v t|: t = v.(w + u s) / v.v.
        let t = if c > 0.0 {
            clamp01(v.dot(&(w + u * s)) / c)
        } else {
            0.0
        };
        best = best.min(at(s, t));
    }
    for t in [0.0, 1.0] {
        let s = if a > 0.0 {
            clamp01(-u.dot(&(w - v * t)) / a)
        } else {
            0.0
        };
        best = best.min(at(s, t));
    }
    best
}

#[test]
fn segment_distance_meets_closed_forms() {
    let o = V3::zeros();
    // Crossing perpendicular segments 1 apart; parallel ones; end to end; a point.
    let d = segment_distance(
        V3::new(-1.0, 0.0, 0.0),
        V3::new(1.0, 0.0, 0.0),
        V3::new(0.0, -1.0, 1.0),
        V3::new(0.0, 1.0, 1.0),
    );
    assert!((d - 1.0).abs() < 1e-12);
    let d = segment_distance(o, V3::x(), V3::new(0.5, 2.0, 0.0), V3::new(3.0, 2.0, 0.0));
    assert!((d - 2.0).abs() < 1e-12);
    let d = segment_distance(o, V3::x(), V3::new(2.0, 0.0, 0.0), V3::new(3.0, 0.0, 0.0));
    assert!((d - 1.0).abs() < 1e-12);
    let d = segment_distance(o, o, V3::new(0.0, 3.0, 4.0), V3::new(0.0, 3.0, 4.0));
    assert!((d - 5.0).abs() < 1e-12);
}

struct Outcome {
    /// Smallest capsule distance per frame [m].
    min_distance: Vec<f64>,
}

/// Retargets the first 150 frames of the GAMES-105 walk onto the G1 with the left wrist's
/// target moved into the chest (frames 30 to 110: there, 0.2 m above and 3 cm in front of the
/// pelvis target, in its frame) and the left elbow's 5 cm above it, and checks the limits on every frame.
/// How the retarget keeps the capsules apart.
#[derive(Clone, Copy, PartialEq)]
enum Mode {
    /// Hard constraints and the penalty rows (the default).
    Hard,
    /// Nothing: the target without capsules (the check still uses them).
    Off,
}

fn hand_through_chest(mode: Mode) -> Outcome {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let bvh = load_bvh(
        &root.join("data/bvh/games105_walk60.bvh"),
        &BvhOptions::default(),
    )
    .unwrap();
    let mut clip = bvh.clip.clone();
    clip.frames.truncate(150);
    let hm = HumanoidMap::detect(&bvh.model).unwrap();
    let urdf = sinew::io::builtin::builtin("g1").unwrap().text;
    let target = Target::from_urdf(urdf, None).unwrap();
    let set = target.capsules.clone().unwrap();
    let mut target = target;
    if mode == Mode::Off {
        target.capsules = None;
    }
    let opts = RetargetOptions {
        hard_self_collision: mode == Mode::Hard,
        ..RetargetOptions::default()
    };
    let src = BodyMap::from_humanoid(&bvh.model, &hm).unwrap();
    let mut plan = Plan::new(&bvh.model, &hm, &src, &clip, &target, &opts).unwrap();
    for (k, pos) in plan.secondary.iter_mut() {
        let lift = match k {
            KeyBody::Wrist(sinew::humanoid::Side::Left) => 0.2,
            KeyBody::Elbow(sinew::humanoid::Side::Left) => 0.25,
            _ => continue,
        };
        for f in 30..110 {
            let x = plan.pelvis[f];
            pos[f] = x
                .transform_point(&nalgebra::Point3::new(0.03, 0.0, lift))
                .coords;
        }
    }
    let fps = 1.0 / clip.frame_time;
    let mut solver = FrameSolver::new(&target, &plan, &opts, fps).unwrap();
    let frames = solver.run(&plan).unwrap();

    // Independent check: URDF forward kinematics of each frame.
    let robot = urdf_rs::read_from_string(urdf).unwrap();
    let m = &target.model;
    let joints = target.dof_joints();
    let root_j = &m.joints()[target.root_joint().unwrap()];
    let dt = 1.0 / fps;
    let mut out = Outcome {
        min_distance: Vec::new(),
    };
    let mut last: Option<HashMap<String, f64>> = None;
    for (f, q) in frames.iter().enumerate() {
        let i = root_j.q_index;
        let p = V3::new(q[i], q[i + 1], q[i + 2]);
        let r = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            q[i + 6],
            q[i + 3],
            q[i + 4],
            q[i + 5],
        ))
        .to_rotation_matrix()
        .into_inner();
        let values: HashMap<String, f64> = joints
            .iter()
            .map(|&j| (m.joints()[j].name.clone(), q[m.joints()[j].q_index]))
            .collect();
        for (name, v) in &values {
            let j = robot.joints.iter().find(|j| &j.name == name).unwrap();
            assert!(
                *v >= j.limit.lower - 1e-9 && *v <= j.limit.upper + 1e-9,
                "frame {f}: {name} = {v} outside its limits"
            );
            if let Some(prev) = &last {
                let step = (v - prev[name]).abs();
                assert!(
                    step <= j.limit.velocity * dt * (1.0 + 1e-9) + 1e-12,
                    "frame {f}: {name} faster than {} rad/s",
                    j.limit.velocity
                );
            }
        }
        let poses = links(&robot, (r, p), &values);
        let world = |c: &sinew::collision::Capsule| {
            let (rot, pos) = poses[&m.frame_info(c.frame).unwrap().name];
            (pos + rot * c.a, pos + rot * c.b)
        };
        let mut best = f64::INFINITY;
        for &(a, b) in &set.pairs {
            let (ca, cb) = (&set.capsules[a], &set.capsules[b]);
            let ((a0, a1), (b0, b1)) = (world(ca), world(cb));
            best = best.min(segment_distance(a0, a1, b0, b1) - ca.radius - cb.radius);
        }
        out.min_distance.push(best);
        last = Some(values);
    }
    out
}

#[test]
fn a_hand_driven_into_the_chest_stays_outside_with_hard_constraints() {
    let hard = hand_through_chest(Mode::Hard);
    for (f, d) in hard.min_distance.iter().enumerate() {
        assert!(*d >= -1e-9, "frame {f}: capsules {d} m deep");
    }
    // The hand was held at the chest: some pair came within the penalty rows' margin (0.01 leg
    // lengths, under 1 cm on the G1).
    let closest = hard
        .min_distance
        .iter()
        .cloned()
        .fold(f64::INFINITY, f64::min);
    assert!(
        closest < 0.01,
        "the hand never came near the chest: {closest} m"
    );
}

#[test]
fn without_self_collision_handling_the_hand_enters_the_chest() {
    // The same motion with nothing keeping the capsules apart: the check above sees the
    // overlap, so it can fail.
    let off = hand_through_chest(Mode::Off);
    let worst = off
        .min_distance
        .iter()
        .cloned()
        .fold(f64::INFINITY, f64::min);
    assert!(worst < -0.01, "the capsules stayed {worst} m apart");
}

/// Frames of a retarget of `clip` onto the G1 where every waist joint keeps the previous frame's
/// value exactly (the upper-body stage took no step) although the torso's target turned.
fn frozen_waist_frames(clip: &str) -> (usize, usize) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let bvh = load_bvh(&root.join("data/bvh").join(clip), &BvhOptions::default()).unwrap();
    let hm = HumanoidMap::detect(&bvh.model).unwrap();
    let urdf = sinew::io::builtin::builtin("g1").unwrap().text;
    let target = Target::from_urdf(urdf, None).unwrap();
    let opts = RetargetOptions::default();
    let src = BodyMap::from_humanoid(&bvh.model, &hm).unwrap();
    let plan = Plan::new(&bvh.model, &hm, &src, &bvh.clip, &target, &opts).unwrap();
    let mut solver = FrameSolver::new(&target, &plan, &opts, 1.0 / bvh.clip.frame_time).unwrap();
    let frames = solver.run(&plan).unwrap();
    let m = &target.model;
    let waist: Vec<usize> = m
        .joints()
        .iter()
        .filter(|j| j.name.starts_with("waist_") && j.kind.nq() == 1)
        .map(|j| j.q_index)
        .collect();
    assert_eq!(waist.len(), 3, "the G1 has three waist joints");
    let mut frozen = 0;
    let mut turned = 0;
    for f in 1..frames.len() {
        // The torso's target turned by more than rounding between the two frames.
        if plan.torso[f].angle_to(&plan.torso[f - 1]) <= 1e-9 {
            continue;
        }
        turned += 1;
        if waist.iter().all(|&i| frames[f][i] == frames[f - 1][i]) {
            frozen += 1;
        }
    }
    (frozen, turned)
}

#[test]
fn the_waist_follows_the_torso_on_every_frame_of_the_walk() {
    for clip in ["games105_walk60.bvh", "cmu_daz_02_02.bvh"] {
        let (frozen, turned) = frozen_waist_frames(clip);
        assert!(
            turned > 100,
            "{clip}: the torso's target turned on {turned} frames only"
        );
        assert_eq!(
            frozen, 0,
            "{clip}: the waist did not move on {frozen} of {turned} frames"
        );
    }
}
