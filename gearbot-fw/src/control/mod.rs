//! The controller: control laws, the per-period step, reactions to faults.

mod commissioning;
mod controller;
mod modes;
mod probe;
mod stop;

pub use commissioning::{CommissioningError, Polarity, PolarityCheck};
pub use controller::{
    CommandError, ConfigError, Controller, ControllerConfig, MoveError, SafetyState, StepStatus,
    DEFAULT_FRICTION_SPEED_SCALE, DEFAULT_QUEUE, DEFAULT_TELEMETRY,
};
pub use modes::{ComputedTorqueGains, ControlMode, PdGains};
pub use probe::{NoProbe, Stage, StepProbe};
