//! Feeds arbitrary bytes, read as lossy UTF-8, to the BVH parser and loader. Whatever parses must
//! write and parse back to the same document; whatever loads goes through forward kinematics
//! (every frame of the clip and random configurations) with finite results; errors point at a
//! line of the input.
#![no_main]

use libfuzzer_sys::fuzz_target;
use sinew::io::bvh::{self, BvhLoadError, BvhOptions, from_text};

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    match bvh::parse(&text) {
        Ok(doc) => {
            let written = bvh::to_string(&doc)
                .unwrap_or_else(|e| panic!("a parsed document cannot be written: {e}"));
            let again = bvh::parse(&written)
                .unwrap_or_else(|e| panic!("written document does not parse: {e}\n{written}"));
            assert!(again == doc, "written document parses differently");
        }
        Err(e) => {
            let lines = text.split('\n').count();
            assert!(
                e.line >= 1 && e.line <= lines,
                "error line {} of {lines}",
                e.line
            );
            assert!(!e.message.is_empty());
        }
    }
    for opts in [
        BvhOptions::default(),
        BvhOptions {
            scale: 0.01,
            euler_as_revolute: true,
            ..BvhOptions::default()
        },
    ] {
        match from_text(&text, "fuzz", &opts) {
            Ok(b) => {
                for q in &b.clip.frames {
                    common::assert_finite_fk(&b.model, q);
                }
                common::assert_model_fk(&b.model);
            }
            Err(BvhLoadError::Parse { error, .. }) => {
                common::assert_lines_in(&text, &format!("line {}: {}", error.line, error.message))
            }
            Err(e) => assert!(!e.to_string().is_empty()),
        }
    }
});
