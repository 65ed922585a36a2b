//! The `sinew` command: inverse kinematics on BVH characters and URDF robots from the terminal.
//!
//! Exit codes: 0 success, 1 internal or other errors, 2 bad input (usage errors, unknown models,
//! a viewer built without its page).

mod cmd;

use clap::{Parser, Subcommand};
use std::io::{self, Write};
use std::process::ExitCode;

/// Inverse kinematics for characters (BVH) and robot arms (URDF).
#[derive(Parser, Debug)]
#[command(name = "sinew", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// Declares the subcommands, one line each: `Variant => module`, where `cmd::module` has an
/// `Args` type (its doc comment is the subcommand's help) and `run(Args, &mut dyn Write)`.
macro_rules! commands {
    ($($variant:ident => $module:ident,)*) => {
        /// The subcommands.
        #[derive(Subcommand, Debug)]
        enum Command {
            $($variant(cmd::$module::Args),)*
        }

        impl Command {
            fn run(self, out: &mut dyn Write) -> CmdResult {
                match self {
                    $(Command::$variant(args) => cmd::$module::run(args, out),)*
                }
            }
        }
    };
}

commands! {
    View => view,
}

/// How a command that did not fail ended.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// Everything as asked (exit 0).
    Done,
}

/// Why a command failed.
#[derive(Debug)]
pub enum CliError {
    /// Bad input (exit 2).
    Input(String),
    /// Anything else (exit 1).
    Other(String),
}

impl CliError {
    /// A bad-input error.
    pub fn input(msg: impl Into<String>) -> Self {
        CliError::Input(msg.into())
    }
    /// Any other error.
    pub fn other(msg: impl Into<String>) -> Self {
        CliError::Other(msg.into())
    }
}

/// What every command returns.
pub type CmdResult = Result<Outcome, CliError>;

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => e.exit(),
    };
    let mut out = io::stdout();
    let code = match cli.command.run(&mut out) {
        Ok(Outcome::Done) => 0,
        Err(CliError::Input(msg)) => {
            let _ = writeln!(io::stderr(), "sinew: error: {msg}");
            2
        }
        Err(CliError::Other(msg)) => {
            let _ = writeln!(io::stderr(), "sinew: error: {msg}");
            1
        }
    };
    ExitCode::from(code)
}
