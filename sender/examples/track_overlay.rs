//! Tracking overlays like the paper's Figure 3: the 22 points (diamonds; hollow when
//! inferred), the head orientation arrow on the nose and the gaze arrows at the pupils,
//! drawn over simulated frames, in colour, into `docs/images/track_*.png`.
//!
//! `cargo run --release -p facecast-sender --example track_overlay`

use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use facecast_sender::overlay::overlay;
use facecast_sender::source::Source;
use facecast_sender::source::sim::SimSource;
use facecast_track::{Tracker, TrackerConfig};

/// Scripts and the second at which to draw them.
const SHOTS: &[(&str, f64)] = &[
    ("default", 3.0),
    ("expressions", 4.2),
    ("head_motion", 2.5),
    ("gaze", 3.0),
    ("glasses", 4.0),
];

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    for &(name, at) in SHOTS {
        let script = root.join(format!("sim/scripts/{name}.toml"));
        let mut src = SimSource::open(Some(&script), None)?;
        let mut tracker = Tracker::new(TrackerConfig::default());
        let last = (at * src.fps()).round() as u64;
        let mut n = 0;
        while let Some(frame) = src.next_frame()? {
            let out = tracker.track(&frame)?;
            if n == last {
                let path = root.join(format!("docs/images/track_{name}.png"));
                overlay(&frame, &out.params).write_png(BufWriter::new(File::create(&path)?))?;
                eprintln!("wrote {}", path.display());
                break;
            }
            n += 1;
        }
    }
    Ok(())
}
