//! Scalar and geometry types used throughout sinew, and the SO(3) exponential and logarithm.
//!
//! All code is written against these aliases: `Real` is `f64`, lengths are in the model's own
//! units (metres for URDF, the file's units for BVH), angles in radians.

use nalgebra as na;

/// The scalar type.
pub type Real = f64;
/// A 3-vector (a point or a direction).
pub type Vec3 = na::Vector3<Real>;
/// A unit 3-vector.
pub type UnitVec3 = na::Unit<Vec3>;
/// A 3x3 matrix.
pub type Mat3 = na::Matrix3<Real>;
/// A unit quaternion (a rotation).
pub type Quat = na::UnitQuaternion<Real>;
/// A rigid transform (rotation + translation). Named `a_from_b`: maps coordinates in `b` to `a`.
pub type Iso3 = na::Isometry3<Real>;

/// Rotation by the rotation vector `w` (axis times angle [rad]): the SO(3) exponential.
#[inline]
pub fn exp_so3(w: &Vec3) -> Quat {
    Quat::from_scaled_axis(*w)
}

/// Rotation vector of `q` (axis times angle in [0, pi] [rad]): the SO(3) logarithm.
#[inline]
pub fn log_so3(q: &Quat) -> Vec3 {
    // Take the shortest representative (w >= 0) so the angle is at most pi.
    let q = if q.w < 0.0 {
        Quat::new_unchecked(-q.into_inner())
    } else {
        *q
    };
    let v = q.imag();
    let s = v.norm();
    if s < 1e-12 {
        // First-order: log(q) = 2 v / w near the identity.
        return v * (2.0 / q.w.max(1e-300));
    }
    let angle = 2.0 * s.atan2(q.w);
    v * (angle / s)
}

/// Angle of the rotation `q` [rad], in [0, pi].
#[inline]
pub fn angle_of(q: &Quat) -> Real {
    log_so3(q).norm()
}

/// True when every component of `v` is finite.
#[inline]
pub fn is_finite3(v: &Vec3) -> bool {
    v.x.is_finite() && v.y.is_finite() && v.z.is_finite()
}

/// A small, fast, seedable pseudo-random generator (SplitMix64), so that random
/// configurations and benchmark target sets are reproducible without extra dependencies.
#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Default for Rng {
    /// The generator of seed 1.
    fn default() -> Self {
        Rng::new(1)
    }
}

impl Rng {
    /// A generator from a seed; equal seeds give equal sequences.
    pub fn new(seed: u64) -> Self {
        Rng(seed ^ 0x9E37_79B9_7F4A_7C15)
    }
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> Real {
        (self.next_u64() >> 11) as Real * (1.0 / (1u64 << 53) as Real)
    }
    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: Real, hi: Real) -> Real {
        lo + (hi - lo) * self.uniform()
    }
    /// Standard normal (Box-Muller).
    pub fn normal(&mut self) -> Real {
        let u1 = self.uniform().max(1e-300);
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
    /// A uniformly distributed random rotation.
    pub fn rotation(&mut self) -> Quat {
        let v = na::Vector4::new(self.normal(), self.normal(), self.normal(), self.normal());
        let n = v.norm().max(1e-300);
        Quat::new_normalize(na::Quaternion::new(v[3] / n, v[0] / n, v[1] / n, v[2] / n))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exp_log_round_trip() {
        let mut rng = Rng::new(1);
        for _ in 0..1000 {
            let w = Vec3::new(rng.normal(), rng.normal(), rng.normal()).normalize()
                * rng.range(0.0, 3.1);
            let back = log_so3(&exp_so3(&w));
            assert!((back - w).norm() < 1e-9, "{w} -> {back}");
        }
        let tiny = Vec3::new(1e-14, -2e-14, 3e-14);
        assert!((log_so3(&exp_so3(&tiny)) - tiny).norm() < 1e-20);
    }

    #[test]
    fn rng_is_reproducible_and_uniform() {
        let mut a = Rng::new(7);
        let mut b = Rng::new(7);
        let xs: Vec<f64> = (0..10000).map(|_| a.uniform()).collect();
        assert!(xs.iter().all(|&x| (0.0..1.0).contains(&x)));
        assert_eq!(xs[123], {
            for _ in 0..123 {
                b.uniform();
            }
            b.uniform()
        });
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        assert!((mean - 0.5).abs() < 0.02);
    }
}
