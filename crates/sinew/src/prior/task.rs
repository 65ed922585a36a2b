//! The pose prior as a residual task for the differential solvers.
//!
//! The task adds `w_D (-log p(x(q)) - C)` to the solver's cost `0.5 |e|^2`, where `x(q)` are the
//! pose features, `p` the prior's density and `C` its [`Mixture::nll_floor`] (a constant, so the
//! added cost is never negative). It has `d + 1` rows (`d` features):
//!
//! `e = sqrt(w_D) [U (x - m); s]`, Jacobian `sqrt(w_D) [U F; 0]`,
//!
//! with `F = dx/dv` the feature Jacobian, responsibilities `r_k` taken at the current pose,
//! `H = sum_k r_k Sigma_k^-1`, `U^T U = H`, `m = H^-1 sum_k r_k Sigma_k^-1 mu_k`, and `s >= 0` the
//! value that makes `0.5 |e|^2 = w_D (-log p(x) - C)` exactly. This is the Gauss-Newton model of
//! the responsibility-weighted stack `sqrt(w_D r_k) L_k^-1 (x - mu_k)` over all components,
//! compressed to `d` rows: it has the same `J^T J = w_D F^T H F`, and
//! `J^T e = w_D F^T sum_k r_k Sigma_k^-1 (x - mu_k) = w_D grad(-log p)`, the exact gradient of
//! the log-sum-exp objective. So the cost the solver sees is the true objective and its step uses
//! the true gradient.
//!
//! When one component holds all the responsibility (every other `r_k < 1e-14`, the usual case
//! in feature spaces of 50+ dimensions), `U = L_k^-1`, `m = mu_k`, and `s` is a constant: the
//! rows are `sqrt(w_D) L_k^-1 (x - mu_k)` and the Jacobian is their exact derivative. A single
//! Gaussian is always in this case. Otherwise `U = L_H^T` from a Cholesky factorisation of `H`,
//! and only the last row's Jacobian is approximate (taken as zero).
//!
//! # Weight
//!
//! `w_D` is in [(goal residual unit)^2 per nat]: with goal weights 1, model units squared per nat
//! (the evaluation sets goal weights so that residuals are metres, making `w_D` [m^2/nat]).
//!
//! # Chains through the root
//!
//! When the problem's base is not above the root (a planted foot), the solver re-places the root
//! after every step to keep the base fixed ([`Problem::anchor`]): moving a joint between the base
//! and the root by `+a` then turns the root by `-a` in the world. The root's tilt depends on
//! those joints; [`PriorTask::anchored`] records them so that the tilt rows carry these columns
//! too.

use super::PosePrior;
use super::PriorError;
use super::features::{BoundFeatures, FeatureError};
use super::mixture::Mixture;
use crate::kinematics::{Workspace, joint_columns_at};
use crate::math::{Mat3, Real, Vec3};
use crate::model::{JointId, Model};
use crate::solver::Problem;
use crate::task::{NO_COLUMN, NormalEquations, Task};
use nalgebra as na;
use std::sync::{Arc, Mutex};

/// Responsibilities below this are left out of `H` and the gradient.
const ACTIVE: Real = 1e-14;

/// A pose prior as a solver task (see the [module docs](self)).
pub struct PriorTask {
    features: BoundFeatures,
    mixture: Arc<Mixture>,
    weight: Real,
    priority: u8,
    /// DOFs whose motion turns the anchored root: (joint, tangent index, DOF of the joint).
    up: Vec<(JointId, usize, usize)>,
    scratch: Mutex<Scratch>,
}

/// One column of the feature Jacobian `F` restricted to one block: `F[offset..offset + dim, col]`.
#[derive(Clone, Copy, Debug, Default)]
struct FColumn {
    col: usize,
    offset: usize,
    dim: usize,
    f: [Real; 3],
}

#[derive(Default)]
struct Scratch {
    fcols: Vec<FColumn>,
    /// The configuration whose features and component logs `x`, `z`, `logs` hold, if any.
    at: Vec<Real>,
    h: Vec<Real>,
    t: Vec<Real>,
    x: Vec<Real>,
    z: Vec<Real>,
    logs: Vec<Real>,
    r: Vec<Real>,
    fj: Vec<Mat3>,
    u: Vec<Real>,
    e: Vec<Real>,
    g: Vec<Real>,
}

impl std::fmt::Debug for PriorTask {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PriorTask")
            .field("dim", &self.features.dim())
            .field("components", &self.mixture.len())
            .field("weight", &self.weight)
            .field("priority", &self.priority)
            .finish()
    }
}

impl PriorTask {
    /// The prior as a task on `model` with weight `weight` [(residual unit)^2 / nat], priority 0.
    /// Fails when the prior was fitted on another skeleton ([`PriorError::Skeleton`]) or the
    /// weight is not a positive number.
    pub fn new(prior: &PosePrior, model: &Model, weight: Real) -> Result<PriorTask, PriorError> {
        let features = prior.bind(model)?;
        Self::from_parts(features, Arc::new(prior.mixture().clone()), weight)
    }

    /// A task from bound features and a mixture of the same dimension.
    pub fn from_parts(
        features: BoundFeatures,
        mixture: Arc<Mixture>,
        weight: Real,
    ) -> Result<PriorTask, PriorError> {
        if features.dim() != mixture.dim() {
            return Err(PriorError::Format(format!(
                "features have {} values, the mixture {}",
                features.dim(),
                mixture.dim()
            )));
        }
        check_weight(weight)?;
        let d = features.dim();
        let k = mixture.len();
        let scratch = Scratch {
            fcols: Vec::with_capacity(3 * features.num_blocks() + 16),
            at: Vec::new(),
            h: vec![0.0; d * d],
            t: Vec::new(),
            x: vec![0.0; d],
            z: vec![0.0; k * d],
            logs: vec![0.0; k],
            r: vec![0.0; k],
            fj: vec![Mat3::zeros(); features.num_blocks()],
            u: vec![0.0; d * d],
            e: vec![0.0; d],
            g: vec![0.0; d],
        };
        Ok(PriorTask {
            features,
            mixture,
            weight,
            priority: 0,
            up: Vec::new(),
            scratch: Mutex::new(scratch),
        })
    }

    /// The same task at another priority level (0: with the goals, weighted; 1 and up: in the
    /// null space of the lower levels).
    pub fn with_priority(mut self, priority: u8) -> Self {
        self.priority = priority;
        self
    }

    /// Records which joints turn the root when `problem` re-places it to keep its base fixed
    /// (see the [module docs](self)); a problem without an anchor clears them. A problem whose
    /// base frame is not `model`'s is refused ([`PriorError::Model`]).
    pub fn anchored(self, model: &Model, problem: &Problem) -> Result<Self, PriorError> {
        model.frame_info(problem.base())?;
        Ok(self.anchored_at(model, problem))
    }

    /// [`PriorTask::anchored`] for a problem of `model`.
    pub(crate) fn anchored_at(mut self, model: &Model, problem: &Problem) -> Self {
        self.up.clear();
        let (Some(anchor), Some(rb)) = (problem.anchor(), self.features.root_block()) else {
            return self;
        };
        if self.features.blocks[rb].joint != anchor {
            return self;
        }
        let mut j = model.frame_joint_at(problem.base());
        while let Some(id) = j {
            if id == anchor {
                break;
            }
            let joint = model.joint_at(id);
            for k in 0..joint.kind.nv() {
                self.up.push((id, joint.v_index + k, k));
            }
            j = joint.parent;
        }
        self
    }

    /// The weight `w_D` [(residual unit)^2 / nat].
    pub fn weight(&self) -> Real {
        self.weight
    }
    /// Changes the weight.
    pub fn set_weight(&mut self, weight: Real) -> Result<(), PriorError> {
        check_weight(weight)?;
        self.weight = weight;
        Ok(())
    }
    /// The bound features.
    pub fn features(&self) -> &BoundFeatures {
        &self.features
    }
    /// The mixture.
    pub fn mixture(&self) -> &Mixture {
        &self.mixture
    }
    /// The scalar objective the task adds, `w_D (-log p(x(q)) - C)` (equal to `0.5 |e|^2`);
    /// allocates nothing. A `q` of another length than the model's is refused
    /// ([`FeatureError::Config`]).
    pub fn objective(&self, q: &[Real]) -> Result<Real, FeatureError> {
        self.features.check_q(q)?;
        Ok(self.objective_at(q))
    }

    /// [`PriorTask::objective`] for a configuration of the model.
    pub(crate) fn objective_at(&self, q: &[Real]) -> Real {
        let mut guard = self.scratch.lock().unwrap_or_else(|p| p.into_inner());
        let s = &mut *guard;
        self.features.features_at(q, &mut s.x);
        self.mixture.component_logs(&s.x, &mut s.z, &mut s.logs);
        s.at.clear();
        s.at.extend_from_slice(q);
        let nll = -super::mixture::log_sum_exp(&s.logs);
        self.weight * (nll - self.mixture.nll_floor())
    }

    /// The columns of the feature Jacobian `F` that the problem's columns (`col_of`) touch, block
    /// by block, from the blocks' Jacobians `fj`; with an anchored root, the tilt block's columns
    /// of the joints that turn it too (see the [module docs](self)).
    fn feature_columns(
        &self,
        model: &Model,
        ws: &Workspace,
        q: &[Real],
        col_of: &[usize],
        fj: &[Mat3],
        out: &mut Vec<FColumn>,
    ) {
        out.clear();
        for (bi, blk) in self.features.blocks.iter().enumerate() {
            let dim = blk.kind.dim();
            let nv = if dim == 1 { 1 } else { 3 };
            for k in 0..nv {
                let c = col_of[blk.v + k];
                if c == NO_COLUMN {
                    continue;
                }
                let fc = fj[bi].column(k);
                let mut f = [0.0; 3];
                f[..dim].copy_from_slice(&fc.as_slice()[..dim]);
                out.push(FColumn {
                    col: c,
                    offset: blk.offset,
                    dim,
                    f,
                });
            }
        }
        if let (false, Some(rb)) = (self.up.is_empty(), self.features.root_block()) {
            let blk = self.features.blocks[rb];
            let r_root = ws.joint_pose_at(blk.joint).rotation;
            for &(j, vi, k) in &self.up {
                let c = col_of[vi];
                if c == NO_COLUMN {
                    continue;
                }
                let mut axis = Vec3::zeros();
                joint_columns_at(model, ws, q, j, &Vec3::zeros(), |kk, _, ang| {
                    if kk == k {
                        axis = ang;
                    }
                });
                // Moving the joint by +a turns the re-placed root by -a.
                let f = fj[rb] * -(r_root.inverse_transform_vector(&axis));
                out.push(FColumn {
                    col: c,
                    offset: blk.offset,
                    dim: 2,
                    f: [f[0], f[1], 0.0],
                });
            }
        }
    }
}

fn check_weight(w: Real) -> Result<(), PriorError> {
    if w.is_finite() && w > 0.0 {
        Ok(())
    } else {
        Err(PriorError::BadOption {
            name: "prior weight",
            what: format!("must be a positive number, got {w}"),
        })
    }
}

impl NormalEquations for PriorTask {
    fn objective(&self, _model: &Model, _ws: &Workspace, q: &[Real]) -> Real {
        self.objective_at(q)
    }
    /// Adds the task's part of the Gauss-Newton normal equations to the lower triangle of `a`
    /// (`n x n`, column-major; the upper triangle is left alone) and to `b` (`n`): `a += J^T J = w_D F^T H F` and `b += J^T e = w_D F^T sum_k r_k
    /// Sigma_k^-1 (x - mu_k)`, the same model as the task's rows (see the [module docs](self)),
    /// formed from the `d x d` matrix `H` and the block structure of `F` in `O(d^2 n)` instead of
    /// the `O(d n^2)` of `J^T J` from rows. Columns as in [`Task::evaluate`] (`col_of`, `n`
    /// columns). Returns the task's cost `w_D (-log p(x) - C)`. Allocates only when `n` grows.
    fn add_normal_equations(
        &self,
        model: &Model,
        ws: &Workspace,
        q: &[Real],
        col_of: &[usize],
        n: usize,
        a: &mut [Real],
        b: &mut [Real],
    ) -> Real {
        let mut guard = self.scratch.lock().unwrap_or_else(|p| p.into_inner());
        let s = &mut *guard;
        let d = self.features.dim();
        let mix = &*self.mixture;
        let w = self.weight;
        self.features
            .features_and_jacobian_at(q, &mut s.x, &mut s.fj);
        if s.at.as_slice() != q {
            mix.component_logs(&s.x, &mut s.z, &mut s.logs);
            s.at.clear();
            s.at.extend_from_slice(q);
        }
        let (lse, active, best) = responsibilities(&s.logs, &mut s.r);
        // H and g = sum_k r_k P_k (x - mu_k).
        let h: &[Real] = if active <= 1 {
            let li = mix.components()[best].chol_inv().as_slice();
            let zk = &s.z[best * d..(best + 1) * d];
            for j in 0..d {
                let col = &li[j * d..(j + 1) * d];
                s.g[j] = (j..d).map(|i| col[i] * zk[i]).sum();
            }
            mix.components()[best].precision().as_slice()
        } else {
            blend(mix, &s.r, &s.z, &mut s.h, &mut s.g);
            &s.h
        };
        self.feature_columns(model, ws, q, col_of, &s.fj, &mut s.fcols);
        // T = H F (d x n), then a += w F^T T and b += w F^T g.
        s.t.clear();
        s.t.resize(d * n, 0.0);
        for fc in &s.fcols {
            let tc = &mut s.t[fc.col * d..(fc.col + 1) * d];
            for i in 0..fc.dim {
                let fi = fc.f[i];
                let hc = &h[(fc.offset + i) * d..(fc.offset + i + 1) * d];
                for (t, hv) in tc.iter_mut().zip(hc) {
                    *t += fi * hv;
                }
            }
        }
        for fc in &s.fcols {
            let o = fc.offset;
            for c2 in 0..=fc.col {
                let tc = &s.t[c2 * d + o..c2 * d + o + fc.dim];
                let mut acc = 0.0;
                for i in 0..fc.dim {
                    acc += fc.f[i] * tc[i];
                }
                a[fc.col + c2 * n] += w * acc;
            }
            let mut acc = 0.0;
            for i in 0..fc.dim {
                acc += fc.f[i] * s.g[o + i];
            }
            b[fc.col] += w * acc;
        }
        w * (-lse - mix.nll_floor())
    }
}

impl Task for PriorTask {
    fn normal_equations(&self) -> Option<&dyn NormalEquations> {
        Some(self)
    }

    fn rows(&self) -> usize {
        self.features.dim() + 1
    }

    fn fits(&self, model: &Model) -> bool {
        self.features.fits(model)
            && self
                .up
                .iter()
                .all(|&(j, vi, _)| j.0 < model.joints().len() && vi < model.nv())
    }

    fn priority(&self) -> u8 {
        self.priority
    }

    fn evaluate(
        &self,
        model: &Model,
        ws: &Workspace,
        q: &[Real],
        col_of: &[usize],
        e: &mut [Real],
        jac: &mut na::DMatrixViewMut<Real>,
    ) {
        let mut guard = self.scratch.lock().unwrap_or_else(|p| p.into_inner());
        let s = &mut *guard;
        let d = self.features.dim();
        let mix = &*self.mixture;
        let sw = self.weight.sqrt();
        s.at.clear();
        self.features
            .features_and_jacobian_at(q, &mut s.x, &mut s.fj);
        mix.component_logs(&s.x, &mut s.z, &mut s.logs);
        let (lse, active, best) = responsibilities(&s.logs, &mut s.r);
        let nll = -lse;
        // u: the column-major d x d matrix U; e_head: U (x - m).
        let u: &[Real] = if active <= 1 {
            let zk = &s.z[best * d..(best + 1) * d];
            s.e.copy_from_slice(zk);
            mix.components()[best].chol_inv().as_slice()
        } else {
            blended(mix, &s.r, &s.z, &mut s.u, &mut s.g, &mut s.e);
            &s.u
        };
        let head: Real = s.e.iter().map(|v| v * v).sum();
        let tail = (2.0 * (nll - mix.nll_floor()) - head).max(0.0).sqrt();
        for i in 0..d {
            e[i] = sw * s.e[i];
        }
        e[d] = sw * tail;
        // Jacobian: column c of J = sqrt(w) sum_i U[:, i] F[i, c].
        let mut add_column = |c: usize, o: usize, f: &[Real]| {
            for (i, fi) in f.iter().enumerate() {
                if *fi == 0.0 {
                    continue;
                }
                let ucol = &u[(o + i) * d..(o + i + 1) * d];
                let a = sw * fi;
                for r in 0..d {
                    jac[(r, c)] += a * ucol[r];
                }
            }
        };
        self.feature_columns(model, ws, q, col_of, &s.fj, &mut s.fcols);
        for fc in &s.fcols {
            add_column(fc.col, fc.offset, &fc.f[..fc.dim]);
        }
    }
}

/// Responsibilities `r_k` from the component logs; returns `log p(x)` (the log-sum-exp), how many
/// components are active (above [`ACTIVE`]) and the most responsible one.
fn responsibilities(logs: &[Real], r: &mut [Real]) -> (Real, usize, usize) {
    let lse = super::mixture::log_sum_exp(logs);
    let (mut active, mut best) = (0, 0);
    for k in 0..logs.len() {
        r[k] = (logs[k] - lse).exp();
        if r[k] > ACTIVE {
            active += 1;
        }
        if r[k] > r[best] {
            best = k;
        }
    }
    (lse, active, best)
}

/// The blended case: `H = sum_k r_k P_k` factorised as `L L^T`, `u = L^T` (column-major into
/// `u_out`), `e = L^-1 g` with `g = sum_k r_k P_k (x - mu_k)`.
fn blended(
    mix: &Mixture,
    r: &[Real],
    z: &[Real],
    u_out: &mut [Real],
    g: &mut [Real],
    e: &mut [Real],
) {
    let d = mix.dim();
    let h = u_out;
    blend(mix, r, z, h, g);
    // In-place lower Cholesky of h (column-major).
    for j in 0..d {
        let mut dj = h[j + j * d];
        for k in 0..j {
            dj -= h[j + k * d] * h[j + k * d];
        }
        let dj = dj.max(1e-300).sqrt();
        h[j + j * d] = dj;
        for i in j + 1..d {
            let mut sum = h[i + j * d];
            for k in 0..j {
                sum -= h[i + k * d] * h[j + k * d];
            }
            h[i + j * d] = sum / dj;
        }
    }
    // e = L^-1 g.
    for i in 0..d {
        let mut sum = g[i];
        for k in 0..i {
            sum -= h[i + k * d] * e[k];
        }
        e[i] = sum / h[i + i * d];
    }
    // U = L^T in place: move the lower triangle to the upper one, zero the lower.
    for c in 0..d {
        for rr in c + 1..d {
            h[c + rr * d] = h[rr + c * d];
            h[rr + c * d] = 0.0;
        }
    }
}

/// `h = sum_k r_k P_k` (column-major `d x d`) and `g = sum_k r_k P_k (x - mu_k)` over the active
/// components, from their whitened residuals `z`.
fn blend(mix: &Mixture, r: &[Real], z: &[Real], h: &mut [Real], g: &mut [Real]) {
    let d = mix.dim();
    h.iter_mut().for_each(|v| *v = 0.0);
    g.iter_mut().for_each(|v| *v = 0.0);
    for (k, c) in mix.components().iter().enumerate() {
        let rk = r[k];
        if rk <= ACTIVE {
            continue;
        }
        let p = c.precision().as_slice();
        for (hv, pv) in h.iter_mut().zip(p) {
            *hv += rk * pv;
        }
        // P (x - mu) = L^-T z.
        let li = c.chol_inv().as_slice();
        let zk = &z[k * d..(k + 1) * d];
        for j in 0..d {
            let col = &li[j * d..(j + 1) * d];
            let mut acc = 0.0;
            for i in j..d {
                acc += col[i] * zk[i];
            }
            g[j] += rk * acc;
        }
    }
}
