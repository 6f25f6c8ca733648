//! Point clouds for seagrasp's manipulation (paper 2, §5.3: the laser scanner's points of an
//! amphora on the floor of a tank, to its pose and a grasp): the steps of PCL's classic
//! object-recognition pipeline, on `nalgebra` points in the world frame, metres.
//!
//! | step | module | after |
//! | --- | --- | --- |
//! | voxel downsampling | [`filter::voxel_downsample`] | PCL `VoxelGrid` (centroid per voxel) |
//! | the arm's self-filter | [`filter::self_filter`] | MoveIt's robot self-filter (padded link capsules) |
//! | normals | [`normals::estimate_normals`] | PCA of the neighbourhood (Hoppe et al. 1992; PCL `NormalEstimation`) |
//! | seabed plane | [`plane::segment_plane`] | MSAC (Torr & Zisserman 2000) + least-squares refit |
//! | objects | [`cluster::euclidean_clusters`] | PCL `EuclideanClusterExtraction` (Rusu 2009, §4.2) |
//! | model | [`model::ModelCloud::from_mesh`] | area-weighted uniform mesh sampling (Osada et al. 2002) |
//! | pose | [`icp::register`] | PCA start over the symmetric alternatives, point-to-plane ICP (Chen & Medioni 1992; Low 2004), covariance (Censi 2007) |
//! | pose over scans | [`tracker::PoseTracker`] | information-filter fusion on the 6-vector, with a χ² gate |
//! | grasp | [`grasp::choose_grasp`], [`grasp::pre_grasp`] | model grasp frames, approach from above (paper 2 §5.3) |
//!
//! Nearest neighbours are `kiddo`'s immutable k-d tree ([`kd::PointIndex`]). Everything random
//! takes a seed. Degenerate input (too few points, collinear points, empty results) is a
//! [`CloudError`], never a panic or a NaN.

pub mod cluster;
pub mod filter;
pub mod grasp;
pub mod icp;
pub mod kd;
pub mod model;
pub mod normals;
pub mod plane;
pub mod tracker;

pub use cluster::euclidean_clusters;
pub use filter::{self_filter, voxel_downsample, Capsule};
pub use grasp::{choose_grasp, neck_grasp_frames, pre_grasp, GraspChoice, GraspConstraints};
pub use icp::{register, IcpConfig, Registration};
pub use model::ModelCloud;
pub use normals::{estimate_normals, Neighbourhood};
pub use plane::{remove_plane, segment_plane, PlaneConfig, PlaneSegmentation};
pub use tracker::{PoseTracker, TrackUpdate, TrackerConfig};

/// A 6×6 covariance of a pose error `(δt, δθ)`: translation (metres) first, then rotation
/// vector (radians).
pub type Matrix6 = nalgebra::Matrix6<f64>;

/// Errors of the point-cloud algorithms.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CloudError {
    /// The input cannot give an answer (too few points, collinear, empty cluster, a pose the
    /// points do not constrain).
    #[error("{what}: {reason}")]
    Degenerate {
        /// The operation.
        what: &'static str,
        /// Why.
        reason: String,
    },
    /// A parameter out of its range.
    #[error("{name} = {value}: {reason}")]
    InvalidParameter {
        /// The parameter.
        name: &'static str,
        /// Its value.
        value: String,
        /// The range it must be in.
        reason: &'static str,
    },
    /// A point or vector with a NaN or infinite coordinate.
    #[error("{what}: input {index} is not finite")]
    NonFinite {
        /// The operation.
        what: &'static str,
        /// Index of the offending input.
        index: usize,
    },
    /// No grasp candidate satisfies the constraints.
    #[error("no grasp: {reason}")]
    NoGrasp {
        /// Why.
        reason: String,
    },
}

/// [`CloudError::NonFinite`] for the first non-finite point.
pub(crate) fn check_finite(what: &'static str, points: &[Point3]) -> Result<(), CloudError> {
    match points
        .iter()
        .position(|p| !p.coords.iter().all(|c| c.is_finite()))
    {
        Some(index) => Err(CloudError::NonFinite { what, index }),
        None => Ok(()),
    }
}

/// [`CloudError::InvalidParameter`] unless `value` is positive and finite.
pub(crate) fn check_positive(name: &'static str, value: f64) -> Result<(), CloudError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(CloudError::InvalidParameter {
            name,
            value: value.to_string(),
            reason: "must be positive and finite",
        })
    }
}

pub use seagrasp_geometry::{Plane, Point3, Pose, Vector3};
