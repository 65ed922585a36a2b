//! The full-body rig per frame: both hands, both feet and a head look-at, solved frame after
//! frame of a clip (warm-started), on the GAMES-105, CMU (3dsMax) and CMU-DAZ characters; and the
//! same with a chest goal (spine stage) and with the whole-body pass.
#![allow(missing_docs)] // the criterion macros generate undocumented items

use criterion::{Criterion, criterion_group, criterion_main};
use sinew::humanoid::{HumanoidMap, Role, Side};
use sinew::io::bvh::{Bvh, BvhOptions, load_bvh};
use sinew::kinematics::{Workspace, forward_kinematics};
use sinew::limit::anatomical::{AnatomicalLimits, LimitPreset};
use sinew::math::{Real, Vec3};
use sinew::rig::{EffectorGoal, Rig, RigDesc};
use std::hint::black_box;
use std::path::Path;

const EFFECTORS: [Role; 5] = [
    Role::Hand(Side::Left),
    Role::Hand(Side::Right),
    Role::Foot(Side::Left),
    Role::Foot(Side::Right),
    Role::Chest,
];

/// Per frame: targets for the four limbs and the chest a few centimetres off the clip, and a
/// look-at point ahead of the head (fixed-seed offsets scaled by the leg length).
fn targets(bvh: &Bvh, map: &HumanoidMap, scale: Real) -> Vec<[Vec3; 6]> {
    let m = &bvh.model;
    let mut ws = Workspace::new(m);
    let mut rng = sinew::math::Rng::new(42);
    bvh.clip
        .frames
        .iter()
        .map(|q| {
            forward_kinematics(m, q, &mut ws).unwrap();
            let body = map.body_frame(m).unwrap();
            let mut t = [Vec3::zeros(); 6];
            for (k, r) in EFFECTORS.iter().enumerate() {
                let p = ws
                    .joint_pose(map.get(*r).unwrap())
                    .unwrap()
                    .translation
                    .vector;
                let d = Vec3::new(rng.normal(), rng.normal(), rng.normal()) * (0.03 * scale);
                t[k] = p + d;
            }
            let head = ws
                .joint_pose(map.get(Role::Head).unwrap())
                .unwrap()
                .translation
                .vector;
            t[5] = head + (body.forward + body.left * 0.3) * scale;
            t
        })
        .collect()
}

fn bench_clip(c: &mut Criterion, rel: &str, label: &str) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(rel);
    let bvh = load_bvh(&path, &BvhOptions::default()).unwrap();
    let m = &bvh.model;
    let map = HumanoidMap::detect(m).unwrap();
    let limits = AnatomicalLimits::new(m, &map, &LimitPreset::humanoid()).unwrap();
    for (variant, desc, chest) in [
        ("hands+feet+look-at", RigDesc::humanoid(), false),
        ("+chest (spine DLS)", RigDesc::humanoid(), true),
        (
            "+whole-body DLS",
            RigDesc::humanoid().with_whole_body(0.05, 10),
            false,
        ),
    ] {
        let mut rig = Rig::new(m, map.clone(), limits.clone(), desc).unwrap();
        let goals = targets(&bvh, &map, rig.scale());
        let mut ws = Workspace::new(m);
        let mut q = bvh.clip.frames[0].clone();
        let n = bvh.clip.len();
        let mut f = 0;
        c.bench_function(&format!("rig {label} {variant}"), |b| {
            b.iter(|| {
                f = (f + 1) % n;
                q.copy_from_slice(&bvh.clip.frames[f]);
                let t = &goals[f];
                for (k, r) in EFFECTORS.iter().enumerate().take(if chest { 5 } else { 4 }) {
                    *rig.goal_mut(*r).unwrap() = EffectorGoal::at(t[k]);
                }
                rig.set_look_at(Some(t[5]), 1.0);
                black_box(rig.solve(&mut ws, &mut q).unwrap());
            })
        });
    }
}

fn rig(c: &mut Criterion) {
    bench_clip(c, "data/bvh/games105_walk60.bvh", "G105 (20 joints)");
    bench_clip(c, "data/bvh/cmu_131_01.bvh", "CMU-MAX (31 joints)");
    bench_clip(c, "data/bvh/cmu_daz_02_02.bvh", "CMU-DAZ (43 joints)");
}

criterion_group!(benches, rig);
criterion_main!(benches);
