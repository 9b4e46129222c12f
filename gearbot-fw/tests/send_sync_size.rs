//! `Send`/`Sync` of every public type a firmware stores (compile-time: the
//! test does not build if one loses it), and their sizes.
//!
//! The sizes table of the crate docs (*Storing the controller*) comes from
//! `cargo test -p gearbot-fw --release --test send_sync_size -- --nocapture`
//! on a 64-bit host; the test also holds the host numbers to that table, so
//! the table cannot silently go stale. The Cortex-M figures are in
//! `ci/expected/qemu-icount.txt` (`ram … controller_bytes`, measured by
//! `scripts/target.sh qemu`).

use core::convert::Infallible;
use core::mem::size_of;
use gearbot_fw::control::PolarityCheck;
use gearbot_fw::drivers::{
    As5047p, Braked, FaultInput, MotorConfig, MotorDriver, MotorElectrical, QuadratureEncoder,
};
use gearbot_fw::hal::Counter;
use gearbot_fw::joints::{Either, SensorReading};
use gearbot_fw::sensing::{
    JointEncoder, JointEncoderConfig, ModelObservers, MultiTurn, TrackingObserver,
};
use gearbot_fw::supervisor::Supervisor;
use gearbot_fw::telemetry::Telemetry;
use gearbot_fw::trajectory::SegmentQueue;
use gearbot_fw::{Computed, Controller, ControllerConfig, FlashModelController, StepStatus};

fn assert_send<T: Send>() {}
fn assert_sync<T: Sync>() {}
fn assert_send_sync<T: Send + Sync>() {
    assert_send::<T>();
    assert_sync::<T>();
}

/// Zero-sized stand-ins for a HAL's peripherals (`Send + Sync`, like the
/// owned peripheral types of stm32f4xx-hal or embassy).
struct Spi;
impl embedded_hal::spi::ErrorType for Spi {
    type Error = Infallible;
}
impl embedded_hal::spi::SpiDevice<u16> for Spi {
    fn transaction(
        &mut self,
        _: &mut [embedded_hal::spi::Operation<'_, u16>],
    ) -> Result<(), Infallible> {
        Ok(())
    }
}
struct Delay;
impl embedded_hal::delay::DelayNs for Delay {
    fn delay_ns(&mut self, _: u32) {}
}
struct Timer;
impl Counter for Timer {
    type Error = Infallible;
    const BITS: u32 = 16;
    fn count(&mut self) -> Result<u32, Infallible> {
        Ok(0)
    }
}
struct Pwm;
impl embedded_hal::pwm::ErrorType for Pwm {
    type Error = Infallible;
}
impl embedded_hal::pwm::SetDutyCycle for Pwm {
    fn max_duty_cycle(&self) -> u16 {
        1
    }
    fn set_duty_cycle(&mut self, _: u16) -> Result<(), Infallible> {
        Ok(())
    }
}
struct Pin;
impl embedded_hal::digital::ErrorType for Pin {
    type Error = Infallible;
}
impl embedded_hal::digital::OutputPin for Pin {
    fn set_low(&mut self) -> Result<(), Infallible> {
        Ok(())
    }
    fn set_high(&mut self) -> Result<(), Infallible> {
        Ok(())
    }
}
impl embedded_hal::digital::InputPin for Pin {
    fn is_high(&mut self) -> Result<bool, Infallible> {
        Ok(true)
    }
    fn is_low(&mut self) -> Result<bool, Infallible> {
        Ok(false)
    }
}

type Abs = JointEncoder<As5047p<Spi, Delay>>;
type Quad = JointEncoder<QuadratureEncoder<Timer>>;
type Drive = MotorDriver<Pwm, Pin, Pin>;

#[test]
fn stored_types_are_send_and_sync() {
    // Plain data: Send + Sync whatever the board.
    assert_send_sync::<Controller<2>>();
    assert_send_sync::<FlashModelController<6>>();
    assert_send_sync::<Controller<6, 16, 64>>();
    assert_send_sync::<ControllerConfig<6>>();
    assert_send_sync::<Supervisor<6>>();
    assert_send_sync::<SegmentQueue<6, 8>>();
    assert_send_sync::<Telemetry<6, 32>>();
    assert_send_sync::<ModelObservers<6>>();
    assert_send_sync::<StepStatus<6>>();
    assert_send_sync::<Computed<6>>();
    assert_send_sync::<SensorReading>();
    assert_send_sync::<MotorConfig>();
    assert_send_sync::<MotorElectrical>();
    assert_send_sync::<JointEncoderConfig>();
    assert_send_sync::<TrackingObserver>();
    assert_send_sync::<MultiTurn>();
    assert_send_sync::<PolarityCheck>();
    // Drivers: Send (Sync) exactly when the peripherals they own are.
    assert_send_sync::<Abs>();
    assert_send_sync::<Quad>();
    assert_send_sync::<Drive>();
    assert_send_sync::<Braked<Drive, Pin>>();
    assert_send_sync::<FaultInput<Drive, Pin>>();
    assert_send_sync::<Either<Abs, Quad>>();
    assert_send_sync::<(Abs, Quad, Abs)>();
    assert_send_sync::<[Drive; 6]>();
}

/// The host (64-bit) sizes the crate docs' table gives, bytes.
const TABLE: &[(&str, usize, usize)] = &[
    // (type, planar 2R / per joint, PUMA 560 N = 6)
    ("Controller<N> (Q = 8, L = 4)", 3144, 8008),
    ("FlashModelController<N> (Q = 8, L = 4)", 1928, 4496),
    ("ControllerConfig<N>", 1480, 4080),
    ("StepStatus<N>", 32, 64),
    ("Computed<N>", 28, 44),
    ("[SensorReading; N]", 48, 144),
];
const DRIVERS: &[(&str, usize)] = &[
    ("JointEncoder<As5047p<S, D>> (+ S, D)", 136),
    ("JointEncoder<QuadratureEncoder<C>> (+ C)", 128),
    ("MotorDriver<P, D, E> (+ P, D, E)", 128),
    ("MotorConfig", 36),
];

#[test]
fn sizes() {
    let measured: Vec<(&str, usize, usize)> = vec![
        (
            TABLE[0].0,
            size_of::<Controller<2>>(),
            size_of::<Controller<6>>(),
        ),
        (
            TABLE[1].0,
            size_of::<FlashModelController<2>>(),
            size_of::<FlashModelController<6>>(),
        ),
        (
            TABLE[2].0,
            size_of::<ControllerConfig<2>>(),
            size_of::<ControllerConfig<6>>(),
        ),
        (
            TABLE[3].0,
            size_of::<StepStatus<2>>(),
            size_of::<StepStatus<6>>(),
        ),
        (
            TABLE[4].0,
            size_of::<Computed<2>>(),
            size_of::<Computed<6>>(),
        ),
        (
            TABLE[5].0,
            size_of::<[SensorReading; 2]>(),
            size_of::<[SensorReading; 6]>(),
        ),
    ];
    let drivers = [
        size_of::<Abs>(),
        size_of::<Quad>(),
        size_of::<Drive>(),
        size_of::<MotorConfig>(),
    ];
    println!("| type | N = 2 | N = 6 |\n|---|---|---|");
    for (name, two, six) in &measured {
        println!("| `{name}` | {two} | {six} |");
    }
    println!("| type | bytes |\n|---|---|");
    for ((name, _), size) in DRIVERS.iter().zip(drivers) {
        println!("| `{name}` | {size} |");
    }
    if cfg!(target_pointer_width = "64") {
        assert_eq!(&measured[..], TABLE, "update the crate docs' table");
        let expected: Vec<usize> = DRIVERS.iter().map(|d| d.1).collect();
        assert_eq!(&drivers[..], &expected[..], "update the crate docs' table");
    }
}

/// `ram_parts` names every part of a controller: the parts add up to its
/// `size_of` (the last, `joints`, is the rest: the step's own state and the
/// padding), for each storage and joint count a board uses.
#[test]
fn the_ram_parts_add_up_to_the_controller() {
    fn check(what: &str, parts: [(&str, usize); 9], size: usize) {
        let sum: usize = parts.iter().map(|p| p.1).sum();
        assert_eq!(sum, size, "{what}: {parts:?}");
        let (name, joints) = parts[8];
        assert_eq!(name, "joints");
        assert!(joints > 0 && joints < size / 2, "{what}: {parts:?}");
    }
    check(
        "Controller<2>",
        Controller::<2>::ram_parts(),
        size_of::<Controller<2>>(),
    );
    check(
        "Controller<6>",
        Controller::<6>::ram_parts(),
        size_of::<Controller<6>>(),
    );
    check(
        "FlashModelController<6>",
        FlashModelController::<6>::ram_parts(),
        size_of::<FlashModelController<6>>(),
    );
}
