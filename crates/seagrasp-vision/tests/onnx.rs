//! The ONNX backend on YOLOv5- and YOLOv8-layout models built here, protobuf by protobuf, with
//! outputs known by construction; and the refusals of models it cannot read.
#![cfg(feature = "onnx")]
#![allow(clippy::unwrap_used, clippy::print_stdout)]

use image::RgbImage;
use prost::Message;
use seagrasp_vision::yolo::YoloHead;
use seagrasp_vision::{Class, Detector, OnnxConfig, OnnxDetector, VisionError};
use tract_onnx::pb;

const FLOAT: i32 = pb::tensor_proto::DataType::Float as i32;

fn value_info(name: &str, dims: &[i64]) -> pb::ValueInfoProto {
    pb::ValueInfoProto {
        name: name.into(),
        r#type: Some(pb::TypeProto {
            value: Some(pb::type_proto::Value::TensorType(pb::type_proto::Tensor {
                elem_type: FLOAT,
                shape: Some(pb::TensorShapeProto {
                    dim: dims
                        .iter()
                        .map(|d| pb::tensor_shape_proto::Dimension {
                            value: Some(pb::tensor_shape_proto::dimension::Value::DimValue(*d)),
                            ..Default::default()
                        })
                        .collect(),
                }),
            })),
            ..Default::default()
        }),
        ..Default::default()
    }
}

fn tensor(name: &str, dims: &[i64], data: Vec<f32>) -> pb::TensorProto {
    pb::TensorProto {
        name: name.into(),
        dims: dims.to_vec(),
        data_type: FLOAT,
        float_data: data,
        ..Default::default()
    }
}

fn node(
    op: &str,
    inputs: &[&str],
    output: &str,
    attribute: Vec<pb::AttributeProto>,
) -> pb::NodeProto {
    pb::NodeProto {
        op_type: op.into(),
        input: inputs.iter().map(|s| s.to_string()).collect(),
        output: vec![output.into()],
        name: output.into(),
        attribute,
        ..Default::default()
    }
}

/// A model whose output (shape `out_dims`) is `base + gain · mean(letterboxed input)`: the
/// rows of a YOLO head written as constants, with the class scores (where `gain` ≠ 0) moved by
/// the image. `meta` is the metadata (`names`, `imgsz`, …).
fn model(
    input: [i64; 4],
    out_dims: &[i64],
    base: Vec<f32>,
    gain: Vec<f32>,
    meta: &[(&str, &str)],
) -> Vec<u8> {
    let axes = pb::AttributeProto {
        name: "axes".into(),
        r#type: pb::attribute_proto::AttributeType::Ints as i32,
        ints: vec![1, 2, 3],
        ..Default::default()
    };
    // keepdims = 0: the mean is a [1] tensor, which broadcasts against any output shape.
    let keepdims = pb::AttributeProto {
        name: "keepdims".into(),
        r#type: pb::attribute_proto::AttributeType::Int as i32,
        i: 0,
        ..Default::default()
    };
    let graph = pb::GraphProto {
        name: "test".into(),
        node: vec![
            node("ReduceMean", &["images"], "mean", vec![axes, keepdims]),
            node("Mul", &["gain", "mean"], "scaled", vec![]),
            node("Add", &["base", "scaled"], "output0", vec![]),
        ],
        initializer: vec![
            tensor("base", out_dims, base),
            tensor("gain", out_dims, gain),
        ],
        input: vec![value_info("images", &input)],
        output: vec![value_info("output0", out_dims)],
        ..Default::default()
    };
    pb::ModelProto {
        ir_version: 8,
        opset_import: vec![pb::OperatorSetIdProto {
            domain: String::new(),
            version: 13,
        }],
        producer_name: "seagrasp tests".into(),
        graph: Some(graph),
        metadata_props: meta
            .iter()
            .map(|(k, v)| pb::StringStringEntryProto {
                key: (*k).into(),
                value: (*v).into(),
            })
            .collect(),
        ..Default::default()
    }
    .encode_to_vec()
}

const NAMES: (&str, &str) = ("names", "{0: 'fish', 1: 'fish_skeleton'}");

/// Three candidates in input pixels of a 320 × 320 input: A a fish box centred at (100, 140),
/// 40 × 20, score 0.9; B a skeleton box at (200, 200), 60 × 60, whose score is 2 × the input's
/// mean; C a fish box overlapping A (IoU 0.82), score 0.8, that NMS removes.
fn v8_rows() -> (Vec<f32>, Vec<f32>) {
    #[rustfmt::skip]
    let base = vec![
        100.0, 200.0, 101.0, // cx
        140.0, 200.0, 140.0, // cy
        40.0, 60.0, 40.0,    // w
        20.0, 60.0, 20.0,    // h
        0.9, 0.0, 0.8,       // fish
        0.0, 0.0, 0.0,       // fish_skeleton
    ];
    let mut gain = vec![0.0; 18];
    gain[15 + 1] = 2.0;
    (base, gain)
}

fn transpose(rows: &[f32], attributes: usize, anchors: usize) -> Vec<f32> {
    (0..anchors)
        .flat_map(|i| (0..attributes).map(move |k| rows[k * anchors + i]))
        .collect()
}

/// A black 640 × 480 frame letterboxed into 320 × 320: 80 of 320 rows are grey 114, so the
/// input's mean is 0.25 · 114 / 255.
const BLACK_MEAN: f32 = 0.25 * 114.0 / 255.0;

fn check_detections(det: &mut OnnxDetector) {
    let black = RgbImage::new(640, 480);
    let found = det.detect(&black).unwrap();
    // A survives (C is suppressed by it); B's score 2 · 0.1118 = 0.22 is under 0.25.
    assert_eq!(found.len(), 1, "{found:?}");
    assert_eq!(found[0].class, Class::Fish);
    assert!((found[0].confidence - 0.9).abs() < 1e-6);
    // Input (80 … 120, 130 … 150) → image ((x − 0) / 0.5, (y − 40) / 0.5).
    let c = found[0].bbox.corners();
    for (g, e) in c.iter().zip([160.0, 180.0, 240.0, 220.0]) {
        assert!((g - e).abs() < 1e-3, "{c:?}");
    }
    // A white frame: mean 0.25 · 114/255 + 0.75 = 0.862, B scores 1.72 → clamped to 1.
    let white = RgbImage::from_pixel(640, 480, image::Rgb([255, 255, 255]));
    let found = det.detect(&white).unwrap();
    assert_eq!(found.len(), 2);
    let b = found
        .iter()
        .find(|d| d.class == Class::FishSkeleton)
        .unwrap();
    assert!((b.confidence - 1.0).abs() < 1e-6);
    let c = b.bbox.corners();
    for (g, e) in c.iter().zip([340.0, 260.0, 460.0, 380.0]) {
        assert!((g - e).abs() < 1e-3, "{c:?}");
    }
    // Every candidate of every class after NMS: A on the black frame (B under threshold).
    assert_eq!(det.candidates(&black).unwrap().len(), 1);
}

#[test]
fn yolov8_layout_attributes_first() {
    let (base, gain) = v8_rows();
    let bytes = model(
        [1, 3, 320, 320],
        &[1, 6, 3],
        base,
        gain,
        &[NAMES, ("imgsz", "[320, 320]"), ("task", "detect")],
    );
    let mut det = OnnxDetector::from_bytes(&bytes, "v8.onnx", OnnxConfig::default()).unwrap();
    let l = det.layout();
    assert_eq!(
        (l.head, l.attributes_first, l.anchors, l.classes),
        (YoloHead::V8, true, 3, 2)
    );
    assert_eq!(det.names(), ["fish", "fish_skeleton"]);
    assert_eq!(det.input_size(), (320, 320));
    check_detections(&mut det);
    let mut low = OnnxDetector::from_bytes(
        &bytes,
        "v8.onnx",
        OnnxConfig {
            min_score: 0.1,
            ..OnnxConfig::default()
        },
    )
    .unwrap();
    let found = low.detect(&RgbImage::new(640, 480)).unwrap();
    let b = found
        .iter()
        .find(|d| d.class == Class::FishSkeleton)
        .unwrap();
    assert!(
        (b.confidence - f64::from(2.0 * BLACK_MEAN)).abs() < 1e-4,
        "{}",
        b.confidence
    );
}

#[test]
fn yolov8_layout_transposed() {
    let (base, gain) = v8_rows();
    let bytes = model(
        [1, 3, 320, 320],
        &[1, 3, 6],
        transpose(&base, 6, 3),
        transpose(&gain, 6, 3),
        &[NAMES],
    );
    let mut det = OnnxDetector::from_bytes(&bytes, "v8t.onnx", OnnxConfig::default()).unwrap();
    assert_eq!(
        (det.layout().head, det.layout().attributes_first),
        (YoloHead::V8, false)
    );
    check_detections(&mut det);
}

/// The same candidates as YOLOv5 rows (`[N, 5 + nc]`, objectness then class scores): A with
/// objectness 1 and class 0.9; B with objectness 1 and the image-driven skeleton score; C 0.8.
fn v5_rows() -> (Vec<f32>, Vec<f32>) {
    let (b8, g8) = v8_rows();
    let mut base = Vec::new();
    let mut gain = Vec::new();
    for i in 0..3 {
        for k in 0..7 {
            let (b, g) = match k {
                0..=3 => (b8[k * 3 + i], 0.0),
                4 => (1.0, 0.0),
                _ => (b8[(k - 1) * 3 + i], g8[(k - 1) * 3 + i]),
            };
            base.push(b);
            gain.push(g);
        }
    }
    (base, gain)
}

#[test]
fn yolov5_layout_rows_and_transposed() {
    let (base, gain) = v5_rows();
    let bytes = model(
        [1, 3, 320, 320],
        &[1, 3, 7],
        base.clone(),
        gain.clone(),
        &[NAMES, ("stride", "32")],
    );
    let mut det = OnnxDetector::from_bytes(&bytes, "v5.onnx", OnnxConfig::default()).unwrap();
    assert_eq!(
        (det.layout().head, det.layout().attributes_first),
        (YoloHead::V5, false)
    );
    check_detections(&mut det);
    // Objectness multiplies: with objectness 0.5 A scores 0.45.
    let mut half = base.clone();
    half[4] = 0.5;
    let bytes = model([1, 3, 320, 320], &[1, 3, 7], half, gain.clone(), &[NAMES]);
    let mut det = OnnxDetector::from_bytes(&bytes, "v5h.onnx", OnnxConfig::default()).unwrap();
    let found = det.detect(&RgbImage::new(640, 480)).unwrap();
    // A at 0.45, and C (0.8, IoU 0.82 with A) now outranks it and suppresses it.
    assert_eq!(found.len(), 1);
    assert!((found[0].confidence - 0.8).abs() < 1e-6);
    let bytes = model(
        [1, 3, 320, 320],
        &[1, 7, 3],
        transpose(&base, 3, 7),
        transpose(&gain, 3, 7),
        &[NAMES],
    );
    let mut det = OnnxDetector::from_bytes(&bytes, "v5t.onnx", OnnxConfig::default()).unwrap();
    assert_eq!(
        (det.layout().head, det.layout().attributes_first),
        (YoloHead::V5, true)
    );
    check_detections(&mut det);
}

#[test]
fn class_names_other_than_seagrasps_are_dropped() {
    let (base, gain) = v8_rows();
    let bytes = model(
        [1, 3, 320, 320],
        &[1, 6, 3],
        base.clone(),
        gain.clone(),
        &[("names", "{0: 'person', 1: 'fish_skeleton'}")],
    );
    let mut det = OnnxDetector::from_bytes(&bytes, "m.onnx", OnnxConfig::default()).unwrap();
    // A and C are "person": dropped; B on white remains.
    let found = det
        .detect(&RgbImage::from_pixel(640, 480, image::Rgb([255, 255, 255])))
        .unwrap();
    assert_eq!(found.len(), 1);
    assert_eq!(found[0].class, Class::FishSkeleton);
    // Names given in the configuration replace missing metadata.
    let bytes = model([1, 3, 320, 320], &[1, 6, 3], base, gain, &[]);
    let cfg = OnnxConfig {
        class_names: Some(vec!["fish".into(), "skeleton".into()]),
        ..OnnxConfig::default()
    };
    let mut det = OnnxDetector::from_bytes(&bytes, "m.onnx", cfg).unwrap();
    check_detections(&mut det);
}

fn refusal(bytes: &[u8], cfg: OnnxConfig) -> String {
    match OnnxDetector::from_bytes(bytes, "bad.onnx", cfg) {
        Err(e @ VisionError::Model(_)) => e.to_string(),
        other => panic!("not refused as a model error: {other:?}"),
    }
}

/// A model the loader must refuse: input, output shape, metadata, what the message must say.
type Refusal<'a> = ([i64; 4], &'a [i64], &'a [(&'a str, &'a str)], &'a str);

#[test]
fn models_it_cannot_read_are_refused_clearly() {
    let (base, gain) = v8_rows();
    let d = OnnxConfig::default;
    // Not ONNX at all.
    let e = refusal(b"this is not a protobuf of a model \xff\xff", d());
    assert!(e.starts_with("model bad.onnx: is not an ONNX model"), "{e}");
    let car_bus = ("names", "{0: 'car', 1: 'bus'}");
    let segment = ("task", "segment");
    let bad_names = ("names", "fish, skeleton");
    let cases: [Refusal; 8] = [
        ([1, 3, 320, 320], &[1, 6, 3], &[], "no `names` metadata"),
        // 5 attributes for 2 classes.
        (
            [1, 3, 320, 320],
            &[1, 5, 3],
            &[NAMES],
            "output shape [1, 5, 3] fits neither",
        ),
        (
            [1, 3, 320, 320],
            &[18],
            &[NAMES],
            "output shape [18] is not a YOLO detection output",
        ),
        ([1, 1, 320, 320], &[1, 6, 3], &[NAMES], "channels"),
        (
            [1, 3, 320, 320],
            &[1, 6, 3],
            &[NAMES, segment],
            "\"segment\" model",
        ),
        (
            [1, 3, 320, 320],
            &[1, 6, 3],
            &[car_bus],
            "none of its classes",
        ),
        (
            [1, 3, 320, 320],
            &[1, 6, 3],
            &[bad_names],
            "model bad.onnx: metadata names",
        ),
        (
            [1, 3, 100, 100],
            &[1, 6, 3],
            &[NAMES],
            "not a multiple of 32",
        ),
    ];
    for (input, out, meta, says) in cases {
        let n: i64 = out.iter().product();
        let (b, g) = if n == 18 {
            (base.clone(), gain.clone())
        } else {
            (vec![0.0; n as usize], vec![0.0; n as usize])
        };
        let e = refusal(&model(input, out, b, g, meta), d());
        assert!(e.contains(says), "{says}: {e}");
    }
    // A graph without outputs.
    let mut proto =
        pb::ModelProto::decode(&model([1, 3, 320, 320], &[1, 6, 3], base, gain, &[NAMES])[..])
            .unwrap();
    proto.graph.as_mut().unwrap().output.clear();
    let e = refusal(&proto.encode_to_vec(), d());
    assert!(e.contains("model bad.onnx: has no output"), "{e}");
    // A missing file names the file.
    let e = OnnxDetector::load(std::path::Path::new("/nonexistent/m.onnx"), d()).unwrap_err();
    assert!(
        e.to_string()
            .contains("/nonexistent/m.onnx: cannot be read"),
        "{e}"
    );
    // Bad thresholds.
    let bytes = model(
        [1, 3, 320, 320],
        &[1, 6, 3],
        vec![0.0; 18],
        vec![0.0; 18],
        &[NAMES],
    );
    let e = OnnxDetector::from_bytes(
        &bytes,
        "m.onnx",
        OnnxConfig {
            min_score: f32::NAN,
            ..d()
        },
    )
    .unwrap_err();
    assert!(matches!(
        e,
        VisionError::InvalidParameter {
            name: "min_score",
            ..
        }
    ));
}
