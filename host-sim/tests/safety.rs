//! Issue 15's fault scenarios (`scenarios/fault_*.toml`) in closed loop:
//! each fault detected in its stated time with its reaction, each paired
//! with a no-trip case (the same run with the fault shortened or weakened),
//! and a brake that holds a loaded arm after a torque-off fault.

mod common;

use common::load_scenario as load;
use gearbot_fw::SafetyState;
use host_sim::scenario::{FaultKindSpec, Resolved};
use host_sim::sim::{self, RunOutput};

fn run(r: &Resolved) -> RunOutput {
    sim::run(r, false).unwrap()
}

/// The first fault's time and text, or `None`.
fn first(out: &RunOutput) -> Option<(f64, String)> {
    out.summary.first_fault.clone()
}

/// The same scenario with its (single) event ending at `until`.
fn shortened(name: &str, until: f64) -> Resolved {
    let mut r = load(name);
    r.scenario.events[0].get_mut().until = Some(until);
    r
}

/// Trips with `expect` within `within` s of 0.3 s, ends torque off; the
/// same fault for 2 ms (two reads, `sensor_failures` is 3) trips nothing.
fn trips_and_brief_is_bridged(name: &str, expect: &str, within: f64) {
    let out = run(&load(name));
    let (t, f) = first(&out).unwrap_or_else(|| panic!("{name}: no fault"));
    assert_eq!(f, expect, "{name}");
    assert!((0.3..=0.3 + within).contains(&t), "{name}: at {t}");
    assert_eq!(out.summary.final_state, SafetyState::TorqueOff, "{name}");
    let brief = run(&shortened(name, 0.3015));
    assert!(
        first(&brief).is_none(),
        "{name}: 2 ms must be bridged\n{}",
        brief.summary.text()
    );
    assert_eq!(brief.summary.final_state, SafetyState::Running);
}

#[test]
fn miso_stuck_low_is_a_bus_fault_not_angle_zero() {
    trips_and_brief_is_bridged("fault_miso_stuck_low", "Sensor (joint 1) [Bus]", 0.0035);
}

#[test]
fn weak_magnet_is_refused_by_the_diaagc_check() {
    trips_and_brief_is_bridged("fault_magnet_weak", "Sensor (joint 2) [ErrorFlag]", 0.0035);
}

#[test]
fn one_frame_error_flag_is_cleared_and_bridged() {
    let out = run(&load("fault_encoder_error_flag_once"));
    assert!(first(&out).is_none(), "{}", out.summary.text());
    assert_eq!(out.summary.final_state, SafetyState::Running);
    // Paired: the same flag held on trips (the shipped persistent case).
    let held = run(&load("fault_encoder_error_flag"));
    assert_eq!(first(&held).unwrap().1, "Sensor (joint 1) [ErrorFlag]");
    // The tracking error across the bridged read stays small.
    for j in &out.summary.joints {
        assert!(j.peak_error < 5e-3, "{}", out.summary.text());
    }
}

#[test]
fn driver_fault_removes_torque_in_the_same_step() {
    let out = run(&load("fault_driver_fault"));
    let (t, f) = first(&out).unwrap();
    assert_eq!(f, "DriverFault (joint 2)");
    assert!((t - 0.3).abs() < 1e-9, "{t}");
    assert_eq!(out.summary.final_state, SafetyState::TorqueOff);
    // Paired: the same run without the event tracks to the end.
    let mut r = load("fault_driver_fault");
    r.scenario.events.clear();
    let calm = run(&r);
    assert!(first(&calm).is_none(), "{}", calm.summary.text());
}

#[test]
fn overvoltage_trips_after_three_samples_and_51_volts_does_not() {
    let out = run(&load("fault_supply_overvoltage"));
    let (t, f) = first(&out).unwrap();
    assert_eq!(f, "Overvoltage at supply 60.00 V (range [20, 52] V)");
    assert!((0.3..=0.3025).contains(&t), "{t}");
    assert_eq!(out.summary.final_state, SafetyState::TorqueOff);
    let mut r = load("fault_supply_overvoltage");
    {
        let e = r.scenario.events[0].get_mut();
        let f = e.fault.as_mut().unwrap();
        assert_eq!(f.kind, FaultKindSpec::SupplyOvervoltage);
        f.voltage = Some(51.0);
    }
    let ok = run(&r);
    assert!(first(&ok).is_none(), "{}", ok.summary.text());
}

/// Joint positions (true, plant) at the first logged time ≥ `t`.
fn q_at(out: &RunOutput, t: f64) -> [f64; 2] {
    let ts = out.log.column("t").unwrap();
    let k = ts.iter().position(|x| *x >= t - 1e-9).unwrap();
    [0, 1].map(|j| out.log.column(&format!("q{}", j + 1)).unwrap()[k])
}

#[test]
fn brake_holds_a_loaded_arm_after_a_torque_off_fault() {
    let out = run(&load("fault_brake_holds"));
    let (t, f) = first(&out).unwrap();
    assert_eq!(f, "Sensor (joint 1) [Bus]");
    assert_eq!(out.summary.final_state, SafetyState::TorqueOff);
    // From 0.1 s after the fault to the end (1.1 s later) the arm does not
    // move: the brakes stick.
    let (a, b) = (q_at(&out, t + 0.1), q_at(&out, 1.499));
    for j in 0..2 {
        assert!(
            (a[j] - b[j]).abs() < 1e-6,
            "joint {j}: {} -> {}",
            a[j],
            b[j]
        );
    }
    // While slipping it moved little: under 0.1 rad from the fault.
    let at = q_at(&out, t);
    for j in 0..2 {
        assert!(
            (at[j] - b[j]).abs() < 0.1,
            "joint {j}: {} -> {}",
            at[j],
            b[j]
        );
    }
    // Paired: no brakes, the same fault drops the arm.
    let mut r = load("fault_brake_holds");
    r.scenario.drive.brake_holding_torque = None;
    let dropped = run(&r);
    let (a, b) = (q_at(&dropped, t), q_at(&dropped, 1.499));
    assert!(
        (0..2).any(|j| (a[j] - b[j]).abs() > 0.5),
        "without brakes the arm falls: {a:?} -> {b:?}"
    );
    // And a brake too weak for the load slips all the way.
    let mut r = load("fault_brake_holds");
    r.scenario.drive.brake_holding_torque = Some(20.0);
    let weak = run(&r);
    let (a, b) = (q_at(&weak, t), q_at(&weak, 1.499));
    assert!((0..2).any(|j| (a[j] - b[j]).abs() > 0.5), "{a:?} -> {b:?}");
}

/// The simulated AS5047P checks the chip-select high time: the firmware's
/// driver waits ≥ 350 ns between frames (no violation), a driver given a
/// delay that does not wait would violate it on every frame after the first.
#[test]
fn as5047p_driver_keeps_chip_select_high_long_enough() {
    use gearbot_fw::drivers::As5047p;
    use host_sim::hw::SimAs5047p;
    let (dev, state) = SimAs5047p::new(1.0, 0.0, 1);
    let delay = dev.delay();
    let mut drv = As5047p::new(dev, delay);
    for _ in 0..10 {
        drv.read_angle().unwrap();
    }
    assert_eq!(state.borrow().cs_violations, 0);
    assert_eq!(state.borrow().frames, 30, "three frames per read");
    // Paired: the same chip behind a delay that does not wait.
    struct NoWait;
    impl embedded_hal::delay::DelayNs for NoWait {
        fn delay_ns(&mut self, _: u32) {}
    }
    let (dev, state) = SimAs5047p::new(1.0, 0.0, 1);
    let _timed = dev.delay();
    let mut bad = As5047p::new(dev, NoWait);
    let _ = bad.read_angle();
    assert!(state.borrow().cs_violations >= 2);
}

/// A swapped motor lead is found at power-up: the firmware refuses to arm,
/// nothing is driven, the brakes hold the arm where it was. Paired: the
/// same board wired right passes, arms and plays the move without a fault.
#[test]
fn reversed_motor_lead_fails_commissioning_and_the_firmware_refuses_to_arm() {
    let out = run(&load("fault_reversed_lead"));
    let s = &out.summary;
    assert_eq!(
        s.commissioning,
        "joint 2 failed its polarity check (Reversed): refused to arm",
        "{}",
        s.text()
    );
    assert_eq!(s.final_state, SafetyState::Disarmed);
    assert!(first(&out).is_none(), "{}", s.text());
    let states = out.log.column("state").unwrap();
    assert!(states.iter().all(|x| *x == 0.0), "never armed");
    let taus = [1, 2].map(|j| out.log.column(&format!("tau_cmd{j}")).unwrap());
    assert!(
        taus.iter().all(|t| t.iter().all(|x| *x == 0.0)),
        "never driven"
    );
    let (a, b) = (q_at(&out, 0.0), q_at(&out, 1.499));
    for j in 0..2 {
        assert!(
            (a[j] - b[j]).abs() < 1e-6,
            "joint {j}: {} -> {}",
            a[j],
            b[j]
        );
    }

    let mut r = load("fault_reversed_lead");
    r.scenario.drive.reversed_leads.clear();
    let ok = run(&r);
    let s = &ok.summary;
    assert!(s.commissioning.starts_with("passed"), "{}", s.text());
    assert_eq!(s.final_state, SafetyState::Running, "{}", s.text());
    assert!(first(&ok).is_none(), "{}", s.text());
    // It reached the move's end: the tracking error stays small.
    assert!(s.joints.iter().all(|j| j.peak_error < 0.01), "{}", s.text());
}
