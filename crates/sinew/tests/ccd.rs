//! CCD on built models: convergence rates on random reachable targets, unreachable targets,
//! joint limits, chains through the root, orientation goals, several effectors, bad input.

use proptest::prelude::*;
use sinew::kinematics::{Workspace, forward_kinematics};
use sinew::math::{Real, Rng, Vec3};
use sinew::solver::ccd::Ccd;
use sinew::solver::{Problem, SolveError, Solver, Status};
use sinew::task::goal::Target;
use sinew_testkit::chains::{
    Kinds, degenerate_chain_cases, limits_hold, on_ray, orientation_goals, random_chain,
    solve_body, success_rate,
};
use std::time::Duration;

#[test]
fn random_reachable_targets_converge() {
    for kinds in [Kinds::Ball, Kinds::Mixed, Kinds::Limb] {
        let (rate, mean, n) = success_rate(&mut Ccd::new(), kinds);
        println!(
            "CCD, {kinds:?} chains of 3-30 joints: {:.2}% of {n} converged to 1e-4 within 100 iterations, mean {mean:.1} iterations",
            100.0 * rate
        );
        // Unconstrained ball chains: every reachable target (a stationary point short of one is
        // a chain folded along the line to it, which the escapes bend out of). With hinges CCD
        // can stop in a local minimum; there each solve must end no worse than its start
        // (checked in `success_rate`).
        if let Kinds::Ball = kinds {
            assert_eq!(rate, 1.0, "{kinds:?}");
        }
    }
}

#[test]
fn random_reachable_targets_revolute_only() {
    // Hinges only, random axes: the short chains have few or no spare DOF, where CCD is known to
    // stall in local minima; every solve must end no worse than it started (checked in
    // `success_rate`), and the ones reported converged be within tolerance.
    let (rate, mean, n) = success_rate(&mut Ccd::new(), Kinds::Revolute);
    println!(
        "CCD, revolute chains of 3-30 joints: {:.2}% of {n} converged, mean {mean:.1} iterations",
        100.0 * rate
    );
}

#[test]
fn unreachable_target_stretches_the_chain_toward_it() {
    let mut rng = Rng::new(4);
    for seed in 0..10 {
        let m = random_chain(3 + seed as usize, seed, Kinds::Ball, false);
        let target = Vec3::new(rng.normal(), rng.normal(), rng.normal()).normalize() * 20.0;
        let mut p = Problem::from_names(&m, "base", &[("tip", Target::Position(target))]).unwrap();
        p.options.max_iterations = 5000;
        p.options.stall_ratio = 0.0;
        let mut ws = Workspace::new(&m);
        let mut q = m.random(seed);
        let r = Ccd::new().solve(&m, &p, &mut ws, &mut q).unwrap();
        assert_eq!(r.status, Status::Unreachable);
        assert!(on_ray(&m, &ws, &target, 1e-6), "seed {seed}: {r:?}");
        let reach = p.reach(0).unwrap();
        assert!((r.position_error - (20.0 - reach)).abs() < 1e-9);
    }
}

#[test]
fn orientation_goals_are_met() {
    let (ok, total) = orientation_goals(&mut Ccd::new(), 500);
    println!("CCD orientation goals: {ok}/{total} converged within 500 iterations");
    assert!(ok as f64 >= 0.95 * total as f64, "{ok}/{total}");
}

#[test]
fn chain_through_the_root_keeps_the_base_fixed() {
    let (ok, total) = solve_body(&mut Ccd::new(), false, &["lhand"], 0..100, 200);
    println!("CCD toe -> hand: {ok}/{total} converged");
    assert!(ok >= 97, "{ok}/{total}");
}

#[test]
fn several_effectors_through_the_root() {
    let (ok, total) = solve_body(&mut Ccd::new(), false, &["lhand", "rhand"], 0..100, 300);
    println!("CCD toe -> both hands: {ok}/{total} converged");
    assert!(ok >= 90, "{ok}/{total}");
}

#[test]
fn limited_body_stays_within_limits_and_keeps_the_toe() {
    // With limits a target may be reachable only through poses the limits forbid, and CCD is a
    // local method: what it guarantees is a pose within the limits, the toe kept, and an error
    // no larger than at the start (checked in `solve_body`).
    let (ok, total) = solve_body(&mut Ccd::new(), true, &["lhand", "rhand"], 0..50, 200);
    println!("CCD toe -> both hands with limits: {ok}/{total} converged");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn limits_are_never_violated(
        seed in 0u64..1_000_000,
        n in 2usize..12,
        x in -3.0f64..3.0, y in -3.0f64..3.0, z in -3.0f64..3.0,
        mixed in proptest::bool::ANY,
    ) {
        let r = limits_hold(&mut Ccd::new(), seed, n, Vec3::new(x, y, z), mixed);
        prop_assert!(r.is_ok(), "{}", r.unwrap_err());
    }
}

#[test]
fn step_cap_limits_each_joint_turn() {
    let m = random_chain(6, 3, Kinds::Ball, false);
    let mut p = Problem::from_names(
        &m,
        "base",
        &[("tip", Target::Position(Vec3::new(0.5, 1.0, -0.5)))],
    )
    .unwrap();
    p.options.max_iterations = 1;
    let mut ws = Workspace::new(&m);
    let q0 = m.neutral();
    let mut q = q0.clone();
    let r = Ccd::with_max_step(0.01)
        .solve(&m, &p, &mut ws, &mut q)
        .unwrap();
    assert_eq!(r.iterations, 1);
    let mut v = vec![0.0; m.nv()];
    m.difference(&q0, &q, &mut v).unwrap();
    for k in 0..6 {
        let w = Vec3::new(v[3 * k], v[3 * k + 1], v[3 * k + 2]);
        assert!(w.norm() <= 0.01 + 1e-12, "joint {k}: {}", w.norm());
    }
    assert!(v.iter().any(|x| x.abs() > 1e-3));
    let bad = Ccd::with_max_step(-1.0).solve(&m, &p, &mut ws, &mut q);
    assert!(matches!(
        bad,
        Err(SolveError::BadOption {
            name: "max_step",
            ..
        })
    ));
}

#[test]
fn bad_input_is_refused() {
    let m = random_chain(4, 1, Kinds::Ball, false);
    let nan = Target::Position(Vec3::new(Real::NAN, 0.0, 0.0));
    assert!(matches!(
        Problem::from_names(&m, "base", &[("tip", nan)]),
        Err(SolveError::BadTarget { .. })
    ));
    let mut p = Problem::from_names(&m, "base", &[("tip", Target::Position(Vec3::x()))]).unwrap();
    assert!(p.set_target(0, nan).is_err());
    assert_eq!(p.goals()[0].target, Target::Position(Vec3::x()));
    let mut ws = Workspace::new(&m);
    let mut q = m.neutral();
    q[2] = Real::NAN;
    assert!(matches!(
        Ccd::new().solve(&m, &p, &mut ws, &mut q),
        Err(SolveError::Config(_))
    ));
    let mut short = vec![0.0; 3];
    assert!(Ccd::new().solve(&m, &p, &mut ws, &mut short).is_err());
}

#[test]
fn iteration_limit_and_time_budget_are_respected() {
    let m = random_chain(30, 9, Kinds::Mixed, false);
    let mut ws = Workspace::new(&m);
    forward_kinematics(&m, &m.random(3), &mut ws).unwrap();
    let t = ws.frame_position(&m, m.frame("tip").unwrap()).unwrap();
    let mut p = Problem::from_names(&m, "base", &[("tip", Target::Position(t))]).unwrap();
    p.options.position_tolerance = 1e-300;
    p.options.stall_window = 0;
    for max in [1, 2, 7] {
        p.options.max_iterations = max;
        let mut q = m.neutral();
        let r = Ccd::new().solve(&m, &p, &mut ws, &mut q).unwrap();
        assert_eq!((r.status, r.iterations), (Status::MaxIterations, max));
    }
    // A spent budget stops the solve at the end of its first iteration, whatever the limit.
    p.options.max_iterations = 10_000_000;
    p.options.time_budget = Some(Duration::ZERO);
    let mut q = m.neutral();
    let r = Ccd::new().solve(&m, &p, &mut ws, &mut q).unwrap();
    assert_eq!((r.status, r.iterations), (Status::TimedOut, 1));
    assert!(m.within_limits(&q, 1e-9).unwrap() && q.iter().all(|x| x.is_finite()));
}

#[test]
fn zero_length_bones_and_degenerate_targets_stay_finite() {
    let (ok, total) = degenerate_chain_cases(&mut Ccd::new());
    println!("CCD with zero-length bones: {ok}/{total} reachable targets converged");
    assert!(ok as f64 >= 0.95 * total as f64, "{ok}/{total}");
}

#[test]
fn long_chain_of_100_ball_joints_converges() {
    // Base-first passes: the first joint turns the whole chain toward the target, and each
    // joint beyond it then closes what is left, so a 100-bone chain needs a few passes, not
    // hundreds; the default 100 iterations are enough.
    sinew_testkit::chains::long_chain_converges(&mut Ccd::new(), 100);
}

fn humanoid() -> sinew::model::Model {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../data/bvh/games105_walk60.bvh"
    );
    sinew::io::bvh::load_bvh(std::path::Path::new(path), &Default::default())
        .unwrap()
        .model
}

/// The humanoid's chain from the root to `lWrist_end` rebuilt with the root as a ball joint at a
/// world frame `base` where the root sits at rest: the chain's first joint is the base joint
/// itself, whose rotation turns with the chain while its position stays.
fn arm_from_a_ball_root(h: &sinew::model::Model) -> sinew::model::Model {
    let chain = sinew::model::Chain::by_name(h, "RootJoint", "lWrist_end").unwrap();
    let mut b = sinew::model::ModelBuilder::new("arm");
    b.frame("base", None, sinew::math::Iso3::identity());
    b.joint(
        "RootJoint",
        None,
        sinew::model::JointKind::Spherical,
        sinew::math::Iso3::identity(),
    );
    let mut parent = "RootJoint".to_string();
    for cj in &chain.joints {
        let j = h.joint(cj.joint).unwrap();
        b.joint(&j.name, Some(&parent), j.kind.clone(), j.parent_from_joint);
        parent = j.name.clone();
    }
    let end = h.frame_info(h.frame("lWrist_end").unwrap()).unwrap();
    b.frame("lWrist_end", Some(&parent), end.joint_from_frame);
    b.finish().unwrap()
}

#[test]
fn course_task_a_converges_within_100_iterations() {
    let target = Vec3::new(0.5, 0.75, 0.5);
    let h = humanoid();
    let arm = arm_from_a_ball_root(&h);
    // The root's frame held whole (today's base rule), and its position only, its rotation
    // turning with the chain (the rebuilt arm, its root a ball joint in the chain).
    for (m, base) in [(&h, "RootJoint"), (&arm, "base")] {
        let p = Problem::from_names(m, base, &[("lWrist_end", Target::Position(target))]).unwrap();
        assert_eq!(p.options.max_iterations, 100);
        if base == "base" {
            assert_eq!(
                m.joint(p.chains()[0].joints[0].joint).unwrap().name,
                "RootJoint"
            );
        }
        let mut ws = Workspace::new(m);
        let mut q = m.neutral();
        let r = Ccd::new().solve(m, &p, &mut ws, &mut q).unwrap();
        let mut fresh = Workspace::new(m);
        forward_kinematics(m, &q, &mut fresh).unwrap();
        let e = (fresh
            .frame_position(m, m.frame("lWrist_end").unwrap())
            .unwrap()
            - target)
            .norm();
        println!("task (a), base {base}: {r:?}, error {e:.2e} by forward kinematics");
        assert_eq!(r.status, Status::Converged, "{base}: {r:?}");
        assert!(r.iterations <= 100 && e <= 1e-4, "{base}: {r:?}, {e}");
    }
}

#[test]
fn four_effector_humanoid_reaches_converge() {
    // Targets from random poses by forward kinematics (the base, the left toe, put back where it
    // is at rest), so every one is reachable. CCD is a local method (no guarantee against a
    // local minimum of the four goals' joint cost); each solve must end no worse than its start,
    // and nine in ten must converge.
    let m = humanoid();
    let effectors = [
        "lWrist_end",
        "rWrist_end",
        "torso_head_end",
        "rToeJoint_end",
    ];
    let base = "lToeJoint_end";
    let goals: Vec<(&str, Target)> = effectors
        .iter()
        .map(|e| (*e, Target::Position(Vec3::zeros())))
        .collect();
    let mut p = Problem::from_names(&m, base, &goals).unwrap();
    let q0 = m.neutral();
    let mut ws = Workspace::new(&m);
    let (mut ok, total) = (0, 50);
    let mut solver = Ccd::new();
    for seed in 0..total {
        let targets = sinew_testkit::chains::anchored_targets(&m, base, &effectors, &q0, seed);
        for (i, t) in targets.iter().enumerate() {
            p.set_target(i, Target::Position(*t)).unwrap();
        }
        forward_kinematics(&m, &q0, &mut ws).unwrap();
        let (_, _, cost0) = p.errors(&m, &ws).unwrap();
        let mut q = q0.clone();
        let r = solver.solve(&m, &p, &mut ws, &mut q).unwrap();
        let mut fresh = Workspace::new(&m);
        forward_kinematics(&m, &q, &mut fresh).unwrap();
        let (pe, _, cost) = p.errors(&m, &fresh).unwrap();
        assert!(cost <= cost0, "seed {seed}");
        if r.status == Status::Converged {
            assert!(pe <= 1e-4, "seed {seed}: {pe}");
            ok += 1;
        }
    }
    println!("CCD humanoid, 4 effectors: {ok}/{total} converged within 100 iterations");
    assert!(10 * ok >= 9 * total, "{ok}/{total}");
}

#[test]
fn each_pass_lowers_the_error() {
    // Each joint step turns its joint by `relaxation` times the best turn for its goals, and the
    // cost is a sinusoid of the angle symmetric about that turn: any factor in (0, 2) lowers it
    // or leaves it. A pattern move is kept only when it lowers the cost. So, without limits,
    // every pass (one iteration) ends no higher than it started; one-iteration solves from the
    // last one's pose show it, the best-pose tracker aside (a pass that raised the error would
    // give back its start).
    for relaxation in [0.5, 1.0, 1.5, 1.9] {
        for seed in 0..10 {
            let m = random_chain(8, 40 + seed, Kinds::Mixed, false);
            let mut ws = Workspace::new(&m);
            forward_kinematics(&m, &m.random(seed), &mut ws).unwrap();
            let t = ws.frame_position(&m, m.frame("tip").unwrap()).unwrap();
            let mut p = Problem::from_names(&m, "base", &[("tip", Target::Position(t))]).unwrap();
            p.options.max_iterations = 1;
            p.options.position_tolerance = 1e-12;
            let mut solver = Ccd::new();
            solver.relaxation = relaxation;
            solver.escapes = 0;
            let mut q = m.neutral();
            forward_kinematics(&m, &q, &mut ws).unwrap();
            let mut last = p.errors(&m, &ws).unwrap().2;
            for pass in 0..20 {
                let before = q.clone();
                solver.solve(&m, &p, &mut ws, &mut q).unwrap();
                let mut fresh = Workspace::new(&m);
                forward_kinematics(&m, &q, &mut fresh).unwrap();
                let cost = p.errors(&m, &fresh).unwrap().2;
                assert!(
                    cost <= last,
                    "relaxation {relaxation}, seed {seed}, pass {pass}"
                );
                if cost < 1e-20 {
                    break;
                }
                assert!(
                    q != before,
                    "relaxation {relaxation}, seed {seed}, pass {pass}: the pass raised the error"
                );
                last = cost;
            }
        }
    }
    let m = random_chain(4, 1, Kinds::Ball, false);
    let p = Problem::from_names(&m, "base", &[("tip", Target::Position(Vec3::x()))]).unwrap();
    let mut ws = Workspace::new(&m);
    for bad in [0.0, 2.0, Real::NAN] {
        let mut solver = Ccd::new();
        solver.relaxation = bad;
        let mut q = m.neutral();
        assert!(matches!(
            solver.solve(&m, &p, &mut ws, &mut q),
            Err(SolveError::BadOption {
                name: "relaxation",
                ..
            })
        ));
    }
}
