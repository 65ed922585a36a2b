//! File formats.
pub mod bvh;
#[cfg(feature = "urdf")]
pub mod urdf;
