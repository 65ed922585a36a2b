//! Contact detection on clips made to skate: the root's horizontal motion scaled by 1.25 and
//! 1.5 (so every planted foot slides), built here from the clips in data/bvh. The detector must
//! find the original clip's contacts (within 10 % of the contact frames), and `lock_feet` must
//! then hold each foot to less than 1 mm of slide per contact frame, measured by forward
//! kinematics of the edited frames.

use sinew::humanoid::HumanoidMap;
use sinew::io::bvh::{BvhOptions, Clip, load_bvh};
use sinew::math::{Real, Vec3};
use sinew::model::{JointKind, Model};
use sinew::motion::contacts::{ContactParams, PointContacts, detect_contacts};
use sinew::motion::edit::{EditSpec, edit_clip};
use sinew::motion::{estimate_up, positions_of};
use std::collections::BTreeSet;
use std::path::Path;

fn load(name: &str) -> (Model, HumanoidMap, Clip) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/bvh")
        .join(name);
    let bvh = load_bvh(&path, &BvhOptions::default()).unwrap();
    let map = HumanoidMap::detect(&bvh.model).unwrap();
    (bvh.model, map, bvh.clip)
}

/// The clip with the root's horizontal displacement from the first frame scaled by `s`.
fn skating(model: &Model, clip: &Clip, up: &Vec3, s: Real) -> Clip {
    let root = model
        .joints()
        .iter()
        .find(|j| j.parent.is_none() && j.kind == JointKind::Free)
        .expect("a free root");
    let k = root.q_index;
    let p0 = Vec3::new(
        clip.frames[0][k],
        clip.frames[0][k + 1],
        clip.frames[0][k + 2],
    );
    let mut out = clip.clone();
    for q in &mut out.frames {
        let d = Vec3::new(q[k], q[k + 1], q[k + 2]) - p0;
        let v = up * up.dot(&d);
        let p = p0 + v + (d - v) * s;
        q[k..k + 3].copy_from_slice(p.as_slice());
    }
    out
}

/// The largest horizontal distance between the root's positions in two sets of frames.
fn root_moved(model: &Model, a: &[Vec<Real>], b: &[Vec<Real>], up: &Vec3) -> Real {
    let root = model.joints().iter().find(|j| j.parent.is_none()).unwrap();
    let k = root.q_index;
    a.iter()
        .zip(b)
        .map(|(x, y)| {
            let d = Vec3::new(x[k] - y[k], x[k + 1] - y[k + 1], x[k + 2] - y[k + 2]);
            (d - up * up.dot(&d)).norm()
        })
        .fold(0.0, Real::max)
}

/// (point index, frame) of every contact frame.
fn frames_of(c: &[PointContacts]) -> BTreeSet<(usize, usize)> {
    let mut s = BTreeSet::new();
    for (i, p) in c.iter().enumerate() {
        for r in &p.intervals {
            for f in r.clone() {
                s.insert((i, f));
            }
        }
    }
    s
}

/// Horizontal slide of each contact point from one contact frame to the next, over the
/// contacts given, measured by forward kinematics of `frames`: (mean, largest, samples).
fn slide(
    model: &Model,
    frames: &[Vec<Real>],
    c: &[PointContacts],
    up: &Vec3,
) -> (Real, Real, usize) {
    let ids: Vec<_> = c.iter().map(|p| p.frame).collect();
    let pos = positions_of(model, frames, &ids).unwrap();
    let (mut sum, mut max, mut n) = (0.0, 0.0 as Real, 0);
    for (i, p) in c.iter().enumerate() {
        for r in &p.intervals {
            for f in r.start + 1..r.end {
                let d = pos[i][f] - pos[i][f - 1];
                let h = (d - up * up.dot(&d)).norm();
                sum += h;
                max = max.max(h);
                n += 1;
            }
        }
    }
    (sum / n.max(1) as Real, max, n)
}

fn check(name: &str) {
    let (model, map, clip) = load(name);
    let up = estimate_up(&model, &map, &clip).unwrap();
    let params = ContactParams::default();
    let original = detect_contacts(&model, &map, &clip, &up, &params).unwrap();
    let reference = frames_of(&original);
    let count: usize = original.iter().map(|p| p.intervals.len()).sum();
    println!(
        "{name}: {count} contacts, {} contact frames",
        reference.len()
    );
    assert!(count >= 4, "{name}: the walk's own contacts");
    // On the clean clip the drift is about zero: absolute thresholds find the same contacts.
    let absolute = ContactParams {
        drift_gain: 0.0,
        ..params
    };
    let plain = detect_contacts(&model, &map, &clip, &up, &absolute).unwrap();
    for (a, b) in original.iter().zip(&plain) {
        println!(
            "  {:?} {:?}: {:?} / absolute {:?}",
            a.side, a.point, a.intervals, b.intervals
        );
        assert!(
            a.intervals.len().abs_diff(b.intervals.len()) <= 1,
            "{name}: {:?} {:?}: {:?} against the absolute thresholds' {:?}",
            a.side,
            a.point,
            a.intervals,
            b.intervals
        );
    }
    // Metres: the GAMES-105 clips are in metres.
    let mm = 1e-3;
    // The clean clip's feet barely slide: the hips are only lowered, never moved along the
    // ground.
    let spec = EditSpec {
        lock_feet: true,
        ..EditSpec::default()
    };
    let edit = edit_clip(&model, &map, &clip, &spec, &mut |_| {}).unwrap();
    assert!(root_moved(&model, &edit.frames, &clip.frames, &up) < 1e-9);
    for s in [1.25, 1.5] {
        let skated = skating(&model, &clip, &up, s);
        let found = detect_contacts(&model, &map, &skated, &up, &params).unwrap();
        let got = frames_of(&found);
        let differ = reference.symmetric_difference(&got).count();
        // Absolute thresholds lose most of them (the problem this detector solves).
        let lost = frames_of(&detect_contacts(&model, &map, &skated, &up, &absolute).unwrap());
        println!(
            "  x{s}: absolute thresholds find {} contact frames",
            lost.len()
        );
        assert!(
            lost.len() * 2 < reference.len(),
            "{name} x{s}: {}",
            lost.len()
        );
        let n: usize = found.iter().map(|p| p.intervals.len()).sum();
        let before = slide(&model, &skated.frames, &found, &up);
        println!(
            "  x{s}: {n} contacts, {} contact frames, {differ} differ; slide before {:.2} mm/frame (max {:.2})",
            got.len(),
            before.0 / mm,
            before.1 / mm
        );
        assert!(
            differ as Real <= 0.10 * reference.len() as Real,
            "{name} x{s}: {differ} of {} contact frames differ",
            reference.len()
        );
        let spec = EditSpec {
            lock_feet: true,
            ..EditSpec::default()
        };
        let edit = edit_clip(&model, &map, &skated, &spec, &mut |_| {}).unwrap();
        // The editor's contacts are the detector's on the clip it was given.
        assert_eq!(frames_of(&edit.contacts), got);
        let after = slide(&model, &edit.frames, &found, &up);
        // A skating clip's hips follow the planted feet along the ground.
        assert!(root_moved(&model, &edit.frames, &skated.frames, &up) > 0.01);
        println!(
            "       after --lock-feet: {:.4} mm/frame (max {:.4}) over {} frames",
            after.0 / mm,
            after.1 / mm,
            after.2
        );
        assert!(
            after.0 < mm,
            "{name} x{s}: slide {} mm per contact frame",
            after.0 / mm
        );
    }
}

#[test]
fn the_walks_contacts_are_found_when_the_root_skates() {
    check("games105_walk60.bvh");
}

#[test]
fn the_turning_walks_contacts_are_found_when_the_root_skates() {
    check("games105_walk_and_turn_right.bvh");
}
