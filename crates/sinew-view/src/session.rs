//! One connection's state (the pose being edited) and the handling of its requests, with
//! consecutive solves coalesced.

use crate::methods::{self, Resolved};
use crate::protocol::{
    ClipPose, DefaultOptions, MAX_COORDINATE, MAX_ITERATIONS, MAX_TARGETS, MAX_TRACE, Refusal,
    Reply, Request, SetJoint, SolveRequest, Stats, TargetResult, check_name, check_number,
};
use crate::scene::{self, Scene};
use sinew::kinematics::{Workspace, forward_kinematics};
use sinew::math::{Iso3, Quat, Real, Vec3};
use sinew::model::BaseHold;
use sinew::model::{FrameId, JointLimit, Model, ModelError};
use sinew::solver::{Problem, SolveOptions};
use sinew::task::goal::{Goal, Target};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Arc;
use std::time::Duration;

/// Most error replies sent for one batch of messages; the rest are counted in one more.
const MAX_ERRORS_PER_BATCH: usize = 32;
/// Longest a differential solve may run.
const SOLVE_BUDGET: Duration = Duration::from_millis(100);
/// Longest the replays of one error trace may take in all; the trace stops there.
const TRACE_BUDGET: Duration = Duration::from_millis(150);
/// Longest the arm solver may spend on restarts.
const ARM_BUDGET: Duration = Duration::from_millis(20);

/// A connection's state.
pub(crate) struct Session {
    scene: Arc<Scene>,
    q: Vec<Real>,
    ws: Workspace,
    clip_ws: Vec<Workspace>,
    stats: Stats,
}

/// The requests read in one go, waiting to be answered.
#[derive(Default)]
pub(crate) struct Batch {
    pending_solve: Option<SolveRequest>,
    pending_pose: Option<Option<u64>>,
    replies: Vec<Reply>,
    errors: usize,
}

fn unknown(e: ModelError) -> Refusal {
    match e {
        ModelError::UnknownName { name, near } => Refusal {
            message: format!("no joint or frame named '{name}'"),
            near,
        },
        e => Refusal::new(e.to_string()),
    }
}

fn frame_by_name(model: &Model, name: &str) -> Result<FrameId, Refusal> {
    check_name("frame", name)?;
    model.frame(name).map_err(unknown)
}

impl Session {
    /// A session on `scene`, at its start pose.
    pub fn new(scene: Arc<Scene>) -> Session {
        let ws = Workspace::new(&scene.main.model);
        let clip_ws = scene
            .clips
            .iter()
            .map(|c| Workspace::new(&c.character.model))
            .collect();
        Session {
            q: scene.main.start.clone(),
            scene,
            ws,
            clip_ws,
            stats: Stats::default(),
        }
    }

    /// The default solve options for this model.
    fn defaults(&self) -> DefaultOptions {
        let size = self.scene.main.size;
        DefaultOptions {
            tolerance: 1e-4 * size,
            angle_tolerance: 1e-3,
            max_iterations: 100,
            damping: 0.05 * size,
            // The command's default for metres: 1e-6 m^2 per nat.
            prior_weight: sinew::method::DEFAULT_PRIOR_WEIGHT_M2,
        }
    }

    /// Adds one received message to the batch. Consecutive solves replace each other; any
    /// other request first runs the pending solve, so the order of effects is kept.
    pub fn push(&mut self, batch: &mut Batch, item: Result<Request, (Option<u64>, Refusal)>) {
        self.stats.messages += 1;
        match item {
            Err((seq, refusal)) => self.refuse(batch, seq, refusal),
            // Only keeps the connection open (the server counts it as activity).
            Ok(Request::Heartbeat(_)) => {}
            Ok(Request::Solve(s)) => {
                if batch.pending_solve.replace(s).is_some() {
                    self.stats.coalesced += 1;
                }
            }
            Ok(Request::SetJoint(s)) => {
                self.flush_solve(batch);
                let seq = s.seq;
                match self.set_joint(&s) {
                    Ok(()) => batch.pending_pose = Some(seq),
                    Err(r) => self.refuse(batch, seq, r),
                }
            }
            Ok(other) => {
                self.flush_solve(batch);
                self.flush_pose(batch);
                let seq = other.seq();
                match self.handle(other) {
                    Ok(replies) => batch.replies.extend(replies),
                    Err(r) => self.refuse(batch, seq, r),
                }
            }
        }
    }

    /// Runs what is pending and returns the replies, in order.
    pub fn finish(&mut self, mut batch: Batch) -> Vec<Reply> {
        self.flush_solve(&mut batch);
        self.flush_pose(&mut batch);
        if batch.errors > MAX_ERRORS_PER_BATCH {
            let n = batch.errors - MAX_ERRORS_PER_BATCH;
            batch.replies.push(Reply::Error {
                seq: None,
                message: format!("{n} more refused messages in this batch"),
                near: Vec::new(),
                stats: self.stats,
            });
        }
        batch.replies
    }

    fn refuse(&mut self, batch: &mut Batch, seq: Option<u64>, r: Refusal) {
        batch.errors += 1;
        if batch.errors <= MAX_ERRORS_PER_BATCH {
            batch.replies.push(Reply::Error {
                seq,
                message: r.message,
                near: r.near,
                stats: self.stats,
            });
        }
    }

    fn flush_solve(&mut self, batch: &mut Batch) {
        if let Some(s) = batch.pending_solve.take() {
            // The solve's pose supersedes any pose reply still pending.
            self.flush_pose(batch);
            match self.solve(&s) {
                Ok(r) => batch.replies.push(r),
                Err(r) => self.refuse(batch, s.seq, r),
            }
        }
    }

    fn flush_pose(&mut self, batch: &mut Batch) {
        if let Some(seq) = batch.pending_pose.take() {
            match self.pose_reply(seq) {
                Ok(reply) => batch.replies.push(reply),
                Err(r) => self.refuse(batch, seq, r),
            }
        }
    }

    fn pose_reply(&mut self, seq: Option<u64>) -> Result<Reply, Refusal> {
        Ok(Reply::Pose {
            seq,
            pose: scene::pose(&self.scene.main.model, &self.q, &mut self.ws)?,
            stats: self.stats,
        })
    }

    fn handle(&mut self, req: Request) -> Result<Vec<Reply>, Refusal> {
        match req {
            Request::Load(p) => {
                let scene = &self.scene;
                let main = &scene.main;
                let size = main.size;
                let model = Reply::Model {
                    seq: p.seq,
                    kind: match main.kind {
                        scene::Kind::Bvh => "bvh".into(),
                        scene::Kind::Urdf => "urdf".into(),
                    },
                    up: scene.up().into(),
                    size,
                    skeleton: scene::skeleton(&main.model),
                    base: main.model.frame_info(main.base)?.name.clone(),
                    methods: methods::list(scene),
                    default_method: "dls".into(),
                    options: self.defaults(),
                    clips: scene.clip_infos()?,
                    contact_rule: scene.contact_rule(),
                    workspace: scene.workspace.is_some(),
                    stats: self.stats,
                };
                Ok(vec![model, self.pose_reply(p.seq)?])
            }
            Request::Reset(p) => {
                self.q.clone_from(&self.scene.main.start);
                Ok(vec![self.pose_reply(p.seq)?])
            }
            Request::ClipFrame(f) => Ok(vec![self.clip_frame(f.seq, f.frame)?]),
            Request::UseClipFrame(f) => {
                let clip = self
                    .scene
                    .clips
                    .first()
                    .ok_or_else(|| Refusal::new("no clip is loaded"))?;
                if !clip.same_model {
                    return Err(Refusal::new(
                        "the clip animates another skeleton than the model being solved",
                    ));
                }
                let i = frame_index(f.frame, clip.frames.len())?;
                self.q.clone_from(&clip.frames[i]);
                Ok(vec![self.pose_reply(f.seq)?])
            }
            Request::Heartbeat(_) => Ok(Vec::new()),
            Request::Workspace(p) => {
                let cloud = self.scene.workspace.as_ref().ok_or_else(|| {
                    Refusal::new(
                        "no workspace was sampled: start the viewer with --workspace (and --tip)",
                    )
                })?;
                Ok(vec![Reply::Workspace {
                    seq: p.seq,
                    cloud: (**cloud).clone(),
                    stats: self.stats,
                }])
            }
            Request::Solve(s) => Ok(vec![self.solve(&s)?]),
            Request::SetJoint(s) => {
                self.set_joint(&s)?;
                Ok(vec![self.pose_reply(s.seq)?])
            }
        }
    }

    fn set_joint(&mut self, s: &SetJoint) -> Result<(), Refusal> {
        check_name("joint", &s.joint)?;
        let model = &self.scene.main.model;
        let id = model.joint_id(&s.joint).map_err(unknown)?;
        let j = model.joint(id)?;
        if j.kind.nq() != 1 {
            return Err(Refusal::new(format!(
                "joint '{}' is {}: only revolute and prismatic joints take one value",
                j.name,
                j.kind.name()
            )));
        }
        let mut v = check_number("value", s.value, MAX_COORDINATE)?;
        if let JointLimit::Range { lower, upper } = j.limit {
            v = v.clamp(lower, upper);
        }
        self.q[j.q_index] = v;
        Ok(())
    }

    fn clip_frame(&mut self, seq: Option<u64>, frame: u64) -> Result<Reply, Refusal> {
        let scene = Arc::clone(&self.scene);
        let first = scene
            .clips
            .first()
            .ok_or_else(|| Refusal::new("no clip is loaded"))?;
        let i = frame_index(frame, first.frames.len())?;
        let time = i as Real * first.frame_time;
        let clips = scene
            .clips
            .iter()
            .zip(self.clip_ws.iter_mut())
            .map(|(c, ws)| {
                let k = if c.frame_time > 0.0 {
                    ((time / c.frame_time).round() as usize).min(c.frames.len() - 1)
                } else {
                    i.min(c.frames.len() - 1)
                };
                Ok(ClipPose {
                    role: c.role.to_string(),
                    frame: k,
                    pose: {
                        let mut pose = scene::pose(&c.character.model, &c.frames[k], ws)?;
                        if let Some(plan) = &c.place {
                            for x in pose.joints.iter_mut().chain(pose.frames.iter_mut()) {
                                crate::retarget::place(plan, k, x);
                            }
                            for x in pose.placements.iter_mut().flatten() {
                                crate::retarget::place(plan, k, x);
                            }
                        }
                        pose
                    },
                    contacts: c
                        .feet
                        .iter()
                        .zip(&c.contacts[k])
                        .filter(|(_, on)| **on)
                        .map(|(&f, _)| Ok(c.character.model.frame_info(f)?.name.clone()))
                        .collect::<Result<_, Refusal>>()?,
                })
            })
            .collect::<Result<Vec<_>, Refusal>>()?;
        Ok(Reply::ClipFrame {
            seq,
            frame: i,
            time,
            clips,
            stats: self.stats,
        })
    }

    fn resolve_options(&self, s: &SolveRequest) -> Result<Resolved, Refusal> {
        let d = self.defaults();
        let o = &s.options;
        let positive = |what: &str, v: Option<f64>, default: f64, max: f64| match v {
            None => Ok(default),
            Some(x) => {
                let x = check_number(what, x, max)?;
                if x > 0.0 {
                    Ok(x)
                } else {
                    Err(Refusal::new(format!("{what} must be positive, got {x}")))
                }
            }
        };
        let max_iterations = match o.max_iterations {
            None => d.max_iterations,
            Some(n) if (1..=MAX_ITERATIONS).contains(&n) => n,
            Some(n) => {
                return Err(Refusal::new(format!(
                    "max_iterations must be in 1..={MAX_ITERATIONS}, got {n}"
                )));
            }
        };
        Ok(Resolved {
            tolerance: positive("tolerance", o.tolerance, d.tolerance, MAX_COORDINATE)?,
            angle_tolerance: positive(
                "angle_tolerance",
                o.angle_tolerance,
                d.angle_tolerance,
                4.0,
            )?,
            max_iterations: max_iterations as usize,
            damping: positive("damping", o.damping, d.damping, 1e3)?,
            prior_weight: match o.prior_weight {
                None => d.prior_weight,
                Some(w) => {
                    let w = check_number("prior_weight", w, 1e6)?;
                    if w < 0.0 {
                        return Err(Refusal::new("prior_weight must be >= 0"));
                    }
                    w
                }
            },
        })
    }

    fn solve(&mut self, s: &SolveRequest) -> Result<Reply, Refusal> {
        let scene = Arc::clone(&self.scene);
        let model = &scene.main.model;
        check_name("method", &s.method)?;
        let opts = self.resolve_options(s)?;
        // Fails early for an unknown or missing method, before any work.
        methods::check(&s.method, &scene)?;
        let base = match &s.base {
            Some(b) => frame_by_name(model, b)?,
            None => scene.main.base,
        };
        let hold = match s.hold_base.as_deref() {
            None | Some("position") => BaseHold::Position,
            Some("pose") => BaseHold::Pose,
            Some(other) => {
                check_name("hold_base", other)?;
                return Err(Refusal::new(format!(
                    "hold_base must be \"position\" or \"pose\", got \"{other}\""
                )));
            }
        };
        if s.targets.is_empty() {
            return Err(Refusal::new("a solve needs at least one target"));
        }
        if s.targets.len() > MAX_TARGETS {
            return Err(Refusal::new(format!(
                "{} targets; at most {MAX_TARGETS}",
                s.targets.len()
            )));
        }
        let mut goals = Vec::with_capacity(s.targets.len());
        for (i, t) in s.targets.iter().enumerate() {
            let frame = frame_by_name(model, &t.frame)?;
            let mut p = [0.0; 3];
            for (k, x) in t.position.iter().enumerate() {
                p[k] = check_number(&format!("targets[{i}].position[{k}]"), *x, MAX_COORDINATE)?;
            }
            let p = Vec3::new(p[0], p[1], p[2]);
            let target = match t.orientation {
                None => Target::Position(p),
                Some(r) => {
                    for (k, x) in r.iter().enumerate() {
                        check_number(&format!("targets[{i}].orientation[{k}]"), *x, 1e6)?;
                    }
                    let quat = nalgebra::Quaternion::new(r[3], r[0], r[1], r[2]);
                    let norm = quat.norm();
                    // Finite components (checked above) give a finite norm.
                    if norm <= 1e-9 {
                        return Err(Refusal::new(format!(
                            "targets[{i}].orientation is not a rotation (length {norm})"
                        )));
                    }
                    Target::Pose(Iso3::from_parts(p.into(), Quat::new_normalize(quat)))
                }
            };
            goals.push(Goal::new(frame, target));
        }
        let arm = s.method == "arm";
        let options = SolveOptions {
            position_tolerance: opts.tolerance,
            orientation_tolerance: opts.angle_tolerance,
            max_iterations: opts.max_iterations,
            time_budget: Some(if arm { ARM_BUDGET } else { SOLVE_BUDGET }),
            ..SolveOptions::default()
        };
        let mut problem = Problem::with_base_hold(model, base, goals, options, hold)
            .map_err(|e| Refusal::new(e.to_string()))?;

        let q0 = self.q.clone();
        let (report, q, ran) = run(&scene, &problem, &s.method, &opts, &q0, &mut self.ws)?;
        self.q = q;
        self.stats.solves += 1;

        let (mut trace, mut trace_orientation) = (Vec::new(), Vec::new());
        if s.trace && methods::replayable(&s.method) {
            forward_kinematics(model, &q0, &mut self.ws)?;
            let (p, o, _) = problem.errors(model, &self.ws)?;
            trace.push(p);
            trace_orientation.push(o);
            let started = std::time::Instant::now();
            for k in 1..=report.iterations.min(MAX_TRACE) {
                if started.elapsed() > TRACE_BUDGET {
                    break;
                }
                problem.options.max_iterations = k;
                let (r, _, _) = run(&scene, &problem, &s.method, &opts, &q0, &mut self.ws)?;
                trace.push(r.position_error);
                trace_orientation.push(r.orientation_error);
            }
        }

        forward_kinematics(model, &self.q, &mut self.ws)?;
        let base_p = self.ws.frame_position(model, base)?;
        let targets = problem
            .goals()
            .iter()
            .enumerate()
            .map(|(i, g)| {
                let e = problem.goal_error(model, &self.ws, i)?;
                let reach = problem.reach(i).map_err(|e| Refusal::new(e.to_string()))?;
                let at = self.ws.frame_position(model, g.frame)?;
                Ok(TargetResult {
                    frame: model.frame_info(g.frame)?.name.clone(),
                    position_error: e.position,
                    orientation_error: e.orientation,
                    reached: e.position <= opts.tolerance && e.orientation <= opts.angle_tolerance,
                    unreachable: g.target.position().is_some_and(|p| {
                        (p - base_p).norm() > reach * (1.0 + 1e-9) + opts.tolerance
                    }),
                    position: [at.x, at.y, at.z],
                })
            })
            .collect::<Result<_, Refusal>>()?;
        Ok(Reply::Solved {
            seq: s.seq,
            method: s.method.clone(),
            solver: ran.map_or_else(|| s.method.clone(), str::to_string),
            base: model.frame_info(base)?.name.clone(),
            status: report.status.as_str().into(),
            iterations: report.iterations,
            position_error: report.position_error,
            orientation_error: report.orientation_error,
            time_us: report.time.as_secs_f64() * 1e6,
            targets,
            trace,
            trace_orientation,
            pose: scene::pose(model, &self.q, &mut self.ws)?,
            stats: self.stats,
        })
    }
}

/// One solve from `q0` with a fresh solver; a panic or a non-finite result is refused and
/// leaves the caller's pose as it was. Returns the report, the pose, and what `auto` ran.
fn run(
    scene: &Scene,
    problem: &Problem,
    method: &str,
    opts: &Resolved,
    q0: &[Real],
    ws: &mut Workspace,
) -> Result<(sinew::solver::SolveReport, Vec<Real>, Option<&'static str>), Refusal> {
    let mut q = q0.to_vec();
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        methods::solve(method, opts, scene, problem, ws, &mut q)
    }));
    match outcome {
        Ok(Ok((report, ran))) if q.iter().all(|x| x.is_finite()) => Ok((report, q, ran)),
        Ok(Ok(_)) => Err(Refusal::new(
            "the solver returned a pose that is not finite; the pose is unchanged",
        )),
        Ok(Err(r)) => Err(r),
        Err(_) => Err(Refusal::new(
            "the solver failed on this request; the pose is unchanged",
        )),
    }
}

fn frame_index(frame: u64, len: usize) -> Result<usize, Refusal> {
    match usize::try_from(frame) {
        Ok(i) if i < len => Ok(i),
        _ => Err(Refusal::new(format!(
            "frame {frame} is out of range: the clip has {len} frames (0..={})",
            len.saturating_sub(1)
        ))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::protocol::parse_request;

    #[test]
    fn a_heartbeat_is_not_answered_and_does_not_run_a_pending_solve_early() {
        let scene = Arc::new(Scene::load(None, None, None).expect("the built-in humanoid"));
        let mut session = Session::new(scene);
        let solve = |x: f64| {
            parse_request(
                &serde_json::json!({"type": "solve", "seq": 1, "method": "dls",
                    "targets": [{"frame": "lWrist", "position": [x, 1.2, 0.2]}]})
                .to_string(),
            )
        };
        let mut batch = Batch::default();
        session.push(&mut batch, solve(0.3));
        session.push(&mut batch, parse_request(r#"{"type":"heartbeat","seq":2}"#));
        session.push(&mut batch, solve(0.35));
        let replies = session.finish(batch);
        // One solve, for the later target; the heartbeat is counted but not answered.
        assert_eq!(replies.len(), 1);
        let Reply::Solved { stats, targets, .. } = &replies[0] else {
            panic!("{:?}", replies[0]);
        };
        assert_eq!((stats.messages, stats.solves, stats.coalesced), (3, 1, 1));
        // Its error is the distance from where the wrist ended to the later target.
        let p = targets[0].position;
        let d = ((p[0] - 0.35).powi(2) + (p[1] - 1.2).powi(2) + (p[2] - 0.2).powi(2)).sqrt();
        assert!(
            (d - targets[0].position_error).abs() < 1e-9,
            "{d} vs {targets:?}"
        );
        // A heartbeat alone gets no reply.
        let mut batch = Batch::default();
        session.push(&mut batch, parse_request(r#"{"type":"heartbeat"}"#));
        assert!(session.finish(batch).is_empty());
    }
}
