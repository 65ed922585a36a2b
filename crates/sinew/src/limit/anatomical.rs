//! Anatomical joint limits for a humanoid, from a preset keyed by body part and the
//! [`HumanoidMap`].
//!
//! # Preset file (`data/rig/limits_humanoid.json`, all angles in degrees)
//!
//! ```json
//! {
//!   "units": "degrees",
//!   "parts": {
//!     "shin":    { "hinge": { "flex_min": 0, "flex_max": 150 } },
//!     "thigh":   { "cone":  { "swing": 80, "twist_min": -45, "twist_max": 45,
//!                             "centre": [0.1, -0.7, 0.7] } },
//!     "spine":   { "cone":  { "swing": 30, "twist_min": -25, "twist_max": 25 } }
//!   }
//! }
//! ```
//!
//! Keys are the part names of [`Role::part`] (`spine` applies to every joint of the spine chain
//! below the chest, `neck` to every neck joint below the head); a part that is absent is left
//! unlimited. Two kinds of limit:
//!
//! - `hinge` (knees, elbows, on ball joints): the limb bends one way only, about an anatomical
//!   axis (the knee bends the shin backward, the elbow the forearm forward), by a flexion angle
//!   in `[flex_min, flex_max]` (0 = straight). The rig's two-bone stage keeps it by projection:
//!   it bends the limb only toward the flexion side, within the range.
//! - `cone` (a swing-twist limit): the bone direction stays within `swing` degrees of the cone's
//!   `centre`, and the twist about the bone stays within `[twist_min, twist_max]` (twist measured
//!   from the rest pose). `centre` is a direction in the body frame as `[outward, up, forward]`
//!   (outward is the character's left for left-side parts and right for right-side parts;
//!   normalised; default: the bone's rest direction).
//!
//! The axes come from the rest pose: the bone direction of a joint is from its pivot to the next
//! joint of its chain (or its End Site); the hinge axis is the normal of the rest bend when the
//! limb is bent by more than 10° in the rest pose, else the body-frame axis (`forward × bone` for
//! a knee, `bone × forward` for an elbow).
//!
//! Limits are applied softly: a rig stage never moves a joint farther outside its limit than the
//! pose it started from (a clip that already exceeds a limit is not snapped back, which would
//! make the motion pop when a stage switches on).

use crate::humanoid::{BodyFrame, HumanoidError, HumanoidMap, Role, Side, deg, end_point_frame};
use crate::kinematics::{Workspace, fk_trusted};
use crate::limit::{Cone, LimitError, Limits};
use crate::math::{Quat, Real, Vec3};
use crate::model::{JointId, Model};
use std::collections::BTreeMap;

/// The limit of one body part, angles in radians.
#[derive(Clone, Debug, PartialEq)]
pub enum PartLimit {
    /// One-way bend (knee, elbow): flexion in `[flex_min, flex_max]` [rad], 0 = straight.
    Hinge {
        /// Smallest flexion [rad].
        flex_min: Real,
        /// Largest flexion [rad].
        flex_max: Real,
    },
    /// Swing-twist cone.
    Cone {
        /// Largest angle between the bone and the cone centre [rad].
        swing: Real,
        /// Smallest twist about the bone [rad].
        twist_min: Real,
        /// Largest twist about the bone [rad].
        twist_max: Real,
        /// Cone centre in the body frame `[outward, up, forward]`; `None`: the rest bone
        /// direction.
        centre: Option<[Real; 3]>,
    },
}

/// Limits by body part name ([`Role::part`]).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct LimitPreset {
    /// Part name → limit.
    pub parts: BTreeMap<String, PartLimit>,
}

/// The preset file shipped with sinew, `data/rig/limits_humanoid.json`.
pub const HUMANOID_LIMITS_JSON: &str = include_str!("../../../../data/rig/limits_humanoid.json");

const PARTS: [&str; 14] = [
    "hips",
    "spine",
    "chest",
    "neck",
    "head",
    "clavicle",
    "upper_arm",
    "forearm",
    "hand",
    "thigh",
    "shin",
    "foot",
    "toe",
    "eye",
];

impl LimitPreset {
    /// The built-in humanoid preset (the same numbers as `data/rig/limits_humanoid.json`; a test
    /// checks that they agree).
    pub fn humanoid() -> LimitPreset {
        let cone = |swing: Real, t0: Real, t1: Real, centre: Option<[Real; 3]>| PartLimit::Cone {
            swing: deg(swing),
            twist_min: deg(t0),
            twist_max: deg(t1),
            centre,
        };
        let hinge = |a: Real, b: Real| PartLimit::Hinge {
            flex_min: deg(a),
            flex_max: deg(b),
        };
        let mut parts = BTreeMap::new();
        parts.insert("spine".into(), cone(35.0, -30.0, 30.0, None));
        parts.insert("chest".into(), cone(35.0, -30.0, 30.0, None));
        parts.insert("neck".into(), cone(50.0, -60.0, 60.0, None));
        parts.insert("head".into(), cone(50.0, -70.0, 70.0, None));
        parts.insert("clavicle".into(), cone(35.0, -30.0, 30.0, None));
        parts.insert(
            "upper_arm".into(),
            cone(120.0, -100.0, 100.0, Some([0.6, -0.3, 0.5])),
        );
        parts.insert("forearm".into(), hinge(0.0, 155.0));
        parts.insert("hand".into(), cone(85.0, -60.0, 60.0, None));
        parts.insert(
            "thigh".into(),
            cone(85.0, -60.0, 60.0, Some([0.15, -0.7, 0.7])),
        );
        parts.insert("shin".into(), hinge(0.0, 155.0));
        parts.insert("foot".into(), cone(65.0, -40.0, 40.0, None));
        parts.insert("toe".into(), cone(70.0, -20.0, 20.0, None));
        parts.insert("eye".into(), cone(35.0, -10.0, 10.0, None));
        LimitPreset { parts }
    }

    /// Reads a preset (JSON, degrees; see the [module docs](self)). Unknown part names, a
    /// `units` other than `degrees`, and inconsistent ranges are errors.
    #[cfg(feature = "serde")]
    pub fn from_json(text: &str) -> Result<LimitPreset, HumanoidError> {
        #[derive(serde::Deserialize)]
        #[serde(deny_unknown_fields)]
        struct File {
            units: Option<String>,
            #[serde(default)]
            description: Option<String>,
            parts: BTreeMap<String, Part>,
        }
        #[derive(serde::Deserialize)]
        #[serde(deny_unknown_fields, rename_all = "snake_case")]
        enum Part {
            Hinge {
                flex_min: Real,
                flex_max: Real,
            },
            Cone {
                swing: Real,
                twist_min: Real,
                twist_max: Real,
                #[serde(default)]
                centre: Option<[Real; 3]>,
            },
        }
        let bad = |m: String| HumanoidError::File(format!("limit preset: {m}"));
        let file: File = serde_json::from_str(text).map_err(|e| bad(e.to_string()))?;
        let _ = file.description;
        if let Some(u) = &file.units
            && u != "degrees"
        {
            return Err(bad(format!("units must be \"degrees\", got \"{u}\"")));
        }
        let mut parts = BTreeMap::new();
        for (name, p) in file.parts {
            if !PARTS.contains(&name.as_str()) {
                return Err(bad(format!(
                    "unknown part '{name}'; valid parts: {}",
                    PARTS.join(", ")
                )));
            }
            let limit = match p {
                Part::Hinge { flex_min, flex_max } => {
                    if !(flex_min.is_finite() && flex_max.is_finite() && flex_min <= flex_max)
                        || flex_min < -180.0
                        || flex_max > 180.0
                    {
                        return Err(bad(format!(
                            "'{name}': need -180 <= flex_min <= flex_max <= 180, got {flex_min}..{flex_max}"
                        )));
                    }
                    PartLimit::Hinge {
                        flex_min: deg(flex_min),
                        flex_max: deg(flex_max),
                    }
                }
                Part::Cone {
                    swing,
                    twist_min,
                    twist_max,
                    centre,
                } => {
                    if !((0.0..=180.0).contains(&swing)
                        && twist_min.is_finite()
                        && twist_max.is_finite())
                        || twist_min > twist_max
                        || twist_min < -180.0
                        || twist_max > 180.0
                    {
                        return Err(bad(format!(
                            "'{name}': need 0 <= swing <= 180 and -180 <= twist_min <= twist_max <= 180"
                        )));
                    }
                    if let Some(c) = centre
                        && !(c.iter().all(|x| x.is_finite())
                            && c.iter().map(|x| x * x).sum::<Real>() > 1e-12)
                    {
                        return Err(bad(format!("'{name}': centre must be a non-zero vector")));
                    }
                    PartLimit::Cone {
                        swing: deg(swing),
                        twist_min: deg(twist_min),
                        twist_max: deg(twist_max),
                        centre,
                    }
                }
            };
            parts.insert(name, limit);
        }
        Ok(LimitPreset { parts })
    }

    /// Reads a preset file (a regular file of at most
    /// [`DEFAULT_MAX_FILE_SIZE`](crate::io::DEFAULT_MAX_FILE_SIZE) bytes).
    #[cfg(feature = "serde")]
    pub fn load(path: &std::path::Path) -> Result<LimitPreset, HumanoidError> {
        LimitPreset::load_limited(path, crate::io::DEFAULT_MAX_FILE_SIZE)
    }

    /// Reads a preset file of at most `max_file_size` bytes (a regular file, links followed).
    #[cfg(feature = "serde")]
    pub fn load_limited(
        path: &std::path::Path,
        max_file_size: u64,
    ) -> Result<LimitPreset, HumanoidError> {
        let text = crate::io::read_text(path, max_file_size)?;
        LimitPreset::from_json(&text)
            .map_err(|e| HumanoidError::File(format!("{}: {e}", path.display())))
    }
}

/// A limit resolved onto one joint of a model: axes in the joint's placement frame.
#[derive(Clone, Debug, PartialEq)]
pub enum JointAnatomy {
    /// One-way bend; `axis` is the flexion axis (unit) in the joint's placement frame: a positive
    /// rotation about it flexes the limb.
    Hinge {
        /// Flexion axis (unit, placement frame).
        axis: Vec3,
        /// Smallest flexion [rad].
        flex_min: Real,
        /// Largest flexion [rad].
        flex_max: Real,
    },
    /// Swing-twist cone; `bone` and `centre` are unit directions in the placement frame. The same
    /// limit a [`Problem`](crate::solver::Problem) keeps in every step when given it
    /// ([`AnatomicalLimits::add_to`]).
    Cone(Cone),
}

/// The limits of every limited joint of a model.
#[derive(Clone, Debug, PartialEq)]
pub struct AnatomicalLimits {
    per_joint: Vec<Option<JointAnatomy>>,
}

impl AnatomicalLimits {
    /// No limits.
    pub fn none(model: &Model) -> Self {
        AnatomicalLimits {
            per_joint: vec![None; model.joints().len()],
        }
    }

    /// Resolves `preset` onto the joints of `model` through `map` (see the [module docs](self)).
    /// A map with joints that are not `model`'s is refused ([`HumanoidMap::check_joints`]).
    pub fn new(
        model: &Model,
        map: &HumanoidMap,
        preset: &LimitPreset,
    ) -> Result<Self, HumanoidError> {
        map.check_joints(model)?;
        Ok(Self::new_at(model, map, preset))
    }

    /// [`AnatomicalLimits::new`] for a map of `model` (validated where it entered).
    pub(crate) fn new_at(model: &Model, map: &HumanoidMap, preset: &LimitPreset) -> Self {
        let mut out = AnatomicalLimits::none(model);
        let mut ws = Workspace::new(model);
        fk_trusted(model, &model.neutral(), &mut ws);
        let body = map.body_frame_at(model);
        let pos = |j: JointId| ws.joint_pose_at(j).translation.vector;
        // Rest world rotation of a joint's placement frame (the joint's own rest rotation, since
        // the motion is the identity at neutral).
        let place = |j: JointId| ws.joint_pose_at(j).rotation;
        // Bone direction (world, rest) from j toward `next`, skipping zero-length bones.
        let bone_dir = |j: JointId, next: Option<Vec3>| -> Vec3 {
            let p = pos(j);
            let d = next.map(|n| n - p).unwrap_or_else(Vec3::zeros);
            if d.norm() > 1e-9 {
                return d.normalize();
            }
            // First descendant frame away from the pivot.
            let end = model.subtree_end_at(j);
            for f in model.frames() {
                if let Some(fj) = f.joint
                    && fj.0 >= j.0
                    && fj.0 < end
                {
                    let x = ws.joint_pose_at(fj) * f.joint_from_frame;
                    let d = x.translation.vector - p;
                    if d.norm() > 1e-9 {
                        return d.normalize();
                    }
                }
            }
            body.up
        };
        let frame_pos =
            |f: Option<crate::model::FrameId>| f.map(|f| ws.frame_position_at(model, f));
        let role_pos = |r: Role| map.get(r).map(pos);
        let cone_for = |part: &str, side: Option<Side>, j: JointId, next: Option<Vec3>| {
            let Some(PartLimit::Cone {
                swing,
                twist_min,
                twist_max,
                centre,
            }) = preset.parts.get(part)
            else {
                return None;
            };
            let bone_w = bone_dir(j, next);
            let centre_w = match centre {
                None => bone_w,
                Some(c) => {
                    let outward = side.map(|s| body.outward(s)).unwrap_or(body.left * 0.0);
                    let v = outward * c[0] + body.up * c[1] + body.forward * c[2];
                    if v.norm() > 1e-12 {
                        v.normalize()
                    } else {
                        bone_w
                    }
                }
            };
            let r = place(j).inverse();
            Some(JointAnatomy::Cone(Cone {
                bone: r * bone_w,
                centre: r * centre_w,
                swing: *swing,
                twist_min: *twist_min,
                twist_max: *twist_max,
            }))
        };
        let mut set = |j: JointId, l: Option<JointAnatomy>| {
            if l.is_some() {
                out.per_joint[j.0] = l;
            }
        };
        // Spine chain: every joint below the chest gets "spine", the chest "chest".
        let spine = map.spine_joints_at(model);
        let chest = map.get(Role::Chest);
        let above_chest = map.get(Role::Neck).or(map.get(Role::Head)).map(pos);
        for (i, &j) in spine.iter().enumerate() {
            let next = spine.get(i + 1).map(|&n| pos(n)).or(above_chest);
            let part = if Some(j) == chest { "chest" } else { "spine" };
            set(j, cone_for(part, None, j, next));
        }
        let neck = map.neck_joints_at(model);
        let head = map.get(Role::Head);
        for (i, &j) in neck.iter().enumerate() {
            if Some(j) == head {
                continue;
            }
            let next = neck.get(i + 1).map(|&n| pos(n));
            set(j, cone_for("neck", None, j, next));
        }
        if let Some(h) = head {
            let next = end_point_frame(model, h).map(|f| ws.frame_position_at(model, f));
            set(h, cone_for("head", None, h, next));
        }
        for s in Side::BOTH {
            let sided = [
                (Role::Clavicle(s), role_pos(Role::UpperArm(s))),
                (Role::UpperArm(s), role_pos(Role::Forearm(s))),
                (Role::Hand(s), frame_pos(map.hand_tip_frame_at(model, s))),
                (Role::Thigh(s), role_pos(Role::Shin(s))),
                (Role::Foot(s), frame_pos(map.toe_frame_at(model, s))),
                (
                    Role::Toe(s),
                    map.get(Role::Toe(s))
                        .and_then(|t| end_point_frame(model, t))
                        .map(|f| ws.frame_position_at(model, f)),
                ),
                (
                    Role::Eye(s),
                    map.get(Role::Eye(s))
                        .and_then(|e| end_point_frame(model, e))
                        .map(|f| ws.frame_position_at(model, f))
                        .or_else(|| map.get(Role::Eye(s)).map(|e| pos(e) + body.forward)),
                ),
            ];
            for (role, next) in sided {
                if let Some(j) = map.get(role) {
                    set(j, cone_for(role.part(), Some(s), j, next));
                }
            }
            // Hinges: the knee bends the shin backward, the elbow the forearm forward.
            for (upper, mid, tip, knee) in [
                (Role::Thigh(s), Role::Shin(s), Role::Foot(s), true),
                (Role::UpperArm(s), Role::Forearm(s), Role::Hand(s), false),
            ] {
                let (Some(a), Some(b), Some(c)) = (map.get(upper), map.get(mid), map.get(tip))
                else {
                    continue;
                };
                let Some(PartLimit::Hinge { flex_min, flex_max }) = preset.parts.get(mid.part())
                else {
                    continue;
                };
                let axis_w = hinge_axis_rest(&pos(a), &pos(b), &pos(c), &body, knee);
                // The hinge axis lives in the middle joint's placement frame.
                let pr = ws.placement_rotation_at(model, b);
                set(
                    b,
                    Some(JointAnatomy::Hinge {
                        axis: pr.inverse() * axis_w,
                        flex_min: *flex_min,
                        flex_max: *flex_max,
                    }),
                );
            }
        }
        out
    }

    /// The limit of a joint, if any.
    pub fn get(&self, j: JointId) -> Option<&JointAnatomy> {
        self.per_joint.get(j.0).and_then(|l| l.as_ref())
    }

    /// True when the local rotation `r` of joint `j` satisfies its cone limit (to `tol` [rad]);
    /// joints without a cone always do.
    pub fn within(&self, j: JointId, r: &Quat, tol: Real) -> bool {
        self.cone(j).is_none_or(|c| c.contains(r, tol))
    }

    /// The cone of a joint, if it has one.
    pub fn cone(&self, j: JointId) -> Option<&Cone> {
        match self.get(j) {
            Some(JointAnatomy::Cone(c)) => Some(c),
            _ => None,
        }
    }

    /// Gives a problem's limits the limits of the joints in `joints` (all of them for `None`),
    /// so that the engine keeps them in every step: each cone as it is, and each hinge (a ball
    /// joint that bends about one axis) as the cone that allows only a turn about that axis:
    /// zero swing of the axis, its flexion range as the twist range.
    pub fn add_to(
        &self,
        model: &Model,
        limits: &mut Limits,
        joints: Option<&[JointId]>,
    ) -> Result<(), LimitError> {
        for (i, l) in self.per_joint.iter().enumerate() {
            if !joints.is_none_or(|js| js.contains(&JointId(i))) {
                continue;
            }
            match l {
                Some(JointAnatomy::Cone(c)) => limits.set_cone(model, JointId(i), c.clone())?,
                Some(JointAnatomy::Hinge {
                    axis,
                    flex_min,
                    flex_max,
                }) => limits.set_cone(model, JointId(i), hinge_cone(axis, *flex_min, *flex_max))?,
                None => {}
            }
        }
        Ok(())
    }

    /// Number of limited joints.
    pub fn count(&self) -> usize {
        self.per_joint.iter().filter(|l| l.is_some()).count()
    }
}

/// The flexion axis of a limb in the rest pose (world): the bend normal when the rest limb is
/// bent by more than 10° (signed to agree with the anatomical axis), else the anatomical axis
/// (`forward × bone` for a knee, `bone × forward` for an elbow), orthogonalised to the bone.
pub fn hinge_axis_rest(a: &Vec3, b: &Vec3, c: &Vec3, body: &BodyFrame, knee: bool) -> Vec3 {
    let u = (b - a).normalize();
    let w = (c - b).normalize();
    let anatomical = if knee {
        body.forward.cross(&u)
    } else {
        u.cross(&body.forward)
    };
    let anatomical = {
        let v = anatomical - u * u.dot(&anatomical);
        if v.norm() > 1e-9 {
            v.normalize()
        } else {
            // Bone along the forward axis: fall back to the body's left.
            body.left
        }
    };
    let n = u.cross(&w);
    if n.norm() > deg(10.0).sin() {
        let n = n.normalize();
        if n.dot(&anatomical) >= 0.0 { n } else { -n }
    } else {
        anatomical
    }
}

/// The cone of a hinge about the unit `axis` (placement frame) with flexion in
/// `[flex_min, flex_max]`: the axis may not swing, and the twist about it is the flexion.
pub fn hinge_cone(axis: &Vec3, flex_min: Real, flex_max: Real) -> Cone {
    Cone {
        bone: *axis,
        centre: *axis,
        swing: 0.0,
        twist_min: flex_min,
        twist_max: flex_max,
    }
}

/// Projects a ball joint's local rotation `r` onto its cone limit, softly (see
/// [`Cone::project_soft`]); other limits return `r`.
pub fn project_cone_soft(limit: &JointAnatomy, r: &Quat, reference: &Quat) -> Quat {
    match limit {
        JointAnatomy::Cone(c) => c.project_soft(r, reference),
        JointAnatomy::Hinge { .. } => *r,
    }
}
