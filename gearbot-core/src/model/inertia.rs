use super::error::{ModelError, Part};
use super::spec::MassProperties;
use crate::spatial::{JointRotation, Sym3, Transform, Vec3};
use crate::Real;
use core::ops::{Add, AddAssign};

/// Mass properties about a frame's origin: mass `m` (kg), first moment
/// `h = m c` (kg·m) and inertia about the origin `I_o` (kg·m²) — the form
/// Newton–Euler and the composite-body algorithm consume (RBDA §2.13).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigidInertia<T> {
    /// Mass, kg.
    pub mass: T,
    /// First moment of mass `m c`, kg·m.
    pub h: Vec3<T>,
    /// Inertia about the frame origin, kg·m².
    pub i_o: Sym3<T>,
}

impl<T: Real> RigidInertia<T> {
    /// Nothing.
    pub fn zero() -> Self {
        Self {
            mass: T::ZERO,
            h: Vec3::zero(),
            i_o: Sym3::default(),
        }
    }

    /// A body of `mass` centred at `com`, inertia `i_c` about its centre.
    pub fn from_com(mass: T, com: Vec3<T>, i_c: Sym3<T>) -> Self {
        Self {
            mass,
            h: com.scale(mass),
            i_o: i_c + Sym3::steiner(mass, com),
        }
    }

    /// A body of revolution: inertia `axial` about `axis`, `transverse` across it.
    pub fn body_of_revolution(
        mass: T,
        com: Vec3<T>,
        axis: Vec3<T>,
        axial: T,
        transverse: T,
    ) -> Self {
        let i_c = Sym3::scalar(transverse) + Sym3::outer(axis).scale(axial - transverse);
        Self::from_com(mass, com, i_c)
    }

    /// Validates a link's mass properties and converts them.
    pub(crate) fn from_link(p: &MassProperties<T>, part: Part) -> Result<Self, ModelError> {
        let finite = p.mass.is_finite()
            && p.com.iter().all(|x| x.is_finite())
            && p.inertia.iter().flatten().all(|x| x.is_finite());
        if !finite {
            return Err(ModelError::NonFinite(part));
        }
        if !(p.mass > T::ZERO) {
            return Err(ModelError::NonPositiveMass(part));
        }
        let scale = p
            .inertia
            .iter()
            .flatten()
            .fold(T::ZERO, |a, &x| a.max(x.abs()));
        let tol = T::EPSILON * T::from_f64(64.0) * scale;
        let i_c =
            Sym3::from_rows_checked(p.inertia, tol).ok_or(ModelError::InertiaNotSymmetric(part))?;
        let e = i_c.eigenvalues();
        if !(e[0] > T::ZERO) {
            return Err(ModelError::InertiaNotPositiveDefinite(part));
        }
        if e[0] + e[1] < e[2] - tol {
            return Err(ModelError::InertiaTriangleInequality(part));
        }
        Ok(Self::from_com(p.mass, Vec3::from_array(p.com), i_c))
    }

    /// The same body seen from frame a, given `a_x_b` (self in frame b).
    pub fn transformed(&self, a_x_b: &Transform<T>) -> Self {
        let r = &a_x_b.rot;
        self.shifted(r.mul_vec(self.h), r.congruence(&self.i_o), a_x_b.pos)
    }

    /// The same body seen from a joint's parent frame: rotation `r`, origin
    /// `pos` of the joint frame in the parent (the composite-body step).
    #[inline]
    pub(crate) fn in_parent_frame(&self, r: &JointRotation<T>, pos: Vec3<T>) -> Self {
        self.shifted(r.mul(self.h), r.congruence(&self.i_o), pos)
    }

    /// Given the first moment `hr` and inertia `i_rot` already rotated into
    /// frame a, moves the reference point to a's origin (`p` = b's origin in a).
    ///
    /// The shift `(2 p·hr + m p·p) E − (p hrᵀ + hr pᵀ) − m p pᵀ` is written
    /// with `u = hr + (m/2) p` as `2 (p·u) E − (p uᵀ + u pᵀ)`: each diagonal
    /// entry is twice the other two products `p_k u_k`, each off-diagonal one
    /// `−(p_i u_j + p_j u_i)` — 19 operations, no additions of zeros.
    #[inline]
    fn shifted(&self, hr: Vec3<T>, i_rot: Sym3<T>, p: Vec3<T>) -> Self {
        let m = self.mass;
        let u = hr + p.scale(m * T::HALF);
        let (xx, yy, zz) = (p.x * u.x, p.y * u.y, p.z * u.z);
        let shift = Sym3 {
            xx: T::TWO * (yy + zz),
            yy: T::TWO * (xx + zz),
            zz: T::TWO * (xx + yy),
            xy: -(p.x * u.y + p.y * u.x),
            xz: -(p.x * u.z + p.z * u.x),
            yz: -(p.y * u.z + p.z * u.y),
        };
        Self {
            mass: m,
            h: hr + p.scale(m),
            i_o: i_rot + shift,
        }
    }

    /// Mass, centre of mass and inertia about the centre in the frame `b`
    /// given `self_frame_x_b`.
    pub fn in_frame(&self, self_x_b: &Transform<T>) -> MassProperties<T> {
        let b = self.transformed(&self_x_b.inverse());
        let com = if b.mass > T::ZERO {
            b.h.scale(T::ONE / b.mass)
        } else {
            Vec3::zero()
        };
        let i_c = b.i_o - Sym3::steiner(b.mass, com);
        MassProperties {
            mass: b.mass,
            com: com.to_array(),
            inertia: i_c.to_mat3().m,
        }
    }
}

impl<T: Real> Add for RigidInertia<T> {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        Self {
            mass: self.mass + o.mass,
            h: self.h + o.h,
            i_o: self.i_o + o.i_o,
        }
    }
}
impl<T: Real> AddAssign for RigidInertia<T> {
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}
