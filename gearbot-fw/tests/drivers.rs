//! Every driver against embedded-hal mocks, error paths included.

use embedded_hal::spi::{ErrorKind as SpiErrorKind, ErrorType, Operation, SpiDevice};
use embedded_hal_mock::eh1::digital::{Mock as PinMock, State, Transaction as PinT};
use embedded_hal_mock::eh1::pwm::{Mock as PwmMock, Transaction as PwmT};
use embedded_hal_mock::eh1::spi::{Mock as SpiMock, Transaction as SpiT};
use embedded_hal_mock::eh1::MockError;
use gearbot_fw::drivers::as5047p::{self, read_command, ANGLECOM};
use gearbot_fw::drivers::{
    As5047p, As5047pError, MotorConfig, MotorConfigError, MotorDriver, MotorElectrical, MotorError,
    QuadratureEncoder,
};
use gearbot_fw::hal::{
    ActuatorError, ActuatorErrorKind, Counter, CounterErrorKind, JointActuator, MotorEncoder,
    SensorError, SensorErrorKind,
};
use std::io::ErrorKind;

fn motor_config() -> MotorConfig {
    MotorConfig {
        gear_ratio: 10.0,
        efficiency: 0.9,
        electrical: MotorElectrical {
            torque_constant: 0.1,
            back_emf_constant: 0.1,
            resistance: 1.0,
            supply_voltage: 24.0,
            current_limit: 10.0,
        },
        invert: false,
        efficiency_speed_scale: 0.3,
    }
}

/// Expectations of `MotorDriver::new`: read max duty, duty 0, enable low.
fn init(max: u16) -> Vec<PwmT> {
    vec![PwmT::max_duty_cycle(max), PwmT::set_duty_cycle(0)]
}

#[test]
fn motor_torque_to_duty_chain() {
    let c = motor_config();
    // tau = 5 N·m at qd = 1 rad/s, motoring: tau_m = 5 / (10 · 0.9),
    // i = tau_m / 0.1, V = 1 Ω · i + 0.1 · 10 · 1, duty = V / 24 · 1000.
    let i = 5.0 / 9.0 / 0.1;
    let v = i + 1.0;
    let duty = (v / 24.0 * 1000.0_f32).round() as u16;
    let mut pwm = PwmMock::new(&[init(1000), vec![PwmT::set_duty_cycle(duty)]].concat());
    let mut dir = PinMock::new(&[PinT::set(State::High)]);
    let mut en = PinMock::new(&[PinT::set(State::Low), PinT::set(State::High)]);
    let mut m = MotorDriver::new(pwm.clone(), dir.clone(), en.clone(), c).unwrap();
    let applied = m.set_torque(5.0, 1.0).unwrap();
    assert!(!applied.saturation.any());
    assert!((applied.torque - 5.0).abs() < 1e-4, "{applied:?}");
    pwm.done();
    dir.done();
    en.done();
}

#[test]
fn motor_negative_torque_sets_direction_low_and_enables_once() {
    let c = motor_config();
    let cmd_duty = |tau: f32| {
        // At rest: no back-EMF, and the efficiency blend is half way
        // between motoring (1/η) and back-driven (η).
        let i = tau.abs() * (0.5 / 0.9 + 0.5 * 0.9) / 10.0 / 0.1;
        (i / 24.0 * 1000.0_f32).round() as u16
    };
    let mut pwm = PwmMock::new(
        &[
            init(1000),
            vec![
                PwmT::set_duty_cycle(cmd_duty(-3.0)),
                PwmT::set_duty_cycle(cmd_duty(-2.0)),
                PwmT::set_duty_cycle(0),
            ],
        ]
        .concat(),
    );
    let mut dir = PinMock::new(&[PinT::set(State::Low), PinT::set(State::Low)]);
    let mut en = PinMock::new(&[
        PinT::set(State::Low),
        PinT::set(State::High),
        PinT::set(State::Low),
    ]);
    let mut m = MotorDriver::new(pwm.clone(), dir.clone(), en.clone(), c).unwrap();
    m.set_torque(-3.0, 0.0).unwrap();
    m.set_torque(-2.0, 0.0).unwrap();
    m.disable().unwrap();
    pwm.done();
    dir.done();
    en.done();
}

/// The applied torque `command` reports is `MotorConfig::joint_torque` of
/// the delivered motor torque (the driver reuses the command's efficiency
/// blend unless the voltage clamp acts): within a few ulp, over both signs
/// of the gear ratio, the blend band, current and voltage saturation.
#[test]
fn motor_applied_torque_is_joint_torque_of_delivered_current() {
    for gear_ratio in [10.0f32, -7.5] {
        let c = MotorConfig {
            gear_ratio,
            ..motor_config()
        };
        let mut pwm = PwmMock::new(&init(1000));
        let mut dir = PinMock::new(&[]);
        let mut en = PinMock::new(&[PinT::set(State::Low)]);
        let m = MotorDriver::new(pwm.clone(), dir.clone(), en.clone(), c).unwrap();
        let (mut current, mut voltage, mut plain) = (0, 0, 0);
        for t in -40..=40 {
            for v in -60..=60 {
                let (tau, qd) = (t as f32 * 0.5, (v * i32::abs(v)) as f32 * 0.01);
                let cmd = m.command(tau, qd).unwrap();
                let s = cmd.applied.saturation;
                let i = if s.voltage {
                    (cmd.voltage - 0.1 * gear_ratio * qd) / 1.0
                } else if s.current {
                    10.0f32.copysign(tau * gear_ratio)
                } else {
                    c.motor_torque(tau, qd) / 0.1
                };
                let want = c.joint_torque(i * 0.1, qd);
                let tol = 1e-5 * want.abs().max(1.0);
                assert!(
                    (cmd.applied.torque - want).abs() <= tol,
                    "tau {tau} qd {qd}: {cmd:?} vs {want}"
                );
                match (s.current, s.voltage) {
                    (_, true) => voltage += 1,
                    (true, false) => current += 1,
                    (false, false) => {
                        plain += 1;
                        assert!((cmd.applied.torque - tau).abs() <= 1e-5 * tau.abs().max(1.0));
                    }
                }
            }
        }
        assert!(
            current > 0 && voltage > 0 && plain > 0,
            "{current} {voltage} {plain}"
        );
        pwm.done();
        dir.done();
        en.done();
    }
}

#[test]
fn motor_current_and_voltage_saturation_are_reported() {
    let c = motor_config();
    let mut pwm = PwmMock::new(&init(1000));
    let mut dir = PinMock::new(&[]);
    let mut en = PinMock::new(&[PinT::set(State::Low)]);
    let m = MotorDriver::new(pwm.clone(), dir.clone(), en.clone(), c).unwrap();
    // 20 N·m wants 22 A > 10 A: current limit, 10 V, not voltage-limited.
    let cmd = m.command(20.0, 0.0).unwrap();
    assert!(cmd.applied.saturation.current && !cmd.applied.saturation.voltage);
    assert!((cmd.voltage - 10.0).abs() < 1e-5);
    // At rest the efficiency blend is half way: τ = K_t i k / (½/η + ½η).
    assert!((cmd.applied.torque - 10.0 * 0.1 * 10.0 / (0.5 / 0.9 + 0.45)).abs() < 1e-4);
    // Fast motion: back-EMF 0.1 · 10 · 30 = 30 V > 24 V.
    let cmd = m.command(1.0, 30.0).unwrap();
    assert!(cmd.applied.saturation.voltage);
    assert_eq!(cmd.duty, 1000);
    assert!((cmd.voltage - 24.0).abs() < 1e-5);
    // At the clamped voltage the current is (24 − 30)/1 = −6 A: braking.
    assert!(cmd.applied.torque < 0.0);
    assert!(m.command(f32::NAN, 0.0).is_none());
    pwm.done();
    dir.done();
    en.done();
}

#[test]
fn motor_power_balance_matches_gearbot_core() {
    let model = gearbot_core::presets::puma560::<f32>().unwrap();
    let electrical = motor_config().electrical;
    let tau = [10.0, -20.0, 5.0, -1.0, 0.5, 0.2];
    let qd = [1.0, 1.0, -1.0, -1.0, 0.0, 2.0];
    let expected = gearbot_core::algorithm::motor_torques(&model, &tau, &qd);
    for j in 0..6 {
        let c = MotorConfig::from_model(&model, j, electrical).unwrap();
        let got = c.motor_torque(tau[j], qd[j]);
        assert!((got - expected[j]).abs() <= 1e-6 * expected[j].abs().max(1.0));
        assert!((c.joint_torque(got, qd[j]) - tau[j]).abs() < 1e-4);
    }
    assert_eq!(
        MotorConfig::from_model(&model, 6, electrical),
        Err(MotorConfigError::Joint)
    );
}

#[test]
fn motor_config_is_validated() {
    let bad = |f: fn(&mut MotorConfig)| {
        let mut c = motor_config();
        f(&mut c);
        c.validate().unwrap_err()
    };
    assert_eq!(bad(|c| c.gear_ratio = 0.0), MotorConfigError::GearRatio);
    assert_eq!(
        bad(|c| c.gear_ratio = f32::NAN),
        MotorConfigError::GearRatio
    );
    assert_eq!(bad(|c| c.efficiency = 1.1), MotorConfigError::Efficiency);
    assert_eq!(
        bad(|c| c.efficiency = f32::NAN),
        MotorConfigError::Efficiency
    );
    assert_eq!(
        bad(|c| c.electrical.torque_constant = 0.0),
        MotorConfigError::TorqueConstant
    );
    assert_eq!(
        bad(|c| c.electrical.back_emf_constant = -1.0),
        MotorConfigError::BackEmfConstant
    );
    assert_eq!(
        bad(|c| c.electrical.resistance = f32::NAN),
        MotorConfigError::Resistance
    );
    assert_eq!(
        bad(|c| c.electrical.supply_voltage = -24.0),
        MotorConfigError::SupplyVoltage
    );
    assert_eq!(
        bad(|c| c.electrical.current_limit = f32::INFINITY),
        MotorConfigError::CurrentLimit
    );
    // A refused configuration does not touch the hardware.
    let mut pwm = PwmMock::new(&[]);
    let mut pin = PinMock::new(&[]);
    let mut c = motor_config();
    c.electrical.resistance = 0.0;
    assert!(MotorDriver::new(pwm.clone(), pin.clone(), pin.clone(), c).is_err());
    // Zero max duty is refused.
    let mut pwm0 = PwmMock::new(&[PwmT::max_duty_cycle(0)]);
    let r = MotorDriver::new(pwm0.clone(), pin.clone(), pin.clone(), motor_config());
    assert_eq!(r.unwrap_err(), MotorConfigError::ZeroMaxDuty);
    pwm.done();
    pwm0.done();
    pin.done();
}

#[test]
fn motor_pwm_and_pin_errors() {
    let err = MockError::Io(ErrorKind::Other);
    let mut pwm = PwmMock::new(
        &[
            init(1000),
            vec![
                PwmT::set_duty_cycle(21).with_error(err.clone()),
                PwmT::set_duty_cycle(0),
            ],
        ]
        .concat(),
    );
    let mut dir = PinMock::new(&[
        PinT::set(State::High),
        PinT::set(State::High).with_error(err.clone()),
    ]);
    let mut en = PinMock::new(&[PinT::set(State::Low), PinT::set(State::Low)]);
    let mut m = MotorDriver::new(pwm.clone(), dir.clone(), en.clone(), motor_config()).unwrap();
    let e = m.set_torque(0.5, 0.0).unwrap_err();
    assert!(matches!(e, MotorError::Pwm(_)));
    assert_eq!(e.kind(), ActuatorErrorKind::Pwm);
    let e = m.set_torque(0.5, 0.0).unwrap_err();
    assert_eq!(e.kind(), ActuatorErrorKind::Pin);
    // A non-finite command removes torque and reports it.
    let e = m.set_torque(f32::NAN, 0.0).unwrap_err();
    assert_eq!(e.kind(), ActuatorErrorKind::NonFinite);
    pwm.done();
    dir.done();
    en.done();
}

// ---------------------------------------------------------------- AS5047P

/// A response frame with correct even parity over 16 bits.
fn response(data: u16, error_flag: bool) -> u16 {
    let f = (data & 0x3FFF) | if error_flag { 1 << 14 } else { 0 };
    if f.count_ones() % 2 == 1 {
        f | 0x8000
    } else {
        f
    }
}

fn frame(cmd: u16, resp: u16) -> Vec<SpiT<u16>> {
    vec![
        SpiT::transaction_start(),
        SpiT::transfer_in_place(vec![cmd], vec![resp]),
        SpiT::transaction_end(),
    ]
}

#[test]
fn as5047p_command_frames() {
    // ANGLECOM read: 0x3FFF | R/W = 0x7FFF, 15 ones → parity bit set.
    assert_eq!(read_command(ANGLECOM), 0xFFFF);
    // ERRFL read: 0x4001, two ones → parity clear.
    assert_eq!(read_command(as5047p::ERRFL), 0x4001);
    assert_eq!(read_command(as5047p::NOP), 0xC000);
}

/// A delay that records every wait (the chip-select high time).
#[derive(Clone, Default)]
struct Waits(std::rc::Rc<std::cell::RefCell<Vec<u32>>>);
impl embedded_hal::delay::DelayNs for Waits {
    fn delay_ns(&mut self, ns: u32) {
        self.0.borrow_mut().push(ns);
    }
}

/// `DIAAGC` of a healthy chip: offset loop ready, AGC at mid-scale.
const DIAAGC_OK: u16 = as5047p::DIAAGC_LF | 0x80;
/// The `DIAAGC` read command frame.
const DIAAGC_CMD: u16 = read_command(as5047p::DIAAGC);

#[test]
fn as5047p_reads_angle_and_diagnostics_with_three_frames_and_cs_gaps() {
    let angle = 0x1234;
    let mut spi = SpiMock::new(
        &[
            frame(DIAAGC_CMD, response(0x0AAA, false)), // reply to an older command
            frame(0xFFFF, response(DIAAGC_OK, false)),
            frame(0xFFFF, response(angle, false)),
        ]
        .concat(),
    );
    let waits = Waits::default();
    let mut enc = As5047p::new(spi.clone(), waits.clone());
    assert_eq!(enc.read_angle().unwrap(), angle);
    spi.done();
    // Chip select high ≥ 350 ns after every frame.
    assert_eq!(*waits.0.borrow(), vec![350, 350, 350]);
    // A smaller setting is raised to the datasheet's minimum.
    enc.set_cs_high_ns(10);
    enc.wait_power_up();
    assert_eq!(waits.0.borrow().last(), Some(&10_000_000));
}

#[test]
fn as5047p_parity_error() {
    let good = response(0x0100, false);
    let mut spi = SpiMock::new(
        &[
            frame(DIAAGC_CMD, 0),
            frame(0xFFFF, response(DIAAGC_OK, false)),
            frame(0xFFFF, good ^ 0x0001),
        ]
        .concat(),
    );
    let mut enc = As5047p::new(spi.clone(), Waits::default());
    let e = enc.read_raw().unwrap_err();
    assert_eq!(
        e,
        As5047pError::Parity {
            frame: good ^ 0x0001
        }
    );
    assert_eq!(e.kind(), SensorErrorKind::Parity);
    spi.done();
}

#[test]
fn as5047p_error_flag_is_cleared_so_the_next_read_is_good() {
    let flagged = response(0x0000, true);
    let mut spi = SpiMock::new(
        &[
            frame(DIAAGC_CMD, 0),
            frame(0xFFFF, response(DIAAGC_OK, false)),
            frame(0xFFFF, flagged),
            // The driver reads ERRFL at once, which clears the flag.
            frame(0x4001, response(0, false)),
            frame(0xC000, response(0b100, false)), // ERRFL: parity error
            // The next read is good again: one glitch costs one read.
            frame(DIAAGC_CMD, 0),
            frame(0xFFFF, response(DIAAGC_OK, false)),
            frame(0xFFFF, response(0x0321, false)),
        ]
        .concat(),
    );
    let mut enc = As5047p::new(spi.clone(), Waits::default());
    let e = enc.read_angle().unwrap_err();
    assert_eq!(
        e,
        As5047pError::ErrorFlag {
            frame: flagged,
            errfl: Some(0b100)
        }
    );
    assert_eq!(e.kind(), SensorErrorKind::ErrorFlag);
    assert_eq!(enc.read_angle().unwrap(), 0x0321);
    spi.done();
}

#[test]
fn as5047p_stuck_bus_is_not_an_angle() {
    // MISO stuck low: every frame 0x0000 (even parity, no flag, angle 0).
    let mut spi =
        SpiMock::new(&[frame(DIAAGC_CMD, 0), frame(0xFFFF, 0), frame(0xFFFF, 0)].concat());
    let mut enc = As5047p::new(spi.clone(), Waits::default());
    let e = enc.read_angle().unwrap_err();
    assert_eq!(e, As5047pError::StuckBus { frame: 0 });
    assert_eq!(e.kind(), SensorErrorKind::Bus);
    spi.done();
    // Paired: a true angle of 0 from a live chip (DIAAGC non-zero) is fine.
    let mut spi = SpiMock::new(
        &[
            frame(DIAAGC_CMD, 0),
            frame(0xFFFF, response(DIAAGC_OK, false)),
            frame(0xFFFF, 0),
        ]
        .concat(),
    );
    let mut enc = As5047p::new(spi.clone(), Waits::default());
    assert_eq!(enc.read_angle().unwrap(), 0);
    spi.done();
    // MISO stuck high: 0xFFFF passes parity; it is refused.
    let mut spi = SpiMock::new(
        &[
            frame(DIAAGC_CMD, 0xFFFF),
            frame(0xFFFF, 0xFFFF),
            frame(0xFFFF, 0xFFFF),
        ]
        .concat(),
    );
    let mut enc = As5047p::new(spi.clone(), Waits::default());
    assert_eq!(
        enc.read_angle().unwrap_err(),
        As5047pError::StuckBus { frame: 0xFFFF }
    );
    spi.done();
}

#[test]
fn as5047p_magnet_and_cordic_diagnostics() {
    for (bit, name) in [
        (as5047p::DIAAGC_MAGH, "MAGH"),
        (as5047p::DIAAGC_MAGL, "MAGL"),
        (as5047p::DIAAGC_COF, "COF"),
    ] {
        let d = DIAAGC_OK | bit;
        let mut spi = SpiMock::new(
            &[
                frame(DIAAGC_CMD, 0),
                frame(0xFFFF, response(d, false)),
                frame(0xFFFF, response(0x0100, false)),
            ]
            .concat(),
        );
        let mut enc = As5047p::new(spi.clone(), Waits::default());
        assert_eq!(
            enc.read_angle().unwrap_err(),
            As5047pError::Diagnostic { diaagc: d },
            "{name}"
        );
        spi.done();
    }
    // Offset loop not ready (LF clear): not yet a valid angle.
    assert_eq!(
        as5047p::check_diaagc(0x80),
        Err(As5047pError::Diagnostic { diaagc: 0x80 })
    );
    assert_eq!(as5047p::check_diaagc(DIAAGC_OK), Ok(()));
}

/// An SPI device that fails every transaction (the mock cannot inject errors).
struct FailingSpi;
impl ErrorType for FailingSpi {
    type Error = SpiErrorKind;
}
impl SpiDevice<u16> for FailingSpi {
    fn transaction(&mut self, _: &mut [Operation<'_, u16>]) -> Result<(), SpiErrorKind> {
        Err(SpiErrorKind::ModeFault)
    }
}

#[test]
fn as5047p_spi_failure() {
    let mut enc = As5047p::new(FailingSpi, Waits::default());
    let e = enc.read_angle().unwrap_err();
    assert_eq!(e, As5047pError::Spi(SpiErrorKind::ModeFault));
    assert_eq!(e.kind(), SensorErrorKind::Bus);
    assert_eq!(enc.raw_bits(), 14);
}

#[test]
fn as5047p_decode_checks_parity_before_flag() {
    // Flag set but parity wrong: a corrupted frame, reported as parity.
    let f = response(0x0002, true) ^ 0x8000;
    assert!(matches!(
        as5047p::decode(f),
        Err(As5047pError::Parity { .. })
    ));
    assert_eq!(as5047p::decode(response(0x3FFF, false)), Ok(0x3FFF));
}

// ------------------------------------------------------------- quadrature

/// A 16-bit timer in encoder mode, scripted.
struct ScriptedCounter {
    values: Vec<Result<u32, CounterErrorKind>>,
}
impl Counter for ScriptedCounter {
    type Error = CounterErrorKind;
    const BITS: u32 = 16;
    fn count(&mut self) -> Result<u32, CounterErrorKind> {
        self.values.remove(0)
    }
}

#[test]
fn quadrature_reads_counter_and_reports_errors() {
    let mut q = QuadratureEncoder::new(ScriptedCounter {
        values: vec![Ok(65_530), Err(CounterErrorKind::NotRunning)],
    });
    assert_eq!(q.raw_bits(), 16);
    assert_eq!(q.read_raw().unwrap(), 65_530);
    let e = q.read_raw().unwrap_err();
    assert_eq!(e.kind(), SensorErrorKind::Counter);
    assert_eq!(e.0, CounterErrorKind::NotRunning);
}

#[test]
fn quadrature_counter_wrap_is_unwrapped() {
    use gearbot_fw::sensing::MultiTurn;
    // Up through the wrap, then down through it again.
    let raw = [65_500, 65_535, 0, 40, 65_520, 100];
    let mut q = QuadratureEncoder::new(ScriptedCounter {
        values: raw.iter().map(|&r| Ok(r)).collect(),
    });
    let mut mt = MultiTurn::new(q.raw_bits());
    let counts: Vec<i64> = (0..raw.len())
        .map(|_| mt.update(q.read_raw().unwrap()))
        .collect();
    assert_eq!(counts, vec![65_500, 65_535, 65_536, 65_576, 65_520, 65_636]);
}

#[test]
fn motor_config_comes_from_the_model_in_one_call() {
    use gearbot_fw::drivers::DEFAULT_EFFICIENCY_SPEED_SCALE;
    let model = gearbot_core::presets::puma560::<f32>().unwrap();
    let motors: [MotorElectrical; 6] = core::array::from_fn(|j| MotorElectrical {
        current_limit: 1.0 + j as f32,
        ..motor_config().electrical
    });
    let all = MotorConfig::all_from_model(&model, &motors);
    for (j, c) in all.iter().enumerate() {
        assert_eq!(*c, MotorConfig::from_model(&model, j, motors[j]).unwrap());
        assert_eq!(c.gear_ratio, model.gear_ratios()[j]);
        assert_eq!(c.efficiency, model.efficiencies()[j]);
        assert_eq!(c.electrical, motors[j]);
        assert!(!c.invert);
        assert_eq!(c.efficiency_speed_scale, DEFAULT_EFFICIENCY_SPEED_SCALE);
        c.validate().unwrap();
    }
    // The PUMA's gear ratios differ per joint, so the joints were not mixed up.
    assert_ne!(all[0].gear_ratio, all[3].gear_ratio);
}
