//! Shared fixtures for the benchmarks: a benchmark state and a model builder;
//! the 7-joint arm and the synthetic chains are gearbot-core presets.

use gearbot_core::{Model, Real, RobotSpec};

pub use gearbot_core::presets::{arm7_spec, chain_spec};

/// A deterministic, varied joint state for benchmarks: `(q, qd, qdd)`.
pub fn state<T: Real, const N: usize>() -> ([T; N], [T; N], [T; N]) {
    let f = |i: usize, s: f64| T::from_f64(s * (0.3 + 0.17 * i as f64).sin());
    (
        core::array::from_fn(|i| f(i, 1.0)),
        core::array::from_fn(|i| f(i + 3, 2.0)),
        core::array::from_fn(|i| f(i + 7, 4.0)),
    )
}

/// Builds a model, panicking on an invalid fixture (benchmarks only).
pub fn build<T: Real, const N: usize>(spec: &RobotSpec<T, N>) -> Model<T, N> {
    match Model::new(spec) {
        Ok(m) => m,
        Err(e) => panic!("benchmark fixture is invalid: {e}"),
    }
}

/// The top-level README's code, compiled and run as a doctest.
#[cfg(doctest)]
#[doc = include_str!("../../README.md")]
pub struct ReadmeDoctests;
