//! Velocity limits: `|q ⊖ q_start| <= v_max dt` per tangent coordinate over one step of `dt`
//! seconds, from the model's joints or one speed for all.

use super::{LimitError, Limits};
use crate::math::Real;
use crate::model::Model;

/// Velocity limits over one step of `dt` seconds from the start pose.
#[derive(Clone, Debug, PartialEq)]
pub struct VelocityLimits {
    /// The step's length [s].
    pub dt: Real,
    /// Largest speed of each tangent coordinate (length nv; infinite = unlimited).
    pub max: Vec<Real>,
}

/// Where velocity limits come from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum VelocitySource {
    /// One speed for every moving coordinate [rad/s or model units/s].
    Uniform(Real),
    /// Each joint's own [`velocity_limit`](crate::model::Joint::velocity_limit); joints without
    /// one are unlimited.
    Model,
    /// Each joint's own limit where it has one, this speed elsewhere.
    ModelOr(Real),
}

impl Limits {
    /// The velocity limits, if set.
    pub fn velocity(&self) -> Option<&VelocityLimits> {
        self.velocity.as_ref()
    }
    /// Sets velocity limits of one step of `dt` seconds from the start pose.
    pub fn set_velocity(
        &mut self,
        model: &Model,
        dt: Real,
        source: VelocitySource,
    ) -> Result<(), LimitError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(LimitError::BadDt(dt));
        }
        let check = |v: Real| {
            if v > 0.0 && !v.is_nan() {
                Ok(v)
            } else {
                Err(LimitError::BadSpeed(v))
            }
        };
        let fallback = match source {
            VelocitySource::Uniform(v) | VelocitySource::ModelOr(v) => check(v)?,
            VelocitySource::Model => Real::INFINITY,
        };
        let mut max = vec![Real::INFINITY; model.nv()];
        for j in model.joints() {
            let v = match (source, j.velocity_limit) {
                (VelocitySource::Uniform(_), _) => fallback,
                (_, Some(v)) => v,
                (_, None) => fallback,
            };
            max[j.v_index..j.v_index + j.kind.nv()].fill(v);
        }
        self.velocity = Some(VelocityLimits { dt, max });
        Ok(())
    }
    /// Sets per-coordinate speeds (length nv) over a step of `dt` seconds.
    pub fn set_velocity_per_dof(
        &mut self,
        model: &Model,
        dt: Real,
        max: &[Real],
    ) -> Result<(), LimitError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(LimitError::BadDt(dt));
        }
        if max.len() != model.nv() {
            return Err(LimitError::Length {
                expected: model.nv(),
                found: max.len(),
            });
        }
        if let Some(&v) = max.iter().find(|v| v.is_nan() || **v <= 0.0) {
            return Err(LimitError::BadSpeed(v));
        }
        self.velocity = Some(VelocityLimits {
            dt,
            max: max.to_vec(),
        });
        Ok(())
    }
    /// Removes the velocity limits.
    pub fn clear_velocity(&mut self) {
        self.velocity = None;
    }
}
