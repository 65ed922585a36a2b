//! Quality measures of motion and of solvers, shared by the tests and the command line: foot
//! skate, joint-angle speed / acceleration / jerk (pops), knee and elbow bend side (flips), pin
//! errors, and a moving-target tracking comparison of the solvers.
//!
//! Angles are in radians, per frame (`/frame`, `/frame²`, `/frame³`); lengths in model units.

use super::contacts::PointContacts;
use super::{MotionError, check_tracks, positions_of_at};
use crate::humanoid::{HumanoidError, HumanoidMap, Role, Side};
use crate::kinematics::{KinematicsError, Workspace, fk_trusted};
use crate::limit::anatomical::{AnatomicalLimits, JointAnatomy, LimitPreset};
use crate::math::{Real, Vec3, log_so3};
use crate::model::BaseHold;
use crate::model::{JointId, JointKind, Model};
use crate::rig::{Rig, RigError};
use crate::solver::ccd::Ccd;
use crate::solver::fabrik::Fabrik;
use crate::solver::{Differential, Problem, SolveOptions, Solver};
use crate::task::goal::{Goal, Target};
use std::time::{Duration, Instant};

/// Horizontal foot slide during contacts.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Skate {
    /// Mean horizontal distance of a resting point from where it landed [model units].
    pub mean: Real,
    /// Largest such distance [model units].
    pub max: Real,
    /// Contact frames measured (the landing frames themselves excluded).
    pub samples: usize,
}

/// Foot skate of `frames` over the given contacts: for every contact interval of every point,
/// the horizontal distance (perpendicular to `up`) of the point from its position on the
/// interval's first frame, on each later frame of the interval. A configuration of the wrong
/// length ([`KinematicsError::Config`]) or a contact point whose frame is not `model`'s
/// ([`KinematicsError::Model`]) is refused.
pub fn foot_skate(
    model: &Model,
    frames: &[Vec<Real>],
    contacts: &[PointContacts],
    up: &Vec3,
) -> Result<Skate, KinematicsError> {
    let ids: Vec<_> = contacts.iter().map(|c| c.frame).collect();
    check_tracks(model, frames, &ids)?;
    Ok(foot_skate_at(model, frames, contacts, up))
}

/// [`foot_skate`] for configurations and contacts of `model` (checked where they entered).
pub(crate) fn foot_skate_at(
    model: &Model,
    frames: &[Vec<Real>],
    contacts: &[PointContacts],
    up: &Vec3,
) -> Skate {
    let ids: Vec<_> = contacts.iter().map(|c| c.frame).collect();
    let pos = positions_of_at(model, frames, &ids);
    let (mut sum, mut max, mut count) = (0.0, 0.0 as Real, 0usize);
    for (k, c) in contacts.iter().enumerate() {
        for r in &c.intervals {
            if r.start >= frames.len() {
                continue;
            }
            let p0 = pos[k][r.start];
            for f in r.start + 1..r.end.min(frames.len()) {
                let d = pos[k][f] - p0;
                let h = (d - up * up.dot(&d)).norm();
                sum += h;
                max = max.max(h);
                count += 1;
            }
        }
    }
    Skate {
        mean: if count > 0 { sum / count as Real } else { 0.0 },
        max,
        samples: count,
    }
}

/// Speed, acceleration and jerk of one joint's rotation.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct JointMotion {
    /// Largest frame-to-frame rotation [rad/frame].
    pub speed: Real,
    /// Largest change of the frame-to-frame rotation vector [rad/frame²].
    pub accel: Real,
    /// Largest second difference of the frame-to-frame rotation vector [rad/frame³].
    pub jerk: Real,
}

/// Joint motion of a sequence of configurations.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Smoothness {
    /// Per joint of the model (zero for joints without rotation).
    pub per_joint: Vec<JointMotion>,
    /// Largest over the joints measured.
    pub max: JointMotion,
    /// Largest acceleration of the root's translation [model units/frame²].
    pub root_accel: Real,
}

fn rotation_of(model: &Model, q: &[Real], j: usize) -> Option<crate::math::Quat> {
    let joint = &model.joints()[j];
    match &joint.kind {
        JointKind::Spherical | JointKind::Free | JointKind::Revolute { .. } => {
            Some(crate::limit::local_rotation(joint, q))
        }
        _ => None,
    }
}

/// Speed, acceleration and jerk of every joint's local rotation over `frames` (the rotation
/// vector `v_t = log(R_t⁻¹ R_{t+1})` in the joint's frame, its first and second differences).
/// `joints` restricts the maximum to those joints (`None`: all). A configuration of the wrong
/// length ([`KinematicsError::Config`]) or a joint in `joints` that is not `model`'s
/// ([`KinematicsError::Model`]) is refused.
pub fn smoothness(
    model: &Model,
    frames: &[Vec<Real>],
    joints: Option<&[JointId]>,
) -> Result<Smoothness, KinematicsError> {
    check_tracks(model, frames, &[])?;
    for &j in joints.unwrap_or_default() {
        model.joint(j)?;
    }
    Ok(smoothness_at(model, frames, joints))
}

/// [`smoothness`] for configurations and joints of `model`.
pub(crate) fn smoothness_at(
    model: &Model,
    frames: &[Vec<Real>],
    joints: Option<&[JointId]>,
) -> Smoothness {
    let nj = model.joints().len();
    let mut per = vec![JointMotion::default(); nj];
    for (j, pj) in per.iter_mut().enumerate() {
        let mut prev_v: Option<Vec3> = None;
        let mut prev_dv: Option<Vec3> = None;
        for t in 0..frames.len().saturating_sub(1) {
            let (Some(a), Some(b)) = (
                rotation_of(model, &frames[t], j),
                rotation_of(model, &frames[t + 1], j),
            ) else {
                break;
            };
            let v = log_so3(&(a.inverse() * b));
            pj.speed = pj.speed.max(v.norm());
            if let Some(pv) = prev_v {
                let dv = v - pv;
                pj.accel = pj.accel.max(dv.norm());
                if let Some(pd) = prev_dv {
                    pj.jerk = pj.jerk.max((dv - pd).norm());
                }
                prev_dv = Some(dv);
            }
            prev_v = Some(v);
        }
    }
    let mut max = JointMotion::default();
    for (j, m) in per.iter().enumerate() {
        if joints.is_some_and(|js| !js.contains(&JointId(j))) {
            continue;
        }
        max.speed = max.speed.max(m.speed);
        max.accel = max.accel.max(m.accel);
        max.jerk = max.jerk.max(m.jerk);
    }
    let mut root_accel: Real = 0.0;
    if let Some(root) = model
        .joints()
        .iter()
        .find(|j| j.parent.is_none() && matches!(j.kind, JointKind::Free))
    {
        let i = root.q_index;
        let p = |t: usize| Vec3::new(frames[t][i], frames[t][i + 1], frames[t][i + 2]);
        for t in 1..frames.len().saturating_sub(1) {
            root_accel = root_accel.max((p(t + 1) - p(t) * 2.0 + p(t - 1)).norm());
        }
    }
    Smoothness {
        per_joint: per,
        max,
        root_accel,
    }
}

/// Joints whose largest frame-to-frame rotation in `edited` exceeds the largest in `original`
/// plus `margin` [rad/frame]: `(joint, edited speed, original speed)`. Empty means the edit added
/// no pops.
pub fn added_pops(
    original: &Smoothness,
    edited: &Smoothness,
    margin: Real,
) -> Vec<(JointId, Real, Real)> {
    original
        .per_joint
        .iter()
        .zip(&edited.per_joint)
        .enumerate()
        .filter(|(_, (o, e))| e.speed > o.speed + margin)
        .map(|(j, (o, e))| (JointId(j), e.speed, o.speed))
        .collect()
}

/// Which side of its pole plane a knee or elbow bends to, over a sequence.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct BendSide {
    /// Frames measured.
    pub frames: usize,
    /// Frames on which the middle joint lies on the wrong side of the pole plane (the limb bent
    /// backward) by more than 2 % of the upper bone.
    pub wrong_side: usize,
    /// Frame-to-frame changes of side (both frames at least 2 % of the upper bone off the plane).
    pub flips: usize,
    /// Smallest signed offset of the middle joint from the pole plane, in upper-bone lengths
    /// (negative: bent backward).
    pub min_margin: Real,
}

/// The bend side of a limb (`upper`, `mid`, `tip` joints) over `frames`. The pole plane contains
/// the root–tip line and the anatomical flexion axis `axis` (unit, in the middle joint's placement
/// frame, as in [`JointAnatomy::Hinge`]); a limb bent the anatomical way has its middle joint on
/// the positive side. A configuration of the wrong length ([`KinematicsError::Config`]) or a
/// joint that is not `model`'s ([`KinematicsError::Model`]) is refused.
pub fn bend_side(
    model: &Model,
    frames: &[Vec<Real>],
    upper: JointId,
    mid: JointId,
    tip: JointId,
    axis: &Vec3,
) -> Result<BendSide, KinematicsError> {
    check_tracks(model, frames, &[])?;
    for j in [upper, mid, tip] {
        model.joint(j)?;
    }
    Ok(bend_side_at(model, frames, upper, mid, tip, axis))
}

/// [`bend_side`] for configurations and joints of `model`.
pub(crate) fn bend_side_at(
    model: &Model,
    frames: &[Vec<Real>],
    upper: JointId,
    mid: JointId,
    tip: JointId,
    axis: &Vec3,
) -> BendSide {
    let mut ws = Workspace::new(model);
    let mut out = BendSide {
        min_margin: Real::INFINITY,
        ..Default::default()
    };
    let mut prev: Option<Real> = None;
    for q in frames {
        fk_trusted(model, q, &mut ws);
        let a = ws.joint_pose_at(upper).translation.vector;
        let b = ws.joint_pose_at(mid).translation.vector;
        let c = ws.joint_pose_at(tip).translation.vector;
        let k = ws.placement_rotation_at(model, mid) * axis;
        let np = (c - a).cross(&k);
        let l1 = (b - a).norm().max(1e-300);
        let margin = if np.norm() > 1e-12 {
            (b - a).dot(&np.normalize()) / l1
        } else {
            0.0
        };
        out.frames += 1;
        out.min_margin = out.min_margin.min(margin);
        if margin < -0.02 {
            out.wrong_side += 1;
        }
        if let Some(p) = prev
            && p.abs() > 0.02
            && margin.abs() > 0.02
            && p.signum() != margin.signum()
        {
            out.flips += 1;
        }
        prev = Some(margin);
    }
    if out.frames == 0 {
        out.min_margin = 0.0;
    }
    out
}

/// Bend sides of the four limbs (left leg, right leg, left arm, right arm) of a humanoid, with
/// the built-in limit preset's hinge axes. A map with joints that are not `model`'s
/// ([`MotionError::Map`]) or a configuration of the wrong length ([`MotionError::Kinematics`])
/// is refused.
pub fn limb_bend_sides(
    model: &Model,
    map: &HumanoidMap,
    frames: &[Vec<Real>],
) -> Result<Vec<(String, BendSide)>, MotionError> {
    map.check_joints(model)?;
    check_tracks(model, frames, &[])?;
    Ok(limb_bend_sides_at(model, map, frames))
}

/// [`limb_bend_sides`] for a map and configurations of `model`.
pub(crate) fn limb_bend_sides_at(
    model: &Model,
    map: &HumanoidMap,
    frames: &[Vec<Real>],
) -> Vec<(String, BendSide)> {
    let limits = AnatomicalLimits::new_at(model, map, &LimitPreset::humanoid());
    let mut out = Vec::new();
    for s in Side::BOTH {
        for (name, u, m, t) in [
            ("leg", Role::Thigh(s), Role::Shin(s), Role::Foot(s)),
            ("arm", Role::UpperArm(s), Role::Forearm(s), Role::Hand(s)),
        ] {
            let (Some(a), Some(b), Some(c)) = (map.get(u), map.get(m), map.get(t)) else {
                continue;
            };
            if let Some(JointAnatomy::Hinge { axis, .. }) = limits.get(b) {
                out.push((
                    format!("{}_{name}", s.name()),
                    bend_side_at(model, frames, a, b, c, axis),
                ));
            }
        }
    }
    out
}

/// One solver's result on the moving-target test.
#[derive(Clone, Debug, PartialEq)]
pub struct TrackingRow {
    /// Solver name.
    pub method: String,
    /// Largest frame-to-frame rotation of a chain joint [rad/frame].
    pub max_step: Real,
    /// Largest angular acceleration of a chain joint [rad/frame²].
    pub max_accel: Real,
    /// Largest angular jerk of a chain joint [rad/frame³].
    pub max_jerk: Real,
    /// Largest hand error on frames whose target is within the arm's reach [model units].
    pub max_error_reachable: Real,
    /// Mean hand error over those frames [model units].
    pub mean_error_reachable: Real,
    /// Frames whose target is within reach.
    pub reachable_frames: usize,
    /// The elbow's bend side over the run (wrong-way frames, flips).
    pub elbow: BendSide,
    /// Median solve time per frame.
    pub median_time: Duration,
}

/// The hand target path of [`tracking_benchmark`]: `frames` world points around the left
/// shoulder of the rest pose, a smooth figure in front of the chest that runs out of the arm's
/// reach and back (about frames 60–70 % of the way). A map with joints that are not `model`'s
/// is refused ([`HumanoidMap::check_joints`]).
pub fn tracking_path(
    model: &Model,
    map: &HumanoidMap,
    frames: usize,
) -> Result<Vec<Vec3>, HumanoidError> {
    map.check_joints(model)?;
    Ok(tracking_path_at(model, map, frames))
}

/// [`tracking_path`] for a map of `model`.
pub(crate) fn tracking_path_at(model: &Model, map: &HumanoidMap, frames: usize) -> Vec<Vec3> {
    let mut ws = Workspace::new(model);
    fk_trusted(model, &model.neutral(), &mut ws);
    let body = map.body_frame_at(model);
    let pos = |r: Role| map.get(r).map(|j| ws.joint_pose_at(j).translation.vector);
    let s = pos(Role::UpperArm(Side::Left)).unwrap_or_default();
    let e = pos(Role::Forearm(Side::Left)).unwrap_or_default();
    let w = pos(Role::Hand(Side::Left)).unwrap_or_default();
    let reach = (e - s).norm() + (w - e).norm();
    let tau = std::f64::consts::TAU;
    (0..frames)
        .map(|i| {
            let t = i as Real / frames.max(1) as Real;
            // Out-of-reach excursion: a smooth bump of the radius around t = 0.65.
            let bump = (-((t - 0.65) / 0.05).powi(2)).exp();
            let d = body.forward * (0.6 + 0.25 * bump)
                + body.left * (0.35 * (tau * 2.0 * t).sin())
                + body.up * (0.3 * (tau * 3.0 * t).sin() - 0.1);
            s + d.normalize() * (reach * (0.55 + 0.2 * (tau * t).sin().abs() + 0.5 * bump))
        })
        .collect()
}

/// Tracks a moving left-hand target (see [`tracking_path`]) over `frames` frames, solved frame
/// by frame from the previous frame's pose, with CCD, FABRIK, DLS and LM on the chain from the
/// chest to the left wrist, and with the rig's two-bone arm (without softening, and with
/// softening 0.95). Measures the chain joints' largest frame-to-frame change and jerk, and the
/// tracking error where the target is reachable.
pub fn tracking_benchmark(model: &Model, frames: usize) -> Result<Vec<TrackingRow>, RigError> {
    let map = HumanoidMap::detect(model)?;
    let path = tracking_path_at(model, &map, frames);
    let chest = map.require(Role::Chest)?;
    let hand = map.require(Role::Hand(Side::Left))?;
    let shoulder = map.require(Role::UpperArm(Side::Left))?;
    let elbow = map.require(Role::Forearm(Side::Left))?;
    let mut ws = Workspace::new(model);
    let q0 = model.neutral();
    fk_trusted(model, &q0, &mut ws);
    let s = ws.joint_pose_at(shoulder).translation.vector;
    let reach = (ws.joint_pose_at(elbow).translation.vector - s).norm()
        + (ws.joint_pose_at(hand).translation.vector - ws.joint_pose_at(elbow).translation.vector)
            .norm();
    let reachable: Vec<bool> = path
        .iter()
        .map(|p| (p - s).norm() <= reach * 0.999)
        .collect();
    let chain_joints: Vec<JointId> = crate::humanoid::path_down(model, chest, hand)
        .unwrap_or_default()
        .into_iter()
        .filter(|j| *j != chest)
        .collect();
    let base = model.joint_frame_at(chest);
    let eff = model.joint_frame_at(hand);
    let limits = AnatomicalLimits::new_at(model, &map, &LimitPreset::humanoid());
    let elbow_axis = match limits.get(elbow) {
        Some(JointAnatomy::Hinge { axis, .. }) => *axis,
        _ => Vec3::zeros(),
    };
    let options = SolveOptions {
        max_iterations: 50,
        ..SolveOptions::default()
    };
    let mut rows = Vec::new();
    let run =
        |name: &str, solve: &mut dyn FnMut(&Vec3, &mut Workspace, &mut Vec<Real>)| -> TrackingRow {
            let mut q = q0.clone();
            let mut out = Vec::with_capacity(frames);
            let mut times = Vec::with_capacity(frames);
            let mut errs = Vec::new();
            let mut ws = Workspace::new(model);
            for (i, p) in path.iter().enumerate() {
                let t0 = Instant::now();
                solve(p, &mut ws, &mut q);
                times.push(t0.elapsed());
                fk_trusted(model, &q, &mut ws);
                if reachable[i] {
                    errs.push((ws.frame_position_at(model, eff) - p).norm());
                }
                out.push(q.clone());
            }
            let sm = smoothness_at(model, &out, Some(&chain_joints));
            let elbow_side = bend_side_at(model, &out, shoulder, elbow, hand, &elbow_axis);
            times.sort();
            TrackingRow {
                method: name.to_string(),
                max_step: sm.max.speed,
                max_accel: sm.max.accel,
                max_jerk: sm.max.jerk,
                max_error_reachable: errs.iter().cloned().fold(0.0, Real::max),
                mean_error_reachable: if errs.is_empty() {
                    0.0
                } else {
                    errs.iter().sum::<Real>() / errs.len() as Real
                },
                reachable_frames: errs.len(),
                elbow: elbow_side,
                median_time: times.get(times.len() / 2).copied().unwrap_or_default(),
            }
        };
    // The chest's frame is held whole: the chains start at the clavicle, as `chain_joints`.
    let problem = Problem::with_base_hold(
        model,
        base,
        vec![Goal::new(eff, Target::Position(path[0]))],
        options,
        BaseHold::Pose,
    )?;
    let iterative = |name: &str, solver: &mut dyn Solver, rows: &mut Vec<TrackingRow>| {
        let mut problem = problem.clone();
        rows.push(run(name, &mut |p, ws, q| {
            let _ = problem.set_target(0, Target::Position(*p));
            let _ = solver.solve(model, &problem, ws, q);
        }));
    };
    iterative("ccd", &mut Ccd::new(), &mut rows);
    iterative("fabrik", &mut Fabrik::new(), &mut rows);
    iterative("dls", &mut Differential::dls(0.1), &mut rows);
    iterative("lm", &mut Differential::lm(), &mut rows);
    for (name, soften) in [("rig", 1.0), ("rig-soften-0.95", 0.95)] {
        let mut rig = Rig::humanoid(model)?;
        rig.set_soften(Role::Hand(Side::Left), soften)?;
        rows.push(run(name, &mut |p, ws, q| {
            if let Some(g) = rig.goal_mut(Role::Hand(Side::Left)) {
                g.position = Some(*p);
            }
            let _ = rig.solve(ws, q);
        }));
    }
    Ok(rows)
}

/// The quality measures of one edit (see [`edit_report`]).
#[derive(Clone, Debug, PartialEq)]
pub struct EditReport {
    /// Frames in the clip.
    pub frames: usize,
    /// Seconds per frame.
    pub frame_time: Real,
    /// Metres per model unit, when the layout documents it.
    pub unit_m: Option<Real>,
    /// Foot skate of the clip over the detected contacts.
    pub skate_before: Skate,
    /// Foot skate of the edit over the same contacts.
    pub skate_after: Skate,
    /// Per pin: joint, pinned frames, mean and largest error [model units].
    pub pins: Vec<(String, usize, Real, Real)>,
    /// Largest joint speed, acceleration and jerk of the clip [rad/frame, /frame², /frame³].
    pub original: JointMotion,
    /// The same of the edit.
    pub edited: JointMotion,
    /// Joints the edit turns faster than the clip's own maximum for that joint plus the margin:
    /// `(joint, edited, original)` [rad/frame].
    pub pops: Vec<(String, Real, Real)>,
    /// The pop margin used [rad/frame].
    pub pop_margin: Real,
    /// Knee and elbow bend sides: `(limb, clip, edit)`.
    pub bends: Vec<(String, BendSide, BendSide)>,
    /// Largest hips offset from pulling goals [model units].
    pub max_hips_offset: Real,
}

impl EditReport {
    /// A length in centimetres when the unit is known, else `None`.
    pub fn cm(&self, x: Real) -> Option<Real> {
        self.unit_m.map(|u| x * u * 100.0)
    }
}

/// Measures an edit against its clip: foot skate before and after over the contacts the edit
/// found, pin errors, joint speeds with the pops the edit added (a joint turning faster than the
/// clip's own fastest frame for it plus `pop_margin` [rad/s]), and knee / elbow bend sides.
/// A map with joints that are not `model`'s ([`MotionError::Map`]), a clip or edit frame of the
/// wrong length or a contact point whose frame is not `model`'s ([`MotionError::Kinematics`])
/// is refused.
pub fn edit_report(
    model: &Model,
    map: &HumanoidMap,
    clip: &crate::io::bvh::Clip,
    edit: &super::edit::Edit,
    pop_margin: Real,
) -> Result<EditReport, MotionError> {
    map.check_joints(model)?;
    let ids: Vec<_> = edit.contacts.iter().map(|c| c.frame).collect();
    check_tracks(model, &clip.frames, &ids)?;
    check_tracks(model, &edit.frames, &[])?;
    Ok(edit_report_at(model, map, clip, edit, pop_margin))
}

/// [`edit_report`] for a map, clip and edit of `model`.
fn edit_report_at(
    model: &Model,
    map: &HumanoidMap,
    clip: &crate::io::bvh::Clip,
    edit: &super::edit::Edit,
    pop_margin: Real,
) -> EditReport {
    let so = smoothness_at(model, &clip.frames, None);
    let se = smoothness_at(model, &edit.frames, None);
    let margin = pop_margin * clip.frame_time;
    let bo = limb_bend_sides_at(model, map, &clip.frames);
    let be = limb_bend_sides_at(model, map, &edit.frames);
    EditReport {
        frames: clip.len(),
        frame_time: clip.frame_time,
        unit_m: map.length_unit(),
        skate_before: foot_skate_at(model, &clip.frames, &edit.contacts, &edit.up),
        skate_after: foot_skate_at(model, &edit.frames, &edit.contacts, &edit.up),
        pins: edit
            .pins
            .iter()
            .map(|p| {
                (
                    p.joint.clone(),
                    p.errors.len(),
                    p.mean_error(),
                    p.max_error(),
                )
            })
            .collect(),
        original: so.max,
        edited: se.max,
        pops: added_pops(&so, &se, margin)
            .into_iter()
            .map(|(j, e, o)| (model.joint_at(j).name.clone(), e, o))
            .collect(),
        pop_margin: margin,
        bends: bo
            .into_iter()
            .zip(be)
            .map(|((n, o), (_, e))| (n, o, e))
            .collect(),
        max_hips_offset: edit.max_hips_offset,
    }
}
