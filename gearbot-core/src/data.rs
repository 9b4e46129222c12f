//! Per-call workspace.

use crate::model::RigidInertia;
use crate::spatial::{JointRotation, Mat3, PreRotation, Vec3};
use crate::Real;

/// Scratch and results of the algorithms for an `N`-joint model: the
/// Model/Data split of Pinocchio and MuJoCo. Create one per thread of
/// control (it is plain data, a few kB for six joints; no allocation) and
/// pass it with the [`Model`](crate::Model) to every algorithm.
///
/// After [`rnea`](crate::algorithm::rnea) (and the functions built on it),
/// `joint_force[i]` and `joint_moment[i]` hold the reaction that link `i-1`
/// (or the base) exerts on link `i` through joint `i`, in joint `i`'s frame:
/// force in N, moment about the joint-frame origin in N·m. With the gravity
/// term included, as Newton–Euler computes it.
#[derive(Clone, Debug)]
pub struct Data<T, const N: usize> {
    /// `parent_r_i`: rotation of joint frame i in its parent frame.
    pub(crate) rot: [Mat3<T>; N],
    /// The same rotations in factored form, for Newton–Euler.
    pub(crate) joint_rot: [JointRotation<T>; N],
    /// Origin of joint frame i in its parent frame, m.
    pub(crate) pos: [Vec3<T>; N],
    /// Angular velocity of link i, frame i, rad/s.
    pub(crate) w: [Vec3<T>; N],
    /// Angular acceleration, frame i, rad/s².
    pub(crate) dw: [Vec3<T>; N],
    /// Linear acceleration of frame i's origin minus gravity, frame i, m/s².
    pub(crate) dv: [Vec3<T>; N],
    /// Rotor gyroscopic moments collected per carrier, frame i, N·m.
    pub(crate) spin_moment: [Vec3<T>; N],
    /// Joint reaction forces (see the type's docs), N.
    pub joint_force: [Vec3<T>; N],
    /// Joint reaction moments about the joint origin, N·m.
    pub joint_moment: [Vec3<T>; N],
    /// Joint forces from the last inverse-dynamics call, N·m or N.
    pub tau: [T; N],
    /// Joint-space mass matrix from the last [`crba`](crate::algorithm::crba), kg·m².
    pub mass_matrix: [[T; N]; N],
    /// Joint accelerations from the last forward-dynamics call.
    pub qdd: [T; N],
    pub(crate) composite: [RigidInertia<T>; N],
    pub(crate) rhs: [T; N],
    /// Cholesky factor of the mass matrix (lower triangle).
    pub(crate) factor: [[T; N]; N],
}

impl<T: Real, const N: usize> Data<T, N> {
    /// A zeroed workspace.
    pub fn new() -> Self {
        let z = Vec3::zero();
        Self {
            rot: [Mat3::identity(); N],
            joint_rot: [JointRotation {
                pre: PreRotation::Identity,
                s: T::ZERO,
                c: T::ONE,
            }; N],
            pos: [z; N],
            w: [z; N],
            dw: [z; N],
            dv: [z; N],
            spin_moment: [z; N],
            joint_force: [z; N],
            joint_moment: [z; N],
            tau: [T::ZERO; N],
            mass_matrix: [[T::ZERO; N]; N],
            qdd: [T::ZERO; N],
            composite: [RigidInertia::zero(); N],
            rhs: [T::ZERO; N],
            factor: [[T::ZERO; N]; N],
        }
    }
}

impl<T: Real, const N: usize> Default for Data<T, N> {
    fn default() -> Self {
        Self::new()
    }
}
