//! The one forward-kinematics routine, the one analytic Jacobian routine, and a
//! finite-difference Jacobian to check it against; [`serial`] is the same kinematics
//! precomputed for a serial chain of one-DOF joints (the robot-arm backend).

use crate::math::{Iso3, Quat, Real, Vec3, log_so3};
use crate::model::config::ConfigError;
use crate::model::config::quat_at;
use crate::model::{Chain, ChainError, Direction, FrameId, JointId, JointKind, Model, ModelError};
use nalgebra as na;

pub mod serial;
pub use serial::{MAX_SERIAL_DOF, SerialChain, SerialChainError, SerialState};

/// Why a checked kinematics call ([`forward_kinematics`], [`Workspace::frame_pose`], …)
/// refused its input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum KinematicsError {
    /// A configuration of the wrong length.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A workspace sized for another model.
    #[error("the workspace holds {found} joint poses, the model has {expected} joints")]
    Workspace {
        /// The model's joint count.
        expected: usize,
        /// The workspace's.
        found: usize,
    },
    /// A joint or frame id that is not the model's.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// A chain that is not the model's (other than by an id out of range, which is
    /// [`KinematicsError::Model`]).
    #[error(transparent)]
    Chain(ChainError),
    /// Fewer coordinates than a joint of this kind takes ([`joint_motion`]).
    #[error("a {kind} joint takes {expected} coordinates, got {found}")]
    JointCoordinates {
        /// The kind's name ([`JointKind::name`]).
        kind: &'static str,
        /// Its [`JointKind::nq`].
        expected: usize,
        /// How many were given.
        found: usize,
    },
    /// A chain joint index past a [`SerialChain`]'s joints.
    #[error("chain joint {index} is out of range: the chain has {count} moving joints")]
    ChainJoint {
        /// The index given.
        index: usize,
        /// The chain's moving joints ([`SerialChain::dof`]).
        count: usize,
    },
    /// Chain coordinates of other than one value per joint of a [`SerialChain`].
    #[error("the chain takes {expected} coordinates (one per moving joint), got {found}")]
    ChainCoordinates {
        /// The chain's [`SerialChain::dof`].
        expected: usize,
        /// How many were given.
        found: usize,
    },
    /// A buffer the caller gave that is too small for what is written into it.
    #[error("the {what} holds {found}, {needed} are needed")]
    Buffer {
        /// Which buffer.
        what: &'static str,
        /// How many entries are written.
        needed: usize,
        /// How many it has.
        found: usize,
    },
    /// A goal index that is not the problem's.
    #[error("goal index {index} is out of range: the problem has {count} goals")]
    Goal {
        /// The index given.
        index: usize,
        /// How many goals the problem has.
        count: usize,
    },
}

impl From<ChainError> for KinematicsError {
    fn from(e: ChainError) -> Self {
        match e {
            ChainError::Model(m) => KinematicsError::Model(m),
            other => KinematicsError::Chain(other),
        }
    }
}

/// Checks what the chain functions ([`chain_jacobian`], [`anchor_base`], …) read: the length of
/// `q`, the workspace's size and the chain's ids. Allocates nothing.
#[inline]
fn check_chain_input(
    model: &Model,
    q: &[Real],
    ws: &Workspace,
    chain: &Chain,
) -> Result<(), KinematicsError> {
    model.check_q(q)?;
    ws.check(model)?;
    chain.check(model)?;
    Ok(())
}

/// Everything forward kinematics writes: the world pose of every joint. Sized from the model
/// once and reused; [`forward_kinematics`] allocates nothing.
#[derive(Clone, Debug)]
pub struct Workspace {
    /// `world_from_joint[j]`: pose of joint `j` in the world.
    pub world_from_joint: Vec<Iso3>,
}

impl Workspace {
    /// A workspace sized for `model`.
    pub fn new(model: &Model) -> Self {
        Workspace {
            world_from_joint: vec![Iso3::identity(); model.joints().len()],
        }
    }
    /// World pose of a joint (after [`forward_kinematics`]), or
    /// [`ModelError::OutOfRange`] (`count` is the workspace's joint count, the model's for a
    /// workspace made for it) when `j` is not one of the model's joints.
    #[inline]
    pub fn joint_pose(&self, j: JointId) -> Result<&Iso3, KinematicsError> {
        self.world_from_joint
            .get(j.0)
            .ok_or(KinematicsError::Model(ModelError::OutOfRange {
                what: "joint",
                index: j.0,
                count: self.world_from_joint.len(),
            }))
    }
    /// [`Workspace::joint_pose`] for ids that came from the model (the library's own loops).
    #[inline]
    pub(crate) fn joint_pose_at(&self, j: JointId) -> &Iso3 {
        &self.world_from_joint[j.0]
    }
    /// World pose of a frame (after [`forward_kinematics`]), or an error for an id that is not
    /// `model`'s or a workspace sized for another model.
    #[inline]
    pub fn frame_pose(&self, model: &Model, f: FrameId) -> Result<Iso3, KinematicsError> {
        self.check(model)?;
        model.frame_info(f)?;
        Ok(self.frame_pose_at(model, f))
    }
    /// [`Workspace::frame_pose`] for ids that came from `model`, with the workspace made for it
    /// (the library's own loops).
    #[inline]
    pub(crate) fn frame_pose_at(&self, model: &Model, f: FrameId) -> Iso3 {
        let fr = model.frame_at(f);
        match fr.joint {
            Some(j) => self.world_from_joint[j.0] * fr.joint_from_frame,
            None => fr.joint_from_frame,
        }
    }
    /// Checks that this workspace is sized for `model`.
    #[inline]
    pub fn check(&self, model: &Model) -> Result<(), KinematicsError> {
        if self.world_from_joint.len() == model.joints().len() {
            Ok(())
        } else {
            Err(KinematicsError::Workspace {
                expected: model.joints().len(),
                found: self.world_from_joint.len(),
            })
        }
    }
    /// World position of a frame, or an error like [`Workspace::frame_pose`]'s.
    #[inline]
    pub fn frame_position(&self, model: &Model, f: FrameId) -> Result<Vec3, KinematicsError> {
        Ok(self.frame_pose(model, f)?.translation.vector)
    }
    /// [`Workspace::frame_position`] for ids that came from `model` (the library's own loops).
    #[inline]
    pub(crate) fn frame_position_at(&self, model: &Model, f: FrameId) -> Vec3 {
        self.frame_pose_at(model, f).translation.vector
    }
    /// World rotation of joint `j`'s placement frame (after [`forward_kinematics`]): its parent's
    /// world rotation times its placement rotation, so that the joint's world rotation is this
    /// times its local rotation. A world correction `R` of the joint is applied to its local
    /// rotation `L` as `P⁻¹ · R · P · L`.
    /// A workspace of another model or a `j` that is not the model's is refused as an error.
    #[inline]
    pub fn placement_rotation(&self, model: &Model, j: JointId) -> Result<Quat, KinematicsError> {
        self.check(model)?;
        model.joint(j)?;
        Ok(self.placement_rotation_at(model, j))
    }
    /// [`Workspace::placement_rotation`] for ids that came from `model`, with the workspace made
    /// for it (the library's own loops).
    #[inline]
    pub(crate) fn placement_rotation_at(&self, model: &Model, j: JointId) -> Quat {
        let joint = model.joint_at(j);
        match joint.parent {
            Some(p) => self.world_from_joint[p.0].rotation * joint.parent_from_joint.rotation,
            None => joint.parent_from_joint.rotation,
        }
    }
}

/// Checks that `len` coordinates are enough for a joint of this kind ([`JointKind::nq`]).
#[inline]
pub(crate) fn check_joint_coordinates(kind: &JointKind, len: usize) -> Result<(), KinematicsError> {
    if len >= kind.nq() {
        Ok(())
    } else {
        Err(KinematicsError::JointCoordinates {
            kind: kind.name(),
            expected: kind.nq(),
            found: len,
        })
    }
}

/// The motion of a joint for its coordinates `qj` (`q[q_index ..]`: the first
/// [`JointKind::nq`] values are read; fewer is [`KinematicsError::JointCoordinates`]).
#[inline]
pub fn joint_motion(kind: &JointKind, qj: &[Real]) -> Result<Iso3, KinematicsError> {
    check_joint_coordinates(kind, qj.len())?;
    Ok(joint_motion_at(kind, qj))
}

/// [`joint_motion`] for coordinates the library took from a checked configuration.
#[inline]
pub(crate) fn joint_motion_at(kind: &JointKind, qj: &[Real]) -> Iso3 {
    match kind {
        JointKind::Fixed => Iso3::identity(),
        JointKind::Revolute { axis } => Iso3::from_parts(
            na::Translation3::identity(),
            Quat::from_axis_angle(axis, qj[0]),
        ),
        JointKind::Prismatic { axis } => Iso3::from_parts(
            na::Translation3::from(axis.into_inner() * qj[0]),
            Quat::identity(),
        ),
        JointKind::Spherical => Iso3::from_parts(na::Translation3::identity(), quat_at(qj, 0)),
        JointKind::Free => {
            Iso3::from_parts(na::Translation3::new(qj[0], qj[1], qj[2]), quat_at(qj, 3))
        }
    }
}

#[inline]
fn update_joint(model: &Model, q: &[Real], ws: &mut Workspace, i: usize) {
    let j = &model.joints()[i];
    let local = j.parent_from_joint * joint_motion_at(&j.kind, &q[j.q_index..]);
    ws.world_from_joint[i] = match j.parent {
        Some(p) => ws.world_from_joint[p.0] * local,
        None => local,
    };
}

/// Forward kinematics: the world pose of every joint for configuration `q` (length `nq`, unit
/// quaternions; see [`Model::check_config`]) into a workspace made for `model`. A configuration
/// of the wrong length or a workspace of another model is refused as an error (nothing is
/// written then). Allocates nothing; the check is two length comparisons.
pub fn forward_kinematics(
    model: &Model,
    q: &[Real],
    ws: &mut Workspace,
) -> Result<(), KinematicsError> {
    check_fk_input(model, q, ws)?;
    fk_unchecked(model, q, ws);
    Ok(())
}

/// Forward kinematics for the library's own loops, whose `q` and `ws` were checked where they
/// entered (a solve, a clip, a rig built from the model). The lengths are still compared; a
/// mismatch here is a bug in the library, not a user error, and stops with a message.
#[inline]
pub(crate) fn fk_trusted(model: &Model, q: &[Real], ws: &mut Workspace) {
    if let Err(e) = check_fk_input(model, q, ws) {
        bad_fk_input(e);
    }
    fk_unchecked(model, q, ws);
}

#[inline]
fn check_fk_input(model: &Model, q: &[Real], ws: &Workspace) -> Result<(), KinematicsError> {
    model.check_q(q)?;
    ws.check(model)
}

#[cold]
#[inline(never)]
fn bad_fk_input(e: KinematicsError) -> ! {
    panic!("sinew internal error: forward kinematics of an unchecked input: {e}")
}

#[inline]
fn fk_unchecked(model: &Model, q: &[Real], ws: &mut Workspace) {
    for i in 0..model.joints().len() {
        update_joint(model, q, ws, i);
    }
}

/// Forward kinematics of the sub-tree of `root` only (its ancestors' poses must be current):
/// after a change of the coordinates of `root` and its descendants, the same poses as
/// [`forward_kinematics`] for less work. A configuration of the wrong length, a workspace of
/// another model or a `root` that is not the model's is refused as an error (nothing is written).
pub fn forward_kinematics_subtree(
    model: &Model,
    q: &[Real],
    ws: &mut Workspace,
    root: JointId,
) -> Result<(), KinematicsError> {
    check_fk_input(model, q, ws)?;
    model.joint(root)?;
    fk_subtree_unchecked(model, q, ws, root);
    Ok(())
}

/// [`forward_kinematics_subtree`] for the library's own loops (see [`fk_trusted`]).
#[inline]
pub(crate) fn fk_subtree_trusted(model: &Model, q: &[Real], ws: &mut Workspace, root: JointId) {
    if let Err(e) = check_fk_input(model, q, ws) {
        bad_fk_input(e);
    }
    fk_subtree_unchecked(model, q, ws, root);
}

#[inline]
fn fk_subtree_unchecked(model: &Model, q: &[Real], ws: &mut Workspace, root: JointId) {
    for i in root.0..model.subtree_end_at(root) {
        update_joint(model, q, ws, i);
    }
}

/// Calls `f(k, linear, angular)` for each degree of freedom `k` of joint `j`: the world-frame
/// velocity of the world point `p` (linear) and the angular velocity (angular) per unit of the
/// tangent coordinate `v[v_index + k]`. A revolute joint gives `(a x (p - o), a)`; a ball joint
/// three such columns with the axes of its own frame; a prismatic joint `(a, 0)`. Call after
/// [`forward_kinematics`]. A `q` of the wrong length, a workspace of another model or a `j` that
/// is not the model's is refused as an error (`f` is not called).
#[inline]
pub fn joint_columns(
    model: &Model,
    ws: &Workspace,
    q: &[Real],
    j: JointId,
    p: &Vec3,
    f: impl FnMut(usize, Vec3, Vec3),
) -> Result<(), KinematicsError> {
    check_fk_input(model, q, ws)?;
    model.joint(j)?;
    joint_columns_at(model, ws, q, j, p, f);
    Ok(())
}

/// [`joint_columns`] for the library's own loops, whose `q`, workspace and `j` come from the
/// model (checked where they entered).
#[inline]
pub(crate) fn joint_columns_at(
    model: &Model,
    ws: &Workspace,
    q: &[Real],
    j: JointId,
    p: &Vec3,
    mut f: impl FnMut(usize, Vec3, Vec3),
) {
    let joint = model.joint_at(j);
    let x = &ws.world_from_joint[j.0];
    let o = x.translation.vector;
    let r = p - o;
    match &joint.kind {
        JointKind::Fixed => {}
        JointKind::Revolute { axis } => {
            let a = x.rotation * axis.into_inner();
            f(0, a.cross(&r), a);
        }
        JointKind::Prismatic { axis } => {
            f(0, x.rotation * axis.into_inner(), Vec3::zeros());
        }
        JointKind::Spherical => {
            let m = x.rotation.to_rotation_matrix();
            for k in 0..3 {
                let a: Vec3 = m.matrix().column(k).into();
                f(k, a.cross(&r), a);
            }
        }
        JointKind::Free => {
            let local_rot = quat_at(q, joint.q_index + 3);
            let placement = (x.rotation * local_rot.inverse()).to_rotation_matrix();
            for k in 0..3 {
                f(k, placement.matrix().column(k).into(), Vec3::zeros());
            }
            let m = x.rotation.to_rotation_matrix();
            for k in 0..3 {
                let a: Vec3 = m.matrix().column(k).into();
                f(3 + k, a.cross(&r), a);
            }
        }
    }
}

/// The geometric Jacobian of the chain's effector frame with the base held: a 6 x `chain.nv`
/// matrix, rows `[linear; angular]` in world coordinates, columns in chain order (each joint's
/// DOFs in its own order). `Up` joints enter with the opposite sign; the columns of DOFs the chain
/// holds ([`Chain::moves_dof`]: a free base joint's translation) are zero. Call after
/// [`forward_kinematics`]; `out` is resized (no allocation when already that size). A `q` of the
/// wrong length, a workspace of another model or a chain with ids that are not the model's is
/// refused as an error (`out` is left as it is).
pub fn chain_jacobian(
    model: &Model,
    ws: &Workspace,
    q: &[Real],
    chain: &Chain,
    out: &mut na::DMatrix<Real>,
) -> Result<(), KinematicsError> {
    check_chain_input(model, q, ws, chain)?;
    let n = chain.nv_at(model);
    if out.shape() != (6, n) {
        *out = na::DMatrix::zeros(6, n);
    }
    let p = ws.frame_position_at(model, chain.effector);
    let mut col = 0;
    for cj in &chain.joints {
        let s = if cj.dir == Direction::Up { -1.0 } else { 1.0 };
        joint_columns_at(model, ws, q, cj.joint, &p, |k, lin, ang| {
            let c = col + k;
            // A DOF the chain holds (a free base joint's translation) moves nothing.
            let s = if chain.moves_dof_at(model, cj.joint, k) {
                s
            } else {
                0.0
            };
            out.fixed_view_mut::<3, 1>(0, c).copy_from(&(lin * s));
            out.fixed_view_mut::<3, 1>(3, c).copy_from(&(ang * s));
        });
        col += model.joint_at(cj.joint).kind.nv();
    }
    Ok(())
}

/// Moves the chain's anchor (a free joint above base and effector) so that the base frame is at
/// `world_from_base` again, then updates the anchor's sub-tree. A chain without an anchor is left
/// as it is. Call after [`forward_kinematics`] of the changed `q`. A `q` of the wrong length, a
/// workspace of another model or a chain that is not the model's is refused as an error (nothing
/// is written).
pub fn anchor_base(
    model: &Model,
    q: &mut [Real],
    ws: &mut Workspace,
    chain: &Chain,
    world_from_base: &Iso3,
) -> Result<(), KinematicsError> {
    check_chain_input(model, q, ws, chain)?;
    anchor_base_trusted(model, q, ws, chain, world_from_base);
    Ok(())
}

/// [`anchor_base`] for the library's own loops, whose `q`, workspace and chain come from the
/// model (checked where they entered).
#[inline]
pub(crate) fn anchor_base_trusted(
    model: &Model,
    q: &mut [Real],
    ws: &mut Workspace,
    chain: &Chain,
    world_from_base: &Iso3,
) {
    let Some(a) = chain.anchor else { return };
    let current = ws.frame_pose_at(model, chain.base);
    let correction = world_from_base * current.inverse();
    let joint = model.joint_at(a);
    let world_from_placement = match joint.parent {
        Some(p) => ws.world_from_joint[p.0] * joint.parent_from_joint,
        None => joint.parent_from_joint,
    };
    let motion = world_from_placement.inverse() * correction * ws.world_from_joint[a.0];
    let i = joint.q_index;
    let t = motion.translation.vector;
    q[i..i + 3].copy_from_slice(t.as_slice());
    // Renormalise: repeated re-anchoring would otherwise let rounding errors grow.
    let c = Quat::new_normalize(motion.rotation.into_inner()).coords;
    q[i + 3..i + 7].copy_from_slice(&[c[0], c[1], c[2], c[3]]);
    fk_subtree_trusted(model, q, ws, a);
}

/// Central finite-difference Jacobian of the chain's effector (same layout as
/// [`chain_jacobian`]), each column by stepping one tangent coordinate by `±h` through
/// [`Model::integrate`], with the base held by [`anchor_base`]. Allocates; for checks only.
/// Refuses what [`chain_jacobian`] refuses.
pub fn chain_jacobian_fd(
    model: &Model,
    q: &[Real],
    chain: &Chain,
    h: Real,
) -> Result<na::DMatrix<Real>, KinematicsError> {
    let mut ws = Workspace::new(model);
    check_chain_input(model, q, &ws, chain)?;
    let n = chain.nv_at(model);
    let mut out = na::DMatrix::zeros(6, n);
    fk_trusted(model, q, &mut ws);
    let base = ws.frame_pose_at(model, chain.base);
    let mut v = vec![0.0; model.nv()];
    let mut qp = q.to_vec();
    let mut col = 0;
    let eval = |v: &[Real], qp: &mut Vec<Real>, ws: &mut Workspace| {
        model.integrate_at(q, v, qp);
        fk_trusted(model, qp, ws);
        anchor_base_trusted(model, qp, ws, chain, &base);
        ws.frame_pose_at(model, chain.effector)
    };
    for cj in &chain.joints {
        let joint = model.joint_at(cj.joint);
        for k in 0..joint.kind.nv() {
            if !chain.moves_dof_at(model, cj.joint, k) {
                col += 1;
                continue;
            }
            v[joint.v_index + k] = h;
            let plus = eval(&v, &mut qp, &mut ws);
            v[joint.v_index + k] = -h;
            let minus = eval(&v, &mut qp, &mut ws);
            v[joint.v_index + k] = 0.0;
            let dl = (plus.translation.vector - minus.translation.vector) / (2.0 * h);
            let da = log_so3(&(plus.rotation * minus.rotation.inverse())) / (2.0 * h);
            out.fixed_view_mut::<3, 1>(0, col).copy_from(&dl);
            out.fixed_view_mut::<3, 1>(3, col).copy_from(&da);
            col += 1;
        }
    }
    Ok(out)
}
