//! The GAMES-105 lab-1 inverse-kinematics tasks on the course's humanoid
//! (`data/bvh/games105_walk60.bvh`) in its rest pose: every channel zero, the root at the origin.
//!
//! (a) base `RootJoint`, `lWrist_end` to (0.5, 0.75, 0.5);
//! (b) base `lToeJoint_end`, `lWrist_end` to (0.5, 0.5, 0.5): the body leans, the toe stays;
//! (c) base `lToeJoint_end`, `lWrist_end` to (0.5, 0.5, 0.5) and `rWrist_end` to (0, 0.5, 0.5).
//!
//! Each is solved with CCD and with FABRIK under the default options (100 iterations), judged by
//! forward kinematics of the returned pose: both hands within 1e-4, the base's position unmoved
//! (1e-9), every limit respected. The root as base holds its position and turns (its rotation is
//! the chain's first joint, as in the course's path from the root to the hand); held whole
//! (`BaseHold::Pose`) its frame does not move either. The planted toe, an End Site, keeps its
//! pose.

use sinew::io::bvh::{BvhOptions, load_bvh};
use sinew::kinematics::{Workspace, forward_kinematics};
use sinew::math::{Real, Vec3, angle_of};
use sinew::model::BaseHold;
use sinew::model::{JointKind, Model};
use sinew::solver::ccd::Ccd;
use sinew::solver::fabrik::Fabrik;
use sinew::solver::{Problem, SolveOptions, SolveReport, Solver, Status};
use sinew::task::goal::{Goal, Target};
use std::path::Path;

fn humanoid() -> Model {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../data/bvh/games105_walk60.bvh"
    );
    load_bvh(Path::new(path), &BvhOptions::default())
        .unwrap()
        .model
}

fn run(
    solver: &mut dyn Solver,
    m: &Model,
    base: &str,
    goals: &[(&str, Vec3)],
) -> (SolveReport, Vec<Real>) {
    run_holding(solver, m, base, goals, BaseHold::Position)
}

fn run_holding(
    solver: &mut dyn Solver,
    m: &Model,
    base: &str,
    goals: &[(&str, Vec3)],
    hold: BaseHold,
) -> (SolveReport, Vec<Real>) {
    let goals: Vec<Goal> = goals
        .iter()
        .map(|(f, t)| Goal::new(m.frame(f).unwrap(), Target::Position(*t)))
        .collect();
    // The default options: 100 iterations, the default stall test.
    let opts = SolveOptions::default();
    let p = Problem::with_base_hold(m, m.frame(base).unwrap(), goals.clone(), opts, hold).unwrap();
    // Only a joint base held by its position turns.
    let turns = p.chains().iter().any(|c| c.base_joint.is_some());
    {
        let mut ws = Workspace::new(m);
        forward_kinematics(m, &m.neutral(), &mut ws).unwrap();
        let b = ws.frame_position(m, p.base()).unwrap();
        for (i, g) in goals.iter().enumerate() {
            let d = (g.target.position().unwrap() - b).norm();
            println!(
                "{base} -> {}: target {d:.4} from the base, chain reach {:.4}",
                m.frame_info(g.frame).unwrap().name,
                p.reach(i).unwrap()
            );
        }
    }
    let mut ws = Workspace::new(m);
    let mut q = m.neutral();
    forward_kinematics(m, &q, &mut ws).unwrap();
    let base_before = ws.frame_pose(m, p.base()).unwrap();
    let r = solver.solve(m, &p, &mut ws, &mut q).unwrap();
    let mut ws2 = Workspace::new(m);
    forward_kinematics(m, &q, &mut ws2).unwrap();
    let base_after = ws2.frame_pose(m, p.base()).unwrap();
    assert!(
        (base_after.translation.vector - base_before.translation.vector).norm() < 1e-9,
        "the base moved"
    );
    let turned = angle_of(&(base_after.rotation * base_before.rotation.inverse()));
    assert!(turns || turned < 1e-9, "the base turned by {turned}");
    for g in &goals {
        let e = (ws2.frame_position(m, g.frame).unwrap() - g.target.position().unwrap()).norm();
        assert!(e < 1e-4, "{}: {e}", m.frame_info(g.frame).unwrap().name);
    }
    assert!(m.within_limits(&q, 1e-9).unwrap());
    assert_eq!(r.status, Status::Converged);
    (r, q)
}

#[test]
fn task_a_left_hand_from_the_root() {
    let m = humanoid();
    let root = m.joint(m.joint_id("RootJoint").unwrap()).unwrap();
    for hold in [BaseHold::Position, BaseHold::Pose] {
        for (name, solver) in [
            ("fabrik", &mut Fabrik::new() as &mut dyn Solver),
            ("ccd", &mut Ccd::new()),
        ] {
            let (r, q) = run_holding(
                solver,
                &m,
                "RootJoint",
                &[("lWrist_end", Vec3::new(0.5, 0.75, 0.5))],
                hold,
            );
            println!(
                "task a {name} ({}): {} iterations, error {:.2e}",
                hold.as_str(),
                r.iterations,
                r.position_error
            );
            // The root's translation stays exactly as it started; held whole, so does its rotation.
            let i = root.q_index;
            assert_eq!(q[i..i + 3], [0.0; 3], "{name}");
            if hold == BaseHold::Pose {
                assert_eq!(q[i + 3..i + 7], [0.0, 0.0, 0.0, 1.0], "{name}");
            }
        }
    }
}

#[test]
fn task_b_left_hand_from_the_left_toe() {
    let m = humanoid();
    for (name, solver) in [
        ("fabrik", &mut Fabrik::new() as &mut dyn Solver),
        ("ccd", &mut Ccd::new()),
    ] {
        let (r, q) = run(
            solver,
            &m,
            "lToeJoint_end",
            &[("lWrist_end", Vec3::new(0.5, 0.5, 0.5))],
        );
        println!(
            "task b {name}: {} iterations, error {:.2e}",
            r.iterations, r.position_error
        );
        // The body leans: the root has moved.
        // The body leans: the root has moved, the toe has not.
        let root = m.joint(m.joint_id("RootJoint").unwrap()).unwrap();
        assert_eq!(root.kind, JointKind::Free);
        let i = root.q_index;
        let root_shift = q[i..i + 3].iter().map(|x| x * x).sum::<Real>().sqrt();
        println!("task b {name}: root moved {root_shift:.3}");
        assert!(root_shift > 0.01, "{root_shift}");
    }
}

#[test]
fn task_c_both_hands_from_the_left_toe() {
    let m = humanoid();
    for (name, solver) in [
        ("fabrik", &mut Fabrik::new() as &mut dyn Solver),
        ("ccd", &mut Ccd::new()),
    ] {
        let (r, _) = run(
            solver,
            &m,
            "lToeJoint_end",
            &[
                ("lWrist_end", Vec3::new(0.5, 0.5, 0.5)),
                ("rWrist_end", Vec3::new(0.0, 0.5, 0.5)),
            ],
        );
        println!(
            "task c {name}: {} iterations, error {:.2e}",
            r.iterations, r.position_error
        );
    }
}
