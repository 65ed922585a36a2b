//! A full-body humanoid rig: different solvers for different body parts, composed in order.
//!
//! Like Maya HumanIK or Final IK's full-body solvers, a [`Rig`] runs ordered stages on a pose:
//!
//! 1. **pull**: goals with a `pull` that their limb cannot reach drag the hips toward them
//!    (floating root only; see [`PullAxes`]);
//! 2. **spine** (FABRIK, CCD or DLS): the chain from the `spine` role to the `chest` role, for a
//!    chest goal;
//! 3. **limbs**: two-bone legs and arms with a pole — an explicit point or direction, or
//!    automatic from the input pose so that a knee keeps pointing where it points — and the
//!    anatomical hinge (the knee and elbow bend one way only, within their flexion range);
//! 4. **look-at**: the neck and head turn so that the head faces a point, within an angle of the
//!    chest's forward direction, and the eyes follow within their own angle;
//! 5. an optional **whole-body** damped-least-squares pass over every goal at once, turning the
//!    joints from the hips out (the hips move only by the pull), with the pose prior as an extra
//!    task when one is given.
//!
//! Each goal ([`EffectorGoal`]) has a position and/or a rotation, each with a weight in [0, 1]
//! that blends the stage's correction with the input pose (0: untouched, 1: full), and a `pull`
//! in [0, 1]. Stages move only their own joints and update only their sub-trees with
//! [`forward_kinematics_subtree`](crate::kinematics::forward_kinematics_subtree); joint limits
//! ([`AnatomicalLimits`]) are applied softly (a stage never takes a joint farther outside its
//! limit than the input pose has it): the limb and look-at stages keep them by construction, and
//! the spine and whole-body stages give the cones to their solver as limits of its
//! [`Problem`](crate::solver::Problem), kept in every step. After the first solve, solving
//! allocates nothing.
//!
//! Each stage lives in its own file under `rig/stage/` with its build and its run; this module
//! composes them.
//!
//! The stage list comes from a [`RigDesc`] (code or a JSON file, see [`desc`]); [`Rig::humanoid`]
//! builds the default rig for any model whose layout [`HumanoidMap::detect`] recognises.
//!
//! ```
//! use sinew::io::bvh::{BvhOptions, load_bvh};
//! use sinew::kinematics::Workspace;
//! use sinew::math::Vec3;
//! use sinew::{humanoid::{Role, Side}, rig::Rig};
//! let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/bvh/games105_walk60.bvh");
//! let bvh = load_bvh(std::path::Path::new(path), &BvhOptions::default()).unwrap();
//! let mut rig = Rig::humanoid(&bvh.model).unwrap();
//! let mut q = bvh.clip.frames[0].clone();
//! let mut ws = Workspace::new(rig.model());
//! let target = Vec3::new(0.3, 1.1, 0.6);
//! rig.goal_mut(Role::Hand(Side::Left)).unwrap().position = Some(target);
//! let report = rig.solve(&mut ws, &mut q).unwrap();
//! assert!(report.position_error < 1e-6);
//! ```

pub mod desc;

pub use desc::{PoleDesc, PullAxes, RigDesc, RootMode, SpineSolver, StageDesc};

mod stage;

use crate::humanoid::{HumanoidError, HumanoidMap, Role, Side};
use crate::kinematics::{Workspace, fk_trusted};
use crate::limit::anatomical::{AnatomicalLimits, LimitPreset};
use crate::math::{Quat, Real, Vec3, angle_of, is_finite3};
use crate::model::{FrameId, JointId, JointKind, Model};
use crate::solver::SolveError;
use crate::task::Task;
use stage::limb::Limb;
use stage::look_at::LookAt;
use stage::spine::Spine;
use stage::whole_body::WholeBody;
use std::time::{Duration, Instant};

/// Errors in building or running a rig.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RigError {
    /// The humanoid map or a role name.
    #[error(transparent)]
    Humanoid(#[from] HumanoidError),
    /// The rig contradicts itself (two stages moving one joint, a stage after one whose effector
    /// it moves, pull with a fixed root, ...).
    #[error("contradictory rig: {0}")]
    Contradiction(String),
    /// Something the rig cannot do with this model (e.g. a limb joint that is not a ball joint).
    #[error("unsupported: {0}")]
    Unsupported(String),
    /// A goal with NaN numbers or a weight outside [0, 1].
    #[error("bad goal: {0}")]
    BadGoal(String),
    /// A malformed rig file.
    #[error("{0}")]
    File(String),
    /// A solver stage refused its problem.
    #[error(transparent)]
    Solve(#[from] SolveError),
    /// The anatomical limits do not fit a stage's problem.
    #[error(transparent)]
    Limit(#[from] crate::limit::LimitError),
    /// The configuration does not fit the model.
    #[error(transparent)]
    Config(#[from] crate::model::config::ConfigError),
}

/// A goal for one effector: a limb tip (hand, foot) or the chest.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EffectorGoal {
    /// World point the effector should reach [model units], if any.
    pub position: Option<Vec3>,
    /// World rotation the effector's joint (wrist, ankle, chest) should take, if any.
    pub rotation: Option<Quat>,
    /// Blend of the position correction, in [0, 1] (0: input pose, 1: on target). Default 1.
    pub position_weight: Real,
    /// Blend of the rotation correction, in [0, 1]. Default 1.
    pub rotation_weight: Real,
    /// How much an unreachable position target drags the hips, in [0, 1]. Default 0.
    pub pull: Real,
}

impl Default for EffectorGoal {
    fn default() -> Self {
        EffectorGoal {
            position: None,
            rotation: None,
            position_weight: 1.0,
            rotation_weight: 1.0,
            pull: 0.0,
        }
    }
}

impl EffectorGoal {
    /// A position goal with full weight.
    pub fn at(p: Vec3) -> Self {
        EffectorGoal {
            position: Some(p),
            ..Default::default()
        }
    }
    /// True when the goal asks for something (a target with a weight above zero).
    pub fn active(&self) -> bool {
        (self.position.is_some() && self.position_weight > 0.0)
            || (self.rotation.is_some() && self.rotation_weight > 0.0)
    }
    fn has_position(&self) -> bool {
        self.position.is_some() && self.position_weight > 0.0
    }
    fn has_rotation(&self) -> bool {
        self.rotation.is_some() && self.rotation_weight > 0.0
    }
    /// Checks the numbers; `what` names the goal in the error (built only on an error).
    fn check(&self, what: impl Fn() -> String) -> Result<(), RigError> {
        for (name, w) in [
            ("position_weight", self.position_weight),
            ("rotation_weight", self.rotation_weight),
            ("pull", self.pull),
        ] {
            if !(0.0..=1.0).contains(&w) {
                return Err(RigError::BadGoal(format!(
                    "{}: {name} must be in [0, 1], got {w}",
                    what()
                )));
            }
        }
        if let Some(p) = &self.position
            && !is_finite3(p)
        {
            return Err(RigError::BadGoal(format!(
                "{}: the position has a NaN or infinite number",
                what()
            )));
        }
        if let Some(r) = &self.rotation
            && !r.coords.iter().all(|c| c.is_finite())
        {
            return Err(RigError::BadGoal(format!(
                "{}: the rotation has a NaN or infinite number",
                what()
            )));
        }
        Ok(())
    }
}

/// What one solve did.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct RigReport {
    /// Largest distance of an active position goal's effector from its target [model units]
    /// (measured against the full target, whatever the weight).
    pub position_error: Real,
    /// Largest angle of an active rotation goal's joint from its target rotation [rad].
    pub rotation_error: Real,
    /// Angle between the head's forward axis and the direction to the look-at target [rad]
    /// (0 without a look-at target).
    pub look_at_error: Real,
    /// How far the pull moved the hips [model units].
    pub hips_offset: Vec3,
    /// Active goals whose target was out of reach.
    pub unreachable: usize,
    /// Iterations of the whole-body pass (0 when it did not run).
    pub whole_body_iterations: usize,
    /// Wall time of the solve.
    pub time: Duration,
}

#[derive(Copy, Clone, Debug, PartialEq)]
enum StageRef {
    Spine,
    Limb(usize),
    LookAt,
    WholeBody,
}

/// A full-body rig on one model. See the [module docs](self).
pub struct Rig {
    model: Model,
    map: HumanoidMap,
    limits: AnatomicalLimits,
    desc: RigDesc,
    up: Vec3,
    hips: JointId,
    order: Vec<StageRef>,
    limbs: Vec<Limb>,
    spine: Option<Spine>,
    look_at: Option<LookAt>,
    whole_body: Option<WholeBody>,
    pins: Vec<(FrameId, EffectorGoal)>,
    prior: Option<Box<dyn Task>>,
    scale: Real,
    warm_start: bool,
    last_whole_body_iterations: usize,
}

impl std::fmt::Debug for Rig {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Rig")
            .field("layout", &self.map.layout())
            .field("order", &self.order)
            .field(
                "limbs",
                &self.limbs.iter().map(|l| &l.name).collect::<Vec<_>>(),
            )
            .field("pins", &self.pins.len())
            .finish()
    }
}

impl Rig {
    /// The default rig ([`RigDesc::humanoid`]) with the layout detected from the joint names and
    /// the built-in limit preset.
    pub fn humanoid(model: &Model) -> Result<Rig, RigError> {
        let map = HumanoidMap::detect(model)?;
        let limits = AnatomicalLimits::new_at(model, &map, &LimitPreset::humanoid());
        Rig::new(model, map, limits, RigDesc::humanoid())
    }

    /// A rig on `model` from a map, limits and a description. Fails on unknown roles, joints
    /// that are not ball joints, and contradictory descriptions (see [`desc`]).
    pub fn new(
        model: &Model,
        map: HumanoidMap,
        limits: AnatomicalLimits,
        desc: RigDesc,
    ) -> Result<Rig, RigError> {
        map.validate(model)?;
        for (name, v) in [
            ("pull_keep_flex", desc.pull_keep_flex),
            ("pull_max_extension", desc.pull_max_extension),
            ("pull_min_flex", desc.pull_min_flex),
        ] {
            if !(0.0..=180.0).contains(&v) {
                return Err(RigError::File(format!(
                    "{name} must be in [0, 180] degrees, got {v}"
                )));
            }
        }
        let model = model.clone();
        let body = map.body_frame_at(&model);
        let hips = map.require(Role::Hips)?;
        let mut ws = Workspace::new(&model);
        fk_trusted(&model, &model.neutral(), &mut ws);
        let pos = |j: JointId| ws.joint_pose_at(j).translation.vector;
        // A length scale: the rest leg length (hip to ankle), for tolerances and weights.
        let scale = {
            let l = map
                .get(Role::Thigh(Side::Left))
                .zip(map.get(Role::Foot(Side::Left)));
            l.map(|(a, b)| (pos(a) - pos(b)).norm())
                .filter(|l| *l > 0.0)
                .unwrap_or(1.0)
        };
        let mut rig = Rig {
            up: crate::humanoid::nearest_axis(&body.up),
            hips,
            order: Vec::new(),
            limbs: Vec::new(),
            spine: None,
            look_at: None,
            whole_body: None,
            pins: Vec::new(),
            prior: None,
            scale,
            warm_start: true,
            last_whole_body_iterations: 0,
            map,
            limits,
            desc: desc.clone(),
            model,
        };
        // Which stage moves which joint, for the contradiction checks.
        let mut owner: Vec<Option<String>> = vec![None; rig.model.joints().len()];
        let mut effectors: Vec<(String, JointId)> = Vec::new();
        let n_stages = desc.stages.len();
        for (si, stage) in desc.stages.iter().enumerate() {
            let (label, moved, effs): (String, Vec<JointId>, Vec<JointId>) = match stage {
                StageDesc::Spine { solver, iterations } => {
                    if rig.spine.is_some() {
                        return Err(RigError::Contradiction("two spine stages".into()));
                    }
                    let spine = rig.build_spine(*solver, *iterations)?;
                    let moved = spine.joints.clone();
                    let eff = vec![spine.chest];
                    rig.spine = Some(spine);
                    rig.order.push(StageRef::Spine);
                    ("spine".into(), moved, eff)
                }
                StageDesc::Limb {
                    name,
                    upper,
                    mid,
                    tip,
                    pole,
                    soften,
                } => {
                    if rig.limbs.iter().any(|l| &l.name == name) {
                        return Err(RigError::Contradiction(format!(
                            "two limb stages are named '{name}'"
                        )));
                    }
                    let limb = rig.build_limb(name, upper, mid, tip, pole, *soften)?;
                    if rig.limbs.iter().any(|l| l.tip_role == limb.tip_role) {
                        return Err(RigError::Contradiction(format!(
                            "two limb stages end at '{}'",
                            limb.tip_role
                        )));
                    }
                    let moved = vec![limb.upper, limb.mid, limb.tip];
                    let eff = vec![limb.tip];
                    rig.order.push(StageRef::Limb(rig.limbs.len()));
                    rig.limbs.push(limb);
                    (format!("limb '{name}'"), moved, eff)
                }
                StageDesc::LookAt {
                    joints,
                    shares,
                    max_angle,
                    eyes,
                    eye_max_angle,
                } => {
                    if rig.look_at.is_some() {
                        return Err(RigError::Contradiction("two look-at stages".into()));
                    }
                    let la = rig.build_look_at(
                        joints,
                        shares,
                        *max_angle,
                        *eyes,
                        *eye_max_angle,
                        &body,
                    )?;
                    let mut moved = la.joints.clone();
                    moved.extend(la.eyes.iter().map(|e| e.0));
                    let eff = vec![la.head];
                    rig.look_at = Some(la);
                    rig.order.push(StageRef::LookAt);
                    ("look_at".into(), moved, eff)
                }
                StageDesc::WholeBody {
                    lambda,
                    iterations,
                    prior,
                } => {
                    if si + 1 != n_stages {
                        return Err(RigError::Contradiction(
                            "the whole_body stage must be the last stage".into(),
                        ));
                    }
                    if !(lambda.is_finite()
                        && *lambda > 0.0
                        && (1..=desc::MAX_ITERATIONS).contains(iterations))
                    {
                        return Err(RigError::File(format!(
                            "whole_body: lambda must be > 0 and iterations from 1 to {}, got \
                             {lambda} and {iterations}",
                            desc::MAX_ITERATIONS
                        )));
                    }
                    rig.whole_body = Some(rig.build_whole_body(*lambda, *iterations, *prior)?);
                    rig.order.push(StageRef::WholeBody);
                    continue;
                }
            };
            for &j in &moved {
                if let Some(o) = &owner[j.0] {
                    return Err(RigError::Contradiction(format!(
                        "joint '{}' is moved by both {o} and {label}",
                        rig.model.joint_at(j).name
                    )));
                }
                // A stage must not move the ancestors of an earlier stage's effector.
                for (earlier, e) in &effectors {
                    if rig.model.is_ancestor_or_self_at(j, *e) {
                        return Err(RigError::Contradiction(format!(
                            "{label} moves '{}', which carries the effector '{}' of the earlier {earlier}; list {label} first",
                            rig.model.joint_at(j).name,
                            rig.model.joint_at(*e).name
                        )));
                    }
                }
                owner[j.0] = Some(label.clone());
            }
            effectors.extend(effs.into_iter().map(|e| (label.clone(), e)));
        }
        if rig.order.is_empty() {
            return Err(RigError::Contradiction("the rig has no stages".into()));
        }
        Ok(rig)
    }

    /// A rig from a description file's text (JSON), with the detected map and the built-in
    /// limits.
    #[cfg(feature = "serde")]
    pub fn from_json(model: &Model, text: &str) -> Result<Rig, RigError> {
        let desc = RigDesc::from_json(text)?;
        let map = HumanoidMap::detect(model)?;
        let limits = AnatomicalLimits::new_at(model, &map, &LimitPreset::humanoid());
        Rig::new(model, map, limits, desc)
    }

    fn role(&self, name: &str) -> Result<(Role, JointId), RigError> {
        let r = Role::from_name(name)?;
        Ok((r, self.map.require(r)?))
    }

    /// The rig's model (a copy of the input model).
    pub fn model(&self) -> &Model {
        &self.model
    }
    /// The humanoid map.
    pub fn map(&self) -> &HumanoidMap {
        &self.map
    }
    /// The anatomical limits.
    pub fn limits(&self) -> &AnatomicalLimits {
        &self.limits
    }
    /// The description the rig was built from.
    pub fn desc(&self) -> &RigDesc {
        &self.desc
    }
    /// The world up axis used by vertical pull (default: the rest pose's up, rounded to the
    /// nearest coordinate axis).
    pub fn up(&self) -> Vec3 {
        self.up
    }
    /// Sets the world up axis (normalised; a zero or non-finite vector is refused).
    pub fn set_up(&mut self, up: Vec3) -> Result<(), RigError> {
        if !(is_finite3(&up) && up.norm() > 1e-12) {
            return Err(RigError::BadGoal(
                "up must be a finite, non-zero vector".into(),
            ));
        }
        self.up = up.normalize();
        Ok(())
    }
    /// The rest leg length (hip to ankle) [model units], the rig's length scale.
    pub fn scale(&self) -> Real {
        self.scale
    }
    /// The roles of the limb tips the rig has goals for, in stage order.
    pub fn limb_tips(&self) -> impl Iterator<Item = Role> + '_ {
        self.limbs.iter().map(|l| l.tip_role)
    }
    /// Joints of a limb (upper, middle, tip), by the tip's role.
    pub fn limb_joints(&self, tip: Role) -> Option<(JointId, JointId, JointId)> {
        self.limbs
            .iter()
            .find(|l| l.tip_role == tip)
            .map(|l| (l.upper, l.mid, l.tip))
    }
    /// The world flexion axis of a limb's middle joint in the pose of `ws` (unit), by the tip's
    /// role: a positive rotation of the lower bone about it flexes the limb (`None` for a tip
    /// without a hinged limb). A workspace of another model is refused
    /// ([`KinematicsError::Workspace`](crate::kinematics::KinematicsError::Workspace)).
    pub fn hinge_axis(
        &self,
        tip: Role,
        ws: &Workspace,
    ) -> Result<Option<Vec3>, crate::kinematics::KinematicsError> {
        ws.check(&self.model)?;
        Ok(self.limbs.iter().find(|l| l.tip_role == tip).and_then(|l| {
            let (k, _, _) = l.hinge?;
            Some(ws.placement_rotation_at(&self.model, l.mid) * k)
        }))
    }

    /// The goal of a limb tip (`Hand`, `Foot` roles) or of the chest (`Chest`, with a spine
    /// stage); `None` for other roles.
    pub fn goal_mut(&mut self, role: Role) -> Option<&mut EffectorGoal> {
        if role == Role::Chest {
            return self.spine.as_mut().map(|s| &mut s.goal);
        }
        self.limbs
            .iter_mut()
            .find(|l| l.tip_role == role)
            .map(|l| &mut l.goal)
    }
    /// The goal of a limb tip or the chest.
    pub fn goal(&self, role: Role) -> Option<&EffectorGoal> {
        if role == Role::Chest {
            return self.spine.as_ref().map(|s| &s.goal);
        }
        self.limbs
            .iter()
            .find(|l| l.tip_role == role)
            .map(|l| &l.goal)
    }
    /// Sets the frame whose origin a limb's position goal moves (default: the tip joint's own
    /// frame). The frame must move rigidly with the tip joint or one of its descendants (an End
    /// Site, a finger, a toe); the rig keeps those joints as they are. Without a rotation goal
    /// the limb is then solved out to that point (its flexion measured on the line from the
    /// middle joint to it). Rebuilds the whole-body pass when there is one (allocates; call
    /// outside the per-frame loop).
    pub fn set_effector(&mut self, tip: Role, frame: FrameId) -> Result<(), RigError> {
        let model = &self.model;
        let Some(i) = self.limbs.iter().position(|l| l.tip_role == tip) else {
            return Err(RigError::BadGoal(format!("no limb ends at '{tip}'")));
        };
        let ok = frame.0 < model.frames().len()
            && model
                .frame_joint_at(frame)
                .is_some_and(|j| model.is_ancestor_or_self_at(self.limbs[i].tip, j));
        if !ok {
            return Err(RigError::BadGoal(format!(
                "the effector of '{tip}' must be a frame on '{}' or below it",
                model.joint_at(self.limbs[i].tip).name
            )));
        }
        self.limbs[i].effector = frame;
        self.rebuild_whole_body()
    }
    /// Sets a limb's softening ratio in [0, 1] (1: off; see the limb stage's `soften` in
    /// [`desc`]).
    pub fn set_soften(&mut self, tip: Role, soften: Real) -> Result<(), RigError> {
        if !(0.0..=1.0).contains(&soften) {
            return Err(RigError::BadGoal(format!(
                "soften must be in [0, 1], got {soften}"
            )));
        }
        match self.limbs.iter_mut().find(|l| l.tip_role == tip) {
            Some(l) => {
                l.soften = soften;
                Ok(())
            }
            None => Err(RigError::BadGoal(format!("no limb ends at '{tip}'"))),
        }
    }

    /// The effector frame of a limb.
    pub fn effector(&self, tip: Role) -> Option<FrameId> {
        self.limbs
            .iter()
            .find(|l| l.tip_role == tip)
            .map(|l| l.effector)
    }

    /// Adds a position/rotation goal on any frame, served by the whole-body pass (which the rig
    /// must have). Returns its index for [`Rig::pin_mut`]. Allocates; call outside the
    /// per-frame loop.
    pub fn add_pin(&mut self, frame: FrameId) -> Result<usize, RigError> {
        let name = match self.model.frame_info(frame) {
            Ok(f) => f.name.clone(),
            Err(e) => return Err(RigError::BadGoal(e.to_string())),
        };
        if self.whole_body.is_none() {
            return Err(RigError::Contradiction(format!(
                "a goal on '{name}' needs a whole_body stage (only limb tips and the chest have their own stages)"
            )));
        }
        self.pins.push((frame, EffectorGoal::default()));
        self.rebuild_whole_body()?;
        Ok(self.pins.len() - 1)
    }
    /// The goal of a pin added with [`Rig::add_pin`].
    pub fn pin_mut(&mut self, i: usize) -> Option<&mut EffectorGoal> {
        self.pins.get_mut(i).map(|p| &mut p.1)
    }

    /// Gives the whole-body pass an extra residual task (a pose prior): used when the stage
    /// has `prior: true`.
    pub fn set_prior(&mut self, task: Box<dyn Task>) {
        self.prior = Some(task);
    }

    /// Turns warm starts of the iterative stages (spine, whole-body) on or off (default on): each
    /// starts from its input with the correction it made on the previous solve, which suits
    /// consecutive frames of a clip.
    pub fn set_warm_start(&mut self, on: bool) {
        self.warm_start = on;
        self.reset_warm_start();
    }
    /// Forgets the previous corrections (call when the next solve is not the next frame).
    pub fn reset_warm_start(&mut self) {
        if let Some(s) = &mut self.spine {
            s.warm.valid = false;
        }
        if let Some(w) = &mut self.whole_body {
            w.warm.valid = false;
        }
    }

    /// Sets the look-at target (a world point) and its weight in [0, 1]; `None` turns it off.
    pub fn set_look_at(&mut self, target: Option<Vec3>, weight: Real) {
        if let Some(la) = &mut self.look_at {
            la.target = target;
            la.weight = weight;
        }
    }

    /// Clears every goal (limbs, chest, look-at, pins).
    pub fn clear_goals(&mut self) {
        for l in &mut self.limbs {
            l.goal = EffectorGoal::default();
        }
        if let Some(s) = &mut self.spine {
            s.goal = EffectorGoal::default();
        }
        if let Some(la) = &mut self.look_at {
            la.target = None;
        }
        for p in &mut self.pins {
            p.1 = EffectorGoal::default();
        }
    }

    /// The position and rotation error of a limb's goal after the last solve ([model units],
    /// [rad]) and whether its target was reachable.
    pub fn limb_error(&self, tip: Role) -> Option<(Real, Real, bool)> {
        self.limbs
            .iter()
            .find(|l| l.tip_role == tip)
            .map(|l| (l.error.0, l.error.1, l.reached))
    }

    fn check_goals(&self) -> Result<(), RigError> {
        let fixed = self.desc.root == RootMode::Fixed;
        for l in &self.limbs {
            l.goal.check(|| format!("goal of '{}'", l.tip_role))?;
            if fixed && l.goal.pull > 0.0 {
                return Err(RigError::Contradiction(format!(
                    "the goal of '{}' has pull {} but the rig's root is fixed",
                    l.tip_role, l.goal.pull
                )));
            }
        }
        if let Some(s) = &self.spine {
            s.goal.check(|| "goal of 'chest'".to_string())?;
        }
        for (i, p) in self.pins.iter().enumerate() {
            p.1.check(|| format!("pin {i}"))?;
        }
        if let Some(la) = &self.look_at {
            if la.target.is_some_and(|t| !is_finite3(&t)) {
                return Err(RigError::BadGoal(
                    "the look-at target has a NaN or infinite number".into(),
                ));
            }
            if !(0.0..=1.0).contains(&la.weight) {
                return Err(RigError::BadGoal(format!(
                    "the look-at weight must be in [0, 1], got {}",
                    la.weight
                )));
            }
        }
        if self.limbs.iter().any(|l| l.goal.pull > 0.0)
            && !matches!(self.model.joint_at(self.hips).kind, JointKind::Free)
        {
            return Err(RigError::Contradiction(format!(
                "a goal pulls the hips, but the hips joint '{}' is not a floating joint",
                self.model.joint_at(self.hips).name
            )));
        }
        Ok(())
    }

    /// Solves every stage in order on `q` (the input pose, length nq), which is updated in place;
    /// `ws` holds the forward kinematics of the result. `Err` only for bad goals or a
    /// configuration that does not fit the model.
    pub fn solve(&mut self, ws: &mut Workspace, q: &mut [Real]) -> Result<RigReport, RigError> {
        let start = Instant::now();
        self.check_goals()?;
        self.model.check_config_exact(q)?;
        if ws.world_from_joint.len() != self.model.joints().len() {
            return Err(RigError::BadGoal(format!(
                "the workspace is sized for {} joints, the model has {}",
                ws.world_from_joint.len(),
                self.model.joints().len()
            )));
        }
        fk_trusted(&self.model, q, ws);
        self.last_whole_body_iterations = 0;
        let hips_offset = self.pull(ws, q);
        for k in 0..self.order.len() {
            match self.order[k] {
                StageRef::Spine => self.spine_stage(ws, q)?,
                StageRef::Limb(i) => self.limb_stage(i, ws, q),
                StageRef::LookAt => self.look_at_stage(ws, q),
                StageRef::WholeBody => self.whole_body_stage(ws, q)?,
            }
        }
        // Errors of the final pose.
        let mut report = RigReport {
            hips_offset,
            whole_body_iterations: self.last_whole_body_iterations,
            ..RigReport::default()
        };
        for l in &mut self.limbs {
            let (pe, re) = goal_error(&self.model, ws, l.effector, l.tip, &l.goal);
            l.error = (pe, re);
            if l.goal.active() {
                report.position_error = report.position_error.max(pe);
                report.rotation_error = report.rotation_error.max(re);
                if !l.reached {
                    report.unreachable += 1;
                }
            }
        }
        if let Some(s) = &mut self.spine {
            let f = self.model.joint_frame_at(s.chest);
            let (pe, re) = goal_error(&self.model, ws, f, s.chest, &s.goal);
            s.error = (pe, re);
            if s.goal.active() {
                report.position_error = report.position_error.max(pe);
                report.rotation_error = report.rotation_error.max(re);
            }
        }
        for (f, g) in &self.pins {
            if g.active() {
                let j = self.model.frame_joint_at(*f).unwrap_or(self.hips);
                let (pe, re) = goal_error(&self.model, ws, *f, j, g);
                report.position_error = report.position_error.max(pe);
                report.rotation_error = report.rotation_error.max(re);
            }
        }
        if let Some(la) = &mut self.look_at {
            la.error = match la.target {
                Some(t) if la.weight > 0.0 => {
                    let x = ws.joint_pose_at(la.head);
                    let f = x.rotation * la.head_forward;
                    let d = t - x.translation.vector;
                    if d.norm() > 0.0 { f.angle(&d) } else { 0.0 }
                }
                _ => 0.0,
            };
            report.look_at_error = la.error;
        }
        report.time = start.elapsed();
        Ok(report)
    }
}

/// Position and rotation error of a goal on `frame` (rotation of `joint`).
fn goal_error(
    model: &Model,
    ws: &Workspace,
    frame: FrameId,
    joint: JointId,
    g: &EffectorGoal,
) -> (Real, Real) {
    let pe = match g.position.filter(|_| g.has_position()) {
        Some(t) => (ws.frame_position_at(model, frame) - t).norm(),
        None => 0.0,
    };
    let re = match g.rotation.filter(|_| g.has_rotation()) {
        Some(r) => angle_of(&(r * ws.joint_pose_at(joint).rotation.inverse())),
        None => 0.0,
    };
    (pe, re)
}
