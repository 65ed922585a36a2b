//! What a [`JointLimit`] allows: the projections of a joint's motion onto it. The solvers'
//! limit handling ([`crate::limit`]) and [`Model::clamp_to_limits`](super::Model::clamp_to_limits)
//! both use these.

use super::JointLimit;
use super::config::swing_twist;
use crate::math::{Quat, Real, angle_of, exp_so3, log_so3};

/// A [`JointLimit`] as plain numbers, for reports and wire formats: the same variants and values,
/// the swing-twist axis as `[x, y, z]`. With the `serde` feature it reads and writes as an object
/// tagged by `kind` (`range`, `swing_twist`, `rotation_angle`).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(tag = "kind", rename_all = "snake_case")
)]
pub enum LimitSummary {
    /// `lower <= q <= upper` [rad] or [model units].
    Range {
        /// Lower bound.
        lower: Real,
        /// Upper bound.
        upper: Real,
    },
    /// A swing cone and a twist range about `axis` [rad].
    SwingTwist {
        /// The twist axis (unit, joint frame).
        axis: [Real; 3],
        /// Largest swing angle [rad].
        swing: Real,
        /// Smallest twist angle [rad].
        twist_min: Real,
        /// Largest twist angle [rad].
        twist_max: Real,
    },
    /// A ball joint's total rotation angle at most `max` [rad], about any axis.
    RotationAngle {
        /// Largest rotation angle [rad].
        max: Real,
    },
}

impl JointLimit {
    /// The limit as plain numbers, `None` for [`JointLimit::None`].
    pub fn summary(&self) -> Option<LimitSummary> {
        match self {
            JointLimit::None => None,
            JointLimit::Range { lower, upper } => Some(LimitSummary::Range {
                lower: *lower,
                upper: *upper,
            }),
            JointLimit::SwingTwist {
                axis,
                swing,
                twist_min,
                twist_max,
            } => Some(LimitSummary::SwingTwist {
                axis: [axis.x, axis.y, axis.z],
                swing: *swing,
                twist_min: *twist_min,
                twist_max: *twist_max,
            }),
            JointLimit::RotationAngle { max } => Some(LimitSummary::RotationAngle { max: *max }),
        }
    }

    /// Clamps a one-DOF coordinate (angle \[rad\] or displacement [model units]) to a
    /// [`JointLimit::Range`]; other limits leave it unchanged.
    #[inline]
    pub fn clamp_coordinate(&self, x: Real) -> Real {
        match self {
            JointLimit::Range { lower, upper } => x.clamp(*lower, *upper),
            _ => x,
        }
    }

    /// Projects a ball joint's local rotation onto its limit. A [`JointLimit::SwingTwist`] limit: the
    /// rotation is split as `swing * twist` about the limit's axis, the swing angle clamped to
    /// `swing` \[rad\] and the twist angle to `[twist_min, twist_max]` \[rad\]. A
    /// [`JointLimit::RotationAngle`] limit: a rotation by more than `max` is shrunk to `max` about
    /// the same axis (its rotation vector scaled to length `max`), the nearest allowed rotation. A
    /// rotation within the limit, and other limits, return `r` unchanged.
    pub fn clamp_rotation(&self, r: &Quat) -> Quat {
        match self {
            JointLimit::RotationAngle { max } => {
                if angle_of(r) <= *max {
                    return *r;
                }
                let w = log_so3(&Quat::new_normalize(r.into_inner()));
                let n = w.norm();
                if n > 0.0 {
                    exp_so3(&(w * (max / n)))
                } else {
                    Quat::identity()
                }
            }
            JointLimit::SwingTwist {
                axis,
                swing,
                twist_min,
                twist_max,
            } => {
                let (mut s, t) = swing_twist(r, axis);
                let tc = t.clamp(*twist_min, *twist_max);
                let sn = s.norm();
                if sn <= *swing && tc == t {
                    return *r;
                }
                if sn > *swing {
                    s *= swing / sn;
                }
                exp_so3(&s) * exp_so3(&(axis.into_inner() * tc))
            }
            _ => *r,
        }
    }
}

#[cfg(all(test, feature = "serde"))]
mod tests {
    use super::*;
    use crate::math::{UnitVec3, Vec3};

    /// A summary keeps the limit's values and writes as an object tagged by `kind`; it reads back.
    #[test]
    fn summary_keeps_the_values_and_writes_tagged_by_kind() {
        let cases = [
            (
                JointLimit::Range {
                    lower: -1.0,
                    upper: 0.5,
                },
                r#"{"kind":"range","lower":-1.0,"upper":0.5}"#,
            ),
            (
                JointLimit::SwingTwist {
                    axis: UnitVec3::new_normalize(Vec3::new(0.0, 0.0, 2.0)),
                    swing: 0.5,
                    twist_min: -0.25,
                    twist_max: 0.75,
                },
                r#"{"kind":"swing_twist","axis":[0.0,0.0,1.0],"swing":0.5,"twist_min":-0.25,"twist_max":0.75}"#,
            ),
            (
                JointLimit::RotationAngle { max: 1.5 },
                r#"{"kind":"rotation_angle","max":1.5}"#,
            ),
        ];
        assert_eq!(JointLimit::None.summary(), None);
        for (limit, want) in cases {
            let s = limit.summary().unwrap();
            assert_eq!(serde_json::to_string(&s).unwrap(), want, "{limit:?}");
            assert_eq!(serde_json::from_str::<LimitSummary>(want).unwrap(), s);
        }
    }
}
