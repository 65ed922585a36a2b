//! The limb stage: a two-bone leg or arm with a pole (an explicit point or direction, or
//! automatic from the input pose) and the anatomical hinge (the knee and elbow bend one way only,
//! within their flexion range).

use super::super::{EffectorGoal, PoleDesc, Rig, RigError};
use super::{blend_rotation, require_ball, write_rotation};
use crate::humanoid::Role;
use crate::kinematics::{Workspace, fk_subtree_trusted};
use crate::limit::anatomical::{JointAnatomy, project_cone_soft};
use crate::math::{Quat, Real, Vec3, angle_of};
use crate::model::{FrameId, JointId};
use crate::solver::analytic::{Swivel, TwoBoneInput, two_bone};

#[derive(Clone, Debug)]
pub(in crate::rig) enum Pole {
    Auto,
    Point(Vec3),
    Direction(Vec3),
}

#[derive(Clone, Debug)]
pub(in crate::rig) struct Limb {
    pub(in crate::rig) name: String,
    pub(in crate::rig) tip_role: Role,
    pub(in crate::rig) upper: JointId,
    pub(in crate::rig) mid: JointId,
    pub(in crate::rig) tip: JointId,
    pub(in crate::rig) effector: FrameId,
    pub(in crate::rig) hinge: Option<(Vec3, Real, Real)>,
    pub(in crate::rig) pole: Pole,
    pub(in crate::rig) soften: Real,
    pub(in crate::rig) goal: EffectorGoal,
    pub(in crate::rig) error: (Real, Real),
    pub(in crate::rig) reached: bool,
}

impl Rig {
    #[allow(clippy::too_many_arguments)]
    pub(in crate::rig) fn build_limb(
        &self,
        name: &str,
        upper: &str,
        mid: &str,
        tip: &str,
        pole: &PoleDesc,
        soften: Real,
    ) -> Result<Limb, RigError> {
        let model = &self.model;
        let (_, u) = self.role(upper)?;
        let (_, m) = self.role(mid)?;
        let (tip_role, t) = self.role(tip)?;
        let chain_ok = u != m
            && m != t
            && model.is_ancestor_or_self_at(u, m)
            && model.is_ancestor_or_self_at(m, t);
        if !chain_ok {
            return Err(RigError::Contradiction(format!(
                "limb '{name}': '{upper}' ({}), '{mid}' ({}) and '{tip}' ({}) are not a chain down the joint tree",
                model.joint_at(u).name,
                model.joint_at(m).name,
                model.joint_at(t).name
            )));
        }
        for (j, r) in [(u, upper), (m, mid), (t, tip)] {
            require_ball(model, j, &format!("limb '{name}', role '{r}'"))?;
        }
        if !(0.0..=1.0).contains(&soften) {
            return Err(RigError::File(format!(
                "limb '{name}': soften must be in [0, 1], got {soften}"
            )));
        }
        let hinge = match self.limits.get(m) {
            Some(JointAnatomy::Hinge {
                axis,
                flex_min,
                flex_max,
            }) => Some((*axis, *flex_min, *flex_max)),
            _ => None,
        };
        let finite = |v: &[Real; 3]| v.iter().all(|x| x.is_finite());
        let pole = match pole {
            PoleDesc::Auto => Pole::Auto,
            PoleDesc::Point(p) if finite(p) => Pole::Point(Vec3::new(p[0], p[1], p[2])),
            PoleDesc::Direction(p) if finite(p) && p.iter().any(|x| *x != 0.0) => {
                Pole::Direction(Vec3::new(p[0], p[1], p[2]))
            }
            _ => {
                return Err(RigError::File(format!(
                    "limb '{name}': the pole needs finite numbers (and a non-zero direction)"
                )));
            }
        };
        Ok(Limb {
            name: name.to_string(),
            tip_role,
            upper: u,
            mid: m,
            tip: t,
            effector: model.joint_frame_at(t),
            hinge,
            pole,
            soften,
            goal: EffectorGoal::default(),
            error: (0.0, 0.0),
            reached: true,
        })
    }

    /// The tip target of a limb for its effector's position target, given the tip's predicted
    /// world rotation.
    pub(in crate::rig) fn tip_target(
        &self,
        l: &Limb,
        ws: &Workspace,
        t: &Vec3,
        tip_rotation: &Quat,
    ) -> Vec3 {
        if l.effector == self.model.joint_frame_at(l.tip) {
            return *t;
        }
        let x = ws.joint_pose_at(l.tip);
        let offset = ws.frame_position_at(&self.model, l.effector) - x.translation.vector;
        t - (tip_rotation * x.rotation.inverse()) * offset
    }

    pub(in crate::rig) fn limb_stage(&mut self, i: usize, ws: &mut Workspace, q: &mut [Real]) {
        let model = &self.model;
        let l = &self.limbs[i];
        let g = l.goal;
        if !g.active() {
            self.limbs[i].reached = true;
            return;
        }
        let (xu, xm, xt) = (
            *ws.joint_pose_at(l.upper),
            *ws.joint_pose_at(l.mid),
            *ws.joint_pose_at(l.tip),
        );
        let (a, b, c) = (
            xu.translation.vector,
            xm.translation.vector,
            xt.translation.vector,
        );
        let (wu, wm, wt) = (xu.rotation, xm.rotation, xt.rotation);
        let (pu, pm, pt) = (
            ws.placement_rotation_at(model, l.upper),
            ws.placement_rotation_at(model, l.mid),
            ws.placement_rotation_at(model, l.tip),
        );
        let hinge = l.hinge.map(|(k, lo, hi)| (pm * k, lo, hi));
        // The limb bends within its hinge's flexion range (without a hinge, in its bend plane,
        // up to folded), swivelling toward the pole.
        let (pole, swivel) = match l.pole {
            Pole::Point(p) => (
                p - a,
                Swivel::Pole {
                    fade_length: (p - a).norm(),
                },
            ),
            Pole::Direction(d) => (
                d,
                Swivel::Pole {
                    fade_length: d.norm(),
                },
            ),
            // With a hinge, the limb keeps bending the way it bends (measured on the hinge axis,
            // which a straight limb has too); without one, its middle joint keeps lying off the
            // root–tip line where it lies.
            Pole::Auto if hinge.is_some() => (Vec3::zeros(), Swivel::KeepHinge),
            Pole::Auto => {
                let ac = c - a;
                let n2 = ac.norm_squared();
                let bend = if n2 > 0.0 {
                    (b - a) - ac * ((b - a).dot(&ac) / n2)
                } else {
                    Vec3::zeros()
                };
                (
                    bend,
                    Swivel::Pole {
                        fade_length: (b - a).norm(),
                    },
                )
            }
        };
        let limb = TwoBoneInput {
            root: a,
            mid: b,
            pole,
            soften: l.soften,
            mid_axis: hinge.map(|h| h.0),
            mid_range: Some(hinge.map_or((0.0, std::f64::consts::PI), |h| (h.1, h.2))),
            swivel,
            ..TwoBoneInput::default()
        };
        let wp = if g.has_position() {
            g.position_weight
        } else {
            0.0
        };
        let wr = if g.has_rotation() {
            g.rotation_weight
        } else {
            0.0
        };
        let follow_of = |ru: &Quat, rm: &Quat| ru * rm * wt;
        let final_tip = |follow: &Quat| match g.rotation {
            Some(r) if wr > 0.0 => blend_rotation(follow, &r, wr),
            _ => *follow,
        };
        let mut r_up = Quat::identity();
        let mut r_mid = Quat::identity();
        let mut reached = true;
        if let Some(t) = g.position.filter(|_| wp > 0.0) {
            let offset_effector = l.effector != model.joint_frame_at(l.tip);
            // An effector off the tip joint whose rotation follows the limb is rigid on the lower
            // bone: solve the limb out to the effector point directly. With a rotation goal the
            // offset turns with the goal's blend: iterate to the fixed point.
            let rigid = offset_effector && wr == 0.0;
            let c_eff = if rigid {
                ws.frame_position_at(model, l.effector)
            } else {
                c
            };
            let mut predicted = final_tip(&wt);
            let mut last = Vec3::repeat(Real::INFINITY);
            for _ in 0..if offset_effector && !rigid { 12 } else { 1 } {
                let t_tip = if rigid {
                    t
                } else {
                    self.tip_target(l, ws, &t, &predicted)
                };
                if (t_tip - last).norm() <= 1e-12 * self.scale {
                    break;
                }
                last = t_tip;
                let s = two_bone(&TwoBoneInput {
                    tip: c_eff,
                    target: t_tip,
                    weight: wp,
                    ..limb
                });
                reached = s.reached;
                r_up = s.root_correction;
                r_mid = s.mid_correction;
                predicted = final_tip(&follow_of(&r_up, &r_mid));
            }
        }
        // Upper joint, softly limited.
        let lu_old = pu.inverse() * wu;
        let mut lu = pu.inverse() * (r_up * wu);
        if let Some(lim) = self.limits.get(l.upper) {
            lu = project_cone_soft(lim, &lu, &lu_old);
        }
        let applied_up = pu * lu * wu.inverse();
        // A limit that changed the upper joint's turn leaves the target unreached.
        if angle_of(&(applied_up * r_up.inverse())) > 1e-9 {
            reached = false;
        }
        // Middle joint: its placement turns with the upper joint.
        let pm_new = applied_up * pm;
        let lm = pm_new.inverse() * (applied_up * r_mid * wm);
        let applied_mid = pm_new * lm * wm.inverse();
        // Tip joint: follows the lower bone, blended toward the goal's rotation, softly limited.
        let pt_new = applied_mid * pt;
        let lt_old = pt.inverse() * wt;
        let mut lt = pt_new.inverse() * final_tip(&(applied_mid * wt));
        if let Some(lim) = self.limits.get(l.tip) {
            lt = project_cone_soft(lim, &lt, &lt_old);
        }
        let (upper, mid, tip) = (l.upper, l.mid, l.tip);
        write_rotation(model, q, upper, &lu);
        write_rotation(model, q, mid, &lm);
        write_rotation(model, q, tip, &lt);
        fk_subtree_trusted(model, q, ws, upper);
        self.limbs[i].reached = reached;
    }
}
