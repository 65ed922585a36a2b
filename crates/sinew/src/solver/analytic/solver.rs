//! The [`TwoBone`] solver on the common [`Solver`] interface.

use super::limb::{aim_upper, ball_bend, hinge_bend_angles};
use super::soften_distance;
use crate::kinematics::{Workspace, fk_subtree_trusted, fk_trusted};
use crate::limit::{set_ball_rotation, set_coordinate};
use crate::math::{Quat, Real, Vec3, is_finite3};
use crate::model::{ChainJoint, Direction, JointId, JointKind, Model};
use crate::solver::{
    BestTracker, Problem, SolveError, SolveReport, Solver, Status, Unsupported, finish,
};
use crate::task::goal::Target;
use nalgebra as na;
use std::time::Instant;

/// Two-bone IK on the common [`Solver`] interface, for one goal whose chain has exactly two moving
/// joints that move the effector: an upper ball joint (spherical) and a middle joint (spherical, or
/// revolute: a knee bending only about its axis). A third chain joint at the effector's own
/// origin (a wrist or ankle) is allowed: it takes the goal's orientation, when the goal has one.
/// Joint limits are respected (clamped); when clamping costs accuracy, a few refining passes
/// follow and the status says what fits (`Stalled` when limits stop it). The analytic solve is
/// iteration 1. A target farther than `l1 + l2` or nearer than `|l1 − l2|` gives
/// [`Status::Unreachable`] with the limb stretched (folded) toward it.
#[derive(Clone, Debug)]
pub struct TwoBone {
    /// World direction the middle joint should bend toward (see [`TwoBoneInput::pole`]); `None`
    /// keeps the current bend plane. Default `None`.
    pub pole: Option<Vec3>,
    /// Softening ratio in [0, 1] (see [`TwoBoneInput::soften`]); 1, the default, is off.
    pub soften: Real,
    best: BestTracker,
}

impl Default for TwoBone {
    fn default() -> Self {
        Self::new()
    }
}

impl TwoBone {
    /// A two-bone solver keeping the current bend plane, without softening.
    pub fn new() -> Self {
        TwoBone {
            pole: None,
            soften: 1.0,
            best: BestTracker::default(),
        }
    }
    /// The same with a pole direction (world).
    pub fn with_pole(pole: Vec3) -> Self {
        TwoBone {
            pole: Some(pole),
            ..Self::new()
        }
    }
}

struct Limb {
    upper: JointId,
    mid: JointId,
    tip: Option<JointId>,
}

fn classify(model: &Model, problem: &Problem, ws: &Workspace) -> Result<Limb, SolveError> {
    if problem.goals().len() != 1 {
        return Err(Unsupported::TwoBoneGoalCount {
            goals: problem.goals().len(),
        }
        .into());
    }
    let goal = &problem.goals()[0];
    let chain = &problem.chains()[0];
    let joints: &[ChainJoint] = &chain.joints;
    let e = ws.frame_position_at(model, goal.frame);
    // A last joint at the effector's own origin turns the end only; it is the tip joint.
    let tip = joints.last().filter(|cj| {
        let p = ws.joint_pose_at(cj.joint).translation.vector;
        joints.len() == 3 && (p - e).norm() <= 1e-12 * (1.0 + e.norm())
    });
    let bones = joints.len() - usize::from(tip.is_some());
    if bones != 2 {
        return Err(Unsupported::TwoBoneChainLength { bones }.into());
    }
    if joints.iter().any(|cj| cj.dir == Direction::Up) {
        return Err(Unsupported::TwoBoneChainRunsUp.into());
    }
    let (upper, mid) = (joints[0].joint, joints[1].joint);
    if model.joint_at(upper).kind != JointKind::Spherical {
        return Err(Unsupported::TwoBoneUpperJoint {
            joint: model.joint_at(upper).name.clone(),
            kind: model.joint_at(upper).kind.name(),
        }
        .into());
    }
    match model.joint_at(mid).kind {
        JointKind::Spherical | JointKind::Revolute { .. } => {}
        ref k => {
            return Err(Unsupported::TwoBoneMiddleJoint {
                joint: model.joint_at(mid).name.clone(),
                kind: k.name(),
            }
            .into());
        }
    }
    if let Target::Aim { .. } = goal.target {
        return Err(Unsupported::TwoBoneAimGoal.into());
    }
    Ok(Limb {
        upper,
        mid,
        tip: tip.map(|cj| cj.joint),
    })
}

impl TwoBone {
    /// One analytic solve of the limb within limits; returns true when a limit changed the result.
    fn analytic(
        &self,
        model: &Model,
        problem: &Problem,
        ws: &mut Workspace,
        q: &mut [Real],
        limb: &Limb,
    ) -> bool {
        let goal = &problem.goals()[0];
        let mut clamped = false;
        if let Some(t) = goal.target.position() {
            let a = ws.joint_pose_at(limb.upper).translation.vector;
            let b = ws.joint_pose_at(limb.mid).translation.vector;
            let c = ws.frame_position_at(model, goal.frame);
            let (l1, l2) = ((b - a).norm(), (c - b).norm());
            let d_raw = (t - a).norm();
            let d = soften_distance(d_raw, l1 + l2, self.soften);
            let t_soft = if d_raw > 0.0 {
                a + (t - a) * (d / d_raw)
            } else {
                t
            };
            let pole = match self.pole {
                Some(p) => p,
                None => {
                    let ac = c - a;
                    let n2 = ac.norm_squared();
                    if n2 > 0.0 {
                        (b - a) - ac * ((b - a).dot(&ac) / n2)
                    } else {
                        Vec3::zeros()
                    }
                }
            };
            let mid = model.joint_at(limb.mid);
            let w_mid = ws.joint_pose_at(limb.mid).rotation;
            match &mid.kind {
                JointKind::Revolute { axis } => {
                    let k = w_mid * axis.into_inner();
                    let th = hinge_bend_angles(&a, &b, &c, &k, d);
                    let q0 = q[mid.q_index];
                    // Each candidate within limits; keep the one whose distance fits best, then the
                    // smaller turn.
                    let tol = 1e-12 * (l1 + l2);
                    let mut best: Option<(Real, Real, Real, Real)> = None;
                    for dth in th {
                        let v = set_coordinate(mid, q, q0 + dth);
                        let turn = crate::math::wrap_angle(v - q0);
                        let cn =
                            b + Quat::from_axis_angle(&na::Unit::new_unchecked(k), turn) * (c - b);
                        let err = ((cn - a).norm() - d).abs();
                        let better = match best {
                            None => true,
                            Some((e, t_abs, _, _)) => {
                                err < e - tol || (err <= e + tol && turn.abs() < t_abs)
                            }
                        };
                        if better {
                            best =
                                Some((err, turn.abs(), v, crate::math::wrap_angle(v - q0 - dth)));
                        }
                    }
                    let (_, _, v, lost) = best.expect("two candidates");
                    q[mid.q_index] = v;
                    clamped |= lost.abs() > 1e-12;
                }
                _ => {
                    let bend = ball_bend(&a, &b, &c, d, &t_soft, &pole);
                    let p = ws.placement_rotation_at(model, limb.mid);
                    let wanted = p.inverse() * bend * w_mid;
                    let got = set_ball_rotation(mid, q, &wanted);
                    clamped |= crate::math::angle_of(&(got * wanted.inverse())) > 1e-12;
                }
            }
            fk_subtree_trusted(model, q, ws, limb.mid);
            let c1 = ws.frame_position_at(model, goal.frame);
            let r = aim_upper(&a, &b, &c1, &t_soft, &pole);
            let upper = model.joint_at(limb.upper);
            let p = ws.placement_rotation_at(model, limb.upper);
            let wanted = p.inverse() * r * ws.joint_pose_at(limb.upper).rotation;
            let got = set_ball_rotation(upper, q, &wanted);
            clamped |= crate::math::angle_of(&(got * wanted.inverse())) > 1e-12;
            fk_subtree_trusted(model, q, ws, limb.upper);
        }
        if let (Some(tip), Some(r_t)) = (limb.tip, goal.target.orientation()) {
            clamped |= set_end_orientation(model, ws, q, tip, goal.frame, &r_t);
        }
        clamped
    }
}

/// Sets the local rotation of the ball joint `tip` so that frame `frame` (rigid on it) has world
/// rotation `r_t`, within limits; updates its sub-tree. Returns true when the limit changed it.
pub(crate) fn set_end_orientation(
    model: &Model,
    ws: &mut Workspace,
    q: &mut [Real],
    tip: JointId,
    frame: crate::model::FrameId,
    r_t: &Quat,
) -> bool {
    let joint = model.joint_at(tip);
    if !matches!(joint.kind, JointKind::Spherical | JointKind::Free) {
        return false;
    }
    let w = ws.joint_pose_at(tip).rotation;
    let f = w.inverse() * ws.frame_pose_at(model, frame).rotation;
    let p = ws.placement_rotation_at(model, tip);
    let wanted = p.inverse() * r_t * f.inverse();
    let got = set_ball_rotation(joint, q, &wanted);
    fk_subtree_trusted(model, q, ws, tip);
    crate::math::angle_of(&(got * wanted.inverse())) > 1e-12
}

impl Solver for TwoBone {
    fn solve(
        &mut self,
        model: &Model,
        problem: &Problem,
        ws: &mut Workspace,
        q: &mut [Real],
    ) -> Result<SolveReport, SolveError> {
        let start = Instant::now();
        problem.validate_for("two-bone", model, ws, q)?;
        if !(0.0..=1.0).contains(&self.soften) {
            return Err(SolveError::BadOption {
                name: "soften",
                what: format!("must be in [0, 1], got {}", self.soften),
            });
        }
        if let Some(p) = self.pole
            && !is_finite3(&p)
        {
            return Err(SolveError::BadOption {
                name: "pole",
                what: "has a NaN or infinite number".into(),
            });
        }
        model.clamp_to_limits_dofs(q, problem.dofs());
        fk_trusted(model, q, ws);
        let limb = classify(model, problem, ws)?;
        let opts = &problem.options;
        let goal = problem.goals()[0].clone();
        let (_, _, cost0) = problem.start_errors_at(model, ws)?;
        self.best.reset(q, cost0);
        self.best.reserve_window(opts.stall_window);
        let clamped = self.analytic(model, problem, ws, q, &limb);
        let (pe, oe, cost) = problem.errors_at(model, ws);
        self.best.offer(q, cost);
        let mut iterations = 1;
        let mut stop = Status::Stalled;
        if clamped && !problem.converged(pe, oe) {
            // Limits cost accuracy: refine the clamped limb with joint-by-joint steps.
            let chain = &problem.chains()[0];
            let anchor_pose = ws.frame_pose_at(model, chain.base);
            let mut ctx = crate::solver::ccd::StepContext::new(Some(chain), anchor_pose, None, 1.0);
            let goals = std::slice::from_ref(&goal);
            while iterations < opts.max_iterations {
                iterations += 1;
                ctx.begin(model, ws, goals);
                for cj in chain.joints.iter().rev() {
                    ctx.step(model, ws, q, cj, goals, &[0]);
                }
                ctx.end(model, ws, q);
                let (p, o, cost) = problem.errors_at(model, ws);
                self.best.offer(q, cost);
                if problem.converged(p, o) {
                    break;
                }
                if self.best.stalled(opts.stall_window, opts.stall_ratio) {
                    stop = Status::Stalled;
                    break;
                }
                if opts.time_budget.is_some_and(|b| start.elapsed() >= b) {
                    stop = Status::TimedOut;
                    break;
                }
                stop = Status::MaxIterations;
            }
        }
        Ok(finish(
            model, problem, ws, q, &self.best, stop, iterations, start,
        ))
    }
}
