//! File formats, and the file reading and writing every loader and writer goes through.
pub mod bvh;
pub mod file;
#[cfg(feature = "serde")]
pub mod joint_values;
#[cfg(feature = "urdf")]
pub mod urdf;

pub use file::{DEFAULT_MAX_FILE_SIZE, FileError, read_file, read_text, write_atomic};
