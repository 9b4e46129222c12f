//! A fixed-capacity queue of joint moves, played back one sample per
//! control period.

use super::poly::{JointMove, Reference};
use heapless::Deque;

/// Why a move was not queued; the move is handed back.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum PushError<const N: usize> {
    /// The queue is full.
    Full(JointMove<N>),
    /// NaN/∞ target, or a duration that is not finite and positive.
    Invalid(JointMove<N>),
}

#[derive(Clone, Copy, Debug)]
struct Active<const N: usize> {
    segment: JointMove<N>,
    start: [f32; N],
    step: u32,
    /// `1 / segment.duration`, s⁻¹.
    inv_duration: f32,
}

/// Up to `CAP` queued [`JointMove`]s plus the one playing. Each move starts
/// where the previous ended (or at the hold position), so the reference is
/// continuous in position, speed and acceleration across segments (and in
/// jerk for [`ZeroJerk`](super::Profile::ZeroJerk) moves). Time inside a
/// segment is `step · period` from an integer step count: no drift.
#[derive(Clone, Debug)]
pub struct SegmentQueue<const N: usize, const CAP: usize> {
    pending: Deque<JointMove<N>, CAP>,
    active: Option<Active<N>>,
    hold: [f32; N],
}

impl<const N: usize, const CAP: usize> SegmentQueue<N, CAP> {
    /// Empty, holding at `hold`.
    pub const fn new(hold: [f32; N]) -> Self {
        Self {
            pending: Deque::new(),
            active: None,
            hold,
        }
    }

    /// Queues a move.
    ///
    /// # Errors
    /// [`PushError::Full`] or [`PushError::Invalid`], with the move.
    pub fn push(&mut self, m: JointMove<N>) -> Result<(), PushError<N>> {
        if !m.is_valid() {
            return Err(PushError::Invalid(m));
        }
        self.pending.push_back(m).map_err(PushError::Full)
    }

    /// Moves waiting (not counting the one playing).
    pub fn pending(&self) -> usize {
        self.pending.len()
    }

    /// A move is playing or waiting.
    pub fn is_busy(&self) -> bool {
        self.active.is_some() || !self.pending.is_empty()
    }

    /// Drops every move and holds at `hold`.
    pub fn clear(&mut self, hold: [f32; N]) {
        self.pending.clear();
        self.active = None;
        self.hold = hold;
    }

    /// Abandons the playing move (keeping the waiting ones) and holds at
    /// `hold`: the next move starts there.
    pub fn rehold(&mut self, hold: [f32; N]) {
        self.active = None;
        self.hold = hold;
    }

    /// The position held when no move plays.
    pub fn hold_position(&self) -> &[f32; N] {
        &self.hold
    }

    /// The reference for this period, then advances by one `period` (s).
    /// A finished move hands over to the next in the same call.
    pub fn next_sample(&mut self, period: f32) -> Reference<N> {
        if let Some(a) = &self.active {
            if a.step as f32 * period >= a.segment.duration {
                self.hold = a.segment.target;
                self.active = None;
            }
        }
        if self.active.is_none() {
            match self.pending.pop_front() {
                Some(segment) => {
                    self.active = Some(Active {
                        inv_duration: 1.0 / segment.duration,
                        segment,
                        start: self.hold,
                        step: 0,
                    })
                }
                None => return Reference::hold(self.hold),
            }
        }
        match &mut self.active {
            Some(a) => {
                let r = a
                    .segment
                    .sample_scaled(&a.start, a.step as f32 * period, a.inv_duration);
                a.step = a.step.saturating_add(1);
                r
            }
            None => Reference::hold(self.hold),
        }
    }
}
