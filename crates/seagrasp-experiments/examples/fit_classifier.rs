//! Fits the classical detector's classifier weights ([`ClassifierWeights`]) on seeded
//! rendered views and prints them as Rust: the provenance of `ClassifierWeights::default()`.
//!
//! ```sh
//! cargo run --release -p seagrasp-experiments --example fit_classifier
//! ```
//!
//! Training views (seeds 1000+, 240 object views and 80 empty-pool views) are disjoint from
//! the test suite's views. Each component the detector's pixel stage finds is labelled by the
//! simulator's ground truth: fish or skeleton if its box overlaps the object's (with or
//! without the marker) with IoU ≥ 0.5, clutter otherwise (a lone marker, fragments, floor
//! artefacts). A multinomial logistic regression (clutter's logit fixed at 0, L2 penalty) is
//! fitted by gradient descent on standardised features and mapped back to raw features.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use seagrasp_experiments::detection as common;

use seagrasp_vision::detector::{ClassifierWeights, FEATURE_LEN};
use seagrasp_vision::{Class, ClassicalDetector, Detector};

fn main() {
    let mut det = ClassicalDetector::default();
    let mut xs: Vec<[f64; FEATURE_LEN]> = Vec::new();
    let mut ys: Vec<usize> = Vec::new();
    let mut views = common::object_views(1000, 240);
    views.extend(common::empty_views(1001, 80));
    for view in &views {
        let img = view.render();
        // The classifier's output is irrelevant here: only the candidates are used.
        if det.detect(&img).is_err() {
            continue;
        }
        let gt = view.ground_truth();
        for c in det.candidates() {
            let label = match (view.class, gt) {
                (Some(class), Some(gt))
                    if c.bbox
                        .iou(&gt.object)
                        .max(c.bbox.iou(&gt.object_and_marker))
                        >= 0.5 =>
                {
                    if class == Class::Fish {
                        0
                    } else {
                        1
                    }
                }
                _ => 2,
            };
            xs.push(c.features.vector());
            ys.push(label);
        }
    }
    let counts = [0, 1, 2].map(|k| ys.iter().filter(|&&y| y == k).count());
    eprintln!(
        "samples: fish {}, skeleton {}, clutter {}",
        counts[0], counts[1], counts[2]
    );
    // Standardise features 1.. (0 is the bias).
    let n = xs.len() as f64;
    let mut mean = [0.0; FEATURE_LEN];
    let mut sd = [1.0; FEATURE_LEN];
    for j in 1..FEATURE_LEN {
        mean[j] = xs.iter().map(|x| x[j]).sum::<f64>() / n;
        sd[j] = (xs.iter().map(|x| (x[j] - mean[j]).powi(2)).sum::<f64>() / n)
            .sqrt()
            .max(1e-6);
    }
    let z: Vec<[f64; FEATURE_LEN]> = xs
        .iter()
        .map(|x| {
            let mut o = *x;
            for j in 1..FEATURE_LEN {
                o[j] = (x[j] - mean[j]) / sd[j];
            }
            o
        })
        .collect();
    // Class weights balance the classes.
    let cw = counts.map(|c| n / (3.0 * c.max(1) as f64));
    let mut w = [[0.0f64; FEATURE_LEN]; 2];
    let lambda = 1e-2;
    let lr = 0.5;
    for _ in 0..20000 {
        let mut g = [[0.0f64; FEATURE_LEN]; 2];
        for (x, &y) in z.iter().zip(&ys) {
            let l = [0, 1].map(|k| w[k].iter().zip(x).map(|(a, b)| a * b).sum::<f64>());
            let m = l[0].max(l[1]).max(0.0);
            let e = [(l[0] - m).exp(), (l[1] - m).exp(), (-m).exp()];
            let s = e[0] + e[1] + e[2];
            for k in 0..2 {
                let p = e[k] / s;
                let t = if y == k { 1.0 } else { 0.0 };
                for j in 0..FEATURE_LEN {
                    g[k][j] += cw[y] * (p - t) * x[j] / n;
                }
            }
        }
        for k in 0..2 {
            for j in 0..FEATURE_LEN {
                let reg = if j == 0 { 0.0 } else { lambda * w[k][j] };
                w[k][j] -= lr * (g[k][j] + reg);
            }
        }
    }
    // Back to raw features: w·z = w0 + Σ w_j (x_j − m_j)/s_j.
    let raw = w.map(|wk| {
        let mut r = [0.0; FEATURE_LEN];
        r[0] = wk[0];
        for j in 1..FEATURE_LEN {
            r[j] = wk[j] / sd[j];
            r[0] -= wk[j] * mean[j] / sd[j];
        }
        r
    });
    let weights = ClassifierWeights {
        fish: raw[0],
        skeleton: raw[1],
    };
    // Training accuracy.
    let mut confusion = [[0usize; 3]; 3];
    for (x, &y) in xs.iter().zip(&ys) {
        let f = seagrasp_vision::detector::ComponentFeatures {
            area_px: 0,
            blue_fraction: x[1],
            solidity: x[2],
            thickness: x[3],
            elongation: x[4].exp(),
            mean_blue: x[5],
            mean_bright: x[6],
            extent: x[7],
        };
        let p = f.probabilities(&weights);
        let k = (0..3).max_by(|&a, &b| p[a].total_cmp(&p[b])).unwrap_or(2);
        confusion[y][k] += 1;
    }
    eprintln!("confusion (rows truth fish/skeleton/clutter, columns predicted): {confusion:?}");
    let fmt = |r: &[f64; FEATURE_LEN]| {
        r.iter()
            .map(|v| format!("{v:.3}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    println!("fish: [{}],", fmt(&weights.fish));
    println!("skeleton: [{}],", fmt(&weights.skeleton));
}
