//! Multi-turn tracking, the joint encoder and the speed observer.

use gearbot_fw::hal::{JointSensor, MotorEncoder, SensorErrorKind};
use gearbot_fw::sensing::{
    signed_difference, wrap_pi, JointEncoder, JointEncoderConfig, JointEncoderConfigError,
    MultiTurn, ObserverConfig, SpeedOutput, TrackingObserver,
};

/// A simulated 14-bit absolute encoder on a motor turning at a set speed.
struct SimEncoder {
    counts: i64,
    per_read: i64,
    fail_next: bool,
}
impl MotorEncoder for SimEncoder {
    type Error = SensorErrorKind;
    fn raw_bits(&self) -> u32 {
        14
    }
    fn read_raw(&mut self) -> Result<u32, SensorErrorKind> {
        self.counts += self.per_read;
        if std::mem::take(&mut self.fail_next) {
            return Err(SensorErrorKind::Parity);
        }
        Ok(self.counts.rem_euclid(1 << 14) as u32)
    }
}

fn observer(bandwidth: f32) -> ObserverConfig {
    ObserverConfig {
        bandwidth,
        damping: 1.0,
        period: 1e-3,
        output: SpeedOutput::Rate,
    }
}

#[test]
fn signed_difference_all_widths() {
    for bits in [1u32, 8, 14, 16, 24, 32] {
        let m: u64 = 1 << bits;
        let half = (m / 2) as i64;
        for &(old, d) in &[
            (0u64, 1i64),
            (m - 1, 1),
            (3, -5),
            (m / 2, half - 1),
            (7, -half),
        ] {
            if d >= half || d < -half {
                continue; // not representable in this width
            }
            let new = ((old as i64 + d).rem_euclid(m as i64)) as u32;
            assert_eq!(
                i64::from(signed_difference(old as u32, new, bits)),
                d,
                "bits {bits}"
            );
        }
    }
}

#[test]
fn multiturn_keeps_integer_counts_over_many_turns() {
    let mut mt = MultiTurn::new(14);
    let mut truth: i64 = 100;
    mt.update(100);
    // 1 million steps of +3000 counts: ~183 000 turns.
    for _ in 0..1_000_000 {
        truth += 3000;
        mt.update(truth.rem_euclid(1 << 14) as u32);
    }
    assert_eq!(mt.counts(), truth);
}

/// The joint position for a zero offset far from the count: beyond `i32`
/// (the wide conversion) and so far that `counts − zero_offset` overflows
/// `i64` (saturated, as the difference always was).
#[test]
fn joint_encoder_position_for_far_zero_offsets() {
    let per_count = std::f32::consts::TAU / 16384.0;
    for (zero_offset, counts_rel) in [
        (-(1i64 << 40), (1i64 << 40) as f32),
        (1i64 << 33, -((1i64 << 33) as f32)),
        (i64::MIN + 5, i64::MAX as f32),
        (i64::MAX - 5, -(i64::MAX as f32)),
    ] {
        let cfg = JointEncoderConfig {
            counts_per_motor_rev: 1 << 14,
            gear_ratio: 1.0,
            zero_offset,
            invert: false,
            observer: observer(300.0),
        };
        let sim = SimEncoder {
            counts: 99,
            per_read: 1,
            fail_next: false,
        };
        let mut enc = JointEncoder::new(sim, cfg).unwrap();
        // The offset in use is the configured one (what a board stores
        // as the joint's reference).
        assert_eq!(enc.zero_offset(), zero_offset);
        // The first read starts the count at the raw value (100); the
        // offset's own 100 counts vanish in f32 at these magnitudes.
        let q = enc.read().unwrap().position;
        let want = counts_rel * per_count;
        assert!(
            (q - want).abs() <= want.abs() * 1e-6,
            "{zero_offset}: {q} vs {want}"
        );
    }
}

#[test]
fn joint_encoder_resolution_does_not_degrade_after_many_turns() {
    // Gear ratio 100, 2^14 counts per motor turn.
    let cfg = JointEncoderConfig {
        counts_per_motor_rev: 1 << 14,
        gear_ratio: 100.0,
        zero_offset: 0,
        invert: false,
        observer: observer(300.0),
    };
    let mut enc = JointEncoder::new(
        SimEncoder {
            counts: 0,
            per_read: 4000,
            fail_next: false,
        },
        cfg,
    )
    .unwrap();
    let per_count = std::f64::consts::TAU / (16384.0 * 100.0);
    let mut last = 0.0;
    // 200 000 motor turns, then one count further.
    for _ in 0..819_200 {
        last = enc.read().unwrap().position;
    }
    let truth = enc.counts() as f64 * per_count;
    assert!(((last as f64) - truth).abs() <= truth.abs() * 1e-7);
    // Around the new zero the full resolution is back: one count is visible.
    enc.set_zero_here().unwrap();
    enc.encoder().per_read = 1;
    let q = enc.read().unwrap().position as f64;
    assert!((q - per_count).abs() < per_count * 1e-5, "{q}");
}

#[test]
fn joint_encoder_speed_and_coasting() {
    let cfg = JointEncoderConfig {
        counts_per_motor_rev: 1 << 14,
        gear_ratio: -2.0,
        zero_offset: 0,
        invert: false,
        observer: observer(300.0),
    };
    let mut enc = JointEncoder::new(
        SimEncoder {
            counts: 5,
            per_read: 37,
            fail_next: false,
        },
        cfg,
    )
    .unwrap();
    // 37 counts per ms = 37 000 counts/s; joint speed 37000 · 2π / (−2 · 16384).
    let truth = 37_000.0 * std::f32::consts::TAU / (-2.0 * 16384.0);
    let mut v = 0.0;
    for _ in 0..200 {
        v = enc.read().unwrap().velocity;
    }
    assert!((v - truth).abs() < 1e-3 * truth.abs(), "{v} vs {truth}");
    // One failed read is reported and the next read is still right.
    enc.encoder().fail_next = true;
    assert_eq!(
        enc.read().unwrap_err(),
        gearbot_fw::sensing::JointEncoderError::Encoder(SensorErrorKind::Parity)
    );
    let s = enc.read().unwrap();
    assert!((s.velocity - truth).abs() < 1e-2 * truth.abs());
}

#[test]
fn observer_tracks_ramp_and_rejects_bad_configs() {
    let mut o = TrackingObserver::new(observer(200.0)).unwrap();
    // Constant 1e6 counts/s starting at a huge offset: the fixed-point
    // state keeps full resolution at 2^40 counts.
    let base: i64 = 1 << 40;
    for k in 0..500i64 {
        o.update(base + k * 1000);
    }
    assert!((o.velocity() - 1.0e6).abs() < 1.0, "{}", o.velocity());
    // Unstable discrete loop (ω T = 1), NaN and negative settings are refused.
    assert!(TrackingObserver::new(observer(1000.0)).is_err());
    assert!(TrackingObserver::new(observer(f32::NAN)).is_err());
    assert!(TrackingObserver::new(ObserverConfig {
        damping: -1.0,
        ..observer(100.0)
    })
    .is_err());
    // Bandwidth is what it says: the step response's rise matches ω_n.
    let mut slow = TrackingObserver::new(observer(50.0)).unwrap();
    let mut fast = TrackingObserver::new(observer(300.0)).unwrap();
    slow.update(0);
    fast.update(0);
    for _ in 0..5 {
        slow.update(1000);
        fast.update(1000);
    }
    assert!(fast.velocity() > 3.0 * slow.velocity());
}

#[test]
fn joint_encoder_config_is_validated() {
    let mk = |c: JointEncoderConfig| {
        JointEncoder::new(
            SimEncoder {
                counts: 0,
                per_read: 0,
                fail_next: false,
            },
            c,
        )
        .err()
    };
    let good = JointEncoderConfig {
        counts_per_motor_rev: 4096,
        gear_ratio: 2.0,
        zero_offset: 0,
        invert: false,
        observer: observer(100.0),
    };
    assert_eq!(mk(good), None);
    assert_eq!(
        mk(JointEncoderConfig {
            counts_per_motor_rev: 0,
            ..good
        }),
        Some(JointEncoderConfigError::CountsPerRev)
    );
    assert_eq!(
        mk(JointEncoderConfig {
            gear_ratio: f32::NAN,
            ..good
        }),
        Some(JointEncoderConfigError::GearRatio)
    );
    assert!(matches!(
        mk(JointEncoderConfig {
            observer: observer(-1.0),
            ..good
        }),
        Some(JointEncoderConfigError::Observer(_))
    ));
}

#[test]
fn wrap_pi_range() {
    use std::f32::consts::PI;
    for k in -50..50 {
        let x = k as f32 * 0.7 + 0.1;
        let w = wrap_pi(x);
        assert!(w > -PI && w <= PI, "{x} -> {w}");
        assert!((w.sin() - x.sin()).abs() < 1e-4 && (w.cos() - x.cos()).abs() < 1e-4);
    }
    assert!(wrap_pi(f32::NAN).is_nan());
}

/// The observer as it was written with an `I48F16` position estimate and
/// `i64` float conversions throughout: the loop the whole-count + fraction
/// form replaces. The two differ only in how finely `θ̂` is held (2⁻¹⁶
/// counts truncated each step there, a 2⁻²⁴-count fraction here).
struct FixedPointObserver {
    position: Option<fixed::types::I48F16>,
    velocity: f32,
    kp: f32,
    ki: f32,
    period: f32,
}

impl FixedPointObserver {
    fn update(&mut self, measured: i64) -> f32 {
        use fixed::types::I48F16;
        let m = I48F16::saturating_from_num(measured);
        let Some(p) = self.position else {
            self.position = Some(m);
            return 0.0;
        };
        let e: f32 = m.saturating_sub(p).saturating_to_num();
        self.velocity += self.ki * e * self.period;
        let step = (self.velocity + self.kp * e) * self.period;
        self.position = Some(p.saturating_add(I48F16::from_bits((step * 65_536.0) as i64)));
        self.velocity + self.kp * e
    }
}

/// Counts of a shaft at `counts_per_step` counts per period, as an encoder
/// reports them (whole counts), from `offset` on.
fn ramp(offset: i64, counts_per_step: f64, steps: usize) -> Vec<i64> {
    (0..steps)
        .map(|k| offset + (k as f64 * counts_per_step).floor() as i64)
        .collect()
}

#[test]
fn observer_matches_the_fixed_point_loop() {
    let (w, z, t) = (300.0f32, 1.0f32, 0.001f32);
    let mut obs = TrackingObserver::new(observer(w)).unwrap();
    let mut fixed = FixedPointObserver {
        position: None,
        velocity: 0.0,
        kp: 2.0 * z * w,
        ki: w * w,
        period: t,
    };
    // A ramp at 37.3 counts per period, a jump, a reversal.
    let mut inputs = ramp(-1000, 37.3, 300);
    inputs.extend(ramp(50_000, -12.7, 300));
    let mut worst = 0.0f32;
    for (k, &m) in inputs.iter().enumerate() {
        let a = obs.update(m);
        let b = fixed.update(m);
        // Relative to the 37 300 counts/s the ramp moves at.
        worst = worst.max((a - b).abs() / 37_300.0);
        assert!(worst < 1e-4, "sample {k}: {a} vs {b}");
    }
    assert!(worst > 0.0, "the two forms are not the same arithmetic");
}

/// Exact at any uptime: the loop sees only differences of whole counts
/// (exact in `i64`) and a fraction that never grows, so the same motion
/// gives bit-identical speed estimates at any offset: at power-up, across
/// the `i32` boundary, after 7 days at 10 kHz of a 14-bit encoder at
/// 100 rev/s (16 384 · 100 · 604 800 = 9.9·10¹¹ counts), at ±2⁶². (At the
/// 7-day count an `f32` estimate would have an ulp of 65 536 counts.)
#[test]
fn observer_is_exact_at_any_uptime() {
    let seven_days = 16_384i64 * 100 * 604_800;
    let offsets = [
        0i64,
        i64::from(i32::MAX) - 20_000,
        seven_days,
        -seven_days,
        1 << 62,
        -(1 << 62),
    ];
    let reference: Vec<(u32, i64, u32)> = run_at(0);
    for &offset in &offsets[1..] {
        assert_eq!(run_at(offset), reference, "offset {offset}");
    }
    fn run_at(offset: i64) -> Vec<(u32, i64, u32)> {
        let mut obs = TrackingObserver::new(observer(300.0)).unwrap();
        // 163.84 counts per period (100 rev/s at 10 kHz is 163.84 too),
        // then a stop: 20 000 updates.
        let mut inputs = ramp(offset, 163.84, 10_000);
        let last = *inputs.last().unwrap();
        inputs.extend(std::iter::repeat_n(last, 10_000));
        inputs
            .iter()
            .map(|&m| {
                let v = obs.update(m);
                let (whole, fraction) = obs.position_parts().unwrap();
                assert!(fraction.abs() < 1.0, "fraction {fraction}");
                (v.to_bits(), whole - offset, fraction.to_bits())
            })
            .collect()
    }
}

#[test]
fn observer_extremes_do_not_break_it() {
    let mut obs = TrackingObserver::new(observer(300.0)).unwrap();
    // Counts and jumps beyond i32 and to the ends of i64 (saturation),
    // then back to small motion: no panic, and the loop recovers.
    let mut inputs: Vec<i64> = (0..50).map(|k| 5_000_000 + k * 100_000).collect();
    inputs.extend((0..50).map(|k| (1i64 << 40) + k * 1_000_000_000));
    inputs.extend((0..20).map(|k| i64::MAX - k));
    inputs.extend((0..20).map(|k| i64::MIN + k));
    for &m in &inputs {
        obs.update(m);
        let (_, fraction) = obs.position_parts().unwrap();
        assert!(fraction.abs() < 1.0);
    }
    obs.reset();
    for m in ramp(0, 3.0, 2000) {
        obs.update(m);
    }
    assert!((obs.rate() - 3000.0).abs() < 1.0, "{}", obs.rate());
    // The estimate after an update is the prediction for the next sample:
    // the last count (1999 · 3) plus one period's motion.
    assert_eq!(obs.position_rounded(), Some(6000));
}
