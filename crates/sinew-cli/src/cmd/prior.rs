//! `sinew prior fit|eval`: pose priors learned from BVH clips, and their held-out evaluation;
//! also the `--prior` option of `sinew solve` and the demo's reach with and without the built-in
//! humanoid prior.
//!
//! A prior file is refused on a skeleton it was not fitted on, with an error naming the missing or
//! different joints (exit 2).

use crate::cmd::method::{Method, solve_error};
use crate::files::Output;
use crate::models::Loaded;
use crate::output::write_json;
use crate::{CliError, CmdResult, Outcome};
use serde::Serialize;
use sinew::io::bvh::{Bvh, BvhOptions, load_bvh};
use sinew::kinematics::Workspace;
use sinew::math::Real;
use sinew::prior::eval::{
    EffectorSet, Effectors, EvalOptions, EvalReport, Method as EvalMethod, TestClip, evaluate,
    preset_effectors,
};
use sinew::prior::{FitOptions, PosePrior, PriorError, TrainingClip};
use sinew::solver::{Problem, SolveReport};
use std::io::Write;
use std::path::{Path, PathBuf};

/// The default weight of a prior in a solve [m^2 per nat].
const DEFAULT_WEIGHT_M2: Real = sinew::method::DEFAULT_PRIOR_WEIGHT_M2;

/// Fit pose priors to BVH clips and evaluate them on held-out clips.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(subcommand)]
    command: PriorCommand,
}

#[derive(clap::Subcommand, Debug)]
enum PriorCommand {
    /// Fit a Gaussian (--components 1) or a Gaussian mixture to the poses of BVH clips of one
    /// skeleton and write it as JSON.
    Fit(FitArgs),
    /// Reconstruct whole poses of held-out clips from a few effector positions with and without
    /// priors, and print MPJPE [cm], joint-angle error [deg], effector error [mm] and solve time
    /// [us] per method.
    Eval(EvalArgs),
}

#[derive(clap::Args, Debug)]
struct FitArgs {
    /// Training clips (.bvh), all of one skeleton.
    #[arg(value_name = "CLIP.bvh", required = true)]
    clips: Vec<PathBuf>,
    /// Mixture components (1: a single Gaussian with shrinkage).
    #[arg(long, default_value_t = 8, allow_negative_numbers = true, value_parser = |s: &str| whole_u32(s, 1, 256))]
    components: u32,
    /// Add each frame's left/right mirror image.
    #[arg(long)]
    mirror: bool,
    /// Use every N-th frame.
    #[arg(long, default_value_t = 1, allow_negative_numbers = true, value_parser = |s: &str| whole_u32(s, 1, 1_000_000))]
    stride: u32,
    /// Most EM iterations.
    #[arg(long = "max-iters", default_value_t = 200, allow_negative_numbers = true, value_parser = |s: &str| whole_u32(s, 1, 1_000_000))]
    max_iters: u32,
    /// Seed of the k-means++ start (a whole number >= 0).
    #[arg(long, default_value_t = 1, allow_negative_numbers = true,
          value_parser = |s: &str| crate::options::whole(s, 0, u64::MAX))]
    seed: u64,
    /// Where to write the prior (JSON; `-` for standard output, the report then goes to standard
    /// error).
    #[arg(long, value_name = "PRIOR.json")]
    out: PathBuf,
    /// Overwrite an existing --out file.
    #[arg(long)]
    force: bool,
}

#[derive(clap::Args, Debug)]
struct EvalArgs {
    /// A prior file, or `humanoid` for the built-in one. Repeat to compare several.
    #[arg(long, value_name = "PRIOR.json", required = true)]
    prior: Vec<String>,
    /// Test clips (.bvh), of the skeleton the priors were fitted on, not used in fitting.
    #[arg(value_name = "CLIP.bvh", required = true)]
    clips: Vec<PathBuf>,
    /// Effector frames, comma-separated, or a preset: `5` (head, hands, feet), `vr` (head,
    /// hands and the root position), `hands`. The presets take the joints the humanoid map
    /// gives those roles (GAMES-105: torso_head, lWrist, rWrist, lAnkle, rAnkle).
    #[arg(long, value_name = "NAME,NAME,...", default_value = "5")]
    effectors: String,
    /// Also give the root position (with named effectors).
    #[arg(long)]
    root: bool,
    /// Use every N-th frame.
    #[arg(long, default_value_t = 1, allow_negative_numbers = true, value_parser = |s: &str| whole_u32(s, 1, 1_000_000))]
    stride: u32,
    /// Start each frame from the previous frame's solution instead of the placed rest pose.
    #[arg(long)]
    warm: bool,
    /// Prior weight [m^2 per nat].
    #[arg(long = "prior-weight", value_name = "W", default_value_t = DEFAULT_WEIGHT_M2,
          allow_negative_numbers = true, value_parser = parse_weight)]
    prior_weight: Real,
    /// Length unit [m per file unit] (default: guessed from the skeleton's height).
    #[arg(long, value_name = "M", allow_negative_numbers = true,
          value_parser = |s: &str| crate::options::positive_at_most(s, 1e3, "metres per file unit"))]
    unit: Option<Real>,
    /// Print JSON instead of the table.
    #[arg(long)]
    json: bool,
}

/// Runs `sinew prior`.
pub fn run(args: Args, out: &mut dyn Write) -> CmdResult {
    match args.command {
        PriorCommand::Fit(a) => fit(a, out),
        PriorCommand::Eval(a) => eval(a, out),
    }
}

fn load_clip(path: &Path) -> Result<Bvh, CliError> {
    let opts = BvhOptions {
        max_file_size: crate::files::max_file_size(),
        ..BvhOptions::default()
    };
    load_bvh(path, &opts).map_err(|e| crate::files::load_error("cannot load BVH clip", &e))
}

/// A whole number for a `u32` option (see [`crate::options::whole`]).
fn whole_u32(s: &str, min: u32, max: u32) -> Result<u32, String> {
    crate::options::whole(s, min.into(), max.into()).map(|v| v as u32)
}

/// Largest prior weight accepted [m^2 per nat].
const MAX_WEIGHT_M2: Real = 1e6;

/// A `--prior-weight` value: a number > 0 [m^2 per nat].
pub fn parse_weight(s: &str) -> Result<Real, String> {
    crate::options::positive_at_most(s, MAX_WEIGHT_M2, "m^2 per nat")
}

/// A prior error: a skeleton mismatch or a bad file is bad input (exit 2).
fn prior_error(e: PriorError) -> CliError {
    CliError::input(e.to_string())
}

/// The built-in humanoid prior.
pub fn builtin_prior() -> Result<PosePrior, CliError> {
    PosePrior::from_json(sinew::io::builtin::HUMANOID_PRIOR)
        .map_err(|e| CliError::other(e.to_string()))
}

/// Loads a prior file, or the built-in humanoid prior for `humanoid` when no file of that name
/// exists (the rule of [`crate::models::is_builtin_name`]).
pub fn load_prior(arg: &str) -> Result<PosePrior, CliError> {
    if crate::models::is_builtin_name(arg, "humanoid") {
        return builtin_prior();
    }
    PosePrior::load_limited(Path::new(arg), crate::files::max_file_size())
        .map_err(|e| crate::files::load_error("", &e))
}

fn fit(a: FitArgs, out: &mut dyn Write) -> CmdResult {
    let output = Output::new("--out", &a.out, a.force)?;
    let mut stderr = std::io::stderr();
    let out = crate::files::report_writer(Some(&output), out, &mut stderr);
    let clips: Vec<Bvh> = a
        .clips
        .iter()
        .map(|p| load_clip(p))
        .collect::<Result<_, _>>()?;
    let names: Vec<String> = a
        .clips
        .iter()
        .map(|p| {
            p.file_stem()
                .map_or_else(|| p.display().to_string(), |s| s.to_string_lossy().into())
        })
        .collect();
    let training: Vec<TrainingClip> = clips
        .iter()
        .zip(&names)
        .map(|(b, n)| TrainingClip::new(n, &b.model, &b.clip.frames))
        .collect();
    let opts = FitOptions {
        components: a.components as usize,
        mirror: a.mirror,
        frame_stride: a.stride as usize,
        max_iterations: a.max_iters as usize,
        seed: a.seed,
        ..Default::default()
    };
    let bar = indicatif::ProgressBar::new(opts.max_iterations as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("EM {bar:30} {pos}/{len} iterations  {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let (prior, report) = PosePrior::fit(&training, &opts, &mut |i, it| {
        bar.set_position(i as u64 + 1);
        bar.set_message(format!(
            "log-likelihood {:.4} nats/frame",
            it.log_likelihood
        ));
    })
    .map_err(prior_error)?;
    bar.finish_and_clear();
    let json = prior.to_json();
    output.write("--out", |w| w.write_all(json.as_bytes()))?;
    writeln!(
        out,
        "{}: {} features of {} joints, {} frames{}",
        prior.name(),
        prior.mixture().dim(),
        prior.layout().specs().len(),
        report.frames,
        if a.mirror {
            " (with mirror images)"
        } else {
            ""
        }
    )?;
    for (i, it) in report.iterations.iter().enumerate() {
        writeln!(
            out,
            "iteration {:>3}  log-likelihood {:>12.6}  penalised {:>12.6} [nats/frame]",
            i + 1,
            it.log_likelihood,
            it.objective
        )?;
    }
    if let Some(l) = report.shrinkage {
        writeln!(out, "shrinkage toward the diagonal {l:.4}")?;
    }
    writeln!(
        out,
        "{} {}",
        if report.converged || opts.components == 1 {
            "converged; written"
        } else {
            "stopped at the iteration limit; written"
        },
        output.display()
    )?;
    Ok(Outcome::Done)
}

/// The `prior eval --json` object.
#[derive(Serialize)]
struct EvalJson {
    effectors: Vec<String>,
    root_position: bool,
    frames: usize,
    warm_start: bool,
    methods: Vec<MethodJson>,
}

#[derive(Serialize)]
struct MethodJson {
    name: String,
    /// The `--prior` argument of a prior's row.
    #[serde(skip_serializing_if = "Option::is_none")]
    prior: Option<String>,
    mpjpe_cm: Real,
    angle_deg: Real,
    effector_mm: Real,
    time_us: Real,
    /// Fraction of the solves that converged.
    converged: Real,
}

fn eval(a: EvalArgs, out: &mut dyn Write) -> CmdResult {
    let priors: Vec<PosePrior> = a
        .prior
        .iter()
        .map(|p| load_prior(p))
        .collect::<Result<_, _>>()?;
    let clips: Vec<Bvh> = a
        .clips
        .iter()
        .map(|p| load_clip(p))
        .collect::<Result<_, _>>()?;
    // Refuse a prior on a skeleton it does not fit before any work.
    for (p, name) in priors.iter().zip(&a.prior) {
        for (c, path) in clips.iter().zip(&a.clips) {
            p.bind(&c.model).map_err(|e| {
                CliError::input(format!("--prior {name} on {}: {e}", path.display()))
            })?;
        }
    }
    let model = &clips[0].model;
    let effectors = match EffectorSet::from_name(&a.effectors) {
        Some(set) => preset_effectors(model, set).map_err(prior_error)?,
        None => Effectors {
            frames: a
                .effectors
                .split(',')
                .map(|s| s.trim().to_string())
                .collect(),
            root_position: a.root,
        },
    };
    for f in &effectors.frames {
        model
            .frame(f)
            .map_err(|e| CliError::input(format!("--effectors: {e}")))?;
    }
    let tests: Vec<TestClip> = clips
        .iter()
        .zip(&a.clips)
        .map(|(b, p)| TestClip {
            name: p.to_str().unwrap_or("clip"),
            model: &b.model,
            frames: &b.clip.frames,
        })
        .collect();
    let mut methods = vec![EvalMethod::DlsRest, EvalMethod::DlsNullspace];
    methods.extend(priors.iter().map(EvalMethod::Prior));
    let opts = EvalOptions {
        frame_stride: a.stride as usize,
        warm_start: a.warm,
        metres_per_unit: a.unit,
        prior_weight_m2: a.prior_weight,
        ..Default::default()
    };
    let mut report = evaluate(&tests, &effectors, &methods, &opts).map_err(prior_error)?;
    // Rows by file: two priors of the same kind would both be `gmm-8`.
    let baselines = methods.len() - priors.len();
    for (m, arg) in report.methods[baselines..].iter_mut().zip(&a.prior) {
        m.name = format!("{} ({arg})", m.name);
    }
    if a.json {
        write_json(out, &eval_json(&report, &a.prior, a.warm))?;
    } else {
        writeln!(
            out,
            "start: {}",
            if a.warm {
                "the previous frame's solution (the first frame from the placed rest pose)"
            } else {
                "the rest pose placed by the yaw and translation fit of the effectors (priors: also the two best-placed component means, keeping the lowest objective)"
            }
        )?;
        write!(out, "{}", report.table())?;
    }
    Ok(Outcome::Done)
}

fn eval_json(r: &EvalReport, priors: &[String], warm: bool) -> EvalJson {
    let baselines = r.methods.len() - priors.len();
    EvalJson {
        effectors: r.effectors.clone(),
        root_position: r.root_position,
        frames: r.frames,
        warm_start: warm,
        methods: r
            .methods
            .iter()
            .enumerate()
            .map(|(i, m)| MethodJson {
                name: m.name.clone(),
                prior: i.checked_sub(baselines).map(|k| priors[k].clone()),
                mpjpe_cm: m.mpjpe_cm,
                angle_deg: m.angle_deg,
                effector_mm: m.effector_mm,
                time_us: crate::output::tidy_us(m.time_us),
                converged: m.converged,
            })
            .collect(),
    }
}

/// `sinew solve ... --prior PRIOR.json [--prior-weight W]`: the library's
/// [`PriorThenGoals`] policy (the prior first, then the goals) on Levenberg-Marquardt for `auto`
/// ([`PriorThenGoals::DEFAULT_RULE`]), else on the differential method asked for; the prior moves
/// every joint it covers. `weight` is in [m^2 per nat], converted with the guessed length unit.
pub fn solve_with_prior(
    loaded: &Loaded,
    problem: Problem,
    method: Method,
    prior: &str,
    weight: Option<Real>,
    q: &mut [Real],
) -> Result<(Method, bool, SolveReport), CliError> {
    use sinew::method::{MethodError, solve_with_prior as solve_prior_first};
    let model = loaded.model();
    let prior = load_prior(prior)?;
    let mut ws = Workspace::new(model);
    let ran = solve_prior_first(
        method.library(),
        model,
        &problem,
        &prior,
        weight.unwrap_or(DEFAULT_WEIGHT_M2),
        &mut ws,
        q,
    )
    .map_err(|e| match e {
        MethodError::PriorNeedsDifferential(name) => CliError::input(format!(
            "--prior needs a differential method (dls, lm, pinv, ...), not {name}"
        )),
        MethodError::Prior(e) => prior_error(e),
        MethodError::Solve(e) => solve_error(e),
        e => CliError::input(e.to_string()),
    })?;
    Ok((Method::of_library(ran.method), false, ran.report))
}

/// The demo's part: the humanoid's walk frames reconstructed from head, hands and feet, with
/// and without the built-in prior (the prior was not fitted on this clip).
pub fn demo(humanoid: &Loaded, out: &mut dyn Write) -> Result<(), CliError> {
    let (Some(clip), model) = (humanoid.clip(), humanoid.model()) else {
        return Ok(());
    };
    let prior = builtin_prior()?;
    let effectors = preset_effectors(model, EffectorSet::Five).map_err(prior_error)?;
    writeln!(
        out,
        "\n== The same reach with and without the built-in pose prior ({}, not fitted on this clip) ==",
        prior.name()
    )?;
    writeln!(
        out,
        "every 20th frame of the humanoid's walk: only {} given, each solved from the rest pose (with the prior also from its two best-placed component means)",
        effectors.frames.join(", ")
    )?;
    let tests = [TestClip {
        name: "humanoid",
        model,
        frames: &clip.frames,
    }];
    let opts = EvalOptions {
        frame_stride: 20,
        ..Default::default()
    };
    let report = evaluate(
        &tests,
        &effectors,
        &[EvalMethod::DlsRest, EvalMethod::Prior(&prior)],
        &opts,
    )
    .map_err(prior_error)?;
    write!(out, "{}", report.table())?;
    if let (Some(a), Some(b)) = (report.methods.first(), report.methods.get(1)) {
        writeln!(
            out,
            "with the prior: MPJPE {:.2} cm instead of {:.2} cm ({:+.2} cm), joint angles {:.1} deg instead of {:.1} deg, effectors within {:.2} mm",
            b.mpjpe_cm,
            a.mpjpe_cm,
            b.mpjpe_cm - a.mpjpe_cm,
            b.angle_deg,
            a.angle_deg,
            b.effector_mm
        )?;
    }
    Ok(())
}
