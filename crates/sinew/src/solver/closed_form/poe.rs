//! The arm read as a product of exponentials ([`Poe`]): the geometry the closed forms recognise.

use super::*;

/// A chain's motion as a product of exponentials: each joint's unit axis and a point on it at
/// zero, and the tip's pose at zero, all in the base frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Poe {
    /// Joints (6 or 7).
    pub n: usize,
    /// Axes.
    pub h: [Vec3; MAX_CLOSED_DOF],
    /// Points on the axes.
    pub p: [Vec3; MAX_CLOSED_DOF],
    /// Tip rotation at zero.
    pub r0: Mat3,
    /// Tip position at zero.
    pub t0: Vec3,
}

impl Poe {
    /// The product of exponentials of a chain of revolute joints.
    pub fn of_chain(chain: &SerialChain) -> Result<Poe, ClosedFormError> {
        let n = chain.dof();
        if !(6..=MAX_CLOSED_DOF).contains(&n) {
            return Err(ClosedFormError::JointCount {
                expected: 6,
                dof: n,
            });
        }
        if let Some(index) = (0..n).find(|&k| chain.is_prismatic_at(k)) {
            return Err(ClosedFormError::Prismatic { index });
        }
        let mut st = SerialState::default();
        chain.forward_at(&[0.0; MAX_CLOSED_DOF][..n], &mut st);
        let mut out = Poe {
            n,
            h: [Vec3::zeros(); MAX_CLOSED_DOF],
            p: [Vec3::zeros(); MAX_CLOSED_DOF],
            r0: st.tip_rotation,
            t0: st.tip_position,
        };
        out.h[..n].copy_from_slice(&st.axis[..n]);
        out.p[..n].copy_from_slice(&st.origin[..n]);
        Ok(out)
    }

    pub(super) fn h6(&self) -> [Vec3; 6] {
        std::array::from_fn(|k| self.h[k])
    }

    pub(super) fn p6(&self) -> [Vec3; 6] {
        std::array::from_fn(|k| self.p[k])
    }

    /// The size of the arm: the distance from the base to the tip through the axis points.
    pub(super) fn size(&self) -> Real {
        let mut s = self.p[0].norm();
        for k in 1..self.n {
            s += (self.p[k] - self.p[k - 1]).norm();
        }
        s + (self.t0 - self.p[self.n - 1]).norm()
    }

    /// Checks that the arm has at most [`MAX_CLOSED_DOF`] joints (`n` is a public field):
    /// [`ClosedFormError::JointCount`] otherwise.
    fn check_n(&self) -> Result<(), ClosedFormError> {
        if self.n <= MAX_CLOSED_DOF {
            Ok(())
        } else {
            Err(ClosedFormError::JointCount {
                expected: MAX_CLOSED_DOF,
                dof: self.n,
            })
        }
    }

    /// The 6R arm left when joint `k` of this 7R arm is held at `value`: the joints after it
    /// are carried by its turn, and so is the tip. A `k` that is not one of the arm's joints
    /// ([`ClosedFormError::FreeIndex`]) or an arm of more than [`MAX_CLOSED_DOF`] joints
    /// ([`ClosedFormError::JointCount`]) is refused.
    pub fn hold(&self, k: usize, value: Real) -> Result<Poe, ClosedFormError> {
        self.check_n()?;
        if k >= self.n {
            return Err(ClosedFormError::FreeIndex {
                index: k,
                dof: self.n,
            });
        }
        Ok(self.hold_at(k, value))
    }

    /// [`Poe::hold`] for a joint `k < n` of an arm made by [`Poe::of_chain`].
    pub(super) fn hold_at(&self, k: usize, value: Real) -> Poe {
        let r = geometry::rot(&self.h[k], value);
        let pk = self.p[k];
        let mut out = Poe {
            n: self.n - 1,
            h: [Vec3::zeros(); MAX_CLOSED_DOF],
            p: [Vec3::zeros(); MAX_CLOSED_DOF],
            r0: r * self.r0,
            t0: pk + r * (self.t0 - pk),
        };
        let mut j = 0;
        for i in 0..self.n {
            if i == k {
                continue;
            }
            if i < k {
                out.h[j] = self.h[i];
                out.p[j] = self.p[i];
            } else {
                out.h[j] = r * self.h[i];
                out.p[j] = pk + r * (self.p[i] - pk);
            }
            j += 1;
        }
        out
    }

    /// The same motion read from the tip: `T^-1 = exp(xi'_n (-q_n)) ... exp(xi'_1 (-q_1))
    /// T(0)^-1`, with the axes carried into the tip's frame at zero. An arm of more than
    /// [`MAX_CLOSED_DOF`] joints is refused ([`ClosedFormError::JointCount`]).
    pub fn reversed(&self) -> Result<Poe, ClosedFormError> {
        self.check_n()?;
        Ok(self.reversed_at())
    }

    /// [`Poe::reversed`] for an arm made by [`Poe::of_chain`] (or held from one).
    pub(super) fn reversed_at(&self) -> Poe {
        let rt = self.r0.transpose();
        let mut out = Poe {
            n: self.n,
            h: [Vec3::zeros(); MAX_CLOSED_DOF],
            p: [Vec3::zeros(); MAX_CLOSED_DOF],
            r0: rt,
            t0: -(rt * self.t0),
        };
        for k in 0..self.n {
            let i = self.n - 1 - k;
            out.h[k] = rt * self.h[i];
            out.p[k] = rt * (self.p[i] - self.t0);
        }
        out
    }

    /// The tip pose for `q` (rotation, position): the product of exponentials itself. A `q` of
    /// other than `n` values ([`ClosedFormError::Coordinates`]) or an arm of more than
    /// [`MAX_CLOSED_DOF`] joints ([`ClosedFormError::JointCount`]) is refused.
    pub fn forward(&self, q: &[Real]) -> Result<(Mat3, Vec3), ClosedFormError> {
        self.check_n()?;
        ClosedFormError::check_coordinates(self.n, q.len())?;
        let mut r = Mat3::identity();
        let mut t = Vec3::zeros();
        for k in 0..self.n {
            let rk = geometry::rot(&self.h[k], q[k]);
            // exp(xi) x = p + R (x - p): compose (r, t) with (rk, p - rk p).
            t += r * (self.p[k] - rk * self.p[k]);
            r *= rk;
        }
        Ok((r * self.r0, r * self.t0 + t))
    }
}

/// A unit vector across the unit vector `k`.
pub(super) fn across(k: &Vec3) -> Vec3 {
    let w = if k.x.abs() <= k.y.abs() && k.x.abs() <= k.z.abs() {
        Vec3::x()
    } else if k.y.abs() <= k.z.abs() {
        Vec3::y()
    } else {
        Vec3::z()
    };
    w.cross(k).normalize()
}
