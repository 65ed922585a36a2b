//! Goal Jacobians by forward-mode automatic differentiation with dual numbers, the third way
//! next to the analytic [`crate::task::goal_jacobian`] and central finite differences, and a
//! comparison of all three.
//!
//! A [`Dual`] `re + eps ε` with `ε² = 0` carries a value together with its derivative along one
//! direction through every arithmetic operation and elementary function. This module has its own
//! small forward kinematics, generic over the [`Scalar`] (`f64` or [`Dual`]) and written on plain
//! arrays ([`V3`], [`M3`], [`Pose`]): the joint motion of every [`JointKind`], the configuration
//! step `q ⊕ v` ([`integrate_motions`]), the re-placement of a chain's free anchor joint that
//! holds the base frame ([`anchor_base`]) and the goal residuals of [`crate::task`]
//! ([`goal_residual`]). It shares nothing with [`crate::kinematics`] but the model.
//!
//! [`goal_jacobian_autodiff`] evaluates the residual of `q ⊕ (t e_k)` at `t = 0 + 1 ε` for each
//! tangent direction `k` of the problem: the `eps` parts are column `k` of the Jacobian, exact to
//! rounding. [`goal_jacobian_fd`] gives central finite differences of
//! [`crate::task::goal_residual`] through [`Model::integrate`], [`goal_jacobian_analytic`] the
//! analytic rows, and [`max_jacobian_difference`] the largest disagreement among the three.
//!
//! All three describe the same derivative only away from rotation angles of pi in an orientation
//! residual, where the SO(3) logarithm is not differentiable.

use crate::kinematics::{self, Workspace};
use crate::math::{Iso3, Real, Vec3};
use crate::model::{Chain, FrameId, JointId, JointKind, Model};
use crate::solver::{Goal, Problem, Target};
use crate::task::{self, NO_COLUMN};
use nalgebra as na;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// A dual number `re + eps ε` with `ε² = 0`: a value and its derivative along one direction.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Dual {
    /// The value.
    pub re: Real,
    /// The derivative (the coefficient of `ε`).
    pub eps: Real,
}

impl Dual {
    /// `re + eps ε`.
    #[inline]
    pub const fn new(re: Real, eps: Real) -> Self {
        Dual { re, eps }
    }
    /// A constant: derivative zero.
    #[inline]
    pub const fn constant(re: Real) -> Self {
        Dual { re, eps: 0.0 }
    }
    /// The variable itself at `re`: derivative one.
    #[inline]
    pub const fn variable(re: Real) -> Self {
        Dual { re, eps: 1.0 }
    }
}

impl Add for Dual {
    type Output = Dual;
    #[inline]
    fn add(self, o: Dual) -> Dual {
        Dual::new(self.re + o.re, self.eps + o.eps)
    }
}

impl Sub for Dual {
    type Output = Dual;
    #[inline]
    fn sub(self, o: Dual) -> Dual {
        Dual::new(self.re - o.re, self.eps - o.eps)
    }
}

impl Mul for Dual {
    type Output = Dual;
    #[inline]
    fn mul(self, o: Dual) -> Dual {
        Dual::new(self.re * o.re, self.re * o.eps + self.eps * o.re)
    }
}

impl Div for Dual {
    type Output = Dual;
    #[inline]
    fn div(self, o: Dual) -> Dual {
        let r = self.re / o.re;
        Dual::new(r, (self.eps - r * o.eps) / o.re)
    }
}

impl Neg for Dual {
    type Output = Dual;
    #[inline]
    fn neg(self) -> Dual {
        Dual::new(-self.re, -self.eps)
    }
}

/// The scalar of the generic kinematics: `f64` for values, [`Dual`] for values and derivatives.
pub trait Scalar:
    Copy
    + std::fmt::Debug
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// The constant `x`.
    fn from_real(x: Real) -> Self;
    /// The value (the real part).
    fn re(self) -> Real;
    /// Sine.
    fn sin(self) -> Self;
    /// Cosine.
    fn cos(self) -> Self;
    /// Square root (its derivative is infinite at 0).
    fn sqrt(self) -> Self;
    /// Four-quadrant arc tangent of `self / x`.
    fn atan2(self, x: Self) -> Self;
}

impl Scalar for Real {
    #[inline]
    fn from_real(x: Real) -> Self {
        x
    }
    #[inline]
    fn re(self) -> Real {
        self
    }
    #[inline]
    fn sin(self) -> Self {
        Real::sin(self)
    }
    #[inline]
    fn cos(self) -> Self {
        Real::cos(self)
    }
    #[inline]
    fn sqrt(self) -> Self {
        Real::sqrt(self)
    }
    #[inline]
    fn atan2(self, x: Self) -> Self {
        Real::atan2(self, x)
    }
}

impl Scalar for Dual {
    #[inline]
    fn from_real(x: Real) -> Self {
        Dual::constant(x)
    }
    #[inline]
    fn re(self) -> Real {
        self.re
    }
    #[inline]
    fn sin(self) -> Self {
        Dual::new(self.re.sin(), self.eps * self.re.cos())
    }
    #[inline]
    fn cos(self) -> Self {
        Dual::new(self.re.cos(), -self.eps * self.re.sin())
    }
    #[inline]
    fn sqrt(self) -> Self {
        let s = self.re.sqrt();
        Dual::new(s, self.eps / (2.0 * s))
    }
    #[inline]
    fn atan2(self, x: Self) -> Self {
        let d = x.re * x.re + self.re * self.re;
        Dual::new(self.re.atan2(x.re), (x.re * self.eps - self.re * x.eps) / d)
    }
}

/// A 3-vector of scalars.
pub type V3<T> = [T; 3];
/// A 3x3 matrix of scalars, row-major: `m[row][column]`.
pub type M3<T> = [[T; 3]; 3];

#[inline]
fn k<T: Scalar>(x: Real) -> T {
    T::from_real(x)
}

#[inline]
fn vadd<T: Scalar>(a: &V3<T>, b: &V3<T>) -> V3<T> {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

#[inline]
fn vsub<T: Scalar>(a: &V3<T>, b: &V3<T>) -> V3<T> {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[inline]
fn vscale<T: Scalar>(a: &V3<T>, s: T) -> V3<T> {
    [a[0] * s, a[1] * s, a[2] * s]
}

#[inline]
fn dot<T: Scalar>(a: &V3<T>, b: &V3<T>) -> T {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline]
fn mat_mul<T: Scalar>(a: &M3<T>, b: &M3<T>) -> M3<T> {
    let mut out = [[k::<T>(0.0); 3]; 3];
    for r in 0..3 {
        for c in 0..3 {
            out[r][c] = a[r][0] * b[0][c] + a[r][1] * b[1][c] + a[r][2] * b[2][c];
        }
    }
    out
}

#[inline]
fn mat_vec<T: Scalar>(m: &M3<T>, v: &V3<T>) -> V3<T> {
    [dot(&m[0], v), dot(&m[1], v), dot(&m[2], v)]
}

#[inline]
fn transpose<T: Scalar>(m: &M3<T>) -> M3<T> {
    [
        [m[0][0], m[1][0], m[2][0]],
        [m[0][1], m[1][1], m[2][1]],
        [m[0][2], m[1][2], m[2][2]],
    ]
}

fn identity3<T: Scalar>() -> M3<T> {
    let (o, z) = (k::<T>(1.0), k::<T>(0.0));
    [[o, z, z], [z, o, z], [z, z, o]]
}

fn lift_vec<T: Scalar>(v: &Vec3) -> V3<T> {
    [k(v.x), k(v.y), k(v.z)]
}

/// `I + a [w]x + b [w]x^2`.
fn rodrigues<T: Scalar>(w: &V3<T>, a: T, b: T) -> M3<T> {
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

/// A rigid transform `x -> rotation x + translation`, named `a_from_b` like [`Iso3`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose<T> {
    /// The rotation matrix.
    pub rotation: M3<T>,
    /// The translation.
    pub translation: V3<T>,
}

impl<T: Scalar> Pose<T> {
    /// The identity.
    pub fn identity() -> Self {
        Pose {
            rotation: identity3(),
            translation: [k(0.0); 3],
        }
    }
    /// The constant pose of an [`Iso3`].
    pub fn from_iso(x: &Iso3) -> Self {
        let r = x.rotation.to_rotation_matrix();
        let m = r.matrix();
        let mut rotation = identity3();
        for (i, row) in rotation.iter_mut().enumerate() {
            for (j, e) in row.iter_mut().enumerate() {
                *e = k(m[(i, j)]);
            }
        }
        Pose {
            rotation,
            translation: lift_vec(&x.translation.vector),
        }
    }
    /// `self * other`: first `other`, then `self`.
    pub fn compose(&self, other: &Pose<T>) -> Pose<T> {
        Pose {
            rotation: mat_mul(&self.rotation, &other.rotation),
            translation: vadd(
                &mat_vec(&self.rotation, &other.translation),
                &self.translation,
            ),
        }
    }
    /// The inverse transform.
    pub fn inverse(&self) -> Pose<T> {
        let rt = transpose(&self.rotation);
        let t = mat_vec(&rt, &self.translation);
        Pose {
            rotation: rt,
            translation: [-t[0], -t[1], -t[2]],
        }
    }
    /// The image of the point `p`.
    pub fn transform_point(&self, p: &V3<T>) -> V3<T> {
        vadd(&mat_vec(&self.rotation, p), &self.translation)
    }
    /// The real parts as an [`Iso3`] (the rotation re-orthonormalised by nalgebra).
    pub fn to_iso(&self) -> Iso3 {
        let m = na::Matrix3::from_fn(|i, j| self.rotation[i][j].re());
        Iso3::from_parts(
            na::Translation3::new(
                self.translation[0].re(),
                self.translation[1].re(),
                self.translation[2].re(),
            ),
            na::UnitQuaternion::from_matrix(&m),
        )
    }
}

/// The motion of a joint for its coordinates `qj` (`q[q_index ..]`, quaternions unit), the
/// generic twin of [`crate::kinematics::joint_motion`].
pub fn joint_motion<T: Scalar>(kind: &JointKind, qj: &[T]) -> Pose<T> {
    match kind {
        JointKind::Fixed => Pose::identity(),
        JointKind::Revolute { axis } => Pose {
            rotation: axis_angle(&lift_vec(axis), qj[0]),
            translation: [k(0.0); 3],
        },
        JointKind::Prismatic { axis } => Pose {
            rotation: identity3(),
            translation: vscale(&lift_vec(axis), qj[0]),
        },
        JointKind::Spherical => Pose {
            rotation: quaternion_matrix(qj[0], qj[1], qj[2], qj[3]),
            translation: [k(0.0); 3],
        },
        JointKind::Free => Pose {
            rotation: quaternion_matrix(qj[3], qj[4], qj[5], qj[6]),
            translation: [qj[0], qj[1], qj[2]],
        },
    }
}

/// The motion of every joint at the configuration `q ⊕ v`, for a tangent step `v` (length
/// `nv`) of any scalar: one-DOF joints at `q_k + v_k`, ball rotations `R exp(v)`, free joints
/// translated by `v[0..3]` in their placement frame and rotated by `R exp(v[3..6])`, as in
/// [`Model::integrate`].
pub fn integrate_motions<T: Scalar>(model: &Model, q: &[Real], v: &[T]) -> Vec<Pose<T>> {
    model
        .joints()
        .iter()
        .map(|j| {
            let (i, s) = (j.q_index, j.v_index);
            let lifted: Vec<T> = q[i..i + j.kind.nq()].iter().map(|&x| k(x)).collect();
            match j.kind {
                JointKind::Fixed => Pose::identity(),
                JointKind::Revolute { .. } | JointKind::Prismatic { .. } => {
                    joint_motion(&j.kind, &[lifted[0] + v[s]])
                }
                JointKind::Spherical => {
                    let m = joint_motion(&j.kind, &lifted);
                    Pose {
                        rotation: mat_mul(&m.rotation, &exp_so3(&[v[s], v[s + 1], v[s + 2]])),
                        translation: m.translation,
                    }
                }
                JointKind::Free => {
                    let m = joint_motion(&j.kind, &lifted);
                    Pose {
                        rotation: mat_mul(&m.rotation, &exp_so3(&[v[s + 3], v[s + 4], v[s + 5]])),
                        translation: vadd(&m.translation, &[v[s], v[s + 1], v[s + 2]]),
                    }
                }
            }
        })
        .collect()
}

/// World pose of every joint for the joint motions `motions` (one per joint):
/// `world_from_joint[j] = world_from_joint[parent] * parent_from_joint * motion[j]`.
pub fn forward_kinematics<T: Scalar>(model: &Model, motions: &[Pose<T>]) -> Vec<Pose<T>> {
    let mut world = vec![Pose::identity(); model.joints().len()];
    update_joints(model, motions, &mut world, 0..model.joints().len());
    world
}

fn update_joints<T: Scalar>(
    model: &Model,
    motions: &[Pose<T>],
    world: &mut [Pose<T>],
    range: std::ops::Range<usize>,
) {
    for i in range {
        let j = &model.joints()[i];
        let local = Pose::from_iso(&j.parent_from_joint).compose(&motions[i]);
        world[i] = match j.parent {
            Some(p) => world[p.0].compose(&local),
            None => local,
        };
    }
}

/// Recomputes the world poses of the sub-tree of `root` (its ancestors' poses must be current).
pub fn forward_kinematics_subtree<T: Scalar>(
    model: &Model,
    motions: &[Pose<T>],
    world: &mut [Pose<T>],
    root: JointId,
) {
    update_joints(model, motions, world, root.0..model.subtree_end(root));
}

/// World pose of a frame, from the joint poses of [`forward_kinematics`].
pub fn frame_pose<T: Scalar>(model: &Model, world: &[Pose<T>], f: FrameId) -> Pose<T> {
    let fr = model.frame_info(f);
    let placement = Pose::from_iso(&fr.joint_from_frame);
    match fr.joint {
        Some(j) => world[j.0].compose(&placement),
        None => placement,
    }
}

/// Re-places the chain's free anchor joint so that the base frame is at `world_from_base`
/// again: its motion becomes `world_from_placement^-1 * (world_from_base * base^-1) *
/// world_from_anchor`, then its sub-tree is updated. A chain without an anchor is left as it
/// is. The generic twin of [`crate::kinematics::anchor_base`].
pub fn anchor_base<T: Scalar>(
    model: &Model,
    motions: &mut [Pose<T>],
    world: &mut [Pose<T>],
    chain: &Chain,
    world_from_base: &Pose<T>,
) {
    let Some(a) = chain.anchor else { return };
    let current = frame_pose(model, world, chain.base);
    let correction = world_from_base.compose(&current.inverse());
    let joint = model.joint(a);
    let placement = Pose::from_iso(&joint.parent_from_joint);
    let world_from_placement = match joint.parent {
        Some(p) => world[p.0].compose(&placement),
        None => placement,
    };
    motions[a.0] = world_from_placement
        .inverse()
        .compose(&correction)
        .compose(&world[a.0]);
    forward_kinematics_subtree(model, motions, world, a);
}

/// The goal's weighted residual `f(q)` (length [`Goal::rows`]) for the joint poses `world`, the
/// generic twin of [`crate::task::goal_residual`]: `w_p (p - p_t)`, `w_o log(R R_t^T)`, both,
/// or `w_o (R a - d)` with `d` the unit direction to the aim point.
pub fn goal_residual<T: Scalar>(model: &Model, world: &[Pose<T>], goal: &Goal) -> Vec<T> {
    let x = frame_pose(model, world, goal.frame);
    let p = x.translation;
    let (wp, wo) = (
        k::<T>(goal.position_weight),
        k::<T>(goal.orientation_weight),
    );
    let position = |t: &Vec3| vscale(&vsub(&p, &lift_vec(t)), wp);
    let orientation = |r: &na::UnitQuaternion<Real>| {
        let rt = Pose::<T>::from_iso(&Iso3::from_parts(na::Translation3::identity(), *r));
        vscale(
            &log_so3(&mat_mul(&x.rotation, &transpose(&rt.rotation))),
            wo,
        )
    };
    match goal.target {
        Target::Position(t) => position(&t).to_vec(),
        Target::Orientation(r) => orientation(&r).to_vec(),
        Target::Pose(t) => {
            let mut out = position(&t.translation.vector).to_vec();
            out.extend_from_slice(&orientation(&t.rotation));
            out
        }
        Target::Aim { axis, point } => {
            let a = mat_vec(&x.rotation, &lift_vec(&axis.normalize()));
            let d = vsub(&lift_vec(&point), &p);
            let n = dot(&d, &d).sqrt();
            let d = if n.re() > 1e-12 {
                vscale(&d, k::<T>(1.0) / n)
            } else {
                a
            };
            vscale(&vsub(&a, &d), wo).to_vec()
        }
    }
}

/// The Jacobian of goal `goal` of `problem` at `q` (unit quaternions) by dual numbers:
/// `goal.rows()` rows, one column per entry of [`Problem::dofs`] in that order. Column `c` is
/// the `eps` part of the residual at `q ⊕ (t e_k)`, `k = dofs[c]`, `t = 0 + 1 ε`, with the base
/// held by [`anchor_base`] when the goal's chain runs up through the hierarchy. Independent of
/// [`crate::kinematics`]; allocates.
pub fn goal_jacobian_autodiff(
    model: &Model,
    problem: &Problem,
    goal: usize,
    q: &[Real],
) -> na::DMatrix<Real> {
    let g = &problem.goals()[goal];
    let chain = &problem.chains()[goal];
    let dofs = problem.dofs();
    let zero = vec![0.0; model.nv()];
    let world0 = forward_kinematics(model, &integrate_motions(model, q, &zero));
    let base0 = frame_pose(model, &world0, problem.base());
    let base = Pose {
        rotation: base0.rotation.map(|r| r.map(Dual::constant)),
        translation: base0.translation.map(Dual::constant),
    };
    let mut out = na::DMatrix::zeros(g.rows(), dofs.len());
    let mut v = vec![Dual::constant(0.0); model.nv()];
    for (c, &vi) in dofs.iter().enumerate() {
        v[vi] = Dual::variable(0.0);
        let mut motions = integrate_motions(model, q, &v);
        v[vi] = Dual::constant(0.0);
        let mut world = forward_kinematics(model, &motions);
        anchor_base(model, &mut motions, &mut world, chain, &base);
        for (r, e) in goal_residual(model, &world, g).iter().enumerate() {
            out[(r, c)] = e.eps;
        }
    }
    out
}

/// The Jacobian of goal `goal` of `problem` at `q` by central finite differences of
/// [`crate::task::goal_residual`] (same layout as [`goal_jacobian_autodiff`]): each column steps
/// one tangent coordinate by `±h` through [`Model::integrate`], with the base held by
/// [`crate::kinematics::anchor_base`]. Allocates; for checks.
pub fn goal_jacobian_fd(
    model: &Model,
    problem: &Problem,
    goal: usize,
    q: &[Real],
    h: Real,
) -> na::DMatrix<Real> {
    let g = &problem.goals()[goal];
    let chain = &problem.chains()[goal];
    let cols = problem.dofs();
    let mut out = na::DMatrix::zeros(g.rows(), cols.len());
    let mut ws = Workspace::new(model);
    kinematics::forward_kinematics(model, q, &mut ws);
    let base = ws.frame_pose(model, problem.base());
    let mut qp = q.to_vec();
    let mut v = vec![0.0; model.nv()];
    let mut rp = [0.0; 6];
    let mut rm = [0.0; 6];
    for (c, &vi) in cols.iter().enumerate() {
        for (sign, r) in [(1.0, &mut rp), (-1.0, &mut rm)] {
            v[vi] = sign * h;
            model.integrate(q, &v, &mut qp);
            kinematics::forward_kinematics(model, &qp, &mut ws);
            kinematics::anchor_base(model, &mut qp, &mut ws, chain, &base);
            task::goal_residual(model, &ws, g, r);
        }
        v[vi] = 0.0;
        for r in 0..g.rows() {
            out[(r, c)] = (rp[r] - rm[r]) / (2.0 * h);
        }
    }
    out
}

/// The analytic Jacobian of goal `goal` of `problem` at `q` from [`crate::task::goal_jacobian`]
/// (same layout as [`goal_jacobian_autodiff`]). Allocates.
pub fn goal_jacobian_analytic(
    model: &Model,
    problem: &Problem,
    goal: usize,
    q: &[Real],
) -> na::DMatrix<Real> {
    let g = &problem.goals()[goal];
    let mut ws = Workspace::new(model);
    kinematics::forward_kinematics(model, q, &mut ws);
    let mut col_of = vec![NO_COLUMN; model.nv()];
    for (c, &v) in problem.dofs().iter().enumerate() {
        col_of[v] = c;
    }
    let mut j = na::DMatrix::zeros(g.rows(), problem.dofs().len());
    task::goal_jacobian(
        model,
        &ws,
        q,
        g,
        &problem.chains()[goal],
        &col_of,
        &mut j,
        0,
    );
    j
}

/// The finite-difference step [`max_jacobian_difference`] uses (tangent units: rad or model
/// units).
pub const FD_STEP: Real = 1e-6;

/// The largest absolute difference between any two of the three Jacobians (analytic, central
/// finite differences with step [`FD_STEP`], dual numbers) of every goal of `problem` at `q`
/// (unit quaternions). Small (about 1e-8 for unit-sized models) when the analytic Jacobian is
/// right; finite differences limit the agreement.
pub fn max_jacobian_difference(model: &Model, problem: &Problem, q: &[Real]) -> Real {
    let mut worst: Real = 0.0;
    for goal in 0..problem.goals().len() {
        let a = goal_jacobian_analytic(model, problem, goal, q);
        let f = goal_jacobian_fd(model, problem, goal, q, FD_STEP);
        let d = goal_jacobian_autodiff(model, problem, goal, q);
        for (x, y) in [(&a, &f), (&a, &d), (&f, &d)] {
            worst = worst.max((x - y).abs().max());
        }
    }
    worst
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::{Quat, Rng};

    fn close(a: Real, b: Real, tol: Real) -> bool {
        (a - b).abs() <= tol * (1.0 + a.abs().max(b.abs()))
    }

    /// Derivative of `f` at `x` by dual numbers against central differences of its real part.
    fn check_unary(f: impl Fn(Dual) -> Dual, x: Real) {
        let d = f(Dual::variable(x));
        let h = 1e-6;
        let fd = (f(Dual::constant(x + h)).re - f(Dual::constant(x - h)).re) / (2.0 * h);
        assert!(close(d.eps, fd, 1e-7), "at {x}: {} vs {fd}", d.eps);
        assert_eq!(f(Dual::constant(x)).eps, 0.0);
    }

    #[test]
    fn dual_arithmetic_and_functions_have_the_right_derivatives() {
        let mut rng = Rng::new(3);
        for _ in 0..200 {
            let x = rng.range(0.1, 3.0);
            let c = Dual::constant(rng.range(-2.0, 2.0));
            check_unary(|d| d + c, x);
            check_unary(|d| c - d, x);
            check_unary(|d| d * d * c, x);
            check_unary(|d| c / d, x);
            check_unary(|d| -d / (d + c * c + Dual::constant(1.0)), x);
            check_unary(Scalar::sin, x);
            check_unary(Scalar::cos, x);
            check_unary(Scalar::sqrt, x);
            check_unary(|d| d.atan2(c), x);
            check_unary(|d| c.atan2(d - Dual::constant(1.5)), x);
            check_unary(|d| (d * d).sin().sqrt(), x.min(1.7));
        }
        let y = Dual::new(0.3, -1.0);
        let x = Dual::new(-0.8, 2.0);
        let a = y.atan2(x);
        assert!(close(a.re, 0.3f64.atan2(-0.8), 1e-15));
        assert!(close(
            a.eps,
            (-0.8 * -1.0 - 0.3 * 2.0) / (0.64 + 0.09),
            1e-14
        ));
    }

    fn from_nalgebra(q: &Quat) -> M3<Real> {
        Pose::from_iso(&Iso3::from_parts(na::Translation3::identity(), *q)).rotation
    }

    #[test]
    fn exp_and_log_match_the_quaternion_versions() {
        let mut rng = Rng::new(5);
        for i in 0..500 {
            let w = Vec3::new(rng.normal(), rng.normal(), rng.normal()).normalize()
                * match i % 4 {
                    0 => rng.range(0.0, 1e-5),
                    1 => std::f64::consts::PI - rng.range(1e-9, 1e-4),
                    _ => rng.range(0.0, std::f64::consts::PI),
                };
            let m = exp_so3(&[w.x, w.y, w.z]);
            let reference = from_nalgebra(&crate::math::exp_so3(&w));
            for r in 0..3 {
                for c in 0..3 {
                    assert!((m[r][c] - reference[r][c]).abs() < 1e-14, "{w}");
                }
            }
            let back = log_so3(&m);
            let expected = crate::math::log_so3(&crate::math::exp_so3(&w));
            assert!((Vec3::from(back) - expected).norm() < 1e-8, "{w}: {back:?}");
        }
    }

    /// d/dt log(exp(t u) M) and d/dt exp(w + t u) by duals against central differences.
    #[test]
    fn exp_and_log_derivatives_match_finite_differences() {
        let mut rng = Rng::new(9);
        let h = 1e-6;
        for i in 0..300 {
            let u = [rng.normal(), rng.normal(), rng.normal()];
            let w = Vec3::new(rng.normal(), rng.normal(), rng.normal()).normalize()
                * match i % 3 {
                    0 => 1e-7,
                    1 => 0.0,
                    _ => rng.range(0.0, 2.8),
                };
            let wd = |t: Dual| [0, 1, 2].map(|a| Dual::constant(w[a]) + t * Dual::constant(u[a]));
            let wf = |t: Real| [0, 1, 2].map(|a| w[a] + t * u[a]);
            let e = exp_so3(&wd(Dual::variable(0.0)));
            let (ep, em) = (exp_so3(&wf(h)), exp_so3(&wf(-h)));
            for r in 0..3 {
                for c in 0..3 {
                    let fd = (ep[r][c] - em[r][c]) / (2.0 * h);
                    assert!((e[r][c].eps - fd).abs() < 1e-7, "exp at {w}: {r} {c}");
                }
            }
            let m = from_nalgebra(&rng.rotation());
            let md = m.map(|row| row.map(Dual::constant));
            let l = log_so3(&mat_mul(&exp_so3(&wd(Dual::variable(0.0))), &md));
            let lp = log_so3(&mat_mul(&exp_so3(&wf(h)), &m));
            let lm = log_so3(&mat_mul(&exp_so3(&wf(-h)), &m));
            if Vec3::from(lp).norm() > 3.1 {
                continue;
            }
            for a in 0..3 {
                let fd = (lp[a] - lm[a]) / (2.0 * h);
                assert!((l[a].eps - fd).abs() < 1e-6, "log: {} vs {fd}", l[a].eps);
            }
        }
        // At the identity the derivative of log(exp(t u)) is u itself.
        let u = [0.3, -0.2, 0.5];
        let l = log_so3(&exp_so3(&u.map(|x| Dual::new(0.0, x))));
        for a in 0..3 {
            assert!((l[a].eps - u[a]).abs() < 1e-15 && l[a].re == 0.0);
        }
    }

    #[test]
    fn pose_algebra_matches_isometries() {
        let mut rng = Rng::new(11);
        for _ in 0..100 {
            let a = Iso3::from_parts(
                na::Translation3::new(rng.normal(), rng.normal(), rng.normal()),
                rng.rotation(),
            );
            let b = Iso3::from_parts(
                na::Translation3::new(rng.normal(), rng.normal(), rng.normal()),
                rng.rotation(),
            );
            let ab = Pose::<Real>::from_iso(&a).compose(&Pose::from_iso(&b));
            let inv = Pose::<Real>::from_iso(&a).inverse();
            let p = Vec3::new(rng.normal(), rng.normal(), rng.normal());
            let pa = Pose::<Real>::from_iso(&a).transform_point(&[p.x, p.y, p.z]);
            assert!((Vec3::from(pa) - (a * na::Point3::from(p)).coords).norm() < 1e-12);
            assert!(
                ab.to_iso()
                    .translation
                    .vector
                    .metric_distance(&(a * b).translation.vector)
                    < 1e-12
            );
            assert!(ab.to_iso().rotation.angle_to(&(a * b).rotation) < 1e-12);
            assert!(
                inv.to_iso()
                    .translation
                    .vector
                    .metric_distance(&a.inverse().translation.vector)
                    < 1e-12
            );
            assert!(inv.to_iso().rotation.angle_to(&a.inverse().rotation) < 1e-12);
        }
        let q = Quat::from_scaled_axis(Vec3::new(0.2, -0.4, 0.9));
        let m = quaternion_matrix(q.i, q.j, q.k, q.w);
        let r = from_nalgebra(&q);
        assert!((0..9).all(|i| (m[i / 3][i % 3] - r[i / 3][i % 3]).abs() < 1e-15));
    }
}
