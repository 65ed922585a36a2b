//! The report of `sinew edit`: one record per clip (what changed, foot skate, pins, pops,
//! bends), as JSON or as text.

use super::{Clip, Job};
use crate::CliError;
use crate::output::table_name;
use serde::Serialize;
use sinew::math::Real;
use sinew::motion::edit::Edit;
use sinew::motion::metrics::EditReport;
use std::io::Write;

/// The per-clip record of the report.
#[derive(Serialize, Debug)]
pub struct ClipRecord {
    /// Input file.
    pub input: String,
    /// Output file.
    pub output: String,
    /// Detected (or given) humanoid layout.
    pub layout: String,
    /// Frames.
    pub frames: usize,
    /// Time to solve and write the clip [s].
    pub seconds: Real,
    /// Metres per model unit, when the layout documents it.
    pub unit_m: Option<Real>,
    /// Foot contacts found (intervals over all heels and toes).
    pub contacts: usize,
    /// Mean and largest horizontal foot slide during contacts, before and after [model units].
    pub skate: Option<SkateRecord>,
    /// Pin errors.
    pub pins: Vec<PinRecord>,
    /// Largest joint speed of the clip and of the edit [deg/frame].
    pub max_joint_speed: [Real; 2],
    /// Largest joint acceleration of the clip and of the edit [deg/frame²].
    pub max_joint_accel: [Real; 2],
    /// Joints the edit turns faster than the clip's own maximum plus the margin.
    pub pops: Vec<PopRecord>,
    /// Frames with a knee or elbow bent the wrong way, clip and edit, per limb.
    pub wrong_bends: Vec<BendRecord>,
    /// Largest hips offset from pulling goals [model units].
    pub max_hips_offset: Real,
}

/// Foot skate before and after.
#[derive(Serialize, Debug)]
pub struct SkateRecord {
    /// Mean before [model units].
    pub mean_before: Real,
    /// Largest before.
    pub max_before: Real,
    /// Mean after.
    pub mean_after: Real,
    /// Largest after.
    pub max_after: Real,
    /// Contact frames measured.
    pub samples: usize,
}

/// One pin's errors.
#[derive(Serialize, Debug)]
pub struct PinRecord {
    /// Joint.
    pub joint: String,
    /// Pinned frames.
    pub frames: usize,
    /// Mean error [model units].
    pub mean: Real,
    /// Largest error [model units].
    pub max: Real,
}

/// A joint the edit turns faster than the clip does.
#[derive(Serialize, Debug)]
pub struct PopRecord {
    /// Joint.
    pub joint: String,
    /// Edited speed [deg/frame].
    pub edited: Real,
    /// The clip's own largest speed for the joint [deg/frame].
    pub original: Real,
}

/// Wrong-way bends of one limb.
#[derive(Serialize, Debug)]
pub struct BendRecord {
    /// Limb.
    pub limb: String,
    /// Frames bent the wrong way in the clip.
    pub clip: usize,
    /// Frames bent the wrong way in the edit.
    pub edit: usize,
    /// Side changes between frames in the edit.
    pub flips: usize,
}

/// The whole report.
#[derive(Serialize, Debug)]
pub struct Report {
    /// Per clip.
    pub clips: Vec<ClipRecord>,
    /// Frames over all clips.
    pub frames: usize,
    /// Wall time of loading, solving and writing [s].
    pub seconds: Real,
    /// Frames per second over that time.
    pub fps: Real,
    /// Threads used.
    pub threads: usize,
}

/// Joint speeds above the clip's own maximum for that joint by more than this count as pops
/// [deg/s] (2°/frame at 60 fps, 1°/frame at 120 fps).
pub const POP_MARGIN_DEG_PER_S: Real = 120.0;
pub(super) fn record(
    c: &Clip,
    job: &Job,
    edit: &Edit,
    r: &EditReport,
    seconds: Real,
) -> ClipRecord {
    let deg = |x: Real| x.to_degrees();
    ClipRecord {
        input: job.input.display().to_string(),
        output: job.dest.display(),
        layout: c.map.layout().to_string(),
        frames: r.frames,
        seconds,
        unit_m: r.unit_m,
        contacts: edit.contacts.iter().map(|p| p.intervals.len()).sum(),
        skate: (!edit.contacts.is_empty()).then_some(SkateRecord {
            mean_before: r.skate_before.mean,
            max_before: r.skate_before.max,
            mean_after: r.skate_after.mean,
            max_after: r.skate_after.max,
            samples: r.skate_after.samples,
        }),
        pins: r
            .pins
            .iter()
            .map(|(j, n, mean, max)| PinRecord {
                joint: j.clone(),
                frames: *n,
                mean: *mean,
                max: *max,
            })
            .collect(),
        max_joint_speed: [deg(r.original.speed), deg(r.edited.speed)],
        max_joint_accel: [deg(r.original.accel), deg(r.edited.accel)],
        pops: r
            .pops
            .iter()
            .map(|(j, e, o)| PopRecord {
                joint: j.clone(),
                edited: deg(*e),
                original: deg(*o),
            })
            .collect(),
        wrong_bends: r
            .bends
            .iter()
            .map(|(l, o, e)| BendRecord {
                limb: l.clone(),
                clip: o.wrong_side,
                edit: e.wrong_side,
                flips: e.flips,
            })
            .collect(),
        max_hips_offset: r.max_hips_offset,
    }
}

fn fmt_len(x: Real, unit: Option<Real>) -> String {
    match unit {
        Some(u) => format!("{:.3} cm", x * u * 100.0),
        None => format!("{x:.4} u"),
    }
}

/// Writes the human-readable report.
pub fn write_report(out: &mut dyn Write, r: &Report) -> Result<(), CliError> {
    for c in &r.clips {
        writeln!(
            out,
            "{} -> {} ({}, {} frames, {:.3} s)",
            c.input, c.output, c.layout, c.frames, c.seconds
        )?;
        if let Some(s) = &c.skate {
            writeln!(
                out,
                "  foot skate [mean / max]: before {} / {}, after {} / {} ({} contacts, {} contact frames)",
                fmt_len(s.mean_before, c.unit_m),
                fmt_len(s.max_before, c.unit_m),
                fmt_len(s.mean_after, c.unit_m),
                fmt_len(s.max_after, c.unit_m),
                c.contacts,
                s.samples
            )?;
        }
        for p in &c.pins {
            writeln!(
                out,
                "  pin {}: {} frames, error mean {} max {}",
                table_name(&p.joint),
                p.frames,
                fmt_len(p.mean, c.unit_m),
                fmt_len(p.max, c.unit_m)
            )?;
        }
        writeln!(
            out,
            "  largest joint turn per frame: clip {:.2}°, edit {:.2}°; acceleration {:.2} -> {:.2} °/frame²; hips moved up to {}",
            c.max_joint_speed[0],
            c.max_joint_speed[1],
            c.max_joint_accel[0],
            c.max_joint_accel[1],
            fmt_len(c.max_hips_offset, c.unit_m)
        )?;
        if c.pops.is_empty() {
            writeln!(
                out,
                "  no joint turns faster than in the clip (+{POP_MARGIN_DEG_PER_S:.0}°/s)"
            )?;
        }
        for p in &c.pops {
            writeln!(
                out,
                "  faster than the clip: {} {:.2}°/frame (clip {:.2})",
                table_name(&p.joint),
                p.edited,
                p.original
            )?;
        }
        let worse: Vec<String> = c
            .wrong_bends
            .iter()
            .filter(|b| b.edit > b.clip || b.flips > 0)
            .map(|b| {
                format!(
                    "{} {} frames (clip {}), {} flips",
                    b.limb, b.edit, b.clip, b.flips
                )
            })
            .collect();
        let in_clip: Vec<String> = c
            .wrong_bends
            .iter()
            .filter(|b| b.clip > 0)
            .map(|b| format!("{} {} frames", b.limb, b.clip))
            .collect();
        if worse.is_empty() {
            write!(
                out,
                "  no knee or elbow flips or bends the wrong way more than in the clip"
            )?;
            if in_clip.is_empty() {
                writeln!(out)?;
            } else {
                writeln!(out, " (the clip itself: {})", in_clip.join(", "))?;
            }
        } else {
            writeln!(out, "  bent the wrong way: {}", worse.join("; "))?;
        }
    }
    writeln!(
        out,
        "{} frames in {:.3} s: {:.0} frames/s on {} thread{}",
        r.frames,
        r.seconds,
        r.fps,
        r.threads,
        if r.threads == 1 { "" } else { "s" }
    )?;
    Ok(())
}
