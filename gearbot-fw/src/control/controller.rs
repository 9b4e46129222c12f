//! The joint controller: one [`Controller::step`] per control period.

use super::model_storage::{ModelChangeError, ModelStorage};
use super::modes::ControlMode;
use super::probe::{NoProbe, StepProbe, StepStage};
use super::stop::StopRamp;
use crate::hal::{JointState, SensorErrorKind};
use crate::joints::{JointActuators, JointSensors, SensorReading};
use crate::sensing::{
    wrap_pi, ModelObserverConfigError, ModelObservers, ObserverStorage, StateEstimator,
};
use crate::supervisor::stop_deceleration_from_torque;
use crate::supervisor::{
    steps_for, Fault, FaultKind, FaultSet, Observation, Reaction, Supervisor, SupervisorConfig,
    SupervisorConfigError,
};
use crate::telemetry::{Overflow, SampleRef, Telemetry};
use crate::trajectory::{JointMove, Profile, PushError, Reference, SegmentQueue};
use gearbot_core::algorithm::{crba, gravity_torques, inverse_dynamics};
use gearbot_core::model::{JointKind, Payload};
use gearbot_core::{CoulombModel, Data, Model};

/// Everything a [`Controller`] needs, validated by [`Controller::new`];
/// `M` is how the controller holds the model (see [`ModelStorage`]: by
/// value, or borrowed from flash as `&'static Model`).
#[derive(Clone, Debug)]
pub struct ControllerConfig<const N: usize, M: ModelStorage<N> = Model<f32, N>> {
    /// The robot, in `f32` (`gearbot_core::presets::planar_2r::<f32>(3)`…,
    /// or `&robot::MODEL`, the build-time model in flash).
    pub model: M,
    /// Control period `T`, s (> 0): the timer interrupt's period.
    pub period: f32,
    /// Control law and gains.
    pub mode: ControlMode<N>,
    /// Friction compensation in computed-torque mode; use
    /// [`CoulombModel::Smooth`] (a `velocity_scale` of a few times the speed
    /// noise) or [`CoulombModel::Off`].
    pub friction: CoulombModel<f32>,
    /// Safety limits and timings.
    pub supervisor: SupervisorConfig<N>,
    /// Telemetry: overflow policy and decimation (record every n-th step).
    pub telemetry: (Overflow, u32),
    /// Where the joint state comes from: the sensors' own estimates, or a
    /// model-based observer per joint (smoother torque, a quiet hold; see
    /// [`StateEstimator::recommended`]).
    pub estimator: StateEstimator<N>,
}

impl<const N: usize, M: ModelStorage<N>> ControllerConfig<N, M> {
    /// Computed torque with critically damped error dynamics at `omega`
    /// rad/s, smooth friction compensation (velocity scale
    /// [`DEFAULT_FRICTION_SPEED_SCALE`], above the speed noise of a 14-bit
    /// encoder; set it from
    /// [`JointEncoderConfig::speed_noise`](crate::sensing::JointEncoderConfig::speed_noise)), the
    /// model's limits and supervisor defaults, flight-recorder telemetry of
    /// every step.
    pub fn computed_torque(model: M, period: f32, omega: f32) -> Self {
        let supervisor = SupervisorConfig::from_model(model.model());
        Self {
            model,
            period,
            mode: ControlMode::ComputedTorque(super::ComputedTorqueGains::critically_damped(omega)),
            friction: CoulombModel::Smooth {
                velocity_scale: DEFAULT_FRICTION_SPEED_SCALE,
            },
            supervisor,
            telemetry: (Overflow::OverwriteOldest, 1),
            estimator: StateEstimator::Sensor,
        }
    }
}

impl<const N: usize, M: ModelStorage<N>> ControllerConfig<N, M> {
    /// Sizes the friction compensation's velocity scale from the joints'
    /// speed noise, rad/s (m/s) (e.g. each sensor's
    /// [`JointEncoderConfig::speed_noise`](crate::sensing::JointEncoderConfig::speed_noise)):
    /// three times the largest, so that noise does not flip the Coulomb
    /// term, but no more (a larger scale compensates less friction at low
    /// speed). Non-finite or non-positive noise leaves the config unchanged.
    pub fn with_speed_noise(mut self, noise: &[f32; N]) -> Self {
        let mut max = 0.0f32;
        for n in noise {
            if !(n.is_finite() && *n > 0.0) {
                return self;
            }
            max = max.max(*n);
        }
        if max > 0.0 {
            self.friction = CoulombModel::Smooth {
                velocity_scale: 3.0 * max,
            };
        }
        self
    }
}

/// The default friction velocity scale, rad/s: three times the ≈ 0.1 rad/s
/// speed noise of a 14-bit encoder behind a 1:1 gear with a 300 rad/s
/// observer (`JointEncoderConfig::speed_noise`), so that speed noise does not
/// flip the Coulomb term.
pub const DEFAULT_FRICTION_SPEED_SCALE: f32 = 0.3;

/// Why a [`ControllerConfig`] was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum ConfigError {
    /// The period is not finite and > 0.
    Period,
    /// A gain is negative or not finite.
    Gains,
    /// A friction velocity scale is not finite and > 0.
    Friction,
    /// A supervisor field.
    Supervisor(SupervisorConfigError),
    /// A model observer field.
    Observer(ModelObserverConfigError),
    /// The control timer's period (from its clock tree, see
    /// [`Controller::new_for_timer`]) differs from `period` by more than
    /// [`TIMER_PERIOD_TOLERANCE`].
    TimerPeriod,
}

impl core::fmt::Display for ConfigError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ConfigError::Period => f.write_str(
                "invalid controller configuration: period must be finite and > 0 s",
            ),
            ConfigError::Gains => f.write_str(
                "invalid controller configuration: gains (kp, kd) must be finite and >= 0",
            ),
            ConfigError::Friction => f.write_str(
                "invalid controller configuration: the friction velocity scale must be finite and > 0",
            ),
            ConfigError::Supervisor(e) => write!(f, "invalid controller configuration: {e}"),
            ConfigError::TimerPeriod => f.write_str(
                "invalid controller configuration: the control timer's period differs from `period` by more than 0.1 %",
            ),
            ConfigError::Observer(e) => match e {
                ModelObserverConfigError::Bandwidth { joint } => write!(
                    f,
                    "invalid controller configuration: joint {joint} model observer bandwidth must be finite and > 0"
                ),
                ModelObserverConfigError::DeadZone { joint } => write!(
                    f,
                    "invalid controller configuration: joint {joint} model observer dead zone must be finite and >= 0"
                ),
                other => write!(f, "invalid controller configuration: model observer: {other:?}"),
            },
        }
    }
}
impl core::error::Error for ConfigError {}

/// How far the control timer's real period may differ from
/// [`ControllerConfig::period`], relative (0.1 %): the observers and the
/// trajectory integrate with `period`, so a timer off by this fraction
/// scales every estimated speed by as much.
pub const TIMER_PERIOD_TOLERANCE: f32 = 1e-3;

/// The controller's safety state.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum SafetyState {
    /// Drives disabled, no fault: waiting for [`Controller::arm`].
    Disarmed,
    /// Tracking the reference.
    Running,
    /// Controlled stop in progress (a fault tripped).
    Stopping,
    /// Drives disabled after a fault; needs [`Controller::reset`].
    TorqueOff,
}

/// Why [`Controller::arm`] or [`Controller::reset`] was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum CommandError {
    /// Faults are latched: [`Controller::reset`] first.
    Faulted(FaultSet),
    /// These fault conditions are still present.
    ConditionPersists(FaultSet),
    /// A controlled stop is in progress; wait for torque off.
    Stopping,
    /// Already running.
    Running,
    /// No step has read every sensor successfully yet (step once while
    /// disarmed, then arm), or the last read of this joint failed.
    NoReading(u8),
    /// This joint's sensor is not homed (never zeroed, or a gap in its
    /// readings may have lost a turn): home it first.
    Unhomed(u8),
    /// This joint's wiring polarity has not been checked: run
    /// [`Commissioning`](crate::control::Commissioning), or restore its
    /// [`Commissioned`] proof from stored settings.
    NotCommissioned(u8),
}

/// Why a move or set-point was refused (nothing is queued or changed).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum MoveError<const N: usize> {
    /// The queue's refusal (full, or a NaN/∞ number or bad duration).
    Queue(PushError<N>),
    /// Not finite.
    NonFinite,
    /// The target (or set-point) is outside this joint's position range.
    Position(u8),
    /// The peak speed exceeds this joint's speed limit.
    Speed(u8),
    /// The peak acceleration exceeds this joint's acceleration limit.
    Acceleration(u8),
    /// Holding the end point against gravity, plus the peak acceleration on
    /// the joint's own inertia, exceeds this joint's torque limit.
    Torque(u8),
    /// Streaming is refused unless running.
    NotRunning,
}

/// Where the running reference comes from.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Source<const N: usize> {
    Queue,
    Stream { setpoint: Reference<N>, age: u32 },
}

/// The result of one [`Controller::step`].
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct StepStatus<const N: usize> {
    /// State after the step.
    pub state: SafetyState,
    /// A fault that tripped in this step.
    pub tripped: Option<Fault>,
    /// All latched faults.
    pub faults: FaultSet,
    /// Commanded joint torque, N·m (0 while torque is off).
    pub tau: [f32; N],
    /// Tracking error `q_ref − q`, rad (0 while not tracking).
    pub error: [f32; N],
}

/// What [`Controller::compute`] decided, for [`Controller::actuate`]: the
/// torques to command (or torque off) this step. Not `Clone`: each
/// computation drives once.
#[derive(Debug, PartialEq)]
#[must_use = "pass it to Controller::actuate: the drives keep their last command until then"]
pub struct Computed<const N: usize> {
    /// The step it belongs to (an older one is refused by `actuate`).
    step: u32,
    /// Whether the reference is being tracked.
    tracking: bool,
    tripped: Option<Fault>,
    /// Joint torques to command, N·m (N); zeroed by `actuate` when torque
    /// is off.
    tau: [f32; N],
}

impl<const N: usize> Computed<N> {
    /// The torques to command, N·m (N), after the limits (the law's
    /// output; `actuate` commands 0 instead when torque is off).
    pub fn tau(&self) -> &[f32; N] {
        &self.tau
    }

    /// The fault that tripped in this computation, if any.
    pub fn tripped(&self) -> Option<Fault> {
        self.tripped
    }
}

/// Moves the trajectory queue of a [`Controller`] holds by default (besides
/// the one playing).
pub const DEFAULT_QUEUE: usize = 8;
/// Telemetry samples a [`Controller`] keeps by default: the last 4 steps
/// (the flight recorder's post-mortem window at 1 kHz: 4 ms; with a
/// decimation `n`, `4 n` ms), sized so that a 6-joint controller with its
/// model in flash ([`FlashModelController`]) fits 4 KiB. A longer
/// record costs `size_of::<Sample<N>>()` (`16 N + 8` bytes) per sample;
/// `L = 0` keeps none (it only counts the steps as dropped: read the last
/// step by reference from [`Controller::measured`],
/// [`Controller::reference`] and the [`StepStatus`] instead), and a
/// decimation `n` records every `n`-th step ([`ControllerConfig::telemetry`]).
pub const DEFAULT_TELEMETRY: usize = 4;

/// Proof that one joint's wiring polarity was checked: the controller arms
/// only once it holds one for every joint ([`Controller::set_commissioned`]).
/// A passed [`PolarityCheck`](super::PolarityCheck) (through
/// [`Commissioning`](super::Commissioning)) gives one; defined here, beside
/// the arm precondition it feeds, so the controller does not depend on the
/// commissioning sequence.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Commissioned {
    joint: u8,
}

impl Commissioned {
    /// The proof for `joint` (0-based) from stored settings: use it only
    /// when a past check of this joint passed with the motor and encoder
    /// invert settings now in force (e.g. a flag saved in flash together
    /// with them, cleared whenever they change or the arm is rewired).
    pub const fn restored(joint: u8) -> Self {
        Self { joint }
    }

    /// The joint it is for (0-based).
    pub const fn joint(self) -> u8 {
        self.joint
    }
}

/// A [`Controller`] that borrows its model from flash (`&'static`, such as
/// the build-time `robot::MODEL` of gearbot-robot's codegen): the model's
/// RAM (2.9 KiB for a 6-joint arm with rotors) and its copy at boot saved;
/// its payload and friction are then fixed (see [`ModelStorage`]).
pub type FlashModelController<
    const N: usize,
    const Q: usize = DEFAULT_QUEUE,
    const L: usize = DEFAULT_TELEMETRY,
    O = Option<ModelObservers<N>>,
> = Controller<N, Q, L, O, &'static Model<f32, N>>;

/// An `N`-joint controller with a queue of `Q` moves and `L` telemetry
/// samples (defaults [`DEFAULT_QUEUE`], [`DEFAULT_TELEMETRY`]), keeping its
/// model observers in `O` (default `Option<ModelObservers<N>>`; a board that
/// never uses them saves their RAM with
/// [`NoModelObservers`](crate::sensing::NoModelObservers), see
/// [`ObserverStorage`]); its static RAM, part by part, is
/// [`Controller::ram_parts`]. See the crate docs for an example.
#[derive(Clone, Debug)]
pub struct Controller<
    const N: usize,
    const Q: usize = DEFAULT_QUEUE,
    const L: usize = DEFAULT_TELEMETRY,
    O: ObserverStorage<N> = Option<ModelObservers<N>>,
    M: ModelStorage<N> = Model<f32, N>,
> {
    model: M,
    data: Data<f32, N>,
    period: f32,
    mode: ControlMode<N>,
    friction: CoulombModel<f32>,
    revolute: [bool; N],
    torque_limit: [f32; N],
    stop_decel: [f32; N],
    stop_hold_steps: u32,
    supervisor: Supervisor<N>,
    queue: SegmentQueue<N, Q>,
    source: Source<N>,
    state: SafetyState,
    resync: bool,
    stop: Option<StopRamp<N>>,
    measured: [JointState; N],
    reference: Reference<N>,
    saturated: [bool; N],
    step_count: u32,
    telemetry: Telemetry<N, L>,
    /// Supply voltage fed for the next step.
    supply: Option<f32>,
    /// The brakes are released (armed and holding).
    brakes_released: bool,
    /// Last read of each joint succeeded / its sensor is homed.
    sensor_ok: [bool; N],
    homed: [bool; N],
    /// Where the last queued move ends.
    queue_end: [f32; N],
    /// Reads in a row with a bit-identical position while the reference
    /// moves the sensor ≥ 2 counts per period; the limit (`u16::MAX`: off).
    stale_count: [u16; N],
    stale_reads: u16,
    /// The last position each sensor returned (not the coasted one).
    last_read: [f32; N],
    /// The model observers (with [`StateEstimator::Model`]).
    observer: O,
    /// Each joint's wiring polarity is checked ([`Commissioned`]).
    commissioned: [bool; N],
}

impl<const N: usize, const Q: usize, const L: usize, O: ObserverStorage<N>, M: ModelStorage<N>>
    Controller<N, Q, L, O, M>
{
    /// Validates `config`; the controller starts [`SafetyState::Disarmed`].
    ///
    /// # Errors
    /// See [`ConfigError`].
    pub fn new(config: ControllerConfig<N, M>) -> Result<Self, ConfigError> {
        let ControllerConfig {
            model,
            period,
            mode,
            friction,
            supervisor,
            telemetry,
            estimator,
        } = config;
        if !(period.is_finite() && period > 0.0) {
            return Err(ConfigError::Period);
        }
        if !mode.is_valid() {
            return Err(ConfigError::Gains);
        }
        if let CoulombModel::Smooth { velocity_scale } = friction {
            if !(velocity_scale.is_finite() && velocity_scale > 0.0) {
                return Err(ConfigError::Friction);
            }
        }
        let stop_hold_steps = if supervisor.stop_hold > 0.0 {
            steps_for(supervisor.stop_hold, period)
        } else {
            0
        };
        let torque_limit = supervisor.torque_limits.map(|t| t.unwrap_or(f32::INFINITY));
        let stop_decel = supervisor.stop_deceleration;
        let stale_reads = supervisor.stale_reads.unwrap_or(u16::MAX);
        let supervisor = Supervisor::new(supervisor, period).map_err(ConfigError::Supervisor)?;
        let revolute = core::array::from_fn(|j| {
            model
                .model()
                .bodies()
                .get(j)
                .is_some_and(|b| b.kind == JointKind::Revolute)
        });
        let mut data = Data::new();
        let observer = O::build(&estimator, model.model(), &mut data, period)
            .map_err(ConfigError::Observer)?;
        Ok(Self {
            model,
            data,
            period,
            mode,
            friction,
            revolute,
            torque_limit,
            stop_decel,
            stop_hold_steps,
            supervisor,
            queue: SegmentQueue::new([0.0; N]),
            source: Source::Queue,
            state: SafetyState::Disarmed,
            resync: true,
            stop: None,
            measured: [JointState::default(); N],
            reference: Reference::hold([0.0; N]),
            saturated: [false; N],
            step_count: 0,
            telemetry: Telemetry::new(telemetry.0, telemetry.1),
            supply: None,
            brakes_released: false,
            sensor_ok: [false; N],
            homed: [false; N],
            queue_end: [0.0; N],
            stale_count: [0; N],
            stale_reads,
            last_read: [f32::NAN; N],
            observer,
            commissioned: [false; N],
        })
    }

    /// The static RAM of this controller type by part, bytes (`size_of` of
    /// each field's type; the parts add up to `size_of::<Self>()` less
    /// padding): `model`, `data` (the dynamics workspace), `mode` (gains),
    /// `supervisor` (its configuration, unpacked limits and counters),
    /// `queue` (`Q` moves and the playing one), `telemetry` (`L` samples),
    /// `observer` (the model observers, if any), `stop` (the controlled
    /// stop's ramp), and `joints` (the per-joint state and limits of the
    /// step itself: measured state, reference, flags, stale counters).
    pub const fn ram_parts() -> [(&'static str, usize); 9] {
        use core::mem::size_of;
        let named = size_of::<M>()
            + size_of::<Data<f32, N>>()
            + size_of::<ControlMode<N>>()
            + size_of::<Supervisor<N>>()
            + size_of::<SegmentQueue<N, Q>>()
            + size_of::<Telemetry<N, L>>()
            + size_of::<O>()
            + size_of::<Option<StopRamp<N>>>();
        [
            ("model", size_of::<M>()),
            ("data", size_of::<Data<f32, N>>()),
            ("mode", size_of::<ControlMode<N>>()),
            ("supervisor", size_of::<Supervisor<N>>()),
            ("queue", size_of::<SegmentQueue<N, Q>>()),
            ("telemetry", size_of::<Telemetry<N, L>>()),
            ("observer", size_of::<O>()),
            ("stop", size_of::<Option<StopRamp<N>>>()),
            ("joints", size_of::<Self>().saturating_sub(named)),
        ]
    }

    /// [`new`](Self::new), after checking the control timer's real period
    /// `timer_period` (s: what its clock tree, prescaler and reload values
    /// give, not the rate asked for) against `config.period`.
    ///
    /// # Errors
    /// [`ConfigError::TimerPeriod`] when they differ by more than
    /// [`TIMER_PERIOD_TOLERANCE`] (relative) or `timer_period` is not
    /// finite; otherwise as [`new`](Self::new).
    pub fn new_for_timer(
        config: ControllerConfig<N, M>,
        timer_period: f32,
    ) -> Result<Self, ConfigError> {
        let period = config.period;
        if !((timer_period - period).abs() <= TIMER_PERIOD_TOLERANCE * period) {
            return Err(ConfigError::TimerPeriod);
        }
        Self::new(config)
    }

    /// Records `proof` that its joint's wiring polarity was checked (a
    /// proof for a joint outside `0..N` is ignored). Kept across
    /// [`reset`](Self::reset): a fault does not rewire the arm.
    pub fn set_commissioned(&mut self, proof: Commissioned) {
        if let Some(c) = self.commissioned.get_mut(usize::from(proof.joint())) {
            *c = true;
        }
    }

    /// Which joints hold a [`Commissioned`] proof.
    pub fn commissioned(&self) -> &[bool; N] {
        &self.commissioned
    }

    /// The joint torques that hold the arm still at `q` against gravity,
    /// N·m (N), for the commissioning check.
    pub(crate) fn holding_torques(&mut self, q: &[f32; N]) -> [f32; N] {
        *gravity_torques(self.model.model(), &mut self.data, q)
    }

    /// Starts tracking: the next step holds the measured position, then plays
    /// queued moves. Needs a good reading of every joint in the last step
    /// (step once while disarmed first), every sensor homed and every joint
    /// commissioned ([`set_commissioned`](Self::set_commissioned)). The brakes
    /// are released after the first step that holds.
    ///
    /// # Errors
    /// [`CommandError::Faulted`] with latched faults, [`CommandError::Running`]
    /// or [`CommandError::Stopping`] when not disarmed,
    /// [`CommandError::NoReading`], [`CommandError::Unhomed`],
    /// [`CommandError::NotCommissioned`].
    pub fn arm(&mut self) -> Result<(), CommandError> {
        if let Some(j) = self.commissioned.iter().position(|ok| !ok) {
            return Err(CommandError::NotCommissioned(j as u8));
        }
        if let Some(j) = self.sensor_ok.iter().position(|ok| !ok) {
            return Err(CommandError::NoReading(j as u8));
        }
        if let Some(j) = self.homed.iter().position(|ok| !ok) {
            return Err(CommandError::Unhomed(j as u8));
        }
        match self.state {
            SafetyState::Running => Err(CommandError::Running),
            SafetyState::Stopping => Err(CommandError::Stopping),
            SafetyState::TorqueOff => Err(CommandError::Faulted(self.supervisor.faults())),
            SafetyState::Disarmed => {
                let f = self.supervisor.faults();
                if !f.is_empty() {
                    return Err(CommandError::Faulted(f));
                }
                self.state = SafetyState::Running;
                self.resync = true;
                Ok(())
            }
        }
    }

    /// Disables the drives without a fault (from the next step on).
    pub fn disarm(&mut self) {
        if self.state == SafetyState::Running {
            self.state = SafetyState::Disarmed;
        }
    }

    /// Clears latched faults and returns to [`SafetyState::Disarmed`].
    ///
    /// # Errors
    /// [`CommandError::Stopping`] during a controlled stop,
    /// [`CommandError::ConditionPersists`] while a fault condition is still
    /// present (as of the last step); nothing changes then.
    pub fn reset(&mut self) -> Result<(), CommandError> {
        if self.state == SafetyState::Stopping {
            return Err(CommandError::Stopping);
        }
        self.supervisor
            .reset()
            .map_err(CommandError::ConditionPersists)?;
        if self.state == SafetyState::TorqueOff {
            self.state = SafetyState::Disarmed;
        }
        self.stop = None;
        self.source = Source::Queue;
        // Moves queued before the fault are not played after it.
        self.queue.clear(self.reference.q);
        self.queue_end = self.reference.q;
        self.resync = true;
        Ok(())
    }

    /// Queues a joint move (it starts where the previous one ends), after
    /// checking it against the limits: the target inside the position
    /// range, the peak speed `|Δq|·ṡ_max/T` and acceleration
    /// `|Δq|·s̈_max/T²` within the speed and acceleration limits, and
    /// `|g_j(q)| + M_jj(q)·a_peak` within the torque limit at both ends (an
    /// estimate: coupling and Coriolis terms are left to the saturation
    /// check).
    ///
    /// # Errors
    /// [`MoveError`]; the move is not queued.
    pub fn push_move(&mut self, m: JointMove<N>) -> Result<(), MoveError<N>> {
        if !m.is_valid() {
            return Err(MoveError::Queue(PushError::Invalid(m)));
        }
        let start = if self.queue.is_busy() {
            self.queue_end
        } else {
            *self.queue.hold_position()
        };
        let (ds, dds) = match m.profile {
            Profile::Quintic => (1.875, 5.774),
            Profile::ZeroJerk => (2.1875, 7.513),
        };
        let inv_t = 1.0 / m.duration;
        let mut qd_peak = [0.0f32; N];
        let mut qdd_peak = [0.0f32; N];
        for ((v, a), (s, e)) in qd_peak
            .iter_mut()
            .zip(qdd_peak.iter_mut())
            .zip(start.iter().zip(m.target.iter()))
        {
            let d = (e - s).abs();
            *v = d * ds * inv_t;
            *a = d * dds * inv_t * inv_t;
        }
        self.check_setpoint(&m.target, &qd_peak, &qdd_peak)?;
        self.check_torque(&start, &qdd_peak)?;
        self.check_torque(&m.target, &qdd_peak)?;
        self.queue.push(m).map_err(MoveError::Queue)?;
        self.queue_end = m.target;
        Ok(())
    }

    /// Position, speed and acceleration limits of one (peak) set-point.
    fn check_setpoint(
        &self,
        q: &[f32; N],
        qd: &[f32; N],
        qdd: &[f32; N],
    ) -> Result<(), MoveError<N>> {
        let c = self.supervisor.config();
        for j in 0..N {
            let (Some(q), Some(v), Some(a)) = (q.get(j), qd.get(j), qdd.get(j)) else {
                continue;
            };
            if !(q.is_finite() && v.is_finite() && a.is_finite()) {
                return Err(MoveError::NonFinite);
            }
            if let Some(Some(r)) = c.position_limits.get(j) {
                if !(*q >= r.min && *q <= r.max) {
                    return Err(MoveError::Position(j as u8));
                }
            }
            if let Some(Some(lim)) = c.speed_limits.get(j) {
                if !(v.abs() <= *lim) {
                    return Err(MoveError::Speed(j as u8));
                }
            }
            if let Some(Some(lim)) = c.acceleration_limits.get(j) {
                if !(a.abs() <= *lim) {
                    return Err(MoveError::Acceleration(j as u8));
                }
            }
        }
        Ok(())
    }

    /// `|g_j(q)| + M_jj(q)·|qdd_j| ≤ τ_lim,j` for every joint with a limit.
    fn check_torque(&mut self, q: &[f32; N], qdd: &[f32; N]) -> Result<(), MoveError<N>> {
        let g = *gravity_torques(self.model.model(), &mut self.data, q);
        let m = crba(self.model.model(), &mut self.data, q);
        for j in 0..N {
            let (Some(lim), Some(gj), Some(mjj), Some(a)) = (
                self.torque_limit.get(j),
                g.get(j),
                m.get(j).and_then(|r| r.get(j)),
                qdd.get(j),
            ) else {
                continue;
            };
            if !(gj.abs() + mjj * a.abs() <= *lim) {
                return Err(MoveError::Torque(j as u8));
            }
        }
        Ok(())
    }

    /// Moves waiting in the queue, and whether one is playing.
    pub fn queue_status(&self) -> (usize, bool) {
        (self.queue.pending(), self.queue.is_busy())
    }

    /// Streams one set-point (replacing queued moves as the source until
    /// [`stop_streaming`](Self::stop_streaming)); feeds the set-point
    /// watchdog (on by default: `setpoint_timeout` 20 ms).
    ///
    /// # Errors
    /// [`MoveError::NotRunning`] unless running; a non-finite set-point, or
    /// one outside the position range or beyond the speed or acceleration
    /// limits ([`MoveError`]). A refused set-point does not feed the
    /// watchdog.
    pub fn stream_setpoint(&mut self, setpoint: Reference<N>) -> Result<(), MoveError<N>> {
        if self.state != SafetyState::Running {
            return Err(MoveError::NotRunning);
        }
        self.check_setpoint(&setpoint.q, &setpoint.qd, &setpoint.qdd)?;
        self.source = Source::Stream { setpoint, age: 0 };
        Ok(())
    }

    /// Feeds the measured bridge supply voltage, V, for the next step: the
    /// drives compute their duty from it, and the supervisor checks it
    /// against `supply_voltage` (when that is set, a step without a fresh
    /// value counts as undervoltage). Call it once per period, before
    /// [`step`](Self::step).
    pub fn set_supply_voltage(&mut self, volts: f32) {
        self.supply = Some(volts);
    }

    /// Returns to queued moves, holding at the last streamed position.
    pub fn stop_streaming(&mut self) {
        if let Source::Stream { setpoint, .. } = self.source {
            self.queue.clear(setpoint.q);
        }
        self.source = Source::Queue;
    }

    /// Changes the control law at once (gains validated).
    ///
    /// # Errors
    /// [`ConfigError::Gains`].
    pub fn set_mode(&mut self, mode: ControlMode<N>) -> Result<(), ConfigError> {
        if !mode.is_valid() {
            return Err(ConfigError::Gains);
        }
        self.mode = mode;
        Ok(())
    }

    /// The safety state.
    pub fn state(&self) -> SafetyState {
        self.state
    }

    /// The supervisor (faults, first fault, active conditions).
    pub fn supervisor(&self) -> &Supervisor<N> {
        &self.supervisor
    }

    /// The telemetry buffer.
    pub fn telemetry(&mut self) -> &mut Telemetry<N, L> {
        &mut self.telemetry
    }

    /// The model.
    pub fn model(&self) -> &Model<f32, N> {
        self.model.model()
    }

    /// Tells the model about a payload on the last link (a part picked up,
    /// a tool changed), or its removal with `None`, from the next step on:
    /// the computed torques then include its weight and inertia. O(1); safe
    /// to call between steps (e.g. from a lower-priority command handler
    /// that shares the controller with the timer interrupt).
    ///
    /// # Errors
    /// [`ModelChangeError::Fixed`] for a model borrowed from flash; the
    /// model's refusal (non-finite numbers, negative mass or radius). The
    /// previous payload stays in force.
    pub fn set_payload(&mut self, payload: Option<Payload<f32>>) -> Result<(), ModelChangeError> {
        let model = self.model.model_mut().ok_or(ModelChangeError::Fixed)?;
        Ok(model.set_payload(payload)?)
    }

    /// The last measured (or coasted) joint states.
    pub fn measured(&self) -> &[JointState; N] {
        &self.measured
    }

    /// The reference of the last step.
    pub fn reference(&self) -> &Reference<N> {
        &self.reference
    }

    /// The control period, s.
    pub fn period(&self) -> f32 {
        self.period
    }

    /// One control period; call it from the timer interrupt (or a loop that
    /// waits for it). Reads every sensor, advances the reference, computes
    /// the torques, runs the supervisor, then commands every drive (or
    /// disables them). `elapsed_ticks` is the measured duration of the
    /// previous call in the caller's ticks (e.g. DWT cycles), checked against
    /// the configured deadline; pass 0 if not measured.
    ///
    /// `sensors` and `actuators` are arrays `[S; N]` or tuples of up to 8
    /// different types (see [`crate::joints`]). The same step in three
    /// calls, for a sensor read that must not block (async/DMA SPI), is
    /// [`sense`](Self::sense) (or your own reads), [`compute`](Self::compute),
    /// [`actuate`](Self::actuate); `step` is exactly their composition.
    ///
    /// Never panics, never allocates; `f32` only, no division on the usual
    /// path. Cost: one inverse-dynamics call (computed torque) or one gravity
    /// call (gravity PD), plus O(N). Measured on the emulated Cortex-M4F
    /// (`scripts/target.sh qemu`, libm trig, mean over a closed-loop move,
    /// the demo's drivers and mock SPI/counter/PWM included): planar 2R
    /// 2 035 instructions, of which 546 are the dynamics stage; PUMA 560
    /// 7 126, of which 2 770 are the dynamics stage (inverse dynamics with
    /// the controller's friction), 2 350 the sense stage (six AS5047P reads
    /// at 350, 168 of each the mock SPI) and 834 the actuate stage (six
    /// motor commands at 120, mock PWM and pins included). The split by
    /// [`StepStage`] is [`step_with_probe`](Self::step_with_probe)'s (`stage_*`
    /// in `ci/expected/qemu-icount.txt`, which holds the current figures).
    #[inline]
    pub fn step<S, A>(
        &mut self,
        sensors: &mut S,
        actuators: &mut A,
        elapsed_ticks: u32,
    ) -> StepStatus<N>
    where
        S: JointSensors<N>,
        A: JointActuators<N>,
    {
        self.step_with_probe(sensors, actuators, elapsed_ticks, &mut NoProbe)
    }

    /// [`step`](Self::step), telling `probe` when each [`StepStage`] ends (for
    /// profiling: a probe that reads a cycle counter splits the step's cost
    /// by stage). With [`NoProbe`] it is `step`.
    pub fn step_with_probe<S, A, P>(
        &mut self,
        sensors: &mut S,
        actuators: &mut A,
        elapsed_ticks: u32,
        probe: &mut P,
    ) -> StepStatus<N>
    where
        S: JointSensors<N>,
        A: JointActuators<N>,
        P: StepProbe,
    {
        let computed =
            self.compute_from(|j| sensors.read_joint(j), actuators, elapsed_ticks, probe);
        self.drive_and_record(actuators, computed, probe)
    }

    /// Step, part 1 of 3: reads every sensor, joint 0 first
    /// ([`JointSensors::read_all`]); changes nothing in the controller. With
    /// async sensors, build the same array yourself instead (e.g.
    /// `JointEncoder::sense_async`
    /// per joint, feature `embedded-hal-async`), so the bus transfers can
    /// overlap other work.
    pub fn sense<S: JointSensors<N>>(&self, sensors: &mut S) -> [SensorReading; N] {
        sensors.read_all()
    }

    /// Step, part 2 of 3: from this period's sensor readings, everything
    /// [`step`](Self::step) does between the read and the drive commands:
    /// stale-reading check and coasting of failed reads, the model
    /// observer, the drives' inputs (the supply voltage fed, each gate
    /// driver's fault input read from `actuators`), the reference, the
    /// control law and the supervisor (which checks the sensors' own
    /// readings, not the observer's estimate). Pass the result to
    /// [`actuate`](Self::actuate) in the same period.
    ///
    /// `elapsed_ticks` as for [`step`](Self::step).
    pub fn compute<A: JointActuators<N>>(
        &mut self,
        readings: &[SensorReading; N],
        actuators: &mut A,
        elapsed_ticks: u32,
    ) -> Computed<N> {
        self.compute_from(
            |j| match readings.get(j) {
                Some(r) => *r,
                None => SensorReading::failed(SensorErrorKind::Other),
            },
            actuators,
            elapsed_ticks,
            &mut NoProbe,
        )
    }

    /// Step, part 3 of 3: commands every drive with the torques of
    /// `computed` (or engages the brakes and disables them when torque is
    /// off), then records telemetry and returns the step's status. A
    /// `computed` from an earlier [`compute`](Self::compute) than the last
    /// one is refused: an [`FaultKind::Actuator`] fault is latched and
    /// torque removed.
    pub fn actuate<A: JointActuators<N>>(
        &mut self,
        actuators: &mut A,
        mut computed: Computed<N>,
    ) -> StepStatus<N> {
        if computed.step != self.step_count {
            let stale = Fault {
                kind: FaultKind::Actuator,
                joint: None,
                sensor_error: None,
            };
            let _ = self.supervisor.latch(stale);
            self.react(Reaction::TorqueOff);
            computed.tripped = computed.tripped.or(Some(stale));
        }
        self.drive_and_record(actuators, computed, &mut NoProbe)
    }

    /// Parts 1 (through `read`) and 2 of the step.
    #[inline(always)]
    fn compute_from<A: JointActuators<N>, P: StepProbe>(
        &mut self,
        read: impl FnMut(usize) -> SensorReading,
        actuators: &mut A,
        elapsed_ticks: u32,
        probe: &mut P,
    ) -> Computed<N> {
        self.step_count = self.step_count.wrapping_add(1);
        // 1. Sense; a failed read coasts on the last estimate.
        let sensor_error = self.ingest(read);
        probe.stage_done(StepStage::Sense);
        // The supervisor checks the sensors' own readings (a sensor fault
        // must not hide behind the model's estimate); the law uses the
        // estimate.
        let (q_sensed, qd_sensed) = (
            self.measured.map(|m| m.position),
            self.measured.map(|m| m.velocity),
        );
        if let Some(o) = self.observer.get_mut() {
            o.estimate(&mut self.measured, &sensor_error.map(|e| e.is_none()));
        }
        let q: [f32; N] = self.measured.map(|m| m.position);
        let qd: [f32; N] = self.measured.map(|m| m.velocity);
        probe.stage_done(StepStage::Estimate);
        // Drive-side inputs: supply voltage and gate-driver faults.
        let supply = self.supply.take();
        let driver_fault = actuators.drive_inputs(supply);
        probe.stage_done(StepStage::DriveInputs);

        // 2. Reference.
        let (tracking, stop_done) = self.advance_reference(&q);
        probe.stage_done(StepStage::Reference);

        // 3. Control law.
        let mut tau = [0.0f32; N];
        // Saturation as the supervisor sees it: the drive's report of the
        // previous step, or a clamp in this one.
        let mut saturated = self.saturated;
        // Only read by the supervisor while tracking.
        let mut command_finite = true;
        if tracking {
            self.control_law(&q, &qd, &mut tau, probe);
        }
        probe.stage_done(StepStage::Law);
        if tracking {
            command_finite = self.clamp_torques(&mut tau, &mut saturated);
        }
        probe.stage_done(StepStage::Clamp);

        // 4. Supervise.
        let setpoint_age = match (self.state, self.source) {
            (SafetyState::Running, Source::Stream { age, .. }) => Some(age),
            _ => None,
        };
        let obs = Observation {
            sensor_error: &sensor_error,
            q: &q_sensed,
            qd: &qd_sensed,
            q_ref: if tracking {
                Some(&self.reference.q)
            } else {
                None
            },
            command_finite,
            saturated: &saturated,
            setpoint_age,
            elapsed_ticks,
            driver_fault: &driver_fault,
            supply,
        };
        let tripped = self.supervisor.check(&obs);
        if let Some((_, reaction)) = tripped {
            self.react(reaction);
        }
        if stop_done && self.state == SafetyState::Stopping {
            self.state = SafetyState::TorqueOff;
            self.stop = None;
        }
        probe.stage_done(StepStage::Supervise);

        Computed {
            step: self.step_count,
            tracking,
            tripped: tripped.map(|(f, _)| f),
            tau,
        }
    }

    /// Part 3 of the step: drive, feed the observer, record.
    #[inline(always)]
    fn drive_and_record<A: JointActuators<N>, P: StepProbe>(
        &mut self,
        actuators: &mut A,
        computed: Computed<N>,
        probe: &mut P,
    ) -> StepStatus<N> {
        let Computed {
            tracking,
            tripped,
            mut tau,
            ..
        } = computed;
        // The state the law used (`compute` left it in `measured`).
        let q: [f32; N] = self.measured.map(|m| m.position);
        let qd: [f32; N] = self.measured.map(|m| m.velocity);
        self.drive(actuators, &mut tau, &qd);
        if let Some(o) = self.observer.get_mut() {
            let driven = matches!(self.state, SafetyState::Running | SafetyState::Stopping);
            o.applied(&tau, driven && tracking);
        }
        probe.stage_done(StepStage::Actuate);

        let mut error = [0.0f32; N];
        if tracking {
            for ((e, r), m) in error.iter_mut().zip(self.reference.q.iter()).zip(q.iter()) {
                *e = r - m;
            }
        }
        let faults = self.supervisor.faults();
        self.telemetry.record_ref(&SampleRef {
            step: self.step_count,
            q: &q,
            qd: &qd,
            q_ref: &self.reference.q,
            tau: &tau,
            state: self.state,
            faults,
        });
        probe.stage_done(StepStage::Telemetry);
        StepStatus {
            state: self.state,
            tripped,
            faults,
            tau,
            error,
        }
    }

    /// Reads every sensor; a failed read coasts the measured state. A
    /// reading frozen while the (previous step's) reference moves the
    /// sensor by ≥ 2 counts per period is a failed read of kind
    /// [`SensorErrorKind::Stale`] once it has lasted `stale_reads` reads.
    #[inline(always)]
    fn ingest(
        &mut self,
        mut read: impl FnMut(usize) -> SensorReading,
    ) -> [Option<SensorErrorKind>; N] {
        let dt = self.period;
        let moving = matches!(self.state, SafetyState::Running | SafetyState::Stopping);
        let mut sensor_error: [Option<SensorErrorKind>; N] = [None; N];
        for (((j, m), (err, (ok, homed))), (stale, qd_ref)) in (0..N)
            .zip(self.measured.iter_mut())
            .zip(
                sensor_error
                    .iter_mut()
                    .zip(self.sensor_ok.iter_mut().zip(self.homed.iter_mut())),
            )
            .zip(
                self.stale_count
                    .iter_mut()
                    .zip(self.reference.qd.iter().zip(self.last_read.iter_mut())),
            )
        {
            let (qd_ref, last) = qd_ref;
            let reading = read(j);
            match reading.state {
                Ok(state) => {
                    // A bit-identical position while moving, at ≥ 2 counts
                    // per period at the reference speed (a sensor without a
                    // resolution is never stale). The cheap bit test first:
                    // a moving joint's reading changes, so the usual read
                    // stops there.
                    let same = state.position.to_bits() == last.to_bits();
                    *last = state.position;
                    let frozen = same
                        && moving
                        && reading
                            .resolution
                            .is_some_and(|r| qd_ref.abs() * dt >= 2.0 * r);
                    *stale = if frozen { stale.saturating_add(1) } else { 0 };
                    if *stale >= self.stale_reads {
                        *err = Some(SensorErrorKind::Stale);
                        *ok = false;
                        m.position += m.velocity * dt;
                    } else {
                        *m = state;
                        *ok = true;
                    }
                }
                Err(kind) => {
                    *err = Some(kind);
                    *ok = false;
                    *stale = 0;
                    m.position += m.velocity * dt;
                }
            }
            *homed = reading.homed;
        }
        sensor_error
    }

    /// The reference of this step; returns (tracking, stop complete).
    #[inline(always)]
    fn advance_reference(&mut self, q: &[f32; N]) -> (bool, bool) {
        let dt = self.period;
        if self.resync && self.state == SafetyState::Running {
            self.queue.rehold(*q);
            self.source = Source::Queue;
            self.resync = false;
            if let Some(o) = self.observer.get_mut() {
                o.clear_disturbance();
            }
        }
        let mut stop_done = false;
        let tracking = match self.state {
            SafetyState::Running => {
                self.reference = match &mut self.source {
                    Source::Queue => self.queue.next_sample(dt),
                    Source::Stream { setpoint, age } => {
                        *age = age.saturating_add(1);
                        *setpoint
                    }
                };
                true
            }
            SafetyState::Stopping => match &mut self.stop {
                Some(stop) => {
                    let (r, done) = stop.next(dt);
                    self.reference = r;
                    stop_done = done;
                    true
                }
                None => false,
            },
            SafetyState::Disarmed | SafetyState::TorqueOff => false,
        };
        if !tracking {
            self.reference = Reference::hold(*q);
        }
        (tracking, stop_done)
    }

    /// Clamps each torque to its limit (marking it saturated); returns
    /// whether the reference and every torque *before* the clamp are finite
    /// (±∞ from the law is a numerical failure, not full torque).
    #[inline(always)]
    fn clamp_torques(&self, tau: &mut [f32; N], saturated: &mut [bool; N]) -> bool {
        // Σ τ·0 is ±0 exactly when every τ is finite (see `all_finite`).
        let mut tau_nan = 0.0f32;
        for ((t, s), lim) in tau
            .iter_mut()
            .zip(saturated.iter_mut())
            .zip(self.torque_limit.iter())
        {
            tau_nan += *t * 0.0;
            if t.abs() > *lim {
                *s = true;
                // Not `clamp`, which has a panic path; NaN never gets here.
                *t = if *t > 0.0 { *lim } else { -*lim };
            }
        }
        (tau_nan == 0.0) & self.reference.is_finite()
    }

    /// Commands every drive (running or stopping; the brakes are released
    /// after the first step that holds), or engages the brakes and then
    /// disables every drive.
    #[inline(always)]
    fn drive<A: JointActuators<N>>(
        &mut self,
        actuators: &mut A,
        tau: &mut [f32; N],
        qd: &[f32; N],
    ) {
        let drive = matches!(self.state, SafetyState::Running | SafetyState::Stopping);
        if drive {
            let mut failed = actuators.set_torques(tau, qd, &mut self.saturated).err();
            if failed.is_none() && !self.brakes_released {
                // Armed and holding: now the brakes may let go.
                failed = (0..N).position(|j| actuators.release_brake(j).is_err());
                self.brakes_released = failed.is_none();
            }
            if let Some(j) = failed {
                let _ = self.supervisor.latch(Fault {
                    kind: FaultKind::Actuator,
                    joint: Some(j as u8),
                    sensor_error: None,
                });
                self.react(Reaction::TorqueOff);
            }
        }
        if !matches!(self.state, SafetyState::Running | SafetyState::Stopping) {
            *tau = [0.0; N];
            self.saturated = [false; N];
            self.brakes_released = false;
            // Brake first, then torque off: a loaded arm is never left
            // without either.
            for j in 0..N {
                let _ = actuators.engage_brake(j);
                let _ = actuators.disable(j);
            }
        }
    }

    fn react(&mut self, reaction: Reaction) {
        match (reaction, self.state) {
            (Reaction::TorqueOff, _) => {
                self.state = SafetyState::TorqueOff;
                self.stop = None;
            }
            (Reaction::ControlledStop, SafetyState::Running) => {
                self.state = SafetyState::Stopping;
                self.stop = Some(self.plan_stop());
            }
            (Reaction::ControlledStop, SafetyState::Disarmed) => {
                self.state = SafetyState::TorqueOff;
            }
            (Reaction::ControlledStop, _) => {}
        }
        #[cfg(feature = "defmt")]
        defmt::info!("safety state -> {}", self.state);
    }

    /// A stop from the measured state (speed bounded by the speed limit), at
    /// the configured deceleration or
    /// what the torque allows there, whichever is lower. Runs once per stop
    /// (one mass-matrix and one gravity evaluation).
    #[inline(never)]
    fn plan_stop(&mut self) -> StopRamp<N> {
        let q = self.measured.map(|m| m.position);
        // The measured speed, bounded by the speed limit: a glitch that
        // makes the estimate spike must not send the stop reference flying.
        let speed_limits = self.supervisor.config().speed_limits;
        let mut qd = self.measured.map(|m| m.velocity);
        for (v, lim) in qd.iter_mut().zip(speed_limits.iter()) {
            if let Some(l) = lim {
                if *v > *l {
                    *v = *l;
                } else if *v < -*l {
                    *v = -*l;
                }
            }
        }
        let limits = self.supervisor.config().torque_limits;
        let available = stop_deceleration_from_torque(
            self.model.model(),
            &mut self.data,
            &limits,
            &q,
            f32::INFINITY,
        );
        let mut decel = self.stop_decel;
        for (d, a) in decel.iter_mut().zip(available.iter()) {
            if *a < *d {
                *d = *a;
            }
        }
        StopRamp::new(
            &Reference {
                q,
                qd,
                qdd: [0.0; N],
            },
            decel,
            self.stop_hold_steps,
        )
    }

    fn control_law<P: StepProbe>(
        &mut self,
        q: &[f32; N],
        qd: &[f32; N],
        tau: &mut [f32; N],
        probe: &mut P,
    ) {
        let r = &self.reference;
        let mut q_dyn = *q;
        for (x, rev) in q_dyn.iter_mut().zip(self.revolute.iter()) {
            if *rev {
                *x = wrap_pi(*x);
            }
        }
        match &self.mode {
            ControlMode::ComputedTorque(g) => {
                let mut qdd = r.qdd;
                for (i, a) in qdd.iter_mut().enumerate() {
                    let (Some(rq), Some(rqd), Some(mq), Some(mqd), Some(kp), Some(kd)) = (
                        r.q.get(i),
                        r.qd.get(i),
                        q.get(i),
                        qd.get(i),
                        g.kp.get(i),
                        g.kd.get(i),
                    ) else {
                        continue;
                    };
                    *a += kp * (rq - mq) + kd * (rqd - mqd);
                }
                if let Some(o) = self.observer.get() {
                    o.compensate(&mut qdd);
                }
                probe.stage_done(StepStage::Law);
                *tau = *inverse_dynamics(
                    self.model.model(),
                    &mut self.data,
                    &q_dyn,
                    qd,
                    &qdd,
                    self.friction,
                );
                probe.stage_done(StepStage::Dynamics);
                if let Some(o) = self.observer.get_mut() {
                    o.commanded(&qdd, tau);
                }
            }
            ControlMode::GravityPd(g) | ControlMode::Pd(g) => {
                probe.stage_done(StepStage::Law);
                let grav = if matches!(self.mode, ControlMode::GravityPd(_)) {
                    *gravity_torques(self.model.model(), &mut self.data, &q_dyn)
                } else {
                    [0.0; N]
                };
                probe.stage_done(StepStage::Dynamics);
                for (i, t) in tau.iter_mut().enumerate() {
                    let (Some(rq), Some(rqd), Some(mq), Some(mqd), Some(kp), Some(kd), Some(gg)) = (
                        r.q.get(i),
                        r.qd.get(i),
                        q.get(i),
                        qd.get(i),
                        g.kp.get(i),
                        g.kd.get(i),
                        grav.get(i),
                    ) else {
                        continue;
                    };
                    *t = kp * (rq - mq) + kd * (rqd - mqd) + gg;
                }
                if let Some(o) = self.observer.get_mut() {
                    o.commanded(&[0.0; N], &grav);
                }
            }
        }
    }
}

/// The online estimator's way into the model (see
/// [`OnlineEstimator`](super::OnlineEstimator)); kept apart from the step.
impl<const N: usize, const Q: usize, const L: usize, O: ObserverStorage<N>, M: ModelStorage<N>>
    Controller<N, Q, L, O, M>
{
    /// Replaces joint `joint`'s friction in the model from the next step on
    /// (a re-estimated coefficient): the computed torques then compensate
    /// it. O(N); safe to call between steps.
    ///
    /// # Errors
    /// [`ModelChangeError::Fixed`] for a model borrowed from flash; the
    /// model's refusal (non-finite or negative numbers, a joint out of
    /// range). The previous friction stays in force.
    pub fn set_friction(
        &mut self,
        joint: usize,
        friction: gearbot_core::Friction<f32>,
    ) -> Result<(), ModelChangeError> {
        let model = self.model.model_mut().ok_or(ModelChangeError::Fixed)?;
        Ok(model.set_friction(joint, friction)?)
    }

    /// Whether the model can change ([`set_payload`](Self::set_payload),
    /// [`set_friction`](Self::set_friction)): `false` for one borrowed from
    /// flash.
    pub const fn model_is_changeable(&self) -> bool {
        M::CHANGEABLE
    }

    /// The same controller, state and all, with its model copied into its
    /// own RAM (from flash, say) so that it can change: before
    /// [`set_payload`](Self::set_payload), [`set_friction`](Self::set_friction)
    /// or an adapting [`OnlineEstimator`](super::OnlineEstimator) on a
    /// controller that borrows a fixed model. Nothing else changes.
    pub fn into_owned_model(self) -> Controller<N, Q, L, O, Model<f32, N>> {
        let Self {
            model,
            data,
            period,
            mode,
            friction,
            revolute,
            torque_limit,
            stop_decel,
            stop_hold_steps,
            supervisor,
            queue,
            source,
            state,
            resync,
            stop,
            measured,
            reference,
            saturated,
            step_count,
            telemetry,
            supply,
            brakes_released,
            sensor_ok,
            homed,
            queue_end,
            stale_count,
            stale_reads,
            last_read,
            observer,
            commissioned,
        } = self;
        Controller {
            model: model.model().clone(),
            data,
            period,
            mode,
            friction,
            revolute,
            torque_limit,
            stop_decel,
            stop_hold_steps,
            supervisor,
            queue,
            source,
            state,
            resync,
            stop,
            measured,
            reference,
            saturated,
            step_count,
            telemetry,
            supply,
            brakes_released,
            sensor_ok,
            homed,
            queue_end,
            stale_count,
            stale_reads,
            last_read,
            observer,
            commissioned,
        }
    }
}
