//! The engine's hard constraints: their linearisation at the current point, the projection of
//! a step onto them, the trial's path check and the guard of an escape.

use super::{ModelBackend, all_tasks};
use crate::kinematics::{Workspace, fk_trusted};
use crate::math::Real;

/// Most halvings of an escape's perturbation that the hard constraints refuse before the
/// escape is given up.
const ESCAPE_HALVINGS: usize = 3;

impl ModelBackend<'_> {
    /// The hard constraints near the current point into `ineq_h`, `ineq_g`, and the deepest
    /// violation there into `guard_start` (kinematics current).
    pub(super) fn linearise_hard(&mut self) {
        let s = &mut *self.s;
        s.ineq_h.clear();
        s.ineq_g.clear();
        s.guard_start = 0.0;
        for t in all_tasks(self.tasks, self.extra, self.problem) {
            if let Some(c) = t.inequalities() {
                let worst = c.linearise(
                    self.model,
                    self.ws,
                    self.q,
                    &s.col_of,
                    self.n,
                    &mut s.ineq_h,
                    &mut s.ineq_g,
                );
                s.guard_start = s.guard_start.min(worst);
            }
        }
    }

    /// The rule's step `dq` replaced by the nearest step within the box and the linearised hard
    /// constraints (for the rules and levels without a quadratic model of their own: Jacobian
    /// transpose, pseudoinverse, SDLS, priority levels, null-space objectives), in the metric
    /// `M = J^T W J + l I`: `J` the stacked rows, `W` each row's level weight of the cost
    /// ([`cost_of`]: 1e4 per level before the last), `l` 1e-3 of the largest column curvature
    /// of the unweighted rows. So the step changes the rows' linearised motion `J dq` as little
    /// as the constraints allow, the first levels' most, and of the steps of equal motion takes
    /// the one nearest in the coordinates (`l`: motion in the rows' null space is cheap, which
    /// lets a redundant chain go round a constraint). A rule whose step is `-B J^T e`, `B` the
    /// inverse of `J^T J` on the rows' range (pseudoinverse, Gauss-Newton), then stops only
    /// where `J^T e` is a non-negative combination of the constraints' gradients, the KKT
    /// point of the least-squares cost with the constraints, up to the `l` term. Solved by the
    /// same [`QpWorkspace`](super::qpstep::QpWorkspace) as the damped least-squares step
    /// (`b = -(A + l I) dq`); when it fails, the rule's step stays, to the trial's guard. (For
    /// the Jacobian transpose, `-a J^T e`, the coordinates' own metric would have the KKT points
    /// as fixed points; tried on the wall of `tests/hard_slide.rs`, it slid less far in the
    /// iterations the stall test allows than this metric does.)
    pub(super) fn project_step(&mut self) {
        let (m, n) = (self.m, self.n);
        let s = &mut *self.s;
        s.constrained_steps += 1;
        s.na[..n * n].fill(0.0);
        let j = s.jac.as_slice();
        let max_level = s.rows_of_level.iter().map(|r| r.2).max().unwrap_or(0);
        // The largest unweighted curvature, from the columns' squared lengths.
        let curvature = (0..n)
            .map(|c| j[c * m..(c + 1) * m].iter().map(|x| x * x).sum::<Real>())
            .fold(0.0, Real::max);
        for &(r0, count, level) in &s.rows_of_level {
            let w = 1e4f64.powi((max_level - level) as i32);
            for r in r0..r0 + count {
                s.nz.clear();
                s.nz.extend((0..n).map(|c| (c, j[r + c * m])).filter(|&(_, v)| v != 0.0));
                for (i, &(c2, v2)) in s.nz.iter().enumerate() {
                    let col = &mut s.na[c2 * n..(c2 + 1) * n];
                    for &(c1, v1) in &s.nz[i..] {
                        col[c1] += w * v1 * v2;
                    }
                }
            }
        }
        let l = 1e-3 * curvature + 1e-12;
        // b = -(A + l I) dq, A symmetric from its lower triangle; the rule's step kept aside.
        let dq = &s.step.dq[..n];
        for c in 0..n {
            s.nb[c] = -l * dq[c];
            s.a[c] = dq[c];
        }
        for c2 in 0..n {
            for c1 in c2..n {
                let v = s.na[c1 + c2 * n];
                s.nb[c1] -= v * dq[c2];
                if c1 != c2 {
                    s.nb[c2] -= v * dq[c1];
                }
            }
        }
        let out = s.qp.constrained_step(
            &s.na,
            &s.nb,
            n,
            l,
            &s.step.lo,
            &s.step.hi,
            self.max_step,
            &s.ineq_h,
            &s.ineq_g,
            &mut s.step.dq,
        );
        if out == crate::solver::qpstep::QpOutcome::Failed {
            s.step.dq[..n].copy_from_slice(&s.a[..n]);
        }
    }

    /// Whether the step meets the linearised hard constraints of the current point.
    pub(super) fn meets_linearised(&self) -> bool {
        let (s, n) = (&*self.s, self.n);
        s.ineq_h.iter().enumerate().all(|(i, &h)| {
            let g = &s.ineq_g[i * n..(i + 1) * n];
            g.iter()
                .zip(&s.step.dq[..n])
                .map(|(a, b)| a * b)
                .sum::<Real>()
                >= h
        })
    }

    /// Whether the hard constraints stay met along the straight path from the current point
    /// to the trial (kinematics at the trial, the current point's set aside in `held_joints`;
    /// [`Inequalities::path_clear`](crate::task::Inequalities::path_clear)).
    pub(super) fn path_clear(&mut self) -> bool {
        let model = self.model;
        let s = &mut *self.s;
        model.difference_at(self.q, &s.q_trial, &mut s.path_v);
        let start = Workspace {
            world_from_joint: std::mem::take(&mut s.held_joints),
        };
        let mut between = Workspace {
            world_from_joint: std::mem::take(&mut s.path_joints),
        };
        let mut path = crate::task::StepPath {
            model,
            start: &start,
            end: &*self.ws,
            q_start: self.q,
            v: &s.path_v,
            q: &mut s.path_q,
            ws: &mut between,
            work: &mut s.path_work,
        };
        let clear = all_tasks(self.tasks, self.extra, self.problem)
            .filter_map(|t| t.inequalities())
            .all(|c| c.path_clear(model, &mut path));
        s.held_joints = start.world_from_joint;
        s.path_joints = between.world_from_joint;
        clear
    }

    /// The hard constraints at the pose of the kinematics: the deepest violation (0: none) and
    /// whether some is near.
    pub(crate) fn probe_hard(&self) -> (Real, bool) {
        self.probe_hard_at(self.ws)
    }

    /// [`ModelBackend::probe_hard`] at the pose of `ws`.
    pub(super) fn probe_hard_at(&self, ws: &Workspace) -> (Real, bool) {
        all_tasks(self.tasks, self.extra, self.problem)
            .filter_map(|t| t.inequalities())
            .map(|c| c.probe(self.model, ws))
            .fold((0.0, false), |(w, n), (w2, n2)| (w.min(w2), n || n2))
    }

    /// An escape through the guard of a trial: the escape's pose (in `q`, kinematics current)
    /// is kept when no hard constraint is deeper there than at the best pose it perturbs (and
    /// none below zero that is not below it there) and the straight path from the best pose
    /// to it is clear ([`ModelBackend::path_clear`]); else the perturbation is halved toward
    /// the best pose, up to [`ESCAPE_HALVINGS`] times. `false`: none of them passed, and `q`
    /// (and the kinematics) is the best pose again.
    pub(super) fn guard_escape(&mut self) -> bool {
        let (model, problem) = (self.model, self.problem);
        let s = &mut *self.s;
        // The perturbed pose as a trial from the best one, the best one's kinematics set aside
        // where a trial keeps the current point's (no trial is pending between iterations).
        s.q_trial.copy_from_slice(self.q);
        self.q.copy_from_slice(&s.best.q);
        model.difference_at(self.q, &s.q_trial, &mut s.escape_v);
        let mut start = Workspace {
            world_from_joint: std::mem::take(&mut s.held_joints),
        };
        fk_trusted(model, self.q, &mut start);
        let floor = self.probe_hard_at(&start).0.min(0.0);
        self.s.held_joints = start.world_from_joint;
        let mut scale = 1.0;
        for halving in 0..=ESCAPE_HALVINGS {
            if halving > 0 {
                scale *= 0.5;
                let s = &mut *self.s;
                s.q_trial.copy_from_slice(self.q);
                model.integrate_in_place_at(&mut s.q_trial, &s.escape_v, scale);
                if problem.limits.configuration {
                    model.clamp_to_limits_dofs(&mut s.q_trial, &s.cols);
                    problem
                        .limits
                        .project_cones(model, self.q, &mut s.q_trial, &s.cols);
                }
                s.keep_trial_velocity(model, problem);
                fk_trusted(model, &s.q_trial, self.ws);
                problem.place_anchor_at(model, &mut s.q_trial, self.ws, &self.world_from_base);
            }
            let probe = self.probe_hard();
            if probe.0 >= floor && self.path_clear() {
                self.q.copy_from_slice(&self.s.q_trial);
                self.s.probe_now = probe;
                return true;
            }
            self.s.guarded_trials += 1;
        }
        // Back to the best pose (its kinematics were set aside).
        std::mem::swap(&mut self.ws.world_from_joint, &mut self.s.held_joints);
        false
    }
}
