//! The calibration file that goes with a packet file (`facecast-sender track
//! --calibration calib.json`, read by `facecast-receiver render --calibration`):
//! every calibration epoch issued during a run, so the packet file decodes on its own.
//!
//! Format (`docs/render.md`, "Calibration file"): JSON Lines, one [`Calibration`]
//! object per line in the order the epochs were issued,
//! `{"epoch":1,"points":[[x,y,z],...22],"ipd":63.0}`. A reader also takes one JSON
//! array of the same objects. Blank lines are ignored. Every calibration is validated
//! ([`Calibration::validate`]) on reading.

use std::io::Write;

use crate::calibration::Calibration;

/// What is wrong with a calibration file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CalibrationFileError {
    /// A line (or the array) is not a calibration.
    #[error(
        "line {line}: not a calibration ({message}); each line must be {{\"epoch\":N,\"points\":[[x,y,z],...22],\"ipd\":D}}"
    )]
    Parse {
        /// 1-based line number (1 for an array).
        line: usize,
        /// The JSON parser's message.
        message: String,
    },
    /// A calibration parsed but is unusable.
    #[error("line {line}: calibration of epoch {epoch} is unusable: {reason}")]
    Invalid {
        /// 1-based line number.
        line: usize,
        /// Its epoch.
        epoch: u8,
        /// [`Calibration::validate`]'s message.
        reason: &'static str,
    },
    /// The file holds no calibration.
    #[error("the calibration file holds no calibration")]
    Empty,
    /// Writing failed.
    #[error("writing calibrations: {0}")]
    Io(#[from] std::io::Error),
}

/// Write calibrations as JSON Lines.
///
/// # Errors
/// [`CalibrationFileError::Io`] when writing fails.
pub fn write_calibrations<W: Write>(
    mut out: W,
    calibrations: &[Calibration],
) -> Result<(), CalibrationFileError> {
    for c in calibrations {
        let line = serde_json::to_string(c).map_err(|e| std::io::Error::other(e.to_string()))?;
        out.write_all(line.as_bytes())?;
        out.write_all(b"\n")?;
    }
    out.flush()?;
    Ok(())
}

/// Read a calibration file's text: JSON Lines, or one JSON array.
///
/// # Errors
/// [`CalibrationFileError`] naming the line that does not parse or validate, or
/// [`CalibrationFileError::Empty`].
pub fn read_calibrations(text: &str) -> Result<Vec<Calibration>, CalibrationFileError> {
    let parse = |line: usize, s: &str| {
        serde_json::from_str::<Calibration>(s).map_err(|e| CalibrationFileError::Parse {
            line,
            message: e.to_string(),
        })
    };
    let check = |line: usize, c: Calibration| {
        c.validate()
            .map(|()| c.clone())
            .map_err(|reason| CalibrationFileError::Invalid {
                line,
                epoch: c.epoch,
                reason,
            })
    };
    let out: Vec<Calibration> = if text.trim_start().starts_with('[') {
        let all: Vec<Calibration> = serde_json::from_str(text).map_err(|e| CalibrationFileError::Parse {
            line: e.line(),
            message: e.to_string(),
        })?;
        all.into_iter().map(|c| check(1, c)).collect::<Result<_, _>>()?
    } else {
        text.lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty())
            .map(|(i, l)| parse(i + 1, l).and_then(|c| check(i + 1, c)))
            .collect::<Result<_, _>>()?
    };
    if out.is_empty() {
        return Err(CalibrationFileError::Empty);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two() -> Vec<Calibration> {
        let a = Calibration {
            epoch: 1,
            ..Calibration::generic()
        };
        let mut b = Calibration::generic();
        b.epoch = 2;
        b.points.iter_mut().for_each(|p| p[0] *= 1.1);
        let b = Calibration::new(2, b.points);
        vec![a, b]
    }

    #[test]
    fn json_lines_and_arrays_round_trip() {
        let mut buf = Vec::new();
        write_calibrations(&mut buf, &two()).unwrap();
        let text = String::from_utf8(buf).unwrap();
        assert_eq!(text.lines().count(), 2);
        assert_eq!(read_calibrations(&text).unwrap(), two());
        let array = serde_json::to_string(&two()).unwrap();
        assert_eq!(read_calibrations(&array).unwrap(), two());
        assert_eq!(read_calibrations(&format!("\n{text}\n\n")).unwrap(), two());
    }

    #[test]
    fn bad_files_name_the_line() {
        let mut buf = Vec::new();
        write_calibrations(&mut buf, &two()).unwrap();
        let text = String::from_utf8(buf).unwrap();
        let broken = format!("{}{{\"epoch\":3}}\n", text);
        assert!(matches!(
            read_calibrations(&broken),
            Err(CalibrationFileError::Parse { line: 3, .. })
        ));
        let mut bad = two();
        bad[1].ipd = 5.0;
        let mut buf = Vec::new();
        write_calibrations(&mut buf, &bad).unwrap();
        let e = read_calibrations(std::str::from_utf8(&buf).unwrap()).unwrap_err();
        assert!(
            matches!(
                e,
                CalibrationFileError::Invalid {
                    line: 2,
                    epoch: 2,
                    ..
                }
            ),
            "{e}"
        );
        assert!(matches!(
            read_calibrations(" \n"),
            Err(CalibrationFileError::Empty)
        ));
        assert!(read_calibrations("[1,2]").is_err());
    }
}
