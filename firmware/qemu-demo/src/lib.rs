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

/// The demo's two presets, built at build time and kept in flash.
pub mod presets_in_flash {
    include!(concat!(env!("OUT_DIR"), "/presets_in_flash.rs"));
}

/// The demo's controllers: each borrows its model from flash
/// ([`presets_in_flash`]), as a board borrows its `robot::MODEL`.
pub type DemoController<const N: usize> = gearbot_fw::control::FlashModelController<N>;
