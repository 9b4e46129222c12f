//! A simulated arm inside the image: semi-implicit Euler of gearbot-core's
//! `f32` forward dynamics. It stands in for the motors and the mechanics;
//! the firmware sees it only through its sensor and actuator traits.

use gearbot_core::algorithm::forward_dynamics;
use gearbot_core::{CoulombModel, Data, Model};

/// Plant state and workspace.
pub struct Plant<const N: usize> {
    /// The model the plant integrates (its own copy).
    pub model: Model<f32, N>,
    data: Data<f32, N>,
    /// Joint positions, rad.
    pub q: [f32; N],
    /// Joint velocities, rad/s.
    pub qd: [f32; N],
    /// Set when forward dynamics failed (non-finite or singular); the plant
    /// then stops integrating.
    pub failed: bool,
}

impl<const N: usize> Plant<N> {
    /// At rest at `q`.
    pub fn new(model: Model<f32, N>, q: [f32; N]) -> Self {
        Self {
            model,
            data: Data::new(),
            q,
            qd: [0.0; N],
            failed: false,
        }
    }

    /// Holds joint forces `tau` (N·m) for `dt` seconds in `substeps` steps:
    /// `qd += h qdd(q, qd, tau)`, then `q += h qd`.
    pub fn advance(&mut self, tau: &[f32; N], dt: f32, substeps: u32) {
        let h = dt / substeps as f32;
        for _ in 0..substeps {
            if self.failed {
                return;
            }
            match forward_dynamics(
                &self.model,
                &mut self.data,
                &self.q,
                &self.qd,
                tau,
                CoulombModel::Smooth {
                    velocity_scale: 0.01,
                },
            ) {
                Ok(qdd) => {
                    for i in 0..N {
                        self.qd[i] += h * qdd[i];
                        self.q[i] += h * self.qd[i];
                    }
                }
                Err(_) => self.failed = true,
            }
        }
    }
}
