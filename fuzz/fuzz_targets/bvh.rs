//! Feeds arbitrary bytes, read as lossy UTF-8, to the BVH parser. Whatever parses must
//! write and parse back to the same document.
#![no_main]

use libfuzzer_sys::fuzz_target;
use sinew::io::bvh;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    match bvh::parse(&text) {
        Ok(doc) => {
            let written = bvh::to_string(&doc);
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
});
