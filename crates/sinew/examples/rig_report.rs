//! Measures the rig and the clip editor on BVH clips and prints Markdown tables: foot skate before
//! and after foot locking, pin accuracy (the GAMES-105 relative hand pin), joint speed and
//! acceleration of clip and edit with the pops the edit added, knee and elbow bend sides, and the
//! moving-target tracking comparison of the solvers.
//!
//! ```text
//! cargo run --release -p sinew --example rig_report -- data/bvh ../shared/data/bvh
//! ```

use sinew::humanoid::HumanoidMap;
use sinew::io::bvh::{BvhOptions, load_bvh};
use sinew::math::Real;
use sinew::motion::edit::{EditSpec, PinSpec, PinTarget, edit_clip};
use sinew::motion::metrics::{edit_report, tracking_benchmark};
use std::path::{Path, PathBuf};

/// Pop margin [deg/s], as `sinew edit` uses.
const MARGIN: Real = 120.0;

fn clips(dirs: &[String]) -> Vec<PathBuf> {
    let mut seen = std::collections::BTreeSet::new();
    let mut out = Vec::new();
    for d in dirs {
        let Ok(rd) = std::fs::read_dir(d) else {
            eprintln!("skipping {d}: not a folder");
            continue;
        };
        let mut v: Vec<PathBuf> = rd
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e == "bvh"))
            .collect();
        v.sort();
        for p in v {
            // The same clip in two folders is measured once.
            if seen.insert(p.file_name().unwrap().to_owned()) {
                out.push(p);
            }
        }
    }
    out
}

fn cm(x: Real, unit: Option<Real>) -> String {
    match unit {
        Some(u) => format!("{:.3}", x * u * 100.0),
        None => format!("{x:.4} u"),
    }
}

fn main() {
    let dirs: Vec<String> = std::env::args().skip(1).collect();
    let dirs = if dirs.is_empty() {
        vec!["data/bvh".to_string()]
    } else {
        dirs
    };
    let files = clips(&dirs);
    println!("## Foot locking (`--lock-feet`)\n");
    println!(
        "| clip | layout | frames | fps | contact frames | skate mean before [cm] | max before | mean after [cm] | max after | largest joint speed clip / edit [°/frame] | largest accel clip / edit [°/frame²] | joints faster than the clip (+{MARGIN:.0}°/s) | wrong-way knee/elbow frames clip / edit | flips | hips lowered up to [cm] |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    let mut walks = Vec::new();
    for path in &files {
        let bvh = match load_bvh(path, &BvhOptions::default()) {
            Ok(b) => b,
            Err(e) => {
                eprintln!("{}: {e}", path.display());
                continue;
            }
        };
        let m = &bvh.model;
        let Ok(map) = HumanoidMap::detect(m) else {
            eprintln!("{}: no humanoid layout", path.display());
            continue;
        };
        let spec = EditSpec {
            lock_feet: true,
            ..EditSpec::default()
        };
        let e = edit_clip(m, &map, &bvh.clip, &spec, &mut |_| {}).unwrap();
        let r = edit_report(m, &map, &bvh.clip, &e, MARGIN.to_radians()).unwrap();
        let (wo, we): (usize, usize) = r
            .bends
            .iter()
            .fold((0, 0), |a, b| (a.0 + b.1.wrong_side, a.1 + b.2.wrong_side));
        let flips: usize = r.bends.iter().map(|b| b.2.flips).sum();
        let pops = if r.pops.is_empty() {
            "none".to_string()
        } else {
            r.pops
                .iter()
                .map(|(j, ed, o)| format!("{j} {:.2} vs {:.2}", ed.to_degrees(), o.to_degrees()))
                .collect::<Vec<_>>()
                .join(", ")
        };
        println!(
            "| {} | {} | {} | {:.0} | {} | {} | {} | {} | {} | {:.2} / {:.2} | {:.2} / {:.2} | {} | {wo} / {we} | {flips} | {} |",
            path.file_name().unwrap().to_string_lossy(),
            map.layout(),
            r.frames,
            1.0 / r.frame_time,
            r.skate_after.samples,
            cm(r.skate_before.mean, r.unit_m),
            cm(r.skate_before.max, r.unit_m),
            cm(r.skate_after.mean, r.unit_m),
            cm(r.skate_after.max, r.unit_m),
            r.original.speed.to_degrees(),
            r.edited.speed.to_degrees(),
            r.original.accel.to_degrees(),
            r.edited.accel.to_degrees(),
            pops,
            cm(r.max_hips_offset, r.unit_m),
        );
        if map.layout() == "G105" && bvh.clip.len() > 100 {
            walks.push(path.clone());
        }
    }

    println!(
        "\n## GAMES-105 lab task: left hand held 0.25 m left, 0.35 m ahead of the hips at 1.0 m height, feet locked\n"
    );
    println!(
        "| clip | pinned frames | pin error mean [mm] | max [mm] | largest joint speed clip / edit [°/frame] | skate after mean [cm] |"
    );
    println!("|---|---|---|---|---|---|");
    for path in &walks {
        let bvh = load_bvh(path, &BvhOptions::default()).unwrap();
        let m = &bvh.model;
        let map = HumanoidMap::detect(m).unwrap();
        let spec = EditSpec {
            lock_feet: true,
            pins: vec![PinSpec {
                joint: "lWrist".into(),
                target: PinTarget::Relative {
                    dx: 0.25,
                    dz: 0.35,
                    height: 1.0,
                },
                frames: None,
            }],
            ..EditSpec::default()
        };
        let e = edit_clip(m, &map, &bvh.clip, &spec, &mut |_| {}).unwrap();
        let r = edit_report(m, &map, &bvh.clip, &e, MARGIN.to_radians()).unwrap();
        let (_, n, mean, max) = &r.pins[0];
        println!(
            "| {} | {n} | {:.2e} | {:.2e} | {:.2} / {:.2} | {} |",
            path.file_name().unwrap().to_string_lossy(),
            mean * 1000.0,
            max * 1000.0,
            r.original.speed.to_degrees(),
            r.edited.speed.to_degrees(),
            cm(r.skate_after.mean, r.unit_m)
        );
    }

    println!("\n## Moving hand target, 600 frames, solved frame by frame from the previous pose\n");
    for rel in ["games105_walk60.bvh", "cmu_131_01.bvh"] {
        let Some(path) = files
            .iter()
            .find(|p| p.file_name().is_some_and(|n| n == rel))
        else {
            continue;
        };
        let bvh = load_bvh(Path::new(path), &BvhOptions::default()).unwrap();
        let rows = tracking_benchmark(&bvh.model, 600).unwrap();
        let unit = HumanoidMap::detect(&bvh.model).unwrap().length_unit();
        println!(
            "{rel} (rest pose; chain chest → left wrist for CCD/FABRIK/DLS/LM, the two-bone arm for the rig):\n"
        );
        println!(
            "| method | max joint change [°/frame] | max accel [°/frame²] | max jerk [°/frame³] | error on reachable frames mean / max [mm] | reachable frames | elbow bent backward [frames] / flips | median time [µs] |"
        );
        println!("|---|---|---|---|---|---|---|---|");
        for r in rows {
            let mm = |x: Real| unit.map_or(x, |u| x * u * 1000.0);
            println!(
                "| {} | {:.2} | {:.2} | {:.2} | {:.3} / {:.3} | {} | {} / {} | {:.1} |",
                r.method,
                r.max_step.to_degrees(),
                r.max_accel.to_degrees(),
                r.max_jerk.to_degrees(),
                mm(r.mean_error_reachable),
                mm(r.max_error_reachable),
                r.reachable_frames,
                r.elbow.wrong_side,
                r.elbow.flips,
                r.median_time.as_secs_f64() * 1e6
            );
        }
        println!();
    }
}
