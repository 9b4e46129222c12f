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
/// constant acceleration `a`. The estimate `θ̂` is fixed point (`I48F16`
/// counts), so the error is computed exactly however far the shaft has
/// turned; only the small error is converted to `f32`. Discrete stability
/// (forward Euler) needs `ω_n T < 0.83` for `ζ = 1`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackingObserver {
    position: Option<I48F16>,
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
            position: None,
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
    /// Cost: 32-bit arithmetic on the hot path. The `I48F16` difference
    /// `θ_meas − θ̂` is converted with one `i32 → f32` conversion while it is
    /// below 2¹⁵ counts, and the position step with one `f32 → i32` while it
    /// is below 2¹⁵ counts per period (the tracking error and motion of any
    /// sane loop); beyond that, the same saturating `i64` route as before, so
    /// the result is identical over the whole range.
    #[inline]
    pub fn update(&mut self, measured: i64) -> f32 {
        let m = counts_to_fixed(measured);
        let Some(p) = self.position else {
            self.position = Some(m);
            self.velocity = 0.0;
            self.rate = 0.0;
            return 0.0;
        };
        let e = fixed_to_f32(m.saturating_sub(p));
        self.velocity += self.ki * e * self.period;
        let rate = self.velocity + self.kp * e;
        self.position = Some(p.saturating_add(counts_fixed(rate * self.period)));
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
        if let Some(p) = self.position {
            let step = self.velocity * self.period;
            self.position = Some(p.saturating_add(counts_fixed(step)));
        }
        self.velocity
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

    /// The position estimate, counts (`None` before the first sample).
    pub fn position(&self) -> Option<I48F16> {
        self.position
    }

    /// Forgets the state (the next sample re-initializes it).
    pub fn reset(&mut self) {
        self.position = None;
        self.velocity = 0.0;
        self.rate = 0.0;
    }
}

/// `x` counts as `I48F16` without a panic path: `fixed`'s float conversions
/// panic on NaN, while `f32 as i64` saturates (NaN → 0). Below 2¹⁵ counts the
/// `f32 → i32` conversion gives the same bits in one instruction.
#[inline]
fn counts_fixed(x: f32) -> I48F16 {
    let s = x * 65_536.0;
    // 2³¹: below it `s as i32` is exact truncation, the same as `s as i64`.
    if s.abs() < 2_147_483_648.0 {
        I48F16::from_bits(i64::from(s as i32))
    } else {
        counts_fixed_wide(s)
    }
}

// The wide routes are out of line and cold, so that the compiler does not
// evaluate them speculatively next to the fast ones (`i64 ↔ f32` are
// library calls on the Cortex-M).
#[cold]
#[inline(never)]
fn counts_fixed_wide(s: f32) -> I48F16 {
    I48F16::from_bits(s as i64)
}

/// `I48F16::saturating_from_num(counts)`: a shift while `counts` fits in
/// `i32` (2³¹ counts, 1.3·10⁵ turns of a 14-bit encoder).
#[inline]
fn counts_to_fixed(counts: i64) -> I48F16 {
    match i32::try_from(counts) {
        Ok(c) => I48F16::from_bits(i64::from(c) << 16),
        Err(_) => counts_to_fixed_wide(counts),
    }
}

#[cold]
#[inline(never)]
fn counts_to_fixed_wide(counts: i64) -> I48F16 {
    I48F16::saturating_from_num(counts)
}

/// `x.saturating_to_num::<f32>()`: one `i32 → f32` conversion (round to
/// nearest, exact scaling by 2⁻¹⁶) while the bits fit in `i32`, i.e. below
/// 2¹⁵ counts.
#[inline]
fn fixed_to_f32(x: I48F16) -> f32 {
    match i32::try_from(x.to_bits()) {
        Ok(b) => b as f32 * (1.0 / 65_536.0),
        Err(_) => fixed_to_f32_wide(x),
    }
}

#[cold]
#[inline(never)]
fn fixed_to_f32_wide(x: I48F16) -> f32 {
    x.saturating_to_num()
}
