//! No solver writes a coordinate outside the problem's degrees of freedom: joints off the chains
//! keep their values bit for bit, even when they are outside their limits or their quaternion is
//! not exactly of unit length (within the 1e-6 the configuration check allows).

use sinew::io::bvh::{BvhOptions, load_bvh};
use sinew::io::urdf::{UrdfOptions, load_urdf};
use sinew::kinematics::{Workspace, forward_kinematics};
use sinew::limit::VelocitySource;
use sinew::math::{Iso3, Quat, Real, Vec3};
use sinew::model::{BaseHold, JointId, JointKind, JointLimit, Model, ModelBuilder};
use sinew::prior::{PosePrior, PriorSolver, PriorTask};
use sinew::solver::analytic::TwoBone;
use sinew::solver::arm::ArmSolver;
use sinew::solver::ccd::Ccd;
use sinew::solver::fabrik::Fabrik;
use sinew::solver::{Auto, Differential, Problem, SolveOptions, Solver, StepRule};
use sinew::task::goal::{Goal, Target};
use std::path::{Path, PathBuf};

fn data(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data")
        .join(rel)
}

/// A floating body with an arm (limited ball shoulder, limited hinge elbow, ball wrist) and a
/// leg and a slider beside it (limited ball hip, limited knee and toe, a limited prismatic).
fn body() -> Model {
    let mut b = ModelBuilder::new("body");
    let t = |x: Real, y: Real, z: Real| Iso3::translation(x, y, z);
    let hinge = |a: Vec3| JointKind::Revolute {
        axis: nalgebra::Unit::new_normalize(a),
    };
    let range = |lower: Real, upper: Real| JointLimit::Range { lower, upper };
    let cone = JointLimit::SwingTwist {
        axis: Vec3::x_axis(),
        swing: 1.2,
        twist_min: -0.6,
        twist_max: 0.6,
    };
    b.joint("root", None, JointKind::Free, t(0.0, 1.0, 0.0));
    b.joint_with_limit(
        "shoulder",
        Some("root"),
        JointKind::Spherical,
        t(0.2, 0.4, 0.0),
        cone.clone(),
    );
    b.joint_with_limit(
        "elbow",
        Some("shoulder"),
        hinge(Vec3::z()),
        t(0.3, 0.0, 0.0),
        range(0.0, 2.6),
    );
    b.joint(
        "wrist",
        Some("elbow"),
        JointKind::Spherical,
        t(0.25, 0.0, 0.0),
    );
    b.joint_with_limit(
        "hip",
        Some("root"),
        JointKind::Spherical,
        t(0.1, 0.0, 0.0),
        cone,
    );
    b.joint_with_limit(
        "knee",
        Some("hip"),
        hinge(Vec3::x()),
        t(0.0, -0.4, 0.0),
        range(0.0, 2.0),
    );
    b.joint_with_limit(
        "toe",
        Some("knee"),
        hinge(Vec3::x()),
        t(0.0, -0.4, 0.0),
        range(-1.0, 1.0),
    );
    b.joint_with_limit(
        "slide",
        Some("root"),
        JointKind::Prismatic {
            axis: Vec3::y_axis(),
        },
        t(0.0, 0.2, 0.0),
        range(0.0, 0.1),
    );
    b.frame("hand", Some("wrist"), t(0.08, 0.0, 0.0));
    b.finish().unwrap()
}

/// Scales the quaternion at `i` to the norm `n`.
fn set_norm(q: &mut [Real], i: usize, n: Real) {
    let s = q[i..i + 4].iter().map(|x| x * x).sum::<Real>().sqrt();
    q[i..i + 4].iter_mut().for_each(|x| *x *= n / s);
}

/// The start pose of [`body`]: the arm bent, every other joint odd: the root's quaternion and
/// the hip's off unit length (within 1e-6), the hip out of its cone, the knee and the slider
/// outside their ranges, the toe at -0.0.
fn body_start(m: &Model) -> Vec<Real> {
    let mut q = m.neutral();
    let j = |n: &str| m.joint(m.joint_id(n).unwrap()).unwrap();
    let qi = |n: &str| j(n).q_index;
    q[qi("root")] = -0.0;
    q[qi("root") + 1] = 0.123456789;
    let r = Quat::from_scaled_axis(Vec3::new(0.1, 0.2, 0.3));
    q[qi("root") + 3..qi("root") + 7].copy_from_slice(&[r.i, r.j, r.k, r.w]);
    set_norm(&mut q, qi("root") + 3, 1.0 + 7e-7);
    let h = Quat::from_scaled_axis(Vec3::new(0.0, 2.5, 0.4));
    q[qi("hip")..qi("hip") + 4].copy_from_slice(&[h.i, h.j, h.k, h.w]);
    set_norm(&mut q, qi("hip"), 1.0 - 6e-7);
    q[qi("knee")] = -0.7;
    q[qi("toe")] = -0.0;
    q[qi("slide")] = 0.5;
    let s = Quat::from_scaled_axis(Vec3::new(0.0, 0.3, 0.2));
    q[qi("shoulder")..qi("shoulder") + 4].copy_from_slice(&[s.i, s.j, s.k, s.w]);
    q[qi("elbow")] = 0.9;
    assert!(
        !m.within_limits(&q, 1e-9).unwrap(),
        "the start is outside the limits"
    );
    q
}

/// Every coordinate of a joint none of whose tangent indices is in `dofs`.
fn outside(m: &Model, dofs: &[usize]) -> Vec<usize> {
    let mut out = Vec::new();
    for j in m.joints() {
        let v = j.v_index..j.v_index + j.kind.nv();
        if !dofs.iter().any(|d| v.contains(d)) {
            out.extend(j.q_index..j.q_index + j.kind.nq());
        }
    }
    out
}

/// Solves and checks that every coordinate outside the problem's DOFs kept its bits; returns the
/// solved configuration.
fn assert_untouched(
    name: &str,
    solver: &mut dyn Solver,
    m: &Model,
    p: &Problem,
    q0: &[Real],
) -> Vec<Real> {
    assert!(
        p.anchor().is_none(),
        "{name}: the test needs a problem without an anchor"
    );
    let keep = outside(m, p.dofs());
    assert!(!keep.is_empty());
    let mut q = q0.to_vec();
    let mut ws = Workspace::new(m);
    let r = solver.solve(m, p, &mut ws, &mut q).unwrap();
    for &i in &keep {
        assert_eq!(
            q[i].to_bits(),
            q0[i].to_bits(),
            "{name}: coordinate {i} outside the DOFs changed from {} to {} ({r:?})",
            q0[i],
            q[i]
        );
    }
    // The solve did something: it moved some DOF (the targets are away from the start).
    assert!(
        (0..q.len()).any(|i| !keep.contains(&i) && q[i] != q0[i]),
        "{name}: nothing moved"
    );
    // And the pose it reports is the pose it returned.
    let mut ws2 = Workspace::new(m);
    forward_kinematics(m, &q, &mut ws2).unwrap();
    let e = p.errors(m, &ws2).unwrap();
    assert!(
        (e.0 - r.position_error).abs() <= 1e-9,
        "{name}: {e:?} {r:?}"
    );
    q
}

/// A position goal on the hand from the root's frame, its whole pose held: the chain is the arm.
fn arm_problem(m: &Model, target: Vec3) -> Problem {
    let base = m.joint_frame(m.joint_id("root").unwrap()).unwrap();
    let hand = m.frame("hand").unwrap();
    Problem::with_base_hold(
        m,
        base,
        vec![Goal::new(hand, Target::Position(target))],
        SolveOptions::default(),
        BaseHold::Pose,
    )
    .unwrap()
}

/// A reachable target for the arm of [`body`] in `q0`'s frame of the root.
fn arm_target(m: &Model, q0: &[Real]) -> Vec3 {
    let mut ws = Workspace::new(m);
    forward_kinematics(m, q0, &mut ws).unwrap();
    let root = ws.joint_pose(m.joint_id("root").unwrap()).unwrap();
    (root * nalgebra::Point3::new(0.35, 0.55, 0.25)).coords
}

#[test]
fn the_differential_rules_leave_other_joints_alone() {
    let m = body();
    let q0 = body_start(&m);
    let t = arm_target(&m, &q0);
    for rule in [
        StepRule::LevenbergMarquardt { lambda0: 1e-3 },
        StepRule::Dls { lambda: 0.05 },
        StepRule::Transpose,
        StepRule::Pseudoinverse { cutoff: 1e-6 },
        StepRule::Sdls {
            gamma_max: std::f64::consts::FRAC_PI_4,
        },
        StepRule::GaussNewton,
        StepRule::GradientDescent { rate: 1.0 },
    ] {
        let mut s = Differential::new(rule);
        s.restarts = 3;
        let p = arm_problem(&m, t);
        assert_untouched(rule.name(), &mut s, &m, &p, &q0);
        // With velocity limits and a target out of reach (restarts, escapes, limits at work).
        let mut p = arm_problem(&m, t + Vec3::new(0.0, 2.0, 0.0));
        p.limits
            .set_velocity(&m, 0.1, VelocitySource::Uniform(3.0))
            .unwrap();
        assert_untouched(rule.name(), &mut s, &m, &p, &q0);
    }
}

#[test]
fn ccd_fabrik_two_bone_and_auto_leave_other_joints_alone() {
    let m = body();
    let q0 = body_start(&m);
    let t = arm_target(&m, &q0);
    let p = arm_problem(&m, t);
    assert_untouched("ccd", &mut Ccd::new(), &m, &p, &q0);
    assert_untouched("fabrik", &mut Fabrik::new(), &m, &p, &q0);
    assert_untouched("auto", &mut Auto::new(), &m, &p, &q0);
    // Two-bone: the wrist is the tip joint at the goal frame's origin.
    let base = m.joint_frame(m.joint_id("root").unwrap()).unwrap();
    let wrist = m.joint_frame(m.joint_id("wrist").unwrap()).unwrap();
    let p = Problem::with_base_hold(
        &m,
        base,
        vec![Goal::new(
            wrist,
            Target::Pose(Iso3::from_parts(
                t.into(),
                Quat::from_scaled_axis(Vec3::new(0.2, 0.1, 0.0)),
            )),
        )],
        SolveOptions::default(),
        BaseHold::Pose,
    )
    .unwrap();
    assert_untouched("two-bone", &mut TwoBone::new(), &m, &p, &q0);
    // An unreachable target too (stretched, with the refining passes).
    let p = arm_problem(&m, t + Vec3::new(3.0, 0.0, 0.0));
    assert_untouched("ccd far", &mut Ccd::new(), &m, &p, &q0);
    assert_untouched("fabrik far", &mut Fabrik::new(), &m, &p, &q0);
}

#[test]
fn the_arm_solver_leaves_the_fingers_alone() {
    let m = load_urdf(&data("urdf/franka_panda.urdf"), &UrdfOptions::default())
        .unwrap()
        .model;
    let finger = m.joint_id("panda_finger_joint1").unwrap();
    let mut q0 = m.neutral();
    // The finger outside its range.
    q0[m.joint(finger).unwrap().q_index] = 0.5;
    let mut ws = Workspace::new(&m);
    let mut qt = m.neutral();
    for (k, x) in qt.iter_mut().enumerate().take(7) {
        *x += 0.3 * (k as Real + 1.0).sin();
    }
    forward_kinematics(&m, &qt, &mut ws).unwrap();
    let f = m.frame("panda_hand").unwrap();
    let target = ws.frame_pose(&m, f).unwrap();
    let p = Problem::new(
        &m,
        m.frame("panda_link0").unwrap(),
        vec![Goal::new(f, Target::Pose(target))],
        SolveOptions::default(),
    )
    .unwrap();
    assert_untouched("arm", &mut ArmSolver::default(), &m, &p, &q0);
    assert_untouched("auto (arm)", &mut Auto::new(), &m, &p, &q0);
}

#[test]
fn the_prior_solver_leaves_other_joints_alone() {
    let bvh = load_bvh(&data("bvh/games105_walk60.bvh"), &BvhOptions::default()).unwrap();
    let m = &bvh.model;
    let prior = PosePrior::load(&data("priors/humanoid_gmm.json")).unwrap();
    let mut q0 = bvh.clip.frames[0].clone();
    // A joint off the arm whose quaternion is a little off unit length.
    let knee: JointId = m.joint_id("rKnee").unwrap();
    set_norm(&mut q0, m.joint(knee).unwrap().q_index, 1.0 + 8e-7);
    let mut ws = Workspace::new(m);
    forward_kinematics(m, &q0, &mut ws).unwrap();
    let hand = m.frame("lWrist").unwrap();
    let target = ws.frame_position(m, hand).unwrap() + Vec3::new(0.05, 0.08, 0.04);
    let p = Problem::new(
        m,
        m.frame("lTorso_Clavicle").unwrap(),
        vec![Goal::new(hand, Target::Position(target))],
        SolveOptions::default(),
    )
    .unwrap();
    let task = PriorTask::new(&prior, m, 1e-6).unwrap();
    assert_untouched("prior", &mut PriorSolver::new(task), m, &p, &q0);
    let mut lm = Differential::new(StepRule::LevenbergMarquardt { lambda0: 1e-3 });
    assert_untouched("lm (bvh)", &mut lm, m, &p, &q0);
}
