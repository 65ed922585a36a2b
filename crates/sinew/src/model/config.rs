//! Configurations (`q`, length `nq`) and tangent steps (`v`, length `nv`): neutral, random,
//! integrate, difference, limits. See [`crate::model`] for the layout.

use crate::math::{Quat, Real, Rng, Vec3, exp_so3, log_so3};
use crate::model::{JointKind, JointLimit, Model};
use nalgebra as na;

/// Errors in a configuration given by the caller.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// Wrong length.
    #[error("configuration has {found} values, the model needs {expected}")]
    Length {
        /// nq of the model.
        expected: usize,
        /// Length given.
        found: usize,
    },
    /// A tangent step (`v`, length `nv`) of the wrong length.
    #[error("tangent step has {found} values, the model has {expected} degrees of freedom")]
    TangentLength {
        /// nv of the model.
        expected: usize,
        /// Length given.
        found: usize,
    },
    /// NaN or infinite value.
    #[error("configuration value {index} (joint '{joint}') is not finite")]
    NotFinite {
        /// Index in q.
        index: usize,
        /// Joint owning it.
        joint: String,
    },
    /// A quaternion far from unit length (or zero).
    #[error("joint '{joint}': quaternion has length {norm}, expected 1")]
    NotUnit {
        /// Joint.
        joint: String,
        /// Its norm.
        norm: Real,
    },
    /// A joint value given by a name that no moving joint of the model has.
    #[error("no moving joint named '{name}'{}", near_list(.near))]
    UnknownJoint {
        /// The name given.
        name: String,
        /// The closest names of moving joints.
        near: Vec<String>,
    },
    /// A joint given a number of values other than its kind takes.
    #[error("joint '{joint}' takes {expected} ({layout}), got {found}")]
    Arity {
        /// Joint.
        joint: String,
        /// Values it takes.
        expected: usize,
        /// Values given.
        found: usize,
        /// What the values are.
        layout: &'static str,
    },
    /// A joint value that is NaN or infinite.
    #[error("joint '{joint}': value {index} is not a finite number")]
    NotFiniteValue {
        /// Joint.
        joint: String,
        /// Index among the joint's values (from 0).
        index: usize,
    },
    /// A flat list of joint values of the wrong length.
    #[error(
        "expected {expected} numbers, one block per moving joint in model order ({order}; `sinew info` lists the joints), got {found}"
    )]
    ListLength {
        /// Numbers expected (nq).
        expected: usize,
        /// Numbers given.
        found: usize,
        /// The joints in order, each with its count.
        order: String,
    },
}

impl ConfigError {
    /// `Ok` when a configuration of `found` values fits a model of `expected` (nq), else
    /// [`ConfigError::Length`].
    #[inline]
    pub fn check_length(expected: usize, found: usize) -> Result<(), ConfigError> {
        if found == expected {
            Ok(())
        } else {
            Err(ConfigError::Length { expected, found })
        }
    }
}

fn near_list(near: &[String]) -> String {
    if near.is_empty() {
        String::new()
    } else {
        format!("; did you mean: {}?", near.join(", "))
    }
}

/// What the values of a joint kind are, in [`Model::joint_values`] order.
pub fn joint_value_layout(kind: &JointKind) -> &'static str {
    match kind {
        JointKind::Fixed => "no values: a fixed joint",
        JointKind::Revolute { .. } => "one angle [rad]",
        JointKind::Prismatic { .. } => "one displacement [model units]",
        JointKind::Spherical => "a rotation w, x, y, z",
        JointKind::Free => "a translation x, y, z, then a rotation w, x, y, z",
    }
}

pub(crate) fn quat_at(q: &[Real], i: usize) -> Quat {
    Quat::new_unchecked(na::Quaternion::new(q[i + 3], q[i], q[i + 1], q[i + 2]))
}

pub(crate) fn set_quat(q: &mut [Real], i: usize, r: &Quat) {
    let c = r.coords; // x, y, z, w
    q[i..i + 4].copy_from_slice(&[c[0], c[1], c[2], c[3]]);
}

/// Swing-twist split of `r` about the unit `axis`: returns (swing rotation vector, twist angle).
pub fn swing_twist(r: &Quat, axis: &Vec3) -> (Vec3, Real) {
    let r = if r.w < 0.0 {
        Quat::new_unchecked(-r.into_inner())
    } else {
        *r
    };
    let v = r.imag();
    let p = axis * v.dot(axis);
    let twist_angle = 2.0 * p.dot(axis).atan2(r.w);
    let twist = exp_so3(&(axis * twist_angle));
    let swing = r * twist.inverse();
    (log_so3(&swing), twist_angle)
}

impl Model {
    /// The neutral configuration: every angle and displacement zero, every rotation identity.
    pub fn neutral(&self) -> Vec<Real> {
        let mut q = vec![0.0; self.nq];
        for j in &self.joints {
            match j.kind {
                JointKind::Spherical => q[j.q_index + 3] = 1.0,
                JointKind::Free => q[j.q_index + 6] = 1.0,
                _ => {}
            }
        }
        q
    }

    /// A random configuration within limits, reproducible from `seed`. Unlimited revolute
    /// joints take angles in [-pi, pi], unlimited prismatic ones in [-1, 1], free joints a
    /// translation in [-1, 1]^3; rotations are uniform, then limited.
    pub fn random(&self, seed: u64) -> Vec<Real> {
        let mut rng = Rng::new(seed);
        self.random_with(&mut rng)
    }

    /// A random configuration drawn from `rng` (see [`Model::random`]).
    pub fn random_with(&self, rng: &mut Rng) -> Vec<Real> {
        let mut q = vec![0.0; self.nq];
        self.random_into_at(rng, &mut q);
        q
    }

    /// A random configuration drawn from `rng` into `q` (length nq), as [`Model::random_with`]
    /// without allocating. A `q` of the wrong length is refused (nothing is drawn or written).
    pub fn random_into(&self, rng: &mut Rng, q: &mut [Real]) -> Result<(), ConfigError> {
        self.check_q(q)?;
        self.random_into_at(rng, q);
        Ok(())
    }

    /// [`Model::random_into`] for a `q` of length nq (the library's own buffers).
    pub(crate) fn random_into_at(&self, rng: &mut Rng, q: &mut [Real]) {
        for j in &self.joints {
            match j.kind {
                JointKind::Spherical => set_quat(q, j.q_index, &Quat::identity()),
                JointKind::Free => {
                    q[j.q_index..j.q_index + 3].fill(0.0);
                    set_quat(q, j.q_index + 3, &Quat::identity());
                }
                JointKind::Fixed => {}
                _ => q[j.q_index] = 0.0,
            }
        }
        for j in &self.joints {
            let i = j.q_index;
            match (&j.kind, &j.limit) {
                (JointKind::Revolute { .. }, JointLimit::Range { lower, upper }) => {
                    q[i] = rng.range(lower.max(-1e3), upper.min(1e3))
                }
                (JointKind::Prismatic { .. }, JointLimit::Range { lower, upper }) => {
                    q[i] = rng.range(lower.max(-1e3), upper.min(1e3))
                }
                (JointKind::Revolute { .. }, _) => {
                    q[i] = rng.range(-std::f64::consts::PI, std::f64::consts::PI)
                }
                (JointKind::Prismatic { .. }, _) => q[i] = rng.range(-1.0, 1.0),
                (JointKind::Spherical, _) => set_quat(q, i, &rng.rotation()),
                (JointKind::Free, _) => {
                    for k in 0..3 {
                        q[i + k] = rng.range(-1.0, 1.0);
                    }
                    set_quat(q, i + 3, &rng.rotation());
                }
                (JointKind::Fixed, _) => {}
            }
        }
        self.clamp_to_limits_at(q);
    }

    /// `q_out = q ⊕ v`: moves `q` by the tangent step `v` (rotations through the exponential map).
    /// A `q` or `q_out` of the wrong length ([`ConfigError::Length`]) or a `v` of the wrong
    /// length ([`ConfigError::TangentLength`]) is refused (nothing is written).
    pub fn integrate(&self, q: &[Real], v: &[Real], q_out: &mut [Real]) -> Result<(), ConfigError> {
        self.check_q(q)?;
        self.check_v(v)?;
        self.check_q(q_out)?;
        self.integrate_at(q, v, q_out);
        Ok(())
    }

    /// [`Model::integrate`] for vectors of the model's lengths (the library's own loops).
    #[inline]
    pub(crate) fn integrate_at(&self, q: &[Real], v: &[Real], q_out: &mut [Real]) {
        q_out.copy_from_slice(q);
        self.integrate_in_place_at(q_out, v, 1.0);
    }

    /// `q = q ⊕ (scale * v)`, in place; refuses what [`Model::integrate`] refuses.
    pub fn integrate_in_place(
        &self,
        q: &mut [Real],
        v: &[Real],
        scale: Real,
    ) -> Result<(), ConfigError> {
        self.check_q(q)?;
        self.check_v(v)?;
        self.integrate_in_place_at(q, v, scale);
        Ok(())
    }

    /// [`Model::integrate_in_place`] for vectors of the model's lengths.
    pub(crate) fn integrate_in_place_at(&self, q: &mut [Real], v: &[Real], scale: Real) {
        for j in &self.joints {
            let (i, k) = (j.q_index, j.v_index);
            match j.kind {
                JointKind::Fixed => {}
                // A zero step leaves the coordinate's bits as they are (-0.0 + 0.0 is +0.0).
                JointKind::Revolute { .. } | JointKind::Prismatic { .. } => {
                    if v[k] != 0.0 {
                        q[i] += scale * v[k]
                    }
                }
                JointKind::Spherical => {
                    let w = Vec3::new(v[k], v[k + 1], v[k + 2]) * scale;
                    if w == Vec3::zeros() {
                        continue;
                    }
                    let r = quat_at(q, i) * exp_so3(&w);
                    set_quat(q, i, &r.renormalize_fast_copy());
                }
                JointKind::Free => {
                    for a in 0..3 {
                        if v[k + a] != 0.0 {
                            q[i + a] += scale * v[k + a];
                        }
                    }
                    let w = Vec3::new(v[k + 3], v[k + 4], v[k + 5]) * scale;
                    if w == Vec3::zeros() {
                        continue;
                    }
                    let r = quat_at(q, i + 3) * exp_so3(&w);
                    set_quat(q, i + 3, &r.renormalize_fast_copy());
                }
            }
        }
    }

    /// The step `v` with `integrate(q0, v) == q1` (rotations through the logarithm, so each
    /// rotational part has angle at most pi). A `q0` or `q1` of the wrong length
    /// ([`ConfigError::Length`]) or a `v` of the wrong length ([`ConfigError::TangentLength`]) is
    /// refused (nothing is written).
    pub fn difference(&self, q0: &[Real], q1: &[Real], v: &mut [Real]) -> Result<(), ConfigError> {
        self.check_q(q0)?;
        self.check_q(q1)?;
        self.check_v(v)?;
        self.difference_at(q0, q1, v);
        Ok(())
    }

    /// [`Model::difference`] for vectors of the model's lengths (the library's own loops).
    pub(crate) fn difference_at(&self, q0: &[Real], q1: &[Real], v: &mut [Real]) {
        for j in &self.joints {
            let (i, k) = (j.q_index, j.v_index);
            match j.kind {
                JointKind::Fixed => {}
                JointKind::Revolute { .. } | JointKind::Prismatic { .. } => v[k] = q1[i] - q0[i],
                JointKind::Spherical => {
                    let w = log_so3(&(quat_at(q0, i).inverse() * quat_at(q1, i)));
                    v[k..k + 3].copy_from_slice(w.as_slice());
                }
                JointKind::Free => {
                    for a in 0..3 {
                        v[k + a] = q1[i + a] - q0[i + a];
                    }
                    let w = log_so3(&(quat_at(q0, i + 3).inverse() * quat_at(q1, i + 3)));
                    v[k + 3..k + 6].copy_from_slice(w.as_slice());
                }
            }
        }
    }

    /// The values of every moving joint of `q` by name, in model order: one number for a
    /// revolute or prismatic joint, `[w, x, y, z]` for a ball joint, `[x, y, z, w, x, y, z]` for a
    /// free joint (translation, then rotation). Fixed joints are left out. A `q` of the wrong
    /// length is refused.
    pub fn joint_values(&self, q: &[Real]) -> Result<Vec<(String, Vec<Real>)>, ConfigError> {
        self.check_q(q)?;
        Ok(self
            .joints
            .iter()
            .filter(|j| j.kind.nq() > 0)
            .map(|j| (j.name.clone(), joint_values_of(j, q)))
            .collect())
    }

    /// The configuration with the given joints set from their values (the layout of
    /// [`Model::joint_values`]); the joints not listed keep their value in `q`. Unknown names,
    /// a wrong number of values, NaN or infinity, and rotations far from unit length (off by more
    /// than 1e-3; nearer ones are renormalised) are errors naming the joint. Limits are not
    /// applied (see [`Model::clamp_joints_reporting`]). A `q` of the wrong length is refused.
    pub fn set_joint_values(
        &self,
        q: &mut [Real],
        values: &[(String, Vec<Real>)],
    ) -> Result<(), ConfigError> {
        self.check_q(q)?;
        for (name, v) in values {
            let Some(j) = self
                .joints
                .iter()
                .find(|j| j.name == *name && j.kind.nq() > 0)
            else {
                return Err(ConfigError::UnknownJoint {
                    name: name.clone(),
                    near: self.near_moving_joints(name, 5),
                });
            };
            set_joint_values_of(j, q, v)?;
        }
        Ok(())
    }

    /// A configuration from a flat list: the [`Model::joint_values`] of every moving joint, in
    /// model order, one after the other (so `nq` numbers). A wrong length is an error listing the
    /// joints and their counts.
    pub fn config_from_list(&self, list: &[Real]) -> Result<Vec<Real>, ConfigError> {
        let moving: Vec<&crate::model::Joint> =
            self.joints.iter().filter(|j| j.kind.nq() > 0).collect();
        if list.len() != self.nq {
            let mut order: Vec<String> = moving
                .iter()
                .take(12)
                .map(|j| match j.kind.nq() {
                    1 => j.name.clone(),
                    n => format!("{} x{n}", j.name),
                })
                .collect();
            if moving.len() > 12 {
                order.push(format!("... {} more", moving.len() - 12));
            }
            return Err(ConfigError::ListLength {
                expected: self.nq,
                found: list.len(),
                order: order.join(", "),
            });
        }
        let mut q = self.neutral();
        let mut at = 0;
        for j in moving {
            let n = j.kind.nq();
            set_joint_values_of(j, &mut q, &list[at..at + n])?;
            at += n;
        }
        Ok(q)
    }

    /// Clamps `q` to the joint limits and returns the names of the joints that moved. A `q` of
    /// the wrong length is refused (nothing is written).
    pub fn clamp_joints_reporting(&self, q: &mut [Real]) -> Result<Vec<String>, ConfigError> {
        self.check_q(q)?;
        let mut moved = Vec::new();
        for j in &self.joints {
            let before: Vec<Real> = q[j.q_index..j.q_index + j.kind.nq()].to_vec();
            self.clamp_joint(j, q);
            if before
                .iter()
                .zip(&q[j.q_index..j.q_index + j.kind.nq()])
                .any(|(a, b)| (a - b).abs() > 1e-12)
            {
                moved.push(j.name.clone());
            }
        }
        Ok(moved)
    }

    fn near_moving_joints(&self, name: &str, n: usize) -> Vec<String> {
        crate::model::nearest_names(
            name,
            self.joints
                .iter()
                .filter(|j| j.kind.nq() > 0)
                .map(|j| j.name.as_str()),
            n,
        )
    }

    /// Checks length, finiteness and unit quaternions (to 1e-6, then renormalises them).
    pub fn check_config(&self, q: &mut [Real]) -> Result<(), ConfigError> {
        self.check_config_exact(q)?;
        for j in &self.joints {
            renormalize_joint(j, q);
        }
        Ok(())
    }

    /// Checks the length of `q` only (`nq`): what [`forward_kinematics`] needs to read every
    /// joint's coordinates, in constant time (the per-frame check; [`Model::check_config_exact`]
    /// also checks the values).
    ///
    /// [`forward_kinematics`]: crate::kinematics::forward_kinematics
    #[inline]
    pub fn check_q(&self, q: &[Real]) -> Result<(), ConfigError> {
        ConfigError::check_length(self.nq, q.len())
    }

    /// Checks the length of a tangent step `v` only (`nv`), as [`Model::check_q`] does for `q`.
    #[inline]
    pub fn check_v(&self, v: &[Real]) -> Result<(), ConfigError> {
        self.check_v_len(v.len())
    }

    #[inline]
    pub(crate) fn check_v_len(&self, len: usize) -> Result<(), ConfigError> {
        if len == self.nv {
            Ok(())
        } else {
            Err(ConfigError::TangentLength {
                expected: self.nv,
                found: len,
            })
        }
    }

    /// Checks `q` like [`Model::check_config`] (length, finite values, unit quaternions to 1e-6)
    /// without changing it, so that joints a solve does not move keep their values bit for bit.
    pub fn check_config_exact(&self, q: &[Real]) -> Result<(), ConfigError> {
        self.check_q(q)?;
        for j in &self.joints {
            for index in j.q_index..j.q_index + j.kind.nq() {
                if !q[index].is_finite() {
                    return Err(ConfigError::NotFinite {
                        index,
                        joint: j.name.clone(),
                    });
                }
            }
            if let Some(qi) = quat_index(j) {
                let norm = quat_norm(q, qi);
                if (norm - 1.0).abs() > 1e-6 {
                    return Err(ConfigError::NotUnit {
                        joint: j.name.clone(),
                        norm,
                    });
                }
            }
        }
        Ok(())
    }

    /// Renormalises the quaternions of the ball and free joints owning some of the tangent
    /// indices `dofs` (in model order); every other coordinate is left as it is.
    pub(crate) fn renormalize_dofs(&self, q: &mut [Real], dofs: &[usize]) {
        let mut last = usize::MAX;
        for &v in dofs {
            let j = self.joint_of_dof(v);
            if j != last {
                renormalize_joint(&self.joints[j], q);
                last = j;
            }
        }
    }

    /// True when `q` satisfies every joint limit to within `tol`. A `q` of the wrong length is
    /// refused.
    pub fn within_limits(&self, q: &[Real], tol: Real) -> Result<bool, ConfigError> {
        self.check_q(q)?;
        Ok(self.within_limits_at(q, tol))
    }

    /// [`Model::within_limits`] for a `q` of length nq.
    pub(crate) fn within_limits_at(&self, q: &[Real], tol: Real) -> bool {
        self.joints.iter().all(|j| match (&j.kind, &j.limit) {
            (_, JointLimit::None) => true,
            (_, JointLimit::Range { lower, upper }) => {
                q[j.q_index] >= lower - tol && q[j.q_index] <= upper + tol
            }
            (
                JointKind::Spherical,
                JointLimit::SwingTwist {
                    axis,
                    swing,
                    twist_min,
                    twist_max,
                },
            ) => {
                let (s, t) = swing_twist(&quat_at(q, j.q_index), axis);
                s.norm() <= swing + tol && t >= twist_min - tol && t <= twist_max + tol
            }
            (JointKind::Spherical, JointLimit::RotationAngle { max }) => {
                crate::math::angle_of(&quat_at(q, j.q_index)) <= max + tol
            }
            _ => true,
        })
    }

    /// Projects `q` onto the joint limits (ranges clamped; swing and twist clamped separately; a
    /// ball joint's total rotation angle shrunk about the same axis). A `q` of the wrong length is
    /// refused (nothing is written).
    pub fn clamp_to_limits(&self, q: &mut [Real]) -> Result<(), ConfigError> {
        self.check_q(q)?;
        self.clamp_to_limits_at(q);
        Ok(())
    }

    /// [`Model::clamp_to_limits`] for a `q` of length nq.
    pub(crate) fn clamp_to_limits_at(&self, q: &mut [Real]) {
        for j in &self.joints {
            self.clamp_joint(j, q);
        }
    }

    /// Projects joint `j` of `q` onto its limit, with the projections of [`JointLimit`]
    /// (ranges clamped; swing and twist clamped separately); a joint
    /// within its limit keeps its values bit for bit.
    pub(crate) fn clamp_joint(&self, j: &crate::model::Joint, q: &mut [Real]) {
        match (&j.kind, &j.limit) {
            (_, JointLimit::Range { .. }) => {
                q[j.q_index] = j.limit.clamp_coordinate(q[j.q_index]);
            }
            (
                JointKind::Spherical,
                JointLimit::SwingTwist { .. } | JointLimit::RotationAngle { .. },
            ) => {
                let r = quat_at(q, j.q_index);
                let c = j.limit.clamp_rotation(&r);
                if c != r {
                    set_quat(q, j.q_index, &c);
                }
            }
            _ => {}
        }
    }
}

/// Where a ball or free joint's quaternion starts in `q`.
fn quat_index(j: &crate::model::Joint) -> Option<usize> {
    match j.kind {
        JointKind::Spherical => Some(j.q_index),
        JointKind::Free => Some(j.q_index + 3),
        _ => None,
    }
}

fn quat_norm(q: &[Real], qi: usize) -> Real {
    q[qi..qi + 4].iter().map(|x| x * x).sum::<Real>().sqrt()
}

/// Divides a ball or free joint's quaternion by its norm.
fn renormalize_joint(j: &crate::model::Joint, q: &mut [Real]) {
    if let Some(qi) = quat_index(j) {
        let norm = quat_norm(q, qi);
        for x in &mut q[qi..qi + 4] {
            *x /= norm;
        }
    }
}

/// Renormalisation helper for unit quaternions after many small steps.
trait Renorm {
    fn renormalize_fast_copy(self) -> Self;
}
impl Renorm for Quat {
    #[inline]
    fn renormalize_fast_copy(self) -> Self {
        Quat::new_normalize(self.into_inner())
    }
}

fn joint_values_of(j: &crate::model::Joint, q: &[Real]) -> Vec<Real> {
    let i = j.q_index;
    match j.kind {
        JointKind::Fixed => Vec::new(),
        JointKind::Revolute { .. } | JointKind::Prismatic { .. } => vec![q[i]],
        JointKind::Spherical => vec![q[i + 3], q[i], q[i + 1], q[i + 2]],
        JointKind::Free => vec![
            q[i],
            q[i + 1],
            q[i + 2],
            q[i + 6],
            q[i + 3],
            q[i + 4],
            q[i + 5],
        ],
    }
}

fn set_joint_values_of(
    j: &crate::model::Joint,
    q: &mut [Real],
    v: &[Real],
) -> Result<(), ConfigError> {
    let n = j.kind.nq();
    if v.len() != n {
        return Err(ConfigError::Arity {
            joint: j.name.clone(),
            expected: n,
            found: v.len(),
            layout: joint_value_layout(&j.kind),
        });
    }
    if let Some(index) = v.iter().position(|x| !x.is_finite()) {
        return Err(ConfigError::NotFiniteValue {
            joint: j.name.clone(),
            index,
        });
    }
    let unit = |w: &[Real]| -> Result<Quat, ConfigError> {
        let norm = w.iter().map(|x| x * x).sum::<Real>().sqrt();
        if (norm - 1.0).abs() > 1e-3 {
            return Err(ConfigError::NotUnit {
                joint: j.name.clone(),
                norm,
            });
        }
        Ok(Quat::new_normalize(na::Quaternion::new(
            w[0], w[1], w[2], w[3],
        )))
    };
    let i = j.q_index;
    match j.kind {
        JointKind::Fixed => {}
        JointKind::Revolute { .. } | JointKind::Prismatic { .. } => q[i] = v[0],
        JointKind::Spherical => {
            let r = unit(v)?;
            set_quat(q, i, &r);
        }
        JointKind::Free => {
            let r = unit(&v[3..7])?;
            q[i..i + 3].copy_from_slice(&v[..3]);
            set_quat(q, i + 3, &r);
        }
    }
    Ok(())
}
