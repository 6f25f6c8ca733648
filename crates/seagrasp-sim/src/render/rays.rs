//! Every output pixel's line of sight and the canvas pixel it samples, computed once per camera
//! model (and memoised per process).

use super::{Canvas, CHUNK};
use crate::SimError;

/// One full chunk of output pixels' lines of sight (see [`Rays`]).
#[derive(Clone, Copy)]
pub(super) struct RayChunk<'a> {
    pub(super) x: &'a [f32; CHUNK],
    pub(super) y: &'a [f32; CHUNK],
    pub(super) len: &'a [f32; CHUNK],
    pub(super) canvas_uv: &'a [u32; CHUNK],
}

/// Every output pixel's line of sight, structure-of-arrays: undistorted normalised coordinates
/// `(x, y)` (the ray is `(x, y, 1)` in the optical frame), `√(1 + x² + y²)`, and the nearest
/// canvas pixel `(u, v)` packed as `u | v << 16` (the canvas's sentinel pixel `(0, h)`, never
/// drawn into, outside the distortion model's valid field). Padded with such misses to a whole number of [`CHUNK`]s, so shading only
/// ever sees full chunks.
#[derive(Debug, Clone, Default, PartialEq)]
pub(super) struct Rays {
    x: Vec<f32>,
    y: Vec<f32>,
    len: Vec<f32>,
    canvas_uv: Vec<u32>,
}

impl Rays {
    /// Appends one ray.
    fn push(&mut self, x: f32, y: f32, len: f32, canvas_uv: u32) {
        self.x.push(x);
        self.y.push(y);
        self.len.push(len);
        self.canvas_uv.push(canvas_uv);
    }

    /// Every pixel's canvas pixel, packed as `u | v << 16` (then the padding).
    pub(super) fn canvas_uv(&self) -> &[u32] {
        &self.canvas_uv
    }

    /// The full chunk of rays starting at pixel `start` (`None` past the end).
    pub(super) fn chunk(&self, start: usize) -> Option<RayChunk<'_>> {
        let end = start.checked_add(CHUNK)?;
        Some(RayChunk {
            x: self.x.get(start..end)?.try_into().ok()?,
            y: self.y.get(start..end)?.try_into().ok()?,
            len: self.len.get(start..end)?.try_into().ok()?,
            canvas_uv: self.canvas_uv.get(start..end)?.try_into().ok()?,
        })
    }
}

/// The canvas and the per-pixel ray tables of a camera model, computed once per process and
/// model: building them undistorts every pixel (tens of milliseconds for 640 × 480), and
/// experiments build a renderer per trial with the same camera. A memo of the pure function
/// [`compute_ray_tables`]: the same tables whether they come from the memo or not.
pub(super) fn ray_tables(
    model: &seagrasp_geometry::CameraModel,
) -> Result<(Canvas, Rays), SimError> {
    type Memo = Vec<(seagrasp_geometry::CameraModel, Canvas, Rays)>;
    static MEMO: std::sync::Mutex<Memo> = std::sync::Mutex::new(Vec::new());
    if let Ok(memo) = MEMO.lock() {
        if let Some((_, canvas, rays)) = memo.iter().find(|(m, _, _)| m == model) {
            return Ok((*canvas, rays.clone()));
        }
    }
    let (canvas, rays) = compute_ray_tables(model)?;
    if let Ok(mut memo) = MEMO.lock() {
        // A few cameras at most per process (the arm's, a calibration camera).
        if memo.len() >= 4 {
            memo.remove(0);
        }
        memo.push((*model, canvas, rays.clone()));
    }
    Ok((canvas, rays))
}

/// The canvas covering a camera model's distorted field of view and each output pixel's
/// undistorted ray and canvas pixel (for [`Renderer::new`]).
fn compute_ray_tables(model: &seagrasp_geometry::CameraModel) -> Result<(Canvas, Rays), SimError> {
    let k = model.intrinsics;
    let (w, h) = (k.width_px as usize, k.height_px as usize);
    // Undistorted normalised coordinates of every output pixel.
    let mut und = Vec::with_capacity(w * h);
    let (mut xmin, mut xmax, mut ymin, mut ymax) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for v in 0..h {
        for u in 0..w {
            let (xd, yd) =
                model.pixel_to_normalized(&seagrasp_geometry::Point2::new(u as f64, v as f64));
            let r = model.distortion.undistort(xd, yd).ok();
            if let Some((x, y)) = r {
                xmin = xmin.min(x);
                xmax = xmax.max(x);
                ymin = ymin.min(y);
                ymax = ymax.max(y);
            }
            und.push(r);
        }
    }
    // The canvas covers every output ray (capped at 3× the output size per direction).
    let xspan = (xmax - xmin).min(3.0 * w as f64 / k.fx_px);
    let yspan = (ymax - ymin).min(3.0 * h as f64 / k.fy_px);
    let xmin = xmin.max(-1.5 * w as f64 / k.fx_px);
    let ymin = ymin.max(-1.5 * h as f64 / k.fy_px);
    let canvas = Canvas {
        w: (xspan * k.fx_px).ceil() as usize + 4,
        h: (yspan * k.fy_px).ceil() as usize + 4,
        fx: k.fx_px as f32,
        fy: k.fy_px as f32,
        // Same fractional part as the output's principal point, so near the image centre
        // (and everywhere without distortion) canvas and output pixel grids coincide.
        cx: ((-xmin * k.fx_px + 1.0).ceil() + k.cx_px.rem_euclid(1.0)) as f32,
        cy: ((-ymin * k.fy_px + 1.0).ceil() + k.cy_px.rem_euclid(1.0)) as f32,
    };
    if canvas.w > 0xffff || canvas.h >= 0xffff {
        return Err(SimError::InvalidParameter {
            name: "camera.model.intrinsics".into(),
            value: format!("{} × {} canvas pixels", canvas.w, canvas.h),
            reason: "the renderer's canvas is limited to 65535 × 65534 pixels".into(),
        });
    }
    let sentinel = (canvas.h as u32) << 16;
    let mut rays = Rays::default();
    for r in und {
        match r {
            Some((x, y)) => {
                let cu = (x * k.fx_px + f64::from(canvas.cx)).round();
                let cv = (y * k.fy_px + f64::from(canvas.cy)).round();
                let inside =
                    cu >= 0.0 && cv >= 0.0 && (cu as usize) < canvas.w && (cv as usize) < canvas.h;
                rays.push(
                    x as f32,
                    y as f32,
                    (1.0 + x * x + y * y).sqrt() as f32,
                    if inside {
                        cu as u32 | (cv as u32) << 16
                    } else {
                        sentinel
                    },
                );
            }
            None => rays.push(0.0, 0.0, 1.0, sentinel),
        }
    }
    while rays.x.len() % CHUNK != 0 {
        rays.push(0.0, 0.0, 1.0, sentinel);
    }
    Ok((canvas, rays))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::CameraConfig;

    /// The memo hands out exactly what computing the tables gives, for the first and any
    /// later renderer of a camera.
    #[test]
    fn memoised_ray_tables_equal_computed_ones() {
        let model = CameraConfig::default().model;
        let fresh = compute_ray_tables(&model).expect("tables");
        for _ in 0..2 {
            let (canvas, rays) = ray_tables(&model).expect("tables");
            assert_eq!(canvas, fresh.0);
            assert_eq!(rays, fresh.1);
        }
    }
}
