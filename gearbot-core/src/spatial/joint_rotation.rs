use super::{Mat3, Sym3, Vec3};
use crate::Real;

/// The constant part of a joint frame's rotation in its parent,
/// classified once when the model is built so that the hot loops apply it
/// with the fewest operations. DH geometry always yields `Rx(α)`, and the
/// twists of real arms are mostly 0 or ±90°, which cost no arithmetic.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PreRotation<T> {
    /// `α = 0`.
    Identity,
    /// `Rx(+90°)`.
    XQuarter,
    /// `Rx(−90°)`.
    XMinusQuarter,
    /// `Rx(α)` with `(cos α, sin α)`.
    X {
        /// cos α
        c: T,
        /// sin α
        s: T,
    },
    /// Any other rotation (URDF axes), applied as a matrix.
    General(Mat3<T>),
}

impl<T: Real> PreRotation<T> {
    /// Splits `r` into `Rx(α) · Rz(θ)` if it has that form (to `tol`),
    /// returning the classified `Rx(α)` and `θ`; otherwise `General(r)`, 0.
    pub fn classify(r: &Mat3<T>, tol: T) -> (Self, T) {
        let m = &r.m;
        let theta = (-m[0][1]).atan2(m[0][0]);
        let alpha = (-m[1][2]).atan2(m[2][2]);
        let rebuilt = Mat3::rot_x(alpha) * Mat3::rot_z(theta);
        let fits = (0..3).all(|i| (0..3).all(|j| (rebuilt.m[i][j] - m[i][j]).abs() <= tol));
        if !fits {
            return (PreRotation::General(*r), T::ZERO);
        }
        let (c, s) = (m[2][2], -m[1][2]);
        let rot = if (s).abs() <= tol && c > T::ZERO {
            PreRotation::Identity
        } else if c.abs() <= tol && (s - T::ONE).abs() <= tol {
            PreRotation::XQuarter
        } else if c.abs() <= tol && (s + T::ONE).abs() <= tol {
            PreRotation::XMinusQuarter
        } else {
            PreRotation::X {
                c: alpha.cos(),
                s: alpha.sin(),
            }
        };
        (rot, theta)
    }

    /// `Pᵀ v`.
    #[inline(always)]
    pub fn tr_mul(&self, v: Vec3<T>) -> Vec3<T> {
        match *self {
            PreRotation::Identity => v,
            PreRotation::XQuarter => Vec3::new(v.x, v.z, -v.y),
            PreRotation::XMinusQuarter => Vec3::new(v.x, -v.z, v.y),
            PreRotation::X { c, s } => Vec3::new(v.x, c * v.y + s * v.z, c * v.z - s * v.y),
            PreRotation::General(ref m) => m.tr_mul_vec(v),
        }
    }

    /// `P v`.
    #[inline(always)]
    pub fn mul(&self, v: Vec3<T>) -> Vec3<T> {
        match *self {
            PreRotation::Identity => v,
            PreRotation::XQuarter => Vec3::new(v.x, -v.z, v.y),
            PreRotation::XMinusQuarter => Vec3::new(v.x, v.z, -v.y),
            PreRotation::X { c, s } => Vec3::new(v.x, c * v.y - s * v.z, s * v.y + c * v.z),
            PreRotation::General(ref m) => m.mul_vec(v),
        }
    }

    /// `P S Pᵀ` for a symmetric `S`: a permutation with sign changes for the
    /// quarter turns, one plane rotation for `Rx(α)`.
    #[inline]
    pub fn congruence(&self, m: &Sym3<T>) -> Sym3<T> {
        match *self {
            PreRotation::Identity => *m,
            PreRotation::XQuarter => Sym3 {
                xx: m.xx,
                yy: m.zz,
                zz: m.yy,
                xy: -m.xz,
                xz: m.xy,
                yz: -m.yz,
            },
            PreRotation::XMinusQuarter => Sym3 {
                xx: m.xx,
                yy: m.zz,
                zz: m.yy,
                xy: m.xz,
                xz: -m.xy,
                yz: -m.yz,
            },
            PreRotation::X { c, s } => {
                let (cc, ss, cs) = (c * c, s * s, c * s);
                Sym3 {
                    xx: m.xx,
                    yy: cc * m.yy - T::TWO * cs * m.yz + ss * m.zz,
                    zz: ss * m.yy + T::TWO * cs * m.yz + cc * m.zz,
                    xy: c * m.xy - s * m.xz,
                    xz: s * m.xy + c * m.xz,
                    yz: cs * (m.yy - m.zz) + (cc - ss) * m.yz,
                }
            }
            PreRotation::General(ref r) => r.congruence(m),
        }
    }

    /// As a matrix.
    pub fn to_mat3(&self) -> Mat3<T> {
        let (o, z) = (T::ONE, T::ZERO);
        match *self {
            PreRotation::Identity => Mat3::identity(),
            PreRotation::XQuarter => Mat3::from_rows([[o, z, z], [z, z, -o], [z, o, z]]),
            PreRotation::XMinusQuarter => Mat3::from_rows([[o, z, z], [z, z, o], [z, -o, z]]),
            PreRotation::X { c, s } => Mat3::from_rows([[o, z, z], [z, c, -s], [z, s, c]]),
            PreRotation::General(m) => m,
        }
    }
}

/// A joint frame's rotation in its parent: `P · Rz(φ)`, with `(sin φ, cos φ)`
/// of the joint angle plus offset.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointRotation<T> {
    /// The constant part.
    pub pre: PreRotation<T>,
    /// `sin φ`
    pub s: T,
    /// `cos φ`
    pub c: T,
}

impl<T: Real> JointRotation<T> {
    /// `Rᵀ v = Rz(−φ) Pᵀ v`: parent coordinates to joint coordinates.
    #[inline(always)]
    pub fn tr_mul(&self, v: Vec3<T>) -> Vec3<T> {
        let u = self.pre.tr_mul(v);
        Vec3::new(
            self.c * u.x + self.s * u.y,
            self.c * u.y - self.s * u.x,
            u.z,
        )
    }

    /// `R S Rᵀ` for a symmetric `S` (an inertia expressed in the joint frame,
    /// re-expressed in the parent frame): `P (Rz S Rzᵀ) Pᵀ`.
    #[inline]
    pub fn congruence(&self, m: &Sym3<T>) -> Sym3<T> {
        let (c, s) = (self.c, self.s);
        let (cc, ss, cs) = (c * c, s * s, c * s);
        let z = Sym3 {
            xx: cc * m.xx - T::TWO * cs * m.xy + ss * m.yy,
            yy: ss * m.xx + T::TWO * cs * m.xy + cc * m.yy,
            zz: m.zz,
            xy: cs * (m.xx - m.yy) + (cc - ss) * m.xy,
            xz: c * m.xz - s * m.yz,
            yz: s * m.xz + c * m.yz,
        };
        self.pre.congruence(&z)
    }

    /// `(R a, R b)` with one dispatch on the constant part: a force and a
    /// moment carried to the parent frame together.
    #[inline(always)]
    pub fn mul_pair(&self, a: Vec3<T>, b: Vec3<T>) -> (Vec3<T>, Vec3<T>) {
        let (c, s) = (self.c, self.s);
        let za = Vec3::new(c * a.x - s * a.y, s * a.x + c * a.y, a.z);
        let zb = Vec3::new(c * b.x - s * b.y, s * b.x + c * b.y, b.z);
        match self.pre {
            PreRotation::Identity => (za, zb),
            PreRotation::XQuarter => (Vec3::new(za.x, -za.z, za.y), Vec3::new(zb.x, -zb.z, zb.y)),
            PreRotation::XMinusQuarter => {
                (Vec3::new(za.x, za.z, -za.y), Vec3::new(zb.x, zb.z, -zb.y))
            }
            ref pre => (pre.mul(za), pre.mul(zb)),
        }
    }

    /// `R v = P Rz(φ) v`: joint coordinates to parent coordinates.
    #[inline(always)]
    pub fn mul(&self, v: Vec3<T>) -> Vec3<T> {
        self.pre.mul(Vec3::new(
            self.c * v.x - self.s * v.y,
            self.s * v.x + self.c * v.y,
            v.z,
        ))
    }
}
