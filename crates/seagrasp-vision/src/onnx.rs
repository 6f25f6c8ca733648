//! [`OnnxDetector`]: a YOLO network exported to ONNX (Ultralytics' YOLOv5, YOLOv8, YOLO11
//! exports, or `ultralytics/yolov5`'s), run by tract — pure Rust, no runtime to install. Behind
//! the crate's `onnx` feature.
//!
//! Per frame: Ultralytics' letterbox into the network's input ([`crate::yolo::Letterbox`]),
//! inference, the candidates of the output's layout ([`crate::yolo::OutputLayout`], read off
//! its shape and the number of classes), class-aware NMS, and the object's pixels inside each
//! box ([`crate::box_pixels`]) for the appearance descriptor and the foreground mask the
//! mission's grasp heading reads. Class names come from the model's `names` metadata (which
//! Ultralytics writes); only names that are seagrasp's classes ([`crate::yolo::class_for_name`])
//! give detections.

use crate::box_pixels::segment_boxes;
use crate::detector::Detector;
use crate::types::{Class, Detection, APPEARANCE_LEN};
use crate::yolo::{self, Letterbox, OutputLayout};
use crate::VisionError;
use image::{GrayImage, RgbImage};
use std::path::Path;
use std::sync::Arc;
use tract_onnx::pb;
use tract_onnx::prelude::*;

/// Parameters of [`OnnxDetector`] (defaults: Ultralytics' `predict` defaults).
#[derive(Debug, Clone, PartialEq)]
pub struct OnnxConfig {
    /// Candidates scoring below this are dropped (Ultralytics' `conf`, 0.25).
    pub min_score: f32,
    /// NMS IoU threshold (Ultralytics' `iou`, 0.7).
    pub iou_threshold: f64,
    /// Most detections per frame (Ultralytics' `max_det`, 300).
    pub max_detections: usize,
    /// Class names by id, overriding the model's metadata (needed for a model without any).
    pub class_names: Option<Vec<String>>,
    /// Network input size `(width, height)` for a model whose input size is not fixed;
    /// otherwise read from the model's `imgsz` metadata, else 640 × 640.
    pub input_size: Option<(u32, u32)>,
    /// Detections scoring at least this get their object pixels segmented (foreground mask,
    /// appearance descriptor; [`crate::box_pixels`]); lower ones, kept only when `min_score` is
    /// lowered for a precision–recall curve, get neither (0.25: the default `min_score`).
    pub segment_min_score: f32,
}

impl Default for OnnxConfig {
    fn default() -> Self {
        Self {
            min_score: 0.25,
            iou_threshold: 0.7,
            max_detections: 300,
            class_names: None,
            input_size: None,
            segment_min_score: 0.25,
        }
    }
}

/// A YOLO detector from an ONNX file. See the module docs.
pub struct OnnxDetector {
    plan: Arc<TypedRunnableModel>,
    input_w: u32,
    input_h: u32,
    layout: OutputLayout,
    names: Vec<String>,
    classes: Vec<Option<Class>>,
    cfg: OnnxConfig,
    source: String,
    input: Vec<f32>,
    mask: GrayImage,
}

impl std::fmt::Debug for OnnxDetector {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("OnnxDetector")
            .field("source", &self.source)
            .field("input", &(self.input_w, self.input_h))
            .field("layout", &self.layout)
            .field("names", &self.names)
            .finish_non_exhaustive()
    }
}

fn metadata<'a>(proto: &'a pb::ModelProto, key: &str) -> Option<&'a str> {
    proto
        .metadata_props
        .iter()
        .find(|e| e.key == key)
        .map(|e| e.value.as_str())
}

/// `[h, w]` or `[s]` of Ultralytics' `imgsz` metadata, e.g. `[320, 320]`.
fn parse_imgsz(text: &str) -> Option<(u32, u32)> {
    let inner = text.trim().strip_prefix('[')?.strip_suffix(']')?;
    let v: Vec<u32> = inner
        .split(',')
        .map(|s| s.trim().parse().ok())
        .collect::<Option<_>>()?;
    match v.as_slice() {
        [s] => Some((*s, *s)),
        [h, w] => Some((*w, *h)),
        _ => None,
    }
}

impl OnnxDetector {
    /// Loads the model in the ONNX file at `path`.
    ///
    /// # Errors
    /// [`VisionError::Model`] naming the file for an unreadable or invalid file, an input that
    /// is not one `[1, 3, H, W]` float image, an output that is not a YOLO detection output, no
    /// class names, or no class that is one of seagrasp's.
    pub fn load(path: &Path, cfg: OnnxConfig) -> Result<Self, VisionError> {
        let shown = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|e| {
            VisionError::model_at(
                shown.clone(),
                "cannot be read",
                Some(seagrasp_geometry::Cause::new(e)),
            )
        })?;
        Self::from_bytes(&bytes, &shown, cfg)
    }

    /// Loads a model from the bytes of an ONNX file; `name` stands for the file in errors.
    ///
    /// # Errors
    /// As [`OnnxDetector::load`].
    pub fn from_bytes(bytes: &[u8], name: &str, cfg: OnnxConfig) -> Result<Self, VisionError> {
        let fail = |reason: String| VisionError::model_at(name, reason, None);
        let with_path = |e: VisionError| match e {
            VisionError::Model(m) => VisionError::model_at(name, m.reason, m.source),
            other => other,
        };
        if !(cfg.min_score.is_finite() && (0.0..=1.0).contains(&cfg.min_score)) {
            return Err(VisionError::InvalidParameter {
                name: "min_score",
                value: f64::from(cfg.min_score),
                reason: "must be in [0, 1]",
            });
        }
        if !(cfg.iou_threshold.is_finite() && (0.0..=1.0).contains(&cfg.iou_threshold)) {
            return Err(VisionError::InvalidParameter {
                name: "iou_threshold",
                value: cfg.iou_threshold,
                reason: "must be in [0, 1]",
            });
        }
        let onnx = tract_onnx::onnx();
        let proto = onnx
            .proto_model_for_read(&mut &bytes[..])
            .map_err(|e| fail(format!("is not an ONNX model: {e}")))?;
        let graph = proto
            .graph
            .as_ref()
            .ok_or_else(|| fail("has no graph".into()))?;
        if graph.output.is_empty() {
            return Err(fail(
                "has no output; a YOLO detector has one ([1, 4 + nc, N] or [1, N, 5 + nc])".into(),
            ));
        }
        if let Some(task) = metadata(&proto, "task") {
            if task != "detect" {
                return Err(fail(format!(
                    "is a {task:?} model; only detection models (task \"detect\") are supported"
                )));
            }
        }
        if metadata(&proto, "end2end").is_some_and(|v| v.eq_ignore_ascii_case("true")) {
            return Err(fail(
                "is an end-to-end (NMS-free) export; export it with end2end=False for the [1, 4 + nc, N] output"
                    .into(),
            ));
        }
        let names = match &cfg.class_names {
            Some(n) if !n.is_empty() => n.clone(),
            _ => {
                let text = metadata(&proto, "names").ok_or_else(|| {
                    fail(
                        "has no `names` metadata; give the class names in the configuration".into(),
                    )
                })?;
                yolo::parse_names(text).map_err(with_path)?
            }
        };
        let classes: Vec<Option<Class>> = names.iter().map(|n| yolo::class_for_name(n)).collect();
        if classes.iter().all(Option::is_none) {
            return Err(fail(format!(
                "none of its classes {names:?} is fish or fish_skeleton"
            )));
        }
        // The image input: graph inputs that are not initialisers (older exports list weights).
        let inits: std::collections::HashSet<&str> =
            graph.initializer.iter().map(|t| t.name.as_str()).collect();
        let inputs: Vec<&pb::ValueInfoProto> = graph
            .input
            .iter()
            .filter(|i| !inits.contains(i.name.as_str()))
            .collect();
        let [input] = inputs.as_slice() else {
            return Err(fail(format!(
                "has {} inputs; a YOLO detector has one image input",
                inputs.len()
            )));
        };
        let tensor = match input.r#type.as_ref().and_then(|t| t.value.as_ref()) {
            Some(pb::type_proto::Value::TensorType(t)) => t,
            _ => return Err(fail(format!("input {:?} is not a tensor", input.name))),
        };
        if tensor.elem_type != pb::tensor_proto::DataType::Float as i32 {
            return Err(fail(format!(
                "input {:?} has element type {} (ONNX enum); a float32 image is needed",
                input.name, tensor.elem_type
            )));
        }
        let dims: Vec<Option<u32>> = tensor
            .shape
            .as_ref()
            .map(|s| {
                s.dim
                    .iter()
                    .map(|d| match &d.value {
                        Some(pb::tensor_shape_proto::dimension::Value::DimValue(v)) if *v > 0 => {
                            u32::try_from(*v).ok()
                        }
                        _ => None,
                    })
                    .collect()
            })
            .unwrap_or_default();
        let [_, _, h, w] = dims.as_slice() else {
            return Err(fail(format!(
                "input {:?} has rank {}; a [1, 3, H, W] image is needed",
                input.name,
                dims.len()
            )));
        };
        if matches!(dims.get(1), Some(Some(c)) if *c != 3) {
            return Err(fail(format!(
                "input {:?} has {:?} channels; an RGB [1, 3, H, W] image is needed",
                input.name, dims[1]
            )));
        }
        let fallback = cfg
            .input_size
            .or_else(|| metadata(&proto, "imgsz").and_then(parse_imgsz))
            .unwrap_or((640, 640));
        let (input_w, input_h) = (w.unwrap_or(fallback.0), h.unwrap_or(fallback.1));
        if input_w % 32 != 0 || input_h % 32 != 0 || input_w > 4096 || input_h > 4096 {
            return Err(fail(format!(
                "input size {input_w} × {input_h} is not a multiple of 32 up to 4096"
            )));
        }
        let model = onnx
            .model_for_proto_model(&proto)
            .and_then(|m| {
                m.with_input_fact(
                    0,
                    f32::fact([1, 3, input_h as usize, input_w as usize]).into(),
                )
            })
            .and_then(|m| m.into_optimized())
            .map_err(|e| fail(format!("cannot be prepared for inference: {e:#}")))?;
        if model.outputs.is_empty() {
            return Err(fail("has no output after preparation".into()));
        }
        let out_fact = model
            .output_fact(0)
            .map_err(|e| fail(format!("has no output: {e}")))?;
        if out_fact.datum_type != f32::datum_type() {
            return Err(fail(format!(
                "output 0 is {:?}; float32 is needed",
                out_fact.datum_type
            )));
        }
        let shape: Vec<usize> = out_fact
            .shape
            .as_concrete()
            .map(<[usize]>::to_vec)
            .ok_or_else(|| {
                fail(format!(
                    "output 0 has no fixed shape ({:?})",
                    out_fact.shape
                ))
            })?;
        let layout = OutputLayout::infer(&shape, names.len()).map_err(with_path)?;
        let plan = model
            .into_runnable()
            .map_err(|e| fail(format!("cannot be prepared for inference: {e:#}")))?;
        Ok(Self {
            plan,
            input_w,
            input_h,
            layout,
            names,
            classes,
            cfg,
            source: name.to_string(),
            input: Vec::new(),
            mask: GrayImage::new(1, 1),
        })
    }

    /// The class names by id.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The output layout read off the model.
    pub fn layout(&self) -> OutputLayout {
        self.layout
    }

    /// The network input size `(width, height)`.
    pub fn input_size(&self) -> (u32, u32) {
        (self.input_w, self.input_h)
    }

    /// The last frame's foreground mask: the object pixels inside each detection's box
    /// ([`crate::box_pixels::segment_boxes`]).
    pub fn foreground_mask(&self) -> &GrayImage {
        &self.mask
    }

    /// The model's scored candidates after NMS, of every class, before the mapping to
    /// seagrasp's classes: `(class id, score, box)`.
    ///
    /// # Errors
    /// [`VisionError::ImageSize`] for an empty image; [`VisionError::Model`] when inference
    /// fails.
    pub fn candidates(&mut self, image: &RgbImage) -> Result<Vec<yolo::Candidate>, VisionError> {
        let (w, h) = image.dimensions();
        let lb = Letterbox::new(w, h, self.input_w, self.input_h)?;
        lb.fill_input(image, &mut self.input);
        let fail = |reason: String| VisionError::model_at(self.source.clone(), reason, None);
        let tensor = Tensor::from_shape(
            &[1, 3, self.input_h as usize, self.input_w as usize],
            &self.input,
        )
        .map_err(|e| fail(format!("input tensor: {e}")))?;
        let outputs = self
            .plan
            .run(tvec!(tensor.into()))
            .map_err(|e| fail(format!("inference failed: {e:#}")))?;
        let out = outputs
            .first()
            .ok_or_else(|| fail("inference gave no output".into()))?;
        let view = out
            .to_plain_array_view::<f32>()
            .map_err(|e| fail(format!("output 0: {e}")))?;
        let owned: Vec<f32>;
        let flat: &[f32] = match view.as_slice() {
            Some(s) => s,
            None => {
                owned = view.iter().copied().collect();
                &owned
            }
        };
        let found = yolo::decode(flat, &self.layout, &lb, w, h, self.cfg.min_score);
        Ok(yolo::nms(
            found,
            self.cfg.iou_threshold,
            self.cfg.max_detections,
        ))
    }
}

impl Detector for OnnxDetector {
    fn detect(&mut self, image: &RgbImage) -> Result<Vec<Detection>, VisionError> {
        let found = self.candidates(image)?;
        let mut dets: Vec<Detection> = found
            .into_iter()
            .filter_map(|c| {
                let class = (*self.classes.get(c.class)?)?;
                Some(Detection {
                    bbox: c.bbox,
                    class,
                    confidence: f64::from(c.score),
                    appearance: [0.0; APPEARANCE_LEN],
                    outline: Vec::new(),
                })
            })
            .collect();
        // Segment the confident ones (sorted by score by the NMS, so they come first).
        let n = dets
            .iter()
            .take_while(|d| d.confidence >= f64::from(self.cfg.segment_min_score))
            .count();
        segment_boxes(image, &mut dets[..n], &mut self.mask);
        Ok(dets)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn imgsz_metadata() {
        assert_eq!(parse_imgsz("[320, 320]"), Some((320, 320)));
        assert_eq!(parse_imgsz("[480, 640]"), Some((640, 480)));
        assert_eq!(parse_imgsz("[640]"), Some((640, 640)));
        assert_eq!(parse_imgsz("640"), None);
    }
}
