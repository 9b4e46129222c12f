//! Shared parts of the Cortex-M4F images: the control-path entry points
//! (what `scripts/target.sh check` inspects), the instruction counter, the
//! stack painter and the simulated plant.
//!
//! Everything here runs on the emulated Cortex-M4F (QEMU `mps2-an386`).
#![no_std]
#![deny(missing_docs)]

pub mod cp;
pub mod icount;
pub mod observer_forms;
pub mod plant;
pub mod rig;
pub mod stack;
