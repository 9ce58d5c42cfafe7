//! facecast's sender: camera sources, the active-IR tracker run over them, and (later)
//! the sender daemon.
//!
//! - [`source`]: where frames come from — the simulated camera (`sim[:SCRIPT]`), a Y4M
//!   file (`file:VIDEO.y4m`) or a V4L2 camera (`v4l:/dev/videoN`, with the `v4l` cargo feature) —
//!   behind one [`source::Source`] trait;
//! - [`track`]: the tracker (`facecast-track`) run offline over a source;
//! - [`daemon`]: `facecast-sender send`, the call from the sender's side, as a library;
//! - [`learn`]: the tracker's model jets learned from simulated training subjects.
//!
//! The tracker will depend only on [`source::Source`] and `facecast-protocol`, never on
//! the simulator; the simulator is reached only through [`source::sim`].
#![warn(missing_docs)]

pub mod daemon;
#[cfg(feature = "sim")]
pub mod learn;
pub mod overlay;
#[cfg(feature = "sim")]
pub mod simulate;
pub mod source;
pub mod track;
