//! The pose-prior policy, "the prior first, then the goals" ([`PriorThenGoals`]): the prior's
//! solve on the engine of [`crate::solver`], then the goals alone when one is still missed.

use super::{BoundFeatures, PriorError, PriorSolver, PriorTask};
use crate::kinematics::Workspace;
use crate::math::Real;
use crate::model::{Model, ModelError};
use crate::solver::{Differential, Problem, SolveError, SolveReport, Solver, Status, StepRule};

/// The pose-prior policy, "the prior first, then the goals": a solve with the prior (goals and
/// prior together) for [`PriorThenGoals::PRIOR_SHARE`] of the problem's iterations; when a goal
/// is still missed (the prior's pull keeps it beyond tolerance, as for a target far from every
/// trained pose), a solve without the prior from that pose for the iterations left, on the same
/// step rule. The report counts both; the time budget, when the problem has one, is shared the
/// same way (the second solve gets what the first left).
///
/// The first solve is [`PriorSolver`] (the engine's Levenberg-Marquardt with the prior's
/// normal-equation blocks) when the rule is Levenberg-Marquardt and every goal has priority 0,
/// else [`Differential`] with the prior as an extra task. Each solve copies the problem once (to set the iterations of each part).
pub struct PriorThenGoals {
    with_prior: Box<dyn Solver>,
    finish: Differential,
    part: Option<Problem>,
}

impl std::fmt::Debug for PriorThenGoals {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PriorThenGoals")
            .field("finish", &self.finish)
            .finish_non_exhaustive()
    }
}

impl PriorThenGoals {
    /// Share of the iterations the solve with the prior gets (numerator, denominator): 3/4.
    pub const PRIOR_SHARE: (usize, usize) = (3, 4);

    /// The step rule used when none is asked for: Levenberg-Marquardt from damping 1e-6.
    pub const DEFAULT_RULE: StepRule = StepRule::LevenbergMarquardt { lambda0: 1e-6 };

    /// Lets `problem` move every joint the prior's features cover, beyond the goals' chains
    /// ([`Problem::move_joints`]): call before [`PriorThenGoals::new`]. Features or a problem
    /// of another model are refused ([`ModelError::OutOfRange`]; nothing changes).
    pub fn cover(
        model: &Model,
        problem: &mut Problem,
        features: &BoundFeatures,
    ) -> Result<(), ModelError> {
        let joints: Vec<_> = features.joints().collect();
        problem.move_joints(model, &joints)
    }

    /// The policy for `problem` (already [covered](PriorThenGoals::cover)): `task` is anchored to
    /// the problem's base here, and both solves use `rule`.
    /// A problem whose base is not `model`'s is refused ([`PriorError::Model`]).
    pub fn new(
        model: &Model,
        problem: &Problem,
        task: PriorTask,
        rule: StepRule,
    ) -> Result<Self, PriorError> {
        let task = task.anchored(model, problem)?;
        let one_level = problem.goals().iter().all(|g| g.priority == 0);
        let with_prior: Box<dyn Solver> = match rule {
            StepRule::LevenbergMarquardt { lambda0 } if one_level => {
                let mut s = PriorSolver::new(task);
                s.lambda0 = lambda0;
                Box::new(s)
            }
            _ => {
                let mut s = Differential::new(rule);
                s.tasks.push(Box::new(task));
                Box::new(s)
            }
        };
        Ok(PriorThenGoals {
            with_prior,
            finish: Differential::new(rule),
            part: None,
        })
    }
}

impl Solver for PriorThenGoals {
    fn solve(
        &mut self,
        model: &Model,
        problem: &Problem,
        ws: &mut Workspace,
        q: &mut [Real],
    ) -> Result<SolveReport, SolveError> {
        let k = problem.options.max_iterations;
        let (num, den) = Self::PRIOR_SHARE;
        let part = match &mut self.part {
            Some(p) => {
                p.clone_from(problem);
                p
            }
            None => self.part.insert(problem.clone()),
        };
        part.options.max_iterations = (k * num / den).max(1);
        let r1 = self.with_prior.solve(model, part, ws, q)?;
        if r1.status == Status::Converged || r1.iterations >= k {
            return Ok(r1);
        }
        part.options.max_iterations = k - r1.iterations;
        if let Some(b) = problem.options.time_budget {
            part.options.time_budget = Some(b.saturating_sub(r1.time));
        }
        let r2 = self.finish.solve(model, part, ws, q)?;
        Ok(SolveReport {
            iterations: r1.iterations + r2.iterations,
            time: r1.time + r2.time,
            ..r2
        })
    }
}
