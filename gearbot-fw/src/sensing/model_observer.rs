//! A model-based state observer per joint: the acceleration the firmware's
//! model predicts for the torque it commands, corrected by a quantized
//! encoder.
//!
//! See [`ModelObserver`] for the equations, the quantized measurement and
//! the tuning.

use crate::hal::JointState;
use gearbot_core::{Data, Model};

/// One joint's observer settings.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ModelObserverConfig {
    /// Observer bandwidth `ω_o`, rad/s (> 0): the three error poles sit at
    /// `e^{−ω_o T}`.
    pub bandwidth: f32,
    /// Half-width `h` of the measurement cell, rad (m), ≥ 0: half the
    /// encoder's count at the joint for a noiseless encoder
    /// ([`JointEncoderConfig::rad_per_count`](super::JointEncoderConfig::rad_per_count)` / 2`),
    /// 0 for a linear observer.
    pub dead_zone: f32,
}

/// Why a [`ModelObserverConfig`] was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum ModelObserverConfigError {
    /// The bandwidth of this joint is not finite and > 0.
    Bandwidth {
        /// Joint index (0 for a lone observer).
        joint: u8,
    },
    /// The dead zone of this joint is not finite and ≥ 0.
    DeadZone {
        /// Joint index (0 for a lone observer).
        joint: u8,
    },
    /// The period is not finite and > 0.
    Period,
    /// [`StateEstimator::Model`] for a controller built without room for
    /// model observers ([`NoModelObservers`]).
    NotStored,
}

impl core::fmt::Display for ModelObserverConfigError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Bandwidth { joint } => {
                write!(
                    f,
                    "joint {joint}: observer bandwidth must be finite and > 0"
                )
            }
            Self::DeadZone { joint } => {
                write!(
                    f,
                    "joint {joint}: observer dead zone must be finite and >= 0"
                )
            }
            Self::Period => write!(f, "observer period must be finite and > 0"),
            Self::NotStored => write!(
                f,
                "model observers requested from a controller built without them (NoModelObservers)"
            ),
        }
    }
}
impl core::error::Error for ModelObserverConfigError {}

impl ModelObserverConfigError {
    /// The same error, naming joint `j`.
    fn for_joint(self, j: usize) -> Self {
        let joint = j as u8;
        match self {
            Self::Bandwidth { .. } => Self::Bandwidth { joint },
            Self::DeadZone { .. } => Self::DeadZone { joint },
            other => other,
        }
    }
}

/// Observer bandwidth per control bandwidth in
/// [`ModelObserverConfig::recommended`].
pub const BANDWIDTH_RATIO: f32 = 1.0;
/// Largest `ω_o T` [`ModelObserverConfig::recommended`] gives (the poles
/// at `e^{−ω_o T}` stay well inside the unit circle, and the gains far
/// from the dead-beat design that would pass a count's noise straight on).
pub const MAX_BANDWIDTH_PERIOD: f32 = 0.3;

impl ModelObserverConfig {
    /// The documented default: `ω_o = min(BANDWIDTH_RATIO · ω_c,
    /// MAX_BANDWIDTH_PERIOD / T)` and `h` half a count.
    ///
    /// `rad_per_count` is one encoder count at the joint (`2π / (counts per
    /// motor turn × gear ratio)` for a motor-side encoder), `period` the
    /// control period `T` (s) and `control_bandwidth` the loop's `ω_c`
    /// (rad/s; `√kp` of computed torque).
    ///
    /// ```
    /// use gearbot_fw::sensing::ModelObserverConfig;
    /// // AS5047P (14 bit) through a 2:1 stage, 1 kHz, ω_c = 30 rad/s.
    /// let count = core::f32::consts::TAU / (16_384.0 * 2.0);
    /// let c = ModelObserverConfig::recommended(count, 1e-3, 30.0);
    /// assert_eq!(c.bandwidth, 30.0);
    /// assert!((c.dead_zone - 0.5 * count).abs() < 1e-9);
    /// ```
    pub fn recommended(rad_per_count: f32, period: f32, control_bandwidth: f32) -> Self {
        let limit = MAX_BANDWIDTH_PERIOD / period;
        let w = BANDWIDTH_RATIO * control_bandwidth;
        Self {
            bandwidth: if w < limit { w } else { limit },
            dead_zone: 0.5 * rad_per_count.abs(),
        }
    }
}

/// One joint's observer.
///
/// # The observer
///
/// Per joint, the state `x = (θ̂, ω̂, d̂)` — position (rad or m), speed and a
/// disturbance acceleration that collects whatever the model does not know
/// (an unmodelled payload, friction error, a drive's current limit). Over a
/// control period `T` the commanded torque is held, so with `a` the model's
/// acceleration for it (see [`ModelObservers`]):
///
/// ```text
/// predict   θ⁻ = θ̂ + ω̂ T + ½ (a + d̂) T²      ω⁻ = ω̂ + (a + d̂) T      d⁻ = d̂
/// innovate  ε  = θ_meas − θ⁻ ,  r = ε − clamp(ε, −h, h)
/// correct   θ̂ = θ⁻ + l₁ r      ω̂ = ω⁻ + l₂ r      d̂ = d⁻ + l₃ r_d
/// ```
///
/// with `r_d = r`, except at rest (`|ω̂| < h ω_o`, too slow to cross the
/// cell in one observer time constant), where `r_d = r − clamp(r, −h, h)`:
/// see *The hold* below.
///
/// the "current" form of a Luenberger observer on the double integrator
/// with a constant-disturbance state (a linear extended-state observer).
/// The gains put the three error poles at `z₀ = e^{−ω_o T}`:
///
/// ```text
/// l₁ = 1 − z₀³      l₂ = 3 (1 − z₀)² (1 + z₀) / (2T)      l₃ = (1 − z₀)³ / T²
/// ```
///
/// (for small `ω_o T`: `3ω_o T`, `3ω_o² T`, `ω_o³ T`, the continuous
/// `(s + ω_o)³` design). A constant disturbance is estimated without steady
/// error, so the speed estimate is unbiased under an unmodelled load.
///
/// # The quantized measurement
///
/// An encoder count does not say where the shaft is, only that it lies in
/// the count's cell, `θ_meas ± h` with `h` half the count at the joint. The
/// innovation `r` is therefore the distance from the prediction to that
/// cell, zero while the prediction lies inside it: the observer corrects
/// only what the measurement contradicts. Between counts the estimate moves
/// with the model (a sub-count position), so the control loop acts on a
/// smooth state instead of a staircase, and at rest nothing kicks the arm
/// when a count flips — the mechanism that keeps the hold free of limit
/// cycles (see `gearbot-fw/README.md`, *Control quality*). `h = 0` gives
/// the linear observer. The cell is centred on the count; an encoder that
/// truncates (the AS5047P's angle is floored to the count) leaves a
/// constant half-count offset, which homing absorbs.
///
/// # The hold
///
/// The disturbance state is an integral action. At rest a torque the model
/// expects to move the joint may not move the link at all: it is below one
/// PWM count, or it moves only the motor through the gear's play. The
/// prediction then leaves the cell by a little every period, and `l₃ r`
/// would wind `d̂` (and, with compensation, the torque) up until the motor
/// slams through the play and launches the link across a count — a hunting
/// limit cycle (the `gantry_backlash` scenario's rotary head: kicks of 4 %
/// of its peak torque). So at rest `d̂` integrates only a prediction more
/// than a further half count outside the cell, which a real load reaches
/// (it moves the joint), a sub-count mismatch does not. Moving, and at
/// `h = 0`, the observer is the linear one.
///
/// # Tuning
///
/// [`ModelObserverConfig::recommended`] derives `ω_o` and `h` from the
/// encoder's count at the joint, the control period and the control
/// bandwidth; the rule and its measured effect are in the README.
///
/// Cost: about 20 `f32` operations per joint and period, no division, no
/// branch but the dead zone's comparisons. Measured on the Cortex-M4F with
/// [`ModelObservers`]' share of a step: 131 instructions for 2 joints, 410
/// for 6 (`scripts/target.sh qemu`, `model_observer_step_*` in
/// `ci/expected/qemu-icount.txt`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModelObserver {
    /// The last measurement, rad; the estimate is `anchor + offset`, so that
    /// a sub-count offset keeps its resolution however far the joint is
    /// from zero.
    anchor: f32,
    offset: f32,
    velocity: f32,
    disturbance: f32,
    acceleration: f32,
    started: bool,
    l1: f32,
    l2: f32,
    l3: f32,
    period: f32,
    half_period_sq: f32,
    dead_zone: f32,
    /// `h ω_o`, rad/s (m/s): below it the joint is at rest for `d̂`.
    rest_speed: f32,
}

impl ModelObserver {
    /// Validates `config` for control period `period` (s).
    ///
    /// # Errors
    /// [`ModelObserverConfigError`] (with joint 0).
    pub fn new(config: ModelObserverConfig, period: f32) -> Result<Self, ModelObserverConfigError> {
        let ModelObserverConfig {
            bandwidth: w,
            dead_zone: h,
        } = config;
        if !(period.is_finite() && period > 0.0) {
            return Err(ModelObserverConfigError::Period);
        }
        if !(w.is_finite() && w > 0.0) {
            return Err(ModelObserverConfigError::Bandwidth { joint: 0 });
        }
        if !(h.is_finite() && h >= 0.0) {
            return Err(ModelObserverConfigError::DeadZone { joint: 0 });
        }
        Ok(Self::with_gains(config, period))
    }

    /// The observer for a validated configuration.
    fn with_gains(config: ModelObserverConfig, period: f32) -> Self {
        let ModelObserverConfig {
            bandwidth: w,
            dead_zone: h,
        } = config;
        let z = libm::expf(-w * period);
        let m = 1.0 - z;
        Self {
            anchor: 0.0,
            offset: 0.0,
            velocity: 0.0,
            disturbance: 0.0,
            acceleration: 0.0,
            started: false,
            l1: 1.0 - z * z * z,
            l2: 3.0 * m * m * (1.0 + z) / (2.0 * period),
            l3: m * m * m / (period * period),
            period,
            half_period_sq: 0.5 * period * period,
            dead_zone: h,
            rest_speed: h * w,
        }
    }

    /// The gains `(l₁, l₂, l₃)` (1, 1/s, 1/s²).
    pub fn gains(&self) -> (f32, f32, f32) {
        (self.l1, self.l2, self.l3)
    }

    /// Sets the model's acceleration `a` (rad/s², m/s²) for the torque
    /// commanded now and held over the coming period.
    #[inline]
    pub fn set_acceleration(&mut self, a: f32) {
        self.acceleration = a;
    }

    /// Advances one period and corrects with `measured` (rad, m); returns
    /// the estimate. The first call takes `measured` as the position, at
    /// rest.
    #[inline]
    pub fn update(&mut self, measured: f32) -> JointState {
        if !self.started {
            self.started = true;
            self.anchor = measured;
            self.offset = 0.0;
            self.velocity = 0.0;
            self.disturbance = 0.0;
            return self.state();
        }
        let (dp, dv) = self.advance();
        // ε = measured − (anchor + offset + dp), with the large parts
        // subtracted first (exactly, for nearby values).
        let eps = (measured - self.anchor) - (self.offset + dp);
        let h = self.dead_zone;
        // Distance from the prediction to the cell [measured ± h]; NaN
        // passes through (and is caught by the controller's checks).
        let r = if eps > h {
            eps - h
        } else if eps < -h {
            eps + h
        } else {
            eps * 0.0
        };
        self.anchor = measured;
        self.offset = self.l1 * r - eps;
        self.velocity += dv + self.l2 * r;
        // The disturbance's own innovation: at rest, only what lies more
        // than a further half count outside the cell (see "The hold").
        let slow = self.velocity.abs() < self.rest_speed;
        let rd = if !slow {
            r
        } else if r > h {
            r - h
        } else if r < -h {
            r + h
        } else {
            r * 0.0
        };
        self.disturbance += self.l3 * rd;
        self.state()
    }

    /// Advances one period without a measurement (a failed read); returns
    /// the predicted state.
    #[inline]
    pub fn coast(&mut self) -> JointState {
        if self.started {
            let (dp, dv) = self.advance();
            self.offset += dp;
            self.velocity += dv;
        }
        self.state()
    }

    /// Position and speed steps of the prediction over one period.
    #[inline(always)]
    fn advance(&self) -> (f32, f32) {
        let a = self.acceleration + self.disturbance;
        (
            self.velocity * self.period + a * self.half_period_sq,
            a * self.period,
        )
    }

    /// The estimate: position (rad, m) and speed (rad/s, m/s).
    #[inline]
    pub fn state(&self) -> JointState {
        JointState {
            position: self.anchor + self.offset,
            velocity: self.velocity,
        }
    }

    /// The disturbance acceleration estimate `d̂`, rad/s² (m/s²): the part
    /// of the measured motion the model did not predict.
    pub fn disturbance(&self) -> f32 {
        self.disturbance
    }

    /// Forgets the disturbance estimate (e.g. when torque comes back on
    /// after a period in which the model's prediction did not apply).
    pub fn clear_disturbance(&mut self) {
        self.disturbance = 0.0;
    }

    /// Forgets everything (the next measurement re-initializes it).
    pub fn reset(&mut self) {
        self.started = false;
        self.offset = 0.0;
        self.velocity = 0.0;
        self.disturbance = 0.0;
        self.acceleration = 0.0;
    }
}

/// Where the controller's joint state comes from.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum StateEstimator<const N: usize> {
    /// The sensors' own estimates as they are (for a
    /// [`JointEncoder`](super::JointEncoder): the count and its tracking
    /// loop, [`TrackingObserver`](super::TrackingObserver)).
    Sensor,
    /// A [`ModelObserver`] per joint on the sensors' positions, fed with
    /// the model's acceleration for the commanded torque.
    Model {
        /// Per joint.
        joints: [ModelObserverConfig; N],
        /// Computed torque only: subtract the disturbance estimate from the
        /// commanded acceleration, `qdd_cmd −= d̂`, so that an unmodelled
        /// load is rejected as by integral action (without its windup: `d̂`
        /// estimates a physical acceleration, and a clamped torque is part of
        /// the prediction).
        compensate_disturbance: bool,
    },
}

impl<const N: usize> StateEstimator<N> {
    /// [`StateEstimator::Model`] with [`ModelObserverConfig::recommended`]
    /// per joint and disturbance compensation on.
    pub fn recommended(rad_per_count: [f32; N], period: f32, control_bandwidth: f32) -> Self {
        Self::Model {
            joints: rad_per_count
                .map(|c| ModelObserverConfig::recommended(c, period, control_bandwidth)),
            compensate_disturbance: true,
        }
    }
}

/// The controller's bank of [`ModelObserver`]s and the model's acceleration
/// for the torque it commands.
///
/// The acceleration of joint `j` is `a_j = a0_j + (τ_j − τ0_j) / M_jj`: the
/// control law reports a point `(a0, τ0)` the model vouches for — in
/// computed torque the commanded acceleration and the inverse dynamics'
/// torque for it (exactly the forward dynamics of that torque, at no cost),
/// in PD laws zero acceleration at the gravity torque — and a torque the
/// controller then changes (a clamp to the limits, zero when the drives are
/// off) moves the prediction by the mass matrix's diagonal `M_jj`, taken at
/// `q = 0` when the bank is built. What this neglects (coupling through the
/// off-diagonal terms, `M(q)` away from zero in PD laws) the disturbance
/// state absorbs.
#[derive(Clone, Debug)]
pub struct ModelObservers<const N: usize> {
    joints: [ModelObserver; N],
    inverse_inertia: [f32; N],
    a0: [f32; N],
    tau0: [f32; N],
    compensate: bool,
}

impl<const N: usize> ModelObservers<N> {
    /// The bank for `estimator` (`None` for [`StateEstimator::Sensor`]);
    /// `data` is scratch for the mass matrix.
    ///
    /// # Errors
    /// [`ModelObserverConfigError`] naming the joint.
    pub fn new(
        estimator: &StateEstimator<N>,
        model: &Model<f32, N>,
        data: &mut Data<f32, N>,
        period: f32,
    ) -> Result<Option<Self>, ModelObserverConfigError> {
        let StateEstimator::Model {
            joints,
            compensate_disturbance,
        } = estimator
        else {
            return Ok(None);
        };
        for (j, c) in joints.iter().enumerate() {
            ModelObserver::new(*c, period).map_err(|e| e.for_joint(j))?;
        }
        let obs = joints.map(|c| ModelObserver::with_gains(c, period));
        let m = gearbot_core::algorithm::crba(model, data, &[0.0; N]);
        let mut inverse_inertia = [0.0f32; N];
        for (j, (inv, row)) in inverse_inertia.iter_mut().zip(m.iter()).enumerate() {
            let d = row.get(j).copied().unwrap_or(0.0);
            if d > 0.0 {
                *inv = 1.0 / d;
            }
        }
        Ok(Some(Self {
            joints: obs,
            inverse_inertia,
            a0: [0.0; N],
            tau0: [0.0; N],
            compensate: *compensate_disturbance,
        }))
    }

    /// Replaces the sensors' states by the estimates: joints with `fresh`
    /// set are corrected with their measured position, the others coast.
    #[inline]
    pub fn estimate(&mut self, states: &mut [JointState; N], fresh: &[bool; N]) {
        for ((o, s), f) in self.joints.iter_mut().zip(states.iter_mut()).zip(fresh) {
            *s = if *f { o.update(s.position) } else { o.coast() };
        }
    }

    /// Computed torque: `qdd −= d̂` when compensation is on.
    #[inline]
    pub fn compensate(&self, qdd: &mut [f32; N]) {
        if self.compensate {
            for (a, o) in qdd.iter_mut().zip(self.joints.iter()) {
                *a -= o.disturbance;
            }
        }
    }

    /// The control law's point `(a0, τ0)`: the model gives acceleration
    /// `a0` (rad/s²) for torque `τ0` (N·m) in the present state.
    #[inline]
    pub fn commanded(&mut self, a0: &[f32; N], tau0: &[f32; N]) {
        self.a0 = *a0;
        self.tau0 = *tau0;
    }

    /// The torque actually commanded for the coming period (after clamps;
    /// zero when the drives are off, `driven` false: the prediction is then
    /// zero acceleration and the disturbance state follows what happens).
    #[inline]
    pub fn applied(&mut self, tau: &[f32; N], driven: bool) {
        let base = self.a0.iter().zip(self.tau0.iter());
        let per_joint = tau.iter().zip(self.inverse_inertia.iter());
        for (o, ((a0, t0), (t, inv_m))) in self.joints.iter_mut().zip(base.zip(per_joint)) {
            o.set_acceleration(if driven { a0 + (t - t0) * inv_m } else { 0.0 });
        }
        if !driven {
            self.a0 = [0.0; N];
            self.tau0 = [0.0; N];
        }
    }

    /// Forgets the disturbance estimates (when tracking starts again).
    pub fn clear_disturbance(&mut self) {
        for o in self.joints.iter_mut() {
            o.clear_disturbance();
        }
    }

    /// The observers.
    pub fn joints(&self) -> &[ModelObserver; N] {
        &self.joints
    }
}

/// Where a [`Controller`](crate::Controller) keeps its model observers
/// (its last type parameter): `Option<ModelObservers<N>>`, the default,
/// lets the [`StateEstimator`] be chosen at run time and reserves the bank
/// (`size_of::<Option<ModelObservers<N>>>()`: 124 bytes for 2 joints, 364
/// for 6 on the Cortex-M4F) even for [`StateEstimator::Sensor`];
/// [`NoModelObservers`] takes no RAM and refuses [`StateEstimator::Model`].
pub trait ObserverStorage<const N: usize>: Sized {
    /// The storage for `estimator` (`data` is scratch for the mass matrix).
    ///
    /// # Errors
    /// [`ModelObserverConfigError`] naming the joint, or
    /// [`ModelObserverConfigError::NotStored`].
    fn build(
        estimator: &StateEstimator<N>,
        model: &Model<f32, N>,
        data: &mut Data<f32, N>,
        period: f32,
    ) -> Result<Self, ModelObserverConfigError>;
    /// The bank, if there is one.
    fn get(&self) -> Option<&ModelObservers<N>>;
    /// The bank, if there is one, mutably.
    fn get_mut(&mut self) -> Option<&mut ModelObservers<N>>;
}

impl<const N: usize> ObserverStorage<N> for Option<ModelObservers<N>> {
    fn build(
        estimator: &StateEstimator<N>,
        model: &Model<f32, N>,
        data: &mut Data<f32, N>,
        period: f32,
    ) -> Result<Self, ModelObserverConfigError> {
        ModelObservers::new(estimator, model, data, period)
    }
    #[inline(always)]
    fn get(&self) -> Option<&ModelObservers<N>> {
        self.as_ref()
    }
    #[inline(always)]
    fn get_mut(&mut self) -> Option<&mut ModelObservers<N>> {
        self.as_mut()
    }
}

/// No model observers: zero bytes in the controller; a controller of this
/// storage (`Controller<N, Q, L, NoModelObservers>`) accepts
/// [`StateEstimator::Sensor`] only.
///
/// ```
/// use gearbot_fw::sensing::NoModelObservers;
/// use gearbot_fw::{Controller, ControllerConfig};
/// let model = gearbot_fw::gearbot_core::presets::planar_2r::<f32>(3).unwrap();
/// let config = ControllerConfig::computed_torque(model, 1e-3, 30.0);
/// let lean = Controller::<2, 8, 4, NoModelObservers>::new(config.clone()).unwrap();
/// assert!(core::mem::size_of_val(&lean) < core::mem::size_of::<Controller<2>>());
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct NoModelObservers;

impl<const N: usize> ObserverStorage<N> for NoModelObservers {
    fn build(
        estimator: &StateEstimator<N>,
        _model: &Model<f32, N>,
        _data: &mut Data<f32, N>,
        _period: f32,
    ) -> Result<Self, ModelObserverConfigError> {
        match estimator {
            StateEstimator::Sensor => Ok(Self),
            StateEstimator::Model { .. } => Err(ModelObserverConfigError::NotStored),
        }
    }
    #[inline(always)]
    fn get(&self) -> Option<&ModelObservers<N>> {
        None
    }
    #[inline(always)]
    fn get_mut(&mut self) -> Option<&mut ModelObservers<N>> {
        None
    }
}
