//! Telemetry: a fixed-capacity ring buffer of per-step samples that the
//! main loop drains (and prints, logs or sends) at its own pace.

use crate::control::SafetyState;
use crate::supervisor::FaultSet;
use core::num::NonZeroU32;
use heapless::Deque;

/// One control step, as recorded.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Sample<const N: usize> {
    /// Step number since [`Controller::new`](crate::control::Controller::new) (wraps).
    pub step: u32,
    /// Measured position, rad.
    pub q: [f32; N],
    /// Estimated speed, rad/s.
    pub qd: [f32; N],
    /// Reference position, rad.
    pub q_ref: [f32; N],
    /// Commanded joint torque, N·m (0 while torque is off).
    pub tau: [f32; N],
    /// Safety state after the step.
    pub state: SafetyState,
    /// Latched faults after the step.
    pub faults: FaultSet,
}

/// What a full buffer does with a new sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Overflow {
    /// Drop the oldest sample (a flight recorder: the latest `CAP` steps are
    /// kept, which is what a fault post-mortem wants).
    OverwriteOldest,
    /// Drop the new sample (a logger that must not lose continuity).
    Refuse,
}

/// A ring buffer of `CAP` [`Sample`]s; every `decimation`-th step is
/// recorded. [`dropped`](Self::dropped) counts the samples lost to overflow.
#[derive(Clone, Debug)]
pub struct Telemetry<const N: usize, const CAP: usize> {
    buffer: Deque<Sample<N>, CAP>,
    overflow: Overflow,
    decimation: NonZeroU32,
    dropped: u32,
}

impl<const N: usize, const CAP: usize> Telemetry<N, CAP> {
    /// Empty; `decimation` 0 is read as 1.
    pub const fn new(overflow: Overflow, decimation: u32) -> Self {
        Self {
            buffer: Deque::new(),
            overflow,
            decimation: match NonZeroU32::new(decimation) {
                Some(d) => d,
                None => NonZeroU32::MIN,
            },
            dropped: 0,
        }
    }

    /// Records `sample` if its step is due (`step % decimation == 0`).
    pub fn record(&mut self, sample: Sample<N>) {
        if sample.step % self.decimation != 0 {
            return;
        }
        if self.buffer.is_full() {
            self.dropped = self.dropped.saturating_add(1);
            match self.overflow {
                Overflow::Refuse => return,
                Overflow::OverwriteOldest => {
                    let _ = self.buffer.pop_front();
                }
            }
        }
        let _ = self.buffer.push_back(sample);
    }

    /// The oldest sample, removed.
    pub fn pop(&mut self) -> Option<Sample<N>> {
        self.buffer.pop_front()
    }

    /// Samples held.
    pub fn len(&self) -> usize {
        self.buffer.len()
    }

    /// No sample held.
    pub fn is_empty(&self) -> bool {
        self.buffer.is_empty()
    }

    /// Samples lost to overflow.
    pub fn dropped(&self) -> u32 {
        self.dropped
    }

    /// The samples held, oldest first.
    pub fn iter(&self) -> impl Iterator<Item = &Sample<N>> {
        self.buffer.iter()
    }
}
