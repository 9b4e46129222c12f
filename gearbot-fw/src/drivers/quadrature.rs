//! A quadrature (A/B) incremental encoder counted by a hardware timer in
//! encoder mode, read through the [`Counter`] trait.
//!
//! The raw value is the counter itself; it wraps at `2^Counter::BITS`, and
//! [`MultiTurn`](crate::sensing::MultiTurn) unwraps it with a signed
//! difference, which is exact as long as the counter moves less than half
//! its range between two reads (32 767 counts for a 16-bit timer: at 1 kHz
//! and 4 096 counts per turn, 8 turns per millisecond).

use crate::hal::{
    Counter, CounterError, CounterErrorKind, MotorEncoder, SensorError, SensorErrorKind,
};

/// The counter failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct QuadratureError(pub CounterErrorKind);

impl SensorError for QuadratureError {
    fn kind(&self) -> SensorErrorKind {
        SensorErrorKind::Counter
    }
}

/// A quadrature encoder on counter `C`.
#[derive(Debug)]
pub struct QuadratureEncoder<C> {
    counter: C,
}

impl<C: Counter> QuadratureEncoder<C> {
    /// Wraps the counter. `Counter::BITS` must be 1..=32 (checked at
    /// compile time when this is called).
    pub fn new(counter: C) -> Self {
        const { assert!(C::BITS >= 1 && C::BITS <= 32) };
        Self { counter }
    }

    /// Gives the counter back.
    pub fn release(self) -> C {
        self.counter
    }
}

impl<C: Counter> MotorEncoder for QuadratureEncoder<C> {
    type Error = QuadratureError;

    fn raw_bits(&self) -> u32 {
        C::BITS
    }

    fn read_raw(&mut self) -> Result<u32, Self::Error> {
        self.counter.count().map_err(|e| QuadratureError(e.kind()))
    }
}
