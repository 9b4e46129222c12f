//! Accuracy of the micromath approximations gearbot-core's `micromath`
//! feature puts behind `f32`'s `sin`, `cos` and `atan2`, held to the bounds
//! of the table in `gearbot_core::scalar` (the measured maxima 1.09e-3,
//! 1.09e-3, 2.83e-3 rad, with margin). micromath's `sqrt` (measured 6.1 %
//! relative error) is *not* used by gearbot-core; the test records that
//! figure so the table's reason stays true.
//!
//! The functions are tested through `micromath::F32Ext` directly, so this
//! test needs no feature and does not switch the feature on for the other
//! tests (Cargo unifies features per build: enabling `gearbot-core/micromath`
//! here would change every `f32` result of the crate's other tests). With
//! this crate's own `micromath` feature, the test also checks that
//! gearbot-core's `Real for f32` really routes through micromath and meets
//! the same bounds; `f32_vs_f64` then detects micromath and widens its
//! tolerance.

// Joint-indexed loops over several arrays at once read as the equations do.
#![allow(clippy::needless_range_loop)]

use micromath::F32Ext;

/// The table of `gearbot_core::scalar`.
const SIN_COS_ABS: f64 = 1.2e-3;
const ATAN2_ABS: f64 = 3e-3;
/// micromath's own sqrt: between these (why gearbot-core keeps libm's).
const MICROMATH_SQRT_REL: (f64, f64) = (0.05, 0.065);

struct Worst {
    sin: f64,
    cos: f64,
    atan2: f64,
    sqrt: f64,
}

fn measure(
    sin: impl Fn(f32) -> f32,
    cos: impl Fn(f32) -> f32,
    atan2: impl Fn(f32, f32) -> f32,
    sqrt: impl Fn(f32) -> f32,
) -> Worst {
    let mut w = Worst {
        sin: 0.0,
        cos: 0.0,
        atan2: 0.0,
        sqrt: 0.0,
    };
    let four_pi = 4.0 * std::f64::consts::PI;
    let n = 400_000;
    for i in 0..=n {
        let x = (-four_pi + 2.0 * four_pi * i as f64 / n as f64) as f32;
        let xd = f64::from(x);
        w.sin = w.sin.max((f64::from(sin(x)) - xd.sin()).abs());
        w.cos = w.cos.max((f64::from(cos(x)) - xd.cos()).abs());
    }
    // atan2 on circles of several radii, every direction.
    for r in [1e-3f64, 0.5, 1.0, 7.0, 1e4] {
        let m = 100_000;
        for i in 0..m {
            let phi =
                -std::f64::consts::PI + 2.0 * std::f64::consts::PI * (i as f64 + 0.5) / m as f64;
            let (y, x) = ((r * phi.sin()) as f32, (r * phi.cos()) as f32);
            let exact = f64::from(y).atan2(f64::from(x));
            let mut e = (f64::from(atan2(y, x)) - exact).abs();
            // ±π are the same direction.
            e = e.min((e - 2.0 * std::f64::consts::PI).abs());
            w.atan2 = w.atan2.max(e);
        }
    }
    // sqrt relative error, log-spaced over 1e-6 … 1e6.
    let m = 200_000;
    for i in 0..=m {
        let x = 10f64.powf(-6.0 + 12.0 * i as f64 / m as f64) as f32;
        let exact = f64::from(x).sqrt();
        w.sqrt = w.sqrt.max((f64::from(sqrt(x)) - exact).abs() / exact);
    }
    w
}

fn hold(name: &str, w: &Worst, sqrt_rel: (f64, f64)) {
    if std::env::var_os("GEARBOT_REPORT").is_some() {
        eprintln!(
            "{name}: sin {:e}, cos {:e}, atan2 {:e}, sqrt (rel) {:e}",
            w.sin, w.cos, w.atan2, w.sqrt
        );
    }
    assert!(w.sin <= SIN_COS_ABS, "{name}: sin error {:e}", w.sin);
    assert!(w.cos <= SIN_COS_ABS, "{name}: cos error {:e}", w.cos);
    assert!(w.atan2 <= ATAN2_ABS, "{name}: atan2 error {:e}", w.atan2);
    assert!(
        w.sqrt >= sqrt_rel.0 && w.sqrt <= sqrt_rel.1,
        "{name}: sqrt relative error {:e}",
        w.sqrt
    );
}

#[test]
fn micromath_meets_the_documented_bounds() {
    let w = measure(F32Ext::sin, F32Ext::cos, F32Ext::atan2, F32Ext::sqrt);
    hold("micromath", &w, MICROMATH_SQRT_REL);
}

#[cfg(feature = "micromath")]
#[test]
fn gearbot_core_routes_f32_through_micromath() {
    use gearbot_core::Real;
    assert!(gearbot_tests::micromath_active());
    for i in 0..1000 {
        let x = -20.0 + 0.04 * i as f32;
        assert_eq!(<f32 as Real>::sin(x), F32Ext::sin(x));
        assert_eq!(<f32 as Real>::cos(x), F32Ext::cos(x));
    }
    let w = measure(
        <f32 as Real>::sin,
        <f32 as Real>::cos,
        <f32 as Real>::atan2,
        <f32 as Real>::sqrt,
    );
    // gearbot-core's sqrt stays correctly rounded.
    hold("gearbot-core f32 with micromath", &w, (0.0, 6e-8));
}
