//! `sinew bench retarget`: frames per second of the retarget's solve (both passes), the G1 with every
//! constraint on (strict priorities, configuration and velocity limits, damping, feet held and
//! kept above the ground), on one thread and on two.

use crate::{CliError, CmdResult, Outcome};
use rayon::prelude::*;
use sinew::humanoid::HumanoidMap;
use sinew::io::bvh::{BvhOptions, from_text};
use sinew::math::Real;
use sinew::retarget::mapping::BodyMap;
use sinew::retarget::plan::Plan;
use sinew::retarget::solve::FrameSolver;
use sinew::retarget::{RetargetOptions, Target};
use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `sinew bench retarget`.
#[derive(clap::Args, Debug)]
pub struct RetargetArgs {
    /// The source clip [default: the GAMES-105 walk, the built-in `humanoid`].
    #[arg(long, value_name = "FILE")]
    clip: Option<PathBuf>,
    /// Timed runs per thread count (the median is reported), 1 to 1000.
    #[arg(long, default_value_t = 7, value_parser = |s: &str| crate::options::whole(s, 1, 1000).map(|v| v as usize))]
    runs: usize,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

fn median(v: &mut [Real]) -> Real {
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Runs `sinew bench retarget`.
pub fn run(a: RetargetArgs, out: &mut dyn Write) -> CmdResult {
    let (text, label) = match &a.clip {
        Some(p) => (
            crate::files::read_text(p, "--clip")?,
            p.display().to_string(),
        ),
        None => (
            sinew::io::builtin::humanoid_bvh().to_string(),
            "games105_walk60 (built-in humanoid)".to_string(),
        ),
    };
    let bvh = from_text(&text, "clip", &BvhOptions::default())
        .map_err(|e| crate::files::load_error("--clip", &e))?;
    let hm = HumanoidMap::detect(&bvh.model)
        .map_err(|e| CliError::input(format!("--clip: no recognisable humanoid: {e}")))?;
    let g1 = sinew::io::builtin::builtin("g1").expect("g1 is built in");
    let target =
        Target::from_urdf(g1.text, None).map_err(|e| CliError::other(format!("g1: {e}")))?;
    let opts = RetargetOptions::default();
    let src = BodyMap::from_humanoid(&bvh.model, &hm)
        .and_then(|m| m.check("clip").map(|_| m))
        .map_err(|e| CliError::input(e.to_string()))?;
    let plan = Plan::new(&bvh.model, &hm, &src, &bvh.clip, &target, &opts)
        .map_err(|e| CliError::input(e.to_string()))?;
    let fps = 1.0 / bvh.clip.frame_time.max(1e-9);
    // One timed solve of the clip (the solver built and the plan made before the clock): every
    // frame, then the frames the second pass solves again; the frames per second and the
    // iterations per frame.
    let pass = || -> Result<(Real, Real), CliError> {
        let mut solver = FrameSolver::new(&target, &plan, &opts, fps)
            .map_err(|e| CliError::other(e.to_string()))?;
        let t = Instant::now();
        let frames = solver
            .run(&plan)
            .map_err(|e| CliError::other(e.to_string()))?;
        let secs = t.elapsed().as_secs_f64().max(1e-12);
        std::hint::black_box(frames);
        Ok((
            plan.n as Real / secs,
            solver.total_iterations as Real / plan.n as Real,
        ))
    };
    pass()?; // warm-up
    let mut rows = Vec::new();
    for threads in [1usize, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| CliError::other(format!("cannot start {threads} threads: {e}")))?;
        let mut rates = Vec::with_capacity(a.runs);
        let mut iters = 0.0;
        for _ in 0..a.runs {
            let t = Instant::now();
            let res: Vec<Result<(Real, Real), CliError>> =
                pool.install(|| (0..threads).into_par_iter().map(|_| pass()).collect());
            let secs = t.elapsed().as_secs_f64().max(1e-12);
            for r in res {
                iters = r?.1;
            }
            rates.push((threads * plan.n) as Real / secs);
        }
        let (lo, hi) = (
            rates.iter().cloned().fold(Real::INFINITY, Real::min),
            rates.iter().cloned().fold(0.0, Real::max),
        );
        rows.push((threads, median(&mut rates), lo, hi, iters));
    }
    if a.json {
        let v = serde_json::json!({
            "target": target.model.name(),
            "clip": label,
            "frames": plan.n,
            "runs": a.runs,
            "threads": rows.iter().map(|r| serde_json::json!({
                "threads": r.0, "frames_per_second_median": r.1,
                "frames_per_second_min": r.2, "frames_per_second_max": r.3,
                "iterations_per_frame": r.4,
            })).collect::<Vec<_>>(),
        });
        crate::output::write_json(out, &v)?;
    } else {
        writeln!(
            out,
            "retarget {label} ({} frames) onto {}: per-frame loop, every constraint on, median of {} runs",
            plan.n,
            target.model.name(),
            a.runs
        )?;
        for r in &rows {
            writeln!(
                out,
                "  {} thread{}: {:.0} frames/s (min {:.0}, max {:.0}), {:.1} solver iterations per frame",
                r.0,
                if r.0 == 1 { "" } else { "s" },
                r.1,
                r.2,
                r.3,
                r.4
            )?;
        }
    }
    Ok(Outcome::Done)
}
