//! A private X server for the window tests, shared by `receiver/tests` and the root
//! package's `tests/` (included with `#[path]`, since the two are different packages).

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};

/// An Xvfb server of its own for one test, killed on drop.
pub struct Xvfb {
    child: Child,
    /// The display number it took.
    pub display: u32,
}

impl Xvfb {
    /// Start Xvfb on a free display number (`-displayfd` reports the one it took);
    /// `None` when Xvfb is not installed or does not start.
    pub fn start() -> Option<Xvfb> {
        let mut child = Command::new("Xvfb")
            .args([
                "-displayfd",
                "1",
                "-screen",
                "0",
                "800x600x24",
                "-nolisten",
                "tcp",
            ])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .ok()?;
        let mut line = String::new();
        let read = child
            .stdout
            .take()
            .map(|out| BufReader::new(out).read_line(&mut line));
        let display = match (read, line.trim().parse()) {
            (Some(Ok(_)), Ok(n)) => n,
            _ => {
                let _ = child.kill();
                let _ = child.wait();
                return None;
            }
        };
        Some(Xvfb { child, display })
    }

    /// The value of `DISPLAY` that reaches it.
    pub fn display_var(&self) -> String {
        format!(":{}", self.display)
    }
}

impl Drop for Xvfb {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}
