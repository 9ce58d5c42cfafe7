//! What the daemon tells its user: a live status line on a terminal (frame rate,
//! tracking state, payload and wire kbit/s), plain log lines when stderr is not a
//! terminal, and events (connected, reconnecting, camera stalled) as lines of their own.

use std::io::{IsTerminal, Write};
use std::time::{Duration, Instant};

use facecast_track::Status;

/// Where status goes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum StatusOutput {
    /// A live line when stderr is a terminal, log lines otherwise.
    #[default]
    Auto,
    /// A live line, rewritten in place on stderr.
    Line,
    /// A plain log line on stderr every [`LOG_EVERY`], and events.
    Log,
    /// Nothing (a caller that reports on its own, e.g. `facecast demo`).
    Quiet,
}

/// How often a status log line is written when stderr is not a terminal.
pub const LOG_EVERY: Duration = Duration::from_secs(10);

/// The figures of one status update.
#[derive(Clone, Debug, PartialEq)]
pub struct Snapshot {
    /// The receiver, as given to `--connect`.
    pub target: String,
    /// Whether a session is up.
    pub connected: bool,
    /// Frames captured per second over the last interval.
    pub fps: f64,
    /// The tracker's state.
    pub tracking: Option<Status>,
    /// Frame payload sent, kbit/s.
    pub payload_kbps: f64,
    /// Everything sent on the wire (UDP/IP headers included), kbit/s.
    pub wire_kbps: f64,
    /// Round-trip time of the session.
    pub rtt: Duration,
    /// Frames sent since the daemon started.
    pub frames_sent: u64,
}

/// A tracker status in a few words.
pub fn describe(status: Option<&Status>) -> String {
    match status {
        None => "no frame yet".into(),
        Some(Status::Searching) => "searching for a face".into(),
        Some(Status::Calibrating { frames, needed }) => format!("calibrating {frames}/{needed}"),
        Some(Status::Tracking) => "tracking".into(),
        Some(Status::Lost { seconds }) => format!("face lost {seconds:.1} s"),
        Some(Status::Reset) => "reset, calibrating anew".into(),
        Some(Status::NotActiveIr { .. }) => "no active-IR pupils".into(),
        Some(other) => format!("{other:?}"),
    }
}

impl Snapshot {
    /// The status text.
    pub fn line(&self) -> String {
        if !self.connected {
            return format!(
                "not connected to {}, retrying: {:.1} fps, {}, {} frames sent",
                self.target,
                self.fps,
                describe(self.tracking.as_ref()),
                self.frames_sent
            );
        }
        format!(
            "{}: {:.1} fps, {}, {:.2} kbit/s payload, {:.2} kbit/s wire, rtt {:.1} ms, {} frames sent",
            self.target,
            self.fps,
            describe(self.tracking.as_ref()),
            self.payload_kbps,
            self.wire_kbps,
            self.rtt.as_secs_f64() * 1e3,
            self.frames_sent
        )
    }
}

/// Writes status and events to stderr in the chosen form.
#[derive(Debug)]
pub(crate) struct Printer {
    mode: StatusOutput,
    line_shown: bool,
    last_log: Option<Instant>,
}

impl Printer {
    pub(crate) fn new(mode: StatusOutput) -> Printer {
        let mode = match mode {
            StatusOutput::Auto if std::io::stderr().is_terminal() => StatusOutput::Line,
            StatusOutput::Auto => StatusOutput::Log,
            m => m,
        };
        Printer {
            mode,
            line_shown: false,
            last_log: None,
        }
    }

    /// An event, on a line of its own.
    pub(crate) fn event(&mut self, msg: &str) {
        if self.mode == StatusOutput::Quiet {
            return;
        }
        let mut err = std::io::stderr().lock();
        if self.line_shown {
            let _ = write!(err, "\r\x1b[K");
            self.line_shown = false;
        }
        let _ = writeln!(err, "facecast-sender: {msg}");
    }

    /// A status update (every second).
    pub(crate) fn status(&mut self, s: &Snapshot) {
        match self.mode {
            StatusOutput::Line => {
                let _ = write!(std::io::stderr().lock(), "\r\x1b[K{}", s.line());
                self.line_shown = true;
            }
            StatusOutput::Log => {
                let now = Instant::now();
                if self.last_log.is_none_or(|t| now.duration_since(t) >= LOG_EVERY) {
                    self.last_log = Some(now);
                    let _ = writeln!(std::io::stderr().lock(), "facecast-sender: {}", s.line());
                }
            }
            StatusOutput::Auto | StatusOutput::Quiet => {}
        }
    }

    /// End the live line.
    pub(crate) fn finish(&mut self) {
        if self.line_shown {
            let _ = writeln!(std::io::stderr().lock());
            self.line_shown = false;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_line_names_rate_state_and_both_bitrates() {
        let s = Snapshot {
            target: "127.0.0.1:4433".into(),
            connected: true,
            fps: 30.0,
            tracking: Some(Status::Calibrating {
                frames: 3,
                needed: 10,
            }),
            payload_kbps: 15.36,
            wire_kbps: 30.864,
            rtt: Duration::from_micros(450),
            frames_sent: 12,
        };
        assert_eq!(
            s.line(),
            "127.0.0.1:4433: 30.0 fps, calibrating 3/10, 15.36 kbit/s payload, 30.86 kbit/s wire, rtt 0.5 ms, 12 frames sent"
        );
        let down = Snapshot {
            connected: false,
            tracking: Some(Status::Lost { seconds: 1.3 }),
            ..s
        };
        assert_eq!(
            down.line(),
            "not connected to 127.0.0.1:4433, retrying: 30.0 fps, face lost 1.3 s, 12 frames sent"
        );
    }
}
