//! The full-body prior section: the prior solver against the generic solver with the prior task.

use super::*;

/// Passes over the clip in the prior section (each after an untimed one).
pub(super) const PRIOR_PASSES: usize = 2;

/// Full-body solves with the built-in 8-component pose prior on the humanoid's walk: five
/// effectors (the humanoid map's head, hands and feet) at the clip's positions, each frame
/// warm-started from the previous frame's solution, weight 1e-6 m^2/nat, tolerance 1 mm,
/// stopping once the goals are met and the last step lowered the cost by at most 1e-3 of it.
/// Rows: [`PriorSolver`](sinew::prior::PriorSolver), the generic Levenberg-Marquardt
/// `Differential` with the prior as a task (the baseline of the same run), and the same without
/// the prior, taking turns frame by frame (each tracking from its own last pose). A success is a
/// converged solve.
pub(super) fn run_prior(
    bvh: &sinew::io::bvh::Bvh,
    bar: &ProgressBar,
) -> Result<Vec<Row>, CliError> {
    use sinew::prior::eval::{EffectorSet, frame_tracks, preset_effectors};
    use sinew::prior::{PriorSolver, PriorTask};
    let err = |e: String| CliError::other(e);
    let prior = crate::cmd::prior::builtin_prior()?;
    let model = bvh
        .model
        .with_frame("bench_world", None, Iso3::identity())
        .map_err(|e| err(e.to_string()))?;
    let eff = preset_effectors(&model, EffectorSet::Five).map_err(|e| err(e.to_string()))?;
    let frames = eff
        .frames
        .iter()
        .map(|f| model.frame(f))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| err(e.to_string()))?;
    let mut ws = Workspace::new(&model);
    let targets = frame_tracks(&model, &bvh.clip.frames, &frames)?;
    let goals = frames
        .iter()
        .map(|f| Goal::new(*f, Target::Position(Vec3::zeros())))
        .collect();
    let options = SolveOptions {
        position_tolerance: 1e-3,
        ..Default::default()
    };
    let world = model.frame("bench_world").map_err(|e| err(e.to_string()))?;
    let mut problem =
        Problem::new(&model, world, goals, options).map_err(|e| err(e.to_string()))?;
    let task = || PriorTask::new(&prior, &model, 1e-6).map_err(|e| err(e.to_string()));
    let joints: Vec<_> = task()?.features().joints().collect();
    problem
        .move_joints(&model, &joints)
        .map_err(|e| err(e.to_string()))?;
    let label = format!(
        "full-body solve with the gmm-8 pose prior: walk, {} effectors, warm from the last frame, 1 mm",
        frames.len()
    );
    // The three solvers take turns frame by frame, each tracking the walk from its own last
    // pose, so that they are timed under the same conditions.
    let mut solvers: Vec<Box<dyn Solver>> = Vec::new();
    for kind in 0..3 {
        solvers.push(match kind {
            0 => Box::new(PriorSolver::new(task()?)),
            _ => {
                let mut s = Differential::new(StepRule::LevenbergMarquardt { lambda0: 1e-6 });
                if kind == 1 {
                    s.tasks.push(Box::new(task()?));
                }
                Box::new(s)
            }
        });
    }
    let mut rows: Vec<Row> = [
        "prior solver",
        "differential lm + prior task",
        "lm, no prior",
    ]
    .iter()
    .map(|m| Row::new(&label, m))
    .collect();
    let mut qs = vec![bvh.clip.frames[0].clone(); solvers.len()];
    for pass in 0..=PRIOR_PASSES {
        for t in &targets {
            for (i, p) in t.iter().enumerate() {
                problem
                    .set_target(i, Target::Position(*p))
                    .map_err(|e| err(e.to_string()))?;
            }
            for ((solver, q), row) in solvers.iter_mut().zip(&mut qs).zip(&mut rows) {
                let clock = Instant::now();
                let r = solver
                    .solve(&model, &problem, &mut ws, q)
                    .map_err(|e| err(e.to_string()))?;
                let dt = clock.elapsed();
                if pass > 0 {
                    forward_kinematics(&model, q, &mut ws)?;
                    let ok = frames.iter().zip(t).all(|(&f, p)| {
                        ws.frame_position(&model, f)
                            .is_ok_and(|x| (x - p).norm() <= problem.options.position_tolerance)
                    });
                    row.add(ok, r.status == Status::Converged, r.iterations, dt);
                    bar.inc(1);
                }
            }
        }
    }
    Ok(rows)
}
