//! What the shared firmware builder (`firmware::controller`, used by
//! host-sim in process and by the PIL image) takes from the drives for the
//! supervisor: a joint without a torque limit gets its drive's peak torque,
//! a joint with one keeps it, and the short-circuit speed is the drive's
//! back-EMF crossover, or none for a motor without back-EMF (its crossover
//! is infinite, which the supervisor's configuration would refuse).

use gearbot_core::{presets, Model};
use gearbot_fw::drivers::{MotorConfig, MotorElectrical};
use gearbot_pil::firmware;
use gearbot_pil::msg::{Estimator, JointSetup, Mode, SensorKind, Setup, SpeedOutput};

const SUPPLY: f32 = 48.0;

fn joint(back_emf_constant: f32) -> JointSetup {
    JointSetup {
        torque_constant: 0.5,
        back_emf_constant,
        resistance: 0.5,
        current_limit: 20.0,
        counts_per_rev: 4096,
        encoder_ratio: 1.0,
        zero_offset: 0,
        following_error: 0.5,
        stop_deceleration: 10.0,
        kp: 100.0,
        kd: 20.0,
        model_observer_bandwidth: 50.0,
        model_observer_dead_zone: 0.0,
        continuous_current: 0.0,
        thermal_time_constant: 0.0,
    }
}

fn setup(joints: [JointSetup; 2]) -> Setup<2> {
    Setup {
        period: 0.001,
        mode: Mode::ComputedTorque,
        friction_velocity_scale: None,
        sensor: SensorKind::Quadrature,
        observer_bandwidth: 200.0,
        observer_damping: 1.0,
        observer_output: SpeedOutput::Rate,
        estimator: Estimator::Sensor,
        compensate_disturbance: false,
        supply_voltage: SUPPLY,
        pwm_max_duty: 1000,
        following_error_time: 0.1,
        saturation_time: None,
        setpoint_timeout: None,
        deadline_ticks: None,
        sensor_failures: 3,
        stop_hold: 0.1,
        dynamic_braking: false,
        unchecked_limits_bench: false,
        plain_torque_off: false,
        supply_range: None,
        joints,
    }
}

/// The planar 2R preset with joint 1's torque limit removed.
fn model() -> Model<f32, 2> {
    let mut spec = presets::planar_2r_spec::<f32>(3).expect("preset");
    spec.joints[1].limits.torque = None;
    Model::new(&spec).expect("model")
}

fn drive(model: &Model<f32, 2>, j: usize, s: &Setup<2>) -> MotorConfig {
    let js = &s.joints[j];
    let electrical = MotorElectrical {
        torque_constant: js.torque_constant,
        back_emf_constant: js.back_emf_constant,
        resistance: js.resistance,
        supply_voltage: s.supply_voltage,
        current_limit: js.current_limit,
    };
    MotorConfig::from_model(model, j, electrical).expect("motor")
}

#[test]
fn the_builder_takes_the_missing_torque_limit_and_the_short_circuit_speed_from_the_drives() {
    let m = model();
    let own_limit = m.limits()[0].torque.expect("the preset's shoulder limit");
    let s = setup([joint(0.5), joint(0.5)]);
    let ctl = firmware::controller(m.clone(), &s).expect("builds");
    let sup = ctl.supervisor().config();
    assert_eq!(
        sup.torque_limits[0],
        Some(own_limit),
        "a robot's own limit is kept"
    );
    let peak = drive(&m, 1, &s).peak_joint_torque();
    assert!(peak.is_finite() && peak > 0.0);
    assert_eq!(
        sup.torque_limits[1],
        Some(peak),
        "no limit: the drive's peak"
    );
    for j in 0..2 {
        let crossover = drive(&m, j, &s).back_emf_crossover_speed();
        assert!(crossover.is_finite() && crossover > 0.0);
        assert_eq!(sup.short_circuit_speed[j], Some(crossover), "joint {j}");
    }
}

#[test]
fn a_motor_without_back_emf_has_no_short_circuit_speed_and_still_builds() {
    let m = model();
    let s = setup([joint(0.5), joint(0.0)]);
    assert_eq!(drive(&m, 1, &s).back_emf_crossover_speed(), f32::INFINITY);
    let ctl = firmware::controller(m.clone(), &s).expect("a motor without back-EMF is valid");
    let sup = ctl.supervisor().config();
    assert!(sup.short_circuit_speed[0].is_some());
    assert_eq!(sup.short_circuit_speed[1], None);
    // `plain_torque_off`: none on any joint.
    let plain = Setup {
        plain_torque_off: true,
        ..setup([joint(0.5), joint(0.5)])
    };
    let ctl = firmware::controller(m, &plain).expect("builds");
    assert_eq!(ctl.supervisor().config().short_circuit_speed, [None, None]);
}
