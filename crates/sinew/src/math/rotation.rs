//! Single-joint closed forms shared by the analytic and heuristic solvers: the smallest rotation
//! between two directions, a fraction of a rotation, and the best rotation fitting weighted
//! direction pairs ([`RotationFit`], Horn's quaternion method).

use super::{Mat3, Quat, Real, Vec3, exp_so3, is_finite3, log_so3};
use nalgebra as na;
use std::f64::consts::PI;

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
