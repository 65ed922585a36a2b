//! BVH files as models: FK against an independent 4x4-matrix formulation, the read -> write ->
//! read round trip on every clip, continuity of Euler angles, and the lecture's revolute view.

use nalgebra::{Matrix4, Vector4};
use sinew::io::bvh::{BvhDocument, BvhOptions, load_bvh, parse};
use sinew::kinematics::{Workspace, forward_kinematics};
use sinew::math::Vec3;
use std::path::{Path, PathBuf};

/// Every BVH file of the repository's data folder.
fn repo_files() -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let mut out = Vec::new();
    collect(&root.join("data/bvh"), &mut out);
    assert!(out.len() >= 10, "found {} BVH files", out.len());
    out
}

/// Every BVH file of the shared data folder beside the repository (for the ignored tests).
fn shared_files() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/bvh");
    assert!(dir.is_dir(), "{} is absent", dir.display());
    let mut out = Vec::new();
    collect(&dir, &mut out);
    assert!(!out.is_empty(), "no BVH file in {}", dir.display());
    out
}

fn collect(dir: &Path, out: &mut Vec<PathBuf>) {
    let rd = std::fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    let mut entries: Vec<_> = rd.flatten().map(|e| e.path()).collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            collect(&p, out);
        } else if p.extension().is_some_and(|e| e == "bvh") {
            out.push(p);
        }
    }
}

/// Every joint's world position per the BVH definition, with plain 4x4 matrices.
fn reference_fk(doc: &BvhDocument, frame: usize) -> Vec<Vec3> {
    let row = doc.frame(frame).unwrap();
    let mut world: Vec<Matrix4<f64>> = Vec::with_capacity(doc.joints.len());
    let mut ch = 0;
    for j in &doc.joints {
        let mut t = Matrix4::identity();
        let mut off = j.offset;
        for c in &j.channels {
            if !c.is_rotation() {
                off[c.axis()] += row[ch + j.channels.iter().position(|x| x == c).unwrap()];
            }
        }
        t[(0, 3)] = off[0];
        t[(1, 3)] = off[1];
        t[(2, 3)] = off[2];
        for (k, c) in j.channels.iter().enumerate() {
            if c.is_rotation() {
                let a = row[ch + k].to_radians();
                let (s, co) = a.sin_cos();
                let r = match c.axis() {
                    0 => Matrix4::new(
                        1.0, 0.0, 0.0, 0.0, 0.0, co, -s, 0.0, 0.0, s, co, 0.0, 0.0, 0.0, 0.0, 1.0,
                    ),
                    1 => Matrix4::new(
                        co, 0.0, s, 0.0, 0.0, 1.0, 0.0, 0.0, -s, 0.0, co, 0.0, 0.0, 0.0, 0.0, 1.0,
                    ),
                    _ => Matrix4::new(
                        co, -s, 0.0, 0.0, s, co, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0,
                    ),
                };
                t *= r;
            }
        }
        ch += j.channels.len();
        let m = match j.parent {
            Some(p) => world[p] * t,
            None => t,
        };
        world.push(m);
    }
    world
        .iter()
        .map(|m| (m * Vector4::new(0.0, 0.0, 0.0, 1.0)).xyz())
        .collect()
}

fn frames_to_check(n: usize) -> Vec<usize> {
    if n <= 40 {
        (0..n).collect()
    } else {
        (0..n).step_by(n / 40).collect()
    }
}

#[test]
fn fk_matches_an_independent_matrix_formulation() {
    fk_matches_an_independent_matrix_formulation_on(&repo_files());
}

#[test]
#[ignore = "needs ../shared/data/bvh beside the repository (run by .ci/run when present)"]
fn fk_matches_an_independent_matrix_formulation_on_the_shared_clips() {
    fk_matches_an_independent_matrix_formulation_on(&shared_files());
}

fn fk_matches_an_independent_matrix_formulation_on(files: &[PathBuf]) {
    for path in files {
        let doc = parse(&String::from_utf8_lossy(&std::fs::read(path).unwrap())).unwrap();
        let bvh = load_bvh(path, &BvhOptions::default()).unwrap();
        let m = &bvh.model;
        let mut ws = Workspace::new(m);
        let scale = doc
            .joints
            .iter()
            .map(|j| j.offset.iter().map(|x| x.abs()).sum::<f64>())
            .sum::<f64>()
            .max(1.0);
        for f in frames_to_check(doc.num_frames) {
            forward_kinematics(m, &bvh.clip.frames[f], &mut ws).unwrap();
            let reference = reference_fk(&doc, f);
            for (j, r) in doc.joints.iter().zip(&reference) {
                let p = ws.frame_position(m, m.frame(&j.name).unwrap()).unwrap();
                assert!(
                    (p - r).norm() < 1e-9 * scale,
                    "{}: frame {f} joint {}: {p} vs {r}",
                    path.display(),
                    j.name
                );
            }
        }
    }
}

#[test]
fn read_write_read_reproduces_every_joint_on_every_frame() {
    read_write_read_reproduces_every_joint_on_every_frame_on(&repo_files());
}

#[test]
#[ignore = "needs ../shared/data/bvh beside the repository (run by .ci/run when present)"]
fn read_write_read_reproduces_every_joint_on_every_frame_on_the_shared_clips() {
    read_write_read_reproduces_every_joint_on_every_frame_on(&shared_files());
}

fn read_write_read_reproduces_every_joint_on_every_frame_on(files: &[PathBuf]) {
    for path in files {
        let bvh = load_bvh(path, &BvhOptions::default()).unwrap();
        let mut text = Vec::new();
        bvh.write(&bvh.clip.frames, &mut text).unwrap();
        let back = sinew::io::bvh::from_text(
            &String::from_utf8(text).unwrap(),
            "back",
            &BvhOptions::default(),
        )
        .unwrap();
        assert_eq!(back.clip.len(), bvh.clip.len());
        assert_eq!(
            back.header.joints, bvh.header.joints,
            "same hierarchy and channel layout"
        );
        assert_eq!(back.clip.frame_time, bvh.clip.frame_time);
        let m = &bvh.model;
        let mut a = Workspace::new(m);
        let mut b = Workspace::new(&back.model);
        let mut worst: f64 = 0.0;
        for f in 0..bvh.clip.len() {
            forward_kinematics(m, &bvh.clip.frames[f], &mut a).unwrap();
            forward_kinematics(&back.model, &back.clip.frames[f], &mut b).unwrap();
            for fr in 0..m.frames().len() {
                let pa = a.frame_position(m, sinew::model::FrameId(fr)).unwrap();
                let pb = b
                    .frame_position(&back.model, sinew::model::FrameId(fr))
                    .unwrap();
                worst = worst.max((pa - pb).norm());
            }
        }
        assert!(worst < 1e-6, "{}: worst {worst}", path.display());
    }
}

#[test]
fn rewritten_euler_angles_are_continuous() {
    rewritten_euler_angles_are_continuous_on(&repo_files());
}

#[test]
#[ignore = "needs ../shared/data/bvh beside the repository (run by .ci/run when present)"]
fn rewritten_euler_angles_are_continuous_on_the_shared_clips() {
    rewritten_euler_angles_are_continuous_on(&shared_files());
}

fn rewritten_euler_angles_are_continuous_on(files: &[PathBuf]) {
    for path in files {
        let bvh = load_bvh(path, &BvhOptions::default()).unwrap();
        let doc = bvh.to_document(&bvh.clip.frames).unwrap();
        let nc = doc.num_channels();
        let original = parse(&String::from_utf8_lossy(&std::fs::read(path).unwrap())).unwrap();
        for f in 1..doc.num_frames {
            for c in 0..nc {
                let d_new = (doc.motion[f * nc + c] - doc.motion[(f - 1) * nc + c]).abs();
                let d_old = (original.motion[f * nc + c] - original.motion[(f - 1) * nc + c]).abs();
                // No 360 degree flips: never a half-turn jump where the original has none.
                assert!(
                    d_old >= 180.0 || d_new < 180.0,
                    "{} frame {f} channel {c}: {d_new} vs {d_old}",
                    path.display()
                );
            }
        }
    }
}

#[test]
fn revolute_view_gives_identical_fk() {
    revolute_view_gives_identical_fk_on(&repo_files());
}

#[test]
#[ignore = "needs ../shared/data/bvh beside the repository (run by .ci/run when present)"]
fn revolute_view_gives_identical_fk_on_the_shared_clips() {
    revolute_view_gives_identical_fk_on(&shared_files());
}

fn revolute_view_gives_identical_fk_on(files: &[PathBuf]) {
    for path in files {
        let ball = load_bvh(path, &BvhOptions::default()).unwrap();
        let rev = load_bvh(
            path,
            &BvhOptions {
                euler_as_revolute: true,
                ..Default::default()
            },
        )
        .unwrap();
        assert!(rev.model.joints().iter().all(|j| j.kind.nv() <= 1));
        let mut a = Workspace::new(&ball.model);
        let mut b = Workspace::new(&rev.model);
        for f in frames_to_check(ball.clip.len()) {
            forward_kinematics(&ball.model, &ball.clip.frames[f], &mut a).unwrap();
            forward_kinematics(&rev.model, &rev.clip.frames[f], &mut b).unwrap();
            for j in &ball.header.joints {
                let pa = a
                    .frame_pose(&ball.model, ball.model.frame(&j.name).unwrap())
                    .unwrap();
                let pb = b
                    .frame_pose(&rev.model, rev.model.frame(&j.name).unwrap())
                    .unwrap();
                assert!((pa.translation.vector - pb.translation.vector).norm() < 1e-9);
                assert!(pa.rotation.angle_to(&pb.rotation) < 1e-9);
            }
        }
    }
}

#[test]
fn humanoid_layout() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/bvh/games105_walk60.bvh");
    let bvh = load_bvh(&root, &BvhOptions::default()).unwrap();
    let m = &bvh.model;
    assert_eq!(m.joints().len(), 20);
    assert_eq!(bvh.clip.len(), 182);
    assert!((bvh.clip.frame_time - 1.0 / 60.0).abs() < 1e-5);
    assert_eq!(
        m.joint(m.joint_id("RootJoint").unwrap()).unwrap().kind,
        sinew::model::JointKind::Free
    );
    assert_eq!(
        m.joint(m.joint_id("lKnee").unwrap()).unwrap().kind,
        sinew::model::JointKind::Spherical
    );
    for end in [
        "lWrist_end",
        "rWrist_end",
        "lToeJoint_end",
        "rToeJoint_end",
        "torso_head_end",
    ] {
        assert!(m.frame(end).is_ok(), "{end}");
    }
    let err = m.frame("lWrist_ed").unwrap_err().to_string();
    assert!(err.contains("lWrist_end"), "{err}");
    // Scale to other units.
    let cm = load_bvh(
        &root,
        &BvhOptions {
            scale: 100.0,
            ..Default::default()
        },
    )
    .unwrap();
    let mut a = Workspace::new(m);
    let mut b = Workspace::new(&cm.model);
    forward_kinematics(m, &bvh.clip.frames[10], &mut a).unwrap();
    forward_kinematics(&cm.model, &cm.clip.frames[10], &mut b).unwrap();
    let f = m.frame("lWrist_end").unwrap();
    assert!(
        (a.frame_position(m, f).unwrap() * 100.0 - b.frame_position(&cm.model, f).unwrap()).norm()
            < 1e-9
    );
}

#[test]
fn bad_files_name_file_and_line() {
    let dir = std::env::temp_dir().join(format!("sinew-bvh-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("broken.bvh");
    std::fs::write(
        &p,
        "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 3 Xposition Yposition Qrotation\n}\n",
    )
    .unwrap();
    let e = load_bvh(&p, &BvhOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("broken.bvh") && e.contains("line 5"), "{e}");
    let e = load_bvh(&dir.join("missing.bvh"), &BvhOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("missing.bvh"), "{e}");
    let good = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/bvh/games105_idle.bvh");
    let e = load_bvh(
        &good,
        &BvhOptions {
            scale: f64::NAN,
            ..Default::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("scale"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn toe_to_wrist_chain_runs_up_through_the_root_and_keeps_the_toe() {
    use sinew::kinematics::anchor_base;
    use sinew::model::{Chain, Direction};
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/bvh/games105_walk60.bvh");
    let bvh = load_bvh(&root, &BvhOptions::default()).unwrap();
    let m = &bvh.model;
    let c = Chain::by_name(m, "lToeJoint_end", "lWrist_end").unwrap();
    let names: Vec<(&str, Direction)> = c
        .joints
        .iter()
        .map(|j| (m.joint(j.joint).unwrap().name.as_str(), j.dir))
        .collect();
    // Up from the toe to the hips (turning the other way), then down the spine to the wrist.
    assert_eq!(names[0], ("lToeJoint", Direction::Up));
    assert!(names.contains(&("lHip", Direction::Up)));
    assert!(names.contains(&("lowerback_torso", Direction::Down)));
    assert_eq!(names.last().unwrap(), &("lWrist", Direction::Down));
    assert!(
        !names.iter().any(|(n, _)| *n == "RootJoint"),
        "the root is the anchor, not a chain joint"
    );
    assert_eq!(m.joint(c.anchor.unwrap()).unwrap().name, "RootJoint");
    let mut ws = Workspace::new(m);
    let mut rng = sinew::math::Rng::new(3);
    for f in (0..bvh.clip.len()).step_by(20) {
        let mut q = bvh.clip.frames[f].clone();
        forward_kinematics(m, &q, &mut ws).unwrap();
        let toe = ws.frame_pose(m, c.base).unwrap();
        let wrist = ws.frame_position(m, c.effector).unwrap();
        let mut v = vec![0.0; m.nv()];
        for cj in &c.joints {
            let j = m.joint(cj.joint).unwrap();
            for k in 0..j.kind.nv() {
                v[j.v_index + k] = rng.range(-0.3, 0.3);
            }
        }
        let q0 = q.clone();
        m.integrate(&q0, &v, &mut q).unwrap();
        forward_kinematics(m, &q, &mut ws).unwrap();
        anchor_base(m, &mut q, &mut ws, &c, &toe).unwrap();
        let mut fresh = Workspace::new(m);
        forward_kinematics(m, &q, &mut fresh).unwrap();
        let after = fresh.frame_pose(m, c.base).unwrap();
        assert!((after.translation.vector - toe.translation.vector).norm() < 1e-9);
        assert!(after.rotation.angle_to(&toe.rotation) < 1e-9);
        assert!((fresh.frame_position(m, c.effector).unwrap() - wrist).norm() > 1e-3);
    }
}
