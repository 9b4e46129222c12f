//! Composite-rigid-body mass matrix with rotor off-diagonal terms.

use super::place_joints_factored;
use crate::model::{JointKind, RigidInertia, Spin};
use crate::spatial::Vec3;
use crate::{Data, Model, Real};

/// The joint-space mass matrix `M(q)` into [`Data::mass_matrix`] (and
/// returned), with the full rotor model.
///
/// Rigid part: the composite-rigid-body algorithm (Featherstone, RBDA
/// §6.2): composite inertias `I^c_i = I_i + Σ children`, then column `j` is
/// the force `I^c_j S_j` carried to every ancestor `l`, `M_lj = S_lᵀ f`.
///
/// Rotor part, from each spin group's kinetic energy
/// `T_r = h1 qd_j (a · w_c) + ½ h2 qd_j²` (docs/physics.md §2) with
/// `w_c = Σ_{l ≤ c} s_l qd_l`: `M_jj += h2` and, for every revolute joint
/// `l` at or inboard of the carrier, `M_jl = M_lj += h1 (a · z_l)` — the
/// off-diagonal terms `μ_i J_i (z_r · a_i)` of Chen that the "`k² J` on the
/// diagonal" rule leaves out. These are sparse in the sweep's own terms:
/// `h1 a` is a pure moment at the carrier, so it is added to column `j`'s
/// moment where the sweep reaches frame `c` and rides inboard with it (no
/// rotation of its own); only a group carried outboard of its joint
/// (`c > j`, rare) carries its axis separately.
///
/// Cost: O(N²) for the column sweep (one rotation pair and one cross product
/// per entry below the diagonal), O(N) composite steps, O(1) per spin group
/// carried at or inboard of its joint.
///
/// # Examples
/// ```
/// use gearbot_core::{presets, Data};
/// let model = presets::puma560::<f64>().unwrap();
/// let mut data = Data::new();
/// let q = [0.1, -0.4, 0.7, 0.2, -0.3, 0.5];
/// let m = *gearbot_core::algorithm::crba(&model, &mut data, &q);
/// // Column 2 of M is the inverse dynamics of a unit acceleration of joint 3
/// // at rest, less gravity (RNEA, an independent route), kg·m².
/// let g = *gearbot_core::algorithm::gravity_torques(&model, &mut data, &q);
/// let e2 = [0.0, 0.0, 1.0, 0.0, 0.0, 0.0];
/// let col = *gearbot_core::algorithm::rnea(&model, &mut data, &q, &[0.0; 6], &e2);
/// for i in 0..6 {
///     assert!((m[i][2] - (col[i] - g[i])).abs() < 1e-12);
/// }
/// ```
#[doc(alias = "CRBA")]
#[doc(alias = "mass_matrix")]
pub fn crba<'d, T: Real, const N: usize>(
    model: &Model<T, N>,
    data: &'d mut Data<T, N>,
    q: &[T; N],
) -> &'d [[T; N]; N] {
    place_joints_factored(model, data, q);
    crba_placed(model, data);
    &data.mass_matrix
}

/// [`crba`] from the joint placements already in `data` (forward dynamics
/// places the joints once for all its passes). Not inlined: [`crba`] and
/// forward dynamics share one copy (flash and stack of the firmware).
#[inline(never)]
pub(crate) fn crba_placed<T: Real, const N: usize>(model: &Model<T, N>, data: &mut Data<T, N>) {
    let Some(base) = composite_inertias(model, data) else {
        return;
    };
    // Outermost column first: a spin group carried outboard of its joint adds
    // to entries of columns further out, which must be written by then.
    for j in (1..N).rev() {
        let c = data.composite[j];
        column(model, data, j, &c);
    }
    column(model, data, 0, &base);
}

/// `I^c_i = I_i + Σ children`, outermost first, into `data.composite[1..]`;
/// returns body 0's, which is not carried anywhere: only its `zz`
/// (revolute) or mass (prismatic) enters `M_00`, and once inlined the
/// compiler computes only that. `None` for a model without joints.
#[inline(always)]
fn composite_inertias<T: Real, const N: usize>(
    model: &Model<T, N>,
    data: &mut Data<T, N>,
) -> Option<RigidInertia<T>> {
    let mut c = model.bodies.last()?.inertia;
    for i in (1..N).rev() {
        data.composite[i] = c;
        c = model.bodies[i - 1].inertia + c.in_parent_frame(&data.joint_rot[i], data.pos[i]);
    }
    Some(c)
}

/// Column `j` (and row `j`) of `M`, at and inboard of the diagonal: the
/// force `I^c_j S_j` carried to every ancestor `l`, `M_lj = S_lᵀ f`. The
/// spin groups of joint `j` with a carrier `c ≤ j` ride along as pure moments
/// `h1 a` added where the sweep reaches frame `c`: their off-diagonal terms
/// `h1 (a · z_l)`, `l ≤ c`, then cost no rotation of their own.
#[inline(always)]
fn column<T: Real, const N: usize>(
    model: &Model<T, N>,
    data: &mut Data<T, N>,
    j: usize,
    c: &RigidInertia<T>,
) {
    let kind = model.bodies[j].kind;
    // `S_j = z`: `f = z × h, n = I_o z` (revolute) or `f = m z, n = h × z`.
    let (mut f, mut n) = match kind {
        JointKind::Revolute => (
            Vec3::new(-c.h.y, c.h.x, T::ZERO),
            Vec3::new(c.i_o.xz, c.i_o.yz, c.i_o.zz),
        ),
        JointKind::Prismatic => (
            Vec3::new(T::ZERO, T::ZERO, c.mass),
            Vec3::new(c.h.y, -c.h.x, T::ZERO),
        ),
    };
    let spins = model.spins(j);
    let mut diagonal = T::ZERO;
    // The outermost carrier inboard of joint j, and whether any is outboard.
    let (mut next, mut outboard) = (None, false);
    for s in spins {
        diagonal += s.h2;
        match s.carrier {
            // `T_r ⊃ h1 (a · z_j) qd_j²`: twice `h1 a_z` on the diagonal,
            // once through `n` and once here.
            Some(c) if c == j => {
                n += s.axis.scale(s.h1);
                if kind == JointKind::Revolute {
                    diagonal += s.h1 * s.axis.z;
                }
            }
            Some(c) if c < j => next = next.max(Some(c)),
            Some(_) => outboard = true,
            None => {}
        }
    }
    data.mass_matrix[j][j] = diagonal + motion_component(kind, f, n);
    // The last step, into the base joint's frame, is written out apart: only
    // one component of its result is used, and the compiler drops the rest.
    for l in (1..j).rev() {
        (f, n) = sweep_step(data, spins, &mut next, f, n, l);
        let m = motion_component(model.bodies[l].kind, f, n);
        data.mass_matrix[l][j] = m;
        data.mass_matrix[j][l] = m;
    }
    if j > 0 {
        let (f, n) = sweep_step(data, spins, &mut next, f, n, 0);
        let m = motion_component(model.bodies[0].kind, f, n);
        data.mass_matrix[0][j] = m;
        data.mass_matrix[j][0] = m;
    }
    if outboard {
        outboard_rotor_terms(model, data, j);
    }
}

/// Carries column force `f` and moment `n` from frame `l + 1` to frame `l`,
/// adding the moments of the spin groups carried by link `l` (`next` is the
/// outermost carrier not yet reached).
#[inline(always)]
fn sweep_step<T: Real, const N: usize>(
    data: &Data<T, N>,
    spins: &[Spin<T>],
    next: &mut Option<usize>,
    f: Vec3<T>,
    n: Vec3<T>,
    l: usize,
) -> (Vec3<T>, Vec3<T>) {
    let (rf, rn) = data.joint_rot[l + 1].mul_pair(f, n);
    let mut n = rn + data.pos[l + 1].cross(rf);
    if *next == Some(l) {
        for s in spins.iter().filter(|s| s.carrier == Some(l)) {
            n += s.axis.scale(s.h1);
        }
        *next = next_carrier(spins, l);
    }
    (rf, n)
}

/// The outermost carrier among `spins` strictly inboard of frame `l`.
#[inline]
fn next_carrier<T>(spins: &[Spin<T>], l: usize) -> Option<usize> {
    spins
        .iter()
        .filter_map(|s| s.carrier.filter(|&c| c < l))
        .max()
}

/// Spin groups of joint `j` carried by a link `c` outboard of joint `j`
/// (rare: a drive on a distal link): `M_jl = M_lj += h1 (a · z_l)` for every
/// revolute `l ≤ c`, the axis carried inboard one joint at a time.
#[cold]
fn outboard_rotor_terms<T: Real, const N: usize>(
    model: &Model<T, N>,
    data: &mut Data<T, N>,
    j: usize,
) {
    for s in model.spins(j) {
        let Some(c) = s.carrier.filter(|&c| c > j && c < N) else {
            continue;
        };
        let mut a = s.axis;
        for l in (0..=c).rev() {
            if model.bodies[l].kind == JointKind::Revolute {
                let v = s.h1 * a.z;
                data.mass_matrix[j][l] += v;
                data.mass_matrix[l][j] += v;
            }
            if l > 0 {
                a = data.joint_rot[l].mul(a);
            }
        }
    }
}

#[inline]
fn motion_component<T: Real>(kind: JointKind, f: Vec3<T>, n: Vec3<T>) -> T {
    match kind {
        JointKind::Revolute => n.z,
        JointKind::Prismatic => f.z,
    }
}
