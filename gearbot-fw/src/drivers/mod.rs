//! Drivers for real actuator hardware, over embedded-hal 1.0 and the
//! traits of [`crate::hal`].

pub mod as5047p;
pub mod motor;
pub mod quadrature;

pub use as5047p::{As5047p, As5047pError};
pub use motor::{DriveCommand, MotorConfig, MotorConfigError, MotorDriver, MotorError};
pub use quadrature::{QuadratureEncoder, QuadratureError};
