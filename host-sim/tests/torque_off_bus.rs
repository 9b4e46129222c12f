//! Torque off at speed against the simulated DC bus (issue 23 item 8):
//! `scenarios/fault_torque_off_at_speed*.toml`, the PUMA 560's shoulder
//! falling after its encoder fails, with the firmware's reaction and with
//! plain torque off. The bus is `[drive] bus_capacitance`'s `DcBus`, the
//! firmware reads its voltage.

mod common;

use common::run_scenario as run;
use gearbot_fw::SafetyState;
use host_sim::sim::RunOutput;

/// `(t, supply, |qd2|)` of every logged step from `from` s.
fn bus_and_speed(out: &RunOutput, from: f64) -> Vec<(f64, f64, f64)> {
    let t = out.log.column("t").unwrap();
    let v = out.log.column("supply").unwrap();
    let qd = out.log.column("qd2").unwrap();
    (0..t.len())
        .filter(|&k| t[k] >= from)
        .map(|k| (t[k], v[k], qd[k].abs()))
        .collect()
}

/// Joint 2's back-EMF reaches the 40 V bus at 40 / (0.25 · 107.815) rad/s.
const CROSSOVER: f64 = 40.0 / (0.25 * 107.815);

fn tripped_on_joint_2s_sensor(out: &RunOutput) {
    let s = &out.summary;
    let (t, first) = s.first_fault.clone().expect("latched");
    assert!(first.starts_with("Sensor (joint 2)"), "{first}");
    assert!((t - 0.502).abs() < 2e-3, "{t}");
    assert_eq!(s.final_state, SafetyState::TorqueOff, "{}", s.text());
}

/// Plain torque off: gravity has the shoulder past the back-EMF speed
/// within 0.4 s, the open bridge's diodes rectify it into the bus, and the
/// supply cannot take it back: the bus climbs from 40 V past 55 V.
#[test]
fn plain_torque_off_at_speed_pumps_the_bus() {
    let out = run("fault_torque_off_at_speed_plain");
    tripped_on_joint_2s_sensor(&out);
    let after = bus_and_speed(&out, 0.5);
    let peak_speed = after.iter().map(|r| r.2).fold(0.0, f64::max);
    let peak_bus = after.iter().map(|r| r.1).fold(0.0, f64::max);
    assert!(peak_speed > 1.4 * CROSSOVER, "{peak_speed} rad/s");
    assert!(peak_bus > 55.0, "{peak_bus} V");
}

/// The firmware's reaction: the shoulder's windings shorted (its sensor
/// is failing, so its speed is not known), the others shorted above their
/// back-EMF speed: the bus never leaves the supply's 40 V, and the shorted
/// winding brakes the shoulder to a slow creep.
#[test]
fn shorting_the_windings_at_torque_off_keeps_the_bus_at_the_supply() {
    let out = run("fault_torque_off_at_speed");
    tripped_on_joint_2s_sensor(&out);
    let after = bus_and_speed(&out, 0.5);
    let peak_bus = after.iter().map(|r| r.1).fold(0.0, f64::max);
    assert!(peak_bus <= 40.0 + 1e-6, "{peak_bus} V");
    let late = after.iter().filter(|r| r.0 >= 0.6);
    let creep = late.map(|r| r.2).fold(0.0, f64::max);
    assert!(creep < 0.1, "{creep} rad/s");
}
