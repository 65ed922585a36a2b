//! FABRIK: forward and backward reaching inverse kinematics (Aristidou & Lasenby 2011, "FABRIK:
//! a fast, iterative solver for the inverse kinematics problem").
//!
//! The solver works on the pivots of the chain joints and on the rigid segments between them (a
//! segment is the body that one chain joint moves: its child side for a joint turning the usual
//! way, its parent side for a [`Direction::Up`] joint of a chain running up through the root).
//! Each iteration runs
//!
//! 1. a **backward** pass from the effectors toward the base: each effector is put on its target
//!    (with its orientation, when the goal has one, which fixes the last segment's pose) and each
//!    segment is moved so that it reaches its child's new pivot, keeping its length. The joint
//!    between a segment and its child is kept within its constraint while doing so: a hinge
//!    (revolute axis, angle range) turns the segment about the hinge only, a ball joint with a
//!    [`JointLimit::SwingTwist`](crate::model::JointLimit) limit clamps swing cone and twist, one
//!    with a [`JointLimit::RotationAngle`](crate::model::JointLimit) limit its total rotation angle
//!    (shrunk about the same axis);
//! 2. a **forward** pass from the pinned base outward: each joint takes the rotation that turns its
//!    segment toward the positions of the backward pass — the smallest rotation for a ball joint
//!    (keeping the bone's twist), the best angle about its axis for a hinge — clamped to its
//!    limit. The forward pass writes the joint rotations into `q` directly, so the model's own
//!    forward kinematics reproduces the positions it computed.
//!
//! Several effectors on a tree are handled as in the paper's multi-effector section: a segment
//! that several branches leave (a sub-base, e.g. the chest for two hands) is placed at the
//! centroid of the positions the branches ask for (rotations averaged), and the backward pass
//! continues from there; the forward pass then runs every branch out from it. A single target
//! beyond the chain's reach stretches the chain straight toward it in one forward pass.
//!
//! One position goal on an unbranched chain of ball joints without limits (no hinge, no chain up
//! through the root) takes a faster route with the same passes: they run on the chain's points
//! alone (a vector per pivot, the bone lengths fixed, no rotation or forward kinematics inside
//! the loop), accelerated by Anderson mixing of the iterates (see `PointChain`), and the joint
//! rotations are built once at the end, each the smallest turn of its bone onto its new
//! direction, composed from the base out.
//!
//! A free joint inside a chain (a chain from a world frame through a floating root) turns as a
//! ball joint about its current position. Prismatic joints, aim goals and chains made of hinges
//! only (two or more revolute joints and no ball joint: a robot arm, where the passes stop short
//! of the target) are not supported (use [`Ccd`](super::ccd::Ccd) or a Jacobian solver): they
//! give [`SolveError::Unsupported`].

use super::ccd::{reanchor, start_within_limits};
use super::{
    BestTracker, Problem, SolveError, SolveReport, Solver, Status, Unsupported, finish,
    iteration_end,
};
use crate::kinematics::{Workspace, fk_trusted};
use crate::limit::{local_rotation, set_ball_rotation, set_coordinate};
use crate::math::rotation::{RotationFit, rotation_between};
use crate::math::{Quat, Real, Vec3};
use crate::model::{ChainJoint, Direction, JointId, JointKind, Model};
use crate::task::goal::Target;
use nalgebra as na;
use std::time::Instant;

mod points;
use points::PointChain;

const NONE: usize = usize::MAX;

#[derive(Clone, Copy, Debug)]
struct Node {
    cj: ChainJoint,
    parent: usize,
    first_child: usize,
    next_sibling: usize,
    first_eff: usize,
    /// Pivot offset in the parent segment's frame (a root node: the world pivot).
    c: Vec3,
    /// Segment rotation = parent segment rotation · pre · G(joint motion).
    pre: Quat,
    /// Revolute axis in the joint frame.
    axis: Option<na::Unit<Vec3>>,
    /// Current (forward) pivot and segment rotation.
    p: Vec3,
    s: Quat,
    /// Backward-pass pivot and segment rotation.
    pb: Vec3,
    sb: Quat,
    /// Joint motion: ball rotation, or revolute angle.
    rm: Quat,
    theta: Real,
}

#[derive(Clone, Copy, Debug)]
struct Eff {
    goal: usize,
    next: usize,
    /// Effector offset and rotation in its segment's frame.
    r: Vec3,
    rot: Quat,
}

/// Running mean of rotations (sign-aligned quaternion sum) and points.
struct Mean {
    q: na::Vector4<Real>,
    first: Option<Quat>,
    p: Vec3,
    n: usize,
}

impl Mean {
    fn new() -> Self {
        Mean {
            q: na::Vector4::zeros(),
            first: None,
            p: Vec3::zeros(),
            n: 0,
        }
    }
    fn add(&mut self, r: &Quat, p: &Vec3) {
        let c = r.coords;
        match self.first {
            None => {
                self.first = Some(*r);
                self.q = c;
            }
            Some(f) => {
                if f.coords.dot(&c) < 0.0 {
                    self.q -= c;
                } else {
                    self.q += c;
                }
            }
        }
        self.p += p;
        self.n += 1;
    }
    fn rotation(&self) -> Option<Quat> {
        match (self.n, self.first) {
            (0, _) | (_, None) => None,
            (1, f) => f,
            (_, Some(f)) => {
                let n = self.q.norm();
                Some(if n > 1e-12 {
                    Quat::new_normalize(na::Quaternion::from(self.q))
                } else {
                    f
                })
            }
        }
    }
    fn point(&self) -> Vec3 {
        self.p / self.n.max(1) as Real
    }
}

/// The FABRIK solver. Reusable: after the first solve of a problem of a given size, solving
/// allocates nothing.
#[derive(Clone, Debug, Default)]
pub struct Fabrik {
    nodes: Vec<Node>,
    effs: Vec<Eff>,
    map: Vec<usize>,
    best: BestTracker,
    points: Vec<(JointId, Vec3)>,
    /// Boxed: the scratch of the position-only passes would more than double the solver's size
    /// (the rig holds a solver by value).
    chain: Box<PointChain>,
    /// The pose before a pass, for the cone limits.
    prev: Vec<Real>,
}

impl Fabrik {
    /// A FABRIK solver.
    pub fn new() -> Self {
        Self::default()
    }

    /// The chain joints of the last solve and their pivots [model units] in the returned pose, as
    /// the passes computed them (forward kinematics of the returned `q` reproduces them).
    pub fn joint_positions(&self) -> &[(JointId, Vec3)] {
        &self.points
    }

    fn build(&mut self, model: &Model, problem: &Problem) -> Result<(), SolveError> {
        self.nodes.clear();
        self.effs.clear();
        self.map.clear();
        self.map.resize(model.joints().len(), NONE);
        for (gi, (goal, chain)) in problem.goals().iter().zip(problem.chains()).enumerate() {
            if let Target::Aim { .. } = goal.target {
                return Err(Unsupported::FabrikAimGoal { index: gi }.into());
            }
            // Hinges only: each segment's rotation is tied to the next through a hinge, and the
            // passes stop at a fixed point short of the target (on robot arms such as the UR5 or
            // the Panda, 6-18 cm off); refused rather than left to stall.
            let hinges = chain
                .joints
                .iter()
                .filter(|cj| matches!(model.joint_at(cj.joint).kind, JointKind::Revolute { .. }))
                .count();
            let balls = chain
                .joints
                .iter()
                .filter(|cj| {
                    matches!(
                        model.joint_at(cj.joint).kind,
                        JointKind::Spherical | JointKind::Free
                    )
                })
                .count();
            if hinges >= 2 && balls == 0 {
                return Err(Unsupported::FabrikHingesOnly {
                    frame: model.frame_at(goal.frame).name.clone(),
                    hinges,
                }
                .into());
            }
            let mut parent = NONE;
            for cj in &chain.joints {
                let joint = model.joint_at(cj.joint);
                if let JointKind::Prismatic { .. } = joint.kind {
                    return Err(Unsupported::FabrikPrismaticJoint {
                        joint: joint.name.clone(),
                    }
                    .into());
                }
                let idx = self.map[cj.joint.0];
                let idx = if idx == NONE {
                    let idx = self.nodes.len();
                    let axis = match &joint.kind {
                        JointKind::Revolute { axis } => Some(*axis),
                        _ => None,
                    };
                    self.nodes.push(Node {
                        cj: *cj,
                        parent,
                        first_child: NONE,
                        next_sibling: NONE,
                        first_eff: NONE,
                        c: Vec3::zeros(),
                        pre: Quat::identity(),
                        axis,
                        p: Vec3::zeros(),
                        s: Quat::identity(),
                        pb: Vec3::zeros(),
                        sb: Quat::identity(),
                        rm: Quat::identity(),
                        theta: 0.0,
                    });
                    if parent != NONE {
                        self.nodes[idx].next_sibling = self.nodes[parent].first_child;
                        self.nodes[parent].first_child = idx;
                    }
                    self.map[cj.joint.0] = idx;
                    idx
                } else {
                    idx
                };
                parent = idx;
            }
            let e = self.effs.len();
            self.effs.push(Eff {
                goal: gi,
                next: self.nodes[parent].first_eff,
                r: Vec3::zeros(),
                rot: Quat::identity(),
            });
            self.nodes[parent].first_eff = e;
        }
        Ok(())
    }

    /// Segment frames, offsets and joint motions from the current forward kinematics.
    fn init(&mut self, model: &Model, problem: &Problem, ws: &Workspace, q: &[Real]) {
        for i in 0..self.nodes.len() {
            let n = self.nodes[i];
            let j = n.cj.joint;
            let w = ws.world_from_joint[j.0];
            let pl = ws.placement_rotation_at(model, j);
            let (s_par, p_par) = if n.parent == NONE {
                (Quat::identity(), Vec3::zeros())
            } else {
                (self.nodes[n.parent].s, self.nodes[n.parent].p)
            };
            let joint = model.joint_at(j);
            let node = &mut self.nodes[i];
            node.c = s_par.inverse() * (w.translation.vector - p_par);
            let (pre, s) = match n.cj.dir {
                Direction::Down => (s_par.inverse() * pl, w.rotation),
                Direction::Up => (s_par.inverse() * w.rotation, pl),
            };
            node.pre = pre;
            node.s = s;
            node.p = w.translation.vector;
            node.rm = local_rotation(joint, q);
            node.theta = match joint.kind {
                JointKind::Revolute { .. } => q[joint.q_index],
                _ => 0.0,
            };
        }
        for k in 0..self.nodes.len() {
            let mut e = self.nodes[k].first_eff;
            while e != NONE {
                let goal = &problem.goals()[self.effs[e].goal];
                let x = ws.frame_pose_at(model, goal.frame);
                let n = &self.nodes[k];
                let (r, rot) = (
                    n.s.inverse() * (x.translation.vector - n.p),
                    n.s.inverse() * x.rotation,
                );
                self.effs[e].r = r;
                self.effs[e].rot = rot;
                e = self.effs[e].next;
            }
        }
    }

    /// The joint's relative rotation G for motion `rm` (inverse for `Up` joints).
    #[inline]
    fn g(dir: Direction, rm: &Quat) -> Quat {
        match dir {
            Direction::Down => *rm,
            Direction::Up => rm.inverse(),
        }
    }

    fn backward(&mut self, model: &Model, problem: &Problem) {
        for i in (0..self.nodes.len()).rev() {
            let n = self.nodes[i];
            let mut mean = Mean::new();
            let mut e = n.first_eff;
            while e != NONE {
                let eff = self.effs[e];
                let goal = &problem.goals()[eff.goal];
                let (p, s) = match (goal.target.position(), goal.target.orientation()) {
                    (Some(t), Some(rt)) => {
                        let s = rt * eff.rot.inverse();
                        (t - s * eff.r, s)
                    }
                    (Some(t), None) => {
                        let len = eff.r.norm();
                        let cur = n.s * eff.r;
                        let dir = direction_or(&(n.p - t), &(-cur));
                        let p = t + dir * len;
                        (p, rotation_between(&cur, &(t - p)) * n.s)
                    }
                    (None, Some(rt)) => (n.p, rt * eff.rot.inverse()),
                    (None, None) => (n.p, n.s),
                };
                mean.add(&s, &p);
                e = eff.next;
            }
            let mut k = n.first_child;
            while k != NONE {
                let child = self.nodes[k];
                let (p, s) = self.reach_child(model, &n, &child);
                mean.add(&s, &p);
                k = child.next_sibling;
            }
            let mut sb = mean.rotation().unwrap_or(n.s);
            let pb = if mean.n > 0 { mean.point() } else { n.p };
            if let Some(d) = self.free_twist_axis(model, problem, i, &sb, &pb) {
                sb = self.hinge_twist(i, &sb, &pb, &d) * sb;
            }
            let node = &mut self.nodes[i];
            node.sb = renormalized(&sb);
            node.pb = pb;
        }
    }

    /// For a hinge node whose segment may turn freely about its own bone (one attachment: an
    /// unconstrained ball child, or an effector without orientation), the unit bone direction of
    /// the backward pose.
    fn free_twist_axis(
        &self,
        model: &Model,
        problem: &Problem,
        i: usize,
        sb: &Quat,
        pb: &Vec3,
    ) -> Option<Vec3> {
        let n = &self.nodes[i];
        n.axis?;
        if n.parent == NONE {
            return None;
        }
        let (child, eff) = (n.first_child, n.first_eff);
        let along = match (child, eff) {
            (k, NONE) if k != NONE && self.nodes[k].next_sibling == NONE => {
                let c = &self.nodes[k];
                let j = model.joint_at(c.cj.joint);
                let free = c.axis.is_none() && j.limit == crate::model::JointLimit::None;
                if !free {
                    return None;
                }
                c.pb - pb
            }
            (NONE, e) if e != NONE && self.effs[e].next == NONE => {
                let goal = &problem.goals()[self.effs[e].goal];
                if goal.target.orientation().is_some() {
                    return None;
                }
                sb * self.effs[e].r
            }
            _ => return None,
        };
        let len = along.norm();
        (len > 1e-12).then(|| along / len)
    }

    /// The turn about the bone direction `d` that lets the hinge of node `i` point the parent
    /// segment back toward the parent's pivot (the smallest such turn, or the closest one).
    fn hinge_twist(&self, i: usize, sb: &Quat, pb: &Vec3, d: &Vec3) -> Quat {
        let n = &self.nodes[i];
        let axis = n.axis.expect("hinge node");
        let par = &self.nodes[n.parent];
        let g = par.p - pb;
        let u0 = -(n.pre.inverse() * n.c);
        let (gl, ul) = (g.norm(), u0.norm());
        if gl < 1e-12 || ul < 1e-12 {
            return Quat::identity();
        }
        let g = g / gl;
        let want = axis.dot(&(u0 / ul));
        let gamma = cone_twist(d, &(sb * axis.into_inner()), &g, want);
        Quat::from_axis_angle(&na::Unit::new_unchecked(*d), gamma)
    }

    /// Backward step of segment `n` toward the new pose of its child segment, within the limit of
    /// the child's joint: the segment's new pivot and rotation.
    fn reach_child(&self, model: &Model, n: &Node, child: &Node) -> (Vec3, Quat) {
        let len = child.c.norm();
        let cur = n.s * child.c;
        let dir = direction_or(&(n.p - child.pb), &(-cur));
        let p0 = child.pb + dir * len;
        let joint = model.joint_at(child.cj.joint);
        let s = match child.axis {
            Some(axis) => {
                // S = S_child · rot(a, ψ) · pre⁻¹ with ψ = −θ (down) or θ (up).
                let mut fit = RotationFit::new();
                let w = child.sb.inverse() * (child.pb - p0);
                let u0 = child.pre.inverse() * child.c;
                fit.add(&u0, &w, 1.0);
                let psi = if len > 0.0 {
                    fit.hinge_angle(&axis)
                } else {
                    match child.cj.dir {
                        Direction::Down => -child.theta,
                        Direction::Up => child.theta,
                    }
                };
                let sign = if child.cj.dir == Direction::Down {
                    -1.0
                } else {
                    1.0
                };
                let theta = limit_angle(joint, sign * psi);
                child.sb * Quat::from_axis_angle(&axis, sign * theta) * child.pre.inverse()
            }
            None => {
                let s = rotation_between(&cur, &(child.pb - p0)) * n.s;
                let g = child.pre.inverse() * s.inverse() * child.sb;
                let rm = Self::g(child.cj.dir, &g);
                let rm = match joint.kind {
                    JointKind::Spherical => joint.limit.clamp_rotation(&rm),
                    _ => rm,
                };
                child.sb * Self::g(child.cj.dir, &rm).inverse() * child.pre.inverse()
            }
        };
        let s = renormalized(&s);
        (child.pb - s * child.c, s)
    }

    /// Forward pass from the base; writes the joint motions into `q`. With `stretch`, every
    /// segment turns toward `toward` instead of the backward-pass positions.
    fn forward(&mut self, model: &Model, problem: &Problem, q: &mut [Real], stretch: Option<Vec3>) {
        for i in 0..self.nodes.len() {
            let n = self.nodes[i];
            let (s_par, p_par) = if n.parent == NONE {
                (Quat::identity(), Vec3::zeros())
            } else {
                (self.nodes[n.parent].s, self.nodes[n.parent].p)
            };
            let p = p_par + s_par * n.c;
            let frame = s_par * n.pre;
            let g_cur = match n.axis {
                Some(axis) => Self::g(n.cj.dir, &Quat::from_axis_angle(&axis, n.theta)),
                None => Self::g(n.cj.dir, &n.rm),
            };
            let s_cur = frame * g_cur;
            // Pairs: where the segment's attachments are and where they should go.
            let mut fit = RotationFit::new();
            let mut mean = Mean::new();
            let mut orient = false;
            // When a child joint constrains twist (a hinge, a twist limit, a limit on the total
            // rotation angle, which includes the twist), the segment starts from its
            // backward-pass rotation, which that joint can follow; otherwise from where
            // it is, so that it keeps its twist.
            let mut k = n.first_child;
            let mut twist_matters = false;
            while k != NONE {
                let child = &self.nodes[k];
                twist_matters |= child.axis.is_some()
                    || matches!(
                        model.joint_at(child.cj.joint).limit,
                        crate::model::JointLimit::SwingTwist { .. }
                            | crate::model::JointLimit::RotationAngle { .. }
                    );
                k = child.next_sibling;
            }
            let from = if twist_matters && stretch.is_none() {
                n.sb
            } else {
                s_cur
            };
            let mut k = n.first_child;
            while k != NONE {
                let child = &self.nodes[k];
                let u = s_cur * child.c;
                let v = stretch.unwrap_or(child.pb) - p;
                if u.norm() > 0.0 {
                    fit.add(&u, &v, 1.0);
                    let uf = from * child.c;
                    mean.add(&(rotation_between(&uf, &v) * from), &Vec3::zeros());
                }
                k = child.next_sibling;
            }
            let mut e = n.first_eff;
            while e != NONE {
                let eff = self.effs[e];
                let goal = &problem.goals()[eff.goal];
                let target = stretch.or(goal.target.position());
                if let Some(t) = target {
                    let u = s_cur * eff.r;
                    if u.norm() > 0.0 {
                        let v = t - p;
                        let wp = goal.position_weight * goal.position_weight;
                        fit.add(&u, &v, wp);
                        let uf = from * eff.r;
                        mean.add(&(rotation_between(&uf, &v) * from), &Vec3::zeros());
                    }
                }
                if let (None, Some(rt)) = (stretch, goal.target.orientation()) {
                    let wo = goal.orientation_weight * goal.orientation_weight;
                    for a in 0..3 {
                        let axis = Vec3::ith(a, 1.0);
                        fit.add(&(s_cur * eff.rot * axis), &(rt * axis), 0.5 * wo);
                    }
                    orient = true;
                }
                e = eff.next;
            }
            let joint = model.joint_at(n.cj.joint);
            self.nodes[i].p = p;
            match n.axis {
                Some(axis) => {
                    let node = &mut self.nodes[i];
                    let phi = fit.hinge_angle(&(frame * axis.into_inner()));
                    let sign = if n.cj.dir == Direction::Down {
                        1.0
                    } else {
                        -1.0
                    };
                    let theta = set_coordinate(joint, q, n.theta + sign * phi);
                    node.theta = theta;
                    node.s = renormalized(
                        &(frame * Self::g(n.cj.dir, &Quat::from_axis_angle(&axis, theta))),
                    );
                }
                None => {
                    let s_new = if orient || mean.n == 0 {
                        fit.rotation() * s_cur
                    } else {
                        mean.rotation().unwrap_or(s_cur)
                    };
                    let node = &mut self.nodes[i];
                    let rm = Self::g(n.cj.dir, &(frame.inverse() * s_new));
                    let rm = set_ball_rotation(joint, q, &rm);
                    node.rm = rm;
                    node.s = renormalized(&(frame * Self::g(n.cj.dir, &rm)));
                }
            }
        }
    }

    fn record_points(&mut self) {
        self.points.clear();
        self.points
            .extend(self.nodes.iter().map(|n| (n.cj.joint, n.p)));
    }
}

/// The smallest turn `γ` about the unit axis `b` that puts the rotated vector `rot(b, γ) a` at the
/// angle with the unit direction `d` whose cosine is `want` (or as close as it gets).
fn cone_twist(b: &Vec3, a: &Vec3, d: &Vec3, want: Real) -> Real {
    // d · rot(b, γ) a = C + P cos γ + Q sin γ.
    let c = d.dot(b) * a.dot(b);
    let p = d.dot(a) - c;
    let q = d.dot(&b.cross(a));
    let rho = p.hypot(q);
    if rho < 1e-9 {
        return 0.0;
    }
    let phi = q.atan2(p);
    let off = ((want - c) / rho).clamp(-1.0, 1.0).acos();
    let g1 = crate::math::wrap_angle(phi + off);
    let g2 = crate::math::wrap_angle(phi - off);
    if g1.abs() <= g2.abs() { g1 } else { g2 }
}

/// Angle of a revolute joint within its limit (ranges clamped, unlimited angles wrapped).
fn limit_angle(joint: &crate::model::Joint, theta: Real) -> Real {
    match joint.limit {
        crate::model::JointLimit::Range { lower, upper } => theta.clamp(lower, upper),
        _ => crate::math::wrap_angle(theta),
    }
}

/// `r` brought back to unit length. The passes build each segment's rotation from the one before
/// it (and the backward pass through inverses, which assume unit length): without this the
/// rounding in the length compounds along the chain, by a factor of about three per segment, and
/// overflows to NaN some 35 segments down a long chain.
fn renormalized(r: &Quat) -> Quat {
    Quat::new_normalize(r.into_inner())
}

/// The unit direction of `v`, or of `fallback` when `v` is zero (or the x axis when both are).
fn direction_or(v: &Vec3, fallback: &Vec3) -> Vec3 {
    let n = v.norm();
    if n > 1e-300 && n.is_finite() {
        return v / n;
    }
    let m = fallback.norm();
    if m > 1e-300 && m.is_finite() {
        fallback / m
    } else {
        Vec3::x()
    }
}

impl Solver for Fabrik {
    fn solve(
        &mut self,
        model: &Model,
        problem: &Problem,
        ws: &mut Workspace,
        q: &mut [Real],
    ) -> Result<SolveReport, SolveError> {
        let start = Instant::now();
        problem.validate_for("fabrik", model, ws, q)?;
        self.build(model, problem)?;
        let opts = &problem.options;
        fk_trusted(model, q, ws);
        let world_from_base = ws.frame_pose_at(model, problem.base());
        start_within_limits(model, problem, ws, q, &world_from_base);
        self.init(model, problem, ws, q);
        let anchor_chain = problem.chains().iter().find(|c| c.anchor.is_some());
        // A single position target beyond reach: stretch toward it.
        let stretch = match (problem.goals(), problem.beyond_reach_at(ws)) {
            ([goal], true) => goal.target.position(),
            _ => None,
        };
        let (pe, oe, cost) = problem.start_errors_at(model, ws)?;
        self.best.reset(q, cost);
        self.best.reserve_window(opts.stall_window);
        self.record_points();
        let mut iterations = 0;
        let mut stop = Status::MaxIterations;
        let mut run = !problem.converged(pe, oe);
        if run && stretch.is_none() && self.points_only(model, problem) {
            let (s, n, err) = self.solve_points(model, problem, q, start);
            iterations = n;
            // The passes met the tolerance but the rotations built from them miss it by rounding:
            // the segment passes go on from there.
            run = s == Status::Converged && !problem.converged(err, 0.0);
            if !run {
                stop = s;
            }
        }
        if run {
            while iterations < opts.max_iterations {
                iterations += 1;
                let cones = !problem.limits.cones().is_empty();
                if cones {
                    self.prev.clear();
                    self.prev.extend_from_slice(q);
                }
                if stretch.is_none() {
                    self.backward(model, problem);
                }
                self.forward(model, problem, q, stretch);
                // The cones, softly against the pose before the pass (the passes' own points
                // then differ from the pose: the pivots are taken from it).
                let projected = cones
                    && problem
                        .limits
                        .project_cones(model, &self.prev, q, problem.dofs());
                fk_trusted(model, q, ws);
                if let Some(c) = anchor_chain {
                    reanchor(model, q, ws, c, &world_from_base);
                }
                let errors = problem.errors_at(model, ws);
                if errors.2 < self.best.cost {
                    self.record_points();
                    if projected {
                        for (j, p) in &mut self.points {
                            *p = ws.joint_pose_at(*j).translation.vector;
                        }
                    }
                }
                if let Some(s) = iteration_end(&mut self.best, problem, q, errors, start) {
                    stop = s;
                    break;
                }
            }
        }
        Ok(finish(
            model, problem, ws, q, &self.best, stop, iterations, start,
        ))
    }
}
