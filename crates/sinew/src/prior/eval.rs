//! Held-out evaluation: reconstruct whole poses from a few effector positions.
//!
//! For each test frame the solver is given only the world positions of a few effectors taken
//! from the true pose (and, for the VR set, the root position), and reconstructs the whole pose.
//! Each method starts from the rest pose, placed by the yaw-and-translation fit of its effectors
//! onto the targets (only the given positions are used) — or, with
//! [`EvalOptions::warm_start`], from its own solution of the previous frame. The prior methods
//! also solve from the best-placed component mean poses ([`EvalOptions::prior_starts`]) and keep
//! the solution of lowest objective. Reported per method:
//!
//! - MPJPE: mean over frames and joints of the distance between the solved and true joint
//!   origins [cm];
//! - joint-angle error: mean over frames and rotating joints of the angle of
//!   `R_solved^-1 R_true` (local rotations; the root's includes its heading) [deg];
//! - effector error: mean distance of the goals from their targets [mm];
//! - solve time: mean wall time of one solve [us].
//!
//! Methods: `dls-rest` (damped least squares, damping [`EvalOptions::dls_lambda_m`]),
//! `dls-nullspace` (the same plus a null-space pull toward the start pose with gain
//! [`EvalOptions::nullspace_gain`]), and a prior (`gaussian`, `gmm-K`: Levenberg-Marquardt with
//! the [`PriorTask`] at priority 0 ([`PriorSolver`]), weight [`EvalOptions::prior_weight_m2`],
//! and every joint the prior covers free to move). Each clip is solved on its model scaled to metres
//! ([`Model::scaled`](crate::model::Model::scaled), by [`EvalOptions::metres_per_unit`]), so
//! damping is in metres, translations and rotations weigh alike on every skeleton, and the prior
//! weight is in m^2 per nat.

use super::{PosePrior, PriorError, PriorSolver, PriorTask};
use crate::kinematics::{KinematicsError, Workspace, fk_trusted};
use crate::math::{Iso3, Quat, Real, Vec3, angle_of};
use crate::model::config::{quat_at, set_quat};
use crate::model::{FrameId, JointId, JointKind, Model};
use crate::solver::{Differential, Problem, SolveOptions, Solver, Status};
use crate::task::goal::{Goal, Target};

/// A standard choice of effectors.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum EffectorSet {
    /// Head, both hands, both feet.
    Five,
    /// Head and both hands, plus the root position (the VR case).
    Vr,
    /// Both hands.
    Hands,
}

impl EffectorSet {
    /// Parses `5`, `3` / `vr`, `2` / `hands`.
    pub fn from_name(s: &str) -> Option<EffectorSet> {
        Some(match s {
            "5" | "five" => EffectorSet::Five,
            "3" | "vr" => EffectorSet::Vr,
            "2" | "hands" => EffectorSet::Hands,
            _ => return None,
        })
    }
    /// `5`, `3 (vr)`, `2`.
    pub fn label(&self) -> &'static str {
        match self {
            EffectorSet::Five => "5",
            EffectorSet::Vr => "3+root",
            EffectorSet::Hands => "2",
        }
    }
}

/// The effectors of an evaluation: frame names, and whether the root position is given too.
#[derive(Clone, Debug, PartialEq)]
pub struct Effectors {
    /// Frame names (end sites or joints).
    pub frames: Vec<String>,
    /// True when the root joint's position is a goal too.
    pub root_position: bool,
}

/// The effector frames of `set` on `model`: the origins of the joints that the
/// [humanoid map](crate::humanoid::HumanoidMap) detected on the model gives the roles head,
/// left and right hand, and left and right foot (left before right), the same joints the rig's
/// goals sit on. GAMES-105: `torso_head`, `lWrist`, `rWrist`, `lAnkle`, `rAnkle`; CMU (131):
/// `Head`, `LeftWrist`, `LeftAnkle`; CMU (MotionBuilder): `Head`, `LeftHand`, `LeftFoot`; DAZ:
/// `head`, `lHand`, `lFoot`. On a skeleton the map does not detect, falls back to
/// [`tip_effectors`].
pub fn preset_effectors(model: &Model, set: EffectorSet) -> Result<Effectors, PriorError> {
    use crate::humanoid::{HumanoidMap, Role, Side};
    let Ok(map) = HumanoidMap::detect(model) else {
        return tip_effectors(model, set);
    };
    let mut roles = Vec::new();
    if set != EffectorSet::Hands {
        roles.push(Role::Head);
    }
    roles.extend([Role::Hand(Side::Left), Role::Hand(Side::Right)]);
    if set == EffectorSet::Five {
        roles.extend([Role::Foot(Side::Left), Role::Foot(Side::Right)]);
    }
    let mut frames = Vec::new();
    for r in roles {
        let j = map
            .require(r)
            .map_err(|e| PriorError::Unsupported(e.to_string()))?;
        frames.push(model.frames()[model.joint_frame_at(j).0].name.clone());
    }
    Ok(Effectors {
        frames,
        root_position: set == EffectorSet::Vr,
    })
}

/// The effector frames of `set` on `model` at the tips of the body parts, found by the name
/// rules of [`humanoid::names::tip_frames`](crate::humanoid::names::tip_frames), left before
/// right. A toe tip leaves the ankle free on a sphere about it, so these sets constrain
/// the legs less than [`preset_effectors`].
pub fn tip_effectors(model: &Model, set: EffectorSet) -> Result<Effectors, PriorError> {
    let crate::humanoid::names::TipFrames { head, hands, feet } =
        crate::humanoid::names::tip_frames(model);
    let [left_hand, right_hand] = hands;
    let [left_foot, right_foot] = feet;
    let mut want: Vec<(&str, Option<String>)> = Vec::new();
    if set != EffectorSet::Hands {
        want.push(("head", head));
    }
    want.push(("left hand", left_hand));
    want.push(("right hand", right_hand));
    if set == EffectorSet::Five {
        want.push(("left foot", left_foot));
        want.push(("right foot", right_foot));
    }
    let mut out = Vec::new();
    for (what, f) in want {
        out.push(f.ok_or_else(|| {
            PriorError::Unsupported(format!(
                "no {what} effector found in model '{}'; give the frame names",
                model.name()
            ))
        })?);
    }
    Ok(Effectors {
        frames: out,
        root_position: set == EffectorSet::Vr,
    })
}

/// The world positions of `frames` on every configuration of `clip`: `out[i][j]` is frame `j`
/// on configuration `i` (the targets of a tracking run). A frame that is not the model's or a
/// configuration of the wrong length is refused.
pub fn frame_tracks(
    model: &Model,
    clip: &[Vec<Real>],
    frames: &[FrameId],
) -> Result<Vec<Vec<Vec3>>, KinematicsError> {
    crate::motion::check_tracks(model, clip, frames)?;
    let mut ws = Workspace::new(model);
    Ok(clip
        .iter()
        .map(|q| {
            fk_trusted(model, q, &mut ws);
            frames
                .iter()
                .map(|f| ws.frame_position_at(model, *f))
                .collect()
        })
        .collect())
}

/// A guess of the model's length unit [m per model unit] from its rest height (lowest to highest
/// joint or frame at the neutral pose), taking the candidate unit (metre, centimetre, inch, or
/// the CMU skeleton unit of 1/0.45 inch = 5.644 cm) that makes it closest to 1.7 m.
pub fn guess_metres_per_unit(model: &Model) -> Real {
    let mut ws = Workspace::new(model);
    fk_trusted(model, &model.neutral(), &mut ws);
    let (mut lo, mut hi) = (Real::INFINITY, Real::NEG_INFINITY);
    for i in 0..model.frames().len() {
        let y = ws.frame_position_at(model, FrameId(i)).y;
        lo = lo.min(y);
        hi = hi.max(y);
    }
    let h = (hi - lo).max(1e-9);
    let candidates = [1.0, 0.01, 0.0254, 0.0254 / 0.45];
    let mut best = (Real::INFINITY, 1.0);
    for c in candidates {
        let err = (h * c / 1.7).ln().abs();
        if err < best.0 {
            best = (err, c);
        }
    }
    best.1
}

/// A method to evaluate.
#[derive(Clone, Copy, Debug)]
pub enum Method<'a> {
    /// Damped least squares from the rest pose.
    DlsRest,
    /// Damped least squares with a null-space pull toward the start (rest) pose.
    DlsNullspace,
    /// Levenberg-Marquardt with the pose prior.
    Prior(&'a PosePrior),
}

impl Method<'_> {
    /// `dls-rest`, `dls-nullspace`, or the prior's name (`gaussian`, `gmm-K`).
    pub fn name(&self) -> String {
        match self {
            Method::DlsRest => "dls-rest".into(),
            Method::DlsNullspace => "dls-nullspace".into(),
            Method::Prior(p) => p.name(),
        }
    }
}

/// Options of [`evaluate`], with their defaults.
#[derive(Clone, Debug, PartialEq)]
pub struct EvalOptions {
    /// Use every `frame_stride`-th frame of each test clip. Default 1.
    pub frame_stride: usize,
    /// At most this many frames per clip (after the stride). Default: all.
    pub max_frames: Option<usize>,
    /// Start each frame from the previous frame's solution (the first from the placed rest
    /// pose). Default false: every frame from the placed rest pose.
    pub warm_start: bool,
    /// Length unit [m per model unit]. Default: [`guess_metres_per_unit`].
    pub metres_per_unit: Option<Real>,
    /// Goals are met within this distance [m]. Default 1e-3.
    pub position_tolerance_m: Real,
    /// Most iterations per solve. Default 100.
    pub max_iterations: usize,
    /// DLS damping [m]. Default 0.1 (the library's `dls` default).
    pub dls_lambda_m: Real,
    /// Gain of the null-space pull toward the start pose [1/iteration]. Default 0.1.
    pub nullspace_gain: Real,
    /// Weight of the prior [m^2 per nat]. Default 1e-6: small, so that the goals are met within
    /// tolerance, while the prior still decides the goals' null space.
    pub prior_weight_m2: Real,
    /// Starting damping of the Levenberg-Marquardt solves with a prior [m^2]. Default 1e-6
    /// (nearly Gauss-Newton: the prior's curvature, about `w_D / sigma^2`, is small).
    pub lm_lambda0: Real,
    /// [`Differential::task_tolerance`] of the solves with a prior. Default 1e-3.
    pub task_tolerance: Real,
    /// Prior methods solve from the placed rest pose and from this many of the prior's component
    /// mean poses (those that, placed by the yaw-and-translation fit, lie closest to the
    /// targets), and keep the solution of lowest objective (goal cost plus prior term): the
    /// objective has several local minima (an arm can reach round either side). Default 2; 0
    /// solves from the rest pose only. Cold starts only (not with `warm_start` after the first
    /// frame).
    pub prior_starts: usize,
}

impl Default for EvalOptions {
    fn default() -> Self {
        EvalOptions {
            frame_stride: 1,
            max_frames: None,
            warm_start: false,
            metres_per_unit: None,
            position_tolerance_m: 1e-3,
            max_iterations: 100,
            dls_lambda_m: 0.1,
            nullspace_gain: 0.1,
            prior_weight_m2: 1e-6,
            lm_lambda0: 1e-6,
            task_tolerance: 1e-3,
            prior_starts: 2,
        }
    }
}

/// One test clip.
#[derive(Clone, Copy, Debug)]
pub struct TestClip<'a> {
    /// Name.
    pub name: &'a str,
    /// Its model.
    pub model: &'a Model,
    /// Its true configurations.
    pub frames: &'a [Vec<Real>],
}

/// The results of one method.
#[derive(Clone, Debug, PartialEq)]
pub struct MethodResult {
    /// Method name.
    pub name: String,
    /// Mean per-joint position error [cm].
    pub mpjpe_cm: Real,
    /// Mean joint-angle error [deg].
    pub angle_deg: Real,
    /// Mean effector (goal) error [mm].
    pub effector_mm: Real,
    /// Mean solve time [us].
    pub time_us: Real,
    /// Frames solved.
    pub frames: usize,
    /// Fraction of solves that ended [`Status::Converged`].
    pub converged: Real,
}

/// The results of all methods.
#[derive(Clone, Debug, PartialEq)]
pub struct EvalReport {
    /// One entry per method, in the order given.
    pub methods: Vec<MethodResult>,
    /// The effector frames used (of the first clip).
    pub effectors: Vec<String>,
    /// Whether the root position was given.
    pub root_position: bool,
    /// Frames per method.
    pub frames: usize,
}

impl EvalReport {
    /// The result of the method of that name.
    pub fn method(&self, name: &str) -> Option<&MethodResult> {
        self.methods.iter().find(|m| m.name == name)
    }

    /// A plain-text table.
    pub fn table(&self) -> String {
        let mut s = format!(
            "effectors: {}{} ({} frames)\n",
            self.effectors.join(", "),
            if self.root_position {
                " + root position"
            } else {
                ""
            },
            self.frames
        );
        let w = self
            .methods
            .iter()
            .map(|m| m.name.chars().count())
            .max()
            .unwrap_or(0)
            .max(15);
        s.push_str(&format!(
            "{:<w$} {:>10} {:>10} {:>12} {:>10} {:>10}\n",
            "method", "MPJPE cm", "angle deg", "effector mm", "time us", "converged"
        ));
        for m in &self.methods {
            s.push_str(&format!(
                "{:<w$} {:>10.2} {:>10.2} {:>12.2} {:>10.0} {:>9.0}%\n",
                m.name,
                m.mpjpe_cm,
                m.angle_deg,
                m.effector_mm,
                m.time_us,
                100.0 * m.converged
            ));
        }
        s
    }
}

/// A free name for a world frame in `model`.
fn world_name(model: &Model) -> String {
    let mut name = "world".to_string();
    while model.frame(&name).is_ok() {
        name.push('_');
    }
    name
}

/// Why a pose cannot be placed on targets ([`place_pose`], [`placed_rest_pose`]).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PlaceError {
    /// A workspace of another model, a configuration of the wrong length or a frame that is
    /// not the model's.
    #[error(transparent)]
    Kinematics(#[from] KinematicsError),
    /// Other than one target per frame.
    #[error("{frames} frames but {targets} targets: one target per frame")]
    Targets {
        /// Frames given.
        frames: usize,
        /// Targets given.
        targets: usize,
    },
}

/// The rest pose placed by the yaw (about +Y) and translation that best fit its `frames`' rest
/// positions onto `targets` (least squares). Refuses what [`place_pose`] refuses.
pub fn placed_rest_pose(
    model: &Model,
    ws: &mut Workspace,
    frames: &[FrameId],
    targets: &[Vec3],
) -> Result<Vec<Real>, PlaceError> {
    Ok(place_pose(model, ws, &model.neutral(), frames, targets)?.0)
}

/// `q` turned about +Y and moved (through its root joint) by the yaw and translation that best
/// fit its `frames`' positions onto `targets` (least squares), and the remaining sum of squared
/// distances [model units^2]. A workspace of another model, a `q` of the wrong length, a frame
/// that is not `model`'s ([`PlaceError::Kinematics`]) or other than one target per frame
/// ([`PlaceError::Targets`]) is refused, `ws` left as it was.
pub fn place_pose(
    model: &Model,
    ws: &mut Workspace,
    q: &[Real],
    frames: &[FrameId],
    targets: &[Vec3],
) -> Result<(Vec<Real>, Real), PlaceError> {
    ws.check(model)?;
    model.check_q(q).map_err(KinematicsError::from)?;
    for &f in frames {
        model.frame_info(f).map_err(KinematicsError::from)?;
    }
    if frames.len() != targets.len() {
        return Err(PlaceError::Targets {
            frames: frames.len(),
            targets: targets.len(),
        });
    }
    Ok(place_pose_at(model, ws, q, frames, targets))
}

/// [`place_pose`] for a workspace, configuration and frames of `model`, one target per frame.
pub(crate) fn place_pose_at(
    model: &Model,
    ws: &mut Workspace,
    q: &[Real],
    frames: &[FrameId],
    targets: &[Vec3],
) -> (Vec<Real>, Real) {
    let mut q = q.to_vec();
    fk_trusted(model, &q, ws);
    let a: Vec<Vec3> = frames
        .iter()
        .map(|f| ws.frame_position_at(model, *f))
        .collect();
    let n = a.len().max(1) as Real;
    let ca = a.iter().sum::<Vec3>() / n;
    let cb = targets.iter().sum::<Vec3>() / n;
    let (mut sn, mut cs) = (0.0, 0.0);
    for (ai, bi) in a.iter().zip(targets) {
        let (ap, bp) = (ai - ca, bi - cb);
        sn += bp.x * ap.z - bp.z * ap.x;
        cs += bp.x * ap.x + bp.z * ap.z;
    }
    let yaw = if sn == 0.0 && cs == 0.0 {
        0.0
    } else {
        sn.atan2(cs)
    };
    let r = Quat::from_axis_angle(&Vec3::y_axis(), yaw);
    let t = cb - r * ca;
    let misfit = a
        .iter()
        .zip(targets)
        .map(|(ai, bi)| (r * ai + t - bi).norm_squared())
        .sum();
    if let Some(root) = model.roots().next() {
        let j = model.joint_at(root);
        let off = j.parent_from_joint.translation.vector;
        match j.kind {
            JointKind::Free => {
                let t0 = Vec3::new(q[j.q_index], q[j.q_index + 1], q[j.q_index + 2]);
                let qt = t + r * (off + t0) - off;
                q[j.q_index..j.q_index + 3].copy_from_slice(qt.as_slice());
                let r0 = quat_at(&q, j.q_index + 3);
                set_quat(&mut q, j.q_index + 3, &(r * r0));
            }
            JointKind::Spherical => {
                let r0 = quat_at(&q, j.q_index);
                set_quat(&mut q, j.q_index, &(r * r0));
            }
            _ => {}
        }
    }
    (q, misfit)
}

struct Setup {
    model: Model,
    world: FrameId,
    frames: Vec<FrameId>,
}

fn setup(model: &Model, eff: &Effectors) -> Result<Setup, PriorError> {
    let name = world_name(model);
    let model = model.with_frame(&name, None, Iso3::identity())?;
    let world = model.frame(&name)?;
    let root = model
        .roots()
        .next()
        .ok_or_else(|| PriorError::Unsupported("the model has no root joint".into()))?;
    let mut frames = Vec::new();
    for f in &eff.frames {
        frames.push(model.frame(f)?);
    }
    if eff.root_position {
        frames.push(model.joint_frame_at(root));
    }
    Ok(Setup {
        model,
        world,
        frames,
    })
}

/// Evaluates `methods` on the test clips with the given effectors (see the [module docs](self)).
pub fn evaluate(
    clips: &[TestClip],
    effectors: &Effectors,
    methods: &[Method],
    opts: &EvalOptions,
) -> Result<EvalReport, PriorError> {
    if opts.frame_stride == 0 {
        return Err(PriorError::BadOption {
            name: "frame_stride",
            what: "must be at least 1".into(),
        });
    }
    let mut results: Vec<MethodResult> = methods
        .iter()
        .map(|m| MethodResult {
            name: m.name(),
            mpjpe_cm: 0.0,
            angle_deg: 0.0,
            effector_mm: 0.0,
            time_us: 0.0,
            frames: 0,
            converged: 0.0,
        })
        .collect();
    let mut frames_total = 0;
    for clip in clips {
        // Everything in metres: the model scaled by its unit, so that damping and steps weigh
        // translations and rotations the same on every skeleton.
        let mpu = opts
            .metres_per_unit
            .unwrap_or_else(|| guess_metres_per_unit(clip.model));
        let metric = clip.model.scaled(mpu)?;
        let su = setup(&metric, effectors)?;
        let model = &su.model;
        let mut ws = Workspace::new(model);
        let mut ws_true = Workspace::new(model);
        let options = SolveOptions {
            position_tolerance: opts.position_tolerance_m,
            max_iterations: opts.max_iterations,
            ..Default::default()
        };
        let goals: Vec<Goal> = su
            .frames
            .iter()
            .map(|f| Goal::new(*f, Target::Position(Vec3::zeros())))
            .collect();
        let base_problem = Problem::new(model, su.world, goals, options)?;
        let picked: Vec<Vec<Real>> = clip
            .frames
            .iter()
            .step_by(opts.frame_stride)
            .take(opts.max_frames.unwrap_or(usize::MAX))
            .map(|q| {
                let mut q = q.clone();
                model.scale_config_at(&mut q, mpu);
                q
            })
            .collect();
        frames_total += picked.len();
        let rotating: Vec<(usize, usize)> = model
            .joints()
            .iter()
            .filter_map(|j| match j.kind {
                JointKind::Spherical => Some((j.q_index, 4)),
                JointKind::Free => Some((j.q_index + 3, 4)),
                _ => None,
            })
            .collect();
        for (mi, method) in methods.iter().enumerate() {
            let mut problem = base_problem.clone();
            let mut dls = Differential::dls(opts.dls_lambda_m);
            let mut fast = match method {
                Method::Prior(p) => {
                    let task = PriorTask::new(p, model, opts.prior_weight_m2)?;
                    let joints: Vec<JointId> = task.features().joints().collect();
                    problem.move_joints_at(model, &joints);
                    let mut s = PriorSolver::new(task.anchored_at(model, &problem));
                    s.lambda0 = opts.lm_lambda0;
                    s.task_tolerance = opts.task_tolerance;
                    Some(s)
                }
                _ => None,
            };
            // Prior methods may also start from the best-fitting component means.
            let means: Vec<Vec<Real>> = match method {
                Method::Prior(p) if opts.prior_starts > 0 => (0..p.mixture().len())
                    .map(|k| p.mean_pose(model, k))
                    .collect::<Result<_, _>>()?,
                _ => Vec::new(),
            };
            let res = &mut results[mi];
            let mut prev: Option<Vec<Real>> = None;
            let mut targets = vec![Vec3::zeros(); su.frames.len()];
            let mut ranked: Vec<(Real, Vec<Real>)> = Vec::new();
            for q_true in &picked {
                fk_trusted(model, q_true, &mut ws_true);
                for (i, f) in su.frames.iter().enumerate() {
                    targets[i] = ws_true.frame_position_at(model, *f);
                    problem.set_target(i, Target::Position(targets[i]))?;
                }
                let starts: Vec<Vec<Real>> = match (&prev, opts.warm_start) {
                    (Some(p), true) => vec![p.clone()],
                    _ => {
                        let rest =
                            place_pose_at(model, &mut ws, &model.neutral(), &su.frames, &targets).0;
                        ranked.clear();
                        for m in &means {
                            let (qs, misfit) =
                                place_pose_at(model, &mut ws, m, &su.frames, &targets);
                            ranked.push((misfit, qs));
                        }
                        ranked.sort_by(|a, b| a.0.total_cmp(&b.0));
                        std::iter::once(rest)
                            .chain(ranked.drain(..).take(opts.prior_starts).map(|r| r.1))
                            .collect()
                    }
                };
                let mut best: Option<(Real, Vec<Real>, crate::solver::SolveReport)> = None;
                let mut time = std::time::Duration::ZERO;
                for mut q in starts {
                    if let Method::DlsNullspace = method {
                        dls.secondary.rest = Some((q.clone(), opts.nullspace_gain));
                    }
                    let report = match &mut fast {
                        Some(f) => f.solve(model, &problem, &mut ws, &mut q)?,
                        None => dls.solve(model, &problem, &mut ws, &mut q)?,
                    };
                    time += report.time;
                    // Goal cost plus the prior term (the solver leaves `ws` at `q`).
                    let objective = match &fast {
                        Some(f) => {
                            0.5 * problem.errors_at(model, &ws).2 + f.task().objective_at(&q)
                        }
                        None => 0.0,
                    };
                    if best.as_ref().is_none_or(|b| objective < b.0) {
                        best = Some((objective, q, report));
                    }
                }
                let Some((_, q, mut report)) = best else {
                    continue;
                };
                report.time = time;
                res.time_us += report.time.as_secs_f64() * 1e6;
                if report.status == Status::Converged {
                    res.converged += 1.0;
                }
                fk_trusted(model, &q, &mut ws);
                let nj = model.joints().len();
                let mut pe = 0.0;
                for j in 0..nj {
                    let a = ws.world_from_joint[j].translation.vector;
                    let b = ws_true.world_from_joint[j].translation.vector;
                    pe += (a - b).norm();
                }
                res.mpjpe_cm += pe / nj as Real * 100.0;
                let mut ae = 0.0;
                for &(qi, _) in &rotating {
                    ae += angle_of(&(quat_at(&q, qi).inverse() * quat_at(q_true, qi)));
                }
                res.angle_deg += ae / rotating.len().max(1) as Real * 180.0 / std::f64::consts::PI;
                let mut ee = 0.0;
                for (i, f) in su.frames.iter().enumerate() {
                    ee += (ws.frame_position_at(model, *f) - targets[i]).norm();
                }
                res.effector_mm += ee / su.frames.len() as Real * 1000.0;
                res.frames += 1;
                prev = Some(q);
            }
        }
    }
    for r in &mut results {
        let n = r.frames.max(1) as Real;
        r.mpjpe_cm /= n;
        r.angle_deg /= n;
        r.effector_mm /= n;
        r.time_us /= n;
        r.converged /= n;
    }
    Ok(EvalReport {
        methods: results,
        effectors: effectors.frames.clone(),
        root_position: effectors.root_position,
        frames: frames_total,
    })
}
