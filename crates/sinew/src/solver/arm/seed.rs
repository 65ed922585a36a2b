//! Analytic seeds for the arm solver: where the chain is of a geometry the closed form solves
//! ([`crate::solver::closed_form`]), the solution nearest the seed within the limits is where
//! the Levenberg-Marquardt solve starts (it then converges at once, the closed form being exact
//! to rounding). A 7R chain is solved by its elbow's swivel angle where its shoulder and wrist
//! are spherical (the iiwa), else with a joint held (one whose closed form is exact to rounding
//! first): at the seed's own value, then, when that leaves no solution within the limits, at
//! values stepping away from it on both sides until one does.

use super::{ArmIk, ArmReport};
use crate::kinematics::KinematicsError;
use crate::kinematics::serial::SerialChain;
use crate::math::{Iso3, Real};
use crate::solver::closed_form::{ClosedForm, ClosedFormError, MAX_CLOSED_DOF, Poe, Solutions};
use std::f64::consts::PI;
use std::time::Instant;

/// The closed-form solver of the arm's chain, when there is one, kept between solves.
#[derive(Clone, Debug, Default)]
pub struct AnalyticSeed {
    /// The geometry and limits it was made for.
    key: Option<(Poe, [(Real, Real); MAX_CLOSED_DOF])>,
    ik: Option<ClosedForm>,
    sols: Solutions,
}

impl AnalyticSeed {
    /// Makes the closed form for `chain` again when its geometry or limits changed (no
    /// allocation when they did not).
    pub fn refresh(&mut self, chain: &SerialChain) {
        let Ok(poe) = Poe::of_chain(chain) else {
            self.key = None;
            self.ik = None;
            return;
        };
        let mut limits = [(0.0, 0.0); MAX_CLOSED_DOF];
        for (k, l) in limits.iter_mut().enumerate().take(chain.dof()) {
            *l = chain.limits_at(k);
        }
        if let Some((p, l)) = &self.key
            && *p == poe
            && *l == limits
        {
            return;
        }
        self.ik = match chain.dof() {
            6 => ClosedForm::new(chain).ok(),
            7 => ClosedForm::with_swivel(chain).ok().or_else(|| {
                // The first joint whose holding leaves an exact form, else the first that
                // leaves any.
                let mut first = None;
                for k in 0..7 {
                    if let Ok(f) = ClosedForm::with_free(chain, k) {
                        if !f.refines() {
                            return Some(f);
                        }
                        first.get_or_insert(f);
                    }
                }
                first
            }),
            _ => None,
        };
        self.key = Some((poe, limits));
    }

    /// True when the chain has a closed form.
    pub fn available(&self) -> bool {
        self.ik.is_some()
    }

    /// The closed-form solution within the limits nearest `seed` for `target` (in the base
    /// frame), into `out`; false when there is none (no closed form, out of reach, or no
    /// solution within the limits at any value of a 7R chain's parameter tried). With a closed
    /// form, a `seed` or `out` of other than one value per joint of the chain is refused
    /// ([`ClosedFormError::Coordinates`]), `out` left as it was.
    pub fn nearest(
        &mut self,
        target: &Iso3,
        seed: &[Real],
        out: &mut [Real],
    ) -> Result<bool, ClosedFormError> {
        if let Some(ik) = &self.ik {
            ClosedFormError::check_coordinates(ik.dof(), seed.len())?;
            ClosedFormError::check_coordinates(ik.dof(), out.len())?;
        }
        Ok(self.nearest_at(target, seed, out))
    }

    /// [`AnalyticSeed::nearest`] for a `seed` and `out` of at least the chain's joints.
    pub(crate) fn nearest_at(&mut self, target: &Iso3, seed: &[Real], out: &mut [Real]) -> bool {
        let Some(ik) = &self.ik else { return false };
        let n = ik.dof();
        let limits = ik.limits();
        // The parameter of a 7R chain: the seed's own swivel angle, or the held joint at the
        // seed's value (within its limits); a 6R chain has none.
        let (v0, lo, hi, wraps) = if ik.is_swivel() {
            (ik.swivel_of(seed).unwrap_or(0.0), -PI, PI, true)
        } else if let Some(k) = ik.free_joint() {
            let (lo, hi) = limits[k];
            let (lo, hi) = if lo.is_finite() && hi.is_finite() {
                (lo, hi)
            } else {
                (-PI, PI)
            };
            let v = if seed[k].is_finite() { seed[k] } else { 0.0 };
            (v.clamp(lo, hi), lo, hi, false)
        } else {
            ik.solve_trusted(target, 0.0, Some(seed), &mut self.sols);
            return matches!(
                self.sols.nearest_at(seed, limits, &mut out[..n]),
                Some((_, true))
            );
        };
        // The seed's value first, then values stepping away from it on both sides (a target
        // near the limits may have solutions within them only for some values of the
        // parameter): at most `2 * SWEEP_STEPS` more closed forms, only when the seed's value
        // has none within the limits.
        let step = (hi - lo) / SWEEP_STEPS as Real;
        for i in 0..=SWEEP_STEPS {
            for side in [1.0, -1.0] {
                if i == 0 && side < 0.0 {
                    continue;
                }
                let mut v = v0 + side * i as Real * step;
                if wraps {
                    v = crate::math::wrap_angle(v);
                } else if v < lo || v > hi {
                    continue;
                }
                ik.solve_trusted(target, v, Some(seed), &mut self.sols);
                if let Some((_, true)) = self.sols.nearest_at(seed, limits, &mut out[..n]) {
                    return true;
                }
            }
        }
        false
    }
}

/// The steps of a 7R chain's parameter tried on each side of the seed's value, over its whole
/// range (a swivel angle's turn, or the held joint's limits).
const SWEEP_STEPS: usize = 12;

impl ArmIk {
    /// [`solve`](Self::solve), started from the closed-form solution nearest `seed` within the
    /// limits when the chain has a closed form and
    /// [`ArmOptions::analytic_seed`](super::ArmOptions::analytic_seed) is on (else from `seed`).
    /// The report's time includes the closed form's. Refuses what [`solve`](Self::solve)
    /// refuses.
    pub fn solve_seeded(
        &mut self,
        base_from_target: &Iso3,
        seed: &[Real],
        out: &mut [Real],
    ) -> Result<ArmReport, KinematicsError> {
        self.check_x(seed)?;
        self.check_x(out)?;
        Ok(self.solve_seeded_at(base_from_target, seed, out))
    }

    /// [`ArmIk::solve_seeded`] for a `seed` and `out` of `dof` values.
    pub(crate) fn solve_seeded_at(
        &mut self,
        base_from_target: &Iso3,
        seed: &[Real],
        out: &mut [Real],
    ) -> ArmReport {
        if !self.options.analytic_seed {
            return self.solve_at(base_from_target, seed, out);
        }
        let start = Instant::now();
        self.analytic.refresh(&self.chain);
        let n = self.dof();
        let mut start_q = [0.0; MAX_CLOSED_DOF];
        if n <= MAX_CLOSED_DOF
            && self
                .analytic
                .nearest_at(base_from_target, seed, &mut start_q)
        {
            let before = start.elapsed();
            let mut r = self.solve_at(base_from_target, &start_q[..n], out);
            r.time += before;
            return r;
        }
        let before = start.elapsed();
        let mut r = self.solve_at(base_from_target, seed, out);
        r.time += before;
        r
    }
}
