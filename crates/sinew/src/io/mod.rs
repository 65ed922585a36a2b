//! File formats.
pub mod bvh;
