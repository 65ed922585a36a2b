//! The pose prior through the one engine: its normal-equation blocks give the same solve as its
//! rows stacked under the goals' (the form they replace), checked by forward kinematics of the
//! result at the goals and by the objective against the start's.

use nalgebra as na;
use sinew::io::bvh::{Bvh, BvhOptions, load_bvh};
use sinew::kinematics::{Workspace, forward_kinematics};
use sinew::math::{Iso3, Real, Vec3};
use sinew::model::Model;
use sinew::prior::eval::{EffectorSet, preset_effectors};
use sinew::prior::{PosePrior, PriorSolver, PriorTask};
use sinew::solver::{Differential, Problem, SolveOptions, Solver, Status, StepRule};
use sinew::task::Task;
use sinew::task::goal::{Goal, Target};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::{Path, PathBuf};

/// Counts the allocations of the current thread only (tests run in parallel threads).
struct Counting;
thread_local! {
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}
fn allocs_here() -> usize {
    ALLOCS.with(|c| c.get())
}
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
}
#[global_allocator]
static GLOBAL: Counting = Counting;

fn data(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data")
        .join(p)
}

/// The prior task seen through its rows only: no normal-equation form, so the engine stacks it.
struct Rows(PriorTask);

impl Task for Rows {
    fn rows(&self) -> usize {
        self.0.rows()
    }
    fn priority(&self) -> u8 {
        self.0.priority()
    }
    fn fits(&self, model: &Model) -> bool {
        self.0.fits(model)
    }
    fn evaluate(
        &self,
        model: &Model,
        ws: &Workspace,
        q: &[Real],
        col_of: &[usize],
        e: &mut [Real],
        jac: &mut na::DMatrixViewMut<Real>,
    ) {
        self.0.evaluate(model, ws, q, col_of, e, jac)
    }
}

/// Weight of the posture task of the second pass.
const POSTURE: Real = 0.01;

/// The whole cost the solvers minimise: half the goals' squared residual plus the prior's, plus
/// the posture's `0.5 w^2 |q (-) q_ref|^2` when the problem has it.
fn objective(m: &Model, p: &Problem, prior: &PriorTask, q: &[Real], ws: &mut Workspace) -> Real {
    let posture = if p.tasks().is_empty() {
        0.0
    } else {
        let mut d = vec![0.0; m.nv()];
        m.difference(REFERENCE.get().unwrap(), q, &mut d).unwrap();
        0.5 * POSTURE * POSTURE * d.iter().map(|x| x * x).sum::<Real>()
    };
    forward_kinematics(m, q, ws).unwrap();
    let goals: Real = p
        .goals()
        .iter()
        .map(|g| match g.target {
            Target::Position(t) => (ws.frame_position(m, g.frame).unwrap() - t).norm_squared(),
            _ => unreachable!("position goals only"),
        })
        .sum();
    0.5 * goals + prior.objective(q).unwrap() + posture
}

/// The posture task's reference configuration.
static REFERENCE: std::sync::OnceLock<Vec<Real>> = std::sync::OnceLock::new();

#[test]
fn the_prior_through_the_engine_matches_its_rows_form() {
    let walk: Bvh = load_bvh(&data("bvh/games105_walk60.bvh"), &BvhOptions::default()).unwrap();
    let prior = PosePrior::load(&data("priors/humanoid_gmm.json")).unwrap();
    let m = walk
        .model
        .with_frame("world", None, Iso3::identity())
        .unwrap();
    let eff = preset_effectors(&m, EffectorSet::Five).unwrap();
    let frames: Vec<_> = eff.frames.iter().map(|f| m.frame(f).unwrap()).collect();
    let goals = frames
        .iter()
        .map(|&f| Goal::new(f, Target::Position(Vec3::zeros())))
        .collect();
    let options = SolveOptions {
        position_tolerance: 1e-3,
        ..Default::default()
    };
    let mut problem = Problem::new(&m, m.frame("world").unwrap(), goals, options).unwrap();
    let task = || PriorTask::new(&prior, &m, 1e-6).unwrap();
    let joints: Vec<_> = task().features().joints().collect();
    problem.move_joints(&m, &joints).unwrap();
    let check = task();
    let mut normal = PriorSolver::new(task());
    let mut rows = Differential::new(StepRule::LevenbergMarquardt { lambda0: 1e-6 });
    rows.escapes = 0;
    rows.tasks.push(Box::new(Rows(task())));
    let mut ws = Workspace::new(&m);
    let clip = &walk.clip.frames;
    // Goals alone, then goals with a posture task beside the prior (rows of its own, on the same
    // level: the normal-equation form adds the prior's blocks to the goals' and the posture's
    // rows).
    for posture in [false, true] {
        if posture {
            REFERENCE.get_or_init(|| clip[0].clone());
            let t = sinew::task::Posture::new(&m, &clip[0], POSTURE).unwrap();
            problem.add_task(&m, t).unwrap();
        }
        compare(
            &m,
            &problem,
            &frames,
            &check,
            clip,
            &mut normal,
            &mut rows,
            &mut ws,
        );
    }
}

#[allow(clippy::too_many_arguments)]
fn compare(
    m: &Model,
    problem: &Problem,
    frames: &[sinew::model::FrameId],
    check: &PriorTask,
    clip: &[Vec<Real>],
    normal: &mut PriorSolver,
    rows: &mut Differential,
    ws: &mut Workspace,
) {
    let mut problem = problem.clone();
    let mut solved = 0;
    for f in (4..clip.len()).step_by(9) {
        // Targets: the effectors of frame f; start: the pose four frames before.
        forward_kinematics(m, &clip[f], ws).unwrap();
        for (i, &fr) in frames.iter().enumerate() {
            let t = ws.frame_position(m, fr).unwrap();
            problem.set_target(i, Target::Position(t)).unwrap();
        }
        let start = &clip[f - 4];
        let (mut qn, mut qr) = (start.clone(), start.clone());
        let before = allocs_here();
        let rn = normal.solve(m, &problem, ws, &mut qn).unwrap();
        let rr = rows.solve(m, &problem, ws, &mut qr).unwrap();
        let allocated = allocs_here() - before;
        // Once the buffers are sized (the first frame), a solve allocates nothing.
        if solved > 0 {
            assert_eq!(allocated, 0, "frame {f}: {allocated} allocations");
        }
        assert_eq!(rn.status, Status::Converged, "frame {f}: {rn:?}");
        assert_eq!(rr.status, Status::Converged, "frame {f}: {rr:?}");
        let j0 = objective(m, &problem, check, start, ws);
        for (q, name) in [(&qn, "normal"), (&qr, "rows")] {
            // Forward kinematics of the result meets every goal.
            forward_kinematics(m, q, ws).unwrap();
            for (g, &fr) in problem.goals().iter().zip(frames) {
                let Target::Position(t) = g.target else {
                    unreachable!()
                };
                let err = (ws.frame_position(m, fr).unwrap() - t).norm();
                assert!(
                    err <= problem.options.position_tolerance,
                    "{name} {f}: {err}"
                );
            }
            assert!(m.within_limits(q, 1e-9).unwrap());
            let j = objective(m, &problem, check, q, ws);
            assert!(
                j < j0,
                "{name} frame {f}: objective {j} not below the start's {j0}"
            );
        }
        // The same Gauss-Newton model step by step: the same iterations and the same pose, up to
        // rounding.
        assert_eq!(rn.iterations, rr.iterations, "frame {f}");
        let dq = qn
            .iter()
            .zip(&qr)
            .fold(0.0 as Real, |a, (x, y)| a.max((x - y).abs()));
        assert!(dq <= 1e-6, "frame {f}: the poses differ by {dq}");
        let (jn, jr) = (
            objective(m, &problem, check, &qn, ws),
            objective(m, &problem, check, &qr, ws),
        );
        assert!((jn - jr).abs() <= 1e-9 * jr.abs().max(1e-12), "{jn} {jr}");
        solved += 1;
    }
    assert!(solved >= 10);
}
