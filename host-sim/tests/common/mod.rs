//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

/// A shipped scenario, `host-sim/scenarios/NAME.toml`.
pub fn scenario_file(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios")
        .join(format!("{name}.toml"))
}

/// A shipped scenario, loaded and resolved (an error fails the test).
pub fn load_scenario(name: &str) -> host_sim::scenario::Resolved {
    host_sim::scenario::load(Some(&scenario_file(name))).unwrap_or_else(|e| panic!("{e}"))
}

/// Runs a shipped scenario in process (a load or run error fails the test).
pub fn run_scenario(name: &str) -> host_sim::sim::RunOutput {
    host_sim::sim::run(&load_scenario(name), false).unwrap()
}

/// A fresh, empty temporary folder for one test.
pub fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("host-sim-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs the command line with `args` (program name added).
pub fn cli(args: &[&str]) -> anyhow::Result<()> {
    let mut v = vec!["host-sim"];
    v.extend_from_slice(args);
    host_sim::cli::main_with(v)
}

/// `host-sim identify --preset planar_2r --data LOG --out OUT --force`
/// with `extra` after it: whether it succeeded, and what it printed.
pub fn identify_planar_2r(log: &Path, out: &Path, extra: &[&str]) -> (bool, String) {
    let (l, o) = (log.to_string_lossy(), out.to_string_lossy());
    let mut args = vec![
        "identify",
        "--preset",
        "planar_2r",
        "--data",
        &l,
        "--out",
        &o,
        "--force",
    ];
    args.extend_from_slice(extra);
    host_sim_bin(&args)
}

/// Runs the host-sim binary: whether it succeeded, and its standard error
/// and output together (a panic fails the test).
pub fn host_sim_bin(args: &[&str]) -> (bool, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_host-sim"))
        .args(args)
        .output()
        .unwrap();
    let text =
        String::from_utf8_lossy(&out.stderr).to_string() + &String::from_utf8_lossy(&out.stdout);
    assert_ne!(out.status.code(), Some(101), "panic: {text}");
    (out.status.success(), text)
}

/// An excitation of a two-joint arm (4 s, 5 harmonics, 30 candidates).
pub fn excitation_2(
    spec: &gearbot_core::model::RobotSpec<f64, 2>,
    seed: u64,
) -> host_sim::ident::excite::Fourier {
    use host_sim::ident::{base::BaseParams, excite, params::ParamSet};
    let set = ParamSet::new(spec).unwrap();
    let base = BaseParams::find(&set, 200, 12);
    let opt = excite::ExciteOptions {
        period: 4.0,
        harmonics: 5,
        center: None,
        amplitude: 1.0,
        velocity: 2.0,
        acceleration: 10.0,
        iterations: 30,
        seed,
    };
    excite::design(&set, &base, &opt, &indicatif::ProgressBar::hidden())
        .unwrap()
        .traj
}
