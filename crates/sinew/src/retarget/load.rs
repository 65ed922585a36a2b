//! A retarget target from a document: a BVH character or a URDF robot, by its text, with the
//! mapping file applied; and the built-in targets. Every front end (the command line, the
//! viewer, the Python package) reads the file its own way and hands the text here, so the rules
//! live in one place:
//!
//! - a BVH document is a character target ([`Target::character`]): key bodies from its humanoid
//!   map, written back in its own channel layout;
//! - a URDF document is a robot target ([`Target::from_urdf_model`]); it needs a floating base:
//!   a `floating` joint in the file, or `floating_base` (`--floating-base`), which adds a free
//!   root above its root link;
//! - the built-in `g1` is a humanoid robot and always gets its free root; the built-in
//!   `humanoid` is the GAMES-105 character.

use super::{RetargetError, Target};
use crate::io::builtin::{Builtin, Format};
use crate::io::bvh::{BvhOptions, from_text};

/// What a target document is.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum TargetFormat {
    /// A BVH character.
    Bvh,
    /// A URDF robot.
    Urdf,
}

impl TargetFormat {
    /// The format of a file by its extension (`.bvh` or `.urdf`, any case), or `None`.
    pub fn of_extension(ext: &str) -> Option<TargetFormat> {
        match ext.to_ascii_lowercase().as_str() {
            "bvh" => Some(TargetFormat::Bvh),
            "urdf" => Some(TargetFormat::Urdf),
            _ => None,
        }
    }
}

/// How to read a target document.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TargetLoad<'a> {
    /// A name for messages and the model (a file stem or built-in name).
    pub label: &'a str,
    /// A mapping file's text (see [`mapping`](super::mapping)) overriding the detected key
    /// bodies.
    pub map_json: Option<&'a str>,
    /// Add a free root to a URDF robot whose root link is fixed.
    pub floating_base: bool,
    /// Largest document accepted [bytes].
    pub max_file_size: u64,
}

impl Default for TargetLoad<'_> {
    fn default() -> Self {
        TargetLoad {
            label: "target",
            map_json: None,
            floating_base: false,
            max_file_size: crate::io::file::DEFAULT_MAX_FILE_SIZE,
        }
    }
}

fn load_error(label: &str, e: impl std::fmt::Display) -> RetargetError {
    RetargetError::Load {
        target: label.to_string(),
        message: e.to_string(),
    }
}

impl Target {
    /// The target that the document `text` of `format` describes (see the [module
    /// docs](self)).
    pub fn from_document(
        text: &str,
        format: TargetFormat,
        opts: &TargetLoad<'_>,
    ) -> Result<Target, RetargetError> {
        match format {
            TargetFormat::Bvh => {
                let bvh_opts = BvhOptions {
                    max_file_size: opts.max_file_size,
                    ..BvhOptions::default()
                };
                let bvh = from_text(text, opts.label, &bvh_opts)
                    .map_err(|e| load_error(opts.label, e))?;
                let mut target = Target::character(bvh, None)?;
                if let Some(t) = opts.map_json {
                    let mut map = target.map.clone();
                    map.apply_json(&target.model, t)?;
                    map.check(&format!("target '{}'", opts.label))?;
                    target.map = map;
                }
                Ok(target)
            }
            TargetFormat::Urdf => {
                let urdf_opts = crate::io::urdf::UrdfOptions {
                    max_file_size: opts.max_file_size,
                    floating_base: opts.floating_base,
                    ..Default::default()
                };
                let load = crate::io::urdf::parse_urdf(text, &urdf_opts)
                    .map_err(|e| load_error(opts.label, e))?;
                Target::from_urdf_model(text, &load.model, opts.map_json)
            }
        }
    }

    /// The target a built-in model makes (the G1 with its free root added), with `map_json`
    /// applied.
    pub fn from_builtin(b: &Builtin, map_json: Option<&str>) -> Result<Target, RetargetError> {
        let format = match b.format {
            Format::Bvh => TargetFormat::Bvh,
            Format::Urdf => TargetFormat::Urdf,
        };
        Target::from_document(
            b.text,
            format,
            &TargetLoad {
                label: b.name,
                map_json,
                // A built-in robot is retargeted onto as a humanoid or legged robot: it stands
                // on the ground with a free root.
                floating_base: true,
                ..TargetLoad::default()
            },
        )
    }
}
