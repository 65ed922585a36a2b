//! `sinew bench` sections on their own: the clip-editing throughput on a folder of clips (1 and 2
//! threads), the full-body rig rows, the full-body prior rows, and a bad `--clips`.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Output;

mod common;
use common::{repo, sinew};

fn json_of(o: &Output) -> Value {
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "stderr: {err}");
    serde_json::from_slice(&o.stdout).expect("one JSON object")
}

/// The `.bvh` files of a folder and their frame counts (from their `Frames:` lines).
fn clips_of(dir: &Path) -> Vec<(PathBuf, u64)> {
    let mut out: Vec<(PathBuf, u64)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file() && p.extension().is_some_and(|e| e == "bvh"))
        .map(|p| {
            let text = std::fs::read_to_string(&p).unwrap();
            let frames = text
                .lines()
                .find_map(|l| l.trim().strip_prefix("Frames:"))
                .map(|n| n.trim().parse().unwrap())
                .unwrap();
            (p, frames)
        })
        .collect();
    out.sort();
    out
}

#[test]
fn the_edit_section_reports_frames_per_second_on_one_and_two_threads() {
    let dir = repo().join("data/bvh");
    let expected = clips_of(&dir);
    assert!(expected.len() >= 2, "data/bvh has {} clips", expected.len());
    let o = sinew(&[
        "bench",
        "--only",
        "edit",
        "--clips",
        dir.to_str().unwrap(),
        "--json",
    ]);
    let j = json_of(&o);
    assert_eq!(j["rows"].as_array().map(Vec::len), Some(0), "{j}");
    let e = &j["edit"];
    assert_eq!(e["command"], "sinew edit --lock-feet", "{e}");
    assert_eq!(e["clips"].as_u64(), Some(expected.len() as u64), "{e}");
    let frames: u64 = expected.iter().map(|c| c.1).sum();
    assert_eq!(e["frames"].as_u64(), Some(frames), "{e}");
    let runs = e["runs"].as_array().expect("runs");
    let threads: Vec<u64> = runs
        .iter()
        .map(|r| r["threads"].as_u64().unwrap())
        .collect();
    assert_eq!(threads, [1, 2], "{e}");
    let mut fps = Vec::new();
    for r in runs {
        let f = r["frames_per_s"].as_f64().unwrap();
        let s = r["seconds"].as_f64().unwrap();
        assert!(f.is_finite() && f > 0.0, "{r}");
        assert!(s.is_finite() && s > 0.0, "{r}");
        // Frames per second are the frames over the time, both as printed: seconds rounded to
        // the microsecond and frames per second to a tenth.
        let rounding = 0.05 * s + 0.5e-6 * f + 1e-9 * frames as f64;
        assert!((f * s - frames as f64).abs() <= rounding, "{r}");
        fps.push(f);
    }
    let ratio = e["ratio_2_over_1"].as_f64().unwrap();
    // The ratio is printed to three decimals, from the unrounded rates.
    let rate_rounding = ratio * (0.05 / fps[0] + 0.05 / fps[1]);
    assert!(
        (ratio - fps[1] / fps[0]).abs() <= 0.0005 + rate_rounding + 1e-12,
        "{e}"
    );

    // The table says the same in words.
    let o = sinew(&["bench", "--only", "edit", "--clips", dir.to_str().unwrap()]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        out.contains(&format!(
            "sinew edit --lock-feet on {} clips from",
            expected.len()
        )),
        "{out}"
    );
    assert!(out.contains("frames/s on 2 threads / 1 thread"), "{out}");
    assert!(!out.contains("sinew arm median"), "{out}");
}

#[test]
fn the_rig_section_reaches_every_walk_target_from_the_clip_pose_and_warm() {
    let j = json_of(&sinew(&["bench", "--only", "rig", "--json"]));
    assert!(j.get("edit").is_none(), "{j}");
    let rows = j["rows"].as_array().expect("rows");
    let methods: Vec<&str> = rows.iter().map(|r| r["method"].as_str().unwrap()).collect();
    assert_eq!(
        methods,
        [
            "rig, limbs from the clip pose",
            "rig, limbs warm from last frame"
        ],
        "{j}"
    );
    for r in rows {
        assert!(r["n"].as_u64().unwrap() > 100, "{r}");
        assert_eq!(r["success_pct"].as_f64(), Some(100.0), "{r}");
        assert!(r["median_us"].as_f64().unwrap() > 0.0, "{r}");
    }
}

#[test]
fn the_chain_section_solves_the_100_bone_chain_with_ccd_and_fabrik() {
    // Success is counted by forward kinematics of the returned pose; every target lies within
    // the chain's reach.
    let j = json_of(&sinew(&["bench", "--only", "chain", "--json"]));
    let rows = j["rows"].as_array().expect("rows");
    let got: Vec<(&str, &str)> = rows
        .iter()
        .map(|r| {
            (
                r["problem"].as_str().unwrap(),
                r["method"].as_str().unwrap(),
            )
        })
        .collect();
    let straight = "chain of 100 ball joints, 0.1 m bones, straight start";
    let bent = "chain of 100 ball joints, 0.1 m bones, bent start";
    assert_eq!(
        got,
        [
            (straight, "ccd"),
            (straight, "fabrik"),
            (bent, "ccd"),
            (bent, "fabrik")
        ],
        "{j}"
    );
    for r in rows {
        assert_eq!(r["n"].as_u64(), Some(8), "{r}");
        assert_eq!(r["success_pct"].as_f64(), Some(100.0), "{r}");
        assert!(r["mean_iterations"].as_f64().unwrap() <= 100.0, "{r}");
    }
}

#[test]
fn a_clips_folder_that_is_not_there_is_refused_before_anything_runs() {
    let missing = std::env::temp_dir().join(format!("sinew-bench-no-such-{}", std::process::id()));
    let o = sinew(&[
        "bench",
        "--only",
        "edit",
        "--clips",
        missing.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("--clips") && err.contains("not a folder"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    assert!(o.stdout.is_empty());
}

#[test]
fn the_prior_section_reports_the_prior_solver_and_its_baselines() {
    let o = sinew(&["bench", "--only", "prior", "--json"]);
    let j = json_of(&o);
    let rows = j["rows"].as_array().unwrap();
    let methods: Vec<&str> = rows.iter().map(|r| r["method"].as_str().unwrap()).collect();
    assert_eq!(
        methods,
        [
            "prior solver",
            "differential lm + prior task",
            "lm, no prior"
        ]
    );
    for r in rows {
        assert!(r["problem"].as_str().unwrap().contains("5 effectors"));
        // Every walk frame, twice.
        assert!(r["n"].as_u64().unwrap() >= 2 * 60);
        assert_eq!(r["success_pct"].as_f64().unwrap(), 100.0, "{r}");
        assert!(r["median_us"].as_f64().unwrap() > 0.0);
    }
}

#[test]
fn hostile_budgets_and_target_counts_are_refused_with_the_range() {
    let targets = repo().join("data/bench/panda.csv");
    let t = targets.to_str().unwrap();
    for budget in ["1e9", "1000.5", "0", "-1", "nan", "inf", "fast"] {
        let flag = format!("--budget-ms={budget}");
        let o = sinew(&[
            "bench",
            "arm",
            "panda",
            "--base",
            "panda_link0",
            "--tip",
            "panda_link8",
            "--targets",
            t,
            &flag,
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{budget}: {err}");
        assert!(err.starts_with("sinew: error: "), "{err}");
        assert!(err.contains("--budget-ms"), "{budget}: {err}");
        if budget.parse::<f64>().is_ok() {
            assert!(err.contains("at most 1000 ms"), "{budget}: {err}");
        }
        assert!(o.stdout.is_empty());
    }
    for n in ["0", "100001"] {
        let o = sinew(&["bench", "--targets", n]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{n}: {err}");
        assert!(
            err.contains("--targets") && err.contains("1 to 100000"),
            "{err}"
        );
    }
}

#[test]
fn the_largest_budget_runs_a_small_target_file() {
    // The first three targets of the shared Panda set, in a file of the test's own.
    let text = std::fs::read_to_string(repo().join("data/bench/panda.csv")).unwrap();
    let small: Vec<&str> = text.lines().take(4).collect();
    let dir = std::env::temp_dir().join(format!("sinew-bench-budget-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("three.csv");
    std::fs::write(&file, small.join("\n") + "\n").unwrap();
    let o = sinew(&[
        "bench",
        "arm",
        "panda",
        "--base",
        "panda_link0",
        "--tip",
        "panda_link8",
        "--targets",
        file.to_str().unwrap(),
        "--budget-ms",
        "1000",
        "--json",
    ]);
    let v = json_of(&o);
    assert_eq!(v["n"], 3, "{v}");
    // Times to the nanosecond, as in `solve --json`: printed with at most three decimals.
    for key in ["median_us", "mean_us"] {
        let text = v[key].to_string();
        let decimals = text.split_once('.').map_or(0, |(_, d)| d.len());
        assert!(decimals <= 3, "{key}: {text}");
    }
    // Nothing but the JSON: no progress bar in --json mode.
    assert!(
        o.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `bench arm` counts a success by forward kinematics of the configuration it returns (written
/// by `--out`), here recomputed by the test through the library on the URDF in data/: within
/// 1e-5 m and 1e-4 rad of the target, within the limits and the budget. The solver's own
/// verdict is `converged_pct`, the share of `converged` rows. One target of the file is moved
/// out of reach, so that neither counts it.
#[test]
fn bench_arm_counts_success_by_forward_kinematics_of_the_returned_configuration() {
    use sinew::io::urdf::{UrdfOptions, load_urdf};
    use sinew::kinematics::{Workspace, forward_kinematics};
    use sinew::math::{Iso3, Quat, Vec3};
    use sinew::model::Chain;

    let text = std::fs::read_to_string(repo().join("data/bench/panda.csv")).unwrap();
    let mut lines: Vec<String> = text.lines().take(13).map(str::to_string).collect();
    let header: Vec<&str> = lines[0].split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (px, qx) = (col("px"), col("qx"));
    // Target 5 (line 6, after the header): 5 m away, beyond the Panda's reach of about 1 m.
    let mut far: Vec<String> = lines[6].split(',').map(str::to_string).collect();
    far[px] = "5.0".into();
    lines[6] = far.join(",");
    let dir = common::scratch("arm-success");
    let file = dir.join("targets.csv");
    std::fs::write(&file, lines.join("\n") + "\n").unwrap();
    let out = dir.join("solutions.csv");
    let budget_ms = 20.0;
    let o = sinew(&[
        "bench",
        "arm",
        "panda",
        "--base",
        "panda_link0",
        "--tip",
        "panda_link8",
        "--targets",
        file.to_str().unwrap(),
        "--budget-ms",
        "20",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    let v = json_of(&o);
    let n = lines.len() - 1;
    assert_eq!(v["n"].as_u64(), Some(n as u64), "{v}");

    let m = load_urdf(
        &repo().join("data/urdf/franka_panda.urdf"),
        &UrdfOptions::default(),
    )
    .unwrap()
    .model;
    let chain = Chain::by_name(&m, "panda_link0", "panda_link8").unwrap();
    let base = m.frame("panda_link0").unwrap();
    let mut ws = Workspace::new(&m);
    let solutions = std::fs::read_to_string(&out).unwrap();
    let (mut ok, mut converged) = (0, 0);
    for (i, row) in solutions.lines().skip(1).enumerate() {
        let cells: Vec<&str> = row.split(',').collect();
        assert_eq!(cells[0], i.to_string());
        converged += usize::from(cells[1] == "converged");
        let time_us: f64 = cells[2].parse().unwrap();
        let mut q = m.neutral();
        for (k, cj) in chain.joints.iter().enumerate() {
            q[m.joint(cj.joint).unwrap().q_index] = cells[3 + k].parse().unwrap();
        }
        let t: Vec<f64> = lines[i + 1]
            .split(',')
            .map(|x| x.parse().unwrap())
            .collect();
        let target = Iso3::from_parts(
            Vec3::new(t[px], t[px + 1], t[px + 2]).into(),
            Quat::new_normalize(nalgebra::Quaternion::new(
                t[qx + 3],
                t[qx],
                t[qx + 1],
                t[qx + 2],
            )),
        );
        forward_kinematics(&m, &q, &mut ws).unwrap();
        let x =
            ws.frame_pose(&m, base).unwrap().inverse() * ws.frame_pose(&m, chain.effector).unwrap();
        let pe = (x.translation.vector - target.translation.vector).norm();
        let oe = x.rotation.angle_to(&target.rotation);
        let good = pe < 1e-5 && oe < 1e-4 && m.within_limits(&q, 0.0).unwrap();
        if i == 5 {
            assert!(!good && cells[1] != "converged", "the far target: {row}");
        }
        ok += usize::from(good && time_us <= budget_ms * 1e3);
    }
    let pct = |k: usize| 100.0 * k as f64 / n as f64;
    // Printed to three decimals.
    assert!(
        (v["success_pct"].as_f64().unwrap() - pct(ok)).abs() <= 5e-4,
        "{v} vs {ok}/{n}"
    );
    assert!(
        (v["converged_pct"].as_f64().unwrap() - pct(converged)).abs() <= 5e-4,
        "{v} vs {converged}/{n}"
    );
    // The reachable targets are met well within 20 ms each.
    assert!(ok >= n - 2, "{ok}/{n}");
    std::fs::remove_dir_all(&dir).unwrap();
}
