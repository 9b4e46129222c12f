//! StepStage boundaries of [`Controller::step`](super::Controller::step), for
//! profiling: [`Controller::step_with_probe`](super::Controller::step_with_probe)
//! calls [`StepProbe::stage_done`] after each stage, so a probe that reads a
//! cycle counter attributes the step's cost stage by stage (the QEMU demo's
//! `@icount ... stage_*` figures). [`NoProbe`] does nothing and compiles away:
//! [`step`](super::Controller::step) is `step_with_probe` with it.

/// The stages of one control step, in the order they run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[repr(u8)]
pub enum StepStage {
    /// Every sensor read (the drivers' bus transfers included), the stale
    /// check, coasting on a failed read.
    Sense = 0,
    /// The model observers' estimate (with [`StateEstimator::Model`](crate::sensing::StateEstimator::Model)).
    Estimate = 1,
    /// Supply voltage to the drives, their gate-driver fault inputs.
    DriveInputs = 2,
    /// The reference: the queued move's sample, a streamed set-point, or the
    /// controlled stop's ramp.
    Reference = 3,
    /// The control law around the dynamics: the feedback terms, the
    /// angle wrap, the observer's compensation and bookkeeping.
    Law = 4,
    /// The model call of the law: inverse dynamics (computed torque) or
    /// gravity (gravity PD).
    Dynamics = 5,
    /// Torque clamp and the finiteness check of the command.
    Clamp = 6,
    /// The supervisor's checks and the reaction to a fault.
    Supervise = 7,
    /// The drive commands (or brake and disable).
    Actuate = 8,
    /// The tracking error, the telemetry record, the step's status.
    Telemetry = 9,
}

impl StepStage {
    /// Number of stages.
    pub const COUNT: usize = 10;
    /// Every stage, in order.
    pub const ALL: [StepStage; StepStage::COUNT] = [
        StepStage::Sense,
        StepStage::Estimate,
        StepStage::DriveInputs,
        StepStage::Reference,
        StepStage::Law,
        StepStage::Dynamics,
        StepStage::Clamp,
        StepStage::Supervise,
        StepStage::Actuate,
        StepStage::Telemetry,
    ];
    /// A short snake_case name (`sense`, `law`, ...).
    pub const fn name(self) -> &'static str {
        match self {
            StepStage::Sense => "sense",
            StepStage::Estimate => "estimate",
            StepStage::DriveInputs => "drive_inputs",
            StepStage::Reference => "reference",
            StepStage::Law => "law",
            StepStage::Dynamics => "dynamics",
            StepStage::Clamp => "clamp",
            StepStage::Supervise => "supervise",
            StepStage::Actuate => "actuate",
            StepStage::Telemetry => "telemetry",
        }
    }
}

/// Told when each [`StepStage`] of a step ends (a stage may end more than
/// once in a step: [`StepStage::Law`] is told before and after
/// [`StepStage::Dynamics`]; a probe adds up the time since the last call).
pub trait StepProbe {
    /// `stage` has just ended (the next one starts now).
    fn stage_done(&mut self, stage: StepStage);
}

/// The probe that does nothing.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoProbe;

impl StepProbe for NoProbe {
    #[inline(always)]
    fn stage_done(&mut self, _stage: StepStage) {}
}
