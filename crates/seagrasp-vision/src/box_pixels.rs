//! The object's pixels inside a detector's box, for detectors that give boxes only (a YOLO
//! network): what the classical detector knows from its components — a foreground mask (the
//! mission reads the object's image orientation off it) and the tracker's appearance
//! descriptor — recovered from the box and the ring of background just outside it.
//!
//! Per box: the background colour is the per-channel median of a ring `ring_px` wide around
//! the box (inside the image); each pixel in the box gets its colour distance from it in
//! linear RGB chroma and log-luminance; the foreground is the pixels above an Otsu threshold of
//! those distances (and above a floor, so a box on a flat background yields nothing). The
//! descriptor follows the classical detector's definition ([`crate::Detection::appearance`]):
//! foreground pixels binned by chroma direction relative to the background (blue, green, warm,
//! magenta) × darker or brighter, weighted by chroma magnitude, L2-normalised.

use crate::types::{Detection, APPEARANCE_LEN};
use image::{GrayImage, Luma, RgbImage};

/// Width of the background ring around a box, pixels.
const RING_PX: i64 = 4;
/// Smallest colour distance a foreground pixel has from the ring's median.
const MIN_DISTANCE: f32 = 0.04;

/// sRGB byte to linear intensity.
fn linear(c: u8) -> f32 {
    let x = f32::from(c) / 255.0;
    if x <= 0.04045 {
        x / 12.92
    } else {
        ((x + 0.055) / 1.055).powf(2.4)
    }
}

/// Chroma `(B − R)/Σ`, `(2G − R − B)/Σ` and log-luminance of a pixel.
fn features(p: &[u8; 3], lut: &[f32; 256]) -> [f32; 3] {
    let (r, g, b) = (lut[p[0] as usize], lut[p[1] as usize], lut[p[2] as usize]);
    let s = (r + g + b).max(1e-4);
    [(b - r) / s, (2.0 * g - r - b) / s, (s / 3.0).ln()]
}

fn median(v: &mut [f32]) -> f32 {
    if v.is_empty() {
        return 0.0;
    }
    let mid = v.len() / 2;
    v.select_nth_unstable_by(mid, f32::total_cmp);
    v[mid]
}

/// Otsu's threshold of `values` over 64 bins between their minimum and maximum.
fn otsu(values: &[f32]) -> f32 {
    let (lo, hi) = values
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    if hi.partial_cmp(&lo) != Some(std::cmp::Ordering::Greater) {
        return hi;
    }
    const BINS: usize = 64;
    let mut hist = [0u32; BINS];
    let scale = (BINS as f32 - 1.0) / (hi - lo);
    for &v in values {
        hist[((v - lo) * scale) as usize] += 1;
    }
    let total = values.len() as f64;
    let sum_all: f64 = hist
        .iter()
        .enumerate()
        .map(|(i, &c)| i as f64 * f64::from(c))
        .sum();
    let (mut w0, mut sum0, mut best, mut best_i) = (0.0f64, 0.0f64, -1.0f64, 0usize);
    for (i, &c) in hist.iter().enumerate() {
        w0 += f64::from(c);
        sum0 += i as f64 * f64::from(c);
        let w1 = total - w0;
        if w0 == 0.0 || w1 == 0.0 {
            continue;
        }
        let (m0, m1) = (sum0 / w0, (sum_all - sum0) / w1);
        let between = w0 * w1 * (m0 - m1) * (m0 - m1);
        if between > best {
            best = between;
            best_i = i;
        }
    }
    lo + (best_i as f32 + 0.5) / scale
}

/// Marks the foreground pixels of each detection's box in `mask` (255; the rest of the box 0)
/// and fills in each detection's appearance descriptor. `mask` is resized to the image and
/// cleared first; pixels outside every box stay 0.
pub fn segment_boxes(image: &RgbImage, detections: &mut [Detection], mask: &mut GrayImage) {
    let (w, h) = (i64::from(image.width()), i64::from(image.height()));
    if mask.dimensions() != image.dimensions() {
        *mask = GrayImage::new(image.width(), image.height());
    } else {
        mask.fill(0);
    }
    let mut lut = [0f32; 256];
    for (i, v) in lut.iter_mut().enumerate() {
        *v = linear(i as u8);
    }
    let px = |u: i64, v: i64| image.get_pixel(u as u32, v as u32).0;
    for d in detections.iter_mut() {
        let [l, t, r, b] = d.bbox.corners();
        let (u0, v0) = (
            (l.round() as i64).clamp(0, w - 1),
            (t.round() as i64).clamp(0, h - 1),
        );
        let (u1, v1) = (
            ((r.round() as i64) - 1).clamp(u0, w - 1),
            ((b.round() as i64) - 1).clamp(v0, h - 1),
        );
        // The ring: pixels within RING_PX outside the box.
        let mut ring: [Vec<f32>; 3] = Default::default();
        for v in (v0 - RING_PX).max(0)..=(v1 + RING_PX).min(h - 1) {
            for u in (u0 - RING_PX).max(0)..=(u1 + RING_PX).min(w - 1) {
                if (u0..=u1).contains(&u) && (v0..=v1).contains(&v) {
                    continue;
                }
                let f = features(&px(u, v), &lut);
                for (k, x) in f.iter().enumerate() {
                    ring[k].push(*x);
                }
            }
        }
        if ring[0].is_empty() {
            // A box over the whole image: no background to compare with.
            continue;
        }
        let bg = [
            median(&mut ring[0]),
            median(&mut ring[1]),
            median(&mut ring[2]),
        ];
        let inside: Vec<[f32; 3]> = (v0..=v1)
            .flat_map(|v| (u0..=u1).map(move |u| (u, v)))
            .map(|(u, v)| features(&px(u, v), &lut))
            .collect();
        // Chroma counts fully; log-luminance (a factor e per unit) at a quarter.
        let dist: Vec<f32> = inside
            .iter()
            .map(|f| {
                let (db, dg, dl) = (f[0] - bg[0], f[1] - bg[1], 0.25 * (f[2] - bg[2]));
                (db * db + dg * dg + dl * dl).sqrt()
            })
            .collect();
        let threshold = otsu(&dist).max(MIN_DISTANCE);
        let mut hist = [0f32; APPEARANCE_LEN];
        let bw = (u1 - u0 + 1) as usize;
        for (i, (f, dd)) in inside.iter().zip(&dist).enumerate() {
            if *dd < threshold {
                continue;
            }
            let (u, v) = (u0 + (i % bw) as i64, v0 + (i / bw) as i64);
            mask.put_pixel(u as u32, v as u32, Luma([255]));
            let (bin, weight) =
                crate::types::appearance_bin(f[0] - bg[0], f[1] - bg[1], f[2] > bg[2]);
            hist[bin] += weight;
        }
        let norm = hist.iter().map(|x| x * x).sum::<f32>().sqrt();
        if norm > 0.0 {
            d.appearance = hist.map(|x| x / norm);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::types::{BoxPx, Class};

    fn det(l: f64, t: f64, r: f64, b: f64) -> Detection {
        Detection {
            bbox: BoxPx::from_corners(l, t, r, b),
            class: Class::Fish,
            confidence: 0.9,
            appearance: [0.0; APPEARANCE_LEN],
            outline: vec![],
        }
    }

    #[test]
    fn a_blue_bar_on_grey_is_found_with_its_colour() {
        // Grey background, a blue 40 × 6 bar at (30…69, 47…52); the box has 5 px of margin.
        let mut img = RgbImage::from_pixel(100, 100, image::Rgb([120, 120, 120]));
        for v in 47..53 {
            for u in 30..70 {
                img.put_pixel(u, v, image::Rgb([10, 40, 150]));
            }
        }
        let mut d = vec![det(25.0, 42.0, 75.0, 58.0)];
        let mut mask = GrayImage::new(1, 1);
        segment_boxes(&img, &mut d, &mut mask);
        let on: usize = mask.pixels().filter(|p| p[0] > 0).count();
        assert_eq!(on, 40 * 6);
        assert!(mask.get_pixel(30, 47)[0] > 0 && mask.get_pixel(29, 47)[0] == 0);
        // Blue and darker than the grey: bin 0 (blue, darker) holds everything.
        assert!(
            (d[0].appearance[0] - 1.0).abs() < 1e-6,
            "{:?}",
            d[0].appearance
        );
    }

    #[test]
    fn a_box_on_flat_background_marks_nothing() {
        let img = RgbImage::from_pixel(50, 50, image::Rgb([90, 100, 110]));
        let mut d = vec![det(10.0, 10.0, 30.0, 30.0), det(0.0, 0.0, 50.0, 50.0)];
        let mut mask = GrayImage::new(50, 50);
        segment_boxes(&img, &mut d, &mut mask);
        assert!(mask.pixels().all(|p| p[0] == 0));
        assert_eq!(d[0].appearance, [0.0; APPEARANCE_LEN]);
    }

    #[test]
    fn otsu_splits_two_clusters() {
        let mut v = vec![0.1f32; 50];
        v.extend(vec![0.9f32; 50]);
        let t = otsu(&v);
        assert!(t > 0.1 && t < 0.9, "{t}");
    }
}
