//! The viewer's server without a browser: HTTP assets, the WebSocket protocol, hostile
//! messages and coalescing, with a tungstenite client over loopback.

use serde_json::{Value, json};
use sinew_view::protocol::MAX_MESSAGE_BYTES;
use sinew_view::{Scene, Server};
use std::io::Write;
use std::net::{SocketAddr, TcpStream};
use tungstenite::Message;

mod common;
use common::{Ws, connect, get, http, recv, send};

fn start() -> SocketAddr {
    let scene = Scene::load(None, None, None).expect("the built-in humanoid loads");
    let server = Server::bind(scene, "127.0.0.1", 0).expect("bind");
    let addr = server.local_addr().unwrap();
    server.spawn();
    addr
}

/// Reads replies until one of `kind` arrives.
fn recv_type(ws: &mut Ws, kind: &str) -> Value {
    loop {
        let v = recv(ws);
        if v["type"] == kind {
            return v;
        }
        assert_ne!(v["type"], "error", "unexpected error: {v}");
    }
}

fn load(ws: &mut Ws) -> (Value, Value) {
    send(ws, &json!({"type": "load", "seq": 1}));
    let model = recv(ws);
    assert_eq!(model["type"], "model", "{model}");
    let pose = recv(ws);
    assert_eq!(pose["type"], "pose");
    (model, pose)
}

fn joint_index(model: &Value, name: &str) -> usize {
    model["skeleton"]["joints"]
        .as_array()
        .unwrap()
        .iter()
        .position(|j| j["name"] == name)
        .unwrap()
}

fn position_of(pose: &Value, j: usize) -> [f64; 3] {
    let p = &pose["joints"][j];
    [
        p[0].as_f64().unwrap(),
        p[1].as_f64().unwrap(),
        p[2].as_f64().unwrap(),
    ]
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

#[test]
fn load_then_solve_reaches_the_target_and_traces_the_error() {
    let addr = start();
    let mut ws = connect(addr);
    let (model, pose) = load(&mut ws);
    assert_eq!(model["kind"], "bvh");
    assert_eq!(model["up"], "y");
    let methods = model["methods"].as_array().unwrap();
    let available = |id: &str| {
        methods
            .iter()
            .find(|m| m["id"] == id)
            .map(|m| m["available"] == true)
    };
    for id in ["jt", "pinv", "dls", "sdls", "lm"] {
        assert_eq!(available(id), Some(true), "{id}");
    }
    let w = joint_index(&model, "lWrist");
    let p = position_of(&pose["pose"], w);
    let target = [p[0] + 0.1, p[1] + 0.08, p[2] - 0.05];
    for method in ["dls", "lm", "sdls", "pinv"] {
        send(&mut ws, &json!({"type": "reset"}));
        recv_type(&mut ws, "pose");
        send(
            &mut ws,
            &json!({"type": "solve", "seq": 7, "method": method,
                    "targets": [{"frame": "lWrist", "position": target}], "trace": true}),
        );
        let r = recv_type(&mut ws, "solved");
        assert_eq!(r["seq"], 7);
        assert_eq!(r["method"], method);
        assert_eq!(r["status"], "converged", "{method}: {r}");
        let tol = model["options"]["tolerance"].as_f64().unwrap();
        let at = &r["targets"][0]["position"];
        let at = [
            at[0].as_f64().unwrap(),
            at[1].as_f64().unwrap(),
            at[2].as_f64().unwrap(),
        ];
        assert!(dist(at, target) <= tol, "{method}: {at:?} vs {target:?}");
        assert_eq!(r["targets"][0]["reached"], true);
        // The pose sent back has the wrist at the target too.
        assert!(dist(position_of(&r["pose"], w), target) <= tol);
        // The trace: iteration 0 is the starting error, then one entry per iteration.
        let trace: Vec<f64> = r["trace"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        let iterations = r["iterations"].as_u64().unwrap() as usize;
        assert_eq!(trace.len(), iterations.min(50) + 1, "{method}");
        assert!(
            (trace[0] - dist(p, target)).abs() < 1e-9,
            "{method}: {}",
            trace[0]
        );
        if iterations <= 50 {
            let final_error = r["position_error"].as_f64().unwrap();
            assert!((trace[iterations] - final_error).abs() < 1e-12, "{method}");
        }
    }
}

#[test]
fn base_on_a_planted_toe_and_pose_targets() {
    let addr = start();
    let mut ws = connect(addr);
    let (model, pose) = load(&mut ws);
    let toe = joint_index(&model, "lToeJoint");
    let toe_before = position_of(&pose["pose"], toe);
    let w = joint_index(&model, "rWrist");
    let p = position_of(&pose["pose"], w);
    let q = &pose["pose"]["joints"][w];
    let orientation = [q[3].clone(), q[4].clone(), q[5].clone(), q[6].clone()];
    send(
        &mut ws,
        &json!({"type": "solve", "method": "lm", "base": "lToeJoint_end",
                "targets": [{"frame": "rWrist", "position": [p[0] - 0.1, p[1] + 0.1, p[2]],
                             "orientation": orientation}]}),
    );
    let r = recv_type(&mut ws, "solved");
    assert_eq!(r["status"], "converged", "{r}");
    assert_eq!(r["base"], "lToeJoint_end");
    // The planted foot stayed where it was.
    assert!(dist(position_of(&r["pose"], toe), toe_before) < 1e-6);
}

#[test]
fn an_unreachable_target_is_reported_as_such() {
    let addr = start();
    let mut ws = connect(addr);
    load(&mut ws);
    send(
        &mut ws,
        &json!({"type": "solve", "method": "dls", "base": "lShoulder",
                "targets": [{"frame": "lWrist", "position": [5.0, 5.0, 5.0]}]}),
    );
    let r = recv_type(&mut ws, "solved");
    assert_eq!(r["status"], "unreachable", "{r}");
    assert_eq!(r["targets"][0]["unreachable"], true);
    assert_eq!(r["targets"][0]["reached"], false);
}

#[test]
fn unknown_names_get_near_names() {
    let addr = start();
    let mut ws = connect(addr);
    load(&mut ws);
    send(
        &mut ws,
        &json!({"type": "solve", "seq": 4, "method": "dls",
                "targets": [{"frame": "lWirst", "position": [0, 1, 0]}]}),
    );
    let e = recv(&mut ws);
    assert_eq!(e["type"], "error");
    assert_eq!(e["seq"], 4);
    let near: Vec<&str> = e["near"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap())
        .collect();
    assert!(near.contains(&"lWrist"), "{e}");
    send(
        &mut ws,
        &json!({"type": "solve", "method": "dsl",
                          "targets": [{"frame": "lWrist", "position": [0, 1, 0]}]}),
    );
    let e = recv(&mut ws);
    assert!(
        e["near"].as_array().unwrap().iter().any(|n| n == "dls"),
        "{e}"
    );
    // A method that this build does not have is refused, not faked.
    send(
        &mut ws,
        &json!({"type": "solve", "method": "rig",
                          "targets": [{"frame": "lWrist", "position": [0, 1, 0]}]}),
    );
    let e = recv(&mut ws);
    assert_eq!(e["type"], "error");
    assert!(
        e["message"].as_str().unwrap().contains("not available"),
        "{e}"
    );
}

#[test]
fn hostile_messages_are_refused_and_the_server_keeps_serving() {
    let addr = start();
    let mut ws = connect(addr);
    let (model, pose) = load(&mut ws);
    let deep = "[".repeat(20_000) + &"]".repeat(20_000);
    let long_name = "x".repeat(10_000);
    let target = |pos: Value| {
        json!({"type": "solve", "method": "dls", "targets": [{"frame": "lWrist", "position": pos}]})
            .to_string()
    };
    let hostile: Vec<String> = vec![
        "".into(),
        "not json".into(),
        "null".into(),
        "[]".into(),
        "\"solve\"".into(),
        "{}".into(),
        r#"{"type": null}"#.into(),
        r#"{"type": "fly"}"#.into(),
        r#"{"type": "load", "extra": true}"#.into(),
        r#"{"type": "load", "seq": -1}"#.into(),
        deep,
        format!(r#"{{"type": "solve", "method": "dls", "targets": [{{"frame": "lWrist", "position": {}}}]}}"#,
                "[".repeat(3000) + &"]".repeat(3000)),
        target(json!(["NaN", 0, 0])),
        target(json!([0, 0])),
        target(json!([0, 0, 0, 0])),
        target(json!(null)),
        target(json!([1e300, 0, 0])),
        r#"{"type": "solve", "method": "dls", "targets": [{"frame": "lWrist", "position": [1e999, 0, 0]}]}"#.into(),
        r#"{"type": "solve", "method": "dls", "targets": [{"frame": "lWrist", "position": [-1e999, 0, 0]}]}"#.into(),
        json!({"type": "solve", "method": "dls", "targets": []}).to_string(),
        json!({"type": "solve", "method": "dls", "targets": (0..40).map(|_| json!({"frame": "lWrist", "position": [0, 1, 0]})).collect::<Vec<_>>()}).to_string(),
        json!({"type": "solve", "method": "dls", "targets": [{"frame": long_name, "position": [0, 1, 0]}]}).to_string(),
        json!({"type": "solve", "method": 5, "targets": [{"frame": "lWrist", "position": [0, 1, 0]}]}).to_string(),
        json!({"type": "solve", "method": "dls", "base": "nowhere", "targets": [{"frame": "lWrist", "position": [0, 1, 0]}]}).to_string(),
        json!({"type": "solve", "method": "dls", "targets": [{"frame": "lWrist", "position": [0, 1, 0], "orientation": [0, 0, 0, 0]}]}).to_string(),
        json!({"type": "solve", "method": "dls", "targets": [{"frame": "lWrist", "position": [0, 1, 0], "orientation": [0, 0, "1", 0]}]}).to_string(),
        json!({"type": "solve", "method": "dls", "options": {"tolerance": -1}, "targets": [{"frame": "lWrist", "position": [0, 1, 0]}]}).to_string(),
        json!({"type": "solve", "method": "dls", "options": {"tolerance": 0}, "targets": [{"frame": "lWrist", "position": [0, 1, 0]}]}).to_string(),
        json!({"type": "solve", "method": "dls", "options": {"max_iterations": 0}, "targets": [{"frame": "lWrist", "position": [0, 1, 0]}]}).to_string(),
        json!({"type": "solve", "method": "dls", "options": {"max_iterations": 1_000_000_000u64}, "targets": [{"frame": "lWrist", "position": [0, 1, 0]}]}).to_string(),
        json!({"type": "solve", "method": "dls", "options": {"max_iterations": -3}, "targets": [{"frame": "lWrist", "position": [0, 1, 0]}]}).to_string(),
        json!({"type": "solve", "method": "dls", "options": {"damping": "inf"}, "targets": [{"frame": "lWrist", "position": [0, 1, 0]}]}).to_string(),
        json!({"type": "solve", "method": "dls", "options": {"speed": 1}, "targets": [{"frame": "lWrist", "position": [0, 1, 0]}]}).to_string(),
        json!({"type": "set_joint", "joint": "lKnee", "value": 0.3}).to_string(),
        json!({"type": "set_joint", "joint": "nope", "value": 0.3}).to_string(),
        json!({"type": "set_joint", "joint": "lKnee", "value": "Infinity"}).to_string(),
        json!({"type": "clip_frame", "frame": 1_000_000_000_000u64}).to_string(),
        json!({"type": "clip_frame", "frame": -1}).to_string(),
        json!({"type": "clip_frame", "frame": 1.5}).to_string(),
        json!({"type": "use_clip_frame", "frame": 100_000}).to_string(),
    ];
    for (i, text) in hostile.iter().enumerate() {
        assert!(text.len() <= MAX_MESSAGE_BYTES, "{i}");
        send_text(&mut ws, text);
        let r = recv(&mut ws);
        assert_eq!(
            r["type"],
            "error",
            "message {i} ({}) was not refused: {r}",
            &text[..text.len().min(80)]
        );
        assert!(!r["message"].as_str().unwrap().is_empty());
    }
    // Binary frames are refused too.
    ws.send(Message::binary(vec![0u8, 159, 146, 150])).unwrap();
    assert_eq!(recv(&mut ws)["type"], "error");
    // The pose was left alone by all of it, and the connection still solves.
    send(&mut ws, &json!({"type": "reset"}));
    let after = recv_type(&mut ws, "pose");
    assert_eq!(after["pose"], pose["pose"]);
    let w = joint_index(&model, "lWrist");
    let p = position_of(&pose["pose"], w);
    send(
        &mut ws,
        &json!({"type": "solve", "method": "dls",
                          "targets": [{"frame": "lWrist", "position": [p[0], p[1] + 0.05, p[2]]}]}),
    );
    assert_eq!(recv_type(&mut ws, "solved")["status"], "converged");
}

fn send_text(ws: &mut Ws, text: &str) {
    ws.send(Message::text(text.to_string())).unwrap();
}

#[test]
fn oversized_messages_close_the_connection_and_others_go_on() {
    let addr = start();
    let mut ws = connect(addr);
    load(&mut ws);
    let big = format!(
        r#"{{"type": "load", "pad": "{}"}}"#,
        "x".repeat(MAX_MESSAGE_BYTES + 10)
    );
    let _ = ws.send(Message::text(big));
    let mut closed = false;
    for _ in 0..10 {
        match ws.read() {
            Ok(Message::Close(frame)) => {
                if let Some(f) = frame {
                    assert_eq!(u16::from(f.code), 1009, "{f:?}");
                }
                closed = true;
                break;
            }
            Ok(_) => {}
            Err(_) => {
                closed = true;
                break;
            }
        }
    }
    assert!(
        closed,
        "the server kept a connection that sent an oversized message"
    );
    // The server still serves new connections.
    let mut ws2 = connect(addr);
    load(&mut ws2);
}

#[test]
fn a_flood_of_drag_updates_is_coalesced() {
    let addr = start();
    let mut ws = connect(addr);
    let (model, pose) = load(&mut ws);
    let w = joint_index(&model, "lWrist");
    let p = position_of(&pose["pose"], w);
    let n = 1000u64;
    let target = |i: u64| {
        let t = i as f64 / n as f64;
        [
            p[0] + 0.15 * t,
            p[1] + 0.1 * (t * 6.0).sin(),
            p[2] + 0.1 * t,
        ]
    };
    for i in 1..=n {
        let m = json!({"type": "solve", "seq": i, "method": "dls",
                       "targets": [{"frame": "lWrist", "position": target(i)}]});
        ws.write(Message::text(m.to_string())).unwrap();
        if i % 50 == 0 {
            ws.flush().unwrap();
        }
    }
    ws.flush().unwrap();
    let mut replies = 0;
    let last = loop {
        let r = recv(&mut ws);
        assert_eq!(r["type"], "solved", "{r}");
        replies += 1;
        if r["seq"] == n {
            break r;
        }
    };
    let solves = last["stats"]["solves"].as_u64().unwrap();
    assert_eq!(last["stats"]["messages"].as_u64().unwrap(), n + 1);
    assert_eq!(solves, replies);
    assert!(solves * 5 < n, "{solves} solves for {n} messages");
    assert_eq!(last["stats"]["coalesced"].as_u64().unwrap(), n - solves);
    // The last reply answers the last target.
    let at = &last["targets"][0]["position"];
    let at = [
        at[0].as_f64().unwrap(),
        at[1].as_f64().unwrap(),
        at[2].as_f64().unwrap(),
    ];
    let tol = model["options"]["tolerance"].as_f64().unwrap();
    assert!(dist(at, target(n)) <= tol, "{at:?} vs {:?}", target(n));
    eprintln!("{n} messages, {solves} solves");
}

#[test]
fn clip_frames_carry_foot_contacts() {
    let addr = start();
    let mut ws = connect(addr);
    let (model, _) = load(&mut ws);
    let clip = &model["clips"][0];
    assert_eq!(clip["role"], "clip");
    assert_eq!(clip["frames"], 182);
    assert!((clip["frame_time"].as_f64().unwrap() - 1.0 / 60.0).abs() < 1e-5);
    let mut contact_frames = 0;
    for f in (0..182).step_by(10) {
        send(&mut ws, &json!({"type": "clip_frame", "frame": f}));
        let r = recv_type(&mut ws, "clip_frame");
        assert_eq!(r["frame"], f);
        if !r["clips"][0]["contacts"].as_array().unwrap().is_empty() {
            contact_frames += 1;
        }
    }
    assert!(contact_frames > 3, "{contact_frames}");
    // A frame of the clip can be the pose to solve from.
    send(&mut ws, &json!({"type": "use_clip_frame", "frame": 90}));
    let pose = recv_type(&mut ws, "pose");
    send(&mut ws, &json!({"type": "clip_frame", "frame": 90}));
    let c = recv_type(&mut ws, "clip_frame");
    assert_eq!(pose["pose"]["q"], c["clips"][0]["pose"]["q"]);
}

#[test]
fn serves_only_its_own_assets() {
    let addr = start();
    let page = sinew_view::page_available().is_ok();
    let (code, body) = get(addr, "/");
    assert_eq!(code, if page { 200 } else { 503 }, "{body}");
    assert!(body.contains("text/html"));
    if page {
        assert!(body.contains("/app.js"));
        let (code, body) = get(addr, "/app.js");
        assert_eq!(code, 200);
        assert!(body.contains("text/javascript"));
    }
    assert_eq!(get(addr, "/style.css?v=1").0, 200);
    for path in [
        "/../Cargo.toml",
        "/..%2fCargo.toml",
        "/%2e%2e/%2e%2e/Cargo.toml",
        "//etc/passwd",
        "/etc/passwd",
        "/src/lib.rs",
        "/web/src/main.js",
        "/node_modules/three/package.json",
        "/app.js/",
        "/APP.JS",
        "/favicon.ico",
        "http://example.com/",
        "*",
    ] {
        assert_eq!(get(addr, path).0, 404, "{path}");
    }
    let (code, _) = http(
        addr,
        &format!("POST / HTTP/1.1\r\nHost: {addr}\r\nContent-Length: 0\r\n\r\n"),
    );
    assert_eq!(code, 405);
    assert_eq!(get(addr, "/ws").0, 426);
    let (code, _) = http(addr, "garbage\r\n\r\n");
    assert_eq!(code, 400);
    let huge = format!(
        "GET / HTTP/1.1\r\nHost: {addr}\r\nX: {}\r\n\r\n",
        "a".repeat(40_000)
    );
    assert_eq!(http(addr, &huge).0, 431);
    // Requests for another host name (DNS rebinding) and without a Host are refused.
    assert_eq!(
        http(addr, "GET / HTTP/1.1\r\nHost: evil.example\r\n\r\n").0,
        403
    );
    let port = addr.port();
    assert_eq!(
        http(
            addr,
            &format!("GET / HTTP/1.1\r\nHost: evil.example:{port}\r\n\r\n")
        )
        .0,
        403
    );
    assert_eq!(http(addr, "GET / HTTP/1.1\r\n\r\n").0, 400);
    for host in [
        format!("localhost:{port}"),
        format!("127.0.0.1:{port}"),
        "localhost".into(),
    ] {
        assert_ne!(
            http(
                addr,
                &format!("GET /style.css HTTP/1.1\r\nHost: {host}\r\n\r\n")
            )
            .0,
            403,
            "{host}"
        );
    }
    // A page of another origin may not open the WebSocket.
    let (code, _) = http(
        addr,
        &format!(
            "GET /ws HTTP/1.1\r\nHost: {addr}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n\
             Sec-WebSocket-Version: 13\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n\
             Origin: http://evil.example\r\n\r\n"
        ),
    );
    assert_eq!(code, 403);
    // The same origin may.
    let (code, text) = http(
        addr,
        &format!(
            "GET /ws HTTP/1.1\r\nHost: {addr}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n\
             Sec-WebSocket-Version: 13\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n\
             Origin: http://{addr}\r\n\r\n"
        ),
    );
    assert_eq!(code, 101, "{text}");
    assert!(text.contains("s3pPLMBiTxaQ9kYGzzhZRbK+xOo="));
}

#[test]
fn a_dropped_connection_does_not_stop_the_server() {
    let addr = start();
    {
        let mut ws = connect(addr);
        send(
            &mut ws,
            &json!({"type": "solve", "method": "dls",
                              "targets": [{"frame": "lWrist", "position": [0.3, 1.2, 0.2]}]}),
        );
        // Dropped without reading or closing.
    }
    let mut s = TcpStream::connect(addr).unwrap();
    s.write_all(b"GET /ws HTTP/1.1\r\n").unwrap();
    drop(s);
    let mut ws = connect(addr);
    load(&mut ws);
}

fn start_with(model: &str) -> SocketAddr {
    let scene = Scene::load(Some(model), None, None).expect("the model loads");
    let server = Server::bind(scene, "127.0.0.1", 0).expect("bind");
    let addr = server.local_addr().unwrap();
    server.spawn();
    addr
}

fn frame_pose(model: &Value, pose: &Value, name: &str) -> Value {
    let nj = model["skeleton"]["joints"].as_array().unwrap().len();
    let f = model["skeleton"]["frames"]
        .as_array()
        .unwrap()
        .iter()
        .position(|f| f["name"] == name)
        .unwrap_or_else(|| panic!("no frame {name}"));
    let _ = nj;
    pose["frames"][f].clone()
}

#[test]
fn the_analytic_and_geometric_methods_solve_a_limb() {
    let addr = start();
    let mut ws = connect(addr);
    let (model, pose) = load(&mut ws);
    let w = joint_index(&model, "lWrist");
    let p = position_of(&pose["pose"], w);
    let target = [p[0] + 0.05, p[1] + 0.1, p[2] + 0.05];
    // The shoulder as base turns (its position held); the clavicle held whole leaves the same
    // limb below it.
    for (base, hold) in [("lShoulder", None), ("lTorso_Clavicle", Some("pose"))] {
        for method in ["two-bone", "ccd", "fabrik"] {
            send(&mut ws, &json!({"type": "reset"}));
            recv_type(&mut ws, "pose");
            send(
                &mut ws,
                &json!({"type": "solve", "method": method, "base": base, "hold_base": hold,
                        "targets": [{"frame": "lWrist", "position": target}], "trace": true,
                        "options": {"max_iterations": 500}}),
            );
            let r = recv(&mut ws);
            assert_eq!(r["type"], "solved", "{method} {base}: {r}");
            assert_eq!(r["method"], method);
            assert_eq!(r["status"], "converged", "{method} {base}: {r}");
            assert!(r["trace"].as_array().unwrap().len() >= 2, "{method}");
        }
    }
    // Any other hold is refused with an error reply.
    send(
        &mut ws,
        &json!({"type": "solve", "method": "ccd", "base": "lShoulder", "hold_base": "rotation",
                "targets": [{"frame": "lWrist", "position": target}]}),
    );
    let r = recv(&mut ws);
    assert_eq!(r["type"], "error", "{r}");
    assert!(r["message"].as_str().unwrap().contains("hold_base"), "{r}");
}

#[test]
fn a_robot_arm_with_sliders_and_the_arm_solver() {
    let addr = start_with("panda");
    let mut ws = connect(addr);
    let (model, pose) = load(&mut ws);
    assert_eq!(model["kind"], "urdf");
    assert_eq!(model["up"], "z");
    assert_eq!(model["base"], "panda_link0");
    // Limited joints come with the placement pose that their arcs are drawn in.
    let j1 = joint_index(&model, "panda_joint1");
    assert!(model["skeleton"]["joints"][j1]["limit"]["kind"] == "range");
    assert!(pose["pose"]["placements"][j1].is_array());
    // A slider value beyond the limit is clamped to it.
    let upper = model["skeleton"]["joints"][j1]["limit"]["upper"]
        .as_f64()
        .unwrap();
    send(
        &mut ws,
        &json!({"type": "set_joint", "joint": "panda_joint1", "value": 100.0}),
    );
    let r = recv_type(&mut ws, "pose");
    let qi = model["skeleton"]["joints"][j1]["q_index"].as_u64().unwrap() as usize;
    assert_eq!(r["pose"]["q"][qi].as_f64().unwrap(), upper);
    send(
        &mut ws,
        &json!({"type": "set_joint", "joint": "panda_joint1", "value": 0.2}),
    );
    let r = recv_type(&mut ws, "pose");
    // A pose target a little away from the tool frame: the arm solver and DLS reach it.
    let tcp = frame_pose(&model, &r["pose"], "panda_hand_tcp");
    let t = |k: usize| tcp[k].as_f64().unwrap();
    for method in ["arm", "dls", "lm"] {
        send(
            &mut ws,
            &json!({"type": "solve", "method": method,
                    "targets": [{"frame": "panda_hand_tcp", "position": [t(0) + 0.05, t(1) - 0.05, t(2) + 0.03],
                                 "orientation": [t(3), t(4), t(5), t(6)]}]}),
        );
        let r = recv(&mut ws);
        assert_eq!(r["type"], "solved", "{method}: {r}");
        assert_eq!(r["status"], "converged", "{method}: {r}");
    }
    // The arm solver takes pose goals only, and says so.
    send(
        &mut ws,
        &json!({"type": "solve", "method": "arm",
                "targets": [{"frame": "panda_hand_tcp", "position": [0.3, 0.0, 0.5]}]}),
    );
    let r = recv(&mut ws);
    assert_eq!(r["type"], "error");
    assert!(r["message"].as_str().unwrap().contains("pose"), "{r}");
}

#[test]
fn a_run_of_slider_moves_is_answered_by_one_pose() {
    let addr = start_with("panda");
    let mut ws = connect(addr);
    let (model, _) = load(&mut ws);
    let j = joint_index(&model, "panda_joint2");
    let qi = model["skeleton"]["joints"][j]["q_index"].as_u64().unwrap() as usize;
    let n = 300;
    for i in 0..n {
        let m = json!({"type": "set_joint", "seq": i, "joint": "panda_joint2", "value": i as f64 * 1e-3});
        ws.write(Message::text(m.to_string())).unwrap();
    }
    ws.flush().unwrap();
    let mut poses = 0;
    loop {
        let r = recv_type(&mut ws, "pose");
        poses += 1;
        if r["seq"] == n - 1 {
            // Every move was applied, in order: the last value stands.
            assert!((r["pose"]["q"][qi].as_f64().unwrap() - (n - 1) as f64 * 1e-3).abs() < 1e-12);
            break;
        }
    }
    assert!(poses * 5 < n, "{poses} pose replies for {n} slider moves");
}

#[test]
fn the_pose_prior_method_pulls_toward_trained_poses() {
    let addr = start();
    let mut ws = connect(addr);
    let (model, pose) = load(&mut ws);
    let prior = model["methods"]
        .as_array()
        .unwrap()
        .iter()
        .find(|m| m["id"] == "prior")
        .unwrap()
        .clone();
    assert_eq!(prior["available"], true, "{prior}");
    let w = joint_index(&model, "lWrist");
    let p = position_of(&pose["pose"], w);
    let target = [p[0] + 0.1, p[1] + 0.15, p[2] + 0.1];
    send(
        &mut ws,
        &json!({"type": "solve", "method": "prior", "trace": true,
                "options": {"prior_weight": 1e-6, "max_iterations": 200},
                "targets": [{"frame": "lWrist", "position": target}]}),
    );
    let r = recv_type(&mut ws, "solved");
    assert_eq!(r["method"], "prior");
    assert_eq!(r["status"], "converged", "{r}");
    eprintln!(
        "prior: {} iterations, {:.0} us",
        r["iterations"],
        r["time_us"].as_f64().unwrap()
    );
    assert!(r["trace"].as_array().unwrap().len() >= 2);
    // A weight that is not positive is refused.
    send(
        &mut ws,
        &json!({"type": "solve", "method": "prior", "options": {"prior_weight": 0},
                "targets": [{"frame": "lWrist", "position": target}]}),
    );
    assert_eq!(recv(&mut ws)["type"], "error");
    // The robot has no prior: the method is listed as unavailable and refused.
    let addr = start_with("panda");
    let mut ws = connect(addr);
    let (model, _) = load(&mut ws);
    let prior = model["methods"]
        .as_array()
        .unwrap()
        .iter()
        .find(|m| m["id"] == "prior")
        .unwrap()
        .clone();
    assert_eq!(prior["available"], false, "{prior}");
    send(
        &mut ws,
        &json!({"type": "solve", "method": "prior",
                "targets": [{"frame": "panda_hand_tcp", "position": [0.3, 0.0, 0.5]}]}),
    );
    let e = recv(&mut ws);
    assert!(
        e["message"].as_str().unwrap().contains("not available"),
        "{e}"
    );
}

#[test]
fn a_glb_clip_shows_as_the_bvh_it_was_written_from() {
    let repo = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let src = repo.join("data/bvh/games105_run_forward.bvh");
    let bvh =
        sinew::io::bvh::load_bvh(&src, &sinew::io::bvh::BvhOptions::default()).expect("loads");
    let bytes =
        sinew::io::gltf::write_new(&bvh.model, &bvh.clip.frames, bvh.clip.frame_time, "run")
            .expect("writes");
    let dir = std::env::temp_dir().join(format!("sinew-view-glb-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let glb = dir.join("run.glb");
    std::fs::write(&glb, bytes).unwrap();
    let mut from_bvh = connect(start_with(src.to_str().unwrap()));
    let mut from_glb = connect(start_with(glb.to_str().unwrap()));
    let (mb, rest) = load(&mut from_bvh);
    let (mg, _) = load(&mut from_glb);
    assert_eq!(mg["clips"][0]["frames"], bvh.clip.frames.len());
    let names = |m: &Value| -> Vec<String> {
        m["skeleton"]["joints"]
            .as_array()
            .unwrap()
            .iter()
            .map(|j| j["name"].as_str().unwrap().to_string())
            .collect()
    };
    assert_eq!(names(&mb), names(&mg));
    // The GLB holds 32-bit floats: positions agree to their precision of the figure's size.
    let size = (0..names(&mb).len())
        .map(|j| dist(position_of(&rest["pose"], j), [0.0; 3]))
        .fold(1.0, f64::max);
    for f in [0, 22, 44] {
        let mut poses = Vec::new();
        for ws in [&mut from_bvh, &mut from_glb] {
            send(ws, &json!({"type": "clip_frame", "frame": f}));
            let r = recv_type(ws, "clip_frame");
            assert_eq!(r["clips"][0]["frame"], f);
            poses.push(r["clips"][0]["pose"].clone());
        }
        for j in 0..names(&mb).len() {
            let d = dist(position_of(&poses[0], j), position_of(&poses[1], j));
            assert!(d <= 1e-5 * size, "frame {f}, joint {j}: {d}");
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}
