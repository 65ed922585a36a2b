//! Any bytes, read as (lossy) UTF-8, must give a model or an error, never a panic or a crash.
#![no_main]

use libfuzzer_sys::fuzz_target;
use sinew::io::urdf::{LinkNameClash, MimicPolicy, UrdfOptions, parse_urdf};
use sinew::kinematics::{Workspace, forward_kinematics};

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    for mimic in [MimicPolicy::Freeze, MimicPolicy::Refuse] {
        let opts = UrdfOptions {
            mimic,
            link_name_clash: LinkNameClash::RenameLink,
            ..Default::default()
        };
        if let Ok(load) = parse_urdf(&text, &opts) {
            // A loaded model goes through forward kinematics.
            let m = &load.model;
            let mut ws = Workspace::new(m);
            forward_kinematics(m, &m.neutral(), &mut ws);
            forward_kinematics(m, &m.random(1), &mut ws);
        }
    }
});
