//! The model-based observer: its gains, what the quantized measurement does
//! to it, and its speed noise against the tracking loop (PLL) on the same
//! encoder counts.

use gearbot_fw::sensing::{
    ModelObserver, ModelObserverConfig, ModelObserverConfigError, ModelObservers, ObserverConfig,
    SpeedOutput, StateEstimator, TrackingObserver,
};
use gearbot_fw::{Controller, ControllerConfig};

const T: f32 = 1e-3;
/// One count of a 14-bit encoder through a 2:1 stage, rad (0.19 mrad).
const COUNT: f64 = core::f64::consts::TAU / (16_384.0 * 2.0);

fn observer(bandwidth: f32, dead_zone: f32) -> ModelObserver {
    ModelObserver::new(
        ModelObserverConfig {
            bandwidth,
            dead_zone,
        },
        T,
    )
    .unwrap()
}

/// The error dynamics `e⁺ = (I − L C) A e` have their three poles at
/// `z₀ = e^{−ω T}`: the characteristic polynomial of the 3×3 matrix, from
/// its trace, principal minors and determinant, is `(z − z₀)³`.
#[test]
fn gains_put_the_three_poles_at_z0() {
    for w in [10.0f32, 30.0, 150.0, 600.0] {
        let (l1, l2, l3) = observer(w, 0.0).gains();
        let (l1, l2, l3, t) = (f64::from(l1), f64::from(l2), f64::from(l3), f64::from(T));
        let a = [[1.0, t, t * t / 2.0], [0.0, 1.0, t], [0.0, 0.0, 1.0]];
        let l = [l1, l2, l3];
        // (I − L C) A, C = [1 0 0].
        let m: Vec<Vec<f64>> = (0..3)
            .map(|i| (0..3).map(|j| a[i][j] - l[i] * a[0][j]).collect())
            .collect();
        let trace = m[0][0] + m[1][1] + m[2][2];
        let minor = |i: usize, j: usize| m[i][i] * m[j][j] - m[i][j] * m[j][i];
        let minors = minor(0, 1) + minor(0, 2) + minor(1, 2);
        let det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
        let z0 = (-f64::from(w) * t).exp();
        let tol = 2e-6;
        assert!((trace - 3.0 * z0).abs() < tol, "w {w}: trace {trace}");
        assert!((minors - 3.0 * z0 * z0).abs() < tol, "w {w}: {minors}");
        assert!((det - z0.powi(3)).abs() < tol, "w {w}: det {det}");
    }
}

/// The quantizer of a motor-side encoder: the count's centre, rad.
fn quantize(x: f64) -> f32 {
    ((x / COUNT).round() * COUNT) as f32
}

/// A joint swinging `A sin(Ωt)` (0.2 rad at 2 Hz: up to 2.5 rad/s),
/// measured through the encoder's counts. The model observer is told the
/// true acceleration (what computed torque gives it); the PLL has only the
/// counts. Returns the RMS speed error of both after the first 0.5 s,
/// rad/s.
fn speed_noise(model_bandwidth: f32, pll_bandwidth: f32) -> (f64, f64) {
    let (amp, om) = (0.2, 2.0 * core::f64::consts::TAU);
    let mut m = observer(model_bandwidth, (0.5 * COUNT) as f32);
    let mut pll = TrackingObserver::new(ObserverConfig {
        bandwidth: pll_bandwidth,
        damping: 1.0,
        period: T,
        output: SpeedOutput::Rate,
    })
    .unwrap();
    let (mut e_model, mut e_pll, mut n) = (0.0, 0.0, 0);
    for k in 0..3000 {
        let t = f64::from(k as u16) * f64::from(T);
        let (x, v) = (amp * (om * t).sin(), amp * om * (om * t).cos());
        let counts = (x / COUNT).round() as i64;
        let s = m.update(quantize(x));
        let v_pll = f64::from(pll.update(counts)) * COUNT;
        // The acceleration held over the coming period (its mid-point).
        let a = -amp * om * om * (om * (t + 0.5 * f64::from(T))).sin();
        m.set_acceleration(a as f32);
        if t >= 0.5 {
            e_model += (f64::from(s.velocity) - v).powi(2);
            e_pll += (v_pll - v).powi(2);
            n += 1;
        }
    }
    (
        (e_model / f64::from(n)).sqrt(),
        (e_pll / f64::from(n)).sqrt(),
    )
}

/// At the same bandwidth the model observer's speed error is a fraction of
/// the PLL's (the model carries the motion, the counts only correct it):
/// measured 4.1e-3 vs 2.4e-2 rad/s at 150 rad/s, 2.0e-3 vs 7.1e-2 at
/// 60 rad/s (where the PLL also lags). At the recommended 30 rad/s for a
/// 30 rad/s loop it is 7.1e-4 rad/s, a thirtieth of the PLL's default
/// (150 rad/s).
#[test]
fn lower_speed_noise_than_the_pll_at_the_same_bandwidth() {
    for w in [150.0, 60.0] {
        let (model, pll) = speed_noise(w, w);
        assert!(
            model < 0.25 * pll,
            "bandwidth {w}: model {model:.2e} rad/s vs PLL {pll:.2e}"
        );
    }
    let (model, pll) = speed_noise(30.0, 150.0);
    assert!(model < 0.05 * pll, "{model:.2e} vs PLL {pll:.2e}");
    assert!(model < 1e-3, "{model:.2e}");
}

/// A constant acceleration the model does not know (an unmodelled load):
/// the disturbance state converges to it and the speed estimate is then
/// unbiased.
#[test]
fn an_unmodelled_constant_acceleration_is_estimated() {
    let d = 3.0f64; // rad/s²
    let mut m = observer(30.0, (0.5 * COUNT) as f32);
    let mut worst_v = 0.0f64;
    for k in 0..2000 {
        let t = f64::from(k as u16) * f64::from(T);
        let s = m.update(quantize(0.5 * d * t * t));
        if t > 1.0 {
            worst_v = worst_v.max((f64::from(s.velocity) - d * t).abs());
        }
    }
    let got = f64::from(m.disturbance());
    assert!((got - d).abs() < 0.02 * d, "disturbance {got} vs {d}");
    assert!(worst_v < 0.01, "speed error {worst_v} rad/s");
}

/// At rest with the shaft inside a count's cell, and the model predicting
/// rest, nothing moves: the estimate stays exactly where it is, for every
/// position within the cell (the hold is quiet). A linear observer (no dead
/// zone) pulls the estimate to the count's centre instead.
#[test]
fn at_rest_within_a_count_the_estimate_is_still() {
    for frac in [-0.45, -0.2, 0.0, 0.3, 0.49] {
        let start = (100.0 + frac) * COUNT;
        let measured = quantize(start);
        let mut m = observer(30.0, (0.5 * COUNT) as f32);
        // Initialize at the true sub-count position, then feed the count.
        m.update(start as f32);
        for _ in 0..500 {
            let s = m.update(measured);
            assert_eq!(s.position, start as f32, "frac {frac}");
            assert_eq!(s.velocity, 0.0);
        }
        let mut lin = observer(30.0, 0.0);
        lin.update(start as f32);
        for _ in 0..2000 {
            lin.update(measured);
        }
        let off = f64::from(lin.state().position - measured).abs();
        assert!(off < 0.01 * COUNT, "frac {frac}: linear observer {off}");
    }
}

/// At rest, a small acceleration the model predicts but the joint does not
/// follow (a torque below one PWM count, or one that moves only the motor
/// through the gear's play) does not wind the disturbance state up: the
/// integral action that would otherwise build the torque until the joint
/// jumps (a hunting hold). The same mismatch on a linear observer (no dead
/// zone) is integrated.
#[test]
fn at_rest_a_sub_count_mismatch_does_not_wind_up_the_disturbance() {
    let measured = quantize(100.0 * COUNT);
    let a = 0.005f32; // rad/s²
    let mut m = observer(30.0, (0.5 * COUNT) as f32);
    m.update(measured);
    m.set_acceleration(a);
    for _ in 0..5000 {
        let s = m.update(measured);
        let off = f64::from(s.position - measured).abs();
        assert!(off < COUNT, "{off} rad from the count");
    }
    assert_eq!(m.disturbance(), 0.0);
    let mut lin = observer(30.0, 0.0);
    lin.update(measured);
    lin.set_acceleration(a);
    for _ in 0..5000 {
        lin.update(measured);
    }
    assert!(
        (lin.disturbance() + a).abs() < 0.05 * a,
        "{}",
        lin.disturbance()
    );
}

/// A failed read coasts on the model: with the acceleration known the
/// prediction follows the motion without a measurement.
#[test]
fn coasting_follows_the_model() {
    let mut m = observer(30.0, 0.0);
    m.update(0.0);
    m.set_acceleration(2.0);
    for _ in 0..100 {
        m.coast();
    }
    let s = m.state();
    // 100 periods at 2 rad/s²: 0.2 rad/s, 0.01 rad.
    assert!((s.velocity - 0.2).abs() < 1e-5, "{s:?}");
    assert!((s.position - 0.01).abs() < 1e-6, "{s:?}");
}

#[test]
fn bad_settings_are_refused_with_the_joint() {
    let ok = ModelObserverConfig {
        bandwidth: 30.0,
        dead_zone: 1e-4,
    };
    let bad_w = ModelObserverConfig {
        bandwidth: f32::NAN,
        ..ok
    };
    let bad_h = ModelObserverConfig {
        dead_zone: -1.0,
        ..ok
    };
    assert_eq!(
        ModelObserver::new(bad_w, T),
        Err(ModelObserverConfigError::Bandwidth { joint: 0 })
    );
    assert_eq!(
        ModelObserver::new(bad_h, T),
        Err(ModelObserverConfigError::DeadZone { joint: 0 })
    );
    assert_eq!(
        ModelObserver::new(ok, 0.0),
        Err(ModelObserverConfigError::Period)
    );
    let model = gearbot_core::presets::planar_2r::<f32>(3).unwrap();
    let est = StateEstimator::Model {
        joints: [ok, bad_h],
        compensate_disturbance: true,
    };
    let mut data = gearbot_core::Data::new();
    assert_eq!(
        ModelObservers::new(&est, &model, &mut data, T).err(),
        Some(ModelObserverConfigError::DeadZone { joint: 1 })
    );
    let mut c = ControllerConfig::computed_torque(model, T, 30.0);
    c.estimator = est;
    assert_eq!(
        Controller::<2>::new(c).err(),
        Some(gearbot_fw::control::ConfigError::Observer(
            ModelObserverConfigError::DeadZone { joint: 1 }
        ))
    );
}

/// The documented rule: the control bandwidth, capped at 0.3 / T; half a
/// count of dead zone.
#[test]
fn the_recommended_settings_follow_the_rule() {
    let c = ModelObserverConfig::recommended(COUNT as f32, 1e-3, 30.0);
    assert_eq!(c.bandwidth, 30.0);
    assert!((f64::from(c.dead_zone) - 0.5 * COUNT).abs() < 1e-9);
    // A slow control rate caps it: 100 Hz, ω_c 50 rad/s → 30 rad/s.
    let c = ModelObserverConfig::recommended(-(COUNT as f32), 1e-2, 50.0);
    assert!((c.bandwidth - 30.0).abs() < 1e-4, "{c:?}");
    assert!(
        c.dead_zone > 0.0,
        "a negative gear ratio still gives a positive cell"
    );
}

/// A controller without room for model observers takes none of their RAM,
/// builds with the sensor estimator and refuses the model estimator.
#[test]
fn no_model_observers_storage() {
    use gearbot_fw::sensing::NoModelObservers;
    let model = gearbot_core::presets::planar_2r::<f32>(3).unwrap();
    let sensor = ControllerConfig::computed_torque(model, T, 30.0);
    let mut with_model = sensor.clone();
    with_model.estimator = StateEstimator::Model {
        joints: [ModelObserverConfig {
            bandwidth: 30.0,
            dead_zone: 0.0,
        }; 2],
        compensate_disturbance: true,
    };
    use gearbot_fw::control::{DEFAULT_QUEUE, DEFAULT_TELEMETRY};
    type Lean = Controller<2, DEFAULT_QUEUE, DEFAULT_TELEMETRY, NoModelObservers>;
    assert!(Lean::new(sensor.clone()).is_ok());
    assert_eq!(
        Lean::new(with_model.clone()).err(),
        Some(gearbot_fw::control::ConfigError::Observer(
            ModelObserverConfigError::NotStored
        ))
    );
    assert!(Controller::<2>::new(with_model).is_ok());
    let observer_part = |parts: [(&str, usize); 9]| {
        parts
            .iter()
            .find(|(name, _)| *name == "observer")
            .map(|p| p.1)
    };
    assert_eq!(observer_part(Lean::ram_parts()), Some(0));
    let full = observer_part(Controller::<2>::ram_parts()).unwrap();
    assert!(full > 0);
    assert!(std::mem::size_of::<Lean>() + full <= std::mem::size_of::<Controller<2>>() + 8);
}
