#![allow(missing_docs)] // the criterion macros generate undocumented items
//! Full-body solves with the mixture prior: the GAMES-105 walk (not seen in fitting), five
//! effectors (head, hands, feet), each frame warm-started from the previous frame's solution,
//! Levenberg-Marquardt with the 8-component prior of `data/priors/humanoid_gmm.json` (weight
//! 1e-6 m^2/nat, tolerance 1 mm): the generic `Differential` solver with the prior as a task, and
//! `PriorSolver` (the normal-equation path). The same sequence without the prior is the baseline
//! in the same run. One iteration of the benchmark = one frame's solve.

use criterion::{Criterion, criterion_group, criterion_main};
use sinew::io::bvh::{BvhOptions, load_bvh};
use sinew::kinematics::Workspace;
use sinew::math::Iso3;
use sinew::prior::eval::{EffectorSet, frame_tracks, preset_effectors};
use sinew::prior::{PosePrior, PriorSolver, PriorTask};
use sinew::solver::{Differential, Problem, SolveOptions, Solver, StepRule};
use sinew::task::goal::{Goal, Target};
use std::path::Path;

fn bench(c: &mut Criterion) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let bvh = load_bvh(
        &root.join("data/bvh/games105_walk60.bvh"),
        &BvhOptions::default(),
    )
    .unwrap();
    let prior = PosePrior::load(&root.join("data/priors/humanoid_gmm.json")).unwrap();
    let model = bvh
        .model
        .with_frame("world", None, Iso3::identity())
        .unwrap();
    let eff = preset_effectors(&model, EffectorSet::Five).unwrap();
    let frames: Vec<_> = eff.frames.iter().map(|n| model.frame(n).unwrap()).collect();
    // Targets of every frame, from the true poses.
    let mut ws = Workspace::new(&model);
    let targets = frame_tracks(&model, &bvh.clip.frames, &frames).unwrap();
    let goals = frames
        .iter()
        .zip(&targets[0])
        .map(|(f, t)| Goal::new(*f, Target::Position(*t)))
        .collect();
    let options = SolveOptions {
        position_tolerance: 1e-3,
        ..Default::default()
    };
    let mut problem = Problem::new(&model, model.frame("world").unwrap(), goals, options).unwrap();
    let task = PriorTask::new(&prior, &model, 1e-6).unwrap();
    let joints: Vec<_> = task.features().joints().collect();
    problem.move_joints(&model, &joints).unwrap();
    let mut group = c.benchmark_group("prior");
    // (prior, task tolerance): the default waits for the prior to settle; INFINITY stops as soon
    // as the goals are met (the warm start carries the prior's shaping from frame to frame).
    let runs = [
        ("walk60_5_effectors_prior_solver_warm", 2, 1e-3),
        (
            "walk60_5_effectors_prior_solver_warm_stop_at_goals",
            2,
            f64::INFINITY,
        ),
        ("walk60_5_effectors_gmm8_differential_warm", 1, 1e-3),
        ("walk60_5_effectors_lm_warm", 0, 1e-3),
    ];
    for (name, kind, task_tolerance) in runs {
        let mut solver: Box<dyn Solver> = match kind {
            2 => {
                let mut s = PriorSolver::new(PriorTask::new(&prior, &model, 1e-6).unwrap());
                s.task_tolerance = task_tolerance;
                Box::new(s)
            }
            _ => {
                let mut s = Differential::new(StepRule::LevenbergMarquardt { lambda0: 1e-6 });
                s.task_tolerance = task_tolerance;
                if kind == 1 {
                    s.tasks
                        .push(Box::new(PriorTask::new(&prior, &model, 1e-6).unwrap()));
                }
                Box::new(s)
            }
        };
        let mut q = bvh.clip.frames[0].clone();
        let mut i = 0;
        group.bench_function(name, |b| {
            b.iter(|| {
                i = (i + 1) % targets.len();
                if i == 0 {
                    q.copy_from_slice(&bvh.clip.frames[0]);
                }
                for (g, t) in targets[i].iter().enumerate() {
                    problem.set_target(g, Target::Position(*t)).unwrap();
                }
                solver.solve(&model, &problem, &mut ws, &mut q).unwrap()
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
