//! FK -> IK round trips on every robot in data/urdf: pose random configurations, take the
//! frames as targets, reset, solve, and assert the residual, the limits and the success rate.

use sinew::io::urdf::{UrdfOptions, load_urdf};
use sinew::kinematics::{Workspace, forward_kinematics};
use sinew::math::{Real, Rng};
use sinew::model::{Chain, Model};
use sinew::solver::arm::ArmIk;
use sinew::solver::{Differential, Problem, SolveOptions, Solver, Status, StepRule};
use sinew::task::goal::{Goal, Target};
use std::path::Path;

fn robot(file: &str) -> Model {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/urdf")
        .join(file);
    load_urdf(&p, &UrdfOptions::default()).unwrap().model
}

fn robot_renamed(file: &str) -> Model {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/urdf")
        .join(file);
    let opts = UrdfOptions {
        link_name_clash: sinew::io::urdf::LinkNameClash::RenameLink,
        ..Default::default()
    };
    load_urdf(&p, &opts).unwrap().model
}

/// Pose round trips with the arm fast path: success rate over `n` random targets.
fn arm_round_trips(m: &Model, base: &str, tip: &str, n: usize, seed: u64) -> f64 {
    let chain = Chain::by_name(m, base, tip).unwrap();
    let mut ik = ArmIk::new(m, &chain).unwrap();
    // Success, not speed, is asserted here (speed is measured by the benchmarks): a generous
    // budget keeps the test independent of the machine's load.
    ik.options.time_budget = std::time::Duration::from_millis(100);
    let mut ws = Workspace::new(m);
    let (bf, tf) = (m.frame(base).unwrap(), m.frame(tip).unwrap());
    let mut rng = Rng::new(seed);
    let dof = ik.dof();
    let mut mid = vec![0.0; dof];
    ik.mid_configuration(&mut mid).unwrap();
    let mut out = vec![0.0; dof];
    let mut ok = 0;
    for _ in 0..n {
        let q = m.random_with(&mut rng);
        forward_kinematics(m, &q, &mut ws).unwrap();
        let target = ws.frame_pose(m, bf).unwrap().inverse() * ws.frame_pose(m, tf).unwrap();
        let r = ik.solve(&target, &mid, &mut out).unwrap();
        // Independent check with the model's FK.
        let mut qs = q.clone();
        for (k, cj) in chain.joints.iter().enumerate() {
            qs[m.joint(cj.joint).unwrap().q_index] = out[k];
        }
        assert!(m.within_limits(&qs, 0.0).unwrap(), "limits");
        forward_kinematics(m, &qs, &mut ws).unwrap();
        let got = ws.frame_pose(m, bf).unwrap().inverse() * ws.frame_pose(m, tf).unwrap();
        let pe = (got.translation.vector - target.translation.vector).norm();
        let oe = got.rotation.angle_to(&target.rotation);
        if r.status == Status::Converged {
            assert!(
                pe < 1e-5 && oe < 1e-4,
                "{base}->{tip}: claimed converged at {pe} m, {oe} rad"
            );
            ok += 1;
        }
    }
    ok as f64 / n as f64
}

#[test]
fn arms_round_trip_with_poses() {
    for (file, base, tip) in [
        ("franka_panda.urdf", "panda_link0", "panda_link8"),
        ("franka_panda.urdf", "panda_link0", "panda_hand_tcp"),
        ("ur5.urdf", "base_link", "tool0"),
        ("ur10.urdf", "base_link", "tool0"),
        ("kuka_iiwa14.urdf", "lbr_iiwa_link_0", "lbr_iiwa_link_7"),
        ("unitree_g1_29dof.urdf", "pelvis", "left_rubber_hand"),
        ("unitree_g1_29dof.urdf", "pelvis", "right_ankle_roll_link"),
        (
            "unitree_g1_29dof_with_hands.urdf",
            "pelvis",
            "right_hand_palm_link",
        ),
    ] {
        let m = robot(file);
        if m.frame(tip).is_err() {
            // Not every variant names its palm the same way; the error must list near names.
            let e = m.frame(tip).unwrap_err().to_string();
            assert!(e.contains("did you mean"), "{e}");
            continue;
        }
        let rate = arm_round_trips(&m, base, tip, 200, 7);
        eprintln!("{file} {base}->{tip}: {:.1}%", rate * 100.0);
        assert!(rate >= 0.99, "{file} {base}->{tip}: {rate}");
    }
}

/// Several goals at once with the generic LM: every foot of a quadruped (position goals on
/// 3-DOF legs), both hands and feet of the G1 (poses), from the trunk.
fn multi_goal_round_trips(m: &Model, base: &str, tips: &[&str], pose: bool, n: usize) -> f64 {
    let mut ws = Workspace::new(m);
    let mut rng = Rng::new(11);
    let bf = m.frame(base).unwrap();
    let mut ok = 0;
    for _ in 0..n {
        let q = m.random_with(&mut rng);
        forward_kinematics(m, &q, &mut ws).unwrap();
        let goals: Vec<Goal> = tips
            .iter()
            .map(|t| {
                let f = m.frame(t).unwrap();
                let x = ws.frame_pose(m, f).unwrap();
                Goal::new(
                    f,
                    if pose {
                        Target::Pose(x)
                    } else {
                        Target::Position(x.translation.vector)
                    },
                )
            })
            .collect();
        let opts = SolveOptions {
            max_iterations: 200,
            position_tolerance: 1e-5,
            orientation_tolerance: 1e-4,
            ..Default::default()
        };
        let p = Problem::new(m, bf, goals, opts).unwrap();
        // Restarts re-draw only the limbs that missed their goals.
        let mut solver = Differential::lm();
        solver.restarts = 20;
        let mut qs = m.neutral();
        let r = solver.solve(m, &p, &mut ws, &mut qs).unwrap();
        assert!(m.within_limits(&qs, 1e-12).unwrap());
        assert!(qs.iter().all(|x| x.is_finite()));
        let done = r.status == Status::Converged;
        ok += usize::from(done);
    }
    ok as f64 / n as f64
}

#[test]
fn legged_robots_round_trip_with_several_goals() {
    let cases: [(&str, &str, &[&str], bool); 3] = [
        (
            "solo12.urdf",
            "base_link",
            &["FL_FOOT", "FR_FOOT", "HL_FOOT", "HR_FOOT"],
            false,
        ),
        (
            "anymal_c.urdf",
            "base",
            &["LF_FOOT", "RF_FOOT", "LH_FOOT", "RH_FOOT"],
            false,
        ),
        (
            "unitree_g1_29dof.urdf",
            "pelvis",
            &[
                "left_rubber_hand",
                "right_rubber_hand",
                "left_ankle_roll_link",
                "right_ankle_roll_link",
            ],
            true,
        ),
    ];
    for (file, base, tips, pose) in cases {
        let m = robot_renamed(file);
        let rate = multi_goal_round_trips(&m, base, tips, pose, 40);
        eprintln!("{file}: {:.1}%", rate * 100.0);
        assert!(rate >= 0.95, "{file}: {rate}");
    }
}

#[test]
fn every_differential_rule_keeps_urdf_limits() {
    let m = robot("franka_panda.urdf");
    let tip = m.frame("panda_link8").unwrap();
    let mut ws = Workspace::new(&m);
    let mut rng = Rng::new(2);
    for name in StepRule::NAMES {
        for _ in 0..20 {
            let q = m.random_with(&mut rng);
            forward_kinematics(&m, &q, &mut ws).unwrap();
            // Targets partly outside the workspace push joints onto their limits.
            let mut x = ws.frame_pose(&m, tip).unwrap();
            x.translation.vector *= rng.range(0.8, 1.6);
            let p = Problem::new(
                &m,
                m.frame("panda_link0").unwrap(),
                vec![Goal::new(tip, Target::Pose(x))],
                SolveOptions::default(),
            )
            .unwrap();
            let mut qs = m.neutral();
            let mut s = Differential::new(sinew::solver::StepRule::from_name(name).unwrap());
            s.solve(&m, &p, &mut ws, &mut qs).unwrap();
            assert!(m.within_limits(&qs, 1e-12).unwrap(), "{name}: {qs:?}");
        }
    }
    let _: Real = 0.0;
}
