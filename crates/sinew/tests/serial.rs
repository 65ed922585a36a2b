//! The precomputed serial chain against the model's own kinematics: on random configurations
//! of the benchmark arms (data/urdf) and of a synthetic chain with every kind of placement
//! (fixed joints between moving ones, axes off the coordinate axes and negative, prismatic
//! joints, a base frame offset from its joint), `SerialChain` poses, joint origins and axes, and
//! Jacobian columns agree with `kinematics::forward_kinematics`, `chain_jacobian` and the
//! generic `task::goal_jacobian` of a pose goal.

use nalgebra::DMatrix;
use sinew::io::urdf::{UrdfOptions, load_urdf};
use sinew::kinematics::serial::{SerialChain, SerialChainError, SerialState};
use sinew::kinematics::{Workspace, chain_jacobian, forward_kinematics};
use sinew::math::{Iso3, Real, Rng, So3Log, Vec3};
use sinew::model::{Chain, JointKind, JointLimit, Model, ModelBuilder};
use sinew::task::goal::{Goal, Target};
use sinew::task::{NO_COLUMN, goal_jacobian};
use std::path::Path;

fn robot(file: &str) -> Model {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/urdf")
        .join(file);
    load_urdf(&p, &UrdfOptions::default()).unwrap().model
}

/// A chain that exercises every placement `SerialChain::new` folds: a base frame offset from
/// its (moving) joint, fixed joints between moving ones and after the last, revolute axes along
/// -z, y, -x and oblique, prismatic joints along x and oblique.
fn odd_chain() -> Model {
    let mut b = ModelBuilder::new("odd");
    let rev = |x: Real, y: Real, z: Real| JointKind::Revolute {
        axis: nalgebra::Unit::new_normalize(Vec3::new(x, y, z)),
    };
    let pri = |x: Real, y: Real, z: Real| JointKind::Prismatic {
        axis: nalgebra::Unit::new_normalize(Vec3::new(x, y, z)),
    };
    let at = |x: Real, y: Real, z: Real, rx: Real, ry: Real, rz: Real| {
        Iso3::new(Vec3::new(x, y, z), Vec3::new(rx, ry, rz))
    };
    let lim = |a: Real| JointLimit::Range {
        lower: -a,
        upper: a,
    };
    b.joint(
        "root",
        None,
        rev(0.0, 0.0, 1.0),
        at(0.1, 0.2, 0.3, 0.1, 0.2, 0.3),
    );
    b.frame("base", Some("root"), at(0.05, -0.1, 0.2, -0.4, 0.3, 0.9));
    b.joint(
        "f1",
        Some("root"),
        JointKind::Fixed,
        at(0.0, 0.1, 0.2, 0.5, 0.0, 0.0),
    );
    b.joint_with_limit(
        "a",
        Some("f1"),
        rev(0.0, 0.0, -1.0),
        at(0.2, 0.0, 0.1, 0.0, 0.3, 0.0),
        lim(2.5),
    );
    b.joint_with_limit(
        "b",
        Some("a"),
        rev(0.0, 1.0, 0.0),
        at(0.0, 0.0, 0.3, 0.0, 0.0, std::f64::consts::FRAC_PI_2),
        lim(2.0),
    );
    b.joint(
        "f2",
        Some("b"),
        JointKind::Fixed,
        at(0.1, 0.1, 0.1, 0.2, 0.2, 0.2),
    );
    b.joint(
        "f3",
        Some("f2"),
        JointKind::Fixed,
        at(0.0, 0.0, 0.15, -0.3, 0.1, 0.0),
    );
    b.joint_with_limit(
        "c",
        Some("f3"),
        pri(1.0, 0.0, 0.0),
        at(0.0, 0.2, 0.0, 0.0, 0.0, 0.0),
        lim(0.3),
    );
    b.joint_with_limit(
        "d",
        Some("c"),
        rev(-1.0, 0.0, 0.0),
        at(0.0, 0.0, 0.25, 0.7, -0.2, 0.1),
        lim(3.0),
    );
    b.joint_with_limit(
        "e",
        Some("d"),
        rev(0.3, -0.5, 0.8),
        at(0.1, 0.0, 0.2, 0.0, 0.0, 0.0),
        lim(3.0),
    );
    b.joint_with_limit(
        "f",
        Some("e"),
        pri(-0.2, 0.6, 0.3),
        at(0.0, 0.1, 0.0, 0.3, 0.3, 0.3),
        lim(0.2),
    );
    b.joint_with_limit(
        "g",
        Some("f"),
        rev(0.0, -1.0, 0.0),
        at(0.0, 0.0, 0.1, 0.0, 0.0, 0.0),
        lim(3.0),
    );
    b.joint(
        "flange",
        Some("g"),
        JointKind::Fixed,
        at(0.0, 0.0, 0.08, 0.0, 0.0, 0.4),
    );
    b.frame("tool", Some("flange"), at(0.02, 0.0, 0.1, 0.1, -0.2, 0.3));
    b.finish().unwrap()
}

/// Compares the serial chain of `base -> tip` with the model's kinematics on `n` random
/// configurations; returns how many were checked.
fn cross_check(m: &Model, base: &str, tip: &str, n: usize, seed: u64) -> usize {
    let chain = Chain::by_name(m, base, tip).unwrap();
    let serial = SerialChain::new(m, &chain).unwrap();
    assert_eq!(serial.dof(), chain.joints.len());
    let mut ws = Workspace::new(m);
    let mut st = SerialState::default();
    let mut rng = Rng::new(seed);
    let mut x = vec![0.0; serial.dof()];
    let mut geometric = DMatrix::zeros(6, chain.nv(m).unwrap());
    let mut task = DMatrix::zeros(6, chain.nv(m).unwrap());
    // Chain columns in chain order, for goal_jacobian.
    let mut col_of = vec![NO_COLUMN; m.nv()];
    for (k, cj) in chain.joints.iter().enumerate() {
        col_of[m.joint(cj.joint).unwrap().v_index] = k;
    }
    for _ in 0..n {
        let q = m.random_with(&mut rng);
        serial.gather(&q, &mut x).unwrap();
        serial.forward(&x, &mut st).unwrap();
        forward_kinematics(m, &q, &mut ws).unwrap();
        let world_from_base = ws.frame_pose(m, chain.base).unwrap();
        let rot = world_from_base.rotation;
        let want = world_from_base.inverse() * ws.frame_pose(m, chain.effector).unwrap();
        // The pose, by the state and by tip_pose.
        for got in [st.tip_pose(), serial.tip_pose(&x).unwrap()] {
            let dp = (got.translation.vector - want.translation.vector).norm();
            let da = got.rotation.angle_to(&want.rotation);
            assert!(
                dp < 1e-12 && da < 1e-12,
                "{base}->{tip}: pose off by {dp} m, {da} rad"
            );
        }
        // Each joint's origin and axis, in world coordinates.
        for (k, cj) in chain.joints.iter().enumerate() {
            let jp = ws.joint_pose(cj.joint).unwrap();
            let axis = match &m.joint(cj.joint).unwrap().kind {
                JointKind::Revolute { axis } | JointKind::Prismatic { axis } => axis.into_inner(),
                k => panic!("unexpected {k:?}"),
            };
            let mut o = (world_from_base * nalgebra::Point3::from(st.origin[k])).coords;
            if serial.is_prismatic(k).unwrap() {
                // The origin before the joint's own travel.
                o += rot * st.axis[k] * x[k];
            }
            assert!((o - jp.translation.vector).norm() < 1e-12, "origin {k}");
            assert!(
                (rot * st.axis[k] - jp.rotation * axis).norm() < 1e-12,
                "axis {k}"
            );
        }
        // Geometric Jacobian columns against chain_jacobian (world coordinates).
        chain_jacobian(m, &ws, &q, &chain, &mut geometric).unwrap();
        for k in 0..serial.dof() {
            let (lin, ang) = serial.column(&st, k).unwrap();
            let g = geometric.column(k);
            let dl = (rot * lin - Vec3::new(g[0], g[1], g[2])).norm();
            let da = (rot * ang - Vec3::new(g[3], g[4], g[5])).norm();
            assert!(
                dl < 1e-12 && da < 1e-12,
                "{base}->{tip} column {k}: {dl} {da}"
            );
        }
        // The arm solver's task columns (the orientation rows through the inverse left Jacobian
        // of the matrix logarithm) against the generic pose-goal Jacobian, for a target at
        // another random configuration.
        let qt = m.random_with(&mut rng);
        let mut wt = Workspace::new(m);
        forward_kinematics(m, &qt, &mut wt).unwrap();
        let target = wt.frame_pose(m, chain.effector).unwrap();
        let goal = Goal::new(chain.effector, Target::Pose(target));
        task.fill(0.0);
        goal_jacobian(m, &ws, &q, &goal, &chain, &col_of, &mut task, 0).unwrap();
        let base_target = (world_from_base.inverse() * target).rotation;
        let err = st.tip_rotation * base_target.to_rotation_matrix().matrix().transpose();
        let log = So3Log::of_matrix(&err);
        if log.angle > 3.1 {
            // Within 0.04 rad of a half turn the logarithm's Jacobian is steep: skip.
            continue;
        }
        let jl = log.left_jacobian_inv();
        for k in 0..serial.dof() {
            let (lin, ang) = serial.column(&st, k).unwrap();
            let t = task.column(k);
            let dl = (rot * lin - Vec3::new(t[0], t[1], t[2])).norm();
            let da = (rot * (jl * ang) - Vec3::new(t[3], t[4], t[5])).norm();
            assert!(
                dl < 1e-12 && da < 1e-9,
                "{base}->{tip} task column {k}: {dl} {da}"
            );
        }
    }
    n
}

#[test]
fn serial_chain_agrees_with_the_model_kinematics_on_the_benchmark_arms() {
    for (file, base, tip) in [
        ("franka_panda.urdf", "panda_link0", "panda_link8"),
        ("franka_panda.urdf", "panda_link0", "panda_hand_tcp"),
        ("ur5.urdf", "base_link", "tool0"),
        ("kuka_iiwa14.urdf", "lbr_iiwa_link_0", "lbr_iiwa_link_7"),
    ] {
        let m = robot(file);
        assert_eq!(cross_check(&m, base, tip, 300, 17), 300);
    }
}

#[test]
fn serial_chain_folds_every_kind_of_placement() {
    let m = odd_chain();
    assert_eq!(cross_check(&m, "base", "tool", 300, 5), 300);
    // A base frame on the chain's first moving joint itself.
    assert_eq!(cross_check(&m, "a", "tool", 100, 6), 100);
}

#[test]
fn chains_a_serial_chain_cannot_take_are_refused() {
    // Upward: from one branch of a floating body to another.
    let mut b = ModelBuilder::new("branches");
    let z = || JointKind::Revolute {
        axis: Vec3::z_axis(),
    };
    b.joint("float", None, JointKind::Free, Iso3::identity());
    b.joint("r1", Some("float"), z(), Iso3::translation(1.0, 0.0, 0.0));
    b.joint("r2", Some("float"), z(), Iso3::translation(-1.0, 0.0, 0.0));
    b.frame("x1", Some("r1"), Iso3::translation(0.5, 0.0, 0.0));
    b.frame("x2", Some("r2"), Iso3::translation(-0.5, 0.0, 0.0));
    let mb = b.finish().unwrap();
    let up = Chain::by_name(&mb, "x1", "x2").unwrap();
    let e = SerialChain::new(&mb, &up).unwrap_err();
    assert!(matches!(e, SerialChainError::Upward { .. }), "{e}");
    let m = odd_chain();
    // No moving joint.
    let none = Chain::by_name(&m, "g", "tool").unwrap();
    assert!(matches!(
        SerialChain::new(&m, &none),
        Err(SerialChainError::JointCount(0))
    ));
    // A ball joint.
    let mut b = ModelBuilder::new("ball");
    b.frame("base", None, Iso3::identity());
    b.joint("s", None, JointKind::Spherical, Iso3::identity());
    b.frame("t", Some("s"), Iso3::translation(1.0, 0.0, 0.0));
    let mb = b.finish().unwrap();
    let chain = Chain::by_name(&mb, "base", "t").unwrap();
    let e = SerialChain::new(&mb, &chain).unwrap_err();
    assert!(matches!(e, SerialChainError::Kind { .. }), "{e}");
    assert!(e.to_string().contains("'s' is spherical"), "{e}");
}
