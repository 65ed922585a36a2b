//! Exact closest points between two segments, and the capsule distance built on them.

use crate::math::{Real, Vec3};

/// The closest points of two segments `[p1, q1]` and `[p2, q2]`: parameters `s`, `t` in
/// `[0, 1]`, the points `c1 = p1 + s (q1 - p1)` and `c2 = p2 + t (q2 - p2)`, and their distance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Closest {
    /// Parameter of the point on the first segment.
    pub s: Real,
    /// Parameter of the point on the second segment.
    pub t: Real,
    /// The point on the first segment.
    pub c1: Vec3,
    /// The point on the second segment.
    pub c2: Vec3,
    /// `|c1 - c2|`.
    pub distance: Real,
}

/// Exact closest points of segments `[p1, q1]` and `[p2, q2]` (Ericson, *Real-Time Collision
/// Detection*, 5.1.9): the unconstrained minimiser of the two lines, clamped to the first
/// segment, the second's parameter recomputed and clamped, and the first's again. Degenerate
/// segments (points) and parallel segments are handled: for parallel ones `s = 0` is taken
/// first, which gives one of the (many) closest pairs and the exact distance.
pub fn closest_segments(p1: &Vec3, q1: &Vec3, p2: &Vec3, q2: &Vec3) -> Closest {
    let d1 = q1 - p1;
    let d2 = q2 - p2;
    let r = p1 - p2;
    let a = d1.dot(&d1);
    let e = d2.dot(&d2);
    let f = d2.dot(&r);
    // Squared lengths below this count as a point (1e-24 m^2: a 1e-12 m segment).
    const EPS: Real = 1e-24;
    let (s, t) = if a <= EPS && e <= EPS {
        (0.0, 0.0)
    } else if a <= EPS {
        (0.0, (f / e).clamp(0.0, 1.0))
    } else {
        let c = d1.dot(&r);
        if e <= EPS {
            ((-c / a).clamp(0.0, 1.0), 0.0)
        } else {
            let b = d1.dot(&d2);
            let denom = a * e - b * b;
            // Parallel (or nearly): any s works for the lines; take 0 and let the clamps fix it.
            let mut s = if denom > 1e-12 * a * e {
                ((b * f - c * e) / denom).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let mut t = (b * s + f) / e;
            if t < 0.0 {
                t = 0.0;
                s = (-c / a).clamp(0.0, 1.0);
            } else if t > 1.0 {
                t = 1.0;
                s = ((b - c) / a).clamp(0.0, 1.0);
            }
            (s, t)
        }
    };
    let c1 = p1 + d1 * s;
    let c2 = p2 + d2 * t;
    Closest {
        s,
        t,
        c1,
        c2,
        distance: (c1 - c2).norm(),
    }
}

/// Signed distance between two capsules (segments `[p1, q1]`, `[p2, q2]`, radii `r1`, `r2`):
/// the segments' distance less both radii, negative when they overlap.
pub fn capsule_distance(p1: &Vec3, q1: &Vec3, r1: Real, p2: &Vec3, q2: &Vec3, r2: Real) -> Real {
    closest_segments(p1, q1, p2, q2).distance - r1 - r2
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Rng;

    fn brute(p1: &Vec3, q1: &Vec3, p2: &Vec3, q2: &Vec3, n: usize) -> Real {
        let mut best = Real::INFINITY;
        for i in 0..=n {
            let a = p1 + (q1 - p1) * (i as Real / n as Real);
            for k in 0..=n {
                let b = p2 + (q2 - p2) * (k as Real / n as Real);
                best = best.min((a - b).norm());
            }
        }
        best
    }

    fn v(rng: &mut Rng) -> Vec3 {
        Vec3::new(
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
        )
    }

    #[test]
    fn matches_a_sampled_distance_on_random_parallel_and_degenerate_segments() {
        let mut rng = Rng::new(11);
        let n = 300;
        for case in 0..300 {
            let (p1, q1, p2, mut q2) = (v(&mut rng), v(&mut rng), v(&mut rng), v(&mut rng));
            let mut q1 = q1;
            match case % 5 {
                // Parallel: the second segment is the first's direction, shifted and scaled.
                1 => q2 = p2 + (q1 - p1) * rng.range(-1.5, 1.5),
                // Collinear, overlapping.
                2 => {
                    let d = q1 - p1;
                    q2 = p1 + d * 0.7;
                    let p2c = p1 + d * 0.3;
                    let c = closest_segments(&p1, &q1, &p2c, &q2);
                    assert!(c.distance <= 1e-12, "collinear overlap {c:?}");
                    continue;
                }
                // A point and a segment.
                3 => q1 = p1,
                // Two points.
                4 => {
                    q1 = p1;
                    q2 = p2;
                }
                _ => {}
            }
            let c = closest_segments(&p1, &q1, &p2, &q2);
            assert!((0.0..=1.0).contains(&c.s) && (0.0..=1.0).contains(&c.t));
            // The reported points are on the segments and at the reported distance.
            assert!((c.c1 - (p1 + (q1 - p1) * c.s)).norm() < 1e-12);
            assert!((c.c2 - (p2 + (q2 - p2) * c.t)).norm() < 1e-12);
            let b = brute(&p1, &q1, &p2, &q2, n);
            // The sampled minimum is at most one grid step (per segment) above the exact one.
            let grid = ((q1 - p1).norm() + (q2 - p2).norm()) / n as Real;
            assert!(
                c.distance <= b + 1e-12,
                "case {case}: exact {} > sampled {b}",
                c.distance
            );
            assert!(
                b <= c.distance + grid + 1e-12,
                "case {case}: sampled {b} exact {}",
                c.distance
            );
        }
    }

    #[test]
    fn crossing_segments_touch_and_capsules_subtract_radii() {
        let c = closest_segments(
            &Vec3::new(-1.0, 0.0, 0.0),
            &Vec3::new(1.0, 0.0, 0.0),
            &Vec3::new(0.0, -1.0, 0.5),
            &Vec3::new(0.0, 1.0, 0.5),
        );
        assert!((c.distance - 0.5).abs() < 1e-15);
        assert!((c.s - 0.5).abs() < 1e-15 && (c.t - 0.5).abs() < 1e-15);
        let d = capsule_distance(
            &Vec3::new(-1.0, 0.0, 0.0),
            &Vec3::new(1.0, 0.0, 0.0),
            0.1,
            &Vec3::new(0.0, -1.0, 0.5),
            &Vec3::new(0.0, 1.0, 0.5),
            0.15,
        );
        assert!((d - 0.25).abs() < 1e-15);
    }
}
