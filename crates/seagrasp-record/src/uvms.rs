//! The log of an underwater vehicle–manipulator system (UVMS) run: a free-floating vehicle with an
//! arm and a laser scanner grasping an object on the tank floor (paper 2 §5.3).
//!
//! Frames: `tank` is the world (NED: x north, y east, z down), `vehicle` the body (x forward,
//! y starboard, z down), `vehicle_true` the simulator's true body pose, `arm_base` the arm's base
//! and `arm_0`, `arm_1`, … its DH frames, `scanner` the scanner's optical frame.
//!
//! | topic | schema | what |
//! |---|---|---|
//! | `/tf` | `foxglove.FrameTransforms` | `tank → vehicle` (navigation), `tank → vehicle_true`, `vehicle → arm_base`, `arm_base → arm_k`, `vehicle → scanner` |
//! | `/scan/points` | `foxglove.PointCloud` | each scan's points in `tank`: `x`, `y`, `z` float32, optionally `intensity` float32 |
//! | `/amphora` | `foxglove.SceneUpdate` | entity `estimate` (green mesh) and `truth` (grey, translucent mesh) in `tank`; entity `hull` (cube) in `vehicle` |
//! | `/vehicle/thrusts` | JSON (`seagrasp.Thrusts`) | `t_s`, `thrust_n` per thruster (N), `wrench` `[X, Y, Z, K, M, N]` (N, N·m) |
//! | `/control/tasks` | JSON (`seagrasp.TaskErrors`) | [`TaskErrorsRecord`] |
//! | `/mission/log` | `foxglove.Log` | phase changes and events |

use crate::{nanos, stamp, transform, McapFile, RecordError};
use foxglove::messages::{
    packed_element_field::NumericType, Color, CubePrimitive, FrameTransform, FrameTransforms, Log,
    PackedElementField, Point3, PointCloud, Pose, Quaternion, SceneEntity, SceneEntityDeletion,
    SceneUpdate, SpherePrimitive, Timestamp, TriangleListPrimitive, Vector3,
};
use foxglove::{Channel, Context, RawChannel, Schema};
use nalgebra::Isometry3;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The task errors of the vehicle–arm controller at one tick, as `/control/tasks` carries them
/// (SI units).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TaskErrorsRecord {
    /// Time of the tick, seconds.
    pub t_s: f64,
    /// The mission's phase (e.g. `approach`, `grasp`).
    pub phase: String,
    /// Distance from the claw to its goal, metres.
    pub claw_error_m: f64,
    /// Angle between the claw's orientation and its goal, radians.
    pub claw_error_rad: f64,
    /// Vehicle yaw error, radians.
    pub yaw_error_rad: f64,
    /// Norm of the arm's joint posture error, radians.
    pub posture_error_rad: f64,
    /// Names of the inequality tasks (joint limits, …) active at this tick.
    pub active_limits: Vec<String>,
}

/// Severity of a `/mission/log` line (`foxglove.Log.Level`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum LogLevel {
    /// Details.
    Debug,
    /// Phase changes and normal events.
    Info,
    /// Something unexpected that the mission survives.
    Warning,
    /// A failure.
    Error,
}

impl LogLevel {
    /// The `foxglove.Log.Level` value.
    fn code(self) -> i32 {
        match self {
            LogLevel::Debug => 1,
            LogLevel::Info => 2,
            LogLevel::Warning => 3,
            LogLevel::Error => 4,
        }
    }
}

/// What `/vehicle/thrusts` carries.
#[derive(Serialize)]
struct ThrustsRecord<'a> {
    t_s: f64,
    thrust_n: &'a [f64],
    wrench: &'a [f64; 6],
}

/// JSON Schema of `seagrasp.Thrusts`.
const THRUSTS_SCHEMA: &str = r#"{"type":"object","title":"seagrasp.Thrusts","properties":{
"t_s":{"type":"number"},
"thrust_n":{"type":"array","items":{"type":"number"}},
"wrench":{"type":"array","items":{"type":"number"},"minItems":6,"maxItems":6}}}"#;

/// JSON Schema of [`TaskErrorsRecord`] (`seagrasp.TaskErrors`).
const TASKS_SCHEMA: &str = r#"{"type":"object","title":"seagrasp.TaskErrors","properties":{
"t_s":{"type":"number"},"phase":{"type":"string"},
"claw_error_m":{"type":"number"},"claw_error_rad":{"type":"number"},
"yaw_error_rad":{"type":"number"},"posture_error_rad":{"type":"number"},
"active_limits":{"type":"array","items":{"type":"string"}}}}"#;

/// Colour of the estimated object (green, opaque).
const ESTIMATE_RGBA: [f64; 4] = [0.1, 0.8, 0.2, 1.0];
/// Colour of the true object (grey, translucent).
const TRUTH_RGBA: [f64; 4] = [0.6, 0.6, 0.6, 0.4];
/// Colour of the vehicle's hull (yellow, translucent).
const HULL_RGBA: [f64; 4] = [1.0, 0.8, 0.0, 0.35];
/// Diameter of the sphere drawn for an object pose while no mesh is set, metres.
const NO_MESH_SPHERE_M: f64 = 0.1;

fn rgba(c: [f64; 4]) -> Color {
    Color {
        r: c[0],
        g: c[1],
        b: c[2],
        a: c[3],
    }
}

fn pose(p: &Isometry3<f64>) -> Pose {
    let t = p.translation.vector;
    let q = p.rotation;
    Pose {
        position: Some(Vector3 {
            x: t.x,
            y: t.y,
            z: t.z,
        }),
        orientation: Some(Quaternion {
            x: q.i,
            y: q.j,
            z: q.k,
            w: q.w,
        }),
    }
}

/// Writes one UVMS run's MCAP log (topics in the [module docs](self)). Create it, give it the
/// object's mesh and the hull once, feed it as the run goes, [`finish`](Self::finish) it (or let
/// it drop: the file is finished either way, also while unwinding).
pub struct UvmsRecorder {
    // Declared before the context so that it is closed while the channels are still attached.
    file: McapFile,
    tf: Channel<FrameTransforms>,
    points: Channel<PointCloud>,
    scene: Channel<SceneUpdate>,
    log: Channel<Log>,
    thrusts: Arc<RawChannel>,
    tasks: Arc<RawChannel>,
    mesh_points: Vec<Point3>,
    mesh_indices: Vec<u32>,
    hull: Option<([f64; 3], [f64; 3])>,
    /// The ROS 2 profile's channels (`None`: Foxglove's).
    ros2: Option<crate::ros2::Channels>,
    finished: bool,
    _ctx: Arc<Context>,
}

/// The ROS 2 topics of [`UvmsRecorder`] and their types.
const ROS2_TOPICS: [(&str, &str); 7] = [
    ("/tf", "tf2_msgs/msg/TFMessage"),
    ("/scan/points", "sensor_msgs/msg/PointCloud2"),
    ("/amphora/estimate", "geometry_msgs/msg/PoseStamped"),
    ("/amphora/truth", "geometry_msgs/msg/PoseStamped"),
    ("/vehicle/thrusts", "std_msgs/msg/String"),
    ("/control/tasks", "std_msgs/msg/String"),
    ("/rosout", "rcl_interfaces/msg/Log"),
];

impl std::fmt::Debug for UvmsRecorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("UvmsRecorder")
            .field("path", &self.file.path)
            .field("mesh_vertices", &self.mesh_points.len())
            .field("hull", &self.hull)
            .finish_non_exhaustive()
    }
}

impl UvmsRecorder {
    /// Creates (or truncates) the MCAP file at `path`, Foxglove profile.
    ///
    /// # Errors
    /// [`RecordError::Mcap`] when the file cannot be created.
    pub fn create(path: &Path) -> Result<Self, RecordError> {
        Self::create_with_profile(path, crate::LogProfile::Foxglove)
    }

    /// Creates (or truncates) the MCAP file at `path` with `profile`'s schemas. ROS 2:
    /// `/tf` (`tf2_msgs/TFMessage`), `/scan/points` (`sensor_msgs/PointCloud2`),
    /// `/amphora/estimate` and `/amphora/truth` (`geometry_msgs/PoseStamped`, the mesh and the
    /// hull have no ROS 2 message and are left out), `/vehicle/thrusts` and `/control/tasks`
    /// (`std_msgs/String` with the JSON), `/rosout` (`rcl_interfaces/Log`), and
    /// `metadata.yaml` beside the file.
    ///
    /// # Errors
    /// [`RecordError::Mcap`] when a file cannot be created.
    pub fn create_with_profile(
        path: &Path,
        profile: crate::LogProfile,
    ) -> Result<Self, RecordError> {
        let ctx = Context::new();
        let err = |e: foxglove::FoxgloveError| RecordError::Mcap {
            path: path.to_path_buf(),
            source: Box::new(e),
        };
        let ros2_profile = profile == crate::LogProfile::Ros2;
        let file = if ros2_profile {
            McapFile::create_with_profile(&ctx, path, "ros2")?
        } else {
            McapFile::create(&ctx, path)?
        };
        let ros2 = if ros2_profile {
            Some(crate::ros2::Channels::new(&ctx, path, &ROS2_TOPICS)?)
        } else {
            None
        };
        // With the ROS 2 profile the Foxglove channels live in a context without the file: they
        // never reach it, and no topic has two channels in the file's context.
        let fox = if ros2_profile {
            Context::new()
        } else {
            ctx.clone()
        };
        let json = |topic: &str, name: &str, schema: &str| {
            fox.channel_builder(topic)
                .message_encoding("json")
                .schema(Schema::new(name, "jsonschema", schema.as_bytes().to_vec()))
                .build_raw()
                .map_err(err)
        };
        let thrusts = json("/vehicle/thrusts", "seagrasp.Thrusts", THRUSTS_SCHEMA)?;
        let tasks = json("/control/tasks", "seagrasp.TaskErrors", TASKS_SCHEMA)?;
        Ok(Self {
            file,
            tf: fox.channel_builder("/tf").build(),
            points: fox.channel_builder("/scan/points").build(),
            scene: fox.channel_builder("/amphora").build(),
            log: fox.channel_builder("/mission/log").build(),
            thrusts,
            tasks,
            mesh_points: Vec::new(),
            mesh_indices: Vec::new(),
            hull: None,
            ros2,
            finished: false,
            _ctx: ctx,
        })
        .and_then(|r: Self| {
            r.write_bag_metadata()?;
            Ok(r)
        })
    }

    /// Writes the bag's `metadata.yaml` (ROS 2 profile; nothing otherwise).
    fn write_bag_metadata(&self) -> Result<(), RecordError> {
        match &self.ros2 {
            Some(r) => r.write_metadata(&self.file.path),
            None => Ok(()),
        }
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.file.path
    }

    /// The object's mesh in its own frame: vertex positions (metres) and triangles (indices into
    /// `positions`). Every later [`object`](Self::object) message carries it, so keep it coarse
    /// (a few thousand triangles at most). Until it is set, poses are drawn as 0.1 m spheres.
    ///
    /// # Errors
    /// [`RecordError::BadMesh`] when a triangle names a vertex that is not there.
    pub fn set_object_mesh(
        &mut self,
        positions: &[[f64; 3]],
        triangles: &[[u32; 3]],
    ) -> Result<(), RecordError> {
        if let Some(&index) = triangles
            .iter()
            .flatten()
            .find(|&&i| i as usize >= positions.len())
        {
            return Err(RecordError::BadMesh {
                index,
                vertices: positions.len(),
            });
        }
        self.mesh_points = positions
            .iter()
            .map(|p| Point3 {
                x: p[0],
                y: p[1],
                z: p[2],
            })
            .collect();
        self.mesh_indices = triangles.iter().flatten().copied().collect();
        Ok(())
    }

    /// The vehicle's hull as a box in the `vehicle` frame: full size along x, y, z and its
    /// centre, metres. Drawn (entity `hull`) with every [`object`](Self::object) message.
    pub fn set_hull(&mut self, size_m: [f64; 3], centre_m: [f64; 3]) {
        self.hull = Some((size_m, centre_m));
    }

    /// The frame tree at run time `t_s`: `tank → vehicle` (the navigated pose), `tank →
    /// vehicle_true` (the simulator's truth, when given), `vehicle → arm_base`, `arm_base →
    /// arm_k` with `arm_frames[k]` = `arm_base_from_k` (k = 0, 1, …, the DH frames), and
    /// `vehicle → scanner` (the scanner's optical frame).
    ///
    /// # Errors
    /// [`RecordError::BadTime`].
    pub fn vehicle(
        &self,
        t_s: f64,
        tank_from_vehicle_nav: &Isometry3<f64>,
        tank_from_vehicle_true: Option<&Isometry3<f64>>,
        vehicle_from_arm_base: &Isometry3<f64>,
        arm_frames: &[Isometry3<f64>],
        vehicle_from_scanner: &Isometry3<f64>,
    ) -> Result<(), RecordError> {
        let ts = stamp(t_s)?;
        if let Some(r) = &self.ros2 {
            let ns = nanos(t_s);
            let names: Vec<String> = (0..arm_frames.len()).map(|k| format!("arm_{k}")).collect();
            let mut tfs = vec![crate::ros2::Tf {
                parent: "tank",
                child: "vehicle",
                pose: tank_from_vehicle_nav,
            }];
            if let Some(p) = tank_from_vehicle_true {
                tfs.push(crate::ros2::Tf {
                    parent: "tank",
                    child: "vehicle_true",
                    pose: p,
                });
            }
            tfs.push(crate::ros2::Tf {
                parent: "vehicle",
                child: "arm_base",
                pose: vehicle_from_arm_base,
            });
            tfs.extend(arm_frames.iter().zip(&names).map(|(p, n)| crate::ros2::Tf {
                parent: "arm_base",
                child: n,
                pose: p,
            }));
            tfs.push(crate::ros2::Tf {
                parent: "vehicle",
                child: "scanner",
                pose: vehicle_from_scanner,
            });
            r.log("/tf", ns, &crate::ros2::tf_message(ns, &tfs));
            return Ok(());
        }
        let mut transforms: Vec<FrameTransform> = Vec::with_capacity(arm_frames.len() + 4);
        transforms.push(transform(ts, "tank", "vehicle", tank_from_vehicle_nav));
        if let Some(p) = tank_from_vehicle_true {
            transforms.push(transform(ts, "tank", "vehicle_true", p));
        }
        transforms.push(transform(ts, "vehicle", "arm_base", vehicle_from_arm_base));
        transforms.extend(
            arm_frames
                .iter()
                .enumerate()
                .map(|(k, p)| transform(ts, "arm_base", &format!("arm_{k}"), p)),
        );
        transforms.push(transform(ts, "vehicle", "scanner", vehicle_from_scanner));
        self.tf
            .log_with_time(&FrameTransforms { transforms }, nanos(t_s));
        Ok(())
    }

    /// One scan's points in the `tank` frame, metres (stored as float32), with an optional
    /// intensity per point.
    ///
    /// # Errors
    /// [`RecordError::BadTime`]; [`RecordError::Length`] when `intensity` is not one per point.
    pub fn points(
        &self,
        t_s: f64,
        points: &[[f64; 3]],
        intensity: Option<&[f64]>,
    ) -> Result<(), RecordError> {
        let ts = stamp(t_s)?;
        if let Some(i) = intensity {
            if i.len() != points.len() {
                return Err(RecordError::Length {
                    what: "scan intensities",
                    expected: points.len(),
                    got: i.len(),
                });
            }
        }
        if let Some(r) = &self.ros2 {
            let ns = nanos(t_s);
            r.log(
                "/scan/points",
                ns,
                &crate::ros2::point_cloud(ns, "tank", points, intensity),
            );
            return Ok(());
        }
        let field = |name: &str, offset: u32| PackedElementField {
            name: name.into(),
            offset,
            r#type: NumericType::Float32 as i32,
        };
        let mut fields = vec![field("x", 0), field("y", 4), field("z", 8)];
        if intensity.is_some() {
            fields.push(field("intensity", 12));
        }
        let stride = 4 * fields.len();
        let mut data = Vec::with_capacity(stride * points.len());
        for (k, p) in points.iter().enumerate() {
            for v in p {
                data.extend_from_slice(&(*v as f32).to_le_bytes());
            }
            if let Some(i) = intensity.and_then(|i| i.get(k)) {
                data.extend_from_slice(&(*i as f32).to_le_bytes());
            }
        }
        self.points.log_with_time(
            &PointCloud {
                timestamp: Some(ts),
                frame_id: "tank".into(),
                pose: Some(pose(&Isometry3::identity())),
                point_stride: stride as u32,
                fields,
                data: data.into(),
            },
            nanos(t_s),
        );
        Ok(())
    }

    /// A scene entity drawing the object at `tank_from_object`.
    fn object_entity(
        &self,
        ts: Timestamp,
        id: &str,
        tank_from_object: &Isometry3<f64>,
        colour: [f64; 4],
    ) -> SceneEntity {
        let mut entity = SceneEntity {
            timestamp: Some(ts),
            frame_id: "tank".into(),
            id: id.into(),
            ..Default::default()
        };
        if self.mesh_indices.is_empty() {
            entity.spheres.push(SpherePrimitive {
                pose: Some(pose(tank_from_object)),
                size: Some(Vector3 {
                    x: NO_MESH_SPHERE_M,
                    y: NO_MESH_SPHERE_M,
                    z: NO_MESH_SPHERE_M,
                }),
                color: Some(rgba(colour)),
            });
        } else {
            entity.triangles.push(TriangleListPrimitive {
                pose: Some(pose(tank_from_object)),
                points: self.mesh_points.clone(),
                color: Some(rgba(colour)),
                colors: vec![],
                indices: self.mesh_indices.clone(),
            });
        }
        entity
    }

    /// The object's estimated pose (entity `estimate`, green) and true pose (entity `truth`,
    /// grey, translucent), both `tank_from_object`, plus the hull (entity `hull`, frame
    /// `vehicle`) if set. A pose that is `None` deletes its entity (no stale estimate stays on
    /// screen).
    ///
    /// # Errors
    /// [`RecordError::BadTime`].
    pub fn object(
        &self,
        t_s: f64,
        estimate: Option<&Isometry3<f64>>,
        truth: Option<&Isometry3<f64>>,
    ) -> Result<(), RecordError> {
        let ts = stamp(t_s)?;
        if let Some(r) = &self.ros2 {
            let ns = nanos(t_s);
            for (topic, p) in [("/amphora/estimate", estimate), ("/amphora/truth", truth)] {
                if let Some(p) = p {
                    r.log(topic, ns, &crate::ros2::pose_stamped(ns, "tank", p));
                }
            }
            return Ok(());
        }
        let mut update = SceneUpdate::default();
        for (id, p, colour) in [
            ("estimate", estimate, ESTIMATE_RGBA),
            ("truth", truth, TRUTH_RGBA),
        ] {
            match p {
                Some(p) => update.entities.push(self.object_entity(ts, id, p, colour)),
                None => update.deletions.push(SceneEntityDeletion {
                    timestamp: Some(ts),
                    // MATCHING_ID.
                    r#type: 0,
                    id: id.into(),
                }),
            }
        }
        if let Some((size, centre)) = self.hull {
            update.entities.push(SceneEntity {
                timestamp: Some(ts),
                frame_id: "vehicle".into(),
                id: "hull".into(),
                frame_locked: true,
                cubes: vec![CubePrimitive {
                    pose: Some(pose(&Isometry3::translation(
                        centre[0], centre[1], centre[2],
                    ))),
                    size: Some(Vector3 {
                        x: size[0],
                        y: size[1],
                        z: size[2],
                    }),
                    color: Some(rgba(HULL_RGBA)),
                }],
                ..Default::default()
            });
        }
        self.scene.log_with_time(&update, nanos(t_s));
        Ok(())
    }

    /// Logs `value` as JSON on a raw channel at run time `t_s`.
    fn json<T: Serialize>(
        &self,
        channel: &RawChannel,
        t_s: f64,
        value: &T,
    ) -> Result<(), RecordError> {
        stamp(t_s)?;
        let json = serde_json::to_string(value).map_err(|e| self.file.error(e))?;
        match &self.ros2 {
            Some(r) => r.log(
                channel.topic(),
                nanos(t_s),
                &crate::ros2::string_message(&json),
            ),
            None => channel.log_with_meta(
                json.as_bytes(),
                foxglove::PartialMetadata::with_log_time(nanos(t_s)),
            ),
        }
        Ok(())
    }

    /// Each thruster's force (N) and the body wrench `[X, Y, Z, K, M, N]` (N, N·m) they make.
    ///
    /// # Errors
    /// [`RecordError::BadTime`], [`RecordError::Mcap`] if it cannot be serialised.
    pub fn thrusts(
        &self,
        t_s: f64,
        thrust_n: &[f64],
        wrench: &[f64; 6],
    ) -> Result<(), RecordError> {
        self.json(
            &self.thrusts,
            t_s,
            &ThrustsRecord {
                t_s,
                thrust_n,
                wrench,
            },
        )
    }

    /// The controller's task errors at `record.t_s`.
    ///
    /// # Errors
    /// [`RecordError::BadTime`], [`RecordError::Mcap`] if it cannot be serialised.
    pub fn tasks(&self, record: &TaskErrorsRecord) -> Result<(), RecordError> {
        self.json(&self.tasks, record.t_s, record)
    }

    /// A line on `/mission/log` (name `mission`): a phase change or an event.
    ///
    /// # Errors
    /// [`RecordError::BadTime`].
    pub fn log(&self, t_s: f64, level: LogLevel, text: &str) -> Result<(), RecordError> {
        let ts = stamp(t_s)?;
        if let Some(r) = &self.ros2 {
            let ns = nanos(t_s);
            // foxglove.Log levels 1–5 (DEBUG … FATAL) are rcl_interfaces/Log's 10–50.
            let code = u8::try_from(level.code().clamp(1, 5) * 10).unwrap_or(20);
            r.log(
                "/rosout",
                ns,
                &crate::ros2::log_message(ns, code, "mission", text),
            );
            return Ok(());
        }
        self.log.log_with_time(
            &Log {
                timestamp: Some(ts),
                level: level.code(),
                message: text.into(),
                name: "mission".into(),
                file: String::new(),
                line: 0,
            },
            nanos(t_s),
        );
        Ok(())
    }

    /// Key–value metadata of the whole run (scene, seed, versions…), as an MCAP metadata record.
    ///
    /// # Errors
    /// [`RecordError::Mcap`].
    pub fn metadata(&self, name: &str, pairs: &[(&str, String)]) -> Result<(), RecordError> {
        self.file.metadata(name, pairs)
    }

    /// Pushes what is buffered to the file.
    ///
    /// # Errors
    /// [`RecordError::Mcap`].
    pub fn flush(&self) -> Result<(), RecordError> {
        self.file.flush()?;
        self.write_bag_metadata()
    }

    /// Finishes the file (summary, index, footer; and the bag's `metadata.yaml`) and returns
    /// its path.
    ///
    /// # Errors
    /// [`RecordError::Mcap`].
    pub fn finish(mut self) -> Result<PathBuf, RecordError> {
        self.finished = true;
        self.file.close()?;
        self.write_bag_metadata()?;
        Ok(self.file.path.clone())
    }
}

impl Drop for UvmsRecorder {
    fn drop(&mut self) {
        if !self.finished {
            // A run that failed: finish what can be finished; nobody to tell if it fails.
            let _ = self.file.close();
            let _ = self.write_bag_metadata();
        }
    }
}
