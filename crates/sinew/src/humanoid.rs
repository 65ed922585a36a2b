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

use crate::kinematics::{Workspace, forward_kinematics};
use crate::math::{Quat, Real, Vec3};
use crate::model::{FrameId, JointId, Model, ModelError};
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

/// One known layout: (role, joint name) for the left side and the centre; the right side is
/// derived by `mirror`.
struct Layout {
    name: &'static str,
    /// Metres per file unit, when the source documents it.
    unit: Option<Real>,
    centre: &'static [(Role, &'static str)],
    left: &'static [(Role, &'static str)],
    mirror: fn(&str) -> String,
}

fn mirror_prefix_l(s: &str) -> String {
    // lShoulder -> rShoulder
    format!("r{}", &s[1..])
}
fn mirror_left_word(s: &str) -> String {
    s.replacen("Left", "Right", 1)
}
fn mirror_dot_l(s: &str) -> String {
    match s.strip_suffix(".L") {
        Some(b) => format!("{b}.R"),
        None => s.to_string(),
    }
}
fn mirror_daz(s: &str) -> String {
    if s == "leftEye" {
        "rightEye".into()
    } else {
        mirror_prefix_l(s)
    }
}

const S: Side = Side::Left;

/// The CMU database's length unit: `(1 / 0.45) · 2.54 cm` (the ASF files' `length 0.45` inch
/// scale, kept by the BVH conversions).
const CMU_UNIT: Real = 2.54 / 100.0 / 0.45;

const LAYOUTS: &[Layout] = &[
    Layout {
        name: "G105",
        unit: Some(1.0),
        centre: &[
            (Role::Hips, "RootJoint"),
            (Role::Spine, "pelvis_lowerback"),
            (Role::Chest, "lowerback_torso"),
            (Role::Head, "torso_head"),
        ],
        left: &[
            (Role::Clavicle(S), "lTorso_Clavicle"),
            (Role::UpperArm(S), "lShoulder"),
            (Role::Forearm(S), "lElbow"),
            (Role::Hand(S), "lWrist"),
            (Role::Thigh(S), "lHip"),
            (Role::Shin(S), "lKnee"),
            (Role::Foot(S), "lAnkle"),
            (Role::Toe(S), "lToeJoint"),
        ],
        mirror: mirror_prefix_l,
    },
    Layout {
        name: "CMU-MB",
        unit: Some(CMU_UNIT),
        centre: &[
            (Role::Hips, "Hips"),
            (Role::Spine, "LowerBack"),
            (Role::Chest, "Spine1"),
            (Role::Neck, "Neck"),
            (Role::Head, "Head"),
        ],
        left: &[
            (Role::Clavicle(S), "LeftShoulder"),
            (Role::UpperArm(S), "LeftArm"),
            (Role::Forearm(S), "LeftForeArm"),
            (Role::Hand(S), "LeftHand"),
            (Role::Thigh(S), "LeftUpLeg"),
            (Role::Shin(S), "LeftLeg"),
            (Role::Foot(S), "LeftFoot"),
            (Role::Toe(S), "LeftToeBase"),
        ],
        mirror: mirror_left_word,
    },
    Layout {
        name: "CMU-MAX",
        unit: Some(CMU_UNIT),
        centre: &[
            (Role::Hips, "Hips"),
            (Role::Spine, "lowerback"),
            (Role::Chest, "Chest2"),
            (Role::Neck, "lowerneck"),
            (Role::Head, "Head"),
        ],
        left: &[
            (Role::Clavicle(S), "LeftCollar"),
            (Role::UpperArm(S), "LeftShoulder"),
            (Role::Forearm(S), "LeftElbow"),
            (Role::Hand(S), "LeftWrist"),
            (Role::Thigh(S), "LeftHip"),
            (Role::Shin(S), "LeftKnee"),
            (Role::Foot(S), "LeftAnkle"),
            (Role::Toe(S), "LeftToe"),
        ],
        mirror: mirror_left_word,
    },
    Layout {
        name: "CMU-DAZ",
        unit: Some(0.01),
        centre: &[
            (Role::Hips, "hip"),
            (Role::Spine, "abdomen"),
            (Role::Chest, "chest"),
            (Role::Neck, "neck"),
            (Role::Head, "head"),
        ],
        left: &[
            (Role::Clavicle(S), "lCollar"),
            (Role::UpperArm(S), "lShldr"),
            (Role::Forearm(S), "lForeArm"),
            (Role::Hand(S), "lHand"),
            (Role::Thigh(S), "lThigh"),
            (Role::Shin(S), "lShin"),
            (Role::Foot(S), "lFoot"),
            (Role::Eye(S), "leftEye"),
        ],
        mirror: mirror_daz,
    },
    Layout {
        name: "MH163",
        unit: Some(0.1),
        centre: &[
            (Role::Hips, "root"),
            (Role::Spine, "spine05"),
            (Role::Chest, "spine01"),
            (Role::Neck, "neck01"),
            (Role::Head, "head"),
        ],
        left: &[
            (Role::Clavicle(S), "clavicle.L"),
            (Role::UpperArm(S), "upperarm01.L"),
            (Role::Forearm(S), "lowerarm01.L"),
            (Role::Hand(S), "wrist.L"),
            (Role::Thigh(S), "upperleg01.L"),
            (Role::Shin(S), "lowerleg01.L"),
            (Role::Foot(S), "foot.L"),
            (Role::Toe(S), "toe1-1.L"),
            (Role::Eye(S), "eye.L"),
        ],
        mirror: mirror_dot_l,
    },
    Layout {
        name: "BVH18",
        unit: None,
        centre: &[
            (Role::Hips, "Hips"),
            (Role::Spine, "Chest"),
            (Role::Chest, "Chest"),
            (Role::Neck, "Neck"),
            (Role::Head, "Head"),
        ],
        left: &[
            (Role::Clavicle(S), "LeftCollar"),
            (Role::UpperArm(S), "LeftUpArm"),
            (Role::Forearm(S), "LeftLowArm"),
            (Role::Hand(S), "LeftHand"),
            (Role::Thigh(S), "LeftUpLeg"),
            (Role::Shin(S), "LeftLowLeg"),
            (Role::Foot(S), "LeftFoot"),
        ],
        mirror: mirror_left_word,
    },
];

/// The length unit of a known layout in metres per file unit, when its source documents one:
/// G105 metres, CMU-MB and CMU-MAX the CMU database's `(1 / 0.45) · 2.54 cm`, CMU-DAZ
/// centimetres, MH163 decimetres (MakeHuman's unit); `None` for BVH18 and unknown layouts.
pub fn layout_unit(layout: &str) -> Option<Real> {
    LAYOUTS
        .iter()
        .find(|l| l.name == layout)
        .and_then(|l| l.unit)
}

/// The names of the known layouts, in detection order.
pub fn known_layouts() -> Vec<&'static str> {
    LAYOUTS.iter().map(|l| l.name).collect()
}

fn mirror_role(r: Role) -> Role {
    match r {
        Role::Clavicle(s) => Role::Clavicle(s.other()),
        Role::UpperArm(s) => Role::UpperArm(s.other()),
        Role::Forearm(s) => Role::Forearm(s.other()),
        Role::Hand(s) => Role::Hand(s.other()),
        Role::Thigh(s) => Role::Thigh(s.other()),
        Role::Shin(s) => Role::Shin(s.other()),
        Role::Foot(s) => Role::Foot(s.other()),
        Role::Toe(s) => Role::Toe(s.other()),
        Role::Eye(s) => Role::Eye(s.other()),
        r => r,
    }
}

impl Layout {
    fn entries(&self) -> Vec<(Role, String)> {
        let mut v: Vec<(Role, String)> = self
            .centre
            .iter()
            .map(|(r, n)| (*r, n.to_string()))
            .collect();
        for (r, n) in self.left {
            v.push((*r, n.to_string()));
            v.push((mirror_role(*r), (self.mirror)(n)));
        }
        v
    }
}

/// Looks a joint up by exact name, then ignoring case.
fn find_joint(model: &Model, name: &str) -> Result<JointId, ModelError> {
    model.joint_id(name).or_else(|e| {
        model
            .joints()
            .iter()
            .position(|j| j.name.eq_ignore_ascii_case(name))
            .map(JointId)
            .ok_or(e)
    })
}

/// Which joint plays which body role. See the [module docs](self).
#[derive(Clone, Debug, PartialEq)]
pub struct HumanoidMap {
    layout: String,
    joints: [Option<JointId>; ROLE_COUNT],
}

impl HumanoidMap {
    /// An empty map (no roles) with a layout name; fill it with [`HumanoidMap::set`] and check it
    /// with [`HumanoidMap::validate`].
    pub fn empty(layout: impl Into<String>) -> Self {
        HumanoidMap {
            layout: layout.into(),
            joints: [None; ROLE_COUNT],
        }
    }

    /// Detects the layout from the model's joint names (see the [module docs](self)) and checks
    /// the tree structure.
    pub fn detect(model: &Model) -> Result<HumanoidMap, HumanoidError> {
        let mut tried = Vec::new();
        for layout in LAYOUTS {
            let mut map = HumanoidMap::empty(layout.name);
            let mut missing = Vec::new();
            for (role, name) in layout.entries() {
                match find_joint(model, &name) {
                    Ok(j) => map.joints[role.index()] = Some(j),
                    Err(_) if !role.required() => {}
                    Err(_) => missing.push(name),
                }
            }
            if missing.is_empty() {
                map.validate(model)?;
                return Ok(map);
            }
            missing.truncate(3);
            tried.push(format!("{}: no {}", layout.name, missing.join(", ")));
        }
        Err(HumanoidError::NotDetected {
            tried: tried.join("; "),
        })
    }

    /// A map from `(role name, joint name)` pairs, checked.
    pub fn from_names(
        model: &Model,
        layout: &str,
        roles: &[(&str, &str)],
    ) -> Result<HumanoidMap, HumanoidError> {
        let mut map = HumanoidMap::empty(layout);
        for (r, j) in roles {
            map.set_by_name(model, Role::from_name(r)?, Some(j))?;
        }
        map.validate(model)?;
        Ok(map)
    }

    /// Reads an override file (JSON, see the [module docs](self)) on top of the detected map.
    #[cfg(feature = "serde")]
    pub fn from_json(model: &Model, text: &str) -> Result<HumanoidMap, HumanoidError> {
        #[derive(serde::Deserialize)]
        #[serde(deny_unknown_fields)]
        struct File {
            layout: Option<String>,
            roles: std::collections::BTreeMap<String, Option<String>>,
        }
        let file: File = serde_json::from_str(text)
            .map_err(|e| HumanoidError::File(format!("humanoid map file: {e}")))?;
        let mut map = HumanoidMap::detect(model).unwrap_or_else(|_| HumanoidMap::empty("custom"));
        if let Some(l) = file.layout {
            map.layout = l;
        }
        for (r, j) in &file.roles {
            let role = Role::from_name(r)?;
            map.set_by_name(model, role, j.as_deref())?;
        }
        map.validate(model)?;
        Ok(map)
    }

    fn set_by_name(
        &mut self,
        model: &Model,
        role: Role,
        joint: Option<&str>,
    ) -> Result<(), HumanoidError> {
        let id = match joint {
            None => None,
            Some(name) => {
                Some(
                    find_joint(model, name).map_err(|error| HumanoidError::UnknownJoint {
                        role: role.name(),
                        error,
                    })?,
                )
            }
        };
        self.joints[role.index()] = id;
        Ok(())
    }

    /// Sets (or clears) the joint of a role. Call [`HumanoidMap::validate`] afterwards.
    pub fn set(&mut self, role: Role, joint: Option<JointId>) {
        self.joints[role.index()] = joint;
    }

    /// The layout name (`G105`, `CMU-MB`, ..., or the name given in a map file).
    pub fn layout(&self) -> &str {
        &self.layout
    }

    /// Metres per model unit for the known layouts that document it ([`layout_unit`]).
    pub fn length_unit(&self) -> Option<Real> {
        layout_unit(&self.layout)
    }

    /// The joint of a role, if mapped.
    pub fn get(&self, role: Role) -> Option<JointId> {
        self.joints[role.index()]
    }

    /// The joint of a role, or [`HumanoidError::MissingRole`].
    pub fn require(&self, role: Role) -> Result<JointId, HumanoidError> {
        self.get(role)
            .ok_or_else(|| HumanoidError::MissingRole(role.name()))
    }

    /// Every mapped role with its joint, in [`Role::ALL`] order.
    pub fn roles(&self) -> impl Iterator<Item = (Role, JointId)> + '_ {
        Role::ALL
            .iter()
            .filter_map(|r| self.get(*r).map(|j| (*r, j)))
    }

    /// The role a joint plays, if any.
    pub fn role_of(&self, j: JointId) -> Option<Role> {
        self.roles().find(|(_, id)| *id == j).map(|(r, _)| r)
    }

    /// Checks required roles, that the joints exist, that each chain runs down the tree (hips →
    /// spine → chest → neck → head; chest → clavicle → upper arm → forearm → hand; hips → thigh →
    /// shin → foot → toe) and that no joint plays two roles (except spine = chest).
    pub fn validate(&self, model: &Model) -> Result<(), HumanoidError> {
        let n = model.joints().len();
        for r in Role::ALL {
            match self.get(r) {
                None if r.required() => return Err(HumanoidError::MissingRole(r.name())),
                Some(j) if j.0 >= n => {
                    return Err(HumanoidError::Structure(format!(
                        "role '{r}' names joint index {} but the model has {n} joints",
                        j.0
                    )));
                }
                _ => {}
            }
        }
        let name = |j: JointId| model.joint(j).name.clone();
        // Strictly below (or equal, when allowed).
        let below = |upper: Role, lower: Role, allow_equal: bool| -> Result<(), HumanoidError> {
            let (Some(a), Some(b)) = (self.get(upper), self.get(lower)) else {
                return Ok(());
            };
            if a == b && allow_equal {
                return Ok(());
            }
            if a == b || !model.is_ancestor_or_self(a, b) {
                return Err(HumanoidError::Structure(format!(
                    "'{lower}' ({}) must lie below '{upper}' ({}) in the joint tree",
                    name(b),
                    name(a)
                )));
            }
            Ok(())
        };
        below(Role::Hips, Role::Spine, false)?;
        below(Role::Spine, Role::Chest, true)?;
        below(Role::Chest, Role::Head, false)?;
        below(Role::Chest, Role::Neck, false)?;
        below(Role::Neck, Role::Head, false)?;
        for s in Side::BOTH {
            below(Role::Chest, Role::UpperArm(s), false)?;
            below(Role::Chest, Role::Clavicle(s), false)?;
            below(Role::Clavicle(s), Role::UpperArm(s), false)?;
            below(Role::UpperArm(s), Role::Forearm(s), false)?;
            below(Role::Forearm(s), Role::Hand(s), false)?;
            below(Role::Hips, Role::Thigh(s), false)?;
            below(Role::Thigh(s), Role::Shin(s), false)?;
            below(Role::Shin(s), Role::Foot(s), false)?;
            below(Role::Foot(s), Role::Toe(s), false)?;
            below(Role::Head, Role::Eye(s), false)?;
            // The legs must not hang below the spine (a leg under the chest is a mislabel).
            if let (Some(sp), Some(th)) = (self.get(Role::Spine), self.get(Role::Thigh(s)))
                && model.is_ancestor_or_self(sp, th)
            {
                return Err(HumanoidError::Structure(format!(
                    "'{}' ({}) lies below the spine ({}); a thigh must branch off the hips",
                    Role::Thigh(s),
                    name(th),
                    name(sp)
                )));
            }
        }
        for (i, a) in Role::ALL.iter().enumerate() {
            for b in &Role::ALL[i + 1..] {
                if let (Some(x), Some(y)) = (self.get(*a), self.get(*b))
                    && x == y
                    && !matches!((a, b), (Role::Spine, Role::Chest))
                {
                    return Err(HumanoidError::Structure(format!(
                        "joint '{}' plays two roles: '{a}' and '{b}'",
                        name(x)
                    )));
                }
            }
        }
        Ok(())
    }

    /// The joints from `lower` up to `upper` (both included), ordered from `upper` down; `None`
    /// when either role is unmapped or `lower` is not below `upper`.
    pub fn path(&self, model: &Model, upper: Role, lower: Role) -> Option<Vec<JointId>> {
        let (a, b) = (self.get(upper)?, self.get(lower)?);
        path_down(model, a, b)
    }

    /// The joints of the spine chain, from the `spine` joint up to the `chest` joint.
    pub fn spine_joints(&self, model: &Model) -> Vec<JointId> {
        self.path(model, Role::Spine, Role::Chest)
            .unwrap_or_default()
    }

    /// The joints of the neck chain, from `neck` (or the head when there is no neck) up to the
    /// head.
    pub fn neck_joints(&self, model: &Model) -> Vec<JointId> {
        match self.get(Role::Neck) {
            Some(_) => self.path(model, Role::Neck, Role::Head).unwrap_or_default(),
            None => self.get(Role::Head).into_iter().collect(),
        }
    }

    /// The rest-pose body frame (see the [module docs](self)).
    pub fn body_frame(&self, model: &Model) -> BodyFrame {
        let mut ws = Workspace::new(model);
        forward_kinematics(model, &model.neutral(), &mut ws);
        let pos = |r: Role| {
            self.get(r)
                .map(|j| ws.joint_pose(j).translation.vector)
                .unwrap_or_else(Vec3::zeros)
        };
        let up = (pos(Role::Head) - pos(Role::Hips)).normalize();
        let lr = pos(Role::Thigh(Side::Left)) - pos(Role::Thigh(Side::Right));
        let lr = if lr.norm() > 1e-9 {
            lr
        } else {
            pos(Role::UpperArm(Side::Left)) - pos(Role::UpperArm(Side::Right))
        };
        let left = (lr - up * up.dot(&lr)).normalize();
        let forward = left.cross(&up);
        BodyFrame { up, forward, left }
    }

    /// The frame of a foot's toe point: the toe joint's frame when mapped, else the foot's first
    /// End Site (or its first child joint).
    pub fn toe_frame(&self, model: &Model, side: Side) -> Option<FrameId> {
        if let Some(t) = self.get(Role::Toe(side)) {
            return Some(model.joint_frame(t));
        }
        let foot = self.get(Role::Foot(side))?;
        end_point_frame(model, foot)
    }

    /// The frame at the tip of the hand (its End Site or first child), for reach and look-at.
    pub fn hand_tip_frame(&self, model: &Model, side: Side) -> Option<FrameId> {
        end_point_frame(model, self.get(Role::Hand(side))?)
    }
}

/// The first End Site of `j`, else its first child joint's frame.
pub(crate) fn end_point_frame(model: &Model, j: JointId) -> Option<FrameId> {
    let n = model.joints().len();
    if let Some(i) = model
        .frames()
        .iter()
        .enumerate()
        .skip(n)
        .find(|(_, f)| f.joint == Some(j))
        .map(|(i, _)| i)
    {
        return Some(FrameId(i));
    }
    model
        .joints()
        .iter()
        .position(|c| c.parent == Some(j))
        .map(FrameId)
}

/// Joints from `a` down to `b` (both included), or `None` when `b` is not below `a`.
pub(crate) fn path_down(model: &Model, a: JointId, b: JointId) -> Option<Vec<JointId>> {
    if !model.is_ancestor_or_self(a, b) {
        return None;
    }
    let mut out = vec![b];
    let mut j = b;
    while j != a {
        j = model.joint(j).parent?;
        out.push(j);
    }
    out.reverse();
    Some(out)
}

/// Rest-pose body directions in world coordinates (unit, orthogonal).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyFrame {
    /// From the feet to the head.
    pub up: Vec3,
    /// The way the character faces.
    pub forward: Vec3,
    /// The character's left.
    pub left: Vec3,
}

impl BodyFrame {
    /// The rotation taking world axes (x, y, z) to (left, up, forward).
    pub fn rotation(&self) -> Quat {
        let m = crate::math::Mat3::from_columns(&[self.left, self.up, self.forward]);
        Quat::from_matrix(&m)
    }
    /// The outward direction of a side (left for the left side, right for the right).
    pub fn outward(&self, side: Side) -> Vec3 {
        match side {
            Side::Left => self.left,
            Side::Right => -self.left,
        }
    }
}

/// Rounds a direction to the nearest signed coordinate axis.
pub fn nearest_axis(v: &Vec3) -> Vec3 {
    let a = v.abs();
    let mut out = Vec3::zeros();
    let k = if a.x >= a.y && a.x >= a.z {
        0
    } else if a.y >= a.z {
        1
    } else {
        2
    };
    out[k] = v[k].signum();
    out
}

/// Real-valued helper: degrees to radians.
#[inline]
pub(crate) fn deg(x: Real) -> Real {
    x.to_radians()
}
