//! Changing a problem in place between solves: bad values and bad indices are typed errors that
//! leave the problem as it was.

use sinew::math::{Real, Vec3};
use sinew::model::{JointKind, ModelBuilder};
use sinew::solver::{Problem, SolveError};
use sinew::task::goal::Target;

fn two_goal_problem() -> (sinew::model::Model, Problem) {
    let mut b = ModelBuilder::new("arm");
    let up = sinew::math::Iso3::translation(0.0, 0.5, 0.0);
    b.joint(
        "j0",
        None,
        JointKind::Spherical,
        sinew::math::Iso3::identity(),
    )
    .joint("j1", Some("j0"), JointKind::Spherical, up)
    .joint("j2", Some("j1"), JointKind::Spherical, up)
    .frame("tip", Some("j2"), up);
    let m = b.finish().unwrap();
    let p = Problem::from_names(
        &m,
        "j0",
        &[
            ("tip", Target::Position(Vec3::new(0.3, 0.9, 0.1))),
            ("j2", Target::Position(Vec3::new(0.2, 0.7, 0.0))),
        ],
    )
    .unwrap();
    (m, p)
}

#[test]
fn weights_must_be_finite_and_non_negative_and_name_a_goal() {
    let (_, mut p) = two_goal_problem();
    p.set_weights(1, 2.0, 0.0).unwrap();
    assert_eq!(p.goals()[1].position_weight, 2.0);
    for (pos, ori) in [(Real::NAN, 1.0), (1.0, Real::INFINITY), (-1.0, 1.0)] {
        let e = p.set_weights(0, pos, ori).unwrap_err();
        assert!(
            matches!(e, SolveError::BadWeight { index: 0, .. }),
            "{pos} {ori}: {e}"
        );
        assert_eq!(p.goals()[0].position_weight, 1.0);
        assert_eq!(p.goals()[0].orientation_weight, 1.0);
    }
    let e = p.set_weights(2, 1.0, 1.0).unwrap_err();
    assert_eq!(e, SolveError::NoGoal { index: 2, goals: 2 });
    assert!(e.to_string().contains("0 to 1"), "{e}");
    let e = p
        .set_target(7, Target::Position(Vec3::new(0.0, 1.0, 0.0)))
        .unwrap_err();
    assert_eq!(e, SolveError::NoGoal { index: 7, goals: 2 });
}
