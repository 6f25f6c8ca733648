//! The detector's and tracker's data types: boxes, classes, detections.

use serde::{Deserialize, Serialize};

/// Length of a [`Detection`]'s appearance descriptor (see [`Detection::appearance`]).
pub const APPEARANCE_LEN: usize = 8;

/// Most vertices of a [`Detection::outline`].
pub const OUTLINE_MAX: usize = 24;

pub use seagrasp_geometry::BoxPx;

/// The object classes of paper 1's detector.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Class {
    /// The blue 3D-printed fish.
    Fish,
    /// The off-white 3D-printed fish skeleton.
    FishSkeleton,
}

impl Class {
    /// 0 for [`Class::Fish`], 1 for [`Class::FishSkeleton`].
    pub fn index(self) -> usize {
        match self {
            Class::Fish => 0,
            Class::FishSkeleton => 1,
        }
    }

    /// The class of [`Class::index`] `i` (1 or more: [`Class::FishSkeleton`]).
    pub fn from_index(i: usize) -> Self {
        if i == 0 {
            Class::Fish
        } else {
            Class::FishSkeleton
        }
    }

    /// Lower-case name used in files and logs (the same as `seagrasp_sim::ObjectClass::name`).
    pub fn name(self) -> &'static str {
        match self {
            Class::Fish => "fish",
            Class::FishSkeleton => "fish_skeleton",
        }
    }

    /// A small integer id (0 fish, 1 fish skeleton), e.g. for MOT's class column.
    pub fn id(self) -> u32 {
        match self {
            Class::Fish => 0,
            Class::FishSkeleton => 1,
        }
    }
}

/// One detected object in one image.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Detection {
    /// The bounding box, pixels.
    pub bbox: BoxPx,
    /// The class.
    pub class: Class,
    /// Confidence in `[0, 1]`: the classifier's probability of `class` (see the crate docs).
    pub confidence: f64,
    /// An L2-normalised colour descriptor of the object's pixels for the tracker's appearance
    /// cue (compare with [`cosine_distance`]): a histogram over four chroma directions relative
    /// to the local background (blue, green, warm, magenta) × {darker, brighter} than it.
    pub appearance: [f32; APPEARANCE_LEN],
    /// The convex hull of the object's pixels (at most [`OUTLINE_MAX`] vertices, always
    /// including the points touching the box's four sides) in box-normalised coordinates
    /// `((u − u_px) / (w_px / 2), (v − v_px) / (h_px / 2))`, each in `[−1, 1]²`. What a box
    /// alone cannot tell; the tracker uses it to move boxes exactly when the camera rolls
    /// ([`crate::motion::warp_box`]). Empty when unknown.
    pub outline: Vec<[f32; 2]>,
}

/// The bin of [`Detection::appearance`] a pixel falls in, and its weight: its chroma excess
/// over the background (`e_b` blue–warm, `e_g` green–magenta, as in the crate docs) picks one
/// of four directions (blue, green, warm, magenta), `brighter` (than the background) one of two
/// halves; the weight is the chroma magnitude plus 0.01, so grey pixels count a little.
pub fn appearance_bin(e_b: f32, e_g: f32, brighter: bool) -> (usize, f32) {
    let sector = if e_b.abs() >= e_g.abs() {
        if e_b >= 0.0 {
            0
        } else {
            2
        }
    } else if e_g >= 0.0 {
        1
    } else {
        3
    };
    (
        sector * 2 + usize::from(brighter),
        (e_b * e_b + e_g * e_g).sqrt() + 0.01,
    )
}

/// Cosine distance `1 − a·b / (|a| |b|)` in `[0, 2]`; 1 when either vector is zero.
pub fn cosine_distance(a: &[f32; APPEARANCE_LEN], b: &[f32; APPEARANCE_LEN]) -> f64 {
    let (mut ab, mut aa, mut bb) = (0.0f64, 0.0f64, 0.0f64);
    for (x, y) in a.iter().zip(b) {
        let (x, y) = (f64::from(*x), f64::from(*y));
        ab += x * y;
        aa += x * x;
        bb += y * y;
    }
    if aa > 0.0 && bb > 0.0 && (aa * bb).is_finite() {
        (1.0 - ab / (aa * bb).sqrt()).clamp(0.0, 2.0)
    } else {
        1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn iou_of_hand_computed_boxes() {
        // [0, 10] × [0, 10] and [5, 15] × [0, 10]: intersection 50, union 150.
        let a = BoxPx::from_corners(0.0, 0.0, 10.0, 10.0);
        let b = BoxPx::from_corners(5.0, 0.0, 15.0, 10.0);
        assert!((a.iou(&b) - 1.0 / 3.0).abs() < 1e-12);
        assert!((a.area() - 100.0).abs() < 1e-12);
        assert_eq!(a.corners(), [0.0, 0.0, 10.0, 10.0]);
        assert!((a.iou(&a) - 1.0).abs() < 1e-12);
        let far = BoxPx::from_corners(20.0, 20.0, 30.0, 30.0);
        assert_eq!(a.iou(&far), 0.0);
        let empty = BoxPx::new(0.0, 0.0, 0.0, 0.0);
        assert_eq!(empty.iou(&empty), 0.0);
        assert!((a.coverage_of(&b) - 0.5).abs() < 1e-12);
        let u = a.union_box(&far);
        assert_eq!(u.corners(), [0.0, 0.0, 30.0, 30.0]);
    }

    #[test]
    fn clipping_and_enclosing() {
        let b = BoxPx::from_corners(-10.0, 5.0, 20.0, 500.0);
        let c = b.clipped_to_image(640, 480).unwrap();
        assert_eq!(c.corners(), [-0.5, 5.0, 20.0, 479.5]);
        assert!(BoxPx::from_corners(700.0, 0.0, 800.0, 10.0)
            .clipped_to_image(640, 480)
            .is_none());
        let e = BoxPx::enclosing([(1.0, 2.0), (5.0, -1.0), (3.0, 7.0)]).unwrap();
        assert_eq!(e.corners(), [1.0, -1.0, 5.0, 7.0]);
        assert!(BoxPx::enclosing([]).is_none());
        assert!(BoxPx::enclosing([(f64::NAN, 0.0)]).is_none());
    }

    #[test]
    fn cosine_distance_cases() {
        let mut a = [0.0f32; APPEARANCE_LEN];
        let mut b = [0.0f32; APPEARANCE_LEN];
        assert_eq!(cosine_distance(&a, &b), 1.0);
        a[0] = 1.0;
        b[0] = 2.0;
        assert!(cosine_distance(&a, &b).abs() < 1e-12);
        b[0] = 0.0;
        b[1] = 1.0;
        assert!((cosine_distance(&a, &b) - 1.0).abs() < 1e-12);
        b[1] = 0.0;
        b[0] = -1.0;
        assert!((cosine_distance(&a, &b) - 2.0).abs() < 1e-12);
    }

    proptest! {
        #[test]
        fn iou_is_symmetric_and_bounded(
            u1 in -100.0f64..100.0, v1 in -100.0f64..100.0, w1 in 0.1f64..50.0, h1 in 0.1f64..50.0,
            u2 in -100.0f64..100.0, v2 in -100.0f64..100.0, w2 in 0.1f64..50.0, h2 in 0.1f64..50.0,
        ) {
            let a = BoxPx::new(u1, v1, w1, h1);
            let b = BoxPx::new(u2, v2, w2, h2);
            let x = a.iou(&b);
            prop_assert!((x - b.iou(&a)).abs() < 1e-12);
            prop_assert!((0.0..=1.0).contains(&x));
            // The intersection never exceeds either area.
            prop_assert!(a.intersection_area(&b) <= a.area().min(b.area()) + 1e-9);
            // Corners round-trip.
            let [l, t, r, bo] = a.corners();
            let c = BoxPx::from_corners(l, t, r, bo);
            prop_assert!((c.u_px - u1).abs() < 1e-9 && (c.w_px - w1).abs() < 1e-9);
            prop_assert!((c.v_px - v1).abs() < 1e-9 && (c.h_px - h1).abs() < 1e-9);
        }
    }
}
