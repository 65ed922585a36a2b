//! The whole-body stage: an optional damped-least-squares pass over every goal at once, turning
//! the joints from the hips out (the hips move only by the pull), with the pose prior as an extra
//! task when one is given.

use super::super::Rig;
use super::super::RigError;
use super::Warm;
use crate::kinematics::{Workspace, fk_trusted};
use crate::limit::local_rotation;
use crate::math::{Quat, Real};
use crate::model::BaseHold;
use crate::model::{FrameId, JointId};
use crate::solver::{Differential, Problem, SolveOptions, Solver, StepRule};
use crate::task::goal::{Goal, Target};

#[derive(Copy, Clone, Debug, PartialEq)]
pub(in crate::rig) enum Slot {
    Limb(usize),
    Chest,
    Head,
    Pin(usize),
}

pub(in crate::rig) struct WholeBody {
    pub(in crate::rig) solver: Differential,
    pub(in crate::rig) problem: Problem,
    pub(in crate::rig) slots: Vec<Slot>,
    pub(in crate::rig) joints: Vec<JointId>,
    pub(in crate::rig) before: Vec<Quat>,
    pub(in crate::rig) warm: Warm,
    pub(in crate::rig) use_prior: bool,
    pub(in crate::rig) length: Real,
}

impl std::fmt::Debug for WholeBody {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("WholeBody")
            .field("slots", &self.slots)
            .field("joints", &self.joints.len())
            .finish()
    }
}

impl Rig {
    pub(in crate::rig) fn build_whole_body(
        &self,
        lambda: Real,
        iterations: usize,
        prior: bool,
    ) -> Result<WholeBody, RigError> {
        let model = &self.model;
        // The hips move only by the pull stage: the whole-body pass turns the joints from the
        // hips out, so the body's core does not swing to serve a goal the limbs can reach.
        let base = model.joint_frame_at(self.hips);
        let mut ws = Workspace::new(model);
        fk_trusted(model, &model.neutral(), &mut ws);
        let mut goals = Vec::new();
        let mut slots = Vec::new();
        let pose_goal = |f: FrameId| Goal::new(f, Target::Pose(ws.frame_pose_at(model, f)));
        for (i, l) in self.limbs.iter().enumerate() {
            goals.push(pose_goal(l.effector));
            slots.push(Slot::Limb(i));
        }
        if let Some(s) = &self.spine {
            goals.push(pose_goal(model.joint_frame_at(s.chest)));
            slots.push(Slot::Chest);
        }
        if let Some(la) = &self.look_at {
            let f = model.joint_frame_at(la.head);
            goals.push(Goal::new(
                f,
                Target::Aim {
                    axis: la.head_forward,
                    point: ws.frame_position_at(model, f)
                        + ws.joint_pose_at(la.head).rotation * la.head_forward,
                },
            ));
            slots.push(Slot::Head);
        }
        for (k, (f, _)) in self.pins.iter().enumerate() {
            goals.push(pose_goal(*f));
            slots.push(Slot::Pin(k));
        }
        // With a prior the pass is not done when the goals are met (they usually are, by the
        // analytic stages): it runs until the prior's pull stalls.
        let tolerance = if prior { 1e-300 } else { 1e-5 };
        let options = SolveOptions {
            position_tolerance: tolerance * self.scale,
            orientation_tolerance: tolerance,
            max_iterations: iterations,
            stall_window: 3,
            stall_ratio: 1e-4,
            ..SolveOptions::default()
        };
        // The hips' frame is held whole (their rotation is the pull stage's).
        let mut problem = Problem::with_base_hold(model, base, goals, options, BaseHold::Pose)?;
        // The engine keeps the anatomical cones in every step.
        self.limits.add_to(model, &mut problem.limits, None)?;
        let mut joints: Vec<JointId> = Vec::new();
        for c in problem.chains() {
            for cj in &c.joints {
                if !joints.contains(&cj.joint) {
                    joints.push(cj.joint);
                }
            }
        }
        joints.sort();
        let mut solver = Differential::new(StepRule::Dls { lambda });
        solver.max_step = 0.2;
        Ok(WholeBody {
            solver,
            problem,
            slots,
            before: vec![Quat::identity(); joints.len()],
            warm: Warm::new(joints.len()),
            joints,
            use_prior: prior,
            length: self.scale,
        })
    }

    pub(in crate::rig) fn rebuild_whole_body(&mut self) -> Result<(), RigError> {
        if let Some(wb) = &self.whole_body {
            let lambda = match wb.solver.rule {
                StepRule::Dls { lambda } => lambda,
                _ => 0.05,
            };
            let it = wb.problem.options.max_iterations;
            let prior = wb.use_prior;
            self.whole_body = Some(self.build_whole_body(lambda, it, prior)?);
        }
        Ok(())
    }

    pub(in crate::rig) fn whole_body_stage(
        &mut self,
        ws: &mut Workspace,
        q: &mut [Real],
    ) -> Result<(), RigError> {
        let model = &self.model;
        let Some(wb) = self.whole_body.as_mut() else {
            return Ok(());
        };
        // With a prior the pass runs on every frame (switching it on and off with the goals would
        // make the pose jump); without one, only when some goal is active.
        let any = (wb.use_prior && self.prior.is_some())
            || self.limbs.iter().any(|l| l.goal.active())
            || self.spine.as_ref().is_some_and(|s| s.goal.active())
            || self.pins.iter().any(|p| p.1.active());
        if !any {
            wb.warm.valid = false;
            return Ok(());
        }
        for (i, slot) in wb.slots.iter().enumerate() {
            let (frame, goal) = match *slot {
                Slot::Limb(k) => (self.limbs[k].effector, self.limbs[k].goal),
                Slot::Chest => {
                    let s = self.spine.as_ref().expect("a chest slot has a spine");
                    (model.joint_frame_at(s.chest), s.goal)
                }
                Slot::Pin(k) => self.pins[k],
                Slot::Head => {
                    let la = self.look_at.as_ref().expect("a head slot has a look-at");
                    match la.target.filter(|_| la.weight > 0.0) {
                        Some(t) => {
                            wb.problem.set_target(
                                i,
                                Target::Aim {
                                    axis: la.head_forward,
                                    point: t,
                                },
                            )?;
                            wb.problem.set_weights(i, 0.0, la.weight)?;
                        }
                        None => {
                            // No look-at: aim where the head already looks (no error, no
                            // weight).
                            let x = ws.joint_pose_at(la.head);
                            wb.problem.set_target(
                                i,
                                Target::Aim {
                                    axis: la.head_forward,
                                    point: x.translation.vector + x.rotation * la.head_forward,
                                },
                            )?;
                            wb.problem.set_weights(i, 0.0, 0.0)?;
                        }
                    }
                    continue;
                }
            };
            let x = ws.frame_pose_at(model, frame);
            let j = model.frame_joint_at(frame);
            let jr = j
                .map(|j| ws.joint_pose_at(j).rotation)
                .unwrap_or_else(Quat::identity);
            let p = goal
                .position
                .filter(|_| goal.has_position())
                .unwrap_or(x.translation.vector);
            // The goal's rotation is of the joint; the frame carries its own fixed offset.
            let r = match goal.rotation.filter(|_| goal.has_rotation()) {
                Some(r) => r * (jr.inverse() * x.rotation),
                None => x.rotation,
            };
            wb.problem
                .set_target(i, Target::Pose(crate::math::Iso3::from_parts(p.into(), r)))?;
            wb.problem.set_weights(
                i,
                if goal.has_position() {
                    goal.position_weight / wb.length
                } else {
                    0.0
                },
                if goal.has_rotation() {
                    goal.rotation_weight
                } else {
                    0.0
                },
            )?;
        }
        for (k, &j) in wb.joints.iter().enumerate() {
            wb.before[k] = local_rotation(model.joint_at(j), q);
        }
        wb.warm.apply(
            model,
            q,
            &wb.joints,
            &wb.before,
            self.warm_start,
            &self.limits,
        );
        let prior = if wb.use_prior {
            self.prior.take()
        } else {
            None
        };
        if let Some(p) = prior {
            wb.solver.tasks.push(p);
        }
        // The solver moves the problem's degrees of freedom only (every joint outside the chains
        // keeps its value bit for bit), within their anatomical cones.
        let result = wb.solver.solve(model, &wb.problem, ws, q);
        self.last_whole_body_iterations = result.as_ref().map_or(0, |r| r.iterations);
        if wb.use_prior
            && let Some(p) = wb.solver.tasks.pop()
        {
            self.prior = Some(p);
        }
        result?;
        fk_trusted(model, q, ws);
        wb.warm.record(model, q, &wb.joints, &wb.before);
        Ok(())
    }
}
