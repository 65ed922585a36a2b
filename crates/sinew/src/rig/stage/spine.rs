//! The spine stage: the chain from the `spine` role to the `chest` role (FABRIK, CCD or DLS), for
//! a chest goal.

use super::super::{EffectorGoal, Rig, RigError, SpineSolver, desc};
use super::{Warm, blend_rotation, require_ball};
use crate::humanoid::Role;
use crate::kinematics::{Workspace, fk_subtree_trusted, fk_trusted};
use crate::limit::local_rotation;
use crate::math::{Quat, Real};
use crate::model::BaseHold;
use crate::model::JointId;
use crate::solver::ccd::Ccd;
use crate::solver::fabrik::Fabrik;
use crate::solver::{Differential, Problem, SolveOptions, Solver, StepRule};
use crate::task::goal::{Goal, Target};

#[derive(Debug)]
pub(in crate::rig) enum SpineImpl {
    Dls(Box<Differential>),
    Ccd(Ccd),
    Fabrik(Fabrik),
}

#[derive(Debug)]
pub(in crate::rig) struct Spine {
    pub(in crate::rig) joints: Vec<JointId>,
    pub(in crate::rig) chest: JointId,
    pub(in crate::rig) solver: SpineImpl,
    pub(in crate::rig) problem: Problem,
    pub(in crate::rig) goal: EffectorGoal,
    pub(in crate::rig) length: Real,
    pub(in crate::rig) before: Vec<Quat>,
    pub(in crate::rig) warm: Warm,
    pub(in crate::rig) error: (Real, Real),
}

impl Rig {
    pub(in crate::rig) fn build_spine(
        &self,
        solver: SpineSolver,
        iterations: usize,
    ) -> Result<Spine, RigError> {
        let model = &self.model;
        let joints = self.map.spine_joints_at(model);
        let chest = self.map.require(Role::Chest)?;
        if joints.is_empty() {
            return Err(RigError::Contradiction(
                "the spine stage needs the chest to lie below the spine joint".into(),
            ));
        }
        for &j in &joints {
            require_ball(model, j, "spine stage")?;
        }
        if !(1..=desc::MAX_ITERATIONS).contains(&iterations) {
            return Err(RigError::File(format!(
                "spine: iterations must be from 1 to {}, got {iterations}",
                desc::MAX_ITERATIONS
            )));
        }
        let base = model.joint_frame_at(self.hips);
        let mut ws = Workspace::new(model);
        fk_trusted(model, &model.neutral(), &mut ws);
        let length = (ws.joint_pose_at(chest).translation.vector
            - ws.joint_pose_at(self.hips).translation.vector)
            .norm()
            .max(1e-6 * self.scale)
            .max(1e-12);
        let chest_pose = ws.joint_pose_at(chest);
        let mut goal = Goal::new(model.joint_frame_at(chest), Target::Pose(*chest_pose));
        goal.position_weight = 1.0 / length;
        let options = SolveOptions {
            position_tolerance: 1e-5 * length,
            orientation_tolerance: 1e-5,
            max_iterations: iterations,
            ..SolveOptions::default()
        };
        // The hips' frame is held whole: the spine turns from the joint above them.
        let mut problem =
            Problem::with_base_hold(model, base, vec![goal], options, BaseHold::Pose)?;
        self.limits
            .add_to(model, &mut problem.limits, Some(&joints))?;
        let solver = match solver {
            SpineSolver::Dls => {
                SpineImpl::Dls(Box::new(Differential::new(StepRule::Dls { lambda: 0.05 })))
            }
            SpineSolver::Ccd => SpineImpl::Ccd(Ccd::new()),
            SpineSolver::Fabrik => SpineImpl::Fabrik(Fabrik::new()),
        };
        Ok(Spine {
            before: vec![Quat::identity(); joints.len()],
            warm: Warm::new(joints.len()),
            joints,
            chest,
            solver,
            problem,
            goal: EffectorGoal::default(),
            length,
            error: (0.0, 0.0),
        })
    }

    pub(in crate::rig) fn spine_stage(
        &mut self,
        ws: &mut Workspace,
        q: &mut [Real],
    ) -> Result<(), RigError> {
        let model = &self.model;
        let Some(s) = self.spine.as_mut() else {
            return Ok(());
        };
        let g = s.goal;
        if !g.active() {
            s.warm.valid = false;
            return Ok(());
        }
        let x = *ws.joint_pose_at(s.chest);
        let p = x.translation.vector;
        let pos = match g.position.filter(|_| g.has_position()) {
            Some(t) => p + (t - p) * g.position_weight,
            None => p,
        };
        let rot = match g.rotation.filter(|_| g.has_rotation()) {
            Some(r) => blend_rotation(&x.rotation, &r, g.rotation_weight),
            None => x.rotation,
        };
        for (k, &j) in s.joints.iter().enumerate() {
            s.before[k] = local_rotation(model.joint_at(j), q);
        }
        s.warm.apply(
            model,
            q,
            &s.joints,
            &s.before,
            self.warm_start,
            &self.limits,
        );
        let (hp, hr) = (g.has_position(), g.has_rotation());
        match &mut s.solver {
            SpineImpl::Dls(_) => {
                s.problem.set_target(
                    0,
                    Target::Pose(crate::math::Iso3::from_parts(pos.into(), rot)),
                )?;
                s.problem.set_weights(
                    0,
                    if hp { 1.0 / s.length } else { 0.0 },
                    if hr { 1.0 } else { 0.0 },
                )?;
            }
            _ => {
                let t = match (hp, hr) {
                    (true, true) => Target::Pose(crate::math::Iso3::from_parts(pos.into(), rot)),
                    (true, false) => Target::Position(pos),
                    _ => Target::Orientation(rot),
                };
                s.problem.set_target(0, t)?;
                s.problem.set_weights(0, 1.0 / s.length, 1.0)?;
            }
        }
        // The solvers move the spine's joints only (the problem's degrees of freedom), within
        // their anatomical cones (the problem's limits).
        let problem = &s.problem;
        match &mut s.solver {
            SpineImpl::Dls(d) => d.solve(model, problem, ws, q)?,
            SpineImpl::Ccd(c) => c.solve(model, problem, ws, q)?,
            SpineImpl::Fabrik(f) => f.solve(model, problem, ws, q)?,
        };
        // The solver kept the cones in every step; bring the sub-tree up to date.
        fk_subtree_trusted(model, q, ws, s.joints[0]);
        s.warm.record(model, q, &s.joints, &s.before);
        Ok(())
    }
}
