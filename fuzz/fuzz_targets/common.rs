//! Shared by the fuzz targets: the built-in humanoid, and the checks of each reader's contract.
#![allow(dead_code)]

use sinew::io::bvh::{Bvh, BvhOptions, from_text};
use sinew::kinematics::{Workspace, forward_kinematics};
use sinew::model::{FrameId, Model};
use std::sync::LazyLock;

/// The GAMES-105 walk (the CLI's `humanoid`), loaded once.
pub static HUMANOID: LazyLock<Bvh> = LazyLock::new(|| {
    from_text(
        include_str!("../../data/bvh/games105_walk60.bvh"),
        "games105_walk60",
        &BvhOptions::default(),
    )
    .expect("the built-in clip loads")
});

/// Forward kinematics of `q` gives a finite pose for every frame of the model.
pub fn assert_finite_fk(m: &Model, q: &[f64]) {
    assert!(q.iter().all(|v| v.is_finite()), "non-finite configuration");
    let mut ws = Workspace::new(m);
    forward_kinematics(m, q, &mut ws).expect("forward kinematics of a configuration of the model");
    for i in 0..m.frames().len() {
        let x = ws.frame_pose(m, FrameId(i)).unwrap();
        let ok = x.translation.vector.iter().all(|v| v.is_finite())
            && x.rotation.coords.iter().all(|v| v.is_finite());
        assert!(ok, "frame {} is not finite: {x:?}", m.frames()[i].name);
    }
}

/// A loaded model goes through forward kinematics at rest and at random configurations.
pub fn assert_model_fk(m: &Model) {
    assert_finite_fk(m, &m.neutral());
    for seed in 1..3 {
        assert_finite_fk(m, &m.random(seed));
    }
}

/// Every `line N` an error message names lies in the text.
pub fn assert_lines_in(text: &str, message: &str) {
    assert!(!message.is_empty(), "empty error message");
    let lines = text.split('\n').count();
    for (i, _) in message.match_indices("line ") {
        let digits: String = message[i + 5..]
            .chars()
            .take_while(|c| c.is_ascii_digit())
            .collect();
        if let Ok(n) = digits.parse::<usize>() {
            assert!(n >= 1 && n <= lines, "error line {n} of {lines}: {message}");
        }
    }
}

/// Each loop of a loaded model has a finite error at rest and at random configurations, and its
/// tasks can be made or are refused with an error.
pub fn assert_closures_finite(m: &Model, closures: &[sinew::task::Closure]) {
    let mut ws = Workspace::new(m);
    for q in [m.neutral(), m.random(1)] {
        forward_kinematics(m, &q, &mut ws)
            .expect("forward kinematics of a configuration of the model");
        for c in closures {
            let e = c
                .error(m, &ws)
                .expect("a loop of the model at a workspace of the model");
            assert!(
                e.distance.is_finite() && e.angle.is_finite(),
                "loop {}: {e:?}",
                c.name
            );
        }
    }
    if let Some(base) = (0..m.frames().len()).find(|&i| m.frames()[i].joint.is_none()) {
        for c in closures {
            let _ = c.tasks(m, FrameId(base));
        }
    }
}
