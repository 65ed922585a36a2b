//! The clearance constraints allocate nothing per solve once the solver's buffers are sized.

use sinew::collision::{CapsuleSet, Clearance, ClearanceOptions};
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
fn solves_with_clearance_allocate_nothing() {
    let xml = include_str!("../../../data/urdf/unitree_g1_29dof.urdf");
    let model = parse_urdf(xml, &UrdfOptions::default()).unwrap().model;
    let set = CapsuleSet::from_urdf(&model, xml).unwrap();
    let base = model.frame("pelvis").unwrap();
    let hand = model.frame("left_rubber_hand").unwrap();
    let foot = model.frame("left_ankle_roll_link").unwrap();
    let mut g = Goal::new(hand, Target::Position(Vec3::new(0.0, -0.12, 0.25)));
    g.priority = 1;
    let mut f = Goal::new(foot, Target::Position(Vec3::new(0.05, 0.12, -0.9)));
    f.priority = 1;
    let mut p = Problem::new(&model, base, vec![g, f], SolveOptions::default()).unwrap();
    let opts = ClearanceOptions {
        ground: -0.75,
        ..Default::default()
    };
    let c = Clearance::new(&model, &p, &set, &[foot], opts).unwrap();
    p.add_task(&model, sinew::task::AnyTask::Other(Arc::new(c)))
        .unwrap();
    let mut s = Differential::new(StepRule::LevenbergMarquardt { lambda0: 1e-3 });
    let mut ws = Workspace::new(&model);
    let mut q = model.neutral();
    forward_kinematics(&model, &q, &mut ws).unwrap();
    s.solve(&model, &p, &mut ws, &mut q).unwrap();
    let q0 = model.neutral();
    let n = allocations(|| {
        for k in 0..20 {
            let t = Vec3::new(0.01 * k as f64, -0.12, 0.25);
            p.set_target(0, Target::Position(t)).unwrap();
            q.copy_from_slice(&q0);
            s.solve(&model, &p, &mut ws, &mut q).unwrap();
        }
    });
    assert_eq!(n, 0, "allocated {n} times");
}
