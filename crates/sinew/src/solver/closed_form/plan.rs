//! The choice of a closed form for a 6R arm ([`Plan6`]: which family, on the chain or the
//! reversed chain) and the raw solutions the families write ([`Raw`]).

use super::*;

/// The raw solutions of a plan: six angles each and a singular flag.
#[derive(Clone, Debug)]
pub struct Raw {
    pub(super) q: [[Real; 6]; MAX_SOLUTIONS],
    pub(super) singular: [bool; MAX_SOLUTIONS],
    pub(super) n: usize,
}

impl Default for Raw {
    fn default() -> Self {
        Raw {
            q: [[0.0; 6]; MAX_SOLUTIONS],
            singular: [false; MAX_SOLUTIONS],
            n: 0,
        }
    }
}

impl Raw {
    #[inline]
    pub(super) fn push(&mut self, q: [Real; 6], singular: bool) {
        if self.n < MAX_SOLUTIONS && q.iter().all(|x| x.is_finite()) {
            self.q[self.n] = q;
            self.singular[self.n] = singular;
            self.n += 1;
        }
    }
}

/// How a 6R arm is solved.
#[expect(
    clippy::large_enum_variant,
    reason = "a 7R arm's plan is recognised again for each value of its held joint: boxed, \
              every such solve would allocate; a solver holds one plan"
)]
#[derive(Clone, Debug)]
pub(super) enum Plan {
    ThreeParallel(ThreeParallel),
    Spherical(SphericalWrist),
}

/// A recognised 6R geometry, possibly of the reversed chain.
#[derive(Clone, Debug)]
pub(super) struct Plan6 {
    pub(super) plan: Plan,
    pub(super) reversed: bool,
}

impl Plan6 {
    pub(super) fn recognise(arm: &Poe) -> Result<Plan6, ClosedFormError> {
        let tol = LENGTH_TOL * arm.size().max(1e-3);
        let try_one = |a: &Poe| -> Option<Plan> {
            if let Some(p) = ThreeParallel::recognise(a, tol, ANGLE_TOL) {
                return Some(Plan::ThreeParallel(p));
            }
            SphericalWrist::recognise(a, tol, ANGLE_TOL).map(Plan::Spherical)
        };
        if let Some(plan) = try_one(arm) {
            return Ok(Plan6 {
                plan,
                reversed: false,
            });
        }
        let rev = arm.reversed_at();
        if let Some(plan) = try_one(&rev) {
            return Ok(Plan6 {
                plan,
                reversed: true,
            });
        }
        let why = if spherical::has_spherical_wrist(arm, tol)
            || spherical::has_spherical_wrist(&rev, tol)
        {
            "three axes meet at one end, but the other three are not of a solved form"
        } else {
            "no three axes meet at either end and axes 2-4 (or 3-5) are not parallel"
        };
        Err(ClosedFormError::Geometry(why.to_string()))
    }

    /// The geometry in the chain's own joint numbers (a reversed plan's axes 1, 2, 3 are the
    /// chain's 6, 5, 4).
    pub(super) fn method(&self) -> &'static str {
        use spherical::Position::*;
        match (&self.plan, self.reversed) {
            (Plan::ThreeParallel(_), false) => {
                "three-parallel (axes 2-4 parallel, 5 and 6 meeting)"
            }
            (Plan::ThreeParallel(_), true) => "three-parallel (axes 3-5 parallel, 1 and 2 meeting)",
            (Plan::Spherical(s), false) => match s.position() {
                Parallel23 => "spherical wrist (axes 4-6 meeting), axes 2 and 3 parallel",
                Shoulder(_) => "spherical wrist (axes 4-6 meeting), axes 1 and 2 meeting",
                Parallel12 => "spherical wrist (axes 4-6 meeting), axes 1 and 2 parallel",
            },
            (Plan::Spherical(s), true) => match s.position() {
                Parallel23 => "spherical shoulder (axes 1-3 meeting), axes 4 and 5 parallel",
                Shoulder(_) => "spherical shoulder (axes 1-3 meeting), axes 5 and 6 meeting",
                Parallel12 => "spherical shoulder (axes 1-3 meeting), axes 5 and 6 parallel",
            },
        }
    }

    /// The raw solutions for the tip pose `(rt, tt)` in the chain's own joint order.
    pub(super) fn solve(&self, rt: &Mat3, tt: &Vec3, hint: &[Real; 6], raw: &mut Raw) {
        raw.n = 0;
        let (r, t, h) = if self.reversed {
            let ri = rt.transpose();
            (ri, -(ri * tt), std::array::from_fn(|k| -hint[5 - k]))
        } else {
            (*rt, *tt, *hint)
        };
        match &self.plan {
            Plan::ThreeParallel(p) => p.solve(&r, &t, &h, raw),
            Plan::Spherical(p) => p.solve(&r, &t, &h, raw),
        }
        if self.reversed {
            for q in &mut raw.q[..raw.n] {
                *q = std::array::from_fn(|k| wrap_angle(-q[5 - k]));
            }
        }
    }
}
