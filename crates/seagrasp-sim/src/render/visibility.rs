//! What each output pixel of the last render shows: the visibility buffer read back through
//! the per-pixel ray table, so a pixel is attributed to exactly the surface it was shaded
//! from. Ground truth for labelling (boxes of visible pixels), never for the algorithms.

use super::raster::MISS;
use super::Renderer;

/// The surface an output pixel of the last render shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Visible {
    /// Nothing (outside the distortion model's valid field).
    Nothing,
    /// The pool floor.
    Floor,
    /// A pool wall.
    Wall,
    /// The water surface (seen from below).
    Surface,
    /// Object `i` of the scene (`Scene::objects[i]`), its mesh without its markers.
    Object(usize),
    /// A motion-capture marker sphere (of any object).
    Marker,
}

/// The pixel extent of one surface in an image: inclusive pixel index bounds and the number of
/// pixels. Pixel `(u, v)` covers `[u, u + 1) × [v, v + 1)` in image coordinates whose origin is
/// the top-left corner of the image, so the extent's box is `[min_u, max_u + 1) × [min_v,
/// max_v + 1)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PixelExtent {
    /// Leftmost column.
    pub min_u: u32,
    /// Rightmost column.
    pub max_u: u32,
    /// Top row.
    pub min_v: u32,
    /// Bottom row.
    pub max_v: u32,
    /// Number of pixels.
    pub pixels: usize,
}

impl PixelExtent {
    fn add(extent: &mut Option<PixelExtent>, u: u32, v: u32) {
        match extent {
            None => {
                *extent = Some(PixelExtent {
                    min_u: u,
                    max_u: u,
                    min_v: v,
                    max_v: v,
                    pixels: 1,
                })
            }
            Some(e) => {
                e.min_u = e.min_u.min(u);
                e.max_u = e.max_u.max(u);
                e.min_v = e.min_v.min(v);
                e.max_v = e.max_v.max(v);
                e.pixels += 1;
            }
        }
    }
}

/// Per output pixel, the surface the last render showed there (row-major, `width × height`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct VisibilityMap {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Number of scene objects of the render.
    pub objects: usize,
    /// Row-major surfaces.
    pub data: Vec<Visible>,
}

impl VisibilityMap {
    /// The surface at column `u`, row `v` ([`Visible::Nothing`] outside the image).
    pub fn get(&self, u: u32, v: u32) -> Visible {
        if u >= self.width || v >= self.height {
            return Visible::Nothing;
        }
        self.data
            .get(v as usize * self.width as usize + u as usize)
            .copied()
            .unwrap_or(Visible::Nothing)
    }

    /// The visible-pixel extent of every scene object (`None` for an object with no visible
    /// pixel), indexed like `Scene::objects`.
    pub fn object_extents(&self) -> Vec<Option<PixelExtent>> {
        let mut out = vec![None; self.objects];
        let w = self.width.max(1) as usize;
        for (i, s) in self.data.iter().enumerate() {
            if let Visible::Object(k) = *s {
                if let Some(e) = out.get_mut(k) {
                    PixelExtent::add(e, (i % w) as u32, (i / w) as u32);
                }
            }
        }
        out
    }
}

impl Renderer {
    /// What each output pixel of the last render ([`Renderer::render`] or
    /// [`Renderer::render_linear`]) shows: the nearest triangle's surface at the canvas pixel
    /// that output pixel was shaded from. Before any render, every pixel shows
    /// [`Visible::Nothing`].
    pub fn visibility(&self) -> VisibilityMap {
        let (w, h) = (self.output.width, self.output.height);
        let n = w as usize * h as usize;
        let objects = self.last_objects;
        let cw = self.canvas.w;
        let data = self.rays.canvas_uv()[..n.min(self.rays.canvas_uv().len())]
            .iter()
            .map(|&uv| {
                let (u, v) = ((uv & 0xffff) as usize, (uv >> 16) as usize);
                let t = self.tri.get(v * cw + u).copied().unwrap_or(MISS);
                if t == MISS {
                    return Visible::Nothing;
                }
                match self.tris.get(t as usize).map(|s| usize::from(s.id)) {
                    None => Visible::Nothing,
                    Some(0) => Visible::Floor,
                    Some(1) => Visible::Wall,
                    Some(2) => Visible::Surface,
                    Some(id) if id - 3 < objects => Visible::Object(id - 3),
                    Some(_) => Visible::Marker,
                }
            })
            .collect();
        VisibilityMap {
            width: w,
            height: h,
            objects,
            data,
        }
    }
}
