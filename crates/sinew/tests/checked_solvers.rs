//! Every `Solver::solve` refuses a workspace of another model and a problem made for another
//! model (its frames, chain joints or degrees of freedom: `SolveError::Kinematics`; its cones:
//! `SolveError::Limit`) as a typed error, never a panic, and leaves the caller's
//! configuration as it was: Differential (LM and DLS), CCD, FABRIK, two-bone, the arm solver and
//! Auto. The valid call on the same model still reaches the target, checked against the planar
//! two-link closed form (law of cosines and forward kinematics written out here).

use sinew::kinematics::{KinematicsError, Workspace};
use sinew::limit::{Cone, LimitError, Limits};
use sinew::math::{Iso3, Quat, Real, Vec3};
use sinew::model::{JointId, JointKind, Model, ModelBuilder, ModelError};
use sinew::solver::analytic::TwoBone;
use sinew::solver::arm::ArmSolver;
use sinew::solver::ccd::Ccd;
use sinew::solver::fabrik::Fabrik;
use sinew::solver::{Auto, Differential, Problem, SolveError, SolveOptions, Solver, Status};
use sinew::task::goal::{Goal, Target};
use sinew_testkit::chains::planar;

/// Reachable by the unit two-link arm (distance 1.5 from the first pivot, links 1 and 1).
const TARGET: (Real, Real) = (1.2, 0.9);

fn solvers() -> Vec<(&'static str, Box<dyn Solver>)> {
    vec![
        ("lm", Box::new(Differential::lm())),
        ("dls", Box::new(Differential::dls(0.05))),
        ("ccd", Box::new(Ccd::new())),
        ("fabrik", Box::new(Fabrik::new())),
        ("two-bone", Box::new(TwoBone::new())),
        ("arm", Box::new(ArmSolver::default())),
        ("auto", Box::new(Auto::new())),
    ]
}

/// A position goal on `frame` of `m`, from the frame of its first joint.
fn problem(m: &Model, frame: &str) -> Problem {
    let f = m.frame(frame).unwrap();
    let base = m.frame("j0").unwrap();
    let goal = Goal::new(f, Target::Position(Vec3::new(TARGET.0, TARGET.1, 0.0)));
    Problem::new(m, base, vec![goal], SolveOptions::default()).unwrap()
}

fn kin(e: KinematicsError) -> SolveError {
    SolveError::Kinematics(e)
}

#[test]
fn every_solver_refuses_a_workspace_of_another_model() {
    let m = planar(2);
    let p = problem(&m, "tip");
    let start = [0.3, 0.4];
    for (name, mut s) in solvers() {
        for other in [planar(3), planar(1)] {
            let mut ws = Workspace::new(&other);
            let mut q = start;
            let err = s.solve(&m, &p, &mut ws, &mut q).unwrap_err();
            assert_eq!(
                err,
                kin(KinematicsError::Workspace {
                    expected: 2,
                    found: other.joints().len()
                }),
                "{name}"
            );
            assert_eq!(q, start, "{name}: the configuration is unchanged");
        }
    }
}

#[test]
fn every_solver_refuses_a_problem_made_for_another_model() {
    let m = planar(2);
    let big = planar(3);
    let start = [0.3, 0.4];
    // The three-link tip is frame 3: out of range of the two-link model's three frames.
    let p_tip = problem(&big, "tip");
    // Frame "j2" is id 2, in range (the two-link tip), but its chain moves joint 2.
    let p_j2 = problem(&big, "j2");
    let cases = [
        (
            &p_tip,
            ModelError::OutOfRange {
                what: "frame",
                index: 3,
                count: 3,
            },
        ),
        (
            &p_j2,
            ModelError::OutOfRange {
                what: "joint",
                index: 2,
                count: 2,
            },
        ),
    ];
    for (name, mut s) in solvers() {
        for (p, want) in &cases {
            let mut ws = Workspace::new(&m);
            let mut q = start;
            let err = s.solve(&m, p, &mut ws, &mut q).unwrap_err();
            assert_eq!(err, kin(KinematicsError::Model(want.clone())), "{name}");
            assert_eq!(q, start, "{name}: the configuration is unchanged");
        }
    }
}

/// The planar two-link closed form: the elbow angle from the law of cosines, the shoulder from
/// the target's direction less the elbow's offset.
fn closed_form(x: Real, y: Real, elbow_sign: Real) -> (Real, Real) {
    let c2 = ((x * x + y * y - 2.0) / 2.0).clamp(-1.0, 1.0);
    let t2 = elbow_sign * c2.acos();
    let t1 = y.atan2(x) - t2.sin().atan2(1.0 + t2.cos());
    (t1, t2)
}

fn wrap(a: Real) -> Real {
    (a + std::f64::consts::PI as Real).rem_euclid(2.0 * std::f64::consts::PI as Real)
        - std::f64::consts::PI as Real
}

#[test]
fn the_valid_call_still_reaches_the_closed_form_solution() {
    let m = planar(2);
    let p = problem(&m, "tip");
    let tol = p.options.position_tolerance;
    for (name, mut s) in solvers() {
        let mut ws = Workspace::new(&m);
        let mut q = [0.3, 0.4];
        let r = match s.solve(&m, &p, &mut ws, &mut q) {
            Ok(r) => r,
            // The arm solver serves 6- and 7-joint arms only, FABRIK and two-bone a ball joint
            // (see `ball_and_hinge_solvers_refuse_foreign_input_and_reach_the_closed_form`):
            // a typed refusal, q kept.
            Err(SolveError::Unsupported(_)) if matches!(name, "arm" | "fabrik" | "two-bone") => {
                assert_eq!(q, [0.3, 0.4]);
                continue;
            }
            Err(e) => panic!("{name}: {e}"),
        };
        assert_eq!(r.status, Status::Converged, "{name}");
        // Forward kinematics written out: the tip of links 1 and 1.
        let (x, y) = (
            q[0].cos() + (q[0] + q[1]).cos(),
            q[0].sin() + (q[0] + q[1]).sin(),
        );
        let d = ((x - TARGET.0).powi(2) + (y - TARGET.1).powi(2)).sqrt();
        assert!(d <= tol * 1.0001, "{name}: tip off by {d}");
        // The angles are one of the closed form's two branches (the elbow's sign from q).
        let sign = if wrap(q[1]) >= 0.0 { 1.0 } else { -1.0 };
        let (t1, t2) = closed_form(TARGET.0, TARGET.1, sign);
        // A position error `tol` moves the angles by at most about tol / (reach lost at the
        // elbow, sin t2): a loose bound of 100 tol covers it for this target.
        for (got, want) in [(q[0], t1), (q[1], t2)] {
            let e = wrap(got - want).abs();
            assert!(e <= 100.0 * tol, "{name}: angle off by {e}");
        }
    }
}

/// Two unit links: a ball shoulder and a hinge elbow about z (the two-bone solver's and
/// FABRIK's chain).
fn ball_and_hinge() -> Model {
    let mut b = ModelBuilder::new("ball-hinge");
    b.joint("j0", None, JointKind::Spherical, Iso3::identity());
    b.joint(
        "j1",
        Some("j0"),
        JointKind::Revolute {
            axis: Vec3::z_axis(),
        },
        Iso3::translation(1.0, 0.0, 0.0),
    );
    b.frame("tip", Some("j1"), Iso3::translation(1.0, 0.0, 0.0));
    b.finish().unwrap()
}

#[test]
fn ball_and_hinge_solvers_refuse_foreign_input_and_reach_the_closed_form() {
    let m = ball_and_hinge();
    let p = problem(&m, "tip");
    let tol = p.options.position_tolerance;
    let start = {
        let r0 = Quat::from_euler_angles(0.0, 0.2, 0.3).coords;
        [r0[0], r0[1], r0[2], r0[3], 0.4]
    };
    let big = planar(3);
    for (name, mut s) in [
        ("fabrik", Box::new(Fabrik::new()) as Box<dyn Solver>),
        ("two-bone", Box::new(TwoBone::new())),
        ("ccd", Box::new(Ccd::new())),
        ("lm", Box::new(Differential::lm())),
    ] {
        // Refusals first: a foreign workspace and a problem of the three-link planar model.
        let mut q = start;
        let err = s
            .solve(&m, &p, &mut Workspace::new(&big), &mut q)
            .unwrap_err();
        let want = KinematicsError::Workspace {
            expected: 2,
            found: 3,
        };
        assert_eq!(err, kin(want), "{name}");
        assert_eq!(q, start, "{name}");
        let err = s
            .solve(&m, &problem(&big, "tip"), &mut Workspace::new(&m), &mut q)
            .unwrap_err();
        let want = ModelError::OutOfRange {
            what: "frame",
            index: 3,
            count: 3,
        };
        assert_eq!(err, kin(KinematicsError::Model(want)), "{name}");
        assert_eq!(q, start, "{name}");
        // The valid call.
        let mut ws = Workspace::new(&m);
        let r = s.solve(&m, &p, &mut ws, &mut q).unwrap();
        assert_eq!(r.status, Status::Converged, "{name}");
        // Forward kinematics written out (the quaternion stored x, y, z, w).
        let r0 = Quat::from_quaternion(nalgebra::Quaternion::new(q[3], q[0], q[1], q[2]));
        let x = Vec3::x();
        let elbow = nalgebra::Rotation3::from_axis_angle(&Vec3::z_axis(), q[4]);
        let tip = r0 * (x + elbow * x);
        let d = (tip - Vec3::new(TARGET.0, TARGET.1, 0.0)).norm();
        assert!(d <= tol * 1.0001, "{name}: tip off by {d}");
        // The law of cosines: the elbow bends by the angle whose cosine is (d^2 - 2) / 2.
        let dist2 = TARGET.0 * TARGET.0 + TARGET.1 * TARGET.1;
        let want = ((dist2 - 2.0) / 2.0).acos();
        let got = wrap(q[4]).abs();
        assert!(
            (got - want).abs() <= 100.0 * tol,
            "{name}: bend {got}, closed form {want}"
        );
    }
}

/// Limits with a wide cone on `joint` of `m` (it holds every pose the tests reach).
fn wide_cone_limits(m: &Model, joint: usize) -> Limits {
    let mut l = Limits::default();
    let cone = Cone {
        bone: Vec3::x(),
        centre: Vec3::x(),
        swing: 3.0,
        twist_min: -3.0,
        twist_max: 3.0,
    };
    l.set_cone(m, JointId(joint), cone).unwrap();
    l
}

#[test]
fn every_solver_refuses_cones_and_degrees_of_freedom_of_another_model() {
    let m = planar(2);
    let start = [0.3, 0.4];
    let ball = ball_and_hinge();
    // The same joint and frame counts as the planar arm, but four degrees of freedom: the
    // problem's chain moves tangent indices 0..4, out of the planar arm's two.
    let p_ball = problem(&ball, "tip");
    // The planar arm's own problem with the limits of the ball model: a cone on joint 0, a
    // hinge here.
    let mut p_cone = problem(&m, "tip");
    p_cone.limits = wide_cone_limits(&ball, 0);
    // A cone on joint 2 of a three-ball chain: no such joint here.
    let mut p_far = problem(&m, "tip");
    p_far.limits = wide_cone_limits(&sinew_testkit::chains::ball_chain(3, 1), 2);
    let cases = [
        (
            &p_ball,
            kin(KinematicsError::Model(ModelError::OutOfRange {
                what: "degree of freedom",
                index: 3,
                count: 2,
            })),
        ),
        (
            &p_cone,
            SolveError::Limit(LimitError::BadCone {
                joint: 0,
                what: "not a ball joint",
            }),
        ),
        (
            &p_far,
            SolveError::Limit(LimitError::BadCone {
                joint: 2,
                what: "no such joint",
            }),
        ),
    ];
    for (name, mut s) in solvers() {
        for (p, want) in &cases {
            let mut ws = Workspace::new(&m);
            let mut q = start;
            let err = s.solve(&m, p, &mut ws, &mut q).unwrap_err();
            assert_eq!(&err, want, "{name}");
            assert_eq!(q, start, "{name}: the configuration is unchanged");
        }
    }
    // The cones on the model they were set for are served (CCD keeps cones).
    let mut p = problem(&ball, "tip");
    p.limits = wide_cone_limits(&ball, 0);
    let mut ws = Workspace::new(&ball);
    let mut q = ball.neutral();
    let r = Ccd::new().solve(&ball, &p, &mut ws, &mut q).unwrap();
    assert_eq!(r.status, Status::Converged);
}
