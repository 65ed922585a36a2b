//! The full-body rig tracking a clip frame by frame with its limbs warm-started from the previous
//! frame's solution: targets the rig reached from the clip pose are reached again from the warm
//! pose, without knees or elbows bending the wrong way or flipping.

use sinew::humanoid::{Role, Side};
use sinew::io::bvh::{Bvh, BvhOptions, load_bvh};
use sinew::kinematics::{Workspace, forward_kinematics};
use sinew::math::{Real, Vec3};
use sinew::model::JointId;
use sinew::rig::{EffectorGoal, Rig};
use std::path::Path;

fn load(rel: &str) -> Bvh {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(rel);
    load_bvh(&p, &BvhOptions::default()).expect("repository clip loads")
}

const TIPS: [Role; 4] = [
    Role::Hand(Side::Left),
    Role::Hand(Side::Right),
    Role::Foot(Side::Left),
    Role::Foot(Side::Right),
];

/// The worst effector error of each frame when the clip is tracked with the limbs warm-started
/// from the previous frame, toward targets the rig reached from the clip pose (with a look-at
/// ahead of the head), plus the warm solutions.
struct Tracking {
    worst: Vec<(usize, Role, Real, bool)>,
    solved: Vec<Vec<Real>>,
}

fn track(bvh: &Bvh) -> Tracking {
    let m = &bvh.model;
    let mut rig = Rig::humanoid(m).unwrap();
    let map = rig.map().clone();
    let tips: Vec<JointId> = TIPS.iter().map(|r| map.require(*r).unwrap()).collect();
    let head = map.require(Role::Head).unwrap();
    let mut limb_joints = Vec::new();
    for tip in TIPS {
        let (u, mid, t) = rig.limb_joints(tip).unwrap();
        limb_joints.extend([u, mid, t]);
    }
    let mut ws = Workspace::new(m);
    let set_goals = |rig: &mut Rig, targets: &[Vec3], look: Vec3| {
        for (r, t) in TIPS.iter().zip(targets) {
            *rig.goal_mut(*r).unwrap() = EffectorGoal::at(*t);
        }
        rig.set_look_at(Some(look), 1.0);
    };
    let mut out = Tracking {
        worst: Vec::new(),
        solved: Vec::new(),
    };
    let mut prev = bvh.clip.frames[0].clone();
    for (f, frame) in bvh.clip.frames.iter().enumerate() {
        // Targets the rig can reach: where it puts the hands and feet from the clip pose.
        forward_kinematics(m, frame, &mut ws).unwrap();
        let body = map.body_frame(m).unwrap();
        let look = ws.joint_pose(head).unwrap().translation.vector + body.forward + body.left * 0.3;
        let clip_targets: Vec<Vec3> = tips
            .iter()
            .map(|&j| ws.joint_pose(j).unwrap().translation.vector)
            .collect();
        set_goals(&mut rig, &clip_targets, look);
        let mut q = frame.clone();
        rig.solve(&mut ws, &mut q).unwrap();
        let targets: Vec<Vec3> = tips
            .iter()
            .map(|&j| ws.joint_pose(j).unwrap().translation.vector)
            .collect();
        // The same targets, the limbs starting where the previous frame left them.
        set_goals(&mut rig, &targets, look);
        let mut q = frame.clone();
        for &j in &limb_joints {
            let jt = m.joint(j).unwrap();
            let r = jt.q_index..jt.q_index + jt.kind.nq();
            q[r.clone()].copy_from_slice(&prev[r]);
        }
        rig.solve(&mut ws, &mut q).unwrap();
        let mut worst = (f, TIPS[0], 0.0, true);
        for (k, &j) in tips.iter().enumerate() {
            let e = (ws.joint_pose(j).unwrap().translation.vector - targets[k]).norm();
            if e > worst.2 {
                let reached = rig.limb_error(TIPS[k]).unwrap().2;
                worst = (f, TIPS[k], e, reached);
            }
        }
        out.worst.push(worst);
        prev.copy_from_slice(&q);
        out.solved.push(q);
    }
    out
}

#[test]
fn warm_started_limbs_reach_the_targets_reached_from_the_clip_pose() {
    for rel in [
        "data/bvh/games105_walk60.bvh",
        "data/bvh/games105_walk_and_turn_right.bvh",
    ] {
        let bvh = load(rel);
        let t = track(&bvh);
        let failed: Vec<_> = t.worst.iter().filter(|w| w.2 > 1e-4).collect();
        assert!(
            failed.is_empty(),
            "{rel}: {} of {} frames miss a target by more than 1e-4, e.g. {:?}",
            failed.len(),
            t.worst.len(),
            &failed[..failed.len().min(5)]
        );
        let map = sinew::humanoid::HumanoidMap::detect(&bvh.model).unwrap();
        for (limb, side) in
            sinew::motion::metrics::limb_bend_sides(&bvh.model, &map, &t.solved).unwrap()
        {
            assert_eq!(side.wrong_side, 0, "{rel}: {limb} bent backward: {side:?}");
            assert_eq!(side.flips, 0, "{rel}: {limb} flipped: {side:?}");
        }
    }
}
