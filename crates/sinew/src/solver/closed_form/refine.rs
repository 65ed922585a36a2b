//! The Newton refinement of a swivel-form solution ([`ClosedForm::with_swivel`]) that keeps its
//! swivel angle: a step of all seven joints on the six pose residuals and the swivel angle's
//! own residual, so that the step cannot slide along the self-motion (which turns the elbow
//! about the shoulder-wrist line, changing the angle and nothing else).

use super::ClosedForm;
use super::swivel::Swivel;
use crate::kinematics::serial::SerialState;
use crate::math::wrap_angle;
use crate::math::{Iso3, Real};
use nalgebra::{SMatrix, SVector};

/// What a refinement keeps.
#[derive(Clone, Copy, Debug)]
pub(super) enum Held {
    /// Nothing (a 6R chain).
    Nothing,
    /// The chain's joint `k`.
    Joint(usize),
    /// The swivel angle [rad].
    Swivel(Real),
}

impl Held {
    /// A held joint, or nothing.
    pub(super) fn joint(k: Option<usize>) -> Held {
        k.map_or(Held::Nothing, Held::Joint)
    }
}

/// The swivel residual [rad] below which a refined solution counts as on its angle (the
/// rounding of the angle's own computation is far below).
const ANGLE_SETTLED: Real = 1e-12;

/// The swivel residual [rad] a refined solution may keep and still be accepted.
pub(super) const ANGLE_KEPT: Real = 1e-10;

/// A step larger than this [rad] in any joint means the linear system was near singular (the
/// closed form's solutions are off by about the geometry's tolerance, so their corrections are
/// tiny): the step is then taken from the singular-value decomposition instead.
const LARGE_STEP: Real = 1e-3;

/// Refines `q`, a solution of `cf`'s recognised geometry at the swivel angle `psi`, onto the
/// chain's own forward kinematics: Gauss-Newton steps on `[pose residuals; psi - psi(q)]`
/// with the 7 x 7 matrix of the geometric Jacobian over the angle's gradient
/// ([`Swivel::angle_gradient`]). Where the angle has no gradient (a stretched elbow, the wrist
/// on axis 1's line), the step is the minimum-norm one of the pose residuals alone. False when
/// the solution does not settle within 1e-9 of the arm's size or keeps more than
/// [`ANGLE_KEPT`] of swivel error.
pub(super) fn refine_swivel(
    cf: &ClosedForm,
    sw: &Swivel,
    t: &Iso3,
    q: &mut [Real],
    psi: Real,
) -> bool {
    // The swivel form is made for seven joints only (`ClosedForm::with_swivel`).
    let Ok(q) = <&mut [Real; 7]>::try_from(q) else {
        return false;
    };
    let mut st = SerialState::default();
    let tr = *t.rotation.to_rotation_matrix().matrix();
    let size = cf.arm.size().max(1.0);
    let tol = 1e-13 * size;
    for _ in 0..4 {
        cf.chain.forward_at(q, &mut st);
        let ep = t.translation.vector - st.tip_position;
        let eo = crate::math::So3Log::of_matrix(&(tr * st.tip_rotation.transpose())).phi;
        let grad = sw.angle_gradient(q);
        let dpsi = grad.map(|(a, _)| wrap_angle(psi - a));
        if ep.norm() <= tol && eo.norm() <= tol && dpsi.is_none_or(|d| d.abs() <= ANGLE_SETTLED) {
            return true;
        }
        let mut a = SMatrix::<Real, 7, 7>::zeros();
        for k in 0..7 {
            let (lin, ang) = cf.chain.column_at(&st, k);
            a.fixed_view_mut::<3, 1>(0, k).copy_from(&lin);
            a.fixed_view_mut::<3, 1>(3, k).copy_from(&ang);
        }
        let mut b = SVector::<Real, 7>::from([ep.x, ep.y, ep.z, eo.x, eo.y, eo.z, 0.0]);
        let dq = match grad {
            Some((_, g)) => {
                for (k, gk) in g.iter().enumerate() {
                    a[(6, k)] = *gk;
                }
                b[6] = dpsi.unwrap_or(0.0);
                let lu = a.lu().solve(&b);
                match lu.filter(|d| d.iter().all(|x| x.abs() <= LARGE_STEP)) {
                    Some(d) => d,
                    None => {
                        let svd = a.svd(true, true);
                        let eps = 1e-9 * svd.singular_values.max();
                        match svd.solve(&b, eps) {
                            Ok(d) => d,
                            Err(_) => break,
                        }
                    }
                }
            }
            None => {
                // The pose rows only: the minimum-norm step J^T (J J^T)^-1 e.
                let j = a.fixed_view::<6, 7>(0, 0).into_owned();
                let e = b.fixed_view::<6, 1>(0, 0).into_owned();
                let jjt = j * j.transpose();
                let Some(y) = jjt.lu().solve(&e) else {
                    break;
                };
                let d = j.transpose() * y;
                SVector::<Real, 7>::from_iterator(d.iter().copied())
            }
        };
        if !dq.iter().all(|x| x.is_finite()) {
            break;
        }
        for k in 0..7 {
            q[k] += dq[k];
        }
    }
    cf.error(t, q) <= 1e-9 * size
        && sw
            .angle_gradient(q)
            .is_none_or(|(a, _)| wrap_angle(psi - a).abs() <= ANGLE_KEPT)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::urdf::{UrdfOptions, load_urdf};
    use crate::kinematics::serial::SerialChain;
    use crate::math::Rng;
    use crate::model::Chain;

    /// The angle's gradient equals central differences of the angle itself
    /// ([`Swivel::angle_of`]) on the data/urdf iiwa.
    #[test]
    fn the_swivel_gradient_is_the_derivative_of_the_angle() {
        let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../data/urdf/kuka_iiwa14.urdf");
        let model = load_urdf(&p, &UrdfOptions::default()).unwrap().model;
        let chain = Chain::by_name(&model, "lbr_iiwa_link_0", "lbr_iiwa_link_7").unwrap();
        let serial = SerialChain::new(&model, &chain).unwrap();
        let cf = ClosedForm::with_swivel(&serial).unwrap();
        let sw = cf.swivel.as_ref().unwrap();
        let mut rng = Rng::new(3);
        let h = 1e-6;
        for _ in 0..500 {
            let q: [Real; 7] = std::array::from_fn(|_| rng.range(-2.5, 2.5));
            // Away from the stretched elbow (joint 4 at 0), where the elbow's distance from the
            // shoulder-wrist line, and with it the angle's conditioning, goes to zero.
            if q[3].sin().abs() < 0.05 {
                continue;
            }
            let Some((psi, g)) = sw.angle_gradient(&q) else {
                panic!("{q:?}: no gradient away from the stretched elbow");
            };
            assert!(wrap_angle(psi - sw.angle_of(&q)).abs() <= 1e-13, "{q:?}");
            for k in 0..7 {
                let (mut a, mut b) = (q, q);
                a[k] += h;
                b[k] -= h;
                let d = wrap_angle(sw.angle_of(&a) - sw.angle_of(&b)) / (2.0 * h);
                // Central differences are off by about h^2 times the third derivative.
                assert!(
                    (d - g[k]).abs() <= 1e-6 * (1.0 + d.abs()),
                    "{q:?} joint {k}: {} vs {d}",
                    g[k]
                );
            }
        }
    }
}
