//! The benchmark table: the humanoid reach targets and the run of every section.

use super::*;

/// Humanoid reach targets: effector positions of clip frames, moved so that the base frame sits
/// where it is in the rest pose (so every target is reachable from the rest pose's base).
pub(super) fn humanoid_problems(
    model: &Model,
    frames: &[Vec<Real>],
    base: &str,
    effectors: &[&str],
    count: usize,
) -> Result<Vec<(Problem, Vec<Real>)>, CliError> {
    let err = |e: String| CliError::other(e);
    let bf = model.frame(base).map_err(|e| err(e.to_string()))?;
    let rest = model.neutral();
    let mut ws = Workspace::new(model);
    forward_kinematics(model, &rest, &mut ws)?;
    let base_rest = ws.frame_pose(model, bf)?;
    let effs: Vec<_> = effectors
        .iter()
        .map(|e| model.frame(e))
        .collect::<Result<_, _>>()
        .map_err(|e| err(e.to_string()))?;
    let opts = SolveOptions {
        max_iterations: 1000,
        ..Default::default()
    };
    // The chains the solves move, the base joint's rotation included when it turns.
    let chains: Vec<Chain> = {
        let goals = effs
            .iter()
            .map(|&f| Goal::new(f, Target::Position(Vec3::zeros())))
            .collect();
        Problem::new(model, bf, goals, opts.clone())
            .map_err(|e| err(e.to_string()))?
            .chains()
            .to_vec()
    };
    let anchor_chain = &chains[0];
    let step = (frames.len() / count.max(1)).max(1);
    let mut out = Vec::new();
    for clip_q in frames.iter().step_by(step).take(count) {
        // The rest pose with the chains' joints as in the clip frame, re-anchored so that the
        // base stays where the rest pose has it.
        let mut q = rest.clone();
        for c in &chains {
            for cj in &c.joints {
                let j = model.joint(cj.joint)?;
                // A free base joint keeps its rest translation: the base stays put.
                let from = if c.moves_dof(model, cj.joint, 0)? {
                    0
                } else {
                    3
                };
                q[j.q_index + from..j.q_index + j.kind.nq()]
                    .copy_from_slice(&clip_q[j.q_index + from..j.q_index + j.kind.nq()]);
            }
        }
        forward_kinematics(model, &q, &mut ws)?;
        anchor_base(model, &mut q, &mut ws, anchor_chain, &base_rest)?;
        let goals = effs
            .iter()
            .map(|&f| Ok(Goal::new(f, Target::Position(ws.frame_position(model, f)?))))
            .collect::<Result<_, CliError>>()?;
        out.push((
            Problem::new(model, bf, goals, opts.clone()).map_err(|e| err(e.to_string()))?,
            rest.clone(),
        ));
    }
    Ok(out)
}

pub(super) fn run_table(args: &Args, out: &mut dyn Write) -> CmdResult {
    let n = args.targets;
    // Everything, or one section.
    let all = args.only.is_none();
    let want = |s: Section| args.only.is_none_or(|o| o == s);
    // The clips are read (and a bad --clips refused) before anything is timed.
    let edit_clips = if want(Section::Edit) {
        Some(edit_clips(args.clips.as_deref())?)
    } else {
        None
    };
    let humanoid = from_text(HUMANOID, "games105_walk60", &BvhOptions::default())
        .map_err(|e| CliError::other(e.to_string()))?;
    let hm = &humanoid.model;
    let reach: [(&str, &str, &[&str]); 4] = [
        (
            "humanoid arm limb (shoulder-elbow-wrist)",
            "lShoulder",
            &["lWrist"],
        ),
        ("humanoid reach, 1 effector", "RootJoint", &["lWrist_end"]),
        (
            "humanoid reach, 2 effectors",
            "lToeJoint_end",
            &["lWrist_end", "rWrist_end"],
        ),
        (
            "humanoid reach, 4 effectors",
            "lToeJoint_end",
            &[
                "lWrist_end",
                "rWrist_end",
                "torso_head_end",
                "rToeJoint_end",
            ],
        ),
    ];
    // The arm rows always run the whole shared target sets.
    let arm_n = 1000;
    let mut total = 0;
    if all {
        total += ARMS.len() * 2 * arm_n
            + reach.len() * (CHAIN_METHODS.len() + 1) * n
            + COURSE.len() * CHAIN_METHODS.len() * COURSE_REPEATS
            + 3 * CHAIN_METHODS.len() * n;
    }
    if want(Section::Rig) {
        total += 4 * humanoid.clip.len();
    }
    if want(Section::Prior) {
        total += 3 * PRIOR_PASSES * humanoid.clip.len();
    }
    if want(Section::Chain) {
        total += 2 * LONG_CHAIN_METHODS.len() * LONG_CHAIN_TARGETS.len();
    }
    if let Some((_, clips)) = &edit_clips {
        total += EDIT_RUNS * clips.iter().map(|c| c.bvh.clip.len()).sum::<usize>();
    }
    let bar = progress(total as u64, args.json);
    let mut rows = Vec::new();
    let budget = Duration::from_millis(5);
    for (name, xml, base, tip, csv) in ARMS.into_iter().filter(|_| all) {
        let model = urdf_model(xml, name)?;
        let chain =
            Chain::by_name(&model, base, tip).map_err(|e| CliError::other(e.to_string()))?;
        let targets = parse_targets(csv, chain.joints.len(), name)?;
        let targets = &targets[..arm_n.min(targets.len())];
        let label = format!("arm pose, {name} (start mid)");
        bar.set_prefix(format!("arm {name}"));
        rows.push(
            run_arm(
                &model,
                &chain,
                targets,
                Start::Mid,
                budget,
                true,
                &label,
                &bar,
            )?
            .0,
        );
        rows.push(run_arm_generic(
            &model, &chain, targets, budget, &label, &bar,
        )?);
    }
    for (label, base, effs) in reach.into_iter().filter(|_| all) {
        let problems = humanoid_problems(hm, &humanoid.clip.frames, base, effs, n)?;
        bar.set_prefix(label.to_string());
        if effs.len() == 1 && base == "lShoulder" {
            rows.push(run_rows(hm, &problems, "two-bone", label, &bar));
        } else {
            bar.inc(n as u64);
        }
        for m in CHAIN_METHODS {
            rows.push(run_rows(hm, &problems, m, label, &bar));
        }
    }
    for (label, base, goals) in COURSE.into_iter().filter(|_| all) {
        let bf = hm.frame(base).map_err(|e| CliError::other(e.to_string()))?;
        let goals = goals
            .iter()
            .map(|(f, p)| {
                Ok(Goal::new(
                    hm.frame(f)?,
                    Target::Position(Vec3::new(p[0], p[1], p[2])),
                ))
            })
            .collect::<Result<Vec<_>, sinew::model::ModelError>>()
            .map_err(|e| CliError::other(e.to_string()))?;
        let opts = SolveOptions {
            max_iterations: 1000,
            ..Default::default()
        };
        let p = Problem::new(hm, bf, goals, opts).map_err(|e| CliError::other(e.to_string()))?;
        let problems: Vec<(Problem, Vec<Real>)> = (0..COURSE_REPEATS)
            .map(|_| (p.clone(), hm.neutral()))
            .collect();
        bar.set_prefix(label.to_string());
        for m in CHAIN_METHODS {
            rows.push(run_rows(hm, &problems, m, label, &bar));
        }
    }
    if want(Section::Rig) {
        bar.set_prefix("full-body rig");
        rows.push(run_rig(&humanoid, false, &bar)?);
        rows.push(run_rig(&humanoid, true, &bar)?);
    }
    if want(Section::Prior) {
        bar.set_prefix("full-body prior");
        rows.extend(run_prior(&humanoid, &bar)?);
    }
    for len in [5, 10, 30].into_iter().filter(|_| all) {
        let (m, problems) = chain_problems(len, n);
        let label = format!("chain of {len} ball joints");
        bar.set_prefix(label.clone());
        for meth in CHAIN_METHODS {
            rows.push(run_rows(&m, &problems, meth, &label, &bar));
        }
    }
    if want(Section::Chain) {
        bar.set_prefix("long chain");
        rows.extend(run_long_chain(&bar));
    }
    let edit = match &edit_clips {
        Some((source, clips)) => Some(run_edit_section(source, clips, &bar)?),
        None => None,
    };
    bar.finish_and_clear();
    if args.json {
        let mut j = serde_json::json!({ "rows": rows.iter().map(Row::json).collect::<Vec<_>>() });
        if let Some(e) = &edit {
            j["edit"] = e.json();
        }
        writeln!(out, "{j}")?;
        return Ok(Outcome::Done);
    }
    if !rows.is_empty() {
        writeln!(
            out,
            "sinew bench: tolerance 1e-4 (arms: 1e-5 m and 1e-4 rad within 5 ms); times per solve on one thread"
        )?;
    }
    let mut last = String::new();
    for r in &rows {
        if r.problem != last {
            writeln!(out, "\n{}  ({} targets)", r.problem, r.n)?;
            writeln!(
                out,
                "  {:<28} {:>9} {:>10} {:>11} {:>10}",
                "method", "success %", "mean iter", "median µs", "mean µs"
            )?;
            last = r.problem.clone();
        }
        writeln!(
            out,
            "  {:<28} {:>9.1} {:>10.1} {:>11.1} {:>10.1}",
            r.method,
            r.success_pct(),
            r.mean_iterations(),
            r.median_us(),
            r.mean_us()
        )?;
    }
    // Ratios of the arm path against the baseline measured in the same run.
    if all {
        writeln!(out)?;
    }
    for pair in rows.chunks(2).take(ARMS.len()).filter(|_| all) {
        if let [a, b] = pair {
            writeln!(
                out,
                "{}: sinew arm median is {:.1}x faster than the generic LM baseline of this run (means {:.1}x)",
                a.problem,
                b.median_us() / a.median_us().max(1e-9),
                b.mean_us() / a.mean_us().max(1e-9)
            )?;
        }
    }
    // The prior solver against the generic solver with the prior task, same run.
    let prior_rows: Vec<&Row> = rows
        .iter()
        .filter(|r| r.problem.starts_with("full-body solve with the gmm-8"))
        .collect();
    if let [fast, generic, ..] = prior_rows.as_slice() {
        writeln!(
            out,
            "full-body prior: the prior solver's median is {:.1}x faster than the generic solver with the prior task of this run (means {:.1}x)",
            generic.median_us() / fast.median_us().max(1e-9),
            generic.mean_us() / fast.mean_us().max(1e-9)
        )?;
    }
    if let Some(e) = &edit {
        e.write(out, !rows.is_empty())?;
    }
    Ok(Outcome::Done)
}
