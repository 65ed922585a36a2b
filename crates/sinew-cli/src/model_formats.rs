//! Loading MJCF and SDF model files for the MODEL argument, with the loader's report as notes
//! and the model's loops.

use crate::CliError;
use crate::models::{Loaded, Source};
use std::path::Path;

/// Loads an MJCF (MuJoCo XML) file.
pub fn mjcf(path: &Path, label: &str) -> Result<Loaded, CliError> {
    use sinew::io::mjcf::{MjcfOptions, load_mjcf};
    let opts = MjcfOptions {
        max_file_size: crate::files::max_file_size(),
    };
    let load = load_mjcf(path, &opts)
        .map_err(|e| crate::files::load_error("cannot load MJCF model", &e))?;
    let mut notes = Vec::new();
    for (what, frame) in &load.renamed {
        notes.push(format!("{what} is the frame '{frame}'"));
    }
    for i in &load.ignored {
        notes.push(format!("ignored: {i}"));
    }
    Ok(Loaded {
        label: label.to_string(),
        source: Source::Mjcf(Box::new(load.model)),
        notes,
        closures: load.closures,
    })
}

/// Loads an SDF file.
pub fn sdf(path: &Path, label: &str) -> Result<Loaded, CliError> {
    use sinew::io::sdf::{SdfOptions, load_sdf};
    let opts = SdfOptions {
        max_file_size: crate::files::max_file_size(),
    };
    let load =
        load_sdf(path, &opts).map_err(|e| crate::files::load_error("cannot load SDF model", &e))?;
    let mut notes = Vec::new();
    for (what, frame) in &load.renamed {
        notes.push(format!("{what} is the frame '{frame}'"));
    }
    for i in &load.ignored {
        notes.push(format!("ignored: {i}"));
    }
    Ok(Loaded {
        label: label.to_string(),
        source: Source::Sdf(Box::new(load.model)),
        notes,
        closures: load.closures,
    })
}
