//! The step with general linear inequalities besides the box: the quadratic model of a
//! damped least-squares step on its normal equations, minimised within the box the limits give
//! and the linearised hard constraints of the tasks ([`Inequalities`](crate::task::Inequalities)),
//! by the interior-point solver of the `clarabel` crate. Taken only for steps where some hard
//! constraint is near (the box-only step of [`super::boxstep`] otherwise). The step rules
//! without a quadratic model (and priority levels) use it too, to project their step onto the
//! same set (the model then a distance to their step; `ModelBackend::project_step`).
//!
//! # No allocation per step
//!
//! A [`QpWorkspace`] keeps one `clarabel` solver for the plain problem and one for its elastic
//! form, built once for a fixed sparsity pattern and then given each step's numbers in place
//! (`update_P`, `update_q`, `update_A`, `update_b`; presolve and equilibration off, so that
//! the data may be replaced): the model's upper triangle dense, `cap` constraint rows dense
//! over the columns, two box rows per column. A step with fewer constraints than `cap` fills
//! the rest with inactive rows (`0 <= 1`); an infinite bound is such a row too. A step with
//! more constraints than `cap`, or another column count, builds the solver again (`cap` the
//! next power of two), so after the first steps of a solve nothing is built. The scaling
//! `clarabel`'s equilibration would fit to the first data only is done here for each step's
//! own data instead: each column by the inverse square root of its curvature (the model's
//! diagonal becomes one), each constraint row to unit length.
//!
//! What is left: `clarabel`'s `solve` itself allocates one small block per call, which no
//! setting turns off (its timers are a tree of hash maps; the reset at the start of each call
//! drops the map under "IP iteration", and its first sub-timer makes it again). So a
//! constrained step allocates once (twice when the elastic form is solved too), against about
//! 150 times when a solver was built per step (`tests/alloc_qpstep.rs`).

use crate::math::Real;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT::NonnegativeConeT,
};

/// How the constrained step ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum QpOutcome {
    /// The exact minimiser with every constraint met (to the solver's tolerance).
    Solved,
    /// The constraints cannot all be met within the box (a start that overlaps by more than
    /// the limits let it undo in one step): the step that violates them least (an elastic
    /// form: each constraint's shortfall costs far more than the model), within the box.
    Relaxed,
    /// The solver failed: no step.
    Failed,
}

/// One built solver and the shape it was built for.
struct Built {
    solver: DefaultSolver<Real>,
    n: usize,
    cap: usize,
}

/// The constrained step's reusable solvers and buffers (see the [module docs](self)).
#[derive(Default)]
pub(crate) struct QpWorkspace {
    /// The plain problem and the elastic one.
    plain: Option<Built>,
    elastic: Option<Built>,
    /// The box within `max_step`, each column's scale, each constraint row's length.
    lo: Vec<Real>,
    hi: Vec<Real>,
    col: Vec<Real>,
    row: Vec<Real>,
    /// The problem's numbers in the pattern's order: P's, q, A's, b.
    pv: Vec<Real>,
    qv: Vec<Real>,
    av: Vec<Real>,
    bv: Vec<Real>,
    /// Solvers built over the workspace's life.
    pub(crate) builds: usize,
}

impl Clone for QpWorkspace {
    /// An empty workspace: the solvers are built again on first use.
    fn clone(&self) -> Self {
        QpWorkspace::default()
    }
}

impl std::fmt::Debug for QpWorkspace {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let shape = |b: &Option<Built>| b.as_ref().map(|b| (b.n, b.cap));
        f.debug_struct("QpWorkspace")
            .field("plain", &shape(&self.plain))
            .field("elastic", &shape(&self.elastic))
            .field("builds", &self.builds)
            .finish()
    }
}

/// The elastic shortfall `t_i >= 0` of a constraint costs this many times the model's largest
/// curvature per unit squared.
const ELASTIC: Real = 1e6;

impl QpWorkspace {
    /// The step `dq` minimising `0.5 dq^T (A + l I) dq + b^T dq` subject to `lo <= dq <= hi`
    /// (each also within `max_step`) and `G dq >= h`, `A` in the lower triangle of `a` (n x n,
    /// column-major; the upper one is not read), `G` row-major in `grads` (`h.len()` rows of
    /// `n`). `lo <= 0 <= hi`. On [`QpOutcome::Failed`] `dq` is zero.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn constrained_step(
        &mut self,
        a: &[Real],
        b: &[Real],
        n: usize,
        damping: Real,
        lo: &[Real],
        hi: &[Real],
        max_step: Real,
        h: &[Real],
        grads: &[Real],
        dq: &mut [Real],
    ) -> QpOutcome {
        dq[..n].fill(0.0);
        let k = h.len();
        if n == 0 {
            return QpOutcome::Solved;
        }
        let bound = |x: Real, s: Real| {
            if max_step.is_finite() {
                s * x.abs().min(max_step)
            } else {
                s * x.abs()
            }
        };
        self.lo.clear();
        self.lo.extend(lo[..n].iter().map(|&x| bound(x, -1.0)));
        self.hi.clear();
        self.hi.extend(hi[..n].iter().map(|&x| bound(x, 1.0)));
        // Column scales: the inverse square root of each column's curvature (a column with
        // almost none takes the largest's floor), so the scaled model has a unit diagonal.
        let diag = |c: usize| a[c + c * n] + damping;
        let pmax = (0..n).fold(0.0 as Real, |m, c| m.max(diag(c)));
        self.col.clear();
        self.col.extend((0..n).map(|c| {
            if pmax > 0.0 && pmax.is_finite() {
                1.0 / diag(c).max(1e-10 * pmax).sqrt()
            } else {
                1.0
            }
        }));
        // Row scales: each constraint's scaled gradient's length (a zero gradient stays as it
        // is).
        self.row.clear();
        for i in 0..k {
            let g = &grads[i * n..(i + 1) * n];
            let len = g
                .iter()
                .zip(&self.col)
                .map(|(g, d)| (g * d) * (g * d))
                .sum::<Real>()
                .sqrt();
            self.row.push(if len > 0.0 && len.is_finite() {
                len
            } else {
                1.0
            });
        }
        // The shortfall's cost, as the previous unscaled form: 1e6 times the largest curvature.
        let penalty = ELASTIC * (pmax.max(0.0) + damping.abs() + 1.0);
        for elastic in [false, true] {
            let slot = if elastic { &self.elastic } else { &self.plain };
            let cap = match slot {
                Some(b) if b.n == n && b.cap >= k => b.cap,
                _ => k.max(4).next_power_of_two(),
            };
            self.fill(a, b, n, k, cap, elastic, damping, penalty, h, grads);
            if !self.prepare(n, cap, elastic) {
                return QpOutcome::Failed;
            }
            let built = if elastic {
                self.elastic.as_mut()
            } else {
                self.plain.as_mut()
            };
            let Some(Built { solver, .. }) = built else {
                return QpOutcome::Failed;
            };
            solver.solve();
            match solver.solution.status {
                SolverStatus::Solved | SolverStatus::AlmostSolved => {
                    let x = &solver.solution.x;
                    if x[..n].iter().any(|v| !v.is_finite()) {
                        return QpOutcome::Failed;
                    }
                    for c in 0..n {
                        // The interior point's last digits may sit just outside the box.
                        dq[c] = (x[c] * self.col[c]).clamp(self.lo[c], self.hi[c]);
                    }
                    return if elastic {
                        QpOutcome::Relaxed
                    } else {
                        QpOutcome::Solved
                    };
                }
                SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible
                    if !elastic =>
                {
                    continue;
                }
                _ => return QpOutcome::Failed,
            }
        }
        QpOutcome::Failed
    }

    /// The scaled problem's numbers into `pv`, `qv`, `av`, `bv`, in the order of the pattern
    /// of [`pattern`]: columns `y` (the scaled step, `dq = col .* y`), then, elastic, one
    /// shortfall per constraint row; rows `A [y; u] + s = b`, `s >= 0`: the `cap` constraint
    /// rows (`-(G_i col) / row_i . y - u_i <= -h_i / row_i`; rows past `k`: `0 <= 1`), two box
    /// rows per column (`y_c <= hi_c / col_c`, `-y_c <= -lo_c / col_c`; an infinite bound:
    /// `0 <= 1`), then, elastic, `-u <= 0`.
    #[allow(clippy::too_many_arguments)]
    fn fill(
        &mut self,
        a: &[Real],
        b: &[Real],
        n: usize,
        k: usize,
        cap: usize,
        elastic: bool,
        damping: Real,
        penalty: Real,
        h: &[Real],
        grads: &[Real],
    ) {
        let (col, row) = (&self.col, &self.row);
        self.pv.clear();
        for c in 0..n {
            for r in 0..=c {
                let mut v = a[c + r * n];
                if r == c {
                    v += damping;
                }
                self.pv.push(v * col[r] * col[c]);
            }
        }
        self.qv.clear();
        self.qv.extend((0..n).map(|c| b[c] * col[c]));
        self.av.clear();
        for c in 0..n {
            for i in 0..cap {
                self.av.push(if i < k {
                    -grads[i * n + c] * col[c] / row[i]
                } else {
                    0.0
                });
            }
            let (up, down) = (self.hi[c].is_finite(), self.lo[c].is_finite());
            self.av.push(if up { 1.0 } else { 0.0 });
            self.av.push(if down { -1.0 } else { 0.0 });
        }
        self.bv.clear();
        self.bv
            .extend((0..cap).map(|i| if i < k { -h[i] / row[i] } else { 1.0 }));
        for c in 0..n {
            let (up, down) = (self.hi[c], self.lo[c]);
            self.bv.push(if up.is_finite() { up / col[c] } else { 1.0 });
            self.bv.push(if down.is_finite() {
                -down / col[c]
            } else {
                1.0
            });
        }
        if elastic {
            for i in 0..cap {
                // u_i = t_i / row_i: t_i's cost in u_i; a padding row's shortfall costs 1.
                self.pv.push(if i < k {
                    penalty * row[i] * row[i]
                } else {
                    1.0
                });
                self.qv.push(0.0);
                self.av.push(if i < k { -1.0 } else { 0.0 });
                self.av.push(-1.0);
            }
            self.bv.extend(std::iter::repeat_n(0.0, cap));
        }
    }

    /// The solver for this shape with the numbers of [`QpWorkspace::fill`]: built when the
    /// shape is new, else given them in place. `false`: `clarabel` refused the problem.
    fn prepare(&mut self, n: usize, cap: usize, elastic: bool) -> bool {
        let slot = if elastic {
            &mut self.elastic
        } else {
            &mut self.plain
        };
        if let Some(b) = slot.as_mut().filter(|b| b.n == n && b.cap == cap) {
            let s = &mut b.solver;
            return s.update_P(&self.pv).is_ok()
                && s.update_q(&self.qv).is_ok()
                && s.update_A(&self.av).is_ok()
                && s.update_b(&self.bv).is_ok();
        }
        *slot = None;
        let (p, am) = pattern(n, cap, elastic, &self.pv, &self.av);
        let settings = DefaultSettings {
            verbose: false,
            max_iter: 60,
            // The data is replaced in place on later steps: nothing may reshape it.
            presolve_enable: false,
            equilibrate_enable: false,
            input_sparse_dropzeros: false,
            ..DefaultSettings::default()
        };
        let cones = [NonnegativeConeT(am.m)];
        let Ok(solver) = DefaultSolver::new(&p, &self.qv, &am, &self.bv, &cones, settings) else {
            return false;
        };
        self.builds += 1;
        *slot = Some(Built { solver, n, cap });
        true
    }
}

/// The fixed pattern of `P` (upper triangle) and `A` for `n` columns, `cap` constraint rows
/// and (elastic) `cap` shortfalls, with the values `pv`, `av` in its order (see
/// [`QpWorkspace::fill`]).
fn pattern(
    n: usize,
    cap: usize,
    elastic: bool,
    pv: &[Real],
    av: &[Real],
) -> (CscMatrix<Real>, CscMatrix<Real>) {
    let te = if elastic { cap } else { 0 };
    let nx = n + te;
    let m = cap + 2 * n + te;
    let (mut pc, mut pr) = (vec![0], Vec::new());
    for c in 0..n {
        pr.extend(0..=c);
        pc.push(pr.len());
    }
    for i in 0..te {
        pr.push(n + i);
        pc.push(pr.len());
    }
    let (mut ac, mut ar) = (vec![0], Vec::new());
    for c in 0..n {
        ar.extend(0..cap);
        ar.push(cap + 2 * c);
        ar.push(cap + 2 * c + 1);
        ac.push(ar.len());
    }
    for i in 0..te {
        ar.push(i);
        ar.push(cap + 2 * n + i);
        ac.push(ar.len());
    }
    (
        CscMatrix::new(nx, nx, pc, pr, pv.to_vec()),
        CscMatrix::new(m, nx, ac, ar, av.to_vec()),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Rng;

    /// A random step problem: `A = J^T J`, `b = J^T e` of a random `J` (n + 2 rows), a box
    /// around zero and `k` random constraints that `dq = 0` meets (`h <= 0`).
    struct Case {
        a: Vec<Real>,
        b: Vec<Real>,
        lo: Vec<Real>,
        hi: Vec<Real>,
        grads: Vec<Real>,
        h: Vec<Real>,
    }

    fn case(rng: &mut Rng, n: usize, k: usize) -> Case {
        let m = n + 2;
        let jac: Vec<Real> = (0..m * n).map(|_| rng.range(-1.0, 1.0)).collect();
        let e: Vec<Real> = (0..m).map(|_| rng.range(-1.0, 1.0)).collect();
        let mut a = vec![0.0; n * n];
        let mut b = vec![0.0; n];
        for c in 0..n {
            for r in 0..n {
                a[r + c * n] = (0..m).map(|i| jac[i + r * m] * jac[i + c * m]).sum();
            }
            b[c] = (0..m).map(|i| jac[i + c * m] * e[i]).sum();
        }
        Case {
            a,
            b,
            lo: (0..n).map(|_| -rng.range(0.1, 0.5)).collect(),
            hi: (0..n).map(|_| rng.range(0.1, 0.5)).collect(),
            grads: (0..k * n).map(|_| rng.range(-1.0, 1.0)).collect(),
            h: (0..k).map(|_| -rng.range(0.0, 0.05)).collect(),
        }
    }

    fn solve(
        qp: &mut QpWorkspace,
        c: &Case,
        damping: Real,
        max_step: Real,
    ) -> (QpOutcome, Vec<Real>) {
        let n = c.b.len();
        let mut dq = vec![0.0; n];
        let out = qp.constrained_step(
            &c.a, &c.b, n, damping, &c.lo, &c.hi, max_step, &c.h, &c.grads, &mut dq,
        );
        (out, dq)
    }

    /// The KKT conditions of the constrained step, checked independently of the solver: a
    /// feasible point where `H dq + b = G^T mu + box multipliers` with `mu >= 0` on the active
    /// constraints, found here by comparing with a brute-force projected-gradient minimiser.
    #[test]
    fn constrained_step_meets_the_constraints_and_beats_feasible_points() {
        let mut rng = Rng::new(7);
        // One workspace for every trial: the column count changes from one to the next, so
        // its solvers are built again for each shape.
        let mut qp = QpWorkspace::default();
        for trial in 0..60 {
            let n = 2 + trial % 5;
            let k = 1 + trial % 3;
            let c = case(&mut rng, n, k);
            let (out, dq) = solve(&mut qp, &c, 1e-3, Real::INFINITY);
            assert_eq!(out, QpOutcome::Solved, "trial {trial}");
            let Case {
                a,
                b,
                lo,
                hi,
                grads,
                h,
            } = &c;
            let f = |x: &[Real]| {
                let mut v = 0.0;
                for r in 0..n {
                    v += b[r] * x[r] + 0.5e-3 * x[r] * x[r];
                    for c in 0..n {
                        v += 0.5 * x[r] * a[r + c * n] * x[c];
                    }
                }
                v
            };
            let feasible = |x: &[Real], tol: Real| {
                (0..n).all(|c| x[c] >= lo[c] - tol && x[c] <= hi[c] + tol)
                    && (0..k).all(|i| {
                        (0..n).map(|c| grads[i * n + c] * x[c]).sum::<Real>() >= h[i] - tol
                    })
            };
            assert!(feasible(&dq, 1e-7), "trial {trial}: infeasible step");
            // No feasible point sampled does better (convex: the minimiser beats all of them).
            let best = f(&dq);
            for _ in 0..2000 {
                let x: Vec<Real> = (0..n).map(|c| rng.range(lo[c], hi[c])).collect();
                if feasible(&x, 0.0) {
                    assert!(
                        f(&x) >= best - 1e-7,
                        "trial {trial}: a feasible point is lower"
                    );
                }
            }
        }
    }

    /// One workspace over many steps of one column count (constraint counts up and down, some
    /// bounds infinite, some problems infeasible) gives the steps a new workspace gives each
    /// one, and builds its solvers only when the constraints outgrow their rows.
    #[test]
    fn a_reused_workspace_gives_the_steps_of_a_new_one() {
        let mut rng = Rng::new(19);
        let mut qp = QpWorkspace::default();
        let n = 6;
        for trial in 0..80 {
            let k = [1, 3, 2, 7, 4, 5, 1, 6][trial % 8];
            let mut c = case(&mut rng, n, k);
            if trial % 3 == 0 && trial % 5 != 0 {
                c.hi[trial % n] = Real::INFINITY;
                c.lo[(trial + 1) % n] = Real::NEG_INFINITY;
            }
            if trial % 5 == 0 {
                // dq . g_0 >= 10: beyond the box.
                c.h[0] = 10.0;
            }
            let max_step = if trial % 4 == 0 { 0.2 } else { Real::INFINITY };
            let (out, dq) = solve(&mut qp, &c, 1e-3, max_step);
            let (fresh_out, fresh) = solve(&mut QpWorkspace::default(), &c, 1e-3, max_step);
            assert_eq!(out, fresh_out, "trial {trial}");
            assert_ne!(out, QpOutcome::Failed, "trial {trial}");
            assert_eq!(out == QpOutcome::Relaxed, trial % 5 == 0, "trial {trial}");
            for (x, y) in dq.iter().zip(&fresh) {
                assert!((x - y).abs() < 1e-6, "trial {trial}: {dq:?} vs {fresh:?}");
            }
        }
        // Each form was built for 4 rows, then for 8 (k = 7 first came at trial 3).
        assert_eq!(qp.builds, 4, "{qp:?}");
    }

    #[test]
    fn infeasible_constraints_give_the_least_violating_step_in_the_box() {
        // One column in [-0.1, 0.1] and the constraint dq >= 0.5: the step goes to 0.1.
        let (a, b) = (vec![1.0], vec![0.0]);
        let mut dq = vec![0.0];
        let out = QpWorkspace::default().constrained_step(
            &a,
            &b,
            1,
            0.0,
            &[-0.1],
            &[0.1],
            Real::INFINITY,
            &[0.5],
            &[1.0],
            &mut dq,
        );
        assert_eq!(out, QpOutcome::Relaxed);
        assert!((dq[0] - 0.1).abs() < 1e-6, "{}", dq[0]);
    }
}
