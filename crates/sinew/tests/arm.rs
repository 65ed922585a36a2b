//! The arm fast path: FK -> IK round trips, limits, no allocation per solve.

use sinew::kinematics::{Workspace, forward_kinematics};
use sinew::math::{Iso3, Quat, Real, Rng, Vec3};
use sinew::model::{Chain, JointKind, JointLimit, Model, ModelBuilder};
use sinew::solver::arm::{ArmIk, ArmSolver};
use sinew::solver::{Problem, SolveOptions, Solver, Status};
use sinew::task::goal::{Goal, Target};
use sinew_testkit::alloc::allocs_here;

#[global_allocator]
static GLOBAL: sinew_testkit::alloc::Counting = sinew_testkit::alloc::Counting;

/// A 7-DOF arm in the style of a KUKA iiwa: alternating z / y axes, with limits, plus a fixed
/// flange and a tool frame.
fn arm() -> Model {
    let mut b = ModelBuilder::new("arm7");
    let lim = |a: Real| JointLimit::Range {
        lower: -a,
        upper: a,
    };
    let z = || JointKind::Revolute {
        axis: Vec3::z_axis(),
    };
    let y = || JointKind::Revolute {
        axis: Vec3::y_axis(),
    };
    b.frame("base", None, Iso3::identity());
    b.joint_with_limit("a1", None, z(), Iso3::translation(0.0, 0.0, 0.15), lim(2.9));
    b.joint_with_limit(
        "a2",
        Some("a1"),
        y(),
        Iso3::translation(0.0, 0.0, 0.2),
        lim(2.0),
    );
    b.joint_with_limit(
        "a3",
        Some("a2"),
        z(),
        Iso3::translation(0.0, 0.0, 0.2),
        lim(2.9),
    );
    b.joint_with_limit(
        "a4",
        Some("a3"),
        y(),
        Iso3::translation(0.0, 0.0, 0.2),
        lim(2.0),
    );
    b.joint_with_limit(
        "a5",
        Some("a4"),
        z(),
        Iso3::translation(0.0, 0.0, 0.2),
        lim(2.9),
    );
    b.joint_with_limit(
        "a6",
        Some("a5"),
        y(),
        Iso3::translation(0.0, 0.0, 0.19),
        lim(2.0),
    );
    b.joint_with_limit(
        "a7",
        Some("a6"),
        z(),
        Iso3::translation(0.0, 0.0, 0.08),
        lim(3.0),
    );
    b.joint(
        "flange",
        Some("a7"),
        JointKind::Fixed,
        Iso3::translation(0.0, 0.0, 0.05),
    );
    b.frame(
        "tool",
        Some("flange"),
        Iso3::new(Vec3::new(0.0, 0.0, 0.1), Vec3::new(0.0, 0.0, 0.7)),
    );
    b.finish().unwrap()
}

#[test]
fn round_trips_succeed_within_limits() {
    let m = arm();
    let chain = Chain::by_name(&m, "base", "tool").unwrap();
    let mut ik = ArmIk::new(&m, &chain).unwrap();
    assert_eq!(ik.dof(), 7);
    // Success is asserted here, speed by the benchmarks: a budget independent of the load.
    ik.options.time_budget = std::time::Duration::from_millis(100);
    let mut ws = Workspace::new(&m);
    let tool = m.frame("tool").unwrap();
    let mut rng = Rng::new(5);
    let mut mid = vec![0.0; 7];
    ik.mid_configuration(&mut mid).unwrap();
    let mut out = vec![0.0; 7];
    let mut ok = 0;
    let n = 300;
    for _ in 0..n {
        let q = m.random_with(&mut rng);
        forward_kinematics(&m, &q, &mut ws).unwrap();
        let target = ws.frame_pose(&m, tool).unwrap();
        // The solver's own FK agrees with the model's.
        let mine = ik.forward(&q).unwrap();
        assert!((mine.translation.vector - target.translation.vector).norm() < 1e-12);
        assert!(mine.rotation.angle_to(&target.rotation) < 1e-12);
        let r = ik.solve(&target, &mid, &mut out).unwrap();
        // Check the answer with the model's own FK.
        let mut qs = m.neutral();
        qs.copy_from_slice(&out);
        assert!(m.within_limits(&qs, 0.0).unwrap());
        forward_kinematics(&m, &qs, &mut ws).unwrap();
        let got = ws.frame_pose(&m, tool).unwrap();
        let pe = (got.translation.vector - target.translation.vector).norm();
        let oe = got.rotation.angle_to(&target.rotation);
        if r.status == Status::Converged {
            assert!(pe < 1e-5 && oe < 1e-4, "{pe} {oe}");
            ok += 1;
        }
    }
    assert!(ok as f64 >= 0.99 * n as f64, "{ok}/{n}");
}

#[test]
fn unreachable_pose_reports_and_stays_finite() {
    let m = arm();
    let chain = Chain::by_name(&m, "base", "tool").unwrap();
    let mut ik = ArmIk::new(&m, &chain).unwrap();
    ik.options.time_budget = std::time::Duration::from_millis(2);
    let far = Iso3::new(Vec3::new(5.0, 0.0, 0.0), Vec3::zeros());
    let mut out = vec![0.0; 7];
    let r = ik.solve(&far, &[0.0; 7], &mut out).unwrap();
    assert_ne!(r.status, Status::Converged);
    assert!(out.iter().all(|x| x.is_finite()));
    // Through the common interface the status is Unreachable.
    let tool = m.frame("tool").unwrap();
    let p = Problem::new(
        &m,
        m.frame("base").unwrap(),
        vec![Goal::new(tool, Target::Pose(far))],
        SolveOptions {
            time_budget: Some(std::time::Duration::from_millis(2)),
            ..Default::default()
        },
    )
    .unwrap();
    let mut q = m.neutral();
    let mut ws = Workspace::new(&m);
    let rep = ArmSolver::default().solve(&m, &p, &mut ws, &mut q).unwrap();
    assert_eq!(rep.status, Status::Unreachable);
    assert!(m.within_limits(&q, 0.0).unwrap());
    // NaN seeds are ignored, not propagated.
    let r = ik.solve(&far, &[Real::NAN; 7], &mut out).unwrap();
    assert!(out.iter().all(|x| x.is_finite()) && r.position_error.is_finite());
    // A NaN target: no state is better than another, nothing converges, the seed comes back.
    let seed = [0.3; 7];
    let r = ik
        .solve(&Iso3::translation(Real::NAN, 0.0, 0.0), &seed, &mut out)
        .unwrap();
    assert_ne!(r.status, Status::Converged);
    assert_eq!(out, seed);
}

#[test]
fn arm_solver_on_the_common_interface_and_rejections() {
    let m = arm();
    let tool = m.frame("tool").unwrap();
    let mut ws = Workspace::new(&m);
    let q_goal = m.random(3);
    forward_kinematics(&m, &q_goal, &mut ws).unwrap();
    let x = ws.frame_pose(&m, tool).unwrap();
    let p = Problem::new(
        &m,
        m.frame("base").unwrap(),
        vec![Goal::new(tool, Target::Pose(x))],
        SolveOptions {
            position_tolerance: 1e-6,
            orientation_tolerance: 1e-6,
            // Success is asserted, not speed: a budget independent of the machine's load.
            time_budget: Some(std::time::Duration::from_millis(200)),
            ..Default::default()
        },
    )
    .unwrap();
    let mut q = m.neutral();
    let r = ArmSolver::default().solve(&m, &p, &mut ws, &mut q).unwrap();
    assert_eq!(r.status, Status::Converged);
    assert!(r.position_error < 1e-6);
    let pos_only = Problem::new(
        &m,
        m.frame("base").unwrap(),
        vec![Goal::new(tool, Target::Position(Vec3::zeros()))],
        SolveOptions::default(),
    )
    .unwrap();
    assert!(
        ArmSolver::default()
            .solve(&m, &pos_only, &mut ws, &mut q)
            .is_err()
    );
    // A chain with a ball joint is refused.
    let mut b = ModelBuilder::new("ball");
    b.joint("s", None, JointKind::Spherical, Iso3::identity());
    b.frame("t", Some("s"), Iso3::translation(1.0, 0.0, 0.0));
    let mb = b.finish().unwrap();
    let e = ArmIk::new(&mb, &Chain::by_name(&mb, "s", "t").unwrap());
    assert!(e.is_err() || Chain::by_name(&mb, "s", "t").unwrap().joints.is_empty());
    let _ = Quat::identity();
}

#[test]
fn solving_allocates_nothing() {
    let m = arm();
    let chain = Chain::by_name(&m, "base", "tool").unwrap();
    let mut ik = ArmIk::new(&m, &chain).unwrap();
    let mut ws = Workspace::new(&m);
    let tool = m.frame("tool").unwrap();
    let targets: Vec<Iso3> = (0..50)
        .map(|s| {
            let q = m.random(100 + s);
            forward_kinematics(&m, &q, &mut ws).unwrap();
            ws.frame_pose(&m, tool).unwrap()
        })
        .collect();
    let mut out = vec![0.0; 7];
    let seed = vec![0.1; 7];
    ik.solve(&targets[0], &seed, &mut out).unwrap();
    let before = allocs_here();
    for t in &targets {
        ik.solve(t, &seed, &mut out).unwrap();
    }
    let after = allocs_here();
    assert_eq!(after - before, 0, "allocations during solves");

    // Restarts: a pose out of reach takes every attempt allowed (the budget is not what stops
    // it), each from a new random configuration.
    ik.options.max_attempts = 20;
    ik.options.time_budget = std::time::Duration::from_secs(10);
    let far = Iso3::new(Vec3::new(5.0, 0.0, 0.0), Vec3::new(0.3, 0.0, 0.0));
    let before = allocs_here();
    let r = ik.solve(&far, &seed, &mut out).unwrap();
    let after = allocs_here();
    assert_eq!(r.attempts, 20, "{r:?}");
    assert_ne!(r.status, Status::Converged);
    assert_eq!(after - before, 0, "allocations during restarts");

    // The common interface: the solver keeps its chain between calls.
    let mut solver = ArmSolver::default();
    solver.options.max_attempts = 20;
    let base = m.frame("base").unwrap();
    let mut p = Problem::new(
        &m,
        base,
        vec![Goal::new(tool, Target::Pose(targets[0]))],
        SolveOptions {
            time_budget: Some(std::time::Duration::from_secs(10)),
            ..Default::default()
        },
    )
    .unwrap();
    let q0 = m.neutral();
    let mut q = q0.clone();
    solver.solve(&m, &p, &mut ws, &mut q).unwrap();
    let before = allocs_here();
    let mut converged = 0;
    for t in targets.iter().chain([&far]) {
        p.set_target(0, Target::Pose(*t)).unwrap();
        q.copy_from_slice(&q0);
        let r = solver.solve(&m, &p, &mut ws, &mut q).unwrap();
        converged += usize::from(r.status == Status::Converged);
    }
    let after = allocs_here();
    assert_eq!(after - before, 0, "allocations in ArmSolver::solve");
    assert!(converged >= targets.len() - 1, "{converged}");
}

/// The serial-chain backend of the engine on the Panda's URDF, both damping rules, checked by the
/// model's own forward kinematics: targets at random configurations, half of them with a joint
/// at a stop (where the box step has to hold it), seeds at the opposite stops. Every answer is
/// within the limits; a converged one meets the pose by the model's FK.
#[test]
fn the_arm_backend_is_checked_by_the_model_fk_with_limits_binding() {
    use sinew::io::urdf::{UrdfOptions, load_urdf};
    use sinew::solver::arm::{ArmDamping, ArmOptions};
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/urdf/franka_panda.urdf");
    let m = load_urdf(&path, &UrdfOptions::default()).unwrap().model;
    let chain = Chain::by_name(&m, "panda_link0", "panda_link8").unwrap();
    let tip = m.frame("panda_link8").unwrap();
    let mut ws = Workspace::new(&m);
    let mut rng = Rng::new(11);
    for damping in [ArmDamping::Marquardt, ArmOptions::default().damping] {
        let mut ik = ArmIk::new(&m, &chain).unwrap();
        ik.options.damping = damping;
        ik.options.time_budget = std::time::Duration::from_millis(200);
        let n = ik.dof();
        let (mut ok, total) = (0, 200);
        for i in 0..total {
            let mut q = m.random_with(&mut rng);
            let mut x = vec![0.0; n];
            ik.chain().gather(&q, &mut x).unwrap();
            if i % 2 == 0 {
                // One joint at a stop.
                let k = i / 2 % n;
                let (lo, hi) = ik.limits(k).unwrap();
                x[k] = if i % 4 == 0 { lo } else { hi };
                ik.chain().scatter(&x, &mut q).unwrap();
            }
            forward_kinematics(&m, &q, &mut ws).unwrap();
            let target = ws.frame_pose(&m, tip).unwrap();
            // Seeds at the other end of every range.
            let seed: Vec<Real> = (0..n)
                .map(|k| {
                    let (lo, hi) = ik.limits(k).unwrap();
                    if x[k] > 0.5 * (lo + hi) { lo } else { hi }
                })
                .collect();
            let mut out = vec![0.0; n];
            let r = ik.solve(&target, &seed, &mut out).unwrap();
            let mut qs = m.neutral();
            ik.chain().scatter(&out, &mut qs).unwrap();
            assert!(
                m.within_limits(&qs, 0.0).unwrap(),
                "{damping:?} target {i}: outside the limits"
            );
            forward_kinematics(&m, &qs, &mut ws).unwrap();
            let got = ws.frame_pose(&m, tip).unwrap();
            let pe = (got.translation.vector - target.translation.vector).norm();
            let oe = got.rotation.angle_to(&target.rotation);
            assert!(
                (pe - r.position_error).abs() <= 1e-9,
                "{pe} {}",
                r.position_error
            );
            if r.status == Status::Converged {
                assert!(
                    pe <= 1e-5 && oe <= 1e-4,
                    "{damping:?} target {i}: {pe} {oe}"
                );
                ok += 1;
            }
        }
        assert!(ok * 100 >= 98 * total, "{damping:?}: {ok}/{total}");
    }
}

/// A time budget too long for the clock to hold is no deadline, not a panic: on the arm solver
/// and on the differential engine alike.
#[test]
fn a_time_budget_past_the_clock_is_no_deadline() {
    use sinew::solver::{Differential, StepRule};
    let m = arm();
    let tool = m.frame("tool").unwrap();
    let mut ws = Workspace::new(&m);
    forward_kinematics(&m, &m.random(8), &mut ws).unwrap();
    let x = ws.frame_pose(&m, tool).unwrap();
    let p = Problem::new(
        &m,
        m.frame("base").unwrap(),
        vec![Goal::new(tool, Target::Pose(x))],
        SolveOptions {
            time_budget: Some(std::time::Duration::MAX),
            ..Default::default()
        },
    )
    .unwrap();
    let mut solvers: Vec<Box<dyn Solver>> = vec![
        Box::new(ArmSolver::default()),
        Box::new(Differential::new(StepRule::LevenbergMarquardt {
            lambda0: 1e-3,
        })),
    ];
    for s in &mut solvers {
        let mut q = m.neutral();
        let r = s.solve(&m, &p, &mut ws, &mut q).unwrap();
        assert!(r.status != Status::TimedOut, "{r:?}");
        forward_kinematics(&m, &q, &mut ws).unwrap();
        assert!(m.within_limits(&q, 0.0).unwrap() && q.iter().all(|v| v.is_finite()));
    }
}
