//! A model whose forward kinematics overflows: every solver refuses it with a typed error instead
//! of reporting a status (never `converged`, never a NaN error).

use sinew::kinematics::Workspace;
use sinew::math::{Iso3, Vec3};
use sinew::model::{JointKind, ModelBuilder};
use sinew::solver::analytic::TwoBone;
use sinew::solver::ccd::Ccd;
use sinew::solver::fabrik::Fabrik;
use sinew::solver::{Differential, Problem, SolveError, Solver, StepRule};
use sinew::task::goal::Target;

#[test]
fn overflowing_forward_kinematics_is_an_error_for_every_solver() {
    // Offsets whose kinematics overflow are refused when the model is built...
    let mut b = ModelBuilder::new("huge");
    b.joint("a", None, JointKind::Spherical, Iso3::identity());
    b.frame("tip", Some("a"), Iso3::translation(1e308, 0.0, 0.0));
    assert!(b.finish().is_err());
    // ... but a configuration can still overflow: two free joints each 1e308 along x put the
    // tip at 2e308, which is infinite.
    let mut b = ModelBuilder::new("far");
    b.frame("base", None, Iso3::identity());
    b.joint("a", None, JointKind::Free, Iso3::identity());
    b.joint(
        "b",
        Some("a"),
        JointKind::Spherical,
        Iso3::translation(0.5, 0.0, 0.0),
    );
    b.joint(
        "c",
        Some("b"),
        JointKind::Free,
        Iso3::translation(0.5, 0.0, 0.0),
    );
    b.frame("tip", Some("c"), Iso3::translation(0.5, 0.0, 0.0));
    let m = b.finish().unwrap();
    let p = Problem::from_names(
        &m,
        "base",
        &[("tip", Target::Position(Vec3::new(0.0, 1.0, 0.0)))],
    )
    .unwrap();
    let mut start = m.neutral();
    let (ia, ic) = (
        m.joint(m.joint_id("a").unwrap()).unwrap().q_index,
        m.joint(m.joint_id("c").unwrap()).unwrap().q_index,
    );
    start[ia] = 1e308;
    start[ic] = 1e308;
    let mut solvers: Vec<(&str, Box<dyn Solver>)> = vec![
        ("two-bone", Box::new(TwoBone::new())),
        ("ccd", Box::new(Ccd::new())),
        ("fabrik", Box::new(Fabrik::new())),
    ];
    for name in ["jt", "pinv", "dls", "sdls", "lm", "gd"] {
        solvers.push((
            name,
            Box::new(Differential::new(StepRule::from_name(name).unwrap())),
        ));
    }
    for (name, s) in &mut solvers {
        let mut ws = Workspace::new(&m);
        let mut q = start.clone();
        match s.solve(&m, &p, &mut ws, &mut q) {
            Err(SolveError::NonFinite { frame, .. }) => assert_eq!(frame, "tip", "{name}"),
            // A method that cannot serve this chain may say so first; it never reports a status.
            Err(SolveError::Unsupported(_)) => {}
            other => panic!("{name}: {other:?}"),
        }
    }
}

#[test]
fn a_solve_stuck_at_a_stop_says_stalled_and_an_escape_frees_it() {
    // The Panda from rest (joints 4 and 6 clamped to a stop) to the README's point: without
    // escapes Levenberg-Marquardt stays 2 cm off with joints pinned at their stops; it must say
    // `stalled` well before the iteration limit, not `max_iterations`.
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/urdf/franka_panda.urdf");
    let m = sinew::io::urdf::load_urdf(&path, &Default::default())
        .unwrap()
        .model;
    let target = Vec3::new(0.4, 0.2, 0.5);
    let mut p = Problem::from_names(
        &m,
        "panda_link0",
        &[("panda_hand_tcp", Target::Position(target))],
    )
    .unwrap();
    p.options.max_iterations = 1000;
    let tip = m.frame("panda_hand_tcp").unwrap();
    for name in ["lm", "dls"] {
        let mut s = Differential::new(StepRule::from_name(name).unwrap());
        s.escapes = 0;
        let mut ws = Workspace::new(&m);
        let mut q = m.neutral();
        let r = s.solve(&m, &p, &mut ws, &mut q).unwrap();
        // (DLS creeps along the stop and may get free on its own within 1000 iterations.)
        if name == "lm" || r.status != sinew::solver::Status::Converged {
            assert_eq!(r.status, sinew::solver::Status::Stalled, "{name}: {r:?}");
            assert!(r.iterations < 1000, "{name}: {r:?}");
        }
        // With escapes (the default), the solve reaches the target: checked by forward kinematics.
        let mut s = Differential::new(StepRule::from_name(name).unwrap());
        let mut q = m.neutral();
        let r = s.solve(&m, &p, &mut ws, &mut q).unwrap();
        assert_eq!(r.status, sinew::solver::Status::Converged, "{name}: {r:?}");
        sinew::kinematics::forward_kinematics(&m, &q, &mut ws).unwrap();
        let e = (ws.frame_position(&m, tip).unwrap() - target).norm();
        assert!(e <= p.options.position_tolerance, "{name}: {e}");
        assert!(m.within_limits(&q, 1e-9).unwrap());
    }
}
