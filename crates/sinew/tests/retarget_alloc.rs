//! The retarget's per-frame loop allocates nothing after the first frames: the G1 with every
//! constraint on (both priority stages, limits, velocity limits, damping, the ground check),
//! counted by a global allocator.

use sinew::humanoid::HumanoidMap;
use sinew::io::bvh::{BvhOptions, from_text};
use sinew::retarget::mapping::BodyMap;
use sinew::retarget::plan::Plan;
use sinew::retarget::solve::FrameSolver;
use sinew::retarget::{RetargetOptions, Target};
use sinew_testkit::alloc::allocations;

#[global_allocator]
static GLOBAL: sinew_testkit::alloc::Counting = sinew_testkit::alloc::Counting;

#[test]
fn frames_after_warm_up_allocate_nothing() {
    let bvh = from_text(
        sinew::io::builtin::humanoid_bvh(),
        "walk",
        &BvhOptions::default(),
    )
    .unwrap();
    let hm = HumanoidMap::detect(&bvh.model).unwrap();
    let target = Target::from_urdf(sinew::io::builtin::builtin("g1").unwrap().text, None).unwrap();
    let opts = RetargetOptions::default();
    let src = BodyMap::from_humanoid(&bvh.model, &hm).unwrap();
    let plan = Plan::new(&bvh.model, &hm, &src, &bvh.clip, &target, &opts).unwrap();
    let mut solver = FrameSolver::new(&target, &plan, &opts, 60.0).unwrap();
    let mut q = target.rest.clone();
    solver.start(&plan, &mut q).unwrap();
    for f in 0..5 {
        solver.frame(&plan, f, &mut q).unwrap();
    }
    let n = allocations(|| {
        for f in 5..plan.n {
            solver.frame(&plan, f, &mut q).unwrap();
        }
    });
    assert_eq!(n, 0, "{n} allocations over {} frames", plan.n - 5);
    assert!(q.iter().all(|x| x.is_finite()));
}
