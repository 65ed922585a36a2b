//! `sinew bench analytic [MODEL] [--base B --tip T] [--targets FILE.csv] [--free JOINT[=VALUE]]`:
//! the closed-form solver on an arm's target set: solutions per target, and the time of one
//! solve that finds them all.
//!
//! Each target is solved `--repeat` times in a row and the time divided (a solve is shorter
//! than the clock's resolution allows timing one by one); median and mean are over the targets.
//! After the clock every solution is checked by the model's generic forward kinematics
//! (`kinematics::forward_kinematics`), and, when the file has the configuration that made each
//! target (columns `q0..`), whether it is among the solutions.

use super::{ARMS, ArmTarget, parse_targets};
use crate::cmd::solve_all::{FreeArg, parse_free};
use crate::output::{tidy, tidy_us};
use crate::{CliError, CmdResult, Outcome};
use sinew::io::urdf::{UrdfOptions, parse_urdf};
use sinew::kinematics::serial::SerialChain;
use sinew::kinematics::{Workspace, forward_kinematics};
use sinew::math::Real;
use sinew::model::{Chain, Model};
use sinew::solver::closed_form::{ClosedForm, Solutions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(clap::Args, Debug)]
pub struct AnalyticArgs {
    /// The robot: a .urdf file, or a built-in arm (ur5, iiwa, panda) [default: ur5].
    #[arg(value_name = "MODEL", default_value = "ur5")]
    model: String,
    /// The chain's base link [default for a built-in arm: its own].
    #[arg(long)]
    base: Option<String>,
    /// The chain's tip link [default for a built-in arm: its own].
    #[arg(long)]
    tip: Option<String>,
    /// Target file: columns px,py,pz, qx,qy,qz,qw (tip pose in the base frame), qstart0..,
    /// and optionally q0.. (the configuration that made it) [default for a built-in arm: its
    /// set in data/bench].
    #[arg(long)]
    targets: Option<PathBuf>,
    /// For a 7-joint arm: the joint held, at VALUE [rad], or without a value at each target's
    /// own value (its `q` column) [default: the first joint whose holding leaves a solved arm];
    /// `swivel` (`swivel=VALUE`) for the elbow's swivel angle of an arm with a spherical
    /// shoulder and wrist (the iiwa).
    #[arg(long, value_name = "JOINT[=VALUE]", allow_hyphen_values = true, value_parser = parse_free)]
    free: Option<FreeArg>,
    /// Solves per target, timed together, 1 to 100000.
    #[arg(long, default_value_t = 200, allow_negative_numbers = true,
          value_parser = |s: &str| crate::options::whole(s, 1, 100_000).map(|n| n as usize))]
    repeat: usize,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

/// The solutions of one target: how many, within the limits, and whether the configuration
/// that made it is among them.
struct Found {
    count: usize,
    within: usize,
    has_own: Option<bool>,
    bad: usize,
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    match v.len() {
        0 => 0.0,
        n if n % 2 == 0 => 0.5 * (v[n / 2 - 1] + v[n / 2]),
        n => v[n / 2],
    }
}

/// Runs `sinew bench analytic`.
pub fn run(a: AnalyticArgs, out: &mut dyn Write) -> CmdResult {
    let builtin = ARMS
        .iter()
        .find(|x| crate::models::is_builtin_name(&a.model, x.0));
    let (model, base, tip, text, label): (Model, String, String, String, String) = match builtin {
        Some(&(name, urdf, base, tip, csv)) => {
            let model = parse_urdf(urdf, &UrdfOptions::default())
                .map_err(|e| CliError::other(format!("built-in {name}: {e}")))?
                .model;
            let text = match &a.targets {
                Some(p) => crate::files::read_text(p, "--targets")?,
                None => csv.to_string(),
            };
            (
                model,
                a.base.clone().unwrap_or_else(|| base.to_string()),
                a.tip.clone().unwrap_or_else(|| tip.to_string()),
                text,
                name.to_string(),
            )
        }
        None => {
            let xml = crate::files::read_text(Path::new(&a.model), "the robot")?;
            let model = parse_urdf(&xml, &UrdfOptions::default())
                .map_err(|e| CliError::input(format!("{}: {e}", a.model)))?
                .model;
            let (Some(base), Some(tip), Some(t)) = (&a.base, &a.tip, &a.targets) else {
                return Err(CliError::input(
                    "bench analytic with a URDF file needs --base, --tip and --targets",
                ));
            };
            let text = crate::files::read_text(t, "--targets")?;
            (model, base.clone(), tip.clone(), text, a.model.clone())
        }
    };
    let chain = Chain::by_name(&model, &base, &tip).map_err(|e| CliError::input(e.to_string()))?;
    let serial = SerialChain::new(&model, &chain).map_err(|e| CliError::input(e.to_string()))?;
    let n = serial.dof();
    let targets = parse_targets(&text, n, "--targets")?;
    if targets.is_empty() {
        return Err(CliError::input("the target file has no rows"));
    }
    // The held joint of a 7R arm and where its value comes from.
    // `--free swivel[=VALUE]`: the elbow's swivel angle (index 7 stands for it).
    let held: Option<(usize, Option<Real>)> = match (&a.free, n) {
        (Some(f), 7) if crate::cmd::solve_all::names_swivel(&model, &serial, &f.joint) => {
            Some((7, f.value))
        }
        (Some(f), 7) => {
            let k = (0..7)
                .find(|&k| {
                    serial
                        .joint(k)
                        .ok()
                        .and_then(|id| model.joint(id).ok())
                        .is_some_and(|j| j.name == f.joint)
                })
                .ok_or_else(|| {
                    CliError::input(format!("--free {}: not one of the chain's joints", f.joint))
                })?;
            Some((k, f.value))
        }
        (Some(f), _) => {
            return Err(CliError::input(format!(
                "--free {}: the chain has {n} joints; a free joint is held on a chain of 7",
                f.joint
            )));
        }
        (None, 7) => Some((
            (0..7)
                .find(|&k| ClosedForm::with_free(&serial, k).is_ok())
                .ok_or_else(|| {
                    CliError::input(
                        "holding no single joint of this 7-joint chain leaves a 6R arm of a solved geometry",
                    )
                })?,
            None,
        )),
        (None, _) => None,
    };
    let ik = match held {
        Some((7, _)) => ClosedForm::with_swivel(&serial),
        Some((k, _)) => ClosedForm::with_free(&serial, k),
        None => ClosedForm::new(&serial),
    }
    .map_err(|e| CliError::input(e.to_string()))?;
    let value_of = |t: &ArmTarget| -> Result<Real, CliError> {
        match held {
            Some((_, Some(v))) => Ok(v),
            Some((7, None)) => t
                .q
                .as_ref()
                .and_then(|q| ik.swivel_of(q))
                .ok_or_else(|| {
                    CliError::input(
                        "the target file has no q columns: give the swivel angle as --free swivel=VALUE",
                    )
                }),
            Some((k, None)) => t.q.as_ref().map(|q| q[k]).ok_or_else(|| {
                CliError::input(
                    "the target file has no q columns: give the held joint's value as --free JOINT=VALUE",
                )
            }),
            None => Ok(0.0),
        }
    };

    let mut times = Vec::with_capacity(targets.len());
    let mut found = Vec::with_capacity(targets.len());
    let mut sols = Solutions::default();
    let mut ws = Workspace::new(&model);
    let mut q = model.neutral();
    for t in &targets {
        let v = value_of(t)?;
        let clock = Instant::now();
        for _ in 0..a.repeat {
            ik.solve_at(std::hint::black_box(&t.pose), v, None, &mut sols)
                .map_err(|e| CliError::other(e.to_string()))?;
            std::hint::black_box(&sols);
        }
        times.push(clock.elapsed().as_secs_f64() * 1e6 / a.repeat as f64);
        // The check, after the clock: generic forward kinematics of every solution.
        let mut bad = 0;
        for s in sols.as_slice() {
            serial.scatter(&s.q[..n], &mut q)?;
            forward_kinematics(&model, &q, &mut ws)?;
            let x = ws.frame_pose(&model, chain.base)?.inverse()
                * ws.frame_pose(&model, chain.effector)?;
            let dp = (x.translation.vector - t.pose.translation.vector).norm();
            let da = x.rotation.angle_to(&t.pose.rotation);
            bad += usize::from(!(dp <= 1e-9 && da <= 1e-9));
        }
        let has_own = t.q.as_ref().map(|own| {
            sols.as_slice().iter().any(|s| {
                (0..n).all(|k| {
                    let d = (s.q[k] - own[k]).rem_euclid(std::f64::consts::TAU);
                    d.min(std::f64::consts::TAU - d) <= 1e-6
                })
            })
        });
        found.push(Found {
            count: sols.len(),
            within: sols.as_slice().iter().filter(|s| s.within_limits).count(),
            has_own,
            bad,
        });
    }
    let m = targets.len() as f64;
    let mean_us = times.iter().sum::<f64>() / m;
    let median_us = median(&mut times);
    let solutions_mean = found.iter().map(|f| f.count).sum::<usize>() as f64 / m;
    let within_mean = found.iter().map(|f| f.within).sum::<usize>() as f64 / m;
    let reached_pct = 100.0 * found.iter().filter(|f| f.count > 0).count() as f64 / m;
    let bad: usize = found.iter().map(|f| f.bad).sum();
    let own: Vec<bool> = found.iter().filter_map(|f| f.has_own).collect();
    let own_pct = (!own.is_empty())
        .then(|| 100.0 * own.iter().filter(|&&x| x).count() as f64 / own.len() as f64);
    let mut histogram = [0usize; 9];
    for f in &found {
        histogram[f.count.min(8)] += 1;
    }
    let free_name = match held {
        Some((7, _)) => Some(crate::cmd::solve_all::SWIVEL.to_string()),
        Some((k, _)) => Some(model.joint(serial.joint(k)?)?.name.clone()),
        None => None,
    };
    if a.json {
        let j = serde_json::json!({
            "model": label, "base": base, "tip": tip,
            "geometry": ik.method(),
            "free": free_name,
            "targets": targets.len(),
            "repeat": a.repeat,
            "median_us": tidy_us(median_us), "mean_us": tidy_us(mean_us),
            "solutions_mean": tidy(solutions_mean, 3),
            "within_limits_mean": tidy(within_mean, 3),
            "solutions_histogram": histogram,
            "reached_pct": tidy(reached_pct, 3),
            "target_configuration_found_pct": own_pct.map(|p| tidy(p, 3)),
            "bad_solutions": bad,
            "newton_refined": ik.refines(),
        });
        writeln!(out, "{j}")?;
    } else {
        writeln!(
            out,
            "{label} {base} -> {tip}: {} targets, closed form ({}{}){}",
            targets.len(),
            ik.method(),
            if ik.refines() {
                ", refined by Newton steps"
            } else {
                ""
            },
            free_name.map(|f| format!(", {f} held")).unwrap_or_default()
        )?;
        writeln!(
            out,
            "median {median_us:.3} µs  mean {mean_us:.3} µs per solve (all solutions; {} solves per target timed together)",
            a.repeat
        )?;
        writeln!(
            out,
            "solutions per target: mean {solutions_mean:.2} ({within_mean:.2} within the limits); targets with 0..8: {histogram:?}"
        )?;
        write!(
            out,
            "checked by forward kinematics: {bad} solutions off the target by more than 1e-9"
        )?;
        match own_pct {
            Some(p) => writeln!(out, "; the target's own configuration found for {p:.1} %")?,
            None => writeln!(out)?,
        }
    }
    Ok(Outcome::Done)
}
