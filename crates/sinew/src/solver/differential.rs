//! The differential (Jacobian) solvers: one iterate loop, step rules that differ.
//!
//! Each iteration: forward kinematics, stack every goal's and task's weighted residual `e` and
//! Jacobian `J` (columns: the problem's DOFs), take one step `dq` by the [`StepRule`] within the
//! problem's [`Limits`](super::Limits) (an exact active-set step on the box they give; priority
//! levels one after another, each in the null space of the levels before, by the same rule), add
//! the secondary objectives in the null space of the goals (scaled to stay within the box),
//! integrate, re-anchor the base, check convergence and stall, and keep the best pose. Goals and
//! tasks of a higher priority level number act only in the null space of the lower levels.

use super::step::{BoxStep, StepRule, StepSpec, thin_svd};
use super::{BestTracker, Problem, SolveError, SolveReport, Solver, Status};
use crate::kinematics::{Workspace, forward_kinematics};
use crate::math::{Iso3, Real};
use crate::model::{JointKind, JointLimit, Model};
use crate::task::{NO_COLUMN, Task, goal_jacobian, goal_residual};
use nalgebra as na;
use std::time::Instant;

/// Secondary objectives, applied in the null space of every goal: `dq += N (-k grad h)` with
/// `N = I - J^+ J`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Secondary {
    /// Pull toward a reference configuration (length nq) with this gain [1/iteration]:
    /// `h = 0.5 |q (-) q_ref|^2`.
    pub rest: Option<(Vec<Real>, Real)>,
    /// Push away from joint limits with this gain: `h = sum ((q - mid) / range)^2` over limited
    /// one-DOF joints.
    pub limit_avoidance: Real,
    /// A user gradient of a secondary cost (length nv, tangent coordinates) with gain 1; set it
    /// before each solve with [`Differential::set_user_gradient`].
    pub user_gradient: Option<Vec<Real>>,
}

impl Secondary {
    fn is_empty(&self) -> bool {
        self.rest.is_none() && self.limit_avoidance == 0.0 && self.user_gradient.is_none()
    }
}

/// A differential IK solver: a [`StepRule`], secondary objectives, extra tasks (such as a pose
/// prior) stacked after the goals, and reusable scratch.
pub struct Differential {
    /// The step rule.
    pub rule: StepRule,
    /// Extra residual tasks stacked after the goals (e.g. a pose prior), each at its own
    /// priority level.
    pub tasks: Vec<Box<dyn Task>>,
    /// Null-space objectives.
    pub secondary: Secondary,
    /// Largest change of any joint coordinate in one step [rad or model units] (default 0.5).
    pub max_step: Real,
    /// With extra [`tasks`](Self::tasks), a solve converges only once the goals are within
    /// tolerance *and* the last step lowered the whole cost (goals and tasks) by at most this
    /// fraction of it, so that a pose prior is also minimised in the goals' null space rather than
    /// left wherever the goals happened to be met. A rejected step counts as settled
    /// (Levenberg-Marquardt: four rejections in a row). Default
    /// 1e-3; `INFINITY` stops as soon as the goals are met. No effect without tasks.
    pub task_tolerance: Real,
    /// Random restarts after a solve that neither converged nor found the target unreachable
    /// (default 0). A restart re-draws, within limits, only the joints of the goals that were not
    /// met, so limbs that already reached stay put; the best result over all attempts is kept.
    pub restarts: usize,
    /// Seed of the restart generator (and of the escapes' perturbations).
    pub restart_seed: u64,
    /// Escapes from a stall within one solve (default 4): when the error stops falling (or the
    /// step vanishes) short of the goals and no target is out of reach, the solve goes on from
    /// the best pose with the chains of the goals not met bent by a small random turn (growing
    /// with each escape) and every joint pinned at a stop moved back into its range; the
    /// iterations count against the same `max_iterations`. 0 turns escapes off.
    pub escapes: usize,
    s: Scratch,
}

#[derive(Clone, Debug, Default)]
struct Scratch {
    col_of: Vec<usize>,
    cols: Vec<usize>,
    jac: na::DMatrix<Real>,
    e: Vec<Real>,
    v: Vec<Real>,
    q_trial: Vec<Real>,
    grad: Vec<Real>,
    a: Vec<Real>,
    u: Vec<Real>,
    vt: Vec<Real>,
    sv: Vec<Real>,
    tmp: Vec<Real>,
    /// The step and its box.
    step: BoxStep,
    /// The start pose (velocity limits count from it) and each coordinate's displacement.
    q_start: Vec<Real>,
    moved: Vec<Real>,
    /// Restarts: the best pose over the attempts, the trial, a random draw.
    restart_best: Vec<Real>,
    restart_trial: Vec<Real>,
    draw: Vec<Real>,
    escaper: super::Escaper,
    /// (first row, row count, priority) of each goal, then of each extra task.
    rows_of_level: Vec<(usize, usize, u8)>,
    best: BestTracker,
}

impl Differential {
    /// A solver with this rule, no secondary objectives.
    pub fn new(rule: StepRule) -> Self {
        Differential {
            rule,
            secondary: Secondary::default(),
            tasks: Vec::new(),
            max_step: 0.5,
            task_tolerance: 1e-3,
            restarts: 0,
            restart_seed: 1,
            escapes: 4,
            s: Scratch::default(),
        }
    }
    /// Damped least squares with damping `lambda`.
    pub fn dls(lambda: Real) -> Self {
        Self::new(StepRule::Dls { lambda })
    }
    /// Levenberg-Marquardt with the default starting damping.
    pub fn lm() -> Self {
        Self::new(StepRule::LevenbergMarquardt { lambda0: 1e-3 })
    }
    /// Sets the user gradient of the secondary cost (length nv); copies into reused storage.
    pub fn set_user_gradient(&mut self, grad: Option<&[Real]>) {
        match grad {
            None => self.secondary.user_gradient = None,
            Some(g) => {
                let v = self.secondary.user_gradient.get_or_insert_with(Vec::new);
                v.clear();
                v.extend_from_slice(g);
            }
        }
    }
}

impl std::fmt::Debug for Differential {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Differential")
            .field("rule", &self.rule)
            .field("secondary", &self.secondary)
            .field("tasks", &self.tasks.len())
            .field("max_step", &self.max_step)
            .finish()
    }
}

/// Stacked weighted residual and Jacobian of all goals into `s.e`, `s.jac`.
fn stack(
    model: &Model,
    problem: &Problem,
    tasks: &[Box<dyn Task>],
    ws: &Workspace,
    q: &[Real],
    s: &mut Scratch,
) {
    stack_into(model, problem, ws, q, &s.col_of, &mut s.jac, &mut s.e);
    stack_tasks(
        model, problem, tasks, ws, q, &s.col_of, &mut s.jac, &mut s.e,
    );
}

fn stack_tasks(
    model: &Model,
    problem: &Problem,
    tasks: &[Box<dyn Task>],
    ws: &Workspace,
    q: &[Real],
    col_of: &[usize],
    jac: &mut na::DMatrix<Real>,
    e: &mut [Real],
) {
    let mut row: usize = problem.goals().iter().map(|g| g.rows()).sum();
    let problem_tasks = problem.tasks().iter().map(|t| t.as_task());
    for t in tasks.iter().map(|t| t.as_ref()).chain(problem_tasks) {
        let r = t.rows();
        let mut view = jac.rows_mut(row, r);
        t.evaluate(model, ws, q, col_of, &mut e[row..row + r], &mut view);
        row += r;
    }
}

/// Stacked weighted residual `e` and Jacobian `jac` of all goals, columns by `col_of`.
pub fn stack_into(
    model: &Model,
    problem: &Problem,
    ws: &Workspace,
    q: &[Real],
    col_of: &[usize],
    jac: &mut na::DMatrix<Real>,
    e: &mut [Real],
) {
    let mut row = 0;
    jac.fill(0.0);
    for (g, c) in problem.goals().iter().zip(problem.chains()) {
        goal_residual(model, ws, g, &mut e[row..]);
        goal_jacobian(model, ws, q, g, c, col_of, jac, row);
        row += g.rows();
    }
}

/// Half the squared residual; with priority levels, each level's part is weighted 1e4 times
/// more than the level after it, so the best pose kept is the one that serves the first levels.
fn cost_of(e: &[Real], rows: &[(usize, usize, u8)]) -> Real {
    let max_level = rows.iter().map(|r| r.2).max().unwrap_or(0);
    let mut total = 0.0;
    for &(r0, n, level) in rows {
        let c: Real = e[r0..r0 + n].iter().map(|x| x * x).sum();
        total += c * 1e4f64.powi((max_level - level) as i32);
    }
    0.5 * total
}

impl Solver for Differential {
    fn solve(
        &mut self,
        model: &Model,
        problem: &Problem,
        ws: &mut Workspace,
        q: &mut [Real],
    ) -> Result<SolveReport, SolveError> {
        let start = Instant::now();
        // Velocity limits count from the pose the caller gave (within its ranges), over every
        // attempt.
        problem.validate(model, q)?;
        if problem.limits.configuration {
            model.clamp_to_limits_dofs(q, problem.dofs());
        }
        self.s.q_start.clear();
        self.s.q_start.extend_from_slice(q);
        let mut report = self.solve_once(model, problem, ws, q)?;
        if self.restarts == 0 || matches!(report.status, Status::Converged | Status::Unreachable) {
            return Ok(report);
        }
        let mut rng = crate::math::Rng::new(self.restart_seed);
        let mut best_q = std::mem::take(&mut self.s.restart_best);
        let mut trial = std::mem::take(&mut self.s.restart_trial);
        let mut draw = std::mem::take(&mut self.s.draw);
        best_q.clear();
        best_q.extend_from_slice(q);
        trial.clear();
        trial.extend_from_slice(q);
        draw.clear();
        draw.resize(model.nq(), 0.0);
        let mut best_cost = problem.errors(model, ws).2;
        let mut failed = None;
        for _ in 0..self.restarts {
            if let Some(b) = problem.options.time_budget
                && start.elapsed() >= b
            {
                report.status = Status::TimedOut;
                break;
            }
            // Re-draw the joints of the goals not met, starting from the best pose so far.
            trial.copy_from_slice(&best_q);
            forward_kinematics(model, &trial, ws);
            model.random_into(&mut rng, &mut draw);
            if problem.limits.velocity().is_some() {
                // A restart stays within the speeds from the start pose.
                let mut tmp = std::mem::take(&mut self.s.tmp);
                keep_velocity(
                    model,
                    problem,
                    &self.s.q_start,
                    &mut draw,
                    problem.dofs(),
                    &mut tmp,
                );
                self.s.tmp = tmp;
            }
            for (i, c) in problem.chains().iter().enumerate() {
                let e = problem.goal_error(model, ws, i);
                if e.position <= problem.options.position_tolerance
                    && e.orientation <= problem.options.orientation_tolerance
                {
                    continue;
                }
                for cj in &c.joints {
                    let j = model.joint(cj.joint);
                    // A free base joint keeps its held translation: only its rotation is drawn.
                    let from = if c.moves_dof(model, cj.joint, 0) {
                        0
                    } else {
                        3
                    };
                    trial[j.q_index + from..j.q_index + j.kind.nq()]
                        .copy_from_slice(&draw[j.q_index + from..j.q_index + j.kind.nq()]);
                }
            }
            // A drawn joint keeps to its cone (no farther out than the best pose).
            problem
                .limits
                .project_cones(model, &best_q, &mut trial, problem.dofs());
            let r = match self.solve_once(model, problem, ws, &mut trial) {
                Ok(r) => r,
                Err(e) => {
                    failed = Some(e);
                    break;
                }
            };
            let cost = problem.errors(model, ws).2;
            report.iterations += r.iterations;
            if r.status == Status::Converged || cost < best_cost {
                best_cost = cost;
                best_q.copy_from_slice(&trial);
                report.status = r.status;
                report.position_error = r.position_error;
                report.orientation_error = r.orientation_error;
            }
            if r.status == Status::Converged {
                break;
            }
        }
        q.copy_from_slice(&best_q);
        self.s.restart_best = best_q;
        self.s.restart_trial = trial;
        self.s.draw = draw;
        if let Some(e) = failed {
            return Err(e);
        }
        forward_kinematics(model, q, ws);
        report.time = start.elapsed();
        Ok(report)
    }
}

impl Differential {
    /// One solve from `q`, without restarts.
    fn solve_once(
        &mut self,
        model: &Model,
        problem: &Problem,
        ws: &mut Workspace,
        q: &mut [Real],
    ) -> Result<SolveReport, SolveError> {
        // `q` was validated and put within its ranges by `solve` (a restart's draw is within
        // them too).
        let start = Instant::now();
        check_rule(&self.rule)?;
        if let Some(t) = self
            .tasks
            .iter()
            .map(|t| t.as_ref())
            .chain(problem.tasks().iter().map(|t| t.as_task()))
            .find(|t| !t.fits(model))
        {
            return Err(super::Unsupported::TaskForAnotherModel {
                rows: t.rows(),
                model: model.name().to_string(),
            }
            .into());
        }
        if let Some((r, _)) = &self.secondary.rest
            && r.len() != model.nq()
        {
            return Err(SolveError::BadOption {
                name: "secondary.rest",
                what: format!("needs {} values, got {}", model.nq(), r.len()),
            });
        }
        if let Some(g) = &self.secondary.user_gradient
            && g.len() != model.nv()
        {
            return Err(SolveError::BadOption {
                name: "secondary.user_gradient",
                what: format!("needs {} values, got {}", model.nv(), g.len()),
            });
        }
        let opts = &problem.options;
        let s = &mut self.s;
        // Column layout: the problem's DOFs in model order.
        let cols = problem.dofs();
        let n = cols.len();
        let m: usize = problem.rows() + self.tasks.iter().map(|t| t.rows()).sum::<usize>();
        let has_tasks = !self.tasks.is_empty() || !problem.tasks().is_empty();
        s.col_of.clear();
        s.col_of.resize(model.nv(), NO_COLUMN);
        s.cols.clear();
        for (c, &v) in cols.iter().enumerate() {
            s.col_of[v] = c;
            s.cols.push(v);
        }
        if s.jac.shape() != (m, n) {
            s.jac = na::DMatrix::zeros(m, n);
        }
        s.e.clear();
        s.e.resize(m, 0.0);
        for buf in [&mut s.grad, &mut s.a] {
            buf.clear();
            buf.resize(n, 0.0);
        }
        s.step.resize(m, n);
        s.moved.clear();
        s.moved.resize(model.nv(), 0.0);
        s.v.clear();
        s.v.resize(model.nv(), 0.0);
        s.q_trial.clear();
        s.q_trial.extend_from_slice(q);
        // Rows of each goal, and the levels present.
        s.rows_of_level.clear();
        {
            let mut row = 0;
            for g in problem.goals() {
                s.rows_of_level.push((row, g.rows(), g.priority));
                row += g.rows();
            }
            let problem_tasks = problem.tasks().iter().map(|t| t.as_task());
            for t in self.tasks.iter().map(|t| t.as_ref()).chain(problem_tasks) {
                s.rows_of_level.push((row, t.rows(), t.priority()));
                row += t.rows();
            }
        }
        let levels = {
            let max = s.rows_of_level.iter().map(|r| r.2).max().unwrap_or(0);
            let min = s.rows_of_level.iter().map(|r| r.2).min().unwrap_or(0);
            (min, max)
        };
        forward_kinematics(model, q, ws);
        let world_from_base: Iso3 = ws.frame_pose(model, problem.base());
        problem.place_anchor(model, q, ws, &world_from_base);
        let (mut pe, mut oe, _) = problem.start_errors(model, ws)?;
        stack(model, problem, &self.tasks, ws, q, s);
        let mut cost = cost_of(&s.e, &s.rows_of_level);
        s.best.reset(q, cost);
        s.best.reserve_window(opts.stall_window);
        s.escaper.begin(model, self.restart_seed);
        let mut lambda = match self.rule {
            StepRule::LevenbergMarquardt { lambda0 } => lambda0,
            _ => 0.0,
        };
        let mut status = None;
        let mut iterations = 0;
        // Relative cost decrease of the last step (tasks only); none yet.
        let mut last_decrease = Real::INFINITY;
        let mut rejections = 0;
        while iterations < opts.max_iterations {
            if problem.converged(pe, oe) && (!has_tasks || last_decrease <= self.task_tolerance) {
                status = Some(Status::Converged);
                break;
            }
            if let Some(b) = opts.time_budget
                && start.elapsed() >= b
            {
                status = Some(Status::TimedOut);
                break;
            }
            iterations += 1;
            let damping = match self.rule {
                StepRule::Dls { lambda } => lambda * lambda,
                StepRule::DlsAdaptive { gain, min, max } => {
                    let en = (2.0 * cost).sqrt();
                    (gain * en).clamp(min, max).powi(2)
                }
                StepRule::LevenbergMarquardt { .. } => lambda,
                _ => 0.0,
            };
            self.compute_step(model, problem, q, m, n, damping, levels);
            let s = &mut self.s;
            // No step at all while the goals are not met: the gradient vanishes (a straight chain
            // pulled along itself, joints pinned at their stops). Waiting for the stall window
            // would only repeat the same pose.
            let frozen =
                s.step.dq[..n].iter().all(|x| x.abs() <= 1e-14) && !problem.converged(pe, oe);
            // Line search / acceptance.
            let mut scale = 1.0;
            let accepted = loop {
                apply_step(
                    model,
                    problem,
                    q,
                    &mut s.q_trial,
                    &mut s.v,
                    &s.step.dq,
                    cols,
                    scale,
                );
                if problem.limits.velocity().is_some() {
                    keep_velocity(model, problem, &s.q_start, &mut s.q_trial, cols, &mut s.tmp);
                }
                forward_kinematics(model, &s.q_trial, ws);
                problem.place_anchor(model, &mut s.q_trial, ws, &world_from_base);
                stack_into(
                    model, problem, ws, &s.q_trial, &s.col_of, &mut s.jac, &mut s.e,
                );
                stack_tasks(
                    model,
                    problem,
                    &self.tasks,
                    ws,
                    &s.q_trial,
                    &s.col_of,
                    &mut s.jac,
                    &mut s.e,
                );
                let new_cost = cost_of(&s.e, &s.rows_of_level);
                match self.rule {
                    StepRule::LevenbergMarquardt { .. } => {
                        if new_cost < cost {
                            lambda = (lambda / 10.0).max(1e-9);
                            break true;
                        }
                        lambda = (lambda * 10.0).min(1e9);
                        break false;
                    }
                    StepRule::GaussNewton | StepRule::GradientDescent { .. } => {
                        // Armijo on the cost.
                        if new_cost < cost || scale < 1e-6 {
                            break new_cost < cost;
                        }
                        scale *= 0.5;
                    }
                    _ => break true,
                }
            };
            let s = &mut self.s;
            if accepted {
                rejections = 0;
                q.copy_from_slice(&s.q_trial);
                let new_cost = cost_of(&s.e, &s.rows_of_level);
                last_decrease = (cost - new_cost) / cost.max(Real::MIN_POSITIVE);
                cost = new_cost;
                let errs = problem.errors(model, ws);
                pe = errs.0;
                oe = errs.1;
                s.best.offer(q, cost);
            } else {
                // Levenberg-Marquardt retries with more damping; after four rejections in a row
                // (damping up 10^4) the cost is taken as settled, like any other rule's rejection.
                rejections += 1;
                if !matches!(self.rule, StepRule::LevenbergMarquardt { .. }) || rejections >= 4 {
                    last_decrease = 0.0;
                }
                // Restore FK and stack of the current q.
                forward_kinematics(model, q, ws);
                problem.place_anchor(model, q, ws, &world_from_base);
                stack(model, problem, &self.tasks, ws, q, s);
            }
            // A rejected LM step is not progress lost: judge stalls on accepted steps only, but
            // a run of rejections that raised the damping by 10^10 is a stall too.
            let lm = matches!(self.rule, StepRule::LevenbergMarquardt { .. });
            let judged = accepted || !lm;
            let stalled = frozen
                || (lm && rejections >= 10)
                || (judged && s.best.stalled(opts.stall_window, opts.stall_ratio))
                || (judged && s.escaper.pinned_and_slow(model, problem, q, &s.best));
            if stalled && !problem.converged(pe, oe) {
                if s.escaper.count >= self.escapes || problem.any_unreachable(model, ws) {
                    status = Some(Status::Stalled);
                    break;
                }
                // Escape: from the best pose, bend the chains of the goals not met a little and
                // move the joints pinned at a stop back into their range, then go on.
                s.escaper.escape(model, problem, ws, q, &s.best);
                if problem.limits.velocity().is_some() {
                    keep_velocity(model, problem, &s.q_start, q, cols, &mut s.tmp);
                    forward_kinematics(model, q, ws);
                }
                problem.place_anchor(model, q, ws, &world_from_base);
                stack(model, problem, &self.tasks, ws, q, s);
                cost = cost_of(&s.e, &s.rows_of_level);
                s.best.offer(q, cost);
                s.best.clear_history();
                let errs = problem.errors(model, ws);
                pe = errs.0;
                oe = errs.1;
                lambda = match self.rule {
                    StepRule::LevenbergMarquardt { lambda0 } => lambda0,
                    _ => 0.0,
                };
                rejections = 0;
                last_decrease = Real::INFINITY;
            }
        }
        let s = &mut self.s;
        // The goals come first: a pose that meets them is kept over the lowest weighted cost seen
        // (with priority levels, a lower level's large cost can outweigh a goal missed earlier).
        if status != Some(Status::Converged) {
            q.copy_from_slice(&s.best.q);
        }
        forward_kinematics(model, q, ws);
        let (status, pe, oe) = problem.classify(model, ws, status.unwrap_or(Status::MaxIterations));
        Ok(SolveReport {
            status,
            iterations,
            position_error: pe,
            orientation_error: oe,
            time: start.elapsed(),
            escapes: s.escaper.count,
        })
    }
}

fn check_rule(rule: &StepRule) -> Result<(), SolveError> {
    let bad = |what: &str| {
        Err(SolveError::BadOption {
            name: "step rule",
            what: what.to_string(),
        })
    };
    match *rule {
        StepRule::Dls { lambda } if !(lambda.is_finite() && lambda > 0.0) => {
            bad("dls damping must be > 0")
        }
        StepRule::DlsAdaptive { gain, min, max }
            if !(gain.is_finite() && min > 0.0 && max >= min && max.is_finite()) =>
        {
            bad("adaptive damping needs gain finite and 0 < min <= max")
        }
        StepRule::Sdls { gamma_max } if !(gamma_max.is_finite() && gamma_max > 0.0) => {
            bad("sdls gamma_max must be > 0")
        }
        StepRule::LevenbergMarquardt { lambda0 } if !(lambda0.is_finite() && lambda0 > 0.0) => {
            bad("lm lambda0 must be > 0")
        }
        StepRule::Pseudoinverse { cutoff } if !(cutoff.is_finite() && cutoff >= 0.0) => {
            bad("pinv cutoff must be >= 0")
        }
        StepRule::GradientDescent { rate } if !(rate.is_finite() && rate > 0.0) => {
            bad("gd rate must be > 0")
        }
        _ => Ok(()),
    }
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
    model.integrate(q, v, q_out);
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
    model.difference(q_start, q, tmp);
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
                let r = crate::config::quat_at(q_start, qi)
                    * crate::math::exp_so3(&crate::math::Vec3::new(d[0], d[1], d[2]));
                crate::config::set_quat(q, qi, &r);
            }
            JointKind::Free => {
                for a in 0..3 {
                    q[qi + a] = q_start[qi + a] + d[a];
                }
                let r = crate::config::quat_at(q_start, qi + 3)
                    * crate::math::exp_so3(&crate::math::Vec3::new(d[3], d[4], d[5]));
                crate::config::set_quat(q, qi + 3, &r);
            }
            JointKind::Fixed => {}
        }
    }
    if problem.limits.configuration {
        model.clamp_to_limits_dofs(q, cols);
    }
}

impl Differential {
    /// The step into `s.step.dq`: the box from the limits, the engine's step within it, then the
    /// null-space objectives.
    #[allow(clippy::too_many_arguments)]
    fn compute_step(
        &mut self,
        model: &Model,
        problem: &Problem,
        q: &[Real],
        m: usize,
        n: usize,
        damping: Real,
        levels: (u8, u8),
    ) {
        let s = &mut self.s;
        if problem.limits.velocity().is_some() {
            model.difference(&s.q_start, q, &mut s.moved);
        }
        for c in 0..n {
            let v = s.cols[c];
            let (lo, hi) = problem.limits.step_bounds(model, q, v, s.moved[v]);
            s.step.lo[c] = lo;
            s.step.hi[c] = hi;
        }
        let damping = if levels.0 == levels.1 {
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
            m,
            n,
            damping,
            rows_of_level: &s.rows_of_level,
            levels,
            max_step: self.max_step,
        });
        if !self.secondary.is_empty() {
            null_space_secondary(model, q, &self.secondary, s, m, n);
        }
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
        model.difference(rest, q, &mut s.tmp);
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
    let r = thin_svd(&s.step.jw, m, n, &mut s.u, &mut s.vt, &mut s.sv, &mut s.tmp);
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

impl Model {
    /// Clamps only the joints owning the given tangent indices to their limits.
    pub(crate) fn clamp_to_limits_dofs(&self, q: &mut [Real], dofs: &[usize]) {
        let mut last = usize::MAX;
        for &v in dofs {
            let j = self.joint_of_dof(v);
            if j != last {
                self.clamp_joint(&self.joints()[j], q);
                last = j;
            }
        }
    }
    /// The joint owning tangent index `v`.
    pub(crate) fn joint_of_dof(&self, v: usize) -> usize {
        // Joints are in v order: binary search on v_index.
        let js = self.joints();
        let mut lo = 0;
        let mut hi = js.len();
        while hi - lo > 1 {
            let mid = (lo + hi) / 2;
            if js[mid].v_index <= v {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        // Skip fixed joints sharing the same v_index.
        while lo + 1 < js.len() && js[lo + 1].v_index <= v {
            lo += 1;
        }
        while js[lo].kind.nv() == 0 || v >= js[lo].v_index + js[lo].kind.nv() {
            lo -= 1;
        }
        lo
    }
    /// Step bounds that keep the one-DOF joint of tangent index `v` within its range.
    pub(crate) fn step_bounds(&self, q: &[Real], v: usize) -> (Real, Real) {
        match self.range_of_dof(q, v) {
            Some((lo, hi, x)) => (lo - x, hi - x),
            None => (Real::NEG_INFINITY, Real::INFINITY),
        }
    }
    /// (lower, upper, value) of a limited one-DOF joint's coordinate.
    pub(crate) fn range_of_dof(&self, q: &[Real], v: usize) -> Option<(Real, Real, Real)> {
        let j = &self.joints()[self.joint_of_dof(v)];
        match (&j.kind, &j.limit) {
            (
                JointKind::Revolute { .. } | JointKind::Prismatic { .. },
                JointLimit::Range { lower, upper },
            ) => Some((*lower, *upper, q[j.q_index])),
            _ => None,
        }
    }
}
