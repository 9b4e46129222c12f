//! Identification from logs with a real robot log's properties (the Panda
//! log of scripts/ident-real.sh: ~1 kHz, jittered time stamps, about 5 %
//! exact repeated rows, pauses, link-side torques with sensor noise and an
//! offset), made here from a hidden planar arm; and the refusals of logs
//! and options that are really wrong (each next to the case beside it that
//! must pass).

mod common;

use gearbot_core::model::RobotSpec;
use gearbot_core::{presets, CoulombModel, Model};
use host_sim::ident::data::{stream_log, FilterOptions, LogOptions};
use host_sim::ident::excite::{state, Fourier};
use host_sim::ident::fit::Inputs;
use host_sim::ident::{identify_with, FitOptions, IdentifyOptions};
use host_sim::robot_file::AnySpec;
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

fn dir() -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("ident_logs");
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn hidden(spec: &RobotSpec<f64, 2>) -> RobotSpec<f64, 2> {
    let mut s = spec.clone();
    for l in s.links.iter_mut() {
        l.mass *= 1.2;
        l.com = l.com.map(|c| c * 0.9 + 0.004);
        l.inertia = l.inertia.map(|r| r.map(|x| x * 1.25));
    }
    for j in s.joints.iter_mut() {
        j.friction.viscous = j.friction.viscous * 1.4 + 0.02;
        j.friction.coulomb_positive = j.friction.coulomb_positive * 1.2 + 0.05;
        j.friction.coulomb_negative = j.friction.coulomb_negative * 0.8 + 0.03;
    }
    s
}

fn gauss(rng: &mut StdRng) -> f64 {
    let (u1, u2): (f64, f64) = (rng.random_range(1e-12..1.0), rng.random_range(0.0..1.0));
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Properties of a measured log.
struct Measured {
    /// Pauses: (start, length) in s; nothing is logged inside.
    gaps: Vec<(f64, f64)>,
    /// Fraction of rows read twice.
    repeats: f64,
    /// Torque noise, N·m, and per-joint sensor offsets.
    noise: f64,
    offset: [f64; 2],
    /// Speeds given (`t, q, qd, tau`) or not (`t, q, tau`).
    speeds: bool,
}

/// A log of `seconds` of `f` on `truth`, with time steps jittering
/// between 0.7 and 2.5 ms, encoder quantisation 2^16 counts per turn.
fn write_measured(
    path: &PathBuf,
    truth: &Model<f64, 2>,
    f: &Fourier,
    seconds: f64,
    m: &Measured,
    seed: u64,
) -> usize {
    let mut rng = StdRng::seed_from_u64(seed);
    let mut data = gearbot_core::Data::new();
    let mut csv = String::from(if m.speeds {
        "t,q1,q2,qd1,qd2,tau1,tau2\n"
    } else {
        "t,q1,q2,tau1,tau2\n"
    });
    let count = std::f64::consts::TAU / 65536.0;
    let (mut t, mut repeated, mut last) = (0.0, 0, String::new());
    while t < seconds {
        if m.gaps.iter().any(|&(a, l)| t >= a && t < a + l) {
            t += 1e-3;
            continue;
        }
        let (q, qd, qdd) = state::<2>(f, t);
        let tau = *gearbot_core::algorithm::inverse_dynamics(
            truth,
            &mut data,
            &q,
            &qd,
            &qdd,
            CoulombModel::Exact,
        );
        let mut row = String::new();
        for x in q {
            let _ = write!(row, ",{}", (x / count).round() * count);
        }
        if m.speeds {
            for x in qd {
                let _ = write!(row, ",{}", x + 0.002 * gauss(&mut rng));
            }
        }
        for (x, o) in tau.iter().zip(m.offset) {
            let _ = write!(row, ",{}", x + o + m.noise * gauss(&mut rng));
        }
        let _ = writeln!(csv, "{t}{row}");
        if rng.random_range(0.0..1.0) < m.repeats {
            // The same state read again at the next time stamp.
            t += 1e-3;
            let _ = writeln!(csv, "{t}{row}");
            repeated += 1;
        }
        last = row;
        t += rng.random_range(0.7e-3..2.5e-3);
    }
    assert!(!last.is_empty());
    std::fs::write(path, csv).unwrap();
    repeated
}

/// The planar arm's nominal spec and a log `name` of `seconds` of its
/// hidden twin on the shared excitation, measured with speeds.
fn planar_measured_log(name: &str, seconds: f64, seed: u64) -> (RobotSpec<f64, 2>, PathBuf) {
    let spec = presets::planar_2r_spec(3).unwrap();
    let truth = Model::new(&hidden(&spec)).unwrap();
    let f = common::excitation_2(&spec, 1);
    let log = dir().join(name);
    write_measured(&log, &truth, &f, seconds, &measured(true), seed);
    (spec, log)
}

fn options() -> IdentifyOptions {
    IdentifyOptions {
        coulomb: CoulombModel::Exact,
        filter: FilterOptions {
            cutoff_hz: 10.0,
            decimate: 5,
        },
    }
}

fn measured(speeds: bool) -> Measured {
    Measured {
        gaps: vec![(5.0, 0.6)],
        repeats: 0.05,
        noise: 2.0,
        offset: [0.15, -0.08],
        speeds,
    }
}

#[test]
fn measured_log_is_read_as_is_and_identified() {
    let spec = presets::planar_2r_spec(3).unwrap();
    let truth = Model::new(&hidden(&spec)).unwrap();
    let f = common::excitation_2(&spec, 1);
    for speeds in [false, true] {
        let log = dir().join(format!("measured_{speeds}.csv"));
        let repeated = write_measured(&log, &truth, &f, 12.0, &measured(speeds), 3);
        let inputs = Inputs {
            data: vec![log.clone()],
            window: Some((8.0, 10.0)),
            ..Inputs::default()
        };
        let out = identify_with(
            &AnySpec::from(spec.clone()),
            &inputs,
            options(),
            &FitOptions::default(),
        )
        .unwrap();
        eprintln!("{}", out.report);
        assert!(
            out.report
                .contains(&format!("({repeated} exact repeats dropped)")),
            "{}",
            out.report
        );
        // The pause and the window's two edges: four segments.
        assert!(out.report.contains("4 segment(s)"), "{}", out.report);
        let s = out.scores.unwrap();
        let (nominal, ls, ident) = (s.total(0), s.total(1), s.total(2));
        assert!(nominal > 0.05, "the hidden changes must matter: {nominal}");
        assert!(ident < 0.03, "identified on the held-out window: {ident}");
        assert!(
            ident <= 1.05 * ls,
            "constrained {ident} vs least squares {ls}"
        );
        assert!(out.report.contains("torque offsets"), "{}", out.report);
    }
}

#[test]
fn several_logs_and_folds_over_segments() {
    let spec = presets::planar_2r_spec(3).unwrap();
    let truth = Model::new(&hidden(&spec)).unwrap();
    let f = common::excitation_2(&spec, 1);
    let mut m = measured(false);
    m.gaps = vec![(3.0, 0.5), (6.0, 0.5)];
    let a = dir().join("several_a.csv");
    let b = dir().join("several_b.csv");
    write_measured(&a, &truth, &f, 9.0, &m, 4);
    write_measured(&b, &truth, &f, 9.0, &m, 5);
    let nominal = AnySpec::from(spec.clone());
    let mut inputs = Inputs {
        data: vec![a.clone(), b.clone()],
        folds: 3,
        ..Inputs::default()
    };
    let out = identify_with(&nominal, &inputs, options(), &FitOptions::default()).unwrap();
    assert!(
        out.report.contains("training: ") && out.report.contains("6 segment(s)"),
        "{}",
        out.report
    );
    let folds = out.folds.unwrap();
    assert!(folds.total(2) < 0.03, "3-fold: {}", folds.total(2));
    assert!(folds.total(0) > 0.05);
    // Seven folds need seven segments: refused, naming the option.
    inputs.folds = 7;
    let e = identify_with(&nominal, &inputs, options(), &FitOptions::default()).unwrap_err();
    assert!(format!("{e}").contains("--folds 7"), "{e}");
}

/// `--prior-weight` pulls the fit towards the nominal robot, as much as
/// it says: none leaves the identified robot where the data put it, a
/// heavy prior holds it at the nominal one (its held-out error is the
/// nominal robot's), one between lands between; each is a finished fit,
/// reported as regularised.
#[test]
fn the_prior_weight_pulls_towards_the_nominal_robot_as_much_as_it_says() {
    let (spec, log) = planar_measured_log("prior.csv", 12.0, 6);
    let inputs = Inputs {
        data: vec![log],
        window: Some((8.0, 10.0)),
        ..Inputs::default()
    };
    let nominal = AnySpec::from(spec.clone());
    let held_out = |prior: f64| {
        let fo = FitOptions {
            prior_weight: prior,
            ..FitOptions::default()
        };
        let out = identify_with(&nominal, &inputs, options(), &fo).unwrap();
        assert_eq!(
            out.report.contains("regularised towards the nominal robot"),
            prior > 0.0,
            "{}",
            out.report
        );
        assert!(
            out.report.contains("fitted subject to it (not projected)"),
            "{}",
            out.report
        );
        let s = out.scores.unwrap();
        (s.total(0), s.total(2))
    };
    let (nominal_err, free) = held_out(0.0);
    let (_, some) = held_out(0.3);
    let (_, heavy) = held_out(1e6);
    assert!(free < 0.03 && nominal_err > 0.05, "{free} {nominal_err}");
    assert!(
        (heavy - nominal_err).abs() < 0.05 * nominal_err,
        "a heavy prior keeps the nominal robot: {heavy} vs {nominal_err}"
    );
    eprintln!("held-out: nominal {nominal_err}, free {free}, prior 0.3 {some}, heavy {heavy}");
    assert!(free < some && some < heavy, "{free} < {some} < {heavy}");
}

fn small_log(
    name: &str,
    body: impl Fn(usize, f64) -> String,
    header: &str,
    rows: usize,
) -> PathBuf {
    let mut csv = format!("{header}\n");
    for k in 0..rows {
        let t = k as f64 * 1e-3;
        csv += &body(k, t);
        csv.push('\n');
    }
    let p = dir().join(name);
    std::fs::write(&p, csv).unwrap();
    p
}

/// A row stamped `t` with the values of time `tv`.
fn row(t: f64, tv: f64) -> String {
    format!(
        "{t},{},{},{},{}",
        (2.0 * tv).sin(),
        (3.0 * tv).cos(),
        (2.0 * tv).cos(),
        (3.0 * tv).sin()
    )
}

fn sine(_: usize, t: f64) -> String {
    row(t, t)
}

fn reads(path: &Path) -> Result<usize, String> {
    let opt = LogOptions::new(options().filter);
    stream_log(path, 2, &opt, 0, &mut |_| {})
        .map(|s| s.samples)
        .map_err(|e| format!("{e}"))
}

fn identify_cli(log: &Path, extra: &[&str]) -> (bool, String) {
    let out = dir().join(format!(
        "{}.toml",
        log.file_stem().unwrap().to_string_lossy()
    ));
    common::identify_planar_2r(log, &out, extra)
}

#[test]
fn logs_that_are_wrong_are_refused_with_file_line_and_column() {
    let good = small_log("good.csv", sine, "t,q1,q2,tau1,tau2", 3000);
    assert!(reads(&good).unwrap() > 400);

    let dup = small_log(
        "dup.csv",
        |k, t| format!("{},{}", sine(k, t), 0.0),
        "t,q1,q2,tau1,tau2,q1",
        3000,
    );
    let (ok, text) = identify_cli(&dup, &[]);
    assert!(
        !ok && text.contains("dup.csv:1: column `q1` appears twice"),
        "{text}"
    );

    let nan_t = small_log(
        "nan_t.csv",
        |k, t| {
            if k == 100 {
                "nan,0,0,0,0".into()
            } else {
                sine(k, t)
            }
        },
        "t,q1,q2,tau1,tau2",
        3000,
    );
    let (ok, text) = identify_cli(&nan_t, &[]);
    assert!(!ok && text.contains("nan_t.csv:102: column `t`"), "{text}");

    let back = small_log(
        "back.csv",
        |k, t| sine(k, if k == 200 { 0.1 } else { t }),
        "t,q1,q2,tau1,tau2",
        3000,
    );
    let (ok, text) = identify_cli(&back, &[]);
    assert!(
        !ok && text.contains("back.csv:202: time does not increase"),
        "{text}"
    );

    // An exact repeat (same values, next time stamp) is not an error.
    let rep = small_log(
        "rep.csv",
        |k, t| if k == 200 { row(t, 0.199) } else { row(t, t) },
        "t,q1,q2,tau1,tau2",
        3000,
    );
    assert!(reads(&rep).unwrap() > 400);

    let missing = small_log(
        "missing.csv",
        |_, t| format!("{t},0,0,0"),
        "t,q1,q2,tau1",
        100,
    );
    let (ok, text) = identify_cli(&missing, &[]);
    assert!(!ok && text.contains("missing column(s) tau2"), "{text}");

    let tiny = small_log(
        "tiny.csv",
        |k, _| row(k as f64 * 1e-300, k as f64 * 1e-3),
        "t,q1,q2,tau1,tau2",
        300,
    );
    let (ok, text) = identify_cli(&tiny, &[]);
    assert!(
        !ok && text.contains("median time step is 1.000e-300 s"),
        "{text}"
    );
}

#[test]
fn options_out_of_range_are_refused_not_panics() {
    let good = small_log("opts.csv", sine, "t,q1,q2,tau1,tau2", 3000);
    let (ok, text) = identify_cli(&good, &["--cutoff", "1e-18"]);
    assert!(
        !ok && text.contains("--cutoff 1.000e-18 Hz is too low"),
        "{text}"
    );
    let (ok, text) = identify_cli(&good, &["--cutoff", "600"]);
    assert!(!ok && text.contains("Nyquist"), "{text}");
    let (ok, text) = identify_cli(&good, &["--decimate", "18446744073709551615"]);
    assert!(
        !ok && text.contains("--decimate 18446744073709551615 must be in 1..=1000000"),
        "{text}"
    );
    let (ok, text) = identify_cli(&good, &["--cutoff", "1e300"]);
    assert!(
        !ok && !text.contains("000000000000"),
        "a 300-digit number: {text}"
    );
    // Edges eating the data: said so, with the longest segment.
    let (ok, text) = identify_cli(&good, &["--cutoff", "0.5"]);
    assert!(
        !ok && text.contains("shorter than the filter's two edges"),
        "{text}"
    );
    let (ok, text) = identify_cli(&good, &["--holdout-window", "5..1"]);
    assert!(!ok && text.contains("--holdout-window `5..1`"), "{text}");
}

#[test]
fn outputs_never_replace_an_input() {
    let log = small_log("inputs.csv", sine, "t,q1,q2,tau1,tau2", 3000);
    let before = std::fs::read(&log).unwrap();
    let l = log.to_string_lossy().to_string();
    let (ok, text) = common::identify_planar_2r(&log, &log, &[]);
    assert!(!ok && text.contains("is the --data file"), "{text}");
    assert_eq!(std::fs::read(&log).unwrap(), before);
    let robot = dir().join("robot_in.toml");
    std::fs::write(
        &robot,
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/robots/two_link.toml"))
            .unwrap(),
    )
    .unwrap();
    let r = robot.to_string_lossy().to_string();
    let (ok, text) = common::host_sim_bin(&[
        "identify", "--robot", &r, "--data", &l, "--out", &r, "--force",
    ]);
    assert!(!ok && text.contains("is the --robot file"), "{text}");
    let o = dir().join("same.toml").to_string_lossy().to_string();
    let (ok, text) = common::host_sim_bin(&[
        "identify",
        "--preset",
        "planar_2r",
        "--data",
        &l,
        "--out",
        &o,
        "--report",
        &o,
    ]);
    assert!(
        !ok && text.contains("--report") && text.contains("is the --out file"),
        "{text}"
    );
}

#[test]
fn identified_file_from_a_measured_log_goes_through_codegen() {
    let (_, log) = planar_measured_log("codegen_log.csv", 8.0, 9);
    let out = dir().join("codegen_identified.toml");
    let rs = dir().join("codegen_identified.rs");
    let (o, r) = (
        out.to_string_lossy().to_string(),
        rs.to_string_lossy().to_string(),
    );
    let (ok, text) = common::identify_planar_2r(&log, &out, &[]);
    assert!(ok, "{text}");
    // The firmware build's own code generator takes the file as it is.
    let (ok, text) = common::host_sim_bin(&["codegen", &o, "--out", &r, "--force"]);
    assert!(ok, "{text}");
    let code = std::fs::read_to_string(&rs).unwrap();
    assert!(code.contains("pub const N: usize = 2"), "{code}");
}
