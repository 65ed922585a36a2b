//! Every inverse-kinematics solution of a 6R arm in closed form, and of a 7R arm for each value
//! of one joint held as a free parameter.
//!
//! The arm is read from its geometry, never from its joint names: a [`SerialChain`] of six (or
//! seven) revolute joints gives each joint's axis and a point on it at zero, and the tip's pose
//! there; the motion is their product of exponentials,
//! `T(q) = exp(xi_1 q_1) ... exp(xi_6 q_6) T(0)`. Two kinds are solved, each also when the chain
//! read backwards has it (a spherical shoulder is a spherical wrist of the reversed chain):
//!
//! - [`ThreeParallel`](ur::ThreeParallel): axes 2, 3 and 4 parallel and axes 5 and 6 meeting
//!   (UR3, UR5, UR10);
//! - [`SphericalWrist`](spherical::SphericalWrist): axes 4, 5 and 6 meeting at one point, with
//!   axes 2 and 3 parallel (the ortho-parallel arms), axes 1 and 2 meeting, or axes 1 and 2
//!   parallel.
//!
//! Each is a chain of the geometric subproblems of [`geometry`] (Paden-Kahan 1-4), so a pose has
//! up to eight solutions, all returned ([`Solutions`]), each flagged within the joint limits or
//! not (a revolute joint is moved by whole turns into its limits where it can be) and flagged
//! singular when a joint was left free (the pose lies on a continuum of solutions; the free
//! joint takes the value of the hint). Solutions closer than [`DUPLICATE`] in every joint are
//! reported once. A target out of reach has no solution. [`Solutions::nearest`] chooses the one
//! nearest a seed configuration, within the limits first.
//!
//! A 7R arm is solved for each value of a parameter: one joint held ([`ClosedForm::with_free`],
//! the 6R arm it leaves being of a solved kind), or, for an arm whose first three axes and
//! whose last three meet (a spherical shoulder and a spherical wrist, as the KUKA iiwa), the
//! elbow's swivel angle ([`ClosedForm::with_swivel`], [`swivel`]). [`ClosedForm::sweep`] tries
//! the parameter over its range and keeps the solutions within the limits.
//!
//! A recognised geometry is exact only to [`ANGLE_TOL`] and [`LENGTH_TOL`]; when the closed
//! form's solutions are off by more than [`EXACT`] of the arm's size, each solution is refined by
//! Newton steps on the chain's own forward kinematics, with the held joint or the swivel angle
//! kept.

pub mod geometry;
mod refine;
pub mod spherical;
pub mod swivel;
pub mod ur;

use crate::kinematics::serial::{SerialChain, SerialState};
use crate::math::{Iso3, Mat3, Real, Vec3};
use geometry::wrap;
use refine::{Held, refine_swivel};
use spherical::SphericalWrist;
use std::f64::consts::{PI, TAU};
use swivel::{Raw7, Swivel};
use ur::ThreeParallel;

/// Most joints of a closed-form arm (six, or seven with one held).
pub const MAX_CLOSED_DOF: usize = 7;

/// Most solutions of one pose.
pub const MAX_SOLUTIONS: usize = 8;

/// Two axes within this angle [rad] count as parallel.
pub const ANGLE_TOL: Real = 1e-9;

/// Two axes within this distance, relative to the arm's size, count as meeting.
pub const LENGTH_TOL: Real = 1e-9;

/// A closed form whose solutions reach their targets within this fraction of the arm's size
/// [m/m, rad] is used as it is; beyond, each solution is refined by Newton steps with the held
/// joint kept.
pub const EXACT: Real = 1e-12;

/// Two solutions within this angle [rad] in every joint are one (near a double root the two
/// roots are only known to about the square root of the rounding error).
pub const DUPLICATE: Real = 1e-7;

/// Why a chain has no closed-form solver.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ClosedFormError {
    /// Not six revolute joints (or seven with a free one).
    #[error("closed-form IK needs {expected} revolute joints; this chain has {dof}")]
    JointCount {
        /// Joints the solver needs.
        expected: usize,
        /// Moving joints in the chain.
        dof: usize,
    },
    /// A prismatic joint.
    #[error("closed-form IK needs revolute joints; joint {index} of the chain is prismatic")]
    Prismatic {
        /// Index in the chain.
        index: usize,
    },
    /// The free joint is not one of the chain's.
    #[error("the free joint index {index} is not one of the chain's {dof} joints")]
    FreeIndex {
        /// The index given.
        index: usize,
        /// Joints in the chain.
        dof: usize,
    },
    /// The geometry is neither kind.
    #[error(
        "no closed form for this geometry: {0} (solved: axes 2-4 parallel with axes 5 and 6 meeting, as the UR arms; or three consecutive axes meeting at one end, the spherical wrist, with the other end's axes 2 and 3 parallel, 1 and 2 meeting or 1 and 2 parallel)"
    )]
    Geometry(String),
}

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
        if let Some(index) = (0..n).find(|&k| chain.is_prismatic(k)) {
            return Err(ClosedFormError::Prismatic { index });
        }
        let mut st = SerialState::default();
        chain.forward(&[0.0; MAX_CLOSED_DOF][..n], &mut st);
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

    fn h6(&self) -> [Vec3; 6] {
        std::array::from_fn(|k| self.h[k])
    }

    fn p6(&self) -> [Vec3; 6] {
        std::array::from_fn(|k| self.p[k])
    }

    /// The size of the arm: the distance from the base to the tip through the axis points.
    fn size(&self) -> Real {
        let mut s = self.p[0].norm();
        for k in 1..self.n {
            s += (self.p[k] - self.p[k - 1]).norm();
        }
        s + (self.t0 - self.p[self.n - 1]).norm()
    }

    /// The 6R arm left when joint `k` of this 7R arm is held at `value`: the joints after it
    /// are carried by its turn, and so is the tip.
    pub fn hold(&self, k: usize, value: Real) -> Poe {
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
    /// T(0)^-1`, with the axes carried into the tip's frame at zero.
    pub fn reversed(&self) -> Poe {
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

    /// The tip pose for `q` (rotation, position): the product of exponentials itself.
    pub fn forward(&self, q: &[Real]) -> (Mat3, Vec3) {
        let mut r = Mat3::identity();
        let mut t = Vec3::zeros();
        for k in 0..self.n {
            let rk = geometry::rot(&self.h[k], q[k]);
            // exp(xi) x = p + R (x - p): compose (r, t) with (rk, p - rk p).
            t += r * (self.p[k] - rk * self.p[k]);
            r *= rk;
        }
        (r * self.r0, r * self.t0 + t)
    }
}

/// A unit vector across the unit vector `k`.
fn across(k: &Vec3) -> Vec3 {
    let w = if k.x.abs() <= k.y.abs() && k.x.abs() <= k.z.abs() {
        Vec3::x()
    } else if k.y.abs() <= k.z.abs() {
        Vec3::y()
    } else {
        Vec3::z()
    };
    w.cross(k).normalize()
}

/// The raw solutions of a plan: six angles each and a singular flag.
#[derive(Clone, Debug)]
pub struct Raw {
    q: [[Real; 6]; MAX_SOLUTIONS],
    singular: [bool; MAX_SOLUTIONS],
    n: usize,
}

impl Default for Raw {
    fn default() -> Self {
        Raw {
            q: [[0.0; 6]; MAX_SOLUTIONS],
            singular: [false; MAX_SOLUTIONS],
            n: 0,
        }
    }
}

impl Raw {
    #[inline]
    fn push(&mut self, q: [Real; 6], singular: bool) {
        if self.n < MAX_SOLUTIONS && q.iter().all(|x| x.is_finite()) {
            self.q[self.n] = q;
            self.singular[self.n] = singular;
            self.n += 1;
        }
    }
}

/// How a 6R arm is solved.
#[derive(Clone, Debug)]
enum Plan {
    ThreeParallel(ThreeParallel),
    Spherical(SphericalWrist),
}

/// A recognised 6R geometry, possibly of the reversed chain.
#[derive(Clone, Debug)]
struct Plan6 {
    plan: Plan,
    reversed: bool,
}

impl Plan6 {
    fn recognise(arm: &Poe) -> Result<Plan6, ClosedFormError> {
        let tol = LENGTH_TOL * arm.size().max(1e-3);
        let try_one = |a: &Poe| -> Option<Plan> {
            if let Some(p) = ThreeParallel::recognise(a, tol, ANGLE_TOL) {
                return Some(Plan::ThreeParallel(p));
            }
            SphericalWrist::recognise(a, tol, ANGLE_TOL).map(Plan::Spherical)
        };
        if let Some(plan) = try_one(arm) {
            return Ok(Plan6 {
                plan,
                reversed: false,
            });
        }
        let rev = arm.reversed();
        if let Some(plan) = try_one(&rev) {
            return Ok(Plan6 {
                plan,
                reversed: true,
            });
        }
        let why = if spherical::has_spherical_wrist(arm, tol)
            || spherical::has_spherical_wrist(&rev, tol)
        {
            "three axes meet at one end, but the other three are not of a solved form"
        } else {
            "no three axes meet at either end and axes 2-4 (or 3-5) are not parallel"
        };
        Err(ClosedFormError::Geometry(why.to_string()))
    }

    /// The geometry in the chain's own joint numbers (a reversed plan's axes 1, 2, 3 are the
    /// chain's 6, 5, 4).
    fn method(&self) -> &'static str {
        use spherical::Position::*;
        match (&self.plan, self.reversed) {
            (Plan::ThreeParallel(_), false) => {
                "three-parallel (axes 2-4 parallel, 5 and 6 meeting)"
            }
            (Plan::ThreeParallel(_), true) => "three-parallel (axes 3-5 parallel, 1 and 2 meeting)",
            (Plan::Spherical(s), false) => match s.position() {
                Parallel23 => "spherical wrist (axes 4-6 meeting), axes 2 and 3 parallel",
                Shoulder(_) => "spherical wrist (axes 4-6 meeting), axes 1 and 2 meeting",
                Parallel12 => "spherical wrist (axes 4-6 meeting), axes 1 and 2 parallel",
            },
            (Plan::Spherical(s), true) => match s.position() {
                Parallel23 => "spherical shoulder (axes 1-3 meeting), axes 4 and 5 parallel",
                Shoulder(_) => "spherical shoulder (axes 1-3 meeting), axes 5 and 6 meeting",
                Parallel12 => "spherical shoulder (axes 1-3 meeting), axes 5 and 6 parallel",
            },
        }
    }

    /// The raw solutions for the tip pose `(rt, tt)` in the chain's own joint order.
    fn solve(&self, rt: &Mat3, tt: &Vec3, hint: &[Real; 6], raw: &mut Raw) {
        raw.n = 0;
        let (r, t, h) = if self.reversed {
            let ri = rt.transpose();
            (ri, -(ri * tt), std::array::from_fn(|k| -hint[5 - k]))
        } else {
            (*rt, *tt, *hint)
        };
        match &self.plan {
            Plan::ThreeParallel(p) => p.solve(&r, &t, &h, raw),
            Plan::Spherical(p) => p.solve(&r, &t, &h, raw),
        }
        if self.reversed {
            for q in &mut raw.q[..raw.n] {
                *q = std::array::from_fn(|k| wrap(-q[5 - k]));
            }
        }
    }
}

/// One solution.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Solution {
    /// The chain's joint values (the first [`Solutions::dof`]); a revolute joint is moved by
    /// whole turns into its limits where it can be, else kept in `(-pi, pi]`.
    pub q: [Real; MAX_CLOSED_DOF],
    /// Every joint within its limits.
    pub within_limits: bool,
    /// A joint was left free (the pose lies on a continuum of solutions); it took the hint.
    pub singular: bool,
}

/// Every solution of one pose (no allocation).
#[derive(Clone, Debug)]
pub struct Solutions {
    items: [Solution; MAX_SOLUTIONS],
    len: usize,
    dof: usize,
}

impl Default for Solutions {
    fn default() -> Self {
        Solutions {
            items: [Solution {
                q: [0.0; MAX_CLOSED_DOF],
                within_limits: false,
                singular: false,
            }; MAX_SOLUTIONS],
            len: 0,
            dof: 6,
        }
    }
}

impl Solutions {
    /// The solutions found.
    pub fn as_slice(&self) -> &[Solution] {
        &self.items[..self.len]
    }
    /// How many.
    pub fn len(&self) -> usize {
        self.len
    }
    /// True when the target is out of reach.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    /// Joints per solution.
    pub fn dof(&self) -> usize {
        self.dof
    }

    /// The solution nearest `seed` (sum of squared joint differences), within `limits` first
    /// (one `(lower, upper)` per joint); each joint moved by whole turns toward the seed as far
    /// as the limits allow. Writes it into `out` (length [`dof`](Self::dof)) and returns its
    /// index and whether it is within the limits, `None` when there is no solution.
    pub fn nearest(
        &self,
        seed: &[Real],
        limits: &[(Real, Real)],
        out: &mut [Real],
    ) -> Option<(usize, bool)> {
        let n = self.dof;
        let mut best: Option<(bool, Real, usize)> = None;
        let mut q = [0.0; MAX_CLOSED_DOF];
        for (i, s) in self.as_slice().iter().enumerate() {
            let mut d = 0.0;
            let mut inside = true;
            for k in 0..n {
                q[k] = toward(s.q[k], seed[k], limits[k]);
                inside &= q[k] >= limits[k].0 && q[k] <= limits[k].1;
                d += (q[k] - seed[k]).powi(2);
            }
            let better = match best {
                None => true,
                Some((was_inside, bd, _)) => {
                    (inside && !was_inside) || (inside == was_inside && d < bd)
                }
            };
            if better {
                best = Some((inside, d, i));
                out[..n].copy_from_slice(&q[..n]);
            }
        }
        best.map(|b| (b.2, b.0))
    }
}

/// `x` moved by whole turns as near `seed` as the limits `(lo, hi)` allow (when `x` has a turn
/// within them; else as near `seed` as it goes).
fn toward(x: Real, seed: Real, (lo, hi): (Real, Real)) -> Real {
    if !seed.is_finite() {
        return x;
    }
    let mut y = x + TAU * ((seed - x) / TAU).round();
    if y > hi && y - TAU >= lo {
        y -= TAU * ((y - hi) / TAU).ceil();
    } else if y < lo && y + TAU <= hi {
        y += TAU * ((lo - y) / TAU).ceil();
    }
    if y < lo || y > hi {
        // No turn of x is within the limits: keep the nearest to the seed.
        x + TAU * ((seed - x) / TAU).round()
    } else {
        y
    }
}

/// `x` moved by whole turns into `(lo, hi)` when a turn of it is there (the one nearest `x`
/// itself), else `x`.
fn into_limits(x: Real, (lo, hi): (Real, Real)) -> (Real, bool) {
    if x >= lo && x <= hi {
        return (x, true);
    }
    let up = x + TAU * ((lo - x) / TAU).ceil();
    if up >= lo && up <= hi {
        return (up, true);
    }
    (x, false)
}

/// The closed-form solver of one chain (see the [module docs](self)).
#[derive(Clone, Debug)]
pub struct ClosedForm {
    chain: SerialChain,
    arm: Poe,
    limits: [(Real, Real); MAX_CLOSED_DOF],
    /// For a 7R chain: the joint held.
    free: Option<usize>,
    /// For a 6R chain: the plan.
    plan: Option<Plan6>,
    /// For a 7R S-R-S chain parametrised by the elbow's swivel angle: the plan.
    swivel: Option<Swivel>,
    /// The geometry is exact to rounding (no Newton refinement needed).
    exact: bool,
}

impl ClosedForm {
    /// The solver of a chain of six revolute joints, when its geometry is recognised.
    pub fn new(chain: &SerialChain) -> Result<ClosedForm, ClosedFormError> {
        let arm = Poe::of_chain(chain)?;
        if arm.n != 6 {
            return Err(ClosedFormError::JointCount {
                expected: 6,
                dof: arm.n,
            });
        }
        let plan = Plan6::recognise(&arm)?;
        let mut out = ClosedForm::unplanned(chain, arm, None);
        out.plan = Some(plan);
        out.exact = out.check_exact();
        Ok(out)
    }

    /// The solver of a chain of seven revolute joints with joint `free` held as a parameter,
    /// when the 6R arm it leaves is recognised (tried at a few values of the joint: the kind
    /// of the 6R arm does not depend on it for the arms this serves).
    pub fn with_free(chain: &SerialChain, free: usize) -> Result<ClosedForm, ClosedFormError> {
        let arm = Poe::of_chain(chain)?;
        if arm.n != 7 {
            return Err(ClosedFormError::JointCount {
                expected: 7,
                dof: arm.n,
            });
        }
        if free >= 7 {
            return Err(ClosedFormError::FreeIndex {
                index: free,
                dof: 7,
            });
        }
        for v in [0.0, 0.7, -1.9] {
            Plan6::recognise(&arm.hold(free, v))?;
        }
        let mut out = ClosedForm::unplanned(chain, arm, Some(free));
        out.exact = out.check_exact();
        Ok(out)
    }

    fn unplanned(chain: &SerialChain, arm: Poe, free: Option<usize>) -> ClosedForm {
        let mut limits = [(Real::NEG_INFINITY, Real::INFINITY); MAX_CLOSED_DOF];
        for (k, l) in limits.iter_mut().enumerate().take(arm.n) {
            *l = chain.limits(k);
        }
        ClosedForm {
            chain: chain.clone(),
            arm,
            limits,
            free,
            plan: None,
            swivel: None,
            exact: true,
        }
    }

    /// The solver of a chain of seven revolute joints whose first three axes meet at one point
    /// (a spherical shoulder) and whose last three meet at another (a spherical wrist), as the
    /// KUKA iiwa, parametrised by the elbow's swivel angle (see [`swivel`]): every
    /// [`solve_at`](Self::solve_at) value is an angle [rad], [`swivel_of`](Self::swivel_of)
    /// gives a configuration's own.
    pub fn with_swivel(chain: &SerialChain) -> Result<ClosedForm, ClosedFormError> {
        let arm = Poe::of_chain(chain)?;
        if arm.n != 7 {
            return Err(ClosedFormError::JointCount {
                expected: 7,
                dof: arm.n,
            });
        }
        let tol = LENGTH_TOL * arm.size().max(1e-3);
        let plan = Swivel::recognise(&arm, tol, ANGLE_TOL)
            .map_err(|why| ClosedFormError::Geometry(format!("no swivel angle: {why}")))?;
        let mut out = ClosedForm::unplanned(chain, arm, None);
        out.swivel = Some(plan);
        out.exact = out.check_exact();
        Ok(out)
    }

    /// True when the parameter of [`solve_at`](Self::solve_at) is the elbow's swivel angle.
    pub fn is_swivel(&self) -> bool {
        self.swivel.is_some()
    }

    /// The elbow's swivel angle [rad] of the configuration `q` (the chain's seven joint values),
    /// for a solver made by [`with_swivel`](Self::with_swivel); `None` otherwise or when `q`
    /// is not finite.
    pub fn swivel_of(&self, q: &[Real]) -> Option<Real> {
        let sw = self.swivel.as_ref()?;
        if q.len() < 7 || !q[..7].iter().all(|x| x.is_finite()) {
            return None;
        }
        Some(sw.angle_of(q))
    }

    /// True when the closed form of a few random configurations' poses reproduces them to
    /// [`EXACT`] of the arm's size: the geometry is exact, no refinement is needed.
    fn check_exact(&self) -> bool {
        let mut rng = crate::math::Rng::new(7);
        let n = self.arm.n;
        let mut sols = Solutions::default();
        for _ in 0..8 {
            let q: [Real; MAX_CLOSED_DOF] = std::array::from_fn(|_| rng.range(-PI, PI));
            let t = self.chain.tip_pose(&q[..n]);
            let value = match &self.swivel {
                Some(sw) => sw.angle_of(&q),
                None => q.get(self.free.unwrap_or(0)).copied().unwrap_or(0.0),
            };
            self.solve_raw(&t, value, None, false, &mut sols);
            for s in sols.as_slice() {
                if self.error(&t, &s.q[..n]) > EXACT * self.arm.size().max(1.0) {
                    return false;
                }
            }
        }
        true
    }

    /// The larger of the position error [m] and the rotation error [rad] of `q` against `t`.
    fn error(&self, t: &Iso3, q: &[Real]) -> Real {
        let p = self.chain.tip_pose(q);
        let dp = (p.translation.vector - t.translation.vector).norm();
        let da = (p.rotation.inverse() * t.rotation).angle();
        dp.max(da)
    }

    /// Joints of the chain (6, or 7 with one held).
    pub fn dof(&self) -> usize {
        self.arm.n
    }

    /// True when each solution is refined by Newton steps on the chain's own kinematics (its
    /// geometry matches the recognised kind only to the tolerances, not to rounding).
    pub fn refines(&self) -> bool {
        !self.exact
    }

    /// The joint held as the parameter (7R chains).
    pub fn free_joint(&self) -> Option<usize> {
        self.free
    }

    /// The chain's joint limits.
    pub fn limits(&self) -> &[(Real, Real)] {
        &self.limits[..self.arm.n]
    }

    /// The chain.
    pub fn chain(&self) -> &SerialChain {
        &self.chain
    }

    /// The kind of geometry (for a 7R chain, of the 6R arm left with the held joint at 0.4 of
    /// the way through its limits, or at 0.7 rad when it has none: away from the zero and the
    /// middle, where axes often line up and the kind differs; see
    /// [`method_at`](Self::method_at)).
    pub fn method(&self) -> &'static str {
        let v = match self.free {
            Some(k) => {
                let (lo, hi) = self.limits[k];
                if lo.is_finite() && hi.is_finite() {
                    lo + 0.4 * (hi - lo)
                } else {
                    0.7
                }
            }
            None => 0.0,
        };
        self.method_at(v)
    }

    /// The kind of geometry with the held joint at `value` (a 6R chain ignores it); "none" when
    /// that value leaves an arm of no solved kind.
    pub fn method_at(&self, value: Real) -> &'static str {
        if self.swivel.is_some() {
            return SWIVEL_METHOD;
        }
        match &self.plan {
            Some(p) => p.method(),
            None => match Plan6::recognise(&self.arm.hold(self.free.unwrap_or(0), value)) {
                Ok(p) => p.method(),
                Err(_) => "none",
            },
        }
    }

    /// Every solution for the tip pose `base_from_tip` (in the chain's base frame) of a 6R
    /// chain; a joint a singular pose leaves free takes its value in `hint` (else 0). For a 7R
    /// chain, use [`solve_at`](Self::solve_at). Allocates nothing.
    pub fn solve(&self, base_from_tip: &Iso3, hint: Option<&[Real]>, out: &mut Solutions) {
        self.solve_raw(base_from_tip, 0.0, hint, !self.exact, out);
    }

    /// Every solution of a 7R chain with the free joint held at `value` (the 6R chain ignores
    /// `value`: it is [`solve`](Self::solve)).
    pub fn solve_at(
        &self,
        base_from_tip: &Iso3,
        value: Real,
        hint: Option<&[Real]>,
        out: &mut Solutions,
    ) {
        self.solve_raw(base_from_tip, value, hint, !self.exact, out);
    }

    fn solve_raw(
        &self,
        t: &Iso3,
        value: Real,
        hint: Option<&[Real]>,
        refine: bool,
        out: &mut Solutions,
    ) {
        let n = self.arm.n;
        out.len = 0;
        out.dof = n;
        let tt = t.translation.vector;
        let finite =
            tt.iter().all(|x| x.is_finite()) && t.rotation.coords.iter().all(|x| x.is_finite());
        if !finite || !value.is_finite() {
            return;
        }
        let rt = *t.rotation.to_rotation_matrix().matrix();
        if let Some(sw) = &self.swivel {
            let mut h7 = [0.0; 7];
            for (k, x) in h7.iter_mut().enumerate() {
                *x = hint
                    .and_then(|h| h.get(k))
                    .copied()
                    .filter(|x| x.is_finite())
                    .unwrap_or(0.0);
            }
            let mut raw = Raw7::default();
            sw.solve(&rt, &tt, value, &h7, &mut raw);
            for i in 0..raw.n {
                let mut q = [0.0; MAX_CLOSED_DOF];
                for k in 0..7 {
                    q[k] = wrap(raw.q[i][k]);
                }
                self.accept(t, q, raw.singular[i], refine, Held::Swivel(value), out);
            }
            return;
        }
        // The hint in the 6R arm's joints.
        let mut h6 = [0.0; 6];
        let skip = self.free;
        let mut j = 0;
        for k in 0..n {
            if Some(k) == skip {
                continue;
            }
            h6[j] = hint
                .and_then(|h| h.get(k))
                .copied()
                .filter(|x| x.is_finite())
                .unwrap_or(0.0);
            j += 1;
        }
        let mut raw = Raw::default();
        match &self.plan {
            Some(p) => p.solve(&rt, &tt, &h6, &mut raw),
            None => match Plan6::recognise(&self.arm.hold(skip.unwrap_or(0), value)) {
                Ok(p) => p.solve(&rt, &tt, &h6, &mut raw),
                Err(_) => return,
            },
        }
        let value = wrap(value);
        for i in 0..raw.n {
            let mut q = [0.0; MAX_CLOSED_DOF];
            let mut j = 0;
            for (k, slot) in q.iter_mut().enumerate().take(n) {
                if Some(k) == skip {
                    *slot = value;
                } else {
                    *slot = wrap(raw.q[i][j]);
                    j += 1;
                }
            }
            self.accept(t, q, raw.singular[i], refine, Held::joint(skip), out);
        }
    }

    /// Adds one raw solution to `out`: refined when asked (dropped when it does not settle),
    /// dropped when a duplicate, moved into the limits where it can be and flagged.
    #[inline]
    fn accept(
        &self,
        t: &Iso3,
        mut q: [Real; MAX_CLOSED_DOF],
        singular: bool,
        refine: bool,
        held: Held,
        out: &mut Solutions,
    ) {
        let n = self.arm.n;
        if refine && !self.refine(t, &mut q[..n], held) {
            return;
        }
        if out.as_slice().iter().any(|s| same(&s.q[..n], &q[..n])) {
            return;
        }
        let mut inside = true;
        for k in 0..n {
            let (y, ok) = into_limits(q[k], self.limits[k]);
            q[k] = y;
            inside &= ok;
        }
        out.items[out.len] = Solution {
            q,
            within_limits: inside,
            singular,
        };
        out.len += 1;
    }

    /// Newton steps on the chain's own kinematics (the free joint held, or the swivel angle
    /// kept); false when the solution does not settle within rounding of the target (it was a
    /// solution of the recognised geometry only).
    fn refine(&self, t: &Iso3, q: &mut [Real], held: Held) -> bool {
        if let (Held::Swivel(psi), Some(sw)) = (held, &self.swivel) {
            return refine_swivel(self, sw, t, q, psi);
        }
        let skip = match held {
            Held::Joint(k) => Some(k),
            _ => None,
        };
        let n = self.arm.n;
        let mut st = SerialState::default();
        let tr = *t.rotation.to_rotation_matrix().matrix();
        let tol = 1e-13 * self.arm.size().max(1.0);
        for _ in 0..4 {
            self.chain.forward(q, &mut st);
            let ep = t.translation.vector - st.tip_position;
            let eo = crate::math::So3Log::of_matrix(&(tr * st.tip_rotation.transpose())).phi;
            if ep.norm() <= tol && eo.norm() <= tol {
                return true;
            }
            let e = nalgebra::Vector6::new(ep.x, ep.y, ep.z, eo.x, eo.y, eo.z);
            let mut jac = nalgebra::Matrix6::<Real>::zeros();
            let mut cols = [0usize; 6];
            let mut c = 0;
            for k in 0..n {
                if Some(k) == skip {
                    continue;
                }
                let (lin, ang) = self.chain.column(&st, k);
                jac.fixed_view_mut::<3, 1>(0, c).copy_from(&lin);
                jac.fixed_view_mut::<3, 1>(3, c).copy_from(&ang);
                cols[c] = k;
                c += 1;
            }
            let Some(dq) = jac.lu().solve(&e) else {
                break;
            };
            for (c, &k) in cols.iter().enumerate() {
                q[k] += dq[c];
            }
        }
        self.error(t, q) <= 1e-9 * self.arm.size().max(1.0)
    }

    /// For a 7R chain: the solutions within the limits at `steps` values of the free joint
    /// spread evenly over its limits (over one turn when it has none), each with its value;
    /// for the swivel form, at `steps` swivel angles spread evenly over one turn (see
    /// [`sweep_values`](Self::sweep_values) for the angle of each).
    pub fn sweep(&self, base_from_tip: &Iso3, steps: usize, out: &mut Vec<Solution>) {
        let mut v = Vec::new();
        self.sweep_values(base_from_tip, steps, &mut v);
        out.clear();
        out.extend(v.iter().map(|x| x.1));
    }

    /// The values of the parameter a [`sweep`](Self::sweep) tries: `steps` values of the held
    /// joint spread evenly over its limits, both ends included (over one turn when it has none;
    /// the middle when `steps` is 1), or `steps` swivel angles `-pi + 2 pi i / steps`; none for
    /// a 6R chain.
    pub fn sweep_range(&self, steps: usize) -> impl Iterator<Item = Real> + '_ {
        let steps = steps.max(1);
        let (lo, hi, closed) = match (self.free, &self.swivel) {
            (_, Some(_)) => (-PI, PI, false),
            (Some(k), None) => {
                let (lo, hi) = self.limits[k];
                if lo.is_finite() && hi.is_finite() {
                    (lo, hi, true)
                } else {
                    (-PI, PI, true)
                }
            }
            (None, None) => (0.0, 0.0, true),
        };
        let count = if self.free.is_none() && self.swivel.is_none() {
            0
        } else {
            steps
        };
        (0..count).map(move |i| {
            if !closed {
                lo + (hi - lo) * i as Real / steps as Real
            } else if steps == 1 {
                0.5 * (lo + hi)
            } else {
                lo + (hi - lo) * i as Real / (steps - 1) as Real
            }
        })
    }

    /// [`sweep`](Self::sweep) with the parameter's value of each solution: the held joint's,
    /// or the swivel angle [rad]. A 6R chain gives its solutions within the limits, each with
    /// the value 0.
    pub fn sweep_values(
        &self,
        base_from_tip: &Iso3,
        steps: usize,
        out: &mut Vec<(Real, Solution)>,
    ) {
        out.clear();
        let mut s = Solutions::default();
        if self.free.is_none() && self.swivel.is_none() {
            self.solve(base_from_tip, None, &mut s);
            out.extend(
                s.as_slice()
                    .iter()
                    .filter(|s| s.within_limits)
                    .map(|s| (0.0, *s)),
            );
            return;
        }
        for v in self.sweep_range(steps) {
            self.solve_at(base_from_tip, v, None, &mut s);
            for sol in s.as_slice().iter().filter(|s| s.within_limits) {
                let mut sol = *sol;
                if let Some(k) = self.free {
                    sol.q[k] = v;
                }
                out.push((v, sol));
            }
        }
    }
}

/// The geometry of the swivel form.
pub const SWIVEL_METHOD: &str =
    "spherical shoulder and wrist (axes 1-3 and 5-7 meeting), by the elbow's swivel angle";

/// True when two configurations agree to [`DUPLICATE`] in every joint (modulo whole turns).
fn same(a: &[Real], b: &[Real]) -> bool {
    a.iter().zip(b).all(|(x, y)| wrap(x - y).abs() <= DUPLICATE)
}
