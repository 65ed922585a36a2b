//! `sinew bench`: the benchmark tables, and the robot-arm pose IK protocol on any target file.
//!
//! Times are wall-clock around each solve call only (models, problems and targets are made
//! before the clock starts), on the calling thread. Medians and means are over all targets of a
//! row. A success is checked independently of the solver, after the clock: forward kinematics
//! of the returned configuration through `kinematics::forward_kinematics` on the model, every
//! goal against its target with the row's tolerances (and for the arms and the character rows,
//! the joint limits and the base held); the solver's own verdict is counted beside it
//! (`converged_pct`). The
//! clip-editing section times whole edits of a folder of clips (read before the clock) on rayon
//! pools of 1 and 2 threads.

use crate::cmd::edit::{self, Clip};
use crate::cmd::solve::{Method, make_solver};
use crate::output::{tidy, tidy_us};
use crate::{CliError, CmdResult, Outcome};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use sinew::humanoid::HumanoidMap;
use sinew::io::bvh::{BvhOptions, from_document, from_text, parse, to_string};
use sinew::io::urdf::{UrdfOptions, parse_urdf};
use sinew::kinematics::{Workspace, anchor_base, forward_kinematics};
use sinew::math::{Iso3, Quat, Real, Rng, Vec3};
use sinew::model::{Chain, JointKind, Model, ModelBuilder};
use sinew::motion::edit::EditSpec;
use sinew::solver::arm::ArmIk;
use sinew::solver::{Differential, Goal, Problem, SolveOptions, Solver, Status, StepRule, Target};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Benchmark solvers: `sinew bench` prints the table of methods x problems and the clip-editing
/// throughput (`sinew edit --lock-feet` on a folder of clips, 1 and 2 threads); `sinew bench arm`
/// runs the robot-arm pose IK protocol on a target file.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(subcommand)]
    what: Option<What>,
    /// Targets per row of the table, 1 to 100000 (arm rows use up to 1000 from the shared sets).
    #[arg(long, default_value_t = 200, allow_negative_numbers = true,
          value_parser = |s: &str| crate::options::whole(s, 1, MAX_TABLE_TARGETS as u64).map(|n| n as usize))]
    targets: usize,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    json: bool,
    /// Run only one section of the table.
    #[arg(long, value_enum, value_name = "SECTION")]
    only: Option<Section>,
    /// The folder of BVH clips for the clip-editing section (default: ../shared/data/bvh when it
    /// exists, else data/bvh, else the built-in walk).
    #[arg(long, value_name = "DIR")]
    clips: Option<PathBuf>,
}

/// A section of the table.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
enum Section {
    /// The full-body rig tracking the walk (limbs from the clip pose, and warm from the last
    /// frame).
    Rig,
    /// `sinew edit --lock-feet` on every clip of a folder, on a pool of 1 thread and of 2.
    Edit,
    /// Full-body solves with the built-in mixture pose prior (5 effectors, warm from the last
    /// frame), the prior solver against the generic solver with the prior as a task.
    Prior,
    /// CCD and FABRIK on a chain of 100 ball joints (0.1 m bones), fixed reachable targets from a
    /// straight and a bent start.
    Chain,
}

#[derive(clap::Subcommand, Debug)]
enum What {
    /// The robot-arm pose IK protocol (../shared/bench): success %, median and mean µs.
    Arm(ArmArgs),
    /// Every closed-form solution of each target of an arm set: solutions per target, median
    /// and mean µs per solve.
    Analytic(crate::cmd::bench_analytic::AnalyticArgs),
}

/// Where the solve starts.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
enum Start {
    /// The mid-point of the joint limits.
    Mid,
    /// The file's `qstart` columns.
    Random,
}

impl Start {
    /// The name on the command line: `mid`, `random`.
    fn name(self) -> &'static str {
        match self {
            Start::Mid => "mid",
            Start::Random => "random",
        }
    }
}

#[derive(clap::Args, Debug)]
struct ArmArgs {
    /// The robot: a .urdf file, or a built-in arm (panda, ur5, iiwa).
    urdf: String,
    /// The chain's base link.
    #[arg(long)]
    base: String,
    /// The chain's tip link.
    #[arg(long)]
    tip: String,
    /// Target file: columns q0..q{n-1}, px,py,pz, qx,qy,qz,qw (tip pose in the base frame), qstart0..
    #[arg(long)]
    targets: PathBuf,
    /// Start configuration.
    #[arg(long, value_enum, default_value_t = Start::Mid)]
    start: Start,
    /// Time budget per target [ms], more than 0 and at most 1000: the run takes at most about
    /// targets x budget.
    #[arg(long, default_value_t = 5.0, allow_negative_numbers = true,
          value_parser = parse_budget_ms)]
    budget_ms: f64,
    /// Write one row per target: index,status,time_us,q0,... (`-` for standard output, the
    /// report then goes to standard error).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Overwrite --out if it exists.
    #[arg(long)]
    force: bool,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
    /// Start every solve from the seed itself, not from the closed-form solution nearest it
    /// (for chains with a closed form: the UR arms, the Panda and the iiwa).
    #[arg(long = "no-analytic-seed")]
    no_analytic_seed: bool,
}

/// Most targets per row of the table.
const MAX_TABLE_TARGETS: u64 = 100_000;
/// Largest `bench arm --budget-ms`.
const MAX_BUDGET_MS: f64 = 1000.0;

/// `--budget-ms`: a number of milliseconds in (0, 1000].
fn parse_budget_ms(s: &str) -> Result<f64, String> {
    let ms: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("expected a number of milliseconds, got '{s}'"))?;
    if ms.is_finite() && ms > 0.0 && ms <= MAX_BUDGET_MS {
        Ok(ms)
    } else {
        Err(format!(
            "the budget per target must be more than 0 and at most {MAX_BUDGET_MS} ms, got {s}"
        ))
    }
}

const PANDA: &str = include_str!("../../../../data/urdf/franka_panda.urdf");
const UR5: &str = include_str!("../../../../data/urdf/ur5.urdf");
const IIWA: &str = include_str!("../../../../data/urdf/kuka_iiwa14.urdf");
const PANDA_CSV: &str = include_str!("../../../../data/bench/panda.csv");
const UR5_CSV: &str = include_str!("../../../../data/bench/ur5.csv");
const IIWA_CSV: &str = include_str!("../../../../data/bench/iiwa.csv");
const HUMANOID: &str = include_str!("../../../../data/bvh/games105_walk60.bvh");

/// The built-in arms: name, URDF, base, tip, target set.
pub(crate) const ARMS: [(&str, &str, &str, &str, &str); 3] = [
    ("panda", PANDA, "panda_link0", "panda_link8", PANDA_CSV),
    ("ur5", UR5, "base_link", "tool0", UR5_CSV),
    ("iiwa", IIWA, "lbr_iiwa_link_0", "lbr_iiwa_link_7", IIWA_CSV),
];

/// One target of an arm set.
pub(crate) struct ArmTarget {
    /// The tip pose in the chain's base frame.
    pub(crate) pose: Iso3,
    /// The start configuration.
    pub(crate) qstart: Vec<Real>,
    /// The configuration that made the target (the `q0..` columns, any case), when the file has
    /// them.
    pub(crate) q: Option<Vec<Real>>,
}

pub(crate) fn parse_targets(
    text: &str,
    dof: usize,
    name: &str,
) -> Result<Vec<ArmTarget>, CliError> {
    let mut lines = text.lines();
    let header = lines
        .next()
        .ok_or_else(|| CliError::input(format!("{name}: empty target file")))?;
    let cols: Vec<&str> = header.split(',').map(str::trim).collect();
    let idx = |c: &str| {
        cols.iter().position(|h| *h == c).ok_or_else(|| {
            CliError::input(format!(
                "{name}: no column '{c}' in the header (the chain has {dof} joints)"
            ))
        })
    };
    let p = [idx("px")?, idx("py")?, idx("pz")?];
    let r = [idx("qx")?, idx("qy")?, idx("qz")?, idx("qw")?];
    let qs: Vec<usize> = (0..dof)
        .map(|k| idx(&format!("qstart{k}")))
        .collect::<Result<_, _>>()?;
    let made: Option<Vec<usize>> = (0..dof)
        .map(|k| {
            let c = format!("q{k}");
            cols.iter()
                .position(|h| h.trim_start_matches('\u{feff}').eq_ignore_ascii_case(&c))
        })
        .collect();
    let mut out = Vec::new();
    for (i, line) in lines.enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let v: Vec<Real> = line
            .split(',')
            .map(|x| x.trim().parse::<Real>())
            .collect::<Result<_, _>>()
            .map_err(|e| CliError::input(format!("{name}: line {}: {e}", i + 2)))?;
        if v.len() != cols.len() || v.iter().any(|x| !x.is_finite()) {
            return Err(CliError::input(format!(
                "{name}: line {}: expected {} finite numbers",
                i + 2,
                cols.len()
            )));
        }
        let quat = nalgebra::Quaternion::new(v[r[3]], v[r[0]], v[r[1]], v[r[2]]);
        if quat.norm() < 1e-9 {
            return Err(CliError::input(format!(
                "{name}: line {}: zero quaternion",
                i + 2
            )));
        }
        out.push(ArmTarget {
            pose: Iso3::from_parts(
                Vec3::new(v[p[0]], v[p[1]], v[p[2]]).into(),
                Quat::new_normalize(quat),
            ),
            qstart: qs.iter().map(|&c| v[c]).collect(),
            q: made.as_ref().map(|m| m.iter().map(|&c| v[c]).collect()),
        });
    }
    Ok(out)
}

/// Results of one row.
#[derive(Clone, Debug, Default)]
struct Row {
    problem: String,
    method: String,
    n: usize,
    success: usize,
    converged: usize,
    iterations: Vec<usize>,
    times_us: Vec<f64>,
}

impl Row {
    fn new(problem: &str, method: &str) -> Self {
        Row {
            problem: problem.into(),
            method: method.into(),
            ..Default::default()
        }
    }
    /// One target: `ok` as checked independently, `converged` as the solver reported.
    fn add(&mut self, ok: bool, converged: bool, iterations: usize, t: Duration) {
        self.n += 1;
        self.success += usize::from(ok);
        self.converged += usize::from(converged);
        self.iterations.push(iterations);
        self.times_us.push(t.as_secs_f64() * 1e6);
    }
    fn success_pct(&self) -> f64 {
        100.0 * self.success as f64 / self.n.max(1) as f64
    }
    fn converged_pct(&self) -> f64 {
        100.0 * self.converged as f64 / self.n.max(1) as f64
    }
    fn median_us(&self) -> f64 {
        let mut t = self.times_us.clone();
        t.sort_by(|a, b| a.total_cmp(b));
        if t.is_empty() {
            return 0.0;
        }
        let m = t.len() / 2;
        if t.len().is_multiple_of(2) {
            0.5 * (t[m - 1] + t[m])
        } else {
            t[m]
        }
    }
    fn mean_us(&self) -> f64 {
        self.times_us.iter().sum::<f64>() / self.times_us.len().max(1) as f64
    }
    fn mean_iterations(&self) -> f64 {
        self.iterations.iter().sum::<usize>() as f64 / self.iterations.len().max(1) as f64
    }
    fn json(&self) -> serde_json::Value {
        serde_json::json!({
            "problem": self.problem, "method": self.method, "n": self.n,
            "success_pct": tidy(self.success_pct(), 3),
            "converged_pct": tidy(self.converged_pct(), 3), "mean_iterations": tidy(self.mean_iterations(), 3),
            "median_us": tidy_us(self.median_us()), "mean_us": tidy_us(self.mean_us()),
        })
    }
}

/// A progress bar on standard error, drawn only when that is a terminal, and never in `--json`
/// mode; the time shown goes on while a slow target runs.
fn progress(total: u64, json: bool) -> ProgressBar {
    if json {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(total);
    bar.enable_steady_tick(Duration::from_millis(500));
    bar.set_style(
        ProgressStyle::with_template("{prefix:>24} [{bar:30}] {pos}/{len} {elapsed} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar
}

/// The arm protocol check: position and orientation error of `q` by the model's own FK, and
/// every joint within its limits.
fn arm_success(
    model: &Model,
    chain: &Chain,
    qfull: &[Real],
    target: &Iso3,
    ws: &mut Workspace,
) -> bool {
    forward_kinematics(model, qfull, ws);
    let x = ws.frame_pose(model, chain.base).inverse() * ws.frame_pose(model, chain.effector);
    let pe = (x.translation.vector - target.translation.vector).norm();
    let oe = x.rotation.angle_to(&target.rotation);
    pe < 1e-5 && oe < 1e-4 && model.within_limits(qfull, 0.0)
}

/// The independent check of a character or chain row: forward kinematics of `q` on the model,
/// every goal within the problem's tolerances of its target (position goals by distance,
/// orientations by the angle between the rotations), the base frame where it was in the start
/// configuration `start` (within the same tolerances) and every joint within its limits.
fn goals_met(model: &Model, p: &Problem, start: &[Real], q: &[Real], ws: &mut Workspace) -> bool {
    let (tol_p, tol_o) = (
        p.options.position_tolerance,
        p.options.orientation_tolerance,
    );
    forward_kinematics(model, start, ws);
    let base_before = ws.frame_pose(model, p.base());
    forward_kinematics(model, q, ws);
    let base = ws.frame_pose(model, p.base());
    let held = (base.translation.vector - base_before.translation.vector).norm() <= tol_p
        && base.rotation.angle_to(&base_before.rotation) <= tol_o;
    let met = p.goals().iter().all(|g| {
        let x = ws.frame_pose(model, g.frame);
        let near = |t: &Vec3| (x.translation.vector - t).norm() <= tol_p;
        let turned = |r: &Quat| x.rotation.angle_to(r) <= tol_o;
        match &g.target {
            Target::Position(t) => near(t),
            Target::Orientation(r) => turned(r),
            Target::Pose(t) => near(&t.translation.vector) && turned(&t.rotation),
            Target::Aim { axis, point } => {
                let d = point - x.translation.vector;
                let a = x.rotation * axis.normalize();
                d.norm() < 1e-12 || a.angle(&d) <= tol_o
            }
        }
    });
    held && met && model.within_limits(q, 1e-9)
}

fn urdf_model(xml: &str, name: &str) -> Result<Model, CliError> {
    parse_urdf(xml, &UrdfOptions::default())
        .map(|l| l.model)
        .map_err(|e| CliError::input(format!("{name}: {e}")))
}

/// One target's result: status, time [µs], chain configuration.
type Solution = (Status, f64, Vec<Real>);

/// Runs the protocol with the arm fast path; returns the row and the solutions.
fn run_arm(
    model: &Model,
    chain: &Chain,
    targets: &[ArmTarget],
    start: Start,
    budget: Duration,
    analytic_seed: bool,
    label: &str,
    bar: &ProgressBar,
) -> Result<(Row, Vec<Solution>), CliError> {
    let mut ik = ArmIk::new(model, chain).map_err(|e| CliError::input(format!("{label}: {e}")))?;
    ik.options.time_budget = budget;
    ik.options.analytic_seed = analytic_seed;
    let n = ik.dof();
    let mut mid = vec![0.0; n];
    ik.mid_configuration(&mut mid);
    let mut out = vec![0.0; n];
    let mut ws = Workspace::new(model);
    let mut qfull = model.neutral();
    let mut row = Row::new(label, "sinew arm (LM + restarts)");
    let mut sols = Vec::with_capacity(targets.len());
    for t in targets {
        let seed = if start == Start::Mid { &mid } else { &t.qstart };
        if seed.len() != n {
            return Err(CliError::input(format!(
                "{label}: the target file has {} start values, the chain {n} joints",
                seed.len()
            )));
        }
        let clock = Instant::now();
        let r = ik.solve_seeded(&t.pose, seed, &mut out);
        let dt = clock.elapsed();
        for (k, cj) in chain.joints.iter().enumerate() {
            qfull[model.joint(cj.joint).q_index] = out[k];
        }
        let ok = dt <= budget && arm_success(model, chain, &qfull, &t.pose, &mut ws);
        row.add(ok, r.status == Status::Converged, r.iterations, dt);
        sols.push((r.status, dt.as_secs_f64() * 1e6, out.clone()));
        bar.inc(1);
    }
    Ok((row, sols))
}

/// The same protocol with the generic Levenberg-Marquardt of the shared loop plus restarts
/// until the budget: the baseline measured in the same run.
fn run_arm_generic(
    model: &Model,
    chain: &Chain,
    targets: &[ArmTarget],
    budget: Duration,
    label: &str,
    bar: &ProgressBar,
) -> Result<Row, CliError> {
    let mut ws = Workspace::new(model);
    let mut row = Row::new(label, "generic LM + restarts");
    let mut solver = Differential::lm();
    solver.restarts = 1000;
    let opts = SolveOptions {
        position_tolerance: 1e-5,
        orientation_tolerance: 1e-4,
        max_iterations: 60,
        time_budget: Some(budget),
        ..Default::default()
    };
    let mut ik = ArmIk::new(model, chain).map_err(|e| CliError::input(format!("{label}: {e}")))?;
    ik.options.time_budget = budget;
    let mut mid = vec![0.0; ik.dof()];
    ik.mid_configuration(&mut mid);
    let mut q0 = model.neutral();
    for (k, cj) in chain.joints.iter().enumerate() {
        q0[model.joint(cj.joint).q_index] = mid[k];
    }
    forward_kinematics(model, &q0, &mut ws);
    let world_from_base = ws.frame_pose(model, chain.base);
    let mut problem = Problem::new(
        model,
        chain.base,
        vec![Goal::new(
            chain.effector,
            Target::Pose(world_from_base * targets[0].pose),
        )],
        opts,
    )
    .map_err(|e| CliError::input(format!("{label}: {e}")))?;
    let mut q = q0.clone();
    for t in targets {
        problem
            .set_target(0, Target::Pose(world_from_base * t.pose))
            .map_err(|e| CliError::input(e.to_string()))?;
        q.copy_from_slice(&q0);
        let clock = Instant::now();
        let r = solver
            .solve(model, &problem, &mut ws, &mut q)
            .map_err(|e| CliError::other(e.to_string()))?;
        let dt = clock.elapsed();
        let ok = dt <= budget && arm_success(model, chain, &q, &t.pose, &mut ws);
        row.add(ok, r.status == Status::Converged, r.iterations, dt);
        bar.inc(1);
    }
    Ok(row)
}

fn run_arm_cmd(a: ArmArgs, out: &mut dyn Write) -> CmdResult {
    let output = match &a.out {
        Some(p) => Some(crate::files::Output::new("--out", p, a.force)?),
        None => None,
    };
    let mut stderr = std::io::stderr();
    let out = crate::files::report_writer(output.as_ref(), out, &mut stderr);
    let model = match ARMS
        .iter()
        .find(|x| crate::models::is_builtin_name(&a.urdf, x.0))
    {
        Some(arm) => urdf_model(arm.1, arm.0)?,
        None => {
            let text = crate::files::read_text(Path::new(&a.urdf), "the robot")?;
            urdf_model(&text, &a.urdf)?
        }
    };
    let chain =
        Chain::by_name(&model, &a.base, &a.tip).map_err(|e| CliError::input(e.to_string()))?;
    let text = crate::files::read_text(&a.targets, "--targets")?;
    let targets = parse_targets(&text, chain.joints.len(), &a.targets.display().to_string())?;
    if targets.is_empty() {
        return Err(CliError::input("the target file has no rows"));
    }
    let budget = Duration::from_secs_f64(a.budget_ms * 1e-3);
    let bar = progress(targets.len() as u64, a.json);
    bar.set_prefix("arm");
    // Each solve stops at its budget (checked every iteration), so this bounds the run.
    bar.set_message(format!(
        "at most about {:.0} s ({} targets x {} ms)",
        (targets.len() as f64 * a.budget_ms * 1e-3).ceil(),
        targets.len(),
        a.budget_ms
    ));
    let (row, sols) = run_arm(
        &model,
        &chain,
        &targets,
        a.start,
        budget,
        !a.no_analytic_seed,
        &a.urdf,
        &bar,
    )?;
    bar.finish_and_clear();
    if let Some(output) = &output {
        let mut s = String::from("index,status,time_us");
        for k in 0..chain.joints.len() {
            s.push_str(&format!(",q{k}"));
        }
        s.push('\n');
        for (i, (st, t, q)) in sols.iter().enumerate() {
            s.push_str(&format!("{i},{},{t:.3}", st.as_str()));
            for x in q {
                s.push_str(&format!(",{x}"));
            }
            s.push('\n');
        }
        output.write("--out", |w| w.write_all(s.as_bytes()))?;
    }
    if a.json {
        let mut j = row.json();
        j["start"] = serde_json::json!(a.start.name());
        writeln!(out, "{j}")?;
    } else {
        writeln!(
            out,
            "{} {} -> {}: {} targets, start {}, budget {} ms",
            a.urdf,
            a.base,
            a.tip,
            row.n,
            a.start.name(),
            a.budget_ms
        )?;
        writeln!(
            out,
            "success {:.1} %  median {:.1} µs  mean {:.1} µs  mean iterations {:.1}",
            row.success_pct(),
            row.median_us(),
            row.mean_us(),
            row.mean_iterations()
        )?;
    }
    Ok(Outcome::Done)
}

/// A serial chain of `n` ball joints with random bone lengths (the FABRIK paper's setting).
fn ball_chain(n: usize, seed: u64) -> Model {
    let mut rng = Rng::new(seed);
    let mut b = ModelBuilder::new(format!("chain{n}"));
    b.frame("base", None, Iso3::identity());
    let mut parent: Option<String> = None;
    for i in 0..n {
        let name = format!("j{i}");
        let len = if i == 0 { 0.0 } else { rng.range(0.5, 1.5) };
        b.joint(
            &name,
            parent.as_deref(),
            JointKind::Spherical,
            Iso3::translation(0.0, len, 0.0),
        );
        parent = Some(name);
    }
    b.frame("tip", parent.as_deref(), Iso3::translation(0.0, 1.0, 0.0));
    b.finish().expect("a valid chain")
}

/// Bones of the long chain of the `chain` section.
const LONG_CHAIN_BONES: usize = 100;
/// Its bone length [m].
const LONG_CHAIN_BONE: Real = 0.1;
/// Its targets: fixed points within its 10 m reach.
const LONG_CHAIN_TARGETS: [[Real; 3]; 8] = [
    [3.0, 4.0, 2.0],
    [-5.0, 3.0, 1.0],
    [2.0, -6.0, 3.0],
    [0.0, 5.0, 5.0],
    [6.0, 0.0, -3.0],
    [-2.0, -2.0, -7.0],
    [1.0, 8.0, 1.0],
    [-4.0, -6.0, 2.0],
];
/// The methods of the `chain` section.
const LONG_CHAIN_METHODS: [&str; 2] = ["ccd", "fabrik"];

/// A serial chain of `n` ball joints from the world frame `base`, each bone `len` along y, no
/// limits; the root joint is the chain's first joint, so it turns with the others.
fn uniform_chain(n: usize, len: Real) -> Model {
    let mut b = ModelBuilder::new(format!("chain{n}"));
    b.frame("base", None, Iso3::identity());
    let mut parent: Option<String> = None;
    for i in 0..n {
        let name = format!("j{i}");
        let offset = if i == 0 { 0.0 } else { len };
        b.joint(
            &name,
            parent.as_deref(),
            JointKind::Spherical,
            Iso3::translation(0.0, offset, 0.0),
        );
        parent = Some(name);
    }
    b.frame("tip", parent.as_deref(), Iso3::translation(0.0, len, 0.0));
    b.finish().expect("a valid chain")
}

/// The long-chain rows: each method on every target from the straight rest pose and from a bent
/// start (every joint turned 0.05 rad about x and 0.03 rad about z, a gentle helix), default
/// options (tolerance 1e-4 m, 100 iterations). A success is the tip within tolerance of the
/// target by forward kinematics of the returned configuration, whatever the status says.
fn run_long_chain(bar: &ProgressBar) -> Vec<Row> {
    let m = uniform_chain(LONG_CHAIN_BONES, LONG_CHAIN_BONE);
    let tip = m.frame("tip").expect("tip");
    let base = m.frame("base").expect("base");
    let straight = m.neutral();
    let mut bent = m.neutral();
    let turn = Quat::from_scaled_axis(Vec3::new(0.05, 0.0, 0.03));
    for j in m.joints() {
        bent[j.q_index..j.q_index + 4].copy_from_slice(turn.coords.as_slice());
    }
    let opts = SolveOptions::default();
    let mut rows = Vec::new();
    let mut check = Workspace::new(&m);
    for (start_name, start) in [("straight", &straight), ("bent", &bent)] {
        let label = format!(
            "chain of {LONG_CHAIN_BONES} ball joints, {LONG_CHAIN_BONE} m bones, {start_name} start"
        );
        for method in LONG_CHAIN_METHODS {
            let mut solver = solver_for(method);
            let mut ws = Workspace::new(&m);
            let mut row = Row::new(&label, method);
            let mut q = m.neutral();
            for t in LONG_CHAIN_TARGETS {
                let target = Vec3::new(t[0], t[1], t[2]);
                let p = Problem::new(
                    &m,
                    base,
                    vec![Goal::new(tip, Target::Position(target))],
                    opts.clone(),
                )
                .expect("valid problem");
                q.copy_from_slice(start);
                let clock = Instant::now();
                let r = solver.solve(&m, &p, &mut ws, &mut q);
                let dt = clock.elapsed();
                forward_kinematics(&m, &q, &mut check);
                let reached =
                    (check.frame_position(&m, tip) - target).norm() <= opts.position_tolerance;
                let converged = r.as_ref().is_ok_and(|r| r.status == Status::Converged);
                let iterations = r.map_or(0, |r| r.iterations);
                row.add(reached, converged, iterations, dt);
                bar.inc(1);
            }
            rows.push(row);
        }
    }
    rows
}

/// The character and chain solvers of the table: `solve --method NAME` with its defaults.
fn solver_for(name: &str) -> Box<dyn Solver> {
    let method = <Method as clap::ValueEnum>::from_str(name, false).expect("a method name");
    make_solver(method).expect("a method other than auto")
}

const CHAIN_METHODS: [&str; 7] = ["ccd", "fabrik", "jt", "pinv", "dls", "sdls", "lm"];

/// The GAMES-105 course tasks on the humanoid in its rest pose (root at the origin).
/// A course task: label, base frame, position goals.
type CourseTask = (
    &'static str,
    &'static str,
    &'static [(&'static str, [Real; 3])],
);

const COURSE: [CourseTask; 3] = [
    (
        "course task (a): base RootJoint, left hand",
        "RootJoint",
        &[("lWrist_end", [0.5, 0.75, 0.5])],
    ),
    (
        "course task (b): base left toe, left hand",
        "lToeJoint_end",
        &[("lWrist_end", [0.5, 0.5, 0.5])],
    ),
    (
        "course task (c): base left toe, both hands",
        "lToeJoint_end",
        &[
            ("lWrist_end", [0.5, 0.5, 0.5]),
            ("rWrist_end", [0.0, 0.5, 0.5]),
        ],
    ),
];

/// Each course task is solved this many times (from the rest pose) for its timing.
const COURSE_REPEATS: usize = 20;

/// Runs `problems` (each a problem and its start) with `method`.
fn run_rows(
    model: &Model,
    problems: &[(Problem, Vec<Real>)],
    method: &str,
    label: &str,
    bar: &ProgressBar,
) -> Row {
    let mut ws = Workspace::new(model);
    let mut solver = solver_for(method);
    let mut row = Row::new(label, method);
    let mut q = model.neutral();
    for (p, start) in problems {
        q.copy_from_slice(start);
        let clock = Instant::now();
        let r = solver.solve(model, p, &mut ws, &mut q);
        let dt = clock.elapsed();
        match r {
            Ok(r) => {
                let ok = goals_met(model, p, start, &q, &mut ws);
                row.add(ok, r.status == Status::Converged, r.iterations, dt)
            }
            Err(_) => row.add(false, false, 0, dt),
        }
        bar.inc(1);
    }
    row
}

fn chain_problems(n: usize, count: usize) -> (Model, Vec<(Problem, Vec<Real>)>) {
    let m = ball_chain(n, 1000 + n as u64);
    let mut ws = Workspace::new(&m);
    let tip = m.frame("tip").expect("tip");
    let base = m.frame("base").expect("base");
    let mut rng = Rng::new(7 + n as u64);
    let opts = SolveOptions {
        max_iterations: 1000,
        ..Default::default()
    };
    let problems = (0..count)
        .map(|_| {
            let q = m.random_with(&mut rng);
            forward_kinematics(&m, &q, &mut ws);
            let t = ws.frame_position(&m, tip);
            let p = Problem::new(
                &m,
                base,
                vec![Goal::new(tip, Target::Position(t))],
                opts.clone(),
            )
            .expect("valid problem");
            (p, m.neutral())
        })
        .collect();
    (m, problems)
}

/// Humanoid reach targets: effector positions of clip frames, moved so that the base frame sits
/// where it is in the rest pose (so every target is reachable from the rest pose's base).
fn humanoid_problems(
    model: &Model,
    frames: &[Vec<Real>],
    base: &str,
    effectors: &[&str],
    count: usize,
) -> Result<Vec<(Problem, Vec<Real>)>, CliError> {
    let err = |e: String| CliError::other(e);
    let bf = model.frame(base).map_err(|e| err(e.to_string()))?;
    let rest = model.neutral();
    let mut ws = Workspace::new(model);
    forward_kinematics(model, &rest, &mut ws);
    let base_rest = ws.frame_pose(model, bf);
    let effs: Vec<_> = effectors
        .iter()
        .map(|e| model.frame(e))
        .collect::<Result<_, _>>()
        .map_err(|e| err(e.to_string()))?;
    let opts = SolveOptions {
        max_iterations: 1000,
        ..Default::default()
    };
    // The chains the solves move, the base joint's rotation included when it turns.
    let chains: Vec<Chain> = {
        let goals = effs
            .iter()
            .map(|&f| Goal::new(f, Target::Position(Vec3::zeros())))
            .collect();
        Problem::new(model, bf, goals, opts.clone())
            .map_err(|e| err(e.to_string()))?
            .chains()
            .to_vec()
    };
    let anchor_chain = &chains[0];
    let step = (frames.len() / count.max(1)).max(1);
    let mut out = Vec::new();
    for clip_q in frames.iter().step_by(step).take(count) {
        // The rest pose with the chains' joints as in the clip frame, re-anchored so that the
        // base stays where the rest pose has it.
        let mut q = rest.clone();
        for c in &chains {
            for cj in &c.joints {
                let j = model.joint(cj.joint);
                // A free base joint keeps its rest translation: the base stays put.
                let from = if c.moves_dof(model, cj.joint, 0) {
                    0
                } else {
                    3
                };
                q[j.q_index + from..j.q_index + j.kind.nq()]
                    .copy_from_slice(&clip_q[j.q_index + from..j.q_index + j.kind.nq()]);
            }
        }
        forward_kinematics(model, &q, &mut ws);
        anchor_base(model, &mut q, &mut ws, anchor_chain, &base_rest);
        let goals = effs
            .iter()
            .map(|&f| Goal::new(f, Target::Position(ws.frame_position(model, f))))
            .collect();
        out.push((
            Problem::new(model, bf, goals, opts.clone()).map_err(|e| err(e.to_string()))?,
            rest.clone(),
        ));
    }
    Ok(out)
}

fn run_table(args: &Args, out: &mut dyn Write) -> CmdResult {
    let n = args.targets;
    // Everything, or one section.
    let all = args.only.is_none();
    let want = |s: Section| args.only.is_none_or(|o| o == s);
    // The clips are read (and a bad --clips refused) before anything is timed.
    let edit_clips = if want(Section::Edit) {
        Some(edit_clips(args.clips.as_deref())?)
    } else {
        None
    };
    let humanoid = from_text(HUMANOID, "games105_walk60", &BvhOptions::default())
        .map_err(|e| CliError::other(e.to_string()))?;
    let hm = &humanoid.model;
    let reach: [(&str, &str, &[&str]); 4] = [
        (
            "humanoid arm limb (shoulder-elbow-wrist)",
            "lShoulder",
            &["lWrist"],
        ),
        ("humanoid reach, 1 effector", "RootJoint", &["lWrist_end"]),
        (
            "humanoid reach, 2 effectors",
            "lToeJoint_end",
            &["lWrist_end", "rWrist_end"],
        ),
        (
            "humanoid reach, 4 effectors",
            "lToeJoint_end",
            &[
                "lWrist_end",
                "rWrist_end",
                "torso_head_end",
                "rToeJoint_end",
            ],
        ),
    ];
    // The arm rows always run the whole shared target sets.
    let arm_n = 1000;
    let mut total = 0;
    if all {
        total += ARMS.len() * 2 * arm_n
            + reach.len() * (CHAIN_METHODS.len() + 1) * n
            + COURSE.len() * CHAIN_METHODS.len() * COURSE_REPEATS
            + 3 * CHAIN_METHODS.len() * n;
    }
    if want(Section::Rig) {
        total += 4 * humanoid.clip.len();
    }
    if want(Section::Prior) {
        total += 3 * PRIOR_PASSES * humanoid.clip.len();
    }
    if want(Section::Chain) {
        total += 2 * LONG_CHAIN_METHODS.len() * LONG_CHAIN_TARGETS.len();
    }
    if let Some((_, clips)) = &edit_clips {
        total += EDIT_RUNS * clips.iter().map(|c| c.bvh.clip.len()).sum::<usize>();
    }
    let bar = progress(total as u64, args.json);
    let mut rows = Vec::new();
    let budget = Duration::from_millis(5);
    for (name, xml, base, tip, csv) in ARMS.into_iter().filter(|_| all) {
        let model = urdf_model(xml, name)?;
        let chain =
            Chain::by_name(&model, base, tip).map_err(|e| CliError::other(e.to_string()))?;
        let targets = parse_targets(csv, chain.joints.len(), name)?;
        let targets = &targets[..arm_n.min(targets.len())];
        let label = format!("arm pose, {name} (start mid)");
        bar.set_prefix(format!("arm {name}"));
        rows.push(
            run_arm(
                &model,
                &chain,
                targets,
                Start::Mid,
                budget,
                true,
                &label,
                &bar,
            )?
            .0,
        );
        rows.push(run_arm_generic(
            &model, &chain, targets, budget, &label, &bar,
        )?);
    }
    for (label, base, effs) in reach.into_iter().filter(|_| all) {
        let problems = humanoid_problems(hm, &humanoid.clip.frames, base, effs, n)?;
        bar.set_prefix(label.to_string());
        if effs.len() == 1 && base == "lShoulder" {
            rows.push(run_rows(hm, &problems, "two-bone", label, &bar));
        } else {
            bar.inc(n as u64);
        }
        for m in CHAIN_METHODS {
            rows.push(run_rows(hm, &problems, m, label, &bar));
        }
    }
    for (label, base, goals) in COURSE.into_iter().filter(|_| all) {
        let bf = hm.frame(base).map_err(|e| CliError::other(e.to_string()))?;
        let goals = goals
            .iter()
            .map(|(f, p)| {
                Ok(Goal::new(
                    hm.frame(f)?,
                    Target::Position(Vec3::new(p[0], p[1], p[2])),
                ))
            })
            .collect::<Result<Vec<_>, sinew::model::ModelError>>()
            .map_err(|e| CliError::other(e.to_string()))?;
        let opts = SolveOptions {
            max_iterations: 1000,
            ..Default::default()
        };
        let p = Problem::new(hm, bf, goals, opts).map_err(|e| CliError::other(e.to_string()))?;
        let problems: Vec<(Problem, Vec<Real>)> = (0..COURSE_REPEATS)
            .map(|_| (p.clone(), hm.neutral()))
            .collect();
        bar.set_prefix(label.to_string());
        for m in CHAIN_METHODS {
            rows.push(run_rows(hm, &problems, m, label, &bar));
        }
    }
    if want(Section::Rig) {
        bar.set_prefix("full-body rig");
        rows.push(run_rig(&humanoid, false, &bar)?);
        rows.push(run_rig(&humanoid, true, &bar)?);
    }
    if want(Section::Prior) {
        bar.set_prefix("full-body prior");
        rows.extend(run_prior(&humanoid, &bar)?);
    }
    for len in [5, 10, 30].into_iter().filter(|_| all) {
        let (m, problems) = chain_problems(len, n);
        let label = format!("chain of {len} ball joints");
        bar.set_prefix(label.clone());
        for meth in CHAIN_METHODS {
            rows.push(run_rows(&m, &problems, meth, &label, &bar));
        }
    }
    if want(Section::Chain) {
        bar.set_prefix("long chain");
        rows.extend(run_long_chain(&bar));
    }
    let edit = match &edit_clips {
        Some((source, clips)) => Some(run_edit_section(source, clips, &bar)?),
        None => None,
    };
    bar.finish_and_clear();
    if args.json {
        let mut j = serde_json::json!({ "rows": rows.iter().map(Row::json).collect::<Vec<_>>() });
        if let Some(e) = &edit {
            j["edit"] = e.json();
        }
        writeln!(out, "{j}")?;
        return Ok(Outcome::Done);
    }
    if !rows.is_empty() {
        writeln!(
            out,
            "sinew bench: tolerance 1e-4 (arms: 1e-5 m and 1e-4 rad within 5 ms); times per solve on one thread"
        )?;
    }
    let mut last = String::new();
    for r in &rows {
        if r.problem != last {
            writeln!(out, "\n{}  ({} targets)", r.problem, r.n)?;
            writeln!(
                out,
                "  {:<28} {:>9} {:>10} {:>11} {:>10}",
                "method", "success %", "mean iter", "median µs", "mean µs"
            )?;
            last = r.problem.clone();
        }
        writeln!(
            out,
            "  {:<28} {:>9.1} {:>10.1} {:>11.1} {:>10.1}",
            r.method,
            r.success_pct(),
            r.mean_iterations(),
            r.median_us(),
            r.mean_us()
        )?;
    }
    // Ratios of the arm path against the baseline measured in the same run.
    if all {
        writeln!(out)?;
    }
    for pair in rows.chunks(2).take(ARMS.len()).filter(|_| all) {
        if let [a, b] = pair {
            writeln!(
                out,
                "{}: sinew arm median is {:.1}x faster than the generic LM baseline of this run (means {:.1}x)",
                a.problem,
                b.median_us() / a.median_us().max(1e-9),
                b.mean_us() / a.mean_us().max(1e-9)
            )?;
        }
    }
    // The prior solver against the generic solver with the prior task, same run.
    let prior_rows: Vec<&Row> = rows
        .iter()
        .filter(|r| r.problem.starts_with("full-body solve with the gmm-8"))
        .collect();
    if let [fast, generic, ..] = prior_rows.as_slice() {
        writeln!(
            out,
            "full-body prior: the prior solver's median is {:.1}x faster than the generic solver with the prior task of this run (means {:.1}x)",
            generic.median_us() / fast.median_us().max(1e-9),
            generic.mean_us() / fast.mean_us().max(1e-9)
        )?;
    }
    if let Some(e) = &edit {
        e.write(out, !rows.is_empty())?;
    }
    Ok(Outcome::Done)
}

/// Where the clip-editing section takes its clips from, and the clips (read and with their
/// humanoid roles): the folder given, else `../shared/data/bvh` when it exists, else `data/bvh`,
/// else the built-in walk.
fn edit_clips(dir: Option<&Path>) -> Result<(String, Vec<Clip>), CliError> {
    let dir = match dir {
        Some(d) if !d.is_dir() => {
            return Err(CliError::input(format!(
                "--clips: '{}' is not a folder",
                d.display()
            )));
        }
        Some(d) => Some(d.to_path_buf()),
        None => ["../shared/data/bvh", "data/bvh"]
            .iter()
            .map(PathBuf::from)
            .find(|p| p.is_dir()),
    };
    match dir {
        Some(d) => {
            let clips = edit::bvh_files(&d)?
                .iter()
                .map(|p| edit::load_clip(p, None))
                .collect::<Result<Vec<_>, _>>()?;
            Ok((d.display().to_string(), clips))
        }
        None => {
            let doc = parse(HUMANOID).map_err(|e| CliError::other(e.message))?;
            let bvh = from_document(doc.clone(), "games105_walk60", &BvhOptions::default())
                .map_err(|e| CliError::other(e.to_string()))?;
            let map =
                HumanoidMap::detect(&bvh.model).map_err(|e| CliError::other(e.to_string()))?;
            let clip = Clip {
                path: PathBuf::from("games105_walk60.bvh"),
                bvh,
                doc,
                map,
            };
            Ok(("the built-in walk".into(), vec![clip]))
        }
    }
}

/// The clip-editing throughput: frames per second on a pool of 1 thread and of 2.
struct EditBench {
    source: String,
    clips: usize,
    frames: usize,
    /// Threads and wall time [s].
    runs: Vec<(usize, f64)>,
}

impl EditBench {
    fn fps(&self, k: usize) -> f64 {
        self.frames as f64 / self.runs[k].1.max(1e-12)
    }
    /// Frames per second on 2 threads over 1 thread.
    fn ratio(&self) -> f64 {
        self.fps(1) / self.fps(0).max(1e-12)
    }
    fn json(&self) -> serde_json::Value {
        serde_json::json!({
            "command": "sinew edit --lock-feet", "source": self.source, "clips": self.clips,
            "frames": self.frames, "repeats": EDIT_REPEATS,
            "runs": self.runs.iter().enumerate().map(|(k, (t, secs))| serde_json::json!({
                "threads": t, "seconds": tidy(*secs, 6), "frames_per_s": tidy(self.fps(k), 1),
            })).collect::<Vec<_>>(),
            "ratio_2_over_1": tidy(self.ratio(), 3),
        })
    }
    fn write(&self, out: &mut dyn Write, gap: bool) -> Result<(), CliError> {
        if gap {
            writeln!(out)?;
        }
        writeln!(
            out,
            "clip editing: sinew edit --lock-feet on {} clip{} from {} ({} frames; solving and BVH text in memory, clips read before the clock; median of {EDIT_REPEATS} runs)",
            self.clips,
            if self.clips == 1 { "" } else { "s" },
            self.source,
            self.frames
        )?;
        writeln!(
            out,
            "  {:>7} {:>10} {:>10}",
            "threads", "seconds", "frames/s"
        )?;
        for (k, (t, secs)) in self.runs.iter().enumerate() {
            writeln!(out, "  {t:>7} {secs:>10.3} {:>10.0}", self.fps(k))?;
        }
        writeln!(
            out,
            "  frames/s on 2 threads / 1 thread: {:.2}x (clips are edited in parallel, each on one thread)",
            self.ratio()
        )?;
        Ok(())
    }
}

/// Timed runs of the clip-editing section per pool size (after one untimed warm-up run); the
/// median is reported.
const EDIT_REPEATS: usize = 3;

/// Runs of the clip-editing section over all clips: the warm-up and the timed ones.
const EDIT_RUNS: usize = 1 + 2 * EDIT_REPEATS;

/// Runs the lock-feet edit of `sinew edit` on every clip, as `sinew edit` does on a folder (the
/// clips in parallel), on a pool of 1 thread and one of 2: each clip solved, put back into its
/// own channel layout and written as BVH text to memory. One untimed warm-up run on the 1-thread
/// pool, then the two pools take turns, [`EDIT_REPEATS`] timed runs each; the median time counts.
fn run_edit_section(
    source: &str,
    clips: &[Clip],
    bar: &ProgressBar,
) -> Result<EditBench, CliError> {
    let spec = EditSpec {
        lock_feet: true,
        ..EditSpec::default()
    };
    let frames = clips.iter().map(|c| c.bvh.clip.len()).sum();
    let pools = [1, 2]
        .into_iter()
        .map(|threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .map(|p| (threads, p))
                .map_err(|e| CliError::other(format!("cannot start {threads} threads: {e}")))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let run = |pool: &rayon::ThreadPool| -> Result<f64, CliError> {
        let clock = Instant::now();
        let bytes: Vec<usize> = pool.install(|| {
            clips
                .par_iter()
                .map(|c| {
                    let (_, doc) = edit::edit_document(c, &spec, bar)?;
                    Ok(to_string(&doc)
                        .map_err(|e| CliError::other(format!("cannot write the edited clip: {e}")))?
                        .len())
                })
                .collect::<Result<Vec<_>, CliError>>()
        })?;
        let seconds = clock.elapsed().as_secs_f64();
        if bytes.contains(&0) {
            return Err(CliError::other("an edited clip wrote no BVH text"));
        }
        Ok(seconds)
    };
    bar.set_prefix("clip editing, warm-up");
    run(&pools[0].1)?;
    let mut times = vec![Vec::with_capacity(EDIT_REPEATS); pools.len()];
    for _ in 0..EDIT_REPEATS {
        for (k, (threads, pool)) in pools.iter().enumerate() {
            bar.set_prefix(format!("clip editing, {threads} thr"));
            times[k].push(run(pool)?);
        }
    }
    let runs = pools
        .iter()
        .zip(&mut times)
        .map(|((threads, _), t)| {
            t.sort_by(|a, b| a.total_cmp(b));
            (*threads, t[t.len() / 2])
        })
        .collect();
    Ok(EditBench {
        source: source.into(),
        clips: clips.len(),
        frames,
        runs,
    })
}

/// The full-body rig (two-bone arms and legs with anatomical hinges, head look-at) tracking the
/// humanoid's walk frame by frame. Targets the rig can reach are made first: for each frame, the
/// rig solves from the clip pose toward the clip's hand and foot positions, and the effector
/// positions it reaches become that frame's targets (the anatomical hinges cannot always
/// reproduce mocap exactly). Then, timed, each frame is solved again: the body follows the clip,
/// and the limbs start either where the previous frame left them (`warm`) or at the clip pose.
/// A success is every effector within 1e-4 m.
fn run_rig(bvh: &sinew::io::bvh::Bvh, warm: bool, bar: &ProgressBar) -> Result<Row, CliError> {
    use sinew::humanoid::{HumanoidMap, Role, Side};
    use sinew::limit::anatomical::{AnatomicalLimits, LimitPreset};
    use sinew::rig::{EffectorGoal, Rig, RigDesc};
    let m = &bvh.model;
    let err = |e: String| CliError::other(e);
    let map = HumanoidMap::detect(m).map_err(|e| err(e.to_string()))?;
    let limits = AnatomicalLimits::new(m, &map, &LimitPreset::humanoid());
    let mut rig =
        Rig::new(m, map.clone(), limits, RigDesc::humanoid()).map_err(|e| err(e.to_string()))?;
    let sides = [Side::Left, Side::Right];
    let effectors = [
        Role::Hand(Side::Left),
        Role::Hand(Side::Right),
        Role::Foot(Side::Left),
        Role::Foot(Side::Right),
    ];
    let tips: Vec<_> = effectors
        .iter()
        .map(|r| map.require(*r))
        .collect::<Result<_, _>>()
        .map_err(|e| err(e.to_string()))?;
    let head = map.require(Role::Head).map_err(|e| err(e.to_string()))?;
    let mut limb_joints = Vec::new();
    for side in sides {
        for r in [
            Role::UpperArm(side),
            Role::Forearm(side),
            Role::Hand(side),
            Role::Thigh(side),
            Role::Shin(side),
            Role::Foot(side),
        ] {
            limb_joints.push(map.require(r).map_err(|e| err(e.to_string()))?);
        }
    }
    let mut ws = Workspace::new(m);
    let mut q = bvh.clip.frames[0].clone();
    let set_goals = |rig: &mut Rig, targets: &[Vec3], look: Vec3| -> Result<(), CliError> {
        for (r, t) in effectors.iter().zip(targets) {
            *rig.goal_mut(*r)
                .ok_or_else(|| err(format!("the rig has no {r:?} goal")))? = EffectorGoal::at(*t);
        }
        rig.set_look_at(Some(look), 1.0);
        Ok(())
    };
    // Reachable targets, and the look-at point ahead of the head, per frame.
    let mut frames = Vec::with_capacity(bvh.clip.len());
    for frame in &bvh.clip.frames {
        forward_kinematics(m, frame, &mut ws);
        let body = map.body_frame(m);
        let look = ws.joint_pose(head).translation.vector + body.forward + body.left * 0.3;
        let clip_targets: Vec<Vec3> = tips
            .iter()
            .map(|&j| ws.joint_pose(j).translation.vector)
            .collect();
        set_goals(&mut rig, &clip_targets, look)?;
        q.copy_from_slice(frame);
        rig.solve(&mut ws, &mut q).map_err(|e| err(e.to_string()))?;
        forward_kinematics(m, &q, &mut ws);
        let reached: Vec<Vec3> = tips
            .iter()
            .map(|&j| ws.joint_pose(j).translation.vector)
            .collect();
        frames.push((reached, look));
        bar.inc(1);
    }
    let mut row = Row::new(
        "full-body rig: hands, feet, head look-at (walk frames)",
        if warm {
            "rig, limbs warm from last frame"
        } else {
            "rig, limbs from the clip pose"
        },
    );
    let mut prev = bvh.clip.frames[0].clone();
    for (frame, (targets, look)) in bvh.clip.frames.iter().zip(&frames) {
        set_goals(&mut rig, targets, *look)?;
        q.copy_from_slice(frame);
        for &j in limb_joints.iter().filter(|_| warm) {
            let jt = m.joint(j);
            q[jt.q_index..jt.q_index + jt.kind.nq()]
                .copy_from_slice(&prev[jt.q_index..jt.q_index + jt.kind.nq()]);
        }
        let clock = Instant::now();
        let r = rig.solve(&mut ws, &mut q).map_err(|e| err(e.to_string()))?;
        let dt = clock.elapsed();
        // Checked by forward kinematics of the pose the rig returns.
        forward_kinematics(m, &q, &mut ws);
        let ok = tips
            .iter()
            .zip(targets)
            .all(|(&j, t)| (ws.joint_pose(j).translation.vector - t).norm() <= 1e-4);
        row.add(ok, r.position_error <= 1e-4, 1, dt);
        prev.copy_from_slice(&q);
        bar.inc(1);
    }
    Ok(row)
}

/// Passes over the clip in the prior section (each after an untimed one).
const PRIOR_PASSES: usize = 2;

/// Full-body solves with the built-in 8-component pose prior on the humanoid's walk: five
/// effectors (the humanoid map's head, hands and feet) at the clip's positions, each frame
/// warm-started from the previous frame's solution, weight 1e-6 m^2/nat, tolerance 1 mm,
/// stopping once the goals are met and the last step lowered the cost by at most 1e-3 of it.
/// Rows: [`PriorSolver`](sinew::prior::PriorSolver), the generic Levenberg-Marquardt
/// `Differential` with the prior as a task (the baseline of the same run), and the same without
/// the prior, taking turns frame by frame (each tracking from its own last pose). A success is a
/// converged solve.
fn run_prior(bvh: &sinew::io::bvh::Bvh, bar: &ProgressBar) -> Result<Vec<Row>, CliError> {
    use sinew::prior::eval::{EffectorSet, frame_tracks, preset_effectors};
    use sinew::prior::{PriorSolver, PriorTask};
    let err = |e: String| CliError::other(e);
    let prior = crate::cmd::prior::builtin_prior()?;
    let model = bvh
        .model
        .with_frame("bench_world", None, Iso3::identity())
        .map_err(|e| err(e.to_string()))?;
    let eff = preset_effectors(&model, EffectorSet::Five).map_err(|e| err(e.to_string()))?;
    let frames = eff
        .frames
        .iter()
        .map(|f| model.frame(f))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| err(e.to_string()))?;
    let mut ws = Workspace::new(&model);
    let targets = frame_tracks(&model, &bvh.clip.frames, &frames);
    let goals = frames
        .iter()
        .map(|f| Goal::new(*f, Target::Position(Vec3::zeros())))
        .collect();
    let options = SolveOptions {
        position_tolerance: 1e-3,
        ..Default::default()
    };
    let world = model.frame("bench_world").map_err(|e| err(e.to_string()))?;
    let mut problem =
        Problem::new(&model, world, goals, options).map_err(|e| err(e.to_string()))?;
    let task = || PriorTask::new(&prior, &model, 1e-6).map_err(|e| err(e.to_string()));
    let joints: Vec<_> = task()?.features().joints().collect();
    problem.move_joints(&model, &joints);
    let label = format!(
        "full-body solve with the gmm-8 pose prior: walk, {} effectors, warm from the last frame, 1 mm",
        frames.len()
    );
    // The three solvers take turns frame by frame, each tracking the walk from its own last
    // pose, so that they are timed under the same conditions.
    let mut solvers: Vec<Box<dyn Solver>> = Vec::new();
    for kind in 0..3 {
        solvers.push(match kind {
            0 => Box::new(PriorSolver::new(task()?)),
            _ => {
                let mut s = Differential::new(StepRule::LevenbergMarquardt { lambda0: 1e-6 });
                if kind == 1 {
                    s.tasks.push(Box::new(task()?));
                }
                Box::new(s)
            }
        });
    }
    let mut rows: Vec<Row> = [
        "prior solver",
        "differential lm + prior task",
        "lm, no prior",
    ]
    .iter()
    .map(|m| Row::new(&label, m))
    .collect();
    let mut qs = vec![bvh.clip.frames[0].clone(); solvers.len()];
    for pass in 0..=PRIOR_PASSES {
        for t in &targets {
            for (i, p) in t.iter().enumerate() {
                problem
                    .set_target(i, Target::Position(*p))
                    .map_err(|e| err(e.to_string()))?;
            }
            for ((solver, q), row) in solvers.iter_mut().zip(&mut qs).zip(&mut rows) {
                let clock = Instant::now();
                let r = solver
                    .solve(&model, &problem, &mut ws, q)
                    .map_err(|e| err(e.to_string()))?;
                let dt = clock.elapsed();
                if pass > 0 {
                    forward_kinematics(&model, q, &mut ws);
                    let ok = frames.iter().zip(t).all(|(&f, p)| {
                        (ws.frame_position(&model, f) - p).norm()
                            <= problem.options.position_tolerance
                    });
                    row.add(ok, r.status == Status::Converged, r.iterations, dt);
                    bar.inc(1);
                }
            }
        }
    }
    Ok(rows)
}

/// Runs `sinew bench`.
pub fn run(args: Args, out: &mut dyn Write) -> CmdResult {
    match args.what {
        Some(What::Arm(a)) => run_arm_cmd(a, out),
        Some(What::Analytic(a)) => crate::cmd::bench_analytic::run(a, out),
        None => run_table(&args, out),
    }
}
