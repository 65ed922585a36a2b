//! Any bytes, read as (lossy) UTF-8, must give an MJCF model or an error, never a panic, a hang
//! or unbounded memory. A loaded model goes through forward kinematics with finite results, its
//! MuJoCo `qpos` converts both ways, and its loops' errors are finite; every line an error names
//! lies in the text.
#![no_main]

use libfuzzer_sys::fuzz_target;
use sinew::io::mjcf::{MjcfOptions, parse_mjcf};

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    match parse_mjcf(&text, &MjcfOptions::default()) {
        Ok(load) => {
            let m = &load.model;
            common::assert_model_fk(m);
            let qpos = load.qpos_from_config(&m.neutral()).expect("the neutral pose converts");
            let q = load.config_from_qpos(&qpos).expect("and back");
            common::assert_finite_fk(m, &q);
            common::assert_closures_finite(m, &load.closures);
        }
        Err(e) => common::assert_lines_in(&text, &e.to_string()),
    }
});
