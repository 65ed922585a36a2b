//! Writing edited frames back into the layout of the BVH file they came from.

use super::{Bvh, BvhDocument, Clip, rotation_to_euler};
use crate::kinematics::KinematicsError;
use crate::math::Real;
use crate::model::{JointId, JointKind, Model};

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
/// frame: closest to the original file's angles). An edited or clip frame of the wrong length
/// for the model is refused ([`KinematicsError::Config`]); `original` must be the document
/// `bvh` was read from.
pub fn document_preserving(
    bvh: &Bvh,
    original: &BvhDocument,
    clip: &Clip,
    edited: &[Vec<Real>],
) -> Result<BvhDocument, KinematicsError> {
    for q in edited.iter().chain(&clip.frames) {
        bvh.model.check_q(q)?;
    }
    Ok(document_preserving_at(bvh, original, clip, edited))
}

/// [`document_preserving`] for frames of the model.
fn document_preserving_at(
    bvh: &Bvh,
    original: &BvhDocument,
    clip: &Clip,
    edited: &[Vec<Real>],
) -> BvhDocument {
    let model = &bvh.model;
    let nc = original.num_channels();
    let deg = 180.0 / std::f64::consts::PI;
    // Per BVH joint: channel offset, count, the model coordinates it owns, and its writer.
    let groups: Vec<Group> = (0..original.joints.len())
        .map(|b| {
            let bj = &original.joints[b];
            let o = original.channel_offset_at(b);
            let len = bj.channels.len();
            let joints = model_joints_of(model, original, b);
            let qs = joints
                .iter()
                .map(|&j| {
                    let jj = model.joint_at(j);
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
                ([j], &[a0, a1, a2]) => match model.joint_at(*j).kind {
                    JointKind::Spherical if len == 3 => Writer::Ball {
                        q: model.joint_at(*j).q_index,
                        axes: [a0, a1, a2],
                    },
                    JointKind::Free if len == 6 => Writer::Free {
                        q: model.joint_at(*j).q_index,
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
        let orig_row = original.frame(f);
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
                    let r = crate::model::config::quat_at(q, *i);
                    write_rot(row, rotation_to_euler(*axes, &r, near_angles(o)));
                }
                Writer::Free { q: i, axes } => {
                    for (c, slot) in bj_channels.iter().zip(row[o..o + len].iter_mut()) {
                        if !c.is_rotation() {
                            *slot = q[i + c.axis()] / bvh.scale;
                        }
                    }
                    let r = crate::model::config::quat_at(q, i + 3);
                    write_rot(row, rotation_to_euler(*axes, &r, near_angles(o)));
                }
                Writer::General => {
                    if !general_done && needs_general {
                        bvh.q_to_row_at(q, near_row, &mut general);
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
