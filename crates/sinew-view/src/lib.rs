//! # sinew-view
//!
//! An interactive viewer for sinew: a local web server whose page draws the model with three.js
//! (bones, joints, frames, a ground grid, an orbit camera, joint-limit arcs and cones), lets you
//! drag any number of targets with a gizmo, pick the base joint and the method and its options,
//! plays BVH clips with their foot contacts, moves robot joints with sliders, and draws a
//! chain's sampled workspace as a point cloud coloured by dexterity ([`Scene::with_workspace`]).
//!
//! ```no_run
//! let opts = sinew_view::ViewOptions::default(); // the built-in humanoid on 127.0.0.1
//! sinew_view::serve(&opts)?; // prints http://127.0.0.1:PORT/ and serves until killed
//! # Ok::<(), sinew_view::ViewError>(())
//! ```
//!
//! ## Where the solving runs, and why
//!
//! Every solve runs in sinew itself, in this process: the page sends the target state over a
//! WebSocket ([`protocol`]) and draws the pose that comes back. The alternative, sinew compiled
//! to WebAssembly inside the page, was not taken because:
//!
//! - the server already owns what a solve needs: the model files, the clips and the pose priors
//!   are read from disk by the same loaders as the `sinew` command, with no upload step;
//! - the protocol is testable without a browser: the tests connect with a WebSocket client from
//!   Rust and send targets, hostile messages and floods of drag updates;
//! - a fresh machine needs no wasm toolchain (no extra target, no wasm-bindgen): only Node.js
//!   and npm, to bundle the page's JavaScript.
//!
//! The cost is a round trip per solve, which on the loopback interface is far below a frame.
//! A drag sends updates faster than they can be answered; the server reads everything that is
//! waiting before each solve and solves only the latest target state.
//!
//! ## The page
//!
//! The page (`web/`: `index.html`, `style.css`, `src/main.js`) is bundled by `build.rs` with
//! esbuild from the npm packages pinned in `web/package-lock.json` (three.js and esbuild,
//! installed by `npm ci` when `web/node_modules` is missing) and embedded in the binary. Without
//! Node.js and npm the crate still builds; [`serve`] then fails with [`ViewError::PageMissing`].
//!
//! The server answers only with its own embedded files, found by exact path (`/`, `/app.js`,
//! `/style.css`); no URL is ever turned into a file system path. It listens on 127.0.0.1 unless
//! another host is given, refuses WebSocket connections from pages of other origins, and, on
//! loopback, requests addressed to any host name but `localhost` or a loopback address (so a
//! site whose name was re-pointed at 127.0.0.1 cannot reach it). On any other address that Host
//! check is off and [`serve`] says so on standard error ([`network_warning`]).
//!
//! Plain requests for the page and WebSocket sessions have separate limits ([`Limits`]), so open
//! viewer tabs never lock the page out; a WebSocket silent for 30 s is closed (the page sends a
//! heartbeat every 10 s).
#![warn(missing_docs)]
#![deny(unsafe_code)]

mod assets;
mod cloud;
mod methods;
pub mod protocol;
mod retarget;
mod scene;
mod server;
mod session;

pub use cloud::{MAX_VIEW_SAMPLES, WorkspaceSpec};
pub use scene::{BUILTINS, LoadError, Scene};
pub use server::{HEAD_TIMEOUT, IDLE_CLOSE_CODE, Limits, Server};

use std::io::Write;
use std::net::{SocketAddr, ToSocketAddrs};
use std::path::PathBuf;

/// What to show and where to listen.
#[derive(Clone, Debug, PartialEq)]
pub struct ViewOptions {
    /// A built-in model name (`humanoid`, `panda`) or a `.bvh` / `.urdf` path. Default: the clip's
    /// own skeleton when `clip` is given, else the built-in humanoid.
    pub model: Option<String>,
    /// A BVH clip to play (default: the model's own clip, if it is a BVH file).
    pub clip: Option<PathBuf>,
    /// A second BVH clip to show beside or over the first (e.g. an edited version).
    pub compare: Option<PathBuf>,
    /// A retarget to show instead: a BVH clip and the target it is retargeted onto (a robot or
    /// BVH character, a built-in name or a file), side by side with the mapping drawn.
    pub retarget: Option<(PathBuf, String)>,
    /// The pose prior of the `prior` method: `humanoid` (the built-in one) or a prior file from
    /// `sinew prior fit`. Default: the built-in one, when it fits the model.
    pub prior: Option<String>,
    /// Host to listen on. Default `127.0.0.1` (this machine only).
    pub host: String,
    /// Port; 0 picks a free one. Default 0.
    pub port: u16,
    /// Connection limits and the idle timeout of WebSocket sessions.
    pub limits: Limits,
    /// A workspace cloud to sample and draw ([`Scene::with_workspace`]).
    pub workspace: Option<WorkspaceSpec>,
}

impl Default for ViewOptions {
    fn default() -> Self {
        ViewOptions {
            model: None,
            clip: None,
            compare: None,
            retarget: None,
            prior: None,
            host: "127.0.0.1".into(),
            port: 0,
            limits: Limits::default(),
            workspace: None,
        }
    }
}

/// Why the viewer could not start.
#[derive(Debug, thiserror::Error)]
pub enum ViewError {
    /// The page was not built into this binary (no Node.js or npm at build time, or the bundling
    /// failed); the message says what is missing.
    #[error("{0}")]
    PageMissing(String),
    /// The model or a clip could not be loaded.
    #[error("{0}")]
    Load(LoadError),
    /// The host cannot be listened on: it does not resolve, or it is not an address of this
    /// machine.
    #[error("host '{host}' {reason}")]
    Host {
        /// The host asked for.
        host: String,
        /// What is wrong with it.
        reason: String,
    },
    /// The address could not be bound (for example the port is taken).
    #[error("cannot listen on {addr}: {source}")]
    Bind {
        /// `host:port` asked for.
        addr: String,
        /// The system's error.
        source: std::io::Error,
    },
    /// Serving failed.
    #[error("{0}")]
    Io(std::io::Error),
}

/// `Ok` when this binary has the page, else what is missing (for example "Node.js and npm are
/// needed to build the viewer's page; install them and rebuild").
pub fn page_available() -> Result<(), String> {
    assets::page_status().map_err(str::to_string)
}

/// The addresses `host:port` names; an error when the name does not resolve.
pub fn resolve(host: &str, port: u16) -> Result<Vec<SocketAddr>, ViewError> {
    let bad = |reason: String| ViewError::Host {
        host: host.to_string(),
        reason,
    };
    let addrs: Vec<SocketAddr> = (host, port)
        .to_socket_addrs()
        .map_err(|e| bad(format!("does not resolve to an address: {e}")))?
        .collect();
    if addrs.is_empty() {
        return Err(bad("does not resolve to an address".into()));
    }
    Ok(addrs)
}

/// What [`serve`] prints to standard error when it listens on `addr`: `None` on a loopback
/// address, else a warning that the page is reachable from the network and that the Host check
/// is off.
pub fn network_warning(addr: SocketAddr) -> Option<String> {
    if addr.ip().is_loopback() {
        return None;
    }
    Some(format!(
        "sinew view: warning: listening on {addr}, not on a loopback address: the page is \
         reachable from the network.\n\
         \x20 Anyone who can reach this machine on port {port} can open the page and run solves \
         (there is no password).\n\
         \x20 The Host check is off: requests for any host name are answered (on loopback only \
         localhost and loopback addresses are, against DNS rebinding).\n\
         \x20 WebSockets from pages whose Origin differs from the Host they asked for are still \
         refused, but a site whose name is pointed at this address passes that check.\n\
         \x20 Only the page's own files and the model and clips given at start are served.\n\
         \x20 Use --host 127.0.0.1 (the default) to keep it on this machine.",
        port = addr.port()
    ))
}

/// Loads the model and clips, binds the address, prints the page's URL
/// (`http://127.0.0.1:PORT/`) on its own line to standard output, and serves until the process
/// ends. On a non-loopback address it first prints [`network_warning`] to standard error.
pub fn serve(opts: &ViewOptions) -> Result<(), ViewError> {
    let addrs = resolve(&opts.host, opts.port)?;
    page_available().map_err(ViewError::PageMissing)?;
    let scene = match &opts.retarget {
        Some((source, to)) => Scene::retarget(source, to),
        None => Scene::load(
            opts.model.as_deref(),
            opts.clip.as_deref(),
            opts.compare.as_deref(),
        ),
    }
    .map_err(ViewError::Load)?;
    let scene = match &opts.prior {
        Some(p) => scene.with_prior(p).map_err(ViewError::Load)?,
        None => scene,
    };
    let scene = match &opts.workspace {
        Some(w) => scene.with_workspace(w).map_err(ViewError::Load)?,
        None => scene,
    };
    let label = scene.label().to_string();
    let joints = scene.model().joints().len();
    let clips = scene.clip_count();
    let server = Server::bind_addrs(scene, &addrs)
        .map_err(|source| match source.kind() {
            std::io::ErrorKind::AddrNotAvailable => ViewError::Host {
                host: opts.host.clone(),
                reason: format!("is not an address of this machine: {source}"),
            },
            _ => ViewError::Bind {
                addr: format!("{}:{}", opts.host, opts.port),
                source,
            },
        })?
        .with_limits(opts.limits);
    let local = server.local_addr().map_err(ViewError::Io)?;
    if let Some(warning) = network_warning(local) {
        eprintln!("{warning}");
    }
    let url = server.url().map_err(ViewError::Io)?;
    let mut out = std::io::stdout().lock();
    writeln!(out, "{url}").map_err(ViewError::Io)?;
    out.flush().map_err(ViewError::Io)?;
    drop(out);
    eprintln!(
        "sinew view: {label} ({joints} joints, {clips} clip{}); open {url} in a browser, Ctrl-C stops",
        if clips == 1 { "" } else { "s" }
    );
    server.run().map_err(ViewError::Io)
}
