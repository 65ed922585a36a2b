//! Any bytes, read as (lossy) UTF-8, to the rig description reader (`RigDesc::from_json`).
//! Whatever loads and builds a rig on the built-in humanoid must solve a hand goal from clip
//! frame 0 with a finite pose (through forward kinematics) and a finite report.
#![no_main]

use libfuzzer_sys::fuzz_target;
use sinew::humanoid::{HumanoidMap, Role, Side};
use sinew::kinematics::{Workspace, forward_kinematics};
use sinew::limit::anatomical::{AnatomicalLimits, LimitPreset};
use sinew::math::Vec3;
use sinew::rig::{Rig, RigDesc};

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let desc = match RigDesc::from_json(&text) {
        Ok(d) => d,
        Err(e) => {
            assert!(!e.to_string().is_empty());
            return;
        }
    };
    let again = RigDesc::from_json(&desc.to_json()).expect("a written description reads back");
    assert_eq!(again, desc);
    let h = &*common::HUMANOID;
    let m = &h.model;
    let map = HumanoidMap::detect(m).expect("the humanoid's map");
    let limits = AnatomicalLimits::new(m, &map, &LimitPreset::humanoid())
        .expect("the humanoid's own map");
    let Ok(mut rig) = Rig::new(m, map.clone(), limits, desc) else {
        return;
    };
    solve_hand(&mut rig, m, &map, &h.clip.frames[0]);
});

/// Moves the left hand 10 cm forward and down and solves; the result must be finite.
fn solve_hand(rig: &mut Rig, m: &sinew::model::Model, map: &HumanoidMap, q0: &[f64]) {
    let mut ws = Workspace::new(m);
    forward_kinematics(m, q0, &mut ws).expect("forward kinematics of a configuration of the model");
    let hand = map.require(Role::Hand(Side::Left)).expect("a left hand");
    let target = ws.joint_pose(hand).unwrap().translation.vector + Vec3::new(0.0, -0.1, 0.1);
    if let Some(goal) = rig.goal_mut(Role::Hand(Side::Left)) {
        goal.position = Some(target);
    }
    let mut q = q0.to_vec();
    if let Ok(report) = rig.solve(&mut ws, &mut q) {
        assert!(report.position_error.is_finite(), "{report:?}");
        assert!(report.rotation_error.is_finite(), "{report:?}");
        common::assert_finite_fk(m, &q);
    }
}
