//! Control quality (issue 14): the targets on the shipped scenarios, held
//! by the summary's own figures (`host_sim::quality`), and the gearbox
//! plant (backlash, compliance) they are also shown on.

mod common;

use common::scenario_file as file;
use gearbot_core::presets::{planar_2r_spec, puma560_spec};
use gearbot_core::{CoulombModel, Data};
use gearbot_fw::SafetyState;
use host_sim::plant::{Gearbox, GearboxParams, Plant};
use host_sim::scenario::{self, Scenario};
use host_sim::sim::{self, RunOutput};
use std::path::Path;

/// Runs a shipped scenario with `extra` lines added to its `[control]`
/// table (empty: as shipped).
fn run(name: &str, extra: &str) -> RunOutput {
    let path = file(name);
    let text = std::fs::read_to_string(&path).unwrap();
    let text = text.replacen("[control]\n", &format!("[control]\n{extra}\n"), 1);
    let r = Scenario::parse(&path, &text)
        .and_then(|s| s.resolve(&path, &text))
        .unwrap_or_else(|e| panic!("{e}"));
    sim::run(&r, false).unwrap()
}

/// Issue 14's targets: high-frequency content ≤ 1 % and standstill chatter
/// ≤ 2 % of each joint's peak torque, peak tracking error ≤ 1 mrad, on the
/// shipped default and PUMA scenarios as they are (same encoders, gains,
/// friction).
fn assert_targets(out: &RunOutput) {
    let s = &out.summary;
    assert!(s.first_fault.is_none(), "{}", s.text());
    assert_eq!(s.final_state, SafetyState::Running, "{}", s.text());
    assert_eq!(s.quality.len(), out.joints);
    for (j, q) in s.quality.iter().enumerate() {
        assert!(q.high_frequency <= 0.01, "joint {}: {}", j + 1, s.text());
        assert!(
            q.standstill_chatter <= 0.02,
            "joint {}: {}",
            j + 1,
            s.text()
        );
        assert!(
            s.joints[j].peak_error <= 1e-3,
            "joint {}: {}",
            j + 1,
            s.text()
        );
    }
}

#[test]
fn default_scenario_meets_the_quality_targets() {
    assert_targets(&run("default", ""));
}

#[test]
fn puma560_move_meets_the_quality_targets() {
    assert_targets(&run("puma560_move", ""));
}

/// The figures see the problem the issue reports: with the encoders' own
/// tracking loop (the firmware's previous behaviour) the default run is
/// noisy (≈ 4 %) and limit-cycles at rest (≈ 13 %).
#[test]
fn the_tracking_loop_alone_misses_the_targets() {
    let out = run("default", "estimator = \"pll\"");
    for q in &out.summary.quality {
        assert!(q.high_frequency > 0.03, "{}", out.summary.text());
        assert!(q.standstill_chatter > 0.08, "{}", out.summary.text());
    }
}

/// The hold mechanism is the dead zone (the count's cell): the same
/// observer without it (a linear observer, pulled to each count's centre)
/// chatters more at rest on the default scenario.
#[test]
fn the_dead_zone_is_what_quiets_the_hold() {
    let with = run("default", "");
    let without = run("default", "model_observer_dead_zone = 0.0");
    let worst = |o: &RunOutput| {
        o.summary
            .quality
            .iter()
            .map(|q| q.standstill_chatter)
            .fold(0.0, f64::max)
    };
    assert!(
        worst(&without) > 2.0 * worst(&with),
        "with {}, without {}",
        with.summary.text(),
        without.summary.text()
    );
}

/// One scenario per preset with realistic backlash and compliance: the loop
/// stays stable (no fault, still running), the command smooth and the hold
/// quiet (the same 1 % / 2 % bounds), and the gearbox visibly acts (the link
/// lags the motor by the wind-up and play, so the true tracking error is
/// larger than in the rigid run) but within reason: no joint's peak error
/// above 20 mrad, and the arm's kinetic energy at most twice the rigid
/// run's and 1 J. (A commissioning brake that took the light PUMA wrist
/// link for as heavy as link and rotor together slipped at its full torque
/// and flung the link: 142 mrad at t = 0 and 10.7 kJ in a 73 J run.)
#[test]
fn backlash_scenarios_stay_stable_and_quiet() {
    for (name, rigid) in [
        ("planar_2r_backlash", "default"),
        ("puma560_backlash", "puma560_move"),
        ("gantry_backlash", "gantry_move"),
    ] {
        let out = run(name, "");
        let s = &out.summary;
        assert!(s.first_fault.is_none(), "{name}: {}", s.text());
        assert_eq!(s.final_state, SafetyState::Running, "{name}");
        for q in &s.quality {
            assert!(q.high_frequency <= 0.01, "{name}: {}", s.text());
            assert!(q.standstill_chatter <= 0.02, "{name}: {}", s.text());
        }
        let r = run(rigid, "");
        let peak = |o: &RunOutput| {
            o.summary
                .joints
                .iter()
                .map(|j| j.peak_error)
                .fold(0.0, f64::max)
        };
        assert!(
            peak(&out) > 1.5 * peak(&r),
            "{name}: the gearbox must show in the tracking error: {} vs {}",
            peak(&out),
            peak(&r)
        );
        assert!(
            peak(&out) < 20e-3,
            "{name}: a joint's error beyond the gearbox's play: {} vs {}",
            s.text(),
            r.summary.text()
        );
        assert!(
            s.peak_kinetic_energy <= 2.0 * r.summary.peak_kinetic_energy + 1.0,
            "{name}: energy from nowhere: {} vs {}",
            s.text(),
            r.summary.text()
        );
    }
}

/// `gantry_backlash` with seed `seed`, its run `duration` s, and `extra`
/// lines in `[control]`. The seed sets the encoders' mounting offsets (where
/// the count edges fall) and so the state commissioning and the move leave.
fn run_gantry_backlash(seed: u64, duration: f64, extra: &str) -> RunOutput {
    let path = file("gantry_backlash");
    let text = std::fs::read_to_string(&path).unwrap();
    let text: String = text
        .lines()
        .map(|l| match l {
            _ if l.starts_with("seed = ") => format!("seed = {seed}"),
            _ if l.starts_with("duration = 2.2") => format!("duration = {duration}"),
            _ => l.to_string(),
        })
        .collect::<Vec<_>>()
        .join("\n");
    let text = text.replacen("[control]\n", &format!("[control]\n{extra}\n"), 1);
    let r = Scenario::parse(&path, &text)
        .and_then(|s| s.resolve(&path, &text))
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(r.scenario.seed, seed);
    sim::run(&r, false).unwrap()
}

/// The worst joint's standstill chatter of a run, with its summary.
fn worst_chatter(out: &RunOutput) -> (f64, String) {
    let s = &out.summary;
    assert!(s.first_fault.is_none(), "{}", s.text());
    assert_eq!(s.final_state, SafetyState::Running, "{}", s.text());
    let worst = s
        .quality
        .iter()
        .map(|q| q.standstill_chatter)
        .fold(0.0, f64::max);
    (worst, s.text())
}

/// The gantry's rotary head holds quietly in its gear play from every start
/// (the seed sets the encoders' mounting offsets, so where the count edges
/// fall and the state commissioning and the move leave), at the shipped
/// 2.2 s and after a 4 s rest (6.2 s). Before the model observer's
/// disturbance state stopped integrating sub-count mismatches at rest, the
/// head hunted at about 4 % of its peak torque: seeds 1 and 5 at 2.2 s,
/// every seed at some time of the longer rest.
#[test]
fn gantry_backlash_holds_quietly_from_every_start() {
    for duration in [2.2, 6.2] {
        for seed in 1..=5 {
            let (worst, text) = worst_chatter(&run_gantry_backlash(seed, duration, ""));
            assert!(worst <= 0.02, "seed {seed}, {duration} s: {text}");
        }
    }
}

/// The model observer keeps computed torque stable where the tracking loop
/// alone chatters on a compliant drive: the planar arm with backlash.
#[test]
fn with_backlash_the_tracking_loop_alone_chatters() {
    let out = run("planar_2r_backlash", "estimator = \"pll\"");
    let worst = out
        .summary
        .quality
        .iter()
        .map(|q| q.standstill_chatter)
        .fold(0.0, f64::max);
    assert!(worst > 0.05, "{}", out.summary.text());
}

/// A stiff gear with no play is the rigid plant: the two-mass model under
/// the same open-loop torques follows `Plant::step_rk4` to within a few
/// times the springs' wind-up. Each stiffness is chosen so that the drive
/// resonance is 0.2 / dt (the integrator resolves it), i.e. as stiff as the
/// step allows.
#[test]
fn a_stiff_gearbox_without_play_is_the_rigid_plant() {
    let spec = puma560_spec::<f64>();
    let q0 = [0.1, 0.4, -0.3, 0.2, 0.5, 0.1];
    let amp = [20.0, 40.0, 10.0, 1.0, 1.0, 0.5];
    let tau =
        |t: f64| -> [f64; 6] { core::array::from_fn(|j| amp[j] * (3.0 * t + j as f64).sin()) };
    let coulomb = CoulombModel::Smooth {
        velocity_scale: 0.01,
    };
    let dt = 1e-5;
    let mut rigid = Plant::new(&spec, q0, coulomb).unwrap();
    let mut split = Plant::new(&spec, q0, coulomb).unwrap();
    let unit: [GearboxParams; 6] = core::array::from_fn(|j| GearboxParams {
        backlash: 0.0,
        stiffness: 1.0,
        damping: 0.0,
        motor_inertia: Gearbox::model_motor_inertia(&split.model, j),
    });
    let w1 = Gearbox::new(&mut split, unit)
        .unwrap()
        .resonances(&mut split);
    let params: [GearboxParams; 6] = core::array::from_fn(|j| {
        let k = (0.2 / dt / w1[j]).powi(2);
        let jm = unit[j].motor_inertia;
        GearboxParams {
            stiffness: k,
            // About 20 % of critical on the motor side.
            damping: 0.4 * (k * jm).sqrt(),
            ..unit[j]
        }
    });
    let windup = (0..6)
        .map(|j| amp[j] / params[j].stiffness)
        .fold(0.0, f64::max);
    let mut g = Gearbox::new(&mut split, params).unwrap();
    let mut worst = 0.0f64;
    for k in 0..50_000 {
        let t = f64::from(k) * dt;
        let u = tau(t);
        rigid.step_rk4(dt, |_, _| u).unwrap();
        g.step_rk4(&mut split, dt, &[0.0; 6], |_, _| u).unwrap();
        for j in 0..6 {
            worst = worst.max((rigid.q[j] - split.q[j]).abs());
        }
    }
    let moved = (0..6)
        .map(|j| (rigid.q[j] - q0[j]).abs())
        .fold(0.0, f64::max);
    assert!(moved > 0.02, "the arm must move: {moved} rad");
    assert!(
        worst < windup,
        "rigid vs stiff gearbox: {worst} rad, wind-up {windup} rad"
    );
    assert!(worst < 1e-4 * moved, "{worst} rad of {moved}");
}

/// Without friction, damping or drive torque, the two-mass system conserves
/// its energy: the links' kinetic energy with the motor-side inertia taken
/// off the diagonal, the motor sides' `½ J_m ω²`, gravity and the springs'
/// `½ k x²` outside the play (the teeth separating and meeting again).
#[test]
#[allow(clippy::needless_range_loop)] // the quadratic form, index by index
fn the_free_two_mass_system_conserves_energy() {
    let mut spec = planar_2r_spec::<f64>(3).unwrap();
    for j in spec.joints.iter_mut() {
        j.friction = gearbot_core::Friction::none();
    }
    let mut p = Plant::new(&spec, [0.3, 0.5], CoulombModel::Off).unwrap();
    let params: [GearboxParams; 2] = core::array::from_fn(|j| GearboxParams {
        backlash: 2e-3,
        stiffness: 2e4,
        damping: 0.0,
        motor_inertia: Gearbox::model_motor_inertia(&p.model, j),
    });
    let mut g = Gearbox::new(&mut p, params).unwrap();
    g.omega = [0.8, -0.5]; // motor sides spinning: the teeth separate
    let mut data = Data::<f64, 2>::new();
    let mut energy = |p: &Plant<2>, g: &Gearbox<2>| -> f64 {
        let m = *gearbot_core::algorithm::crba(&p.model, &mut data, &p.q);
        let mut e = gearbot_core::algorithm::potential_energy(&p.model, &mut data, &p.q);
        for i in 0..2 {
            let jm = g.params[i].motor_inertia;
            for k in 0..2 {
                let mik = m[i][k] - if i == k { jm } else { 0.0 };
                e += 0.5 * p.qd[i] * mik * p.qd[k];
            }
            e += 0.5 * jm * g.omega[i] * g.omega[i];
            let x = g.theta[i] - p.q[i];
            let h = 0.5 * g.params[i].backlash;
            let free = (x.abs() - h).max(0.0);
            e += 0.5 * g.params[i].stiffness * free * free;
        }
        e
    };
    let e0 = energy(&p, &g);
    let (mut worst, mut separated) = (0.0f64, 0usize);
    for _ in 0..20_000 {
        g.step_rk4(&mut p, 2e-5, &[0.0; 2], |_, _| [0.0; 2])
            .unwrap();
        worst = worst.max((energy(&p, &g) - e0).abs());
        let ts = g.shaft_torques(&p.q, &p.qd, &g.theta, &g.omega);
        separated += usize::from(ts.contains(&0.0));
    }
    assert!(
        separated > 100,
        "the play must be crossed: {separated} steps"
    );
    assert!(
        worst < 1e-5 * e0.abs().max(1.0),
        "energy drift {worst} J of {e0} J"
    );
}

/// The shaft torque: nothing inside the play, the spring outside it, the
/// damper never pulling the teeth together.
#[test]
fn the_shaft_torque_is_a_dead_zone_spring_that_only_pushes() {
    let p = GearboxParams {
        backlash: 2e-3,
        stiffness: 1e4,
        damping: 10.0,
        motor_inertia: 1.0,
    };
    assert_eq!(p.shaft_torque(0.0, 5.0), 0.0);
    assert_eq!(p.shaft_torque(0.999e-3, -5.0), 0.0);
    assert!((p.shaft_torque(2e-3, 0.0) - 10.0).abs() < 1e-12);
    assert!((p.shaft_torque(-2e-3, 0.0) + 10.0).abs() < 1e-12);
    assert!((p.shaft_torque(2e-3, 0.5) - 15.0).abs() < 1e-12);
    // Separating fast: the damper would pull; the teeth just part.
    assert_eq!(p.shaft_torque(1.5e-3, -1.0), 0.0);
}

/// Bad `[sim.gearbox]` values are refused naming the field and joint, and a
/// gear too stiff for the integration rate names the rate it needs.
#[test]
fn bad_gearbox_settings_are_refused_clearly() {
    let base = std::fs::read_to_string(file("planar_2r_backlash")).unwrap();
    let path = Path::new("bad.toml");
    let resolve = |text: &str| Scenario::parse(path, text).and_then(|s| s.resolve(path, text));
    let bad = base.replace("stiffness = [1.2e5, 6e4]", "stiffness = [1.2e5, -1.0]");
    let e = resolve(&bad).unwrap_err().to_string();
    assert!(e.contains("stiffness") && e.contains("joint 2"), "{e}");
    let bad = base.replace("backlash = 8.7e-4", "backlash = [1e-3, 2e-3, 3e-3]");
    let e = resolve(&bad).unwrap_err().to_string();
    assert!(e.contains("backlash") && e.contains("3 values"), "{e}");
    let bad = base.replace("backlash = 8.7e-4", "backlash = nan");
    let e = resolve(&bad).unwrap_err().to_string();
    assert!(e.contains("backlash"), "{e}");
    let stiff = base.replace("stiffness = [1.2e5, 6e4]", "stiffness = 1e9");
    let r = resolve(&stiff).unwrap();
    let e = sim::run(&r, false).unwrap_err().to_string();
    assert!(e.contains("rate_hz") && e.contains("resonance"), "{e}");
    // The gantry preset has no rotor inertia: a gearbox needs it given.
    let g = std::fs::read_to_string(file("gantry_backlash")).unwrap();
    let g = g.replace("motor_inertia = [4.0, 3.0, 0.005, 0.5]\n", "");
    let r = resolve(&g).unwrap();
    let e = sim::run(&r, false).unwrap_err().to_string();
    assert!(e.contains("motor_inertia"), "{e}");
    let _ = scenario::load(None).unwrap();
}

/// Bad model-observer settings are refused at resolve time, naming the field.
#[test]
fn bad_observer_settings_are_refused_clearly() {
    let base = std::fs::read_to_string(file("default")).unwrap();
    let path = Path::new("bad.toml");
    for (line, field) in [
        (
            "model_observer_bandwidth = -5.0",
            "model_observer_bandwidth",
        ),
        ("model_observer_bandwidth = nan", "model_observer_bandwidth"),
        (
            "model_observer_dead_zone = -0.5",
            "model_observer_dead_zone",
        ),
    ] {
        let text = base.replacen("[control]\n", &format!("[control]\n{line}\n"), 1);
        let e = Scenario::parse(path, &text)
            .and_then(|s| s.resolve(path, &text))
            .unwrap_err()
            .to_string();
        assert!(e.contains(field), "{line}: {e}");
    }
    let text = base.replacen("[control]\n", "[control]\nestimator = \"kalman\"\n", 1);
    let e = Scenario::parse(path, &text).unwrap_err().to_string();
    assert!(e.contains("estimator") || e.contains("kalman"), "{e}");
}
