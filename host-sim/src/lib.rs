#![doc = include_str!("../README.md")]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod error;
pub mod plant;
pub mod presets;
pub mod robot_file;
pub mod traj;
pub mod urdf;
pub mod write;

pub use error::FileError;
