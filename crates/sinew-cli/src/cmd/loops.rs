//! The closed loops of a model in `solve` and `info`: every solve carries one relative task per
//! loop constraint ([`Problem::add_closures`]), and reports how far each loop is from
//! closed.

use crate::CliError;
use crate::models::Loaded;
use serde::Serialize;
use sinew::kinematics::{KinematicsError, Workspace};
use sinew::math::Real;
use sinew::solver::Problem;

/// Adds the tasks of the model's loops to `problem` (after the goals and attachments).
pub fn add(loaded: &Loaded, problem: &mut Problem) -> Result<(), CliError> {
    problem
        .add_closures(loaded.model(), &loaded.closures)
        .map(|_| ())
        .map_err(|e| CliError::input(format!("cannot hold the model's loops: {e}")))
}

/// One loop in `solve --json`.
#[derive(Serialize, Debug, Clone)]
pub struct ClosureJson {
    /// The joint or constraint that closes the loop.
    pub name: String,
    /// The largest distance of a held point from its place [file units].
    pub error: Real,
    /// For a weld, the angle left [rad].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error_rad: Option<Real>,
}

/// Each loop's error at the pose in `ws`.
pub fn results(loaded: &Loaded, ws: &Workspace) -> Result<Vec<ClosureJson>, KinematicsError> {
    loaded
        .closures
        .iter()
        .map(|c| {
            let e = c.error(loaded.model(), ws)?;
            Ok(ClosureJson {
                name: c.name.clone(),
                error: e.distance,
                error_rad: (c.kind == sinew::task::ClosureKind::Weld).then_some(e.angle),
            })
        })
        .collect()
}

/// One loop in `info --json`.
#[derive(Serialize, Debug, Clone)]
pub struct LoopJson {
    /// The joint or constraint that closes the loop.
    pub name: String,
    /// `point`, `axis` or `weld`.
    pub kind: &'static str,
    /// The two bodies or links it joins.
    pub joins: [String; 2],
}

/// The model's loops for `info`.
pub fn list(loaded: &Loaded) -> Vec<LoopJson> {
    loaded
        .closures
        .iter()
        .map(|c| LoopJson {
            name: c.name.clone(),
            kind: c.kind.name(),
            joins: c.bodies.clone(),
        })
        .collect()
}
