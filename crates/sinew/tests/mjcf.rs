//! The MJCF reader against MuJoCo: forward kinematics of every body and site equals the poses
//! MuJoCo 4.0.0 computed for the same `qpos` (recorded by bench/peers/mujoco_fk.py in
//! data/mjcf/*.fk.json), to 1e-9; and what the reader makes of the files' features.

use sinew::io::mjcf::{MjcfLoad, MjcfOptions, load_mjcf, parse_mjcf};
use sinew::kinematics::{Workspace, forward_kinematics};
use sinew::math::{Quat, Real, Vec3};
use sinew::model::{JointKind, JointLimit};
use sinew::task::ClosureKind;
use std::path::PathBuf;

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/mjcf")
        .join(name)
}

fn load(name: &str) -> MjcfLoad {
    load_mjcf(&data(name), &MjcfOptions::default()).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// The frame of a site: its own name unless the load renamed it.
fn site_frame(load: &MjcfLoad, site: &str) -> String {
    load.renamed
        .iter()
        .find(|(what, _)| what == &format!("site '{site}'"))
        .map(|(_, f)| f.clone())
        .unwrap_or_else(|| site.to_string())
}

/// Largest position and rotation differences from MuJoCo's poses over every recorded
/// configuration, and how many poses were compared.
fn compare_with_mujoco(model_file: &str) -> (Real, Real, usize) {
    let load = load(model_file);
    let stem = model_file.trim_end_matches(".xml");
    let text = std::fs::read_to_string(data(&format!("{stem}.fk.json"))).unwrap();
    let rec: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(rec["nq"].as_u64().unwrap() as usize, load.nq_mujoco());
    let model = &load.model;
    let mut ws = Workspace::new(model);
    let (mut dp, mut dr, mut n) = (0.0 as Real, 0.0 as Real, 0);
    let configs = rec["configs"].as_array().unwrap();
    assert!(configs.len() >= 7);
    for c in configs {
        let qpos: Vec<Real> = c["qpos"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        let q = load.config_from_qpos(&qpos).expect("a valid qpos");
        // The conversion goes both ways.
        let back = load.qpos_from_config(&q).unwrap();
        for (a, b) in back.iter().zip(&qpos) {
            assert!((a - b).abs() < 1e-12 || (a + b).abs() < 1e-12, "{a} vs {b}");
        }
        forward_kinematics(model, &q, &mut ws).unwrap();
        for (kind, list) in [("bodies", &c["bodies"]), ("sites", &c["sites"])] {
            for (name, pose) in list.as_object().unwrap() {
                let frame = if kind == "sites" {
                    site_frame(&load, name)
                } else {
                    name.clone()
                };
                let f = model
                    .frame(&frame)
                    .unwrap_or_else(|e| panic!("{model_file}: {kind} {name}: {e}"));
                let v: Vec<Real> = pose
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_f64().unwrap())
                    .collect();
                let x = ws.frame_pose(model, f).unwrap();
                let p = Vec3::new(v[0], v[1], v[2]);
                let r = Quat::from_quaternion(nalgebra::Quaternion::new(v[3], v[4], v[5], v[6]));
                dp = dp.max((x.translation.vector - p).norm());
                dr = dr.max(x.rotation.angle_to(&r));
                n += 1;
            }
        }
    }
    (dp, dr, n)
}

#[test]
fn dm_control_humanoid_matches_mujoco_to_1e_9() {
    let (dp, dr, n) = compare_with_mujoco("dm_control_humanoid.xml");
    eprintln!("dm_control_humanoid: {n} poses, largest differences {dp:e} m, {dr:e} rad");
    assert_eq!(n, 7 * (17 + 25));
    assert!(
        dp < 1e-9 && dr < 1e-9,
        "position {dp:e} m, rotation {dr:e} rad"
    );
}

#[test]
fn dm_control_cmu_humanoid_matches_mujoco_to_1e_9() {
    let (dp, dr, n) = compare_with_mujoco("dm_control_humanoid_CMU_V2020.xml");
    eprintln!("humanoid_CMU_V2020: {n} poses, largest differences {dp:e} m, {dr:e} rad");
    assert_eq!(n, 7 * (32 + 14));
    assert!(
        dp < 1e-9 && dr < 1e-9,
        "position {dp:e} m, rotation {dr:e} rad"
    );
}

#[test]
fn feature_model_matches_mujoco_to_1e_9() {
    // Euler angles in a mixed sequence, axisangle, xyaxes, zaxis, quat; hinge and slide joints
    // with ref; a ball joint; a free joint; a <frame>; nested defaults and childclass from an
    // included file.
    let (dp, dr, n) = compare_with_mujoco("features.xml");
    eprintln!("features: {n} poses, largest differences {dp:e} m, {dr:e} rad");
    assert_eq!(n, 7 * (7 + 5));
    assert!(
        dp < 1e-9 && dr < 1e-9,
        "position {dp:e} m, rotation {dr:e} rad"
    );
}

#[test]
fn humanoid_joints_limits_and_names() {
    let load = load("dm_control_humanoid.xml");
    let m = &load.model;
    // 21 hinges and the free root: MuJoCo's nq is 28.
    assert_eq!(load.joints.len(), 22);
    assert_eq!(m.nq(), 28);
    assert!(matches!(
        m.joint(m.joint_id("root").unwrap()).unwrap().kind,
        JointKind::Free
    ));
    // Limits in degrees in the file, radians here.
    let knee = m.joint(m.joint_id("right_knee").unwrap()).unwrap();
    let JointLimit::Range { lower, upper } = knee.limit else {
        panic!("right_knee is limited in the file");
    };
    assert!((lower - (-160f64).to_radians()).abs() < 1e-15);
    assert!((upper - 2f64.to_radians()).abs() < 1e-15);
    // Sites named like a body or a joint are renamed; bodies keep their names.
    assert!(m.frame("torso").is_ok());
    assert!(m.frame("world").is_ok());
    assert!(
        load.renamed
            .contains(&("site 'root'".to_string(), "root_site".to_string()))
    );
    assert!(load.renamed.contains(&(
        "site 'right_knee'".to_string(),
        "right_knee_site".to_string()
    )));
    // The includes were read; geometry, actuators and sensors are reported as ignored.
    assert_eq!(load.files.len(), 4);
    for what in ["geoms", "actuators", "sensors"] {
        assert!(
            load.ignored.iter().any(|s| s.contains(what)),
            "{what} in {:?}",
            load.ignored
        );
    }
}

#[test]
fn equality_constraints_become_closures() {
    let load = load("features.xml");
    // The inactive site connect is left out.
    assert_eq!(load.closures.len(), 2);
    let c = &load.closures[0];
    assert_eq!(c.name, "finger_to_leg");
    assert_eq!(c.kind, ClosureKind::Point);
    assert_eq!(c.bodies, ["finger".to_string(), "leg".to_string()]);
    let w = &load.closures[1];
    assert_eq!(w.name, "weld1");
    assert_eq!(w.kind, ClosureKind::Weld);
    // Both hold in the file's pose, and not at another.
    let m = &load.model;
    let mut ws = Workspace::new(m);
    forward_kinematics(m, &m.neutral(), &mut ws).unwrap();
    for c in &load.closures {
        let e = c.error(m, &ws).unwrap();
        assert!(e.distance < 1e-12 && e.angle < 1e-12, "{}: {e:?}", c.name);
    }
    let mut q = m.neutral();
    let elbow = m.joint(m.joint_id("elbow").unwrap()).unwrap().q_index;
    q[elbow] = 0.3;
    forward_kinematics(m, &q, &mut ws).unwrap();
    assert!(load.closures[0].error(m, &ws).unwrap().distance > 1e-3);
    assert!(load.closures[1].error(m, &ws).unwrap().angle > 0.29);
}

#[test]
fn several_joints_in_one_body_turn_about_their_own_anchors() {
    // Closed form: a body at (1, 0, 0) with a hinge about z through its origin then a hinge
    // about z through (0.5, 0, 0) in the body frame; a site at (1, 0, 0) of the body.
    let xml = r#"<mujoco><compiler angle="radian"/><worldbody>
      <body name="b" pos="1 0 0">
        <joint name="a1" axis="0 0 1"/>
        <joint name="a2" axis="0 0 1" pos="0.5 0 0"/>
        <site name="s" pos="1 0 0"/>
      </body></worldbody></mujoco>"#;
    let load = parse_mjcf(xml, &MjcfOptions::default()).unwrap();
    let m = &load.model;
    let q = load
        .config_from_qpos(&[std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_2])
        .unwrap();
    let mut ws = Workspace::new(m);
    forward_kinematics(m, &q, &mut ws).unwrap();
    // After a1 (90° about the origin of b at (1,0,0)): the anchor of a2 is at (1, 0.5, 0);
    // a2 turns the rest by 90° more about it: the site, 0.5 from the anchor along +y then
    // turned, ends at (0.5, 0.5, 0); b's origin, 0.5 behind the anchor, at (1.5, 0.5, 0).
    let s = ws.frame_position(m, m.frame("s").unwrap()).unwrap();
    assert!((s - Vec3::new(0.5, 0.5, 0.0)).norm() < 1e-12, "{s}");
    let b = ws.frame_position(m, m.frame("b").unwrap()).unwrap();
    assert!((b - Vec3::new(1.5, 0.5, 0.0)).norm() < 1e-12, "{b}");
}

#[test]
fn autolimits_and_limited() {
    let doc = |compiler: &str, joint: &str| {
        format!(
            r#"<mujoco><compiler {compiler}/><worldbody><body name="b">
               <joint name="j" {joint}/></body></worldbody></mujoco>"#
        )
    };
    let limit = |xml: &str| {
        let l = parse_mjcf(xml, &MjcfOptions::default())?;
        Ok::<_, sinew::io::mjcf::MjcfError>(
            l.model
                .joint(l.model.joint_id("j").unwrap())
                .unwrap()
                .limit
                .clone(),
        )
    };
    let r = limit(&doc("angle=\"radian\"", "range=\"-1 2\"")).unwrap();
    assert_eq!(
        r,
        JointLimit::Range {
            lower: -1.0,
            upper: 2.0
        }
    );
    let r = limit(&doc("angle=\"radian\"", "range=\"-1 2\" limited=\"false\"")).unwrap();
    assert_eq!(r, JointLimit::None);
    let r = limit(&doc(
        "angle=\"radian\" autolimits=\"false\"",
        "range=\"-1 2\" limited=\"true\"",
    ))
    .unwrap();
    assert_eq!(
        r,
        JointLimit::Range {
            lower: -1.0,
            upper: 2.0
        }
    );
    let e = limit(&doc("autolimits=\"false\"", "range=\"-1 2\"")).unwrap_err();
    assert!(e.to_string().contains("autolimits"), "{e}");
    let r = limit(&doc("", "")).unwrap();
    assert_eq!(r, JointLimit::None);
}
