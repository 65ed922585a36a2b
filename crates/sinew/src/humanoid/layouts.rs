//! The known layouts' joint names and their length units.

use super::{Role, Side};
use crate::math::Real;

/// One known layout: (role, joint name) for the left side and the centre; the right side is
/// derived by `mirror`.
pub(super) struct Layout {
    pub(super) name: &'static str,
    /// Metres per file unit, when the source documents it.
    pub(super) unit: Option<Real>,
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

pub(super) const LAYOUTS: &[Layout] = &[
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
    pub(super) fn entries(&self) -> Vec<(Role, String)> {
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
