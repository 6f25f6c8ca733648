//! # seagrasp-record
//!
//! Every run's log as an [MCAP](https://mcap.dev) file with
//! [Foxglove schemas](https://docs.foxglove.dev/docs/visualization/message-schemas), written
//! with the `foxglove` SDK (default features off: no WebSocket server), so Foxglove, `mcap`
//! CLI tools and the ROS 2 ecosystem read it directly:
//!
//! | topic | schema | what |
//! |---|---|---|
//! | `/camera/image` | `foxglove.CompressedImage` (JPEG) | the camera frames, frame `camera_optical` |
//! | `/camera/annotations` | `foxglove.ImageAnnotations` | detection boxes with track id, class and confidence |
//! | `/arm/joint_states` | `foxglove.JointStates` | measured joints and the gripper opening |
//! | `/tf` | `foxglove.FrameTransforms` | every DH frame in the base frame, plus the optical frame |
//! | `/estimate` | JSON (`seagrasp.Estimate`) | the size/distance estimate after each sample |
//! | `/mission/log` | `foxglove.Log` | mode changes and events |
//!
//! [`UvmsRecorder`] writes the log of a vehicle–manipulator run (paper 2 §5.3: a free-floating
//! vehicle with an arm and a laser scanner grasping an amphora), world frame `tank` (NED):
//!
//! | topic | schema | what |
//! |---|---|---|
//! | `/tf` | `foxglove.FrameTransforms` | `tank → vehicle` (navigation), `tank → vehicle_true` (truth), `vehicle → arm_base`, `arm_base → arm_k`, `vehicle → scanner` |
//! | `/scan/points` | `foxglove.PointCloud` | the scanner's points of each frame in `tank` (`x`, `y`, `z`, optionally `intensity`, float32) |
//! | `/amphora` | `foxglove.SceneUpdate` | the object's mesh at the estimate (`estimate`, green) and the truth (`truth`, grey), the hull (`hull`, a cube in `vehicle`) |
//! | `/vehicle/thrusts` | JSON (`seagrasp.Thrusts`) | `t_s`, `thrust_n` per thruster, body `wrench` `[X, Y, Z, K, M, N]` |
//! | `/control/tasks` | JSON (`seagrasp.TaskErrors`) | the controller's task errors ([`TaskErrorsRecord`]) |
//! | `/mission/log` | `foxglove.Log` | phase changes and events |
//!
//! With [`LogProfile::Ros2`] both recorders write ROS 2 messages in CDR instead, and the bag's
//! `metadata.yaml` beside the file ([`ros2`]; topics in [`McapRecorder`] and
//! [`UvmsRecorder::create_with_profile`]).
//!
//! Times are the run's clock (simulated or hardware seconds since start) as nanoseconds since
//! the Unix epoch, both as each message's `timestamp` and as its MCAP log time.
//!
//! A run that fails halfway still leaves a readable file: [`McapRecorder`] finishes the file
//! (summary and index included) when it is dropped, also during unwinding, and
//! [`McapRecorder::flush`] pushes the buffered chunk to disk so a killed process loses at most
//! the last chunk. [`UvmsRecorder`] does the same.

mod live;
pub mod ros2;
mod uvms;

pub use live::LiveFeed;

/// The live-only topic carrying the wall clock (JSON `{"t_s", "wall_unix_ns"}`).
pub const LIVE_CLOCK_TOPIC: &str = "/live/wall_clock";

/// The live view's server (feature `live`), held by a recorder while it serves.
#[cfg(feature = "live")]
pub(crate) struct Live {
    handle: foxglove::WebSocketServerHandle,
    clock: Arc<RawChannel>,
    subscriptions: Arc<Subscriptions>,
}

/// Counts the channels live clients have subscribed to (the server's listener).
#[cfg(feature = "live")]
#[derive(Default)]
pub(crate) struct Subscriptions(std::sync::atomic::AtomicUsize);

#[cfg(feature = "live")]
impl Subscriptions {
    pub(crate) fn count(&self) -> usize {
        self.0.load(std::sync::atomic::Ordering::SeqCst)
    }
}

#[cfg(feature = "live")]
impl foxglove::websocket::ServerListener for Subscriptions {
    fn on_subscribe(
        &self,
        _client: foxglove::websocket::Client,
        _channel: foxglove::websocket::ChannelView,
    ) {
        self.0.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
    }
    fn on_unsubscribe(
        &self,
        _client: foxglove::websocket::Client,
        _channel: foxglove::websocket::ChannelView,
    ) {
        // Saturating: an unsubscribe never takes the count below zero.
        let _ = self.0.fetch_update(
            std::sync::atomic::Ordering::SeqCst,
            std::sync::atomic::Ordering::SeqCst,
            |n| n.checked_sub(1),
        );
    }
}

/// Without the `live` feature no recorder serves (the type has no values).
#[cfg(not(feature = "live"))]
pub(crate) enum Live {}

/// Before a live server stops: half a second for connected clients to receive what is queued
/// for them (the server has no flush; its sender tasks drain the queues meanwhile).
#[cfg(feature = "live")]
pub(crate) fn linger(handle: &foxglove::WebSocketServerHandle) {
    if handle.client_count() > 0 {
        std::thread::sleep(std::time::Duration::from_millis(500));
    }
}

/// Topics under this prefix go to live clients only, never into the file.
pub const LIVE_ONLY_PREFIX: &str = "/live/";

/// Whether this build can serve a live view ([`McapRecorder::serve_live`]: the `live` feature).
pub fn live_supported() -> bool {
    cfg!(feature = "live")
}

pub use uvms::{LogLevel, TaskErrorsRecord, UvmsRecorder};

/// Which message schemas a run's MCAP is written with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LogProfile {
    /// Foxglove's protobuf schemas (the default): what Foxglove shows best.
    #[default]
    Foxglove,
    /// ROS 2 message definitions and CDR, with the bag's `metadata.yaml` beside the file: what
    /// `ros2 bag play` replays ([`ros2`]).
    Ros2,
}

impl std::str::FromStr for LogProfile {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "foxglove" => Ok(Self::Foxglove),
            "ros2" => Ok(Self::Ros2),
            other => Err(format!("unknown log profile '{other}': foxglove or ros2")),
        }
    }
}

use foxglove::messages::{
    Color, CompressedImage, FrameTransform, FrameTransforms, ImageAnnotations, JointState,
    JointStates, Log, Point2, PointsAnnotation, Quaternion, TextAnnotation, Timestamp, Vector3,
};
use foxglove::{Channel, Context, McapWriterHandle, RawChannel, Schema};
use nalgebra::Isometry3;
use serde::Serialize;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Everything that can go wrong while recording.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RecordError {
    /// The MCAP file could not be created, written or finished.
    #[error("MCAP log {path}: {source}")]
    Mcap {
        /// The file.
        path: PathBuf,
        /// The writer's (or the JSON serialiser's) error.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// An image could not be encoded.
    #[error("encoding the camera image at t = {t_s} s: {source}")]
    Image {
        /// Time of the frame, seconds.
        t_s: f64,
        /// The encoder's error.
        #[source]
        source: image::ImageError,
    },
    /// The live view's server could not start or publish.
    #[error("live view {addr}: {source}")]
    Live {
        /// The address (or the topic) concerned.
        addr: String,
        /// The server's error.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// A time that is negative, not finite or beyond 2106 (MCAP's u32 seconds).
    #[error("time {t_s} s cannot be a log timestamp")]
    BadTime {
        /// The time, seconds.
        t_s: f64,
    },
    /// A mesh triangle names a vertex that is not there.
    #[error("mesh triangle index {index} is out of range for {vertices} vertices")]
    BadMesh {
        /// The offending index.
        index: u32,
        /// Number of vertices given.
        vertices: usize,
    },
    /// Two inputs that go together have different lengths.
    #[error("{what}: {got} values for {expected}")]
    Length {
        /// What was given.
        what: &'static str,
        /// How many were expected.
        expected: usize,
        /// How many were given.
        got: usize,
    },
}

/// One detection box drawn on the image, in image pixels (distorted, as captured).
#[derive(Debug, Clone, PartialEq)]
pub struct BoxAnnotation {
    /// Left, top, right, bottom, pixels.
    pub corners_px: [f64; 4],
    /// Text shown at the box (class, track id, confidence).
    pub label: String,
    /// Outline colour, RGB in [0, 1].
    pub rgb: [f64; 3],
    /// Class name (ROS 2 profile: the hypothesis' `class_id`).
    pub class_id: String,
    /// Detection confidence in [0, 1].
    pub score: f64,
    /// Track id, if tracked (ROS 2 profile: the detection's `id`).
    pub track_id: Option<u64>,
}

/// The estimate after one sample, as `/estimate` carries it (SI units).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EstimateRecord {
    /// Time of the sample, seconds.
    pub t_s: f64,
    /// Samples so far.
    pub samples: usize,
    /// The camera's position in the base frame at the sample, metres.
    pub camera_position_m: [f64; 3],
    /// The box (undistorted image): centre u, v and size w, h, pixels.
    pub box_px: [f64; 4],
    /// Estimated object width and height, metres (`None` while too few samples).
    pub width_m: Option<f64>,
    /// Estimated object height, metres.
    pub height_m: Option<f64>,
    /// Estimated distance along the optical axis, metres.
    pub distance_m: Option<f64>,
    /// Estimated object centre in the base frame, metres.
    pub position_base_m: Option<[f64; 3]>,
}

/// JSON Schema of [`EstimateRecord`] (what Foxglove shows as the message's fields).
const ESTIMATE_SCHEMA: &str = r#"{"type":"object","title":"seagrasp.Estimate","properties":{
"t_s":{"type":"number"},"samples":{"type":"integer"},
"camera_position_m":{"type":"array","items":{"type":"number"}},
"box_px":{"type":"array","items":{"type":"number"}},
"width_m":{"type":["number","null"]},"height_m":{"type":["number","null"]},
"distance_m":{"type":["number","null"]},
"position_base_m":{"type":["array","null"],"items":{"type":"number"}}}}"#;

/// One MCAP file being written: its path and the SDK's writer, finished exactly once (by
/// [`McapFile::close`] or, for a run that failed, on drop). Both recorders write through it.
pub(crate) struct McapFile {
    pub(crate) path: PathBuf,
    handle: Option<McapWriterHandle<BufWriter<File>>>,
}

impl McapFile {
    /// Creates (or truncates) `path` as `ctx`'s MCAP sink.
    pub(crate) fn create(ctx: &Arc<Context>, path: &Path) -> Result<Self, RecordError> {
        Self::create_with_profile(ctx, path, "")
    }

    /// [`McapFile::create`] with the MCAP header's `profile` (`"ros2"` for a ROS 2 bag).
    pub(crate) fn create_with_profile(
        ctx: &Arc<Context>,
        path: &Path,
        profile: &str,
    ) -> Result<Self, RecordError> {
        let handle = ctx
            .mcap_writer_with_options(foxglove::McapWriteOptions::new().profile(profile))
            .channel_filter_fn(|c| !c.topic().starts_with(LIVE_ONLY_PREFIX))
            .create_new_buffered_file(path)
            .map_err(|e| RecordError::Mcap {
                path: path.to_path_buf(),
                source: Box::new(e),
            })?;
        Ok(Self {
            path: path.to_path_buf(),
            handle: Some(handle),
        })
    }

    /// A writer's (or serialiser's) error on this file.
    pub(crate) fn error(&self, e: impl std::error::Error + Send + Sync + 'static) -> RecordError {
        RecordError::Mcap {
            path: self.path.clone(),
            source: Box::new(e),
        }
    }

    pub(crate) fn metadata(&self, name: &str, pairs: &[(&str, String)]) -> Result<(), RecordError> {
        let Some(h) = &self.handle else {
            return Ok(());
        };
        let map = pairs
            .iter()
            .map(|(k, v)| ((*k).to_string(), v.clone()))
            .collect();
        h.write_metadata(name, map).map_err(|e| self.error(e))
    }

    pub(crate) fn flush(&self) -> Result<(), RecordError> {
        match &self.handle {
            Some(h) => h.flush().map_err(|e| self.error(e)),
            None => Ok(()),
        }
    }

    pub(crate) fn close(&mut self) -> Result<(), RecordError> {
        match self.handle.take() {
            Some(h) => h.close().map(|_| ()).map_err(|e| self.error(e)),
            None => Ok(()),
        }
    }
}

impl Drop for McapFile {
    fn drop(&mut self) {
        // Nobody to tell: finishing on drop is the best effort for a run that failed.
        let _ = self.close();
    }
}

/// Writes one run's MCAP log. Create it, feed it as the run goes, [`finish`](Self::finish) it
/// (or let it drop: the file is finished either way).
///
/// With [`LogProfile::Ros2`] the topics are ROS 2's: `/camera/image/compressed`
/// (`sensor_msgs/CompressedImage`), `/camera/detections` (`vision_msgs/Detection2DArray`),
/// `/joint_states` (`sensor_msgs/JointState`), `/tf` (`tf2_msgs/TFMessage`), `/estimate`
/// (`std_msgs/String`, the JSON of [`EstimateRecord`]) and `/rosout` (`rcl_interfaces/Log`);
/// `metadata.yaml` beside the file makes its folder a rosbag2 bag (rewritten at every
/// [`flush`](Self::flush) and at the end).
pub struct McapRecorder {
    // Declared before the context so that it is closed while the channels are still attached.
    file: McapFile,
    channels: Channels,
    jpeg_quality: u8,
    finished: bool,
    live: Option<Live>,
    _ctx: Arc<Context>,
}

enum Channels {
    Foxglove {
        image: Channel<CompressedImage>,
        annotations: Channel<ImageAnnotations>,
        joints: Channel<JointStates>,
        tf: Channel<FrameTransforms>,
        log: Channel<Log>,
        estimate: Arc<RawChannel>,
    },
    Ros2(ros2::Channels),
}

/// The number of [`McapRecorder`]'s Foxglove-profile topics (the fields of
/// `Channels::Foxglove`).
#[cfg(feature = "live")]
const FOXGLOVE_TOPICS: usize = 6;

/// The ROS 2 topics of [`McapRecorder`] and their types.
const ROS2_TOPICS: [(&str, &str); 6] = [
    (
        "/camera/image/compressed",
        "sensor_msgs/msg/CompressedImage",
    ),
    ("/camera/detections", "vision_msgs/msg/Detection2DArray"),
    ("/joint_states", "sensor_msgs/msg/JointState"),
    ("/tf", "tf2_msgs/msg/TFMessage"),
    ("/estimate", "std_msgs/msg/String"),
    ("/rosout", "rcl_interfaces/msg/Log"),
];

impl std::fmt::Debug for McapRecorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("McapRecorder")
            .field("path", &self.file.path)
            .finish_non_exhaustive()
    }
}

/// A run time as a Foxglove timestamp.
fn stamp(t_s: f64) -> Result<Timestamp, RecordError> {
    if !(t_s.is_finite() && (0.0..4.0e9).contains(&t_s)) {
        return Err(RecordError::BadTime { t_s });
    }
    let sec = t_s.floor();
    let nsec = ((t_s - sec) * 1e9).round().min(999_999_999.0);
    Ok(Timestamp::new(sec as u32, nsec as u32))
}

/// Nanoseconds of a run time (already checked by [`stamp`]).
fn nanos(t_s: f64) -> u64 {
    (t_s * 1e9).round() as u64
}

/// A Foxglove transform from a pose.
fn transform(ts: Timestamp, parent: &str, child: &str, pose: &Isometry3<f64>) -> FrameTransform {
    let t = pose.translation.vector;
    let q = pose.rotation;
    FrameTransform {
        timestamp: Some(ts),
        parent_frame_id: parent.into(),
        child_frame_id: child.into(),
        translation: Some(Vector3 {
            x: t.x,
            y: t.y,
            z: t.z,
        }),
        rotation: Some(Quaternion {
            x: q.i,
            y: q.j,
            z: q.k,
            w: q.w,
        }),
    }
}

impl McapRecorder {
    /// Creates (or truncates) the MCAP file at `path`, Foxglove profile.
    ///
    /// # Errors
    /// [`RecordError::Mcap`] when the file cannot be created.
    pub fn create(path: &Path) -> Result<Self, RecordError> {
        Self::create_with_profile(path, LogProfile::Foxglove)
    }

    /// Creates (or truncates) the MCAP file at `path` with `profile`'s schemas (for
    /// [`LogProfile::Ros2`], also `metadata.yaml` beside it).
    ///
    /// # Errors
    /// [`RecordError::Mcap`] when a file cannot be created.
    pub fn create_with_profile(path: &Path, profile: LogProfile) -> Result<Self, RecordError> {
        let ctx = Context::new();
        if profile == LogProfile::Ros2 {
            let file = McapFile::create_with_profile(&ctx, path, "ros2")?;
            let channels = Channels::Ros2(ros2::Channels::new(&ctx, path, &ROS2_TOPICS)?);
            let rec = Self {
                file,
                channels,
                jpeg_quality: 85,
                finished: false,
                live: None,
                _ctx: ctx,
            };
            rec.write_bag_metadata()?;
            return Ok(rec);
        }
        let err = |e: foxglove::FoxgloveError| RecordError::Mcap {
            path: path.to_path_buf(),
            source: Box::new(e),
        };
        let file = McapFile::create(&ctx, path)?;
        let estimate = ctx
            .channel_builder("/estimate")
            .message_encoding("json")
            .schema(Schema::new(
                "seagrasp.Estimate",
                "jsonschema",
                ESTIMATE_SCHEMA.as_bytes().to_vec(),
            ))
            .build_raw()
            .map_err(err)?;
        Ok(Self {
            file,
            channels: Channels::Foxglove {
                image: ctx.channel_builder("/camera/image").build(),
                annotations: ctx.channel_builder("/camera/annotations").build(),
                joints: ctx.channel_builder("/arm/joint_states").build(),
                tf: ctx.channel_builder("/tf").build(),
                log: ctx.channel_builder("/mission/log").build(),
                estimate,
            },
            jpeg_quality: 85,
            finished: false,
            live: None,
            _ctx: ctx,
        })
    }

    /// Serves every topic live, as it is logged, on a Foxglove WebSocket server (the
    /// `foxglove` crate's, protocol `foxglove.sdk.v1`) at `host:port` (port 0: any free one),
    /// and adds `/live/wall_clock` (JSON `{"t_s", "wall_unix_ns"}` at every camera frame,
    /// live clients only: a client measures its latency from it). Returns the bound port. The
    /// server stops when the recorder finishes.
    ///
    /// # Errors
    /// [`RecordError::Mcap`] (naming the log file) when the server cannot bind.
    #[cfg(feature = "live")]
    pub fn serve_live(&mut self, host: &str, port: u16) -> Result<u16, RecordError> {
        let err = |e: foxglove::FoxgloveError| RecordError::Mcap {
            path: self.file.path.clone(),
            source: Box::new(e),
        };
        let clock = self
            ._ctx
            .channel_builder(LIVE_CLOCK_TOPIC)
            .message_encoding("json")
            .schema(Schema::new(
                "seagrasp.WallClock",
                "jsonschema",
                br#"{"type":"object","properties":{"t_s":{"type":"number"},"wall_unix_ns":{"type":"integer"}}}"#.to_vec(),
            ))
            .build_raw()
            .map_err(err)?;
        let subscriptions = Arc::new(Subscriptions::default());
        let handle = foxglove::WebSocketServer::new()
            .name("seagrasp")
            .bind(host, port)
            .listener(subscriptions.clone())
            .context(&self._ctx)
            .start_blocking()
            .map_err(err)?;
        let port = handle.port();
        self.live = Some(Live {
            handle,
            clock,
            subscriptions,
        });
        Ok(port)
    }

    /// Whether a live client has subscribed to every channel (the recorder's topics and the
    /// wall clock); `false` when not serving.
    pub fn live_ready(&self) -> bool {
        match &self.live {
            #[cfg(feature = "live")]
            Some(l) => {
                let channels = match &self.channels {
                    Channels::Foxglove { .. } => FOXGLOVE_TOPICS,
                    Channels::Ros2(_) => ROS2_TOPICS.len(),
                };
                l.subscriptions.count() > channels
            }
            _ => false,
        }
    }

    /// The wall clock on `/live/wall_clock` at run time `t_s` (when serving).
    fn live_clock(&self, t_s: f64) {
        #[cfg(feature = "live")]
        if let Some(l) = &self.live {
            let wall = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_nanos() as u64);
            let json = format!(r#"{{"t_s":{t_s},"wall_unix_ns":{wall}}}"#);
            l.clock.log_with_meta(
                json.as_bytes(),
                foxglove::PartialMetadata::with_log_time(nanos(t_s)),
            );
        }
        #[cfg(not(feature = "live"))]
        let _ = t_s;
    }

    /// Stops the live server, if any.
    fn stop_live(&mut self) {
        #[cfg(feature = "live")]
        if let Some(l) = self.live.take() {
            linger(&l.handle);
            l.handle.stop().wait_blocking();
        }
    }

    /// Writes the bag's `metadata.yaml` (ROS 2 profile; nothing otherwise).
    fn write_bag_metadata(&self) -> Result<(), RecordError> {
        match &self.channels {
            Channels::Ros2(r) => r.write_metadata(&self.file.path),
            Channels::Foxglove { .. } => Ok(()),
        }
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.file.path
    }

    /// JPEG quality of the camera images, 1–100 (default 85).
    pub fn set_jpeg_quality(&mut self, quality: u8) {
        self.jpeg_quality = quality.clamp(1, 100);
    }

    /// A camera frame (8-bit sRGB) and its detection boxes, at run time `t_s`.
    ///
    /// # Errors
    /// [`RecordError::BadTime`], [`RecordError::Image`].
    pub fn camera_frame(
        &self,
        t_s: f64,
        image: &image::RgbImage,
        boxes: &[BoxAnnotation],
    ) -> Result<(), RecordError> {
        let ts = stamp(t_s)?;
        self.live_clock(t_s);
        let mut jpeg = Vec::new();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, self.jpeg_quality)
            .encode_image(image)
            .map_err(|source| RecordError::Image { t_s, source })?;
        let (image_ch, annotations) = match &self.channels {
            Channels::Foxglove {
                image, annotations, ..
            } => (image, annotations),
            Channels::Ros2(r) => {
                let ns = nanos(t_s);
                let mut c = ros2::Cdr::new();
                c.header(ns, "camera_optical");
                c.string("jpeg");
                c.bytes(&jpeg);
                r.log("/camera/image/compressed", ns, &c.finish());
                let mut c = ros2::Cdr::new();
                c.header(ns, "camera_optical");
                c.len(boxes.len());
                for b in boxes {
                    let [l, t, r, btm] = b.corners_px;
                    c.header(ns, "camera_optical");
                    c.len(1);
                    c.string(&b.class_id);
                    c.f64(b.score);
                    // pose (unknown: identity) and covariance (zeros)
                    c.pose(&Isometry3::identity());
                    for _ in 0..36 {
                        c.f64(0.0);
                    }
                    // bbox: centre (x, y), theta, size
                    c.f64(0.5 * (l + r));
                    c.f64(0.5 * (t + btm));
                    c.f64(0.0);
                    c.f64(r - l);
                    c.f64(btm - t);
                    c.string(&b.track_id.map(|i| i.to_string()).unwrap_or_default());
                }
                r.log("/camera/detections", ns, &c.finish());
                return Ok(());
            }
        };
        image_ch.log_with_time(
            &CompressedImage {
                timestamp: Some(ts),
                frame_id: "camera_optical".into(),
                data: jpeg.into(),
                format: "jpeg".into(),
            },
            nanos(t_s),
        );
        let color = |c: [f64; 3]| Color {
            r: c[0],
            g: c[1],
            b: c[2],
            a: 1.0,
        };
        let mut ann = ImageAnnotations {
            timestamp: Some(ts),
            ..Default::default()
        };
        for b in boxes {
            let [l, t, r, btm] = b.corners_px;
            ann.points.push(PointsAnnotation {
                timestamp: Some(ts),
                // LINE_LOOP.
                r#type: 2,
                points: [(l, t), (r, t), (r, btm), (l, btm)]
                    .iter()
                    .map(|&(x, y)| Point2 { x, y })
                    .collect(),
                outline_color: Some(color(b.rgb)),
                outline_colors: vec![],
                fill_color: None,
                thickness: 2.0,
                metadata: vec![],
            });
            ann.texts.push(TextAnnotation {
                timestamp: Some(ts),
                position: Some(Point2 { x: l, y: t - 4.0 }),
                text: b.label.clone(),
                font_size: 14.0,
                text_color: Some(color(b.rgb)),
                background_color: Some(Color {
                    r: 0.0,
                    g: 0.0,
                    b: 0.0,
                    a: 0.6,
                }),
                metadata: vec![],
            });
        }
        annotations.log_with_time(&ann, nanos(t_s));
        Ok(())
    }

    /// Measured joint positions and velocities (named `q1`…) and the gripper opening, and the
    /// frame tree: `frames[k]` is `base_from_frame(k+1)` (the DH frames), `base_from_optical` the
    /// camera's optical frame (z forward), logged as children of `base`.
    ///
    /// # Errors
    /// [`RecordError::BadTime`].
    pub fn arm_state(
        &self,
        t_s: f64,
        q_rad: &[f64],
        qdot_rad_s: &[f64],
        gripper_rad: f64,
        frames: &[Isometry3<f64>],
        base_from_optical: Option<&Isometry3<f64>>,
    ) -> Result<(), RecordError> {
        let ts = stamp(t_s)?;
        let (joints_ch, tf_ch) = match &self.channels {
            Channels::Foxglove { joints, tf, .. } => (joints, tf),
            Channels::Ros2(r) => {
                let ns = nanos(t_s);
                let mut c = ros2::Cdr::new();
                c.header(ns, "base");
                c.len(q_rad.len() + 1);
                for i in 0..q_rad.len() {
                    c.string(&format!("q{}", i + 1));
                }
                c.string("gripper");
                let mut pos = q_rad.to_vec();
                pos.push(gripper_rad);
                c.f64s(&pos);
                // Velocities of the joints only when every joint has one (ROS: all or none).
                if qdot_rad_s.len() == q_rad.len() {
                    let mut vel = qdot_rad_s.to_vec();
                    vel.push(0.0);
                    c.f64s(&vel);
                } else {
                    c.f64s(&[]);
                }
                c.f64s(&[]);
                r.log("/joint_states", ns, &c.finish());
                let names: Vec<String> = (1..=frames.len()).map(|k| format!("frame{k}")).collect();
                let mut tfs: Vec<ros2::Tf<'_>> = frames
                    .iter()
                    .zip(&names)
                    .map(|(p, n)| ros2::Tf {
                        parent: "base",
                        child: n,
                        pose: p,
                    })
                    .collect();
                if let Some(p) = base_from_optical {
                    tfs.push(ros2::Tf {
                        parent: "base",
                        child: "camera_optical",
                        pose: p,
                    });
                }
                r.log("/tf", ns, &ros2::tf_message(ns, &tfs));
                return Ok(());
            }
        };
        let mut joints: Vec<JointState> = q_rad
            .iter()
            .enumerate()
            .map(|(i, q)| JointState {
                name: format!("q{}", i + 1),
                position: Some(*q),
                velocity: qdot_rad_s.get(i).copied(),
                effort: None,
                acceleration: None,
            })
            .collect();
        joints.push(JointState {
            name: "gripper".into(),
            position: Some(gripper_rad),
            velocity: None,
            effort: None,
            acceleration: None,
        });
        joints_ch.log_with_time(
            &JointStates {
                timestamp: Some(ts),
                joints,
            },
            nanos(t_s),
        );
        let mut transforms: Vec<FrameTransform> = frames
            .iter()
            .enumerate()
            .map(|(k, p)| transform(ts, "base", &format!("frame{}", k + 1), p))
            .collect();
        if let Some(p) = base_from_optical {
            transforms.push(transform(ts, "base", "camera_optical", p));
        }
        tf_ch.log_with_time(&FrameTransforms { transforms }, nanos(t_s));
        Ok(())
    }

    /// An estimate after a sample.
    ///
    /// # Errors
    /// [`RecordError::BadTime`], [`RecordError::Mcap`] if it cannot be serialised.
    pub fn estimate(&self, record: &EstimateRecord) -> Result<(), RecordError> {
        stamp(record.t_s)?;
        let json = serde_json::to_string(record).map_err(|e| self.file.error(e))?;
        let ns = nanos(record.t_s);
        match &self.channels {
            Channels::Foxglove { estimate, .. } => estimate.log_with_meta(
                json.as_bytes(),
                foxglove::PartialMetadata::with_log_time(ns),
            ),
            Channels::Ros2(r) => r.log("/estimate", ns, &ros2::string_message(&json)),
        }
        Ok(())
    }

    /// A line on `/mission/log` (`name` says who: a mode, the recorder), level INFO or, with
    /// `error`, ERROR.
    ///
    /// # Errors
    /// [`RecordError::BadTime`].
    pub fn message(
        &self,
        t_s: f64,
        name: &str,
        text: &str,
        error: bool,
    ) -> Result<(), RecordError> {
        let ts = stamp(t_s)?;
        let log = match &self.channels {
            Channels::Foxglove { log, .. } => log,
            Channels::Ros2(r) => {
                let ns = nanos(t_s);
                let level = if error { 40 } else { 20 };
                r.log("/rosout", ns, &ros2::log_message(ns, level, name, text));
                return Ok(());
            }
        };
        log.log_with_time(
            &Log {
                timestamp: Some(ts),
                // foxglove.Log.Level: INFO = 2, ERROR = 4.
                level: if error { 4 } else { 2 },
                message: text.into(),
                name: name.into(),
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
        self.stop_live();
        self.file.close()?;
        self.write_bag_metadata()?;
        Ok(self.file.path.clone())
    }
}

impl Drop for McapRecorder {
    fn drop(&mut self) {
        self.stop_live();
        if !self.finished {
            // A run that failed: finish what can be finished; nobody to tell if it fails.
            let _ = self.file.close();
            let _ = self.write_bag_metadata();
        }
    }
}
