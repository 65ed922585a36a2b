//! The report of a retarget: mapping, scale, tracking, feet, limits, smoothness and speed,
//! measured on the forward kinematics of the frames written.

use super::mapping::{BodyMap, KeyBody};
use super::plan::Plan;
use super::scale::Scale;
use super::solve::sole_height;
use super::{RetargetError, Target};
use crate::humanoid::Side;
use crate::kinematics::{Workspace, fk_trusted};
use crate::math::Real;
use crate::model::{JointKind, JointLimit, Model};
use std::time::Duration;

/// What a retarget did, per clip (lengths in metres unless said otherwise).
#[derive(Clone, Debug, PartialEq)]
pub struct RetargetReport {
    /// Key body, source frame, target frame.
    pub mapping: Vec<(String, String, String)>,
    /// The scale used.
    pub scale: Scale,
    /// Frames written.
    pub frames: usize,
    /// Frame rate [frames/s].
    pub fps: Real,
    /// Mean distance of the key bodies from their scaled targets [cm].
    pub tracking_mean_cm: Real,
    /// Largest distance of a key body from its scaled target [cm].
    pub tracking_max_cm: Real,
    /// Per key body with a target: name, mean and largest distance from it [cm].
    pub tracking_by_body: Vec<(String, Real, Real)>,
    /// Frames with a foot planted (both feet counted).
    pub contact_frames: usize,
    /// Mean horizontal slide of a planted foot from one contact frame to the next [mm/frame].
    pub foot_slide_mean_mm: Real,
    /// Largest such slide [mm/frame].
    pub foot_slide_max_mm: Real,
    /// Deepest a sole point goes below the ground [mm] (0 when none does).
    pub ground_penetration_mm: Real,
    /// (frame, joint) pairs outside the joint's range (by more than 1e-9).
    pub limit_violations: usize,
    /// (frame, coordinate) pairs moving faster than the joint's velocity limit (by more than
    /// 1e-9 of a step).
    pub velocity_violations: usize,
    /// Smallest distance between two self-collision capsules [m]; `None`: not measured.
    pub min_capsule_distance: Option<Real>,
    /// Largest change of one joint between two frames (a ball joint's turn angle) [rad or model
    /// units].
    pub max_joint_step: Real,
    /// Largest third difference of a joint's tangent coordinate over dt^3 [rad/s^3].
    pub max_jerk: Real,
    /// Frames solved per second (wall time of the plan and the solves).
    pub frames_per_second: Real,
    /// Frames whose foot went below the ground and was raised and solved again.
    pub raised_frames: usize,
    /// Frames the settling pass solved again and kept ([`super::settle`]).
    pub settled_frames: usize,
}

impl RetargetReport {
    /// Measures the solved `frames` (forward kinematics of each). Maps of other models, a frame
    /// of the wrong length, more frames than the plan has, or a plan whose per-frame targets
    /// are not all of its length, are refused.
    #[allow(clippy::too_many_arguments)]
    pub fn measure(
        src_model: &Model,
        src_map: &BodyMap,
        target: &Target,
        plan: &Plan,
        frames: &[Vec<Real>],
        fps: Real,
        time: Duration,
    ) -> Result<RetargetReport, RetargetError> {
        src_map.check_for(src_model, "source")?;
        target.check_plan(plan)?;
        if frames.len() > plan.n {
            return Err(RetargetError::FrameOutOfRange {
                frame: frames.len() - 1,
                frames: plan.n,
            });
        }
        for q in frames {
            target.model.check_q(q)?;
        }
        Ok(Self::measure_at(
            src_model, src_map, target, plan, frames, fps, time,
        ))
    }

    /// [`RetargetReport::measure`] of checked inputs.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn measure_at(
        src_model: &Model,
        src_map: &BodyMap,
        target: &Target,
        plan: &Plan,
        frames: &[Vec<Real>],
        fps: Real,
        time: Duration,
    ) -> RetargetReport {
        let m = &target.model;
        let unit = target.metres_per_unit;
        let mapping = KeyBody::ALL
            .into_iter()
            .filter_map(|k| {
                let t = target.map.get(k)?;
                let s = src_map.get(k)?;
                Some((
                    k.name(),
                    src_model.frame_at(s).name.clone(),
                    m.frame_at(t).name.clone(),
                ))
            })
            .collect();
        let mut ws = Workspace::new(m);
        let (mut sum, mut count, mut max) = (0.0, 0usize, 0.0 as Real);
        // Per body (pelvis, left and right ankle, then the secondary bodies): sum and max.
        let mut per = vec![(0.0 as Real, 0.0 as Real); 3 + plan.secondary.len()];
        let (mut slide_sum, mut slide_n, mut slide_max) = (0.0, 0usize, 0.0 as Real);
        let mut contact_frames = 0;
        let mut pen = 0.0 as Real;
        let mut prev_feet: [Option<crate::math::Vec3>; 2] = [None, None];
        let up = target.up;
        for (f, q) in frames.iter().enumerate() {
            fk_trusted(m, q, &mut ws);
            let mut track = |i: usize, d: Real| {
                sum += d;
                count += 1;
                max = max.max(d);
                per[i].0 += d;
                per[i].1 = per[i].1.max(d);
            };
            let pelvis = ws.frame_position_at(m, target.map.frame(KeyBody::Pelvis));
            track(0, (pelvis - plan.pelvis[f].translation.vector).norm());
            for s in Side::BOTH {
                let i = s as usize;
                let x = ws.frame_pose_at(m, target.map.frame(KeyBody::Ankle(s)));
                let p = x.translation.vector;
                track(1 + i, (p - plan.feet[i][f].translation.vector).norm());
                pen = pen.max(-sole_height(&x, &target.soles[i], &up, plan.ground));
                if plan.planted[i][f] {
                    contact_frames += 1;
                    if let Some(p0) = prev_feet[i] {
                        let d = p - p0;
                        let h = (d - up * up.dot(&d)).norm();
                        slide_sum += h;
                        slide_n += 1;
                        slide_max = slide_max.max(h);
                    }
                    prev_feet[i] = Some(p);
                } else {
                    prev_feet[i] = None;
                }
            }
            for (i, (k, pos)) in plan.secondary.iter().enumerate() {
                track(
                    3 + i,
                    (ws.frame_position_at(m, target.map.frame(*k)) - pos[f]).norm(),
                );
            }
        }
        // Limits, speeds, smoothness.
        let dt = 1.0 / fps;
        let mut limit_violations = 0;
        let mut velocity_violations = 0;
        let (mut max_step, mut max_jerk) = (0.0 as Real, 0.0 as Real);
        let nv = m.nv();
        let mut d = vec![vec![0.0; nv]; 3];
        for (f, q) in frames.iter().enumerate() {
            for j in m.joints() {
                if let JointLimit::Range { lower, upper } = j.limit
                    && j.kind.nq() == 1
                    && (q[j.q_index] < lower - 1e-9 || q[j.q_index] > upper + 1e-9)
                {
                    limit_violations += 1;
                }
            }
            if f == 0 {
                continue;
            }
            d.rotate_right(1);
            m.difference_at(&frames[f - 1], q, &mut d[0]);
            for j in m.joints() {
                // A joint's change: the angle of a ball joint's turn, a one-DOF joint's value
                // (the floating base's is not a joint's).
                let v0 = j.v_index;
                match j.kind {
                    JointKind::Spherical => {
                        let r = &d[0][v0..v0 + 3];
                        max_step = max_step.max((r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt());
                    }
                    JointKind::Revolute { .. } | JointKind::Prismatic { .. } => {
                        max_step = max_step.max(d[0][v0].abs());
                    }
                    _ => {}
                }
                for k in j.v_index..j.v_index + j.kind.nv() {
                    let step = d[0][k].abs();
                    if let Some(v) = j.velocity_limit
                        && step > v * dt * (1.0 + 1e-9) + 1e-12
                    {
                        velocity_violations += 1;
                    }
                    if f >= 3 && j.kind != JointKind::Free {
                        let jerk = (d[0][k] - 2.0 * d[1][k] + d[2][k]).abs() / (dt * dt * dt);
                        max_jerk = max_jerk.max(jerk);
                    }
                }
            }
        }
        // Self-collision: the smallest distance over every pair of the capsule set.
        let min_capsule_distance = target.capsules.as_ref().map(|set| {
            let mut best = Real::INFINITY;
            for q in frames {
                fk_trusted(m, q, &mut ws);
                for &(i, j) in &set.pairs {
                    let (a, b) = (&set.capsules[i], &set.capsules[j]);
                    let (a0, a1) = a.world_at(m, &ws);
                    let (b0, b1) = b.world_at(m, &ws);
                    best = best.min(crate::collision::capsule_distance(
                        &a0, &a1, a.radius, &b0, &b1, b.radius,
                    ));
                }
            }
            best * unit
        });
        let secs = time.as_secs_f64();
        let nf = frames.len().max(1) as Real;
        let names = [
            KeyBody::Pelvis,
            KeyBody::Ankle(Side::Left),
            KeyBody::Ankle(Side::Right),
        ]
        .into_iter()
        .chain(plan.secondary.iter().map(|s| s.0));
        let tracking_by_body = names
            .zip(&per)
            .map(|(k, &(s, mx))| (k.name(), 100.0 * unit * s / nf, 100.0 * unit * mx))
            .collect();
        RetargetReport {
            mapping,
            scale: plan.scale,
            frames: frames.len(),
            fps,
            tracking_mean_cm: mean_in(100.0 * unit, sum, count),
            tracking_max_cm: 100.0 * unit * max,
            tracking_by_body,
            contact_frames,
            foot_slide_mean_mm: mean_in(1000.0 * unit, slide_sum, slide_n),
            foot_slide_max_mm: 1000.0 * unit * slide_max,
            ground_penetration_mm: 1000.0 * unit * pen.max(0.0),
            limit_violations,
            velocity_violations,
            min_capsule_distance,
            max_joint_step: max_step,
            max_jerk,
            frames_per_second: if secs > 0.0 {
                frames.len() as Real / secs
            } else {
                0.0
            },
            raised_frames: 0,
            settled_frames: 0,
        }
    }
}

/// The mean of `n` values summing to `sum`, times `scale` (`scale * sum / n`), 0 when `n` is 0.
fn mean_in(scale: Real, sum: Real, n: usize) -> Real {
    if n > 0 { scale * sum / n as Real } else { 0.0 }
}
