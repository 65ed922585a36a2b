//! The subcommands, one module each: an `Args` type (clap) and `run`.

pub mod view;
