//! `sinew retarget`: human motion (BVH, glTF or GLB) onto a humanoid robot (URDF, built-in `g1`) or another
//! character (BVH, built-in `humanoid`), frame by frame on the solve engine.

use crate::files::Output;
use crate::output::write_json;
use crate::{CliError, CmdResult, Outcome};
use indicatif::{ProgressBar, ProgressDrawTarget};
use rayon::prelude::*;
use serde::Serialize;
use sinew::humanoid::HumanoidMap;
use sinew::io::bvh::{BvhOptions, Clip, load_bvh};
use sinew::math::Real;
use sinew::model::Model;
use sinew::retarget::{
    RetargetOptions, RetargetReport, Retargeted, Source, Target, TargetFormat, TargetLoad, output,
};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Retarget human motion onto a robot or another character: key bodies matched (pelvis, torso,
/// head, hips, knees, ankles, shoulders, elbows, wrists), scaled by segment lengths, every frame
/// solved with the pelvis and feet first, planted feet held flat on the ground, joint and
/// velocity limits hard. Writes .csv, .npz (robots) or .bvh (characters) by OUT's extension.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// A BVH, glTF or GLB clip of a humanoid, or a folder of them (then OUT is a folder,
    /// created when missing). A glTF file's clip is its first animation (or `--animation`) on
    /// its first skin (or `--skin`).
    pub source: PathBuf,
    /// Where to write: a .csv, .npz or .bvh file; for a folder SOURCE a folder (the clips keep
    /// their names, with the extension of --format).
    #[arg(short, long, value_name = "OUT")]
    pub output: PathBuf,
    /// The target: a robot (a .urdf file or a built-in such as `g1`) or a character (a .bvh file
    /// or the built-in `humanoid`).
    #[arg(long = "to", value_name = "TARGET")]
    pub to: String,
    /// A mapping file (JSON: key body -> target frame name) overriding the key bodies found on
    /// the target.
    #[arg(long = "map", value_name = "FILE")]
    pub map: Option<PathBuf>,
    /// A capsule file (JSON, the format of `sinew::collision`) replacing the self-collision
    /// capsules derived from a robot's URDF.
    #[arg(long = "capsules", value_name = "FILE")]
    pub capsules: Option<PathBuf>,
    /// Add a free joint above the root of a URDF whose root link is fixed.
    #[arg(long)]
    pub floating_base: bool,
    /// One scale factor for every part instead of the measured segment ratios.
    #[arg(long, value_name = "S", allow_negative_numbers = true,
          value_parser = |s: &str| crate::options::positive_at_most(s, 1e6, ""))]
    pub scale: Option<Real>,
    /// Ground height along the target's up axis [target units].
    #[arg(long, value_name = "HEIGHT", default_value_t = 0.0, allow_negative_numbers = true,
          value_parser = |s: &str| crate::options::bounded(s, 1e6, "target units"))]
    pub ground: Real,
    /// Half-width of the window over which the pelvis' lag is settled in a second pass [s]
    /// (0: no second pass).
    #[arg(long, value_name = "SECONDS", default_value_t = 0.15, allow_negative_numbers = true,
          value_parser = |s: &str| crate::options::non_negative_at_most(s, 10.0, "s"))]
    pub settle: Real,
    /// Output frame rate [frames/s] (default: the source's).
    #[arg(long, value_name = "F", allow_negative_numbers = true,
          value_parser = |s: &str| crate::options::positive_at_most(s, 10_000.0, "frames/s"))]
    pub fps: Option<Real>,
    /// Write CSV without the header row (the layout of the Unitree LAFAN1 retargeted data).
    #[arg(long)]
    pub no_header: bool,
    /// Output format for a folder SOURCE: csv, npz or bvh (default: csv for a robot, bvh for a
    /// character).
    #[arg(long, value_name = "EXT")]
    pub format: Option<String>,
    /// Threads for a folder of clips, 1 to 1024 (default: one per core).
    #[arg(long, value_name = "N",
          value_parser = |s: &str| crate::options::whole(s, 1, 1024).map(|v| v as usize))]
    pub threads: Option<usize>,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
    /// Overwrite existing output files.
    #[arg(long)]
    pub force: bool,
}

/// The target as loaded for the command, with the capsules of `--capsules` when given.
fn load_target(args: &Args) -> Result<Target, CliError> {
    let mut target = load_target_model(args)?;
    if let Some(p) = &args.capsules {
        let text = crate::files::read_text(p, "--capsules")?;
        if !target.is_robot() {
            return Err(CliError::input(format!(
                "--capsules: the target '{}' is a character, which has no self-collision model",
                args.to
            )));
        }
        let set = sinew::collision::CapsuleSet::from_json(&target.model, &text)
            .map_err(|e| CliError::input(format!("--capsules {}: {e}", p.display())))?;
        target.capsules = Some(set);
    }
    Ok(target)
}

fn load_target_model(args: &Args) -> Result<Target, CliError> {
    let to = args.to.as_str();
    let map_text = match &args.map {
        Some(p) => Some(crate::files::read_text(p, "--map")?),
        None => None,
    };
    let bad = |e: sinew::retarget::RetargetError| CliError::input(format!("--to {to}: {e}"));
    if let Some(b) = sinew::io::builtin::resolve(to) {
        return Target::from_builtin(b, map_text.as_deref()).map_err(bad);
    }
    let path = Path::new(to);
    if std::fs::symlink_metadata(path).is_err() {
        return Err(CliError::input(format!(
            "--to: '{to}' is neither a file nor a built-in ({})",
            sinew::io::builtin::names()
        )));
    }
    let ext = path.extension().map(|e| e.to_string_lossy().into_owned());
    let Some(format) = ext.as_deref().and_then(TargetFormat::of_extension) else {
        return Err(CliError::input(format!(
            "--to: '{to}' is not a .urdf or .bvh file"
        )));
    };
    let text = crate::files::read_text(path, "--to")?;
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let opts = TargetLoad {
        label: &stem,
        map_json: map_text.as_deref(),
        floating_base: args.floating_base,
        max_file_size: crate::files::max_file_size(),
    };
    Target::from_document(&text, format, &opts).map_err(bad)
}

/// One clip to retarget.
struct Job {
    input: PathBuf,
    model: Model,
    clip: Clip,
    map: HumanoidMap,
    out: Output,
    format: Format,
}

#[derive(Copy, Clone, Debug, PartialEq, Eq)]
enum Format {
    Csv,
    Npz,
    Bvh,
}

fn format_of(ext: &str, target: &Target, what: &str) -> Result<Format, CliError> {
    let f = match ext.to_ascii_lowercase().as_str() {
        "csv" => Format::Csv,
        "npz" => Format::Npz,
        "bvh" => Format::Bvh,
        other => {
            return Err(CliError::input(format!(
                "{what}: unknown output format '{other}' (expected csv, npz or bvh)"
            )));
        }
    };
    match (f, target.is_robot()) {
        (Format::Bvh, true) => Err(CliError::input(format!(
            "{what}: a robot target is written as .csv or .npz, not .bvh"
        ))),
        (Format::Csv | Format::Npz, false) => Err(CliError::input(format!(
            "{what}: a character target is written as .bvh"
        ))),
        _ => Ok(f),
    }
}

/// Whether a folder's file is a clip to retarget (.bvh, .gltf or .glb).
fn is_clip_file(p: &Path) -> bool {
    p.is_file() && crate::cmd::convert::kind_of(p).is_some()
}

/// Reads a source clip (BVH, or glTF/GLB through the glTF reader, with this run's `--skin` and
/// `--animation`) and finds its humanoid roles.
fn load_source(path: &Path) -> Result<(Model, Clip, HumanoidMap), CliError> {
    let what = format!("source '{}'", path.display());
    let (model, clip) = match crate::cmd::convert::kind_of(path) {
        Some(crate::cmd::convert::Kind::Gltf | crate::cmd::convert::Kind::Glb) => {
            let g = sinew::io::gltf::load_gltf(path, &crate::models::gltf_options())
                .map_err(|e| crate::files::load_error(&what, &e))?;
            (g.model, g.clip)
        }
        _ => {
            let opts = BvhOptions {
                max_file_size: crate::files::max_file_size(),
                ..BvhOptions::default()
            };
            let bvh = load_bvh(path, &opts).map_err(|e| crate::files::load_error(&what, &e))?;
            (bvh.model, bvh.clip)
        }
    };
    let map = HumanoidMap::detect(&model)
        .map_err(|e| CliError::input(format!("{what}: no recognisable humanoid: {e}")))?;
    if clip.is_empty() {
        return Err(CliError::input(format!("{what}: the clip has no frames")));
    }
    Ok((model, clip, map))
}

/// The report of one clip, as JSON.
#[derive(Serialize)]
struct ClipJson<'a> {
    source: String,
    output: String,
    target: &'a str,
    mapping: Vec<MapJson<'a>>,
    scale: ScaleJson,
    frames: usize,
    fps: Real,
    tracking_error_cm: MeanMax,
    tracking_error_cm_by_body: Vec<BodyJson<'a>>,
    contact_frames: usize,
    foot_slide_mm_per_frame: MeanMax,
    ground_penetration_mm: Real,
    joint_limit_violations: usize,
    velocity_limit_violations: usize,
    min_capsule_distance_m: Option<Real>,
    max_joint_step: Real,
    max_jerk: Real,
    frames_per_second: Real,
    raised_frames: usize,
    settled_frames: usize,
}

#[derive(Serialize)]
struct MapJson<'a> {
    key: &'a str,
    source: &'a str,
    target: &'a str,
}

#[derive(Serialize)]
struct BodyJson<'a> {
    key: &'a str,
    mean: Real,
    max: Real,
}

#[derive(Serialize)]
struct ScaleJson {
    legs: Real,
    arms: Real,
    torso: Real,
}

#[derive(Serialize)]
struct MeanMax {
    mean: Real,
    max: Real,
}

fn clip_json<'a>(job: &Job, r: &'a RetargetReport, target: &'a str) -> ClipJson<'a> {
    ClipJson {
        source: job.input.display().to_string(),
        output: job.out.display(),
        target,
        mapping: r
            .mapping
            .iter()
            .map(|(k, s, t)| MapJson {
                key: k,
                source: s,
                target: t,
            })
            .collect(),
        scale: ScaleJson {
            legs: r.scale.leg,
            arms: r.scale.arm,
            torso: r.scale.torso,
        },
        frames: r.frames,
        fps: r.fps,
        tracking_error_cm: MeanMax {
            mean: r.tracking_mean_cm,
            max: r.tracking_max_cm,
        },
        tracking_error_cm_by_body: r
            .tracking_by_body
            .iter()
            .map(|(k, mean, max)| BodyJson {
                key: k,
                mean: *mean,
                max: *max,
            })
            .collect(),
        contact_frames: r.contact_frames,
        foot_slide_mm_per_frame: MeanMax {
            mean: r.foot_slide_mean_mm,
            max: r.foot_slide_max_mm,
        },
        ground_penetration_mm: r.ground_penetration_mm,
        joint_limit_violations: r.limit_violations,
        velocity_limit_violations: r.velocity_violations,
        min_capsule_distance_m: r.min_capsule_distance,
        max_joint_step: r.max_joint_step,
        max_jerk: r.max_jerk,
        frames_per_second: r.frames_per_second,
        raised_frames: r.raised_frames,
        settled_frames: r.settled_frames,
    }
}

fn print_report(
    out: &mut dyn Write,
    job: &Job,
    r: &RetargetReport,
    target: &str,
) -> std::io::Result<()> {
    writeln!(
        out,
        "{} -> {} ({target})",
        job.input.display(),
        job.out.display()
    )?;
    writeln!(out, "  mapping (key body: source -> target):")?;
    for (k, s, t) in &r.mapping {
        writeln!(out, "    {k:<15} {s} -> {t}")?;
    }
    writeln!(
        out,
        "  scale: legs {:.4}, arms {:.4}, torso {:.4}",
        r.scale.leg, r.scale.arm, r.scale.torso
    )?;
    writeln!(out, "  frames: {} at {:.3} frames/s", r.frames, r.fps)?;
    writeln!(
        out,
        "  key-body tracking error: mean {:.2} cm, max {:.2} cm",
        r.tracking_mean_cm, r.tracking_max_cm
    )?;
    for (k, mean, max) in &r.tracking_by_body {
        writeln!(out, "    {k:<15} mean {mean:.2} cm, max {max:.2} cm")?;
    }
    writeln!(
        out,
        "  foot slide in contact: mean {:.3} mm/frame, max {:.3} mm/frame ({} contact frames)",
        r.foot_slide_mean_mm, r.foot_slide_max_mm, r.contact_frames
    )?;
    writeln!(
        out,
        "  ground penetration: {:.3} mm",
        r.ground_penetration_mm
    )?;
    writeln!(
        out,
        "  limit violations: {} joint, {} velocity",
        r.limit_violations, r.velocity_violations
    )?;
    match r.min_capsule_distance {
        Some(d) => writeln!(out, "  smallest capsule distance: {:.1} mm", d * 1000.0)?,
        None => writeln!(
            out,
            "  smallest capsule distance: not measured (no self-collision model)"
        )?,
    }
    writeln!(
        out,
        "  largest joint step {:.4} per frame, largest jerk {:.1} per s^3",
        r.max_joint_step, r.max_jerk
    )?;
    writeln!(out, "  speed: {:.0} frames/s", r.frames_per_second)
}

/// Runs `sinew retarget`.
pub fn run(args: Args, out: &mut dyn Write) -> CmdResult {
    let target = load_target(&args)?;
    let opts = RetargetOptions {
        scale: args.scale,
        ground: args.ground,
        fps: args.fps,
        settle: args.settle,
        ..RetargetOptions::default()
    };
    opts.validate()
        .map_err(|e| CliError::input(e.to_string()))?;
    // Every input read and every output checked before any work.
    let is_dir = args.source.is_dir();
    let mut jobs = Vec::new();
    if is_dir {
        let ext = args
            .format
            .clone()
            .unwrap_or_else(|| if target.is_robot() { "csv" } else { "bvh" }.into());
        let format = format_of(&ext, &target, "--format")?;
        let mut inputs: Vec<PathBuf> = std::fs::read_dir(&args.source)
            .map_err(|e| CliError::input(format!("{}: {e}", args.source.display())))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| is_clip_file(p))
            .collect();
        inputs.sort();
        if inputs.is_empty() {
            return Err(CliError::input(format!(
                "{}: no .bvh, .gltf or .glb files in the folder",
                args.source.display()
            )));
        }
        if !args.output.is_dir() {
            if args.output.exists() {
                return Err(CliError::input(format!(
                    "-o {}: not a folder (a folder SOURCE writes into a folder)",
                    args.output.display()
                )));
            }
            std::fs::create_dir(&args.output).map_err(|e| {
                CliError::input(format!(
                    "-o {}: cannot create the folder: {e}",
                    args.output.display()
                ))
            })?;
        }
        for input in inputs {
            let (model, clip, map) = load_source(&input)?;
            let name = input
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            let path = args.output.join(format!("{name}.{ext}"));
            let out = Output::new("-o", &path, args.force)?;
            jobs.push(Job {
                input,
                model,
                clip,
                map,
                out,
                format,
            });
        }
    } else {
        let ext = args
            .output
            .extension()
            .map(|e| e.to_string_lossy().into_owned())
            .unwrap_or_default();
        let format = format_of(&ext, &target, "-o")?;
        let (model, clip, map) = load_source(&args.source)?;
        let out = Output::new("-o", &args.output, args.force)?;
        jobs.push(Job {
            input: args.source.clone(),
            model,
            clip,
            map,
            out,
            format,
        });
    }
    let threads = args
        .threads
        .unwrap_or_else(rayon::current_num_threads)
        .min(jobs.len())
        .max(1);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| CliError::other(format!("cannot start {threads} threads: {e}")))?;
    let bar = ProgressBar::with_draw_target(
        Some(jobs.len() as u64),
        if is_dir && !args.json {
            ProgressDrawTarget::stderr()
        } else {
            ProgressDrawTarget::hidden()
        },
    );
    let results: Vec<Result<Retargeted, CliError>> = pool.install(|| {
        jobs.par_iter()
            .map(|job| {
                let src = Source {
                    model: &job.model,
                    clip: &job.clip,
                    map: &job.map,
                };
                let r = sinew::retarget::retarget(src, &target, &opts)
                    .map_err(|e| CliError::input(format!("{}: {e}", job.input.display())));
                bar.inc(1);
                r
            })
            .collect()
    });
    bar.finish_and_clear();
    // Nothing is written when some clip cannot be retargeted.
    let mut done = Vec::with_capacity(results.len());
    for r in results {
        done.push(r?);
    }
    for (job, r) in jobs.iter().zip(&done) {
        if r.frames.iter().flatten().any(|x| !x.is_finite()) {
            return Err(CliError::other(format!(
                "{}: the solve gave a number that is not finite (nothing was written)",
                job.input.display()
            )));
        }
    }
    for (job, r) in jobs.iter().zip(&done) {
        let (frames, fps, header) = (&r.frames, r.fps, !args.no_header);
        match job.format {
            Format::Csv => job
                .out
                .write("-o", |w| output::write_csv(&target, frames, header, w))?,
            Format::Npz => job
                .out
                .write("-o", |w| output::write_npz(&target, frames, fps, w))?,
            Format::Bvh => job
                .out
                .write("-o", |w| output::write_bvh(&target, frames, fps, w))?,
        }
    }
    let name = target.model.name().to_string();
    let to_stdout = jobs.iter().any(|j| j.out.is_stdout());
    let mut stderr = std::io::stderr();
    let w: &mut dyn Write = if to_stdout { &mut stderr } else { out };
    if args.json {
        let list: Vec<ClipJson> = jobs
            .iter()
            .zip(&done)
            .map(|(j, r)| clip_json(j, &r.report, &name))
            .collect();
        if is_dir {
            write_json(w, &list)?;
        } else {
            write_json(w, &list[0])?;
        }
    } else {
        for (j, r) in jobs.iter().zip(&done) {
            print_report(w, j, &r.report, &name)?;
        }
    }
    Ok(Outcome::Done)
}
