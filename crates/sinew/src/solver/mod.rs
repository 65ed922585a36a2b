//! The one solve interface shared by every solver in sinew.
//!
//! A [`Problem`] holds the goals (position, orientation, full pose or aim, each with a weight,
//! on any joint or frame), the base frame that stays fixed (a joint base by its position, its own
//! rotation free, unless [`BaseHold::Pose`] holds its whole frame), and the [`SolveOptions`]. It is
//! validated once, outside the per-frame loop; targets are then updated in place with
//! [`Problem::set_target`]. A [`Solver`] updates the configuration in place and returns a
//! [`SolveReport`]: `Err` only for misuse (NaN target, size mismatch); not converging is a
//! [`Status`], and `q` always holds the best pose found, finite and within limits.

pub mod analytic;
pub mod ccd;
pub mod closed_form;
pub mod fabrik;

use crate::kinematics::{Workspace, forward_kinematics};
use crate::math::{Iso3, Quat, Real, Vec3, is_finite3, log_so3};
pub use crate::model::BaseHold;
use crate::model::{Chain, ChainError, FrameId, JointKind, Model, ModelError};
use std::time::Duration;

pub mod arm;
pub mod auto;
mod backend;
mod boxstep;
pub use auto::{Auto, AutoChoice, PriorThenGoals};
pub mod differential;
pub mod limits;
mod lm;
mod step;
pub use differential::{Differential, Secondary};
pub use limits::{Cone, LimitError, Limits, VelocityLimits, VelocitySource};
pub use step::StepRule;

/// What a goal asks of its frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Target {
    /// The frame's origin at this world point [model units].
    Position(Vec3),
    /// The frame's orientation equal to this world rotation.
    Orientation(Quat),
    /// Both: the frame's pose equal to `world_from_frame`.
    Pose(Iso3),
    /// Look-at: the frame's local `axis` (unit) points at the world point `point`.
    Aim {
        /// Axis in the frame's own coordinates.
        axis: Vec3,
        /// World point to look at.
        point: Vec3,
    },
}

impl Target {
    /// True when every number is finite (and the aim axis non-zero).
    pub fn is_valid(&self) -> bool {
        match self {
            Target::Position(p) => is_finite3(p),
            Target::Orientation(r) => r.coords.iter().all(|c| c.is_finite()),
            Target::Pose(x) => {
                is_finite3(&x.translation.vector) && x.rotation.coords.iter().all(|c| c.is_finite())
            }
            Target::Aim { axis, point } => {
                is_finite3(axis) && is_finite3(point) && axis.norm() > 1e-12
            }
        }
    }
    /// The target position, if the goal has one.
    pub fn position(&self) -> Option<Vec3> {
        match self {
            Target::Position(p) => Some(*p),
            Target::Pose(x) => Some(x.translation.vector),
            _ => None,
        }
    }
    /// The target orientation, if the goal has one.
    pub fn orientation(&self) -> Option<Quat> {
        match self {
            Target::Orientation(r) => Some(*r),
            Target::Pose(x) => Some(x.rotation),
            _ => None,
        }
    }
}

/// A goal on one frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Goal {
    /// The frame to move (a joint's own frame, an end site, a link, a tool frame).
    pub frame: FrameId,
    /// What to reach.
    pub target: Target,
    /// Weight of the position rows [1/model unit] (1 by default).
    pub position_weight: Real,
    /// Weight of the orientation rows [1/rad] (1 by default; a robot tool often uses 0.1-1).
    pub orientation_weight: Real,
    /// Priority level: 0 is met first; higher levels act in the null space of lower ones
    /// (used by the differential solvers; the others treat all goals alike).
    pub priority: u8,
    /// The world axes the goal constrains (every axis by default): a masked-out axis is free,
    /// neither solved for nor counted in the goal's error. Served by the differential engine.
    pub axes: Axes,
}

/// The world axes a goal constrains: the x, y and z of its position error and of its rotation
/// vector (the orientation error `log(R R_target^-1)`, a world-frame vector). A foot held on a
/// floor at any point of it is `Axes::position(false, true, false)` (height only, y up); a cup
/// kept upright but free to turn about the vertical is `Axes::orientation(true, false, true)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Axes {
    /// Position error along world x, y, z.
    pub position: [bool; 3],
    /// Rotation-vector error about world x, y, z.
    pub orientation: [bool; 3],
}

impl Axes {
    /// Every axis.
    pub const ALL: Axes = Axes {
        position: [true; 3],
        orientation: [true; 3],
    };
    /// These position axes, every orientation axis.
    pub fn position(x: bool, y: bool, z: bool) -> Axes {
        Axes {
            position: [x, y, z],
            ..Axes::ALL
        }
    }
    /// These orientation axes, every position axis.
    pub fn orientation(x: bool, y: bool, z: bool) -> Axes {
        Axes {
            orientation: [x, y, z],
            ..Axes::ALL
        }
    }
    /// True when every axis is constrained.
    pub fn is_all(&self) -> bool {
        *self == Axes::ALL
    }
    /// The mask of a goal's residual rows (`1` constrained, `0` free): `rows` 3 or 6 as
    /// [`Goal::rows`]; an orientation-only goal's three rows are its orientation axes.
    pub fn row_mask(&self, target: &Target) -> [Real; 6] {
        let f = |b: bool| if b { 1.0 } else { 0.0 };
        let (p, o) = (self.position.map(f), self.orientation.map(f));
        match target {
            Target::Position(_) => [p[0], p[1], p[2], 0.0, 0.0, 0.0],
            Target::Orientation(_) => [o[0], o[1], o[2], 0.0, 0.0, 0.0],
            Target::Pose(_) => [p[0], p[1], p[2], o[0], o[1], o[2]],
            Target::Aim { .. } => [1.0, 1.0, 1.0, 0.0, 0.0, 0.0],
        }
    }
    /// The length of `v` over the axes `mask` keeps.
    fn masked_norm(v: &Vec3, mask: [bool; 3]) -> Real {
        (0..3)
            .filter(|&i| mask[i])
            .map(|i| v[i] * v[i])
            .sum::<Real>()
            .sqrt()
    }
}

impl Default for Axes {
    fn default() -> Self {
        Axes::ALL
    }
}

impl Goal {
    /// A goal with unit weights, priority 0 and every axis constrained.
    pub fn new(frame: FrameId, target: Target) -> Self {
        Goal {
            frame,
            target,
            position_weight: 1.0,
            orientation_weight: 1.0,
            priority: 0,
            axes: Axes::ALL,
        }
    }
    /// The same goal constraining only `axes`.
    pub fn with_axes(mut self, axes: Axes) -> Self {
        self.axes = axes;
        self
    }
    /// Rows this goal adds to a stacked residual.
    pub fn rows(&self) -> usize {
        match self.target {
            Target::Position(_) | Target::Orientation(_) => 3,
            Target::Pose(_) => 6,
            Target::Aim { .. } => 3,
        }
    }
}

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

/// The error of one goal at the final pose.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct GoalError {
    /// Distance from target [model units] (0 for goals without position).
    pub position: Real,
    /// Rotation angle from target, or aim angle [rad] (0 for position goals).
    pub orientation: Real,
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
    Config(#[from] crate::config::ConfigError),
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
}

/// Refuses goal weights that are negative, NaN or infinite.
fn check_weights(index: usize, position: Real, orientation: Real) -> Result<(), SolveError> {
    if [position, orientation]
        .iter()
        .all(|w| w.is_finite() && *w >= 0.0)
    {
        Ok(())
    } else {
        Err(SolveError::BadWeight {
            index,
            position,
            orientation,
        })
    }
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

/// Goals, tasks, limits, base and options, validated once; targets then change in place.
#[derive(Clone, Debug)]
pub struct Problem {
    base: FrameId,
    goals: Vec<Goal>,
    tasks: Vec<crate::task::AnyTask>,
    /// The limits every differential step keeps (configuration limits by default).
    pub limits: Limits,
    /// Chains of relative tasks that run up through the hierarchy (they re-place the anchor).
    loop_chains: Vec<Chain>,
    chains: Vec<Chain>,
    reach: Vec<Real>,
    /// Per goal: the first moving joint of its chain (its pivot is rigid with the base), and the
    /// smallest and largest distance from that pivot the goal's frame can take.
    span: Vec<(crate::model::JointId, Real, Real)>,
    /// Solve options.
    pub options: SolveOptions,
    /// Tangent indices of every DOF that some goal's chain moves, in model order.
    dofs: Vec<usize>,
    anchor: Option<crate::model::JointId>,
    hold: BaseHold,
}

impl Problem {
    /// A problem on `model` with `base` held fixed: its position, with a base joint's own rotation
    /// part of the chains ([`BaseHold::Position`]; [`Problem::with_base_hold`] chooses). Fails on
    /// NaN targets, unknown frames, or a goal that no joint can move.
    pub fn new(
        model: &Model,
        base: FrameId,
        goals: Vec<Goal>,
        options: SolveOptions,
    ) -> Result<Problem, SolveError> {
        Problem::with_base_hold(model, base, goals, options, BaseHold::Position)
    }

    /// [`Problem::new`] with the base held as `hold` says: [`BaseHold::Position`] holds a base
    /// joint's position and lets its own rotation turn the chains (a free root used as base: its
    /// rotation free, its translation held); [`BaseHold::Pose`] holds the base's whole frame. A
    /// base that is not a joint's own frame (an End Site, a URDF link) is held whole either way.
    /// When some goal's chain runs up through the hierarchy from the base (a planted toe), the
    /// root is re-placed to keep the base frame's pose and the base joint turns the body above it
    /// ([`BaseHold`]), so the chains are those of `Pose`.
    pub fn with_base_hold(
        model: &Model,
        base: FrameId,
        goals: Vec<Goal>,
        options: SolveOptions,
        hold: BaseHold,
    ) -> Result<Problem, SolveError> {
        if base.0 >= model.frames().len() {
            return Err(Unsupported::BaseOutOfRange.into());
        }
        // A chain that runs up through the hierarchy holds the base frame's pose through the
        // anchor; the other chains must not turn the base joint against it.
        let hold = if hold == BaseHold::Position
            && goals.iter().any(|g| {
                g.frame.0 < model.frames().len()
                    && Chain::new(model, base, g.frame).is_ok_and(|c| c.anchor.is_some())
            }) {
            BaseHold::Pose
        } else {
            hold
        };
        Problem::build(model, base, goals, options, hold)
    }

    fn build(
        model: &Model,
        base: FrameId,
        goals: Vec<Goal>,
        options: SolveOptions,
        hold: BaseHold,
    ) -> Result<Problem, SolveError> {
        if goals.is_empty() {
            return Err(SolveError::NoGoals);
        }
        let mut chains = Vec::with_capacity(goals.len());
        let mut reach = Vec::with_capacity(goals.len());
        let mut span = Vec::with_capacity(goals.len());
        let mut moving = vec![false; model.nv()];
        let mut anchor = None;
        let q0 = model.neutral();
        let mut ws = Workspace::new(model);
        forward_kinematics(model, &q0, &mut ws);
        for (index, g) in goals.iter().enumerate() {
            if g.frame.0 >= model.frames().len() {
                return Err(Unsupported::FrameOutOfRange { index }.into());
            }
            let frame = model.frame_info(g.frame).name.clone();
            if !g.target.is_valid() {
                return Err(SolveError::BadTarget { index, frame });
            }
            check_weights(index, g.position_weight, g.orientation_weight)?;
            if !g.axes.is_all() {
                let why = if matches!(g.target, Target::Aim { .. }) {
                    Some("an aim goal constrains every axis (its error is an angle)")
                } else if g.axes.row_mask(&g.target)[..g.rows()]
                    .iter()
                    .all(|&m| m == 0.0)
                {
                    Some("every axis of the goal is free: it constrains nothing")
                } else {
                    None
                };
                if let Some(why) = why {
                    return Err(SolveError::BadAxes { index, frame, why });
                }
            }
            let c = Chain::with_hold(model, base, g.frame, hold)?;
            // The base frame itself can only turn about its held position: a goal with a
            // position on it has nothing to move it.
            if c.joints.is_empty() || (g.frame == base && g.target.position().is_some()) {
                return Err(SolveError::NoJoints { index, frame });
            }
            for cj in &c.joints {
                let j = model.joint(cj.joint);
                for k in 0..j.kind.nv() {
                    if c.moves_dof(model, cj.joint, k) {
                        moving[j.v_index + k] = true;
                    }
                }
            }
            if c.anchor.is_some() {
                anchor = c.anchor;
            }
            reach.push(chain_reach(model, &ws, &c));
            span.push(chain_span(model, &ws, &c));
            chains.push(c);
        }
        check_options(&options)?;
        Ok(Problem {
            base,
            goals,
            tasks: Vec::new(),
            limits: Limits::default(),
            loop_chains: Vec::new(),
            chains,
            reach,
            span,
            options,
            dofs: (0..model.nv()).filter(|&i| moving[i]).collect(),
            anchor,
            hold,
        })
    }

    /// A problem from frame names: `base` and `(frame, target)` pairs, default weights and options.
    pub fn from_names(
        model: &Model,
        base: &str,
        goals: &[(&str, Target)],
    ) -> Result<Problem, SolveError> {
        let base = model.frame(base)?;
        let goals = goals
            .iter()
            .map(|(n, t)| Ok(Goal::new(model.frame(n)?, *t)))
            .collect::<Result<Vec<_>, ModelError>>()?;
        Problem::new(model, base, goals, SolveOptions::default())
    }

    /// Lets the solvers also move these joints' DOFs, beyond those of the goals' chains: for
    /// tasks other than the goals (a pose prior) that shape joints no goal reaches, such as the
    /// legs when only the hands have targets. The anchor joint (when the problem has one) is left
    /// out, since it is placed to hold the base; without an anchor, so are the base joint's
    /// ancestors (moving them would move the base) and the base's own joint, except for its
    /// rotation when the chains turn it ([`BaseHold::Position`]).
    pub fn move_joints(&mut self, model: &Model, joints: &[crate::model::JointId]) {
        let mut moving = vec![false; model.nv()];
        for &v in &self.dofs {
            moving[v] = true;
        }
        // Without an anchor nothing re-places the base, so the joints it moves with (its own
        // joint and every ancestor) stay as they are.
        let base_joint = model.frame_joint(self.base);
        let turned = self.chains.iter().find_map(|c| c.base_joint);
        for &j in joints {
            if Some(j) == self.anchor || j.0 >= model.joints().len() {
                continue;
            }
            let joint = model.joint(j);
            if self.anchor.is_none() && base_joint.is_some_and(|b| model.is_ancestor_or_self(j, b))
            {
                // The base joint's own rotation, when the chains turn it, leaves the base's
                // position where it is.
                if turned == Some(j) {
                    for k in crate::model::rotation_dofs(&joint.kind) {
                        moving[joint.v_index + k] = true;
                    }
                }
                continue;
            }
            for k in 0..joint.kind.nv() {
                moving[joint.v_index + k] = true;
            }
        }
        self.dofs = (0..model.nv()).filter(|&i| moving[i]).collect();
    }

    /// Adds a task beyond the goals (posture, damping, a relative task, the pose prior, a task
    /// of one's own) and returns its index. A relative task's chains join the problem's degrees of
    /// freedom. Refused: a task made for another model, or a relative task whose chain needs an
    /// anchor other than the problem's.
    pub fn add_task(
        &mut self,
        model: &Model,
        task: impl Into<crate::task::AnyTask>,
    ) -> Result<usize, SolveError> {
        let task = task.into();
        let index = self.tasks.len();
        if !task.as_task().fits(model) {
            return Err(SolveError::TaskModel {
                index,
                rows: task.as_task().rows(),
                model: model.name().to_string(),
            });
        }
        if let crate::task::AnyTask::Relative(r) = &task {
            let mut moving = vec![false; model.nv()];
            for &v in &self.dofs {
                moving[v] = true;
            }
            for c in r.chains() {
                if let Some(a) = c.anchor {
                    if self.anchor.is_some_and(|b| b != a) {
                        return Err(SolveError::Chain(ChainError::NoAnchor {
                            base: model.frame_info(c.base).name.clone(),
                            effector: model.frame_info(c.effector).name.clone(),
                        }));
                    }
                    self.anchor = Some(a);
                    self.loop_chains.push(c.clone());
                }
                for cj in &c.joints {
                    let j = model.joint(cj.joint);
                    moving[j.v_index..j.v_index + j.kind.nv()].fill(true);
                }
            }
            self.dofs = (0..model.nv()).filter(|&i| moving[i]).collect();
        }
        self.tasks.push(task);
        Ok(index)
    }
    /// The tasks beyond the goals.
    pub fn tasks(&self) -> &[crate::task::AnyTask] {
        &self.tasks
    }
    /// Task `i`, to change its reference, target or weight in place between solves.
    pub fn task_mut(&mut self, i: usize) -> Option<&mut crate::task::AnyTask> {
        self.tasks.get_mut(i)
    }
    /// Rows of the goals and tasks stacked.
    pub fn rows(&self) -> usize {
        self.goals.iter().map(|g| g.rows()).sum::<usize>()
            + self.tasks.iter().map(|t| t.as_task().rows()).sum::<usize>()
    }
    /// The base frame.
    pub fn base(&self) -> FrameId {
        self.base
    }
    /// How the base is held: [`BaseHold::Pose`] when asked for, or when some chain runs up
    /// through the hierarchy from the base (see [`Problem::with_base_hold`]); else
    /// [`BaseHold::Position`]. The chains say whether the base joint turns
    /// ([`Chain::base_joint`]).
    pub fn base_hold(&self) -> BaseHold {
        self.hold
    }
    /// The goals.
    pub fn goals(&self) -> &[Goal] {
        &self.goals
    }
    /// The chain from the base to each goal's frame.
    pub fn chains(&self) -> &[Chain] {
        &self.chains
    }
    /// The free joint moved to keep the base fixed, when a chain runs up through the hierarchy.
    pub fn anchor(&self) -> Option<crate::model::JointId> {
        self.anchor
    }
    /// Re-places the anchor joint so that the base frame stays at `world_from_base`, when a chain
    /// runs up through the hierarchy ([`anchor_base`](crate::kinematics::anchor_base)); nothing
    /// otherwise. `ws` holds the kinematics of `q` before and after.
    pub fn place_anchor(
        &self,
        model: &Model,
        q: &mut [Real],
        ws: &mut Workspace,
        world_from_base: &Iso3,
    ) {
        if self.anchor.is_some()
            && let Some(c) = self
                .chains
                .iter()
                .chain(&self.loop_chains)
                .find(|c| c.anchor.is_some())
        {
            crate::kinematics::anchor_base(model, q, ws, c, world_from_base);
        }
    }
    /// Tangent indices of all DOFs moved by some goal.
    pub fn dofs(&self) -> &[usize] {
        &self.dofs
    }
    /// Largest distance from the base frame that goal `i`'s frame can reach [model units]: the sum
    /// of the link lengths along its chain (prismatic joints at their farthest).
    pub fn reach(&self, i: usize) -> Real {
        self.reach[i]
    }

    /// Changes the target of goal `i` in place. NaN or infinite numbers are refused.
    pub fn set_target(&mut self, i: usize, target: Target) -> Result<(), SolveError> {
        if !target.is_valid() {
            return Err(SolveError::BadTarget {
                index: i,
                frame: format!("#{i}"),
            });
        }
        let goals = self.goals.len();
        let g = self
            .goals
            .get_mut(i)
            .ok_or(SolveError::NoGoal { index: i, goals })?;
        g.target = target;
        Ok(())
    }
    /// Changes the weights of goal `i`. Weights must be finite and >= 0.
    pub fn set_weights(
        &mut self,
        i: usize,
        position: Real,
        orientation: Real,
    ) -> Result<(), SolveError> {
        check_weights(i, position, orientation)?;
        let goals = self.goals.len();
        let g = self
            .goals
            .get_mut(i)
            .ok_or(SolveError::NoGoal { index: i, goals })?;
        g.position_weight = position;
        g.orientation_weight = orientation;
        Ok(())
    }

    /// Refuses a problem that needs the differential engine: tasks beyond the goals, velocity
    /// limits or configuration limits turned off, for a solver (`ccd`, `fabrik`, `two-bone`,
    /// `arm`, `prior`) that serves goals within the model's ranges only; and cone limits for a
    /// solver other than `ccd` and `fabrik`.
    pub fn served_by(&self, solver: &'static str) -> Result<(), SolveError> {
        let what = if !self.tasks.is_empty() {
            "tasks beyond the goals (posture, damping, relative tasks, a pose prior)"
        } else if self.goals.iter().any(|g| !g.axes.is_all()) {
            "goals with free axes (Goal::axes)"
        } else if self.limits.velocity().is_some() {
            "velocity limits"
        } else if !self.limits.configuration {
            "configuration limits turned off"
        } else if !self.limits.cones().is_empty() && !matches!(solver, "ccd" | "fabrik") {
            "cone limits"
        } else {
            return Ok(());
        };
        Err(SolveError::NotServed { solver, what })
    }
    /// True when only the differential engine can serve the problem (see
    /// [`Problem::served_by`]).
    pub fn needs_engine(&self) -> bool {
        self.served_by("").is_err()
    }

    /// Checks `q` against the model (length, finite, unit quaternions to 1e-6) and the options,
    /// then renormalises the quaternions of the joints the problem moves ([`Problem::dofs`]).
    /// Every other coordinate is left bit for bit as it is: a solver writes only the problem's
    /// degrees of freedom (and the anchor, when a chain runs up through the hierarchy).
    pub fn validate(&self, model: &Model, q: &mut [Real]) -> Result<(), SolveError> {
        model.check_config_exact(q)?;
        check_options(&self.options)?;
        model.renormalize_dofs(q, &self.dofs);
        Ok(())
    }

    /// True when some position target lies out of its chain's reach, the one test every solver
    /// uses for [`Status::Unreachable`]: measured from the chain's first pivot (rigid with the
    /// base), the target is farther than the links' summed lengths, or nearer than the longest
    /// link less all the others (by more than the tolerance). Prismatic and free joints make
    /// the span unbounded. Call after forward kinematics.
    pub fn any_unreachable(&self, _model: &Model, ws: &Workspace) -> bool {
        self.outside_span(ws, true)
    }

    /// True when some position target lies farther from its chain's first pivot than the chain
    /// reaches (the outer part of [`Problem::any_unreachable`]).
    pub fn beyond_reach(&self, _model: &Model, ws: &Workspace) -> bool {
        self.outside_span(ws, false)
    }

    /// True when some position target lies farther from its chain's first pivot than the chain
    /// reaches, or (with `inner`) nearer than it can fold (the position tolerance allowed).
    fn outside_span(&self, ws: &Workspace, inner: bool) -> bool {
        let tol = self.options.position_tolerance;
        self.goals
            .iter()
            .zip(&self.span)
            .any(|(g, &(first, near, far))| {
                g.target.position().is_some_and(|p| {
                    let d = (p - ws.joint_pose(first).translation.vector).norm();
                    d > far * (1.0 + 1e-9) + tol || (inner && d + tol < near * (1.0 - 1e-9))
                })
            })
    }

    /// The errors at the start of a solve (after forward kinematics of the start pose): an error
    /// when forward kinematics gives a NaN or infinite pose for some goal's frame, so that a solve
    /// never ends on numbers it cannot compare.
    pub fn start_errors(
        &self,
        model: &Model,
        ws: &Workspace,
    ) -> Result<(Real, Real, Real), SolveError> {
        let e = self.errors(model, ws);
        if let Some(i) = (0..self.goals.len()).find(|&i| {
            let x = ws.frame_pose(model, self.goals[i].frame);
            !(is_finite3(&x.translation.vector) && x.rotation.coords.iter().all(|c| c.is_finite()))
        }) {
            return Err(SolveError::NonFinite {
                index: i,
                frame: model.frame_info(self.goals[i].frame).name.clone(),
            });
        }
        if !(e.0.is_finite() && e.1.is_finite() && e.2.is_finite()) {
            return Err(SolveError::NonFinite {
                index: 0,
                frame: model.frame_info(self.goals[0].frame).name.clone(),
            });
        }
        Ok(e)
    }

    /// How a solve ends at the current forward kinematics, the one rule every solver applies:
    /// converged when every goal's error is finite and within tolerance, else unreachable when a
    /// target is out of reach ([`Problem::any_unreachable`]), else `stop` (why the iterations
    /// ended). Returns the status and the largest position and orientation errors.
    pub fn classify(&self, model: &Model, ws: &Workspace, stop: Status) -> (Status, Real, Real) {
        let (pe, oe, _) = self.errors(model, ws);
        let status = if self.converged(pe, oe) {
            Status::Converged
        } else if self.any_unreachable(model, ws) {
            Status::Unreachable
        } else if stop == Status::Converged {
            Status::Stalled
        } else {
            stop
        };
        (status, pe, oe)
    }

    /// Error of goal `i` at the current FK.
    pub fn goal_error(&self, model: &Model, ws: &Workspace, i: usize) -> GoalError {
        let g = &self.goals[i];
        let x = ws.frame_pose(model, g.frame);
        let (pm, om) = (g.axes.position, g.axes.orientation);
        match g.target {
            Target::Position(p) => GoalError {
                position: Axes::masked_norm(&(p - x.translation.vector), pm),
                orientation: 0.0,
            },
            Target::Orientation(r) => GoalError {
                position: 0.0,
                orientation: Axes::masked_norm(&log_so3(&(r * x.rotation.inverse())), om),
            },
            Target::Pose(t) => GoalError {
                position: Axes::masked_norm(&(t.translation.vector - x.translation.vector), pm),
                orientation: Axes::masked_norm(&log_so3(&(t.rotation * x.rotation.inverse())), om),
            },
            Target::Aim { axis, point } => {
                let a = x.rotation * axis.normalize();
                let d = point - x.translation.vector;
                let n = d.norm();
                GoalError {
                    position: 0.0,
                    orientation: if n < 1e-12 {
                        0.0
                    } else {
                        a.dot(&(d / n)).clamp(-1.0, 1.0).acos()
                    },
                }
            }
        }
    }

    /// Largest position and orientation errors over all goals and relative tasks, and the
    /// weighted squared cost
    /// `sum_i (wp_i^2 |e_p|^2 + wo_i^2 |e_o|^2)`.
    pub fn errors(&self, model: &Model, ws: &Workspace) -> (Real, Real, Real) {
        let (mut p, mut o, mut cost) = (0.0 as Real, 0.0 as Real, 0.0);
        for i in 0..self.goals.len() {
            let e = self.goal_error(model, ws, i);
            let g = &self.goals[i];
            p = nan_max(p, e.position);
            o = nan_max(o, e.orientation);
            cost += (g.position_weight * e.position).powi(2)
                + (g.orientation_weight * e.orientation).powi(2);
        }
        // A relative task (a closed loop) is met like a goal.
        for t in &self.tasks {
            if let crate::task::AnyTask::Relative(r) = t {
                let (a, b) = r.error(model, ws);
                p = nan_max(p, a);
                o = nan_max(o, b);
                cost += a * a + b * b;
            }
        }
        (p, o, cost)
    }

    /// True when every goal is within tolerance (NaN never is).
    pub fn converged(&self, position_error: Real, orientation_error: Real) -> bool {
        position_error.is_finite()
            && orientation_error.is_finite()
            && position_error <= self.options.position_tolerance
            && orientation_error <= self.options.orientation_tolerance
    }
}

/// The larger of two errors, NaN if either is (so that a NaN error never reads as met).
fn nan_max(a: Real, b: Real) -> Real {
    if a.is_nan() || b.is_nan() {
        Real::NAN
    } else {
        a.max(b)
    }
}

fn check_options(o: &SolveOptions) -> Result<(), SolveError> {
    let pos = |name: &'static str, v: Real| {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(SolveError::BadOption {
                name,
                what: format!("must be a positive number, got {v}"),
            })
        }
    };
    pos("position_tolerance", o.position_tolerance)?;
    pos("orientation_tolerance", o.orientation_tolerance)?;
    if o.max_iterations == 0 || o.max_iterations > 10_000_000 {
        return Err(SolveError::BadOption {
            name: "max_iterations",
            what: format!("must be in 1..=10000000, got {}", o.max_iterations),
        });
    }
    if !(o.stall_ratio.is_finite() && o.stall_ratio >= 0.0) {
        return Err(SolveError::BadOption {
            name: "stall_ratio",
            what: "must be finite and >= 0".into(),
        });
    }
    Ok(())
}

/// Sum of link lengths along a chain: base origin -> each joint pivot -> effector origin, with
/// prismatic joints at their farthest (infinite through a free joint).
fn chain_reach(model: &Model, ws: &Workspace, c: &Chain) -> Real {
    let mut prev = ws.frame_position(model, c.base);
    let mut total = 0.0;
    for cj in &c.joints {
        // A turning base joint sits at the base: a pivot, its translation held.
        if c.base_joint == Some(cj.joint) {
            prev = ws.joint_pose(cj.joint).translation.vector;
            continue;
        }
        let x = ws.joint_pose(cj.joint);
        let p = x.translation.vector;
        total += (p - prev).norm();
        prev = p;
        let j = model.joint(cj.joint);
        match j.kind {
            JointKind::Prismatic { .. } => {
                total += match j.limit {
                    crate::model::JointLimit::Range { lower, upper } => {
                        lower.abs().max(upper.abs())
                    }
                    _ => Real::INFINITY,
                };
            }
            // A floating joint translates without bound.
            JointKind::Free => total = Real::INFINITY,
            _ => {}
        }
    }
    total + (ws.frame_position(model, c.effector) - prev).norm()
}

/// The first moving joint of a chain and the smallest and largest distance from its pivot that
/// the chain's effector can take: rigid links between successive pivots (and to the effector),
/// so the largest is their sum and the smallest the longest link less the others (0 when
/// negative); a prismatic or free joint makes the span `[0, inf)`.
fn chain_span(model: &Model, ws: &Workspace, c: &Chain) -> (crate::model::JointId, Real, Real) {
    let first = c.joints[0].joint;
    let mut prev = ws.joint_pose(first).translation.vector;
    let (mut sum, mut longest) = (0.0 as Real, 0.0 as Real);
    let mut unbounded = false;
    for (k, cj) in c.joints.iter().enumerate() {
        let p = ws.joint_pose(cj.joint).translation.vector;
        if k > 0 {
            let l = (p - prev).norm();
            sum += l;
            longest = longest.max(l);
        }
        prev = p;
        // A free base joint's translation is held: it only turns, a pivot like a ball joint.
        if matches!(
            model.joint(cj.joint).kind,
            JointKind::Prismatic { .. } | JointKind::Free
        ) && c.base_joint != Some(cj.joint)
        {
            unbounded = true;
        }
    }
    let l = (ws.frame_position(model, c.effector) - prev).norm();
    sum += l;
    longest = longest.max(l);
    if unbounded {
        (first, 0.0, Real::INFINITY)
    } else {
        (first, (2.0 * longest - sum).max(0.0), sum)
    }
}

/// Tracks the best configuration seen during a solve and the stall test.
#[derive(Clone, Debug, Default)]
pub struct BestTracker {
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
pub struct Escaper {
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
        forward_kinematics(model, q, ws);
        self.kick.iter_mut().for_each(|k| *k = false);
        let opts = &problem.options;
        for (i, c) in problem.chains().iter().enumerate() {
            let e = problem.goal_error(model, ws, i);
            if e.position <= opts.position_tolerance && e.orientation <= opts.orientation_tolerance
            {
                continue;
            }
            for cj in &c.joints {
                let j = model.joint(cj.joint);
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
        model.integrate(q, &self.v, &mut self.q);
        model.clamp_to_limits_dofs(&mut self.q, &self.dofs);
        problem
            .limits
            .project_cones(model, q, &mut self.q, &self.dofs);
        q.copy_from_slice(&self.q);
        forward_kinematics(model, q, ws);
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
    forward_kinematics(model, q, ws);
    let (status, pe, oe) = problem.classify(model, ws, stop);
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
