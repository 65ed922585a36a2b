//! Any bytes, read as (lossy) UTF-8, to the humanoid map reader used by `sinew edit --map`
//! (`HumanoidMap::from_json` on the built-in humanoid). Whatever loads names joints of the model,
//! gives a finite body frame, and, when a rig builds on it, a finite solved pose.
#![no_main]

use libfuzzer_sys::fuzz_target;
use sinew::humanoid::HumanoidMap;
use sinew::kinematics::Workspace;
use sinew::limit::anatomical::{AnatomicalLimits, LimitPreset};
use sinew::rig::{Rig, RigDesc};

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let h = &*common::HUMANOID;
    let m = &h.model;
    let map = match HumanoidMap::from_json(m, &text) {
        Ok(map) => map,
        Err(e) => {
            assert!(!e.to_string().is_empty());
            return;
        }
    };
    for (_, j) in map.roles() {
        assert!(j.0 < m.joints().len());
    }
    let body = map.body_frame(m).expect("a map read for the model names its joints");
    let text = format!("{body:?}");
    assert!(!text.contains("NaN") && !text.contains("inf"), "{text}");
    let limits = AnatomicalLimits::new(m, &map, &LimitPreset::humanoid())
        .expect("a map read for the model names its joints");
    let Ok(mut rig) = Rig::new(m, map, limits, RigDesc::humanoid()) else {
        return;
    };
    let mut q = h.clip.frames[0].clone();
    let mut ws = Workspace::new(m);
    if rig.solve(&mut ws, &mut q).is_ok() {
        common::assert_finite_fk(m, &q);
    }
});
