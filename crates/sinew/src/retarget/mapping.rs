//! Key bodies: the bodies of a skeleton or robot that retargeting matches, found from a humanoid
//! map (a BVH character) or from a robot's link names and tree shape, and overridden by a mapping
//! file.
//!
//! # The mapping file
//!
//! A JSON object from key-body names to frame names of the model (URDF link names, BVH joint
//! names); every key it gives replaces the one found automatically, the others stay:
//!
//! ```json
//! { "pelvis": "pelvis", "torso": "torso_link", "left_ankle": "left_ankle_roll_link",
//!   "left_wrist": "left_wrist_yaw_link" }
//! ```
//!
//! Key-body names: `pelvis`, `torso`, `head`, and `left_`/`right_` with `hip`, `knee`, `ankle`,
//! `shoulder`, `elbow`, `wrist`. An unknown key, or a frame the model does not have, is an error
//! that names it.

use super::RetargetError;
use crate::humanoid::{HumanoidMap, Role, Side};
use crate::model::{FrameId, Model};

/// A body retargeting matches between source and target.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
pub enum KeyBody {
    /// The pelvis (the hips, the floating base).
    Pelvis,
    /// The torso (the chest): its orientation is tracked.
    Torso,
    /// The head (optional: a robot may have none).
    Head,
    /// The hip joint of a leg.
    Hip(Side),
    /// The knee.
    Knee(Side),
    /// The ankle: the foot's frame, held when planted.
    Ankle(Side),
    /// The shoulder joint of an arm.
    Shoulder(Side),
    /// The elbow.
    Elbow(Side),
    /// The wrist (the hand).
    Wrist(Side),
}

impl KeyBody {
    /// Every key body, in report order.
    pub const ALL: [KeyBody; 15] = [
        KeyBody::Pelvis,
        KeyBody::Torso,
        KeyBody::Head,
        KeyBody::Hip(Side::Left),
        KeyBody::Knee(Side::Left),
        KeyBody::Ankle(Side::Left),
        KeyBody::Hip(Side::Right),
        KeyBody::Knee(Side::Right),
        KeyBody::Ankle(Side::Right),
        KeyBody::Shoulder(Side::Left),
        KeyBody::Elbow(Side::Left),
        KeyBody::Wrist(Side::Left),
        KeyBody::Shoulder(Side::Right),
        KeyBody::Elbow(Side::Right),
        KeyBody::Wrist(Side::Right),
    ];

    /// Index in [`KeyBody::ALL`].
    pub fn index(self) -> usize {
        KeyBody::ALL
            .iter()
            .position(|&k| k == self)
            .expect("every key body is listed")
    }

    /// The name used in mapping files and reports: `pelvis`, `left_knee`, ...
    pub fn name(self) -> String {
        let (side, part) = match self {
            KeyBody::Pelvis => return "pelvis".into(),
            KeyBody::Torso => return "torso".into(),
            KeyBody::Head => return "head".into(),
            KeyBody::Hip(s) => (s, "hip"),
            KeyBody::Knee(s) => (s, "knee"),
            KeyBody::Ankle(s) => (s, "ankle"),
            KeyBody::Shoulder(s) => (s, "shoulder"),
            KeyBody::Elbow(s) => (s, "elbow"),
            KeyBody::Wrist(s) => (s, "wrist"),
        };
        format!("{}_{part}", side.name())
    }

    /// The key body of a name ([`KeyBody::name`]).
    pub fn from_name(name: &str) -> Option<KeyBody> {
        KeyBody::ALL.into_iter().find(|k| k.name() == name)
    }

    /// Whether a target must have it (every one but the head).
    pub fn required(self) -> bool {
        self != KeyBody::Head
    }

    /// The humanoid-map role of the same body.
    pub fn role(self) -> Role {
        match self {
            KeyBody::Pelvis => Role::Hips,
            KeyBody::Torso => Role::Chest,
            KeyBody::Head => Role::Head,
            KeyBody::Hip(s) => Role::Thigh(s),
            KeyBody::Knee(s) => Role::Shin(s),
            KeyBody::Ankle(s) => Role::Foot(s),
            KeyBody::Shoulder(s) => Role::UpperArm(s),
            KeyBody::Elbow(s) => Role::Forearm(s),
            KeyBody::Wrist(s) => Role::Hand(s),
        }
    }
}

/// Key bodies to frames of one model.
#[derive(Clone, Debug, PartialEq)]
pub struct BodyMap {
    frames: [Option<FrameId>; 15],
}

impl BodyMap {
    /// The frame of a key body, if mapped.
    pub fn get(&self, k: KeyBody) -> Option<FrameId> {
        self.frames[k.index()]
    }
    /// The frame of a key body that [`BodyMap::check_for`] made sure of (the library's own
    /// maps; [`BodyMap::get`] for any other).
    pub(crate) fn frame(&self, k: KeyBody) -> FrameId {
        self.get(k)
            .expect("a checked map has every required key body")
    }
    /// Sets (or clears) a key body.
    pub fn set(&mut self, k: KeyBody, f: Option<FrameId>) {
        self.frames[k.index()] = f;
    }
    /// The mapped key bodies with their frames.
    pub fn iter(&self) -> impl Iterator<Item = (KeyBody, FrameId)> + '_ {
        KeyBody::ALL
            .into_iter()
            .filter_map(|k| self.get(k).map(|f| (k, f)))
    }

    /// The key bodies of a humanoid map: the hips, chest (or the last spine joint), head, thighs,
    /// shins, feet, upper arms, forearms and hands, at their joints' frames.
    /// A map of another model (a joint `model` does not have) is refused.
    pub fn from_humanoid(model: &Model, map: &HumanoidMap) -> Result<BodyMap, RetargetError> {
        map.check_joints(model)?;
        let mut out = BodyMap { frames: [None; 15] };
        for k in KeyBody::ALL {
            let j = match k {
                KeyBody::Torso => map
                    .get(Role::Chest)
                    .or_else(|| map.get(Role::Spine))
                    .or_else(|| map.get(Role::Neck)),
                k => map.get(k.role()),
            };
            out.set(k, j.map(|j| model.joint_frame_at(j)));
        }
        Ok(out)
    }

    /// The key bodies of a robot from its link names and tree shape (see the module docs of
    /// [`retarget`](super)): links named `pelvis` (or the root link), `torso` / `chest` / `waist`,
    /// `head`, and per side (`left` / `right`, `l_` / `r_` prefixes or `_l` / `_r` suffixes)
    /// `hip`, `knee`, `ankle` / `foot`, `shoulder`, `elbow`, `wrist` / `hand`; of several links
    /// with one word, the hip, shoulder and wrist take the one nearest the root, the ankle the
    /// farthest. Each leg's hip, knee and ankle, and each arm's shoulder, elbow and wrist must
    /// lie on one path down the tree from the pelvis.
    pub fn detect_robot(model: &Model) -> BodyMap {
        let nj = model.joints().len();
        // Link frames (not the joints' own frames), with their depth in the tree.
        let depth = |f: &crate::model::Frame| -> usize {
            let mut d = 0;
            let mut j = f.joint;
            while let Some(id) = j {
                d += 1;
                j = model.joint_at(id).parent;
            }
            d
        };
        let links: Vec<(FrameId, String, usize)> = model
            .frames()
            .iter()
            .enumerate()
            .skip(nj)
            .map(|(i, f)| (FrameId(i), f.name.to_lowercase(), depth(f)))
            .collect();
        let side_of = |n: &str| -> Option<Side> {
            let left = n.contains("left") || n.starts_with("l_") || n.ends_with("_l");
            let right = n.contains("right") || n.starts_with("r_") || n.ends_with("_r");
            match (left, right) {
                (true, false) => Some(Side::Left),
                (false, true) => Some(Side::Right),
                _ => None,
            }
        };
        let pick = |words: &[&str], side: Option<Side>, deepest: bool| -> Option<FrameId> {
            let mut best: Option<(FrameId, usize)> = None;
            for w in words {
                for (f, n, d) in &links {
                    if !n.contains(w) || side_of(n) != side {
                        continue;
                    }
                    let better = match best {
                        None => true,
                        Some((_, bd)) => {
                            if deepest {
                                *d > bd
                            } else {
                                *d < bd
                            }
                        }
                    };
                    if better {
                        best = Some((*f, *d));
                    }
                }
                if best.is_some() {
                    break;
                }
            }
            best.map(|b| b.0)
        };
        let mut out = BodyMap { frames: [None; 15] };
        let pelvis = pick(&["pelvis", "base"], None, false)
            .or_else(|| links.iter().find(|l| l.2 <= 1).map(|l| l.0));
        out.set(KeyBody::Pelvis, pelvis);
        out.set(
            KeyBody::Torso,
            pick(&["torso", "chest", "waist"], None, false),
        );
        out.set(KeyBody::Head, pick(&["head"], None, false));
        for s in Side::BOTH {
            out.set(KeyBody::Hip(s), pick(&["hip"], Some(s), false));
            out.set(KeyBody::Knee(s), pick(&["knee"], Some(s), false));
            out.set(KeyBody::Ankle(s), pick(&["ankle", "foot"], Some(s), true));
            out.set(KeyBody::Shoulder(s), pick(&["shoulder"], Some(s), false));
            out.set(KeyBody::Elbow(s), pick(&["elbow"], Some(s), false));
            out.set(KeyBody::Wrist(s), pick(&["wrist", "hand"], Some(s), false));
        }
        // Tree shape: a limb's bodies one below the other, all below the pelvis.
        let below = |upper: Option<FrameId>, lower: Option<FrameId>| -> bool {
            match (upper, lower) {
                (Some(u), Some(l)) => match (model.frame_at(u).joint, model.frame_at(l).joint) {
                    (None, _) => true,
                    (Some(_), None) => false,
                    (Some(a), Some(b)) => model.is_ancestor_or_self_at(a, b),
                },
                _ => true,
            }
        };
        for s in Side::BOTH {
            for chain in [
                [KeyBody::Hip(s), KeyBody::Knee(s), KeyBody::Ankle(s)],
                [KeyBody::Shoulder(s), KeyBody::Elbow(s), KeyBody::Wrist(s)],
            ] {
                let ok = below(out.get(KeyBody::Pelvis), out.get(chain[0]))
                    && below(out.get(chain[0]), out.get(chain[1]))
                    && below(out.get(chain[1]), out.get(chain[2]));
                if !ok {
                    for k in chain {
                        out.set(k, None);
                    }
                }
            }
        }
        out
    }

    /// Overrides key bodies from a mapping file's text (see the [module docs](self)).
    #[cfg(feature = "serde")]
    pub fn apply_json(&mut self, model: &Model, text: &str) -> Result<(), RetargetError> {
        let bad = |what: String| RetargetError::MapFile(what);
        let v: serde_json::Value =
            serde_json::from_str(text).map_err(|e| bad(format!("not valid JSON: {e}")))?;
        let obj = v.as_object().ok_or_else(|| {
            bad("expected a JSON object from key-body names to frame names".into())
        })?;
        for (key, value) in obj {
            let k = KeyBody::from_name(key).ok_or_else(|| {
                bad(format!(
                    "unknown key body '{key}' (known: {})",
                    KeyBody::ALL.map(|k| k.name()).join(", ")
                ))
            })?;
            let name = value
                .as_str()
                .ok_or_else(|| bad(format!("'{key}': expected a frame name as a string")))?;
            let f = model
                .frame(name)
                .map_err(|e| bad(format!("'{key}': {e}")))?;
            self.set(k, Some(f));
        }
        Ok(())
    }

    /// [`BodyMap::check`], and that every mapped frame is one of `model`'s
    /// ([`ModelError::OutOfRange`](crate::model::ModelError::OutOfRange) otherwise).
    pub fn check_for(&self, model: &Model, what: &str) -> Result<(), RetargetError> {
        self.check(what)?;
        for (_, f) in self.iter() {
            model.frame_info(f)?;
        }
        Ok(())
    }

    /// Checks that every required key body is mapped; the error names the missing ones.
    pub fn check(&self, what: &str) -> Result<(), RetargetError> {
        let missing: Vec<String> = KeyBody::ALL
            .into_iter()
            .filter(|k| k.required() && self.get(*k).is_none())
            .map(|k| k.name())
            .collect();
        if missing.is_empty() {
            Ok(())
        } else {
            Err(RetargetError::MissingBodies {
                what: what.to_string(),
                missing,
            })
        }
    }
}
