//! Goals: what a frame is asked to reach, with which weights, priority and axes.

use crate::math::{Iso3, Quat, Real, Vec3, is_finite3};
use crate::model::FrameId;

/// What a goal asks of its frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Target {
    /// The frame's origin at this world point [model units].
    Position(Vec3),
    /// The frame's orientation equal to this world rotation.
    Orientation(Quat),
    /// Both: the frame's pose equal to `world_from_frame`.
    Pose(Iso3),
    /// Look-at: the frame's local `axis` (unit) points at the world point `point`.
    Aim {
        /// Axis in the frame's own coordinates.
        axis: Vec3,
        /// World point to look at.
        point: Vec3,
    },
}

impl Target {
    /// True when every number is finite (and the aim axis non-zero).
    pub fn is_valid(&self) -> bool {
        match self {
            Target::Position(p) => is_finite3(p),
            Target::Orientation(r) => r.coords.iter().all(|c| c.is_finite()),
            Target::Pose(x) => {
                is_finite3(&x.translation.vector) && x.rotation.coords.iter().all(|c| c.is_finite())
            }
            Target::Aim { axis, point } => {
                is_finite3(axis) && is_finite3(point) && axis.norm() > 1e-12
            }
        }
    }
    /// The target position, if the goal has one.
    pub fn position(&self) -> Option<Vec3> {
        match self {
            Target::Position(p) => Some(*p),
            Target::Pose(x) => Some(x.translation.vector),
            _ => None,
        }
    }
    /// The target orientation, if the goal has one.
    pub fn orientation(&self) -> Option<Quat> {
        match self {
            Target::Orientation(r) => Some(*r),
            Target::Pose(x) => Some(x.rotation),
            _ => None,
        }
    }
}

/// A goal on one frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Goal {
    /// The frame to move (a joint's own frame, an end site, a link, a tool frame).
    pub frame: FrameId,
    /// What to reach.
    pub target: Target,
    /// Weight of the position rows [1/model unit] (1 by default).
    pub position_weight: Real,
    /// Weight of the orientation rows [1/rad] (1 by default; a robot tool often uses 0.1-1).
    pub orientation_weight: Real,
    /// Priority level: 0 is met first; higher levels act in the null space of lower ones
    /// (used by the differential solvers; the others treat all goals alike).
    pub priority: u8,
    /// The world axes the goal constrains (every axis by default): a masked-out axis is free,
    /// neither solved for nor counted in the goal's error. Served by the differential engine.
    pub axes: Axes,
}

/// The world axes a goal constrains: the x, y and z of its position error and of its rotation
/// vector (the orientation error `log(R R_target^-1)`, a world-frame vector). A foot held on a
/// floor at any point of it is `Axes::position(false, true, false)` (height only, y up); a cup
/// kept upright but free to turn about the vertical is `Axes::orientation(true, false, true)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Axes {
    /// Position error along world x, y, z.
    pub position: [bool; 3],
    /// Rotation-vector error about world x, y, z.
    pub orientation: [bool; 3],
}

impl Axes {
    /// Every axis.
    pub const ALL: Axes = Axes {
        position: [true; 3],
        orientation: [true; 3],
    };
    /// These position axes, every orientation axis.
    pub fn position(x: bool, y: bool, z: bool) -> Axes {
        Axes {
            position: [x, y, z],
            ..Axes::ALL
        }
    }
    /// These orientation axes, every position axis.
    pub fn orientation(x: bool, y: bool, z: bool) -> Axes {
        Axes {
            orientation: [x, y, z],
            ..Axes::ALL
        }
    }
    /// True when every axis is constrained.
    pub fn is_all(&self) -> bool {
        *self == Axes::ALL
    }
    /// The mask of a goal's residual rows (`1` constrained, `0` free): `rows` 3 or 6 as
    /// [`Goal::rows`]; an orientation-only goal's three rows are its orientation axes.
    pub fn row_mask(&self, target: &Target) -> [Real; 6] {
        let f = |b: bool| if b { 1.0 } else { 0.0 };
        let (p, o) = (self.position.map(f), self.orientation.map(f));
        match target {
            Target::Position(_) => [p[0], p[1], p[2], 0.0, 0.0, 0.0],
            Target::Orientation(_) => [o[0], o[1], o[2], 0.0, 0.0, 0.0],
            Target::Pose(_) => [p[0], p[1], p[2], o[0], o[1], o[2]],
            Target::Aim { .. } => [1.0, 1.0, 1.0, 0.0, 0.0, 0.0],
        }
    }
    /// The length of `v` over the axes `mask` keeps.
    pub(crate) fn masked_norm(v: &Vec3, mask: [bool; 3]) -> Real {
        (0..3)
            .filter(|&i| mask[i])
            .map(|i| v[i] * v[i])
            .sum::<Real>()
            .sqrt()
    }
}

impl Default for Axes {
    fn default() -> Self {
        Axes::ALL
    }
}

impl Goal {
    /// A goal with unit weights, priority 0 and every axis constrained.
    pub fn new(frame: FrameId, target: Target) -> Self {
        Goal {
            frame,
            target,
            position_weight: 1.0,
            orientation_weight: 1.0,
            priority: 0,
            axes: Axes::ALL,
        }
    }
    /// The same goal constraining only `axes`.
    pub fn with_axes(mut self, axes: Axes) -> Self {
        self.axes = axes;
        self
    }
    /// Rows this goal adds to a stacked residual.
    pub fn rows(&self) -> usize {
        match self.target {
            Target::Position(_) | Target::Orientation(_) => 3,
            Target::Pose(_) => 6,
            Target::Aim { .. } => 3,
        }
    }
}

/// The error of one goal at the final pose.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct GoalError {
    /// Distance from target [model units] (0 for goals without position).
    pub position: Real,
    /// Rotation angle from target, or aim angle [rad] (0 for position goals).
    pub orientation: Real,
}
