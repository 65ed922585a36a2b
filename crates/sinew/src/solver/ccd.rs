//! Cyclic coordinate descent (CCD).
//!
//! One iteration visits each goal in turn and, along that goal's chain from the joint nearest the
//! effector toward the base, turns each joint so as to bring the effector to its target:
//!
//! - a **revolute** joint turns about its own axis only, by the angle that best aligns the
//!   pivot→effector vector with the pivot→target vector projected on the plane normal to the axis;
//! - a **ball** joint (spherical, or the rotation of a free joint) takes the smallest rotation
//!   turning pivot→effector onto pivot→target;
//! - a **prismatic** joint slides by the component of the remaining error along its axis;
//! - **orientation** (and aim) goals add the effector's axes as weighted vector pairs
//!   (orientation weight² / 2 per axis against position weight² for the pivot→effector pair, so
//!   the pairs measure the goal's cost), and the joint takes the rotation that best fits all pairs
//!   (Horn's method for a ball joint, the closed-form angle for a hinge).
//!
//! Joint limits are applied after every joint step (ranges clamped, swing and twist clamped), and
//! [`Ccd::max_step`] caps the rotation of one step. A chain that runs up through the hierarchy
//! (from a planted toe to a hand) turns its [`Direction::Up`] joints the other way round — for a
//! world rotation `R` of the effector side (the joint's parent side) about the pivot, the local
//! rotation becomes `P⁻¹ R⁻¹ W` — and re-anchors the root after each of them, so the base frame
//! stays where it was.

use super::analytic::{RotationFit, placement_rotation, scale_rotation};
use super::{BestTracker, Goal, Problem, SolveError, SolveReport, Solver, Status, Target};
use crate::kinematics::{Workspace, anchor_base, forward_kinematics, forward_kinematics_subtree};
use crate::limit::{set_ball_rotation, set_coordinate};
use crate::math::{Iso3, Real, Vec3, angle_of};
use crate::model::{Chain, ChainJoint, Direction, JointKind, Model};
use std::time::Instant;

/// The CCD solver. Reusable: after the first solve of a problem of a given size, solving
/// allocates nothing.
#[derive(Clone, Debug, Default)]
pub struct Ccd {
    /// Largest rotation of one joint in one step [rad] (`None`: no cap). A cap spreads the motion
    /// over the chain instead of letting the joints nearest the effector take it all.
    pub max_step: Option<Real>,
    best: BestTracker,
}

impl Ccd {
    /// A CCD solver without a step cap.
    pub fn new() -> Self {
        Self::default()
    }
    /// A CCD solver turning each joint by at most `max_step` [rad] per step.
    pub fn with_max_step(max_step: Real) -> Self {
        Ccd {
            max_step: Some(max_step),
            ..Self::default()
        }
    }
}

/// One CCD joint step, shared with the other solvers that refine with it.
pub(crate) struct StepContext<'a> {
    chain: &'a Chain,
    world_from_base: Iso3,
    max_step: Option<Real>,
}

impl<'a> StepContext<'a> {
    pub(crate) fn new(chain: &'a Chain, world_from_base: Iso3, max_step: Option<Real>) -> Self {
        StepContext {
            chain,
            world_from_base,
            max_step,
        }
    }

    /// Uses `chain` (same base and anchor) for the following steps.
    pub(crate) fn set_chain(&mut self, chain: &'a Chain) {
        self.chain = chain;
    }

    /// Turns (or slides) one chain joint toward `goal`, within limits; keeps `ws` current and the
    /// base where it was.
    pub(crate) fn step(
        &self,
        model: &Model,
        ws: &mut Workspace,
        q: &mut [Real],
        cj: &ChainJoint,
        goal: &Goal,
    ) {
        let joint = model.joint(cj.joint);
        let x = ws.world_from_joint[cj.joint.0];
        let o = x.translation.vector;
        let xe = ws.frame_pose(model, goal.frame);
        let e = xe.translation.vector;
        let up = cj.dir == Direction::Up;
        let mut fit = RotationFit::new();
        let wp = goal.position_weight * goal.position_weight;
        let wo = goal.orientation_weight * goal.orientation_weight;
        if let Some(t) = goal.target.position() {
            fit.add(&(e - o), &(t - o), wp);
        }
        if let Some(rt) = goal.target.orientation() {
            for k in 0..3 {
                let axis = Vec3::ith(k, 1.0);
                fit.add(&(xe.rotation * axis), &(rt * axis), 0.5 * wo);
            }
        }
        if let Target::Aim { axis, point } = goal.target {
            let d = point - e;
            if d.norm() > 0.0 {
                fit.add(&(xe.rotation * axis.normalize()), &d.normalize(), wo);
            }
        }
        if fit.is_empty() {
            return;
        }
        match &joint.kind {
            JointKind::Fixed => return,
            JointKind::Revolute { axis } => {
                let a = x.rotation * axis.into_inner();
                let mut phi = fit.hinge_angle(&a);
                if let Some(cap) = self.max_step {
                    phi = phi.clamp(-cap, cap);
                }
                let s = if up { -1.0 } else { 1.0 };
                set_coordinate(joint, q, q[joint.q_index] + s * phi);
            }
            JointKind::Prismatic { axis } => {
                let Some(t) = goal.target.position() else {
                    return;
                };
                let a = x.rotation * axis.into_inner();
                let d = a.dot(&(t - e));
                let s = if up { -1.0 } else { 1.0 };
                set_coordinate(joint, q, q[joint.q_index] + s * d);
            }
            JointKind::Spherical | JointKind::Free => {
                let mut r = fit.rotation();
                if let Some(cap) = self.max_step {
                    let angle = angle_of(&r);
                    if angle > cap {
                        r = scale_rotation(&r, cap / angle);
                    }
                }
                let p = placement_rotation(model, ws, cj.joint);
                let wanted = if up {
                    p.inverse() * r.inverse() * x.rotation
                } else {
                    p.inverse() * r * x.rotation
                };
                set_ball_rotation(joint, q, &wanted);
            }
        }
        self.update(model, ws, q, cj);
    }

    /// Brings `ws` up to date after joint `cj` changed in `q` (re-anchoring for `Up` joints).
    pub(crate) fn update(
        &self,
        model: &Model,
        ws: &mut Workspace,
        q: &mut [Real],
        cj: &ChainJoint,
    ) {
        match (cj.dir, self.chain.anchor) {
            (Direction::Up, Some(a)) => {
                forward_kinematics_subtree(model, q, ws, a);
                anchor_base(model, q, ws, self.chain, &self.world_from_base);
            }
            _ => forward_kinematics_subtree(model, q, ws, cj.joint),
        }
    }
}

/// Clamps `q` to the limits, and keeps the base frame at `world_from_base` when some chain runs up
/// through the hierarchy. Leaves `ws` current.
pub(crate) fn start_within_limits(
    model: &Model,
    problem: &Problem,
    ws: &mut Workspace,
    q: &mut [Real],
    world_from_base: &Iso3,
) {
    model.clamp_to_limits(q);
    forward_kinematics(model, q, ws);
    if let Some(c) = problem.chains().iter().find(|c| c.anchor.is_some()) {
        anchor_base(model, q, ws, c, world_from_base);
    }
}

impl Solver for Ccd {
    fn solve(
        &mut self,
        model: &Model,
        problem: &Problem,
        ws: &mut Workspace,
        q: &mut [Real],
    ) -> Result<SolveReport, SolveError> {
        let start = Instant::now();
        problem.validate(model, q)?;
        if let Some(cap) = self.max_step
            && !(cap.is_finite() && cap > 0.0)
        {
            return Err(SolveError::BadOption {
                name: "max_step",
                what: format!("must be a positive angle [rad], got {cap}"),
            });
        }
        let opts = &problem.options;
        forward_kinematics(model, q, ws);
        let world_from_base = ws.frame_pose(model, problem.base());
        start_within_limits(model, problem, ws, q, &world_from_base);
        let unreachable = problem.any_unreachable(model, ws);
        let (mut pe, mut oe, cost) = problem.errors(model, ws);
        self.best.reset(q, cost);
        let mut iterations = 0;
        let mut stop = Status::MaxIterations;
        if !problem.converged(pe, oe) {
            let chains = problem.chains();
            let mut ctx = StepContext::new(&chains[0], world_from_base, self.max_step);
            while iterations < opts.max_iterations {
                iterations += 1;
                for (goal, chain) in problem.goals().iter().zip(chains) {
                    ctx.set_chain(chain);
                    for cj in chain.joints.iter().rev() {
                        ctx.step(model, ws, q, cj, goal);
                    }
                }
                let (p, o, cost) = problem.errors(model, ws);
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
            }
        }
        q.copy_from_slice(&self.best.q);
        forward_kinematics(model, q, ws);
        (pe, oe, _) = problem.errors(model, ws);
        let status = if problem.converged(pe, oe) {
            Status::Converged
        } else if unreachable {
            Status::Unreachable
        } else {
            stop
        };
        Ok(SolveReport {
            status,
            iterations,
            position_error: pe,
            orientation_error: oe,
            time: start.elapsed(),
        })
    }
}
