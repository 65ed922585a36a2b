//! Closed-form IK: the planar two-bone formula, an engine-style two-bone function on world
//! positions ([`two_bone`]: pole, weight, softening, optional hinge knee, optional end
//! orientation), the [`TwoBone`] solver on the common [`Solver`] interface, and the single-joint
//! closed forms the heuristic solvers share ([`rotation_between`], [`RotationFit`]).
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

use crate::math::{Mat3, Quat, Real, Vec3, exp_so3, is_finite3, log_so3};
use nalgebra as na;
use std::f64::consts::PI;

// ---------------------------------------------------------------------------------------------
// Single-joint closed forms
// ---------------------------------------------------------------------------------------------

/// Any unit vector perpendicular to `u` (which need not be unit; zero gives the x axis).
pub fn any_perpendicular(u: &Vec3) -> Vec3 {
    let a = u.abs();
    let other = if a.x <= a.y && a.x <= a.z {
        Vec3::x()
    } else if a.y <= a.z {
        Vec3::y()
    } else {
        Vec3::z()
    };
    let p = u.cross(&other);
    let n = p.norm();
    if n > 0.0 { p / n } else { Vec3::x() }
}

/// The smallest rotation turning the direction of `u` onto the direction of `v`. Zero vectors
/// give the identity; opposite directions give a half turn about an axis perpendicular to `u`.
pub fn rotation_between(u: &Vec3, v: &Vec3) -> Quat {
    let (nu, nv) = (u.norm(), v.norm());
    if !(nu > 0.0 && nv > 0.0 && nu.is_finite() && nv.is_finite()) {
        return Quat::identity();
    }
    let (a, b) = (u / nu, v / nv);
    let c = a.dot(&b);
    if c < -1.0 + 1e-12 {
        let axis = any_perpendicular(&a);
        return Quat::from_axis_angle(&na::Unit::new_unchecked(axis), PI);
    }
    // q = (1 + c, a x b) normalised: the half-angle construction, exact and stable for c > -1.
    let w = a.cross(&b);
    Quat::new_normalize(na::Quaternion::new(1.0 + c, w.x, w.y, w.z))
}

/// Scales a rotation's angle by `s` (`s = 0`: identity, `s = 1`: `r`), along the shortest arc.
pub fn scale_rotation(r: &Quat, s: Real) -> Quat {
    exp_so3(&(log_so3(r) * s))
}

/// Weighted pairs of world vectors `(u_i, v_i)` about one pivot: where points or axes carried by a
/// joint are (`u`) and where they should be (`v`). Gives the rotation that best turns the `u`s onto
/// the `v`s — maximising `Σ w_i v_i · (R u_i)` — for a ball joint ([`RotationFit::rotation`]) or
/// about a hinge axis ([`RotationFit::hinge_angle`]). Accumulates a 3x3 matrix; no allocation.
#[derive(Clone, Copy, Debug)]
pub struct RotationFit {
    m: Mat3,
    scale: Real,
    count: usize,
    first: (Vec3, Vec3),
}

impl Default for RotationFit {
    fn default() -> Self {
        Self::new()
    }
}

impl RotationFit {
    /// No pairs.
    pub fn new() -> Self {
        RotationFit {
            m: Mat3::zeros(),
            scale: 0.0,
            count: 0,
            first: (Vec3::zeros(), Vec3::zeros()),
        }
    }
    /// Adds the pair `(u, v)` with weight `w >= 0`.
    pub fn add(&mut self, u: &Vec3, v: &Vec3, w: Real) {
        if w.is_nan() || w <= 0.0 || !is_finite3(u) || !is_finite3(v) {
            return;
        }
        self.m += (u * v.transpose()) * w;
        self.scale += w * u.norm() * v.norm();
        if self.count == 0 {
            self.first = (*u, *v);
        }
        self.count += 1;
    }
    /// Number of pairs added.
    pub fn len(&self) -> usize {
        self.count
    }
    /// True when no pair was added.
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }
    /// The angle `phi` \[rad\] of the rotation about the unit world axis `a` that best turns the
    /// `u`s onto the `v`s: `atan2(Σ w a·(u×v), Σ w u⊥·v⊥)`. Zero when the pairs do not depend on
    /// the angle.
    pub fn hinge_angle(&self, a: &Vec3) -> Real {
        let m = &self.m;
        let cross = Vec3::new(
            m[(1, 2)] - m[(2, 1)],
            m[(2, 0)] - m[(0, 2)],
            m[(0, 1)] - m[(1, 0)],
        );
        let s = a.dot(&cross);
        let c = m.trace() - a.dot(&(m * a));
        if s.hypot(c) <= 1e-300 || !(s.is_finite() && c.is_finite()) {
            0.0
        } else {
            s.atan2(c)
        }
    }
    /// The rotation that best turns the `u`s onto the `v`s. One pair gives the smallest rotation
    /// ([`rotation_between`], so a bone keeps its twist); several give the least-squares rotation
    /// (Horn's quaternion method), with a faint preference for small rotations so that directions
    /// the pairs do not determine stay as they are.
    pub fn rotation(&self) -> Quat {
        match self.count {
            0 => Quat::identity(),
            1 => rotation_between(&self.first.0, &self.first.1),
            _ => horn(&(self.m + Mat3::identity() * (1e-9 * self.scale))),
        }
    }
}

/// The rotation maximising `trace(R · M)` for `M = Σ w u vᵀ` (Horn 1987).
fn horn(m: &Mat3) -> Quat {
    let s = |i: usize, j: usize| m[(i, j)];
    let (sxx, sxy, sxz) = (s(0, 0), s(0, 1), s(0, 2));
    let (syx, syy, syz) = (s(1, 0), s(1, 1), s(1, 2));
    let (szx, szy, szz) = (s(2, 0), s(2, 1), s(2, 2));
    let n = na::Matrix4::new(
        sxx + syy + szz,
        syz - szy,
        szx - sxz,
        sxy - syx,
        syz - szy,
        sxx - syy - szz,
        sxy + syx,
        szx + sxz,
        szx - sxz,
        sxy + syx,
        -sxx + syy - szz,
        syz + szy,
        sxy - syx,
        szx + sxz,
        syz + szy,
        -sxx - syy + szz,
    );
    if !n.iter().all(|x| x.is_finite()) {
        return Quat::identity();
    }
    let eig = na::SymmetricEigen::new(n);
    let mut best = 0;
    for k in 1..4 {
        if eig.eigenvalues[k] > eig.eigenvalues[best] {
            best = k;
        }
    }
    let e = eig.eigenvectors.column(best);
    let q = na::Quaternion::new(e[0], e[1], e[2], e[3]);
    if q.norm() > 0.0 && q.coords.iter().all(|x| x.is_finite()) {
        Quat::new_normalize(q)
    } else {
        Quat::identity()
    }
}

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Rng;

    #[test]
    fn horn_recovers_a_rotation() {
        let mut rng = Rng::new(9);
        for _ in 0..200 {
            let r = rng.rotation();
            let mut fit = RotationFit::new();
            for _ in 0..4 {
                let u = Vec3::new(rng.normal(), rng.normal(), rng.normal());
                fit.add(&u, &(r * u), rng.range(0.5, 2.0));
            }
            let got = fit.rotation();
            assert!(crate::math::angle_of(&(got * r.inverse())) < 1e-6);
        }
    }

    #[test]
    fn hinge_angle_recovers_an_angle() {
        let mut rng = Rng::new(10);
        for _ in 0..200 {
            let a = Vec3::new(rng.normal(), rng.normal(), rng.normal()).normalize();
            let phi = rng.range(-3.0, 3.0);
            let r = Quat::from_axis_angle(&na::Unit::new_unchecked(a), phi);
            let mut fit = RotationFit::new();
            for _ in 0..2 {
                let u = Vec3::new(rng.normal(), rng.normal(), rng.normal());
                fit.add(&u, &(r * u), 1.0);
            }
            assert!((fit.hinge_angle(&a) - phi).abs() < 1e-9);
        }
    }

    #[test]
    fn rotation_between_handles_opposite_and_zero() {
        let u = Vec3::new(0.0, 2.0, 0.0);
        let r = rotation_between(&u, &-u);
        assert!((r * u + u).norm() < 1e-12);
        assert_eq!(rotation_between(&Vec3::zeros(), &u), Quat::identity());
    }
}
