//! Fixtures shared by sinew's tests, criterion benchmarks and `sinew bench`, so that each lives
//! in one place. `sinew-cli` depends on it for `sinew bench`: a release binary links only the
//! fixtures the bench calls (chains, course tasks), and the counting allocator is inert unless a
//! binary installs it as its `#[global_allocator]` (only the allocation tests do); the crate
//! depends on nothing but `sinew` and `nalgebra`, so no test framework enters the binary.
//! - [`chains`]: test chains (random ball, hinge and mixed chains, the 100-bone chain, a small
//!   body with several effectors), their target sets and the measurements the CCD and FABRIK
//!   tests share;
//! - [`course`]: the GAMES-105 course tasks;
//! - [`checks`]: the errors and foreign inputs of the checked-input tests;
//! - [`alloc`]: a counting global allocator for the tests that check that a solve allocates
//!   nothing.

pub mod alloc;
pub mod chains;
pub mod checks;
pub mod course;
