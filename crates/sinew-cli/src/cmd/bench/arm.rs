//! The robot-arm section and `sinew bench arm`: the built-in arms and their target sets, the
//! protocol's success check, and the runs of the arm solver and of generic solvers on an arm.

use super::*;

pub(super) const PANDA: &str = include_str!("../../../../../data/urdf/franka_panda.urdf");
pub(super) const UR5: &str = include_str!("../../../../../data/urdf/ur5.urdf");
pub(super) const IIWA: &str = include_str!("../../../../../data/urdf/kuka_iiwa14.urdf");
pub(super) const PANDA_CSV: &str = include_str!("../../../../../data/bench/panda.csv");
pub(super) const UR5_CSV: &str = include_str!("../../../../../data/bench/ur5.csv");
pub(super) const IIWA_CSV: &str = include_str!("../../../../../data/bench/iiwa.csv");
pub(super) const HUMANOID: &str = include_str!("../../../../../data/bvh/games105_walk60.bvh");

/// The built-in arms: name, URDF, base, tip, target set.
pub(crate) const ARMS: [(&str, &str, &str, &str, &str); 3] = [
    ("panda", PANDA, "panda_link0", "panda_link8", PANDA_CSV),
    ("ur5", UR5, "base_link", "tool0", UR5_CSV),
    ("iiwa", IIWA, "lbr_iiwa_link_0", "lbr_iiwa_link_7", IIWA_CSV),
];

/// One target of an arm set.
pub(crate) struct ArmTarget {
    /// The tip pose in the chain's base frame.
    pub(crate) pose: Iso3,
    /// The start configuration.
    pub(crate) qstart: Vec<Real>,
    /// The configuration that made the target (the `q0..` columns, any case), when the file has
    /// them.
    pub(crate) q: Option<Vec<Real>>,
}

pub(crate) fn parse_targets(
    text: &str,
    dof: usize,
    name: &str,
) -> Result<Vec<ArmTarget>, CliError> {
    let mut lines = text.lines();
    let header = lines
        .next()
        .ok_or_else(|| CliError::input(format!("{name}: empty target file")))?;
    let cols: Vec<&str> = header.split(',').map(str::trim).collect();
    let idx = |c: &str| {
        cols.iter().position(|h| *h == c).ok_or_else(|| {
            CliError::input(format!(
                "{name}: no column '{c}' in the header (the chain has {dof} joints)"
            ))
        })
    };
    let p = [idx("px")?, idx("py")?, idx("pz")?];
    let r = [idx("qx")?, idx("qy")?, idx("qz")?, idx("qw")?];
    let qs: Vec<usize> = (0..dof)
        .map(|k| idx(&format!("qstart{k}")))
        .collect::<Result<_, _>>()?;
    let made: Option<Vec<usize>> = (0..dof)
        .map(|k| {
            let c = format!("q{k}");
            cols.iter()
                .position(|h| h.trim_start_matches('\u{feff}').eq_ignore_ascii_case(&c))
        })
        .collect();
    let mut out = Vec::new();
    for (i, line) in lines.enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let v: Vec<Real> = line
            .split(',')
            .map(|x| x.trim().parse::<Real>())
            .collect::<Result<_, _>>()
            .map_err(|e| CliError::input(format!("{name}: line {}: {e}", i + 2)))?;
        if v.len() != cols.len() || v.iter().any(|x| !x.is_finite()) {
            return Err(CliError::input(format!(
                "{name}: line {}: expected {} finite numbers",
                i + 2,
                cols.len()
            )));
        }
        let quat = nalgebra::Quaternion::new(v[r[3]], v[r[0]], v[r[1]], v[r[2]]);
        if quat.norm() < 1e-9 {
            return Err(CliError::input(format!(
                "{name}: line {}: zero quaternion",
                i + 2
            )));
        }
        out.push(ArmTarget {
            pose: Iso3::from_parts(
                Vec3::new(v[p[0]], v[p[1]], v[p[2]]).into(),
                Quat::new_normalize(quat),
            ),
            qstart: qs.iter().map(|&c| v[c]).collect(),
            q: made.as_ref().map(|m| m.iter().map(|&c| v[c]).collect()),
        });
    }
    Ok(out)
}

/// The arm protocol check: position and orientation error of `q` by the model's own FK, and
/// every joint within its limits.
pub(super) fn arm_success(
    model: &Model,
    chain: &Chain,
    qfull: &[Real],
    target: &Iso3,
    ws: &mut Workspace,
) -> bool {
    if forward_kinematics(model, qfull, ws).is_err() {
        return false;
    }
    let (Ok(base), Ok(tip)) = (
        ws.frame_pose(model, chain.base),
        ws.frame_pose(model, chain.effector),
    ) else {
        return false;
    };
    let x = base.inverse() * tip;
    let pe = (x.translation.vector - target.translation.vector).norm();
    let oe = x.rotation.angle_to(&target.rotation);
    pe < 1e-5 && oe < 1e-4 && model.within_limits(qfull, 0.0).unwrap_or(false)
}

pub(super) fn urdf_model(xml: &str, name: &str) -> Result<Model, CliError> {
    parse_urdf(xml, &UrdfOptions::default())
        .map(|l| l.model)
        .map_err(|e| CliError::input(format!("{name}: {e}")))
}

/// One target's result: status, time [µs], chain configuration.
pub(super) type Solution = (Status, f64, Vec<Real>);

/// Runs the protocol with the arm fast path; returns the row and the solutions.
pub(super) fn run_arm(
    model: &Model,
    chain: &Chain,
    targets: &[ArmTarget],
    start: Start,
    budget: Duration,
    analytic_seed: bool,
    label: &str,
    bar: &ProgressBar,
) -> Result<(Row, Vec<Solution>), CliError> {
    let mut ik = ArmIk::new(model, chain).map_err(|e| CliError::input(format!("{label}: {e}")))?;
    ik.options.time_budget = budget;
    ik.options.analytic_seed = analytic_seed;
    let n = ik.dof();
    let mut mid = vec![0.0; n];
    ik.mid_configuration(&mut mid)?;
    let mut out = vec![0.0; n];
    let mut ws = Workspace::new(model);
    let mut qfull = model.neutral();
    let mut row = Row::new(label, "sinew arm (LM + restarts)");
    let mut sols = Vec::with_capacity(targets.len());
    for t in targets {
        let seed = if start == Start::Mid { &mid } else { &t.qstart };
        if seed.len() != n {
            return Err(CliError::input(format!(
                "{label}: the target file has {} start values, the chain {n} joints",
                seed.len()
            )));
        }
        let clock = Instant::now();
        let r = ik.solve_seeded(&t.pose, seed, &mut out)?;
        let dt = clock.elapsed();
        for (k, cj) in chain.joints.iter().enumerate() {
            qfull[model.joint(cj.joint)?.q_index] = out[k];
        }
        let ok = dt <= budget && arm_success(model, chain, &qfull, &t.pose, &mut ws);
        row.add(ok, r.status == Status::Converged, r.iterations, dt);
        sols.push((r.status, dt.as_secs_f64() * 1e6, out.clone()));
        bar.inc(1);
    }
    Ok((row, sols))
}

/// The same protocol with the generic Levenberg-Marquardt of the shared loop plus restarts
/// until the budget: the baseline measured in the same run.
pub(super) fn run_arm_generic(
    model: &Model,
    chain: &Chain,
    targets: &[ArmTarget],
    budget: Duration,
    label: &str,
    bar: &ProgressBar,
) -> Result<Row, CliError> {
    let mut ws = Workspace::new(model);
    let mut row = Row::new(label, "generic LM + restarts");
    let mut solver = Differential::lm();
    solver.restarts = 1000;
    let opts = SolveOptions {
        position_tolerance: 1e-5,
        orientation_tolerance: 1e-4,
        max_iterations: 60,
        time_budget: Some(budget),
        ..Default::default()
    };
    let mut ik = ArmIk::new(model, chain).map_err(|e| CliError::input(format!("{label}: {e}")))?;
    ik.options.time_budget = budget;
    let mut mid = vec![0.0; ik.dof()];
    ik.mid_configuration(&mut mid)?;
    let mut q0 = model.neutral();
    for (k, cj) in chain.joints.iter().enumerate() {
        q0[model.joint(cj.joint)?.q_index] = mid[k];
    }
    forward_kinematics(model, &q0, &mut ws)?;
    let world_from_base = ws.frame_pose(model, chain.base)?;
    let mut problem = Problem::new(
        model,
        chain.base,
        vec![Goal::new(
            chain.effector,
            Target::Pose(world_from_base * targets[0].pose),
        )],
        opts,
    )
    .map_err(|e| CliError::input(format!("{label}: {e}")))?;
    let mut q = q0.clone();
    for t in targets {
        problem
            .set_target(0, Target::Pose(world_from_base * t.pose))
            .map_err(|e| CliError::input(e.to_string()))?;
        q.copy_from_slice(&q0);
        let clock = Instant::now();
        let r = solver
            .solve(model, &problem, &mut ws, &mut q)
            .map_err(|e| CliError::other(e.to_string()))?;
        let dt = clock.elapsed();
        let ok = dt <= budget && arm_success(model, chain, &q, &t.pose, &mut ws);
        row.add(ok, r.status == Status::Converged, r.iterations, dt);
        bar.inc(1);
    }
    Ok(row)
}

pub(super) fn run_arm_cmd(a: ArmArgs, out: &mut dyn Write) -> CmdResult {
    let output = match &a.out {
        Some(p) => Some(crate::files::Output::new("--out", p, a.force)?),
        None => None,
    };
    let mut stderr = std::io::stderr();
    let out = crate::files::report_writer(output.as_ref(), out, &mut stderr);
    let model = match ARMS
        .iter()
        .find(|x| crate::models::is_builtin_name(&a.urdf, x.0))
    {
        Some(arm) => urdf_model(arm.1, arm.0)?,
        None => {
            let text = crate::files::read_text(Path::new(&a.urdf), "the robot")?;
            urdf_model(&text, &a.urdf)?
        }
    };
    let chain =
        Chain::by_name(&model, &a.base, &a.tip).map_err(|e| CliError::input(e.to_string()))?;
    let text = crate::files::read_text(&a.targets, "--targets")?;
    let targets = parse_targets(&text, chain.joints.len(), &a.targets.display().to_string())?;
    if targets.is_empty() {
        return Err(CliError::input("the target file has no rows"));
    }
    let budget = Duration::from_secs_f64(a.budget_ms * 1e-3);
    let bar = progress(targets.len() as u64, a.json);
    bar.set_prefix("arm");
    // Each solve stops at its budget (checked every iteration), so this bounds the run.
    bar.set_message(format!(
        "at most about {:.0} s ({} targets x {} ms)",
        (targets.len() as f64 * a.budget_ms * 1e-3).ceil(),
        targets.len(),
        a.budget_ms
    ));
    let (row, sols) = run_arm(
        &model,
        &chain,
        &targets,
        a.start,
        budget,
        !a.no_analytic_seed,
        &a.urdf,
        &bar,
    )?;
    bar.finish_and_clear();
    if let Some(output) = &output {
        let mut s = String::from("index,status,time_us");
        for k in 0..chain.joints.len() {
            s.push_str(&format!(",q{k}"));
        }
        s.push('\n');
        for (i, (st, t, q)) in sols.iter().enumerate() {
            s.push_str(&format!("{i},{},{t:.3}", st.as_str()));
            for x in q {
                s.push_str(&format!(",{x}"));
            }
            s.push('\n');
        }
        output.write("--out", |w| w.write_all(s.as_bytes()))?;
    }
    if a.json {
        let mut j = row.json();
        j["start"] = serde_json::json!(a.start.name());
        writeln!(out, "{j}")?;
    } else {
        writeln!(
            out,
            "{} {} -> {}: {} targets, start {}, budget {} ms",
            a.urdf,
            a.base,
            a.tip,
            row.n,
            a.start.name(),
            a.budget_ms
        )?;
        writeln!(
            out,
            "success {:.1} %  median {:.1} µs  mean {:.1} µs  mean iterations {:.1}",
            row.success_pct(),
            row.median_us(),
            row.mean_us(),
            row.mean_iterations()
        )?;
    }
    Ok(Outcome::Done)
}
