//! A model whose forward kinematics overflows: every solver refuses it with a typed error instead
//! of reporting a status (never `converged`, never a NaN error).

use sinew::kinematics::Workspace;
use sinew::math::{Iso3, Vec3};
use sinew::model::{JointKind, ModelBuilder};
use sinew::solver::analytic::TwoBone;
use sinew::solver::ccd::Ccd;
use sinew::solver::fabrik::Fabrik;
use sinew::solver::{Differential, Problem, SolveError, Solver, StepRule, Target};

#[test]
fn overflowing_forward_kinematics_is_an_error_for_every_solver() {
    // Two links of 1e308: the tip's world position is 2e308, which is infinite.
    let mut b = ModelBuilder::new("huge");
    b.frame("base", None, Iso3::identity());
    b.joint("a", None, JointKind::Spherical, Iso3::identity());
    b.joint(
        "b",
        Some("a"),
        JointKind::Spherical,
        Iso3::translation(1e308, 0.0, 0.0),
    );
    b.frame("tip", Some("b"), Iso3::translation(1e308, 0.0, 0.0));
    let m = b.finish().unwrap();
    let p = Problem::from_names(
        &m,
        "base",
        &[("tip", Target::Position(Vec3::new(0.0, 1.0, 0.0)))],
    )
    .unwrap();
    let mut solvers: Vec<(&str, Box<dyn Solver>)> = vec![
        ("two-bone", Box::new(TwoBone::new())),
        ("ccd", Box::new(Ccd::new())),
        ("fabrik", Box::new(Fabrik::new())),
    ];
    for name in ["jt", "pinv", "dls", "sdls", "lm", "gd"] {
        solvers.push((
            name,
            Box::new(Differential::new(StepRule::from_name(name).unwrap())),
        ));
    }
    for (name, s) in &mut solvers {
        let mut ws = Workspace::new(&m);
        let mut q = m.neutral();
        match s.solve(&m, &p, &mut ws, &mut q) {
            Err(SolveError::NonFinite { frame, .. }) => assert_eq!(frame, "tip"),
            other => panic!("{name}: {other:?}"),
        }
    }
}
