//! Foreign input to the collision queries, the rig's hinge axis, the prior's pose placement and
//! the BVH writers is a typed error, never a panic (the sequel of `checked_inputs.rs`):
//! `Capsule::world`, `CapsuleSet::default_pairs` and `min_distance` with a workspace of another
//! model or a capsule on a frame the model does not have; `Rig::hinge_axis` with a workspace of
//! another model; `place_pose` and `placed_rest_pose` with a foreign workspace, frame,
//! configuration or a target count that does not match; `Bvh::to_document`, `Bvh::write`,
//! `transfer_frames` and `document_preserving` with a frame of the wrong length (nothing
//! written); `Auto::choose` with a foreign workspace or problem. Each valid call is checked
//! against a closed form or a second formulation.

use sinew::collision::{Capsule, CapsuleSet, CollisionError};
use sinew::io::bvh::{BvhOptions, document_preserving, from_document, parse, transfer_frames};
use sinew::kinematics::{KinematicsError, Workspace, forward_kinematics};
use sinew::math::{Iso3, Quat, Real, Vec3};
use sinew::model::config::ConfigError;
use sinew::model::{FrameId, Model, ModelError};
use sinew_testkit::chains::planar;

fn out_of_range(what: &'static str, index: usize, count: usize) -> ModelError {
    ModelError::OutOfRange { what, index, count }
}

fn wrong_length(expected: usize, found: usize) -> KinematicsError {
    KinematicsError::Config(ConfigError::Length { expected, found })
}

fn repo() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

#[test]
fn capsule_queries_refuse_foreign_workspaces_and_frames() {
    let m = planar(2);
    let (j0, tip) = (m.frame("j0").unwrap(), m.frame("tip").unwrap());
    // A vertical capsule over the first joint (along z, which its turn leaves in place) and a
    // ball at the tip.
    let post = Capsule {
        name: "post".into(),
        frame: j0,
        a: Vec3::new(0.0, 0.0, 1.0),
        b: Vec3::new(0.0, 0.0, 2.0),
        radius: 0.1,
    };
    let ball = Capsule {
        name: "ball".into(),
        frame: tip,
        a: Vec3::zeros(),
        b: Vec3::new(0.5, 0.0, 0.0),
        radius: 0.2,
    };
    let (a, b) = (0.4, -1.2);
    let mut ws = Workspace::new(&m);
    forward_kinematics(&m, &[a, b], &mut ws).unwrap();
    let other = Workspace::new(&planar(3));
    let ws_err = KinematicsError::Workspace {
        expected: 2,
        found: 3,
    };
    assert_eq!(ball.world(&m, &other).unwrap_err(), ws_err);
    let lost = Capsule {
        frame: FrameId(7),
        ..ball.clone()
    };
    assert_eq!(
        lost.world(&m, &ws).unwrap_err(),
        KinematicsError::Model(out_of_range("frame", 7, 3))
    );
    // The tip of the two-link arm and half a link further along the last link.
    let p = Vec3::new(a.cos() + (a + b).cos(), a.sin() + (a + b).sin(), 0.0);
    let along = Vec3::new((a + b).cos(), (a + b).sin(), 0.0);
    let (e0, e1) = ball.world(&m, &ws).unwrap();
    assert!((e0 - p).norm() < 1e-12 && (e1 - (p + along * 0.5)).norm() < 1e-12);

    let mut set = CapsuleSet::new(&m, vec![post, ball]).unwrap();
    set.pairs = vec![(0, 1)];
    assert_eq!(
        set.min_distance(&m, &other).unwrap_err(),
        CollisionError::Kinematics(ws_err)
    );
    // The ball's segment lies in the plane z = 0, the post on the z axis from 1 to 2: the
    // nearest points are the post's foot (0, 0, 1) and the segment's point nearest the z axis.
    let (d, pair) = set.min_distance(&m, &ws).unwrap().unwrap();
    assert_eq!(pair, (0, 1));
    let s = (-p.dot(&along)).clamp(0.0, 0.5);
    let near = p + along * s;
    let want = (near.norm_squared() + 1.0).sqrt() - 0.3;
    assert!((d - want).abs() < 1e-12, "{d} vs {want}");
    // A capsule moved onto a frame the model does not have: refused, the pairs kept.
    set.capsules[1].frame = FrameId(9);
    let frame_err = CollisionError::Frame {
        capsule: "ball".into(),
        source: ModelError::UnknownName {
            name: "#9".into(),
            near: Vec::new(),
        },
    };
    assert_eq!(set.default_pairs(&m).unwrap_err(), frame_err);
    assert_eq!(set.min_distance(&m, &ws).unwrap_err(), frame_err);
    assert_eq!(set.pairs, vec![(0, 1)]);
}

#[test]
fn rig_hinge_axis_refuses_a_workspace_of_another_model() {
    use sinew::humanoid::{Role, Side};
    use sinew::rig::Rig;
    let path = repo().join("data/bvh/games105_walk60.bvh");
    let bvh = sinew::io::bvh::load_bvh(&path, &BvhOptions::default()).unwrap();
    let m = &bvh.model;
    let rig = Rig::humanoid(m).unwrap();
    let other = Workspace::new(&planar(3));
    assert_eq!(
        rig.hinge_axis(Role::Hand(Side::Left), &other).unwrap_err(),
        KinematicsError::Workspace {
            expected: m.joints().len(),
            found: 3
        }
    );
    // On the model's own workspace: a unit axis across the upper arm and the forearm of the
    // bent rest limb, or across the upper arm alone for a straight one.
    let mut ws = Workspace::new(m);
    forward_kinematics(m, &bvh.clip.frames[10], &mut ws).unwrap();
    let (u, mid, _) = rig.limb_joints(Role::Hand(Side::Left)).unwrap();
    let k = rig
        .hinge_axis(Role::Hand(Side::Left), &ws)
        .unwrap()
        .unwrap();
    let bone = ws.joint_pose(mid).unwrap().translation.vector
        - ws.joint_pose(u).unwrap().translation.vector;
    assert!((k.norm() - 1.0).abs() < 1e-9, "{k}");
    assert!(k.dot(&bone.normalize()).abs() < 1e-9, "{k} vs {bone}");
    assert_eq!(rig.hinge_axis(Role::Head, &ws).unwrap(), None);
}

#[test]
fn place_pose_refuses_foreign_input_and_fits_a_turned_and_moved_copy() {
    use sinew::prior::eval::{PlaceError, place_pose, placed_rest_pose};
    let m = sinew_testkit::chains::root_ball_hinge();
    let frames = [m.frame("ball").unwrap(), m.frame("hinge").unwrap()];
    // The ball turned 0.5 about z so that the hinge is off the y axis.
    let mut q = m.neutral();
    let bi = m.joint(m.joint_id("ball").unwrap()).unwrap().q_index;
    let r = Quat::from_scaled_axis(Vec3::z() * 0.5);
    q[bi..bi + 4].copy_from_slice(&[r.i, r.j, r.k, r.w]);
    let mut ws = Workspace::new(&m);
    forward_kinematics(&m, &q, &mut ws).unwrap();
    // The targets: the frames turned 0.7 about +y and moved by (1, -2, 3).
    let (yaw, shift) = (
        Quat::from_scaled_axis(Vec3::y() * 0.7),
        Vec3::new(1.0, -2.0, 3.0),
    );
    let targets: Vec<Vec3> = frames
        .iter()
        .map(|f| yaw * ws.frame_position(&m, *f).unwrap() + shift)
        .collect();
    let before = ws.world_from_joint.clone();
    let mut other = Workspace::new(&planar(5));
    assert_eq!(
        place_pose(&m, &mut other, &q, &frames, &targets).unwrap_err(),
        PlaceError::Kinematics(KinematicsError::Workspace {
            expected: 3,
            found: 5
        })
    );
    assert_eq!(
        place_pose(&m, &mut ws, &q[..m.nq() - 1], &frames, &targets).unwrap_err(),
        PlaceError::Kinematics(wrong_length(m.nq(), m.nq() - 1))
    );
    assert_eq!(
        place_pose(&m, &mut ws, &q, &[frames[0], FrameId(8)], &targets).unwrap_err(),
        PlaceError::Kinematics(KinematicsError::Model(out_of_range("frame", 8, 3)))
    );
    assert_eq!(
        place_pose(&m, &mut ws, &q, &frames, &targets[..1]).unwrap_err(),
        PlaceError::Targets {
            frames: 2,
            targets: 1
        }
    );
    assert_eq!(
        placed_rest_pose(&m, &mut ws, &frames, &targets[..1]).unwrap_err(),
        PlaceError::Targets {
            frames: 2,
            targets: 1
        }
    );
    assert_eq!(ws.world_from_joint, before);
    // The fit is exact: no misfit, and the placed pose puts the frames on the targets.
    let (placed, misfit) = place_pose(&m, &mut ws, &q, &frames, &targets).unwrap();
    assert!(misfit < 1e-20, "{misfit}");
    forward_kinematics(&m, &placed, &mut ws).unwrap();
    for (f, t) in frames.iter().zip(&targets) {
        let p = ws.frame_position(&m, *f).unwrap();
        assert!((p - t).norm() < 1e-12, "{p} vs {t}");
    }
}

#[test]
fn bvh_writers_refuse_frames_of_the_wrong_length_and_write_nothing() {
    let path = repo().join("data/bvh/games105_walk60.bvh");
    let text = std::fs::read_to_string(&path).unwrap();
    let doc = parse(&text).unwrap();
    let bvh = from_document(doc.clone(), "walk", &BvhOptions::default()).unwrap();
    let m = &bvh.model;
    let nq = m.nq();
    let frames: Vec<Vec<Real>> = bvh.clip.frames[..6].to_vec();
    let mut short = frames.clone();
    short[3].pop();
    assert_eq!(
        bvh.to_document(&short).unwrap_err(),
        wrong_length(nq, nq - 1)
    );
    let mut out: Vec<u8> = Vec::new();
    let e = bvh.write(&short, &mut out).unwrap_err();
    assert_eq!(e.kind(), std::io::ErrorKind::InvalidInput);
    let inner = e
        .get_ref()
        .and_then(|s| s.downcast_ref::<KinematicsError>());
    assert_eq!(inner, Some(&wrong_length(nq, nq - 1)));
    assert!(out.is_empty());
    assert_eq!(
        transfer_frames(m, m, &short).unwrap_err(),
        wrong_length(nq, nq - 1)
    );
    assert_eq!(
        document_preserving(&bvh, &doc, &bvh.clip, &short).unwrap_err(),
        wrong_length(nq, nq - 1)
    );
    let mut clip = bvh.clip.clone();
    clip.frames[0].push(0.0);
    assert_eq!(
        document_preserving(&bvh, &doc, &clip, &frames).unwrap_err(),
        wrong_length(nq, nq + 1)
    );

    // The document's rows are the checked per-row writer's, each continuous with the one
    // before; the file's own frames are kept exactly by the preserving writer.
    let written = bvh.to_document(&frames).unwrap();
    let nc = written.num_channels();
    let mut prev: Option<Vec<Real>> = None;
    for (f, q) in frames.iter().enumerate() {
        let mut row = vec![0.0; nc];
        bvh.q_to_row(q, prev.as_deref(), &mut row).unwrap();
        assert_eq!(written.frame(f).unwrap(), &row[..], "frame {f}");
        prev = Some(row);
    }
    let kept = document_preserving(&bvh, &doc, &bvh.clip, &frames).unwrap();
    for f in 0..frames.len() {
        assert_eq!(kept.frame(f), doc.frame(f), "frame {f}");
    }
    // Transferred onto the model itself, every joint keeps its world pose.
    let moved = transfer_frames(m, m, &frames).unwrap();
    let (mut wa, mut wb) = (Workspace::new(m), Workspace::new(m));
    for (a, b) in frames.iter().zip(&moved) {
        forward_kinematics(m, a, &mut wa).unwrap();
        forward_kinematics(m, b, &mut wb).unwrap();
        for (x, y) in wa.world_from_joint.iter().zip(&wb.world_from_joint) {
            assert!((x.translation.vector - y.translation.vector).norm() < 1e-9);
            assert!((x.rotation.inverse() * y.rotation).angle() < 1e-9);
        }
    }
}

#[test]
fn auto_choice_refuses_a_foreign_workspace_or_problem() {
    use sinew::solver::auto::{Auto, AutoChoice};
    use sinew::solver::{Problem, SolveOptions};
    use sinew::task::goal::{Goal, Target};
    let m = planar(2);
    let big = planar(5);
    let mut ws = Workspace::new(&m);
    forward_kinematics(&m, &[0.3, 0.4], &mut ws).unwrap();
    let on = |model: &Model, target: Target| {
        let tip = model.frame("tip").unwrap();
        let base = model.frame("j0").unwrap();
        Problem::new(
            model,
            base,
            vec![Goal::new(tip, target)],
            SolveOptions::default(),
        )
        .unwrap()
    };
    let point = on(&m, Target::Position(Vec3::new(1.0, 1.0, 0.0)));
    let foreign = on(&big, Target::Position(Vec3::new(1.0, 1.0, 0.0)));
    assert_eq!(
        Auto::choose(&m, &point, &Workspace::new(&big)).unwrap_err(),
        KinematicsError::Workspace {
            expected: 2,
            found: 5
        }
    );
    assert_eq!(
        Auto::choose(&m, &foreign, &ws).unwrap_err(),
        KinematicsError::Model(out_of_range("frame", 5, 3))
    );
    // By the module's rules: a point on a chain of two joints is a two-bone limb, a pose on a
    // chain of hinges running down from the base an arm; both fall back to LM (no ball joint).
    assert_eq!(
        Auto::choose(&m, &point, &ws).unwrap(),
        (AutoChoice::TwoBone, Some(AutoChoice::Lm))
    );
    let pose = on(&m, Target::Pose(Iso3::translation(1.0, 1.0, 0.0)));
    assert_eq!(
        Auto::choose(&m, &pose, &ws).unwrap(),
        (AutoChoice::Arm, Some(AutoChoice::Lm))
    );
}
