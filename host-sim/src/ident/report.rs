//! The identification report: the logs as read, the base parameters, what
//! the data could not separate, the constrained fit, and the scores of the
//! nominal, least-squares and identified robots on held-out data.

use super::base::BaseParams;
use super::estimate::Estimate;
use super::filter::fmt_num;
use super::fit::{Gathered, Normal};
use super::params::{ParamKind, ParamSet};
use super::shape::SigmoidGrid;
use super::solve::{MARGIN, RIDGE};
use super::FitOptions;
use std::fmt::Write as _;

/// Held-out sums of squares of three θ: 0 nominal, 1 unconstrained least
/// squares, 2 identified (physically consistent).
#[derive(Clone, Debug)]
pub struct Scores {
    /// Per θ, per joint: sum of squared torque errors.
    pub sse: [Vec<f64>; 3],
    /// Per joint: sum of squared torques.
    pub c: Vec<f64>,
    /// Samples.
    pub count: usize,
}

/// The names of the three θ of [`Scores`].
pub const SCORED: [&str; 3] = ["nominal", "least squares", "identified"];

impl Scores {
    /// Scores of `nominal`, `ls`, `ident` on `held`.
    pub fn of(held: &Normal, nominal: &[f64], ls: &[f64], ident: &[f64]) -> Self {
        let n = held.c.len();
        let per = |t: &[f64]| (0..n).map(|j| held.sse(j, t)).collect::<Vec<f64>>();
        Self {
            sse: [per(nominal), per(ls), per(ident)],
            c: held.c.clone(),
            count: held.count,
        }
    }

    /// The sums of both.
    pub fn pool(&self, o: &Scores) -> Scores {
        let add = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x + y).collect::<Vec<f64>>();
        Scores {
            sse: [0, 1, 2].map(|k| add(&self.sse[k], &o.sse[k])),
            c: add(&self.c, &o.c),
            count: self.count + o.count,
        }
    }

    /// θ `which`'s RMS error of joint `j`, N·m (N), and relative to the
    /// joint's RMS torque.
    pub fn rms(&self, which: usize, j: usize) -> (f64, f64) {
        let k = self.count.max(1) as f64;
        let r = (self.sse[which][j] / k).sqrt();
        (r, r / (self.c[j] / k).sqrt().max(f64::MIN_POSITIVE))
    }

    /// θ `which`'s relative RMS error over every joint, `‖τ̂ − τ‖ / ‖τ‖`.
    pub fn total(&self, which: usize) -> f64 {
        let num: f64 = self.sse[which].iter().sum();
        let den: f64 = self.c.iter().sum();
        (num / den.max(f64::MIN_POSITIVE)).sqrt()
    }

    /// The table.
    pub fn write(&self, r: &mut String, title: &str) {
        let _ = writeln!(r, "\nprediction of {title}, {} samples:", self.count);
        let _ = write!(r, "{:>5}", "joint");
        for s in SCORED {
            let _ = write!(r, "  {:>24}", format!("{s} rms (rel.)"));
        }
        let _ = writeln!(r);
        for j in 0..self.c.len() {
            let _ = write!(r, "{:>5}", j + 1);
            for k in 0..3 {
                let (a, rel) = self.rms(k, j);
                let _ = write!(r, "  {:>24}", format!("{a:.4e} ({:.3}%)", 100.0 * rel));
            }
            let _ = writeln!(r);
        }
        let _ = write!(r, "{:>5}", "all");
        for k in 0..3 {
            let _ = write!(r, "  {:>24}", format!("({:.3}%)", 100.0 * self.total(k)));
        }
        let _ = writeln!(r);
    }
}

/// Everything but the held-out scores.
pub fn write<const N: usize>(
    r: &mut String,
    set: &ParamSet<N>,
    base: &BaseParams,
    g: &Gathered,
    est: &Estimate,
    fo: &FitOptions,
) {
    for (path, s) in &g.logs {
        let _ = writeln!(
            r,
            "data {}: {}; {} rows ({} exact repeats dropped), {} segment(s){}, {} samples; time step median {} s, min {} s, max {} s",
            path.display(),
            s.layout,
            s.rows,
            s.repeated,
            s.segments,
            if s.short > 0 {
                format!(
                    " and {} shorter than the filter's edges dropped (longest {} s)",
                    s.short,
                    fmt_num(s.longest_short)
                )
            } else {
                String::new()
            },
            s.samples,
            fmt_num(s.dt.0),
            fmt_num(s.dt.1),
            fmt_num(s.dt.2)
        );
    }
    let _ = writeln!(
        r,
        "training: {} samples ({} torque rows), {} segment(s)",
        g.train.count, est.rows, g.segments
    );
    let _ = writeln!(
        r,
        "parameters: {} named, {} base; condition number {:.1} (weighted base regressor, unit-norm columns)",
        set.len(),
        base.rank(),
        est.ls.condition
    );
    let names: Vec<String> = set.params.iter().map(|p| p.name.clone()).collect();
    let _ = writeln!(
        r,
        "\n{:>4}  {:>14}  {:>11}  {:>14}  {:>14}  combination",
        "base", "least squares", "std", "identified", "nominal"
    );
    let bn = base.of_theta(&set.nominal());
    let bi = base.of_theta(&est.theta);
    for b in 0..base.rank() {
        let _ = writeln!(
            r,
            "{:>4}  {:>14.6e}  {:>11.3e}  {:>14.6e}  {:>14.6e}  {}",
            b + 1,
            est.ls.beta[b],
            est.ls.beta_std[b],
            bi[b],
            bn[b],
            base.describe(b, &names)
        );
    }
    write_separability(r, set, base);
    if est.ls.unseparated.is_empty() {
        let _ = writeln!(r, "the data separate every base parameter");
    } else {
        let _ = writeln!(
            r,
            "the data could not separate (combinations kept at the nominal robot's values by the least-squares fit):"
        );
        for mix in &est.ls.unseparated {
            let cols: Vec<String> = mix
                .iter()
                .map(|&b| format!("base {} ({})", b + 1, names[base.independent[b]]))
                .collect();
            let _ = writeln!(r, "  {}", cols.join(" with "));
        }
    }
    write_fit(r, set, est, fo);
}

fn write_fit<const N: usize>(r: &mut String, set: &ParamSet<N>, est: &Estimate, fo: &FitOptions) {
    let f = &est.fit;
    let how = match f.stalled {
        None => "fitted subject to it (not projected)".to_string(),
        Some(k) => format!(
            "fitted subject to it up to cutting-plane round {k}, whose QP the solver could not finish, so the fit is round {}'s, clipped onto the physical set (below)",
            k - 1
        ),
    };
    let _ = writeln!(
        r,
        "\nphysical consistency: {how}: per link pseudo-inertia ⪰ {MARGIN:e} × nominal, rotor/gear inertias ≥ 0, friction ≥ 0; clarabel QP, {} round(s) of cutting planes, {} constraint rows",
        f.rounds, f.cuts
    );
    let links: Vec<String> = f
        .links_at_bound
        .iter()
        .map(|i| format!("L{}", i + 1))
        .collect();
    let params: Vec<String> = f
        .params_at_bound
        .iter()
        .map(|&k| set.params[k].name.clone())
        .collect();
    let list = |v: &[String]| {
        if v.is_empty() {
            "none".to_string()
        } else {
            v.join(", ")
        }
    };
    let _ = writeln!(
        r,
        "constraints active: pseudo-inertia of {}; at 0: {}",
        list(&links),
        list(&params)
    );
    if f.clip > 1e-9 {
        let _ = writeln!(
            r,
            "rounding clip after the solver: largest relative change {:.2e}",
            f.clip
        );
    }
    if fo.prior_weight > 0.0 {
        let _ = writeln!(
            r,
            "regularised towards the nominal robot: --prior-weight {} (relative to the data's mean information per scaled parameter); the identified values are a compromise in the directions the motion excites weakly",
            fmt_num(fo.prior_weight)
        );
    } else {
        let _ = writeln!(
            r,
            "no prior: only a ridge of {:e} towards the nominal robot keeps the unexcited directions nominal{}",
            f.ridge,
            if f.ridge > RIDGE { " (the solver needed more than the default 1e-12)" } else { "" }
        );
    }
    let offsets: Vec<String> = set
        .params
        .iter()
        .zip(&est.theta)
        .filter(|(p, _)| matches!(p.kind, ParamKind::Offset { .. }))
        .map(|(p, v)| format!("{} {v:.4e}", p.name))
        .collect();
    if !offsets.is_empty() {
        let _ = writeln!(
            r,
            "torque offsets (in the fit and its predictions, not in the robot file): {}",
            offsets.join(", ")
        );
    }
    let _ = writeln!(
        r,
        "\n{:>5}  {:>16}  {:>9}  {:>10}",
        "joint", "training rms", "relative", "weight"
    );
    for j in 0..N {
        let _ = writeln!(
            r,
            "{:>5}  {:>16.4e}  {:>8.3}%  {:>10.3e}",
            j + 1,
            est.residual[j].0,
            100.0 * est.residual[j].1,
            est.weights[j]
        );
    }
}

/// Which rotor/gear inertias and friction coefficients are identifiable on
/// their own, and which only in combination.
fn write_separability<const N: usize>(r: &mut String, set: &ParamSet<N>, base: &BaseParams) {
    let sep = base.separable();
    let mut alone = Vec::new();
    let mut combined = Vec::new();
    let mut none = Vec::new();
    for (i, p) in set.params.iter().enumerate() {
        if !matches!(p.kind, ParamKind::RotorAxial { .. }) {
            continue;
        }
        if sep.contains(&i) {
            alone.push(p.name.clone());
        } else if base.independent.contains(&i)
            || base
                .dependent
                .iter()
                .position(|&d| d == i)
                .is_some_and(|d| (0..base.rank()).any(|b| base.k[(b, d)].abs() > 1e-9))
        {
            combined.push(p.name.clone());
        } else {
            none.push(p.name.clone());
        }
    }
    let list = |v: &[String]| {
        if v.is_empty() {
            "none".to_string()
        } else {
            v.join(", ")
        }
    };
    let _ = writeln!(
        r,
        "\nrotor/gear axial inertias separated from the link inertias: {}",
        list(&alone)
    );
    let _ = writeln!(
        r,
        "identifiable only in a combination (see the table): {}",
        list(&combined)
    );
    let _ = writeln!(r, "not identifiable (kept nominal): {}", list(&none));
}

/// The sigmoid option's chosen shapes, and whether one sits on the grid's
/// edge (the grid may be too narrow there).
pub fn write_shapes(r: &mut String, grid: &SigmoidGrid, shapes: &[(f64, f64)]) {
    let last = |v: &[f64]| v[v.len() - 1];
    let _ = writeln!(
        r,
        "\nfriction shape (--friction sigmoid: Fc± tanh((qd + v) / s), chosen on the training data from {} scales s in [{}, {}] × {} shifts v in [{}, {}]):",
        grid.scales.len(),
        fmt_num(grid.scales[0]),
        fmt_num(last(&grid.scales)),
        grid.shifts.len(),
        fmt_num(grid.shifts[0]),
        fmt_num(last(&grid.shifts)),
    );
    let mut edge = Vec::new();
    for (j, &(s, v)) in shapes.iter().enumerate() {
        let on_edge = grid.scales.len() > 1 && (s == grid.scales[0] || s == last(&grid.scales))
            || grid.shifts.len() > 1 && (v == grid.shifts[0] || v == last(&grid.shifts));
        if on_edge {
            edge.push(format!("J{}", j + 1));
        }
        let _ = writeln!(r, "  J{}  s {s:.4e}  v {v:+.4e}", j + 1);
    }
    if !edge.is_empty() {
        let _ = writeln!(
            r,
            "  on the grid's edge: {} (widen --sigmoid-scales / --sigmoid-shift)",
            edge.join(", ")
        );
    }
    let _ = writeln!(
        r,
        "  the robot file holds Fv, Fc+, Fc- of this fit; its Coulomb term is the simulator's and firmware's one tanh scale, not these shapes"
    );
}
