//! The board's robot, generated at build time from `boards/stm32f4/robot.toml`
//! by `build.rs` (gearbot-robot's codegen, the reader host-sim uses): the
//! model flashed is the model `host-sim` simulates for that file.
// `spec::<T>()` and `SPEC_F64` are for host-side users of the module.
#![allow(dead_code)]

// The generated code names `gearbot_core`: gearbot-fw's re-export, so the
// board needs no gearbot-core dependency of its own.
use gearbot_fw::gearbot_core;

include!(concat!(env!("OUT_DIR"), "/robot.rs"));

// The board's move and inverse kinematics are the planar two-link arm's.
const _: () = assert!(
    N == 2,
    "boards/stm32f4 drives a 2-joint arm: robot.toml must have 2 joints"
);
