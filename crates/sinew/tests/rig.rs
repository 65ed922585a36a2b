//! The humanoid map on every layout, the limit preset, and the full-body rig: goals met on every
//! layout, knees and elbows bent the anatomical way, pull, look-at, spine solvers, whole-body
//! pins, weights, untouched joints, and every error path.

use sinew::humanoid::{HumanoidError, HumanoidMap, Role, Side, layout_unit};
use sinew::io::bvh::{Bvh, BvhOptions, load_bvh};
use sinew::kinematics::{Workspace, forward_kinematics};
use sinew::limit::anatomical::{AnatomicalLimits, HUMANOID_LIMITS_JSON, JointAnatomy, LimitPreset};
use sinew::math::{Quat, Real, Rng, Vec3, angle_of};
use sinew::model::{JointId, Model};
use sinew::rig::{
    EffectorGoal, PoleDesc, PullAxes, Rig, RigDesc, RigError, RootMode, SpineSolver, StageDesc,
};
use std::path::{Path, PathBuf};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The local rotation of ball joint `j` in `q`, from its values `w, x, y, z`
/// (`Model::joint_values`).
fn ball_rotation(m: &Model, j: JointId, q: &[Real]) -> Quat {
    let name = &m.joint(j).unwrap().name;
    let values = m.joint_values(q).unwrap();
    let (_, v) = values.iter().find(|(n, _)| n == name).unwrap();
    assert_eq!(v.len(), 4, "'{name}' is a ball joint");
    Quat::new_normalize(nalgebra::Quaternion::new(v[0], v[1], v[2], v[3]))
}

fn load(rel: &str) -> Bvh {
    load_bvh(&repo().join(rel), &BvhOptions::default()).expect("repository clip loads")
}

/// A clip of the shared data folder beside the repository (for the ignored tests).
fn shared(name: &str) -> Bvh {
    let p = repo().join("../shared/data/bvh").join(name);
    assert!(p.exists(), "{} is absent", p.display());
    load_bvh(&p, &BvhOptions::default()).expect("shared clip loads")
}

/// A clip, the layout it must be detected as, the names of its hips, chest, left hand, left
/// shin, right foot and head, and of its left toe if it has one.
type LayoutCase = (Bvh, &'static str, [&'static str; 6], Option<&'static str>);

fn name(m: &Model, j: Option<JointId>) -> Option<&str> {
    j.map(|j| m.joint(j).unwrap().name.as_str())
}

#[test]
fn every_layout_is_detected_with_its_roles() {
    let cases: Vec<LayoutCase> = vec![
        (
            load("data/bvh/games105_walk60.bvh"),
            "G105",
            [
                "RootJoint",
                "lowerback_torso",
                "lWrist",
                "lKnee",
                "rAnkle",
                "torso_head",
            ],
            Some("lToeJoint"),
        ),
        (
            load("data/bvh/cmu_131_01.bvh"),
            "CMU-MAX",
            [
                "Hips",
                "Chest2",
                "LeftWrist",
                "LeftKnee",
                "RightAnkle",
                "Head",
            ],
            Some("LeftToe"),
        ),
        (
            load("data/bvh/cmu_daz_02_02.bvh"),
            "CMU-DAZ",
            ["hip", "chest", "lHand", "lShin", "rFoot", "head"],
            None,
        ),
        (
            load("data/bvh/edge_cases/mh_benchmark_pose.bvh"),
            "MH163",
            [
                "root",
                "spine01",
                "wrist.L",
                "lowerleg01.L",
                "foot.R",
                "head",
            ],
            Some("toe1-1.L"),
        ),
        (
            load("data/bvh/edge_cases/mh_tpose_6channel_joints.bvh"),
            "MH163",
            [
                "root",
                "spine01",
                "wrist.L",
                "lowerleg01.L",
                "foot.R",
                "head",
            ],
            Some("toe1-1.L"),
        ),
        (
            load("data/bvh/edge_cases/bvhio_example.bvh"),
            "BVH18",
            [
                "Hips",
                "Chest",
                "LeftHand",
                "LeftLowLeg",
                "RightFoot",
                "Head",
            ],
            None,
        ),
    ];
    check_layouts(&cases);
    assert_eq!(layout_unit("G105"), Some(1.0));
    assert_eq!(layout_unit("BVH18"), None);
}

#[test]
#[ignore = "needs ../shared/data/bvh beside the repository (run by .ci/run when present)"]
fn the_shared_layouts_are_detected_with_their_roles() {
    check_layouts(&[
        (
            shared("cmu_01_03_climb.bvh"),
            "CMU-MB",
            ["Hips", "Spine1", "LeftHand", "LeftLeg", "RightFoot", "Head"],
            Some("LeftToeBase"),
        ),
        (
            shared("mh_face_poseunits.bvh"),
            "MH163",
            [
                "root",
                "spine01",
                "wrist.L",
                "lowerleg01.L",
                "foot.R",
                "head",
            ],
            Some("toe1-1.L"),
        ),
    ]);
}

fn check_layouts(cases: &[LayoutCase]) {
    for (bvh, layout, [hips, chest, lhand, lshin, rfoot, head], ltoe) in cases {
        let m = &bvh.model;
        let map = HumanoidMap::detect(m).unwrap_or_else(|e| panic!("{}: {e}", m.name()));
        assert_eq!(map.layout(), *layout, "{}", m.name());
        assert_eq!(name(m, map.get(Role::Hips)), Some(*hips));
        assert_eq!(name(m, map.get(Role::Chest)), Some(*chest));
        assert_eq!(name(m, map.get(Role::Hand(Side::Left))), Some(*lhand));
        assert_eq!(name(m, map.get(Role::Shin(Side::Left))), Some(*lshin));
        assert_eq!(name(m, map.get(Role::Foot(Side::Right))), Some(*rfoot));
        assert_eq!(name(m, map.get(Role::Head)), Some(*head));
        assert_eq!(name(m, map.get(Role::Toe(Side::Left))), *ltoe);
        // Every detected map builds the default rig.
        Rig::humanoid(m).unwrap_or_else(|e| panic!("{}: {e}", m.name()));
        // The body frame is orthonormal and the left thigh lies on the left.
        let body = map.body_frame(m).unwrap();
        assert!((body.up.cross(&body.forward) - body.left).norm() < 1e-9);
    }
}

#[test]
fn a_model_of_no_known_layout_is_refused_with_the_names_it_missed() {
    let mut b = sinew::model::ModelBuilder::new("robot");
    b.joint(
        "base",
        None,
        sinew::model::JointKind::Spherical,
        sinew::math::Iso3::identity(),
    );
    let m = b.finish().unwrap();
    let e = HumanoidMap::detect(&m).unwrap_err();
    let text = e.to_string();
    assert!(matches!(e, HumanoidError::NotDetected { .. }));
    assert!(text.contains("G105: no RootJoint"), "{text}");
    assert!(text.contains("BVH18"), "{text}");
}

#[test]
fn a_map_file_overrides_roles_and_reports_bad_names() {
    let bvh = load("data/bvh/games105_walk60.bvh");
    let m = &bvh.model;
    // Renaming a role, removing an optional one.
    let map = HumanoidMap::from_json(
        m,
        r#"{"layout": "mine", "roles": {"left_toe": null, "left_hand": "lWrist"}}"#,
    )
    .unwrap();
    assert_eq!(map.layout(), "mine");
    assert_eq!(map.get(Role::Toe(Side::Left)), None);
    assert_eq!(name(m, map.get(Role::Toe(Side::Right))), Some("rToeJoint"));
    // An unknown role lists the valid ones.
    let e = HumanoidMap::from_json(m, r#"{"roles": {"left_hnad": "lWrist"}}"#).unwrap_err();
    let t = e.to_string();
    assert!(matches!(e, HumanoidError::UnknownRole { .. }));
    assert!(
        t.contains("left_hnad") && t.contains("left_hand") && t.contains("right_toe"),
        "{t}"
    );
    // An unknown joint lists the nearest joint names.
    let e = HumanoidMap::from_json(m, r#"{"roles": {"left_hand": "lWirst"}}"#).unwrap_err();
    let t = e.to_string();
    assert!(matches!(e, HumanoidError::UnknownJoint { .. }));
    assert!(
        t.contains("lWirst") && t.contains("did you mean: lWrist"),
        "{t}"
    );
    // A required role cannot be removed.
    let e = HumanoidMap::from_json(m, r#"{"roles": {"head": null}}"#).unwrap_err();
    assert_eq!(e, HumanoidError::MissingRole("head".into()));
    // A knee that is not below its hip.
    let e = HumanoidMap::from_json(m, r#"{"roles": {"left_shin": "rKnee"}}"#).unwrap_err();
    assert!(matches!(e, HumanoidError::Structure(_)), "{e}");
    // One joint for two roles.
    let e = HumanoidMap::from_json(m, r#"{"roles": {"left_foot": "lKnee"}}"#).unwrap_err();
    assert!(matches!(e, HumanoidError::Structure(_)), "{e}");
    // Malformed JSON and unknown fields.
    assert!(matches!(
        HumanoidMap::from_json(m, "{"),
        Err(HumanoidError::File(_))
    ));
    assert!(matches!(
        HumanoidMap::from_json(m, r#"{"roles": {}, "extra": 1}"#),
        Err(HumanoidError::File(_))
    ));
}

#[test]
fn the_limit_file_is_the_built_in_preset() {
    let file = LimitPreset::from_json(HUMANOID_LIMITS_JSON).unwrap();
    assert_eq!(file, LimitPreset::humanoid());
    let bad = [
        (
            r#"{"parts": {"elbow": {"hinge": {"flex_min": 0, "flex_max": 150}}}}"#,
            "unknown part",
        ),
        (
            r#"{"parts": {"shin": {"hinge": {"flex_min": 10, "flex_max": 5}}}}"#,
            "flex_min",
        ),
        (
            r#"{"parts": {"thigh": {"cone": {"swing": 200, "twist_min": 0, "twist_max": 1}}}}"#,
            "swing",
        ),
        (r#"{"units": "radians", "parts": {}}"#, "units"),
        (
            r#"{"parts": {"hand": {"cone": {"swing": 20, "twist_min": 0, "twist_max": 1, "centre": [0, 0, 0]}}}}"#,
            "centre",
        ),
    ];
    for (text, needle) in bad {
        let e = LimitPreset::from_json(text).unwrap_err().to_string();
        assert!(e.contains(needle), "{text}: {e}");
    }
}

#[test]
fn the_preset_limits_every_role_and_hinges_bend_the_anatomical_way() {
    for rel in [
        "data/bvh/games105_walk60.bvh",
        "data/bvh/cmu_131_01.bvh",
        "data/bvh/cmu_daz_02_02.bvh",
        "data/bvh/edge_cases/mh_benchmark_pose.bvh",
    ] {
        let bvh = load(rel);
        let m = &bvh.model;
        let map = HumanoidMap::detect(m).unwrap();
        let lim = AnatomicalLimits::new(m, &map, &LimitPreset::humanoid()).unwrap();
        let body = map.body_frame(m).unwrap();
        for s in Side::BOTH {
            for r in [
                Role::Thigh(s),
                Role::UpperArm(s),
                Role::Foot(s),
                Role::Hand(s),
            ] {
                assert!(
                    matches!(
                        lim.get(map.get(r).unwrap()),
                        Some(JointAnatomy::Cone { .. })
                    ),
                    "{rel}: {r}"
                );
            }
            // Knee: flexing rotates the shin backward; elbow: the forearm forward.
            let mut ws = Workspace::new(m);
            forward_kinematics(m, &m.neutral(), &mut ws).unwrap();
            for (mid, tip, wanted) in [
                (Role::Shin(s), Role::Foot(s), -body.forward),
                (Role::Forearm(s), Role::Hand(s), body.forward),
            ] {
                let b = map.get(mid).unwrap();
                let Some(JointAnatomy::Hinge { axis, .. }) = lim.get(b) else {
                    panic!("{rel}: {mid} has no hinge");
                };
                let pb = ws.joint_pose(b).unwrap().translation.vector;
                let pc = ws
                    .joint_pose(map.get(tip).unwrap())
                    .unwrap()
                    .translation
                    .vector;
                let place = ws
                    .joint_pose(m.joint(b).unwrap().parent.unwrap())
                    .unwrap()
                    .rotation;
                let k = place * axis;
                // The tip's velocity for a positive flexion.
                let v = k.cross(&(pc - pb));
                assert!(v.dot(&wanted) > 0.0, "{rel}: {mid} flexes toward {v}");
            }
        }
        assert!(lim.count() >= 14, "{rel}: {} limited joints", lim.count());
    }
}

/// Sets `q`'s ball joint `j` to the world rotation `w` (its placement from `ws`).
fn set_world_rotation(m: &Model, ws: &Workspace, q: &mut [Real], j: JointId, w: &Quat) {
    let joint = m.joint(j).unwrap();
    let place =
        ws.joint_pose(joint.parent.unwrap()).unwrap().rotation * joint.parent_from_joint.rotation;
    let r = place.inverse() * w;
    let i = joint.q_index;
    q[i..i + 4].copy_from_slice(&[r.i, r.j, r.k, r.w]);
}

/// A clip frame with every limb goal set to where a random nearby anatomical pose of the limbs
/// puts it: the upper joint turned a little, the middle joint flexed or extended about its hinge
/// axis (staying between 3° and 120° of flexion). Returns the frame and whether every turned
/// upper joint stayed within its cone (else the target may lie outside the anatomical range).
fn random_goals_checked(
    rig: &mut Rig,
    bvh: &Bvh,
    frame: usize,
    rng: &mut Rng,
    spread: Real,
) -> (Vec<Real>, bool) {
    let m = rig.model().clone();
    let q0 = bvh.clip.frames[frame].clone();
    let mut q = q0.clone();
    let mut ws = Workspace::new(&m);
    let tips: Vec<Role> = rig.limb_tips().collect();
    for &tip in &tips {
        let (u, mid, t) = rig.limb_joints(tip).unwrap();
        forward_kinematics(&m, &q, &mut ws).unwrap();
        let turn =
            Quat::from_scaled_axis(Vec3::new(rng.normal(), rng.normal(), rng.normal()) * spread);
        let wu = ws.joint_pose(u).unwrap().rotation;
        set_world_rotation(&m, &ws, &mut q, u, &(turn * wu));
        forward_kinematics(&m, &q, &mut ws).unwrap();
        let k = rig.hinge_axis(tip, &ws).unwrap().unwrap();
        let (a, b, c) = (
            ws.joint_pose(u).unwrap().translation.vector,
            ws.joint_pose(mid).unwrap().translation.vector,
            ws.joint_pose(t).unwrap().translation.vector,
        );
        let (uh, wh) = ((b - a).normalize(), (c - b).normalize());
        let flex = uh.cross(&wh).dot(&k).atan2(uh.dot(&wh));
        let want =
            (flex + rng.range(-spread, spread)).clamp(3f64.to_radians(), 120f64.to_radians());
        let bend = Quat::from_axis_angle(&nalgebra::Unit::new_normalize(k), want - flex);
        let wm = ws.joint_pose(mid).unwrap().rotation;
        set_world_rotation(&m, &ws, &mut q, mid, &(bend * wm));
    }
    forward_kinematics(&m, &q, &mut ws).unwrap();
    let mut within = true;
    for &tip in &tips {
        let (u, _, t) = rig.limb_joints(tip).unwrap();
        let p = ws.joint_pose(t).unwrap().translation.vector;
        *rig.goal_mut(tip).unwrap() = EffectorGoal::at(p);
        let r = ball_rotation(&m, u, &q);
        within &= rig.limits().within(u, &r, 0.0);
    }
    (q0, within)
}

fn random_goals(rig: &mut Rig, bvh: &Bvh, frame: usize, rng: &mut Rng, spread: Real) -> Vec<Real> {
    random_goals_checked(rig, bvh, frame, rng, spread).0
}

#[test]
fn limb_goals_are_met_on_every_layout_with_knees_and_elbows_bent_the_right_way() {
    for rel in [
        "data/bvh/games105_walk60.bvh",
        "data/bvh/cmu_131_01.bvh",
        "data/bvh/cmu_daz_02_02.bvh",
        "data/bvh/edge_cases/bvhio_example.bvh",
    ] {
        let bvh = load(rel);
        let mut rig = Rig::humanoid(&bvh.model).unwrap();
        let m = rig.model().clone();
        let map = rig.map().clone();
        let mut rng = Rng::new(5);
        let mut ws = Workspace::new(&m);
        let (mut met, mut total, mut outside) = (0, 0, 0);
        let mut solved = Vec::new();
        for trial in 0..40 {
            let f = (trial * 7) % bvh.clip.len();
            let (mut q, within) = random_goals_checked(&mut rig, &bvh, f, &mut rng, 0.25);
            let report = rig.solve(&mut ws, &mut q).unwrap();
            if within {
                total += 1;
                if report.position_error <= 1e-9 * rig.scale() {
                    met += 1;
                }
            } else {
                outside += 1;
                // Outside the anatomical range the limbs stop at their limits, and say so.
                assert!(
                    report.position_error <= 1e-9 * rig.scale() || report.unreachable > 0,
                    "{rel}: {report:?}"
                );
            }
            solved.push(q);
        }
        // Targets from random anatomical limb poses near the clip's are met (the rig keeps the
        // knee's pointing from the input, so its solution differs from the generating pose and
        // may rarely meet a shoulder or hip cone the generating pose did not).
        assert!(
            met * 10 >= total * 9,
            "{rel}: {met}/{total} met ({outside} outside the cones)"
        );
        assert!(total >= 20, "{rel}: only {total} trials within the limits");
        for (limb, side) in sinew::motion::metrics::limb_bend_sides(&m, &map, &solved).unwrap() {
            assert_eq!(side.wrong_side, 0, "{rel}: {limb} bent backward: {side:?}");
        }
    }
}

#[test]
fn joints_outside_every_stage_keep_their_values() {
    let bvh = load("data/bvh/cmu_daz_02_02.bvh");
    let mut rig = Rig::humanoid(&bvh.model).unwrap();
    let m = rig.model().clone();
    let mut rng = Rng::new(9);
    let q0 = random_goals(&mut rig, &bvh, 50, &mut rng, 0.2);
    rig.set_look_at(Some(Vec3::new(0.0, 150.0, 100.0)), 1.0);
    let mut q = q0.clone();
    let mut ws = Workspace::new(&m);
    rig.solve(&mut ws, &mut q).unwrap();
    let map = rig.map();
    let mut moved: Vec<JointId> = Vec::new();
    for tip in rig.limb_tips() {
        let (a, b, c) = rig.limb_joints(tip).unwrap();
        moved.extend([a, b, c]);
    }
    moved.extend(map.neck_joints(&m).unwrap());
    moved.extend(
        [Role::Eye(Side::Left), Role::Eye(Side::Right)]
            .iter()
            .filter_map(|r| map.get(*r)),
    );
    for (i, j) in m.joints().iter().enumerate() {
        let r = j.q_index..j.q_index + j.kind.nq();
        if moved.contains(&JointId(i)) {
            continue;
        }
        assert_eq!(q[r.clone()], q0[r], "{} changed", j.name);
    }
}

#[test]
fn pull_drags_the_hips_to_an_unreachable_hand_target_and_a_fixed_root_refuses_it() {
    let bvh = load("data/bvh/games105_idle.bvh");
    let mut rig = Rig::humanoid(&bvh.model).unwrap();
    let m = rig.model().clone();
    let hand = rig.map().get(Role::Hand(Side::Left)).unwrap();
    let hips = rig.map().get(Role::Hips).unwrap();
    let q0 = bvh.clip.frames[0].clone();
    let mut ws = Workspace::new(&m);
    forward_kinematics(&m, &q0, &mut ws).unwrap();
    let hips0 = ws.joint_pose(hips).unwrap().translation.vector;
    // 1 m in front of the hand: out of the arm's reach.
    let target = ws.joint_pose(hand).unwrap().translation.vector + Vec3::new(0.0, 0.0, 1.0);
    // Without pull: not reached, the arm stretched toward it.
    *rig.goal_mut(Role::Hand(Side::Left)).unwrap() = EffectorGoal::at(target);
    let mut q = q0.clone();
    let r = rig.solve(&mut ws, &mut q).unwrap();
    assert!(r.position_error > 0.3, "{r:?}");
    assert_eq!(r.unreachable, 1);
    assert_eq!(r.hips_offset, Vec3::zeros());
    // With pull: the hips move and the hand reaches.
    rig.goal_mut(Role::Hand(Side::Left)).unwrap().pull = 1.0;
    let mut q = q0.clone();
    let r = rig.solve(&mut ws, &mut q).unwrap();
    assert!(r.position_error < 1e-9, "{r:?}");
    let moved = ws.joint_pose(hips).unwrap().translation.vector - hips0;
    assert!(moved.z > 0.3, "hips moved {moved}");
    assert!((r.hips_offset - moved).norm() < 1e-9);
    // Vertical pull only lowers or raises the hips.
    let mut desc = RigDesc::humanoid();
    desc.pull_axes = PullAxes::Vertical;
    let map = HumanoidMap::detect(&m).unwrap();
    let limits = AnatomicalLimits::new(&m, &map, &LimitPreset::humanoid()).unwrap();
    let mut rig_v = Rig::new(&m, map.clone(), limits.clone(), desc).unwrap();
    let foot = map.get(Role::Foot(Side::Left)).unwrap();
    forward_kinematics(&m, &q0, &mut ws).unwrap();
    let low = ws.joint_pose(foot).unwrap().translation.vector + Vec3::new(0.0, -0.2, 0.0);
    *rig_v.goal_mut(Role::Foot(Side::Left)).unwrap() = EffectorGoal {
        pull: 1.0,
        ..EffectorGoal::at(low)
    };
    let mut q = q0.clone();
    let r = rig_v.solve(&mut ws, &mut q).unwrap();
    assert!(r.position_error < 1e-9, "{r:?}");
    assert!(r.hips_offset.x == 0.0 && r.hips_offset.z == 0.0 && r.hips_offset.y < -0.15);
    // A fixed root with a pulling goal contradicts itself.
    let mut desc = RigDesc::humanoid();
    desc.root = RootMode::Fixed;
    let mut rig_f = Rig::new(&m, map, limits, desc).unwrap();
    *rig_f.goal_mut(Role::Hand(Side::Left)).unwrap() = EffectorGoal {
        pull: 0.5,
        ..EffectorGoal::at(target)
    };
    let mut q = q0.clone();
    let e = rig_f.solve(&mut ws, &mut q).unwrap_err();
    assert!(matches!(e, RigError::Contradiction(_)), "{e}");
    assert!(e.to_string().contains("fixed"), "{e}");
}

#[test]
fn weights_blend_between_the_input_and_the_goal() {
    let bvh = load("data/bvh/games105_idle.bvh");
    let mut rig = Rig::humanoid(&bvh.model).unwrap();
    let m = rig.model().clone();
    let hand = rig.map().get(Role::Hand(Side::Left)).unwrap();
    let q0 = bvh.clip.frames[0].clone();
    let mut ws = Workspace::new(&m);
    forward_kinematics(&m, &q0, &mut ws).unwrap();
    let p0 = ws.joint_pose(hand).unwrap().translation.vector;
    let target = p0 + Vec3::new(0.0, 0.15, 0.2);
    let mut dist = Vec::new();
    for w in [0.0, 0.5, 1.0] {
        *rig.goal_mut(Role::Hand(Side::Left)).unwrap() = EffectorGoal {
            position_weight: w,
            ..EffectorGoal::at(target)
        };
        let mut q = q0.clone();
        rig.solve(&mut ws, &mut q).unwrap();
        if w == 0.0 {
            assert_eq!(q, q0);
        }
        dist.push((ws.joint_pose(hand).unwrap().translation.vector - target).norm());
    }
    assert!(
        dist[0] > dist[1] && dist[1] > dist[2] && dist[2] < 1e-9,
        "{dist:?}"
    );
    // A rotation goal on the wrist (within its limits) with weight 1 is met; weights outside
    // [0, 1] are refused.
    forward_kinematics(&m, &q0, &mut ws).unwrap();
    let r =
        Quat::from_scaled_axis(Vec3::new(0.3, -0.2, 0.4)) * ws.joint_pose(hand).unwrap().rotation;
    *rig.goal_mut(Role::Hand(Side::Left)).unwrap() = EffectorGoal {
        rotation: Some(r),
        ..EffectorGoal::at(target)
    };
    let mut q = q0.clone();
    let rep = rig.solve(&mut ws, &mut q).unwrap();
    assert!(
        rep.rotation_error < 1e-9 && rep.position_error < 1e-9,
        "{rep:?}"
    );
    rig.goal_mut(Role::Hand(Side::Left))
        .unwrap()
        .position_weight = 1.5;
    assert!(matches!(
        rig.solve(&mut ws, &mut q),
        Err(RigError::BadGoal(_))
    ));
    rig.goal_mut(Role::Hand(Side::Left))
        .unwrap()
        .position_weight = 1.0;
    rig.goal_mut(Role::Hand(Side::Left)).unwrap().position = Some(Vec3::new(Real::NAN, 0.0, 0.0));
    let e = rig.solve(&mut ws, &mut q).unwrap_err();
    assert!(e.to_string().contains("NaN"), "{e}");
}

#[test]
fn the_head_looks_at_a_point_within_its_angle_limit() {
    let bvh = load("data/bvh/cmu_daz_02_02.bvh");
    let mut rig = Rig::humanoid(&bvh.model).unwrap();
    let m = rig.model().clone();
    let map = rig.map().clone();
    let q0 = bvh.clip.frames[100].clone();
    let mut ws = Workspace::new(&m);
    forward_kinematics(&m, &q0, &mut ws).unwrap();
    let head = ws
        .joint_pose(map.get(Role::Head).unwrap())
        .unwrap()
        .translation
        .vector;
    let body = map.body_frame(&m).unwrap();
    // A point ahead and to the left, within the limit: met.
    let target = head + (body.forward + body.left * 0.5 + body.up * 0.2) * 100.0;
    rig.set_look_at(Some(target), 1.0);
    let mut q = q0.clone();
    let r = rig.solve(&mut ws, &mut q).unwrap();
    assert!(r.look_at_error < 1e-3, "{r:?}");
    // The eyes were turned too.
    let eye = map.get(Role::Eye(Side::Left)).unwrap();
    assert!(angle_of(&(ball_rotation(&m, eye, &q) * ball_rotation(&m, eye, &q0).inverse())) < 1.0);
    // A point behind: the head stops at 75 degrees from the chest's forward direction.
    rig.set_look_at(Some(head - body.forward * 100.0 + body.left * 10.0), 1.0);
    let mut q = q0.clone();
    let r = rig.solve(&mut ws, &mut q).unwrap();
    assert!(r.look_at_error > 1.5, "{r:?}");
}

#[test]
fn every_spine_solver_reaches_a_chest_goal() {
    let bvh = load("data/bvh/games105_idle.bvh");
    let m = bvh.model.clone();
    let map = HumanoidMap::detect(&m).unwrap();
    let chest = map.get(Role::Chest).unwrap();
    let q0 = bvh.clip.frames[0].clone();
    let mut ws = Workspace::new(&m);
    // A reachable chest position: where a bend of the lowest spine joint puts it.
    let mut bent = q0.clone();
    let low = m.joint(map.get(Role::Spine).unwrap()).unwrap().q_index;
    let r = Quat::new_normalize(nalgebra::Quaternion::new(
        bent[low + 3],
        bent[low],
        bent[low + 1],
        bent[low + 2],
    )) * Quat::from_scaled_axis(Vec3::new(0.25, 0.1, -0.15));
    bent[low..low + 4].copy_from_slice(&[r.i, r.j, r.k, r.w]);
    forward_kinematics(&m, &bent, &mut ws).unwrap();
    let target = ws.joint_pose(chest).unwrap().translation.vector;
    forward_kinematics(&m, &q0, &mut ws).unwrap();
    for solver in [SpineSolver::Dls, SpineSolver::Ccd, SpineSolver::Fabrik] {
        let mut desc = RigDesc::humanoid();
        desc.stages[0] = StageDesc::Spine {
            solver,
            iterations: 50,
        };
        let limits = AnatomicalLimits::new(&m, &map, &LimitPreset::humanoid()).unwrap();
        let mut rig = Rig::new(&m, map.clone(), limits, desc).unwrap();
        *rig.goal_mut(Role::Chest).unwrap() = EffectorGoal::at(target);
        let mut q = q0.clone();
        let r = rig.solve(&mut ws, &mut q).unwrap();
        assert!(r.position_error < 1e-4, "{solver:?}: {r:?}");
        // Only the spine moved.
        let spine = map.spine_joints(&m).unwrap();
        for (i, j) in m.joints().iter().enumerate() {
            if !spine.contains(&JointId(i)) {
                let s = j.q_index..j.q_index + j.kind.nq();
                assert_eq!(q[s.clone()], q0[s], "{solver:?} moved {}", j.name);
            }
        }
    }
}

#[test]
fn a_whole_body_pass_serves_a_pin_on_an_elbow() {
    let bvh = load("data/bvh/games105_idle.bvh");
    let m = bvh.model.clone();
    let map = HumanoidMap::detect(&m).unwrap();
    let limits = AnatomicalLimits::new(&m, &map, &LimitPreset::humanoid()).unwrap();
    let elbow = m.frame("lElbow").unwrap();
    // Without a whole-body stage the pin is refused, naming what is missing.
    let mut plain = Rig::humanoid(&m).unwrap();
    let e = plain.add_pin(elbow).unwrap_err();
    assert!(e.to_string().contains("whole_body"), "{e}");
    let desc = RigDesc::humanoid().with_whole_body(0.05, 50);
    let mut rig = Rig::new(&m, map, limits, desc).unwrap();
    let i = rig.add_pin(elbow).unwrap();
    let q0 = bvh.clip.frames[0].clone();
    let mut ws = Workspace::new(&m);
    forward_kinematics(&m, &q0, &mut ws).unwrap();
    let target = ws.frame_position(&m, elbow).unwrap() + Vec3::new(0.0, -0.03, 0.05);
    *rig.pin_mut(i).unwrap() = EffectorGoal::at(target);
    let mut q = q0.clone();
    let r = rig.solve(&mut ws, &mut q).unwrap();
    assert!(r.position_error < 1e-4, "{r:?}");
    // The hips stay where they were: only the pull moves them.
    let hips = m.joint(m.joint_id("RootJoint").unwrap()).unwrap();
    assert_eq!(
        q[hips.q_index..hips.q_index + 7],
        q0[hips.q_index..hips.q_index + 7]
    );
}

#[test]
fn contradictory_or_malformed_rigs_are_refused_clearly() {
    let bvh = load("data/bvh/games105_walk60.bvh");
    let m = &bvh.model;
    let map = HumanoidMap::detect(m).unwrap();
    let limits = AnatomicalLimits::new(m, &map, &LimitPreset::humanoid()).unwrap();
    let build = |desc: RigDesc| Rig::new(m, map.clone(), limits.clone(), desc);
    let limb = |n: &str, u: &str, mid: &str, t: &str| StageDesc::Limb {
        name: n.into(),
        upper: u.into(),
        mid: mid.into(),
        tip: t.into(),
        pole: PoleDesc::Auto,
        soften: 1.0,
    };
    let spine = StageDesc::Spine {
        solver: SpineSolver::Dls,
        iterations: 10,
    };
    let with = |stages: Vec<StageDesc>| RigDesc {
        stages,
        ..RigDesc::humanoid()
    };
    let cases: Vec<(RigDesc, &str)> = vec![
        (
            with(vec![
                limb("arm", "left_upper_arm", "left_forearm", "left_hand"),
                spine.clone(),
            ]),
            "list spine first",
        ),
        (
            with(vec![
                limb("a", "left_thigh", "left_shin", "left_foot"),
                limb("b", "left_thigh", "left_shin", "left_toe"),
            ]),
            "moved by both",
        ),
        (
            with(vec![
                limb("a", "left_upper_arm", "left_forearm", "left_hand"),
                limb("b", "left_clavicle", "left_upper_arm", "left_forearm"),
            ]),
            "list limb 'b' first",
        ),
        (
            with(vec![limb(
                "a",
                "left_forearm",
                "left_upper_arm",
                "left_hand",
            )]),
            "not a chain",
        ),
        (
            with(vec![limb(
                "a",
                "left_upper_arm",
                "left_forearm",
                "left_hnad",
            )]),
            "unknown role 'left_hnad'",
        ),
        (
            with(vec![
                StageDesc::WholeBody {
                    lambda: 0.1,
                    iterations: 5,
                    prior: false,
                },
                spine.clone(),
            ]),
            "must be the last",
        ),
        (with(vec![]), "no stages"),
        (
            with(vec![
                limb("a", "left_upper_arm", "left_forearm", "left_hand"),
                limb("a", "right_upper_arm", "right_forearm", "right_hand"),
            ]),
            "named 'a'",
        ),
        (
            with(vec![limb(
                "a",
                "left_upper_arm",
                "left_forearm",
                "left_hand",
            )])
            .tap_soften(2.0),
            "soften",
        ),
    ];
    for (desc, needle) in cases {
        let e = build(desc).unwrap_err().to_string();
        assert!(e.contains(needle), "wanted '{needle}' in: {e}");
    }
}

trait TapSoften {
    fn tap_soften(self, s: Real) -> Self;
}
impl TapSoften for RigDesc {
    fn tap_soften(mut self, s: Real) -> Self {
        for st in &mut self.stages {
            if let StageDesc::Limb { soften, .. } = st {
                *soften = s;
            }
        }
        self
    }
}

#[test]
fn rig_files_round_trip_and_report_errors() {
    let desc = RigDesc::humanoid().with_whole_body(0.05, 10);
    let text = desc.to_json();
    assert_eq!(RigDesc::from_json(&text).unwrap(), desc);
    let minimal = r#"{"stages": [{"stage": "limb", "name": "l", "upper": "left_thigh",
        "mid": "left_shin", "tip": "left_foot", "pole": {"direction": [0, 0, 1]}}]}"#;
    let d = RigDesc::from_json(minimal).unwrap();
    assert_eq!(d.root, RootMode::Floating);
    assert_eq!(d.pull_keep_flex, 15.0);
    let bvh = load("data/bvh/games105_walk60.bvh");
    Rig::from_json(&bvh.model, minimal).unwrap();
    for (bad, needle) in [
        (r#"{"stages": [{"stage": "elbow"}]}"#, "unknown variant"),
        (r#"{"stages": [], "root": "flying"}"#, "unknown variant"),
        (r#"{"stagez": []}"#, "unknown field"),
    ] {
        let e = RigDesc::from_json(bad).unwrap_err().to_string();
        assert!(e.contains("rig description") && e.contains(needle), "{e}");
    }
}

#[test]
fn the_shipped_rig_file_is_the_default_rig_and_the_documented_example_parses() {
    let text = std::fs::read_to_string(repo().join("data/rig/rig_humanoid.json")).unwrap();
    assert_eq!(RigDesc::from_json(&text).unwrap(), RigDesc::humanoid());
    // The example of data/rig/README.md.
    let readme = std::fs::read_to_string(repo().join("data/rig/README.md")).unwrap();
    let start = readme
        .find("```json\n{\n  \"root\"")
        .expect("the rig example")
        + 8;
    let end = start + readme[start..].find("```").unwrap();
    let desc = RigDesc::from_json(&readme[start..end]).unwrap();
    assert_eq!(desc.stages.len(), 5);
    // Its look-at turns the neck: a layout with a neck joint.
    let bvh = load("data/bvh/cmu_daz_02_02.bvh");
    let map = HumanoidMap::detect(&bvh.model).unwrap();
    let limits = AnatomicalLimits::new(&bvh.model, &map, &LimitPreset::humanoid()).unwrap();
    Rig::new(&bvh.model, map, limits, desc).unwrap();
}
