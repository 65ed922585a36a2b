//! Joint values by name (the `joint_values` JSON form): read back, by name or as a flat list,
//! they give the same pose, checked by forward kinematics of every frame.

use sinew::io::bvh::{BvhOptions, load_bvh};
use sinew::kinematics::{Workspace, forward_kinematics};
use sinew::model::FrameId;
use sinew::model::config::ConfigError;
use std::path::Path;

#[test]
fn joint_values_round_trip_by_name_and_as_a_list() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/bvh/games105_walk60.bvh");
    let bvh = load_bvh(&path, &BvhOptions::default()).unwrap();
    let m = &bvh.model;
    let q0 = bvh.clip.frames[40].clone();
    let values = m.joint_values(&q0).unwrap();
    // A free root (7 values), ball joints (4 values each).
    assert_eq!(values[0].1.len(), 7);
    assert!(values[1..].iter().all(|(_, v)| v.len() == 4));
    let mut by_name = m.neutral();
    m.set_joint_values(&mut by_name, &values).unwrap();
    let flat: Vec<f64> = values.iter().flat_map(|(_, v)| v.iter().copied()).collect();
    let from_list = m.config_from_list(&flat).unwrap();
    let (mut w0, mut w1) = (Workspace::new(m), Workspace::new(m));
    forward_kinematics(m, &q0, &mut w0).unwrap();
    for q in [&by_name, &from_list] {
        forward_kinematics(m, q, &mut w1).unwrap();
        for f in 0..m.frames().len() {
            let (a, b) = (
                w0.frame_pose(m, FrameId(f)).unwrap(),
                w1.frame_pose(m, FrameId(f)).unwrap(),
            );
            assert!((a.translation.vector - b.translation.vector).norm() < 1e-12);
            assert!(a.rotation.angle_to(&b.rotation) < 1e-9);
        }
    }
    // Bad input names the joint (or the expected count).
    let mut q = m.neutral();
    let bad = [("lHip".to_string(), vec![1.0, 0.0, 0.0])];
    assert!(matches!(
        m.set_joint_values(&mut q, &bad),
        Err(ConfigError::Arity {
            expected: 4,
            found: 3,
            ..
        })
    ));
    let bad = [("lHipp".to_string(), vec![1.0, 0.0, 0.0, 0.0])];
    match m.set_joint_values(&mut q, &bad) {
        Err(ConfigError::UnknownJoint { near, .. }) => assert!(near.contains(&"lHip".to_string())),
        other => panic!("{other:?}"),
    }
    let bad = [("lHip".to_string(), vec![f64::NAN, 0.0, 0.0, 0.0])];
    assert!(matches!(
        m.set_joint_values(&mut q, &bad),
        Err(ConfigError::NotFiniteValue { index: 0, .. })
    ));
    assert!(matches!(
        m.config_from_list(&flat[1..]),
        Err(ConfigError::ListLength { expected: 83, .. })
    ));
}
