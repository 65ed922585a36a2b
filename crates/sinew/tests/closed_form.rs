//! The closed-form solvers against the model's own forward kinematics
//! (`kinematics::forward_kinematics`, independent of the solver): on thousands of random
//! configurations `q` of the UR5 (data/urdf/ur5.urdf) and of spherical-wrist arms built here
//! from published parameters, every returned solution reaches the pose of `q` within 1e-10 m and
//! 1e-10 rad, `q` itself is among them, no two are the same; and the degenerate poses (wrist
//! singular, shoulder singular, stretched, out of reach) give the right number or none.

use sinew::io::urdf::{UrdfOptions, load_urdf, parse_urdf};
use sinew::kinematics::serial::SerialChain;
use sinew::kinematics::{Workspace, forward_kinematics};
use sinew::math::{Iso3, Real, Rng};
use sinew::model::{Chain, Model};
use sinew::solver::closed_form::{ClosedForm, ClosedFormError, DUPLICATE, Solutions};
use std::f64::consts::PI;
use std::path::Path;

mod closed_form_arms;
use closed_form_arms::{IRB6640_H, IRB6640_P, KR6_H, KR6_P, urdf_from_hp};

/// Tolerances of the issue: every solution's pose within these of the target.
const POSITION_TOL: Real = 1e-10;
const ANGLE_TOL: Real = 1e-10;

/// `q` counts as found when a solution agrees with it to this in every joint (modulo 2 pi):
/// near a double root the computed roots are known to about the square root of the rounding
/// error, well within it.
const FOUND_TOL: Real = 1e-6;

fn robot(file: &str) -> Model {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/urdf")
        .join(file);
    load_urdf(&p, &UrdfOptions::default()).unwrap().model
}

struct Arm {
    model: Model,
    chain: Chain,
    serial: SerialChain,
    ws: Workspace,
}

impl Arm {
    fn new(model: Model, base: &str, tip: &str) -> Arm {
        let chain = Chain::by_name(&model, base, tip).unwrap();
        let serial = SerialChain::new(&model, &chain).unwrap();
        let ws = Workspace::new(&model);
        Arm {
            model,
            chain,
            serial,
            ws,
        }
    }

    fn from_hp(name: &str, h: &[[Real; 3]; 6], p: &[[Real; 3]; 7]) -> Arm {
        let xml = urdf_from_hp(name, h, p, 2.0 * PI);
        Arm::new(
            parse_urdf(&xml, &UrdfOptions::default()).unwrap().model,
            "base",
            "tool",
        )
    }

    /// The tip pose in the base frame for the chain configuration `x`, by the model's generic
    /// forward kinematics.
    fn pose(&mut self, x: &[Real]) -> Iso3 {
        let mut q = vec![0.0; self.model.nq()];
        self.serial.scatter(x, &mut q).unwrap();
        forward_kinematics(&self.model, &q, &mut self.ws).unwrap();
        self.ws
            .frame_pose(&self.model, self.chain.base)
            .unwrap()
            .inverse()
            * self
                .ws
                .frame_pose(&self.model, self.chain.effector)
                .unwrap()
    }
}

fn errors(a: &Iso3, b: &Iso3) -> (Real, Real) {
    (
        (a.translation.vector - b.translation.vector).norm(),
        (a.rotation.inverse() * b.rotation).angle(),
    )
}

fn wrapped(x: Real) -> Real {
    let y = x.rem_euclid(2.0 * PI);
    if y > PI { y - 2.0 * PI } else { y }
}

/// Asserts every solution reaches `target` and no two are one; returns how many there are.
fn check_solutions(arm: &mut Arm, target: &Iso3, sols: &Solutions, what: &str) -> usize {
    let n = sols.dof();
    for (i, s) in sols.as_slice().iter().enumerate() {
        assert!(s.q[..n].iter().all(|x| x.is_finite()), "{what}: {s:?}");
        let reached = arm.pose(&s.q[..n]);
        let (dp, da) = errors(&reached, target);
        assert!(
            dp <= POSITION_TOL && da <= ANGLE_TOL,
            "{what}: solution {i} {:?} misses by {dp:e} m, {da:e} rad",
            &s.q[..n]
        );
        for t in &sols.as_slice()[..i] {
            let differ = (0..n).any(|k| wrapped(s.q[k] - t.q[k]).abs() > DUPLICATE);
            assert!(differ, "{what}: solutions {:?} and {:?} are one", s.q, t.q);
        }
        // The limits flag says what it says.
        let inside = (0..n).all(|k| {
            let (lo, hi) = arm.serial.limits(k).unwrap();
            s.q[k] >= lo && s.q[k] <= hi
        });
        assert_eq!(inside, s.within_limits, "{what}: {s:?}");
    }
    sols.len()
}

fn found(sols: &Solutions, q: &[Real]) -> bool {
    sols.as_slice()
        .iter()
        .any(|s| (0..q.len()).all(|k| wrapped(s.q[k] - q[k]).abs() <= FOUND_TOL))
}

/// Random configurations: every solution reaches the target, and the configuration is found.
fn random_poses(arm: &mut Arm, count: usize, seed: u64) -> [usize; 9] {
    let ik = ClosedForm::new(&arm.serial).unwrap();
    let mut rng = Rng::new(seed);
    let mut sols = Solutions::default();
    let mut histogram = [0; 9];
    for i in 0..count {
        let q: Vec<Real> = (0..6).map(|_| rng.range(-PI, PI)).collect();
        let target = arm.pose(&q);
        ik.solve(&target, None, &mut sols).unwrap();
        let n = check_solutions(arm, &target, &sols, &format!("pose {i} from {q:?}"));
        assert!(
            found(&sols, &q),
            "pose {i}: {q:?} not among {:?}",
            sols.as_slice()
        );
        histogram[n] += 1;
    }
    histogram
}

#[test]
fn ur5_every_solution_reaches_the_target_and_the_configuration_is_among_them() {
    let mut arm = Arm::new(robot("ur5.urdf"), "base_link", "tool0");
    let ik = ClosedForm::new(&arm.serial).unwrap();
    assert_eq!(
        ik.method(),
        "three-parallel (axes 2-4 parallel, 5 and 6 meeting)"
    );
    let h = random_poses(&mut arm, 5000, 11);
    // Solutions come in pairs off the singular and stretched poses.
    assert_eq!(h.iter().step_by(2).sum::<usize>(), 5000, "{h:?}");
}

#[test]
fn irb6640_every_solution_reaches_the_target_and_the_configuration_is_among_them() {
    let mut arm = Arm::from_hp("irb6640", &IRB6640_H, &IRB6640_P);
    let ik = ClosedForm::new(&arm.serial).unwrap();
    assert_eq!(
        ik.method(),
        "spherical wrist (axes 4-6 meeting), axes 2 and 3 parallel"
    );
    let h = random_poses(&mut arm, 5000, 12);
    assert_eq!(h.iter().step_by(2).sum::<usize>(), 5000, "{h:?}");
}

#[test]
fn kr6_every_solution_reaches_the_target_and_the_configuration_is_among_them() {
    let mut arm = Arm::from_hp("kr6", &KR6_H, &KR6_P);
    let h = random_poses(&mut arm, 3000, 13);
    assert_eq!(h.iter().step_by(2).sum::<usize>(), 3000, "{h:?}");
}

#[test]
fn ur5_wrist_singular_pose_gives_one_representative_per_family() {
    let mut arm = Arm::new(robot("ur5.urdf"), "base_link", "tool0");
    let ik = ClosedForm::new(&arm.serial).unwrap();
    let mut sols = Solutions::default();
    // q5 = 0: axis 6 parallel to axes 2-4, so q6 and q2 + q3 + q4 trade off: each of the two
    // shoulders and two elbows is a continuum, given once (q6 at the hint), flagged singular.
    let q = [0.4, -1.1, 1.3, -0.6, 0.0, 0.8];
    let target = arm.pose(&q);
    ik.solve(&target, Some(&q), &mut sols).unwrap();
    let n = check_solutions(&mut arm, &target, &sols, "wrist singular");
    assert!(found(&sols, &q));
    // The shoulder of q has the wrist singular: one q5 (a double root) and up to two elbows,
    // flagged; the other shoulder sees the tool axis elsewhere, and has up to four regular
    // solutions.
    let singular = sols.as_slice().iter().filter(|s| s.singular).count();
    assert!((1..=2).contains(&singular), "{:?}", sols.as_slice());
    assert!(
        n - singular <= 4 && (n - singular).is_multiple_of(2),
        "{:?}",
        sols.as_slice()
    );
    for s in sols.as_slice().iter().filter(|s| s.singular) {
        assert!((wrapped(s.q[0] - q[0])).abs() < 1e-9 && wrapped(s.q[4]).abs() < 1e-7);
    }
    // Without the hint the free joint is 0 and the solutions still reach the target.
    ik.solve(&target, None, &mut sols).unwrap();
    assert_eq!(check_solutions(&mut arm, &target, &sols, "no hint"), n);
}

#[test]
fn ur5_stretched_elbow_gives_the_double_root_once() {
    let mut arm = Arm::new(robot("ur5.urdf"), "base_link", "tool0");
    let ik = ClosedForm::new(&arm.serial).unwrap();
    let mut sols = Solutions::default();
    let q = [0.4, -1.1, 0.0, -0.6, 0.9, 0.8];
    let target = arm.pose(&q);
    ik.solve(&target, None, &mut sols).unwrap();
    let n = check_solutions(&mut arm, &target, &sols, "stretched");
    assert!(found(&sols, &q));
    // The shoulder and wrist of q have the elbow's double root once; the other three pairs of
    // shoulder and wrist have two elbows or none: an odd count.
    assert!(!n.is_multiple_of(2), "{:?}", sols.as_slice());
    assert!(sols.as_slice().iter().all(|s| !s.singular));
}

#[test]
fn targets_out_of_reach_or_not_finite_have_no_solution() {
    let mut ur5 = Arm::new(robot("ur5.urdf"), "base_link", "tool0");
    let mut irb = Arm::from_hp("irb6640", &IRB6640_H, &IRB6640_P);
    let mut sols = Solutions::default();
    for arm in [&mut ur5, &mut irb] {
        let ik = ClosedForm::new(&arm.serial).unwrap();
        let far = Iso3::translation(10.0, 0.0, 1.0);
        ik.solve(&far, None, &mut sols).unwrap();
        assert!(sols.is_empty(), "{:?}", sols.as_slice());
        let nan = Iso3::translation(Real::NAN, 0.0, 0.0);
        ik.solve(&nan, None, &mut sols).unwrap();
        assert!(sols.is_empty());
        // Any pose of the arm scaled out by half its reach again is beyond it.
        let mut beyond = arm.pose(&[0.3, -0.5, 0.2, 0.2, 0.6, 0.1]);
        beyond.translation.vector *= 1.5 * 3.0 / beyond.translation.vector.norm();
        ik.solve(&beyond, None, &mut sols).unwrap();
        assert!(sols.is_empty(), "{:?}", sols.as_slice());
    }
}

#[test]
fn irb6640_wrist_and_shoulder_singular_poses() {
    let mut arm = Arm::from_hp("irb6640", &IRB6640_H, &IRB6640_P);
    let ik = ClosedForm::new(&arm.serial).unwrap();
    let mut sols = Solutions::default();
    // q5 = 0: axes 4 and 6 in line; q4 and q6 trade off. Four placements of the wrist, one
    // representative each.
    let q = [0.4, 0.3, -0.2, 0.7, 0.0, -0.5];
    let target = arm.pose(&q);
    ik.solve(&target, Some(&q), &mut sols).unwrap();
    let n = check_solutions(&mut arm, &target, &sols, "wrist");
    assert!(found(&sols, &q));
    // The wrist singularity depends on the arm's placement of the wrist: the placement of q
    // has it (one representative, flagged), the others up to two regular solutions each.
    let singular = sols.as_slice().iter().filter(|s| s.singular).count();
    assert!(
        singular >= 1 && (n - singular).is_multiple_of(2),
        "{:?}",
        sols.as_slice()
    );
    // The wrist point on axis 1 (x = y = 0 of the base frame): q1 is free. The wrist point
    // is 1.1425 m forward and 0.2 m up from joint 3; with joint 2 at 0.32 m out, q2 and q3 that
    // bring it over the base axis exist; find them by bisection on the generic FK.
    let wrist_x = |arm: &mut Arm, q2: Real, q3: Real| {
        let t = arm.pose(&[0.0, q2, q3, 0.0, 0.0, 0.0]);
        // The wrist point is the flange point 0.2 m back along the tool's x axis.
        (t * nalgebra::Point3::new(-0.2, 0.0, 0.0)).x
    };
    let q3 = -0.3;
    let (mut lo, mut hi) = (-1.5, 0.0);
    assert!(wrist_x(&mut arm, lo, q3) < 0.0 && wrist_x(&mut arm, hi, q3) > 0.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if wrist_x(&mut arm, mid, q3) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let q = [0.9, 0.5 * (lo + hi), q3, 0.4, 0.8, -0.3];
    let target = arm.pose(&q);
    ik.solve(&target, Some(&q), &mut sols).unwrap();
    let n = check_solutions(&mut arm, &target, &sols, "shoulder");
    assert!(found(&sols, &q));
    assert!(sols.as_slice().iter().any(|s| s.singular));
    assert!((2..=8).contains(&n), "{:?}", sols.as_slice());
}

#[test]
fn the_chooser_takes_the_nearest_solution_within_the_limits() {
    let arm = Arm::new(robot("ur5.urdf"), "base_link", "tool0");
    let ik = ClosedForm::new(&arm.serial).unwrap();
    let mut sols = Solutions::default();
    let q = [0.4, -1.1, 1.3, -0.6, 0.9, 0.8];
    let target = arm.serial.tip_pose(&q).unwrap();
    ik.solve(&target, None, &mut sols).unwrap();
    let mut out = [0.0; 6];
    let seed = [0.45, -1.0, 1.2, -0.5, 1.0, 0.7];
    ik_nearest(&ik, &sols, &seed, &mut out);
    for k in 0..6 {
        assert!((out[k] - q[k]).abs() < 1e-9, "{out:?} vs {q:?}");
    }
    // A seed a whole turn away on joint 6 takes the turn (UR joints range over +-2 pi).
    let seed2 = [0.45, -1.0, 1.2, -0.5, 1.0, 0.7 - 2.0 * PI];
    ik_nearest(&ik, &sols, &seed2, &mut out);
    assert!((out[5] - (q[5] - 2.0 * PI)).abs() < 1e-9, "{out:?}");
    // Limits narrowed so that only other solutions are within them: the chooser takes one of
    // those even though q is nearer the seed.
    let mut limits = ik.limits().to_vec();
    limits[2] = (-PI, 0.0);
    let (i, inside) = sols.nearest(&seed, &limits, &mut out).unwrap().unwrap();
    assert!(inside && out[2] <= 0.0, "{out:?} ({i})");
}

fn ik_nearest(ik: &ClosedForm, sols: &Solutions, seed: &[Real], out: &mut [Real]) {
    sols.nearest(seed, ik.limits(), out).unwrap().unwrap();
}

#[test]
fn arms_of_other_geometries_are_refused_with_the_reason() {
    // The Panda's seven joints: a 6R solver refuses the count.
    let m = robot("franka_panda.urdf");
    let chain = Chain::by_name(&m, "panda_link0", "panda_hand_tcp").unwrap();
    let serial = SerialChain::new(&m, &chain).unwrap();
    assert!(matches!(
        ClosedForm::new(&serial),
        Err(ClosedFormError::JointCount {
            expected: 6,
            dof: 7
        })
    ));
    // A 6R arm with no three axes meeting and no three parallel.
    let h = [
        [0.0, 0.0, 1.0],
        [0.0, 1.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, 1.0, 0.0],
        [1.0, 0.0, 0.0],
    ];
    let p = [
        [0.0, 0.0, 0.0],
        [0.1, 0.0, 0.3],
        [0.0, 0.1, 0.3],
        [0.2, 0.0, 0.1],
        [0.0, 0.1, 0.2],
        [0.1, 0.0, 0.1],
        [0.1, 0.0, 0.0],
    ];
    let arm = Arm::from_hp("odd", &h, &p);
    let e = ClosedForm::new(&arm.serial).unwrap_err();
    assert!(matches!(e, ClosedFormError::Geometry(_)), "{e}");
}

#[test]
fn the_reversed_chain_is_recognised_too() {
    // The KR6 read from its tool: a spherical shoulder and axes 4 and 5 parallel.
    let mut h = KR6_H;
    h.reverse();
    // The same arm with the joint order reversed: offsets in reverse, the tool offset first.
    let mut p = [[0.0; 3]; 7];
    for k in 0..7 {
        p[k] = KR6_P[6 - k];
    }
    let mut arm = Arm::from_hp("kr6-reversed", &h, &p);
    let ik = ClosedForm::new(&arm.serial).unwrap();
    let mut rng = Rng::new(5);
    let mut sols = Solutions::default();
    for i in 0..1000 {
        let q: Vec<Real> = (0..6).map(|_| rng.range(-PI, PI)).collect();
        let target = arm.pose(&q);
        ik.solve(&target, None, &mut sols).unwrap();
        check_solutions(&mut arm, &target, &sols, &format!("reversed {i}"));
        assert!(found(&sols, &q));
    }
}

#[test]
fn a_geometry_right_only_to_the_tolerance_is_refined_on_the_chain_itself() {
    // A UR5-like arm (the UR5's published offsets) whose elbow axis is tilted by 1e-10 rad:
    // recognised as three parallel axes (within 1e-9 rad), so the closed form is off by about
    // the tilt times the arm's size, and each solution is refined by Newton steps on the chain's
    // own kinematics.
    let h = [
        [0.0, 0.0, 1.0],
        [0.0, 1.0, 0.0],
        [1e-10, 1.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, -1.0],
        [0.0, 1.0, 0.0],
    ];
    let p = [
        [0.0, 0.0, 0.089159],
        [0.0, 0.13585, 0.0],
        [0.0, -0.1197, 0.425],
        [0.0, 0.0, 0.39225],
        [0.0, 0.093, 0.0],
        [0.0, 0.0, 0.09465],
        [0.0, 0.0823, 0.0],
    ];
    let mut arm = Arm::from_hp("ur5-tilted", &h, &p);
    let ik = ClosedForm::new(&arm.serial).unwrap();
    assert!(ik.refines());
    let exact = Arm::from_hp("ur5-exact", &IRB6640_H, &IRB6640_P);
    assert!(!ClosedForm::new(&exact.serial).unwrap().refines());
    let mut rng = Rng::new(21);
    let mut sols = Solutions::default();
    for i in 0..1000 {
        let q: Vec<Real> = (0..6).map(|_| rng.range(-PI, PI)).collect();
        let target = arm.pose(&q);
        ik.solve(&target, None, &mut sols).unwrap();
        check_solutions(&mut arm, &target, &sols, &format!("tilted {i}"));
        assert!(found(&sols, &q), "tilted {i}: {q:?}");
    }
}
