//! Motion clips: foot contacts ([`contacts`]), whole-clip editing with the full-body rig
//! ([`edit`]: pins, the GAMES-105 relative hand pin, foot locking, ground planes) and quality
//! measures shared by the tests and the command line ([`metrics`]).

pub mod contacts;
pub mod edit;
pub mod metrics;

use crate::humanoid::{HumanoidMap, Role, nearest_axis};
use crate::io::bvh::Clip;
use crate::kinematics::{KinematicsError, Workspace, fk_trusted};
use crate::math::{Real, Vec3};
use crate::model::{FrameId, Model};

/// A ground plane: the points `p` with `normal · p + offset = 0`; `height(p) = normal · p +
/// offset` is the signed distance above it [model units].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    /// Unit normal, pointing up out of the ground.
    pub normal: Vec3,
    /// Offset [model units].
    pub offset: Real,
}

/// Why a motion query refused its input: a humanoid map with joints that are not the model's,
/// a workspace of another model, a clip frame of the wrong length, or contact thresholds out of
/// range.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum MotionError {
    /// A map made for another model ([`HumanoidMap::check_joints`]).
    #[error(transparent)]
    Map(#[from] crate::humanoid::HumanoidError),
    /// A workspace of another model or a configuration of the wrong length.
    #[error(transparent)]
    Kinematics(#[from] KinematicsError),
    /// Contact thresholds that [`ContactParams::validate`](contacts::ContactParams::validate)
    /// refuses.
    #[error(transparent)]
    Contacts(#[from] contacts::ContactParamsError),
}

/// A plane `a x + b y + c z + d = 0` that cannot serve as a ground.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum PlaneError {
    /// The normal `(a, b, c)` is zero or not finite, or `d` is not finite.
    #[error(
        "ground plane {},{},{},{}: the normal (a, b, c) must be finite and non-zero",
        .0[0], .0[1], .0[2], .0[3]
    )]
    Degenerate([Real; 4]),
    /// The plane is steeper than 78 degrees from the floor.
    #[error(
        "ground plane {},{},{},{}: steeper than 78 degrees from the floor; a foot cannot stand on it",
        .0[0], .0[1], .0[2], .0[3]
    )]
    TooSteep([Real; 4]),
}

impl Plane {
    /// The plane `a x + b y + c z + d = 0` (normalised; the normal is flipped, if needed, to point
    /// along `up`). Fails on a zero or non-finite normal, or a plane steeper than 78 degrees.
    pub fn new(a: Real, b: Real, c: Real, d: Real, up: &Vec3) -> Result<Plane, PlaneError> {
        let n = Vec3::new(a, b, c);
        let len = n.norm();
        if !(len.is_finite() && len > 1e-12 && d.is_finite()) {
            return Err(PlaneError::Degenerate([a, b, c, d]));
        }
        let (mut n, mut d0) = (n / len, d / len);
        if n.dot(up) < 0.0 {
            n = -n;
            d0 = -d0;
        }
        if n.dot(up) < 0.2 {
            return Err(PlaneError::TooSteep([a, b, c, d]));
        }
        Ok(Plane {
            normal: n,
            offset: d0,
        })
    }
    /// The horizontal plane at `height` along the unit `up`.
    pub fn horizontal(up: &Vec3, height: Real) -> Plane {
        Plane {
            normal: up.normalize(),
            offset: -height,
        }
    }
    /// Signed height of `p` above the plane [model units].
    pub fn height(&self, p: &Vec3) -> Real {
        self.normal.dot(p) + self.offset
    }
    /// `p` moved along `up` so that its height above the plane is `h`.
    pub fn lift_to(&self, p: &Vec3, h: Real, up: &Vec3) -> Vec3 {
        let s = (h - self.height(p)) / self.normal.dot(up);
        p + up * s
    }
}

/// The world positions of `frames` over every clip frame: `out[k][f]` is frame `frames[k]` at clip
/// frame `f`. Refuses what [`positions_of`] refuses.
pub fn positions(
    model: &Model,
    clip: &Clip,
    frames: &[FrameId],
) -> Result<Vec<Vec<Vec3>>, KinematicsError> {
    positions_of(model, &clip.frames, frames)
}

/// [`positions`] for a clip and frames of the model (checked where they entered).
pub(crate) fn positions_at(model: &Model, clip: &Clip, frames: &[FrameId]) -> Vec<Vec<Vec3>> {
    positions_of_at(model, &clip.frames, frames)
}

/// The world positions of `frames` over configurations `qs`. A frame that is not the model's
/// or a configuration of the wrong length is refused ([`KinematicsError::Model`],
/// [`KinematicsError::Config`]).
pub fn positions_of(
    model: &Model,
    qs: &[Vec<Real>],
    frames: &[FrameId],
) -> Result<Vec<Vec<Vec3>>, KinematicsError> {
    check_tracks(model, qs, frames)?;
    Ok(positions_of_at(model, qs, frames))
}

/// Checks the configurations and frame ids of [`positions_of`] and
/// [`crate::prior::eval::frame_tracks`].
pub(crate) fn check_tracks(
    model: &Model,
    qs: &[Vec<Real>],
    frames: &[FrameId],
) -> Result<(), KinematicsError> {
    for &f in frames {
        model.frame_info(f)?;
    }
    for q in qs {
        model.check_q(q)?;
    }
    Ok(())
}

/// [`positions_of`] for configurations and frames of the model.
pub(crate) fn positions_of_at(
    model: &Model,
    qs: &[Vec<Real>],
    frames: &[FrameId],
) -> Vec<Vec<Vec3>> {
    let mut ws = Workspace::new(model);
    let mut out = vec![Vec::with_capacity(qs.len()); frames.len()];
    for q in qs {
        fk_trusted(model, q, &mut ws);
        for (k, f) in frames.iter().enumerate() {
            out[k].push(ws.frame_position_at(model, *f));
        }
    }
    out
}

/// The world up axis of a clip, as a signed coordinate axis: the mean over the frames of the
/// hips-to-head direction, rounded to the nearest axis (the rest pose's up when the clip is
/// empty). A map with joints that are not `model`'s or a frame of the wrong length is refused.
pub fn estimate_up(model: &Model, map: &HumanoidMap, clip: &Clip) -> Result<Vec3, MotionError> {
    map.check_joints(model)?;
    check_tracks(model, &clip.frames, &[])?;
    Ok(estimate_up_at(model, map, clip))
}

/// [`estimate_up`] for a map and clip of `model` (validated where they entered).
pub(crate) fn estimate_up_at(model: &Model, map: &HumanoidMap, clip: &Clip) -> Vec3 {
    let (Some(h), Some(t)) = (map.get(Role::Hips), map.get(Role::Head)) else {
        return Vec3::y();
    };
    let mut ws = Workspace::new(model);
    let mut sum = Vec3::zeros();
    for q in &clip.frames {
        fk_trusted(model, q, &mut ws);
        let d = ws.joint_pose_at(t).translation.vector - ws.joint_pose_at(h).translation.vector;
        if d.norm() > 0.0 {
            sum += d.normalize();
        }
    }
    if sum.norm() < 1e-9 {
        sum = map.body_frame_at(model).up;
    }
    nearest_axis(&sum)
}

/// The heading frame of the hips in a pose: the hips' horizontal position, and the character's
/// forward and left directions turned by the hips' rotation and flattened onto the ground (unit).
/// `ws` holds the pose's forward kinematics. A map with joints that are not `model`'s, a map
/// without hips ([`HumanoidError::MissingRole`](crate::humanoid::HumanoidError::MissingRole)) or a workspace
/// of another model is refused.
pub fn heading(
    model: &Model,
    map: &HumanoidMap,
    ws: &Workspace,
    up: &Vec3,
) -> Result<(Vec3, Vec3, Vec3), MotionError> {
    map.check_joints(model)?;
    if map.get(Role::Hips).is_none() {
        return Err(
            crate::humanoid::HumanoidError::MissingRole(Role::Hips.name().to_string()).into(),
        );
    }
    ws.check(model)?;
    Ok(heading_at(model, map, ws, up))
}

/// [`heading`] for a map of `model` and a workspace of it (the library's own loops).
pub(crate) fn heading_at(
    model: &Model,
    map: &HumanoidMap,
    ws: &Workspace,
    up: &Vec3,
) -> (Vec3, Vec3, Vec3) {
    let body = map.body_frame_at(model);
    let hips = map.get(Role::Hips).expect("a validated map has hips");
    let x = ws.joint_pose_at(hips);
    let p = x.translation.vector;
    let origin = p - up * up.dot(&p);
    let f = x.rotation * body.forward;
    let mut fh = f - up * up.dot(&f);
    if fh.norm() < 1e-9 {
        // Facing straight up or down: use the turned up axis instead.
        let u = x.rotation * body.up;
        fh = -(u - up * up.dot(&u));
    }
    let fh = if fh.norm() > 1e-12 {
        fh.normalize()
    } else {
        crate::math::rotation::any_perpendicular(up)
    };
    let left = up.cross(&fh);
    (origin, fh, left)
}
