//! The base rule: a base that is a joint's own frame holds the joint's position, and its own
//! rotation is part of the chain ([`BaseHold::Position`], the default); [`BaseHold::Pose`] holds
//! its whole frame. Frames without a degree of freedom of their own (End Sites, URDF links) hold
//! their pose either way.
//!
//! Every check is against forward kinematics of the returned configuration or the start pose.

use sinew::io::bvh::{BvhOptions, load_bvh};
use sinew::io::urdf::{UrdfOptions, load_urdf};
use sinew::kinematics::{Workspace, chain_jacobian, chain_jacobian_fd, forward_kinematics};
use sinew::math::{Iso3, Quat, Real, Vec3, angle_of};
use sinew::model::{BaseHold, Chain, JointKind, Model, ModelBuilder};
use sinew::solver::analytic::TwoBone;
use sinew::solver::ccd::Ccd;
use sinew::solver::fabrik::Fabrik;
use sinew::solver::{Differential, Problem, SolveOptions, SolveReport, Solver, Status, StepRule};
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

/// The case: the left wrist 0.46 m from the shoulder, the upper arm and forearm
/// 0.245 + 0.24 = 0.485 m long.
const WRIST_TARGET: [Real; 3] = [0.45, 0.1, 0.2];

fn wrist_target() -> Vec3 {
    Vec3::new(WRIST_TARGET[0], WRIST_TARGET[1], WRIST_TARGET[2])
}

/// Every solver the rule must hold for: name and a fresh solver.
fn solvers() -> Vec<(&'static str, Box<dyn Solver>)> {
    let mut out: Vec<(&'static str, Box<dyn Solver>)> = vec![
        ("two-bone", Box::new(TwoBone::new())),
        ("ccd", Box::new(Ccd::new())),
        ("fabrik", Box::new(Fabrik::new())),
    ];
    for name in ["jt", "pinv", "dls", "sdls", "lm", "gd"] {
        out.push((
            name,
            Box::new(Differential::new(StepRule::from_name(name).unwrap())),
        ));
    }
    out
}

fn options() -> SolveOptions {
    SolveOptions {
        max_iterations: 2000,
        ..SolveOptions::default()
    }
}

/// Solves from the rest pose; returns the report, the start and end configurations and the
/// kinematics of each.
fn solve(
    m: &Model,
    solver: &mut dyn Solver,
    problem: &Problem,
    q0: &[Real],
) -> (SolveReport, Vec<Real>, Workspace, Workspace) {
    let mut start = Workspace::new(m);
    forward_kinematics(m, q0, &mut start).unwrap();
    let mut q = q0.to_vec();
    let mut ws = Workspace::new(m);
    let r = solver.solve(m, problem, &mut ws, &mut q).unwrap();
    let mut end = Workspace::new(m);
    forward_kinematics(m, &q, &mut end).unwrap();
    (r, q, start, end)
}

#[test]
fn a_shoulder_base_turns_the_shoulder_and_holds_its_position() {
    let m = humanoid();
    let base = m.frame("lShoulder").unwrap();
    let wrist = m.frame("lWrist").unwrap();
    let shoulder = m.joint_id("lShoulder").unwrap();
    let t = wrist_target();
    let problem = Problem::new(
        &m,
        base,
        vec![Goal::new(wrist, Target::Position(t))],
        options(),
    )
    .unwrap();
    assert_eq!(problem.base_hold(), BaseHold::Position);
    assert_eq!(problem.chains()[0].base_joint, Some(shoulder));
    assert_eq!(problem.chains()[0].joints[0].joint, shoulder);
    let q0 = m.neutral();
    for (name, mut solver) in solvers() {
        let (r, q, start, end) = solve(&m, solver.as_mut(), &problem, &q0);
        assert_eq!(r.status, Status::Converged, "{name}: {r:?}");
        // The wrist at the target by forward kinematics of the result.
        let e = (end.frame_position(&m, wrist).unwrap() - t).norm();
        assert!(e <= problem.options.position_tolerance, "{name}: {e}");
        // The shoulder where it was; its own rotation turned.
        let moved = (end.joint_pose(shoulder).unwrap().translation.vector
            - start.joint_pose(shoulder).unwrap().translation.vector)
            .norm();
        assert!(moved < 1e-9, "{name}: the shoulder moved {moved}");
        let turned = angle_of(
            &(end.joint_pose(shoulder).unwrap().rotation
                * start.joint_pose(shoulder).unwrap().rotation.inverse()),
        );
        assert!(turned > 1e-3, "{name}: the shoulder turned {turned}");
        // Nothing above the shoulder moved: every joint outside the arm kept its values.
        let arm: Vec<_> = problem.chains()[0].joints.iter().map(|c| c.joint).collect();
        for (k, j) in m.joints().iter().enumerate() {
            if !arm.iter().any(|a| a.0 == k) {
                let s = j.q_index..j.q_index + j.kind.nq();
                assert_eq!(q[s.clone()], q0[s], "{name}: {} changed", j.name);
            }
        }
        assert!(m.within_limits(&q, 1e-9).unwrap(), "{name}");
    }
}

#[test]
fn a_shoulder_base_held_whole_cannot_reach_and_keeps_its_pose() {
    let m = humanoid();
    let base = m.frame("lShoulder").unwrap();
    let wrist = m.frame("lWrist").unwrap();
    let problem = Problem::with_base_hold(
        &m,
        base,
        vec![Goal::new(wrist, Target::Position(wrist_target()))],
        options(),
        BaseHold::Pose,
    )
    .unwrap();
    assert_eq!(problem.base_hold(), BaseHold::Pose);
    assert_eq!(problem.chains()[0].base_joint, None);
    // Without the shoulder's rotation only the forearm turns, about the elbow: the target is
    // farther from the elbow than the forearm is long.
    let mut ws = Workspace::new(&m);
    forward_kinematics(&m, &m.neutral(), &mut ws).unwrap();
    let elbow = ws.frame_position(&m, m.frame("lElbow").unwrap()).unwrap();
    let forearm = (ws.frame_position(&m, wrist).unwrap() - elbow).norm();
    assert!((wrist_target() - elbow).norm() > forearm);
    for (name, mut solver) in solvers() {
        let (r, _, start, end) = solve(&m, solver.as_mut(), &problem, &m.neutral());
        assert_eq!(r.status, Status::Unreachable, "{name}");
        let (a, b) = (
            start.frame_pose(&m, base).unwrap(),
            end.frame_pose(&m, base).unwrap(),
        );
        assert!(
            (a.translation.vector - b.translation.vector).norm() < 1e-9
                && angle_of(&(a.rotation * b.rotation.inverse())) < 1e-9,
            "{name}: the base frame moved"
        );
    }
}

/// A floating root `root` (start translation off the origin) with a ball joint `elbow` one unit
/// along x and a frame `tip` one unit further: as base, the root turns the whole chain about its
/// own origin, which stays put.
fn free_root_arm() -> Model {
    let mut b = ModelBuilder::new("free-root arm");
    b.joint("root", None, JointKind::Free, Iso3::identity());
    b.joint(
        "elbow",
        Some("root"),
        JointKind::Spherical,
        Iso3::translation(1.0, 0.0, 0.0),
    );
    b.frame("tip", Some("elbow"), Iso3::translation(1.0, 0.0, 0.0));
    b.finish().unwrap()
}

fn free_root_start(m: &Model) -> Vec<Real> {
    let mut q = m.neutral();
    let root = m.joint(m.joint_id("root").unwrap()).unwrap();
    q[root.q_index..root.q_index + 3].copy_from_slice(&[0.3, -0.2, 0.1]);
    q
}

#[test]
fn a_free_root_base_turns_and_keeps_its_translation() {
    let m = free_root_arm();
    let root = m.joint_id("root").unwrap();
    let tip = m.frame("tip").unwrap();
    let q0 = free_root_start(&m);
    // 1.5 from the root's origin (the chain reaches 2), 1.8 from the elbow (which alone reaches 1).
    let t = Vec3::new(0.3, 1.3, 0.1);
    let goals = vec![Goal::new(tip, Target::Position(t))];
    let position = Problem::new(&m, m.frame("root").unwrap(), goals.clone(), options()).unwrap();
    let pose = Problem::with_base_hold(
        &m,
        m.frame("root").unwrap(),
        goals,
        options(),
        BaseHold::Pose,
    )
    .unwrap();
    // The root's rotation only: its translation is no DOF of the problem.
    let v = m.joint(root).unwrap().v_index;
    assert!(position.dofs().contains(&(v + 3)));
    assert!(!position.dofs().iter().any(|&d| (v..v + 3).contains(&d)));
    assert!(!pose.dofs().iter().any(|&d| (v..v + 6).contains(&d)));
    // Reach from the root's origin: both links.
    assert!((position.reach(0).unwrap() - 2.0).abs() < 1e-12);
    for (name, mut solver) in solvers() {
        if name == "two-bone" {
            continue; // a free upper joint is no two-bone limb
        }
        let (r, q, start, end) = solve(&m, solver.as_mut(), &position, &q0);
        assert_eq!(r.status, Status::Converged, "{name}: {r:?}");
        let e = (end.frame_position(&m, tip).unwrap() - t).norm();
        assert!(e <= position.options.position_tolerance, "{name}: {e}");
        let i = m.joint(root).unwrap().q_index;
        for k in 0..3 {
            assert!(
                (q[i + k] - q0[i + k]).abs() < 1e-9,
                "{name}: translation moved"
            );
        }
        let turned = angle_of(
            &(end.joint_pose(root).unwrap().rotation
                * start.joint_pose(root).unwrap().rotation.inverse()),
        );
        assert!(turned > 1e-3, "{name}: the root turned {turned}");

        // Held whole, the root keeps its pose and the tip cannot reach.
        let (r, _, start, end) = solve(&m, solver.as_mut(), &pose, &q0);
        assert_eq!(r.status, Status::Unreachable, "{name}");
        let (a, b) = (
            start.joint_pose(root).unwrap(),
            end.joint_pose(root).unwrap(),
        );
        assert!(
            (a.translation.vector - b.translation.vector).norm() < 1e-9
                && angle_of(&(a.rotation * b.rotation.inverse())) < 1e-9,
            "{name}: the root moved"
        );
    }
}

#[test]
fn reach_is_measured_from_the_turning_base_joint() {
    let m = humanoid();
    let base = m.frame("lShoulder").unwrap();
    let wrist = m.frame("lWrist").unwrap();
    let mut ws = Workspace::new(&m);
    forward_kinematics(&m, &m.neutral(), &mut ws).unwrap();
    let s = ws.frame_position(&m, base).unwrap();
    let e = ws.frame_position(&m, m.frame("lElbow").unwrap()).unwrap();
    let w = ws.frame_position(&m, wrist).unwrap();
    let arm = (e - s).norm() + (w - e).norm();
    let dir = Vec3::new(1.0, 0.5, 0.3).normalize();
    for (d, want) in [
        (arm - 0.01, Status::Converged),
        (arm + 0.01, Status::Unreachable),
    ] {
        let t = s + dir * d;
        let p = Problem::new(
            &m,
            base,
            vec![Goal::new(wrist, Target::Position(t))],
            options(),
        )
        .unwrap();
        assert!(
            (p.reach(0).unwrap() - arm).abs() < 1e-12,
            "{} vs {arm}",
            p.reach(0).unwrap()
        );
        for (name, mut solver) in solvers() {
            let (r, _, _, end) = solve(&m, solver.as_mut(), &p, &m.neutral());
            if name == "gd" && want == Status::Converged {
                // Gradient descent creeps along a nearly straight arm: it need not get there
                // within the iterations, but the target is not out of reach.
                assert_ne!(r.status, Status::Unreachable, "{name} at {d}");
            } else {
                assert_eq!(r.status, want, "{name} at {d}");
            }
            let moved = (end.frame_position(&m, base).unwrap() - s).norm();
            assert!(moved < 1e-9, "{name}: the shoulder moved {moved}");
        }
    }
}

#[test]
fn frames_without_a_dof_of_their_own_hold_their_pose_in_both_modes() {
    // An End Site base (the planted toe) and a joint below the goals' branching point: the
    // chains are the same in both modes.
    let m = humanoid();
    for (base, goal) in [
        ("lToeJoint_end", "lWrist_end"),
        ("lToeJoint", "lWrist_end"),
        ("lWrist_end", "lShoulder"),
    ] {
        let goals = vec![Goal::new(
            m.frame(goal).unwrap(),
            Target::Position(Vec3::new(0.3, 0.8, 0.3)),
        )];
        let b = m.frame(base).unwrap();
        let a = Problem::new(&m, b, goals.clone(), options()).unwrap();
        let p = Problem::with_base_hold(&m, b, goals, options(), BaseHold::Pose).unwrap();
        assert_eq!(a.chains(), p.chains(), "{base}");
        assert_eq!(a.dofs(), p.dofs(), "{base}");
        assert!(a.chains().iter().all(|c| c.base_joint.is_none()));
    }
    // A URDF robot's root link: the same problem, the same solve, bit for bit.
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../data/urdf/franka_panda.urdf"
    );
    let m = load_urdf(Path::new(path), &UrdfOptions::default())
        .unwrap()
        .model;
    let base = m.frame("panda_link0").unwrap();
    let tool = m.frame("panda_hand_tcp").unwrap();
    let target = Iso3::from_parts(
        Vec3::new(0.4, 0.2, 0.5).into(),
        Quat::from_euler_angles(3.1, 0.1, 0.2),
    );
    let goals = vec![Goal::new(tool, Target::Pose(target))];
    let a = Problem::new(&m, base, goals.clone(), options()).unwrap();
    let p = Problem::with_base_hold(&m, base, goals, options(), BaseHold::Pose).unwrap();
    assert_eq!(a.chains(), p.chains());
    assert_eq!(a.dofs(), p.dofs());
    let mut q0 = m.neutral();
    m.clamp_to_limits(&mut q0).unwrap();
    let mut lm = Differential::new(StepRule::from_name("lm").unwrap());
    let (ra, qa, start, end) = solve(&m, &mut lm, &a, &q0);
    let (rp, qp, _, _) = solve(&m, &mut lm, &p, &q0);
    assert_eq!(ra.status, rp.status);
    assert_eq!(qa, qp);
    let (x, y) = (
        start.frame_pose(&m, base).unwrap(),
        end.frame_pose(&m, base).unwrap(),
    );
    assert!((x.translation.vector - y.translation.vector).norm() < 1e-9);
    assert!(angle_of(&(x.rotation * y.rotation.inverse())) < 1e-9);
}

#[test]
fn the_jacobian_of_a_turning_free_base_matches_finite_differences() {
    let m = free_root_arm();
    let chain = Chain::with_hold(
        &m,
        m.frame("root").unwrap(),
        m.frame("tip").unwrap(),
        BaseHold::Position,
    )
    .unwrap();
    let root = m.joint_id("root").unwrap();
    assert_eq!(chain.base_joint, Some(root));
    let mut q = free_root_start(&m);
    let i = m.joint(root).unwrap().q_index;
    let r = Quat::from_euler_angles(0.3, -0.4, 0.5);
    q[i + 3..i + 7].copy_from_slice(&[r.i, r.j, r.k, r.w]);
    let mut ws = Workspace::new(&m);
    forward_kinematics(&m, &q, &mut ws).unwrap();
    let mut j = nalgebra::DMatrix::zeros(0, 0);
    chain_jacobian(&m, &ws, &q, &chain, &mut j).unwrap();
    let fd = chain_jacobian_fd(&m, &q, &chain, 1e-6).unwrap();
    assert!((&j - &fd).amax() < 1e-6, "{j} vs {fd}");
    // The held translation columns are zero; the rotation columns are not.
    assert_eq!(j.columns(0, 3).amax(), 0.0);
    assert!(j.columns(3, 3).amax() > 0.1);
}

#[test]
fn the_base_frame_itself_turns_to_an_orientation_but_no_position_moves_it() {
    let m = humanoid();
    let base = m.frame("lShoulder").unwrap();
    let shoulder = m.joint_id("lShoulder").unwrap();
    // A position (or pose) goal on the base: nothing can move it, in either mode.
    for hold in [BaseHold::Position, BaseHold::Pose] {
        for target in [
            Target::Position(Vec3::new(0.0, 1.0, 0.0)),
            Target::Pose(Iso3::translation(0.0, 1.0, 0.0)),
        ] {
            let e =
                Problem::with_base_hold(&m, base, vec![Goal::new(base, target)], options(), hold);
            assert!(
                matches!(e, Err(sinew::solver::SolveError::NoJoints { .. })),
                "{e:?}"
            );
        }
    }
    // An orientation goal on the base: its own rotation serves it, its position stays.
    let r = Quat::from_euler_angles(0.4, -0.2, 0.3);
    let p = Problem::new(
        &m,
        base,
        vec![Goal::new(base, Target::Orientation(r))],
        options(),
    )
    .unwrap();
    for (name, mut solver) in solvers() {
        if name == "two-bone" {
            continue; // one joint is no limb of two bones
        }
        let (rep, _, start, end) = solve(&m, solver.as_mut(), &p, &m.neutral());
        assert_eq!(rep.status, Status::Converged, "{name}");
        let got = end.joint_pose(shoulder).unwrap();
        assert!(angle_of(&(got.rotation * r.inverse())) <= p.options.orientation_tolerance);
        let moved = (got.translation.vector
            - start.joint_pose(shoulder).unwrap().translation.vector)
            .norm();
        assert!(moved < 1e-9, "{name}: {moved}");
    }
}
