//! `Model.ik`, `Model.ik_batch`, the task and limit objects and the result objects.

use crate::arrays::{self, array, iso_from_rows, shape_str};
use crate::errors::{self, value};
use crate::model::PyModel;
use crate::prior::PyPrior;
use crate::results::{BatchResult, IkResult};
use numpy::PyArrayDyn;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use rayon::prelude::*;
use sinew::prelude::*;
use sinew::task::RelativeTarget;
use std::sync::Arc;

/// A method by name: the library's names and policies ([`sinew::method`]).
use sinew::method::{Method, SolverCache};

fn parse_method(name: &str) -> PyResult<Method> {
    Method::from_name(name).map_err(|e| value(format!("method: {e}")))
}

/// A pull toward a reference configuration (in the null space of the goals by default).
///
/// Posture(q_ref, weight=0.1, priority=1): `q_ref` a configuration of the model solved (nq
/// values), `weight` >= 0, `priority` 0..=255 (0: with the goals; 1 and up: only in their null
/// space).
#[pyclass(name = "Posture", module = "sinew", frozen)]
pub struct PyPosture {
    q_ref: Vec<Real>,
    #[pyo3(get)]
    weight: f64,
    #[pyo3(get)]
    priority: u8,
}

#[pymethods]
impl PyPosture {
    #[new]
    #[pyo3(signature = (q_ref, weight = 0.1, priority = None))]
    fn new(
        py: Python<'_>,
        q_ref: &Bound<'_, PyAny>,
        weight: f64,
        priority: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        Ok(PyPosture {
            q_ref: arrays::any_vector(py, q_ref, "Posture q_ref")?,
            weight: weight_arg(weight, "Posture weight")?,
            priority: priority_arg(priority, 1, "Posture priority")?,
        })
    }
    /// The reference configuration.
    #[getter]
    fn q_ref<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        array(py, &[self.q_ref.len()], self.q_ref.clone())
    }
    fn __repr__(&self) -> String {
        format!(
            "sinew.Posture(weight={}, priority={})",
            self.weight, self.priority
        )
    }
}

/// A pull toward the previous solution, for tracking a moving target smoothly.
///
/// Damping(q_prev, weight=0.1, priority=1).
#[pyclass(name = "Damping", module = "sinew", frozen)]
pub struct PyDamping {
    q_prev: Vec<Real>,
    #[pyo3(get)]
    weight: f64,
    #[pyo3(get)]
    priority: u8,
}

#[pymethods]
impl PyDamping {
    #[new]
    #[pyo3(signature = (q_prev, weight = 0.1, priority = None))]
    fn new(
        py: Python<'_>,
        q_prev: &Bound<'_, PyAny>,
        weight: f64,
        priority: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        Ok(PyDamping {
            q_prev: arrays::any_vector(py, q_prev, "Damping q_prev")?,
            weight: weight_arg(weight, "Damping weight")?,
            priority: priority_arg(priority, 1, "Damping priority")?,
        })
    }
    fn __repr__(&self) -> String {
        format!(
            "sinew.Damping(weight={}, priority={})",
            self.weight, self.priority
        )
    }
}

/// A closed loop: frame `a` held at a point (3-vector) or pose (4x4) of frame `b`.
///
/// Attach(a, b, offset=(0, 0, 0), weight=1.0, priority=0): `offset` in `b`'s coordinates.
#[pyclass(name = "Attach", module = "sinew", frozen)]
pub struct PyAttach {
    #[pyo3(get)]
    a: String,
    #[pyo3(get)]
    b: String,
    target: RelativeTarget,
    #[pyo3(get)]
    weight: f64,
    #[pyo3(get)]
    priority: u8,
}

#[pymethods]
impl PyAttach {
    #[new]
    #[pyo3(signature = (a, b, offset = None, weight = 1.0, priority = None))]
    fn new(
        py: Python<'_>,
        a: String,
        b: String,
        offset: Option<&Bound<'_, PyAny>>,
        weight: f64,
        priority: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let target = match offset {
            None => RelativeTarget::Point(Vec3::zeros()),
            Some(o) => {
                let t = arrays::read(py, o, "Attach offset")?;
                match t.shape.as_slice() {
                    [3] => RelativeTarget::Point(Vec3::new(t.data[0], t.data[1], t.data[2])),
                    [4, 4] => RelativeTarget::Pose(iso_from_rows(&t.data, "Attach offset")?),
                    s => {
                        return Err(value(format!(
                            "Attach offset: expected a 3-vector or a 4x4 transform, got shape {}",
                            shape_str(s)
                        )));
                    }
                }
            }
        };
        Ok(PyAttach {
            a,
            b,
            target,
            weight: weight_arg(weight, "Attach weight")?,
            priority: priority_arg(priority, 0, "Attach priority")?,
        })
    }
    fn __repr__(&self) -> String {
        format!("sinew.Attach('{}', '{}')", self.a, self.b)
    }
}

#[derive(Clone, Debug)]
enum Speeds {
    Uniform(Real),
    Model,
    PerDof(Vec<Real>),
}

/// Velocity limits over one step of `dt` seconds from the start pose: no coordinate moves more
/// than `v_max * dt`.
///
/// VelocityLimit(v_max, dt): `v_max` a speed for every coordinate [rad/s or model units/s], an
/// array of nv speeds, or "model" for the speeds the URDF file gives; `dt` > 0 seconds.
#[pyclass(name = "VelocityLimit", module = "sinew", frozen)]
pub struct PyVelocityLimit {
    speeds: Speeds,
    #[pyo3(get)]
    dt: f64,
}

#[pymethods]
impl PyVelocityLimit {
    #[new]
    fn new(py: Python<'_>, v_max: &Bound<'_, PyAny>, dt: f64) -> PyResult<Self> {
        let dt = arrays::positive(dt, 1e6, "VelocityLimit dt")?;
        let speeds = if let Ok(s) = v_max.extract::<String>() {
            if s != "model" {
                return Err(value(format!(
                    "VelocityLimit v_max: expected a speed, an array of speeds or \"model\", got '{s}'"
                )));
            }
            Speeds::Model
        } else {
            let v = arrays::read(py, v_max, "VelocityLimit v_max")?;
            let check = |x: Real| {
                if x > 0.0 {
                    Ok(x)
                } else {
                    Err(value(format!(
                        "VelocityLimit v_max: speeds must be > 0, got {x}"
                    )))
                }
            };
            match v.shape.as_slice() {
                [] => Speeds::Uniform(check(v.data[0])?),
                [_] => {
                    for &x in &v.data {
                        check(x)?;
                    }
                    Speeds::PerDof(v.data)
                }
                s => {
                    return Err(value(format!(
                        "VelocityLimit v_max: expected a number or a vector, got shape {}",
                        shape_str(s)
                    )));
                }
            }
        };
        Ok(PyVelocityLimit { speeds, dt })
    }
    fn __repr__(&self) -> String {
        format!("sinew.VelocityLimit({:?}, dt={})", self.speeds, self.dt)
    }
}

fn priority_arg(p: Option<&Bound<'_, PyAny>>, default: u8, what: &str) -> PyResult<u8> {
    match p {
        Some(p) if !p.is_none() => Ok(arrays::int_in(p, 0, 255, what)? as u8),
        _ => Ok(default),
    }
}

fn weight_arg(w: f64, what: &str) -> PyResult<f64> {
    if w.is_finite() && (0.0..=1e12).contains(&w) {
        Ok(w)
    } else {
        Err(value(format!(
            "{what}: must be finite, >= 0 and <= 1e12, got {w}"
        )))
    }
}

/// Everything a solve needs, read from Python under the GIL; solving needs no Python object.
struct Setup {
    model: Arc<Model>,
    problem: Problem,
    method: Method,
    prior: Option<(Arc<PosePrior>, Real)>,
}

/// The options shared by `ik` and `ik_batch`.
struct Options<'a, 'py> {
    base: Option<&'a str>,
    hold: &'a str,
    method: &'a str,
    tol: f64,
    rot_tol: f64,
    max_iters: Option<&'a Bound<'py, PyAny>>,
    time_budget: Option<f64>,
    tasks: &'a Bound<'py, PyAny>,
    limits: &'a Bound<'py, PyAny>,
    prior: Option<&'a Bound<'py, PyAny>>,
    prior_weight: f64,
}

fn setup(py: Python<'_>, m: &PyModel, goals: Vec<Goal>, o: &Options<'_, '_>) -> PyResult<Setup> {
    let model = &m.model;
    let method = parse_method(o.method)?;
    let base = m.base_or_default(o.base)?;
    let hold = match o.hold {
        "position" => BaseHold::Position,
        "pose" => BaseHold::Pose,
        h => {
            return Err(value(format!(
                "hold: expected \"position\" or \"pose\", got '{h}'"
            )));
        }
    };
    let mut options = SolveOptions {
        position_tolerance: arrays::positive(o.tol, 1e6, "tol")?,
        orientation_tolerance: arrays::positive(o.rot_tol, 10.0, "rot_tol")?,
        ..SolveOptions::default()
    };
    options.max_iterations = match o.max_iters {
        Some(n) => arrays::int_in(n, 1, 10_000_000, "max_iters")? as usize,
        None => method.default_max_iterations(),
    };
    if let Some(t) = o.time_budget {
        let t = arrays::positive(t, 3600.0, "time_budget")?;
        options.time_budget = Some(std::time::Duration::from_secs_f64(t));
    }
    let mut problem =
        Problem::with_base_hold(model, base, goals, options, hold).map_err(errors::solve)?;
    for t in o
        .tasks
        .try_iter()
        .map_err(|_| value("tasks: expected a sequence of task objects"))?
    {
        let t = t?;
        if let Ok(p) = t.cast::<PyPosture>() {
            // The weight was checked when the Posture was made: only `q_ref` can be refused.
            let p = p.get();
            let task = Posture::new(model, &p.q_ref, p.weight)
                .map_err(|e| value(format!("Posture q_ref: {e}")))?;
            problem
                .add_task(model, task.with_priority(p.priority))
                .map_err(errors::solve)?;
        } else if let Ok(d) = t.cast::<PyDamping>() {
            let d = d.get();
            let task = Damping::new(model, &d.q_prev, d.weight)
                .map_err(|e| value(format!("Damping q_prev: {e}")))?;
            problem
                .add_task(model, task.with_priority(d.priority))
                .map_err(errors::solve)?;
        } else if let Ok(a) = t.cast::<PyAttach>() {
            let a = a.get();
            let fa = m.frame_id(&a.a)?;
            let fb = m.frame_id(&a.b)?;
            let task = Relative::new(model, problem.base(), fa, fb, a.target)
                .map_err(|e| value(e.to_string()))?
                .with_weights(a.weight, a.weight)
                .with_priority(a.priority);
            problem.add_task(model, task).map_err(errors::solve)?;
        } else if t.cast::<PyVelocityLimit>().is_ok() {
            return Err(value(
                "tasks: a VelocityLimit is a limit; pass it as limits=[...]",
            ));
        } else {
            return Err(value(format!(
                "tasks: expected sinew.Posture, sinew.Damping or sinew.Attach, got {}",
                t.get_type().name()?
            )));
        }
    }
    for l in o
        .limits
        .try_iter()
        .map_err(|_| value("limits: expected a sequence of limit objects"))?
    {
        let l = l?;
        let Ok(v) = l.cast::<PyVelocityLimit>() else {
            return Err(value(format!(
                "limits: expected sinew.VelocityLimit, got {}",
                l.get_type().name()?
            )));
        };
        let v = v.get();
        let r = match &v.speeds {
            Speeds::Uniform(s) => {
                problem
                    .limits
                    .set_velocity(model, v.dt, VelocitySource::Uniform(*s))
            }
            Speeds::Model => {
                if !model.joints().iter().any(|j| j.velocity_limit.is_some()) {
                    return Err(value(format!(
                        "VelocityLimit(\"model\"): '{}' gives no joint a velocity limit",
                        model.name()
                    )));
                }
                problem
                    .limits
                    .set_velocity(model, v.dt, VelocitySource::Model)
            }
            Speeds::PerDof(s) => problem.limits.set_velocity_per_dof(model, v.dt, s),
        };
        r.map_err(|e| value(format!("VelocityLimit: {e}")))?;
    }
    let prior = match o.prior {
        None => None,
        Some(p) if p.is_none() => None,
        Some(p) => {
            let p = p
                .cast::<PyPrior>()
                .map_err(|_| value("prior: expected a sinew.Prior"))?;
            let w = weight_arg(o.prior_weight, "prior_weight")?;
            if method.prior_rule().is_err() {
                return Err(value(format!(
                    "prior: needs a differential method (lm, dls, pinv, ...) or auto, not '{}'",
                    o.method
                )));
            }
            Some((p.get().prior.clone(), w))
        }
    };
    let _ = py;
    Ok(Setup {
        model: model.clone(),
        problem,
        method,
        prior,
    })
}

/// What one solve returns.
struct Solved {
    q: Vec<Real>,
    report: SolveReport,
    method: &'static str,
}

/// Runs one solve of `problem` from `q`.
fn run(
    s: &Setup,
    problem: &Problem,
    ws: &mut Workspace,
    cache: &mut SolverCache,
    mut q: Vec<Real>,
) -> Result<Solved, SolveError> {
    let model = &*s.model;
    let ran = match &s.prior {
        Some((prior, w)) => {
            use sinew::method::MethodError;
            sinew::method::solve_with_prior(s.method, model, problem, prior, *w, ws, &mut q)
                .map_err(|e| match e {
                    MethodError::Solve(e) => e,
                    e => SolveError::BadOption {
                        name: "prior",
                        what: e.to_string(),
                    },
                })?
        }
        None => cache.solve_by(s.method, model, problem, ws, &mut q)?,
    };
    Ok(Solved {
        q,
        report: ran.report,
        method: ran.method.name(),
    })
}

/// A goal target from Python: a 3-vector (position) or a 4x4 transform (pose).
fn target(data: &[Real], shape: &[usize], what: &str) -> PyResult<Target> {
    match shape {
        [3] => Ok(Target::Position(Vec3::new(data[0], data[1], data[2]))),
        [4, 4] => Ok(Target::Pose(iso_from_rows(data, what)?)),
        s => Err(value(format!(
            "{what}: expected a 3-vector (position) or a 4x4 transform (pose), got shape {}",
            shape_str(s)
        ))),
    }
}

/// Worker threads for `threads=`: the global pool (one per core) or a pool of that size.
fn pool(threads: Option<&Bound<'_, PyAny>>) -> PyResult<Option<rayon::ThreadPool>> {
    let Some(t) = threads else { return Ok(None) };
    if t.is_none() {
        return Ok(None);
    }
    let n = arrays::int_in(t, 1, 1024, "threads")? as usize;
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .map(Some)
        .map_err(|e| value(format!("threads: cannot start {n} threads: {e}")))
}

#[pymethods]
impl PyModel {
    /// ik(goals, *, q0=None, base=None, hold="position", method="auto", tol=1e-4,
    ///    rot_tol=1e-4, max_iters=None, time_budget=None, tasks=(), limits=(), prior=None,
    ///    prior_weight=1e-6)
    ///    -> IkResult
    ///
    /// Inverse kinematics. `goals` is a dict {frame name: target}, a target a 3-vector (the
    /// frame's origin to that world point) or a 4x4 homogeneous transform (the frame's pose).
    /// `q0` is the start (default: neutral); `base` the frame held fixed (default
    /// `Model.default_base`), held by its position (its own rotation free, `hold="position"`)
    /// or its whole pose (`hold="pose"`). `method`: "auto" (two-bone, the arm solver or
    /// Levenberg-Marquardt, chosen from the problem), "two-bone", "ccd", "fabrik", "arm", or a
    /// differential step rule: "lm", "dls", "dls-adaptive", "sdls", "pinv", "gn", "jt", "gd".
    /// `tol` [model units] and `rot_tol` [rad] are the convergence tolerances; `max_iters`
    /// defaults to 100 (1000 for jt and gd); `time_budget` [s] stops a solve with status
    /// "timed_out" after that long (default: none). `tasks`: sinew.Posture, sinew.Damping,
    /// sinew.Attach; `limits`: sinew.VelocityLimit (joint limits always hold). `prior`: a
    /// sinew.Prior pulling toward natural poses, with `prior_weight` [m^2 per nat].
    ///
    /// Raises ValueError for bad shapes, NaN, out-of-range options, KeyError (with the nearest
    /// names) for unknown frames. An unreachable target is a status, not an error.
    #[pyo3(signature = (goals, *, q0 = None, base = None, hold = "position", method = "auto",
        tol = 1e-4, rot_tol = 1e-4, max_iters = None, time_budget = None, tasks = None,
        limits = None, prior = None,
        prior_weight = 1e-6))]
    fn ik(
        &self,
        py: Python<'_>,
        goals: &Bound<'_, PyAny>,
        q0: Option<&Bound<'_, PyAny>>,
        base: Option<&str>,
        hold: &str,
        method: &str,
        tol: f64,
        rot_tol: f64,
        max_iters: Option<&Bound<'_, PyAny>>,
        time_budget: Option<f64>,
        tasks: Option<&Bound<'_, PyAny>>,
        limits: Option<&Bound<'_, PyAny>>,
        prior: Option<&Bound<'_, PyAny>>,
        prior_weight: f64,
    ) -> PyResult<IkResult> {
        let goals = goals
            .cast::<PyDict>()
            .map_err(|_| value("goals: expected a dict {frame name: 3-vector or 4x4}"))?;
        let mut list = Vec::new();
        for (k, v) in goals.iter() {
            let name: String = k
                .extract()
                .map_err(|_| value("goals: every key must be a frame name (str)"))?;
            let f = self.frame_id(&name)?;
            let what = format!("goals['{name}']");
            let t = arrays::read(py, &v, &what)?;
            list.push(Goal::new(f, target(&t.data, &t.shape, &what)?));
        }
        let empty = PyList::empty(py);
        let o = Options {
            base,
            hold,
            method,
            tol,
            rot_tol,
            max_iters,
            time_budget,
            tasks: tasks.unwrap_or(empty.as_any()),
            limits: limits.unwrap_or(empty.as_any()),
            prior,
            prior_weight,
        };
        let s = setup(py, self, list, &o)?;
        let q = self.config_or_neutral(py, q0, "q0")?;
        let solved = py
            .detach(|| {
                let mut ws = Workspace::new(&s.model);
                // One cache per model, for `ik` called in a loop (a second thread calling `ik`
                // on the same model meanwhile gets a fresh one).
                let mut kept = self.solvers.try_lock();
                let mut fresh = SolverCache::new();
                let cache = match kept.as_deref_mut() {
                    Ok(c) => c,
                    Err(_) => &mut fresh,
                };
                run(&s, &s.problem, &mut ws, cache, q)
            })
            .map_err(errors::solve)?;
        let r = solved.report;
        Ok(IkResult {
            q: array(py, &[solved.q.len()], solved.q)?.unbind(),
            status: r.status.as_str(),
            position_error: r.position_error,
            orientation_error: r.orientation_error,
            iterations: r.iterations,
            time_us: r.time.as_secs_f64() * 1e6,
            method: solved.method,
        })
    }

    /// ik_batch(frame, targets, *, q0=None, base=None, hold="position", method="auto",
    ///          tol=1e-4, rot_tol=1e-4, max_iters=None, time_budget=None, tasks=(), limits=(),
    ///          prior=None, prior_weight=1e-6, threads=None)
    ///          -> BatchResult
    ///
    /// One goal on `frame` per row of `targets`, (N, 3) positions or (N, 4, 4) poses, solved
    /// in parallel in Rust with the GIL released (other Python threads run meanwhile). `q0` is
    /// one start for every row (nq,) or one per row (N, nq). `threads`: the number of worker
    /// threads, 1..=1024 (default: one per core). Each row is solved exactly as `ik` would
    /// solve it; the options are those of `ik`.
    #[pyo3(signature = (frame, targets, *, q0 = None, base = None, hold = "position",
        method = "auto", tol = 1e-4, rot_tol = 1e-4, max_iters = None, time_budget = None,
        tasks = None, limits = None, prior = None, prior_weight = 1e-6, threads = None))]
    fn ik_batch(
        &self,
        py: Python<'_>,
        frame: &str,
        targets: &Bound<'_, PyAny>,
        q0: Option<&Bound<'_, PyAny>>,
        base: Option<&str>,
        hold: &str,
        method: &str,
        tol: f64,
        rot_tol: f64,
        max_iters: Option<&Bound<'_, PyAny>>,
        time_budget: Option<f64>,
        tasks: Option<&Bound<'_, PyAny>>,
        limits: Option<&Bound<'_, PyAny>>,
        prior: Option<&Bound<'_, PyAny>>,
        prior_weight: f64,
        threads: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<BatchResult> {
        let f = self.frame_id(frame)?;
        let t = arrays::read(py, targets, "targets")?;
        let (n, row) = match t.shape.as_slice() {
            [n, 3] => (*n, 3),
            [n, 4, 4] => (*n, 16),
            s => {
                return Err(value(format!(
                    "targets: expected shape (N, 3) (positions) or (N, 4, 4) (poses), got {}",
                    shape_str(s)
                )));
            }
        };
        let tshape: &[usize] = if row == 3 { &[3] } else { &[4, 4] };
        let list = (0..n)
            .map(|i| {
                target(
                    &t.data[i * row..(i + 1) * row],
                    tshape,
                    &format!("targets[{i}]"),
                )
            })
            .collect::<PyResult<Vec<Target>>>()?;
        let nq = self.model.nq();
        let starts: Vec<Vec<Real>> = match q0 {
            None => vec![self.model.neutral()],
            Some(q) => {
                let a = arrays::read(py, q, "q0")?;
                let rows = match a.shape.as_slice() {
                    [m] if *m == nq => 1,
                    [r, m] if *m == nq && *r == n => n,
                    s => {
                        return Err(value(format!(
                            "q0: expected shape ({nq},) or ({n}, {nq}), got {}",
                            shape_str(s)
                        )));
                    }
                };
                (0..rows)
                    .map(|i| {
                        let mut q = a.data[i * nq..(i + 1) * nq].to_vec();
                        self.model
                            .check_config(&mut q)
                            .map_err(|e| value(format!("q0[{i}]: {e}")))?;
                        Ok(q)
                    })
                    .collect::<PyResult<_>>()?
            }
        };
        let pool = pool(threads)?;
        let empty = PyList::empty(py);
        let o = Options {
            base,
            hold,
            method,
            tol,
            rot_tol,
            max_iters,
            time_budget,
            tasks: tasks.unwrap_or(empty.as_any()),
            limits: limits.unwrap_or(empty.as_any()),
            prior,
            prior_weight,
        };
        // The problem is built on the first target (or a placeholder that no row uses when
        // there are none) and each row sets its own.
        let first = list
            .first()
            .copied()
            .unwrap_or(Target::Position(Vec3::zeros()));
        let s = setup(py, self, vec![Goal::new(f, first)], &o)?;
        let results: Vec<Result<Solved, SolveError>> = py.detach(|| {
            let work = || {
                // A few pieces per worker: each piece makes its solvers once (the arm's closed
                // form costs about a hundred solves' time to prepare).
                let piece = list.len().div_ceil(4 * rayon::current_num_threads()).max(1);
                list.par_iter()
                    .enumerate()
                    .with_min_len(piece)
                    .map_init(
                        || {
                            (
                                s.problem.clone(),
                                Workspace::new(&s.model),
                                SolverCache::new(),
                            )
                        },
                        |(problem, ws, cache), (i, t)| {
                            problem.set_target(0, *t)?;
                            let q = starts[if starts.len() == 1 { 0 } else { i }].clone();
                            run(&s, problem, ws, cache, q)
                        },
                    )
                    .collect()
            };
            match &pool {
                Some(p) => p.install(work),
                None => work(),
            }
        });
        let mut q = Vec::with_capacity(n * nq);
        let (mut status, mut conv, mut pe, mut oe, mut it, mut us, mut meth) = (
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
        );
        for (i, r) in results.into_iter().enumerate() {
            let r = r.map_err(|e| value(format!("targets[{i}]: {e}")))?;
            q.extend_from_slice(&r.q);
            status.push(r.report.status.as_str());
            conv.push(r.report.status == Status::Converged);
            pe.push(r.report.position_error);
            oe.push(r.report.orientation_error);
            it.push(r.report.iterations as i64);
            us.push(r.report.time.as_secs_f64() * 1e6);
            meth.push(r.method);
        }
        let np = py.import("numpy")?;
        let strings = |v: Vec<&'static str>| -> PyResult<Py<PyAny>> {
            Ok(np.call_method1("array", (v, "U"))?.unbind())
        };
        Ok(BatchResult {
            q: array(py, &[n, nq], q)?.into_any().unbind(),
            status: strings(status)?,
            converged: np.call_method1("array", (conv, "bool"))?.unbind(),
            position_error: array(py, &[n], pe)?.into_any().unbind(),
            orientation_error: array(py, &[n], oe)?.into_any().unbind(),
            iterations: np.call_method1("array", (it, "int64"))?.unbind(),
            time_us: array(py, &[n], us)?.into_any().unbind(),
            method: strings(meth)?,
        })
    }
}
