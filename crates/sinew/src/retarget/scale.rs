//! Scale: from the two skeletons' own segment lengths, legs, arms and torso separately.

use super::RetargetError;
use super::mapping::{BodyMap, KeyBody};
use crate::humanoid::Side;
use crate::kinematics::{Workspace, fk_trusted};
use crate::math::Real;
use crate::model::Model;

/// Segment lengths of a skeleton at rest [model units].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segments {
    /// Hip to knee plus knee to ankle, mean of both legs.
    pub leg: Real,
    /// Shoulder to elbow plus elbow to wrist, mean of both arms.
    pub arm: Real,
    /// Pelvis to the middle of the shoulders.
    pub torso: Real,
}

impl Segments {
    /// Measured on `model` at configuration `q` (its rest pose) with the key bodies of `map`; a
    /// map without the required key bodies or with frames of another model, and a `q` of the
    /// wrong length, are refused.
    pub fn measure(model: &Model, map: &BodyMap, q: &[Real]) -> Result<Segments, RetargetError> {
        map.check_for(model, "key bodies")?;
        model.check_q(q)?;
        Ok(Self::measure_at(model, map, q))
    }

    /// [`Segments::measure`] of a checked map and configuration.
    pub(crate) fn measure_at(model: &Model, map: &BodyMap, q: &[Real]) -> Segments {
        let mut ws = Workspace::new(model);
        fk_trusted(model, q, &mut ws);
        let p = |k: KeyBody| ws.frame_position_at(model, map.frame(k));
        let limb = |a: KeyBody, b: KeyBody, c: KeyBody| (p(a) - p(b)).norm() + (p(b) - p(c)).norm();
        let mean = |f: &dyn Fn(Side) -> Real| 0.5 * (f(Side::Left) + f(Side::Right));
        let leg = mean(&|s| limb(KeyBody::Hip(s), KeyBody::Knee(s), KeyBody::Ankle(s)));
        let arm = mean(&|s| limb(KeyBody::Shoulder(s), KeyBody::Elbow(s), KeyBody::Wrist(s)));
        let mid = 0.5 * (p(KeyBody::Shoulder(Side::Left)) + p(KeyBody::Shoulder(Side::Right)));
        let torso = (mid - p(KeyBody::Pelvis)).norm();
        Segments { leg, arm, torso }
    }
}

/// The factors that take the source's motion to the target's size: target length over source
/// length, per part.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scale {
    /// Legs: the pelvis and the feet (and so the root's travel) [target units / source unit].
    pub leg: Real,
    /// Arms: the elbows and wrists from the shoulders.
    pub arm: Real,
    /// Torso: the shoulders and head from the pelvis.
    pub torso: Real,
}

impl Scale {
    /// One factor for every part (`--scale S`).
    pub fn uniform(s: Real) -> Scale {
        Scale {
            leg: s,
            arm: s,
            torso: s,
        }
    }
    /// Target over source, per part. A source segment of zero length gives a factor of 1.
    pub fn from_segments(source: &Segments, target: &Segments) -> Scale {
        let r = |t: Real, s: Real| if s > 1e-12 { t / s } else { 1.0 };
        Scale {
            leg: r(target.leg, source.leg),
            arm: r(target.arm, source.arm),
            torso: r(target.torso, source.torso),
        }
    }
    /// True when every factor is finite and positive.
    pub fn is_valid(&self) -> bool {
        [self.leg, self.arm, self.torso]
            .iter()
            .all(|s| s.is_finite() && *s > 0.0)
    }
}
