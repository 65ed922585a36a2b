//! Feeds arbitrary bytes to the glTF / GLB reader (`sinew::io::gltf::from_slice`, with no folder
//! to read buffer files from). Whatever loads goes through forward kinematics (every clip frame
//! and random configurations) with finite results and is written back (the edited-file writer,
//! as GLB and as glTF JSON, and the new-GLB writer), and what is written reads back with the same
//! number of frames; errors are non-empty.
#![no_main]

use libfuzzer_sys::fuzz_target;
use sinew::io::gltf::{GltfOptions, from_slice, write_new};
use std::path::Path;

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    let opts = GltfOptions {
        max_file_size: 4_000_000,
        ..GltfOptions::default()
    };
    match from_slice(data, Path::new("fuzz.glb"), "fuzz", &opts) {
        Ok(g) => {
            for q in &g.clip.frames {
                common::assert_finite_fk(&g.model, q);
            }
            common::assert_model_fk(&g.model);
            if g.clip.is_empty() {
                return;
            }
            for glb in [true, false] {
                let bytes = g
                    .write_edited(&g.clip.frames, g.clip.frame_time, glb)
                    .unwrap_or_else(|e| panic!("a loaded clip cannot be written back: {e}"));
                let again = from_slice(&bytes, Path::new("again.glb"), "again", &opts)
                    .unwrap_or_else(|e| panic!("a written file does not read back: {e}"));
                assert_eq!(again.clip.len(), g.clip.len(), "frames lost in writing");
            }
            let bytes = write_new(&g.model, &g.clip.frames, g.clip.frame_time, "fuzz")
                .unwrap_or_else(|e| panic!("a loaded clip cannot be written as a new GLB: {e}"));
            let again = from_slice(&bytes, Path::new("new.glb"), "new", &opts)
                .unwrap_or_else(|e| panic!("a new GLB does not read back: {e}"));
            assert_eq!(again.clip.len(), g.clip.len(), "frames lost in a new GLB");
        }
        Err(e) => assert!(!e.to_string().is_empty()),
    }
});
