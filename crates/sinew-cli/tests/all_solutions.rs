//! `sinew solve --all-solutions` and `sinew bench analytic`: every listed solution, set on the
//! model read here from data/urdf and moved by the library's generic forward kinematics,
//! reaches the goal; the counts, flags and refusals say what they say.

use serde_json::Value;
use sinew::io::urdf::{UrdfOptions, load_urdf};
use sinew::kinematics::{Workspace, forward_kinematics};
use sinew::math::{Quat, Vec3};
use sinew::model::Model;
use std::process::Output;

mod common;
use common::{repo, sinew};

fn json_of(o: &Output) -> Value {
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.code() == Some(0), "stderr: {err}");
    serde_json::from_slice(&o.stdout).expect("one JSON object")
}

fn model(file: &str) -> Model {
    load_urdf(
        &repo().join("data/urdf").join(file),
        &UrdfOptions::default(),
    )
    .unwrap()
    .model
}

/// Asserts that every solution's joint values put `frame` at the pose (p, wxyz).
fn check(model: &Model, frame: &str, p: [f64; 3], wxyz: [f64; 4], j: &Value) -> usize {
    let f = model.frame(frame).unwrap();
    let target_r = Quat::new_normalize(nalgebra::Quaternion::new(
        wxyz[0], wxyz[1], wxyz[2], wxyz[3],
    ));
    let mut ws = Workspace::new(model);
    let sols = j["solutions"].as_array().unwrap();
    assert_eq!(sols.len() as u64, j["count"].as_u64().unwrap());
    for s in sols {
        let values: Vec<(String, Vec<f64>)> = s["joint_values"]
            .as_object()
            .unwrap()
            .iter()
            .map(|(k, v)| {
                let v = v
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_f64().unwrap())
                    .collect();
                (k.clone(), v)
            })
            .collect();
        let mut q = model.neutral();
        model.set_joint_values(&mut q, &values).unwrap();
        forward_kinematics(model, &q, &mut ws).unwrap();
        let x = ws.frame_pose(model, f).unwrap();
        let dp = (x.translation.vector - Vec3::from(p)).norm();
        let da = x.rotation.angle_to(&target_r);
        // The JSON prints shortest round-trip decimals: the values are exact.
        assert!(dp < 1e-10 && da < 1e-10, "{s}: {dp:e} m, {da:e} rad");
        assert_eq!(
            s["within_limits"].as_bool().unwrap(),
            model.within_limits(&q, 0.0).unwrap(),
            "{s}"
        );
    }
    sols.len()
}

#[test]
fn ur5_lists_every_solution_and_each_reaches_the_goal() {
    let o = sinew(&[
        "solve",
        "ur5",
        "--goal",
        "tool0=0.3,0.2,0.4",
        "--orient",
        "tool0=0,1,0,0",
        "--all-solutions",
        "--json",
    ]);
    let j = json_of(&o);
    assert_eq!(j["method"], "closed-form");
    assert_eq!(j["status"], "converged");
    let n = check(
        &model("ur5.urdf"),
        "tool0",
        [0.3, 0.2, 0.4],
        [0.0, 1.0, 0.0, 0.0],
        &j,
    );
    assert!((1..=8).contains(&n));
    // The human report says the same count.
    let o = sinew(&[
        "solve",
        "ur5",
        "--goal",
        "tool0=0.3,0.2,0.4",
        "--orient",
        "tool0=0,1,0,0",
        "--all-solutions",
    ]);
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(text.contains(&format!("solutions   {n} (")), "{text}");
}

#[test]
fn a_pose_out_of_reach_is_unreachable_with_no_solution() {
    let o = sinew(&[
        "solve",
        "ur5",
        "--goal",
        "tool0=3,0,0.4",
        "--orient",
        "tool0=0,1,0,0",
        "--all-solutions",
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(3));
    let j: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j["status"], "unreachable");
    assert_eq!(j["count"], 0);
}

#[test]
fn panda_with_a_held_joint_and_swept() {
    let (p, r) = ([0.4, 0.1, 0.5], [0.0, 1.0, 0.0, 0.0]);
    let args = |extra: &[&str]| {
        let mut a = vec![
            "solve",
            "panda",
            "--goal",
            "panda_link8=0.4,0.1,0.5",
            "--orient",
            "panda_link8=0,1,0,0",
            "--all-solutions",
            "--json",
        ];
        a.extend_from_slice(extra);
        a.into_iter().map(String::from).collect::<Vec<_>>()
    };
    let run = |extra: &[&str]| {
        let a = args(extra);
        json_of(&sinew(&a.iter().map(String::as_str).collect::<Vec<_>>()))
    };
    let m = model("franka_panda.urdf");
    let held = run(&["--free", "panda_joint7=0.3"]);
    assert_eq!(held["free"]["joint"], "panda_joint7");
    check(&m, "panda_link8", p, r, &held);
    for s in held["solutions"].as_array().unwrap() {
        assert_eq!(s["joint_values"]["panda_joint7"][0].as_f64().unwrap(), 0.3);
    }
    let swept = run(&["--free", "panda_joint7"]);
    assert_eq!(swept["free"]["steps"], 72);
    let n = check(&m, "panda_link8", p, r, &swept);
    assert!(n > 0);
    assert!(
        swept["solutions"]
            .as_array()
            .unwrap()
            .iter()
            .all(|s| s["within_limits"] == true)
    );
    // A joint whose holding leaves no solved geometry, and a 6-joint arm with --free.
    let o = sinew(
        &args(&["--free", "panda_joint1=0.3"])
            .iter()
            .map(String::as_str)
            .collect::<Vec<_>>(),
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no closed form"));
    let o = sinew(&[
        "solve",
        "ur5",
        "--goal",
        "tool0=0.3,0.2,0.4",
        "--orient",
        "tool0=0,1,0,0",
        "--all-solutions",
        "--free",
        "elbow_joint=0.1",
    ]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn all_solutions_needs_one_pose_goal_on_a_solved_arm() {
    // A position goal alone.
    let o = sinew(&[
        "solve",
        "ur5",
        "--goal",
        "tool0=0.3,0.2,0.4",
        "--all-solutions",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("pose goal"));
    // A character: not a chain of revolute joints.
    let o = sinew(&[
        "solve",
        "humanoid",
        "--goal",
        "lWrist_end=0.5,0.75,0.5",
        "--orient",
        "lWrist_end=1,0,0,0",
        "--all-solutions",
    ]);
    assert_eq!(o.status.code(), Some(2));
    // With a solver option.
    let o = sinew(&[
        "solve",
        "ur5",
        "--goal",
        "tool0=0.3,0.2,0.4",
        "--orient",
        "tool0=0,1,0,0",
        "--all-solutions",
        "--method",
        "lm",
    ]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn bench_analytic_reports_counts_times_and_checks() {
    let j = json_of(&sinew(&[
        "bench", "analytic", "ur5", "--repeat", "2", "--json",
    ]));
    assert_eq!(j["targets"], 1000);
    assert_eq!(j["bad_solutions"], 0);
    // The set was made by forward kinematics: every target is reached, its own configuration
    // among the solutions.
    assert_eq!(j["reached_pct"], 100.0);
    assert_eq!(j["target_configuration_found_pct"], 100.0);
    let mean = j["solutions_mean"].as_f64().unwrap();
    assert!((1.0..=8.0).contains(&mean));
    let hist: u64 = j["solutions_histogram"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_u64().unwrap())
        .sum();
    assert_eq!(hist, 1000);
    assert!(j["median_us"].as_f64().unwrap() > 0.0);
    let j = json_of(&sinew(&[
        "bench", "analytic", "iiwa", "--repeat", "1", "--json",
    ]));
    assert_eq!(j["bad_solutions"], 0);
    assert_eq!(j["target_configuration_found_pct"], 100.0);
    // A held value: the set's targets mostly need another, so fewer are reached, none wrongly.
    let j = json_of(&sinew(&[
        "bench",
        "analytic",
        "iiwa",
        "--free",
        "lbr_iiwa_joint_3=0.5",
        "--repeat",
        "1",
        "--json",
    ]));
    assert_eq!(j["bad_solutions"], 0);
    assert_eq!(j["free"], "lbr_iiwa_joint_3");
}
