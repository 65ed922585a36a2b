//! Small vector and SO(3) algebra on plain arrays of a [`Scalar`]: products, the exponential
//! and logarithm, quaternion matrices.

use super::{M3, Scalar, V3};
use crate::math::{Real, Vec3};

#[inline]
pub(super) fn k<T: Scalar>(x: Real) -> T {
    T::from_real(x)
}

#[inline]
pub(super) fn vadd<T: Scalar>(a: &V3<T>, b: &V3<T>) -> V3<T> {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

#[inline]
pub(super) fn vsub<T: Scalar>(a: &V3<T>, b: &V3<T>) -> V3<T> {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[inline]
pub(super) fn vscale<T: Scalar>(a: &V3<T>, s: T) -> V3<T> {
    [a[0] * s, a[1] * s, a[2] * s]
}

#[inline]
pub(super) fn dot<T: Scalar>(a: &V3<T>, b: &V3<T>) -> T {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline]
pub(super) fn mat_mul<T: Scalar>(a: &M3<T>, b: &M3<T>) -> M3<T> {
    let mut out = [[k::<T>(0.0); 3]; 3];
    for r in 0..3 {
        for c in 0..3 {
            out[r][c] = a[r][0] * b[0][c] + a[r][1] * b[1][c] + a[r][2] * b[2][c];
        }
    }
    out
}

#[inline]
pub(super) fn mat_vec<T: Scalar>(m: &M3<T>, v: &V3<T>) -> V3<T> {
    [dot(&m[0], v), dot(&m[1], v), dot(&m[2], v)]
}

#[inline]
pub(super) fn transpose<T: Scalar>(m: &M3<T>) -> M3<T> {
    [
        [m[0][0], m[1][0], m[2][0]],
        [m[0][1], m[1][1], m[2][1]],
        [m[0][2], m[1][2], m[2][2]],
    ]
}

pub(super) fn identity3<T: Scalar>() -> M3<T> {
    let (o, z) = (k::<T>(1.0), k::<T>(0.0));
    [[o, z, z], [z, o, z], [z, z, o]]
}

pub(super) fn lift_vec<T: Scalar>(v: &Vec3) -> V3<T> {
    [k(v.x), k(v.y), k(v.z)]
}

/// `I + a [w]x + b [w]x^2`.
pub(super) fn rodrigues<T: Scalar>(w: &V3<T>, a: T, b: T) -> M3<T> {
    let (x, y, z) = (w[0], w[1], w[2]);
    let (xx, yy, zz) = (x * x, y * y, z * z);
    let one = k::<T>(1.0);
    [
        [one - b * (yy + zz), b * x * y - a * z, b * x * z + a * y],
        [b * x * y + a * z, one - b * (xx + zz), b * y * z - a * x],
        [b * x * z - a * y, b * y * z + a * x, one - b * (xx + yy)],
    ]
}

/// Rotation matrix of the rotation by `angle` (radians) about the unit `axis` (Rodrigues'
/// formula).
pub fn axis_angle<T: Scalar>(axis: &V3<T>, angle: T) -> M3<T> {
    rodrigues(axis, angle.sin(), k::<T>(1.0) - angle.cos())
}

/// Rotation matrix of the rotation vector `w` (axis times angle in radians): the SO(3)
/// exponential, `I + sin(θ)/θ [w]x + (1 - cos θ)/θ² [w]x²`. Near `θ = 0` the coefficients
/// come from their series in `θ²`, so derivatives stay exact at `w = 0` (where `θ = |w|` itself
/// has none).
pub fn exp_so3<T: Scalar>(w: &V3<T>) -> M3<T> {
    let t2 = dot(w, w);
    let (a, b) = if t2.re() < 1e-8 {
        // sin(t)/t = 1 - t²/6 + t⁴/120, (1 - cos t)/t² = 1/2 - t²/24 + t⁴/720.
        (
            k::<T>(1.0) - t2 * (k::<T>(1.0 / 6.0) - t2 * k::<T>(1.0 / 120.0)),
            k::<T>(0.5) - t2 * (k::<T>(1.0 / 24.0) - t2 * k::<T>(1.0 / 720.0)),
        )
    } else {
        let t = t2.sqrt();
        (t.sin() / t, (k::<T>(1.0) - t.cos()) / t2)
    };
    rodrigues(w, a, b)
}

/// Rotation vector of the rotation matrix `m` (axis times angle, the angle in radians within
/// `0..=pi`): the SO(3) logarithm. With `v = vee(m - m^T) / 2 = sin(θ) n` and
/// `cos θ = (tr m - 1) / 2`, `θ = atan2(|v|, cos θ)` and `log m = θ / |v| · v`; near `θ = 0` the
/// factor `θ / sin θ` comes from its series in `|v|²`, and near `θ = pi` the axis from the
/// symmetric part of `m`. Differentiable everywhere except at `θ = pi`.
pub fn log_so3<T: Scalar>(m: &M3<T>) -> V3<T> {
    let half = k::<T>(0.5);
    let c = (m[0][0] + m[1][1] + m[2][2] - k(1.0)) * half;
    let v = [
        (m[2][1] - m[1][2]) * half,
        (m[0][2] - m[2][0]) * half,
        (m[1][0] - m[0][1]) * half,
    ];
    let s2 = dot(&v, &v);
    if s2.re() < 1e-12 && c.re() > 0.0 {
        // asin(s)/s = 1 + s²/6 + 3 s⁴/40 + ...
        let f = k::<T>(1.0) + s2 * (k::<T>(1.0 / 6.0) + s2 * k::<T>(3.0 / 40.0));
        return vscale(&v, f);
    }
    if s2.re() < 1e-12 {
        // Near pi: (m + m^T)/2 - cos θ I = (1 - cos θ) n n^T; take the largest diagonal entry.
        let i = (0..3)
            .max_by(|&a, &b| m[a][a].re().total_cmp(&m[b][b].re()))
            .unwrap_or(0);
        let mut n = [k::<T>(0.0); 3];
        for r in 0..3 {
            n[r] = (m[r][i] + m[i][r]) * half;
        }
        n[i] = m[i][i] - c;
        // n = (1 - cos θ) n_i · unit axis; normalise and orient along v (sin θ n).
        let len = dot(&n, &n).sqrt();
        let mut axis = vscale(&n, k::<T>(1.0) / len);
        if dot(&axis, &v).re() < 0.0 {
            axis = vscale(&axis, k(-1.0));
        }
        let s = dot(&axis, &v);
        let theta = s.atan2(c);
        return vscale(&axis, theta);
    }
    let s = s2.sqrt();
    let theta = s.atan2(c);
    vscale(&v, theta / s)
}

/// Rotation matrix of the quaternion `x, y, z, w` (unit).
pub fn quaternion_matrix<T: Scalar>(x: T, y: T, z: T, w: T) -> M3<T> {
    let two = k::<T>(2.0);
    let one = k::<T>(1.0);
    [
        [
            one - two * (y * y + z * z),
            two * (x * y - z * w),
            two * (x * z + y * w),
        ],
        [
            two * (x * y + z * w),
            one - two * (x * x + z * z),
            two * (y * z - x * w),
        ],
        [
            two * (x * z - y * w),
            two * (y * z + x * w),
            one - two * (x * x + y * y),
        ],
    ]
}
