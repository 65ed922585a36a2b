//! sinew
pub mod io;
pub mod math;
