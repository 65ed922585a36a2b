//! The pull stage: goals with a `pull` that their limb cannot reach drag the hips toward them
//! (floating root only; see [`PullAxes`]).

use super::super::{PullAxes, Rig, RootMode};
use super::limb::Limb;
use crate::kinematics::{Workspace, fk_subtree_trusted};
use crate::math::{Real, Vec3};
use crate::model::JointKind;
use crate::solver::analytic::{HingeGeometry, flexed_distance};

impl Rig {
    /// The root–tip distance a pulling limb may extend to before the hips move [model units]: the
    /// distance at the input flexion clamped to `[pull_min_flex, pull_keep_flex]`, but not more
    /// than `pull_max_extension` below the input flexion (and within the flexion range).
    pub(in crate::rig) fn limb_reach(&self, l: &Limb, ws: &Workspace) -> Real {
        let a = ws.joint_pose_at(l.upper).translation.vector;
        let b = ws.joint_pose_at(l.mid).translation.vector;
        let c = ws.joint_pose_at(l.tip).translation.vector;
        let (l1, l2) = ((b - a).norm(), (c - b).norm());
        let keep = self.desc.pull_keep_flex.to_radians();
        let ext = self.desc.pull_max_extension.to_radians();
        let (u, w) = ((b - a).normalize(), (c - b).normalize());
        let (phi, lo, l2p, l2o) = match l.hinge {
            Some((k, lo, _)) => {
                let kw = ws.placement_rotation_at(&self.model, l.mid) * k;
                let g = HingeGeometry::new(&u, &w, &kw);
                (g.theta, lo, l2 * g.cs, l2 * g.s)
            }
            None => (u.dot(&w).clamp(-1.0, 1.0).acos(), 0.0, l2, 0.0),
        };
        let min_flex = self.desc.pull_min_flex.to_radians();
        let phi = phi.clamp(min_flex.min(keep), keep).max(phi - ext).max(lo);
        flexed_distance(l1, l2p, l2o, phi)
    }

    /// The pull stage: moves the hips toward unreachable pulling goals. Returns the offset.
    pub(in crate::rig) fn pull(&mut self, ws: &mut Workspace, q: &mut [Real]) -> Vec3 {
        let mut delta = Vec3::zeros();
        if self.desc.root == RootMode::Fixed
            || !self
                .limbs
                .iter()
                .any(|l| l.goal.pull > 0.0 && l.goal.has_position())
        {
            return delta;
        }
        let vertical = self.desc.pull_axes == PullAxes::Vertical;
        for _ in 0..12 {
            let mut sum = Vec3::zeros();
            let mut weight = 0.0;
            for l in &self.limbs {
                let g = &l.goal;
                let Some(t) = g
                    .position
                    .filter(|_| g.pull > 0.0 && g.position_weight > 0.0)
                else {
                    continue;
                };
                let x = ws.joint_pose_at(l.tip);
                let predicted = match g.rotation {
                    Some(r) if g.rotation_weight >= 1.0 => r,
                    _ => x.rotation,
                };
                let t_tip = self.tip_target(l, ws, &t, &predicted);
                let c = x.translation.vector;
                let t_eff = c + (t_tip - c) * g.position_weight;
                let a = ws.joint_pose_at(l.upper).translation.vector + delta;
                let reach = self.limb_reach(l, ws) * (1.0 - 1e-6);
                let e = t_eff - a;
                let dist = e.norm();
                weight += g.pull;
                if dist > reach {
                    sum += e * (g.pull * (dist - reach) / dist);
                }
            }
            if vertical {
                sum = self.up * self.up.dot(&sum);
            }
            let step = sum / weight.max(1.0);
            delta += step;
            if step.norm() <= 1e-12 * self.scale {
                break;
            }
        }
        if delta.norm() > 0.0 {
            let joint = self.model.joint_at(self.hips);
            if let JointKind::Free = joint.kind {
                let p = ws.placement_rotation_at(&self.model, self.hips);
                let local = p.inverse() * delta;
                let i = joint.q_index;
                for k in 0..3 {
                    q[i + k] += local[k];
                }
                fk_subtree_trusted(&self.model, q, ws, self.hips);
            }
        }
        delta
    }
}
