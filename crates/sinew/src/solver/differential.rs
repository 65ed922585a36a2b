//! The differential (Jacobian) solvers: one iterate loop, step rules that differ.
//!
//! [`Differential`] holds the options and runs the one [engine](super::lm) over the model
//! backend ([`super::backend`]). Each iteration: forward kinematics, stack every goal's and
//! task's weighted residual `e` and Jacobian `J` (columns: the problem's DOFs), take one step
//! `dq` by the [`StepRule`] within the problem's [`Limits`](crate::limit::Limits) (an exact active-set
//! step on the box they give; priority levels one after another, each in the null space of the
//! levels before, by the same rule), add the secondary objectives in the null space of the goals
//! (scaled to stay within the box), integrate, re-anchor the base, check convergence and stall,
//! and keep the best pose. Goals and tasks of a higher priority level number act only in the
//! null space of the lower levels. With Levenberg-Marquardt on one level, a task with its own
//! normal-equation form (the pose prior) adds its blocks instead of its rows.

use super::backend::{ModelBackend, Scratch, all_tasks, keep_velocity};
use super::lm::{self, Accept, Damping, Settings};
use super::step::StepRule;
use super::{Problem, SolveError, SolveReport, Solver, Status};
use crate::kinematics::{Workspace, fk_trusted};
use crate::math::{Iso3, Real};
use crate::model::Model;
use crate::task::{NO_COLUMN, Task};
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
    pub(crate) fn is_empty(&self) -> bool {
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
    /// iterations count against the same `max_iterations`. 0 turns escapes off. With hard
    /// constraints ([`Task::inequalities`]) an escape's pose passes the guard of a step (no
    /// deeper than the best pose, the straight path from it clear), its perturbation halved up
    /// to three times until it does; else the solve stops at the best pose.
    pub escapes: usize,
    s: Scratch,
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
    /// Steps taken with some hard constraint ([`Task::inequalities`]) near, within them and the
    /// box (a rule's step projected onto them among them), and trials (an escape's pose among
    /// them) shortened or rejected because they violated one, over the solver's life.
    pub fn constrained_steps(&self) -> (usize, usize) {
        (self.s.constrained_steps, self.s.guarded_trials)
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

impl Solver for Differential {
    fn solve(
        &mut self,
        model: &Model,
        problem: &Problem,
        ws: &mut Workspace,
        q: &mut [Real],
    ) -> Result<SolveReport, SolveError> {
        self.solve_with(model, problem, ws, q, None)
    }
}

impl Differential {
    /// [`Solver::solve`] with one more task after [`tasks`](Self::tasks) (the prior solver's).
    pub(crate) fn solve_with(
        &mut self,
        model: &Model,
        problem: &Problem,
        ws: &mut Workspace,
        q: &mut [Real],
        extra: Option<&dyn Task>,
    ) -> Result<SolveReport, SolveError> {
        let start = Instant::now();
        // Velocity limits count from the pose the caller gave (within its ranges), over every
        // attempt.
        problem.validate(model, ws, q)?;
        if problem.limits.configuration {
            model.clamp_to_limits_dofs(q, problem.dofs());
        }
        self.s.q_start.clear();
        self.s.q_start.extend_from_slice(q);
        let mut report = self.solve_once(model, problem, ws, q, extra)?;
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
        let mut best_cost = problem.errors_at(model, ws).2;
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
            fk_trusted(model, &trial, ws);
            model.random_into_at(&mut rng, &mut draw);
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
                let e = problem.goal_error_at(model, ws, i);
                if e.position <= problem.options.position_tolerance
                    && e.orientation <= problem.options.orientation_tolerance
                {
                    continue;
                }
                for cj in &c.joints {
                    let j = model.joint_at(cj.joint);
                    // A free base joint keeps its held translation: only its rotation is drawn.
                    let from = if c.moves_dof_at(model, cj.joint, 0) {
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
            let r = match self.solve_once(model, problem, ws, &mut trial, extra) {
                Ok(r) => r,
                Err(e) => {
                    failed = Some(e);
                    break;
                }
            };
            let cost = problem.errors_at(model, ws).2;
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
        fk_trusted(model, q, ws);
        report.time = start.elapsed();
        Ok(report)
    }
}

impl Differential {
    /// The engine's damping and acceptance for the rule, with its settings for this problem.
    fn settings(&self, problem: &Problem, has_tasks: bool, start: Instant) -> Settings {
        let (damping, accept) = match self.rule {
            StepRule::Dls { lambda } => (Damping::Fixed(lambda * lambda), Accept::Always),
            StepRule::DlsAdaptive { gain, min, max } => {
                (Damping::Adaptive { gain, min, max }, Accept::Always)
            }
            StepRule::LevenbergMarquardt { lambda0 } => {
                (Damping::Marquardt { lambda0 }, Accept::Lower)
            }
            StepRule::GaussNewton | StepRule::GradientDescent { .. } => {
                (Damping::None, Accept::Backtrack)
            }
            StepRule::Transpose | StepRule::Pseudoinverse { .. } | StepRule::Sdls { .. } => {
                (Damping::None, Accept::Always)
            }
        };
        Settings {
            damping,
            accept,
            max_iterations: problem.options.max_iterations,
            deadline: problem
                .options
                .time_budget
                .and_then(|b| start.checked_add(b)),
            clock_every: 1,
            task_tolerance: if has_tasks {
                self.task_tolerance
            } else {
                Real::INFINITY
            },
            // Ten rejections in a row (the damping up 10^10) are a stall.
            max_rejections: if accept == Accept::Lower {
                10
            } else {
                usize::MAX
            },
        }
    }

    /// One solve from `q`, without restarts.
    fn solve_once(
        &mut self,
        model: &Model,
        problem: &Problem,
        ws: &mut Workspace,
        q: &mut [Real],
        extra: Option<&dyn Task>,
    ) -> Result<SolveReport, SolveError> {
        // `q` was validated and put within its ranges by `solve` (a restart's draw is within
        // them too).
        let start = Instant::now();
        check_rule(&self.rule)?;
        if let Some(t) = all_tasks(&self.tasks, extra, problem).find(|t| !t.fits(model)) {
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
        let has_tasks = !self.tasks.is_empty() || extra.is_some() || !problem.tasks().is_empty();
        let hard = all_tasks(&self.tasks, extra, problem).any(|t| t.inequalities().is_some());
        let hard_rows: usize = all_tasks(&self.tasks, extra, problem)
            .filter_map(|t| t.inequalities())
            .map(|c| c.max_count())
            .sum();
        let levels = {
            let all = || {
                let goal_levels = problem.goals().iter().map(|g| g.priority);
                goal_levels.chain(all_tasks(&self.tasks, extra, problem).map(|t| t.priority()))
            };
            (all().min().unwrap_or(0), all().max().unwrap_or(0))
        };
        // Levenberg-Marquardt on one level takes the normal-equation blocks of the tasks that
        // form their own (the pose prior) instead of their rows.
        let normal = matches!(self.rule, StepRule::LevenbergMarquardt { .. })
            && levels.0 == levels.1
            && self.secondary.is_empty()
            && all_tasks(&self.tasks, extra, problem).any(|t| t.normal_equations().is_some());
        let s = &mut self.s;
        // Column layout: the problem's DOFs in model order.
        let cols = problem.dofs();
        let n = cols.len();
        s.col_of.clear();
        s.col_of.resize(model.nv(), NO_COLUMN);
        s.cols.clear();
        for (c, &v) in cols.iter().enumerate() {
            s.col_of[v] = c;
            s.cols.push(v);
        }
        // Rows of each goal and each task with rows.
        s.rows_of_level.clear();
        let mut m = 0;
        for g in problem.goals() {
            s.rows_of_level.push((m, g.rows(), g.priority));
            m += g.rows();
        }
        for t in all_tasks(&self.tasks, extra, problem) {
            if !(normal && t.normal_equations().is_some()) {
                s.rows_of_level.push((m, t.rows(), t.priority()));
                m += t.rows();
            }
        }
        if s.jac.shape() != (m, n) {
            s.jac = na::DMatrix::zeros(m, n);
        }
        s.e.clear();
        s.e.resize(m, 0.0);
        if s.held_jac.shape() != (m, n) {
            s.held_jac = na::DMatrix::zeros(m, n);
        }
        s.held_e.clear();
        s.held_e.resize(m, 0.0);
        s.held_joints.clear();
        s.held_joints
            .resize(ws.world_from_joint.len(), Iso3::identity());
        s.path_joints.clear();
        s.path_joints
            .resize(ws.world_from_joint.len(), Iso3::identity());
        s.path_q.clear();
        s.path_q.extend_from_slice(q);
        for buf in [&mut s.grad, &mut s.a, &mut s.nb] {
            buf.clear();
            buf.resize(n, 0.0);
        }
        s.na.clear();
        s.na.resize(n * n, 0.0);
        s.nz.clear();
        s.nz.reserve(n);
        s.step.resize(m, n);
        // Room for every hard constraint's linearisation (reserved once).
        s.ineq_h.clear();
        s.ineq_h.reserve(hard_rows);
        s.ineq_g.clear();
        s.ineq_g.reserve(hard_rows * n);
        for buf in [&mut s.moved, &mut s.v, &mut s.path_v, &mut s.escape_v] {
            buf.clear();
            buf.resize(model.nv(), 0.0);
        }
        s.q_trial.clear();
        s.q_trial.extend_from_slice(q);
        fk_trusted(model, q, ws);
        let world_from_base: Iso3 = ws.frame_pose_at(model, problem.base());
        problem.place_anchor_at(model, q, ws, &world_from_base);
        let (pe, oe, _) = problem.start_errors_at(model, ws)?;
        s.escaper.begin(model, self.restart_seed);
        let settings = self.settings(problem, has_tasks, start);
        let mut b = ModelBackend {
            model,
            problem,
            ws,
            q,
            tasks: &self.tasks,
            extra,
            secondary: &self.secondary,
            rule: self.rule,
            max_step: self.max_step,
            escapes: self.escapes,
            s: &mut self.s,
            world_from_base,
            m,
            n,
            levels,
            normal,
            pe,
            oe,
            frozen: false,
            trial_pending: false,
            hard,
        };
        let cost = b.stack_current();
        b.s.probe_now = if hard { b.probe_hard() } else { (0.0, false) };
        b.s.best.reset(b.q, cost);
        b.s.best.reserve_window(problem.options.stall_window);
        let out = lm::run(&mut b, &settings, cost);
        let s = &mut self.s;
        // The goals come first: a pose that meets them is kept over the lowest weighted cost seen
        // (with priority levels, a lower level's large cost can outweigh a goal missed earlier).
        if out.status != Some(Status::Converged) {
            q.copy_from_slice(&s.best.q);
        }
        fk_trusted(model, q, ws);
        let (status, pe, oe) =
            problem.classify_at(model, ws, out.status.unwrap_or(Status::MaxIterations));
        Ok(SolveReport {
            status,
            iterations: out.iterations,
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
