//! Executed-instruction counts from SysTick under QEMU `-icount shift=0`.
//!
//! With `-icount shift=0` QEMU advances its virtual clock by 1 ns per
//! executed instruction; the mps2-an386 core clock is 25 MHz, so SysTick
//! (core clock source) moves one tick per 40 instructions. A window of
//! `reps` calls is timed by reading SysTick's current value before and
//! after; the same window around an empty body is subtracted, and the
//! median of [`WINDOWS`] windows is reported. These are *instructions*, not
//! cycles: QEMU is not cycle-accurate.

use cortex_m::peripheral::syst::SystClkSource;
use cortex_m::peripheral::SYST;
use gearbot_fw::control::{StepProbe, StepStage};

/// Instructions per SysTick tick (1 ns per instruction, 25 MHz core clock).
pub const INSTRUCTIONS_PER_TICK: u64 = 40;
/// Windows per measurement (the median is reported).
pub const WINDOWS: usize = 5;
const MASK: u32 = 0x00FF_FFFF;

/// Starts SysTick free-running from the core clock, no interrupt.
pub fn start(syst: &mut SYST) {
    syst.disable_interrupt();
    syst.set_clock_source(SystClkSource::Core);
    syst.set_reload(MASK);
    syst.clear_current();
    syst.enable_counter();
}

/// Ticks spent in `reps` calls of `f(k)`, `k = 0..reps`.
#[inline(never)]
pub fn window<F: FnMut(u32)>(reps: u32, mut f: F) -> u32 {
    let start = SYST::get_current();
    for k in 0..reps {
        f(core::hint::black_box(k));
    }
    let end = SYST::get_current();
    start.wrapping_sub(end) & MASK
}

fn median(mut v: [u32; WINDOWS]) -> u32 {
    v.sort_unstable();
    v[WINDOWS / 2]
}

/// Instructions per call of `f` (median over windows, empty window
/// subtracted, rounded to the nearest instruction). `reps` × the cost of
/// one call must stay below 2²⁴ ticks (6.7e8 instructions).
pub fn per_call<F: FnMut(u32)>(reps: u32, mut f: F) -> u32 {
    let mut full = [0u32; WINDOWS];
    let mut empty = [0u32; WINDOWS];
    for w in 0..WINDOWS {
        empty[w] = window(reps, |k| {
            core::hint::black_box(k);
        });
        full[w] = window(reps, &mut f);
    }
    let ticks = median(full).saturating_sub(median(empty));
    let instr = u64::from(ticks) * INSTRUCTIONS_PER_TICK;
    ((instr + u64::from(reps) / 2) / u64::from(reps)) as u32
}

/// Instructions per [`StepStage`] of the control step, summed over the steps of
/// a closed-loop run: a [`StepProbe`] that reads SysTick at every stage
/// boundary. Each reading is ±1 tick (40 instructions), but the phase of
/// the boundaries against the ticks varies from step to step, so the mean
/// over a run is unbiased; the probe's own instructions (calibrated on an
/// empty step, [`StageMeter::calibrate`]) are subtracted.
pub struct StageMeter {
    last: u32,
    ticks: [u64; StepStage::COUNT],
    steps: u64,
    /// Probe instructions per stage boundary ×1000 (from `calibrate`).
    overhead_milli: u64,
}

impl StageMeter {
    /// A meter with its overhead calibrated.
    pub fn new() -> Self {
        let mut m = Self {
            last: 0,
            ticks: [0; StepStage::COUNT],
            steps: 0,
            overhead_milli: 0,
        };
        m.overhead_milli = m.calibrate();
        m.ticks = [0; StepStage::COUNT];
        m.steps = 0;
        m
    }

    /// The probe's own cost per stage boundary, instructions ×1000: a step
    /// whose stages are empty, 256 times.
    fn calibrate(&mut self) -> u64 {
        const REPS: u64 = 256;
        for _ in 0..REPS {
            self.begin();
            for s in StepStage::ALL {
                self.stage_done(core::hint::black_box(s));
            }
        }
        let total: u64 = self.ticks.iter().sum();
        total * INSTRUCTIONS_PER_TICK * 1000 / (REPS * StepStage::COUNT as u64)
    }

    /// Call right before each step.
    #[inline(always)]
    pub fn begin(&mut self) {
        self.steps += 1;
        self.last = SYST::get_current();
    }

    /// Mean instructions of `stage` per step.
    pub fn mean(&self, stage: StepStage) -> u32 {
        let t = self.ticks.get(stage as usize).copied().unwrap_or(0);
        let milli = (t * INSTRUCTIONS_PER_TICK * 1000 / self.steps.max(1))
            .saturating_sub(self.overhead_milli);
        ((milli + 500) / 1000) as u32
    }
}

impl Default for StageMeter {
    fn default() -> Self {
        Self::new()
    }
}

impl StepProbe for StageMeter {
    #[inline(always)]
    fn stage_done(&mut self, stage: StepStage) {
        let now = SYST::get_current();
        if let Some(t) = self.ticks.get_mut(stage as usize) {
            *t += u64::from(self.last.wrapping_sub(now) & MASK);
        }
        self.last = now;
    }
}
