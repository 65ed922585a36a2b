//! The look-at stage: the neck and head turn so that the head faces a point, within an angle of
//! the chest's forward direction, and the eyes follow within their own angle.

use super::super::{Rig, RigError};
use super::{require_ball, write_rotation};
use crate::humanoid::{self, Role, Side};
use crate::kinematics::{Workspace, fk_subtree_trusted, fk_trusted};
use crate::limit::anatomical::project_cone_soft;
use crate::math::rotation::{rotation_between, scale_rotation};
use crate::math::{Quat, Real, Vec3};
use crate::model::JointId;

#[derive(Clone, Debug)]
pub(in crate::rig) struct LookAt {
    pub(in crate::rig) joints: Vec<JointId>,
    pub(in crate::rig) shares: Vec<Real>,
    pub(in crate::rig) head: JointId,
    pub(in crate::rig) head_forward: Vec3,
    pub(in crate::rig) chest: JointId,
    pub(in crate::rig) chest_forward: Vec3,
    pub(in crate::rig) max_angle: Real,
    pub(in crate::rig) eyes: Vec<(JointId, Vec3)>,
    pub(in crate::rig) eye_max_angle: Real,
    pub(in crate::rig) target: Option<Vec3>,
    pub(in crate::rig) weight: Real,
    pub(in crate::rig) error: Real,
}

impl Rig {
    pub(in crate::rig) fn build_look_at(
        &self,
        joints: &[String],
        shares: &[Real],
        max_angle: Real,
        eyes: bool,
        eye_max_angle: Real,
        body: &humanoid::BodyFrame,
    ) -> Result<LookAt, RigError> {
        let model = &self.model;
        let head = self.map.require(Role::Head)?;
        let chest = self.map.require(Role::Chest)?;
        let list: Vec<JointId> = if joints.is_empty() {
            self.map.neck_joints_at(model)
        } else {
            let mut v = Vec::with_capacity(joints.len());
            for r in joints {
                v.push(self.role(r)?.1);
            }
            v
        };
        if list.last() != Some(&head) {
            return Err(RigError::Contradiction(
                "look_at: the joint list must end with the head".into(),
            ));
        }
        for w in list.windows(2) {
            if !(w[0] != w[1] && model.is_ancestor_or_self_at(w[0], w[1])) {
                return Err(RigError::Contradiction(format!(
                    "look_at: '{}' is not above '{}'",
                    model.joint_at(w[0]).name,
                    model.joint_at(w[1]).name
                )));
            }
        }
        if list.contains(&chest) {
            return Err(RigError::Contradiction(
                "look_at: the chest is the reference of the look-at limit and cannot turn with the head".into(),
            ));
        }
        for &j in &list {
            require_ball(model, j, "look_at")?;
        }
        let shares: Vec<Real> = if shares.is_empty() {
            let n = list.len();
            if n == 1 {
                vec![1.0]
            } else {
                let rest = 0.5 / (n - 1) as Real;
                (0..n)
                    .map(|i| if i + 1 == n { 0.5 } else { rest })
                    .collect()
            }
        } else {
            if shares.len() != list.len()
                || shares.iter().any(|s| !(s.is_finite() && *s >= 0.0))
                || shares.iter().sum::<Real>() <= 0.0
            {
                return Err(RigError::File(format!(
                    "look_at: need one non-negative share per joint ({} joints, {} shares)",
                    list.len(),
                    shares.len()
                )));
            }
            let s: Real = shares.iter().sum();
            shares.iter().map(|x| x / s).collect()
        };
        for (n, v) in [("max_angle", max_angle), ("eye_max_angle", eye_max_angle)] {
            if !(0.0..=180.0).contains(&v) {
                return Err(RigError::File(format!(
                    "look_at: {n} must be in [0, 180] degrees, got {v}"
                )));
            }
        }
        let mut ws = Workspace::new(model);
        fk_trusted(model, &model.neutral(), &mut ws);
        let fwd = |j: JointId| ws.joint_pose_at(j).rotation.inverse() * body.forward;
        let eyes = if eyes {
            Side::BOTH
                .iter()
                .filter_map(|s| self.map.get(Role::Eye(*s)))
                .filter(|&e| require_ball(model, e, "look_at eyes").is_ok())
                .map(|e| (e, fwd(e)))
                .collect()
        } else {
            Vec::new()
        };
        Ok(LookAt {
            head_forward: fwd(head),
            chest_forward: fwd(chest),
            joints: list,
            shares,
            head,
            chest,
            max_angle: max_angle.to_radians(),
            eyes,
            eye_max_angle: eye_max_angle.to_radians(),
            target: None,
            weight: 1.0,
            error: 0.0,
        })
    }

    pub(in crate::rig) fn look_at_stage(&mut self, ws: &mut Workspace, q: &mut [Real]) {
        let model = &self.model;
        let Some(la) = self.look_at.as_ref() else {
            return;
        };
        let Some(target) = la.target.filter(|_| la.weight > 0.0) else {
            return;
        };
        let w = la.weight;
        // Two passes: the second corrects for the head pivot moving with the neck.
        for pass in 0..2 {
            let xh = ws.joint_pose_at(la.head);
            let h = xh.translation.vector;
            let d = target - h;
            if d.norm() <= 1e-12 * self.scale {
                return;
            }
            let mut dir = d.normalize();
            // Keep the head within max_angle of the chest's forward direction.
            let cf = ws.joint_pose_at(la.chest).rotation * la.chest_forward;
            let ang = cf.angle(&dir);
            if ang > la.max_angle {
                let r = rotation_between(&cf, &dir);
                dir = scale_rotation(&r, la.max_angle / ang) * cf;
            }
            let f0 = xh.rotation * la.head_forward;
            let total = scale_rotation(
                &rotation_between(&f0, &dir),
                if pass == 0 { w } else { 1.0 },
            );
            if pass == 1 && w < 1.0 {
                break;
            }
            let mut k = Quat::identity();
            let n = la.joints.len();
            let joints = if pass == 0 {
                &la.joints[..]
            } else {
                &la.joints[n - 1..]
            };
            let mut spent = 0.0;
            for (idx, &j) in joints.iter().enumerate() {
                let share = if pass == 0 { la.shares[idx] } else { 1.0 };
                let last = idx + 1 == joints.len();
                let wj = ws.joint_pose_at(j).rotation;
                let pj = ws.placement_rotation_at(model, j);
                // The head's forward after the corrections so far.
                let c = if last {
                    rotation_between(&(k * f0), &(total * f0))
                } else {
                    spent += share;
                    let want = scale_rotation(&total, spent);
                    want * k.inverse()
                };
                let old = pj.inverse() * wj;
                let mut local = (k * pj).inverse() * (c * k * wj);
                if let Some(lim) = self.limits.get(j) {
                    local = project_cone_soft(lim, &local, &old);
                }
                write_rotation(model, q, j, &local);
                k = (k * pj) * local * wj.inverse();
            }
            fk_subtree_trusted(model, q, ws, joints[0]);
        }
        // Eyes.
        let hf = ws.joint_pose_at(la.head).rotation * la.head_forward;
        for &(e, fwd) in &la.eyes {
            let x = ws.joint_pose_at(e);
            let d = target - x.translation.vector;
            if d.norm() <= 1e-12 * self.scale {
                continue;
            }
            let mut dir = d.normalize();
            let ang = hf.angle(&dir);
            if ang > la.eye_max_angle {
                let r = rotation_between(&hf, &dir);
                dir = scale_rotation(&r, la.eye_max_angle / ang) * hf;
            }
            let f0 = x.rotation * fwd;
            let c = scale_rotation(&rotation_between(&f0, &dir), w);
            let pj = ws.placement_rotation_at(model, e);
            let old = pj.inverse() * x.rotation;
            let mut local = pj.inverse() * (c * x.rotation);
            if let Some(lim) = self.limits.get(e) {
                local = project_cone_soft(lim, &local, &old);
            }
            write_rotation(model, q, e, &local);
            fk_subtree_trusted(model, q, ws, e);
        }
    }
}
