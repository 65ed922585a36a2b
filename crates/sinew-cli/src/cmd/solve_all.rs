//! `sinew solve MODEL --goal F=... --orient F=... --all-solutions [--free JOINT[=VALUE]]`: every
//! closed-form solution of a 6R arm, or of a 7R arm with one joint held (at a value, or swept
//! over its limits).

use crate::models::Loaded;
use crate::output::JointValues;
use crate::output::{fmt_err, fmt_us, table_name, tidy_us, write_json};
use crate::{CliError, CmdResult, Outcome};
use serde::Serialize;
use sinew::kinematics::serial::SerialChain;
use sinew::kinematics::{KinematicsError, Workspace, forward_kinematics};
use sinew::math::{Iso3, Real};
use sinew::model::BaseHold;
use sinew::model::Model;
use sinew::solver::closed_form::{ClosedForm, Solution, Solutions};
use sinew::solver::{Problem, SolveOptions};
use sinew::task::goal::Goal;
use sinew::task::goal::Target;
use std::io::Write;
use std::time::Instant;

/// Values of the free joint a sweep tries, spread evenly over its limits.
pub const SWEEP_STEPS: usize = 72;

/// The `--free` name of the elbow's swivel angle (of a 7-joint arm with a spherical shoulder
/// and a spherical wrist), unless the chain has a joint of that name.
pub const SWIVEL: &str = "swivel";

/// True when `--free NAME` means the swivel angle: NAME is [`SWIVEL`] and no joint of the chain
/// is named so.
pub fn names_swivel(model: &Model, serial: &SerialChain, name: &str) -> bool {
    name == SWIVEL
        && !(0..serial.dof()).any(|k| {
            serial
                .joint(k)
                .ok()
                .and_then(|id| model.joint(id).ok())
                .is_some_and(|j| j.name == name)
        })
}

/// The names of a serial chain's joints, in chain order.
pub fn serial_joint_names(
    model: &Model,
    serial: &SerialChain,
) -> Result<Vec<String>, sinew::model::ModelError> {
    (0..serial.dof())
        .filter_map(|k| serial.joint(k).ok())
        .map(|id| Ok(model.joint(id)?.name.clone()))
        .collect()
}

/// A `--free JOINT[=VALUE]` argument.
#[derive(Clone, Debug, PartialEq)]
pub struct FreeArg {
    /// The joint held.
    pub joint: String,
    /// Its value [rad]; `None` sweeps it over its limits.
    pub value: Option<Real>,
}

/// Parses `JOINT` or `JOINT=VALUE`.
pub fn parse_free(s: &str) -> Result<FreeArg, String> {
    let (joint, value) = match s.rsplit_once('=') {
        Some((j, v)) => {
            let x: Real = v
                .trim()
                .parse()
                .map_err(|_| format!("the value after '=' is '{v}', which is not a number"))?;
            if !x.is_finite() || x.abs() > 1e3 {
                return Err(format!(
                    "the value '{v}' must be a finite angle of at most 1000 rad in magnitude"
                ));
            }
            (j.trim(), Some(x))
        }
        None => (s.trim(), None),
    };
    if joint.is_empty() {
        return Err("expected JOINT or JOINT=VALUE: the joint name is empty".to_string());
    }
    Ok(FreeArg {
        joint: joint.to_string(),
        value,
    })
}

/// The free joint of the JSON output.
#[derive(Serialize, Debug)]
struct FreeJson {
    joint: String,
    /// The value it was held at.
    #[serde(skip_serializing_if = "Option::is_none")]
    value: Option<Real>,
    /// The range swept, and the number of values tried.
    #[serde(skip_serializing_if = "Option::is_none")]
    sweep: Option<[Real; 2]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    steps: Option<usize>,
}

#[derive(Serialize, Debug)]
struct SolutionJson {
    joint_values: JointValues,
    within_limits: bool,
    singular: bool,
    /// The elbow's swivel angle [rad], with `--free swivel`.
    #[serde(skip_serializing_if = "Option::is_none")]
    swivel: Option<Real>,
    position_error: Real,
    orientation_error_rad: Real,
}

#[derive(Serialize, Debug)]
struct AllJson {
    status: &'static str,
    method: &'static str,
    geometry: &'static str,
    base: String,
    tip: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    free: Option<FreeJson>,
    count: usize,
    within_limits: usize,
    time_us: Real,
    solutions: Vec<SolutionJson>,
}

/// What `solve --all-solutions` needs from the command line (the other solve flags were checked
/// by clap to be absent).
pub struct Request<'a> {
    /// The goals, merged per frame (`--goal` and `--orient`).
    pub goals: Vec<Goal>,
    /// `--base`, or the model's default base.
    pub base: Option<&'a str>,
    /// `--hold-base`.
    pub hold: BaseHold,
    /// `--free`.
    pub free: Option<&'a FreeArg>,
    /// `--json`.
    pub json: bool,
}

/// Runs `solve --all-solutions`.
pub fn run(args: &Request, loaded: &Loaded, q0: &[Real], out: &mut dyn Write) -> CmdResult {
    let model = loaded.model();
    let goals = &args.goals;
    let [goal] = goals.as_slice() else {
        return Err(CliError::input(format!(
            "--all-solutions takes one pose goal (a --goal and an --orient on the same frame); got {} goals",
            goals.len()
        )));
    };
    let Target::Pose(world_target) = goal.target else {
        return Err(CliError::input(
            "--all-solutions needs a pose goal: a --goal and an --orient on the same frame",
        ));
    };
    let base = match args.base {
        Some(name) => model
            .frame(name)
            .map_err(|e| CliError::input(format!("--base {name}: {e}")))?,
        None => loaded.default_base(),
    };
    let problem = Problem::with_base_hold(
        model,
        base,
        goals.clone(),
        SolveOptions::default(),
        args.hold,
    )
    .map_err(crate::cmd::method::solve_error)?;
    let chain = &problem.chains()[0];
    let serial = SerialChain::new(model, chain)
        .map_err(|e| CliError::input(format!("--all-solutions: {e}")))?;
    let names = serial_joint_names(model, &serial)?;
    // Index 7 stands for the elbow's swivel angle (`--free swivel[=VALUE]`).
    let free = match (args.free, serial.dof()) {
        (Some(f), 7) if names_swivel(model, &serial, &f.joint) => Some((7, f.value)),
        (Some(f), 7) => {
            let k = (0..7).find(|&k| names[k] == f.joint).ok_or_else(|| {
                CliError::input(format!(
                    "--free {}: not one of the chain's joints ({})",
                    f.joint,
                    names.join(", ")
                ))
            })?;
            Some((k, f.value))
        }
        (Some(f), n) => {
            return Err(CliError::input(format!(
                "--free {}: the chain has {n} joints; a free joint is held on a chain of 7",
                f.joint
            )));
        }
        (None, 7) => {
            // The first joint whose holding leaves a solved 6R arm, swept.
            let k = (0..7)
                .find(|&k| ClosedForm::with_free(&serial, k).is_ok())
                .ok_or_else(|| {
                    CliError::input(
                        "--all-solutions: holding no single joint of this 7-joint chain leaves a 6R arm of a solved geometry",
                    )
                })?;
            Some((k, None))
        }
        (None, _) => None,
    };
    let ik = match free {
        Some((7, _)) => ClosedForm::with_swivel(&serial),
        Some((k, _)) => ClosedForm::with_free(&serial, k),
        None => ClosedForm::new(&serial),
    }
    .map_err(|e| CliError::input(format!("--all-solutions: {e}")))?;

    let mut ws = Workspace::new(model);
    forward_kinematics(model, q0, &mut ws)?;
    let world_from_base = ws.frame_pose(model, chain.base)?;
    let target = world_from_base.inverse() * world_target;
    let mut hint = [0.0; 7];
    serial.gather(q0, &mut hint[..serial.dof()])?;

    let free_name = |k: usize| {
        if k == 7 {
            SWIVEL.to_string()
        } else {
            names[k].clone()
        }
    };
    let clock = Instant::now();
    let mut list: Vec<Solution> = Vec::new();
    let mut sols = Solutions::default();
    let mut free_json = None;
    match free {
        None => {
            ik.solve(&target, Some(&hint[..6]), &mut sols)
                .map_err(|e| CliError::input(format!("--all-solutions: {e}")))?;
            list.extend_from_slice(sols.as_slice());
        }
        Some((k, Some(v))) => {
            ik.solve_at(&target, v, Some(&hint[..7]), &mut sols)
                .map_err(|e| CliError::input(format!("--all-solutions: {e}")))?;
            list.extend_from_slice(sols.as_slice());
            free_json = Some(FreeJson {
                joint: free_name(k),
                value: Some(v),
                sweep: None,
                steps: None,
            });
        }
        Some((k, None)) => {
            let mut swept = Vec::new();
            ik.sweep_values(&target, SWEEP_STEPS, &mut swept);
            list.extend(swept.iter().map(|x| x.1));
            let (lo, hi) = if k == 7 {
                (-std::f64::consts::PI, std::f64::consts::PI)
            } else {
                serial.limits(k)?
            };
            let (lo, hi) = if lo.is_finite() && hi.is_finite() {
                (lo, hi)
            } else {
                (-std::f64::consts::PI, std::f64::consts::PI)
            };
            free_json = Some(FreeJson {
                joint: free_name(k),
                value: None,
                sweep: Some([lo, hi]),
                steps: Some(SWEEP_STEPS),
            });
        }
    }
    let time_us = tidy_us(clock.elapsed().as_secs_f64() * 1e6);
    // The chooser's order: within the limits first, then nearest the start configuration.
    let n = serial.dof();
    let dist = |s: &Solution| -> Real { (0..n).map(|k| (s.q[k] - hint[k]).powi(2)).sum() };
    list.sort_by(|a, b| {
        b.within_limits
            .cmp(&a.within_limits)
            .then(dist(a).total_cmp(&dist(b)))
    });

    let mut out_list = Vec::with_capacity(list.len());
    let mut q = q0.to_vec();
    for s in &list {
        serial.scatter(&s.q[..n], &mut q)?;
        forward_kinematics(model, &q, &mut ws)?;
        let reached = ws.frame_pose(model, chain.effector)?;
        out_list.push(SolutionJson {
            joint_values: JointValues(model.joint_values(&q).map_err(KinematicsError::from)?),
            within_limits: s.within_limits,
            singular: s.singular,
            swivel: ik.swivel_of(&s.q[..n]),
            position_error: (reached.translation.vector - world_target.translation.vector).norm(),
            orientation_error_rad: reached.rotation.angle_to(&world_target.rotation),
        });
    }
    let within = list.iter().filter(|s| s.within_limits).count();
    let status = if list.is_empty() {
        "unreachable"
    } else {
        "converged"
    };
    let report = AllJson {
        status,
        method: "closed-form",
        geometry: match free {
            Some((_, Some(v))) => ik.method_at(v),
            _ => ik.method(),
        },
        base: model.frame_info(chain.base)?.name.clone(),
        tip: model.frame_info(chain.effector)?.name.clone(),
        free: free_json,
        count: list.len(),
        within_limits: within,
        time_us,
        solutions: out_list,
    };
    if args.json {
        write_json(out, &report)?;
    } else {
        write_table(out, model, &serial, &report, &list, &target)?;
    }
    if list.is_empty() {
        let _ = writeln!(
            std::io::stderr(),
            "sinew: the pose is out of reach: no closed-form solution"
        );
        return Ok(Outcome::Unreachable);
    }
    Ok(Outcome::Done)
}

fn write_table(
    out: &mut dyn Write,
    model: &Model,
    serial: &SerialChain,
    r: &AllJson,
    list: &[Solution],
    _target: &Iso3,
) -> Result<(), CliError> {
    writeln!(out, "status      {}", r.status)?;
    writeln!(out, "method      closed-form ({})", r.geometry)?;
    writeln!(out, "base        {}", r.base)?;
    writeln!(out, "tip         {}", r.tip)?;
    if let Some(f) = &r.free {
        match (f.value, f.sweep) {
            (Some(v), _) => writeln!(
                out,
                "free        {} held at {:.4} deg",
                table_name(&f.joint),
                v.to_degrees()
            )?,
            (None, Some([lo, hi])) => writeln!(
                out,
                "free        {} swept over {:.1} .. {:.1} deg in {} values (solutions within the limits only)",
                table_name(&f.joint),
                lo.to_degrees(),
                hi.to_degrees(),
                SWEEP_STEPS
            )?,
            _ => {}
        }
    }
    writeln!(
        out,
        "solutions   {} ({} within the limits)",
        r.count, r.within_limits
    )?;
    writeln!(out, "time        {}", fmt_us(r.time_us))?;
    if list.is_empty() {
        return Ok(());
    }
    let n = serial.dof();
    let names: Vec<String> = serial_joint_names(model, serial)?
        .iter()
        .map(|name| table_name(name).into_owned())
        .collect();
    writeln!(
        out,
        "joint values [deg], within the limits first, nearest the start first:"
    )?;
    write!(out, "{:>3}  {:>6}", "#", "limits")?;
    for name in &names {
        write!(out, "  {name:>10}")?;
    }
    writeln!(out, "  {:>9}", "error")?;
    for (i, (s, j)) in list.iter().zip(&r.solutions).enumerate() {
        write!(
            out,
            "{:>3}  {:>6}",
            i + 1,
            if s.within_limits { "in" } else { "out" }
        )?;
        for k in 0..n {
            write!(out, "  {:>10.4}", s.q[k].to_degrees())?;
        }
        let e = j.position_error.max(j.orientation_error_rad);
        writeln!(
            out,
            "  {:>9}{}",
            fmt_err(e),
            if s.singular { "  singular" } else { "" }
        )?;
    }
    Ok(())
}
