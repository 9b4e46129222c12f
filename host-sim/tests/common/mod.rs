//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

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
