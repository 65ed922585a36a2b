//! The solutions of one pose ([`Solutions`]), their limits and the seed they are moved toward.

use super::*;

/// One solution.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Solution {
    /// The chain's joint values (the first [`Solutions::dof`]); a revolute joint is moved by
    /// whole turns into its limits where it can be, else kept in `(-pi, pi]`.
    pub q: [Real; MAX_CLOSED_DOF],
    /// Every joint within its limits.
    pub within_limits: bool,
    /// A joint was left free (the pose lies on a continuum of solutions); it took the hint.
    pub singular: bool,
}

/// Every solution of one pose (no allocation).
#[derive(Clone, Debug)]
pub struct Solutions {
    pub(super) items: [Solution; MAX_SOLUTIONS],
    pub(super) len: usize,
    pub(super) dof: usize,
}

impl Default for Solutions {
    fn default() -> Self {
        Solutions {
            items: [Solution {
                q: [0.0; MAX_CLOSED_DOF],
                within_limits: false,
                singular: false,
            }; MAX_SOLUTIONS],
            len: 0,
            dof: 6,
        }
    }
}

impl Solutions {
    /// The solutions found.
    pub fn as_slice(&self) -> &[Solution] {
        &self.items[..self.len]
    }
    /// How many.
    pub fn len(&self) -> usize {
        self.len
    }
    /// True when the target is out of reach.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    /// Joints per solution.
    pub fn dof(&self) -> usize {
        self.dof
    }

    /// The solution nearest `seed` (sum of squared joint differences), within `limits` first
    /// (one `(lower, upper)` per joint); each joint moved by whole turns toward the seed as far
    /// as the limits allow. Writes it into `out` (length [`dof`](Self::dof)) and returns its
    /// index and whether it is within the limits, `None` when there is no solution. A `seed`,
    /// `limits` or `out` of other than [`dof`](Self::dof) values is refused
    /// ([`ClosedFormError::Coordinates`]), `out` left as it was.
    pub fn nearest(
        &self,
        seed: &[Real],
        limits: &[(Real, Real)],
        out: &mut [Real],
    ) -> Result<Option<(usize, bool)>, ClosedFormError> {
        for found in [seed.len(), limits.len(), out.len()] {
            ClosedFormError::check_coordinates(self.dof, found)?;
        }
        Ok(self.nearest_at(seed, limits, out))
    }

    /// [`Solutions::nearest`] for a seed, limits and output of at least [`dof`](Self::dof)
    /// values (the library's own loops).
    pub(crate) fn nearest_at(
        &self,
        seed: &[Real],
        limits: &[(Real, Real)],
        out: &mut [Real],
    ) -> Option<(usize, bool)> {
        let n = self.dof;
        let mut best: Option<(bool, Real, usize)> = None;
        let mut q = [0.0; MAX_CLOSED_DOF];
        for (i, s) in self.as_slice().iter().enumerate() {
            let mut d = 0.0;
            let mut inside = true;
            for k in 0..n {
                q[k] = toward(s.q[k], seed[k], limits[k]);
                inside &= q[k] >= limits[k].0 && q[k] <= limits[k].1;
                d += (q[k] - seed[k]).powi(2);
            }
            let better = match best {
                None => true,
                Some((was_inside, bd, _)) => {
                    (inside && !was_inside) || (inside == was_inside && d < bd)
                }
            };
            if better {
                best = Some((inside, d, i));
                out[..n].copy_from_slice(&q[..n]);
            }
        }
        best.map(|b| (b.2, b.0))
    }
}

/// `x` moved by whole turns as near `seed` as the limits `(lo, hi)` allow (when `x` has a turn
/// within them; else as near `seed` as it goes).
fn toward(x: Real, seed: Real, (lo, hi): (Real, Real)) -> Real {
    if !seed.is_finite() {
        return x;
    }
    let mut y = x + TAU * ((seed - x) / TAU).round();
    if y > hi && y - TAU >= lo {
        y -= TAU * ((y - hi) / TAU).ceil();
    } else if y < lo && y + TAU <= hi {
        y += TAU * ((lo - y) / TAU).ceil();
    }
    if y < lo || y > hi {
        // No turn of x is within the limits: keep the nearest to the seed.
        x + TAU * ((seed - x) / TAU).round()
    } else {
        y
    }
}

/// `x` moved by whole turns into `(lo, hi)` when a turn of it is there (the one nearest `x`
/// itself), else `x`.
pub(super) fn into_limits(x: Real, (lo, hi): (Real, Real)) -> (Real, bool) {
    if x >= lo && x <= hi {
        return (x, true);
    }
    let up = x + TAU * ((lo - x) / TAU).ceil();
    if up >= lo && up <= hi {
        return (up, true);
    }
    (x, false)
}

/// True when two configurations agree to [`DUPLICATE`] in every joint (modulo whole turns).
#[inline]
pub(super) fn same(a: &[Real], b: &[Real]) -> bool {
    a.iter().zip(b).all(|(x, y)| {
        // A difference between DUPLICATE and a turn less DUPLICATE is no whole turn away
        // from zero: decided without wrapping it (the usual case).
        let d = (x - y).abs();
        d <= DUPLICATE || (d >= TAU - DUPLICATE && wrap_angle(d).abs() <= DUPLICATE)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_is_agreement_to_duplicate_modulo_whole_turns() {
        let mut rng = crate::math::Rng::new(5);
        let plain = |a: &[Real], b: &[Real]| {
            a.iter()
                .zip(b)
                .all(|(x, y)| wrap_angle(x - y).abs() <= DUPLICATE)
        };
        for i in 0..20_000 {
            let a: [Real; 6] = std::array::from_fn(|_| rng.range(-PI, PI));
            // A copy moved by whole turns (as into the limits), off by a little or a lot in
            // one joint.
            let mut b: [Real; 6] = std::array::from_fn(|k| a[k] + TAU * ((k + i) % 3) as Real);
            let off = [0.0, 0.5 * DUPLICATE, 2.0 * DUPLICATE, 0.3][i % 4];
            b[i % 6] += if i % 8 < 4 { off } else { -off };
            assert_eq!(same(&a, &b), plain(&a, &b), "{a:?} {b:?}");
            assert_eq!(same(&a, &b), off <= DUPLICATE);
        }
    }
}
