//! `sinew.retarget`: a clip retargeted onto a robot or another character, as the arrays of the
//! retarget NPZ (`sinew retarget ... -o x.npz`).

use crate::arrays::array;
use crate::clip::PyClip;
use crate::errors::{self, value};
use crate::model::path_arg;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use sinew::humanoid::HumanoidMap;
use sinew::retarget::{RetargetOptions, Source, Target, TargetFormat, TargetLoad, output};
use std::path::Path;

/// The target `to` names: a built-in (`g1`, `humanoid`) or a `.urdf` / `.bvh` file (a path that
/// exists wins over a built-in name).
fn target(to: &str, map: Option<&str>, floating_base: bool) -> PyResult<Target> {
    let bad = |e: sinew::retarget::RetargetError| value(format!("to={to}: {e}"));
    if let Some(b) = sinew::io::builtin::resolve(to) {
        return Target::from_builtin(b, map).map_err(bad);
    }
    let path = Path::new(to);
    errors::require_exists(path)?;
    let ext = path.extension().map(|e| e.to_string_lossy().into_owned());
    let format = ext
        .as_deref()
        .and_then(TargetFormat::of_extension)
        .ok_or_else(|| value(format!("to={to}: not a .urdf or .bvh file")))?;
    let text =
        sinew::io::read_text(path, sinew::io::DEFAULT_MAX_FILE_SIZE).map_err(errors::file)?;
    let opts = TargetLoad {
        label: to,
        map_json: map,
        floating_base,
        ..TargetLoad::default()
    };
    Target::from_document(&text, format, &opts).map_err(bad)
}

/// retarget(clip, to, *, scale=None, ground=0.0, fps=None, map=None, floating_base=False)
///     -> dict
///
/// Retargets `clip` (a sinew.Clip of a humanoid character) onto `to`: a built-in robot or
/// character ("g1", "humanoid") or a .urdf / .bvh file, exactly as `sinew retarget` does (the
/// pelvis and feet first, then hands, elbows, knees, head and torso; joint and velocity limits
/// hard; planted feet held flat on the ground). `scale` replaces the measured per-part scale by
/// one factor; `ground` is the ground's height [m]; `fps` resamples; `map` is a mapping file's
/// JSON text overriding the target's detected key bodies; `floating_base` adds a free root to a
/// URDF file whose root link is fixed.
///
/// Returns the arrays of the retarget NPZ: `fps`, `root_pos` (N, 3), `root_rot` (N, 4, x y z
/// w), `dof_pos` (N, ndof), `joint_names`, `body_names`, `body_pos` (N, bodies, 3), and `q`
/// (N, nq): the target model's configurations. The solve runs with the GIL released.
#[pyfunction]
#[pyo3(signature = (clip, to, *, scale = None, ground = 0.0, fps = None, map = None,
    floating_base = false))]
pub fn retarget<'py>(
    py: Python<'py>,
    clip: &Bound<'py, PyClip>,
    to: &Bound<'py, PyAny>,
    scale: Option<f64>,
    ground: f64,
    fps: Option<f64>,
    map: Option<&str>,
    floating_base: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let to = path_arg(to)?;
    let c = clip.get();
    let (model, source_clip) = (c.bvh_model(), c.current_clip());
    let hm = HumanoidMap::detect(model).map_err(|e| value(format!("clip: {e}")))?;
    let target = target(&to, map, floating_base)?;
    let opts = RetargetOptions {
        scale,
        ground,
        fps,
        ..RetargetOptions::default()
    };
    opts.validate().map_err(|e| value(e.to_string()))?;
    let out = py
        .detach(|| {
            sinew::retarget::retarget(
                Source {
                    model,
                    clip: &source_clip,
                    map: &hm,
                },
                &target,
                &opts,
            )
        })
        .map_err(|e| value(format!("retarget onto {to}: {e}")))?;
    let a = output::arrays(&target, &out.frames, out.fps).map_err(|e| value(e.to_string()))?;
    let n = a.frames;
    let d = PyDict::new(py);
    d.set_item("fps", a.fps)?;
    d.set_item("root_pos", array(py, &[n, 3], a.root_pos)?)?;
    d.set_item("root_rot", array(py, &[n, 4], a.root_rot)?)?;
    d.set_item("dof_pos", array(py, &[n, a.joint_names.len()], a.dof_pos)?)?;
    d.set_item(
        "body_pos",
        array(py, &[n, a.body_names.len(), 3], a.body_pos)?,
    )?;
    d.set_item("joint_names", a.joint_names)?;
    d.set_item("body_names", a.body_names)?;
    let nq = target.model.nq();
    let q: Vec<f64> = out.frames.iter().flatten().copied().collect();
    d.set_item("q", array(py, &[n, nq], q)?)?;
    Ok(d)
}
