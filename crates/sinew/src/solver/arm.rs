//! The fast path for robot arms: 6-D pose IK on a serial chain of one-DOF joints.
//!
//! [`ArmIk`] precomputes the chain once as a [`SerialChain`] (the library's forward kinematics
//! for such chains: fixed joints folded into the placements, each joint turned about its own z
//! axis), then solves with Levenberg-Marquardt on the one [engine](super::lm) through a
//! serial-chain backend on fixed-size arrays: per iteration one forward pass gives the pose and
//! the Jacobian, the damped normal equations are solved in their 6 x 6 dual form by a
//! fixed-size Cholesky solve (an n x n one for chains of fewer than six joints), and the joint
//! limits are kept by the same exact active-set box step as the model backend's
//! ([`active_set`]). No heap allocation per solve. The solve from the given seed is tried
//! first (so a moving target is tracked continuously); when it stalls, it restarts from random
//! configurations within the limits until the time budget runs out, as TRAC-IK does.

use super::boxstep::active_set;
use super::lm::{self, Accept, Backend, Damping, Settings};
use super::{Problem, SolveError, SolveReport, Solver, Status};
use crate::kinematics::serial::{MAX_SERIAL_DOF, SerialChain, SerialChainError, SerialState};
use crate::kinematics::{KinematicsError, Workspace, fk_trusted};
use crate::linalg::{cholesky_solve, cholesky_solve_fixed};
use crate::math::{Iso3, Mat3, Real, Rng, So3Log, Vec3};
use crate::model::{Chain, Model};
use crate::task::goal::Target;
use std::time::{Duration, Instant};

mod seed;
pub use seed::AnalyticSeed;

/// Most joints an [`ArmIk`] chain may have.
pub const MAX_ARM_DOF: usize = MAX_SERIAL_DOF;

/// Iterations between two readings of the clock.
const CLOCK_EVERY: usize = 4;

/// Failed steps and rejections in a row that end an attempt.
const MAX_REJECTIONS: usize = 7;

/// Options of the arm solver, with defaults.
#[derive(Clone, Debug, PartialEq)]
pub struct ArmOptions {
    /// Success when the tip is within this distance of the target [m]. Default 1e-5.
    pub position_tolerance: Real,
    /// ... and within this rotation angle [rad]. Default 1e-4.
    pub orientation_tolerance: Real,
    /// Total time budget, restarts included. Default 5 ms.
    pub time_budget: Duration,
    /// Iterations of one attempt before it is judged stuck and a restart is drawn. Default 40.
    pub iterations_per_attempt: usize,
    /// Most attempts (the first from the seed, then random restarts). Default unlimited
    /// (the time budget decides).
    pub max_attempts: usize,
    /// Seed of the restart generator (restarts are reproducible). Default 1.
    pub seed: u64,
    /// Weight of the orientation residual relative to the position residual [m/rad].
    /// Default 1 (one radian counts like one metre).
    pub orientation_weight: Real,
    /// The damping rule. Default Sugihara with `lambda_bar` 1e-6 and `scale` 0.1.
    pub damping: ArmDamping,
    /// An attempt that does not halve its cost within this many iterations is abandoned for a
    /// restart. Default 4.
    pub progress_window: usize,
    /// Start from the closed-form solution nearest the seed within the limits where the chain
    /// has one ([`ArmIk::solve_seeded`]). Default true.
    pub analytic_seed: bool,
}

/// How the Levenberg-Marquardt damping is chosen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ArmDamping {
    /// After Sugihara (2011): `lambda = scale E + lambda_bar` with `E = 0.5 |e|^2`, every step
    /// taken (Sugihara's rule is `scale` 1; a smaller one takes longer steps far from the
    /// target, and near it the damping is `lambda_bar` either way).
    Sugihara {
        /// The constant part [m^2].
        lambda_bar: Real,
        /// The factor of `E`.
        scale: Real,
    },
    /// Marquardt: a step is taken only when it lowers the cost; `lambda` shrinks by 10 after an
    /// accepted step and grows by 10 after a rejected one.
    Marquardt,
}

impl Default for ArmOptions {
    fn default() -> Self {
        ArmOptions {
            position_tolerance: 1e-5,
            orientation_tolerance: 1e-4,
            time_budget: Duration::from_millis(5),
            iterations_per_attempt: 40,
            max_attempts: usize::MAX,
            seed: 1,
            orientation_weight: 1.0,
            damping: ArmDamping::Sugihara {
                lambda_bar: 1e-6,
                scale: 0.1,
            },
            progress_window: 4,
            analytic_seed: true,
        }
    }
}

/// Result of one arm solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArmReport {
    /// Converged, or the reason it stopped.
    pub status: Status,
    /// Total iterations over all attempts.
    pub iterations: usize,
    /// Attempts made (1 = the seed alone).
    pub attempts: usize,
    /// Final position error [m].
    pub position_error: Real,
    /// Final orientation error [rad].
    pub orientation_error: Real,
    /// Wall time.
    pub time: Duration,
}

/// Pose IK on a serial chain (see the [module docs](self)).
#[derive(Clone, Debug)]
pub struct ArmIk {
    chain: SerialChain,
    /// Options.
    pub options: ArmOptions,
    rng: Rng,
    q: [Real; MAX_ARM_DOF],
    best: [Real; MAX_ARM_DOF],
    trial: [Real; MAX_ARM_DOF],
    analytic: AnalyticSeed,
}

/// The residual of a state against the target, and the inverse left Jacobian of its rotation
/// error.
#[derive(Clone, Copy, Debug, Default)]
struct Res {
    ep: Vec3,
    eo: Vec3,
    pn: Real,
    on: Real,
    cost: Real,
    jl: Mat3,
}

impl ArmIk {
    /// Precomputes the chain (a [`SerialChain`]). It must run down from its base (no
    /// [`Direction::Up`](crate::model::Direction::Up) joints) and have only revolute and
    /// prismatic moving joints, at most [`MAX_ARM_DOF`] of them.
    pub fn new(model: &Model, chain: &Chain) -> Result<ArmIk, SolveError> {
        let chain = SerialChain::new(model, chain).map_err(ArmIk::unsupported)?;
        Ok(ArmIk {
            chain,
            options: ArmOptions::default(),
            rng: Rng::new(1),
            q: [0.0; MAX_ARM_DOF],
            best: [0.0; MAX_ARM_DOF],
            trial: [0.0; MAX_ARM_DOF],
            analytic: AnalyticSeed::default(),
        })
    }

    /// The error for a chain the arm solver cannot take.
    fn unsupported(e: SerialChainError) -> SolveError {
        super::Unsupported::ArmChain(e).into()
    }

    /// The precomputed chain.
    pub fn chain(&self) -> &SerialChain {
        &self.chain
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.chain.dof()
    }

    /// Lower and upper limit of chain joint `i` ([`KinematicsError::ChainJoint`] past the
    /// chain's joints).
    pub fn limits(&self, i: usize) -> Result<(Real, Real), KinematicsError> {
        self.chain.limits(i)
    }

    /// Refuses chain coordinates of other than [`dof`](Self::dof) values.
    pub(super) fn check_x(&self, x: &[Real]) -> Result<(), KinematicsError> {
        if x.len() == self.dof() {
            Ok(())
        } else {
            Err(KinematicsError::ChainCoordinates {
                expected: self.dof(),
                found: x.len(),
            })
        }
    }

    /// The mid-point of the limits (0 for an unlimited joint), into `out` (length
    /// [`dof`](Self::dof); another length is refused and nothing is written).
    pub fn mid_configuration(&self, out: &mut [Real]) -> Result<(), KinematicsError> {
        self.check_x(out)?;
        for (k, o) in out.iter_mut().enumerate().take(self.dof()) {
            let (lo, hi) = self.chain.limits_at(k);
            *o = if lo.is_finite() && hi.is_finite() {
                0.5 * (lo + hi)
            } else {
                0.0
            };
        }
        Ok(())
    }

    /// Pose of the tip in the chain's base frame for the chain configuration `q` (length
    /// [`dof`](Self::dof); [`KinematicsError::ChainCoordinates`] otherwise).
    pub fn forward(&self, q: &[Real]) -> Result<Iso3, KinematicsError> {
        self.chain.tip_pose(q)
    }

    /// Residual of the current state against the target.
    #[inline]
    fn residual(st: &SerialState, t_p: &Vec3, t_r: &Mat3, wo: Real) -> Res {
        let ep = st.tip_position - t_p;
        let log = So3Log::of_matrix(&(st.tip_rotation * t_r.transpose()));
        let eo = log.phi * wo;
        Res {
            cost: ep.norm_squared() + eo.norm_squared(),
            ep,
            eo,
            pn: ep.norm(),
            on: log.angle,
            jl: log.left_jacobian_inv(),
        }
    }

    /// The task Jacobian's columns (position rows, then the orientation rows through the
    /// inverse left Jacobian and the weight) and the residual vector of the state.
    #[inline]
    fn linearize(
        chain: &SerialChain,
        st: &SerialState,
        res: &Res,
        wo: Real,
        jac: &mut [[Real; 6]],
    ) -> [Real; 6] {
        for (k, col) in jac.iter_mut().enumerate().take(chain.dof()) {
            let (lin, ang) = chain.column_at(st, k);
            let ang = res.jl * ang * wo;
            *col = [lin.x, lin.y, lin.z, ang.x, ang.y, ang.z];
        }
        [res.ep.x, res.ep.y, res.ep.z, res.eo.x, res.eo.y, res.eo.z]
    }

    /// The damped Gauss-Newton step `dq = -(J^T J + damp I)^-1 J^T e` over the free joints into
    /// their entries of `out`, the `locked` joints held at their increments `dq` (their columns
    /// left out, their motion's first-order effect taken into `e`); false when the system is not
    /// positive definite to working precision. With six joints or more it is solved in its dual
    /// form `dq = -J^T (J J^T + damp I)^-1 e` (the same step): a fixed 6 x 6 Cholesky solve.
    #[inline]
    fn free_step(
        n: usize,
        jac: &[[Real; 6]],
        e: &[Real; 6],
        damp: Real,
        locked: &[bool],
        dq: &[Real],
        out: &mut [Real],
    ) -> bool {
        let mut e = *e;
        for k in (0..n).filter(|&k| locked[k]) {
            for r in 0..6 {
                e[r] += jac[k][r] * dq[k];
            }
        }
        if n >= 6 {
            // J J^T + damp I over the free columns (whole rows: they vectorise).
            let mut a = [[0.0; 6]; 6];
            for k in (0..n).filter(|&k| !locked[k]) {
                let j = &jac[k];
                for r in 0..6 {
                    for c in 0..6 {
                        a[r][c] += j[r] * j[c];
                    }
                }
            }
            for (r, row) in a.iter_mut().enumerate() {
                row[r] += damp;
            }
            if !cholesky_solve_fixed(&mut a, &mut e) {
                return false;
            }
            for k in (0..n).filter(|&k| !locked[k]) {
                let j = &jac[k];
                out[k] = -(j[0] * e[0]
                    + j[1] * e[1]
                    + j[2] * e[2]
                    + j[3] * e[3]
                    + j[4] * e[4]
                    + j[5] * e[5]);
            }
            true
        } else {
            let dot = |x: &[Real; 6], y: &[Real; 6]| (0..6).map(|r| x[r] * y[r]).sum::<Real>();
            let mut a = [0.0; 25];
            let mut b = [0.0; 5];
            for c in 0..n {
                for r in c..n {
                    let v = if !locked[r] && !locked[c] {
                        dot(&jac[r], &jac[c])
                    } else {
                        0.0
                    };
                    a[r + c * n] = v;
                    a[c + r * n] = v;
                }
                a[c + c * n] += damp;
                b[c] = if locked[c] { 0.0 } else { -dot(&jac[c], &e) };
            }
            if !cholesky_solve(&mut a[..n * n], n, &mut b[..n]) {
                return false;
            }
            for k in (0..n).filter(|&k| !locked[k]) {
                out[k] = b[k];
            }
            true
        }
    }

    /// Solves for the tip pose `base_from_target` (in the chain's base frame), starting from the
    /// chain configuration `seed` (length [`dof`](Self::dof)); writes the best configuration found
    /// into `out`. Allocates nothing. A `seed` or `out` of other than `dof` values is refused
    /// ([`KinematicsError::ChainCoordinates`]; nothing is written).
    pub fn solve(
        &mut self,
        base_from_target: &Iso3,
        seed: &[Real],
        out: &mut [Real],
    ) -> Result<ArmReport, KinematicsError> {
        self.check_x(seed)?;
        self.check_x(out)?;
        Ok(self.solve_at(base_from_target, seed, out))
    }

    /// [`ArmIk::solve`] for a `seed` and `out` of `dof` values (the library's own callers).
    pub(crate) fn solve_at(
        &mut self,
        base_from_target: &Iso3,
        seed: &[Real],
        out: &mut [Real],
    ) -> ArmReport {
        let start = Instant::now();
        let n = self.dof();
        // Restarts are drawn afresh for each solve: the answer depends on its inputs only.
        self.rng = Rng::new(self.options.seed);
        let o = &self.options;
        let settings = Settings {
            damping: match o.damping {
                ArmDamping::Sugihara { lambda_bar, scale } => {
                    Damping::Sugihara { lambda_bar, scale }
                }
                ArmDamping::Marquardt => Damping::Marquardt { lambda0: 1e-3 },
            },
            accept: match o.damping {
                ArmDamping::Sugihara { .. } => Accept::Always,
                ArmDamping::Marquardt => Accept::Lower,
            },
            max_iterations: o.iterations_per_attempt,
            // A budget past what an instant can hold is no deadline.
            deadline: start.checked_add(o.time_budget),
            clock_every: CLOCK_EVERY,
            task_tolerance: Real::INFINITY,
            max_rejections: MAX_REJECTIONS,
        };
        let mut b = ArmBackend {
            chain: &self.chain,
            n,
            t_p: base_from_target.translation.vector,
            t_r: *base_from_target.rotation.to_rotation_matrix().matrix(),
            wo: o.orientation_weight,
            tol: (o.position_tolerance, o.orientation_tolerance),
            window: o.progress_window,
            q: &mut self.q,
            trial: &mut self.trial,
            best: &mut self.best,
            states: [SerialState::default(), SerialState::default()],
            cur: 0,
            res: Res::default(),
            res_trial: Res::default(),
            jac: [[0.0; 6]; MAX_ARM_DOF],
            dq: [0.0; MAX_ARM_DOF],
            best_cost: Real::INFINITY,
            best_errs: (Real::INFINITY, Real::INFINITY),
            window_cost: 0.0,
        };
        for k in 0..n {
            let (lo, hi) = b.chain.limits_at(k);
            let s = if seed[k].is_finite() { seed[k] } else { 0.0 };
            b.q[k] = s.clamp(lo, hi);
        }
        // The answer when no state is better than none (a NaN target): the seed, within limits.
        b.best[..n].copy_from_slice(&b.q[..n]);
        let (mut iterations, mut attempts) = (0, 0);
        let mut status = Status::MaxIterations;
        while attempts < o.max_attempts {
            attempts += 1;
            if attempts > 1 {
                for k in 0..n {
                    let (lower, upper) = b.chain.limits_at(k);
                    // Revolute joints repeat every turn: draw within one turn of the range.
                    let (lo, hi) = if b.chain.is_prismatic_at(k) {
                        (lower.max(-1e3), upper.min(1e3))
                    } else {
                        (
                            lower.max(-std::f64::consts::PI),
                            upper.min(std::f64::consts::PI),
                        )
                    };
                    b.q[k] = if lo < hi {
                        self.rng.range(lo, hi)
                    } else {
                        lower.max(-1e3).min(upper)
                    };
                }
            }
            let cost = b.begin();
            let r = lm::run(&mut b, &settings, cost);
            iterations += r.iterations;
            match r.status {
                Some(Status::Converged) => {
                    // This pose is the answer even if an earlier attempt had a lower combined
                    // cost outside tolerance.
                    b.best_errs = (b.res.pn, b.res.on);
                    b.best[..n].copy_from_slice(&b.q[..n]);
                    status = Status::Converged;
                    break;
                }
                Some(Status::TimedOut) => {
                    status = Status::TimedOut;
                    break;
                }
                _ => {}
            }
            if start.elapsed() >= o.time_budget {
                status = Status::TimedOut;
                break;
            }
        }
        out[..n].copy_from_slice(&b.best[..n]);
        ArmReport {
            status,
            iterations,
            attempts,
            position_error: b.best_errs.0,
            orientation_error: b.best_errs.1,
            time: start.elapsed(),
        }
    }
}

/// The serial-chain backend of the [engine](super::lm): one attempt of [`ArmIk::solve`] from the
/// configuration in `q`, the best configuration over the attempts kept in `best`.
struct ArmBackend<'a> {
    chain: &'a SerialChain,
    n: usize,
    t_p: Vec3,
    t_r: Mat3,
    wo: Real,
    tol: (Real, Real),
    window: usize,
    q: &'a mut [Real; MAX_ARM_DOF],
    trial: &'a mut [Real; MAX_ARM_DOF],
    best: &'a mut [Real; MAX_ARM_DOF],
    /// The current state and the trial's, swapped by index when a step is taken.
    states: [SerialState; 2],
    cur: usize,
    res: Res,
    res_trial: Res,
    jac: [[Real; 6]; MAX_ARM_DOF],
    dq: [Real; MAX_ARM_DOF],
    best_cost: Real,
    best_errs: (Real, Real),
    /// The cost at the start of the progress window.
    window_cost: Real,
}

impl ArmBackend<'_> {
    /// Starts an attempt from `q`; its cost `0.5 |e|^2`.
    fn begin(&mut self) -> Real {
        self.chain
            .forward_at(&self.q[..self.n], &mut self.states[self.cur]);
        self.res = ArmIk::residual(&self.states[self.cur], &self.t_p, &self.t_r, self.wo);
        self.window_cost = self.res.cost;
        self.keep_current();
        0.5 * self.res.cost
    }
    /// Keeps the current configuration if it is the best over the attempts.
    fn keep_current(&mut self) {
        if self.res.cost < self.best_cost {
            self.best_cost = self.res.cost;
            self.best_errs = (self.res.pn, self.res.on);
            self.best[..self.n].copy_from_slice(&self.q[..self.n]);
        }
    }
}

impl Backend for ArmBackend<'_> {
    #[inline]
    fn step(&mut self, damp: Real) -> bool {
        let n = self.n;
        let e = ArmIk::linearize(
            self.chain,
            &self.states[self.cur],
            &self.res,
            self.wo,
            &mut self.jac,
        );
        // The box of the joint limits around q.
        let (mut lo, mut hi) = ([0.0; MAX_ARM_DOF], [0.0; MAX_ARM_DOF]);
        for k in 0..n {
            let (l, h) = self.chain.limits_at(k);
            lo[k] = (l - self.q[k]).min(0.0);
            hi[k] = (h - self.q[k]).max(0.0);
        }
        let mut locked = [false; MAX_ARM_DOF];
        let (mut trial, mut grad) = ([0.0; MAX_ARM_DOF], [0.0; MAX_ARM_DOF]);
        let jac = &self.jac;
        active_set(
            n,
            &lo,
            &hi,
            &mut self.dq,
            &mut locked,
            &mut trial,
            &mut grad,
            Real::INFINITY,
            true,
            |locked, dq, out| ArmIk::free_step(n, jac, &e, damp, locked, dq, out),
            |dq, locked, grad| {
                // g = J^T (J dq + e) + damp dq on the fixed joints.
                let mut r = e;
                for k in 0..n {
                    for i in 0..6 {
                        r[i] += jac[k][i] * dq[k];
                    }
                }
                for k in (0..n).filter(|&k| locked[k]) {
                    grad[k] = damp * dq[k] + (0..6).map(|i| jac[k][i] * r[i]).sum::<Real>();
                }
            },
        )
    }

    #[inline]
    fn trial(&mut self, scale: Real) -> Real {
        let n = self.n;
        for k in 0..n {
            let (lo, hi) = self.chain.limits_at(k);
            self.trial[k] = (self.q[k] + scale * self.dq[k]).clamp(lo, hi);
        }
        let next = 1 - self.cur;
        self.chain
            .forward_at(&self.trial[..n], &mut self.states[next]);
        self.res_trial = ArmIk::residual(&self.states[next], &self.t_p, &self.t_r, self.wo);
        0.5 * self.res_trial.cost
    }

    #[inline]
    fn accept(&mut self, _cost: Real) {
        self.q[..self.n].copy_from_slice(&self.trial[..self.n]);
        std::mem::swap(&mut self.res, &mut self.res_trial);
        self.cur = 1 - self.cur;
    }

    #[inline]
    fn keep_best(&mut self, _cost: Real) {
        self.keep_current();
    }

    fn reject(&mut self) {}

    #[inline]
    fn converged(&self) -> bool {
        self.res.pn <= self.tol.0 && self.res.on <= self.tol.1
    }

    /// An attempt that has not halved its cost in the last few iterations is stuck (and
    /// restarts).
    #[inline]
    fn stalled(&mut self, _judged: bool, iterations: usize) -> bool {
        if self.window == 0 || !iterations.is_multiple_of(self.window) {
            return false;
        }
        let stuck = self.res.cost > 0.5 * self.window_cost && self.res.pn > 1e3 * self.tol.0;
        self.window_cost = self.res.cost;
        stuck
    }
}

/// The arm solver on the common interface: the problem must have one goal (a pose, position or
/// orientation target is not enough: pose only) on a chain it can take. The solver keeps its
/// [`ArmIk`] between calls and precomputes each call's chain into it again (a few hundred
/// nanoseconds), so a solve allocates nothing once the first has run.
#[derive(Clone, Debug, Default)]
pub struct ArmSolver {
    /// Options.
    pub options: ArmOptions,
    ik: Option<ArmIk>,
}

impl Solver for ArmSolver {
    fn solve(
        &mut self,
        model: &Model,
        problem: &Problem,
        ws: &mut Workspace,
        q: &mut [Real],
    ) -> Result<SolveReport, SolveError> {
        problem.validate_for("arm", model, ws, q)?;
        let [goal] = problem.goals() else {
            return Err(super::Unsupported::ArmGoalCount.into());
        };
        let Target::Pose(world_target) = goal.target else {
            return Err(super::Unsupported::ArmNeedsPose.into());
        };
        let chain = &problem.chains()[0];
        let ik = match &mut self.ik {
            Some(ik) => {
                ik.chain.rebuild(model, chain).map_err(ArmIk::unsupported)?;
                ik
            }
            None => self.ik.insert(ArmIk::new(model, chain)?),
        };
        ik.options = self.options.clone();
        ik.options.position_tolerance = problem.options.position_tolerance;
        ik.options.orientation_tolerance = problem.options.orientation_tolerance;
        if let Some(b) = problem.options.time_budget {
            ik.options.time_budget = b;
        }
        fk_trusted(model, q, ws);
        problem.start_errors_at(model, ws)?;
        let world_from_base = ws.frame_pose_at(model, chain.base);
        let target = world_from_base.inverse() * world_target;
        let n = ik.dof();
        let mut seed = [0.0; MAX_ARM_DOF];
        ik.chain.gather_at(q, &mut seed[..n]);
        let mut out = [0.0; MAX_ARM_DOF];
        let r = ik.solve_seeded_at(&target, &seed[..n], &mut out[..n]);
        ik.chain.scatter_at(&out[..n], q);
        fk_trusted(model, q, ws);
        let (status, pe, oe) = problem.classify_at(model, ws, r.status);
        Ok(SolveReport {
            status,
            iterations: r.iterations,
            position_error: pe,
            orientation_error: oe,
            time: r.time,
            escapes: 0,
        })
    }
}
