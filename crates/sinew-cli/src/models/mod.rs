//! Resolving the MODEL argument: a built-in name or a path to a `.bvh`, `.urdf`, MJCF (`.xml`,
//! `.mjcf`), `.sdf`, `.gltf` or `.glb` file.
//!
//! One rule for every argument that takes a file or a built-in name (MODEL, `--prior`, the arm
//! of `bench arm`): a path that exists is the file; a built-in name is used only when no file
//! or folder of that name exists ([`is_builtin_name`]). `./humanoid` always names a file.
//!
//! The built-in files are compiled into the binary, so `sinew demo` and `sinew info humanoid`
//! work from any directory.

mod xml;

use crate::CliError;
use sinew::io::bvh::{Bvh, BvhOptions, Clip, load_bvh};
use sinew::io::gltf::{AnimationRef, GltfFile, GltfOptions, load_gltf};
use sinew::io::urdf::{UrdfLoad, UrdfOptions, load_urdf};
use sinew::math::Real;
use sinew::model::{FrameId, Model};
use std::path::Path;

pub use sinew::io::builtin::humanoid_bvh;

/// Where a model came from, with what only that kind of file has.
#[derive(Debug)]
pub enum Source {
    /// A BVH file: model, clip and the layout to write it back.
    Bvh(Box<Bvh>),
    /// A URDF robot.
    Urdf(Box<Model>),
    /// A MuJoCo (MJCF) model.
    Mjcf(Box<Model>),
    /// An SDF model.
    Sdf(Box<Model>),
    /// A glTF or GLB file: a skin's joints, an animation, and the document to write edits into.
    Gltf(Box<GltfFile>),
}

/// The skin and animation of glTF files (`--skin`, `--animation`), set once from the options.
static GLTF_PICK: std::sync::Mutex<(Option<usize>, Option<String>)> =
    std::sync::Mutex::new((None, None));

/// Sets the skin and animation read from glTF files.
pub fn set_gltf_pick(skin: Option<usize>, animation: Option<String>) {
    *GLTF_PICK.lock().unwrap_or_else(|e| e.into_inner()) = (skin, animation);
}

/// The glTF reading options of this run.
pub fn gltf_options() -> GltfOptions {
    let (skin, animation) = GLTF_PICK.lock().unwrap_or_else(|e| e.into_inner()).clone();
    GltfOptions {
        skin,
        animation: animation.as_deref().map(AnimationRef::parse),
        max_file_size: crate::files::max_file_size(),
        ..GltfOptions::default()
    }
}

/// Loads a `.gltf` or `.glb` file with this run's `--skin` and `--animation`.
pub fn load_gltf_file(path: &Path, label: &str) -> Result<Loaded, CliError> {
    let g = load_gltf(path, &gltf_options())
        .map_err(|e| crate::files::load_error("cannot load glTF model", &e))?;
    let mut notes = g.notes.clone();
    if g.skins.len() > 1 {
        let list: Vec<String> = g
            .skins
            .iter()
            .enumerate()
            .map(|(i, s)| {
                format!(
                    "{i} {} ({} joints)",
                    s.name.as_deref().unwrap_or("(no name)"),
                    s.joints
                )
            })
            .collect();
        notes.push(format!("skins: {}", list.join(", ")));
    }
    if !g.animations.is_empty() {
        let list: Vec<String> = (0..g.animations.len())
            .map(|i| format!("{i} {}", g.animation_name(i)))
            .collect();
        notes.push(format!("animations: {}", list.join(", ")));
    }
    Ok(Loaded {
        label: label.to_string(),
        source: Source::Gltf(Box::new(g)),
        notes,
        closures: Vec::new(),
    })
}

/// A loaded model.
#[derive(Debug)]
pub struct Loaded {
    /// What the user named: the built-in name or the path.
    pub label: String,
    /// The model and its extras.
    pub source: Source,
    /// What the loader left out or changed (frozen mimic joints, ignored elements).
    pub notes: Vec<String>,
    /// The model's closed loops (SDF joints that close a loop, MJCF connect and weld), held by
    /// every solve.
    pub closures: Vec<sinew::task::Closure>,
}

impl Loaded {
    /// The kinematic model.
    pub fn model(&self) -> &Model {
        match &self.source {
            Source::Bvh(b) => &b.model,
            Source::Urdf(m) | Source::Mjcf(m) | Source::Sdf(m) => m,
            Source::Gltf(g) => &g.model,
        }
    }
    /// The glTF file, when the model is one.
    pub fn gltf(&self) -> Option<&GltfFile> {
        match &self.source {
            Source::Gltf(g) => Some(g),
            _ => None,
        }
    }
    /// The file format: `bvh`, `urdf`, `mjcf`, `sdf` or `gltf`.
    pub fn format(&self) -> &'static str {
        match &self.source {
            Source::Bvh(_) => "bvh",
            Source::Urdf(_) => "urdf",
            Source::Mjcf(_) => "mjcf",
            Source::Sdf(_) => "sdf",
            Source::Gltf(_) => "gltf",
        }
    }
    /// The BVH file, when the model is one.
    pub fn bvh(&self) -> Option<&Bvh> {
        match &self.source {
            Source::Bvh(b) => Some(b),
            _ => None,
        }
    }
    /// The motion clip (BVH files, and glTF files with an animation).
    pub fn clip(&self) -> Option<&Clip> {
        match &self.source {
            Source::Bvh(b) => Some(&b.clip),
            Source::Gltf(g) if g.animation.is_some() => Some(&g.clip),
            _ => None,
        }
    }
    /// True for a robot description (URDF, MJCF, SDF), false for a character (BVH).
    pub fn is_robot(&self) -> bool {
        matches!(
            self.source,
            Source::Urdf(_) | Source::Mjcf(_) | Source::Sdf(_)
        )
    }
    /// The frame held fixed when no base is given: the root joint's frame for a BVH file, the
    /// root link (the frame fixed in the world) for a URDF robot.
    pub fn default_base(&self) -> FrameId {
        let model = self.model();
        if self.is_robot()
            && let Some(i) = model.frames().iter().position(|f| f.joint.is_none())
        {
            return FrameId(i);
        }
        let root = model
            .roots()
            .next()
            .expect("a model has at least one joint");
        model.joint_frame(root).unwrap_or(FrameId(0))
    }
    /// The configuration of clip frame `index`, or an error naming the clip length.
    pub fn clip_frame(&self, index: usize) -> Result<Vec<Real>, CliError> {
        let Some(clip) = self.clip() else {
            return Err(CliError::input(format!(
                "'{}' is a robot without motion: there is no frame {index} (use the rest pose)",
                self.label
            )));
        };
        match clip.frames.get(index) {
            Some(q) => Ok(q.clone()),
            None if clip.is_empty() => Err(CliError::input(format!(
                "frame {index} is out of range: the clip of '{}' has no frames",
                self.label
            ))),
            None => Err(CliError::input(format!(
                "frame {index} is out of range: the clip of '{}' has {} frames (0..={})",
                self.label,
                clip.len(),
                clip.len() - 1
            ))),
        }
    }
}

fn builtin_list() -> String {
    sinew::io::builtin::names()
}

/// Loads a built-in model by name (see [`sinew::io::builtin::BUILTINS`]).
pub fn builtin(name: &str) -> Result<Loaded, CliError> {
    use sinew::io::builtin::BuiltinModel;
    let Some(b) = sinew::io::builtin::builtin(name) else {
        return Err(unknown(name));
    };
    match b.load().map_err(|e| CliError::other(e.to_string()))? {
        BuiltinModel::Bvh(bvh) => Ok(Loaded {
            label: name.to_string(),
            source: Source::Bvh(bvh),
            notes: Vec::new(),
            closures: Vec::new(),
        }),
        BuiltinModel::Urdf(load) => Ok(from_urdf(*load, name)),
    }
}

fn unknown(name: &str) -> CliError {
    let p = Path::new(name);
    if p.extension().is_some() || p.components().count() > 1 {
        CliError::input(format!(
            "model file '{name}' does not exist (a model is a .bvh, .urdf, .xml (MJCF), .mjcf, .sdf, .gltf or .glb file, or a built-in: {})",
            builtin_list()
        ))
    } else {
        CliError::input(format!(
            "unknown model '{name}': not a built-in ({}) and no such file",
            builtin_list()
        ))
    }
}

/// True when `arg` is to be read as the built-in `name`: it is that name and no file or folder
/// of that name exists (the library's rule, [`sinew::io::builtin::resolve`]).
pub fn is_builtin_name(arg: &str, name: &str) -> bool {
    sinew::io::builtin::resolve(arg).is_some_and(|b| b.name == name)
}

/// Resolves MODEL: a path that exists, else a built-in name, else an error.
pub fn resolve(arg: &str) -> Result<Loaded, CliError> {
    if sinew::io::builtin::resolve(arg).is_some() {
        return builtin(arg);
    }
    let path = Path::new(arg);
    if std::fs::symlink_metadata(path).is_err() {
        return Err(unknown(arg));
    }
    match sinew::io::lowercase_extension(path).as_deref() {
        Some("bvh") => {
            let opts = BvhOptions {
                max_file_size: crate::files::max_file_size(),
                ..BvhOptions::default()
            };
            let bvh = load_bvh(path, &opts)
                .map_err(|e| crate::files::load_error("cannot load BVH model", &e))?;
            Ok(Loaded {
                label: arg.to_string(),
                source: Source::Bvh(Box::new(bvh)),
                notes: Vec::new(),
                closures: Vec::new(),
            })
        }
        Some("urdf") => {
            let opts = UrdfOptions {
                max_file_size: crate::files::max_file_size(),
                ..UrdfOptions::default()
            };
            let load = load_urdf(path, &opts)
                .map_err(|e| crate::files::load_error("cannot load URDF model", &e))?;
            Ok(from_urdf(load, arg))
        }
        Some("gltf" | "glb") => load_gltf_file(path, arg),
        Some("xml" | "mjcf") => xml::mjcf(path, arg),
        Some("sdf") => xml::sdf(path, arg),
        Some(other) => Err(CliError::input(format!(
            "unsupported model file '{arg}' (.{other}): expected a .bvh, .urdf, .xml (MJCF), .mjcf, .sdf, .gltf or .glb file, or a built-in ({})",
            builtin_list()
        ))),
        None if sinew::io::builtin::builtin(arg).is_some() => Err(CliError::input(format!(
            "'{arg}' is a file here, and a path that exists is read as a file before a built-in name; it is not a .bvh, .urdf, .xml, .mjcf, .sdf, .gltf or .glb file (move it, or run from another folder to use the built-in '{arg}')"
        ))),
        None => Err(CliError::input(format!(
            "unsupported model file '{arg}': expected a .bvh, .urdf, .xml (MJCF), .mjcf, .sdf, .gltf or .glb file, or a built-in ({})",
            builtin_list()
        ))),
    }
}

/// A loaded URDF with the loader's report as notes.
fn from_urdf(load: UrdfLoad, label: &str) -> Loaded {
    let mut notes = Vec::new();
    if !load.frozen_mimic.is_empty() {
        notes.push(format!(
            "mimic joints made fixed: {}",
            load.frozen_mimic.join(", ")
        ));
    }
    for (link, frame) in &load.renamed_links {
        notes.push(format!("link '{link}' is the frame '{frame}'"));
    }
    for i in &load.ignored {
        notes.push(format!("ignored: {i}"));
    }
    Loaded {
        label: label.to_string(),
        source: Source::Urdf(Box::new(load.model)),
        notes,
        closures: Vec::new(),
    }
}
