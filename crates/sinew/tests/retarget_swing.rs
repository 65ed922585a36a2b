//! A swinging foot's turn gives way to the pelvis: a swing-foot target turned beyond what the
//! ankle's limits allow must leave the pelvis where the same clip without the turn puts it,
//! while a planted foot still holds its pose. Checked with the robot's poses recomputed by the
//! library's forward kinematics of the returned configurations and the plan's own targets.

use nalgebra::{Unit, UnitQuaternion, Vector3};
use sinew::humanoid::{HumanoidMap, Side};
use sinew::io::bvh::{BvhOptions, load_bvh};
use sinew::kinematics::{Workspace, forward_kinematics};
use sinew::retarget::mapping::BodyMap;
use sinew::retarget::plan::Plan;
use sinew::retarget::solve::FrameSolver;
use sinew::retarget::{KeyBody, RetargetOptions, Target};
use std::path::Path;

fn g1() -> Target {
    Target::from_urdf(sinew::io::builtin::builtin("g1").unwrap().text, None).unwrap()
}

/// Pelvis and ankle poses of every frame.
fn poses(t: &Target, frames: &[Vec<f64>]) -> Vec<[nalgebra::Isometry3<f64>; 3]> {
    let m = &t.model;
    let mut ws = Workspace::new(m);
    let f = |k| t.map.get(k).unwrap();
    frames
        .iter()
        .map(|q| {
            forward_kinematics(m, q, &mut ws).unwrap();
            [
                ws.frame_pose(m, f(KeyBody::Pelvis)).unwrap(),
                ws.frame_pose(m, f(KeyBody::Ankle(Side::Left))).unwrap(),
                ws.frame_pose(m, f(KeyBody::Ankle(Side::Right))).unwrap(),
            ]
        })
        .collect()
}

const ROLL: f64 = 0.8;

#[test]
fn a_swing_foot_turned_past_the_ankle_limits_does_not_tilt_the_pelvis() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/bvh/games105_walk60.bvh");
    let bvh = load_bvh(&path, &BvhOptions::default()).unwrap();
    let hm = HumanoidMap::detect(&bvh.model).unwrap();
    let src = BodyMap::from_humanoid(&bvh.model, &hm).unwrap();
    let t = g1();
    let opts = RetargetOptions::default();
    let plan = Plan::new(&bvh.model, &hm, &src, &bvh.clip, &t, &opts).unwrap();
    let fps = 1.0 / bvh.clip.frame_time;
    // The same plan with every mid-swing foot target (hold 0) rolled by ROLL about the pelvis'
    // forward axis: beyond the G1's ankle roll range (±0.26 rad).
    let mut turned = plan.clone();
    let mut swing_frames = 0;
    for s in 0..2 {
        for f in 0..plan.n {
            if plan.hold[s][f] == 0.0 {
                let forward = plan.pelvis[f].rotation * Vector3::x();
                let r = UnitQuaternion::from_axis_angle(&Unit::new_normalize(forward), ROLL);
                let x = &mut turned.feet[s][f];
                x.rotation = r * x.rotation;
                swing_frames += 1;
            }
        }
    }
    assert!(swing_frames > 20, "{swing_frames} mid-swing frames");
    let run = |p: &Plan| FrameSolver::new(&t, p, &opts, fps).unwrap().run(p).unwrap();
    let (a, b) = (poses(&t, &run(&plan)), poses(&t, &run(&turned)));
    let mut worst_tilt: f64 = 0.0;
    let mut worst_slide: f64 = 0.0;
    for f in 0..plan.n {
        worst_tilt = worst_tilt.max(a[f][0].rotation.angle_to(&b[f][0].rotation));
        for s in 0..2 {
            if plan.planted[s][f] {
                let d = b[f][1 + s].translation.vector - turned.feet[s][f].translation.vector;
                worst_slide = worst_slide.max(d.norm());
            }
        }
    }
    // The ankle's roll range, as the URDF gives it (independent of the model loaded).
    let urdf = urdf_rs::read_from_string(sinew::io::builtin::builtin("g1").unwrap().text).unwrap();
    let roll = urdf
        .joints
        .iter()
        .filter(|j| j.name.ends_with("ankle_roll_joint"))
        .map(|j| j.limit.upper.abs().max(j.limit.lower.abs()))
        .fold(0.0, f64::max);
    assert!(roll > 0.0 && roll < ROLL);
    // The turn beyond the ankle's range is a conflict between the swing foot's orientation and
    // the pelvis'. With weights w_foot and w_pelvis the least-squares split leaves the pelvis
    // at most w_foot² / (w_foot² + w_pelvis²) of it; a swing foot that weighs no more than the
    // pelvis gives it at most half (other joints take some too).
    let bound = 0.5 * (ROLL - roll);
    println!(
        "worst pelvis tilt {worst_tilt:.4} rad (bound {bound:.3}), worst planted-foot miss \
         {worst_slide:.5} m"
    );
    assert!(
        worst_tilt <= bound,
        "the turned swing foot tilted the pelvis by {worst_tilt} rad (bound {bound})"
    );
    assert!(
        worst_slide < 1e-3,
        "a planted foot missed its target by {worst_slide} m"
    );
}
