//! The command line's types (clap), one module per command; the commands themselves live in
//! the `*_cmd` modules and return reports ([`crate::output`]).

pub mod arm;
pub mod bench;
pub mod calib;
pub mod demo;
pub mod detect;
pub mod estimate;
pub mod experiment;
pub mod map;
pub mod prism;
pub mod scan;
pub mod sim;
pub mod waypoints;
