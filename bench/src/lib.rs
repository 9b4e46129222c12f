//! Shared fixtures for the benchmarks: the presets, a 7-joint arm and
//! synthetic chains of any length.

use gearbot_core::actuator::{Actuator, Carrier, RotorElement};
use gearbot_core::friction::Friction;
use gearbot_core::model::{Geometry, JointKind, JointSpec, Limits, MassProperties, RobotSpec};
use gearbot_core::{Model, Real};

/// A 7-joint arm with the kinematics of a KUKA LBR iiwa 14 (standard DH,
/// `d = 0.36, 0, 0.42, 0, 0.4, 0, 0.126` m, twists ±90°), representative
/// link masses, and a motor rotor per joint on the inboard link, spinning
/// about the joint axis through a 100:1 (joints 1–4) or 160:1 harmonic
/// drive. Only for timing: the numbers are plausible, not identified.
pub fn arm7_spec<T: Real>() -> RobotSpec<T, 7> {
    use core::f64::consts::FRAC_PI_2 as H;
    let f = T::from_f64;
    let alpha = [-H, H, H, -H, -H, H, 0.0];
    let d = [0.36, 0.0, 0.42, 0.0, 0.4, 0.0, 0.126];
    let mass = [4.0, 4.0, 3.0, 2.7, 1.7, 1.8, 0.3];
    let ratio = [100.0, 100.0, 100.0, 100.0, 160.0, 160.0, 160.0];
    chain(|j| (alpha[j], d[j], 0.0, mass[j], ratio[j]), f)
}

/// A synthetic `N`-joint chain for cost-versus-length curves: alternating
/// ±90° twists, 0.1 m links, 1 kg bodies, one 50:1 motor rotor per joint on
/// the inboard link.
pub fn chain_spec<T: Real, const N: usize>() -> RobotSpec<T, N> {
    use core::f64::consts::FRAC_PI_2 as H;
    chain(
        |j| (if j % 2 == 0 { H } else { -H }, 0.05, 0.1, 1.0, 50.0),
        T::from_f64,
    )
}

fn chain<T: Real, const N: usize>(
    row: impl Fn(usize) -> (f64, f64, f64, f64, f64),
    f: fn(f64) -> T,
) -> RobotSpec<T, N> {
    let joint = |j: usize| {
        let (alpha, d, a, _, _) = row(j);
        JointSpec {
            kind: JointKind::Revolute,
            geometry: Geometry::Dh {
                a: f(a),
                alpha: f(alpha),
                d: f(d),
                theta: T::ZERO,
            },
            limits: Limits::default(),
            friction: Friction {
                viscous: f(0.5),
                coulomb_positive: f(1.0),
                coulomb_negative: f(1.2),
                load: None,
            },
        }
    };
    let link = |j: usize| {
        let m = row(j).3;
        MassProperties::new(
            f(m),
            [f(0.01), f(-0.02), f(0.03)],
            [f(0.02 * m), f(0.025 * m), f(0.015 * m)],
        )
    };
    let actuator = |j: usize| {
        let k = row(j).4;
        Actuator::geared_motor(
            f(k),
            RotorElement::motor(
                Carrier::Inboard,
                f(k),
                [T::ZERO, T::ZERO, T::ONE],
                f(1.2e-4),
            ),
        )
    };
    RobotSpec {
        joints: core::array::from_fn(joint),
        links: core::array::from_fn(link),
        actuators: core::array::from_fn(actuator),
        gravity: [T::ZERO, T::ZERO, f(-9.81)],
        payload: None,
    }
}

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
