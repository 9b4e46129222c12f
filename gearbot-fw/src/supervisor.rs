//! The safety supervisor: fault detection with debouncing, latching, and
//! the reaction each fault calls for.
//!
//! Every check runs once per control step, on what that step measured and
//! computed. A condition must hold for a configured number of consecutive
//! steps before it *trips*; a tripped fault is *latched* (it stays in
//! [`Supervisor::faults`] after the condition clears) until an explicit
//! [`Controller::reset`](crate::control::Controller::reset), which is
//! refused while any condition is still present.
//!
//! | fault | condition | trips after (`T` = control period) | reaction |
//! |---|---|---|---|
//! | [`Sensor`](FaultKind::Sensor) | a joint's sensor read fails (bus, stuck bus, parity, error flag, DIAAGC, stale) | `sensor_failures` consecutive failures, i.e. `sensor_failures · T`; a single bad frame is bridged by the observer | torque off (no position to stop with) |
//! | [`Sensor`](FaultKind::Sensor), kind [`Stale`](SensorErrorKind::Stale) | while tracking, the position bit-identical for `stale_reads` reads although the reference speed moves the sensor ≥ 2 counts per period | `(stale_reads + sensor_failures − 1) · T` from the first frozen read: 5 ms at 1 kHz with the defaults (`tests/safety.rs`), against 50 ms plus the time to build 0.1 rad of error for the following-error check | torque off |
//! | [`NonFinite`](FaultKind::NonFinite) | NaN/∞ in a measured state, the reference or a computed torque | the same step | torque off |
//! | [`PositionLimit`](FaultKind::PositionLimit) | `q` outside `position_limits`, or (while tracking) the braking point `q + qd·limit_samples·T + qd·|qd| / (2 a)` outside them (`a` = `stop_deceleration`) | `limit_samples · T` | `reactions.position_limit` (default controlled stop) |
//! | [`Overspeed`](FaultKind::Overspeed) | `|qd| > speed_limits` | `limit_samples · T` | `reactions.overspeed` (default controlled stop) |
//! | [`TorqueSaturation`](FaultKind::TorqueSaturation) | the command exceeded the joint torque limit (seen in the same step), or the drive reported current/voltage saturation (seen in the next step) | `⌈saturation_time / T⌉` saturated steps: `saturation_time` after the first clamped command, `saturation_time + T` after the first saturated drive report | `reactions.torque_saturation` (default controlled stop: torque off lets a fast arm coast) |
//! | [`FollowingError`](FaultKind::FollowingError) | `|q_ref − q| > following_error` | `⌈following_error_time / T⌉ · T` | `reactions.following_error` (default controlled stop) |
//! | [`SetpointTimeout`](FaultKind::SetpointTimeout) | streaming, and no new set-point | `⌈setpoint_timeout / T⌉ · T` after the last one (default 20 ms) | `reactions.setpoint_timeout` (default controlled stop) |
//! | [`DeadlineOverrun`](FaultKind::DeadlineOverrun) | the caller-measured step time exceeded `deadline_ticks` | `deadline_overruns` consecutive overruns | `reactions.deadline_overrun` (default controlled stop) |
//! | [`Actuator`](FaultKind::Actuator) | a drive returned an error (torque, brake, fault input) | the same step | torque off |
//! | [`DriverFault`](FaultKind::DriverFault) | a drive's gate-driver fault input is active ([`JointActuator::driver_fault`](crate::hal::JointActuator::driver_fault)) | the same step (the board's timer break input has cut the gates in hardware already) | torque off |
//! | [`Undervoltage`](FaultKind::Undervoltage) | the supply fed by [`Controller::set_supply_voltage`](crate::control::Controller::set_supply_voltage) below `supply_voltage.min`, NaN, or not fed this step (when `supply_voltage` is set) | `limit_samples · T` | torque off |
//! | [`Overvoltage`](FaultKind::Overvoltage) | the supply above `supply_voltage.max` (regeneration while braking) | `limit_samples · T` | torque off |
//!
//! Reactions: **torque off** engages every brake and then disables every
//! drive in the step that trips and every step after. **Controlled stop**
//! keeps the controller running, replaces the reference by a ramp that
//! starts at the *measured* position and speed and brings each joint to rest
//! at `a_j = min(stop_deceleration_j, ½ (τ_lim,j − |g_j(q)|) / M_jj(q))`
//! (rad/s², sized from the torque left after gravity at the state where the
//! stop starts), holds it for `stop_hold`, then engages the brakes and
//! removes torque; the stop lasts at most `max_j |qd_j| / a_j + stop_hold +
//! T`. A torque-off fault during a controlled stop cuts it short.
//!
//! The checks run in every state, so a fault can latch while disarmed (an
//! arm powered up outside its position range latches
//! [`PositionLimit`](FaultKind::PositionLimit) and can be reset only once it
//! is back inside). Following error and saturation are checked only while
//! the controller tracks a reference (running or stopping).

use crate::hal::SensorErrorKind;
use gearbot_core::model::Range;
use gearbot_core::Model;

/// The kinds of fault.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
#[repr(u8)]
pub enum FaultKind {
    /// Sensor read failures (encoder error, parity, error flag, stale).
    Sensor = 0,
    /// NaN or infinity in the state, reference or command.
    NonFinite = 1,
    /// Joint outside its position range.
    PositionLimit = 2,
    /// Joint faster than its speed limit.
    Overspeed = 3,
    /// Sustained torque (current/voltage) saturation.
    TorqueSaturation = 4,
    /// Sustained following (tracking) error.
    FollowingError = 5,
    /// Set-point stream stopped (watchdog).
    SetpointTimeout = 6,
    /// Control step overran its deadline.
    DeadlineOverrun = 7,
    /// A drive reported an error.
    Actuator = 8,
    /// A gate driver reported a fault on its fault input.
    DriverFault = 9,
    /// The supply voltage is below its range (or not fed).
    Undervoltage = 10,
    /// The supply voltage is above its range.
    Overvoltage = 11,
}

impl FaultKind {
    const fn bit(self) -> u16 {
        1 << (self as u8)
    }
}

/// A tripped fault: its kind and the joint concerned, if one.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Fault {
    /// What.
    pub kind: FaultKind,
    /// Which joint (0-based), for per-joint faults.
    pub joint: Option<u8>,
    /// For [`FaultKind::Sensor`], the kind of the last sensor error.
    pub sensor_error: Option<SensorErrorKind>,
}

/// A set of [`FaultKind`]s (a bit mask).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct FaultSet(pub u16);

impl FaultSet {
    /// No fault.
    pub const EMPTY: Self = Self(0);
    /// Whether `kind` is in the set.
    pub fn contains(self, kind: FaultKind) -> bool {
        self.0 & kind.bit() != 0
    }
    /// Adds `kind`.
    pub fn insert(&mut self, kind: FaultKind) {
        self.0 |= kind.bit();
    }
    /// The set is empty.
    pub fn is_empty(self) -> bool {
        self.0 == 0
    }
}

/// What the controller does when a fault trips.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Reaction {
    /// Decelerate every joint to rest at the configured deceleration, hold,
    /// then torque off.
    ControlledStop,
    /// Disable every drive at once.
    TorqueOff,
}

/// The reaction to each fault that has a choice (sensor, non-finite,
/// actuator, driver and supply faults are always [`Reaction::TorqueOff`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Reactions {
    /// Position limit.
    pub position_limit: Reaction,
    /// Overspeed.
    pub overspeed: Reaction,
    /// Sustained torque saturation.
    pub torque_saturation: Reaction,
    /// Following error.
    pub following_error: Reaction,
    /// Set-point timeout.
    pub setpoint_timeout: Reaction,
    /// Deadline overrun.
    pub deadline_overrun: Reaction,
}

impl Default for Reactions {
    fn default() -> Self {
        Self {
            position_limit: Reaction::ControlledStop,
            overspeed: Reaction::ControlledStop,
            torque_saturation: Reaction::ControlledStop,
            following_error: Reaction::ControlledStop,
            setpoint_timeout: Reaction::ControlledStop,
            deadline_overrun: Reaction::ControlledStop,
        }
    }
}

impl Reactions {
    /// The reaction to `kind`.
    pub fn of(&self, kind: FaultKind) -> Reaction {
        match kind {
            FaultKind::PositionLimit => self.position_limit,
            FaultKind::Overspeed => self.overspeed,
            FaultKind::TorqueSaturation => self.torque_saturation,
            FaultKind::FollowingError => self.following_error,
            FaultKind::SetpointTimeout => self.setpoint_timeout,
            FaultKind::DeadlineOverrun => self.deadline_overrun,
            FaultKind::Sensor
            | FaultKind::NonFinite
            | FaultKind::Actuator
            | FaultKind::DriverFault
            | FaultKind::Undervoltage
            | FaultKind::Overvoltage => Reaction::TorqueOff,
        }
    }
}

/// Supervisor limits and timings. Times in s, positions in rad (m), speeds
/// in rad/s (m/s). `None` disables a check.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SupervisorConfig<const N: usize> {
    /// Allowed position range per joint.
    pub position_limits: [Option<Range<f32>>; N],
    /// Speed bound per joint (> 0).
    pub speed_limits: [Option<f32>; N],
    /// Acceleration bound per joint, rad/s² (m/s²) (> 0): checked on every
    /// queued move's peak and every streamed set-point, not measured.
    pub acceleration_limits: [Option<f32>; N],
    /// Joint torque bound per joint, N·m (> 0): commands are clamped to it,
    /// and a clamped command counts as saturation.
    pub torque_limits: [Option<f32>; N],
    /// Consecutive samples beyond a position or speed limit before tripping (≥ 1).
    pub limit_samples: u16,
    /// Consecutive failed sensor reads before tripping (≥ 1).
    pub sensor_failures: u16,
    /// The frozen-reading check: while tracking, a joint whose reference
    /// speed would move its sensor by at least 2 counts per period
    /// (`|qd_ref| ≥ 2 · resolution / T`, the sensor's
    /// [`resolution`](crate::hal::JointSensor::resolution)) but whose
    /// position is bit-identical for this many reads in a row (≥ 1) reads as
    /// a failed read of kind [`SensorErrorKind::Stale`] from then on.
    /// `None` disables it.
    pub stale_reads: Option<u16>,
    /// Saturation must last this long to trip, s.
    pub saturation_time: Option<f32>,
    /// Following-error bound per joint (> 0).
    pub following_error: [Option<f32>; N],
    /// The following error must last this long to trip, s.
    pub following_error_time: f32,
    /// Longest gap between streamed set-points, s.
    pub setpoint_timeout: Option<f32>,
    /// Longest allowed step duration, in the caller's ticks.
    pub deadline_ticks: Option<u32>,
    /// Consecutive overruns before tripping (≥ 1).
    pub deadline_overruns: u16,
    /// Deceleration of a controlled stop per joint, rad/s² (> 0): the
    /// largest the stop uses (it is lowered to what the torque allows when
    /// the stop starts), and the one the braking-distance check assumes.
    pub stop_deceleration: [f32; N],
    /// Allowed bridge supply range, V; checked each step against the value
    /// fed by [`Controller::set_supply_voltage`](crate::control::Controller::set_supply_voltage).
    pub supply_voltage: Option<Range<f32>>,
    /// Time held at rest at the end of a controlled stop, s (≥ 0).
    pub stop_hold: f32,
    /// Reactions.
    pub reactions: Reactions,
}

/// A [`SupervisorConfig`] field that is NaN, negative or inverted; the
/// joint is given for per-joint fields.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum SupervisorConfigError {
    /// A position range with `min > max` or a NaN/∞ bound.
    PositionLimits(usize),
    /// A speed limit that is not finite and > 0.
    SpeedLimit(usize),
    /// A torque limit that is not finite and > 0.
    TorqueLimit(usize),
    /// A following-error bound that is not finite and > 0.
    FollowingError(usize),
    /// A stop deceleration that is not finite and > 0.
    StopDeceleration(usize),
    /// An acceleration limit that is not finite and > 0.
    AccelerationLimit(usize),
    /// A supply range with `min > max`, `min ≤ 0` or a NaN/∞ bound.
    SupplyVoltage,
    /// A time that is NaN, ∞ or negative (or zero where it must be
    /// positive): the field's name.
    Time(&'static str),
    /// A sample count of zero: the field's name.
    Count(&'static str),
}

impl core::fmt::Display for SupervisorConfigError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            SupervisorConfigError::PositionLimits(j) => write!(
                f,
                "supervisor: joint {j} position_limits need finite min <= max"
            ),
            SupervisorConfigError::SpeedLimit(j) => {
                write!(
                    f,
                    "supervisor: joint {j} speed limit must be finite and > 0"
                )
            }
            SupervisorConfigError::TorqueLimit(j) => {
                write!(
                    f,
                    "supervisor: joint {j} torque limit must be finite and > 0"
                )
            }
            SupervisorConfigError::FollowingError(j) => write!(
                f,
                "supervisor: joint {j} following_error must be finite and > 0"
            ),
            SupervisorConfigError::StopDeceleration(j) => write!(
                f,
                "supervisor: joint {j} stop_deceleration must be finite and > 0"
            ),
            SupervisorConfigError::AccelerationLimit(j) => write!(
                f,
                "supervisor: joint {j} acceleration limit must be finite and > 0"
            ),
            SupervisorConfigError::SupplyVoltage => {
                f.write_str("supervisor: the supply range needs finite 0 < min <= max volts")
            }
            SupervisorConfigError::Time("stop_hold") => {
                f.write_str("supervisor: stop_hold must be finite and >= 0 s")
            }
            SupervisorConfigError::Time(field) => {
                write!(f, "supervisor: {field} must be finite and > 0 s")
            }
            SupervisorConfigError::Count(field) => {
                write!(f, "supervisor: {field} must be at least 1")
            }
        }
    }
}
impl core::error::Error for SupervisorConfigError {}

impl<const N: usize> SupervisorConfig<N> {
    /// Limits from the model (position range, speed and torque bounds of
    /// [`Model::limits`]) and defaults: 3 samples for limits and sensors,
    /// 50 ms of saturation, following error 0.1 rad for 50 ms, set-point
    /// timeout 20 ms, no deadline, no acceleration or supply limit, stops
    /// held 50 ms at [`stop_deceleration_from_torque`] (10 rad/s² for a
    /// joint without a torque limit).
    pub fn from_model(model: &Model<f32, N>) -> Self {
        let l = model.limits();
        let torque_limits = core::array::from_fn(|j| l.get(j).and_then(|x| x.torque));
        Self {
            position_limits: core::array::from_fn(|j| l.get(j).and_then(|x| x.position)),
            speed_limits: core::array::from_fn(|j| l.get(j).and_then(|x| x.velocity)),
            acceleration_limits: [None; N],
            torque_limits,
            limit_samples: 3,
            sensor_failures: 3,
            stale_reads: Some(3),
            saturation_time: Some(0.05),
            following_error: [Some(0.1); N],
            following_error_time: 0.05,
            setpoint_timeout: Some(0.02),
            deadline_ticks: None,
            deadline_overruns: 3,
            stop_deceleration: stop_deceleration_from_torque(
                model,
                &mut gearbot_core::Data::new(),
                &torque_limits,
                &[0.0; N],
                10.0,
            ),
            supply_voltage: None,
            stop_hold: 0.05,
            reactions: Reactions::default(),
        }
    }

    /// Checks every field: `!(min <= max)` style, so NaN is an error, never
    /// "no limit".
    ///
    /// # Errors
    /// The first bad field.
    pub fn validate(&self) -> Result<(), SupervisorConfigError> {
        let pos = |x: f32| x.is_finite() && x > 0.0;
        for j in 0..N {
            if let Some(Some(r)) = self.position_limits.get(j) {
                if !(r.min.is_finite() && r.max.is_finite() && r.min <= r.max) {
                    return Err(SupervisorConfigError::PositionLimits(j));
                }
            }
            if let Some(Some(v)) = self.speed_limits.get(j) {
                if !pos(*v) {
                    return Err(SupervisorConfigError::SpeedLimit(j));
                }
            }
            if let Some(Some(v)) = self.torque_limits.get(j) {
                if !pos(*v) {
                    return Err(SupervisorConfigError::TorqueLimit(j));
                }
            }
            if let Some(Some(v)) = self.following_error.get(j) {
                if !pos(*v) {
                    return Err(SupervisorConfigError::FollowingError(j));
                }
            }
            if !self.stop_deceleration.get(j).is_some_and(|a| pos(*a)) {
                return Err(SupervisorConfigError::StopDeceleration(j));
            }
            if let Some(Some(v)) = self.acceleration_limits.get(j) {
                if !pos(*v) {
                    return Err(SupervisorConfigError::AccelerationLimit(j));
                }
            }
        }
        if let Some(r) = self.supply_voltage {
            if !(r.min.is_finite() && r.max.is_finite() && r.min > 0.0 && r.min <= r.max) {
                return Err(SupervisorConfigError::SupplyVoltage);
            }
        }
        let times = [
            ("saturation_time", self.saturation_time.is_none_or(pos)),
            ("setpoint_timeout", self.setpoint_timeout.is_none_or(pos)),
            ("following_error_time", pos(self.following_error_time)),
            (
                "stop_hold",
                self.stop_hold.is_finite() && self.stop_hold >= 0.0,
            ),
        ];
        if let Some((field, _)) = times.iter().find(|(_, ok)| !ok) {
            return Err(SupervisorConfigError::Time(field));
        }
        let counts = [
            ("limit_samples", self.limit_samples != 0),
            ("sensor_failures", self.sensor_failures != 0),
            ("deadline_overruns", self.deadline_overruns != 0),
            ("stale_reads", self.stale_reads != Some(0)),
        ];
        if let Some((field, _)) = counts.iter().find(|(_, ok)| !ok) {
            return Err(SupervisorConfigError::Count(field));
        }
        Ok(())
    }
}

/// The deceleration each joint's torque allows at `q`, rad/s²: `½ (τ_lim,j
/// − |g_j(q)|) / M_jj(q)` (half the torque left after holding against
/// gravity, on the joint's own inertia), or `fallback` for a joint without
/// a torque limit or with no torque left. An estimate (it ignores coupling
/// and Coriolis terms), so the factor ½.
pub fn stop_deceleration_from_torque<const N: usize>(
    model: &Model<f32, N>,
    data: &mut gearbot_core::Data<f32, N>,
    torque_limits: &[Option<f32>; N],
    q: &[f32; N],
    fallback: f32,
) -> [f32; N] {
    let g = *gearbot_core::algorithm::gravity_torques(model, data, q);
    let m = gearbot_core::algorithm::crba(model, data, q);
    core::array::from_fn(|j| {
        let tau = torque_limits.get(j).copied().flatten();
        let (Some(tau), Some(gj), Some(mjj)) = (tau, g.get(j), m.get(j).and_then(|r| r.get(j)))
        else {
            return fallback;
        };
        let a = 0.5 * (tau - gj.abs()) / mjj;
        if a.is_finite() && a > 0.0 {
            a
        } else {
            fallback
        }
    })
}

/// Steps needed for a condition lasting `time` s at `period` s: at least 1.
pub(crate) fn steps_for(time: f32, period: f32) -> u32 {
    let n = libm::ceilf(time / period - 1e-4);
    if n >= 1.0 {
        n as u32
    } else {
        1
    }
}

/// One consecutive-sample counter: `count + 1` while the condition holds
/// (saturating), 0 when it does not. The condition has held `limit` steps in
/// a row once the result is `≥ limit`.
#[inline(always)]
fn feed(count: u32, condition: bool) -> u32 {
    if condition {
        count.saturating_add(1)
    } else {
        0
    }
}

/// The per-joint consecutive-sample counters.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
struct JointCounters {
    sensor: u32,
    position: u32,
    speed: u32,
    saturation: u32,
    following: u32,
}

/// One joint's limits, unpacked from the configuration once so that the
/// check is a few compares. The speed and following-error bounds are kept as
/// the bits of the (positive) bound: for `x` not NaN, `|x| <= b` is
/// `bits(x) & 0x7FFF_FFFF <= bits(b)` (IEEE order of non-negative floats is
/// the integer order of their bits), and a NaN's magnitude bits exceed every
/// finite bound, so it is out of range as with `!(|x| <= b)`. A disabled
/// bound is `u32::MAX`: nothing is beyond it, NaN included (as when the
/// check is not made). The position check has its flag.
///
/// The braking point `q + qd·lookahead + qd·|qd|·half_inv_decel` is where
/// the joint would come to rest if a controlled stop started after the
/// debounce (`lookahead = limit_samples · T`) at `stop_deceleration`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct JointLimits {
    min: f32,
    max: f32,
    speed_bits: u32,
    following_bits: u32,
    position_on: bool,
    lookahead: f32,
    half_inv_decel: f32,
}

/// `|x| > bound` (or `x` NaN) for a bound from [`JointLimits`].
#[inline(always)]
fn beyond(x: f32, bound_bits: u32) -> bool {
    x.to_bits() & 0x7FFF_FFFF > bound_bits
}

/// The supply and driver checks of one step that tripped.
#[derive(Clone, Copy, Debug, Default)]
struct Supply {
    under: bool,
    over: bool,
    driver: bool,
}

impl Supply {
    fn any(self) -> bool {
        self.under | self.over | self.driver
    }
}

/// What one control step measured and computed, as the supervisor sees it.
#[derive(Clone, Copy, Debug)]
pub struct Observation<'a, const N: usize> {
    /// The sensor read of each joint failed this step, with its kind.
    pub sensor_error: &'a [Option<SensorErrorKind>; N],
    /// Measured (or, after a failed read, coasted) position, rad.
    pub q: &'a [f32; N],
    /// Estimated speed, rad/s.
    pub qd: &'a [f32; N],
    /// Reference position, rad; `None` while not tracking (torque off).
    pub q_ref: Option<&'a [f32; N]>,
    /// Every number of the reference and the torque command is finite.
    pub command_finite: bool,
    /// Saturation per joint (drive report of the previous step, or clamp of this one).
    pub saturated: &'a [bool; N],
    /// Streaming set-points, and this many steps since the last one.
    pub setpoint_age: Option<u32>,
    /// Duration of the previous step, caller's ticks.
    pub elapsed_ticks: u32,
    /// The gate driver of each joint reports a fault.
    pub driver_fault: &'a [bool; N],
    /// The supply voltage fed for this step, V (`None`: not fed).
    pub supply: Option<f32>,
}

/// Per-step fault detection with latching; see the module docs.
///
/// Cost: the limits and step counts are unpacked from the configuration when
/// it is built; a step without a tripping condition is a branch-light pass of
/// compares and counter updates per joint (the fault records are built only
/// when something trips).
#[derive(Clone, Debug)]
pub struct Supervisor<const N: usize> {
    config: SupervisorConfig<N>,
    limits: [JointLimits; N],
    sensor_steps: u32,
    limit_steps: u32,
    deadline_steps: u32,
    saturation_steps: u32,
    following_steps: u32,
    setpoint_steps: u32,
    counters: [JointCounters; N],
    /// Every joint counter is 0 (nothing was present at the last check).
    counters_idle: bool,
    deadline: u32,
    undervoltage: u32,
    overvoltage: u32,
    latched: FaultSet,
    active: FaultSet,
    first: Option<Fault>,
}

impl<const N: usize> Supervisor<N> {
    /// Validates `config` for control period `period` (s).
    ///
    /// # Errors
    /// See [`SupervisorConfig::validate`]; a bad period is
    /// [`SupervisorConfigError::Time`]`("period")`.
    pub fn new(config: SupervisorConfig<N>, period: f32) -> Result<Self, SupervisorConfigError> {
        config.validate()?;
        if !(period.is_finite() && period > 0.0) {
            return Err(SupervisorConfigError::Time("period"));
        }
        let limits = core::array::from_fn(|j| {
            let range = config.position_limits.get(j).copied().flatten();
            let speed = config.speed_limits.get(j).copied().flatten();
            let following = config.following_error.get(j).copied().flatten();
            let decel = config.stop_deceleration.get(j).copied().unwrap_or(1.0);
            JointLimits {
                min: range.map_or(0.0, |r| r.min),
                max: range.map_or(0.0, |r| r.max),
                // Validated finite and > 0.
                speed_bits: speed.map_or(u32::MAX, f32::to_bits),
                following_bits: following.map_or(u32::MAX, f32::to_bits),
                position_on: range.is_some(),
                lookahead: f32::from(config.limit_samples) * period,
                half_inv_decel: 0.5 / decel,
            }
        });
        Ok(Self {
            limits,
            sensor_steps: u32::from(config.sensor_failures),
            limit_steps: u32::from(config.limit_samples),
            deadline_steps: u32::from(config.deadline_overruns),
            saturation_steps: config
                .saturation_time
                .map_or(u32::MAX, |t| steps_for(t, period)),
            following_steps: steps_for(config.following_error_time, period),
            setpoint_steps: config
                .setpoint_timeout
                .map_or(u32::MAX, |t| steps_for(t, period)),
            config,
            counters: [JointCounters::default(); N],
            counters_idle: true,
            deadline: 0,
            undervoltage: 0,
            overvoltage: 0,
            latched: FaultSet::EMPTY,
            active: FaultSet::EMPTY,
            first: None,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &SupervisorConfig<N> {
        &self.config
    }

    /// Every fault latched since the last reset.
    pub fn faults(&self) -> FaultSet {
        self.latched
    }

    /// The first fault latched since the last reset.
    pub fn first_fault(&self) -> Option<Fault> {
        self.first
    }

    /// Conditions present at the last check (tripped or still debouncing).
    pub fn active_conditions(&self) -> FaultSet {
        self.active
    }

    /// Latches `fault` (kept as the first if none yet); returns its reaction.
    pub fn latch(&mut self, fault: Fault) -> Reaction {
        #[cfg(feature = "defmt")]
        defmt::warn!("fault latched: {}", fault);
        self.latched.insert(fault.kind);
        self.active.insert(fault.kind);
        if self.first.is_none() {
            self.first = Some(fault);
        }
        self.config.reactions.of(fault.kind)
    }

    /// Runs every check on one step; returns the most severe newly tripped
    /// fault and its reaction (torque off beats controlled stop).
    ///
    /// The joints are swept once by a lean test that stops at the first
    /// condition found; only then does a full pass build the condition
    /// masks and feed the counters, so the usual step costs one
    /// short-circuit sweep (`supervisor_check_6` in
    /// `ci/expected/qemu-icount.txt`, and the `supervise` stage).
    pub fn check(&mut self, obs: &Observation<'_, N>) -> Option<(Fault, Reaction)> {
        const NON_FINITE: u16 = FaultKind::NonFinite.bit();
        const SETPOINT: u16 = FaultKind::SetpointTimeout.bit();
        const DEADLINE: u16 = FaultKind::DeadlineOverrun.bit();
        const DRIVER: u16 = FaultKind::DriverFault.bit();
        const UNDER: u16 = FaultKind::Undervoltage.bit();
        const OVER: u16 = FaultKind::Overvoltage.bit();
        let bit = |on: bool, b: u16| if on { b } else { 0 };

        let tracking = obs.q_ref.is_some();
        let q_ref = obs.q_ref.unwrap_or(obs.q);
        let (mut active, trips, driver) = if self.all_clear(obs, tracking, q_ref) {
            // The usual step: no joint has a condition, so the full pass
            // would only restart every counter.
            if !self.counters_idle {
                self.counters = [JointCounters::default(); N];
                self.counters_idle = true;
            }
            (0u16, false, false)
        } else {
            self.counters_idle = false;
            self.joint_pass(obs, tracking, q_ref)
        };
        let command_trip = tracking & !obs.command_finite;
        let setpoint_trip = obs
            .setpoint_age
            .is_some_and(|age| age >= self.setpoint_steps);
        let over = self
            .config
            .deadline_ticks
            .is_some_and(|d| obs.elapsed_ticks > d);
        self.deadline = feed(self.deadline, over);
        let deadline_trip = self.deadline >= self.deadline_steps;
        let (under, over_v) = match (self.config.supply_voltage, obs.supply) {
            (None, _) => (false, false),
            (Some(_), None) => (true, false),
            (Some(r), Some(v)) => (!(v >= r.min), v > r.max),
        };
        self.undervoltage = feed(self.undervoltage, under);
        self.overvoltage = feed(self.overvoltage, over_v);
        let supply = Supply {
            under: self.undervoltage >= self.limit_steps,
            over: self.overvoltage >= self.limit_steps,
            driver,
        };
        active |= bit(command_trip, NON_FINITE)
            | bit(setpoint_trip, SETPOINT)
            | bit(over, DEADLINE)
            | bit(driver, DRIVER)
            | bit(under, UNDER)
            | bit(over_v, OVER);
        self.active = FaultSet(active);
        if !(trips | command_trip | setpoint_trip | deadline_trip | supply.any()) {
            return None;
        }
        self.trip_all(obs, command_trip, setpoint_trip, deadline_trip, supply)
    }

    /// The full per-joint pass, when some joint has a condition: every
    /// condition as a mask of fault bits, the consecutive-sample counters,
    /// whether any trips. Returns (active conditions, trips, any gate-driver
    /// fault). `&` and `|` instead of `&&`/`||`: no branches, and a NaN
    /// fails every `x <= limit` style test, so it counts as out of range.
    #[inline(never)]
    fn joint_pass(
        &mut self,
        obs: &Observation<'_, N>,
        tracking: bool,
        q_ref: &[f32; N],
    ) -> (u16, bool, bool) {
        const SENSOR: u16 = FaultKind::Sensor.bit();
        const NON_FINITE: u16 = FaultKind::NonFinite.bit();
        const POSITION: u16 = FaultKind::PositionLimit.bit();
        const SPEED: u16 = FaultKind::Overspeed.bit();
        const SATURATION: u16 = FaultKind::TorqueSaturation.bit();
        const FOLLOWING: u16 = FaultKind::FollowingError.bit();
        let bit = |on: bool, b: u16| if on { b } else { 0 };
        let mut active = 0u16;
        let mut trips = false;
        let mut driver = false;
        for (((((c, l), (err, q)), (qd, r)), sat), drv) in self
            .counters
            .iter_mut()
            .zip(self.limits.iter())
            .zip(obs.sensor_error.iter().zip(obs.q.iter()))
            .zip(obs.qd.iter().zip(q_ref.iter()))
            .zip(obs.saturated.iter())
            .zip(obs.driver_fault.iter())
        {
            let (q, qd) = (*q, *qd);
            driver |= *drv;
            // The conditions present, as a mask of fault bits.
            let non_finite = !(q.is_finite() & qd.is_finite());
            // Where a stop starting after the debounce would end.
            let q_stop = q + qd * l.lookahead + qd * qd.abs() * l.half_inv_decel;
            let stop_out = tracking & !((q_stop >= l.min) & (q_stop <= l.max));
            let position_out = l.position_on & (!((q >= l.min) & (q <= l.max)) | stop_out);
            let speed_out = beyond(qd, l.speed_bits);
            let off = tracking & beyond(*r - q, l.following_bits);
            let present = bit(err.is_some(), SENSOR)
                | bit(non_finite, NON_FINITE)
                | bit(position_out, POSITION)
                | bit(speed_out, SPEED)
                | bit(*sat & tracking, SATURATION)
                | bit(off, FOLLOWING);
            if present == 0 {
                // The usual step: every counter restarts, nothing can trip
                // (every step count is ≥ 1).
                *c = JointCounters::default();
                continue;
            }
            let has = |b: u16| present & b != 0;
            c.sensor = feed(c.sensor, has(SENSOR));
            c.position = feed(c.position, has(POSITION));
            c.speed = feed(c.speed, has(SPEED));
            c.saturation = feed(c.saturation, has(SATURATION));
            c.following = feed(c.following, has(FOLLOWING));
            let saturation_trip = c.saturation >= self.saturation_steps;
            let following_trip = c.following >= self.following_steps;
            trips |= (c.sensor >= self.sensor_steps)
                | non_finite
                | (c.position >= self.limit_steps)
                | (c.speed >= self.limit_steps)
                | saturation_trip
                | following_trip;
            active |= (present & (SENSOR | NON_FINITE | POSITION | SPEED))
                | bit(saturation_trip, SATURATION)
                | bit(following_trip, FOLLOWING);
        }
        (active, trips, driver)
    }

    /// Whether no joint has any condition this step (and no gate driver
    /// reports a fault): the same tests as the full pass of
    /// [`check`](Self::check), folded into one flag, so the usual step is
    /// one lean sweep. Exactly `present == 0 && !driver_fault` for every
    /// joint.
    #[inline(always)]
    fn all_clear(&self, obs: &Observation<'_, N>, tracking: bool, q_ref: &[f32; N]) -> bool {
        for ((((l, (err, q)), (qd, r)), sat), drv) in self
            .limits
            .iter()
            .zip(obs.sensor_error.iter().zip(obs.q.iter()))
            .zip(obs.qd.iter().zip(q_ref.iter()))
            .zip(obs.saturated.iter())
            .zip(obs.driver_fault.iter())
        {
            let (q, qd) = (*q, *qd);
            // Short-circuit: the first condition found ends the sweep (a
            // NaN fails every `<=` and lands in one of the branches).
            if err.is_some()
                || *drv
                || (*sat & tracking)
                || !(q.is_finite() && qd.is_finite())
                || beyond(qd, l.speed_bits)
                || (tracking && beyond(*r - q, l.following_bits))
            {
                return false;
            }
            if l.position_on {
                if !(q >= l.min && q <= l.max) {
                    return false;
                }
                let q_stop = q + qd * l.lookahead + qd * qd.abs() * l.half_inv_decel;
                if tracking && !(q_stop >= l.min && q_stop <= l.max) {
                    return false;
                }
            }
        }
        true
    }

    /// Pass 2, only when something trips: latches every tripped fault in a
    /// fixed order (joint by joint: sensor, non-finite, position, speed,
    /// saturation, following error; then the command, set-point and deadline
    /// checks), the first one kept as [`first_fault`](Self::first_fault).
    #[inline(never)]
    fn trip_all(
        &mut self,
        obs: &Observation<'_, N>,
        command_trip: bool,
        setpoint_trip: bool,
        deadline_trip: bool,
        supply: Supply,
    ) -> Option<(Fault, Reaction)> {
        let mut worst: Option<(Fault, Reaction)> = None;
        let mut trip = |s: &mut Self, fault: Fault| {
            if s.latched.contains(fault.kind) {
                return;
            }
            let reaction = s.latch(fault);
            let replace = match worst {
                None => true,
                Some((_, r)) => r == Reaction::ControlledStop && reaction == Reaction::TorqueOff,
            };
            if replace {
                worst = Some((fault, reaction));
            }
        };
        for j in 0..N {
            let Some(c) = self.counters.get(j).copied() else {
                continue;
            };
            let fault = |kind| Fault {
                kind,
                joint: Some(j as u8),
                sensor_error: None,
            };
            let q = obs.q.get(j).copied().unwrap_or(f32::NAN);
            let qd = obs.qd.get(j).copied().unwrap_or(f32::NAN);
            if c.sensor >= self.sensor_steps {
                let sensor_error = obs.sensor_error.get(j).copied().flatten();
                trip(
                    self,
                    Fault {
                        sensor_error,
                        ..fault(FaultKind::Sensor)
                    },
                );
            }
            if !(q.is_finite() && qd.is_finite()) {
                trip(self, fault(FaultKind::NonFinite));
            }
            if c.position >= self.limit_steps {
                trip(self, fault(FaultKind::PositionLimit));
            }
            if c.speed >= self.limit_steps {
                trip(self, fault(FaultKind::Overspeed));
            }
            if c.saturation >= self.saturation_steps {
                trip(self, fault(FaultKind::TorqueSaturation));
            }
            if c.following >= self.following_steps {
                trip(self, fault(FaultKind::FollowingError));
            }
            if obs.driver_fault.get(j).copied().unwrap_or(false) {
                trip(self, fault(FaultKind::DriverFault));
            }
        }
        let global = |kind| Fault {
            kind,
            joint: None,
            sensor_error: None,
        };
        if command_trip {
            trip(self, global(FaultKind::NonFinite));
        }
        if setpoint_trip {
            trip(self, global(FaultKind::SetpointTimeout));
        }
        if deadline_trip {
            trip(self, global(FaultKind::DeadlineOverrun));
        }
        if supply.under {
            trip(self, global(FaultKind::Undervoltage));
        }
        if supply.over {
            trip(self, global(FaultKind::Overvoltage));
        }
        worst
    }

    /// Clears the latches if no condition is present.
    ///
    /// # Errors
    /// The conditions still present; nothing is cleared.
    pub fn reset(&mut self) -> Result<(), FaultSet> {
        if !self.active.is_empty() {
            return Err(self.active);
        }
        self.latched = FaultSet::EMPTY;
        self.first = None;
        self.counters = [JointCounters::default(); N];
        self.counters_idle = true;
        self.deadline = 0;
        self.undervoltage = 0;
        self.overvoltage = 0;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The lean sweep says "clear" exactly when the full pass finds no
    /// condition: over a grid of positions, speeds, references, flags and
    /// both tracking states, on a joint with every limit and one without.
    #[test]
    fn all_clear_agrees_with_the_full_pass() {
        let r = Range {
            min: -1.0f32,
            max: 1.0,
        };
        let mut config = SupervisorConfig::<2> {
            position_limits: [Some(r), None],
            speed_limits: [Some(2.0), None],
            acceleration_limits: [None; 2],
            torque_limits: [Some(10.0), None],
            limit_samples: 3,
            sensor_failures: 3,
            stale_reads: Some(3),
            saturation_time: Some(0.05),
            following_error: [Some(0.1), None],
            following_error_time: 0.05,
            setpoint_timeout: None,
            deadline_ticks: None,
            deadline_overruns: 3,
            stop_deceleration: [10.0; 2],
            supply_voltage: None,
            stop_hold: 0.05,
            reactions: Reactions::default(),
        };
        let positions = [0.0f32, 0.99, 1.0, 1.01, -1.0, -1.5, f32::NAN, f32::INFINITY];
        let speeds = [0.0f32, 0.5, -0.5, 1.9, 2.0, 2.5, -3.0, f32::NAN];
        let offsets = [0.0f32, 0.05, 0.1, 0.2, -0.3, f32::NAN];
        let mut cases = 0;
        for joint_limits_on in [true, false] {
            if !joint_limits_on {
                config.position_limits = [None, Some(r)];
                config.speed_limits = [None, Some(2.0)];
                config.following_error = [None, Some(0.1)];
            }
            for &q in &positions {
                for &qd in &speeds {
                    for &dr in &offsets {
                        for flags in 0..16u8 {
                            for tracking in [false, true] {
                                let mut s = Supervisor::new(config, 1e-3).unwrap();
                                let err = [(flags & 1 != 0).then_some(SensorErrorKind::Bus), None];
                                let qs = [q, 0.0];
                                let qds = [qd, 0.0];
                                let refs = [q + dr, 0.0];
                                let sat = [flags & 2 != 0, false];
                                let drv = [flags & 4 != 0, flags & 8 != 0];
                                let obs = Observation {
                                    sensor_error: &err,
                                    q: &qs,
                                    qd: &qds,
                                    q_ref: tracking.then_some(&refs),
                                    command_finite: true,
                                    saturated: &sat,
                                    setpoint_age: None,
                                    elapsed_ticks: 0,
                                    driver_fault: &drv,
                                    supply: None,
                                };
                                let q_ref = obs.q_ref.unwrap_or(obs.q);
                                let clear = s.all_clear(&obs, tracking, q_ref);
                                let (_, trips, driver) = s.joint_pass(&obs, tracking, q_ref);
                                let idle =
                                    s.counters.iter().all(|c| *c == JointCounters::default());
                                assert_eq!(
                                    clear,
                                    idle && !trips && !driver,
                                    "q {q} qd {qd} dr {dr} flags {flags} tracking {tracking}"
                                );
                                cases += 1;
                            }
                        }
                    }
                }
            }
        }
        assert_eq!(cases, 2 * 8 * 8 * 6 * 16 * 2);
    }
}
