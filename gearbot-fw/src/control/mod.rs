//! The controller: control laws, the per-period step, reactions to faults.

mod commissioning;
mod controller;
mod modes;
mod stop;

pub use commissioning::{
    dry_friction_bound, Commissioned, Commissioning, CommissioningConfig, CommissioningError,
    Polarity, PolarityCheck, PowerUp, Progress, Refusal, Stage, POWER_UP_SETTLE,
};
pub use controller::{
    CommandError, ConfigError, Controller, ControllerConfig, MoveError, SafetyState, StepStatus,
    DEFAULT_FRICTION_SPEED_SCALE, TIMER_PERIOD_TOLERANCE,
};
pub use modes::{ComputedTorqueGains, ControlMode, PdGains};
