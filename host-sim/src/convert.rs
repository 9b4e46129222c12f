//! `f64` → `f32` conversion of a robot spec: the firmware runs the `f32`
//! instantiation of the same model the `f64` plant simulates.

use gearbot_core::actuator::RigidPart;
use gearbot_core::friction::LoadFriction;
use gearbot_core::model::{Geometry, JointSpec, Limits, MassProperties, Payload, Range};
use gearbot_core::{Actuator, Friction, RobotSpec, RotorElement};

fn c(x: f64) -> f32 {
    x as f32
}
fn c3(a: [f64; 3]) -> [f32; 3] {
    a.map(c)
}

/// The spec with every number rounded to `f32`.
pub fn spec_f32<const N: usize>(s: &RobotSpec<f64, N>) -> RobotSpec<f32, N> {
    RobotSpec {
        joints: core::array::from_fn(|j| joint(&s.joints[j])),
        links: core::array::from_fn(|i| {
            let l = &s.links[i];
            MassProperties {
                mass: c(l.mass),
                com: c3(l.com),
                inertia: l.inertia.map(c3),
            }
        }),
        actuators: core::array::from_fn(|j| actuator(&s.actuators[j])),
        gravity: c3(s.gravity),
        payload: s.payload.map(payload_f32),
    }
}

/// A payload rounded to `f32`.
pub fn payload_f32(p: Payload<f64>) -> Payload<f32> {
    Payload {
        mass: c(p.mass),
        radius: c(p.radius),
        position: c3(p.position),
    }
}

fn joint(j: &JointSpec<f64>) -> JointSpec<f32> {
    JointSpec {
        kind: j.kind,
        geometry: match j.geometry {
            Geometry::Dh { a, alpha, d, theta } => Geometry::Dh {
                a: c(a),
                alpha: c(alpha),
                d: c(d),
                theta: c(theta),
            },
            Geometry::ModifiedDh { a, alpha, d, theta } => Geometry::ModifiedDh {
                a: c(a),
                alpha: c(alpha),
                d: c(d),
                theta: c(theta),
            },
            Geometry::Origin { xyz, rpy, axis } => Geometry::Origin {
                xyz: c3(xyz),
                rpy: c3(rpy),
                axis: c3(axis),
            },
        },
        limits: Limits {
            position: j.limits.position.map(|r| Range {
                min: c(r.min),
                max: c(r.max),
            }),
            velocity: j.limits.velocity.map(c),
            torque: j.limits.torque.map(c),
        },
        friction: Friction {
            viscous: c(j.friction.viscous),
            coulomb_positive: c(j.friction.coulomb_positive),
            coulomb_negative: c(j.friction.coulomb_negative),
            load: j.friction.load.map(|l| LoadFriction {
                coefficient: c(l.coefficient),
                shaft_diameter: c(l.shaft_diameter),
            }),
        },
    }
}

fn actuator(a: &Actuator<f64>) -> Actuator<f32> {
    let mut out = Actuator::direct();
    out.gear_ratio = c(a.gear_ratio);
    out.efficiency = c(a.efficiency);
    for r in a.rotors.iter() {
        // Same capacity on both sides: cannot overflow.
        let _ = out.rotors.push(RotorElement {
            carrier: r.carrier,
            ratio: c(r.ratio),
            axis: c3(r.axis),
            axial_inertia: c(r.axial_inertia),
            transverse_inertia: c(r.transverse_inertia),
            mass: c(r.mass),
            position: c3(r.position),
            count: r.count,
        });
    }
    for p in a.parts.iter() {
        let _ = out.parts.push(RigidPart {
            carrier: p.carrier,
            mass: c(p.mass),
            position: c3(p.position),
            axis: c3(p.axis),
            axial_inertia: c(p.axial_inertia),
            transverse_inertia: c(p.transverse_inertia),
        });
    }
    out
}
