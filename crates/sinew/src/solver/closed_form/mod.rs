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
//! form's solutions are off by more than [`EXACT`] of the arm's size ([`SWIVEL_EXACT`] for the
//! swivel form), each solution is refined by
//! Newton steps on the chain's own forward kinematics, with the held joint or the swivel angle
//! kept.

pub mod geometry;
mod plan;
mod poe;
mod refine;
mod solutions;
pub mod spherical;
pub mod swivel;
pub mod ur;

use crate::kinematics::serial::{SerialChain, SerialState};
use crate::math::wrap_angle;
use crate::math::{Iso3, Mat3, Real, Vec3};
use plan::Plan6;
pub use plan::Raw;
pub use poe::Poe;
use poe::across;
use refine::{Held, refine_swivel};
pub use solutions::{Solution, Solutions};
use solutions::{into_limits, same};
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

/// [`EXACT`] for the swivel form: ten times under the 1e-10 every solution is held to. A URDF's
/// rounded angles leave about 2e-12 m on the iiwa, which would otherwise send every swivel
/// solution through Newton steps (they keep the swivel angle, and cost ten times the closed
/// form).
pub const SWIVEL_EXACT: Real = 1e-11;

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
    /// Joint values (a configuration, a hint, a seed, limits or an output) of other than one
    /// per joint of the arm.
    #[error("the arm has {expected} joints; {found} values were given")]
    Coordinates {
        /// The arm's joints.
        expected: usize,
        /// Values given.
        found: usize,
    },
}

impl ClosedFormError {
    /// [`ClosedFormError::Coordinates`] unless `found == expected`.
    pub(crate) fn check_coordinates(expected: usize, found: usize) -> Result<(), ClosedFormError> {
        if found == expected {
            Ok(())
        } else {
            Err(ClosedFormError::Coordinates { expected, found })
        }
    }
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
            Plan6::recognise(&arm.hold_at(free, v))?;
        }
        let mut out = ClosedForm::unplanned(chain, arm, Some(free));
        out.exact = out.check_exact();
        Ok(out)
    }

    fn unplanned(chain: &SerialChain, arm: Poe, free: Option<usize>) -> ClosedForm {
        let mut limits = [(Real::NEG_INFINITY, Real::INFINITY); MAX_CLOSED_DOF];
        for (k, l) in limits.iter_mut().enumerate().take(arm.n) {
            *l = chain.limits_at(k);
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
        let q: &[Real; 7] = q.get(..7)?.try_into().ok()?;
        if !q.iter().all(|x| x.is_finite()) {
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
            let t = self.chain.tip_pose_at(&q[..n]);
            let value = match &self.swivel {
                Some(sw) => sw.angle_of(&q),
                None => q.get(self.free.unwrap_or(0)).copied().unwrap_or(0.0),
            };
            self.solve_raw(&t, value, None, false, &mut sols);
            for s in sols.as_slice() {
                let tol = if self.swivel.is_some() {
                    SWIVEL_EXACT
                } else {
                    EXACT
                };
                if self.error(&t, &s.q[..n]) > tol * self.arm.size().max(1.0) {
                    return false;
                }
            }
        }
        true
    }

    /// The larger of the position error [m] and the rotation error [rad] of `q` against `t`.
    fn error(&self, t: &Iso3, q: &[Real]) -> Real {
        let p = self.chain.tip_pose_at(q);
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
            None => match Plan6::recognise(&self.arm.hold_at(self.free.unwrap_or(0), value)) {
                Ok(p) => p.method(),
                Err(_) => "none",
            },
        }
    }

    /// Every solution for the tip pose `base_from_tip` (in the chain's base frame) of a 6R
    /// chain; a joint a singular pose leaves free takes its value in `hint` (one value per
    /// joint, [`dof`](Self::dof); a NaN or no hint reads as 0). For a 7R chain, use
    /// [`solve_at`](Self::solve_at). Allocates nothing. A hint of another length is refused
    /// ([`ClosedFormError::Coordinates`]), `out` left as it was.
    pub fn solve(
        &self,
        base_from_tip: &Iso3,
        hint: Option<&[Real]>,
        out: &mut Solutions,
    ) -> Result<(), ClosedFormError> {
        self.solve_at(base_from_tip, 0.0, hint, out)
    }

    /// Every solution of a 7R chain with the free joint held at `value` (the 6R chain ignores
    /// `value`: it is [`solve`](Self::solve)). A hint of other than [`dof`](Self::dof) values
    /// is refused ([`ClosedFormError::Coordinates`]), `out` left as it was.
    pub fn solve_at(
        &self,
        base_from_tip: &Iso3,
        value: Real,
        hint: Option<&[Real]>,
        out: &mut Solutions,
    ) -> Result<(), ClosedFormError> {
        if let Some(h) = hint {
            ClosedFormError::check_coordinates(self.arm.n, h.len())?;
        }
        self.solve_trusted(base_from_tip, value, hint, out);
        Ok(())
    }

    /// [`solve_at`](Self::solve_at) for a hint of [`dof`](Self::dof) values or none (the
    /// library's own loops; a shorter hint reads as 0 past its end).
    pub(crate) fn solve_trusted(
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
                    q[k] = wrap_angle(raw.q[i][k]);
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
            None => match Plan6::recognise(&self.arm.hold_at(skip.unwrap_or(0), value)) {
                Ok(p) => p.solve(&rt, &tt, &h6, &mut raw),
                Err(_) => return,
            },
        }
        let value = wrap_angle(value);
        for i in 0..raw.n.min(MAX_SOLUTIONS) {
            let mut q = [0.0; MAX_CLOSED_DOF];
            match skip {
                None => {
                    for (slot, x) in q.iter_mut().zip(&raw.q[i]) {
                        *slot = wrap_angle(*x);
                    }
                }
                Some(_) => {
                    let mut j = 0;
                    for (k, slot) in q.iter_mut().enumerate().take(n) {
                        if Some(k) == skip {
                            *slot = value;
                        } else {
                            *slot = wrap_angle(raw.q[i][j]);
                            j += 1;
                        }
                    }
                }
            }
            self.accept(t, q, raw.singular[i], refine, Held::joint(skip), out);
        }
    }

    /// Adds one raw solution to `out`: refined when asked (dropped when it does not settle),
    /// dropped when a duplicate, moved into the limits where it can be and flagged.
    #[inline(always)]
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
        for (x, &l) in q.iter_mut().zip(&self.limits).take(n) {
            let (y, ok) = into_limits(*x, l);
            *x = y;
            inside &= ok;
        }
        if out.len >= MAX_SOLUTIONS {
            return;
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
    /// solution of the recognised geometry only). Out of line: an exact geometry never takes
    /// it, and inlined it made [`accept`](Self::accept) too large to inline in turn.
    #[inline(never)]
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
            self.chain.forward_at(q, &mut st);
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
                let (lin, ang) = self.chain.column_at(&st, k);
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
            self.solve_trusted(base_from_tip, 0.0, None, &mut s);
            out.extend(
                s.as_slice()
                    .iter()
                    .filter(|s| s.within_limits)
                    .map(|s| (0.0, *s)),
            );
            return;
        }
        for v in self.sweep_range(steps) {
            self.solve_trusted(base_from_tip, v, None, &mut s);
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
