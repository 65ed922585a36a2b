//! Mirror augmentation: each training pose also enters reflected across the sagittal plane
//! (`x -> -x`), with left and right joints swapped, which doubles the data and makes the prior
//! symmetric.
//!
//! Joint pairs are found from their names by the humanoid name rules
//! ([`mirror_name`](crate::humanoid::names::mirror_name)); joints without a partner (spine,
//! head) are their own mirror.
//!
//! The reflection `M = diag(-1, 1, 1)` maps a local rotation `R` to `M R M`, whose rotation
//! vector is `(w_x, -w_y, -w_z)` (all joint frames are aligned with the world at rest, as in BVH);
//! the root tilt `(a_x, a_z)` becomes `(a_x, -a_z)`. This is only right when the skeleton is
//! symmetric about `x = 0` at rest: every joint's rest offset must mirror its partner's to within
//! 25% of the bone length (so an `x`-lateral skeleton is accepted with small asymmetries, such
//! as the CMU skeletons have, while a skeleton whose lateral axis is `z` is refused), and the
//! partners' parents must be partners too. Revolute joints are not mirrored (refused).

use super::PriorError;
use super::features::{FeatureError, FeatureKind, FeatureLayout};
use crate::math::Real;
use crate::model::Model;

pub use crate::humanoid::names::mirror_name;

/// How to mirror a feature vector: `out[dst[i]] = sign[i] * x[i]`.
#[derive(Clone, Debug, PartialEq)]
pub struct MirrorMap {
    dst: Vec<usize>,
    sign: Vec<Real>,
    /// `(joint, partner)` name pairs found (each pair once, left name first as found).
    pub pairs: Vec<(String, String)>,
}

impl MirrorMap {
    /// The mirror map of `layout` on `model` (the skeleton the data comes from), checking that the
    /// skeleton is symmetric about `x = 0` (see the [module docs](self)).
    pub fn new(layout: &FeatureLayout, model: &Model) -> Result<MirrorMap, PriorError> {
        let names: Vec<&str> = model.joints().iter().map(|j| j.name.as_str()).collect();
        let exists = |n: &str| names.contains(&n);
        let partner_of = |n: &str| mirror_name(n, exists).unwrap_or_else(|| n.to_string());
        // Symmetry of the whole skeleton (also joints without features).
        for j in model.joints() {
            let p = partner_of(&j.name);
            let back = partner_of(&p);
            if back != j.name {
                return Err(PriorError::Mirror(format!(
                    "joint '{}' pairs with '{p}', but '{p}' pairs with '{back}'",
                    j.name
                )));
            }
            let pj = model.joint_at(
                model
                    .joint_id(&p)
                    .map_err(|e| PriorError::Mirror(e.to_string()))?,
            );
            let parent = j.parent.map(|x| partner_of(&model.joint_at(x).name));
            let pparent = pj.parent.map(|x| model.joint_at(x).name.clone());
            if parent != pparent {
                return Err(PriorError::Mirror(format!(
                    "joints '{}' and '{p}' are partners but their parents are not",
                    j.name
                )));
            }
            let o = j.parent_from_joint.translation.vector;
            let po = pj.parent_from_joint.translation.vector;
            let mirrored = crate::math::Vec3::new(-o.x, o.y, o.z);
            let tol = 0.25 * o.norm().max(po.norm()) + 1e-9;
            if (mirrored - po).norm() > tol {
                return Err(PriorError::Mirror(format!(
                    "the skeleton is not symmetric about x = 0: joint '{}' has rest offset ({:.4}, {:.4}, {:.4}), its mirror '{p}' ({:.4}, {:.4}, {:.4})",
                    j.name, o.x, o.y, o.z, po.x, po.y, po.z
                )));
            }
        }
        let specs = layout.specs();
        let mut dst = vec![0; layout.dim()];
        let mut sign = vec![1.0; layout.dim()];
        let mut pairs = Vec::new();
        for (i, s) in specs.iter().enumerate() {
            let p = partner_of(&s.joint);
            let Some(pi) = specs.iter().position(|t| t.joint == p) else {
                return Err(PriorError::Mirror(format!(
                    "joint '{}' has a feature but its mirror '{p}' has none",
                    s.joint
                )));
            };
            if specs[pi].kind != s.kind {
                return Err(PriorError::Mirror(format!(
                    "joints '{}' and '{p}' have different feature kinds",
                    s.joint
                )));
            }
            if p != s.joint && i < pi {
                pairs.push((s.joint.clone(), p.clone()));
            }
            let (o, po) = (layout.offset_at(i), layout.offset_at(pi));
            let signs: &[Real] = match s.kind {
                FeatureKind::Ball => &[1.0, -1.0, -1.0],
                FeatureKind::RootTilt => &[1.0, -1.0],
                FeatureKind::Hinge => {
                    return Err(PriorError::Mirror(format!(
                        "joint '{}' is revolute; mirroring supports ball joints and the root only",
                        s.joint
                    )));
                }
            };
            for (k, sg) in signs.iter().enumerate() {
                dst[o + k] = po + k;
                sign[o + k] = *sg;
            }
        }
        Ok(MirrorMap { dst, sign, pairs })
    }

    /// Writes the mirrored feature vector of `x` into `out`. An `x` or `out` of another length
    /// than the layout's is refused ([`FeatureError::Features`]), `out` left as it was.
    pub fn apply(&self, x: &[Real], out: &mut [Real]) -> Result<(), FeatureError> {
        FeatureError::check_features(self.dst.len(), x.len())?;
        FeatureError::check_features(self.dst.len(), out.len())?;
        self.apply_at(x, out);
        Ok(())
    }

    /// [`MirrorMap::apply`] for vectors of the layout's length.
    pub(crate) fn apply_at(&self, x: &[Real], out: &mut [Real]) {
        for i in 0..x.len() {
            out[self.dst[i]] = self.sign[i] * x[i];
        }
    }
}
