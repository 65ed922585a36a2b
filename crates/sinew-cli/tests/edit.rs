//! `sinew edit` end to end: a clip and a folder of clips edited, the written BVH keeping its
//! layout and frame time, the report (text and JSON), refused outputs, and bad input.

use serde_json::Value;
use std::path::Path;

mod common;
use common::{assert_input_error, repo, scratch, sinew};

fn text(b: &[u8]) -> String {
    String::from_utf8(b.to_vec()).unwrap()
}

fn walk() -> String {
    repo()
        .join("data/bvh/games105_walk60.bvh")
        .display()
        .to_string()
}

#[test]
fn a_clip_is_edited_and_written_in_its_own_layout() {
    let dir = scratch("one");
    let out = dir.join("walk_locked.bvh");
    let o = sinew(&[
        "edit",
        &walk(),
        "-o",
        out.to_str().unwrap(),
        "--lock-feet",
        "--pin-relative",
        "lWrist=0.25,0.35,1.0",
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let v: Value = serde_json::from_str(&text(&o.stdout)).unwrap();
    let clip = &v["clips"][0];
    assert_eq!(clip["layout"], "G105");
    assert_eq!(clip["frames"], 182);
    let after = clip["skate"]["mean_after"].as_f64().unwrap();
    let before = clip["skate"]["mean_before"].as_f64().unwrap();
    assert!(
        after < 0.005 && after < before / 5.0,
        "{before} -> {after} m"
    );
    assert!(clip["pins"][0]["max"].as_f64().unwrap() < 1e-9);
    assert_eq!(clip["pops"].as_array().unwrap().len(), 0);
    assert!(v["fps"].as_f64().unwrap() > 0.0);
    // The written file: same hierarchy, channels, frame count and frame time.
    let a = sinew::io::bvh::parse(&std::fs::read_to_string(walk()).unwrap()).unwrap();
    let b = sinew::io::bvh::parse(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(a.joints, b.joints);
    assert_eq!((a.num_frames, a.frame_time), (b.num_frames, b.frame_time));
    // The head is outside every edited chain: its channels are the file's own.
    let h = a
        .joints
        .iter()
        .position(|j| j.name == "torso_head")
        .unwrap();
    let (o0, n) = (a.channel_offset(h).unwrap(), a.joints[h].channels.len());
    for f in 0..a.num_frames {
        assert_eq!(
            a.frame(f).unwrap()[o0..o0 + n],
            b.frame(f).unwrap()[o0..o0 + n]
        );
    }
    // Text report.
    let out2 = dir.join("walk_ground.bvh");
    let o = sinew(&[
        "edit",
        &walk(),
        "-o",
        out2.to_str().unwrap(),
        "--ground-plane",
        "0.05,1,0,-0.02",
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let s = text(&o.stdout);
    assert!(
        s.contains("foot skate") && s.contains("cm") && s.contains("frames/s"),
        "{s}"
    );
}

#[test]
fn outputs_are_never_overwritten_without_force() {
    let dir = scratch("force");
    let input = dir.join("walk.bvh");
    std::fs::copy(walk(), &input).unwrap();
    let original = std::fs::read(&input).unwrap();
    let inp = input.to_str().unwrap();
    // -o equal to the input.
    let o = sinew(&["edit", inp, "-o", inp, "--lock-feet"]);
    assert_input_error(&o, &["refusing to overwrite the input", "--force"]);
    assert_eq!(std::fs::read(&input).unwrap(), original);
    // An existing output.
    let out = dir.join("out.bvh");
    std::fs::write(&out, "mine").unwrap();
    let o = sinew(&["edit", inp, "-o", out.to_str().unwrap(), "--lock-feet"]);
    assert_input_error(&o, &["exists", "--force"]);
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "mine");
    // --force overwrites both.
    let o = sinew(&[
        "edit",
        inp,
        "-o",
        out.to_str().unwrap(),
        "--lock-feet",
        "--force",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    assert!(
        std::fs::read_to_string(&out)
            .unwrap()
            .starts_with("HIERARCHY")
    );
    let o = sinew(&["edit", inp, "-o", inp, "--lock-feet", "--force"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    assert_ne!(std::fs::read(&input).unwrap(), original);
}

#[test]
fn a_folder_of_clips_is_edited_in_parallel_into_a_folder() {
    let dir = scratch("folder");
    let src = dir.join("in");
    std::fs::create_dir_all(&src).unwrap();
    for f in [
        "games105_walk60.bvh",
        "games105_run_forward.bvh",
        "cmu_daz_02_02.bvh",
    ] {
        std::fs::copy(repo().join("data/bvh").join(f), src.join(f)).unwrap();
    }
    std::fs::write(src.join("notes.txt"), "not a clip").unwrap();
    let dst = dir.join("out");
    for threads in ["1", "2"] {
        let o = sinew(&[
            "edit",
            src.to_str().unwrap(),
            "-o",
            dst.to_str().unwrap(),
            "--lock-feet",
            "--threads",
            threads,
            "--force",
            "--json",
        ]);
        assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
        let v: Value = serde_json::from_str(&text(&o.stdout)).unwrap();
        assert_eq!(v["clips"].as_array().unwrap().len(), 3);
        assert_eq!(v["threads"].as_u64().unwrap().to_string(), threads);
        assert_eq!(v["frames"], 182 + 45 + 299);
    }
    // More threads than clips: one per clip, at most (each clip is edited on one thread).
    let o = sinew(&[
        "edit",
        src.to_str().unwrap(),
        "-o",
        dst.to_str().unwrap(),
        "--lock-feet",
        "--threads",
        "1024",
        "--force",
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let v: Value = serde_json::from_str(&text(&o.stdout)).unwrap();
    assert_eq!(v["clips"].as_array().unwrap().len(), 3);
    assert_eq!(v["threads"], 3);
    let mut names: Vec<String> = std::fs::read_dir(&dst)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "cmu_daz_02_02.bvh",
            "games105_run_forward.bvh",
            "games105_walk60.bvh"
        ]
    );
    // A folder input with a file output is refused.
    let f = dir.join("file.bvh");
    std::fs::write(&f, "x").unwrap();
    let o = sinew(&[
        "edit",
        src.to_str().unwrap(),
        "-o",
        f.to_str().unwrap(),
        "--lock-feet",
    ]);
    assert_input_error(&o, &["must be a folder"]);
    // In place without --force: refused.
    let o = sinew(&[
        "edit",
        src.to_str().unwrap(),
        "-o",
        src.to_str().unwrap(),
        "--lock-feet",
    ]);
    assert_input_error(&o, &["refusing to overwrite the input"]);
}

#[test]
fn bad_input_is_refused_with_clear_errors() {
    let dir = scratch("bad");
    let out = dir.join("x.bvh");
    let o_ = out.to_str().unwrap();
    let w = walk();
    let cases: Vec<(Vec<&str>, Vec<&str>)> = vec![
        (vec!["edit", &w, "-o", o_], vec!["nothing to do"]),
        (
            vec!["edit", &w, "-o", o_, "--pin", "lWrist=0,1,0@100-200"],
            vec!["frame 200 is outside the clip", "0-181"],
        ),
        (
            vec!["edit", &w, "-o", o_, "--pin", "lWirst=0,1,0"],
            vec!["no joint or frame named 'lWirst'", "lWrist"],
        ),
        (
            vec!["edit", &w, "-o", o_, "--pin", "lWrist=0,1"],
            vec!["expected 3 comma-separated numbers"],
        ),
        (
            vec!["edit", &w, "-o", o_, "--pin-relative", "lWrist=0,1,2@9-3"],
            vec!["runs backwards"],
        ),
        (
            vec!["edit", &w, "-o", o_, "--ground-plane", "1,0,0,0"],
            vec!["steeper"],
        ),
        (
            vec!["edit", &w, "-o", o_, "--ground-plane", "0,1,0"],
            vec!["expected 4"],
        ),
        (
            vec!["edit", "/nonexistent/clip.bvh", "-o", o_, "--lock-feet"],
            vec!["does not exist"],
        ),
        (
            vec!["edit", &w, "-o", o_, "--lock-feet", "--threads", "0"],
            vec!["--threads", "1..=1024"],
        ),
        (
            vec!["edit", &w, "-o", o_, "--lock-feet", "--threads", "100000"],
            vec!["--threads", "100000", "1..=1024"],
        ),
    ];
    for (args, needles) in cases {
        let o = sinew(&args);
        assert_input_error(&o, &needles);
        assert!(!out.exists(), "{args:?} wrote a file");
    }
    // A contradictory rig file and an unknown role in a map file.
    let rig = dir.join("rig.json");
    std::fs::write(
        &rig,
        r#"{"stages": [{"stage": "limb", "name": "a", "upper": "left_upper_arm",
            "mid": "left_forearm", "tip": "left_hand"}, {"stage": "spine"}]}"#,
    )
    .unwrap();
    let o = sinew(&[
        "edit",
        &w,
        "-o",
        o_,
        "--lock-feet",
        "--rig",
        rig.to_str().unwrap(),
    ]);
    assert_input_error(&o, &["contradictory rig", "list spine first"]);
    let map = dir.join("map.json");
    std::fs::write(&map, r#"{"roles": {"left_hnad": "lWrist"}}"#).unwrap();
    let o = sinew(&[
        "edit",
        &w,
        "-o",
        o_,
        "--lock-feet",
        "--map",
        map.to_str().unwrap(),
    ]);
    assert_input_error(&o, &["unknown role 'left_hnad'", "left_hand"]);
    // A file with no known humanoid layout.
    let robot = dir.join("robot.bvh");
    std::fs::write(
        &robot,
        "HIERARCHY\nROOT base\n{\n OFFSET 0 0 0\n CHANNELS 3 Zrotation Xrotation Yrotation\n End Site\n {\n  OFFSET 0 1 0\n }\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0\n",
    )
    .unwrap();
    let o = sinew(&["edit", robot.to_str().unwrap(), "-o", o_, "--lock-feet"]);
    assert_input_error(&o, &["no known humanoid layout"]);
}

#[test]
fn the_demo_edits_a_clip_into_a_new_temporary_folder() {
    let o = sinew(&["demo"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let s = text(&o.stdout);
    let line = s
        .lines()
        .find(|l| l.starts_with("wrote the edited clip to "))
        .unwrap_or_else(|| panic!("{s}"));
    let path = line
        .trim_start_matches("wrote the edited clip to ")
        .split(" (")
        .next()
        .unwrap();
    let p = Path::new(path);
    assert!(p.starts_with(std::env::temp_dir()), "{path}");
    assert!(std::fs::read_to_string(p).unwrap().starts_with("HIERARCHY"));
    assert!(s.contains("pin lWrist") && s.contains("foot skate"), "{s}");
    let _ = std::fs::remove_dir_all(p.parent().unwrap());
}
