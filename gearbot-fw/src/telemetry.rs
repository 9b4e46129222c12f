//! Telemetry: a fixed-capacity ring buffer of per-step samples that the
//! main loop drains (and prints, logs or sends) at its own pace.

use crate::control::SafetyState;
use crate::supervisor::FaultSet;
use core::num::NonZeroU32;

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

/// One control step by reference, for [`Telemetry::record_ref`]: the
/// arrays are copied once, straight into the ring slot, and only when the
/// step is due (with a decimation, most steps copy nothing).
#[derive(Clone, Copy, Debug)]
pub struct SampleRef<'a, const N: usize> {
    /// Step number (wraps).
    pub step: u32,
    /// Measured position, rad.
    pub q: &'a [f32; N],
    /// Estimated speed, rad/s.
    pub qd: &'a [f32; N],
    /// Reference position, rad.
    pub q_ref: &'a [f32; N],
    /// Commanded joint torque, N·m.
    pub tau: &'a [f32; N],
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

impl<const N: usize> Sample<N> {
    /// The value unused ring slots hold.
    const EMPTY: Self = Self {
        step: 0,
        q: [0.0; N],
        qd: [0.0; N],
        q_ref: [0.0; N],
        tau: [0.0; N],
        state: SafetyState::Disarmed,
        faults: FaultSet(0),
    };
}

/// A ring buffer of `CAP` [`Sample`]s; every `decimation`-th step is
/// recorded. [`dropped`](Self::dropped) counts the samples lost to overflow.
///
/// A plain array of initialized slots with a head index and a length, so a
/// sample is written straight into its slot (no `Option` or `MaybeUninit`
/// moves), and a full flight recorder overwrites its oldest slot in place.
#[derive(Clone, Debug)]
pub struct Telemetry<const N: usize, const CAP: usize> {
    slots: [Sample<N>; CAP],
    /// Index of the oldest sample (< CAP, or 0 when CAP is 0).
    head: usize,
    /// Samples held (≤ CAP).
    len: usize,
    overflow: Overflow,
    decimation: NonZeroU32,
    dropped: u32,
}

impl<const N: usize, const CAP: usize> Telemetry<N, CAP> {
    /// Empty; `decimation` 0 is read as 1.
    pub const fn new(overflow: Overflow, decimation: u32) -> Self {
        Self {
            slots: [Sample::EMPTY; CAP],
            head: 0,
            len: 0,
            overflow,
            decimation: match NonZeroU32::new(decimation) {
                Some(d) => d,
                None => NonZeroU32::MIN,
            },
            dropped: 0,
        }
    }

    /// `head + k` wrapped into the ring, for `k ≤ CAP`.
    #[inline(always)]
    fn index(&self, k: usize) -> usize {
        if CAP == 0 {
            return 0;
        }
        let i = self.head + k;
        if i >= CAP {
            i - CAP
        } else {
            i
        }
    }

    /// Records `sample` if its step is due (`step % decimation == 0`).
    #[inline]
    pub fn record(&mut self, sample: Sample<N>) {
        if let Some(slot) = self.due_slot(sample.step) {
            *slot = sample;
        }
    }

    /// [`record`](Self::record) from references: the arrays are copied
    /// into the ring slot directly, and not at all when the step is not due.
    #[inline]
    pub fn record_ref(&mut self, sample: &SampleRef<'_, N>) {
        if let Some(slot) = self.due_slot(sample.step) {
            slot.step = sample.step;
            // One pass, the four arrays interleaved: register loads and
            // stores, where four array assignments become four calls of
            // the library's word-by-word `memcpy` on the Cortex-M
            // (`stage_telemetry` in `ci/expected/qemu-icount.txt`).
            for (j, (q, (qd, (q_ref, tau)))) in slot
                .q
                .iter_mut()
                .zip(
                    slot.qd
                        .iter_mut()
                        .zip(slot.q_ref.iter_mut().zip(slot.tau.iter_mut())),
                )
                .enumerate()
            {
                if let (Some(a), Some(b), Some(c), Some(d)) = (
                    sample.q.get(j),
                    sample.qd.get(j),
                    sample.q_ref.get(j),
                    sample.tau.get(j),
                ) {
                    (*q, *qd, *q_ref, *tau) = (*a, *b, *c, *d);
                }
            }
            slot.state = sample.state;
            slot.faults = sample.faults;
        }
    }

    /// The slot a sample of step `step` goes to, if it is due and not
    /// refused (a full flight recorder drops its oldest).
    #[inline(always)]
    fn due_slot(&mut self, step: u32) -> Option<&mut Sample<N>> {
        // Every step at the default decimation: no division then.
        if self.decimation.get() != 1 && step % self.decimation != 0 {
            return None;
        }
        let at = if self.len == CAP {
            self.dropped = self.dropped.saturating_add(1);
            match self.overflow {
                Overflow::Refuse => return None,
                Overflow::OverwriteOldest => {
                    // The oldest slot becomes the newest.
                    let at = self.head;
                    self.head = self.index(1);
                    at
                }
            }
        } else {
            self.len += 1;
            self.index(self.len - 1)
        };
        self.slots.get_mut(at)
    }

    /// The oldest sample, removed.
    pub fn pop(&mut self) -> Option<Sample<N>> {
        if self.len == 0 {
            return None;
        }
        let s = self.slots.get(self.head).copied();
        self.head = self.index(1);
        self.len -= 1;
        s
    }

    /// Samples held.
    pub fn len(&self) -> usize {
        self.len
    }

    /// No sample held.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Samples lost to overflow.
    pub fn dropped(&self) -> u32 {
        self.dropped
    }

    /// The samples held, oldest first.
    pub fn iter(&self) -> impl Iterator<Item = &Sample<N>> {
        (0..self.len).filter_map(move |k| self.slots.get(self.index(k)))
    }
}
