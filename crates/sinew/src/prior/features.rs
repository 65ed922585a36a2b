//! Pose features: the vector a pose prior scores, computed from a configuration, and its
//! Jacobian with respect to the tangent coordinates.
//!
//! One block per joint that rotates, in the order of the skeleton the prior was fitted on:
//!
//! | block | joint | values | feature |
//! |---|---|---|---|
//! | `root_tilt` | the root (no parent), free or spherical | 2 | `(a_x, a_z)` of the tilt rotation vector `a` [rad] |
//! | `ball` | spherical (or a free joint below the root) | 3 | `log(R_j)`, the rotation vector of the local rotation [rad] |
//! | `hinge` | revolute | 1 | the joint angle [rad] |
//!
//! Rotations are taken relative to the rest pose, which is the neutral configuration (identity
//! rotations), so the feature of a ball joint is just `log` of its quaternion (angle in
//! `[0, pi]`; the map is discontinuous at `pi`, which mocap joints do not reach). The root is
//! split as `R = H T`, `H` a rotation about the world up axis `+Y` (the heading) and `T` a
//! rotation about a horizontal axis (the tilt, the swing of the body's up axis from vertical):
//! `T` depends only on `g = R^T Y`, the world up direction seen in the root frame, so the feature
//! ignores where the character stands (translations are left out) and which way it faces.
//! Prismatic and fixed joints have no feature.
//!
//! Jacobians are exact with respect to the tangent step `v` (`q ⊕ v = q exp(v)`): a ball block is
//! the inverse right Jacobian of SO(3), `d log(R exp(v)) / dv = J_r^{-1}(log R)`; the tilt block
//! is `d a / d g * [g]_x` since `g(R exp(v)) = g + g x v + O(v^2)`.

use super::PriorError;
use crate::math::{Mat3, Quat, Real, Vec3, log_so3, so3_right_jacobian_inv};
use crate::model::config::{ConfigError, quat_at};
use crate::model::{JointId, JointKind, Model, ModelError};

/// Buffers of the wrong length for a feature map: a configuration of another length than the
/// model's bound to, a feature vector of another length than the layout's, too few Jacobian
/// blocks.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FeatureError {
    /// A configuration of the wrong length for the model the features were bound to.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A feature vector of the wrong length.
    #[error("the feature vector has {expected} values, {found} were given")]
    Features {
        /// The layout's [`dim`](BoundFeatures::dim).
        expected: usize,
        /// Values given.
        found: usize,
    },
    /// A Jacobian buffer of the wrong number of blocks.
    #[error("the features have {expected} blocks, {found} Jacobian blocks were given")]
    Blocks {
        /// The layout's [`num_blocks`](BoundFeatures::num_blocks).
        expected: usize,
        /// Blocks given.
        found: usize,
    },
}

impl FeatureError {
    /// [`FeatureError::Features`] unless `found == expected`.
    pub(crate) fn check_features(expected: usize, found: usize) -> Result<(), FeatureError> {
        if found == expected {
            Ok(())
        } else {
            Err(FeatureError::Features { expected, found })
        }
    }
}

/// What one block of the feature vector describes.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
pub enum FeatureKind {
    /// The root's tilt: 2 values [rad], heading and translation left out.
    RootTilt,
    /// A ball joint's local rotation vector: 3 values [rad].
    Ball,
    /// A revolute joint's angle: 1 value [rad].
    Hinge,
}

impl FeatureKind {
    /// Number of feature values of the block.
    pub fn dim(&self) -> usize {
        match self {
            FeatureKind::RootTilt => 2,
            FeatureKind::Ball => 3,
            FeatureKind::Hinge => 1,
        }
    }
    /// The name used in prior files: `root_tilt`, `ball`, `hinge`.
    pub fn as_str(&self) -> &'static str {
        match self {
            FeatureKind::RootTilt => "root_tilt",
            FeatureKind::Ball => "ball",
            FeatureKind::Hinge => "hinge",
        }
    }
    /// The kind of that name.
    pub fn from_name(s: &str) -> Option<FeatureKind> {
        Some(match s {
            "root_tilt" => FeatureKind::RootTilt,
            "ball" => FeatureKind::Ball,
            "hinge" => FeatureKind::Hinge,
            _ => return None,
        })
    }
}

/// One block of the feature layout: a joint (by name) and what is taken from it.
#[derive(Clone, Debug, PartialEq)]
pub struct FeatureSpec {
    /// Joint name.
    pub joint: String,
    /// Its parent's name in the skeleton the prior was fitted on (`None` for the root).
    pub parent: Option<String>,
    /// What the block holds.
    pub kind: FeatureKind,
}

/// The feature layout of a prior: which joints it covers, in order, bound by name.
#[derive(Clone, Debug, PartialEq)]
pub struct FeatureLayout {
    specs: Vec<FeatureSpec>,
    offsets: Vec<usize>,
    dim: usize,
}

impl FeatureLayout {
    /// A layout from blocks, in order.
    pub fn new(specs: Vec<FeatureSpec>) -> FeatureLayout {
        let mut offsets = Vec::with_capacity(specs.len());
        let mut dim = 0;
        for s in &specs {
            offsets.push(dim);
            dim += s.kind.dim();
        }
        FeatureLayout {
            specs,
            offsets,
            dim,
        }
    }

    /// The layout covering every joint of `model` that rotates (see the [module docs](self)):
    /// the root's tilt, ball joints, revolute joints, in the model's joint order.
    pub fn from_model(model: &Model) -> Result<FeatureLayout, PriorError> {
        let mut specs = Vec::new();
        for j in model.joints() {
            let kind = match (&j.kind, j.parent) {
                (JointKind::Free | JointKind::Spherical, None) => FeatureKind::RootTilt,
                (JointKind::Free | JointKind::Spherical, Some(_)) => FeatureKind::Ball,
                (JointKind::Revolute { .. }, _) => FeatureKind::Hinge,
                _ => continue,
            };
            specs.push(FeatureSpec {
                joint: j.name.clone(),
                parent: j.parent.map(|p| model.joint_at(p).name.clone()),
                kind,
            });
        }
        if specs.is_empty() {
            return Err(PriorError::Unsupported(format!(
                "model '{}' has no rotating joint to describe",
                model.name()
            )));
        }
        Ok(FeatureLayout::new(specs))
    }

    /// The blocks, in order.
    pub fn specs(&self) -> &[FeatureSpec] {
        &self.specs
    }
    /// Offset of block `i` in the feature vector; a block past the layout's is refused
    /// ([`ModelError::OutOfRange`]).
    pub fn offset(&self, i: usize) -> Result<usize, ModelError> {
        self.offsets.get(i).copied().ok_or(ModelError::OutOfRange {
            what: "feature block",
            index: i,
            count: self.offsets.len(),
        })
    }
    /// [`FeatureLayout::offset`] for a block of the layout.
    pub(crate) fn offset_at(&self, i: usize) -> usize {
        self.offsets[i]
    }
    /// Length of the feature vector.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Binds the layout to `model` by joint name. Every block's joint must exist with a matching
    /// kind and the same parent; otherwise [`PriorError::Skeleton`] lists every mismatch.
    pub fn bind(&self, model: &Model, prior_skeleton: &str) -> Result<BoundFeatures, PriorError> {
        let mut problems = Vec::new();
        let mut missing = Vec::new();
        let mut blocks = Vec::with_capacity(self.specs.len());
        for (i, s) in self.specs.iter().enumerate() {
            let Ok(id) = model.joint_id(&s.joint) else {
                missing.push(s.joint.clone());
                continue;
            };
            let j = model.joint_at(id);
            let parent = j.parent.map(|p| model.joint_at(p).name.clone());
            if parent != s.parent {
                problems.push(format!(
                    "joint '{}' has parent {} in the prior but {} in the model",
                    s.joint,
                    quoted(&s.parent),
                    quoted(&parent)
                ));
            }
            let (q, v) = match (s.kind, &j.kind, j.parent.is_none()) {
                (FeatureKind::RootTilt, JointKind::Free, true) => (j.q_index + 3, j.v_index + 3),
                (FeatureKind::RootTilt, JointKind::Spherical, true) => (j.q_index, j.v_index),
                (FeatureKind::Ball, JointKind::Spherical, false) => (j.q_index, j.v_index),
                (FeatureKind::Ball, JointKind::Free, false) => (j.q_index + 3, j.v_index + 3),
                (FeatureKind::Hinge, JointKind::Revolute { .. }, _) => (j.q_index, j.v_index),
                _ => {
                    problems.push(format!(
                        "joint '{}' is a {} block in the prior but a {} {} joint in the model",
                        s.joint,
                        s.kind.as_str(),
                        if j.parent.is_none() {
                            "root"
                        } else {
                            "non-root"
                        },
                        j.kind.name()
                    ));
                    continue;
                }
            };
            blocks.push(Block {
                joint: id,
                kind: s.kind,
                q,
                v,
                offset: self.offsets[i],
            });
        }
        if !missing.is_empty() {
            let n = missing.len();
            let shown: Vec<String> = missing.iter().take(8).map(|m| format!("'{m}'")).collect();
            problems.insert(
                0,
                format!(
                    "{n} of its {} joints are missing from the model: {}{}",
                    self.specs.len(),
                    shown.join(", "),
                    if n > 8 {
                        format!(" and {} more", n - 8)
                    } else {
                        String::new()
                    }
                ),
            );
        }
        if !problems.is_empty() {
            return Err(PriorError::Skeleton {
                prior: prior_skeleton.to_string(),
                model: model.name().to_string(),
                problems,
            });
        }
        let root = blocks.iter().position(|b| b.kind == FeatureKind::RootTilt);
        let names = blocks
            .iter()
            .map(|b| model.joint_at(b.joint).name.clone())
            .collect();
        Ok(BoundFeatures {
            blocks,
            names,
            dim: self.dim,
            nq: model.nq(),
            root,
        })
    }
}

fn quoted(s: &Option<String>) -> String {
    match s {
        Some(s) => format!("'{s}'"),
        None => "none (a root)".into(),
    }
}

/// One block bound to a model's joint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Block {
    /// The joint.
    pub joint: JointId,
    /// What the block holds.
    pub kind: FeatureKind,
    /// Index in `q` of the rotation (quaternion `x, y, z, w`, or the angle).
    pub q: usize,
    /// Tangent index of the rotational part.
    pub v: usize,
    /// Offset in the feature vector.
    pub offset: usize,
}

/// A feature layout bound to one model: computes features and their Jacobian blocks without
/// allocating.
#[derive(Clone, Debug, PartialEq)]
pub struct BoundFeatures {
    pub(crate) blocks: Vec<Block>,
    /// The blocks' joint names in the model bound to.
    names: Vec<String>,
    dim: usize,
    /// The configuration length of the model bound to.
    nq: usize,
    root: Option<usize>,
}

impl BoundFeatures {
    /// Length of the feature vector.
    pub fn dim(&self) -> usize {
        self.dim
    }
    /// Number of blocks.
    pub fn num_blocks(&self) -> usize {
        self.blocks.len()
    }
    /// The joint of block `i`; a block past the features' is refused
    /// ([`ModelError::OutOfRange`]).
    pub fn joint(&self, i: usize) -> Result<JointId, ModelError> {
        self.blocks
            .get(i)
            .map(|b| b.joint)
            .ok_or(ModelError::OutOfRange {
                what: "feature block",
                index: i,
                count: self.blocks.len(),
            })
    }
    /// The joints the features cover, in block order.
    pub fn joints(&self) -> impl Iterator<Item = JointId> + '_ {
        self.blocks.iter().map(|b| b.joint)
    }
    /// Index of the root-tilt block, if the layout has one.
    pub fn root_block(&self) -> Option<usize> {
        self.root
    }

    /// Whether these features were bound to a model of `model`'s layout: every block's joint
    /// exists there, with the same name and the same configuration and tangent indices.
    pub fn fits(&self, model: &Model) -> bool {
        self.blocks.iter().zip(&self.names).all(|(b, name)| {
            if b.joint.0 >= model.joints().len() {
                return false;
            }
            let j = model.joint_at(b.joint);
            // A free joint's rotation follows its translation.
            let off = if matches!(j.kind, JointKind::Free) {
                3
            } else {
                0
            };
            j.name == *name && j.q_index + off == b.q && j.v_index + off == b.v
        })
    }

    /// Checks a configuration's length against the model's bound to.
    pub(crate) fn check_q(&self, q: &[Real]) -> Result<(), FeatureError> {
        Ok(ConfigError::check_length(self.nq, q.len())?)
    }

    /// Writes the features of configuration `q` into `out` (length [`dim`](Self::dim)). A `q`
    /// of another length than the bound model's ([`FeatureError::Config`]) or an `out` of
    /// another length than [`dim`](Self::dim) ([`FeatureError::Features`]) is refused, `out`
    /// left as it was.
    pub fn features(&self, q: &[Real], out: &mut [Real]) -> Result<(), FeatureError> {
        self.check_q(q)?;
        FeatureError::check_features(self.dim, out.len())?;
        self.features_at(q, out);
        Ok(())
    }

    /// [`BoundFeatures::features`] for a configuration of the bound model and an `out` of
    /// [`dim`](Self::dim) values (the prior task's own evaluations).
    pub(crate) fn features_at(&self, q: &[Real], out: &mut [Real]) {
        for b in &self.blocks {
            let o = b.offset;
            match b.kind {
                FeatureKind::Hinge => out[o] = q[b.q],
                FeatureKind::Ball => {
                    let w = log_so3(&quat_at(q, b.q));
                    out[o..o + 3].copy_from_slice(w.as_slice());
                }
                FeatureKind::RootTilt => {
                    let (a, _) = tilt(&quat_at(q, b.q));
                    out[o] = a[0];
                    out[o + 1] = a[1];
                }
            }
        }
    }

    /// Sets the rotations of `q` to those with features `x`: ball joints to `exp(x)`, hinges to
    /// the angle, the root to its tilt `exp((a_x, 0, a_z))` (heading 0). Inverse of
    /// [`features`](Self::features) up to the root's heading. An `x` of another length than
    /// [`dim`](Self::dim) ([`FeatureError::Features`]) or a `q` of another length than the bound
    /// model's ([`FeatureError::Config`]) is refused, `q` left as it was.
    pub fn set_features(&self, x: &[Real], q: &mut [Real]) -> Result<(), FeatureError> {
        FeatureError::check_features(self.dim, x.len())?;
        self.check_q(q)?;
        self.set_features_at(x, q);
        Ok(())
    }

    /// [`BoundFeatures::set_features`] for buffers of the right lengths.
    pub(crate) fn set_features_at(&self, x: &[Real], q: &mut [Real]) {
        for b in &self.blocks {
            let o = b.offset;
            match b.kind {
                FeatureKind::Hinge => q[b.q] = x[o],
                FeatureKind::Ball => {
                    let r = crate::math::exp_so3(&Vec3::new(x[o], x[o + 1], x[o + 2]));
                    crate::model::config::set_quat(q, b.q, &r);
                }
                FeatureKind::RootTilt => {
                    let r = crate::math::exp_so3(&Vec3::new(x[o], 0.0, x[o + 1]));
                    crate::model::config::set_quat(q, b.q, &r);
                }
            }
        }
    }

    /// Writes the features into `out` and, per block, the Jacobian of the block's values with
    /// respect to the joint's rotational tangent coordinates into `jac[block]` (a ball: 3x3; the
    /// root tilt: the first 2 rows; a hinge: entry (0, 0)). Refuses what
    /// [`features`](Self::features) refuses, and a `jac` of another length than
    /// [`num_blocks`](Self::num_blocks) ([`FeatureError::Blocks`]); nothing is written then.
    pub fn features_and_jacobian(
        &self,
        q: &[Real],
        out: &mut [Real],
        jac: &mut [Mat3],
    ) -> Result<(), FeatureError> {
        self.check_q(q)?;
        FeatureError::check_features(self.dim, out.len())?;
        if jac.len() != self.blocks.len() {
            return Err(FeatureError::Blocks {
                expected: self.blocks.len(),
                found: jac.len(),
            });
        }
        self.features_and_jacobian_at(q, out, jac);
        Ok(())
    }

    /// [`BoundFeatures::features_and_jacobian`] for buffers of the right lengths (the prior
    /// task's own evaluations).
    pub(crate) fn features_and_jacobian_at(&self, q: &[Real], out: &mut [Real], jac: &mut [Mat3]) {
        for (i, b) in self.blocks.iter().enumerate() {
            let o = b.offset;
            match b.kind {
                FeatureKind::Hinge => {
                    out[o] = q[b.q];
                    jac[i] = Mat3::zeros();
                    jac[i][(0, 0)] = 1.0;
                }
                FeatureKind::Ball => {
                    let w = log_so3(&quat_at(q, b.q));
                    out[o..o + 3].copy_from_slice(w.as_slice());
                    jac[i] = so3_right_jacobian_inv(&w);
                }
                FeatureKind::RootTilt => {
                    let (a, d) = tilt(&quat_at(q, b.q));
                    out[o] = a[0];
                    out[o + 1] = a[1];
                    jac[i] = d;
                }
            }
        }
    }
}

/// The root tilt `(a_x, a_z)` [rad] of the rotation `r` (heading about +Y removed) and its
/// Jacobian with respect to the right tangent step (rows 0-1 of the returned matrix).
pub fn tilt(r: &Quat) -> ([Real; 2], Mat3) {
    // g: the world up axis in the root frame. The tilt T is the rotation about a horizontal axis
    // with R = H T, T^-1 taking Y to g: a = -angle(Y, g) * unit(Y x g), Y x g = (g_z, 0, -g_x).
    let g = r.inverse_transform_vector(&Vec3::y());
    let (gx, gy, gz) = (g.x, g.y, g.z);
    let s2 = gx * gx + gz * gz;
    let s = s2.sqrt();
    // k = theta / s with theta = atan2(s, g_y); m = (dk/ds) / s; ky = dk/dg_y.
    let (k, m) = if s < 1e-5 && gy > 0.0 {
        let gy3 = gy * gy * gy;
        (1.0 / gy - s2 / (3.0 * gy3), -2.0 / (3.0 * gy3))
    } else {
        let s = s.max(1e-300);
        let theta = s.atan2(gy);
        let r2 = s2 + gy * gy;
        ((theta / s), (gy * s / r2 - theta) / (s * s * s))
    };
    let ky = -1.0 / (s2 + gy * gy);
    let a = [-k * gz, k * gx];
    // d a / d g (2 x 3), grad k = (m g_x, k_y, m g_z).
    let dk = Vec3::new(m * gx, ky, m * gz);
    let row0 = -(dk * gz + Vec3::z() * k);
    let row1 = dk * gx + Vec3::x() * k;
    // d g / d v = [g]_x.
    let gx_m = g.cross_matrix();
    let r0 = row0.transpose() * gx_m;
    let r1 = row1.transpose() * gx_m;
    let mut d = Mat3::zeros();
    d.row_mut(0).copy_from(&r0);
    d.row_mut(1).copy_from(&r1);
    (a, d)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::{Rng, exp_so3};

    #[test]
    fn tilt_ignores_heading_and_matches_simple_cases() {
        let a = 0.3;
        let (t, _) = tilt(&exp_so3(&Vec3::new(a, 0.0, 0.0)));
        assert!((t[0] - a).abs() < 1e-12 && t[1].abs() < 1e-12);
        let (t, _) = tilt(&exp_so3(&Vec3::new(0.0, 0.0, -a)));
        assert!(t[0].abs() < 1e-12 && (t[1] + a).abs() < 1e-12);
        let mut rng = Rng::new(3);
        for _ in 0..100 {
            let r = exp_so3(&(Vec3::new(rng.normal(), rng.normal(), rng.normal()) * 0.5));
            let h = exp_so3(&Vec3::new(0.0, rng.range(-3.0, 3.0), 0.0));
            let (t0, _) = tilt(&r);
            let (t1, _) = tilt(&(h * r));
            assert!((t0[0] - t1[0]).abs() < 1e-10 && (t0[1] - t1[1]).abs() < 1e-10);
        }
    }

    #[test]
    fn tilt_jacobian_matches_finite_differences() {
        let mut rng = Rng::new(5);
        let h = 1e-6;
        for i in 0..200 {
            // Include near-upright rotations, where the series branch is used.
            let scale = if i % 4 == 0 { 1e-7 } else { 0.8 };
            let w = Vec3::new(rng.normal(), rng.normal(), rng.normal()) * scale;
            let r = exp_so3(&w);
            let (_, d) = tilt(&r);
            for k in 0..3 {
                let mut e = Vec3::zeros();
                e[k] = h;
                let (p, _) = tilt(&(r * exp_so3(&e)));
                let (m, _) = tilt(&(r * exp_so3(&-e)));
                for row in 0..2 {
                    let fd = (p[row] - m[row]) / (2.0 * h);
                    assert!(
                        (fd - d[(row, k)]).abs() < 1e-6,
                        "{i} {row} {k}: {fd} vs {}",
                        d[(row, k)]
                    );
                }
            }
        }
    }
}
