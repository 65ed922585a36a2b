//! Forward kinematics, Jacobians and chains on built models.

use proptest::prelude::*;
use sinew::kinematics::{anchor_base, chain_jacobian, chain_jacobian_fd, forward_kinematics};
use sinew::math::{Iso3, Quat, Real, Rng, Vec3};
use sinew::model::{Chain, Direction, JointKind, JointLimit, Model, ModelBuilder};
use sinew::prelude::Workspace;

fn planar(l1: Real, l2: Real) -> Model {
    let mut b = ModelBuilder::new("planar");
    let z = JointKind::Revolute {
        axis: Vec3::z_axis(),
    };
    b.joint("j1", None, z.clone(), Iso3::identity());
    b.joint("j2", Some("j1"), z, Iso3::translation(l1, 0.0, 0.0));
    b.frame("tip", Some("j2"), Iso3::translation(l2, 0.0, 0.0));
    b.finish().unwrap()
}

/// A branching tree with every joint kind: a free root, ball joints, revolute and prismatic
/// joints, a fixed joint and offset frames.
pub fn mixed_tree() -> Model {
    let mut b = ModelBuilder::new("mixed");
    let rz = |x: Real, y: Real, z: Real| JointKind::Revolute {
        axis: nalgebra::Unit::new_normalize(Vec3::new(x, y, z)),
    };
    let place = |x: Real, y: Real, z: Real, r: Vec3| {
        Iso3::from_parts(
            nalgebra::Translation3::new(x, y, z),
            Quat::from_scaled_axis(r),
        )
    };
    b.joint(
        "root",
        None,
        JointKind::Free,
        Iso3::translation(0.1, 0.9, 0.0),
    );
    b.joint(
        "spine",
        Some("root"),
        JointKind::Spherical,
        place(0.0, 0.2, 0.0, Vec3::new(0.1, 0.0, 0.2)),
    );
    b.joint(
        "shoulder",
        Some("spine"),
        JointKind::Spherical,
        place(0.2, 0.3, 0.0, Vec3::zeros()),
    );
    b.joint(
        "elbow",
        Some("shoulder"),
        rz(0.0, 0.3, 1.0),
        place(0.3, 0.0, 0.0, Vec3::new(0.0, 0.4, 0.0)),
    );
    b.joint(
        "slide",
        Some("elbow"),
        JointKind::Prismatic {
            axis: Vec3::x_axis(),
        },
        Iso3::translation(0.1, 0.0, 0.0),
    );
    b.joint(
        "wrist_fixed",
        Some("slide"),
        JointKind::Fixed,
        place(0.2, 0.0, 0.05, Vec3::new(0.3, 0.0, 0.0)),
    );
    b.frame(
        "hand",
        Some("wrist_fixed"),
        place(0.05, 0.02, 0.0, Vec3::new(0.0, 0.0, 0.5)),
    );
    b.joint(
        "hip",
        Some("root"),
        JointKind::Spherical,
        Iso3::translation(0.1, -0.1, 0.0),
    );
    b.joint(
        "knee",
        Some("hip"),
        rz(1.0, 0.0, 0.0),
        Iso3::translation(0.0, -0.4, 0.0),
    );
    b.joint(
        "ankle",
        Some("knee"),
        JointKind::Spherical,
        Iso3::translation(0.0, -0.4, 0.0),
    );
    b.frame("toe", Some("ankle"), Iso3::translation(0.0, -0.05, 0.15));
    b.finish().unwrap()
}

#[test]
fn planar_two_link_matches_closed_form() {
    let (l1, l2) = (0.7, 0.45);
    let m = planar(l1, l2);
    let tip = m.frame("tip").unwrap();
    let mut ws = Workspace::new(&m);
    let mut rng = Rng::new(3);
    for _ in 0..1000 {
        let q = [rng.range(-3.2, 3.2), rng.range(-3.2, 3.2)];
        forward_kinematics(&m, &q, &mut ws).unwrap();
        let p = ws.frame_position(&m, tip).unwrap();
        let x = l1 * q[0].cos() + l2 * (q[0] + q[1]).cos();
        let y = l1 * q[0].sin() + l2 * (q[0] + q[1]).sin();
        assert!((p - Vec3::new(x, y, 0.0)).norm() < 1e-12);
    }
}

#[test]
fn unknown_names_list_near_names() {
    let m = mixed_tree();
    let err = m.frame("elbw").unwrap_err().to_string();
    assert!(err.contains("elbw") && err.contains("elbow"), "{err}");
    assert!(m.joint_id("hand").is_err(), "a frame is not a joint");
}

#[test]
fn builder_rejects_bad_input() {
    let mut b = ModelBuilder::new("bad");
    b.joint("a", Some("missing"), JointKind::Fixed, Iso3::identity());
    assert!(b.finish().unwrap_err().to_string().contains("missing"));
    let mut b = ModelBuilder::new("bad");
    b.joint(
        "a",
        None,
        JointKind::Revolute {
            axis: nalgebra::Unit::new_unchecked(Vec3::zeros()),
        },
        Iso3::identity(),
    );
    assert!(b.finish().is_err());
    let mut b = ModelBuilder::new("bad");
    b.joint("a", None, JointKind::Fixed, Iso3::identity());
    b.joint("a", None, JointKind::Fixed, Iso3::identity());
    assert!(b.finish().unwrap_err().to_string().contains("twice"));
    let mut b = ModelBuilder::new("bad");
    b.joint(
        "a",
        None,
        JointKind::Fixed,
        Iso3::translation(Real::NAN, 0.0, 0.0),
    );
    assert!(b.finish().is_err());
    let mut b = ModelBuilder::new("bad");
    b.joint_with_limit(
        "a",
        None,
        JointKind::Revolute {
            axis: Vec3::z_axis(),
        },
        Iso3::identity(),
        JointLimit::Range {
            lower: 1.0,
            upper: -1.0,
        },
    );
    assert!(b.finish().is_err());
    assert!(ModelBuilder::new("empty").finish().is_err());
}

#[test]
fn depth_first_order_and_subtrees() {
    let m = mixed_tree();
    for (i, j) in m.joints().iter().enumerate() {
        if let Some(p) = j.parent {
            assert!(p.0 < i);
        }
    }
    let root = m.joint_id("root").unwrap();
    assert_eq!(m.subtree_end(root).unwrap(), m.joints().len());
    let knee = m.joint_id("knee").unwrap();
    let ankle = m.joint_id("ankle").unwrap();
    assert!(
        m.is_ancestor_or_self(knee, ankle).unwrap() && !m.is_ancestor_or_self(ankle, knee).unwrap()
    );
}

#[test]
fn analytic_jacobian_matches_finite_differences() {
    let m = mixed_tree();
    let chains = [
        Chain::by_name(&m, "root", "hand").unwrap(),
        Chain::by_name(&m, "spine", "hand").unwrap(),
        Chain::by_name(&m, "toe", "hand").unwrap(),
        Chain::by_name(&m, "hand", "toe").unwrap(),
    ];
    let mut ws = Workspace::new(&m);
    let mut j = nalgebra::DMatrix::zeros(0, 0);
    for seed in 0..50 {
        let q = m.random(seed);
        forward_kinematics(&m, &q, &mut ws).unwrap();
        for c in &chains {
            chain_jacobian(&m, &ws, &q, c, &mut j).unwrap();
            let fd = chain_jacobian_fd(&m, &q, c, 1e-6).unwrap();
            let diff = (&j - &fd).abs().max();
            assert!(diff < 1e-6, "seed {seed}: max diff {diff}\n{j}\n{fd}");
        }
    }
}

#[test]
fn chain_through_the_root_keeps_the_base_fixed() {
    let m = mixed_tree();
    let c = Chain::by_name(&m, "toe", "hand").unwrap();
    assert!(c.anchor.is_some());
    let names: Vec<(&str, Direction)> = c
        .joints
        .iter()
        .map(|cj| (m.joint(cj.joint).unwrap().name.as_str(), cj.dir))
        .collect();
    assert_eq!(names[0], ("ankle", Direction::Up));
    assert_eq!(names[2], ("hip", Direction::Up));
    assert_eq!(names[3], ("spine", Direction::Down));
    assert_eq!(names.last().unwrap().0, "slide");
    let toe = m.frame("toe").unwrap();
    let mut q = m.random(11);
    let mut ws = Workspace::new(&m);
    forward_kinematics(&m, &q, &mut ws).unwrap();
    let base = ws.frame_pose(&m, toe).unwrap();
    let hand_before = ws.frame_position(&m, c.effector).unwrap();
    let mut rng = Rng::new(5);
    let mut v = vec![0.0; m.nv()];
    for cj in &c.joints {
        let jt = m.joint(cj.joint).unwrap();
        for k in 0..jt.kind.nv() {
            v[jt.v_index + k] = rng.range(-0.5, 0.5);
        }
    }
    let q0 = q.clone();
    m.integrate(&q0, &v, &mut q).unwrap();
    forward_kinematics(&m, &q, &mut ws).unwrap();
    anchor_base(&m, &mut q, &mut ws, &c, &base).unwrap();
    let after = ws.frame_pose(&m, toe).unwrap();
    assert!((after.translation.vector - base.translation.vector).norm() < 1e-9);
    assert!(sinew::math::angle_of(&(after.rotation * base.rotation.inverse())) < 1e-9);
    assert!(
        (ws.frame_position(&m, c.effector).unwrap() - hand_before).norm() > 1e-3,
        "the hand moved"
    );
    // A fresh FK of the anchored q agrees with the incrementally updated workspace.
    let mut ws2 = Workspace::new(&m);
    forward_kinematics(&m, &q, &mut ws2).unwrap();
    assert!(
        (ws2.frame_pose(&m, toe).unwrap().translation.vector - base.translation.vector).norm()
            < 1e-9
    );
}

#[test]
fn random_configurations_respect_limits() {
    let mut b = ModelBuilder::new("limited");
    b.joint_with_limit(
        "a",
        None,
        JointKind::Revolute {
            axis: Vec3::z_axis(),
        },
        Iso3::identity(),
        JointLimit::Range {
            lower: -0.5,
            upper: 0.25,
        },
    );
    b.joint_with_limit(
        "b",
        Some("a"),
        JointKind::Spherical,
        Iso3::translation(1.0, 0.0, 0.0),
        JointLimit::SwingTwist {
            axis: Vec3::x_axis(),
            swing: 0.6,
            twist_min: -0.2,
            twist_max: 0.3,
        },
    );
    let m = b.finish().unwrap();
    for seed in 0..500 {
        let q = m.random(seed);
        assert!(m.within_limits(&q, 1e-9).unwrap(), "{q:?}");
    }
}

proptest! {
    #[test]
    fn integrate_then_difference_round_trips(seed in 0u64..10_000, scale in 0.0f64..1.0) {
        let m = mixed_tree();
        let q0 = m.random(seed);
        let mut rng = Rng::new(seed + 1);
        let v: Vec<Real> = (0..m.nv()).map(|_| rng.range(-1.0, 1.0) * scale).collect();
        let mut q1 = vec![0.0; m.nq()];
        m.integrate(&q0, &v, &mut q1).unwrap();
        let mut back = vec![0.0; m.nv()];
        m.difference(&q0, &q1, &mut back).unwrap();
        // Rotation steps up to pi in angle come back exactly; larger ones wrap.
        for (a, b) in v.iter().zip(&back) {
            prop_assert!((a - b).abs() < 1e-9, "{a} vs {b}");
        }
        let mut q2 = vec![0.0; m.nq()];
        m.integrate(&q0, &back, &mut q2).unwrap();
        for (a, b) in q1.iter().zip(&q2) {
            prop_assert!((a - b).abs() < 1e-9);
        }
    }
}

#[test]
fn subtree_update_equals_full_forward_kinematics() {
    use sinew::kinematics::forward_kinematics_subtree;
    let m = mixed_tree();
    let mut full = Workspace::new(&m);
    let mut part = Workspace::new(&m);
    for seed in 0..20 {
        let q0 = m.random(seed);
        forward_kinematics(&m, &q0, &mut part).unwrap();
        // Change only the joints of the shoulder's sub-tree, then update that sub-tree alone.
        let shoulder = m.joint_id("shoulder").unwrap();
        let q1 = m.random(seed + 100);
        let mut q = q0.clone();
        for j in shoulder.0..m.subtree_end(shoulder).unwrap() {
            let jt = &m.joints()[j];
            q[jt.q_index..jt.q_index + jt.kind.nq()]
                .copy_from_slice(&q1[jt.q_index..jt.q_index + jt.kind.nq()]);
        }
        forward_kinematics_subtree(&m, &q, &mut part, shoulder).unwrap();
        forward_kinematics(&m, &q, &mut full).unwrap();
        for (a, b) in full.world_from_joint.iter().zip(&part.world_from_joint) {
            assert!((a.translation.vector - b.translation.vector).norm() < 1e-12);
            assert!(a.rotation.angle_to(&b.rotation) < 1e-12);
        }
    }
}

/// A change of unit scales every position and keeps every rotation, on a tree with every joint
/// kind; a bad factor is refused.
#[test]
fn a_scaled_model_is_the_same_motion_in_other_units() {
    let m = mixed_tree();
    for factor in [0.01, 2.54, 1.0] {
        let s = m.scaled(factor).unwrap();
        let (mut wa, mut wb) = (Workspace::new(&m), Workspace::new(&s));
        for seed in 0..20 {
            let q = m.random(seed);
            let mut qs = q.clone();
            s.scale_config(&mut qs, factor).unwrap();
            forward_kinematics(&m, &q, &mut wa).unwrap();
            forward_kinematics(&s, &qs, &mut wb).unwrap();
            for (i, f) in m.frames().iter().enumerate() {
                let fid = m.frame(&f.name).unwrap();
                assert_eq!(fid.0, i);
                let (a, b) = (
                    wa.frame_pose(&m, fid).unwrap(),
                    wb.frame_pose(&s, fid).unwrap(),
                );
                let d = (a.translation.vector * factor - b.translation.vector).norm();
                assert!(d < 1e-12 * (1.0 + factor), "{}: {d}", f.name);
                assert!(a.rotation.angle_to(&b.rotation) < 1e-12);
            }
        }
    }
    for bad in [0.0, -1.0, Real::NAN, Real::INFINITY] {
        assert!(m.scaled(bad).is_err());
    }
}
