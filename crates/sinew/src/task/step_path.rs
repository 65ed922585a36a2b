//! The straight path of one step, for hard constraints that check more than its end
//! ([`Inequalities::path_clear`](super::Inequalities::path_clear)).

use crate::kinematics::{Workspace, fk_trusted};
use crate::math::Real;
use crate::model::Model;

/// The path `q(s) = q_start ⊕ s v`, `s` in `[0, 1]`, of a trial step from its start to its end
/// (`v = difference(q_start, q_end)`: each one-DOF joint moves at a constant rate, each ball
/// joint's and free joint's rotation about a fixed axis of its own frame at a constant rate, a
/// free joint's origin along a straight line). Given by the engine with the kinematics of both
/// ends; [`StepPath::pose_at`] gives any point between, in the engine's scratch (no
/// allocation).
pub struct StepPath<'a> {
    pub(crate) model: &'a Model,
    pub(crate) start: &'a Workspace,
    pub(crate) end: &'a Workspace,
    pub(crate) q_start: &'a [Real],
    pub(crate) v: &'a [Real],
    /// Scratch: a configuration and its kinematics.
    pub(crate) q: &'a mut [Real],
    pub(crate) ws: &'a mut Workspace,
    /// Scratch for the constraint's own use (sized by it; kept between steps).
    pub(crate) work: &'a mut Vec<Real>,
}

impl StepPath<'_> {
    /// The kinematics at the start of the step.
    pub fn start(&self) -> &Workspace {
        self.start
    }
    /// The kinematics at its end (the trial pose).
    pub fn end(&self) -> &Workspace {
        self.end
    }
    /// The step's displacement `v` (length `nv`).
    pub fn motion(&self) -> &[Real] {
        self.v
    }
    /// Scratch numbers for the constraint's own use (kept between steps, so sized once).
    pub fn work(&mut self) -> &mut Vec<Real> {
        self.work
    }
    /// The kinematics at `q(s)` (`s` clamped to `[0, 1]`).
    pub fn pose_at(&mut self, s: Real) -> &Workspace {
        let s = s.clamp(0.0, 1.0);
        self.q.copy_from_slice(self.q_start);
        self.model.integrate_in_place_at(self.q, self.v, s);
        fk_trusted(self.model, self.q, self.ws);
        self.ws
    }
}
