//! Forward dynamics.

use super::crba::crba_placed;
use super::place_joints_factored;
use super::rnea::{add_friction, rnea_with_gravity_placed};
use crate::friction::CoulombModel;
use crate::{Data, Model, Real};
use core::fmt;

/// Numerical trouble in an algorithm that can fail.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum DynamicsError {
    /// An input (q, qd, tau) is NaN or infinite.
    NonFiniteInput {
        /// First joint with a non-finite input.
        joint: usize,
    },
    /// The mass matrix lost positive definiteness at this pivot.
    SingularMassMatrix {
        /// Joint of the failing pivot.
        joint: usize,
    },
    /// The fixed-point iteration for load-dependent friction did not settle
    /// (friction coefficients so large that friction outweighs inertia);
    /// [`Data::qdd`](crate::Data::qdd) holds the last iterate.
    FrictionNotConverged,
}

impl fmt::Display for DynamicsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            DynamicsError::NonFiniteInput { joint } => {
                write!(f, "joint {joint}: non-finite state or force")
            }
            DynamicsError::FrictionNotConverged => {
                f.write_str("load-dependent friction iteration did not converge")
            }
            DynamicsError::SingularMassMatrix { joint } => {
                write!(f, "joint {joint}: mass matrix not positive definite")
            }
        }
    }
}

impl core::error::Error for DynamicsError {}

/// Forward dynamics: solves `M(q) qdd = tau − b(q, qd) − τ_f(qd)` for the
/// joint accelerations, into [`Data::qdd`] (and returned).
///
/// `M` from [`crba`](super::crba) with the full rotor terms, `b` from
/// [`nonlinear_effects`](super::nonlinear_effects), friction per `coulomb`
/// (use [`CoulombModel::Smooth`] for simulation). Load-dependent friction
/// depends on the reaction forces, which depend on `qdd`: it is solved by
/// fixed-point iteration (friction at the reactions of the previous `qdd`,
/// starting from `qdd = 0`) until `qdd` changes by less than `64 ε` relative,
/// at most 12 passes. Each pass shrinks the error by
/// the friction's sensitivity to `qdd` (`c (d/2) |∂F_l/∂qdd| |M⁻¹|`, well
/// below 0.1 for real bearings), so a few passes reach working precision.
/// The solve is an in-place Cholesky factorization: no allocation. The
/// joint placements (one sin/cos per revolute joint) are computed once and
/// shared by the mass matrix and every Newton–Euler pass.
///
/// # Errors
/// [`DynamicsError::NonFiniteInput`] for a NaN/∞ input,
/// [`DynamicsError::SingularMassMatrix`] if `M` is not positive definite,
/// [`DynamicsError::FrictionNotConverged`] if the load-friction iteration
/// is still moving by more than `100 √ε` (relative) after its last pass.
///
/// # Examples
/// ```
/// use gearbot_core::{presets, Data, CoulombModel};
/// use gearbot_core::algorithm::{forward_dynamics, rnea};
/// let model = presets::planar_2r::<f64>(4).unwrap();
/// let mut data = Data::new();
/// let (q, qd) = ([0.3, -0.2], [0.1, 0.4]);
/// let tau = *rnea(&model, &mut data, &q, &qd, &[1.0, -2.0]);
/// let qdd = forward_dynamics(&model, &mut data, &q, &qd, &tau, CoulombModel::Off).unwrap();
/// assert!((qdd[0] - 1.0).abs() < 1e-9 && (qdd[1] + 2.0).abs() < 1e-9);
/// ```
#[doc(alias = "ABA")]
#[doc(alias = "FD")]
pub fn forward_dynamics<'d, T: Real, const N: usize>(
    model: &Model<T, N>,
    data: &'d mut Data<T, N>,
    q: &[T; N],
    qd: &[T; N],
    tau: &[T; N],
    coulomb: CoulombModel<T>,
) -> Result<&'d [T; N], DynamicsError> {
    if let Some(joint) =
        (0..N).find(|&i| !(q[i].is_finite() && qd[i].is_finite() && tau[i].is_finite()))
    {
        return Err(DynamicsError::NonFiniteInput { joint });
    }
    // The joint placements are computed once here and shared by the mass
    // matrix and every Newton–Euler pass below.
    place_joints_factored(model, data, q);
    crba_placed(model, data);
    data.factor = data.mass_matrix;
    cholesky_in_place(&mut data.factor)
        .map_err(|joint| DynamicsError::SingularMassMatrix { joint })?;
    let passes = if model.has_load_friction && coulomb != CoulombModel::Off {
        LOAD_FRICTION_PASSES
    } else {
        1
    };
    let mut qdd = [T::ZERO; N];
    let mut settled = true;
    for pass in 0..passes {
        let previous = qdd;
        rnea_with_gravity_placed(model, data, q, qd, &qdd, -model.gravity);
        add_friction(model, data, qd, coulomb);
        // The pass at `qdd` returned M qdd + b + τ_f; remove M qdd to keep b + τ_f.
        let m_qdd = mul_lower_cholesky_product(&data.factor, &qdd);
        for i in 0..N {
            data.rhs[i] = tau[i] - (data.tau[i] - m_qdd[i]);
        }
        qdd = data.rhs;
        cholesky_solve(&data.factor, &mut qdd);
        let (mut change, mut size) = (T::ZERO, T::ONE);
        for i in 0..N {
            change = change.max((qdd[i] - previous[i]).abs());
            size = size.max(qdd[i].abs());
        }
        if !(change > T::from_f64(64.0) * T::EPSILON * size) {
            break;
        }
        if passes > 1 && pass + 1 == passes {
            settled = !(change > T::from_f64(100.0) * T::EPSILON.sqrt() * size);
        }
    }
    data.qdd = qdd;
    if !settled {
        return Err(DynamicsError::FrictionNotConverged);
    }
    Ok(&data.qdd)
}

/// The most fixed-point passes [`forward_dynamics`] makes for load-dependent
/// friction (each pass is one RNEA).
const LOAD_FRICTION_PASSES: usize = 12;

/// `L Lᵀ x` from the factor stored in the lower triangle.
fn mul_lower_cholesky_product<T: Real, const N: usize>(l: &[[T; N]; N], x: &[T; N]) -> [T; N] {
    let mut y = [T::ZERO; N];
    for i in 0..N {
        for k in i..N {
            y[i] += l[k][i] * x[k];
        }
    }
    let mut out = [T::ZERO; N];
    for i in 0..N {
        for k in 0..=i {
            out[i] += l[i][k] * y[k];
        }
    }
    out
}

/// Cholesky factorization `M = L Lᵀ` in place (lower triangle); on failure
/// returns the index of the vanishing pivot. A pivot counts as vanished when
/// it falls below `0.01 √ε · M_jj` (1.5e-10 for f64, 3.5e-6 for f32: the
/// joint's motion is a combination of the others'), or below `ε · max_k M_kk`
/// (a near-massless, inertia-free leaf): the matrix is singular at working
/// precision.
pub(crate) fn cholesky_in_place<T: Real, const N: usize>(m: &mut [[T; N]; N]) -> Result<(), usize> {
    let rel = T::EPSILON.sqrt().max(T::from_f64(1e-12)) * T::from_f64(1e-2);
    let floor = T::EPSILON * (0..N).fold(T::ZERO, |a, k| a.max(m[k][k].abs()));
    for j in 0..N {
        let mut d = m[j][j];
        for k in 0..j {
            d -= m[j][k] * m[j][k];
        }
        if !(d > rel * m[j][j].abs()) || !(d > floor) || !d.is_finite() {
            return Err(j);
        }
        let d = d.sqrt();
        m[j][j] = d;
        let inv = T::ONE / d;
        for i in j + 1..N {
            let mut s = m[i][j];
            for k in 0..j {
                s -= m[i][k] * m[j][k];
            }
            m[i][j] = s * inv;
        }
    }
    Ok(())
}

/// Solves `L Lᵀ x = b` in place.
pub(crate) fn cholesky_solve<T: Real, const N: usize>(l: &[[T; N]; N], x: &mut [T; N]) {
    for i in 0..N {
        let mut s = x[i];
        for k in 0..i {
            s -= l[i][k] * x[k];
        }
        x[i] = s / l[i][i];
    }
    for i in (0..N).rev() {
        let mut s = x[i];
        for k in i + 1..N {
            s -= l[k][i] * x[k];
        }
        x[i] = s / l[i][i];
    }
}

#[cfg(test)]
mod tests {
    use super::{forward_dynamics, DynamicsError};
    use crate::friction::LoadFriction;
    use crate::{presets, CoulombModel, Data, Model};

    /// Load-dependent friction strong enough to outweigh inertia has no
    /// fixed point to iterate to: reported, not returned as a result.
    #[test]
    fn runaway_load_friction_is_reported() {
        let smooth = CoulombModel::Smooth {
            velocity_scale: 1e-3,
        };
        let (q, qd, tau) = (
            [0.1, 0.2, 0.3, 0.05],
            [0.4, -0.3, 1.0, 0.2],
            [50.0, -20.0, 3.0, 40.0],
        );
        let mut data = Data::new();
        let sane: Model<f64, 4> = presets::gantry().unwrap();
        assert!(forward_dynamics(&sane, &mut data, &q, &qd, &tau, smooth).is_ok());
        let mut spec = presets::gantry_spec::<f64>();
        for j in spec.joints.iter_mut() {
            j.friction.load = Some(LoadFriction {
                coefficient: 5.0,
                shaft_diameter: 0.03,
            });
        }
        let runaway = Model::new(&spec).unwrap();
        let r = forward_dynamics(&runaway, &mut data, &q, &qd, &tau, smooth);
        assert_eq!(r.err(), Some(DynamicsError::FrictionNotConverged));
    }
}
