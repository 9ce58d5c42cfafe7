//! Waiting for a camera buffer with a deadline (`v4l` feature): how a stalled camera is
//! noticed instead of blocking the sender forever.
//!
//! A V4L2 capture fd is readable when a filled buffer can be dequeued (V4L2 "Streaming
//! I/O (Memory Mapping)": "the application can call poll() to wait for a buffer to be
//! filled"), and reports `POLLERR`/`POLLHUP` when the device is gone, which the following
//! dequeue turns into `ENODEV`.

use std::io;
use std::os::fd::{AsRawFd, BorrowedFd};
use std::time::{Duration, Instant};

/// What a wait ended with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Wait {
    /// The fd is readable, or reports an error or hang-up that reading will surface.
    Ready,
    /// Nothing happened within the timeout.
    TimedOut,
}

/// Wait until `fd` is readable or `timeout` has passed. Signals (`EINTR`) do not cut the
/// wait short: it resumes with the time that is left.
///
/// # Errors
/// The error of `poll(2)` other than `EINTR` (e.g. `EBADF`).
pub fn wait_readable(fd: BorrowedFd<'_>, timeout: Duration) -> io::Result<Wait> {
    let deadline = Instant::now() + timeout;
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        // Round up, so that a sub-millisecond remainder still waits rather than spins.
        let ms = i32::try_from(left.as_micros().div_ceil(1000)).unwrap_or(i32::MAX);
        let mut pfd = libc::pollfd {
            fd: fd.as_raw_fd(),
            events: libc::POLLIN,
            revents: 0,
        };
        // SAFETY: one valid pollfd, alive across the call; the fd is borrowed, so open.
        let r = unsafe { libc::poll(&mut pfd, 1, ms) };
        match r {
            0 => return Ok(Wait::TimedOut),
            n if n > 0 => return Ok(Wait::Ready),
            _ => {
                let e = io::Error::last_os_error();
                if e.kind() != io::ErrorKind::Interrupted {
                    return Err(e);
                }
                if left.is_zero() {
                    return Ok(Wait::TimedOut);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;
    use std::os::fd::AsFd;

    /// On a real fd: a pipe nobody writes to is a stall; a byte, or the writer going
    /// away (as a vanished camera's hang-up), ends the wait.
    #[test]
    fn a_silent_fd_times_out_and_data_or_hangup_ends_the_wait() {
        let (reader, mut writer) = std::io::pipe().unwrap();
        let t = Duration::from_millis(20);
        assert_eq!(wait_readable(reader.as_fd(), t).unwrap(), Wait::TimedOut);
        assert_eq!(
            wait_readable(reader.as_fd(), Duration::ZERO).unwrap(),
            Wait::TimedOut
        );
        writer.write_all(b"x").unwrap();
        assert_eq!(wait_readable(reader.as_fd(), t).unwrap(), Wait::Ready);
        let (reader2, writer2) = std::io::pipe().unwrap();
        drop(writer2);
        assert_eq!(wait_readable(reader2.as_fd(), t).unwrap(), Wait::Ready);
    }
}
