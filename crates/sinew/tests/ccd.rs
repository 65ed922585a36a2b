//! CCD on built models: convergence rates on random reachable targets, unreachable targets,
//! joint limits, chains through the root, orientation goals, several effectors, bad input.

mod heuristic_common;

use heuristic_common::{
    Kinds, degenerate_chain_cases, on_ray, random_chain, solve_body, success_rate,
};
use proptest::prelude::*;
use sinew::kinematics::{Workspace, forward_kinematics};
use sinew::math::{Real, Rng, Vec3, angle_of};
use sinew::solver::ccd::Ccd;
use sinew::solver::{Problem, SolveError, Solver, Status, Target};
use std::time::Duration;

#[test]
fn random_reachable_targets_converge() {
    for kinds in [Kinds::Ball, Kinds::Mixed, Kinds::Limb] {
        let (rate, mean, n) = success_rate(&mut Ccd::new(), kinds);
        println!(
            "CCD, {kinds:?} chains of 3-30 joints: {:.2}% of {n} converged to 1e-4 within 100 iterations, mean {mean:.1} iterations",
            100.0 * rate
        );
        assert!(rate >= 0.99, "{kinds:?}: {rate}");
    }
}

#[test]
fn random_reachable_targets_revolute_only() {
    // Hinges only, random axes: the short chains have few or no spare DOF, where CCD is known to
    // stall in local minima; measured here so that it does not get worse.
    let (rate, mean, n) = success_rate(&mut Ccd::new(), Kinds::Revolute);
    println!(
        "CCD, revolute chains of 3-30 joints: {:.2}% of {n} converged, mean {mean:.1} iterations",
        100.0 * rate
    );
    assert!(rate >= 0.85, "{rate}");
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
        let reach = p.reach(0);
        assert!((r.position_error - (20.0 - reach)).abs() < 1e-9);
    }
}

#[test]
fn orientation_goals_are_met() {
    let (mut ok, mut total) = (0, 0);
    for seed in 0..20 {
        let m = random_chain(7, 500 + seed, Kinds::Ball, false);
        let tip = m.frame("tip").unwrap();
        let mut ws = Workspace::new(&m);
        forward_kinematics(&m, &m.random(seed), &mut ws);
        let pose = ws.frame_pose(&m, tip);
        for target in [Target::Pose(pose), Target::Orientation(pose.rotation)] {
            let mut p = Problem::from_names(&m, "base", &[("tip", target)]).unwrap();
            p.options.max_iterations = 500;
            let mut q = m.neutral();
            let r = Ccd::new().solve(&m, &p, &mut ws, &mut q).unwrap();
            total += 1;
            if r.status == Status::Converged {
                ok += 1;
                let x = ws.frame_pose(&m, tip);
                assert!(angle_of(&(x.rotation * pose.rotation.inverse())) <= 1e-4);
            }
        }
    }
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
    let (ok, total) = solve_body(&mut Ccd::new(), true, &["lhand", "rhand"], 0..50, 200);
    println!("CCD toe -> both hands with limits: {ok}/{total} converged");
    // Measured: CCD 43/50, FABRIK 18/50 (FABRIK with limits is slower and often judged stalled
    // by the default 10-iteration window; 32/50 with the stall test off).
    assert!(ok >= 40, "{ok}/{total}");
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
        let kinds = if mixed { Kinds::Mixed } else { Kinds::Ball };
        let m = random_chain(n, seed, kinds, true);
        let p = Problem::from_names(&m, "base", &[("tip", Target::Position(Vec3::new(x, y, z)))]).unwrap();
        let mut ws = Workspace::new(&m);
        let mut q = m.random(seed + 1);
        let r = Ccd::new().solve(&m, &p, &mut ws, &mut q).unwrap();
        prop_assert!(m.within_limits(&q, 1e-9));
        prop_assert!(q.iter().all(|v| v.is_finite()));
        prop_assert!(r.position_error.is_finite());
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
    m.difference(&q0, &q, &mut v);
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
    forward_kinematics(&m, &m.random(3), &mut ws);
    let t = ws.frame_position(&m, m.frame("tip").unwrap());
    let mut p = Problem::from_names(&m, "base", &[("tip", Target::Position(t))]).unwrap();
    p.options.position_tolerance = 1e-300;
    p.options.stall_window = 0;
    for max in [1, 2, 7] {
        p.options.max_iterations = max;
        let mut q = m.neutral();
        let r = Ccd::new().solve(&m, &p, &mut ws, &mut q).unwrap();
        assert_eq!((r.status, r.iterations), (Status::MaxIterations, max));
    }
    p.options.max_iterations = 10_000_000;
    let budget = Duration::from_millis(20);
    p.options.time_budget = Some(budget);
    let mut q = m.neutral();
    let r = Ccd::new().solve(&m, &p, &mut ws, &mut q).unwrap();
    assert_eq!(r.status, Status::TimedOut);
    assert!(
        r.time >= budget && r.time < budget + Duration::from_millis(200),
        "{:?}",
        r.time
    );
    assert!(m.within_limits(&q, 1e-9) && q.iter().all(|x| x.is_finite()));
}

#[test]
fn zero_length_bones_and_degenerate_targets_stay_finite() {
    let (ok, total) = degenerate_chain_cases(&mut Ccd::new());
    println!("CCD with zero-length bones: {ok}/{total} reachable targets converged");
    assert!(ok as f64 >= 0.95 * total as f64, "{ok}/{total}");
}
