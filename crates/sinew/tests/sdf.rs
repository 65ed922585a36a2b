//! The SDF reader: Cassie's tree and loops, a solve that keeps them closed (checked by forward
//! kinematics), and poses relative to frames, axes and joint kinds against closed forms.

use sinew::io::sdf::{SdfLoad, SdfOptions, load_sdf, parse_sdf};
use sinew::kinematics::{Workspace, forward_kinematics};
use sinew::math::{Iso3, Real, Vec3};
use sinew::model::{JointKind, Model};
use sinew::solver::{Problem, SolveOptions, Solver, Status};
use sinew::task::ClosureKind;
use sinew::task::goal::{Goal, Target};
use std::path::PathBuf;

fn cassie() -> SdfLoad {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/sdf/cassie_v2.sdf");
    load_sdf(&p, &SdfOptions::default()).unwrap()
}

/// The world pose of frame `name` at configuration `q`.
fn pose(m: &Model, q: &[Real], name: &str) -> Iso3 {
    let mut ws = Workspace::new(m);
    forward_kinematics(m, q, &mut ws).unwrap();
    ws.frame_pose(m, m.frame(name).unwrap()).unwrap()
}

#[test]
fn cassie_has_its_tree_and_four_loops() {
    let load = cassie();
    let m = &load.model;
    // 26 joints for 23 links: a tree of 22 revolute joints, and 4 ball joints closing loops.
    assert_eq!(m.joints().len(), 22);
    assert!(
        m.joints()
            .iter()
            .all(|j| matches!(j.kind, JointKind::Revolute { .. }))
    );
    let names: Vec<&str> = load.closures.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "left-pitch-rod-joint",
            "right-pitch-rod-joint",
            "right-plantar-foot-joint",
            "left-plantar-foot-joint"
        ]
    );
    assert!(load.closures.iter().all(|c| c.kind == ClosureKind::Point));
    // Every link is a frame where the file places it (SDF 1.6: link poses in the model frame).
    let q = m.neutral();
    let foot = pose(m, &q, "left-foot");
    assert!((foot.translation.vector - Vec3::new(-0.29886, 0.1305, -0.0045361)).norm() < 1e-12);
    // Each loop holds where the file's pose has it.
    let ws = {
        let mut ws = Workspace::new(m);
        forward_kinematics(m, &q, &mut ws).unwrap();
        ws
    };
    for c in &load.closures {
        assert!(c.error(m, &ws).unwrap().distance < 1e-12, "{}", c.name);
    }
}

#[test]
fn a_solve_with_the_loops_places_the_foot_and_keeps_them_closed() {
    let load = cassie();
    let m = &load.model;
    let base = m.frame("pelvis").unwrap();
    let foot = m.frame("left-foot").unwrap();
    let rest = m.neutral();
    // The points each loop holds, from forward kinematics at rest (the file's pose).
    let held: Vec<(Vec3, &str, &str)> = load
        .closures
        .iter()
        .map(|c| {
            let (a, b) = (c.name.as_str(), c.bodies[1].as_str());
            let local = pose(m, &rest, b).inverse() * pose(m, &rest, a);
            (local.translation.vector, a, b)
        })
        .collect();
    let target = pose(m, &rest, "left-foot").translation.vector + Vec3::new(0.1, 0.0, 0.1);
    let mut problem = Problem::new(
        m,
        base,
        vec![Goal::new(foot, Target::Position(target))],
        SolveOptions::default(),
    )
    .unwrap();
    problem.add_closures(m, &load.closures).unwrap();
    let mut q = m.neutral();
    let mut ws = Workspace::new(m);
    let report = sinew::solver::Differential::lm()
        .solve(m, &problem, &mut ws, &mut q)
        .unwrap();
    assert_eq!(report.status, Status::Converged);
    let reached = pose(m, &q, "left-foot").translation.vector;
    assert!((reached - target).norm() <= SolveOptions::default().position_tolerance);
    for (p, a, b) in held {
        let there = pose(m, &q, b) * nalgebra::Point3::from(p);
        let e = (pose(m, &q, a).translation.vector - there.coords).norm();
        assert!(e < 1e-6, "loop {a}: {e:e} m");
    }
}

const FRAMES: &str = r#"<sdf version="1.7"><model name="m">
  <frame name="mount" attached_to="base"><pose relative_to="base">0 0 1 0 0 1.5707963267948966</pose></frame>
  <link name="base"><pose>1 0 0 0 0 0</pose></link>
  <link name="arm"><pose relative_to="mount">1 0 0 0 0 0</pose></link>
  <joint name="hinge" type="revolute"><parent>base</parent><child>arm</child>
    <pose relative_to="mount"/>
    <axis><xyz expressed_in="__model__">1 0 0</xyz><limit><lower>-1</lower><upper>2</upper></limit></axis></joint>
  <link name="tip"><pose relative_to="arm">0 0 0.5 0 0 0</pose></link>
  <joint name="wrist" type="universal"><parent>arm</parent><child>tip</child>
    <axis><xyz>1 0 0</xyz></axis><axis2><xyz>0 1 0</xyz></axis2></joint>
  <link name="rod"><pose relative_to="tip">0 0 0.5 0 0 0</pose></link>
  <joint name="rod_fix" type="fixed"><parent>tip</parent><child>rod</child></joint>
  <joint name="rod_back" type="revolute"><parent>base</parent><child>rod</child><axis><xyz>0 0 1</xyz></axis></joint>
  <joint name="weld_back" type="fixed"><parent>arm</parent><child>tip</child></joint>
</model></sdf>"#;

#[test]
fn poses_relative_to_frames_axes_and_joint_kinds() {
    let load = parse_sdf(FRAMES, &SdfOptions::default()).unwrap();
    let m = &load.model;
    let q = m.neutral();
    // mount: 1 up from base (at x = 1), turned 90° about z; arm 1 along mount's x = world y.
    let arm = pose(m, &q, "arm").translation.vector;
    assert!((arm - Vec3::new(1.0, 1.0, 1.0)).norm() < 1e-12, "{arm}");
    assert!((pose(m, &q, "mount").translation.vector - Vec3::new(1.0, 0.0, 1.0)).norm() < 1e-12);
    // The hinge's axis is the model's x, whatever the joint frame's turn.
    let hinge = m.joint(m.joint_id("hinge").unwrap()).unwrap();
    let JointKind::Revolute { axis } = &hinge.kind else {
        panic!("hinge is revolute");
    };
    let world_axis = pose(m, &q, "hinge").rotation * axis.into_inner();
    assert!((world_axis - Vec3::x()).norm() < 1e-12, "{world_axis}");
    // Turning it by 90° turns the tip, at (1, 1, 1.5), about the x axis through the mount at
    // (1, 0, 1): to (1, -0.5, 2).
    let mut q2 = q.clone();
    q2[hinge.q_index] = std::f64::consts::FRAC_PI_2;
    let tip = pose(m, &q2, "tip").translation.vector;
    assert!((tip - Vec3::new(1.0, -0.5, 2.0)).norm() < 1e-12, "{tip}");
    // A universal joint is two revolute joints.
    assert!(m.joint_id("wrist").is_ok() && m.joint_id("wrist_axis2").is_ok());
    // Loops: a revolute joint closes an axis (two points), a fixed joint a pose.
    let kinds: Vec<(&str, ClosureKind, usize)> = load
        .closures
        .iter()
        .map(|c| (c.name.as_str(), c.kind, c.parts.len()))
        .collect();
    assert_eq!(
        kinds,
        [
            ("rod_back", ClosureKind::Axis, 2),
            ("weld_back", ClosureKind::Weld, 1)
        ]
    );
    // Each holds at rest and not once the wrist turns.
    let mut ws = Workspace::new(m);
    forward_kinematics(m, &q, &mut ws).unwrap();
    for c in &load.closures {
        let e = c.error(m, &ws).unwrap();
        assert!(e.distance < 1e-12 && e.angle < 1e-12, "{}: {e:?}", c.name);
    }
    let mut q3 = q.clone();
    q3[m.joint(m.joint_id("wrist").unwrap()).unwrap().q_index] = 0.2;
    forward_kinematics(m, &q3, &mut ws).unwrap();
    assert!(load.closures[1].error(m, &ws).unwrap().angle > 0.19);
}
