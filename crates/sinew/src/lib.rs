#![doc = include_str!("../../../README.md")]
#![warn(missing_docs)]
#![deny(unsafe_code)]

pub mod autodiff;
pub mod config;
pub mod io;
pub mod kinematics;
pub mod limit;
pub mod linalg;
pub mod math;
pub mod model;
pub mod motion;
pub mod prior;
pub mod rig;
pub mod solver;
pub mod task;

/// The names most programs need.
pub mod prelude {
    pub use crate::kinematics::{Workspace, forward_kinematics};
    pub use crate::math::{Iso3, Quat, Real, Vec3};
    pub use crate::model::{Chain, FrameId, JointId, JointKind, JointLimit, Model, ModelBuilder};
}
