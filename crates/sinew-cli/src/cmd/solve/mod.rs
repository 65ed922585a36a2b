//! `sinew solve MODEL --goal JOINT=x,y,z ...`: inverse kinematics from the command line.

use crate::cmd::convert::Kind;
pub use crate::cmd::method::{Method, run_method, solve_error};
use crate::files::Output;
use crate::models::{self, Loaded};
use crate::output::JointValues;
use crate::output::{
    FramePose, canonical_wxyz, fmt_err, fmt_us, fmt3, fmt4, frame_poses_of, quat_wxyz, table_name,
    vec3, write_json, write_pose_table,
};
use crate::{CliError, CmdResult, Outcome};

mod report;
pub use report::{GoalJson, SolveJson};
use report::{attachment_results, goal_results};
use serde::Serialize;
use sinew::kinematics::{KinematicsError, Workspace, forward_kinematics};
use sinew::limit::VelocitySource;
use sinew::math::{Iso3, Quat, Real, Vec3, angle_of};
use sinew::model::BaseHold;
use sinew::model::{FrameId, Model};
use sinew::solver::{Problem, SolveOptions, Status};
use sinew::task::goal::{Goal, Target};
use sinew::task::{AnyTask, Relative, RelativeTarget};
use std::io::Write;
use std::path::PathBuf;

/// Solve inverse kinematics: move joints or frames to target positions and orientations.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// A built-in model (humanoid, panda, ur5, iiwa, g1) or a path to a .bvh or .urdf file.
    #[arg(value_name = "MODEL")]
    pub model: String,
    /// A position goal: the joint or frame JOINT at the world point x,y,z [file units].
    /// Repeat for several goals.
    #[arg(
        long = "goal",
        value_name = "JOINT=X,Y,Z",
        value_parser = parse_goal,
        required_unless_present = "orients"
    )]
    pub goals: Vec<PositionArg>,
    /// An orientation goal: the world rotation of JOINT as a quaternion w,x,y,z (normalised).
    /// With a --goal on the same joint, the two make one pose goal.
    #[arg(long = "orient", value_name = "JOINT=W,X,Y,Z", value_parser = parse_orient)]
    pub orients: Vec<OrientArg>,
    /// The joint or frame held fixed (default: the root joint of a BVH file, the root link of a
    /// URDF robot). A joint holds its position, its own rotation free (see --hold-base).
    #[arg(long, value_name = "JOINT")]
    pub base: Option<String>,
    /// What the base holds: `position` (its own rotation is part of the chain: a shoulder base
    /// turns the shoulder) or `pose` (its whole frame, rotation included). An End Site or a URDF
    /// link holds its pose either way.
    #[arg(long = "hold-base", value_enum, default_value_t = HoldBase::Position)]
    pub hold_base: HoldBase,
    /// The solver. `auto`: two-bone for one position goal on a two-bone limb; the arm solver for
    /// one pose goal on a chain of one-DOF joints; else LM, with a pull toward the rest pose for
    /// a character; when two-bone or arm refuses or misses, LM (see the README).
    #[arg(long, value_enum, default_value_t = Method::Auto)]
    pub method: Method,
    /// The starting pose: `rest` (every channel zero), a clip frame number, joint values
    /// `q0,q1,...` (nq numbers in model order, as `sinew info` lists the joints) or a JSON file
    /// of joint values (`{"joint_values": {...}}`, as `--out FILE.json` writes; joints not listed
    /// start at rest). Values beyond a joint's limits are clamped, with a warning.
    #[arg(
        long,
        value_name = "rest|FRAME|Q0,Q1,...|FILE.json",
        default_value = "rest",
        allow_hyphen_values = true,
        value_parser = parse_from
    )]
    pub from: StartPose,
    /// Position tolerance [file units; metres for the built-ins] (default 1e-4).
    #[arg(long, value_name = "METRES", allow_negative_numbers = true, value_parser = parse_tol)]
    pub tol: Option<Real>,
    /// Most iterations, 1 to 10000000 (default 100; 1000 for jt and gd; the arm solver runs on a
    /// 5 ms budget instead).
    #[arg(long = "max-iters", value_name = "N", allow_negative_numbers = true,
          value_parser = |s: &str| crate::options::whole(s, 1, MAX_ITERATIONS))]
    pub max_iters: Option<u64>,
    /// Print one JSON object instead of the report.
    #[arg(long)]
    pub json: bool,
    /// Also write the solved pose: FILE.json gets the joint values (any model); FILE.glb or
    /// FILE.gltf a glTF file with the pose as a one-key animation (a glTF input written back with
    /// its clip's animation replaced, any other model as a new GLB; .gltf for glTF inputs only);
    /// any other name a one-frame BVH file (in the input's channel layout for a BVH model, as
    /// `sinew convert` writes it for a glTF model; `-`: the BVH to standard output, the report
    /// then goes to standard error).
    #[arg(long, value_name = "FILE.bvh|FILE.glb|FILE.json")]
    pub out: Option<PathBuf>,
    /// Let --out overwrite an existing file.
    #[arg(long, requires = "out")]
    pub force: bool,
    /// Add a pose prior (a file from `sinew prior fit`, or `humanoid` for the built-in one); it
    /// shapes every joint it covers. A prior of another skeleton is refused (exit 2).
    #[arg(long, value_name = "PRIOR.json")]
    pub prior: Option<String>,
    /// Weight of the prior [m^2 per nat] (default 1e-6; file units converted by the guessed unit).
    #[arg(long = "prior-weight", value_name = "W", requires = "prior", allow_negative_numbers = true,
          value_parser = crate::cmd::prior::parse_weight)]
    pub prior_weight: Option<Real>,
    /// A closed loop: frame A held at the point x,y,z of frame B's own frame (default: B's
    /// origin), both moved by the joints between the base and each. Repeat for several loops.
    /// Served by the differential methods (auto picks one).
    #[arg(long = "attach", value_name = "A=B[@X,Y,Z]", value_parser = parse_attach)]
    pub attach: Vec<AttachArg>,
    /// Velocity limits for one step from the start pose: every moving coordinate at most this
    /// fast [rad/s; file units/s for a prismatic joint], or `file` for each joint's own URDF
    /// `<limit velocity>` (joints without one unlimited). Needs --dt. Served by the differential
    /// methods (auto picks one).
    #[arg(long = "vel-limit", value_name = "RAD_PER_S|file", requires = "dt",
          allow_negative_numbers = true, value_parser = parse_vel_limit)]
    pub vel_limit: Option<VelLimitArg>,
    /// The step's length for --vel-limit [s], at most 1e6.
    #[arg(long, value_name = "S", requires = "vel_limit", allow_negative_numbers = true,
          value_parser = |s: &str| crate::options::positive_at_most(s, 1e6, "seconds"))]
    pub dt: Option<Real>,
    /// Before solving, compare the goals' Jacobians at the start pose three ways (analytic,
    /// central finite differences, dual numbers) and print the largest difference.
    #[arg(long = "check-jacobian")]
    pub check_jacobian: bool,
    /// List every closed-form solution of one pose goal on a 6R arm of a solved geometry (three
    /// parallel axes as the UR arms, or a spherical wrist), or on a 7R arm with one joint held
    /// (see --free), each flagged within the limits or not.
    #[arg(long = "all-solutions",
          conflicts_with_all = ["method", "prior", "attach", "vel_limit", "out", "check_jacobian", "tol", "max_iters"])]
    pub all_solutions: bool,
    /// With --all-solutions on a 7-joint arm: hold JOINT at VALUE [rad]; without a value, sweep
    /// it over its limits (without --free, the first joint whose holding leaves a solved arm).
    #[arg(long, value_name = "JOINT[=VALUE]", requires = "all_solutions",
          allow_hyphen_values = true, value_parser = crate::cmd::solve_all::parse_free)]
    pub free: Option<crate::cmd::solve_all::FreeArg>,
}

/// What `--hold-base` holds of a base joint.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum HoldBase {
    /// The base joint's position; its own rotation turns with the chain.
    Position,
    /// The base joint's whole frame, position and rotation.
    Pose,
}

impl From<HoldBase> for BaseHold {
    fn from(h: HoldBase) -> BaseHold {
        match h {
            HoldBase::Position => BaseHold::Position,
            HoldBase::Pose => BaseHold::Pose,
        }
    }
}

/// A `--goal JOINT=x,y,z` argument.
#[derive(Clone, Debug, PartialEq)]
pub struct PositionArg {
    /// Joint or frame name.
    pub joint: String,
    /// Target world position.
    pub target: [Real; 3],
}

/// An `--orient JOINT=w,x,y,z` argument.
#[derive(Clone, Debug, PartialEq)]
pub struct OrientArg {
    /// Joint or frame name.
    pub joint: String,
    /// Target world rotation, normalised, `[w, x, y, z]`.
    pub target: [Real; 4],
}

/// An `--attach A=B[@x,y,z]` argument.
#[derive(Clone, Debug, PartialEq)]
pub struct AttachArg {
    /// Frame A, held.
    pub frame: String,
    /// Frame B, that A is held to.
    pub to: String,
    /// The point in B's frame [file units].
    pub point: [Real; 3],
}

/// A `--vel-limit` argument.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum VelLimitArg {
    /// One speed for every coordinate.
    Uniform(Real),
    /// The file's own speeds.
    File,
}

fn parse_attach(s: &str) -> Result<AttachArg, String> {
    let form = "expected A=B or A=B@x,y,z (frame A held at a point of frame B)";
    let Some((a, rest)) = s.split_once('=') else {
        return Err(form.to_string());
    };
    let (b, point) = match rest.split_once('@') {
        Some((b, p)) => {
            let (_, v) = crate::options::named::<3>(&format!("{b}={p}"), "x,y,z")?;
            (b, v)
        }
        None => (rest, [0.0; 3]),
    };
    let (a, b) = (a.trim(), b.trim());
    if a.is_empty() || b.is_empty() {
        return Err(format!("{form}: a frame name is empty"));
    }
    Ok(AttachArg {
        frame: a.to_string(),
        to: b.to_string(),
        point,
    })
}

fn parse_vel_limit(s: &str) -> Result<VelLimitArg, String> {
    if s.trim() == "file" {
        return Ok(VelLimitArg::File);
    }
    crate::options::positive_at_most(s, 1e9, "rad/s (or 'file')").map(VelLimitArg::Uniform)
}

/// The `--from` argument.
#[derive(Clone, Debug, PartialEq)]
pub enum StartPose {
    /// Every channel zero.
    Rest,
    /// A clip frame.
    Frame(usize),
    /// Joint values in model order (the layout of `joint_values`, concatenated).
    Values(Vec<Real>),
    /// A JSON file of joint values.
    File(PathBuf),
}

fn parse_goal(s: &str) -> Result<PositionArg, String> {
    let (joint, target) = crate::options::named::<3>(s, "x,y,z")?;
    Ok(PositionArg { joint, target })
}

fn parse_orient(s: &str) -> Result<OrientArg, String> {
    let (joint, q) = crate::options::named::<4>(s, "w,x,y,z")?;
    let n = q.iter().map(|x| x * x).sum::<Real>().sqrt();
    if !(n > 1e-9 && n.is_finite()) {
        return Err("the quaternion w,x,y,z has zero length".to_string());
    }
    // The same rotation in the form every printed quaternion takes.
    Ok(OrientArg {
        joint,
        target: canonical_wxyz(q.map(|x| x / n)),
    })
}

/// Most iterations `--max-iters` takes.
const MAX_ITERATIONS: u64 = 10_000_000;

/// Largest `--tol` [file units].
const MAX_TOLERANCE: Real = 1e6;

fn parse_from(s: &str) -> Result<StartPose, String> {
    use crate::options::MAX_COORDINATE;
    let t = s.trim();
    if t == "rest" {
        return Ok(StartPose::Rest);
    }
    if let Ok(n) = t.parse::<usize>() {
        return Ok(StartPose::Frame(n));
    }
    if t.to_ascii_lowercase().ends_with(".json") {
        return Ok(StartPose::File(PathBuf::from(s)));
    }
    if t.contains(',') || t.parse::<Real>().is_ok() {
        let mut values = Vec::new();
        for (i, p) in t.split(',').map(str::trim).enumerate() {
            let v: Real = p
                .parse()
                .map_err(|_| format!("joint value {} is '{p}', which is not a number", i + 1))?;
            if !v.is_finite() || v.abs() > MAX_COORDINATE {
                return Err(format!(
                    "joint value {} is '{p}': NaN, infinity and magnitudes over {MAX_COORDINATE:e} are not allowed",
                    i + 1
                ));
            }
            values.push(v);
        }
        return Ok(StartPose::Values(values));
    }
    Err("expected 'rest', a clip frame number (0, 1, ...), joint values q0,q1,... or a FILE.json of joint values".to_string())
}

/// The joint values of a `--from` JSON file (the layout of `sinew::io::joint_values`), read under
/// `--max-file-size`.
pub fn read_joint_values_file(
    path: &std::path::Path,
) -> Result<Vec<(String, Vec<Real>)>, CliError> {
    sinew::io::joint_values::load_joint_values(path, crate::files::max_file_size()).map_err(|e| {
        match e {
            // A file error names the path already.
            sinew::io::joint_values::JointValuesError::File(_) => {
                crate::files::load_error("--from", &e)
            }
            _ => crate::files::load_error(&format!("--from '{}'", path.display()), &e),
        }
    })
}

/// The starting configuration of `--from`, clamped into the joint limits (a warning on standard
/// error names each joint that was moved).
fn start_configuration(loaded: &Loaded, from: &StartPose) -> Result<Vec<Real>, CliError> {
    let model = loaded.model();
    let mut q = match from {
        StartPose::Rest => return Ok(model.neutral()),
        StartPose::Frame(n) => return loaded.clip_frame(*n),
        StartPose::Values(v) => model.config_from_list(v).map_err(|e| {
            if let [x] = v.as_slice() {
                // One number: most likely meant as a clip frame.
                CliError::input(format!(
                    "--from {x}: neither 'rest' nor a clip frame number (0, 1, ...); read as joint values: {e}"
                ))
            } else {
                CliError::input(format!("--from: {e}"))
            }
        })?,
        StartPose::File(path) => {
            let values = read_joint_values_file(path)?;
            let mut q = model.neutral();
            model
                .set_joint_values(&mut q, &values)
                .map_err(|e| CliError::input(format!("--from '{}': {e}", path.display())))?;
            q
        }
    };
    let moved = model
        .clamp_joints_reporting(&mut q)
        .map_err(|e| CliError::input(format!("--from: {e}")))?;
    if !moved.is_empty() {
        let _ = writeln!(
            std::io::stderr(),
            "sinew: warning: --from: clamped into the joint limits: {}",
            moved.join(", ")
        );
    }
    Ok(q)
}

/// The file `solve --out FILE.json` writes.
#[derive(Serialize, Debug)]
struct JointValuesFile<'a> {
    model: &'a str,
    joint_values: &'a JointValues,
}

/// True when `--out` names a joint values file (`.json`, any case).
fn is_json_out(path: &std::path::Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("json"))
}

fn parse_tol(s: &str) -> Result<Real, String> {
    crate::options::positive_at_most(s, MAX_TOLERANCE, "file units (metres for the built-ins)")
}

/// `[w, x, y, z]` as a rotation.
pub fn quat_from_wxyz(q: &[Real; 4]) -> Quat {
    Quat::new_normalize(nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]))
}

/// The goals of the command line, merged per joint: a --goal and an --orient on one joint make
/// one pose goal. Unknown names give the library's error with the nearest names.
pub fn build_goals(
    model: &Model,
    positions: &[PositionArg],
    orients: &[OrientArg],
) -> Result<Vec<Goal>, CliError> {
    let mut merged: Vec<(FrameId, Option<Vec3>, Option<Quat>)> = Vec::new();
    let lookup = |flag: &str, name: &str| {
        model
            .frame(name)
            .map_err(|e| CliError::input(format!("{flag} {name}=...: {e}")))
    };
    for p in positions {
        let f = lookup("--goal", &p.joint)?;
        let v = Vec3::new(p.target[0], p.target[1], p.target[2]);
        match merged.iter_mut().find(|m| m.0 == f) {
            Some((_, Some(_), _)) => {
                return Err(CliError::input(format!(
                    "--goal is given twice for '{}'",
                    p.joint
                )));
            }
            Some(m) => m.1 = Some(v),
            None => merged.push((f, Some(v), None)),
        }
    }
    for o in orients {
        let f = lookup("--orient", &o.joint)?;
        let r = quat_from_wxyz(&o.target);
        match merged.iter_mut().find(|m| m.0 == f) {
            Some((_, _, Some(_))) => {
                return Err(CliError::input(format!(
                    "--orient is given twice for '{}'",
                    o.joint
                )));
            }
            Some(m) => m.2 = Some(r),
            None => merged.push((f, None, Some(r))),
        }
    }
    Ok(merged
        .into_iter()
        .map(|(f, p, r)| {
            let target = match (p, r) {
                (Some(p), Some(r)) => Target::Pose(Iso3::from_parts(p.into(), r)),
                (Some(p), None) => Target::Position(p),
                (None, Some(r)) => Target::Orientation(r),
                (None, None) => unreachable!("every merged goal has a position or a rotation"),
            };
            Goal::new(f, target)
        })
        .collect())
}

/// Adds one relative task per `--attach` (after the goals).
pub fn add_attachments(
    model: &Model,
    problem: &mut Problem,
    attach: &[AttachArg],
) -> Result<(), CliError> {
    for a in attach {
        let frame = |name: &str| {
            model
                .frame(name)
                .map_err(|e| CliError::input(format!("--attach {}={}: {e}", a.frame, a.to)))
        };
        let task = Relative::new(
            model,
            problem.base(),
            frame(&a.frame)?,
            frame(&a.to)?,
            RelativeTarget::Point(Vec3::from(a.point)),
        )
        .map_err(|e| CliError::input(format!("--attach {}={}: {e}", a.frame, a.to)))?;
        problem
            .add_task(model, task)
            .map_err(|e| CliError::input(format!("--attach {}={}: {e}", a.frame, a.to)))?;
    }
    Ok(())
}

/// Runs `sinew solve`.
pub fn run(args: Args, out: &mut dyn Write) -> CmdResult {
    let loaded = models::resolve(&args.model)?;
    let model = loaded.model();
    if args.all_solutions {
        let q = start_configuration(&loaded, &args.from)?;
        let goals = build_goals(model, &args.goals, &args.orients)?;
        let request = crate::cmd::solve_all::Request {
            goals,
            base: args.base.as_deref(),
            hold: args.hold_base.into(),
            free: args.free.as_ref(),
            json: args.json,
        };
        return crate::cmd::solve_all::run(&request, &loaded, &q, out);
    }
    let output = match &args.out {
        Some(path) => {
            let kind = crate::cmd::convert::kind_of(path);
            if let Some(k @ (Kind::Glb | Kind::Gltf)) = kind {
                crate::cmd::convert::check_kind(&loaded, k, "--out", path)?;
            } else if loaded.bvh().is_none() && loaded.gltf().is_none() && !is_json_out(path) {
                return Err(CliError::input(format!(
                    "--out writes a BVH file, but '{}' is not a BVH or glTF model (name a FILE.json for its joint values, or a FILE.glb)",
                    loaded.label
                )));
            }
            Some(Output::new("--out", path, args.force)?)
        }
        None => None,
    };
    let mut stderr = std::io::stderr();
    let out = crate::files::report_writer(output.as_ref(), out, &mut stderr);
    let goals = build_goals(model, &args.goals, &args.orients)?;
    let base = match &args.base {
        Some(name) => model
            .frame(name)
            .map_err(|e| CliError::input(format!("--base {name}: {e}")))?,
        None => loaded.default_base(),
    };
    let mut options = SolveOptions::default();
    if let Some(t) = args.tol {
        options.position_tolerance = t;
    }
    let method_for_iters = match args.method {
        Method::Auto => Method::Lm,
        m => m,
    };
    options.max_iterations = args
        .max_iters
        .map_or(method_for_iters.default_max_iterations(), |n| {
            usize::try_from(n).unwrap_or(usize::MAX)
        });
    let mut problem = Problem::with_base_hold(model, base, goals, options, args.hold_base.into())
        .map_err(solve_error)?;
    add_attachments(model, &mut problem, &args.attach)?;
    crate::cmd::loops::add(&loaded, &mut problem)?;
    if let (Some(v), Some(dt)) = (args.vel_limit, args.dt) {
        let source = match v {
            VelLimitArg::Uniform(v) => VelocitySource::Uniform(v),
            VelLimitArg::File => {
                if !model.joints().iter().any(|j| j.velocity_limit.is_some()) {
                    return Err(CliError::input(format!(
                        "--vel-limit file: '{}' gives no joint a velocity limit",
                        loaded.label
                    )));
                }
                VelocitySource::Model
            }
        };
        problem
            .limits
            .set_velocity(model, dt, source)
            .map_err(|e| CliError::input(format!("--vel-limit: {e}")))?;
    }
    let mut q = start_configuration(&loaded, &args.from)?;
    let jacobian_max_diff = args
        .check_jacobian
        .then(|| sinew::autodiff::max_jacobian_difference(model, &problem, &q))
        .transpose()?;
    let (method, bias, report) = match &args.prior {
        Some(p) => crate::cmd::prior::solve_with_prior(
            &loaded,
            problem.clone(),
            args.method,
            p,
            args.prior_weight,
            &mut q,
        )?,
        None => run_method(&loaded, &problem, args.method, &mut q)?,
    };

    let mut ws = Workspace::new(model);
    forward_kinematics(model, &q, &mut ws)?;
    let goals = goal_results(model, &ws, &args.goals, &args.orients);
    let attachments = attachment_results(model, &ws, &problem, &args.attach)?;
    let closures = crate::cmd::loops::results(&loaded, &ws)?;
    let joints = frame_poses_of(model, &ws)?;
    let joint_values = JointValues(model.joint_values(&q).map_err(KinematicsError::from)?);

    if let (Some(output), Some(path)) = (&output, &args.out) {
        if is_json_out(path) {
            write_joint_values(model.name(), &joint_values, output)?;
        } else if let Some(bvh) = loaded.bvh()
            && !matches!(
                crate::cmd::convert::kind_of(path),
                Some(Kind::Glb | Kind::Gltf)
            )
        {
            write_bvh(bvh, &q, output)?;
        } else {
            let kind = crate::cmd::convert::kind_of(path).unwrap_or(Kind::Bvh);
            let frame_time = loaded.clip().map_or(1.0 / 30.0, |c| c.frame_time);
            crate::cmd::convert::write_clip(
                &loaded,
                &[q.to_vec()],
                frame_time,
                kind,
                [2, 0, 1],
                "--out",
                output,
            )?;
        }
    }

    let base_name = model.frame_info(base)?.name.clone();
    let time_us = crate::output::tidy_us(report.time.as_secs_f64() * 1e6);
    if args.json {
        write_json(
            out,
            &SolveJson {
                status: report.status.as_str(),
                method: method.name(),
                base: base_name,
                iterations: report.iterations,
                time_us,
                goals,
                attachments: attachments.clone(),
                closures: closures.clone(),
                escapes: report.escapes,
                joints,
                joint_values,
                jacobian_max_diff,
            },
        )?;
    } else {
        let how = match (args.method, bias) {
            (Method::Auto, true) => " (auto: a character, with a pull toward the rest pose)",
            (Method::Auto, false) if loaded.is_robot() => " (auto: a robot)",
            (Method::Auto, false) => " (auto)",
            _ => "",
        };
        writeln!(out, "status      {}", report.status)?;
        writeln!(out, "method      {}{how}", method.name())?;
        writeln!(out, "base        {base_name}")?;
        writeln!(out, "iterations  {}", report.iterations)?;
        if report.escapes > 0 {
            writeln!(
                out,
                "escapes     {} (from a stall: chains bent, joints moved off their stops)",
                report.escapes
            )?;
        }
        writeln!(out, "time        {}", fmt_us(time_us))?;
        if let Some(d) = jacobian_max_diff {
            writeln!(
                out,
                "jacobian    analytic, finite differences and dual numbers agree to {d:.1e}"
            )?;
        }
        for g in &goals {
            match g {
                GoalJson::Position {
                    joint,
                    target,
                    reached,
                    error,
                    ..
                } => writeln!(
                    out,
                    "goal        {} position {} reached {} error {}",
                    table_name(joint),
                    fmt3(target, 4),
                    fmt3(reached, 6),
                    fmt_err(*error)
                )?,
                GoalJson::Orientation {
                    joint,
                    target,
                    reached,
                    error_rad,
                    ..
                } => writeln!(
                    out,
                    "goal        {} orientation {} reached {} error {} rad",
                    table_name(joint),
                    fmt4(target, 4),
                    fmt4(reached, 6),
                    fmt_err(*error_rad)
                )?,
            }
        }
        for a in &attachments {
            writeln!(
                out,
                "attach      {} held at {} of {} error {}",
                table_name(&a.frame),
                fmt3(&a.point, 4),
                table_name(&a.to),
                fmt_err(a.error)
            )?;
        }
        for c in &closures {
            writeln!(
                out,
                "loop        {} error {}",
                table_name(&c.name),
                fmt_err(c.error)
            )?;
        }
        if let Some(output) = &output {
            writeln!(out, "written     {}", output.display())?;
        }
        writeln!(out, "pose (world, file units):")?;
        write_pose_table(out, &joints)?;
    }
    if report.status == Status::Unreachable {
        let _ = writeln!(
            std::io::stderr(),
            "sinew: a target is out of reach from the base; the closest pose found was printed"
        );
        return Ok(Outcome::Unreachable);
    }
    Ok(Outcome::Done)
}

/// Writes `q` as a one-frame BVH file in the input's layout. The text is made (and checked:
/// every number finite) before the destination is touched.
fn write_bvh(bvh: &sinew::io::bvh::Bvh, q: &[Real], output: &Output) -> Result<(), CliError> {
    let mut text = Vec::new();
    bvh.write(&[q.to_vec()], &mut text).map_err(|e| {
        CliError::other(format!(
            "--out: cannot write the solved pose as BVH: {e}; nothing was written to {}",
            output.display()
        ))
    })?;
    output.write("--out", |w| w.write_all(&text))
}

/// Writes the joint values as `{"model": ..., "joint_values": {...}}`. The text is made (and
/// checked: every number finite) before the destination is touched.
fn write_joint_values(
    model: &str,
    joint_values: &JointValues,
    output: &Output,
) -> Result<(), CliError> {
    if let Some((name, _)) = joint_values
        .0
        .iter()
        .find(|(_, v)| v.iter().any(|x| !x.is_finite()))
    {
        return Err(CliError::other(format!(
            "--out: joint '{name}' has a value that is not finite; nothing was written to {}",
            output.display()
        )));
    }
    let file = JointValuesFile {
        model,
        joint_values,
    };
    let mut text = serde_json::to_vec_pretty(&file)
        .map_err(|e| CliError::other(format!("cannot encode JSON: {e}")))?;
    text.push(b'\n');
    output.write("--out", |w| w.write_all(&text))
}
