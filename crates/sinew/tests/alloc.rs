//! No heap allocation in the per-frame path: forward kinematics, Jacobians and the
//! differential solvers allocate nothing once their buffers are sized (a counting global
//! allocator proves it).

use sinew::io::bvh::{BvhOptions, load_bvh};
use sinew::kinematics::{Workspace, anchor_base, chain_jacobian, forward_kinematics};
use sinew::model::Chain;
use sinew::solver::{
    Differential, Goal, Problem, Secondary, SolveOptions, Solver, StepRule, Target,
};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::Path;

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

fn allocations<R>(f: impl FnOnce() -> R) -> usize {
    let before = allocs_here();
    std::hint::black_box(f());
    allocs_here() - before
}

#[test]
fn per_frame_work_allocates_nothing() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/bvh/games105_walk60.bvh");
    let bvh = load_bvh(&path, &BvhOptions::default()).unwrap();
    let m = &bvh.model;
    let mut ws = Workspace::new(m);
    let chain = Chain::by_name(m, "lToeJoint_end", "lWrist_end").unwrap();
    let mut j = nalgebra::DMatrix::zeros(6, chain.nv(m));
    let mut q = bvh.clip.frames[10].clone();
    forward_kinematics(m, &q, &mut ws);
    let base = ws.frame_pose(m, chain.base);
    let n = allocations(|| {
        for f in &bvh.clip.frames {
            q.copy_from_slice(f);
            forward_kinematics(m, &q, &mut ws);
            chain_jacobian(m, &ws, &q, &chain, &mut j);
            anchor_base(m, &mut q, &mut ws, &chain, &base);
        }
    });
    assert_eq!(n, 0, "FK, Jacobian and anchoring allocated");

    // Every step rule, two goals from a planted toe, with a rest bias in the null space.
    let goals = vec![
        Goal::new(
            m.frame("lWrist_end").unwrap(),
            Target::Position(nalgebra::Vector3::new(0.3, 1.2, 0.4)),
        ),
        Goal::new(
            m.frame("rWrist_end").unwrap(),
            Target::Position(nalgebra::Vector3::new(-0.3, 1.1, 0.4)),
        ),
    ];
    let mut p = Problem::new(m, chain.base, goals, SolveOptions::default()).unwrap();
    for name in [
        "jt",
        "pinv",
        "dls",
        "dls-adaptive",
        "sdls",
        "lm",
        "gn",
        "gd",
    ] {
        let mut s = Differential::new(StepRule::from_name(name).unwrap());
        s.secondary = Secondary {
            rest: Some((m.neutral(), 0.05)),
            ..Default::default()
        };
        let mut q = bvh.clip.frames[0].clone();
        s.solve(m, &p, &mut ws, &mut q).unwrap();
        let n = allocations(|| {
            for (k, f) in bvh.clip.frames.iter().enumerate().step_by(20) {
                let t = nalgebra::Vector3::new(0.3 + 0.001 * k as f64, 1.2, 0.4);
                p.set_target(0, Target::Position(t)).unwrap();
                q.copy_from_slice(f);
                s.solve(m, &p, &mut ws, &mut q).unwrap();
            }
        });
        assert_eq!(n, 0, "{name} allocated {n} times");
    }
}
