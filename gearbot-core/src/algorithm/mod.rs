//! The dynamics algorithms, one per file. Each takes `(&Model, &mut Data, …)`.
//!
//! Notation: body `i` is link `i` with everything welded to it, described in
//! joint frame `i` (z along the joint axis); `parent_r_i`, `p_i` place it in
//! its parent. Rotor spin terms are those of PHYSICS.md §2.

mod crba;
mod energy;
mod forward;
mod kinematics;
mod rnea;

pub use crba::crba;
pub use energy::{kinetic_energy, potential_energy, KineticEnergy};
pub(crate) use forward::cholesky_in_place;
pub use forward::{forward_dynamics, DynamicsError};
pub use kinematics::{link_pose, tip_jacobian, tip_position};
pub use rnea::{gravity_torques, inverse_dynamics, motor_torques, nonlinear_effects, rnea};

use crate::model::JointKind;
use crate::{Data, Model, Real};

/// Places every joint frame in its parent for configuration `q`: one
/// sin/cos pair per revolute joint; the constant part was folded when the
/// model was built.
#[inline]
pub(crate) fn place_joints<T: Real, const N: usize>(
    model: &Model<T, N>,
    data: &mut Data<T, N>,
    q: &[T; N],
) {
    for i in 0..N {
        let b = &model.bodies[i];
        let pre = &b.parent_x_joint;
        match b.kind {
            JointKind::Revolute => {
                let (s, c) = q[i].sin_cos();
                data.rot[i] = pre.rot.mul_rot_z(s, c);
                data.pos[i] = pre.pos;
            }
            JointKind::Prismatic => {
                data.rot[i] = pre.rot;
                data.pos[i] = pre.pos + pre.rot.col(2).scale(q[i]);
            }
        }
    }
}
