//! Loading robot models from SDF (the Simulation Description Format of Gazebo), the subset
//! robots use, closed loops included.
//!
//! [`load_sdf`] reads a file, [`parse_sdf`] a string; both give an [`SdfLoad`]: the kinematic
//! [`Model`], its loops ([`Closure`]s) and a report of what was renamed or left out.
//!
//! # What is read
//!
//! | SDF | sinew |
//! |---|---|
//! | `<model name>` (the only one, at the top or in a `<world>`) | the model, of that name |
//! | `<link name>` with `<pose>` | a frame of the link's name |
//! | `<joint type="revolute">` / `"continuous"` | [`JointKind::Revolute`](crate::model::JointKind::Revolute) about `<axis><xyz>`, limited by `<limit><lower><upper>` (revolute only; bounds of 1e16 and more mean none) |
//! | `<joint type="prismatic">` | [`JointKind::Prismatic`](crate::model::JointKind::Prismatic), limited the same way |
//! | `<joint type="ball">` | [`JointKind::Spherical`](crate::model::JointKind::Spherical) |
//! | `<joint type="fixed">` | [`JointKind::Fixed`](crate::model::JointKind::Fixed) |
//! | `<joint type="universal">` / `"revolute2"` | two revolute joints at the joint's frame: `NAME` about `<axis>`, then `NAME_axis2` about `<axis2>` |
//! | `<frame name attached_to>` | a frame of that name, moving with what it is attached to |
//! | `<pose relative_to>` (SDF 1.7+) or `<pose frame>` (1.5, 1.6) | poses relative to a link, a joint, a frame or `__model__`; six numbers `x y z roll pitch yaw`, or seven with `rotation_format="quat_xyzw"`; `degrees="true"` |
//!
//! Poses follow the specification: a link's pose is relative to the model frame, a joint's to
//! its child link, a frame's to what it is attached to, unless `relative_to` says otherwise; the
//! rotation is `Rz(yaw) Ry(pitch) Rx(roll)`. A joint's axis is expressed in the joint's frame,
//! or in the model frame with `<use_parent_model_frame>true` (SDF 1.5, 1.6), or in the frame
//! `expressed_in` names (1.7+). Each sinew joint's frame is the SDF joint's frame.
//!
//! **The tree and the loops.** Joints are taken in file order; a joint whose child link already
//! has a parent joint closes a loop and becomes a [`Closure`]: a ball joint holds a point
//! ([`ClosureKind::Point`](crate::task::ClosureKind::Point)), a revolute joint its axis line ([`ClosureKind::Axis`](crate::task::ClosureKind::Axis)), a fixed
//! joint a pose ([`ClosureKind::Weld`](crate::task::ClosureKind::Weld)), each where the file's pose has it. The closing joint's
//! frame is a frame of its name on its child link (and, for a revolute joint, `NAME_axis` one
//! model unit along its axis). Links without a parent joint (the model's root link, Cassie's
//! `pelvis`) are fixed in the world where the file places them; a joint whose parent is `world`
//! is placed in the world.
//!
//! **Names.** Links keep their names; a joint (or a frame) named like a link becomes
//! `NAME_joint` (`NAME_frame`); [`SdfLoad::renamed`] lists them.
//!
//! # What is ignored
//!
//! Inertia, visual and collision geometry, sensors, plugins, joint dynamics, effort and
//! velocity limits, and the simulation settings; [`SdfLoad::ignored`] lists what the file had.
//!
//! # Errors
//!
//! Nothing in a file makes the loader panic or read without bound. [`SdfError`] names the file
//! and the line: [`SdfError::File`] (cannot be read, not a regular file, too large),
//! [`SdfError::Parse`] (not UTF-8, not well-formed XML, a DTD, too many nodes or too deep,
//! not SDF, a number that does not parse, NaN or infinity), [`SdfError::Structure`] (a joint
//! naming a link that does not exist, an unknown joint type, a cycle of joints with no root
//! link, a pose `relative_to` itself round a cycle, two links of one name, nested models or
//! includes, a loop closed by a prismatic or universal joint) and [`SdfError::Model`] (what the
//! model builder refuses).

mod build;

use crate::io::xml::{self, Fail};
use crate::model::Model;
use crate::task::Closure;
use build::load;
use std::path::{Path, PathBuf};

/// Options for [`load_sdf`] and [`parse_sdf`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SdfOptions {
    /// Largest file read [bytes]. Default
    /// [`DEFAULT_MAX_FILE_SIZE`](crate::io::DEFAULT_MAX_FILE_SIZE) (256 MB).
    pub max_file_size: u64,
}

impl Default for SdfOptions {
    fn default() -> Self {
        SdfOptions {
            max_file_size: crate::io::DEFAULT_MAX_FILE_SIZE,
        }
    }
}

/// A loaded SDF model.
#[derive(Clone, Debug)]
pub struct SdfLoad {
    /// The kinematic model (its spanning tree).
    pub model: Model,
    /// The loops: one per joint whose child already had a parent, in file order.
    pub closures: Vec<Closure>,
    /// `(what, frame)` for each joint or frame renamed because a link has its name.
    pub renamed: Vec<(String, String)>,
    /// Notes on what the file had that the model does not keep.
    pub ignored: Vec<String>,
}

/// Errors in loading an SDF model (the type shared with MJCF, [`XmlFormat::Sdf`] in each).
/// Each names the file (or `SDF` for a string) and the line.
pub type SdfError = crate::io::xml::XmlModelError;

pub use crate::io::xml::XmlFormat;

/// The error, with the file (none for a string).
fn at(f: Fail, path: Option<&Path>) -> SdfError {
    let names: Vec<PathBuf> = path.map(Path::to_path_buf).into_iter().collect();
    f.attach(XmlFormat::Sdf, &names)
}

/// Loads the SDF file at `path`. See the [module docs](self).
///
/// ```no_run
/// use sinew::io::sdf::{SdfOptions, load_sdf};
/// let load = load_sdf("data/sdf/cassie_v2.sdf".as_ref(), &SdfOptions::default())?;
/// assert_eq!(load.closures.len(), 4);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn load_sdf(path: &Path, opts: &SdfOptions) -> Result<SdfLoad, SdfError> {
    let bytes = crate::io::read_file(path, opts.max_file_size)
        .map_err(|e| at(Fail::File(e), Some(path)))?;
    let text = xml::decode_text(bytes, 0).map_err(|f| at(f, Some(path)))?;
    let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned());
    load(&text, stem).map_err(|f| at(f, Some(path)))
}

/// Loads an SDF document from a string. See the [module docs](self).
///
/// ```
/// use sinew::io::sdf::{SdfOptions, parse_sdf};
/// let sdf = r#"<sdf version="1.7"><model name="arm">
///   <link name="base"/> <link name="tip"><pose>1 0 0 0 0 0</pose></link>
///   <joint name="swing" type="revolute"><parent>base</parent><child>tip</child>
///     <axis><xyz>0 0 1</xyz></axis></joint>
/// </model></sdf>"#;
/// let load = parse_sdf(sdf, &SdfOptions::default()).unwrap();
/// assert_eq!(load.model.nv(), 1);
/// assert!(load.model.frame("tip").is_ok());
/// ```
pub fn parse_sdf(text: &str, _opts: &SdfOptions) -> Result<SdfLoad, SdfError> {
    load(text, None).map_err(|f| at(f, None))
}
