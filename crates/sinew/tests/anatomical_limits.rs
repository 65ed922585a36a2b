//! The humanoid's anatomical limits (cones, and hinges: a cone that allows a turn about one axis
//! only) as limits of a Problem: random goals on the walk skeleton, solved by the engine (and by
//! CCD and FABRIK, which honour cones too), never leave a limit.
//! The check is independent of the library's swing-twist code: the swing is the angle of the
//! bone from the cone's centre, the twist the angle left about the bone once the smallest
//! rotation taking the bone to its new direction is taken off.

use proptest::prelude::*;
use sinew::humanoid::HumanoidMap;
use sinew::io::bvh::{Bvh, BvhOptions, load_bvh};
use sinew::kinematics::{Workspace, forward_kinematics};
use sinew::limit::anatomical::{AnatomicalLimits, JointAnatomy, LimitPreset};
use sinew::math::{Quat, Real, Vec3};
use sinew::model::{JointId, JointKind, Model};
use sinew::solver::ccd::Ccd;
use sinew::solver::fabrik::Fabrik;
use sinew::solver::{Differential, Problem, SolveOptions, Solver, StepRule};
use sinew::task::goal::{Goal, Target};
use std::path::Path;
use std::sync::OnceLock;

fn walk() -> &'static (Bvh, AnatomicalLimits) {
    static W: OnceLock<(Bvh, AnatomicalLimits)> = OnceLock::new();
    W.get_or_init(|| {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/bvh/games105_walk60.bvh");
        let bvh = load_bvh(&path, &BvhOptions::default()).unwrap();
        let map = HumanoidMap::detect(&bvh.model).unwrap();
        let limits = AnatomicalLimits::new(&bvh.model, &map, &LimitPreset::humanoid()).unwrap();
        (bvh, limits)
    })
}

/// The local rotation of a ball or free joint, read from `q` directly.
fn local(model: &Model, q: &[Real], j: JointId) -> Quat {
    let joint = model.joint(j).unwrap();
    let i = match joint.kind {
        JointKind::Free => joint.q_index + 3,
        _ => joint.q_index,
    };
    // Stored as x, y, z, w.
    Quat::from_quaternion(nalgebra::Quaternion::new(
        q[i + 3],
        q[i],
        q[i + 1],
        q[i + 2],
    ))
}

/// (swing, twist) of `r` against a cone with bone `bone` and centre `centre` [rad].
fn swing_and_twist(r: &Quat, bone: &Vec3, centre: &Vec3) -> (Real, Real) {
    let d = r * bone;
    let swing = d.angle(centre);
    // The smallest rotation taking the bone to `d`; what is left of `r` turns about the bone.
    let s = Quat::rotation_between(bone, &d).unwrap_or_else(Quat::identity);
    let t = s.inverse() * r;
    let v = t.imag();
    let mut twist = 2.0 * v.dot(bone).atan2(t.w);
    if twist > std::f64::consts::PI {
        twist -= 2.0 * std::f64::consts::PI;
    } else if twist < -std::f64::consts::PI {
        twist += 2.0 * std::f64::consts::PI;
    }
    (swing, twist)
}

/// The cone joints that `q` takes outside their cone (by more than `tol` [rad]).
fn violations(model: &Model, limits: &AnatomicalLimits, q: &[Real], tol: Real) -> Vec<String> {
    let mut out = Vec::new();
    for (i, joint) in model.joints().iter().enumerate() {
        // A hinge bends about its axis only: the axis does not swing, and the turn about it
        // (the flexion) stays in its range.
        let (bone, centre, max_swing, lo, hi) = match limits.get(JointId(i)) {
            Some(JointAnatomy::Cone(c)) => (c.bone, c.centre, c.swing, c.twist_min, c.twist_max),
            Some(JointAnatomy::Hinge {
                axis,
                flex_min,
                flex_max,
            }) => (*axis, *axis, 0.0, *flex_min, *flex_max),
            None => continue,
        };
        let (swing, twist) = swing_and_twist(&local(model, q, JointId(i)), &bone, &centre);
        if swing > max_swing + tol || twist < lo - tol || twist > hi + tol {
            out.push(format!(
                "{}: swing {swing:.4} (max {max_swing:.4}), twist {twist:.4} (in {lo:.4}..{hi:.4})",
                joint.name
            ));
        }
    }
    out
}

const EFFECTORS: [&str; 5] = ["lWrist", "rWrist", "lAnkle", "rAnkle", "torso_head"];

#[test]
fn the_rest_pose_is_within_the_cones_and_the_check_sees_a_violation() {
    let (bvh, limits) = walk();
    let m = &bvh.model;
    assert!(limits.count() > 10);
    assert!(violations(m, limits, &m.neutral(), 1e-9).is_empty());
    // A shoulder turned far back is caught by the check.
    let (j, c) = (0..m.joints().len())
        .find_map(|i| match limits.get(JointId(i)) {
            Some(JointAnatomy::Cone(c)) if c.swing < 1.0 => Some((JointId(i), c.clone())),
            _ => None,
        })
        .unwrap();
    let mut q = m.neutral();
    let axis = c.bone.cross(&Vec3::new(0.3, 0.5, 0.7)).normalize();
    let r = Quat::from_axis_angle(&nalgebra::Unit::new_unchecked(axis), c.swing + 0.3);
    let i = m.joint(j).unwrap().q_index
        + if m.joint(j).unwrap().kind == JointKind::Free {
            3
        } else {
            0
        };
    q[i..i + 4].copy_from_slice(&[r.i, r.j, r.k, r.w]);
    assert_eq!(violations(m, limits, &q, 1e-9).len(), 1);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 32, ..ProptestConfig::default() })]
    /// Random position (and some orientation) goals on one to four of the hands, feet and head,
    /// near and far, from the rest pose, with every step rule and restarts: no cone is ever left.
    #[test]
    fn solved_poses_stay_within_the_anatomical_cones(
        picks in proptest::collection::vec((0usize..5, -0.6f64..0.6, -0.6f64..0.6, -0.6f64..0.6, proptest::bool::ANY), 1..5),
        rule in 0usize..5,
        restarts in 0usize..3,
        solver in 0usize..3,
    ) {
        let (bvh, limits) = walk();
        let m = &bvh.model;
        let q0 = m.neutral();
        let mut ws = Workspace::new(m);
        forward_kinematics(m, &q0, &mut ws).unwrap();
        let mut goals: Vec<Goal> = Vec::new();
        for (k, dx, dy, dz, orient) in picks {
            let f = m.frame(EFFECTORS[k]).unwrap();
            if goals.iter().any(|g| g.frame == f) {
                continue;
            }
            let x = ws.frame_pose(m, f).unwrap();
            let p = x.translation.vector + Vec3::new(dx, dy, dz);
            let target = if orient && solver == 0 {
                Target::Pose(sinew::math::Iso3::from_parts(
                    p.into(),
                    Quat::from_scaled_axis(Vec3::new(dz, dx, dy)) * x.rotation,
                ))
            } else {
                Target::Position(p)
            };
            goals.push(Goal::new(f, target));
        }
        let base = m.frame("RootJoint").unwrap();
        let mut p = Problem::new(m, base, goals, SolveOptions::default()).unwrap();
        limits.add_to(m, &mut p.limits, None).unwrap();
        prop_assert!(!p.limits.cones().is_empty());
        let mut q = q0.clone();
        let r = match solver {
            0 => {
                let mut s = Differential::new(match rule {
                    0 => StepRule::LevenbergMarquardt { lambda0: 1e-3 },
                    1 => StepRule::Dls { lambda: 0.05 },
                    2 => StepRule::Pseudoinverse { cutoff: 1e-6 },
                    3 => StepRule::Sdls { gamma_max: 0.785 },
                    _ => StepRule::GradientDescent { rate: 1.0 },
                });
                s.restarts = restarts;
                s.solve(m, &p, &mut ws, &mut q)
            }
            1 => Ccd::new().solve(m, &p, &mut ws, &mut q),
            _ => Fabrik::new().solve(m, &p, &mut ws, &mut q),
        };
        let r = r.unwrap();
        prop_assert!(q.iter().all(|x| x.is_finite()));
        let bad = violations(m, limits, &q, 1e-9);
        prop_assert!(bad.is_empty(), "{r:?}: {bad:?}");
    }
}

#[test]
fn solvers_that_cannot_keep_cones_refuse_them_and_bad_cones_are_refused() {
    use sinew::limit::{Cone, LimitError};
    use sinew::solver::SolveError;
    use sinew::solver::analytic::TwoBone;
    let (bvh, limits) = walk();
    let m = &bvh.model;
    let base = m.frame("lTorso_Clavicle").unwrap();
    let hand = m.frame("lWrist").unwrap();
    let mut p = Problem::new(
        m,
        base,
        vec![Goal::new(hand, Target::Position(Vec3::new(0.3, 1.2, 0.3)))],
        SolveOptions::default(),
    )
    .unwrap();
    limits.add_to(m, &mut p.limits, None).unwrap();
    let mut q = m.neutral();
    let mut ws = Workspace::new(m);
    let e = TwoBone::new().solve(m, &p, &mut ws, &mut q).unwrap_err();
    assert!(
        matches!(
            e,
            SolveError::NotServed {
                what: "cone limits",
                ..
            }
        ),
        "{e}"
    );
    assert_eq!(q, m.neutral());
    let cone = Cone {
        bone: Vec3::y(),
        centre: Vec3::y(),
        swing: 0.5,
        twist_min: -0.2,
        twist_max: 0.2,
    };
    for (j, c) in [
        (JointId(m.joints().len()), cone.clone()),
        (
            JointId(1),
            Cone {
                swing: 4.0,
                ..cone.clone()
            },
        ),
        (
            JointId(1),
            Cone {
                centre: Vec3::zeros(),
                ..cone.clone()
            },
        ),
        (
            JointId(1),
            Cone {
                twist_min: 0.3,
                ..cone.clone()
            },
        ),
    ] {
        assert!(matches!(
            p.limits.set_cone(m, j, c),
            Err(LimitError::BadCone { .. })
        ));
    }
}
