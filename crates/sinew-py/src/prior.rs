//! `sinew.Prior`: Gaussian-mixture pose priors fitted to clips, saved and loaded as JSON, and
//! used by `Model.ik(prior=...)`.

use crate::arrays;
use crate::clip::{PyClip, training};
use crate::errors::{self, value};
use crate::model::{PyModel, path_arg};
use pyo3::prelude::*;
use sinew::prelude::*;
use sinew::prior::{FitOptions, PriorError, TrainingClip};
use std::path::Path;
use std::sync::Arc;

use sinew::io::builtin::HUMANOID_PRIOR;

/// A pose prior: a Gaussian (components=1) or a Gaussian mixture over a skeleton's joint
/// rotations, fitted to motion clips.
#[pyclass(name = "Prior", module = "sinew", frozen)]
pub struct PyPrior {
    pub prior: Arc<PosePrior>,
}

fn prior_error(e: PriorError) -> PyErr {
    match e {
        PriorError::File(f) => errors::file(f),
        e => value(e.to_string()),
    }
}

#[pymethods]
impl PyPrior {
    /// Prior.fit(clips, *, components=8, mirror=False, stride=1, max_iters=200, seed=1)
    ///
    /// Fits a prior to the frames of `clips` (sinew.Clip objects of one skeleton): a single
    /// Gaussian with shrinkage for components=1, else a mixture by EM. `mirror` adds the
    /// left/right mirrored poses; `stride` uses every stride-th frame.
    #[staticmethod]
    #[pyo3(signature = (clips, *, components = None, mirror = false, stride = None,
        max_iters = None, seed = None))]
    fn fit(
        py: Python<'_>,
        clips: &Bound<'_, PyAny>,
        components: Option<&Bound<'_, PyAny>>,
        mirror: bool,
        stride: Option<&Bound<'_, PyAny>>,
        max_iters: Option<&Bound<'_, PyAny>>,
        seed: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<PyPrior> {
        let mut opts = FitOptions {
            mirror,
            ..FitOptions::default()
        };
        if let Some(c) = components {
            opts.components = arrays::int_in(c, 1, 64, "components")? as usize;
        }
        if let Some(s) = stride {
            opts.frame_stride = arrays::int_in(s, 1, 1_000_000, "stride")? as usize;
        }
        if let Some(m) = max_iters {
            opts.max_iterations = arrays::int_in(m, 1, 100_000, "max_iters")? as usize;
        }
        if let Some(s) = seed {
            opts.seed = arrays::int_in(s, 0, u64::MAX as i128, "seed")? as u64;
        }
        let mut data = Vec::new();
        for c in clips
            .try_iter()
            .map_err(|_| value("clips: expected a sequence of sinew.Clip"))?
        {
            let c = c?;
            let c = c
                .cast::<PyClip>()
                .map_err(|_| value("clips: expected a sequence of sinew.Clip"))?;
            data.push(training(c.get()));
        }
        let prior = py.detach(|| {
            let names: Vec<String> = data
                .iter()
                .map(|(b, _)| b.model.name().to_string())
                .collect();
            let clips: Vec<TrainingClip> = data
                .iter()
                .zip(&names)
                .map(|((b, f), n)| TrainingClip::new(n, &b.model, f))
                .collect();
            PosePrior::fit(&clips, &opts, &mut |_, _| {}).map(|(p, _)| p)
        });
        Ok(PyPrior {
            prior: Arc::new(prior.map_err(prior_error)?),
        })
    }
    /// Prior.load(path_or_builtin): reads a prior saved by `save` (or `sinew prior fit`);
    /// "humanoid" is the built-in prior of the GAMES-105 skeleton.
    #[staticmethod]
    fn load(path_or_builtin: &Bound<'_, PyAny>) -> PyResult<PyPrior> {
        let arg = path_arg(path_or_builtin)?;
        let path = Path::new(&arg);
        let prior = if arg == "humanoid" && std::fs::symlink_metadata(path).is_err() {
            PosePrior::from_json(HUMANOID_PRIOR).map_err(prior_error)?
        } else {
            errors::require_exists(path)?;
            PosePrior::load(path).map_err(prior_error)?
        };
        Ok(PyPrior {
            prior: Arc::new(prior),
        })
    }
    /// save(path, *, overwrite=False): writes the prior as JSON (atomically; an existing file
    /// is replaced only with overwrite=True, else FileExistsError).
    #[pyo3(signature = (path, *, overwrite = false))]
    fn save(&self, path: &Bound<'_, PyAny>, overwrite: bool) -> PyResult<()> {
        let path = path_arg(path)?;
        let json = self.prior.to_json();
        sinew::io::write_atomic(Path::new(&path), overwrite, |w| {
            w.write_all(json.as_bytes())
        })
        .map_err(errors::file)
    }
    /// The prior's kind: "gaussian" or "gmm-K".
    #[getter]
    fn name(&self) -> String {
        self.prior.name()
    }
    /// nll(model, q) -> float: the negative log-likelihood of configuration q (lower: more
    /// natural). Raises ValueError when the prior does not fit the model's skeleton.
    fn nll(&self, py: Python<'_>, model: &PyModel, q: &Bound<'_, PyAny>) -> PyResult<f64> {
        let q = model.config(py, q, "q")?;
        self.prior.nll(&model.model, &q).map_err(prior_error)
    }
    fn __repr__(&self) -> String {
        format!("sinew.Prior('{}')", self.prior.name())
    }
}
