//! Inputs that are not the model's are typed errors, never panics (the sequel of
//! `checked_ids.rs`): the motion measures (`foot_skate`, `smoothness`, `bend_side`,
//! `limb_bend_sides`, `tracking_path`, `edit_report`, `leg_length`, `detect_contacts`,
//! `edit_clip`) with a humanoid map of another model, a clip frame of the wrong length or a
//! joint or frame that is not the model's; `AnatomicalLimits::new` with a foreign map;
//! `Relative::error` and `Closure::error` with a foreign workspace or task; the closed-form
//! solver's product of exponentials, hints and seeds of the wrong length; and the prior's
//! feature maps with buffers of the wrong length. Each valid call is checked against a closed
//! form or a second formulation.

use sinew::humanoid::{HumanoidError, HumanoidMap, Role, Side};
use sinew::io::bvh::{Bvh, BvhOptions, load_bvh};
use sinew::kinematics::{KinematicsError, Workspace, forward_kinematics};
use sinew::math::{Iso3, Quat, Real, Vec3};
use sinew::model::config::ConfigError;
use sinew::model::{FrameId, JointId, Model, ModelError};
use sinew_testkit::chains::planar;

use sinew_testkit::checks::{foreign_head, out_of_range, wrong_length};

fn walk() -> Bvh {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/bvh/games105_walk60.bvh");
    load_bvh(&path, &BvhOptions::default()).unwrap()
}

/// The tip of the two-joint planar arm at `(a, b)`.
fn planar_tip(a: Real, b: Real) -> Vec3 {
    Vec3::new(a.cos() + (a + b).cos(), a.sin() + (a + b).sin(), 0.0)
}

#[test]
fn motion_measures_refuse_short_frames_and_foreign_joints_and_frames() {
    use sinew::motion::contacts::{FootPoint, PointContacts};
    use sinew::motion::metrics::{bend_side, foot_skate, smoothness};
    let m = planar(2);
    let tip = m.frame("tip").unwrap();
    let (nq, nf) = (m.nq(), m.frames().len());
    // Joint 0 turns by 0.1 a frame, joint 1 by 0.01 (2t + 1): constant and growing speeds.
    let frames: Vec<Vec<Real>> = (0..6)
        .map(|t| {
            let t = t as Real;
            vec![0.1 * t, 0.01 * t * t]
        })
        .collect();
    let contact = |frame: FrameId| PointContacts {
        side: Side::Left,
        point: FootPoint::Heel,
        frame,
        floor: vec![0.0; frames.len()],
        intervals: std::iter::once(0..3).collect(),
    };
    let up = Vec3::z();
    let mut short = frames.clone();
    short[2].pop();
    assert_eq!(
        foot_skate(&m, &short, &[contact(tip)], &up).unwrap_err(),
        wrong_length(nq, nq - 1)
    );
    assert_eq!(
        foot_skate(&m, &frames, &[contact(FrameId(nf + 3))], &up).unwrap_err(),
        KinematicsError::Model(out_of_range("frame", nf + 3, nf))
    );
    assert_eq!(
        smoothness(&m, &short, None).unwrap_err(),
        wrong_length(nq, nq - 1)
    );
    assert_eq!(
        smoothness(&m, &frames, Some(&[JointId(0), JointId(7)])).unwrap_err(),
        KinematicsError::Model(out_of_range("joint", 7, 2))
    );
    let (j0, j1) = (JointId(0), JointId(1));
    assert_eq!(
        bend_side(&m, &short, j0, j1, j1, &Vec3::z()).unwrap_err(),
        wrong_length(nq, nq - 1)
    );
    assert_eq!(
        bend_side(&m, &frames, j0, j1, JointId(2), &Vec3::z()).unwrap_err(),
        KinematicsError::Model(out_of_range("joint", 2, 2))
    );

    // Foot skate: the tip's horizontal (across z) distance from where it was on frame 0, on
    // frames 1 and 2 of the interval 0..3.
    let p = |t: usize| planar_tip(frames[t][0], frames[t][1]);
    let d = [(p(1) - p(0)).norm(), (p(2) - p(0)).norm()];
    let s = foot_skate(&m, &frames, &[contact(tip)], &up).unwrap();
    assert_eq!(s.samples, 2);
    assert!(
        (s.mean - 0.5 * (d[0] + d[1])).abs() < 1e-12,
        "{s:?} vs {d:?}"
    );
    assert!((s.max - d[1]).abs() < 1e-12, "{s:?} vs {d:?}");

    // Smoothness: joint 0 turns 0.1 every frame (no acceleration); joint 1 turns 0.01 (2t + 1)
    // from frame t to t + 1, so its speed peaks at 0.01 (2 * 4 + 1) and its acceleration is
    // 0.02, its jerk zero.
    let sm = smoothness(&m, &frames, None).unwrap();
    let close = |a: Real, b: Real| (a - b).abs() < 1e-12;
    let (a, b) = (sm.per_joint[0], sm.per_joint[1]);
    assert!(
        close(a.speed, 0.1) && close(a.accel, 0.0) && close(a.jerk, 0.0),
        "{a:?}"
    );
    assert!(
        close(b.speed, 0.09) && close(b.accel, 0.02) && close(b.jerk, 0.0),
        "{b:?}"
    );
    assert!(close(sm.max.speed, 0.1) && close(sm.max.accel, 0.02));
    assert_eq!(sm.root_accel, 0.0);
    let only_1 = smoothness(&m, &frames, Some(&[j1])).unwrap();
    assert!(close(only_1.max.speed, 0.09), "{:?}", only_1.max);
}

#[test]
fn bend_side_follows_the_half_angle_of_a_planar_knee() {
    use sinew::motion::metrics::bend_side;
    // Three unit links about z: with the middle joint at t, the hip at the origin, the knee at
    // (1, 0) and the ankle at (1 + cos t, sin t), the knee lies sin(t / 2) upper-bone lengths
    // off the plane through the hip-ankle line and the axis z.
    let m = planar(3);
    let frames: Vec<Vec<Real>> = [0.6, -0.6, 0.6, 0.01]
        .iter()
        .map(|&t| vec![0.0, t, 0.0])
        .collect();
    let (a, b, c) = (JointId(0), JointId(1), JointId(2));
    let s = bend_side(&m, &frames, a, b, c, &Vec3::z()).unwrap();
    assert_eq!(s.frames, 4);
    assert_eq!(s.wrong_side, 1);
    // 0.6 -> -0.6 -> 0.6: two flips; the last frame, sin(0.005), is within 2 % of the plane.
    assert_eq!(s.flips, 2);
    assert!((s.min_margin + (0.3 as Real).sin()).abs() < 1e-12, "{s:?}");
}

#[test]
fn humanoid_motion_measures_refuse_a_foreign_map_and_short_frames() {
    use sinew::limit::anatomical::{AnatomicalLimits, JointAnatomy, LimitPreset};
    use sinew::motion::MotionError;
    use sinew::motion::contacts::{ContactParams, ContactParamsError, detect_contacts, leg_length};
    use sinew::motion::metrics::{bend_side, limb_bend_sides, tracking_path};
    let bvh = walk();
    let (m, clip) = (&bvh.model, &bvh.clip);
    let map = HumanoidMap::detect(m).unwrap();
    let (bad, want) = foreign_head(m, &map);
    let nq = m.nq();
    let mut short = clip.clone();
    short.frames.truncate(20);
    short.frames[3].pop();
    let params = ContactParams::default();
    let y = Vec3::y();

    assert_eq!(tracking_path(m, &bad, 10).unwrap_err(), want);
    assert_eq!(leg_length(m, &bad).unwrap_err(), want);
    assert_eq!(
        limb_bend_sides(m, &bad, &clip.frames).unwrap_err(),
        MotionError::Map(want.clone())
    );
    assert_eq!(
        limb_bend_sides(m, &map, &short.frames).unwrap_err(),
        MotionError::Kinematics(wrong_length(nq, nq - 1))
    );
    assert_eq!(
        detect_contacts(m, &bad, clip, &y, &params).unwrap_err(),
        MotionError::Map(want.clone())
    );
    assert_eq!(
        detect_contacts(m, &map, &short, &y, &params).unwrap_err(),
        MotionError::Kinematics(wrong_length(nq, nq - 1))
    );
    let backwards = ContactParams {
        height_off: params.height_on * 0.5,
        ..params
    };
    assert_eq!(
        detect_contacts(m, &map, clip, &y, &backwards).unwrap_err(),
        MotionError::Contacts(ContactParamsError(backwards))
    );

    // The leg length is the rest hip-to-ankle distance.
    let mut ws = Workspace::new(m);
    forward_kinematics(m, &m.neutral(), &mut ws).unwrap();
    let at = |r: Role| {
        ws.joint_pose(map.get(r).unwrap())
            .unwrap()
            .translation
            .vector
    };
    let leg = (at(Role::Thigh(Side::Left)) - at(Role::Foot(Side::Left))).norm();
    assert!((leg_length(m, &map).unwrap() - leg).abs() < 1e-12);

    // The tracking path circles the rest shoulder at a radius of the arm's reach times
    // 0.55 + 0.2 |sin(2 pi t)| + 0.5 exp(-((t - 0.65) / 0.05)^2), t = i / frames.
    let frames = 40;
    let path = tracking_path(m, &map, frames).unwrap();
    assert_eq!(path.len(), frames);
    let s = at(Role::UpperArm(Side::Left));
    let reach = (at(Role::Forearm(Side::Left)) - s).norm()
        + (at(Role::Hand(Side::Left)) - at(Role::Forearm(Side::Left))).norm();
    for (i, p) in path.iter().enumerate() {
        let t = i as Real / frames as Real;
        let bump = (-((t - 0.65) / 0.05).powi(2)).exp();
        let r = reach * (0.55 + 0.2 * (std::f64::consts::TAU * t).sin().abs() + 0.5 * bump);
        assert!(((p - s).norm() - r).abs() < 1e-9 * reach, "frame {i}");
    }

    // The bend sides of the four limbs are those of each limb on its own, about the preset's
    // hinge axes.
    let frames = &clip.frames[..30];
    let limits = AnatomicalLimits::new(m, &map, &LimitPreset::humanoid()).unwrap();
    let sides = limb_bend_sides(m, &map, frames).unwrap();
    let mut names = Vec::new();
    for s in Side::BOTH {
        for (name, u, mid, tip) in [
            ("leg", Role::Thigh(s), Role::Shin(s), Role::Foot(s)),
            ("arm", Role::UpperArm(s), Role::Forearm(s), Role::Hand(s)),
        ] {
            let (u, mid, tip) = (
                map.get(u).unwrap(),
                map.get(mid).unwrap(),
                map.get(tip).unwrap(),
            );
            let Some(JointAnatomy::Hinge { axis, .. }) = limits.get(mid) else {
                panic!("the preset makes {name} a hinge");
            };
            let one = bend_side(m, frames, u, mid, tip, axis).unwrap();
            names.push(format!("{}_{name}", s.name()));
            let got = sides.iter().find(|(n, _)| *n == *names.last().unwrap());
            assert_eq!(got.map(|g| g.1), Some(one));
        }
    }
    assert_eq!(sides.len(), names.len());
}

#[test]
fn edit_report_refuses_foreign_maps_frames_and_contacts() {
    use sinew::motion::MotionError;
    use sinew::motion::contacts::{FootPoint, PointContacts};
    use sinew::motion::edit::Edit;
    use sinew::motion::metrics::edit_report;
    let bvh = walk();
    let m = &bvh.model;
    let map = HumanoidMap::detect(m).unwrap();
    let (bad, want) = foreign_head(m, &map);
    let (nq, nf) = (m.nq(), m.frames().len());
    let mut clip = bvh.clip.clone();
    clip.frames.truncate(12);
    let foot = map.get(Role::Foot(Side::Left)).unwrap();
    let heel = m.joint_frame(foot).unwrap();
    let contact = |frame: FrameId| PointContacts {
        side: Side::Left,
        point: FootPoint::Heel,
        frame,
        floor: vec![0.0; 12],
        intervals: std::iter::once(2..9).collect(),
    };
    let edit = Edit {
        frames: clip.frames.clone(),
        contacts: vec![contact(heel)],
        pins: Vec::new(),
        up: Vec3::y(),
        ground: None,
        max_hips_offset: 0.25,
        lock_error: (0.0, 0.0),
        unreachable_frames: 0,
        solve_time: std::time::Duration::ZERO,
    };
    assert_eq!(
        edit_report(m, &bad, &clip, &edit, 0.1).unwrap_err(),
        MotionError::Map(want)
    );
    let mut short = edit.clone();
    short.frames[5].pop();
    assert_eq!(
        edit_report(m, &map, &clip, &short, 0.1).unwrap_err(),
        MotionError::Kinematics(wrong_length(nq, nq - 1))
    );
    let mut short_clip = clip.clone();
    short_clip.frames[0].push(0.0);
    assert_eq!(
        edit_report(m, &map, &short_clip, &edit, 0.1).unwrap_err(),
        MotionError::Kinematics(wrong_length(nq, nq + 1))
    );
    let mut foreign = edit.clone();
    foreign.contacts[0].frame = FrameId(nf);
    assert_eq!(
        edit_report(m, &map, &clip, &foreign, 0.1).unwrap_err(),
        MotionError::Kinematics(KinematicsError::Model(out_of_range("frame", nf, nf)))
    );

    // An edit that is the clip itself: the same skate before and after, the heel's horizontal
    // slide from frame 2 over frames 3-8; no pops, the same bends.
    let r = edit_report(m, &map, &clip, &edit, 0.1).unwrap();
    let mut ws = Workspace::new(m);
    let mut p = Vec::new();
    for q in &clip.frames[2..9] {
        forward_kinematics(m, q, &mut ws).unwrap();
        p.push(ws.frame_position(m, heel).unwrap());
    }
    let slide: Vec<Real> = p[1..]
        .iter()
        .map(|x| {
            let d = x - p[0];
            (d - Vec3::y() * d.y).norm()
        })
        .collect();
    let mean = slide.iter().sum::<Real>() / slide.len() as Real;
    let max = slide.iter().cloned().fold(0.0, Real::max);
    assert_eq!(r.frames, 12);
    for s in [r.skate_before, r.skate_after] {
        assert_eq!(s.samples, 6);
        assert!(
            (s.mean - mean).abs() < 1e-12 && (s.max - max).abs() < 1e-12,
            "{s:?}"
        );
    }
    assert!(r.pops.is_empty(), "{:?}", r.pops);
    assert_eq!(r.bends.len(), 4);
    assert!(r.bends.iter().all(|(_, o, e)| o == e));
    assert_eq!(r.original, r.edited);
    assert_eq!(r.max_hips_offset, 0.25);
}

#[test]
fn edit_clip_refuses_a_clip_frame_of_the_wrong_length_and_a_foreign_map() {
    use sinew::motion::edit::{EditError, EditSpec, edit_clip};
    let bvh = walk();
    let m = &bvh.model;
    let map = HumanoidMap::detect(m).unwrap();
    let nq = m.nq();
    let mut clip = bvh.clip.clone();
    clip.frames.truncate(10);
    clip.frames[4].pop();
    let spec = EditSpec {
        lock_feet: true,
        ..EditSpec::default()
    };
    let mut calls = 0;
    assert_eq!(
        edit_clip(m, &map, &clip, &spec, &mut |_| calls += 1).unwrap_err(),
        EditError::Clip(wrong_length(nq, nq - 1))
    );
    assert_eq!(calls, 0);
    // A map whose left foot is past the model's joints: refused before the leg length (hip to
    // ankle) is measured.
    let n = m.joints().len();
    let mut bad = map.clone();
    bad.set(Role::Foot(Side::Left), Some(JointId(n + 2)));
    let mut whole = bvh.clip.clone();
    whole.frames.truncate(10);
    match edit_clip(m, &bad, &whole, &spec, &mut |_| calls += 1).unwrap_err() {
        EditError::Humanoid(HumanoidError::Structure(s)) => {
            assert!(s.contains(&format!("joint index {}", n + 2)), "{s}")
        }
        e => panic!("{e:?}"),
    }
    assert_eq!(calls, 0);
}

#[test]
fn anatomical_limits_refuse_a_foreign_map_and_follow_the_rest_bones() {
    use sinew::limit::anatomical::{AnatomicalLimits, JointAnatomy, LimitPreset, PartLimit};
    let bvh = walk();
    let m = &bvh.model;
    let map = HumanoidMap::detect(m).unwrap();
    let (bad, want) = foreign_head(m, &map);
    let preset = LimitPreset::humanoid();
    assert_eq!(AnatomicalLimits::new(m, &bad, &preset).unwrap_err(), want);
    let mut oob = map.clone();
    oob.set(Role::Hips, Some(JointId(usize::MAX)));
    assert_eq!(
        AnatomicalLimits::new(m, &oob, &preset).unwrap_err(),
        HumanoidError::UnknownJoint {
            role: Role::Hips.name(),
            error: out_of_range("joint", usize::MAX, m.joints().len()),
        }
    );

    let limits = AnatomicalLimits::new(m, &map, &preset).unwrap();
    let mut ws = Workspace::new(m);
    forward_kinematics(m, &m.neutral(), &mut ws).unwrap();
    let pos = |j: JointId| ws.joint_pose(j).unwrap().translation.vector;
    for s in Side::BOTH {
        let (hip, knee) = (
            map.get(Role::Thigh(s)).unwrap(),
            map.get(Role::Shin(s)).unwrap(),
        );
        // The thigh's cone: its bone is the rest hip-to-knee direction in the hip's placement
        // frame.
        let Some(cone) = limits.cone(hip) else {
            panic!("the preset limits the thigh by a cone");
        };
        let place = ws.placement_rotation(m, hip).unwrap();
        let bone = place.inverse() * (pos(knee) - pos(hip)).normalize();
        assert!((cone.bone - bone).norm() < 1e-9, "{} vs {bone}", cone.bone);
        // The knee's hinge: the preset's flexion range about a unit axis across the thigh.
        let Some(JointAnatomy::Hinge {
            axis,
            flex_min,
            flex_max,
        }) = limits.get(knee)
        else {
            panic!("the preset makes the knee a hinge");
        };
        let Some(PartLimit::Hinge {
            flex_min: lo,
            flex_max: hi,
        }) = preset.parts.get(Role::Shin(s).part())
        else {
            panic!("the preset has a knee hinge");
        };
        assert_eq!((*flex_min, *flex_max), (*lo, *hi));
        let world = ws.placement_rotation(m, knee).unwrap() * axis;
        let thigh = (pos(knee) - pos(hip)).normalize();
        assert!((world.norm() - 1.0).abs() < 1e-9 && world.dot(&thigh).abs() < 1e-9);
    }
}

#[test]
fn relative_and_closure_errors_refuse_foreign_workspaces_and_tasks() {
    use sinew::task::{Closure, ClosureKind, ClosurePart, Relative, RelativeTarget};
    let m = planar(2);
    let big = planar(5);
    let (a, b) = (0.4, -0.9);
    let mut ws = Workspace::new(&m);
    forward_kinematics(&m, &[a, b], &mut ws).unwrap();
    let (j0, j1, tip) = (
        m.frame("j0").unwrap(),
        m.frame("j1").unwrap(),
        m.frame("tip").unwrap(),
    );
    let p = Vec3::new(0.5, 1.0, 0.0);
    let point = Relative::new(&m, j0, tip, j0, RelativeTarget::Point(p)).unwrap();
    // The tip in j1's frame is (1, 0, 0) whatever the angles: a pose target turned 0.3 about z
    // from there is off by 0.3 rad and nothing in position.
    let turned = Iso3::from_parts(
        Vec3::new(1.0, 0.0, 0.0).into(),
        Quat::from_scaled_axis(Vec3::z() * 0.3),
    );
    let pose = Relative::new(&m, j0, tip, j1, RelativeTarget::Pose(turned)).unwrap();
    // A task of the bigger model on frames past this one's.
    let far = big.frame("j4").unwrap();
    let foreign = Relative::new(&big, j0, far, j0, RelativeTarget::Point(p)).unwrap();
    let other_ws = Workspace::new(&big);
    let ws_err = KinematicsError::Workspace {
        expected: 2,
        found: 5,
    };
    let frame_err = KinematicsError::Model(out_of_range("frame", far.0, 3));
    assert_eq!(point.error(&m, &other_ws).unwrap_err(), ws_err);
    assert_eq!(foreign.error(&m, &ws).unwrap_err(), frame_err);
    // The tip's distance from the point p carried by frame j0 (turned a about z).
    let rot_a = Quat::from_scaled_axis(Vec3::z() * a);
    let want = (planar_tip(a, b) - rot_a * p).norm();
    let (d, angle) = point.error(&m, &ws).unwrap();
    assert!((d - want).abs() < 1e-12 && angle == 0.0, "{d} vs {want}");
    let (d, angle) = pose.error(&m, &ws).unwrap();
    assert!(d < 1e-12 && (angle - 0.3).abs() < 1e-12, "{d}, {angle}");

    let closure = |parts: Vec<ClosurePart>| Closure {
        name: "loop".into(),
        kind: ClosureKind::Weld,
        bodies: ["a".into(), "b".into()],
        parts,
    };
    let good = closure(vec![
        ClosurePart {
            frame: tip,
            relative_to: j0,
            target: RelativeTarget::Point(p),
        },
        ClosurePart {
            frame: tip,
            relative_to: j1,
            target: RelativeTarget::Pose(turned),
        },
    ]);
    let bad = closure(vec![ClosurePart {
        frame: tip,
        relative_to: far,
        target: RelativeTarget::Point(p),
    }]);
    assert_eq!(good.error(&m, &other_ws).unwrap_err(), ws_err);
    assert_eq!(bad.error(&m, &ws).unwrap_err(), frame_err);
    let e = good.error(&m, &ws).unwrap();
    assert!((e.distance - want).abs() < 1e-12, "{e:?}");
    assert!((e.angle - 0.3).abs() < 1e-12, "{e:?}");
}

/// The UR5's arm (data/urdf/ur5.urdf) from its base to its tool flange.
fn ur5() -> (
    Model,
    sinew::model::Chain,
    sinew::kinematics::serial::SerialChain,
) {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/urdf/ur5.urdf");
    let model = sinew::io::urdf::load_urdf(&p, &sinew::io::urdf::UrdfOptions::default())
        .unwrap()
        .model;
    let chain = sinew::model::Chain::by_name(&model, "base_link", "tool0").unwrap();
    let serial = sinew::kinematics::serial::SerialChain::new(&model, &chain).unwrap();
    (model, chain, serial)
}

#[test]
fn closed_form_products_hints_and_seeds_refuse_wrong_lengths() {
    use sinew::solver::arm::AnalyticSeed;
    use sinew::solver::closed_form::{ClosedForm, ClosedFormError, MAX_CLOSED_DOF, Poe, Solutions};
    let (model, chain, serial) = ur5();
    // The tool's pose in the base frame at chain values x, by the model's own forward
    // kinematics (independent of the product of exponentials).
    let mut ws = Workspace::new(&model);
    let mut pose = |x: &[Real]| {
        let mut q = model.neutral();
        serial.scatter(x, &mut q).unwrap();
        forward_kinematics(&model, &q, &mut ws).unwrap();
        ws.frame_pose(&model, chain.base).unwrap().inverse()
            * ws.frame_pose(&model, chain.effector).unwrap()
    };
    let coords = |expected: usize, found: usize| ClosedFormError::Coordinates { expected, found };
    let poe = Poe::of_chain(&serial).unwrap();
    assert_eq!(poe.n, 6);
    assert_eq!(poe.forward(&[0.0; 5]).unwrap_err(), coords(6, 5));
    assert_eq!(poe.forward(&[0.0; 7]).unwrap_err(), coords(6, 7));
    for k in [6, 7, usize::MAX] {
        assert_eq!(
            poe.hold(k, 0.3).unwrap_err(),
            ClosedFormError::FreeIndex { index: k, dof: 6 }
        );
    }
    // `n` is a public field: an arm of more joints than the arrays hold is refused.
    let mut long = poe.clone();
    long.n = MAX_CLOSED_DOF + 2;
    let too_many = ClosedFormError::JointCount {
        expected: MAX_CLOSED_DOF,
        dof: MAX_CLOSED_DOF + 2,
    };
    assert_eq!(long.forward(&[0.0; 9]).unwrap_err(), too_many);
    assert_eq!(long.hold(0, 0.1).unwrap_err(), too_many);
    assert_eq!(long.reversed().unwrap_err(), too_many);

    // The product of exponentials is the model's own forward kinematics; holding joint 2 at
    // 0.4 leaves the arm of the other five; the reversed arm at the negated, reversed values
    // is the inverse pose.
    let x = [0.3, -1.1, 0.9, -0.4, 1.3, 0.2];
    let close = |a: &Iso3, r: &sinew::math::Mat3, t: &Vec3| {
        (a.rotation.to_rotation_matrix().matrix() - r).norm() < 1e-12
            && (a.translation.vector - t).norm() < 1e-12
    };
    let target = pose(&x);
    let (r, t) = poe.forward(&x).unwrap();
    assert!(close(&target, &r, &t), "{target:?} vs {r:?}, {t:?}");
    let held = poe.hold(2, x[2]).unwrap();
    let (r, t) = held.forward(&[x[0], x[1], x[3], x[4], x[5]]).unwrap();
    assert!(close(&target, &r, &t));
    let back: Vec<Real> = x.iter().rev().map(|v| -v).collect();
    let (r, t) = poe.reversed().unwrap().forward(&back).unwrap();
    assert!(close(&target.inverse(), &r, &t));

    // A hint of the wrong length is refused and the solutions left as they were; the right
    // length gives solutions that all reach the target, x among them.
    let ik = ClosedForm::new(&serial).unwrap();
    let mut sols = Solutions::default();
    ik.solve(&target, None, &mut sols).unwrap();
    let before = sols.as_slice().to_vec();
    assert!(!before.is_empty());
    assert_eq!(
        ik.solve(&pose(&[0.0; 6]), Some(&x[..5]), &mut sols)
            .unwrap_err(),
        coords(6, 5)
    );
    assert_eq!(
        ik.solve_at(&pose(&[0.0; 6]), 0.0, Some(&[0.0; 7]), &mut sols)
            .unwrap_err(),
        coords(6, 7)
    );
    assert_eq!(sols.as_slice(), &before[..]);
    ik.solve(&target, Some(&x), &mut sols).unwrap();
    let mut found = false;
    for s in sols.as_slice() {
        let p = pose(&s.q[..6]);
        assert!((p.translation.vector - target.translation.vector).norm() < 1e-10);
        assert!((p.rotation.inverse() * target.rotation).angle() < 1e-10);
        found |= s.q[..6].iter().zip(&x).all(|(a, b)| (a - b).abs() < 1e-6);
    }
    assert!(found, "{:?}", sols.as_slice());

    // The nearest solution: a seed, limits or output of the wrong length is refused, the
    // output untouched; a seed at x gives x.
    let limits = ik.limits().to_vec();
    let mut out = [9.0; 6];
    assert_eq!(
        sols.nearest(&x[..5], &limits, &mut out).unwrap_err(),
        coords(6, 5)
    );
    assert_eq!(
        sols.nearest(&x, &limits[..4], &mut out).unwrap_err(),
        coords(6, 4)
    );
    assert_eq!(
        sols.nearest(&x, &limits, &mut [9.0; 7]).unwrap_err(),
        coords(6, 7)
    );
    assert_eq!(out, [9.0; 6]);
    let (_, inside) = sols.nearest(&x, &limits, &mut out).unwrap().unwrap();
    assert!(inside);
    assert!(
        out.iter().zip(&x).all(|(a, b)| (a - b).abs() < 1e-6),
        "{out:?}"
    );

    // The arm solver's seed: the same refusals, and the solution nearest a seed at x is x.
    let mut seed = AnalyticSeed::default();
    seed.refresh(&serial);
    assert!(seed.available());
    let mut out = [9.0; 6];
    assert_eq!(
        seed.nearest(&target, &x[..5], &mut out).unwrap_err(),
        coords(6, 5)
    );
    assert_eq!(
        seed.nearest(&target, &x, &mut [9.0; 7]).unwrap_err(),
        coords(6, 7)
    );
    assert_eq!(out, [9.0; 6]);
    assert!(seed.nearest(&target, &x, &mut out).unwrap());
    assert!(
        out.iter().zip(&x).all(|(a, b)| (a - b).abs() < 1e-6),
        "{out:?}"
    );
}

#[test]
fn prior_features_refuse_buffers_of_the_wrong_length_and_write_nothing() {
    use sinew::math::Mat3;
    use sinew::prior::{FeatureError, FeatureLayout};
    let m = sinew_testkit::chains::root_ball_hinge();
    let layout = FeatureLayout::from_model(&m).unwrap();
    let f = layout.bind(&m, "rbh").unwrap();
    let (nq, dim) = (m.nq(), f.dim());
    assert_eq!((nq, dim, f.num_blocks()), (12, 6, 3));
    let config = |found: usize| {
        FeatureError::Config(ConfigError::Length {
            expected: 12,
            found,
        })
    };
    let feats = |found: usize| FeatureError::Features { expected: 6, found };
    // A pose: the root tilted 0.2 about x (no heading), the ball turned by w, the hinge at 0.7.
    let w = Vec3::new(0.1, -0.4, 0.25);
    let mut q = m.neutral();
    let (root, ball, hinge) = (
        m.joint(JointId(0)).unwrap().q_index,
        m.joint(JointId(1)).unwrap().q_index,
        m.joint(JointId(2)).unwrap().q_index,
    );
    let quat =
        |r: Quat, q: &mut [Real], at: usize| q[at..at + 4].copy_from_slice(&[r.i, r.j, r.k, r.w]);
    quat(Quat::from_scaled_axis(Vec3::x() * 0.2), &mut q, root + 3);
    quat(Quat::from_scaled_axis(w), &mut q, ball);
    q[hinge] = 0.7;
    let want = [0.2, 0.0, w.x, w.y, w.z, 0.7];

    let mut out = [9.0; 6];
    assert_eq!(f.features(&q[..11], &mut out).unwrap_err(), config(11));
    assert_eq!(f.features(&q, &mut [9.0; 5]).unwrap_err(), feats(5));
    let mut jac = [Mat3::zeros(); 3];
    assert_eq!(
        f.features_and_jacobian(&q, &mut out, &mut jac[..2])
            .unwrap_err(),
        FeatureError::Blocks {
            expected: 3,
            found: 2
        }
    );
    assert_eq!(
        f.features_and_jacobian(&[0.0; 13], &mut out, &mut jac)
            .unwrap_err(),
        config(13)
    );
    assert_eq!(out, [9.0; 6]);
    assert_eq!(jac, [Mat3::zeros(); 3]);
    let mut q2 = m.neutral();
    let rest = q2.clone();
    assert_eq!(f.set_features(&want[..5], &mut q2).unwrap_err(), feats(5));
    assert_eq!(
        f.set_features(&want, &mut q2[..11]).unwrap_err(),
        config(11)
    );
    assert_eq!(q2, rest);
    let block = |index: usize| ModelError::OutOfRange {
        what: "feature block",
        index,
        count: 3,
    };
    assert_eq!(f.joint(3).unwrap_err(), block(3));
    assert_eq!(layout.offset(usize::MAX).unwrap_err(), block(usize::MAX));
    assert_eq!(f.joint(2).unwrap(), JointId(2));
    assert_eq!(layout.offset(2).unwrap(), 5);

    // The features are the tilt (0.2, 0), the ball's rotation vector and the hinge angle; set
    // back, they give the same features.
    f.features(&q, &mut out).unwrap();
    for (a, b) in out.iter().zip(&want) {
        assert!((a - b).abs() < 1e-12, "{out:?} vs {want:?}");
    }
    f.features_and_jacobian(&q, &mut out, &mut jac).unwrap();
    assert!(out.iter().zip(&want).all(|(a, b)| (a - b).abs() < 1e-12));
    // The hinge block's derivative is 1.
    assert_eq!(jac[2][(0, 0)], 1.0);
    f.set_features(&want, &mut q2).unwrap();
    let mut again = [0.0; 6];
    f.features(&q2, &mut again).unwrap();
    assert!(again.iter().zip(&want).all(|(a, b)| (a - b).abs() < 1e-12));
}

#[test]
fn prior_queries_refuse_configurations_problems_and_vectors_of_the_wrong_shape() {
    use sinew::prior::{FeatureError, FeatureLayout, MirrorMap, PosePrior, PriorError};
    use sinew::prior::{PriorTask, PriorThenGoals};
    use sinew::solver::Problem;
    use sinew::task::goal::Target;
    let bvh = walk();
    let m = &bvh.model;
    let nq = m.nq();
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/priors/humanoid_gmm.json");
    let prior = PosePrior::load(&path).unwrap();
    let q = &bvh.clip.frames[30];
    let short = &q[..nq - 1];
    let config = FeatureError::Config(ConfigError::Length {
        expected: nq,
        found: nq - 1,
    });
    assert_eq!(
        prior.nll(m, short).unwrap_err(),
        PriorError::Features(config.clone())
    );
    // The log-likelihood is the mixture's at the configuration's features.
    let bound = prior.bind(m).unwrap();
    let mut x = vec![0.0; bound.dim()];
    bound.features(q, &mut x).unwrap();
    let nll = prior.nll(m, q).unwrap();
    assert!((nll - prior.mixture().nll(&x)).abs() <= 1e-12 * nll.abs().max(1.0));

    let task = PriorTask::new(&prior, m, 0.5).unwrap();
    assert_eq!(task.objective(short).unwrap_err(), config);
    // The task's objective is its weight times the log-likelihood above the mixture's floor.
    let o = task.objective(q).unwrap();
    let want = 0.5 * (nll - prior.mixture().nll_floor());
    assert!(
        (o - want).abs() <= 1e-9 * want.abs().max(1.0),
        "{o} vs {want}"
    );

    // A problem of another model: its base is not this model's frame, its joints not these.
    let small = planar(2);
    let mut p = Problem::from_names(&small, "j0", &[("tip", Target::Position(Vec3::x()))]).unwrap();
    let walk_p = Problem::from_names(
        m,
        "lShoulder",
        &[("lWrist_end", Target::Position(Vec3::y()))],
    )
    .unwrap();
    let base = walk_p.base();
    assert!(base.0 >= 3);
    assert_eq!(
        PriorTask::new(&prior, m, 0.5)
            .unwrap()
            .anchored(&small, &walk_p)
            .unwrap_err(),
        PriorError::Model(out_of_range("frame", base.0, 3))
    );
    let first_past = task.features().joints().find(|j| j.0 >= 2).unwrap();
    let before = p.dofs().to_vec();
    assert_eq!(
        PriorThenGoals::cover(&small, &mut p, task.features()).unwrap_err(),
        out_of_range("joint", first_past.0, 2)
    );
    assert_eq!(p.dofs(), &before[..]);
    assert_eq!(
        PriorThenGoals::new(&small, &walk_p, task, PriorThenGoals::DEFAULT_RULE).unwrap_err(),
        PriorError::Model(out_of_range("frame", base.0, 3))
    );

    // Mirroring: vectors of the wrong length are refused, the output untouched; mirroring twice
    // is the identity.
    let layout = FeatureLayout::from_model(m).unwrap();
    let mirror = MirrorMap::new(&layout, m).unwrap();
    let d = layout.dim();
    let mut y = vec![9.0; d];
    let x = {
        let f = layout.bind(m, "walk").unwrap();
        let mut x = vec![0.0; d];
        f.features(q, &mut x).unwrap();
        x
    };
    let feats = |found: usize| FeatureError::Features { expected: d, found };
    assert_eq!(mirror.apply(&x[..d - 1], &mut y).unwrap_err(), feats(d - 1));
    assert_eq!(mirror.apply(&x, &mut y[..d - 2]).unwrap_err(), feats(d - 2));
    assert_eq!(y, vec![9.0; d]);
    mirror.apply(&x, &mut y).unwrap();
    let mut z = vec![0.0; d];
    mirror.apply(&y, &mut z).unwrap();
    assert_eq!(z, x);
}
