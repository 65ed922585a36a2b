//! Goal Jacobians by forward-mode automatic differentiation with dual numbers, the third way
//! next to the analytic [`crate::task::goal_jacobian`] and central finite differences, and a
//! comparison of all three.
//!
//! A [`Dual`] `re + eps ε` with `ε² = 0` carries a value together with its derivative along one
//! direction through every arithmetic operation and elementary function. This module has its own
//! small forward kinematics, generic over the [`Scalar`] (`f64` or [`Dual`]) and written on plain
//! arrays ([`V3`], [`M3`], [`Pose`]): the joint motion of every [`JointKind`], the configuration
//! step `q ⊕ v` ([`integrate_motions`]), the re-placement of a chain's free anchor joint that
//! holds the base frame ([`anchor_base`]) and the goal residuals of [`crate::task`]
//! ([`goal_residual`]). It shares nothing with [`crate::kinematics`] but the model.
//!
//! [`goal_jacobian_autodiff`] evaluates the residual of `q ⊕ (t e_k)` at `t = 0 + 1 ε` for each
//! tangent direction `k` of the problem: the `eps` parts are column `k` of the Jacobian, exact to
//! rounding. [`goal_jacobian_fd`] gives central finite differences of
//! [`crate::task::goal_residual`] through [`Model::integrate`], [`goal_jacobian_analytic`] the
//! analytic rows, and [`max_jacobian_difference`] the largest disagreement among the three.
//!
//! All three describe the same derivative only away from rotation angles of pi in an orientation
//! residual, where the SO(3) logarithm is not differentiable.

use crate::math::Real;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// A dual number `re + eps ε` with `ε² = 0`: a value and its derivative along one direction.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Dual {
    /// The value.
    pub re: Real,
    /// The derivative (the coefficient of `ε`).
    pub eps: Real,
}

impl Dual {
    /// `re + eps ε`.
    #[inline]
    pub const fn new(re: Real, eps: Real) -> Self {
        Dual { re, eps }
    }
    /// A constant: derivative zero.
    #[inline]
    pub const fn constant(re: Real) -> Self {
        Dual { re, eps: 0.0 }
    }
    /// The variable itself at `re`: derivative one.
    #[inline]
    pub const fn variable(re: Real) -> Self {
        Dual { re, eps: 1.0 }
    }
}

impl Add for Dual {
    type Output = Dual;
    #[inline]
    fn add(self, o: Dual) -> Dual {
        Dual::new(self.re + o.re, self.eps + o.eps)
    }
}

impl Sub for Dual {
    type Output = Dual;
    #[inline]
    fn sub(self, o: Dual) -> Dual {
        Dual::new(self.re - o.re, self.eps - o.eps)
    }
}

impl Mul for Dual {
    type Output = Dual;
    #[inline]
    fn mul(self, o: Dual) -> Dual {
        Dual::new(self.re * o.re, self.re * o.eps + self.eps * o.re)
    }
}

impl Div for Dual {
    type Output = Dual;
    #[inline]
    fn div(self, o: Dual) -> Dual {
        let r = self.re / o.re;
        Dual::new(r, (self.eps - r * o.eps) / o.re)
    }
}

impl Neg for Dual {
    type Output = Dual;
    #[inline]
    fn neg(self) -> Dual {
        Dual::new(-self.re, -self.eps)
    }
}

/// The scalar of the generic kinematics: `f64` for values, [`Dual`] for values and derivatives.
pub trait Scalar:
    Copy
    + std::fmt::Debug
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// The constant `x`.
    fn from_real(x: Real) -> Self;
    /// The value (the real part).
    fn re(self) -> Real;
    /// Sine.
    fn sin(self) -> Self;
    /// Cosine.
    fn cos(self) -> Self;
    /// Square root (its derivative is infinite at 0).
    fn sqrt(self) -> Self;
    /// Four-quadrant arc tangent of `self / x`.
    fn atan2(self, x: Self) -> Self;
}

impl Scalar for Real {
    #[inline]
    fn from_real(x: Real) -> Self {
        x
    }
    #[inline]
    fn re(self) -> Real {
        self
    }
    #[inline]
    fn sin(self) -> Self {
        Real::sin(self)
    }
    #[inline]
    fn cos(self) -> Self {
        Real::cos(self)
    }
    #[inline]
    fn sqrt(self) -> Self {
        Real::sqrt(self)
    }
    #[inline]
    fn atan2(self, x: Self) -> Self {
        Real::atan2(self, x)
    }
}

impl Scalar for Dual {
    #[inline]
    fn from_real(x: Real) -> Self {
        Dual::constant(x)
    }
    #[inline]
    fn re(self) -> Real {
        self.re
    }
    #[inline]
    fn sin(self) -> Self {
        Dual::new(self.re.sin(), self.eps * self.re.cos())
    }
    #[inline]
    fn cos(self) -> Self {
        Dual::new(self.re.cos(), -self.eps * self.re.sin())
    }
    #[inline]
    fn sqrt(self) -> Self {
        let s = self.re.sqrt();
        Dual::new(s, self.eps / (2.0 * s))
    }
    #[inline]
    fn atan2(self, x: Self) -> Self {
        let d = x.re * x.re + self.re * self.re;
        Dual::new(self.re.atan2(x.re), (x.re * self.eps - self.re * x.eps) / d)
    }
}

/// A 3-vector of scalars.
pub type V3<T> = [T; 3];
/// A 3x3 matrix of scalars, row-major: `m[row][column]`.
pub type M3<T> = [[T; 3]; 3];

mod fk;
mod goal;
mod so3;

pub use fk::{
    Pose, anchor_base, forward_kinematics, forward_kinematics_subtree, frame_pose,
    integrate_motions, joint_motion,
};
pub use goal::{
    FD_STEP, goal_jacobian_analytic, goal_jacobian_autodiff, goal_jacobian_fd, goal_residual,
    max_jacobian_difference,
};
#[cfg(test)]
use so3::*;
pub use so3::{axis_angle, exp_so3, log_so3, quaternion_matrix};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::{Iso3, Vec3};
    use crate::math::{Quat, Rng};
    use nalgebra as na;

    fn close(a: Real, b: Real, tol: Real) -> bool {
        (a - b).abs() <= tol * (1.0 + a.abs().max(b.abs()))
    }

    /// Derivative of `f` at `x` by dual numbers against central differences of its real part.
    fn check_unary(f: impl Fn(Dual) -> Dual, x: Real) {
        let d = f(Dual::variable(x));
        let h = 1e-6;
        let fd = (f(Dual::constant(x + h)).re - f(Dual::constant(x - h)).re) / (2.0 * h);
        assert!(close(d.eps, fd, 1e-7), "at {x}: {} vs {fd}", d.eps);
        assert_eq!(f(Dual::constant(x)).eps, 0.0);
    }

    #[test]
    fn dual_arithmetic_and_functions_have_the_right_derivatives() {
        let mut rng = Rng::new(3);
        for _ in 0..200 {
            let x = rng.range(0.1, 3.0);
            let c = Dual::constant(rng.range(-2.0, 2.0));
            check_unary(|d| d + c, x);
            check_unary(|d| c - d, x);
            check_unary(|d| d * d * c, x);
            check_unary(|d| c / d, x);
            check_unary(|d| -d / (d + c * c + Dual::constant(1.0)), x);
            check_unary(Scalar::sin, x);
            check_unary(Scalar::cos, x);
            check_unary(Scalar::sqrt, x);
            check_unary(|d| d.atan2(c), x);
            check_unary(|d| c.atan2(d - Dual::constant(1.5)), x);
            check_unary(|d| (d * d).sin().sqrt(), x.min(1.7));
        }
        let y = Dual::new(0.3, -1.0);
        let x = Dual::new(-0.8, 2.0);
        let a = y.atan2(x);
        assert!(close(a.re, 0.3f64.atan2(-0.8), 1e-15));
        assert!(close(
            a.eps,
            (-0.8 * -1.0 - 0.3 * 2.0) / (0.64 + 0.09),
            1e-14
        ));
    }

    fn from_nalgebra(q: &Quat) -> M3<Real> {
        Pose::from_iso(&Iso3::from_parts(na::Translation3::identity(), *q)).rotation
    }

    #[test]
    fn exp_and_log_match_the_quaternion_versions() {
        let mut rng = Rng::new(5);
        for i in 0..500 {
            let w = Vec3::new(rng.normal(), rng.normal(), rng.normal()).normalize()
                * match i % 4 {
                    0 => rng.range(0.0, 1e-5),
                    1 => std::f64::consts::PI - rng.range(1e-9, 1e-4),
                    _ => rng.range(0.0, std::f64::consts::PI),
                };
            let m = exp_so3(&[w.x, w.y, w.z]);
            let reference = from_nalgebra(&crate::math::exp_so3(&w));
            for r in 0..3 {
                for c in 0..3 {
                    assert!((m[r][c] - reference[r][c]).abs() < 1e-14, "{w}");
                }
            }
            let back = log_so3(&m);
            let expected = crate::math::log_so3(&crate::math::exp_so3(&w));
            assert!((Vec3::from(back) - expected).norm() < 1e-8, "{w}: {back:?}");
        }
    }

    /// d/dt log(exp(t u) M) and d/dt exp(w + t u) by duals against central differences.
    #[test]
    fn exp_and_log_derivatives_match_finite_differences() {
        let mut rng = Rng::new(9);
        let h = 1e-6;
        for i in 0..300 {
            let u = [rng.normal(), rng.normal(), rng.normal()];
            let w = Vec3::new(rng.normal(), rng.normal(), rng.normal()).normalize()
                * match i % 3 {
                    0 => 1e-7,
                    1 => 0.0,
                    _ => rng.range(0.0, 2.8),
                };
            let wd = |t: Dual| [0, 1, 2].map(|a| Dual::constant(w[a]) + t * Dual::constant(u[a]));
            let wf = |t: Real| [0, 1, 2].map(|a| w[a] + t * u[a]);
            let e = exp_so3(&wd(Dual::variable(0.0)));
            let (ep, em) = (exp_so3(&wf(h)), exp_so3(&wf(-h)));
            for r in 0..3 {
                for c in 0..3 {
                    let fd = (ep[r][c] - em[r][c]) / (2.0 * h);
                    assert!((e[r][c].eps - fd).abs() < 1e-7, "exp at {w}: {r} {c}");
                }
            }
            let m = from_nalgebra(&rng.rotation());
            let md = m.map(|row| row.map(Dual::constant));
            let l = log_so3(&mat_mul(&exp_so3(&wd(Dual::variable(0.0))), &md));
            let lp = log_so3(&mat_mul(&exp_so3(&wf(h)), &m));
            let lm = log_so3(&mat_mul(&exp_so3(&wf(-h)), &m));
            if Vec3::from(lp).norm() > 3.1 {
                continue;
            }
            for a in 0..3 {
                let fd = (lp[a] - lm[a]) / (2.0 * h);
                assert!((l[a].eps - fd).abs() < 1e-6, "log: {} vs {fd}", l[a].eps);
            }
        }
        // At the identity the derivative of log(exp(t u)) is u itself.
        let u = [0.3, -0.2, 0.5];
        let l = log_so3(&exp_so3(&u.map(|x| Dual::new(0.0, x))));
        for a in 0..3 {
            assert!((l[a].eps - u[a]).abs() < 1e-15 && l[a].re == 0.0);
        }
    }

    #[test]
    fn pose_algebra_matches_isometries() {
        let mut rng = Rng::new(11);
        for _ in 0..100 {
            let a = Iso3::from_parts(
                na::Translation3::new(rng.normal(), rng.normal(), rng.normal()),
                rng.rotation(),
            );
            let b = Iso3::from_parts(
                na::Translation3::new(rng.normal(), rng.normal(), rng.normal()),
                rng.rotation(),
            );
            let ab = Pose::<Real>::from_iso(&a).compose(&Pose::from_iso(&b));
            let inv = Pose::<Real>::from_iso(&a).inverse();
            let p = Vec3::new(rng.normal(), rng.normal(), rng.normal());
            let pa = Pose::<Real>::from_iso(&a).transform_point(&[p.x, p.y, p.z]);
            assert!((Vec3::from(pa) - (a * na::Point3::from(p)).coords).norm() < 1e-12);
            assert!(
                ab.to_iso()
                    .translation
                    .vector
                    .metric_distance(&(a * b).translation.vector)
                    < 1e-12
            );
            assert!(ab.to_iso().rotation.angle_to(&(a * b).rotation) < 1e-12);
            assert!(
                inv.to_iso()
                    .translation
                    .vector
                    .metric_distance(&a.inverse().translation.vector)
                    < 1e-12
            );
            assert!(inv.to_iso().rotation.angle_to(&a.inverse().rotation) < 1e-12);
        }
        let q = Quat::from_scaled_axis(Vec3::new(0.2, -0.4, 0.9));
        let m = quaternion_matrix(q.i, q.j, q.k, q.w);
        let r = from_nalgebra(&q);
        assert!((0..9).all(|i| (m[i / 3][i % 3] - r[i / 3][i % 3]).abs() < 1e-15));
    }
}
