//! Gaussian mixtures on feature vectors, and their fitting: a full-covariance Gaussian with
//! shrinkage, and a mixture fitted by expectation-maximisation.
//!
//! The density is `p(x) = sum_k pi_k N(x; mu_k, Sigma_k)`; the negative log-likelihood
//! `-log p(x)` is in nats. A single Gaussian is the mixture with one component.
//!
//! # Fitting
//!
//! **Gaussian** ([`fit_gaussian`]): sample mean, and the sample covariance `S` shrunk toward its
//! own diagonal, `Sigma = (1 - l) S + l diag(S) + eps I`, with the intensity `l` estimated from
//! the data (Ledoit and Wolf's analytic estimate for the diagonal target, as given by Schafer and
//! Strimmer 2005: `l = sum_{i != j} Var(s_ij) / sum_{i != j} s_ij^2`, clamped to `[0, 1]`) or
//! fixed ([`Shrinkage`]), and a floor `eps` [rad^2] on the variances. Mocap frames are strongly
//! correlated in time, so the analytic `l` (which assumes independent samples) is a lower bound
//! of what the data support; [`FitOptions::min_shrinkage`] sets a floor on it.
//!
//! **Mixture** ([`fit_mixture`]): k-means++ seeding with a fixed seed and a few Lloyd
//! iterations, then EM. Each covariance has a conjugate (inverse-Wishart) prior
//! `p(Sigma_k) ~ |Sigma_k|^(-nu/2) exp(-nu/2 tr(Sigma_0 Sigma_k^-1))` with
//! `Sigma_0 = tau Sigma_all + eps I`, `Sigma_all` the covariance of the single Gaussian fitted to
//! all the data (with its shrinkage), so the M-step is
//! `Sigma_k = (S_k + nu Sigma_0) / (N_k + nu)` (`S_k` the responsibility-weighted scatter,
//! `N_k` the component's frame count): every covariance stays positive definite and well
//! conditioned, however few frames a component holds. EM then increases
//! `J = sum_n log p(x_n) + sum_k log p(Sigma_k)` (the penalised log-likelihood) at every
//! iteration; [`FitReport`] gives `J` and the plain log-likelihood per iteration, per frame.
//!
//! # Why not a crate
//!
//! `linfa-clustering` 0.8 has a Gaussian mixture that builds on this toolchain without a BLAS
//! (it uses the pure-Rust `linfa-linalg`), but it works on `ndarray` (a second linear-algebra
//! stack beside nalgebra, plus `ndarray-rand`, `ndarray-stats`, `linfa-nn`, `rand_xoshiro`),
//! and it regularises by adding a fixed `reg_covar` to the diagonal, which does not keep EM's
//! objective monotone. The few hundred lines here use nalgebra (its matrix products run on
//! `matrixmultiply`), give the MAP M-step above and report every iteration.

use super::PriorError;
use crate::math::{Real, Rng};
use nalgebra as na;

const LN_2PI: Real = 1.837_877_066_409_345_3;

/// One Gaussian component: weight, mean and covariance, with its factors.
#[derive(Clone, Debug, PartialEq)]
pub struct Component {
    weight: Real,
    mean: na::DVector<Real>,
    cov: na::DMatrix<Real>,
    /// `L^-1`, `L` the lower Cholesky factor of the covariance.
    chol_inv: na::DMatrix<Real>,
    /// `Sigma^-1`.
    precision: na::DMatrix<Real>,
    /// `log pi_k - 0.5 (d log 2 pi + log det Sigma_k)`.
    log_norm: Real,
    log_det: Real,
}

impl Component {
    /// Mixing weight `pi_k` in `[0, 1]`.
    pub fn weight(&self) -> Real {
        self.weight
    }
    /// Mean `mu_k` [feature units, rad].
    pub fn mean(&self) -> &na::DVector<Real> {
        &self.mean
    }
    /// Covariance `Sigma_k` [rad^2].
    pub fn covariance(&self) -> &na::DMatrix<Real> {
        &self.cov
    }
    /// `L^-1` (lower triangular), `Sigma_k = L L^T`: `|L^-1 (x - mu)|^2` is the squared
    /// Mahalanobis distance.
    pub fn chol_inv(&self) -> &na::DMatrix<Real> {
        &self.chol_inv
    }
    /// `Sigma_k^-1` [1/rad^2].
    pub fn precision(&self) -> &na::DMatrix<Real> {
        &self.precision
    }
    /// `log pi_k - 0.5 (d log 2 pi + log det Sigma_k)`: the log of the weighted density at the
    /// mean.
    pub fn log_norm(&self) -> Real {
        self.log_norm
    }
    /// `log det Sigma_k`.
    pub fn log_det(&self) -> Real {
        self.log_det
    }
}

/// A Gaussian mixture over feature vectors of length `dim`.
#[derive(Clone, Debug, PartialEq)]
pub struct Mixture {
    dim: usize,
    components: Vec<Component>,
    nll_floor: Real,
}

impl Mixture {
    /// A mixture from weights (non-negative, summing to 1 within 1e-6; used as given), means and
    /// covariances (symmetric positive definite, `dim x dim`). Fails with a message naming the
    /// bad component.
    pub fn new(
        weights: &[Real],
        means: &[na::DVector<Real>],
        covs: &[na::DMatrix<Real>],
    ) -> Result<Mixture, PriorError> {
        let k = weights.len();
        if k == 0 || means.len() != k || covs.len() != k {
            return Err(PriorError::Format(format!(
                "a mixture needs as many weights, means and covariances (got {k}, {}, {})",
                means.len(),
                covs.len()
            )));
        }
        let dim = means[0].len();
        let total: Real = weights.iter().sum();
        if weights.iter().any(|w| !(w.is_finite() && *w >= 0.0)) || (total - 1.0).abs() > 1e-6 {
            return Err(PriorError::Format(format!(
                "mixture weights must be >= 0 and sum to 1 (sum {total})"
            )));
        }
        let mut components = Vec::with_capacity(k);
        for i in 0..k {
            if means[i].len() != dim || covs[i].shape() != (dim, dim) {
                return Err(PriorError::Format(format!(
                    "component {i}: mean or covariance is not of dimension {dim}"
                )));
            }
            if means[i]
                .iter()
                .chain(covs[i].iter())
                .any(|x| !x.is_finite())
            {
                return Err(PriorError::Format(format!(
                    "component {i}: a mean or covariance value is not finite"
                )));
            }
            let cov = (&covs[i] + covs[i].transpose()) * 0.5;
            let chol = na::Cholesky::new(cov.clone()).ok_or_else(|| {
                PriorError::Format(format!(
                    "component {i}: the covariance is not positive definite"
                ))
            })?;
            let l = chol.l();
            let log_det = 2.0 * l.diagonal().iter().map(|x| x.ln()).sum::<Real>();
            let chol_inv = l
                .solve_lower_triangular(&na::DMatrix::identity(dim, dim))
                .ok_or_else(|| {
                    PriorError::Format(format!("component {i}: singular Cholesky factor"))
                })?;
            let precision = chol_inv.transpose() * &chol_inv;
            let w = weights[i];
            components.push(Component {
                weight: w,
                mean: means[i].clone(),
                cov,
                chol_inv,
                precision,
                log_norm: w.ln() - 0.5 * (dim as Real * LN_2PI + log_det),
                log_det,
            });
        }
        let nll_floor = components
            .iter()
            .map(|c| -c.log_norm)
            .fold(Real::INFINITY, Real::min)
            - (k as Real).ln();
        Ok(Mixture {
            dim,
            components,
            nll_floor,
        })
    }

    /// Feature dimension.
    pub fn dim(&self) -> usize {
        self.dim
    }
    /// Number of components.
    pub fn len(&self) -> usize {
        self.components.len()
    }
    /// True when the mixture has no component (never, for a constructed mixture).
    pub fn is_empty(&self) -> bool {
        self.components.is_empty()
    }
    /// The components.
    pub fn components(&self) -> &[Component] {
        &self.components
    }
    /// A lower bound of the negative log-likelihood [nats]:
    /// `min_k (-log_norm_k) - log K <= -log p(x)` for every `x`.
    pub fn nll_floor(&self) -> Real {
        self.nll_floor
    }

    /// `log(pi_k N(x; mu_k, Sigma_k))` for every component into `out` (length K), and the
    /// whitened differences `L_k^-1 (x - mu_k)` into `z` (length K * dim, component-major).
    /// Allocates nothing.
    pub fn component_logs(&self, x: &[Real], z: &mut [Real], out: &mut [Real]) {
        let d = self.dim;
        for (k, c) in self.components.iter().enumerate() {
            let zk = &mut z[k * d..(k + 1) * d];
            whiten(&c.chol_inv, c.mean.as_slice(), x, zk);
            let m2: Real = zk.iter().map(|v| v * v).sum();
            out[k] = c.log_norm - 0.5 * m2;
        }
    }

    /// `log p(x)` [nats].
    pub fn log_density(&self, x: &[Real]) -> Real {
        let mut z = vec![0.0; self.len() * self.dim];
        let mut l = vec![0.0; self.len()];
        self.component_logs(x, &mut z, &mut l);
        log_sum_exp(&l)
    }

    /// The negative log-likelihood `-log p(x)` [nats].
    pub fn nll(&self, x: &[Real]) -> Real {
        -self.log_density(x)
    }

    /// The responsibilities `r_k = pi_k N_k(x) / p(x)` into `r` (length K).
    pub fn responsibilities(&self, x: &[Real], r: &mut [Real]) {
        let mut z = vec![0.0; self.len() * self.dim];
        self.component_logs(x, &mut z, r);
        let lse = log_sum_exp(r);
        for v in r.iter_mut() {
            *v = (*v - lse).exp();
        }
    }

    /// The gradient of the negative log-likelihood, `sum_k r_k Sigma_k^-1 (x - mu_k)`
    /// [1/rad], into `grad`.
    pub fn nll_gradient(&self, x: &[Real], grad: &mut [Real]) {
        let mut r = vec![0.0; self.len()];
        self.responsibilities(x, &mut r);
        grad.iter_mut().for_each(|g| *g = 0.0);
        for (c, rk) in self.components.iter().zip(&r) {
            let diff = na::DVector::from_column_slice(x) - &c.mean;
            let g = &c.precision * diff;
            for i in 0..self.dim {
                grad[i] += rk * g[i];
            }
        }
    }
}

/// `z = L^-1 (x - mu)` for a lower-triangular column-major `L^-1`.
#[inline]
pub(crate) fn whiten(chol_inv: &na::DMatrix<Real>, mean: &[Real], x: &[Real], z: &mut [Real]) {
    let d = mean.len();
    let li = chol_inv.as_slice();
    z.iter_mut().for_each(|v| *v = 0.0);
    for j in 0..d {
        let y = x[j] - mean[j];
        if y == 0.0 {
            continue;
        }
        let col = &li[j * d..(j + 1) * d];
        for i in j..d {
            z[i] += col[i] * y;
        }
    }
}

/// `log sum_i exp(v_i)`, stable; `-inf` for an empty or all `-inf` input.
pub fn log_sum_exp(v: &[Real]) -> Real {
    let m = v.iter().cloned().fold(Real::NEG_INFINITY, Real::max);
    if !m.is_finite() {
        return m;
    }
    m + v.iter().map(|x| (x - m).exp()).sum::<Real>().ln()
}

/// How the single Gaussian's covariance is shrunk toward its diagonal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shrinkage {
    /// The analytic Ledoit-Wolf / Schafer-Strimmer intensity for the diagonal target.
    LedoitWolf,
    /// A fixed intensity in `[0, 1]` (0: the sample covariance; 1: its diagonal).
    Fixed(Real),
}

/// Options of [`fit_gaussian`] and [`fit_mixture`], with their defaults.
#[derive(Clone, Debug, PartialEq)]
pub struct FitOptions {
    /// Number of mixture components `K` (1: a single Gaussian with shrinkage). Default 8.
    pub components: usize,
    /// Most EM iterations. Default 200.
    pub max_iterations: usize,
    /// EM stops when the penalised log-likelihood changes by less than this fraction. Default
    /// 1e-7.
    pub tolerance: Real,
    /// Seed of the k-means++ start. Default 1.
    pub seed: u64,
    /// Lloyd iterations after k-means++ seeding. Default 10.
    pub kmeans_iterations: usize,
    /// Single Gaussian: shrinkage toward the diagonal. Default Ledoit-Wolf.
    pub shrinkage: Shrinkage,
    /// Single Gaussian: smallest shrinkage intensity used. Default 0.1.
    pub min_shrinkage: Real,
    /// Mixture: strength `nu` of the covariance prior, in frames (pseudo-counts). Default 500.
    pub prior_frames: Real,
    /// Mixture: `tau`, the prior covariance as a fraction of the overall covariance.
    /// Default 1.
    pub prior_fraction: Real,
    /// Floor `eps` added to every variance [rad^2]. Default 1e-4 (about (0.6 deg)^2).
    pub variance_floor: Real,
    /// [`PosePrior::fit`](super::PosePrior::fit): add each frame's mirror image
    /// (see [`mirror`](super::mirror)). Default false.
    pub mirror: bool,
    /// [`PosePrior::fit`](super::PosePrior::fit): use every `frame_stride`-th frame. Default 1.
    pub frame_stride: usize,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            components: 8,
            max_iterations: 200,
            tolerance: 1e-7,
            seed: 1,
            kmeans_iterations: 10,
            shrinkage: Shrinkage::LedoitWolf,
            min_shrinkage: 0.1,
            prior_frames: 500.0,
            prior_fraction: 1.0,
            variance_floor: 1e-4,
            mirror: false,
            frame_stride: 1,
        }
    }
}

impl FitOptions {
    fn check(&self) -> Result<(), PriorError> {
        let bad = |name: &'static str, what: String| Err(PriorError::BadOption { name, what });
        if self.components == 0 || self.components > 1000 {
            return bad(
                "components",
                format!("must be in 1..=1000, got {}", self.components),
            );
        }
        if self.max_iterations == 0 {
            return bad("max_iterations", "must be at least 1".into());
        }
        if !(self.tolerance.is_finite() && self.tolerance >= 0.0) {
            return bad("tolerance", "must be finite and >= 0".into());
        }
        if let Shrinkage::Fixed(l) = self.shrinkage
            && !(0.0..=1.0).contains(&l)
        {
            return bad("shrinkage", format!("must be in [0, 1], got {l}"));
        }
        if !(0.0..=1.0).contains(&self.min_shrinkage) {
            return bad("min_shrinkage", "must be in [0, 1]".into());
        }
        if !(self.prior_frames.is_finite() && self.prior_frames >= 0.0) {
            return bad("prior_frames", "must be finite and >= 0".into());
        }
        if !(self.prior_fraction.is_finite() && self.prior_fraction >= 0.0) {
            return bad("prior_fraction", "must be finite and >= 0".into());
        }
        if !(self.variance_floor.is_finite() && self.variance_floor > 0.0) {
            return bad("variance_floor", "must be a positive number [rad^2]".into());
        }
        Ok(())
    }
}

/// One EM iteration: the values at the parameters entering it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EmIteration {
    /// Mean log-likelihood per frame, `(1/N) sum_n log p(x_n)` [nats].
    pub log_likelihood: Real,
    /// The penalised log-likelihood per frame, `J / N` [nats], which EM never decreases.
    pub objective: Real,
}

/// What a fit did.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct FitReport {
    /// One entry per EM iteration (a single Gaussian: one entry).
    pub iterations: Vec<EmIteration>,
    /// True when EM stopped on the tolerance (always true for a single Gaussian).
    pub converged: bool,
    /// Frames fitted.
    pub frames: usize,
    /// The single Gaussian's shrinkage intensity.
    pub shrinkage: Option<Real>,
}

/// Fits one full-covariance Gaussian with shrinkage to the columns of `data` (`dim x N`).
pub fn fit_gaussian(
    data: &na::DMatrix<Real>,
    opts: &FitOptions,
) -> Result<(Mixture, FitReport), PriorError> {
    opts.check()?;
    let (d, n) = data.shape();
    if n < 2 {
        return Err(PriorError::TooFewFrames {
            frames: n,
            needed: 2,
        });
    }
    let mean = data.column_mean();
    let mut xc = data.clone();
    for mut c in xc.column_iter_mut() {
        c -= &mean;
    }
    let nf = n as Real;
    let s = (&xc * xc.transpose()) / (nf - 1.0);
    let lambda = match opts.shrinkage {
        Shrinkage::Fixed(l) => l,
        Shrinkage::LedoitWolf => {
            let x2 = xc.component_mul(&xc);
            let w2 = &x2 * x2.transpose();
            let (mut num, mut den) = (0.0, 0.0);
            for i in 0..d {
                for j in 0..d {
                    if i == j {
                        continue;
                    }
                    let wbar = (nf - 1.0) / nf * s[(i, j)];
                    let var = nf / (nf - 1.0).powi(3) * (w2[(i, j)] - nf * wbar * wbar);
                    num += var.max(0.0);
                    den += s[(i, j)] * s[(i, j)];
                }
            }
            if den > 0.0 {
                (num / den).clamp(0.0, 1.0)
            } else {
                1.0
            }
        }
    }
    .max(opts.min_shrinkage);
    // (1 - l) S + l diag(S) + eps I: off-diagonal scaled, diagonal kept, plus the floor.
    let mut cov = &s * (1.0 - lambda);
    for i in 0..d {
        cov[(i, i)] = s[(i, i)] + opts.variance_floor;
    }
    let mix = Mixture::new(&[1.0], &[mean], &[cov])?;
    let ll = mean_log_likelihood(&mix, data);
    let report = FitReport {
        iterations: vec![EmIteration {
            log_likelihood: ll,
            objective: ll,
        }],
        converged: true,
        frames: n,
        shrinkage: Some(lambda),
    };
    Ok((mix, report))
}

/// Mean log-likelihood per column of `data` [nats].
pub fn mean_log_likelihood(mix: &Mixture, data: &na::DMatrix<Real>) -> Real {
    let lp = log_probs(mix, data);
    let n = data.ncols();
    let mut total = 0.0;
    let mut col = vec![0.0; mix.len()];
    for i in 0..n {
        for k in 0..mix.len() {
            col[k] = lp[(k, i)];
        }
        total += log_sum_exp(&col);
    }
    total / n as Real
}

/// `log(pi_k N(x_n))` for every component (rows) and column (cols).
fn log_probs(mix: &Mixture, data: &na::DMatrix<Real>) -> na::DMatrix<Real> {
    let (d, n) = data.shape();
    let mut lp = na::DMatrix::zeros(mix.len(), n);
    let mut y = na::DMatrix::zeros(d, n);
    for (k, c) in mix.components.iter().enumerate() {
        y.copy_from(data);
        for mut col in y.column_iter_mut() {
            col -= &c.mean;
        }
        let z = &c.chol_inv * &y;
        for i in 0..n {
            lp[(k, i)] = c.log_norm - 0.5 * z.column(i).norm_squared();
        }
    }
    lp
}

/// k-means++ seeding and Lloyd iterations: the cluster of each column.
fn kmeans(data: &na::DMatrix<Real>, k: usize, seed: u64, iterations: usize) -> Vec<usize> {
    let n = data.ncols();
    let mut rng = Rng::new(seed);
    let mut centers: Vec<na::DVector<Real>> = Vec::with_capacity(k);
    let first = (rng.uniform() * n as Real) as usize % n;
    centers.push(data.column(first).into_owned());
    let mut d2: Vec<Real> = (0..n)
        .map(|i| (data.column(i) - &centers[0]).norm_squared())
        .collect();
    while centers.len() < k {
        let total: Real = d2.iter().sum();
        let pick = if total > 0.0 {
            let mut u = rng.uniform() * total;
            let mut idx = n - 1;
            for (i, v) in d2.iter().enumerate() {
                if u < *v {
                    idx = i;
                    break;
                }
                u -= v;
            }
            idx
        } else {
            (rng.uniform() * n as Real) as usize % n
        };
        let c = data.column(pick).into_owned();
        for i in 0..n {
            d2[i] = d2[i].min((data.column(i) - &c).norm_squared());
        }
        centers.push(c);
    }
    let mut assign = vec![0usize; n];
    for it in 0..=iterations {
        let mut changed = false;
        for i in 0..n {
            let x = data.column(i);
            let mut best = (Real::INFINITY, 0);
            for (j, c) in centers.iter().enumerate() {
                let dd = (x - c).norm_squared();
                if dd < best.0 {
                    best = (dd, j);
                }
            }
            if assign[i] != best.1 || it == 0 {
                changed |= assign[i] != best.1;
                assign[i] = best.1;
            }
        }
        if it == iterations || (!changed && it > 0) {
            break;
        }
        // Update centres; an empty cluster takes the point farthest from its centre.
        let mut counts = vec![0usize; k];
        let mut sums = vec![na::DVector::zeros(data.nrows()); k];
        for i in 0..n {
            counts[assign[i]] += 1;
            sums[assign[i]] += data.column(i);
        }
        for j in 0..k {
            if counts[j] > 0 {
                centers[j] = &sums[j] / counts[j] as Real;
            }
        }
        for j in 0..k {
            if counts[j] == 0 {
                let far = (0..n)
                    .max_by(|&a, &b| {
                        let da = (data.column(a) - &centers[assign[a]]).norm_squared();
                        let db = (data.column(b) - &centers[assign[b]]).norm_squared();
                        da.total_cmp(&db)
                    })
                    .unwrap_or(0);
                centers[j] = data.column(far).into_owned();
                assign[far] = j;
            }
        }
    }
    assign
}

/// The MAP M-step from responsibilities `resp` (K x N).
fn m_step(
    data: &na::DMatrix<Real>,
    resp: &na::DMatrix<Real>,
    prior_cov: &na::DMatrix<Real>,
    nu: Real,
) -> Result<Mixture, PriorError> {
    let (d, n) = data.shape();
    let k = resp.nrows();
    let mut weights = Vec::with_capacity(k);
    let mut means = Vec::with_capacity(k);
    let mut covs = Vec::with_capacity(k);
    let global_mean = data.column_mean();
    let mut w = na::DMatrix::zeros(d, n);
    for j in 0..k {
        let r = resp.row(j);
        let nk: Real = r.iter().sum();
        weights.push(nk / n as Real);
        let mean = if nk > 1e-300 {
            (data * r.transpose()) / nk
        } else {
            global_mean.clone()
        };
        for i in 0..n {
            let s = r[i].sqrt();
            let mut col = w.column_mut(i);
            col.copy_from(&data.column(i));
            col -= &mean;
            col *= s;
        }
        let mut cov = &w * w.transpose() + prior_cov * nu;
        cov /= nk + nu;
        means.push(mean);
        covs.push(cov);
    }
    let total: Real = weights.iter().sum();
    for x in &mut weights {
        *x /= total;
    }
    Mixture::new(&weights, &means, &covs)
}

/// Fits a `K`-component Gaussian mixture to the columns of `data` (`dim x N`) by EM (see the
/// [module docs](self)). `progress(iteration, values)` is called after every E-step.
pub fn fit_mixture(
    data: &na::DMatrix<Real>,
    opts: &FitOptions,
    progress: &mut dyn FnMut(usize, &EmIteration),
) -> Result<(Mixture, FitReport), PriorError> {
    opts.check()?;
    let (d, n) = data.shape();
    let k = opts.components;
    if n < k.max(2) {
        return Err(PriorError::TooFewFrames {
            frames: n,
            needed: k.max(2),
        });
    }
    // The prior covariance: tau times the overall (shrunk) covariance, plus the floor.
    let (global, _) = fit_gaussian(data, opts)?;
    let mut prior_cov = global.components[0].cov.clone() * opts.prior_fraction;
    for i in 0..d {
        prior_cov[(i, i)] += opts.variance_floor;
    }
    let nu = opts.prior_frames;
    let assign = kmeans(data, k, opts.seed, opts.kmeans_iterations);
    let mut resp = na::DMatrix::zeros(k, n);
    for (i, a) in assign.iter().enumerate() {
        resp[(*a, i)] = 1.0;
    }
    // With nu = 0 the prior vanishes; keep covariances regular with the floor alone.
    let nu_eff = if nu > 0.0 { nu } else { 1e-9 };
    let mut mix = m_step(data, &resp, &prior_cov, nu_eff)?;
    let mut report = FitReport {
        frames: n,
        ..Default::default()
    };
    let mut prev: Option<Real> = None;
    let mut col = vec![0.0; k];
    for it in 0..opts.max_iterations {
        let lp = log_probs(&mix, data);
        let mut ll = 0.0;
        for i in 0..n {
            for j in 0..k {
                col[j] = lp[(j, i)];
            }
            let lse = log_sum_exp(&col);
            ll += lse;
            for j in 0..k {
                resp[(j, i)] = (col[j] - lse).exp();
            }
        }
        let mut penalty = 0.0;
        for c in &mix.components {
            let tr: Real = prior_cov.component_mul(&c.precision).sum();
            penalty += -0.5 * nu_eff * c.log_det - 0.5 * nu_eff * tr;
        }
        let entry = EmIteration {
            log_likelihood: ll / n as Real,
            objective: (ll + penalty) / n as Real,
        };
        report.iterations.push(entry);
        progress(it, &entry);
        if let Some(p) = prev
            && (entry.objective - p).abs() <= opts.tolerance * entry.objective.abs().max(1e-300)
        {
            report.converged = true;
            break;
        }
        prev = Some(entry.objective);
        if it + 1 == opts.max_iterations {
            break;
        }
        mix = m_step(data, &resp, &prior_cov, nu_eff)?;
    }
    Ok((mix, report))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gradient_matches_finite_differences() {
        let mut rng = Rng::new(2);
        let d = 4;
        let mut means = Vec::new();
        let mut covs = Vec::new();
        for _ in 0..3 {
            means.push(na::DVector::from_fn(d, |_, _| rng.normal()));
            let a = na::DMatrix::from_fn(d, d, |_, _| rng.normal());
            covs.push(&a * a.transpose() * 0.3 + na::DMatrix::identity(d, d) * 0.2);
        }
        let mix = Mixture::new(&[0.2, 0.5, 0.3], &means, &covs).unwrap();
        for _ in 0..20 {
            let x: Vec<Real> = (0..d).map(|_| rng.normal()).collect();
            let mut g = vec![0.0; d];
            mix.nll_gradient(&x, &mut g);
            for i in 0..d {
                let h = 1e-6;
                let mut xp = x.clone();
                xp[i] += h;
                let mut xm = x.clone();
                xm[i] -= h;
                let fd = (mix.nll(&xp) - mix.nll(&xm)) / (2.0 * h);
                assert!(
                    (fd - g[i]).abs() < 1e-6 * (1.0 + g[i].abs()),
                    "{fd} vs {}",
                    g[i]
                );
            }
            assert!(mix.nll(&x) >= mix.nll_floor());
        }
    }
}
