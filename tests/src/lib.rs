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

use gearbot_core::actuator::{Actuator, RigidPart, RotorElement};
use gearbot_core::friction::{Friction, LoadFriction};
use gearbot_core::model::{Geometry, JointSpec, Limits, MassProperties, Payload, Range, RobotSpec};
use gearbot_core::Real;

/// Every number of `spec` converted to `T` (rounded for `f32`).
pub fn cast_spec<T: Real, const N: usize>(spec: &RobotSpec<f64, N>) -> RobotSpec<T, N> {
    let f = T::from_f64;
    let a3 = |a: [f64; 3]| a.map(f);
    RobotSpec {
        joints: core::array::from_fn(|i| {
            let j = &spec.joints[i];
            JointSpec {
                kind: j.kind,
                geometry: match j.geometry {
                    Geometry::Dh { a, alpha, d, theta } => Geometry::Dh {
                        a: f(a),
                        alpha: f(alpha),
                        d: f(d),
                        theta: f(theta),
                    },
                    Geometry::ModifiedDh { a, alpha, d, theta } => Geometry::ModifiedDh {
                        a: f(a),
                        alpha: f(alpha),
                        d: f(d),
                        theta: f(theta),
                    },
                    Geometry::Origin { xyz, rpy, axis } => Geometry::Origin {
                        xyz: a3(xyz),
                        rpy: a3(rpy),
                        axis: a3(axis),
                    },
                },
                limits: Limits {
                    position: j.limits.position.map(|r| Range {
                        min: f(r.min),
                        max: f(r.max),
                    }),
                    velocity: j.limits.velocity.map(f),
                    torque: j.limits.torque.map(f),
                },
                friction: Friction {
                    viscous: f(j.friction.viscous),
                    coulomb_positive: f(j.friction.coulomb_positive),
                    coulomb_negative: f(j.friction.coulomb_negative),
                    load: j.friction.load.map(|l| LoadFriction {
                        coefficient: f(l.coefficient),
                        shaft_diameter: f(l.shaft_diameter),
                    }),
                },
            }
        }),
        links: core::array::from_fn(|i| {
            let l = &spec.links[i];
            MassProperties {
                mass: f(l.mass),
                com: a3(l.com),
                inertia: l.inertia.map(a3),
            }
        }),
        actuators: core::array::from_fn(|i| {
            let a = &spec.actuators[i];
            let mut out = Actuator::<T>::direct();
            out.gear_ratio = f(a.gear_ratio);
            out.efficiency = f(a.efficiency);
            for r in a.rotors.iter() {
                let _ = out.rotors.push(RotorElement {
                    carrier: r.carrier,
                    ratio: f(r.ratio),
                    axis: a3(r.axis),
                    axial_inertia: f(r.axial_inertia),
                    transverse_inertia: f(r.transverse_inertia),
                    mass: f(r.mass),
                    position: a3(r.position),
                    count: r.count,
                });
            }
            for p in a.parts.iter() {
                let _ = out.parts.push(RigidPart {
                    carrier: p.carrier,
                    mass: f(p.mass),
                    position: a3(p.position),
                    axis: a3(p.axis),
                    axial_inertia: f(p.axial_inertia),
                    transverse_inertia: f(p.transverse_inertia),
                });
            }
            out
        }),
        gravity: a3(spec.gravity),
        payload: spec.payload.map(|p| Payload {
            mass: f(p.mass),
            radius: f(p.radius),
            position: a3(p.position),
        }),
    }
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
