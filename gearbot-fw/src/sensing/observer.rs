//! Speed estimation: a second-order tracking loop (the "PLL" observer of
//! resolver-to-digital converters) on an integer position.

use fixed::types::I48F16;

/// Tracking-loop settings.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ObserverConfig {
    /// Natural frequency `ω_n` of the loop, rad/s (> 0, and
    /// `ω_n · period < 0.8` for the discrete loop to be stable).
    pub bandwidth: f32,
    /// Damping ratio `ζ` (> 0; 1 is critically damped).
    pub damping: f32,
    /// Sample period, s (> 0): the controller's period, since the sensor
    /// is read once per step ([`JointEncoderConfig::from_controller`](super::JointEncoderConfig::from_controller)
    /// takes it from the controller's configuration).
    pub period: f32,
    /// Which speed estimate [`TrackingObserver::update`] returns.
    pub output: SpeedOutput,
}

/// The two speed estimates of the tracking loop.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum SpeedOutput {
    /// The rate of the position estimate, `ω̂ + 2ζω_n e`:
    /// `s (2ζω_n s + ω_n²) / (s² + 2ζω_n s + ω_n²)` times the position, no
    /// lag at constant acceleration; high-frequency noise gain `2ζω_n`
    /// (counts/s per count of quantization). The choice for computed torque:
    /// the closed-loop test tracks 7× better with it than with
    /// [`Integrator`](Self::Integrator) at the same bandwidth.
    Rate,
    /// The integrator state `ω̂`: `s ω_n² / (s² + 2ζω_n s + ω_n²)` times
    /// the position, smoother (second-order roll-off) but lagging by
    /// `2ζ a / ω_n` at constant acceleration `a`.
    Integrator,
}

/// An [`ObserverConfig`] that would not give a stable loop.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ObserverConfigError;

impl core::fmt::Display for ObserverConfigError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(
            "speed observer: bandwidth, damping and period must be finite and > 0, and the loop stable (2 damping bandwidth period < 2 and 4 - 4 damping bandwidth period - (bandwidth period)^2 > 0): lower the bandwidth or raise the rate",
        )
    }
}
impl core::error::Error for ObserverConfigError {}

/// The tracking loop
///
/// ```text
/// e  = θ_meas − θ̂            (integer counts, exact)
/// ω̂ += ω_n² e T
/// θ̂ += (ω̂ + 2 ζ ω_n e) T
/// ```
///
/// i.e. `θ̂/θ = (2ζω_n s + ω_n²) / (s² + 2ζω_n s + ω_n²)`: a type-2 loop,
/// no steady position error on a ramp, speed lag `2ζ a / ω_n` at a
/// constant acceleration `a`. Discrete stability (forward Euler) needs
/// `ω_n T < 0.83` for `ζ = 1`.
///
/// The estimate `θ̂` is held as whole counts (`i64`) plus an `f32` fraction
/// in `(−1, 1)`: the error `θ_meas − θ̂` is an integer difference (exact)
/// minus the fraction, so the loop does the same arithmetic however far the
/// shaft has turned — after 7 days at 10 kHz of a 14-bit encoder at
/// 100 rev/s (9.9·10¹¹ counts) exactly as at power-up (`tests/sensing.rs`,
/// `observer_is_exact_at_any_uptime`), and the fraction's resolution
/// (2⁻²⁴ counts or finer) never degrades because the fraction never grows.
/// It replaces an `I48F16` estimate (2⁻¹⁶ counts, truncated each step).
/// One update on the Cortex-M4F (`observer_*_update` in
/// `ci/expected/qemu-icount.txt`, each behind a call): this form 54
/// instructions, the `I48F16` one with its 32-bit fast paths 65; of the
/// forms counted beside them, a plain `f32` (24) is not exact past 2²⁴
/// counts, `I32F32` without fast paths (123) pays `i64 ↔ f32` library
/// calls, and `i32` wrapping counts with a fraction (31) would need the
/// `i64` count rebuilt elsewhere for the unwrap after a gap.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackingObserver {
    /// Whole counts of `θ̂`.
    whole: i64,
    /// A first sample has set the estimate.
    started: bool,
    /// `θ̂ −` whole counts, counts, in `(−1, 1)`.
    fraction: f32,
    velocity: f32,
    rate: f32,
    kp: f32,
    ki: f32,
    period: f32,
    output: SpeedOutput,
}

impl TrackingObserver {
    /// Validates `config`.
    ///
    /// # Errors
    /// A non-finite or non-positive field, or a loop that violates the
    /// discrete (Jury) stability conditions `ζ ω_n T < 1` and
    /// `4 − 4 ζ ω_n T − (ω_n T)² > 0`.
    pub fn new(config: ObserverConfig) -> Result<Self, ObserverConfigError> {
        let ObserverConfig {
            bandwidth: w,
            damping: z,
            period: t,
            output,
        } = config;
        let ok = |x: f32| x.is_finite() && x > 0.0;
        if !(ok(w) && ok(z) && ok(t)) {
            return Err(ObserverConfigError);
        }
        // Jury: 0 < a < 2 and 4 − 2a − b > 0 with a = 2ζωT, b = (ωT)².
        let (a, b) = (2.0 * z * w * t, w * t * w * t);
        if !(a < 2.0 && 4.0 - 2.0 * a - b > 0.0) {
            return Err(ObserverConfigError);
        }
        Ok(Self {
            whole: 0,
            started: false,
            fraction: 0.0,
            velocity: 0.0,
            rate: 0.0,
            kp: 2.0 * z * w,
            ki: w * w,
            period: t,
            output,
        })
    }

    /// Feeds a measured position (counts); returns the speed estimate chosen
    /// by [`ObserverConfig::output`], counts/s. The first sample initializes
    /// the estimate.
    ///
    /// Cost: 32-bit arithmetic on the hot path: the whole-count difference
    /// is converted with one `i32 → f32` conversion while it is below 2³¹
    /// counts, and the position step split into whole counts with one
    /// `f32 → i32` while it is below 2³¹ counts per period; beyond either,
    /// a cold route with the `i64` conversions.
    #[inline]
    pub fn update(&mut self, measured: i64) -> f32 {
        if !self.started {
            self.started = true;
            self.whole = measured;
            self.fraction = 0.0;
            self.velocity = 0.0;
            self.rate = 0.0;
            return 0.0;
        }
        // Wrapping: exact for any difference below 2⁶³ counts.
        let e = counts_to_f32(measured.wrapping_sub(self.whole)) - self.fraction;
        self.velocity += self.ki * e * self.period;
        let rate = self.velocity + self.kp * e;
        self.advance(rate * self.period);
        self.rate = rate;
        match self.output {
            SpeedOutput::Rate => rate,
            SpeedOutput::Integrator => self.velocity,
        }
    }

    /// Advances the estimate one period without a measurement (coasting at
    /// the estimated speed); returns the speed estimate, counts/s.
    pub fn predict(&mut self) -> f32 {
        self.rate = self.velocity;
        if self.started {
            self.advance(self.velocity * self.period);
        }
        self.velocity
    }

    /// `θ̂ += step` (counts): the whole counts of `fraction + step` move
    /// into `whole`. `f − trunc(f)` is exact in floating point, so the
    /// split loses nothing.
    #[inline(always)]
    fn advance(&mut self, step: f32) {
        let f = self.fraction + step;
        // |f| < 2³¹ (the bits of 2³¹ are 0x4F00_0000; NaN's exceed them):
        // below it `f as i32` is exact truncation.
        if f.to_bits() & 0x7FFF_FFFF < 0x4F00_0000 {
            let k = f as i32;
            // Wrapping: 2⁶³ counts are 5.6·10¹⁴ turns of a 14-bit encoder.
            self.whole = self.whole.wrapping_add(i64::from(k));
            self.fraction = f - k as f32;
        } else {
            self.advance_wide(f);
        }
    }

    /// [`advance`](Self::advance) for a step of 2³¹ counts or more, ±∞ or
    /// NaN (the position does not move on NaN; the fraction restarts at 0
    /// whenever what is left is not a fraction).
    #[cold]
    #[inline(never)]
    fn advance_wide(&mut self, f: f32) {
        // Saturating (NaN → 0); above 2²⁴ an f32 has no fraction bits.
        let k = f as i64;
        self.whole = self.whole.saturating_add(k);
        let rest = f - k as f32;
        self.fraction = if rest.abs() < 1.0 { rest } else { 0.0 };
    }

    /// The integrator speed estimate `ω̂`, counts/s.
    pub fn velocity(&self) -> f32 {
        self.velocity
    }

    /// The rate of the position estimate `ω̂ + 2ζω_n e` at the last update,
    /// counts/s.
    pub fn rate(&self) -> f32 {
        self.rate
    }

    /// The position estimate, counts, as `I48F16` (`None` before the first
    /// sample; saturated beyond ±2⁴⁷ counts).
    pub fn position(&self) -> Option<I48F16> {
        let whole = self.whole_counts()?;
        let fraction = (self.fraction * 65_536.0) as i64;
        Some(I48F16::from_bits(
            whole.saturating_mul(1 << 16).saturating_add(fraction),
        ))
    }

    /// The position estimate rounded to whole counts (half up; `None`
    /// before the first sample).
    pub fn position_rounded(&self) -> Option<i64> {
        let whole = self.whole_counts()?;
        Some(if self.fraction >= 0.5 {
            whole.saturating_add(1)
        } else if self.fraction < -0.5 {
            whole.saturating_sub(1)
        } else {
            whole
        })
    }

    /// The position estimate as whole counts and the fraction in `(−1, 1)`
    /// left over (`None` before the first sample).
    pub fn position_parts(&self) -> Option<(i64, f32)> {
        Some((self.whole_counts()?, self.fraction))
    }

    fn whole_counts(&self) -> Option<i64> {
        self.started.then_some(self.whole)
    }

    /// Forgets the state (the next sample re-initializes it).
    pub fn reset(&mut self) {
        self.started = false;
        self.whole = 0;
        self.fraction = 0.0;
        self.velocity = 0.0;
        self.rate = 0.0;
    }
}

/// `d as f32`: one `i32 → f32` conversion (round to nearest) while `d` fits
/// in `i32`; the same value as the `i64` conversion, which is a library
/// call on the Cortex-M.
#[inline(always)]
fn counts_to_f32(d: i64) -> f32 {
    match i32::try_from(d) {
        Ok(d) => d as f32,
        Err(_) => counts_to_f32_wide(d),
    }
}

// The wide route is out of line and cold, so that the compiler does not
// evaluate it speculatively next to the fast one.
#[cold]
#[inline(never)]
fn counts_to_f32_wide(d: i64) -> f32 {
    d as f32
}
