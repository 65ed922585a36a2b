//! Goals with free axes (`Goal::axes`): a masked-out axis is neither solved for nor counted,
//! checked by forward kinematics of the returned pose, by central finite differences of the
//! masked rows, and by the refusal of the solvers that serve whole goals only.

use nalgebra::DMatrix;
use sinew::io::urdf::{UrdfOptions, load_urdf};
use sinew::kinematics::{Workspace, forward_kinematics};
use sinew::math::{Iso3, Quat, Vec3, log_so3};
use sinew::model::{Chain, Model};
use sinew::solver::ccd::Ccd;
use sinew::solver::{Auto, Differential, Problem, SolveError, SolveOptions, Solver, Status};
use sinew::task::goal::{Axes, Goal, Target};
use sinew::task::{goal_jacobian, goal_residual};
use std::path::Path;

fn panda() -> Model {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/urdf/franka_panda.urdf");
    load_urdf(&path, &UrdfOptions::default()).unwrap().model
}

/// A bent configuration of the Panda (arm joints `arm`, the gripper at its lower limit).
fn panda_at(m: &Model, arm: [f64; 7]) -> Vec<f64> {
    let mut q = m.neutral();
    m.clamp_to_limits(&mut q).unwrap();
    for (j, x) in m
        .joints()
        .iter()
        .filter(|j| matches!(j.kind, sinew::model::JointKind::Revolute { .. }))
        .zip(arm)
    {
        q[j.q_index] = x;
    }
    q
}

const BENT: [f64; 7] = [0.4, -0.3, 0.2, -2.0, 0.1, 1.9, 0.6];

/// A reachable hand pose of the Panda: forward kinematics of [`BENT`].
fn reachable_pose(m: &Model, tip: sinew::model::FrameId) -> Iso3 {
    let q = panda_at(m, BENT);
    let mut ws = Workspace::new(m);
    forward_kinematics(m, &q, &mut ws).unwrap();
    ws.frame_pose(m, tip).unwrap()
}

#[test]
fn a_free_position_axis_is_left_free_and_the_others_are_met() {
    let m = panda();
    let base = m.frame("panda_link0").unwrap();
    let tip = m.frame("panda_link8").unwrap();
    let reached = reachable_pose(&m, tip).translation.vector;
    // Height free: the target's z is 0.4 m off, which only the free axis sees.
    let target = reached + Vec3::new(0.0, 0.0, 0.4);
    let goal =
        Goal::new(tip, Target::Position(target)).with_axes(Axes::position(true, true, false));
    let p = Problem::new(&m, base, vec![goal], SolveOptions::default()).unwrap();
    let mut ws = Workspace::new(&m);
    let mut q = m.neutral();
    m.clamp_to_limits(&mut q).unwrap();
    let r = Differential::lm().solve(&m, &p, &mut ws, &mut q).unwrap();
    assert_eq!(r.status, Status::Converged, "{r:?}");
    let mut fresh = Workspace::new(&m);
    forward_kinematics(&m, &q, &mut fresh).unwrap();
    let x = fresh.frame_position(&m, tip).unwrap();
    let (dx, dy, dz) = (x.x - target.x, x.y - target.y, x.z - target.z);
    let tol = p.options.position_tolerance;
    assert!((dx * dx + dy * dy).sqrt() <= tol, "{dx} {dy}");
    // The reported error is the masked one, not the 3-D distance.
    assert!((r.position_error - (dx * dx + dy * dy).sqrt()).abs() < 1e-12);
    assert!(dz.abs() > 10.0 * tol, "z was not free: {dz}");
    assert!(m.within_limits(&q, 1e-9).unwrap());
}

#[test]
fn a_free_rotation_axis_lets_the_hand_turn_about_it_only() {
    let m = panda();
    let base = m.frame("panda_link0").unwrap();
    let tip = m.frame("panda_link8").unwrap();
    let reached = reachable_pose(&m, tip);
    // The target turned 0.7 rad about world z: with z free, the reached pose meets it.
    let turned = Iso3::from_parts(
        reached.translation,
        Quat::from_axis_angle(&Vec3::z_axis(), 0.7) * reached.rotation,
    );
    let goal = Goal::new(tip, Target::Pose(turned)).with_axes(Axes::orientation(true, true, false));
    let p = Problem::new(&m, base, vec![goal], SolveOptions::default()).unwrap();
    let mut ws = Workspace::new(&m);
    // Started 0.15 rad off the configuration that meets the goal up to the free turn (a local
    // solve: what is tested is the mask, not a global search).
    let mut q = panda_at(&m, BENT.map(|x| x + 0.15));
    let r = Auto::default().solve(&m, &p, &mut ws, &mut q).unwrap();
    assert_eq!(r.status, Status::Converged, "{r:?}");
    let mut fresh = Workspace::new(&m);
    forward_kinematics(&m, &q, &mut fresh).unwrap();
    let x = fresh.frame_pose(&m, tip).unwrap();
    let tol = p.options.orientation_tolerance;
    assert!(
        (x.translation.vector - turned.translation.vector).norm() <= p.options.position_tolerance
    );
    let e = log_so3(&(turned.rotation * x.rotation.inverse()));
    assert!(e.x.hypot(e.y) <= tol, "{e:?}");
    // The turn about z is left free (the hand keeps most of it), and not counted.
    assert!(e.z.abs() > 100.0 * tol, "{e:?}");
    assert!(r.orientation_error <= tol);
}

#[test]
fn masked_rows_are_zero_and_the_rest_match_finite_differences() {
    let m = panda();
    let base = m.frame("panda_link0").unwrap();
    let tip = m.frame("panda_link8").unwrap();
    let target = reachable_pose(&m, tip);
    let axes = Axes {
        position: [true, false, true],
        orientation: [false, true, true],
    };
    let goal = Goal::new(tip, Target::Pose(target)).with_axes(axes);
    let chain = Chain::new(&m, base, tip).unwrap();
    let nv = m.nv();
    let col_of: Vec<usize> = (0..nv).collect();
    let mut q = m.neutral();
    m.clamp_to_limits(&mut q).unwrap();
    let mut ws = Workspace::new(&m);
    forward_kinematics(&m, &q, &mut ws).unwrap();
    let mut e = [0.0; 6];
    let mut jac = DMatrix::zeros(6, nv);
    goal_residual(&m, &ws, &goal, &mut e).unwrap();
    goal_jacobian(&m, &ws, &q, &goal, &chain, &col_of, &mut jac, 0).unwrap();
    let free = [1usize, 3];
    for r in free {
        assert_eq!(e[r], 0.0);
        assert!(jac.row(r).iter().all(|&x| x == 0.0));
    }
    let h = 1e-6;
    let (mut qp, mut qm) = (q.clone(), q.clone());
    for k in 0..nv {
        let mut v = vec![0.0; nv];
        v[k] = h;
        m.integrate(&q, &v, &mut qp).unwrap();
        v[k] = -h;
        m.integrate(&q, &v, &mut qm).unwrap();
        let (mut ep, mut em) = ([0.0; 6], [0.0; 6]);
        forward_kinematics(&m, &qp, &mut ws).unwrap();
        goal_residual(&m, &ws, &goal, &mut ep).unwrap();
        forward_kinematics(&m, &qm, &mut ws).unwrap();
        goal_residual(&m, &ws, &goal, &mut em).unwrap();
        for r in 0..6 {
            let fd = (ep[r] - em[r]) / (2.0 * h);
            assert!(
                (fd - jac[(r, k)]).abs() < 1e-6,
                "row {r} column {k}: {} vs {fd}",
                jac[(r, k)]
            );
        }
    }
}

#[test]
fn free_axes_are_refused_where_they_cannot_be_served() {
    let m = panda();
    let base = m.frame("panda_link0").unwrap();
    let tip = m.frame("panda_link8").unwrap();
    let goal = Goal::new(tip, Target::Position(Vec3::new(0.3, 0.2, 0.5)))
        .with_axes(Axes::position(true, false, true));
    let p = Problem::new(&m, base, vec![goal], SolveOptions::default()).unwrap();
    let mut ws = Workspace::new(&m);
    let mut q = m.neutral();
    m.clamp_to_limits(&mut q).unwrap();
    let before = q.clone();
    assert!(matches!(
        Ccd::new().solve(&m, &p, &mut ws, &mut q),
        Err(SolveError::NotServed { solver: "ccd", .. })
    ));
    assert_eq!(q, before);
    // Every axis of a position goal free, or free axes on an aim goal: nothing to serve.
    let none =
        Goal::new(tip, Target::Position(Vec3::x())).with_axes(Axes::position(false, false, false));
    assert!(matches!(
        Problem::new(&m, base, vec![none], SolveOptions::default()),
        Err(SolveError::BadAxes { index: 0, .. })
    ));
    let aim = Goal::new(
        tip,
        Target::Aim {
            axis: Vec3::z(),
            point: Vec3::new(1.0, 0.0, 0.0),
        },
    )
    .with_axes(Axes::orientation(true, true, false));
    assert!(matches!(
        Problem::new(&m, base, vec![aim], SolveOptions::default()),
        Err(SolveError::BadAxes { index: 0, .. })
    ));
}
