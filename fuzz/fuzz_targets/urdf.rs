//! Any bytes, read as (lossy) UTF-8, must give a model or an error, never a panic or a crash.
//! A loaded model goes through forward kinematics with finite results; every line an error
//! names lies in the text.
#![no_main]

use libfuzzer_sys::fuzz_target;
use sinew::io::urdf::{LinkNameClash, MimicPolicy, UrdfOptions, parse_urdf};

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    for mimic in [MimicPolicy::Freeze, MimicPolicy::Refuse] {
        let opts = UrdfOptions {
            mimic,
            link_name_clash: LinkNameClash::RenameLink,
            ..Default::default()
        };
        match parse_urdf(&text, &opts) {
            Ok(load) => common::assert_model_fk(&load.model),
            Err(e) => common::assert_lines_in(&text, &e.to_string()),
        }
    }
});
