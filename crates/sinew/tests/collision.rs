//! Self-collision and ground clearance on the G1: capsules from the URDF, the constraint's
//! Jacobian against finite differences, and solves whose goals push into the body or below the
//! ground, checked by a sampled distance and forward kinematics of the result.

use sinew::collision::{Capsule, CapsuleSet, Clearance, ClearanceOptions};
use sinew::io::urdf::{UrdfOptions, parse_urdf};
use sinew::kinematics::{Workspace, forward_kinematics};
use sinew::math::{Real, Rng, Vec3};
use sinew::model::Model;
use sinew::solver::{Differential, Problem, SolveOptions, Solver, StepRule};
use sinew::task::Task;
use sinew::task::goal::{Goal, Target};
use std::sync::Arc;

const G1: &str = include_str!("../../../data/urdf/unitree_g1_29dof.urdf");

fn g1() -> (Model, CapsuleSet) {
    let model = parse_urdf(G1, &UrdfOptions::default()).unwrap().model;
    let set = CapsuleSet::from_urdf(&model, G1).unwrap();
    (model, set)
}

/// The distance of two capsules by sampling both segments finely (independent of the exact
/// closest-point code), less the radii.
fn sampled(model: &Model, ws: &Workspace, a: &Capsule, b: &Capsule) -> Real {
    let world = |c: &Capsule| {
        let x = ws.frame_pose(model, c.frame).unwrap();
        (
            x.transform_point(&c.a.into()).coords,
            x.transform_point(&c.b.into()).coords,
        )
    };
    let ((a0, a1), (b0, b1)) = (world(a), world(b));
    let n = 200;
    let mut best = Real::INFINITY;
    for i in 0..=n {
        let p = a0 + (a1 - a0) * (i as Real / n as Real);
        for k in 0..=n {
            let r = b0 + (b1 - b0) * (k as Real / n as Real);
            best = best.min((p - r).norm());
        }
    }
    best - a.radius - b.radius
}

fn names(model: &Model, set: &CapsuleSet, i: usize) -> String {
    let c = &set.capsules[i];
    format!("{} on {}", c.name, model.frame_info(c.frame).unwrap().name)
}

#[test]
fn g1_capsules_pair_arms_with_the_body_and_the_legs_with_each_other() {
    let (model, set) = g1();
    let frame = |i: usize| {
        model
            .frame_info(set.capsules[i].frame)
            .unwrap()
            .name
            .clone()
    };
    let has = |a: &str, b: &str| {
        set.pairs.iter().any(|&(i, j)| {
            let (fi, fj) = (frame(i), frame(j));
            (fi.contains(a) && fj.contains(b)) || (fi.contains(b) && fj.contains(a))
        })
    };
    assert!(has("left_elbow", "torso"), "forearm vs torso");
    assert!(has("right_wrist", "torso"), "hand vs torso");
    assert!(has("left_elbow", "pelvis"), "forearm vs pelvis");
    assert!(has("left_wrist", "left_knee"), "hand vs shin");
    assert!(has("left_knee", "right_knee"), "shin vs shin");
    // No pair within one limb, none between adjacent links.
    for &(i, j) in &set.pairs {
        assert_ne!(set.capsules[i].frame, set.capsules[j].frame);
        let (fi, fj) = (frame(i), frame(j));
        assert!(
            !(fi.starts_with("left_elbow") && fj.starts_with("left_wrist")),
            "{fi} {fj}"
        );
    }
    // The neutral pose is clear by the default rule's own 1 cm.
    let mut ws = Workspace::new(&model);
    forward_kinematics(&model, &model.neutral(), &mut ws).unwrap();
    let (d, _) = set.min_distance(&model, &ws).unwrap().unwrap();
    assert!(d >= 0.01, "{d}");
    // The foot spheres of the URDF are there.
    let foot = model.frame("left_ankle_roll_link").unwrap();
    assert_eq!(set.on_frame(foot).count(), 4);
}

#[test]
fn clearance_rows_match_finite_differences() {
    let (model, set) = g1();
    let base = model.frame("pelvis").unwrap();
    let feet = [model.frame("left_ankle_roll_link").unwrap()];
    let goal = Goal::new(
        model.frame("left_rubber_hand").unwrap(),
        Target::Position(Vec3::zeros()),
    );
    let mut problem = Problem::new(&model, base, vec![goal], SolveOptions::default()).unwrap();
    let all: Vec<_> = (0..model.joints().len())
        .map(sinew::model::JointId)
        .collect();
    problem.move_joints(&model, &all).unwrap();
    let col_of: Vec<usize> = (0..model.nv()).collect();
    let mut rng = Rng::new(5);
    let mut checked = 0;
    // One pair at a time (or one foot), its margin so large that it is always active.
    for (k, &pair) in set.pairs.iter().enumerate().step_by(7) {
        let mut one = set.clone();
        one.pairs = vec![pair];
        let opts = ClearanceOptions {
            pair_margin: 10.0,
            ground_margin: 10.0,
            max_active: 1,
            ..Default::default()
        };
        let feet: &[_] = if k == 0 { &feet } else { &[] };
        if k == 0 {
            one.pairs.clear();
        }
        let c = Clearance::new(&model, &problem, &one, feet, opts).unwrap();
        for _ in 0..4 {
            let mut q = model.neutral();
            for j in model.joints() {
                if let sinew::model::JointLimit::Range { lower, upper } = j.limit
                    && j.kind.nq() == 1
                {
                    q[j.q_index] = rng.range(lower, upper);
                }
            }
            let mut ws = Workspace::new(&model);
            let value = |q: &[Real], ws: &mut Workspace| {
                forward_kinematics(&model, q, ws).unwrap();
                let mut e = [0.0];
                let mut j = nalgebra::DMatrix::zeros(1, model.nv());
                c.evaluate(&model, ws, q, &col_of, &mut e, &mut j.rows_mut(0, 1));
                (e[0], j)
            };
            let (e0, jac) = value(&q, &mut ws);
            assert!(e0 < 0.0, "active");
            let h = 1e-6;
            let mut qp = q.clone();
            let mut qm = q.clone();
            for v in 0..model.nv() {
                let mut dv = vec![0.0; model.nv()];
                dv[v] = h;
                model.integrate(&q, &dv, &mut qp).unwrap();
                dv[v] = -h;
                model.integrate(&q, &dv, &mut qm).unwrap();
                let fd = (value(&qp, &mut ws).0 - value(&qm, &mut ws).0) / (2.0 * h);
                let an = jac[(0, v)];
                assert!(
                    (fd - an).abs() <= 1e-5 * (1.0 + fd.abs()),
                    "row {k} column {v}: analytic {an}, finite differences {fd}"
                );
            }
            checked += 1;
        }
    }
    assert!(checked >= 8);
}

/// A solve on the G1 (pelvis held) whose goal pulls the left hand through the torso to the
/// right side of the chest.
fn hand_through_torso(with_clearance: bool) -> (Model, CapsuleSet, Vec<Real>, Vec3) {
    let (model, set) = g1();
    let base = model.frame("pelvis").unwrap();
    let hand = model.frame("left_rubber_hand").unwrap();
    let target = Vec3::new(0.0, -0.12, 0.25);
    let mut goal = Goal::new(hand, Target::Position(target));
    goal.priority = 1;
    let opts = SolveOptions {
        max_iterations: 300,
        ..Default::default()
    };
    let mut problem = Problem::new(&model, base, vec![goal], opts).unwrap();
    if with_clearance {
        let c = Clearance::new(&model, &problem, &set, &[], ClearanceOptions::default()).unwrap();
        problem
            .add_task(&model, sinew::task::AnyTask::Other(Arc::new(c)))
            .unwrap();
    }
    let mut solver = Differential::new(StepRule::LevenbergMarquardt { lambda0: 1e-3 });
    let mut ws = Workspace::new(&model);
    let mut q = model.neutral();
    forward_kinematics(&model, &q, &mut ws).unwrap();
    solver.solve(&model, &problem, &mut ws, &mut q).unwrap();
    (model, set, q, target)
}

#[test]
fn a_hand_pulled_through_the_torso_stops_outside_it() {
    // Without the constraint the hand goes into the body (so the test below means something).
    let (model, set, q, target) = hand_through_torso(false);
    let mut ws = Workspace::new(&model);
    forward_kinematics(&model, &q, &mut ws).unwrap();
    let hand = model.frame("left_rubber_hand").unwrap();
    assert!((ws.frame_position(&model, hand).unwrap() - target).norm() < 1e-3);
    let worst = set
        .pairs
        .iter()
        .map(|&(i, j)| sampled(&model, &ws, &set.capsules[i], &set.capsules[j]))
        .fold(Real::INFINITY, Real::min);
    assert!(
        worst < -0.02,
        "the free solve should cut into the body: {worst}"
    );

    let (model, set, q, _) = hand_through_torso(true);
    forward_kinematics(&model, &q, &mut ws).unwrap();
    assert!(model.within_limits(&q, 1e-9).unwrap());
    for &(i, j) in &set.pairs {
        let d = sampled(&model, &ws, &set.capsules[i], &set.capsules[j]);
        assert!(
            d >= 0.0,
            "{} and {}: {d}",
            names(&model, &set, i),
            names(&model, &set, j)
        );
    }
}

#[test]
fn a_foot_pulled_below_the_ground_stops_on_it() {
    let (model, set) = g1();
    let base = model.frame("pelvis").unwrap();
    let foot = model.frame("left_ankle_roll_link").unwrap();
    let mut ws = Workspace::new(&model);
    forward_kinematics(&model, &model.neutral(), &mut ws).unwrap();
    // The ground 5 cm above the neutral pose's sole, the target 10 cm below the ground.
    let sole = set
        .on_frame(foot)
        .map(|i| {
            let c = &set.capsules[i];
            let x = ws.frame_pose(&model, c.frame).unwrap();
            x.transform_point(&c.a.into()).z - c.radius
        })
        .fold(Real::INFINITY, Real::min);
    let ground = sole + 0.05;
    let p0 = ws.frame_position(&model, foot).unwrap();
    let target = Vec3::new(p0.x + 0.05, p0.y, ground - 0.10);
    let mut goal = Goal::new(foot, Target::Position(target));
    goal.priority = 1;
    let mut problem = Problem::new(&model, base, vec![goal], SolveOptions::default()).unwrap();
    let opts = ClearanceOptions {
        ground,
        ..Default::default()
    };
    let c = Clearance::new(&model, &problem, &set, &[foot], opts).unwrap();
    problem
        .add_task(&model, sinew::task::AnyTask::Other(Arc::new(c)))
        .unwrap();
    let mut solver = Differential::new(StepRule::LevenbergMarquardt { lambda0: 1e-3 });
    let mut q = model.neutral();
    solver.solve(&model, &problem, &mut ws, &mut q).unwrap();
    forward_kinematics(&model, &q, &mut ws).unwrap();
    assert!(model.within_limits(&q, 1e-9).unwrap());
    // Every foot sphere of the URDF (its own numbers, read from the capsule set's ends) at or
    // above the ground.
    for i in set.on_frame(foot) {
        let c = &set.capsules[i];
        let x = ws.frame_pose(&model, c.frame).unwrap();
        for p in [c.a, c.b] {
            let z = x.transform_point(&p.into()).z - c.radius;
            assert!(z >= ground, "{}: {} below the ground", c.name, ground - z);
        }
    }
    // And the foot went as low as the ground lets it (within the margin and the tolerance).
    let lowest = set
        .on_frame(foot)
        .map(|i| {
            let c = &set.capsules[i];
            ws.frame_pose(&model, c.frame)
                .unwrap()
                .transform_point(&c.a.into())
                .z
                - c.radius
        })
        .fold(Real::INFINITY, Real::min);
    assert!(
        lowest - ground < 0.01,
        "the foot floats {} above",
        lowest - ground
    );
}

#[test]
fn capsule_files_are_read_and_bad_ones_refused() {
    let (model, _) = g1();
    let text = r#"{"capsules": [
        {"name": "torso", "frame": "torso_link", "a": [0,0,0], "b": [0,0,0.4], "radius": 0.1},
        {"name": "hand", "frame": "left_wrist_yaw_link", "a": [0,0,0], "b": [0.05,0,0], "radius": 0.03}
      ], "pairs": [["hand", "torso"]]}"#;
    let set = CapsuleSet::from_json(&model, text).unwrap();
    assert_eq!(set.pairs, vec![(1, 0)]);
    for (bad, says) in [
        (text.replace("torso_link", "torso_lnk"), "torso_lnk"),
        (text.replace("0.1}", "-0.1}"), "radius"),
        (
            text.replace("[\"hand\", \"torso\"]", "[\"hand\", \"tors\"]"),
            "tors",
        ),
        (
            text.replace("\"hand\", \"frame\"", "\"torso\", \"frame\""),
            "two capsules",
        ),
        ("{".to_string(), "capsule file"),
    ] {
        let e = CapsuleSet::from_json(&model, &bad).unwrap_err().to_string();
        assert!(e.contains(says), "{e}");
    }
}

#[test]
fn bad_urdf_text_and_options_are_refused() {
    let (model, set) = g1();
    let deep = format!("<robot name=\"x\">{}", "<link>".repeat(100_000));
    for text in ["", "not xml", "\0\0", deep.as_str()] {
        let e = CapsuleSet::from_urdf(&model, text).unwrap_err();
        assert!(e.to_string().starts_with("URDF"), "{e}");
    }
    let base = model.frame("pelvis").unwrap();
    let goal = Goal::new(
        model.frame("left_rubber_hand").unwrap(),
        Target::Position(Vec3::zeros()),
    );
    let problem = Problem::new(&model, base, vec![goal], SolveOptions::default()).unwrap();
    let bad = [
        ClearanceOptions {
            pair_margin: Real::NAN,
            ..Default::default()
        },
        ClearanceOptions {
            ground: Real::INFINITY,
            ..Default::default()
        },
        ClearanceOptions {
            up: Vec3::zeros(),
            ..Default::default()
        },
        ClearanceOptions {
            max_active: 0,
            ..Default::default()
        },
        ClearanceOptions {
            max_active: 1000,
            ..Default::default()
        },
        ClearanceOptions {
            weight: -1.0,
            ..Default::default()
        },
    ];
    for o in bad {
        assert!(
            Clearance::new(&model, &problem, &set, &[], o).is_err(),
            "{o:?}"
        );
    }
    // A foot frame without capsules is named.
    let torso_imu = model.frame("imu_in_torso").unwrap();
    let e = Clearance::new(&model, &problem, &set, &[torso_imu], Default::default()).unwrap_err();
    assert!(e.to_string().contains("imu_in_torso"), "{e}");
}
