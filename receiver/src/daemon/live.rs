//! The counters of the call in progress, for an observer in the same process
//! (`facecast soak` samples them every second). The receiver publishes its pipeline's
//! counters at each status tick (every 500 ms) into the slot installed here; without
//! one, publishing is a no-op. One slot per process, as there is one daemon per
//! process.

use std::sync::{Arc, Mutex};

use crate::PipelineStats;

/// Where the counters go; replaced by [`observe`].
static SLOT: Mutex<Option<Arc<Mutex<PipelineStats>>>> = Mutex::new(None);

/// Publish this process's call counters into `slot` from now on (replacing any slot
/// installed before).
pub fn observe(slot: Arc<Mutex<PipelineStats>>) {
    if let Ok(mut s) = SLOT.lock() {
        *s = Some(slot);
    }
}

/// The call's counters at a status tick.
pub(crate) fn publish(stats: &PipelineStats) {
    if let Ok(s) = SLOT.lock()
        && let Some(slot) = s.as_ref()
        && let Ok(mut v) = slot.lock()
    {
        *v = *stats;
    }
}
