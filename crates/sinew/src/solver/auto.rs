//! Solver policy: which solver serves a problem ([`Auto`]), and a pose prior first, then the
//! goals ([`PriorThenGoals`](crate::prior::PriorThenGoals)). The command line (`sinew solve --method auto`, `--prior`) and the
//! viewer (its `auto` and `prior` methods) both run these.
//!
//! # What [`Auto`] chooses
//!
//! On the first solve of a problem (and again whenever the goals' frames, their kinds, the
//! chains or the model change) it looks at the problem once:
//!
//! 1. **two-bone** ([`TwoBone`]) for one position goal on a limb of two bones: a chain of exactly
//!    two moving joints, or of three whose last one sits at the effector's origin (shoulder,
//!    elbow and wrist to the wrist: the wrist only turns the end);
//! 2. **arm** ([`ArmSolver`]) for one pose goal on a serial chain of one-DOF joints (revolute
//!    or prismatic, running down from the base, at most [`MAX_ARM_DOF`]);
//! 3. otherwise **Levenberg-Marquardt** ([`Differential::lm`]): with a posture pull (toward the
//!    rest pose, gain [`Auto::posture_gain`], in the goals' null space) when some chain joint is
//!    a ball joint (a character), plain for chains of one-DOF joints only (a robot).
//!
//! # Fallback
//!
//! Two-bone and arm are each followed by the Levenberg-Marquardt rule of 3 for the same chains
//! (with the posture pull when a chain has a ball joint). The fallback runs, from the same start
//! pose, when the first choice
//!
//! - refuses the problem ([`SolveError::Unsupported`]: two-bone on a chain running up through the
//!   hierarchy or with a joint of the wrong kind, the arm solver on such a chain), or
//! - ends [`Status::Stalled`], [`Status::MaxIterations`] or [`Status::TimedOut`] (joint limits
//!   in the way of two-bone, the arm solver's restarts out of time).
//!
//! A first choice that ends [`Status::Converged`] or [`Status::Unreachable`] (the target lies out
//! of the chain's reach: every solver moves the same joints, so none would do better) is kept
//! without a fallback. After a fallback that ran, the pose kept is the fallback's when it
//! converged, or when it is closer by more than the tolerance in one error (position or
//! orientation, the problem's tolerances) and not farther by more than the tolerance in the
//! other; else the first choice's. [`Auto::used`] names the solver whose pose was kept, and the
//! report's `iterations` and `time` count every solver that ran. Each solver that runs gets the
//! problem's own iteration limit and time budget.
//!
//! No heap allocation per solve after the first solve on a problem: the solvers are fields,
//! made when first needed, the start pose is kept in a reused buffer, and a refusal is
//! remembered for the problem (refusals depend on its structure only), so that later solves go
//! straight to the fallback without making the refusal's message again.

use super::analytic::TwoBone;
use super::arm::{ArmOptions, ArmSolver, MAX_ARM_DOF};
use super::{
    Differential, Problem, Secondary, SolveError, SolveOptions, SolveReport, Solver, Status,
};
use crate::kinematics::{KinematicsError, Workspace, fk_trusted};
use crate::math::Real;
use crate::model::{Chain, Direction, FrameId, JointKind, Model};
use crate::task::goal::Target;
use std::time::Instant;

/// A solver [`Auto`] can run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum AutoChoice {
    /// Analytic two-bone IK ([`TwoBone`]).
    TwoBone,
    /// The robot-arm pose solver ([`ArmSolver`]).
    Arm,
    /// Levenberg-Marquardt ([`Differential::lm`]), for chains of one-DOF joints.
    Lm,
    /// Levenberg-Marquardt with the posture pull toward the rest pose, for chains with a ball
    /// joint.
    LmPosture,
}

impl AutoChoice {
    /// The method name of the command line and the viewer: `two-bone`, `arm`, `lm` (with or
    /// without the posture pull).
    pub fn name(self) -> &'static str {
        match self {
            AutoChoice::TwoBone => "two-bone",
            AutoChoice::Arm => "arm",
            AutoChoice::Lm | AutoChoice::LmPosture => "lm",
        }
    }
    /// True when the choice pulls toward the rest pose in the goals' null space.
    pub fn pulls_posture(self) -> bool {
        self == AutoChoice::LmPosture
    }
}

/// What the choice was made for: the model, the base, each goal's frame and target kind, and
/// the chains.
#[derive(Clone, Debug, Default)]
struct Key {
    model: String,
    nq: usize,
    nv: usize,
    base: Option<FrameId>,
    goals: Vec<(FrameId, u8)>,
    chains: Vec<Chain>,
    engine: bool,
}

fn target_kind(t: &Target) -> u8 {
    match t {
        Target::Position(_) => 0,
        Target::Orientation(_) => 1,
        Target::Pose(_) => 2,
        Target::Aim { .. } => 3,
    }
}

impl Key {
    fn fits(&self, model: &Model, problem: &Problem) -> bool {
        self.base == Some(problem.base())
            && self.nq == model.nq()
            && self.nv == model.nv()
            && self.model == model.name()
            && self.goals.len() == problem.goals().len()
            && self
                .goals
                .iter()
                .zip(problem.goals())
                .all(|(&(f, k), g)| f == g.frame && k == target_kind(&g.target))
            && self.chains.as_slice() == problem.chains()
            && self.engine == problem.needs_engine()
    }
}

/// Chooses the solver for a problem, falls back when it cannot serve, and says which ran (see
/// the [module docs](self)).
#[derive(Debug)]
pub struct Auto {
    /// Gain of the posture pull of the character rule [1/iteration] (default 0.1).
    pub posture_gain: Real,
    /// Options of the arm solver (default [`ArmOptions::default`]: a 5 ms budget, used when the
    /// problem has no time budget of its own).
    pub arm_options: ArmOptions,
    key: Key,
    order: (AutoChoice, Option<AutoChoice>),
    /// The first choice refused this problem (refusals depend only on what the key holds), so
    /// later solves go straight to the fallback.
    refused: bool,
    used: Option<AutoChoice>,
    fell_back: bool,
    two_bone: Option<TwoBone>,
    arm: Option<ArmSolver>,
    lm: Option<Differential>,
    lm_posture: Option<Differential>,
    start: Vec<Real>,
    kept: Vec<Real>,
}

impl Default for Auto {
    fn default() -> Self {
        Self::new()
    }
}

impl Auto {
    /// The policy with its defaults; nothing is chosen before the first solve.
    pub fn new() -> Self {
        Auto {
            posture_gain: 0.1,
            arm_options: ArmOptions::default(),
            key: Key::default(),
            order: (AutoChoice::Lm, None),
            refused: false,
            used: None,
            fell_back: false,
            two_bone: None,
            arm: None,
            lm: None,
            lm_posture: None,
            start: Vec::new(),
            kept: Vec::new(),
        }
    }

    /// The solver whose pose the last solve kept (`None` before a solve, or after one that
    /// failed).
    pub fn used(&self) -> Option<AutoChoice> {
        self.used
    }

    /// True when the last solve ran the fallback (after a refusal, or after a first choice that
    /// did not converge); [`Auto::used`] says whose pose was kept.
    pub fn fell_back(&self) -> bool {
        self.fell_back
    }

    /// The first choice and its fallback for `problem`, with `ws` holding forward kinematics of
    /// a pose of `model` (the tests that need it are rigid, so any pose serves). A workspace of
    /// another model ([`KinematicsError::Workspace`]) or a problem whose goal frames, chain
    /// joints or degrees of freedom are not `model`'s ([`KinematicsError::Model`]: a problem
    /// made for another model) is refused, by the check [`Solver::solve`] makes too.
    pub fn choose(
        model: &Model,
        problem: &Problem,
        ws: &Workspace,
    ) -> Result<(AutoChoice, Option<AutoChoice>), KinematicsError> {
        problem.check_fk(model, ws)?;
        Ok(Self::choose_at(model, problem, ws))
    }

    /// [`Auto::choose`] for a problem and workspace of `model`.
    fn choose_at(
        model: &Model,
        problem: &Problem,
        ws: &Workspace,
    ) -> (AutoChoice, Option<AutoChoice>) {
        let general = if problem.chains().iter().any(|c| {
            c.joints
                .iter()
                .any(|cj| model.joint_at(cj.joint).kind == JointKind::Spherical)
        }) {
            AutoChoice::LmPosture
        } else {
            AutoChoice::Lm
        };
        if problem.needs_engine() {
            // Tasks beyond the goals and velocity limits: the differential engine only.
            (general, None)
        } else if is_two_bone_limb(model, problem, ws) {
            (AutoChoice::TwoBone, Some(general))
        } else if is_arm_problem(model, problem) {
            (AutoChoice::Arm, Some(general))
        } else {
            (general, None)
        }
    }

    fn inspect(&mut self, model: &Model, problem: &Problem, ws: &Workspace) {
        if self.key.model != model.name() || self.key.nq != model.nq() {
            // The rest pose of the posture pull belongs to the model.
            self.lm_posture = None;
        }
        self.order = Self::choose_at(model, problem, ws);
        self.refused = false;
        self.key = Key {
            model: model.name().to_string(),
            nq: model.nq(),
            nv: model.nv(),
            base: Some(problem.base()),
            goals: problem
                .goals()
                .iter()
                .map(|g| (g.frame, target_kind(&g.target)))
                .collect(),
            chains: problem.chains().to_vec(),
            engine: problem.needs_engine(),
        };
    }

    /// Runs one solver of the policy.
    fn run(
        &mut self,
        choice: AutoChoice,
        model: &Model,
        problem: &Problem,
        ws: &mut Workspace,
        q: &mut [Real],
    ) -> Result<SolveReport, SolveError> {
        match choice {
            AutoChoice::TwoBone => self
                .two_bone
                .get_or_insert_with(TwoBone::new)
                .solve(model, problem, ws, q),
            AutoChoice::Arm => {
                let arm = self.arm.get_or_insert_with(ArmSolver::default);
                arm.options.clone_from(&self.arm_options);
                arm.solve(model, problem, ws, q)
            }
            AutoChoice::Lm => self
                .lm
                .get_or_insert_with(Differential::lm)
                .solve(model, problem, ws, q),
            AutoChoice::LmPosture => {
                let gain = self.posture_gain;
                let lm = self.lm_posture.get_or_insert_with(|| {
                    let mut d = Differential::lm();
                    d.secondary = posture(model, gain);
                    d
                });
                if let Some((_, g)) = &mut lm.secondary.rest {
                    *g = gain;
                }
                lm.solve(model, problem, ws, q)
            }
        }
    }
}

/// The posture pull of the character rule, in this one place: the null-space pull toward the
/// rest pose ([`Secondary::rest`]) with gain `gain`.
fn posture(model: &Model, gain: Real) -> Secondary {
    Secondary {
        rest: Some((model.neutral(), gain)),
        ..Secondary::default()
    }
}

/// One position goal on a limb of two bones: a chain of exactly two moving joints, or three
/// whose last one sits at the effector's origin (`ws` holds forward kinematics of any pose).
fn is_two_bone_limb(model: &Model, problem: &Problem, ws: &Workspace) -> bool {
    let goals = problem.goals();
    if goals.len() != 1 || !matches!(goals[0].target, Target::Position(_)) {
        return false;
    }
    let joints = &problem.chains()[0].joints;
    match joints.len() {
        2 => true,
        3 => {
            let e = ws.frame_position_at(model, goals[0].frame);
            let p = ws.joint_pose_at(joints[2].joint).translation.vector;
            (p - e).norm() <= 1e-12 * (1.0 + e.norm())
        }
        _ => false,
    }
}

/// One pose goal on a serial chain of one-DOF joints running down from the base.
fn is_arm_problem(model: &Model, problem: &Problem) -> bool {
    let [goal] = problem.goals() else {
        return false;
    };
    let chain = &problem.chains()[0];
    matches!(goal.target, Target::Pose(_))
        && chain.joints.len() <= MAX_ARM_DOF
        && chain.joints.iter().all(|cj| {
            cj.dir == Direction::Down
                && matches!(
                    model.joint_at(cj.joint).kind,
                    JointKind::Revolute { .. } | JointKind::Prismatic { .. }
                )
        })
}

/// True when `b` ends better than `a` by the rule of the [module docs](self).
fn better(b: &SolveReport, a: &SolveReport, o: &SolveOptions) -> bool {
    if b.status == Status::Converged {
        return a.status != Status::Converged;
    }
    if a.status == Status::Converged {
        return false;
    }
    let (tp, to) = (o.position_tolerance, o.orientation_tolerance);
    let closer_p = b.position_error + tp < a.position_error;
    let closer_o = b.orientation_error + to < a.orientation_error;
    let near_p = b.position_error <= a.position_error + tp;
    let near_o = b.orientation_error <= a.orientation_error + to;
    (closer_p && near_o) || (closer_o && near_p)
}

impl Solver for Auto {
    fn solve(
        &mut self,
        model: &Model,
        problem: &Problem,
        ws: &mut Workspace,
        q: &mut [Real],
    ) -> Result<SolveReport, SolveError> {
        let clock = Instant::now();
        self.used = None;
        self.fell_back = false;
        problem.validate(model, ws, q)?;
        if !self.key.fits(model, problem) {
            fk_trusted(model, q, ws);
            self.inspect(model, problem, ws);
        }
        let (first, fallback) = self.order;
        self.start.clear();
        self.start.extend_from_slice(q);
        if self.refused
            && let Some(second) = fallback
        {
            self.fell_back = true;
            let r = self.run(second, model, problem, ws, q)?;
            self.used = Some(second);
            return Ok(SolveReport {
                time: clock.elapsed(),
                ..r
            });
        }
        let first_result = self.run(first, model, problem, ws, q);
        let (report, second) = match (first_result, fallback) {
            (Ok(r), Some(second))
                if !matches!(r.status, Status::Converged | Status::Unreachable) =>
            {
                (Some(r), second)
            }
            (Err(SolveError::Unsupported(_)), Some(second)) => {
                self.refused = true;
                (None, second)
            }
            (Ok(r), _) => {
                self.used = Some(first);
                return Ok(SolveReport {
                    time: clock.elapsed(),
                    ..r
                });
            }
            (Err(e), _) => return Err(e),
        };
        self.fell_back = true;
        if report.is_some() {
            self.kept.clear();
            self.kept.extend_from_slice(q);
        }
        q.copy_from_slice(&self.start);
        let fb = self.run(second, model, problem, ws, q);
        let (choice, kept) = match (report, fb) {
            (None, fb) => (second, fb?),
            (Some(r1), Ok(r2)) if better(&r2, &r1, &problem.options) => (
                second,
                SolveReport {
                    iterations: r1.iterations + r2.iterations,
                    ..r2
                },
            ),
            (Some(r1), fb) => {
                q.copy_from_slice(&self.kept);
                fk_trusted(model, q, ws);
                let extra = fb.map_or(0, |r2| r2.iterations);
                (
                    first,
                    SolveReport {
                        iterations: r1.iterations + extra,
                        ..r1
                    },
                )
            }
        };
        self.used = Some(choice);
        Ok(SolveReport {
            time: clock.elapsed(),
            ..kept
        })
    }
}
