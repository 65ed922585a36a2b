//! The step within the box the limits give, written once: [`active_set`], the primal active-set
//! method over any convex quadratic model of the step, and its two dense forms, on the stacked
//! rows ([`BoxStep::compute`], every step rule and priority levels) and on the normal equations
//! ([`BoxStep::compute_normal`], Levenberg-Marquardt with tasks that add their own blocks, such
//! as the pose prior). The serial-chain backend calls [`active_set`] on fixed-size arrays.

use super::step::{Lin, StepRule, rule_step, thin_svd};
use crate::linalg::cholesky_solve;
use crate::math::Real;

/// Bounds closer than this count as met.
const EPS: Real = 1e-12;

/// The step `dq` within the box `lo <= dq <= hi` (`lo <= 0 <= hi`, first `n` entries) by the
/// primal active-set method: `dq` starts at 0 and moves toward each pass's unconstrained
/// solution only as far as the first bound on the way, which is then fixed; once no bound is in
/// the way, with `release`, the fixed coordinate whose gradient of the step's model points most
/// back into the box is freed again and the pass repeated (the KKT conditions of the bounded
/// problem), so for a convex quadratic model the step is its exact minimiser over the box.
///
/// `solve(locked, dq, trial)` writes the model's minimiser over the free coordinates, the
/// `locked` ones held at their `dq`, into the free entries of `trial`; `gradient(dq, locked,
/// grad)` the model's gradient at `dq` into the locked entries of `grad`. A step longer than
/// `max_step` in any free coordinate is scaled down (`INFINITY`: never). At most `3 n + 3`
/// passes and `n` releases; `dq` is feasible throughout. False when `solve` failed (`dq` then
/// holds the feasible part found so far).
#[allow(clippy::too_many_arguments)]
#[inline]
pub(crate) fn active_set(
    n: usize,
    lo: &[Real],
    hi: &[Real],
    dq: &mut [Real],
    locked: &mut [bool],
    trial: &mut [Real],
    grad: &mut [Real],
    max_step: Real,
    release: bool,
    mut solve: impl FnMut(&[bool], &[Real], &mut [Real]) -> bool,
    mut gradient: impl FnMut(&[Real], &[bool], &mut [Real]),
) -> bool {
    dq[..n].fill(0.0);
    locked[..n].fill(false);
    let mut releases = 0;
    for _pass in 0..3 * n + 3 {
        if !solve(&locked[..n], &dq[..n], &mut trial[..n]) {
            return false;
        }
        if max_step.is_finite() {
            let maxabs = (0..n)
                .filter(|&c| !locked[c])
                .fold(0.0 as Real, |a, c| a.max(trial[c].abs()));
            if maxabs > max_step {
                let f = max_step / maxabs;
                trial[..n].iter_mut().for_each(|t| *t *= f);
            }
        }
        // The first bound met on the way from dq to the pass's solution.
        let mut t: Real = 1.0;
        let mut hit = None;
        for c in 0..n {
            if locked[c] {
                continue;
            }
            let (s, d) = (trial[c], dq[c]);
            let bound = if s > hi[c] + EPS {
                hi[c]
            } else if s < lo[c] - EPS {
                lo[c]
            } else {
                continue;
            };
            let tc = ((bound - d) / (s - d)).clamp(0.0, 1.0);
            if tc < t {
                t = tc;
                hit = Some((c, bound));
            }
        }
        for c in 0..n {
            if !locked[c] {
                let x = dq[c] + t * (trial[c] - dq[c]);
                dq[c] = x.clamp(lo[c], hi[c]);
            }
        }
        if let Some((c, bound)) = hit {
            dq[c] = bound;
            locked[c] = true;
            continue;
        }
        if !release || releases >= n || !locked[..n].iter().any(|&l| l) {
            break;
        }
        gradient(&dq[..n], &locked[..n], &mut grad[..n]);
        let mut best: Option<(usize, Real)> = None;
        for c in 0..n {
            if !locked[c] {
                continue;
            }
            let g = grad[c];
            // At the lower bound the step may only grow: release when the gradient is negative
            // (growing lowers the cost); at the upper bound when it is positive.
            let inward = if dq[c] <= lo[c] + EPS { -g } else { g };
            if inward > EPS * (1.0 + g.abs()) && best.is_none_or(|(_, b)| inward > b) {
                best = Some((c, inward));
            }
        }
        match best {
            Some((c, _)) => {
                locked[c] = false;
                releases += 1;
            }
            None => break,
        }
    }
    true
}

/// Damping of the later priority levels of the undamped rules (pinv, Gauss-Newton) [same unit
/// as the weighted residual].
const LOWER_LEVEL_DAMPING: Real = 0.05;

/// What one step is computed from: the stacked Jacobian `jac` (m x n, column-major) and
/// residual `e` of the goals and tasks, the rule and its damping, and each row block's level.
pub(crate) struct StepSpec<'a> {
    pub(crate) rule: StepRule,
    pub(crate) jac: &'a [Real],
    pub(crate) e: &'a [Real],
    pub(crate) m: usize,
    pub(crate) n: usize,
    pub(crate) damping: Real,
    /// (first row, row count, priority level) of each goal and task.
    pub(crate) rows_of_level: &'a [(usize, usize, u8)],
    /// Smallest and largest level present.
    pub(crate) levels: (u8, u8),
    /// Largest change of any coordinate (not applied to gradient descent, whose line search
    /// sets the length).
    pub(crate) max_step: Real,
}

/// The model backend's step: the rule's step on the stacked residual, level by level when the
/// problem has priorities (each level's step in the null space of the levels before it, by the
/// same rule), or Levenberg-Marquardt's on the normal equations, inside the box
/// `lo <= dq <= hi` that the configuration and velocity limits give, by [`active_set`]. For the
/// least-squares rules (pinv, DLS, LM, Gauss-Newton) on one level, fixed coordinates are
/// released by the gradient of `0.5 |J dq + e|^2 + 0.5 l |dq|^2`, so the step is the exact
/// minimiser over the box for DLS and LM. The box always holds `dq = 0`, so the result is
/// feasible.
#[derive(Clone, Debug, Default)]
pub(crate) struct BoxStep {
    /// Lower and upper bound of each column's step (set by the caller before
    /// [`BoxStep::compute`]; `lo <= 0 <= hi`).
    pub(crate) lo: Vec<Real>,
    pub(crate) hi: Vec<Real>,
    /// The step.
    pub(crate) dq: Vec<Real>,
    /// Columns fixed at a bound.
    pub(crate) locked: Vec<bool>,
    trial: Vec<Real>,
    grad: Vec<Real>,
    /// `J dq + e` for the gradient.
    resid: Vec<Real>,
    work: Work,
}

/// The buffers of one pass.
#[derive(Clone, Debug, Default)]
struct Work {
    /// The Jacobian with the fixed columns zeroed, and the residual with their step moved in.
    jw: Vec<Real>,
    e_work: Vec<Real>,
    lin: Lin,
    null: Vec<Real>,
    jl: Vec<Real>,
    el: Vec<Real>,
    jt: Vec<Real>,
    part: Vec<Real>,
    level_rows: Vec<(usize, usize, u8)>,
    /// The normal equations of the free coordinates.
    na: Vec<Real>,
    nb: Vec<Real>,
}

impl BoxStep {
    /// Sizes the buffers for `m` rows and `n` columns, bounds open (no allocation once sized).
    pub(crate) fn resize(&mut self, m: usize, n: usize) {
        if self.dq.len() == n && self.work.e_work.len() == m {
            // Sized for this problem already: only the bounds are reset.
            self.lo.fill(Real::NEG_INFINITY);
            self.hi.fill(Real::INFINITY);
            return;
        }
        let w = &mut self.work;
        for (buf, len) in [
            (&mut self.dq, n),
            (&mut self.trial, n),
            (&mut self.grad, n),
            (&mut w.part, n),
            (&mut w.nb, n),
            (&mut self.resid, m),
            (&mut w.e_work, m),
            (&mut w.el, m),
            (&mut w.jw, m * n),
            (&mut w.jl, m * n),
            (&mut w.jt, m * n),
            (&mut w.null, n * n),
            (&mut w.na, n * n),
        ] {
            buf.clear();
            buf.resize(len, 0.0);
        }
        self.lo.clear();
        self.lo.resize(n, Real::NEG_INFINITY);
        self.hi.clear();
        self.hi.resize(n, Real::INFINITY);
        self.locked.clear();
        self.locked.resize(n, false);
        w.level_rows.clear();
        w.level_rows.reserve(m);
        for b in [
            &mut w.lin.a,
            &mut w.lin.b,
            &mut w.lin.u,
            &mut w.lin.v,
            &mut w.lin.s,
            &mut w.lin.tmp,
        ] {
            b.clear();
            b.reserve(m.max(n) * m.max(n));
        }
    }

    /// The stacked Jacobian of the last pass, fixed columns zeroed (m x n, column-major).
    pub(crate) fn jw(&self) -> &[Real] {
        &self.work.jw
    }

    /// Computes the step on the stacked rows into [`BoxStep::dq`].
    pub(crate) fn compute(&mut self, spec: &StepSpec) {
        let (m, n) = (spec.m, spec.n);
        if n == 0 || m == 0 {
            self.dq[..n].fill(0.0);
            self.locked[..n].fill(false);
            return;
        }
        let least_squares = spec.levels.0 == spec.levels.1
            && matches!(
                spec.rule,
                StepRule::Pseudoinverse { .. }
                    | StepRule::Dls { .. }
                    | StepRule::DlsAdaptive { .. }
                    | StepRule::LevenbergMarquardt { .. }
                    | StepRule::GaussNewton
            );
        let max_step = if matches!(spec.rule, StepRule::GradientDescent { .. }) {
            Real::INFINITY
        } else {
            spec.max_step
        };
        let BoxStep {
            lo,
            hi,
            dq,
            locked,
            trial,
            grad,
            resid,
            work,
        } = self;
        // A failed factorisation leaves the step at zero: the backend sees no step (a stall).
        active_set(
            n,
            lo,
            hi,
            dq,
            locked,
            trial,
            grad,
            max_step,
            least_squares,
            |locked, dq, trial| {
                work.jw.copy_from_slice(&spec.jac[..m * n]);
                work.e_work.copy_from_slice(&spec.e[..m]);
                for c in 0..n {
                    if locked[c] {
                        let fixed = dq[c];
                        for r in 0..m {
                            work.e_work[r] += work.jw[r + c * m] * fixed;
                            work.jw[r + c * m] = 0.0;
                        }
                    }
                }
                if spec.levels.0 == spec.levels.1 {
                    rule_step(
                        &spec.rule,
                        &work.jw,
                        m,
                        n,
                        &work.e_work,
                        spec.damping,
                        spec.rows_of_level,
                        &mut work.lin,
                        trial,
                    );
                } else {
                    work.prioritized(spec, trial);
                }
                true
            },
            |dq, locked, grad| {
                // r = J dq + e with the full Jacobian; g = J^T r + l dq on the fixed columns.
                resid[..m].copy_from_slice(&spec.e[..m]);
                for c in 0..n {
                    let d = dq[c];
                    if d != 0.0 {
                        for r in 0..m {
                            resid[r] += spec.jac[r + c * m] * d;
                        }
                    }
                }
                for c in (0..n).filter(|&c| locked[c]) {
                    let col = &spec.jac[c * m..(c + 1) * m];
                    grad[c] = spec.damping * dq[c]
                        + col
                            .iter()
                            .zip(&resid[..m])
                            .map(|(j, r)| j * r)
                            .sum::<Real>();
                }
            },
        );
    }

    /// Computes the Levenberg-Marquardt step on the normal equations `(A + l I) dq = -b` into
    /// [`BoxStep::dq`]: `a` holds `A` in its lower triangle (n x n, column-major; the upper one
    /// is not read), `damping` is `l`. Needs [`BoxStep::resize`] for `n` columns.
    pub(crate) fn compute_normal(
        &mut self,
        a: &[Real],
        b: &[Real],
        n: usize,
        damping: Real,
        max_step: Real,
    ) -> bool {
        let at = |r: usize, c: usize| if r >= c { a[r + c * n] } else { a[c + r * n] };
        let BoxStep {
            lo,
            hi,
            dq,
            locked,
            trial,
            grad,
            work,
            ..
        } = self;
        // False when a factorisation failed: a rejection.
        active_set(
            n,
            lo,
            hi,
            dq,
            locked,
            trial,
            grad,
            max_step,
            true,
            |locked, dq, trial| {
                // The free block of A + l I, the fixed rows and columns the identity; the free
                // right-hand side -(b + A_fixed dq_fixed).
                let (na, nb) = (&mut work.na, &mut work.nb);
                let any_locked = locked.iter().any(|&l| l);
                for c in 0..n {
                    let col = &mut na[c * n..(c + 1) * n];
                    if locked[c] {
                        col.fill(0.0);
                        col[c] = 1.0;
                        nb[c] = 0.0;
                        continue;
                    }
                    let mut rhs = -b[c];
                    if any_locked {
                        for r in c..n {
                            col[r] = if locked[r] { 0.0 } else { a[r + c * n] };
                        }
                        for k in (0..n).filter(|&k| locked[k]) {
                            rhs -= at(c, k) * dq[k];
                        }
                    } else {
                        col[c..].copy_from_slice(&a[c + c * n..(c + 1) * n]);
                    }
                    col[c] += damping;
                    nb[c] = rhs;
                }
                if !cholesky_solve(na, n, nb) || nb[..n].iter().any(|x| !x.is_finite()) {
                    return false;
                }
                trial[..n].copy_from_slice(&nb[..n]);
                true
            },
            |dq, locked, grad| {
                for c in (0..n).filter(|&c| locked[c]) {
                    let mut g = b[c] + damping * dq[c];
                    for (k, d) in dq.iter().enumerate() {
                        g += at(c, k) * d;
                    }
                    grad[c] = g;
                }
            },
        )
    }
}

impl Work {
    /// Strict priorities: level by level, the rule's step on the level's rows of `jw` (with
    /// `e_work`) in the null space of the levels before, into `trial`.
    fn prioritized(&mut self, spec: &StepSpec, trial: &mut [Real]) {
        let (m, n) = (spec.m, spec.n);
        self.null[..n * n].fill(0.0);
        for i in 0..n {
            self.null[i + i * n] = 1.0;
        }
        trial[..n].fill(0.0);
        for level in spec.levels.0..=spec.levels.1 {
            // This level's rows, renumbered from 0.
            self.level_rows.clear();
            let mut ml = 0;
            for &(r0, rows, l) in spec.rows_of_level {
                if l == level {
                    self.level_rows.push((r0, rows, level));
                    ml += rows;
                }
            }
            if ml == 0 {
                continue;
            }
            // jl = this level's rows of jw; el = e + jl * (step so far).
            let mut rr = 0;
            for k in 0..self.level_rows.len() {
                let (r0, rows, _) = self.level_rows[k];
                for r in r0..r0 + rows {
                    let mut acc = self.e_work[r];
                    for c in 0..n {
                        let jv = self.jw[r + c * m];
                        acc += jv * trial[c];
                        self.jl[rr + c * ml] = jv;
                    }
                    self.el[rr] = acc;
                    rr += 1;
                }
            }
            // jt = jl * null.
            for c in 0..n {
                for r in 0..ml {
                    let mut acc = 0.0;
                    for k in 0..n {
                        acc += self.jl[r + k * ml] * self.null[k + c * n];
                    }
                    self.jt[r + c * ml] = acc;
                }
            }
            // Row blocks of this level in jt's numbering, for SDLS.
            let mut start = 0;
            for k in 0..self.level_rows.len() {
                let rows = self.level_rows[k].1;
                self.level_rows[k] = (start, rows, level);
                start += rows;
            }
            // The later levels of an undamped rule are damped (Chiaverini's singularity-robust
            // task priority): near an algorithmic singularity, where a level's projected Jacobian
            // loses rank although its own does not, an undamped inverse would throw the levels
            // before it off their targets.
            let rule = match spec.rule {
                StepRule::Pseudoinverse { .. } | StepRule::GaussNewton if level > spec.levels.0 => {
                    StepRule::Dls {
                        lambda: LOWER_LEVEL_DAMPING,
                    }
                }
                r => r,
            };
            let damping = match rule {
                StepRule::Dls { lambda } if level > spec.levels.0 => lambda * lambda,
                _ => spec.damping,
            };
            rule_step(
                &rule,
                &self.jt[..ml * n],
                ml,
                n,
                &self.el[..ml],
                damping,
                &self.level_rows,
                &mut self.lin,
                &mut self.part,
            );
            for c in 0..n {
                trial[c] += self.part[c];
            }
            if level == spec.levels.1 {
                break;
            }
            // null -= V V^T over the significant right singular vectors of jt.
            let r = thin_svd(
                &self.jt[..ml * n],
                ml,
                n,
                &mut self.lin.u,
                &mut self.lin.v,
                &mut self.lin.s,
                &mut self.lin.tmp,
            );
            let smax = self.lin.s[..r].iter().cloned().fold(0.0, Real::max);
            for i in 0..r {
                if self.lin.s[i] <= 1e-9 * smax.max(1e-300) {
                    continue;
                }
                for a in 0..n {
                    for b in 0..n {
                        self.null[a + b * n] -= self.lin.v[a + i * n] * self.lin.v[b + i * n];
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Rng;

    /// Whether `dq` meets the KKT conditions of `min 0.5 dq^T (A + l I) dq + b^T dq` over the
    /// box: zero gradient on the free coordinates, pointing out of the box on the bound ones.
    fn kkt(a: &[Real], b: &[Real], n: usize, l: Real, lo: &[Real], hi: &[Real], dq: &[Real]) {
        let scale = 1.0 + b.iter().fold(0.0 as Real, |x, y| x.max(y.abs()));
        for c in 0..n {
            assert!(
                dq[c] >= lo[c] - 1e-12 && dq[c] <= hi[c] + 1e-12,
                "outside the box"
            );
            let g = b[c] + l * dq[c] + (0..n).map(|k| a[c + k * n] * dq[k]).sum::<Real>();
            let tol = 1e-9 * scale;
            if dq[c] <= lo[c] + 1e-12 && lo[c] < 0.0 {
                assert!(g >= -tol, "at the lower bound, gradient {g}");
            } else if dq[c] >= hi[c] - 1e-12 && hi[c] > 0.0 {
                assert!(g <= tol, "at the upper bound, gradient {g}");
            } else {
                assert!(g.abs() <= tol, "free, gradient {g}");
            }
        }
    }

    #[test]
    fn rows_and_normal_equations_give_the_box_minimiser() {
        let mut rng = Rng::new(3);
        for trial in 0..300 {
            let (m, n) = (1 + trial % 7, 1 + (trial / 7) % 9);
            let jac: Vec<Real> = (0..m * n).map(|_| rng.range(-1.0, 1.0)).collect();
            let e: Vec<Real> = (0..m).map(|_| rng.range(-2.0, 2.0)).collect();
            let l = 1e-3;
            // A = J^T J (full, for the check; the solver reads its lower triangle), b = J^T e.
            let mut a = vec![0.0; n * n];
            let mut b = vec![0.0; n];
            for c in 0..n {
                for r in 0..n {
                    a[r + c * n] = (0..m).map(|k| jac[k + r * m] * jac[k + c * m]).sum();
                }
                b[c] = (0..m).map(|k| jac[k + c * m] * e[k]).sum();
            }
            let mut bs = BoxStep::default();
            bs.resize(m, n);
            for c in 0..n {
                bs.lo[c] = -rng.range(0.0, 0.3);
                bs.hi[c] = rng.range(0.0, 0.3);
            }
            let (lo, hi) = (bs.lo.clone(), bs.hi.clone());
            bs.compute(&StepSpec {
                rule: StepRule::LevenbergMarquardt { lambda0: l },
                jac: &jac,
                e: &e,
                m,
                n,
                damping: l,
                rows_of_level: &[(0, m, 0)],
                levels: (0, 0),
                max_step: Real::INFINITY,
            });
            let by_rows = bs.dq.clone();
            kkt(&a, &b, n, l, &lo, &hi, &by_rows);
            assert!(bs.compute_normal(&a, &b, n, l, Real::INFINITY));
            kkt(&a, &b, n, l, &lo, &hi, &bs.dq);
            for c in 0..n {
                assert!((by_rows[c] - bs.dq[c]).abs() <= 1e-8, "trial {trial}");
            }
        }
    }
}
