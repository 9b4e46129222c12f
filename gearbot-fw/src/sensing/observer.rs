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
    /// Sample period, s (> 0).
    pub period: f32,
}

/// An [`ObserverConfig`] that would not give a stable loop.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ObserverConfigError;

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
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct TrackingObserver {
    position: Option<I48F16>,
    velocity: f32,
    kp: f32,
    ki: f32,
    period: f32,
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
            kp: 2.0 * z * w,
            ki: w * w,
            period: t,
        })
    }

    /// Feeds a measured position (counts); returns the speed estimate,
    /// counts/s. The first sample initializes the estimate.
    pub fn update(&mut self, measured: i64) -> f32 {
        let m = I48F16::saturating_from_num(measured);
        let Some(p) = self.position else {
            self.position = Some(m);
            self.velocity = 0.0;
            return 0.0;
        };
        let e: f32 = m.saturating_sub(p).saturating_to_num();
        self.velocity += self.ki * e * self.period;
        let step = (self.velocity + self.kp * e) * self.period;
        self.position = Some(p.saturating_add(I48F16::saturating_from_num(step)));
        self.velocity
    }

    /// Advances the estimate one period without a measurement (coasting at
    /// the estimated speed).
    pub fn predict(&mut self) {
        if let Some(p) = self.position {
            let step = self.velocity * self.period;
            self.position = Some(p.saturating_add(I48F16::saturating_from_num(step)));
        }
    }

    /// The speed estimate, counts/s.
    pub fn velocity(&self) -> f32 {
        self.velocity
    }

    /// The position estimate, counts (`None` before the first sample).
    pub fn position(&self) -> Option<I48F16> {
        self.position
    }

    /// Forgets the state (the next sample re-initializes it).
    pub fn reset(&mut self) {
        self.position = None;
        self.velocity = 0.0;
    }
}
