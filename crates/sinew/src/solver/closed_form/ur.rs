//! Arms with three parallel axes in the middle (joints 2, 3 and 4, as the UR3/UR5/UR10) and
//! the axes of joints 5 and 6 meeting at a point: up to eight solutions, two per choice of
//! shoulder, wrist and elbow.
//!
//! With `h` the common direction of axes 2-4, `R_i = rot(h_i, q_i)` and `M` the rotation of the
//! whole product of exponentials, everything below follows from two facts: a turn about an axis
//! parallel to `h` keeps a vector's component along `h`, and the point `c` where axes 5 and 6
//! meet moves with joints 1-4 only.
//!
//! 1. Joints 2-4 keep the `h` component of `c` relative to axis 2, so `R_1` must give the target
//!    wrist point that component: subproblem 4 for `q1` (the shoulder, two roots).
//! 2. The direction of axis 6 in the target, `M h6`, seen through `R_1`, must have the
//!    component `h . R_5 h6` along `h`: subproblem 4 for `q5` (the wrist, two roots).
//! 3. `h^T R_1^T M = h^T R_5 R_6`: subproblem 1 for `q6`.
//! 4. `R_2 R_3 R_4 = R_1^T M R_6^T R_5^T` is a turn about `h` by `q2 + q3 + q4` (with the signs
//!    of the axes): subproblem 1 for that sum.
//! 5. With the sum known, the point of axis 4 is where the target wrist point, moved back by
//!    joint 1 and by the turn of the sum, puts it; joints 2 and 3 reach it as a planar two-link
//!    arm: subproblem 3 for `q3` (the elbow, two roots) and subproblem 1 for `q2`.

use super::geometry::{CosSin, component_roots, rotate_cs, rotation_onto, rotation_onto_cs, wrap};
use super::{Poe, Raw};
use crate::math::{Mat3, Real, Vec3};

/// The constants of one arm of this kind.
#[derive(Clone, Debug)]
pub struct ThreeParallel {
    h: [Vec3; 6],
    p: [Vec3; 6],
    /// Axis 2's direction, the common direction.
    k: Vec3,
    /// Signs of axes 3 and 4 relative to `k`.
    s3: Real,
    s4: Real,
    /// A unit vector across `k`.
    across: Vec3,
    /// Where axes 5 and 6 meet, at zero.
    c0: Vec3,
    /// `k . (c0 - p1)`.
    c_component: Real,
    r0: Mat3,
    t0: Vec3,
}

impl ThreeParallel {
    /// The plan for `arm`, or `None` when its geometry is not of this kind (within `tol` [m],
    /// `ang` [rad]).
    pub fn recognise(arm: &Poe, tol: Real, ang: Real) -> Option<ThreeParallel> {
        use super::geometry::{intersection, parallel};
        let h = arm.h6();
        let p = arm.p6();
        let k = h[1];
        if !(parallel(&h[1], &h[2], ang) && parallel(&h[2], &h[3], ang)) {
            return None;
        }
        if parallel(&h[0], &k, ang) || parallel(&h[4], &k, ang) || parallel(&h[4], &h[5], ang) {
            return None;
        }
        let c0 = intersection(&p[4], &h[4], &p[5], &h[5], tol)?;
        let across = super::across(&k);
        Some(ThreeParallel {
            h,
            p,
            k,
            s3: h[2].dot(&k).signum(),
            s4: h[3].dot(&k).signum(),
            across,
            c0,
            c_component: k.dot(&(c0 - p[0])),
            r0: arm.r0,
            t0: arm.t0,
        })
    }

    /// Every solution for the pose `(rt, tt)` of the tip, with `hint` giving the value of a
    /// joint that a singular pose leaves free. The roots are carried as cosines and sines: the
    /// only trigonometry is one `atan2` per joint value returned.
    pub fn solve(&self, rt: &Mat3, tt: &Vec3, hint: &[Real; 6], out: &mut Raw) {
        let (h, p, k) = (&self.h, &self.p, &self.k);
        let m = rt * self.r0.transpose();
        let mt = m.transpose();
        // The wrist point in the target: the whole motion applied to c0.
        let ct = m * (self.c0 - self.t0) + tt;
        let axis6 = m * h[5];
        let c0p4 = self.c0 - p[3];
        // q1 enters as R_1^T: the roots are -q1.
        let r1 = component_roots(k, &h[0], &(ct - p[0]), self.c_component, -hint[0]);
        for i1 in 0..r1.n {
            let q1 = -r1.angle(i1);
            // R_1^T = rot(h1, -q1): cosine c1, sine -s1 of q1 is the root itself.
            let (c1t, s1t) = (r1.c[i1], r1.s[i1]);
            let back1 = |v: &Vec3| rotate_cs(&h[0], c1t, s1t, v);
            let turn1 = |v: &Vec3| rotate_cs(&h[0], c1t, -s1t, v);
            let r5 = component_roots(k, &h[4], &h[5], k.dot(&back1(&axis6)), hint[4]);
            let b6 = mt * turn1(k);
            // The point of axis 4 after joints 2 and 3 is v - R_234 (c0 - p4).
            let v = back1(&(ct - p[0])) + p[0];
            for i5 in 0..r5.n {
                let q5 = r5.angle(i5);
                let (c5, s5) = (r5.c[i5], r5.s[i5]);
                let a6 = rotate_cs(&h[4], c5, -s5, k);
                // -q6 turns a6 onto b6 about axis 6.
                let (q6, c6, s6, free6) = match rotation_onto_cs(&h[5], &a6, &b6) {
                    Some((t, c, s)) => (-t, c, s, false),
                    None => {
                        let (s, c) = (-hint[5]).sin_cos();
                        (hint[5], c, s, true)
                    }
                };
                // R_234 x = R_1^T M R_6^T R_5^T x.
                let r234 = |x: &Vec3| {
                    back1(&(m * rotate_cs(&h[5], c6, s6, &rotate_cs(&h[4], c5, -s5, x))))
                };
                let Some(sum) = rotation_onto(k, &self.across, &r234(&self.across)) else {
                    continue;
                };
                let u = v - r234(&c0p4);
                let r3 = component_roots_distance(&h[2], &p[2], &(p[3] - p[2]), &p[1], &u, hint[2]);
                for i3 in 0..r3.n {
                    let q3 = r3.angle(i3);
                    let x = rotate_cs(&h[2], r3.c[i3], r3.s[i3], &(p[3] - p[2])) + p[2] - p[1];
                    let (q2, free2) = match rotation_onto(&h[1], &x, &(u - p[1])) {
                        Some(t) => (t, false),
                        // Axis 4 on axis 2: joint 2 is free.
                        None => (hint[1], true),
                    };
                    let q4 = self.s4 * (sum - q2 - self.s3 * q3);
                    let singular = r1.any || r5.any || free6 || r3.any || free2;
                    out.push([q1, q2, q3, wrap(q4), q5, wrap(q6)], singular);
                }
            }
        }
    }
}

/// Subproblem 3 as [`component_roots`]: the angles that put `c + rot(k, t) a` at the distance
/// of `target` from `s`.
#[inline]
fn component_roots_distance(
    k: &Vec3,
    c: &Vec3,
    a: &Vec3,
    s: &Vec3,
    target: &Vec3,
    free: Real,
) -> CosSin {
    let u = c - s;
    let d = 0.5 * ((target - s).norm_squared() - u.norm_squared() - a.norm_squared());
    component_roots(&u, k, a, d, free)
}
