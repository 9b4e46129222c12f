//! `f64` → `f32` conversion of a robot spec: the firmware runs the `f32`
//! instantiation of the same model the `f64` plant simulates.

use gearbot_core::model::Payload;
use gearbot_core::RobotSpec;

/// The spec with every number rounded to `f32`.
pub fn spec_f32<const N: usize>(s: &RobotSpec<f64, N>) -> RobotSpec<f32, N> {
    s.cast()
}

/// A payload rounded to `f32`.
pub fn payload_f32(p: Payload<f64>) -> Payload<f32> {
    p.cast()
}
