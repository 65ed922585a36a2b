//! `sinew view [MODEL]`: the interactive viewer in a browser (see the `sinew-view` crate).

use crate::{CliError, CmdResult, Outcome};
use sinew_view::{MAX_VIEW_SAMPLES, ViewError, ViewOptions, WorkspaceSpec};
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
    /// Draw the workspace of a chain's tip as a point cloud, coloured by dexterity: the sample
    /// `sinew workspace` takes (same chain, samples and seed), in the model's world frame.
    #[arg(long, conflicts_with = "retarget")]
    pub workspace: bool,
    /// The workspace chain's base frame [default for a built-in arm: its own; else the
    /// model's root link].
    #[arg(long, requires = "workspace")]
    pub base: Option<String>,
    /// The workspace chain's tip frame [default for a built-in arm: its own].
    #[arg(long, requires = "workspace")]
    pub tip: Option<String>,
    /// Configurations the workspace samples, 1 to 100000.
    #[arg(long, default_value_t = 20_000, requires = "workspace", allow_negative_numbers = true,
          value_parser = |s: &str| crate::options::whole(s, 1, MAX_VIEW_SAMPLES as u64).map(|n| n as usize))]
    pub samples: usize,
    /// The workspace sampler's seed.
    #[arg(long, default_value_t = 1, requires = "workspace", allow_negative_numbers = true,
          value_parser = |s: &str| crate::options::whole(s, 0, u64::MAX))]
    pub seed: u64,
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
    let workspace = if args.workspace {
        let model = args.model.as_deref().unwrap_or("humanoid");
        let arm = crate::cmd::workspace::builtin_chain(model)
            .filter(|_| crate::models::is_builtin_name(model, model));
        let Some(tip) = args.tip.clone().or(arm.map(|a| a.1.to_string())) else {
            return Err(CliError::input(
                "--workspace needs --tip (the chain's tip frame)",
            ));
        };
        Some(WorkspaceSpec {
            base: args.base.clone().or(arm.map(|a| a.0.to_string())),
            tip,
            samples: args.samples,
            seed: args.seed,
        })
    } else {
        None
    };
    let opts = ViewOptions {
        model: args.model,
        clip: args.clip,
        compare: args.compare,
        retarget: args.retarget.zip(args.to),
        prior: args.prior,
        host: args.host,
        port: args.port,
        workspace,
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
