//! Any model and clip as a BVH document (for converting glTF or URDF motion to BVH).

use super::{BvhDocument, BvhJoint, Channel, rotation_to_euler};
use crate::kinematics::{KinematicsError, joint_motion_at};
use crate::math::Real;
use crate::model::{JointKind, Model};

/// Why a model's frames cannot be written as BVH.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FromModelError {
    /// BVH has one `ROOT`; the model has several root joints.
    #[error("BVH has one ROOT, but the model has {} root joints ({})", .0.len(), .0.join(", "))]
    SeveralRoots(Vec<String>),
    /// A frame of the wrong length or with a value that is not finite.
    #[error("frame {frame}: {what}")]
    BadFrame {
        /// The frame.
        frame: usize,
        /// What is wrong.
        what: String,
    },
    /// Two joints whose names become one once made fit for BVH.
    #[error("joints '{0}' and '{1}' would have the same BVH name '{2}'")]
    NameClash(String, String, String),
    /// The rotation order is not three different axes.
    #[error("the rotation order must name three different axes, got {0:?}")]
    Order([usize; 3]),
}

/// A name fit for a BVH `JOINT` line: white space and braces become `_`.
fn bvh_name(name: &str, j: usize) -> String {
    let s: String = name
        .chars()
        .map(|c| {
            if c.is_whitespace() || c == '{' || c == '}' {
                '_'
            } else {
                c
            }
        })
        .collect();
    if s.is_empty() { format!("joint{j}") } else { s }
}

/// The BVH document of `frames` of `model`: one BVH joint per model joint (same names, white
/// space and braces made `_`), each joint's `OFFSET` its placement's translation; a joint that
/// translates (free, prismatic) has `Xposition Yposition Zposition` channels (added to the
/// offset), every joint that turns, or whose placement turns, has three rotation channels in
/// `order` (axes 0 = X, 1 = Y, 2 = Z; e.g. `[2, 0, 1]` for `Zrotation Xrotation Yrotation`)
/// carrying its whole local rotation (placement rotation times motion), Euler angles continuous
/// from frame to frame. Frames of the model attached to a joint become its End Sites (their
/// positions; BVH names them `<joint>_end`, `<joint>_end2`, ...). Forward kinematics of the
/// document read back equals the model's for every joint and frame position.
pub fn document_from_model(
    model: &Model,
    frames: &[Vec<Real>],
    frame_time: Real,
    order: [usize; 3],
) -> Result<BvhDocument, FromModelError> {
    if order.iter().any(|&a| a > 2)
        || order[0] == order[1]
        || order[1] == order[2]
        || order[0] == order[2]
    {
        return Err(FromModelError::Order(order));
    }
    let roots: Vec<String> = model
        .roots()
        .map(|r| model.joint_at(r).name.clone())
        .collect();
    if roots.len() > 1 {
        return Err(FromModelError::SeveralRoots(roots));
    }
    let rot_ch = |a: usize| [Channel::Xrotation, Channel::Yrotation, Channel::Zrotation][a];
    let mut joints: Vec<BvhJoint> = Vec::with_capacity(model.joints().len());
    let mut seen = std::collections::HashMap::new();
    // Per joint: (has position channels, has rotation channels).
    let mut layout = Vec::with_capacity(model.joints().len());
    for (j, joint) in model.joints().iter().enumerate() {
        let name = bvh_name(&joint.name, j);
        if let Some(other) = seen.insert(name.clone(), joint.name.clone()) {
            return Err(FromModelError::NameClash(other, joint.name.clone(), name));
        }
        let p = &joint.parent_from_joint;
        let moves = matches!(joint.kind, JointKind::Free | JointKind::Prismatic { .. });
        let turns = !matches!(joint.kind, JointKind::Fixed | JointKind::Prismatic { .. })
            || p.rotation.angle() > 1e-12;
        let mut channels = Vec::new();
        if moves {
            channels.extend([Channel::Xposition, Channel::Yposition, Channel::Zposition]);
        }
        if turns {
            channels.extend(order.map(rot_ch));
        }
        let t = p.translation.vector;
        joints.push(BvhJoint {
            name,
            parent: joint.parent.map(|p| p.0),
            offset: [t.x, t.y, t.z],
            channels,
            end_sites: Vec::new(),
        });
        layout.push((moves, turns));
    }
    let own: std::collections::HashSet<usize> = (0..model.joints().len())
        .map(|j| model.joint_frame_at(crate::model::JointId(j)).0)
        .collect();
    for (f, fr) in model.frames().iter().enumerate() {
        if let (false, Some(j)) = (own.contains(&f), fr.joint) {
            let t = fr.joint_from_frame.translation.vector;
            joints[j.0].end_sites.push([t.x, t.y, t.z]);
        }
    }
    let doc_nc: usize = joints.iter().map(|j| j.channels.len()).sum();
    let deg = 180.0 / std::f64::consts::PI;
    let mut motion = Vec::with_capacity(doc_nc * frames.len());
    let mut prev: Vec<Option<[Real; 3]>> = vec![None; model.joints().len()];
    for (f, q) in frames.iter().enumerate() {
        if q.len() != model.nq() {
            return Err(FromModelError::BadFrame {
                frame: f,
                what: format!("{} values where the model has {}", q.len(), model.nq()),
            });
        }
        if let Some(joint) = model.joints().iter().find(|j| {
            q[j.q_index..j.q_index + j.kind.nq()]
                .iter()
                .any(|v| !v.is_finite())
        }) {
            return Err(FromModelError::BadFrame {
                frame: f,
                what: format!("joint '{}' has a value that is not finite", joint.name),
            });
        }
        for (j, joint) in model.joints().iter().enumerate() {
            let local = joint.parent_from_joint * joint_motion_at(&joint.kind, &q[joint.q_index..]);
            let (moves, turns) = layout[j];
            if moves {
                let d = local.translation.vector - joint.parent_from_joint.translation.vector;
                motion.extend([d.x, d.y, d.z]);
            }
            if turns {
                let a = rotation_to_euler(order, &local.rotation, prev[j]);
                prev[j] = Some(a);
                motion.extend(a.map(|v| v * deg));
            }
        }
    }
    Ok(BvhDocument {
        joints,
        frame_time,
        num_frames: frames.len(),
        motion,
    })
}

/// [`document_from_model`] read back as a [`Bvh`](super::Bvh) (named `name`): a BVH character
/// with the model's joint names (white space made `_`), the same world positions on every
/// frame, and its clip; for showing or editing any model's motion where a BVH one is expected.
pub fn bvh_of_model(
    model: &Model,
    frames: &[Vec<Real>],
    frame_time: Real,
    name: &str,
    order: [usize; 3],
) -> Result<super::Bvh, FromModelError> {
    let doc = document_from_model(model, frames, frame_time, order)?;
    super::from_document(doc, name, &super::BvhOptions::default()).map_err(|e| {
        FromModelError::BadFrame {
            frame: 0,
            what: e.to_string(),
        }
    })
}

/// The configurations of `to` whose joints have the local transforms that `frames` give the
/// joints of the same name in `from` (names compared as [`document_from_model`] writes them):
/// the way back from [`bvh_of_model`]. A joint of `to` takes the rotation (ball and free joints)
/// and translation (free joints) of its namesake relative to its own placement; joints without a
/// namesake stay neutral.
///
/// A configuration of the wrong length for `from` is refused ([`KinematicsError::Config`]).
pub fn transfer_frames(
    from: &Model,
    to: &Model,
    frames: &[Vec<Real>],
) -> Result<Vec<Vec<Real>>, KinematicsError> {
    for q in frames {
        from.check_q(q)?;
    }
    Ok(transfer_frames_at(from, to, frames))
}

/// [`transfer_frames`] for configurations of `from`.
fn transfer_frames_at(from: &Model, to: &Model, frames: &[Vec<Real>]) -> Vec<Vec<Real>> {
    let map: Vec<Option<usize>> = to
        .joints()
        .iter()
        .enumerate()
        .map(|(j, joint)| {
            let n = bvh_name(&joint.name, j);
            from.joints()
                .iter()
                .enumerate()
                .position(|(k, f)| f.name == joint.name || bvh_name(&f.name, k) == n)
        })
        .collect();
    frames
        .iter()
        .map(|q| {
            let mut out = to.neutral();
            for (j, joint) in to.joints().iter().enumerate() {
                let Some(k) = map[j] else { continue };
                let f = &from.joints()[k];
                let local = f.parent_from_joint * joint_motion_at(&f.kind, &q[f.q_index..]);
                let m = joint.parent_from_joint.inverse() * local;
                let i = joint.q_index;
                match joint.kind {
                    JointKind::Spherical => {
                        crate::model::config::set_quat(&mut out, i, &m.rotation)
                    }
                    JointKind::Free => {
                        out[i..i + 3].copy_from_slice(m.translation.vector.as_slice());
                        crate::model::config::set_quat(&mut out, i + 3, &m.rotation);
                    }
                    _ => {}
                }
            }
            out
        })
        .collect()
}
