//! Closed-loop scenarios: the firmware (Controller, drivers, encoders)
//! against the simulated arm. Each runs a shipped file from `scenarios/`.

mod common;
use common::{run_scenario as run, scenario_file as file};
use gearbot_fw::SafetyState;
use host_sim::scenario::{self, Scenario};
use host_sim::sim::{self, RunOutput};
use std::path::Path;

/// Largest |error| of joint `j` over the rows with `t` in `[from, to]`.
fn peak_error(out: &RunOutput, j: usize, from: f64, to: f64) -> f64 {
    let t = out.log.column("t").unwrap();
    let e = out.log.column(&format!("error{}", j + 1)).unwrap();
    t.iter()
        .zip(&e)
        .filter(|(t, _)| **t >= from && **t <= to)
        .map(|(_, e)| e.abs())
        .fold(0.0, f64::max)
}

/// The stated bound of the README: on the default scenario (AS5047P on the
/// motor, 2:1 sun-to-ring ratio, so 1 LSB = 0.19 mrad of joint angle) the
/// true tracking error stays under 2 mrad peak and 1 mrad RMS on both
/// joints, no drive saturates and no fault trips.
#[test]
fn default_scenario_tracks_within_bound() {
    let out = run("default");
    let s = &out.summary;
    assert_eq!(s.final_state, SafetyState::Running, "{}", s.text());
    assert!(s.first_fault.is_none(), "{}", s.text());
    for j in &s.joints {
        assert!(j.peak_error < 2e-3, "{}", s.text());
        assert!(j.rms_error < 1e-3, "{}", s.text());
        assert_eq!(j.saturation_steps, 0, "{}", s.text());
    }
    assert!((s.sim_time - 1.5).abs() < 1e-9);
    // The built-in default equals the shipped file.
    let builtin = scenario::load(None).unwrap();
    let shipped = scenario::load(Some(&file("default"))).unwrap();
    assert_eq!(builtin.scenario.trajectory, shipped.scenario.trajectory);
    assert_eq!(builtin.spec, shipped.spec);
}

#[test]
fn payload_change_recovers() {
    let out = run("payload_change");
    let s = &out.summary;
    assert!(s.first_fault.is_none(), "{}", s.text());
    // Before the payload: as the default.
    for j in 0..2 {
        assert!(peak_error(&out, j, 0.0, 0.39) < 2e-3);
    }
    // After it: bounded well inside the following-error limit (0.1 rad), and
    // settled at the end to the steady offset of the unmodelled gravity
    // (Δg / (Kp M), no integrator in computed torque): under 15 mrad.
    for j in 0..2 {
        assert!(peak_error(&out, j, 0.4, 1.5) < 0.05, "{}", s.text());
        assert!(peak_error(&out, j, 1.3, 1.5) < 15e-3, "{}", s.text());
    }
}

#[test]
fn disturbance_recovers() {
    let out = run("disturbance");
    let s = &out.summary;
    assert!(s.first_fault.is_none(), "{}", s.text());
    let during = (0..2)
        .map(|j| peak_error(&out, j, 0.4, 0.6))
        .fold(0.0, f64::max);
    assert!(during > 5e-3, "the disturbance must show: {during}");
    for j in 0..2 {
        // Back to the undisturbed level after the disturbance is gone.
        assert!(peak_error(&out, j, 0.8, 1.5) < 2e-3, "{}", s.text());
    }
}

#[test]
fn quadrature_with_command_delay_tracks() {
    let out = run("quadrature");
    let s = &out.summary;
    assert!(s.first_fault.is_none(), "{}", s.text());
    for j in &s.joints {
        assert!(j.peak_error < 5e-3, "{}", s.text());
    }
}

#[test]
fn seed_reproduces_and_changes_noise() {
    let path = file("noisy_encoder");
    let text = std::fs::read_to_string(&path).unwrap();
    let a = sim::run(&scenario::load(Some(&path)).unwrap(), false).unwrap();
    let b = sim::run(&scenario::load(Some(&path)).unwrap(), false).unwrap();
    assert_eq!(a.log.rows, b.log.rows, "same seed, same run");
    let other = text.replace("seed = 1", "seed = 2");
    let sc = Scenario::parse(&path, &other)
        .unwrap()
        .resolve(&path, &other)
        .unwrap();
    let c = sim::run(&sc, false).unwrap();
    assert_ne!(a.log.rows, c.log.rows, "another seed, other noise");
    assert!(c.summary.first_fault.is_none(), "{}", c.summary.text());
}

/// `resolve` writes a scenario that reproduces the run exactly.
#[test]
fn resolved_scenario_reproduces_the_run() {
    let r = scenario::load(Some(&file("payload_change"))).unwrap();
    let text = host_sim::cli::resolved_text(&r);
    let p = Path::new("resolved.toml");
    let again = Scenario::parse(p, &text)
        .unwrap()
        .resolve(p, &text)
        .unwrap();
    assert_eq!(again.scenario, r.scenario, "resolving is idempotent");
    assert_eq!(again.spec, r.spec);
    let (a, b) = (
        sim::run(&r, false).unwrap(),
        sim::run(&again, false).unwrap(),
    );
    assert_eq!(a.log.rows, b.log.rows);
}

/// Each injected fault ends in the supervisor's stated reaction, seen in
/// the log: the fault's bit in the `faults` column, and the `state` column
/// going Running → (Stopping →) TorqueOff.
struct Expect {
    scenario: &'static str,
    first: &'static str,
    /// Controlled stop (state 2) before torque off, or torque off at once.
    controlled_stop: bool,
    /// The fault must trip within this time after its injection at 0.3 s.
    within: f64,
}

const FAULTS: [Expect; 8] = [
    Expect {
        scenario: "fault_encoder_parity",
        first: "Sensor (joint 2) [Parity]",
        controlled_stop: false,
        within: 0.004,
    },
    Expect {
        scenario: "fault_encoder_error_flag",
        first: "Sensor (joint 1) [ErrorFlag]",
        controlled_stop: false,
        within: 0.004,
    },
    Expect {
        scenario: "fault_spi_failure",
        first: "Sensor (joint 1) [Bus]",
        controlled_stop: false,
        within: 0.004,
    },
    Expect {
        scenario: "fault_encoder_freeze",
        // Stale: the reading stands still while the reference moves it
        // several counts per period (5 ms), long before the following error.
        first: "Sensor (joint 2) [Stale]",
        controlled_stop: false,
        within: 0.006,
    },
    Expect {
        scenario: "fault_encoder_jump",
        // More counts than the joint can move in one period: the
        // plausibility check fails the reading, and a sensor fault is
        // torque off (no controlled stop from a state it cannot read).
        first: "Sensor (joint 1) [Implausible]",
        controlled_stop: false,
        within: 0.004,
    },
    Expect {
        scenario: "fault_supply_sag",
        first: "TorqueSaturation (joint 1)",
        // Saturation ends in a controlled stop by default (torque off coasts).
        controlled_stop: true,
        within: 0.2,
    },
    Expect {
        scenario: "fault_setpoint_timeout",
        first: "SetpointTimeout after 20 steps without a set-point",
        controlled_stop: true,
        within: 0.022,
    },
    Expect {
        scenario: "fault_deadline_overrun",
        first: "DeadlineOverrun after a step of 500 ticks (deadline 100)",
        controlled_stop: true,
        within: 0.004,
    },
];

fn fault_bit(name: &str) -> u16 {
    let kind = name.split(' ').next().unwrap();
    let k = host_sim::sim::FAULT_KINDS
        .iter()
        .find(|k| k.name() == kind)
        .unwrap();
    1 << (*k as u8)
}

#[test]
fn every_fault_ends_in_its_reaction() {
    for e in &FAULTS {
        let out = run(e.scenario);
        let s = &out.summary;
        let (t_fault, first) = s
            .first_fault
            .clone()
            .unwrap_or_else(|| panic!("{}: no fault\n{}", e.scenario, s.text()));
        assert_eq!(first, e.first, "{}", e.scenario);
        assert!(
            t_fault >= 0.3 && t_fault <= 0.3 + e.within,
            "{}: tripped at {t_fault}",
            e.scenario
        );
        assert_eq!(s.final_state, SafetyState::TorqueOff, "{}", e.scenario);
        // In the log.
        let t = out.log.column("t").unwrap();
        let faults = out.log.column("faults").unwrap();
        let state = out.log.column("state").unwrap();
        let bit = fault_bit(e.first);
        let k = faults.iter().position(|f| (*f as u16) & bit != 0).unwrap();
        assert!((t[k] - t_fault).abs() < 1e-9, "{}", e.scenario);
        assert!(
            state[..k].iter().all(|s| *s == 1.0),
            "{}: running before the fault",
            e.scenario
        );
        // Latched: the bit stays set to the end.
        assert!(
            faults[k..].iter().all(|f| (*f as u16) & bit != 0),
            "{}: latched",
            e.scenario
        );
        let after: Vec<f64> = state[k..].to_vec();
        if e.controlled_stop {
            assert_eq!(after[0], 2.0, "{}: controlled stop first", e.scenario);
            let off = after
                .iter()
                .position(|s| *s == 3.0)
                .expect("then torque off");
            assert!(after[..off].iter().all(|s| *s == 2.0), "{}", e.scenario);
        } else {
            assert_eq!(after[0], 3.0, "{}: torque off at once", e.scenario);
        }
        assert_eq!(*after.last().unwrap(), 3.0, "{}: stays off", e.scenario);
        // Torque off means zero duty on every bridge.
        let off = k + after.iter().position(|s| *s == 3.0).unwrap();
        for j in 1..=2 {
            let duty = out.log.column(&format!("duty{j}")).unwrap();
            assert!(
                duty[off + 1..].iter().all(|d| *d == 0.0),
                "{}: bridge {j} off",
                e.scenario
            );
        }
    }
}

/// Six joints (run-time dispatch to `N = 6`), rotor gyroscopic terms,
/// friction, winding inductance: the PUMA 560 tracks its move within
/// 1 mrad on every joint, no fault.
#[test]
fn puma560_tracks() {
    let out = run("puma560_move");
    let s = &out.summary;
    assert_eq!(out.joints, 6);
    assert!(s.first_fault.is_none(), "{}", s.text());
    for j in &s.joints {
        assert!(j.peak_error < 1e-3, "{}", s.text());
        assert_eq!(j.saturation_steps, 0, "{}", s.text());
    }
}

fn inline(name: &str, text: &str) -> RunOutput {
    let p = Path::new(name);
    let r = Scenario::parse(p, text)
        .unwrap_or_else(|e| panic!("{e}"))
        .resolve(p, text)
        .unwrap_or_else(|e| panic!("{e}"));
    sim::run(&r, false).unwrap()
}

/// Encoders on the joint side (one AS5047P turn per joint turn: 0.38 mrad
/// per count, half the motor side's resolution here).
#[test]
fn joint_side_encoders_track() {
    let text = format!(
        "{}\n[sensor]\nside = \"joint\"\n",
        scenario::DEFAULT_SCENARIO
    );
    let out = inline("joint-side.toml", &text);
    let s = &out.summary;
    assert!(s.first_fault.is_none(), "{}", s.text());
    for j in &s.joints {
        assert!(j.peak_error < 4e-3, "{}", s.text());
    }
}

/// A Cartesian tip target on a 6-joint arm goes through the firmware's
/// damped-least-squares IK at resolve time.
#[test]
fn tip_targets_on_any_arm_use_dls() {
    use gearbot_core::algorithm::tip_position;
    use gearbot_core::spatial::Vec3;
    let spec = gearbot_core::presets::puma560_spec::<f64>();
    let model = gearbot_core::Model::new(&spec).unwrap();
    let mut data = gearbot_core::Data::new();
    let want = tip_position(
        &model,
        &mut data,
        &[0.3, 0.5, -0.6, 0.2, 0.4, 0.1],
        Vec3::zero(),
    );
    let text = format!(
        "name = \"puma-tip\"\n[robot]\npreset = \"puma560\"\n[trajectory]\n[[trajectory.moves]]\ntip = [{}, {}, {}]\nduration = 1.0\n",
        want.x, want.y, want.z
    );
    let p = Path::new("puma-tip.toml");
    let r = Scenario::parse(p, &text)
        .unwrap()
        .resolve(p, &text)
        .unwrap();
    let q = r.scenario.trajectory.as_ref().unwrap().moves[0]
        .target
        .clone()
        .unwrap();
    let q: [f64; 6] = q.try_into().unwrap();
    let got = tip_position(&model, &mut data, &q, Vec3::zero());
    assert!((got - want).norm() < 1e-5, "{got:?} vs {want:?}");
    // Out of reach: refused with the reason.
    let far = text.replace(&format!("tip = [{}", want.x), "tip = [5.0");
    let e = Scenario::parse(p, &far)
        .unwrap()
        .resolve(p, &far)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("[[trajectory.moves]] 0") && e.contains("no convergence"),
        "{e}"
    );
}

/// Prismatic joints, modified DH, load-dependent friction (4 joints): the
/// gantry tracks within 1 mm / 1 mrad, no fault, no saturation.
#[test]
fn gantry_tracks() {
    let out = run("gantry_move");
    let s = &out.summary;
    assert_eq!(s.prismatic, vec![true, true, false, true]);
    assert!(s.first_fault.is_none(), "{}", s.text());
    for j in &s.joints {
        assert!(j.peak_error < 1e-3, "{}", s.text());
        assert_eq!(j.saturation_steps, 0, "{}", s.text());
    }
}

/// A robot from a file next to the scenario (`file = "../robots/…"`), both
/// actuator forms (explicit rotor, planetary stage by teeth).
#[test]
fn robot_file_scenario_tracks() {
    let out = run("two_link_move");
    let s = &out.summary;
    assert!(s.first_fault.is_none(), "{}", s.text());
    for j in &s.joints {
        assert!(j.peak_error < 2e-3, "{}", s.text());
    }
}

#[test]
fn payload_told_to_the_firmware_keeps_tracking_tight() {
    let told = run("payload_told");
    assert!(
        told.summary.first_fault.is_none(),
        "{}",
        told.summary.text()
    );
    let untold = run("payload_change");
    for j in 0..2 {
        // With the payload in its model, computed torque tracks as without
        // one (the default's bound), and far better than when not told.
        let after = peak_error(&told, j, 0.4, 1.5);
        assert!(after < 2e-3, "joint {j}: {after}");
        assert!(after < 0.5 * peak_error(&untold, j, 0.4, 1.5));
    }
}

/// RMS of joint `j`'s true tracking error over the rows with `t` in `[from, to]`.
fn rms_error(out: &RunOutput, j: usize, from: f64, to: f64) -> f64 {
    let t = out.log.column("t").unwrap();
    let e = out.log.column(&format!("error{}", j + 1)).unwrap();
    let picked: Vec<f64> = t
        .iter()
        .zip(&e)
        .filter(|(t, _)| **t >= from && **t <= to)
        .map(|(_, e)| e * e)
        .collect();
    (picked.iter().sum::<f64>() / picked.len() as f64).sqrt()
}

/// `online_payload`: a 5 kg payload and joint friction (viscous 1.5 / 0.8
/// N·m·s/rad, Coulomb 3.0 / 1.5 N·m) the firmware was not told, AS5047P
/// encoders behind the model observer, back-and-forth moves for 10.5 s.
/// With the online estimator on, from 7 s on every estimate (sampled each
/// 10 ms) is within 2 % of the payload mass and 15 % of each friction
/// coefficient (measured: ≤ 0.2 % and ≤ 14 %, the worst Coulomb of joint 2
/// at 7 s; at 10 s 5.007 kg, viscous 1.55 / 0.88, Coulomb 2.94 / 1.44), and
/// the RMS tracking error of each joint over the last 3 s is at most half
/// of that of the same run with the estimator off (measured 0.39 / 0.81
/// mrad against 4.8 / 12.5 mrad); no fault trips either way.
#[test]
fn online_estimator_finds_the_payload_and_friction() {
    let r = scenario::load(Some(&file("online_payload"))).unwrap_or_else(|e| panic!("{e}"));
    let on = sim::run(&r, false).unwrap();
    let mut r_off = r.clone();
    r_off.scenario.control.online = None;
    let off = sim::run(&r_off, false).unwrap();
    assert!(off.online.is_empty());
    let last = on.online.last().unwrap();
    println!("final estimate {last:?}");
    for s in on.online.iter().step_by(100) {
        println!(
            "{:.2} {:.3} {:.3?} {:.3?}",
            s.t, s.payload_mass, s.viscous, s.coulomb
        );
    }
    let (mass, viscous, coulomb) = (5.0, [1.5, 0.8], [3.0, 1.5]);
    for s in on.online.iter().filter(|s| s.t >= 7.0) {
        assert!((s.payload_mass - mass).abs() <= 0.02 * mass, "{s:?}");
        for j in 0..2 {
            assert!(
                (s.viscous[j] - viscous[j]).abs() <= 0.15 * viscous[j],
                "{s:?}"
            );
            assert!(
                (s.coulomb[j] - coulomb[j]).abs() <= 0.15 * coulomb[j],
                "{s:?}"
            );
        }
    }
    for out in [&on, &off] {
        assert_eq!(
            out.summary.final_state,
            SafetyState::Running,
            "{}",
            out.summary.text()
        );
        assert!(out.summary.faults.is_empty(), "{}", out.summary.text());
    }
    for j in 0..2 {
        let (e_on, e_off) = (rms_error(&on, j, 7.5, 10.5), rms_error(&off, j, 7.5, 10.5));
        println!(
            "joint {}: rms error on {e_on:.2e} rad, off {e_off:.2e} rad",
            j + 1
        );
        assert!(e_on <= 0.5 * e_off, "joint {}: {e_on} vs {e_off}", j + 1);
    }
}

/// The largest |x| of column `name` over the rows with `t` in `[from, to]`.
fn peak(out: &RunOutput, name: &str, from: f64, to: f64) -> f64 {
    let t = out.log.column("t").unwrap();
    let x = out.log.column(name).unwrap();
    t.iter()
        .zip(&x)
        .filter(|(t, _)| **t >= from && **t <= to)
        .map(|(_, x)| x.abs())
        .fold(0.0, f64::max)
}

/// Issue 23, bounded commands: a streamed set-point that jumps 2.5 rad in
/// one message is shaped into a ramp the arm follows, no drive saturates
/// and nothing trips; the paired stream without the jump tracks as tightly
/// as the default's queued move.
#[test]
fn a_streamed_jump_is_shaped_and_a_smooth_stream_is_not() {
    let out = run("stream_jump");
    let s = &out.summary;
    assert_eq!(s.final_state, SafetyState::Running, "{}", s.text());
    assert!(s.first_fault.is_none(), "{}", s.text());
    for j in &s.joints {
        assert_eq!(j.saturation_steps, 0, "{}", s.text());
    }
    // The ramp is followed: the error stays far inside the 0.1 rad
    // following-error bound although the set-point moved 2.5 rad.
    assert!(peak_error(&out, 0, 0.6, 2.5) < 0.05, "{}", s.text());
    let tau = peak(&out, "tau_cmd1", 0.6, 2.5);
    assert!(tau < 800.0, "peak torque {tau} N·m");
    let smooth = run("stream_smooth");
    let s = &smooth.summary;
    assert!(s.first_fault.is_none(), "{}", s.text());
    for j in &s.joints {
        assert!(j.peak_error < 2e-3, "{}", s.text());
    }
}

/// Issue 23, stops on request: a category-1 stop asked for mid-move ends
/// disarmed with no fault, at rest (the brakes close on measured rest).
#[test]
fn a_requested_stop_ends_disarmed_at_rest() {
    let out = run("stop_request");
    let s = &out.summary;
    assert_eq!(s.final_state, SafetyState::Disarmed, "{}", s.text());
    assert!(s.first_fault.is_none(), "{}", s.text());
    let states: Vec<SafetyState> = s.transitions.iter().map(|(_, st)| *st).collect();
    assert!(
        states.ends_with(&[SafetyState::Stopping, SafetyState::Disarmed]),
        "{states:?}"
    );
    let t_off = s.transitions.last().unwrap().0;
    // At torque off every joint is at rest (the brakes closed on it).
    for j in 1..=2 {
        let v = peak(&out, &format!("qd{j}"), t_off, t_off + 0.01);
        assert!(v < 0.25, "joint {j} at {v} rad/s when the brakes closed");
    }
}

/// Issue 23, the emergency stop and no automatic restart: pressed
/// mid-move, a category-1 stop latched as EmergencyStop; released, the
/// arm stays off until an enable edge, which clears the fault and re-arms.
/// The paired case: with the e-stop still pressed the same edge is refused.
#[test]
fn the_emergency_stop_latches_and_only_an_enable_edge_rearms() {
    let out = run("estop_release_enable");
    let s = &out.summary;
    let (t, first) = s.first_fault.clone().expect("latched");
    assert_eq!(first, "EmergencyStop");
    assert!((t - 0.5).abs() < 2e-3, "{t}");
    let states: Vec<(f64, SafetyState)> = s.transitions.clone();
    let at = |st| states.iter().find(|(_, x)| *x == st).map(|(t, _)| *t);
    assert!(at(SafetyState::Stopping).is_some(), "{states:?}");
    let off = at(SafetyState::TorqueOff).expect("torque off");
    // Released at 0.7 s, still off until the edge at 0.9 s.
    let rearmed = states
        .iter()
        .rev()
        .find(|(_, x)| *x == SafetyState::Running)
        .unwrap()
        .0;
    assert!(off < 0.9 && (0.9..0.902).contains(&rearmed), "{states:?}");
    assert_eq!(s.final_state, SafetyState::Running, "{}", s.text());
    let held = run("estop_held");
    let s = &held.summary;
    assert_eq!(s.final_state, SafetyState::TorqueOff, "{}", s.text());
}
