//! A picture of the map: the top view, occupied columns coloured by the height of their highest
//! occupied voxel, known free columns dark grey, unknown black. North (+y) is up.

use crate::tree::OccupancyOcTree;
use crate::MapError;
use image::{Rgb, RgbImage};

/// Largest picture [`render_top_view`] makes, pixels.
pub const MAX_PIXELS: u64 = 16_000_000;

/// Colour of a free (known, not occupied) column.
pub const FREE_COLOUR: Rgb<u8> = Rgb([48, 48, 56]);
/// Colour of an unknown column.
pub const UNKNOWN_COLOUR: Rgb<u8> = Rgb([0, 0, 0]);

/// Height colour ramp, `t` in [0, 1]: blue, cyan, green, yellow, red.
pub fn height_colour(t: f64) -> Rgb<u8> {
    const STOPS: [[f64; 3]; 5] = [
        [48.0, 18.0, 160.0],
        [20.0, 170.0, 220.0],
        [60.0, 200.0, 80.0],
        [240.0, 220.0, 40.0],
        [220.0, 40.0, 30.0],
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * 4.0;
    let k = (x.floor() as usize).min(3);
    let f = x - k as f64;
    let c = |a: usize| (STOPS[k][a] + (STOPS[k + 1][a] - STOPS[k][a]) * f).round() as u8;
    Rgb([c(0), c(1), c(2)])
}

/// What [`render_top_view`] drew.
#[derive(Debug, Clone)]
pub struct TopView {
    /// The picture.
    pub image: RgbImage,
    /// Map x of the left edge, metres.
    pub min_x_m: f64,
    /// Map y of the bottom edge, metres.
    pub min_y_m: f64,
    /// Edge of one pixel, metres.
    pub pixel_m: f64,
    /// Lowest and highest occupied top, metres (the ends of the colour ramp); `None` if nothing
    /// is occupied.
    pub z_range_m: Option<(f64, f64)>,
}

/// Renders the top view of all known space at `pixel_m` metres per pixel (at least the map's
/// resolution is sensible). Errors: an empty map, a bad pixel size, a picture above
/// [`MAX_PIXELS`].
pub fn render_top_view(tree: &OccupancyOcTree, pixel_m: f64) -> Result<TopView, MapError> {
    if !(pixel_m.is_finite() && pixel_m > 0.0) {
        return Err(MapError::Param {
            field: "pixel_m",
            value: pixel_m,
            reason: "must be a positive number of metres",
        });
    }
    if tree.is_empty() {
        return Err(MapError::Render {
            detail: "the map is empty (nothing observed yet)".into(),
        });
    }
    let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    let (mut z0, mut z1) = (f64::MAX, f64::MIN);
    tree.for_each_leaf(|l| {
        let h = l.size_m / 2.0;
        x0 = x0.min(l.center[0] - h);
        x1 = x1.max(l.center[0] + h);
        y0 = y0.min(l.center[1] - h);
        y1 = y1.max(l.center[1] + h);
        if tree.is_occupied_log_odds(l.log_odds) {
            z0 = z0.min(l.center[2] + h);
            z1 = z1.max(l.center[2] + h);
        }
    });
    let w = ((x1 - x0) / pixel_m).ceil().max(1.0) as u64;
    let hgt = ((y1 - y0) / pixel_m).ceil().max(1.0) as u64;
    if w * hgt > MAX_PIXELS {
        return Err(MapError::Render {
            detail: format!("{w} × {hgt} pixels at {pixel_m} m per pixel is above the limit of {MAX_PIXELS}; use larger pixels"),
        });
    }
    let (w, hgt) = (w as usize, hgt as usize);
    let mut top = vec![f64::NEG_INFINITY; w * hgt];
    let mut known = vec![false; w * hgt];
    tree.for_each_leaf(|l| {
        let h = l.size_m / 2.0;
        let px = |x: f64, n: usize| (((x - x0) / pixel_m).floor().max(0.0) as usize).min(n);
        let (i0, i1) = (
            px(l.center[0] - h, w),
            px(l.center[0] + h, w)
                .max(px(l.center[0] - h, w) + 1)
                .min(w),
        );
        let (j0, j1) = (
            px(l.center[1] - h, hgt),
            px(l.center[1] + h, hgt)
                .max(px(l.center[1] - h, hgt) + 1)
                .min(hgt),
        );
        let occ = tree.is_occupied_log_odds(l.log_odds);
        for j in j0..j1 {
            for i in i0..i1 {
                let k = j * w + i;
                known[k] = true;
                if occ {
                    top[k] = top[k].max(l.center[2] + h);
                }
            }
        }
    });
    let span = (z1 - z0).max(1e-9);
    let mut image = RgbImage::new(w as u32, hgt as u32);
    for j in 0..hgt {
        for i in 0..w {
            let k = j * w + i;
            let c = if top[k].is_finite() {
                height_colour((top[k] - z0) / span)
            } else if known[k] {
                FREE_COLOUR
            } else {
                UNKNOWN_COLOUR
            };
            image.put_pixel(i as u32, (hgt - 1 - j) as u32, c);
        }
    }
    Ok(TopView {
        image,
        min_x_m: x0,
        min_y_m: y0,
        pixel_m,
        z_range_m: (z1 >= z0).then_some((z0, z1)),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use seagrasp_geometry::Point3;

    #[test]
    fn two_columns_coloured_by_height() {
        let mut t = OccupancyOcTree::with_resolution(1.0).unwrap();
        t.update_point(&Point3::new(0.5, 0.5, 0.5), true).unwrap(); // top at 1
        t.update_point(&Point3::new(2.5, 0.5, 3.5), true).unwrap(); // top at 4
        t.update_point(&Point3::new(1.5, 0.5, 0.5), false).unwrap();
        let v = render_top_view(&t, 1.0).unwrap();
        assert_eq!(v.image.dimensions(), (3, 1));
        assert_eq!(v.z_range_m, Some((1.0, 4.0)));
        assert_eq!(*v.image.get_pixel(0, 0), height_colour(0.0));
        assert_eq!(*v.image.get_pixel(1, 0), FREE_COLOUR);
        assert_eq!(*v.image.get_pixel(2, 0), height_colour(1.0));
        assert!(render_top_view(&OccupancyOcTree::with_resolution(1.0).unwrap(), 1.0).is_err());
        assert!(render_top_view(&t, 0.0).is_err());
    }
}
