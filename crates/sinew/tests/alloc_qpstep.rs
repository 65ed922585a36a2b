//! The self-collision QP step allocates (almost) nothing once its solvers are built: a solve on
//! the G1 whose hand is pulled into its chest with the capsule pairs as hard constraints takes
//! constrained steps, and after a warm-up solve further solves allocate at most one block per
//! constrained step: `clarabel`'s `solve` makes one itself on every call (its timers, a tree
//! of hash maps: the map under "IP iteration" is dropped by the reset at the start of each
//! call and made again by its first sub-timer). Building a solver per step, as before, made
//! about 150 per step.

use sinew::collision::{CapsuleSet, Clearance, ClearanceOptions, HardPairs};
use sinew::io::urdf::{UrdfOptions, parse_urdf};
use sinew::kinematics::{Workspace, forward_kinematics};
use sinew::math::Vec3;
use sinew::solver::{Differential, Problem, SolveOptions, Solver, StepRule};
use sinew::task::goal::{Goal, Target};
use sinew_testkit::alloc::allocations;
use std::sync::Arc;

#[global_allocator]
static GLOBAL: sinew_testkit::alloc::Counting = sinew_testkit::alloc::Counting;

#[test]
fn constrained_steps_allocate_nothing_after_a_warm_up() {
    warm_steps_allocate_once(StepRule::LevenbergMarquardt { lambda0: 1e-3 });
}

/// The pseudoinverse step has no quadratic model of its own: a step that would cut into the
/// chest is replaced by the nearest one that does not, by the same solver.
#[test]
fn projected_steps_allocate_nothing_after_a_warm_up() {
    warm_steps_allocate_once(StepRule::Pseudoinverse { cutoff: 1e-6 });
}

fn warm_steps_allocate_once(rule: StepRule) {
    let xml = include_str!("../../../data/urdf/unitree_g1_29dof.urdf");
    let model = parse_urdf(xml, &UrdfOptions::default()).unwrap().model;
    let set = CapsuleSet::from_urdf(&model, xml).unwrap();
    let base = model.frame("pelvis").unwrap();
    let hand = model.frame("left_rubber_hand").unwrap();
    // One priority level: the rule's step with hard constraints.
    let g = Goal::new(hand, Target::Position(Vec3::new(0.0, -0.12, 0.25)));
    let opts = SolveOptions {
        max_iterations: 60,
        ..SolveOptions::default()
    };
    let mut p = Problem::new(&model, base, vec![g], opts).unwrap();
    let hard = HardPairs {
        near: 0.005,
        buffer: 0.001,
    };
    // No penalty rows: only the hard constraints keep the hand out.
    let rows = ClearanceOptions {
        weight: 0.0,
        ..ClearanceOptions::default()
    };
    let c = Clearance::new(&model, &p, &set, &[], rows)
        .and_then(|c| c.with_hard_pairs(Some(hard)))
        .unwrap();
    p.add_task(&model, sinew::task::AnyTask::Other(Arc::new(c)))
        .unwrap();
    let mut s = Differential::new(rule);
    let mut ws = Workspace::new(&model);
    let q0 = model.neutral();
    let mut q = q0.clone();
    forward_kinematics(&model, &q, &mut ws).unwrap();
    let targets: Vec<Vec3> = (0..12)
        .map(|k| Vec3::new(0.005 * k as f64, -0.12, 0.25))
        .collect();
    let mut run = |p: &mut Problem, s: &mut Differential, q: &mut Vec<f64>| {
        for t in &targets {
            p.set_target(0, Target::Position(*t)).unwrap();
            q.copy_from_slice(&q0);
            s.solve(&model, p, &mut ws, q).unwrap();
        }
    };
    // Warm-up: the same solves once (the solvers are built for the most constraints seen).
    run(&mut p, &mut s, &mut q);
    let before = s.constrained_steps().0;
    let n = allocations(|| run(&mut p, &mut s, &mut q));
    let steps = s.constrained_steps().0 - before;
    println!("{rule:?}: {n} allocations over {steps} constrained steps");
    assert!(steps > 20, "only {steps} constrained steps");
    // Every step here is one `clarabel` solve (no start overlaps: no elastic second solve).
    assert!(n <= steps, "{n} allocations over {steps} constrained steps");
}
