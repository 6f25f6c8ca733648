//! Point clouds assembled from scans, written as PLY (ASCII or binary little-endian) and PCD
//! (v0.7, ASCII or binary), the formats Open3D, PCL and CloudCompare read.
//!
//! Every point carries `x y z` (metres, float32), `intensity` (the stripe's peak height above
//! the row mean, digital numbers), `step` (the mirror step, int32) and the pixel `u v`
//! (float32). Hand-written: the formats are a few header lines plus packed records, and the
//! Rust PLY/PCD crates are unmaintained or pull in large dependency trees.

use crate::ScannerError;
use std::io::{BufRead, BufReader, BufWriter, Read, Write};
use std::path::Path;

/// One point of a scan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CloudPoint {
    /// Position, metres, in the cloud's frame.
    pub xyz: [f64; 3],
    /// Peak height above the row mean, digital numbers.
    pub intensity: f32,
    /// Mirror step of the line.
    pub step: i32,
    /// Image column of the detection, pixels.
    pub u_px: f32,
    /// Image row of the detection, pixels.
    pub v_px: f32,
}

/// A point cloud.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PointCloud {
    /// The points.
    pub points: Vec<CloudPoint>,
}

/// File encoding.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Encoding {
    /// Human-readable text.
    Ascii,
    /// Packed little-endian records.
    Binary,
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> ScannerError + '_ {
    move |e| ScannerError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
        source: Some(seagrasp_geometry::Cause::new(e)),
    }
}

fn fmt_err(path: &Path, message: String) -> ScannerError {
    ScannerError::Io {
        path: path.display().to_string(),
        message,
        source: None,
    }
}

const PLY_PROPERTIES: &str = "property float x\nproperty float y\nproperty float z\nproperty float intensity\nproperty int step\nproperty float u\nproperty float v\n";

impl PointCloud {
    /// Number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// True if there are no points.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    fn record_le(p: &CloudPoint, out: &mut Vec<u8>) {
        for c in p.xyz {
            out.extend_from_slice(&(c as f32).to_le_bytes());
        }
        out.extend_from_slice(&p.intensity.to_le_bytes());
        out.extend_from_slice(&p.step.to_le_bytes());
        out.extend_from_slice(&p.u_px.to_le_bytes());
        out.extend_from_slice(&p.v_px.to_le_bytes());
    }

    fn record_ascii(p: &CloudPoint) -> String {
        format!(
            "{} {} {} {} {} {} {}",
            p.xyz[0] as f32, p.xyz[1] as f32, p.xyz[2] as f32, p.intensity, p.step, p.u_px, p.v_px
        )
    }

    fn append_records(&self, encoding: Encoding, out: &mut Vec<u8>) {
        for p in &self.points {
            match encoding {
                Encoding::Ascii => {
                    out.extend_from_slice(Self::record_ascii(p).as_bytes());
                    out.push(b'\n');
                }
                Encoding::Binary => Self::record_le(p, out),
            }
        }
    }

    /// The PLY file as bytes.
    pub fn to_ply_bytes(&self, encoding: Encoding) -> Vec<u8> {
        let format = match encoding {
            Encoding::Ascii => "ascii",
            Encoding::Binary => "binary_little_endian",
        };
        let mut out = format!(
            "ply\nformat {format} 1.0\ncomment seagrasp laser scan, metres\nelement vertex {}\n{PLY_PROPERTIES}end_header\n",
            self.points.len()
        )
        .into_bytes();
        self.append_records(encoding, &mut out);
        out
    }

    /// The PCD (v0.7) file as bytes.
    pub fn to_pcd_bytes(&self, encoding: Encoding) -> Vec<u8> {
        let n = self.points.len();
        let data = match encoding {
            Encoding::Ascii => "ascii",
            Encoding::Binary => "binary",
        };
        let mut out = format!(
            "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z intensity step u v\nSIZE 4 4 4 4 4 4 4\nTYPE F F F F I F F\nCOUNT 1 1 1 1 1 1 1\nWIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA {data}\n"
        )
        .into_bytes();
        self.append_records(encoding, &mut out);
        out
    }

    /// Writes the cloud; the format follows the extension (`.ply` or `.pcd`).
    ///
    /// # Errors
    /// [`ScannerError::Io`] for an unknown extension or a write failure.
    pub fn save(&self, path: &Path, encoding: Encoding) -> Result<(), ScannerError> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        let bytes = match ext.as_deref() {
            Some("ply") => self.to_ply_bytes(encoding),
            Some("pcd") => self.to_pcd_bytes(encoding),
            _ => {
                return Err(fmt_err(
                    path,
                    "unknown point-cloud extension: use .ply or .pcd".into(),
                ))
            }
        };
        let file = std::fs::File::create(path).map_err(io_err(path))?;
        let mut w = BufWriter::new(file);
        w.write_all(&bytes).map_err(io_err(path))?;
        w.flush().map_err(io_err(path))
    }

    /// Reads a PLY file written by [`Self::save`] (ASCII or binary, this crate's properties).
    ///
    /// # Errors
    /// [`ScannerError::Io`] naming the problem.
    pub fn load_ply(path: &Path) -> Result<Self, ScannerError> {
        let file = std::fs::File::open(path).map_err(io_err(path))?;
        let file_len = file.metadata().map_err(io_err(path))?.len();
        let mut r = BufReader::new(file);
        let mut header = String::new();
        let mut line = String::new();
        loop {
            line.clear();
            if r.read_line(&mut line).map_err(io_err(path))? == 0 {
                return Err(fmt_err(path, "no end_header".into()));
            }
            header.push_str(&line);
            if line.trim() == "end_header" {
                break;
            }
        }
        let binary = if header.contains("format binary_little_endian 1.0") {
            true
        } else if header.contains("format ascii 1.0") {
            false
        } else {
            return Err(fmt_err(path, "unsupported PLY format line".into()));
        };
        if !header.contains(PLY_PROPERTIES) {
            return Err(fmt_err(
                path,
                "PLY properties differ from seagrasp's x y z intensity step u v".into(),
            ));
        }
        let n: usize = header
            .lines()
            .find_map(|l| l.strip_prefix("element vertex "))
            .and_then(|v| v.trim().parse().ok())
            .ok_or_else(|| fmt_err(path, "missing or bad 'element vertex' count".into()))?;
        // The count is the file's claim: check it against what the file can hold before
        // allocating (a binary vertex is 28 bytes, an ASCII one at least 14: "0 0 0 0 0 0 0\n").
        let body = file_len.saturating_sub(header.len() as u64);
        let per_vertex = if binary { 28 } else { 14 };
        if (n as u64).saturating_mul(per_vertex) > body {
            return Err(fmt_err(
                path,
                format!(
                    "'element vertex {n}' claims more vertices than the file's {body} bytes of data can hold"
                ),
            ));
        }
        let mut points = Vec::with_capacity(n);
        if binary {
            let mut buf = vec![0u8; 28];
            for i in 0..n {
                r.read_exact(&mut buf).map_err(|e| ScannerError::Io {
                    path: path.display().to_string(),
                    message: format!("vertex {i}: {e}"),
                    source: Some(seagrasp_geometry::Cause::new(e)),
                })?;
                let f = |k: usize| f32::from_le_bytes([buf[k], buf[k + 1], buf[k + 2], buf[k + 3]]);
                points.push(CloudPoint {
                    xyz: [f64::from(f(0)), f64::from(f(4)), f64::from(f(8))],
                    intensity: f(12),
                    step: i32::from_le_bytes([buf[16], buf[17], buf[18], buf[19]]),
                    u_px: f(20),
                    v_px: f(24),
                });
            }
        } else {
            for i in 0..n {
                line.clear();
                r.read_line(&mut line).map_err(io_err(path))?;
                let t: Vec<&str> = line.split_whitespace().collect();
                let bad = || {
                    fmt_err(
                        path,
                        format!("vertex {i}: malformed line '{}'", line.trim()),
                    )
                };
                if t.len() != 7 {
                    return Err(bad());
                }
                let f = |k: usize| t[k].parse::<f32>().map_err(|_| bad());
                points.push(CloudPoint {
                    xyz: [f64::from(f(0)?), f64::from(f(1)?), f64::from(f(2)?)],
                    intensity: f(3)?,
                    step: t[4].parse().map_err(|_| bad())?,
                    u_px: f(5)?,
                    v_px: f(6)?,
                });
            }
        }
        Ok(Self { points })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cloud() -> PointCloud {
        PointCloud {
            points: vec![
                CloudPoint {
                    xyz: [0.5, -0.25, 1.0],
                    intensity: 100.0,
                    step: -3,
                    u_px: 10.5,
                    v_px: 20.0,
                },
                CloudPoint {
                    xyz: [0.125, 2.0, 0.75],
                    intensity: 7.5,
                    step: 12,
                    u_px: 1.25,
                    v_px: 1023.0,
                },
            ],
        }
    }

    #[test]
    fn binary_ply_bytes_are_the_specified_records() {
        let bytes = cloud().to_ply_bytes(Encoding::Binary);
        let text = String::from_utf8_lossy(&bytes);
        let header_end = text.find("end_header\n").unwrap() + "end_header\n".len();
        let body = &bytes[header_end..];
        assert_eq!(body.len(), 2 * 28);
        // 0.5f32 = 0x3F000000 little-endian; step −3 = 0xFFFFFFFD.
        assert_eq!(&body[0..4], &[0x00, 0x00, 0x00, 0x3F]);
        assert_eq!(&body[16..20], &[0xFD, 0xFF, 0xFF, 0xFF]);
        assert!(text.starts_with("ply\nformat binary_little_endian 1.0\n"));
        assert!(text.contains("element vertex 2\n"));
    }

    #[test]
    fn ply_round_trips_both_encodings_and_pcd_header_counts() {
        let dir = std::env::temp_dir().join(format!("seagrasp-cloud-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for enc in [Encoding::Ascii, Encoding::Binary] {
            let p = dir.join(format!("c-{enc:?}.ply"));
            cloud().save(&p, enc).unwrap();
            assert_eq!(PointCloud::load_ply(&p).unwrap(), cloud());
        }
        let pcd = String::from_utf8(cloud().to_pcd_bytes(Encoding::Ascii)).unwrap();
        assert!(
            pcd.contains("POINTS 2\nDATA ascii\n0.5 -0.25 1 100 -3 10.5 20\n"),
            "{pcd}"
        );
        assert!(cloud().save(&dir.join("x.xyz"), Encoding::Ascii).is_err());
        std::fs::remove_dir_all(&dir).ok();
    }
}
