//! Writing a retargeted clip: CSV, NumPy `.npz`, BVH.
//!
//! - **CSV**: a header row `root_x,root_y,root_z,root_qx,root_qy,root_qz,root_qw,<joint names>`
//!   (the robot's one-DOF joints in model order, a URDF's depth-first order), then one row per
//!   frame: world Z up, metres, radians, the root quaternion x y z w. Without the header, the
//!   layout of the Unitree LAFAN1 retargeted data set.
//! - **NPZ**: `fps` (scalar), `root_pos` (N x 3), `root_rot` (N x 4, x y z w), `dof_pos`
//!   (N x ndof), `joint_names` (ndof), `body_names` (bodies), `body_pos` (N x bodies x 3), all
//!   float64 or unicode strings.
//! - **BVH**: a character target's configurations in its own hierarchy and channel layout.

use super::{Target, TargetKind};
use crate::kinematics::{Workspace, fk_trusted};
use crate::math::Real;
use crate::model::config::ConfigError;
use std::io::{self, Write};

/// The root position and rotation (x y z w) of configuration `q`.
fn root(target: &Target, q: &[Real]) -> ([Real; 3], [Real; 4]) {
    match target.root_joint() {
        Some(r) => {
            let i = target.model.joints()[r].q_index;
            // Stored x y z w, as written.
            (
                [q[i], q[i + 1], q[i + 2]],
                [q[i + 3], q[i + 4], q[i + 5], q[i + 6]],
            )
        }
        None => ([0.0; 3], [0.0, 0.0, 0.0, 1.0]),
    }
}

/// The names of the joints written as degrees of freedom.
pub fn joint_names(target: &Target) -> Vec<String> {
    target
        .dof_joints()
        .iter()
        .map(|&j| target.model.joints()[j].name.clone())
        .collect()
}

/// Checks that every frame is a configuration of the target's model.
fn check_frames(target: &Target, frames: &[Vec<Real>]) -> Result<(), ConfigError> {
    frames.iter().try_for_each(|q| target.model.check_q(q))
}

/// [`check_frames`] as the writers' error: invalid input, nothing written.
fn check_written(target: &Target, frames: &[Vec<Real>]) -> io::Result<()> {
    check_frames(target, frames).map_err(|e| io::Error::new(io::ErrorKind::InvalidInput, e))
}

/// Writes the CSV layout (see the [module docs](self)); a frame of the wrong length is an
/// [`io::ErrorKind::InvalidInput`] error, with nothing written.
pub fn write_csv(
    target: &Target,
    frames: &[Vec<Real>],
    header: bool,
    out: &mut dyn Write,
) -> io::Result<()> {
    check_written(target, frames)?;
    let dofs = target.dof_joints();
    if header {
        write!(out, "root_x,root_y,root_z,root_qx,root_qy,root_qz,root_qw")?;
        for n in joint_names(target) {
            write!(out, ",{n}")?;
        }
        writeln!(out)?;
    }
    for q in frames {
        let (p, r) = root(target, q);
        let mut first = true;
        for v in p.iter().chain(&r) {
            if !first {
                write!(out, ",")?;
            }
            first = false;
            write!(out, "{v}")?;
        }
        for &j in &dofs {
            write!(out, ",{}", q[target.model.joints()[j].q_index])?;
        }
        writeln!(out)?;
    }
    Ok(())
}

/// Writes the BVH of a character target at `fps`; an error for a robot.
pub fn write_bvh(
    target: &Target,
    frames: &[Vec<Real>],
    fps: Real,
    out: &mut dyn Write,
) -> io::Result<()> {
    let TargetKind::Character(bvh) = &target.kind else {
        return Err(io::Error::other(
            "a robot target is written as CSV or NPZ, not BVH",
        ));
    };
    let mut doc = bvh
        .to_document(frames)
        .map_err(|e| io::Error::new(io::ErrorKind::InvalidInput, e))?;
    doc.frame_time = 1.0 / fps;
    crate::io::bvh::write(&doc, &mut WriteRef(out))
}

/// `&mut dyn Write` as a sized writer.
struct WriteRef<'a>(&'a mut dyn Write);
impl Write for WriteRef<'_> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.0.write(buf)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.0.flush()
    }
}

/// The body positions of every frame: `(names, positions[frame][body])`; a frame of the wrong
/// length is refused.
pub fn body_positions(target: &Target, frames: &[Vec<Real>]) -> Result<BodyPositions, ConfigError> {
    check_frames(target, frames)?;
    Ok(body_positions_at(target, frames))
}

/// Body names and their positions per frame.
pub type BodyPositions = (Vec<String>, Vec<Vec<[Real; 3]>>);

/// [`body_positions`] of checked frames.
fn body_positions_at(target: &Target, frames: &[Vec<Real>]) -> BodyPositions {
    let m = &target.model;
    let bodies = target.bodies();
    let names = bodies.iter().map(|&f| m.frame_at(f).name.clone()).collect();
    let mut ws = Workspace::new(m);
    let pos = frames
        .iter()
        .map(|q| {
            fk_trusted(m, q, &mut ws);
            bodies
                .iter()
                .map(|&f| {
                    let p = ws.frame_position_at(m, f);
                    [p.x, p.y, p.z]
                })
                .collect()
        })
        .collect();
    (names, pos)
}

#[cfg(feature = "npz")]
fn npy_f64(shape: &[u64], data: impl IntoIterator<Item = Real>) -> io::Result<Vec<u8>> {
    use npyz::WriterBuilder;
    let mut buf = Vec::new();
    let mut w = npyz::WriteOptions::new()
        .default_dtype()
        .shape(shape)
        .writer(&mut buf)
        .begin_nd()?;
    w.extend(data)?;
    w.finish()?;
    Ok(buf)
}

#[cfg(feature = "npz")]
fn npy_str(names: &[String]) -> io::Result<Vec<u8>> {
    use npyz::WriterBuilder;
    let width = names
        .iter()
        .map(|n| n.chars().count())
        .max()
        .unwrap_or(1)
        .max(1);
    let dtype = npyz::DType::Plain(
        format!("<U{width}")
            .parse::<npyz::TypeStr>()
            .map_err(io::Error::other)?,
    );
    let mut buf = Vec::new();
    let mut w = npyz::WriteOptions::<str>::new()
        .dtype(dtype)
        .shape(&[names.len() as u64])
        .writer(&mut buf)
        .begin_nd()?;
    for n in names {
        w.push(n.as_str())?;
    }
    w.finish()?;
    Ok(buf)
}

/// The arrays of the NPZ layout (see the [module docs](self)), row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct Arrays {
    /// Frames per second.
    pub fps: Real,
    /// Number of frames N.
    pub frames: usize,
    /// N x 3.
    pub root_pos: Vec<Real>,
    /// N x 4, x y z w.
    pub root_rot: Vec<Real>,
    /// N x ndof, in `joint_names` order.
    pub dof_pos: Vec<Real>,
    /// The degrees of freedom's joint names (ndof).
    pub joint_names: Vec<String>,
    /// The bodies whose positions are given.
    pub body_names: Vec<String>,
    /// N x bodies x 3, world positions.
    pub body_pos: Vec<Real>,
}

/// The NPZ arrays of a retargeted clip; a frame of the wrong length is refused.
pub fn arrays(target: &Target, frames: &[Vec<Real>], fps: Real) -> Result<Arrays, ConfigError> {
    check_frames(target, frames)?;
    Ok(arrays_at(target, frames, fps))
}

/// [`arrays`] of checked frames.
fn arrays_at(target: &Target, frames: &[Vec<Real>], fps: Real) -> Arrays {
    let dofs = target.dof_joints();
    let roots: Vec<_> = frames.iter().map(|q| root(target, q)).collect();
    let (body_names, body_pos) = body_positions_at(target, frames);
    let joints = target.model.joints();
    Arrays {
        fps,
        frames: frames.len(),
        root_pos: roots.iter().flat_map(|r| r.0).collect(),
        root_rot: roots.iter().flat_map(|r| r.1).collect(),
        dof_pos: frames
            .iter()
            .flat_map(|q| dofs.iter().map(move |&j| q[joints[j].q_index]))
            .collect(),
        joint_names: joint_names(target),
        body_names,
        body_pos: body_pos.iter().flatten().flatten().copied().collect(),
    }
}

/// Writes the NPZ layout (see the [module docs](self)); a frame of the wrong length is an
/// [`io::ErrorKind::InvalidInput`] error, with nothing written.
#[cfg(feature = "npz")]
pub fn write_npz(
    target: &Target,
    frames: &[Vec<Real>],
    fps: Real,
    out: &mut dyn Write,
) -> io::Result<()> {
    check_written(target, frames)?;
    let a = arrays_at(target, frames, fps);
    let n = a.frames as u64;
    let ndof = a.joint_names.len() as u64;
    let nb = a.body_names.len() as u64;
    let arrays: Vec<(&str, Vec<u8>)> = vec![
        ("fps", npy_f64(&[], [a.fps])?),
        ("root_pos", npy_f64(&[n, 3], a.root_pos.iter().copied())?),
        ("root_rot", npy_f64(&[n, 4], a.root_rot.iter().copied())?),
        ("dof_pos", npy_f64(&[n, ndof], a.dof_pos.iter().copied())?),
        ("joint_names", npy_str(&a.joint_names)?),
        ("body_names", npy_str(&a.body_names)?),
        (
            "body_pos",
            npy_f64(&[n, nb, 3], a.body_pos.iter().copied())?,
        ),
    ];
    // The zip writer needs to seek: build the archive in memory, then copy it out.
    let mut cursor = io::Cursor::new(Vec::new());
    {
        let mut zip = zip::ZipWriter::new(&mut cursor);
        let options =
            zip::write::FileOptions::default().compression_method(zip::CompressionMethod::Deflated);
        for (name, bytes) in &arrays {
            zip.start_file(format!("{name}.npy"), options)
                .map_err(io::Error::other)?;
            zip.write_all(bytes)?;
        }
        zip.finish().map_err(io::Error::other)?;
    }
    out.write_all(&cursor.into_inner())
}
