//! The Problem: goals, tasks, limits, base and options, validated once.

use super::*;
use crate::kinematics::{KinematicsError, Workspace, fk_trusted};
use crate::limit::Limits;
use crate::math::{Iso3, Real, is_finite3, log_so3};
use crate::model::BaseHold;
use crate::model::{Chain, ChainError, FrameId, JointKind, Model, ModelError};
use crate::task::goal::{Axes, Goal, GoalError, Target};

mod check;
use check::check_options;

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
        fk_trusted(model, &q0, &mut ws);
        for (index, g) in goals.iter().enumerate() {
            if g.frame.0 >= model.frames().len() {
                return Err(Unsupported::FrameOutOfRange { index }.into());
            }
            let frame = model.frame_at(g.frame).name.clone();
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
                let j = model.joint_at(cj.joint);
                for k in 0..j.kind.nv() {
                    if c.moves_dof_at(model, cj.joint, k) {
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
    /// rotation when the chains turn it ([`BaseHold::Position`]). A joint that is not the
    /// model's is refused ([`ModelError::OutOfRange`]; nothing changes).
    pub fn move_joints(
        &mut self,
        model: &Model,
        joints: &[crate::model::JointId],
    ) -> Result<(), ModelError> {
        for &j in joints {
            model.joint(j)?;
        }
        model.frame_info(self.base)?;
        self.move_joints_at(model, joints);
        Ok(())
    }

    /// [`Problem::move_joints`] for joints of the model the problem was made for.
    pub(crate) fn move_joints_at(&mut self, model: &Model, joints: &[crate::model::JointId]) {
        let mut moving = vec![false; model.nv()];
        for &v in &self.dofs {
            moving[v] = true;
        }
        // Without an anchor nothing re-places the base, so the joints it moves with (its own
        // joint and every ancestor) stay as they are.
        let base_joint = model.frame_joint_at(self.base);
        let turned = self.chains.iter().find_map(|c| c.base_joint);
        for &j in joints {
            if Some(j) == self.anchor || j.0 >= model.joints().len() {
                continue;
            }
            let joint = model.joint_at(j);
            if self.anchor.is_none()
                && base_joint.is_some_and(|b| model.is_ancestor_or_self_at(j, b))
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
                            base: model.frame_at(c.base).name.clone(),
                            effector: model.frame_at(c.effector).name.clone(),
                        }));
                    }
                    self.anchor = Some(a);
                    self.loop_chains.push(c.clone());
                }
                for cj in &c.joints {
                    let j = model.joint_at(cj.joint);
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
    /// otherwise. `ws` holds the kinematics of `q` before and after. A `q` of the wrong length,
    /// a workspace of another model or a problem whose chains are not the model's is refused
    /// (nothing is written).
    pub fn place_anchor(
        &self,
        model: &Model,
        q: &mut [Real],
        ws: &mut Workspace,
        world_from_base: &Iso3,
    ) -> Result<(), KinematicsError> {
        model.check_q(q)?;
        ws.check(model)?;
        for c in self.chains.iter().chain(&self.loop_chains) {
            c.check(model)?;
        }
        self.place_anchor_at(model, q, ws, world_from_base);
        Ok(())
    }

    /// [`Problem::place_anchor`] for a `q` and workspace of the model (the solvers' loops).
    pub(crate) fn place_anchor_at(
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
            crate::kinematics::anchor_base_trusted(model, q, ws, c, world_from_base);
        }
    }
    /// Tangent indices of all DOFs moved by some goal.
    pub fn dofs(&self) -> &[usize] {
        &self.dofs
    }
    /// Largest distance from the base frame that goal `i`'s frame can reach [model units]: the sum
    /// of the link lengths along its chain (prismatic joints at their farthest).
    /// [`SolveError::NoGoal`] when there is no goal `i`.
    pub fn reach(&self, i: usize) -> Result<Real, SolveError> {
        self.reach.get(i).copied().ok_or(SolveError::NoGoal {
            index: i,
            goals: self.goals.len(),
        })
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

    /// True when some position target lies out of its chain's reach, the one test every solver
    /// uses for [`Status::Unreachable`]: measured from the chain's first pivot (rigid with the
    /// base), the target is farther than the links' summed lengths, or nearer than the longest
    /// link less all the others (by more than the tolerance). Prismatic and free joints make
    /// the span unbounded. Call after forward kinematics.
    /// A workspace of another model, or a problem whose goal frames, chain pivots or relative
    /// tasks' frames are not `model`'s (a problem made for another model), is refused as an error.
    pub fn any_unreachable(&self, model: &Model, ws: &Workspace) -> Result<bool, KinematicsError> {
        self.check_fk(model, ws)?;
        Ok(self.any_unreachable_at(ws))
    }

    /// [`Problem::any_unreachable`] for a workspace of the problem's model (the solvers' loops).
    pub(crate) fn any_unreachable_at(&self, ws: &Workspace) -> bool {
        self.outside_span(ws, true)
    }

    /// True when some position target lies farther from its chain's first pivot than the chain
    /// reaches (the outer part of [`Problem::any_unreachable`]), or an error like its.
    pub fn beyond_reach(&self, model: &Model, ws: &Workspace) -> Result<bool, KinematicsError> {
        self.check_fk(model, ws)?;
        Ok(self.beyond_reach_at(ws))
    }

    /// [`Problem::beyond_reach`] for a workspace of the problem's model (the solvers' loops).
    pub(crate) fn beyond_reach_at(&self, ws: &Workspace) -> bool {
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
                    let d = (p - ws.joint_pose_at(first).translation.vector).norm();
                    d > far * (1.0 + 1e-9) + tol || (inner && d + tol < near * (1.0 - 1e-9))
                })
            })
    }

    /// The errors at the start of a solve (after forward kinematics of the start pose): an error
    /// when forward kinematics gives a NaN or infinite pose for some goal's frame, so that a solve
    /// never ends on numbers it cannot compare. A workspace of another model or a problem made
    /// for another model is refused as [`SolveError::Kinematics`].
    pub fn start_errors(
        &self,
        model: &Model,
        ws: &Workspace,
    ) -> Result<(Real, Real, Real), SolveError> {
        self.check_fk(model, ws)?;
        self.start_errors_at(model, ws)
    }

    /// [`Problem::start_errors`] for a workspace of the problem's model (the solvers).
    pub(crate) fn start_errors_at(
        &self,
        model: &Model,
        ws: &Workspace,
    ) -> Result<(Real, Real, Real), SolveError> {
        let e = self.errors_at(model, ws);
        if let Some(i) = (0..self.goals.len()).find(|&i| {
            let x = ws.frame_pose_at(model, self.goals[i].frame);
            !(is_finite3(&x.translation.vector) && x.rotation.coords.iter().all(|c| c.is_finite()))
        }) {
            return Err(SolveError::NonFinite {
                index: i,
                frame: model.frame_at(self.goals[i].frame).name.clone(),
            });
        }
        if !(e.0.is_finite() && e.1.is_finite() && e.2.is_finite()) {
            return Err(SolveError::NonFinite {
                index: 0,
                frame: model.frame_at(self.goals[0].frame).name.clone(),
            });
        }
        Ok(e)
    }

    /// How a solve ends at the current forward kinematics, the one rule every solver applies:
    /// converged when every goal's error is finite and within tolerance, else unreachable when a
    /// target is out of reach ([`Problem::any_unreachable`]), else `stop` (why the iterations
    /// ended). Returns the status and the largest position and orientation errors, or an error
    /// like [`Problem::errors`]'s.
    pub fn classify(
        &self,
        model: &Model,
        ws: &Workspace,
        stop: Status,
    ) -> Result<(Status, Real, Real), KinematicsError> {
        self.check_fk(model, ws)?;
        Ok(self.classify_at(model, ws, stop))
    }

    /// [`Problem::classify`] for a workspace of the problem's model (the solvers).
    pub(crate) fn classify_at(
        &self,
        model: &Model,
        ws: &Workspace,
        stop: Status,
    ) -> (Status, Real, Real) {
        let (pe, oe, _) = self.errors_at(model, ws);
        let status = if self.converged(pe, oe) {
            Status::Converged
        } else if self.any_unreachable_at(ws) {
            Status::Unreachable
        } else if stop == Status::Converged {
            Status::Stalled
        } else {
            stop
        };
        (status, pe, oe)
    }

    /// Error of goal `i` at the current FK. Refused: a goal index out of range
    /// ([`KinematicsError::Goal`]), a workspace of another model, or a goal frame that is not the
    /// model's (a problem made for another model).
    pub fn goal_error(
        &self,
        model: &Model,
        ws: &Workspace,
        i: usize,
    ) -> Result<GoalError, KinematicsError> {
        let Some(g) = self.goals.get(i) else {
            return Err(KinematicsError::Goal {
                index: i,
                count: self.goals.len(),
            });
        };
        ws.check(model)?;
        model.frame_info(g.frame)?;
        Ok(self.goal_error_at(model, ws, i))
    }

    /// [`Problem::goal_error`] for a goal of the problem and a workspace of its model.
    pub(crate) fn goal_error_at(&self, model: &Model, ws: &Workspace, i: usize) -> GoalError {
        let g = &self.goals[i];
        let x = ws.frame_pose_at(model, g.frame);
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
    /// A workspace of another model, or a problem whose goal frames, chain pivots or relative
    /// tasks' frames are not `model`'s, is refused as an error.
    pub fn errors(
        &self,
        model: &Model,
        ws: &Workspace,
    ) -> Result<(Real, Real, Real), KinematicsError> {
        self.check_fk(model, ws)?;
        Ok(self.errors_at(model, ws))
    }

    /// [`Problem::errors`] for a workspace of the problem's model (the solvers' loops).
    pub(crate) fn errors_at(&self, model: &Model, ws: &Workspace) -> (Real, Real, Real) {
        let (mut p, mut o, mut cost) = (0.0 as Real, 0.0 as Real, 0.0);
        for i in 0..self.goals.len() {
            let e = self.goal_error_at(model, ws, i);
            let g = &self.goals[i];
            p = nan_max(p, e.position);
            o = nan_max(o, e.orientation);
            cost += (g.position_weight * e.position).powi(2)
                + (g.orientation_weight * e.orientation).powi(2);
        }
        // A relative task (a closed loop) is met like a goal.
        for t in &self.tasks {
            if let crate::task::AnyTask::Relative(r) = t {
                let (a, b) = r.error_at(model, ws);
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

/// Sum of link lengths along a chain: base origin -> each joint pivot -> effector origin, with
/// prismatic joints at their farthest (infinite through a free joint).
fn chain_reach(model: &Model, ws: &Workspace, c: &Chain) -> Real {
    let mut prev = ws.frame_position_at(model, c.base);
    let mut total = 0.0;
    for cj in &c.joints {
        // A turning base joint sits at the base: a pivot, its translation held.
        if c.base_joint == Some(cj.joint) {
            prev = ws.joint_pose_at(cj.joint).translation.vector;
            continue;
        }
        let x = ws.joint_pose_at(cj.joint);
        let p = x.translation.vector;
        total += (p - prev).norm();
        prev = p;
        let j = model.joint_at(cj.joint);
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
    total + (ws.frame_position_at(model, c.effector) - prev).norm()
}

/// The first moving joint of a chain and the smallest and largest distance from its pivot that
/// the chain's effector can take: rigid links between successive pivots (and to the effector),
/// so the largest is their sum and the smallest the longest link less the others (0 when
/// negative); a prismatic or free joint makes the span `[0, inf)`.
fn chain_span(model: &Model, ws: &Workspace, c: &Chain) -> (crate::model::JointId, Real, Real) {
    let first = c.joints[0].joint;
    let mut prev = ws.joint_pose_at(first).translation.vector;
    let (mut sum, mut longest) = (0.0 as Real, 0.0 as Real);
    let mut unbounded = false;
    for (k, cj) in c.joints.iter().enumerate() {
        let p = ws.joint_pose_at(cj.joint).translation.vector;
        if k > 0 {
            let l = (p - prev).norm();
            sum += l;
            longest = longest.max(l);
        }
        prev = p;
        // A free base joint's translation is held: it only turns, a pivot like a ball joint.
        if matches!(
            model.joint_at(cj.joint).kind,
            JointKind::Prismatic { .. } | JointKind::Free
        ) && c.base_joint != Some(cj.joint)
        {
            unbounded = true;
        }
    }
    let l = (ws.frame_position_at(model, c.effector) - prev).norm();
    sum += l;
    longest = longest.max(l);
    if unbounded {
        (first, 0.0, Real::INFINITY)
    } else {
        (first, (2.0 * longest - sum).max(0.0), sum)
    }
}
