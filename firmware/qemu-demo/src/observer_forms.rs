//! Candidate number formats for the speed observer's position estimate,
//! counted side by side with gearbot-fw's [`TrackingObserver`] (`i64`
//! whole counts and an `f32` fraction) on the same loop, so the choice is
//! measured, not assumed (`@icount ... part observer_*`).
//!
//! The loop is the same in each: `e = θ_meas − θ̂`, `ω̂ += k_i e T`,
//! `θ̂ += (ω̂ + k_p e) T`. What differs is how `θ̂` is held:
//!
//! - [`I48F16Counts`]: `I48F16` (an `i64` with 16 fraction bits), with the
//!   32-bit fast paths gearbot-fw used before: exact over 2⁴⁷ counts, the
//!   step truncated to 2⁻¹⁶ counts, saturating `i64` arithmetic.
//! - [`F32Counts`]: one `f32`. Cheapest, but not exact: its resolution is
//!   one count at 2²⁴ counts (1 024 turns of a 14-bit encoder, minutes of a
//!   spindle at 100 rev/s), after which the error `e` is quantized to whole
//!   counts and the speed estimate steps.
//! - [`I32F32Counts`]: an `i64` with 32 fraction bits. Exact over 2³¹
//!   counts; the `i64 ↔ f32` conversions are library calls on the M4F.
//! - [`WrappingCountsF32Fraction`]: `i32` whole counts (wrapping) and an
//!   `f32` fraction in `[-½, ½]`. Exact for any uptime: the difference
//!   `θ_meas − θ̂` is taken modulo 2³² (right while the true error is below
//!   2³¹ counts) and the fraction never grows, so its resolution (2⁻²⁵
//!   counts) never degrades.
//!
//! [`TrackingObserver`]: gearbot_fw::sensing::TrackingObserver

/// The loop gains shared by the candidates.
#[derive(Clone, Copy)]
pub struct Gains {
    /// `2 ζ ω_n`, 1/s.
    pub kp: f32,
    /// `ω_n²`, 1/s².
    pub ki: f32,
    /// Sample period, s.
    pub period: f32,
}

/// `θ̂` as `I48F16` counts (raw `i64` bits, 16 fraction bits), as
/// gearbot-fw's observer held it before.
pub struct I48F16Counts {
    g: Gains,
    position: i64,
    velocity: f32,
}

impl I48F16Counts {
    /// At rest at `counts`.
    pub fn new(g: Gains, counts: i32) -> Self {
        Self {
            g,
            position: i64::from(counts) << 16,
            velocity: 0.0,
        }
    }
    /// One update; returns the rate output, counts/s.
    #[inline(never)]
    pub fn update(&mut self, measured: i64) -> f32 {
        let m = match i32::try_from(measured) {
            Ok(c) => i64::from(c) << 16,
            Err(_) => wide_counts(measured),
        };
        let d = m.saturating_sub(self.position);
        let e = match i32::try_from(d) {
            Ok(b) => b as f32 * (1.0 / 65_536.0),
            Err(_) => wide_to_f32(d),
        };
        self.velocity += self.g.ki * e * self.g.period;
        let rate = self.velocity + self.g.kp * e;
        let s = rate * self.g.period * 65_536.0;
        let step = if s.abs() < 2_147_483_648.0 {
            i64::from(s as i32)
        } else {
            wide_step(s)
        };
        self.position = self.position.saturating_add(step);
        rate
    }
}

// The wide routes out of line and cold, as gearbot-fw had them.
#[cold]
#[inline(never)]
fn wide_counts(c: i64) -> i64 {
    c.saturating_mul(1 << 16)
}
#[cold]
#[inline(never)]
fn wide_to_f32(d: i64) -> f32 {
    d as f32 * (1.0 / 65_536.0)
}
#[cold]
#[inline(never)]
fn wide_step(s: f32) -> i64 {
    s as i64
}

/// gearbot-fw's [`TrackingObserver::update`](gearbot_fw::sensing::TrackingObserver::update)
/// behind a call, as the candidates are.
#[inline(never)]
pub fn tracking_update(o: &mut gearbot_fw::sensing::TrackingObserver, measured: i64) -> f32 {
    o.update(measured)
}

/// `θ̂` as one `f32`, counts.
pub struct F32Counts {
    g: Gains,
    position: f32,
    velocity: f32,
}

impl F32Counts {
    /// At rest at `counts`.
    pub fn new(g: Gains, counts: i32) -> Self {
        Self {
            g,
            position: counts as f32,
            velocity: 0.0,
        }
    }
    /// One update; returns the rate output, counts/s.
    #[inline(never)]
    pub fn update(&mut self, measured: i32) -> f32 {
        let e = measured as f32 - self.position;
        self.velocity += self.g.ki * e * self.g.period;
        let rate = self.velocity + self.g.kp * e;
        self.position += rate * self.g.period;
        rate
    }
}

/// `θ̂` as `i64` with 32 fraction bits (I32F32), counts.
pub struct I32F32Counts {
    g: Gains,
    position: i64,
    velocity: f32,
}

impl I32F32Counts {
    /// At rest at `counts`.
    pub fn new(g: Gains, counts: i32) -> Self {
        Self {
            g,
            position: i64::from(counts) << 32,
            velocity: 0.0,
        }
    }
    /// One update; returns the rate output, counts/s.
    #[inline(never)]
    pub fn update(&mut self, measured: i32) -> f32 {
        let diff = (i64::from(measured) << 32).wrapping_sub(self.position);
        let e = diff as f32 * (1.0 / 4_294_967_296.0);
        self.velocity += self.g.ki * e * self.g.period;
        let rate = self.velocity + self.g.kp * e;
        let step = (rate * self.g.period * 4_294_967_296.0) as i64;
        self.position = self.position.wrapping_add(step);
        rate
    }
}

/// `θ̂` as wrapping `i32` whole counts plus an `f32` fraction in `[-½, ½]`.
pub struct WrappingCountsF32Fraction {
    g: Gains,
    whole: i32,
    fraction: f32,
    velocity: f32,
}

impl WrappingCountsF32Fraction {
    /// At rest at `counts`.
    pub fn new(g: Gains, counts: i32) -> Self {
        Self {
            g,
            whole: counts,
            fraction: 0.0,
            velocity: 0.0,
        }
    }
    /// One update; returns the rate output, counts/s.
    #[inline(never)]
    pub fn update(&mut self, measured: i32) -> f32 {
        let e = measured.wrapping_sub(self.whole) as f32 - self.fraction;
        self.velocity += self.g.ki * e * self.g.period;
        let rate = self.velocity + self.g.kp * e;
        let f = self.fraction + rate * self.g.period;
        // Whole counts out of the fraction (`f32 → i32` rounds toward zero;
        // the fraction stays within (-1, 1), well inside its exact range).
        let k = f as i32;
        self.whole = self.whole.wrapping_add(k);
        self.fraction = f - k as f32;
        rate
    }
}
