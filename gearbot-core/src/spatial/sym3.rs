use super::{Mat3, Vec3};
use crate::Real;
use core::ops::{Add, AddAssign};

/// A symmetric 3×3 matrix (an inertia tensor, kg·m²), stored as its six
/// independent entries.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Sym3<T> {
    /// `Ixx`
    pub xx: T,
    /// `Iyy`
    pub yy: T,
    /// `Izz`
    pub zz: T,
    /// `Ixy`
    pub xy: T,
    /// `Ixz`
    pub xz: T,
    /// `Iyz`
    pub yz: T,
}

impl<T: Real> Sym3<T> {
    /// From the diagonal.
    pub fn diagonal(xx: T, yy: T, zz: T) -> Self {
        Self {
            xx,
            yy,
            zz,
            ..Self::default()
        }
    }
    /// `s · E` (E the identity).
    pub fn scalar(s: T) -> Self {
        Self::diagonal(s, s, s)
    }
    /// `v vᵀ`.
    pub fn outer(v: Vec3<T>) -> Self {
        Self {
            xx: v.x * v.x,
            yy: v.y * v.y,
            zz: v.z * v.z,
            xy: v.x * v.y,
            xz: v.x * v.z,
            yz: v.y * v.z,
        }
    }
    /// `a bᵀ + b aᵀ`.
    pub fn sym_outer(a: Vec3<T>, b: Vec3<T>) -> Self {
        Self {
            xx: T::TWO * a.x * b.x,
            yy: T::TWO * a.y * b.y,
            zz: T::TWO * a.z * b.z,
            xy: a.x * b.y + b.x * a.y,
            xz: a.x * b.z + b.x * a.z,
            yz: a.y * b.z + b.y * a.z,
        }
    }
    /// The parallel-axis term `m (|c|² E − c cᵀ)` that moves a body's inertia
    /// from its centre of mass to a point at `-c` from it (Steiner).
    pub fn steiner(mass: T, c: Vec3<T>) -> Self {
        (Self::scalar(c.dot(c)) - Self::outer(c)).scale(mass)
    }
    /// `self · s`.
    pub fn scale(self, s: T) -> Self {
        Self {
            xx: self.xx * s,
            yy: self.yy * s,
            zz: self.zz * s,
            xy: self.xy * s,
            xz: self.xz * s,
            yz: self.yz * s,
        }
    }
    /// `self · v`.
    #[inline]
    pub fn mul_vec(&self, v: Vec3<T>) -> Vec3<T> {
        Vec3::new(
            self.xx * v.x + self.xy * v.y + self.xz * v.z,
            self.xy * v.x + self.yy * v.y + self.yz * v.z,
            self.xz * v.x + self.yz * v.y + self.zz * v.z,
        )
    }
    /// As a full matrix.
    pub fn to_mat3(&self) -> Mat3<T> {
        Mat3::from_rows([
            [self.xx, self.xy, self.xz],
            [self.xy, self.yy, self.yz],
            [self.xz, self.yz, self.zz],
        ])
    }
    /// From the upper triangle of a matrix.
    pub fn from_mat3_upper(m: &Mat3<T>) -> Self {
        Self {
            xx: m.m[0][0],
            yy: m.m[1][1],
            zz: m.m[2][2],
            xy: m.m[0][1],
            xz: m.m[0][2],
            yz: m.m[1][2],
        }
    }
    /// From a row-major array, if it is symmetric to within `tol` (absolute).
    pub fn from_rows_checked(r: [[T; 3]; 3], tol: T) -> Option<Self> {
        let sym = (r[0][1] - r[1][0]).abs() <= tol
            && (r[0][2] - r[2][0]).abs() <= tol
            && (r[1][2] - r[2][1]).abs() <= tol;
        sym.then(|| Self::from_mat3_upper(&Mat3::from_rows(r)))
    }
    /// `true` if every entry is finite.
    pub fn is_finite(&self) -> bool {
        [self.xx, self.yy, self.zz, self.xy, self.xz, self.yz]
            .iter()
            .all(|x| x.is_finite())
    }
    /// Eigenvalues (ascending), by cyclic Jacobi rotations (Golub & Van
    /// Loan §8.5; Numerical Recipes §11.1): no trigonometry (only `sqrt`),
    /// accurate to a few ulps of the largest magnitude even for repeated
    /// eigenvalues (a thin rod, a sphere), where the trigonometric closed
    /// form loses half the digits. At most 8 sweeps of 3 rotations.
    pub fn eigenvalues(&self) -> [T; 3] {
        let mut a = [
            [self.xx, self.xy, self.xz],
            [self.xy, self.yy, self.yz],
            [self.xz, self.yz, self.zz],
        ];
        for _ in 0..8 {
            let off = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
            let diag = a[0][0] * a[0][0] + a[1][1] * a[1][1] + a[2][2] * a[2][2];
            // Converged (or NaN): stop.
            if !(off > T::EPSILON * T::EPSILON * diag) {
                break;
            }
            for (p, q, r) in [(0, 1, 2), (0, 2, 1), (1, 2, 0)] {
                let apq = a[p][q];
                if apq == T::ZERO {
                    continue;
                }
                let theta = (a[q][q] - a[p][p]) / (T::TWO * apq);
                let t = T::ONE / (theta.abs() + (T::ONE + theta * theta).sqrt());
                let t = if theta < T::ZERO { -t } else { t };
                let c = T::ONE / (T::ONE + t * t).sqrt();
                let s = t * c;
                a[p][p] -= t * apq;
                a[q][q] += t * apq;
                a[p][q] = T::ZERO;
                a[q][p] = T::ZERO;
                let (arp, arq) = (a[r][p], a[r][q]);
                a[r][p] = c * arp - s * arq;
                a[p][r] = a[r][p];
                a[r][q] = s * arp + c * arq;
                a[q][r] = a[r][q];
            }
        }
        let mut e = [a[0][0], a[1][1], a[2][2]];
        sort3(&mut e);
        e
    }
    /// Converts the scalar type.
    pub fn cast<U: Real>(&self) -> Sym3<U> {
        let c = |x: T| U::from_f64(x.to_f64());
        Sym3 {
            xx: c(self.xx),
            yy: c(self.yy),
            zz: c(self.zz),
            xy: c(self.xy),
            xz: c(self.xz),
            yz: c(self.yz),
        }
    }
}

fn sort3<T: Real>(e: &mut [T; 3]) {
    for i in 0..3 {
        for j in 0..2 - i {
            if e[j] > e[j + 1] {
                e.swap(j, j + 1);
            }
        }
    }
}

impl<T: Real> Add for Sym3<T> {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        Self {
            xx: self.xx + o.xx,
            yy: self.yy + o.yy,
            zz: self.zz + o.zz,
            xy: self.xy + o.xy,
            xz: self.xz + o.xz,
            yz: self.yz + o.yz,
        }
    }
}
impl<T: Real> core::ops::Sub for Sym3<T> {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        self + o.scale(-T::ONE)
    }
}
impl<T: Real> AddAssign for Sym3<T> {
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}
