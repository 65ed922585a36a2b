//! The one iterate loop of the differential solvers, Levenberg-Marquardt among them.
//!
//! [`run`] is written once and monomorphised over a [`Backend`]: the generic model backend of
//! [`Differential`](super::Differential) (goals and tasks on any [`Model`](crate::model::Model),
//! limits as a box of the step, priority levels; the pose prior as normal-equation blocks of the
//! same step) and the serial-chain backend of [`ArmIk`](super::arm::ArmIk) (fixed-size arrays).
//! Per iteration: the convergence and time tests, the damping of the rule, the backend's step,
//! one trial (or a backtracking line search), acceptance, best-pose keeping, the damping
//! schedule, and the stall test with the backend's escape. What the loop is and when it stops is here; what a step,
//! a trial and a stall mean for one kind of problem is the backend's.

use super::Status;
use crate::math::Real;
use std::time::Instant;

/// How the damping of a step is chosen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Damping {
    /// No damping (JT, pinv, SDLS, Gauss-Newton, gradient descent).
    None,
    /// A fixed damping `l` (the step gets `l`, not `l^2`).
    Fixed(Real),
    /// `clamp(gain |e|, min, max)^2`, `|e| = sqrt(2 cost)`.
    Adaptive {
        /// Gain.
        gain: Real,
        /// Smallest `l`.
        min: Real,
        /// Largest `l`.
        max: Real,
    },
    /// Marquardt's schedule: starts at `lambda0`, divided by 10 after an accepted step (not
    /// below 1e-9), multiplied by 10 after a rejected one (not above 1e9).
    Marquardt {
        /// The starting damping.
        lambda0: Real,
    },
    /// Sugihara (2011): `scale cost + lambda_bar`.
    Sugihara {
        /// The constant part.
        lambda_bar: Real,
        /// The factor of the cost.
        scale: Real,
    },
}

/// When a trial is taken.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Accept {
    /// Every step (JT, pinv, DLS, SDLS; Sugihara's LM).
    Always,
    /// Only a step that lowers the cost; a rejected one raises the damping (Levenberg-Marquardt).
    Lower,
    /// The step halved until it lowers the cost, given up below 1e-6 of it (Gauss-Newton,
    /// gradient descent).
    Backtrack,
}

/// Smallest and largest Marquardt damping.
const LAMBDA_MIN: Real = 1e-9;
const LAMBDA_MAX: Real = 1e9;
/// Rejections in a row after which the cost counts as settled (the damping went up 10^4).
const SETTLED_AFTER: usize = 4;

/// The loop's options.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Settings {
    pub(crate) damping: Damping,
    pub(crate) accept: Accept,
    pub(crate) max_iterations: usize,
    /// Stop with [`Status::TimedOut`] at this instant.
    pub(crate) deadline: Option<Instant>,
    /// Iterations between two readings of the clock (1: every iteration).
    pub(crate) clock_every: usize,
    /// Converged once the backend says so *and* the last step lowered the cost by at most this
    /// fraction of it (a rejected step counts as settled after four in a row; with
    /// [`Accept::Always`] or [`Accept::Backtrack`] at once). `INFINITY`: as soon as the backend
    /// says so.
    pub(crate) task_tolerance: Real,
    /// Failed steps and rejections in a row that make a stall.
    pub(crate) max_rejections: usize,
}

/// What one kind of problem provides to the loop. The backend holds the current point, its
/// linearisation and a trial point.
pub(crate) trait Backend {
    /// The step from the current point with this damping (the backend's box limits kept), held
    /// for [`Backend::trial`]; false when it could not be computed (counted as a rejection).
    fn step(&mut self, damping: Real) -> bool;
    /// The cost at the current point plus `scale` times the step (the trial point).
    fn trial(&mut self, scale: Real) -> Real;
    /// The trial point, of cost `cost`, becomes the current one (and is linearised there).
    fn accept(&mut self, cost: Real);
    /// Keeps the current point, of cost `cost`, if it is the best so far (called after each
    /// accepted step; the backend keeps the start).
    fn keep_best(&mut self, cost: Real);
    /// Back to the current point after a rejected trial.
    fn reject(&mut self);
    /// Whether the current point meets the goals.
    fn converged(&self) -> bool;
    /// Whether the solve has stalled after this iteration (`judged`: the step was taken, or
    /// rejections do not count as progress lost under this acceptance rule).
    fn stalled(&mut self, judged: bool, iterations: usize) -> bool;
    /// Tries to go on after a stall short of the goals; the new current point's cost if it did.
    fn escape(&mut self) -> Option<Real> {
        None
    }
}

/// How [`run`] ended: `None` for the iteration limit.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Outcome {
    pub(crate) status: Option<Status>,
    pub(crate) iterations: usize,
}

fn start_lambda(d: Damping) -> Real {
    match d {
        Damping::Marquardt { lambda0 } => lambda0,
        _ => 0.0,
    }
}

/// The loop, from a current point of cost `cost` (see the [module docs](self)).
#[inline]
pub(crate) fn run<B: Backend>(b: &mut B, s: &Settings, mut cost: Real) -> Outcome {
    let mut lambda = start_lambda(s.damping);
    let mut iterations = 0;
    let mut rejections = 0;
    // Relative cost decrease of the last step; none yet.
    let mut last_decrease = Real::INFINITY;
    let status = loop {
        if b.converged() && last_decrease <= s.task_tolerance {
            break Some(Status::Converged);
        }
        if iterations >= s.max_iterations {
            break None;
        }
        if let Some(d) = s.deadline
            && iterations.is_multiple_of(s.clock_every)
            && Instant::now() >= d
        {
            break Some(Status::TimedOut);
        }
        iterations += 1;
        let damping = match s.damping {
            Damping::None => 0.0,
            Damping::Fixed(l) => l,
            Damping::Adaptive { gain, min, max } => {
                (gain * (2.0 * cost).sqrt()).clamp(min, max).powi(2)
            }
            Damping::Marquardt { .. } => lambda,
            Damping::Sugihara { lambda_bar, scale } => scale * cost + lambda_bar,
        };
        let accepted = if b.step(damping) {
            let mut scale = 1.0;
            let new_cost = loop {
                let c = b.trial(scale);
                if s.accept != Accept::Backtrack || c < cost || scale < 1e-6 {
                    break c;
                }
                scale *= 0.5;
            };
            // A NaN cost is never taken.
            if s.accept == Accept::Always && !new_cost.is_nan() || new_cost < cost {
                b.accept(new_cost);
                b.keep_best(new_cost);
                last_decrease = (cost - new_cost) / cost.max(Real::MIN_POSITIVE);
                cost = new_cost;
                true
            } else {
                b.reject();
                false
            }
        } else {
            false
        };
        if accepted {
            rejections = 0;
            lambda = (lambda / 10.0).max(LAMBDA_MIN);
        } else {
            rejections += 1;
            lambda = (lambda * 10.0).min(LAMBDA_MAX);
            if s.accept != Accept::Lower || rejections >= SETTLED_AFTER {
                last_decrease = 0.0;
            }
        }
        // A rejected Levenberg-Marquardt step is not progress lost: stalls are judged on taken
        // steps only, but a run of rejections is a stall too.
        let judged = accepted || s.accept != Accept::Lower;
        let stalled = rejections >= s.max_rejections || b.stalled(judged, iterations);
        if stalled && !b.converged() {
            match b.escape() {
                Some(c) => {
                    cost = c;
                    lambda = start_lambda(s.damping);
                    rejections = 0;
                    last_decrease = Real::INFINITY;
                }
                None => break Some(Status::Stalled),
            }
        }
    };
    Outcome { status, iterations }
}
