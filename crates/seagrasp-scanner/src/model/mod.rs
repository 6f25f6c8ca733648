//! The ray model of the scanner (paper 2, §3.1, Fig. 3).
//!
//! The model consists of
//! 1. the laser pose `{C}t{L} = [tx ty tz tφ tθ tψ]` ([`ScannerModel::camera_from_laser`]); the
//!    laser emits a fan of rays `r_{α,0}` at angle `α` about the `z` axis of `{L}`, in its
//!    `x`–`y` plane, `α ∈ [−aperture/2, aperture/2]`, `α = 0` along `x_L`;
//! 2. the mirror–galvanometer `Π = {ρ, δ, {C}t{M}}` ([`MirrorGalvo`]): at step `s` the mirror
//!    plane is rotated by `θ = s ρ` about the `x` axis of `{M}`, and lies at distance `δ` from
//!    that axis: `n(s) · p = δ` in `{M}` with `n(s) = R_x(s ρ) e_z`;
//! 3. the laser viewport `Ω_L = {π_L, t_L}` and 5. the camera viewport `Ω_C = {π_C, t_C}`
//!    ([`Viewport`]): a central plane and a thickness, whose two interfaces `π_{·,0}` (air side)
//!    and `π_{·,1}` (water side) lie at `∓t/2` from the central plane;
//! 4. the camera: pinhole `{fx, fy, cx, cy}` and Brown–Conrady `{k1, k2, k3, p1, p2}`.
//!
//! A laser ray is reflected on the mirror (`r_{α,1}`) and refracted on `π_{L,0}` (`r_{α,2}`) and
//! `π_{L,1}` (`r_{α,3}`, in water). A pixel's ray `r_{u,0}` is refracted on `π_{C,0}` (`r_{u,1}`)
//! and `π_{C,1}` (`r_{u,2}`, in water).

//!
//! Files: [`params`] the serialisable parameter set (`ScannerModel`, TOML, validation),
//! [`trace`] the validated `Scanner` that traces laser and pixel rays and forward-projects
//! water points, [`steps`] the mirror step ranges of a scan.

pub mod params;
pub mod steps;
pub mod trace;

pub use params::*;
pub use steps::*;
pub use trace::*;

#[cfg(test)]
mod tests;
