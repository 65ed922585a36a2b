//! Loading robot descriptions from URDF.
//!
//! [`load_urdf`] reads a file, [`parse_urdf`] a string; both give a [`UrdfLoad`]: the kinematic
//! [`Model`] and a report of what was frozen, renamed or left out. The XML is read by the
//! `urdf-rs` crate; everything after that (the tree, the checks, the mapping) is done here.
//!
//! # What is read
//!
//! | URDF | sinew |
//! |---|---|
//! | `<robot name>` | the model's name (the file stem when the name is empty) |
//! | `<joint type="revolute">` with `<limit lower upper>` | [`JointKind::Revolute`] with [`JointLimit::Range`] |
//! | `<joint type="continuous">` | [`JointKind::Revolute`] with [`JointLimit::None`] |
//! | `<joint type="prismatic">` with `<limit lower upper>` | [`JointKind::Prismatic`] with [`JointLimit::Range`] |
//! | `<joint type="fixed">` | [`JointKind::Fixed`] |
//! | `<joint type="spherical">` (not in the URDF specification, but accepted by `urdf-rs`) | [`JointKind::Spherical`], unlimited |
//! | `<joint type="floating">` | [`JointKind::Free`](crate::model::JointKind::Free) (translation and rotation, unlimited) |
//! | `<joint type="planar">` | refused with [`UrdfError::Structure`] |
//! | `<mimic joint multiplier offset>` | see [`MimicPolicy`] |
//! | `<link name>` | a frame of that name, attached with identity offset to the joint whose child the link is; the root link's frame is fixed in the world |
//!
//! Every joint keeps its URDF name. It is placed in its parent link's frame at its
//! `<origin xyz rpy>`, with the rotation `R = Rz(yaw) * Ry(pitch) * Rx(roll)` (roll, pitch, yaw
//! about the fixed x, y, z axes, as URDF defines it); URDF 1.1 `quat_xyzw` origins are accepted
//! too. The motion axis (`<axis xyz>`, default `1 0 0`) is normalised. Lengths stay in metres,
//! angles in radians. Joints are added depth-first from the root link, children in file order.
//!
//! The root link is fixed in the world unless the file has a `floating` joint below it (a `world`
//! link above the robot's base) or [`UrdfOptions::floating_base`] adds a free joint above the root
//! ([`Model::with_floating_base`]), as a humanoid or legged robot needs. On a fixed model a chain whose
//! base is not an ancestor of its effector (a foot to a hand of a humanoid) has no free joint to
//! keep the base in place, and [`Chain::new`](crate::model::Chain::new) refuses it with
//! [`ChainError::NoAnchor`](crate::model::ChainError::NoAnchor).
//!
//! Links and joints share one name space in a [`Model`] (frames and joints are looked up by
//! name), but URDF allows a link and a joint to have the same name. Such a file is refused
//! unless [`UrdfOptions::link_name_clash`] says to rename the links ([`LinkNameClash`]).
//!
//! A moving joint's `<limit velocity>` (when positive) is kept as
//! [`Joint::velocity_limit`](crate::model::Joint::velocity_limit), the bound that
//! [`Limits::velocity`](crate::limit::Limits) uses by default.
//!
//! A revolute or prismatic joint without a `<limit>` element (which the URDF specification does
//! not allow) is loaded unlimited, and the report says so. `urdf-rs` reads a missing `<limit>`
//! as a limit of all zeros, so a `<limit lower="0" upper="0" effort="0" velocity="0"/>` is
//! treated the same way.
//!
//! # What is ignored
//!
//! Inertial properties, visual and collision geometry (mesh files are never opened), materials,
//! joint dynamics (damping, friction), effort limits, safety controllers,
//! calibration, and every element other than `<link>`, `<joint>` and `<material>`, such as
//! `<transmission>` and `<gazebo>`. [`UrdfLoad::ignored`] lists which of these the file had.
//!
//! # Errors
//!
//! Nothing in a file makes the loader panic. [`UrdfError`] tells which file and, where it can,
//! the line and the joint or link:
//!
//! - [`UrdfError::Io`]: a file that cannot be read;
//! - [`UrdfError::File`]: a path that is not a regular file, or a file larger than
//!   [`UrdfOptions::max_file_size`];
//! - [`UrdfError::Parse`]: text that is not UTF-8 (UTF-16 is named as such), not well-formed XML
//!   (a syntax error, an end tag that does not match, a second root element such as two
//!   `<robot>`s, text outside the root, a document that ends inside an element), elements nested
//!   more than [`MAX_NESTING`] deep, a root element other than `<robot>` (an `<sdf>`, `<model>`
//!   or `<world>` root is named an SDF file, `<mujoco>` an MJCF file), or not URDF (a required
//!   element or attribute is missing, a number does not parse); the XML is scanned before
//!   `urdf-rs` reads it, so these errors give the line;
//! - [`UrdfError::Structure`]: a description that is not a tree of known joint types with finite
//!   numbers (several root links, a cycle, a joint naming a link that does not exist, a link with
//!   two parent joints, a name used twice, a planar joint, NaN or infinity in an
//!   origin, axis, limit or mimic, a zero axis), or a chain of joints more than
//!   [`MAX_DEPTH`](crate::model::MAX_DEPTH) deep from the root link;
//! - [`UrdfError::Model`]: anything the [`ModelBuilder`] refuses, for example a limit with
//!   `lower > upper`, or origins (and prismatic travel) that add up along a chain to more than
//!   [`MAX_REACH`](crate::model::MAX_REACH) (1e12) from the root link, such as an origin of
//!   `1e308` whose forward kinematics would overflow.

use crate::model::{Model, ModelError};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

mod convert;
mod scan;
use convert::convert;
pub(crate) use convert::placement;
pub use scan::MAX_NESTING;
use scan::scan;

/// What to do with `<mimic>` joints, whose motion follows another joint's
/// (`q = multiplier * q_master + offset`). sinew has no coupled joints.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq)]
pub enum MimicPolicy {
    /// Make each mimic joint a fixed joint, frozen where it is when its master is at zero:
    /// at `multiplier * 0 + offset` (when the master is a mimic joint too, at `multiplier`
    /// times the master's frozen value, plus `offset`). Listed in [`UrdfLoad::frozen_mimic`].
    #[default]
    Freeze,
    /// Refuse the file with an error naming the first mimic joint.
    Refuse,
}

/// What to do when a link has the same name as a joint.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq)]
pub enum LinkNameClash {
    /// Refuse the file with an error naming the clashing links.
    Refuse,
    /// Keep the joint's name and give the link's frame the name `<link>_link` (with more
    /// `_link` suffixes until the name is free). Listed in [`UrdfLoad::renamed_links`].
    /// The default, so that files like ANYmal C's load as they are.
    #[default]
    RenameLink,
}

/// Options for [`load_urdf`] and [`parse_urdf`]. `UrdfOptions::default()` freezes mimic joints
/// and renames links whose names clash with joint names (reported in the load).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UrdfOptions {
    /// Mimic joints: frozen (the default) or refused.
    pub mimic: MimicPolicy,
    /// Links named like a joint: refused (the default) or renamed.
    pub link_name_clash: LinkNameClash,
    /// Largest file [`load_urdf`] reads [bytes]; larger files are refused with
    /// [`UrdfError::File`]. Default [`DEFAULT_MAX_FILE_SIZE`](crate::io::DEFAULT_MAX_FILE_SIZE)
    /// (256 MB).
    pub max_file_size: u64,
    /// Add a free joint above the root link ([`Model::with_floating_base`]: `root_joint`, first in
    /// q) when the file has no `floating` joint; a file that has one is loaded as it is. Default
    /// false: the root link is fixed in the world.
    pub floating_base: bool,
}

impl Default for UrdfOptions {
    fn default() -> Self {
        UrdfOptions {
            mimic: MimicPolicy::default(),
            link_name_clash: LinkNameClash::default(),
            max_file_size: crate::io::DEFAULT_MAX_FILE_SIZE,
            floating_base: false,
        }
    }
}

/// A loaded URDF: the model and what was changed or left out on the way.
#[derive(Clone, Debug)]
pub struct UrdfLoad {
    /// The kinematic model.
    pub model: Model,
    /// Names of the mimic joints that were made fixed ([`MimicPolicy::Freeze`]), in file order.
    pub frozen_mimic: Vec<String>,
    /// `(URDF link name, frame name)` for each link renamed because a joint has its name
    /// ([`LinkNameClash::RenameLink`]), in file order.
    pub renamed_links: Vec<(String, String)>,
    /// Human-readable notes on what the file had that the model does not keep, for example
    /// `"inertial properties of 13 links"`.
    pub ignored: Vec<String>,
}

/// Errors in loading a URDF. Each message names the file (or `URDF` for a string) and, where
/// there is one, the joint or link.
#[derive(Debug, thiserror::Error)]
pub enum UrdfError {
    /// The file could not be read.
    #[error("cannot read URDF file '{}': {source}", .path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// The path is not a regular file, or the file is larger than
    /// [`UrdfOptions::max_file_size`].
    #[error("cannot read URDF file: {0}")]
    File(#[source] crate::io::FileError),
    /// The text is not valid UTF-8, not XML, or not URDF (a required element or attribute is
    /// missing, a number does not parse).
    #[error("{}: not a valid URDF document: {message}", origin(.path))]
    Parse {
        /// The file, `None` for [`parse_urdf`].
        path: Option<PathBuf>,
        /// What is wrong.
        message: String,
    },
    /// The description does not make a kinematic tree sinew can load (see the
    /// [module docs](self)).
    #[error("{}: {message}", origin(.path))]
    Structure {
        /// The file, `None` for [`parse_urdf`].
        path: Option<PathBuf>,
        /// What is wrong, naming the joint or link.
        message: String,
    },
    /// The model builder refused the result.
    #[error("{}: {line}{source}", origin(.path))]
    Model {
        /// The file, `None` for [`parse_urdf`].
        path: Option<PathBuf>,
        /// `"line N: "`, the line of the joint or link the error names, or empty.
        line: String,
        /// The builder's error.
        #[source]
        source: ModelError,
    },
}

fn origin(path: &Option<PathBuf>) -> String {
    match path {
        Some(p) => format!("URDF file '{}'", p.display()),
        None => "URDF".to_string(),
    }
}

/// Loads the URDF file at `path` (a regular file, links followed, of at most
/// [`UrdfOptions::max_file_size`] bytes). See the [module docs](self) for what is supported.
///
/// ```no_run
/// use sinew::io::urdf::{UrdfOptions, load_urdf};
/// use sinew::model::Chain;
/// let load = load_urdf("data/urdf/franka_panda.urdf".as_ref(), &UrdfOptions::default())?;
/// assert_eq!(load.model.nv(), 8);
/// let arm = Chain::by_name(&load.model, "panda_link0", "panda_hand_tcp")?;
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn load_urdf(path: &Path, opts: &UrdfOptions) -> Result<UrdfLoad, UrdfError> {
    let bytes = crate::io::read_file(path, opts.max_file_size).map_err(|e| match e {
        crate::io::FileError::Io { path, message } => UrdfError::Io {
            path,
            source: std::io::Error::other(message),
        },
        e => UrdfError::File(e),
    })?;
    if bytes.starts_with(&[0xff, 0xfe]) || bytes.starts_with(&[0xfe, 0xff]) {
        return Err(UrdfError::Parse {
            path: Some(path.to_path_buf()),
            message: "line 1: the file is UTF-16 text (it starts with a UTF-16 byte order mark); \
                      save it as UTF-8"
                .to_string(),
        });
    }
    let text = String::from_utf8(bytes).map_err(|e| UrdfError::Parse {
        path: Some(path.to_path_buf()),
        message: format!(
            "the file is not valid UTF-8 (at byte {})",
            e.utf8_error().valid_up_to()
        ),
    })?;
    let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned());
    load(&text, opts, stem.as_deref()).map_err(|e| e.at(Some(path)))
}

/// Loads a URDF document from a string. See the [module docs](self) for what is supported.
///
/// ```
/// use sinew::io::urdf::{UrdfOptions, parse_urdf};
/// let xml = r#"<robot name="pendulum">
///   <link name="base"/>
///   <link name="bob"/>
///   <joint name="swing" type="continuous">
///     <parent link="base"/> <child link="bob"/>
///     <origin xyz="0 0 1" rpy="0 0 0"/> <axis xyz="0 1 0"/>
///   </joint>
/// </robot>"#;
/// let load = parse_urdf(xml, &UrdfOptions::default()).unwrap();
/// assert_eq!(load.model.name(), "pendulum");
/// assert_eq!(load.model.nv(), 1);
/// assert!(load.model.frame("bob").is_ok());
/// ```
pub fn parse_urdf(xml: &str, opts: &UrdfOptions) -> Result<UrdfLoad, UrdfError> {
    load(xml, opts, None).map_err(|e| e.at(None))
}

/// An error before the file name is attached.
pub(super) enum Fail {
    Parse(String),
    Structure(String),
    /// With `"line N: "` or nothing.
    Model(String, ModelError),
}

impl Fail {
    fn at(self, path: Option<&Path>) -> UrdfError {
        let path = path.map(Path::to_path_buf);
        match self {
            Fail::Parse(message) => UrdfError::Parse { path, message },
            Fail::Structure(message) => UrdfError::Structure { path, message },
            Fail::Model(line, source) => UrdfError::Model { path, line, source },
        }
    }
}

pub(super) fn structure<T>(message: impl Into<String>) -> Result<T, Fail> {
    Err(Fail::Structure(message.into()))
}

/// The `urdf-rs` tree of a document, after the checks that keep `urdf-rs` from recursing
/// without bound or reading UTF-16 as text.
fn read_robot(xml: &str) -> Result<(urdf_rs::Robot, scan::Lines), Fail> {
    let xml = xml.strip_prefix('\u{feff}').unwrap_or(xml);
    if xml.trim().is_empty() {
        return Err(Fail::Parse("the document is empty".to_string()));
    }
    if let Some(at) = xml.find('\0') {
        let line = 1 + xml[..at].bytes().filter(|&b| b == b'\n').count();
        return Err(Fail::Parse(format!(
            "line {line}: a NUL character: the text looks like UTF-16 (save it as UTF-8)"
        )));
    }
    let lines = scan(xml)?;
    let robot = urdf_rs::read_from_string(xml).map_err(|e| Fail::Parse(e.to_string()))?;
    Ok((robot, lines))
}

/// The `urdf-rs` tree of a document (for readers of what the model leaves out, such as the
/// collision shapes), with the same checks as [`parse_urdf`]; the error as its message.
pub(crate) fn robot_tree(xml: &str) -> Result<urdf_rs::Robot, String> {
    read_robot(xml)
        .map(|(r, _)| r)
        .map_err(|e| e.at(None).to_string())
}

fn load(xml: &str, opts: &UrdfOptions, stem: Option<&str>) -> Result<UrdfLoad, Fail> {
    let (robot, lines) = read_robot(xml)?;
    let mut load = convert(&robot, opts, stem, &lines)?;
    if opts.floating_base && !load.model.has_floating_base() {
        load.model = load
            .model
            .with_floating_base()
            .map_err(|e| Fail::Model(String::new(), e))?;
    }
    Ok(load)
}

/// Quotes and joins names: `'a', 'b', 'c'`.
pub(super) fn quoted<'a>(names: impl IntoIterator<Item = &'a str>) -> String {
    let mut out = String::new();
    for (i, n) in names.into_iter().enumerate() {
        if i > 0 {
            out.push_str(", ");
        }
        let _ = write!(out, "'{n}'");
    }
    out
}
