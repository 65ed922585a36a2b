//! The settling pass: where the pelvis lagged its target in the first pass, the lag is spread
//! over a window and the clip solved again from there, so the pelvis' catch-up when a foot lets
//! go is smaller, and no hard guarantee is given up for it. Checked with the pelvis poses
//! recomputed by forward kinematics of the returned configurations, against the plan's own
//! targets.

use nalgebra::{Isometry3, Vector3};
use sinew::humanoid::HumanoidMap;
use sinew::io::bvh::{BvhOptions, load_bvh};
use sinew::kinematics::{Workspace, forward_kinematics};
use sinew::retarget::{KeyBody, RetargetOptions, Retargeted, Source, Target, retarget};
use std::path::Path;

fn g1() -> Target {
    Target::from_urdf(sinew::io::builtin::builtin("g1").unwrap().text, None).unwrap()
}

fn run(name: &str, t: &Target, settle: f64) -> Retargeted {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/bvh")
        .join(name);
    let bvh = load_bvh(&path, &BvhOptions::default()).unwrap();
    let map = HumanoidMap::detect(&bvh.model).unwrap();
    let opts = RetargetOptions {
        settle,
        ..RetargetOptions::default()
    };
    let src = Source {
        model: &bvh.model,
        clip: &bvh.clip,
        map: &map,
    };
    retarget(src, t, &opts).unwrap()
}

/// The pelvis' lag behind the plan's target on every frame: position, and the angle between
/// the orientations.
fn lag(t: &Target, r: &Retargeted) -> Vec<(Vector3<f64>, f64)> {
    let m = &t.model;
    let mut ws = Workspace::new(m);
    let pelvis = t.map.get(KeyBody::Pelvis).unwrap();
    r.frames
        .iter()
        .zip(&r.plan.pelvis)
        .map(|(q, target): (_, &Isometry3<f64>)| {
            forward_kinematics(m, q, &mut ws).unwrap();
            let x = ws.frame_pose(m, pelvis).unwrap();
            (
                x.translation.vector - target.translation.vector,
                x.rotation.angle_to(&target.rotation),
            )
        })
        .collect()
}

/// The largest change of the lag from one frame to the next: the pelvis' catch-up.
fn largest_catch_up(lag: &[(Vector3<f64>, f64)]) -> (f64, usize) {
    (1..lag.len())
        .map(|f| ((lag[f].0 - lag[f - 1].0).norm(), f))
        .fold((0.0, 0), |a, b| if b.0 > a.0 { b } else { a })
}

#[test]
fn settling_shrinks_the_pelvis_catch_up_and_keeps_every_guarantee() {
    let t = g1();
    // The two 120 fps CMU clips pop (wide stances the G1's ankles cannot hold flat); the walk
    // lags little.
    for (name, pops) in [
        ("cmu_131_03.bvh", true),
        ("cmu_131_01.bvh", true),
        ("games105_walk60.bvh", false),
    ] {
        let first = run(name, &t, 0.0);
        let settled = run(name, &t, 0.15);
        let (l1, l2) = (lag(&t, &first), lag(&t, &settled));
        let (c1, f1) = largest_catch_up(&l1);
        let (c2, f2) = largest_catch_up(&l2);
        println!(
            "{name}: largest catch-up {:.1} mm (frame {f1}) -> {:.1} mm (frame {f2})",
            c1 * 1e3,
            c2 * 1e3
        );
        // The second pass is kept only when its catch-up is smaller: on the clips that pop it
        // must be kept, and nowhere may the catch-up grow.
        if pops {
            assert!(
                c2 < c1,
                "{name}: catch-up {c2} m, not below the first pass' {c1} m"
            );
            assert!(settled.report.settled_frames > 0, "{name}");
        } else {
            assert!(
                c2 <= c1,
                "{name}: catch-up {c2} m, above the first pass' {c1} m"
            );
        }
        // Every hard guarantee still holds on the settled frames.
        let rep = &settled.report;
        assert_eq!(rep.limit_violations, 0, "{name}");
        assert_eq!(rep.velocity_violations, 0, "{name}");
        assert_eq!(rep.ground_penetration_mm, 0.0, "{name}");
        assert!(rep.min_capsule_distance.unwrap() >= 0.0, "{name}");
        // Planted feet: no more than the first pass' slide, or half the 1 mm bound.
        let bound = first.report.foot_slide_max_mm.max(0.5);
        assert!(
            rep.foot_slide_max_mm <= bound,
            "{name}: slide {} mm > {bound} mm",
            rep.foot_slide_max_mm
        );
        assert!(settled.frames.iter().flatten().all(|x| x.is_finite()));
    }
}
