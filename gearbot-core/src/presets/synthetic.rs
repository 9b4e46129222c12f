use crate::actuator::{Actuator, Carrier, RotorElement};
use crate::friction::Friction;
use crate::model::{Geometry, JointKind, JointSpec, Limits, MassProperties, RobotSpec};
use crate::{Model, ModelError, Real};

/// A 7-joint arm for timing and examples: the kinematics of a KUKA LBR
/// iiwa 14 (standard DH, `d = 0.36, 0, 0.42, 0, 0.4, 0, 0.126` m, twists
/// ±90°), representative link masses (4, 4, 3, 2.7, 1.7, 1.8, 0.3 kg) with
/// small centre offsets, and per joint a motor rotor (`1.2e-4` kg·m²) on
/// the inboard link spinning about the joint axis through a 100:1 (joints
/// 1–4) or 160:1 harmonic drive, viscous 0.5 N·m·s/rad and asymmetric
/// Coulomb 1.0 / 1.2 N·m friction. The numbers are plausible, not
/// identified: use it to size a controller, not to control an iiwa.
pub fn arm7_spec<T: Real>() -> RobotSpec<T, 7> {
    use core::f64::consts::FRAC_PI_2 as H;
    let alpha = [-H, H, H, -H, -H, H, 0.0];
    let d = [0.36, 0.0, 0.42, 0.0, 0.4, 0.0, 0.126];
    let mass = [4.0, 4.0, 3.0, 2.7, 1.7, 1.8, 0.3];
    let ratio = [100.0, 100.0, 100.0, 100.0, 160.0, 160.0, 160.0];
    chain(|j| (alpha[j], d[j], 0.0, mass[j], ratio[j]))
}

/// [`arm7_spec`], built.
///
/// # Errors
/// None in practice; the signature is that of [`Model::new`].
pub fn arm7<T: Real>() -> Result<Model<T, 7>, ModelError> {
    Model::new(&arm7_spec())
}

/// A synthetic `N`-joint chain for cost-against-length measurements:
/// alternating ±90° twists, 0.1 m links with 0.05 m offsets, 1 kg bodies,
/// one 50:1 motor rotor per joint on the inboard link, the same friction as
/// [`arm7_spec`].
pub fn chain_spec<T: Real, const N: usize>() -> RobotSpec<T, N> {
    use core::f64::consts::FRAC_PI_2 as H;
    chain(|j| (if j % 2 == 0 { H } else { -H }, 0.05, 0.1, 1.0, 50.0))
}

/// `(alpha, d, a, mass, gear ratio)` per joint → a chain with one motor
/// rotor per joint on its inboard link, about the joint axis.
fn chain<T: Real, const N: usize>(
    row: impl Fn(usize) -> (f64, f64, f64, f64, f64),
) -> RobotSpec<T, N> {
    let f = T::from_f64;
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
        let k = f(row(j).4);
        let z = [T::ZERO, T::ZERO, T::ONE];
        Actuator::geared_motor(k, RotorElement::motor(Carrier::Inboard, k, z, f(1.2e-4)))
    };
    RobotSpec {
        joints: core::array::from_fn(joint),
        links: core::array::from_fn(link),
        actuators: core::array::from_fn(actuator),
        gravity: [T::ZERO, T::ZERO, f(-9.81)],
        payload: None,
    }
}
