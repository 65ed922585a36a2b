//! Whole-clip editing with the full-body rig: world pins, the GAMES-105 relative hand pin, foot
//! locking and ground planes. Frames are solved in order; joints outside every edited chain keep
//! their values.
//!
//! - **Pins** ([`PinSpec`]): a joint (or End Site) held at a world point on some frames
//!   ([`FrameSet`], 0-based, ranges inclusive), or — the GAMES-105 lab task — at a horizontal
//!   offset in the hips' heading frame and an absolute height ([`PinTarget::Relative`]). A pin on a
//!   hand or foot (or a joint or End Site below one) is served by that limb's two-bone stage and
//!   may drag the hips when out of reach (pull 1); a pin on the hips moves the root; any other
//!   joint is served by the whole-body pass. Pins ease in and out outside their frames over
//!   [`EditSpec::blend`] seconds, or longer when the target is far from where the clip has the
//!   joint (easing then moves it at most [`EditSpec::correction_speed`] faster), so nothing
//!   pops.
//! - **Foot locking** ([`EditSpec::lock_feet`]): contacts are detected on the clip
//!   ([`super::contacts`]). While a foot rests, it is held by the point that landed first (heel
//!   or toe) where that point landed — horizontally; its height follows the clip's, so a heel that
//!   starts to rise keeps rising — and the other point, once it lands, where it lands (the foot
//!   turning about the first); when the holding point lifts and the other still rests, the other
//!   takes over where it is and the foot's turn eases back to the clip's rotation, pivoting about
//!   it. Before and after, the foot follows the clip's own path shifted and turned by the
//!   correction, which eases out over [`EditSpec::blend`] seconds (longer when it is large, see
//!   [`EditSpec::correction_speed`] and [`EditSpec::correction_turn_speed`]), so the swinging foot
//!   is never dragged ahead. Foot goals pull the hips down (along the up axis) when a leg cannot
//!   reach.
//! - **Ground** ([`Ground`]): a height or a plane `a x + b y + c z + d = 0`; contact pins are put
//!   on it (each point at its height above the clip's own floor plus its rest clearance above
//!   the sole), instead of floating above or sinking into it. A ground implies foot locking.

use super::contacts::{
    ContactParams, ContactParamsError, FootPoint, PointContacts, detect_contacts_at,
    point_clearance_at,
};
use super::{Plane, PlaneError, estimate_up_at, heading_at};
use crate::humanoid::{HumanoidError, HumanoidMap, Role, Side};
use crate::io::bvh::Clip;
use crate::kinematics::{KinematicsError, Workspace, fk_trusted};
use crate::limit::anatomical::{AnatomicalLimits, LimitPreset};
use crate::math::{Quat, Real, Vec3};
use crate::model::{FrameId, JointId, Model, ModelError};
use crate::rig::{EffectorGoal, PullAxes, Rig, RigDesc, RigError};
use std::ops::RangeInclusive;

mod feet;
use feet::foot_plan;
use std::time::{Duration, Instant};

/// Errors of an edit.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EditError {
    /// The humanoid map.
    #[error(transparent)]
    Humanoid(#[from] HumanoidError),
    /// The rig.
    #[error(transparent)]
    Rig(#[from] RigError),
    /// A joint name that does not exist (the message lists the nearest names).
    #[error("pin: {0}")]
    UnknownJoint(ModelError),
    /// A frame outside the clip.
    #[error("frame {frame} is outside the clip, which has frames 0-{}", .frames.saturating_sub(1))]
    FrameOutside {
        /// The frame.
        frame: usize,
        /// The clip's number of frames.
        frames: usize,
    },
    /// A frame range whose end comes before its start.
    #[error("frame range {start}-{end} runs backwards")]
    BackwardRange {
        /// First frame.
        start: usize,
        /// Last frame.
        end: usize,
    },
    /// A frame set without frames.
    #[error("a frame set needs at least one frame range")]
    NoFrames,
    /// A setting outside its range.
    #[error("{name} must be {expected}, got {value}")]
    BadSetting {
        /// The setting ([`EditSpec`]'s field).
        name: &'static str,
        /// What it must be.
        expected: &'static str,
        /// What it is.
        value: Real,
    },
    /// Contact detection thresholds that do not fit together.
    #[error(transparent)]
    Contacts(#[from] ContactParamsError),
    /// An up axis that is zero or not finite.
    #[error("up must be a finite, non-zero vector, got {0:?}")]
    BadUp([Real; 3]),
    /// A ground plane a foot cannot stand on.
    #[error(transparent)]
    Plane(#[from] PlaneError),
    /// A pin on a frame that is fixed in the world.
    #[error("pin '{0}': the frame is fixed in the world and cannot move")]
    FixedPin(String),
    /// Two pins on different points of one limb on overlapping frames.
    #[error(
        "pins on '{first}' and '{second}' both hold the same limb on overlapping frames; pin one point per limb"
    )]
    PinsShareLimb {
        /// The first pin's joint.
        first: String,
        /// The second pin's joint.
        second: String,
    },
    /// Two pins on one joint on overlapping frames.
    #[error("two pins on '{0}' overlap in their frames")]
    PinsOverlap(String),
    /// A pin on the hips of a character whose hips cannot translate.
    #[error("pin '{0}': the hips joint is not a floating joint")]
    HipsNotFloating(String),
    /// The pose prior does not fit the character.
    #[error("pose prior: {0}")]
    Prior(#[from] crate::prior::PriorError),
    /// A clip frame of the wrong length for the model.
    #[error("clip: {0}")]
    Clip(#[from] KinematicsError),
}

/// A set of frames (0-based, ranges inclusive), such as `10..=50` or `[10..=10, 12..=12, 20..=30]`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FrameSet {
    ranges: Vec<RangeInclusive<usize>>,
}

impl FrameSet {
    /// Every frame of a clip of `n` frames.
    pub fn all(n: usize) -> FrameSet {
        FrameSet {
            ranges: if n == 0 { Vec::new() } else { vec![0..=n - 1] },
        }
    }
    /// The frames of `ranges`; fails on an empty list or a range that runs backwards.
    pub fn new(ranges: Vec<RangeInclusive<usize>>) -> Result<FrameSet, EditError> {
        if ranges.is_empty() {
            return Err(EditError::NoFrames);
        }
        if let Some(r) = ranges.iter().find(|r| r.start() > r.end()) {
            return Err(EditError::BackwardRange {
                start: *r.start(),
                end: *r.end(),
            });
        }
        Ok(FrameSet { ranges })
    }
    /// Fails when a frame lies outside a clip of `n` frames.
    pub fn check(&self, n: usize) -> Result<(), EditError> {
        match self.ranges.iter().find(|r| *r.end() >= n) {
            Some(r) => Err(EditError::FrameOutside {
                frame: *r.end(),
                frames: n,
            }),
            None => Ok(()),
        }
    }
    /// True when `f` is in the set.
    pub fn contains(&self, f: usize) -> bool {
        self.ranges.iter().any(|r| r.contains(&f))
    }
    /// The ranges.
    pub fn ranges(&self) -> &[RangeInclusive<usize>] {
        &self.ranges
    }
}

/// Where a pin holds its joint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PinTarget {
    /// A world point [model units].
    World(Vec3),
    /// The GAMES-105 lab target: `dx` along the character's left and `dz` along its forward
    /// direction in the hips' heading frame (the hips' horizontal position, turned by their
    /// heading), at the absolute height `height` along the up axis [model units].
    Relative {
        /// Offset to the character's left [model units].
        dx: Real,
        /// Offset forward [model units].
        dz: Real,
        /// Absolute height [model units].
        height: Real,
    },
}

/// A pin: a joint (or End Site) held at a target on some frames.
#[derive(Clone, Debug, PartialEq)]
pub struct PinSpec {
    /// Joint or frame name.
    pub joint: String,
    /// Target.
    pub target: PinTarget,
    /// Frames (`None`: all).
    pub frames: Option<FrameSet>,
}

/// A ground.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Ground {
    /// The horizontal plane at this height along the up axis [model units].
    Height(Real),
    /// The plane `a x + b y + c z + d = 0`.
    Plane([Real; 4]),
}

/// What to do to a clip.
#[derive(Clone, Debug, PartialEq)]
pub struct EditSpec {
    /// Pins.
    pub pins: Vec<PinSpec>,
    /// Lock the feet during their contacts.
    pub lock_feet: bool,
    /// Contact detection thresholds.
    pub contacts: ContactParams,
    /// Put the contacts on this ground (implies `lock_feet`).
    pub ground: Option<Ground>,
    /// Ease-in / ease-out time of pins and foot locks [s]. Default 0.1.
    pub blend: Real,
    /// Foot locks ease out more slowly when the foot has far to go back to its clip path: easing
    /// adds at most this speed to the foot [leg lengths / s]. Default 0.25.
    pub correction_speed: Real,
    /// The same for the foot's turn back to the clip's rotation [deg / s]. Default 90.
    pub correction_turn_speed: Real,
    /// World up axis (`None`: estimated from the clip with [`estimate_up`](super::estimate_up)).
    pub up: Option<Vec3>,
    /// How pulling goals move the hips (`None`: vertically when only the feet are locked and
    /// the clip's planted feet slide less than 5 % of the leg's length on average; in any
    /// direction when a limb is pinned or the clip skates).
    pub pull: Option<PullAxes>,
    /// A rig description (`None`: [`RigDesc::humanoid`]).
    pub rig: Option<RigDesc>,
    /// A limit preset (`None`: [`LimitPreset::humanoid`]).
    pub limits: Option<LimitPreset>,
    /// A pose prior for a whole-body pass on every frame, with its weight [(leg length)^2 / nat]
    /// (`None`: no prior, and a whole-body pass only for pins that need one).
    pub prior: Option<(crate::prior::PosePrior, Real)>,
}

impl Default for EditSpec {
    fn default() -> Self {
        EditSpec {
            pins: Vec::new(),
            lock_feet: false,
            contacts: ContactParams::default(),
            ground: None,
            blend: 0.1,
            correction_speed: 0.25,
            correction_turn_speed: 90.0,
            up: None,
            pull: None,
            rig: None,
            limits: None,
            prior: None,
        }
    }
}

/// How well one pin was met.
#[derive(Clone, Debug, PartialEq)]
pub struct PinReport {
    /// The pinned joint or frame.
    pub joint: String,
    /// `(frame, distance from the target [model units])` on every pinned frame.
    pub errors: Vec<(usize, Real)>,
}

impl PinReport {
    /// Largest error [model units] (0 without pinned frames).
    pub fn max_error(&self) -> Real {
        self.errors.iter().map(|e| e.1).fold(0.0, Real::max)
    }
    /// Mean error [model units].
    pub fn mean_error(&self) -> Real {
        if self.errors.is_empty() {
            0.0
        } else {
            self.errors.iter().map(|e| e.1).sum::<Real>() / self.errors.len() as Real
        }
    }
}

/// The result of an edit.
#[derive(Clone, Debug)]
pub struct Edit {
    /// One configuration per frame.
    pub frames: Vec<Vec<Real>>,
    /// The contacts found on the clip (empty without foot locking).
    pub contacts: Vec<PointContacts>,
    /// Each pin's errors.
    pub pins: Vec<PinReport>,
    /// The up axis used.
    pub up: Vec3,
    /// The ground used, if any.
    pub ground: Option<Plane>,
    /// Largest hips offset from pulling goals [model units].
    pub max_hips_offset: Real,
    /// Distance of each held ankle from its goal on the frames a foot is fully held, `(mean,
    /// max)` [model units].
    pub lock_error: (Real, Real),
    /// Frames where some goal was out of reach.
    pub unreachable_frames: usize,
    /// Time spent in the rig solves.
    pub solve_time: Duration,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum PinKind {
    Limb(Role),
    Hips,
    WholeBody(usize),
}

struct ResolvedPin {
    name: String,
    frame: FrameId,
    kind: PinKind,
    target: PinTarget,
    /// Weight per frame (1 on pinned frames, easing outside).
    weight: Vec<Real>,
    pinned: Vec<bool>,
}

/// Ease weight per frame for a set of "on" frames: 1 on them, a smoothstep falloff on either
/// side of each run of them, over `len(first frame)` frames before the run and `len(last frame)`
/// after it.
fn ease_runs(on: &[bool], len: impl Fn(usize) -> usize) -> Vec<Real> {
    let n = on.len();
    let mut w = vec![0.0 as Real; n];
    let ramp = |d: usize, l: usize| -> Real {
        let t = 1.0 - d as Real / (l + 1) as Real;
        t * t * (3.0 - 2.0 * t)
    };
    let mut f = 0;
    while f < n {
        if !on[f] {
            f += 1;
            continue;
        }
        let s = f;
        while f < n && on[f] {
            w[f] = 1.0;
            f += 1;
        }
        let (lb, la) = (len(s), len(f - 1));
        for g in s.saturating_sub(lb)..s {
            w[g] = w[g].max(ramp(s - g, lb));
        }
        for g in f..(f + la).min(n) {
            w[g] = w[g].max(ramp(g + 1 - f, la));
        }
    }
    w
}

/// A clip whose contact points slide more than this on average (from where each contact
/// starts) skates [leg lengths]: its hips are pulled in any direction to hold the feet.
const SKATING_SLIDE: Real = 0.05;

/// The rig's default description adapted to an edit: whole-body pass when a pin needs it, the
/// pull axes.
fn edit_rig(
    model: &Model,
    map: &HumanoidMap,
    spec: &EditSpec,
    needs_whole_body: bool,
    limb_pins: bool,
    skating: bool,
) -> Result<Rig, EditError> {
    let mut desc = spec.rig.clone().unwrap_or_else(RigDesc::humanoid);
    if needs_whole_body || spec.prior.is_some() {
        desc = desc.with_whole_body(0.05, 20);
    }
    if spec.prior.is_some() {
        for st in &mut desc.stages {
            if let crate::rig::StageDesc::WholeBody { prior, .. } = st {
                *prior = true;
            }
        }
    }
    desc.pull_axes = match spec.pull {
        Some(p) => p,
        None if (spec.lock_feet || spec.ground.is_some()) && !limb_pins && !skating => {
            PullAxes::Vertical
        }
        None => PullAxes::All,
    };
    let preset = spec.limits.clone().unwrap_or_else(LimitPreset::humanoid);
    let limits = AnatomicalLimits::new_at(model, map, &preset);
    let mut rig = Rig::new(model, map.clone(), limits, desc)?;
    if let Some((prior, weight)) = &spec.prior {
        let task = crate::prior::PriorTask::new(prior, model, *weight)?;
        rig.set_prior(Box::new(task));
    }
    Ok(rig)
}

/// Edits a clip (see the [module docs](self)). `progress` is called after each frame with the
/// number of frames done.
pub fn edit_clip(
    model: &Model,
    map: &HumanoidMap,
    clip: &Clip,
    spec: &EditSpec,
    progress: &mut dyn FnMut(usize),
) -> Result<Edit, EditError> {
    let n = clip.len();
    let setting = |name, expected, value: Real, ok: bool| {
        if ok && value.is_finite() {
            Ok(())
        } else {
            Err(EditError::BadSetting {
                name,
                expected,
                value,
            })
        }
    };
    setting(
        "blend",
        "a finite time >= 0 [s]",
        spec.blend,
        spec.blend >= 0.0,
    )?;
    spec.contacts.validate()?;
    setting(
        "correction_speed",
        "a positive speed [leg lengths / s]",
        spec.correction_speed,
        spec.correction_speed > 0.0,
    )?;
    setting(
        "correction_turn_speed",
        "a positive angular speed [deg / s]",
        spec.correction_turn_speed,
        spec.correction_turn_speed > 0.0,
    )?;
    map.validate(model)?;
    super::check_tracks(model, &clip.frames, &[])?;
    let leg = super::contacts::leg_length_at(model, map);
    let up = match spec.up {
        Some(u) if u.norm() > 1e-12 && u.iter().all(|x| x.is_finite()) => u.normalize(),
        Some(u) => return Err(EditError::BadUp([u.x, u.y, u.z])),
        None => estimate_up_at(model, map, clip),
    };
    let ground = match spec.ground {
        None => None,
        Some(Ground::Height(h)) => {
            setting("ground height", "a finite height [model units]", h, true)?;
            Some(Plane::horizontal(&up, h))
        }
        Some(Ground::Plane([a, b, c, d])) => Some(Plane::new(a, b, c, d, &up)?),
    };
    let lock = spec.lock_feet || ground.is_some();
    let dt = clip.frame_time.max(1e-9);
    let blend_frames = (spec.blend / dt).round() as usize;

    // Resolve pins.
    let probe = Rig::new(
        model,
        map.clone(),
        AnatomicalLimits::none(model),
        spec.rig.clone().unwrap_or_else(RigDesc::humanoid),
    )?;
    let hips = map.require(Role::Hips)?;
    let mut pins: Vec<ResolvedPin> = Vec::with_capacity(spec.pins.len());
    for p in &spec.pins {
        let frame = model.frame(&p.joint).map_err(EditError::UnknownJoint)?;
        if let Some(fs) = &p.frames {
            fs.check(n)?;
        }
        let Some(j) = model.frame_joint_at(frame) else {
            return Err(EditError::FixedPin(p.joint.clone()));
        };
        let kind = if frame == model.joint_frame_at(hips) {
            PinKind::Hips
        } else if let Some(tip) = probe.limb_tips().find(|t| {
            probe
                .limb_joints(*t)
                .is_some_and(|(_, _, tj)| model.is_ancestor_or_self_at(tj, j))
        }) {
            PinKind::Limb(tip)
        } else {
            PinKind::WholeBody(0)
        };
        let pinned: Vec<bool> = (0..n)
            .map(|f| p.frames.as_ref().is_none_or(|s| s.contains(f)))
            .collect();
        pins.push(ResolvedPin {
            name: p.joint.clone(),
            frame,
            kind,
            target: p.target,
            weight: ease_runs(&pinned, |_| blend_frames),
            pinned,
        });
    }
    // One pin per limb and per hips: a limb holds one point.
    for (i, a) in pins.iter().enumerate() {
        for b in &pins[i + 1..] {
            if a.kind == b.kind && !matches!(a.kind, PinKind::WholeBody(_)) {
                let overlap = (0..n).any(|f| a.weight[f] > 0.0 && b.weight[f] > 0.0);
                if overlap && a.frame != b.frame {
                    return Err(EditError::PinsShareLimb {
                        first: a.name.clone(),
                        second: b.name.clone(),
                    });
                }
                if overlap {
                    return Err(EditError::PinsOverlap(a.name.clone()));
                }
            }
        }
    }
    let needs_whole_body = pins.iter().any(|p| matches!(p.kind, PinKind::WholeBody(_)));
    let limb_pins = pins.iter().any(|p| matches!(p.kind, PinKind::Limb(_)));
    drop(probe);
    let contacts = if lock {
        detect_contacts_at(model, map, clip, &up, &spec.contacts)
    } else {
        Vec::new()
    };
    // A clip whose planted feet slide (its root sped up, a retimed or retargeted clip) cannot be
    // held by lowering the hips alone: the hips then follow the feet along the ground too.
    let skating = !contacts.is_empty()
        && super::metrics::foot_skate_at(model, &clip.frames, &contacts, &up).mean
            > SKATING_SLIDE * leg;
    let mut rig = edit_rig(model, map, spec, needs_whole_body, limb_pins, skating)?;
    rig.set_up(up)?;
    for p in &mut pins {
        match p.kind {
            PinKind::Limb(tip) => rig.set_effector(tip, p.frame)?,
            PinKind::WholeBody(_) => p.kind = PinKind::WholeBody(rig.add_pin(p.frame)?),
            PinKind::Hips => {}
        }
    }

    // The clip's own poses: heading frames for relative pins, foot points for contacts.
    let mut ws = Workspace::new(rig.model());
    let feet: Vec<(Side, JointId, FrameId)> = Side::BOTH
        .iter()
        .filter_map(|&s| {
            let foot = map.get(Role::Foot(s))?;
            Some((s, foot, map.toe_frame_at(model, s)?))
        })
        .collect();
    let mut clip_heading = Vec::with_capacity(n);
    let mut foot_rot = vec![Vec::with_capacity(n); feet.len()];
    let mut foot_pos = vec![Vec::with_capacity(n); feet.len()];
    let mut toe_pos = vec![Vec::with_capacity(n); feet.len()];
    let mut pin_clip_pos = vec![Vec::with_capacity(n); pins.len()];
    for q in &clip.frames {
        fk_trusted(model, q, &mut ws);
        clip_heading.push(heading_at(model, map, &ws, &up));
        for (i, p) in pins.iter().enumerate() {
            pin_clip_pos[i].push(ws.frame_position_at(model, p.frame));
        }
        for (k, (_, foot, toe)) in feet.iter().enumerate() {
            let x = ws.joint_pose_at(*foot);
            foot_rot[k].push(x.rotation);
            foot_pos[k].push(x.translation.vector);
            toe_pos[k].push(ws.frame_position_at(model, *toe));
        }
    }
    let pin_target = |p: &ResolvedPin, f: usize| match p.target {
        PinTarget::World(t) => t,
        PinTarget::Relative { dx, dz, height } => {
            let (o, fwd, left) = clip_heading[f];
            o + left * dx + fwd * dz + up * height
        }
    };
    // A pin eases in and out over at least the blend time, longer when its target is far from
    // where the clip has the joint (easing then adds at most the correction speed).
    let max_step = spec.correction_speed * leg * dt;
    for (i, p) in pins.iter_mut().enumerate() {
        let len = |f: usize| {
            let d = (pin_target(p, f) - pin_clip_pos[i][f]).norm();
            let need = (1.5 * d / max_step.max(1e-300)).ceil();
            blend_frames.max(if need.is_finite() { need as usize } else { 0 })
        };
        p.weight = ease_runs(&p.pinned, len);
    }
    // Toe offset in the foot joint's frame (rigid).
    let toe_offset: Vec<Vec3> = (0..feet.len())
        .map(|k| {
            if n == 0 {
                Vec3::zeros()
            } else {
                foot_rot[k][0].inverse() * (toe_pos[k][0] - foot_pos[k][0])
            }
        })
        .collect();

    // Foot plans.
    let clearance = point_clearance_at(model, map);
    let foot_goals: Vec<Vec<Option<(Vec3, Quat, Real)>>> = feet
        .iter()
        .enumerate()
        .map(|(k, (side, _, _))| {
            let find = |p: FootPoint| contacts.iter().find(|c| c.side == *side && c.point == p);
            foot_plan(
                find(FootPoint::Heel),
                find(FootPoint::Toe),
                &foot_pos[k],
                &toe_pos[k],
                &foot_rot[k],
                &toe_offset[k],
                ground.as_ref(),
                &clearance,
                &up,
                blend_frames,
                spec.correction_speed * leg * dt,
                spec.correction_turn_speed.to_radians() * dt,
            )
        })
        .collect();

    // Solve the frames in order.
    let mut frames = Vec::with_capacity(n);
    let mut q = vec![0.0; model.nq()];
    let mut reports: Vec<PinReport> = pins
        .iter()
        .map(|p| PinReport {
            joint: p.name.clone(),
            errors: Vec::new(),
        })
        .collect();
    let mut max_hips_offset: Real = 0.0;
    let (mut lock_sum, mut lock_max, mut lock_samples) = (0.0, 0.0 as Real, 0usize);
    let mut unreachable_frames = 0;
    let mut solve_time = Duration::ZERO;
    let hips_joint = model.joint_at(hips);
    for f in 0..n {
        q.copy_from_slice(&clip.frames[f]);
        rig.clear_goals();
        // Foot locks.
        for (k, (side, _, _)) in feet.iter().enumerate() {
            let Some((ankle, rot, w)) = foot_goals[k][f] else {
                continue;
            };
            if let Some(g) = rig.goal_mut(Role::Foot(*side)) {
                *g = EffectorGoal {
                    position: Some(ankle),
                    rotation: Some(rot),
                    position_weight: w,
                    rotation_weight: w,
                    pull: 1.0,
                };
            }
        }
        // Pins.
        for p in &pins {
            let w = p.weight[f];
            if w <= 0.0 {
                continue;
            }
            let target = pin_target(p, f);
            match p.kind {
                PinKind::Limb(tip) => {
                    if let Some(g) = rig.goal_mut(tip) {
                        *g = EffectorGoal {
                            position: Some(target),
                            rotation: None,
                            position_weight: w,
                            rotation_weight: 0.0,
                            pull: 1.0,
                        };
                    }
                }
                PinKind::WholeBody(i) => {
                    if let Some(g) = rig.pin_mut(i) {
                        *g = EffectorGoal {
                            position: Some(target),
                            rotation: None,
                            position_weight: w,
                            rotation_weight: 0.0,
                            pull: 0.0,
                        };
                    }
                }
                PinKind::Hips => {
                    if let crate::model::JointKind::Free = hips_joint.kind {
                        fk_trusted(model, &q, &mut ws);
                        let cur = ws.joint_pose_at(hips).translation.vector;
                        let delta = (target - cur) * w;
                        let pr = ws.placement_rotation_at(model, hips);
                        let local = pr.inverse() * delta;
                        for a in 0..3 {
                            q[hips_joint.q_index + a] += local[a];
                        }
                    } else {
                        return Err(EditError::HipsNotFloating(p.name.clone()));
                    }
                }
            }
        }
        let t0 = Instant::now();
        let report = rig.solve(&mut ws, &mut q)?;
        solve_time += t0.elapsed();
        max_hips_offset = max_hips_offset.max(report.hips_offset.norm());
        for (k, (side, _, _)) in feet.iter().enumerate() {
            if foot_goals[k][f].is_some_and(|g| g.2 >= 1.0)
                && let Some((e, _, _)) = rig.limb_error(Role::Foot(*side))
            {
                lock_sum += e;
                lock_max = lock_max.max(e);
                lock_samples += 1;
            }
        }
        if report.unreachable > 0 {
            unreachable_frames += 1;
        }
        for (i, p) in pins.iter().enumerate() {
            if p.pinned[f] {
                let target = pin_target(p, f);
                let e = (ws.frame_position_at(rig.model(), p.frame) - target).norm();
                reports[i].errors.push((f, e));
            }
        }
        frames.push(q.clone());
        progress(f + 1);
    }
    Ok(Edit {
        frames,
        contacts,
        pins: reports,
        up,
        ground,
        max_hips_offset,
        lock_error: (
            if lock_samples > 0 {
                lock_sum / lock_samples as Real
            } else {
                0.0
            },
            lock_max,
        ),
        unreachable_frames,
        solve_time,
    })
}
