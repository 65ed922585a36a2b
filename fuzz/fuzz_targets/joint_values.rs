//! Any bytes, read as (lossy) UTF-8, to the joint values reader (`sinew solve --from FILE.json`:
//! `sinew::io::joint_values::parse_joint_values`), then set on the built-in humanoid and on the
//! Panda (`Model::set_joint_values`) and clamped to the limits as the CLI does. Whatever is
//! accepted must give a finite configuration with finite forward kinematics; errors have a
//! message.
#![no_main]

use libfuzzer_sys::fuzz_target;
use sinew::io::joint_values::parse_joint_values;
use sinew::io::urdf::{UrdfOptions, parse_urdf};
use sinew::model::Model;
use std::sync::LazyLock;

#[path = "common.rs"]
mod common;

static PANDA: LazyLock<Model> = LazyLock::new(|| {
    parse_urdf(
        include_str!("../../data/urdf/franka_panda.urdf"),
        &UrdfOptions::default(),
    )
    .expect("the Panda loads")
    .model
});

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let values = match parse_joint_values(&text) {
        Ok(v) => v,
        Err(e) => {
            assert!(!e.to_string().is_empty());
            return;
        }
    };
    for m in [&common::HUMANOID.model, &*PANDA] {
        let mut q = m.neutral();
        match m.set_joint_values(&mut q, &values) {
            Ok(()) => {
                m.clamp_joints_reporting(&mut q).unwrap();
                common::assert_finite_fk(m, &q);
                // What was set reads back as joint values of the same joints.
                let back = m.joint_values(&q).unwrap();
                assert_eq!(back.len(), m.joint_values(&m.neutral()).unwrap().len());
            }
            Err(e) => assert!(!e.to_string().is_empty()),
        }
    }
});
