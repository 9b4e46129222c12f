//! Recursive least squares with a forgetting factor, kept numerically safe
//! in `f32`: the estimator behind [`OnlineEstimator`](super::OnlineEstimator).

/// Recursive least squares over `P` parameters `θ` for scalar measurements
/// `y = φᵀ θ + noise`, exponentially forgetting old rows (Ljung &
/// Söderström 1983, §2.6; Åström & Wittenmark, *Adaptive Control* §2.2).
///
/// Per accepted row: `g = Pφ`, `s = 1 + φᵀg`, `θ ← θ + g e / s` with the
/// residual `e = y − φᵀθ` clipped to a bound, `P ← P − g gᵀ / s` (computed so
/// that `P` stays exactly symmetric).
/// [`forget`](Self::forget) divides `P` by `λ` once per time step.
///
/// Bounded: `trace P` never exceeds the initial covariance's trace (a
/// forgetting factor with rows that excite only some directions would
/// otherwise let `P` grow without bound in the others — "wind-up"), a
/// covariance that loses positivity or becomes non-finite is reset to the
/// initial one, `θ` is clamped to `[lower, upper]` after every row, and a
/// row or measurement that is not finite changes nothing.
///
/// Without forgetting (`λ = 1`) and without clamping, after rows `φ_k, y_k`
/// it holds the regularised least-squares solution
/// `θ = (P₀⁻¹ + Σ φ_k φ_kᵀ)⁻¹ (P₀⁻¹ θ₀ + Σ φ_k y_k)` (tested against it).
///
/// Cost per row: `P²` multiply-adds for the downdate, `P` per nonzero of
/// `φ` for `Pφ`, `O(P)` more, one division; [`forget`](Self::forget) `P²`
/// multiplications. No allocation, no panic path.
#[derive(Clone, Debug, PartialEq)]
pub struct Rls<const P: usize> {
    theta: [f32; P],
    cov: [[f32; P]; P],
    initial_variance: [f32; P],
    trace_limit: f32,
    lower: [f32; P],
    upper: [f32; P],
}

/// What one [`Rls::update`] did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum RowOutcome {
    /// The row entered the estimate.
    Used,
    /// A row entry or the measurement is not finite: nothing changed.
    NonFinite,
    /// The covariance had lost positivity (or became non-finite) and was
    /// reset to the initial one; `θ` kept its last good value.
    CovarianceReset,
}

impl<const P: usize> Rls<P> {
    /// Starts at `theta`, covariance `diag(variance)` (each > 0: the prior's
    /// variance of that parameter, in its unit squared), estimates kept in
    /// `[lower, upper]`. `None` if a variance is not finite and > 0, a bound
    /// is NaN, `lower > upper`, or `theta` is outside the bounds or not
    /// finite.
    pub fn new(
        theta: [f32; P],
        variance: [f32; P],
        lower: [f32; P],
        upper: [f32; P],
    ) -> Option<Self> {
        let mut trace = 0.0f32;
        for k in 0..P {
            let (Some(t), Some(v), Some(lo), Some(hi)) =
                (theta.get(k), variance.get(k), lower.get(k), upper.get(k))
            else {
                return None;
            };
            let ok = v.is_finite() && *v > 0.0 && t.is_finite() && *t >= *lo && *t <= *hi;
            if !ok {
                return None;
            }
            trace += v;
        }
        let mut rls = Self {
            theta,
            cov: [[0.0; P]; P],
            initial_variance: variance,
            trace_limit: trace,
            lower,
            upper,
        };
        rls.reset_covariance();
        Some(rls)
    }

    /// The estimate `θ`.
    pub fn theta(&self) -> &[f32; P] {
        &self.theta
    }

    /// The covariance `P` (symmetric; scaled by the noise variance it is
    /// the estimate's covariance).
    pub fn covariance(&self) -> &[[f32; P]; P] {
        &self.cov
    }

    /// `P ← diag(initial variance)`; `θ` is kept.
    pub fn reset_covariance(&mut self) {
        for (k, row) in self.cov.iter_mut().enumerate() {
            for (l, c) in row.iter_mut().enumerate() {
                *c = if k == l {
                    self.initial_variance.get(k).copied().unwrap_or(0.0)
                } else {
                    0.0
                };
            }
        }
    }

    /// `P ← P / λ` (`0 < λ ≤ 1`; anything else is taken as 1), then the
    /// trace bound. Call once per time step in which rows are used: the
    /// weight of a row decays as `λ^age`, a memory of about `1/(1−λ)` steps.
    pub fn forget(&mut self, lambda: f32) {
        if lambda > 0.0 && lambda < 1.0 {
            let inv = 1.0 / lambda;
            for row in self.cov.iter_mut() {
                for c in row.iter_mut() {
                    *c *= inv;
                }
            }
        }
        self.bound_trace();
    }

    /// One row: `y ≈ φᵀθ`, the residual clipped to `±max_residual` (an
    /// outlier moves `θ` no more than that residual would). See the type's
    /// docs for the equations.
    pub fn update(&mut self, phi: &[f32; P], y: f32, max_residual: f32) -> RowOutcome {
        // Σ x·0 is ±0 exactly when every x is finite.
        let mut nan = y * 0.0;
        let mut predicted = 0.0f32;
        for (p, t) in phi.iter().zip(self.theta.iter()) {
            nan += p * 0.0;
            predicted += p * t;
        }
        if nan != 0.0 || !y.is_finite() {
            return RowOutcome::NonFinite;
        }
        // g = P φ = Σ_l φ_l P[l] (P symmetric), over the rows with φ_l ≠ 0:
        // the estimator's rows have three nonzeros, so this is 3P, not P².
        let mut g = [0.0f32; P];
        for (row, &p) in self.cov.iter().zip(phi.iter()) {
            if p != 0.0 {
                for (gk, c) in g.iter_mut().zip(row.iter()) {
                    *gk += c * p;
                }
            }
        }
        let s = 1.0 + dot(phi, &g);
        if !(s.is_finite() && s >= 1.0) {
            // φᵀPφ < 0: P is no longer positive semidefinite.
            self.reset_covariance();
            return RowOutcome::CovarianceReset;
        }
        let inv_s = 1.0 / s;
        let mut e = y - predicted;
        if e > max_residual {
            e = max_residual;
        } else if e < -max_residual {
            e = -max_residual;
        }
        let before = self.theta;
        for (((t, gk), lo), hi) in self
            .theta
            .iter_mut()
            .zip(g.iter())
            .zip(self.lower.iter())
            .zip(self.upper.iter())
        {
            *t += gk * inv_s * e;
            // Not `clamp`, which has a panic path.
            if *t < *lo {
                *t = *lo;
            } else if *t > *hi {
                *t = *hi;
            }
        }
        self.downdate(&g, inv_s);
        if !self.diagonal_is_positive() {
            self.theta = before;
            self.reset_covariance();
            return RowOutcome::CovarianceReset;
        }
        // A downdate only lowers the trace: no bound to apply here.
        RowOutcome::Used
    }

    /// `P ← P − g gᵀ / s`. Entry `(k, l)` is `c − (g_k g_l) / s` and entry
    /// `(l, k)` the same expression (`g_k g_l = g_l g_k` exactly in IEEE
    /// arithmetic), so a symmetric `P` stays exactly symmetric.
    fn downdate(&mut self, g: &[f32; P], inv_s: f32) {
        for (row, gk) in self.cov.iter_mut().zip(g.iter()) {
            for (c, gl) in row.iter_mut().zip(g.iter()) {
                *c -= gk * gl * inv_s;
            }
        }
    }

    /// Every diagonal entry finite and > 0. With `g` finite (checked
    /// through `s`) every off-diagonal entry is finite too, and for a
    /// positive semidefinite `P` bounded by the diagonal.
    fn diagonal_is_positive(&self) -> bool {
        let mut ok = true;
        for (k, row) in self.cov.iter().enumerate() {
            let d = row.get(k).copied().unwrap_or(f32::NAN);
            ok &= d.is_finite() && d > 0.0;
        }
        ok
    }

    /// Scales `P` down so that its trace is at most the initial trace.
    fn bound_trace(&mut self) {
        let mut trace = 0.0f32;
        for (k, row) in self.cov.iter().enumerate() {
            trace += row.get(k).copied().unwrap_or(0.0);
        }
        if !trace.is_finite() || trace <= 0.0 {
            self.reset_covariance();
        } else if trace > self.trace_limit {
            let scale = self.trace_limit / trace;
            for row in self.cov.iter_mut() {
                for c in row.iter_mut() {
                    *c *= scale;
                }
            }
        }
    }
}

fn dot<const P: usize>(a: &[f32; P], b: &[f32; P]) -> f32 {
    a.iter().zip(b).fold(0.0, |s, (x, y)| s + x * y)
}
