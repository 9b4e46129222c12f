//! Independent reference implementations and fixtures used by the
//! cross-check tests in `tests/`.
//!
//! - [`lagrange`]: the Lagrangian route (body Jacobians, each rotor its own
//!   body, Coriolis from the differentiated mass matrix, gravity from the
//!   potential), built from a [`RobotSpec`] only;
//! - [`random`]: random physically valid robots and states;
//! - [`rng`]: a seeded generator, so every test is deterministic.
//!
//! The checks themselves are the integration tests in `tests/` (run
//! `cargo test -p gearbot-tests --release`; each file states its
//! tolerances): `lagrange_vs_rnea` (the independent route on every preset,
//! random robots and member-by-member gearboxes), `lagrange_reference` (the
//! reference checked against itself), `cross_checks` (RNEA columns vs CRBA,
//! forward vs inverse dynamics with friction, energies, power balance,
//! payload), `closed_forms`, `friction_and_drives`, `f32_vs_f64`,
//! `bad_inputs`, `no_panic` (proptest) and `micromath_accuracy`.
//!
//! `--features micromath` switches gearbot-core's `micromath` feature on for
//! the whole build (Cargo unifies features), so every `f32` result then uses
//! micromath's trigonometry: `micromath_accuracy` additionally checks the
//! routing, and `f32_vs_f64` detects it ([`micromath_active`]) and widens its
//! bound. Without the feature, `micromath_accuracy` tests micromath's
//! functions directly and the other tests run on libm.

pub mod lagrange;
pub mod random;
pub mod rng;

use gearbot_core::model::RobotSpec;
use gearbot_core::Real;

/// Every number of `spec` converted to `T` (rounded for `f32`).
pub fn cast_spec<T: Real, const N: usize>(spec: &RobotSpec<f64, N>) -> RobotSpec<T, N> {
    spec.cast()
}

/// `max_i |a_i − b_i|`.
pub fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// `max_i |a_i|`.
pub fn max_abs(a: &[f64]) -> f64 {
    a.iter().map(|x| x.abs()).fold(0.0, f64::max)
}

/// `true` when gearbot-core's `f32` trig comes from micromath (the feature
/// may be switched on by workspace feature unification from any crate).
/// Detected by an error far above any `f32` rounding (micromath's sine is
/// off by ~1e-3 rad, gearbot-core's own `f32` kernel by ~1e-7).
pub fn micromath_active() -> bool {
    (0..64).any(|i| {
        let x = 0.1 * i as f32;
        (f64::from(<f32 as Real>::sin(x)) - f64::from(x).sin()).abs() > 1e-5
    })
}

/// `n` in a debug build, `5 n` in a release build: the release run (the
/// one CI makes) tries more random robots and states in the same time.
pub fn scaled(n: usize) -> usize {
    if cfg!(debug_assertions) {
        n
    } else {
        5 * n
    }
}
