//! sinew
pub mod math;
