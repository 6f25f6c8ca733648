//! The ROS 2 log profile: MCAP channels with ROS 2 message definitions (`ros2msg` schemas, the
//! concatenated form `ros2 bag record` stores) and CDR payloads, and the bag's `metadata.yaml`
//! (rosbag2 format version 5), so `ros2 bag play`, `rosbags` and `mcap-ros2-support` read a
//! run as a bag.
//!
//! The CDR encoder is written here by hand: it is the few lines of XCDR1 little-endian (a 4-byte
//! encapsulation header, primitives aligned to their size from after it, strings as a `u32`
//! length with the NUL, sequences as a `u32` count) that the messages below need; the Rust CDR
//! crates are either serde-generic without ROS 2's string and alignment rules spelled out, or
//! pull in a whole ROS 2 client.
//!
//! Message definitions are those of ROS 2 Humble (`std_msgs`, `builtin_interfaces`,
//! `geometry_msgs`, `sensor_msgs`, `tf2_msgs`, `rcl_interfaces`, and `vision_msgs` 4.x).

use crate::RecordError;
use nalgebra::Isometry3;
use std::collections::BTreeMap;
use std::path::Path;

/// The separator rosbag2 puts between a schema's main definition and each dependency.
const SEP: &str =
    "================================================================================\n";

const TIME: &str = "int32 sec\nuint32 nanosec\n";
const HEADER: &str = "builtin_interfaces/Time stamp\nstring frame_id\n";
const VECTOR3: &str = "float64 x\nfloat64 y\nfloat64 z\n";
const QUATERNION: &str = "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n";
const POINT: &str = "float64 x\nfloat64 y\nfloat64 z\n";

/// `(main definition, [(dependency type, definition)])` of a message type, as rosbag2 writes
/// them into `ros2msg` schemas.
fn definition(type_name: &str) -> Option<(&'static str, Vec<(&'static str, &'static str)>)> {
    let header = [
        ("std_msgs/Header", HEADER),
        ("builtin_interfaces/Time", TIME),
    ];
    Some(match type_name {
        "sensor_msgs/msg/CompressedImage" => (
            "std_msgs/Header header\nstring format\nuint8[] data\n",
            header.to_vec(),
        ),
        "sensor_msgs/msg/JointState" => (
            "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n",
            header.to_vec(),
        ),
        "tf2_msgs/msg/TFMessage" => (
            "geometry_msgs/TransformStamped[] transforms\n",
            vec![
                (
                    "geometry_msgs/TransformStamped",
                    "std_msgs/Header header\nstring child_frame_id\nTransform transform\n",
                ),
                header[0],
                header[1],
                (
                    "geometry_msgs/Transform",
                    "Vector3 translation\nQuaternion rotation\n",
                ),
                ("geometry_msgs/Vector3", VECTOR3),
                ("geometry_msgs/Quaternion", QUATERNION),
            ],
        ),
        "vision_msgs/msg/Detection2DArray" => (
            "std_msgs/Header header\nDetection2D[] detections\n",
            vec![
                header[0],
                header[1],
                (
                    "vision_msgs/Detection2D",
                    "std_msgs/Header header\nObjectHypothesisWithPose[] results\nBoundingBox2D bbox\nstring id\n",
                ),
                (
                    "vision_msgs/ObjectHypothesisWithPose",
                    "ObjectHypothesis hypothesis\ngeometry_msgs/PoseWithCovariance pose\n",
                ),
                ("vision_msgs/ObjectHypothesis", "string class_id\nfloat64 score\n"),
                (
                    "geometry_msgs/PoseWithCovariance",
                    "Pose pose\nfloat64[36] covariance\n",
                ),
                ("geometry_msgs/Pose", "Point position\nQuaternion orientation\n"),
                ("geometry_msgs/Point", POINT),
                ("geometry_msgs/Quaternion", QUATERNION),
                (
                    "vision_msgs/BoundingBox2D",
                    "vision_msgs/Pose2D center\nfloat64 size_x\nfloat64 size_y\n",
                ),
                ("vision_msgs/Pose2D", "vision_msgs/Point2D position\nfloat64 theta\n"),
                ("vision_msgs/Point2D", "float64 x\nfloat64 y\n"),
            ],
        ),
        "sensor_msgs/msg/PointCloud2" => (
            "std_msgs/Header header\nuint32 height\nuint32 width\nPointField[] fields\nbool is_bigendian\nuint32 point_step\nuint32 row_step\nuint8[] data\nbool is_dense\n",
            vec![
                header[0],
                header[1],
                (
                    "sensor_msgs/PointField",
                    "uint8 INT8=1\nuint8 UINT8=2\nuint8 INT16=3\nuint8 UINT16=4\nuint8 INT32=5\nuint8 UINT32=6\nuint8 FLOAT32=7\nuint8 FLOAT64=8\nstring name\nuint32 offset\nuint8 datatype\nuint32 count\n",
                ),
            ],
        ),
        "std_msgs/msg/String" => ("string data\n", vec![]),
        "geometry_msgs/msg/PoseStamped" => (
            "std_msgs/Header header\nPose pose\n",
            vec![
                header[0],
                header[1],
                ("geometry_msgs/Pose", "Point position\nQuaternion orientation\n"),
                ("geometry_msgs/Point", POINT),
                ("geometry_msgs/Quaternion", QUATERNION),
            ],
        ),
        "rcl_interfaces/msg/Log" => (
            "byte DEBUG=10\nbyte INFO=20\nbyte WARN=30\nbyte ERROR=40\nbyte FATAL=50\nbuiltin_interfaces/Time stamp\nuint8 level\nstring name\nstring msg\nstring file\nstring function\nuint32 line\n",
            vec![header[1]],
        ),
        _ => return None,
    })
}

/// The `ros2msg` schema text of `type_name` (`pkg/msg/Type`): the main definition, then each
/// dependency after rosbag2's separator and `MSG: pkg/Type`. `None` for a type not written
/// here.
pub fn schema_text(type_name: &str) -> Option<String> {
    let (main, deps) = definition(type_name)?;
    let mut s = main.to_owned();
    for (name, def) in deps {
        s.push_str(SEP);
        s.push_str("MSG: ");
        s.push_str(name);
        s.push('\n');
        s.push_str(def);
    }
    Some(s)
}

/// An XCDR1 little-endian buffer (module docs).
pub(crate) struct Cdr {
    buf: Vec<u8>,
}

impl Cdr {
    pub(crate) fn new() -> Self {
        // Encapsulation: CDR_LE, options 0.
        Self {
            buf: vec![0, 1, 0, 0],
        }
    }

    fn align(&mut self, n: usize) {
        let off = self.buf.len() - 4;
        let pad = (n - off % n) % n;
        self.buf.resize(self.buf.len() + pad, 0);
    }

    pub(crate) fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }

    pub(crate) fn u32(&mut self, v: u32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    pub(crate) fn i32(&mut self, v: i32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    pub(crate) fn f64(&mut self, v: f64) {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// A sequence length (elements follow).
    pub(crate) fn len(&mut self, n: usize) {
        self.u32(u32::try_from(n).unwrap_or(u32::MAX));
    }

    pub(crate) fn string(&mut self, s: &str) {
        self.len(s.len() + 1);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
    }

    /// `uint8[]`.
    pub(crate) fn bytes(&mut self, b: &[u8]) {
        self.len(b.len());
        self.buf.extend_from_slice(b);
    }

    pub(crate) fn f64s(&mut self, v: &[f64]) {
        self.len(v.len());
        for x in v {
            self.f64(*x);
        }
    }

    /// `builtin_interfaces/Time` of nanoseconds since the epoch.
    pub(crate) fn time(&mut self, ns: u64) {
        self.i32(i32::try_from(ns / 1_000_000_000).unwrap_or(i32::MAX));
        self.u32((ns % 1_000_000_000) as u32);
    }

    /// `std_msgs/Header`.
    pub(crate) fn header(&mut self, ns: u64, frame_id: &str) {
        self.time(ns);
        self.string(frame_id);
    }

    /// `geometry_msgs/Vector3` or `Point` and `Quaternion` of a pose.
    pub(crate) fn pose(&mut self, p: &Isometry3<f64>) {
        let t = p.translation.vector;
        let q = p.rotation;
        for v in [t.x, t.y, t.z, q.i, q.j, q.k, q.w] {
            self.f64(v);
        }
    }

    pub(crate) fn finish(self) -> Vec<u8> {
        self.buf
    }
}

/// One `geometry_msgs/TransformStamped` of a `/tf` message.
pub(crate) struct Tf<'a> {
    pub parent: &'a str,
    pub child: &'a str,
    pub pose: &'a Isometry3<f64>,
}

/// `tf2_msgs/TFMessage`.
pub(crate) fn tf_message(ns: u64, transforms: &[Tf<'_>]) -> Vec<u8> {
    let mut c = Cdr::new();
    c.len(transforms.len());
    for t in transforms {
        c.header(ns, t.parent);
        c.string(t.child);
        c.pose(t.pose);
    }
    c.finish()
}

/// `rcl_interfaces/Log` (level 20 INFO, 30 WARN, 40 ERROR).
pub(crate) fn log_message(ns: u64, level: u8, name: &str, text: &str) -> Vec<u8> {
    let mut c = Cdr::new();
    c.time(ns);
    c.u8(level);
    c.string(name);
    c.string(text);
    c.string("");
    c.string("");
    c.u32(0);
    c.finish()
}

/// `geometry_msgs/PoseStamped`.
pub(crate) fn pose_stamped(ns: u64, frame_id: &str, pose: &Isometry3<f64>) -> Vec<u8> {
    let mut c = Cdr::new();
    c.header(ns, frame_id);
    c.pose(pose);
    c.finish()
}

/// `std_msgs/String`.
pub(crate) fn string_message(text: &str) -> Vec<u8> {
    let mut c = Cdr::new();
    c.string(text);
    c.finish()
}

/// `sensor_msgs/PointCloud2` of `x y z` (and `intensity`) float32 points, one row.
pub(crate) fn point_cloud(
    ns: u64,
    frame_id: &str,
    points: &[[f64; 3]],
    intensity: Option<&[f64]>,
) -> Vec<u8> {
    let mut names = vec!["x", "y", "z"];
    if intensity.is_some() {
        names.push("intensity");
    }
    let step = 4 * names.len();
    let mut c = Cdr::new();
    c.header(ns, frame_id);
    c.u32(1);
    c.len(points.len());
    c.len(names.len());
    for (i, n) in names.iter().enumerate() {
        c.string(n);
        c.u32((4 * i) as u32);
        c.u8(7); // FLOAT32
        c.u32(1);
    }
    c.u8(0); // little-endian
    c.len(step);
    c.len(step * points.len());
    let mut data = Vec::with_capacity(step * points.len());
    for (k, p) in points.iter().enumerate() {
        for v in p {
            data.extend_from_slice(&(*v as f32).to_le_bytes());
        }
        if let Some(i) = intensity {
            let v = i.get(k).copied().unwrap_or(0.0);
            data.extend_from_slice(&(v as f32).to_le_bytes());
        }
    }
    c.bytes(&data);
    c.u8(u8::from(
        points.iter().all(|p| p.iter().all(|v| v.is_finite())),
    ));
    c.finish()
}

/// Message counts and the time span per topic, for the bag's `metadata.yaml`.
#[derive(Debug, Default)]
pub(crate) struct BagStats {
    /// topic → (type, count)
    topics: BTreeMap<String, (String, u64)>,
    first_ns: Option<u64>,
    last_ns: u64,
}

impl BagStats {
    pub(crate) fn count(&mut self, topic: &str, type_name: &str, ns: u64) {
        let e = self
            .topics
            .entry(topic.to_owned())
            .or_insert_with(|| (type_name.to_owned(), 0));
        e.1 += 1;
        self.first_ns = Some(self.first_ns.map_or(ns, |f| f.min(ns)));
        self.last_ns = self.last_ns.max(ns);
    }

    /// A topic with its type, before any message (rosbag2 lists topics without messages too).
    pub(crate) fn declare(&mut self, topic: &str, type_name: &str) {
        self.topics
            .entry(topic.to_owned())
            .or_insert_with(|| (type_name.to_owned(), 0));
    }

    /// rosbag2's `metadata.yaml` (version 5) for one MCAP file `file` (a name in the same
    /// folder).
    pub(crate) fn metadata_yaml(&self, file: &str) -> String {
        let start = self.first_ns.unwrap_or(0);
        let duration = self.last_ns.saturating_sub(start);
        let total: u64 = self.topics.values().map(|t| t.1).sum();
        let mut s = String::from(
            "rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: mcap\n",
        );
        s += &format!("  duration:\n    nanoseconds: {duration}\n");
        s += &format!("  starting_time:\n    nanoseconds_since_epoch: {start}\n");
        s += &format!("  message_count: {total}\n  topics_with_message_count:\n");
        for (topic, (ty, n)) in &self.topics {
            s += &format!(
                "    - topic_metadata:\n        name: {topic}\n        type: {ty}\n        serialization_format: cdr\n        offered_qos_profiles: \"\"\n      message_count: {n}\n"
            );
        }
        s += "  compression_format: \"\"\n  compression_mode: \"\"\n";
        s += &format!("  relative_file_paths:\n    - {file}\n");
        s += &format!(
            "  files:\n    - path: {file}\n      starting_time:\n        nanoseconds_since_epoch: {start}\n      duration:\n        nanoseconds: {duration}\n      message_count: {total}\n"
        );
        s
    }
}

/// Writes `metadata.yaml` beside `mcap` (to a temporary name, then renamed).
pub(crate) fn write_metadata(mcap: &Path, stats: &BagStats) -> Result<(), RecordError> {
    let dir = mcap.parent().unwrap_or_else(|| Path::new("."));
    let file = mcap
        .file_name()
        .map(|f| f.to_string_lossy().into_owned())
        .unwrap_or_default();
    let target = dir.join("metadata.yaml");
    let tmp = dir.join("metadata.yaml.tmp");
    let err = |e: std::io::Error| RecordError::Mcap {
        path: target.clone(),
        source: Box::new(e),
    };
    std::fs::write(&tmp, stats.metadata_yaml(&file)).map_err(err)?;
    std::fs::rename(&tmp, &target).map_err(err)
}

/// A set of ROS 2 channels of one recorder and their message counts (for `metadata.yaml`).
pub(crate) struct Channels {
    channels: BTreeMap<&'static str, (std::sync::Arc<foxglove::RawChannel>, &'static str)>,
    stats: std::sync::Mutex<BagStats>,
}

impl Channels {
    /// Channels for `(topic, type)` pairs in `ctx`.
    pub(crate) fn new(
        ctx: &std::sync::Arc<foxglove::Context>,
        path: &Path,
        topics: &[(&'static str, &'static str)],
    ) -> Result<Self, RecordError> {
        let mut stats = BagStats::default();
        let mut channels = BTreeMap::new();
        for &(topic, ty) in topics {
            let text = schema_text(ty).unwrap_or_default();
            let ch = ctx
                .channel_builder(topic)
                .message_encoding("cdr")
                .schema(foxglove::Schema::new(ty, "ros2msg", text.into_bytes()))
                .build_raw()
                .map_err(|e| RecordError::Mcap {
                    path: path.to_path_buf(),
                    source: Box::new(e),
                })?;
            stats.declare(topic, ty);
            channels.insert(topic, (ch, ty));
        }
        Ok(Self {
            channels,
            stats: std::sync::Mutex::new(stats),
        })
    }

    /// Logs a CDR `payload` on `topic` at `ns` and counts it (a topic not in the set is
    /// ignored: the recorders only name their own).
    pub(crate) fn log(&self, topic: &str, ns: u64, payload: &[u8]) {
        if let Some((ch, ty)) = self.channels.get(topic) {
            ch.log_with_meta(payload, foxglove::PartialMetadata::with_log_time(ns));
            self.stats
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner)
                .count(topic, ty, ns);
        }
    }

    /// Writes `metadata.yaml` beside `mcap`.
    pub(crate) fn write_metadata(&self, mcap: &Path) -> Result<(), RecordError> {
        let stats = self
            .stats
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        write_metadata(mcap, &stats)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cdr_aligns_from_after_the_encapsulation_header() {
        let mut c = Cdr::new();
        c.u8(7);
        c.f64(1.0);
        c.string("ab");
        let b = c.finish();
        // header 4, u8 at 4, pad to offset 8 (from after the header: 4 + 8 = 12), f64 12..20,
        // string length 3 at 20..24, "ab\0" 24..27.
        assert_eq!(&b[..4], &[0, 1, 0, 0]);
        assert_eq!(b[4], 7);
        assert_eq!(&b[5..12], &[0; 7]);
        assert_eq!(&b[12..20], &1.0f64.to_le_bytes());
        assert_eq!(&b[20..24], &3u32.to_le_bytes());
        assert_eq!(&b[24..], b"ab\0");
    }

    #[test]
    fn schemas_list_every_dependency_once() {
        for t in [
            "sensor_msgs/msg/CompressedImage",
            "sensor_msgs/msg/JointState",
            "tf2_msgs/msg/TFMessage",
            "vision_msgs/msg/Detection2DArray",
            "sensor_msgs/msg/PointCloud2",
            "std_msgs/msg/String",
            "rcl_interfaces/msg/Log",
            "geometry_msgs/msg/PoseStamped",
        ] {
            let s = schema_text(t).unwrap();
            let mut seen = std::collections::BTreeSet::new();
            for line in s.lines().filter_map(|l| l.strip_prefix("MSG: ")) {
                assert!(seen.insert(line.to_owned()), "{t}: {line} twice");
            }
        }
        assert!(schema_text("nav_msgs/msg/Odometry").is_none());
    }
}
