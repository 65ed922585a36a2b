//! Solvers by name, and the policies around them, decided here once for every front end (the
//! command line, the viewer, the Python package):
//!
//! - the names: `auto`, `two-bone` (also `two_bone`), `ccd`, `fabrik`, `arm`, and the step rules
//!   of the differential solver ([`StepRule::from_name`]: `jt`, `pinv`, `dls`, `dls-adaptive`,
//!   `sdls`, `lm`, `gn`, `gd`);
//! - the iteration limit when none is given ([`Method::default_max_iterations`]: the first-order
//!   rules crawl, so they get 1000);
//! - `auto` is the library's [`Auto`] policy, and the method that ran is named after what it chose
//!   ([`Method::of_auto`]);
//! - the pose-prior policy ([`solve_with_prior`]): the prior first, then the goals
//!   ([`PriorThenGoals`]), on Levenberg-Marquardt for `auto` and on the rule asked for otherwise;
//!   a method that is not differential is refused. The prior's weight is given in m² per nat and
//!   converted to the model's units by its guessed length unit
//!   ([`guess_metres_per_unit`](crate::prior::eval::guess_metres_per_unit)), so one weight means
//!   the same on every skeleton.

use crate::kinematics::Workspace;
use crate::math::Real;
use crate::model::Model;
use crate::prior::PriorThenGoals;
use crate::prior::{PosePrior, PriorError, PriorTask};
use crate::solver::analytic::TwoBone;
use crate::solver::arm::ArmSolver;
use crate::solver::ccd::Ccd;
use crate::solver::fabrik::Fabrik;
use crate::solver::{
    Auto, AutoChoice, Differential, Problem, SolveError, SolveOptions, SolveReport, Solver,
    StepRule,
};

/// The names of the solvers that are not step rules.
const SOLVERS: [&str; 5] = ["auto", "two-bone", "ccd", "fabrik", "arm"];
/// The names of the step rules.
const RULES: [&str; 8] = StepRule::NAMES;

/// The default weight of a pose prior [m² per nat].
pub const DEFAULT_PRIOR_WEIGHT_M2: Real = 1e-6;

/// A solver chosen by name (see the [module docs](self)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Method {
    /// The library's choice ([`Auto`]).
    Auto,
    /// Analytic two-bone IK.
    TwoBone,
    /// Cyclic coordinate descent.
    Ccd,
    /// Forward and backward reaching.
    Fabrik,
    /// Levenberg-Marquardt for robot arms with restarts in a time budget.
    Arm,
    /// The differential solver with a step rule.
    Differential(StepRule),
}

/// A name or a combination the policies refuse.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MethodError {
    /// A name that is no method.
    #[error("unknown method '{name}'; expected one of {}", names().join(", "))]
    Unknown {
        /// The name given.
        name: String,
    },
    /// A pose prior with a method that is not differential.
    #[error("a pose prior needs a differential method (dls, lm, pinv, ...), not {0}")]
    PriorNeedsDifferential(&'static str),
    /// The prior does not fit the model, or a bad weight.
    #[error(transparent)]
    Prior(#[from] PriorError),
    /// The solve refused the problem.
    #[error(transparent)]
    Solve(#[from] SolveError),
}

/// Every method name, solvers first, then the step rules.
pub fn names() -> Vec<&'static str> {
    SOLVERS.iter().chain(RULES.iter()).copied().collect()
}

impl Method {
    /// The method of a name (see the [module docs](self)).
    pub fn from_name(name: &str) -> Result<Method, MethodError> {
        Ok(match name {
            "auto" => Method::Auto,
            "two-bone" | "two_bone" => Method::TwoBone,
            "ccd" => Method::Ccd,
            "fabrik" => Method::Fabrik,
            "arm" => Method::Arm,
            n => Method::Differential(StepRule::from_name(n).ok_or_else(|| {
                MethodError::Unknown {
                    name: n.to_string(),
                }
            })?),
        })
    }

    /// The method's name (a step rule's own name for [`Method::Differential`]).
    pub fn name(&self) -> &'static str {
        match self {
            Method::Auto => "auto",
            Method::TwoBone => "two-bone",
            Method::Ccd => "ccd",
            Method::Fabrik => "fabrik",
            Method::Arm => "arm",
            Method::Differential(r) => r.name(),
        }
    }

    /// The iteration limit used when none is given: 1000 for the first-order rules (Jacobian
    /// transpose, gradient descent), which crawl; the solver default otherwise (`auto` too).
    pub fn default_max_iterations(&self) -> usize {
        match self {
            Method::Differential(StepRule::Transpose | StepRule::GradientDescent { .. }) => 1000,
            _ => SolveOptions::default().max_iterations,
        }
    }

    /// A fresh solver with its defaults; `None` for `auto`, which [`solve_by`] runs as [`Auto`]
    /// to name what it chose.
    pub fn solver(&self) -> Option<Box<dyn Solver>> {
        Some(match self {
            Method::Auto => return None,
            Method::TwoBone => Box::new(TwoBone::new()),
            Method::Ccd => Box::new(Ccd::new()),
            Method::Fabrik => Box::new(Fabrik::new()),
            Method::Arm => Box::new(ArmSolver::default()),
            Method::Differential(r) => Box::new(Differential::new(*r)),
        })
    }

    /// The method [`Auto`] ran, and whether it pulled toward the rest pose.
    pub fn of_auto(choice: AutoChoice) -> (Method, bool) {
        let method = match choice {
            AutoChoice::TwoBone => Method::TwoBone,
            AutoChoice::Arm => Method::Arm,
            AutoChoice::Lm | AutoChoice::LmPosture => {
                Method::Differential(StepRule::from_name("lm").expect("lm is a step rule"))
            }
        };
        (method, choice.pulls_posture())
    }

    /// The step rule a pose prior runs on with this method: Levenberg-Marquardt
    /// ([`PriorThenGoals::DEFAULT_RULE`]) for `auto`, the method's own rule for a differential
    /// one; the others are refused.
    pub fn prior_rule(&self) -> Result<StepRule, MethodError> {
        match self {
            Method::Auto => Ok(PriorThenGoals::DEFAULT_RULE),
            Method::Differential(r) => Ok(*r),
            m => Err(MethodError::PriorNeedsDifferential(m.name())),
        }
    }
}

/// What a solve by name ran and returned.
#[derive(Clone, Debug)]
pub struct Ran {
    /// The method that ran (what `auto` chose).
    pub method: Method,
    /// True when `auto` pulled toward the rest pose.
    pub pulls_posture: bool,
    /// The solver's report.
    pub report: SolveReport,
}

/// Solvers kept between solves, for a front end that solves many problems in a row on one
/// thread (a Python `ik` loop, one worker of a batch): [`solve_by`]'s calls, but `auto` keeps
/// its solvers, so their precomputation (the arm's closed form, buffers) is made once per chain
/// instead of once per solve. Every solve starts afresh otherwise (the same answer as
/// [`solve_by`]: random restarts are drawn from the same seed each time).
#[derive(Debug, Default)]
pub struct SolverCache {
    auto: Option<Auto>,
}

impl SolverCache {
    /// An empty cache.
    pub fn new() -> Self {
        Self::default()
    }

    /// [`solve_by`] with the solvers kept in this cache.
    pub fn solve_by(
        &mut self,
        method: Method,
        model: &Model,
        problem: &Problem,
        ws: &mut Workspace,
        q: &mut [Real],
    ) -> Result<Ran, SolveError> {
        let Some(mut solver) = method.solver() else {
            let auto = self.auto.get_or_insert_with(Auto::new);
            let report = auto.solve(model, problem, ws, q)?;
            let (method, pulls_posture) =
                auto.used().map_or((Method::Auto, false), Method::of_auto);
            return Ok(Ran {
                method,
                pulls_posture,
                report,
            });
        };
        let report = solver.solve(model, problem, ws, q)?;
        Ok(Ran {
            method,
            pulls_posture: false,
            report,
        })
    }
}

/// Solves `problem` from `q` (updated in place) with `method`.
pub fn solve_by(
    method: Method,
    model: &Model,
    problem: &Problem,
    ws: &mut Workspace,
    q: &mut [Real],
) -> Result<Ran, SolveError> {
    SolverCache::new().solve_by(method, model, problem, ws, q)
}

/// The prior's weight in the model's units [model units² per nat] for `weight_m2` [m² per nat],
/// by the model's guessed length unit.
pub fn prior_weight_in_model_units(model: &Model, weight_m2: Real) -> Real {
    let mpu = crate::prior::eval::guess_metres_per_unit(model);
    weight_m2 / (mpu * mpu)
}

/// Solves `problem` from `q` with the pose prior first, then the goals (see the
/// [module docs](self)); the prior moves every joint it covers. `weight_m2` [m² per nat].
/// The method reported is the one whose rule ran (`lm` for `auto`).
pub fn solve_with_prior(
    method: Method,
    model: &Model,
    problem: &Problem,
    prior: &PosePrior,
    weight_m2: Real,
    ws: &mut Workspace,
    q: &mut [Real],
) -> Result<Ran, MethodError> {
    let rule = method.prior_rule()?;
    let task = PriorTask::new(prior, model, prior_weight_in_model_units(model, weight_m2))?;
    let mut problem = problem.clone();
    PriorThenGoals::cover(model, &mut problem, task.features()).map_err(PriorError::from)?;
    let mut solver = PriorThenGoals::new(model, &problem, task, rule)?;
    let report = solver.solve(model, &problem, ws, q)?;
    Ok(Ran {
        method: Method::Differential(rule),
        pulls_posture: false,
        report,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_name_round_trips() {
        for n in names() {
            let m = Method::from_name(n).unwrap();
            assert_eq!(m.name(), n);
        }
        assert_eq!(Method::from_name("two_bone"), Ok(Method::TwoBone));
        let e = Method::from_name("lmm").unwrap_err();
        assert!(e.to_string().contains("unknown method 'lmm'"), "{e}");
    }

    #[test]
    fn first_order_rules_get_more_iterations_and_priors_need_a_rule() {
        let jt = Method::from_name("jt").unwrap();
        assert_eq!(jt.default_max_iterations(), 1000);
        assert_eq!(
            Method::Auto.default_max_iterations(),
            SolveOptions::default().max_iterations
        );
        assert_eq!(Method::Auto.prior_rule(), Ok(PriorThenGoals::DEFAULT_RULE));
        assert_eq!(jt.prior_rule(), Ok(StepRule::Transpose));
        assert_eq!(
            Method::Ccd.prior_rule(),
            Err(MethodError::PriorNeedsDifferential("ccd"))
        );
    }
}
