//! The relative task: frame A held at a point, or a pose, expressed in frame B. A closed loop
//! (both hands on one bar, a foot on a moving platform, a four-bar linkage) is such a task.
//!
//! | target | rows | residual |
//! |---|---|---|
//! | point `p` (B's coordinates) | 3 | `w_p (p_A - X_B p)` [model units, world axes] |
//! | pose `X_BA` | 6 | the point rows with `p = t_BA`, then `w_o log(R_A (R_B R_BA)^T)` [rad] |
//!
//! The Jacobian is exact: the point rows are the difference of the world velocities of A's
//! origin and of the point carried by B; the orientation rows are
//! `J_l^{-1}(r) w_A - J_r^{-1}(r) w_B` with `w_A`, `w_B` the frames' angular velocity columns.

use super::{NO_COLUMN, Task};
use crate::kinematics::{KinematicsError, Workspace, joint_columns_at};
use crate::math::so3_left_jacobian_inv;
use crate::math::{Iso3, Real, Vec3, is_finite3, log_so3};
use crate::model::{Chain, ChainError, Direction, FrameId, Model};
use nalgebra as na;

/// What frame A is held at, in frame B's coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RelativeTarget {
    /// A's origin at this point of B's frame.
    Point(Vec3),
    /// A's pose in B's frame (`B_from_A`).
    Pose(Iso3),
}

/// Why a relative task cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RelativeError {
    /// A chain from the base to one of the frames could not be made.
    #[error(transparent)]
    Chain(#[from] ChainError),
    /// A and B are the same frame.
    #[error("a relative task needs two different frames, got '{0}' twice")]
    SameFrame(String),
    /// A number is NaN or infinite, or a weight negative.
    #[error("relative task '{0}': the target and weights must be finite (weights >= 0)")]
    NotFinite(String),
    /// A frame id is out of range for the model.
    #[error("relative task: frame id {0} is out of range")]
    BadFrame(usize),
}

/// Frame A held at a point or pose of frame B (see the [module docs](self)).
#[derive(Clone, Debug, PartialEq)]
pub struct Relative {
    frame: FrameId,
    relative_to: FrameId,
    target: RelativeTarget,
    position_weight: Real,
    orientation_weight: Real,
    priority: u8,
    chain_a: Chain,
    chain_b: Chain,
    nv: usize,
}

impl Relative {
    /// Frames A and B (the ids the task reads from a workspace).
    pub(crate) fn frames(&self) -> [FrameId; 2] {
        [self.frame, self.relative_to]
    }
    /// Frame `frame` held at `target` in `relative_to`'s frame, with both frames moved by the
    /// joints between `base` (the problem's base) and each of them. Unit weights, priority 0.
    pub fn new(
        model: &Model,
        base: FrameId,
        frame: FrameId,
        relative_to: FrameId,
        target: RelativeTarget,
    ) -> Result<Relative, RelativeError> {
        for f in [base, frame, relative_to] {
            if f.0 >= model.frames().len() {
                return Err(RelativeError::BadFrame(f.0));
            }
        }
        let name = model.frame_at(frame).name.clone();
        if frame == relative_to {
            return Err(RelativeError::SameFrame(name));
        }
        let r = Relative {
            frame,
            relative_to,
            target,
            position_weight: 1.0,
            orientation_weight: 1.0,
            priority: 0,
            chain_a: Chain::new(model, base, frame)?,
            chain_b: Chain::new(model, base, relative_to)?,
            nv: model.nv(),
        };
        if !r.valid() {
            return Err(RelativeError::NotFinite(name));
        }
        Ok(r)
    }
    fn valid(&self) -> bool {
        let t = match self.target {
            RelativeTarget::Point(p) => is_finite3(&p),
            RelativeTarget::Pose(x) => {
                is_finite3(&x.translation.vector) && x.rotation.coords.iter().all(|c| c.is_finite())
            }
        };
        t && [self.position_weight, self.orientation_weight]
            .iter()
            .all(|w| w.is_finite() && *w >= 0.0)
    }
    /// The same with these weights (position [1/model unit], orientation [1/rad]).
    pub fn with_weights(mut self, position: Real, orientation: Real) -> Relative {
        self.position_weight = position;
        self.orientation_weight = orientation;
        self
    }
    /// The same at priority level `priority`.
    pub fn with_priority(mut self, priority: u8) -> Relative {
        self.priority = priority;
        self
    }
    /// Changes the target in place; NaN or infinite numbers are refused.
    pub fn set_target(&mut self, target: RelativeTarget) -> Result<(), RelativeError> {
        let old = std::mem::replace(&mut self.target, target);
        if !self.valid() {
            self.target = old;
            return Err(RelativeError::NotFinite(format!("#{}", self.frame.0)));
        }
        Ok(())
    }
    /// Frame A.
    pub fn frame(&self) -> FrameId {
        self.frame
    }
    /// Frame B.
    pub fn relative_to(&self) -> FrameId {
        self.relative_to
    }
    /// The target.
    pub fn target(&self) -> RelativeTarget {
        self.target
    }
    /// The chains from the base to A and to B.
    pub fn chains(&self) -> [&Chain; 2] {
        [&self.chain_a, &self.chain_b]
    }
    /// The errors at the current forward kinematics: A's distance from its point [model units]
    /// and, for a pose target, the rotation angle from its orientation [rad]. A workspace of
    /// another model ([`KinematicsError::Workspace`]) or a task whose frames are not `model`'s
    /// ([`KinematicsError::Model`]: a task made for a bigger model) is refused.
    pub fn error(&self, model: &Model, ws: &Workspace) -> Result<(Real, Real), KinematicsError> {
        ws.check(model)?;
        for f in self.frames() {
            model.frame_info(f)?;
        }
        Ok(self.error_at(model, ws))
    }

    /// [`Relative::error`] for a task and workspace of `model` (the solvers' own loops).
    pub(crate) fn error_at(&self, model: &Model, ws: &Workspace) -> (Real, Real) {
        let (xa, xb) = (
            ws.frame_pose_at(model, self.frame),
            ws.frame_pose_at(model, self.relative_to),
        );
        match self.target {
            RelativeTarget::Point(p) => (
                (xa.translation.vector - (xb * na::Point3::from(p)).coords).norm(),
                0.0,
            ),
            RelativeTarget::Pose(t) => {
                let goal = xb * t;
                (
                    (xa.translation.vector - goal.translation.vector).norm(),
                    log_so3(&(xa.rotation * goal.rotation.inverse())).norm(),
                )
            }
        }
    }
}

/// Adds `sign ×` the chain's columns (world velocity of point `p`, angular velocity) to `f`.
fn chain_columns(
    model: &Model,
    ws: &Workspace,
    q: &[Real],
    chain: &Chain,
    p: &Vec3,
    col_of: &[usize],
    mut f: impl FnMut(usize, Vec3, Vec3),
) {
    for cj in &chain.joints {
        let s = if cj.dir == Direction::Up { -1.0 } else { 1.0 };
        let v0 = model.joint_at(cj.joint).v_index;
        joint_columns_at(model, ws, q, cj.joint, p, |k, lin, ang| {
            let c = col_of[v0 + k];
            if c != NO_COLUMN {
                f(c, lin * s, ang * s);
            }
        });
    }
}

impl Task for Relative {
    fn rows(&self) -> usize {
        match self.target {
            RelativeTarget::Point(_) => 3,
            RelativeTarget::Pose(_) => 6,
        }
    }
    fn priority(&self) -> u8 {
        self.priority
    }
    fn fits(&self, model: &Model) -> bool {
        model.nv() == self.nv
            && self.frame.0 < model.frames().len()
            && self.relative_to.0 < model.frames().len()
    }
    fn evaluate(
        &self,
        model: &Model,
        ws: &Workspace,
        q: &[Real],
        col_of: &[usize],
        e: &mut [Real],
        jac: &mut na::DMatrixViewMut<Real>,
    ) {
        let xa = ws.frame_pose_at(model, self.frame);
        let xb = ws.frame_pose_at(model, self.relative_to);
        let local = match self.target {
            RelativeTarget::Point(p) => p,
            RelativeTarget::Pose(t) => t.translation.vector,
        };
        let pa = xa.translation.vector;
        let pb = xb.rotation * local + xb.translation.vector;
        let wp = self.position_weight;
        e[..3].copy_from_slice((wp * (pa - pb)).as_slice());
        chain_columns(model, ws, q, &self.chain_a, &pa, col_of, |c, lin, _| {
            for a in 0..3 {
                jac[(a, c)] += wp * lin[a];
            }
        });
        chain_columns(model, ws, q, &self.chain_b, &pb, col_of, |c, lin, _| {
            for a in 0..3 {
                jac[(a, c)] -= wp * lin[a];
            }
        });
        if let RelativeTarget::Pose(t) = self.target {
            let wo = self.orientation_weight;
            let r = log_so3(&(xa.rotation * (xb.rotation * t.rotation).inverse()));
            e[3..6].copy_from_slice((wo * r).as_slice());
            let (ml, mr) = (so3_left_jacobian_inv(&r), so3_left_jacobian_inv(&(-r)));
            chain_columns(model, ws, q, &self.chain_a, &pa, col_of, |c, _, ang| {
                let d = wo * (ml * ang);
                for a in 0..3 {
                    jac[(3 + a, c)] += d[a];
                }
            });
            chain_columns(model, ws, q, &self.chain_b, &pb, col_of, |c, _, ang| {
                let d = wo * (mr * ang);
                for a in 0..3 {
                    jac[(3 + a, c)] -= d[a];
                }
            });
        }
    }
}
