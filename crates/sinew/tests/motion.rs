//! Clip editing: foot locking (skate bound, no pops, no flips) on every layout's clip, pins met
//! on every frame, the GAMES-105 relative pin, ground planes, the written BVH keeping untouched
//! joints' channels exactly, and bad input.

use sinew::humanoid::{HumanoidMap, Role, Side};
use sinew::io::bvh::{BvhDocument, BvhOptions, Clip, document_preserving, from_document, parse};
use sinew::kinematics::{Workspace, forward_kinematics};
use sinew::math::{Real, Vec3};
use sinew::model::Model;
use sinew::motion::contacts::{ContactParams, FootPoint, detect_contacts};
use sinew::motion::edit::{EditError, EditSpec, FrameSet, Ground, PinSpec, PinTarget, edit_clip};
use sinew::motion::metrics::{edit_report, foot_skate, smoothness};
use sinew::motion::{Plane, PlaneError, estimate_up};
use std::path::{Path, PathBuf};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

struct Clipped {
    bvh: sinew::io::bvh::Bvh,
    doc: BvhDocument,
    map: HumanoidMap,
}

fn open(path: &Path) -> Clipped {
    let text = std::fs::read_to_string(path).expect("clip reads");
    let doc = parse(&text).expect("clip parses");
    let stem = path.file_stem().unwrap().to_string_lossy().into_owned();
    let bvh = from_document(doc.clone(), &stem, &BvhOptions::default()).expect("clip loads");
    let map = HumanoidMap::detect(&bvh.model).expect("layout detected");
    Clipped { bvh, doc, map }
}

fn clip(rel: &str) -> Clipped {
    open(&repo().join(rel))
}

/// Every clip in a folder, sorted; the folder must hold at least one.
fn clips_in(dir: &Path) -> Vec<PathBuf> {
    let rd = std::fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    let mut v: Vec<PathBuf> = rd
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "bvh"))
        .collect();
    v.sort();
    assert!(!v.is_empty(), "no clip in {}", dir.display());
    v
}

/// Pops margin used by the tests and `sinew edit`: 120 degrees per second (2°/frame at 60 fps,
/// 1°/frame at 120 fps) above the clip's own fastest frame of each joint.
const MARGIN: Real = 120.0;

/// The GAMES-105 lab's hand pin: the left wrist 0.25 to the left of and 0.35 ahead of the hips,
/// 1 m high.
fn relative_hand_pin() -> PinSpec {
    PinSpec {
        joint: "lWrist".into(),
        target: PinTarget::Relative {
            dx: 0.25,
            dz: 0.35,
            height: 1.0,
        },
        frames: None,
    }
}

#[test]
fn locking_the_feet_stops_the_skate_without_pops_or_flips_on_every_clip() {
    lock_feet_on(&clips_in(&repo().join("data/bvh")));
}

#[test]
#[ignore = "needs ../shared/data/bvh beside the repository (run by .ci/run when present)"]
fn locking_the_feet_stops_the_skate_without_pops_or_flips_on_the_shared_clips() {
    lock_feet_on(&clips_in(&repo().join("../shared/data/bvh")));
}

fn lock_feet_on(clips: &[PathBuf]) {
    for path in clips {
        let c = open(path);
        let m = &c.bvh.model;
        let spec = EditSpec {
            lock_feet: true,
            ..EditSpec::default()
        };
        let e = edit_clip(m, &c.map, &c.bvh.clip, &spec, &mut |_| {}).unwrap();
        let r = edit_report(m, &c.map, &c.bvh.clip, &e, MARGIN.to_radians()).unwrap();
        let label = path.display();
        // Skate: below half a centimetre on average, and at most a third of the clip's.
        if let Some(before) = r.cm(r.skate_before.mean) {
            let after = r.cm(r.skate_after.mean).unwrap();
            assert!(after < 0.5, "{label}: skate {after} cm");
            if before > 0.05 {
                assert!(after < before / 3.0, "{label}: {before} -> {after} cm");
            }
        }
        // The ankles are where the plan puts them on every fully held frame.
        assert!(
            e.lock_error.1 <= 1e-6 * c.bvh.model.joints().len() as Real,
            "{label}: {:?}",
            e.lock_error
        );
        // No joint turns faster than the clip's own fastest frame for it plus the margin.
        assert!(r.pops.is_empty(), "{label}: pops {:?}", r.pops);
        // Knees and elbows never bend backward more often than in the clip, and never flip.
        for (limb, before, after) in &r.bends {
            assert!(
                after.wrong_side <= before.wrong_side && after.flips <= before.flips,
                "{label}: {limb}: clip {before:?}, edit {after:?}"
            );
        }
        assert_eq!(e.frames.len(), c.bvh.clip.len());
    }
}

#[test]
fn contacts_are_found_on_the_walks_and_everywhere_on_the_idle() {
    let idle = clip("data/bvh/games105_idle.bvh");
    let up = estimate_up(&idle.bvh.model, &idle.map, &idle.bvh.clip).unwrap();
    assert_eq!(up, Vec3::y());
    let c = detect_contacts(
        &idle.bvh.model,
        &idle.map,
        &idle.bvh.clip,
        &up,
        &ContactParams::default(),
    )
    .unwrap();
    assert_eq!(c.len(), 4);
    assert!(c.iter().all(|p| p.frames() == idle.bvh.clip.len()), "{c:?}");
    let walk = clip("data/bvh/games105_walk60.bvh");
    let c = detect_contacts(
        &walk.bvh.model,
        &walk.map,
        &walk.bvh.clip,
        &up,
        &ContactParams::default(),
    )
    .unwrap();
    for side in Side::BOTH {
        let heel = c
            .iter()
            .find(|p| p.side == side && p.point == FootPoint::Heel)
            .unwrap();
        // Three seconds of walking: two or three steps per foot.
        assert!((2..=3).contains(&heel.intervals.len()), "{heel:?}");
    }
    let bad = ContactParams {
        height_off: 0.01,
        ..ContactParams::default()
    };
    assert!(bad.validate().is_err());
}

#[test]
fn world_pins_hold_on_every_pinned_frame_and_ease_in_and_out() {
    let c = clip("data/bvh/games105_idle.bvh");
    let m = &c.bvh.model;
    let hand = m.frame("lWrist").unwrap();
    let mut ws = Workspace::new(m);
    forward_kinematics(m, &c.bvh.clip.frames[100], &mut ws).unwrap();
    let target = ws.frame_position(m, hand).unwrap() + Vec3::new(0.05, 0.2, 0.25);
    let spec = EditSpec {
        pins: vec![PinSpec {
            joint: "lWrist".into(),
            target: PinTarget::World(target),
            frames: Some(FrameSet::new(vec![60..=140]).unwrap()),
        }],
        lock_feet: true,
        ..EditSpec::default()
    };
    let e = edit_clip(m, &c.map, &c.bvh.clip, &spec, &mut |_| {}).unwrap();
    let p = &e.pins[0];
    assert_eq!(p.errors.len(), 81);
    assert!(p.max_error() < 1e-9, "{}", p.max_error());
    // Outside the pinned frames the hand eases toward the target (over more frames the farther
    // it has to go) and back: the distance shrinks toward frame 60 and grows after frame 140.
    let dist = |f: usize, ws: &mut Workspace| {
        forward_kinematics(m, &e.frames[f], ws).unwrap();
        (ws.frame_position(m, hand).unwrap() - target).norm()
    };
    let before: Vec<Real> = (0..60).step_by(10).map(|f| dist(f, &mut ws)).collect();
    assert!(
        before.windows(2).all(|w| w[0] > w[1]) && before[0] > 0.05,
        "{before:?}"
    );
    let after: Vec<Real> = (141..200).step_by(10).map(|f| dist(f, &mut ws)).collect();
    assert!(after.windows(2).all(|w| w[0] < w[1]), "{after:?}");
    let r = edit_report(m, &c.map, &c.bvh.clip, &e, MARGIN.to_radians()).unwrap();
    assert!(r.pops.is_empty(), "{:?}", r.pops);
    // An End Site below the hand is pinned through the arm too.
    let end = m.frame("lWrist_end").unwrap();
    forward_kinematics(m, &c.bvh.clip.frames[100], &mut ws).unwrap();
    let t2 = ws.frame_position(m, end).unwrap() + Vec3::new(0.0, 0.1, 0.1);
    let spec = EditSpec {
        pins: vec![PinSpec {
            joint: "lWrist_end".into(),
            target: PinTarget::World(t2),
            frames: Some(FrameSet::new(vec![90..=110]).unwrap()),
        }],
        ..EditSpec::default()
    };
    let e = edit_clip(m, &c.map, &c.bvh.clip, &spec, &mut |_| {}).unwrap();
    assert!(e.pins[0].max_error() < 1e-9, "{}", e.pins[0].max_error());
}

#[test]
fn the_games105_lab_task_holds_the_hand_relative_to_the_walking_body() {
    for rel in [
        "data/bvh/games105_walk60.bvh",
        "data/bvh/games105_walk_and_turn_right.bvh",
    ] {
        let c = clip(rel);
        let m = &c.bvh.model;
        let spec = EditSpec {
            pins: vec![relative_hand_pin()],
            lock_feet: true,
            ..EditSpec::default()
        };
        let e = edit_clip(m, &c.map, &c.bvh.clip, &spec, &mut |_| {}).unwrap();
        assert_eq!(e.pins[0].errors.len(), c.bvh.clip.len());
        assert!(
            e.pins[0].max_error() < 1e-9,
            "{rel}: {}",
            e.pins[0].max_error()
        );
        // The target is 1 m high and moves with the hips.
        let mut ws = Workspace::new(m);
        let hand = m.frame("lWrist").unwrap();
        let hips = c.map.get(Role::Hips).unwrap();
        for f in [0, c.bvh.clip.len() - 1] {
            forward_kinematics(m, &e.frames[f], &mut ws).unwrap();
            let p = ws.frame_position(m, hand).unwrap();
            assert!((p.y - 1.0).abs() < 1e-9);
            forward_kinematics(m, &c.bvh.clip.frames[f], &mut ws).unwrap();
            let h = ws.joint_pose(hips).unwrap().translation.vector;
            let flat = Vec3::new(p.x - h.x, 0.0, p.z - h.z).norm();
            assert!((flat - (0.25f64.hypot(0.35))).abs() < 1e-9, "{flat}");
        }
        // Holding the hand out in front changes the arm's motion on purpose, so its joints are
        // compared with the clip's fastest joint: no joint turns faster than that plus the margin.
        let r = edit_report(m, &c.map, &c.bvh.clip, &e, MARGIN.to_radians()).unwrap();
        assert!(
            r.edited.speed <= r.original.speed + r.pop_margin,
            "{rel}: {} > {}",
            r.edited.speed,
            r.original.speed
        );
    }
}

#[test]
fn the_relative_pin_alone_moves_only_the_arm() {
    let c = clip("data/bvh/games105_walk60.bvh");
    let m = &c.bvh.model;
    let spec = EditSpec {
        pins: vec![relative_hand_pin()],
        ..EditSpec::default()
    };
    let e = edit_clip(m, &c.map, &c.bvh.clip, &spec, &mut |_| {}).unwrap();
    assert!(e.pins[0].max_error() < 1e-9);
    assert_eq!(
        e.max_hips_offset, 0.0,
        "the target is within reach: no pull"
    );
    let arm = ["lShoulder", "lElbow", "lWrist"];
    for (f, (q, q0)) in e.frames.iter().zip(&c.bvh.clip.frames).enumerate() {
        for j in m.joints() {
            let r = j.q_index..j.q_index + j.kind.nq();
            if !arm.contains(&j.name.as_str()) {
                assert_eq!(q[r.clone()], q0[r], "{} changed on frame {f}", j.name);
            }
        }
    }
}

#[test]
fn contacts_land_on_a_raised_or_tilted_ground() {
    let c = clip("data/bvh/games105_walk60.bvh");
    let m = &c.bvh.model;
    let up = Vec3::y();
    for ground in [Ground::Height(0.05), Ground::Plane([0.05, 1.0, 0.0, -0.02])] {
        let spec = EditSpec {
            ground: Some(ground),
            ..EditSpec::default()
        };
        let e = edit_clip(m, &c.map, &c.bvh.clip, &spec, &mut |_| {}).unwrap();
        let plane = e.ground.unwrap();
        let clearance = sinew::motion::contacts::point_clearance(m, &c.map).unwrap();
        let mut ws = Workspace::new(m);
        let mut checked = 0;
        // On the first frame of each contact the point is at its clearance plus its height above
        // the clip's floor, measured from the plane.
        for pc in &e.contacts {
            let k = usize::from(pc.point == FootPoint::Toe);
            for r in &pc.intervals {
                let f = r.start;
                forward_kinematics(m, &c.bvh.clip.frames[f], &mut ws).unwrap();
                let clip_h = ws.frame_position(m, pc.frame).unwrap().dot(&up) - pc.floor[f];
                forward_kinematics(m, &e.frames[f], &mut ws).unwrap();
                let h = plane.height(&ws.frame_position(m, pc.frame).unwrap());
                // The first point of a foot to land is put on the ground; the second follows the
                // rigid foot.
                if (h - (clip_h.max(0.0) + clearance[k])).abs() < 1e-6 {
                    checked += 1;
                }
            }
        }
        assert!(checked >= 6, "{ground:?}: {checked} contacts on the ground");
        let r = edit_report(m, &c.map, &c.bvh.clip, &e, MARGIN.to_radians()).unwrap();
        assert!(r.cm(r.skate_after.mean).unwrap() < 0.5);
    }
    assert!(Plane::new(1.0, 0.0, 0.0, 0.0, &up).is_err());
    assert!(matches!(
        Plane::new(0.0, 0.0, 0.0, 1.0, &up),
        Err(PlaneError::Degenerate(_))
    ));
    assert!(Plane::new(0.0, 1.0, 0.0, Real::NAN, &up).is_err());
}

/// Parses written text back and compares untouched channels exactly.
fn round_trip(c: &Clipped, frames: &[Vec<Real>], untouched: &[&str]) -> Clip {
    let doc = document_preserving(&c.bvh, &c.doc, &c.bvh.clip, frames).unwrap();
    let text = sinew::io::bvh::to_string(&doc).unwrap();
    let back = parse(&text).unwrap();
    assert_eq!(back.frame_time, c.doc.frame_time);
    assert_eq!(back.num_frames, c.doc.num_frames);
    for (a, b) in back.joints.iter().zip(&c.doc.joints) {
        assert_eq!(a.channels, b.channels, "{}", a.name);
        assert_eq!(a.offset, b.offset);
    }
    for name in untouched {
        let b = c.doc.joints.iter().position(|j| j.name == *name).unwrap();
        let o = c.doc.channel_offset(b).unwrap();
        let n = c.doc.joints[b].channels.len();
        for f in 0..c.doc.num_frames {
            assert_eq!(
                back.frame(f).unwrap()[o..o + n],
                c.doc.frame(f).unwrap()[o..o + n],
                "{name} frame {f}"
            );
        }
    }
    from_document(back, "back", &BvhOptions::default())
        .unwrap()
        .clip
}

fn max_difference(m: &Model, a: &[Vec<Real>], b: &[Vec<Real>]) -> Real {
    let mut wa = Workspace::new(m);
    let mut wb = Workspace::new(m);
    let mut d: Real = 0.0;
    for (qa, qb) in a.iter().zip(b) {
        forward_kinematics(m, qa, &mut wa).unwrap();
        forward_kinematics(m, qb, &mut wb).unwrap();
        for (x, y) in wa.world_from_joint.iter().zip(&wb.world_from_joint) {
            d = d.max((x.translation.vector - y.translation.vector).norm());
        }
    }
    d
}

#[test]
fn written_clips_keep_untouched_channels_exactly_and_edited_ones_faithfully() {
    let c = clip("data/bvh/games105_walk60.bvh");
    let m = &c.bvh.model;
    let spec = EditSpec {
        lock_feet: true,
        ..EditSpec::default()
    };
    let e = edit_clip(m, &c.map, &c.bvh.clip, &spec, &mut |_| {}).unwrap();
    // Locking the feet moves the legs and the hips' height: the spine, arms and head are
    // untouched.
    let back = round_trip(
        &c,
        &e.frames,
        &[
            "lShoulder",
            "rElbow",
            "torso_head",
            "pelvis_lowerback",
            "lWrist",
        ],
    );
    let d = max_difference(m, &back.frames, &e.frames);
    assert!(d < 1e-9, "written clip differs from the edit by {d} m");
    // The same on the 3dsMax-layout CMU clip (mixed channel orders).
    let c = clip("data/bvh/cmu_131_01.bvh");
    let m = &c.bvh.model;
    let e = edit_clip(m, &c.map, &c.bvh.clip, &spec, &mut |_| {}).unwrap();
    let back = round_trip(
        &c,
        &e.frames,
        &["LeftShoulder", "Head", "RightWrist", "Chest"],
    );
    let d = max_difference(m, &back.frames, &e.frames);
    assert!(d < 1e-7, "written clip differs from the edit by {d} units");
    // An edit that changes nothing writes the file's values back exactly.
    let c = clip("data/bvh/cmu_daz_02_02.bvh");
    let names: Vec<String> = c.doc.joints.iter().map(|j| j.name.clone()).collect();
    let refs: Vec<&str> = names.iter().map(String::as_str).collect();
    round_trip(&c, &c.bvh.clip.frames, &refs);
}

#[test]
fn smoothness_and_skate_measures_measure() {
    let c = clip("data/bvh/games105_walk60.bvh");
    let m = &c.bvh.model;
    // A clip that holds still has no speed; a jump of one joint shows as that joint's speed.
    let still = vec![c.bvh.clip.frames[0].clone(); 10];
    let s = smoothness(m, &still, None).unwrap();
    assert!(s.max.speed < 1e-12);
    let mut jump = still.clone();
    let j = m.joint(m.joint_id("lKnee").unwrap()).unwrap();
    for q in jump.iter_mut().skip(5) {
        let i = j.q_index;
        let r0 = sinew::math::Quat::new_normalize(nalgebra::Quaternion::new(
            q[i + 3],
            q[i],
            q[i + 1],
            q[i + 2],
        ));
        let r = r0 * sinew::math::Quat::from_scaled_axis(Vec3::new(0.3, 0.0, 0.0));
        q[i..i + 4].copy_from_slice(&[r.i, r.j, r.k, r.w]);
    }
    let s = smoothness(m, &jump, None).unwrap();
    assert!(s.max.speed > 0.2 && s.max.accel > 0.2);
    let up = Vec3::y();
    let contacts = detect_contacts(m, &c.map, &c.bvh.clip, &up, &ContactParams::default()).unwrap();
    assert_eq!(foot_skate(m, &still, &contacts, &up).unwrap().mean, 0.0);
    assert!(
        foot_skate(m, &c.bvh.clip.frames, &contacts, &up)
            .unwrap()
            .mean
            > 0.0
    );
}

#[test]
fn bad_edits_are_refused_with_clear_errors() {
    let c = clip("data/bvh/games105_walk60.bvh");
    let m = &c.bvh.model;
    let run = |spec: EditSpec| edit_clip(m, &c.map, &c.bvh.clip, &spec, &mut |_| {});
    let hold = |joint: &str, frames: Option<std::ops::RangeInclusive<usize>>| PinSpec {
        joint: joint.into(),
        target: PinTarget::World(Vec3::new(0.0, 1.0, 0.0)),
        frames: frames.map(|r| FrameSet::new(vec![r]).unwrap()),
    };
    let pin = |joint: &str, frames| EditSpec {
        pins: vec![hold(joint, frames)],
        ..EditSpec::default()
    };
    // A frame range outside the clip.
    let e = run(pin("lWrist", Some(170..=190))).unwrap_err();
    assert_eq!(
        e,
        EditError::FrameOutside {
            frame: 190,
            frames: 182
        }
    );
    assert!(
        e.to_string().contains("frame 190 is outside the clip") && e.to_string().contains("0-181"),
        "{e}"
    );
    // An unknown joint, with the nearest names.
    let e = run(pin("lWirst", None)).unwrap_err();
    assert!(e.to_string().contains("did you mean: lWrist"), "{e}");
    // Two pins holding one hand at once.
    let spec = EditSpec {
        pins: vec![
            hold("lWrist", Some(0..=20)),
            hold("lWrist_end", Some(10..=30)),
        ],
        ..EditSpec::default()
    };
    let e = run(spec).unwrap_err();
    assert!(e.to_string().contains("same limb"), "{e}");
    // Frame sets that run backwards or hold nothing.
    assert_eq!(
        FrameSet::new(vec![std::ops::RangeInclusive::new(5, 2)]),
        Err(EditError::BackwardRange { start: 5, end: 2 })
    );
    assert_eq!(FrameSet::new(vec![]), Err(EditError::NoFrames));
    let bad_blend = EditSpec {
        blend: -1.0,
        lock_feet: true,
        ..EditSpec::default()
    };
    assert!(matches!(
        run(bad_blend).unwrap_err(),
        EditError::BadSetting { name: "blend", .. }
    ));
    let steep = EditSpec {
        ground: Some(Ground::Plane([1.0, 0.1, 0.0, 0.0])),
        ..EditSpec::default()
    };
    assert!(matches!(
        run(steep).unwrap_err(),
        EditError::Plane(PlaneError::TooSteep(_))
    ));
}
