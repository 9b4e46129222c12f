//! The controller: control laws, the per-period step, reactions to faults.

mod controller;
mod modes;
mod stop;

pub use controller::{
    CommandError, ConfigError, Controller, ControllerConfig, SafetyState, StepStatus,
};
pub use modes::{ComputedTorqueGains, ControlMode, PdGains};
