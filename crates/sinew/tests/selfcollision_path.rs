//! A hard capsule pair is kept along a step's whole path, not only at its end: a link that
//! one step would carry wholly past a post (clear of it before and after) stops at the post.
//! Checked independently: the pair's distance from the joint angle by plane geometry.

use sinew::collision::{Capsule, CapsuleSet, Clearance, ClearanceOptions, HardPairs};
use sinew::io::urdf::{UrdfOptions, parse_urdf};
use sinew::kinematics::{Workspace, forward_kinematics};
use sinew::math::{Real, Vec3};
use sinew::solver::{Differential, Problem, SolveOptions, Solver, StepRule};
use sinew::task::goal::{Goal, Target};
use std::sync::Arc;

const ARM: &str = r#"<robot name="post">
  <link name="base"/><link name="l1"/><link name="tip"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.1" upper="3.1" effort="1" velocity="1"/></joint>
  <joint name="t" type="fixed"><parent link="l1"/><child link="tip"/><origin xyz="1 0 0"/></joint>
</robot>"#;

/// The post's angle about the joint, its distance from it, the radii.
const POST_ANGLE: Real = 0.26; // 15 degrees
const POST_AT: Real = 0.5;
const R_POST: Real = 0.02;
const R_LINK: Real = 0.02;

/// The pair's distance with the link at angle `t`: the post (vertical, through the plane at
/// `POST_AT` along `POST_ANGLE`) against the segment from 0.1 to 1.0 along the link, in the
/// plane of the motion.
fn distance(t: Real) -> Real {
    let p = (POST_AT * POST_ANGLE.cos(), POST_AT * POST_ANGLE.sin());
    let (ux, uy) = (t.cos(), t.sin());
    let s = (p.0 * ux + p.1 * uy).clamp(0.1, 1.0);
    ((p.0 - s * ux).powi(2) + (p.1 - s * uy).powi(2)).sqrt() - R_POST - R_LINK
}

/// Solves for the tip at 120 degrees from a start at 0 with the largest step 0.5 rad (so the
/// first step, clear at both ends, would pass the post), and returns the joint angle and the
/// trials the guard shortened.
fn swing() -> (Real, usize) {
    let (t, guarded, _) = swing_with(0, 1, 100);
    (t, guarded)
}

/// [`swing`] with `escapes` escapes from the stall at the post (their perturbations drawn from
/// `seed`) and at most `iterations` iterations; also the escapes made.
fn swing_with(escapes: usize, seed: u64, iterations: usize) -> (Real, usize, usize) {
    let model = parse_urdf(ARM, &UrdfOptions::default()).unwrap().model;
    let f = |n: &str| model.frame(n).unwrap();
    let post = Vec3::new(POST_AT * POST_ANGLE.cos(), POST_AT * POST_ANGLE.sin(), 0.0);
    let set = CapsuleSet {
        capsules: vec![
            Capsule {
                name: "post".into(),
                frame: f("base"),
                a: post - Vec3::z(),
                b: post + Vec3::z(),
                radius: R_POST,
            },
            Capsule {
                name: "link".into(),
                frame: f("l1"),
                a: Vec3::new(0.1, 0.0, 0.0),
                b: Vec3::new(1.0, 0.0, 0.0),
                radius: R_LINK,
            },
        ],
        pairs: vec![(0, 1)],
        left_out: Vec::new(),
    };
    let a = 120f64.to_radians();
    let goal = Goal::new(f("tip"), Target::Position(Vec3::new(a.cos(), a.sin(), 0.0)));
    let opts = SolveOptions {
        max_iterations: iterations,
        ..SolveOptions::default()
    };
    let mut problem = Problem::new(&model, f("base"), vec![goal], opts).unwrap();
    // No penalty rows: the hard pair alone.
    let rows = ClearanceOptions {
        weight: 0.0,
        ..ClearanceOptions::default()
    };
    let hard = HardPairs {
        near: 0.01,
        buffer: 0.001,
    };
    let c = Clearance::new(&model, &problem, &set, &[], rows)
        .and_then(|c| c.with_hard_pairs(Some(hard)))
        .unwrap();
    problem
        .add_task(&model, sinew::task::AnyTask::Other(Arc::new(c)))
        .unwrap();
    let mut solver = Differential::new(StepRule::LevenbergMarquardt { lambda0: 1e-3 });
    solver.max_step = 0.5;
    solver.escapes = escapes;
    solver.restart_seed = seed;
    let mut ws = Workspace::new(&model);
    let mut q = vec![0.0];
    forward_kinematics(&model, &q, &mut ws).unwrap();
    let report = solver.solve(&model, &problem, &mut ws, &mut q).unwrap();
    (q[0], solver.constrained_steps().1, report.escapes)
}

#[test]
fn the_first_step_would_pass_the_post_with_both_ends_clear() {
    // What makes the case: a step of 0.5 rad from 0 ends clear of the post, and the link's
    // path crosses it (the distance along the path goes below zero).
    assert!(distance(0.0) > 0.05 && distance(0.5) > 0.05);
    let deepest = (0..=1000)
        .map(|i| distance(0.5 * i as Real / 1000.0))
        .fold(Real::INFINITY, Real::min);
    assert!(deepest < -0.03, "{deepest}");
}

#[test]
fn a_link_stops_at_a_post_one_step_would_carry_it_past() {
    let (t, guarded) = swing();
    // The link stays on the start's side of the post, clear of it.
    assert!(t < POST_ANGLE, "the link went to {t} rad, past the post");
    assert!(distance(t) >= 0.0, "{}", distance(t));
    assert!(guarded > 0);
}

#[test]
fn escapes_from_the_stall_at_the_post_do_not_jump_past_it() {
    // Stalled against the post short of the goal, the solve escapes: the link is turned by a
    // random angle (up to 1 rad by the fourth escape) from the best pose, which would land it
    // past the post, nearer the goal, through the post. Every escape goes through the guard:
    // the link ends, and every best pose on the way (the result after each iteration count)
    // stays, on the start's side of the post and clear of it.
    let mut escaped = 0;
    for seed in 1..=8 {
        let (t, _, escapes) = swing_with(4, seed, 100);
        escaped += escapes;
        assert!(
            t < POST_ANGLE,
            "seed {seed}: the link went to {t} rad, past the post"
        );
        assert!(distance(t) >= 0.0, "seed {seed}: {}", distance(t));
        for iterations in 1..100 {
            let (t, _, _) = swing_with(4, seed, iterations);
            assert!(
                t < POST_ANGLE && distance(t) >= 0.0,
                "seed {seed}, {iterations} iterations: at {t} rad, {} from the post",
                distance(t)
            );
        }
    }
    // The case is one with escapes: the stall was left (or tried) with them.
    assert!(escaped > 0);
}
