//! The server's connection limits: open WebSockets, idle or not, never lock out plain requests;
//! an idle WebSocket is closed after the idle timeout and its slot is freed; heartbeats keep a
//! connection open; on a non-loopback address the Host check is off, as the warning says.

use serde_json::{Value, json};
use sinew_view::{IDLE_CLOSE_CODE, Limits, Scene, Server, network_warning};

use std::net::{SocketAddr, TcpStream};
use std::thread::sleep;
use std::time::Duration;
use tungstenite::protocol::frame::coding::CloseCode;
use tungstenite::{Message, WebSocket, stream::MaybeTlsStream};

mod common;
use common::{get, http};

type Ws = WebSocket<MaybeTlsStream<TcpStream>>;

/// Polls of a condition, `POLL` apart: 30 s in all, far beyond any timeout configured here.
const POLLS: usize = 600;
const POLL: Duration = Duration::from_millis(50);

fn start(host: &str, limits: Limits) -> SocketAddr {
    let scene = Scene::load(None, None, None).expect("the built-in humanoid loads");
    let server = Server::bind(scene, host, 0)
        .expect("bind")
        .with_limits(limits);
    let addr = server.local_addr().unwrap();
    server.spawn();
    addr
}

fn try_connect(addr: SocketAddr) -> Result<Ws, tungstenite::Error> {
    let (ws, _) = tungstenite::connect(format!("ws://{addr}/ws"))?;
    if let MaybeTlsStream::Plain(s) = ws.get_ref() {
        s.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
    }
    Ok(ws)
}

fn connect(addr: SocketAddr) -> Ws {
    try_connect(addr).expect("a WebSocket connection")
}

/// The status and text of the answer to a WebSocket handshake from this origin, refused or not
/// (the connection is dropped after the head).
fn refused(addr: SocketAddr) -> (u16, String) {
    upgrade_at(addr, &addr.to_string(), &format!("http://{addr}"))
}

/// Connects once a slot is free (polling), or panics.
fn connect_when_free(addr: SocketAddr) -> Ws {
    for _ in 0..POLLS {
        if let Ok(ws) = try_connect(addr) {
            return ws;
        }
        sleep(POLL);
    }
    panic!("no WebSocket slot came free");
}

fn send(ws: &mut Ws, v: &Value) {
    ws.send(Message::text(v.to_string())).unwrap();
}

/// The first text message, or `None` when the connection is closed; the close frame's code goes
/// to `close`.
fn next_text(ws: &mut Ws, close: &mut Option<CloseCode>) -> Option<Value> {
    loop {
        match ws.read() {
            Ok(Message::Text(t)) => return Some(serde_json::from_str(t.as_str()).unwrap()),
            Ok(Message::Close(c)) => *close = c.map(|c| c.code),
            Ok(_) => {}
            Err(_) => return None,
        }
    }
}

/// Reads until the server closes; returns the close code it sent.
fn wait_closed(ws: &mut Ws) -> Option<CloseCode> {
    let mut close = None;
    if let Some(v) = next_text(ws, &mut close) {
        panic!("a message on an idle connection: {v}");
    }
    close
}

#[test]
fn idle_websockets_at_the_limit_do_not_lock_out_the_page() {
    let limits = Limits::default();
    let addr = start("127.0.0.1", limits);
    let open: Vec<Ws> = (0..limits.max_websockets).map(|_| connect(addr)).collect();
    // Every WebSocket slot is taken; the page and its files are still served, again and again
    // (more requests than there are request slots, so none is held).
    let page = sinew_view::page_available().is_ok();
    for _ in 0..2 * limits.max_requests {
        assert_eq!(get(addr, "/style.css").0, 200);
    }
    let (code, body) = get(addr, "/");
    assert_eq!(code, if page { 200 } else { 503 }, "{body}");
    if page {
        assert!(body.contains("/app.js"), "{body}");
        assert_eq!(get(addr, "/app.js").0, 200);
    }
    // One WebSocket more is refused, with a reason.
    let (code, body) = refused(addr);
    assert_eq!(code, 503);
    assert!(
        body.contains(&format!("{} viewer connections", limits.max_websockets)),
        "{body}"
    );
    // Closing one frees its slot.
    let mut open = open;
    let mut first = open.remove(0);
    first.close(None).unwrap();
    let _ = first.flush();
    drop(first);
    let mut ws = connect_when_free(addr);
    send(&mut ws, &json!({"type": "load", "seq": 1}));
    let mut close = None;
    let reply = next_text(&mut ws, &mut close).expect("a reply");
    assert_eq!(reply["type"], "model");
    drop(open);
}

#[test]
fn an_idle_websocket_is_closed_and_its_slot_freed() {
    let limits = Limits {
        max_websockets: 2,
        idle_timeout: Duration::from_secs(1),
        ..Limits::default()
    };
    let addr = start("127.0.0.1", limits);
    let mut a = connect(addr);
    let mut b = connect(addr);
    // Both slots are taken (each has just sent a message, so neither is idle): a third is
    // refused.
    send(&mut a, &json!({"type": "heartbeat"}));
    send(&mut b, &json!({"type": "heartbeat"}));
    assert_eq!(refused(addr).0, 503);
    // Silent, both are closed by the server with the idle code.
    assert_eq!(wait_closed(&mut a), Some(CloseCode::from(IDLE_CLOSE_CODE)));
    assert_eq!(wait_closed(&mut b), Some(CloseCode::from(IDLE_CLOSE_CODE)));
    // Their slots are free again.
    let mut c = connect_when_free(addr);
    let mut d = connect_when_free(addr);
    for ws in [&mut c, &mut d] {
        send(ws, &json!({"type": "load"}));
        let mut close = None;
        assert_eq!(next_text(ws, &mut close).expect("a reply")["type"], "model");
    }
}

#[test]
fn heartbeats_keep_a_connection_open_past_the_idle_timeout() {
    let limits = Limits {
        idle_timeout: Duration::from_millis(400),
        ..Limits::default()
    };
    let addr = start("127.0.0.1", limits);
    let mut idle = connect(addr);
    let mut alive = connect(addr);
    // Heartbeats a quarter of the timeout apart, until the silent connection, opened at the
    // same time, has been closed for being idle: the timeout has then passed on the server.
    let watcher = std::thread::spawn(move || wait_closed(&mut idle));
    let mut beats = 0;
    while !watcher.is_finished() {
        assert!(beats < POLLS, "the idle connection was never closed");
        send(&mut alive, &json!({"type": "heartbeat", "seq": beats}));
        beats += 1;
        sleep(limits.idle_timeout / 4);
    }
    assert_eq!(
        watcher.join().unwrap(),
        Some(CloseCode::from(IDLE_CLOSE_CODE))
    );
    // And a few timeouts more.
    for _ in 0..12 {
        send(&mut alive, &json!({"type": "heartbeat"}));
        sleep(limits.idle_timeout / 4);
    }
    // The heartbeats got no replies and the connection still answers.
    send(&mut alive, &json!({"type": "load", "seq": 7}));
    let mut close = None;
    let reply = next_text(&mut alive, &mut close).expect("the connection is open");
    assert_eq!(reply["type"], "model", "{reply}");
    assert_eq!(reply["seq"], 7);
    assert_eq!(reply["stats"]["messages"], beats + 12 + 1);
}

#[test]
fn on_a_network_address_the_host_check_is_off_as_the_warning_says() {
    let loopback: SocketAddr = "127.0.0.1:8088".parse().unwrap();
    assert_eq!(network_warning(loopback), None);
    assert_eq!(network_warning("[::1]:8088".parse().unwrap()), None);
    let any: SocketAddr = "0.0.0.0:8088".parse().unwrap();
    let w = network_warning(any).expect("a warning for 0.0.0.0");
    assert!(w.contains("reachable from the network"), "{w}");
    assert!(w.contains("Host check is off"), "{w}");
    assert!(w.contains("0.0.0.0:8088"), "{w}");

    // What the warning says, on a server listening on every address (reached here over
    // loopback): a request for another host name is answered ...
    let addr = start("0.0.0.0", Limits::default());
    let local = SocketAddr::from(([127, 0, 0, 1], addr.port()));
    let (code, text) = http(
        local,
        "GET /style.css HTTP/1.1\r\nHost: evil.example\r\n\r\n",
    );
    assert_eq!(code, 200, "{text}");
    // ... a WebSocket from a page whose Origin is not the Host it asked for is refused ...
    assert_eq!(
        upgrade_at(local, "evil.example:8088", "http://other.example").0,
        403
    );
    // ... and one from a site whose name points here is accepted.
    assert_eq!(
        upgrade_at(local, "evil.example:8088", "http://evil.example:8088").0,
        101
    );
    // While on loopback that request is refused.
    let lo = start("127.0.0.1", Limits::default());
    assert_eq!(
        upgrade_at(lo, "evil.example:8088", "http://evil.example:8088").0,
        403
    );
}

/// Sends a WebSocket handshake with these `Host` and `Origin` headers; the answer's status and
/// text.
fn upgrade_at(addr: SocketAddr, host: &str, origin: &str) -> (u16, String) {
    http(
        addr,
        &format!(
            "GET /ws HTTP/1.1\r\nHost: {host}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n\
             Sec-WebSocket-Version: 13\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n\
             Origin: {origin}\r\n\r\n"
        ),
    )
}
