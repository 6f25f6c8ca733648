//! Choosing a detector at run time: [`DetectorSpec`] (what the command line's
//! `--detector classical|onnx:PATH` names) and [`AnyDetector`] (the detector it builds).

use crate::detector::{ClassicalConfig, ClassicalDetector, Detector};
use crate::types::Detection;
use crate::VisionError;
use image::{GrayImage, RgbImage};
use std::fmt;
use std::path::PathBuf;
use std::str::FromStr;

/// A detector by name: `classical` or `onnx:PATH` (a YOLO model exported to ONNX; needs the
/// crate's `onnx` feature).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum DetectorSpec {
    /// [`ClassicalDetector`] with its defaults.
    #[default]
    Classical,
    /// An ONNX model file ([`crate::OnnxDetector`] with its defaults).
    Onnx(PathBuf),
}

impl FromStr for DetectorSpec {
    type Err = VisionError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim() {
            "classical" => Ok(Self::Classical),
            t => match t.strip_prefix("onnx:") {
                Some(p) if !p.is_empty() => Ok(Self::Onnx(PathBuf::from(p))),
                _ => Err(VisionError::model_at(
                    t,
                    "not a detector: expected `classical` or `onnx:PATH`",
                    None,
                )),
            },
        }
    }
}

impl fmt::Display for DetectorSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Classical => f.write_str("classical"),
            Self::Onnx(p) => write!(f, "onnx:{}", p.display()),
        }
    }
}

impl DetectorSpec {
    /// Whether this build can run the detector (`onnx:` needs the `onnx` feature).
    pub fn available(&self) -> bool {
        match self {
            Self::Classical => true,
            Self::Onnx(_) => cfg!(feature = "onnx"),
        }
    }

    /// Builds the detector; `min_score` overrides an ONNX model's score threshold.
    ///
    /// # Errors
    /// [`VisionError::Model`] for a model that cannot be loaded, or for `onnx:` in a build
    /// without the `onnx` feature.
    pub fn build(&self, min_score: Option<f32>) -> Result<AnyDetector, VisionError> {
        match self {
            Self::Classical => {
                let mut cfg = ClassicalConfig::default();
                if let Some(s) = min_score {
                    cfg.min_confidence = f64::from(s);
                }
                Ok(AnyDetector::Classical(Box::new(ClassicalDetector::new(
                    cfg,
                )?)))
            }
            #[cfg(feature = "onnx")]
            Self::Onnx(path) => {
                let mut cfg = crate::OnnxConfig::default();
                if let Some(s) = min_score {
                    cfg.min_score = s;
                }
                Ok(AnyDetector::Onnx(Box::new(crate::OnnxDetector::load(
                    path, cfg,
                )?)))
            }
            #[cfg(not(feature = "onnx"))]
            Self::Onnx(path) => {
                let _ = min_score;
                Err(VisionError::model_at(
                    path.display().to_string(),
                    "this build has no ONNX backend: rebuild with `--features onnx` \
                     (e.g. `cargo build --release --features onnx`)",
                    None,
                ))
            }
        }
    }
}

/// Either detector, behind one type (for missions and experiments that choose at run time).
#[derive(Debug)]
#[non_exhaustive]
pub enum AnyDetector {
    /// The classical detector.
    Classical(Box<ClassicalDetector>),
    /// A YOLO model through ONNX.
    #[cfg(feature = "onnx")]
    Onnx(Box<crate::OnnxDetector>),
}

impl AnyDetector {
    /// The last frame's foreground mask (the classical detector's components, or the object
    /// pixels inside an ONNX model's boxes).
    pub fn foreground_mask(&self) -> &GrayImage {
        match self {
            Self::Classical(d) => d.foreground_mask(),
            #[cfg(feature = "onnx")]
            Self::Onnx(d) => d.foreground_mask(),
        }
    }
}

impl Detector for AnyDetector {
    fn detect(&mut self, image: &RgbImage) -> Result<Vec<Detection>, VisionError> {
        match self {
            Self::Classical(d) => d.detect(image),
            #[cfg(feature = "onnx")]
            Self::Onnx(d) => d.detect(image),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn specs_parse_and_print() {
        assert_eq!(
            "classical".parse::<DetectorSpec>().unwrap(),
            DetectorSpec::Classical
        );
        let s: DetectorSpec = "onnx:models/m.onnx".parse().unwrap();
        assert_eq!(s, DetectorSpec::Onnx("models/m.onnx".into()));
        assert_eq!(s.to_string(), "onnx:models/m.onnx");
        for bad in ["", "yolo", "onnx:", "onnx"] {
            let e = bad.parse::<DetectorSpec>().unwrap_err().to_string();
            assert!(e.contains("expected `classical` or `onnx:PATH`"), "{e}");
        }
        assert!(DetectorSpec::Classical.build(None).is_ok());
        if !cfg!(feature = "onnx") {
            let e = s.build(None).unwrap_err().to_string();
            assert!(e.contains("rebuild with `--features onnx`"), "{e}");
        }
    }
}
