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
    ContactParams, FootPoint, PointContacts, clearance_of, detect_contacts, point_clearance,
};
use super::{Plane, estimate_up, heading, parse_numbers};
use crate::io::bvh::{Bvh, BvhDocument, Clip};
use crate::kinematics::{Workspace, forward_kinematics};
use crate::math::{Quat, Real, Vec3};
use crate::model::{FrameId, JointId, Model, ModelError};
use crate::rig::humanoid::{HumanoidError, HumanoidMap, Role, Side};
use crate::rig::limits::{AnatomicalLimits, LimitPreset};
use crate::rig::{EffectorGoal, PullAxes, Rig, RigDesc, RigError};
use crate::solver::analytic::{rotation_between, scale_rotation};
use std::ops::RangeInclusive;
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
    /// A frame range outside the clip.
    #[error("{0}")]
    FrameRange(String),
    /// A malformed or contradictory operation.
    #[error("{0}")]
    BadSpec(String),
}

/// A set of frames: `10-50`, `10,12,20-30` (0-based, ranges inclusive).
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
    /// Parses `10-50` or `10,12,20-30`.
    pub fn parse(text: &str) -> Result<FrameSet, EditError> {
        let bad = |m: String| EditError::BadSpec(format!("frames '{text}': {m}"));
        let mut ranges = Vec::new();
        for part in text.split(',') {
            let part = part.trim();
            if part.is_empty() {
                return Err(bad("empty item".into()));
            }
            let num = |s: &str| {
                s.trim()
                    .parse::<usize>()
                    .map_err(|_| bad(format!("'{s}' is not a frame number (0, 1, 2, ...)")))
            };
            let r = match part.split_once('-') {
                Some((a, b)) => {
                    let (a, b) = (num(a)?, num(b)?);
                    if a > b {
                        return Err(bad(format!("range {a}-{b} runs backwards")));
                    }
                    a..=b
                }
                None => {
                    let a = num(part)?;
                    a..=a
                }
            };
            ranges.push(r);
        }
        Ok(FrameSet { ranges })
    }
    /// Fails when a frame lies outside a clip of `n` frames.
    pub fn check(&self, n: usize) -> Result<(), EditError> {
        for r in &self.ranges {
            if *r.end() >= n {
                return Err(EditError::FrameRange(format!(
                    "frame {} is outside the clip, which has frames 0-{}",
                    r.end(),
                    n.saturating_sub(1)
                )));
            }
        }
        Ok(())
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

impl PinSpec {
    fn parse_with(text: &str, relative: bool) -> Result<PinSpec, EditError> {
        let what = if relative {
            "--pin-relative JOINT=dx,dz,height[@FRAMES]"
        } else {
            "--pin JOINT=x,y,z[@FRAMES]"
        };
        let bad = |m: String| EditError::BadSpec(format!("{what}: '{text}': {m}"));
        let (joint, rest) = text
            .split_once('=')
            .ok_or_else(|| bad("missing '='".into()))?;
        let joint = joint.trim();
        if joint.is_empty() {
            return Err(bad("missing joint name".into()));
        }
        let (nums, frames) = match rest.split_once('@') {
            Some((n, f)) => (n, Some(FrameSet::parse(f)?)),
            None => (rest, None),
        };
        let v = parse_numbers(nums, 3).map_err(bad)?;
        let target = if relative {
            PinTarget::Relative {
                dx: v[0],
                dz: v[1],
                height: v[2],
            }
        } else {
            PinTarget::World(Vec3::new(v[0], v[1], v[2]))
        };
        Ok(PinSpec {
            joint: joint.to_string(),
            target,
            frames,
        })
    }
    /// Parses `JOINT=x,y,z[@FRAMES]`.
    pub fn parse_world(text: &str) -> Result<PinSpec, EditError> {
        Self::parse_with(text, false)
    }
    /// Parses `JOINT=dx,dz,height[@FRAMES]`.
    pub fn parse_relative(text: &str) -> Result<PinSpec, EditError> {
        Self::parse_with(text, true)
    }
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
    /// World up axis (`None`: estimated from the clip with [`estimate_up`]).
    pub up: Option<Vec3>,
    /// How pulling goals move the hips (`None`: vertically when only the feet are locked, in
    /// any direction when a limb is pinned).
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

/// The rig's default description adapted to an edit: whole-body pass when a pin needs it, the
/// pull axes.
fn edit_rig(
    model: &Model,
    map: &HumanoidMap,
    spec: &EditSpec,
    needs_whole_body: bool,
    limb_pins: bool,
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
        None if (spec.lock_feet || spec.ground.is_some()) && !limb_pins => PullAxes::Vertical,
        None => PullAxes::All,
    };
    let preset = spec.limits.clone().unwrap_or_else(LimitPreset::humanoid);
    let limits = AnatomicalLimits::new(model, map, &preset);
    let mut rig = Rig::new(model, map.clone(), limits, desc)?;
    if let Some((prior, weight)) = &spec.prior {
        let task = crate::prior::PriorTask::new(prior, model, *weight)
            .map_err(|e| EditError::BadSpec(format!("pose prior: {e}")))?;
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
    if !(spec.blend.is_finite() && spec.blend >= 0.0) {
        return Err(EditError::BadSpec(format!(
            "blend must be a finite time >= 0 [s], got {}",
            spec.blend
        )));
    }
    spec.contacts.validate().map_err(EditError::BadSpec)?;
    if !(spec.correction_speed.is_finite() && spec.correction_speed > 0.0) {
        return Err(EditError::BadSpec(format!(
            "correction_speed must be a positive speed [leg lengths / s], got {}",
            spec.correction_speed
        )));
    }
    if !(spec.correction_turn_speed.is_finite() && spec.correction_turn_speed > 0.0) {
        return Err(EditError::BadSpec(format!(
            "correction_turn_speed must be a positive angular speed [deg / s], got {}",
            spec.correction_turn_speed
        )));
    }
    let leg = super::contacts::leg_length(model, map);
    map.validate(model)?;
    let up = match spec.up {
        Some(u) if u.norm() > 1e-12 && u.iter().all(|x| x.is_finite()) => u.normalize(),
        Some(_) => {
            return Err(EditError::BadSpec(
                "up must be a finite, non-zero vector".into(),
            ));
        }
        None => estimate_up(model, map, clip),
    };
    let ground = match spec.ground {
        None => None,
        Some(Ground::Height(h)) => {
            if !h.is_finite() {
                return Err(EditError::BadSpec(format!(
                    "--ground {h}: not a finite height"
                )));
            }
            Some(Plane::horizontal(&up, h))
        }
        Some(Ground::Plane([a, b, c, d])) => {
            Some(Plane::new(a, b, c, d, &up).map_err(EditError::BadSpec)?)
        }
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
        let Some(j) = model.frame_joint(frame) else {
            return Err(EditError::BadSpec(format!(
                "pin '{}': the frame is fixed in the world and cannot move",
                p.joint
            )));
        };
        let kind = if frame == model.joint_frame(hips) {
            PinKind::Hips
        } else if let Some(tip) = probe.limb_tips().find(|t| {
            probe
                .limb_joints(*t)
                .is_some_and(|(_, _, tj)| model.is_ancestor_or_self(tj, j))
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
                    return Err(EditError::BadSpec(format!(
                        "pins on '{}' and '{}' both hold the same limb on overlapping frames; pin one point per limb",
                        a.name, b.name
                    )));
                }
                if overlap {
                    return Err(EditError::BadSpec(format!(
                        "two pins on '{}' overlap in their frames",
                        a.name
                    )));
                }
            }
        }
    }
    let needs_whole_body = pins.iter().any(|p| matches!(p.kind, PinKind::WholeBody(_)));
    let limb_pins = pins.iter().any(|p| matches!(p.kind, PinKind::Limb(_)));
    drop(probe);
    let mut rig = edit_rig(model, map, spec, needs_whole_body, limb_pins)?;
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
            Some((s, foot, map.toe_frame(model, s)?))
        })
        .collect();
    let mut clip_heading = Vec::with_capacity(n);
    let mut foot_rot = vec![Vec::with_capacity(n); feet.len()];
    let mut foot_pos = vec![Vec::with_capacity(n); feet.len()];
    let mut toe_pos = vec![Vec::with_capacity(n); feet.len()];
    let mut pin_clip_pos = vec![Vec::with_capacity(n); pins.len()];
    for q in &clip.frames {
        forward_kinematics(model, q, &mut ws);
        clip_heading.push(heading(model, map, &ws, &up));
        for (i, p) in pins.iter().enumerate() {
            pin_clip_pos[i].push(ws.frame_position(model, p.frame));
        }
        for (k, (_, foot, toe)) in feet.iter().enumerate() {
            let x = ws.joint_pose(*foot);
            foot_rot[k].push(x.rotation);
            foot_pos[k].push(x.translation.vector);
            toe_pos[k].push(ws.frame_position(model, *toe));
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
    let contacts = if lock {
        detect_contacts(model, map, clip, &up, &spec.contacts)
    } else {
        Vec::new()
    };
    let clearance = point_clearance(model, map);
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
    let hips_joint = model.joint(hips);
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
                        forward_kinematics(model, &q, &mut ws);
                        let cur = ws.joint_pose(hips).translation.vector;
                        let delta = (target - cur) * w;
                        let pr = ws.placement_rotation(model, hips);
                        let local = pr.inverse() * delta;
                        for a in 0..3 {
                            q[hips_joint.q_index + a] += local[a];
                        }
                    } else {
                        return Err(EditError::BadSpec(format!(
                            "pin '{}': the hips joint is not a floating joint",
                            p.name
                        )));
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
                let e = (ws.frame_position(rig.model(), p.frame) - target).norm();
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

/// The goal of one foot on every frame: `(ankle target, foot rotation, weight)`, `None` when the
/// foot is free.
///
/// A contact segment (frames where the heel or the toe, or both, rest) holds the foot by the
/// point that landed first, put on the ground when one is given; its horizontal position stays
/// where it landed and its height follows the clip's (a heel that starts to rise keeps rising).
/// Once the toe (the ball of the foot) rests it takes over the hold where it is, and the heel is
/// held where it is too, the foot turning about the ball so that it stays there (up to the heel's
/// own rise). When the holding point lifts while the other still rests, the other takes over
/// where it is, so no hand-over moves the foot; the foot's turn then eases back to the clip's
/// rotation at `max_turn` [rad/frame] at most, pivoting about the resting point.
///
/// Around a segment the foot follows the clip shifted (and turned) by the correction at the
/// segment's first or last frame, easing out over at least `blend_frames` frames, longer for a
/// large correction (easing adds at most `max_speed` [model units/frame] and `max_turn` to the
/// foot); across a gap between segments the two corrections cross-fade.
#[allow(clippy::too_many_arguments)]
fn foot_plan(
    heel: Option<&PointContacts>,
    toe: Option<&PointContacts>,
    heel_pos: &[Vec3],
    toe_pos: &[Vec3],
    foot_rot: &[Quat],
    toe_offset: &Vec3,
    ground: Option<&Plane>,
    clearance: &[Real; 2],
    up: &Vec3,
    blend_frames: usize,
    max_speed: Real,
    max_turn: Real,
) -> Vec<Option<(Vec3, Quat, Real)>> {
    let n = heel_pos.len();
    let flags = |c: Option<&PointContacts>| -> Vec<bool> {
        let mut v = vec![false; n];
        if let Some(c) = c {
            for r in &c.intervals {
                for f in r.start..r.end.min(n) {
                    v[f] = true;
                }
            }
        }
        v
    };
    let (in_h, in_t) = (flags(heel), flags(toe));
    let resting = |k: usize, f: usize| if k == 0 { in_h[f] } else { in_t[f] };
    let floors = [heel.map(|c| &c.floor), toe.map(|c| &c.floor)];
    let clip_pos = |k: usize, f: usize| if k == 0 { heel_pos[f] } else { toe_pos[f] };
    // A landing point put on the ground: at its height above the clip's floor plus its clearance.
    let on_ground = |k: usize, p: Vec3, f: usize| -> Vec3 {
        match (ground, floors[k]) {
            (Some(g), Some(floor)) => {
                let above_floor = (p.dot(up) - floor[f]).max(0.0);
                let kind = if k == 0 {
                    FootPoint::Heel
                } else {
                    FootPoint::Toe
                };
                g.lift_to(&p, above_floor + clearance_of(clearance, kind), up)
            }
            _ => p,
        }
    };
    // Vector from point `k` to the other point for foot rotation `r`.
    let to_other = |k: usize, r: &Quat| {
        let o = r * toe_offset;
        if k == 0 { o } else { -o }
    };
    // Corrections per frame: ankle shift and foot turn (world, pre-multiplied on the clip's).
    let mut shift = vec![Vec3::zeros(); n];
    let mut turn = vec![Quat::identity(); n];
    let mut segments: Vec<(usize, usize)> = Vec::new();
    let mut f = 0;
    while f < n {
        if !(in_h[f] || in_t[f]) {
            f += 1;
            continue;
        }
        let s = f;
        let mut k = if in_h[s] { 0 } else { 1 };
        // Held point: pin and the clip height it was pinned at.
        let mut pin = on_ground(k, clip_pos(k, s), s);
        let mut h0 = clip_pos(k, s).dot(up);
        // The other point's hold, when it rests too.
        let mut other: Option<(Vec3, Real)> = None;
        let mut r = Quat::identity();
        let mut last_p = pin;
        while f < n && (in_h[f] || in_t[f]) {
            // With both points down the ball of the foot holds it: the heel rises about it, as a
            // foot does.
            if k == 0 && in_t[f] && f > s {
                let at = last_p + to_other(0, &(r * foot_rot[f - 1]));
                k = 1;
                pin = at;
                h0 = clip_pos(1, f - 1).dot(up);
                other = None;
            }
            if !resting(k, f) {
                // Hand over to the other point where it is now.
                let at = last_p + to_other(k, &(r * foot_rot[f - 1]));
                k = 1 - k;
                pin = at;
                h0 = clip_pos(k, f - 1).dot(up);
                other = None;
            }
            let p = pin + up * (clip_pos(k, f).dot(up) - h0);
            if resting(1 - k, f) {
                let (q_pin, q_h0) = *other.get_or_insert_with(|| {
                    let at = p + to_other(k, &(r * foot_rot[f]));
                    (at, clip_pos(1 - k, f).dot(up))
                });
                let q = q_pin + up * (clip_pos(1 - k, f).dot(up) - q_h0);
                r = rotation_between(&to_other(k, &foot_rot[f]), &(q - p));
            } else {
                other = None;
                let a = crate::math::angle_of(&r);
                if a > max_turn {
                    r = scale_rotation(&r, 1.0 - max_turn / a);
                } else {
                    r = Quat::identity();
                }
            }
            let rot = r * foot_rot[f];
            let ankle = if k == 0 { p } else { p - rot * toe_offset };
            shift[f] = ankle - heel_pos[f];
            turn[f] = r;
            last_p = p;
            f += 1;
        }
        segments.push((s, f));
    }
    let frames_for = |d: &Vec3, r: &Quat| -> usize {
        let need = (1.5 * d.norm() / max_speed.max(1e-300))
            .max(1.5 * crate::math::angle_of(r) / max_turn.max(1e-300))
            .ceil();
        blend_frames.max(if need.is_finite() { need as usize } else { 0 })
    };
    let ramp = |d: usize, len: usize| -> Real {
        let t = 1.0 - d as Real / (len + 1) as Real;
        t * t * (3.0 - 2.0 * t)
    };
    let mut out = vec![None; n];
    let mut next = 0;
    for f in 0..n {
        while next < segments.len() && segments[next].1 <= f {
            next += 1;
        }
        if segments.get(next).is_some_and(|seg| seg.0 <= f) {
            out[f] = Some((heel_pos[f] + shift[f], turn[f] * foot_rot[f], 1.0));
            continue;
        }
        let prev = next.checked_sub(1).map(|i| segments[i]);
        let after = segments.get(next).copied();
        let ease = |at: usize, d: usize| -> (Real, Vec3, Quat) {
            let len = frames_for(&shift[at], &turn[at]);
            if d <= len {
                (ramp(d, len), shift[at], turn[at])
            } else {
                (0.0, Vec3::zeros(), Quat::identity())
            }
        };
        let (w_out, d_out, r_out) = prev.map(|(_, e)| ease(e - 1, f + 1 - e)).unwrap_or((
            0.0,
            Vec3::zeros(),
            Quat::identity(),
        ));
        let (w_in, d_in, r_in) =
            after
                .map(|(s, _)| ease(s, s - f))
                .unwrap_or((0.0, Vec3::zeros(), Quat::identity()));
        let w = w_out.max(w_in);
        if w <= 0.0 {
            continue;
        }
        let tau = match (prev, after) {
            (Some((_, e)), Some((s, _))) => {
                let x = (f + 1 - e) as Real / (s - e + 1) as Real;
                x * x * (3.0 - 2.0 * x)
            }
            (None, _) => 1.0,
            (_, None) => 0.0,
        };
        // The target carries the eased correction at full strength; the weight eases the rig's
        // correction toward it.
        let a = (1.0 - tau) * w_out / w;
        let b = tau * w_in / w;
        let d = d_out * a + d_in * b;
        let r = scale_rotation(&r_out, a) * scale_rotation(&r_in, b);
        out[f] = Some((heel_pos[f] + d, r * foot_rot[f], w));
    }
    out
}

/// The model joints of one BVH joint: the joint of its name and the extra single-channel joints
/// of an expanded joint (`<name>.<Channel>`).
fn model_joints_of(model: &Model, doc: &BvhDocument, b: usize) -> Vec<JointId> {
    let bj = &doc.joints[b];
    let mut out: Vec<JointId> = bj
        .channels
        .iter()
        .filter_map(|c| model.joint_id(&format!("{}.{}", bj.name, c.name())).ok())
        .collect();
    if let Ok(j) = model.joint_id(&bj.name) {
        out.push(j);
    }
    out
}

/// One BVH joint of [`document_preserving`]: channel offset and count, the model coordinates it
/// owns (`(q index, count)`), how it is written, and its index in the document.
type Group = (usize, usize, Vec<(usize, usize)>, Writer, usize);

/// How one BVH joint's channels are written from a configuration.
enum Writer {
    /// A ball joint: rotation channels from the quaternion at `q`.
    Ball { q: usize, axes: [usize; 3] },
    /// A free joint: position channels from `q..q+3`, rotation from the quaternion at `q + 3`.
    Free { q: usize, axes: [usize; 3] },
    /// Anything else: taken from [`Bvh::q_to_row`].
    General,
}

/// The BVH document of edited frames in the file's own layout: joints whose model coordinates
/// equal the clip's on a frame keep the original file's values exactly; the others are written
/// from the edited configuration, Euler angles continuous with the previous frame (the first
/// frame: closest to the original file's angles).
pub fn document_preserving(
    bvh: &Bvh,
    original: &BvhDocument,
    clip: &Clip,
    edited: &[Vec<Real>],
) -> BvhDocument {
    use crate::io::bvh::rotation_to_euler;
    use crate::model::JointKind;
    let model = &bvh.model;
    let nc = original.num_channels();
    let deg = 180.0 / std::f64::consts::PI;
    // Per BVH joint: channel offset, count, the model coordinates it owns, and its writer.
    let groups: Vec<Group> = (0..original.joints.len())
        .map(|b| {
            let bj = &original.joints[b];
            let o = original.channel_offset(b);
            let len = bj.channels.len();
            let joints = model_joints_of(model, original, b);
            let qs = joints
                .iter()
                .map(|&j| {
                    let jj = model.joint(j);
                    (jj.q_index, jj.kind.nq())
                })
                .collect();
            let rot: Vec<usize> = bj
                .channels
                .iter()
                .filter(|c| c.is_rotation())
                .map(|c| c.axis())
                .collect();
            let writer = match (joints.as_slice(), rot.as_slice()) {
                ([j], &[a0, a1, a2]) => match model.joint(*j).kind {
                    JointKind::Spherical if len == 3 => Writer::Ball {
                        q: model.joint(*j).q_index,
                        axes: [a0, a1, a2],
                    },
                    JointKind::Free if len == 6 => Writer::Free {
                        q: model.joint(*j).q_index,
                        axes: [a0, a1, a2],
                    },
                    _ => Writer::General,
                },
                _ => Writer::General,
            };
            (o, len, qs, writer, b)
        })
        .collect();
    let needs_general = groups.iter().any(|g| matches!(g.3, Writer::General));
    let mut general = vec![0.0; nc];
    let mut motion = vec![0.0; nc * edited.len()];
    for (f, q) in edited.iter().enumerate() {
        let (before, rest) = motion.split_at_mut(f * nc);
        let row = &mut rest[..nc];
        let orig_row = (f < original.num_frames).then(|| original.frame(f));
        let near_row: Option<&[Real]> = if f > 0 {
            Some(&before[(f - 1) * nc..])
        } else {
            orig_row
        };
        let cq = clip.frames.get(f);
        let mut general_done = false;
        for (o, len, qs, writer, b) in &groups {
            let (o, len) = (*o, *len);
            let same = cq.is_some_and(|cq| qs.iter().all(|&(i, k)| q[i..i + k] == cq[i..i + k]));
            if same && let Some(orig) = orig_row {
                row[o..o + len].copy_from_slice(&orig[o..o + len]);
                continue;
            }
            let bj_channels = &original.joints[*b].channels;
            let near_angles = |start: usize| -> Option<[Real; 3]> {
                near_row.map(|r| {
                    let mut a = [0.0; 3];
                    let mut k = 0;
                    for (c, v) in bj_channels.iter().zip(&r[start..start + len]) {
                        if c.is_rotation() && k < 3 {
                            a[k] = v / deg;
                            k += 1;
                        }
                    }
                    a
                })
            };
            let write_rot = |row: &mut [Real], angles: [Real; 3]| {
                let mut k = 0;
                for (c, slot) in bj_channels.iter().zip(row[o..o + len].iter_mut()) {
                    if c.is_rotation() {
                        *slot = angles[k] * deg;
                        k += 1;
                    }
                }
            };
            match writer {
                Writer::Ball { q: i, axes } => {
                    let r = crate::config::quat_at(q, *i);
                    write_rot(row, rotation_to_euler(*axes, &r, near_angles(o)));
                }
                Writer::Free { q: i, axes } => {
                    for (c, slot) in bj_channels.iter().zip(row[o..o + len].iter_mut()) {
                        if !c.is_rotation() {
                            *slot = q[i + c.axis()] / bvh.scale;
                        }
                    }
                    let r = crate::config::quat_at(q, i + 3);
                    write_rot(row, rotation_to_euler(*axes, &r, near_angles(o)));
                }
                Writer::General => {
                    if !general_done && needs_general {
                        bvh.q_to_row(q, near_row, &mut general);
                        general_done = true;
                    }
                    row[o..o + len].copy_from_slice(&general[o..o + len]);
                }
            }
        }
    }
    let mut doc = original.clone();
    doc.num_frames = edited.len();
    doc.motion = motion;
    doc
}
