//! Does PUMA 560 inverse dynamics, built as a downstream crate builds it,
//! ever touch a denormal on x86-64? For each scalar type and state set of
//! `benches/downstream.rs` it clears the SSE status flags, makes one call
//! per state and reads the sticky flags back: DE (an operand was denormal)
//! and UE (a result underflowed to a denormal or zero). A denormal operand
//! costs a microcode assist on every packed or scalar SSE operation, which
//! is what once made f32 3.5× slower; counting the flag is load-independent
//! where timing it is not. Prints one line per type and set:
//! `denormals TYPE SET STATES DE UE` (states whose call raised the flag).
//!
//! `RUSTFLAGS= cargo run --release --manifest-path bench/downstream/Cargo.toml --example denormals`

use gearbot_core::algorithm::inverse_dynamics;
use gearbot_core::{presets, CoulombModel, Data, Model, Real};
use gearbot_downstream_bench::{benchmark_state, states, State, STATE_SETS};
use std::hint::black_box;

/// States per set.
const STATES: usize = 256;
/// MXCSR's sticky denormal-operand and underflow flags.
const DE: u32 = 1 << 1;
const UE: u32 = 1 << 4;

#[cfg(target_arch = "x86_64")]
fn mxcsr() -> u32 {
    let mut v = 0u32;
    // SAFETY: stmxcsr stores the 32-bit SSE control/status register to `v`.
    unsafe { core::arch::asm!("stmxcsr [{}]", in(reg) &mut v, options(nostack)) };
    v
}

#[cfg(target_arch = "x86_64")]
fn set_mxcsr(v: u32) {
    // SAFETY: ldmxcsr loads a value read by stmxcsr with only status bits cleared.
    unsafe { core::arch::asm!("ldmxcsr [{}]", in(reg) &v, options(nostack)) };
}

#[cfg(target_arch = "x86_64")]
fn count<T: Real>() {
    let ty = core::any::type_name::<T>();
    let model: Model<T, 6> = match Model::new(&presets::puma560_spec()) {
        Ok(m) => m,
        Err(e) => panic!("PUMA preset is invalid: {e}"),
    };
    let mut data = Data::new();
    let mut report = |name: &str, xs: &[State<T>]| {
        let (mut de, mut ue) = (0, 0);
        for (q, qd, qdd) in xs {
            set_mxcsr(mxcsr() & !0x3f);
            black_box(inverse_dynamics(
                &model,
                &mut data,
                black_box(q),
                black_box(qd),
                black_box(qdd),
                CoulombModel::Exact,
            ));
            let flags = mxcsr();
            de += usize::from(flags & DE != 0);
            ue += usize::from(flags & UE != 0);
        }
        println!("denormals {ty} {name} {} {de} {ue}", xs.len());
    };
    report("benchmark", &[benchmark_state()]);
    for set in STATE_SETS {
        report(set.name, &states::<T>(set, STATES));
    }
}

/// The detector itself: an f32 product below the smallest normal number
/// must raise UE, and a denormal operand DE.
#[cfg(target_arch = "x86_64")]
fn detector_works() -> bool {
    set_mxcsr(mxcsr() & !0x3f);
    let tiny = black_box(black_box(1e-30f32) * black_box(1e-10f32));
    let ue = mxcsr() & UE != 0;
    set_mxcsr(mxcsr() & !0x3f);
    black_box(black_box(tiny) * black_box(3.0f32));
    ue && mxcsr() & DE != 0
}

fn main() {
    #[cfg(target_arch = "x86_64")]
    {
        assert!(
            detector_works(),
            "the SSE status flags did not record a known denormal"
        );
        count::<f32>();
        count::<f64>();
    }
}
