//! Solution counts against an independent solver: `data/closed_form/ik_geo_counts.csv` holds,
//! for 400 fixed random configurations each of the UR5 (data/urdf/ur5.urdf), the ABB IRB 6640
//! and the KUKA KR 6 R700 (tests/closed_form_arms), the pose and the number of distinct exact
//! solutions the ik-geo package (PyPI ik-geo 1.0.3) finds; `bench/peers/ik_geo_counts.py` made
//! it. sinew's closed form must find as many for every pose, and the pose the script computed
//! must be the one sinew's own forward kinematics gives (the two read the same arm).

use sinew::io::urdf::{UrdfOptions, load_urdf, parse_urdf};
use sinew::kinematics::serial::SerialChain;
use sinew::kinematics::{Workspace, forward_kinematics};
use sinew::math::{Iso3, Quat, Real, Vec3};
use sinew::model::{Chain, Model};
use sinew::solver::closed_form::{ClosedForm, Solutions};
use std::path::Path;

mod closed_form_arms;
use closed_form_arms::{IRB6640_H, IRB6640_P, KR6_H, KR6_P, urdf_from_hp};

fn data(rel: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data")
        .join(rel)
}

fn arm(name: &str) -> (Model, &'static str, &'static str) {
    let opts = UrdfOptions::default();
    match name {
        "ur5" => (
            load_urdf(&data("urdf/ur5.urdf"), &opts).unwrap().model,
            "base_link",
            "tool0",
        ),
        "irb6640" => (
            parse_urdf(&urdf_from_hp(name, &IRB6640_H, &IRB6640_P, 6.3), &opts)
                .unwrap()
                .model,
            "base",
            "tool",
        ),
        "kr6" => (
            parse_urdf(&urdf_from_hp(name, &KR6_H, &KR6_P, 6.3), &opts)
                .unwrap()
                .model,
            "base",
            "tool",
        ),
        other => panic!("unknown arm {other} in the counts file"),
    }
}

#[test]
fn solution_counts_equal_ik_geo_on_the_recorded_poses() {
    let text = std::fs::read_to_string(data("closed_form/ik_geo_counts.csv")).unwrap();
    let mut rows = 0;
    let mut per_arm = std::collections::BTreeMap::new();
    let mut sols = Solutions::default();
    let mut current: Option<(String, Model, Chain, SerialChain, ClosedForm, Workspace)> = None;
    for line in text.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        assert_eq!(f.len(), 15, "{line}");
        let name = f[0];
        let v: Vec<Real> = f[1..14].iter().map(|x| x.parse().unwrap()).collect();
        let count: usize = f[14].parse().unwrap();
        if current.as_ref().map(|c| c.0.as_str()) != Some(name) {
            let (model, base, tip) = arm(name);
            let chain = Chain::by_name(&model, base, tip).unwrap();
            let serial = SerialChain::new(&model, &chain).unwrap();
            let ik = ClosedForm::new(&serial).unwrap();
            let ws = Workspace::new(&model);
            current = Some((name.to_string(), model, chain, serial, ik, ws));
        }
        let (_, model, chain, serial, ik, ws) = current.as_mut().unwrap();
        let mut q = vec![0.0; model.nq()];
        serial.scatter(&v[..6], &mut q).unwrap();
        forward_kinematics(model, &q, ws).unwrap();
        let pose = ws.frame_pose(model, chain.base).unwrap().inverse()
            * ws.frame_pose(model, chain.effector).unwrap();
        let recorded = Iso3::from_parts(
            Vec3::new(v[6], v[7], v[8]).into(),
            Quat::new_normalize(nalgebra::Quaternion::new(v[9], v[10], v[11], v[12])),
        );
        let dp = (pose.translation.vector - recorded.translation.vector).norm();
        let da = (pose.rotation.inverse() * recorded.rotation).angle();
        assert!(
            dp < 1e-12 && da < 1e-7,
            "{name}: the script's arm differs: {dp:e} m, {da:e} rad"
        );
        ik.solve(&pose, None, &mut sols).unwrap();
        assert_eq!(
            sols.len(),
            count,
            "{name} at {:?}: {:?}",
            &v[..6],
            sols.as_slice()
        );
        *per_arm.entry(name.to_string()).or_insert(0) += 1;
        rows += 1;
    }
    assert_eq!(rows, 1200, "{per_arm:?}");
    assert_eq!(per_arm.len(), 3);
}
