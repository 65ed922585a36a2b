//! The errors and foreign inputs the checked-input tests build: one of each.

use sinew::humanoid::{HumanoidError, HumanoidMap, Role};
use sinew::kinematics::KinematicsError;
use sinew::model::config::ConfigError;
use sinew::model::{Model, ModelError};

/// [`ModelError::OutOfRange`] for `index` of `count` items of kind `what`.
pub fn out_of_range(what: &'static str, index: usize, count: usize) -> ModelError {
    ModelError::OutOfRange { what, index, count }
}

/// A configuration of `found` values where the model needs `expected`.
pub fn wrong_length(expected: usize, found: usize) -> KinematicsError {
    KinematicsError::Config(ConfigError::Length { expected, found })
}

/// The map of `m` with its head moved to a joint of a bigger model, past `m`'s joints, and the
/// error every map query gives for it.
pub fn foreign_head(m: &Model, map: &HumanoidMap) -> (HumanoidMap, HumanoidError) {
    let n = m.joints().len();
    let big = crate::chains::planar(n + 5);
    let mut bad = map.clone();
    bad.set(
        Role::Head,
        Some(big.joint_id(&format!("j{}", n + 2)).unwrap()),
    );
    let want = HumanoidError::UnknownJoint {
        role: Role::Head.name(),
        error: out_of_range("joint", n + 2, n),
    };
    (bad, want)
}
