//! Closed-form IK: the planar two-bone formula, an engine-style two-bone function on world
//! positions ([`two_bone`]: pole, weight, softening, optional hinge knee, optional end
//! orientation), the [`TwoBone`] solver on the common [`Solver`] interface, and the single-joint
//! closed forms the heuristic solvers share ([`rotation_between`], [`RotationFit`]).
//!
//! # Conventions
//!
//! Positions are world points [model units], angles are \[rad\]. A *world correction* `R` for a
//! joint with world rotation `W` and parent world rotation `P` (the parent's world rotation times
//! the joint's placement rotation) is applied to its local rotation as `local' = P⁻¹ · R · W`,
//! with `P` and `W` taken from the input pose. Applied that way to the upper and the middle joint,
//! the corrections of [`two_bone`] move the tip onto the target.

use super::{
    BestTracker, Problem, SolveError, SolveReport, Solver, Status, Target, Unsupported, finish,
};
use crate::kinematics::{Workspace, forward_kinematics, forward_kinematics_subtree};
use crate::limit::{set_ball_rotation, set_coordinate};
use crate::math::{Mat3, Quat, Real, Vec3, exp_so3, is_finite3, log_so3};
use crate::model::{ChainJoint, Direction, JointId, JointKind, Model};
use nalgebra as na;
use std::f64::consts::PI;
use std::time::Instant;

// ---------------------------------------------------------------------------------------------
// Single-joint closed forms
// ---------------------------------------------------------------------------------------------

/// Any unit vector perpendicular to `u` (which need not be unit; zero gives the x axis).
pub fn any_perpendicular(u: &Vec3) -> Vec3 {
    let a = u.abs();
    let other = if a.x <= a.y && a.x <= a.z {
        Vec3::x()
    } else if a.y <= a.z {
        Vec3::y()
    } else {
        Vec3::z()
    };
    let p = u.cross(&other);
    let n = p.norm();
    if n > 0.0 { p / n } else { Vec3::x() }
}

/// The smallest rotation turning the direction of `u` onto the direction of `v`. Zero vectors
/// give the identity; opposite directions give a half turn about an axis perpendicular to `u`.
pub fn rotation_between(u: &Vec3, v: &Vec3) -> Quat {
    let (nu, nv) = (u.norm(), v.norm());
    if !(nu > 0.0 && nv > 0.0 && nu.is_finite() && nv.is_finite()) {
        return Quat::identity();
    }
    let (a, b) = (u / nu, v / nv);
    let c = a.dot(&b);
    if c < -1.0 + 1e-12 {
        let axis = any_perpendicular(&a);
        return Quat::from_axis_angle(&na::Unit::new_unchecked(axis), PI);
    }
    // q = (1 + c, a x b) normalised: the half-angle construction, exact and stable for c > -1.
    let w = a.cross(&b);
    Quat::new_normalize(na::Quaternion::new(1.0 + c, w.x, w.y, w.z))
}

/// Scales a rotation's angle by `s` (`s = 0`: identity, `s = 1`: `r`), along the shortest arc.
pub fn scale_rotation(r: &Quat, s: Real) -> Quat {
    exp_so3(&(log_so3(r) * s))
}

/// Weighted pairs of world vectors `(u_i, v_i)` about one pivot: where points or axes carried by a
/// joint are (`u`) and where they should be (`v`). Gives the rotation that best turns the `u`s onto
/// the `v`s — maximising `Σ w_i v_i · (R u_i)` — for a ball joint ([`RotationFit::rotation`]) or
/// about a hinge axis ([`RotationFit::hinge_angle`]). Accumulates a 3x3 matrix; no allocation.
#[derive(Clone, Copy, Debug)]
pub struct RotationFit {
    m: Mat3,
    scale: Real,
    count: usize,
    first: (Vec3, Vec3),
}

impl Default for RotationFit {
    fn default() -> Self {
        Self::new()
    }
}

impl RotationFit {
    /// No pairs.
    pub fn new() -> Self {
        RotationFit {
            m: Mat3::zeros(),
            scale: 0.0,
            count: 0,
            first: (Vec3::zeros(), Vec3::zeros()),
        }
    }
    /// Adds the pair `(u, v)` with weight `w >= 0`.
    pub fn add(&mut self, u: &Vec3, v: &Vec3, w: Real) {
        if w.is_nan() || w <= 0.0 || !is_finite3(u) || !is_finite3(v) {
            return;
        }
        self.m += (u * v.transpose()) * w;
        self.scale += w * u.norm() * v.norm();
        if self.count == 0 {
            self.first = (*u, *v);
        }
        self.count += 1;
    }
    /// Number of pairs added.
    pub fn len(&self) -> usize {
        self.count
    }
    /// True when no pair was added.
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }
    /// The angle `phi` \[rad\] of the rotation about the unit world axis `a` that best turns the
    /// `u`s onto the `v`s: `atan2(Σ w a·(u×v), Σ w u⊥·v⊥)`. Zero when the pairs do not depend on
    /// the angle.
    pub fn hinge_angle(&self, a: &Vec3) -> Real {
        let m = &self.m;
        let cross = Vec3::new(
            m[(1, 2)] - m[(2, 1)],
            m[(2, 0)] - m[(0, 2)],
            m[(0, 1)] - m[(1, 0)],
        );
        let s = a.dot(&cross);
        let c = m.trace() - a.dot(&(m * a));
        if s.hypot(c) <= 1e-300 || !(s.is_finite() && c.is_finite()) {
            0.0
        } else {
            s.atan2(c)
        }
    }
    /// The rotation that best turns the `u`s onto the `v`s. One pair gives the smallest rotation
    /// ([`rotation_between`], so a bone keeps its twist); several give the least-squares rotation
    /// (Horn's quaternion method), with a faint preference for small rotations so that directions
    /// the pairs do not determine stay as they are.
    pub fn rotation(&self) -> Quat {
        match self.count {
            0 => Quat::identity(),
            1 => rotation_between(&self.first.0, &self.first.1),
            _ => horn(&(self.m + Mat3::identity() * (1e-9 * self.scale))),
        }
    }
}

/// The rotation maximising `trace(R · M)` for `M = Σ w u vᵀ` (Horn 1987).
fn horn(m: &Mat3) -> Quat {
    let s = |i: usize, j: usize| m[(i, j)];
    let (sxx, sxy, sxz) = (s(0, 0), s(0, 1), s(0, 2));
    let (syx, syy, syz) = (s(1, 0), s(1, 1), s(1, 2));
    let (szx, szy, szz) = (s(2, 0), s(2, 1), s(2, 2));
    let n = na::Matrix4::new(
        sxx + syy + szz,
        syz - szy,
        szx - sxz,
        sxy - syx,
        syz - szy,
        sxx - syy - szz,
        sxy + syx,
        szx + sxz,
        szx - sxz,
        sxy + syx,
        -sxx + syy - szz,
        syz + szy,
        sxy - syx,
        szx + sxz,
        syz + szy,
        -sxx - syy + szz,
    );
    if !n.iter().all(|x| x.is_finite()) {
        return Quat::identity();
    }
    let eig = na::SymmetricEigen::new(n);
    let mut best = 0;
    for k in 1..4 {
        if eig.eigenvalues[k] > eig.eigenvalues[best] {
            best = k;
        }
    }
    let e = eig.eigenvectors.column(best);
    let q = na::Quaternion::new(e[0], e[1], e[2], e[3]);
    if q.norm() > 0.0 && q.coords.iter().all(|x| x.is_finite()) {
        Quat::new_normalize(q)
    } else {
        Quat::identity()
    }
}

// ---------------------------------------------------------------------------------------------
// Planar two-bone
// ---------------------------------------------------------------------------------------------

/// The two solutions of the planar two-bone problem, as `(theta1, theta2)` \[rad\]: the upper bone's
/// angle from the x axis and the lower bone's angle relative to the upper bone (counter-clockwise
/// positive), so that the tip is at `l1 (cos θ1, sin θ1) + l2 (cos(θ1+θ2), sin(θ1+θ2))`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwoBone2d {
    /// The lecture's formula: `θ1 = θr − acos(..)`, `θ2 = π − acos(..)` (`θ2 >= 0`); for a target
    /// on the positive x axis the elbow lies below the root–target line.
    pub elbow_down: (Real, Real),
    /// The mirror solution `θ1 = θr + acos(..)`, `θ2 = −(π − acos(..))` (`θ2 <= 0`).
    pub elbow_up: (Real, Real),
    /// True when the target lies in the reachable ring `|l1 − l2| <= d <= l1 + l2` (to a relative
    /// 1e-12), so both solutions put the tip on it. Otherwise the arm is stretched (or folded)
    /// toward the target.
    pub reached: bool,
}

/// Planar two-bone IK for bone lengths `l1`, `l2` [model units] and a target `(x, y)` relative to
/// the root:
///
/// `θ1 = θr − acos((l1² + x² + y² − l2²) / (2 l1 √(x² + y²)))`,
/// `θ2 = π − acos((l1² + l2² − x² − y²) / (2 l1 l2))`, with `θr = atan2(y, x)`.
///
/// The acos arguments are clamped to [−1, 1], so an unreachable target gives the straight (or
/// fully folded) arm pointing at it. Zero-length bones and a target at the root give finite
/// angles. Lengths are taken as absolute values.
pub fn two_bone_2d(l1: Real, l2: Real, x: Real, y: Real) -> TwoBone2d {
    let (l1, l2) = (l1.abs(), l2.abs());
    let nan = TwoBone2d {
        elbow_down: (0.0, 0.0),
        elbow_up: (0.0, 0.0),
        reached: false,
    };
    if !(l1.is_finite() && l2.is_finite() && x.is_finite() && y.is_finite()) {
        return nan;
    }
    let d2 = x * x + y * y;
    let d = d2.sqrt();
    let total = l1 + l2;
    let tol = 1e-12 * total.max(d);
    let reached = d <= total + tol && d + tol >= (l1 - l2).abs();
    let theta_r = y.atan2(x);
    let tiny = 1e-12 * total;
    if l1 <= tiny || l2 <= tiny {
        // A single bone: point it at the target.
        return TwoBone2d {
            elbow_down: (theta_r, 0.0),
            elbow_up: (theta_r, 0.0),
            reached,
        };
    }
    let alpha = if d <= tiny {
        if l1 >= l2 { 0.0 } else { PI }
    } else {
        ((l1 * l1 + d2 - l2 * l2) / (2.0 * l1 * d))
            .clamp(-1.0, 1.0)
            .acos()
    };
    let beta = ((l1 * l1 + l2 * l2 - d2) / (2.0 * l1 * l2))
        .clamp(-1.0, 1.0)
        .acos();
    TwoBone2d {
        elbow_down: (theta_r - alpha, PI - beta),
        elbow_up: (theta_r + alpha, -(PI - beta)),
        reached,
    }
}

// ---------------------------------------------------------------------------------------------
// Engine-style two-bone on world positions
// ---------------------------------------------------------------------------------------------

/// Input of [`two_bone`]: a three-joint limb (root, middle, tip joint positions) in world
/// coordinates [model units], the target, and the options. Build it with
/// `TwoBoneInput { root, mid, tip, target, ..Default::default() }`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwoBoneInput {
    /// World position of the upper (root) joint, e.g. the shoulder or hip.
    pub root: Vec3,
    /// World position of the middle joint, e.g. the elbow or knee.
    pub mid: Vec3,
    /// World position of the tip joint, e.g. the wrist or ankle.
    pub tip: Vec3,
    /// World point the tip should reach.
    pub target: Vec3,
    /// World *direction* (not a point) the middle joint should bend toward, seen from the
    /// root–target line: the middle joint ends in the half-plane spanned by the root–target line
    /// and this direction. Zero, or a direction along the root–target line, keeps the current bend
    /// plane. Default: zero.
    pub pole: Vec3,
    /// Blend with the input pose in [0, 1]: 0 leaves the limb as it is, 1 applies the full
    /// correction (rotations are scaled along the shortest arc). Default 1.
    pub weight: Real,
    /// Softening ratio in [0, 1] (ozz-animation convention): with `L = l1 + l2`, targets farther
    /// than `soften · L` from the root are pulled in to
    /// `soften·L + (1 − soften)·L·(1 − exp(−(d − soften·L) / ((1 − soften)·L)))`, so the limb
    /// approaches full extension smoothly instead of snapping straight. 1 (the default) turns it
    /// off.
    pub soften: Real,
    /// A hinge middle joint: its rotation axis as a world direction. The middle joint then bends
    /// only about this axis (a knee) and the root joint takes the rest. `None` (the default): a
    /// ball middle joint, bent about the normal of the current bend plane.
    pub mid_axis: Option<Vec3>,
    /// Current world rotation of the tip joint (used with `tip_target`). Default: identity.
    pub tip_rotation: Quat,
    /// Wanted world rotation of the tip joint (hand or foot orientation), or `None` to let the tip
    /// joint follow the lower bone. Default: `None`.
    pub tip_target: Option<Quat>,
}

impl Default for TwoBoneInput {
    fn default() -> Self {
        TwoBoneInput {
            root: Vec3::zeros(),
            mid: Vec3::zeros(),
            tip: Vec3::zeros(),
            target: Vec3::zeros(),
            pole: Vec3::zeros(),
            weight: 1.0,
            soften: 1.0,
            mid_axis: None,
            tip_rotation: Quat::identity(),
            tip_target: None,
        }
    }
}

/// What [`two_bone`] computed: world-space corrections to pre-multiply onto the joints' world
/// rotations of the input pose (see the [module docs](self) for turning them into local rotations).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwoBoneOutput {
    /// Correction of the root joint: its new world rotation is `root_correction · W_root`.
    pub root_correction: Quat,
    /// Correction of the middle joint in the input pose's world frame (the bend): its new world
    /// rotation is `root_correction · mid_correction · W_mid`. For a hinge middle joint this is a
    /// rotation about `mid_axis`.
    pub mid_correction: Quat,
    /// Correction of the tip joint for `tip_target` (identity without one): its new world rotation
    /// is `root_correction · mid_correction · tip_correction · W_tip`.
    pub tip_correction: Quat,
    /// True when, with `weight = 1`, the tip lands on the target to within 1e-9 of the limb length
    /// (false when the target is out of reach, softened, or the input is invalid).
    pub reached: bool,
}

impl TwoBoneOutput {
    /// No correction, not reached.
    pub fn identity() -> Self {
        TwoBoneOutput {
            root_correction: Quat::identity(),
            mid_correction: Quat::identity(),
            tip_correction: Quat::identity(),
            reached: false,
        }
    }
}

/// Invalid [`TwoBoneInput`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TwoBoneError {
    /// A NaN or infinite number.
    #[error("two-bone input: {0} has a NaN or infinite number")]
    NotFinite(&'static str),
    /// `weight` or `soften` outside [0, 1].
    #[error("two-bone input: {name} must be in [0, 1], got {value}")]
    OutOfRange {
        /// The field.
        name: &'static str,
        /// Its value.
        value: Real,
    },
    /// A hinge axis of zero length.
    #[error("two-bone input: mid_axis has zero length")]
    ZeroAxis,
}

impl TwoBoneInput {
    /// Checks every number finite, `weight` and `soften` in [0, 1] and `mid_axis` non-zero.
    pub fn validate(&self) -> Result<(), TwoBoneError> {
        for (name, v) in [
            ("root", &self.root),
            ("mid", &self.mid),
            ("tip", &self.tip),
            ("target", &self.target),
            ("pole", &self.pole),
        ] {
            if !is_finite3(v) {
                return Err(TwoBoneError::NotFinite(name));
            }
        }
        for (name, value) in [("weight", self.weight), ("soften", self.soften)] {
            if !value.is_finite() {
                return Err(TwoBoneError::NotFinite(name));
            }
            if !(0.0..=1.0).contains(&value) {
                return Err(TwoBoneError::OutOfRange { name, value });
            }
        }
        if let Some(a) = self.mid_axis {
            if !is_finite3(&a) {
                return Err(TwoBoneError::NotFinite("mid_axis"));
            }
            if a.norm() < 1e-12 {
                return Err(TwoBoneError::ZeroAxis);
            }
        }
        let finite_q = |q: &Quat| q.coords.iter().all(|c| c.is_finite());
        if !finite_q(&self.tip_rotation) || !self.tip_target.as_ref().is_none_or(finite_q) {
            return Err(TwoBoneError::NotFinite("tip rotation"));
        }
        Ok(())
    }
}

/// The softened root–target distance (see [`TwoBoneInput::soften`]).
pub fn soften_distance(d: Real, total: Real, soften: Real) -> Real {
    let soften = soften.clamp(0.0, 1.0);
    let start = soften * total;
    let band = total - start;
    if soften >= 1.0 || d <= start || band <= 0.0 {
        return d;
    }
    start + band * (1.0 - (-(d - start) / band).exp())
}

/// Bend of a ball middle joint (world rotation about the bend-plane normal through `b`) that makes
/// the root–tip distance `d`.
fn ball_bend(a: &Vec3, b: &Vec3, c: &Vec3, d: Real, t: &Vec3, pole: &Vec3) -> Quat {
    let (u, w) = (a - b, c - b);
    let (l1, l2) = (u.norm(), w.norm());
    let total = l1 + l2;
    if l1 <= 1e-12 * total || l2 <= 1e-12 * total {
        return Quat::identity();
    }
    let beta = ((l1 * l1 + l2 * l2 - d * d) / (2.0 * l1 * l2))
        .clamp(-1.0, 1.0)
        .acos();
    let beta0 = u.angle(&w);
    let mut n = u.cross(&w);
    if n.norm() <= 1e-9 * l1 * l2 {
        // Straight or folded: bend in the plane of the target and the pole, else any plane.
        n = (t - a).cross(pole);
        n -= u * (u.dot(&n) / (l1 * l1));
        if n.norm() <= 1e-12 * n.norm().max(1.0) || !is_finite3(&n) {
            n = any_perpendicular(&u);
        }
    }
    Quat::from_axis_angle(&na::Unit::new_normalize(n), beta - beta0)
}

/// The hinge angles `θ` (about the unit world axis `k` through `b`) giving root–tip distance `d`:
/// the two solutions (equal when the wanted distance is at the end of the hinge's range, which is
/// then taken). Both zero when the hinge cannot change the distance.
fn hinge_bend_angles(a: &Vec3, b: &Vec3, c: &Vec3, k: &Vec3, d: Real) -> [Real; 2] {
    let (u, w) = (a - b, c - b);
    // |a − c(θ)|² = |u|² + |w|² − 2 u·R(θ)w, and u·R(θ)w = C + A cos θ + B sin θ.
    let cc = u.dot(k) * w.dot(k);
    let aa = u.dot(&w) - cc;
    let bb = u.dot(&k.cross(&w));
    let rho = aa.hypot(bb);
    if rho <= 1e-12 * (u.norm() * w.norm()).max(1e-300) {
        return [0.0, 0.0];
    }
    let want = (u.norm_squared() + w.norm_squared() - d * d) / 2.0;
    let phi = bb.atan2(aa);
    let off = ((want - cc) / rho).clamp(-1.0, 1.0).acos();
    [
        crate::limit::wrap_angle(phi + off),
        crate::limit::wrap_angle(phi - off),
    ]
}

/// Rotation of the upper joint about `a` putting the tip `c` on `t` (smallest rotation), then
/// turning the limb about the root–target line so that the middle joint `b` lies toward `pole`.
fn aim_upper(a: &Vec3, b: &Vec3, c: &Vec3, t: &Vec3, pole: &Vec3) -> Quat {
    let at = t - a;
    let dist = at.norm();
    let scale = (b - a).norm() + (c - b).norm();
    if dist <= 1e-12 * scale.max(1e-300) {
        return Quat::identity();
    }
    let r1 = rotation_between(&(c - a), &at);
    let e = at / dist;
    let m = r1 * (b - a);
    let mp = m - e * e.dot(&m);
    let pp = pole - e * e.dot(pole);
    if mp.norm() <= 1e-9 * scale || pp.norm() <= 1e-12 * pole.norm().max(1e-300) || pp.norm() == 0.0
    {
        return r1;
    }
    let phi = e.dot(&mp.cross(&pp)).atan2(mp.dot(&pp));
    Quat::from_axis_angle(&na::Unit::new_unchecked(e), phi) * r1
}

/// Two-bone IK on world positions, ozz-animation style: turns the middle joint so that the
/// root–tip distance equals the root–target distance (law of cosines), then the root joint so that
/// the tip lands on the target, the pole choosing the bend plane. Never produces NaN: degenerate
/// input (zero-length bones, a target at the root or on the pole line, invalid numbers) gives
/// finite corrections, identity for invalid input (see [`TwoBoneInput::validate`]).
///
/// ```
/// use sinew::math::Vec3;
/// use sinew::solver::analytic::{TwoBoneInput, two_bone};
/// let input = TwoBoneInput {
///     root: Vec3::zeros(),
///     mid: Vec3::new(1.0, 0.0, 0.0),
///     tip: Vec3::new(2.0, 0.0, 0.0),
///     target: Vec3::new(1.0, 1.0, 0.0),
///     pole: Vec3::new(0.0, 0.0, 1.0),
///     ..Default::default()
/// };
/// let out = two_bone(&input);
/// assert!(out.reached);
/// let mid = out.root_correction * input.mid;
/// let tip = mid + out.root_correction * out.mid_correction * (input.tip - input.mid);
/// assert!((tip - input.target).norm() < 1e-9);
/// ```
pub fn two_bone(input: &TwoBoneInput) -> TwoBoneOutput {
    if input.validate().is_err() {
        return TwoBoneOutput::identity();
    }
    let (a, b, c, t) = (input.root, input.mid, input.tip, input.target);
    let (l1, l2) = ((b - a).norm(), (c - b).norm());
    let total = l1 + l2;
    let at = t - a;
    let d_raw = at.norm();
    let d = soften_distance(d_raw, total, input.soften);
    let t_soft = if d_raw > 0.0 { a + at * (d / d_raw) } else { t };
    let bend = match input.mid_axis {
        None => ball_bend(&a, &b, &c, d, &t_soft, &input.pole),
        Some(axis) => {
            let k = axis.normalize();
            let th = hinge_bend_angles(&a, &b, &c, &k, d);
            // The smaller turn, ties to the positive one.
            let pick = if th[0].abs() <= th[1].abs() {
                th[0]
            } else {
                th[1]
            };
            Quat::from_axis_angle(&na::Unit::new_unchecked(k), pick)
        }
    };
    let c1 = b + bend * (c - b);
    let root = aim_upper(&a, &b, &c1, &t_soft, &input.pole);
    let tip_final = a + root * (c1 - a);
    let reached = (tip_final - t).norm() <= 1e-9 * total;
    let w = input.weight;
    let (root_w, bend_w) = if w >= 1.0 {
        (root, bend)
    } else {
        (scale_rotation(&root, w), scale_rotation(&bend, w))
    };
    let tip_correction = match input.tip_target {
        None => Quat::identity(),
        Some(target_rot) => {
            let wanted = if w >= 1.0 {
                target_rot
            } else {
                scale_rotation(&(target_rot * input.tip_rotation.inverse()), w) * input.tip_rotation
            };
            (root_w * bend_w).inverse() * wanted * input.tip_rotation.inverse()
        }
    };
    TwoBoneOutput {
        root_correction: root_w,
        mid_correction: bend_w,
        tip_correction,
        reached,
    }
}

// ---------------------------------------------------------------------------------------------
// The solver
// ---------------------------------------------------------------------------------------------

/// Two-bone IK on the common [`Solver`] interface, for one goal whose chain has exactly two moving
/// joints that move the effector: an upper ball joint (spherical) and a middle joint (spherical, or
/// revolute: a knee bending only about its axis). A third chain joint at the effector's own
/// origin (a wrist or ankle) is allowed: it takes the goal's orientation, when the goal has one.
/// Joint limits are respected (clamped); when clamping costs accuracy, a few refining passes
/// follow and the status says what fits (`Stalled` when limits stop it). The analytic solve is
/// iteration 1. A target farther than `l1 + l2` or nearer than `|l1 − l2|` gives
/// [`Status::Unreachable`] with the limb stretched (folded) toward it.
#[derive(Clone, Debug)]
pub struct TwoBone {
    /// World direction the middle joint should bend toward (see [`TwoBoneInput::pole`]); `None`
    /// keeps the current bend plane. Default `None`.
    pub pole: Option<Vec3>,
    /// Softening ratio in [0, 1] (see [`TwoBoneInput::soften`]); 1, the default, is off.
    pub soften: Real,
    best: BestTracker,
}

impl Default for TwoBone {
    fn default() -> Self {
        Self::new()
    }
}

impl TwoBone {
    /// A two-bone solver keeping the current bend plane, without softening.
    pub fn new() -> Self {
        TwoBone {
            pole: None,
            soften: 1.0,
            best: BestTracker::default(),
        }
    }
    /// The same with a pole direction (world).
    pub fn with_pole(pole: Vec3) -> Self {
        TwoBone {
            pole: Some(pole),
            ..Self::new()
        }
    }
}

struct Limb {
    upper: JointId,
    mid: JointId,
    tip: Option<JointId>,
}

fn classify(model: &Model, problem: &Problem, ws: &Workspace) -> Result<Limb, SolveError> {
    if problem.goals().len() != 1 {
        return Err(Unsupported::TwoBoneGoalCount {
            goals: problem.goals().len(),
        }
        .into());
    }
    let goal = &problem.goals()[0];
    let chain = &problem.chains()[0];
    let joints: &[ChainJoint] = &chain.joints;
    let e = ws.frame_position(model, goal.frame);
    // A last joint at the effector's own origin turns the end only; it is the tip joint.
    let tip = joints.last().filter(|cj| {
        let p = ws.joint_pose(cj.joint).translation.vector;
        joints.len() == 3 && (p - e).norm() <= 1e-12 * (1.0 + e.norm())
    });
    let bones = joints.len() - usize::from(tip.is_some());
    if bones != 2 {
        return Err(Unsupported::TwoBoneChainLength { bones }.into());
    }
    if joints.iter().any(|cj| cj.dir == Direction::Up) {
        return Err(Unsupported::TwoBoneChainRunsUp.into());
    }
    let (upper, mid) = (joints[0].joint, joints[1].joint);
    if model.joint(upper).kind != JointKind::Spherical {
        return Err(Unsupported::TwoBoneUpperJoint {
            joint: model.joint(upper).name.clone(),
            kind: model.joint(upper).kind.name(),
        }
        .into());
    }
    match model.joint(mid).kind {
        JointKind::Spherical | JointKind::Revolute { .. } => {}
        ref k => {
            return Err(Unsupported::TwoBoneMiddleJoint {
                joint: model.joint(mid).name.clone(),
                kind: k.name(),
            }
            .into());
        }
    }
    if let Target::Aim { .. } = goal.target {
        return Err(Unsupported::TwoBoneAimGoal.into());
    }
    Ok(Limb {
        upper,
        mid,
        tip: tip.map(|cj| cj.joint),
    })
}

impl TwoBone {
    /// One analytic solve of the limb within limits; returns true when a limit changed the result.
    fn analytic(
        &self,
        model: &Model,
        problem: &Problem,
        ws: &mut Workspace,
        q: &mut [Real],
        limb: &Limb,
    ) -> bool {
        let goal = &problem.goals()[0];
        let mut clamped = false;
        if let Some(t) = goal.target.position() {
            let a = ws.joint_pose(limb.upper).translation.vector;
            let b = ws.joint_pose(limb.mid).translation.vector;
            let c = ws.frame_position(model, goal.frame);
            let (l1, l2) = ((b - a).norm(), (c - b).norm());
            let d_raw = (t - a).norm();
            let d = soften_distance(d_raw, l1 + l2, self.soften);
            let t_soft = if d_raw > 0.0 {
                a + (t - a) * (d / d_raw)
            } else {
                t
            };
            let pole = match self.pole {
                Some(p) => p,
                None => {
                    let ac = c - a;
                    let n2 = ac.norm_squared();
                    if n2 > 0.0 {
                        (b - a) - ac * ((b - a).dot(&ac) / n2)
                    } else {
                        Vec3::zeros()
                    }
                }
            };
            let mid = model.joint(limb.mid);
            let w_mid = ws.joint_pose(limb.mid).rotation;
            match &mid.kind {
                JointKind::Revolute { axis } => {
                    let k = w_mid * axis.into_inner();
                    let th = hinge_bend_angles(&a, &b, &c, &k, d);
                    let q0 = q[mid.q_index];
                    // Each candidate within limits; keep the one whose distance fits best, then the
                    // smaller turn.
                    let tol = 1e-12 * (l1 + l2);
                    let mut best: Option<(Real, Real, Real, Real)> = None;
                    for dth in th {
                        let v = set_coordinate(mid, q, q0 + dth);
                        let turn = crate::limit::wrap_angle(v - q0);
                        let cn =
                            b + Quat::from_axis_angle(&na::Unit::new_unchecked(k), turn) * (c - b);
                        let err = ((cn - a).norm() - d).abs();
                        let better = match best {
                            None => true,
                            Some((e, t_abs, _, _)) => {
                                err < e - tol || (err <= e + tol && turn.abs() < t_abs)
                            }
                        };
                        if better {
                            best =
                                Some((err, turn.abs(), v, crate::limit::wrap_angle(v - q0 - dth)));
                        }
                    }
                    let (_, _, v, lost) = best.expect("two candidates");
                    q[mid.q_index] = v;
                    clamped |= lost.abs() > 1e-12;
                }
                _ => {
                    let bend = ball_bend(&a, &b, &c, d, &t_soft, &pole);
                    let p = ws.placement_rotation(model, limb.mid);
                    let wanted = p.inverse() * bend * w_mid;
                    let got = set_ball_rotation(mid, q, &wanted);
                    clamped |= crate::math::angle_of(&(got * wanted.inverse())) > 1e-12;
                }
            }
            forward_kinematics_subtree(model, q, ws, limb.mid);
            let c1 = ws.frame_position(model, goal.frame);
            let r = aim_upper(&a, &b, &c1, &t_soft, &pole);
            let upper = model.joint(limb.upper);
            let p = ws.placement_rotation(model, limb.upper);
            let wanted = p.inverse() * r * ws.joint_pose(limb.upper).rotation;
            let got = set_ball_rotation(upper, q, &wanted);
            clamped |= crate::math::angle_of(&(got * wanted.inverse())) > 1e-12;
            forward_kinematics_subtree(model, q, ws, limb.upper);
        }
        if let (Some(tip), Some(r_t)) = (limb.tip, goal.target.orientation()) {
            clamped |= set_end_orientation(model, ws, q, tip, goal.frame, &r_t);
        }
        clamped
    }
}

/// Sets the local rotation of the ball joint `tip` so that frame `frame` (rigid on it) has world
/// rotation `r_t`, within limits; updates its sub-tree. Returns true when the limit changed it.
pub(crate) fn set_end_orientation(
    model: &Model,
    ws: &mut Workspace,
    q: &mut [Real],
    tip: JointId,
    frame: crate::model::FrameId,
    r_t: &Quat,
) -> bool {
    let joint = model.joint(tip);
    if !matches!(joint.kind, JointKind::Spherical | JointKind::Free) {
        return false;
    }
    let w = ws.joint_pose(tip).rotation;
    let f = w.inverse() * ws.frame_pose(model, frame).rotation;
    let p = ws.placement_rotation(model, tip);
    let wanted = p.inverse() * r_t * f.inverse();
    let got = set_ball_rotation(joint, q, &wanted);
    forward_kinematics_subtree(model, q, ws, tip);
    crate::math::angle_of(&(got * wanted.inverse())) > 1e-12
}

impl Solver for TwoBone {
    fn solve(
        &mut self,
        model: &Model,
        problem: &Problem,
        ws: &mut Workspace,
        q: &mut [Real],
    ) -> Result<SolveReport, SolveError> {
        let start = Instant::now();
        problem.validate(model, q)?;
        problem.served_by("two-bone")?;
        if !(0.0..=1.0).contains(&self.soften) {
            return Err(SolveError::BadOption {
                name: "soften",
                what: format!("must be in [0, 1], got {}", self.soften),
            });
        }
        if let Some(p) = self.pole
            && !is_finite3(&p)
        {
            return Err(SolveError::BadOption {
                name: "pole",
                what: "has a NaN or infinite number".into(),
            });
        }
        model.clamp_to_limits_dofs(q, problem.dofs());
        forward_kinematics(model, q, ws);
        let limb = classify(model, problem, ws)?;
        let opts = &problem.options;
        let goal = problem.goals()[0].clone();
        let (_, _, cost0) = problem.start_errors(model, ws)?;
        self.best.reset(q, cost0);
        self.best.reserve_window(opts.stall_window);
        let clamped = self.analytic(model, problem, ws, q, &limb);
        let (pe, oe, cost) = problem.errors(model, ws);
        self.best.offer(q, cost);
        let mut iterations = 1;
        let mut stop = Status::Stalled;
        if clamped && !problem.converged(pe, oe) {
            // Limits cost accuracy: refine the clamped limb with joint-by-joint steps.
            let chain = &problem.chains()[0];
            let anchor_pose = ws.frame_pose(model, chain.base);
            let mut ctx = super::ccd::StepContext::new(Some(chain), anchor_pose, None, 1.0);
            let goals = std::slice::from_ref(&goal);
            while iterations < opts.max_iterations {
                iterations += 1;
                ctx.begin(model, ws, goals);
                for cj in chain.joints.iter().rev() {
                    ctx.step(model, ws, q, cj, goals, &[0]);
                }
                ctx.end(model, ws, q);
                let (p, o, cost) = problem.errors(model, ws);
                self.best.offer(q, cost);
                if problem.converged(p, o) {
                    break;
                }
                if self.best.stalled(opts.stall_window, opts.stall_ratio) {
                    stop = Status::Stalled;
                    break;
                }
                if opts.time_budget.is_some_and(|b| start.elapsed() >= b) {
                    stop = Status::TimedOut;
                    break;
                }
                stop = Status::MaxIterations;
            }
        }
        Ok(finish(
            model, problem, ws, q, &self.best, stop, iterations, start,
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Rng;

    #[test]
    fn horn_recovers_a_rotation() {
        let mut rng = Rng::new(9);
        for _ in 0..200 {
            let r = rng.rotation();
            let mut fit = RotationFit::new();
            for _ in 0..4 {
                let u = Vec3::new(rng.normal(), rng.normal(), rng.normal());
                fit.add(&u, &(r * u), rng.range(0.5, 2.0));
            }
            let got = fit.rotation();
            assert!(crate::math::angle_of(&(got * r.inverse())) < 1e-6);
        }
    }

    #[test]
    fn hinge_angle_recovers_an_angle() {
        let mut rng = Rng::new(10);
        for _ in 0..200 {
            let a = Vec3::new(rng.normal(), rng.normal(), rng.normal()).normalize();
            let phi = rng.range(-3.0, 3.0);
            let r = Quat::from_axis_angle(&na::Unit::new_unchecked(a), phi);
            let mut fit = RotationFit::new();
            for _ in 0..2 {
                let u = Vec3::new(rng.normal(), rng.normal(), rng.normal());
                fit.add(&u, &(r * u), 1.0);
            }
            assert!((fit.hinge_angle(&a) - phi).abs() < 1e-9);
        }
    }

    #[test]
    fn rotation_between_handles_opposite_and_zero() {
        let u = Vec3::new(0.0, 2.0, 0.0);
        let r = rotation_between(&u, &-u);
        assert!((r * u + u).norm() < 1e-12);
        assert_eq!(rotation_between(&Vec3::zeros(), &u), Quat::identity());
    }
}
