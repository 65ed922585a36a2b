//! Goal residuals and their Jacobians three ways: dual numbers, finite differences and the
//! analytic rows, and the largest disagreement among them.

use super::fk::*;
use super::so3::*;
use super::{Dual, Scalar};
use crate::kinematics::{self, KinematicsError, Workspace};
use crate::math::{Iso3, Real, Vec3};
use crate::model::{Model, ModelError};
use crate::solver::Problem;
use crate::task::goal::{Goal, Target};
use crate::task::{self, NO_COLUMN};
use nalgebra as na;

/// The goal's weighted residual `f(q)` (length [`Goal::rows`]) for the joint poses `world`, the
/// generic twin of [`crate::task::goal_residual`]: `w_p (p - p_t)`, `w_o log(R R_t^T)`, both,
/// or `w_o (R a - d)` with `d` the unit direction to the aim point. `world` not of the model's
/// joint count ([`KinematicsError::Workspace`]) or a goal on a frame that is not the model's
/// ([`KinematicsError::Model`]) is refused.
pub fn goal_residual<T: Scalar>(
    model: &Model,
    world: &[Pose<T>],
    goal: &Goal,
) -> Result<Vec<T>, KinematicsError> {
    frame_pose(model, world, goal.frame)?;
    Ok(goal_residual_at(model, world, goal))
}

/// [`goal_residual`] for joint poses and a goal of the model (checked by the caller).
pub(crate) fn goal_residual_at<T: Scalar>(model: &Model, world: &[Pose<T>], goal: &Goal) -> Vec<T> {
    let x = frame_pose_at(model, world, goal.frame);
    let p = x.translation;
    let (wp, wo) = (
        k::<T>(goal.position_weight),
        k::<T>(goal.orientation_weight),
    );
    let position = |t: &Vec3| vscale(&vsub(&p, &lift_vec(t)), wp);
    let orientation = |r: &na::UnitQuaternion<Real>| {
        let rt = Pose::<T>::from_iso(&Iso3::from_parts(na::Translation3::identity(), *r));
        vscale(
            &log_so3(&mat_mul(&x.rotation, &transpose(&rt.rotation))),
            wo,
        )
    };
    match goal.target {
        Target::Position(t) => position(&t).to_vec(),
        Target::Orientation(r) => orientation(&r).to_vec(),
        Target::Pose(t) => {
            let mut out = position(&t.translation.vector).to_vec();
            out.extend_from_slice(&orientation(&t.rotation));
            out
        }
        Target::Aim { axis, point } => {
            let a = mat_vec(&x.rotation, &lift_vec(&axis.normalize()));
            let d = vsub(&lift_vec(&point), &p);
            let n = dot(&d, &d).sqrt();
            let d = if n.re() > 1e-12 {
                vscale(&d, k::<T>(1.0) / n)
            } else {
                a
            };
            vscale(&vsub(&a, &d), wo).to_vec()
        }
    }
}

/// The Jacobian of goal `goal` of `problem` at `q` (unit quaternions) by dual numbers:
/// `goal.rows()` rows, one column per entry of [`Problem::dofs`] in that order. Column `c` is
/// the `eps` part of the residual at `q ⊕ (t e_k)`, `k = dofs[c]`, `t = 0 + 1 ε`, with the base
/// held by [`anchor_base`] when the goal's chain runs up through the hierarchy. Independent of
/// [`crate::kinematics`]; allocates.
pub fn goal_jacobian_autodiff(
    model: &Model,
    problem: &Problem,
    goal: usize,
    q: &[Real],
) -> Result<na::DMatrix<Real>, KinematicsError> {
    check_goal_input(model, problem, goal, q)?;
    let g = &problem.goals()[goal];
    let chain = &problem.chains()[goal];
    let dofs = problem.dofs();
    let zero = vec![0.0; model.nv()];
    let world0 = forward_kinematics_at(model, &integrate_motions_at(model, q, &zero));
    let base0 = frame_pose_at(model, &world0, problem.base());
    let base = Pose {
        rotation: base0.rotation.map(|r| r.map(Dual::constant)),
        translation: base0.translation.map(Dual::constant),
    };
    let mut out = na::DMatrix::zeros(g.rows(), dofs.len());
    let mut v = vec![Dual::constant(0.0); model.nv()];
    for (c, &vi) in dofs.iter().enumerate() {
        v[vi] = Dual::variable(0.0);
        let mut motions = integrate_motions_at(model, q, &v);
        v[vi] = Dual::constant(0.0);
        let mut world = forward_kinematics_at(model, &motions);
        anchor_base_trusted(model, &mut motions, &mut world, chain, &base);
        for (r, e) in goal_residual_at(model, &world, g).iter().enumerate() {
            out[(r, c)] = e.eps;
        }
    }
    Ok(out)
}

/// The Jacobian of goal `goal` of `problem` at `q` by central finite differences of
/// [`crate::task::goal_residual`] (same layout as [`goal_jacobian_autodiff`]): each column steps
/// one tangent coordinate by `±h` through [`Model::integrate`], with the base held by
/// [`crate::kinematics::anchor_base`]. Allocates; for checks.
pub fn goal_jacobian_fd(
    model: &Model,
    problem: &Problem,
    goal: usize,
    q: &[Real],
    h: Real,
) -> Result<na::DMatrix<Real>, KinematicsError> {
    check_goal_input(model, problem, goal, q)?;
    let g = &problem.goals()[goal];
    let chain = &problem.chains()[goal];
    let cols = problem.dofs();
    let mut out = na::DMatrix::zeros(g.rows(), cols.len());
    let mut ws = Workspace::new(model);
    kinematics::fk_trusted(model, q, &mut ws);
    let base = ws.frame_pose_at(model, problem.base());
    let mut qp = q.to_vec();
    let mut v = vec![0.0; model.nv()];
    let mut rp = [0.0; 6];
    let mut rm = [0.0; 6];
    for (c, &vi) in cols.iter().enumerate() {
        for (sign, r) in [(1.0, &mut rp), (-1.0, &mut rm)] {
            v[vi] = sign * h;
            model.integrate_at(q, &v, &mut qp);
            kinematics::fk_trusted(model, &qp, &mut ws);
            kinematics::anchor_base_trusted(model, &mut qp, &mut ws, chain, &base);
            task::goal_residual_at(model, &ws, g, r);
        }
        v[vi] = 0.0;
        for r in 0..g.rows() {
            out[(r, c)] = (rp[r] - rm[r]) / (2.0 * h);
        }
    }
    Ok(out)
}

/// The analytic Jacobian of goal `goal` of `problem` at `q` from [`crate::task::goal_jacobian`]
/// (same layout as [`goal_jacobian_autodiff`]). Allocates.
pub fn goal_jacobian_analytic(
    model: &Model,
    problem: &Problem,
    goal: usize,
    q: &[Real],
) -> Result<na::DMatrix<Real>, KinematicsError> {
    check_goal_input(model, problem, goal, q)?;
    let g = &problem.goals()[goal];
    let mut ws = Workspace::new(model);
    kinematics::fk_trusted(model, q, &mut ws);
    let mut col_of = vec![NO_COLUMN; model.nv()];
    for (c, &v) in problem.dofs().iter().enumerate() {
        col_of[v] = c;
    }
    let mut j = na::DMatrix::zeros(g.rows(), problem.dofs().len());
    task::goal_jacobian_at(
        model,
        &ws,
        q,
        g,
        &problem.chains()[goal],
        &col_of,
        &mut j,
        0,
    );
    Ok(j)
}

/// The finite-difference step [`max_jacobian_difference`] uses (tangent units: rad or model
/// units).
pub const FD_STEP: Real = 1e-6;

/// The largest absolute difference between any two of the three Jacobians (analytic, central
/// finite differences with step [`FD_STEP`], dual numbers) of every goal of `problem` at `q`
/// (unit quaternions). Small (about 1e-8 for unit-sized models) when the analytic Jacobian is
/// right; finite differences limit the agreement. Refuses what the three Jacobians refuse.
pub fn max_jacobian_difference(
    model: &Model,
    problem: &Problem,
    q: &[Real],
) -> Result<Real, KinematicsError> {
    let mut worst: Real = 0.0;
    for goal in 0..problem.goals().len() {
        let a = goal_jacobian_analytic(model, problem, goal, q)?;
        let f = goal_jacobian_fd(model, problem, goal, q, FD_STEP)?;
        let d = goal_jacobian_autodiff(model, problem, goal, q)?;
        for (x, y) in [(&a, &f), (&a, &d), (&f, &d)] {
            worst = worst.max((x - y).abs().max());
        }
    }
    Ok(worst)
}

/// Checks what the goal Jacobians read: the length of `q` ([`KinematicsError::Config`]), the
/// goal index ([`KinematicsError::Goal`]), and that the problem's base, the goal's frame and
/// chain and the problem's tangent indices are the model's ([`KinematicsError::Model`]: a
/// problem made for another model).
fn check_goal_input(
    model: &Model,
    problem: &Problem,
    goal: usize,
    q: &[Real],
) -> Result<(), KinematicsError> {
    model.check_q(q)?;
    let count = problem.goals().len();
    let (Some(g), Some(chain)) = (problem.goals().get(goal), problem.chains().get(goal)) else {
        return Err(KinematicsError::Goal { index: goal, count });
    };
    model.frame_info(problem.base())?;
    model.frame_info(g.frame)?;
    chain.check(model)?;
    let nv = model.nv();
    if let Some(&index) = problem.dofs().iter().find(|&&v| v >= nv) {
        return Err(ModelError::OutOfRange {
            what: "tangent coordinate",
            index,
            count: nv,
        }
        .into());
    }
    Ok(())
}
