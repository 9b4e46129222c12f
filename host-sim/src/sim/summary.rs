//! What a run reports: per-joint tracking and torque figures, energies,
//! the controller's fate.

use gearbot_fw::SafetyState;

/// Per-joint results.
#[derive(Clone, Debug, PartialEq)]
pub struct JointSummary {
    /// RMS of `q_ref − q` (true plant position) while tracking, rad (m).
    pub rms_error: f64,
    /// Peak `|q_ref − q|` while tracking, rad (m).
    pub peak_error: f64,
    /// Peak `|tau|` commanded by the firmware, N·m (N).
    pub peak_torque: f64,
    /// Peak `|tau|` the drive actually produced in the plant, N·m (N).
    pub peak_applied_torque: f64,
    /// Control steps in which the drive saturated (current or voltage).
    pub saturation_steps: usize,
}

/// The outcome of a run.
#[derive(Clone, Debug)]
pub struct Summary {
    /// Scenario name.
    pub name: String,
    /// Per joint.
    pub joints: Vec<JointSummary>,
    /// Peak total kinetic energy, J.
    pub peak_kinetic_energy: f64,
    /// Peak kinetic energy per augmented link, J.
    pub peak_link_energy: Vec<f64>,
    /// Electrical energy drawn from the supply, J.
    pub electrical_energy: f64,
    /// Simulated time, s.
    pub sim_time: f64,
    /// Wall-clock time of the loop, s.
    pub wall_time: f64,
    /// The controller's state at the end.
    pub final_state: SafetyState,
    /// Latched faults at the end (names).
    pub faults: Vec<String>,
    /// How power-up went: commissioning passed and armed, or why the
    /// firmware refused to arm.
    pub commissioning: String,
    /// The first fault: time, kind, joint.
    pub first_fault: Option<(f64, String)>,
    /// When the controller's state changed: `(t, new state)`.
    pub transitions: Vec<(f64, SafetyState)>,
    /// Which joints are prismatic (their errors are in m, forces in N).
    pub prismatic: Vec<bool>,
    /// Torque-command quality per joint (see [`crate::quality`]).
    pub quality: Vec<crate::quality::Quality>,
}

impl Summary {
    /// Simulated seconds per wall-clock second.
    pub fn real_time_factor(&self) -> f64 {
        self.sim_time / self.wall_time.max(1e-9)
    }

    /// The text the `run` command prints.
    pub fn text(&self) -> String {
        let mut s = format!("scenario `{}`\n", self.name);
        s.push_str("joint  rms err [mrad]  peak err [mrad]  peak tau [N m]  peak applied [N m]  saturated steps\n");
        for (j, js) in self.joints.iter().enumerate() {
            s.push_str(&format!(
                "{:>5}  {:>14.4}  {:>15.4}  {:>14.2}  {:>18.2}  {:>15}\n",
                j + 1,
                js.rms_error * 1e3,
                js.peak_error * 1e3,
                js.peak_torque,
                js.peak_applied_torque,
                js.saturation_steps
            ));
        }
        if self.prismatic.iter().any(|p| *p) {
            let which: Vec<String> = self
                .prismatic
                .iter()
                .enumerate()
                .filter(|(_, p)| **p)
                .map(|(j, _)| (j + 1).to_string())
                .collect();
            s.push_str(&format!(
                "(prismatic joints {}: errors in mm, forces in N)\n",
                which.join(", ")
            ));
        }
        let links: Vec<String> = self
            .peak_link_energy
            .iter()
            .enumerate()
            .map(|(i, e)| format!("link{} {:.3} J", i + 1, e))
            .collect();
        s.push_str(&format!(
            "energy: peak kinetic {:.3} J ({}), electrical input {:.2} J\n",
            self.peak_kinetic_energy,
            links.join(", "),
            self.electrical_energy
        ));
        s.push_str(&crate::quality::text(&self.quality));
        s.push_str(&format!(
            "simulated {:.3} s in {:.3} s wall time: real-time factor {:.1}\n",
            self.sim_time,
            self.wall_time,
            self.real_time_factor()
        ));
        s.push_str(&format!("commissioning: {}\n", self.commissioning));
        match &self.first_fault {
            None => s.push_str(&format!("final state: {:?}, no fault\n", self.final_state)),
            Some((t, f)) => s.push_str(&format!(
                "first fault: {f} at t = {t:.3} s; latched: {}; final state: {:?}\n",
                self.faults.join(", "),
                self.final_state
            )),
        }
        s
    }
}

/// Accumulates a [`Summary`] step by step.
pub struct Tally {
    joints: Vec<JointSummary>,
    tracked: usize,
    peak_kinetic: f64,
    peak_link: Vec<f64>,
    /// Electrical energy drawn so far, J.
    pub electrical: f64,
    first_fault: Option<(f64, String)>,
    transitions: Vec<(f64, SafetyState)>,
}

/// One step's figures for the [`Tally`].
pub struct StepFigures<'a> {
    /// Time, s.
    pub t: f64,
    /// The controller's state after the step.
    pub state: SafetyState,
    /// Tracking error `q_ref − q` per joint.
    pub error: &'a [f64],
    /// Commanded torque per joint.
    pub tau: &'a [f64],
    /// Torque the drive produced per joint.
    pub applied: &'a [f64],
    /// Whether the drive command saturated, per joint.
    pub saturated: &'a [bool],
    /// Kinetic energy per augmented link, J.
    pub links: &'a [f64],
    /// Total kinetic energy, J.
    pub total_kinetic: f64,
}

impl Tally {
    /// For `n` joints, starting in `state`.
    pub fn new(n: usize, state: SafetyState) -> Self {
        Self {
            joints: vec![
                JointSummary {
                    rms_error: 0.0,
                    peak_error: 0.0,
                    peak_torque: 0.0,
                    peak_applied_torque: 0.0,
                    saturation_steps: 0,
                };
                n
            ],
            tracked: 0,
            peak_kinetic: 0.0,
            peak_link: vec![0.0; n],
            electrical: 0.0,
            first_fault: None,
            transitions: vec![(0.0, state)],
        }
    }

    /// Records a step.
    pub fn record(&mut self, s: &StepFigures<'_>) {
        if Some(s.state) != self.transitions.last().map(|x| x.1) {
            self.transitions.push((s.t, s.state));
        }
        let tracking = s.state == SafetyState::Running;
        if tracking {
            self.tracked += 1;
        }
        for (j, js) in self.joints.iter_mut().enumerate() {
            if tracking {
                js.rms_error += s.error[j] * s.error[j];
                js.peak_error = js.peak_error.max(s.error[j].abs());
            }
            js.saturation_steps += usize::from(s.saturated[j]);
            js.peak_torque = js.peak_torque.max(s.tau[j].abs());
            js.peak_applied_torque = js.peak_applied_torque.max(s.applied[j].abs());
            self.peak_link[j] = self.peak_link[j].max(s.links[j]);
        }
        self.peak_kinetic = self.peak_kinetic.max(s.total_kinetic);
    }

    /// Keeps the first fault (time and description) only.
    pub fn fault(&mut self, t: f64, what: impl FnOnce() -> Option<String>) {
        if self.first_fault.is_none() {
            self.first_fault = what().map(|w| (t, w));
        }
    }

    /// The summary; the torque-quality figures come from the whole `log`.
    pub fn finish(self, end: RunEnd, log: &super::Log) -> Summary {
        let tracked = self.tracked.max(1) as f64;
        let joints = self
            .joints
            .into_iter()
            .map(|j| JointSummary {
                rms_error: (j.rms_error / tracked).sqrt(),
                ..j
            })
            .collect();
        Summary {
            name: end.name,
            joints,
            peak_kinetic_energy: self.peak_kinetic,
            peak_link_energy: self.peak_link,
            electrical_energy: self.electrical,
            sim_time: end.sim_time,
            wall_time: end.wall_time,
            final_state: end.final_state,
            faults: end.faults,
            commissioning: end.commissioning,
            first_fault: self.first_fault,
            transitions: self.transitions,
            quality: crate::quality::from_log(log, end.prismatic.len()),
            prismatic: end.prismatic,
        }
    }
}

/// How a run ended, for [`Tally::finish`].
pub struct RunEnd {
    /// Scenario name.
    pub name: String,
    /// Simulated time, s.
    pub sim_time: f64,
    /// Wall-clock time, s.
    pub wall_time: f64,
    /// The controller's final state.
    pub final_state: SafetyState,
    /// Latched fault names.
    pub faults: Vec<String>,
    /// How power-up went: commissioning passed and armed, or why the
    /// firmware refused to arm.
    pub commissioning: String,
    /// Which joints are prismatic.
    pub prismatic: Vec<bool>,
}
