//! Binary morphology (square dilation and closing) and 8-connected components labelled on
//! runs.

/// A horizontal run of equal non-zero pixels of one row (`u0..=u1`), their value and their
/// component's label.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Run {
    /// Its row.
    pub(super) v: u32,
    /// Its first column.
    pub(super) u0: u32,
    /// Its last column.
    pub(super) u1: u32,
    /// The pixels' value.
    pub(super) value: u8,
    /// Its component's label.
    pub(super) label: u32,
}

/// 8-connected components of equal non-zero pixels of a `w × h` mask (of a binary mask: its
/// foreground components), as runs in raster order with labels `1..=n` numbered in the raster
/// order of each component's first pixel (as imageproc's `connected_components` numbers them;
/// checked against it in the tests), and `n`. Written by hand because imageproc labels pixel by pixel with a union–find forest the
/// size of the image, allocated per call; on runs the work and memory scale with the
/// foreground's outline instead.
pub(super) fn label_runs(mask: &[u8], w: usize, h: usize) -> (Vec<Run>, usize) {
    let mut runs: Vec<Run> = Vec::new();
    // Index of each row's first run (and one past the last row's).
    let mut row_start = Vec::with_capacity(h + 1);
    for (v, row) in mask.chunks_exact(w).take(h).enumerate() {
        row_start.push(runs.len());
        let mut u = 0;
        while u < w {
            if row[u] == 0 {
                u += 1;
                continue;
            }
            let (u0, value) = (u, row[u]);
            while u < w && row[u] == value {
                u += 1;
            }
            runs.push(Run {
                v: v as u32,
                u0: u0 as u32,
                u1: (u - 1) as u32,
                value,
                label: 0,
            });
        }
    }
    row_start.push(runs.len());
    fn find(parent: &mut [u32], mut x: u32) -> u32 {
        while parent[x as usize] != x {
            let p = parent[x as usize];
            parent[x as usize] = parent[p as usize];
            x = p;
        }
        x
    }
    let mut parent: Vec<u32> = (0..runs.len() as u32).collect();
    for v in 1..row_start.len().saturating_sub(1) {
        let (prev, cur) = (
            row_start[v - 1]..row_start[v],
            row_start[v]..row_start[v + 1],
        );
        let mut q = prev.start;
        for r in cur {
            let (a, b) = (runs[r].u0, runs[r].u1);
            // Skip runs of the row above that end before this one starts (8-connected:
            // touching diagonally counts).
            while q < prev.end && runs[q].u1 + 1 < a {
                q += 1;
            }
            let mut k = q;
            while k < prev.end && runs[k].u0 <= b + 1 {
                if runs[k].value != runs[r].value {
                    k += 1;
                    continue;
                }
                let (ra, rb) = (find(&mut parent, r as u32), find(&mut parent, k as u32));
                if ra != rb {
                    // The earlier run's root wins, so roots stay the first run of a component.
                    let (lo, hi) = (ra.min(rb), ra.max(rb));
                    parent[hi as usize] = lo;
                }
                k += 1;
            }
        }
    }
    let mut label_of_root = vec![0u32; runs.len()];
    let mut n = 0u32;
    for (i, run) in runs.iter_mut().enumerate() {
        let root = find(&mut parent, i as u32) as usize;
        if label_of_root[root] == 0 {
            n += 1;
            label_of_root[root] = n;
        }
        run.label = label_of_root[root];
    }
    (runs, n as usize)
}

/// Dilation of the non-zero pixels of `px` by a `(2r + 1)²` square (L∞ radius `r`), as 0/1.
/// Small radii OR shifted copies of whole rows, then of whole images (`4r` vectorised passes,
/// separable); larger ones use running counts, O(pixels) whatever `r`.
pub(super) fn dilate_square(px: &[u8], w: usize, h: usize, r: usize) -> Vec<u8> {
    if r <= 8 {
        return dilate_square_shifted(px, w, h, r);
    }
    dilate_square_counts(px, w, h, r)
}

/// [`dilate_square`] by ORing shifted copies (rows, then columns), clipped at the border.
fn dilate_square_shifted(px: &[u8], w: usize, h: usize, r: usize) -> Vec<u8> {
    let src: Vec<u8> = px.iter().map(|&p| u8::from(p != 0)).collect();
    let mut rows = src.clone();
    for (dst, b) in rows.chunks_exact_mut(w).zip(src.chunks_exact(w)) {
        for k in 1..=r.min(w.saturating_sub(1)) {
            for (d, &s) in dst[..w - k].iter_mut().zip(&b[k..]) {
                *d |= s;
            }
            for (d, &s) in dst[k..].iter_mut().zip(&b[..w - k]) {
                *d |= s;
            }
        }
    }
    let mut out = rows.clone();
    let n = w * h;
    for k in 1..=r.min(h.saturating_sub(1)) {
        let off = k * w;
        for (d, &s) in out[..n - off].iter_mut().zip(&rows[off..]) {
            *d |= s;
        }
        for (d, &s) in out[off..].iter_mut().zip(&rows[..n - off]) {
            *d |= s;
        }
    }
    out
}

/// [`dilate_square`] by running counts along rows then columns.
fn dilate_square_counts(px: &[u8], w: usize, h: usize, r: usize) -> Vec<u8> {
    let mut rows = vec![0u8; w * h];
    for v in 0..h {
        let src = &px[v * w..(v + 1) * w];
        let dst = &mut rows[v * w..(v + 1) * w];
        let mut count = src[..r.min(w)].iter().filter(|&&p| p != 0).count();
        for u in 0..w {
            if u + r < w && src[u + r] != 0 {
                count += 1;
            }
            if u > r && src[u - r - 1] != 0 {
                count -= 1;
            }
            dst[u] = u8::from(count > 0);
        }
    }
    // Columns: one running count per column, advanced a whole row at a time (sequential
    // memory access, vectorised), not column by column down the image.
    let mut out = vec![0u8; w * h];
    let mut count = vec![0u32; w];
    for row in rows.chunks_exact(w).take(r.min(h)) {
        for (c, &p) in count.iter_mut().zip(row) {
            *c += u32::from(p);
        }
    }
    for v in 0..h {
        if v + r < h {
            for (c, &p) in count.iter_mut().zip(&rows[(v + r) * w..(v + r + 1) * w]) {
                *c += u32::from(p);
            }
        }
        if v > r {
            for (c, &p) in count.iter_mut().zip(&rows[(v - r - 1) * w..(v - r) * w]) {
                *c -= u32::from(p);
            }
        }
        for (o, &c) in out[v * w..(v + 1) * w].iter_mut().zip(&count) {
            *o = u8::from(c > 0);
        }
    }
    out
}

/// Morphological closing of the non-zero pixels of `px` by a `(2r + 1)²` square (dilation,
/// then erosion, windows clipped at the image border): imageproc's `close` with the L∞ norm
/// (checked against it in the tests), by running counts instead of two distance transforms.
pub(super) fn close_square(px: &[u8], w: usize, h: usize, r: usize) -> Vec<u8> {
    let dilated = dilate_square(px, w, h, r);
    let holes: Vec<u8> = dilated.iter().map(|&p| u8::from(p == 0)).collect();
    dilate_square(&holes, w, h, r)
        .into_iter()
        .map(|p| u8::from(p == 0))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::GrayImage;
    use imageproc::distance_transform::Norm;
    use rand::{Rng, SeedableRng};

    fn binary_image(w: u32, h: u32, px: &[u8]) -> GrayImage {
        GrayImage::from_raw(
            w,
            h,
            px.iter().map(|&p| if p != 0 { 255 } else { 0 }).collect(),
        )
        .unwrap_or_else(|| GrayImage::new(w, h))
    }

    #[test]
    fn run_labelling_matches_imageproc() {
        use image::Luma;
        use imageproc::region_labelling::{connected_components, Connectivity};
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        for (case, density) in [0.2, 0.45, 0.6, 0.8]
            .into_iter()
            .cycle()
            .take(40)
            .enumerate()
        {
            let (w, h) = (rng.random_range(1..40usize), rng.random_range(1..30usize));
            let px: Vec<u8> = (0..w * h)
                .map(|_| u8::from(rng.random_bool(density)))
                .collect();
            let (runs, n) = label_runs(&px, w, h);
            let mut ours = vec![0u32; w * h];
            for r in &runs {
                for u in r.u0..=r.u1 {
                    ours[r.v as usize * w + u as usize] = r.label;
                }
            }
            let theirs = connected_components(
                &binary_image(w as u32, h as u32, &px),
                Connectivity::Eight,
                Luma([0u8]),
            );
            assert_eq!(ours, theirs.into_raw(), "case {case}: {w} × {h}");
            assert_eq!(n as u32, ours.iter().copied().max().unwrap_or(0));
        }
    }

    /// Touching runs of different values are different components.
    #[test]
    fn run_labelling_separates_values() {
        // 1 1 2 .
        // . . 2 1
        // . 1 . .
        let px = [1, 1, 2, 0, 0, 0, 2, 1, 0, 1, 0, 0];
        let (runs, n) = label_runs(&px, 4, 3);
        let label = |v: u32, u: u32| {
            runs.iter()
                .find(|r| r.v == v && r.u0 <= u && u <= r.u1)
                .map(|r| r.label)
        };
        assert_eq!(n, 4);
        assert_eq!(label(0, 0), Some(1));
        assert_eq!(label(0, 2), Some(2));
        assert_eq!(label(1, 2), Some(2));
        // The 1 at row 1, column 3 touches only 2s (and the first 1s only through them); the 1
        // at row 2, column 1 is two rows below the first 1s: each is its own component.
        assert_eq!(label(1, 3), Some(3));
        assert_eq!(label(2, 1), Some(4));
    }

    #[test]
    fn square_dilation_matches_imageproc() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let (w, h) = (37usize, 23usize);
        let px: Vec<u8> = (0..w * h)
            .map(|_| u8::from(rng.random::<f64>() < 0.03))
            .collect();
        for r in [0usize, 1, 3, 8, 9, 12, 40] {
            let ours = dilate_square(&px, w, h, r);
            assert_eq!(
                ours,
                dilate_square_counts(&px, w, h, r),
                "r {r}: the two methods"
            );
            let mut theirs = binary_image(w as u32, h as u32, &px);
            imageproc::morphology::dilate_mut(&mut theirs, Norm::LInf, r as u8);
            for (i, (a, b)) in ours.iter().zip(theirs.as_raw()).enumerate() {
                assert_eq!(*a != 0, *b != 0, "r {r}, pixel {i}");
            }
        }
    }

    #[test]
    fn square_closing_matches_imageproc() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let (w, h) = (41usize, 29usize);
        for density in [0.05, 0.3, 0.7] {
            let px: Vec<u8> = (0..w * h)
                .map(|_| u8::from(rng.random::<f64>() < density))
                .collect();
            for r in [1usize, 2, 4] {
                let ours = close_square(&px, w, h, r);
                let mut theirs = binary_image(w as u32, h as u32, &px);
                imageproc::morphology::close_mut(&mut theirs, Norm::LInf, r as u8);
                for (i, (a, b)) in ours.iter().zip(theirs.as_raw()).enumerate() {
                    assert_eq!(*a != 0, *b != 0, "density {density}, r {r}, pixel {i}");
                }
            }
        }
    }
}
