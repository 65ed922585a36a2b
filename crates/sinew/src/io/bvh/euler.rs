//! Euler angles in BVH channel order.
//!
//! BVH composes a joint's rotation channels in the order they are listed, as intrinsic
//! rotations: channels `Zrotation Xrotation Yrotation` with angles `(z, x, y)` mean
//! `R = Rz(z) * Rx(x) * Ry(y)`. Here axes are numbered 0 (X), 1 (Y), 2 (Z) and angles are in
//! radians.

use std::f64::consts::{PI, TAU};

use nalgebra::{Unit, UnitQuaternion, Vector3};

/// Largest rotation error (in radians) accepted when moving along the one-parameter
/// family of solutions near gimbal lock to get closer to the requested angles.
const LOCK_TOLERANCE: f64 = 1e-14;

fn unit_axis(axis: usize) -> Unit<Vector3<f64>> {
    match axis {
        0 => Vector3::x_axis(),
        1 => Vector3::y_axis(),
        2 => Vector3::z_axis(),
        _ => panic!("rotation axis must be 0 (X), 1 (Y) or 2 (Z), got {axis}"),
    }
}

fn basis(axis: usize) -> Vector3<f64> {
    unit_axis(axis).into_inner()
}

fn rotation(axis: usize, angle: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&unit_axis(axis), angle)
}

/// For a rotation about `m` applied to the basis vector `x` (`x != m`):
/// `R_m(t) e_x = cos(t) e_x + sign * sin(t) e_y`. Returns `(y, sign)`.
fn turn(m: usize, x: usize) -> (usize, f64) {
    let y = 3 - m - x;
    if x == (m + 1) % 3 {
        (y, 1.0)
    } else {
        (y, -1.0)
    }
}

/// The rotation `R_a0(t0) * R_a1(t1) * R_a2(t2)`: rotations about the axes in the given
/// order, each applied in the frame produced by the previous ones (intrinsic), as BVH does
/// for a joint's rotation channels.
///
/// # Panics
///
/// If an axis is not 0, 1 or 2.
pub fn euler_to_rotation(axes: [usize; 3], angles_rad: [f64; 3]) -> UnitQuaternion<f64> {
    euler_to_rotation_partial(&axes, &angles_rad)
}

/// The product of rotations about any number of axes, in order: `R_a0(t0) * R_a1(t1) * ...`.
/// Meant for joints with only one or two rotation channels; no axes give the identity.
///
/// # Panics
///
/// If the slices have different lengths or an axis is not 0, 1 or 2.
pub fn euler_to_rotation_partial(axes: &[usize], angles_rad: &[f64]) -> UnitQuaternion<f64> {
    assert_eq!(
        axes.len(),
        angles_rad.len(),
        "one angle is needed per rotation axis"
    );
    axes.iter()
        .zip(angles_rad)
        .fold(UnitQuaternion::identity(), |q, (&axis, &angle)| {
            q * rotation(axis, angle)
        })
}

/// Angles `[t0, t1, t2]` with `euler_to_rotation(axes, [t0, t1, t2]) == r` (to rounding).
///
/// `axes` is a Tait–Bryan order (three different axes, e.g. `[2, 0, 1]` for ZXY) or a
/// proper Euler order (first and last axis equal, the middle one different, e.g.
/// `[2, 0, 2]` for ZXZ).
///
/// Every rotation has two solutions up to multiples of 2π of each angle (at gimbal lock, a
/// whole family of them). Without `near`, the result has all angles in [-π, π] and the middle
/// angle in [-π/2, π/2] (Tait–Bryan) or [0, π] (proper Euler). With `near`, the result is
/// the solution closest to `near` (Euclidean distance of the angle triples, over both
/// solutions, all 2π shifts of each angle and, at or near gimbal lock, the family of
/// solutions there). Passing the previous frame's angles as `near` keeps a clip's angles
/// continuous, without 2π jumps. A `near` with non-finite values is ignored.
///
/// # Panics
///
/// If an axis is not 0, 1 or 2, or two consecutive axes are equal.
pub fn rotation_to_euler(
    axes: [usize; 3],
    r: &UnitQuaternion<f64>,
    near: Option<[f64; 3]>,
) -> [f64; 3] {
    let [i, j, k] = axes;
    assert!(
        i < 3 && j < 3 && k < 3 && i != j && j != k,
        "Euler axes must be 0, 1 or 2 with no two consecutive axes equal, got {axes:?}"
    );
    let solver = Solver { axes, r };
    // Image of the last axis: R e_k = R_i(t0) R_j(t1) e_k, and R_j(t1) e_k is orthogonal to
    // e_j. So t0 is the angle that turns R e_k about e_i into the plane orthogonal to e_j;
    // of the two such angles, the first one leaves a non-negative component along the
    // third axis `t`.
    let w = r * basis(k);
    let t = 3 - i - j;
    let (_, sign) = turn(i, j);
    let first = (-sign * w[j]).atan2(w[t]);
    let candidates = [solver.fit(first), solver.fit(first + PI)];
    match near.filter(|n| n.iter().all(|v| v.is_finite())) {
        None => {
            let mut best = candidates[0];
            if i == k && best[1] < 0.0 {
                best = candidates[1];
            }
            let best = solver.along_lock(best, [0.0, best[1], 0.0]);
            best.map(|v| wrap(v, 0.0))
        }
        Some(target) => {
            let mut best = [f64::NAN; 3];
            let mut best_distance = f64::INFINITY;
            for candidate in candidates {
                let shifted = unwrap_near(candidate, target);
                let moved = unwrap_near(solver.along_lock(shifted, target), target);
                for option in [shifted, moved] {
                    let d = distance(option, target);
                    if d < best_distance {
                        best_distance = d;
                        best = option;
                    }
                }
            }
            best
        }
    }
}

struct Solver<'a> {
    axes: [usize; 3],
    r: &'a UnitQuaternion<f64>,
}

impl Solver<'_> {
    /// Given the first angle, the middle and last angles that best reproduce the rotation.
    fn fit(&self, first: f64) -> [f64; 3] {
        let [i, j, k] = self.axes;
        let q0 = rotation(i, first);
        // R_i(t0)^-1 R e_k = R_j(t1) e_k = cos(t1) e_k + sign * sin(t1) e_y.
        let v = q0.inverse() * (self.r * basis(k));
        let (y, sign) = turn(j, k);
        let middle = (sign * v[y]).atan2(v[k]);
        // Row j of R_i(t0)^-1 R = R_j(t1) R_k(t2) is row j of R_k(t2), which is
        // R_k(-t2) e_j = cos(t2) e_j - sign * sin(t2) e_y.
        let n = self.r.inverse() * (q0 * basis(j));
        let (y, sign) = turn(k, j);
        let last = (-sign * n[y]).atan2(n[j]);
        [first, middle, last]
    }

    /// Near gimbal lock, moves `angles` along the family of (nearly) equivalent solutions
    /// towards `target` in the first and last angles, as far as the rotation error stays
    /// below [`LOCK_TOLERANCE`].
    fn along_lock(&self, angles: [f64; 3], target: [f64; 3]) -> [f64; 3] {
        let [i, j, k] = self.axes;
        let [a, b, c] = angles;
        // R_j(b) e_k = lambda e_i + mu e_t. At lock (mu = 0), R = R_i(a + lambda c) R_j(b),
        // so a + lambda c is all that matters.
        let (y, sign) = turn(j, k);
        let u_y = sign * b.sin();
        let (lambda, mu) = if y == i {
            (u_y, b.cos())
        } else {
            (b.cos(), u_y)
        };
        let s = if lambda < 0.0 { -1.0 } else { 1.0 };
        // Minimises (a + d - target_a)^2 + (c - s d - target_c)^2.
        let step = ((target[0] - a) - s * (target[2] - c)) / 2.0;
        let limit = LOCK_TOLERANCE / mu.abs();
        let step = step.max(-limit).min(limit);
        if step == 0.0 || !step.is_finite() {
            return angles;
        }
        self.fit(a + step)
    }
}

/// `v` plus the multiple of 2π that brings it closest to `target`.
fn wrap(v: f64, target: f64) -> f64 {
    let turns = ((target - v) / TAU).round();
    if turns == 0.0 { v } else { v + turns * TAU }
}

fn unwrap_near(angles: [f64; 3], target: [f64; 3]) -> [f64; 3] {
    [
        wrap(angles[0], target[0]),
        wrap(angles[1], target[1]),
        wrap(angles[2], target[2]),
    ]
}

fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|m| (a[m] - b[m]).powi(2)).sum()
}
