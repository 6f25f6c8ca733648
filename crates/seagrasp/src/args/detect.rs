//! `seagrasp detect`: the command line.

use clap::Args;
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct DetectArgs {
    /// Images (PNG or JPEG) and folders of images (every `.png`, `.jpg`, `.jpeg` in them,
    /// not recursively), processed in sorted order.
    #[arg(required = true)]
    pub images: Vec<PathBuf>,
    /// The detector: `classical`, or `onnx:PATH` for a YOLO model exported to ONNX (needs a
    /// build with `--features onnx`).
    #[arg(long, default_value = "classical")]
    pub detector: seagrasp_vision::DetectorSpec,
    /// Score threshold (default: the detector's own; 0.001 for a mAP evaluation, as
    /// Ultralytics' `val` uses).
    #[arg(long)]
    pub min_score: Option<f32>,
    /// Write the detections as JSON here: the images (`id`, `file_name`, size) and the
    /// detections in the COCO results format (`image_id`, `category_id` 0 fish / 1 fish
    /// skeleton, `bbox` [x, y, w, h] pixels, `score`), for pycocotools.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Machine-readable summary on stdout.
    #[arg(long)]
    pub json: bool,
}
