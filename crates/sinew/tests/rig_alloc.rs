//! The rig allocates nothing per frame after warm-up: every stage (pull, spine, four limbs,
//! look-at with eyes, whole-body pass with a pin) over a clip, counted by a global allocator.

use sinew::humanoid::{HumanoidMap, Role, Side};
use sinew::io::bvh::{BvhOptions, load_bvh};
use sinew::kinematics::{Workspace, forward_kinematics};
use sinew::limit::anatomical::{AnatomicalLimits, LimitPreset};
use sinew::math::Vec3;
use sinew::rig::{EffectorGoal, Rig, RigDesc};
use sinew_testkit::alloc::allocs_here;
use std::path::Path;

#[global_allocator]
static GLOBAL: sinew_testkit::alloc::Counting = sinew_testkit::alloc::Counting;

#[test]
fn solving_frames_after_warm_up_allocates_nothing() {
    for (rel, hand_end) in [
        ("data/bvh/cmu_daz_02_02.bvh", "lHand"),
        ("data/bvh/games105_walk60.bvh", "lWrist_end"),
    ] {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../..")
            .join(rel);
        let bvh = load_bvh(&path, &BvhOptions::default()).unwrap();
        let m = &bvh.model;
        let map = HumanoidMap::detect(m).unwrap();
        let limits = AnatomicalLimits::new(m, &map, &LimitPreset::humanoid()).unwrap();
        let desc = RigDesc::humanoid().with_whole_body(0.05, 10);
        let mut rig = Rig::new(m, map.clone(), limits, desc).unwrap();
        let elbow = m
            .joint_frame(map.get(Role::Forearm(Side::Right)).unwrap())
            .unwrap();
        let pin = rig.add_pin(elbow).unwrap();
        rig.set_effector(Role::Hand(Side::Left), m.frame(hand_end).unwrap())
            .unwrap();
        let mut ws = Workspace::new(m);
        let mut q = bvh.clip.frames[0].clone();
        let n = bvh.clip.len();
        // Targets: every effector a little off where the clip has it.
        let targets: Vec<Vec<Vec3>> = bvh
            .clip
            .frames
            .iter()
            .map(|f| {
                forward_kinematics(m, f, &mut ws).unwrap();
                let mut v: Vec<Vec3> = [
                    Role::Hand(Side::Left),
                    Role::Hand(Side::Right),
                    Role::Foot(Side::Left),
                    Role::Foot(Side::Right),
                    Role::Chest,
                    Role::Head,
                ]
                .iter()
                .map(|r| {
                    ws.joint_pose(map.get(*r).unwrap())
                        .unwrap()
                        .translation
                        .vector
                })
                .collect();
                v.push(ws.frame_position(m, elbow).unwrap());
                let s = rig.scale();
                v[0] += Vec3::new(0.05, 0.05, 0.1) * s;
                v[2] += Vec3::new(0.0, 0.02, 0.03) * s;
                v[4] += Vec3::new(0.0, -0.01, 0.02) * s;
                v[5] += Vec3::new(0.2, 0.0, 1.0) * s;
                v[6] += Vec3::new(0.0, -0.02, 0.02) * s;
                v
            })
            .collect();
        let frame = |f: usize, rig: &mut Rig, q: &mut Vec<f64>, ws: &mut Workspace| {
            q.copy_from_slice(&bvh.clip.frames[f]);
            let t = &targets[f];
            for (k, r) in [
                Role::Hand(Side::Left),
                Role::Hand(Side::Right),
                Role::Foot(Side::Left),
                Role::Foot(Side::Right),
                Role::Chest,
            ]
            .iter()
            .enumerate()
            {
                *rig.goal_mut(*r).unwrap() = EffectorGoal {
                    pull: if k == 2 { 1.0 } else { 0.0 },
                    ..EffectorGoal::at(t[k])
                };
            }
            rig.set_look_at(Some(t[5]), 1.0);
            *rig.pin_mut(pin).unwrap() = EffectorGoal::at(t[6]);
            rig.solve(ws, q).unwrap();
        };
        for f in 0..5 {
            frame(f, &mut rig, &mut q, &mut ws);
        }
        let before = allocs_here();
        for f in 5..n.min(60) {
            frame(f, &mut rig, &mut q, &mut ws);
        }
        let after = allocs_here();
        assert_eq!(after - before, 0, "{rel}: {} allocations", after - before);
    }
}
