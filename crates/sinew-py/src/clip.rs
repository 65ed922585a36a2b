//! `sinew.load_clip` and `sinew.Clip`: BVH motion clips as arrays, edited with the full-body rig
//! and written back in the file's own channel layout.

use crate::arrays::{self, array, shape_str};
use crate::errors::{self, value};
use crate::model::{PyModel, path_arg};
use numpy::PyArrayDyn;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use sinew::humanoid::HumanoidMap;
use sinew::io::builtin::humanoid_bvh;
use sinew::io::bvh::{
    Bvh, BvhDocument, BvhOptions, Clip, document_preserving, from_text, load_bvh, parse,
};
use sinew::motion::edit::{EditError, EditSpec, Ground, PinSpec, PinTarget, edit_clip};
use sinew::prelude::*;
use std::path::Path;
use std::sync::Arc;

/// A motion clip: a character model and one configuration per frame.
#[pyclass(name = "Clip", module = "sinew", frozen)]
pub struct PyClip {
    bvh: Arc<Bvh>,
    /// The file as read (its own values are written back where a frame is unchanged).
    doc: Arc<BvhDocument>,
    frames: Arc<Vec<Vec<Real>>>,
    model: Py<PyModel>,
}

impl PyClip {
    fn with_frames(&self, py: Python<'_>, frames: Vec<Vec<Real>>) -> PyClip {
        PyClip {
            bvh: self.bvh.clone(),
            doc: self.doc.clone(),
            frames: Arc::new(frames),
            model: self.model.clone_ref(py),
        }
    }
    /// The character model.
    pub(crate) fn bvh_model(&self) -> &Model {
        &self.bvh.model
    }
    /// The clip with its current frames, as the library's `Clip`.
    pub(crate) fn current_clip(&self) -> Clip {
        self.clip()
    }
    /// The clip with its current frames, as the library's `Clip`.
    fn clip(&self) -> Clip {
        Clip {
            frame_time: self.bvh.clip.frame_time,
            frames: (*self.frames).clone(),
        }
    }
}

/// load_clip(path_or_builtin) -> Clip
///
/// Loads a BVH clip ("humanoid": the built-in GAMES-105 walk). Raises FileNotFoundError for a
/// missing file, ValueError (file and line) for a malformed one.
#[pyfunction]
pub fn load_clip(py: Python<'_>, path_or_builtin: &Bound<'_, PyAny>) -> PyResult<PyClip> {
    let arg = path_arg(path_or_builtin)?;
    let path = Path::new(&arg);
    let builtin = sinew::io::builtin::resolve(&arg).filter(|b| b.name == "humanoid");
    let (bvh, text) = if builtin.is_some() {
        let b = from_text(humanoid_bvh(), "games105_walk60", &BvhOptions::default())
            .map_err(|e| value(format!("built-in humanoid: {e}")))?;
        (b, humanoid_bvh().to_string())
    } else {
        errors::require_exists(path)?;
        let ext = sinew::io::lowercase_extension(path);
        if ext.as_deref() != Some("bvh") {
            return Err(value(format!("'{arg}': a clip is a .bvh file")));
        }
        let b = load_bvh(path, &BvhOptions::default()).map_err(|e| value(e.to_string()))?;
        let text =
            sinew::io::read_text(path, sinew::io::DEFAULT_MAX_FILE_SIZE).map_err(errors::file)?;
        (b, text)
    };
    // The text was parsed once already by the loader; this keeps the file's own values.
    let doc = parse(&text).map_err(|e| value(format!("{arg}: line {}: {}", e.line, e.message)))?;
    let model = Py::new(py, PyModel::new(bvh.model.clone(), false))?;
    Ok(PyClip {
        frames: Arc::new(bvh.clip.frames.clone()),
        bvh: Arc::new(bvh),
        doc: Arc::new(doc),
        model,
    })
}

#[pymethods]
impl PyClip {
    /// The character model (a sinew.Model).
    #[getter]
    fn model(&self, py: Python<'_>) -> Py<PyModel> {
        self.model.clone_ref(py)
    }
    /// Frames per second (1 / frame_time).
    #[getter]
    fn fps(&self) -> f64 {
        1.0 / self.bvh.clip.frame_time
    }
    /// Seconds per frame.
    #[getter]
    fn frame_time(&self) -> f64 {
        self.bvh.clip.frame_time
    }
    /// The configurations, one row per frame: shape (frames, model.nq). A copy.
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let nq = self.bvh.model.nq();
        let data: Vec<Real> = self.frames.iter().flatten().copied().collect();
        array(py, &[self.frames.len(), nq], data)
    }
    fn __len__(&self) -> usize {
        self.frames.len()
    }
    /// with_q(q) -> Clip: the same clip with other frames, shape (frames, nq) (any number of
    /// frames; each row a valid configuration).
    fn with_q(&self, py: Python<'_>, q: &Bound<'_, PyAny>) -> PyResult<PyClip> {
        let nq = self.bvh.model.nq();
        let a = arrays::read(py, q, "q")?;
        let [f, m] = a.shape.as_slice() else {
            return Err(value(format!(
                "q: expected shape (frames, {nq}), got {}",
                shape_str(&a.shape)
            )));
        };
        if *m != nq {
            return Err(value(format!(
                "q: expected shape (frames, {nq}), got {}",
                shape_str(&a.shape)
            )));
        }
        let frames = (0..*f)
            .map(|i| {
                let mut row = a.data[i * nq..(i + 1) * nq].to_vec();
                self.bvh
                    .model
                    .check_config(&mut row)
                    .map_err(|e| value(format!("q[{i}]: {e}")))?;
                Ok(row)
            })
            .collect::<PyResult<Vec<_>>>()?;
        Ok(self.with_frames(py, frames))
    }
    /// positions() -> ndarray of shape (frames, len(model.frame_names), 3): the world position
    /// of every frame (joints and End Sites) on every frame of the clip.
    fn positions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let m = &self.bvh.model;
        let nf = m.frames().len();
        let frames = self.frames.clone();
        let bvh = self.bvh.clone();
        let data = py.detach(move || {
            let m = &bvh.model;
            let mut ws = Workspace::new(m);
            let mut out = Vec::with_capacity(frames.len() * nf * 3);
            for q in frames.iter() {
                forward_kinematics(m, q, &mut ws)?;
                for i in 0..nf {
                    out.extend_from_slice(ws.frame_position(m, FrameId(i))?.as_slice());
                }
            }
            Ok(out)
        });
        array(
            py,
            &[self.frames.len(), nf, 3],
            data.map_err(errors::kinematics)?,
        )
    }
    /// edit(*, lock_feet=False, pins=None, ground=None, blend=0.1) -> Clip
    ///
    /// Edits the clip with the full-body rig (as `sinew edit`): `lock_feet` holds each foot
    /// where it landed during its contacts; `pins` {joint or End Site: world 3-vector} holds
    /// those on every frame; `ground` (a height along the up axis) puts the contacts on that
    /// ground (and locks the feet); `blend` is the easing time [s]. The skeleton must be a
    /// humanoid the library recognises. Returns a new clip; this one is unchanged.
    #[pyo3(signature = (*, lock_feet = false, pins = None, ground = None, blend = 0.1))]
    fn edit(
        &self,
        py: Python<'_>,
        lock_feet: bool,
        pins: Option<&Bound<'_, PyDict>>,
        ground: Option<f64>,
        blend: f64,
    ) -> PyResult<PyClip> {
        let mut spec = EditSpec {
            lock_feet: lock_feet || ground.is_some(),
            ..EditSpec::default()
        };
        if !(blend.is_finite() && (0.0..=60.0).contains(&blend)) {
            return Err(value(format!("blend: must be in 0..=60 s, got {blend}")));
        }
        spec.blend = blend;
        if let Some(g) = ground {
            if !(g.is_finite() && g.abs() <= 1e6) {
                return Err(value(format!(
                    "ground: must be a finite height within 1e6, got {g}"
                )));
            }
            spec.ground = Some(Ground::Height(g));
        }
        if let Some(pins) = pins {
            for (k, v) in pins.iter() {
                let joint: String = k
                    .extract()
                    .map_err(|_| value("pins: every key must be a joint name (str)"))?;
                let at = arrays::vec3(py, &v, &format!("pins['{joint}']"))?;
                spec.pins.push(PinSpec {
                    joint,
                    target: PinTarget::World(at),
                    frames: None,
                });
            }
        }
        let model = self.bvh.model.clone();
        let clip = self.clip();
        let edited = py.detach(move || {
            let map = HumanoidMap::detect(&model).map_err(EditError::from)?;
            edit_clip(&model, &map, &clip, &spec, &mut |_| {})
        });
        let edited = edited.map_err(|e| match e {
            EditError::UnknownJoint(m) => errors::model(m),
            e => value(e.to_string()),
        })?;
        Ok(self.with_frames(py, edited.frames))
    }
    /// save(path, *, overwrite=False): writes the clip as BVH in the file's own channel layout
    /// and frame time (frames equal to the file's keep its values exactly). The file is written
    /// to a temporary file and renamed into place; an existing file is replaced only with
    /// `overwrite=True` (else FileExistsError).
    #[pyo3(signature = (path, *, overwrite = false))]
    fn save(&self, py: Python<'_>, path: &Bound<'_, PyAny>, overwrite: bool) -> PyResult<()> {
        let path = path_arg(path)?;
        let doc = document_preserving(&self.bvh, &self.doc, &self.bvh.clip, &self.frames)
            .map_err(|e| value(e.to_string()))?;
        if doc.motion.iter().any(|x| !x.is_finite()) {
            return Err(value(
                "the clip has a NaN or infinite value; nothing was written",
            ));
        }
        py.detach(|| {
            sinew::io::write_atomic(Path::new(&path), overwrite, |mut w| {
                sinew::io::bvh::write(&doc, &mut w)
            })
        })
        .map_err(errors::file)
    }
    fn __repr__(&self) -> String {
        format!(
            "sinew.Clip('{}': {} frames at {:.3} fps)",
            self.bvh.model.name(),
            self.frames.len(),
            self.fps()
        )
    }
}

/// The frames and model of a clip, for fitting a prior.
pub fn training(clip: &PyClip) -> (Arc<Bvh>, Arc<Vec<Vec<Real>>>) {
    (clip.bvh.clone(), clip.frames.clone())
}
