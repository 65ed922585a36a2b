//! FABRIK on built models: convergence rates on random reachable targets, the passes' positions
//! reproduced by forward kinematics, unreachable targets, hinge and cone constraints, chains
//! through the root, several effectors on a tree, orientation goals, bad input.

use proptest::prelude::*;
use sinew::kinematics::{Workspace, forward_kinematics};
use sinew::math::{Iso3, Real, Rng, Vec3};
use sinew::model::{JointKind, ModelBuilder};
use sinew::solver::fabrik::Fabrik;
use sinew::solver::{Problem, SolveError, Solver, Status, Unsupported};
use sinew::task::goal::Target;
use sinew_testkit::chains::{
    Kinds, body, degenerate_chain_cases, limits_hold, on_ray, orientation_goals, random_chain,
    solve_body, success_rate,
};
use std::time::Duration;

#[test]
fn random_reachable_targets_converge() {
    // On chains of unconstrained ball joints FABRIK converges to every reachable target
    // (Aristidou & Lasenby 2011): all of them must. Hinges (random axes, some nearly along their
    // bone) can hold its passes at a fixed point short of the target, the reason it refuses
    // chains of hinges only; there every solve must still end no worse than it started
    // (checked in `success_rate`).
    for kinds in [Kinds::Ball, Kinds::Limb, Kinds::Mixed] {
        let (rate, mean, n) = success_rate(&mut Fabrik::new(), kinds);
        println!(
            "FABRIK, {kinds:?} chains of 3-30 joints: {:.2}% of {n} converged to 1e-4 within 100 iterations, mean {mean:.1} iterations",
            100.0 * rate
        );
        if let Kinds::Ball = kinds {
            assert_eq!(rate, 1.0, "{kinds:?}");
        }
    }
}

#[test]
fn hinge_only_chains_are_refused() {
    // Hinge-only chains (random axes, and the robot arms of data/urdf): every segment's rotation
    // is tied to the next through a hinge and the passes stop at a fixed point short of the
    // target, so FABRIK refuses them with a typed error naming the chain.
    let m = random_chain(6, 3, Kinds::Revolute, false);
    let p = Problem::from_names(
        &m,
        "base",
        &[("tip", Target::Position(Vec3::new(0.1, 0.2, 0.3)))],
    )
    .unwrap();
    let mut ws = Workspace::new(&m);
    let mut q = m.neutral();
    let err = Fabrik::new().solve(&m, &p, &mut ws, &mut q).unwrap_err();
    assert!(
        matches!(
            &err,
            SolveError::Unsupported(Unsupported::FabrikHingesOnly { frame, hinges: 6 }) if frame == "tip"
        ),
        "{err}"
    );
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/urdf");
    for (file, root, tip) in [
        ("ur5.urdf", "base_link", "tool0"),
        ("franka_panda.urdf", "panda_link0", "panda_hand_tcp"),
    ] {
        let opts = sinew::io::urdf::UrdfOptions::default();
        let m = sinew::io::urdf::load_urdf(&dir.join(file), &opts)
            .unwrap()
            .model;
        let p = Problem::from_names(
            &m,
            root,
            &[(tip, Target::Position(Vec3::new(0.4, 0.2, 0.5)))],
        )
        .unwrap();
        let mut ws = Workspace::new(&m);
        let mut q = m.neutral();
        let err = Fabrik::new().solve(&m, &p, &mut ws, &mut q).unwrap_err();
        assert!(
            matches!(
                err,
                SolveError::Unsupported(Unsupported::FabrikHingesOnly { .. })
            ),
            "{file}: {err}"
        );
    }
}

#[test]
fn forward_kinematics_reproduces_the_pass_positions() {
    let check = |m: &sinew::model::Model, p: &Problem, solver: &Fabrik, q: &[Real]| {
        let mut ws = Workspace::new(m);
        forward_kinematics(m, q, &mut ws).unwrap();
        assert!(!solver.joint_positions().is_empty());
        for (j, pos) in solver.joint_positions() {
            let fk = ws.joint_pose(*j).unwrap().translation.vector;
            assert!(
                (fk - pos).norm() < 1e-9,
                "{}: {}",
                m.joint(*j).unwrap().name,
                (fk - pos).norm()
            );
        }
        let _ = p;
    };
    for max in [1, 2, 5, 100] {
        for kinds in [Kinds::Ball, Kinds::Mixed] {
            let m = random_chain(9, 21, kinds, true);
            let p = {
                let mut p = Problem::from_names(
                    &m,
                    "base",
                    &[("tip", Target::Position(Vec3::new(1.0, 2.0, 0.5)))],
                )
                .unwrap();
                p.options.max_iterations = max;
                p
            };
            let mut ws = Workspace::new(&m);
            let mut q = m.neutral();
            let mut solver = Fabrik::new();
            solver.solve(&m, &p, &mut ws, &mut q).unwrap();
            check(&m, &p, &solver, &q);
        }
        // Through the root, two hands.
        let m = body(true);
        let mut p = Problem::from_names(
            &m,
            "ltoe",
            &[
                ("lhand", Target::Position(Vec3::new(0.4, 1.2, 0.5))),
                ("rhand", Target::Position(Vec3::new(-0.3, 1.0, 0.4))),
            ],
        )
        .unwrap();
        p.options.max_iterations = max;
        let mut ws = Workspace::new(&m);
        let mut q = m.neutral();
        let mut solver = Fabrik::new();
        solver.solve(&m, &p, &mut ws, &mut q).unwrap();
        check(&m, &p, &solver, &q);
    }
}

#[test]
fn unreachable_target_stretches_the_chain_toward_it() {
    let mut rng = Rng::new(4);
    for seed in 0..10 {
        let kinds = if seed % 2 == 0 {
            Kinds::Ball
        } else {
            Kinds::Mixed
        };
        let m = random_chain(3 + seed as usize, seed, kinds, false);
        let target = Vec3::new(rng.normal(), rng.normal(), rng.normal()).normalize() * 20.0;
        let p = Problem::from_names(&m, "base", &[("tip", Target::Position(target))]).unwrap();
        let mut ws = Workspace::new(&m);
        let mut q = m.random(seed);
        let r = Fabrik::new().solve(&m, &p, &mut ws, &mut q).unwrap();
        assert_eq!(r.status, Status::Unreachable);
        if let Kinds::Ball = kinds {
            assert!(on_ray(&m, &ws, &target, 1e-6), "seed {seed}: {r:?}");
            assert!((r.position_error - (20.0 - p.reach(0).unwrap())).abs() < 1e-9);
        } else {
            // Hinges can only turn about their axes: stretched as far as they allow, and closer
            // than where the solve started.
            let mut ws0 = Workspace::new(&m);
            forward_kinematics(&m, &m.random(seed), &mut ws0).unwrap();
            let start = (ws0.frame_position(&m, m.frame("tip").unwrap()).unwrap() - target).norm();
            assert!(r.position_error < start);
        }
    }
}

#[test]
fn orientation_goals_are_met() {
    let (ok, total) = orientation_goals(&mut Fabrik::new(), 100);
    println!("FABRIK orientation goals: {ok}/{total} converged within 100 iterations");
    assert!(ok as f64 >= 0.95 * total as f64, "{ok}/{total}");
}

#[test]
fn chain_through_the_root_keeps_the_base_fixed() {
    let (ok, total) = solve_body(&mut Fabrik::new(), false, &["lhand"], 0..100, 200);
    println!("FABRIK toe -> hand: {ok}/{total} converged");
    assert!(ok >= 97, "{ok}/{total}");
}

#[test]
fn several_effectors_with_a_sub_base() {
    let (ok, total) = solve_body(&mut Fabrik::new(), false, &["lhand", "rhand"], 0..100, 300);
    println!("FABRIK toe -> both hands: {ok}/{total} converged");
    assert!(ok >= 90, "{ok}/{total}");
}

#[test]
fn limited_body_stays_within_limits_and_keeps_the_toe() {
    // FABRIK with limits has no convergence guarantee; it keeps the limits and the toe, and
    // ends no worse than it started (checked in `solve_body`).
    let (ok, total) = solve_body(&mut Fabrik::new(), true, &["lhand", "rhand"], 0..50, 200);
    println!("FABRIK toe -> both hands with limits: {ok}/{total} converged");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn hinge_and_cone_limits_are_never_violated(
        seed in 0u64..1_000_000,
        n in 2usize..12,
        x in -3.0f64..3.0, y in -3.0f64..3.0, z in -3.0f64..3.0,
        mixed in proptest::bool::ANY,
    ) {
        let r = limits_hold(&mut Fabrik::new(), seed, n, Vec3::new(x, y, z), mixed);
        prop_assert!(r.is_ok(), "{}", r.unwrap_err());
    }
}

#[test]
fn unsupported_problems_are_refused() {
    let mut b = ModelBuilder::new("slider");
    b.frame("base", None, Iso3::identity());
    b.joint("a", None, JointKind::Spherical, Iso3::identity());
    b.joint(
        "s",
        Some("a"),
        JointKind::Prismatic {
            axis: Vec3::x_axis(),
        },
        Iso3::translation(0.5, 0.0, 0.0),
    );
    b.frame("tip", Some("s"), Iso3::translation(0.2, 0.0, 0.0));
    let m = b.finish().unwrap();
    let p = Problem::from_names(&m, "base", &[("tip", Target::Position(Vec3::y()))]).unwrap();
    let mut ws = Workspace::new(&m);
    let mut q = m.neutral();
    let err = Fabrik::new().solve(&m, &p, &mut ws, &mut q).unwrap_err();
    assert!(
        err.to_string().contains("prismatic") && err.to_string().contains("'s'"),
        "{err}"
    );
    let aim = Target::Aim {
        axis: Vec3::x(),
        point: Vec3::y(),
    };
    let p = Problem::from_names(&m, "base", &[("tip", aim)]).unwrap();
    assert!(matches!(
        Fabrik::new().solve(&m, &p, &mut ws, &mut q),
        Err(SolveError::Unsupported(Unsupported::FabrikAimGoal {
            index: 0
        }))
    ));
}

#[test]
fn bad_input_is_refused() {
    let m = random_chain(4, 1, Kinds::Ball, false);
    let nan = Target::Position(Vec3::new(0.0, Real::INFINITY, 0.0));
    assert!(matches!(
        Problem::from_names(&m, "base", &[("tip", nan)]),
        Err(SolveError::BadTarget { .. })
    ));
    let mut p = Problem::from_names(&m, "base", &[("tip", Target::Position(Vec3::x()))]).unwrap();
    assert!(p.set_target(0, nan).is_err());
    let mut ws = Workspace::new(&m);
    let mut q = m.neutral();
    q[5] = Real::NAN;
    assert!(matches!(
        Fabrik::new().solve(&m, &p, &mut ws, &mut q),
        Err(SolveError::Config(_))
    ));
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
        let r = Fabrik::new().solve(&m, &p, &mut ws, &mut q).unwrap();
        assert_eq!((r.status, r.iterations), (Status::MaxIterations, max));
    }
    // A spent budget stops the solve at the end of its first iteration, whatever the limit.
    p.options.max_iterations = 10_000_000;
    p.options.time_budget = Some(Duration::ZERO);
    let mut q = m.neutral();
    let r = Fabrik::new().solve(&m, &p, &mut ws, &mut q).unwrap();
    assert_eq!((r.status, r.iterations), (Status::TimedOut, 1));
    assert!(m.within_limits(&q, 1e-9).unwrap() && q.iter().all(|x| x.is_finite()));
}

#[test]
fn zero_length_bones_and_degenerate_targets_stay_finite() {
    let (ok, total) = degenerate_chain_cases(&mut Fabrik::new());
    println!("FABRIK with zero-length bones: {ok}/{total} reachable targets converged");
    assert!(ok as f64 >= 0.95 * total as f64, "{ok}/{total}");
}

#[test]
fn long_chain_of_100_ball_joints_converges() {
    // Before the segment rotations were renormalised, the rounding in their length compounded
    // down the chain to NaN some 35 segments from the end, and the passes stalled 2 cm to 6 m
    // short; now FABRIK converges within the default 100 iterations from either start.
    sinew_testkit::chains::long_chain_converges(&mut Fabrik::new(), 100);
}

#[test]
fn long_chain_poses_are_unit_and_finite() {
    // The position-only passes on the 100-bone chain of ball joints end in joint rotations that
    // forward kinematics puts on the target: every quaternion of the solved configuration is
    // finite and of unit length, the pivots FK gives are the ones the solver reports, every bone
    // keeps its length, and the solve stays within the default 100 iterations.
    let m = sinew_testkit::chains::uniform_chain(100, 0.1);
    let tip = m.frame("tip").unwrap();
    let mut ws = Workspace::new(&m);
    let mut solver = Fabrik::new();
    for t in sinew_testkit::chains::LONG_CHAIN_TARGETS {
        let target = Vec3::new(t[0], t[1], t[2]);
        let p = Problem::from_names(&m, "base", &[("tip", Target::Position(target))]).unwrap();
        for (name, start) in [
            ("straight", m.neutral()),
            ("bent", sinew_testkit::chains::bent(&m)),
        ] {
            let mut q = start;
            let r = solver.solve(&m, &p, &mut ws, &mut q).unwrap();
            assert_eq!(r.status, Status::Converged, "{target:?} from {name}: {r:?}");
            assert!(r.iterations <= p.options.max_iterations);
            for j in m.joints() {
                let c = &q[j.q_index..j.q_index + 4];
                assert!(c.iter().all(|x| x.is_finite()), "{}: {c:?}", j.name);
                let norm = c.iter().map(|x| x * x).sum::<Real>().sqrt();
                assert!((norm - 1.0).abs() < 1e-12, "{}: |q| = {norm}", j.name);
            }
            let mut fresh = Workspace::new(&m);
            forward_kinematics(&m, &q, &mut fresh).unwrap();
            assert!(
                (fresh.frame_position(&m, tip).unwrap() - target).norm()
                    <= p.options.position_tolerance
            );
            for (j, pos) in solver.joint_positions() {
                assert!((fresh.joint_pose(*j).unwrap().translation.vector - pos).norm() < 1e-9);
            }
            let pivots = &fresh.world_from_joint;
            for w in pivots.windows(2) {
                let bone = (w[1].translation.vector - w[0].translation.vector).norm();
                assert!((bone - 0.1).abs() < 1e-12, "{bone}");
            }
        }
    }
}
