//! Axis-aligned boxes in image pixels, shared by detection, tracking and ranging.

use serde::{Deserialize, Serialize};

/// An axis-aligned box in pixels: centre `(u_px, v_px)` and size `(w_px, h_px)`.
///
/// Pixel centres are at integer coordinates (the convention of
/// [`crate::CameraModel`]): a box covering exactly the pixels with columns
/// `u0..=u1` has left edge `u0 − 0.5` and right edge `u1 + 0.5`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxPx {
    /// Centre column, pixels.
    pub u_px: f64,
    /// Centre row, pixels.
    pub v_px: f64,
    /// Width, pixels (≥ 0 for a valid box).
    pub w_px: f64,
    /// Height, pixels (≥ 0 for a valid box).
    pub h_px: f64,
}

impl BoxPx {
    /// A box from its centre and size.
    pub fn new(u_px: f64, v_px: f64, w_px: f64, h_px: f64) -> Self {
        Self {
            u_px,
            v_px,
            w_px,
            h_px,
        }
    }

    /// A box from its corners `(left, top)` and `(right, bottom)` (swapped corners are
    /// reordered).
    pub fn from_corners(left: f64, top: f64, right: f64, bottom: f64) -> Self {
        let (l, r) = if left <= right {
            (left, right)
        } else {
            (right, left)
        };
        let (t, b) = if top <= bottom {
            (top, bottom)
        } else {
            (bottom, top)
        };
        Self {
            u_px: 0.5 * (l + r),
            v_px: 0.5 * (t + b),
            w_px: r - l,
            h_px: b - t,
        }
    }

    /// A box from MOT-style left, top, width, height.
    pub fn from_ltwh(left: f64, top: f64, w_px: f64, h_px: f64) -> Self {
        Self {
            u_px: left + 0.5 * w_px,
            v_px: top + 0.5 * h_px,
            w_px,
            h_px,
        }
    }

    /// The smallest box containing every point (`None` for no points or a non-finite one).
    pub fn enclosing(points: impl IntoIterator<Item = (f64, f64)>) -> Option<Self> {
        let mut any = false;
        let (mut l, mut t, mut r, mut b) = (
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        );
        for (u, v) in points {
            if !(u.is_finite() && v.is_finite()) {
                return None;
            }
            any = true;
            l = l.min(u);
            r = r.max(u);
            t = t.min(v);
            b = b.max(v);
        }
        any.then(|| Self::from_corners(l, t, r, b))
    }

    /// Corners `[left, top, right, bottom]`, pixels.
    pub fn corners(&self) -> [f64; 4] {
        [
            self.u_px - 0.5 * self.w_px,
            self.v_px - 0.5 * self.h_px,
            self.u_px + 0.5 * self.w_px,
            self.v_px + 0.5 * self.h_px,
        ]
    }

    /// Left edge, pixels.
    pub fn left(&self) -> f64 {
        self.u_px - 0.5 * self.w_px
    }

    /// Top edge, pixels.
    pub fn top(&self) -> f64 {
        self.v_px - 0.5 * self.h_px
    }

    /// Area, pixels² (0 for a degenerate or inverted box).
    pub fn area(&self) -> f64 {
        self.w_px.max(0.0) * self.h_px.max(0.0)
    }

    /// Area of the intersection with `other`, pixels².
    pub fn intersection_area(&self, other: &BoxPx) -> f64 {
        let [l1, t1, r1, b1] = self.corners();
        let [l2, t2, r2, b2] = other.corners();
        let w = (r1.min(r2) - l1.max(l2)).max(0.0);
        let h = (b1.min(b2) - t1.max(t2)).max(0.0);
        w * h
    }

    /// Intersection over union with `other`, in `[0, 1]` (0 when both are empty).
    pub fn iou(&self, other: &BoxPx) -> f64 {
        let i = self.intersection_area(other);
        let u = self.area() + other.area() - i;
        if u > 0.0 && u.is_finite() {
            (i / u).clamp(0.0, 1.0)
        } else {
            0.0
        }
    }

    /// The smallest box containing both.
    pub fn union_box(&self, other: &BoxPx) -> BoxPx {
        let [l1, t1, r1, b1] = self.corners();
        let [l2, t2, r2, b2] = other.corners();
        BoxPx::from_corners(l1.min(l2), t1.min(t2), r1.max(r2), b1.max(b2))
    }

    /// The part of the box inside `[−0.5, width − 0.5] × [−0.5, height − 0.5]` (the image's
    /// pixel area); `None` if nothing is left.
    pub fn clipped_to_image(&self, width_px: u32, height_px: u32) -> Option<BoxPx> {
        let [l, t, r, b] = self.corners();
        let (wmax, hmax) = (f64::from(width_px) - 0.5, f64::from(height_px) - 0.5);
        let (l, t, r, b) = (l.max(-0.5), t.max(-0.5), r.min(wmax), b.min(hmax));
        (r > l && b > t).then(|| BoxPx::from_corners(l, t, r, b))
    }

    /// True if every field is finite and the size non-negative.
    pub fn is_valid(&self) -> bool {
        [self.u_px, self.v_px, self.w_px, self.h_px]
            .iter()
            .all(|x| x.is_finite())
            && self.w_px >= 0.0
            && self.h_px >= 0.0
    }

    /// Fraction of `other`'s area that lies inside this box (0 for an empty `other`).
    pub fn coverage_of(&self, other: &BoxPx) -> f64 {
        let a = other.area();
        if a > 0.0 {
            self.intersection_area(other) / a
        } else {
            0.0
        }
    }
}
