//! The time-ordered buffer of samples (camera pose + box) both incremental estimators keep.

use crate::types::validate_next;
use crate::{RangingError, Sample};

/// The samples an incremental estimator has accepted, in the order they were pushed.
///
/// [`SampleBuffer::push`] validates each new sample the way the batch functions validate a
/// whole sequence ([`Sample::validate`]: finite time, a proper pose, a positive box; and a time
/// no earlier than the previous sample's), so an estimator fed one sample at a time accepts
/// exactly the sequences its batch form accepts. A rejected sample leaves the buffer unchanged.
/// [`crate::PaperEstimator`] and [`crate::SeagraspEstimator`] keep their samples in one.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SampleBuffer {
    samples: Vec<Sample>,
}

impl SampleBuffer {
    /// An empty buffer.
    pub fn new() -> Self {
        Self::default()
    }

    /// Validates `sample` as the next one and appends it. On error the buffer is unchanged.
    ///
    /// # Errors
    /// [`RangingError::InvalidSample`] or [`RangingError::TimeNotIncreasing`].
    pub fn push(&mut self, sample: Sample) -> Result<(), RangingError> {
        validate_next(
            &sample,
            self.samples.len(),
            self.samples.last().map(|s| s.t_s),
        )?;
        self.samples.push(sample);
        Ok(())
    }

    /// The samples, oldest first.
    pub fn as_slice(&self) -> &[Sample] {
        &self.samples
    }

    /// The latest sample and every earlier one (`None` while empty).
    pub fn split_last(&self) -> Option<(&Sample, &[Sample])> {
        self.samples.split_last()
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// True if there is no sample.
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// Forgets all samples.
    pub fn clear(&mut self) {
        self.samples.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::SampleBuffer;
    use crate::{BoxPx, RangingError, Sample};
    use seagrasp_geometry::Pose;

    fn sample(t_s: f64, w_px: f64) -> Sample {
        let b = BoxPx {
            u_px: 320.0,
            v_px: 240.0,
            w_px,
            h_px: 40.0,
        };
        Sample::new(t_s, Pose::translation(t_s, 0.0, 0.0), b)
    }

    #[test]
    fn a_rejected_sample_leaves_the_buffer_unchanged() {
        let mut buf = SampleBuffer::new();
        assert!(buf.split_last().is_none());
        assert!(buf.push(sample(1.0, 50.0)).is_ok());
        assert!(buf.push(sample(2.0, 60.0)).is_ok());
        let before = buf.clone();
        assert!(matches!(
            buf.push(sample(1.5, 70.0)),
            Err(RangingError::TimeNotIncreasing { index: 2, .. })
        ));
        assert!(matches!(
            buf.push(sample(3.0, -1.0)),
            Err(RangingError::InvalidSample { .. })
        ));
        assert_eq!(buf, before);
        assert_eq!(buf.len(), 2);
        let (latest, earlier) = buf.split_last().unwrap();
        assert_eq!((latest.t_s, earlier.len()), (2.0, 1));
        buf.clear();
        assert!(buf.is_empty());
    }
}
