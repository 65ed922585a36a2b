//! Pose priors: EM monotone, parameters recovered, exact gradients and Jacobians, skeletons
//! checked, goals kept, files round-tripped, no allocation per solve, and the held-out evaluation
//! on the GAMES-105 clips (and, as an ignored test that .ci/run runs when ../shared is present, the
//! CMU climb clip of ../shared/data).

use sinew::io::bvh::{Bvh, BvhOptions, load_bvh};
use sinew::kinematics::{Workspace, anchor_base, forward_kinematics};
use sinew::math::{Iso3, Real, Rng, Vec3};
use sinew::model::Model;
use sinew::prior::eval::{
    EffectorSet, EvalOptions, Method, TestClip, evaluate, guess_metres_per_unit, preset_effectors,
    tip_effectors,
};
use sinew::prior::mixture::{FitOptions, Mixture, fit_mixture};
use sinew::prior::{MirrorMap, PosePrior, PriorError, PriorTask, TrainingClip};
use sinew::solver::{Differential, Problem, SolveOptions, Solver, Status, StepRule};
use sinew::task::goal::{Goal, Target};
use sinew::task::{NormalEquations, Task};
use sinew_testkit::alloc::allocs_here;
use std::path::Path;
use std::sync::OnceLock;

#[global_allocator]
static GLOBAL: sinew_testkit::alloc::Counting = sinew_testkit::alloc::Counting;

fn load(name: &str) -> Bvh {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/bvh")
        .join(name);
    load_bvh(&path, &BvhOptions::default()).unwrap()
}

const TRAIN: [&str; 3] = [
    "games105_idle.bvh",
    "games105_run_forward.bvh",
    "games105_walk_and_turn_right.bvh",
];

fn train_clips() -> &'static Vec<Bvh> {
    static C: OnceLock<Vec<Bvh>> = OnceLock::new();
    C.get_or_init(|| TRAIN.iter().map(|n| load(n)).collect())
}

fn fit(components: usize) -> PosePrior {
    let clips: Vec<TrainingClip> = train_clips()
        .iter()
        .zip(TRAIN)
        .map(|(b, n)| TrainingClip::new(n, &b.model, &b.clip.frames))
        .collect();
    let opts = FitOptions {
        components,
        mirror: true,
        ..Default::default()
    };
    PosePrior::fit(&clips, &opts, &mut |_, _| {}).unwrap().0
}

fn gmm8() -> &'static PosePrior {
    static P: OnceLock<PosePrior> = OnceLock::new();
    P.get_or_init(|| fit(8))
}

fn gaussian() -> &'static PosePrior {
    static P: OnceLock<PosePrior> = OnceLock::new();
    P.get_or_init(|| fit(1))
}

fn walk60() -> &'static Bvh {
    static W: OnceLock<Bvh> = OnceLock::new();
    W.get_or_init(|| load("games105_walk60.bvh"))
}

#[test]
fn em_increases_the_objective_every_iteration() {
    let clips: Vec<TrainingClip> = train_clips()
        .iter()
        .zip(TRAIN)
        .map(|(b, n)| TrainingClip::new(n, &b.model, &b.clip.frames))
        .collect();
    for k in [2, 4, 8] {
        let opts = FitOptions {
            components: k,
            mirror: true,
            tolerance: 1e-10,
            max_iterations: 60,
            ..Default::default()
        };
        let mut seen = Vec::new();
        let (_, report) = PosePrior::fit(&clips, &opts, &mut |i, it| seen.push((i, *it))).unwrap();
        assert_eq!(seen.len(), report.iterations.len());
        assert!(report.iterations.len() >= 2, "K={k}: no EM iteration");
        for w in report.iterations.windows(2) {
            let (a, b) = (w[0].objective, w[1].objective);
            assert!(
                b >= a - 1e-9 * a.abs(),
                "K={k}: the objective fell from {a} to {b}"
            );
        }
    }
}

/// Samples from a known 3-component mixture in 3-D, fits it, and matches the components.
#[test]
fn fitting_recovers_a_known_mixture() {
    let means = [
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(4.0, 1.0, -2.0),
        Vec3::new(-3.0, 5.0, 2.0),
    ];
    let weights = [0.5, 0.3, 0.2];
    let scales = [0.5, 0.8, 0.3];
    let mut rng = Rng::new(11);
    let n = 3000;
    let mut data = nalgebra::DMatrix::zeros(3, n);
    for i in 0..n {
        let u = rng.uniform();
        let k = if u < 0.5 {
            0
        } else if u < 0.8 {
            1
        } else {
            2
        };
        // Correlated noise: x = mu + s * A z.
        let z = Vec3::new(rng.normal(), rng.normal(), rng.normal());
        let a = nalgebra::Matrix3::new(1.0, 0.3, 0.0, 0.0, 1.0, 0.2, 0.0, 0.0, 1.0);
        let x = means[k] + a * z * scales[k];
        data.set_column(i, &nalgebra::DVector::from_column_slice(x.as_slice()));
    }
    let opts = FitOptions {
        components: 3,
        prior_frames: 1.0,
        prior_fraction: 0.01,
        variance_floor: 1e-6,
        tolerance: 1e-10,
        ..Default::default()
    };
    let (mix, report) = fit_mixture(&data, &opts, &mut |_, _| {}).unwrap();
    assert!(report.converged);
    // Match each true component to the nearest fitted mean.
    for (k, m) in means.iter().enumerate() {
        let (best, dist) = mix
            .components()
            .iter()
            .enumerate()
            .map(|(j, c)| {
                (
                    j,
                    (c.mean() - nalgebra::DVector::from_column_slice(m.as_slice())).norm(),
                )
            })
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        // Standard error of a mean of ~n w samples with per-axis sd s: well under 0.1 here.
        assert!(dist < 0.1, "component {k}: mean off by {dist}");
        let c = &mix.components()[best];
        assert!(
            (c.weight() - weights[k]).abs() < 0.03,
            "component {k} weight {}",
            c.weight()
        );
        let var = c.covariance()[(2, 2)];
        let s2 = scales[k] * scales[k];
        assert!(
            (var - s2).abs() < 0.15 * s2,
            "component {k} variance {var} vs {s2}"
        );
    }
}

/// A world frame to hold, and a Problem with every DOF free.
fn world_problem(model: &Model, goals: Vec<Goal>) -> (Model, Problem) {
    let m = model.with_frame("world", None, Iso3::identity()).unwrap();
    let base = m.frame("world").unwrap();
    let mut p = Problem::new(&m, base, goals, SolveOptions::default()).unwrap();
    let all: Vec<_> = (0..m.joints().len()).map(sinew::model::JointId).collect();
    p.move_joints(&m, &all).unwrap();
    (m, p)
}

/// Position goals on the named frames at their positions in `ws` (the targets of a clip frame).
fn goals_at(model: &Model, ws: &Workspace, frames: &[String]) -> Vec<Goal> {
    frames
        .iter()
        .map(|n| {
            let fr = model.frame(n).unwrap();
            Goal::new(fr, Target::Position(ws.frame_position(model, fr).unwrap()))
        })
        .collect()
}

/// Residual and Jacobian of a task at `q`, all tangent coordinates as columns.
fn task_eval(task: &PriorTask, m: &Model, q: &[Real]) -> (Vec<Real>, nalgebra::DMatrix<Real>) {
    let mut ws = Workspace::new(m);
    forward_kinematics(m, q, &mut ws).unwrap();
    let col_of: Vec<usize> = (0..m.nv()).collect();
    let mut e = vec![0.0; task.rows()];
    let mut jac = nalgebra::DMatrix::zeros(task.rows(), m.nv());
    let mut view = jac.rows_mut(0, task.rows());
    task.evaluate(m, &ws, q, &col_of, &mut e, &mut view);
    (e, jac)
}

#[test]
fn gradient_and_jacobian_match_finite_differences() {
    let w = walk60();
    let mut rng = Rng::new(5);
    for prior in [gaussian(), gmm8()] {
        let task = PriorTask::new(prior, &w.model, 0.7).unwrap();
        let m = &w.model;
        let mut blended_seen = 0;
        for f in [0, 40, 90, 150] {
            // A clip pose, nudged, so that several components may share the responsibility.
            let mut v = vec![0.0; m.nv()];
            for x in &mut v {
                *x = 0.05 * rng.normal();
            }
            let mut q = vec![0.0; m.nq()];
            m.integrate(&w.clip.frames[f], &v, &mut q).unwrap();
            let (e, jac) = task_eval(&task, m, &q);
            let cost = 0.5 * e.iter().map(|x| x * x).sum::<Real>();
            assert!((cost - task.objective(&q).unwrap()).abs() < 1e-9 * (1.0 + cost));
            let grad = jac.transpose() * nalgebra::DVector::from_column_slice(&e);
            let h = 1e-6;
            let mut max_jac_err: Real = 0.0;
            for k in 0..m.nv() {
                let mut d = vec![0.0; m.nv()];
                d[k] = h;
                let mut qp = vec![0.0; m.nq()];
                let mut qm = vec![0.0; m.nq()];
                m.integrate(&q, &d, &mut qp).unwrap();
                d[k] = -h;
                m.integrate(&q, &d, &mut qm).unwrap();
                let fd = (task.objective(&qp).unwrap() - task.objective(&qm).unwrap()) / (2.0 * h);
                assert!(
                    (fd - grad[k]).abs() < 1e-5 * (1.0 + grad[k].abs()),
                    "{} frame {f} dof {k}: gradient {} vs finite difference {fd}",
                    prior.name(),
                    grad[k]
                );
                let (ep, _) = task_eval(&task, m, &qp);
                let (em, _) = task_eval(&task, m, &qm);
                for r in 0..e.len() - 1 {
                    let fd = (ep[r] - em[r]) / (2.0 * h);
                    max_jac_err = max_jac_err.max((fd - jac[(r, k)]).abs());
                }
            }
            let mut resp = vec![0.0; prior.mixture().len()];
            let mut x = vec![0.0; prior.mixture().dim()];
            task.features().features(&q, &mut x).unwrap();
            prior.mixture().responsibilities(&x, &mut resp);
            let single = resp.iter().filter(|r| **r > 1e-14).count() == 1;
            if single {
                // One responsible component: the rows' Jacobian is exact.
                assert!(
                    max_jac_err < 1e-5,
                    "{}: Jacobian off by {max_jac_err}",
                    prior.name()
                );
            } else {
                blended_seen += 1;
            }
        }
        if prior.mixture().len() == 1 {
            assert_eq!(blended_seen, 0);
        }
    }
}

/// With the base on a foot, the root is re-placed after each step: the tilt rows carry the leg
/// columns, which finite differences through the re-placement confirm.
#[test]
fn jacobian_through_the_root_matches_finite_differences() {
    let w = walk60();
    let prior = gaussian();
    let m = &w.model;
    let toe = m.frame("lToeJoint_end").unwrap();
    let hand = m.frame("rWrist_end").unwrap();
    let q0 = w.clip.frames[30].clone();
    let mut ws = Workspace::new(m);
    forward_kinematics(m, &q0, &mut ws).unwrap();
    let target = ws.frame_position(m, hand).unwrap();
    let problem = Problem::new(
        m,
        toe,
        vec![Goal::new(hand, Target::Position(target))],
        SolveOptions::default(),
    )
    .unwrap();
    assert!(problem.anchor().is_some());
    let task = PriorTask::new(prior, m, 1.0)
        .unwrap()
        .anchored(m, &problem)
        .unwrap();
    let chain = problem.chains()[0].clone();
    let world_from_base = ws.frame_pose(m, toe).unwrap();
    let (e, jac) = task_eval(&task, m, &q0);
    let h = 1e-6;
    for cj in chain
        .joints
        .iter()
        .filter(|c| c.dir == sinew::model::Direction::Up)
    {
        let j = m.joint(cj.joint).unwrap();
        for k in 0..j.kind.nv() {
            let col = j.v_index + k;
            let mut rows = [vec![], vec![]];
            for (s, out) in [(h, 0), (-h, 1)] {
                let mut d = vec![0.0; m.nv()];
                d[col] = s;
                let mut q = vec![0.0; m.nq()];
                m.integrate(&q0, &d, &mut q).unwrap();
                forward_kinematics(m, &q, &mut ws).unwrap();
                anchor_base(m, &mut q, &mut ws, &chain, &world_from_base).unwrap();
                rows[out] = task_eval(&task, m, &q).0;
            }
            for r in 0..e.len() - 1 {
                let fd = (rows[0][r] - rows[1][r]) / (2.0 * h);
                assert!(
                    (fd - jac[(r, col)]).abs() < 1e-5,
                    "joint {} dof {k} row {r}: {} vs {fd}",
                    j.name,
                    jac[(r, col)]
                );
            }
        }
    }
}

#[test]
fn a_prior_is_refused_on_another_skeleton() {
    let cmu = load("cmu_131_01.bvh");
    let err = PriorTask::new(gmm8(), &cmu.model, 1.0).unwrap_err();
    let PriorError::Skeleton { problems, .. } = &err else {
        panic!("expected a skeleton error, got {err}");
    };
    let text = err.to_string();
    assert!(text.contains("missing"), "{text}");
    assert!(
        text.contains("'lHip'"),
        "the message names a missing joint: {text}"
    );
    assert!(!problems.is_empty());
    // The same names with another parent are refused too.
    let mut b = sinew::model::ModelBuilder::new("odd");
    for j in w_joints() {
        b.joint(&j.0, j.1.as_deref(), j.2, Iso3::identity());
    }
    let odd = b.finish().unwrap();
    let err = PriorTask::new(gmm8(), &odd, 1.0).unwrap_err().to_string();
    assert!(err.contains("parent"), "{err}");
}

/// The walk60 skeleton with one parent changed (lKnee under the root).
fn w_joints() -> Vec<(String, Option<String>, sinew::model::JointKind)> {
    let m = &walk60().model;
    m.joints()
        .iter()
        .map(|j| {
            let parent = if j.name == "lKnee" {
                Some("RootJoint".to_string())
            } else {
                j.parent.map(|p| m.joint(p).unwrap().name.clone())
            };
            (j.name.clone(), parent, j.kind.clone())
        })
        .collect()
}

#[test]
fn solving_with_the_prior_keeps_the_goals_within_tolerance() {
    let w = walk60();
    let prior = gmm8();
    let eff = preset_effectors(&w.model, EffectorSet::Five).unwrap();
    let mut ws = Workspace::new(&w.model);
    for tol in [1e-3, 1e-4] {
        for f in [10, 70, 130] {
            let q_true = &w.clip.frames[f];
            forward_kinematics(&w.model, q_true, &mut ws).unwrap();
            let goals = goals_at(&w.model, &ws, &eff.frames);
            let (m, mut problem) = world_problem(&w.model, goals);
            problem.options.position_tolerance = tol;
            problem.options.max_iterations = 200;
            let mut s = Differential::new(StepRule::LevenbergMarquardt { lambda0: 1e-6 });
            s.tasks
                .push(Box::new(PriorTask::new(prior, &m, 1e-7).unwrap()));
            let mut q = m.neutral();
            q[1] = 0.9;
            let mut ws2 = Workspace::new(&m);
            let report = s.solve(&m, &problem, &mut ws2, &mut q).unwrap();
            assert_eq!(report.status, Status::Converged, "tol {tol} frame {f}");
            forward_kinematics(&m, &q, &mut ws2).unwrap();
            for i in 0..problem.goals().len() {
                assert!(problem.goal_error(&m, &ws2, i).unwrap().position <= tol);
            }
            // The prior made the pose more likely than goals alone would.
            let mut plain = Differential::new(StepRule::LevenbergMarquardt { lambda0: 1e-6 });
            let mut q2 = m.neutral();
            q2[1] = 0.9;
            plain.solve(&m, &problem, &mut ws2, &mut q2).unwrap();
            assert!(prior.nll(&m, &q).unwrap() < prior.nll(&m, &q2).unwrap());
        }
    }
}

#[test]
fn a_prior_at_priority_one_leaves_the_goals_first() {
    let w = walk60();
    for (eff, f) in [
        (preset_effectors(&w.model, EffectorSet::Five).unwrap(), 10),
        (preset_effectors(&w.model, EffectorSet::Five).unwrap(), 50),
        (preset_effectors(&w.model, EffectorSet::Five).unwrap(), 150),
        (tip_effectors(&w.model, EffectorSet::Five).unwrap(), 50),
    ] {
        let mut ws = Workspace::new(&w.model);
        forward_kinematics(&w.model, &w.clip.frames[f], &mut ws).unwrap();
        let goals = goals_at(&w.model, &ws, &eff.frames);
        let (m, mut problem) = world_problem(&w.model, goals);
        problem.options.max_iterations = 200;
        problem.options.position_tolerance = 1e-4;
        let mut s = Differential::new(StepRule::Dls { lambda: 0.05 });
        // A weight far too strong for priority 0 does not matter in the null space.
        s.tasks.push(Box::new(
            PriorTask::new(gaussian(), &m, 1.0)
                .unwrap()
                .with_priority(1),
        ));
        let mut q = m.neutral();
        q[1] = 0.9;
        let mut ws2 = Workspace::new(&m);
        let report = s.solve(&m, &problem, &mut ws2, &mut q).unwrap();
        assert_eq!(report.status, Status::Converged, "frame {f}: {report:?}");
        assert!(report.position_error <= 1e-4);
    }
}

#[test]
fn save_and_load_round_trip_exactly() {
    for prior in [gaussian(), gmm8()] {
        let text = prior.to_json();
        let back = PosePrior::from_json(&text).unwrap();
        assert_eq!(&back, prior);
        assert_eq!(back.to_json(), text);
        let dir = std::env::temp_dir().join(format!("sinew-prior-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(format!("{}.json", prior.name()));
        prior.save(&path).unwrap();
        assert_eq!(&PosePrior::load(&path).unwrap(), prior);
        std::fs::remove_file(&path).unwrap();
    }
    let bad = gaussian()
        .to_json()
        .replace("\"version\":1", "\"version\":99");
    let err = PosePrior::from_json(&bad).unwrap_err().to_string();
    assert!(err.contains("version 99"), "{err}");
}

#[test]
fn mirroring_pairs_the_limbs_and_is_an_involution() {
    let w = walk60();
    let layout = gaussian().layout().clone();
    let map = MirrorMap::new(&layout, &w.model).unwrap();
    assert!(map.pairs.iter().any(|(a, b)| a == "lHip" && b == "rHip"));
    let bound = gaussian().bind(&w.model).unwrap();
    let mut x = vec![0.0; layout.dim()];
    bound.features(&w.clip.frames[20], &mut x).unwrap();
    let mut y = vec![0.0; x.len()];
    let mut z = vec![0.0; x.len()];
    map.apply(&x, &mut y).unwrap();
    map.apply(&y, &mut z).unwrap();
    assert_eq!(x, z);
    assert_ne!(x, y);
    // A skeleton whose left and right differ along z (not mirrored in x) is refused.
    let mut b = sinew::model::ModelBuilder::new("skew");
    b.joint(
        "hips",
        None,
        sinew::model::JointKind::Free,
        Iso3::identity(),
    );
    b.joint(
        "lLeg",
        Some("hips"),
        sinew::model::JointKind::Spherical,
        Iso3::translation(0.0, -0.1, 0.2),
    );
    b.joint(
        "rLeg",
        Some("hips"),
        sinew::model::JointKind::Spherical,
        Iso3::translation(0.0, -0.1, -0.2),
    );
    let skew = b.finish().unwrap();
    let layout = sinew::prior::FeatureLayout::from_model(&skew).unwrap();
    let err = MirrorMap::new(&layout, &skew).unwrap_err().to_string();
    assert!(err.contains("not symmetric"), "{err}");
}

#[test]
fn the_prior_task_allocates_nothing_per_solve() {
    let w = walk60();
    let eff = preset_effectors(&w.model, EffectorSet::Five).unwrap();
    let mut ws = Workspace::new(&w.model);
    forward_kinematics(&w.model, &w.clip.frames[0], &mut ws).unwrap();
    let goals = goals_at(&w.model, &ws, &eff.frames);
    let (m, mut problem) = world_problem(&w.model, goals);
    problem.options.position_tolerance = 1e-3;
    let mut s = Differential::new(StepRule::LevenbergMarquardt { lambda0: 1e-6 });
    s.tasks
        .push(Box::new(PriorTask::new(gmm8(), &m, 1e-6).unwrap()));
    let mut ws2 = Workspace::new(&m);
    let mut q = w.clip.frames[0].clone();
    let mut total = 0;
    for f in 1..40 {
        forward_kinematics(&m, &w.clip.frames[f], &mut ws2).unwrap();
        for i in 0..eff.frames.len() {
            let fr = problem.goals()[i].frame;
            problem
                .set_target(i, Target::Position(ws2.frame_position(&m, fr).unwrap()))
                .unwrap();
        }
        let before = allocs_here();
        std::hint::black_box(s.solve(&m, &problem, &mut ws2, &mut q).unwrap());
        if f > 3 {
            total += allocs_here() - before;
        }
    }
    assert_eq!(total, 0, "allocations in warm solves");
}

fn eval_games(set: EffectorSet) -> sinew::prior::eval::EvalReport {
    let w = walk60();
    let eff = preset_effectors(&w.model, set).unwrap();
    let clips = [TestClip {
        name: "walk60",
        model: &w.model,
        frames: &w.clip.frames,
    }];
    let opts = EvalOptions {
        frame_stride: 3,
        ..Default::default()
    };
    let methods = [
        Method::DlsRest,
        Method::Prior(gaussian()),
        Method::Prior(gmm8()),
    ];
    evaluate(&clips, &eff, &methods, &opts).unwrap()
}

/// Held-out: fitted on idle, run and walk-and-turn, tested on walk60 (never seen in training).
#[test]
fn held_out_evaluation_on_games105() {
    assert!((guess_metres_per_unit(&walk60().model) - 1.0).abs() < 1e-12);
    let five = eval_games(EffectorSet::Five);
    let vr = eval_games(EffectorSet::Vr);
    eprintln!("{}\n{}", five.table(), vr.table());
    for r in [&five, &vr] {
        let dls = r.method("dls-rest").unwrap();
        let gmm = r.method("gmm-8").unwrap();
        assert!(gmm.effector_mm <= 1.0, "goals kept to the 1 mm tolerance");
        assert!(gmm.angle_deg < 0.75 * dls.angle_deg);
    }
    // The bar: with 5 effectors the mixture at most half the MPJPE of DLS from rest.
    let ratio5 = five.method("gmm-8").unwrap().mpjpe_cm / five.method("dls-rest").unwrap().mpjpe_cm;
    let ratio3 = vr.method("gmm-8").unwrap().mpjpe_cm / vr.method("dls-rest").unwrap().mpjpe_cm;
    assert!(ratio5 <= 0.5, "5 effectors: {ratio5}");
    // Head, hands and root (not an issue bar): measured 0.56x.
    assert!(ratio3 <= 0.6, "head, hands and root: {ratio3}");
}

/// The long CMU climb clip of the shared data: train on its first two thirds, test on the last
/// third.
#[test]
#[ignore = "needs ../shared/data/bvh/cmu_01_03_climb.bvh beside the repository (run by .ci/run when present)"]
fn held_out_evaluation_on_the_cmu_climb() {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/bvh/cmu_01_03_climb.bvh");
    let path = path.as_path();
    assert!(path.exists(), "{} is absent", path.display());
    let b = load_bvh(path, &BvhOptions::default()).unwrap();
    let n = b.clip.frames.len();
    let split = 2 * n / 3;
    let train = &b.clip.frames[..split];
    let test = &b.clip.frames[split..];
    let opts = FitOptions {
        components: 4,
        mirror: true,
        frame_stride: 4,
        ..Default::default()
    };
    let (prior, _) = PosePrior::fit(
        &[TrainingClip::new("climb", &b.model, train)],
        &opts,
        &mut |_, _| {},
    )
    .unwrap();
    let test = TestClip {
        name: "climb",
        model: &b.model,
        frames: test,
    };
    let gmm = held_out_five(test, &prior, 30);
    assert!(gmm <= 0.5, "5 effectors: {gmm}");
}

/// The MPJPE ratio of `prior` to DLS from rest on `clip` with the 5 preset effectors (every
/// `stride`-th frame); the prior keeps the goals within 1 mm.
fn held_out_five(clip: TestClip, prior: &PosePrior, stride: usize) -> Real {
    let eff = preset_effectors(clip.model, EffectorSet::Five).unwrap();
    let r = evaluate(
        &[clip],
        &eff,
        &[Method::DlsRest, Method::Prior(prior)],
        &EvalOptions {
            frame_stride: stride,
            ..Default::default()
        },
    )
    .unwrap();
    eprintln!("{}", r.table());
    let p = r.method(&prior.name()).unwrap();
    assert!(p.effector_mm <= 1.0);
    p.mpjpe_cm / r.method("dls-rest").unwrap().mpjpe_cm
}

/// CMU subject 131 (in the repository): fitted on clip 01, tested on clip 03.
#[test]
fn held_out_evaluation_on_cmu_131() {
    let train = load("cmu_131_01.bvh");
    let test = load("cmu_131_03.bvh");
    let opts = FitOptions {
        components: 8,
        mirror: true,
        ..Default::default()
    };
    let (prior, _) = PosePrior::fit(
        &[TrainingClip::new(
            "131_01",
            &train.model,
            &train.clip.frames,
        )],
        &opts,
        &mut |_, _| {},
    )
    .unwrap();
    let eff = preset_effectors(&test.model, EffectorSet::Five).unwrap();
    assert_eq!(
        eff.frames,
        ["Head", "LeftWrist", "RightWrist", "LeftAnkle", "RightAnkle"]
    );
    let clip = TestClip {
        name: "131_03",
        model: &test.model,
        frames: &test.clip.frames,
    };
    let ratio = held_out_five(clip, &prior, 10);
    assert!(ratio <= 0.5, "5 effectors: {ratio}");
}

#[test]
fn mixture_refuses_bad_parameters() {
    let m = nalgebra::DVector::zeros(2);
    let not_pd = nalgebra::DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
    assert!(Mixture::new(&[1.0], std::slice::from_ref(&m), &[not_pd]).is_err());
    let id = nalgebra::DMatrix::identity(2, 2);
    assert!(Mixture::new(&[0.5], std::slice::from_ref(&m), std::slice::from_ref(&id)).is_err());
    assert!(PriorTask::new(gaussian(), &walk60().model, -1.0).is_err());
    let _ = Mixture::new(&[1.0], &[m], &[id]).unwrap();
}

/// The normal-equation form of the prior equals `J^T J` and `J^T e` of its rows, for a single
/// Gaussian and the mixture (blended components included), with and without the root anchored.
#[test]
fn normal_equations_match_the_rows() {
    let w = walk60();
    let m = &w.model;
    let toe = m.frame("lToeJoint_end").unwrap();
    let hand = m.frame("rWrist_end").unwrap();
    let anchored = Problem::new(
        m,
        toe,
        vec![Goal::new(hand, Target::Position(Vec3::zeros()))],
        SolveOptions::default(),
    )
    .unwrap();
    let mut rng = Rng::new(11);
    for prior in [gaussian(), gmm8()] {
        for anchor in [false, true] {
            let mut task = PriorTask::new(prior, m, 0.3).unwrap();
            if anchor {
                task = task.anchored(m, &anchored).unwrap();
            }
            for f in [0, 40, 90, 150] {
                let mut v = vec![0.0; m.nv()];
                for x in &mut v {
                    *x = 0.05 * rng.normal();
                }
                let mut q = vec![0.0; m.nq()];
                m.integrate(&w.clip.frames[f], &v, &mut q).unwrap();
                let (e, jac) = task_eval(&task, m, &q);
                let jtj = jac.transpose() * &jac;
                let jte = jac.transpose() * nalgebra::DVector::from_column_slice(&e);
                let mut ws = Workspace::new(m);
                forward_kinematics(m, &q, &mut ws).unwrap();
                let n = m.nv();
                let col_of: Vec<usize> = (0..n).collect();
                let mut a = vec![0.0; n * n];
                let mut b = vec![0.0; n];
                let cost = task.add_normal_equations(m, &ws, &q, &col_of, n, &mut a, &mut b);
                assert!((cost - task.objective(&q).unwrap()).abs() < 1e-12 * (1.0 + cost));
                let scale = 1.0 + jtj.amax();
                for c2 in 0..n {
                    assert!((b[c2] - jte[c2]).abs() < 1e-9 * (1.0 + jte.amax()));
                    for c1 in c2..n {
                        let d = (a[c1 + c2 * n] - jtj[(c1, c2)]).abs();
                        assert!(d < 1e-9 * scale, "{} ({c1}, {c2}): {d}", prior.name());
                    }
                }
            }
        }
    }
}

/// The normal-equation solver meets the goals like the generic one, reaches an objective as low,
/// and allocates nothing in warm solves.
#[test]
fn the_prior_solver_meets_the_goals_and_matches_the_generic_solver() {
    use sinew::prior::PriorSolver;
    let w = walk60();
    let eff = preset_effectors(&w.model, EffectorSet::Five).unwrap();
    let (m, mut problem) = world_problem(
        &w.model,
        eff.frames
            .iter()
            .map(|n| Goal::new(w.model.frame(n).unwrap(), Target::Position(Vec3::zeros())))
            .collect(),
    );
    problem.options.position_tolerance = 1e-3;
    let mut fast = PriorSolver::new(PriorTask::new(gmm8(), &m, 1e-6).unwrap());
    let mut generic = Differential::new(StepRule::LevenbergMarquardt { lambda0: 1e-6 });
    generic
        .tasks
        .push(Box::new(PriorTask::new(gmm8(), &m, 1e-6).unwrap()));
    let objective = PriorTask::new(gmm8(), &m, 1e-6).unwrap();
    let mut ws = Workspace::new(&m);
    let (mut qf, mut qg) = (w.clip.frames[0].clone(), w.clip.frames[0].clone());
    let (mut worse, mut total) = (0, 0);
    for f in (1..w.clip.frames.len()).step_by(2) {
        forward_kinematics(&m, &w.clip.frames[f], &mut ws).unwrap();
        for i in 0..eff.frames.len() {
            let fr = problem.goals()[i].frame;
            problem
                .set_target(i, Target::Position(ws.frame_position(&m, fr).unwrap()))
                .unwrap();
        }
        let before = allocs_here();
        let rf = fast.solve(&m, &problem, &mut ws, &mut qf).unwrap();
        let allocated = allocs_here() - before;
        if f > 5 {
            total += allocated;
        }
        let rg = generic.solve(&m, &problem, &mut ws, &mut qg).unwrap();
        assert_eq!(rf.status, Status::Converged, "frame {f}");
        assert!(rf.position_error <= 1e-3);
        assert!(m.within_limits(&qf, 1e-9).unwrap());
        assert_eq!(rg.status, Status::Converged);
        let (of, og) = (
            objective.objective(&qf).unwrap(),
            objective.objective(&qg).unwrap(),
        );
        if of > og + 1e-3 * og.abs().max(1e-9) {
            worse += 1;
        }
    }
    assert_eq!(total, 0, "allocations in warm solves");
    // Both stop on the same rule; on most frames the fast solver's objective is as low.
    assert!(worse <= 5, "{worse} frames with a higher objective");
}

#[test]
fn the_prior_solver_refuses_priorities_and_bad_targets() {
    use sinew::prior::PriorSolver;
    let w = walk60();
    let hand = w.model.frame("lWrist").unwrap();
    let mut g = Goal::new(hand, Target::Position(Vec3::new(0.3, 1.0, 0.2)));
    g.priority = 1;
    let (m, problem) = world_problem(&w.model, vec![g]);
    let mut s = PriorSolver::new(PriorTask::new(gmm8(), &m, 1e-6).unwrap());
    let mut ws = Workspace::new(&m);
    let mut q = w.clip.frames[0].clone();
    assert!(s.solve(&m, &problem, &mut ws, &mut q).is_err());
    let (m, mut problem) = world_problem(
        &w.model,
        vec![Goal::new(hand, Target::Position(Vec3::new(0.3, 1.0, 0.2)))],
    );
    assert!(
        problem
            .set_target(0, Target::Position(Vec3::new(Real::NAN, 0.0, 0.0)))
            .is_err()
    );
    // With the root free the body walks to a far target; from the root's frame, the arm and
    // spine cannot: an explicit status, a finite pose within limits.
    problem
        .set_target(0, Target::Position(Vec3::new(30.0, 1.0, 0.0)))
        .unwrap();
    assert_eq!(
        s.solve(&m, &problem, &mut ws, &mut q).unwrap().status,
        Status::Converged
    );
    let root = m.frame("RootJoint").unwrap();
    let problem = Problem::new(
        &m,
        root,
        vec![Goal::new(hand, Target::Position(Vec3::new(30.0, 1.0, 0.0)))],
        SolveOptions::default(),
    )
    .unwrap();
    let mut q = w.clip.frames[0].clone();
    let r = s.solve(&m, &problem, &mut ws, &mut q).unwrap();
    assert_eq!(r.status, Status::Unreachable);
    assert!(q.iter().all(|x| x.is_finite()) && m.within_limits(&q, 1e-9).unwrap());
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(48))]
    /// Whatever the targets (near, far, on the body) and the start pose, the prior solver ends
    /// with an explicit status and a finite pose; when it converges, every goal is within
    /// tolerance.
    #[test]
    fn the_prior_solver_always_ends_with_a_finite_pose(
        seed in 0u64..1_000_000,
        spread in 0.0f64..3.0,
        frame in 0usize..182,
    ) {
        use sinew::prior::PriorSolver;
        let w = walk60();
        let eff = preset_effectors(&w.model, EffectorSet::Five).unwrap();
        let mut rng = Rng::new(seed);
        let mut ws = Workspace::new(&w.model);
        forward_kinematics(&w.model, &w.clip.frames[frame % w.clip.frames.len()], &mut ws).unwrap();
        let goals: Vec<Goal> = eff
            .frames
            .iter()
            .map(|n| {
                let fr = w.model.frame(n).unwrap();
                let p = ws.frame_position(&w.model, fr).unwrap();
                let d = Vec3::new(rng.normal(), rng.normal(), rng.normal()) * spread;
                Goal::new(fr, Target::Position(p + d))
            })
            .collect();
        let (m, mut problem) = world_problem(&w.model, goals);
        problem.options.max_iterations = 60;
        let mut s = PriorSolver::new(PriorTask::new(gmm8(), &m, 1e-6).unwrap());
        let mut q = m.random(seed);
        let mut ws2 = Workspace::new(&m);
        let r = s.solve(&m, &problem, &mut ws2, &mut q).unwrap();
        proptest::prop_assert!(q.iter().all(|x| x.is_finite()));
        proptest::prop_assert!(r.position_error.is_finite());
        if r.status == Status::Converged {
            proptest::prop_assert!(r.position_error <= problem.options.position_tolerance);
        }
    }
}

/// A prior task made for one model, used on another, is an error from either solver, not a
/// panic.
#[test]
fn a_task_bound_to_another_model_is_refused_by_both_solvers() {
    use sinew::prior::PriorSolver;
    let w = walk60();
    let cmu = load("cmu_131_01.bvh");
    let hand = cmu.model.frame("LeftWrist").unwrap();
    let problem = Problem::new(
        &cmu.model,
        cmu.model.frame("Hips").unwrap(),
        vec![Goal::new(hand, Target::Position(Vec3::new(0.1, 0.2, 0.3)))],
        SolveOptions::default(),
    )
    .unwrap();
    let mut ws = Workspace::new(&cmu.model);
    let mut q = cmu.model.neutral();
    let mut fast = PriorSolver::new(PriorTask::new(gmm8(), &w.model, 1e-6).unwrap());
    assert!(fast.solve(&cmu.model, &problem, &mut ws, &mut q).is_err());
    let mut generic = Differential::new(StepRule::LevenbergMarquardt { lambda0: 1e-6 });
    generic
        .tasks
        .push(Box::new(PriorTask::new(gmm8(), &w.model, 1e-6).unwrap()));
    assert!(
        generic
            .solve(&cmu.model, &problem, &mut ws, &mut q)
            .is_err()
    );
}

/// The built-in humanoid prior parses and binds to the built-in humanoid (every joint it models
/// is one of the humanoid's, with the rotation channels it was fitted on).
#[test]
fn the_builtin_prior_parses_and_binds_to_the_builtin_humanoid() {
    let prior = PosePrior::from_json(sinew::io::builtin::HUMANOID_PRIOR).unwrap();
    let loaded = sinew::io::builtin::builtin("humanoid")
        .unwrap()
        .load()
        .unwrap();
    prior.bind(loaded.model()).unwrap();
}
