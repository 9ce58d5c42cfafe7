//! The receiver daemon's side of a call's control stream, read with a hostile caller in
//! mind (`docs/security.md`): Pings answered at a bounded rate, Calibrations and Bye
//! passed on at a bounded rate, every other message counted and dropped, and bytes
//! that are not a control message closing the call with [`codes::PROTOCOL`].
//!
//! Also the limit on callers in set-up at once ([`MAX_SETUPS`]).

use std::net::SocketAddr;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use facecast_protocol::control::Control;
use facecast_session::{Error, RateLimit, Session};
use tokio::sync::mpsc;

/// Callers in set-up at once (TLS handshake and Hello, or being refused as busy).
/// Beyond it a new connection attempt is refused before its handshake, so a peer
/// cannot make the daemon hold more than this many half-open calls; each is bounded
/// by the session's windows and its 10 s handshake timeout.
pub const MAX_SETUPS: usize = 32;

/// Pings answered per second in the long run, and at once. A caller estimating the
/// clock offset sends 10 a second for its first 8, then one a second.
pub const PINGS_PER_S: f64 = 20.0;
/// See [`PINGS_PER_S`].
pub const PING_BURST: f64 = 20.0;

/// Calibrations accepted per second in the long run, and at once. A sender sends one
/// per calibration epoch, when its tracker calibrates (seconds apart).
pub const CALIBRATIONS_PER_S: f64 = 10.0;
/// See [`CALIBRATIONS_PER_S`].
pub const CALIBRATION_BURST: f64 = 30.0;

/// What the control reader dropped, for the stats file.
#[derive(Debug, Default)]
pub struct ControlCounters {
    /// Messages that have no place in a running call (Hello, Welcome, Refuse, an
    /// unasked-for Pong), counted and dropped.
    pub ignored: AtomicU64,
    /// Pings and Calibrations over their rate limits, counted and dropped.
    pub rate_limited: AtomicU64,
    /// Why the call was closed with [`facecast_session::codes::PROTOCOL`], if it was.
    pub violation: Mutex<Option<String>>,
}

/// Read the caller's control stream until it ends: answer Ping with Pong (on a clock
/// counting from `t0`), pass Calibration and Bye to `tx`, count the rest. Bytes that
/// are not a valid control message (over-long, truncated, malformed, out of range)
/// close the call with code PROTOCOL and the reason. Returns when the stream or the
/// connection ends, or `tx` closes.
pub async fn read_control(
    session: Arc<Session>,
    tx: mpsc::UnboundedSender<Control>,
    counters: Arc<ControlCounters>,
    t0: Instant,
    quiet: bool,
) {
    let from: SocketAddr = session.remote_address();
    let mut pings = RateLimit::new(PINGS_PER_S, PING_BURST);
    let mut calibrations = RateLimit::new(CALIBRATIONS_PER_S, CALIBRATION_BURST);
    let limited = |what: &str| {
        let n = counters.rate_limited.fetch_add(1, Ordering::Relaxed);
        if n == 0 && !quiet {
            eprintln!("\ncall from {from}: {what} over the rate limit dropped (counted in the stats)");
        }
    };
    loop {
        match session.recv_control().await {
            Ok(Some(Control::Ping { id, t_us })) => {
                if !pings.allow(Instant::now()) {
                    limited("Pings");
                    continue;
                }
                let us = t0.elapsed().as_micros() as u64;
                let pong = Control::Pong {
                    id,
                    origin_us: t_us,
                    receive_us: us,
                    transmit_us: us,
                };
                let _ = session.send_control(&pong).await;
            }
            Ok(Some(c @ Control::Calibration(_))) => {
                if !calibrations.allow(Instant::now()) {
                    limited("Calibrations");
                } else if tx.send(c).is_err() {
                    break;
                }
            }
            Ok(Some(c @ Control::Bye(_))) => {
                if tx.send(c).is_err() {
                    break;
                }
            }
            Ok(Some(other)) => {
                let n = counters.ignored.fetch_add(1, Ordering::Relaxed);
                if n == 0 && !quiet {
                    eprintln!("\ncall from {from}: ignored a {} in a running call", other.kind());
                }
            }
            Ok(None) => break,
            Err(e @ (Error::Control(_) | Error::Protocol(_))) => {
                let why = e.to_string();
                if !quiet {
                    eprintln!("\ncall from {from}: closed, {why}");
                }
                // Recorded first: the call's stats are read as soon as it has closed.
                if let Ok(mut v) = counters.violation.lock() {
                    *v = Some(why.clone());
                }
                session.close_protocol_violation(&why);
                break;
            }
            Err(e) => {
                if !quiet {
                    eprintln!("\ncall from {from}: control stream: {e}");
                }
                break;
            }
        }
    }
}
