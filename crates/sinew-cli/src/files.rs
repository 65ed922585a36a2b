//! Reading input files and writing output files, for every subcommand.
//!
//! Inputs are read with [`sinew::io::read_file`]: regular files only (links followed), at most
//! `--max-file-size` megabytes ([`sinew::io::DEFAULT_MAX_FILE_SIZE`] by default).
//!
//! Outputs go through [`Output`]: [`Output::new`] checks the destination before any work (it
//! must not exist unless `--force`; an existing one must be a regular file, never a folder,
//! device, FIFO, socket or symbolic link; its folder must exist and take a new file), and
//! [`Output::write`] writes atomically with [`sinew::io::write_atomic`] (a temporary file in the
//! destination's folder, renamed over it only once complete). `-` is standard output.

use crate::CliError;
use sinew::io::FileError;
use std::error::Error;
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// The size limit of input files [bytes], set once from `--max-file-size`.
static MAX_FILE_SIZE: AtomicU64 = AtomicU64::new(sinew::io::DEFAULT_MAX_FILE_SIZE);

/// Sets the input size limit [bytes].
pub fn set_max_file_size(bytes: u64) {
    MAX_FILE_SIZE.store(bytes, Ordering::Relaxed);
}

/// The input size limit [bytes].
pub fn max_file_size() -> u64 {
    MAX_FILE_SIZE.load(Ordering::Relaxed)
}

/// The hint added to an error about a file above the size limit.
const SIZE_HINT: &str = "; give --max-file-size MB to raise the limit";

/// The message of a loading error `e` after `context`, with the `--max-file-size` hint when the
/// cause is a file above the size limit.
pub fn load_message(context: &str, e: &(dyn Error + 'static)) -> String {
    let mut msg = if context.is_empty() {
        e.to_string()
    } else {
        format!("{context}: {e}")
    };
    let mut cause: Option<&(dyn Error + 'static)> = Some(e);
    while let Some(c) = cause {
        if let Some(FileError::TooLarge { .. }) = c.downcast_ref::<FileError>() {
            msg.push_str(SIZE_HINT);
            break;
        }
        cause = c.source();
    }
    msg
}

/// A loading error as bad input (exit 2).
pub fn load_error(context: &str, e: &(dyn Error + 'static)) -> CliError {
    CliError::input(load_message(context, e))
}

/// Reads an input file as text (regular files of at most `--max-file-size`); `what` names it in
/// errors (`rig file`, `--targets`).
pub fn read_text(path: &Path, what: &str) -> Result<String, CliError> {
    sinew::io::read_text(path, max_file_size()).map_err(|e| load_error(what, &e))
}

/// Where a command writes a file: a checked path, or standard output (`-`).
#[derive(Debug, Clone)]
pub enum Output {
    /// Standard output (`-`).
    Stdout,
    /// A file, checked by [`Output::new`].
    File {
        /// The destination.
        path: PathBuf,
        /// Whether an existing file may be replaced.
        force: bool,
    },
}

/// The writer of a command's report: standard error when the command's file goes to standard
/// output, else `out`.
pub fn report_writer<'a>(
    output: Option<&Output>,
    out: &'a mut dyn Write,
    stderr: &'a mut io::Stderr,
) -> &'a mut dyn Write {
    if output.is_some_and(Output::is_stdout) {
        stderr
    } else {
        out
    }
}

/// Why a destination is refused, as the user reads it; `flag` names the option.
fn refusal(flag: &str, e: FileError) -> CliError {
    let msg = match &e {
        FileError::Exists { path } => format!(
            "'{}' already exists (add --force to overwrite it)",
            path.display()
        ),
        FileError::NotRegular { path, kind } if kind == "a folder" => format!(
            "'{}' is a folder; give the name of a file to write",
            path.display()
        ),
        FileError::NotRegular { path, kind } => format!(
            "'{}' is {kind}; sinew writes only regular files and never replaces anything else (- is standard output)",
            path.display()
        ),
        FileError::MissingFolder { folder, .. } => format!(
            "the folder '{}' does not exist (sinew does not create folders: create it first)",
            folder.display()
        ),
        e => e.to_string(),
    };
    CliError::input(format!("{flag}: {msg}"))
}

impl Output {
    /// Checks `path` for writing before any work: refused (exit 2) when it exists without
    /// `force`, is not a regular file (a link included), or its folder is missing or does not
    /// take a new file. `-` is standard output.
    pub fn new(flag: &str, path: &Path, force: bool) -> Result<Output, CliError> {
        if path.as_os_str() == "-" {
            return Ok(Output::Stdout);
        }
        sinew::io::file::probe_destination(path, force).map_err(|e| refusal(flag, e))?;
        Ok(Output::File {
            path: path.to_path_buf(),
            force,
        })
    }

    /// True for standard output.
    pub fn is_stdout(&self) -> bool {
        matches!(self, Output::Stdout)
    }

    /// The destination as printed in reports.
    pub fn display(&self) -> String {
        match self {
            Output::Stdout => "standard output".into(),
            Output::File { path, .. } => path.display().to_string(),
        }
    }

    /// Writes with `write`: to standard output for `-` (the command then prints its report to
    /// standard error), else atomically to the file. A failure here (after the work) is exit 1
    /// and leaves an existing file as it was.
    pub fn write(
        &self,
        flag: &str,
        write: impl FnOnce(&mut dyn Write) -> io::Result<()>,
    ) -> Result<(), CliError> {
        match self {
            Output::Stdout => {
                let mut stdout = io::BufWriter::new(io::stdout().lock());
                write(&mut stdout)?;
                stdout.flush()?;
                Ok(())
            }
            Output::File { path, force } => {
                sinew::io::write_atomic(path, *force, write).map_err(|e| match e {
                    e @ FileError::Io { .. } => {
                        CliError::other(format!("{flag}: {e} (nothing was written)"))
                    }
                    e => refusal(flag, e),
                })
            }
        }
    }
}
