//! Cyclic coordinate descent (CCD).
//!
//! One iteration (a pass) visits every joint of the goals' chains once, by default from the base
//! out to the effectors ([`Order::BaseFirst`]; [`Order::EffectorFirst`] is the classic order),
//! and turns each so as to bring the effectors of **all the goals whose chains run through it**
//! to their targets, weighted by the goals' weights (one fit of all their vector pairs, not one
//! goal after another, so that goals sharing a spine or a leg do not undo each other):
//!
//! - a **revolute** joint turns about its own axis only, by the angle that best aligns the
//!   pivot→effector vectors with the pivot→target vectors projected on the plane normal to the
//!   axis;
//! - a **ball** joint (spherical, or the rotation of a free joint) takes the rotation that best
//!   turns the pivot→effector vectors onto the pivot→target vectors (for one effector, the
//!   smallest rotation turning one onto the other);
//! - a **prismatic** joint slides by the weighted mean of the remaining errors along its axis;
//! - **orientation** (and aim) goals add the effector's axes as weighted vector pairs
//!   (orientation weight² / 2 per axis against position weight² for the pivot→effector pair, so
//!   the pairs measure the goal's cost), and the joint takes the rotation that best fits all pairs
//!   (Horn's method for a ball joint, the closed-form angle for a hinge).
//!
//! Each step is the exact minimum of the goals' cost over that joint alone, so a pass never
//! raises the cost (without limits). After each pass a pattern move (Hooke & Jeeves)
//! tries the pass's displacement again, doubled while that lowers the cost: near the edge of the
//! reach (the GAMES-105 task (a), the arm and spine stretched nearly straight) coordinate steps
//! crawl along a narrow valley, 2.4 cm short after 100 plain passes; with pattern moves the task
//! converges in 35.
//!
//! Joint limits are applied after every joint step (ranges clamped, swing and twist clamped), and
//! [`Ccd::max_step`] caps the rotation of one step. A chain that runs up through the hierarchy
//! (from a planted toe to a hand) turns its [`Direction::Up`] joints the other way round — for a
//! world rotation `R` of the effector side (the joint's parent side) about the pivot, the local
//! rotation becomes `P⁻¹ R⁻¹ W` — and re-anchors the root after each of them, so the base frame
//! stays where it was.

use super::{
    BestTracker, Escaper, Problem, SolveError, SolveReport, Solver, Status, finish, iteration_end,
};
use crate::kinematics::{Workspace, anchor_base_trusted, fk_trusted};
use crate::limit::{local_rotation, set_ball_rotation, set_coordinate};
use crate::math::rotation::{RotationFit, scale_rotation};
use crate::math::{Iso3, Quat, Real, Vec3, angle_of};
use crate::model::{Chain, ChainJoint, Direction, JointKind, Model};
use crate::task::goal::{Goal, Target};
use nalgebra as na;
use std::time::Instant;

/// The CCD solver. Reusable: after the first solve of a problem of a given size, solving
/// allocates nothing.
#[derive(Clone, Debug)]
pub struct Ccd {
    /// Largest rotation of one joint in one step \[rad\] (`None`: no cap). A cap spreads the motion
    /// over the chain instead of letting the joints nearest the effector take it all.
    pub max_step: Option<Real>,
    /// Escapes from a stall within one solve (default 4): the chains of the
    /// goals not met are bent a little and joints pinned at a stop moved back into their range.
    pub escapes: usize,
    /// Over-relaxation factor in `(0, 2)` (default [`Ccd::DEFAULT_RELAXATION`]): each joint turns
    /// by this times the turn that best serves its goals. 1 is plain CCD.
    pub relaxation: Real,
    best: BestTracker,
    escaper: Escaper,
    /// The pass buffers, boxed so that the solver stays small to move.
    scratch: Box<Scratch>,
    /// The order of each pass (default [`Order::BaseFirst`]).
    pub order: Order,
    /// After each pass, move on along the pass's own displacement while that lowers the error
    /// (a pattern move, default on). Not made with a [`Ccd::max_step`] cap,
    /// which bounds each joint's turn per iteration.
    pub extrapolate: bool,
}

/// The buffers of a CCD solve, kept from solve to solve.
#[derive(Clone, Debug, Default)]
struct Scratch {
    sweep: Sweep,
    pattern: Pattern,
    effectors: Vec<Iso3>,
}

impl Default for Ccd {
    fn default() -> Self {
        Ccd {
            max_step: None,
            escapes: 4,
            relaxation: Self::DEFAULT_RELAXATION,
            best: BestTracker::default(),
            escaper: Escaper::default(),
            scratch: Box::default(),
            order: Order::default(),
            extrapolate: true,
        }
    }
}

impl Ccd {
    /// The default over-relaxation factor.
    pub const DEFAULT_RELAXATION: Real = 1.0;
    /// A CCD solver without a step cap.
    pub fn new() -> Self {
        Self::default()
    }
    /// A CCD solver turning each joint by at most `max_step` \[rad\] per step.
    pub fn with_max_step(max_step: Real) -> Self {
        Ccd {
            max_step: Some(max_step),
            ..Self::default()
        }
    }
}

/// CCD joint steps, shared with the other solvers that refine with them.
///
/// A pass ([`StepContext::begin`], [`StepContext::step`] for each joint from the effectors toward
/// the base, [`StepContext::end`]) does not run forward kinematics after each joint: turning a
/// joint moves only its effector side, and the joints still to be visited lie on the base side,
/// whose world poses in the workspace stay right (the base is held). So each step updates the
/// tracked poses of the effectors it moved by the rigid motion it applied, and `end` runs
/// forward kinematics once (and re-anchors the root).
///
/// A step fits the joint to every goal whose chain runs through it at once ([`RotationFit`] of
/// all their vector pairs), and turns it by `relaxation` times the best turn. For one joint the
/// cost of its goals is a sinusoid of the angle about the best turn's axis, symmetric about the
/// best angle, so any factor in `[0, 2]` never raises it; a factor above 1 (over-relaxation, as
/// in successive over-relaxation of Gauss-Seidel sweeps) speeds up the slow, nearly straight
/// approach of a chain to a target near the edge of its reach.
pub(crate) struct StepContext<'a> {
    anchor: Option<&'a Chain>,
    world_from_base: Iso3,
    max_step: Option<Real>,
    relaxation: Real,
    effectors: Vec<Iso3>,
}

impl<'a> StepContext<'a> {
    /// A context for a problem whose base stays at `world_from_base`; `anchor` is the chain that
    /// runs up through the root (when one does), re-anchored after every pass.
    pub(crate) fn new(
        anchor: Option<&'a Chain>,
        world_from_base: Iso3,
        max_step: Option<Real>,
        relaxation: Real,
    ) -> Self {
        StepContext {
            anchor: anchor.filter(|c| c.anchor.is_some()),
            world_from_base,
            max_step,
            relaxation,
            effectors: Vec::new(),
        }
    }

    /// Starts a pass toward `goals`; `ws` must be current.
    pub(crate) fn begin(&mut self, model: &Model, ws: &Workspace, goals: &[Goal]) {
        self.effectors.clear();
        self.effectors
            .extend(goals.iter().map(|g| ws.frame_pose_at(model, g.frame)));
    }

    /// Ends a pass: forward kinematics of the changed `q`, the base put back where it was.
    pub(crate) fn end(&self, model: &Model, ws: &mut Workspace, q: &mut [Real]) {
        fk_trusted(model, q, ws);
        if let Some(c) = self.anchor {
            reanchor(model, q, ws, c, &self.world_from_base);
        }
    }

    /// Turns (or slides) one chain joint toward the goals `which` (indices into `goals`, the
    /// goals whose chains run through the joint), within limits. Reads the joint's pose from `ws`
    /// (valid for the joints not yet visited in this pass) and moves the tracked effectors.
    pub(crate) fn step(
        &mut self,
        model: &Model,
        ws: &Workspace,
        q: &mut [Real],
        cj: &ChainJoint,
        goals: &[Goal],
        which: &[usize],
    ) {
        let x = ws.world_from_joint[cj.joint.0];
        self.turn(model, q, cj, &x, goals, which);
    }

    /// [`StepContext::step`] with the joint's world pose `x` given: returns the rigid motion
    /// applied to the joint's effector side (identity when it did not move).
    fn turn(
        &mut self,
        model: &Model,
        q: &mut [Real],
        cj: &ChainJoint,
        x: &Iso3,
        goals: &[Goal],
        which: &[usize],
    ) -> Iso3 {
        let joint = model.joint_at(cj.joint);
        let o = x.translation.vector;
        let up = cj.dir == Direction::Up;
        let mut fit = RotationFit::new();
        // The slide of a prismatic joint: weighted mean of the errors along its axis.
        let (mut slide, mut slide_w) = (Vec3::zeros(), 0.0);
        for &g in which {
            let goal = &goals[g];
            let xe = self.effectors[g];
            let e = xe.translation.vector;
            let wp = goal.position_weight * goal.position_weight;
            let wo = goal.orientation_weight * goal.orientation_weight;
            if let Some(t) = goal.target.position() {
                fit.add(&(e - o), &(t - o), wp);
                if wp > 0.0 && wp.is_finite() {
                    slide += (t - e) * wp;
                    slide_w += wp;
                }
            }
            if let Some(rt) = goal.target.orientation() {
                for k in 0..3 {
                    let axis = Vec3::ith(k, 1.0);
                    fit.add(&(xe.rotation * axis), &(rt * axis), 0.5 * wo);
                }
            }
            if let Target::Aim { axis, point } = goal.target {
                let d = point - e;
                if d.norm() > 0.0 {
                    fit.add(&(xe.rotation * axis.normalize()), &d.normalize(), wo);
                }
            }
        }
        if fit.is_empty() {
            return Iso3::identity();
        }
        let s = if up { -1.0 } else { 1.0 };
        let w = self.relaxation;
        // The rigid motion of the effector side: a turn about the pivot, or a slide.
        let moved = match &joint.kind {
            JointKind::Fixed => return Iso3::identity(),
            JointKind::Revolute { axis } => {
                let a = x.rotation * axis.into_inner();
                let mut phi = w * fit.hinge_angle(&a);
                if !phi.is_finite() {
                    return Iso3::identity();
                }
                if let Some(cap) = self.max_step {
                    phi = phi.clamp(-cap, cap);
                }
                let old = q[joint.q_index];
                let new = set_coordinate(joint, q, old + s * phi);
                let turn = Quat::from_axis_angle(&na::Unit::new_unchecked(a), s * (new - old));
                about(&o, &turn)
            }
            JointKind::Prismatic { axis } => {
                if slide_w <= 0.0 {
                    return Iso3::identity();
                }
                let a = x.rotation * axis.into_inner();
                let old = q[joint.q_index];
                let d = w * a.dot(&slide) / slide_w;
                if !d.is_finite() {
                    return Iso3::identity();
                }
                let new = set_coordinate(joint, q, old + s * d);
                Iso3::from_parts(
                    na::Translation3::from(a * (s * (new - old))),
                    Quat::identity(),
                )
            }
            JointKind::Spherical | JointKind::Free => {
                let mut r = fit.rotation();
                if !r.coords.iter().all(|c| c.is_finite()) {
                    return Iso3::identity();
                }
                if w != 1.0 {
                    r = scale_rotation(&r, w);
                }
                if let Some(cap) = self.max_step {
                    let angle = angle_of(&r);
                    if angle > cap {
                        r = scale_rotation(&r, cap / angle);
                    }
                }
                let rm_old = local_rotation(joint, q);
                // P = W · Rm⁻¹: the placement frame's world rotation.
                let p = x.rotation * rm_old.inverse();
                let wanted = if up {
                    p.inverse() * r.inverse() * x.rotation
                } else {
                    p.inverse() * r * x.rotation
                };
                let rm_new = set_ball_rotation(joint, q, &wanted);
                // The turn actually applied (after limits) to the effector side.
                let turn = if up {
                    p * rm_old * rm_new.inverse() * p.inverse()
                } else {
                    p * rm_new * rm_old.inverse() * p.inverse()
                };
                about(&o, &turn)
            }
        };
        for &g in which {
            self.effectors[g] = moved * self.effectors[g];
        }
        moved
    }
}

/// Which way a CCD pass runs along the chains.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Order {
    /// From the base out to the effectors: each joint turns the whole chain beyond it toward the
    /// targets before the joints beyond it are fitted (the default; far fewer passes on long
    /// chains and near the edge of the reach).
    #[default]
    BaseFirst,
    /// From the effectors toward the base (classic CCD).
    EffectorFirst,
}

const NONE: usize = usize::MAX;

/// One joint of a [`Sweep`].
#[derive(Clone, Copy, Debug)]
struct Slot {
    cj: ChainJoint,
    /// Place along the path from the base (0: the first moving joint).
    depth: usize,
    /// The slot of the joint before it along the path ([`NONE`] at depth 0).
    parent: usize,
    /// Range of [`Sweep::goals`]: the goals whose chains run through the joint.
    from: usize,
    to: usize,
}

/// The joints of a problem's chains in the order a CCD pass visits them, each with the goals
/// whose chains run through it. The path from the base to a joint is the same in every chain
/// that holds it, so a joint's place along it (its depth) and the joint before it are one each.
/// Slots are sorted by depth: a base-first pass visits them in order, an effector-first pass in
/// reverse (so that no joint turns before a joint beyond it, and the poses in the workspace of
/// the joints still to visit stay right). A base-first pass instead carries, per slot, the rigid
/// motion that the turns of the joints before it applied, so it runs forward kinematics once
/// per pass too.
#[derive(Clone, Debug, Default)]
pub(crate) struct Sweep {
    slots: Vec<Slot>,
    goals: Vec<usize>,
    slot_of: Vec<usize>,
    /// Per slot: the motion of the joint's effector side in this pass (its own turn and those of
    /// the joints before it).
    moved: Vec<Iso3>,
    /// The effector poses at the start of the pass.
    start: Vec<Iso3>,
}

impl Sweep {
    /// The sweep of `problem` (allocates only when the problem is larger than the last one).
    pub(crate) fn build(&mut self, model: &Model, problem: &Problem) {
        self.slots.clear();
        self.goals.clear();
        self.slot_of.clear();
        self.slot_of.resize(model.joints().len(), NONE);
        let chains = problem.chains();
        for c in chains {
            for (depth, cj) in c.joints.iter().enumerate() {
                if self.slot_of[cj.joint.0] == NONE {
                    self.slot_of[cj.joint.0] = 0;
                    self.slots.push(Slot {
                        cj: *cj,
                        depth,
                        parent: NONE,
                        from: 0,
                        to: 0,
                    });
                }
            }
        }
        // By depth; a fixed order among joints of equal depth (model order).
        self.slots.sort_unstable_by_key(|s| (s.depth, s.cj.joint.0));
        for (k, s) in self.slots.iter().enumerate() {
            self.slot_of[s.cj.joint.0] = k;
        }
        for k in 0..self.slots.len() {
            let Slot { cj, depth, .. } = self.slots[k];
            let from = self.goals.len();
            let mut parent = NONE;
            for (g, c) in chains.iter().enumerate() {
                if c.joints.get(depth).is_some_and(|x| x.joint == cj.joint) {
                    self.goals.push(g);
                    if depth > 0 {
                        parent = self.slot_of[c.joints[depth - 1].joint.0];
                    }
                }
            }
            let s = &mut self.slots[k];
            s.parent = parent;
            s.from = from;
            s.to = self.goals.len();
        }
        self.moved.clear();
        self.moved.resize(self.slots.len(), Iso3::identity());
    }

    /// One pass: every joint turned toward its goals, in `order`.
    pub(crate) fn pass(
        &mut self,
        ctx: &mut StepContext<'_>,
        model: &Model,
        ws: &mut Workspace,
        q: &mut [Real],
        goals: &[Goal],
        order: Order,
    ) {
        ctx.begin(model, ws, goals);
        match order {
            Order::EffectorFirst => {
                for s in self.slots.iter().rev() {
                    ctx.step(model, ws, q, &s.cj, goals, &self.goals[s.from..s.to]);
                }
            }
            Order::BaseFirst => {
                self.start.clear();
                self.start.extend_from_slice(&ctx.effectors);
                for k in 0..self.slots.len() {
                    let s = self.slots[k];
                    let before = if s.parent == NONE {
                        Iso3::identity()
                    } else {
                        self.moved[s.parent]
                    };
                    let which = &self.goals[s.from..s.to];
                    // The joint and its goals' effectors where the turns so far have put them.
                    for &g in which {
                        ctx.effectors[g] = before * self.start[g];
                    }
                    let x = before * ws.world_from_joint[s.cj.joint.0];
                    let turn = ctx.turn(model, q, &s.cj, &x, goals, which);
                    // Renormalised: the rounding in a product's length would otherwise compound
                    // along the chain (each turn is built from the pose the last one gave).
                    let mut moved = turn * before;
                    moved.rotation.renormalize();
                    self.moved[k] = moved;
                }
            }
        }
        ctx.end(model, ws, q);
    }
}

/// Pattern moves (Hooke & Jeeves 1961) after CCD passes. Near the edge of a chain's reach, or
/// wherever the goals couple the joints strongly, each pass of coordinate steps gains little
/// and the passes repeat nearly the same displacement: the error falls slowly along a narrow
/// valley. A pattern move tries the pass's displacement `v` again, scaled by 1, 2, 4, ... (at
/// most [`Pattern::MAX_DOUBLINGS`] times), from the pose the pass reached, and keeps the best
/// scale that lowers the cost (none when none does), so the error never rises.
#[derive(Clone, Debug, Default)]
struct Pattern {
    prev: Vec<Real>,
    trial: Vec<Real>,
    v: Vec<Real>,
}

impl Pattern {
    const MAX_DOUBLINGS: usize = 6;

    /// `q` (the pose after a pass that started at `prev`, `ws` current) moved on along the pass's
    /// displacement while that lowers the cost; returns the errors of the pose kept, with `ws`
    /// current for it.
    #[allow(clippy::too_many_arguments)]
    fn extrapolate(
        &mut self,
        model: &Model,
        problem: &Problem,
        ws: &mut Workspace,
        q: &mut [Real],
        anchor: Option<&Chain>,
        world_from_base: &Iso3,
        errors: (Real, Real, Real),
    ) -> (Real, Real, Real) {
        if problem.converged(errors.0, errors.1) || !errors.2.is_finite() {
            return errors;
        }
        self.v.resize(model.nv(), 0.0);
        self.trial.resize(model.nq(), 0.0);
        model.difference_at(&self.prev, q, &mut self.v);
        // Only the problem's DOFs move (a joint off the chains whose quaternion is a little off
        // unit length differs from itself by rounding).
        let dofs = problem.dofs();
        let mut next = 0;
        for (i, x) in self.v.iter_mut().enumerate() {
            if dofs.get(next) == Some(&i) {
                next += 1;
            } else {
                *x = 0.0;
            }
        }
        if !self.v.iter().all(|x| x.is_finite()) {
            return errors;
        }
        let (mut best, mut best_scale, mut scale) = (errors, 0.0, 1.0);
        for _ in 0..Self::MAX_DOUBLINGS {
            self.trial.copy_from_slice(q);
            model.integrate_in_place_at(&mut self.trial, &self.v, scale);
            model.clamp_to_limits_dofs(&mut self.trial, problem.dofs());
            problem
                .limits
                .project_cones(model, q, &mut self.trial, problem.dofs());
            fk_trusted(model, &self.trial, ws);
            if let Some(c) = anchor {
                reanchor(model, &mut self.trial, ws, c, world_from_base);
            }
            let e = problem.errors_at(model, ws);
            if e.2.is_nan() || e.2 >= best.2 {
                break;
            }
            best = e;
            best_scale = scale;
            scale *= 2.0;
        }
        if best_scale > 0.0 {
            // The pose tried at that scale.
            self.trial.copy_from_slice(q);
            model.integrate_in_place_at(&mut self.trial, &self.v, best_scale);
            model.clamp_to_limits_dofs(&mut self.trial, problem.dofs());
            problem
                .limits
                .project_cones(model, q, &mut self.trial, problem.dofs());
            q.copy_from_slice(&self.trial);
        }
        fk_trusted(model, q, ws);
        if let Some(c) = anchor {
            reanchor(model, q, ws, c, world_from_base);
        }
        if best_scale > 0.0 {
            problem.errors_at(model, ws)
        } else {
            errors
        }
    }
}

/// The rigid motion turning by `r` about the world point `o`.
fn about(o: &Vec3, r: &Quat) -> Iso3 {
    Iso3::from_parts(na::Translation3::from(o - r * o), *r)
}

/// [`anchor_base`], then the anchor's quaternion renormalised in `q`. Without it, the rounding in
/// the quaternion's length doubles with every re-anchoring (the correction is computed from a pose
/// that carries it), and a solve that re-anchors a few hundred times moves the base visibly.
pub(crate) fn reanchor(
    model: &Model,
    q: &mut [Real],
    ws: &mut Workspace,
    chain: &Chain,
    world_from_base: &Iso3,
) {
    anchor_base_trusted(model, q, ws, chain, world_from_base);
    if let Some(a) = chain.anchor {
        let i = model.joint_at(a).q_index + 3;
        let n = q[i..i + 4].iter().map(|x| x * x).sum::<Real>().sqrt();
        if n > 0.0 {
            q[i..i + 4].iter_mut().for_each(|x| *x /= n);
        }
    }
}

/// Clamps the problem's degrees of freedom in `q` to their limits, and keeps the base frame at `world_from_base` when some chain runs up
/// through the hierarchy. Leaves `ws` current.
pub(crate) fn start_within_limits(
    model: &Model,
    problem: &Problem,
    ws: &mut Workspace,
    q: &mut [Real],
    world_from_base: &Iso3,
) {
    model.clamp_to_limits_dofs(q, problem.dofs());
    fk_trusted(model, q, ws);
    if let Some(c) = problem.chains().iter().find(|c| c.anchor.is_some()) {
        reanchor(model, q, ws, c, world_from_base);
    }
}

impl Solver for Ccd {
    fn solve(
        &mut self,
        model: &Model,
        problem: &Problem,
        ws: &mut Workspace,
        q: &mut [Real],
    ) -> Result<SolveReport, SolveError> {
        let start = Instant::now();
        problem.validate_for("ccd", model, ws, q)?;
        if let Some(cap) = self.max_step
            && !(cap.is_finite() && cap > 0.0)
        {
            return Err(SolveError::BadOption {
                name: "max_step",
                what: format!("must be a positive angle [rad], got {cap}"),
            });
        }
        if !(self.relaxation > 0.0 && self.relaxation < 2.0) {
            return Err(SolveError::BadOption {
                name: "relaxation",
                what: format!("must be in (0, 2), got {}", self.relaxation),
            });
        }
        let opts = &problem.options;
        fk_trusted(model, q, ws);
        let world_from_base = ws.frame_pose_at(model, problem.base());
        start_within_limits(model, problem, ws, q, &world_from_base);
        let (pe, oe, cost) = problem.start_errors_at(model, ws)?;
        self.best.reset(q, cost);
        self.best.reserve_window(opts.stall_window);
        self.escaper.begin(model, 1);
        let mut iterations = 0;
        let mut stop = Status::MaxIterations;
        if !problem.converged(pe, oe) {
            let chains = problem.chains();
            self.scratch.sweep.build(model, problem);
            let anchor_chain = chains.iter().find(|c| c.anchor.is_some());
            let mut ctx = StepContext::new(
                anchor_chain,
                world_from_base,
                self.max_step,
                self.relaxation,
            );
            // The effector buffer is kept from solve to solve, so that solving allocates nothing.
            ctx.effectors = std::mem::take(&mut self.scratch.effectors);
            while iterations < opts.max_iterations {
                iterations += 1;
                self.scratch.pattern.prev.clear();
                self.scratch.pattern.prev.extend_from_slice(q);
                self.scratch
                    .sweep
                    .pass(&mut ctx, model, ws, q, problem.goals(), self.order);
                // The cones, softly against the pose before the pass.
                if problem.limits.project_cones(
                    model,
                    &self.scratch.pattern.prev,
                    q,
                    problem.dofs(),
                ) {
                    fk_trusted(model, q, ws);
                    if let Some(c) = anchor_chain {
                        reanchor(model, q, ws, c, &world_from_base);
                    }
                }
                let errors = problem.errors_at(model, ws);
                let errors = if self.extrapolate && self.max_step.is_none() {
                    self.scratch.pattern.extrapolate(
                        model,
                        problem,
                        ws,
                        q,
                        anchor_chain,
                        &world_from_base,
                        errors,
                    )
                } else {
                    errors
                };
                let mut end = iteration_end(&mut self.best, problem, q, errors, start);
                if end.is_none()
                    && !problem.converged(errors.0, errors.1)
                    && self.escaper.pinned_and_slow(model, problem, q, &self.best)
                {
                    end = Some(Status::Stalled);
                }
                if end == Some(Status::Stalled)
                    && self.escaper.count < self.escapes
                    && !problem.any_unreachable_at(ws)
                {
                    self.escaper.escape(model, problem, ws, q, &self.best);
                    if let Some(c) = chains.iter().find(|c| c.anchor.is_some()) {
                        reanchor(model, q, ws, c, &world_from_base);
                    }
                    self.best.offer(q, problem.errors_at(model, ws).2);
                    self.best.clear_history();
                    continue;
                }
                if let Some(s) = end {
                    stop = s;
                    break;
                }
            }
            self.scratch.effectors = ctx.effectors;
        }
        let mut report = finish(model, problem, ws, q, &self.best, stop, iterations, start);
        report.escapes = self.escaper.count;
        Ok(report)
    }
}
