//! The solver policy: `solver::Auto` chooses two-bone, the arm solver or Levenberg-Marquardt as
//! its docs say, falls back when the first choice refuses or misses, reaches the targets (checked
//! by forward kinematics of the returned pose) and allocates nothing after the first solve; and
//! `solver::PriorThenGoals` keeps to the iteration limit and meets the goals.

use sinew::io::bvh::{BvhOptions, load_bvh};
use sinew::io::urdf::{UrdfOptions, load_urdf};
use sinew::kinematics::{Workspace, forward_kinematics};
use sinew::math::{Iso3, Real, Vec3, angle_of};
use sinew::model::{JointKind, JointLimit, Model, ModelBuilder};
use sinew::prior::{PosePrior, PriorTask, PriorThenGoals};
use sinew::solver::{Auto, AutoChoice, Problem, SolveOptions, SolveReport, Solver, Status};
use sinew::task::goal::{Goal, Target};
use sinew_testkit::alloc::allocs_here;
use std::path::{Path, PathBuf};

#[global_allocator]
static GLOBAL: sinew_testkit::alloc::Counting = sinew_testkit::alloc::Counting;

fn data(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data")
        .join(rel)
}

fn humanoid() -> sinew::io::bvh::Bvh {
    load_bvh(&data("bvh/games105_walk60.bvh"), &BvhOptions::default()).unwrap()
}

fn panda() -> Model {
    load_urdf(&data("urdf/franka_panda.urdf"), &UrdfOptions::default())
        .unwrap()
        .model
}

/// The Panda at these seven arm joint values (the gripper at its lower limit).
fn panda_at(m: &Model, arm: [Real; 7]) -> Vec<Real> {
    let mut q = m.neutral();
    m.clamp_to_limits(&mut q).unwrap();
    for (j, x) in m
        .joints()
        .iter()
        .filter(|j| matches!(j.kind, JointKind::Revolute { .. }))
        .zip(arm)
    {
        q[j.q_index] = x;
    }
    q
}

/// The pose of frame `f` at `q`.
fn pose_at(m: &Model, q: &[Real], f: sinew::model::FrameId) -> Iso3 {
    let mut ws = Workspace::new(m);
    forward_kinematics(m, q, &mut ws).unwrap();
    ws.frame_pose(m, f).unwrap()
}

/// A configuration inside the Panda's limits, and one near it.
/// One goal on the panda's `tool` frame from its base link, default options.
fn panda_problem(m: &Model, tool: sinew::model::FrameId, target: Target) -> Problem {
    Problem::new(
        m,
        m.frame("panda_link0").unwrap(),
        vec![Goal::new(tool, target)],
        SolveOptions::default(),
    )
    .unwrap()
}

const PANDA_A: [Real; 7] = [0.4, -0.3, 0.2, -1.9, 0.3, 1.6, 0.5];
const PANDA_B: [Real; 7] = [0.6, -0.1, 0.0, -1.6, 0.5, 1.9, 0.3];

/// hip (ball) -> knee (hinge about x) -> ankle frame: a two-bone leg of 0.45 m and 0.4 m. With
/// `hinge_hip`, the hip is a hinge too (two-bone refuses a hinge as the upper joint).
fn leg(hinge_hip: bool, knee_limit: JointLimit) -> Model {
    let mut b = ModelBuilder::new(if hinge_hip { "hinge-leg" } else { "leg" });
    b.joint(
        "pelvis",
        None,
        JointKind::Fixed,
        Iso3::translation(0.0, 1.0, 0.0),
    );
    let hip = if hinge_hip {
        JointKind::Revolute {
            axis: Vec3::x_axis(),
        }
    } else {
        JointKind::Spherical
    };
    b.joint("hip", Some("pelvis"), hip, Iso3::translation(0.1, 0.0, 0.0));
    b.joint_with_limit(
        "knee",
        Some("hip"),
        JointKind::Revolute {
            axis: Vec3::x_axis(),
        },
        Iso3::translation(0.0, -0.45, 0.0),
        knee_limit,
    );
    b.frame("ankle", Some("knee"), Iso3::translation(0.0, -0.4, 0.0));
    b.finish().unwrap()
}

/// Every goal's error at forward kinematics of `q`: the largest position and angle error.
fn fk_errors(model: &Model, problem: &Problem, q: &[Real]) -> (Real, Real) {
    let mut ws = Workspace::new(model);
    forward_kinematics(model, q, &mut ws).unwrap();
    let (mut p, mut o) = (0.0 as Real, 0.0 as Real);
    for g in problem.goals() {
        let x = ws.frame_pose(model, g.frame).unwrap();
        if let Some(t) = g.target.position() {
            p = p.max((t - x.translation.vector).norm());
        }
        if let Some(r) = g.target.orientation() {
            o = o.max(angle_of(&(r * x.rotation.inverse())));
        }
    }
    (p, o)
}

/// Solves with a fresh `Auto`, checks the report against forward kinematics and the tolerance,
/// and returns the solver used, whether it fell back, and the report.
fn solve_auto(
    auto: &mut Auto,
    model: &Model,
    problem: &Problem,
    q: &mut [Real],
) -> (AutoChoice, bool, SolveReport) {
    let mut ws = Workspace::new(model);
    let r = auto.solve(model, problem, &mut ws, q).unwrap();
    let (p, o) = fk_errors(model, problem, q);
    assert!(
        (p - r.position_error).abs() <= 1e-9 && (o - r.orientation_error).abs() <= 1e-9,
        "the report's errors ({}, {}) are those of the pose returned ({p}, {o})",
        r.position_error,
        r.orientation_error
    );
    (auto.used().unwrap(), auto.fell_back(), r)
}

fn assert_reached(model: &Model, problem: &Problem, q: &[Real]) {
    let (p, o) = fk_errors(model, problem, q);
    let opts = &problem.options;
    assert!(
        p <= opts.position_tolerance && o <= opts.orientation_tolerance,
        "forward kinematics: {p} m, {o} rad off the targets"
    );
}

#[test]
fn a_two_bone_leg_takes_two_bone() {
    let m = leg(false, JointLimit::None);
    let target = Vec3::new(0.2, 0.35, 0.3);
    let p = Problem::from_names(&m, "pelvis", &[("ankle", Target::Position(target))]).unwrap();
    let mut q = m.neutral();
    let (used, fell_back, r) = solve_auto(&mut Auto::new(), &m, &p, &mut q);
    assert_eq!((used, fell_back), (AutoChoice::TwoBone, false));
    assert_eq!(used.name(), "two-bone");
    assert_eq!(r.status, Status::Converged);
    assert_reached(&m, &p, &q);
}

#[test]
fn a_urdf_arm_with_one_pose_goal_takes_the_arm_solver() {
    let m = panda();
    let tool = m.frame("panda_hand_tcp").unwrap();
    // The tool pose of a configuration inside the limits, from the rest pose.
    let target = pose_at(&m, &panda_at(&m, PANDA_A), tool);
    let p = panda_problem(&m, tool, Target::Pose(target));
    let mut q = m.neutral();
    m.clamp_to_limits(&mut q).unwrap();
    let (used, fell_back, r) = solve_auto(&mut Auto::new(), &m, &p, &mut q);
    assert_eq!((used, fell_back), (AutoChoice::Arm, false));
    assert_eq!(r.status, Status::Converged);
    assert_reached(&m, &p, &q);
    // A position goal alone is not for the arm solver: plain Levenberg-Marquardt (a robot has
    // no ball joint, so no posture pull).
    let p = panda_problem(&m, tool, Target::Position(target.translation.vector));
    let mut q = m.neutral();
    m.clamp_to_limits(&mut q).unwrap();
    let (used, fell_back, r) = solve_auto(&mut Auto::new(), &m, &p, &mut q);
    assert_eq!((used, fell_back), (AutoChoice::Lm, false));
    assert_eq!(r.status, Status::Converged);
    assert_reached(&m, &p, &q);
}

#[test]
fn the_humanoid_with_several_goals_takes_lm_with_the_posture_pull() {
    let bvh = humanoid();
    let m = &bvh.model;
    let p = Problem::from_names(
        m,
        "lToeJoint_end",
        &[
            ("lWrist_end", Target::Position(Vec3::new(0.5, 0.5, 0.5))),
            ("rWrist_end", Target::Position(Vec3::new(0.0, 0.5, 0.5))),
        ],
    )
    .unwrap();
    let mut q = m.neutral();
    let (used, fell_back, r) = solve_auto(&mut Auto::new(), m, &p, &mut q);
    assert_eq!((used, fell_back), (AutoChoice::LmPosture, false));
    assert!(used.pulls_posture());
    assert_eq!(used.name(), "lm");
    assert_eq!(r.status, Status::Converged);
    assert_reached(m, &p, &q);
    // From a clip frame too, and one goal to an End Site (the wrist makes a third bone).
    let p = Problem::from_names(
        m,
        "RootJoint",
        &[("lWrist_end", Target::Position(Vec3::new(0.5, 0.75, 0.5)))],
    )
    .unwrap();
    let mut q = bvh.clip.frames[40].clone();
    let (used, _, r) = solve_auto(&mut Auto::new(), m, &p, &mut q);
    assert_eq!(used, AutoChoice::LmPosture);
    assert_eq!(r.status, Status::Converged);
    assert_reached(m, &p, &q);
}

#[test]
fn a_limb_two_bone_refuses_falls_back_to_lm() {
    // Two moving joints, but the upper one a hinge: two-bone refuses it.
    let m = leg(true, JointLimit::None);
    // In the hinges' plane (x = 0.1), within reach.
    let target = Vec3::new(0.1, 0.4, 0.5);
    let p = Problem::from_names(&m, "pelvis", &[("ankle", Target::Position(target))]).unwrap();
    let mut ws = Workspace::new(&m);
    forward_kinematics(&m, &m.neutral(), &mut ws).unwrap();
    assert_eq!(
        Auto::choose(&m, &p, &ws).unwrap(),
        (AutoChoice::TwoBone, Some(AutoChoice::Lm)),
        "the shape is a two-bone limb"
    );
    let mut auto = Auto::new();
    for k in 0..2 {
        let mut q = m.neutral();
        let (used, fell_back, r) = solve_auto(&mut auto, &m, &p, &mut q);
        assert_eq!((used, fell_back), (AutoChoice::Lm, true), "solve {k}");
        assert_eq!(r.status, Status::Converged);
        assert_reached(&m, &p, &q);
    }
    // A chain of two ball joints running up from a planted toe: two-bone refuses that too.
    let bvh = humanoid();
    let h = &bvh.model;
    // The knee turned 0.3 rad about the ankle: the ankle alone reaches it.
    let mut ws = Workspace::new(h);
    forward_kinematics(h, &h.neutral(), &mut ws).unwrap();
    let ankle = ws
        .joint_pose(h.joint_id("lAnkle").unwrap())
        .unwrap()
        .translation
        .vector;
    let knee = ws
        .joint_pose(h.joint_id("lKnee").unwrap())
        .unwrap()
        .translation
        .vector;
    let turn = sinew::math::Quat::from_axis_angle(&Vec3::x_axis(), 0.3);
    let target = ankle + turn * (knee - ankle);
    let p =
        Problem::from_names(h, "lToeJoint_end", &[("lKnee", Target::Position(target))]).unwrap();
    assert_eq!(p.chains()[0].joints.len(), 2, "toe and ankle");
    let mut q = h.neutral();
    let (used, fell_back, r) = solve_auto(&mut Auto::new(), h, &p, &mut q);
    assert_eq!((used, fell_back), (AutoChoice::LmPosture, true));
    assert_eq!(r.status, Status::Converged);
    assert_reached(h, &p, &q);
}

#[test]
fn an_arm_solve_that_misses_falls_back_to_lm() {
    let m = panda();
    let tool = m.frame("panda_hand_tcp").unwrap();
    let target = pose_at(&m, &panda_at(&m, PANDA_B), tool);
    let p = panda_problem(&m, tool, Target::Pose(target));
    // One attempt of one iteration from the start itself (not from the closed form, which
    // would reach it at once): the arm solver cannot get there; LM then does.
    let mut auto = Auto::new();
    auto.arm_options.max_attempts = 1;
    auto.arm_options.iterations_per_attempt = 1;
    auto.arm_options.analytic_seed = false;
    let mut q = panda_at(&m, PANDA_A);
    let (used, fell_back, r) = solve_auto(&mut auto, &m, &p, &mut q);
    assert_eq!((used, fell_back), (AutoChoice::Lm, true));
    assert_eq!(r.status, Status::Converged);
    assert!(r.iterations >= 2, "the report counts both solves");
    assert_reached(&m, &p, &q);
}

#[test]
fn an_unreachable_two_bone_target_is_kept_without_a_fallback() {
    let m = leg(false, JointLimit::None);
    // 2 m from the hip; the leg reaches 0.85 m.
    let target = Vec3::new(0.1, -1.0, 0.0);
    let p = Problem::from_names(&m, "pelvis", &[("ankle", Target::Position(target))]).unwrap();
    let mut q = m.neutral();
    let (used, fell_back, r) = solve_auto(&mut Auto::new(), &m, &p, &mut q);
    assert_eq!((used, fell_back), (AutoChoice::TwoBone, false));
    assert_eq!(r.status, Status::Unreachable);
    // The leg stretched straight at the target: the closest reach, 2 - 0.85 m short.
    let (e, _) = fk_errors(&m, &p, &q);
    assert!((e - (2.0 - 0.85)).abs() < 1e-9, "{e}");
}

#[test]
fn auto_allocates_nothing_after_the_first_solve() {
    let leg_model = leg(false, JointLimit::None);
    let hinge_leg = leg(true, JointLimit::None);
    let bvh = humanoid();
    let h = &bvh.model;
    let arm = panda();
    let tool = arm.frame("panda_hand_tcp").unwrap();
    let q0 = panda_at(&arm, PANDA_A);
    let near = |t: Real| {
        let mut v = PANDA_A;
        for (x, y) in v.iter_mut().zip(PANDA_B) {
            *x += t * (y - *x);
        }
        Target::Pose(pose_at(&arm, &panda_at(&arm, v), tool))
    };
    let cases: Vec<(&Model, Problem, Vec<Real>, Target, AutoChoice)> = vec![
        (
            &leg_model,
            Problem::from_names(
                &leg_model,
                "pelvis",
                &[("ankle", Target::Position(Vec3::new(0.2, 0.35, 0.3)))],
            )
            .unwrap(),
            leg_model.neutral(),
            Target::Position(Vec3::new(0.25, 0.4, 0.2)),
            AutoChoice::TwoBone,
        ),
        (
            &hinge_leg,
            Problem::from_names(
                &hinge_leg,
                "pelvis",
                &[("ankle", Target::Position(Vec3::new(0.1, 0.4, 0.5)))],
            )
            .unwrap(),
            hinge_leg.neutral(),
            Target::Position(Vec3::new(0.1, 0.45, 0.4)),
            AutoChoice::Lm,
        ),
        (
            h,
            Problem::from_names(
                h,
                "lToeJoint_end",
                &[
                    ("lWrist_end", Target::Position(Vec3::new(0.5, 0.5, 0.5))),
                    ("rWrist_end", Target::Position(Vec3::new(0.0, 0.5, 0.5))),
                ],
            )
            .unwrap(),
            h.neutral(),
            Target::Position(Vec3::new(0.45, 0.55, 0.5)),
            AutoChoice::LmPosture,
        ),
        (
            &arm,
            panda_problem(&arm, tool, near(0.3)),
            q0.clone(),
            near(0.5),
            AutoChoice::Arm,
        ),
    ];
    for (m, mut p, start, next, expected) in cases {
        let mut auto = Auto::new();
        let mut ws = Workspace::new(m);
        let mut q = start.clone();
        auto.solve(m, &p, &mut ws, &mut q).unwrap();
        assert_eq!(auto.used(), Some(expected));
        p.set_target(0, next).unwrap();
        q.copy_from_slice(&start);
        let before = allocs_here();
        let r = auto.solve(m, &p, &mut ws, &mut q).unwrap();
        let n = allocs_here() - before;
        assert_eq!(n, 0, "{expected:?}: {n} allocations in the second solve");
        assert_eq!(auto.used(), Some(expected));
        assert_eq!(r.status, Status::Converged, "{expected:?}");
        assert_reached(m, &p, &q);
    }
}

#[test]
fn auto_chooses_again_for_another_problem() {
    let m = leg(false, JointLimit::None);
    let mut auto = Auto::new();
    let target = Vec3::new(0.2, 0.35, 0.3);
    let p = Problem::from_names(&m, "pelvis", &[("ankle", Target::Position(target))]).unwrap();
    let mut q = m.neutral();
    solve_auto(&mut auto, &m, &p, &mut q);
    assert_eq!(auto.used(), Some(AutoChoice::TwoBone));
    // The same frame with a pose goal is no two-bone problem (and no arm one: the hip is a
    // ball joint): LM with the posture pull.
    let p = Problem::from_names(
        &m,
        "pelvis",
        &[(
            "ankle",
            Target::Pose(Iso3::translation(target.x, target.y, target.z)),
        )],
    )
    .unwrap();
    let mut q = m.neutral();
    let (used, _, _) = solve_auto(&mut auto, &m, &p, &mut q);
    assert_eq!(used, AutoChoice::LmPosture);
}

#[test]
fn prior_then_goals_keeps_to_the_iterations_and_meets_the_goals() {
    let bvh = humanoid();
    let m = &bvh.model;
    let prior = PosePrior::load(&data("priors/humanoid_gmm.json")).unwrap();
    // A target far from every trained pose: the hand high above and behind the head.
    for (k, target) in [
        (100, Vec3::new(0.3, 1.7, 0.0)),
        (40, Vec3::new(0.4, 1.2, 0.5)),
    ] {
        let mut p =
            Problem::from_names(m, "RootJoint", &[("lWrist_end", Target::Position(target))])
                .unwrap();
        p.options.max_iterations = k;
        let task = PriorTask::new(&prior, m, 1e-6).unwrap();
        PriorThenGoals::cover(m, &mut p, task.features()).unwrap();
        let mut solver = PriorThenGoals::new(m, &p, task, PriorThenGoals::DEFAULT_RULE).unwrap();
        let mut q = bvh.clip.frames[0].clone();
        let mut ws = Workspace::new(m);
        let r = solver.solve(m, &p, &mut ws, &mut q).unwrap();
        assert!(
            r.iterations <= k,
            "{} iterations for a limit of {k}",
            r.iterations
        );
        let (e, _) = fk_errors(m, &p, &q);
        assert!((e - r.position_error).abs() <= 1e-9);
        assert_eq!(r.status, Status::Converged, "{target:?}: {r:?}");
        assert_reached(m, &p, &q);
    }
}
