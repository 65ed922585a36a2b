//! The model backend of the [engine](super::lm): goals and tasks on any [`Model`], the step
//! within the problem's [`Limits`](super::Limits) (an exact active-set step on the box they
//! give; priority levels one after another, each in the null space of the levels before, by
//! the same rule), the secondary objectives in the null space of the goals (scaled to stay
//! within the box), integration, re-anchoring of the base, best-pose keeping and the escapes
//! from stalls. With Levenberg-Marquardt on one level, tasks that form their own part of the
//! normal equations ([`Task::normal_equations`], the pose prior) add it to the goals' `J^T J`
//! instead of stacking rows.

use super::boxstep::{BoxStep, StepSpec};
use super::differential::Secondary;
use super::lm::Backend;
use super::step::{StepRule, thin_svd};
use super::{BestTracker, Problem};
use crate::kinematics::{Workspace, fk_trusted};
use crate::math::{Iso3, Real};
use crate::model::{JointKind, Model};
use crate::task::{Task, goal_jacobian_at, goal_residual_at};
use nalgebra as na;

mod hard;

/// The backend's reusable buffers (sized on first use, no allocation after).
#[derive(Clone, Debug, Default)]
pub(crate) struct Scratch {
    pub(crate) col_of: Vec<usize>,
    pub(crate) cols: Vec<usize>,
    pub(crate) jac: na::DMatrix<Real>,
    pub(crate) e: Vec<Real>,
    pub(crate) v: Vec<Real>,
    pub(crate) q_trial: Vec<Real>,
    pub(crate) grad: Vec<Real>,
    pub(crate) a: Vec<Real>,
    pub(crate) u: Vec<Real>,
    pub(crate) vt: Vec<Real>,
    pub(crate) sv: Vec<Real>,
    pub(crate) tmp: Vec<Real>,
    /// The step and its box.
    pub(crate) step: BoxStep,
    /// The normal equations (lower triangle, n x n) and their right-hand side, and one row's
    /// nonzero columns.
    pub(crate) na: Vec<Real>,
    pub(crate) nb: Vec<Real>,
    pub(crate) nz: Vec<(usize, Real)>,
    /// The start pose (velocity limits count from it) and each coordinate's displacement.
    pub(crate) q_start: Vec<Real>,
    pub(crate) moved: Vec<Real>,
    /// Restarts: the best pose over the attempts, the trial, a random draw.
    pub(crate) restart_best: Vec<Real>,
    pub(crate) restart_trial: Vec<Real>,
    pub(crate) draw: Vec<Real>,
    pub(crate) escaper: super::Escaper,
    /// (first row, row count, priority) of each goal, then of each task with rows.
    pub(crate) rows_of_level: Vec<(usize, usize, u8)>,
    pub(crate) best: BestTracker,
    /// The current point's joint poses, Jacobian and residual while a trial is evaluated: a
    /// trial swaps them out (no copy) and a rejected one swaps them back instead of evaluating
    /// the current point again.
    pub(crate) held_joints: Vec<Iso3>,
    pub(crate) held_jac: na::DMatrix<Real>,
    pub(crate) held_e: Vec<Real>,
    /// The hard constraints near at the current point: lower bounds of their linearised
    /// change and their gradients (row-major, n per constraint).
    pub(crate) ineq_h: Vec<Real>,
    pub(crate) ineq_g: Vec<Real>,
    /// The deepest violation of the hard constraints at the current point (0: none).
    pub(crate) guard_start: Real,
    /// At the current point and at the last trial: the deepest violation and whether some hard
    /// constraint is near.
    pub(crate) probe_now: (Real, bool),
    pub(crate) probe_trial: (Real, bool),
    /// Steps taken with hard constraints in the step (over the solver's life), and trials the
    /// guard shortened or rejected.
    pub(crate) constrained_steps: usize,
    pub(crate) guarded_trials: usize,
    /// The path check of a trial: the step's displacement, a configuration and the joint
    /// poses between its ends, the constraints' scratch.
    pub(crate) path_v: Vec<Real>,
    pub(crate) path_q: Vec<Real>,
    pub(crate) path_joints: Vec<Iso3>,
    pub(crate) path_work: Vec<Real>,
    /// An escape's perturbation from the best pose (tangent, nv).
    pub(crate) escape_v: Vec<Real>,
    /// The constrained step's solvers, built once and updated in place.
    pub(crate) qp: super::qpstep::QpWorkspace,
}

impl Scratch {
    /// The trial within the velocity limits from the frame's start (when there are any).
    fn keep_trial_velocity(&mut self, model: &Model, problem: &Problem) {
        if problem.limits.velocity().is_some() {
            keep_velocity(
                model,
                problem,
                &self.q_start,
                &mut self.q_trial,
                &self.cols,
                &mut self.tmp,
            );
        }
    }
}

/// Every task of a solve: the solver's own, the extra one, then the problem's.
pub(crate) fn all_tasks<'t>(
    tasks: &'t [Box<dyn Task>],
    extra: Option<&'t dyn Task>,
    problem: &'t Problem,
) -> impl Iterator<Item = &'t dyn Task> {
    let problem_tasks = problem.tasks().iter().map(|t| t.as_task());
    tasks
        .iter()
        .map(|t| t.as_ref())
        .chain(extra)
        .chain(problem_tasks)
}

/// The model backend over one solve from `q`.
pub(crate) struct ModelBackend<'a> {
    pub(crate) model: &'a Model,
    pub(crate) problem: &'a Problem,
    pub(crate) ws: &'a mut Workspace,
    pub(crate) q: &'a mut [Real],
    pub(crate) tasks: &'a [Box<dyn Task>],
    pub(crate) extra: Option<&'a dyn Task>,
    pub(crate) secondary: &'a Secondary,
    pub(crate) rule: StepRule,
    pub(crate) max_step: Real,
    pub(crate) escapes: usize,
    pub(crate) s: &'a mut Scratch,
    pub(crate) world_from_base: Iso3,
    /// Rows, columns and the levels present.
    pub(crate) m: usize,
    pub(crate) n: usize,
    pub(crate) levels: (u8, u8),
    /// The normal-equation form: tasks with [`Task::normal_equations`] add their blocks.
    pub(crate) normal: bool,
    /// Position and orientation error of the current pose.
    pub(crate) pe: Real,
    pub(crate) oe: Real,
    /// The last step was zero.
    pub(crate) frozen: bool,
    /// A trial was evaluated and neither accepted nor rejected yet (its rows are current, the
    /// current point's are held aside).
    pub(crate) trial_pending: bool,
    /// Some task has hard inequality constraints ([`Task::inequalities`]).
    pub(crate) hard: bool,
}

impl ModelBackend<'_> {
    /// The stacked rows of the current pose (kinematics current) and their cost.
    pub(crate) fn stack_current(&mut self) -> Real {
        let s = &mut *self.s;
        stack(
            self.model,
            self.problem,
            self.tasks,
            self.extra,
            self.normal,
            self.ws,
            self.q,
            &s.col_of,
            &mut s.jac,
            &mut s.e,
        );
        cost_of(&s.e, &s.rows_of_level) + self.normal_objective(false)
    }

    /// The summed objective of the normal-equation tasks at the current (or trial) pose.
    fn normal_objective(&self, trial: bool) -> Real {
        if !self.normal {
            return 0.0;
        }
        let q = if trial {
            &self.s.q_trial[..]
        } else {
            &self.q[..]
        };
        all_tasks(self.tasks, self.extra, self.problem)
            .filter_map(|t| t.normal_equations())
            .map(|t| t.objective(self.model, self.ws, q))
            .sum()
    }

    /// The Levenberg-Marquardt step on the normal equations: `J^T J` of the rows (from each
    /// row's nonzero columns: a goal's rows touch only its chain) plus the tasks' blocks.
    fn normal_step(&mut self, damping: Real) -> bool {
        self.form_normal();
        let n = self.n;
        let s = &mut *self.s;
        s.step
            .compute_normal(&s.na, &s.nb, n, damping, self.max_step)
    }

    /// The normal equations of the current point into `na` (lower triangle) and `nb`.
    fn form_normal(&mut self) {
        let (m, n) = (self.m, self.n);
        let s = &mut *self.s;
        s.na[..n * n].fill(0.0);
        s.nb[..n].fill(0.0);
        let j = s.jac.as_slice();
        for r in 0..m {
            s.nz.clear();
            for c in 0..n {
                let v = j[r + c * m];
                if v != 0.0 {
                    s.nz.push((c, v));
                }
            }
            let er = s.e[r];
            for (i, &(c2, v2)) in s.nz.iter().enumerate() {
                s.nb[c2] += v2 * er;
                let col = &mut s.na[c2 * n..(c2 + 1) * n];
                for &(c1, v1) in &s.nz[i..] {
                    col[c1] += v1 * v2;
                }
            }
        }
        // Only in the normal-equation form are these tasks' rows left out of the stack.
        for t in all_tasks(self.tasks, self.extra, self.problem)
            .filter(|_| self.normal)
            .filter_map(|t| t.normal_equations())
        {
            t.add_normal_equations(
                self.model, self.ws, self.q, &s.col_of, n, &mut s.na, &mut s.nb,
            );
        }
    }

    /// The end of a step: `ok` passed on, and the step marked frozen when it is zero short of
    /// the goals (the gradient vanishes: a straight chain pulled along itself, joints pinned at
    /// their stops; waiting for the stall window would only repeat the same pose).
    fn finish_step(&mut self, ok: bool) -> bool {
        let s = &*self.s;
        self.frozen = ok
            && s.step.dq[..self.n].iter().all(|x| x.abs() <= 1e-14)
            && !self.problem.converged(self.pe, self.oe);
        ok
    }
}

impl Backend for ModelBackend<'_> {
    fn step(&mut self, damping: Real) -> bool {
        let (model, problem, n) = (self.model, self.problem, self.n);
        let s = &mut *self.s;
        if problem.limits.velocity().is_some() {
            model.difference_at(&s.q_start, self.q, &mut s.moved);
        }
        for c in 0..n {
            let v = s.cols[c];
            let (lo, hi) = problem.limits.step_bounds(model, self.q, v, s.moved[v]);
            s.step.lo[c] = lo;
            s.step.hi[c] = hi;
        }
        // The damped least-squares rules on one level with more rows than columns solve
        // `(J^T J + l I) dq = -J^T e`: formed once per step from each row's nonzero columns
        // (a goal's rows touch only its chain, a damping row one column) and reused by every
        // pass of the box's active set, instead of `J^T J` of the dense rows again per pass.
        // With hard constraints, the damped least-squares rules on one level always take this
        // form: the constrained step minimises the same quadratic model.
        let normal_form = self.normal
            || (self.levels.0 == self.levels.1
                && (self.m > n || self.hard)
                && self.secondary.is_empty()
                && matches!(
                    self.rule,
                    StepRule::Dls { .. }
                        | StepRule::DlsAdaptive { .. }
                        | StepRule::LevenbergMarquardt { .. }
                ));
        if self.hard && self.s.probe_now.1 {
            self.linearise_hard();
        } else {
            // No hard constraint near: the box step alone (nothing can be negative either).
            self.s.ineq_h.clear();
            self.s.ineq_g.clear();
            self.s.guard_start = self.s.probe_now.0;
        }
        let near = !self.s.ineq_h.is_empty();
        let ok = if normal_form && near {
            // Some hard constraint is near. The box step minimises the same model over a larger
            // set: when it meets the linearised constraints it is the constrained minimiser.
            // Otherwise, the step within the box and the constraints.
            if self.normal_step(damping) && self.meets_linearised() {
                return self.finish_step(true);
            }
            let s = &mut *self.s;
            s.constrained_steps += 1;
            let out = s.qp.constrained_step(
                &s.na,
                &s.nb,
                n,
                damping,
                &s.step.lo,
                &s.step.hi,
                self.max_step,
                &s.ineq_h,
                &s.ineq_g,
                &mut s.step.dq,
            );
            s.step.locked[..n].fill(false);
            out != super::qpstep::QpOutcome::Failed
        } else if normal_form {
            self.normal_step(damping)
        } else {
            let s = &mut *self.s;
            let damping = if self.levels.0 == self.levels.1 {
                damping
            } else {
                // Each level's DLS or LM step needs some damping near its singularities.
                match self.rule {
                    StepRule::Dls { .. }
                    | StepRule::DlsAdaptive { .. }
                    | StepRule::LevenbergMarquardt { .. } => damping.max(1e-6),
                    _ => damping,
                }
            };
            s.step.compute(&StepSpec {
                rule: self.rule,
                jac: s.jac.as_slice(),
                e: &s.e,
                m: self.m,
                n,
                damping,
                rows_of_level: &s.rows_of_level,
                levels: self.levels,
                max_step: self.max_step,
            });
            if !self.secondary.is_empty() {
                null_space_secondary(model, self.q, self.secondary, s, self.m, n);
            }
            // A hard constraint near that the rule's step does not meet: the nearest step that
            // does (else the guard could only shorten the step, and it would stop at the
            // constraint instead of sliding along it).
            if near && !self.meets_linearised() {
                self.project_step();
            }
            true
        };
        self.finish_step(ok)
    }

    fn trial(&mut self, scale: Real) -> Real {
        let (model, problem) = (self.model, self.problem);
        // Hard constraints: the step is halved (up to 8 times) while the trial point violates
        // them more than the current point does; a trial still violating them is never taken.
        let mut scale = scale;
        let mut unsafe_trial = false;
        for halving in 0..=8 {
            let s = &mut *self.s;
            apply_step(
                model,
                problem,
                self.q,
                &mut s.q_trial,
                &mut s.v,
                &s.step.dq,
                &s.cols,
                scale,
            );
            s.keep_trial_velocity(model, problem);
            // The current point's linearisation is set aside for a rejection (every joint pose,
            // row and entry is written again below). A line search's later trials overwrite the
            // earlier trial's, not the current point's.
            if !self.trial_pending {
                std::mem::swap(&mut self.ws.world_from_joint, &mut s.held_joints);
                std::mem::swap(&mut s.jac, &mut s.held_jac);
                std::mem::swap(&mut s.e, &mut s.held_e);
                self.trial_pending = true;
            }
            fk_trusted(model, &s.q_trial, self.ws);
            if !self.hard {
                break;
            }
            self.s.probe_trial = self.probe_hard();
            // No pair deeper than at the start at the trial, and none passing through another
            // on the way there.
            if self.s.probe_trial.0 >= self.s.guard_start.min(0.0) && self.path_clear() {
                break;
            }
            self.s.guarded_trials += 1;
            unsafe_trial = halving == 8;
            scale *= 0.5;
        }
        let s = &mut *self.s;
        problem.place_anchor_at(model, &mut s.q_trial, self.ws, &self.world_from_base);
        stack(
            model,
            problem,
            self.tasks,
            self.extra,
            self.normal,
            self.ws,
            &s.q_trial,
            &s.col_of,
            &mut s.jac,
            &mut s.e,
        );
        if unsafe_trial {
            // NaN: no acceptance rule takes it.
            return Real::NAN;
        }
        cost_of(&s.e, &s.rows_of_level) + self.normal_objective(true)
    }

    fn accept(&mut self, _cost: Real) {
        // The trial's kinematics and rows are current already.
        self.trial_pending = false;
        self.q.copy_from_slice(&self.s.q_trial);
        self.s.probe_now = self.s.probe_trial;
        let errs = self.problem.errors_at(self.model, self.ws);
        self.pe = errs.0;
        self.oe = errs.1;
    }

    fn keep_best(&mut self, cost: Real) {
        self.s.best.offer(self.q, cost);
    }

    fn reject(&mut self) {
        // Back to the current point's kinematics and rows, set aside by the trial.
        let s = &mut *self.s;
        if std::mem::take(&mut self.trial_pending) {
            std::mem::swap(&mut self.ws.world_from_joint, &mut s.held_joints);
            std::mem::swap(&mut s.jac, &mut s.held_jac);
            std::mem::swap(&mut s.e, &mut s.held_e);
        }
    }

    fn converged(&self) -> bool {
        self.problem.converged(self.pe, self.oe)
    }

    fn stalled(&mut self, judged: bool, _iterations: usize) -> bool {
        let (model, problem) = (self.model, self.problem);
        let opts = &problem.options;
        let s = &mut *self.s;
        self.frozen
            || (judged && s.best.stalled(opts.stall_window, opts.stall_ratio))
            || (judged && s.escaper.pinned_and_slow(model, problem, self.q, &s.best))
    }

    fn escape(&mut self) -> Option<Real> {
        let (model, problem) = (self.model, self.problem);
        let s = &mut *self.s;
        if s.escaper.count >= self.escapes || problem.any_unreachable_at(self.ws) {
            return None;
        }
        // From the best pose, bend the chains of the goals not met a little and move the joints
        // pinned at a stop back into their range, then go on.
        s.escaper.escape(model, problem, self.ws, self.q, &s.best);
        if problem.limits.velocity().is_some() {
            keep_velocity(model, problem, &s.q_start, self.q, &s.cols, &mut s.tmp);
            fk_trusted(model, self.q, self.ws);
        }
        problem.place_anchor_at(model, self.q, self.ws, &self.world_from_base);
        if self.hard && !self.guard_escape() {
            return None;
        }
        let cost = self.stack_current();
        let s = &mut *self.s;
        s.best.offer(self.q, cost);
        s.best.clear_history();
        let errs = problem.errors_at(model, self.ws);
        self.pe = errs.0;
        self.oe = errs.1;
        self.frozen = false;
        Some(cost)
    }
}

/// Stacked weighted residual `e` and Jacobian `jac` of the goals, then of the tasks with rows
/// (in the normal-equation form, the tasks that add their own blocks have none).
#[allow(clippy::too_many_arguments)]
fn stack(
    model: &Model,
    problem: &Problem,
    tasks: &[Box<dyn Task>],
    extra: Option<&dyn Task>,
    normal: bool,
    ws: &Workspace,
    q: &[Real],
    col_of: &[usize],
    jac: &mut na::DMatrix<Real>,
    e: &mut [Real],
) {
    let mut row = 0;
    jac.fill(0.0);
    for (g, c) in problem.goals().iter().zip(problem.chains()) {
        goal_residual_at(model, ws, g, &mut e[row..]);
        goal_jacobian_at(model, ws, q, g, c, col_of, jac, row);
        row += g.rows();
    }
    for t in all_tasks(tasks, extra, problem) {
        if normal && t.normal_equations().is_some() {
            continue;
        }
        let r = t.rows();
        let mut view = jac.rows_mut(row, r);
        t.evaluate(model, ws, q, col_of, &mut e[row..row + r], &mut view);
        row += r;
    }
}

/// Half the squared residual; with priority levels, each level's part is weighted 1e4 times
/// more than the level after it, so the best pose kept is the one that serves the first levels.
pub(crate) fn cost_of(e: &[Real], rows: &[(usize, usize, u8)]) -> Real {
    let max_level = rows.iter().map(|r| r.2).max().unwrap_or(0);
    let mut total = 0.0;
    for &(r0, n, level) in rows {
        let c: Real = e[r0..r0 + n].iter().map(|x| x * x).sum();
        total += c * 1e4f64.powi((max_level - level) as i32);
    }
    0.5 * total
}

#[allow(clippy::too_many_arguments)]
fn apply_step(
    model: &Model,
    problem: &Problem,
    q: &[Real],
    q_out: &mut [Real],
    v: &mut [Real],
    dq: &[Real],
    cols: &[usize],
    scale: Real,
) {
    for x in v.iter_mut() {
        *x = 0.0;
    }
    for (c, &vi) in cols.iter().enumerate() {
        v[vi] = dq[c] * scale;
    }
    model.integrate_at(q, v, q_out);
    // One-DOF ranges are kept by the step itself (this only removes rounding); a ball joint's
    // swing-twist cone is not a box, and is kept by projecting back onto it.
    if problem.limits.configuration {
        model.clamp_to_limits_dofs(q_out, cols);
        problem.limits.project_cones(model, q, q_out, cols);
    }
}

/// Makes the velocity limits exact after a step: each multi-DOF joint's rotation (and a free
/// joint's translation) whose displacement from the start leaves the box `|d_i| <= v_i dt` is
/// brought back to the box's nearest point (the step's linearised bound is exact for one-DOF
/// joints; this corrects the second-order error of a ball joint's). `tmp` is scratch.
pub(crate) fn keep_velocity(
    model: &Model,
    problem: &Problem,
    q_start: &[Real],
    q: &mut [Real],
    cols: &[usize],
    tmp: &mut Vec<Real>,
) {
    let Some(vel) = problem.limits.velocity() else {
        return;
    };
    tmp.clear();
    tmp.resize(model.nv(), 0.0);
    model.difference_at(q_start, q, tmp);
    let mut last = usize::MAX;
    for &v in cols {
        let ji = model.joint_of_dof(v);
        if ji == last {
            continue;
        }
        last = ji;
        let j = &model.joints()[ji];
        let (k, nv) = (j.v_index, j.kind.nv());
        let mut outside = false;
        for i in k..k + nv {
            let b = vel.max[i] * vel.dt;
            if tmp[i].abs() > b {
                tmp[i] = tmp[i].clamp(-b, b);
                outside = true;
            }
        }
        if !outside {
            continue;
        }
        // q_joint = q_start_joint ⊕ d (the joint's own coordinates only).
        let qi = j.q_index;
        let mut d = [0.0 as Real; 6];
        d[..nv].copy_from_slice(&tmp[k..k + nv]);
        match j.kind {
            JointKind::Revolute { .. } | JointKind::Prismatic { .. } => {
                q[qi] = q_start[qi] + d[0];
            }
            JointKind::Spherical => {
                let r = crate::model::config::quat_at(q_start, qi)
                    * crate::math::exp_so3(&crate::math::Vec3::new(d[0], d[1], d[2]));
                crate::model::config::set_quat(q, qi, &r);
            }
            JointKind::Free => {
                for a in 0..3 {
                    q[qi + a] = q_start[qi + a] + d[a];
                }
                let r = crate::model::config::quat_at(q_start, qi + 3)
                    * crate::math::exp_so3(&crate::math::Vec3::new(d[3], d[4], d[5]));
                crate::model::config::set_quat(q, qi + 3, &r);
            }
            JointKind::Fixed => {}
        }
    }
    if problem.limits.configuration {
        model.clamp_to_limits_dofs(q, cols);
    }
}
/// dq += beta (I - J^+ J) (-grad h), J the stacked Jacobian (fixed columns zeroed), beta in
/// [0, 1] the largest that keeps the step within its box.
fn null_space_secondary(
    model: &Model,
    q: &[Real],
    sec: &Secondary,
    s: &mut Scratch,
    m: usize,
    n: usize,
) {
    // Gradient of the secondary cost on the active columns.
    for g in s.grad.iter_mut() {
        *g = 0.0;
    }
    if let Some((rest, gain)) = &sec.rest {
        s.tmp.clear();
        s.tmp.resize(model.nv(), 0.0);
        model.difference_at(rest, q, &mut s.tmp);
        for (c, &v) in s.cols.iter().enumerate() {
            s.grad[c] += gain * s.tmp[v];
        }
    }
    if sec.limit_avoidance != 0.0 {
        for (c, &v) in s.cols.iter().enumerate() {
            if let Some((lo, hi, x)) = model.range_of_dof(q, v) {
                let range = (hi - lo).max(1e-9);
                let mid = 0.5 * (lo + hi);
                s.grad[c] += sec.limit_avoidance * 2.0 * (x - mid) / (range * range);
            }
        }
    }
    if let Some(ug) = &sec.user_gradient {
        for (c, &v) in s.cols.iter().enumerate() {
            s.grad[c] += ug[v];
        }
    }
    // Project: z = -grad; z -= V V^T z over the significant singular directions of J.
    let r = thin_svd(
        s.step.jw(),
        m,
        n,
        &mut s.u,
        &mut s.vt,
        &mut s.sv,
        &mut s.tmp,
    );
    let smax = s.sv[..r].iter().cloned().fold(0.0, Real::max);
    for c in 0..n {
        s.a[c] = if s.step.locked[c] { 0.0 } else { -s.grad[c] };
    }
    for i in 0..r {
        if s.sv[i] <= 1e-9 * smax.max(1e-300) {
            continue;
        }
        let mut d = 0.0;
        for k in 0..n {
            d += s.vt[k + i * n] * s.a[k];
        }
        for k in 0..n {
            s.a[k] -= d * s.vt[k + i * n];
        }
    }
    // The largest beta <= 1 with lo <= dq + beta z <= hi (dq is inside, so beta >= 0).
    let mut beta: Real = 1.0;
    for c in 0..n {
        let (z, d) = (s.a[c], s.step.dq[c]);
        if z > 0.0 {
            beta = beta.min(((s.step.hi[c] - d) / z).max(0.0));
        } else if z < 0.0 {
            beta = beta.min(((s.step.lo[c] - d) / z).max(0.0));
        }
    }
    for c in 0..n {
        s.step.dq[c] += beta * s.a[c];
    }
}
