//! Scenario files: what to simulate (robot, trajectory, gains, rates,
//! drive, sensors, supervisor limits, timed events and injected faults).
//! The format is documented in `host-sim/README.md`; [`Scenario::resolve`]
//! fills every default and inlines the robot so that the written-out
//! resolved scenario reproduces the run exactly.

use crate::error::FileError;
use crate::plant::MotorParams;
use crate::presets::preset_file;
use crate::robot_file::num::checked;
use crate::robot_file::{AnySpec, PayloadFile, RobotFile, Source};
use crate::traj::{planar_ik, tip_ik, ElbowKind, ProfileKind};
use serde::de::{self, SeqAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::fmt;
use std::path::{Path, PathBuf};
use toml::Spanned;

/// A number for every joint, or one number for all of them.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct PerJoint(pub Vec<f64>);

impl PerJoint {
    /// The value for joint `j` (a single value applies to all).
    pub fn get(&self, j: usize) -> f64 {
        match self.0.as_slice() {
            [one] => *one,
            v => v.get(j).copied().unwrap_or(f64::NAN),
        }
    }
    fn check(&self, n: usize, what: &str) -> Result<(), String> {
        match self.0.len() {
            1 => Ok(()),
            l if l == n => Ok(()),
            l => Err(format!(
                "`{what}` has {l} values: give one for all joints or one per joint ({n})"
            )),
        }
    }
    fn expand(&self, n: usize) -> Self {
        PerJoint((0..n).map(|j| self.get(j)).collect())
    }
}

impl Serialize for PerJoint {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.0.serialize(s)
    }
}

impl<'de> Deserialize<'de> for PerJoint {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = PerJoint;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a number or an array of numbers (one per joint)")
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<PerJoint, E> {
                checked(v).map(|v| PerJoint(vec![v])).map_err(E::custom)
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<PerJoint, E> {
                Ok(PerJoint(vec![v as f64]))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<PerJoint, E> {
                Ok(PerJoint(vec![v as f64]))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut a: A) -> Result<PerJoint, A::Error> {
                let mut v = Vec::new();
                while let Some(x) = a.next_element::<f64>()? {
                    v.push(checked(x).map_err(de::Error::custom)?);
                }
                Ok(PerJoint(v))
            }
        }
        d.deserialize_any(V)
    }
}

/// Which robot.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RobotSource {
    /// A preset name (`planar_2r`, `planar_2r_4`…, `puma560`, `gantry`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preset: Option<String>,
    /// A robot file, relative to the scenario's folder.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub file: Option<PathBuf>,
    /// The robot itself (what `resolve` writes).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inline: Option<RobotFile>,
}

/// One point-to-point move.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MoveSpec {
    /// Joint target, rad (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[serde(deserialize_with = "crate::robot_file::num::opt_vec")]
    pub target: Option<Vec<f64>>,
    /// Or a tip target in the base frame, m: `[x, y]` for a planar 2R arm
    /// (closed-form IK), `[x, y, z]` for any arm (damped least squares from
    /// the previous position; the tip is the last link's frame origin).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[serde(deserialize_with = "crate::robot_file::num::opt_vec")]
    pub tip: Option<Vec<f64>>,
    /// Elbow for a planar `tip` (default down).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub elbow: Option<ElbowKind>,
    /// Duration, s.
    #[serde(deserialize_with = "crate::robot_file::num::scalar")]
    pub duration: f64,
    /// Blend (default zero-jerk).
    #[serde(default)]
    pub profile: ProfileKind,
}

/// The trajectory: moves played one after the other from `start_time`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrajectorySpec {
    /// Start position, rad (m) (default: the preset move's start for the
    /// planar arm, else zeros).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[serde(deserialize_with = "crate::robot_file::num::opt_vec")]
    pub initial: Option<Vec<f64>>,
    /// Or the start tip position, m, as for [`MoveSpec::tip`] (the
    /// iterative solution starts from zeros).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[serde(deserialize_with = "crate::robot_file::num::opt_vec")]
    pub initial_tip: Option<Vec<f64>>,
    /// When the first move starts, s.
    #[serde(default)]
    #[serde(deserialize_with = "crate::robot_file::num::scalar")]
    pub start_time: f64,
    /// `false`: moves are queued in the firmware; `true`: the host
    /// streams a set-point every period (needed for the set-point watchdog).
    #[serde(default)]
    pub stream: bool,
    /// The moves.
    #[serde(default)]
    pub moves: Vec<MoveSpec>,
    /// A periodic excitation (`host-sim excite` writes it) played, streamed,
    /// after the moves; it starts at rest at its `center`, where the moves
    /// (or `initial`) must end.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub excitation: Option<ExcitationSpec>,
}

/// A Fourier-series excitation (gearbot-fw's `FourierTrajectory`):
/// `q_j(t) = center_j + Σ_l [a_jl sin(lωt) + b_jl (1 − cos(lωt))] / (lω)`,
/// `ω = 2π / period`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExcitationSpec {
    /// Period, s.
    pub period: f64,
    /// Repetitions.
    pub periods: u32,
    /// Start (centre) position per joint, rad (m).
    pub center: Vec<f64>,
    /// Per joint, the speed's cosine coefficients, rad/s (m/s).
    pub a: Vec<Vec<f64>>,
    /// Per joint, the speed's sine coefficients, rad/s (m/s).
    pub b: Vec<Vec<f64>>,
}

impl ExcitationSpec {
    /// The firmware's trajectory (f32), checked.
    ///
    /// # Errors
    /// Shape (joints, harmonics) or the firmware's own validation.
    pub fn to_fw<const N: usize>(
        &self,
    ) -> Result<gearbot_fw::trajectory::FourierTrajectory<N>, String> {
        use gearbot_fw::trajectory::{FourierTrajectory, MAX_HARMONICS};
        let h = self.a.first().map_or(0, Vec::len);
        if self.center.len() != N || self.a.len() != N || self.b.len() != N {
            return Err(format!("center, a and b need one entry per joint ({N})"));
        }
        if h == 0 || h > MAX_HARMONICS || self.a.iter().chain(&self.b).any(|r| r.len() != h) {
            return Err(format!(
                "every row of a and b needs the same number of harmonics, 1 … {MAX_HARMONICS}"
            ));
        }
        let row = |r: &Vec<f64>| -> [f32; MAX_HARMONICS] {
            core::array::from_fn(|l| r.get(l).map_or(0.0, |&x| x as f32))
        };
        let t = FourierTrajectory {
            q0: core::array::from_fn(|j| self.center[j] as f32),
            period: self.period as f32,
            harmonics: h,
            a: core::array::from_fn(|j| row(&self.a[j])),
            b: core::array::from_fn(|j| row(&self.b[j])),
        };
        t.validate().map_err(|e| format!("{e:?}"))?;
        Ok(t)
    }
}

/// The control law.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ModeSpec {
    /// `τ = ID(q, qd, qdd_ref + Kp e + Kd ė)`.
    #[default]
    ComputedTorque,
    /// `τ = Kp e + Kd ė + g(q)`.
    GravityPd,
    /// `τ = Kp e + Kd ė`.
    Pd,
}

/// Controller settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControlSpec {
    /// Control law.
    #[serde(default)]
    pub mode: ModeSpec,
    /// Control rate, Hz.
    #[serde(default = "d_control_rate")]
    #[serde(deserialize_with = "crate::robot_file::num::scalar")]
    pub rate_hz: f64,
    /// Proportional gain (1/s² for computed torque, N·m/rad for PD).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kp: Option<PerJoint>,
    /// Derivative gain (1/s, or N·m·s/rad).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kd: Option<PerJoint>,
    /// Without `kp`/`kd`: critically damped error dynamics at this rate, rad/s.
    #[serde(default = "d_omega")]
    #[serde(deserialize_with = "crate::robot_file::num::scalar")]
    pub omega: f64,
    /// Friction compensation velocity scale, rad/s (0: no compensation).
    #[serde(default = "d_vscale")]
    #[serde(deserialize_with = "crate::robot_file::num::scalar")]
    pub friction_velocity_scale: f64,
    /// Apply each command one control period late.
    #[serde(default)]
    pub command_delay: bool,
    /// Speed observer natural frequency, rad/s.
    #[serde(default = "d_obs")]
    #[serde(deserialize_with = "crate::robot_file::num::scalar")]
    pub observer_bandwidth: f64,
    /// Speed observer damping ratio.
    #[serde(default = "d_one")]
    #[serde(deserialize_with = "crate::robot_file::num::scalar")]
    pub observer_damping: f64,
    /// Which speed estimate of the observer the controller uses.
    #[serde(default)]
    pub observer_output: ObserverOutput,
    /// Where the controller's joint state comes from (default: the model
    /// observer).
    #[serde(default)]
    pub estimator: EstimatorKind,
    /// Model observer bandwidth, rad/s (default: the firmware's rule,
    /// `ModelObserverConfig::recommended`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model_observer_bandwidth: Option<f64>,
    /// Model observer dead zone, encoder counts either side of the count
    /// (default 0.5: the count's own cell; 0: a linear observer).
    #[serde(default = "d_half")]
    pub model_observer_dead_zone: f64,
    /// Computed torque with the model observer: subtract its disturbance
    /// estimate from the commanded acceleration.
    #[serde(default = "d_true")]
    pub disturbance_compensation: bool,
    /// The firmware's online estimator of payload mass and joint friction
    /// (`[control.online]`; default: none, the firmware as without it).
    /// In-process firmware only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub online: Option<OnlineSpec>,
}

/// `[control.online]`: gearbot-fw's `OnlineEstimator` after every step
/// (see its docs). Bounds and priors in SI units; unset fields take
/// `OnlineConfig::adapt`'s defaults.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OnlineSpec {
    /// `adapt` (default: the model follows the estimate) or `observe`.
    #[serde(default)]
    pub mode: OnlineModeSpec,
    /// Radius of the payload sphere, m (≥ 0).
    #[serde(default)]
    pub payload_radius: f64,
    /// Its centre in the last link's frame, m.
    #[serde(default)]
    pub payload_position: [f64; 3],
    /// Largest payload the estimate may reach, kg (≥ 0).
    pub max_payload: f64,
    /// Largest viscous friction, N·m·s/rad (≥ 0).
    pub max_viscous: f64,
    /// Largest Coulomb friction, N·m (≥ 0).
    pub max_coulomb: f64,
    /// Forgetting factor per control period, in (0, 1].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub forgetting: Option<f64>,
    /// Rows of joints slower than this are skipped, rad/s (≥ 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_speed: Option<f64>,
    /// The estimator's signal filter, rad/s (> 0, ≤ 0.5 × control rate).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub filter_bandwidth: Option<f64>,
}

/// What the online estimator does with its estimate.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum OnlineModeSpec {
    /// The controller's payload and friction follow the estimate.
    #[default]
    Adapt,
    /// Estimate only.
    Observe,
}

impl OnlineSpec {
    /// The firmware's configuration.
    pub fn config(&self) -> gearbot_fw::control::OnlineConfig {
        use gearbot_fw::control::{OnlineConfig, OnlineMode, ParameterScale};
        let payload = gearbot_core::model::Payload {
            mass: 0.0,
            radius: self.payload_radius as f32,
            position: self.payload_position.map(|x| x as f32),
        };
        let upper = ParameterScale {
            mass: self.max_payload as f32,
            viscous: self.max_viscous as f32,
            coulomb: self.max_coulomb as f32,
        };
        let mut c = OnlineConfig::adapt(payload, upper);
        c.mode = match self.mode {
            OnlineModeSpec::Adapt => OnlineMode::Adapt,
            OnlineModeSpec::Observe => OnlineMode::Observe,
        };
        if let Some(f) = self.forgetting {
            c.forgetting = f as f32;
        }
        if let Some(v) = self.min_speed {
            c.min_speed = v as f32;
        }
        if let Some(w) = self.filter_bandwidth {
            c.filter_bandwidth = w as f32;
        }
        c
    }
}

/// The controller's state estimator.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum EstimatorKind {
    /// The firmware's model-based observer (`StateEstimator::Model`) on the
    /// encoder counts.
    #[default]
    Model,
    /// The encoders' own tracking loop (`observer_*` settings), as is.
    Pll,
}

fn d_half() -> f64 {
    0.5
}
fn d_true() -> bool {
    true
}

/// The firmware observer's speed output.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ObserverOutput {
    /// The rate of the position estimate (no lag at constant acceleration).
    #[default]
    Rate,
    /// The integrator state (smoother, lags).
    Integrator,
}

fn d_control_rate() -> f64 {
    1000.0
}
fn d_omega() -> f64 {
    30.0
}
fn d_vscale() -> f64 {
    0.01
}
fn d_obs() -> f64 {
    150.0
}
fn d_one() -> f64 {
    1.0
}

impl Default for ControlSpec {
    fn default() -> Self {
        toml::from_str("").unwrap_or_else(|_| unreachable!("all fields default"))
    }
}

/// Plant settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimSpec {
    /// Integration rate, Hz (an integer multiple of the control rate).
    #[serde(default = "d_sim_rate")]
    #[serde(deserialize_with = "crate::robot_file::num::scalar")]
    pub rate_hz: f64,
    /// Smooth-Coulomb velocity scale of the plant's friction, rad/s.
    #[serde(default = "d_vscale")]
    #[serde(deserialize_with = "crate::robot_file::num::scalar")]
    pub coulomb_velocity_scale: f64,
    /// Simulated time, s (default: end of the trajectory + 0.5 s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[serde(deserialize_with = "crate::robot_file::num::opt")]
    pub duration: Option<f64>,
    /// Compliant gearboxes (`[sim.gearbox]`; default: rigid).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gearbox: Option<GearboxSpec>,
    /// The plant's joint friction instead of the robot's (`[sim.friction]`;
    /// a worn gearbox the firmware's model does not know). Default: the
    /// robot's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub friction: Option<PlantFrictionSpec>,
}

/// `[sim.friction]`: per joint (one value for all, or one per joint).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantFrictionSpec {
    /// Viscous coefficient, N·m·s/rad (N·s/m) (≥ 0).
    pub viscous: PerJoint,
    /// Coulomb friction, both directions, N·m (N) (≥ 0).
    pub coulomb: PerJoint,
}

/// Gearbox backlash and torsional compliance of the simulated arm, per
/// joint (one value for all, or one per joint). See
/// [`crate::plant::Gearbox`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GearboxSpec {
    /// Total free play at the joint, rad (m) (≥ 0; 1 arcmin = 2.9e-4 rad).
    pub backlash: PerJoint,
    /// Torsional stiffness, N·m/rad (N/m) (> 0).
    pub stiffness: PerJoint,
    /// Torsional damping, N·m·s/rad (N·s/m) (≥ 0, default 0).
    #[serde(default = "d_zero_per_joint")]
    pub damping: PerJoint,
    /// Motor-side inertia at the joint, kg·m² (kg) (> 0; default: the
    /// model's rotor inertia `Σ count k² I_a` of the joint's drive).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub motor_inertia: Option<PerJoint>,
}

impl GearboxSpec {
    /// Every value in range, or the field and joint that is not.
    fn check_values(&self) -> Result<(), String> {
        let fields: [(&str, Option<&PerJoint>, bool); 4] = [
            ("backlash", Some(&self.backlash), true),
            ("stiffness", Some(&self.stiffness), false),
            ("damping", Some(&self.damping), true),
            ("motor_inertia", self.motor_inertia.as_ref(), false),
        ];
        for (name, values, zero_ok) in fields {
            for (j, v) in values.map_or(&[][..], |v| &v.0).iter().enumerate() {
                let ok = v.is_finite() && (*v > 0.0 || (zero_ok && *v == 0.0));
                if !ok {
                    let want = if zero_ok { ">= 0" } else { "> 0" };
                    return Err(format!(
                        "[sim.gearbox] {name}: joint {} has {v}, must be finite and {want}",
                        j + 1
                    ));
                }
            }
        }
        Ok(())
    }
}

fn d_zero_per_joint() -> PerJoint {
    PerJoint(vec![0.0])
}

fn d_sim_rate() -> f64 {
    10_000.0
}

impl Default for SimSpec {
    fn default() -> Self {
        toml::from_str("").unwrap_or_else(|_| unreachable!("all fields default"))
    }
}

/// Power stage and motors.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriveSpec {
    /// Bridge supply voltage, V (the firmware is configured with this).
    #[serde(default = "d_supply")]
    #[serde(deserialize_with = "crate::robot_file::num::scalar")]
    pub supply_voltage: f64,
    /// Source resistance: the supply sags by `R_s Σ|i|`, Ω.
    #[serde(default)]
    #[serde(deserialize_with = "crate::robot_file::num::scalar")]
    pub supply_resistance: f64,
    /// PWM counts at 100 % duty.
    #[serde(default = "d_duty")]
    pub pwm_max_duty: u16,
    /// Motor constants (one table for all joints, or an array of tables).
    #[serde(default = "d_motors")]
    pub motors: Vec<MotorParams>,
    /// Holding torque of a spring-applied brake on every joint, N·m (N):
    /// engaged while the firmware's brake pin is low. Absent: no brake
    /// (the arm coasts on torque off).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub brake_holding_torque: Option<f64>,
    /// Dynamic braking: the firmware shorts the windings on torque off.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub dynamic_braking: bool,
    /// Joints (0-based) whose motor leads are swapped on the board: the
    /// bridge turns the motor the other way from what the firmware
    /// commands, and the firmware is not told (its commissioning check
    /// must find it and refuse to arm).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub reversed_leads: Vec<usize>,
}

fn d_supply() -> f64 {
    48.0
}
fn d_duty() -> u16 {
    4200
}
fn d_motors() -> Vec<MotorParams> {
    vec![MotorParams {
        torque_constant: 3.0,
        back_emf_constant: 3.0,
        resistance: 0.1,
        inductance: 0.0,
        current_limit: 120.0,
    }]
}

impl Default for DriveSpec {
    fn default() -> Self {
        toml::from_str("").unwrap_or_else(|_| unreachable!("all fields default"))
    }
}

/// Encoder kind.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum SensorKind {
    /// AS5047P 14-bit magnetic encoder on SPI, on the motor shaft.
    #[default]
    As5047p,
    /// Quadrature encoder on a 16-bit hardware counter, on the motor shaft.
    Quadrature,
}

/// Where an encoder is mounted.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum SensorSide {
    /// On the motor shaft: the gear ratio multiplies the resolution, and
    /// the firmware's multi-turn tracking counts the motor's turns.
    #[default]
    Motor,
    /// On the joint (output) side: one encoder turn per joint turn.
    Joint,
}

/// Sensors.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorSpec {
    /// Encoder kind (all joints).
    #[serde(default)]
    pub kind: SensorKind,
    /// Where the encoders sit (all joints).
    #[serde(default)]
    pub side: SensorSide,
    /// Gaussian noise, LSB (AS5047P only).
    #[serde(default)]
    #[serde(deserialize_with = "crate::robot_file::num::scalar")]
    pub noise_lsb: f64,
    /// Edges per motor turn (quadrature only).
    #[serde(default = "d_cpr")]
    pub quadrature_counts_per_rev: u32,
}

fn d_cpr() -> u32 {
    4096
}

impl Default for SensorSpec {
    fn default() -> Self {
        toml::from_str("").unwrap_or_else(|_| unreachable!("all fields default"))
    }
}

/// Supervisor settings (the rest come from the robot's limits).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SupervisorSpec {
    /// Following-error bound, rad (m).
    #[serde(default = "d_fe")]
    #[serde(deserialize_with = "crate::robot_file::num::scalar")]
    pub following_error: f64,
    /// How long it must last, s.
    #[serde(default = "d_fe_time")]
    #[serde(deserialize_with = "crate::robot_file::num::scalar")]
    pub following_error_time: f64,
    /// How long saturation must last to trip, s.
    #[serde(default = "d_fe_time")]
    #[serde(deserialize_with = "crate::robot_file::num::scalar")]
    pub saturation_time: f64,
    /// Set-point watchdog, s (streaming only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[serde(deserialize_with = "crate::robot_file::num::opt")]
    pub setpoint_timeout: Option<f64>,
    /// Step deadline in ticks (the simulator reports 1 tick per step, or
    /// the injected overrun).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub deadline_ticks: Option<u32>,
    /// Consecutive failed sensor reads before the sensor fault trips.
    #[serde(default = "d_three")]
    pub sensor_failures: u16,
    /// Controlled-stop deceleration, rad/s².
    #[serde(default = "d_decel")]
    #[serde(deserialize_with = "crate::robot_file::num::scalar")]
    pub stop_deceleration: f64,
    /// Controlled-stop hold time, s.
    #[serde(default = "d_fe_time")]
    #[serde(deserialize_with = "crate::robot_file::num::scalar")]
    pub stop_hold: f64,
    /// Allowed supply range `[min, max]`, V, checked by the firmware on the
    /// voltage it is fed each step (absent: not checked).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub supply_range: Option<[f64; 2]>,
}

fn d_fe() -> f64 {
    0.1
}
fn d_fe_time() -> f64 {
    0.05
}
fn d_three() -> u16 {
    3
}
fn d_decel() -> f64 {
    10.0
}

impl Default for SupervisorSpec {
    fn default() -> Self {
        toml::from_str("").unwrap_or_else(|_| unreachable!("all fields default"))
    }
}

/// An injected fault.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FaultKindSpec {
    /// The encoder reading stops changing.
    EncoderFreeze,
    /// The encoder reading jumps by `counts`.
    EncoderJump,
    /// Replies with a wrong parity bit.
    EncoderParity,
    /// Replies with the error flag set.
    EncoderErrorFlag,
    /// The SPI transaction (or counter read) fails.
    SpiFailure,
    /// The host stops streaming set-points.
    SetpointStop,
    /// The supply drops to `voltage`.
    SupplySag,
    /// Each control step reports `ticks` elapsed ticks.
    DeadlineOverrun,
    /// The AS5047P's MISO line is stuck low: every frame reads `0x0000`.
    MisoStuckLow,
    /// The AS5047P's MISO line is stuck high: every frame reads `0xFFFF`.
    MisoStuckHigh,
    /// The magnet is too far: the AS5047P's DIAAGC reports MAGL.
    MagnetWeak,
    /// The gate driver of `joint` raises its fault output.
    DriverFault,
    /// The supply rises to `voltage` (regeneration into a supply that
    /// cannot sink current).
    SupplyOvervoltage,
}

/// A fault to inject.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultSpec {
    /// What.
    pub kind: FaultKindSpec,
    /// Which joint (0-based) for encoder faults (default 0).
    #[serde(default)]
    pub joint: usize,
    /// Jump size, motor counts.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub counts: Option<i64>,
    /// Sagged supply voltage, V.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[serde(deserialize_with = "crate::robot_file::num::opt")]
    pub voltage: Option<f64>,
    /// Reported step duration, ticks.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ticks: Option<u32>,
}

/// A timed event: exactly one of `payload`, `remove_payload`,
/// `disturbance`, `fault`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EventSpec {
    /// Start, s.
    #[serde(deserialize_with = "crate::robot_file::num::scalar")]
    pub at: f64,
    /// End, s (disturbances and faults; default: to the end of the run).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[serde(deserialize_with = "crate::robot_file::num::opt")]
    pub until: Option<f64>,
    /// A new payload on the last link of the simulated arm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub payload: Option<PayloadFile>,
    /// Remove the payload.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub remove_payload: bool,
    /// With `payload` / `remove_payload`: also tell the firmware
    /// (`Controller::set_payload`), as a gripper's command handler would;
    /// by default its model keeps the old payload.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub tell_firmware: bool,
    /// Extra joint torque on the plant, N·m (N), while active.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub disturbance: Option<PerJoint>,
    /// A fault, while active.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fault: Option<FaultSpec>,
}

/// A whole scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Name (the default output folder is `out/<name>`).
    #[serde(default = "d_name")]
    pub name: String,
    /// Seed of every random number (sensor noise).
    #[serde(default = "d_seed")]
    pub seed: u64,
    /// Output folder.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub output: Option<PathBuf>,
    /// The robot.
    #[serde(default)]
    pub robot: RobotSource,
    /// The trajectory.
    pub trajectory: Option<TrajectorySpec>,
    /// Controller.
    #[serde(default)]
    pub control: ControlSpec,
    /// Plant.
    #[serde(default)]
    pub sim: SimSpec,
    /// Drive.
    #[serde(default)]
    pub drive: DriveSpec,
    /// Sensors.
    #[serde(default)]
    pub sensor: SensorSpec,
    /// Supervisor.
    #[serde(default)]
    pub supervisor: SupervisorSpec,
    /// Timed events.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub events: Vec<Spanned<EventSpec>>,
}

fn d_name() -> String {
    "scenario".into()
}
fn d_seed() -> u64 {
    1
}

/// The default scenario (`run` with no file): the planar 2R with 3 planets
/// doing `PLANAR_2R_MOVE` under computed-torque control.
pub const DEFAULT_SCENARIO: &str = r#"# The README's default: the planar 2R arm, 3 planets per stage, doing the
# zero-jerk move of docs/physics.md §6 under computed-torque control.
name = "default"
seed = 1

[robot]
preset = "planar_2r"

[trajectory]
initial_tip = [0.8, 0.0]
start_time = 0.0

[[trajectory.moves]]
tip = [0.4499, 0.5864]
elbow = "down"
duration = 1.0
profile = "zero_jerk"

[control]
mode = "computed_torque"
rate_hz = 1000.0
omega = 30.0

[sim]
rate_hz = 10000.0
duration = 1.5
"#;

/// A scenario with everything resolved: the robot spec, the joint-space
/// moves and every default.
#[derive(Clone, Debug)]
pub struct Resolved {
    /// The scenario, written back in resolved form (robot inline, moves as
    /// joint targets, defaults filled in).
    pub scenario: Scenario,
    /// The robot.
    pub spec: AnySpec,
    /// Start position.
    pub q0: Vec<f64>,
    /// Simulated time, s.
    pub duration: f64,
    /// Output folder.
    pub output: PathBuf,
}

impl Scenario {
    /// Parses scenario text.
    ///
    /// # Errors
    /// Syntax, type or unknown-field errors with their line.
    pub fn parse(path: &Path, text: &str) -> Result<Self, FileError> {
        toml::from_str(text).map_err(|e| FileError::from_toml(path, text, &e))
    }

    /// The TOML text.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_else(|e| format!("# serialization failed: {e}\n"))
    }

    /// Resolves presets, files, IK targets and defaults.
    ///
    /// # Errors
    /// Unknown presets, unreadable or bad robot files, unreachable tips,
    /// inconsistent per-joint arrays, bad events — each located in `text`.
    pub fn resolve(&self, path: &Path, text: &str) -> Result<Resolved, FileError> {
        let whole = |m: String| FileError::whole(path, m);
        let mut s = self.clone();
        let base = path.parent().unwrap_or(Path::new("."));
        let r = &self.robot;
        let given = [r.preset.is_some(), r.file.is_some(), r.inline.is_some()];
        if given.iter().filter(|g| **g).count() != 1 {
            return Err(whole(
                "[robot]: give exactly one of `preset`, `file` or `inline`".into(),
            ));
        }
        let (file, spec) = if let Some(p) = &r.preset {
            let f = preset_file(p).map_err(|m| whole(format!("[robot] preset: {m}")))?;
            let src_path = PathBuf::from(format!("<preset {p}>"));
            let spec = f.to_spec(&Source {
                path: &src_path,
                text: "",
            })?;
            (f, spec)
        } else if let Some(f) = &r.file {
            let fp = base.join(f);
            let (rf, rtext) = RobotFile::read(&fp)?;
            let spec = rf.to_spec(&Source {
                path: &fp,
                text: &rtext,
            })?;
            (rf, spec)
        } else {
            let rf = r
                .inline
                .clone()
                .unwrap_or_else(|| unreachable!("checked above"));
            // Spans of an inline robot are offsets into the scenario text.
            let spec = rf.to_spec(&Source { path, text })?;
            (rf, spec)
        };
        // The IK tip: the robot file's tool frame (`import-urdf --tip`), else
        // the last link's origin; the closed-form planar IK knows no tool.
        let tool = file.tool.as_ref().map_or([0.0; 3], |t| t.xyz);
        let n = spec.joints();
        s.robot = RobotSource {
            preset: None,
            file: None,
            inline: Some(file),
        };
        let mut traj = self
            .trajectory
            .clone()
            .ok_or_else(|| whole("missing `[trajectory]`".into()))?;
        let planar = planar_2r_lengths(&spec).filter(|_| tool == [0.0; 3]);
        let solve = |tip: &[f64],
                     elbow: Option<ElbowKind>,
                     from: &[f64]|
         -> Result<Vec<f64>, String> {
            match (tip, planar) {
                ([x, y], Some((l1, l2))) => planar_ik(*x, *y, l1, l2, elbow.unwrap_or_default()).map(|q| q.to_vec()),
                ([_, _], None) => Err("a 2-D tip target needs a planar 2R arm (two revolute DH joints, no twist or offset); give [x, y, z]".into()),
                ([x, y, z], _) => tip_ik(&spec, from, [*x, *y, *z], tool),
                _ => Err(format!("a tip has 2 (planar 2R) or 3 coordinates, not {}", tip.len())),
            }
        };
        let q0 = match (&traj.initial, &traj.initial_tip) {
            (Some(_), Some(_)) => {
                return Err(whole(
                    "[trajectory]: give `initial` or `initial_tip`, not both".into(),
                ))
            }
            (Some(q), None) => q.clone(),
            (None, Some(tip)) => {
                let elbow = traj.moves.first().and_then(|m| m.elbow);
                solve(tip, elbow, &vec![0.0; n])
                    .map_err(|m| whole(format!("[trajectory] initial_tip: {m}")))?
            }
            (None, None) => vec![0.0; n],
        };
        if q0.len() != n {
            return Err(whole(format!(
                "[trajectory] initial: {} values for {n} joints",
                q0.len()
            )));
        }
        traj.initial = Some(q0.clone());
        traj.initial_tip = None;
        let mut end_time = traj.start_time;
        let mut previous = q0.clone();
        for (i, m) in traj.moves.iter_mut().enumerate() {
            let target = match (&m.target, &m.tip) {
                (Some(t), None) => t.clone(),
                (None, Some(tip)) => solve(tip, m.elbow, &previous)
                    .map_err(|e| whole(format!("[[trajectory.moves]] {i}: {e}")))?,
                _ => {
                    return Err(whole(format!(
                        "[[trajectory.moves]] {i}: give exactly one of `target` or `tip`"
                    )))
                }
            };
            if target.len() != n {
                return Err(whole(format!(
                    "[[trajectory.moves]] {i}: target has {} values for {n} joints",
                    target.len()
                )));
            }
            if !(m.duration.is_finite() && m.duration > 0.0) {
                return Err(whole(format!(
                    "[[trajectory.moves]] {i}: duration must be > 0 s"
                )));
            }
            end_time += m.duration;
            previous = target.clone();
            m.target = Some(target);
            m.tip = None;
            m.elbow = None;
        }
        if let Some(ex) = &traj.excitation {
            check_excitation(ex, &previous)
                .map_err(|m| whole(format!("[trajectory.excitation] {m}")))?;
            end_time += ex.period * f64::from(ex.periods);
        }
        s.trajectory = Some(traj);
        // Per-joint arrays.
        let c = &mut s.control;
        let (kp, kd) = match (&c.kp, &c.kd) {
            (Some(kp), Some(kd)) => (kp.clone(), kd.clone()),
            (None, None) => (
                PerJoint(vec![c.omega * c.omega]),
                PerJoint(vec![2.0 * c.omega]),
            ),
            _ => {
                return Err(whole(
                    "[control]: give both `kp` and `kd`, or neither (then `omega` sets them)"
                        .into(),
                ))
            }
        };
        kp.check(n, "control.kp").map_err(&whole)?;
        kd.check(n, "control.kd").map_err(&whole)?;
        c.kp = Some(kp.expand(n));
        c.kd = Some(kd.expand(n));
        if !(c.rate_hz.is_finite() && c.rate_hz > 0.0) {
            return Err(whole("[control] rate_hz must be > 0".into()));
        }
        if let Some(w) = c.model_observer_bandwidth {
            if !(w.is_finite() && w > 0.0) {
                return Err(whole(format!(
                    "[control] model_observer_bandwidth must be > 0 rad/s, not {w}"
                )));
            }
        }
        if !(c.model_observer_dead_zone.is_finite() && c.model_observer_dead_zone >= 0.0) {
            return Err(whole(format!(
                "[control] model_observer_dead_zone must be >= 0 counts, not {}",
                c.model_observer_dead_zone
            )));
        }
        let ratio = s.sim.rate_hz / c.rate_hz;
        if !(ratio >= 1.0 && (ratio - ratio.round()).abs() < 1e-9) {
            return Err(whole(format!(
                "[sim] rate_hz ({}) must be an integer multiple of [control] rate_hz ({})",
                s.sim.rate_hz, c.rate_hz
            )));
        }
        if let Some(j) = s.drive.reversed_leads.iter().find(|j| **j >= n) {
            return Err(whole(format!(
                "[drive] reversed_leads: joint {j} is not in the robot (joints are 0 to {})",
                n - 1
            )));
        }
        match s.drive.motors.len() {
            1 => s.drive.motors = vec![s.drive.motors[0]; n],
            l if l == n => {}
            l => {
                return Err(whole(format!(
                    "[drive] motors: {l} tables for {n} joints (give one for all, or one per joint)"
                )))
            }
        }
        for (i, ev) in s.events.iter_mut().enumerate() {
            let span = ev.span();
            let e = ev.get_mut();
            let at = |m: String| {
                FileError::at(
                    path,
                    text,
                    Some(span.clone()),
                    format!("[[events]] {i}: {m}"),
                )
            };
            let count = [
                e.payload.is_some(),
                e.remove_payload,
                e.disturbance.is_some(),
                e.fault.is_some(),
            ]
            .iter()
            .filter(|x| **x)
            .count();
            if count != 1 {
                return Err(at(
                    "give exactly one of `payload`, `remove_payload`, `disturbance`, `fault`"
                        .into(),
                ));
            }
            if let Some(d) = &mut e.disturbance {
                d.check(n, "disturbance").map_err(&at)?;
                *d = d.expand(n);
            }
            if let Some(f) = &e.fault {
                if f.joint >= n {
                    return Err(at(format!(
                        "fault joint {} does not exist (0-based, {n} joints)",
                        f.joint
                    )));
                }
                let missing = match f.kind {
                    FaultKindSpec::EncoderJump if f.counts.is_none() => Some("counts"),
                    FaultKindSpec::SupplySag | FaultKindSpec::SupplyOvervoltage
                        if f.voltage.is_none() =>
                    {
                        Some("voltage")
                    }
                    FaultKindSpec::DeadlineOverrun if f.ticks.is_none() => Some("ticks"),
                    _ => None,
                };
                if let Some(m) = missing {
                    return Err(at(format!("fault `{:?}` needs `{m}`", f.kind)));
                }
                if f.kind == FaultKindSpec::SetpointStop
                    && !s.trajectory.as_ref().is_some_and(|t| t.stream)
                {
                    return Err(at(
                        "a `setpoint_stop` fault needs `[trajectory] stream = true`".into(),
                    ));
                }
            }
            if let Some(u) = e.until {
                if !(u >= e.at) {
                    return Err(at("`until` must not be before `at`".into()));
                }
            }
        }
        if let Some(g) = &mut s.sim.gearbox {
            g.backlash
                .check(n, "sim.gearbox.backlash")
                .map_err(&whole)?;
            g.stiffness
                .check(n, "sim.gearbox.stiffness")
                .map_err(&whole)?;
            g.damping.check(n, "sim.gearbox.damping").map_err(&whole)?;
            g.backlash = g.backlash.expand(n);
            g.stiffness = g.stiffness.expand(n);
            g.damping = g.damping.expand(n);
            if let Some(m) = &mut g.motor_inertia {
                m.check(n, "sim.gearbox.motor_inertia").map_err(&whole)?;
                *m = m.expand(n);
            }
            g.check_values().map_err(&whole)?;
        }
        if let Some(f) = &mut s.sim.friction {
            f.viscous.check(n, "sim.friction.viscous").map_err(&whole)?;
            f.coulomb.check(n, "sim.friction.coulomb").map_err(&whole)?;
            f.viscous = f.viscous.expand(n);
            f.coulomb = f.coulomb.expand(n);
            let bad = f
                .viscous
                .0
                .iter()
                .chain(&f.coulomb.0)
                .find(|v| !(**v >= 0.0 && v.is_finite()));
            if let Some(v) = bad {
                return Err(whole(format!(
                    "[sim.friction]: {v} must be finite and >= 0"
                )));
            }
        }
        let duration = s.sim.duration.unwrap_or(end_time + 0.5);
        s.sim.duration = Some(duration);
        check_settings(&s, path, text)?;
        let output = s
            .output
            .clone()
            .unwrap_or_else(|| PathBuf::from("out").join(&s.name));
        s.output = Some(output.clone());
        Ok(Resolved {
            scenario: s,
            spec,
            q0,
            duration,
            output,
        })
    }
}

/// The longest simulated time a scenario may ask for, s.
pub const MAX_DURATION: f64 = 3600.0;
/// The highest control or integration rate, Hz.
pub const MAX_RATE_HZ: f64 = 1e6;
/// The most control steps (rows of `log.csv`) one run may have: the log is
/// kept in memory (up to ~0.7 kB a row for 8 joints) and written at the end.
pub const MAX_LOG_ROWS: f64 = 500_000.0;
/// The most plant integration steps one run may have (a few minutes of
/// computing at most).
pub const MAX_SIM_STEPS: f64 = 50_000_000.0;
/// The largest sensor noise, LSB, and the largest injected encoder jump,
/// counts.
pub const MAX_NOISE_LSB: f64 = 1000.0;
/// The largest `|counts|` of an `encoder_jump` fault.
pub const MAX_JUMP_COUNTS: i64 = 1 << 40;

/// A scenario `name`: letters, digits, `_`, `-` and `.`, not starting with
/// `.` (it names the default output folder `out/<name>`, never a path).
fn check_name(name: &str) -> Result<(), String> {
    let ok = !name.is_empty()
        && name.len() <= 100
        && !name.starts_with('.')
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'));
    if ok {
        Ok(())
    } else {
        Err(format!(
            "`name` = {name:?}: a name is 1 to 100 letters, digits, `_`, `-` or `.` (not starting with `.`), not a path; use `output` for the folder"
        ))
    }
}

/// Locates `key = …` in the `[section]` table of `text` (the whole file if
/// the section is not found), for messages.
fn key_in(text: &str, section: &str, key: &str) -> Option<std::ops::Range<usize>> {
    let start = if section.is_empty() {
        0
    } else {
        text.find(&format!("[{section}]")).unwrap_or(0)
    };
    crate::robot_file::key_span(text, start..text.len(), key)
}

/// Ranges and bounds of every setting, checked before any work starts: each
/// error names its table and field and says what is expected.
#[allow(clippy::too_many_lines)]
fn check_settings(s: &Scenario, path: &Path, text: &str) -> Result<(), FileError> {
    let err = |section: &str, key: &str, msg: String| {
        let label = if section.is_empty() {
            format!("`{key}`")
        } else {
            format!("[{section}] {key}")
        };
        FileError::at(
            path,
            text,
            key_in(text, section, key),
            format!("{label}: {msg}"),
        )
    };
    check_name(&s.name).map_err(|m| FileError::at(path, text, key_in(text, "", "name"), m))?;
    let positive = |section: &str, key: &str, v: f64, unit: &str| {
        if v > 0.0 {
            Ok(())
        } else {
            Err(err(section, key, format!("must be > 0 {unit}, found {v}")))
        }
    };
    let nonneg = |section: &str, key: &str, v: f64, unit: &str| {
        if v >= 0.0 {
            Ok(())
        } else {
            Err(err(section, key, format!("must be >= 0 {unit}, found {v}")))
        }
    };
    let c = &s.control;
    let rate = |section: &str, v: f64| {
        if v > 0.0 && v <= MAX_RATE_HZ {
            Ok(())
        } else {
            Err(err(
                section,
                "rate_hz",
                format!("must be in (0, {MAX_RATE_HZ:e}] Hz, found {v}"),
            ))
        }
    };
    rate("control", c.rate_hz)?;
    rate("sim", s.sim.rate_hz)?;
    positive("control", "omega", c.omega, "rad/s")?;
    nonneg(
        "control",
        "friction_velocity_scale",
        c.friction_velocity_scale,
        "rad/s",
    )?;
    positive(
        "control",
        "observer_bandwidth",
        c.observer_bandwidth,
        "rad/s",
    )?;
    positive("control", "observer_damping", c.observer_damping, "")?;
    for (key, g) in [("kp", &c.kp), ("kd", &c.kd)] {
        if let Some(g) = g {
            if let Some(v) = g.0.iter().find(|v| !(**v >= 0.0)) {
                return Err(err(
                    "control",
                    key,
                    format!("gains must be >= 0, found {v}"),
                ));
            }
        }
    }
    if let Some(o) = &c.online {
        let f = o.config();
        let section = "control.online";
        nonneg(section, "payload_radius", o.payload_radius, "m")?;
        nonneg(section, "max_payload", o.max_payload, "kg")?;
        nonneg(section, "max_viscous", o.max_viscous, "N m s/rad")?;
        nonneg(section, "max_coulomb", o.max_coulomb, "N m")?;
        nonneg(section, "min_speed", f64::from(f.min_speed), "rad/s")?;
        if !(f.forgetting > 0.0 && f.forgetting <= 1.0) {
            return Err(err(
                section,
                "forgetting",
                format!("must be in (0, 1], found {}", f.forgetting),
            ));
        }
        let w = f64::from(f.filter_bandwidth);
        if !(w > 0.0 && w <= 0.5 * c.rate_hz) {
            return Err(err(
                section,
                "filter_bandwidth",
                format!(
                    "must be in (0, {}] rad/s (half the control rate), found {w}",
                    0.5 * c.rate_hz
                ),
            ));
        }
    }
    positive(
        "sim",
        "coulomb_velocity_scale",
        s.sim.coulomb_velocity_scale,
        "rad/s",
    )?;
    let duration = s.sim.duration.unwrap_or(0.0);
    if !(duration > 0.0 && duration <= MAX_DURATION) {
        return Err(err(
            "sim",
            "duration",
            format!(
                "the run would simulate {duration} s: it must be in (0, {MAX_DURATION}] s (set [sim] duration, or shorten the moves)"
            ),
        ));
    }
    let rows = duration * c.rate_hz;
    if rows > MAX_LOG_ROWS {
        return Err(err(
            "sim",
            "duration",
            format!(
                "{duration} s at {} Hz is {rows:.0} control steps: at most {MAX_LOG_ROWS:.0} log rows per run; shorten the run or lower [control] rate_hz",
                c.rate_hz
            ),
        ));
    }
    if duration * s.sim.rate_hz > MAX_SIM_STEPS {
        return Err(err(
            "sim",
            "rate_hz",
            format!(
                "{duration} s at {} Hz is {:.0} integration steps: at most {MAX_SIM_STEPS:.0}; lower [sim] rate_hz or shorten the run",
                s.sim.rate_hz,
                duration * s.sim.rate_hz
            ),
        ));
    }
    if let Some(t) = &s.trajectory {
        nonneg("trajectory", "start_time", t.start_time, "s")?;
        for m in &t.moves {
            if !(m.duration <= MAX_DURATION) {
                return Err(err(
                    "trajectory.moves",
                    "duration",
                    format!(
                        "a move lasts at most {MAX_DURATION} s, found {}",
                        m.duration
                    ),
                ));
            }
        }
    }
    let d = &s.drive;
    positive("drive", "supply_voltage", d.supply_voltage, "V")?;
    nonneg("drive", "supply_resistance", d.supply_resistance, "ohm")?;
    if d.pwm_max_duty == 0 {
        return Err(err("drive", "pwm_max_duty", "must be > 0 counts".into()));
    }
    for m in &d.motors {
        positive(
            "drive.motors",
            "torque_constant",
            m.torque_constant,
            "N m/A",
        )?;
        nonneg(
            "drive.motors",
            "back_emf_constant",
            m.back_emf_constant,
            "V s/rad",
        )?;
        positive("drive.motors", "resistance", m.resistance, "ohm")?;
        nonneg("drive.motors", "inductance", m.inductance, "H")?;
        positive("drive.motors", "current_limit", m.current_limit, "A")?;
    }
    let sn = &s.sensor;
    if !(sn.noise_lsb >= 0.0 && sn.noise_lsb <= MAX_NOISE_LSB) {
        return Err(err(
            "sensor",
            "noise_lsb",
            format!(
                "must be in [0, {MAX_NOISE_LSB}] LSB, found {}",
                sn.noise_lsb
            ),
        ));
    }
    if !(1..=1 << 24).contains(&sn.quadrature_counts_per_rev) {
        return Err(err(
            "sensor",
            "quadrature_counts_per_rev",
            format!(
                "must be in 1..=16777216, found {}",
                sn.quadrature_counts_per_rev
            ),
        ));
    }
    let sv = &s.supervisor;
    positive("supervisor", "following_error", sv.following_error, "rad")?;
    positive(
        "supervisor",
        "following_error_time",
        sv.following_error_time,
        "s",
    )?;
    positive("supervisor", "saturation_time", sv.saturation_time, "s")?;
    if let Some(t) = sv.setpoint_timeout {
        positive("supervisor", "setpoint_timeout", t, "s")?;
    }
    if sv.sensor_failures == 0 {
        return Err(err(
            "supervisor",
            "sensor_failures",
            "must be at least 1".into(),
        ));
    }
    positive(
        "supervisor",
        "stop_deceleration",
        sv.stop_deceleration,
        "rad/s^2",
    )?;
    nonneg("supervisor", "stop_hold", sv.stop_hold, "s")?;
    check_events(s, path, text)
}

/// Event times, fault sizes and payloads.
fn check_events(s: &Scenario, path: &Path, text: &str) -> Result<(), FileError> {
    for (i, ev) in s.events.iter().enumerate() {
        let e = ev.get_ref();
        let at =
            |m: String| FileError::at(path, text, Some(ev.span()), format!("[[events]] {i}: {m}"));
        if !(e.at >= 0.0) {
            return Err(at(format!("`at` must be >= 0 s, found {}", e.at)));
        }
        if let Some(p) = &e.payload {
            if !(p.mass >= 0.0 && p.radius >= 0.0) {
                return Err(at("payload mass and radius must be >= 0".into()));
            }
        }
        if let Some(f) = &e.fault {
            if let Some(c) = f.counts {
                if c.unsigned_abs() > MAX_JUMP_COUNTS.unsigned_abs() {
                    return Err(at(format!(
                        "`counts` must be within ±{MAX_JUMP_COUNTS} (2^40), found {c}"
                    )));
                }
            }
            if let Some(v) = f.voltage {
                if !(v >= 0.0) {
                    return Err(at(format!("`voltage` must be >= 0 V, found {v}")));
                }
            }
            if f.ticks == Some(0) {
                return Err(at("`ticks` must be at least 1".into()));
            }
        }
    }
    Ok(())
}

/// The link lengths of a planar 2R arm (two revolute joints, standard DH
/// with no twist, offset or angle offset), for closed-form IK.
fn check_excitation(ex: &ExcitationSpec, from: &[f64]) -> Result<(), String> {
    let n = from.len();
    if ex.center.len() != n {
        return Err(format!(
            "center has {} values for {n} joints",
            ex.center.len()
        ));
    }
    if let Some(j) = (0..n).find(|&j| (ex.center[j] - from[j]).abs() > 1e-6) {
        return Err(format!(
            "starts at center[{j}] = {}, but the arm is then at {} (end the moves there, or set `initial`)",
            ex.center[j], from[j]
        ));
    }
    match n {
        1 => ex.to_fw::<1>().map(drop),
        2 => ex.to_fw::<2>().map(drop),
        3 => ex.to_fw::<3>().map(drop),
        4 => ex.to_fw::<4>().map(drop),
        5 => ex.to_fw::<5>().map(drop),
        6 => ex.to_fw::<6>().map(drop),
        7 => ex.to_fw::<7>().map(drop),
        8 => ex.to_fw::<8>().map(drop),
        _ => Err(format!("{n} joints")),
    }
}

fn planar_2r_lengths(spec: &AnySpec) -> Option<(f64, f64)> {
    use gearbot_core::model::{Geometry, JointKind};
    let AnySpec::J2(s) = spec else { return None };
    let len = |j: usize| match (s.joints[j].kind, s.joints[j].geometry) {
        (JointKind::Revolute, Geometry::Dh { a, alpha, d, theta })
            if alpha == 0.0 && d == 0.0 && theta == 0.0 && a > 0.0 =>
        {
            Some(a)
        }
        _ => None,
    };
    Some((len(0)?, len(1)?))
}

/// Reads and resolves a scenario file (or the default scenario for `None`).
///
/// # Errors
/// As [`Scenario::parse`] and [`Scenario::resolve`].
pub fn load(path: Option<&Path>) -> Result<Resolved, FileError> {
    match path {
        None => {
            let p = Path::new("<default scenario>");
            Scenario::parse(p, DEFAULT_SCENARIO)?.resolve(p, DEFAULT_SCENARIO)
        }
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .map_err(|e| FileError::whole(p, format!("cannot read: {e}")))?;
            Scenario::parse(p, &text)?.resolve(p, &text)
        }
    }
}

/// A scenario's motor parameters for the default drive, per joint.
pub fn motors(s: &Scenario, n: usize) -> Vec<MotorParams> {
    (0..n)
        .map(|j| {
            s.drive
                .motors
                .get(j)
                .or(s.drive.motors.first())
                .copied()
                .unwrap_or(d_motors()[0])
        })
        .collect()
}
