//! The per-frame solve: one problem built once, each frame warm-started from the previous one.

use super::mapping::KeyBody;
use super::plan::Plan;
use super::{RetargetError, RetargetOptions, Target};
use crate::humanoid::Side;
use crate::kinematics::{Workspace, fk_trusted};
use crate::limit::VelocitySource;
use crate::math::{Iso3, Real, Vec3};
use crate::solver::{Differential, Problem, SolveOptions, Solver, StepRule};
use crate::task::goal::{Goal, Target as Tgt};
use crate::task::{AnyTask, Damping};

/// One stage of a frame's solve: a problem over some of the degrees of freedom, its damping
/// task and its engine.
struct Stage {
    problem: Problem,
    solver: Differential,
    iterations: usize,
}

impl Stage {
    fn new(
        m: &crate::model::Model,
        base: crate::model::FrameId,
        hold: crate::model::BaseHold,
        goals: Vec<Goal>,
        rest: &[Real],
        damping: Real,
        tolerance: Real,
        iterations: usize,
        clearance: Option<(
            crate::collision::CapsuleSet,
            Vec<crate::model::FrameId>,
            crate::collision::ClearanceOptions,
            Option<crate::collision::HardPairs>,
        )>,
    ) -> Result<Stage, RetargetError> {
        let options = SolveOptions {
            position_tolerance: tolerance,
            orientation_tolerance: 1e-5,
            max_iterations: iterations,
            stall_window: 2,
            stall_ratio: 1e-3,
            ..SolveOptions::default()
        };
        let mut problem = Problem::with_base_hold(m, base, goals, options, hold)?;
        problem.add_task(m, Damping::new(m, rest, damping).map_err(bad_task)?)?;
        if let Some((set, feet, opts, hard)) = clearance {
            let err = |e: crate::collision::CollisionError| RetargetError::Collision(e.to_string());
            let c = crate::collision::Clearance::new(m, &problem, &set, &feet, opts)
                .and_then(|c| c.with_hard_pairs(hard))
                .map_err(err)?;
            problem.add_task(m, AnyTask::Other(std::sync::Arc::new(c)))?;
        }
        let mut solver = Differential::new(StepRule::LevenbergMarquardt { lambda0: 1e-3 });
        solver.escapes = 0;
        solver.task_tolerance = Real::INFINITY;
        Ok(Stage {
            problem,
            solver,
            iterations,
        })
    }

    fn solve(
        &mut self,
        m: &crate::model::Model,
        ws: &mut Workspace,
        prev: &[Real],
        q: &mut [Real],
    ) -> Result<usize, RetargetError> {
        if let Some(AnyTask::Damping(d)) = self.problem.task_mut(0) {
            d.set_previous(prev).map_err(bad_task)?;
        }
        Ok(self.solver.solve(m, &self.problem, ws, q)?.iterations)
    }

    /// Whether the stage's goals are met (kinematics current).
    fn converged(&self, m: &crate::model::Model, ws: &Workspace) -> bool {
        let (pe, oe, _) = self.problem.errors_at(m, ws);
        self.problem.converged(pe, oe)
    }

    fn set_iterations(&mut self, factor: usize) {
        self.problem.options.max_iterations = self.iterations.saturating_mul(factor);
    }

    fn set_velocity(&mut self, m: &crate::model::Model, dt: Real) -> Result<(), RetargetError> {
        self.problem
            .limits
            .set_velocity(m, dt, VelocitySource::Model)
            .map_err(|e| RetargetError::BadOption {
                name: "fps",
                what: e.to_string(),
            })
    }
}

/// The solver of every frame of a retarget, sized once. The priorities are strict and solved in
/// two stages: the pelvis and feet (priority 0) depend only on the floating base and the legs,
/// so the torso, arms and head (priority 1) act on the other joints, the null space of the
/// first stage; the first stage is solved, then the second with the pelvis held where the first
/// put it. Knees join the first stage (weighted low) only when a leg has more than the six
/// degrees of freedom the foot's pose takes. Each stage is one problem of the engine with
/// configuration and velocity limits and damping toward the previous frame.
pub struct FrameSolver<'t> {
    target: &'t Target,
    legs: Stage,
    upper: Stage,
    ws: Workspace,
    velocity: bool,
    dt: Real,
    /// (stage: 0 legs / 1 upper, goal index) of each secondary target of the plan; `None` for a
    /// body left out.
    secondary: Vec<Option<(usize, usize)>>,
    prev: Vec<Real>,
    /// Whether each frame's solve hit a sole below the ground and was raised and solved again
    /// (the last solve of the frame, after [`FrameSolver::run`]'s second pass).
    pub raised: Vec<bool>,
    /// Frames where a sole was still below the ground after that, and the whole robot was lifted
    /// by the depth.
    pub root_lifts: usize,
    /// Iterations over the whole clip.
    pub total_iterations: usize,
    /// Frames where a stage accepted no step although its goals were not met (legs, upper
    /// body).
    pub stuck: [usize; 2],
    /// The configuration after the first stage of the current frame.
    legs_done: Vec<Real>,
    /// Half-width of the window over which the pelvis' lag is settled [frames] (0: no second
    /// pass).
    settle: usize,
    /// Frames the second pass solved again and kept.
    pub settled: usize,
}

impl<'t> FrameSolver<'t> {
    /// Builds the problems for `target` and `plan` (targets at the first frame).
    pub fn new(
        target: &'t Target,
        plan: &Plan,
        opts: &RetargetOptions,
        fps: Real,
    ) -> Result<FrameSolver<'t>, RetargetError> {
        target.check_plan(plan)?;
        let m = &target.model;
        let map = &target.map;
        let leg = plan.segments.1.leg.max(1e-9);
        let wp = 1.0 / leg;
        let mut legs = vec![
            Goal::new(map.frame(KeyBody::Pelvis), Tgt::Pose(plan.pelvis[0])),
            Goal::new(
                map.frame(KeyBody::Ankle(Side::Left)),
                Tgt::Pose(plan.feet[0][0]),
            ),
            Goal::new(
                map.frame(KeyBody::Ankle(Side::Right)),
                Tgt::Pose(plan.feet[1][0]),
            ),
        ];
        // A planted foot weighs more than the pelvis: when a leg cannot reach, the pelvis gives
        // way rather than a planted foot. The feet's weights of each frame follow the plan's
        // hold (`set_frame`).
        legs[0].position_weight = PELVIS_WEIGHT.0 * wp;
        legs[0].orientation_weight = PELVIS_WEIGHT.1;
        for g in &mut legs[1..3] {
            g.position_weight = HELD_FOOT.0 * wp;
            g.orientation_weight = HELD_FOOT.1;
        }
        let mut torso = Goal::new(map.frame(KeyBody::Torso), Tgt::Orientation(plan.torso[0]));
        torso.orientation_weight = 0.5;
        let mut upper = vec![torso];
        // Degrees of freedom from the pelvis to each ankle.
        let leg_dofs = |s: Side| -> usize {
            crate::model::Chain::new(m, map.frame(KeyBody::Pelvis), map.frame(KeyBody::Ankle(s)))
                .map(|c| {
                    c.joints
                        .iter()
                        .map(|cj| m.joint_at(cj.joint).kind.nv())
                        .sum()
                })
                .unwrap_or(0)
        };
        let mut secondary = Vec::new();
        for (k, pos) in &plan.secondary {
            let mut g = Goal::new(map.frame(*k), Tgt::Position(pos[0]));
            g.position_weight = wp
                * match k {
                    KeyBody::Wrist(_) => 1.0,
                    KeyBody::Elbow(_) => 0.5,
                    _ => 0.3,
                };
            match k {
                KeyBody::Knee(s) => {
                    if leg_dofs(*s) > 6 {
                        g.position_weight *= 0.1;
                        secondary.push(Some((0, legs.len())));
                        legs.push(g);
                    } else {
                        secondary.push(None);
                    }
                }
                _ => {
                    secondary.push(Some((1, upper.len())));
                    upper.push(g);
                }
            }
        }
        let rest = target.rest.clone();
        let (legs_clear, upper_clear) = match &target.capsules {
            Some(set) => {
                let (a, b) = split_pairs(target, set);
                let feet: Vec<_> = Side::BOTH
                    .into_iter()
                    .map(|s| map.frame(KeyBody::Ankle(s)))
                    .filter(|&f| set.on_frame(f).next().is_some())
                    .collect();
                let hard = opts
                    .hard_self_collision
                    .then_some(crate::collision::HardPairs {
                        near: HARD_NEAR * leg,
                        buffer: HARD_BUFFER * leg,
                    });
                let o = crate::collision::ClearanceOptions {
                    pair_margin: 0.01 * leg,
                    // Below the planted soles' height (2e-4 leg lengths): the rows wake only
                    // for a foot that dips toward the ground.
                    ground_margin: 1e-4 * leg,
                    ground: plan.ground,
                    up: target.up,
                    // 20 times the wrist goal's weight: with the hard constraints holding zero,
                    // the rows are a soft margin and need not be stiff. Stiff rows (200 times)
                    // froze the upper body: a row the step wakes (a pair crossing the margin)
                    // has no curvature in the Gauss-Newton model of the step, only in the true
                    // cost (w^2 beyond the margin), so every step of the stage's few iterations
                    // was rejected.
                    weight: 20.0 * wp,
                    priority: 0,
                    max_active: 12,
                };
                (Some((a, feet, o, hard)), Some((b, Vec::new(), o, hard)))
            }
            None => (None, None),
        };
        let legs = Stage::new(
            m,
            target.world,
            crate::model::BaseHold::Pose,
            legs,
            &rest,
            opts.damping,
            1e-5 * leg,
            opts.iterations,
            legs_clear,
        )?;
        let upper = Stage::new(
            m,
            map.frame(KeyBody::Pelvis),
            crate::model::BaseHold::Pose,
            upper,
            &rest,
            opts.damping * 3.0,
            1e-5 * leg,
            opts.iterations.div_ceil(2),
            upper_clear,
        )?;
        Ok(FrameSolver {
            target,
            legs,
            upper,
            ws: Workspace::new(m),
            velocity: opts.velocity_limits,
            dt: 1.0 / fps,
            secondary,
            legs_done: rest.clone(),
            prev: rest,
            raised: vec![false; plan.n],
            settle: (opts.settle * fps).round() as usize,
            settled: 0,
            root_lifts: 0,
            total_iterations: 0,
            stuck: [0; 2],
        })
    }

    fn set_frame(&mut self, plan: &Plan, f: usize, lift: [Real; 2]) -> Result<(), RetargetError> {
        let up = self.target.up;
        let wp = 1.0 / plan.segments.1.leg.max(1e-9);
        let p = &mut self.legs.problem;
        p.set_target(0, Tgt::Pose(plan.pelvis[f]))?;
        for s in 0..2 {
            let mut x = plan.feet[s][f];
            x.translation.vector += up * lift[s];
            p.set_target(1 + s, Tgt::Pose(x))?;
            let (pos, rot) = foot_weights(plan.hold[s][f]);
            p.set_weights(1 + s, pos * wp, rot)?;
        }
        self.upper
            .problem
            .set_target(0, Tgt::Orientation(plan.torso[f]))?;
        for (i, (_, pos)) in plan.secondary.iter().enumerate() {
            if let Some((stage, g)) = self.secondary[i] {
                let st = if stage == 0 {
                    &mut self.legs
                } else {
                    &mut self.upper
                };
                st.problem.set_target(g, Tgt::Position(pos[f]))?;
            }
        }
        Ok(())
    }

    /// How far the lowest sole point of each foot is below the ground (0 when above) at the
    /// current forward kinematics.
    fn below_ground(&self, ground: Real) -> [Real; 2] {
        let m = &self.target.model;
        Side::BOTH.map(|s| {
            let x = self
                .ws
                .frame_pose_at(m, self.target.map.frame(KeyBody::Ankle(s)));
            sole_height(&x, &self.target.soles[s as usize], &self.target.up, ground)
                .min(0.0)
                .abs()
        })
    }

    /// Solves every frame of `plan`, then solves again the frames where the pelvis' lag is
    /// settled ([`super::settle`]); the configurations, one per frame.
    pub fn run(&mut self, plan: &Plan) -> Result<Vec<Vec<Real>>, RetargetError> {
        let mut out = Vec::with_capacity(plan.n);
        let mut q = self.target.rest.clone();
        self.check_frame(plan, 0, &q)?;
        self.start_at(plan, &mut q);
        for f in 0..plan.n {
            self.frame_at(plan, f, &mut q)?;
            out.push(q.clone());
        }
        if self.settle > 0 && plan.n > 1 {
            self.settle(plan, &mut out)?;
        }
        Ok(out)
    }

    /// The second pass, on a clip whose pelvis catches up by more than the position dead zone
    /// ([`super::settle::DEAD_ZONE`]) in some frame: the pelvis targets moved by the settled lag
    /// of `frames`, and every frame
    /// from the first whose target moved to the clip's end solved again, from the frame before
    /// it. (A solve warm-started from another pose keeps to its own branch of the redundant
    /// joints, so a run solved again does not meet the first pass' frames again; it runs to the
    /// end.) Kept only when it makes the pelvis' largest catch-up smaller and lets no planted
    /// foot slide more than the first pass did, or than [`SLIDE_FREE`].
    fn settle(&mut self, plan: &Plan, frames: &mut [Vec<Real>]) -> Result<(), RetargetError> {
        let leg = plan.segments.1.leg;
        let first = self.bodies(frames);
        // No pop: the pelvis never catches up by more than the dead zone in one frame.
        if quality(plan, &self.target.up, 0, &first).1 <= super::settle::DEAD_ZONE.0 * leg {
            return Ok(());
        }
        let achieved: Vec<Iso3> = first.iter().map(|b| b.0).collect();
        let (targets, moved) =
            super::settle::settled_targets(&plan.pelvis, &achieved, leg, self.settle);
        let Some(start) = moved.iter().position(|&x| x) else {
            return Ok(());
        };
        let mut again = plan.clone();
        again.pelvis = targets;
        let mut q = self.target.rest.clone();
        if start == 0 {
            self.start_at(&again, &mut q);
        } else {
            q.copy_from_slice(&frames[start - 1]);
            self.prev.copy_from_slice(&q);
        }
        let raised = self.raised.clone();
        let mut window = Vec::with_capacity(plan.n - start);
        for f in start..plan.n {
            self.frame_at(&again, f, &mut q)?;
            window.push(q.clone());
        }
        // Both passes measured from the frame before the run (the first pass' own).
        let from = start.saturating_sub(1);
        let mut second = first[from..start].to_vec();
        second.extend(self.bodies(&window));
        let (slide, catch_up) = quality(plan, &self.target.up, from, &second);
        let (slide0, catch_up0) = quality(plan, &self.target.up, from, &first[from..]);
        if catch_up < catch_up0 && slide <= slide0.max(SLIDE_FREE * leg) {
            for (k, w) in window.iter().enumerate() {
                frames[start + k].copy_from_slice(w);
            }
            self.settled = window.len();
        } else {
            self.raised = raised;
        }
        Ok(())
    }

    /// The pelvis pose and the ankles' positions of each configuration.
    fn bodies(&mut self, frames: &[Vec<Real>]) -> Vec<(Iso3, [Vec3; 2])> {
        let m = &self.target.model;
        let map = &self.target.map;
        frames
            .iter()
            .map(|q| {
                fk_trusted(m, q, &mut self.ws);
                (
                    self.ws.frame_pose_at(m, map.frame(KeyBody::Pelvis)),
                    Side::BOTH.map(|s| self.ws.frame_position_at(m, map.frame(KeyBody::Ankle(s)))),
                )
            })
            .collect()
    }

    /// The first frame's start: the rest pose with the root on the pelvis target.
    pub fn start(&mut self, plan: &Plan, q: &mut [Real]) -> Result<(), RetargetError> {
        self.check_frame(plan, 0, q)?;
        self.start_at(plan, q);
        Ok(())
    }

    /// Checks that frame `f` of `plan` can be solved into `q`: a plan of the solver's length
    /// whose targets are the target's, `f` within it, `q` of the model's length.
    fn check_frame(&self, plan: &Plan, f: usize, q: &[Real]) -> Result<(), RetargetError> {
        self.target.model.check_q(q)?;
        if plan.n != self.raised.len() {
            return Err(RetargetError::BadOption {
                name: "plan",
                what: format!(
                    "{} frames, but the solver was built for {}",
                    plan.n,
                    self.raised.len()
                ),
            });
        }
        if f >= plan.n {
            return Err(RetargetError::FrameOutOfRange {
                frame: f,
                frames: plan.n,
            });
        }
        // The target's map and rest pose were checked when the solver was built.
        plan.check_lengths()
    }

    /// [`FrameSolver::start`] of a checked plan and configuration.
    fn start_at(&mut self, plan: &Plan, q: &mut [Real]) {
        let m = &self.target.model;
        q.copy_from_slice(&self.target.rest);
        fk_trusted(m, q, &mut self.ws);
        if let Some(r) = self.target.root_joint() {
            let j = &m.joints()[r];
            let x_root = *self.ws.joint_pose_at(crate::model::JointId(r));
            let x_pelvis = self
                .ws
                .frame_pose_at(m, self.target.map.frame(KeyBody::Pelvis));
            let root = plan.pelvis[0] * (x_root.inverse() * x_pelvis).inverse();
            let i = j.q_index;
            q[i..i + 3].copy_from_slice(root.translation.vector.as_slice());
            let c = root.rotation.coords;
            // A free joint's rotation is stored x, y, z, w.
            q[i + 3..i + 7].copy_from_slice(&[c.x, c.y, c.z, c.w]);
        }
        self.prev.copy_from_slice(q);
        // The first frame has no previous one: ten times the iterations, no velocity limits.
        self.legs.set_iterations(10);
        self.upper.set_iterations(10);
        self.legs.problem.limits.clear_velocity();
        self.upper.problem.limits.clear_velocity();
    }

    /// Solves frame `f` from the previous frame's solution in `q` (after [`FrameSolver::start`]
    /// for frame 0), in place. Allocates nothing, except in a step that a hard self-collision
    /// constraint bounds (the QP solver's own buffers).
    pub fn frame(&mut self, plan: &Plan, f: usize, q: &mut [Real]) -> Result<(), RetargetError> {
        self.check_frame(plan, f, q)?;
        self.frame_at(plan, f, q)
    }

    /// [`FrameSolver::frame`] of a checked plan, frame and configuration.
    fn frame_at(&mut self, plan: &Plan, f: usize, q: &mut [Real]) -> Result<(), RetargetError> {
        let m = &self.target.model;
        // Self-collision: each stage's near capsule pairs are hard constraints of its steps
        // (with hard_self_collision), so neither stage leaves a pair overlapping.
        self.solve_legs(plan, f, q)?;
        if q == self.prev.as_slice() && !self.legs.converged(m, &self.ws) {
            self.stuck[0] += 1;
        }
        self.legs_done.copy_from_slice(q);
        self.total_iterations += self.upper.solve(m, &mut self.ws, &self.prev, q)?;
        fk_trusted(m, q, &mut self.ws);
        if q == self.legs_done.as_slice() && !self.upper.converged(m, &self.ws) {
            self.stuck[1] += 1;
        }
        if f == 0 {
            self.legs.set_iterations(1);
            self.upper.set_iterations(1);
            if self.velocity && m.joints().iter().any(|j| j.velocity_limit.is_some()) {
                self.legs.set_velocity(m, self.dt)?;
                self.upper.set_velocity(m, self.dt)?;
            }
        }
        self.prev.copy_from_slice(q);
        Ok(())
    }

    /// The first stage of frame `f` from the previous frame: the legs' solve, soles below the
    /// ground raised and solved again, then the whole robot lifted by what remains.
    fn solve_legs(&mut self, plan: &Plan, f: usize, q: &mut [Real]) -> Result<(), RetargetError> {
        let m = &self.target.model;
        let mut lift = [0.0; 2];
        if let Some(r) = self.raised.get_mut(f) {
            *r = false;
        }
        for round in 0..4 {
            q.copy_from_slice(&self.prev);
            self.set_frame(plan, f, lift)?;
            self.total_iterations += self.legs.solve(m, &mut self.ws, &self.prev, q)?;
            fk_trusted(m, q, &mut self.ws);
            let below = self.below_ground(plan.ground);
            if below.iter().all(|&b| b <= 0.0) || round == 3 {
                break;
            }
            if let Some(r) = self.raised.get_mut(f) {
                *r = true;
            }
            for s in 0..2 {
                if below[s] > 0.0 {
                    lift[s] += 1.5 * below[s] + 2e-5 * plan.segments.1.leg;
                }
            }
        }
        // What the lifted targets could not clear (a foot the limits or the other goals hold
        // down): the whole robot goes up by it, so no sole is ever below the ground. The
        // planted feet move only vertically, and by no more than that depth.
        let worst = self
            .below_ground(plan.ground)
            .into_iter()
            .fold(0.0, Real::max);
        if worst > 0.0
            && let Some(r) = self.target.root_joint()
        {
            let i = m.joints()[r].q_index;
            let up = self.target.up * (worst + 1e-9 * plan.segments.1.leg);
            for k in 0..3 {
                q[i + k] += up[k];
            }
            fk_trusted(m, q, &mut self.ws);
            self.root_lifts += 1;
        }
        Ok(())
    }
}

/// Over consecutive frames `from..` of `plan` with their bodies ([`FrameSolver::bodies`]): the
/// largest horizontal slide of a planted foot from one frame to the next (`up`: the target's
/// up), and the largest change of the pelvis' lag behind the plan's target (its catch-up).
fn quality(plan: &Plan, up: &Vec3, from: usize, bodies: &[(Iso3, [Vec3; 2])]) -> (Real, Real) {
    let (mut slide, mut catch_up): (Real, Real) = (0.0, 0.0);
    let lag = |k: usize| bodies[k].0.translation.vector - plan.pelvis[from + k].translation.vector;
    for k in 1..bodies.len() {
        let f = from + k;
        catch_up = catch_up.max((lag(k) - lag(k - 1)).norm());
        for s in 0..2 {
            if plan.planted[s][f] && plan.planted[s][f - 1] {
                let d = bodies[k].1[s] - bodies[k - 1].1[s];
                slide = slide.max((d - up * up.dot(&d)).norm());
            }
        }
    }
    (slide, catch_up)
}

/// A planted foot's slide per frame that the second pass may cause where the first pass had
/// less [leg lengths]: 7.5e-4, 0.5 mm on the G1, half the 1 mm bound the retarget keeps.
const SLIDE_FREE: Real = 7.5e-4;

/// The pelvis goal's weights: position (per leg length) and orientation.
const PELVIS_WEIGHT: (Real, Real) = (1.0, 0.2);
/// A planted foot's weights: far above the pelvis', so that a planted foot does not slide.
const HELD_FOOT: (Real, Real) = (500.0, 20.0);
/// A foot's weights in mid-swing. The position keeps the planted weight (a swinging foot
/// follows its target, and the ground and the other foot are not crossed). The orientation
/// drops to the pelvis' own: a swing foot turned beyond what the ankle's limits allow (toes
/// pointed in a kick) otherwise tilted the pelvis by up to 0.9 rad to give the foot its turn,
/// and released it in a few frames when the foot came back (the pops of the 120 fps clips).
const SWING_FOOT: (Real, Real) = (500.0, 0.2);

/// The weights (position per leg length, orientation) of a foot held by `hold` (1 planted, 0
/// in mid-swing; [`Plan::hold`]): geometric between the swing's and the planted foot's.
fn foot_weights(hold: Real) -> (Real, Real) {
    let mix = |a: Real, b: Real| a * (b / a).powf(hold.clamp(0.0, 1.0));
    (
        mix(SWING_FOOT.0, HELD_FOOT.0),
        mix(SWING_FOOT.1, HELD_FOOT.1),
    )
}

/// Capsule pairs closer than this (times the leg length) enter a stage's steps as hard
/// constraints: half the penalty rows' margin (0.01), so that the rows keep most pairs out of
/// it and most steps are the box step alone.
const HARD_NEAR: Real = 0.005;
/// The linearised distance of a hard pair is held this far (times the leg length) above zero.
const HARD_BUFFER: Real = 0.001;

/// The capsule pairs of each stage: those the first stage (root and legs) can move apart, a leg
/// capsule against anything but an arm (an arm held where the previous frame left it would
/// block a planted leg); and those of the second (waist and arms), an arm or torso capsule
/// against anything (an arm the legs moved into starts the second stage overlapping and is
/// pushed out by its hard constraints).
fn split_pairs(
    target: &Target,
    set: &crate::collision::CapsuleSet,
) -> (crate::collision::CapsuleSet, crate::collision::CapsuleSet) {
    let m = &target.model;
    let below = |k: KeyBody, f: crate::model::FrameId| -> bool {
        match (m.frame_at(target.map.frame(k)).joint, m.frame_at(f).joint) {
            (Some(a), Some(b)) => m.is_ancestor_or_self_at(a, b),
            _ => false,
        }
    };
    let part = |f: crate::model::FrameId| -> u8 {
        if Side::BOTH.iter().any(|&s| below(KeyBody::Shoulder(s), f)) {
            2 // an arm
        } else if Side::BOTH.iter().any(|&s| below(KeyBody::Hip(s), f)) {
            1 // a leg
        } else if below(KeyBody::Torso, f) {
            3 // the torso and head
        } else {
            0 // the pelvis
        }
    };
    let (mut a, mut b) = (set.clone(), set.clone());
    a.pairs.clear();
    b.pairs.clear();
    for &(i, j) in &set.pairs {
        let (pi, pj) = (part(set.capsules[i].frame), part(set.capsules[j].frame));
        if (pi == 1 || pj == 1) && pi != 2 && pj != 2 {
            a.pairs.push((i, j));
        }
        if pi >= 2 || pj >= 2 {
            b.pairs.push((i, j));
        }
    }
    (a, b)
}

/// Height of the lowest sole sphere of a foot at pose `x` above the ground [model units].
pub fn sole_height(x: &Iso3, soles: &[(Vec3, Real)], up: &Vec3, ground: Real) -> Real {
    soles
        .iter()
        .map(|(p, r)| (x * nalgebra::Point3::from(*p)).coords.dot(up) - r - ground)
        .fold(Real::INFINITY, Real::min)
}

fn bad_task(e: crate::task::PullError) -> RetargetError {
    RetargetError::BadOption {
        name: "damping",
        what: e.to_string(),
    }
}
