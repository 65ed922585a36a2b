//! The limb stage: a two-bone leg or arm with a pole (an explicit point or direction, or
//! automatic from the input pose) and the anatomical hinge (the knee and elbow bend one way only,
//! within their flexion range).

use super::super::limits::{JointAnatomy, project_cone_soft};
use super::super::{EffectorGoal, PoleDesc, Rig, RigError, humanoid::Role};
use super::{blend_rotation, require_ball, write_rotation};
use crate::kinematics::{Workspace, forward_kinematics_subtree};
use crate::math::{Quat, Real, Vec3, angle_of};
use crate::model::{FrameId, JointId};
use crate::solver::analytic::{
    any_perpendicular, rotation_between, scale_rotation, soften_distance,
};
use nalgebra as na;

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

/// Geometry of one two-bone solve (world): corrections to pre-multiply on the upper joint's world
/// rotation and on the middle joint's (in the input pose's frame).
struct LimbSolution {
    r_upper: Quat,
    r_mid: Quat,
    reached: bool,
}

/// Smallest and largest root–tip distance of a limb with flexion in `[lo, hi]`: upper bone `l1`,
/// the lower bone's in-plane length `l2p` (turning with the flexion) and its fixed off-plane
/// length `l2o`.
fn flex_distance_range(l1: Real, l2p: Real, lo: Real, hi: Real, l2o: Real) -> (Real, Real) {
    let d = |phi: Real| {
        (l1 * l1 + l2p * l2p + l2o * l2o + 2.0 * l1 * l2p * phi.cos())
            .max(0.0)
            .sqrt()
    };
    let nearest_zero = 0.0f64.clamp(lo, hi);
    let far = if lo.abs() > hi.abs() { lo } else { hi };
    (
        d(far.clamp(-std::f64::consts::PI, std::f64::consts::PI)),
        d(nearest_zero),
    )
}

/// A limb's lower bone against its hinge: the flexion axis made normal to the upper bone (`kp`),
/// the in-plane flexion direction `e1 = kp × u`, the lower bone's off-plane sine `s` and in-plane
/// cosine `cs`, and its in-plane flexion angle `theta` [rad].
pub(in crate::rig) struct HingeGeometry {
    pub(in crate::rig) kp: Vec3,
    pub(in crate::rig) e1: Vec3,
    pub(in crate::rig) s: Real,
    pub(in crate::rig) cs: Real,
    pub(in crate::rig) theta: Real,
}

impl HingeGeometry {
    pub(in crate::rig) fn new(uh: &Vec3, wh: &Vec3, k: &Vec3) -> Self {
        let kp = k - uh * uh.dot(k);
        let kp = if kp.norm() > 1e-9 {
            kp.normalize()
        } else {
            any_perpendicular(uh)
        };
        let e1 = kp.cross(uh);
        let s = wh.dot(&kp).clamp(-1.0, 1.0);
        HingeGeometry {
            kp,
            e1,
            s,
            cs: (1.0 - s * s).max(0.0).sqrt(),
            theta: wh.dot(&e1).atan2(wh.dot(uh)),
        }
    }
    /// The lower bone's direction at in-plane flexion `theta`, its off-plane part kept.
    pub(in crate::rig) fn lower(&self, uh: &Vec3, theta: Real) -> Vec3 {
        (uh * theta.cos() + self.e1 * theta.sin()) * self.cs + self.kp * self.s
    }
}

/// What sets a limb's swivel about the root–target line.
#[derive(Clone, Copy, Debug)]
enum Swivel {
    /// The middle joint lies toward the world direction `dir` from the root; the swivel fades out
    /// when the direction's part off the root–target line is small against `scale` (its natural
    /// length).
    Pole { dir: Vec3, scale: Real },
    /// The hinge's flexion axis keeps its direction about the root–target line: the limb keeps
    /// bending the way the input pose bends it, and a limb already on its target is left as it
    /// is (so solving from the last solution changes nothing). Needs a hinge; without one the
    /// limb does not swivel.
    KeepHinge,
}

#[inline]
fn smoothstep(lo: Real, hi: Real, x: Real) -> Real {
    let t = ((x - lo) / (hi - lo)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// The two-bone solve. `a`, `b`, `c`: root, middle, tip pivots; `t`: tip target; `hinge`: world
/// flexion axis and range; `swivel`: what turns the limb about the root–target line.
fn solve_limb(
    a: &Vec3,
    b: &Vec3,
    c: &Vec3,
    t: &Vec3,
    hinge: Option<(Vec3, Real, Real)>,
    swivel: &Swivel,
    soften: Real,
) -> LimbSolution {
    let (u, w) = (b - a, c - b);
    let (l1, l2) = (u.norm(), w.norm());
    let total = l1 + l2;
    let none = LimbSolution {
        r_upper: Quat::identity(),
        r_mid: Quat::identity(),
        reached: false,
    };
    if total.is_nan() || total <= 0.0 || l1 <= 1e-9 * total || l2 <= 1e-9 * total {
        // A single bone: point it at the target.
        let r = rotation_between(&(c - a), &(t - a));
        let reached = ((t - a).norm() - (c - a).norm()).abs() <= 1e-9 * total.max(1e-300);
        return LimbSolution {
            r_upper: r,
            reached,
            ..none
        };
    }
    let (uh, wh) = (u / l1, w / l2);
    let m = uh.cross(&wh);
    let mn = m.norm();
    let at = t - a;
    let d_raw = at.norm();
    // The flexion with cosine `c`, on the anatomical (positive) side, within [lo, hi]. (Taking
    // the negative root when the input is bent backward would flip the bend from frame to frame
    // as the input crosses straight.)
    let pick = |c: Real, lo: Real, hi: Real| -> Real { c.clamp(-1.0, 1.0).acos().clamp(lo, hi) };
    let wh_new = match hinge {
        Some((k, lo, hi)) => {
            // The flexion is the lower bone's angle from the upper bone within the hinge plane
            // (normal to the flexion axis); the part of the lower bone off that plane (a knee's
            // slight sideways give in the capture) is kept as it is, so only the flexion changes
            // and a nearly straight limb does not wobble (unless the target needs the limb
            // straighter than that part allows, below).
            let mut g = HingeGeometry::new(&uh, &wh, &k);
            let (lo, hi) = (lo.min(g.theta), hi.max(g.theta));
            let (d_min, d_max) = flex_distance_range(l1, l2 * g.cs, lo, hi, l2 * g.s);
            // The limb's full reach has the lower bone in the hinge plane. A target beyond the
            // reach with the off-plane part kept, but within the full reach, takes just as much
            // of the off-plane part away as it needs (continuously in the distance, none at
            // `d_max`), at the flexion nearest to straight.
            let c_straight = 0.0f64.clamp(lo, hi).cos();
            let reach = if c_straight > 1e-9 {
                flex_distance_range(l1, l2, lo, hi, 0.0).1
            } else {
                d_max
            };
            let d = soften_distance(d_raw, reach, soften).clamp(d_min, reach);
            if d > d_max {
                let cs =
                    ((d * d - l1 * l1 - l2 * l2) / (2.0 * l1 * l2 * c_straight)).clamp(g.cs, 1.0);
                g.cs = cs;
                g.s = g.s.signum() * (1.0 - cs * cs).max(0.0).sqrt();
            }
            let c = (d * d - l1 * l1 - l2 * l2) / (2.0 * l1 * l2 * g.cs.max(1e-12));
            let theta = pick(c, lo, hi);
            g.lower(&uh, theta)
        }
        None => {
            let n = if mn > 1e-9 {
                m / mn
            } else {
                // A straight limb bends in the plane of the pole.
                let pole = match swivel {
                    Swivel::Pole { dir, .. } => *dir,
                    Swivel::KeepHinge => Vec3::zeros(),
                };
                let pp = pole - uh * uh.dot(&pole);
                if pp.norm() > 1e-12 {
                    pp.normalize().cross(&uh)
                } else {
                    any_perpendicular(&uh)
                }
            };
            let (d_min, d_max) = flex_distance_range(l1, l2, 0.0, std::f64::consts::PI, 0.0);
            let d = soften_distance(d_raw, d_max, soften).clamp(d_min, d_max);
            let c = (d * d - l1 * l1 - l2 * l2) / (2.0 * l1 * l2);
            let phi = pick(c, 0.0, std::f64::consts::PI);
            uh * phi.cos() + n.cross(&uh) * phi.sin()
        }
    };
    let r_mid = rotation_between(&wh, &wh_new);
    let c1 = b + wh_new * l2;
    let d_new = (c1 - a).norm();
    let t_reach = if d_raw > 1e-12 * total {
        a + at * (d_new / d_raw)
    } else {
        c1
    };
    let r1 = rotation_between(&(c1 - a), &(t_reach - a));
    // Swivel about the root–target line so that the middle joint lies toward the pole (or the
    // hinge axis keeps its direction). The swivel toward a pole is ill-defined when the limb is
    // nearly straight or the pole nearly on the line (the angle between two almost-zero
    // vectors), and then hardly moves the tip: it fades out there, leaving the smallest
    // rotation, so a nearly straight knee does not spin.
    let e = t_reach - a;
    let en = e.norm();
    let mut r_upper = r1;
    if en > 1e-12 * total {
        let e = e / en;
        // The angle from `from` to `to` about `e`, both taken off the line.
        let about_e = |from: &Vec3, to: &Vec3| {
            let (fp, tp) = (from - e * e.dot(from), to - e * e.dot(to));
            (e.dot(&fp.cross(&tp)).atan2(fp.dot(&tp)), fp, tp)
        };
        let phi = match (swivel, hinge) {
            (Swivel::Pole { dir, scale }, _) => {
                let (phi, mp, pp) = about_e(&(r1 * u), dir);
                phi * smoothstep(0.02, 0.1, mp.norm() / l1)
                    * smoothstep(0.02, 0.1, pp.norm() / scale.max(1e-300))
            }
            // The hinge axis turns with the upper joint; a unit vector normal to the upper bone
            // and (but for the lower bone's off-plane part) to the root–tip line, it lies well
            // off the line.
            (Swivel::KeepHinge, Some((k, _, _))) => {
                let (phi, kn, ko) = about_e(&(r1 * k), &k);
                phi * smoothstep(0.02, 0.1, kn.norm().min(ko.norm()))
            }
            (Swivel::KeepHinge, None) => 0.0,
        };
        if phi != 0.0 {
            r_upper = Quat::from_axis_angle(&na::Unit::new_unchecked(e), phi) * r1;
        }
    }
    LimbSolution {
        r_upper,
        r_mid,
        reached: (t_reach - t).norm() <= 1e-9 * total,
    }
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
        let chain_ok =
            u != m && m != t && model.is_ancestor_or_self(u, m) && model.is_ancestor_or_self(m, t);
        if !chain_ok {
            return Err(RigError::Contradiction(format!(
                "limb '{name}': '{upper}' ({}), '{mid}' ({}) and '{tip}' ({}) are not a chain down the joint tree",
                model.joint(u).name,
                model.joint(m).name,
                model.joint(t).name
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
            effector: model.joint_frame(t),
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
        if l.effector == self.model.joint_frame(l.tip) {
            return *t;
        }
        let x = ws.joint_pose(l.tip);
        let offset = ws.frame_position(&self.model, l.effector) - x.translation.vector;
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
            *ws.joint_pose(l.upper),
            *ws.joint_pose(l.mid),
            *ws.joint_pose(l.tip),
        );
        let (a, b, c) = (
            xu.translation.vector,
            xm.translation.vector,
            xt.translation.vector,
        );
        let (wu, wm, wt) = (xu.rotation, xm.rotation, xt.rotation);
        let (pu, pm, pt) = (
            ws.placement_rotation(model, l.upper),
            ws.placement_rotation(model, l.mid),
            ws.placement_rotation(model, l.tip),
        );
        let hinge = l.hinge.map(|(k, lo, hi)| (pm * k, lo, hi));
        let swivel = match l.pole {
            Pole::Point(p) => Swivel::Pole {
                dir: p - a,
                scale: (p - a).norm(),
            },
            Pole::Direction(d) => Swivel::Pole {
                dir: d,
                scale: d.norm(),
            },
            // With a hinge, the limb keeps bending the way it bends (measured on the hinge axis,
            // which a straight limb has too); without one, its middle joint keeps lying off the
            // root–tip line where it lies.
            Pole::Auto if hinge.is_some() => Swivel::KeepHinge,
            Pole::Auto => {
                let ac = c - a;
                let n2 = ac.norm_squared();
                let bend = if n2 > 0.0 {
                    (b - a) - ac * ((b - a).dot(&ac) / n2)
                } else {
                    Vec3::zeros()
                };
                Swivel::Pole {
                    dir: bend,
                    scale: (b - a).norm(),
                }
            }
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
            let offset_effector = l.effector != model.joint_frame(l.tip);
            // An effector off the tip joint whose rotation follows the limb is rigid on the lower
            // bone: solve the limb out to the effector point directly. With a rotation goal the
            // offset turns with the goal's blend: iterate to the fixed point.
            let rigid = offset_effector && wr == 0.0;
            let c_eff = if rigid {
                ws.frame_position(model, l.effector)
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
                let s = solve_limb(&a, &b, &c_eff, &t_tip, hinge, &swivel, l.soften);
                reached = s.reached;
                r_up = scale_rotation(&s.r_upper, wp);
                r_mid = scale_rotation(&s.r_mid, wp);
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
        forward_kinematics_subtree(model, q, ws, upper);
        self.limbs[i].reached = reached;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limb_solution_reaches_within_range() {
        let a = Vec3::zeros();
        let b = Vec3::new(0.0, -0.4, 0.02);
        let c = Vec3::new(0.0, -0.8, 0.0);
        let k = Vec3::x();
        for t in [
            Vec3::new(0.1, -0.6, 0.1),
            Vec3::new(0.0, -0.3, -0.2),
            Vec3::new(0.2, -0.5, 0.3),
        ] {
            let pole = Swivel::Pole {
                dir: Vec3::z(),
                scale: 1.0,
            };
            let s = solve_limb(&a, &b, &c, &t, Some((k, 0.0, 2.7)), &pole, 1.0);
            let b1 = s.r_upper * b;
            let c1 = b1 + s.r_upper * s.r_mid * (c - b);
            assert!(s.reached);
            assert!((c1 - t).norm() < 1e-9, "{t} -> {c1}");
            // Bent the right way: the knee lies forward (+z) of the hip–ankle line.
            let ac = c1 - a;
            let off = b1 - ac * (b1.dot(&ac) / ac.norm_squared());
            assert!(off.z > 0.0, "knee at {b1} for {t}");
        }
    }

    /// A bent limb whose lower bone leans off the hinge plane (normal x): hip at the origin,
    /// knee 0.4 below, ankle bent back and to the side.
    fn leaning_limb() -> (Vec3, Vec3, Vec3, Vec3) {
        let a = Vec3::zeros();
        let b = Vec3::new(0.0, -0.4, 0.0);
        let c = b + Vec3::new(0.03, -0.38, -0.1).normalize() * 0.4;
        (a, b, c, Vec3::x())
    }

    #[test]
    fn keeping_the_hinge_leaves_a_limb_on_its_target_as_it_is() {
        let (a, b, c, k) = leaning_limb();
        let s = solve_limb(&a, &b, &c, &c, Some((k, 0.0, 2.7)), &Swivel::KeepHinge, 1.0);
        assert!(s.reached);
        assert!(angle_of(&s.r_upper) < 1e-12, "{:?}", s.r_upper);
        assert!(angle_of(&s.r_mid) < 1e-12, "{:?}", s.r_mid);
        // Solved again and again from its own result toward targets it reached, the limb stays:
        // no swivel piles up.
        let t = Vec3::new(0.05, -0.7, -0.2);
        let s = solve_limb(&a, &b, &c, &t, Some((k, 0.0, 2.7)), &Swivel::KeepHinge, 1.0);
        let (b1, c1) = (s.r_upper * b, s.r_upper * b + s.r_upper * s.r_mid * (c - b));
        assert!(s.reached && (c1 - t).norm() < 1e-9);
        let k1 = s.r_upper * k;
        let again = solve_limb(
            &a,
            &b1,
            &c1,
            &t,
            Some((k1, 0.0, 2.7)),
            &Swivel::KeepHinge,
            1.0,
        );
        assert!(angle_of(&again.r_upper) < 1e-9 && angle_of(&again.r_mid) < 1e-9);
    }

    #[test]
    fn a_target_needing_a_straighter_limb_than_its_sideways_lean_allows_is_reached() {
        let (a, b, c, k) = leaning_limb();
        // Beyond the reach with the lean kept, within the reach of a straight limb.
        let lean = (c - b).normalize().x;
        let kept = (0.16 + 0.16 + 2.0 * 0.16 * (1.0 - lean * lean).sqrt()).sqrt();
        for d in [kept + 1e-4, 0.5 * (kept + 0.8), 0.8 - 1e-9] {
            let t = Vec3::new(0.0, -d, 0.0);
            let s = solve_limb(&a, &b, &c, &t, Some((k, 0.0, 2.7)), &Swivel::KeepHinge, 1.0);
            let c1 = s.r_upper * b + s.r_upper * s.r_mid * (c - b);
            assert!(s.reached, "{d}");
            assert!((c1 - t).norm() < 1e-9, "{d}: {c1}");
        }
        // Within the kept lean's reach the lean stays.
        let t = Vec3::new(0.0, -(kept - 0.05), 0.0);
        let s = solve_limb(&a, &b, &c, &t, Some((k, 0.0, 2.7)), &Swivel::KeepHinge, 1.0);
        let w = s.r_upper * s.r_mid * (c - b).normalize();
        assert!(((s.r_upper * k).dot(&w) - lean).abs() < 1e-9);
    }

    #[test]
    fn out_of_range_targets_stretch_toward_them() {
        let a = Vec3::zeros();
        let b = Vec3::new(0.0, -0.4, 0.02);
        let c = Vec3::new(0.0, -0.8, 0.0);
        let t = Vec3::new(0.0, -2.0, 0.0);
        let s = solve_limb(
            &a,
            &b,
            &c,
            &t,
            Some((Vec3::x(), 0.0, 2.7)),
            &Swivel::Pole {
                dir: Vec3::z(),
                scale: 1.0,
            },
            1.0,
        );
        assert!(!s.reached);
        let c1 = s.r_upper * b + s.r_upper * s.r_mid * (c - b);
        assert!((c1.normalize() - t.normalize()).norm() < 1e-9);
    }
}
