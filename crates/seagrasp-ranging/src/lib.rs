//! # seagrasp-ranging
//!
//! Size and distance of an object of unknown size from a monocular camera on an arm: bounding
//! boxes from a detector, camera poses from the arm's kinematics. Two estimators:
//!
//! * [`PaperEstimator`]: paper 1 (*Autonomous Grasping Using Novel Distance Estimator*), §IV,
//!   Eqs. (1)–(13), as written (with its known slips fixed, below);
//! * [`SeagraspEstimator`]: a robust maximum-likelihood fit over the full 3-D camera poses, with
//!   a standard deviation for every estimate, and [`cramer_rao_bound`] for the same model.
//!
//! Both have an incremental API (push a sample at each stop of the arm, estimate after each;
//! the [`RangeEstimator`] trait) and a batch function ([`paper_estimate`],
//! [`seagrasp_estimate`]) that gives the same result on the same samples.
//!
//! ## Conventions
//!
//! A [`Sample`] is the camera pose `base_from_camera` ([`seagrasp_geometry::Pose`], the arm's
//! base frame) in the axes of paper 1's Table II **frame 8**: x along the optical axis, y along
//! increasing image column u, z along increasing image row v; the object's bounding box
//! [`BoxPx`] `(u, v, w, h)` (centre and size, pixels) in an **undistorted** pinhole image
//! (use [`undistort_box`] for boxes detected in the raw image); and a time `t_s`. Samples are
//! processed in time order; "the latest sample" is the last one.
//!
//! With pinhole intrinsics `fx, fy, cx, cy` (from [`seagrasp_geometry::CameraModel`]), a point
//! `(X, Y, Z)` of camera frame 8 projects to `u = cx + fx·Y/X`, `v = cy + fy·Z/X`, and an object
//! of width W (along y) and height H (along z) facing the camera at depth X gives a box of
//! `w = fx·W/X`, `h = fy·H/X` pixels: paper 1's Eq. (1) `x = fx·W/w = fy·H/h`. "Distance" is
//! always this depth X along the optical axis, the paper's x.
//!
//! ## Paper 1's estimator (§IV)
//!
//! Two samples i, j at depths `x_i`, `x_j` give, by Eq. (1), `Δx_ij = x_j − x_i =
//! fW·(1/w_j − 1/w_i)` (Eq. (2)), so with Δx_ij known from the kinematics
//! `Ŵ_ij = w_i·w_j·Δx_ij / (f·(w_i − w_j))` (Eq. (4)), and the same with the heights for Ĥ_ij
//! (Eq. (5); the paper's text repeats the widths there, a slip: we use h and `f = fy`).
//!
//! **Sign convention of Δx.** The paper measures Δx_ij as the translation of the manipulator.
//! We take the displacement between the two camera positions along the optical axis `a_i` of
//! the earlier sample i: `Δx_ij = −(p_j − p_i)·a_i`, so moving towards the object decreases x
//! (Δx < 0 while the box grows, which makes Ŵ_ij positive).
//!
//! **Means, Eqs. (6)–(8).** The paper writes `Ŵ = (1/n_c) Σ_i Σ_{j≠i} Ŵ_ij` with
//! `n_c = (n_s² − n_s)/2` the number of *unordered* pairs; the double sum visits every unordered
//! pair twice, so taken literally it doubles the size. We implement the intended mean over the
//! n_c unordered pairs {i < j}. Pairs without axial motion or without a size change (which
//! would divide by zero) are skipped and counted ([`PaperEstimate::pairs_used`]).
//!
//! **Distance, Eq. (9):** `x = (Ŵ·fx/w + Ĥ·fy/h)/2` with the box of the sample asked for.
//!
//! **Lateral offsets, Eqs. (10)–(13).** The paper writes `y = x·(px_y − px_y0)·dy` with
//! `dy = 2x·tan(FOV_y/2)/PX_y` "the physical size of a pixel". For a pinhole,
//! `tan(FOV_y/2) = (PX_y/2)/fx`, so `dy = x/fx`: the metric size of a pixel *at depth x*, which
//! already contains x. Eq. (10) then multiplies by x a second time and gives metres squared. The
//! consistent reading is either "dy = x/fx with no extra x" or "x·dy with dy = 1/fx, the
//! angular pixel size": both are
//!
//! ```text
//! y = x·(u − cx)/fx,    z = x·(v − cy)/fy,
//! ```
//!
//! which is exactly the inverse of the projection above (the principal point `cx, cy` replaces
//! the paper's image centre `PX/2`). The object's base-frame position is
//! `base_from_camera · (x, y, z)` (Eq. (16)).
//!
//! The paper's estimator assumes the camera moves along its optical axis without rotating
//! (Δx of the earlier sample's axis is then exactly the change of depth); everything else
//! (lateral motion, the centring rotations of the approach) is ignored or becomes error.
//!
//! ## seagrasp's estimator
//!
//! [`SeagraspEstimator`] fits the five unknowns θ = (P, W, H) (centre in the base frame, width,
//! height) to all four numbers of every box, using each sample's full 3-D pose `(R_k, p_k)`:
//! with `(X, Y, Z) = R_kᵀ(P − p_k)`, the residuals are `u − (cx + fx·Y/X)`, `v − (cy + fy·Z/X)`,
//! `w − fx·W/X`, `h − fy·H/X`, each divided by its σ ([`NoiseModel`]). Steps:
//!
//! 1. **Observability.** At least two camera positions (else no scale); rays through the box
//!    centres not all parallel (triangulation) *or* a size change (the paper's cue). Either cue
//!    alone suffices, so pure lateral motion works too.
//! 2. **Linear start.** Multiplying by the depth X makes every residual linear in θ (e.g.
//!    `w·X − fx·W`, i.e. 1/w is linear in the displacement along the axis); a weighted linear
//!    least-squares solve, reweighted once with its own depths, needs no initial guess.
//! 3. **Robust start (MSAC).** The same linear solve on every pair of samples (or on
//!    [`SeagraspConfig::max_hypotheses`] seeded random pairs) gives hypotheses; the one that
//!    explains most samples (sum of per-sample χ² truncated at the outlier threshold) wins.
//! 4. **Levenberg–Marquardt** on the inliers, re-classifying every sample by its χ² (4 degrees
//!    of freedom; default threshold the 99.9 % quantile) until the inlier set is stable. A box
//!    inflated by the detector (paper 1, §VI–VII: the motion-capture marker merging into the
//!    fish's box, 10–40 % too wide) has a χ² in the hundreds and is dropped whole.
//! 5. **Uncertainty.** `Σ = s²·(JᵀΣ_z⁻¹J)⁻¹` at the optimum, `s² = χ²/(4·n_inliers − 5)`;
//!    standard deviations of W, H, the centre (base and latest camera frame) and the distance
//!    along the latest optical axis are propagated from it.
//!
//! **Why it is better.** The paper's estimator (a) uses only the displacement along one axis and
//! ignores rotation and lateral motion, which biases it on a real approach that re-centres the
//! object; (b) ignores the box centres entirely; (c) weights all pairs equally, although a pair
//! 8 cm apart has a tiny `w_i − w_j` and an estimate ten times noisier than a pair 40 cm apart,
//! and averages ratios of noisy numbers (biased); (d) lets one bad box corrupt every pair it is
//! in (§VII). The fit here is the maximum-likelihood estimator of the same measurement model:
//! it uses all 3-D poses, lateral motion and centring (triangulation), weights by the noise
//! model, rejects inflated boxes and reports calibrated uncertainties that approach the
//! Cramér–Rao bound (see the Monte Carlo test).
//!
//! Model limits (both estimators, facing-camera model): the object is fixed and its apparent
//! width and height are `fx·W/X`, `fy·H/X` in every view, i.e. it is seen roughly face-on with
//! the camera's roll kept; a strongly oblique view of a long object changes its box more than
//! the model says.
//!
//! ### Objects lying on the floor: [`ObjectModel::OnPlane`]
//!
//! A fish on the seabed seen from above at an angle is not a rectangle facing the camera: its
//! near end is closer than its far end, so its box grows faster than 1/X as the camera
//! approaches, and the box centre sits on the near side of the object's centre. Fitted with the
//! facing-camera model such boxes give distances biased short (by 10 mm on average in case study
//! 1, up to 40 mm in single trials). With [`SeagraspConfig::object_model`] =
//! [`ObjectModel::OnPlane`] the estimator fits, after the facing-camera steps above, a flat
//! ellipse on a plane of known normal: centre, both axis lengths and heading (six unknowns),
//! with every box predicted *exactly* as the bounding box of the ellipse's image, from its dual
//! conic (the module docs of `plane.rs`; [`predict_box_on_plane`]). Several starting headings
//! avoid the local minima in the heading; outliers are re-classified under the plane model.
//! Its [`Footprint`] (length, width, long axis) comes with the estimate, and
//! [`cramer_rao_bound_on_plane`] is its bound. The grasp mission uses it with the base's z axis
//! as the normal.
//!
//! This crate never prints; degenerate input gives a [`RangingError`], never a NaN.
//!
//! ## Example
//!
//! ```
//! use seagrasp_geometry::{CameraModel, Point3, Pose};
//! use seagrasp_ranging::{
//!     predict_box, ObjectParams, PaperConfig, PaperEstimator, Sample, SeagraspConfig,
//!     SeagraspEstimator,
//! };
//!
//! let camera = CameraModel::from_hfov(640, 480, 1.1)?;
//! let fish = ObjectParams {
//!     center_base_m: Point3::new(1.0, 0.05, -0.02),
//!     width_m: 0.25,
//!     height_m: 0.1,
//! };
//! let mut paper = PaperEstimator::new(&camera, PaperConfig::default())?;
//! let mut ours = SeagraspEstimator::new(&camera, SeagraspConfig::default())?;
//! for k in 0..4 {
//!     // The camera looks along base x and stops every 0.1 m on its way towards the fish.
//!     let pose = Pose::translation(0.1 * k as f64, 0.0, 0.0);
//!     let sample = Sample::new(k as f64, pose, predict_box(&camera, &pose, &fish)?);
//!     paper.push(sample)?;
//!     ours.push(sample)?;
//! }
//! let e = ours.estimate()?;
//! assert!((e.distance_m.value - 0.7).abs() < 1e-9);
//! assert!((e.width_m.value - 0.25).abs() < 1e-9 && e.n_inliers == 4);
//! assert!((paper.estimate()?.distance_m - 0.7).abs() < 1e-9);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![warn(missing_docs)]

mod crb;
mod error;
mod model;
mod paper;
mod plane;
mod samples;
mod seagrasp;
mod types;

pub use crb::{
    cramer_rao_bound, cramer_rao_bound_on_plane, predict_box_on_plane, Bounds, PlaneObject,
};
pub use error::RangingError;
pub use model::{predict_box, NoiseModel, ObjectParams};
pub use paper::{
    paper_estimate, paper_estimate_for_sample, PaperConfig, PaperEstimate, PaperEstimator,
};
pub use samples::SampleBuffer;
pub use seagrasp::{
    seagrasp_estimate, Footprint, Measured, ObjectModel, SeagraspConfig, SeagraspEstimate,
    SeagraspEstimator, CHI2_4DOF_999,
};
pub use types::{undistort_box, BoxCheck, BoxPx, Sample};

use seagrasp_geometry::Point3;
use serde::{Deserialize, Serialize};

/// The part of an estimate every estimator provides.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ObjectEstimate {
    /// Object width, metres.
    pub width_m: f64,
    /// Object height, metres.
    pub height_m: f64,
    /// Distance along the optical axis of the latest sample, metres.
    pub distance_m: f64,
    /// Object centre in the arm's base frame, metres.
    pub position_base_m: Point3,
    /// Standard deviations of `position_base_m` per base axis, metres, where the estimator
    /// propagates its covariance (seagrasp's does; the paper's Eqs. (1)–(9) give none).
    pub position_std_m: Option<[f64; 3]>,
    /// Length and width of the object's footprint on the floor, metres, where the estimator
    /// fits one (seagrasp's `Footprint` under the on-plane model).
    pub footprint_m: Option<[f64; 2]>,
}

/// An incremental size and distance estimator, as the mission uses it: push a sample at every
/// stop of the arm and ask for an estimate after each.
pub trait RangeEstimator {
    /// Adds a sample; on error the estimator is unchanged.
    ///
    /// # Errors
    /// [`RangingError::InvalidSample`] or [`RangingError::TimeNotIncreasing`].
    fn push(&mut self, sample: Sample) -> Result<(), RangingError>;

    /// The samples pushed so far.
    fn samples(&self) -> &[Sample];

    /// The current estimate from all samples.
    ///
    /// # Errors
    /// The estimator's errors for degenerate input.
    fn object_estimate(&self) -> Result<ObjectEstimate, RangingError>;

    /// Forgets every sample (for a fresh look at an object that may have moved).
    fn clear(&mut self);
}
