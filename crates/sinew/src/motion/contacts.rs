//! Foot contacts: when a foot's heel (the ankle joint) or toe (the ball of the foot) rests on
//! the ground, from the point's height above the clip's own floor and its speed against the
//! clip's own drift, with hysteresis. This one detector serves `sinew edit --lock-feet`, the
//! retargeting and the viewer.
//!
//! For each foot and each of its two points, a frame is in contact when the point is low and
//! slow:
//!
//! - **Height above the clip's own ground.** The floor level of a point is a low percentile
//!   (5 %) of the heights of that point on both feet within a sliding window
//!   ([`ContactParams::floor_window`]), so a sloping floor or a step is followed and no ground
//!   height has to be given. Speeding up or slowing down the root's horizontal motion leaves the
//!   heights as they are, so this test is the anchor of the detection.
//! - **Speed against the clip's own drift.** Speeds are central differences over
//!   [`ContactParams::speed_window`] (so the noise of rounded capture data does not read as
//!   motion). An absolute speed threshold fails on exactly the clips that need locking: when the
//!   root's horizontal motion is scaled by 1.25 every planted foot slides at a quarter of the
//!   walking speed, and a threshold low enough to reject a swinging foot rejects it too. So the
//!   thresholds rise with the clip's *drift*: on each frame, the median over
//!   [`ContactParams::drift_window`] seconds each side of the speed of the slowest of the four
//!   foot points. This leans on the gait's alternation — in a walk one foot carries the body at
//!   a time, so the slowest point is a planted one and the drift is how fast planted feet slide
//!   on this clip: about zero for clean capture (the thresholds are then the absolute ones),
//!   `(s - 1)` times the walking speed for a root sped up `s` times, while the swinging foot
//!   moves at about `(s + 1)` times it. The thresholds are `speed_on + drift_gain * drift` and
//!   `speed_off + drift_gain * drift`.
//! - **Hysteresis.** A contact starts when the height is below [`ContactParams::height_on`] and
//!   the speed below its "on" threshold, and lasts while they stay below the larger `*_off`
//!   thresholds, so a contact does not flicker on and off. Contacts of one point less than
//!   [`ContactParams::min_gap`] apart are joined, and contacts shorter than
//!   [`ContactParams::min_duration`] are dropped.
//!
//! Lengths are in units of the character's leg length (rest hip-to-ankle distance), so the same
//! thresholds fit metres, centimetres and inches. Limits: a clip in which both feet slide at
//! once all the time without walking (a character gliding with both feet down) reads as
//! standing; a run's flight phase has no planted foot, and the median over the window keeps the
//! drift from jumping there. (A ground plane given to the editor moves the contacts onto it;
//! detection always looks at the clip as it is.)

use super::{MotionError, check_tracks, positions_at};
use crate::humanoid::{HumanoidError, HumanoidMap, Role, Side};
use crate::io::bvh::Clip;
use crate::math::{Real, Vec3};
use crate::model::{FrameId, Model};
use std::ops::Range;

/// Which point of a foot.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
pub enum FootPoint {
    /// The ankle joint (the heel's stand-in).
    Heel,
    /// The toe joint (ball of the foot), or the foot's End Site when there is no toe joint.
    Toe,
}

impl FootPoint {
    /// `heel` or `toe`.
    pub fn name(self) -> &'static str {
        match self {
            FootPoint::Heel => "heel",
            FootPoint::Toe => "toe",
        }
    }
}

/// Thresholds of the contact detector (lengths in leg lengths, times in seconds).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactParams {
    /// A contact starts below this height above the floor level [leg lengths]. Default 0.035.
    pub height_on: Real,
    /// A contact ends above this height [leg lengths]. Default 0.06.
    pub height_off: Real,
    /// A contact starts below this speed [leg lengths / s]. Default 0.25.
    pub speed_on: Real,
    /// A contact ends above this speed [leg lengths / s]. Default 0.5.
    pub speed_off: Real,
    /// Shortest contact kept [s]. Default 0.05.
    pub min_duration: Real,
    /// Contacts of one point separated by less than this are joined [s]. Default 0.2.
    pub min_gap: Real,
    /// Span of the central difference that measures speed [s]. Default 0.05.
    pub speed_window: Real,
    /// Half-width of the sliding window in which the floor level is found [s]. Default 1.
    pub floor_window: Real,
    /// How much the clip's own drift raises the speed thresholds [1]: both become
    /// `speed_* + drift_gain * drift`, `drift` the clip's ground speed (see the
    /// [module docs](self)). Default 2. Zero gives absolute thresholds.
    pub drift_gain: Real,
    /// Half-width of the sliding window of the drift's median [s]. Default 0.5.
    pub drift_window: Real,
}

impl Default for ContactParams {
    fn default() -> Self {
        ContactParams {
            height_on: 0.035,
            height_off: 0.06,
            speed_on: 0.25,
            speed_off: 0.5,
            min_duration: 0.05,
            min_gap: 0.2,
            speed_window: 0.05,
            floor_window: 1.0,
            drift_gain: 2.0,
            drift_window: 0.5,
        }
    }
}

impl ContactParams {
    /// Checks that every threshold is finite and positive and each `off` at least its `on`.
    pub fn validate(&self) -> Result<(), ContactParamsError> {
        let ok = [
            self.height_on,
            self.height_off,
            self.speed_on,
            self.speed_off,
            self.min_duration,
            self.min_gap,
            self.speed_window,
            self.floor_window,
            self.drift_gain,
            self.drift_window,
        ]
        .iter()
        .all(|x| x.is_finite() && *x >= 0.0)
            && self.height_off >= self.height_on
            && self.speed_off >= self.speed_on;
        if ok {
            Ok(())
        } else {
            Err(ContactParamsError(*self))
        }
    }
}

/// Contact thresholds that are not finite and >= 0, or whose "off" thresholds lie below their
/// "on" ones.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error(
    "contact thresholds must be finite and >= 0, with height_off >= height_on and speed_off >= speed_on: {0:?}"
)]
pub struct ContactParamsError(pub ContactParams);

/// The contacts of one point of one foot.
#[derive(Clone, Debug, PartialEq)]
pub struct PointContacts {
    /// The foot.
    pub side: Side,
    /// The point.
    pub point: FootPoint,
    /// The frame whose origin is the point (ankle joint, toe joint or foot End Site).
    pub frame: FrameId,
    /// The point's floor level along the up axis on each frame [model units]: its height when
    /// resting.
    pub floor: Vec<Real>,
    /// Frame ranges in contact, in order, disjoint.
    pub intervals: Vec<Range<usize>>,
}

impl PointContacts {
    /// True when frame `f` is in contact.
    pub fn contains(&self, f: usize) -> bool {
        self.intervals.iter().any(|r| r.contains(&f))
    }
    /// Number of frames in contact.
    pub fn frames(&self) -> usize {
        self.intervals.iter().map(|r| r.len()).sum()
    }
}

/// The rest hip-to-ankle length of the left leg [model units] (1 when the left leg is not
/// mapped). A map with joints that are not `model`'s is refused
/// ([`HumanoidMap::check_joints`]).
pub fn leg_length(model: &Model, map: &HumanoidMap) -> Result<Real, HumanoidError> {
    map.check_joints(model)?;
    Ok(leg_length_at(model, map))
}

/// [`leg_length`] for a map of `model` (validated where it entered).
pub(crate) fn leg_length_at(model: &Model, map: &HumanoidMap) -> Real {
    let mut ws = crate::kinematics::Workspace::new(model);
    crate::kinematics::fk_trusted(model, &model.neutral(), &mut ws);
    match (
        map.get(Role::Thigh(Side::Left)),
        map.get(Role::Foot(Side::Left)),
    ) {
        (Some(a), Some(b)) => (ws.joint_pose_at(a).translation.vector
            - ws.joint_pose_at(b).translation.vector)
            .norm()
            .max(1e-12),
        _ => 1.0,
    }
}

/// The frames of the heel and toe points of a foot (`None` when the foot is not mapped). A map
/// with joints that are not `model`'s is refused ([`HumanoidMap::check_joints`]).
pub fn foot_point_frames(
    model: &Model,
    map: &HumanoidMap,
    side: Side,
) -> Result<Option<[FrameId; 2]>, HumanoidError> {
    map.check_joints(model)?;
    Ok(foot_point_frames_at(model, map, side))
}

/// [`foot_point_frames`] for a map of `model` (validated where it entered).
pub(crate) fn foot_point_frames_at(
    model: &Model,
    map: &HumanoidMap,
    side: Side,
) -> Option<[FrameId; 2]> {
    let heel = model.joint_frame_at(map.get(Role::Foot(side))?);
    let toe = map.toe_frame_at(model, side)?;
    Some([heel, toe])
}

/// The `p`-quantile (0..1) of `v` (reorders `v`).
fn quantile(v: &mut [Real], p: Real) -> Real {
    if v.is_empty() {
        return 0.0;
    }
    let i = (((v.len() - 1) as Real * p).round() as usize).min(v.len() - 1);
    let (_, x, _) = v.select_nth_unstable_by(i, |a, b| {
        a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal)
    });
    *x
}

/// Detects the contacts of both feet (heel and toe each) over a clip; `up` is the world up axis.
/// A map with joints that are not `model`'s ([`MotionError::Map`]), a clip frame of the wrong
/// length ([`MotionError::Kinematics`]) or thresholds that [`ContactParams::validate`] refuses
/// ([`MotionError::Contacts`]) are refused.
pub fn detect_contacts(
    model: &Model,
    map: &HumanoidMap,
    clip: &Clip,
    up: &Vec3,
    params: &ContactParams,
) -> Result<Vec<PointContacts>, MotionError> {
    map.check_joints(model)?;
    check_tracks(model, &clip.frames, &[])?;
    params.validate()?;
    Ok(detect_contacts_at(model, map, clip, up, params))
}

/// [`detect_contacts`] for a map and clip of `model` and valid thresholds.
pub(crate) fn detect_contacts_at(
    model: &Model,
    map: &HumanoidMap,
    clip: &Clip,
    up: &Vec3,
    params: &ContactParams,
) -> Vec<PointContacts> {
    let leg = leg_length_at(model, map);
    let dt = clip.frame_time.max(1e-9);
    let n = clip.len();
    let mut frames = Vec::new();
    for side in Side::BOTH {
        if let Some(f) = foot_point_frames_at(model, map, side) {
            for (k, point) in [FootPoint::Heel, FootPoint::Toe].into_iter().enumerate() {
                frames.push((side, point, f[k]));
            }
        }
    }
    let ids: Vec<FrameId> = frames.iter().map(|f| f.2).collect();
    let pos = positions_at(model, clip, &ids);
    // Floor level per point kind and frame: the 5 % height quantile of both feet's points of that
    // kind within a sliding window, so a floor that slopes or steps is followed.
    let half = ((params.floor_window / dt).round() as usize).max(1);
    let heights: Vec<Vec<Real>> = pos
        .iter()
        .map(|p| p.iter().map(|x| x.dot(up)).collect())
        .collect();
    let mut floor_of_kind: [Vec<Real>; 2] = [Vec::new(), Vec::new()];
    for (kind, point) in [FootPoint::Heel, FootPoint::Toe].into_iter().enumerate() {
        let members: Vec<usize> = (0..frames.len())
            .filter(|&k| frames[k].1 == point)
            .collect();
        let mut buf = Vec::new();
        // The quantile on every `stride`-th frame (and the last), linear in between.
        let stride = ((0.05 / dt).round() as usize).max(1);
        let mut at = |f: usize| {
            let (lo, hi) = (f.saturating_sub(half), (f + half + 1).min(n));
            buf.clear();
            for &k in &members {
                buf.extend_from_slice(&heights[k][lo..hi]);
            }
            quantile(&mut buf, 0.05)
        };
        let mut floor = vec![0.0; n];
        let mut f0 = 0;
        let mut v0 = if n > 0 { at(0) } else { 0.0 };
        while f0 + 1 < n {
            let f1 = (f0 + stride).min(n - 1);
            let v1 = at(f1);
            for f in f0..=f1 {
                let t = (f - f0) as Real / (f1 - f0) as Real;
                floor[f] = v0 + (v1 - v0) * t;
            }
            f0 = f1;
            v0 = v1;
        }
        if n == 1 {
            floor[0] = v0;
        }
        floor_of_kind[kind] = floor;
    }
    // Speeds over a short window (central differences), which keeps noise of rounded or jittery
    // capture data from reading as motion.
    let sw = ((params.speed_window / (2.0 * dt)).round() as usize).max(1);
    let speeds: Vec<Vec<Real>> = pos
        .iter()
        .map(|p| {
            (0..n)
                .map(|f| {
                    if n < 2 {
                        return 0.0;
                    }
                    let (a, b) = (f.saturating_sub(sw), (f + sw).min(n - 1));
                    (p[b] - p[a]).norm() / (dt * (b - a) as Real)
                })
                .collect()
        })
        .collect();
    let drift = drift(&speeds, n, dt, params.drift_window);
    let mut out = Vec::with_capacity(frames.len());
    for (i, (side, point, frame)) in frames.into_iter().enumerate() {
        let floor = &floor_of_kind[usize::from(point == FootPoint::Toe)];
        let height = |f: usize| -> Real { heights[i][f] - floor[f] };
        let mut intervals = Vec::new();
        let mut start: Option<usize> = None;
        for f in 0..n {
            let (h, v) = (height(f) / leg, speeds[i][f] / leg);
            let raise = params.drift_gain * drift[f] / leg;
            match start {
                None => {
                    if h < params.height_on && v < params.speed_on + raise {
                        start = Some(f);
                    }
                }
                Some(s) => {
                    if !(h < params.height_off && v < params.speed_off + raise) {
                        intervals.push(s..f);
                        start = None;
                    }
                }
            }
        }
        if let Some(s) = start {
            intervals.push(s..n);
        }
        // Gaps shorter than `min_gap` are noise or a brief lift of a point that stays planted:
        // join them; then drop contacts shorter than `min_duration`.
        let min_gap = (params.min_gap / dt).round() as usize;
        let mut joined: Vec<Range<usize>> = Vec::with_capacity(intervals.len());
        for r in intervals {
            match joined.last_mut() {
                Some(last) if r.start - last.end < min_gap => last.end = r.end,
                _ => joined.push(r),
            }
        }
        let mut intervals = joined;
        let min_frames = (params.min_duration / dt).round() as usize;
        intervals.retain(|r| r.len() >= min_frames.max(1));
        out.push(PointContacts {
            side,
            point,
            frame,
            floor: floor.clone(),
            intervals,
        });
    }
    out
}

/// The clip's drift on each frame: the median, over a window of `half_window` seconds each
/// side, of the speed of the slowest foot point [model units / s]. In a walk one foot carries
/// the body at a time, so the slowest point is a planted one, and its speed is how fast the
/// clip's planted feet slide: about zero for clean capture, the root's extra speed for a clip
/// whose root was sped up.
fn drift(speeds: &[Vec<Real>], n: usize, dt: Real, half_window: Real) -> Vec<Real> {
    if speeds.is_empty() {
        return vec![0.0; n];
    }
    let slowest: Vec<Real> = (0..n)
        .map(|f| speeds.iter().map(|s| s[f]).fold(Real::INFINITY, Real::min))
        .collect();
    let half = ((half_window / dt).round() as usize).max(1);
    let mut buf = Vec::with_capacity(2 * half + 1);
    (0..n)
        .map(|f| {
            buf.clear();
            buf.extend_from_slice(&slowest[f.saturating_sub(half)..(f + half + 1).min(n)]);
            quantile(&mut buf, 0.5)
        })
        .collect()
}

/// Clearances of the heel and toe points above the sole in the rest pose [model units]: the
/// height of each point above the lowest point of the feet (joints and End Sites of the foot
/// sub-trees), measured along the rest pose's up direction. A map with joints that are not
/// `model`'s is refused ([`HumanoidMap::check_joints`]).
pub fn point_clearance(model: &Model, map: &HumanoidMap) -> Result<[Real; 2], HumanoidError> {
    map.check_joints(model)?;
    Ok(point_clearance_at(model, map))
}

/// [`point_clearance`] for a map of `model` (validated where it entered).
pub(crate) fn point_clearance_at(model: &Model, map: &HumanoidMap) -> [Real; 2] {
    let mut ws = crate::kinematics::Workspace::new(model);
    crate::kinematics::fk_trusted(model, &model.neutral(), &mut ws);
    // The rest pose may use another up axis than the clip (a Z-up rest, a Y-up clip): measure
    // along the rest pose's own up.
    let rest_up = map.body_frame_at(model).up;
    let mut out = [0.0; 2];
    let mut count = [0usize; 2];
    for side in Side::BOTH {
        let Some(foot) = map.get(Role::Foot(side)) else {
            continue;
        };
        let end = model.subtree_end_at(foot);
        let mut sole = Real::INFINITY;
        for f in model.frames() {
            if let Some(j) = f.joint
                && j.0 >= foot.0
                && j.0 < end
            {
                let p = (ws.joint_pose_at(j) * f.joint_from_frame)
                    .translation
                    .vector;
                sole = sole.min(p.dot(&rest_up));
            }
        }
        if let Some([heel, toe]) = foot_point_frames_at(model, map, side) {
            for (k, fr) in [heel, toe].into_iter().enumerate() {
                let h = ws.frame_position_at(model, fr).dot(&rest_up) - sole;
                out[k] += h.max(0.0);
                count[k] += 1;
            }
        }
    }
    for k in 0..2 {
        if count[k] > 0 {
            out[k] /= count[k] as Real;
        }
    }
    out
}

/// The clearance of one point from [`point_clearance`].
pub fn clearance_of(c: &[Real; 2], p: FootPoint) -> Real {
    match p {
        FootPoint::Heel => c[0],
        FootPoint::Toe => c[1],
    }
}
