#![doc = include_str!("../README.md")]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod cli;
pub mod convert;
pub mod error;
pub mod hw;
pub mod plant;
pub mod plot;
pub mod presets;
pub mod robot_file;
pub mod scenario;
pub mod sim;
pub mod tools;
pub mod traj;
pub mod urdf;
pub mod write;

pub use error::FileError;
