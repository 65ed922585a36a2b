//! The kinematic model: an immutable tree of joints with fixed placements, and named frames.
//!
//! A [`Model`] is built once (by [`ModelBuilder`], or from a BVH or URDF file) and never changed.
//! Joints are stored parents-first in depth-first order, so forward kinematics is one loop and the
//! sub-tree of joint `j` is the index range `j .. model.subtree_end(j)`.
//!
//! # Configuration layout
//!
//! A configuration `q` is a flat `[Real]` of length [`Model::nq`]; a tangent step `v` has length
//! [`Model::nv`]. Each joint owns `q[q_index .. q_index + nq]` and `v[v_index .. v_index + nv]`:
//!
//! | kind | nq | q | nv | v |
//! |---|---|---|---|---|
//! | fixed | 0 | | 0 | |
//! | revolute | 1 | angle [rad] | 1 | angle [rad] |
//! | prismatic | 1 | displacement [model units] | 1 | displacement |
//! | spherical | 4 | unit quaternion `x, y, z, w` | 3 | rotation vector in the joint's own (child) frame [rad] |
//! | free | 7 | translation `x, y, z` then quaternion `x, y, z, w` | 6 | translation in the placement frame, then rotation vector in the child frame |
//!
//! The pose of joint `j` in the world is
//! `world_from_joint[j] = world_from_joint[parent] * parent_from_joint * motion(q_j)`.

mod builder;
mod chain;
pub mod config;
mod dofs;
mod floating;
mod limit;
pub use floating::FLOATING_BASE_JOINT;
pub use limit::LimitSummary;

/// Largest distance, in model units, that a model may place any joint or frame from the root of
/// its tree at rest: the sum along the chain of the lengths of the placements (and of the largest
/// travel of each limited prismatic joint). Forward kinematics multiplies and adds these lengths,
/// and the solvers square differences of positions; with every length within 1e12, squared
/// distances stay within 1e24 and sums of many of them far from the f64 overflow near 1.8e308
/// (squares overflow for values above about 1.3e154), while a length of 1e12 still keeps
/// sixteen significant digits. [`ModelBuilder::finish`] refuses models that go further; the BVH
/// and URDF readers refuse such files first, naming the joint and the line.
pub const MAX_REACH: Real = 1e12;

/// Deepest joint nesting the file readers accept (BVH `JOINT` blocks, URDF joint chains); the
/// root is at depth 1. Deeper trees are refused with an error naming the limit.
pub const MAX_DEPTH: usize = 512;

pub use builder::ModelBuilder;
pub(crate) use chain::rotation_dofs;
pub use chain::{BaseHold, Chain, ChainError, ChainJoint, Direction};

use crate::math::{Iso3, Real, UnitVec3};
use std::collections::HashMap;

/// Index of a joint in a [`Model`].
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct JointId(pub usize);

/// Index of a frame in a [`Model`]. Every joint has a frame of its own name; end sites, URDF links
/// and tool frames are frames too.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct FrameId(pub usize);

/// The motion a joint allows.
#[derive(Clone, Debug, PartialEq)]
pub enum JointKind {
    /// No motion.
    Fixed,
    /// Rotation about a unit axis given in the joint's placement frame.
    Revolute {
        /// The rotation axis (unit, placement frame).
        axis: UnitVec3,
    },
    /// Translation along a unit axis given in the joint's placement frame.
    Prismatic {
        /// The translation axis (unit, placement frame).
        axis: UnitVec3,
    },
    /// Free rotation (a ball joint), stored as a unit quaternion; steps are rotation vectors.
    Spherical,
    /// Free translation and rotation (a floating root).
    Free,
}

impl JointKind {
    /// Number of configuration coordinates.
    pub fn nq(&self) -> usize {
        match self {
            JointKind::Fixed => 0,
            JointKind::Revolute { .. } | JointKind::Prismatic { .. } => 1,
            JointKind::Spherical => 4,
            JointKind::Free => 7,
        }
    }
    /// Number of degrees of freedom (tangent coordinates).
    pub fn nv(&self) -> usize {
        match self {
            JointKind::Fixed => 0,
            JointKind::Revolute { .. } | JointKind::Prismatic { .. } => 1,
            JointKind::Spherical => 3,
            JointKind::Free => 6,
        }
    }
    /// A short lower-case name: `fixed`, `revolute`, `prismatic`, `spherical`, `free`.
    pub fn name(&self) -> &'static str {
        match self {
            JointKind::Fixed => "fixed",
            JointKind::Revolute { .. } => "revolute",
            JointKind::Prismatic { .. } => "prismatic",
            JointKind::Spherical => "spherical",
            JointKind::Free => "free",
        }
    }
}

/// Limits on a joint's motion.
#[derive(Clone, Debug, PartialEq, Default)]
pub enum JointLimit {
    /// Unlimited (a continuous revolute joint, a free ball joint).
    #[default]
    None,
    /// A range for a one-DOF joint: `lower <= q <= upper` [rad] or [model units].
    Range {
        /// Lower bound.
        lower: Real,
        /// Upper bound.
        upper: Real,
    },
    /// A swing-twist limit for a spherical joint: the rotation is split as `swing * twist`,
    /// twist about `axis` (child frame, unit), swing about an axis perpendicular to it.
    SwingTwist {
        /// The twist axis, usually along the bone (unit).
        axis: UnitVec3,
        /// Largest swing angle [rad], in [0, pi].
        swing: Real,
        /// Smallest twist angle [rad].
        twist_min: Real,
        /// Largest twist angle [rad].
        twist_max: Real,
    },
    /// A limit on a spherical joint's total rotation angle, whatever its axis (MJCF's ball
    /// joint `range="0 max"`): the angle of the joint's local rotation, `2 acos(|w|)` of its
    /// quaternion, in `[0, pi]`, is at most `max`. The allowed rotations are a ball of radius
    /// `max` about the identity in rotation-vector coordinates.
    RotationAngle {
        /// Largest rotation angle [rad], at least 0 (`pi` or more never binds).
        max: Real,
    },
}

/// One joint of the tree.
#[derive(Clone, Debug)]
pub struct Joint {
    /// Unique name.
    pub name: String,
    /// Parent joint, `None` for a root (attached to the world).
    pub parent: Option<JointId>,
    /// Kind of motion.
    pub kind: JointKind,
    /// Placement of the joint in its parent's frame at zero motion.
    pub parent_from_joint: Iso3,
    /// Limits.
    pub limit: JointLimit,
    /// Largest speed of each of its tangent coordinates [rad/s or model units/s], when the file
    /// gives one (a URDF `<limit velocity>`).
    pub velocity_limit: Option<Real>,
    /// First index in `q`.
    pub q_index: usize,
    /// First index in `v`.
    pub v_index: usize,
}

/// A named frame rigidly attached to a joint (or to the world).
#[derive(Clone, Debug)]
pub struct Frame {
    /// Unique name.
    pub name: String,
    /// The joint it moves with, `None` for the world.
    pub joint: Option<JointId>,
    /// Placement in that joint's frame.
    pub joint_from_frame: Iso3,
}

/// Errors in building a model or looking names up.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ModelError {
    /// A name that does not exist; `near` lists the closest names that do.
    #[error("no joint or frame named '{name}'{}", near_list(.near))]
    UnknownName {
        /// The name asked for.
        name: String,
        /// The closest existing names.
        near: Vec<String>,
    },
    /// A joint or frame name used twice.
    #[error("the name '{0}' is used twice")]
    DuplicateName(String),
    /// The parent of a joint is not a joint added before it.
    #[error("joint '{joint}' names parent '{parent}', which is not a joint added before it")]
    BadParent {
        /// The joint.
        joint: String,
        /// Its parent name.
        parent: String,
    },
    /// A number that is NaN or infinite, or an axis of zero length.
    #[error("joint or frame '{name}': {what}")]
    BadValue {
        /// The joint or frame.
        name: String,
        /// What is wrong.
        what: String,
    },
    /// A model without joints.
    #[error("the model has no joints")]
    Empty,
    /// A [`JointId`] or [`FrameId`] that is not one of the model's.
    #[error("{what} index {index} is out of range: the model has {count} {what}s")]
    OutOfRange {
        /// `joint` or `frame`.
        what: &'static str,
        /// The index given.
        index: usize,
        /// How many the model has.
        count: usize,
    },
}

fn near_list(near: &[String]) -> String {
    if near.is_empty() {
        String::new()
    } else {
        format!("; did you mean: {}?", near.join(", "))
    }
}

/// An immutable kinematic tree. See the [module docs](self) for the configuration layout.
#[derive(Clone, Debug)]
pub struct Model {
    pub(crate) name: String,
    pub(crate) joints: Vec<Joint>,
    pub(crate) frames: Vec<Frame>,
    pub(crate) subtree_end: Vec<usize>,
    pub(crate) nq: usize,
    pub(crate) nv: usize,
    pub(crate) by_name: HashMap<String, FrameId>,
}

impl Model {
    /// The model's name (robot name, or file stem).
    pub fn name(&self) -> &str {
        &self.name
    }
    /// Length of a configuration vector.
    pub fn nq(&self) -> usize {
        self.nq
    }
    /// Number of degrees of freedom (length of a tangent step).
    pub fn nv(&self) -> usize {
        self.nv
    }
    /// All joints, parents first (depth-first order).
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }
    /// One joint, or [`ModelError::OutOfRange`] when `id` is not one of this model's.
    pub fn joint(&self, id: JointId) -> Result<&Joint, ModelError> {
        self.joints.get(id.0).ok_or(ModelError::OutOfRange {
            what: "joint",
            index: id.0,
            count: self.joints.len(),
        })
    }
    /// One joint, for the library's own loops over ids that came from this model (its joints,
    /// its chains, a checked problem). Panics on a foreign id: a library bug, not a user error.
    #[inline]
    pub(crate) fn joint_at(&self, id: JointId) -> &Joint {
        &self.joints[id.0]
    }
    /// One frame, or [`ModelError::OutOfRange`] when `id` is not one of this model's.
    pub fn frame_info(&self, id: FrameId) -> Result<&Frame, ModelError> {
        self.frames.get(id.0).ok_or(ModelError::OutOfRange {
            what: "frame",
            index: id.0,
            count: self.frames.len(),
        })
    }
    /// One frame, for ids that came from this model (see `Model::joint_at`).
    #[inline]
    pub(crate) fn frame_at(&self, id: FrameId) -> &Frame {
        &self.frames[id.0]
    }
    /// All frames (joint frames first, in joint order, then the others).
    pub fn frames(&self) -> &[Frame] {
        &self.frames
    }
    /// End (exclusive) of the sub-tree of `j`: its descendants are `j.0 + 1 .. subtree_end(j)`.
    /// [`ModelError::OutOfRange`] when `j` is not one of this model's joints.
    pub fn subtree_end(&self, j: JointId) -> Result<usize, ModelError> {
        self.joint(j)?;
        Ok(self.subtree_end_at(j))
    }
    /// [`Model::subtree_end`] for ids that came from this model (see `Model::joint_at`).
    #[inline]
    pub(crate) fn subtree_end_at(&self, j: JointId) -> usize {
        self.subtree_end[j.0]
    }
    /// True when `a` is `b` or an ancestor of `b`; [`ModelError::OutOfRange`] when either is
    /// not one of this model's joints (`a` checked first).
    pub fn is_ancestor_or_self(&self, a: JointId, b: JointId) -> Result<bool, ModelError> {
        self.joint(a)?;
        self.joint(b)?;
        Ok(self.is_ancestor_or_self_at(a, b))
    }
    /// [`Model::is_ancestor_or_self`] for ids that came from this model (see `Model::joint_at`).
    #[inline]
    pub(crate) fn is_ancestor_or_self_at(&self, a: JointId, b: JointId) -> bool {
        a.0 <= b.0 && b.0 < self.subtree_end[a.0]
    }
    /// The frame of that name (a joint's own frame, an end site, a link, a tool frame).
    /// An unknown name gives [`ModelError::UnknownName`] listing the closest names.
    pub fn frame(&self, name: &str) -> Result<FrameId, ModelError> {
        self.by_name
            .get(name)
            .copied()
            .ok_or_else(|| ModelError::UnknownName {
                name: name.to_string(),
                near: self.near_names(name, 5),
            })
    }
    /// The joint of that name. An unknown name gives an error listing the closest joint names.
    pub fn joint_id(&self, name: &str) -> Result<JointId, ModelError> {
        match self.by_name.get(name) {
            Some(&f) if f.0 < self.joints.len() => Ok(JointId(f.0)),
            _ => Err(ModelError::UnknownName {
                name: name.to_string(),
                near: nearest_names(name, self.joints.iter().map(|j| j.name.as_str()), 5),
            }),
        }
    }
    /// The frame of joint `j` (same name as the joint), or [`ModelError::OutOfRange`] when `j`
    /// is not one of this model's joints.
    pub fn joint_frame(&self, j: JointId) -> Result<FrameId, ModelError> {
        self.joint(j)?;
        Ok(self.joint_frame_at(j))
    }
    /// [`Model::joint_frame`] for ids that came from this model (see `Model::joint_at`).
    #[inline]
    pub(crate) fn joint_frame_at(&self, j: JointId) -> FrameId {
        FrameId(j.0)
    }
    /// The same model with every length multiplied by `factor` (joint placements, frame
    /// offsets, prismatic limits): a change of length unit, such as centimetres to metres with
    /// `0.01`. Configurations convert with [`Model::scale_config`]. `factor` must be finite and
    /// positive, and the scaled model must stay within [`MAX_REACH`].
    pub fn scaled(&self, factor: Real) -> Result<Model, ModelError> {
        if !(factor.is_finite() && factor > 0.0) {
            return Err(ModelError::BadValue {
                name: self.name.clone(),
                what: format!("a scale factor must be finite and positive, got {factor}"),
            });
        }
        let mut m = self.clone();
        for j in &mut m.joints {
            j.parent_from_joint.translation.vector *= factor;
            if let (JointKind::Prismatic { .. }, JointLimit::Range { lower, upper }) =
                (&j.kind, &mut j.limit)
            {
                *lower *= factor;
                *upper *= factor;
            }
        }
        for f in &mut m.frames {
            f.joint_from_frame.translation.vector *= factor;
        }
        builder::check_reach(&m.joints, &m.frames)?;
        Ok(m)
    }

    /// Multiplies the length coordinates of configuration `q` (free-joint translations and
    /// prismatic positions) by `factor`, in place: the configuration of [`Model::scaled`]. A `q`
    /// of the wrong length is refused (nothing is written).
    pub fn scale_config(&self, q: &mut [Real], factor: Real) -> Result<(), config::ConfigError> {
        self.check_q(q)?;
        self.scale_config_at(q, factor);
        Ok(())
    }

    /// [`Model::scale_config`] for a `q` of length nq.
    pub(crate) fn scale_config_at(&self, q: &mut [Real], factor: Real) {
        for j in &self.joints {
            match j.kind {
                JointKind::Free => q[j.q_index..j.q_index + 3]
                    .iter_mut()
                    .for_each(|x| *x *= factor),
                JointKind::Prismatic { .. } => q[j.q_index] *= factor,
                _ => {}
            }
        }
    }

    /// Up to `n` existing frame names closest to `name` (edit distance, case-insensitive).
    pub fn near_names(&self, name: &str, n: usize) -> Vec<String> {
        nearest_names(name, self.frames.iter().map(|f| f.name.as_str()), n)
    }
    /// The joint a frame moves with (`None`: fixed in the world), or [`ModelError::OutOfRange`]
    /// when `f` is not one of this model's frames.
    pub fn frame_joint(&self, f: FrameId) -> Result<Option<JointId>, ModelError> {
        Ok(self.frame_info(f)?.joint)
    }
    /// [`Model::frame_joint`] for ids that came from this model (see `Model::joint_at`).
    #[inline]
    pub(crate) fn frame_joint_at(&self, f: FrameId) -> Option<JointId> {
        self.frames[f.0].joint
    }
    /// The nearest ancestor-or-self of `j` that has degrees of freedom, if any;
    /// [`ModelError::OutOfRange`] when `j` is not one of this model's joints.
    pub fn moving_ancestor(&self, j: Option<JointId>) -> Result<Option<JointId>, ModelError> {
        if let Some(id) = j {
            self.joint(id)?;
        }
        Ok(self.moving_ancestor_at(j))
    }
    /// [`Model::moving_ancestor`] for ids that came from this model (see `Model::joint_at`).
    pub(crate) fn moving_ancestor_at(&self, mut j: Option<JointId>) -> Option<JointId> {
        while let Some(id) = j {
            if self.joints[id.0].kind.nv() > 0 {
                return Some(id);
            }
            j = self.joints[id.0].parent;
        }
        None
    }
    /// A copy of the model with one more named frame, attached to `joint` (or to the world when
    /// `None`) at `joint_from_frame`; e.g. a world frame to hold as the base of a full-body solve
    /// on a BVH model, whose frames all move with joints. Joint and frame ids stay the same.
    pub fn with_frame(
        &self,
        name: &str,
        joint: Option<JointId>,
        joint_from_frame: Iso3,
    ) -> Result<Model, ModelError> {
        if self.by_name.contains_key(name) {
            return Err(ModelError::DuplicateName(name.to_string()));
        }
        if let Some(j) = joint {
            self.joint(j)?;
        }
        let mut m = self.clone();
        m.by_name.insert(name.to_string(), FrameId(m.frames.len()));
        m.frames.push(Frame {
            name: name.to_string(),
            joint,
            joint_from_frame,
        });
        Ok(m)
    }
    /// The roots of the tree (joints without parent).
    pub fn roots(&self) -> impl Iterator<Item = JointId> + '_ {
        self.joints
            .iter()
            .enumerate()
            .filter(|(_, j)| j.parent.is_none())
            .map(|(i, _)| JointId(i))
    }
}

/// How many characters of a name the "did you mean" search compares: longer names are compared
/// by their first `NEAR_CHARS` characters, so the search costs at most `NEAR_CHARS²` steps per
/// candidate whatever the lengths of the names.
const NEAR_CHARS: usize = 64;

/// Up to `n` of `candidates` closest to `query`, closest first (ties in name order): names that
/// contain the query or are contained in it first ("Root" finds "RootJoint" before "rHip"), then
/// by case-insensitive Levenshtein distance. Both are measured on the first [`NEAR_CHARS`]
/// characters of each name, so the search is linear in the number of candidates.
pub fn nearest_names<'a>(
    query: &str,
    candidates: impl Iterator<Item = &'a str>,
    n: usize,
) -> Vec<String> {
    let prefix = |s: &str| -> Vec<char> {
        s.chars()
            .take(NEAR_CHARS)
            .flat_map(char::to_lowercase)
            .take(NEAR_CHARS)
            .collect()
    };
    let q = prefix(query);
    let q_text: String = q.iter().collect();
    let mut row = Vec::with_capacity(NEAR_CHARS + 1);
    let mut scored: Vec<(usize, &str)> = candidates
        .map(|name| {
            let c = prefix(name);
            let c_text: String = c.iter().collect();
            let related = !q.is_empty() && (c_text.contains(&q_text) || q_text.contains(&c_text));
            let d = edit_distance(&q, &c, &mut row);
            (d + if related { 0 } else { 1000 }, name)
        })
        .collect();
    scored.sort_unstable();
    scored
        .into_iter()
        .take(n)
        .map(|(_, s)| s.to_string())
        .collect()
}

/// Levenshtein distance of two character strings, with one reusable row of scratch space.
fn edit_distance(a: &[char], b: &[char], prev: &mut Vec<usize>) -> usize {
    prev.clear();
    prev.extend(0..=b.len());
    for (i, ca) in a.iter().enumerate() {
        let mut diag = prev[0];
        prev[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let sub = diag + usize::from(ca != cb);
            diag = prev[j + 1];
            prev[j + 1] = sub.min(prev[j + 1] + 1).min(prev[j] + 1);
        }
    }
    prev[b.len()]
}
