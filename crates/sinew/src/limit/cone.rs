//! Swing-twist cones on ball joints: the limit a [`Limits`](super::Limits) keeps on a joint the
//! model itself does not limit (the rig's anatomical cones and hinges).

use crate::math::{Quat, Real, Vec3};
use crate::model::config::swing_twist;

/// A swing-twist cone on a ball joint's local rotation `r` (directions in the joint's placement
/// frame): the bone direction `r · bone` stays within `swing` of `centre`, and the twist of `r`
/// about `bone` within `[twist_min, twist_max]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Cone {
    /// The bone's rest direction (unit; the twist axis).
    pub bone: Vec3,
    /// The cone's centre (unit).
    pub centre: Vec3,
    /// Half-angle [rad], in [0, pi].
    pub swing: Real,
    /// Smallest twist [rad].
    pub twist_min: Real,
    /// Largest twist [rad].
    pub twist_max: Real,
}

impl Cone {
    /// True when the local rotation `r` is within the cone to `tol` [rad].
    pub fn contains(&self, r: &Quat, tol: Real) -> bool {
        let (_, t) = swing_twist(r, &self.bone);
        (r * self.bone).angle(&self.centre) <= self.swing + tol
            && t >= self.twist_min - tol
            && t <= self.twist_max + tol
    }

    /// Projects the local rotation `r` onto the cone, softly: the result is never farther outside
    /// the cone (or the twist range) than `reference`. Returns `r` itself when it is within.
    pub fn project_soft(&self, r: &Quat, reference: &Quat) -> Quat {
        let Cone {
            bone,
            centre,
            swing,
            twist_min,
            twist_max,
        } = self;
        let swing_ref = (reference * bone).angle(centre);
        let (_, twist_ref) = swing_twist(reference, bone);
        let max_swing = swing.max(swing_ref);
        let (tmin, tmax) = (twist_min.min(twist_ref), twist_max.max(twist_ref));
        let mut out = *r;
        let d = out * bone;
        let s = d.angle(centre);
        if s > max_swing + 1e-12 {
            // Turn the bone back onto the cone boundary along the great circle toward the centre.
            let axis = d.cross(centre);
            if axis.norm() > 1e-12 {
                let turn =
                    Quat::from_axis_angle(&nalgebra::Unit::new_normalize(axis), s - max_swing);
                out = turn * out;
            }
        }
        let (_, t) = swing_twist(&out, bone);
        let tc = t.clamp(tmin, tmax);
        if (tc - t).abs() > 1e-12 {
            // Remove the excess twist about the bone (in the joint's own frame).
            let fix = Quat::from_axis_angle(&nalgebra::Unit::new_normalize(*bone), tc - t);
            out *= fix;
        }
        out
    }
}
