//! Per-tangent-coordinate views of the joints, for the solvers' steps: which joint owns a
//! coordinate, its range and the step bounds that keep it within.

use super::{JointKind, JointLimit, Model};
use crate::math::Real;

impl Model {
    /// Clamps only the joints owning the given tangent indices to their limits.
    pub(crate) fn clamp_to_limits_dofs(&self, q: &mut [Real], dofs: &[usize]) {
        let mut last = usize::MAX;
        for &v in dofs {
            let j = self.joint_of_dof(v);
            if j != last {
                self.clamp_joint(&self.joints()[j], q);
                last = j;
            }
        }
    }
    /// The joint owning tangent index `v`.
    pub(crate) fn joint_of_dof(&self, v: usize) -> usize {
        // Joints are in v order: binary search on v_index.
        let js = self.joints();
        let mut lo = 0;
        let mut hi = js.len();
        while hi - lo > 1 {
            let mid = (lo + hi) / 2;
            if js[mid].v_index <= v {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        // Skip fixed joints sharing the same v_index.
        while lo + 1 < js.len() && js[lo + 1].v_index <= v {
            lo += 1;
        }
        while js[lo].kind.nv() == 0 || v >= js[lo].v_index + js[lo].kind.nv() {
            lo -= 1;
        }
        lo
    }
    /// Step bounds that keep the one-DOF joint of tangent index `v` within its range.
    pub(crate) fn step_bounds(&self, q: &[Real], v: usize) -> (Real, Real) {
        match self.range_of_dof(q, v) {
            Some((lo, hi, x)) => (lo - x, hi - x),
            None => (Real::NEG_INFINITY, Real::INFINITY),
        }
    }
    /// (lower, upper, value) of a limited one-DOF joint's coordinate.
    pub(crate) fn range_of_dof(&self, q: &[Real], v: usize) -> Option<(Real, Real, Real)> {
        let j = &self.joints()[self.joint_of_dof(v)];
        match (&j.kind, &j.limit) {
            (
                JointKind::Revolute { .. } | JointKind::Prismatic { .. },
                JointLimit::Range { lower, upper },
            ) => Some((*lower, *upper, q[j.q_index])),
            _ => None,
        }
    }
}
