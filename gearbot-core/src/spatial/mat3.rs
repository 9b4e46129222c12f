use super::{Sym3, Vec3};
use crate::Real;
use core::ops::Mul;

/// A 3×3 matrix, row-major; used for rotations `a_r_b` (maps coordinates in
/// frame b to frame a).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Mat3<T> {
    /// Rows.
    pub m: [[T; 3]; 3],
}

impl<T: Real> Mat3<T> {
    /// From rows.
    #[inline]
    pub const fn from_rows(m: [[T; 3]; 3]) -> Self {
        Self { m }
    }
    /// Identity.
    #[inline]
    pub fn identity() -> Self {
        let (o, z) = (T::ONE, T::ZERO);
        Self::from_rows([[o, z, z], [z, o, z], [z, z, o]])
    }
    /// Rotation about x by `angle` rad.
    pub fn rot_x(angle: T) -> Self {
        let (s, c) = angle.sin_cos();
        let (o, z) = (T::ONE, T::ZERO);
        Self::from_rows([[o, z, z], [z, c, -s], [z, s, c]])
    }
    /// Rotation about y by `angle` rad.
    pub fn rot_y(angle: T) -> Self {
        let (s, c) = angle.sin_cos();
        let (o, z) = (T::ONE, T::ZERO);
        Self::from_rows([[c, z, s], [z, o, z], [-s, z, c]])
    }
    /// Rotation about z by `angle` rad.
    pub fn rot_z(angle: T) -> Self {
        let (s, c) = angle.sin_cos();
        let (o, z) = (T::ONE, T::ZERO);
        Self::from_rows([[c, -s, z], [s, c, z], [z, z, o]])
    }
    /// URDF roll-pitch-yaw: `Rz(yaw) Ry(pitch) Rx(roll)`.
    pub fn from_rpy(roll: T, pitch: T, yaw: T) -> Self {
        Self::rot_z(yaw) * Self::rot_y(pitch) * Self::rot_x(roll)
    }
    /// Rotation about the unit axis `k` by `angle` (Rodrigues).
    pub fn from_axis_angle(k: Vec3<T>, angle: T) -> Self {
        let (s, c) = angle.sin_cos();
        let v = T::ONE - c;
        let (x, y, z) = (k.x, k.y, k.z);
        Self::from_rows([
            [c + x * x * v, x * y * v - z * s, x * z * v + y * s],
            [y * x * v + z * s, c + y * y * v, y * z * v - x * s],
            [z * x * v - y * s, z * y * v + x * s, c + z * z * v],
        ])
    }
    /// A rotation whose third column is the unit vector `k`: it maps the z
    /// axis onto `k`. Used to turn a joint about any axis into one about z.
    pub fn with_z_along(k: Vec3<T>) -> Self {
        // Pick the coordinate axis least aligned with k to build an
        // orthonormal frame without a near-degenerate cross product.
        let helper = if k.x.abs() <= k.y.abs() && k.x.abs() <= k.z.abs() {
            Vec3::unit_x()
        } else if k.y.abs() <= k.z.abs() {
            Vec3::unit_y()
        } else {
            Vec3::unit_z()
        };
        let x = helper.cross(k);
        let x = x.scale(T::ONE / x.norm());
        let y = k.cross(x);
        Self::from_cols(x, y, k)
    }
    /// From columns.
    pub fn from_cols(a: Vec3<T>, b: Vec3<T>, c: Vec3<T>) -> Self {
        Self::from_rows([[a.x, b.x, c.x], [a.y, b.y, c.y], [a.z, b.z, c.z]])
    }
    /// Column `j`.
    #[inline]
    pub fn col(&self, j: usize) -> Vec3<T> {
        Vec3::new(self.m[0][j], self.m[1][j], self.m[2][j])
    }
    /// Transpose (the inverse of a rotation).
    #[inline]
    pub fn transpose(&self) -> Self {
        let m = &self.m;
        Self::from_rows([
            [m[0][0], m[1][0], m[2][0]],
            [m[0][1], m[1][1], m[2][1]],
            [m[0][2], m[1][2], m[2][2]],
        ])
    }
    /// `self · v`.
    #[inline]
    pub fn mul_vec(&self, v: Vec3<T>) -> Vec3<T> {
        let m = &self.m;
        Vec3::new(
            m[0][0] * v.x + m[0][1] * v.y + m[0][2] * v.z,
            m[1][0] * v.x + m[1][1] * v.y + m[1][2] * v.z,
            m[2][0] * v.x + m[2][1] * v.y + m[2][2] * v.z,
        )
    }
    /// `selfᵀ · v`.
    #[inline]
    pub fn tr_mul_vec(&self, v: Vec3<T>) -> Vec3<T> {
        let m = &self.m;
        Vec3::new(
            m[0][0] * v.x + m[1][0] * v.y + m[2][0] * v.z,
            m[0][1] * v.x + m[1][1] * v.y + m[2][1] * v.z,
            m[0][2] * v.x + m[1][2] * v.y + m[2][2] * v.z,
        )
    }
    /// `self · Rz(θ)` given `(sin θ, cos θ)`: only the first two columns change.
    #[inline]
    pub fn mul_rot_z(&self, s: T, c: T) -> Self {
        let mut r = *self;
        for row in r.m.iter_mut() {
            let (a, b) = (row[0], row[1]);
            row[0] = a * c + b * s;
            row[1] = b * c - a * s;
        }
        r
    }
    /// `R S Rᵀ` for a symmetric `S`.
    pub fn congruence(&self, s: &Sym3<T>) -> Sym3<T> {
        let full = s.to_mat3();
        let rs = *self * full;
        let r = rs * self.transpose();
        Sym3::from_mat3_upper(&r)
    }
    /// Converts the scalar type.
    pub fn cast<U: Real>(&self) -> Mat3<U> {
        let mut out = Mat3::<U>::default();
        for i in 0..3 {
            for j in 0..3 {
                out.m[i][j] = U::from_f64(self.m[i][j].to_f64());
            }
        }
        out
    }
    /// `true` if every entry is finite.
    pub fn is_finite(&self) -> bool {
        self.m.iter().flatten().all(|x| x.is_finite())
    }
}

impl<T: Real> Mul for Mat3<T> {
    type Output = Self;
    fn mul(self, o: Self) -> Self {
        let mut r = Self::default();
        for i in 0..3 {
            for j in 0..3 {
                r.m[i][j] =
                    self.m[i][0] * o.m[0][j] + self.m[i][1] * o.m[1][j] + self.m[i][2] * o.m[2][j];
            }
        }
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: &Mat3<f64>, b: &Mat3<f64>) -> bool {
        a.m.iter()
            .flatten()
            .zip(b.m.iter().flatten())
            .all(|(x, y)| (x - y).abs() < 1e-12)
    }

    #[test]
    fn axis_angle_is_the_elementary_rotation_about_each_axis() {
        for angle in [0.3, -1.2, 2.9] {
            let about = |k| Mat3::from_axis_angle(k, angle);
            assert!(close(&about(Vec3::unit_x()), &Mat3::rot_x(angle)));
            assert!(close(&about(Vec3::unit_y()), &Mat3::rot_y(angle)));
            assert!(close(&about(Vec3::unit_z()), &Mat3::rot_z(angle)));
        }
    }

    /// Every entry, off an axis too: `R v = v cos θ + (k × v) sin θ +
    /// k (k·v)(1 − cos θ)` for each basis vector `v` (the columns of `R`).
    #[test]
    fn axis_angle_rotates_as_rodrigues_formula_says() {
        let n = (0.36f64 + 0.64 + 0.25).sqrt();
        let k = Vec3::new(0.6 / n, -0.8 / n, 0.5 / n);
        let angle = 0.7f64;
        let (s, c) = angle.sin_cos();
        let r = Mat3::from_axis_angle(k, angle);
        for v in [Vec3::unit_x(), Vec3::unit_y(), Vec3::unit_z()] {
            let want = v.scale(c) + k.cross(v).scale(s) + k.scale(k.dot(v) * (1.0 - c));
            let got = r.mul_vec(v);
            assert!((got - want).norm() < 1e-12, "{v:?}: {got:?} vs {want:?}");
        }
    }
}
