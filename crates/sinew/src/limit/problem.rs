//! The limits of a [`Problem`](crate::solver::Problem): hard inequality constraints of every differential
//! step, not clamps after it.
//!
//! - **Configuration limits**: each one-DOF joint's `[lower, upper]` range (URDF limits, the rig's
//!   anatomical ranges) bounds its step: `lower - q <= dq <= upper - q`.
//! - **Velocity limits**: `|q ⊖ q_start| <= v_max dt` per tangent coordinate, for one step of
//!   length `dt` from the start pose; `v_max` per coordinate, from the model's joints
//!   ([`Joint::velocity_limit`](crate::model::Joint::velocity_limit), a URDF `<limit velocity>`)
//!   or one number for all. Each step is bounded by what is left of the budget.
//!
//! - **Cones** ([`Cone`]): a swing-twist limit on a ball joint's local rotation that the model
//!   itself does not carry, such as the rig's anatomical limits
//!   ([`AnatomicalLimits`](crate::limit::anatomical::AnatomicalLimits)): the bone direction within an
//!   angle of a centre direction, the twist about the bone within a range.
//!
//! The ranges and velocity bounds are boxes on the step, solved exactly by the engine's active-set
//! step. A ball joint's swing-twist or rotation-angle limit (the model's own), or a cone, is not
//! a box: the active-set step leaves the ball joint's three coordinates unbounded, and the joint
//! is kept by projecting it back onto its limit after every step (the model's limits by
//! [`Model::clamp_to_limits`](crate::model::Model::clamp_to_limits)'s projection, hard; a
//! rotation-angle limit by shrinking the rotation to the largest angle about the same axis;
//! `Limits::project_cones` for the cones), the cones softly: a step never takes a joint farther outside a cone than the pose it started from, so a
//! pose within the cones stays within them. A ball joint's velocity bound (a box on its rotation
//! vector from the start) is linearised in the step and then made exact by the same kind of
//! projection. Only the problem's degrees of freedom are projected. With velocity limits and a
//! cone on the same ball joint, the velocity correction comes after the cone's projection, and
//! may leave the cone by its second-order error.

use super::{Cone, VelocityLimits};
use crate::math::{Quat, Real, Vec3};
use crate::model::{JointId, JointKind, Model};

/// Limits of a problem (see the [module docs](self)).
#[derive(Clone, Debug, PartialEq)]
pub struct Limits {
    /// Keep the model's configuration limits and the cones (default true).
    pub configuration: bool,
    pub(super) velocity: Option<VelocityLimits>,
    /// Cones by joint, in joint order.
    cones: Vec<(JointId, Cone)>,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            configuration: true,
            velocity: None,
            cones: Vec::new(),
        }
    }
}

/// A velocity-limit setting out of range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LimitError {
    /// `dt` not positive and finite.
    #[error("velocity limits: dt must be a positive number of seconds, got {0}")]
    BadDt(Real),
    /// A speed not positive.
    #[error("velocity limits: a speed must be positive, got {0}")]
    BadSpeed(Real),
    /// A cone on a joint that is not a ball or free joint, or out of range.
    #[error("cone limit on joint {joint}: {what}")]
    BadCone {
        /// The joint's index.
        joint: usize,
        /// What is wrong.
        what: &'static str,
    },
    /// Per-coordinate speeds of the wrong length.
    #[error("velocity limits: need {expected} speeds (one per tangent coordinate), got {found}")]
    Length {
        /// The model's nv.
        expected: usize,
        /// Given.
        found: usize,
    },
}

/// Why `joint` cannot hold a cone on `model` (out of range, or not a ball or free joint).
fn not_a_cone_joint(model: &Model, joint: JointId) -> Option<&'static str> {
    match model.joint(joint) {
        Err(_) => Some("no such joint"),
        Ok(j) if !matches!(j.kind, JointKind::Spherical | JointKind::Free) => {
            Some("not a ball joint")
        }
        Ok(_) => None,
    }
}

impl Limits {
    /// Sets the cone of a ball (or free) joint, replacing the one it had. `bone` and `centre` are
    /// normalised; refused: another kind of joint, a joint out of range, non-finite numbers, zero
    /// directions, a swing outside [0, pi] or `twist_min > twist_max`.
    pub fn set_cone(
        &mut self,
        model: &Model,
        joint: JointId,
        cone: Cone,
    ) -> Result<(), LimitError> {
        let bad = |what| {
            Err(LimitError::BadCone {
                joint: joint.0,
                what,
            })
        };
        if let Some(what) = not_a_cone_joint(model, joint) {
            return bad(what);
        }
        let finite = |v: &Vec3| v.iter().all(|x| x.is_finite());
        if !(finite(&cone.bone) && finite(&cone.centre))
            || cone.bone.norm() < 1e-12
            || cone.centre.norm() < 1e-12
        {
            return bad("the bone and centre must be finite, non-zero directions");
        }
        if !((0.0..=std::f64::consts::PI).contains(&cone.swing)
            && cone.twist_min.is_finite()
            && cone.twist_max.is_finite()
            && cone.twist_min <= cone.twist_max)
        {
            return bad("need 0 <= swing <= pi and twist_min <= twist_max");
        }
        let cone = Cone {
            bone: cone.bone.normalize(),
            centre: cone.centre.normalize(),
            ..cone
        };
        match self.cones.binary_search_by_key(&joint, |c| c.0) {
            Ok(i) => self.cones[i].1 = cone,
            Err(i) => self.cones.insert(i, (joint, cone)),
        }
        Ok(())
    }
    /// Refuses cones on joints that are not `model`'s ball or free joints (limits set up for
    /// another model), as [`Limits::set_cone`] refuses them. Allocates nothing unless it fails.
    pub(crate) fn check_cones(&self, model: &Model) -> Result<(), LimitError> {
        for &(joint, _) in &self.cones {
            if let Some(what) = not_a_cone_joint(model, joint) {
                return Err(LimitError::BadCone {
                    joint: joint.0,
                    what,
                });
            }
        }
        Ok(())
    }
    /// The cones, by joint in joint order.
    pub fn cones(&self) -> &[(JointId, Cone)] {
        &self.cones
    }
    /// Removes every cone.
    pub fn clear_cones(&mut self) {
        self.cones.clear();
    }
    /// True when every cone holds in `q` to `tol` [rad]. A `q` of the wrong length or a cone on a
    /// joint that is not `model`'s (limits set up for another model) is refused.
    pub fn within_cones(
        &self,
        model: &Model,
        q: &[Real],
        tol: Real,
    ) -> Result<bool, crate::kinematics::KinematicsError> {
        model.check_q(q)?;
        for (j, _) in &self.cones {
            model.joint(*j)?;
        }
        Ok(self
            .cones
            .iter()
            .all(|(j, c)| c.contains(&crate::limit::local_rotation(model.joint_at(*j), q), tol)))
    }
    /// Projects the joints of `q` that own some of the tangent indices `dofs` (sorted) onto their
    /// cones, softly against `before` (the pose the step started from, see
    /// [`Cone::project_soft`]). Nothing when the configuration limits are off. Returns true when
    /// a joint moved. Allocates nothing.
    pub(crate) fn project_cones(
        &self,
        model: &Model,
        before: &[Real],
        q: &mut [Real],
        dofs: &[usize],
    ) -> bool {
        if !self.configuration {
            return false;
        }
        let mut moved = false;
        for (j, cone) in &self.cones {
            let joint = model.joint_at(*j);
            // The rotation's first tangent index (a free joint's rotation follows its translation).
            let v = match joint.kind {
                JointKind::Free => joint.v_index + 3,
                _ => joint.v_index,
            };
            if dofs.binary_search(&v).is_err() {
                continue;
            }
            let r = crate::limit::local_rotation(joint, q);
            let reference = crate::limit::local_rotation(joint, before);
            let c = cone.project_soft(&r, &reference);
            if c != r {
                let qi = match joint.kind {
                    JointKind::Free => joint.q_index + 3,
                    _ => joint.q_index,
                };
                crate::model::config::set_quat(q, qi, &Quat::new_normalize(c.into_inner()));
                moved = true;
            }
        }
        moved
    }

    /// The bounds `(lo, hi)` of the step of tangent coordinate `v` at `q`, given the displacement
    /// `moved` of that coordinate from the start pose (`q_start ⊖ q`). Always `lo <= 0 <= hi`.
    pub(crate) fn step_bounds(
        &self,
        model: &Model,
        q: &[Real],
        v: usize,
        moved: Real,
    ) -> (Real, Real) {
        let (mut lo, mut hi) = if self.configuration {
            model.step_bounds(q, v)
        } else {
            (Real::NEG_INFINITY, Real::INFINITY)
        };
        if let Some(vel) = &self.velocity {
            let budget = vel.max[v] * vel.dt;
            if budget.is_finite() {
                lo = lo.max(-budget - moved);
                hi = hi.min(budget - moved);
            }
        }
        (lo.min(0.0), hi.max(0.0))
    }
}
