//! Hard constraints are kept by the step of every rule and priority level, not only by the
//! damped least-squares rules on one level: a planar two-link arm whose tip is pulled into a
//! wall by a goal beyond it slides along the wall to the point of it nearest the goal, instead
//! of stopping where it first touched it, and never enters it. Checked independently: the tip
//! from the joint angles by plane trigonometry, the wall as the line it is.

use sinew::collision::{Capsule, CapsuleSet, Clearance, ClearanceOptions, HardPairs};
use sinew::io::urdf::{UrdfOptions, parse_urdf};
use sinew::kinematics::{Workspace, forward_kinematics};
use sinew::math::{Real, Vec3};
use sinew::solver::{Differential, Problem, SolveOptions, Solver, Status, StepRule};
use sinew::task::goal::{Goal, Target};
use sinew::task::{AnyTask, Posture};
use std::sync::Arc;

/// Two revolute joints about z, links of 0.5, the tip at the end of the second.
const ARM: &str = r#"<robot name="wall">
  <link name="base"/><link name="l1"/><link name="l2"/><link name="tip"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.1" upper="3.1" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.5 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.1" upper="3.1" effort="1" velocity="1"/></joint>
  <joint name="t" type="fixed"><parent link="l2"/><child link="tip"/><origin xyz="0.5 0 0"/></joint>
</robot>"#;

const L1: Real = 0.5;
const L2: Real = 0.5;
/// The wall: a capsule along x (from -2 to 2) at this height in the arm's plane, this thick;
/// the tip a ball of radius `R_TIP`. The tip is clear of the wall while its height is at most
/// `WALL_Y - R_WALL - R_TIP` (0.6).
const WALL_Y: Real = 0.67;
const R_WALL: Real = 0.05;
const R_TIP: Real = 0.02;
const LIMIT_Y: Real = WALL_Y - R_WALL - R_TIP;
/// The goal, above the wall's near face.
const GOAL: (Real, Real) = (0.2, 0.9);
/// The start: the tip at (0.788, 0.539), below the wall, to the right of the goal.
const START: [Real; 2] = [0.3, 0.6];
/// Pairs closer than this are in contact for the step (its linearisation), held at least the
/// buffer apart.
const NEAR: Real = 0.01;
const BUFFER: Real = 0.001;

/// The tip of the arm at `q`, by plane trigonometry.
fn tip(q: &[Real]) -> (Real, Real) {
    (
        L1 * q[0].cos() + L2 * (q[0] + q[1]).cos(),
        L1 * q[0].sin() + L2 * (q[0] + q[1]).sin(),
    )
}

/// The point of the wall's near face (the line `y = LIMIT_Y`) nearest the goal, which the
/// arm reaches (its distance from the base, 0.63, is within the reach 0..1): the tip's best
/// place with the wall in the way.
fn best_reachable() -> (Real, Real) {
    let p = (GOAL.0, LIMIT_Y);
    let r = (p.0 * p.0 + p.1 * p.1).sqrt();
    assert!(r < L1 + L2 && r > (L1 - L2).abs());
    p
}

/// How the solve is set up: one level, or the goal first and a posture after it.
#[derive(Clone, Copy, Debug)]
enum Levels {
    One,
    GoalThenPosture,
}

/// Solves from `START` with `rule` for at most `iterations` iterations, no escapes (the step
/// alone must slide); the pose and the report.
fn solve(rule: StepRule, levels: Levels, iterations: usize) -> (Vec<Real>, Status) {
    let model = parse_urdf(ARM, &UrdfOptions::default()).unwrap().model;
    let f = |n: &str| model.frame(n).unwrap();
    let set = CapsuleSet {
        capsules: vec![
            Capsule {
                name: "wall".into(),
                frame: f("base"),
                a: Vec3::new(-2.0, WALL_Y, 0.0),
                b: Vec3::new(2.0, WALL_Y, 0.0),
                radius: R_WALL,
            },
            Capsule {
                name: "tip".into(),
                frame: f("tip"),
                a: Vec3::zeros(),
                b: Vec3::zeros(),
                radius: R_TIP,
            },
        ],
        pairs: vec![(0, 1)],
        left_out: Vec::new(),
    };
    let goal = Goal::new(f("tip"), Target::Position(Vec3::new(GOAL.0, GOAL.1, 0.0)));
    let opts = SolveOptions {
        max_iterations: iterations,
        ..SolveOptions::default()
    };
    let mut problem = Problem::new(&model, f("base"), vec![goal], opts).unwrap();
    // No penalty rows: the hard pair alone keeps the tip out.
    let rows = ClearanceOptions {
        weight: 0.0,
        ..ClearanceOptions::default()
    };
    let hard = HardPairs {
        near: NEAR,
        buffer: BUFFER,
    };
    let c = Clearance::new(&model, &problem, &set, &[], rows)
        .and_then(|c| c.with_hard_pairs(Some(hard)))
        .unwrap();
    problem
        .add_task(&model, AnyTask::Other(Arc::new(c)))
        .unwrap();
    if let Levels::GoalThenPosture = levels {
        let posture = Posture::new(&model, &START, 0.1).unwrap().with_priority(1);
        problem.add_task(&model, AnyTask::Posture(posture)).unwrap();
    }
    let mut solver = Differential::new(rule);
    solver.escapes = 0;
    let mut ws = Workspace::new(&model);
    let mut q = START.to_vec();
    forward_kinematics(&model, &q, &mut ws).unwrap();
    let report = solver.solve(&model, &problem, &mut ws, &mut q).unwrap();
    (q, report.status)
}

/// The solve slides to the best reachable point and stays out of the wall all the way (the
/// result after every iteration count).
fn slides(rule: StepRule, levels: Levels) {
    // The case: the start is clear, the straight pull toward the goal meets the wall's face
    // about 0.49 from the best reachable point.
    let (sx, sy) = tip(&START);
    assert!(sy < LIMIT_Y);
    let at = (LIMIT_Y - sy) / (GOAL.1 - sy);
    let touch = sx + at * (GOAL.0 - sx);
    let best = best_reachable();
    assert!((touch - best.0).abs() > 0.4, "{touch}");
    let (q, status) = solve(rule, levels, 200);
    let (x, y) = tip(&q);
    // Clear of the wall (the capsule distance is the height below its face)...
    assert!(
        y <= LIMIT_Y + 1e-9,
        "{rule:?} {levels:?}: the tip is at {y}, in the wall"
    );
    // ...and at its best reachable point, to within the contact band (the step holds the pair
    // between its buffer and `NEAR` apart once in contact).
    let off = ((x - best.0).powi(2) + (y - best.1).powi(2)).sqrt();
    println!("{rule:?} {levels:?}: ({x}, {y}), {off} from the best reachable point ({status:?})");
    assert!(
        off <= NEAR,
        "{rule:?} {levels:?}: the tip stopped at ({x}, {y}), {off} from ({}, {}) ({status:?})",
        best.0,
        best.1
    );
    for iterations in 1..60 {
        let (q, _) = solve(rule, levels, iterations);
        let y = tip(&q).1;
        assert!(
            y <= LIMIT_Y + 1e-9,
            "{rule:?} {levels:?}, {iterations} iterations: the tip is at {y}, in the wall"
        );
    }
}

#[test]
fn the_pseudoinverse_step_slides_along_a_wall() {
    slides(StepRule::Pseudoinverse { cutoff: 1e-6 }, Levels::One);
}

#[test]
fn selectively_damped_steps_slide_along_a_wall() {
    slides(
        StepRule::Sdls {
            gamma_max: std::f64::consts::FRAC_PI_4,
        },
        Levels::One,
    );
}

#[test]
fn a_goal_before_a_posture_slides_along_a_wall() {
    // Two priority levels: the goal at 0 (the wall's rows, weightless, with it), the posture
    // at 1, each step by damped least squares level after level.
    slides(StepRule::Dls { lambda: 0.05 }, Levels::GoalThenPosture);
}

#[test]
fn pseudoinverse_levels_slide_along_a_wall() {
    slides(
        StepRule::Pseudoinverse { cutoff: 1e-6 },
        Levels::GoalThenPosture,
    );
}
