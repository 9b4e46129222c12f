//! Heterogeneous joints and the split step: an absolute encoder on one
//! joint and a quadrature encoder on the other, two drive types, in one
//! controller, as a tuple and as an array of `Either`; the closed loop must
//! give the same `StepStatus` sequence (bit for bit) whichever way the
//! joints are passed, and whether the step is one call or
//! `sense`/`compute`/`actuate`.

use gearbot_core::algorithm::{crba, forward_dynamics, nonlinear_effects};
use gearbot_core::presets::planar_2r;
use gearbot_core::{CoulombModel, Data, Model};
use gearbot_fw::control::{CommandError, Enable, PowerUp, Refusal, Stage};
use gearbot_fw::drivers::QuadratureEncoder;
use gearbot_fw::hal::{
    ActuatorErrorKind, Applied, Counter, JointActuator, MotorEncoder, SensorErrorKind,
};
use gearbot_fw::joints::{Either, JointActuators, JointSensors, SensorReading};
use gearbot_fw::sensing::{JointEncoder, JointEncoderConfig};
use gearbot_fw::supervisor::FaultKind;
use gearbot_fw::trajectory::{JointMove, Profile};
use gearbot_fw::{Controller, ControllerConfig, JointSensor, JointState, SafetyState, StepStatus};
use std::cell::RefCell;
use std::rc::Rc;

const PERIOD: f32 = 1e-3;
const SUBSTEPS: usize = 10;

struct Plant {
    model: Model<f64, 2>,
    data: Data<f64, 2>,
    q: [f64; 2],
    qd: [f64; 2],
    tau: [f64; 2],
    /// Disabled (braked) joints stand still: a stiff brake, the other
    /// joint's dynamics as if this one moved freely (close enough at the
    /// small speeds of a commissioning check).
    held: [bool; 2],
    /// A ringing the sensors see on top of `q` (what a braked joint's motor
    /// does behind a compliant gear): amplitude per joint, rad, decayed by
    /// `wobble_decay` every period, at 12 Hz.
    wobble: [f64; 2],
    wobble_decay: f64,
    periods: u32,
}

impl Plant {
    fn new() -> Self {
        Self {
            model: planar_2r::<f64>(3).unwrap(),
            data: Data::new(),
            q: [0.0; 2],
            qd: [0.0; 2],
            tau: [0.0; 2],
            held: [false; 2],
            wobble: [0.0; 2],
            wobble_decay: 1.0,
            periods: 0,
        }
    }

    /// Semi-implicit Euler at `PERIOD / SUBSTEPS`, torque held.
    fn advance(&mut self) {
        self.periods += 1;
        for w in &mut self.wobble {
            *w *= self.wobble_decay;
        }
        let h = f64::from(PERIOD) / SUBSTEPS as f64;
        for _ in 0..SUBSTEPS {
            let a = self.acceleration();
            for (((q, qd), a), held) in self
                .q
                .iter_mut()
                .zip(self.qd.iter_mut())
                .zip(a)
                .zip(self.held)
            {
                *qd = if held { 0.0 } else { *qd + h * a };
                *q += h * *qd;
            }
        }
    }

    /// The joint accelerations; with a joint held, the other's is that of
    /// the chain with the held joint locked (`(τ − b) / M` of its own row).
    fn acceleration(&mut self) -> [f64; 2] {
        let free = match self.held {
            [false, false] => {
                return *forward_dynamics(
                    &self.model,
                    &mut self.data,
                    &self.q,
                    &self.qd,
                    &self.tau,
                    CoulombModel::Off,
                )
                .unwrap()
            }
            [true, false] => 1,
            [false, true] => 0,
            [true, true] => return [0.0; 2],
        };
        let m = crba(&self.model, &mut self.data, &self.q)[free][free];
        let bias = nonlinear_effects(&self.model, &mut self.data, &self.q, &self.qd)[free];
        let mut a = [0.0; 2];
        a[free] = (self.tau[free] - bias) / m;
        a
    }

    fn motor_counts(&self, joint: usize, counts_per_rev: u32) -> i64 {
        let ratio = self.model.gear_ratios()[joint];
        let t = f64::from(self.periods) * f64::from(PERIOD);
        let ring = self.wobble[joint] * (std::f64::consts::TAU * 12.0 * t).sin();
        let turns = (self.q[joint] + ring) * ratio / std::f64::consts::TAU;
        (turns * f64::from(counts_per_rev)).floor() as i64
    }
}

type Shared = Rc<RefCell<Plant>>;

/// A 16-bit timer counting a 4096-line encoder (16 384 counts per turn).
struct SimCounter(Shared, usize);
impl Counter for SimCounter {
    type Error = core::convert::Infallible;
    const BITS: u32 = 16;
    fn count(&mut self) -> Result<u32, Self::Error> {
        Ok(self
            .0
            .borrow()
            .motor_counts(self.1, 16_384)
            .rem_euclid(1 << 16) as u32)
    }
}

/// A 14-bit absolute encoder on the motor.
struct SimAbsolute(Shared, usize);
impl MotorEncoder for SimAbsolute {
    type Error = SensorErrorKind;
    fn raw_bits(&self) -> u32 {
        14
    }
    fn read_raw(&mut self) -> Result<u32, Self::Error> {
        Ok(self
            .0
            .borrow()
            .motor_counts(self.1, 1 << 14)
            .rem_euclid(1 << 14) as u32)
    }
}

type Quad = JointEncoder<QuadratureEncoder<SimCounter>>;
type Abs = JointEncoder<SimAbsolute>;

/// An ideal torque source; disabled, it holds its joint (see `Plant::held`).
struct SimDrive(Shared, usize);
impl JointActuator for SimDrive {
    type Error = ActuatorErrorKind;
    fn set_torque(&mut self, tau: f32, _qd: f32) -> Result<Applied, Self::Error> {
        let mut plant = self.0.borrow_mut();
        plant.tau[self.1] = f64::from(tau);
        plant.held[self.1] = false;
        Ok(Applied {
            torque: tau,
            saturation: Default::default(),
        })
    }
    fn disable(&mut self) -> Result<(), Self::Error> {
        let mut plant = self.0.borrow_mut();
        plant.tau[self.1] = 0.0;
        plant.held[self.1] = true;
        Ok(())
    }
}

/// Another drive type (a brake and a fault input, both quiet), so that
/// the two joints' drives differ in type.
struct BrakedDrive {
    inner: SimDrive,
    brake_engaged: bool,
}
impl JointActuator for BrakedDrive {
    type Error = ActuatorErrorKind;
    fn set_torque(&mut self, tau: f32, qd: f32) -> Result<Applied, Self::Error> {
        self.inner.set_torque(tau, qd)
    }
    fn disable(&mut self) -> Result<(), Self::Error> {
        self.inner.disable()
    }
    fn engage_brake(&mut self) -> Result<(), Self::Error> {
        self.brake_engaged = true;
        Ok(())
    }
    fn release_brake(&mut self) -> Result<(), Self::Error> {
        self.brake_engaged = false;
        Ok(())
    }
    fn driver_fault(&mut self) -> Result<bool, Self::Error> {
        Ok(false)
    }
}

fn config() -> ControllerConfig<2> {
    ControllerConfig::computed_torque(planar_2r::<f32>(3).unwrap(), PERIOD, 30.0)
}

fn quad(p: &Shared, j: usize) -> Quad {
    let c = JointEncoderConfig::from_controller(&config(), j, 16_384, 150.0).unwrap();
    // The simulated joints power up where the test says: relative joints
    // referenced by that assumption.
    JointEncoder::new(QuadratureEncoder::new(SimCounter(p.clone(), j)), c)
        .unwrap()
        .assume_referenced_at_power_up_pose_unchecked()
}

fn abs(p: &Shared, j: usize) -> Abs {
    let c = JointEncoderConfig::from_controller(&config(), j, 1 << 14, 150.0).unwrap();
    JointEncoder::new(SimAbsolute(p.clone(), j), c)
        .unwrap()
        .assume_referenced_at_power_up_pose_unchecked()
}

fn braked(p: &Shared, j: usize) -> BrakedDrive {
    BrakedDrive {
        inner: SimDrive(p.clone(), j),
        brake_engaged: true,
    }
}

/// How one step is called.
#[derive(Clone, Copy)]
enum Call {
    Step,
    Split,
}

/// The closed loop: one disarmed step, arm (homing the quadrature joint
/// at its start), a 0.4 s move, then hold; every step's status.
fn run<S: JointSensors<2>, A: JointActuators<2>>(
    plant: &Shared,
    sensors: &mut S,
    drives: &mut A,
    call: Call,
) -> Vec<StepStatus<2>> {
    let mut ctl: Controller<2> = commissioned(Controller::new(config()).unwrap());
    let step = |ctl: &mut Controller<2>, sensors: &mut S, drives: &mut A| {
        let status = match call {
            Call::Step => ctl.step(sensors, drives, 0),
            Call::Split => {
                let readings = ctl.sense(sensors);
                let computed = ctl.compute(&readings, drives, 0);
                ctl.actuate(drives, computed)
            }
        };
        plant.borrow_mut().advance();
        status
    };
    let mut out = vec![step(&mut ctl, sensors, drives)];
    ctl.arm().unwrap();
    ctl.push_move(JointMove {
        target: [0.8, 0.2],
        duration: 0.4,
        profile: Profile::ZeroJerk,
    })
    .unwrap();
    for _ in 0..600 {
        out.push(step(&mut ctl, sensors, drives));
    }
    out
}

/// The run tracked the move: still running, no fault, a small error
/// (the plant starts at q = 0, where the encoders' zero is).
fn assert_tracks(statuses: &[StepStatus<2>]) {
    let last = statuses.last().unwrap();
    assert_eq!(
        last.state,
        SafetyState::Running,
        "{:?}",
        statuses.iter().find_map(|s| s.tripped)
    );
    assert!(last.faults.is_empty(), "{:?}", last.faults);
    let worst = statuses
        .iter()
        .flat_map(|s| s.error.iter())
        .fold(0.0f32, |m, e| m.max(e.abs()));
    assert!(worst < 0.02, "tracking error {worst} rad");
    assert!(
        last.error.iter().all(|e| e.abs() < 2e-3),
        "{:?}",
        last.error
    );
}

#[test]
fn tuple_of_mixed_sensors_and_drives_tracks_a_move() {
    let p = Rc::new(RefCell::new(Plant::new()));
    let mut sensors = (abs(&p, 0), quad(&p, 1));
    let mut drives = (SimDrive(p.clone(), 0), braked(&p, 1));
    let statuses = run(&p, &mut sensors, &mut drives, Call::Step);
    assert_tracks(&statuses);
    // The braked drive's brake was released once the arm was held.
    assert!(!drives.1.brake_engaged);
}

#[test]
fn tuple_either_array_and_split_step_give_identical_statuses() {
    let tuple = {
        let p = Rc::new(RefCell::new(Plant::new()));
        let mut s = (abs(&p, 0), quad(&p, 1));
        let mut d = (SimDrive(p.clone(), 0), braked(&p, 1));
        run(&p, &mut s, &mut d, Call::Step)
    };
    let either_array = {
        let p = Rc::new(RefCell::new(Plant::new()));
        let mut s: [Either<Abs, Quad>; 2] = [Either::Left(abs(&p, 0)), Either::Right(quad(&p, 1))];
        let mut d: [Either<SimDrive, BrakedDrive>; 2] = [
            Either::Left(SimDrive(p.clone(), 0)),
            Either::Right(braked(&p, 1)),
        ];
        run(&p, &mut s, &mut d, Call::Step)
    };
    let split = {
        let p = Rc::new(RefCell::new(Plant::new()));
        let mut s = (abs(&p, 0), quad(&p, 1));
        let mut d = (SimDrive(p.clone(), 0), braked(&p, 1));
        run(&p, &mut s, &mut d, Call::Split)
    };
    assert_tracks(&tuple);
    assert_eq!(tuple.len(), 601);
    // `PartialEq` on f32 fields: bit-identical runs compare equal (no NaN
    // while tracking, asserted above).
    assert_eq!(tuple, either_array);
    assert_eq!(tuple, split);
}

#[test]
fn homogeneous_array_and_tuple_of_the_same_types_agree() {
    let array = {
        let p = Rc::new(RefCell::new(Plant::new()));
        let mut s = [quad(&p, 0), quad(&p, 1)];
        let mut d = [SimDrive(p.clone(), 0), SimDrive(p.clone(), 1)];
        run(&p, &mut s, &mut d, Call::Step)
    };
    let tuple = {
        let p = Rc::new(RefCell::new(Plant::new()));
        let mut s = (quad(&p, 0), quad(&p, 1));
        let mut d = (SimDrive(p.clone(), 0), SimDrive(p.clone(), 1));
        run(&p, &mut s, &mut d, Call::Split)
    };
    assert_tracks(&array);
    assert_eq!(array, tuple);
}

/// A sensor with every provided method overridden, to check that
/// `Either` forwards them.
struct Odd;
impl JointSensor for Odd {
    type Error = SensorErrorKind;
    fn read(&mut self) -> Result<JointState, SensorErrorKind> {
        Err(SensorErrorKind::Parity)
    }
    fn homed(&self) -> bool {
        false
    }
    fn resolution(&self) -> Option<f32> {
        Some(0.125)
    }
}

/// An actuator that records which methods were called.
#[derive(Default)]
struct Recorder {
    calls: Vec<&'static str>,
    volts: f32,
}
impl JointActuator for Recorder {
    type Error = ActuatorErrorKind;
    fn set_torque(&mut self, tau: f32, _qd: f32) -> Result<Applied, Self::Error> {
        self.calls.push("set_torque");
        Ok(Applied {
            torque: tau,
            saturation: Default::default(),
        })
    }
    fn disable(&mut self) -> Result<(), Self::Error> {
        self.calls.push("disable");
        Ok(())
    }
    fn engage_brake(&mut self) -> Result<(), Self::Error> {
        self.calls.push("engage_brake");
        Ok(())
    }
    fn release_brake(&mut self) -> Result<(), Self::Error> {
        self.calls.push("release_brake");
        Err(ActuatorErrorKind::Brake)
    }
    fn set_supply_voltage(&mut self, volts: f32) {
        self.volts = volts;
    }
    fn driver_fault(&mut self) -> Result<bool, Self::Error> {
        self.calls.push("driver_fault");
        Ok(true)
    }
}

#[test]
fn either_forwards_every_provided_method() {
    let mut s: Either<Odd, Abs> = Either::Left(Odd);
    assert!(!s.homed());
    assert_eq!(s.resolution(), Some(0.125));
    // Odd keeps the trait's defaults for these two: it cannot take a
    // reference (false), and its source is the default one.
    assert!(!s.set_reference(0.3));
    assert_eq!(s.position_source(), Odd.position_source());
    // And the encoder's own answers: no reference before its first
    // reading, one after it (and then that position).
    let p = Rc::new(RefCell::new(Plant::new()));
    let mut e: Either<Odd, Abs> = Either::Right(abs(&p, 0));
    assert!(!e.set_reference(0.3));
    e.read().unwrap();
    assert!(e.set_reference(0.3));
    assert!((e.read().unwrap().position - 0.3).abs() < 1e-3);
    assert_eq!(
        gearbot_fw::hal::SensorError::kind(&s.read().unwrap_err()),
        SensorErrorKind::Parity
    );
    let r = SensorReading::of(&mut s);
    assert_eq!(r.state, Err(SensorErrorKind::Parity));
    assert!(!r.homed);
    assert_eq!(r.resolution, Some(0.125));

    let mut a: Either<SimDrive, Recorder> = Either::Right(Recorder::default());
    a.engage_brake().unwrap();
    assert_eq!(
        gearbot_fw::hal::ActuatorError::kind(&a.release_brake().unwrap_err()),
        ActuatorErrorKind::Brake
    );
    a.set_supply_voltage(24.0);
    assert!(a.driver_fault().unwrap());
    a.set_torque(1.0, 0.0).unwrap();
    a.disable().unwrap();
    let Either::Right(rec) = a else {
        unreachable!()
    };
    assert_eq!(
        rec.calls,
        [
            "engage_brake",
            "release_brake",
            "driver_fault",
            "set_torque",
            "disable"
        ]
    );
    assert_eq!(rec.volts, 24.0);
}

#[test]
fn tuple_addresses_each_joint_and_refuses_beyond() {
    let mut drives = (
        Recorder::default(),
        Recorder::default(),
        Recorder::default(),
    );
    JointActuators::<3>::set_supply_voltage(&mut drives, 2, 12.0);
    assert_eq!(drives.2.volts, 12.0);
    assert_eq!(drives.0.volts, 0.0);
    assert_eq!(
        JointActuators::<3>::set_torque(&mut drives, 3, 1.0, 0.0),
        Err(ActuatorErrorKind::Other)
    );
    assert_eq!(
        JointActuators::<3>::release_brake(&mut drives, 1),
        Err(ActuatorErrorKind::Brake)
    );
    assert_eq!(drives.1.calls, ["release_brake"]);
    let mut sensors = (Odd,);
    assert_eq!(
        JointSensors::<1>::read_joint(&mut sensors, 1),
        SensorReading::failed(SensorErrorKind::Other)
    );
}

#[test]
fn a_computed_step_from_an_earlier_compute_is_refused() {
    let p = Rc::new(RefCell::new(Plant::new()));
    let mut s = (abs(&p, 0), quad(&p, 1));
    let mut d = (SimDrive(p.clone(), 0), braked(&p, 1));
    let mut ctl: Controller<2> = commissioned(Controller::new(config()).unwrap());
    ctl.step(&mut s, &mut d, 0);
    ctl.arm().unwrap();
    let readings = ctl.sense(&mut s);
    let old = ctl.compute(&readings, &mut d, 0);
    let newer = ctl.compute(&readings, &mut d, 0);
    drop(newer);
    let status = ctl.actuate(&mut d, old);
    assert_eq!(status.state, SafetyState::TorqueOff);
    assert_eq!(status.tripped.map(|f| f.kind), Some(FaultKind::Actuator));
    assert_eq!(status.tau, [0.0; 2]);
    assert!(d.1.brake_engaged);
}

#[test]
fn compute_takes_readings_built_by_hand() {
    // Readings from anywhere (an async read, a DMA buffer): a failed read
    // coasts and counts toward the sensor fault like one from `step`.
    let p = Rc::new(RefCell::new(Plant::new()));
    let mut d = (SimDrive(p.clone(), 0), braked(&p, 1));
    let mut ctl: Controller<2> = commissioned(Controller::new(config()).unwrap());
    let good = SensorReading {
        state: Ok(JointState {
            position: 0.1,
            velocity: 0.0,
        }),
        homed: true,
        resolution: None,
    };
    let c = ctl.compute(&[good, good], &mut d, 0);
    let st = ctl.actuate(&mut d, c);
    assert_eq!(st.state, SafetyState::Disarmed);
    ctl.arm().unwrap();
    let bad = SensorReading::failed(SensorErrorKind::Bus);
    let mut tripped = None;
    for _ in 0..5 {
        let c = ctl.compute(&[good, bad], &mut d, 0);
        let st = ctl.actuate(&mut d, c);
        tripped = tripped.or(st.tripped);
    }
    let f = tripped.expect("sensor fault");
    assert_eq!(f.kind, FaultKind::Sensor);
    assert_eq!(f.joint, Some(1));
    assert_eq!(f.sensor_error, Some(SensorErrorKind::Bus));
}

/// A PWM whose provided methods are overridden (as a HAL may do), to check
/// that `Either` calls them rather than the trait's defaults.
#[derive(Default)]
struct OwnPwm(Vec<&'static str>);
impl embedded_hal::pwm::ErrorType for OwnPwm {
    type Error = core::convert::Infallible;
}
impl embedded_hal::pwm::SetDutyCycle for OwnPwm {
    fn max_duty_cycle(&self) -> u16 {
        100
    }
    fn set_duty_cycle(&mut self, _: u16) -> Result<(), Self::Error> {
        self.0.push("duty");
        Ok(())
    }
    fn set_duty_cycle_fully_off(&mut self) -> Result<(), Self::Error> {
        self.0.push("off");
        Ok(())
    }
    fn set_duty_cycle_fully_on(&mut self) -> Result<(), Self::Error> {
        self.0.push("on");
        Ok(())
    }
    fn set_duty_cycle_fraction(&mut self, _: u16, _: u16) -> Result<(), Self::Error> {
        self.0.push("fraction");
        Ok(())
    }
    fn set_duty_cycle_percent(&mut self, _: u8) -> Result<(), Self::Error> {
        self.0.push("percent");
        Ok(())
    }
}
impl embedded_hal::digital::ErrorType for OwnPwm {
    type Error = core::convert::Infallible;
}
impl embedded_hal::digital::OutputPin for OwnPwm {
    fn set_low(&mut self) -> Result<(), Self::Error> {
        self.0.push("low");
        Ok(())
    }
    fn set_high(&mut self) -> Result<(), Self::Error> {
        self.0.push("high");
        Ok(())
    }
    fn set_state(&mut self, _: embedded_hal::digital::PinState) -> Result<(), Self::Error> {
        self.0.push("state");
        Ok(())
    }
}

#[test]
fn either_forwards_pwm_and_pin_provided_methods() {
    use embedded_hal::digital::{OutputPin, PinState};
    use embedded_hal::pwm::SetDutyCycle;
    let mut p: Either<OwnPwm, OwnPwm> = Either::Left(OwnPwm::default());
    assert_eq!(p.max_duty_cycle(), 100);
    p.set_duty_cycle(3).unwrap();
    p.set_duty_cycle_fully_off().unwrap();
    p.set_duty_cycle_fully_on().unwrap();
    p.set_duty_cycle_fraction(1, 2).unwrap();
    p.set_duty_cycle_percent(50).unwrap();
    p.set_low().unwrap();
    p.set_high().unwrap();
    p.set_state(PinState::High).unwrap();
    let Either::Left(OwnPwm(calls)) = p else {
        unreachable!()
    };
    assert_eq!(
        calls,
        ["duty", "off", "on", "fraction", "percent", "low", "high", "state"]
    );
}

/// The controller with every joint's polarity taken as checked (these tests
/// are not about commissioning; `tests/safety.rs` is).
fn commissioned<const N: usize>(mut ctl: Controller<N>) -> Controller<N> {
    for j in 0..N {
        ctl.set_commissioned(gearbot_fw::control::Commissioned::asserted_without_check(
            j as u8,
        ));
    }
    ctl
}

/// Power-up from a fresh (uncommissioned) controller: `PowerUp` stepped
/// once per period, the sensors passed as `sense` gives them: the joints
/// themselves, or this period's readings (`[SensorReading; 2]`, as an
/// async board passes them). Returns the controller once ready (never
/// armed by the power-up itself) and the stages seen.
fn power_up<S: JointSensors<2>, A: JointActuators<2>>(
    plant: &Shared,
    sensors: &mut S,
    drives: &mut A,
    readings: bool,
) -> (Controller<2>, Vec<Stage>) {
    let mut ctl: Controller<2> = Controller::new(config()).unwrap();
    ctl.step(sensors, drives, 0);
    assert_eq!(ctl.arm(), Err(CommandError::NotCommissioned(0)));
    let mut pu = PowerUp::new(&ctl).unwrap();
    assert_eq!(pu.stage(), Stage::AwaitingEnable);
    pu.enable(&mut ctl).unwrap();
    let mut stages = Vec::new();
    // At most 2 joints · 2 halves · 0.5 s, plus the settle time.
    for _ in 0..2_100 {
        let stage = if readings {
            let mut r: [SensorReading; 2] = ctl.sense(sensors);
            pu.step(&mut ctl, &mut r, drives, None)
        } else {
            pu.step(&mut ctl, sensors, drives, None)
        };
        plant.borrow_mut().advance();
        stages.push(stage);
        if matches!(stage, Stage::Ready | Stage::Refused(_)) {
            break;
        }
    }
    (ctl, stages)
}

/// The board's explicit enable: an input seen low, then high, arms once.
fn enable_and_arm(ctl: &mut Controller<2>) {
    let mut enable = Enable::new();
    // High at boot (a stuck button, a flag left set) is not an enable.
    assert!(!enable.poll(true));
    assert!(!enable.poll(false));
    assert!(enable.poll(true));
    ctl.arm().unwrap();
}

/// After power-up: a move, stepped from readings, must track.
fn track_after_power_up<S: JointSensors<2>, A: JointActuators<2>>(
    plant: &Shared,
    ctl: &mut Controller<2>,
    sensors: &mut S,
    drives: &mut A,
) -> StepStatus<2> {
    let start = plant.borrow().q.map(|q| q as f32);
    ctl.push_move(JointMove {
        target: [start[0] + 0.5, start[1] - 0.3],
        duration: 0.4,
        profile: Profile::ZeroJerk,
    })
    .unwrap();
    let mut last = None;
    for _ in 0..600 {
        let readings = ctl.sense(sensors);
        let computed = ctl.compute(&readings, drives, 0);
        last = Some(ctl.actuate(drives, computed));
        plant.borrow_mut().advance();
    }
    last.unwrap()
}

#[test]
fn power_up_commissions_and_arms_a_tuple_of_mixed_joints() {
    let p = Rc::new(RefCell::new(Plant::new()));
    let mut sensors = (abs(&p, 0), quad(&p, 1));
    let mut drives = (SimDrive(p.clone(), 0), braked(&p, 1));
    let (mut ctl, stages) = power_up(&p, &mut sensors, &mut drives, false);
    assert_eq!(stages.last(), Some(&Stage::Ready), "{:?}", stages.last());
    // Both joints were tested, in order, then the settle steps.
    assert!(stages.contains(&Stage::Commissioning(0)));
    assert!(stages.contains(&Stage::Commissioning(1)));
    assert!(stages.contains(&Stage::Settling));
    // Ready is not armed: more power-up steps keep it disarmed, brakes on.
    assert_eq!(ctl.state(), SafetyState::Disarmed);
    assert!(drives.1.brake_engaged);
    enable_and_arm(&mut ctl);
    assert_eq!(ctl.state(), SafetyState::Running);
    let status = track_after_power_up(&p, &mut ctl, &mut sensors, &mut drives);
    assert_eq!(status.state, SafetyState::Running, "{:?}", status.faults);
    assert!(
        status.error.iter().all(|e| e.abs() < 2e-3),
        "{:?}",
        status.error
    );
    assert!(!drives.1.brake_engaged);
}

#[test]
fn power_up_from_readings_matches_power_up_from_the_sensors() {
    let direct = {
        let p = Rc::new(RefCell::new(Plant::new()));
        let mut s = (abs(&p, 0), quad(&p, 1));
        let mut d = (SimDrive(p.clone(), 0), braked(&p, 1));
        let (_, stages) = power_up(&p, &mut s, &mut d, false);
        let q = p.borrow().q;
        (stages, q)
    };
    let p = Rc::new(RefCell::new(Plant::new()));
    let mut s = (abs(&p, 0), quad(&p, 1));
    let mut d = (SimDrive(p.clone(), 0), braked(&p, 1));
    let (mut ctl, stages) = power_up(&p, &mut s, &mut d, true);
    assert_eq!(stages.last(), Some(&Stage::Ready), "{:?}", stages.last());
    enable_and_arm(&mut ctl);
    // Each period reads each sensor once either way: the same run, bit for
    // bit (the test moved the joints: the plant is not at its start).
    assert_eq!(stages, direct.0);
    assert_eq!(p.borrow().q, direct.1);
    assert_ne!(direct.1, [0.0; 2]);
    let status = track_after_power_up(&p, &mut ctl, &mut s, &mut d);
    assert_eq!(status.state, SafetyState::Running, "{:?}", status.faults);
}

#[test]
fn a_reading_reads_back_what_it_holds() {
    let state = JointState {
        position: 0.25,
        velocity: -1.5,
    };
    let mut r = SensorReading {
        state: Ok(state),
        homed: false,
        resolution: Some(1e-3),
    };
    assert_eq!(JointSensor::read(&mut r), Ok(state));
    assert!(!r.homed());
    assert_eq!(r.resolution(), Some(1e-3));
    let mut readings = [r, SensorReading::failed(SensorErrorKind::Counter)];
    assert_eq!(readings.read_joint(0), r);
    assert_eq!(readings.read_joint(1).state, Err(SensorErrorKind::Counter));
}

/// Power-up with joint 1 ringing (seen by its sensor) from the moment the
/// checks end, 5 mrad at 12 Hz decaying by `decay` per period: the arming
/// periods it took, the ringing left when it was ready (or refused), and
/// the final stage.
fn arming_with_ringing(decay: f64) -> (usize, f64, Stage) {
    let p = Rc::new(RefCell::new(Plant::new()));
    let mut sensors = (abs(&p, 0), quad(&p, 1));
    let mut drives = (SimDrive(p.clone(), 0), braked(&p, 1));
    let mut ctl: Controller<2> = Controller::new(config()).unwrap();
    ctl.step(&mut sensors, &mut drives, 0);
    let mut pu = PowerUp::new(&ctl).unwrap();
    pu.enable(&mut ctl).unwrap();
    let mut arming = 0;
    for _ in 0..4_000 {
        let stage = pu.step(&mut ctl, &mut sensors, &mut drives, None);
        if stage == Stage::Settling {
            if arming == 0 {
                let mut plant = p.borrow_mut();
                plant.wobble[0] = 5e-3;
                plant.wobble_decay = decay;
            }
            arming += 1;
        }
        p.borrow_mut().advance();
        if matches!(stage, Stage::Ready | Stage::Refused(_)) {
            assert_eq!(ctl.state(), SafetyState::Disarmed);
            return (arming, p.borrow().wobble[0], stage);
        }
    }
    panic!("never ready");
}

#[test]
fn power_up_arms_only_once_the_arm_is_still() {
    use gearbot_fw::control::{POWER_UP_MAX_SETTLE, POWER_UP_SETTLE};
    let settle = (POWER_UP_SETTLE / PERIOD).round() as usize;
    let max = (POWER_UP_MAX_SETTLE / PERIOD).round() as usize;
    // (The counts include the last check's step, which reports `Settling`.)
    let (still, _, never) = arming_with_ringing(1.0 - 1e-12);
    // Still: the settle time, as before.
    let (quiet, _, ready) = arming_with_ringing(0.0);
    assert_eq!(ready, Stage::Ready);
    assert_eq!(
        quiet,
        settle + 1,
        "a still arm is ready after POWER_UP_SETTLE"
    );
    // Ringing that dies down (a time constant of 100 ms): armed once the
    // ringing is within the tolerance (1 mrad of spread), then still for
    // the settle time.
    let (decaying, left, ready) = arming_with_ringing((-PERIOD as f64 / 0.1).exp());
    assert_eq!(ready, Stage::Ready);
    assert!(decaying > 3 * settle && decaying < max, "{decaying}");
    assert!(left < 0.5e-3, "armed with {left} rad of ringing");
    // Ringing that never stops: refused with its reason after
    // POWER_UP_MAX_SETTLE, never armed.
    assert_eq!(never, Stage::Refused(Refusal::NotStill));
    assert_eq!(still, max + 1, "{still}");
}

#[test]
fn an_array_of_drives_forwards_the_supply_voltage_to_the_joint_named() {
    let mut drives = [Recorder::default(), Recorder::default()];
    JointActuators::<2>::set_supply_voltage(&mut drives, 1, 12.0);
    assert_eq!(drives[1].volts, 12.0);
    assert_eq!(drives[0].volts, 0.0);
    // A joint beyond the array is ignored, not a panic.
    JointActuators::<2>::set_supply_voltage(&mut drives, 2, 30.0);
    assert_eq!((drives[0].volts, drives[1].volts), (0.0, 12.0));
}
