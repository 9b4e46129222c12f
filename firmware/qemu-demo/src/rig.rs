//! The "hardware" of the emulated board: mock SPI, counter, PWM and pins
//! that the firmware's real drivers (AS5047P, quadrature encoder, motor
//! driver) talk to, wired to the simulated plant through [`Wires`].
//!
//! The plant writes each motor's shaft angle into the wires; the mock
//! encoders turn it into AS5047P frames (14-bit angle, even parity) or a
//! 16-bit quadrature count. The motor driver's duty, direction and enable
//! land in the wires, and [`Motors::joint_torques`] turns them back into
//! joint torque through the same DC-motor equations (current from voltage
//! minus back-EMF), so the firmware runs exactly the code it runs on a
//! board.

use crate::plant::Plant;
use core::cell::Cell;
use core::convert::Infallible;
use core::f32::consts::TAU;
use embedded_hal::digital::{ErrorType as PinErrorType, OutputPin};
use embedded_hal::pwm::{ErrorType as PwmErrorType, SetDutyCycle};
use embedded_hal::spi::{ErrorType as SpiErrorType, Operation, SpiDevice};
use gearbot_core::Model;
use gearbot_fw::control::{Enable, PowerUp, Stage};
use gearbot_fw::drivers::as5047p::{self, As5047p, COUNTS_PER_REV};
use gearbot_fw::drivers::{MotorConfig, MotorDriver, QuadratureEncoder};
use gearbot_fw::hal::{
    Counter, JointActuator, JointSensor, JointState, SensorError, SensorErrorKind,
};
use gearbot_fw::sensing::{JointEncoder, JointEncoderConfig, ObserverConfig, SpeedOutput};

/// Quadrature encoder lines per motor turn (×4 counts).
pub const QUADRATURE_LINES: u32 = 1000;
/// Bias of the absolute encoders' raw angle, counts (so the zero of the
/// magnet is not at the joint's zero).
pub const ABS_BIAS: i32 = 5000;

/// Signals between the plant and the mock peripherals, one per joint.
pub struct Wires<const N: usize> {
    /// Motor shaft angle, rad (motor side).
    pub motor_angle: [Cell<f32>; N],
    /// PWM duty counts, `0 ..= u16::MAX`.
    pub duty: [Cell<u16>; N],
    /// Direction pin (high = forward).
    pub forward: [Cell<bool>; N],
    /// Enable pin.
    pub enabled: [Cell<bool>; N],
}

impl<const N: usize> Wires<N> {
    /// All zero, drives disabled.
    pub fn new() -> Self {
        Self {
            motor_angle: core::array::from_fn(|_| Cell::new(0.0)),
            duty: core::array::from_fn(|_| Cell::new(0)),
            forward: core::array::from_fn(|_| Cell::new(true)),
            enabled: core::array::from_fn(|_| Cell::new(false)),
        }
    }
}

impl<const N: usize> Default for Wires<N> {
    fn default() -> Self {
        Self::new()
    }
}

/// Shaft angle (rad) → accumulated encoder counts at `cpr` counts per turn
/// (i32: ±2³¹ counts is ±1.3e5 turns of a 14-bit encoder, far beyond a demo).
fn counts(angle: f32, cpr: u32) -> i32 {
    libm::roundf(angle / TAU * cpr as f32) as i32
}

/// An AS5047P on SPI: answers each 16-bit command in the next frame, as the
/// chip does.
pub struct MockAs5047pSpi<'w> {
    angle: &'w Cell<f32>,
    reply: u16,
}

impl<'w> MockAs5047pSpi<'w> {
    /// A sensor on the shaft whose angle is `angle`.
    pub fn new(angle: &'w Cell<f32>) -> Self {
        Self { angle, reply: 0 }
    }

    /// The raw 14-bit angle now.
    pub fn raw(&self) -> u32 {
        // COUNTS_PER_REV is a power of two: the mask is the Euclidean remainder.
        (counts(self.angle.get(), COUNTS_PER_REV).wrapping_add(ABS_BIAS) as u32)
            & (COUNTS_PER_REV - 1)
    }

    fn answer(&mut self, command: u16) -> u16 {
        let out = self.reply;
        let data = match command & 0x3FFF {
            as5047p::ANGLECOM => self.raw() as u16,
            // A healthy chip: offset loop ready, AGC mid-scale.
            as5047p::DIAAGC => as5047p::DIAAGC_LF | 0x80,
            _ => 0,
        };
        // Bit 15 makes the parity of the whole frame even.
        self.reply = data | (((data.count_ones() & 1) as u16) << 15);
        out
    }
}

impl SpiErrorType for MockAs5047pSpi<'_> {
    type Error = Infallible;
}

impl SpiDevice<u16> for MockAs5047pSpi<'_> {
    fn transaction(&mut self, operations: &mut [Operation<'_, u16>]) -> Result<(), Infallible> {
        for op in operations.iter_mut() {
            match op {
                Operation::TransferInPlace(words) => {
                    for w in words.iter_mut() {
                        *w = self.answer(*w);
                    }
                }
                Operation::Write(words) => {
                    for w in words.iter() {
                        self.answer(*w);
                    }
                }
                Operation::Read(words) => {
                    for w in words.iter_mut() {
                        *w = self.answer(as5047p::NOP);
                    }
                }
                Operation::Transfer(read, write) => {
                    for k in 0..read.len().max(write.len()) {
                        let r = self.answer(write.get(k).copied().unwrap_or(as5047p::NOP));
                        if let Some(x) = read.get_mut(k) {
                            *x = r;
                        }
                    }
                }
                Operation::DelayNs(_) => {}
            }
        }
        Ok(())
    }
}

/// The AS5047P driver's chip-select delay: the mock chip has no timing, so
/// it does not wait (a board uses a real `DelayNs`).
pub struct QemuDelay;

impl embedded_hal::delay::DelayNs for QemuDelay {
    fn delay_ns(&mut self, _ns: u32) {}
}

/// A 16-bit timer in encoder mode on a quadrature encoder.
pub struct MockQuadratureCounter<'w> {
    angle: &'w Cell<f32>,
}

impl<'w> MockQuadratureCounter<'w> {
    /// A counter on the shaft whose angle is `angle`.
    pub fn new(angle: &'w Cell<f32>) -> Self {
        Self { angle }
    }
}

impl Counter for MockQuadratureCounter<'_> {
    type Error = Infallible;
    const BITS: u32 = 16;
    fn count(&mut self) -> Result<u32, Infallible> {
        Ok((counts(self.angle.get(), 4 * QUADRATURE_LINES) as u32) & 0xFFFF)
    }
}

/// A PWM channel.
pub struct MockPwm<'w>(&'w Cell<u16>);
impl PwmErrorType for MockPwm<'_> {
    type Error = Infallible;
}
impl SetDutyCycle for MockPwm<'_> {
    fn max_duty_cycle(&self) -> u16 {
        u16::MAX
    }
    fn set_duty_cycle(&mut self, duty: u16) -> Result<(), Infallible> {
        self.0.set(duty);
        Ok(())
    }
}

/// A push-pull output pin.
pub struct MockPin<'w>(&'w Cell<bool>);
impl PinErrorType for MockPin<'_> {
    type Error = Infallible;
}
impl OutputPin for MockPin<'_> {
    fn set_low(&mut self) -> Result<(), Infallible> {
        self.0.set(false);
        Ok(())
    }
    fn set_high(&mut self) -> Result<(), Infallible> {
        self.0.set(true);
        Ok(())
    }
}

/// The motor driver as the demo wires it.
pub type Motor<'w> = MotorDriver<MockPwm<'w>, MockPin<'w>, MockPin<'w>>;
/// An AS5047P joint sensor.
pub type AbsSensor<'w> = JointEncoder<As5047p<MockAs5047pSpi<'w>, QemuDelay>>;
/// A quadrature joint sensor.
pub type QuadSensor<'w> = JointEncoder<QuadratureEncoder<MockQuadratureCounter<'w>>>;

/// Either kind of joint sensor, so one array can hold both.
pub enum MixedSensor<'w> {
    /// AS5047P on SPI.
    Absolute(AbsSensor<'w>),
    /// Quadrature counter.
    Quadrature(QuadSensor<'w>),
}

impl JointSensor for MixedSensor<'_> {
    type Error = SensorErrorKind;
    fn read(&mut self) -> Result<JointState, SensorErrorKind> {
        match self {
            MixedSensor::Absolute(s) => s.read().map_err(|e| e.kind()),
            MixedSensor::Quadrature(s) => s.read().map_err(|e| e.kind()),
        }
    }
    fn homed(&self) -> bool {
        match self {
            MixedSensor::Absolute(s) => s.homed(),
            MixedSensor::Quadrature(s) => s.homed(),
        }
    }
    fn resolution(&self) -> Option<f32> {
        match self {
            MixedSensor::Absolute(s) => s.resolution(),
            MixedSensor::Quadrature(s) => s.resolution(),
        }
    }
}

/// Speed observer used by every joint: 300 rad/s, critically damped, the
/// rate output (no lag at constant acceleration).
pub fn observer(period: f32) -> ObserverConfig {
    ObserverConfig {
        bandwidth: 300.0,
        damping: 1.0,
        period,
        output: SpeedOutput::Rate,
    }
}

/// An AS5047P joint sensor on joint `j`, homed so that it reads the
/// plant's current joint angle `q` (absolute within one motor turn, so
/// homing is needed once at power-up).
pub fn abs_sensor<'w, const N: usize>(
    wires: &'w Wires<N>,
    j: usize,
    gear_ratio: f32,
    q: f32,
    period: f32,
) -> Option<AbsSensor<'w>> {
    let spi = MockAs5047pSpi::new(wires.motor_angle.get(j)?);
    let raw = i64::from(spi.raw());
    let true_counts = i64::from(counts(q * gear_ratio, COUNTS_PER_REV));
    JointEncoder::new(
        As5047p::new(spi, QemuDelay),
        JointEncoderConfig {
            counts_per_motor_rev: COUNTS_PER_REV,
            gear_ratio,
            zero_offset: raw - true_counts,
            invert: false,
            observer: observer(period),
        },
    )
    .ok()
    // The zero offset is computed from the plant's true pose above: the
    // emulated arm powers up exactly where it says.
    .map(JointEncoder::assume_referenced_at_power_up_pose_unchecked)
}

/// A quadrature joint sensor on joint `j`, zero at the plant's `q = 0`.
pub fn quad_sensor<'w, const N: usize>(
    wires: &'w Wires<N>,
    j: usize,
    gear_ratio: f32,
    q: f32,
    period: f32,
) -> Option<QuadSensor<'w>> {
    let counter = MockQuadratureCounter::new(wires.motor_angle.get(j)?);
    let cpr = 4 * QUADRATURE_LINES;
    let raw = i64::from(counts(q * gear_ratio, cpr) as u32 & 0xFFFF);
    JointEncoder::new(
        QuadratureEncoder::new(counter),
        JointEncoderConfig {
            counts_per_motor_rev: cpr,
            gear_ratio,
            zero_offset: raw - i64::from(counts(q * gear_ratio, cpr)),
            invert: false,
            observer: observer(period),
        },
    )
    .ok()
    // The zero offset is computed from the plant's true pose above: the
    // emulated arm powers up exactly where it says.
    .map(JointEncoder::assume_referenced_at_power_up_pose_unchecked)
}

/// A motor driver on joint `j`'s wires, without the back-EMF speed bound
/// (for a part counted alone, which has no model).
pub fn motor<const N: usize>(wires: &Wires<N>, j: usize, config: MotorConfig) -> Option<Motor<'_>> {
    MotorDriver::new(
        MockPwm(wires.duty.get(j)?),
        MockPin(wires.forward.get(j)?),
        MockPin(wires.enabled.get(j)?),
        config,
    )
    .ok()
}

/// A motor driver on joint `j`'s wires as the boards and the shared
/// firmware builder make it: the back-EMF compensation bounded by the
/// model's speed bound (`with_model_back_emf_bound`), so the closed-loop
/// runs count the step a board runs, clamp included.
pub fn bounded_motor<'w, const N: usize>(
    wires: &'w Wires<N>,
    j: usize,
    config: MotorConfig,
    model: &Model<f32, N>,
    period: f32,
) -> Option<Motor<'w>> {
    motor(wires, j, config)?
        .with_model_back_emf_bound(model, j, period)
        .ok()
}

/// The motors as the plant sees them.
pub struct Motors<const N: usize> {
    /// Per joint (same constants as the drivers).
    pub config: [MotorConfig; N],
}

impl<const N: usize> Motors<N> {
    /// Joint torques (N·m) the motors produce from the wires' duty,
    /// direction and enable at joint speeds `qd`: `V = ± duty/max · V_s`,
    /// `i = (V − K_e k qd) / R`, `τ_m = K_t i`, then the gear train's power
    /// balance. A disabled bridge carries no current.
    pub fn joint_torques(&self, wires: &Wires<N>, qd: &[f32; N]) -> [f32; N] {
        core::array::from_fn(|j| {
            let c = &self.config[j];
            if !wires.enabled[j].get() {
                return 0.0;
            }
            let mag =
                f32::from(wires.duty[j].get()) / f32::from(u16::MAX) * c.electrical.supply_voltage;
            let v = if wires.forward[j].get() { mag } else { -mag };
            let i = (v - c.electrical.back_emf_constant * c.gear_ratio * qd[j])
                / c.electrical.resistance;
            c.joint_torque(c.electrical.torque_constant * i, qd[j])
        })
    }

    /// Writes the motor shaft angles for joint angles `q` into the wires.
    pub fn set_shafts(&self, wires: &Wires<N>, q: &[f32; N]) {
        for j in 0..N {
            wires.motor_angle[j].set(q[j] * self.config[j].gear_ratio);
        }
    }
}

/// The longest power-up the demos allow, periods (commissioning takes
/// about 0.25 s per joint of the planar arm, 1 s for the PUMA's six).
pub const MAX_POWER_UP_STEPS: u32 = 10_000;

/// Power-up as a board runs it ([`PowerUp`]): nothing moves until the
/// demo's operator raises the enable input (low in the first period, high
/// in the second: the edge that starts power-up); then every joint's
/// commissioning check with the plant running (`substeps` plant steps per
/// `period`; a disabled joint is held as a brake would hold it, the mock
/// drives having no brake pin), until it is ready; then a second edge arms
/// it. Returns the periods it took, or `None` if the firmware refused.
#[allow(clippy::too_many_arguments)]
pub fn power_up<
    const N: usize,
    S: JointSensor,
    A: JointActuator,
    M: gearbot_fw::control::ModelStorage<N>,
>(
    ctl: &mut crate::DemoControllerWith<N, M>,
    sensors: &mut [S; N],
    drivers: &mut [A; N],
    plant: &mut Plant<N>,
    motors: &Motors<N>,
    wires: &Wires<N>,
    period: f32,
    substeps: u32,
) -> Option<u32> {
    let mut p = PowerUp::new(ctl).ok()?;
    let mut enable = Enable::new();
    for k in 1..=MAX_POWER_UP_STEPS {
        match p.step(ctl, sensors, drivers, None) {
            Stage::Ready => return (enable.poll(true) && p.enable(ctl).is_ok()).then_some(k),
            Stage::Refused(_) => return None,
            Stage::AwaitingEnable => {
                if enable.poll(k > 1) {
                    p.enable(ctl).ok()?;
                }
            }
            Stage::Referencing(_) | Stage::Commissioning(_) | Stage::Settling => {
                enable.poll(false);
            }
        }
        let held: [bool; N] = core::array::from_fn(|j| !wires.enabled[j].get());
        for _ in 0..substeps {
            let tau = motors.joint_torques(wires, &plant.qd);
            plant.advance_held(&tau, period / substeps as f32, &held);
        }
        motors.set_shafts(wires, &plant.q);
    }
    None
}
