//! `sinew view --retarget SOURCE --to TARGET` without a browser: the scene shows the target's
//! retargeted motion and the source placed in the target's world, with the key bodies mapped.

use serde_json::{Value, json};
use sinew_view::{Scene, Server};
use std::net::{SocketAddr, TcpStream};
use std::path::PathBuf;
use std::time::Duration;
use tungstenite::{Message, WebSocket, stream::MaybeTlsStream};

type Ws = WebSocket<MaybeTlsStream<TcpStream>>;

fn data(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../data")
        .join(rel)
}

fn start(scene: Scene) -> Ws {
    let server = Server::bind(scene, "127.0.0.1", 0).expect("bind");
    let addr: SocketAddr = server.local_addr().unwrap();
    server.spawn();
    let (ws, _) = tungstenite::connect(format!("ws://{addr}/ws")).expect("connect");
    if let MaybeTlsStream::Plain(s) = ws.get_ref() {
        s.set_read_timeout(Some(Duration::from_secs(60))).unwrap();
    }
    ws
}

fn send(ws: &mut Ws, v: &Value) {
    ws.send(Message::text(v.to_string())).unwrap();
}

fn recv_type(ws: &mut Ws, kind: &str) -> Value {
    loop {
        if let Message::Text(t) = ws.read().expect("a reply") {
            let v: Value = serde_json::from_str(t.as_str()).unwrap();
            assert_ne!(v["type"], "error", "unexpected error: {v}");
            if v["type"] == kind {
                return v;
            }
        }
    }
}

fn position(pose: &Value, skeleton: &Value, name: &str) -> [f64; 3] {
    let joints = skeleton["joints"].as_array().unwrap();
    let frames = skeleton["frames"].as_array().unwrap();
    let x = if let Some(j) = joints.iter().position(|j| j["name"] == name) {
        &pose["joints"][j]
    } else {
        let f = frames.iter().position(|f| f["name"] == name).unwrap();
        &pose["frames"][f]
    };
    [0, 1, 2].map(|i| x[i].as_f64().unwrap())
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

#[test]
fn a_walk_retargeted_onto_g1_is_shown_beside_its_source_with_the_mapping() {
    let scene = Scene::retarget(&data("bvh/games105_walk60.bvh"), "g1").expect("retarget");
    let mut ws = start(scene);
    send(&mut ws, &json!({"type": "load", "seq": 1}));
    let model = recv_type(&mut ws, "model");
    let clips = model["clips"].as_array().unwrap();
    assert_eq!(clips.len(), 2, "{model}");
    assert_eq!(clips[0]["role"], "retarget");
    assert_eq!(clips[1]["role"], "source");
    assert_eq!(clips[0]["frames"], clips[1]["frames"]);
    // Every key body the retarget maps: the source's frame and the robot's.
    let mapping = clips[1]["mapping"].as_array().unwrap();
    assert!(mapping.len() >= 13, "{mapping:?}");
    let pelvis = mapping
        .iter()
        .find(|m| m[1] == "pelvis")
        .expect("the G1's pelvis is mapped");
    let n = clips[0]["frames"].as_u64().unwrap();
    // The same retarget run by the library: the viewer shows its frames, and draws the source
    // where its plan put the targets.
    let walk = sinew::io::bvh::load_bvh(
        &data("bvh/games105_walk60.bvh"),
        &sinew::io::bvh::BvhOptions::default(),
    )
    .unwrap();
    let map = sinew::humanoid::HumanoidMap::detect(&walk.model).unwrap();
    let target =
        sinew::retarget::Target::from_builtin(sinew::io::builtin::builtin("g1").unwrap(), None)
            .unwrap();
    let out = sinew::retarget::retarget(
        sinew::retarget::Source {
            model: &walk.model,
            clip: &walk.clip,
            map: &map,
        },
        &target,
        &sinew::retarget::RetargetOptions::default(),
    )
    .unwrap();
    assert_eq!(n as usize, out.frames.len());
    let mut contact_frames = 0;
    for f in (0..n).step_by(15) {
        send(&mut ws, &json!({"type": "clip_frame", "frame": f}));
        let r = recv_type(&mut ws, "clip_frame");
        let (robot, source) = (&r["clips"][0], &r["clips"][1]);
        let fi = f as usize;
        let q: Vec<f64> = robot["pose"]["q"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        assert_eq!(q, out.frames[fi], "frame {f}: the robot plays the retarget");
        // The placed source pelvis is the plan's pelvis target, the point the robot's pelvis is
        // solved toward.
        let a = position(
            &source["pose"],
            &clips[1]["skeleton"],
            pelvis[0].as_str().unwrap(),
        );
        let t = out.plan.pelvis[fi].translation.vector;
        assert!(dist(a, [t.x, t.y, t.z]) < 1e-9, "frame {f}: {a:?} vs {t:?}");
        // And the robot's pelvis follows it as closely as the retarget's own report says.
        let b = position(&robot["pose"], &clips[0]["skeleton"], "pelvis");
        assert!(
            dist(a, b) <= out.report.tracking_max_cm / 100.0 + 1e-9,
            "frame {f}"
        );
        // The placed source stands on the robot's ground (z up, metres): its feet are near z = 0.
        let lowest = source["pose"]["joints"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x[2].as_f64().unwrap())
            .fold(f64::INFINITY, f64::min);
        assert!(
            lowest > -0.05 && lowest < 0.3,
            "frame {f}: lowest source joint at z = {lowest}"
        );
        let planted = (0..2).filter(|&s| out.planted[s][fi]).count();
        assert_eq!(
            robot["contacts"].as_array().unwrap().len(),
            planted,
            "frame {f}"
        );
        contact_frames += usize::from(planted > 0);
    }
    assert!(
        contact_frames > 3,
        "{contact_frames} sampled frames with a planted foot"
    );
}

#[test]
fn a_retarget_view_with_bad_input_says_what_is_wrong() {
    let walk = data("bvh/games105_walk60.bvh");
    let e = Scene::retarget(&walk, "nope").unwrap_err();
    assert!(e.0.contains("not a built-in"), "{e}");
    // A fixed-base arm is no humanoid robot: the missing key bodies are named.
    let e = Scene::retarget(&walk, "panda").unwrap_err();
    assert!(e.0.contains("panda"), "{e}");
    let e = Scene::retarget(&data("bvh/missing.bvh"), "g1").unwrap_err();
    assert!(e.0.contains("missing.bvh"), "{e}");
}
