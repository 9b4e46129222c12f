#![doc = include_str!("../README.md")]
#![no_std]
#![forbid(unsafe_code)]
#![deny(missing_docs)]
// `!(x <= limit)` is deliberate: it is true for NaN, so a NaN measurement or
// limit trips a check instead of silently passing it.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod control;
pub mod drivers;
pub mod hal;
pub mod ik;
pub mod sensing;
pub mod supervisor;
pub mod telemetry;
pub mod trajectory;

pub use control::{ControlMode, Controller, ControllerConfig, SafetyState, StepStatus};
pub use hal::{Counter, JointActuator, JointSensor, JointState, MotorEncoder};
