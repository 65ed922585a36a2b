//! Any bytes, read as (lossy) UTF-8, to the pose-prior JSON reader (`PosePrior::from_json`).
//! Whatever loads must write and read back to the same prior, and, when it binds to the built-in
//! humanoid, give finite mean poses (through forward kinematics) and a finite negative
//! log-likelihood at rest and at each mean pose.
#![no_main]

use libfuzzer_sys::fuzz_target;
use sinew::prior::PosePrior;

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let prior = match PosePrior::from_json(&text) {
        Ok(p) => p,
        Err(e) => {
            assert!(!e.to_string().is_empty());
            return;
        }
    };
    let again = PosePrior::from_json(&prior.to_json())
        .unwrap_or_else(|e| panic!("a written prior does not read back: {e}"));
    assert_eq!(again.to_json(), prior.to_json(), "written prior reads differently");
    let m = &common::HUMANOID.model;
    if prior.bind(m).is_err() {
        return;
    }
    let nll = prior.nll(m, &m.neutral()).expect("bound");
    assert!(nll.is_finite(), "negative log-likelihood {nll} at rest");
    for k in 0..prior.mixture().len() {
        if let Ok(q) = prior.mean_pose(m, k) {
            common::assert_finite_fk(m, &q);
            let nll = prior.nll(m, &q).expect("bound");
            assert!(nll.is_finite(), "negative log-likelihood {nll} at mean {k}");
        }
    }
});
