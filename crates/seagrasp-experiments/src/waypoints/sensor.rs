//! A simulated depth sensor: rays from a pinhole grid cast against the scene's true triangle
//! meshes — what the map is built from in the simulator (never the meshes themselves).
//!
//! A simpler alternative to the laser scanner ([`crate::laser`]) behind the same
//! [`ScanSource`](crate::ScanSource) trait. It models what a range sensor sees (first surface
//! along each ray, nothing behind it, nothing beyond its range); it does not model the laser's
//! refraction, noise or sweep timing.

use nalgebra::{Point3, UnitQuaternion, Vector3};
use seagrasp_geometry::{ray_hits_aabb, ray_triangle, Pose};
use seagrasp_sim::TriMesh;

use seagrasp_plan::execute::{Scan, ScanSource};
use seagrasp_plan::robot::PlanningRobot;
use seagrasp_plan::PlanError;

/// A mesh with its bounding box, in the world frame.
#[derive(Debug, Clone)]
struct WorldMesh {
    mesh: TriMesh,
    min: Point3<f64>,
    max: Point3<f64>,
}

/// A depth sensor on the gantry head (fixed to the arm's base frame), optionally panning.
///
/// The optical frame looks along +z with +x to the right of the image and +y down. Rays form a
/// `cols × rows` grid over the field of view; each returns the first mesh hit within
/// `max_range_m`.
#[derive(Debug, Clone)]
pub struct MeshDepthSensor {
    meshes: Vec<WorldMesh>,
    /// Pose of the optical frame at zero pan, in the arm's base frame (DH frame 0).
    pub arm_from_sensor: Pose,
    /// Horizontal and vertical field of view, radians.
    pub fov_rad: (f64, f64),
    /// Rays per image row and column.
    pub grid: (usize, usize),
    /// Largest range, metres.
    pub max_range_m: f64,
    /// Pan sweep amplitude about the optical frame's −y axis (a pan-tilt head's pan), radians;
    /// the pan angle is `amplitude · sin(2π t / period)`.
    pub pan_amplitude_rad: f64,
    /// Period of the pan sweep, seconds.
    pub pan_period_s: f64,
}

impl MeshDepthSensor {
    /// A sensor seeing `meshes` (world frame). Errors: a field of view outside (0, π), fewer than
    /// 2 rays per axis, a non-positive range or pan period.
    pub fn new(
        meshes: Vec<TriMesh>,
        arm_from_sensor: Pose,
        fov_rad: (f64, f64),
        grid: (usize, usize),
        max_range_m: f64,
    ) -> Result<Self, PlanError> {
        for (field, v) in [("fov_rad.0", fov_rad.0), ("fov_rad.1", fov_rad.1)] {
            if !(v > 0.0 && v < std::f64::consts::PI) {
                return Err(PlanError::Param {
                    field: field.into(),
                    value: v,
                    reason: "field of view must be in (0, π) rad",
                });
            }
        }
        if grid.0 < 2 || grid.1 < 2 {
            return Err(PlanError::Param {
                field: "grid".into(),
                value: grid.0.min(grid.1) as f64,
                reason: "need at least 2 rays per axis",
            });
        }
        if !(max_range_m.is_finite() && max_range_m > 0.0) {
            return Err(PlanError::Param {
                field: "max_range_m".into(),
                value: max_range_m,
                reason: "must be positive and finite",
            });
        }
        let meshes = meshes
            .into_iter()
            .map(|mesh| {
                let bb = mesh.aabb();
                WorldMesh {
                    mesh,
                    min: bb.min,
                    max: bb.max,
                }
            })
            .collect();
        Ok(Self {
            meshes,
            arm_from_sensor,
            fov_rad,
            grid,
            max_range_m,
            pan_amplitude_rad: 0.0,
            pan_period_s: 1.0,
        })
    }

    /// Pose of the optical frame in the world for robot state `q` at time `t_s`.
    pub fn world_from_sensor(&self, robot: &PlanningRobot, q: &[f64], t_s: f64) -> Pose {
        let pan = if self.pan_amplitude_rad != 0.0 && self.pan_period_s > 0.0 {
            self.pan_amplitude_rad * (std::f64::consts::TAU * t_s / self.pan_period_s).sin()
        } else {
            0.0
        };
        let pan_rot = Pose::from_parts(
            nalgebra::Translation3::identity(),
            UnitQuaternion::from_axis_angle(&-Vector3::y_axis(), pan),
        );
        robot.world_from_arm(q) * self.arm_from_sensor * pan_rot
    }

    /// Distance along the ray to the first hit within the range, if any.
    pub fn cast(&self, origin: &Point3<f64>, dir: &Vector3<f64>) -> Option<f64> {
        let mut best = self.max_range_m;
        let mut hit = false;
        for m in &self.meshes {
            if !ray_hits_aabb(origin, dir, &m.min, &m.max, best) {
                continue;
            }
            for t in &m.mesh.triangles {
                let [a, b, c] = t.map(|k| m.mesh.positions[k as usize]);
                if let Some(d) = ray_triangle(origin, dir, &a, &b, &c).map(|h| h.t) {
                    if d > 1e-9 && d < best {
                        best = d;
                        hit = true;
                    }
                }
            }
        }
        hit.then_some(best)
    }
}

impl ScanSource for MeshDepthSensor {
    fn scan(&mut self, robot: &PlanningRobot, q: &[f64], t_s: f64) -> Result<Scan, PlanError> {
        seagrasp_plan::check_state("q", q, robot.dof())?;
        let pose = self.world_from_sensor(robot, q, t_s);
        let origin = Point3::from(pose.translation.vector);
        let (nc, nr) = self.grid;
        let (hx, hy) = ((0.5 * self.fov_rad.0).tan(), (0.5 * self.fov_rad.1).tan());
        let mut points = Vec::new();
        for r in 0..nr {
            for c in 0..nc {
                let x = hx * (2.0 * c as f64 / (nc - 1) as f64 - 1.0);
                let y = hy * (2.0 * r as f64 / (nr - 1) as f64 - 1.0);
                let dir = pose.rotation * Vector3::new(x, y, 1.0).normalize();
                if let Some(t) = self.cast(&origin, &dir) {
                    points.push(origin + dir * t);
                }
            }
        }
        Ok(Scan {
            points,
            origin,
            max_range_m: Some(self.max_range_m),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ray_hits_a_box_face_at_the_hand_computed_range() {
        let mut cube = TriMesh::cuboid(Vector3::new(0.2, 2.0, 2.0));
        cube.transform(&Pose::translation(1.0, 0.0, 0.0));
        let s =
            MeshDepthSensor::new(vec![cube], Pose::identity(), (1.0, 1.0), (3, 3), 5.0).unwrap();
        // Along +x from the origin the near face is at x = 0.9.
        let d = s.cast(&Point3::origin(), &Vector3::x()).unwrap();
        assert!((d - 0.9).abs() < 1e-12);
        // At 45° in the xy plane: 0.9 · √2.
        let dir = Vector3::new(1.0, 1.0, 0.0).normalize();
        assert!((s.cast(&Point3::origin(), &dir).unwrap() - 0.9 * 2f64.sqrt()).abs() < 1e-12);
        assert!(s.cast(&Point3::origin(), &-Vector3::x()).is_none());
        assert!(MeshDepthSensor::new(vec![], Pose::identity(), (0.0, 1.0), (3, 3), 5.0).is_err());
    }
}
