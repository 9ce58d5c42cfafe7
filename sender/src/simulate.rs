//! `facecast-sender simulate`: the simulated camera to a Y4M file and a truth file.

use std::io::Write;

use facecast_protocol::record::write_record;
use facecast_protocol::y4m::{Chroma, Y4mError, Y4mHeader, Y4mWriter};
use facecast_sim::script::Script;
use facecast_sim::simulator::{SimError, Simulator};

/// What can go wrong simulating to files.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimulateError {
    /// The simulator could not be built.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// Writing the video failed.
    #[error("writing the video: {0}")]
    Video(#[from] Y4mError),
    /// Writing the truth failed.
    #[error("writing the truth: {0}")]
    Truth(std::io::Error),
}

/// Render `frames` frames of `script` (past its end the performance holds its last
/// state) as Y4M to `video` and as JSON Lines truth to `truth`; `progress` is called
/// with the number of frames done.
///
/// # Errors
/// [`SimulateError`] when the subject cannot be built or a writer fails.
pub fn simulate(
    script: Script,
    frames: u64,
    chroma: Chroma,
    video: impl Write,
    mut truth: impl Write,
    mut progress: impl FnMut(u64),
) -> Result<(), SimulateError> {
    let mut sim = Simulator::new(script)?;
    let cam = *sim.camera();
    let fps = sim.fps();
    // Frame rates as a ratio: whole rates exactly, others to a millisecond.
    let (num, den) = if fps.fract() == 0.0 {
        (fps as u32, 1)
    } else {
        ((fps * 1000.0).round() as u32, 1000)
    };
    let mut out = Y4mWriter::new(
        video,
        Y4mHeader {
            width: cam.width,
            height: cam.height,
            fps_num: num,
            fps_den: den,
            chroma,
        },
    )?;
    let mut frame = facecast_protocol::GrayFrame::new(cam.width, cam.height);
    for n in 0..frames {
        let rec = sim.render_into(n, &mut frame);
        out.write_frame(&frame)?;
        write_record(&mut truth, &rec).map_err(SimulateError::Truth)?;
        progress(n + 1);
    }
    out.finish()?;
    truth.flush().map_err(SimulateError::Truth)?;
    Ok(())
}
