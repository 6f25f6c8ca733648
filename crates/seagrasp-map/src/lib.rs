//! `seagrasp-map`: an occupancy octree with OctoMap's semantics, the world model of paper 2's
//! §5.2 experiment (the arm plans among obstacles the laser scanner discovers while it moves).
//!
//! What "OctoMap's semantics" means here, checked against OctoMap 1.9.7 itself in the tests
//! (`tests/octomap_oracle.rs`, through Debian's `octomap-tools`):
//!
//! - **Keys**: 16 levels, `key = floor(coord / resolution) + 32768` per axis ([`key`]).
//! - **Sensor model**: `f32` log-odds; hit 0.7, miss 0.4, clamping 0.1192 / 0.971, occupied at
//!   ≥ 0.5 by default, all configurable ([`OccupancyParams`]).
//! - **Scan insertion** ([`OccupancyOcTree::insert_point_cloud`]): rays from the sensor origin by
//!   OctoMap's DDA ([`ray::for_each_ray_key`]), free along each ray and occupied at its end, each
//!   voxel updated at most once per scan with occupied winning; beyond the maximum range, free up
//!   to it and no hit.
//! - **Pruning**: eight equal leaf children collapse into their parent; inner nodes hold the
//!   maximum of their children.
//! - **Queries**: occupancy of a point (unknown / free / occupied), ray casting
//!   ([`OccupancyOcTree::cast_ray`]), leaves in a box.
//! - **Files**: `.bt` (maximum-likelihood, 2 bits a child) and `.ot` (full log-odds) that
//!   OctoMap's tools read and write ([`io`]); OctoMap's `.graph` scan files, to feed its tools.
//!
//! Not from OctoMap: the insertion is built for speed (parallel ray traversal into Morton-ordered
//! voxel bricks, one depth-first pass over the tree; see [`scan`]) and the storage is 64 bytes per
//! inner node and nothing per leaf ([`tree`]). [`render`] draws a top view for the CLI; [`synthetic`]
//! makes the seabed-and-pipe benchmark scan.

#![warn(missing_docs)]

pub mod compare;
pub mod io;
pub mod key;
pub mod params;
pub mod ray;
pub mod render;
pub mod scan;
pub mod synthetic;
pub mod tree;

pub use compare::{compare_maps, Agreement};
pub use key::{KeySpace, OcTreeKey, TREE_DEPTH};
pub use params::{logodds, probability, LogOddsParams, OccupancyParams};
pub use ray::RayCast;
pub use scan::ScanUpdate;
pub use tree::{Leaf, Occupancy, OccupancyOcTree};

/// Checks an optional maximum range (`None` = unlimited): positive and finite.
pub(crate) fn check_max_range(max_range_m: Option<f64>) -> Result<(), MapError> {
    match max_range_m {
        Some(r) if !(r.is_finite() && r > 0.0) => Err(MapError::Param {
            field: "max_range_m",
            value: r,
            reason: "must be a positive number of metres (None for unlimited)",
        }),
        _ => Ok(()),
    }
}

/// Errors of the map crate.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MapError {
    /// A parameter out of its range.
    #[error("{field} = {value}: {reason}")]
    Param {
        /// Parameter name.
        field: &'static str,
        /// The value given.
        value: f64,
        /// What the range is.
        reason: &'static str,
    },
    /// A NaN or infinite coordinate.
    #[error("{what} {index} has a non-finite coordinate")]
    NonFinite {
        /// Which input.
        what: &'static str,
        /// Its index (0 for single values).
        index: usize,
    },
    /// A point the tree cannot address.
    #[error("point ({x}, {y}, {z}) m is outside the map (±{half_extent_m} m per axis at this resolution)")]
    OutOfBounds {
        /// x, metres.
        x: f64,
        /// y, metres.
        y: f64,
        /// z, metres.
        z: f64,
        /// Half the edge of the addressable cube, metres.
        half_extent_m: f64,
    },
    /// A query box with min above max.
    #[error("box axis {axis}: min {min} m is above max {max} m")]
    InvertedBox {
        /// Axis index (0 = x).
        axis: usize,
        /// Lower corner coordinate.
        min: f64,
        /// Upper corner coordinate.
        max: f64,
    },
    /// A ray with a zero direction.
    #[error("ray direction is the zero vector")]
    DegenerateRay,
    /// A malformed octree or graph file.
    #[error("{source_name}: {field}: {detail}")]
    Format {
        /// File name (or whatever name the caller gave in-memory bytes).
        source_name: String,
        /// Header field or part of the data.
        field: &'static str,
        /// What is wrong, with the value found.
        detail: String,
    },
    /// An I/O error on a file.
    #[error("{path}: {error}")]
    Io {
        /// The file.
        path: String,
        /// The OS error (shown in the message and chained as the source).
        #[source]
        error: std::io::Error,
    },
    /// Nothing to draw or a picture too large.
    #[error("render: {detail}")]
    Render {
        /// What is wrong.
        detail: String,
    },
}
