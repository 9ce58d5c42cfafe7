//! [`GrayFrame`]: one 8-bit grey interlaced camera frame, the plain image type that
//! camera sources produce and the tracker consumes.
//!
//! Layout (brief, "Conventions"): pixels of the full interlaced frame, row-major,
//! origin top-left. Even rows (0, 2, …) are the field lit by the on-axis LED ring
//! (bright pupils), captured first; odd rows the off-axis field (dark pupils), 1/60 s
//! later. `capture_time_us` is the odd field's instant.

/// One interlaced grey frame.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GrayFrame {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels (both fields).
    pub height: usize,
    /// `width × height` bytes, row-major.
    pub data: Vec<u8>,
    /// The odd field's capture instant on the source's clock, microseconds.
    pub capture_time_us: u64,
}

/// A frame buffer whose size does not match its dimensions.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("frame of {width}x{height} needs {expected} bytes, got {got}")]
pub struct FrameSizeError {
    /// Width asked for.
    pub width: usize,
    /// Height asked for.
    pub height: usize,
    /// `width × height`.
    pub expected: usize,
    /// The buffer's length.
    pub got: usize,
}

impl GrayFrame {
    /// A black frame.
    pub fn new(width: usize, height: usize) -> GrayFrame {
        GrayFrame {
            width,
            height,
            data: vec![0; width * height],
            capture_time_us: 0,
        }
    }

    /// A frame over existing pixels.
    ///
    /// # Errors
    /// [`FrameSizeError`] when `data.len() != width × height`.
    pub fn from_data(
        width: usize,
        height: usize,
        data: Vec<u8>,
        capture_time_us: u64,
    ) -> Result<GrayFrame, FrameSizeError> {
        let expected = width * height;
        if data.len() != expected {
            return Err(FrameSizeError {
                width,
                height,
                expected,
                got: data.len(),
            });
        }
        Ok(GrayFrame {
            width,
            height,
            data,
            capture_time_us,
        })
    }

    /// One row.
    ///
    /// # Panics
    /// When `y >= height`.
    pub fn row(&self, y: usize) -> &[u8] {
        &self.data[y * self.width..(y + 1) * self.width]
    }

    /// The pixel at `(x, y)`, or `None` outside the frame.
    pub fn get(&self, x: usize, y: usize) -> Option<u8> {
        (x < self.width && y < self.height).then(|| self.data[y * self.width + x])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn size_is_checked() {
        assert!(GrayFrame::from_data(4, 2, vec![0; 8], 0).is_ok());
        let e = GrayFrame::from_data(4, 2, vec![0; 7], 0).unwrap_err();
        assert_eq!(e.expected, 8);
        let f = GrayFrame::new(3, 2);
        assert_eq!(f.get(2, 1), Some(0));
        assert_eq!(f.get(3, 1), None);
        assert_eq!(f.row(1).len(), 3);
    }
}
