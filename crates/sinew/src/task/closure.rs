//! The closed loops of a model: what a tree of joints cannot hold by itself. An SDF joint whose
//! child already has a parent, an MJCF `<equality>` `connect` or `weld`: each is a [`Closure`],
//! one or two [`Relative`] tasks that a solve carries beside its goals so that the loop stays
//! closed ([`Problem::add_closures`](crate::solver::Problem::add_closures)).
//!
//! | kind | what holds | tasks |
//! |---|---|---|
//! | [`ClosureKind::Point`] (a ball joint, an MJCF `connect`) | a point of one body at a point of the other | one point task |
//! | [`ClosureKind::Axis`] (a revolute joint) | the joint's axis line: its origin and the point one model unit along the axis | two point tasks |
//! | [`ClosureKind::Weld`] (a fixed joint, an MJCF `weld`) | the pose of one body in the other | one pose task |

use super::{Relative, RelativeError, RelativeTarget};
use crate::kinematics::{KinematicsError, Workspace};
use crate::math::Real;
use crate::model::{FrameId, Model};

/// What a loop closure holds (see the [module docs](self)).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ClosureKind {
    /// A point on a point (3 constraints).
    Point,
    /// An axis line on an axis line (5 constraints, as two points).
    Axis,
    /// A pose on a pose (6 constraints).
    Weld,
}

impl ClosureKind {
    /// `point`, `axis` or `weld`.
    pub fn name(self) -> &'static str {
        match self {
            ClosureKind::Point => "point",
            ClosureKind::Axis => "axis",
            ClosureKind::Weld => "weld",
        }
    }
}

/// One relative constraint of a closure: the origin (or pose) of `frame` held at `target` in
/// `relative_to`'s frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClosurePart {
    /// Frame A.
    pub frame: FrameId,
    /// Frame B.
    pub relative_to: FrameId,
    /// A's point or pose in B.
    pub target: RelativeTarget,
}

/// A closed loop of a model (see the [module docs](self)).
#[derive(Clone, Debug, PartialEq)]
pub struct Closure {
    /// The name of the joint or equality constraint that closes the loop.
    pub name: String,
    /// What it holds.
    pub kind: ClosureKind,
    /// The names of the two bodies or links it joins (the child, or body1, first).
    pub bodies: [String; 2],
    /// Its relative constraints.
    pub parts: Vec<ClosurePart>,
}

/// How far a loop is from closed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClosureError {
    /// The largest distance of a held point from its place [model units].
    pub distance: Real,
    /// For a weld, the rotation angle from its orientation [rad] (0 otherwise).
    pub angle: Real,
}

impl Closure {
    /// The closure's relative tasks, for a problem whose base is `base`.
    pub fn tasks(&self, model: &Model, base: FrameId) -> Result<Vec<Relative>, RelativeError> {
        self.parts
            .iter()
            .map(|p| Relative::new(model, base, p.frame, p.relative_to, p.target))
            .collect()
    }

    /// The closure's error at the forward kinematics in `ws`. A workspace of another model
    /// ([`KinematicsError::Workspace`]) or a part whose frames are not `model`'s
    /// ([`KinematicsError::Model`]: a closure of a bigger model) is refused.
    pub fn error(&self, model: &Model, ws: &Workspace) -> Result<ClosureError, KinematicsError> {
        ws.check(model)?;
        for p in &self.parts {
            model.frame_info(p.frame)?;
            model.frame_info(p.relative_to)?;
        }
        Ok(self.error_at(model, ws))
    }

    /// [`Closure::error`] for a closure and workspace of `model`.
    pub(crate) fn error_at(&self, model: &Model, ws: &Workspace) -> ClosureError {
        let mut e = ClosureError {
            distance: 0.0,
            angle: 0.0,
        };
        for p in &self.parts {
            let (xa, xb) = (
                ws.frame_pose_at(model, p.frame),
                ws.frame_pose_at(model, p.relative_to),
            );
            match p.target {
                RelativeTarget::Point(t) => {
                    let d =
                        (xa.translation.vector - (xb * nalgebra::Point3::from(t)).coords).norm();
                    e.distance = e.distance.max(d);
                }
                RelativeTarget::Pose(t) => {
                    let goal = xb * t;
                    let d = (xa.translation.vector - goal.translation.vector).norm();
                    e.distance = e.distance.max(d);
                    e.angle = e.angle.max((xa.rotation * goal.rotation.inverse()).angle());
                }
            }
        }
        e
    }
}
