//! The generic forward kinematics: joint motions, the configuration step `q ⊕ v`, the world
//! poses of joints and frames, and the re-placement of a chain's free anchor joint.

use super::so3::*;
use super::{M3, Scalar, V3};
use crate::kinematics::KinematicsError;
use crate::math::{Iso3, Real};
#[cfg(doc)]
use crate::model::config::ConfigError;
use crate::model::{Chain, FrameId, JointId, JointKind, Model};
use nalgebra as na;

/// A rigid transform `x -> rotation x + translation`, named `a_from_b` like [`Iso3`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose<T> {
    /// The rotation matrix.
    pub rotation: M3<T>,
    /// The translation.
    pub translation: V3<T>,
}

impl<T: Scalar> Pose<T> {
    /// The identity.
    pub fn identity() -> Self {
        Pose {
            rotation: identity3(),
            translation: [k(0.0); 3],
        }
    }
    /// The constant pose of an [`Iso3`].
    pub fn from_iso(x: &Iso3) -> Self {
        let r = x.rotation.to_rotation_matrix();
        let m = r.matrix();
        let mut rotation = identity3();
        for (i, row) in rotation.iter_mut().enumerate() {
            for (j, e) in row.iter_mut().enumerate() {
                *e = k(m[(i, j)]);
            }
        }
        Pose {
            rotation,
            translation: lift_vec(&x.translation.vector),
        }
    }
    /// `self * other`: first `other`, then `self`.
    pub fn compose(&self, other: &Pose<T>) -> Pose<T> {
        Pose {
            rotation: mat_mul(&self.rotation, &other.rotation),
            translation: vadd(
                &mat_vec(&self.rotation, &other.translation),
                &self.translation,
            ),
        }
    }
    /// The inverse transform.
    pub fn inverse(&self) -> Pose<T> {
        let rt = transpose(&self.rotation);
        let t = mat_vec(&rt, &self.translation);
        Pose {
            rotation: rt,
            translation: [-t[0], -t[1], -t[2]],
        }
    }
    /// The image of the point `p`.
    pub fn transform_point(&self, p: &V3<T>) -> V3<T> {
        vadd(&mat_vec(&self.rotation, p), &self.translation)
    }
    /// The real parts as an [`Iso3`] (the rotation re-orthonormalised by nalgebra).
    pub fn to_iso(&self) -> Iso3 {
        let m = na::Matrix3::from_fn(|i, j| self.rotation[i][j].re());
        Iso3::from_parts(
            na::Translation3::new(
                self.translation[0].re(),
                self.translation[1].re(),
                self.translation[2].re(),
            ),
            na::UnitQuaternion::from_matrix(&m),
        )
    }
}

/// The motion of a joint for its coordinates `qj` (`q[q_index ..]`, quaternions unit), the
/// generic twin of [`crate::kinematics::joint_motion`]: fewer than the kind's
/// [`JointKind::nq`] values is refused ([`KinematicsError::JointCoordinates`]).
pub fn joint_motion<T: Scalar>(kind: &JointKind, qj: &[T]) -> Result<Pose<T>, KinematicsError> {
    crate::kinematics::check_joint_coordinates(kind, qj.len())?;
    Ok(joint_motion_at(kind, qj))
}

/// [`joint_motion`] for coordinates the library took from a checked configuration.
#[inline]
pub(crate) fn joint_motion_at<T: Scalar>(kind: &JointKind, qj: &[T]) -> Pose<T> {
    match kind {
        JointKind::Fixed => Pose::identity(),
        JointKind::Revolute { axis } => Pose {
            rotation: axis_angle(&lift_vec(axis), qj[0]),
            translation: [k(0.0); 3],
        },
        JointKind::Prismatic { axis } => Pose {
            rotation: identity3(),
            translation: vscale(&lift_vec(axis), qj[0]),
        },
        JointKind::Spherical => Pose {
            rotation: quaternion_matrix(qj[0], qj[1], qj[2], qj[3]),
            translation: [k(0.0); 3],
        },
        JointKind::Free => Pose {
            rotation: quaternion_matrix(qj[3], qj[4], qj[5], qj[6]),
            translation: [qj[0], qj[1], qj[2]],
        },
    }
}

/// The motion of every joint at the configuration `q ⊕ v`, for a tangent step `v` (length
/// `nv`) of any scalar: one-DOF joints at `q_k + v_k`, ball rotations `R exp(v)`, free joints
/// translated by `v[0..3]` in their placement frame and rotated by `R exp(v[3..6])`, as in
/// [`Model::integrate`]. A `q` or `v` of the wrong length is refused
/// ([`KinematicsError::Config`]: [`ConfigError::Length`] or [`ConfigError::TangentLength`]).
pub fn integrate_motions<T: Scalar>(
    model: &Model,
    q: &[Real],
    v: &[T],
) -> Result<Vec<Pose<T>>, KinematicsError> {
    model.check_q(q)?;
    model.check_v_len(v.len())?;
    Ok(integrate_motions_at(model, q, v))
}

/// [`integrate_motions`] for a `q` and `v` of the model's lengths (checked by the caller).
pub(crate) fn integrate_motions_at<T: Scalar>(model: &Model, q: &[Real], v: &[T]) -> Vec<Pose<T>> {
    model
        .joints()
        .iter()
        .map(|j| {
            let (i, s) = (j.q_index, j.v_index);
            let lifted: Vec<T> = q[i..i + j.kind.nq()].iter().map(|&x| k(x)).collect();
            match j.kind {
                JointKind::Fixed => Pose::identity(),
                JointKind::Revolute { .. } | JointKind::Prismatic { .. } => {
                    joint_motion_at(&j.kind, &[lifted[0] + v[s]])
                }
                JointKind::Spherical => {
                    let m = joint_motion_at(&j.kind, &lifted);
                    Pose {
                        rotation: mat_mul(&m.rotation, &exp_so3(&[v[s], v[s + 1], v[s + 2]])),
                        translation: m.translation,
                    }
                }
                JointKind::Free => {
                    let m = joint_motion_at(&j.kind, &lifted);
                    Pose {
                        rotation: mat_mul(&m.rotation, &exp_so3(&[v[s + 3], v[s + 4], v[s + 5]])),
                        translation: vadd(&m.translation, &[v[s], v[s + 1], v[s + 2]]),
                    }
                }
            }
        })
        .collect()
}

/// World pose of every joint for the joint motions `motions` (one per joint):
/// `world_from_joint[j] = world_from_joint[parent] * parent_from_joint * motion[j]`.
/// `motions` not of the model's joint count is refused ([`KinematicsError::Workspace`]).
pub fn forward_kinematics<T: Scalar>(
    model: &Model,
    motions: &[Pose<T>],
) -> Result<Vec<Pose<T>>, KinematicsError> {
    check_poses(model, &[motions.len()])?;
    Ok(forward_kinematics_at(model, motions))
}

/// Checks that every length of `lengths` (of `motions`, `world`) is the model's joint count.
fn check_poses(model: &Model, lengths: &[usize]) -> Result<(), KinematicsError> {
    let expected = model.joints().len();
    match lengths.iter().find(|&&found| found != expected) {
        Some(&found) => Err(KinematicsError::Workspace { expected, found }),
        None => Ok(()),
    }
}

/// [`forward_kinematics`] for motions of the model's joint count (checked by the caller).
pub(crate) fn forward_kinematics_at<T: Scalar>(model: &Model, motions: &[Pose<T>]) -> Vec<Pose<T>> {
    let mut world = vec![Pose::identity(); model.joints().len()];
    update_joints(model, motions, &mut world, 0..model.joints().len());
    world
}

pub(super) fn update_joints<T: Scalar>(
    model: &Model,
    motions: &[Pose<T>],
    world: &mut [Pose<T>],
    range: std::ops::Range<usize>,
) {
    for i in range {
        let j = &model.joints()[i];
        let local = Pose::from_iso(&j.parent_from_joint).compose(&motions[i]);
        world[i] = match j.parent {
            Some(p) => world[p.0].compose(&local),
            None => local,
        };
    }
}

/// Recomputes the world poses of the sub-tree of `root` (its ancestors' poses must be current).
/// `motions` or `world` not of the model's joint count ([`KinematicsError::Workspace`]) or a
/// `root` that is not the model's ([`KinematicsError::Model`]) is refused (nothing is written).
pub fn forward_kinematics_subtree<T: Scalar>(
    model: &Model,
    motions: &[Pose<T>],
    world: &mut [Pose<T>],
    root: JointId,
) -> Result<(), KinematicsError> {
    check_poses(model, &[motions.len(), world.len()])?;
    model.joint(root)?;
    forward_kinematics_subtree_at(model, motions, world, root);
    Ok(())
}

/// [`forward_kinematics_subtree`] for poses and a root of the model (checked by the caller).
pub(crate) fn forward_kinematics_subtree_at<T: Scalar>(
    model: &Model,
    motions: &[Pose<T>],
    world: &mut [Pose<T>],
    root: JointId,
) {
    update_joints(model, motions, world, root.0..model.subtree_end_at(root));
}

/// World pose of a frame, from the joint poses of [`forward_kinematics`]. `world` not of the
/// model's joint count ([`KinematicsError::Workspace`]) or an `f` that is not the model's
/// ([`KinematicsError::Model`]) is refused.
pub fn frame_pose<T: Scalar>(
    model: &Model,
    world: &[Pose<T>],
    f: FrameId,
) -> Result<Pose<T>, KinematicsError> {
    check_poses(model, &[world.len()])?;
    model.frame_info(f)?;
    Ok(frame_pose_at(model, world, f))
}

/// [`frame_pose`] for joint poses and a frame of the model (checked by the caller).
pub(crate) fn frame_pose_at<T: Scalar>(model: &Model, world: &[Pose<T>], f: FrameId) -> Pose<T> {
    let fr = model.frame_at(f);
    let placement = Pose::from_iso(&fr.joint_from_frame);
    match fr.joint {
        Some(j) => world[j.0].compose(&placement),
        None => placement,
    }
}

/// Re-places the chain's free anchor joint so that the base frame is at `world_from_base`
/// again: its motion becomes `world_from_placement^-1 * (world_from_base * base^-1) *
/// world_from_anchor`, then its sub-tree is updated. A chain without an anchor is left as it
/// is. The generic twin of [`crate::kinematics::anchor_base`]: `motions` or `world` not of the
/// model's joint count ([`KinematicsError::Workspace`]) or a chain that is not the model's is
/// refused as an error (nothing is written).
pub fn anchor_base<T: Scalar>(
    model: &Model,
    motions: &mut [Pose<T>],
    world: &mut [Pose<T>],
    chain: &Chain,
    world_from_base: &Pose<T>,
) -> Result<(), KinematicsError> {
    check_poses(model, &[motions.len(), world.len()])?;
    chain.check(model)?;
    anchor_base_trusted(model, motions, world, chain, world_from_base);
    Ok(())
}

/// [`anchor_base`] for poses and a chain of the model (checked by the caller).
pub(crate) fn anchor_base_trusted<T: Scalar>(
    model: &Model,
    motions: &mut [Pose<T>],
    world: &mut [Pose<T>],
    chain: &Chain,
    world_from_base: &Pose<T>,
) {
    let Some(a) = chain.anchor else { return };
    let current = frame_pose_at(model, world, chain.base);
    let correction = world_from_base.compose(&current.inverse());
    let joint = model.joint_at(a);
    let placement = Pose::from_iso(&joint.parent_from_joint);
    let world_from_placement = match joint.parent {
        Some(p) => world[p.0].compose(&placement),
        None => placement,
    };
    motions[a.0] = world_from_placement
        .inverse()
        .compose(&correction)
        .compose(&world[a.0]);
    forward_kinematics_subtree_at(model, motions, world, a);
}
