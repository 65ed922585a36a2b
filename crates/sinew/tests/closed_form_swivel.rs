//! The KUKA iiwa 14 (data/urdf/kuka_iiwa14.urdf) by its elbow's swivel angle. Each pose is made
//! by the model's generic forward kinematics from a configuration `q`; its swivel angle is
//! measured in the test from the frames of the shoulder (link 2), the elbow (link 4) and the
//! wrist (link 6), whose origins are where axes 1 and 2, 3 and 4, 5 and 6 meet; every solution
//! at that angle reaches the pose (1e-10 m, 1e-10 rad), has that angle, and `q` is among them.

use sinew::io::urdf::{UrdfOptions, load_urdf, parse_urdf};
use sinew::kinematics::serial::{SerialChain, SerialState};
use sinew::kinematics::{Workspace, forward_kinematics};
use sinew::math::{Iso3, Real, Rng, Vec3};
use sinew::model::{Chain, Model};
use sinew::solver::closed_form::{ClosedForm, ClosedFormError, DUPLICATE, Solution, Solutions};
use std::f64::consts::{PI, TAU};
use std::path::Path;

#[global_allocator]
static GLOBAL: sinew_testkit::alloc::Counting = sinew_testkit::alloc::Counting;

struct Arm {
    model: Model,
    chain: Chain,
    serial: SerialChain,
}

fn load(file: &str, base: &str, tip: &str) -> Arm {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/urdf")
        .join(file);
    let model = load_urdf(&p, &UrdfOptions::default()).unwrap().model;
    let chain = Chain::by_name(&model, base, tip).unwrap();
    let serial = SerialChain::new(&model, &chain).unwrap();
    Arm {
        model,
        chain,
        serial,
    }
}

fn iiwa() -> Arm {
    load("kuka_iiwa14.urdf", "lbr_iiwa_link_0", "lbr_iiwa_link_7")
}

/// The frames of `q`: the tip pose and the origins of links 2, 4 and 6, all in the base frame.
fn frames(arm: &Arm, x: &[Real]) -> (Iso3, [Vec3; 3]) {
    let m = &arm.model;
    let mut q = m.neutral();
    arm.serial.scatter(x, &mut q).unwrap();
    let mut ws = Workspace::new(m);
    forward_kinematics(m, &q, &mut ws).unwrap();
    let base = ws.frame_pose(m, arm.chain.base).unwrap().inverse();
    let at = |name: &str| {
        (base * ws.frame_pose(m, m.frame(name).unwrap()).unwrap())
            .translation
            .vector
    };
    (
        base * ws.frame_pose(m, arm.chain.effector).unwrap(),
        [
            at("lbr_iiwa_link_2"),
            at("lbr_iiwa_link_4"),
            at("lbr_iiwa_link_6"),
        ],
    )
}

/// The conventional SEW angle of the points: from the half-plane through S-W toward the base's
/// z axis (axis 1) to the elbow's, by the right hand about S-W.
fn sew_angle([s, e, w]: [Vec3; 3]) -> Real {
    let d = (w - s).normalize();
    let r = Vec3::z();
    let n1 = (r - d * d.dot(&r)).normalize();
    let n2 = d.cross(&n1);
    let x = e - s;
    n2.dot(&x).atan2(n1.dot(&x))
}

/// How far the measured angle may be from the solver's: the URDF's angles are rounded to
/// 1e-11 rad (`1.57079632679`), so its axes miss the shoulder, elbow and wrist points of the
/// ideal geometry by about 5e-12 rad each, moving the points by less than 1e-10 m over the
/// arm's 1.3 m; seen from the shoulder-wrist line at the elbow's distance `rho` from it, that
/// is an angle of 1e-10 / rho.
fn angle_tol([s, e, w]: [Vec3; 3]) -> Real {
    let d = (w - s).normalize();
    let x = e - s;
    let rho = (x - d * d.dot(&x)).norm();
    1e-12 + 1e-10 / rho
}

/// Away from the singular configurations (joint 2 or 6 at 0 lines up axes 1 and 3 or 5 and 7;
/// joint 4 at 0 stretches the elbow), where a joint is not determined by the pose: there a
/// pose error of 1e-12 m moves a joint by about 1e-12 / sin(q) rad. Within 1e-3 of them, the
/// configuration that made a pose is found only to about 1e-9 rad by its own pose.
fn regular(q: &[Real]) -> bool {
    q[1].sin().abs() >= 1e-3 && q[5].sin().abs() >= 1e-3 && q[3].sin().abs() >= 1e-3
}

fn wrapped(x: Real) -> Real {
    let y = x.rem_euclid(TAU);
    if y > PI { y - TAU } else { y }
}

fn random_within(serial: &SerialChain, rng: &mut Rng) -> Vec<Real> {
    (0..serial.dof())
        .map(|k| {
            let (lo, hi) = serial.limits(k).unwrap();
            rng.range(lo.max(-PI), hi.min(PI))
        })
        .collect()
}

/// Every solution reaches `target` by the model's forward kinematics, all are finite and no two
/// are one; returns whether `q` is among them.
/// Solution `s` reaches `target` by the model's own forward kinematics, to 1e-10 m and 1e-10 rad.
fn assert_reaches(arm: &Arm, target: &Iso3, s: &Solution, what: &str) {
    let (x, _) = frames(arm, &s.q[..7]);
    let dp = (x.translation.vector - target.translation.vector).norm();
    let da = (x.rotation.inverse() * target.rotation).angle();
    assert!(
        dp <= 1e-10 && da <= 1e-10,
        "{what}: {s:?}: {dp:e} m {da:e} rad"
    );
}

/// The iiwa, its swivel closed form, a generator seeded with `seed` and an empty solution set:
/// the set-up of the random-pose tests.
fn iiwa_swivel(seed: u64) -> (Arm, ClosedForm, Rng, Solutions) {
    let arm = iiwa();
    let ik = ClosedForm::with_swivel(&arm.serial).unwrap();
    (arm, ik, Rng::new(seed), Solutions::default())
}

/// Every solution that is not singular has the swivel angle `psi` (measured from its frames).
fn assert_at_angle(arm: &Arm, sols: &Solutions, psi: Real, what: &str) {
    for s in sols.as_slice() {
        let (_, p) = frames(arm, &s.q[..7]);
        if !s.singular {
            assert!(
                wrapped(sew_angle(p) - psi).abs() <= angle_tol(p),
                "{what}: {s:?}"
            );
        }
    }
}

fn check(arm: &Arm, target: &Iso3, sols: &Solutions, q: &[Real], what: &str) -> bool {
    let list = sols.as_slice();
    assert!(list.len() <= 8, "{what}: {} solutions", list.len());
    for (i, s) in list.iter().enumerate() {
        assert!(s.q[..7].iter().all(|x| x.is_finite()), "{what}: {s:?}");
        assert_reaches(arm, target, s, what);
        for t in &list[..i] {
            assert!(
                (0..7).any(|k| wrapped(s.q[k] - t.q[k]).abs() > DUPLICATE),
                "{what}: duplicate {s:?} {t:?}"
            );
        }
    }
    list.iter()
        .any(|s| (0..7).all(|k| wrapped(s.q[k] - q[k]).abs() < 1e-6))
}

#[test]
fn the_iiwa_is_recognised_and_the_angle_is_the_sew_angle() {
    let arm = iiwa();
    let ik = ClosedForm::with_swivel(&arm.serial).unwrap();
    assert!(ik.is_swivel());
    assert_eq!(ik.free_joint(), None);
    assert!(ik.method().contains("swivel"));
    let mut rng = Rng::new(11);
    for _ in 0..500 {
        let q = random_within(&arm.serial, &mut rng);
        let (_, pts) = frames(&arm, &q);
        let psi = ik.swivel_of(&q).unwrap();
        assert!(
            wrapped(psi - sew_angle(pts)).abs() <= angle_tol(pts),
            "{q:?}: {psi} vs {}",
            sew_angle(pts)
        );
    }
    assert_eq!(ik.swivel_of(&[Real::NAN; 7]), None);
    assert_eq!(ik.swivel_of(&[0.0; 6]), None);
}

#[test]
fn every_solution_at_a_poses_own_swivel_angle_reaches_it_and_q_is_among_them() {
    let (arm, ik, mut rng, mut sols) = iiwa_swivel(5);
    for i in 0..3000 {
        let q = random_within(&arm.serial, &mut rng);
        let (target, pts) = frames(&arm, &q);
        let psi = sew_angle(pts);
        ik.solve_at(&target, psi, None, &mut sols).unwrap();
        let found = check(&arm, &target, &sols, &q, &format!("pose {i}"));
        assert!(
            found || !regular(&q),
            "pose {i}: {q:?} not among {:?}",
            sols.as_slice()
        );
        // A pose away from the singular ones has eight solutions, each at the angle asked.
        if sols.as_slice().iter().all(|s| !s.singular) {
            assert_eq!(sols.len(), 8, "pose {i}: {q:?}");
        }
        assert_at_angle(&arm, &sols, psi, &format!("pose {i}"));
        assert!(sols.as_slice().iter().any(|s| s.within_limits));
    }
}

#[test]
fn other_swivel_angles_of_the_same_pose_reach_it_too() {
    let (arm, ik, mut rng, mut sols) = iiwa_swivel(8);
    for i in 0..300 {
        let q = random_within(&arm.serial, &mut rng);
        let (target, _) = frames(&arm, &q);
        let psi = rng.range(-4.0, 4.0);
        ik.solve_at(&target, psi, Some(&q), &mut sols).unwrap();
        check(&arm, &target, &sols, &q, &format!("pose {i} at {psi}"));
        assert!(!sols.is_empty());
        assert_at_angle(&arm, &sols, psi, &format!("pose {i} at {psi}"));
    }
}

#[test]
fn a_stretched_elbow_has_four_solutions_and_beyond_it_none() {
    let (arm, ik, mut rng, mut sols) = iiwa_swivel(21);
    for i in 0..200 {
        let mut q = random_within(&arm.serial, &mut rng);
        q[3] = 0.0;
        let (target, [s, _, w]) = frames(&arm, &q);
        // Stretched: |S - W| = 0.42 + 0.4 m (the URDF's 0.2045 + 0.2155 and 0.1845 + 0.2155).
        assert!(((w - s).norm() - 0.82).abs() < 1e-9);
        let psi = ik.swivel_of(&q).unwrap();
        ik.solve_at(&target, psi, None, &mut sols).unwrap();
        let found = check(&arm, &target, &sols, &q, &format!("stretched {i}"));
        assert!(
            found || q[1].sin().abs() < 1e-3 || q[5].sin().abs() < 1e-3,
            "stretched {i}: {q:?} not among {:?}",
            sols.as_slice()
        );
        // Joint 4 at its one (double) root: two shoulders by two wrists, all singular.
        assert_eq!(sols.len(), 4, "stretched {i}: {:?}", sols.as_slice());
        assert!(
            sols.as_slice()
                .iter()
                .all(|s| s.singular && s.q[3].abs() < 1e-7)
        );
        // Any other angle: four more, reaching the pose.
        ik.solve_at(&target, psi + 1.0, None, &mut sols).unwrap();
        check(&arm, &target, &sols, &q, &format!("stretched {i} turned"));
        assert_eq!(sols.len(), 4);
        // The wrist 1 mm beyond the reach: nothing, at any angle.
        let out = Iso3::from_parts(
            (target.translation.vector + (w - s).normalize() * 1e-3).into(),
            target.rotation,
        );
        for a in [-2.0, 0.0, psi, 3.0] {
            ik.solve_at(&out, a, None, &mut sols).unwrap();
            assert!(sols.is_empty(), "beyond reach {i}: {:?}", sols.as_slice());
        }
    }
    // Folded (joint 4 at pi, beyond its limits): still four, none within the limits.
    let mut q = random_within(&arm.serial, &mut rng);
    q[3] = PI;
    let (target, _) = frames(&arm, &q);
    ik.solve_at(&target, ik.swivel_of(&q).unwrap(), None, &mut sols)
        .unwrap();
    assert!(check(&arm, &target, &sols, &q, "folded"));
    assert_eq!(sols.len(), 4);
    assert!(sols.as_slice().iter().all(|s| !s.within_limits));
}

#[test]
fn the_wrist_on_the_shoulders_axis_has_eight_solutions_at_every_angle() {
    let arm = iiwa();
    let ik = ClosedForm::with_swivel(&arm.serial).unwrap();
    // Joints 1 and 3 at zero keep the arm in one plane; joint 4 is found by bisection so that
    // the wrist point (link 6) is on the base's z axis, the line of axis 1.
    let wrist_x = |q2: Real, q4: Real| {
        let mut st = SerialState::default();
        arm.serial
            .forward(&[0.0, q2, 0.0, q4, 0.0, 0.0, 0.0], &mut st)
            .unwrap();
        st.origin[5].x
    };
    let mut rng = Rng::new(4);
    let mut sols = Solutions::default();
    for i in 0..50 {
        // 0.42 sin q2 = -0.4 sin(q2 +- q4) has one root in (0, 3) or (-3, 0) for these q2.
        let q2 = rng.range(0.3, 0.9);
        let (mut lo, mut hi) = (-3.0, 0.0);
        if wrist_x(q2, lo).signum() == wrist_x(q2, hi).signum() {
            (lo, hi) = (0.0, 3.0);
        }
        assert_ne!(wrist_x(q2, lo).signum(), wrist_x(q2, hi).signum());
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if wrist_x(q2, mid).signum() == wrist_x(q2, lo).signum() {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let mut q = random_within(&arm.serial, &mut rng);
        (q[1], q[2], q[3]) = (q2, 0.0, 0.5 * (lo + hi));
        let (target, [s, _, w]) = frames(&arm, &q);
        let off = (w - s) - Vec3::z() * (w - s).z;
        // On the line to the rounding of the URDF's angles (see angle_tol).
        assert!(off.norm() < 1e-11, "{off:?}");
        let psi = ik.swivel_of(&q).unwrap();
        assert!(psi.is_finite());
        ik.solve_at(&target, psi, None, &mut sols).unwrap();
        let found = check(&arm, &target, &sols, &q, &format!("on the axis {i}"));
        assert!(
            found || !regular(&q),
            "on the axis {i}: {q:?} not among {:?}",
            sols.as_slice()
        );
        assert_eq!(sols.len(), 8);
        for a in [-3.0, -1.0, 0.5, 2.5] {
            ik.solve_at(&target, a, None, &mut sols).unwrap();
            check(&arm, &target, &sols, &q, &format!("on the axis {i} at {a}"));
            assert_eq!(sols.len(), 8);
            for s in sols.as_slice() {
                assert!(wrapped(ik.swivel_of(&s.q[..7]).unwrap() - a).abs() < 1e-9);
            }
        }
    }
}

/// Joint `k` at zero lines up the axes on either side of it (1 and 3, or 5 and 7): the pose
/// fixes only the sum (or difference) of their joints, and the two solutions that differ in the
/// sign of joint `k` are one continuum. Every solution is one of these, on the continuum of the
/// configuration that made the pose.
fn lined_up(k: usize) {
    let (arm, ik, mut rng, mut sols) = iiwa_swivel(31 + k as u64);
    let (a, b) = (k - 1, k + 1);
    for i in 0..200 {
        let mut q = random_within(&arm.serial, &mut rng);
        q[k] = 0.0;
        // Not also near a stretched elbow: there the URDF's rounding (see angle_tol), amplified
        // by the elbow's small distance from the shoulder-wrist line, leaves the pose's axis 3
        // (or 7) up to about 1e-10 rad off axis 1 (or 5), and the double root that joint 2 (or
        // 6) is merged into drops that offset: the solutions reach the pose only to about 2e-10.
        if q[3].sin().abs() < 0.05 {
            continue;
        }
        let (target, _) = frames(&arm, &q);
        ik.solve_at(&target, ik.swivel_of(&q).unwrap(), None, &mut sols)
            .unwrap();
        check(
            &arm,
            &target,
            &sols,
            &q,
            &format!("joint {} at 0, {i}", k + 1),
        );
        // Joint 4's two roots by one shoulder (or wrist) by two wrists (or shoulders).
        assert_eq!(
            sols.len(),
            4,
            "joint {} at 0, {i}: {:?}",
            k + 1,
            sols.as_slice()
        );
        let on_it = sols.as_slice().iter().any(|s| {
            let others = (0..7)
                .filter(|&j| j != a && j != b)
                .all(|j| wrapped(s.q[j] - q[j]).abs() < 1e-6);
            let sum = wrapped(s.q[a] + s.q[b] - q[a] - q[b]).abs() < 1e-6;
            let diff = wrapped(s.q[a] - s.q[b] - q[a] + q[b]).abs() < 1e-6;
            others && (sum || diff)
        });
        assert!(
            on_it,
            "joint {} at 0, {i}: {q:?} in {:?}",
            k + 1,
            sols.as_slice()
        );
    }
}

#[test]
fn a_singular_shoulder_gives_one_solution_per_elbow_and_wrist() {
    lined_up(1);
}

#[test]
fn a_singular_wrist_gives_one_solution_per_elbow_and_shoulder() {
    lined_up(5);
}

#[test]
fn a_swivel_sweep_finds_solutions_within_the_limits() {
    let arm = iiwa();
    let ik = ClosedForm::with_swivel(&arm.serial).unwrap();
    let mut rng = Rng::new(9);
    let mut list = Vec::new();
    let mut reached = 0;
    let values: Vec<Real> = ik.sweep_range(72).collect();
    assert_eq!(values.len(), 72);
    assert_eq!(values[0], -PI);
    assert!((values[1] - values[0] - TAU / 72.0).abs() < 1e-12);
    for _ in 0..100 {
        let q = random_within(&arm.serial, &mut rng);
        let (target, _) = frames(&arm, &q);
        ik.sweep_values(&target, 72, &mut list);
        reached += usize::from(!list.is_empty());
        for (psi, s) in &list {
            assert!(s.within_limits);
            for k in 0..7 {
                let (lo, hi) = arm.serial.limits(k).unwrap();
                assert!(s.q[k] >= lo && s.q[k] <= hi, "{s:?}");
            }
            let (x, p) = frames(&arm, &s.q[..7]);
            assert!((x.translation.vector - target.translation.vector).norm() <= 1e-10);
            assert!((x.rotation.inverse() * target.rotation).angle() <= 1e-10);
            if !s.singular {
                assert!(wrapped(sew_angle(p) - psi).abs() <= angle_tol(p));
            }
        }
    }
    // A configuration within the limits stays within them over a neighbourhood of its angle,
    // wider than a step of 5 degrees unless a joint sits at a limit's edge.
    assert!(reached >= 90, "{reached} of 100");
}

#[test]
fn out_of_reach_and_non_finite_targets_have_no_solution() {
    let arm = iiwa();
    let ik = ClosedForm::with_swivel(&arm.serial).unwrap();
    let mut sols = Solutions::default();
    let far = Iso3::translation(2.0, 0.0, 0.5);
    ik.solve_at(&far, 0.0, None, &mut sols).unwrap();
    assert!(sols.is_empty());
    let (t, _) = frames(&arm, &[0.1, 0.5, 0.2, -1.0, 0.3, 0.4, 0.5]);
    ik.solve_at(&t, Real::NAN, None, &mut sols).unwrap();
    assert!(sols.is_empty());
    ik.solve_at(&t, Real::INFINITY, None, &mut sols).unwrap();
    assert!(sols.is_empty());
    let bad = Iso3::translation(Real::NAN, 0.0, 0.5);
    ik.solve_at(&bad, 0.3, None, &mut sols).unwrap();
    assert!(sols.is_empty());
    // A non-finite hint is ignored.
    ik.solve_at(&t, 0.3, Some(&[Real::NAN; 7]), &mut sols)
        .unwrap();
    assert_eq!(sols.len(), 8);
}

#[test]
fn arms_without_a_spherical_shoulder_and_wrist_are_refused() {
    let panda = load("franka_panda.urdf", "panda_link0", "panda_link8");
    // The Panda's joint 4 and 7 offsets leave its wrist axes apart.
    assert!(matches!(
        ClosedForm::with_swivel(&panda.serial),
        Err(ClosedFormError::Geometry(_))
    ));
    let ur5 = load("ur5.urdf", "base_link", "tool0");
    assert!(matches!(
        ClosedForm::with_swivel(&ur5.serial),
        Err(ClosedFormError::JointCount {
            expected: 7,
            dof: 6
        })
    ));
}

#[test]
fn a_swivel_solve_allocates_nothing() {
    let arm = iiwa();
    let ik = ClosedForm::with_swivel(&arm.serial).unwrap();
    let (t, _) = frames(&arm, &[0.1, 0.5, 0.2, -1.0, 0.3, 0.4, 0.5]);
    let mut sols = Solutions::default();
    let n = sinew_testkit::alloc::allocations(|| {
        for i in 0..100 {
            ik.solve_at(&t, -3.0 + 0.06 * i as Real, None, &mut sols)
                .unwrap();
        }
    });
    assert_eq!(n, 0);
    assert_eq!(sols.len(), 8);
}

/// The data/urdf iiwa with axis 6 moved by `shift` [m] along link 5's x (across axes 5 and 6):
/// the wrist's axes miss each other by that much, within the recognition's tolerance
/// (`LENGTH_TOL` of the arm's size, 1.3e-9 m) but far beyond rounding, so every closed-form
/// solution is off by about `shift` and must be refined.
fn iiwa_with_axis_6_moved(shift: Real) -> Arm {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/urdf/kuka_iiwa14.urdf");
    let text = std::fs::read_to_string(p).unwrap();
    let at = text.find("name=\"lbr_iiwa_joint_6\"").unwrap();
    let old = "xyz=\"0 0 0.2155\"";
    let k = at + text[at..].find(old).unwrap();
    let moved = format!(
        "{}xyz=\"{shift:e} 0 0.2155\"{}",
        &text[..k],
        &text[k + old.len()..]
    );
    let model = parse_urdf(&moved, &UrdfOptions::default()).unwrap().model;
    let chain = Chain::by_name(&model, "lbr_iiwa_link_0", "lbr_iiwa_link_7").unwrap();
    let serial = SerialChain::new(&model, &chain).unwrap();
    Arm {
        model,
        chain,
        serial,
    }
}

/// Every solution at `psi` reaches `target` (by the model's own forward kinematics) to 1e-10 m
/// and 1e-10 rad and, unless singular, has the swivel angle `psi` to 1e-9 rad.
fn check_kept(arm: &Arm, ik: &ClosedForm, target: &Iso3, psi: Real, sols: &Solutions, what: &str) {
    for s in sols.as_slice() {
        assert_reaches(arm, target, s, what);
        if !s.singular {
            let kept = wrapped(ik.swivel_of(&s.q[..7]).unwrap() - psi).abs();
            assert!(kept <= 1e-9, "{what}: {s:?}: swivel off by {kept:e} rad");
        }
    }
}

#[test]
fn refined_solutions_keep_their_swivel_angle_and_reach_the_pose() {
    for (label, arm) in [
        ("data/urdf iiwa", iiwa()),
        ("axis 6 moved by 4e-10 m", iiwa_with_axis_6_moved(4e-10)),
        ("axis 6 moved by -9e-10 m", iiwa_with_axis_6_moved(-9e-10)),
    ] {
        let ik = ClosedForm::with_swivel(&arm.serial).unwrap();
        if label.starts_with("axis") {
            // Its closed form misses by far more than rounding: every solution is refined.
            assert!(ik.refines(), "{label}");
        }
        let mut rng = Rng::new(21);
        let mut sols = Solutions::default();
        let mut counted = 0;
        for i in 0..1500 {
            let q = random_within(&arm.serial, &mut rng);
            let (target, _) = frames(&arm, &q);
            // The pose's own angle (q is then among the solutions), and another one.
            let own = ik.swivel_of(&q).unwrap();
            ik.solve_at(&target, own, None, &mut sols).unwrap();
            check_kept(
                &arm,
                &ik,
                &target,
                own,
                &sols,
                &format!("{label}: pose {i}"),
            );
            if regular(&q) {
                assert!(
                    sols.as_slice()
                        .iter()
                        .any(|s| (0..7).all(|k| wrapped(s.q[k] - q[k]).abs() < 1e-6)),
                    "{label}: pose {i}: {q:?} not among {:?}",
                    sols.as_slice()
                );
            }
            counted += sols.len();
            let psi = rng.range(-PI, PI);
            ik.solve_at(&target, psi, Some(&q), &mut sols).unwrap();
            check_kept(
                &arm,
                &ik,
                &target,
                psi,
                &sols,
                &format!("{label}: pose {i} at {psi}"),
            );
            counted += sols.len();
        }
        // The refinement keeps solutions, it does not drop them: most poses have eight.
        assert!(counted >= 3000 * 6, "{label}: {counted} solutions");
    }
}
