//! What runs around a YOLO network, whatever runs the network: Ultralytics' letterbox, the
//! output layouts of its ONNX exports, class-aware non-maximum suppression and the class names
//! it stores in a model's metadata. Used by [`crate::OnnxDetector`] (feature `onnx`); kept
//! apart from the inference engine so that every step is tested without one.
//!
//! The conventions are Ultralytics' (`ultralytics/data/augment.py` `LetterBox`,
//! `ultralytics/utils/ops.py` `scale_boxes` and `non_max_suppression`, version 8.4), so that a
//! model behaves here as it does in `yolo predict`.

use crate::types::Class;
use crate::VisionError;
use image::RgbImage;
use seagrasp_geometry::BoxPx;

/// How the rows of a YOLO output tensor are laid out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum YoloHead {
    /// YOLOv5 (`ultralytics/yolov5` exports): `cx, cy, w, h, objectness, class scores…`; a
    /// candidate's score is objectness × class score.
    V5,
    /// YOLOv8 / YOLO11 (and Ultralytics' own YOLOv5u): `cx, cy, w, h, class scores…`.
    V8,
}

/// The layout of a model's first output: `[1, attributes, anchors]` (YOLOv8's export,
/// `attributes_first`) or `[1, anchors, attributes]` (YOLOv5's).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OutputLayout {
    /// Which head.
    pub head: YoloHead,
    /// Attributes along the middle axis (`[1, 4 + nc, N]`), else along the last.
    pub attributes_first: bool,
    /// Number of candidate boxes (anchors) `N`.
    pub anchors: usize,
    /// Number of classes `nc`.
    pub classes: usize,
}

impl OutputLayout {
    /// Attributes per candidate: 4 + nc (YOLOv8) or 5 + nc (YOLOv5).
    pub fn attributes(&self) -> usize {
        match self.head {
            YoloHead::V5 => 5 + self.classes,
            YoloHead::V8 => 4 + self.classes,
        }
    }

    /// Reads the layout off an output shape for a model of `classes` classes: the axis of
    /// length 4 + nc or 5 + nc holds the attributes, the other the candidates. When both
    /// could (a square output), the longer axis is the candidates'.
    ///
    /// # Errors
    /// [`VisionError::Model`] when the shape is not `[1, a, b]` (or `[a, b]`), or when no axis
    /// has the length of either head's attributes.
    pub fn infer(shape: &[usize], classes: usize) -> Result<Self, VisionError> {
        let (a, b) = match shape {
            [1, a, b] | [a, b] => (*a, *b),
            _ => {
                return Err(VisionError::model(format!(
                    "output shape {shape:?} is not a YOLO detection output ([1, 4 + nc, N] or [1, N, 5 + nc])"
                )))
            }
        };
        if classes == 0 {
            return Err(VisionError::model("the model has no classes".into()));
        }
        let mut found: Vec<Self> = Vec::new();
        for (head, k) in [(YoloHead::V8, 4 + classes), (YoloHead::V5, 5 + classes)] {
            if a == k {
                found.push(Self {
                    head,
                    attributes_first: true,
                    anchors: b,
                    classes,
                });
            }
            if b == k {
                found.push(Self {
                    head,
                    attributes_first: false,
                    anchors: a,
                    classes,
                });
            }
        }
        // Both heads cannot match the same axis. When both axes match, the candidates are on
        // the longer one; on a square output, Ultralytics' convention decides (YOLOv8
        // attributes first, YOLOv5 attributes last).
        let rank = |l: &Self| {
            (
                l.anchors >= l.attributes(),
                (l.head == YoloHead::V8) == l.attributes_first,
            )
        };
        found
            .iter()
            .copied()
            .max_by_key(rank)
            .ok_or_else(|| {
                VisionError::model(format!(
                    "output shape {shape:?} fits neither YOLOv8's {} nor YOLOv5's {} attributes per box for {classes} classes",
                    4 + classes,
                    5 + classes
                ))
            })
    }

    /// Attribute `k` of candidate `i` in the flat output.
    #[inline]
    fn at(&self, out: &[f32], i: usize, k: usize) -> f32 {
        let idx = if self.attributes_first {
            k * self.anchors + i
        } else {
            i * self.attributes() + k
        };
        out.get(idx).copied().unwrap_or(0.0)
    }
}

/// Ultralytics' letterbox: the image scaled by one factor to fit the network input and centred
/// on a grey (114) canvas.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Letterbox {
    /// Network input width, pixels.
    pub input_w: u32,
    /// Network input height, pixels.
    pub input_h: u32,
    /// Scale from image pixels to input pixels.
    pub scale: f64,
    /// Left padding, input pixels.
    pub pad_left: u32,
    /// Top padding, input pixels.
    pub pad_top: u32,
    /// Scaled image width, input pixels.
    pub inner_w: u32,
    /// Scaled image height, input pixels.
    pub inner_h: u32,
}

impl Letterbox {
    /// The letterbox of a `width × height` image into an `input_w × input_h` input
    /// (`LetterBox(auto=False, center=True)`: `r = min(h_in / h, w_in / w)`, the scaled size
    /// rounded, padding split with `round(d − 0.1)` before and the rest after).
    ///
    /// # Errors
    /// [`VisionError::ImageSize`] for an empty image or input.
    pub fn new(width: u32, height: u32, input_w: u32, input_h: u32) -> Result<Self, VisionError> {
        if width == 0 || height == 0 || input_w == 0 || input_h == 0 {
            return Err(VisionError::ImageSize {
                width_px: width,
                height_px: height,
                reason: "an empty image or network input cannot be letterboxed",
            });
        }
        let scale =
            (f64::from(input_h) / f64::from(height)).min(f64::from(input_w) / f64::from(width));
        let inner_w = ((f64::from(width) * scale).round() as u32).clamp(1, input_w);
        let inner_h = ((f64::from(height) * scale).round() as u32).clamp(1, input_h);
        let dw = f64::from(input_w - inner_w) / 2.0;
        let dh = f64::from(input_h - inner_h) / 2.0;
        Ok(Self {
            input_w,
            input_h,
            scale,
            pad_left: (dw - 0.1).round().max(0.0) as u32,
            pad_top: (dh - 0.1).round().max(0.0) as u32,
            inner_w,
            inner_h,
        })
    }

    /// A point in input pixels (continuous, 0 at the left edge) to image pixels
    /// (`scale_boxes`: subtract the padding, divide by the scale).
    pub fn to_image(&self, x: f64, y: f64) -> (f64, f64) {
        (
            (x - f64::from(self.pad_left)) / self.scale,
            (y - f64::from(self.pad_top)) / self.scale,
        )
    }

    /// The letterboxed image as the network's input: planar RGB (`[3, input_h, input_w]`,
    /// channels first) in `[0, 1]`, written into `out` (resized as needed).
    ///
    /// The scaling is bilinear with OpenCV's `INTER_LINEAR` convention (pixel centres at
    /// half-integers, no antialiasing), written here because the `image` crate's filters
    /// antialias when shrinking and Ultralytics' preprocessing (`cv2.resize`) does not: a model
    /// sees the pixels it was validated on.
    pub fn fill_input(&self, image: &RgbImage, out: &mut Vec<f32>) {
        let (iw, ih) = (self.input_w as usize, self.input_h as usize);
        let plane = iw * ih;
        out.clear();
        out.resize(3 * plane, 114.0 / 255.0);
        let (sw, sh) = (image.width() as usize, image.height() as usize);
        if sw == 0 || sh == 0 {
            return;
        }
        let src = image.as_raw();
        let fx = sw as f64 / f64::from(self.inner_w);
        let fy = sh as f64 / f64::from(self.inner_h);
        // Per destination column: the two source columns and the weight of the second.
        let cols: Vec<(usize, usize, f32)> = (0..self.inner_w as usize)
            .map(|x| axis_sample(x, fx, sw))
            .collect();
        let (pl, pt) = (self.pad_left as usize, self.pad_top as usize);
        for y in 0..self.inner_h as usize {
            let (y0, y1, wy) = axis_sample(y, fy, sh);
            let (r0, r1) = (y0 * sw * 3, y1 * sw * 3);
            let row = (pt + y) * iw + pl;
            for (x, &(x0, x1, wx)) in cols.iter().enumerate() {
                for c in 0..3 {
                    let p = |r: usize, x: usize| f32::from(src[r + x * 3 + c]);
                    let top = p(r0, x0) + (p(r0, x1) - p(r0, x0)) * wx;
                    let bot = p(r1, x0) + (p(r1, x1) - p(r1, x0)) * wx;
                    if let Some(o) = out.get_mut(c * plane + row + x) {
                        *o = (top + (bot - top) * wy) / 255.0;
                    }
                }
            }
        }
    }
}

/// OpenCV's `INTER_LINEAR` source coordinate of destination index `d` at inverse scale `f`:
/// `s = (d + 0.5) f − 0.5`, clamped to the image, as `(floor, floor + 1, fraction)`.
fn axis_sample(d: usize, f: f64, n: usize) -> (usize, usize, f32) {
    let s = (d as f64 + 0.5) * f - 0.5;
    if s <= 0.0 {
        return (0, 0, 0.0);
    }
    let s0 = s.floor() as usize;
    if s0 + 1 >= n {
        return (n - 1, n - 1, 0.0);
    }
    (s0, s0 + 1, (s - s0 as f64) as f32)
}

/// One candidate box of a YOLO output, in image pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Candidate {
    /// Index of the class in the model's class list.
    pub class: usize,
    /// Score in `[0, 1]` (YOLOv8: the class score; YOLOv5: objectness × class score).
    pub score: f32,
    /// The box, image pixels.
    pub bbox: BoxPx,
}

/// The candidates of a flat output (`out`, laid out as `layout`) scoring at least
/// `min_score`: each candidate's best class, its box mapped back through `letterbox` and cut at
/// the `width × height` image's border. Candidates with a non-finite value are skipped.
pub fn decode(
    out: &[f32],
    layout: &OutputLayout,
    letterbox: &Letterbox,
    width: u32,
    height: u32,
    min_score: f32,
) -> Vec<Candidate> {
    let mut found = Vec::new();
    let first_class = match layout.head {
        YoloHead::V5 => 5,
        YoloHead::V8 => 4,
    };
    for i in 0..layout.anchors {
        let objectness = match layout.head {
            YoloHead::V5 => layout.at(out, i, 4),
            YoloHead::V8 => 1.0,
        };
        // NaN objectness fails this too.
        if objectness.is_nan() || objectness < min_score {
            continue;
        }
        let mut best = (0usize, f32::NEG_INFINITY);
        for c in 0..layout.classes {
            let s = layout.at(out, i, first_class + c);
            if s > best.1 {
                best = (c, s);
            }
        }
        let score = objectness * best.1;
        if !score.is_finite() || score < min_score {
            continue;
        }
        let [cx, cy, w, h] = [0, 1, 2, 3].map(|k| f64::from(layout.at(out, i, k)));
        if ![cx, cy, w, h].iter().all(|v| v.is_finite()) || w <= 0.0 || h <= 0.0 {
            continue;
        }
        let (l, t) = letterbox.to_image(cx - w / 2.0, cy - h / 2.0);
        let (r, b) = letterbox.to_image(cx + w / 2.0, cy + h / 2.0);
        let (l, r) = (
            l.clamp(0.0, f64::from(width)),
            r.clamp(0.0, f64::from(width)),
        );
        let (t, b) = (
            t.clamp(0.0, f64::from(height)),
            b.clamp(0.0, f64::from(height)),
        );
        if r <= l || b <= t {
            continue;
        }
        found.push(Candidate {
            class: best.0,
            score: score.min(1.0),
            bbox: BoxPx::from_corners(l, t, r, b),
        });
    }
    found
}

/// Class-aware non-maximum suppression: by decreasing score, a candidate is kept unless a kept
/// candidate of the same class overlaps it with IoU above `iou_threshold`; at most `max_kept`
/// are kept (Ultralytics' `non_max_suppression(agnostic=False)`).
pub fn nms(mut candidates: Vec<Candidate>, iou_threshold: f64, max_kept: usize) -> Vec<Candidate> {
    candidates.sort_by(|a, b| b.score.total_cmp(&a.score));
    let mut kept: Vec<Candidate> = Vec::new();
    for c in candidates {
        if kept.len() >= max_kept {
            break;
        }
        let suppressed = kept
            .iter()
            .any(|k| k.class == c.class && k.bbox.iou(&c.bbox) > iou_threshold);
        if !suppressed {
            kept.push(c);
        }
    }
    kept
}

/// The class names of an Ultralytics or YOLOv5 ONNX export's `names` metadata, a Python dict
/// literal such as `{0: 'fish', 1: 'fish_skeleton'}` (ids in any order, names in single or
/// double quotes), as a list indexed by id.
///
/// # Errors
/// [`VisionError::Model`] naming the text when it is not such a dict, or when its ids are not
/// `0 … n−1` each once.
pub fn parse_names(text: &str) -> Result<Vec<String>, VisionError> {
    let bad = |why: &str| VisionError::model(format!("metadata names = {text:?}: {why}"));
    let body = text
        .trim()
        .strip_prefix('{')
        .and_then(|s| s.strip_suffix('}'))
        .ok_or_else(|| bad("not a {id: 'name', …} dict"))?;
    let mut pairs: Vec<(usize, String)> = Vec::new();
    let mut rest = body.trim_start();
    while !rest.is_empty() {
        let colon = rest.find(':').ok_or_else(|| bad("an entry has no ':'"))?;
        let id: usize = rest[..colon]
            .trim()
            .parse()
            .map_err(|_| bad("an id is not a non-negative integer"))?;
        rest = rest[colon + 1..].trim_start();
        let quote = rest
            .chars()
            .next()
            .filter(|c| *c == '\'' || *c == '"')
            .ok_or_else(|| bad("a name is not quoted"))?;
        let close = rest[1..]
            .find(quote)
            .ok_or_else(|| bad("a name's quote is not closed"))?;
        pairs.push((id, rest[1..1 + close].to_string()));
        rest = rest[close + 2..].trim_start();
        rest = match rest.strip_prefix(',') {
            Some(r) => r.trim_start(),
            None if rest.is_empty() => rest,
            None => return Err(bad("entries are not separated by ','")),
        };
    }
    if pairs.is_empty() {
        return Err(bad("no classes"));
    }
    let mut names = vec![None; pairs.len()];
    for (id, name) in pairs {
        match names.get_mut(id) {
            Some(slot @ None) => *slot = Some(name),
            _ => return Err(bad("ids are not 0 … n−1, each once")),
        }
    }
    Ok(names.into_iter().flatten().collect())
}

/// seagrasp's class for a model's class name: `fish` → fish; `fish_skeleton`, `fish-skeleton`,
/// `fish skeleton` or `skeleton` → fish skeleton (any case); anything else → none (the
/// detector drops such detections).
pub fn class_for_name(name: &str) -> Option<Class> {
    let n = name.trim().to_ascii_lowercase().replace(['-', ' '], "_");
    match n.as_str() {
        "fish" => Some(Class::Fish),
        "fish_skeleton" | "skeleton" | "fishskeleton" => Some(Class::FishSkeleton),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn letterbox_of_640_by_480_into_320_square() {
        // r = min(320/480, 320/640) = 0.5: 320 × 240 inside, 80 px of padding split 40 / 40.
        let lb = Letterbox::new(640, 480, 320, 320).unwrap();
        assert_eq!(
            (lb.inner_w, lb.inner_h, lb.pad_left, lb.pad_top),
            (320, 240, 0, 40)
        );
        assert_eq!(lb.scale, 0.5);
        assert_eq!(lb.to_image(160.0, 160.0), (320.0, 240.0));
        // An odd padding: 100 × 50 into 64 × 64 → r = 0.64, 64 × 32, dh = 16 → top 16.
        let lb = Letterbox::new(100, 50, 64, 64).unwrap();
        assert_eq!(
            (lb.inner_w, lb.inner_h, lb.pad_left, lb.pad_top),
            (64, 32, 0, 16)
        );
        // 100 × 53 into 64 × 64: r = 0.64, inner 64 × round(33.92) = 34, dh = 15 → top 15.
        let lb = Letterbox::new(100, 53, 64, 64).unwrap();
        assert_eq!((lb.inner_h, lb.pad_top), (34, 15));
        // 100 × 52: inner round(33.28) = 33, dh = 15.5 → top round(15.4) = 15, bottom 16.
        let lb = Letterbox::new(100, 52, 64, 64).unwrap();
        assert_eq!((lb.inner_h, lb.pad_top), (33, 15));
        assert!(Letterbox::new(0, 10, 64, 64).is_err());
    }

    #[test]
    fn input_is_grey_padded_and_bilinear() {
        // A 4 × 2 image, left half black and right half white, into 4 × 4: r = 1, no scaling,
        // one grey row above and below.
        let mut img = RgbImage::new(4, 2);
        for (x, _, p) in img.enumerate_pixels_mut() {
            *p = image::Rgb(if x >= 2 { [255, 255, 255] } else { [0, 0, 0] });
        }
        let lb = Letterbox::new(4, 2, 4, 4).unwrap();
        let mut out = Vec::new();
        lb.fill_input(&img, &mut out);
        assert_eq!(out.len(), 3 * 16);
        let grey = 114.0 / 255.0;
        assert!(out[..4].iter().all(|v| (*v - grey).abs() < 1e-6));
        assert_eq!(&out[4..8], &[0.0, 0.0, 1.0, 1.0]);
        // Shrinking 4 → 2 columns (into 2 × 2): destination column 0 samples source x = 0.5,
        // halfway between two black pixels; column 1 samples x = 2.5 (white, white).
        let lb = Letterbox::new(4, 2, 2, 2).unwrap();
        assert_eq!((lb.inner_w, lb.inner_h, lb.pad_top), (2, 1, 0));
        lb.fill_input(&img, &mut out);
        assert_eq!(&out[..2], &[0.0, 1.0]);
        // Enlarging 2 → 4 samples at −0.25 (clamped), 0.25, 0.75, 1.25 (clamped).
        let mut img = RgbImage::new(2, 1);
        img.put_pixel(1, 0, image::Rgb([200, 200, 200]));
        let lb = Letterbox::new(2, 1, 4, 2).unwrap();
        lb.fill_input(&img, &mut out);
        let row: Vec<f32> = out[..4].iter().map(|v| v * 255.0).collect();
        for (got, want) in row.iter().zip([0.0, 50.0, 150.0, 200.0]) {
            assert!((got - want).abs() < 1e-3, "{row:?}");
        }
    }

    #[test]
    fn layouts_are_read_off_shapes() {
        let v8 = OutputLayout::infer(&[1, 6, 2100], 2).unwrap();
        assert_eq!(
            (v8.head, v8.attributes_first, v8.anchors),
            (YoloHead::V8, true, 2100)
        );
        let v5 = OutputLayout::infer(&[1, 6300, 7], 2).unwrap();
        assert_eq!(
            (v5.head, v5.attributes_first, v5.anchors),
            (YoloHead::V5, false, 6300)
        );
        let v8t = OutputLayout::infer(&[1, 2100, 6], 2).unwrap();
        assert_eq!((v8t.head, v8t.attributes_first), (YoloHead::V8, false));
        let v5t = OutputLayout::infer(&[7, 6300], 2).unwrap();
        assert_eq!((v5t.head, v5t.attributes_first), (YoloHead::V5, true));
        // 80-class COCO models: YOLOv8n at 640 → [1, 84, 8400]; YOLOv5s → [1, 25200, 85].
        assert_eq!(
            OutputLayout::infer(&[1, 84, 8400], 80).unwrap().head,
            YoloHead::V8
        );
        assert_eq!(
            OutputLayout::infer(&[1, 25200, 85], 80).unwrap().head,
            YoloHead::V5
        );
        for bad in [&[1, 3, 2100][..], &[2100], &[1, 1, 6, 2100], &[1, 9, 9]] {
            let e = OutputLayout::infer(bad, 2).unwrap_err().to_string();
            assert!(e.contains("output shape"), "{e}");
        }
        // Square: 6 × 6 with two classes could be V8 either way; the export's own order wins.
        let sq = OutputLayout::infer(&[1, 6, 6], 2).unwrap();
        assert_eq!((sq.head, sq.attributes_first), (YoloHead::V8, true));
    }

    #[test]
    fn decoding_hand_made_outputs() {
        // Two candidates, YOLOv8 attributes first ([6, 2]): candidate 0 a box centred at
        // (100, 140) in input pixels, 40 × 20, class 1 at 0.9; candidate 1 below threshold.
        let lb = Letterbox::new(640, 480, 320, 320).unwrap(); // scale 0.5, top pad 40
        let layout = OutputLayout::infer(&[1, 6, 2], 2).unwrap();
        #[rustfmt::skip]
        let out = [
            100.0, 10.0, // cx
            140.0, 10.0, // cy
            40.0, 5.0,   // w
            20.0, 5.0,   // h
            0.05, 0.1,   // class 0
            0.9, 0.2,    // class 1
        ];
        let c = decode(&out, &layout, &lb, 640, 480, 0.25);
        assert_eq!(c.len(), 1);
        assert_eq!((c[0].class, c[0].score), (1, 0.9));
        // Image box: x (80 … 120) / 0.5 = 160 … 240; y (130 − 40 … 150 − 40) / 0.5 = 180 … 220.
        assert_eq!(c[0].bbox.corners(), [160.0, 180.0, 240.0, 220.0]);
        // The same candidate in YOLOv5's layout ([2, 7], rows): score = 0.8 × 0.9.
        let layout = OutputLayout::infer(&[1, 2, 7], 2).unwrap();
        let out = [
            100.0, 140.0, 40.0, 20.0, 0.8, 0.05, 0.9, //
            10.0, 10.0, 5.0, 5.0, 0.1, 1.0, 1.0,
        ];
        let c = decode(&out, &layout, &lb, 640, 480, 0.25);
        assert_eq!(c.len(), 1);
        assert!((c[0].score - 0.72).abs() < 1e-6);
        assert_eq!(c[0].bbox.corners(), [160.0, 180.0, 240.0, 220.0]);
        // A box over the image's edge is cut there; a box in the padding only is dropped; a
        // NaN is skipped.
        let layout = OutputLayout::infer(&[1, 3, 7], 2).unwrap();
        let out = [
            0.0,
            160.0,
            40.0,
            40.0,
            1.0,
            1.0,
            0.0, //
            160.0,
            20.0,
            40.0,
            30.0,
            1.0,
            1.0,
            0.0, //
            f32::NAN,
            160.0,
            40.0,
            40.0,
            1.0,
            1.0,
            0.0,
        ];
        let c = decode(&out, &layout, &lb, 640, 480, 0.25);
        assert_eq!(c.len(), 1);
        assert_eq!(c[0].bbox.corners(), [0.0, 200.0, 40.0, 280.0]);
    }

    #[test]
    fn nms_is_per_class() {
        let b = |l: f64, class: usize, score: f32| Candidate {
            class,
            score,
            bbox: BoxPx::from_corners(l, 0.0, l + 10.0, 10.0),
        };
        // IoU of boxes offset by 1: 90 / 110 ≈ 0.82; by 5: 50 / 150 = 0.33.
        let kept = nms(
            vec![
                b(1.0, 0, 0.8),
                b(0.0, 0, 0.9),
                b(0.0, 1, 0.7),
                b(5.0, 0, 0.6),
            ],
            0.7,
            10,
        );
        let got: Vec<(usize, f32)> = kept.iter().map(|c| (c.class, c.score)).collect();
        assert_eq!(got, vec![(0, 0.9), (1, 0.7), (0, 0.6)]);
        assert_eq!(nms(vec![b(0.0, 0, 0.9), b(50.0, 0, 0.8)], 0.7, 1).len(), 1);
    }

    #[test]
    fn names_from_metadata() {
        assert_eq!(
            parse_names("{0: 'fish', 1: 'fish_skeleton'}").unwrap(),
            vec!["fish", "fish_skeleton"]
        );
        assert_eq!(
            parse_names("{1: \"it's\", 0: 'a, b'}").unwrap(),
            vec!["a, b", "it's"]
        );
        for bad in [
            "",
            "[0, 1]",
            "{}",
            "{0: fish}",
            "{0: 'a', 0: 'b'}",
            "{1: 'a'}",
            "{x: 'a'}",
            "{0: 'a' 1: 'b'}",
        ] {
            let e = parse_names(bad).unwrap_err().to_string();
            assert!(e.contains("metadata names"), "{bad}: {e}");
        }
        assert_eq!(class_for_name("Fish"), Some(Class::Fish));
        assert_eq!(class_for_name("fish-skeleton"), Some(Class::FishSkeleton));
        assert_eq!(class_for_name("person"), None);
    }

    proptest! {
        /// A box in image pixels, letterboxed forward by hand and decoded, comes back.
        #[test]
        fn decode_inverts_the_letterbox(
            w in 16u32..2000, h in 16u32..2000, side in prop::sample::select(vec![320u32, 416, 640]),
            fx in 0.1f64..0.9, fy in 0.1f64..0.9, fw in 0.01f64..0.1, fh in 0.01f64..0.1,
        ) {
            let lb = Letterbox::new(w, h, side, side).unwrap();
            prop_assert!(lb.pad_left + lb.inner_w <= side && lb.pad_top + lb.inner_h <= side);
            let (l, t) = (fx * f64::from(w), fy * f64::from(h));
            let (r, b) = (l + fw * f64::from(w), t + fh * f64::from(h));
            let fwd = |x: f64, y: f64| (x * lb.scale + f64::from(lb.pad_left), y * lb.scale + f64::from(lb.pad_top));
            let (il, it) = fwd(l, t);
            let (ir, ib) = fwd(r, b);
            let out = [((il + ir) / 2.0) as f32, ((it + ib) / 2.0) as f32, (ir - il) as f32, (ib - it) as f32, 1.0, 0.0];
            let layout = OutputLayout::infer(&[1, 6, 1], 2).unwrap();
            let c = decode(&out, &layout, &lb, w, h, 0.5);
            prop_assert_eq!(c.len(), 1);
            let got = c[0].bbox.corners();
            let tol = 1e-3 * f64::from(w.max(h)) / lb.scale.min(1.0);
            for (g, e) in got.iter().zip([l, t, r, b]) {
                prop_assert!((g - e).abs() < tol, "{:?} vs {:?}", got, [l, t, r, b]);
            }
        }
    }
}
