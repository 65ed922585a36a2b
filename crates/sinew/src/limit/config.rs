//! Joint-limit helpers shared by the analytic and heuristic solvers (crate-private: they read
//! `q` at a joint's indices unchecked): projecting a joint's local
//! motion onto what its [`JointLimit`] allows, and writing a local rotation into `q` within limits.
//!
//! The projections are those of [`JointLimit`] (ranges clamped; swing and twist clamped
//! separately; a total rotation angle shrunk about the same axis), as
//! [`Model::clamp_to_limits`](crate::model::Model::clamp_to_limits)'s, so a configuration built from
//! them passes [`Model::within_limits`](crate::model::Model::within_limits).

use crate::math::{Quat, Real, wrap_angle};
use crate::model::config::{quat_at, set_quat};
use crate::model::{Joint, JointKind, JointLimit};

/// The rotational part of a joint's motion in `q` (identity for fixed and prismatic joints).
pub(crate) fn local_rotation(joint: &Joint, q: &[Real]) -> Quat {
    match &joint.kind {
        JointKind::Revolute { axis } => Quat::from_axis_angle(axis, q[joint.q_index]),
        JointKind::Spherical => quat_at(q, joint.q_index),
        JointKind::Free => quat_at(q, joint.q_index + 3),
        JointKind::Fixed | JointKind::Prismatic { .. } => Quat::identity(),
    }
}

/// Writes the local rotation `r` of a ball (spherical) joint, or the rotational part of a free
/// joint, into `q`, projected onto the joint's limit. Returns the rotation written. Other kinds
/// are left unchanged (and `r` returned).
pub(crate) fn set_ball_rotation(joint: &Joint, q: &mut [Real], r: &Quat) -> Quat {
    let r = Quat::new_normalize(r.into_inner());
    match joint.kind {
        JointKind::Spherical => {
            let c = joint.limit.clamp_rotation(&r);
            set_quat(q, joint.q_index, &c);
            c
        }
        JointKind::Free => {
            set_quat(q, joint.q_index + 3, &r);
            r
        }
        _ => r,
    }
}

/// Sets a one-DOF joint's coordinate to `x` clamped to its range; an unlimited revolute angle is
/// wrapped into `(-pi, pi]`. Returns the value written.
pub(crate) fn set_coordinate(joint: &Joint, q: &mut [Real], x: Real) -> Real {
    let v = match (&joint.kind, &joint.limit) {
        (JointKind::Revolute { .. }, JointLimit::None) => wrap_angle(x),
        (_, limit) => limit.clamp_coordinate(x),
    };
    q[joint.q_index] = v;
    v
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::{Rng, Vec3, angle_of, exp_so3};
    use crate::model::config::swing_twist;
    use std::f64::consts::{PI, TAU};

    #[test]
    fn wrap_angle_stays_in_range() {
        let mut rng = Rng::new(2);
        for _ in 0..1000 {
            let a = rng.range(-50.0, 50.0);
            let w = wrap_angle(a);
            assert!(w > -PI && w <= PI);
            let k = (a - w) / TAU;
            assert!((k - k.round()).abs() < 1e-9);
        }
        assert_eq!(wrap_angle(PI), PI);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-15);
    }

    #[test]
    fn clamped_ball_rotations_are_within_the_limit() {
        let limit = JointLimit::SwingTwist {
            axis: Vec3::y_axis(),
            swing: 0.7,
            twist_min: -0.3,
            twist_max: 0.5,
        };
        let mut rng = Rng::new(4);
        for _ in 0..1000 {
            let r = rng.rotation();
            let c = limit.clamp_rotation(&r);
            let (s, t) = swing_twist(&c, &Vec3::y_axis());
            assert!(s.norm() <= 0.7 + 1e-9 && (-0.3 - 1e-9..=0.5 + 1e-9).contains(&t));
            // Inside rotations are untouched.
            let inside = exp_so3(&Vec3::new(0.2, 0.0, -0.1)) * exp_so3(&Vec3::new(0.0, 0.3, 0.0));
            assert!(angle_of(&(limit.clamp_rotation(&inside) * inside.inverse())) < 1e-12);
        }
    }
}
