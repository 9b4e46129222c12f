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
