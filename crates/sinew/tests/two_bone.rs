//! Two-bone IK: the planar closed form against forward kinematics, the 3D function on every
//! reachable target, one test per degenerate case, and the solver on built models.

use nalgebra::Unit;
use sinew::kinematics::{Workspace, forward_kinematics};
use sinew::math::{Iso3, Quat, Real, Rng, Vec3, angle_of};
use sinew::model::{JointKind, JointLimit, Model, ModelBuilder};
use sinew::solver::analytic::{
    TwoBone, TwoBoneError, TwoBoneInput, TwoBoneOutput, two_bone, two_bone_2d,
};
use sinew::solver::{Problem, SolveError, SolveOptions, Solver, Status};
use sinew::task::goal::{Goal, Target};
use std::f64::consts::PI;

fn planar_fk(l1: Real, l2: Real, (t1, t2): (Real, Real)) -> (Real, Real) {
    (
        l1 * t1.cos() + l2 * (t1 + t2).cos(),
        l1 * t1.sin() + l2 * (t1 + t2).sin(),
    )
}

fn rand_vec(rng: &mut Rng) -> Vec3 {
    Vec3::new(rng.normal(), rng.normal(), rng.normal())
}

/// Where the limb ends after applying the corrections of `out` to `input`.
fn apply(input: &TwoBoneInput, out: &TwoBoneOutput) -> (Vec3, Vec3) {
    let mid = input.root + out.root_correction * (input.mid - input.root);
    let tip = mid + out.root_correction * out.mid_correction * (input.tip - input.mid);
    (mid, tip)
}

fn finite(out: &TwoBoneOutput) -> bool {
    [out.root_correction, out.mid_correction, out.tip_correction]
        .iter()
        .all(|q| q.coords.iter().all(|c| c.is_finite()))
}

// ----- planar --------------------------------------------------------------------------------

#[test]
fn planar_formula_matches_forward_kinematics() {
    let mut rng = Rng::new(1);
    for _ in 0..2000 {
        let (l1, l2) = (rng.range(0.1, 2.0), rng.range(0.1, 2.0));
        let angles = (rng.range(-PI, PI), rng.range(-PI, PI));
        let (x, y) = planar_fk(l1, l2, angles);
        let s = two_bone_2d(l1, l2, x, y);
        assert!(s.reached);
        for sol in [s.elbow_down, s.elbow_up] {
            let (px, py) = planar_fk(l1, l2, sol);
            assert!(
                (px - x).hypot(py - y) < 1e-9,
                "{l1} {l2} {angles:?}: {sol:?} gives ({px}, {py}) not ({x}, {y})"
            );
        }
        assert!(s.elbow_down.1 >= 0.0 && s.elbow_up.1 <= 0.0);
        // The configuration we started from is one of the two.
        let wrap = |a: Real| sinew::math::wrap_angle(a);
        let ours = if angles.1 >= 0.0 {
            s.elbow_down
        } else {
            s.elbow_up
        };
        assert!(wrap(ours.0 - angles.0).abs() < 1e-6 && wrap(ours.1 - angles.1).abs() < 1e-6);
    }
}

#[test]
fn planar_unreachable_targets_stretch_or_fold_toward_the_target() {
    let (l1, l2) = (1.0, 0.6);
    // Beyond reach: straight along the target direction.
    let s = two_bone_2d(l1, l2, 3.0, 4.0);
    assert!(!s.reached);
    let dir = 4.0_f64.atan2(3.0);
    for sol in [s.elbow_down, s.elbow_up] {
        assert!((sol.0 - dir).abs() < 1e-12 && sol.1.abs() < 1e-12);
    }
    // Closer than |l1 - l2|: folded, the tip on the target ray at distance 0.4.
    let s = two_bone_2d(l1, l2, 0.1, 0.0);
    assert!(!s.reached);
    let (x, y) = planar_fk(l1, l2, s.elbow_down);
    assert!((x - 0.4).abs() < 1e-12 && y.abs() < 1e-12);
    // Longer second bone folded back over the first.
    let s = two_bone_2d(0.6, 1.0, 0.0, 0.1);
    let (x, y) = planar_fk(0.6, 1.0, s.elbow_up);
    assert!(x.abs() < 1e-12 && (y - 0.4).abs() < 1e-12);
}

#[test]
fn planar_degenerate_input_stays_finite() {
    for (l1, l2, x, y) in [
        (0.0, 1.0, 0.5, 0.5),
        (1.0, 0.0, 0.5, 0.5),
        (0.0, 0.0, 0.5, 0.5),
        (1.0, 1.0, 0.0, 0.0),
        (1.0, 0.5, 0.0, 0.0),
        (0.5, 1.0, 0.0, 0.0),
        (1.0, 1.0, 2.0, 0.0),
    ] {
        let s = two_bone_2d(l1, l2, x, y);
        for v in [s.elbow_down.0, s.elbow_down.1, s.elbow_up.0, s.elbow_up.1] {
            assert!(v.is_finite(), "{l1} {l2} {x} {y}: {s:?}");
        }
    }
    // Full reach exactly: straight and reached.
    let s = two_bone_2d(1.0, 1.0, 2.0, 0.0);
    assert!(s.reached && s.elbow_down.0.abs() < 1e-12 && s.elbow_down.1.abs() < 1e-7);
    // Equal bones and a target at the root: folded onto the root, reached.
    let s = two_bone_2d(1.0, 1.0, 0.0, 0.0);
    let (x, y) = planar_fk(1.0, 1.0, s.elbow_down);
    assert!(s.reached && x.hypot(y) < 1e-12);
    // A single non-zero bone points at the target.
    let s = two_bone_2d(0.0, 1.0, 0.0, 2.0);
    assert!(!s.reached && (s.elbow_down.0 - PI / 2.0).abs() < 1e-12);
}

// ----- 3D function -------------------------------------------------------------------------

fn random_limb(rng: &mut Rng) -> TwoBoneInput {
    let root = rand_vec(rng);
    let mid = root + rand_vec(rng).normalize() * rng.range(0.2, 1.5);
    let tip = mid + rand_vec(rng).normalize() * rng.range(0.2, 1.5);
    TwoBoneInput {
        root,
        mid,
        tip,
        ..Default::default()
    }
}

#[test]
fn lands_on_every_reachable_target_and_bends_toward_the_pole() {
    let mut rng = Rng::new(2);
    for i in 0..5000 {
        let mut input = random_limb(&mut rng);
        let (l1, l2) = (
            (input.mid - input.root).norm(),
            (input.tip - input.mid).norm(),
        );
        let d = rng.range((l1 - l2).abs(), l1 + l2);
        input.target = input.root + rand_vec(&mut rng).normalize() * d;
        input.pole = rand_vec(&mut rng);
        let out = two_bone(&input);
        assert!(out.reached, "case {i}");
        let (mid, tip) = apply(&input, &out);
        let scale = l1 + l2;
        assert!(
            (tip - input.target).norm() < 1e-9 * scale,
            "case {i}: {}",
            (tip - input.target).norm()
        );
        // The middle joint lies in the plane of the root-target line and the pole, on its side.
        let e = (input.target - input.root).normalize();
        let pole_perp = input.pole - e * e.dot(&input.pole);
        let n = e.cross(&pole_perp).normalize();
        assert!((mid - input.root).dot(&n).abs() < 1e-9 * scale, "case {i}");
        assert!(
            (mid - input.root).dot(&pole_perp) >= -1e-9 * scale,
            "case {i}"
        );
        assert!(((mid - input.root).norm() - l1).abs() < 1e-9 * scale);
    }
}

#[test]
fn hinge_middle_joint_bends_only_about_its_axis() {
    let mut rng = Rng::new(3);
    for i in 0..2000 {
        let input0 = random_limb(&mut rng);
        let axis = rand_vec(&mut rng).normalize();
        // A target the hinge can reach: bend about the axis, then turn the whole limb.
        let bend = Quat::from_axis_angle(&Unit::new_unchecked(axis), rng.range(-PI, PI));
        let turn = rng.rotation();
        let tip_bent = input0.mid + bend * (input0.tip - input0.mid);
        let target = input0.root + turn * (tip_bent - input0.root);
        let input = TwoBoneInput {
            target,
            mid_axis: Some(axis),
            pole: rand_vec(&mut rng),
            ..input0
        };
        let out = two_bone(&input);
        let (_, tip) = apply(&input, &out);
        let scale = (input.mid - input.root).norm() + (input.tip - input.mid).norm();
        assert!(out.reached, "case {i}");
        assert!((tip - target).norm() < 1e-9 * scale, "case {i}");
        // The bend is a rotation about the hinge axis.
        assert!(
            (out.mid_correction * axis - axis).norm() < 1e-12,
            "case {i}"
        );
    }
}

#[test]
fn degenerate_zero_length_bone() {
    // Upper bone of zero length: the lower bone points at the target.
    let input = TwoBoneInput {
        root: Vec3::zeros(),
        mid: Vec3::zeros(),
        tip: Vec3::new(1.0, 0.0, 0.0),
        target: Vec3::new(0.0, 2.0, 0.0),
        ..Default::default()
    };
    let out = two_bone(&input);
    assert!(finite(&out) && !out.reached);
    let (_, tip) = apply(&input, &out);
    assert!((tip - Vec3::new(0.0, 1.0, 0.0)).norm() < 1e-12);
    // Lower bone of zero length: the upper bone points at the target and reaches it.
    let input = TwoBoneInput {
        mid: Vec3::new(1.0, 0.0, 0.0),
        tip: Vec3::new(1.0, 0.0, 0.0),
        target: Vec3::new(0.0, 0.0, 1.0),
        ..input
    };
    let out = two_bone(&input);
    let (mid, tip) = apply(&input, &out);
    assert!(finite(&out) && out.reached);
    assert!((tip - input.target).norm() < 1e-12 && (mid - tip).norm() < 1e-12);
    // Both zero: nothing to do, nothing reached.
    let out = two_bone(&TwoBoneInput {
        target: Vec3::new(1.0, 1.0, 1.0),
        ..Default::default()
    });
    assert!(finite(&out) && !out.reached);
}

#[test]
fn degenerate_target_at_the_root() {
    let input = TwoBoneInput {
        root: Vec3::zeros(),
        mid: Vec3::new(0.0, -0.5, 0.0),
        tip: Vec3::new(0.1, -0.8, 0.0),
        target: Vec3::zeros(),
        pole: Vec3::z(),
        ..Default::default()
    };
    let out = two_bone(&input);
    assert!(finite(&out));
    let (l1, l2) = (0.5, (input.tip - input.mid).norm());
    let (_, tip) = apply(&input, &out);
    // Folded as far as it goes: the tip at |l1 - l2| from the root.
    assert!((tip.norm() - (l1 - l2 as Real).abs()).abs() < 1e-9);
    assert!(!out.reached);
    // Equal bones fold exactly onto the root.
    let input = TwoBoneInput {
        tip: Vec3::new(0.3, -0.9, 0.0),
        ..input
    };
    let l2 = (input.tip - input.mid).norm();
    let input = TwoBoneInput {
        mid: Vec3::new(0.0, -l2, 0.0),
        ..input
    };
    let out = two_bone(&input);
    let (_, tip) = apply(&input, &out);
    assert!(finite(&out) && out.reached && tip.norm() < 1e-9);
}

#[test]
fn degenerate_target_on_the_pole_line() {
    // The pole points straight at the target: the plane falls back to the current bend plane.
    let input = TwoBoneInput {
        root: Vec3::zeros(),
        mid: Vec3::new(0.5, 0.5, 0.0),
        tip: Vec3::new(1.0, 0.0, 0.0),
        target: Vec3::new(0.0, 1.2, 0.0),
        pole: Vec3::new(0.0, 3.0, 0.0),
        ..Default::default()
    };
    let out = two_bone(&input);
    assert!(finite(&out) && out.reached);
    let (mid, tip) = apply(&input, &out);
    assert!((tip - input.target).norm() < 1e-12);
    // Still in the z = 0 plane the limb was bent in.
    assert!(mid.z.abs() < 1e-12 && tip.z.abs() < 1e-12);
}

#[test]
fn degenerate_target_exactly_at_full_reach() {
    let input = TwoBoneInput {
        root: Vec3::zeros(),
        mid: Vec3::new(0.6, 0.0, 0.0),
        tip: Vec3::new(0.6, 0.4, 0.0),
        target: Vec3::new(0.0, 0.0, 1.0),
        pole: Vec3::x(),
        ..Default::default()
    };
    let out = two_bone(&input);
    assert!(finite(&out) && out.reached);
    let (mid, tip) = apply(&input, &out);
    assert!((tip - input.target).norm() < 1e-9);
    assert!(
        (mid - Vec3::new(0.0, 0.0, 0.6)).norm() < 1e-6,
        "straight: {mid}"
    );
}

#[test]
fn degenerate_target_beyond_reach_stretches_toward_it() {
    let input = TwoBoneInput {
        root: Vec3::new(1.0, 1.0, 1.0),
        mid: Vec3::new(1.5, 1.0, 1.0),
        tip: Vec3::new(1.5, 1.5, 1.0),
        target: Vec3::new(4.0, 5.0, 1.0),
        pole: Vec3::z(),
        ..Default::default()
    };
    let out = two_bone(&input);
    assert!(finite(&out) && !out.reached);
    let (mid, tip) = apply(&input, &out);
    let dir = (input.target - input.root).normalize();
    assert!((mid - (input.root + dir * 0.5)).norm() < 1e-9);
    assert!((tip - (input.root + dir * 1.0)).norm() < 1e-9);
}

#[test]
fn degenerate_target_closer_than_the_bone_difference() {
    let input = TwoBoneInput {
        root: Vec3::zeros(),
        mid: Vec3::new(1.0, 0.0, 0.0),
        tip: Vec3::new(1.0, 0.3, 0.0),
        target: Vec3::new(0.0, 0.2, 0.2),
        pole: Vec3::x(),
        ..Default::default()
    };
    let out = two_bone(&input);
    assert!(finite(&out) && !out.reached);
    let (_, tip) = apply(&input, &out);
    let dir = input.target.normalize();
    assert!((tip - dir * 0.7).norm() < 1e-9, "{tip}");
}

#[test]
fn weight_blends_with_the_input_pose() {
    let mut rng = Rng::new(5);
    let mut input = random_limb(&mut rng);
    input.target = input.root + Vec3::new(0.3, 0.4, 0.2);
    input.weight = 0.0;
    let out = two_bone(&input);
    assert!(angle_of(&out.root_correction) < 1e-15 && angle_of(&out.mid_correction) < 1e-15);
    input.weight = 1.0;
    let full = two_bone(&input);
    input.weight = 0.5;
    let half = two_bone(&input);
    let a = angle_of(&full.root_correction);
    assert!((angle_of(&half.root_correction) - a / 2.0).abs() < 1e-12);
}

#[test]
fn softening_approaches_full_extension_smoothly() {
    let base = TwoBoneInput {
        root: Vec3::zeros(),
        mid: Vec3::new(0.0, -0.5, 0.1),
        tip: Vec3::new(0.0, -1.0, 0.0),
        pole: Vec3::z(),
        soften: 0.8,
        ..Default::default()
    };
    let mut last = 0.0;
    for k in 0..200 {
        let d = 0.5 + k as Real * 0.01;
        let input = TwoBoneInput {
            target: Vec3::new(0.0, -d, 0.0),
            ..base
        };
        let out = two_bone(&input);
        let (_, tip) = apply(&input, &out);
        let reach = tip.norm();
        // Below 0.8 L the target is met; above it the tip lags behind, never quite straight,
        // and keeps moving outward.
        let l = (base.mid.norm()) + (base.tip - base.mid).norm();
        if d <= 0.8 * l {
            assert!((reach - d).abs() < 1e-9 && out.reached);
        } else {
            assert!(reach < d && reach < l && !out.reached);
        }
        assert!(reach >= last - 1e-12);
        last = reach;
    }
}

#[test]
fn tip_orientation_is_applied_to_the_tip_joint() {
    let mut rng = Rng::new(6);
    for _ in 0..100 {
        let mut input = random_limb(&mut rng);
        input.target = input.root + rand_vec(&mut rng) * 0.3;
        input.tip_rotation = rng.rotation();
        let wanted = rng.rotation();
        input.tip_target = Some(wanted);
        let out = two_bone(&input);
        let world =
            out.root_correction * out.mid_correction * out.tip_correction * input.tip_rotation;
        assert!(angle_of(&(world * wanted.inverse())) < 1e-9);
    }
}

#[test]
fn invalid_input_is_refused_without_nan() {
    let mut input = TwoBoneInput {
        mid: Vec3::x(),
        tip: Vec3::new(2.0, 0.0, 0.0),
        ..Default::default()
    };
    input.target = Vec3::new(Real::NAN, 0.0, 0.0);
    assert_eq!(input.validate(), Err(TwoBoneError::NotFinite("target")));
    let out = two_bone(&input);
    assert!(finite(&out) && !out.reached && out.root_correction == Quat::identity());
    input.target = Vec3::x();
    input.weight = 1.5;
    assert!(matches!(
        input.validate(),
        Err(TwoBoneError::OutOfRange { name: "weight", .. })
    ));
    input.weight = 1.0;
    input.mid_axis = Some(Vec3::zeros());
    assert_eq!(input.validate(), Err(TwoBoneError::ZeroAxis));
}

// ----- the solver ----------------------------------------------------------------------------

/// torso (fixed) -> shoulder (ball) -> elbow (ball or hinge about z) -> wrist (ball), with frames
/// `hand` at the wrist and `palm` beyond it.
fn arm(hinge: Option<JointLimit>, shoulder_limit: JointLimit) -> Model {
    let mut b = ModelBuilder::new("arm");
    b.joint(
        "torso",
        None,
        JointKind::Fixed,
        Iso3::translation(0.0, 1.4, 0.0),
    );
    b.joint_with_limit(
        "shoulder",
        Some("torso"),
        JointKind::Spherical,
        Iso3::translation(0.2, 0.0, 0.0),
        shoulder_limit,
    );
    match hinge {
        Some(limit) => b.joint_with_limit(
            "elbow",
            Some("shoulder"),
            JointKind::Revolute {
                axis: Vec3::z_axis(),
            },
            Iso3::translation(0.3, 0.0, 0.0),
            limit,
        ),
        None => b.joint(
            "elbow",
            Some("shoulder"),
            JointKind::Spherical,
            Iso3::translation(0.3, 0.0, 0.0),
        ),
    };
    b.joint(
        "wrist",
        Some("elbow"),
        JointKind::Spherical,
        Iso3::translation(0.25, 0.0, 0.0),
    );
    b.frame("hand", Some("wrist"), Iso3::identity());
    b.frame("palm", Some("wrist"), Iso3::translation(0.08, 0.0, 0.0));
    b.finish().unwrap()
}

/// Where joint `name` is in the last forward kinematics of `ws`.
fn joint_position(m: &Model, ws: &Workspace, name: &str) -> Vec3 {
    ws.joint_pose(m.joint_id(name).unwrap())
        .unwrap()
        .translation
        .vector
}

fn problem(m: &Model, effector: &str, target: Target) -> Problem {
    Problem::new(
        m,
        m.frame("torso").unwrap(),
        vec![Goal::new(m.frame(effector).unwrap(), target)],
        SolveOptions::default(),
    )
    .unwrap()
}

#[test]
fn solver_reaches_forward_kinematics_targets_with_ball_and_hinge_elbows() {
    for hinge in [None, Some(JointLimit::None)] {
        let m = arm(hinge.clone(), JointLimit::None);
        let hand = m.frame("hand").unwrap();
        let mut ws = Workspace::new(&m);
        let mut p = problem(&m, "hand", Target::Position(Vec3::zeros()));
        let mut solver = TwoBone::new();
        for seed in 0..300 {
            let qt = m.random(seed);
            forward_kinematics(&m, &qt, &mut ws).unwrap();
            let target = ws.frame_pose(&m, hand).unwrap();
            p.set_target(0, Target::Pose(target)).unwrap();
            let mut q = m.random(seed + 1000);
            let r = solver.solve(&m, &p, &mut ws, &mut q).unwrap();
            assert_eq!(
                r.status,
                Status::Converged,
                "hinge {hinge:?} seed {seed}: {r:?}"
            );
            assert!(
                r.position_error < 1e-9 && r.orientation_error < 1e-9,
                "{r:?}"
            );
            assert_eq!(r.iterations, 1);
        }
    }
}

#[test]
fn solver_respects_limits_and_says_so() {
    // Elbow bends one way only, by at most 2 rad; shoulder swing within 1 rad of its x axis.
    let m = arm(
        Some(JointLimit::Range {
            lower: 0.0,
            upper: 2.0,
        }),
        JointLimit::SwingTwist {
            axis: Vec3::x_axis(),
            swing: 1.0,
            twist_min: -0.5,
            twist_max: 0.5,
        },
    );
    let mut ws = Workspace::new(&m);
    let mut p = problem(&m, "hand", Target::Position(Vec3::zeros()));
    let mut solver = TwoBone::new();
    let mut rng = Rng::new(8);
    let (mut converged, mut other) = (0, 0);
    for _ in 0..300 {
        let t = Vec3::new(0.2, 1.4, 0.0) + rand_vec(&mut rng).normalize() * rng.range(0.1, 0.5);
        p.set_target(0, Target::Position(t)).unwrap();
        let mut q = m.neutral();
        let r = solver.solve(&m, &p, &mut ws, &mut q).unwrap();
        assert!(m.within_limits(&q, 1e-9).unwrap(), "{q:?}");
        assert!(q.iter().all(|x| x.is_finite()));
        match r.status {
            Status::Converged => {
                converged += 1;
                assert!(r.position_error <= 1e-4)
            }
            Status::Stalled | Status::MaxIterations | Status::Unreachable => other += 1,
            s => panic!("unexpected status {s}"),
        }
    }
    // Some targets fit inside the limits and some do not.
    assert!(converged > 30 && other > 30, "{converged} {other}");
}

#[test]
fn solver_unreachable_target_stretches_the_limb() {
    let m = arm(None, JointLimit::None);
    let mut ws = Workspace::new(&m);
    let target = Vec3::new(1.0, 2.0, 0.7);
    let p = problem(&m, "hand", Target::Position(target));
    let mut q = m.random(3);
    let r = TwoBone::new().solve(&m, &p, &mut ws, &mut q).unwrap();
    assert_eq!(r.status, Status::Unreachable);
    let s = joint_position(&m, &ws, "shoulder");
    let e = joint_position(&m, &ws, "elbow");
    let h = ws.frame_position(&m, m.frame("hand").unwrap()).unwrap();
    let dir = (target - s).normalize();
    assert!((e - (s + dir * 0.3)).norm() < 1e-9 && (h - (s + dir * 0.55)).norm() < 1e-9);
}

#[test]
fn solver_refuses_chains_that_are_not_two_bones() {
    let m = arm(None, JointLimit::None);
    let mut ws = Workspace::new(&m);
    let mut q = m.neutral();
    // The palm is moved by the wrist too: three bones.
    let p = problem(&m, "palm", Target::Position(Vec3::new(0.5, 1.4, 0.2)));
    let err = TwoBone::new().solve(&m, &p, &mut ws, &mut q).unwrap_err();
    assert_eq!(
        err,
        SolveError::Unsupported(sinew::solver::Unsupported::TwoBoneChainLength { bones: 3 })
    );
    let msg = err.to_string();
    assert!(
        msg.contains("exactly two moving joints") && msg.contains("has 3"),
        "{msg}"
    );
    // A longer chain.
    let mut b = ModelBuilder::new("five");
    b.frame("base", None, Iso3::identity());
    for i in 0..5 {
        let parent = (i > 0).then(|| format!("j{}", i - 1));
        b.joint(
            &format!("j{i}"),
            parent.as_deref(),
            JointKind::Spherical,
            Iso3::translation(0.3, 0.0, 0.0),
        );
    }
    b.frame("tip", Some("j4"), Iso3::translation(0.3, 0.0, 0.0));
    let m5 = b.finish().unwrap();
    let p = Problem::from_names(&m5, "base", &[("tip", Target::Position(Vec3::x()))]).unwrap();
    let mut ws5 = Workspace::new(&m5);
    let mut q5 = m5.neutral();
    let err = TwoBone::new()
        .solve(&m5, &p, &mut ws5, &mut q5)
        .unwrap_err();
    assert!(err.to_string().contains("this one has 5"), "{err}");
}

#[test]
fn solver_refuses_a_nan_configuration() {
    let m = arm(None, JointLimit::None);
    let mut ws = Workspace::new(&m);
    let p = problem(&m, "hand", Target::Position(Vec3::new(0.5, 1.4, 0.2)));
    let mut q = m.neutral();
    q[0] = Real::NAN;
    assert!(matches!(
        TwoBone::new().solve(&m, &p, &mut ws, &mut q),
        Err(SolveError::Config(_))
    ));
}

#[test]
fn solver_bends_toward_its_pole() {
    let m = arm(None, JointLimit::None);
    let mut ws = Workspace::new(&m);
    let shoulder = m.joint_id("shoulder").unwrap();
    let elbow = m.joint_id("elbow").unwrap();
    let mut rng = Rng::new(12);
    for _ in 0..200 {
        let pole = rand_vec(&mut rng);
        let a = Vec3::new(0.2, 1.4, 0.0);
        let t = a + rand_vec(&mut rng).normalize() * rng.range(0.1, 0.5);
        let p = problem(&m, "hand", Target::Position(t));
        let mut q = m.random(rng.next_u64());
        let r = TwoBone::with_pole(pole)
            .solve(&m, &p, &mut ws, &mut q)
            .unwrap();
        assert_eq!(r.status, Status::Converged);
        let s = ws.joint_pose(shoulder).unwrap().translation.vector;
        let e = ws.joint_pose(elbow).unwrap().translation.vector;
        let dir = (t - s).normalize();
        let pole_perp = pole - dir * dir.dot(&pole);
        let n = dir.cross(&pole_perp).normalize();
        assert!((e - s).dot(&n).abs() < 1e-9 && (e - s).dot(&pole_perp) >= -1e-9);
    }
}

#[test]
fn solver_target_inside_the_folded_reach_is_unreachable() {
    let m = arm(Some(JointLimit::None), JointLimit::None);
    let mut ws = Workspace::new(&m);
    // 0.3 and 0.25 bones: nothing nearer than 0.05 to the shoulder can be reached.
    let p = problem(&m, "hand", Target::Position(Vec3::new(0.21, 1.41, 0.0)));
    let mut q = m.random(4);
    let r = TwoBone::new().solve(&m, &p, &mut ws, &mut q).unwrap();
    assert_eq!(r.status, Status::Unreachable);
    let s = joint_position(&m, &ws, "shoulder");
    let h = ws.frame_position(&m, m.frame("hand").unwrap()).unwrap();
    assert!(((h - s).norm() - 0.05).abs() < 1e-9, "{}", (h - s).norm());
    assert!(q.iter().all(|x| x.is_finite()));
}
