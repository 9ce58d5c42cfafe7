//! The `facecast` binary's library: the loopback demo, calls, evaluation and benches,
//! over the workspace crates. The binary in `src/main.rs` only parses the command line
//! and maps errors to exit codes.
#![warn(missing_docs)]

pub mod bench;
pub mod call;
pub mod demo;
pub mod eval;
pub mod plot;
pub mod redundancy;
pub mod soak;
pub mod sweep;

pub use facecast_protocol as protocol;
