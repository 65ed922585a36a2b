//! Analytic seeds for the arm solver: where the chain is of a geometry the closed form solves
//! ([`crate::solver::closed_form`]), the solution nearest the seed within the limits is where
//! the Levenberg-Marquardt solve starts (it then converges at once, the closed form being exact
//! to rounding). A 7R chain is solved with a joint held at the seed's value.

use super::{ArmIk, ArmReport};
use crate::kinematics::serial::SerialChain;
use crate::math::{Iso3, Real};
use crate::solver::closed_form::{ClosedForm, MAX_CLOSED_DOF, Poe, Solutions};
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
            *l = chain.limits(k);
        }
        if let Some((p, l)) = &self.key
            && *p == poe
            && *l == limits
        {
            return;
        }
        self.ik = match chain.dof() {
            6 => ClosedForm::new(chain).ok(),
            7 => (0..7).find_map(|k| ClosedForm::with_free(chain, k).ok()),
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
    /// solution within the limits).
    pub fn nearest(&mut self, target: &Iso3, seed: &[Real], out: &mut [Real]) -> bool {
        let Some(ik) = &self.ik else { return false };
        let n = ik.dof();
        let limits = ik.limits();
        // A 7R chain holds its free joint at the seed's value (within the limits): one closed
        // form (a few microseconds); when it has no solution within the limits there, the
        // solve starts from the seed (trying more values costs more than the iterations saved).
        let v = match ik.free_joint() {
            None => 0.0,
            Some(k) => {
                let (lo, hi) = limits[k];
                if seed[k].is_finite() {
                    seed[k].clamp(lo, hi)
                } else {
                    0.0f64.clamp(lo, hi)
                }
            }
        };
        ik.solve_at(target, v, Some(seed), &mut self.sols);
        matches!(
            self.sols.nearest(seed, limits, &mut out[..n]),
            Some((_, true))
        )
    }
}

impl ArmIk {
    /// [`solve`](Self::solve), started from the closed-form solution nearest `seed` within the
    /// limits when the chain has a closed form and
    /// [`ArmOptions::analytic_seed`](super::ArmOptions::analytic_seed) is on (else from `seed`).
    /// The report's time includes the closed form's.
    pub fn solve_seeded(
        &mut self,
        base_from_target: &Iso3,
        seed: &[Real],
        out: &mut [Real],
    ) -> ArmReport {
        if !self.options.analytic_seed {
            return self.solve(base_from_target, seed, out);
        }
        let start = Instant::now();
        self.analytic.refresh(&self.chain);
        let n = self.dof();
        let mut start_q = [0.0; MAX_CLOSED_DOF];
        if n <= MAX_CLOSED_DOF && self.analytic.nearest(base_from_target, seed, &mut start_q) {
            let before = start.elapsed();
            let mut r = self.solve(base_from_target, &start_q[..n], out);
            r.time += before;
            return r;
        }
        let before = start.elapsed();
        let mut r = self.solve(base_from_target, seed, out);
        r.time += before;
        r
    }
}
