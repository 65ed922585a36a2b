//! `sinew.load` and `sinew.Model`: loading, names, limits, configurations, forward kinematics
//! and Jacobians.

use crate::arrays::{self, array, iso_rows};
use crate::errors::{self, value};
use numpy::PyArrayDyn;
use pyo3::prelude::*;
use sinew::io::bvh::{Bvh, BvhOptions, from_text, load_bvh};
use sinew::io::urdf::{UrdfOptions, load_urdf};
use sinew::kinematics::joint_columns;
use sinew::model::JointLimit;
use sinew::prelude::*;
use std::path::Path;
use std::sync::Arc;

use sinew::io::builtin::BUILTINS;

/// A loaded model and what the binding keeps beside it.
pub struct Loaded {
    pub model: Model,
    /// The BVH file (clip and layout), for a character.
    pub bvh: Option<Bvh>,
    /// A character (BVH, glTF: `ik` holds its root joint by default), not a robot (URDF,
    /// MJCF, SDF: its root link).
    pub character: bool,
}

/// The frame held when `ik` is given no base: a URDF robot's root link (the frame fixed in the
/// world), a character's root joint.
pub fn default_base(model: &Model, is_robot: bool) -> FrameId {
    if is_robot && let Some(i) = model.frames().iter().position(|f| f.joint.is_none()) {
        return FrameId(i);
    }
    model
        .roots()
        .next()
        .and_then(|root| model.joint_frame(root).ok())
        .unwrap_or(FrameId(0))
}

fn load_builtin(name: &str) -> Option<Result<Loaded, String>> {
    use sinew::io::builtin::BuiltinModel;
    let b = sinew::io::builtin::builtin(name)?;
    Some(b.load().map_err(|e| e.to_string()).map(|l| match l {
        BuiltinModel::Bvh(bvh) => Loaded {
            model: bvh.model.clone(),
            bvh: Some(*bvh),
            character: true,
        },
        BuiltinModel::Urdf(u) => Loaded {
            model: u.model,
            bvh: None,
            character: false,
        },
    }))
}

/// Loads a path (a `.bvh`, `.urdf`, glTF/GLB, MJCF or SDF file) or a built-in name; a path that exists wins over a
/// built-in name. `scale` multiplies every length.
pub fn load_any(arg: &str, scale: Option<f64>) -> PyResult<Loaded> {
    let scale = match scale {
        Some(s) => arrays::positive(s, 1e6, "scale")?,
        None => 1.0,
    };
    let path = Path::new(arg);
    let mut loaded = if sinew::io::builtin::resolve(arg).is_some()
        && let Some(b) = load_builtin(arg)
    {
        b.map_err(value)?
    } else {
        errors::require_exists(path)?;
        let ext = sinew::io::lowercase_extension(path);
        match ext.as_deref() {
            Some("bvh") => {
                let b = load_bvh(path, &BvhOptions::default()).map_err(|e| value(e.to_string()))?;
                Loaded {
                    model: b.model.clone(),
                    bvh: Some(b),
                    character: true,
                }
            }
            Some("urdf") => Loaded {
                model: load_urdf(path, &UrdfOptions::default())
                    .map_err(|e| value(e.to_string()))?
                    .model,
                bvh: None,
                character: false,
            },
            // glTF/GLB, MJCF and SDF: the library's one loader by extension.
            Some(e @ ("gltf" | "glb" | "xml" | "mjcf" | "sdf")) => Loaded {
                model: sinew::io::load_model(path).map_err(|e| value(e.to_string()))?,
                bvh: None,
                character: matches!(e, "gltf" | "glb"),
            },
            _ => {
                return Err(value(format!(
                    "'{arg}': expected a .bvh, .urdf, .gltf, .glb, MJCF (.xml, .mjcf) or .sdf \
                     file, or a built-in ({})",
                    sinew::io::builtin::names()
                )));
            }
        }
    };
    if scale != 1.0 {
        if let Some(b) = &mut loaded.bvh {
            // A BVH clip is scaled at load, so that its frames and its layout agree.
            let opts = BvhOptions {
                scale,
                ..BvhOptions::default()
            };
            let doc = b
                .to_document(&b.clip.frames)
                .map_err(|e| value(e.to_string()))?;
            let text = sinew::io::bvh::to_string(&doc).map_err(|e| value(e.to_string()))?;
            let name = b.model.name().to_string();
            let scaled = from_text(&text, &name, &opts).map_err(|e| value(e.to_string()))?;
            loaded.model = scaled.model.clone();
            loaded.bvh = Some(scaled);
        } else {
            loaded.model = loaded.model.scaled(scale).map_err(errors::model)?;
        }
    }
    Ok(loaded)
}

/// load(path_or_builtin, *, floating_base=False, scale=None) -> Model
///
/// Loads a kinematic model: a `.bvh`, `.urdf`, `.gltf`/`.glb` (a skin's joints), MJCF
/// (`.xml`, `.mjcf`) or `.sdf` file, or a built-in name (`humanoid`, `panda`,
/// `ur5`, `iiwa`, `g1`; see `sinew.builtins()`). A path that exists wins over a built-in name.
/// `scale` multiplies every length (0.01: centimetres to metres). `floating_base=True` puts a
/// free joint named `root_joint` (7 values in q, first) between the world and a robot whose
/// root is fixed (a legged robot or humanoid URDF); the frames fixed in the world move with it.
///
/// Raises FileNotFoundError for a missing file, ValueError for a malformed one (the message
/// names the file and the line).
#[pyfunction]
#[pyo3(signature = (path_or_builtin, *, floating_base = false, scale = None))]
pub fn load(
    path_or_builtin: &Bound<'_, PyAny>,
    floating_base: bool,
    scale: Option<f64>,
) -> PyResult<PyModel> {
    let arg = path_arg(path_or_builtin)?;
    let loaded = load_any(&arg, scale)?;
    let is_robot = !loaded.character;
    let model = if floating_base {
        with_floating_base(&loaded.model)?
    } else {
        loaded.model
    };
    Ok(PyModel::new(model, is_robot))
}

/// The model with a free joint `root_joint` above its roots ([`Model::with_floating_base`]).
fn with_floating_base(m: &Model) -> PyResult<Model> {
    m.with_floating_base()
        .map_err(|e| value(format!("floating_base: '{}': {e}", m.name())))
}

/// A `str` or `os.PathLike` argument as a string.
pub fn path_arg(obj: &Bound<'_, PyAny>) -> PyResult<String> {
    let os = obj.py().import("os")?;
    let p = os
        .call_method1("fspath", (obj,))
        .map_err(|_| value("expected a path (str or os.PathLike) or a built-in name"))?;
    p.extract::<String>()
        .map_err(|_| value("expected a path given as text, not bytes"))
}

/// builtins() -> list[tuple[str, str]]
///
/// The built-in model names, each with what it is.
#[pyfunction]
pub fn builtins() -> Vec<(String, String)> {
    BUILTINS
        .iter()
        .map(|b| (b.name.to_string(), b.about.to_string()))
        .collect()
}

/// A kinematic model (immutable): a character (BVH, glTF) or a robot (URDF, MJCF, SDF).
///
/// Configurations `q` have `nq` values, tangent vectors (Jacobian columns, velocities) `nv`: a
/// ball joint takes a unit quaternion `[x, y, z, w]` in q and 3 tangent coordinates, a free joint
/// `[tx, ty, tz, qx, qy, qz, qw]` and 6, revolute and prismatic joints one each.
#[pyclass(name = "Model", module = "sinew", frozen)]
pub struct PyModel {
    pub model: Arc<Model>,
    pub base: FrameId,
    /// The solvers `ik` keeps between calls ([`sinew::method::SolverCache`]).
    pub solvers: std::sync::Mutex<sinew::method::SolverCache>,
}

impl PyModel {
    pub fn new(model: Model, is_robot: bool) -> Self {
        let base = default_base(&model, is_robot);
        PyModel {
            model: Arc::new(model),
            base,
            solvers: Default::default(),
        }
    }

    /// A frame by name (KeyError with the nearest names).
    pub fn frame_id(&self, name: &str) -> PyResult<FrameId> {
        self.model.frame(name).map_err(errors::model)
    }

    /// A frame given by name, or the default base for `None`.
    pub fn base_or_default(&self, base: Option<&str>) -> PyResult<FrameId> {
        match base {
            Some(b) => self.frame_id(b),
            None => Ok(self.base),
        }
    }

    /// A configuration from Python, checked (length, finite, unit quaternions renormalised).
    pub fn config(&self, py: Python<'_>, q: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<Real>> {
        let mut q = arrays::vector(py, q, self.model.nq(), what)?;
        self.model
            .check_config(&mut q)
            .map_err(|e| value(format!("{what}: {e}")))?;
        Ok(q)
    }

    /// A configuration or the neutral one.
    pub fn config_or_neutral(
        &self,
        py: Python<'_>,
        q: Option<&Bound<'_, PyAny>>,
        what: &str,
    ) -> PyResult<Vec<Real>> {
        match q {
            Some(q) => self.config(py, q, what),
            None => Ok(self.model.neutral()),
        }
    }

    fn limits(&self, upper: bool) -> Vec<Real> {
        let m = &self.model;
        let mut out = vec![
            if upper {
                Real::INFINITY
            } else {
                -Real::INFINITY
            };
            m.nq()
        ];
        for j in m.joints() {
            let quat = match j.kind {
                JointKind::Spherical => Some(j.q_index),
                JointKind::Free => Some(j.q_index + 3),
                _ => None,
            };
            if let Some(i) = quat {
                out[i..i + 4].fill(if upper { 1.0 } else { -1.0 });
            }
            if let JointLimit::Range { lower, upper: hi } = j.limit {
                out[j.q_index] = if upper { hi } else { lower };
            }
        }
        out
    }
}

#[pymethods]
impl PyModel {
    /// The model's name (robot name or file stem).
    #[getter]
    fn name(&self) -> String {
        self.model.name().to_string()
    }
    /// Length of a configuration vector q.
    #[getter]
    fn nq(&self) -> usize {
        self.model.nq()
    }
    /// Degrees of freedom: length of a tangent vector (Jacobian columns).
    #[getter]
    fn nv(&self) -> usize {
        self.model.nv()
    }
    /// Joint names, parents first (the order of q).
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.model.joints().iter().map(|j| j.name.clone()).collect()
    }
    /// Frame names: every joint's own frame (joint order), then End Sites, URDF links and other
    /// frames. `fk(q)` returns the poses in this order.
    #[getter]
    fn frame_names(&self) -> Vec<String> {
        self.model.frames().iter().map(|f| f.name.clone()).collect()
    }
    /// The frame `ik` holds when no base is given: a robot's root link, a character's root joint.
    #[getter]
    fn default_base(&self) -> PyResult<String> {
        Ok(self
            .model
            .frame_info(self.base)
            .map_err(errors::model)?
            .name
            .clone())
    }
    /// Lower bounds over q: joint ranges, -1 for quaternion components, -inf elsewhere.
    #[getter]
    fn lower<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        array(py, &[self.model.nq()], self.limits(false))
    }
    /// Upper bounds over q: joint ranges, 1 for quaternion components, +inf elsewhere.
    #[getter]
    fn upper<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        array(py, &[self.model.nq()], self.limits(true))
    }
    /// The neutral configuration: every angle and displacement zero, every rotation identity.
    fn neutral<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        array(py, &[self.model.nq()], self.model.neutral())
    }
    /// random(seed) -> ndarray: a random configuration within the limits, reproducible from
    /// `seed` (an integer 0 <= seed < 2**64).
    fn random<'py>(
        &self,
        py: Python<'py>,
        seed: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let seed = arrays::int_in(seed, 0, u64::MAX as i128, "seed")? as u64;
        array(py, &[self.model.nq()], self.model.random(seed))
    }
    /// q_index(joint) -> int: the index in q of the joint's first value (Pinocchio's idx_q).
    /// Raises KeyError, with the nearest names, for an unknown joint.
    fn q_index(&self, joint: &str) -> PyResult<usize> {
        let j = self.model.joint_id(joint).map_err(errors::model)?;
        Ok(self.model.joint(j).map_err(errors::model)?.q_index)
    }
    /// v_index(joint) -> int: the index of the joint's first degree of freedom in a tangent
    /// vector (a Jacobian column).
    fn v_index(&self, joint: &str) -> PyResult<usize> {
        let j = self.model.joint_id(joint).map_err(errors::model)?;
        Ok(self.model.joint(j).map_err(errors::model)?.v_index)
    }
    /// within_limits(q, tol=1e-9) -> bool: every joint limit kept to within tol.
    #[pyo3(signature = (q, tol = 1e-9))]
    fn within_limits(&self, py: Python<'_>, q: &Bound<'_, PyAny>, tol: f64) -> PyResult<bool> {
        let q = self.config(py, q, "q")?;
        if !(tol.is_finite() && tol >= 0.0) {
            return Err(value(format!("tol: must be finite and >= 0, got {tol}")));
        }
        self.model.within_limits(&q, tol).map_err(errors::config)
    }
    /// fk(q, frame=None) -> ndarray
    ///
    /// Forward kinematics: the world pose of `frame` as a 4x4 homogeneous matrix, or with no
    /// frame every frame's, shape (len(frame_names), 4, 4), in `frame_names` order.
    #[pyo3(signature = (q, frame = None))]
    fn fk<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        frame: Option<&str>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let q = self.config(py, q, "q")?;
        let m = &self.model;
        let frame = frame.map(|f| self.frame_id(f)).transpose()?;
        let mut ws = Workspace::new(m);
        forward_kinematics(m, &q, &mut ws).map_err(errors::kinematics)?;
        let mut out = Vec::new();
        match frame {
            Some(f) => {
                iso_rows(&ws.frame_pose(m, f).map_err(errors::kinematics)?, &mut out);
                array(py, &[4, 4], out)
            }
            None => {
                let n = m.frames().len();
                out.reserve(16 * n);
                for i in 0..n {
                    iso_rows(
                        &ws.frame_pose(m, FrameId(i)).map_err(errors::kinematics)?,
                        &mut out,
                    );
                }
                array(py, &[n, 4, 4], out)
            }
        }
    }
    /// jacobian(q, frame, base=None) -> ndarray of shape (6, nv)
    ///
    /// The geometric Jacobian of `frame`'s origin: rows [linear velocity; angular velocity] in
    /// world coordinates per unit of each tangent coordinate (columns: `v_index` order). With
    /// `base`, the Jacobian with that frame held fixed (the joints between base and frame, a
    /// joint above the base entering with the opposite sign; the rest zero); without, every
    /// joint above the frame moves it.
    #[pyo3(signature = (q, frame, base = None))]
    fn jacobian<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        frame: &str,
        base: Option<&str>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let q = self.config(py, q, "q")?;
        let m = &self.model;
        let f = self.frame_id(frame)?;
        let nv = m.nv();
        let mut ws = Workspace::new(m);
        forward_kinematics(m, &q, &mut ws).map_err(errors::kinematics)?;
        let p = ws.frame_position(m, f).map_err(errors::kinematics)?;
        let mut jac = vec![0.0; 6 * nv];
        match base {
            None => {
                let mut j = m.frame_joint(f).map_err(errors::model)?;
                while let Some(id) = j {
                    let joint = m.joint(id).map_err(errors::model)?;
                    let v0 = joint.v_index;
                    joint_columns(m, &ws, &q, id, &p, |k, lin, ang| {
                        for r in 0..3 {
                            jac[r * nv + v0 + k] = lin[r];
                            jac[(r + 3) * nv + v0 + k] = ang[r];
                        }
                    })
                    .map_err(errors::kinematics)?;
                    j = joint.parent;
                }
            }
            Some(b) => {
                let b = self.frame_id(b)?;
                let chain = Chain::new(m, b, f).map_err(|e| match e {
                    sinew::model::ChainError::Model(e) => errors::model(e),
                    e => value(e.to_string()),
                })?;
                let mut cj_mat = nalgebra::DMatrix::zeros(6, 0);
                sinew::kinematics::chain_jacobian(m, &ws, &q, &chain, &mut cj_mat)
                    .map_err(errors::kinematics)?;
                let mut col = 0;
                for cj in &chain.joints {
                    let joint = m.joint(cj.joint).map_err(errors::model)?;
                    for k in 0..joint.kind.nv() {
                        for r in 0..6 {
                            jac[r * nv + joint.v_index + k] = cj_mat[(r, col + k)];
                        }
                    }
                    col += joint.kind.nv();
                }
            }
        }
        array(py, &[6, nv], jac)
    }
    fn __repr__(&self) -> String {
        format!(
            "sinew.Model('{}': {} joints, {} frames, nq={}, nv={})",
            self.model.name(),
            self.model.joints().len(),
            self.model.frames().len(),
            self.model.nq(),
            self.model.nv()
        )
    }
}
