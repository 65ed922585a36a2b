//! The humanoid map: which joint of a model plays which body role (hips, spine, chest, neck,
//! head; per side clavicle, upper arm, forearm, hand, thigh, shin, foot, toe, eye), detected
//! from the joint names of the known BVH layouts, overridable from a JSON file, and the
//! anatomical limit preset built on it.
//!
//! # Known layouts
//!
//! [`HumanoidMap::detect`] tries these tables in order and takes the first whose required roles
//! all name existing joints (exact names first, then ignoring case):
//!
//! | layout | hips | spine → chest | neck → head | arm (left) | leg (left) |
//! |---|---|---|---|---|---|
//! | `G105` (GAMES-105) | `RootJoint` | `pelvis_lowerback` → `lowerback_torso` | – → `torso_head` | `lTorso_Clavicle`, `lShoulder`, `lElbow`, `lWrist` | `lHip`, `lKnee`, `lAnkle`, `lToeJoint` |
//! | `CMU-MB` (MotionBuilder) | `Hips` | `LowerBack` → `Spine1` | `Neck` → `Head` | `LeftShoulder`, `LeftArm`, `LeftForeArm`, `LeftHand` | `LeftUpLeg`, `LeftLeg`, `LeftFoot`, `LeftToeBase` |
//! | `CMU-MAX` (3dsMax) | `Hips` | `lowerback` → `Chest2` | `lowerneck` → `Head` | `LeftCollar`, `LeftShoulder`, `LeftElbow`, `LeftWrist` | `LeftHip`, `LeftKnee`, `LeftAnkle`, `LeftToe` |
//! | `CMU-DAZ` (DAZ/Poser) | `hip` | `abdomen` → `chest` | `neck` → `head` | `lCollar`, `lShldr`, `lForeArm`, `lHand` | `lThigh`, `lShin`, `lFoot`, – |
//! | `MH163` (MakeHuman) | `root` | `spine05` → `spine01` | `neck01` → `head` | `clavicle.L`, `upperarm01.L`, `lowerarm01.L`, `wrist.L` | `upperleg01.L`, `lowerleg01.L`, `foot.L`, `toe1-1.L` |
//! | `BVH18` | `Hips` | `Chest` → `Chest` | `Neck` → `Head` | `LeftCollar`, `LeftUpArm`, `LeftLowArm`, `LeftHand` | `LeftUpLeg`, `LeftLowLeg`, `LeftFoot`, – |
//!
//! Eyes are mapped where the layout has them (`leftEye` / `rightEye` in CMU-DAZ, `eye.L` /
//! `eye.R` in MH163). Right sides mirror the left names.
//!
//! # Roles and their joints
//!
//! A role names the joint whose rotation moves that body part: `left_thigh` is the hip joint
//! (it turns the thigh), `left_shin` the knee, `left_foot` the ankle, `left_toe` the joint at the
//! ball of the foot, `left_upper_arm` the shoulder, `left_forearm` the elbow, `left_hand` the
//! wrist. Required roles: hips, spine, chest, head, and per side upper arm, forearm, hand, thigh,
//! shin, foot. Optional: neck, clavicles, toes, eyes. `spine` and `chest` may be the same joint
//! (BVH18 has one spine joint); the spine chain is every joint from `spine` up to `chest`.
//!
//! # Override file (JSON)
//!
//! ```json
//! {
//!   "layout": "my-character",
//!   "roles": { "left_hand": "L_Wrist", "right_hand": "R_Wrist", "neck": null }
//! }
//! ```
//!
//! [`HumanoidMap::from_json`] starts from the detected map when detection succeeds (otherwise
//! from an empty one), then sets every listed role; `null` removes an optional role. Unknown role
//! names and unknown joint names are errors that list the valid names. `layout` is optional.
//!
//! # Body frame
//!
//! [`BodyFrame`] gives the rest pose's up, forward and left directions (world) from the map: up
//! from the hips to the head, left from the right thigh to the left thigh, forward = left × up.

mod body;
mod layouts;
mod map;
pub mod names;

pub(crate) use body::deg;
pub use body::{BodyFrame, nearest_axis};
pub use layouts::{known_layouts, layout_unit};
pub use map::HumanoidMap;
pub(crate) use map::{end_point_frame, path_down};

use crate::model::ModelError;
use std::fmt;

/// A body side.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
pub enum Side {
    /// The character's own left.
    Left,
    /// The character's own right.
    Right,
}

impl Side {
    /// Both sides, left first.
    pub const BOTH: [Side; 2] = [Side::Left, Side::Right];
    /// `left` or `right`.
    pub fn name(self) -> &'static str {
        match self {
            Side::Left => "left",
            Side::Right => "right",
        }
    }
    /// The other side.
    pub fn other(self) -> Side {
        match self {
            Side::Left => Side::Right,
            Side::Right => Side::Left,
        }
    }
}

/// A body role.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
pub enum Role {
    /// The pelvis (the root of the skeleton, usually a floating joint).
    Hips,
    /// The lowest spine joint.
    Spine,
    /// The highest spine joint (where the clavicles attach).
    Chest,
    /// The lowest neck joint (optional).
    Neck,
    /// The head joint.
    Head,
    /// The clavicle (optional).
    Clavicle(Side),
    /// The shoulder joint (turns the upper arm).
    UpperArm(Side),
    /// The elbow joint (turns the forearm).
    Forearm(Side),
    /// The wrist joint (turns the hand).
    Hand(Side),
    /// The hip joint (turns the thigh).
    Thigh(Side),
    /// The knee joint (turns the shin).
    Shin(Side),
    /// The ankle joint (turns the foot).
    Foot(Side),
    /// The joint at the ball of the foot (optional).
    Toe(Side),
    /// An eye (optional).
    Eye(Side),
}

/// Number of roles.
pub const ROLE_COUNT: usize = 23;

impl Role {
    /// Every role, in a fixed order (the order of [`Role::index`]).
    pub const ALL: [Role; ROLE_COUNT] = [
        Role::Hips,
        Role::Spine,
        Role::Chest,
        Role::Neck,
        Role::Head,
        Role::Clavicle(Side::Left),
        Role::UpperArm(Side::Left),
        Role::Forearm(Side::Left),
        Role::Hand(Side::Left),
        Role::Thigh(Side::Left),
        Role::Shin(Side::Left),
        Role::Foot(Side::Left),
        Role::Toe(Side::Left),
        Role::Eye(Side::Left),
        Role::Clavicle(Side::Right),
        Role::UpperArm(Side::Right),
        Role::Forearm(Side::Right),
        Role::Hand(Side::Right),
        Role::Thigh(Side::Right),
        Role::Shin(Side::Right),
        Role::Foot(Side::Right),
        Role::Toe(Side::Right),
        Role::Eye(Side::Right),
    ];

    /// Position of the role in [`Role::ALL`].
    pub fn index(self) -> usize {
        let sided = |base: usize, s: Side| match s {
            Side::Left => base,
            Side::Right => base + 9,
        };
        match self {
            Role::Hips => 0,
            Role::Spine => 1,
            Role::Chest => 2,
            Role::Neck => 3,
            Role::Head => 4,
            Role::Clavicle(s) => sided(5, s),
            Role::UpperArm(s) => sided(6, s),
            Role::Forearm(s) => sided(7, s),
            Role::Hand(s) => sided(8, s),
            Role::Thigh(s) => sided(9, s),
            Role::Shin(s) => sided(10, s),
            Role::Foot(s) => sided(11, s),
            Role::Toe(s) => sided(12, s),
            Role::Eye(s) => sided(13, s),
        }
    }

    /// The side of a sided role.
    pub fn side(self) -> Option<Side> {
        match self {
            Role::Hips | Role::Spine | Role::Chest | Role::Neck | Role::Head => None,
            Role::Clavicle(s)
            | Role::UpperArm(s)
            | Role::Forearm(s)
            | Role::Hand(s)
            | Role::Thigh(s)
            | Role::Shin(s)
            | Role::Foot(s)
            | Role::Toe(s)
            | Role::Eye(s) => Some(s),
        }
    }

    /// The name without the side: `hips`, `spine`, `chest`, `neck`, `head`, `clavicle`,
    /// `upper_arm`, `forearm`, `hand`, `thigh`, `shin`, `foot`, `toe`, `eye` (the keys of the
    /// limit preset).
    pub fn part(self) -> &'static str {
        match self {
            Role::Hips => "hips",
            Role::Spine => "spine",
            Role::Chest => "chest",
            Role::Neck => "neck",
            Role::Head => "head",
            Role::Clavicle(_) => "clavicle",
            Role::UpperArm(_) => "upper_arm",
            Role::Forearm(_) => "forearm",
            Role::Hand(_) => "hand",
            Role::Thigh(_) => "thigh",
            Role::Shin(_) => "shin",
            Role::Foot(_) => "foot",
            Role::Toe(_) => "toe",
            Role::Eye(_) => "eye",
        }
    }

    /// The role's name as used in files: `hips`, ..., `left_upper_arm`, `right_toe`.
    pub fn name(self) -> String {
        match self.side() {
            None => self.part().to_string(),
            Some(s) => format!("{}_{}", s.name(), self.part()),
        }
    }

    /// The role of that name (see [`Role::name`]); the error lists every valid name.
    pub fn from_name(name: &str) -> Result<Role, HumanoidError> {
        Role::ALL
            .iter()
            .copied()
            .find(|r| r.name() == name)
            .ok_or_else(|| HumanoidError::UnknownRole {
                name: name.to_string(),
                valid: Role::ALL.iter().map(|r| r.name()).collect(),
            })
    }

    /// True for the roles every humanoid map must have.
    pub fn required(self) -> bool {
        !matches!(
            self,
            Role::Neck | Role::Clavicle(_) | Role::Toe(_) | Role::Eye(_)
        )
    }
}

impl fmt::Display for Role {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.name())
    }
}

/// Errors in making a humanoid map or a limit preset.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HumanoidError {
    /// A role name that does not exist.
    #[error("unknown role '{name}'; valid roles: {}", .valid.join(", "))]
    UnknownRole {
        /// The name given.
        name: String,
        /// Every valid role name.
        valid: Vec<String>,
    },
    /// A role mapped to a joint that the model does not have.
    #[error("role '{role}': {error}")]
    UnknownJoint {
        /// The role.
        role: String,
        /// The lookup error (lists the nearest joint names).
        error: ModelError,
    },
    /// A required role without a joint.
    #[error("the humanoid map has no joint for the required role '{0}'")]
    MissingRole(String),
    /// No known layout matches the model's joint names.
    #[error(
        "no known humanoid layout matches this model's joints ({tried}); give the roles in a map file"
    )]
    NotDetected {
        /// For each layout tried, the first joint names it missed.
        tried: String,
    },
    /// The joints do not form a humanoid tree (e.g. the knee is not below the hip).
    #[error("the humanoid map is inconsistent: {0}")]
    Structure(String),
    /// A malformed map or limit file.
    #[error("{0}")]
    File(String),
    /// A map or limit file that cannot be read: not a regular file, too large, unreadable.
    #[error("{0}")]
    Read(#[from] crate::io::FileError),
}
