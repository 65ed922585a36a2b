//! 7R arms by a held joint: the Panda (data/urdf/franka_panda.urdf) and the KUKA iiwa 14
//! (data/urdf/kuka_iiwa14.urdf). For random configurations `q` within the limits, the
//! closed form with one joint held at `q`'s own value returns solutions that all reach the pose
//! of `q` by the model's generic forward kinematics (1e-10 m, 1e-10 rad), with `q` among them;
//! a sweep of the held joint finds solutions within the limits.

use sinew::io::urdf::{UrdfOptions, load_urdf};
use sinew::kinematics::serial::SerialChain;
use sinew::kinematics::{Workspace, forward_kinematics};
use sinew::math::{Iso3, Real, Rng};
use sinew::model::{Chain, Model};
use sinew::solver::closed_form::{ClosedForm, ClosedFormError, Solutions};
use std::f64::consts::PI;
use std::path::Path;

fn arm(file: &str, base: &str, tip: &str) -> (Model, Chain, SerialChain) {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/urdf")
        .join(file);
    let model = load_urdf(&p, &UrdfOptions::default()).unwrap().model;
    let chain = Chain::by_name(&model, base, tip).unwrap();
    let serial = SerialChain::new(&model, &chain).unwrap();
    (model, chain, serial)
}

fn pose(model: &Model, chain: &Chain, serial: &SerialChain, x: &[Real]) -> Iso3 {
    let mut q = model.neutral();
    serial.scatter(x, &mut q).unwrap();
    let mut ws = Workspace::new(model);
    forward_kinematics(model, &q, &mut ws).unwrap();
    ws.frame_pose(model, chain.base).unwrap().inverse()
        * ws.frame_pose(model, chain.effector).unwrap()
}

fn wrapped(x: Real) -> Real {
    let y = x.rem_euclid(2.0 * PI);
    if y > PI { y - 2.0 * PI } else { y }
}

fn random_within(serial: &SerialChain, rng: &mut Rng) -> Vec<Real> {
    (0..serial.dof())
        .map(|k| {
            let (lo, hi) = serial.limits(k).unwrap();
            rng.range(lo.max(-PI), hi.min(PI))
        })
        .collect()
}

/// Random configurations within the limits, the joint `free` held at its own value.
fn check_held(file: &str, base: &str, tip: &str, free: usize, count: usize) {
    let (model, chain, serial) = arm(file, base, tip);
    let ik = ClosedForm::with_free(&serial, free).unwrap();
    let mut rng = Rng::new(3);
    let mut sols = Solutions::default();
    let mut total = 0;
    for i in 0..count {
        let q = random_within(&serial, &mut rng);
        let target = pose(&model, &chain, &serial, &q);
        ik.solve_at(&target, q[free], None, &mut sols).unwrap();
        assert!(sols.len() <= 8);
        for s in sols.as_slice() {
            let x = pose(&model, &chain, &serial, &s.q[..7]);
            let dp = (x.translation.vector - target.translation.vector).norm();
            let da = (x.rotation.inverse() * target.rotation).angle();
            assert!(
                dp <= 1e-10 && da <= 1e-10,
                "{file} pose {i}: {s:?}: {dp:e} m {da:e} rad"
            );
            assert!(wrapped(s.q[free] - q[free]).abs() < 1e-12);
        }
        let found = sols
            .as_slice()
            .iter()
            .any(|s| (0..7).all(|k| wrapped(s.q[k] - q[k]).abs() < 1e-6));
        assert!(
            found,
            "{file} pose {i}: {q:?} not among {:?}",
            sols.as_slice()
        );
        // q is within the limits, so the solution that is q is flagged so.
        assert!(sols.as_slice().iter().any(|s| s.within_limits));
        total += sols.len();
    }
    assert!(total >= count);
}

#[test]
fn panda_with_joint_7_held_is_a_spherical_shoulder_arm() {
    let (_, _, serial) = arm("franka_panda.urdf", "panda_link0", "panda_link8");
    let ik = ClosedForm::with_free(&serial, 6).unwrap();
    // Axes 1-3 meet at the shoulder; read from the tool, axes 6 and 5 meet (no offset between
    // them), so the reversed chain is a spherical wrist with its first two axes meeting.
    assert_eq!(
        ik.method(),
        "spherical shoulder (axes 1-3 meeting), axes 5 and 6 meeting"
    );
    check_held("franka_panda.urdf", "panda_link0", "panda_link8", 6, 2000);
    check_held("franka_panda.urdf", "panda_link0", "panda_hand_tcp", 6, 500);
}

#[test]
fn panda_with_joint_6_held_is_solved_too() {
    // Axes 5 and 7 both cross axis 6 at right angles in one plane: holding joint 6 leaves them
    // meeting, and the shoulder is spherical.
    check_held("franka_panda.urdf", "panda_link0", "panda_link8", 5, 1000);
}

#[test]
fn panda_joints_whose_holding_leaves_no_solved_geometry_are_refused() {
    let (_, _, serial) = arm("franka_panda.urdf", "panda_link0", "panda_link8");
    // Holding joint 1, 2, 3, 4 or 5 leaves the offsets of joints 4 (0.0825 m) and 7 (0.088 m)
    // between any three axes that could meet: neither a spherical end nor three parallel axes.
    for k in 0..5 {
        let e = ClosedForm::with_free(&serial, k).unwrap_err();
        assert!(
            matches!(e, ClosedFormError::Geometry(_)),
            "joint {}: {e}",
            k + 1
        );
    }
    assert!(matches!(
        ClosedForm::with_free(&serial, 7),
        Err(ClosedFormError::FreeIndex { index: 7, dof: 7 })
    ));
}

#[test]
fn iiwa_with_joint_3_held_is_a_spherical_wrist_arm() {
    let (_, _, serial) = arm("kuka_iiwa14.urdf", "lbr_iiwa_link_0", "lbr_iiwa_link_7");
    let ik = ClosedForm::with_free(&serial, 2).unwrap();
    // Axes 1 and 2 meet at the shoulder; joint 4 is the elbow; axes 5-7 meet at the wrist.
    assert_eq!(
        ik.method(),
        "spherical wrist (axes 4-6 meeting), axes 1 and 2 meeting"
    );
    check_held(
        "kuka_iiwa14.urdf",
        "lbr_iiwa_link_0",
        "lbr_iiwa_link_7",
        2,
        2000,
    );
}

#[test]
fn a_sweep_of_the_held_joint_finds_solutions_within_the_limits() {
    for (file, base, tip, free) in [
        ("kuka_iiwa14.urdf", "lbr_iiwa_link_0", "lbr_iiwa_link_7", 2),
        ("franka_panda.urdf", "panda_link0", "panda_link8", 6),
    ] {
        let (model, chain, serial) = arm(file, base, tip);
        let ik = ClosedForm::with_free(&serial, free).unwrap();
        let mut rng = Rng::new(9);
        let mut list = Vec::new();
        let mut reached = 0;
        for _ in 0..100 {
            let q = random_within(&serial, &mut rng);
            let target = pose(&model, &chain, &serial, &q);
            ik.sweep(&target, 72, &mut list);
            reached += usize::from(!list.is_empty());
            for s in &list {
                assert!(s.within_limits);
                for k in 0..7 {
                    let (lo, hi) = serial.limits(k).unwrap();
                    assert!(s.q[k] >= lo && s.q[k] <= hi, "{file}: {s:?}");
                }
                let x = pose(&model, &chain, &serial, &s.q[..7]);
                assert!((x.translation.vector - target.translation.vector).norm() <= 1e-10);
                assert!((x.rotation.inverse() * target.rotation).angle() <= 1e-10);
            }
        }
        // A target made from a configuration within the limits has a neighbourhood of the held
        // joint's value with solutions within the limits, unless the configuration sits
        // within one sweep step of a limit; most targets are found.
        assert!(reached >= 90, "{file}: {reached} of 100");
    }
}

#[test]
fn iiwa_with_any_joint_but_the_elbow_held_is_solved() {
    // Axes 1-3 meet at the shoulder, axes 5-7 at the wrist. Holding joint 4, the elbow, leaves
    // the shoulder-wrist distance fixed (a continuum of solutions or none): refused. Holding
    // any other leaves three axes meeting at one end and two meeting or lined up at the other.
    let (_, _, serial) = arm("kuka_iiwa14.urdf", "lbr_iiwa_link_0", "lbr_iiwa_link_7");
    assert!(matches!(
        ClosedForm::with_free(&serial, 3),
        Err(ClosedFormError::Geometry(_))
    ));
    for k in [0, 1, 2, 4, 5, 6] {
        check_held(
            "kuka_iiwa14.urdf",
            "lbr_iiwa_link_0",
            "lbr_iiwa_link_7",
            k,
            300,
        );
    }
}
