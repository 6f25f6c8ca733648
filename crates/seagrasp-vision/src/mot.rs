//! Tracks in the MOT Challenge text format.
//!
//! One line per track and frame: `frame,id,bb_left,bb_top,bb_width,bb_height,conf,-1,-1,-1`
//! with 1-based frame numbers and the box's top-left corner and size in pixels (MOT16/17's
//! `gt`/result layout; the last three fields, world coordinates, are unused: −1).

use crate::tracker::TrackOutput;
use crate::types::BoxPx;
use crate::VisionError;
use std::io::Write;

/// One line of a MOT file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotRow {
    /// Frame number, 1-based.
    pub frame: u32,
    /// Track id.
    pub id: u64,
    /// The box.
    pub bbox: BoxPx,
    /// Confidence.
    pub confidence: f64,
}

impl MotRow {
    /// A row for track output `t` in `frame` (1-based).
    pub fn from_track(frame: u32, t: &TrackOutput) -> Self {
        Self {
            frame,
            id: t.id,
            bbox: t.bbox,
            confidence: t.confidence,
        }
    }

    /// The row as a line of text (no newline). Numbers use Rust's shortest round-trip
    /// formatting, so parsing gives back exactly the same values.
    pub fn to_line(&self) -> String {
        format!(
            "{},{},{},{},{},{},{},-1,-1,-1",
            self.frame,
            self.id,
            self.bbox.left(),
            self.bbox.top(),
            self.bbox.w_px,
            self.bbox.h_px,
            self.confidence
        )
    }
}

/// Writes `rows`, one line each.
///
/// # Errors
/// [`VisionError::Io`] if writing fails; [`VisionError::InvalidParameter`] for a frame
/// number 0 (MOT frames are 1-based).
pub fn write_mot<W: Write>(writer: &mut W, rows: &[MotRow]) -> Result<(), VisionError> {
    for r in rows {
        if r.frame == 0 {
            return Err(VisionError::InvalidParameter {
                name: "frame",
                value: 0.0,
                reason: "MOT frame numbers are 1-based",
            });
        }
        writeln!(writer, "{}", r.to_line()).map_err(|e| VisionError::Io {
            source: seagrasp_geometry::Cause::new(e),
        })?;
    }
    Ok(())
}

/// Parses MOT text (blank lines are skipped; extra trailing fields are allowed).
///
/// # Errors
/// [`VisionError::MotParse`] naming the 1-based line and what is wrong.
pub fn parse_mot(text: &str) -> Result<Vec<MotRow>, VisionError> {
    let mut out = Vec::new();
    for (k, line) in text.lines().enumerate() {
        let line_no = k + 1;
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        let err = |message: String| VisionError::MotParse {
            line: line_no,
            message,
        };
        let f: Vec<&str> = line.split(',').map(str::trim).collect();
        if f.len() < 7 {
            return Err(err(format!(
                "expected at least 7 fields, found {}",
                f.len()
            )));
        }
        let frame: u32 = f[0]
            .parse()
            .map_err(|_| err(format!("frame '{}' is not a positive integer", f[0])))?;
        if frame == 0 {
            return Err(err("frame numbers are 1-based".into()));
        }
        let id: u64 = f[1]
            .parse()
            .map_err(|_| err(format!("id '{}' is not a non-negative integer", f[1])))?;
        let mut nums = [0.0f64; 5];
        for (j, (n, name)) in nums
            .iter_mut()
            .zip(["bb_left", "bb_top", "bb_width", "bb_height", "conf"])
            .enumerate()
        {
            *n = f[2 + j]
                .parse()
                .ok()
                .filter(|x: &f64| x.is_finite())
                .ok_or_else(|| err(format!("{name} '{}' is not a finite number", f[2 + j])))?;
        }
        if nums[2] < 0.0 || nums[3] < 0.0 {
            return Err(err("negative box size".into()));
        }
        out.push(MotRow {
            frame,
            id,
            bbox: BoxPx::from_ltwh(nums[0], nums[1], nums[2], nums[3]),
            confidence: nums[4],
        });
    }
    Ok(out)
}
