//! Peak stack of a call, by painting: fill the free stack below the current
//! stack pointer with a pattern, run the call, and find the lowest word that
//! is no longer the pattern.

/// The paint pattern.
const PAINT: u32 = 0xC0DE_5A5A;
/// How far below the current stack pointer to paint, bytes.
const DEPTH: usize = 16 * 1024;
/// Kept unpainted just below the stack pointer (this function's own calls).
const GAP: usize = 64;

/// Bytes of stack `f` used below the caller's stack pointer (includes the
/// call of `f` itself: return address and saved registers).
#[inline(never)]
pub fn peak<F: FnOnce()>(f: F) -> usize {
    let sp = cortex_m::register::msp::read() as usize;
    let top = (sp - GAP) & !3;
    let bottom = top - DEPTH;
    let mut a = bottom;
    while a < top {
        // SAFETY: [bottom, top) is free stack below our own frame (the
        // stack sits at the top of 4 MiB of RAM; nothing else lives there),
        // and no interrupt is enabled to use it meanwhile.
        unsafe { core::ptr::write_volatile(a as *mut u32, PAINT) };
        a += 4;
    }
    f();
    let mut a = bottom;
    while a < top {
        // SAFETY: as above; reading back the region just painted.
        if unsafe { core::ptr::read_volatile(a as *const u32) } != PAINT {
            break;
        }
        a += 4;
    }
    sp - a
}
