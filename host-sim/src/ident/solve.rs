//! The two fits, both from the normal equations (`fit.rs`):
//!
//! - [`least_squares`]: unconstrained, on the base parameters, through the
//!   eigen-decomposition of the scaled normal matrix; directions the data
//!   do not excite (eigenvalue below [`SEPARATION`] of the largest) stay
//!   at the nominal robot's values and are reported;
//! - [`constrained`]: the physically consistent fit, `min Σ_j w_j²
//!   ‖τ_j − W_j θ‖² + μ ‖S (θ − θ_nom)‖²` over the full θ subject to, per
//!   link, a positive semidefinite pseudo-inertia `J(θ) ⪰ ε Ĵ_nom`
//!   (Wensing, Kim & Slotine, RA-L 2017, eq. 9: a density exists that has
//!   these mass, first and second moments), rotor/gear inertias ≥ 0 and
//!   friction ≥ 0. The linear matrix inequality is handled as its
//!   supporting half-spaces `vᵀ J(θ) v ≥ ε vᵀ Ĵ v` (Kelley's cutting planes
//!   for semidefinite programs): every round, clarabel (an interior-point
//!   conic solver) solves the quadratic program with the cuts so far; a
//!   link whose `J − εĴ` has a negative eigenvalue gets that eigenvector as
//!   a new cut; the rounds stop when none is left. clarabel's own PSD cone
//!   needs a system BLAS/LAPACK (its `sdp` feature), which the workspace
//!   does not have; the cuts give the same optimum on 4 × 4 blocks in a few
//!   rounds. The result is the minimiser of the residual over the physical
//!   set, not a projection of the least-squares one.

use super::base::BaseParams;
use super::estimate::{complete, project};
use super::params::{ParamKind, ParamSet};
use anyhow::{bail, Result};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus};
use gearbot_core::model::RigidInertia;
use nalgebra::{DMatrix, DVector, Matrix4, SymmetricEigen, Vector4};

/// An eigenvalue of the scaled normal matrix below this fraction of the
/// largest marks a direction the data do not separate (a singular value
/// below 1e-6 of the largest).
pub const SEPARATION: f64 = 1e-12;
/// Margin of the pseudo-inertia: `J ⪰ ε Ĵ_nom`.
pub const MARGIN: f64 = 1e-4;
/// Ridge towards the nominal θ (relative to the mean information per
/// scaled parameter) that makes the fit unique in unexcited directions.
pub const RIDGE: f64 = 1e-12;
/// Most cutting-plane rounds.
pub const MAX_ROUNDS: usize = 80;

/// The unconstrained fit.
#[derive(Clone, Debug)]
pub struct LsFit {
    /// Full θ: the base parameters' least-squares values, the rest nominal.
    pub theta: Vec<f64>,
    /// Base parameters.
    pub beta: Vec<f64>,
    /// Their standard deviations (σ² (W_Bᵀ W_B)⁺, weighted).
    pub beta_std: Vec<f64>,
    /// Condition number of the weighted base regressor, unit-norm columns,
    /// over the directions the data separate.
    pub condition: f64,
    /// Base-parameter combinations the data could not separate (kept
    /// nominal), each as the base parameters it mixes.
    pub unseparated: Vec<Vec<usize>>,
}

/// Least squares on the base parameters from `Σ w² A`, `Σ w² b` (`h`,
/// `g`, full θ), `sse` the weighted residual at a θ (for σ²), `rows` the
/// torque rows.
///
/// # Errors
/// A base parameter whose column is zero on this data.
pub fn least_squares<const N: usize>(
    set: &ParamSet<N>,
    base: &BaseParams,
    h: &DMatrix<f64>,
    g: &DVector<f64>,
    sse: &dyn Fn(&[f64]) -> f64,
    rows: usize,
) -> Result<LsFit> {
    let r = base.rank();
    let ind = &base.independent;
    let hb = DMatrix::from_fn(r, r, |a, b| h[(ind[a], ind[b])]);
    let gb = DVector::from_fn(r, |a, _| g[ind[a]]);
    let d: Vec<f64> = (0..r).map(|a| hb[(a, a)].max(0.0).sqrt()).collect();
    let top = d.iter().copied().fold(0.0, f64::max);
    let idle: Vec<String> = (0..r)
        .filter(|&a| !(d[a] > super::base::ZERO_COLUMN * top))
        .map(|a| set.params[ind[a]].name.clone())
        .collect();
    if !idle.is_empty() {
        bail!(
            "the motion does not excite the base parameter(s) of {}: use an excitation trajectory (host-sim excite)",
            idle.join(", ")
        );
    }
    let hs = DMatrix::from_fn(r, r, |a, b| hb[(a, b)] / (d[a] * d[b]));
    let nom = set.nominal();
    let bn = DVector::from_vec(base.of_theta(&nom));
    let rhs = (&gb - &hb * &bn).component_div(&DVector::from_column_slice(&d));
    let eig = SymmetricEigen::new(hs);
    let lmax = eig.eigenvalues.max().max(f64::MIN_POSITIVE);
    let keep: Vec<usize> = (0..r)
        .filter(|&k| eig.eigenvalues[k] > SEPARATION * lmax)
        .collect();
    // Over the directions the data separate (the others are reported).
    let lkept = keep
        .iter()
        .map(|&k| eig.eigenvalues[k])
        .fold(f64::INFINITY, f64::min);
    let mut y = DVector::zeros(r);
    for &k in &keep {
        let v = eig.eigenvectors.column(k);
        y += v * (v.dot(&rhs) / eig.eigenvalues[k]);
    }
    let beta: Vec<f64> = (0..r).map(|a| bn[a] + y[a] / d[a]).collect();
    let unseparated = (0..r)
        .filter(|k| !keep.contains(k))
        .map(|k| {
            let v = eig.eigenvectors.column(k);
            (0..r).filter(|&a| v[a].abs() > 0.3).collect()
        })
        .collect();
    let theta = complete(set, base, &beta, &base.scale);
    let dof = rows.saturating_sub(keep.len()).max(1) as f64;
    let sigma2 = sse(&theta) / dof;
    let beta_std = (0..r)
        .map(|a| {
            let s: f64 = keep
                .iter()
                .map(|&k| eig.eigenvectors[(a, k)].powi(2) / eig.eigenvalues[k])
                .sum();
            (sigma2 * s).sqrt() / d[a]
        })
        .collect();
    Ok(LsFit {
        theta,
        beta,
        beta_std,
        condition: (lmax / lkept.max(f64::MIN_POSITIVE)).sqrt(),
        unseparated,
    })
}

/// The physically consistent fit.
#[derive(Clone, Debug)]
pub struct Constrained {
    /// θ.
    pub theta: Vec<f64>,
    /// The ridge towards the nominal θ that the solve needed ([`RIDGE`]
    /// unless it failed numerically with it).
    pub ridge: f64,
    /// Cutting-plane rounds (QP solves).
    pub rounds: usize,
    /// Cuts at the end.
    pub cuts: usize,
    /// Links whose pseudo-inertia is at its margin, 0-based.
    pub links_at_bound: Vec<usize>,
    /// Parameters held at their bound 0 (rotor inertias, friction).
    pub params_at_bound: Vec<usize>,
    /// Largest relative change of the final rounding clip (0: none).
    pub clip: f64,
    /// The cutting-plane round whose QP the solver could not finish (with
    /// every ridge tried): the fit is the round before's, which the final
    /// clip makes physical (`None`: every round solved).
    pub stalled: Option<usize>,
}

/// The pseudo-inertia `J = [[½ tr(I) 1 − I, h], [hᵀ, m]]` of mass
/// properties about a frame's origin.
pub fn pseudo_inertia(r: &RigidInertia<f64>) -> Matrix4<f64> {
    let i = &r.i_o;
    let tr = 0.5 * (i.xx + i.yy + i.zz);
    Matrix4::new(
        tr - i.xx,
        -i.xy,
        -i.xz,
        r.h.x, //
        -i.xy,
        tr - i.yy,
        -i.yz,
        r.h.y, //
        -i.xz,
        -i.yz,
        tr - i.zz,
        r.h.z, //
        r.h.x,
        r.h.y,
        r.h.z,
        r.mass,
    )
}

/// Link `i`'s pseudo-inertia as an affine map of θ: `J(θ) = J0 + Σ_k θ_k J_k`
/// over the parameters that move it.
struct LinkMap {
    j0: Matrix4<f64>,
    terms: Vec<(usize, Matrix4<f64>)>,
    /// `Ĵ`: the nominal pseudo-inertia, made positive definite.
    jhat: Matrix4<f64>,
}

fn link_map<const N: usize>(set: &ParamSet<N>, i: usize) -> LinkMap {
    let nom = set.nominal();
    let jn = pseudo_inertia(&set.own_link_affine(&nom, i));
    let mut terms = Vec::new();
    for (k, p) in set.params.iter().enumerate() {
        let moves = match p.kind {
            ParamKind::Link { link, .. } => link == i,
            ParamKind::RotorAxial { .. } => true,
            _ => false,
        };
        if !moves {
            continue;
        }
        let mut t = nom.clone();
        t[k] += 1.0;
        let jk = pseudo_inertia(&set.own_link_affine(&t, i)) - jn;
        if jk.abs().max() > 0.0 {
            terms.push((k, jk));
        }
    }
    let mut j0 = jn;
    for (k, jk) in &terms {
        j0 -= jk * nom[*k];
    }
    let scale = jn.trace().abs().max(1e-12);
    let jhat = jn + Matrix4::identity() * (1e-6 * scale);
    LinkMap { j0, terms, jhat }
}

impl LinkMap {
    fn at(&self, theta: &[f64]) -> Matrix4<f64> {
        let mut j = self.j0;
        for (k, jk) in &self.terms {
            j += jk * theta[*k];
        }
        j
    }

    /// The cut `vᵀ (J(θ) − ε Ĵ) v ≥ 0` as `a·x ≤ b` in scaled `x = S θ`.
    fn cut(&self, v: &Vector4<f64>, s: &[f64], p: usize) -> (Vec<f64>, f64) {
        let mut a = vec![0.0; p];
        for (k, jk) in &self.terms {
            a[*k] = -(v.transpose() * jk * v)[0] / s[*k];
        }
        let b = (v.transpose() * (self.j0 - self.jhat * MARGIN) * v)[0];
        let n = a
            .iter()
            .map(|x| x * x)
            .sum::<f64>()
            .sqrt()
            .max(f64::MIN_POSITIVE);
        (a.iter().map(|x| x / n).collect(), b / n)
    }
}

/// The physically consistent fit from `h = Σ w² A`, `g = Σ w² b` (full
/// θ), `prior` the weight μ of the pull towards the nominal θ.
///
/// # Errors
/// The solver fails (numerically) or the nominal robot's own link
/// inertias are not physical to start with.
pub fn constrained<const N: usize>(
    set: &ParamSet<N>,
    base: &BaseParams,
    h: &DMatrix<f64>,
    g: &DVector<f64>,
    prior: f64,
    start: &[f64],
) -> Result<Constrained> {
    // A problem whose unexcited directions make the interior-point
    // iteration fail numerically is retried with a firmer ridge (reported).
    // A fit whose cutting planes stalled is kept only if no firmer ridge
    // finishes.
    let (mut stalled, mut last) = (None, None);
    for ridge in [RIDGE, 1e-9, 1e-6] {
        match constrained_with(set, base, h, g, prior, start, ridge) {
            Ok(c) if c.stalled.is_none() => return Ok(c),
            Ok(c) => {
                stalled.get_or_insert(c);
            }
            Err(e) => last = Some(e),
        }
    }
    stalled.ok_or_else(|| last.unwrap_or_else(|| anyhow::anyhow!("no solve")))
}

fn constrained_with<const N: usize>(
    set: &ParamSet<N>,
    base: &BaseParams,
    h: &DMatrix<f64>,
    g: &DVector<f64>,
    prior: f64,
    start: &[f64],
    ridge: f64,
) -> Result<Constrained> {
    let p = set.len();
    let s: Vec<f64> = base.scale.clone();
    let mut hs = DMatrix::from_fn(p, p, |a, b| h[(a, b)] / (s[a] * s[b]));
    let t = (hs.trace() / p as f64).max(f64::MIN_POSITIVE);
    hs /= t;
    let nom = set.nominal();
    let mu = prior + ridge;
    // In y = x − x₀ (x₀ = S θ₀, the least-squares θ): ½yᵀPy + qᵀy with
    // P = 2 (Hs + μ I), q = 2 ((Hs + μ I) x₀ − gs − μ x_nom). Centred there,
    // the objective at the optimum is small, so the solver's relative gap
    // tolerance is a tight one on the residual.
    let mut pm = hs * 2.0;
    for a in 0..p {
        pm[(a, a)] += 2.0 * mu;
    }
    // The linear part gs + μ x_nom of the objective's gradient, in scaled x.
    let lin = DVector::from_fn(p, |a, _| g[a] / s[a] / t + mu * nom[a] * s[a]);
    let x0 = centre(&pm, &lin, &s, prior, start);
    let px0 = &pm * &x0 * 0.5;
    let q: Vec<f64> = (0..p).map(|a| 2.0 * (px0[a] - lin[a])).collect();
    let p_csc = upper_csc(&pm);
    let maps: Vec<LinkMap> = (0..N).map(|i| link_map(set, i)).collect();
    let mut rows: Vec<(Vec<f64>, f64)> = Vec::new();
    let mut bounded = Vec::new();
    for (k, par) in set.params.iter().enumerate() {
        if matches!(
            par.kind,
            ParamKind::RotorAxial { .. } | ParamKind::Friction { .. }
        ) {
            let mut a = vec![0.0; p];
            a[k] = -1.0;
            rows.push((a, 0.0));
            bounded.push(k);
        }
    }
    for m in &maps {
        let eig = SymmetricEigen::new(m.jhat);
        for c in 0..4 {
            rows.push(m.cut(&eig.eigenvectors.column(c).into_owned(), &s, p));
            rows.push(m.cut(&Vector4::ith(c, 1.0), &s, p));
        }
    }
    let mut rounds = 0;
    let mut last: Option<Vec<f64>> = None;
    let mut stalled = None;
    let mut theta = loop {
        rounds += 1;
        let y = match (
            solve_qp(&p_csc, &q, &shifted_rows(&rows, &x0), p),
            last.take(),
        ) {
            (Ok(y), _) => y,
            // A later round's QP that the solver cannot finish ends the
            // rounds: the round before's fit stands, reported as such (the
            // caller tries a firmer ridge first).
            (Err(_), Some(prev)) => {
                stalled = Some(rounds);
                break prev;
            }
            (Err(e), None) => return Err(e),
        };
        let theta: Vec<f64> = (0..p).map(|a| (y[a] + x0[a]) / s[a]).collect();
        last = Some(theta.clone());
        let mut added = 0;
        for m in &maps {
            let tol = 1e-10 * m.jhat.trace();
            let eig = SymmetricEigen::new(m.at(&theta) - m.jhat * MARGIN);
            for c in 0..4 {
                if eig.eigenvalues[c] < -tol {
                    rows.push(m.cut(&eig.eigenvectors.column(c).into_owned(), &s, p));
                    added += 1;
                }
            }
        }
        if added == 0 || rounds >= MAX_ROUNDS {
            break theta;
        }
    };
    let links_at_bound = (0..N)
        .filter(|&i| {
            let m = &maps[i];
            let l = SymmetricEigen::new(m.at(&theta) - m.jhat * MARGIN)
                .eigenvalues
                .min();
            l < 1e-6 * m.jhat.trace()
        })
        .collect();
    let params_at_bound = bounded
        .iter()
        .copied()
        .filter(|&k| theta[k] * s[k] < 1e-7)
        .collect();
    let before = theta.clone();
    project(set, &mut theta);
    let clip = theta
        .iter()
        .zip(&before)
        .map(|(a, b)| (a - b).abs() / (1e-12 + b.abs()))
        .fold(0.0, f64::max);
    Ok(Constrained {
        theta,
        ridge,
        rounds,
        cuts: rows.len(),
        links_at_bound,
        params_at_bound,
        clip,
        stalled,
    })
}

/// The rows `a·x ≤ b` in `y = x − x0`: `a·y ≤ b − a·x0`.
fn shifted_rows(rows: &[(Vec<f64>, f64)], x0: &DVector<f64>) -> Vec<(Vec<f64>, f64)> {
    rows.iter()
        .map(|(a, b)| {
            (
                a.clone(),
                b - a.iter().zip(x0.iter()).map(|(u, v)| u * v).sum::<f64>(),
            )
        })
        .collect()
}

/// Where the fit is centred, in scaled `x = S θ`: the unconstrained
/// minimiser of the objective. Without a prior that is the least-squares
/// `start` (its unexcited directions already completed to the nominal
/// robot); with one, the solution of `(Hs + μ I) x = gs + μ x_nom`
/// (`pm` is `2 (Hs + μ I)`, `lin` the right-hand side).
fn centre(
    pm: &DMatrix<f64>,
    lin: &DVector<f64>,
    s: &[f64],
    prior: f64,
    start: &[f64],
) -> DVector<f64> {
    let ls = DVector::from_fn(s.len(), |a, _| start[a] * s[a]);
    if prior <= 0.0 {
        return ls;
    }
    match (pm * 0.5).cholesky() {
        Some(c) => c.solve(lin),
        None => ls,
    }
}

fn upper_csc(m: &DMatrix<f64>) -> CscMatrix<f64> {
    let n = m.ncols();
    let (mut colptr, mut rowval, mut nzval) = (vec![0], Vec::new(), Vec::new());
    for c in 0..n {
        for r in 0..=c {
            let v = 0.5 * (m[(r, c)] + m[(c, r)]);
            if v != 0.0 {
                rowval.push(r);
                nzval.push(v);
            }
        }
        colptr.push(rowval.len());
    }
    CscMatrix::new(n, n, colptr, rowval, nzval)
}

fn solve_qp(p: &CscMatrix<f64>, q: &[f64], rows: &[(Vec<f64>, f64)], n: usize) -> Result<Vec<f64>> {
    let m = rows.len();
    let (mut colptr, mut rowval, mut nzval) = (vec![0], Vec::new(), Vec::new());
    for c in 0..n {
        for (r, (a, _)) in rows.iter().enumerate() {
            if a[c] != 0.0 {
                rowval.push(r);
                nzval.push(a[c]);
            }
        }
        colptr.push(rowval.len());
    }
    let a = CscMatrix::new(m, n, colptr, rowval, nzval);
    let b: Vec<f64> = rows.iter().map(|r| r.1).collect();
    let cones = [NonnegativeConeT(m)];
    let settings = DefaultSettings {
        verbose: false,
        max_iter: 400,
        tol_gap_abs: 1e-11,
        tol_gap_rel: 1e-11,
        tol_feas: 1e-11,
        tol_ktratio: 1e-9,
        ..DefaultSettings::default()
    };
    let mut solver = DefaultSolver::new(p, q, &a, &b, &cones, settings)
        .map_err(|e| anyhow::anyhow!("the convex solver refused the problem: {e:?}"))?;
    solver.solve();
    match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => Ok(solver.solution.x.clone()),
        s => {
            bail!("the convex solver (clarabel) did not solve the physically consistent fit: {s:?}")
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use gearbot_core::presets::planar_2r_spec;

    /// The fit pulled towards a θ whose first link has a negative mass
    /// (an identity normal matrix: the residual is `‖θ − θ_target‖²`)
    /// ends on that link's bound, and the bound is the documented margin:
    /// `J(θ) ⪰ MARGIN · Ĵ` with `Ĵ` the nominal pseudo-inertia (made
    /// positive definite by a millionth of its trace), not a bound at 0.
    #[test]
    fn the_fit_keeps_each_link_its_margin_of_the_nominal_pseudo_inertia() {
        let spec = planar_2r_spec::<f64>(3).expect("preset");
        let set = ParamSet::<2>::new(&spec).expect("parameters");
        let p = set.len();
        let base = BaseParams::of_matrix(&DMatrix::identity(p, p));
        let nom = set.nominal();
        let mass = set
            .params
            .iter()
            .position(|q| q.name == "L1.m")
            .expect("L1.m");
        let mut target = nom.clone();
        target[mass] = -nom[mass];
        let h = DMatrix::identity(p, p);
        let g = DVector::from_column_slice(&target);
        let fit = constrained(&set, &base, &h, &g, 0.0, &target).expect("solves");
        assert_eq!(
            fit.links_at_bound,
            vec![0],
            "only the first link is pulled out"
        );
        let jn = pseudo_inertia(&set.own_link_affine(&nom, 0));
        let j = pseudo_inertia(&set.own_link_affine(&fit.theta, 0));
        let margin = SymmetricEigen::new(j - jn * MARGIN).eigenvalues.min();
        let tol = 1e-9 * jn.trace();
        assert!(margin >= -tol, "J − {MARGIN} Ĵ has eigenvalue {margin:e}");
        assert!(
            margin <= 1e-6 * jn.trace(),
            "on the bound, not inside: {margin:e}"
        );
        // The other link is where the target put it (the nominal).
        let j2 = pseudo_inertia(&set.own_link_affine(&fit.theta, 1));
        let j2n = pseudo_inertia(&set.own_link_affine(&nom, 1));
        assert!((j2 - j2n).abs().max() <= 1e-6 * j2n.trace());
    }
}
