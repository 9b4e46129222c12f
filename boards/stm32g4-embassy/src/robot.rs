//! The board's robot, generated at build time from
//! `boards/stm32g4-embassy/robot.toml` by `build.rs` (gearbot-robot's
//! codegen, the reader host-sim uses): the model flashed is the model
//! `host-sim` simulates for that file.
// `spec::<T>()` and `SPEC_F64` are for host-side users of the module.
#![allow(dead_code)]

// The generated code names `gearbot_core`: gearbot-fw's re-export, so the
// board needs no gearbot-core dependency of its own.
use gearbot_fw::gearbot_core;

include!(concat!(env!("OUT_DIR"), "/robot.rs"));

// The board wires six joints (PWM, encoder, brake per joint).
const _: () = assert!(
    N == 6,
    "boards/stm32g4-embassy drives six joints: robot.toml must have 6 joints"
);
