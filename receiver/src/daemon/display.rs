//! Where the daemon's frames go when a window shows them (`listen --window`).
//!
//! The window's event loop owns the main thread and the daemon runs on another, so the
//! binary installs the window's [`DisplaySender`] here once, before the daemon starts;
//! each call's render [`Worker`](super::worker::Worker) then announces its avatar and
//! hands over every frame it is given. Without a window nothing is installed and both
//! are no-ops. One window per process, as there is one daemon per process.

use std::sync::OnceLock;

use glam::Vec3;

use crate::render::window::{DisplaySender, Shown};
use crate::render::{Framing, RenderMesh};

static WINDOW: OnceLock<DisplaySender> = OnceLock::new();

/// Show this process's calls in the window behind `sender`; false when a window was
/// already installed (the first one stays).
pub fn show_in(sender: DisplaySender) -> bool {
    WINDOW.set(sender).is_ok()
}

/// A call starts with this avatar.
pub(crate) fn avatar(mesh: &RenderMesh, framing: Framing) {
    if let Some(w) = WINDOW.get() {
        w.send(Shown::Avatar(mesh.clone(), framing));
    }
}

/// One delivered frame's posed vertices.
pub(crate) fn frame(positions: &[Vec3]) {
    if let Some(w) = WINDOW.get() {
        w.send(Shown::Frame(positions.to_vec()));
    }
}
