//! Rasterisation: meshes transformed into the optical frame, clipped at the near plane, set up
//! as screen triangles and depth-tested into the canvas's visibility buffer.

use super::Renderer;
use crate::mesh::TriMesh;
use crate::scene::Scene;
use nalgebra::{Isometry3, Point3, Vector3};
use rayon::prelude::*;
use seagrasp_geometry::Pose;

/// Near clipping distance, metres.
const NEAR_M: f32 = 0.005;

/// The rasterised canvas as shading reads it: a visibility buffer. Each canvas pixel holds the
/// index of the nearest triangle ([`MISS`] where nothing was hit); shading evaluates that
/// triangle's planes at the pixel, which gives exactly the values the rasteriser compared and
/// would have stored (same operations in the same order), from 4 bytes per pixel instead of
/// the 18 of 1/z, normal and material.
#[derive(Clone, Copy)]
pub(super) struct CanvasView<'a> {
    /// Canvas width, pixels.
    pub(super) w: usize,
    /// Nearest triangle per canvas pixel, then the sentinel pixel (always [`MISS`]).
    pub(super) tri: &'a [u32],
    /// The triangles it indexes.
    pub(super) tris: &'a [ScreenTri],
}

/// The visibility buffer's value where no triangle was hit.
pub(super) const MISS: u32 = u32::MAX;

#[derive(Clone, Copy)]
struct Vert {
    p: [f32; 3],
    n: [f32; 3],
}

/// One band of canvas rows: depth and visibility slices.
struct CanvasBand<'a> {
    /// 1/z.
    depth: &'a mut [f32],
    /// Index of the nearest triangle.
    tri: &'a mut [u32],
}

/// A triangle set up for rasterisation: the three edge functions (each equal to one
/// barycentric coordinate), the planes of 1/z and of the perspective-weighted normal over the
/// canvas, material id and its pixel bounds.
#[derive(Debug, Clone, Copy)]
pub(super) struct ScreenTri {
    e: [[f32; 3]; 3],
    /// `1/z`, then the three components of `Σᵢ bᵢ n_i / z_i` (the normal interpolated
    /// perspective-correctly, up to the factor `z` that normalisation removes), each an affine
    /// function `A x + B y + C` of the canvas position: the barycentrics `bᵢ` are, and so are
    /// these sums of them. Evaluating planes needs no division per pixel.
    pub(super) plane: [[f32; 3]; 4],
    /// Material id.
    pub(super) id: u16,
    /// `[min x, max x, min y, max y]` of covered pixel centres, clamped to the canvas.
    bounds: [f32; 4],
}

impl ScreenTri {
    /// Rasterises the rows `y0..y1` of this triangle into a band of the canvas whose first row
    /// is `y0` (depth test, perspective-correct normal, material id).
    fn raster(&self, index: u32, w: usize, y0: usize, y1: usize, band: &mut CanvasBand<'_>) {
        #[cfg(target_arch = "x86_64")]
        if seagrasp_geometry::simd::avx2() {
            // SAFETY: the CPU supports AVX2 (checked at run time just above).
            unsafe { self.raster_avx2(index, w, y0, y1, band) };
            return;
        }
        self.raster_impl(index, w, y0, y1, band);
    }

    /// [`ScreenTri::raster`] compiled for AVX2 (bit-identical: no FMA).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn raster_avx2(&self, index: u32, w: usize, y0: usize, y1: usize, band: &mut CanvasBand<'_>) {
        self.raster_impl(index, w, y0, y1, band);
    }

    #[inline(always)]
    fn raster_impl(&self, index: u32, w: usize, y0: usize, y1: usize, band: &mut CanvasBand<'_>) {
        let [minx, maxx, miny, maxy] = self.bounds;
        let ya = (miny as usize).max(y0);
        let yb = (maxy as usize + 1).min(y1);
        let [e0, e1, e2] = self.e;
        let plane = self.plane;
        for y in ya..yb {
            let fy = y as f32;
            // The span of this row where all three edge functions are ≥ 0, solved per edge
            // (e(x) = A x + C ≥ 0), so large triangles cost nothing outside themselves.
            let (mut lo, mut hi) = (minx, maxx);
            for e in [e0, e1, e2] {
                let cst = e[1] * fy + e[2];
                if e[0] > 0.0 {
                    lo = lo.max((-cst / e[0]).ceil());
                } else if e[0] < 0.0 {
                    hi = hi.min((-cst / e[0]).floor());
                } else if cst < 0.0 {
                    hi = lo - 1.0;
                }
            }
            if lo > hi {
                continue;
            }
            let (x0, x1) = (lo as i32 as usize, hi as i32 as usize);
            let base = plane[0][1] * fy + plane[0][2];
            let row = (y - y0) * w;
            let span = row + x0..row + x1 + 1;
            let fragments = band.depth[span.clone()].iter_mut().zip(&mut band.tri[span]);
            // Branch-free (selects), so it vectorises.
            for (i, (d, t)) in fragments.enumerate() {
                let fx = (x0 + i) as i32 as f32;
                let iz = plane[0][0] * fx + base;
                // Larger 1/z is nearer.
                let nearer = iz > *d;
                *d = if nearer { iz } else { *d };
                *t = if nearer { index } else { *t };
            }
        }
    }
}

impl Renderer {
    /// Sets up every triangle of the scene seen from `world_from_optical` and rasterises
    /// them into the visibility buffer (and depth).
    pub(super) fn rasterize(&mut self, scene: &Scene, world_from_optical: &Pose) {
        self.tris.clear();
        self.last_objects = scene.objects.len();
        let optical_from_world = world_from_optical.inverse();
        let pool = &scene.pool;
        let (hl, hw) = (pool.length_m / 2.0, pool.width_m / 2.0);
        let cxp = pool.centre_x_m;
        // Pool: floor (material 0), walls (1), surface (2).
        let floor = TriMesh::quad(pool.length_m, pool.width_m);
        let floor_pose = Isometry3::translation(cxp, 0.0, 0.0);
        self.setup_mesh(&floor, &(optical_from_world * floor_pose), 0);
        let surface_pose = Isometry3::new(
            Vector3::new(cxp, 0.0, pool.depth_m),
            Vector3::x() * std::f64::consts::PI,
        );
        self.setup_mesh(&floor, &(optical_from_world * surface_pose), 2);
        let end_wall = TriMesh::quad(pool.depth_m, pool.width_m);
        for (x, angle) in [
            (cxp + hl, -std::f64::consts::FRAC_PI_2),
            (cxp - hl, std::f64::consts::FRAC_PI_2),
        ] {
            let pose = Isometry3::new(
                Vector3::new(x, 0.0, pool.depth_m / 2.0),
                Vector3::y() * angle,
            );
            self.setup_mesh(&end_wall, &(optical_from_world * pose), 1);
        }
        let side_wall = TriMesh::quad(pool.length_m, pool.depth_m);
        for (y, angle) in [
            (hw, std::f64::consts::FRAC_PI_2),
            (-hw, -std::f64::consts::FRAC_PI_2),
        ] {
            let pose = Isometry3::new(
                Vector3::new(cxp, y, pool.depth_m / 2.0),
                Vector3::x() * angle,
            );
            self.setup_mesh(&side_wall, &(optical_from_world * pose), 1);
        }
        for (i, obj) in scene.objects.iter().enumerate() {
            let id = (3 + i) as u16;
            self.setup_mesh(&obj.mesh, &(optical_from_world * obj.pose), id);
        }
        let marker_id = (3 + scene.objects.len()) as u16;
        let unit_sphere = std::mem::take(&mut self.unit_sphere);
        for obj in &scene.objects {
            for m in &obj.markers {
                let c = obj.pose * Point3::from(m.offset_m);
                // Unit sphere scaled by the radius: a similarity, so normals stay unit.
                let mut pose = optical_from_world * Isometry3::translation(c.x, c.y, c.z);
                let scale = m.radius_m;
                pose.translation.vector /= scale;
                self.setup_mesh_scaled(&unit_sphere, &pose, scale as f32, marker_id);
            }
        }
        self.unit_sphere = unit_sphere;
        // Rasterise: bands of rows, each owning its slice of the canvas, every band walking the
        // triangles that overlap it. Bands are independent, so they can run on several threads,
        // and the result does not depend on how many do.
        let w = self.canvas.w;
        let band_rows = if self.parallel {
            32
        } else {
            self.canvas.h.max(1)
        };
        let tris = &self.tris;
        let band_len = band_rows * w;
        // The canvas without its sentinel pixel.
        let n = w * self.canvas.h;
        let bands = self.depth[..n]
            .chunks_mut(band_len)
            .zip(self.tri[..n].chunks_mut(band_len))
            .map(|(depth, tri)| CanvasBand { depth, tri })
            .enumerate();
        let work = |(b, mut band): (usize, CanvasBand<'_>)| {
            band.depth.fill(0.0);
            band.tri.fill(MISS);
            let y0 = b * band_rows;
            let y1 = y0 + band.depth.len() / w;
            // (Fewer than 2³² triangles: each takes far more than a byte of memory.)
            for (i, t) in tris.iter().enumerate() {
                t.raster(i as u32, w, y0, y1, &mut band);
            }
        };
        if self.parallel {
            bands.par_bridge().for_each(work);
        } else {
            bands.for_each(work);
        }
    }

    fn setup_mesh(&mut self, mesh: &TriMesh, optical_from_object: &Isometry3<f64>, id: u16) {
        self.setup_mesh_scaled(mesh, optical_from_object, 1.0, id);
    }

    /// Transforms a mesh (positions scaled by `scale` after the rigid transform's rotation:
    /// `p ↦ scale · (R p + t)`), clips its triangles at the near plane and sets them up for
    /// rasterisation.
    fn setup_mesh_scaled(
        &mut self,
        mesh: &TriMesh,
        optical_from_object: &Isometry3<f64>,
        scale: f32,
        id: u16,
    ) {
        let m = optical_from_object.to_homogeneous().map(|x| x as f32);
        let xf = |p: &Point3<f64>| -> [f32; 3] {
            let (x, y, z) = (p.x as f32, p.y as f32, p.z as f32);
            [
                scale * (m[(0, 0)] * x + m[(0, 1)] * y + m[(0, 2)] * z + m[(0, 3)]),
                scale * (m[(1, 0)] * x + m[(1, 1)] * y + m[(1, 2)] * z + m[(1, 3)]),
                scale * (m[(2, 0)] * x + m[(2, 1)] * y + m[(2, 2)] * z + m[(2, 3)]),
            ]
        };
        let rot = |n: &Vector3<f64>| -> [f32; 3] {
            let (x, y, z) = (n.x as f32, n.y as f32, n.z as f32);
            [
                m[(0, 0)] * x + m[(0, 1)] * y + m[(0, 2)] * z,
                m[(1, 0)] * x + m[(1, 1)] * y + m[(1, 2)] * z,
                m[(2, 0)] * x + m[(2, 1)] * y + m[(2, 2)] * z,
            ]
        };
        self.pts.clear();
        self.pts.extend(mesh.positions.iter().map(xf));
        self.nrm.clear();
        if let Some(ns) = &mesh.normals {
            self.nrm.extend(ns.iter().map(rot));
        }
        let smooth = mesh.normals.is_some();
        for t in &mesh.triangles {
            let (a, b, c) = (t[0] as usize, t[1] as usize, t[2] as usize);
            let (pa, pb, pc) = (self.pts[a], self.pts[b], self.pts[c]);
            let verts = if smooth {
                [
                    Vert {
                        p: pa,
                        n: self.nrm[a],
                    },
                    Vert {
                        p: pb,
                        n: self.nrm[b],
                    },
                    Vert {
                        p: pc,
                        n: self.nrm[c],
                    },
                ]
            } else {
                // Flat face normal from the transformed vertices (orientation does not matter:
                // shading turns normals towards the camera).
                let e1 = [pb[0] - pa[0], pb[1] - pa[1], pb[2] - pa[2]];
                let e2 = [pc[0] - pa[0], pc[1] - pa[1], pc[2] - pa[2]];
                let n = [
                    e1[1] * e2[2] - e1[2] * e2[1],
                    e1[2] * e2[0] - e1[0] * e2[2],
                    e1[0] * e2[1] - e1[1] * e2[0],
                ];
                [Vert { p: pa, n }, Vert { p: pb, n }, Vert { p: pc, n }]
            };
            self.clip_and_setup(verts, id);
        }
    }

    fn clip_and_setup(&mut self, v: [Vert; 3], id: u16) {
        let inside = v.map(|x| x.p[2] > NEAR_M);
        let count = inside.iter().filter(|&&b| b).count();
        if count == 3 {
            self.setup_triangle(&v, id);
            return;
        }
        if count == 0 {
            return;
        }
        // Sutherland–Hodgman against z = NEAR_M.
        let mut poly: [Vert; 4] = [v[0]; 4];
        let mut n = 0;
        for i in 0..3 {
            let (a, b) = (v[i], v[(i + 1) % 3]);
            let (ia, ib) = (inside[i], inside[(i + 1) % 3]);
            if ia {
                poly[n] = a;
                n += 1;
            }
            if ia != ib {
                let t = (NEAR_M - a.p[2]) / (b.p[2] - a.p[2]);
                let lerp = |x: [f32; 3], y: [f32; 3]| {
                    [
                        x[0] + t * (y[0] - x[0]),
                        x[1] + t * (y[1] - x[1]),
                        x[2] + t * (y[2] - x[2]),
                    ]
                };
                poly[n] = Vert {
                    p: lerp(a.p, b.p),
                    n: lerp(a.n, b.n),
                };
                n += 1;
            }
        }
        for k in 1..n.saturating_sub(1) {
            self.setup_triangle(&[poly[0], poly[k], poly[k + 1]], id);
        }
    }

    fn setup_triangle(&mut self, v: &[Vert; 3], id: u16) {
        let c = self.canvas;
        let s: [[f32; 3]; 3] = v.map(|x| {
            let iz = 1.0 / x.p[2];
            [c.fx * x.p[0] * iz + c.cx, c.fy * x.p[1] * iz + c.cy, iz]
        });
        let area =
            (s[1][0] - s[0][0]) * (s[2][1] - s[0][1]) - (s[1][1] - s[0][1]) * (s[2][0] - s[0][0]);
        if area.is_nan() || area.abs() <= 1e-9 {
            return;
        }
        let minx = s[0][0].min(s[1][0]).min(s[2][0]).ceil().max(0.0);
        let maxx = s[0][0]
            .max(s[1][0])
            .max(s[2][0])
            .floor()
            .min(c.w as f32 - 1.0);
        let miny = s[0][1].min(s[1][1]).min(s[2][1]).ceil().max(0.0);
        let maxy = s[0][1]
            .max(s[1][1])
            .max(s[2][1])
            .floor()
            .min(c.h as f32 - 1.0);
        if minx > maxx || miny > maxy {
            return;
        }
        let inv_area = 1.0 / area;
        // Edge function e_i(p) = A_i x + B_i y + C_i for the edge opposite vertex i, scaled so
        // that e_i is vertex i's barycentric coordinate.
        let edge = |a: usize, b: usize| {
            let ea = s[a][1] - s[b][1];
            let eb = s[b][0] - s[a][0];
            let ec = s[a][0] * s[b][1] - s[a][1] * s[b][0];
            [ea * inv_area, eb * inv_area, ec * inv_area]
        };
        let e = [edge(1, 2), edge(2, 0), edge(0, 1)];
        // Σᵢ wᵢ eᵢ for per-vertex weights w: an affine function's coefficients.
        let plane_of = |w: [f32; 3]| -> [f32; 3] {
            std::array::from_fn(|j| w[0] * e[0][j] + w[1] * e[1][j] + w[2] * e[2][j])
        };
        let iz = [s[0][2], s[1][2], s[2][2]];
        let weighted = |c: usize| plane_of([0, 1, 2].map(|i| iz[i] * v[i].n[c]));
        self.tris.push(ScreenTri {
            e,
            plane: [plane_of(iz), weighted(0), weighted(1), weighted(2)],
            id,
            bounds: [minx, maxx, miny, maxy],
        });
    }
}
