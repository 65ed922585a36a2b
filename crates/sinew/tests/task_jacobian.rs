//! Every goal's analytic Jacobian against central finite differences of its residual.

use nalgebra::DMatrix;
use sinew::kinematics::{Workspace, anchor_base, forward_kinematics};
use sinew::math::{Iso3, Real, Rng, Vec3};
use sinew::model::Model;
use sinew::solver::{Goal, Problem, SolveOptions, Target};
use sinew::task::{NO_COLUMN, goal_jacobian, goal_residual};

#[path = "kinematics.rs"]
#[allow(dead_code)]
mod kin;

/// FD Jacobian of goal `gi` of `p` at `q` over the problem's DOFs.
pub fn fd(model: &Model, p: &Problem, gi: usize, q: &[Real], h: Real) -> DMatrix<Real> {
    let g = &p.goals()[gi];
    let cols = p.dofs();
    let mut out = DMatrix::zeros(g.rows(), cols.len());
    let mut ws = Workspace::new(model);
    forward_kinematics(model, q, &mut ws);
    let base = ws.frame_pose(model, p.base());
    let chain = &p.chains()[gi];
    let mut qp = q.to_vec();
    let mut v = vec![0.0; model.nv()];
    let mut rp = vec![0.0; 6];
    let mut rm = vec![0.0; 6];
    for (c, &vi) in cols.iter().enumerate() {
        for (sign, r) in [(1.0, &mut rp), (-1.0, &mut rm)] {
            v[vi] = sign * h;
            model.integrate(q, &v, &mut qp);
            forward_kinematics(model, &qp, &mut ws);
            anchor_base(model, &mut qp, &mut ws, chain, &base);
            goal_residual(model, &ws, g, r);
        }
        v[vi] = 0.0;
        for r in 0..g.rows() {
            out[(r, c)] = (rp[r] - rm[r]) / (2.0 * h);
        }
    }
    out
}

/// Analytic Jacobian of goal `gi` of `p` at `q` over the problem DOFs.
pub fn analytic(model: &Model, p: &Problem, gi: usize, q: &[Real]) -> DMatrix<Real> {
    let g = &p.goals()[gi];
    let mut ws = Workspace::new(model);
    forward_kinematics(model, q, &mut ws);
    let mut col_of = vec![NO_COLUMN; model.nv()];
    for (c, &v) in p.dofs().iter().enumerate() {
        col_of[v] = c;
    }
    let mut j = DMatrix::zeros(g.rows(), p.dofs().len());
    goal_jacobian(model, &ws, q, g, &p.chains()[gi], &col_of, &mut j, 0);
    j
}

#[test]
fn goal_jacobians_match_finite_differences() {
    let m = kin::mixed_tree();
    let mut rng = Rng::new(42);
    for seed in 0..40 {
        let q = m.random(seed);
        let targets = [
            Target::Position(Vec3::new(rng.normal(), rng.normal(), rng.normal())),
            Target::Orientation(rng.rotation()),
            Target::Pose(Iso3::from_parts(
                nalgebra::Translation3::new(0.1, 0.2, 0.3),
                rng.rotation(),
            )),
            Target::Aim {
                axis: Vec3::new(0.0, 0.0, 1.0),
                point: Vec3::new(rng.normal() * 3.0, rng.normal() * 3.0, 2.0),
            },
        ];
        for base in ["root", "toe"] {
            for t in targets {
                let mut g = Goal::new(m.frame("hand").unwrap(), t);
                g.position_weight = 0.7;
                g.orientation_weight = 1.3;
                let p = Problem::new(&m, m.frame(base).unwrap(), vec![g], SolveOptions::default())
                    .unwrap();
                let a = analytic(&m, &p, 0, &q);
                let f = fd(&m, &p, 0, &q, 1e-6);
                let d = (&a - &f).abs().max();
                assert!(d < 1e-6, "seed {seed} base {base} {t:?}: {d}\n{a}\n{f}");
            }
        }
    }
}
