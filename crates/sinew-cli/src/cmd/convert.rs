//! `sinew convert IN -o OUT`: motion between BVH and glTF, and the one writer of clips in either
//! format that `solve --out` and `edit` use too.

use crate::files::Output;
use crate::models::{self, Loaded};
use crate::{CliError, CmdResult, Outcome};
use sinew::io::bvh::document_from_model;
use sinew::math::Real;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Convert a model and its clip between BVH and glTF/GLB (both ways; any model to either).
///
/// BVH to glTF writes a new GLB: one node per joint and End Site, a skin of the joints, and
/// the clip as one animation (a key per frame, LINEAR). glTF to glTF writes the input file back
/// with the clip's animation rewritten and everything else kept. To BVH: the input's own layout
/// for a BVH input; otherwise one BVH joint per model joint, the root with position channels,
/// rotations in the order of --order.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The input: a .bvh, .gltf, .glb or .urdf file, or a built-in model.
    #[arg(value_name = "IN")]
    pub input: String,
    /// Where to write: a .bvh, .glb or .gltf file (`-`: BVH to standard output).
    #[arg(short = 'o', long = "out", value_name = "OUT")]
    pub out: PathBuf,
    /// Overwrite OUT if it exists.
    #[arg(long)]
    pub force: bool,
    /// The rotation channel order of a BVH written from a model that is not BVH: three of X, Y,
    /// Z, e.g. ZXY (`Zrotation Xrotation Yrotation`, the rotation R = Rz Rx Ry).
    #[arg(long, value_name = "XYZ", default_value = "ZXY", value_parser = parse_order)]
    pub order: [usize; 3],
}

/// `ZXY` as axes `[2, 0, 1]`.
pub fn parse_order(s: &str) -> Result<[usize; 3], String> {
    let axes: Vec<usize> = s
        .chars()
        .map(|c| match c.to_ascii_uppercase() {
            'X' => Ok(0),
            'Y' => Ok(1),
            'Z' => Ok(2),
            c => Err(format!("'{c}' is not an axis (X, Y or Z)")),
        })
        .collect::<Result<_, _>>()?;
    match axes[..] {
        [a, b, c] if a != b && b != c && a != c => Ok([a, b, c]),
        _ => Err(format!(
            "expected three different axes such as ZXY, got '{s}'"
        )),
    }
}

/// The file kinds a clip is written as.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum Kind {
    /// BVH text.
    Bvh,
    /// Binary glTF.
    Glb,
    /// glTF JSON.
    Gltf,
}

/// The kind of a destination by its extension (`-` is BVH on standard output).
pub fn kind_of(path: &Path) -> Option<Kind> {
    if path.as_os_str() == "-" {
        return Some(Kind::Bvh);
    }
    match sinew::io::lowercase_extension(path).as_deref() {
        Some("bvh") => Some(Kind::Bvh),
        Some("glb") => Some(Kind::Glb),
        Some("gltf") => Some(Kind::Gltf),
        _ => None,
    }
}

/// Checks before any work that `loaded`'s clip can be written as `kind`.
pub fn check_kind(loaded: &Loaded, kind: Kind, flag: &str, path: &Path) -> Result<(), CliError> {
    if kind == Kind::Gltf && loaded.gltf().is_none() {
        return Err(CliError::input(format!(
            "{flag} {}: a new glTF file is written as binary .glb (only a glTF input is written back as .gltf)",
            path.display()
        )));
    }
    if kind == Kind::Bvh && loaded.bvh().is_none() {
        let roots: Vec<&str> = loaded
            .model()
            .roots()
            .map(|r| loaded.model().joints()[r.0].name.as_str())
            .collect();
        if roots.len() > 1 {
            return Err(CliError::input(format!(
                "{flag} {}: BVH has one ROOT, but '{}' has {} root joints ({})",
                path.display(),
                loaded.label,
                roots.len(),
                roots.join(", ")
            )));
        }
    }
    Ok(())
}

/// The bytes of `frames` (the model's configurations, `frame_time` seconds apart) as `kind`:
/// BVH in the input's own layout for a BVH input, else from the model with rotation `order`;
/// glTF written back into a glTF input, else a new GLB.
pub fn encode(
    loaded: &Loaded,
    frames: &[Vec<Real>],
    frame_time: Real,
    kind: Kind,
    order: [usize; 3],
) -> Result<Vec<u8>, String> {
    let mut out = Vec::new();
    match kind {
        Kind::Bvh => match loaded.bvh() {
            Some(b) => b.write(frames, &mut out).map_err(|e| e.to_string())?,
            None => {
                let doc = document_from_model(loaded.model(), frames, frame_time, order)
                    .map_err(|e| e.to_string())?;
                sinew::io::bvh::write(&doc, &mut out).map_err(|e| e.to_string())?;
            }
        },
        Kind::Glb | Kind::Gltf => match loaded.gltf() {
            Some(g) => {
                out = g
                    .write_edited(frames, frame_time, kind == Kind::Glb)
                    .map_err(|e| e.to_string())?
            }
            None => {
                out = sinew::io::gltf::write_new(
                    loaded.model(),
                    frames,
                    frame_time,
                    loaded.model().name(),
                )
                .map_err(|e| e.to_string())?
            }
        },
    }
    Ok(out)
}

/// Writes `frames` as `kind` to `output` (made in full, and checked, before the destination is
/// touched).
pub fn write_clip(
    loaded: &Loaded,
    frames: &[Vec<Real>],
    frame_time: Real,
    kind: Kind,
    order: [usize; 3],
    flag: &str,
    output: &Output,
) -> Result<(), CliError> {
    let bytes = encode(loaded, frames, frame_time, kind, order).map_err(|e| {
        CliError::other(format!(
            "{flag}: cannot write {}: {e}; nothing was written",
            output.display()
        ))
    })?;
    output.write(flag, |w| w.write_all(&bytes))
}

fn kind_name(k: Kind) -> &'static str {
    match k {
        Kind::Bvh => "BVH",
        Kind::Glb => "GLB",
        Kind::Gltf => "glTF",
    }
}

/// Runs `sinew convert`.
pub fn run(args: Args, out: &mut dyn Write) -> CmdResult {
    let Some(kind) = kind_of(&args.out) else {
        return Err(CliError::input(format!(
            "-o {}: expected a .bvh, .glb or .gltf file",
            args.out.display()
        )));
    };
    let loaded = models::resolve(&args.input)?;
    check_kind(&loaded, kind, "-o", &args.out)?;
    let output = Output::new("-o", &args.out, args.force)?;
    let mut stderr = std::io::stderr();
    let report = crate::files::report_writer(Some(&output), out, &mut stderr);
    let model = loaded.model();
    let (frames, frame_time) = match loaded.clip() {
        Some(c) if !c.is_empty() => (c.frames.clone(), c.frame_time),
        _ => (vec![model.neutral()], 1.0 / 30.0),
    };
    write_clip(
        &loaded, &frames, frame_time, kind, args.order, "-o", &output,
    )?;
    let order: String = args.order.iter().map(|&a| ['X', 'Y', 'Z'][a]).collect();
    let how = match (kind, loaded.bvh().is_some(), loaded.gltf().is_some()) {
        (Kind::Bvh, true, _) => "the input's own channel layout".to_string(),
        (Kind::Bvh, false, _) => format!("rotation order {order}, root with position channels"),
        (_, _, true) => {
            "the input file with its clip's animation rewritten, everything else kept".into()
        }
        _ => "a new GLB: one node per joint and End Site, one skin, one animation".into(),
    };
    writeln!(
        report,
        "converted {} ({}, {} joints, {} frames, {} s per frame) to {} ({}: {how})",
        loaded.label,
        loaded.format(),
        model.joints().len(),
        frames.len(),
        frame_time,
        output.display(),
        kind_name(kind)
    )?;
    Ok(Outcome::Done)
}
