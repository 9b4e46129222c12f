//! Power-up (issue 23, items 1, 2 and 9): nothing moves before an explicit
//! enable, the referencing stage references a relative joint powered up
//! one motor turn away from where the firmware assumes, and the supervisor
//! runs while power-up moves the joints. Each check with the case beside
//! it that must pass (or be refused).

use gearbot_core::algorithm::{crba, nonlinear_effects};
use gearbot_core::model::Range;
use gearbot_core::presets::planar_2r_spec;
use gearbot_core::{Data, Model};
use gearbot_fw::control::{
    CommandError, Direction, Enable, HardStop, JointReferencing, PowerUp, PowerUpConfig,
    ReferencingError, Refusal, Stage,
};
use gearbot_fw::drivers::QuadratureEncoder;
use gearbot_fw::hal::{
    ActuatorErrorKind, Applied, Counter, JointActuator, MotorEncoder, SensorErrorKind,
};
use gearbot_fw::sensing::{JointEncoder, JointEncoderConfig};
use gearbot_fw::supervisor::FaultKind;
use gearbot_fw::{Controller, ControllerConfig, JointSensor, SafetyState};
use std::cell::RefCell;
use std::f64::consts::TAU;
use std::rc::Rc;

const PERIOD: f32 = 1e-3;
/// Joint 0's hard stop, rad (from the drawings).
const STOP: f64 = -1.0;

/// The planar 2R arm lying flat (gravity along the joint axes: no
/// holding torque), joint 0 with a stiff hard stop at [`STOP`].
fn spec() -> gearbot_core::RobotSpec<f64, 2> {
    let mut s = planar_2r_spec::<f64>(3).unwrap();
    s.gravity = [0.0, 0.0, -9.81];
    s
}

struct Plant {
    model: Model<f64, 2>,
    data: Data<f64, 2>,
    q: [f64; 2],
    qd: [f64; 2],
    tau: [f64; 2],
    enabled: [bool; 2],
    brake: [bool; 2],
    /// Each quadrature counter's motor count at boot (a counter starts at 0).
    boot: [i64; 2],
    driver_fault: bool,
}

impl Plant {
    /// At `q0`, the counters at 0.
    fn new(q0: [f64; 2]) -> Shared {
        let mut p = Self {
            model: Model::new(&spec()).unwrap(),
            data: Data::new(),
            q: q0,
            qd: [0.0; 2],
            tau: [0.0; 2],
            enabled: [false; 2],
            brake: [true; 2],
            boot: [0; 2],
            driver_fault: false,
        };
        p.boot = [p.motor_counts(0), p.motor_counts(1)];
        Rc::new(RefCell::new(p))
    }

    /// Each joint on its own (the other's coupling ignored: slow motion),
    /// a braked joint held, semi-implicit Euler in 10 sub-steps.
    fn advance(&mut self) {
        let h = f64::from(PERIOD) / 10.0;
        for _ in 0..10 {
            let m = *crba(&self.model, &mut self.data, &self.q);
            let b = *nonlinear_effects(&self.model, &mut self.data, &self.q, &self.qd);
            for j in 0..2 {
                if self.brake[j] {
                    self.qd[j] = 0.0;
                    continue;
                }
                let mut f = if self.enabled[j] { self.tau[j] } else { 0.0 } - b[j];
                f -= 20.0 * self.qd[j];
                if j == 0 && self.q[0] < STOP {
                    f += -1e5 * (self.q[0] - STOP) - 2e3 * self.qd[0];
                }
                self.qd[j] += h * f / m[j][j];
                self.q[j] += h * self.qd[j];
            }
        }
    }

    fn motor_counts(&self, j: usize) -> i64 {
        let ratio = self.model.gear_ratios()[j];
        (self.q[j] * ratio / TAU * 16_384.0).floor() as i64
    }
}

type Shared = Rc<RefCell<Plant>>;

/// A 16-bit timer counting a 4096-line encoder on the motor, from 0 at boot.
struct SimCounter(Shared, usize);
impl Counter for SimCounter {
    type Error = core::convert::Infallible;
    const BITS: u32 = 16;
    fn count(&mut self) -> Result<u32, Self::Error> {
        let p = self.0.borrow();
        Ok((p.motor_counts(self.1) - p.boot[self.1]).rem_euclid(1 << 16) as u32)
    }
}

/// A 14-bit absolute encoder on the motor (single-turn: relative at the
/// joint behind the gear).
struct SimAbsolute(Shared, usize);
impl MotorEncoder for SimAbsolute {
    type Error = SensorErrorKind;
    fn raw_bits(&self) -> u32 {
        14
    }
    fn read_raw(&mut self) -> Result<u32, Self::Error> {
        Ok(self.0.borrow().motor_counts(self.1).rem_euclid(1 << 14) as u32)
    }
}

/// An ideal torque source with a brake and a gate-driver fault input.
struct SimDrive(Shared, usize);
impl JointActuator for SimDrive {
    type Error = ActuatorErrorKind;
    fn set_torque(&mut self, tau: f32, _qd: f32) -> Result<Applied, Self::Error> {
        let mut p = self.0.borrow_mut();
        p.tau[self.1] = f64::from(tau);
        p.enabled[self.1] = true;
        Ok(Applied {
            torque: tau,
            saturation: Default::default(),
        })
    }
    fn disable(&mut self) -> Result<(), Self::Error> {
        let mut p = self.0.borrow_mut();
        p.enabled[self.1] = false;
        p.tau[self.1] = 0.0;
        Ok(())
    }
    fn engage_brake(&mut self) -> Result<(), Self::Error> {
        self.0.borrow_mut().brake[self.1] = true;
        Ok(())
    }
    fn release_brake(&mut self) -> Result<(), Self::Error> {
        self.0.borrow_mut().brake[self.1] = false;
        Ok(())
    }
    fn driver_fault(&mut self) -> Result<bool, Self::Error> {
        Ok(self.0.borrow().driver_fault)
    }
}

type Quad = JointEncoder<QuadratureEncoder<SimCounter>>;
type Abs = JointEncoder<SimAbsolute>;

fn config() -> ControllerConfig<2> {
    let mut c = ControllerConfig::computed_torque(Model::new(&spec_f32()).unwrap(), PERIOD, 30.0);
    c.supervisor.supply_voltage = Some(Range {
        min: 20.0,
        max: 30.0,
    });
    c
}

fn spec_f32() -> gearbot_core::RobotSpec<f32, 2> {
    let mut s = planar_2r_spec::<f32>(3).unwrap();
    s.gravity = [0.0, 0.0, -9.81];
    s
}

/// Joint 0: quadrature, relative, its zero offset saying that the arm
/// powers up at `believed` (rad); `assume` makes that assumption by name.
fn quad(p: &Shared, assume: bool, believed: f64) -> Quad {
    let mut c = JointEncoderConfig::from_controller(&config(), 0, 16_384, 150.0).unwrap();
    let ratio = spec().actuators[0].gear_ratio;
    c.zero_offset = -(believed * ratio / TAU * 16_384.0).round() as i64;
    let e = JointEncoder::new(QuadratureEncoder::new(SimCounter(p.clone(), 0)), c).unwrap();
    if assume {
        e.assume_referenced_at_power_up_pose_unchecked()
    } else {
        e
    }
}

/// Joint 1: referenced by the assumption (it powers up at its zero here).
fn abs(p: &Shared) -> Abs {
    let c = JointEncoderConfig::from_controller(&config(), 1, 1 << 14, 150.0).unwrap();
    JointEncoder::new(SimAbsolute(p.clone(), 1), c)
        .unwrap()
        .assume_referenced_at_power_up_pose_unchecked()
}

/// One motor turn at joint 0, rad.
fn turn() -> f64 {
    TAU / spec().actuators[0].gear_ratio.abs()
}

fn referencing() -> JointReferencing {
    JointReferencing {
        travel: HardStop {
            direction: Direction::Negative,
            speed: 0.2,
            gain: 200.0,
            torque_limit: 60.0,
            hold: 0.0,
            stop_position: STOP as f32,
            stall_motion: 1e-3,
            stall_steps: 50,
            max_steps: 30_000,
        },
        back_off: 0.1,
    }
}

/// The firmware of one arm: controller, power-up, sensors, drives.
struct Rig {
    plant: Shared,
    ctl: Controller<2>,
    pu: PowerUp<2>,
    sensors: (Quad, Abs),
    drives: [SimDrive; 2],
    supply: f32,
}

impl Rig {
    /// Powered up with joint 0 at `q0`, its counter reading one motor
    /// turn less (where the firmware assumes the arm powers up), `refs` for joint 0 or none.
    fn new(q0: f64, refs: Option<JointReferencing>, assume: bool) -> Self {
        let plant = Plant::new([q0, 0.0]);
        let ctl = Controller::new(config()).unwrap();
        let mut pc = PowerUpConfig::from_model(ctl.model());
        pc.referencing[0] = refs;
        let pu = PowerUp::with_config(&ctl, pc).unwrap();
        Self {
            sensors: (quad(&plant, assume, q0 - turn()), abs(&plant)),
            drives: [SimDrive(plant.clone(), 0), SimDrive(plant.clone(), 1)],
            plant,
            ctl,
            pu,
            supply: 24.0,
        }
    }

    fn step(&mut self) -> Stage {
        let s = self.pu.step(
            &mut self.ctl,
            &mut self.sensors,
            &mut self.drives,
            Some(self.supply),
        );
        self.plant.borrow_mut().advance();
        s
    }

    /// Steps until ready or refused (at most `n` periods); every stage seen.
    fn run(&mut self, n: usize) -> Vec<Stage> {
        let mut seen = Vec::new();
        for _ in 0..n {
            let s = self.step();
            if seen.last() != Some(&s) {
                seen.push(s);
            }
            if matches!(s, Stage::Ready | Stage::Refused(_)) {
                break;
            }
        }
        seen
    }

    /// Every drive off with its brake engaged.
    fn all_off(&self) -> bool {
        let p = self.plant.borrow();
        p.enabled == [false; 2] && p.brake == [true; 2]
    }
}

#[test]
fn nothing_moves_after_a_reset_until_an_enable_edge() {
    let mut rig = Rig::new(0.3, None, true);
    let mut enable = Enable::new();
    // The input already high at boot (a stuck button, a flag left set):
    // for two seconds, no edge, no motion, brakes on.
    for _ in 0..2_000 {
        if enable.poll(true) {
            rig.pu.enable(&mut rig.ctl).unwrap();
        }
        assert_eq!(rig.step(), Stage::AwaitingEnable);
        assert!(rig.all_off());
    }
    assert_eq!(rig.plant.borrow().q, [0.3, 0.0]);
    assert_eq!(rig.ctl.state(), SafetyState::Disarmed);
    // Beside it: low, then high, is the enable; commissioning moves joint 0.
    assert!(!enable.poll(false));
    assert!(enable.poll(true));
    rig.pu.enable(&mut rig.ctl).unwrap();
    let seen = rig.run(3_000);
    assert!(seen.contains(&Stage::Commissioning(0)), "{seen:?}");
    assert_eq!(seen.last(), Some(&Stage::Ready), "{seen:?}");
    // Ready is not armed: the next enable arms.
    assert_eq!(rig.ctl.state(), SafetyState::Disarmed);
    rig.pu.enable(&mut rig.ctl).unwrap();
    assert_eq!(rig.ctl.state(), SafetyState::Running);
}

/// The case: joint 0 powered up one motor turn (π rad behind this
/// arm's 1:2 gear) away from where the firmware assumes. The referencing stage finds the true pose to within 1 mrad, then
/// commissions and is ready; the arm arms on the true pose.
#[test]
fn the_referencing_stage_references_a_joint_powered_up_a_motor_turn_off() {
    let q0 = 1.5;
    let mut rig = Rig::new(q0, Some(referencing()), false);
    // Unreferenced at boot: the disarmed steps say so.
    rig.step();
    assert_eq!(rig.ctl.referenced(), &[false, true]);
    rig.pu.enable(&mut rig.ctl).unwrap();
    let seen = rig.run(30_000);
    assert_eq!(
        seen,
        [
            Stage::Referencing(0),
            Stage::Commissioning(0),
            Stage::Commissioning(1),
            Stage::Settling,
            Stage::Ready
        ]
    );
    let truth = rig.plant.borrow().q[0];
    let read = f64::from(rig.ctl.measured()[0].position);
    assert!((read - truth).abs() < 1e-3, "read {read}, true {truth}");
    // Backed off the stop by about `back_off` (the check leaves it there).
    assert!((truth - STOP - 0.1).abs() < 0.02, "{truth}");
    rig.pu.enable(&mut rig.ctl).unwrap();
    assert_eq!(rig.ctl.state(), SafetyState::Running);
}

/// Beside it: the same arm without the stage is refused, named; with the
/// unchecked assumption it arms one motor turn off (the name in the code
/// is the only warning).
#[test]
fn without_referencing_the_arm_is_refused_or_a_turn_off_by_assumption() {
    let q0 = 1.5;
    let mut rig = Rig::new(q0, None, false);
    // Before any disarmed step has read the sensors: not yet.
    assert_eq!(rig.pu.enable(&mut rig.ctl), Err(CommandError::NoReading(0)));
    assert_eq!(rig.pu.stage(), Stage::AwaitingEnable);
    rig.step();
    // Refused at the enable, before anything moves, naming the joint.
    let unreferenced = Stage::Refused(Refusal::Arm(CommandError::Unreferenced(0)));
    assert_eq!(
        rig.pu.enable(&mut rig.ctl),
        Err(CommandError::Unreferenced(0))
    );
    assert_eq!(rig.pu.stage(), unreferenced);
    for _ in 0..1_000 {
        assert_eq!(rig.step(), unreferenced);
        assert!(rig.all_off());
    }
    assert_eq!(rig.plant.borrow().q, [q0, 0.0]);

    let mut rig = Rig::new(q0, Some(referencing()), true);
    rig.step();
    rig.pu.enable(&mut rig.ctl).unwrap();
    let seen = rig.run(5_000);
    // The asserted joint skips the stage: no travel to the stop.
    assert!(!seen.contains(&Stage::Referencing(0)), "{seen:?}");
    assert_eq!(seen.last(), Some(&Stage::Ready));
    let error = rig.plant.borrow().q[0] - f64::from(rig.ctl.measured()[0].position);
    assert!((error - turn()).abs() < 1e-3, "{error} against {}", turn());
}

/// The supervisor runs while power-up moves the joints: a gate-driver
/// fault mid-travel ends it at once with every drive braked and off, and
/// only a new enable (the fault gone) starts it again.
#[test]
fn a_driver_fault_during_referencing_ends_power_up_braked() {
    let mut rig = Rig::new(0.2, Some(referencing()), false);
    rig.step();
    rig.pu.enable(&mut rig.ctl).unwrap();
    for _ in 0..300 {
        assert_eq!(rig.step(), Stage::Referencing(0));
    }
    assert!(rig.plant.borrow().enabled[0], "travelling");
    rig.plant.borrow_mut().driver_fault = true;
    let stage = rig.step();
    let Stage::Refused(Refusal::Fault(f)) = stage else {
        panic!("{stage:?}");
    };
    assert_eq!(f.kind, FaultKind::DriverFault);
    assert!(rig.all_off());
    assert_eq!(rig.ctl.state(), SafetyState::TorqueOff);
    // No retry by itself, even once the fault is gone.
    rig.plant.borrow_mut().driver_fault = false;
    for _ in 0..1_000 {
        assert_eq!(rig.step(), stage);
        assert!(rig.all_off());
    }
    // A new enable: reset, and power-up from the start.
    rig.pu.enable(&mut rig.ctl).unwrap();
    let seen = rig.run(30_000);
    assert_eq!(seen.first(), Some(&Stage::Referencing(0)));
    assert_eq!(seen.last(), Some(&Stage::Ready), "{seen:?}");
}

/// Beside the fault case, an undervoltage during commissioning: the same
/// reaction (the supply check runs while the polarity check moves a joint).
#[test]
fn an_undervoltage_during_commissioning_ends_power_up_braked() {
    let mut rig = Rig::new(0.2, None, true);
    rig.step();
    rig.pu.enable(&mut rig.ctl).unwrap();
    for _ in 0..20 {
        assert_eq!(rig.step(), Stage::Commissioning(0));
    }
    rig.supply = 12.0;
    let seen = rig.run(100);
    let Some(Stage::Refused(Refusal::Fault(f))) = seen.last() else {
        panic!("{seen:?}");
    };
    assert_eq!(f.kind, FaultKind::Undervoltage);
    assert!(rig.all_off());
    // While the supply is still low, an enable is refused: nothing moves.
    assert!(rig.pu.enable(&mut rig.ctl).is_err());
    rig.step();
    assert!(rig.all_off());
}

/// A stop that is not there: the run times out, braked, and says so.
#[test]
fn no_stop_within_the_travel_is_refused_braked() {
    let mut r = referencing();
    r.travel.direction = Direction::Positive;
    r.travel.max_steps = 2_000;
    let mut rig = Rig::new(0.0, Some(r), false);
    rig.step();
    rig.pu.enable(&mut rig.ctl).unwrap();
    let seen = rig.run(5_000);
    assert_eq!(
        seen.last(),
        Some(&Stage::Refused(Refusal::Referencing {
            joint: 0,
            error: ReferencingError::Timeout
        }))
    );
    assert!(rig.all_off());
    assert!(!rig.sensors.0.homed());
}

/// A back-off that cannot finish (the distance beyond what the travel's
/// step budget covers) times out after the budget, to the step: `max_steps`
/// back-off steps are allowed after the one that references the joint at
/// the stop, the next is refused, braked.
#[test]
fn a_back_off_that_cannot_finish_times_out_after_exactly_its_step_budget() {
    const BUDGET: u32 = 400;
    let mut r = referencing();
    r.travel.max_steps = BUDGET;
    // 0.2 rad/s for 400 steps is 0.08 rad: 0.5 rad is out of reach.
    r.back_off = 0.5;
    let mut rig = Rig::new(STOP + 0.02, Some(r), false);
    rig.step();
    rig.pu.enable(&mut rig.ctl).unwrap();
    let mut referenced_at = None;
    for k in 0..10_000u32 {
        let stage = rig.step();
        if referenced_at.is_none() && rig.sensors.0.homed() {
            referenced_at = Some(k);
        }
        if let Stage::Refused(refusal) = stage {
            assert_eq!(
                refusal,
                Refusal::Referencing {
                    joint: 0,
                    error: ReferencingError::Timeout
                }
            );
            let at = referenced_at.expect("referenced at the stop first");
            assert_eq!(
                k - at,
                BUDGET + 1,
                "referenced at step {at}, refused at {k}"
            );
            assert!(rig.all_off());
            return;
        }
    }
    panic!("no refusal");
}

#[test]
fn referencing_settings_out_of_range_are_refused() {
    let ctl: Controller<2> = Controller::new(config()).unwrap();
    for bad in [-0.1, f32::NAN, f32::INFINITY] {
        let mut pc = PowerUpConfig::from_model(ctl.model());
        pc.referencing[0] = Some(JointReferencing {
            back_off: bad,
            ..referencing()
        });
        assert!(PowerUp::with_config(&ctl, pc).is_err(), "{bad}");
    }
    let mut pc = PowerUpConfig::from_model(ctl.model());
    let mut r = referencing();
    r.travel.speed = f32::NAN;
    pc.referencing[0] = Some(r);
    assert!(PowerUp::with_config(&ctl, pc).is_err());
}

/// Joint 0's range ends 50 mrad inside its hard stop (as a soft limit
/// does): referencing reaches the stop beyond the range without a range
/// trip (an unreferenced reading, then the joint leaving the stop), and
/// backs off into the range. Beside it, without the back-off, the
/// referenced joint rests beyond its range and the supervisor trips.
#[test]
fn referencing_leaves_a_stop_beyond_the_range_and_backs_into_it() {
    let run = |back_off: f32| {
        let mut rig = Rig::new(0.5, None, false);
        let mut c = config();
        c.supervisor.position_limits[0] = Some(Range {
            min: (STOP + 0.05) as f32,
            max: 3.0,
        });
        rig.ctl = Controller::new(c).unwrap();
        let mut pc = PowerUpConfig::from_model(rig.ctl.model());
        pc.referencing[0] = Some(JointReferencing {
            back_off,
            ..referencing()
        });
        rig.pu = PowerUp::with_config(&rig.ctl, pc).unwrap();
        rig.step();
        rig.pu.enable(&mut rig.ctl).unwrap();
        let seen = rig.run(30_000);
        let q = rig.plant.borrow().q[0];
        (seen, q, rig.all_off())
    };
    let (seen, q, _) = run(0.1);
    assert_eq!(seen.last(), Some(&Stage::Ready), "{seen:?}");
    assert!(q > STOP + 0.05, "{q}");
    let (seen, q, off) = run(0.0);
    let Some(Stage::Refused(Refusal::Fault(f))) = seen.last() else {
        panic!("{seen:?}");
    };
    assert_eq!((f.kind, f.joint), (FaultKind::PositionLimit, Some(0)));
    assert!(q < STOP + 0.05 && off, "{q}");
}

/// An async board's power-up: this period's readings, the reference left
/// in `ReadingsToReference` and handed to the encoder after the step. The
/// same run as with the sensors themselves, to the bit.
#[test]
fn referencing_from_readings_matches_referencing_from_the_sensors() {
    use gearbot_fw::joints::{JointSensors, ReadingsToReference};
    let run = |readings: bool| {
        let mut rig = Rig::new(1.5, Some(referencing()), false);
        rig.step();
        rig.pu.enable(&mut rig.ctl).unwrap();
        let mut seen = Vec::new();
        for _ in 0..30_000 {
            let s = if readings {
                let mut r = ReadingsToReference::new(rig.sensors.read_all());
                let s = rig
                    .pu
                    .step(&mut rig.ctl, &mut r, &mut rig.drives, Some(24.0));
                if let Some(p) = r.reference[0] {
                    rig.sensors.0.reference_at(p).unwrap();
                }
                assert_eq!(r.reference[1], None);
                rig.plant.borrow_mut().advance();
                s
            } else {
                rig.step()
            };
            seen.push(s);
            if matches!(s, Stage::Ready | Stage::Refused(_)) {
                break;
            }
        }
        let q = rig.plant.borrow().q;
        (seen, q, rig.ctl.measured()[0].position)
    };
    let direct = run(false);
    let from_readings = run(true);
    assert_eq!(direct.0.last(), Some(&Stage::Ready));
    assert_eq!(from_readings, direct);
}

/// The model-sized run (what the board examples use) references the test
/// arm too, and ends inside the range; refused for a joint not in the
/// model or a position that is not finite.
#[test]
fn a_run_sized_from_the_model_references_the_arm() {
    let ctl: Controller<2> = Controller::new(config()).unwrap();
    let r =
        JointReferencing::from_model(ctl.model(), 0, Direction::Negative, -3.05, PERIOD).unwrap();
    // 5 % of 6 rad/s, 10 % of 800 N·m, backed off to 2 % of the 6 rad range inside.
    assert!((r.travel.speed - 0.3).abs() < 1e-6 && (r.travel.torque_limit - 80.0).abs() < 1e-3);
    assert!((r.back_off - (0.05 + 0.12)).abs() < 1e-5, "{}", r.back_off);
    assert!(
        JointReferencing::from_model(ctl.model(), 2, Direction::Negative, -3.05, PERIOD).is_none()
    );
    assert!(
        JointReferencing::from_model(ctl.model(), 0, Direction::Negative, f32::NAN, PERIOD)
            .is_none()
    );
    // On the test arm, its stop moved to -1 rad (`STOP`).
    let r = JointReferencing::from_model(ctl.model(), 0, Direction::Negative, STOP as f32, PERIOD)
        .unwrap();
    let mut rig = Rig::new(1.5, Some(r), false);
    rig.step();
    rig.pu.enable(&mut rig.ctl).unwrap();
    let seen = rig.run(60_000);
    assert_eq!(seen.last(), Some(&Stage::Ready), "{seen:?}");
    let truth = rig.plant.borrow().q[0];
    assert!((f64::from(rig.ctl.measured()[0].position) - truth).abs() < 1e-3);
}
