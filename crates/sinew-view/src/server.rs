//! The HTTP server on `std::net`: one thread per connection, the embedded page, and the
//! WebSocket at `/ws`.
//!
//! Plain requests and WebSocket sessions have separate limits ([`Limits`]): a connection holds a
//! request slot while its head is read and answered (at most [`HEAD_TIMEOUT`] for the head), and
//! trades it for a WebSocket slot when it upgrades. So open WebSockets, idle or not, never make
//! the page itself unreachable; and a WebSocket that sends no message for
//! [`Limits::idle_timeout`] is closed, which frees its slot.

use crate::assets;
use crate::protocol::{MAX_MESSAGE_BYTES, Refusal, parse_request};
use crate::scene::Scene;
use crate::session::{Batch, Session};
use std::io::{self, Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream, ToSocketAddrs};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};
use tungstenite::protocol::frame::coding::CloseCode;
use tungstenite::protocol::{CloseFrame, Role, WebSocketConfig};
use tungstenite::{Message, WebSocket};

/// Largest request head (request line and headers) read [bytes].
const MAX_HEAD_BYTES: usize = 16 * 1024;
/// Most messages read in one batch before the batch is answered.
const MAX_BATCH: usize = 4096;
/// How long a client may take to send its whole request head.
pub const HEAD_TIMEOUT: Duration = Duration::from_secs(10);
/// How long a write to a client may block.
const WRITE_TIMEOUT: Duration = Duration::from_secs(10);
/// How long the accept loop may block writing a 503 to a connection it has no slot for.
const REFUSAL_WRITE_TIMEOUT: Duration = Duration::from_secs(1);
/// The close code sent to a WebSocket closed for being idle (an application code, like HTTP's
/// 408 Request Timeout).
pub const IDLE_CLOSE_CODE: u16 = 4408;

/// How many connections a server serves at once, and how long a WebSocket may stay silent.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limits {
    /// Most plain HTTP requests (and WebSocket handshakes) read or answered at once; a
    /// connection beyond it is answered 503 at once. Each has at most [`HEAD_TIMEOUT`] to send
    /// its request head. Default 64.
    pub max_requests: usize,
    /// Most open WebSocket sessions; one more is answered 503 (plain requests are not
    /// affected). Default 64.
    pub max_websockets: usize,
    /// A WebSocket session that sends no message for this long is closed with code
    /// [`IDLE_CLOSE_CODE`], freeing its slot. Any message counts, a `heartbeat` included (the
    /// page sends one every 10 s). Default 30 s.
    pub idle_timeout: Duration,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_requests: 64,
            max_websockets: 64,
            idle_timeout: Duration::from_secs(30),
        }
    }
}

/// One taken slot of a limited pool; dropping it frees the slot.
struct Slot(Arc<AtomicUsize>);

impl Slot {
    /// A slot of `pool` when fewer than `max` are taken.
    fn take(pool: &Arc<AtomicUsize>, max: usize) -> Option<Slot> {
        pool.fetch_update(Ordering::SeqCst, Ordering::SeqCst, |n| {
            (n < max).then_some(n + 1)
        })
        .ok()
        .map(|_| Slot(Arc::clone(pool)))
    }
}

impl Drop for Slot {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::SeqCst);
    }
}

/// What every connection's thread shares.
struct Shared {
    scene: Arc<Scene>,
    limits: Limits,
    /// True when listening on a loopback address: then only requests for a loopback host name
    /// are answered.
    loopback: bool,
    websockets: Arc<AtomicUsize>,
}

/// A bound server, ready to run.
pub struct Server {
    listener: TcpListener,
    scene: Arc<Scene>,
    limits: Limits,
    requests: Arc<AtomicUsize>,
}

impl Server {
    /// Binds `host:port` (port 0 picks a free port) for `scene`, with the default [`Limits`].
    pub fn bind(scene: Scene, host: &str, port: u16) -> io::Result<Server> {
        let addrs: Vec<SocketAddr> = (host, port).to_socket_addrs()?.collect();
        Server::bind_addrs(scene, &addrs)
    }

    /// Binds the first of `addrs` that can be bound, with the default [`Limits`].
    pub fn bind_addrs(scene: Scene, addrs: &[SocketAddr]) -> io::Result<Server> {
        let listener = TcpListener::bind(addrs)?;
        Ok(Server {
            listener,
            scene: Arc::new(scene),
            limits: Limits::default(),
            requests: Arc::new(AtomicUsize::new(0)),
        })
    }

    /// The same server with other limits.
    pub fn with_limits(mut self, limits: Limits) -> Server {
        self.limits = limits;
        self
    }

    /// True when it listens on a loopback address (this machine only).
    pub fn is_loopback(&self) -> bool {
        self.listener
            .local_addr()
            .map_or(true, |a| a.ip().is_loopback())
    }

    /// The address it listens on.
    pub fn local_addr(&self) -> io::Result<SocketAddr> {
        self.listener.local_addr()
    }

    /// The page's URL, `http://HOST:PORT/`.
    pub fn url(&self) -> io::Result<String> {
        Ok(format!("http://{}/", self.local_addr()?))
    }

    /// Serves until the process ends: each connection on its own thread.
    pub fn run(self) -> io::Result<()> {
        let shared = Arc::new(Shared {
            scene: Arc::clone(&self.scene),
            limits: self.limits,
            loopback: self.is_loopback(),
            websockets: Arc::new(AtomicUsize::new(0)),
        });
        for stream in self.listener.incoming() {
            let mut stream = match stream {
                Ok(s) => s,
                // A connection that failed before it was accepted: keep serving.
                Err(_) => continue,
            };
            let Some(slot) = Slot::take(&self.requests, self.limits.max_requests) else {
                let _ = stream.set_write_timeout(Some(REFUSAL_WRITE_TIMEOUT));
                let _ = respond(
                    &mut stream,
                    503,
                    "text/plain",
                    b"too many requests at once; try again\n",
                    false,
                );
                continue;
            };
            let shared = Arc::clone(&shared);
            // A thread that cannot be started drops the stream and the slot with the closure.
            let _ = std::thread::Builder::new()
                .name("sinew-view-conn".into())
                .spawn(move || {
                    let _ = connection(stream, &shared, slot);
                });
        }
        Ok(())
    }

    /// Runs the server on a thread of its own.
    pub fn spawn(self) -> std::thread::JoinHandle<io::Result<()>> {
        std::thread::spawn(move || self.run())
    }
}

fn status_text(code: u16) -> &'static str {
    match code {
        200 => "OK",
        400 => "Bad Request",
        403 => "Forbidden",
        404 => "Not Found",
        405 => "Method Not Allowed",
        426 => "Upgrade Required",
        431 => "Request Header Fields Too Large",
        503 => "Service Unavailable",
        _ => "Error",
    }
}

fn respond(
    stream: &mut TcpStream,
    code: u16,
    mime: &str,
    body: &[u8],
    head_only: bool,
) -> io::Result<()> {
    let head = format!(
        "HTTP/1.1 {code} {}\r\nContent-Type: {mime}\r\nContent-Length: {}\r\n\
         Cache-Control: no-store\r\nX-Content-Type-Options: nosniff\r\n\
         Referrer-Policy: no-referrer\r\nConnection: close\r\n\r\n",
        status_text(code),
        body.len()
    );
    stream.write_all(head.as_bytes())?;
    if !head_only {
        stream.write_all(body)?;
    }
    stream.flush()
}

/// Reads the request head within [`HEAD_TIMEOUT`] in all; returns it and any bytes read past
/// it.
fn read_head(stream: &mut TcpStream) -> io::Result<Option<(Vec<u8>, Vec<u8>)>> {
    let deadline = Instant::now() + HEAD_TIMEOUT;
    let mut buf = Vec::with_capacity(1024);
    let mut chunk = [0u8; 1024];
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return Err(io::Error::new(
                io::ErrorKind::TimedOut,
                "request head too slow",
            ));
        }
        stream.set_read_timeout(Some(left))?;
        let n = stream.read(&mut chunk)?;
        if n == 0 {
            return Ok(None);
        }
        let start = buf.len().saturating_sub(3);
        buf.extend_from_slice(&chunk[..n]);
        if let Some(i) = buf[start..].windows(4).position(|w| w == b"\r\n\r\n") {
            let end = start + i + 4;
            let rest = buf.split_off(end);
            return Ok(Some((buf, rest)));
        }
        if buf.len() > MAX_HEAD_BYTES {
            return Err(io::Error::new(io::ErrorKind::InvalidData, "head too large"));
        }
    }
}

fn header<'a>(req: &'a httparse::Request, name: &str) -> Option<&'a str> {
    req.headers
        .iter()
        .find(|h| h.name.eq_ignore_ascii_case(name))
        .and_then(|h| std::str::from_utf8(h.value).ok())
        .map(str::trim)
}

fn has_token(value: Option<&str>, token: &str) -> bool {
    value.is_some_and(|v| v.split(',').any(|t| t.trim().eq_ignore_ascii_case(token)))
}

/// True for a `Host` header naming this machine: `localhost` or a loopback address, with or
/// without a port.
fn is_loopback_host(host: &str) -> bool {
    let name = match host.strip_prefix('[') {
        Some(rest) => rest.split(']').next().unwrap_or(""),
        None => host.split(':').next().unwrap_or(""),
    };
    name.eq_ignore_ascii_case("localhost")
        || name
            .parse::<std::net::IpAddr>()
            .is_ok_and(|ip| ip.is_loopback())
}

/// Serves one connection; `slot` is its request slot.
fn connection(mut stream: TcpStream, shared: &Shared, slot: Slot) -> io::Result<()> {
    stream.set_write_timeout(Some(WRITE_TIMEOUT))?;
    let (head, rest) = match read_head(&mut stream) {
        Ok(Some(x)) => x,
        Ok(None) => return Ok(()),
        Err(e) if e.kind() == io::ErrorKind::InvalidData => {
            return respond(
                &mut stream,
                431,
                "text/plain",
                b"request head too large\n",
                false,
            );
        }
        Err(e) => return Err(e),
    };
    let mut headers = [httparse::EMPTY_HEADER; 64];
    let mut req = httparse::Request::new(&mut headers);
    match req.parse(&head) {
        Ok(httparse::Status::Complete(_)) => {}
        _ => return respond(&mut stream, 400, "text/plain", b"bad request\n", false),
    }
    // Listening on loopback, answer only requests addressed to this machine by name: a page
    // whose own host name was made to point here (DNS rebinding) is refused.
    match header(&req, "Host") {
        None => {
            return respond(
                &mut stream,
                400,
                "text/plain",
                b"a Host header is needed\n",
                false,
            );
        }
        Some(h) if shared.loopback && !is_loopback_host(h) => {
            return respond(
                &mut stream,
                403,
                "text/plain",
                b"this server answers only to localhost and 127.0.0.1\n",
                false,
            );
        }
        Some(_) => {}
    }
    let method = req.method.unwrap_or("");
    let target = req.path.unwrap_or("");
    let path = target.split(['?', '#']).next().unwrap_or("");
    let head_only = method == "HEAD";
    if method != "GET" && !head_only {
        return respond(
            &mut stream,
            405,
            "text/plain",
            b"method not allowed\n",
            false,
        );
    }
    if path == "/ws" {
        return websocket(stream, &req, rest, shared, slot);
    }
    match assets::find(path) {
        Some(a) => {
            if (a.path == "/" || a.path == "/index.html")
                && let Err(why) = assets::page_status()
            {
                let body = format!(
                    "<!doctype html><meta charset=utf-8><title>sinew view</title><p>{}</p>\n",
                    html_escape(why)
                );
                return respond(
                    &mut stream,
                    503,
                    "text/html; charset=utf-8",
                    body.as_bytes(),
                    head_only,
                );
            }
            respond(&mut stream, 200, a.mime, a.body, head_only)
        }
        None => respond(&mut stream, 404, "text/plain", b"not found\n", head_only),
    }
}

fn html_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// Completes the WebSocket handshake and runs the session, on a WebSocket slot instead of the
/// request slot.
fn websocket(
    mut stream: TcpStream,
    req: &httparse::Request,
    rest: Vec<u8>,
    shared: &Shared,
    request_slot: Slot,
) -> io::Result<()> {
    let upgrade = header(req, "Upgrade").is_some_and(|u| u.eq_ignore_ascii_case("websocket"));
    let connection = has_token(header(req, "Connection"), "upgrade");
    let version = header(req, "Sec-WebSocket-Version") == Some("13");
    let key = header(req, "Sec-WebSocket-Key").filter(|k| !k.is_empty());
    let (true, true, true, Some(key)) = (upgrade, connection, version, key) else {
        return respond(
            &mut stream,
            426,
            "text/plain",
            b"a WebSocket upgrade is needed here\n",
            false,
        );
    };
    // A page from another site must not drive this server: a browser always sends Origin,
    // and it must name this host.
    if let Some(origin) = header(req, "Origin") {
        let host = header(req, "Host").unwrap_or("");
        if origin != format!("http://{host}") {
            return respond(
                &mut stream,
                403,
                "text/plain",
                b"cross-origin WebSocket refused\n",
                false,
            );
        }
    }
    let Some(_slot) = Slot::take(&shared.websockets, shared.limits.max_websockets) else {
        let body = format!(
            "{} viewer connections are open, the most this server keeps; close a viewer tab \
             (an idle one is closed after {} s)\n",
            shared.limits.max_websockets,
            shared.limits.idle_timeout.as_secs_f64()
        );
        return respond(&mut stream, 503, "text/plain", body.as_bytes(), false);
    };
    drop(request_slot);
    let accept = tungstenite::handshake::derive_accept_key(key.as_bytes());
    let head = format!(
        "HTTP/1.1 101 Switching Protocols\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n\
         Sec-WebSocket-Accept: {accept}\r\n\r\n"
    );
    stream.write_all(head.as_bytes())?;
    stream.flush()?;
    stream.set_nodelay(true)?;
    let config = WebSocketConfig::default()
        .max_message_size(Some(MAX_MESSAGE_BYTES))
        .max_frame_size(Some(MAX_MESSAGE_BYTES));
    let mut ws = WebSocket::from_partially_read(stream, rest, Role::Server, Some(config));
    run_session(
        &mut ws,
        Session::new(Arc::clone(&shared.scene)),
        shared.limits.idle_timeout,
    );
    Ok(())
}

/// What a read gave.
enum Got {
    /// A message to answer was added to the batch, or a control frame was handled.
    Some,
    /// Nothing more is waiting.
    Empty,
    /// The connection is over.
    Closed,
}

fn read_into(ws: &mut WebSocket<TcpStream>, session: &mut Session, batch: &mut Batch) -> Got {
    match ws.read() {
        Ok(Message::Text(t)) => {
            session.push(batch, parse_request(t.as_str()));
            Got::Some
        }
        Ok(Message::Binary(_)) => {
            session.push(
                batch,
                Err((
                    None,
                    Refusal::new("binary messages are not accepted; send JSON text"),
                )),
            );
            Got::Some
        }
        Ok(Message::Close(_)) => Got::Closed,
        Ok(_) => Got::Some,
        // Nothing waiting (non-blocking), or the read timeout passed.
        Err(tungstenite::Error::Io(e))
            if matches!(
                e.kind(),
                io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut
            ) =>
        {
            Got::Empty
        }
        Err(tungstenite::Error::Capacity(_)) => {
            let _ = ws.close(Some(CloseFrame {
                code: CloseCode::Size,
                reason: format!("messages are limited to {MAX_MESSAGE_BYTES} bytes").into(),
            }));
            let _ = ws.flush();
            Got::Closed
        }
        Err(_) => Got::Closed,
    }
}

/// Waits for a message and adds it to the batch; closes the connection (code
/// [`IDLE_CLOSE_CODE`]) when none comes within `idle` of `last`, the time of the last message.
fn wait_for_message(
    ws: &mut WebSocket<TcpStream>,
    session: &mut Session,
    batch: &mut Batch,
    last: Instant,
    idle: Duration,
) -> Got {
    loop {
        let left = idle.saturating_sub(last.elapsed());
        if left.is_zero() {
            let _ = ws.get_ref().set_write_timeout(Some(REFUSAL_WRITE_TIMEOUT));
            let _ = ws.close(Some(CloseFrame {
                code: CloseCode::from(IDLE_CLOSE_CODE),
                reason: format!(
                    "no message for {} s; the page sends a heartbeat to stay connected",
                    idle.as_secs_f64()
                )
                .into(),
            }));
            let _ = ws.flush();
            return Got::Closed;
        }
        if ws.get_ref().set_read_timeout(Some(left)).is_err() {
            return Got::Closed;
        }
        match read_into(ws, session, batch) {
            Got::Empty => {}
            got => return got,
        }
    }
}

/// Waits for a message (at most `idle`), reads every message already waiting, answers the
/// batch, and repeats.
fn run_session(ws: &mut WebSocket<TcpStream>, mut session: Session, idle: Duration) {
    let mut last = Instant::now();
    loop {
        let mut batch = Batch::default();
        let mut closed = match wait_for_message(ws, &mut session, &mut batch, last, idle) {
            Got::Closed => true,
            Got::Some | Got::Empty => false,
        };
        last = Instant::now();
        if !closed && ws.get_ref().set_nonblocking(true).is_ok() {
            for _ in 1..MAX_BATCH {
                match read_into(ws, &mut session, &mut batch) {
                    Got::Some => {}
                    Got::Empty => break,
                    Got::Closed => {
                        closed = true;
                        break;
                    }
                }
            }
            if ws.get_ref().set_nonblocking(false).is_err() {
                return;
            }
        }
        for reply in session.finish(batch) {
            let text = match serde_json::to_string(&reply) {
                Ok(t) => t,
                Err(_) => continue,
            };
            if ws.send(Message::text(text)).is_err() {
                return;
            }
        }
        if closed {
            let _ = ws.flush();
            return;
        }
    }
}
