//! Any bytes, read as (lossy) UTF-8, to the anatomical limit preset reader
//! (`LimitPreset::from_json`). Whatever loads must resolve onto the built-in humanoid with finite
//! limits, and a rig with those limits must solve a hand goal with a finite pose.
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
    let preset = match LimitPreset::from_json(&text) {
        Ok(p) => p,
        Err(e) => {
            assert!(!e.to_string().is_empty());
            return;
        }
    };
    let h = &*common::HUMANOID;
    let m = &h.model;
    let map = HumanoidMap::detect(m).expect("the humanoid's map");
    let limits = AnatomicalLimits::new(m, &map, &preset).expect("the humanoid's own map");
    for (i, _) in m.joints().iter().enumerate() {
        if let Some(l) = limits.get(sinew::model::JointId(i)) {
            let text = format!("{l:?}");
            assert!(!text.contains("NaN") && !text.contains("inf"), "{text}");
        }
    }
    let Ok(mut rig) = Rig::new(m, map.clone(), limits, RigDesc::humanoid()) else {
        return;
    };
    let q0 = &h.clip.frames[0];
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
        common::assert_finite_fk(m, &q);
    }
});
