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
}

/// Errors in making a chain.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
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
    /// The chain from `base` to `effector` (frame ids).
    pub fn new(model: &Model, base: FrameId, effector: FrameId) -> Result<Chain, ChainError> {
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
        Ok(Chain {
            base,
            effector,
            joints,
            anchor,
        })
    }

    /// The chain between two frames given by name.
    pub fn by_name(model: &Model, base: &str, effector: &str) -> Result<Chain, ChainError> {
        Chain::new(model, model.frame(base)?, model.frame(effector)?)
    }

    /// Number of degrees of freedom along the chain.
    pub fn nv(&self, model: &Model) -> usize {
        self.joints
            .iter()
            .map(|c| model.joints[c.joint.0].kind.nv())
            .sum()
    }
}
