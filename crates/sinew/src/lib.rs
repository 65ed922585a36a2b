#![doc = include_str!("../../../README.md")]
#![warn(missing_docs)]
#![deny(unsafe_code)]

pub mod autodiff;
pub mod collision;
pub mod humanoid;
pub mod io;
pub mod kinematics;
pub mod limit;
pub mod linalg;
pub mod math;
pub mod method;
pub mod model;
pub mod motion;
pub mod prior;
pub mod retarget;
pub mod rig;
pub mod solver;
pub mod task;
pub mod workspace;

/// Every name most programs need, in one import: loading a model, the problem with its goals,
/// tasks and limits, the solvers, and the kinematics to check a result.
pub mod prelude {
    pub use crate::io::load_model;
    pub use crate::kinematics::{Workspace, forward_kinematics};
    pub use crate::limit::{Limits, VelocitySource};
    pub use crate::math::{Iso3, Quat, Real, Vec3};
    pub use crate::model::BaseHold;
    pub use crate::model::{Chain, FrameId, JointId, JointKind, JointLimit, Model, ModelBuilder};
    pub use crate::prior::{PosePrior, PriorTask, PriorThenGoals};
    pub use crate::solver::analytic::TwoBone;
    pub use crate::solver::arm::ArmSolver;
    pub use crate::solver::ccd::Ccd;
    pub use crate::solver::fabrik::Fabrik;
    pub use crate::solver::{
        Auto, Differential, Problem, SolveError, SolveOptions, SolveReport, Solver, Status,
        StepRule,
    };
    pub use crate::task::goal::{Axes, Goal, Target};
    pub use crate::task::{AnyTask, Damping, Posture, Relative, RelativeTarget};
}
