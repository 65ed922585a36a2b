//! `sinew fk MODEL`: world position and rotation of every joint and frame.

use crate::models;
use crate::output::{PoseList, frame_poses, write_json, write_pose_table};
use crate::{CmdResult, Outcome};
use std::io::Write;

/// Forward kinematics: the world position and rotation of every joint and frame (End Sites
/// included), in the file's units.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// A built-in model (humanoid, panda, ur5, iiwa, g1) or a path to a .bvh or .urdf file.
    #[arg(value_name = "MODEL")]
    pub model: String,
    /// The clip frame to pose (default 0 when the model has a clip, else the rest pose).
    #[arg(long, value_name = "N", conflicts_with = "rest", allow_negative_numbers = true,
          value_parser = |s: &str| crate::options::whole(s, 0, u32::MAX.into()).map(|n| n as usize))]
    pub frame: Option<usize>,
    /// The rest pose: every channel zero (the neutral configuration; the root at the origin).
    #[arg(long)]
    pub rest: bool,
    /// Print one JSON object `{"joints": [{"name", "position", "rotation"}, ...]}`.
    #[arg(long)]
    pub json: bool,
}

/// Runs `sinew fk`.
pub fn run(args: Args, out: &mut dyn Write) -> CmdResult {
    let loaded = models::resolve(&args.model)?;
    let model = loaded.model();
    let (q, what) = match (args.rest, args.frame) {
        (true, _) => (model.neutral(), "rest pose".to_string()),
        (false, Some(n)) => (loaded.clip_frame(n)?, clip_label(&loaded, n)),
        (false, None) => match loaded.clip() {
            Some(c) if !c.is_empty() => (loaded.clip_frame(0)?, clip_label(&loaded, 0)),
            _ => (model.neutral(), "rest pose".to_string()),
        },
    };
    let poses = frame_poses(model, &q)?;
    if args.json {
        write_json(out, &PoseList { joints: poses })?;
        return Ok(Outcome::Done);
    }
    writeln!(
        out,
        "{} ({}): {what}; world positions in the file's units, rotations as quaternions",
        model.name(),
        loaded.label
    )?;
    write_pose_table(out, &poses)?;
    Ok(Outcome::Done)
}

fn clip_label(loaded: &models::Loaded, n: usize) -> String {
    let len = loaded.clip().map_or(0, |c| c.len());
    format!("frame {n} of {len}")
}
