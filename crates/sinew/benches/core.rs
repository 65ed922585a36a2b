#![allow(missing_docs)]
//! Criterion benchmarks of the kinematic primitives and the arm fast path.
//!
//! `cargo bench -p sinew --bench core`. Medians are what criterion reports as the middle
//! estimate; compare ratios within one run.

use criterion::{Criterion, criterion_group, criterion_main};
use sinew::io::bvh::{BvhOptions, load_bvh};
use sinew::io::urdf::{UrdfOptions, load_urdf};
use sinew::kinematics::serial::SerialChain;
use sinew::kinematics::{Workspace, chain_jacobian, forward_kinematics};
use sinew::math::{Iso3, Quat, Real, Vec3};
use sinew::model::{Chain, Model};
use sinew::solver::arm::ArmIk;
use sinew::solver::closed_form::{ClosedForm, Solutions};
use sinew::solver::{Differential, Problem, SolveOptions, Solver};
use sinew::task::goal::{Goal, Target};
use std::hint::black_box;
use std::path::Path;

fn data(p: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data")
        .join(p)
}

fn humanoid() -> (Model, Vec<Real>) {
    let b = load_bvh(&data("bvh/games105_walk60.bvh"), &BvhOptions::default()).unwrap();
    let q = b.clip.frames[50].clone();
    (b.model, q)
}

fn panda() -> Model {
    load_urdf(&data("urdf/franka_panda.urdf"), &UrdfOptions::default())
        .unwrap()
        .model
}

/// Rows of a shared target file: (joint values, pose in the base frame).
fn targets(file: &str, n: usize) -> Vec<(Vec<Real>, Iso3)> {
    let text = std::fs::read_to_string(data(file)).unwrap();
    text.lines()
        .skip(1)
        .map(|l| {
            let v: Vec<Real> = l.split(',').map(|x| x.parse().unwrap()).collect();
            let p = Vec3::new(v[n], v[n + 1], v[n + 2]);
            let r = Quat::new_normalize(nalgebra::Quaternion::new(
                v[n + 6],
                v[n + 3],
                v[n + 4],
                v[n + 5],
            ));
            (v[..n].to_vec(), Iso3::from_parts(p.into(), r))
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let (hm, hq) = humanoid();
    let pm = panda();
    // The mid-point of the Panda's limits, as in the shared protocol.
    let pchain = Chain::by_name(&pm, "panda_link0", "panda_link8").unwrap();
    let pq = {
        let ik = ArmIk::new(&pm, &pchain).unwrap();
        let mut mid = vec![0.0; 7];
        ik.mid_configuration(&mut mid).unwrap();
        let mut q = pm.neutral();
        q[..7].copy_from_slice(&mid);
        q
    };
    let mut hws = Workspace::new(&hm);
    let mut pws = Workspace::new(&pm);
    c.bench_function("fk/humanoid (20 joints)", |b| {
        b.iter(|| forward_kinematics(&hm, black_box(&hq), &mut hws))
    });
    c.bench_function("fk/panda (12 joints)", |b| {
        b.iter(|| forward_kinematics(&pm, black_box(&pq), &mut pws))
    });
    let mut j = nalgebra::DMatrix::zeros(6, 7);
    c.bench_function("jacobian/panda fk+tip jacobian", |b| {
        b.iter(|| {
            forward_kinematics(&pm, black_box(&pq), &mut pws).unwrap();
            chain_jacobian(&pm, &pws, &pq, &pchain, &mut j).unwrap();
        })
    });
    let hchain = Chain::by_name(&hm, "lToeJoint_end", "lWrist_end").unwrap();
    let mut hj = nalgebra::DMatrix::zeros(6, hchain.nv(&hm).unwrap());
    c.bench_function("jacobian/humanoid toe->wrist fk+jacobian", |b| {
        b.iter(|| {
            forward_kinematics(&hm, black_box(&hq), &mut hws).unwrap();
            chain_jacobian(&hm, &hws, &hq, &hchain, &mut hj).unwrap();
        })
    });
    // One differential step: a solve capped at one iteration (includes validation and the
    // initial FK + stack).
    let tgt = targets("bench/panda.csv", 7);
    let goal = Goal::new(pm.frame("panda_link8").unwrap(), Target::Pose(tgt[0].1));
    let opts = SolveOptions {
        max_iterations: 1,
        ..Default::default()
    };
    let prob = Problem::new(&pm, pm.frame("panda_link0").unwrap(), vec![goal], opts).unwrap();
    let mut lm = Differential::lm();
    let mut q = pq.clone();
    c.bench_function("step/panda generic LM, one iteration", |b| {
        b.iter(|| {
            q.copy_from_slice(&pq);
            lm.solve(&pm, &prob, &mut pws, &mut q).unwrap()
        })
    });
    // The arm fast path on the shared target set, cycling over targets.
    let mut ik = ArmIk::new(&pm, &pchain).unwrap();
    let mut mid = vec![0.0; 7];
    ik.mid_configuration(&mut mid).unwrap();
    let mut out = vec![0.0; 7];
    let mut i = 0;
    c.bench_function(
        "arm/panda pose solve from mid (cycling 1000 targets)",
        |b| {
            b.iter(|| {
                i = (i + 1) % tgt.len();
                ik.solve(&tgt[i].1, &mid, &mut out).unwrap()
            })
        },
    );
}

/// The UR5's closed form, every solution of a pose (as `sinew bench analytic ur5` times it),
/// on the shared target set: one target solved over and over, and the targets in turn.
fn closed_form(c: &mut Criterion) {
    let m = load_urdf(&data("urdf/ur5.urdf"), &UrdfOptions::default())
        .unwrap()
        .model;
    let chain = Chain::by_name(&m, "base_link", "tool0").unwrap();
    let ik = ClosedForm::new(&SerialChain::new(&m, &chain).unwrap()).unwrap();
    let tgt = targets("bench/ur5.csv", 6);
    let mut sols = Solutions::default();
    c.bench_function("closed_form/ur5 all solutions, one target", |b| {
        b.iter(|| {
            ik.solve(black_box(&tgt[0].1), None, &mut sols).unwrap();
            black_box(sols.len())
        })
    });
    let mut i = 0;
    c.bench_function(
        "closed_form/ur5 all solutions (cycling 1000 targets)",
        |b| {
            b.iter(|| {
                i = (i + 1) % tgt.len();
                ik.solve(black_box(&tgt[i].1), None, &mut sols).unwrap();
                black_box(sols.len())
            })
        },
    );
}

criterion_group!(benches, bench, closed_form);
criterion_main!(benches);
