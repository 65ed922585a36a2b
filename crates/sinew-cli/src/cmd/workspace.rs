//! `sinew workspace MODEL [--base B --tip T] [--samples N] [--seed S] [--voxel M] [-o FILE.png|FILE.json]`:
//! the sampled workspace of a chain's tip ([`sinew::workspace`]): reach, volume and dexterity,
//! printed, or written as numbers (`.json`) or as a picture of three slices (`.png`).
//!
//! The picture has no text (it is drawn without a font library): three panels side by side,
//! the base frame's XY, XZ and YZ planes through its origin (horizontal axis first, up
//! vertical), each cell coloured by the largest manipulability of the samples within half a
//! cell of the plane (viridis, from dark blue at 0 to yellow at the largest of all samples;
//! white where no sample fell), grey grid lines every [`grid_step`] and the two axes darker;
//! under the panels, the colour bar from 0 to that largest value. The report says the scale.

use crate::files::Output;
use crate::{CliError, CmdResult, Outcome};
use plotters::prelude::*;
use serde_json::json;
use sinew::kinematics::serial::SerialChain;
use sinew::math::Real;
use sinew::model::Chain;
use sinew::workspace::{MAX_SAMPLES, Slice, WorkspaceMap, WorkspaceOptions, sample};
use std::io::Write;
use std::path::PathBuf;

/// The sampled workspace of a chain's tip: reach, volume, dexterity (manipulability, and the
/// number of closed-form solutions where the chain has a closed form).
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The robot: a .urdf file or a built-in arm (ur5, iiwa, panda, g1).
    #[arg(value_name = "MODEL")]
    model: String,
    /// The chain's base frame [default for a built-in arm: its own; else the model's root link].
    #[arg(long)]
    base: Option<String>,
    /// The chain's tip frame [default for a built-in arm: its own].
    #[arg(long)]
    tip: Option<String>,
    /// Configurations sampled uniformly within the joint limits, 1 to 1000000.
    #[arg(long, default_value_t = 20_000, allow_negative_numbers = true,
          value_parser = |s: &str| crate::options::whole(s, 1, MAX_SAMPLES as u64).map(|n| n as usize))]
    samples: usize,
    /// The sampler's seed.
    #[arg(long, default_value_t = 1, allow_negative_numbers = true,
          value_parser = |s: &str| crate::options::whole(s, 0, u64::MAX))]
    seed: u64,
    /// The voxel edge of the volume estimate and the slices [model units; default: about 8
    /// samples per occupied voxel].
    #[arg(long, value_name = "LENGTH", allow_negative_numbers = true,
          value_parser = |s: &str| crate::options::positive_at_most(s, 1e6, "model units"))]
    voxel: Option<Real>,
    /// Write the numbers (FILE.json) or the slices (FILE.png); `-` writes JSON to standard
    /// output.
    #[arg(short = 'o', long = "out", value_name = "FILE")]
    out: Option<PathBuf>,
    /// Replace an existing FILE.
    #[arg(long)]
    force: bool,
    /// Print the numbers as one JSON object.
    #[arg(long)]
    json: bool,
}

/// What `-o` writes.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Kind {
    Json,
    Png,
}

/// Pixels per panel side.
const PANEL: u32 = 360;
/// Gap between and around panels.
const GAP: u32 = 12;
/// Height of the colour bar.
const BAR: u32 = 16;

/// The built-in arms' chains.
pub(crate) fn builtin_chain(name: &str) -> Option<(&'static str, &'static str)> {
    crate::cmd::bench::ARMS
        .iter()
        .find(|a| a.0 == name)
        .map(|a| (a.2, a.3))
}

/// Runs `sinew workspace`.
pub fn run(a: Args, out: &mut dyn Write) -> CmdResult {
    // The destination first: refused before any work.
    let dest = match &a.out {
        None => None,
        Some(p) => {
            let kind = if p.as_os_str() == "-" {
                Kind::Json
            } else {
                match sinew::io::lowercase_extension(p).as_deref() {
                    Some("json") => Kind::Json,
                    Some("png") => Kind::Png,
                    _ => {
                        return Err(CliError::input(format!(
                            "-o {}: the file must end in .json (the numbers) or .png (the slices)",
                            p.display()
                        )));
                    }
                }
            };
            Some((Output::new("-o", p, a.force)?, kind))
        }
    };
    let loaded = crate::models::resolve(&a.model)?;
    let model = loaded.model();
    let defaults = if crate::models::is_builtin_name(&a.model, &a.model) {
        builtin_chain(&a.model)
    } else {
        None
    };
    let base = match (&a.base, defaults) {
        (Some(b), _) => b.clone(),
        (None, Some((b, _))) => b.to_string(),
        (None, None) => model.frame_info(loaded.default_base())?.name.clone(),
    };
    let Some(tip) = a.tip.clone().or(defaults.map(|d| d.1.to_string())) else {
        return Err(CliError::input(
            "workspace needs --tip (the chain's tip frame)",
        ));
    };
    let chain = Chain::by_name(model, &base, &tip).map_err(|e| CliError::input(e.to_string()))?;
    let serial = SerialChain::new(model, &chain).map_err(|e| {
        CliError::input(format!(
            "workspace samples chains of revolute and prismatic joints: {e}"
        ))
    })?;
    let opts = WorkspaceOptions {
        samples: a.samples,
        seed: a.seed,
        voxel: a.voxel,
        solutions: true,
    };
    let map = sample(&serial, &opts).map_err(|e| CliError::input(e.to_string()))?;
    if !(map.reach.is_finite() && map.volume.is_finite() && map.manipulability.max.is_finite()) {
        return Err(CliError::other(
            "the sampled workspace has a non-finite number; nothing was written",
        ));
    }
    let names = crate::cmd::solve_all::serial_joint_names(model, &serial)?;
    let numbers = numbers_json(&a, &base, &tip, &map, &names);
    let mut stderr = std::io::stderr();
    let report = crate::files::report_writer(dest.as_ref().map(|d| &d.0), out, &mut stderr);
    match &dest {
        Some((o, Kind::Json)) => {
            o.write("-o", |w| {
                serde_json::to_writer_pretty(&mut *w, &numbers)?;
                writeln!(w)
            })?;
        }
        Some((o, Kind::Png)) => {
            let png = picture(&map)?;
            o.write("-o", |w| w.write_all(&png))?;
        }
        None => {}
    }
    if a.json && !matches!(dest, Some((Output::Stdout, _))) {
        writeln!(report, "{numbers}")?;
    } else if !a.json {
        write_report(report, &a, &base, &tip, &map)?;
        if let Some((o, kind)) = &dest {
            match kind {
                Kind::Json => writeln!(report, "wrote the numbers to {}", o.display())?,
                Kind::Png => writeln!(
                    report,
                    "wrote the slices to {}: base-frame XY, XZ and YZ planes through the origin, left to right; grid every {} m; colour viridis from 0 to {:.4} (the largest manipulability), white where no sample fell",
                    o.display(),
                    grid_step(&map),
                    map.manipulability.max
                )?,
            }
        }
    }
    Ok(Outcome::Done)
}

fn numbers_json(
    a: &Args,
    base: &str,
    tip: &str,
    map: &WorkspaceMap,
    names: &[String],
) -> serde_json::Value {
    let m = &map.manipulability;
    let solutions = map.solutions.as_ref().map(|s| {
        json!({
            "method": s.method,
            "free": match (s.free_joint, s.method.contains("swivel")) {
                (Some(k), _) => json!(names[k]),
                (None, true) => json!("swivel"),
                (None, false) => serde_json::Value::Null,
            },
            "histogram": s.histogram,
            "within_limits_histogram": s.within_histogram,
            "mean": s.mean,
            "within_limits_mean": s.within_mean,
        })
    });
    let (lo, hi) = map.bounds;
    json!({
        "model": a.model,
        "base": base,
        "tip": tip,
        "samples": map.samples.len(),
        "seed": a.seed,
        "reach": map.reach,
        "reach_configuration": names.iter().zip(&map.reach_configuration)
            .map(|(n, v)| (n.clone(), json!(v))).collect::<serde_json::Map<_, _>>(),
        "volume": map.volume,
        "volume_method": "voxels holding at least one sample, times the voxel volume",
        "voxel": map.voxel,
        "voxels": map.voxels,
        "bounds": {"min": [lo.x, lo.y, lo.z], "max": [hi.x, hi.y, hi.z]},
        "manipulability": {"min": m.min, "max": m.max, "mean": m.mean, "median": m.median},
        "solutions": solutions,
    })
}

fn write_report(
    out: &mut dyn Write,
    a: &Args,
    base: &str,
    tip: &str,
    map: &WorkspaceMap,
) -> Result<(), CliError> {
    let m = &map.manipulability;
    let (lo, hi) = map.bounds;
    writeln!(
        out,
        "{} {base} -> {tip}: {} configurations sampled within the joint limits (seed {})",
        a.model,
        map.samples.len(),
        a.seed
    )?;
    writeln!(
        out,
        "reach       {:.6} m from the base frame's origin",
        map.reach
    )?;
    writeln!(
        out,
        "volume      {:.6} m^3 ({} voxels of {:.4} m holding a sample)",
        map.volume, map.voxels, map.voxel
    )?;
    writeln!(
        out,
        "bounds      x {:.4} .. {:.4}, y {:.4} .. {:.4}, z {:.4} .. {:.4}",
        lo.x, hi.x, lo.y, hi.y, lo.z, hi.z
    )?;
    writeln!(
        out,
        "dexterity   manipulability min {:.3e} median {:.4} mean {:.4} max {:.4}",
        m.min, m.median, m.mean, m.max
    )?;
    match &map.solutions {
        Some(s) => writeln!(
            out,
            "solutions   closed form ({}): mean {:.2} per sample ({:.2} within the limits); samples with 0..8: {:?}",
            s.method, s.mean, s.within_mean, s.histogram
        )?,
        None => writeln!(out, "solutions   no closed form for this chain")?,
    }
    Ok(())
}

/// The grid spacing of the picture: 0.1, 0.2, 0.5 or 1 times a power of ten, about a tenth of
/// the largest extent.
fn grid_step(map: &WorkspaceMap) -> Real {
    let (lo, hi) = map.bounds;
    let ext = (hi - lo).max().max(1e-9);
    let raw = ext / 10.0;
    let p = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|f| f * p)
        .find(|&s| s >= raw)
        .unwrap_or(10.0 * p)
}

/// The three slices as a PNG file.
fn picture(map: &WorkspaceMap) -> Result<Vec<u8>, CliError> {
    let slices = [(0, 1), (0, 2), (1, 2)].map(|axes| map.slice(axes, None));
    let width = 3 * PANEL + 4 * GAP;
    let height = PANEL + 3 * GAP + BAR;
    let mut rgb = vec![255u8; (width * height * 3) as usize];
    let top = map.manipulability.max.max(Real::MIN_POSITIVE);
    let step = grid_step(map);
    let fail = |e: &dyn std::fmt::Display| CliError::other(format!("drawing the slices: {e}"));
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(&e))?;
        for (i, s) in slices.iter().enumerate() {
            let x0 = (GAP + i as u32 * (PANEL + GAP)) as i32;
            draw_slice(&root, s, x0, GAP as i32, top, step).map_err(|e| fail(&e))?;
        }
        // The colour bar under the panels.
        let y = (PANEL + 2 * GAP) as i32;
        let w = (width - 2 * GAP) as i32;
        for x in 0..w {
            let c = ViridisRGB::get_color(x as f64 / (w - 1).max(1) as f64);
            root.draw(&Rectangle::new(
                [(GAP as i32 + x, y), (GAP as i32 + x + 1, y + BAR as i32)],
                c.filled(),
            ))
            .map_err(|e| fail(&e))?;
        }
        root.present().map_err(|e| fail(&e))?;
    }
    let mut png = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut png, width, height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut w = enc.write_header().map_err(|e| fail(&e))?;
        w.write_image_data(&rgb).map_err(|e| fail(&e))?;
    }
    Ok(png)
}

type Area<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;

/// One slice in the square panel at `(x0, y0)`: the cells, scaled so that the larger side of
/// the slice fills the panel, then the grid and the axes.
fn draw_slice(
    root: &Area,
    s: &Slice,
    x0: i32,
    y0: i32,
    top: Real,
    step: Real,
) -> Result<(), String> {
    let side = PANEL as Real;
    let span = (s.width.max(s.height) as Real * s.cell).max(1e-12);
    let px = side / span;
    let to_x = |u: Real| x0 + ((u - s.origin.0) * px).round() as i32;
    let to_y = |v: Real| y0 + PANEL as i32 - ((v - s.origin.1) * px).round() as i32;
    root.draw(&Rectangle::new(
        [(x0, y0), (x0 + PANEL as i32, y0 + PANEL as i32)],
        RGBColor(250, 250, 250).filled(),
    ))
    .map_err(|e| e.to_string())?;
    for j in 0..s.height {
        for i in 0..s.width {
            let Some(m) = s.cells[j * s.width + i] else {
                continue;
            };
            let u = s.origin.0 + i as Real * s.cell;
            let v = s.origin.1 + j as Real * s.cell;
            let c = ViridisRGB::get_color((m / top).clamp(0.0, 1.0));
            root.draw(&Rectangle::new(
                [(to_x(u), to_y(v + s.cell)), (to_x(u + s.cell), to_y(v))],
                c.filled(),
            ))
            .map_err(|e| e.to_string())?;
        }
    }
    // Grid lines every `step`, and the base frame's two axes.
    let (u1, v1) = (s.origin.0 + span, s.origin.1 + span);
    let grey = RGBColor(200, 200, 200);
    let mut u = (s.origin.0 / step).ceil() * step;
    while u <= u1 {
        let x = to_x(u);
        let c = if u.abs() < 0.5 * step { BLACK } else { grey };
        root.draw(&PathElement::new(vec![(x, y0), (x, y0 + PANEL as i32)], c))
            .map_err(|e| e.to_string())?;
        u += step;
    }
    let mut v = (s.origin.1 / step).ceil() * step;
    while v <= v1 {
        let y = to_y(v);
        let c = if v.abs() < 0.5 * step { BLACK } else { grey };
        root.draw(&PathElement::new(vec![(x0, y), (x0 + PANEL as i32, y)], c))
            .map_err(|e| e.to_string())?;
        v += step;
    }
    Ok(())
}
