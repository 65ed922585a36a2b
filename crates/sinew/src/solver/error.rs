//! Misuse of a solver, and the reasons a solver cannot serve a problem.

use crate::limit::LimitError;
use crate::math::Real;
use crate::model::{ChainError, ModelError};

/// Misuse of a solver: these are errors, not statuses.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SolveError {
    /// A name lookup failed.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// A chain could not be made.
    #[error(transparent)]
    Chain(#[from] ChainError),
    /// The configuration is not valid for the model.
    #[error(transparent)]
    Config(#[from] crate::model::config::ConfigError),
    /// A target has NaN or infinite numbers.
    #[error("goal {index} ('{frame}'): the target has a NaN or infinite number")]
    BadTarget {
        /// Goal index.
        index: usize,
        /// Frame name.
        frame: String,
    },
    /// No goals.
    #[error("the problem has no goals")]
    NoGoals,
    /// A goal index beyond the problem's goals.
    #[error("goal {index}: the problem has {goals} goals (0 to {})", .goals.saturating_sub(1))]
    NoGoal {
        /// The index given.
        index: usize,
        /// The problem's number of goals.
        goals: usize,
    },
    /// A goal's axes that cannot be served: every axis of the goal free, or free axes on an aim
    /// goal (whose error is an angle, not a vector).
    #[error("goal {index} ('{frame}'): {why}")]
    BadAxes {
        /// Goal index.
        index: usize,
        /// Frame name.
        frame: String,
        /// What is wrong.
        why: &'static str,
    },
    /// A goal weight that is negative, NaN or infinite.
    #[error(
        "goal {index}: weights must be finite and >= 0, got position {position}, orientation {orientation}"
    )]
    BadWeight {
        /// Goal index.
        index: usize,
        /// The position weight given.
        position: Real,
        /// The orientation weight given.
        orientation: Real,
    },
    /// A goal whose frame cannot move from the base (no moving joint between them).
    #[error("goal {index} ('{frame}'): no moving joint lies between the base and this frame")]
    NoJoints {
        /// Goal index.
        index: usize,
        /// Frame name.
        frame: String,
    },
    /// The solver cannot serve this problem (e.g. two-bone with a chain of other than two bones).
    #[error("{0}")]
    Unsupported(#[from] Unsupported),
    /// Forward kinematics of the start pose gives a NaN or infinite pose for a goal's frame
    /// (a model with numbers too large to compose).
    #[error(
        "goal {index} ('{frame}'): forward kinematics gives a NaN or infinite pose for this frame"
    )]
    NonFinite {
        /// Goal index.
        index: usize,
        /// Frame name.
        frame: String,
    },
    /// A posture or damping task that cannot be made.
    #[error(transparent)]
    Pull(#[from] crate::task::PullError),
    /// A relative task that cannot be made.
    #[error(transparent)]
    Relative(#[from] crate::task::RelativeError),
    /// A limit setting out of range.
    #[error(transparent)]
    Limit(#[from] LimitError),
    /// A solver that cannot serve part of the problem (only the differential engine serves
    /// tasks and velocity limits).
    #[error(
        "the {solver} solver cannot serve {what}; use a differential method (lm, dls, pinv, sdls, jt, gd)"
    )]
    NotServed {
        /// The solver.
        solver: &'static str,
        /// What it cannot serve.
        what: &'static str,
    },
    /// A task made for another model.
    #[error("task {index} ({rows} rows) was made for another model than '{model}'")]
    TaskModel {
        /// Task index.
        index: usize,
        /// Its rows.
        rows: usize,
        /// The model's name.
        model: String,
    },
    /// An option out of range.
    #[error("option {name}: {what}")]
    BadOption {
        /// Option name.
        name: &'static str,
        /// What is wrong.
        what: String,
    },
    /// A workspace of another model, or a problem whose ids are not the model's
    /// ([`Problem::start_errors`](crate::solver::Problem::start_errors)).
    #[error(transparent)]
    Kinematics(#[from] crate::kinematics::KinematicsError),
}

/// Why a solver cannot serve a problem ([`SolveError::Unsupported`]): one variant per reason.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Unsupported {
    /// A goal's frame id is not one of the model's frames.
    #[error("goal {index}: frame id out of range")]
    FrameOutOfRange {
        /// Goal index.
        index: usize,
    },
    /// Two-bone IK takes one goal.
    #[error("two-bone solves one goal; this problem has {goals}")]
    TwoBoneGoalCount {
        /// Goals in the problem.
        goals: usize,
    },
    /// Two-bone IK needs a chain of two bones.
    #[error(
        "two-bone needs a chain of exactly two moving joints between base and effector; this one has {bones}"
    )]
    TwoBoneChainLength {
        /// Moving joints (bones) in the chain.
        bones: usize,
    },
    /// Two-bone IK needs a chain that runs down from its base.
    #[error(
        "two-bone needs a chain running down the hierarchy from the base; this one runs up through it"
    )]
    TwoBoneChainRunsUp,
    /// Two-bone IK needs a ball joint at the top of the limb.
    #[error("two-bone needs a spherical upper joint; '{joint}' is {kind}")]
    TwoBoneUpperJoint {
        /// The joint's name.
        joint: String,
        /// Its kind (`revolute`, ...).
        kind: &'static str,
    },
    /// Two-bone IK needs a ball or hinge joint in the middle of the limb.
    #[error("two-bone needs a spherical or revolute middle joint; '{joint}' is {kind}")]
    TwoBoneMiddleJoint {
        /// The joint's name.
        joint: String,
        /// Its kind.
        kind: &'static str,
    },
    /// Two-bone IK takes no aim goals.
    #[error("two-bone takes position, orientation or pose goals, not aim goals")]
    TwoBoneAimGoal,
    /// FABRIK takes no aim goals.
    #[error("FABRIK does not take aim goals (goal {index}); use CCD or a Jacobian solver")]
    FabrikAimGoal {
        /// Goal index.
        index: usize,
    },
    /// FABRIK refuses chains of hinges only, where its passes stop short of the target.
    #[error(
        "FABRIK needs ball joints: the chain to '{frame}' is made of {hinges} hinges (revolute joints) only, where its passes stop short of the target; use ccd, lm or another Jacobian solver"
    )]
    FabrikHingesOnly {
        /// The goal's frame.
        frame: String,
        /// Hinges in its chain.
        hinges: usize,
    },
    /// FABRIK does not move prismatic joints.
    #[error(
        "FABRIK does not move prismatic joints; '{joint}' is one (use CCD or a Jacobian solver)"
    )]
    FabrikPrismaticJoint {
        /// The joint's name.
        joint: String,
    },
    /// The arm solver needs a chain that runs down from its base.
    #[error("the arm solver needs a chain that runs down from its base")]
    ArmChainRunsUp,
    /// The arm solver takes 1 to `max` joints.
    #[error("the arm solver takes 1 to {max} joints, this chain has {joints}")]
    ArmJointCount {
        /// Most joints it takes.
        max: usize,
        /// Joints in the chain.
        joints: usize,
    },
    /// The arm solver takes revolute and prismatic joints only.
    #[error("the arm solver takes revolute and prismatic joints; '{joint}' is {kind}")]
    ArmJointKind {
        /// The joint's name.
        joint: String,
        /// Its kind.
        kind: &'static str,
    },
    /// The arm solver takes exactly one goal.
    #[error("the arm solver takes exactly one goal")]
    ArmGoalCount,
    /// The arm solver takes a pose goal.
    #[error("the arm solver takes a pose goal")]
    ArmNeedsPose,
    /// A task was made for another model.
    #[error("a task of {rows} rows was made for another model than '{model}'")]
    TaskForAnotherModel {
        /// The task's rows.
        rows: usize,
        /// The model solved.
        model: String,
    },
    /// The prior task was bound to another model.
    #[error("the prior task was bound to another model than '{model}'")]
    PriorForAnotherModel {
        /// The model solved.
        model: String,
    },
    /// The arm solver's serial chain could not be made.
    #[error("the arm solver cannot take this chain: {0}")]
    ArmChain(crate::kinematics::SerialChainError),
    /// The base frame id is not one of the model's frames.
    #[error("base frame id out of range")]
    BaseOutOfRange,
    /// The prior solver has one priority level.
    #[error("the prior solver has one priority level; use Differential for priorities")]
    PriorPriorities,
}
