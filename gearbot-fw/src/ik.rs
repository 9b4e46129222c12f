//! Inverse kinematics for Cartesian end points: closed form for the planar
//! 2R arm, damped least squares for any chain.
//!
//! These run when a move is planned, not in the control step.

use gearbot_core::algorithm::tip_jacobian;
use gearbot_core::spatial::Vec3;
use gearbot_core::{Data, Model, Real};

/// Which of the two planar 2R solutions.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Elbow {
    /// `q2 ≥ 0`: the elbow lies clockwise of the base→tip line (below it
    /// for a tip to the right of the base).
    Down,
    /// `q2 ≤ 0`.
    Up,
}

/// Why inverse kinematics failed.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum IkError {
    /// The target is outside the workspace (farther than `l1 + l2` or nearer
    /// than `|l1 − l2|`).
    Unreachable,
    /// A NaN/∞ input, or a link length that is not positive.
    InvalidInput,
    /// Damped least squares did not reach the tolerance within the
    /// iteration budget.
    NotConverged {
        /// Remaining position error, m.
        residual: f64,
    },
}

impl core::fmt::Display for IkError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            IkError::Unreachable => f.write_str("target outside the workspace"),
            IkError::InvalidInput => f.write_str("non-finite or non-physical input"),
            IkError::NotConverged { residual } => {
                write!(f, "no convergence, residual {residual} m")
            }
        }
    }
}
impl core::error::Error for IkError {}

/// Closed-form inverse kinematics of a planar 2R arm with links `l1`, `l2`
/// (m) and joint angles measured as in standard DH (`x = l1 c1 + l2 c12`):
/// `c2 = (x² + y² − l1² − l2²) / (2 l1 l2)`, `q2 = ±acos c2`,
/// `q1 = atan2(y, x) − atan2(l2 s2, l1 + l2 c2)` (Spong et al., §3.3).
/// Targets with `|c2|` up to `1 + 1e-6` (`1 + 3.5e-6` for f32) are pulled
/// onto the boundary of the workspace (the stretched start of
/// [`PLANAR_2R_MOVE`]).
///
/// [`PLANAR_2R_MOVE`]: gearbot_core::presets::PLANAR_2R_MOVE
///
/// # Errors
/// [`IkError::Unreachable`], [`IkError::InvalidInput`].
///
/// # Examples
/// ```
/// use gearbot_fw::ik::{planar_2r, Elbow};
/// let q = planar_2r(0.4499_f64, 0.5864, 0.4, 0.4, Elbow::Down).unwrap();
/// let (x, y) = (0.4 * q[0].cos() + 0.4 * (q[0] + q[1]).cos(),
///               0.4 * q[0].sin() + 0.4 * (q[0] + q[1]).sin());
/// assert!((x - 0.4499).abs() < 1e-12 && (y - 0.5864).abs() < 1e-12 && q[1] > 0.0);
/// ```
pub fn planar_2r<T: Real>(x: T, y: T, l1: T, l2: T, elbow: Elbow) -> Result<[T; 2], IkError> {
    let finite = x.is_finite() && y.is_finite() && l1.is_finite() && l2.is_finite();
    if !(finite && l1 > T::ZERO && l2 > T::ZERO) {
        return Err(IkError::InvalidInput);
    }
    let c2 = (x * x + y * y - l1 * l1 - l2 * l2) / (T::TWO * l1 * l2);
    let tol = T::EPSILON.sqrt() * T::from_f64(0.01);
    let tol = tol.max(T::from_f64(1e-6));
    if c2 > T::ONE + tol || c2 < -T::ONE - tol {
        return Err(IkError::Unreachable);
    }
    let c2 = c2.max(-T::ONE).min(T::ONE);
    let mut q2 = c2.acos();
    if elbow == Elbow::Up {
        q2 = -q2;
    }
    let (s2, c2) = q2.sin_cos();
    let q1 = y.atan2(x) - (l2 * s2).atan2(l1 + l2 * c2);
    Ok([q1, q2])
}

/// Settings of [`damped_least_squares`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DlsConfig<T> {
    /// Damping `λ`, m (> 0): the step is `Jᵀ (J Jᵀ + λ² I)⁻¹ e`.
    pub damping: T,
    /// Stop when `|e| <` this, m.
    pub tolerance: T,
    /// Iteration budget.
    pub max_iterations: u32,
    /// Largest joint step per iteration, rad (m); longer steps are scaled down.
    pub max_step: T,
}

impl<T: Real> Default for DlsConfig<T> {
    fn default() -> Self {
        Self {
            damping: T::from_f64(0.01),
            tolerance: T::from_f64(1e-6),
            max_iterations: 200,
            max_step: T::from_f64(0.2),
        }
    }
}

/// Damped-least-squares inverse kinematics for the position of `tool` (a
/// point in the last link's frame): from `q0`, iterate
/// `q += Jᵀ (J Jᵀ + λ² I)⁻¹ (p* − p(q))` (Wampler 1986; Buss 2004 eq. 11)
/// with the translational Jacobian of [`tip_jacobian`]. Works for any
/// chain, redundant or not; joint limits are not enforced. Each iteration is
/// one forward-kinematics pass and a 3×3 solve.
///
/// # Errors
/// [`IkError::InvalidInput`] for non-finite inputs or settings,
/// [`IkError::NotConverged`] if the budget runs out (then the target is
/// likely out of reach).
///
/// # Examples
/// ```
/// use gearbot_core::{presets, Data, spatial::Vec3};
/// use gearbot_fw::ik::{damped_least_squares, DlsConfig};
/// let model = presets::planar_2r::<f64>(3).unwrap();
/// let mut data = Data::new();
/// let target = Vec3::new(0.4499, 0.5864, 0.0);
/// let q = damped_least_squares(&model, &mut data, &[0.1, 0.5], target, Vec3::zero(),
///                              &DlsConfig::default()).unwrap();
/// let p = gearbot_core::algorithm::tip_position(&model, &mut data, &q, Vec3::zero());
/// assert!((p.x - 0.4499).abs() < 1e-5 && (p.y - 0.5864).abs() < 1e-5);
/// ```
pub fn damped_least_squares<T: Real, const N: usize>(
    model: &Model<T, N>,
    data: &mut Data<T, N>,
    q0: &[T; N],
    target: Vec3<T>,
    tool: Vec3<T>,
    config: &DlsConfig<T>,
) -> Result<[T; N], IkError> {
    let finite = q0.iter().all(|x| x.is_finite())
        && [target.x, target.y, target.z, tool.x, tool.y, tool.z]
            .iter()
            .all(|x| x.is_finite());
    let cfg_ok = config.damping.is_finite()
        && config.damping > T::ZERO
        && config.tolerance > T::ZERO
        && config.max_step > T::ZERO
        && config.max_step.is_finite();
    if !(finite && cfg_ok) {
        return Err(IkError::InvalidInput);
    }
    let mut q = *q0;
    let lambda2 = config.damping * config.damping;
    let mut residual = T::ZERO;
    for _ in 0..=config.max_iterations {
        let (jac, p) = tip_jacobian(model, data, &q, tool);
        let e = [target.x - p.x, target.y - p.y, target.z - p.z];
        residual = (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt();
        if !residual.is_finite() {
            return Err(IkError::InvalidInput);
        }
        if residual < config.tolerance {
            return Ok(q);
        }
        // A = J Jᵀ + λ² I (3×3, symmetric positive definite), solve A y = e.
        let mut a = [[T::ZERO; 3]; 3];
        for (r, row) in a.iter_mut().enumerate() {
            for (c, v) in row.iter_mut().enumerate() {
                let mut s = if r == c { lambda2 } else { T::ZERO };
                for (x, y) in jac[r].iter().zip(jac[c].iter()) {
                    s += *x * *y;
                }
                *v = s;
            }
        }
        let y = solve3(&a, &e).ok_or(IkError::InvalidInput)?;
        let mut dq = [T::ZERO; N];
        let mut norm2 = T::ZERO;
        for (j, d) in dq.iter_mut().enumerate() {
            *d = jac[0][j] * y[0] + jac[1][j] * y[1] + jac[2][j] * y[2];
            norm2 += *d * *d;
        }
        let norm = norm2.sqrt();
        let scale = if norm > config.max_step {
            config.max_step / norm
        } else {
            T::ONE
        };
        for (qj, d) in q.iter_mut().zip(dq.iter()) {
            *qj += *d * scale;
        }
    }
    Err(IkError::NotConverged {
        residual: residual.to_f64(),
    })
}

/// Solves a 3×3 system by Cramer's rule; `None` if singular.
fn solve3<T: Real>(a: &[[T; 3]; 3], b: &[T; 3]) -> Option<[T; 3]> {
    let det3 = |m: &[[T; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det3(a);
    if !(d.abs() > T::ZERO) || !d.is_finite() {
        return None;
    }
    let mut x = [T::ZERO; 3];
    for (k, xk) in x.iter_mut().enumerate() {
        let mut m = *a;
        for (row, bv) in m.iter_mut().zip(b.iter()) {
            row[k] = *bv;
        }
        *xk = det3(&m) / d;
    }
    Some(x)
}
