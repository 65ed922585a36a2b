//! BVH documents as kinematic models and clips, and back.
//!
//! Each BVH joint becomes model joints as follows (`P` its position channels, `R` its rotation
//! channels, in file order):
//!
//! | channels | model joint |
//! |---|---|
//! | none | fixed |
//! | `P` = 3 distinct axes and `R` = 3 usable Euler axes | free (floating) joint |
//! | `R` = 3 usable Euler axes | spherical (ball) joint |
//! | anything else (1 or 2 rotations, 1 or 2 positions, repeated axes) | one prismatic joint per position channel, then one revolute joint per rotation channel, at one place |
//!
//! With [`BvhOptions::euler_as_revolute`], every joint takes the last form: the lecture's view of
//! a 3-channel joint as three single-DOF revolute joints at one place, with axes
//! `a1 = R0 e_x, a2 = R0 R_x e_y, a3 = R0 R_x R_y e_z` (for XYZ order). Both views give identical
//! forward kinematics. The extra joints of an expanded joint are named `<joint>.<Channel>` and
//! the last one keeps the joint's own name.
//!
//! The joint is placed at its `OFFSET`; position channels add to the offset (in the parent's
//! frame). A joint's rotation is `R_c1(t1) R_c2(t2) R_c3(t3)` in channel order. End Sites are
//! frames named `<parent>_end` (a second End Site of the same joint `<parent>_end2`, ...).
//! Lengths stay in the file's units unless [`BvhOptions::scale`] is set (0.01 turns centimetres
//! into metres); rotation channels are degrees in the file and radians in the model.
//!
//! Not supported, refused with an error: files with several `ROOT`s (refused by the parser), a
//! joint whose name is taken by the model name of another joint or End Site (such as a joint
//! `Hand_end` beside an End Site of `Hand`; [`from_text`] and [`load_bvh`] give its line), and
//! files whose offsets and position channels (times [`BvhOptions::scale`]) place a joint further
//! than [`MAX_REACH`](crate::model::MAX_REACH) from the root.

use super::{BvhDocument, BvhError, Channel, euler_to_rotation, rotation_to_euler};
use crate::kinematics::KinematicsError;
use crate::math::{Iso3, Real, Vec3};
use crate::model::config::ConfigError;
use crate::model::config::{quat_at, set_quat};
use crate::model::{JointId, JointKind, Model, ModelBuilder, ModelError};
use std::path::{Path, PathBuf};

/// Options for reading a BVH file into a model.
#[derive(Clone, Debug, PartialEq)]
pub struct BvhOptions {
    /// Multiplies every length (offsets and position channels): 1 keeps the file's units
    /// (default), 0.01 turns centimetres into metres.
    pub scale: Real,
    /// Model every rotation channel as its own revolute joint (the lecture's Euler view)
    /// instead of ball and free joints. Default false.
    pub euler_as_revolute: bool,
    /// Largest file [`load_bvh`] reads [bytes]; larger files are refused with
    /// [`BvhLoadError::File`]. Default [`DEFAULT_MAX_FILE_SIZE`](crate::io::DEFAULT_MAX_FILE_SIZE)
    /// (256 MB).
    pub max_file_size: u64,
}

impl Default for BvhOptions {
    fn default() -> Self {
        BvhOptions {
            scale: 1.0,
            euler_as_revolute: false,
            max_file_size: crate::io::DEFAULT_MAX_FILE_SIZE,
        }
    }
}

/// An error reading or converting a BVH file: names the file (when known) and the line.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BvhLoadError {
    /// The file could not be read.
    #[error("{path}: {message}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The system's message.
        message: String,
    },
    /// The text is not valid BVH.
    #[error("{}line {}: {}", file_prefix(.path), .error.line, .error.message)]
    Parse {
        /// The file, when read from one.
        path: Option<PathBuf>,
        /// Where and what.
        error: BvhError,
    },
    /// The hierarchy does not make a valid model (e.g. a name clash).
    #[error("{}{error}", file_prefix(.path))]
    Model {
        /// The file, when read from one.
        path: Option<PathBuf>,
        /// What is wrong.
        error: ModelError,
    },
    /// Options out of range.
    #[error("bad BVH option: {0}")]
    Option(String),
    /// The path is not a regular file, or the file is larger than [`BvhOptions::max_file_size`].
    #[error("{0}")]
    File(#[source] crate::io::FileError),
}

impl From<crate::io::FileError> for BvhLoadError {
    fn from(e: crate::io::FileError) -> Self {
        match e {
            crate::io::FileError::Io { path, message } => BvhLoadError::Io { path, message },
            e => BvhLoadError::File(e),
        }
    }
}

fn file_prefix(p: &Option<PathBuf>) -> String {
    match p {
        Some(p) => format!("{}: ", p.display()),
        None => String::new(),
    }
}

#[derive(Clone, Debug, PartialEq)]
enum Mapping {
    Fixed,
    /// A free joint with its rotation axes (channel order).
    Free {
        joint: JointId,
        rot: [usize; 3],
    },
    /// A ball joint with three rotation channels.
    Ball {
        joint: JointId,
        rot: [usize; 3],
    },
    /// One single-DOF model joint per channel, in channel order.
    Expanded {
        joints: Vec<JointId>,
    },
}

/// How one BVH joint's channels map onto model coordinates.
#[derive(Clone, Debug, PartialEq)]
struct JointLayout {
    mapping: Mapping,
    /// Index of the joint's first channel in a frame row.
    channel_offset: usize,
}

/// A BVH file read as a model, with its clip and the layout needed to write it back.
#[derive(Clone, Debug)]
pub struct Bvh {
    /// The kinematic model.
    pub model: Model,
    /// The motion, one configuration per frame.
    pub clip: Clip,
    /// The hierarchy as read (names, offsets, channel layout, end sites), used for writing.
    pub header: BvhDocument,
    /// The scale applied to lengths.
    pub scale: Real,
    layout: Vec<JointLayout>,
}

/// A motion clip: configurations sampled at a fixed frame time.
#[derive(Clone, Debug, PartialEq)]
pub struct Clip {
    /// Seconds per frame.
    pub frame_time: Real,
    /// One configuration (length nq) per frame.
    pub frames: Vec<Vec<Real>>,
}

impl Clip {
    /// Number of frames.
    pub fn len(&self) -> usize {
        self.frames.len()
    }
    /// True when there are no frames.
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }
}

/// Reads a BVH file into a model and clip. Only a regular file (links followed) of at most
/// [`BvhOptions::max_file_size`] bytes is read.
pub fn load_bvh(path: &Path, opts: &BvhOptions) -> Result<Bvh, BvhLoadError> {
    let text = crate::io::read_text(path, opts.max_file_size)?;
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "bvh".into());
    from_text(&text, &name, opts).map_err(|e| match e {
        BvhLoadError::Parse { error, .. } => BvhLoadError::Parse {
            path: Some(path.to_path_buf()),
            error,
        },
        BvhLoadError::Model { error, .. } => BvhLoadError::Model {
            path: Some(path.to_path_buf()),
            error,
        },
        e => e,
    })
}

/// Reads BVH text into a model (named `name`) and clip.
pub fn from_text(text: &str, name: &str, opts: &BvhOptions) -> Result<Bvh, BvhLoadError> {
    let (doc, lines) =
        super::parse_located(text).map_err(|error| BvhLoadError::Parse { path: None, error })?;
    let names: Vec<String> = doc.joints.iter().map(|j| j.name.clone()).collect();
    from_document(doc, name, opts).map_err(|e| match e {
        // A joint whose name the model name of another joint or End Site takes: say where.
        BvhLoadError::Model {
            error: ModelError::DuplicateName(n),
            ..
        } if names.contains(&n) => {
            let j = names.iter().position(|x| *x == n).expect("contains");
            BvhLoadError::Parse {
                path: None,
                error: BvhError {
                    line: lines[j],
                    message: format!(
                        "expected joint names the model can keep, found joint {n:?}, a name the \
                         model also gives an End Site ('J_end', 'J_end2', ... for joint J) or \
                         one of the single-axis joints a joint is split into ('J.Xposition', \
                         'J.Yrotation', ...)"
                    ),
                },
            }
        }
        e => e,
    })
}

fn axes3(chs: &[Channel]) -> Option<[usize; 3]> {
    if chs.len() != 3 {
        return None;
    }
    let a = [chs[0].axis(), chs[1].axis(), chs[2].axis()];
    Some(a)
}

fn usable_euler(a: [usize; 3]) -> bool {
    a[0] != a[1] && a[1] != a[2]
}

fn axis_unit(a: usize) -> crate::math::UnitVec3 {
    match a {
        0 => Vec3::x_axis(),
        1 => Vec3::y_axis(),
        _ => Vec3::z_axis(),
    }
}

/// Converts a parsed document into a model and clip.
pub fn from_document(doc: BvhDocument, name: &str, opts: &BvhOptions) -> Result<Bvh, BvhLoadError> {
    if !(opts.scale.is_finite() && opts.scale > 0.0) {
        return Err(BvhLoadError::Option(format!(
            "scale must be a positive number, got {}",
            opts.scale
        )));
    }
    let model_err = |error| BvhLoadError::Model { path: None, error };
    // A document put together by hand may hold fewer (or more) values than its frames need.
    let nc = doc.num_channels();
    if doc.num_frames.checked_mul(nc) != Some(doc.motion.len()) {
        return Err(model_err(ModelError::BadValue {
            name: name.to_string(),
            what: format!(
                "the document has {} motion values, but {} frames of {nc} channels",
                doc.motion.len(),
                doc.num_frames
            ),
        }));
    }
    // The builder checks the rest pose; the frames' position channels are checked here.
    let mut reach = Vec::new();
    for i in 0..doc.num_frames {
        let limit = crate::model::MAX_REACH / opts.scale;
        let found = super::first_overreach(&doc.joints, Some(doc.frame_at(i)), limit, &mut reach);
        if let Some((j, _, r)) = found {
            return Err(model_err(ModelError::BadValue {
                name: doc.joints[j].name.clone(),
                what: format!(
                    "frame {} places it {:.3e} model units from the root, more than the {:e} \
                     supported",
                    i + 1,
                    r * opts.scale,
                    crate::model::MAX_REACH
                ),
            }));
        }
    }
    let mut b = ModelBuilder::new(name);
    let mut kinds = Vec::with_capacity(doc.joints.len());
    // Model joint names for each BVH joint (last = the joint's own name).
    for j in doc.joints.iter() {
        let parent = j.parent.map(|p| doc.joints[p].name.as_str());
        let offset = Iso3::translation(
            j.offset[0] * opts.scale,
            j.offset[1] * opts.scale,
            j.offset[2] * opts.scale,
        );
        let pos: Vec<Channel> = j
            .channels
            .iter()
            .copied()
            .filter(|c| !c.is_rotation())
            .collect();
        let rot: Vec<Channel> = j
            .channels
            .iter()
            .copied()
            .filter(|c| c.is_rotation())
            .collect();
        let pos_axes = axes3(&pos).filter(|a| a[0] != a[1] && a[1] != a[2] && a[0] != a[2]);
        let rot_axes = axes3(&rot).filter(|a| usable_euler(*a));
        let kind = if j.channels.is_empty() {
            b.joint(&j.name, parent, JointKind::Fixed, offset);
            0
        } else if !opts.euler_as_revolute && pos_axes.is_some() && rot_axes.is_some() {
            b.joint(&j.name, parent, JointKind::Free, offset);
            1
        } else if !opts.euler_as_revolute && pos.is_empty() && rot_axes.is_some() {
            b.joint(&j.name, parent, JointKind::Spherical, offset);
            2
        } else {
            // Expanded: one joint per channel, in file order of positions then rotations.
            let order: Vec<Channel> = pos.iter().chain(rot.iter()).copied().collect();
            let mut prev: Option<String> = parent.map(str::to_string);
            for (k, c) in order.iter().enumerate() {
                let last = k + 1 == order.len();
                let jname = if last {
                    j.name.clone()
                } else {
                    format!("{}.{}", j.name, c.name())
                };
                let place = if k == 0 { offset } else { Iso3::identity() };
                let kind = if c.is_rotation() {
                    JointKind::Revolute {
                        axis: axis_unit(c.axis()),
                    }
                } else {
                    JointKind::Prismatic {
                        axis: axis_unit(c.axis()),
                    }
                };
                b.joint(&jname, prev.as_deref(), kind, place);
                prev = Some(jname);
            }
            3
        };
        kinds.push(kind);
        for (k, e) in j.end_sites.iter().enumerate() {
            let fname = if k == 0 {
                format!("{}_end", j.name)
            } else {
                format!("{}_end{}", j.name, k + 1)
            };
            b.frame(
                &fname,
                Some(&j.name),
                Iso3::translation(e[0] * opts.scale, e[1] * opts.scale, e[2] * opts.scale),
            );
        }
    }
    let model = b.finish().map_err(model_err)?;
    let mut layout = Vec::with_capacity(doc.joints.len());
    let mut offset = 0;
    for (j, kind) in doc.joints.iter().zip(&kinds) {
        let id = model.joint_id(&j.name).map_err(model_err)?;
        let rot: Vec<usize> = j
            .channels
            .iter()
            .filter(|c| c.is_rotation())
            .map(|c| c.axis())
            .collect();
        let mapping = match kind {
            0 => Mapping::Fixed,
            1 => Mapping::Free {
                joint: id,
                rot: [rot[0], rot[1], rot[2]],
            },
            2 => Mapping::Ball {
                joint: id,
                rot: [rot[0], rot[1], rot[2]],
            },
            _ => {
                let order: Vec<Channel> = j
                    .channels
                    .iter()
                    .filter(|c| !c.is_rotation())
                    .chain(j.channels.iter().filter(|c| c.is_rotation()))
                    .copied()
                    .collect();
                let mut joints = Vec::with_capacity(order.len());
                for (k, c) in order.iter().enumerate() {
                    let jname = if k + 1 == order.len() {
                        j.name.clone()
                    } else {
                        format!("{}.{}", j.name, c.name())
                    };
                    joints.push(model.joint_id(&jname).map_err(model_err)?);
                }
                Mapping::Expanded { joints }
            }
        };
        layout.push(JointLayout {
            mapping,
            channel_offset: offset,
        });
        offset += j.channels.len();
    }
    let mut bvh = Bvh {
        model,
        clip: Clip {
            frame_time: doc.frame_time,
            frames: Vec::new(),
        },
        header: BvhDocument {
            joints: doc.joints.clone(),
            frame_time: doc.frame_time,
            num_frames: 0,
            motion: Vec::new(),
        },
        scale: opts.scale,
        layout,
    };
    let mut frames = Vec::with_capacity(doc.num_frames);
    for i in 0..doc.num_frames {
        let mut q = bvh.model.neutral();
        bvh.row_to_q_at(doc.frame_at(i), &mut q);
        frames.push(q);
    }
    bvh.clip.frames = frames;
    Ok(bvh)
}

impl Bvh {
    /// Number of values in one BVH frame row.
    pub fn num_channels(&self) -> usize {
        self.header.num_channels()
    }

    /// Refuses a frame row of other than [`Bvh::num_channels`] values and a configuration of
    /// other than the model's length.
    fn check_row(&self, row: usize, q: usize) -> Result<(), KinematicsError> {
        let needed = self.num_channels();
        if row != needed {
            return Err(KinematicsError::Buffer {
                what: "BVH frame row",
                needed,
                found: row,
            });
        }
        if q != self.model.nq() {
            return Err(ConfigError::Length {
                expected: self.model.nq(),
                found: q,
            }
            .into());
        }
        Ok(())
    }

    /// The configuration of one BVH frame row (`num_channels` values, degrees and file units),
    /// into `q` (the model's length). Other lengths are refused (nothing is written).
    pub fn row_to_q(&self, row: &[Real], q: &mut [Real]) -> Result<(), KinematicsError> {
        self.check_row(row.len(), q.len())?;
        self.row_to_q_at(row, q);
        Ok(())
    }

    /// [`Bvh::row_to_q`] for a row and configuration of the right lengths.
    pub(crate) fn row_to_q_at(&self, row: &[Real], q: &mut [Real]) {
        let deg = std::f64::consts::PI / 180.0;
        for (j, l) in self.header.joints.iter().zip(&self.layout) {
            let vals = &row[l.channel_offset..l.channel_offset + j.channels.len()];
            let pos = || {
                let mut t = [0.0; 3];
                for (c, v) in j.channels.iter().zip(vals) {
                    if !c.is_rotation() {
                        t[c.axis()] += v * self.scale;
                    }
                }
                t
            };
            let rot = || -> [Real; 3] {
                let mut a = [0.0; 3];
                let mut k = 0;
                for (c, v) in j.channels.iter().zip(vals) {
                    if c.is_rotation() && k < 3 {
                        a[k] = v * deg;
                        k += 1;
                    }
                }
                a
            };
            match &l.mapping {
                Mapping::Fixed => {}
                Mapping::Free { joint, rot: ra } => {
                    let i = self.model.joint_at(*joint).q_index;
                    q[i..i + 3].copy_from_slice(&pos());
                    set_quat(q, i + 3, &euler_to_rotation(*ra, rot()));
                }
                Mapping::Ball { joint, rot: ra } => {
                    let i = self.model.joint_at(*joint).q_index;
                    set_quat(q, i, &euler_to_rotation(*ra, rot()));
                }
                Mapping::Expanded { joints } => {
                    // Joints are in order positions-then-rotations; values in file order.
                    let mut order: Vec<(usize, Real)> = Vec::with_capacity(vals.len());
                    for (c, v) in j.channels.iter().zip(vals) {
                        if !c.is_rotation() {
                            order.push((0, v * self.scale));
                        }
                    }
                    for (c, v) in j.channels.iter().zip(vals) {
                        if c.is_rotation() {
                            order.push((1, v * deg));
                        }
                    }
                    for (id, (_, v)) in joints.iter().zip(order) {
                        q[self.model.joint_at(*id).q_index] = v;
                    }
                }
            }
        }
    }

    /// The BVH frame row of configuration `q`. With `near` (the previous frame's row), Euler
    /// angles are chosen closest to it, so a clip stays continuous (no 360 degree jumps). A `q`
    /// of other than the model's length, or a `row` or `near` of other than
    /// [`Bvh::num_channels`] values, is refused (nothing is written).
    pub fn q_to_row(
        &self,
        q: &[Real],
        near: Option<&[Real]>,
        row: &mut [Real],
    ) -> Result<(), KinematicsError> {
        self.check_row(row.len(), q.len())?;
        if let Some(near) = near {
            self.check_row(near.len(), q.len())?;
        }
        self.q_to_row_at(q, near, row);
        Ok(())
    }

    /// [`Bvh::q_to_row`] for a configuration and rows of the right lengths.
    pub(crate) fn q_to_row_at(&self, q: &[Real], near: Option<&[Real]>, row: &mut [Real]) {
        let deg = 180.0 / std::f64::consts::PI;
        for (j, l) in self.header.joints.iter().zip(&self.layout) {
            let o = l.channel_offset;
            let n = j.channels.len();
            let near_rot = near.map(|r| {
                let mut a = [0.0; 3];
                let mut k = 0;
                for (c, v) in j.channels.iter().zip(&r[o..o + n]) {
                    if c.is_rotation() && k < 3 {
                        a[k] = v / deg;
                        k += 1;
                    }
                }
                a
            });
            let write_rot = |row: &mut [Real], angles: [Real; 3]| {
                let mut k = 0;
                for (c, slot) in j.channels.iter().zip(row[o..o + n].iter_mut()) {
                    if c.is_rotation() {
                        *slot = angles[k] * deg;
                        k += 1;
                    }
                }
            };
            match &l.mapping {
                Mapping::Fixed => {}
                Mapping::Free { joint, rot, .. } => {
                    let i = self.model.joint_at(*joint).q_index;
                    for (c, slot) in j.channels.iter().zip(row[o..o + n].iter_mut()) {
                        if !c.is_rotation() {
                            *slot = q[i + c.axis()] / self.scale;
                        }
                    }
                    write_rot(row, rotation_to_euler(*rot, &quat_at(q, i + 3), near_rot));
                }
                Mapping::Ball { joint, rot } => {
                    let i = self.model.joint_at(*joint).q_index;
                    write_rot(row, rotation_to_euler(*rot, &quat_at(q, i), near_rot));
                }
                Mapping::Expanded { joints } => {
                    let mut it = joints.iter();
                    for (c, slot) in j.channels.iter().zip(row[o..o + n].iter_mut()) {
                        if !c.is_rotation() {
                            *slot = q[self
                                .model
                                .joint_at(*it.next().expect("one joint per channel"))
                                .q_index]
                                / self.scale;
                        }
                    }
                    for (c, slot) in j.channels.iter().zip(row[o..o + n].iter_mut()) {
                        if c.is_rotation() {
                            *slot = q[self
                                .model
                                .joint_at(*it.next().expect("one joint per channel"))
                                .q_index]
                                * deg;
                        }
                    }
                }
            }
        }
    }

    /// A BVH document of the given configurations in this file's own layout (hierarchy, channel
    /// order, frame time as read), Euler angles continuous across frames. A configuration of
    /// the wrong length for the model is refused ([`KinematicsError::Config`]).
    pub fn to_document(&self, frames: &[Vec<Real>]) -> Result<BvhDocument, KinematicsError> {
        for q in frames {
            self.model.check_q(q)?;
        }
        Ok(self.to_document_at(frames))
    }

    /// [`Bvh::to_document`] for configurations of the model.
    pub(crate) fn to_document_at(&self, frames: &[Vec<Real>]) -> BvhDocument {
        let nc = self.num_channels();
        let mut motion = vec![0.0; nc * frames.len()];
        for (i, q) in frames.iter().enumerate() {
            let (before, rest) = motion.split_at_mut(i * nc);
            let near = if i > 0 {
                Some(&before[(i - 1) * nc..])
            } else {
                None
            };
            self.q_to_row_at(q, near, &mut rest[..nc]);
        }
        let mut header = self.header.clone();
        header.num_frames = frames.len();
        header.motion = motion;
        header.frame_time = self.clip.frame_time;
        header
    }

    /// Writes the given configurations as BVH text in this file's layout. A configuration of
    /// the wrong length is refused before anything is written (an
    /// [`InvalidInput`](std::io::ErrorKind::InvalidInput) error whose source is the
    /// [`KinematicsError`]).
    pub fn write(
        &self,
        frames: &[Vec<Real>],
        out: &mut impl std::io::Write,
    ) -> std::io::Result<()> {
        let doc = self
            .to_document(frames)
            .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidInput, e))?;
        super::write(&doc, out)
    }
}
