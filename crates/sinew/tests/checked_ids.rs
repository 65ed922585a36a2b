//! Ids and configurations that are not the model's are typed errors, never panics: every
//! accessor that takes a `JointId` or `FrameId` (`Model::joint`, `Model::frame_info`,
//! `Workspace::joint_pose`, `frame_pose`, `frame_position`) and every Jacobian function
//! (`chain_jacobian`, `chain_jacobian_fd`, `anchor_base`, the `autodiff` goal Jacobians) on an
//! id out of range, a foreign model's id or chain, and a configuration of the wrong length; and
//! the same of the tree queries (`Model::subtree_end`, `is_ancestor_or_self`, `joint_frame`,
//! `frame_joint`, `moving_ancestor`, `Workspace::placement_rotation`, `Chain::nv`, `moves_dof`),
//! `joint_columns`, `joint_motion`, the `autodiff` kinematics and the configuration functions
//! (`Model::integrate`, `difference`, `joint_values`, `within_limits`, …).

use sinew::autodiff;
use sinew::kinematics::{
    KinematicsError, SerialChain, SerialChainError, Workspace, anchor_base, chain_jacobian,
    chain_jacobian_fd, forward_kinematics, joint_columns, joint_motion,
};
use sinew::math::{Iso3, Real, Vec3};
use sinew::model::config::ConfigError;
use sinew::model::{
    BaseHold, Chain, ChainError, FrameId, JointId, JointKind, Model, ModelBuilder, ModelError,
};
use sinew::solver::{Problem, SolveOptions};
use sinew::task::goal::{Goal, Target};
use sinew::task::{goal_jacobian, goal_residual};
use sinew_testkit::chains::planar;

use sinew_testkit::checks::{out_of_range, wrong_length};

/// The two-joint planar arm with its forward kinematics at `q`.
fn two_joint_at(q: &[Real]) -> (Model, Workspace) {
    let m = planar(2);
    let mut ws = Workspace::new(&m);
    forward_kinematics(&m, q, &mut ws).unwrap();
    (m, ws)
}

#[test]
fn model_accessors_refuse_ids_out_of_range() {
    let m = planar(2);
    let (nj, nf) = (m.joints().len(), m.frames().len());
    assert_eq!((nj, nf), (2, 3));
    for i in [2, 3, 1000, usize::MAX] {
        assert_eq!(
            m.joint(JointId(i)).unwrap_err(),
            out_of_range("joint", i, nj)
        );
    }
    for i in [3, 4, usize::MAX] {
        assert_eq!(
            m.frame_info(FrameId(i)).unwrap_err(),
            out_of_range("frame", i, nf)
        );
    }
    // In range: the model's own records.
    assert_eq!(m.joint(JointId(1)).unwrap().name, "j1");
    assert_eq!(m.frame_info(FrameId(2)).unwrap().name, "tip");
}

#[test]
fn a_foreign_models_ids_out_of_range_are_errors() {
    let small = planar(2);
    let big = planar(5);
    let (jid, fid) = (big.joint_id("j4").unwrap(), big.frame("tip").unwrap());
    assert_eq!((jid.0, fid.0), (4, 5));
    assert_eq!(small.joint(jid).unwrap_err(), out_of_range("joint", 4, 2));
    assert_eq!(
        small.frame_info(fid).unwrap_err(),
        out_of_range("frame", 5, 3)
    );
    let (m, ws) = two_joint_at(&[0.1, 0.2]);
    assert_eq!(
        ws.joint_pose(jid).unwrap_err(),
        KinematicsError::Model(out_of_range("joint", 4, 2))
    );
    assert_eq!(
        ws.frame_pose(&m, fid).unwrap_err(),
        KinematicsError::Model(out_of_range("frame", 5, 3))
    );
    assert_eq!(
        ws.frame_position(&m, fid).unwrap_err(),
        KinematicsError::Model(out_of_range("frame", 5, 3))
    );
}

#[test]
fn workspace_poses_refuse_ids_out_of_range_and_give_the_closed_form_otherwise() {
    let (a, b): (Real, Real) = (0.3, -0.8);
    let (m, ws) = two_joint_at(&[a, b]);
    for i in [2, 9] {
        assert_eq!(
            ws.joint_pose(JointId(i)).unwrap_err(),
            KinematicsError::Model(out_of_range("joint", i, 2))
        );
    }
    for i in [3, 9] {
        let want = KinematicsError::Model(out_of_range("frame", i, 3));
        assert_eq!(ws.frame_pose(&m, FrameId(i)).unwrap_err(), want);
        assert_eq!(ws.frame_position(&m, FrameId(i)).unwrap_err(), want);
    }
    // A workspace of another model is refused by the frame lookups.
    let other = Workspace::new(&planar(3));
    assert_eq!(
        other.frame_pose(&m, FrameId(0)).unwrap_err(),
        KinematicsError::Workspace {
            expected: 2,
            found: 3
        }
    );
    // In range: the closed form of the planar arm.
    let elbow = Vec3::new(a.cos(), a.sin(), 0.0);
    let tip = elbow + Vec3::new((a + b).cos(), (a + b).sin(), 0.0);
    let got = ws.joint_pose(JointId(1)).unwrap().translation.vector;
    assert!((got - elbow).norm() < 1e-12, "{got} vs {elbow}");
    let got = ws.frame_position(&m, m.frame("tip").unwrap()).unwrap();
    assert!((got - tip).norm() < 1e-12, "{got} vs {tip}");
}

#[test]
fn chain_jacobians_refuse_a_configuration_of_the_wrong_length() {
    let (m, mut ws) = two_joint_at(&[0.3, -0.8]);
    let chain = Chain::by_name(&m, "j0", "tip").unwrap();
    let base = ws.frame_pose(&m, chain.base).unwrap();
    let mut j = nalgebra::DMatrix::zeros(6, 2);
    for n in [0, 1, 3, 7] {
        let mut q = vec![0.1; n];
        assert_eq!(
            chain_jacobian(&m, &ws, &q, &chain, &mut j).unwrap_err(),
            wrong_length(2, n)
        );
        assert_eq!(
            chain_jacobian_fd(&m, &q, &chain, 1e-6).unwrap_err(),
            wrong_length(2, n)
        );
        assert_eq!(
            anchor_base(&m, &mut q, &mut ws, &chain, &base).unwrap_err(),
            wrong_length(2, n)
        );
        assert_eq!(q, vec![0.1; n], "a refused call writes nothing");
    }
    // The refused calls left `j` as it was.
    assert!(j.iter().all(|&x| x == 0.0));
}

#[test]
fn the_checked_chain_jacobian_gives_the_closed_form() {
    let (a, b): (Real, Real) = (0.3, -0.8);
    let q = [a, b];
    let (m, ws) = two_joint_at(&q);
    // The base's own rotation in the chain: both joints move the tip.
    let (base, tip) = (m.frame("j0").unwrap(), m.frame("tip").unwrap());
    let chain = Chain::with_hold(&m, base, tip, BaseHold::Position).unwrap();
    assert_eq!(chain.joints.len(), 2);
    let mut j = nalgebra::DMatrix::zeros(0, 0);
    chain_jacobian(&m, &ws, &q, &chain, &mut j).unwrap();
    // d tip / d a and d tip / d b of tip = (cos a + cos(a+b), sin a + sin(a+b)).
    let (s1, c1, s12, c12) = (a.sin(), a.cos(), (a + b).sin(), (a + b).cos());
    let want = nalgebra::DMatrix::from_row_slice(
        6,
        2,
        &[
            -s1 - s12,
            -s12,
            c1 + c12,
            c12,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            1.0,
            1.0,
        ],
    );
    assert!((&j - &want).abs().max() < 1e-12, "{j} vs {want}");
    let fd = chain_jacobian_fd(&m, &q, &chain, 1e-6).unwrap();
    assert!((&fd - &want).abs().max() < 1e-8, "{fd} vs {want}");
}

#[test]
fn chain_functions_refuse_a_foreign_chain() {
    let (m, mut ws) = two_joint_at(&[0.3, -0.8]);
    let q = [0.3, -0.8];
    let big = planar(5);
    let foreign = Chain::by_name(&big, "j0", "tip").unwrap();
    // Its joints j2.. and its tip (frame 5) are not the small model's; the tip is checked first.
    let want = KinematicsError::Model(out_of_range("frame", 5, 3));
    let mut j = nalgebra::DMatrix::zeros(6, 2);
    assert_eq!(
        chain_jacobian(&m, &ws, &q, &foreign, &mut j).unwrap_err(),
        want
    );
    assert_eq!(chain_jacobian_fd(&m, &q, &foreign, 1e-6).unwrap_err(), want);
    let mut qm = q;
    assert_eq!(
        anchor_base(&m, &mut qm, &mut ws, &foreign, &Iso3::identity()).unwrap_err(),
        want
    );
    // A chain whose frames are in range but a joint is not.
    let partial = Chain::by_name(&big, "j0", "j4").unwrap();
    assert_eq!(
        partial.check(&m).unwrap_err(),
        ChainError::Model(ModelError::OutOfRange {
            what: "frame",
            index: 4,
            count: 3
        })
    );
    let mut inner = Chain::by_name(&m, "j0", "tip").unwrap();
    inner.joints[0].joint = JointId(3);
    assert_eq!(
        chain_jacobian(&m, &ws, &q, &inner, &mut j).unwrap_err(),
        KinematicsError::Model(out_of_range("joint", 3, 2))
    );
    // The serial backend and the chain builder refuse the same.
    assert_eq!(
        SerialChain::new(&m, &foreign).unwrap_err(),
        SerialChainError::Chain(ChainError::Model(out_of_range("frame", 5, 3)))
    );
    assert_eq!(
        Chain::new(&m, FrameId(0), FrameId(7)).unwrap_err(),
        ChainError::Model(out_of_range("frame", 7, 3))
    );
}

/// A free root and one revolute child: the chain from the child's frame to the root's runs up,
/// and the root is its anchor.
fn floating() -> Model {
    let mut b = ModelBuilder::new("floating");
    b.joint("root", None, JointKind::Free, Iso3::identity());
    b.joint(
        "arm",
        Some("root"),
        JointKind::Revolute {
            axis: Vec3::z_axis(),
        },
        Iso3::translation(1.0, 0.0, 0.0),
    );
    b.finish().unwrap()
}

#[test]
fn a_foreign_chain_whose_anchor_is_not_a_free_joint_is_refused() {
    let f = floating();
    let up = Chain::by_name(&f, "arm", "root").unwrap();
    assert_eq!(up.anchor, Some(JointId(0)));
    // On the planar arm every id of this chain is in range, but joint 0 is revolute: re-placing
    // it as a free joint would write 7 values into a configuration of 2.
    let (m, mut ws) = two_joint_at(&[0.0, 0.0]);
    let mut q = [0.0, 0.0];
    assert_eq!(
        anchor_base(&m, &mut q, &mut ws, &up, &Iso3::identity()).unwrap_err(),
        KinematicsError::Chain(ChainError::NotFreeAnchor { joint: "j0".into() })
    );
    assert_eq!(q, [0.0, 0.0]);
    // On its own model the chain holds its base where it is told.
    let mut fq = f.neutral();
    let mut fws = Workspace::new(&f);
    forward_kinematics(&f, &fq, &mut fws).unwrap();
    let hold = Iso3::translation(0.0, 2.0, 0.0);
    anchor_base(&f, &mut fq, &mut fws, &up, &hold).unwrap();
    let base = fws.frame_pose(&f, up.base).unwrap();
    assert!((base.translation.vector - hold.translation.vector).norm() < 1e-12);
}

/// A position goal on the planar arm's tip, the base at its first joint.
fn tip_problem(m: &Model) -> Problem {
    let tip = m.frame("tip").unwrap();
    let base = m.frame("j0").unwrap();
    let goal = Goal::new(tip, Target::Position(Vec3::new(0.5, 0.5, 0.0)));
    Problem::new(m, base, vec![goal], SolveOptions::default()).unwrap()
}

#[test]
fn goal_jacobians_refuse_a_configuration_of_the_wrong_length() {
    let m = planar(2);
    let p = tip_problem(&m);
    for n in [0, 1, 3] {
        let q = vec![0.1; n];
        let want = wrong_length(2, n);
        assert_eq!(
            autodiff::goal_jacobian_autodiff(&m, &p, 0, &q).unwrap_err(),
            want
        );
        assert_eq!(
            autodiff::goal_jacobian_fd(&m, &p, 0, &q, 1e-6).unwrap_err(),
            want
        );
        assert_eq!(
            autodiff::goal_jacobian_analytic(&m, &p, 0, &q).unwrap_err(),
            want
        );
        assert_eq!(
            autodiff::max_jacobian_difference(&m, &p, &q).unwrap_err(),
            want
        );
    }
    // The generic anchor re-placement refuses poses not of the model's joint count.
    let f = floating();
    let up = Chain::by_name(&f, "arm", "root").unwrap();
    let mut motions = vec![autodiff::Pose::<Real>::identity(); 1];
    let mut world = vec![autodiff::Pose::<Real>::identity(); 2];
    assert_eq!(
        autodiff::anchor_base(
            &f,
            &mut motions,
            &mut world,
            &up,
            &autodiff::Pose::identity()
        )
        .unwrap_err(),
        KinematicsError::Workspace {
            expected: 2,
            found: 1
        }
    );
}

#[test]
fn goal_jacobians_refuse_a_goal_or_problem_that_is_not_the_models() {
    let m = planar(2);
    let q = [0.3, -0.8];
    let p = tip_problem(&m);
    let want = KinematicsError::Goal { index: 1, count: 1 };
    assert_eq!(
        autodiff::goal_jacobian_autodiff(&m, &p, 1, &q).unwrap_err(),
        want
    );
    assert_eq!(
        autodiff::goal_jacobian_fd(&m, &p, 1, &q, 1e-6).unwrap_err(),
        want
    );
    assert_eq!(
        autodiff::goal_jacobian_analytic(&m, &p, 1, &q).unwrap_err(),
        want
    );
    // A problem made on a bigger model: its goal's frame (the big tip, frame 5) is not this
    // model's.
    let big = planar(5);
    let foreign = tip_problem(&big);
    let want = KinematicsError::Model(out_of_range("frame", 5, 3));
    assert_eq!(
        autodiff::goal_jacobian_autodiff(&m, &foreign, 0, &q).unwrap_err(),
        want
    );
    assert_eq!(
        autodiff::goal_jacobian_fd(&m, &foreign, 0, &q, 1e-6).unwrap_err(),
        want
    );
    assert_eq!(
        autodiff::goal_jacobian_analytic(&m, &foreign, 0, &q).unwrap_err(),
        want
    );
    assert_eq!(
        autodiff::max_jacobian_difference(&m, &foreign, &q).unwrap_err(),
        want
    );
    // On its own model the three agree with the closed form of the tip's position.
    let (a, b) = (q[0], q[1]);
    let want = planar_position_jacobian(a, b);
    let an = autodiff::goal_jacobian_analytic(&m, &p, 0, &q).unwrap();
    let ad = autodiff::goal_jacobian_autodiff(&m, &p, 0, &q).unwrap();
    let fd = autodiff::goal_jacobian_fd(&m, &p, 0, &q, 1e-6).unwrap();
    assert!((&an - &want).abs().max() < 1e-12, "{an} vs {want}");
    assert!((&ad - &want).abs().max() < 1e-12, "{ad} vs {want}");
    assert!((&fd - &want).abs().max() < 1e-8, "{fd} vs {want}");
}

/// A joint id past the end of the two-joint arm, and one of the five-joint arm's (`j4`).
fn bad_joints() -> [(JointId, usize); 3] {
    let big = planar(5);
    [
        (JointId(2), 2),
        (JointId(usize::MAX), usize::MAX),
        (big.joint_id("j4").unwrap(), 4),
    ]
}

#[test]
fn subtree_and_ancestry_refuse_foreign_joints_and_follow_the_parents_otherwise() {
    let m = planar(3);
    let big = planar(5);
    let foreign = big.joint_id("j4").unwrap();
    for (id, index) in [
        (JointId(3), 3),
        (JointId(usize::MAX), usize::MAX),
        (foreign, 4),
    ] {
        let want = out_of_range("joint", index, 3);
        assert_eq!(m.subtree_end(id).unwrap_err(), want);
        assert_eq!(m.is_ancestor_or_self(id, JointId(0)).unwrap_err(), want);
        assert_eq!(m.is_ancestor_or_self(JointId(0), id).unwrap_err(), want);
    }
    // Both ids bad: the first is named.
    assert_eq!(
        m.is_ancestor_or_self(JointId(7), JointId(9)).unwrap_err(),
        out_of_range("joint", 7, 3)
    );
    // In range: the answers of walking up the parents.
    let ancestor = |a: JointId, b: JointId| {
        let mut j = Some(b);
        while let Some(id) = j {
            if id == a {
                return true;
            }
            j = m.joint(id).unwrap().parent;
        }
        false
    };
    for a in 0..3 {
        let descendants = (0..3)
            .filter(|&b| b != a && ancestor(JointId(a), JointId(b)))
            .count();
        assert_eq!(m.subtree_end(JointId(a)).unwrap(), a + 1 + descendants);
        for b in 0..3 {
            assert_eq!(
                m.is_ancestor_or_self(JointId(a), JointId(b)).unwrap(),
                ancestor(JointId(a), JointId(b)),
                "{a} {b}"
            );
        }
    }
}

#[test]
fn frame_and_joint_lookups_refuse_foreign_ids() {
    let m = planar(2);
    let big = planar(5);
    for (id, index) in bad_joints() {
        let want = out_of_range("joint", index, 2);
        assert_eq!(m.joint_frame(id).unwrap_err(), want);
        assert_eq!(m.moving_ancestor(Some(id)).unwrap_err(), want);
    }
    for (id, index) in [
        (FrameId(3), 3),
        (FrameId(usize::MAX), usize::MAX),
        (big.frame("tip").unwrap(), 5),
    ] {
        assert_eq!(
            m.frame_joint(id).unwrap_err(),
            out_of_range("frame", index, 3)
        );
    }
    // In range: the frame of a joint is the frame of its name, the joint of a frame is its
    // record's, and a moving joint is its own moving ancestor.
    let j1 = m.joint_id("j1").unwrap();
    assert_eq!(m.joint_frame(j1).unwrap(), m.frame("j1").unwrap());
    let tip = m.frame("tip").unwrap();
    assert_eq!(
        m.frame_joint(tip).unwrap(),
        m.frame_info(tip).unwrap().joint
    );
    assert_eq!(m.frame_joint(tip).unwrap(), Some(j1));
    assert_eq!(m.moving_ancestor(Some(j1)).unwrap(), Some(j1));
    assert_eq!(m.moving_ancestor(None).unwrap(), None);
    // with_frame refuses a foreign joint with the same error.
    assert_eq!(
        m.with_frame("extra", Some(JointId(4)), Iso3::identity())
            .unwrap_err(),
        out_of_range("joint", 4, 2)
    );
}

#[test]
fn placement_rotation_refuses_foreign_joints_and_gives_the_closed_form() {
    let (a, b): (Real, Real) = (0.3, -0.8);
    let (m, ws) = two_joint_at(&[a, b]);
    for (id, index) in bad_joints() {
        assert_eq!(
            ws.placement_rotation(&m, id).unwrap_err(),
            KinematicsError::Model(out_of_range("joint", index, 2))
        );
    }
    let other = Workspace::new(&planar(3));
    assert_eq!(
        other.placement_rotation(&m, JointId(0)).unwrap_err(),
        KinematicsError::Workspace {
            expected: 2,
            found: 3
        }
    );
    // The root's placement is its own (identity); j1's is j0's world rotation, about z by a.
    let rz = |t: Real| nalgebra::UnitQuaternion::from_axis_angle(&Vec3::z_axis(), t);
    let p0 = ws.placement_rotation(&m, JointId(0)).unwrap();
    let p1 = ws.placement_rotation(&m, JointId(1)).unwrap();
    assert!(p0.angle_to(&rz(0.0)) < 1e-12);
    assert!(p1.angle_to(&rz(a)) < 1e-12, "{p1:?}");
    // And the placement times the local rotation is the world rotation.
    let world = ws.joint_pose(JointId(1)).unwrap().rotation;
    assert!((p1 * rz(b)).angle_to(&world) < 1e-12);
}

#[test]
fn joint_columns_refuse_foreign_joints_and_wrong_lengths_and_give_the_closed_form() {
    let (a, b): (Real, Real) = (0.3, -0.8);
    let q = [a, b];
    let (m, ws) = two_joint_at(&q);
    let tip = ws.frame_position(&m, m.frame("tip").unwrap()).unwrap();
    let mut calls = 0;
    for (id, index) in bad_joints() {
        assert_eq!(
            joint_columns(&m, &ws, &q, id, &tip, |_, _, _| calls += 1).unwrap_err(),
            KinematicsError::Model(out_of_range("joint", index, 2))
        );
    }
    for n in [0, 1, 3] {
        assert_eq!(
            joint_columns(&m, &ws, &vec![0.0; n], JointId(0), &tip, |_, _, _| calls +=
                1)
            .unwrap_err(),
            wrong_length(2, n)
        );
    }
    let other = Workspace::new(&planar(3));
    assert_eq!(
        joint_columns(&m, &other, &q, JointId(0), &tip, |_, _, _| calls += 1).unwrap_err(),
        KinematicsError::Workspace {
            expected: 2,
            found: 3
        }
    );
    assert_eq!(calls, 0, "a refused call calls nothing");
    // In range: the tip's velocity per unit of each angle, z x (tip - joint origin).
    let (s1, c1, s12, c12) = (a.sin(), a.cos(), (a + b).sin(), (a + b).cos());
    let want = [
        Vec3::new(-s1 - s12, c1 + c12, 0.0),
        Vec3::new(-s12, c12, 0.0),
    ];
    for (j, want) in want.iter().enumerate() {
        let mut got = Vec::new();
        joint_columns(&m, &ws, &q, JointId(j), &tip, |k, lin, ang| {
            got.push((k, lin, ang))
        })
        .unwrap();
        assert_eq!(got.len(), 1);
        let (k, lin, ang) = got[0];
        assert_eq!(k, 0);
        assert!((lin - want).norm() < 1e-12, "{lin} vs {want}");
        assert!((ang - Vec3::z()).norm() < 1e-12);
    }
}

#[test]
fn joint_motion_refuses_too_few_coordinates_and_gives_the_rotation_otherwise() {
    let z = JointKind::Revolute {
        axis: Vec3::z_axis(),
    };
    assert_eq!(
        joint_motion(&z, &[]).unwrap_err(),
        KinematicsError::JointCoordinates {
            kind: "revolute",
            expected: 1,
            found: 0
        }
    );
    assert_eq!(
        joint_motion(&JointKind::Free, &[0.0; 6]).unwrap_err(),
        KinematicsError::JointCoordinates {
            kind: "free",
            expected: 7,
            found: 6
        }
    );
    assert_eq!(
        autodiff::joint_motion(&JointKind::Spherical, &[0.0; 3]).unwrap_err(),
        KinematicsError::JointCoordinates {
            kind: "spherical",
            expected: 4,
            found: 3
        }
    );
    // Only the first nq values are read: a tail of q is fine.
    let t: Real = 0.7;
    let x = joint_motion(&z, &[t, 99.0]).unwrap();
    let (c, s) = (t.cos(), t.sin());
    let r = x.rotation.to_rotation_matrix();
    let want = nalgebra::Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0);
    assert!((r.matrix() - want).abs().max() < 1e-12);
    assert_eq!(x.translation.vector, Vec3::zeros());
    let g = autodiff::joint_motion(&z, &[t]).unwrap();
    assert!(
        (nalgebra::Matrix3::from_fn(|i, j| g.rotation[i][j]) - want)
            .abs()
            .max()
            < 1e-12
    );
    // A fixed joint takes no coordinates.
    assert_eq!(
        joint_motion(&JointKind::Fixed, &[]).unwrap(),
        Iso3::identity()
    );
}

#[test]
fn chain_dof_queries_refuse_a_foreign_chain_or_joint() {
    let m = planar(2);
    let big = planar(5);
    let foreign = Chain::by_name(&big, "j0", "tip").unwrap();
    // Its third joint (j2) is the first the small model lacks.
    assert_eq!(foreign.nv(&m).unwrap_err(), out_of_range("joint", 2, 2));
    let chain = Chain::by_name(&m, "j0", "tip").unwrap();
    for (id, index) in bad_joints() {
        assert_eq!(
            chain.moves_dof(&m, id, 0).unwrap_err(),
            out_of_range("joint", index, 2)
        );
    }
    // In range: one column per revolute joint below the held base frame j0 (j1..), every
    // one moving.
    assert_eq!(chain.nv(&m).unwrap(), 1);
    assert_eq!(foreign.nv(&big).unwrap(), 4);
    for cj in &chain.joints {
        assert!(chain.moves_dof(&m, cj.joint, 0).unwrap());
    }
}

#[test]
fn autodiff_kinematics_refuse_foreign_ids_and_wrong_lengths() {
    let (a, b): (Real, Real) = (0.3, -0.8);
    let q = [a, b];
    let (m, ws) = two_joint_at(&q);
    let big = planar(5);
    let zero = vec![0.0; m.nv()];
    let motions = autodiff::integrate_motions(&m, &q, &zero).unwrap();
    let world = autodiff::forward_kinematics(&m, &motions).unwrap();
    // Wrong lengths of q, v and the poses.
    assert_eq!(
        autodiff::integrate_motions(&m, &[0.0; 3], &zero).unwrap_err(),
        wrong_length(2, 3)
    );
    assert_eq!(
        autodiff::integrate_motions(&m, &q, &[0.0; 1]).unwrap_err(),
        KinematicsError::Config(ConfigError::TangentLength {
            expected: 2,
            found: 1
        })
    );
    let short = vec![autodiff::Pose::<Real>::identity(); 1];
    let workspace = |found| KinematicsError::Workspace { expected: 2, found };
    assert_eq!(
        autodiff::forward_kinematics(&m, &short).unwrap_err(),
        workspace(1)
    );
    let tip = m.frame("tip").unwrap();
    assert_eq!(
        autodiff::frame_pose(&m, &short, tip).unwrap_err(),
        workspace(1)
    );
    // Foreign frames and joints.
    for (f, index) in [
        (FrameId(3), 3),
        (FrameId(usize::MAX), usize::MAX),
        (big.frame("tip").unwrap(), 5),
    ] {
        let want = KinematicsError::Model(out_of_range("frame", index, 3));
        assert_eq!(autodiff::frame_pose(&m, &world, f).unwrap_err(), want);
        let goal = Goal::new(f, Target::Position(Vec3::zeros()));
        assert_eq!(
            autodiff::goal_residual(&m, &world, &goal).unwrap_err(),
            want
        );
    }
    let mut w = world.clone();
    for (id, index) in bad_joints() {
        assert_eq!(
            autodiff::forward_kinematics_subtree(&m, &motions, &mut w, id).unwrap_err(),
            KinematicsError::Model(out_of_range("joint", index, 2))
        );
    }
    let mut w_short = short.clone();
    assert_eq!(
        autodiff::forward_kinematics_subtree(&m, &motions, &mut w_short, JointId(0)).unwrap_err(),
        workspace(1)
    );
    assert_eq!(w, world, "a refused call writes nothing");
    // In range: the tip agrees with the checked forward kinematics, and the residual is the
    // weighted difference to the target.
    let x = autodiff::frame_pose(&m, &world, tip).unwrap().to_iso();
    let want = ws.frame_pose(&m, tip).unwrap();
    assert!((x.translation.vector - want.translation.vector).norm() < 1e-12);
    assert!(x.rotation.angle_to(&want.rotation) < 1e-12);
    let target = Vec3::new(0.5, 0.5, 0.0);
    let mut goal = Goal::new(tip, Target::Position(target));
    goal.position_weight = 2.0;
    let r = autodiff::goal_residual(&m, &world, &goal).unwrap();
    let closed = Vec3::new(a.cos() + (a + b).cos(), a.sin() + (a + b).sin(), 0.0);
    let e = (closed - target) * 2.0;
    assert!(
        (Vec3::new(r[0], r[1], r[2]) - e).norm() < 1e-12,
        "{r:?} vs {e}"
    );
    // The sub-tree of j1 after a change of j1's angle: as a whole forward kinematics.
    let q2 = [a, b + 0.4];
    let motions2 = autodiff::integrate_motions(&m, &q2, &zero).unwrap();
    autodiff::forward_kinematics_subtree(&m, &motions2, &mut w, JointId(1)).unwrap();
    let full = autodiff::forward_kinematics(&m, &motions2).unwrap();
    for (x, y) in w.iter().zip(&full) {
        assert!((x.to_iso().translation.vector - y.to_iso().translation.vector).norm() < 1e-12);
    }
}

#[test]
fn configuration_functions_refuse_wrong_lengths_and_write_nothing() {
    let m = planar(2);
    let tangent = |found| ConfigError::TangentLength { expected: 2, found };
    let length = |found| ConfigError::Length { expected: 2, found };
    let q = [0.3, -0.8];
    let v = [0.1, 0.2];
    for n in [0, 1, 3] {
        let bad = vec![0.5; n];
        let mut out = vec![7.0; n];
        let mut out2 = [7.0; 2];
        assert_eq!(m.integrate(&bad, &v, &mut out2).unwrap_err(), length(n));
        assert_eq!(m.integrate(&q, &bad, &mut out2).unwrap_err(), tangent(n));
        assert_eq!(m.integrate(&q, &v, &mut out).unwrap_err(), length(n));
        assert_eq!(m.difference(&bad, &q, &mut out2).unwrap_err(), length(n));
        assert_eq!(m.difference(&q, &bad, &mut out2).unwrap_err(), length(n));
        assert_eq!(m.difference(&q, &q, &mut out).unwrap_err(), tangent(n));
        assert_eq!(
            m.integrate_in_place(&mut out, &v, 1.0).unwrap_err(),
            length(n)
        );
        let mut q_copy = q;
        assert_eq!(
            m.integrate_in_place(&mut q_copy, &bad, 1.0).unwrap_err(),
            tangent(n)
        );
        assert_eq!(m.joint_values(&bad).unwrap_err(), length(n));
        assert_eq!(
            m.set_joint_values(&mut out, &[("j0".into(), vec![1.0])])
                .unwrap_err(),
            length(n)
        );
        assert_eq!(m.clamp_joints_reporting(&mut out).unwrap_err(), length(n));
        assert_eq!(m.within_limits(&bad, 0.0).unwrap_err(), length(n));
        assert_eq!(m.clamp_to_limits(&mut out).unwrap_err(), length(n));
        let mut rng = sinew::math::Rng::new(1);
        assert_eq!(m.random_into(&mut rng, &mut out).unwrap_err(), length(n));
        assert_eq!(m.scale_config(&mut out, 2.0).unwrap_err(), length(n));
        assert_eq!(out, vec![7.0; n], "a refused call writes nothing");
        assert_eq!(out2, [7.0; 2]);
        assert_eq!(q_copy, q);
    }
    // In range: revolute coordinates add and subtract.
    let mut q1 = [0.0; 2];
    m.integrate(&q, &v, &mut q1).unwrap();
    assert_eq!(q1, [q[0] + v[0], q[1] + v[1]]);
    let mut back = [0.0; 2];
    m.difference(&q, &q1, &mut back).unwrap();
    assert!((back[0] - v[0]).abs() < 1e-15 && (back[1] - v[1]).abs() < 1e-15);
    let values = m.joint_values(&q).unwrap();
    assert_eq!(
        values,
        vec![("j0".into(), vec![q[0]]), ("j1".into(), vec![q[1]])]
    );
    assert!(m.within_limits(&q, 0.0).unwrap());
}

#[test]
fn limits_on_a_limited_arm_are_checked_against_the_range() {
    let mut b = ModelBuilder::new("limited");
    b.joint_with_limit(
        "j0",
        None,
        JointKind::Revolute {
            axis: Vec3::z_axis(),
        },
        Iso3::identity(),
        sinew::model::JointLimit::Range {
            lower: -0.5,
            upper: 0.5,
        },
    );
    let m = b.finish().unwrap();
    assert!(m.within_limits(&[0.4], 0.0).unwrap());
    assert!(!m.within_limits(&[0.6], 0.0).unwrap());
    let mut q = [0.6];
    assert_eq!(m.clamp_joints_reporting(&mut q).unwrap(), vec!["j0"]);
    assert_eq!(q, [0.5]);
    let mut q = [-0.9];
    m.clamp_to_limits(&mut q).unwrap();
    assert_eq!(q, [-0.5]);
    assert_eq!(
        m.within_limits(&[0.0, 0.0], 0.0).unwrap_err(),
        ConfigError::Length {
            expected: 1,
            found: 2
        }
    );
}

#[test]
fn task_rows_refuse_foreign_goals_workspaces_and_short_buffers() {
    let (a, b): (Real, Real) = (0.3, -0.8);
    let q = [a, b];
    let (m, ws) = two_joint_at(&q);
    let big = planar(5);
    let tip = m.frame("tip").unwrap();
    let target = Vec3::new(0.5, 0.5, 0.0);
    let goal = Goal::new(tip, Target::Position(target));
    let chain = Chain::with_hold(&m, m.frame("j0").unwrap(), tip, BaseHold::Position).unwrap();
    let col_of = [0, 1];
    let mut out = [7.0; 3];
    let mut jac = nalgebra::DMatrix::zeros(3, 2);
    // A goal on the big model's tip.
    let foreign = Goal::new(big.frame("tip").unwrap(), Target::Position(target));
    let want = KinematicsError::Model(out_of_range("frame", 5, 3));
    assert_eq!(
        goal_residual(&m, &ws, &foreign, &mut out).unwrap_err(),
        want
    );
    assert_eq!(
        goal_jacobian(&m, &ws, &q, &foreign, &chain, &col_of, &mut jac, 0).unwrap_err(),
        want
    );
    // A workspace of another model, a short residual buffer.
    let other = Workspace::new(&planar(3));
    assert_eq!(
        goal_residual(&m, &other, &goal, &mut out).unwrap_err(),
        KinematicsError::Workspace {
            expected: 2,
            found: 3
        }
    );
    assert_eq!(
        goal_residual(&m, &ws, &goal, &mut [0.0; 2]).unwrap_err(),
        KinematicsError::Buffer {
            what: "residual",
            needed: 3,
            found: 2
        }
    );
    // The Jacobian: a wrong q, a foreign chain, a column map of the wrong length, rows past
    // the matrix, a column past it.
    assert_eq!(
        goal_jacobian(&m, &ws, &[0.0; 3], &goal, &chain, &col_of, &mut jac, 0).unwrap_err(),
        wrong_length(2, 3)
    );
    let big_chain = Chain::by_name(&big, "j0", "j4").unwrap();
    assert_eq!(
        goal_jacobian(&m, &ws, &q, &goal, &big_chain, &col_of, &mut jac, 0).unwrap_err(),
        KinematicsError::Model(out_of_range("frame", 4, 3))
    );
    assert_eq!(
        goal_jacobian(&m, &ws, &q, &goal, &chain, &[0], &mut jac, 0).unwrap_err(),
        KinematicsError::Buffer {
            what: "column map (one entry per tangent coordinate)",
            needed: 2,
            found: 1
        }
    );
    assert_eq!(
        goal_jacobian(&m, &ws, &q, &goal, &chain, &col_of, &mut jac, 1).unwrap_err(),
        KinematicsError::Buffer {
            what: "Jacobian's rows",
            needed: 4,
            found: 3
        }
    );
    assert_eq!(
        goal_jacobian(&m, &ws, &q, &goal, &chain, &[0, 5], &mut jac, 0).unwrap_err(),
        KinematicsError::Buffer {
            what: "Jacobian's columns",
            needed: 6,
            found: 2
        }
    );
    assert_eq!(out, [7.0; 3], "a refused call writes nothing");
    assert!(jac.iter().all(|&x| x == 0.0));
    // In range: the residual and Jacobian of the closed form.
    goal_residual(&m, &ws, &goal, &mut out).unwrap();
    let closed = Vec3::new(a.cos() + (a + b).cos(), a.sin() + (a + b).sin(), 0.0);
    assert!((Vec3::from(out) - (closed - target)).norm() < 1e-12);
    goal_jacobian(&m, &ws, &q, &goal, &chain, &col_of, &mut jac, 0).unwrap();
    let want = planar_position_jacobian(a, b);
    assert!((&jac - &want).abs().max() < 1e-12, "{jac} vs {want}");
}

#[test]
fn problem_queries_refuse_goal_indices_foreign_workspaces_and_joints() {
    let (a, b): (Real, Real) = (0.3, -0.8);
    let (m, ws) = two_joint_at(&[a, b]);
    let mut p = tip_problem(&m);
    for i in [1, usize::MAX] {
        assert_eq!(
            p.reach(i).unwrap_err(),
            sinew::solver::SolveError::NoGoal { index: i, goals: 1 }
        );
        assert_eq!(
            p.goal_error(&m, &ws, i).unwrap_err(),
            KinematicsError::Goal { index: i, count: 1 }
        );
    }
    let other = Workspace::new(&planar(3));
    assert_eq!(
        p.goal_error(&m, &other, 0).unwrap_err(),
        KinematicsError::Workspace {
            expected: 2,
            found: 3
        }
    );
    // A problem of the big model asked about the small one: its tip is not the small model's.
    let big = planar(5);
    let foreign = tip_problem(&big);
    assert_eq!(
        foreign.goal_error(&m, &ws, 0).unwrap_err(),
        KinematicsError::Model(out_of_range("frame", 5, 3))
    );
    let dofs = p.dofs().to_vec();
    for (id, index) in bad_joints() {
        assert_eq!(
            p.move_joints(&m, &[JointId(0), id]).unwrap_err(),
            out_of_range("joint", index, 2)
        );
    }
    assert_eq!(p.dofs(), dofs, "a refused call changes nothing");
    let mut q = [a, b];
    let mut w = ws.clone();
    assert_eq!(
        p.place_anchor(&m, &mut [0.0; 3], &mut w, &Iso3::identity())
            .unwrap_err(),
        wrong_length(2, 3)
    );
    let mut other = other;
    assert_eq!(
        p.place_anchor(&m, &mut q, &mut other, &Iso3::identity())
            .unwrap_err(),
        KinematicsError::Workspace {
            expected: 2,
            found: 3
        }
    );
    assert_eq!(
        foreign
            .place_anchor(&m, &mut q, &mut w, &Iso3::identity())
            .unwrap_err(),
        KinematicsError::Model(out_of_range("frame", 5, 3))
    );
    // In range: the arm reaches 2 from its first joint, and the error is the distance of the
    // closed-form tip from the target.
    assert!((p.reach(0).unwrap() - 2.0).abs() < 1e-12);
    let tip = Vec3::new(a.cos() + (a + b).cos(), a.sin() + (a + b).sin(), 0.0);
    let e = p.goal_error(&m, &ws, 0).unwrap();
    assert!((e.position - (tip - Vec3::new(0.5, 0.5, 0.0)).norm()).abs() < 1e-12);
    assert_eq!(e.orientation, 0.0);
    // No anchor on this arm: placing it changes nothing.
    p.place_anchor(&m, &mut q, &mut w, &Iso3::identity())
        .unwrap();
    assert_eq!(q, [a, b]);
    p.move_joints(&m, &[JointId(0), JointId(1)]).unwrap();
}

/// The two-joint planar arm with a world frame at the origin, and its chain from the world to
/// the tip (both joints, revolute about z, links 1 long).
fn planar_world() -> (Model, Chain) {
    let m = planar(2)
        .with_frame("world", None, Iso3::identity())
        .unwrap();
    let chain = Chain::by_name(&m, "world", "tip").unwrap();
    assert_eq!(chain.joints.len(), 2);
    (m, chain)
}

#[test]
fn serial_chain_queries_refuse_indices_and_lengths_and_give_the_closed_form() {
    let (m, chain) = planar_world();
    let serial = SerialChain::new(&m, &chain).unwrap();
    assert_eq!(serial.dof(), 2);
    let bad_index = |index| KinematicsError::ChainJoint { index, count: 2 };
    let coords = |found| KinematicsError::ChainCoordinates { expected: 2, found };
    let mut st = sinew::kinematics::SerialState::default();
    for k in [2, usize::MAX] {
        assert_eq!(serial.limits(k).unwrap_err(), bad_index(k));
        assert_eq!(serial.is_prismatic(k).unwrap_err(), bad_index(k));
        assert_eq!(serial.joint(k).unwrap_err(), bad_index(k));
        assert_eq!(serial.column(&st, k).unwrap_err(), bad_index(k));
    }
    // Chain coordinates of the wrong length, and a configuration of another model (the big
    // arm's five values).
    let mut q = [7.0; 2];
    let mut big_q = [7.0; 5];
    for n in [0, 1, 3] {
        let mut x = vec![7.0; n];
        assert_eq!(serial.forward(&x, &mut st).unwrap_err(), coords(n));
        assert_eq!(serial.tip_pose(&x).unwrap_err(), coords(n));
        assert_eq!(serial.gather(&q, &mut x).unwrap_err(), coords(n));
        assert_eq!(serial.scatter(&x, &mut q).unwrap_err(), coords(n));
        assert_eq!(x, vec![7.0; n]);
    }
    let mut x = [7.0; 2];
    assert_eq!(
        serial.gather(&big_q, &mut x).unwrap_err(),
        wrong_length(2, 5)
    );
    assert_eq!(
        serial.scatter(&[0.1, 0.2], &mut big_q).unwrap_err(),
        wrong_length(2, 5)
    );
    assert_eq!(
        (q, x, big_q),
        ([7.0; 2], [7.0; 2], [7.0; 5]),
        "nothing written"
    );
    // In range: the model's joints, no limits, revolute, and the closed form's tip and columns.
    let (a, b): (Real, Real) = (0.3, -0.8);
    assert_eq!(serial.joint(1).unwrap(), m.joint_id("j1").unwrap());
    assert_eq!(
        serial.limits(0).unwrap(),
        (Real::NEG_INFINITY, Real::INFINITY)
    );
    assert!(!serial.is_prismatic(1).unwrap());
    serial.scatter(&[a, b], &mut q).unwrap();
    assert_eq!(q, [a, b]);
    serial.gather(&q, &mut x).unwrap();
    assert_eq!(x, [a, b]);
    serial.forward(&x, &mut st).unwrap();
    let tip = Vec3::new(a.cos() + (a + b).cos(), a.sin() + (a + b).sin(), 0.0);
    assert!((st.tip_position - tip).norm() < 1e-12);
    assert!((serial.tip_pose(&x).unwrap().translation.vector - tip).norm() < 1e-12);
    let (lin, ang) = serial.column(&st, 1).unwrap();
    assert!((lin - Vec3::new(-(a + b).sin(), (a + b).cos(), 0.0)).norm() < 1e-12);
    assert!((ang - Vec3::z()).norm() < 1e-12);
}

#[test]
fn arm_solver_refuses_seeds_and_outputs_of_the_wrong_length() {
    let (m, chain) = planar_world();
    let mut ik = sinew::solver::arm::ArmIk::new(&m, &chain).unwrap();
    let coords = |found| KinematicsError::ChainCoordinates { expected: 2, found };
    let target = Iso3::translation(1.0, 1.0, 0.0);
    for n in [0, 1, 3] {
        let mut v = vec![7.0; n];
        let mut out = [7.0; 2];
        assert_eq!(ik.mid_configuration(&mut v).unwrap_err(), coords(n));
        assert_eq!(ik.forward(&v).unwrap_err(), coords(n));
        assert_eq!(ik.solve(&target, &v, &mut out).unwrap_err(), coords(n));
        assert_eq!(
            ik.solve(&target, &[0.1, 0.2], &mut v).unwrap_err(),
            coords(n)
        );
        assert_eq!(
            ik.solve_seeded(&target, &v, &mut out).unwrap_err(),
            coords(n)
        );
        assert_eq!((v, out), (vec![7.0; n], [7.0; 2]), "nothing written");
    }
    assert_eq!(
        ik.limits(2).unwrap_err(),
        KinematicsError::ChainJoint { index: 2, count: 2 }
    );
    // In range: the tip of the closed form at the mid configuration (no limits: zeros).
    let mut mid = [7.0; 2];
    ik.mid_configuration(&mut mid).unwrap();
    assert_eq!(mid, [0.0, 0.0]);
    let (a, b): (Real, Real) = (0.3, -0.8);
    let tip = Vec3::new(a.cos() + (a + b).cos(), a.sin() + (a + b).sin(), 0.0);
    assert!((ik.forward(&[a, b]).unwrap().translation.vector - tip).norm() < 1e-12);
}

#[test]
fn humanoid_map_queries_refuse_a_map_with_foreign_joints() {
    use sinew::humanoid::{HumanoidError, HumanoidMap, Role, Side};
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/bvh/games105_walk60.bvh");
    let bvh = sinew::io::bvh::load_bvh(&path, &sinew::io::bvh::BvhOptions::default()).unwrap();
    let m = &bvh.model;
    let map = HumanoidMap::detect(m).unwrap();
    let n = m.joints().len();
    // A joint of a bigger model, past this one's joints.
    let big = planar(n + 5);
    let foreign = big.joint_id(&format!("j{}", n + 2)).unwrap();
    let mut bad = map.clone();
    bad.set(Role::Head, Some(foreign));
    let want = HumanoidError::UnknownJoint {
        role: Role::Head.name(),
        error: out_of_range("joint", n + 2, n),
    };
    assert_eq!(bad.check_joints(m).unwrap_err(), want);
    assert_eq!(bad.body_frame(m).unwrap_err(), want);
    assert_eq!(bad.spine_joints(m).unwrap_err(), want);
    assert_eq!(bad.neck_joints(m).unwrap_err(), want);
    assert_eq!(
        bad.path(m, Role::Hips, Role::Foot(Side::Left)).unwrap_err(),
        want
    );
    assert_eq!(bad.toe_frame(m, Side::Left).unwrap_err(), want);
    assert_eq!(bad.hand_tip_frame(m, Side::Left).unwrap_err(), want);
    // An index out of range on its own.
    bad.set(Role::Head, Some(JointId(usize::MAX)));
    assert_eq!(
        bad.body_frame(m).unwrap_err(),
        HumanoidError::UnknownJoint {
            role: Role::Head.name(),
            error: out_of_range("joint", usize::MAX, n),
        }
    );
    // The model's own map: the body's up is the rest pose's hips-to-head direction, and the
    // path from the hips to a foot follows the foot's parents.
    let mut ws = Workspace::new(m);
    forward_kinematics(m, &m.neutral(), &mut ws).unwrap();
    let at = |r: Role| {
        ws.joint_pose(map.get(r).unwrap())
            .unwrap()
            .translation
            .vector
    };
    let up = (at(Role::Head) - at(Role::Hips)).normalize();
    let body = map.body_frame(m).unwrap();
    assert!((body.up - up).norm() < 1e-12, "{} vs {up}", body.up);
    let (hips, foot) = (
        map.get(Role::Hips).unwrap(),
        map.get(Role::Foot(Side::Left)).unwrap(),
    );
    let mut up_the_tree = vec![foot];
    while *up_the_tree.last().unwrap() != hips {
        let j = *up_the_tree.last().unwrap();
        up_the_tree.push(m.joint(j).unwrap().parent.unwrap());
    }
    up_the_tree.reverse();
    assert_eq!(
        map.path(m, Role::Hips, Role::Foot(Side::Left)).unwrap(),
        Some(up_the_tree)
    );
}

#[test]
fn frame_tracks_refuse_foreign_frames_and_wrong_lengths_and_follow_the_closed_form() {
    let m = planar(2);
    let big = planar(5);
    let tip = m.frame("tip").unwrap();
    let qs = vec![vec![0.3, -0.8], vec![1.0, 0.5]];
    for (f, index) in [
        (FrameId(3), 3),
        (FrameId(usize::MAX), usize::MAX),
        (big.frame("tip").unwrap(), 5),
    ] {
        let want = KinematicsError::Model(out_of_range("frame", index, 3));
        assert_eq!(
            sinew::motion::positions_of(&m, &qs, &[tip, f]).unwrap_err(),
            want
        );
        assert_eq!(
            sinew::prior::eval::frame_tracks(&m, &qs, &[tip, f]).unwrap_err(),
            want
        );
    }
    let bad = vec![vec![0.3, -0.8], vec![0.0; 5]];
    assert_eq!(
        sinew::motion::positions_of(&m, &bad, &[tip]).unwrap_err(),
        wrong_length(2, 5)
    );
    assert_eq!(
        sinew::prior::eval::frame_tracks(&m, &bad, &[tip]).unwrap_err(),
        wrong_length(2, 5)
    );
    // In range: the tip of each configuration, out[frame][configuration] and
    // out[configuration][frame].
    let closed = |q: &[Real]| {
        Vec3::new(
            q[0].cos() + (q[0] + q[1]).cos(),
            q[0].sin() + (q[0] + q[1]).sin(),
            0.0,
        )
    };
    let by_frame = sinew::motion::positions_of(&m, &qs, &[tip]).unwrap();
    let by_q = sinew::prior::eval::frame_tracks(&m, &qs, &[tip]).unwrap();
    for (i, q) in qs.iter().enumerate() {
        assert!((by_frame[0][i] - closed(q)).norm() < 1e-12);
        assert!((by_q[i][0] - closed(q)).norm() < 1e-12);
    }
}

/// A root with position and rotation channels and one child with rotations, two frames.
const TWO_JOINT_BVH: &str = "HIERARCHY
ROOT hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT knee
  {
    OFFSET 0 -1 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 -1 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.1
1 2 3 0 0 0 30 0 0
4 5 6 0 0 0 -45 0 0
";

#[test]
fn bvh_rows_and_offsets_refuse_indices_and_lengths() {
    use sinew::io::bvh::{BvhOptions, from_document, from_text, parse};
    let doc = parse(TWO_JOINT_BVH).unwrap();
    assert_eq!((doc.num_frames, doc.num_channels()), (2, 9));
    assert_eq!(doc.frame(2), None);
    assert_eq!(doc.frame(usize::MAX), None);
    assert_eq!(doc.channel_offset(3), None);
    assert_eq!(doc.channel_offset(usize::MAX), None);
    // In range: the file's own values and channel counts.
    assert_eq!(
        doc.frame(1).unwrap(),
        [4., 5., 6., 0., 0., 0., -45., 0., 0.]
    );
    assert_eq!(
        (
            doc.channel_offset(0),
            doc.channel_offset(1),
            doc.channel_offset(2)
        ),
        (Some(0), Some(6), Some(9))
    );
    // A document whose motion is shorter than its frames say is refused when made a model.
    let mut short = doc.clone();
    short.motion.truncate(10);
    assert_eq!(short.frame(1), None);
    let e = from_document(short, "short", &BvhOptions::default()).unwrap_err();
    assert!(
        e.to_string()
            .contains("10 motion values, but 2 frames of 9 channels"),
        "{e}"
    );
    // Rows and configurations of the wrong length.
    let bvh = from_text(TWO_JOINT_BVH, "two", &BvhOptions::default()).unwrap();
    let nq = bvh.model.nq();
    let mut q = vec![7.0; nq];
    let row_error = |found| KinematicsError::Buffer {
        what: "BVH frame row",
        needed: 9,
        found,
    };
    assert_eq!(bvh.row_to_q(&[0.0; 8], &mut q).unwrap_err(), row_error(8));
    assert_eq!(
        bvh.row_to_q(doc.frame(0).unwrap(), &mut vec![0.0; nq + 1])
            .unwrap_err(),
        wrong_length(nq, nq + 1)
    );
    let mut row = [7.0; 9];
    assert_eq!(
        bvh.q_to_row(&bvh.clip.frames[0], None, &mut [0.0; 10])
            .unwrap_err(),
        row_error(10)
    );
    assert_eq!(
        bvh.q_to_row(&bvh.clip.frames[0], Some(&[0.0; 3]), &mut row)
            .unwrap_err(),
        row_error(3)
    );
    assert_eq!(
        bvh.q_to_row(&[0.0; 2], None, &mut row).unwrap_err(),
        wrong_length(nq, 2)
    );
    assert_eq!((&q, row), (&vec![7.0; nq], [7.0; 9]), "nothing written");
    // In range: a row read back is the clip's frame, and written again is the file's row.
    bvh.row_to_q(doc.frame(1).unwrap(), &mut q).unwrap();
    assert_eq!(q, bvh.clip.frames[1]);
    bvh.q_to_row(&q, None, &mut row).unwrap();
    for (a, b) in row.iter().zip(doc.frame(1).unwrap()) {
        assert!((a - b).abs() < 1e-9, "{row:?}");
    }
}

/// A ball joint under a revolute root: the cone's joint is `ball` (joint 1).
fn ball_arm() -> Model {
    let mut b = ModelBuilder::new("ball");
    b.joint(
        "root",
        None,
        JointKind::Revolute {
            axis: Vec3::z_axis(),
        },
        Iso3::identity(),
    );
    b.joint(
        "ball",
        Some("root"),
        JointKind::Spherical,
        Iso3::translation(1.0, 0.0, 0.0),
    );
    b.finish().unwrap()
}

#[test]
fn cone_checks_refuse_wrong_lengths_and_foreign_limits() {
    use sinew::limit::{Cone, Limits};
    let m = ball_arm();
    let cone = Cone {
        bone: Vec3::x(),
        centre: Vec3::x(),
        swing: 0.5,
        twist_min: -0.2,
        twist_max: 0.2,
    };
    let mut limits = Limits::default();
    limits.set_cone(&m, JointId(1), cone).unwrap();
    assert_eq!(
        limits.within_cones(&m, &[0.0; 4], 0.0).unwrap_err(),
        wrong_length(5, 4)
    );
    // The limits of the ball arm asked about the planar arm, whose joint 1 is its last.
    let small = planar(1);
    assert_eq!(
        limits.within_cones(&small, &[0.0], 0.0).unwrap_err(),
        KinematicsError::Model(out_of_range("joint", 1, 1))
    );
    // In range: the rest pose is within, a swing of 0.8 rad about y is not.
    let mut q = m.neutral();
    assert!(limits.within_cones(&m, &q, 0.0).unwrap());
    let (s, c) = (0.4_f64.sin(), 0.4_f64.cos());
    q[1..5].copy_from_slice(&[0.0, s, 0.0, c]);
    assert!(!limits.within_cones(&m, &q, 0.0).unwrap());
}

/// The planar 2R arm's tip-position Jacobian (unit links) at joint angles `a`, `b`: the closed
/// form the library's Jacobians are checked against.
fn planar_position_jacobian(a: f64, b: f64) -> nalgebra::DMatrix<f64> {
    nalgebra::DMatrix::from_row_slice(
        3,
        2,
        &[
            -a.sin() - (a + b).sin(),
            -(a + b).sin(),
            a.cos() + (a + b).cos(),
            (a + b).cos(),
            0.0,
            0.0,
        ],
    )
}

#[test]
fn problem_errors_and_status_refuse_foreign_workspaces_and_problems() {
    use sinew::solver::{SolveError, Status};
    let (a, b): (Real, Real) = (0.3, -0.8);
    let (m, ws) = two_joint_at(&[a, b]);
    let mut p = tip_problem(&m);
    let other = Workspace::new(&planar(3));
    let ws_err = KinematicsError::Workspace {
        expected: 2,
        found: 3,
    };
    assert_eq!(p.errors(&m, &other).unwrap_err(), ws_err);
    assert_eq!(
        p.classify(&m, &other, Status::MaxIterations).unwrap_err(),
        ws_err
    );
    assert_eq!(p.any_unreachable(&m, &other).unwrap_err(), ws_err);
    assert_eq!(p.beyond_reach(&m, &other).unwrap_err(), ws_err);
    match p.start_errors(&m, &other).unwrap_err() {
        SolveError::Kinematics(e) => assert_eq!(e, ws_err),
        e => panic!("expected a workspace error, got {e:?}"),
    }
    // A problem of the big model asked about the small one: its tip is not the small model's.
    let foreign = tip_problem(&planar(5));
    let frame_err = KinematicsError::Model(out_of_range("frame", 5, 3));
    assert_eq!(foreign.errors(&m, &ws).unwrap_err(), frame_err);
    assert_eq!(
        foreign
            .classify(&m, &ws, Status::MaxIterations)
            .unwrap_err(),
        frame_err
    );
    assert_eq!(foreign.any_unreachable(&m, &ws).unwrap_err(), frame_err);
    assert_eq!(foreign.beyond_reach(&m, &ws).unwrap_err(), frame_err);
    match foreign.start_errors(&m, &ws).unwrap_err() {
        SolveError::Kinematics(e) => assert_eq!(e, frame_err),
        e => panic!("expected a frame error, got {e:?}"),
    }
    // In range: the closed-form tip's distance from the target, its square as the cost (unit
    // weights), and the arm (links 1 + 1, reaching 0 to 2 from its first joint) reaches it.
    let tip = Vec3::new(a.cos() + (a + b).cos(), a.sin() + (a + b).sin(), 0.0);
    let d = (tip - Vec3::new(0.5, 0.5, 0.0)).norm();
    let (pe, oe, cost) = p.errors(&m, &ws).unwrap();
    assert!((pe - d).abs() < 1e-12 && oe == 0.0 && (cost - d * d).abs() < 1e-12);
    assert_eq!(p.start_errors(&m, &ws).unwrap(), (pe, oe, cost));
    assert_eq!(
        p.classify(&m, &ws, Status::MaxIterations).unwrap(),
        (Status::MaxIterations, pe, oe)
    );
    assert!(!p.any_unreachable(&m, &ws).unwrap() && !p.beyond_reach(&m, &ws).unwrap());
    // 3 from the first joint: beyond the arm's reach of 2.
    p.set_target(0, Target::Position(Vec3::new(3.0, 0.0, 0.0)))
        .unwrap();
    assert!(p.any_unreachable(&m, &ws).unwrap() && p.beyond_reach(&m, &ws).unwrap());
    let (pe, _, _) = p.errors(&m, &ws).unwrap();
    assert!((pe - (tip - Vec3::new(3.0, 0.0, 0.0)).norm()).abs() < 1e-12);
    assert_eq!(
        p.classify(&m, &ws, Status::MaxIterations).unwrap().0,
        Status::Unreachable
    );
}

#[test]
fn motion_queries_refuse_foreign_maps_workspaces_and_frames() {
    use sinew::humanoid::{HumanoidError, HumanoidMap, Role, Side};
    use sinew::motion::contacts::{foot_point_frames, point_clearance};
    use sinew::motion::{MotionError, estimate_up, heading};
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/bvh/games105_walk60.bvh");
    let bvh = sinew::io::bvh::load_bvh(&path, &sinew::io::bvh::BvhOptions::default()).unwrap();
    let (m, clip) = (&bvh.model, &bvh.clip);
    let map = HumanoidMap::detect(m).unwrap();
    let n = m.joints().len();
    let mut ws = Workspace::new(m);
    forward_kinematics(m, &clip.frames[0], &mut ws).unwrap();
    // A map whose head is a joint of a bigger model, past this one's joints.
    let (bad, want) = sinew_testkit::checks::foreign_head(m, &map);
    assert_eq!(
        estimate_up(m, &bad, clip).unwrap_err(),
        MotionError::Map(want.clone())
    );
    assert_eq!(
        heading(m, &bad, &ws, &Vec3::y()).unwrap_err(),
        MotionError::Map(want.clone())
    );
    assert_eq!(point_clearance(m, &bad).unwrap_err(), want);
    assert_eq!(foot_point_frames(m, &bad, Side::Left).unwrap_err(), want);
    // A frame one coordinate short, a workspace of another model, a map without hips.
    let nq = clip.frames[0].len();
    let mut short = clip.clone();
    short.frames[1].pop();
    assert_eq!(
        estimate_up(m, &map, &short).unwrap_err(),
        MotionError::Kinematics(wrong_length(nq, nq - 1))
    );
    let other = Workspace::new(&planar(3));
    assert_eq!(
        heading(m, &map, &other, &Vec3::y()).unwrap_err(),
        MotionError::Kinematics(KinematicsError::Workspace {
            expected: n,
            found: 3
        })
    );
    let mut no_hips = map.clone();
    no_hips.set(Role::Hips, None);
    assert_eq!(
        heading(m, &no_hips, &ws, &Vec3::y()).unwrap_err(),
        MotionError::Map(HumanoidError::MissingRole(Role::Hips.name().to_string()))
    );
    // The model's own map: the up axis is the coordinate axis nearest the mean hips-to-head
    // direction over the clip.
    let (hips, head) = (map.get(Role::Hips).unwrap(), map.get(Role::Head).unwrap());
    let mut w = Workspace::new(m);
    let mut sum = Vec3::zeros();
    for q in &clip.frames {
        forward_kinematics(m, q, &mut w).unwrap();
        let d = w.joint_pose(head).unwrap().translation.vector
            - w.joint_pose(hips).unwrap().translation.vector;
        sum += d.normalize();
    }
    let k = sum.iamax();
    let mut axis = Vec3::zeros();
    axis[k] = sum[k].signum();
    let up = estimate_up(m, &map, clip).unwrap();
    assert_eq!(up, axis);
    // The heading's origin is the hips' position with its up component removed; forward and
    // left are unit, horizontal and at right angles.
    let (origin, fwd, left) = heading(m, &map, &ws, &up).unwrap();
    let p = ws.joint_pose(hips).unwrap().translation.vector;
    assert!((origin - (p - up * up.dot(&p))).norm() < 1e-9);
    assert!((fwd.norm() - 1.0).abs() < 1e-9 && fwd.dot(&up).abs() < 1e-9);
    assert!((left - up.cross(&fwd)).norm() < 1e-12);
    // The heel is the foot joint's frame, the toe the map's toe frame.
    let foot = map.get(Role::Foot(Side::Left)).unwrap();
    assert_eq!(
        foot_point_frames(m, &map, Side::Left).unwrap(),
        Some([
            m.joint_frame(foot).unwrap(),
            map.toe_frame(m, Side::Left).unwrap().unwrap()
        ])
    );
    let c = point_clearance(m, &map).unwrap();
    assert!(c.iter().all(|h| h.is_finite() && *h >= 0.0), "{c:?}");
}
