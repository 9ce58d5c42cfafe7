//! Staying connected: which session errors are worth another attempt, the backoff
//! between attempts, and how often a run of failures is worth a log line.

use std::time::{Duration, Instant};

use facecast_protocol::control::RefuseReason;
use facecast_session::Error;

/// First wait after a failed attempt.
pub const BACKOFF_MIN: Duration = Duration::from_millis(250);
/// Longest wait between attempts.
pub const BACKOFF_MAX: Duration = Duration::from_secs(5);
/// While attempts keep failing, one reminder line this often.
pub const REMIND_EVERY: Duration = Duration::from_secs(30);

/// Whether another attempt can succeed without the user changing anything: a receiver
/// that is down, unreachable, busy or restarting, yes; a wrong pin, a changed host key,
/// another protocol version, a bad token or an unpinned client certificate, no.
/// `ever_connected` turns an unresolvable name into a transient failure once the name
/// has worked (a DNS hiccup), while a name that never resolved is a typo.
pub fn is_transient(e: &Error, ever_connected: bool) -> bool {
    match e {
        Error::WrongPin { .. }
        | Error::HostChanged { .. }
        | Error::KnownHosts { .. }
        | Error::BadFingerprint(_)
        | Error::Identity { .. }
        | Error::VersionMismatch { .. }
        | Error::Config(_)
        | Error::Control(_) => false,
        Error::Refused(r) => matches!(r, RefuseReason::Busy),
        Error::Resolve { .. } => ever_connected,
        _ => true,
    }
}

/// Exponential backoff between connection attempts, doubling from [`BACKOFF_MIN`] to
/// [`BACKOFF_MAX`].
#[derive(Clone, Copy, Debug)]
pub struct Backoff {
    next: Duration,
}

impl Default for Backoff {
    fn default() -> Self {
        Backoff { next: BACKOFF_MIN }
    }
}

impl Backoff {
    /// The wait before the next attempt; each call doubles the following one.
    pub fn next_delay(&mut self) -> Duration {
        let d = self.next;
        self.next = (self.next * 2).min(BACKOFF_MAX);
        d
    }

    /// Start again from [`BACKOFF_MIN`] (after a success).
    pub fn reset(&mut self) {
        self.next = BACKOFF_MIN;
    }
}

/// Bounds the log noise of a run of failures: the first is reported, then one
/// reminder per [`REMIND_EVERY`] with the count.
#[derive(Clone, Copy, Debug, Default)]
pub struct FailureLog {
    failures: u64,
    last_report: Option<Instant>,
}

impl FailureLog {
    /// Count a failure at `now`; `Some(count)` when it should be reported.
    pub fn failed(&mut self, now: Instant) -> Option<u64> {
        self.failures += 1;
        let due = self
            .last_report
            .is_none_or(|t| now.saturating_duration_since(t) >= REMIND_EVERY);
        if due {
            self.last_report = Some(now);
            Some(self.failures)
        } else {
            None
        }
    }

    /// Failures counted since the last [`FailureLog::reset`].
    pub fn count(&self) -> u64 {
        self.failures
    }

    /// The run of failures is over.
    pub fn reset(&mut self) {
        *self = FailureLog::default();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use facecast_session::Fingerprint;

    #[test]
    fn backoff_doubles_to_its_cap_and_resets() {
        let mut b = Backoff::default();
        let got: Vec<u128> = (0..7).map(|_| b.next_delay().as_millis()).collect();
        assert_eq!(got, [250, 500, 1000, 2000, 4000, 5000, 5000]);
        b.reset();
        assert_eq!(b.next_delay(), BACKOFF_MIN);
    }

    #[test]
    fn only_the_first_failure_and_reminders_are_logged() {
        let mut log = FailureLog::default();
        let t0 = Instant::now();
        assert_eq!(log.failed(t0), Some(1));
        assert_eq!(log.failed(t0 + Duration::from_secs(1)), None);
        assert_eq!(log.failed(t0 + Duration::from_secs(29)), None);
        assert_eq!(log.failed(t0 + Duration::from_secs(31)), Some(4));
        assert_eq!(log.count(), 4);
        log.reset();
        assert_eq!(log.failed(t0 + Duration::from_secs(32)), Some(1));
    }

    #[test]
    fn user_errors_are_final_and_absent_receivers_are_not() {
        let fp = Fingerprint([1; 32]);
        let wrong = Error::WrongPin {
            expected: fp,
            actual: Fingerprint([2; 32]),
        };
        assert!(!is_transient(&wrong, true));
        assert!(!is_transient(&Error::Refused(RefuseReason::BadToken), true));
        assert!(is_transient(&Error::Refused(RefuseReason::Busy), false));
        assert!(is_transient(&Error::Timeout("waiting"), false));
        let resolve = Error::Resolve {
            target: "nosuchhost:1".into(),
            reason: "no address".into(),
        };
        assert!(!is_transient(&resolve, false));
        assert!(is_transient(&resolve, true));
    }
}
