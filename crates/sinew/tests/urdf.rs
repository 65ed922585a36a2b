//! The URDF loader: the files in data/urdf, forward kinematics against published DH tables,
//! Jacobians, mimic joints, and malformed input.

use nalgebra::{DMatrix, Matrix4};
use sinew::io::urdf::{
    LinkNameClash, MAX_NESTING, MimicPolicy, UrdfError, UrdfLoad, UrdfOptions, load_urdf,
    parse_urdf,
};
use sinew::kinematics::{Workspace, chain_jacobian, chain_jacobian_fd, forward_kinematics};
use sinew::math::{Iso3, Real};
use sinew::model::{Chain, ChainError, JointKind, JointLimit, Model};
use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};
use std::path::{Path, PathBuf};

fn data(file: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/urdf")
        .join(file)
}

fn rename_links() -> UrdfOptions {
    UrdfOptions {
        link_name_clash: LinkNameClash::RenameLink,
        ..UrdfOptions::default()
    }
}

fn load(file: &str) -> UrdfLoad {
    load_urdf(&data(file), &UrdfOptions::default()).unwrap_or_else(|e| panic!("{e}"))
}

fn parse(xml: &str) -> Result<UrdfLoad, UrdfError> {
    parse_urdf(xml, &UrdfOptions::default())
}

/// The error message of a document that must fail.
fn parse_err(xml: &str) -> String {
    match parse(xml) {
        Ok(l) => panic!(
            "loaded {} joints from a bad document",
            l.model.joints().len()
        ),
        Err(e) => e.to_string(),
    }
}

/// A configuration with the named joints set (the others zero).
fn config(m: &Model, values: &[(&str, Real)]) -> Vec<Real> {
    let mut q = m.neutral();
    for (name, v) in values {
        let j = m.joint_id(name).unwrap();
        q[m.joint(j).unwrap().q_index] = *v;
    }
    q
}

/// Pose of frame `tip` in frame `base` at `q`.
fn relative_pose(m: &Model, q: &[Real], base: &str, tip: &str) -> Matrix4<Real> {
    let mut ws = Workspace::new(m);
    forward_kinematics(m, q, &mut ws).unwrap();
    let b = ws.frame_pose(m, m.frame(base).unwrap()).unwrap();
    let t = ws.frame_pose(m, m.frame(tip).unwrap()).unwrap();
    (b.inverse() * t).to_homogeneous()
}

// 4x4 homogeneous matrices, written out by hand for the references.

fn rot_x(a: Real) -> Matrix4<Real> {
    let (s, c) = a.sin_cos();
    Matrix4::new(
        1.0, 0.0, 0.0, 0.0, //
        0.0, c, -s, 0.0, //
        0.0, s, c, 0.0, //
        0.0, 0.0, 0.0, 1.0,
    )
}

fn rot_y(a: Real) -> Matrix4<Real> {
    let (s, c) = a.sin_cos();
    Matrix4::new(
        c, 0.0, s, 0.0, //
        0.0, 1.0, 0.0, 0.0, //
        -s, 0.0, c, 0.0, //
        0.0, 0.0, 0.0, 1.0,
    )
}

fn rot_z(a: Real) -> Matrix4<Real> {
    let (s, c) = a.sin_cos();
    Matrix4::new(
        c, -s, 0.0, 0.0, //
        s, c, 0.0, 0.0, //
        0.0, 0.0, 1.0, 0.0, //
        0.0, 0.0, 0.0, 1.0,
    )
}

fn trans(x: Real, y: Real, z: Real) -> Matrix4<Real> {
    Matrix4::new(
        1.0, 0.0, 0.0, x, //
        0.0, 1.0, 0.0, y, //
        0.0, 0.0, 1.0, z, //
        0.0, 0.0, 0.0, 1.0,
    )
}

/// Largest difference in the rotation block and in the translation column.
fn pose_error(a: &Matrix4<Real>, b: &Matrix4<Real>) -> (Real, Real) {
    let d = a - b;
    let rot = d.fixed_view::<3, 3>(0, 0).abs().max();
    let pos = d.fixed_view::<3, 1>(0, 3).abs().max();
    (rot, pos)
}

fn assert_pose(what: &str, got: &Matrix4<Real>, want: &Matrix4<Real>) {
    let (rot, pos) = pose_error(got, want);
    assert!(
        rot < 1e-9 && pos < 1e-9,
        "{what}: rotation error {rot:e}, position error {pos:e}\ngot {got}\nwant {want}"
    );
}

// ---------------------------------------------------------------------------------------------
// The files in data/urdf.

/// (file, robot name, links, joints, degrees of freedom), from data/README.md.
const FILES: [(&str, &str, usize, usize, usize); 8] = [
    ("franka_panda.urdf", "panda", 13, 12, 8),
    ("ur5.urdf", "ur5", 11, 10, 6),
    ("ur10.urdf", "ur10", 11, 10, 6),
    ("kuka_iiwa14.urdf", "lbr_iiwa", 8, 7, 7),
    ("unitree_g1_29dof.urdf", "g1_29dof_rev_1_0", 39, 38, 29),
    (
        "unitree_g1_29dof_with_hands.urdf",
        "g1_29dof_with_hand_rev_1_0",
        53,
        52,
        43,
    ),
    ("anymal_c.urdf", "anymal", 78, 77, 12),
    ("solo12.urdf", "solo", 17, 16, 12),
];

#[test]
fn every_data_file_loads_with_the_documented_counts() {
    for (file, name, links, joints, dof) in FILES {
        // ANYmal names links like joints; it loads with renamed links (see the next test).
        let load = load_urdf(&data(file), &rename_links()).unwrap_or_else(|e| panic!("{e}"));
        let m = &load.model;
        assert_eq!(m.name(), name, "{file}");
        assert_eq!(m.joints().len(), joints, "{file}: joints");
        assert_eq!(
            m.frames().len(),
            joints + links,
            "{file}: joint and link frames"
        );
        assert_eq!(m.nv(), dof, "{file}: degrees of freedom");
        assert_eq!(m.nq(), dof, "{file}: only one-DOF joints");
        let moving = m.joints().iter().filter(|j| j.kind.nv() > 0).count();
        assert_eq!(moving, dof, "{file}");
        assert!(
            load.ignored
                .iter()
                .any(|n| n.starts_with("inertial properties")),
            "{file}: {:?}",
            load.ignored
        );
        if file != "anymal_c.urdf" {
            assert!(load.renamed_links.is_empty(), "{file}");
            let plain = load_urdf(&data(file), &UrdfOptions::default()).unwrap();
            assert_eq!(plain.model.nv(), dof);
        }
        if file != "franka_panda.urdf" {
            assert!(load.frozen_mimic.is_empty(), "{file}");
        }
    }
}

#[test]
fn anymal_link_names_clash_with_joint_names() {
    let refuse = UrdfOptions {
        link_name_clash: LinkNameClash::Refuse,
        ..UrdfOptions::default()
    };
    let err = load_urdf(&data("anymal_c.urdf"), &refuse)
        .unwrap_err()
        .to_string();
    assert!(err.contains("anymal_c.urdf"), "{err}");
    assert!(
        err.contains("'LF_HAA'") && err.contains("'RH_KFE'"),
        "{err}"
    );
    assert!(err.contains("same name as a joint"), "{err}");
    assert!(err.contains("LinkNameClash::RenameLink"), "{err}");

    let load = load_urdf(&data("anymal_c.urdf"), &rename_links()).unwrap();
    assert_eq!(load.renamed_links.len(), 12);
    assert!(
        load.renamed_links
            .contains(&("LF_HAA".to_string(), "LF_HAA_link".to_string()))
    );
    let m = &load.model;
    // The renamed link moves with the fixed joint whose child it is in the file, the joint
    // of the same name stays a revolute joint.
    let link = m.frame("LF_HAA_link").unwrap();
    let attached = m.frame_joint(link).unwrap().unwrap();
    assert_eq!(m.joint(attached).unwrap().name, "base_LF_HAA");
    let haa = m.joint_id("LF_HAA").unwrap();
    assert!(matches!(
        m.joint(haa).unwrap().kind,
        JointKind::Revolute { .. }
    ));
    assert_eq!(
        m.joint(haa).unwrap().limit,
        JointLimit::Range {
            lower: -0.72,
            upper: 0.49
        }
    );
    // The joint turns its child link (LF_HIP) against the renamed link.
    let q = config(m, &[("LF_HAA", 0.4)]);
    let rel = relative_pose(m, &q, "LF_HAA_link", "LF_HIP");
    assert_pose("LF_HAA_link -> LF_HIP", &rel, &rot_x(0.4));
}

#[test]
fn panda_mimic_finger_is_frozen_or_refused() {
    let load = load("franka_panda.urdf");
    assert_eq!(load.frozen_mimic, vec!["panda_finger_joint2".to_string()]);
    let m = &load.model;
    let f2 = m.joint_id("panda_finger_joint2").unwrap();
    assert_eq!(m.joint(f2).unwrap().kind, JointKind::Fixed);
    let f1 = m.joint_id("panda_finger_joint1").unwrap();
    assert!(matches!(
        m.joint(f1).unwrap().kind,
        JointKind::Prismatic { .. }
    ));
    assert_eq!(
        m.joint(f1).unwrap().limit,
        JointLimit::Range {
            lower: 0.0,
            upper: 0.04
        }
    );
    let j4 = m.joint_id("panda_joint4").unwrap();
    assert_eq!(
        m.joint(j4).unwrap().limit,
        JointLimit::Range {
            lower: -3.0718,
            upper: -0.0698
        }
    );

    let opts = UrdfOptions {
        mimic: MimicPolicy::Refuse,
        ..UrdfOptions::default()
    };
    let err = load_urdf(&data("franka_panda.urdf"), &opts).unwrap_err();
    assert!(matches!(err, UrdfError::Structure { .. }), "{err:?}");
    let msg = err.to_string();
    assert!(msg.contains("panda_finger_joint2"), "{msg}");
    assert!(msg.contains("franka_panda.urdf"), "{msg}");
    assert!(msg.contains("MimicPolicy::Refuse"), "{msg}");
}

// ---------------------------------------------------------------------------------------------
// Forward kinematics against published DH tables.

/// One row of the Craig (modified) DH convention:
/// `Rx(alpha_{i-1}) * Tx(a_{i-1}) * Rz(theta_i) * Tz(d_i)`.
fn mdh(a: Real, d: Real, alpha: Real, theta: Real) -> Matrix4<Real> {
    rot_x(alpha) * trans(a, 0.0, 0.0) * rot_z(theta) * trans(0.0, 0.0, d)
}

/// One row of the standard DH convention: `Rz(theta_i) * Tz(d_i) * Tx(a_i) * Rx(alpha_i)`.
fn sdh(a: Real, d: Real, alpha: Real, theta: Real) -> Matrix4<Real> {
    rot_z(theta) * trans(0.0, 0.0, d) * trans(a, 0.0, 0.0) * rot_x(alpha)
}

/// Franka Emika Panda, modified DH parameters from the Franka Control Interface documentation
/// ("Robot and interface specifications", section "Denavit-Hartenberg parameters"); the
/// flange is `d = 0.107` after joint 7.
fn panda_flange(q: &[Real; 7]) -> Matrix4<Real> {
    let a = [0.0, 0.0, 0.0, 0.0825, -0.0825, 0.0, 0.088];
    let d = [0.333, 0.0, 0.316, 0.0, 0.384, 0.0, 0.0];
    let alpha = [
        0.0, -FRAC_PI_2, FRAC_PI_2, FRAC_PI_2, -FRAC_PI_2, FRAC_PI_2, FRAC_PI_2,
    ];
    let mut t = Matrix4::<Real>::identity();
    for i in 0..7 {
        t *= mdh(a[i], d[i], alpha[i], q[i]);
    }
    t * mdh(0.0, 0.107, 0.0, 0.0)
}

/// Five configurations within the Panda's limits, chosen once at random.
const PANDA_CONFIGS: [[Real; 7]; 5] = [
    [0.3, -0.5, 0.8, -1.9, 0.4, 1.6, -0.7],
    [-1.2, 1.1, -2.0, -0.3, 2.5, 0.2, 2.1],
    [2.7, -1.6, 0.1, -2.9, -2.6, 3.5, -2.8],
    [-0.05, 0.33, -0.44, -1.2, 1.7, 0.9, 0.0],
    [1.9, 0.7, 2.2, -0.6, -1.1, 2.9, 1.3],
];

#[test]
fn panda_forward_kinematics_matches_franka_dh_table() {
    let load = load("franka_panda.urdf");
    let m = &load.model;
    let mut configs = vec![[0.0; 7]];
    configs.extend(PANDA_CONFIGS);
    for qa in &configs {
        let mut named: Vec<(String, Real)> = (0..7)
            .map(|i| (format!("panda_joint{}", i + 1), qa[i]))
            .collect();
        named.push(("panda_finger_joint1".to_string(), 0.02));
        let named: Vec<(&str, Real)> = named.iter().map(|(n, v)| (n.as_str(), *v)).collect();
        let q = config(m, &named);
        let flange = panda_flange(qa);
        let got = relative_pose(m, &q, "panda_link0", "panda_link8");
        assert_pose(&format!("panda_link8 at {qa:?}"), &got, &flange);
        // The Franka Hand's default end effector frame: -45 degrees about z, then 0.1034 m
        // along z from the flange (Franka documentation, "F_T_EE" of the Franka Hand).
        let tcp = flange * rot_z(-FRAC_PI_4) * trans(0.0, 0.0, 0.1034);
        let got = relative_pose(m, &q, "panda_link0", "panda_hand_tcp");
        assert_pose(&format!("panda_hand_tcp at {qa:?}"), &got, &tcp);
    }
}

/// Universal Robots UR5, standard DH parameters from Universal Robots, "DH parameters for
/// calculations of kinematics and dynamics".
fn ur5_dh(q: &[Real; 6]) -> Matrix4<Real> {
    let a = [0.0, -0.425, -0.39225, 0.0, 0.0, 0.0];
    let d = [0.089159, 0.0, 0.0, 0.10915, 0.09465, 0.0823];
    let alpha = [FRAC_PI_2, 0.0, 0.0, FRAC_PI_2, -FRAC_PI_2, 0.0];
    let mut t = Matrix4::<Real>::identity();
    for i in 0..6 {
        t *= sdh(a[i], d[i], alpha[i], q[i]);
    }
    t
}

const UR5_JOINTS: [&str; 6] = [
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
];

#[test]
fn ur5_forward_kinematics_matches_universal_robots_dh_table() {
    let load = load("ur5.urdf");
    let m = &load.model;
    // The fixed transforms between the ROS frames and the DH frames, read off the zero
    // configuration (the first one checked): `base_link` is the DH base frame turned by 180
    // degrees about z (the URDF's own `base` frame, `base_link` turned by -180 degrees about z,
    // is the DH base frame), and `tool0` is the DH flange frame (frame 6) itself. The URDF's
    // link offsets (0.089159, 0.13585 - 0.1197 + 0.093 = 0.10915, 0.425, 0.39225, 0.09465,
    // 0.0823) are the DH table's; its angles are written 1.57079632679, which is pi/2 to 5e-12.
    let base_link_from_dh_base = rot_z(PI);
    let flange_from_tool0 = Matrix4::<Real>::identity();
    let mut rng = sinew::math::Rng::new(42);
    let mut configs = vec![[0.0; 6]];
    for _ in 0..5 {
        let mut qa = [0.0; 6];
        for v in &mut qa {
            *v = rng.range(-PI, PI);
        }
        configs.push(qa);
    }
    for qa in &configs {
        let named: Vec<(&str, Real)> = UR5_JOINTS.iter().copied().zip(qa.iter().copied()).collect();
        let q = config(m, &named);
        let want = base_link_from_dh_base * ur5_dh(qa) * flange_from_tool0;
        let got = relative_pose(m, &q, "base_link", "tool0");
        assert_pose(&format!("tool0 at {qa:?}"), &got, &want);
        // The URDF's `base` frame needs no correction.
        let got = relative_pose(m, &q, "base", "tool0");
        assert_pose(
            &format!("base -> tool0 at {qa:?}"),
            &got,
            &(ur5_dh(qa) * flange_from_tool0),
        );
    }
}

#[test]
fn rpy_is_fixed_axis_roll_then_pitch_then_yaw() {
    let xml = r#"<robot name="rpy">
        <link name="a"/> <link name="b"/> <link name="c"/>
        <joint name="place" type="fixed">
            <parent link="a"/> <child link="b"/>
            <origin xyz="0.1 -0.2 0.3" rpy="0.3 -0.7 1.1"/>
        </joint>
        <joint name="turn" type="revolute">
            <parent link="b"/> <child link="c"/>
            <origin xyz="0 0 0.5" rpy="-1.3 0.4 2.9"/>
            <axis xyz="0 0 2"/>
            <limit lower="-1" upper="1" effort="1" velocity="1"/>
        </joint>
    </robot>"#;
    let load = parse(xml).unwrap();
    let m = &load.model;
    let q = config(m, &[("turn", 0.6)]);
    let ab = trans(0.1, -0.2, 0.3) * rot_z(1.1) * rot_y(-0.7) * rot_x(0.3);
    let bc = trans(0.0, 0.0, 0.5) * rot_z(2.9) * rot_y(0.4) * rot_x(-1.3) * rot_z(0.6);
    assert_pose("a -> b", &relative_pose(m, &q, "a", "b"), &ab);
    assert_pose("a -> c", &relative_pose(m, &q, "a", "c"), &(ab * bc));
    // The link frames are the joint frames.
    assert_pose(
        "turn -> c",
        &relative_pose(m, &q, "turn", "c"),
        &Matrix4::identity(),
    );
}

// ---------------------------------------------------------------------------------------------
// Jacobians.

fn check_jacobian(m: &Model, chain: &Chain, what: &str) {
    let mut ws = Workspace::new(m);
    let mut j = DMatrix::zeros(0, 0);
    assert!(chain.nv(m).unwrap() > 0, "{what}");
    for seed in 0..20 {
        let q = m.random(seed);
        forward_kinematics(m, &q, &mut ws).unwrap();
        chain_jacobian(m, &ws, &q, chain, &mut j).unwrap();
        let fd = chain_jacobian_fd(m, &q, chain, 1e-6).unwrap();
        let diff = (&j - &fd).abs().max();
        assert!(diff < 1e-6, "{what}, seed {seed}: max difference {diff:e}");
    }
}

#[test]
fn jacobians_match_finite_differences() {
    let cases = [
        ("franka_panda.urdf", "panda_link0", "panda_hand_tcp", 7),
        ("franka_panda.urdf", "panda_link0", "panda_leftfinger", 8),
        ("ur5.urdf", "base_link", "tool0", 6),
        ("kuka_iiwa14.urdf", "lbr_iiwa_link_0", "lbr_iiwa_link_7", 7),
        ("unitree_g1_29dof.urdf", "pelvis", "left_rubber_hand", 10),
        (
            "unitree_g1_29dof.urdf",
            "torso_link",
            "right_rubber_hand",
            7,
        ),
        (
            "unitree_g1_29dof.urdf",
            "left_knee_link",
            "left_ankle_roll_link",
            2,
        ),
    ];
    for (file, base, tip, dof) in cases {
        let load = load(file);
        let chain = Chain::by_name(&load.model, base, tip).unwrap();
        assert_eq!(
            chain.nv(&load.model).unwrap(),
            dof,
            "{file}: {base} -> {tip}"
        );
        check_jacobian(&load.model, &chain, &format!("{file}: {base} -> {tip}"));
    }
}

#[test]
fn g1_root_is_fixed_so_chains_cannot_run_up_from_a_foot() {
    let load = load("unitree_g1_29dof.urdf");
    let m = &load.model;
    assert!(m.joints().iter().all(|j| j.kind != JointKind::Free));
    let root = m.frame("pelvis").unwrap();
    assert_eq!(
        m.frame_joint(root).unwrap(),
        None,
        "pelvis is fixed in the world"
    );
    let err = Chain::by_name(m, "left_ankle_roll_link", "right_rubber_hand").unwrap_err();
    assert!(
        matches!(&err, ChainError::NoAnchor { base, effector }
            if base == "left_ankle_roll_link" && effector == "right_rubber_hand"),
        "{err:?}"
    );
}

// ---------------------------------------------------------------------------------------------
// Mimic joints, limits, notes.

const MIMIC_CHAIN: &str = r#"<robot name="mimics">
    <link name="base"/> <link name="l1"/> <link name="l2"/> <link name="l3"/>
    <joint name="j1" type="continuous">
        <parent link="base"/> <child link="l1"/> <axis xyz="0 0 1"/>
    </joint>
    <joint name="j2" type="revolute">
        <parent link="l1"/> <child link="l2"/> <origin xyz="1 0 0"/> <axis xyz="0 0 1"/>
        <limit lower="-2" upper="2" effort="1" velocity="1"/>
        <mimic joint="j1" multiplier="2" offset="0.3"/>
    </joint>
    <joint name="j3" type="prismatic">
        <parent link="l2"/> <child link="l3"/> <origin xyz="1 0 0"/> <axis xyz="1 0 0"/>
        <limit lower="-2" upper="2" effort="1" velocity="1"/>
        <mimic joint="j2" multiplier="2" offset="0.1"/>
    </joint>
</robot>"#;

#[test]
fn mimic_joints_freeze_at_their_offset() {
    let load = parse(MIMIC_CHAIN).unwrap();
    let m = &load.model;
    assert_eq!(load.frozen_mimic, ["j2", "j3"]);
    assert_eq!(m.nv(), 1);
    let j1 = m.joint_id("j1").unwrap();
    assert_eq!(
        m.joint(j1).unwrap().limit,
        JointLimit::None,
        "continuous: unlimited"
    );
    // j2 at 2 * 0 + 0.3, j3 at 2 * 0.3 + 0.1 = 0.7.
    let q = config(m, &[("j1", 0.5)]);
    let want = rot_z(0.5) * trans(1.0, 0.0, 0.0) * rot_z(0.3) * trans(1.0 + 0.7, 0.0, 0.0);
    assert_pose("base -> l3", &relative_pose(m, &q, "base", "l3"), &want);

    let refuse = UrdfOptions {
        mimic: MimicPolicy::Refuse,
        ..UrdfOptions::default()
    };
    let err = parse_urdf(MIMIC_CHAIN, &refuse).unwrap_err().to_string();
    assert!(
        err.contains("'j2'") && err.contains("mimics joint 'j1'"),
        "{err}"
    );
}

#[test]
fn mimic_errors() {
    let missing = MIMIC_CHAIN.replace(r#"<mimic joint="j1""#, r#"<mimic joint="j9""#);
    let err = parse_err(&missing);
    assert!(
        err.contains("'j2' mimics joint 'j9', which does not exist"),
        "{err}"
    );
    let cycle = MIMIC_CHAIN.replace(r#"<mimic joint="j1""#, r#"<mimic joint="j3""#);
    let err = parse_err(&cycle);
    assert!(
        err.contains("mimic joints form a cycle: 'j2', 'j3'"),
        "{err}"
    );
    // A joint that mimics itself.
    let own = MIMIC_CHAIN.replace(r#"<mimic joint="j1""#, r#"<mimic joint="j2""#);
    let err = parse_err(&own);
    assert!(err.contains("mimic joints form a cycle: 'j2'"), "{err}");
    // A mimic joint whose master is a later mimic joint takes the master's frozen value.
    let reversed = MIMIC_CHAIN
        .replace(
            r#"<mimic joint="j1" multiplier="2" offset="0.3"/>"#,
            r#"<mimic joint="j3" multiplier="-1" offset="0.2"/>"#,
        )
        .replace(
            r#"<mimic joint="j2" multiplier="2" offset="0.1"/>"#,
            r#"<mimic joint="j1" offset="0.5"/>"#,
        );
    let load = parse(&reversed).unwrap();
    assert_eq!(load.frozen_mimic, ["j2", "j3"]);
    // j3 at 1 * 0 + 0.5, j2 at -1 * 0.5 + 0.2 = -0.3.
    let want = trans(1.0, 0.0, 0.0) * rot_z(-0.3) * trans(1.0 + 0.5, 0.0, 0.0);
    let q = load.model.neutral();
    assert_pose(
        "base -> l3",
        &relative_pose(&load.model, &q, "base", "l3"),
        &want,
    );
    let nan = MIMIC_CHAIN.replace(r#"offset="0.3""#, r#"offset="nan""#);
    let err = parse_err(&nan);
    assert!(err.contains("'j2'") && err.contains("not finite"), "{err}");
}

fn two_links(joint: &str) -> String {
    format!(r#"<robot name="t"><link name="a"/><link name="b"/>{joint}</robot>"#)
}

#[test]
fn joint_kinds_limits_and_notes() {
    // A revolute joint without <limit>: loaded unlimited, and said so.
    let load = parse(&two_links(
        r#"<joint name="j" type="revolute"><parent link="a"/><child link="b"/></joint>"#,
    ))
    .unwrap();
    let j = &load.model.joints()[0];
    assert_eq!(j.limit, JointLimit::None);
    assert_eq!(
        j.kind,
        JointKind::Revolute {
            axis: nalgebra::Vector3::x_axis()
        }
    );
    assert!(
        load.ignored
            .iter()
            .any(|n| n.contains("no <limit> on joints 'j'")),
        "{:?}",
        load.ignored
    );
    // A spherical joint (an extension) becomes a ball joint.
    let load = parse(&two_links(
        r#"<joint name="j" type="spherical"><parent link="a"/><child link="b"/></joint>"#,
    ))
    .unwrap();
    assert_eq!(load.model.joints()[0].kind, JointKind::Spherical);
    assert_eq!(load.model.nq(), 4);
    assert!(
        load.ignored
            .iter()
            .any(|n| n.contains("spherical joints 'j'"))
    );
    // An axis that is not unit is normalised.
    let load = parse(&two_links(
        r#"<joint name="j" type="prismatic"><parent link="a"/><child link="b"/>
           <axis xyz="0 3 4"/><limit lower="-1" upper="1" effort="0" velocity="1"/></joint>"#,
    ))
    .unwrap();
    let JointKind::Prismatic { axis } = &load.model.joints()[0].kind else {
        panic!("prismatic")
    };
    assert!((axis.into_inner() - nalgebra::Vector3::new(0.0, 0.6, 0.8)).norm() < 1e-15);
    // Notes about dynamics and limits that are not kept.
    let load = parse(&two_links(
        r#"<joint name="j" type="continuous"><parent link="a"/><child link="b"/>
           <limit lower="-1" upper="1" effort="5" velocity="1"/>
           <dynamics damping="0.1"/></joint>"#,
    ))
    .unwrap();
    let notes = load.ignored.join("; ");
    assert!(
        notes.contains("dynamics (damping, friction) of 1 joint"),
        "{notes}"
    );
    assert!(notes.contains("effort limits of 1 joint"), "{notes}");
    // The velocity limit is kept, the file's number exactly.
    assert_eq!(load.model.joints()[0].velocity_limit, Some(1.0));
    assert!(
        notes.contains("position limits of continuous joints 'j'"),
        "{notes}"
    );
    assert!(!notes.contains("inertial"), "{notes}");
    // An empty robot name gives the file stem.
    let path = Path::new(env!("CARGO_TARGET_TMPDIR")).join("nameless_arm.urdf");
    std::fs::write(
        &path,
        r#"<robot><link name="a"/><link name="b"/>
           <joint name="j" type="continuous"><parent link="a"/><child link="b"/></joint></robot>"#,
    )
    .unwrap();
    let load = load_urdf(&path, &UrdfOptions::default()).unwrap();
    assert_eq!(load.model.name(), "nameless_arm");
}

// ---------------------------------------------------------------------------------------------
// Malformed input: a clear error, never a panic.

#[test]
fn not_xml_and_empty_documents() {
    for text in [
        "this is not XML",
        "{\"robot\": 1}",
        "<robot",
        "<robot><link></robot>",
    ] {
        let err = parse(text).unwrap_err();
        assert!(matches!(err, UrdfError::Parse { .. }), "{text}: {err:?}");
        assert!(
            err.to_string()
                .starts_with("URDF: not a valid URDF document"),
            "{err}"
        );
    }
    for text in ["", "  \n\t "] {
        let err = parse_err(text);
        assert_eq!(
            err,
            "URDF: not a valid URDF document: the document is empty"
        );
    }
    let err = parse_err("<robot name=\"r\"/>");
    assert!(err.contains("robot 'r' has no <link> elements"), "{err}");
    let err = parse_err("<robot name=\"r\"><link name=\"only\"/></robot>");
    assert!(err.contains("only the link 'only' and no joints"), "{err}");
    // A joint without <parent> is not URDF.
    let err = parse(&two_links(
        r#"<joint name="j" type="fixed"><child link="b"/></joint>"#,
    ))
    .unwrap_err();
    assert!(matches!(err, UrdfError::Parse { .. }), "{err:?}");
    assert!(err.to_string().contains("parent"), "{err}");
}

#[test]
fn joint_naming_a_missing_link() {
    let err = parse_err(&two_links(
        r#"<joint name="j" type="fixed"><parent link="nowhere"/><child link="b"/></joint>"#,
    ));
    assert!(
        err.contains("joint 'j' names parent link 'nowhere', which does not exist"),
        "{err}"
    );
    let err = parse_err(&two_links(
        r#"<joint name="j" type="fixed"><parent link="a"/><child link="gone"/></joint>"#,
    ));
    assert!(err.contains("joint 'j' names child link 'gone'"), "{err}");
}

#[test]
fn two_roots() {
    let err = parse_err(
        r#"<robot name="t"><link name="a"/><link name="b"/><link name="c"/><link name="d"/>
           <joint name="j1" type="fixed"><parent link="a"/><child link="b"/></joint>
           <joint name="j2" type="fixed"><parent link="c"/><child link="d"/></joint></robot>"#,
    );
    assert!(err.contains("2 root links"), "{err}");
    assert!(err.contains("'a', 'c'"), "{err}");
}

#[test]
fn cycles() {
    // Every link has a parent: no root at all.
    let err = parse_err(
        r#"<robot name="t"><link name="a"/><link name="b"/><link name="c"/>
           <joint name="ab" type="fixed"><parent link="a"/><child link="b"/></joint>
           <joint name="bc" type="fixed"><parent link="b"/><child link="c"/></joint>
           <joint name="ca" type="fixed"><parent link="c"/><child link="a"/></joint></robot>"#,
    );
    assert!(err.contains("the joints form a cycle"), "{err}");
    for name in ["'a'", "'b'", "'c'", "'ab'", "'bc'", "'ca'"] {
        assert!(err.contains(name), "{name}: {err}");
    }
    // A root, and a cycle beside the tree.
    let err = parse_err(
        r#"<robot name="t"><link name="r"/><link name="s"/><link name="x"/><link name="y"/>
           <joint name="rs" type="fixed"><parent link="r"/><child link="s"/></joint>
           <joint name="xy" type="fixed"><parent link="x"/><child link="y"/></joint>
           <joint name="yx" type="fixed"><parent link="y"/><child link="x"/></joint></robot>"#,
    );
    assert!(
        err.contains("the joints form a cycle through links"),
        "{err}"
    );
    assert!(
        err.contains("'x'") && err.contains("'y'") && !err.contains("'r'"),
        "{err}"
    );
    // A joint from a link to itself.
    let err = parse_err(&two_links(
        r#"<joint name="j" type="fixed"><parent link="a"/><child link="a"/></joint>"#,
    ));
    assert!(err.contains("link 'a' as both parent and child"), "{err}");
}

#[test]
fn link_with_two_parents_and_names_used_twice() {
    let err = parse_err(
        r#"<robot name="t"><link name="a"/><link name="b"/><link name="c"/>
           <joint name="ac" type="fixed"><parent link="a"/><child link="c"/></joint>
           <joint name="bc" type="fixed"><parent link="b"/><child link="c"/></joint></robot>"#,
    );
    assert!(
        err.contains("link 'c' is the child of two joints, 'ac' and 'bc'"),
        "{err}"
    );
    let err = parse_err(r#"<robot name="t"><link name="a"/><link name="a"/></robot>"#);
    assert!(err.contains("link 'a' is defined twice"), "{err}");
    let err = parse_err(
        r#"<robot name="t"><link name="a"/><link name="b"/><link name="c"/>
           <joint name="j" type="fixed"><parent link="a"/><child link="b"/></joint>
           <joint name="j" type="fixed"><parent link="b"/><child link="c"/></joint></robot>"#,
    );
    assert!(err.contains("joint 'j' is defined twice"), "{err}");
}

#[test]
fn non_finite_numbers_and_zero_axes() {
    let cases = [
        (
            r#"<origin xyz="nan 0 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="1"/>"#,
            "<origin> has a number that is not finite",
        ),
        (
            r#"<origin rpy="0 inf 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="1"/>"#,
            "<origin> has a number that is not finite",
        ),
        (
            r#"<axis xyz="0 NaN 1"/><limit lower="-1" upper="1" velocity="1"/>"#,
            "<axis> has a number that is not finite",
        ),
        (
            r#"<axis xyz="0 0 0"/><limit lower="-1" upper="1" velocity="1"/>"#,
            "<axis> has zero length",
        ),
        (
            r#"<axis xyz="0 0 1"/><limit lower="-inf" upper="1" velocity="1"/>"#,
            "<limit> lower -inf / upper 1 is not finite",
        ),
    ];
    for (inner, phrase) in cases {
        let err = parse(&two_links(&format!(
            r#"<joint name="j" type="revolute"><parent link="a"/><child link="b"/>{inner}</joint>"#
        )))
        .unwrap_err();
        assert!(
            matches!(err, UrdfError::Structure { .. }),
            "{inner}: {err:?}"
        );
        let msg = err.to_string();
        assert!(
            msg.contains("joint 'j'") && msg.contains(phrase),
            "{inner}: {msg}"
        );
    }
    // A fixed joint's axis is not used, so it is not checked.
    assert!(
        parse(&two_links(
            r#"<joint name="j" type="fixed"><parent link="a"/><child link="b"/><axis xyz="0 0 0"/></joint>"#
        ))
        .is_ok()
    );
    // Limits out of order are refused by the model builder.
    let err = parse(&two_links(
        r#"<joint name="j" type="revolute"><parent link="a"/><child link="b"/>
           <limit lower="1" upper="-1" velocity="1"/></joint>"#,
    ))
    .unwrap_err();
    assert!(matches!(err, UrdfError::Model { .. }), "{err:?}");
    assert!(err.to_string().contains("'j'") && err.to_string().contains("not ordered"));
}

#[test]
fn planar_joints_are_refused_and_floating_joints_are_free() {
    let err = parse_err(&two_links(
        r#"<joint name="base_joint" type="planar"><parent link="a"/><child link="b"/></joint>"#,
    ));
    assert!(
        err.contains("joint 'base_joint' is a planar joint, which is not supported"),
        "{err}"
    );
    let l = parse(&two_links(
        r#"<joint name="base_joint" type="floating"><parent link="a"/><child link="b"/></joint>"#,
    ))
    .unwrap();
    let j = l
        .model
        .joint(l.model.joint_id("base_joint").unwrap())
        .unwrap();
    assert_eq!(j.kind, sinew::model::JointKind::Free);
    assert_eq!((l.model.nq(), l.model.nv()), (7, 6));
}

#[test]
fn link_named_like_a_joint() {
    let xml =
        two_links(r#"<joint name="b" type="fixed"><parent link="a"/><child link="b"/></joint>"#);
    let refuse = UrdfOptions {
        link_name_clash: LinkNameClash::Refuse,
        ..UrdfOptions::default()
    };
    let err = parse_urdf(&xml, &refuse).unwrap_err().to_string();
    assert!(
        err.contains("link 'b' has the same name as a joint"),
        "{err}"
    );
    let load = parse_urdf(&xml, &rename_links()).unwrap();
    assert_eq!(
        load.renamed_links,
        [("b".to_string(), "b_link".to_string())]
    );
    assert!(load.model.frame("b_link").is_ok());
    // The new name is not taken from another link either.
    let xml = r#"<robot name="t"><link name="a"/><link name="b"/><link name="b_link"/>
        <joint name="b" type="fixed"><parent link="a"/><child link="b"/></joint>
        <joint name="c" type="fixed"><parent link="b"/><child link="b_link"/></joint></robot>"#;
    let load = parse_urdf(xml, &rename_links()).unwrap();
    assert_eq!(
        load.renamed_links,
        [("b".to_string(), "b_link_link".to_string())]
    );
}

#[test]
fn file_errors_name_the_file() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"));
    let missing = dir.join("no_such_robot.urdf");
    let err = load_urdf(&missing, &UrdfOptions::default()).unwrap_err();
    assert!(matches!(err, UrdfError::Io { .. }), "{err:?}");
    assert!(err.to_string().contains("no_such_robot.urdf"), "{err}");

    let bad = dir.join("planar_robot.urdf");
    std::fs::write(
        &bad,
        two_links(r#"<joint name="fly" type="planar"><parent link="a"/><child link="b"/></joint>"#),
    )
    .unwrap();
    let err = load_urdf(&bad, &UrdfOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("planar_robot.urdf") && err.contains("'fly'"),
        "{err}"
    );

    let latin1 = dir.join("latin1_robot.urdf");
    std::fs::write(&latin1, b"<robot name=\"r\xe9\"/>").unwrap();
    let err = load_urdf(&latin1, &UrdfOptions::default()).unwrap_err();
    assert!(matches!(err, UrdfError::Parse { .. }), "{err:?}");
    assert!(
        err.to_string().contains("not valid UTF-8 (at byte 14)"),
        "{err}"
    );
}

/// Regression: deeply nested elements overflowed the stack inside urdf-rs (its XML tree is
/// built, printed and dropped recursively), which aborts the process.
#[test]
fn deep_nesting_is_refused_before_it_reaches_the_xml_tree() {
    let nest = |depth: usize| {
        two_links(&format!(
            r#"<joint name="j" type="fixed"><parent link="a"/><child link="b"/>{}{}</joint>"#,
            "<x>".repeat(depth),
            "</x>".repeat(depth)
        ))
    };
    // robot > joint > x...: MAX_NESTING levels in all are read.
    assert!(parse(&nest(MAX_NESTING - 2)).is_ok());
    for depth in [MAX_NESTING - 1, 100_000] {
        let err = parse(&nest(depth)).unwrap_err();
        assert!(matches!(err, UrdfError::Parse { .. }), "{err:?}");
        let msg = err.to_string();
        assert!(
            msg.contains(&format!("nested more than {MAX_NESTING} deep")),
            "{msg}"
        );
    }
}

#[test]
fn model_built_from_urdf_is_the_same_as_one_built_by_hand() {
    // Joints depth-first from the root link, children in file order; link frames follow.
    let xml = r#"<robot name="tree"><link name="root"/><link name="l"/><link name="r"/><link name="ll"/>
        <joint name="to_r" type="continuous"><parent link="root"/><child link="r"/></joint>
        <joint name="to_ll" type="continuous"><parent link="l"/><child link="ll"/></joint>
        <joint name="to_l" type="continuous"><parent link="root"/><child link="l"/></joint></robot>"#;
    let load = parse(xml).unwrap();
    let m = &load.model;
    let names: Vec<&str> = m.joints().iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, ["to_r", "to_l", "to_ll"]);
    let root = m.frame("root").unwrap();
    assert_eq!(m.frame_joint(root).unwrap(), None);
    assert_eq!(
        m.frame_joint(m.frame("ll").unwrap()).unwrap(),
        m.joint_id("to_ll").ok()
    );
    assert_eq!(
        m.frame_info(m.frame("l").unwrap())
            .unwrap()
            .joint_from_frame,
        Iso3::identity()
    );
}
