//! The one solve interface shared by every solver in sinew.
//!
//! A [`Problem`] holds the goals (position, orientation, full pose or aim, each with a weight,
//! on any joint or frame), the base frame that stays fixed (a joint base by its position, its own
//! rotation free, unless [`BaseHold::Pose`](crate::model::BaseHold::Pose) holds its whole frame), and the [`SolveOptions`]. It is
//! validated once, outside the per-frame loop; targets are then updated in place with
//! [`Problem::set_target`]. A [`Solver`] updates the configuration in place and returns a
//! [`SolveReport`]: `Err` only for misuse (NaN target, size mismatch); not converging is a
//! [`Status`], and `q` always holds the best pose found, finite and within limits.

pub mod analytic;
pub mod ccd;
pub mod closed_form;
pub mod fabrik;

use crate::kinematics::{Workspace, fk_trusted};
use crate::math::Real;
use crate::model::{JointKind, Model};
use std::time::Duration;

pub mod arm;
pub mod auto;
mod backend;
mod boxstep;
mod qpstep;
pub use auto::{Auto, AutoChoice};
pub mod differential;
mod lm;
mod step;
pub use differential::{Differential, Secondary};
pub use step::StepRule;
mod closures;
mod error;

mod problem;
pub use closures::ClosureTaskError;
pub use error::{SolveError, Unsupported};
pub use problem::Problem;

/// Options common to all solvers, with their defaults.
#[derive(Clone, Debug, PartialEq)]
pub struct SolveOptions {
    /// Converged when every goal's position error is below this [model units]. Default 1e-4.
    pub position_tolerance: Real,
    /// Converged when every goal's orientation (or aim) error is below this [rad]. Default 1e-4.
    pub orientation_tolerance: Real,
    /// Most iterations (one iteration: one pass / one step). Default 100.
    pub max_iterations: usize,
    /// Stop with [`Status::TimedOut`] after this long. Default: none.
    pub time_budget: Option<Duration>,
    /// Stalled when the error improves by less than this fraction over `stall_window`
    /// iterations. Default 1e-6.
    pub stall_ratio: Real,
    /// Iterations over which a stall is judged. Default 10.
    pub stall_window: usize,
}

impl Default for SolveOptions {
    fn default() -> Self {
        SolveOptions {
            position_tolerance: 1e-4,
            orientation_tolerance: 1e-4,
            max_iterations: 100,
            time_budget: None,
            stall_ratio: 1e-6,
            stall_window: 10,
        }
    }
}

/// How a solve ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Status {
    /// Every goal within tolerance.
    Converged,
    /// A target lies outside the chain's reach from its base; `q` holds the closest reach found.
    Unreachable,
    /// Stopped at the iteration limit.
    MaxIterations,
    /// The error stopped improving (a local minimum, or joint limits in the way).
    Stalled,
    /// Stopped by the time budget.
    TimedOut,
}

impl Status {
    /// The name used in JSON output: `converged`, `unreachable`, `max_iterations`, `stalled`,
    /// `timed_out`.
    pub fn as_str(&self) -> &'static str {
        match self {
            Status::Converged => "converged",
            Status::Unreachable => "unreachable",
            Status::MaxIterations => "max_iterations",
            Status::Stalled => "stalled",
            Status::TimedOut => "timed_out",
        }
    }
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// What a solve did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolveReport {
    /// How it ended.
    pub status: Status,
    /// Iterations run.
    pub iterations: usize,
    /// Largest position error over the goals [model units].
    pub position_error: Real,
    /// Largest orientation error over the goals [rad].
    pub orientation_error: Real,
    /// Wall time of the solve.
    pub time: Duration,
    /// Escapes from a stall (a perturbation of the stuck chain, joints at a stop moved back
    /// into their range) made during the solve; 0 for the solvers that make none.
    pub escapes: usize,
}

/// Tracks the best configuration seen during a solve and the stall test.
#[derive(Clone, Debug, Default)]
pub(crate) struct BestTracker {
    /// Best q so far.
    pub q: Vec<Real>,
    /// Its cost.
    pub cost: Real,
    history: Vec<Real>,
    count: usize,
}

impl BestTracker {
    /// Resets for a new solve (no allocation once sized).
    pub fn reset(&mut self, q: &[Real], cost: Real) {
        self.q.clear();
        self.q.extend_from_slice(q);
        self.cost = cost;
        self.history.clear();
        self.count = 0;
    }
    /// Makes room for a stall window of `window` iterations, so that [`BestTracker::stalled`]
    /// allocates nothing during a solve. Call after [`BestTracker::reset`].
    pub fn reserve_window(&mut self, window: usize) {
        self.history.reserve(window.saturating_add(1));
    }
    /// Relative fall of the best cost over the last `window` recorded iterations (by
    /// [`BestTracker::stalled`]), or `None` before there are that many.
    pub fn improvement(&self, window: usize) -> Option<Real> {
        let n = window + 1;
        if window == 0 || self.history.len() < n {
            return None;
        }
        let old = self.history[self.count];
        Some((old - self.cost) / old.max(Real::MIN_POSITIVE))
    }
    /// Forgets the stall history (keeps the best pose): the stall test starts over, as after an
    /// escape from a stall.
    pub fn clear_history(&mut self) {
        self.history.clear();
        self.count = 0;
    }
    /// Records an iterate; keeps it if it is the best.
    pub fn offer(&mut self, q: &[Real], cost: Real) {
        if cost < self.cost {
            self.cost = cost;
            self.q.copy_from_slice(q);
        }
    }
    /// Records the best cost after an iteration and says whether the solve has stalled:
    /// less than `ratio` relative improvement over the last `window` iterations.
    pub fn stalled(&mut self, window: usize, ratio: Real) -> bool {
        if window == 0 {
            return false;
        }
        // Ring buffer of the last window + 1 best costs (allocates only when the window grows).
        let n = window + 1;
        let old = if self.history.len() < n {
            self.history.push(self.cost);
            if self.history.len() < n {
                return false;
            }
            self.history[0]
        } else {
            self.history[self.count] = self.cost;
            self.count = (self.count + 1) % n;
            self.history[self.count]
        };
        old - self.cost <= ratio * old
    }
}

/// Escapes from a stall, shared by the iterative solvers: when the error stops falling short of
/// the goals (or falls by less than 1% over the stall window while a joint of a chain sits at a
/// stop), the solve goes on from the best pose with the chains of the goals not met bent by a
/// small random turn and the joints pinned at a stop moved back into their range. Allocates
/// nothing once sized for a model.
#[derive(Clone, Debug, Default)]
pub(crate) struct Escaper {
    /// Escapes made in this solve.
    pub count: usize,
    rng: crate::math::Rng,
    kick: Vec<bool>,
    v: Vec<Real>,
    q: Vec<Real>,
    dofs: Vec<usize>,
}

impl Escaper {
    /// Starts a solve on `model` (escape count 0, perturbations drawn from `seed`).
    pub fn begin(&mut self, model: &Model, seed: u64) {
        self.count = 0;
        self.rng = crate::math::Rng::new(seed);
        self.kick.clear();
        self.kick.resize(model.nv(), false);
        self.v.clear();
        self.v.resize(model.nv(), 0.0);
        self.q.clear();
        self.q.resize(model.nq(), 0.0);
        self.dofs.clear();
        self.dofs.reserve(model.nv());
    }

    /// True when some one-DOF joint the problem moves sits at a stop in `q` and the best cost
    /// fell by less than 1% over the stall window: a creep along a limit, not a convergence.
    pub fn pinned_and_slow(
        &self,
        model: &Model,
        problem: &Problem,
        q: &[Real],
        best: &BestTracker,
    ) -> bool {
        let window = problem.options.stall_window;
        if !best.improvement(window).is_some_and(|r| r < 1e-2) {
            return false;
        }
        problem.dofs().iter().any(|&v| {
            model
                .range_of_dof(q, v)
                .is_some_and(|(lo, hi, x)| at_stop(lo, hi, x) != 0.0)
        })
    }

    /// One escape: `q` becomes `best.q`, the DOFs of the goals not met there are perturbed (each
    /// by a uniform turn in `[-a, a]`, `a = 0.25 rad` times the escape's number; free-joint
    /// translations are left alone), the one-DOF joints pinned at a stop are moved back into
    /// their range by `2a` (at most half the range), and limits applied. `ws` holds the
    /// kinematics of the new `q` (the caller re-places an anchor).
    pub fn escape(
        &mut self,
        model: &Model,
        problem: &Problem,
        ws: &mut Workspace,
        q: &mut [Real],
        best: &BestTracker,
    ) {
        self.count += 1;
        q.copy_from_slice(&best.q);
        fk_trusted(model, q, ws);
        self.kick.iter_mut().for_each(|k| *k = false);
        let opts = &problem.options;
        for (i, c) in problem.chains().iter().enumerate() {
            let e = problem.goal_error_at(model, ws, i);
            if e.position <= opts.position_tolerance && e.orientation <= opts.orientation_tolerance
            {
                continue;
            }
            for cj in &c.joints {
                let j = model.joint_at(cj.joint);
                let skip = if matches!(j.kind, JointKind::Free) {
                    3
                } else {
                    0
                };
                for k in skip..j.kind.nv() {
                    self.kick[j.v_index + k] = true;
                }
            }
        }
        let a = 0.25 * self.count as Real;
        self.v.iter_mut().for_each(|x| *x = 0.0);
        self.dofs.clear();
        for &vi in problem.dofs() {
            if !self.kick[vi] {
                continue;
            }
            self.dofs.push(vi);
            self.v[vi] = match model.range_of_dof(q, vi) {
                Some((lo, hi, x)) => {
                    let side = at_stop(lo, hi, x);
                    if side != 0.0 {
                        side * (2.0 * a).min(0.5 * (hi - lo))
                    } else {
                        self.rng.range(-a, a)
                    }
                }
                None => self.rng.range(-a, a),
            };
        }
        model.integrate_at(q, &self.v, &mut self.q);
        model.clamp_to_limits_dofs(&mut self.q, &self.dofs);
        problem
            .limits
            .project_cones(model, q, &mut self.q, &self.dofs);
        q.copy_from_slice(&self.q);
        fk_trusted(model, q, ws);
    }
}

/// +1 when `x` sits at the lower stop of `[lo, hi]`, -1 at the upper one (the way back into the
/// range), 0 inside.
fn at_stop(lo: Real, hi: Real, x: Real) -> Real {
    let near = 1e-6 * (1.0 + (hi - lo));
    if x - lo <= near {
        1.0
    } else if hi - x <= near {
        -1.0
    } else {
        0.0
    }
}

/// The end of one iteration, shared by the iterative solvers: offers `q` to the best-pose
/// tracker and says why to stop, if at all (converged, stalled, or out of time).
pub(crate) fn iteration_end(
    best: &mut BestTracker,
    problem: &Problem,
    q: &[Real],
    (position_error, orientation_error, cost): (Real, Real, Real),
    start: std::time::Instant,
) -> Option<Status> {
    let opts = &problem.options;
    best.offer(q, cost);
    if problem.converged(position_error, orientation_error) {
        Some(Status::Converged)
    } else if best.stalled(opts.stall_window, opts.stall_ratio) {
        Some(Status::Stalled)
    } else if opts.time_budget.is_some_and(|b| start.elapsed() >= b) {
        Some(Status::TimedOut)
    } else {
        None
    }
}

/// Ends a solve the way every solver does: `q` becomes the best pose found, and the status is
/// classified by [`Problem::classify`].
#[allow(clippy::too_many_arguments)]
pub(crate) fn finish(
    model: &Model,
    problem: &Problem,
    ws: &mut Workspace,
    q: &mut [Real],
    best: &BestTracker,
    stop: Status,
    iterations: usize,
    start: std::time::Instant,
) -> SolveReport {
    q.copy_from_slice(&best.q);
    fk_trusted(model, q, ws);
    let (status, pe, oe) = problem.classify_at(model, ws, stop);
    SolveReport {
        status,
        iterations,
        position_error: pe,
        orientation_error: oe,
        time: start.elapsed(),
        escapes: 0,
    }
}

/// A solver on the common interface.
pub trait Solver {
    /// Solves `problem` starting from `q`, which holds the best pose found on return (finite,
    /// within limits). `Err` only for misuse.
    fn solve(
        &mut self,
        model: &Model,
        problem: &Problem,
        ws: &mut Workspace,
        q: &mut [Real],
    ) -> Result<SolveReport, SolveError>;
}
