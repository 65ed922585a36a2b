//! Any bytes, read as (lossy) UTF-8, must give an SDF model or an error, never a panic, a hang
//! or unbounded memory. A loaded model goes through forward kinematics with finite results and
//! its loops' errors are finite; every line an error names lies in the text.
#![no_main]

use libfuzzer_sys::fuzz_target;
use sinew::io::sdf::{SdfOptions, parse_sdf};

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    match parse_sdf(&text, &SdfOptions::default()) {
        Ok(load) => {
            common::assert_model_fk(&load.model);
            common::assert_closures_finite(&load.model, &load.closures);
        }
        Err(e) => common::assert_lines_in(&text, &e.to_string()),
    }
});
