//! Library errors as Python exceptions: an unknown joint or frame is a `KeyError` (its message
//! lists the nearest names), a missing file a `FileNotFoundError`, an existing destination a
//! `FileExistsError`, every other bad input a `ValueError` with the library's message (for a
//! malformed file: the file and the line).

use pyo3::PyErr;
use pyo3::exceptions::{PyFileExistsError, PyFileNotFoundError, PyKeyError, PyValueError};
use sinew::io::FileError;
use sinew::model::config::ConfigError;
use sinew::model::{ChainError, ModelError};
use sinew::prelude::SolveError;
use std::path::Path;

/// A `ValueError` with this message.
pub fn value(msg: impl Into<String>) -> PyErr {
    PyValueError::new_err(msg.into())
}

/// A model error: unknown names are `KeyError`, the rest `ValueError`.
pub fn model(e: ModelError) -> PyErr {
    match e {
        ModelError::UnknownName { .. } => PyKeyError::new_err(e.to_string()),
        e => value(e.to_string()),
    }
}

/// A configuration error: an unknown joint name is a `KeyError`, the rest `ValueError`.
pub fn config(e: ConfigError) -> PyErr {
    match e {
        ConfigError::UnknownJoint { .. } => PyKeyError::new_err(e.to_string()),
        e => value(e.to_string()),
    }
}

/// A kinematics error: a configuration or an id that is not the model's is a `ValueError`
/// (an unknown name a `KeyError`, as for [`model`]).
pub fn kinematics(e: sinew::kinematics::KinematicsError) -> PyErr {
    use sinew::kinematics::KinematicsError;
    match e {
        KinematicsError::Config(c) => config(c),
        KinematicsError::Model(m) => model(m),
        e => value(e.to_string()),
    }
}

/// A solve set-up error.
pub fn solve(e: SolveError) -> PyErr {
    match e {
        SolveError::Model(m) | SolveError::Chain(ChainError::Model(m)) => model(m),
        SolveError::Config(c) => config(c),
        SolveError::Kinematics(k) => kinematics(k),
        e => value(e.to_string()),
    }
}

/// A file error: an existing destination is `FileExistsError`, the rest `ValueError`.
pub fn file(e: FileError) -> PyErr {
    match e {
        FileError::Exists { .. } => PyFileExistsError::new_err(e.to_string()),
        e => value(e.to_string()),
    }
}

/// `FileNotFoundError` when nothing exists at `path` (links are followed), checked before a
/// loader runs so that the error class does not depend on the loader's message.
pub fn require_exists(path: &Path) -> Result<(), PyErr> {
    match std::fs::metadata(path) {
        Ok(_) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Err(PyFileNotFoundError::new_err((
            2,
            "No such file or directory",
            path.display().to_string(),
        ))),
        Err(e) => Err(value(format!("'{}': {e}", path.display()))),
    }
}
