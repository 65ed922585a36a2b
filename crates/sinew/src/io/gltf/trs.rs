//! Node rest transforms: TRS or a matrix, checked and split into translation, rotation and
//! scale.

use super::GltfError;
use crate::math::{Quat, Real, Vec3};
use nalgebra as na;
use std::path::Path;

/// A node's rest transform as translation, rotation and scale, checked.
pub(super) struct Trs {
    pub t: Vec3,
    pub r: Quat,
    pub s: Vec3,
}

pub(super) fn node_trs(file: &Path, node: &gltf::Node<'_>) -> Result<Trs, GltfError> {
    let place = node_place(node);
    let bad = |m: String| GltfError::invalid(file.to_path_buf(), &place, m);
    let v3 = |a: [f32; 3]| Vec3::new(a[0] as Real, a[1] as Real, a[2] as Real);
    let trs = match node.transform() {
        gltf::scene::Transform::Decomposed {
            translation,
            rotation,
            scale,
        } => {
            let all = translation.iter().chain(&rotation).chain(&scale);
            if all.clone().any(|v| !v.is_finite()) {
                return Err(bad(
                    "its translation, rotation or scale is not finite".into()
                ));
            }
            let q = na::Quaternion::new(
                rotation[3] as Real,
                rotation[0] as Real,
                rotation[1] as Real,
                rotation[2] as Real,
            );
            if q.norm() < 1e-6 {
                return Err(bad("its rotation quaternion has length zero".into()));
            }
            Trs {
                t: v3(translation),
                r: Quat::from_quaternion(q),
                s: v3(scale),
            }
        }
        gltf::scene::Transform::Matrix { matrix } => {
            if matrix.iter().flatten().any(|v| !v.is_finite()) {
                return Err(bad("its matrix has a value that is not finite".into()));
            }
            let m = na::Matrix4::from_fn(|r, c| matrix[c][r] as Real);
            decompose(&m).map_err(|e| bad(format!("its matrix {e}")))?
        }
    };
    Ok(trs)
}

/// Splits an affine matrix into translation, rotation and (positive) scale.
pub(super) fn decompose(m: &na::Matrix4<Real>) -> Result<Trs, String> {
    let last = m.row(3);
    if (last - na::RowVector4::new(0.0, 0.0, 0.0, 1.0)).abs().max() > 1e-6 {
        return Err("is not affine (its last row is not 0 0 0 1)".into());
    }
    let lin: na::Matrix3<Real> = m.fixed_view::<3, 3>(0, 0).into_owned();
    let s = Vec3::new(
        lin.column(0).norm(),
        lin.column(1).norm(),
        lin.column(2).norm(),
    );
    if !s.iter().all(|v| v.is_finite() && *v > 1e-12) {
        return Err("has a zero or unusable scale".into());
    }
    let rot = na::Matrix3::from_columns(&[
        lin.column(0) / s.x,
        lin.column(1) / s.y,
        lin.column(2) / s.z,
    ]);
    if (rot.transpose() * rot - na::Matrix3::identity())
        .abs()
        .max()
        > 1e-4
    {
        return Err("has shear (its axes are not perpendicular)".into());
    }
    if rot.determinant() < 0.0 {
        return Err("mirrors (negative determinant)".into());
    }
    let r = Quat::from_rotation_matrix(&na::Rotation3::from_matrix_unchecked(rot));
    let t = Vec3::new(m[(0, 3)], m[(1, 3)], m[(2, 3)]);
    Ok(Trs { t, r, s })
}

pub(super) fn node_place(node: &gltf::Node<'_>) -> String {
    match node.name() {
        Some(n) => format!("nodes[{}] '{n}'", node.index()),
        None => format!("nodes[{}]", node.index()),
    }
}

/// The uniform scale of `s`, or `None` when it is not uniform and positive.
pub(super) fn uniform(s: &Vec3) -> Option<Real> {
    let m = s.max();
    (s.min() > 0.0 && (m - s.min()) <= 1e-5 * m).then_some(s.x)
}
