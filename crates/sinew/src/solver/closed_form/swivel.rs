//! 7R arms whose shoulder and wrist are spherical (S-R-S: axes 1-3 meet at the shoulder point
//! `S`, axes 5-7 at the wrist point `W`, joint 4 the elbow), as the KUKA LBR iiwa, solved for
//! each value of the elbow's swivel angle: up to eight solutions per value.
//!
//! The swivel (arm) angle is the conventional SEW angle of Elias and Wen ("Redundancy
//! parameterization and inverse kinematics of 7-DOF revolute manipulators", 2024): the elbow
//! point `E` turns on a circle about the line from `S` to `W`, and `psi` is the angle, by the
//! right hand about `e = (W - S) / |W - S|`, from the half-plane through that line that holds
//! the reference direction `r` (axis 1's direction at zero, so `psi = 0` puts the elbow on
//! the side of the arm that axis 1 points to, "up" for an arm on the floor) to the half-plane
//! that holds `E`. `E` is the point of axis 4 nearest `S`, a point of links 3 and 4 both.
//!
//! Two poses leave the angle undefined, and both are given a definition here so that every pose
//! has a solution at every angle:
//!
//! - the wrist on axis 1's line (`e` along `r`): the reference half-plane is then the one that
//!   holds a fixed direction across axis 1 (the part of axis 2's direction at zero across axis
//!   1, or any direction across it when axis 2 is parallel to it); the angle jumps there,
//!   as every SEW angle must somewhere;
//! - a stretched (or folded) elbow, `E` on the line: the elbow's half-plane is then the one
//!   that holds the direction `h4 x (W - S)` carried by the arm (axis 4 crossed with the
//!   line, in links 3 and 4); the solutions are flagged singular (the angle then names no
//!   elbow position: the arm turns about the line with the wrist following).
//!
//! With `psi` given, the target gives `W`, hence `|W - S|`, which depends on joint 4 only
//! (subproblem 3: two roots, `q4` and about `-q4` on the iiwa); for each root, the shape of the
//! triangle `S`, `E`, `W` is known and `psi` places it, so the rotation `R = R_1 R_2 R_3`
//! that takes the shoulder-to-elbow and shoulder-to-wrist vectors at zero onto theirs is known;
//! its decomposition about the three shoulder axes has two solutions (subproblem 2, then 1),
//! and the wrist `R_5 R_6 R_7 = (R R_4)^T M` two more (subproblem 2, then 1), shared by both
//! shoulders. Eight in all; fewer at the edges of the reach, none beyond.

use super::geometry::{
    CosSin, TINY, component_roots, intersection, parallel, rot, rot_cs, rotate_cs,
    rotation_onto_cs, two_rotations_cs,
};
use super::{MAX_SOLUTIONS, Poe};
use crate::math::wrap_angle;
use crate::math::{Mat3, Real, Vec3};

/// The constants of one S-R-S arm.
#[derive(Clone, Debug)]
pub struct Swivel {
    h: [Vec3; 7],
    /// The shoulder point.
    s: Vec3,
    /// Shoulder to elbow at zero (`E0 - S`, across axis 4).
    u: Vec3,
    /// Elbow to wrist at zero (`W0 - E0`).
    b: Vec3,
    /// The wrist point at zero.
    w0: Vec3,
    /// The swivel's reference direction (axis 1), and the one used when the wrist is on axis 1.
    reference: Vec3,
    fallback: Vec3,
    /// Half the range of `u . R4 b` over joint 4 (`u` is across axis 4): the shoulder-wrist
    /// distance squared is `|u|^2 + |b|^2 + 2 u . R4 b`.
    amplitude: Real,
    /// [`STRETCHED`] times the arm's size.
    snap: Real,
    /// Unit vectors across axes 3 and 7.
    across3: Vec3,
    across7: Vec3,
    r0: Mat3,
    t0: Vec3,
}

/// The raw solutions of one swivel value: seven angles each and a singular flag.
#[derive(Clone, Debug)]
pub struct Raw7 {
    /// Joint values.
    pub q: [[Real; 7]; MAX_SOLUTIONS],
    /// A joint was left free, or the elbow is stretched.
    pub singular: [bool; MAX_SOLUTIONS],
    /// How many.
    pub n: usize,
}

impl Default for Raw7 {
    fn default() -> Self {
        Raw7 {
            q: [[0.0; 7]; MAX_SOLUTIONS],
            singular: [false; MAX_SOLUTIONS],
            n: 0,
        }
    }
}

impl Raw7 {
    #[inline]
    fn push(&mut self, q: [Real; 7], singular: bool) {
        if self.n < MAX_SOLUTIONS && q.iter().all(|x| x.is_finite()) {
            self.q[self.n] = q;
            self.singular[self.n] = singular;
            self.n += 1;
        }
    }
}

/// The elbow counts as stretched (or folded) when the shoulder-wrist distance is within this
/// fraction of the arm's size of its largest (or smallest): the two roots of joint 4 there are
/// one double root, and the solutions reach the target to that distance. A pose made from a
/// stretched configuration is off the largest distance by the rounding of its forward
/// kinematics (about 1e-14 m on the iiwa), which would otherwise split joint 4's root into two
/// about 4e-7 rad apart.
pub const STRETCHED: Real = 1e-12;

/// The frame of the triangle `S`, `E`, `W` in the arm's zero pose, for the shoulder-to-wrist
/// vector `v`: its direction, the direction across it toward the elbow, and whether the elbow
/// is on the line (`stretched`, or no direction across it; then the direction across is the
/// one across axis 4, `h4 x f1`).
#[inline]
fn triangle(u: &Vec3, h4: &Vec3, v: &Vec3, stretched: bool) -> (Vec3, Vec3, bool) {
    let f1 = v.normalize();
    let across = u - f1 * f1.dot(u);
    let n = across.norm();
    if !stretched && n > TINY * u.norm() {
        return (f1, across / n, false);
    }
    let x = h4.cross(&f1);
    let xn = x.norm();
    let f2 = if xn > TINY {
        x / xn
    } else {
        super::across(&f1)
    };
    (f1, f2, true)
}

impl Swivel {
    /// The plan for `arm` (seven revolute joints), or why it is not an S-R-S arm.
    pub fn recognise(arm: &Poe, tol: Real, ang: Real) -> Result<Swivel, &'static str> {
        if arm.n != 7 {
            return Err("the swivel angle is a parameter of 7-joint arms");
        }
        let (h, p) = (&arm.h, &arm.p);
        let off = |x: &Vec3, k: usize| ((x - p[k]) - h[k] * h[k].dot(&(x - p[k]))).norm();
        let shoulder = if parallel(&h[0], &h[1], ang) || parallel(&h[1], &h[2], ang) {
            None
        } else {
            intersection(&p[0], &h[0], &p[1], &h[1], tol).filter(|s| off(s, 2) <= tol)
        };
        let Some(s) = shoulder else {
            return Err("axes 1-3 do not meet at one point (no spherical shoulder)");
        };
        let wrist = if parallel(&h[4], &h[5], ang) || parallel(&h[5], &h[6], ang) {
            None
        } else {
            intersection(&p[4], &h[4], &p[5], &h[5], tol).filter(|w| off(w, 6) <= tol)
        };
        let Some(w0) = wrist else {
            return Err("axes 5-7 do not meet at one point (no spherical wrist)");
        };
        let e0 = p[3] + h[3] * h[3].dot(&(s - p[3]));
        if (e0 - s).norm() <= tol || off(&w0, 3) <= tol {
            return Err(
                "axis 4 passes through the shoulder or the wrist point: the elbow does not change their distance",
            );
        }
        let reference = h[0];
        let a2 = h[1] - reference * reference.dot(&h[1]);
        let fallback = if a2.norm() > 1e-6 {
            a2.normalize()
        } else {
            super::across(&reference)
        };
        let (u, b) = (e0 - s, w0 - e0);
        let amplitude = u.norm() * (b - h[3] * h[3].dot(&b)).norm();
        Ok(Swivel {
            h: arm.h,
            s,
            u,
            b,
            amplitude,
            snap: STRETCHED * arm.size(),
            w0,
            reference,
            fallback,
            across3: super::across(&h[2]),
            across7: super::across(&h[6]),
            r0: arm.r0,
            t0: arm.t0,
        })
    }

    /// The two unit directions across `e` from which the angle is measured (`n1` at 0, `n2`
    /// at a quarter turn).
    #[inline]
    fn reference_frame(&self, e: &Vec3) -> (Vec3, Vec3) {
        let mut r = self.reference - e * e.dot(&self.reference);
        let mut n = r.norm();
        if n <= super::ANGLE_TOL {
            r = self.fallback - e * e.dot(&self.fallback);
            n = r.norm();
        }
        let n1 = if n > TINY { r / n } else { super::across(e) };
        (n1, e.cross(&n1))
    }

    /// Whether the shoulder-wrist distance `d` is within [`STRETCHED`] of its largest or
    /// smallest.
    #[inline]
    fn stretched(&self, d: Real) -> bool {
        let c = 0.5 * (d * d - self.u.norm_squared() - self.b.norm_squared());
        (c.abs() - self.amplitude).abs() <= d * self.snap
    }

    /// The swivel angle of the configuration `q` (seven joint values; an array, so no other
    /// length can reach it).
    pub fn angle_of(&self, q: &[Real; 7]) -> Real {
        let h = &self.h;
        let r = rot(&h[0], q[0]) * rot(&h[1], q[1]) * rot(&h[2], q[2]);
        let (s4, c4) = q[3].sin_cos();
        let v = self.u + rotate_cs(&h[3], c4, s4, &self.b);
        let (f1, f2, _) = triangle(&self.u, &h[3], &v, self.stretched(v.norm()));
        let e = r * f1;
        let c = r * f2;
        let (n1, n2) = self.reference_frame(&e);
        wrap_angle(n2.dot(&c).atan2(n1.dot(&c)))
    }

    /// The swivel angle of `q` (as [`angle_of`](Self::angle_of)) and its derivative by each of
    /// the seven joints, or `None` where the angle is not a smooth function of `q`: the elbow
    /// within [`STRETCHED`] of stretched or folded, the wrist at the shoulder point or on axis
    /// 1's line (where the reference half-plane jumps).
    ///
    /// With `x = E - S` and `v = W - S` (both turned by joints 1-3 about lines through `S`, `v`
    /// also by joint 4 about its axis through `E`), `e = v / |v|`, `c` the unit part of `x`
    /// across `e` and `n1`, `n2 = e x n1` the reference directions (`n1` the unit part of `r`
    /// across `e`), the angle moves by the turn of `c` about `e` less that of `n1`:
    /// `dpsi = (dx . (e x c) - (e . x) dv . (e x c) / |v|) / |x_perp| + (e . r) dv . n2 / (|r_perp| |v|)`.
    pub fn angle_gradient(&self, q: &[Real; 7]) -> Option<(Real, [Real; 7])> {
        let h = &self.h;
        let r1 = rot(&h[0], q[0]);
        let r12 = r1 * rot(&h[1], q[1]);
        let r = r12 * rot(&h[2], q[2]);
        let (s4, c4) = q[3].sin_cos();
        let local = self.u + rotate_cs(&h[3], c4, s4, &self.b);
        let vn = local.norm();
        if vn <= TINY * (self.u.norm() + self.b.norm()) || self.stretched(vn) {
            return None;
        }
        let v = r * local;
        let x = r * self.u;
        let e = v / vn;
        let xp = x - e * e.dot(&x);
        let xpn = xp.norm();
        let rp = self.reference - e * e.dot(&self.reference);
        let rpn = rp.norm();
        if xpn <= TINY * self.u.norm() || rpn <= super::ANGLE_TOL {
            return None;
        }
        let c = xp / xpn;
        let n1 = rp / rpn;
        let n2 = e.cross(&n1);
        let psi = wrap_angle(n2.dot(&c).atan2(n1.dot(&c)));
        let ec = e.cross(&c);
        let (ex, er) = (e.dot(&x), e.dot(&self.reference));
        let axes = [h[0], r1 * h[1], r12 * h[2], r * h[3]];
        let mut g = [0.0; 7];
        for (k, w) in axes.iter().enumerate() {
            let (dx, dv) = if k < 3 {
                (w.cross(&x), w.cross(&v))
            } else {
                (Vec3::zeros(), w.cross(&(v - x)))
            };
            g[k] = (dx.dot(&ec) - ex * dv.dot(&ec) / vn) / xpn + er * dv.dot(&n2) / (rpn * vn);
        }
        Some((psi, g))
    }

    /// Every solution for the tip pose `(rt, tt)` at the swivel angle `psi`, with `hint` giving
    /// the value of a joint that a singular pose leaves free.
    pub fn solve(&self, rt: &Mat3, tt: &Vec3, psi: Real, hint: &[Real; 7], out: &mut Raw7) {
        out.n = 0;
        let h = &self.h;
        let m = rt * self.r0.transpose();
        let wt = m * (self.w0 - self.t0) + tt;
        let d = wt - self.s;
        let dn = d.norm();
        // The wrist at the shoulder point (only where |SE| = |EW|): no line, any direction.
        let at_shoulder = dn <= TINY * (self.u.norm() + self.b.norm());
        let e = if at_shoulder { self.reference } else { d / dn };
        let (n1, n2) = self.reference_frame(&e);
        let (sp, cp) = psi.sin_cos();
        let c = n1 * cp + n2 * sp;
        let g3 = e.cross(&c);
        // |u + R4 b| = |d|: u . R4 b = (|d|^2 - |u|^2 - |b|^2) / 2, snapped to the edge of its
        // range (one double root) within STRETCHED of it.
        let mut c4 = 0.5 * (dn * dn - self.u.norm_squared() - self.b.norm_squared());
        let snapped = (c4.abs() - self.amplitude).abs() <= dn * self.snap;
        if snapped {
            c4 = self.amplitude.copysign(c4);
        }
        let r4: CosSin = component_roots(&self.u, &h[3], &self.b, c4, hint[3]);
        for i4 in 0..r4.n {
            let (c4, s4) = (r4.c[i4], r4.s[i4]);
            let q4 = r4.angle(i4);
            let v = self.u + rotate_cs(&h[3], c4, s4, &self.b);
            let (f1, f2, stretched) = triangle(&self.u, &h[3], &v, snapped);
            let f3 = f1.cross(&f2);
            // R = [e c g3] [f1 f2 f3]^T.
            let r = e * f1.transpose() + c * f2.transpose() + g3 * f3.transpose();
            // The wrist: R5 R6 R7 = (R R4)^T M, axis 7 first.
            let nrot = (r * rot_cs(&h[3], c4, s4)).transpose() * m;
            let axis7 = nrot * h[6];
            let (wrists, nw, wany) = two_rotations_cs(&h[4], &h[5], &h[6], &axis7, hint[4]);
            let mut wq = [[0.0; 3]; 2];
            let mut wfree = [false; 2];
            for (j, w) in wrists[..nw].iter().enumerate() {
                let back =
                    (rot_cs(&h[4], w.c1, w.s1) * rot_cs(&h[5], w.c2, w.s2)).transpose() * nrot;
                // Axis 7 on axis 5 (wrist singular): joint 5 took the hint.
                let (q7, free7) =
                    match rotation_onto_cs(&h[6], &self.across7, &(back * self.across7)) {
                        Some((t, _, _)) => (t, false),
                        None => (hint[6], true),
                    };
                wq[j] = [w.t1, w.t2, q7];
                wfree[j] = w.free1 || free7 || wany;
            }
            // The shoulder: R = R1 R2 R3, axis 3 first.
            let axis3 = r * h[2];
            let (shoulders, ns, sany) = two_rotations_cs(&h[0], &h[1], &h[2], &axis3, hint[0]);
            for sh in &shoulders[..ns] {
                let back =
                    (rot_cs(&h[0], sh.c1, sh.s1) * rot_cs(&h[1], sh.c2, sh.s2)).transpose() * r;
                let q3 = rotation_onto_cs(&h[2], &self.across3, &(back * self.across3))
                    .map(|x| x.0)
                    .unwrap_or(hint[2]);
                for j in 0..nw {
                    let [q5, q6, q7] = wq[j];
                    out.push(
                        [sh.t1, sh.t2, q3, q4, q5, q6, q7],
                        stretched || at_shoulder || r4.any || sh.free1 || sany || wfree[j],
                    );
                }
            }
        }
    }
}
