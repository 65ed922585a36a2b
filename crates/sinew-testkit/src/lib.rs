//! Fixtures shared by sinew's tests, criterion benchmarks and `sinew bench`, so that each lives
//! in one place:
//! - [`chains`]: test chains (random ball, hinge and mixed chains, the 100-bone chain, a small
//!   body with several effectors), their target sets and the measurements the CCD and FABRIK
//!   tests share;
//! - [`alloc`]: a counting global allocator for the tests that check that a solve allocates
//!   nothing.

pub mod alloc;
pub mod chains;
