#![doc = include_str!("../README.md")]
#![no_std]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod actuator;
pub mod algorithm;
mod data;
pub mod friction;
pub mod model;
pub mod presets;
pub mod scalar;
pub mod spatial;

pub use actuator::{Actuator, Carrier, RotorElement};
pub use data::Data;
pub use friction::{CoulombModel, Friction};
pub use model::{Model, ModelError, Part, RobotSpec};
pub use scalar::Real;
