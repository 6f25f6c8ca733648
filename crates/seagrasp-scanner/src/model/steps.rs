//! The mirror steps of one scan.

use crate::ScannerError;
use serde::{Deserialize, Serialize};

/// A set of mirror steps `first, first + stride, …` (`count` of them): one scan.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StepRange {
    /// First step.
    pub first: i32,
    /// Increment between consecutive lines (≠ 0), in galvanometer steps ρ.
    pub stride: i32,
    /// Number of lines.
    pub count: u32,
}

impl StepRange {
    /// `count` lines centred on step 0 covering `[-half, half]` steps.
    ///
    /// # Errors
    /// [`ScannerError::InvalidArgument`] for `count == 0` or `half < 0`.
    pub fn centred(half: i32, count: u32) -> Result<Self, ScannerError> {
        if count == 0 || half < 0 {
            return Err(ScannerError::InvalidArgument {
                name: "steps",
                value: format!("count {count}, half-range {half}"),
                reason: "need at least one line and a non-negative range",
            });
        }
        if count == 1 {
            return Ok(Self {
                first: 0,
                stride: 1,
                count,
            });
        }
        let stride = ((2 * half) / (count as i32 - 1)).max(1);
        let first = -(stride * (count as i32 - 1)) / 2;
        Ok(Self {
            first,
            stride,
            count,
        })
    }

    /// The steps in order.
    pub fn steps(&self) -> impl Iterator<Item = i32> + '_ {
        (0..self.count as i32).map(move |k| self.first + k * self.stride)
    }
}
