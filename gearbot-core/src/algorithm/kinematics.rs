//! Forward kinematics and the tip Jacobian (for inverse kinematics).

use super::place_joints;
use crate::model::JointKind;
use crate::spatial::{Transform, Vec3};
use crate::{Data, Model, Real};

/// Pose of link `i`'s frame (the DH / URDF frame its data were given in) in
/// the base frame, `base_x_link`, for configuration `q`. An `i` past the
/// last link gives the last link's pose; a model without joints gives the
/// identity (the base).
pub fn link_pose<T: Real, const N: usize>(
    model: &Model<T, N>,
    data: &mut Data<T, N>,
    q: &[T; N],
    i: usize,
) -> Transform<T> {
    place_joints(model, data, q);
    let Some(last) = N.checked_sub(1) else {
        return Transform::identity();
    };
    let i = i.min(last);
    let mut x = Transform::identity();
    for k in 0..=i {
        x = x.compose(&Transform {
            rot: data.rot[k],
            pos: data.pos[k],
        });
    }
    x.compose(&model.joint_x_link[i])
}

/// Base-frame position of `tool`, a point given in the last link's frame, m.
pub fn tip_position<T: Real, const N: usize>(
    model: &Model<T, N>,
    data: &mut Data<T, N>,
    q: &[T; N],
    tool: Vec3<T>,
) -> Vec3<T> {
    link_pose(model, data, q, N.saturating_sub(1)).apply(tool)
}

/// Translational Jacobian of `tool` (a point in the last link's frame):
/// `J[r][j] = ∂p_r / ∂q_j`, base frame — `z_j × (p − o_j)` for a revolute
/// joint, `z_j` for a prismatic one. Also returns the point itself.
pub fn tip_jacobian<T: Real, const N: usize>(
    model: &Model<T, N>,
    data: &mut Data<T, N>,
    q: &[T; N],
    tool: Vec3<T>,
) -> ([[T; N]; 3], Vec3<T>) {
    let p = tip_position(model, data, q, tool);
    let mut jac = [[T::ZERO; N]; 3];
    let mut x = Transform::identity();
    for j in 0..N {
        x = x.compose(&Transform {
            rot: data.rot[j],
            pos: data.pos[j],
        });
        let axis = x.rot.col(2);
        let col = match model.bodies[j].kind {
            JointKind::Revolute => axis.cross(p - x.pos),
            JointKind::Prismatic => axis,
        };
        jac[0][j] = col.x;
        jac[1][j] = col.y;
        jac[2][j] = col.z;
    }
    (jac, p)
}
