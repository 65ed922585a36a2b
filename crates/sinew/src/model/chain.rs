//! Chains: the path of joints from a base frame to an effector frame through the tree.

use super::{FrameId, JointId, JointKind, Model, ModelError};

/// Which way a chain joint turns relative to the path from base to effector.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum Direction {
    /// The joint lies between the branching point and the effector: it moves the effector
    /// as usual.
    Down,
    /// The joint lies between the base and the branching point (the path runs up through the
    /// hierarchy): with the base held, turning it by `+a` turns the effector side by `-a`.
    Up,
}

/// What a base that is a joint's own frame holds.
///
/// A base frame is held fixed while the chains from it move. With [`BaseHold::Position`] (the
/// default) only the base joint's **position** is held: its own rotation (a ball joint's, a
/// hinge's, the rotation of a free root) is the chain's first joint, as in the textbook two-link
/// problem and in animation tools, where the upper-arm or hip joint is the chain's root and
/// turns. With [`BaseHold::Pose`] the base joint's whole frame is held, rotation included, so the
/// chain starts at the next joint.
///
/// The mode only matters for a base that is a joint's own frame with a rotation of its own, and
/// that is an ancestor of the effector. A frame that is not a joint's own (an End Site, a URDF
/// link, a world frame) has no degree of freedom of its own and is held whole in both modes; so is
/// a prismatic joint's frame (its motion would move the base). A chain that runs up through the
/// hierarchy from the base (a planted toe to a hand) has the base joint's rotation in it anyway,
/// turning the body above it, while the root is re-placed to keep the base frame's pose.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq, Hash)]
pub enum BaseHold {
    /// Hold the base joint's position; its own rotation is part of the chain (the default).
    #[default]
    Position,
    /// Hold the base joint's whole frame, position and orientation.
    Pose,
}

impl BaseHold {
    /// The name used on the command line: `position` or `pose`.
    pub fn as_str(&self) -> &'static str {
        match self {
            BaseHold::Position => "position",
            BaseHold::Pose => "pose",
        }
    }
}

/// One joint of a chain.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub struct ChainJoint {
    /// The joint.
    pub joint: JointId,
    /// Its direction along the chain.
    pub dir: Direction,
}

/// The moving joints between a base frame and an effector frame, ordered from the base to the
/// effector. A base that is not an ancestor of the effector (a planted toe, reaching with a hand)
/// makes the path run up through the hierarchy: the joints from the base up to the branching
/// point are [`Direction::Up`], and the floating joint above both ([`Chain::anchor`]) is moved
/// after every step so that the base stays where it is in the world.
#[derive(Clone, Debug, PartialEq)]
pub struct Chain {
    /// The frame held fixed.
    pub base: FrameId,
    /// The frame that is moved to the goal.
    pub effector: FrameId,
    /// Moving joints from base to effector (fixed joints are skipped).
    pub joints: Vec<ChainJoint>,
    /// The free joint re-placed after each step to keep the base fixed, when the chain has
    /// `Up` joints.
    pub anchor: Option<JointId>,
    /// The base's own joint, when its rotation is part of the chain ([`BaseHold::Position`]): it
    /// is then the first of [`Chain::joints`] (`Down`), and its position stays where it is. For a
    /// free joint only the rotation moves: its translation coordinates are held (see
    /// [`Chain::moves_dof`]).
    pub base_joint: Option<JointId>,
}

/// Errors in making a chain.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ChainError {
    /// A name lookup failed.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The path runs up from the base but no floating joint above both ends can keep the base fixed.
    #[error(
        "the chain from '{base}' to '{effector}' runs up through the hierarchy, but no free (floating) joint above both can keep the base fixed"
    )]
    NoAnchor {
        /// Base frame name.
        base: String,
        /// Effector frame name.
        effector: String,
    },
    /// A chain whose anchor is not a free joint of the model ([`Chain::check`]: a chain made for
    /// another model).
    #[error("the chain's anchor '{joint}' is not a free (floating) joint of this model")]
    NotFreeAnchor {
        /// The joint named as anchor.
        joint: String,
    },
}

/// The DOFs of a joint of this kind that turn it about its own origin: all of a revolute or
/// spherical joint, the rotation (`3..6`) of a free joint, none of a fixed or prismatic joint.
pub(crate) fn rotation_dofs(kind: &JointKind) -> std::ops::Range<usize> {
    match kind {
        JointKind::Revolute { .. } => 0..1,
        JointKind::Spherical => 0..3,
        JointKind::Free => 3..6,
        JointKind::Fixed | JointKind::Prismatic { .. } => 0..0,
    }
}

/// Ancestors-or-self of `j`, from `j` upward.
pub(crate) fn ancestors(model: &Model, mut j: Option<JointId>) -> Vec<JointId> {
    let mut out = Vec::new();
    while let Some(id) = j {
        out.push(id);
        j = model.joints[id.0].parent;
    }
    out
}

impl Chain {
    /// The chain from `base` to `effector` (frame ids) with the base's whole frame held
    /// ([`BaseHold::Pose`]): the moving joints strictly between the two frames.
    pub fn new(model: &Model, base: FrameId, effector: FrameId) -> Result<Chain, ChainError> {
        Chain::with_hold(model, base, effector, BaseHold::Pose)
    }

    /// The chain from `base` to `effector` with the base held as `hold` says: with
    /// [`BaseHold::Position`], a base that is the own frame of a revolute, spherical or free joint
    /// that is an ancestor of the effector puts that joint's rotation first in the chain
    /// ([`Chain::base_joint`]); otherwise the chain is that of [`Chain::new`].
    pub fn with_hold(
        model: &Model,
        base: FrameId,
        effector: FrameId,
        hold: BaseHold,
    ) -> Result<Chain, ChainError> {
        model.frame_info(base)?;
        model.frame_info(effector)?;
        let jb = model.frames[base.0].joint;
        let je = model.frames[effector.0].joint;
        let anc_b = ancestors(model, jb);
        let anc_e = ancestors(model, je);
        let moving = |j: &JointId| model.joints[j.0].kind.nv() > 0;
        let mut joints: Vec<ChainJoint> = anc_b
            .iter()
            .filter(|j| !anc_e.contains(j) && moving(j))
            .map(|&joint| ChainJoint {
                joint,
                dir: Direction::Up,
            })
            .collect();
        let mut down: Vec<ChainJoint> = anc_e
            .iter()
            .filter(|j| !anc_b.contains(j) && moving(j))
            .map(|&joint| ChainJoint {
                joint,
                dir: Direction::Down,
            })
            .collect();
        down.reverse();
        let has_up = !joints.is_empty();
        joints.extend(down);
        let anchor = if has_up {
            let a = anc_e
                .iter()
                .find(|j| anc_b.contains(j) && model.joints[j.0].kind == JointKind::Free)
                .copied();
            if a.is_none() {
                return Err(ChainError::NoAnchor {
                    base: model.frames[base.0].name.clone(),
                    effector: model.frames[effector.0].name.clone(),
                });
            }
            a
        } else {
            None
        };
        // The base's own rotation, first in the chain: only for a joint's own frame (frame ids
        // below the joint count are the joints' frames), a rotation that leaves the joint's origin
        // where it is, and an effector below it (a chain that runs up has the base joint already).
        let base_joint = match (hold, jb) {
            (BaseHold::Position, Some(b))
                if base.0 == b.0
                    && !has_up
                    && anc_e.contains(&b)
                    && !rotation_dofs(&model.joints[b.0].kind).is_empty() =>
            {
                joints.insert(
                    0,
                    ChainJoint {
                        joint: b,
                        dir: Direction::Down,
                    },
                );
                Some(b)
            }
            _ => None,
        };
        Ok(Chain {
            base,
            effector,
            joints,
            anchor,
            base_joint,
        })
    }

    /// False only for the DOFs of `joint` that the chain holds: the translation (`k < 3`) of a
    /// free joint that is the chain's [`base_joint`](Chain::base_joint). Every other DOF of a
    /// chain joint moves. [`ModelError::OutOfRange`] when `joint` is not one of `model`'s.
    pub fn moves_dof(&self, model: &Model, joint: JointId, k: usize) -> Result<bool, ModelError> {
        model.joint(joint)?;
        Ok(self.moves_dof_at(model, joint, k))
    }

    /// [`Chain::moves_dof`] for a chain and joint of `model` (checked where they entered).
    #[inline]
    pub(crate) fn moves_dof_at(&self, model: &Model, joint: JointId, k: usize) -> bool {
        self.base_joint != Some(joint) || rotation_dofs(&model.joints[joint.0].kind).contains(&k)
    }

    /// Checks that every id of the chain (base, effector, joints, anchor, base joint) is one of
    /// `model`'s ([`ModelError::OutOfRange`] otherwise), and that its anchor is a free joint (a
    /// chain made for another model may name a joint of another kind there).
    pub fn check(&self, model: &Model) -> Result<(), ChainError> {
        model.frame_info(self.base)?;
        model.frame_info(self.effector)?;
        for cj in &self.joints {
            model.joint(cj.joint)?;
        }
        if let Some(b) = self.base_joint {
            model.joint(b)?;
        }
        if let Some(a) = self.anchor {
            let joint = model.joint(a)?;
            if joint.kind != JointKind::Free {
                return Err(ChainError::NotFreeAnchor {
                    joint: joint.name.clone(),
                });
            }
        }
        Ok(())
    }

    /// The chain between two frames given by name.
    pub fn by_name(model: &Model, base: &str, effector: &str) -> Result<Chain, ChainError> {
        Chain::new(model, model.frame(base)?, model.frame(effector)?)
    }

    /// Number of degrees of freedom along the chain (each joint's all, a held translation of a
    /// free [`base_joint`](Chain::base_joint) included: the Jacobian keeps one column per DOF).
    /// [`ModelError::OutOfRange`] for a chain with a joint that is not one of `model`'s.
    pub fn nv(&self, model: &Model) -> Result<usize, ModelError> {
        self.joints
            .iter()
            .map(|c| model.joint(c.joint).map(|j| j.kind.nv()))
            .sum()
    }

    /// [`Chain::nv`] for a chain of `model` (checked where it entered).
    #[inline]
    pub(crate) fn nv_at(&self, model: &Model) -> usize {
        self.joints
            .iter()
            .map(|c| model.joints[c.joint.0].kind.nv())
            .sum()
    }
}
