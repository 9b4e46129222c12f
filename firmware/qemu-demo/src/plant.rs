//! A simulated arm inside the image: semi-implicit Euler of gearbot-core's
//! `f32` forward dynamics. It stands in for the motors and the mechanics;
//! the firmware sees it only through its sensor and actuator traits.

use gearbot_core::algorithm::{forward_dynamics, gravity_torques};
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

    /// [`advance`](Self::advance) by `dt` in one step, with every `held`
    /// joint held still as by a sticking brake: it gets its gravity torque
    /// (what the brake supplies at rest, so it does not push the free
    /// joints through the mass matrix's coupling) and is put back after.
    pub fn advance_held(&mut self, tau: &[f32; N], dt: f32, held: &[bool; N]) {
        let g = *gravity_torques(&self.model, &mut self.data, &self.q);
        let mut t = *tau;
        for ((t, g), h) in t.iter_mut().zip(g.iter()).zip(held.iter()) {
            if *h {
                *t = *g;
            }
        }
        let (q, qd) = (self.q, self.qd);
        self.advance(&t, dt, 1);
        for (j, h) in held.iter().enumerate() {
            if *h {
                self.q[j] = q[j];
                self.qd[j] = qd[j] * 0.0;
            }
        }
    }
}
