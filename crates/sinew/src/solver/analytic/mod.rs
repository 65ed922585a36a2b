//! Closed-form IK: the planar two-bone formula, an engine-style two-bone function on world
//! positions ([`two_bone`]: pole, weight, softening, optional hinge knee, optional end
//! orientation), the [`TwoBone`] solver on the common [`Solver`] interface, and the single-joint
//! closed forms the heuristic solvers share ([`rotation_between`], [`RotationFit`], which live in
//! [`math::rotation`](crate::math::rotation)).
//!
//! # Conventions
//!
//! Positions are world points [model units], angles are \[rad\]. A *world correction* `R` for a
//! joint with world rotation `W` and parent world rotation `P` (the parent's world rotation times
//! the joint's placement rotation) is applied to its local rotation as `local' = P⁻¹ · R · W`,
//! with `P` and `W` taken from the input pose. Applied that way to the upper and the middle joint,
//! the corrections of [`two_bone`] move the tip onto the target.

mod limb;
mod solver;

pub(crate) use limb::{HingeGeometry, flexed_distance};
pub use limb::{Swivel, TwoBoneError, TwoBoneInput, TwoBoneOutput, soften_distance, two_bone};
pub use solver::TwoBone;

pub use crate::math::rotation::{RotationFit, any_perpendicular, rotation_between, scale_rotation};

use crate::math::Real;
use std::f64::consts::PI;

// ---------------------------------------------------------------------------------------------
// Planar two-bone
// ---------------------------------------------------------------------------------------------

/// The two solutions of the planar two-bone problem, as `(theta1, theta2)` \[rad\]: the upper bone's
/// angle from the x axis and the lower bone's angle relative to the upper bone (counter-clockwise
/// positive), so that the tip is at `l1 (cos θ1, sin θ1) + l2 (cos(θ1+θ2), sin(θ1+θ2))`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwoBone2d {
    /// The lecture's formula: `θ1 = θr − acos(..)`, `θ2 = π − acos(..)` (`θ2 >= 0`); for a target
    /// on the positive x axis the elbow lies below the root–target line.
    pub elbow_down: (Real, Real),
    /// The mirror solution `θ1 = θr + acos(..)`, `θ2 = −(π − acos(..))` (`θ2 <= 0`).
    pub elbow_up: (Real, Real),
    /// True when the target lies in the reachable ring `|l1 − l2| <= d <= l1 + l2` (to a relative
    /// 1e-12), so both solutions put the tip on it. Otherwise the arm is stretched (or folded)
    /// toward the target.
    pub reached: bool,
}

/// Planar two-bone IK for bone lengths `l1`, `l2` [model units] and a target `(x, y)` relative to
/// the root:
///
/// `θ1 = θr − acos((l1² + x² + y² − l2²) / (2 l1 √(x² + y²)))`,
/// `θ2 = π − acos((l1² + l2² − x² − y²) / (2 l1 l2))`, with `θr = atan2(y, x)`.
///
/// The acos arguments are clamped to [−1, 1], so an unreachable target gives the straight (or
/// fully folded) arm pointing at it. Zero-length bones and a target at the root give finite
/// angles. Lengths are taken as absolute values.
pub fn two_bone_2d(l1: Real, l2: Real, x: Real, y: Real) -> TwoBone2d {
    let (l1, l2) = (l1.abs(), l2.abs());
    let nan = TwoBone2d {
        elbow_down: (0.0, 0.0),
        elbow_up: (0.0, 0.0),
        reached: false,
    };
    if !(l1.is_finite() && l2.is_finite() && x.is_finite() && y.is_finite()) {
        return nan;
    }
    let d2 = x * x + y * y;
    let d = d2.sqrt();
    let total = l1 + l2;
    let tol = 1e-12 * total.max(d);
    let reached = d <= total + tol && d + tol >= (l1 - l2).abs();
    let theta_r = y.atan2(x);
    let tiny = 1e-12 * total;
    if l1 <= tiny || l2 <= tiny {
        // A single bone: point it at the target.
        return TwoBone2d {
            elbow_down: (theta_r, 0.0),
            elbow_up: (theta_r, 0.0),
            reached,
        };
    }
    let alpha = if d <= tiny {
        if l1 >= l2 { 0.0 } else { PI }
    } else {
        ((l1 * l1 + d2 - l2 * l2) / (2.0 * l1 * d))
            .clamp(-1.0, 1.0)
            .acos()
    };
    let beta = ((l1 * l1 + l2 * l2 - d2) / (2.0 * l1 * l2))
        .clamp(-1.0, 1.0)
        .acos();
    TwoBone2d {
        elbow_down: (theta_r - alpha, PI - beta),
        elbow_up: (theta_r + alpha, -(PI - beta)),
        reached,
    }
}
