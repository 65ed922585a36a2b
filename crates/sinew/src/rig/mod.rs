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
//! [`forward_kinematics_subtree`]; joint limits ([`AnatomicalLimits`]) are applied softly (a stage
//! never takes a joint farther outside its limit than the input pose has it). After the first
//! solve, solving allocates nothing.
//!
//! The stage list comes from a [`RigDesc`] (code or a JSON file, see [`desc`]); [`Rig::humanoid`]
//! builds the default rig for any model whose layout [`HumanoidMap::detect`] recognises.
//!
//! ```
//! use sinew::io::bvh::{BvhOptions, load_bvh};
//! use sinew::kinematics::Workspace;
//! use sinew::math::Vec3;
//! use sinew::rig::{Rig, humanoid::{Role, Side}};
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
pub mod humanoid;
pub mod limits;

pub use desc::{PoleDesc, PullAxes, RigDesc, RootMode, SpineSolver, StageDesc};

use crate::config::{quat_at, set_quat};
use crate::kinematics::{Workspace, forward_kinematics, forward_kinematics_subtree};
use crate::math::{Quat, Real, Vec3, angle_of, is_finite3};
use crate::model::{FrameId, JointId, JointKind, Model};
use crate::solver::analytic::{
    any_perpendicular, rotation_between, scale_rotation, soften_distance,
};
use crate::solver::ccd::Ccd;
use crate::solver::fabrik::Fabrik;
use crate::solver::{
    BaseHold, Differential, Goal, Problem, SolveError, SolveOptions, Solver, StepRule, Target,
};
use crate::task::Task;
use humanoid::{HumanoidError, HumanoidMap, Role, Side};
use limits::{AnatomicalLimits, JointAnatomy, LimitPreset, project_cone_soft};
use nalgebra as na;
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
    /// The configuration does not fit the model.
    #[error(transparent)]
    Config(#[from] crate::config::ConfigError),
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

/// The world pose of a joint's placement frame: its parent's world rotation times its placement
/// rotation.
#[inline]
fn placement_world(model: &Model, ws: &Workspace, j: JointId) -> Quat {
    let joint = model.joint(j);
    match joint.parent {
        Some(p) => ws.world_from_joint[p.0].rotation * joint.parent_from_joint.rotation,
        None => joint.parent_from_joint.rotation,
    }
}

/// The local rotation of a ball or free joint.
#[inline]
fn local_rotation(model: &Model, q: &[Real], j: JointId) -> Quat {
    let joint = model.joint(j);
    match joint.kind {
        JointKind::Spherical => quat_at(q, joint.q_index),
        JointKind::Free => quat_at(q, joint.q_index + 3),
        _ => Quat::identity(),
    }
}

/// Writes the local rotation of a ball or free joint.
#[inline]
fn write_rotation(model: &Model, q: &mut [Real], j: JointId, r: &Quat) {
    let joint = model.joint(j);
    let r = Quat::new_normalize(r.into_inner());
    match joint.kind {
        JointKind::Spherical => set_quat(q, joint.q_index, &r),
        JointKind::Free => set_quat(q, joint.q_index + 3, &r),
        _ => {}
    }
}

/// `from` turned toward `to` by the fraction `w` along the shortest arc.
#[inline]
fn blend_rotation(from: &Quat, to: &Quat, w: Real) -> Quat {
    if w >= 1.0 {
        return *to;
    }
    if w <= 0.0 {
        return *from;
    }
    scale_rotation(&(to * from.inverse()), w) * from
}

#[inline]
fn smoothstep(lo: Real, hi: Real, x: Real) -> Real {
    let t = ((x - lo) / (hi - lo)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// A ball-joint check shared by the stages.
fn require_ball(model: &Model, j: JointId, what: &str) -> Result<(), RigError> {
    match model.joint(j).kind {
        JointKind::Spherical | JointKind::Free => Ok(()),
        ref k => Err(RigError::Unsupported(format!(
            "{what}: joint '{}' is {}; the rig turns ball joints (load BVH files without the revolute Euler view)",
            model.joint(j).name,
            k.name()
        ))),
    }
}

#[derive(Clone, Debug)]
enum Pole {
    Auto,
    Point(Vec3),
    Direction(Vec3),
}

#[derive(Clone, Debug)]
struct Limb {
    name: String,
    tip_role: Role,
    upper: JointId,
    mid: JointId,
    tip: JointId,
    effector: FrameId,
    hinge: Option<(Vec3, Real, Real)>,
    pole: Pole,
    soften: Real,
    goal: EffectorGoal,
    error: (Real, Real),
    reached: bool,
}

/// Geometry of one two-bone solve (world): corrections to pre-multiply on the upper joint's world
/// rotation and on the middle joint's (in the input pose's frame).
struct LimbSolution {
    r_upper: Quat,
    r_mid: Quat,
    reached: bool,
}

/// Smallest and largest root–tip distance of a limb with flexion in `[lo, hi]`: upper bone `l1`,
/// the lower bone's in-plane length `l2p` (turning with the flexion) and its fixed off-plane
/// length `l2o`.
fn flex_distance_range(l1: Real, l2p: Real, lo: Real, hi: Real, l2o: Real) -> (Real, Real) {
    let d = |phi: Real| {
        (l1 * l1 + l2p * l2p + l2o * l2o + 2.0 * l1 * l2p * phi.cos())
            .max(0.0)
            .sqrt()
    };
    let nearest_zero = 0.0f64.clamp(lo, hi);
    let far = if lo.abs() > hi.abs() { lo } else { hi };
    (
        d(far.clamp(-std::f64::consts::PI, std::f64::consts::PI)),
        d(nearest_zero),
    )
}

/// A limb's lower bone against its hinge: the flexion axis made normal to the upper bone (`kp`),
/// the in-plane flexion direction `e1 = kp × u`, the lower bone's off-plane sine `s` and in-plane
/// cosine `cs`, and its in-plane flexion angle `theta` [rad].
struct HingeGeometry {
    kp: Vec3,
    e1: Vec3,
    s: Real,
    cs: Real,
    theta: Real,
}

impl HingeGeometry {
    fn new(uh: &Vec3, wh: &Vec3, k: &Vec3) -> Self {
        let kp = k - uh * uh.dot(k);
        let kp = if kp.norm() > 1e-9 {
            kp.normalize()
        } else {
            any_perpendicular(uh)
        };
        let e1 = kp.cross(uh);
        let s = wh.dot(&kp).clamp(-1.0, 1.0);
        HingeGeometry {
            kp,
            e1,
            s,
            cs: (1.0 - s * s).max(0.0).sqrt(),
            theta: wh.dot(&e1).atan2(wh.dot(uh)),
        }
    }
    /// The lower bone's direction at in-plane flexion `theta`, its off-plane part kept.
    fn lower(&self, uh: &Vec3, theta: Real) -> Vec3 {
        (uh * theta.cos() + self.e1 * theta.sin()) * self.cs + self.kp * self.s
    }
}

/// What sets a limb's swivel about the root–target line.
#[derive(Clone, Copy, Debug)]
enum Swivel {
    /// The middle joint lies toward the world direction `dir` from the root; the swivel fades out
    /// when the direction's part off the root–target line is small against `scale` (its natural
    /// length).
    Pole { dir: Vec3, scale: Real },
    /// The hinge's flexion axis keeps its direction about the root–target line: the limb keeps
    /// bending the way the input pose bends it, and a limb already on its target is left as it
    /// is (so solving from the last solution changes nothing). Needs a hinge; without one the
    /// limb does not swivel.
    KeepHinge,
}

/// The two-bone solve. `a`, `b`, `c`: root, middle, tip pivots; `t`: tip target; `hinge`: world
/// flexion axis and range; `swivel`: what turns the limb about the root–target line.
fn solve_limb(
    a: &Vec3,
    b: &Vec3,
    c: &Vec3,
    t: &Vec3,
    hinge: Option<(Vec3, Real, Real)>,
    swivel: &Swivel,
    soften: Real,
) -> LimbSolution {
    let (u, w) = (b - a, c - b);
    let (l1, l2) = (u.norm(), w.norm());
    let total = l1 + l2;
    let none = LimbSolution {
        r_upper: Quat::identity(),
        r_mid: Quat::identity(),
        reached: false,
    };
    if total.is_nan() || total <= 0.0 || l1 <= 1e-9 * total || l2 <= 1e-9 * total {
        // A single bone: point it at the target.
        let r = rotation_between(&(c - a), &(t - a));
        let reached = ((t - a).norm() - (c - a).norm()).abs() <= 1e-9 * total.max(1e-300);
        return LimbSolution {
            r_upper: r,
            reached,
            ..none
        };
    }
    let (uh, wh) = (u / l1, w / l2);
    let m = uh.cross(&wh);
    let mn = m.norm();
    let at = t - a;
    let d_raw = at.norm();
    // The flexion with cosine `c`, on the anatomical (positive) side, within [lo, hi]. (Taking
    // the negative root when the input is bent backward would flip the bend from frame to frame
    // as the input crosses straight.)
    let pick = |c: Real, lo: Real, hi: Real| -> Real { c.clamp(-1.0, 1.0).acos().clamp(lo, hi) };
    let wh_new = match hinge {
        Some((k, lo, hi)) => {
            // The flexion is the lower bone's angle from the upper bone within the hinge plane
            // (normal to the flexion axis); the part of the lower bone off that plane (a knee's
            // slight sideways give in the capture) is kept as it is, so only the flexion changes
            // and a nearly straight limb does not wobble (unless the target needs the limb
            // straighter than that part allows, below).
            let mut g = HingeGeometry::new(&uh, &wh, &k);
            let (lo, hi) = (lo.min(g.theta), hi.max(g.theta));
            let (d_min, d_max) = flex_distance_range(l1, l2 * g.cs, lo, hi, l2 * g.s);
            // The limb's full reach has the lower bone in the hinge plane. A target beyond the
            // reach with the off-plane part kept, but within the full reach, takes just as much
            // of the off-plane part away as it needs (continuously in the distance, none at
            // `d_max`), at the flexion nearest to straight.
            let c_straight = 0.0f64.clamp(lo, hi).cos();
            let reach = if c_straight > 1e-9 {
                flex_distance_range(l1, l2, lo, hi, 0.0).1
            } else {
                d_max
            };
            let d = soften_distance(d_raw, reach, soften).clamp(d_min, reach);
            if d > d_max {
                let cs =
                    ((d * d - l1 * l1 - l2 * l2) / (2.0 * l1 * l2 * c_straight)).clamp(g.cs, 1.0);
                g.cs = cs;
                g.s = g.s.signum() * (1.0 - cs * cs).max(0.0).sqrt();
            }
            let c = (d * d - l1 * l1 - l2 * l2) / (2.0 * l1 * l2 * g.cs.max(1e-12));
            let theta = pick(c, lo, hi);
            g.lower(&uh, theta)
        }
        None => {
            let n = if mn > 1e-9 {
                m / mn
            } else {
                // A straight limb bends in the plane of the pole.
                let pole = match swivel {
                    Swivel::Pole { dir, .. } => *dir,
                    Swivel::KeepHinge => Vec3::zeros(),
                };
                let pp = pole - uh * uh.dot(&pole);
                if pp.norm() > 1e-12 {
                    pp.normalize().cross(&uh)
                } else {
                    any_perpendicular(&uh)
                }
            };
            let (d_min, d_max) = flex_distance_range(l1, l2, 0.0, std::f64::consts::PI, 0.0);
            let d = soften_distance(d_raw, d_max, soften).clamp(d_min, d_max);
            let c = (d * d - l1 * l1 - l2 * l2) / (2.0 * l1 * l2);
            let phi = pick(c, 0.0, std::f64::consts::PI);
            uh * phi.cos() + n.cross(&uh) * phi.sin()
        }
    };
    let r_mid = rotation_between(&wh, &wh_new);
    let c1 = b + wh_new * l2;
    let d_new = (c1 - a).norm();
    let t_reach = if d_raw > 1e-12 * total {
        a + at * (d_new / d_raw)
    } else {
        c1
    };
    let r1 = rotation_between(&(c1 - a), &(t_reach - a));
    // Swivel about the root–target line so that the middle joint lies toward the pole (or the
    // hinge axis keeps its direction). The swivel toward a pole is ill-defined when the limb is
    // nearly straight or the pole nearly on the line (the angle between two almost-zero
    // vectors), and then hardly moves the tip: it fades out there, leaving the smallest
    // rotation, so a nearly straight knee does not spin.
    let e = t_reach - a;
    let en = e.norm();
    let mut r_upper = r1;
    if en > 1e-12 * total {
        let e = e / en;
        // The angle from `from` to `to` about `e`, both taken off the line.
        let about_e = |from: &Vec3, to: &Vec3| {
            let (fp, tp) = (from - e * e.dot(from), to - e * e.dot(to));
            (e.dot(&fp.cross(&tp)).atan2(fp.dot(&tp)), fp, tp)
        };
        let phi = match (swivel, hinge) {
            (Swivel::Pole { dir, scale }, _) => {
                let (phi, mp, pp) = about_e(&(r1 * u), dir);
                phi * smoothstep(0.02, 0.1, mp.norm() / l1)
                    * smoothstep(0.02, 0.1, pp.norm() / scale.max(1e-300))
            }
            // The hinge axis turns with the upper joint; a unit vector normal to the upper bone
            // and (but for the lower bone's off-plane part) to the root–tip line, it lies well
            // off the line.
            (Swivel::KeepHinge, Some((k, _, _))) => {
                let (phi, kn, ko) = about_e(&(r1 * k), &k);
                phi * smoothstep(0.02, 0.1, kn.norm().min(ko.norm()))
            }
            (Swivel::KeepHinge, None) => 0.0,
        };
        if phi != 0.0 {
            r_upper = Quat::from_axis_angle(&na::Unit::new_unchecked(e), phi) * r1;
        }
    }
    LimbSolution {
        r_upper,
        r_mid,
        reached: (t_reach - t).norm() <= 1e-9 * total,
    }
}

/// Warm start of an iterative stage: the correction it made on the last solve (local rotation
/// of each of its joints relative to its input), applied to the next input before solving.
#[derive(Clone, Debug, Default)]
struct Warm {
    corr: Vec<Quat>,
    valid: bool,
}

impl Warm {
    fn new(n: usize) -> Self {
        Warm {
            corr: vec![Quat::identity(); n],
            valid: false,
        }
    }
    /// Starts from the last correction (when there is one and warm starts are on).
    fn apply(&self, model: &Model, q: &mut [Real], joints: &[JointId], before: &[Quat], on: bool) {
        if !(on && self.valid) {
            return;
        }
        for (k, &j) in joints.iter().enumerate() {
            write_rotation(model, q, j, &(before[k] * self.corr[k]));
        }
    }
    /// Records the correction of this solve.
    fn record(&mut self, model: &Model, q: &[Real], joints: &[JointId], before: &[Quat]) {
        for (k, &j) in joints.iter().enumerate() {
            self.corr[k] = before[k].inverse() * local_rotation(model, q, j);
        }
        self.valid = true;
    }
}

#[derive(Debug)]
enum SpineImpl {
    Dls(Box<Differential>),
    Ccd(Ccd),
    Fabrik(Fabrik),
}

#[derive(Debug)]
struct Spine {
    joints: Vec<JointId>,
    chest: JointId,
    solver: SpineImpl,
    problem: Problem,
    goal: EffectorGoal,
    length: Real,
    before: Vec<Quat>,
    warm: Warm,
    keep: Vec<Real>,
    error: (Real, Real),
}

#[derive(Clone, Debug)]
struct LookAt {
    joints: Vec<JointId>,
    shares: Vec<Real>,
    head: JointId,
    head_forward: Vec3,
    chest: JointId,
    chest_forward: Vec3,
    max_angle: Real,
    eyes: Vec<(JointId, Vec3)>,
    eye_max_angle: Real,
    target: Option<Vec3>,
    weight: Real,
    error: Real,
}

#[derive(Copy, Clone, Debug, PartialEq)]
enum Slot {
    Limb(usize),
    Chest,
    Head,
    Pin(usize),
}

struct WholeBody {
    solver: Differential,
    problem: Problem,
    slots: Vec<Slot>,
    joints: Vec<JointId>,
    before: Vec<Quat>,
    warm: Warm,
    keep: Vec<Real>,
    use_prior: bool,
    length: Real,
}

impl std::fmt::Debug for WholeBody {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("WholeBody")
            .field("slots", &self.slots)
            .field("joints", &self.joints.len())
            .finish()
    }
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
        let limits = AnatomicalLimits::new(model, &map, &LimitPreset::humanoid());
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
        let body = map.body_frame(&model);
        let hips = map.require(Role::Hips)?;
        let mut ws = Workspace::new(&model);
        forward_kinematics(&model, &model.neutral(), &mut ws);
        let pos = |j: JointId| ws.joint_pose(j).translation.vector;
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
            up: humanoid::nearest_axis(&body.up),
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
                    let limb = rig.build_limb(name, upper, mid, tip, pole, *soften, &body)?;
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
                        rig.model.joint(j).name
                    )));
                }
                // A stage must not move the ancestors of an earlier stage's effector.
                for (earlier, e) in &effectors {
                    if rig.model.is_ancestor_or_self(j, *e) {
                        return Err(RigError::Contradiction(format!(
                            "{label} moves '{}', which carries the effector '{}' of the earlier {earlier}; list {label} first",
                            rig.model.joint(j).name,
                            rig.model.joint(*e).name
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
        let limits = AnatomicalLimits::new(model, &map, &LimitPreset::humanoid());
        Rig::new(model, map, limits, desc)
    }

    fn role(&self, name: &str) -> Result<(Role, JointId), RigError> {
        let r = Role::from_name(name)?;
        Ok((r, self.map.require(r)?))
    }

    #[allow(clippy::too_many_arguments)]
    fn build_limb(
        &self,
        name: &str,
        upper: &str,
        mid: &str,
        tip: &str,
        pole: &PoleDesc,
        soften: Real,
        _body: &humanoid::BodyFrame,
    ) -> Result<Limb, RigError> {
        let model = &self.model;
        let (_, u) = self.role(upper)?;
        let (_, m) = self.role(mid)?;
        let (tip_role, t) = self.role(tip)?;
        let chain_ok =
            u != m && m != t && model.is_ancestor_or_self(u, m) && model.is_ancestor_or_self(m, t);
        if !chain_ok {
            return Err(RigError::Contradiction(format!(
                "limb '{name}': '{upper}' ({}), '{mid}' ({}) and '{tip}' ({}) are not a chain down the joint tree",
                model.joint(u).name,
                model.joint(m).name,
                model.joint(t).name
            )));
        }
        for (j, r) in [(u, upper), (m, mid), (t, tip)] {
            require_ball(model, j, &format!("limb '{name}', role '{r}'"))?;
        }
        if !(0.0..=1.0).contains(&soften) {
            return Err(RigError::File(format!(
                "limb '{name}': soften must be in [0, 1], got {soften}"
            )));
        }
        let hinge = match self.limits.get(m) {
            Some(JointAnatomy::Hinge {
                axis,
                flex_min,
                flex_max,
            }) => Some((*axis, *flex_min, *flex_max)),
            _ => None,
        };
        let finite = |v: &[Real; 3]| v.iter().all(|x| x.is_finite());
        let pole = match pole {
            PoleDesc::Auto => Pole::Auto,
            PoleDesc::Point(p) if finite(p) => Pole::Point(Vec3::new(p[0], p[1], p[2])),
            PoleDesc::Direction(p) if finite(p) && p.iter().any(|x| *x != 0.0) => {
                Pole::Direction(Vec3::new(p[0], p[1], p[2]))
            }
            _ => {
                return Err(RigError::File(format!(
                    "limb '{name}': the pole needs finite numbers (and a non-zero direction)"
                )));
            }
        };
        Ok(Limb {
            name: name.to_string(),
            tip_role,
            upper: u,
            mid: m,
            tip: t,
            effector: model.joint_frame(t),
            hinge,
            pole,
            soften,
            goal: EffectorGoal::default(),
            error: (0.0, 0.0),
            reached: true,
        })
    }

    fn build_spine(&self, solver: SpineSolver, iterations: usize) -> Result<Spine, RigError> {
        let model = &self.model;
        let joints = self.map.spine_joints(model);
        let chest = self.map.require(Role::Chest)?;
        if joints.is_empty() {
            return Err(RigError::Contradiction(
                "the spine stage needs the chest to lie below the spine joint".into(),
            ));
        }
        for &j in &joints {
            require_ball(model, j, "spine stage")?;
        }
        if !(1..=desc::MAX_ITERATIONS).contains(&iterations) {
            return Err(RigError::File(format!(
                "spine: iterations must be from 1 to {}, got {iterations}",
                desc::MAX_ITERATIONS
            )));
        }
        let base = model.joint_frame(self.hips);
        let mut ws = Workspace::new(model);
        forward_kinematics(model, &model.neutral(), &mut ws);
        let length = (ws.joint_pose(chest).translation.vector
            - ws.joint_pose(self.hips).translation.vector)
            .norm()
            .max(1e-6 * self.scale)
            .max(1e-12);
        let chest_pose = ws.joint_pose(chest);
        let mut goal = Goal::new(model.joint_frame(chest), Target::Pose(*chest_pose));
        goal.position_weight = 1.0 / length;
        let options = SolveOptions {
            position_tolerance: 1e-5 * length,
            orientation_tolerance: 1e-5,
            max_iterations: iterations,
            ..SolveOptions::default()
        };
        // The hips' frame is held whole: the spine turns from the joint above them.
        let problem = Problem::with_base_hold(model, base, vec![goal], options, BaseHold::Pose)?;
        let solver = match solver {
            SpineSolver::Dls => {
                SpineImpl::Dls(Box::new(Differential::new(StepRule::Dls { lambda: 0.05 })))
            }
            SpineSolver::Ccd => SpineImpl::Ccd(Ccd::new()),
            SpineSolver::Fabrik => SpineImpl::Fabrik(Fabrik::new()),
        };
        Ok(Spine {
            before: vec![Quat::identity(); joints.len()],
            warm: Warm::new(joints.len()),
            keep: Vec::with_capacity(model.nq()),
            joints,
            chest,
            solver,
            problem,
            goal: EffectorGoal::default(),
            length,
            error: (0.0, 0.0),
        })
    }

    fn build_look_at(
        &self,
        joints: &[String],
        shares: &[Real],
        max_angle: Real,
        eyes: bool,
        eye_max_angle: Real,
        body: &humanoid::BodyFrame,
    ) -> Result<LookAt, RigError> {
        let model = &self.model;
        let head = self.map.require(Role::Head)?;
        let chest = self.map.require(Role::Chest)?;
        let list: Vec<JointId> = if joints.is_empty() {
            self.map.neck_joints(model)
        } else {
            let mut v = Vec::with_capacity(joints.len());
            for r in joints {
                v.push(self.role(r)?.1);
            }
            v
        };
        if list.last() != Some(&head) {
            return Err(RigError::Contradiction(
                "look_at: the joint list must end with the head".into(),
            ));
        }
        for w in list.windows(2) {
            if !(w[0] != w[1] && model.is_ancestor_or_self(w[0], w[1])) {
                return Err(RigError::Contradiction(format!(
                    "look_at: '{}' is not above '{}'",
                    model.joint(w[0]).name,
                    model.joint(w[1]).name
                )));
            }
        }
        if list.contains(&chest) {
            return Err(RigError::Contradiction(
                "look_at: the chest is the reference of the look-at limit and cannot turn with the head".into(),
            ));
        }
        for &j in &list {
            require_ball(model, j, "look_at")?;
        }
        let shares: Vec<Real> = if shares.is_empty() {
            let n = list.len();
            if n == 1 {
                vec![1.0]
            } else {
                let rest = 0.5 / (n - 1) as Real;
                (0..n)
                    .map(|i| if i + 1 == n { 0.5 } else { rest })
                    .collect()
            }
        } else {
            if shares.len() != list.len()
                || shares.iter().any(|s| !(s.is_finite() && *s >= 0.0))
                || shares.iter().sum::<Real>() <= 0.0
            {
                return Err(RigError::File(format!(
                    "look_at: need one non-negative share per joint ({} joints, {} shares)",
                    list.len(),
                    shares.len()
                )));
            }
            let s: Real = shares.iter().sum();
            shares.iter().map(|x| x / s).collect()
        };
        for (n, v) in [("max_angle", max_angle), ("eye_max_angle", eye_max_angle)] {
            if !(0.0..=180.0).contains(&v) {
                return Err(RigError::File(format!(
                    "look_at: {n} must be in [0, 180] degrees, got {v}"
                )));
            }
        }
        let mut ws = Workspace::new(model);
        forward_kinematics(model, &model.neutral(), &mut ws);
        let fwd = |j: JointId| ws.joint_pose(j).rotation.inverse() * body.forward;
        let eyes = if eyes {
            Side::BOTH
                .iter()
                .filter_map(|s| self.map.get(Role::Eye(*s)))
                .filter(|&e| require_ball(model, e, "look_at eyes").is_ok())
                .map(|e| (e, fwd(e)))
                .collect()
        } else {
            Vec::new()
        };
        Ok(LookAt {
            head_forward: fwd(head),
            chest_forward: fwd(chest),
            joints: list,
            shares,
            head,
            chest,
            max_angle: max_angle.to_radians(),
            eyes,
            eye_max_angle: eye_max_angle.to_radians(),
            target: None,
            weight: 1.0,
            error: 0.0,
        })
    }

    fn build_whole_body(
        &self,
        lambda: Real,
        iterations: usize,
        prior: bool,
    ) -> Result<WholeBody, RigError> {
        let model = &self.model;
        // The hips move only by the pull stage: the whole-body pass turns the joints from the
        // hips out, so the body's core does not swing to serve a goal the limbs can reach.
        let base = model.joint_frame(self.hips);
        let mut ws = Workspace::new(model);
        forward_kinematics(model, &model.neutral(), &mut ws);
        let mut goals = Vec::new();
        let mut slots = Vec::new();
        let pose_goal = |f: FrameId| Goal::new(f, Target::Pose(ws.frame_pose(model, f)));
        for (i, l) in self.limbs.iter().enumerate() {
            goals.push(pose_goal(l.effector));
            slots.push(Slot::Limb(i));
        }
        if let Some(s) = &self.spine {
            goals.push(pose_goal(model.joint_frame(s.chest)));
            slots.push(Slot::Chest);
        }
        if let Some(la) = &self.look_at {
            let f = model.joint_frame(la.head);
            goals.push(Goal::new(
                f,
                Target::Aim {
                    axis: la.head_forward,
                    point: ws.frame_position(model, f)
                        + ws.joint_pose(la.head).rotation * la.head_forward,
                },
            ));
            slots.push(Slot::Head);
        }
        for (k, (f, _)) in self.pins.iter().enumerate() {
            goals.push(pose_goal(*f));
            slots.push(Slot::Pin(k));
        }
        // With a prior the pass is not done when the goals are met (they usually are, by the
        // analytic stages): it runs until the prior's pull stalls.
        let tolerance = if prior { 1e-300 } else { 1e-5 };
        let options = SolveOptions {
            position_tolerance: tolerance * self.scale,
            orientation_tolerance: tolerance,
            max_iterations: iterations,
            stall_window: 3,
            stall_ratio: 1e-4,
            ..SolveOptions::default()
        };
        // The hips' frame is held whole (their rotation is the pull stage's).
        let problem = Problem::with_base_hold(model, base, goals, options, BaseHold::Pose)?;
        let mut joints: Vec<JointId> = Vec::new();
        for c in problem.chains() {
            for cj in &c.joints {
                if !joints.contains(&cj.joint) {
                    joints.push(cj.joint);
                }
            }
        }
        joints.sort();
        let mut solver = Differential::new(StepRule::Dls { lambda });
        solver.max_step = 0.2;
        Ok(WholeBody {
            solver,
            problem,
            slots,
            before: vec![Quat::identity(); joints.len()],
            warm: Warm::new(joints.len()),
            keep: Vec::with_capacity(model.nq()),
            joints,
            use_prior: prior,
            length: self.scale,
        })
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
    /// role: a positive rotation of the lower bone about it flexes the limb.
    pub fn hinge_axis(&self, tip: Role, ws: &Workspace) -> Option<Vec3> {
        let l = self.limbs.iter().find(|l| l.tip_role == tip)?;
        let (k, _, _) = l.hinge?;
        Some(placement_world(&self.model, ws, l.mid) * k)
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
                .frame_joint(frame)
                .is_some_and(|j| model.is_ancestor_or_self(self.limbs[i].tip, j));
        if !ok {
            return Err(RigError::BadGoal(format!(
                "the effector of '{tip}' must be a frame on '{}' or below it",
                model.joint(self.limbs[i].tip).name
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
        if self.whole_body.is_none() {
            return Err(RigError::Contradiction(format!(
                "a goal on '{}' needs a whole_body stage (only limb tips and the chest have their own stages)",
                self.model.frame_info(frame).name
            )));
        }
        if frame.0 >= self.model.frames().len() {
            return Err(RigError::BadGoal("frame id out of range".into()));
        }
        self.pins.push((frame, EffectorGoal::default()));
        self.rebuild_whole_body()?;
        Ok(self.pins.len() - 1)
    }
    /// The goal of a pin added with [`Rig::add_pin`].
    pub fn pin_mut(&mut self, i: usize) -> Option<&mut EffectorGoal> {
        self.pins.get_mut(i).map(|p| &mut p.1)
    }

    fn rebuild_whole_body(&mut self) -> Result<(), RigError> {
        if let Some(wb) = &self.whole_body {
            let lambda = match wb.solver.rule {
                StepRule::Dls { lambda } => lambda,
                _ => 0.05,
            };
            let it = wb.problem.options.max_iterations;
            let prior = wb.use_prior;
            self.whole_body = Some(self.build_whole_body(lambda, it, prior)?);
        }
        Ok(())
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
            && !matches!(self.model.joint(self.hips).kind, JointKind::Free)
        {
            return Err(RigError::Contradiction(format!(
                "a goal pulls the hips, but the hips joint '{}' is not a floating joint",
                self.model.joint(self.hips).name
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
        check_config_exact(&self.model, q)?;
        if ws.world_from_joint.len() != self.model.joints().len() {
            return Err(RigError::BadGoal(format!(
                "the workspace is sized for {} joints, the model has {}",
                ws.world_from_joint.len(),
                self.model.joints().len()
            )));
        }
        forward_kinematics(&self.model, q, ws);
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
            let f = self.model.joint_frame(s.chest);
            let (pe, re) = goal_error(&self.model, ws, f, s.chest, &s.goal);
            s.error = (pe, re);
            if s.goal.active() {
                report.position_error = report.position_error.max(pe);
                report.rotation_error = report.rotation_error.max(re);
            }
        }
        for (f, g) in &self.pins {
            if g.active() {
                let j = self.model.frame_joint(*f).unwrap_or(self.hips);
                let (pe, re) = goal_error(&self.model, ws, *f, j, g);
                report.position_error = report.position_error.max(pe);
                report.rotation_error = report.rotation_error.max(re);
            }
        }
        if let Some(la) = &mut self.look_at {
            la.error = match la.target {
                Some(t) if la.weight > 0.0 => {
                    let x = ws.joint_pose(la.head);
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

    /// The tip target of a limb for its effector's position target, given the tip's predicted
    /// world rotation.
    fn tip_target(&self, l: &Limb, ws: &Workspace, t: &Vec3, tip_rotation: &Quat) -> Vec3 {
        if l.effector == self.model.joint_frame(l.tip) {
            return *t;
        }
        let x = ws.joint_pose(l.tip);
        let offset = ws.frame_position(&self.model, l.effector) - x.translation.vector;
        t - (tip_rotation * x.rotation.inverse()) * offset
    }

    /// The root–tip distance a pulling limb may extend to before the hips move [model units]: the
    /// distance at the input flexion clamped to `[pull_min_flex, pull_keep_flex]`, but not more
    /// than `pull_max_extension` below the input flexion (and within the flexion range).
    fn limb_reach(&self, l: &Limb, ws: &Workspace) -> Real {
        let a = ws.joint_pose(l.upper).translation.vector;
        let b = ws.joint_pose(l.mid).translation.vector;
        let c = ws.joint_pose(l.tip).translation.vector;
        let (l1, l2) = ((b - a).norm(), (c - b).norm());
        let keep = self.desc.pull_keep_flex.to_radians();
        let ext = self.desc.pull_max_extension.to_radians();
        let (u, w) = ((b - a).normalize(), (c - b).normalize());
        let (phi, lo, l2p, l2o) = match l.hinge {
            Some((k, lo, _)) => {
                let kw = placement_world(&self.model, ws, l.mid) * k;
                let g = HingeGeometry::new(&u, &w, &kw);
                (g.theta, lo, l2 * g.cs, l2 * g.s)
            }
            None => (u.dot(&w).clamp(-1.0, 1.0).acos(), 0.0, l2, 0.0),
        };
        let min_flex = self.desc.pull_min_flex.to_radians();
        let phi = phi.clamp(min_flex.min(keep), keep).max(phi - ext).max(lo);
        (l1 * l1 + l2p * l2p + l2o * l2o + 2.0 * l1 * l2p * phi.cos())
            .max(0.0)
            .sqrt()
    }

    /// The pull stage: moves the hips toward unreachable pulling goals. Returns the offset.
    fn pull(&mut self, ws: &mut Workspace, q: &mut [Real]) -> Vec3 {
        let mut delta = Vec3::zeros();
        if self.desc.root == RootMode::Fixed
            || !self
                .limbs
                .iter()
                .any(|l| l.goal.pull > 0.0 && l.goal.has_position())
        {
            return delta;
        }
        let vertical = self.desc.pull_axes == PullAxes::Vertical;
        for _ in 0..12 {
            let mut sum = Vec3::zeros();
            let mut weight = 0.0;
            for l in &self.limbs {
                let g = &l.goal;
                let Some(t) = g
                    .position
                    .filter(|_| g.pull > 0.0 && g.position_weight > 0.0)
                else {
                    continue;
                };
                let x = ws.joint_pose(l.tip);
                let predicted = match g.rotation {
                    Some(r) if g.rotation_weight >= 1.0 => r,
                    _ => x.rotation,
                };
                let t_tip = self.tip_target(l, ws, &t, &predicted);
                let c = x.translation.vector;
                let t_eff = c + (t_tip - c) * g.position_weight;
                let a = ws.joint_pose(l.upper).translation.vector + delta;
                let reach = self.limb_reach(l, ws) * (1.0 - 1e-6);
                let e = t_eff - a;
                let dist = e.norm();
                weight += g.pull;
                if dist > reach {
                    sum += e * (g.pull * (dist - reach) / dist);
                }
            }
            if vertical {
                sum = self.up * self.up.dot(&sum);
            }
            let step = sum / weight.max(1.0);
            delta += step;
            if step.norm() <= 1e-12 * self.scale {
                break;
            }
        }
        if delta.norm() > 0.0 {
            let joint = self.model.joint(self.hips);
            if let JointKind::Free = joint.kind {
                let p = placement_world(&self.model, ws, self.hips);
                let local = p.inverse() * delta;
                let i = joint.q_index;
                for k in 0..3 {
                    q[i + k] += local[k];
                }
                forward_kinematics_subtree(&self.model, q, ws, self.hips);
            }
        }
        delta
    }

    fn limb_stage(&mut self, i: usize, ws: &mut Workspace, q: &mut [Real]) {
        let model = &self.model;
        let l = &self.limbs[i];
        let g = l.goal;
        if !g.active() {
            self.limbs[i].reached = true;
            return;
        }
        let (xu, xm, xt) = (
            *ws.joint_pose(l.upper),
            *ws.joint_pose(l.mid),
            *ws.joint_pose(l.tip),
        );
        let (a, b, c) = (
            xu.translation.vector,
            xm.translation.vector,
            xt.translation.vector,
        );
        let (wu, wm, wt) = (xu.rotation, xm.rotation, xt.rotation);
        let (pu, pm, pt) = (
            placement_world(model, ws, l.upper),
            placement_world(model, ws, l.mid),
            placement_world(model, ws, l.tip),
        );
        let hinge = l.hinge.map(|(k, lo, hi)| (pm * k, lo, hi));
        let swivel = match l.pole {
            Pole::Point(p) => Swivel::Pole {
                dir: p - a,
                scale: (p - a).norm(),
            },
            Pole::Direction(d) => Swivel::Pole {
                dir: d,
                scale: d.norm(),
            },
            // With a hinge, the limb keeps bending the way it bends (measured on the hinge axis,
            // which a straight limb has too); without one, its middle joint keeps lying off the
            // root–tip line where it lies.
            Pole::Auto if hinge.is_some() => Swivel::KeepHinge,
            Pole::Auto => {
                let ac = c - a;
                let n2 = ac.norm_squared();
                let bend = if n2 > 0.0 {
                    (b - a) - ac * ((b - a).dot(&ac) / n2)
                } else {
                    Vec3::zeros()
                };
                Swivel::Pole {
                    dir: bend,
                    scale: (b - a).norm(),
                }
            }
        };
        let wp = if g.has_position() {
            g.position_weight
        } else {
            0.0
        };
        let wr = if g.has_rotation() {
            g.rotation_weight
        } else {
            0.0
        };
        let follow_of = |ru: &Quat, rm: &Quat| ru * rm * wt;
        let final_tip = |follow: &Quat| match g.rotation {
            Some(r) if wr > 0.0 => blend_rotation(follow, &r, wr),
            _ => *follow,
        };
        let mut r_up = Quat::identity();
        let mut r_mid = Quat::identity();
        let mut reached = true;
        if let Some(t) = g.position.filter(|_| wp > 0.0) {
            let offset_effector = l.effector != model.joint_frame(l.tip);
            // An effector off the tip joint whose rotation follows the limb is rigid on the lower
            // bone: solve the limb out to the effector point directly. With a rotation goal the
            // offset turns with the goal's blend: iterate to the fixed point.
            let rigid = offset_effector && wr == 0.0;
            let c_eff = if rigid {
                ws.frame_position(model, l.effector)
            } else {
                c
            };
            let mut predicted = final_tip(&wt);
            let mut last = Vec3::repeat(Real::INFINITY);
            for _ in 0..if offset_effector && !rigid { 12 } else { 1 } {
                let t_tip = if rigid {
                    t
                } else {
                    self.tip_target(l, ws, &t, &predicted)
                };
                if (t_tip - last).norm() <= 1e-12 * self.scale {
                    break;
                }
                last = t_tip;
                let s = solve_limb(&a, &b, &c_eff, &t_tip, hinge, &swivel, l.soften);
                reached = s.reached;
                r_up = scale_rotation(&s.r_upper, wp);
                r_mid = scale_rotation(&s.r_mid, wp);
                predicted = final_tip(&follow_of(&r_up, &r_mid));
            }
        }
        // Upper joint, softly limited.
        let lu_old = pu.inverse() * wu;
        let mut lu = pu.inverse() * (r_up * wu);
        if let Some(lim) = self.limits.get(l.upper) {
            lu = project_cone_soft(lim, &lu, &lu_old);
        }
        let applied_up = pu * lu * wu.inverse();
        // A limit that changed the upper joint's turn leaves the target unreached.
        if angle_of(&(applied_up * r_up.inverse())) > 1e-9 {
            reached = false;
        }
        // Middle joint: its placement turns with the upper joint.
        let pm_new = applied_up * pm;
        let lm = pm_new.inverse() * (applied_up * r_mid * wm);
        let applied_mid = pm_new * lm * wm.inverse();
        // Tip joint: follows the lower bone, blended toward the goal's rotation, softly limited.
        let pt_new = applied_mid * pt;
        let lt_old = pt.inverse() * wt;
        let mut lt = pt_new.inverse() * final_tip(&(applied_mid * wt));
        if let Some(lim) = self.limits.get(l.tip) {
            lt = project_cone_soft(lim, &lt, &lt_old);
        }
        let (upper, mid, tip) = (l.upper, l.mid, l.tip);
        write_rotation(model, q, upper, &lu);
        write_rotation(model, q, mid, &lm);
        write_rotation(model, q, tip, &lt);
        forward_kinematics_subtree(model, q, ws, upper);
        self.limbs[i].reached = reached;
    }

    fn spine_stage(&mut self, ws: &mut Workspace, q: &mut [Real]) -> Result<(), RigError> {
        let model = &self.model;
        let Some(s) = self.spine.as_mut() else {
            return Ok(());
        };
        let g = s.goal;
        if !g.active() {
            s.warm.valid = false;
            return Ok(());
        }
        let x = *ws.joint_pose(s.chest);
        let p = x.translation.vector;
        let pos = match g.position.filter(|_| g.has_position()) {
            Some(t) => p + (t - p) * g.position_weight,
            None => p,
        };
        let rot = match g.rotation.filter(|_| g.has_rotation()) {
            Some(r) => blend_rotation(&x.rotation, &r, g.rotation_weight),
            None => x.rotation,
        };
        for (k, &j) in s.joints.iter().enumerate() {
            s.before[k] = local_rotation(model, q, j);
        }
        s.warm
            .apply(model, q, &s.joints, &s.before, self.warm_start);
        let (hp, hr) = (g.has_position(), g.has_rotation());
        match &mut s.solver {
            SpineImpl::Dls(_) => {
                s.problem.set_target(
                    0,
                    Target::Pose(crate::math::Iso3::from_parts(pos.into(), rot)),
                )?;
                s.problem.set_weights(
                    0,
                    if hp { 1.0 / s.length } else { 0.0 },
                    if hr { 1.0 } else { 0.0 },
                )?;
            }
            _ => {
                let t = match (hp, hr) {
                    (true, true) => Target::Pose(crate::math::Iso3::from_parts(pos.into(), rot)),
                    (true, false) => Target::Position(pos),
                    _ => Target::Orientation(rot),
                };
                s.problem.set_target(0, t)?;
                s.problem.set_weights(0, 1.0 / s.length, 1.0)?;
            }
        }
        let problem = &s.problem;
        match &mut s.solver {
            SpineImpl::Dls(d) => solve_keeping_others(model, &s.joints, &mut s.keep, q, |q| {
                d.solve(model, problem, ws, q)
            })?,
            SpineImpl::Ccd(c) => solve_keeping_others(model, &s.joints, &mut s.keep, q, |q| {
                c.solve(model, problem, ws, q)
            })?,
            SpineImpl::Fabrik(f) => solve_keeping_others(model, &s.joints, &mut s.keep, q, |q| {
                f.solve(model, problem, ws, q)
            })?,
        };
        for (k, &j) in s.joints.iter().enumerate() {
            if let Some(lim) = self.limits.get(j) {
                let r = local_rotation(model, q, j);
                let c = project_cone_soft(lim, &r, &s.before[k]);
                if angle_of(&(c * r.inverse())) > 1e-12 {
                    write_rotation(model, q, j, &c);
                }
            }
        }
        // After the restored coordinates and the limits: bring the sub-tree up to date.
        forward_kinematics_subtree(model, q, ws, s.joints[0]);
        s.warm.record(model, q, &s.joints, &s.before);
        Ok(())
    }

    fn look_at_stage(&mut self, ws: &mut Workspace, q: &mut [Real]) {
        let model = &self.model;
        let Some(la) = self.look_at.as_ref() else {
            return;
        };
        let Some(target) = la.target.filter(|_| la.weight > 0.0) else {
            return;
        };
        let w = la.weight;
        // Two passes: the second corrects for the head pivot moving with the neck.
        for pass in 0..2 {
            let xh = ws.joint_pose(la.head);
            let h = xh.translation.vector;
            let d = target - h;
            if d.norm() <= 1e-12 * self.scale {
                return;
            }
            let mut dir = d.normalize();
            // Keep the head within max_angle of the chest's forward direction.
            let cf = ws.joint_pose(la.chest).rotation * la.chest_forward;
            let ang = cf.angle(&dir);
            if ang > la.max_angle {
                let r = rotation_between(&cf, &dir);
                dir = scale_rotation(&r, la.max_angle / ang) * cf;
            }
            let f0 = xh.rotation * la.head_forward;
            let total = scale_rotation(
                &rotation_between(&f0, &dir),
                if pass == 0 { w } else { 1.0 },
            );
            if pass == 1 && w < 1.0 {
                break;
            }
            let mut k = Quat::identity();
            let n = la.joints.len();
            let joints = if pass == 0 {
                &la.joints[..]
            } else {
                &la.joints[n - 1..]
            };
            let mut spent = 0.0;
            for (idx, &j) in joints.iter().enumerate() {
                let share = if pass == 0 { la.shares[idx] } else { 1.0 };
                let last = idx + 1 == joints.len();
                let wj = ws.joint_pose(j).rotation;
                let pj = placement_world(model, ws, j);
                // The head's forward after the corrections so far.
                let c = if last {
                    rotation_between(&(k * f0), &(total * f0))
                } else {
                    spent += share;
                    let want = scale_rotation(&total, spent);
                    want * k.inverse()
                };
                let old = pj.inverse() * wj;
                let mut local = (k * pj).inverse() * (c * k * wj);
                if let Some(lim) = self.limits.get(j) {
                    local = project_cone_soft(lim, &local, &old);
                }
                write_rotation(model, q, j, &local);
                k = (k * pj) * local * wj.inverse();
            }
            forward_kinematics_subtree(model, q, ws, joints[0]);
        }
        // Eyes.
        let hf = ws.joint_pose(la.head).rotation * la.head_forward;
        for &(e, fwd) in &la.eyes {
            let x = ws.joint_pose(e);
            let d = target - x.translation.vector;
            if d.norm() <= 1e-12 * self.scale {
                continue;
            }
            let mut dir = d.normalize();
            let ang = hf.angle(&dir);
            if ang > la.eye_max_angle {
                let r = rotation_between(&hf, &dir);
                dir = scale_rotation(&r, la.eye_max_angle / ang) * hf;
            }
            let f0 = x.rotation * fwd;
            let c = scale_rotation(&rotation_between(&f0, &dir), w);
            let pj = placement_world(model, ws, e);
            let old = pj.inverse() * x.rotation;
            let mut local = pj.inverse() * (c * x.rotation);
            if let Some(lim) = self.limits.get(e) {
                local = project_cone_soft(lim, &local, &old);
            }
            write_rotation(model, q, e, &local);
            forward_kinematics_subtree(model, q, ws, e);
        }
    }

    fn whole_body_stage(&mut self, ws: &mut Workspace, q: &mut [Real]) -> Result<(), RigError> {
        let model = &self.model;
        let Some(wb) = self.whole_body.as_mut() else {
            return Ok(());
        };
        // With a prior the pass runs on every frame (switching it on and off with the goals would
        // make the pose jump); without one, only when some goal is active.
        let any = (wb.use_prior && self.prior.is_some())
            || self.limbs.iter().any(|l| l.goal.active())
            || self.spine.as_ref().is_some_and(|s| s.goal.active())
            || self.pins.iter().any(|p| p.1.active());
        if !any {
            wb.warm.valid = false;
            return Ok(());
        }
        for (i, slot) in wb.slots.iter().enumerate() {
            let (frame, goal) = match *slot {
                Slot::Limb(k) => (self.limbs[k].effector, self.limbs[k].goal),
                Slot::Chest => {
                    let s = self.spine.as_ref().expect("a chest slot has a spine");
                    (model.joint_frame(s.chest), s.goal)
                }
                Slot::Pin(k) => self.pins[k],
                Slot::Head => {
                    let la = self.look_at.as_ref().expect("a head slot has a look-at");
                    match la.target.filter(|_| la.weight > 0.0) {
                        Some(t) => {
                            wb.problem.set_target(
                                i,
                                Target::Aim {
                                    axis: la.head_forward,
                                    point: t,
                                },
                            )?;
                            wb.problem.set_weights(i, 0.0, la.weight)?;
                        }
                        None => {
                            // No look-at: aim where the head already looks (no error, no
                            // weight).
                            let x = ws.joint_pose(la.head);
                            wb.problem.set_target(
                                i,
                                Target::Aim {
                                    axis: la.head_forward,
                                    point: x.translation.vector + x.rotation * la.head_forward,
                                },
                            )?;
                            wb.problem.set_weights(i, 0.0, 0.0)?;
                        }
                    }
                    continue;
                }
            };
            let x = ws.frame_pose(model, frame);
            let j = model.frame_joint(frame);
            let jr = j
                .map(|j| ws.joint_pose(j).rotation)
                .unwrap_or_else(Quat::identity);
            let p = goal
                .position
                .filter(|_| goal.has_position())
                .unwrap_or(x.translation.vector);
            // The goal's rotation is of the joint; the frame carries its own fixed offset.
            let r = match goal.rotation.filter(|_| goal.has_rotation()) {
                Some(r) => r * (jr.inverse() * x.rotation),
                None => x.rotation,
            };
            wb.problem
                .set_target(i, Target::Pose(crate::math::Iso3::from_parts(p.into(), r)))?;
            wb.problem.set_weights(
                i,
                if goal.has_position() {
                    goal.position_weight / wb.length
                } else {
                    0.0
                },
                if goal.has_rotation() {
                    goal.rotation_weight
                } else {
                    0.0
                },
            )?;
        }
        for (k, &j) in wb.joints.iter().enumerate() {
            wb.before[k] = local_rotation(model, q, j);
        }
        wb.warm
            .apply(model, q, &wb.joints, &wb.before, self.warm_start);
        let prior = if wb.use_prior {
            self.prior.take()
        } else {
            None
        };
        if let Some(p) = prior {
            wb.solver.tasks.push(p);
        }
        let (solver, problem) = (&mut wb.solver, &wb.problem);
        let mut iterations = 0;
        let result = solve_keeping_others(model, &wb.joints, &mut wb.keep, q, |q| {
            let r = solver.solve(model, problem, ws, q)?;
            iterations = r.iterations;
            Ok(r)
        });
        self.last_whole_body_iterations = iterations;
        if wb.use_prior
            && let Some(p) = wb.solver.tasks.pop()
        {
            self.prior = Some(p);
        }
        result?;
        for (k, &j) in wb.joints.iter().enumerate() {
            if let Some(lim @ JointAnatomy::Cone { .. }) = self.limits.get(j) {
                let r = local_rotation(model, q, j);
                let c = project_cone_soft(lim, &r, &wb.before[k]);
                if angle_of(&(c * r.inverse())) > 1e-12 {
                    write_rotation(model, q, j, &c);
                }
            }
        }
        forward_kinematics(model, q, ws);
        wb.warm.record(model, q, &wb.joints, &wb.before);
        Ok(())
    }
}

/// Checks a configuration like [`Model::check_config`] (length, finite values, unit
/// quaternions to 1e-6) without renormalising it, so joints the rig does not move keep their
/// values bit for bit.
fn check_config_exact(model: &Model, q: &[Real]) -> Result<(), crate::config::ConfigError> {
    use crate::config::ConfigError;
    if q.len() != model.nq() {
        return Err(ConfigError::Length {
            expected: model.nq(),
            found: q.len(),
        });
    }
    for j in model.joints() {
        for index in j.q_index..j.q_index + j.kind.nq() {
            if !q[index].is_finite() {
                return Err(ConfigError::NotFinite {
                    index,
                    joint: j.name.clone(),
                });
            }
        }
        let qi = match j.kind {
            JointKind::Spherical => j.q_index,
            JointKind::Free => j.q_index + 3,
            _ => continue,
        };
        let norm = q[qi..qi + 4].iter().map(|x| x * x).sum::<Real>().sqrt();
        if (norm - 1.0).abs() > 1e-6 {
            return Err(ConfigError::NotUnit {
                joint: j.name.clone(),
                norm,
            });
        }
    }
    Ok(())
}

/// Runs a library solver on `q` and puts back every coordinate outside `joints` exactly as it
/// was (the solvers renormalise every quaternion of the configuration they check).
fn solve_keeping_others(
    model: &Model,
    joints: &[JointId],
    keep: &mut Vec<Real>,
    q: &mut [Real],
    solve: impl FnOnce(&mut [Real]) -> Result<crate::solver::SolveReport, SolveError>,
) -> Result<(), SolveError> {
    keep.clear();
    keep.extend_from_slice(q);
    solve(q)?;
    let mut next = 0;
    let mut sorted = true;
    for w in joints.windows(2) {
        sorted &= w[0].0 < w[1].0;
    }
    for (i, j) in model.joints().iter().enumerate() {
        let inside = if sorted {
            while next < joints.len() && joints[next].0 < i {
                next += 1;
            }
            next < joints.len() && joints[next].0 == i
        } else {
            joints.contains(&JointId(i))
        };
        if !inside {
            let r = j.q_index..j.q_index + j.kind.nq();
            q[r.clone()].copy_from_slice(&keep[r]);
        }
    }
    Ok(())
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
        Some(t) => (ws.frame_position(model, frame) - t).norm(),
        None => 0.0,
    };
    let re = match g.rotation.filter(|_| g.has_rotation()) {
        Some(r) => angle_of(&(r * ws.joint_pose(joint).rotation.inverse())),
        None => 0.0,
    };
    (pe, re)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limb_solution_reaches_within_range() {
        let a = Vec3::zeros();
        let b = Vec3::new(0.0, -0.4, 0.02);
        let c = Vec3::new(0.0, -0.8, 0.0);
        let k = Vec3::x();
        for t in [
            Vec3::new(0.1, -0.6, 0.1),
            Vec3::new(0.0, -0.3, -0.2),
            Vec3::new(0.2, -0.5, 0.3),
        ] {
            let pole = Swivel::Pole {
                dir: Vec3::z(),
                scale: 1.0,
            };
            let s = solve_limb(&a, &b, &c, &t, Some((k, 0.0, 2.7)), &pole, 1.0);
            let b1 = s.r_upper * b;
            let c1 = b1 + s.r_upper * s.r_mid * (c - b);
            assert!(s.reached);
            assert!((c1 - t).norm() < 1e-9, "{t} -> {c1}");
            // Bent the right way: the knee lies forward (+z) of the hip–ankle line.
            let ac = c1 - a;
            let off = b1 - ac * (b1.dot(&ac) / ac.norm_squared());
            assert!(off.z > 0.0, "knee at {b1} for {t}");
        }
    }

    /// A bent limb whose lower bone leans off the hinge plane (normal x): hip at the origin,
    /// knee 0.4 below, ankle bent back and to the side.
    fn leaning_limb() -> (Vec3, Vec3, Vec3, Vec3) {
        let a = Vec3::zeros();
        let b = Vec3::new(0.0, -0.4, 0.0);
        let c = b + Vec3::new(0.03, -0.38, -0.1).normalize() * 0.4;
        (a, b, c, Vec3::x())
    }

    #[test]
    fn keeping_the_hinge_leaves_a_limb_on_its_target_as_it_is() {
        let (a, b, c, k) = leaning_limb();
        let s = solve_limb(&a, &b, &c, &c, Some((k, 0.0, 2.7)), &Swivel::KeepHinge, 1.0);
        assert!(s.reached);
        assert!(angle_of(&s.r_upper) < 1e-12, "{:?}", s.r_upper);
        assert!(angle_of(&s.r_mid) < 1e-12, "{:?}", s.r_mid);
        // Solved again and again from its own result toward targets it reached, the limb stays:
        // no swivel piles up.
        let t = Vec3::new(0.05, -0.7, -0.2);
        let s = solve_limb(&a, &b, &c, &t, Some((k, 0.0, 2.7)), &Swivel::KeepHinge, 1.0);
        let (b1, c1) = (s.r_upper * b, s.r_upper * b + s.r_upper * s.r_mid * (c - b));
        assert!(s.reached && (c1 - t).norm() < 1e-9);
        let k1 = s.r_upper * k;
        let again = solve_limb(
            &a,
            &b1,
            &c1,
            &t,
            Some((k1, 0.0, 2.7)),
            &Swivel::KeepHinge,
            1.0,
        );
        assert!(angle_of(&again.r_upper) < 1e-9 && angle_of(&again.r_mid) < 1e-9);
    }

    #[test]
    fn a_target_needing_a_straighter_limb_than_its_sideways_lean_allows_is_reached() {
        let (a, b, c, k) = leaning_limb();
        // Beyond the reach with the lean kept, within the reach of a straight limb.
        let lean = (c - b).normalize().x;
        let kept = (0.16 + 0.16 + 2.0 * 0.16 * (1.0 - lean * lean).sqrt()).sqrt();
        for d in [kept + 1e-4, 0.5 * (kept + 0.8), 0.8 - 1e-9] {
            let t = Vec3::new(0.0, -d, 0.0);
            let s = solve_limb(&a, &b, &c, &t, Some((k, 0.0, 2.7)), &Swivel::KeepHinge, 1.0);
            let c1 = s.r_upper * b + s.r_upper * s.r_mid * (c - b);
            assert!(s.reached, "{d}");
            assert!((c1 - t).norm() < 1e-9, "{d}: {c1}");
        }
        // Within the kept lean's reach the lean stays.
        let t = Vec3::new(0.0, -(kept - 0.05), 0.0);
        let s = solve_limb(&a, &b, &c, &t, Some((k, 0.0, 2.7)), &Swivel::KeepHinge, 1.0);
        let w = s.r_upper * s.r_mid * (c - b).normalize();
        assert!(((s.r_upper * k).dot(&w) - lean).abs() < 1e-9);
    }

    #[test]
    fn out_of_range_targets_stretch_toward_them() {
        let a = Vec3::zeros();
        let b = Vec3::new(0.0, -0.4, 0.02);
        let c = Vec3::new(0.0, -0.8, 0.0);
        let t = Vec3::new(0.0, -2.0, 0.0);
        let s = solve_limb(
            &a,
            &b,
            &c,
            &t,
            Some((Vec3::x(), 0.0, 2.7)),
            &Swivel::Pole {
                dir: Vec3::z(),
                scale: 1.0,
            },
            1.0,
        );
        assert!(!s.reached);
        let c1 = s.r_upper * b + s.r_upper * s.r_mid * (c - b);
        assert!((c1.normalize() - t.normalize()).norm() < 1e-9);
    }
}
