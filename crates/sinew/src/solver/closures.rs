//! The closed loops of a model in a problem: the relative tasks of each [`Closure`].

use super::{Problem, SolveError};
use crate::model::Model;
use crate::task::{Closure, RelativeError};

impl Problem {
    /// Adds the relative tasks of every closure to the problem (after what it has), so that a
    /// solve keeps the model's loops closed; returns the index of each closure's first task.
    pub fn add_closures(
        &mut self,
        model: &Model,
        closures: &[Closure],
    ) -> Result<Vec<usize>, ClosureTaskError> {
        let problem = self;
        let mut first = Vec::with_capacity(closures.len());
        for c in closures {
            let tasks = c
                .tasks(model, problem.base())
                .map_err(|e| ClosureTaskError::Relative(c.name.clone(), e))?;
            let mut index = None;
            for t in tasks {
                let i = problem
                    .add_task(model, t)
                    .map_err(|e| ClosureTaskError::Problem(c.name.clone(), Box::new(e)))?;
                index.get_or_insert(i);
            }
            first.push(index.unwrap_or(problem.tasks().len()));
        }
        Ok(first)
    }
}

/// Why the tasks of a closure could not be added to a problem.
#[derive(Debug, thiserror::Error)]
pub enum ClosureTaskError {
    /// A relative task could not be made (a frame cannot be reached from the base).
    #[error("loop '{0}': {1}")]
    Relative(String, #[source] RelativeError),
    /// The problem refused the task.
    #[error("loop '{0}': {1}")]
    Problem(String, #[source] Box<SolveError>),
}
