//! The controller: control laws, the per-period step, reactions to faults.

mod commissioning;
mod controller;
mod estimator;
mod modes;
mod rls;
mod stop;

pub use commissioning::{CommissioningError, Polarity, PolarityCheck};
pub use controller::{
    CommandError, ConfigError, Controller, ControllerConfig, MoveError, SafetyState, StepStatus,
    DEFAULT_FRICTION_SPEED_SCALE,
};
pub use estimator::{
    OnlineConfig, OnlineConfigError, OnlineEstimate, OnlineEstimator, OnlineMode, OnlineStatus,
    ParameterScale,
};
pub use modes::{ComputedTorqueGains, ControlMode, PdGains};
pub use rls::{Rls, RowOutcome};
