//! The geometric subproblems the closed-form solvers are built from (after Paden and Kahan):
//! a rotation about an axis that takes one vector to another ([`rotation_onto`], subproblem 1),
//! the angles that give a rotated vector a prescribed component along a direction
//! ([`component_angles`], subproblem 4), and the two that reduce to it: a rotated point at a
//! prescribed distance from another point ([`distance_angles`], subproblem 3) and two rotations
//! about two axes that take a vector to another ([`two_rotations`], subproblem 2).
//!
//! Angles are in `(-pi, pi]`. An equation that every angle solves (a vector on the axis) is
//! [`Roots::Any`]; the caller picks a representative.

use crate::math::{Mat3, Real, Vec3, wrap_angle};

/// Relative tolerance of a root at the edge of its range: `|cos| <= 1 + EDGE` still has a
/// (double) root, clamped. A target this far out of reach is reached to about this fraction of
/// the arm's size.
pub const EDGE: Real = 1e-10;

/// Below this relative size a vector counts as zero (an axis through the point, a component
/// equation that does not depend on the angle).
pub const TINY: Real = 1e-12;

/// The solutions of a one-angle equation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Roots {
    /// No angle solves it.
    None,
    /// One angle (a double root: the edge of the range).
    One(Real),
    /// Two distinct angles.
    Two(Real, Real),
    /// Every angle solves it.
    Any,
}

impl Roots {
    /// The roots as up to two angles, with `free` standing for every angle.
    #[inline]
    pub fn angles(self, free: Real) -> ([Real; 2], usize) {
        match self {
            Roots::None => ([0.0; 2], 0),
            Roots::One(a) => ([a, 0.0], 1),
            Roots::Two(a, b) => ([a, b], 2),
            Roots::Any => ([free, 0.0], 1),
        }
    }
}

/// `(sin t, cos t)` of the value a free joint takes, out of line: inlined, the compiler works
/// it out ahead on every solve (the sine and cosine may be computed speculatively), when only
/// a singular pose needs it.
#[cold]
#[inline(never)]
pub fn free_sin_cos(t: Real) -> (Real, Real) {
    t.sin_cos()
}

/// The rotation by `angle` about the unit axis `k` (Rodrigues).
#[inline]
pub fn rot(k: &Vec3, angle: Real) -> Mat3 {
    let (s, c) = angle.sin_cos();
    rot_cs(k, c, s)
}

/// The vector `p` turned by `angle` about the unit axis `k`.
#[inline]
pub fn rotate(k: &Vec3, angle: Real, p: &Vec3) -> Vec3 {
    let (s, c) = angle.sin_cos();
    p * c + k.cross(p) * s + k * (k.dot(p) * (1.0 - c))
}

/// Subproblem 1: the angle `t` of a rotation about the unit axis `k` with `rot(k, t) p = q`, for
/// `p` and `q` with the same component along `k` and the same length (their parts across `k`
/// are matched in direction only). `None` when `p` or `q` lies on the axis (every angle, or
/// none, turns it).
#[inline]
pub fn rotation_onto(k: &Vec3, p: &Vec3, q: &Vec3) -> Option<Real> {
    let pp = p - k * k.dot(p);
    let qp = q - k * k.dot(q);
    let scale = p.norm_squared().max(q.norm_squared());
    if pp.norm_squared() <= TINY * TINY * scale || qp.norm_squared() <= TINY * TINY * scale {
        return None;
    }
    Some(k.dot(&pp.cross(&qp)).atan2(pp.dot(&qp)))
}

/// The roots of a one-angle equation as cosines and sines (no trigonometry to find them, none
/// to turn by them): `n` of them (0, 1 or 2); `any` when every angle solved it and the one
/// given is the caller's free value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CosSin {
    /// How many.
    pub n: usize,
    /// Every angle solved it.
    pub any: bool,
    /// Cosines.
    pub c: [Real; 2],
    /// Sines.
    pub s: [Real; 2],
}

impl CosSin {
    const NONE: CosSin = CosSin {
        n: 0,
        any: false,
        c: [0.0; 2],
        s: [0.0; 2],
    };

    /// Root `i` as an angle in `(-pi, pi]`.
    #[inline]
    pub fn angle(&self, i: usize) -> Real {
        self.s[i].atan2(self.c[i])
    }
}

/// Subproblem 4 with its roots as cosines and sines: the angles `t` with
/// `h . rot(k, t) p = d` (`k` a unit axis); `free` stands for every angle when any solves it.
#[inline]
pub fn component_roots(h: &Vec3, k: &Vec3, p: &Vec3, d: Real, free: Real) -> CosSin {
    let kp = k.dot(p);
    let hk = h.dot(k);
    // h . rot p = hk kp + cos t (h . p_perp) + sin t (h . (k x p)).
    let a = h.dot(p) - hk * kp;
    let b = h.dot(&k.cross(p));
    let c = d - hk * kp;
    let r = (a * a + b * b).sqrt();
    let scale = h.norm() * p.norm() + d.abs();
    if r <= TINY * scale {
        if c.abs() <= EDGE * scale.max(Real::MIN_POSITIVE) {
            let (s, c) = free_sin_cos(free);
            return CosSin {
                n: 1,
                any: true,
                c: [c, 0.0],
                s: [s, 0.0],
            };
        }
        return CosSin::NONE;
    }
    let x = c / r;
    if x.abs() > 1.0 + EDGE {
        return CosSin::NONE;
    }
    let x = x.clamp(-1.0, 1.0);
    // cos(t - phi) = x with cos phi = a / r, sin phi = b / r; the half-width's sine from
    // (1 - x)(1 + x) keeps its precision near the edges.
    let (cp, sp) = (a / r, b / r);
    let sh = ((1.0 - x) * (1.0 + x)).sqrt();
    // Roots closer than this to the edge are one double root: they are known only to about
    // the square root of the rounding error there, and the edge itself solves the equation to
    // within the square of their distance.
    if sh <= super::DUPLICATE {
        let sign = if x > 0.0 { 1.0 } else { -1.0 };
        return CosSin {
            n: 1,
            any: false,
            c: [cp * sign, 0.0],
            s: [sp * sign, 0.0],
        };
    }
    CosSin {
        n: 2,
        any: false,
        c: [cp * x - sp * sh, cp * x + sp * sh],
        s: [sp * x + cp * sh, sp * x - cp * sh],
    }
}

/// Subproblem 4 for fixed `h`, `k` and `p` (only `d` varying): [`component_roots`] with its
/// constants worked out once, and the roots' angles from one `atan2` (the two roots are
/// `phi +- theta` about a fixed phase `phi`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Component {
    /// `(h . k) (k . p)`.
    hk_kp: Real,
    /// `|h| |p|`.
    hp: Real,
    /// `|a, b|`, the amplitude of the angle's part.
    r: Real,
    /// `cos phi`, `sin phi`.
    cp: Real,
    sp: Real,
    /// `phi` and `phi + pi`, in `[-pi, pi]`.
    phi: Real,
    phi_opposite: Real,
}

impl Component {
    /// The equation `h . rot(k, t) p = d` (`k` a unit axis) for every `d`.
    pub fn new(h: &Vec3, k: &Vec3, p: &Vec3) -> Component {
        let kp = k.dot(p);
        let hk = h.dot(k);
        let a = h.dot(p) - hk * kp;
        let b = h.dot(&k.cross(p));
        let r = (a * a + b * b).sqrt();
        let (cp, sp) = if r > 0.0 { (a / r, b / r) } else { (1.0, 0.0) };
        Component {
            hk_kp: hk * kp,
            hp: h.norm() * p.norm(),
            r,
            cp,
            sp,
            phi: sp.atan2(cp),
            phi_opposite: (-sp).atan2(-cp),
        }
    }

    /// The roots for `d`, as [`component_roots`] gives them (the same cases, tolerances and
    /// order), with their angles; `free` stands for every angle when any solves it.
    #[inline]
    pub fn roots(&self, d: Real, free: Real) -> (CosSin, [Real; 2]) {
        let c = d - self.hk_kp;
        let scale = self.hp + d.abs();
        if self.r <= TINY * scale {
            if c.abs() <= EDGE * scale.max(Real::MIN_POSITIVE) {
                let (s, c) = free_sin_cos(free);
                let r = CosSin {
                    n: 1,
                    any: true,
                    c: [c, 0.0],
                    s: [s, 0.0],
                };
                return (r, [s.atan2(c), 0.0]);
            }
            return (CosSin::NONE, [0.0; 2]);
        }
        let x = c / self.r;
        if x.abs() > 1.0 + EDGE {
            return (CosSin::NONE, [0.0; 2]);
        }
        let x = x.clamp(-1.0, 1.0);
        let (cp, sp) = (self.cp, self.sp);
        let sh = ((1.0 - x) * (1.0 + x)).sqrt();
        if sh <= super::DUPLICATE {
            let (sign, t) = if x > 0.0 {
                (1.0, self.phi)
            } else {
                (-1.0, self.phi_opposite)
            };
            let r = CosSin {
                n: 1,
                any: false,
                c: [cp * sign, 0.0],
                s: [sp * sign, 0.0],
            };
            return (r, [t, 0.0]);
        }
        // The half-width theta in [0, pi]: cos theta = x, sin theta = sh.
        let theta = sh.atan2(x);
        let r = CosSin {
            n: 2,
            any: false,
            c: [cp * x - sp * sh, cp * x + sp * sh],
            s: [sp * x + cp * sh, sp * x - cp * sh],
        };
        (
            r,
            [wrap_angle(self.phi + theta), wrap_angle(self.phi - theta)],
        )
    }
}

/// Subproblem 4: the angles `t` with `h . rot(k, t) p = d` (`k` a unit axis).
#[inline]
pub fn component_angles(h: &Vec3, k: &Vec3, p: &Vec3, d: Real) -> Roots {
    let r = component_roots(h, k, p, d, 0.0);
    match (r.n, r.any) {
        (0, _) => Roots::None,
        (_, true) => Roots::Any,
        (1, _) => Roots::One(r.angle(0)),
        _ => Roots::Two(r.angle(0), r.angle(1)),
    }
}

/// Subproblem 1 with the angle's cosine and sine: `(t, cos t, sin t)` of the rotation about the
/// unit axis `k` with `rot(k, t) p = q` (see [`rotation_onto`]); `None` when `p` or `q` lies on
/// the axis.
#[inline]
pub fn rotation_onto_cs(k: &Vec3, p: &Vec3, q: &Vec3) -> Option<(Real, Real, Real)> {
    let pp = p - k * k.dot(p);
    let qp = q - k * k.dot(q);
    let scale = p.norm_squared().max(q.norm_squared());
    let (np, nq) = (pp.norm_squared(), qp.norm_squared());
    if np <= TINY * TINY * scale || nq <= TINY * TINY * scale {
        return None;
    }
    let n = (np * nq).sqrt();
    let (c, s) = (pp.dot(&qp), k.dot(&pp.cross(&qp)));
    Some((s.atan2(c), c / n, s / n))
}

/// The vector `p` turned about the unit axis `k` by the angle of cosine `c` and sine `s`.
#[inline]
pub fn rotate_cs(k: &Vec3, c: Real, s: Real, p: &Vec3) -> Vec3 {
    p * c + k.cross(p) * s + k * (k.dot(p) * (1.0 - c))
}

/// A fixed vector `p` turned about a fixed unit axis `k` ([`rotate_cs`] with its constant
/// parts worked out once): `rot(k, t) p = perp cos t + cross sin t + along`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Turn {
    perp: Vec3,
    cross: Vec3,
    along: Vec3,
}

impl Turn {
    /// `p` turned about `k`.
    pub fn new(k: &Vec3, p: &Vec3) -> Turn {
        let along = k * k.dot(p);
        Turn {
            perp: p - along,
            cross: k.cross(p),
            along,
        }
    }

    /// The vector turned by the angle of cosine `c` and sine `s`.
    #[inline]
    pub fn at(&self, c: Real, s: Real) -> Vec3 {
        self.perp * c + self.cross * s + self.along
    }
}

/// Subproblem 3: the angles `t` that put the point `c + rot(k, t) a` (a point `a` from the axis
/// point `c`, turned about the unit axis `k`) at the distance `delta` from the point `s`.
#[inline]
pub fn distance_angles(k: &Vec3, c: &Vec3, a: &Vec3, s: &Vec3, delta: Real) -> Roots {
    // |c - s + R a|^2 = |c - s|^2 + |a|^2 + 2 (c - s) . R a.
    let u = c - s;
    let d = 0.5 * (delta * delta - u.norm_squared() - a.norm_squared());
    component_angles(&u, k, a, d)
}

/// Subproblem 2: the pairs `(t1, t2)` with `rot(k1, t1) rot(k2, t2) p = q` (unit axes, `p` and
/// `q` of the same length), up to two; `free` stands for an angle that any value serves. Returns
/// the pairs and how many.
#[inline]
pub fn two_rotations(
    k1: &Vec3,
    k2: &Vec3,
    p: &Vec3,
    q: &Vec3,
    free: Real,
) -> ([(Real, Real); 2], usize) {
    // rot(k2, t2) p = rot(k1, -t1) q: both have q's component along k1.
    let mut out = [(0.0, 0.0); 2];
    let mut n = 0;
    let (t2s, m) = component_angles(k1, k2, p, k1.dot(q)).angles(free);
    for &t2 in &t2s[..m] {
        let v = rotate(k2, t2, p);
        let t1 = rotation_onto(k1, &v, q).unwrap_or(free);
        out[n] = (wrap_angle(t1), t2);
        n += 1;
    }
    (out, n)
}

/// The rotation about the unit axis `k` by the angle of cosine `c` and sine `s` (as [`rot`]).
#[inline]
pub fn rot_cs(k: &Vec3, c: Real, s: Real) -> Mat3 {
    let t = 1.0 - c;
    let (x, y, z) = (k.x, k.y, k.z);
    Mat3::new(
        c + x * x * t,
        x * y * t - z * s,
        x * z * t + y * s,
        y * x * t + z * s,
        c + y * y * t,
        y * z * t - x * s,
        z * x * t - y * s,
        z * y * t + x * s,
        c + z * z * t,
    )
}

/// One pair of [`two_rotations_cs`]: the angles with their cosines and sines, and whether the
/// first was left free (the rotated vector on the first axis: it took the caller's value).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PairCs {
    /// First angle, its cosine and sine.
    pub t1: Real,
    /// Cosine of `t1`.
    pub c1: Real,
    /// Sine of `t1`.
    pub s1: Real,
    /// Second angle.
    pub t2: Real,
    /// Cosine of `t2`.
    pub c2: Real,
    /// Sine of `t2`.
    pub s2: Real,
    /// `t1` was free.
    pub free1: bool,
}

/// Subproblem 2 as [`two_rotations`], the angles carried with their cosines and sines; also
/// whether every second angle solved the component equation (then `free` took its place).
#[inline]
pub fn two_rotations_cs(
    k1: &Vec3,
    k2: &Vec3,
    p: &Vec3,
    q: &Vec3,
    free: Real,
) -> ([PairCs; 2], usize, bool) {
    let mut out = [PairCs::default(); 2];
    let r = component_roots(k1, k2, p, k1.dot(q), free);
    for i in 0..r.n {
        let (c2, s2) = (r.c[i], r.s[i]);
        let v = rotate_cs(k2, c2, s2, p);
        let (t1, c1, s1, free1) = match rotation_onto_cs(k1, &v, q) {
            Some((t, c, s)) => (t, c, s, false),
            None => {
                let (s, c) = free_sin_cos(free);
                (wrap_angle(free), c, s, true)
            }
        };
        out[i] = PairCs {
            t1,
            c1,
            s1,
            t2: s2.atan2(c2),
            c2,
            s2,
            free1,
        };
    }
    (out, r.n, r.any)
}

/// True when the unit vectors `a` and `b` are parallel (or opposite) within `tol` [rad].
#[inline]
pub fn parallel(a: &Vec3, b: &Vec3, tol: Real) -> bool {
    a.cross(b).norm() <= tol
}

/// The point where the lines `p1 + s h1` and `p2 + t h2` (unit directions, not parallel) meet,
/// or `None` when they pass further apart than `tol`.
pub fn intersection(p1: &Vec3, h1: &Vec3, p2: &Vec3, h2: &Vec3, tol: Real) -> Option<Vec3> {
    let n = h1.cross(h2);
    let nn = n.norm_squared();
    if nn <= TINY * TINY {
        return None;
    }
    let d = p2 - p1;
    if (d.dot(&n)).abs() / nn.sqrt() > tol {
        return None;
    }
    // Closest points: s = ((d x h2) . n) / |n|^2, t = ((d x h1) . n) / |n|^2.
    let s = d.cross(h2).dot(&n) / nn;
    let t = d.cross(h1).dot(&n) / nn;
    Some(0.5 * ((p1 + h1 * s) + (p2 + h2 * t)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit(x: Real, y: Real, z: Real) -> Vec3 {
        Vec3::new(x, y, z).normalize()
    }

    #[test]
    fn rotation_matches_rotate() {
        let k = unit(0.3, -0.5, 0.8);
        let p = Vec3::new(0.2, 1.1, -0.7);
        let r = rot(&k, 0.9) * p;
        assert!((r - rotate(&k, 0.9, &p)).norm() < 1e-15);
        let na = crate::math::Quat::from_axis_angle(&nalgebra::Unit::new_normalize(k), 0.9) * p;
        assert!((r - na).norm() < 1e-15);
    }

    #[test]
    fn subproblem_one_inverts_a_rotation() {
        let k = unit(0.1, 0.9, -0.2);
        let p = Vec3::new(0.4, -0.3, 1.2);
        for &t in &[-3.0, -1.2, 0.0, 0.5, 3.1] {
            let q = rotate(&k, t, &p);
            let s = rotation_onto(&k, &p, &q).unwrap();
            assert!((wrap_angle(s - t)).abs() < 1e-13, "{s} vs {t}");
        }
        assert_eq!(rotation_onto(&k, &(k * 2.0), &(k * 2.0)), None);
    }

    #[test]
    fn subproblem_four_finds_both_roots_and_the_edges() {
        let h = unit(1.0, 0.2, 0.4);
        let k = unit(0.0, 0.3, 1.0);
        let p = Vec3::new(0.5, -0.2, 0.1);
        for &t in &[-2.0, 0.3, 1.7] {
            let d = h.dot(&rotate(&k, t, &p));
            let (a, n) = component_angles(&h, &k, &p, d).angles(0.0);
            assert_eq!(n, 2);
            assert!(a[..n].iter().any(|&s| wrap_angle(s - t).abs() < 1e-12));
            for &s in &a[..n] {
                assert!((h.dot(&rotate(&k, s, &p)) - d).abs() < 1e-14);
            }
        }
        // The largest component: one root; beyond it, none.
        let dmax = (0..20000)
            .map(|i| h.dot(&rotate(&k, i as Real * 1e-4 * std::f64::consts::TAU, &p)))
            .fold(Real::MIN, Real::max);
        assert!(matches!(
            component_angles(&h, &k, &p, dmax * 1.001),
            Roots::None
        ));
        // A vector on the axis: every angle or none.
        assert_eq!(component_angles(&h, &k, &k, h.dot(&k)), Roots::Any);
        assert_eq!(component_angles(&h, &k, &k, h.dot(&k) + 0.5), Roots::None);
    }

    #[test]
    fn a_prepared_component_equation_has_the_roots_of_the_general_one() {
        let h = unit(1.0, 0.2, 0.4);
        let k = unit(0.0, 0.3, 1.0);
        let p = Vec3::new(0.5, -0.2, 0.1);
        let prepared = Component::new(&h, &k, &p);
        let dmax = prepared.hk_kp + prepared.r;
        let dmin = prepared.hk_kp - prepared.r;
        let mut ds: Vec<Real> = (0..=200)
            .map(|i| dmin + (dmax - dmin) * i as Real / 200.0)
            .collect();
        // Beyond the edges, at them and within rounding of them.
        ds.extend([dmax * 1.001, dmin * 1.001, dmax, dmin, dmax * (1.0 + 1e-14)]);
        for d in ds {
            let (r, t) = prepared.roots(d, 0.3);
            let g = component_roots(&h, &k, &p, d, 0.3);
            assert_eq!((r.n, r.any), (g.n, g.any), "d = {d}");
            for i in 0..r.n {
                assert!((r.c[i] - g.c[i]).abs() < 1e-15 && (r.s[i] - g.s[i]).abs() < 1e-15);
                // The angle is the root's own, and solves the equation.
                assert!(wrap_angle(t[i] - g.angle(i)).abs() < 1e-15, "d = {d}");
                if r.n == 2 {
                    assert!((h.dot(&rotate(&k, t[i], &p)) - d).abs() < 1e-14);
                }
            }
        }
        // A vector on the axis: every angle (the free one) or none.
        let on_axis = Component::new(&h, &k, &(k * 0.7));
        let (r, t) = on_axis.roots(h.dot(&k) * 0.7, 0.3);
        assert!(r.any && r.n == 1 && (t[0] - 0.3).abs() < 1e-15);
        assert_eq!(on_axis.roots(h.dot(&k) * 0.7 + 0.5, 0.3).0.n, 0);
    }

    #[test]
    fn subproblem_two_inverts_two_rotations() {
        let k1 = unit(0.0, 0.0, 1.0);
        let k2 = unit(0.0, 1.0, 0.2);
        let p = Vec3::new(0.3, 0.1, 0.9);
        let q = rotate(&k1, 0.7, &rotate(&k2, -1.1, &p));
        let (s, n) = two_rotations(&k1, &k2, &p, &q, 0.0);
        assert_eq!(n, 2);
        for &(t1, t2) in &s[..n] {
            assert!((rotate(&k1, t1, &rotate(&k2, t2, &p)) - q).norm() < 1e-13);
        }
        assert!(
            s.iter()
                .any(|&(a, b)| (a - 0.7).abs() < 1e-12 && (b + 1.1).abs() < 1e-12)
        );
    }

    #[test]
    fn lines_meet_where_they_cross() {
        let x = intersection(
            &Vec3::new(1.0, 0.0, 0.0),
            &Vec3::y(),
            &Vec3::new(0.0, 2.0, 0.0),
            &Vec3::x(),
            1e-9,
        )
        .unwrap();
        assert!((x - Vec3::new(1.0, 2.0, 0.0)).norm() < 1e-15);
        assert!(
            intersection(
                &Vec3::new(1.0, 0.0, 0.0),
                &Vec3::y(),
                &Vec3::new(0.0, 2.0, 0.1),
                &Vec3::x(),
                1e-9
            )
            .is_none()
        );
    }

    #[test]
    fn wrap_stays_in_range() {
        use std::f64::consts::PI;
        assert_eq!(wrap_angle(PI), PI);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-15);
        assert!((wrap_angle(7.0) - (7.0 - 2.0 * PI)).abs() < 1e-15);
        // Within a turn of the range and beyond: in (-pi, pi], a whole number of turns away.
        let mut rng = crate::math::Rng::new(3);
        for i in 0..20_000 {
            let x = rng.range(-1.0, 1.0) * if i % 2 == 0 { 3.0 * PI } else { 40.0 };
            let y = wrap_angle(x);
            assert!(y > -PI && y <= PI, "wrap_angle({x}) = {y}");
            let turns = (x - y) / std::f64::consts::TAU;
            assert!(
                (turns - turns.round()).abs() < 1e-12,
                "wrap_angle({x}) = {y}"
            );
        }
    }
}
