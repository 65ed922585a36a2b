//! The `sinew` binary on hostile files the tests write: very long names (tables stay narrow,
//! JSON keeps them whole), deep trees (the tree printout stays linear), a huge unknown goal
//! name, and numbers whose kinematics would overflow (refused at their line).

use serde_json::Value;
use std::path::Path;

mod common;
use common::{code, scratch, sinew, stderr, stdout};

fn write(dir: &Path, name: &str, text: &str) -> String {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path.to_str().unwrap().to_string()
}

/// A free root `Hips` and a ball joint `joint` one unit above it with an End Site one unit
/// further, one frame at rest.
fn two_joint_bvh(joint: &str, offset: &str) -> String {
    format!(
        "HIERARCHY\nROOT Hips\n{{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition \
         Zrotation Xrotation Yrotation\nJOINT {joint}\n{{\nOFFSET {offset}\nCHANNELS 3 Zrotation \
         Xrotation Yrotation\nEnd Site\n{{\nOFFSET 0 1 0\n}}\n}}\n}}\nMOTION\nFrames: 1\n\
         Frame Time: 0.033\n0 0 0 0 0 0 0 0 0\n"
    )
}

/// Longest line of a text, in characters.
fn widest(text: &str) -> usize {
    text.lines().map(|l| l.chars().count()).max().unwrap_or(0)
}

/// Every number in a JSON value is a number: no `null` where a coordinate belongs.
fn assert_no_null(v: &Value, path: &str) {
    match v {
        Value::Null => panic!("null at {path}"),
        Value::Array(a) => a
            .iter()
            .enumerate()
            .for_each(|(i, x)| assert_no_null(x, &format!("{path}[{i}]"))),
        Value::Object(o) => o
            .iter()
            .filter(|(k, _)| !["parent", "axis", "limit", "joint", "clip"].contains(&k.as_str()))
            .for_each(|(k, x)| assert_no_null(x, &format!("{path}.{k}"))),
        _ => {}
    }
}

#[test]
fn a_65536_character_joint_name_keeps_the_tables_narrow() {
    let dir = scratch("long_name");
    let name = "J".repeat(65_536);
    let file = write(&dir, "long.bvh", &two_joint_bvh(&name, "0 1 0"));
    let cut = format!("{}…", "J".repeat(63));
    // The End Site, one unit from the joint that is one unit above the root: reachable.
    let goal = format!("{name}_end=0,1,1");
    for args in [
        vec!["info", file.as_str()],
        vec!["fk", file.as_str()],
        vec!["solve", file.as_str(), "--goal", goal.as_str()],
    ] {
        let o = sinew(&args);
        let (out, err) = (stdout(&o), stderr(&o));
        assert_eq!(code(&o), 0, "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
        assert!(
            out.contains(&cut) && !out.contains(&"J".repeat(64)),
            "{args:?}"
        );
        assert!(
            out.contains("names longer than 64 characters are cut"),
            "{out}"
        );
        // Name column (64) + indentation + the other columns.
        assert!(widest(&out) < 200, "{args:?}: a line of {}", widest(&out));
    }
    // JSON keeps the names whole.
    let o = sinew(&["fk", &file, "--json"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    let names: Vec<&str> = v["joints"]
        .as_array()
        .unwrap()
        .iter()
        .map(|j| j["name"].as_str().unwrap())
        .collect();
    assert!(names.contains(&name.as_str()));
    assert!(names.contains(&format!("{name}_end").as_str()));
    let o = sinew(&["info", &file, "--json"]);
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["joints"][1]["name"], name.as_str());
}

#[test]
fn a_goal_on_a_long_named_joint_shows_the_cut_name() {
    let dir = scratch("long_goal");
    let name = "K".repeat(1000);
    let file = write(&dir, "long.bvh", &two_joint_bvh(&name, "0 1 0"));
    // The End Site, one unit from the joint that is one unit above the root: reachable.
    let goal = format!("{name}_end=0,1,1");
    let o = sinew(&["solve", &file, "--goal", &goal]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let out = stdout(&o);
    let line = out.lines().find(|l| l.starts_with("goal")).unwrap();
    assert!(
        line.starts_with(&format!("goal        {}… position", "K".repeat(63))),
        "{line}"
    );
}

#[test]
fn the_tree_of_a_512_deep_bvh_prints_in_size_linear_in_the_joints() {
    let dir = scratch("deep_tree");
    let n = 511; // the root and 511 nested joints: 512 levels, the BVH reader's limit
    let mut text = String::from(
        "HIERARCHY\nROOT root\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n",
    );
    for i in 0..n {
        text.push_str(&format!("JOINT j{i}\n{{\nOFFSET 0 1 0\nCHANNELS 0\n"));
    }
    text.push_str(&"}\n".repeat(n + 1));
    text.push_str("MOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0\n");
    let file = write(&dir, "deep.bvh", &text);
    let o = sinew(&["info", &file]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let out = stdout(&o);
    // The deepest joint shows its level (the root is level 0) instead of 510 levels of indent.
    assert!(
        out.contains(&format!("\n{}[{n}] j{} ", " ".repeat(32), n - 1)),
        "{out}"
    );
    assert!(out.contains("more than 16 levels deep are shown"), "{out}");
    // Each row is at most the capped indentation, the level, a name and the columns.
    assert!(widest(&out) < 120, "a line of {}", widest(&out));
    assert!(out.len() < 200 * (n + 20), "{} bytes", out.len());
}

#[test]
fn a_20000_character_unknown_goal_on_20000_joints_lists_near_names() {
    let dir = scratch("near_names");
    let mut text = String::from(
        "HIERARCHY\nROOT root\n{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n",
    );
    for i in 0..20_000 {
        text.push_str(&format!("JOINT j{i}\n{{\nOFFSET 0 1 0\nCHANNELS 0\n}}\n"));
    }
    text.push_str("}\nMOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0\n");
    let file = write(&dir, "wide.bvh", &text);
    let goal = format!("j777{}=0,0,0", "q".repeat(20_000));
    let o = sinew(&["solve", &file, "--goal", &goal]);
    let err = stderr(&o);
    assert_eq!(code(&o), 2, "{err}");
    assert!(
        err.contains("did you mean: j777, j77, j7"),
        "{}",
        &err[err.len() - 200..]
    );
}

#[test]
fn overflowing_offsets_are_refused_at_their_line_by_every_command() {
    let dir = scratch("overflow");
    for (k, offset) in ["0 1e160 0", "0 -1e308 0"].iter().enumerate() {
        let file = write(&dir, &format!("far{k}.bvh"), &two_joint_bvh("Hand", offset));
        for args in [
            vec!["info", file.as_str()],
            vec!["fk", file.as_str(), "--json"],
            vec![
                "solve",
                file.as_str(),
                "--method",
                "jt",
                "--goal",
                "Hand=0,1,0",
            ],
        ] {
            let o = sinew(&args);
            let err = stderr(&o);
            assert_eq!(code(&o), 2, "{args:?}: {err}");
            assert!(stdout(&o).is_empty());
            assert!(
                err.contains("line 8: expected a number of magnitude at most 1e12"),
                "{err}"
            );
        }
    }
    let urdf = "<robot name=\"r\"><link name=\"a\"/><link name=\"b\"/>\n<joint name=\"j\" \
                type=\"continuous\"><parent link=\"a\"/><child link=\"b\"/>\n<origin \
                xyz=\"0 0 1e308\"/><axis xyz=\"0 0 1\"/></joint></robot>\n";
    let file = write(&dir, "far.urdf", urdf);
    let o = sinew(&["fk", &file, "--json"]);
    let err = stderr(&o);
    assert_eq!(code(&o), 2, "{err}");
    assert!(
        err.contains("line 2: joint or frame 'j'") && err.contains("1e12"),
        "{err}"
    );
}

#[test]
fn large_accepted_offsets_give_numbers_in_json() {
    let dir = scratch("large");
    let file = write(&dir, "large.bvh", &two_joint_bvh("Hand", "3e11 -4e11 5e11"));
    for args in [
        vec!["fk", file.as_str(), "--json"],
        vec!["info", file.as_str(), "--json"],
    ] {
        let o = sinew(&args);
        assert_eq!(code(&o), 0, "{}", stderr(&o));
        let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
        assert_no_null(&v, "$");
    }
    let o = sinew(&["fk", &file, "--json"]);
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    let hand = v["joints"]
        .as_array()
        .unwrap()
        .iter()
        .find(|j| j["name"] == "Hand")
        .unwrap();
    assert_eq!(hand["position"], serde_json::json!([3e11, -4e11, 5e11]));
}

#[test]
fn edit_names_the_line_of_a_joint_named_like_an_end_site() {
    // Joint `Hand_end` beside the End Site of `Hand`, whose frame the model names `Hand_end`:
    // refused at its JOINT line by `edit` as by the other subcommands, and nothing is written.
    let dir = scratch("edit-clash");
    let text = "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\nJOINT Hand\n{\nOFFSET 0 1 0\nCHANNELS 3 Zrotation Xrotation Yrotation\nEnd Site\n{\nOFFSET 0 1 0\n}\n}\nJOINT Hand_end\n{\nOFFSET 1 0 0\nCHANNELS 0\n}\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0 0 0 0 0 0 0\n";
    let clip = write(&dir, "clash.bvh", text);
    let out = dir.join("out.bvh");
    for args in [
        vec![
            "edit",
            clip.as_str(),
            "-o",
            out.to_str().unwrap(),
            "--lock-feet",
        ],
        vec!["info", clip.as_str()],
    ] {
        let o = sinew(&args);
        let err = stderr(&o);
        assert_eq!(code(&o), 2, "{args:?}: {err}");
        assert!(
            err.contains("line 15") && err.contains("Hand_end"),
            "{args:?}: {err}"
        );
    }
    assert!(!out.exists());
}
