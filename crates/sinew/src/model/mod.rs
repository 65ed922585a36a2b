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

pub use builder::ModelBuilder;
pub use chain::{Chain, ChainError, ChainJoint, Direction};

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
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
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
    /// One joint.
    pub fn joint(&self, id: JointId) -> &Joint {
        &self.joints[id.0]
    }
    /// All frames (joint frames first, in joint order, then the others).
    pub fn frames(&self) -> &[Frame] {
        &self.frames
    }
    /// One frame.
    pub fn frame_info(&self, id: FrameId) -> &Frame {
        &self.frames[id.0]
    }
    /// End (exclusive) of the sub-tree of `j`: its descendants are `j.0 + 1 .. subtree_end(j)`.
    pub fn subtree_end(&self, j: JointId) -> usize {
        self.subtree_end[j.0]
    }
    /// True when `a` is `b` or an ancestor of `b`.
    pub fn is_ancestor_or_self(&self, a: JointId, b: JointId) -> bool {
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
                near: {
                    let mut names: Vec<(usize, &str)> = self
                        .joints
                        .iter()
                        .map(|j| (edit_distance(name, &j.name), j.name.as_str()))
                        .collect();
                    names.sort();
                    names
                        .into_iter()
                        .take(5)
                        .map(|(_, n)| n.to_string())
                        .collect()
                },
            }),
        }
    }
    /// The frame of joint `j` (same name as the joint).
    pub fn joint_frame(&self, j: JointId) -> FrameId {
        FrameId(j.0)
    }
    /// The same model with every length multiplied by `factor` (joint placements, frame
    /// offsets, prismatic limits): a change of length unit, such as centimetres to metres with
    /// `0.01`. Configurations convert with [`Model::scale_config`]. `factor` must be finite and
    /// positive.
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
        Ok(m)
    }

    /// Multiplies the length coordinates of configuration `q` (free-joint translations and
    /// prismatic positions) by `factor`, in place: the configuration of [`Model::scaled`].
    pub fn scale_config(&self, q: &mut [Real], factor: Real) {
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
        let mut names: Vec<(usize, &str)> = self
            .frames
            .iter()
            .map(|f| (edit_distance(name, &f.name), f.name.as_str()))
            .collect();
        names.sort();
        names
            .into_iter()
            .take(n)
            .map(|(_, s)| s.to_string())
            .collect()
    }
    /// The joint a frame moves with (`None`: fixed in the world).
    pub fn frame_joint(&self, f: FrameId) -> Option<JointId> {
        self.frames[f.0].joint
    }
    /// The nearest ancestor-or-self of `j` that has degrees of freedom, if any.
    pub fn moving_ancestor(&self, mut j: Option<JointId>) -> Option<JointId> {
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
        if joint.is_some_and(|j| j.0 >= self.joints.len()) {
            return Err(ModelError::BadValue {
                name: name.to_string(),
                what: "joint id out of range".into(),
            });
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

/// Case-insensitive Levenshtein distance, for "did you mean" lists.
pub(crate) fn edit_distance(a: &str, b: &str) -> usize {
    let a: Vec<char> = a.to_lowercase().chars().collect();
    let b: Vec<char> = b.to_lowercase().chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    let mut cur = vec![0; b.len() + 1];
    for i in 1..=a.len() {
        cur[0] = i;
        for j in 1..=b.len() {
            let sub = prev[j - 1] + usize::from(a[i - 1] != b[j - 1]);
            cur[j] = sub.min(prev[j] + 1).min(cur[j - 1] + 1);
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    // Names that contain the query (or are contained in it) come first: "Root" finds
    // "RootJoint" before "rHip".
    let (sa, sb): (String, String) = (a.iter().collect(), b.iter().collect());
    let related = !a.is_empty() && (sb.contains(&sa) || sa.contains(&sb));
    prev[b.len()] + if related { 0 } else { 1000 }
}
