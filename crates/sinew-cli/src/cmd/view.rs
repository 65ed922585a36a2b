//! `sinew view [MODEL]`: the interactive viewer in a browser (see the `sinew-view` crate).

use crate::{CliError, CmdResult, Outcome};
use sinew_view::{ViewError, ViewOptions};
use std::io::{ErrorKind, Write};
use std::path::PathBuf;

/// Open the interactive viewer: a local web page that solves in sinew as you drag targets.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// A built-in model (humanoid, panda, ur5, iiwa, g1) or a path to a .bvh or .urdf file [default: humanoid,
    /// or the clip's skeleton].
    #[arg(value_name = "MODEL")]
    pub model: Option<String>,
    /// A BVH clip to play (default: the model's own clip).
    #[arg(long, value_name = "FILE.bvh")]
    pub clip: Option<PathBuf>,
    /// A second BVH clip to show beside or over the first (e.g. after an edit).
    #[arg(long, value_name = "FILE.bvh")]
    pub compare: Option<PathBuf>,
    /// Show a retarget: this BVH clip retargeted onto `--to` (a robot or a BVH character), side
    /// by side with the source, the mapping drawn and the planted feet marked.
    #[arg(long, value_name = "SOURCE.bvh", requires = "to", conflicts_with_all = ["model", "clip", "compare"])]
    pub retarget: Option<PathBuf>,
    /// The target of `--retarget`: a built-in (g1, humanoid, ...) or a .urdf or .bvh file.
    #[arg(long, value_name = "TARGET", requires = "retarget")]
    pub to: Option<String>,
    /// The pose prior of the `prior` method: `humanoid` (the built-in one) or a file from
    /// `sinew prior fit` [default: the built-in one, when it fits the model].
    #[arg(long, value_name = "FILE|humanoid")]
    pub prior: Option<String>,
    /// Port to listen on; 0 picks a free one (the URL is printed).
    #[arg(long, default_value_t = 8088)]
    pub port: u16,
    /// Host to listen on. Only 127.0.0.1 (this machine) unless given; on any other address the
    /// page is reachable from the network and a warning says so.
    #[arg(long, default_value = "127.0.0.1")]
    pub host: String,
}

/// Starts the server and serves until the process is stopped.
pub fn run(args: Args, _out: &mut dyn Write) -> CmdResult {
    let opts = ViewOptions {
        model: args.model,
        clip: args.clip,
        compare: args.compare,
        retarget: args.retarget.zip(args.to),
        prior: args.prior,
        host: args.host,
        port: args.port,
        ..ViewOptions::default()
    };
    match sinew_view::serve(&opts) {
        Ok(()) => Ok(Outcome::Done),
        Err(ViewError::PageMissing(why)) => Err(CliError::input(why)),
        Err(ViewError::Load(e)) => Err(CliError::input(e.to_string())),
        Err(e @ ViewError::Host { .. }) => Err(CliError::input(format!("--host: {e}"))),
        Err(ViewError::Bind { addr, source }) if source.kind() == ErrorKind::AddrInUse => {
            Err(CliError::other(format!(
                "cannot listen on {addr}: {source} (--port 0 picks a free port)"
            )))
        }
        Err(e) => Err(CliError::other(e.to_string())),
    }
}
