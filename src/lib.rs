//! The `facecast` binary's library: the loopback demo, calls, evaluation and benches,
//! over the workspace crates. The binary in `src/main.rs` only parses the command line.
#![warn(missing_docs)]

pub use facecast_protocol as protocol;
