//! Issue 23's power-up scenarios in closed loop (items 1 and 2), each with
//! its pair: a relative joint powered up one motor turn away from where the
//! firmware assumes is referenced by its run (the assumption instead arms
//! it a turn off, neither is refused); a processor reset mid-move comes up
//! disarmed and braked and stays so without an enable edge (with one, it
//! commissions again, and the next edge arms).

mod common;

use common::{load_scenario as load, run_scenario as run, scenario_file as file};
use gearbot_fw::SafetyState;
use host_sim::scenario::Scenario;
use host_sim::sim::RunOutput;
use std::f64::consts::TAU;
use std::path::Path;

/// `(t, value)` of column `c` for the rows with `t` in `[from, to]`.
fn rows(out: &RunOutput, c: &str, from: f64, to: f64) -> Vec<(f64, f64)> {
    let t = out.log.column("t").unwrap();
    let v = out.log.column(c).unwrap_or_else(|| panic!("no column {c}"));
    t.into_iter()
        .zip(v)
        .filter(|(t, _)| *t >= from && *t <= to)
        .collect()
}

/// Largest `|value|` of column `c` over `[from, to]`.
fn peak(out: &RunOutput, c: &str, from: f64, to: f64) -> f64 {
    rows(out, c, from, to)
        .iter()
        .map(|(_, v)| v.abs())
        .fold(0.0, f64::max)
}

/// One motor turn of the two-link arm's joint 1 (50:1), rad.
const TURN: f64 = TAU / 50.0;

/// Largest `|q_meas − q|` of joint 1 (what the firmware reads against the
/// truth) over the run.
fn reading_error(out: &RunOutput) -> (f64, f64) {
    let q = out.log.column("q1").unwrap();
    let m = out.log.column("q_meas1").unwrap();
    let e: Vec<f64> = q.iter().zip(&m).map(|(q, m)| m - q).collect();
    let lo = e.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = e.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (lo, hi)
}

#[test]
fn a_joint_powered_up_a_motor_turn_off_is_referenced_by_its_run() {
    let out = run("referencing_turn_off");
    let s = &out.summary;
    assert!(s.commissioning.starts_with("passed"), "{}", s.text());
    assert_eq!(s.final_state, SafetyState::Running, "{}", s.text());
    assert!(s.first_fault.is_none(), "{}", s.text());
    // The firmware's reading of joint 1 is the truth to within 1 mrad, the
    // whole run: referenced at the stop, not a turn off.
    let (lo, hi) = reading_error(&out);
    assert!(lo > -1e-3 && hi < 1e-3, "reading error in [{lo}, {hi}]");
    // The move is played on the true pose: the true error is small.
    assert!(s.joints[0].peak_error < 2e-3, "{}", s.text());
    // The run left the joint backed off the stop (-2.05) by about 0.15 rad
    // (the check returns it there), inside its -2 rad limit.
    let q_start = rows(&out, "q1", 0.0, 0.0)[0].1;
    assert!((q_start - (-1.9)).abs() < 0.02, "{q_start}");
}

/// The pairs: the unchecked assumption arms the same arm one motor turn
/// off (the true error shows it, nothing in the firmware does); with
/// neither the run nor the assumption, power-up refuses, naming the joint.
#[test]
fn the_assumption_arms_a_turn_off_and_without_either_power_up_refuses() {
    let out = run("referencing_turn_off_assumed");
    let s = &out.summary;
    assert_eq!(s.final_state, SafetyState::Running, "{}", s.text());
    let (lo, hi) = reading_error(&out);
    assert!(
        (lo + TURN).abs() < 1e-3 && (hi + TURN).abs() < 1e-3,
        "reading error in [{lo}, {hi}], one turn is {TURN}"
    );
    assert!((s.joints[0].peak_error - TURN).abs() < 2e-3, "{}", s.text());

    let out = run("referencing_turn_off_unreferenced");
    let s = &out.summary;
    assert!(
        s.commissioning.contains("joint 1 is not referenced"),
        "{}",
        s.commissioning
    );
    assert_eq!(s.final_state, SafetyState::Disarmed, "{}", s.text());
    for j in 1..=2 {
        assert_eq!(peak(&out, &format!("tau_applied{j}"), 0.0, 2.0), 0.0);
    }
}

/// Referencing under gravity: the planar arm's shoulder, hanging, travels
/// to its stop lifting the arm. Sized from the model (the scenario gives
/// no speed, torque limit or gain), the run's torque limit covers the
/// worst-pose gravity with margin and the joint is referenced at the stop;
/// with 10 % of the joint's torque limit (as runs were sized before) it
/// stalls lifting the arm, is taken to be at the stop, and reads a radian
/// from the truth: commissioning then refuses, but names the wiring.
#[test]
fn a_gravity_loaded_joint_is_referenced_at_its_stop_not_where_it_stalls() {
    let r = load("referencing_gravity");
    let run_0 = &r.scenario.power_up.referencing[0];
    let model = gearbot_core::presets::planar_2r::<f32>(3).unwrap();
    let need = gearbot_fw::control::GRAVITY_MARGIN * gearbot_fw::control::gravity_bound(&model, 0);
    let sized = run_0.torque_limit.expect("resolve sizes it");
    assert!(sized >= f64::from(need) * (1.0 - 1e-6), "{sized} < {need}");

    let out = run("referencing_gravity");
    let s = &out.summary;
    assert!(s.commissioning.starts_with("passed"), "{}", s.text());
    assert_eq!(s.final_state, SafetyState::Running, "{}", s.text());
    let (lo, hi) = reading_error(&out);
    assert!(lo > -1e-3 && hi < 1e-3, "reading error in [{lo}, {hi}]");

    let out = run("referencing_gravity_weak");
    let s = &out.summary;
    assert!(
        s.commissioning
            .contains("joint 1 failed its polarity check"),
        "{}",
        s.commissioning
    );
    assert_eq!(s.tracked_steps, 0, "{}", s.text());
    let (lo, hi) = reading_error(&out);
    assert!(hi < -0.5, "reading error in [{lo}, {hi}]");
}

/// A watchdog reset at 0.5 s mid-move: from the next step on the drives
/// are off and the brakes stop the arm, and with the enable input still
/// high (a level, not an edge) it stays so to the end, 1.5 s later.
#[test]
fn a_reset_mid_move_comes_up_disarmed_and_braked_without_an_enable() {
    let out = run("reset_no_enable");
    let s = &out.summary;
    let last = s.transitions.last().copied().unwrap();
    assert_eq!(last.1, SafetyState::Disarmed, "{:?}", s.transitions);
    assert!((last.0 - 0.5).abs() < 1e-9, "{:?}", s.transitions);
    assert_eq!(s.final_state, SafetyState::Disarmed);
    // The verdict says so, not "tracked the whole run".
    assert!(
        s.text().starts_with(
            "run `reset_no_enable`: ok, no fault; the firmware was disarmed from t = 0.500 s"
        ),
        "{}",
        s.text()
    );
    for j in 1..=2 {
        assert_eq!(peak(&out, &format!("tau_applied{j}"), 0.5, 2.0), 0.0);
        // Braked within 20 ms, then held still.
        assert_eq!(peak(&out, &format!("qd{j}"), 0.52, 2.0), 0.0, "joint {j}");
    }
    // Moving before the reset (the pair of "held still").
    assert!(peak(&out, "qd1", 0.4, 0.5) > 0.1);
}

/// The pair: the same reset, then an enable edge at 1.7 s starts power-up
/// again (the joints move under the commissioning check, on the arm's own
/// brakes), and the next edge at 4.1 s arms it where it was stopped.
#[test]
fn after_a_reset_an_enable_edge_commissions_again_and_the_next_arms() {
    let out = run("reset_enable");
    let s = &out.summary;
    assert!(s.first_fault.is_none(), "{}", s.text());
    let states = &s.transitions;
    let after: Vec<_> = states.iter().filter(|(t, _)| *t > 0.4).collect();
    assert_eq!(after.len(), 2, "{states:?}");
    assert_eq!(after[0].1, SafetyState::Disarmed);
    assert_eq!(after[1].1, SafetyState::Running);
    assert!((4.1..4.102).contains(&after[1].0), "{states:?}");
    let torque =
        |from, to| peak(&out, "tau_applied1", from, to) + peak(&out, "tau_applied2", from, to);
    // No torque for 1.2 s after the reset (the enable level was high).
    assert_eq!(torque(0.5, 1.699), 0.0);
    // The edge: the commissioning check drives the joints, then ready.
    assert!(torque(1.7, 2.5) > 0.0);
    assert_eq!(torque(2.5, 4.099), 0.0);
    assert_eq!(s.final_state, SafetyState::Running);
    // Armed, it holds where the brakes had stopped it.
    for j in 1..=2 {
        let q = rows(&out, &format!("q{j}"), 4.1, 4.6);
        let drift = q
            .iter()
            .map(|(_, x)| (x - q[0].1).abs())
            .fold(0.0, f64::max);
        assert!(drift < 2e-3, "joint {j} moved {drift} rad");
    }
}

/// Scenario errors of the new tables name their table and field.
#[test]
fn power_up_tables_out_of_range_are_refused_by_name() {
    let path = file("referencing_turn_off");
    let base = std::fs::read_to_string(&path).unwrap();
    let path = path.as_path();
    let cases = [
        (
            "joint = 0\ndirection",
            "joint = 2\ndirection",
            "[[power_up.referencing]] 0: joint 2 does not exist",
        ),
        (
            "speed = 0.5",
            "speed = -0.5",
            "[[power_up.referencing]] 0: `speed` = -0.5 must be finite and > 0",
        ),
        (
            "back_off = 0.15",
            "back_off = -1.0",
            "`back_off` = -1 must be finite and >= 0",
        ),
        (
            "joint = 0\nmin = -2.05",
            "joint = 0",
            "[[sim.hard_stops]] 0: give `min`, `max` or both",
        ),
        (
            "joint = 0\nmin = -2.05",
            "joint = 0\nmin = 2.05\nmax = -2.05",
            "[[sim.hard_stops]] 0: `min` = 2.05 must be below `max` = -2.05",
        ),
        (
            "joint = 0\nmin = -2.05",
            "joint = 0\nmin = 1.5\nmax = 1.5",
            "[[sim.hard_stops]] 0: `min` = 1.5 must be below `max` = 1.5",
        ),
        (
            "motor_turns_off = [1, 0]",
            "motor_turns_off = [0.5, 0]",
            "whole number of turns",
        ),
    ];
    for (from, to, expect) in cases {
        assert!(base.contains(from), "{from}");
        let text = base.replace(from, to);
        let e = Scenario::parse(path, &text)
            .and_then(|s| s.resolve(path, &text))
            .err()
            .unwrap_or_else(|| panic!("{to}: accepted"));
        assert!(e.to_string().contains(expect), "{to}: {e}");
    }
    // Paired: both end stops, in order, resolve.
    let both = base.replace(
        "joint = 0\nmin = -2.05",
        "joint = 0\nmin = -2.05\nmax = 2.05",
    );
    assert!(both.contains("max = 2.05"));
    Scenario::parse(path, &both)
        .and_then(|s| s.resolve(path, &both))
        .unwrap_or_else(|e| panic!("both end stops: {e}"));
    let reset = std::fs::read_to_string(file("reset_no_enable")).unwrap();
    let path = Path::new("reset.toml");
    let text = reset.replace("reset = \"watchdog\"", "reset = \"watchdog\"\nuntil = 1.0");
    let e = Scenario::parse(path, &text)
        .and_then(|s| s.resolve(path, &text))
        .err()
        .unwrap();
    assert!(
        e.to_string()
            .contains("`until` does not apply to a `reset`"),
        "{e}"
    );
}
