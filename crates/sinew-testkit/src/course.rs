//! The GAMES-105 lab-1 course tasks on the course's humanoid (`data/bvh/games105_walk60.bvh` in
//! its rest pose, root at the origin), as `sinew bench` and the tests solve them.

use sinew::math::Real;

/// A course task: label, base frame, position goals (frame, world point [m]).
pub type CourseTask = (
    &'static str,
    &'static str,
    &'static [(&'static str, [Real; 3])],
);

/// The three course tasks: (a) base `RootJoint`, left hand; (b) base left toe, left hand;
/// (c) base left toe, both hands.
pub const COURSE_TASKS: [CourseTask; 3] = [
    (
        "course task (a): base RootJoint, left hand",
        "RootJoint",
        &[("lWrist_end", [0.5, 0.75, 0.5])],
    ),
    (
        "course task (b): base left toe, left hand",
        "lToeJoint_end",
        &[("lWrist_end", [0.5, 0.5, 0.5])],
    ),
    (
        "course task (c): base left toe, both hands",
        "lToeJoint_end",
        &[
            ("lWrist_end", [0.5, 0.5, 0.5]),
            ("rWrist_end", [0.0, 0.5, 0.5]),
        ],
    ),
];
