//! `sinew solve` on the cases that used to stall or disagree: the README's Panda example, a
//! Unitree G1 leg from its straight rest pose, an exactly straight two-bone leg, unreachable
//! targets (one status for every method), FABRIK on hinge robots, the base under a pose prior,
//! and joint values in and out (`--from`, `--out FILE.json`, `joint_values`). Every converged
//! result is checked by forward kinematics of the returned joint values, loaded independently.

use serde_json::Value;
use sinew::io::bvh::{BvhOptions, load_bvh};
use sinew::io::urdf::{UrdfOptions, load_urdf};
use sinew::kinematics::{Workspace, forward_kinematics};
use sinew::math::Real;
use sinew::model::{JointKind, Model};
use std::path::{Path, PathBuf};
use std::process::Output;

mod common;
use common::{scratch, sinew};

/// The CLI's default position tolerance [m].
const TOL: Real = 1e-4;

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(path)
}

fn json(o: &Output) -> Value {
    let text = String::from_utf8(o.stdout.clone()).unwrap();
    serde_json::from_str(&text).unwrap_or_else(|e| {
        panic!(
            "not JSON ({e}): {text}\nstderr: {}",
            String::from_utf8_lossy(&o.stderr)
        )
    })
}

/// The configuration of `joint_values`, built here from the documented layout (one number per
/// one-DOF joint, [w, x, y, z] per ball joint, [x, y, z, w, x, y, z] per free joint).
fn config_of(m: &Model, values: &Value) -> Vec<Real> {
    let mut q = m.neutral();
    for j in m.joints() {
        if j.kind.nq() == 0 {
            continue;
        }
        let v: Vec<Real> = values[&j.name]
            .as_array()
            .unwrap_or_else(|| panic!("no values for {}", j.name))
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        let i = j.q_index;
        match j.kind {
            JointKind::Revolute { .. } | JointKind::Prismatic { .. } => q[i] = v[0],
            JointKind::Spherical => q[i..i + 4].copy_from_slice(&[v[1], v[2], v[3], v[0]]),
            JointKind::Free => {
                q[i..i + 3].copy_from_slice(&v[..3]);
                q[i + 3..i + 7].copy_from_slice(&[v[4], v[5], v[6], v[3]]);
            }
            JointKind::Fixed => {}
        }
    }
    q
}

/// Distance from `target` of `frame` in the forward kinematics of the output's joint values.
fn fk_error(m: &Model, out: &Value, frame: &str, target: [Real; 3]) -> Real {
    let q = config_of(m, &out["joint_values"]);
    let mut ws = Workspace::new(m);
    forward_kinematics(m, &q, &mut ws).unwrap();
    let p = ws.frame_position(m, m.frame(frame).unwrap()).unwrap();
    ((p.x - target[0]).powi(2) + (p.y - target[1]).powi(2) + (p.z - target[2]).powi(2)).sqrt()
}

fn urdf(file: &str) -> Model {
    load_urdf(&repo(&format!("data/urdf/{file}")), &UrdfOptions::default())
        .unwrap()
        .model
}

/// A leg of two bones, exactly straight along x at rest: a hip pivot 0.1 above the root, thigh
/// `thigh` long, shin `shin` long, written to `dir`.
fn straight_leg(dir: &Path, thigh: Real, shin: Real) -> PathBuf {
    let text = format!(
        "HIERARCHY\nROOT Hips\n{{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n  JOINT Thigh\n  {{\n    OFFSET 0 0.1 0\n    CHANNELS 3 Zrotation Xrotation Yrotation\n    JOINT Shin\n    {{\n      OFFSET {thigh} 0 0\n      CHANNELS 3 Zrotation Xrotation Yrotation\n      End Site\n      {{\n        OFFSET {shin} 0 0\n      }}\n    }}\n  }}\n}}\nMOTION\nFrames: 1\nFrame Time: 0.033333\n0 0 0 0 0 0 0 0 0 0 0 0\n"
    );
    let path = dir.join(format!("leg_{thigh}_{shin}.bvh"));
    std::fs::write(&path, text).unwrap();
    path
}

/// Solves with each method (and the `extra` arguments) and checks convergence by forward
/// kinematics.
fn assert_converges(
    model_arg: &str,
    m: &Model,
    frame: &str,
    target: [Real; 3],
    methods: &[&str],
    extra: &[&str],
) {
    let goal = format!("{frame}={},{},{}", target[0], target[1], target[2]);
    for method in methods {
        let mut args = vec![
            "solve", model_arg, "--goal", &goal, "--method", method, "--json",
        ];
        args.extend_from_slice(extra);
        let o = sinew(&args);
        assert_eq!(
            o.status.code(),
            Some(0),
            "{method}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let out = json(&o);
        assert_eq!(out["status"], "converged", "{method}: {out}");
        let e = fk_error(m, &out, frame, target);
        assert!(e <= TOL, "{method}: forward kinematics {e} m off");
    }
}

#[test]
fn readme_panda_example_converges() {
    // Used to end max_iterations 2 cm off with lm (and dls): joints 4 and 6 pinned at their stops.
    assert_converges(
        "panda",
        &urdf("franka_panda.urdf"),
        "panda_hand_tcp",
        [0.4, 0.2, 0.5],
        &["auto", "lm", "dls", "sdls", "jt", "ccd", "pinv"],
        &[],
    );
}

#[test]
fn g1_leg_from_its_straight_rest_pose_converges() {
    // The foot raised 5.7 cm along the straight leg: the knee used to be driven into its stop.
    let path = repo("data/urdf/unitree_g1_29dof.urdf");
    assert_converges(
        path.to_str().unwrap(),
        &urdf("unitree_g1_29dof.urdf"),
        "left_ankle_roll_link",
        [0.0, 0.1185, -0.70],
        &["lm", "dls", "sdls", "ccd", "pinv", "gd"],
        &[],
    );
}

#[test]
fn exactly_straight_leg_converges() {
    // The target lies on the line of the straight chain: the gradient vanishes at the start.
    // The thigh as base turns (its position held): thigh and shin are the limb.
    let dir = scratch("straight");
    let path = straight_leg(&dir, 0.5, 0.5);
    let m = load_bvh(&path, &BvhOptions::default()).unwrap().model;
    assert_converges(
        path.to_str().unwrap(),
        &m,
        "Shin_end",
        [0.1, 0.1, 0.0],
        &["dls", "pinv", "sdls", "jt", "gd", "lm", "two-bone", "ccd"],
        &["--base", "Thigh"],
    );
}

#[test]
fn unreachable_targets_are_unreachable_with_every_method() {
    let dir = scratch("unreachable");
    // Beyond the outer reach (1.0 from the hip), and inside the inner one (0.5 - 0.3 = 0.2), with
    // the hip joint as base (its position held, its rotation the chain's first joint), and with
    // the root held whole (the same limb below it). From the root holding its position only, the
    // inner target is within reach: the root turns the hip pivot about it.
    for (path, goal) in [
        (straight_leg(&dir, 0.5, 0.5), "Shin_end=3,0.1,0"),
        (straight_leg(&dir, 0.5, 0.3), "Shin_end=0.05,0.15,0"),
    ] {
        for base in [&["--base", "Thigh"][..], &["--hold-base", "pose"]] {
            for method in [
                "two-bone", "ccd", "fabrik", "jt", "pinv", "dls", "sdls", "lm", "gd", "auto",
            ] {
                let mut args = vec![
                    "solve",
                    path.to_str().unwrap(),
                    "--goal",
                    goal,
                    "--method",
                    method,
                    "--json",
                ];
                args.extend_from_slice(base);
                let o = sinew(&args);
                assert_eq!(o.status.code(), Some(3), "{method} {goal} {base:?}");
                assert_eq!(json(&o)["status"], "unreachable", "{method} {goal}");
            }
        }
    }
    let inner = straight_leg(&dir, 0.5, 0.3);
    let o = sinew(&[
        "solve",
        inner.to_str().unwrap(),
        "--goal",
        "Shin_end=0.05,0.15,0",
        "--method",
        "lm",
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(0));
    let m = load_bvh(&inner, &BvhOptions::default()).unwrap().model;
    let out = json(&o);
    assert_eq!(out["status"], "converged", "{out}");
    assert!(fk_error(&m, &out, "Shin_end", [0.05, 0.15, 0.0]) <= TOL);
}

#[test]
fn fabrik_refuses_hinge_robots() {
    for (model, goal) in [
        ("panda".to_string(), "panda_hand_tcp=0.4,0.2,0.5"),
        (
            repo("data/urdf/ur5.urdf").to_str().unwrap().to_string(),
            "tool0=0.4,0.2,0.5",
        ),
    ] {
        let o = sinew(&["solve", &model, "--goal", goal, "--method", "fabrik"]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{model}: {err}");
        assert!(err.contains("FABRIK") && err.contains("hinges"), "{err}");
    }
}

#[test]
fn prior_leaves_the_base_joint_alone() {
    // The root's position is held: its translation stays at the origin, exactly; held whole
    // (`--hold-base pose`), its rotation stays the identity too.
    for hold in ["position", "pose"] {
        let o = sinew(&[
            "solve",
            "humanoid",
            "--goal",
            "lWrist_end=0.5,0.75,0.5",
            "--prior",
            "humanoid",
            "--hold-base",
            hold,
            "--json",
        ]);
        let out = json(&o);
        assert_eq!(out["base"], "RootJoint");
        let root: Vec<f64> = out["joint_values"]["RootJoint"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        assert_eq!(root[..3], [0.0, 0.0, 0.0], "{hold}");
        if hold == "pose" {
            assert_eq!(root[3..], [1.0, 0.0, 0.0, 0.0], "{hold}");
        }
    }
}

#[test]
fn joint_values_round_trip_through_out_and_from() {
    let dir = scratch("roundtrip");
    let file = dir.join("q.json");
    let goal = "panda_hand_tcp=0.3,-0.2,0.6";
    let o = sinew(&[
        "solve",
        "panda",
        "--goal",
        goal,
        "--out",
        file.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(0));
    let first = json(&o);
    let written: Value = serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    assert_eq!(written["joint_values"], first["joint_values"]);
    let m = urdf("franka_panda.urdf");
    let reached = |out: &Value| {
        let q = config_of(&m, &out["joint_values"]);
        let mut ws = Workspace::new(&m);
        forward_kinematics(&m, &q, &mut ws).unwrap();
        ws.frame_position(&m, m.frame("panda_hand_tcp").unwrap())
            .unwrap()
    };
    // Started there, the solve is already converged: no iteration, the same configuration.
    let o = sinew(&[
        "solve",
        "panda",
        "--goal",
        goal,
        "--from",
        file.to_str().unwrap(),
        "--json",
    ]);
    let second = json(&o);
    assert_eq!(second["iterations"], 0, "{second}");
    assert_eq!(second["joint_values"], first["joint_values"]);
    assert_eq!(reached(&second), reached(&first));
    // The same as a list in model order (`--from q0,q1,...`).
    let list: Vec<String> = m
        .joints()
        .iter()
        .filter(|j| j.kind.nq() > 0)
        .map(|j| {
            first["joint_values"][&j.name][0]
                .as_f64()
                .unwrap()
                .to_string()
        })
        .collect();
    let o = sinew(&[
        "solve",
        "panda",
        "--goal",
        goal,
        "--from",
        &list.join(","),
        "--json",
    ]);
    let third = json(&o);
    assert_eq!(third["iterations"], 0, "{third}");
    assert_eq!(reached(&third), reached(&first));
    // `solve --json` output itself is a valid --from file; a bare map is too.
    let bare = dir.join("bare.json");
    std::fs::write(&bare, first["joint_values"].to_string()).unwrap();
    let o = sinew(&[
        "solve",
        "panda",
        "--goal",
        goal,
        "--from",
        bare.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(json(&o)["iterations"], 0);
}

#[test]
fn bad_from_inputs_are_refused() {
    let dir = scratch("badfrom");
    let write = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_string()
    };
    let cases: Vec<(String, Vec<&str>)> = vec![
        (
            write(
                "unknown.json",
                r#"{"joint_values": {"panda_joint11": [0.1]}}"#,
            ),
            vec!["panda_joint11", "panda_joint1"],
        ),
        (
            write("arity.json", r#"{"panda_joint2": [0.1, 0.2]}"#),
            vec!["panda_joint2", "takes 1"],
        ),
        (
            write("text.json", r#"{"panda_joint2": ["x"]}"#),
            vec!["panda_joint2"],
        ),
        (write("notjson.json", "not json"), vec!["not valid JSON"]),
        (
            "0.1,0.2".to_string(),
            vec!["expected 8 numbers", "panda_joint1", "sinew info"],
        ),
        ("0.1,nan".to_string(), vec!["joint value 2"]),
        (
            dir.join("missing.json").to_str().unwrap().to_string(),
            vec!["missing.json", "No such file"],
        ),
    ];
    for (from, needles) in cases {
        let o = sinew(&[
            "solve",
            "panda",
            "--goal",
            "panda_hand_tcp=0.4,0.2,0.5",
            "--from",
            &from,
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{from}: {err}");
        assert!(
            err.starts_with("sinew: error:") && !err.contains("panicked"),
            "{err}"
        );
        for n in needles {
            assert!(err.contains(n), "{from}: '{n}' not in {err}");
        }
    }
    // Beyond a joint's limits: clamped, with a warning naming the joint.
    let far = write("far.json", r#"{"panda_joint4": [1.0]}"#);
    let o = sinew(&[
        "solve",
        "panda",
        "--goal",
        "panda_hand_tcp=0.4,0.2,0.5",
        "--from",
        &far,
        "--max-iters",
        "1",
        "--json",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("warning") && err.contains("panda_joint4"),
        "{err}"
    );
    let m = urdf("franka_panda.urdf");
    let q = config_of(&m, &json(&o)["joint_values"]);
    assert!(m.within_limits(&q, 1e-12).unwrap());
}
