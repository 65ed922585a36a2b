//! No heap allocation in the per-frame path: forward kinematics, Jacobians and the
//! differential solvers allocate nothing once their buffers are sized (a counting global
//! allocator proves it).

use sinew::io::bvh::{BvhOptions, load_bvh};
use sinew::kinematics::{Workspace, anchor_base, chain_jacobian, forward_kinematics};
use sinew::model::Chain;
use sinew::solver::{Differential, Problem, Secondary, SolveOptions, Solver, StepRule};
use sinew::task::goal::{Goal, Target};
use sinew_testkit::alloc::allocations;
use std::path::Path;

#[global_allocator]
static GLOBAL: sinew_testkit::alloc::Counting = sinew_testkit::alloc::Counting;

#[test]
fn per_frame_work_allocates_nothing() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/bvh/games105_walk60.bvh");
    let bvh = load_bvh(&path, &BvhOptions::default()).unwrap();
    let m = &bvh.model;
    let mut ws = Workspace::new(m);
    let chain = Chain::by_name(m, "lToeJoint_end", "lWrist_end").unwrap();
    let mut j = nalgebra::DMatrix::zeros(6, chain.nv(m).unwrap());
    let mut q = bvh.clip.frames[10].clone();
    forward_kinematics(m, &q, &mut ws).unwrap();
    let base = ws.frame_pose(m, chain.base).unwrap();
    let n = allocations(|| {
        for f in &bvh.clip.frames {
            q.copy_from_slice(f);
            forward_kinematics(m, &q, &mut ws).unwrap();
            chain_jacobian(m, &ws, &q, &chain, &mut j).unwrap();
            anchor_base(m, &mut q, &mut ws, &chain, &base).unwrap();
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
    for name in StepRule::NAMES {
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

#[test]
fn priorities_restarts_tasks_and_limits_allocate_nothing() {
    // Every rule on a problem with all of it: two priority levels, a posture task at level 1, a
    // relative task (a closed loop between the hands), damping toward the previous frame,
    // velocity limits, and restarts (five iterations an attempt end at the limit, so restarts
    // run; the test checks that they did).
    use sinew::limit::VelocitySource;
    use sinew::task::{Damping, Posture, Relative, RelativeTarget};
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/bvh/games105_walk60.bvh");
    let bvh = load_bvh(&path, &BvhOptions::default()).unwrap();
    let m = &bvh.model;
    let root = m.frame("RootJoint").unwrap();
    let toe = m.frame("lToeJoint_end").unwrap();
    let mut rest = Workspace::new(m);
    forward_kinematics(m, &m.neutral(), &mut rest).unwrap();
    let mut low = Goal::new(
        toe,
        Target::Position(
            rest.frame_position(m, toe).unwrap() + nalgebra::Vector3::new(0.05, 0.1, 0.1),
        ),
    );
    low.priority = 1;
    let goals = vec![
        Goal::new(
            m.frame("lWrist_end").unwrap(),
            Target::Position(nalgebra::Vector3::new(0.3, 0.5, 0.35)),
        ),
        low,
    ];
    let mut p = Problem::new(m, root, goals, SolveOptions::default()).unwrap();
    p.options.max_iterations = 5;
    p.add_task(
        m,
        Posture::new(m, &m.neutral(), 0.1).unwrap().with_priority(1),
    )
    .unwrap();
    let damping = p
        .add_task(m, Damping::new(m, &m.neutral(), 0.01).unwrap())
        .unwrap();
    p.add_task(
        m,
        Relative::new(
            m,
            root,
            m.frame("rWrist_end").unwrap(),
            m.frame("lWrist_end").unwrap(),
            RelativeTarget::Point(nalgebra::Vector3::new(-0.4, 0.0, 0.0)),
        )
        .unwrap(),
    )
    .unwrap();
    p.limits
        .set_velocity(m, 1.0 / 30.0, VelocitySource::Uniform(6.0))
        .unwrap();
    let mut ws = Workspace::new(m);
    for name in StepRule::NAMES {
        let mut s = Differential::new(StepRule::from_name(name).unwrap());
        s.restarts = 2;
        let rest_q = m.neutral();
        let mut q = rest_q.clone();
        let r = s.solve(m, &p, &mut ws, &mut q).unwrap();
        assert!(r.iterations > 5, "{name}: no restart ran: {r:?}");
        let mut prev = q.clone();
        let n = allocations(|| {
            for k in 0..2 {
                let t = nalgebra::Vector3::new(0.3 + 0.01 * k as f64, 0.5, 0.35);
                p.set_target(0, Target::Position(t)).unwrap();
                if let Some(sinew::task::AnyTask::Damping(d)) = p.task_mut(damping) {
                    d.set_previous(&prev).unwrap();
                }
                q.copy_from_slice(&rest_q);
                s.solve(m, &p, &mut ws, &mut q).unwrap();
                prev.copy_from_slice(&q);
            }
        });
        assert_eq!(n, 0, "{name} allocated {n} times");
    }
}
