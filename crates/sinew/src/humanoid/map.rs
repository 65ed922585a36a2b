//! The map itself: detection, the override file, validation and the joint paths it gives.

use super::layouts::{LAYOUTS, layout_unit};
use super::{BodyFrame, HumanoidError, ROLE_COUNT, Role, Side};
use crate::kinematics::{Workspace, fk_trusted};
use crate::math::{Real, Vec3};
use crate::model::{FrameId, JointId, Model, ModelError};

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

/// Which joint plays which body role. See the [module docs](super).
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

    /// Detects the layout from the model's joint names (see the [module docs](super)) and checks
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

    /// Reads an override file (JSON, see the [module docs](super)) on top of the detected map.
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
        let name = |j: JointId| model.joint_at(j).name.clone();
        // Strictly below (or equal, when allowed).
        let below = |upper: Role, lower: Role, allow_equal: bool| -> Result<(), HumanoidError> {
            let (Some(a), Some(b)) = (self.get(upper), self.get(lower)) else {
                return Ok(());
            };
            if a == b && allow_equal {
                return Ok(());
            }
            if a == b || !model.is_ancestor_or_self_at(a, b) {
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
                && model.is_ancestor_or_self_at(sp, th)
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

    /// Refuses a map with a joint that is not one of `model`'s (a map made for another model):
    /// [`HumanoidError::UnknownJoint`] with [`ModelError::OutOfRange`], naming the first role.
    pub fn check_joints(&self, model: &Model) -> Result<(), HumanoidError> {
        for (role, j) in self.roles() {
            if let Err(error) = model.joint(j) {
                return Err(HumanoidError::UnknownJoint {
                    role: role.name(),
                    error,
                });
            }
        }
        Ok(())
    }

    /// The joints from `lower` up to `upper` (both included), ordered from `upper` down; `None`
    /// when either role is unmapped or `lower` is not below `upper`. A map with joints that are
    /// not `model`'s is refused ([`HumanoidMap::check_joints`]).
    pub fn path(
        &self,
        model: &Model,
        upper: Role,
        lower: Role,
    ) -> Result<Option<Vec<JointId>>, HumanoidError> {
        self.check_joints(model)?;
        Ok(self.path_at(model, upper, lower))
    }

    /// [`HumanoidMap::path`] for a map of `model` (validated where it entered).
    pub(crate) fn path_at(&self, model: &Model, upper: Role, lower: Role) -> Option<Vec<JointId>> {
        let (a, b) = (self.get(upper)?, self.get(lower)?);
        path_down(model, a, b)
    }

    /// The joints of the spine chain, from the `spine` joint up to the `chest` joint; refuses
    /// what [`HumanoidMap::path`] refuses.
    pub fn spine_joints(&self, model: &Model) -> Result<Vec<JointId>, HumanoidError> {
        self.check_joints(model)?;
        Ok(self.spine_joints_at(model))
    }

    /// [`HumanoidMap::spine_joints`] for a map of `model`.
    pub(crate) fn spine_joints_at(&self, model: &Model) -> Vec<JointId> {
        self.path_at(model, Role::Spine, Role::Chest)
            .unwrap_or_default()
    }

    /// The joints of the neck chain, from `neck` (or the head when there is no neck) up to the
    /// head; refuses what [`HumanoidMap::path`] refuses.
    pub fn neck_joints(&self, model: &Model) -> Result<Vec<JointId>, HumanoidError> {
        self.check_joints(model)?;
        Ok(self.neck_joints_at(model))
    }

    /// [`HumanoidMap::neck_joints`] for a map of `model`.
    pub(crate) fn neck_joints_at(&self, model: &Model) -> Vec<JointId> {
        match self.get(Role::Neck) {
            Some(_) => self
                .path_at(model, Role::Neck, Role::Head)
                .unwrap_or_default(),
            None => self.get(Role::Head).into_iter().collect(),
        }
    }

    /// The rest-pose body frame (see the [module docs](super)); refuses what
    /// [`HumanoidMap::path`] refuses.
    pub fn body_frame(&self, model: &Model) -> Result<BodyFrame, HumanoidError> {
        self.check_joints(model)?;
        Ok(self.body_frame_at(model))
    }

    /// [`HumanoidMap::body_frame`] for a map of `model`.
    pub(crate) fn body_frame_at(&self, model: &Model) -> BodyFrame {
        let mut ws = Workspace::new(model);
        fk_trusted(model, &model.neutral(), &mut ws);
        let pos = |r: Role| {
            self.get(r)
                .map(|j| ws.joint_pose_at(j).translation.vector)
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
    /// End Site (or its first child joint); refuses what [`HumanoidMap::path`] refuses.
    pub fn toe_frame(&self, model: &Model, side: Side) -> Result<Option<FrameId>, HumanoidError> {
        self.check_joints(model)?;
        Ok(self.toe_frame_at(model, side))
    }

    /// [`HumanoidMap::toe_frame`] for a map of `model`.
    pub(crate) fn toe_frame_at(&self, model: &Model, side: Side) -> Option<FrameId> {
        if let Some(t) = self.get(Role::Toe(side)) {
            return Some(model.joint_frame_at(t));
        }
        let foot = self.get(Role::Foot(side))?;
        end_point_frame(model, foot)
    }

    /// The frame at the tip of the hand (its End Site or first child), for reach and look-at;
    /// refuses what [`HumanoidMap::path`] refuses.
    pub fn hand_tip_frame(
        &self,
        model: &Model,
        side: Side,
    ) -> Result<Option<FrameId>, HumanoidError> {
        self.check_joints(model)?;
        Ok(self.hand_tip_frame_at(model, side))
    }

    /// [`HumanoidMap::hand_tip_frame`] for a map of `model`.
    pub(crate) fn hand_tip_frame_at(&self, model: &Model, side: Side) -> Option<FrameId> {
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
    if !model.is_ancestor_or_self_at(a, b) {
        return None;
    }
    let mut out = vec![b];
    let mut j = b;
    while j != a {
        j = model.joint_at(j).parent?;
        out.push(j);
    }
    out.reverse();
    Some(out)
}
