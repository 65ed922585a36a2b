//! The arm solver started from the closed form: on the benchmark target sets (data/bench, made
//! by forward kinematics of joint values within the limits), every target of the UR5, the Panda
//! and the iiwa is reached within the protocol's tolerances (checked by the model's generic
//! forward kinematics) with every joint within its limits; on the UR5, whose every target has
//! a closed-form solution within the limits, the solve needs no iteration at all.

use sinew::io::urdf::{UrdfOptions, load_urdf};
use sinew::kinematics::{Workspace, forward_kinematics};
use sinew::math::{Iso3, Quat, Real, Vec3};
use sinew::model::Chain;
use sinew::solver::Status;
use sinew::solver::arm::ArmIk;
use std::path::Path;

fn data(rel: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data")
        .join(rel)
}

/// (pose, start) of each row of a target file.
fn targets(file: &str, dof: usize) -> Vec<(Iso3, Vec<Real>)> {
    let text = std::fs::read_to_string(data(file)).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .unwrap()
        .split(',')
        .map(|s| s.trim().to_ascii_lowercase())
        .collect();
    let col = |c: &str| header.iter().position(|h| h == c).unwrap();
    lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let v: Vec<Real> = l.split(',').map(|x| x.trim().parse().unwrap()).collect();
            let pose = Iso3::from_parts(
                Vec3::new(v[col("px")], v[col("py")], v[col("pz")]).into(),
                Quat::new_normalize(nalgebra::Quaternion::new(
                    v[col("qw")],
                    v[col("qx")],
                    v[col("qy")],
                    v[col("qz")],
                )),
            );
            let start = (0..dof).map(|k| v[col(&format!("qstart{k}"))]).collect();
            (pose, start)
        })
        .collect()
}

fn run(urdf: &str, base: &str, tip: &str, csv: &str) -> (usize, usize, usize) {
    let model = load_urdf(&data(urdf), &UrdfOptions::default())
        .unwrap()
        .model;
    let chain = Chain::by_name(&model, base, tip).unwrap();
    let mut ik = ArmIk::new(&model, &chain).unwrap();
    // A generous budget: the test is about the outcome, not the time.
    ik.options.time_budget = std::time::Duration::from_millis(200);
    let n = ik.dof();
    let mut mid = vec![0.0; n];
    ik.mid_configuration(&mut mid).unwrap();
    let mut out = vec![0.0; n];
    let mut ws = Workspace::new(&model);
    let mut q = model.neutral();
    let (mut ok, mut no_iterations, mut total) = (0, 0, 0);
    for (pose, _) in targets(csv, n) {
        let r = ik.solve_seeded(&pose, &mid, &mut out).unwrap();
        let serial = ik.chain();
        serial.scatter(&out, &mut q).unwrap();
        forward_kinematics(&model, &q, &mut ws).unwrap();
        let x = ws.frame_pose(&model, chain.base).unwrap().inverse()
            * ws.frame_pose(&model, chain.effector).unwrap();
        let pe = (x.translation.vector - pose.translation.vector).norm();
        let oe = x.rotation.angle_to(&pose.rotation);
        let good = pe < 1e-5 && oe < 1e-4 && model.within_limits(&q, 0.0).unwrap();
        assert_eq!(good, r.status == Status::Converged, "{urdf}: {r:?}");
        ok += usize::from(good);
        no_iterations += usize::from(r.iterations == 0);
        total += 1;
    }
    (ok, no_iterations, total)
}

#[test]
fn ur5_targets_are_reached_from_the_closed_form_without_iterating() {
    let (ok, none, total) = run("urdf/ur5.urdf", "base_link", "tool0", "bench/ur5.csv");
    assert_eq!(total, 1000);
    assert_eq!(ok, total);
    assert_eq!(none, total);
}

#[test]
fn panda_and_iiwa_targets_are_all_reached_with_analytic_seeds() {
    for (urdf, base, tip, csv) in [
        (
            "urdf/franka_panda.urdf",
            "panda_link0",
            "panda_link8",
            "bench/panda.csv",
        ),
        (
            "urdf/kuka_iiwa14.urdf",
            "lbr_iiwa_link_0",
            "lbr_iiwa_link_7",
            "bench/iiwa.csv",
        ),
    ] {
        let (ok, none, total) = run(urdf, base, tip, csv);
        assert_eq!(total, 1000);
        assert_eq!(ok, total, "{urdf}");
        // Where a closed-form solution within the limits was found at a tried value of the held
        // joint, the solve needs no iteration; that happens.
        eprintln!("{urdf}: {none} of {total} without iterations");
        assert!(none > 0, "{urdf}: the closed form never served");
    }
}
