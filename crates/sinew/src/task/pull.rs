//! Pulls toward a configuration: the posture task (toward a reference pose, per-joint weights)
//! and damping toward the previous solution (the temporal smoothness term of tracking).
//!
//! Both are the residual `w_i (q ⊖ q_ref)_i` per tangent coordinate `i`, with one row per tangent
//! coordinate of the model (rows of coordinates the problem does not move stay constant and
//! have no Jacobian entries). For a one-DOF joint the Jacobian row is `w_i`; for a ball joint (and
//! a free joint's rotation) `r = log(R_ref^T R)` moves by `J_r^{-1}(r) dv` under the solver's
//! right-multiplied step `R exp(dv)`, so its block is `w_i J_r^{-1}(r)`: exact, not the identity.

use super::{NO_COLUMN, Task};
use crate::kinematics::Workspace;
use crate::math::Real;
use crate::math::so3_left_jacobian_inv;
use crate::model::{JointKind, Model, ModelError};
use nalgebra as na;

/// Why a pull task cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PullError {
    /// The reference configuration does not fit the model.
    #[error(transparent)]
    Config(#[from] crate::model::config::ConfigError),
    /// A weight is negative, NaN or infinite.
    #[error("{what}: weights must be finite and >= 0, got {value}")]
    BadWeight {
        /// Which weight.
        what: String,
        /// Its value.
        value: Real,
    },
    /// A joint name lookup failed.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// A value of a new reference configuration is NaN or infinite.
    #[error("configuration value {index} is not finite")]
    NotFinite {
        /// Its index in the configuration.
        index: usize,
    },
}

/// What both pulls hold and check: the configuration pulled toward (of the model's nq values,
/// checked), the overall weight and the priority level.
#[derive(Clone, Debug, PartialEq)]
struct Pull {
    toward: Vec<Real>,
    weight: Real,
    priority: u8,
}

impl Pull {
    /// A pull toward `toward` (checked against `model`, its quaternions normalised) with
    /// `weight` (named `what` in its error), at priority 0.
    fn new(model: &Model, toward: &[Real], weight: Real, what: &str) -> Result<Pull, PullError> {
        let mut r = toward.to_vec();
        model.check_config(&mut r)?;
        check_weight(what, weight)?;
        Ok(Pull {
            toward: r,
            weight,
            priority: 0,
        })
    }
    /// Changes the weight (named `what` in its error).
    fn set_weight(&mut self, what: &str, weight: Real) -> Result<(), PullError> {
        check_weight(what, weight)?;
        self.weight = weight;
        Ok(())
    }
}

/// Posture: pull toward a reference configuration, `w · w_i (q ⊖ q_ref)_i`, with one weight per
/// tangent coordinate (1 unless set). At priority 0 with a small weight it regularises the goals;
/// at priority 1 it acts only in the goals' null space.
#[derive(Clone, Debug, PartialEq)]
pub struct Posture {
    pull: Pull,
    weights: Vec<Real>,
    nq: usize,
}

/// Copies a new configuration of the same length in place: a wrong length or a value that is not
/// finite is an error, and `dst` is then unchanged.
fn set_config(dst: &mut [Real], src: &[Real]) -> Result<(), PullError> {
    if src.len() != dst.len() {
        return Err(PullError::Config(
            crate::model::config::ConfigError::Length {
                expected: dst.len(),
                found: src.len(),
            },
        ));
    }
    if let Some(index) = src.iter().position(|x| !x.is_finite()) {
        return Err(PullError::NotFinite { index });
    }
    dst.copy_from_slice(src);
    Ok(())
}

fn check_weight(what: &str, value: Real) -> Result<(), PullError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(PullError::BadWeight {
            what: what.to_string(),
            value,
        })
    }
}

impl Posture {
    /// A pull toward `reference` (length nq, checked against `model`) with overall `weight`.
    pub fn new(model: &Model, reference: &[Real], weight: Real) -> Result<Posture, PullError> {
        Ok(Posture {
            pull: Pull::new(model, reference, weight, "posture weight")?,
            weights: vec![1.0; model.nv()],
            nq: model.nq(),
        })
    }
    /// The same at priority level `priority` (0 first).
    pub fn with_priority(mut self, priority: u8) -> Posture {
        self.pull.priority = priority;
        self
    }
    /// Sets the weight of every tangent coordinate of joint `name` (0 leaves it free).
    pub fn set_joint_weight(
        &mut self,
        model: &Model,
        name: &str,
        weight: Real,
    ) -> Result<(), PullError> {
        check_weight(&format!("posture weight of '{name}'"), weight)?;
        let j = model.joint_at(model.joint_id(name)?);
        self.weights[j.v_index..j.v_index + j.kind.nv()].fill(weight);
        Ok(())
    }
    /// Changes the reference in place (no allocation). The length must be the model's nq.
    pub fn set_reference(&mut self, reference: &[Real]) -> Result<(), PullError> {
        set_config(&mut self.pull.toward, reference)
    }
    /// Changes the overall weight.
    pub fn set_weight(&mut self, weight: Real) -> Result<(), PullError> {
        self.pull.set_weight("posture weight", weight)
    }
    /// The reference configuration.
    pub fn reference(&self) -> &[Real] {
        &self.pull.toward
    }
    /// The overall weight.
    pub fn weight(&self) -> Real {
        self.pull.weight
    }
}

impl Task for Posture {
    fn rows(&self) -> usize {
        self.weights.len()
    }
    fn priority(&self) -> u8 {
        self.pull.priority
    }
    fn fits(&self, model: &Model) -> bool {
        model.nq() == self.nq && model.nv() == self.weights.len()
    }
    fn evaluate(
        &self,
        model: &Model,
        _ws: &Workspace,
        q: &[Real],
        col_of: &[usize],
        e: &mut [Real],
        jac: &mut na::DMatrixViewMut<Real>,
    ) {
        let p = &self.pull;
        pull_rows(
            model,
            q,
            &p.toward,
            Some(&self.weights),
            p.weight,
            col_of,
            e,
            jac,
        );
    }
}

/// Damping toward the previous solution: `w (q ⊖ q_prev)`, the smoothness term of tracking. Set
/// the previous solution before each frame's solve with [`Damping::set_previous`].
#[derive(Clone, Debug, PartialEq)]
pub struct Damping {
    pull: Pull,
    nv: usize,
}

impl Damping {
    /// Damping toward `previous` (length nq, checked) with `weight`.
    pub fn new(model: &Model, previous: &[Real], weight: Real) -> Result<Damping, PullError> {
        Ok(Damping {
            pull: Pull::new(model, previous, weight, "damping weight")?,
            nv: model.nv(),
        })
    }
    /// The same at priority level `priority`.
    pub fn with_priority(mut self, priority: u8) -> Damping {
        self.pull.priority = priority;
        self
    }
    /// Changes the previous solution in place (no allocation).
    pub fn set_previous(&mut self, previous: &[Real]) -> Result<(), PullError> {
        set_config(&mut self.pull.toward, previous)
    }
    /// Changes the weight.
    pub fn set_weight(&mut self, weight: Real) -> Result<(), PullError> {
        self.pull.set_weight("damping weight", weight)
    }
}

impl Task for Damping {
    fn rows(&self) -> usize {
        self.nv
    }
    fn priority(&self) -> u8 {
        self.pull.priority
    }
    fn fits(&self, model: &Model) -> bool {
        model.nq() == self.pull.toward.len() && model.nv() == self.nv
    }
    fn evaluate(
        &self,
        model: &Model,
        _ws: &Workspace,
        q: &[Real],
        col_of: &[usize],
        e: &mut [Real],
        jac: &mut na::DMatrixViewMut<Real>,
    ) {
        let p = &self.pull;
        pull_rows(model, q, &p.toward, None, p.weight, col_of, e, jac);
    }
}

/// The rows `w w_i (q ⊖ q_ref)_i` and their exact Jacobian (see the module docs).
#[allow(clippy::too_many_arguments)]
fn pull_rows(
    model: &Model,
    q: &[Real],
    reference: &[Real],
    weights: Option<&[Real]>,
    weight: Real,
    col_of: &[usize],
    e: &mut [Real],
    jac: &mut na::DMatrixViewMut<Real>,
) {
    let wi = |v: usize| weight * weights.map_or(1.0, |w| w[v]);
    for j in model.joints() {
        let (i, k) = (j.q_index, j.v_index);
        match j.kind {
            JointKind::Fixed => {}
            JointKind::Revolute { .. } | JointKind::Prismatic { .. } => {
                let w = wi(k);
                e[k] = w * (q[i] - reference[i]);
                if col_of[k] != NO_COLUMN {
                    jac[(k, col_of[k])] = w;
                }
            }
            JointKind::Spherical => rotation_rows(q, reference, i, k, &wi, col_of, e, jac),
            JointKind::Free => {
                for a in 0..3 {
                    let w = wi(k + a);
                    e[k + a] = w * (q[i + a] - reference[i + a]);
                    if col_of[k + a] != NO_COLUMN {
                        jac[(k + a, col_of[k + a])] = w;
                    }
                }
                rotation_rows(q, reference, i + 3, k + 3, &wi, col_of, e, jac);
            }
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn rotation_rows(
    q: &[Real],
    reference: &[Real],
    i: usize,
    k: usize,
    wi: &impl Fn(usize) -> Real,
    col_of: &[usize],
    e: &mut [Real],
    jac: &mut na::DMatrixViewMut<Real>,
) {
    let r = crate::math::log_so3(
        &(crate::model::config::quat_at(reference, i).inverse()
            * crate::model::config::quat_at(q, i)),
    );
    // d log(R_ref^T R exp(dv)) = J_r^{-1}(r) dv, and J_r^{-1}(r) = J_l^{-1}(-r).
    let m = so3_left_jacobian_inv(&(-r));
    for a in 0..3 {
        let w = wi(k + a);
        e[k + a] = w * r[a];
        for b in 0..3 {
            let c = col_of[k + b];
            if c != NO_COLUMN {
                jac[(k + a, c)] = w * m[(a, b)];
            }
        }
    }
}
