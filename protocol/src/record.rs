//! Frame records: the JSON Lines format shared by ground truth and tracker output
//! (brief, "Frame records"), so the two can be compared line by line.

use std::io::{BufRead, Write};

use serde::{Deserialize, Serialize};

use crate::calibration::Epoch;
use crate::params::FrameParams;
use crate::points::NUM_POINTS;
use crate::pose::Pose;

/// One line of a record file.
///
/// When `face` is false the optional fields may be absent. Fields this type does not
/// know (ground truth adds some, for example the 3D front-view points) are kept in
/// `extra` and written back unchanged.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrameRecord {
    /// Frame index from 0.
    pub frame: u64,
    /// Capture time of the odd field, milliseconds.
    pub t_ms: f64,
    /// Whether a face is present.
    pub face: bool,
    /// The 22 points, `[x, y]` pixels.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub points: Option<[[f32; 2]; NUM_POINTS]>,
    /// Per point: measured (truth: visible) or not.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub valid: Option<[bool; NUM_POINTS]>,
    /// `[roll, pitch, yaw]` degrees.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pose_deg: Option<[f32; 3]>,
    /// Mean of the eye corners, pixels.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub translation_px: Option<[f32; 2]>,
    /// Per eye `[yaw, pitch]` degrees relative to the head.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gaze_deg: Option<[[f32; 2]; 2]>,
    /// Per eye opening ratio.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub eye_open: Option<[f32; 2]>,
    /// Any further fields, kept as they were.
    #[serde(flatten)]
    pub extra: serde_json::Map<String, serde_json::Value>,
}

impl FrameRecord {
    /// The record of a tracked frame. `scale` and `epoch` are not part of the record
    /// format; the scale is kept in `extra` as `scale` so nothing is lost.
    pub fn from_params(frame: u64, p: &FrameParams) -> FrameRecord {
        let mut rec = FrameRecord {
            frame,
            t_ms: p.capture_time_ms(),
            face: p.face,
            points: None,
            valid: None,
            pose_deg: None,
            translation_px: None,
            gaze_deg: None,
            eye_open: None,
            extra: Default::default(),
        };
        if p.face {
            rec.points = Some(p.points);
            rec.valid = Some(p.valid);
            rec.pose_deg = Some(p.pose.to_array());
            rec.translation_px = Some(p.translation);
            rec.gaze_deg = Some(p.gaze_deg);
            rec.eye_open = Some(p.eye_open);
            rec.extra.insert("scale".into(), serde_json::json!(p.scale));
        }
        rec
    }

    /// Frame parameters from a record, for the given epoch and scale. Missing fields
    /// of a face record are an error; a record without a face gives a no-face frame.
    pub fn to_params(&self, epoch: Epoch, scale: f32) -> Result<FrameParams, RecordError> {
        let capture_time_us = (self.t_ms.max(0.0) * 1000.0).round() as u64;
        let mut p = FrameParams::no_face(self.frame, capture_time_us, epoch);
        if !self.face {
            return Ok(p);
        }
        let missing = |field: &'static str| RecordError::MissingField {
            frame: self.frame,
            field,
        };
        p.face = true;
        p.points = self.points.ok_or_else(|| missing("points"))?;
        p.valid = self.valid.unwrap_or([true; NUM_POINTS]);
        p.pose = Pose::from_array(self.pose_deg.ok_or_else(|| missing("pose_deg"))?);
        p.translation = self.translation_px.ok_or_else(|| missing("translation_px"))?;
        p.gaze_deg = self.gaze_deg.unwrap_or_default();
        p.eye_open = self.eye_open.unwrap_or([1.0; 2]);
        p.scale = scale;
        Ok(p)
    }
}

/// What can go wrong reading a record file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RecordError {
    /// The file could not be read.
    #[error("reading frame records: {0}")]
    Io(#[from] std::io::Error),
    /// A line is not a frame record.
    #[error("line {line}: not a frame record ({source}); each line must be one JSON object as in BRIEF.md")]
    Parse {
        /// 1-based line number.
        line: usize,
        /// What the JSON parser said.
        source: serde_json::Error,
    },
    /// A face record lacks a field the conversion needs.
    #[error("frame {frame}: has a face but no `{field}`")]
    MissingField {
        /// The record's frame index.
        frame: u64,
        /// The missing field.
        field: &'static str,
    },
}

/// Read every record of a JSON Lines stream. Blank lines are skipped; the first bad
/// line is an error that names it.
pub fn read_records(reader: impl BufRead) -> Result<Vec<FrameRecord>, RecordError> {
    let mut out = Vec::new();
    for (i, line) in reader.lines().enumerate() {
        let line = line?;
        if line.trim().is_empty() {
            continue;
        }
        let rec = serde_json::from_str(&line).map_err(|source| RecordError::Parse { line: i + 1, source })?;
        out.push(rec);
    }
    Ok(out)
}

/// Write one record as one line.
pub fn write_record(mut writer: impl Write, record: &FrameRecord) -> std::io::Result<()> {
    serde_json::to_writer(&mut writer, record)?;
    writer.write_all(b"\n")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn brief_example_parses_and_round_trips() {
        let pts = vec!["[1.5,2.0]"; 22].join(",");
        let valid = vec!["true"; 22].join(",");
        let line = format!(
            r#"{{"frame":0,"t_ms":0.0,"face":true,"points":[{pts}],"valid":[{valid}],"pose_deg":[1,2,3],"translation_px":[320,240],"gaze_deg":[[1,2],[3,4]],"eye_open":[1,0.5],"points3d_front":[[0,0,0]]}}"#
        );
        let recs = read_records(line.as_bytes()).unwrap();
        assert_eq!(recs.len(), 1);
        let r = &recs[0];
        assert_eq!(r.points.unwrap()[21], [1.5, 2.0]);
        assert!(r.extra.contains_key("points3d_front"));
        let mut buf = Vec::new();
        write_record(&mut buf, r).unwrap();
        let again = read_records(buf.as_slice()).unwrap();
        assert_eq!(&again[0], r);
    }

    #[test]
    fn no_face_record_may_omit_fields() {
        let recs = read_records(&b"{\"frame\":3,\"t_ms\":100.0,\"face\":false}\n\n"[..]).unwrap();
        let p = recs[0].to_params(1, 1.0).unwrap();
        assert!(!p.face);
        assert_eq!(p.capture_time_us, 100_000);
    }

    #[test]
    fn bad_line_is_named() {
        let err = read_records(&b"{\"frame\":0,\"t_ms\":0,\"face\":false}\nnot json\n"[..]).unwrap_err();
        assert!(err.to_string().starts_with("line 2:"), "{err}");
        let err = read_records(&b"{\"frame\":0,\"t_ms\":0,\"face\":true}\n"[..]).unwrap()[0]
            .to_params(0, 1.0)
            .unwrap_err();
        assert!(err.to_string().contains("points"));
    }
}
