//! Goal residuals and their exact Jacobians, the rows every differential solver stacks.
//!
//! Each goal is a task `f(q)` that is zero when it is met, weighted by its
//! [`Goal::position_weight`] / [`Goal::orientation_weight`]:
//!
//! | target | rows | `f(q)` |
//! |---|---|---|
//! | position | 3 | `w_p (p(q) - p_target)` [model units] |
//! | orientation | 3 | `w_o log(R(q) R_target^T)` (world frame) [rad] |
//! | pose | 6 | both |
//! | aim | 3 | `w_o (R(q) a - d)`, `d` the unit direction from the frame to the point |
//!
//! Jacobians are exact derivatives with respect to the tangent coordinates (the orientation
//! rows carry the inverse left Jacobian of SO(3)), so they agree with finite differences and
//! dual numbers everywhere away from rotation angles of pi.

mod closure;
pub mod goal;
mod pull;
mod relative;
mod step_path;
pub use closure::{Closure, ClosureError, ClosureKind, ClosurePart};
pub use pull::{Damping, Posture, PullError};
pub use relative::{Relative, RelativeError, RelativeTarget};
pub use step_path::StepPath;

use crate::kinematics::{KinematicsError, Workspace, joint_columns_at};
use crate::math::{Mat3, Real, log_so3, so3_left_jacobian_inv};
use crate::model::{Chain, Direction, Model};
use goal::{Goal, Target};
use nalgebra as na;

/// Marks a tangent index that has no column in a stacked Jacobian.
pub const NO_COLUMN: usize = usize::MAX;

/// Writes the goal's weighted residual `f(q)` into `out[..goal.rows()]`. Call after forward
/// kinematics. A workspace of another model, a goal on a frame that is not the model's or an
/// `out` shorter than [`Goal::rows`] ([`KinematicsError::Buffer`]) is refused (nothing is
/// written).
pub fn goal_residual(
    model: &Model,
    ws: &Workspace,
    goal: &Goal,
    out: &mut [Real],
) -> Result<(), KinematicsError> {
    ws.check(model)?;
    model.frame_info(goal.frame)?;
    check_buffer("residual", goal.rows(), out.len())?;
    goal_residual_at(model, ws, goal, out);
    Ok(())
}

/// Refuses a buffer of `found` entries where `needed` are written.
fn check_buffer(what: &'static str, needed: usize, found: usize) -> Result<(), KinematicsError> {
    if found >= needed {
        Ok(())
    } else {
        Err(KinematicsError::Buffer {
            what,
            needed,
            found,
        })
    }
}

/// [`goal_residual`] for a workspace, goal and buffer of the model (the solvers' loops).
#[inline]
pub(crate) fn goal_residual_at(model: &Model, ws: &Workspace, goal: &Goal, out: &mut [Real]) {
    let x = ws.frame_pose_at(model, goal.frame);
    let p = x.translation.vector;
    let (wp, wo) = (goal.position_weight, goal.orientation_weight);
    match goal.target {
        Target::Position(t) => out[..3].copy_from_slice((wp * (p - t)).as_slice()),
        Target::Orientation(r) => {
            out[..3].copy_from_slice((wo * log_so3(&(x.rotation * r.inverse()))).as_slice())
        }
        Target::Pose(t) => {
            out[..3].copy_from_slice((wp * (p - t.translation.vector)).as_slice());
            out[3..6]
                .copy_from_slice((wo * log_so3(&(x.rotation * t.rotation.inverse()))).as_slice());
        }
        Target::Aim { axis, point } => {
            let a = x.rotation * axis.normalize();
            let d = point - p;
            let n = d.norm();
            let d = if n > 1e-12 { d / n } else { a };
            out[..3].copy_from_slice((wo * (a - d)).as_slice());
        }
    }
    if !goal.axes.is_all() {
        let mask = goal.axes.row_mask(&goal.target);
        for (x, m) in out[..goal.rows()].iter_mut().zip(mask) {
            *x *= m;
        }
    }
}

/// Writes the goal's weighted Jacobian rows into `jac` at rows `row ..row + goal.rows()`, columns
/// `col_of[v_index]` (tangent indices mapped to [`NO_COLUMN`] are skipped). Only the chain's
/// columns are written: zero the block first. Call after forward kinematics. Refused as an
/// error (nothing is written): a `q` of the wrong length, a workspace of another model, a goal
/// frame or chain that is not the model's, a `col_of` other than one entry per tangent
/// coordinate, and a `jac` without the rows `row .. row + goal.rows()` or a column `col_of`
/// names ([`KinematicsError::Buffer`]).
#[allow(clippy::too_many_arguments)]
pub fn goal_jacobian(
    model: &Model,
    ws: &Workspace,
    q: &[Real],
    goal: &Goal,
    chain: &Chain,
    col_of: &[usize],
    jac: &mut na::DMatrix<Real>,
    row: usize,
) -> Result<(), KinematicsError> {
    model.check_q(q)?;
    ws.check(model)?;
    model.frame_info(goal.frame)?;
    chain.check(model)?;
    if col_of.len() != model.nv() {
        return Err(KinematicsError::Buffer {
            what: "column map (one entry per tangent coordinate)",
            needed: model.nv(),
            found: col_of.len(),
        });
    }
    check_buffer(
        "Jacobian's rows",
        row.saturating_add(goal.rows()),
        jac.nrows(),
    )?;
    if let Some(&c) = col_of.iter().filter(|&&c| c != NO_COLUMN).max() {
        check_buffer("Jacobian's columns", c.saturating_add(1), jac.ncols())?;
    }
    goal_jacobian_at(model, ws, q, goal, chain, col_of, jac, row);
    Ok(())
}

/// [`goal_jacobian`] for inputs of the model, sized by the solver (its loops).
#[allow(clippy::too_many_arguments)]
#[inline]
pub(crate) fn goal_jacobian_at(
    model: &Model,
    ws: &Workspace,
    q: &[Real],
    goal: &Goal,
    chain: &Chain,
    col_of: &[usize],
    jac: &mut na::DMatrix<Real>,
    row: usize,
) {
    let x = ws.frame_pose_at(model, goal.frame);
    let p = x.translation.vector;
    let (wp, wo) = (goal.position_weight, goal.orientation_weight);
    // Per-kind transform of the geometric columns (lin, ang) into task columns.
    enum Rows {
        Position,
        Orientation(Mat3),
        Pose(Mat3),
        Aim(Mat3, Mat3),
    }
    let rows = match goal.target {
        Target::Position(_) => Rows::Position,
        Target::Orientation(r) => {
            Rows::Orientation(so3_left_jacobian_inv(&log_so3(&(x.rotation * r.inverse()))))
        }
        Target::Pose(t) => Rows::Pose(so3_left_jacobian_inv(&log_so3(
            &(x.rotation * t.rotation.inverse()),
        ))),
        Target::Aim { axis, point } => {
            let a = x.rotation * axis.normalize();
            let d = point - p;
            let n = d.norm();
            let dl = if n > 1e-12 {
                let d = d / n;
                (Mat3::identity() - d * d.transpose()) / n
            } else {
                Mat3::zeros()
            };
            Rows::Aim(-a.cross_matrix(), dl)
        }
    };
    for cj in &chain.joints {
        let s = if cj.dir == Direction::Up { -1.0 } else { 1.0 };
        let v0 = model.joint_at(cj.joint).v_index;
        joint_columns_at(model, ws, q, cj.joint, &p, |k, lin, ang| {
            let c = col_of[v0 + k];
            if c == NO_COLUMN {
                return;
            }
            let (lin, ang) = (lin * s, ang * s);
            match &rows {
                Rows::Position => jac.fixed_view_mut::<3, 1>(row, c).copy_from(&(wp * lin)),
                Rows::Orientation(m) => jac
                    .fixed_view_mut::<3, 1>(row, c)
                    .copy_from(&(wo * (m * ang))),
                Rows::Pose(m) => {
                    jac.fixed_view_mut::<3, 1>(row, c).copy_from(&(wp * lin));
                    jac.fixed_view_mut::<3, 1>(row + 3, c)
                        .copy_from(&(wo * (m * ang)));
                }
                Rows::Aim(ma, ml) => jac
                    .fixed_view_mut::<3, 1>(row, c)
                    .copy_from(&(wo * (ma * ang + ml * lin))),
            }
        });
    }
    if !goal.axes.is_all() {
        // The rows of free axes are zero (written over the whole block: it was zeroed before).
        let mask = goal.axes.row_mask(&goal.target);
        for (r, &m) in mask[..goal.rows()].iter().enumerate() {
            if m == 0.0 {
                jac.row_mut(row + r).fill(0.0);
            }
        }
    }
}

/// A residual task beyond the goals, stacked by the differential solvers after the goals: a
/// pose prior, a posture term, a closed-loop constraint. It gives `rows()` weighted residual
/// values `e` (zero when satisfied) and their Jacobian with respect to the tangent coordinates,
/// written at columns `col_of[v_index]` (skip [`NO_COLUMN`]).
pub trait Task: Send + Sync {
    /// Number of residual rows.
    fn rows(&self) -> usize;
    /// Priority level (0 = with the first goals; higher = in their null space). Default 0.
    fn priority(&self) -> u8 {
        0
    }
    /// Whether the task can be evaluated on `model` (a task bound to one model's joints says
    /// no to another's); solvers refuse a problem with a task that does not fit. Default true.
    fn fits(&self, _model: &Model) -> bool {
        true
    }
    /// Writes the residual into `e` (length `rows()`) and the Jacobian rows into `jac`
    /// (`rows()` x problem columns, zeroed before the call). Forward kinematics is current.
    fn evaluate(
        &self,
        model: &Model,
        ws: &Workspace,
        q: &[Real],
        col_of: &[usize],
        e: &mut [Real],
        jac: &mut na::DMatrixViewMut<Real>,
    );
    /// The task's own form of its part of the Levenberg-Marquardt normal equations, when it has
    /// one that is cheaper than `J^T J` from its rows (the pose prior's). A solver on
    /// Levenberg-Marquardt with every goal and task on one level then adds these blocks to the
    /// goals' and leaves the task's rows out. Default none.
    fn normal_equations(&self) -> Option<&dyn NormalEquations> {
        None
    }
    /// The task's hard inequality constraints, when it has some (self-collision's capsule
    /// distances): kept by the step of every rule and level and by the trial's guard (see
    /// [`Inequalities`]). Default none.
    fn inequalities(&self) -> Option<&dyn Inequalities> {
        None
    }
}

/// Hard inequality constraints `c_k(q) >= 0` of a task. The differential engine keeps each
/// step within the box of the limits *and* the linearised constraints
/// `c_k + grad c_k . dq >= buffer_k` of those the task calls near ([`Inequalities::linearise`]):
/// DLS and Levenberg-Marquardt on one priority level minimise their quadratic model there; the
/// other rules and priority levels, when their step does not meet them, take the nearest step
/// that does (in the metric of the rows' motion). A trial point where some `c_k < 0` (more than
/// at the start of the step) is shortened, and rejected when halving does not clear it
/// ([`Inequalities::probe`]); so is an escape from a stall. A step from a point where no
/// constraint is near is the box step alone.
pub trait Inequalities {
    /// Appends the near constraints at the current pose (forward kinematics current): for each,
    /// the lower bound of its linearised change, `buffer_k - c_k`, to `bounds`, and its gradient
    /// over the problem's `n` columns (by `col_of`, skipping [`NO_COLUMN`]) as `n` more entries
    /// of `grads`. Returns the most negative constraint value (0 when none is negative), as
    /// [`Inequalities::probe`].
    #[allow(clippy::too_many_arguments)]
    fn linearise(
        &self,
        model: &Model,
        ws: &Workspace,
        q: &[Real],
        col_of: &[usize],
        n: usize,
        bounds: &mut Vec<Real>,
        grads: &mut Vec<Real>,
    ) -> Real;
    /// At the current pose: the most negative constraint value (0 when none is negative), and
    /// whether some constraint is near (would be linearised).
    fn probe(&self, model: &Model, ws: &Workspace) -> (Real, bool);
    /// The most constraints [`Inequalities::linearise`] appends (the engine reserves room for
    /// them once, so the linearisation allocates nothing).
    fn max_count(&self) -> usize;
    /// Whether the constraints met at both ends of a trial step stay met along the straight
    /// path between them (forward kinematics of both ends in `path`): a trial that passes the
    /// end check is still shortened when this is `false`. `true` must be sound (no constraint
    /// went negative and back within the step, to the tolerance the implementation documents);
    /// `false` may be a false alarm. The default checks nothing more than the ends.
    fn path_clear(&self, model: &Model, path: &mut StepPath<'_>) -> bool {
        let _ = (model, path);
        true
    }
}

/// A task's part of the Gauss-Newton normal equations, formed directly (see
/// [`Task::normal_equations`]): the same model as its rows.
pub trait NormalEquations {
    /// The task's cost `0.5 |e|^2` at `q` (forward kinematics current).
    fn objective(&self, model: &Model, ws: &Workspace, q: &[Real]) -> Real;
    /// Adds `J^T J` to the lower triangle of `a` (`n x n`, column-major; the upper triangle is
    /// not read) and `J^T e` to `b` (`n`), columns by `col_of`; returns the cost `0.5 |e|^2`.
    #[allow(clippy::too_many_arguments)]
    fn add_normal_equations(
        &self,
        model: &Model,
        ws: &Workspace,
        q: &[Real],
        col_of: &[usize],
        n: usize,
        a: &mut [Real],
        b: &mut [Real],
    ) -> Real;
}

/// A task of a [`Problem`](crate::solver::Problem) beyond its goals: the built-in posture,
/// damping and relative tasks, or any other [`Task`] (the pose prior, a user's own).
#[derive(Clone)]
pub enum AnyTask {
    /// Pull toward a reference configuration.
    Posture(Posture),
    /// Damping toward the previous solution.
    Damping(Damping),
    /// Frame A held at a point or pose of frame B (a closed loop).
    Relative(Relative),
    /// Any other task, such as the pose prior ([`PriorTask`](crate::prior::PriorTask)).
    Other(std::sync::Arc<dyn Task>),
}

impl std::fmt::Debug for AnyTask {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            AnyTask::Posture(t) => t.fmt(f),
            AnyTask::Damping(t) => t.fmt(f),
            AnyTask::Relative(t) => t.fmt(f),
            AnyTask::Other(t) => write!(f, "Task({} rows, priority {})", t.rows(), t.priority()),
        }
    }
}

impl AnyTask {
    /// The task as the residual interface.
    pub fn as_task(&self) -> &dyn Task {
        match self {
            AnyTask::Posture(t) => t,
            AnyTask::Damping(t) => t,
            AnyTask::Relative(t) => t,
            AnyTask::Other(t) => t.as_ref(),
        }
    }
}

impl From<Posture> for AnyTask {
    fn from(t: Posture) -> Self {
        AnyTask::Posture(t)
    }
}
impl From<Damping> for AnyTask {
    fn from(t: Damping) -> Self {
        AnyTask::Damping(t)
    }
}
impl From<Relative> for AnyTask {
    fn from(t: Relative) -> Self {
        AnyTask::Relative(t)
    }
}
