//! `sinew edit`: edit BVH clips with the full-body rig — world pins, the GAMES-105 relative hand
//! pin, foot locking, ground planes — and write them in their own channel layout.

use crate::files::Output;
use crate::output::write_json;
use crate::{CliError, CmdResult, Outcome};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;
use sinew::humanoid::HumanoidMap;
use sinew::io::bvh::document_preserving;
use sinew::io::bvh::{Bvh, BvhDocument, BvhOptions, from_text, parse};
use sinew::limit::anatomical::LimitPreset;
use sinew::math::{Real, Vec3};
use sinew::motion::edit::{Edit, EditError, EditSpec, Ground, edit_clip};
use sinew::motion::metrics::edit_report;
use sinew::rig::RigDesc;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

mod report;
use report::record;
pub use report::{ClipRecord, POP_MARGIN_DEG_PER_S, Report, write_report};

/// Edit BVH clips: pin joints, hold a hand relative to the walking body, lock the feet, put
/// contacts on a ground. Frames are solved in order; a folder of clips is edited in parallel.
/// The written clips keep their channel layout and frame time; joints outside every edited chain
/// keep their values exactly.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// A BVH clip, a glTF/GLB file with an animation (its BVH equivalent is edited, and written
    /// back into the glTF file with the animation replaced), or a folder of BVH clips (then
    /// OUTPUT is a folder).
    pub input: PathBuf,
    /// Where to write: a .bvh file (`-`: standard output, the report then goes to standard
    /// error), an existing folder (the clip keeps its file name), or for a folder input a folder
    /// (created when missing, inside a folder that exists).
    #[arg(short, long, value_name = "OUTPUT")]
    pub output: PathBuf,
    /// Hold a joint (or End Site) at a world point [model units] on some frames (0-based, ranges
    /// inclusive: 10-50 or 10,12,20-30; default all). Repeatable.
    #[arg(
        long = "pin",
        value_name = "JOINT=x,y,z[@FRAMES]",
        allow_hyphen_values = true
    )]
    pub pins: Vec<String>,
    /// Hold a joint at `dx` to the character's left and `dz` forward in the hips' heading frame, at
    /// the absolute height `height` [model units] (the GAMES-105 lab task). Repeatable.
    #[arg(
        long = "pin-relative",
        value_name = "JOINT=dx,dz,height[@FRAMES]",
        allow_hyphen_values = true
    )]
    pub pins_relative: Vec<String>,
    /// Lock the feet during their contacts with the ground (no sliding).
    #[arg(long)]
    pub lock_feet: bool,
    /// Put the foot contacts on the horizontal ground at this height [model units] (implies
    /// --lock-feet).
    #[arg(
        long,
        value_name = "HEIGHT",
        allow_negative_numbers = true,
        conflicts_with = "ground_plane",
        value_parser = |s: &str| crate::options::bounded(s, MAX_GROUND, "model units")
    )]
    pub ground: Option<Real>,
    /// Put the foot contacts on the plane a x + b y + c z + d = 0 (implies --lock-feet).
    #[arg(long, value_name = "a,b,c,d", allow_hyphen_values = true)]
    pub ground_plane: Option<String>,
    /// Ease-in and ease-out time of pins and foot locks [s], 0 to 60.
    #[arg(long, default_value_t = 0.1, value_name = "SECONDS", allow_negative_numbers = true,
          value_parser = |s: &str| crate::options::non_negative_at_most(s, 60.0, "s"))]
    pub blend: Real,
    /// A humanoid map file (JSON) overriding the detected roles.
    #[arg(long = "map", value_name = "FILE")]
    pub map: Option<PathBuf>,
    /// A rig description file (JSON).
    #[arg(long = "rig", value_name = "FILE")]
    pub rig: Option<PathBuf>,
    /// A limit preset file (JSON, degrees).
    #[arg(long = "limits", value_name = "FILE")]
    pub limits: Option<PathBuf>,
    /// Add a whole-body pass with a pose prior on every frame (a file from `sinew prior fit`, or
    /// `humanoid` for the built-in one, fitted on the GAMES-105 skeleton). Much slower; moves the
    /// spine and limbs toward likely poses while keeping the goals.
    #[arg(long, value_name = "FILE|humanoid")]
    pub prior: Option<String>,
    /// Weight of the pose prior [(leg length)^2 per nat].
    #[arg(
        long = "prior-weight",
        value_name = "W",
        default_value_t = 1e-6,
        requires = "prior",
        allow_negative_numbers = true,
        value_parser = crate::cmd::prior::parse_weight
    )]
    pub prior_weight: Real,
    /// Number of threads for a folder of clips, 1 to 1024 (default: one per core); never more
    /// than there are clips, as each clip is edited on one thread.
    #[arg(
        long,
        value_name = "N",
        value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=MAX_THREADS)
    )]
    pub threads: Option<usize>,
    /// Overwrite existing output files, including the input itself.
    #[arg(long)]
    pub force: bool,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// Most threads `--threads` takes.
pub const MAX_THREADS: u64 = 1024;

/// The threads an edit runs on: as asked (default one per core), but at least one and never
/// more than the clips, since each clip is edited on one thread.
fn thread_count(requested: Option<usize>, clips: usize) -> usize {
    requested
        .unwrap_or_else(rayon::current_num_threads)
        .min(clips)
        .max(1)
}

/// Largest `--ground` height [model units]: far beyond any clip, small enough that the
/// arithmetic on it stays finite.
const MAX_GROUND: Real = 1e6;

/// The frame times `edit` takes [s]: from 100 000 frames per second to one frame in 10 s. The
/// speed limits of the report are per second, so a frame time far outside would hide any pop.
const FRAME_TIME_RANGE: std::ops::RangeInclusive<Real> = 1e-5..=10.0;

/// One clip to edit.
struct Job {
    input: PathBuf,
    /// The checked destination.
    dest: Output,
}

/// A clip read and ready to edit (shared with `sinew bench`).
pub(crate) struct Clip {
    /// The file it was read from.
    pub(crate) path: PathBuf,
    /// The model and the motion.
    pub(crate) bvh: Bvh,
    /// The parsed text, for writing the edit in the clip's own channel layout.
    pub(crate) doc: BvhDocument,
    /// The humanoid roles.
    pub(crate) map: HumanoidMap,
    /// For a glTF input: the file as read (the clip is edited on `bvh`, its BVH equivalent,
    /// and written back into this file).
    pub(crate) gltf: Option<Box<crate::models::Loaded>>,
}

fn edit_error(e: EditError) -> CliError {
    match e {
        EditError::Rig(sinew::rig::RigError::Solve(_)) => CliError::other(e.to_string()),
        _ => CliError::input(e.to_string()),
    }
}

/// The clips to edit and where each goes, every destination checked (see [`Output::new`]);
/// refuses an output that is the input or exists, unless `force`. For a folder input, a missing
/// output folder is created (inside a folder that exists); the second value says so, for
/// removing it again when the edit fails.
fn jobs(args: &Args) -> Result<(Vec<Job>, Option<PathBuf>), CliError> {
    let input = &args.input;
    let input_meta = std::fs::metadata(input).map_err(|e| {
        if e.kind() == std::io::ErrorKind::NotFound {
            CliError::input(format!("input '{}' does not exist", input.display()))
        } else {
            CliError::input(format!("cannot read input '{}': {e}", input.display()))
        }
    })?;
    let to_stdout = args.output.as_os_str() == "-";
    let mut pairs = Vec::new();
    let mut created = None;
    if input_meta.is_dir() {
        if to_stdout {
            return Err(CliError::input(
                "-o -: standard output takes one clip, but the input is a folder",
            ));
        }
        match std::fs::metadata(&args.output) {
            Ok(m) if m.is_dir() => {}
            Ok(_) => {
                return Err(CliError::input(format!(
                    "the input is a folder, so the output must be a folder; '{}' is not one",
                    args.output.display()
                )));
            }
            Err(_) => {
                let parent = match args.output.parent() {
                    Some(p) if !p.as_os_str().is_empty() => p,
                    _ => Path::new("."),
                };
                if !parent.is_dir() {
                    return Err(CliError::input(format!(
                        "-o: the folder '{}' does not exist (sinew creates only the output folder itself, inside a folder that exists)",
                        parent.display()
                    )));
                }
            }
        }
        for f in bvh_files(input)? {
            let name = f.file_name().expect("a file has a name").to_owned();
            pairs.push((f, args.output.join(name)));
        }
        if !args.output.is_dir() {
            std::fs::create_dir(&args.output).map_err(|e| {
                CliError::input(format!(
                    "-o: cannot create the folder '{}': {e}",
                    args.output.display()
                ))
            })?;
            created = Some(args.output.clone());
        }
    } else {
        let output = if !to_stdout && args.output.is_dir() {
            args.output
                .join(input.file_name().expect("a file has a name"))
        } else {
            args.output.clone()
        };
        pairs.push((input.clone(), output));
    }
    let checked = (|| {
        let mut jobs = Vec::new();
        for (input, output) in pairs {
            if same_file(&input, &output) && !args.force {
                return Err(CliError::input(format!(
                    "refusing to overwrite the input '{}' with the edit (give another -o, or --force)",
                    input.display()
                )));
            }
            let dest = Output::new("-o", &output, args.force)?;
            jobs.push(Job { input, dest });
        }
        Ok(jobs)
    })();
    match checked {
        Ok(jobs) => Ok((jobs, created)),
        Err(e) => {
            if let Some(d) = &created {
                let _ = std::fs::remove_dir(d);
            }
            Err(e)
        }
    }
}

/// The `.bvh` files of a folder (not its sub-folders), sorted; an error when it has none.
pub(crate) fn bvh_files(dir: &Path) -> Result<Vec<PathBuf>, CliError> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| CliError::input(format!("cannot read folder '{}': {e}", dir.display())))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.is_file()
                && p.extension()
                    .is_some_and(|e| e.to_string_lossy().eq_ignore_ascii_case("bvh"))
        })
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(CliError::input(format!(
            "folder '{}' has no .bvh files",
            dir.display()
        )));
    }
    Ok(files)
}

/// True when both paths name the same file (the output may not exist yet).
fn same_file(a: &Path, b: &Path) -> bool {
    let canon = |p: &Path| -> Option<PathBuf> {
        if let Ok(c) = p.canonicalize() {
            return Some(c);
        }
        let parent = match p.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.canonicalize().ok()?,
            _ => std::env::current_dir().ok()?,
        };
        Some(parent.join(p.file_name()?))
    };
    match (canon(a), canon(b)) {
        (Some(x), Some(y)) => x == y,
        _ => false,
    }
}

/// The edit operations from the arguments (the parts that do not depend on a clip).
pub fn spec_of(args: &Args) -> Result<EditSpec, CliError> {
    let mut spec = EditSpec {
        lock_feet: args.lock_feet,
        blend: args.blend,
        ..EditSpec::default()
    };
    for (texts, relative) in [(&args.pins, false), (&args.pins_relative, true)] {
        for p in texts {
            spec.pins
                .push(crate::options::pin(p, relative).map_err(CliError::input)?);
        }
    }
    if let Some(h) = args.ground {
        spec.ground = Some(Ground::Height(h));
    }
    if let Some(text) = &args.ground_plane {
        let v = crate::options::numbers(text, 4)
            .map_err(|e| CliError::input(format!("--ground-plane '{text}': {e}")))?;
        spec.ground = Some(Ground::Plane([v[0], v[1], v[2], v[3]]));
    }
    if !spec.lock_feet && spec.ground.is_none() && spec.pins.is_empty() {
        return Err(CliError::input(
            "nothing to do: give --pin, --pin-relative, --lock-feet, --ground or --ground-plane",
        ));
    }
    if let Some(path) = &args.rig {
        let text = crate::files::read_text(path, "--rig")?;
        spec.rig = Some(
            RigDesc::from_json(&text)
                .map_err(|e| CliError::input(format!("{}: {e}", path.display())))?,
        );
    }
    if let Some(path) = &args.limits {
        spec.limits = Some(
            LimitPreset::load_limited(path, crate::files::max_file_size())
                .map_err(|e| crate::files::load_error("--limits", &e))?,
        );
    }
    if let Some(p) = &args.prior {
        if !(args.prior_weight.is_finite() && args.prior_weight > 0.0) {
            return Err(CliError::input(format!(
                "--prior-weight must be a positive number, got {}",
                args.prior_weight
            )));
        }
        spec.prior = Some((crate::cmd::prior::load_prior(p)?, args.prior_weight));
    }
    Ok(spec)
}

/// Reads a clip and finds its humanoid roles (from the map file's text when given).
pub(crate) fn load_clip(path: &Path, map_file: Option<&str>) -> Result<Clip, CliError> {
    let label = path.display().to_string();
    if matches!(
        crate::cmd::convert::kind_of(path),
        Some(crate::cmd::convert::Kind::Glb | crate::cmd::convert::Kind::Gltf)
    ) {
        return load_gltf_clip(path, map_file);
    }
    let text = crate::files::read_text(path, "cannot read the clip")?;
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "clip".into());
    // The model through `from_text`, so that every refusal (syntax, a joint named like an End
    // Site, overflow) names its line; then the document itself, kept to write the clip back in
    // its own layout.
    let bvh = from_text(&text, &name, &BvhOptions::default())
        .map_err(|e| CliError::input(format!("{label}: {e}")))?;
    let doc = parse(&text)
        .map_err(|e| CliError::input(format!("{label}: line {}: {}", e.line, e.message)))?;
    finish_clip(path, &label, bvh, doc, map_file, None)
}

/// The checks every clip to edit passes (magnitudes, frame time) and its humanoid map.
fn finish_clip(
    path: &Path,
    label: &str,
    bvh: Bvh,
    doc: BvhDocument,
    map_file: Option<&str>,
    gltf: Option<Box<crate::models::Loaded>>,
) -> Result<Clip, CliError> {
    check_magnitudes(label, &doc)?;
    if !FRAME_TIME_RANGE.contains(&bvh.clip.frame_time) {
        // A BVH file says why and where to fix it; a glTF file's keys give its frame time.
        let why = if gltf.is_none() {
            "; the edit's speed limits and its report are per second, so such a clip cannot be edited faithfully (fix its 'Frame Time:' line)"
        } else {
            ""
        };
        return Err(CliError::input(format!(
            "{label}: the frame time {:e} s is outside {:e} to {:e} s{why}",
            bvh.clip.frame_time,
            FRAME_TIME_RANGE.start(),
            FRAME_TIME_RANGE.end()
        )));
    }
    let map = match map_file {
        Some(t) => HumanoidMap::from_json(&bvh.model, t),
        None => HumanoidMap::detect(&bvh.model),
    }
    .map_err(|e| CliError::input(format!("{label}: {e}")))?;
    Ok(Clip {
        path: path.to_path_buf(),
        bvh,
        doc,
        map,
        gltf,
    })
}

/// Reads a glTF clip: its model and animation as their BVH equivalent (same joint names and
/// world positions, rotations ZXY), edited like a BVH clip and written back into the file.
fn load_gltf_clip(path: &Path, map_file: Option<&str>) -> Result<Clip, CliError> {
    let label = path.display().to_string();
    let loaded = crate::models::load_gltf_file(path, &label)?;
    let Some(clip) = loaded.clip().filter(|c| !c.is_empty()) else {
        return Err(CliError::input(format!(
            "{label}: the file has no animation to edit"
        )));
    };
    let bvh = sinew::io::bvh::bvh_of_model(
        loaded.model(),
        &clip.frames,
        clip.frame_time,
        loaded.model().name(),
        [2, 0, 1],
    )
    .map_err(|e| CliError::input(format!("{label}: {e}")))?;
    let doc = bvh.to_document(&bvh.clip.frames)?;
    finish_clip(path, &label, bvh, doc, map_file, Some(Box::new(loaded)))
}

/// Largest offset or motion value `edit` takes [model units, degrees]: far beyond any skeleton,
/// small enough that the rig's lengths, tolerances and squared distances stay finite.
const MAX_MAGNITUDE: Real = 1e9;

/// Refuses a clip whose offsets or motion values exceed [`MAX_MAGNITUDE`] (naming the joint or
/// the frame), before the rig derives tolerances from them.
fn check_magnitudes(label: &str, doc: &BvhDocument) -> Result<(), CliError> {
    for j in &doc.joints {
        let values = j.offset.iter().chain(j.end_sites.iter().flatten());
        if let Some(v) = values
            .copied()
            .find(|v| !v.is_finite() || v.abs() > MAX_MAGNITUDE)
        {
            return Err(CliError::input(format!(
                "{label}: joint '{}' has an OFFSET value of {v:e}; edit takes offsets up to {MAX_MAGNITUDE:e} model units",
                j.name
            )));
        }
    }
    let width = doc.motion.len() / doc.num_frames.max(1);
    if let Some(i) = doc
        .motion
        .iter()
        .position(|v| !v.is_finite() || v.abs() > MAX_MAGNITUDE)
    {
        return Err(CliError::input(format!(
            "{label}: frame {} has a motion value of {:e}; edit takes values up to {MAX_MAGNITUDE:e} (model units, degrees)",
            i / width.max(1),
            doc.motion[i]
        )));
    }
    Ok(())
}

/// Edits one clip (counting its frames on `bar`) and returns the edit and the document to write,
/// in the clip's own channel layout (shared with `sinew bench`).
pub(crate) fn edit_document(
    c: &Clip,
    spec: &EditSpec,
    bar: &ProgressBar,
) -> Result<(Edit, BvhDocument), CliError> {
    let label = c.path.display().to_string();
    let mut last = 0;
    let edit = edit_clip(&c.bvh.model, &c.map, &c.bvh.clip, spec, &mut |done| {
        bar.inc((done - last) as u64);
        last = done;
    })
    .map_err(|e| match edit_error(e) {
        CliError::Input(m) => CliError::input(format!("{label}: {m}")),
        CliError::Other(m) => CliError::other(format!("{label}: {m}")),
        x => x,
    })?;
    let doc = document_preserving(&c.bvh, &c.doc, &c.bvh.clip, &edit.frames)?;
    Ok((edit, doc))
}

/// Edits one clip and writes it; returns the edit and the time spent.
fn edit_and_write(
    c: &Clip,
    job: &Job,
    spec: &EditSpec,
    bar: &ProgressBar,
) -> Result<(Edit, Duration), CliError> {
    let start = Instant::now();
    let (edit, doc) = edit_document(c, spec, bar)?;
    if let Some(g) = &c.gltf {
        let kind = match crate::cmd::convert::kind_of(&PathBuf::from(job.dest.display())) {
            Some(k) if !job.dest.is_stdout() => k,
            _ => crate::cmd::convert::Kind::Bvh,
        };
        if kind != crate::cmd::convert::Kind::Bvh {
            let frames = sinew::io::bvh::transfer_frames(&c.bvh.model, g.model(), &edit.frames)?;
            crate::cmd::convert::write_clip(
                g,
                &frames,
                c.bvh.clip.frame_time,
                kind,
                [2, 0, 1],
                "-o",
                &job.dest,
            )
            .map_err(|e| match e {
                CliError::Other(m) => CliError::other(format!("{}: {m}", c.path.display())),
                e => e,
            })?;
            return Ok((edit, start.elapsed()));
        }
    }
    // Made (and checked: every number finite) before the destination is touched.
    let mut text = Vec::new();
    sinew::io::bvh::write(&doc, &mut text).map_err(|e| {
        CliError::other(format!(
            "{}: cannot write the edit as BVH: {e}; nothing was written to {}",
            c.path.display(),
            job.dest.display()
        ))
    })?;
    job.dest.write("-o", |w| w.write_all(&text))?;
    Ok((edit, start.elapsed()))
}

/// Runs an edit over `args` and returns the report (shared with `sinew demo`).
pub fn run_edit(args: &Args, show_progress: bool) -> Result<Report, CliError> {
    let spec = spec_of(args)?;
    let map_text = match &args.map {
        Some(p) => Some(crate::files::read_text(p, "--map")?),
        None => None,
    };
    let (jobs, created) = jobs(args)?;
    let result = edit_jobs(args, &spec, map_text.as_deref(), &jobs, show_progress);
    if result.is_err()
        && let Some(d) = &created
    {
        // Only an empty folder goes: clips written before the failure stay.
        let _ = std::fs::remove_dir(d);
    }
    result
}

/// Loads, edits and writes every job.
fn edit_jobs(
    args: &Args,
    spec: &EditSpec,
    map_text: Option<&str>,
    jobs: &[Job],
    show_progress: bool,
) -> Result<Report, CliError> {
    let threads = thread_count(args.threads, jobs.len());
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| CliError::other(format!("cannot start {threads} threads: {e}")))?;
    let start = Instant::now();
    let loaded: Vec<Clip> = pool.install(|| {
        jobs.par_iter()
            .map(|j| load_clip(&j.input, map_text))
            .collect::<Result<Vec<_>, _>>()
    })?;
    let total: usize = loaded.iter().map(|c| c.bvh.clip.len()).sum();
    let bar = ProgressBar::with_draw_target(
        Some(total as u64),
        if show_progress {
            ProgressDrawTarget::stderr()
        } else {
            ProgressDrawTarget::hidden()
        },
    );
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} editing {pos}/{len} frames [{bar:40}] {per_sec} {eta}",
        )
        .expect("a valid progress template")
        .progress_chars("=> "),
    );
    let edits: Vec<(Edit, Duration)> = pool.install(|| {
        loaded
            .par_iter()
            .zip(jobs.par_iter())
            .map(|(c, j)| edit_and_write(c, j, spec, &bar))
            .collect::<Result<Vec<_>, _>>()
    })?;
    bar.finish_and_clear();
    let seconds = start.elapsed().as_secs_f64();
    let margin = POP_MARGIN_DEG_PER_S.to_radians();
    let clips: Vec<ClipRecord> = pool.install(|| {
        loaded
            .par_iter()
            .zip(jobs.par_iter())
            .zip(edits.par_iter())
            .map(|((c, j), (e, t))| {
                let r = edit_report(&c.bvh.model, &c.map, &c.bvh.clip, e, margin)
                    .map_err(|e| CliError::other(e.to_string()))?;
                Ok(record(c, j, e, &r, t.as_secs_f64()))
            })
            .collect::<Result<_, CliError>>()
    })?;
    Ok(Report {
        clips,
        frames: total,
        fps: total as Real / seconds.max(1e-12),
        seconds,
        threads,
    })
}

/// Runs `sinew edit`.
pub fn run(args: Args, out: &mut dyn Write) -> CmdResult {
    let report = run_edit(&args, !args.quiet && !args.json)?;
    let mut stderr = std::io::stderr();
    let to_stdout = Output::Stdout;
    let out = crate::files::report_writer(
        (args.output.as_os_str() == "-").then_some(&to_stdout),
        out,
        &mut stderr,
    );
    if args.json {
        write_json(out, &report)?;
    } else {
        write_report(out, &report)?;
    }
    Ok(Outcome::Done)
}

/// A new folder under the system's temporary folder (never an existing one).
fn fresh_temp_dir(stem: &str) -> Result<PathBuf, CliError> {
    let base = std::env::temp_dir();
    for k in 0..1000 {
        let dir = base.join(format!("{stem}-{}-{k}", std::process::id()));
        match std::fs::create_dir(&dir) {
            Ok(()) => return Ok(dir),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => {
                return Err(CliError::other(format!(
                    "cannot create a folder in '{}': {e}",
                    base.display()
                )));
            }
        }
    }
    Err(CliError::other(format!(
        "cannot find a free folder name in '{}'",
        base.display()
    )))
}

/// The clip-editing part of `sinew demo`: the built-in walk with its feet locked and the left
/// hand held in front of the body at a fixed height (the GAMES-105 lab task), written to a new
/// temporary folder.
pub fn demo(out: &mut dyn Write) -> Result<(), CliError> {
    writeln!(
        out,
        "\n== Clip editing: the built-in walk, feet locked, left hand held 0.25 m left and 0.35 m ahead of the hips at 1.0 m height =="
    )?;
    let dir = fresh_temp_dir("sinew-demo")?;
    let input = dir.join("games105_walk60.bvh");
    sinew::io::write_atomic(&input, false, |w| {
        w.write_all(crate::models::humanoid_bvh().as_bytes())
    })
    .map_err(|e| CliError::other(e.to_string()))?;
    let hand = Vec3::new(0.25, 0.35, 1.0);
    let args = Args {
        input,
        output: dir.join("games105_walk60_edited.bvh"),
        pins: Vec::new(),
        pins_relative: vec![format!("lWrist={},{},{}", hand.x, hand.y, hand.z)],
        lock_feet: true,
        ground: None,
        ground_plane: None,
        blend: 0.1,
        map: None,
        rig: None,
        limits: None,
        prior: None,
        prior_weight: 1e-6,
        threads: Some(1),
        force: false,
        json: false,
        quiet: true,
    };
    let report = run_edit(&args, false)?;
    write_report(out, &report)?;
    writeln!(
        out,
        "wrote the edited clip to {} (a new temporary folder; the original is next to it)",
        args.output.display()
    )?;
    Ok(())
}
