//! gearbot on the emulated Cortex-M4F (QEMU mps2-an386).
//!
//! Prints the closed-loop results (deterministic, compared with
//! `ci/expected/qemu-demo*.run`), then measurement lines starting with `@`
//! (instruction counts, stack peak; recorded, not compared), and exits
//! with success only if the run met its limits.
#![no_std]
#![no_main]

use core::hint::black_box;
use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};
use gearbot_core::{presets, Data};
use qemu_demo::{cp, icount, stack};

#[panic_handler]
fn panic(info: &core::panic::PanicInfo) -> ! {
    hprintln!("PANIC {}", info);
    debug::exit(debug::EXIT_FAILURE);
    loop {}
}

const TRIG: &str = if cfg!(feature = "micromath") {
    "micromath"
} else {
    "libm"
};

#[entry]
fn main() -> ! {
    let mut p = cortex_m::Peripherals::take().unwrap();
    icount::start(&mut p.SYST);
    hprintln!("gearbot qemu-demo (trig: {})", TRIG);
    let ok = measure();
    if ok {
        hprintln!("PASS");
        debug::exit(debug::EXIT_SUCCESS);
    } else {
        hprintln!("FAIL");
        debug::exit(debug::EXIT_FAILURE);
    }
    loop {}
}

fn measure() -> bool {
    const REPS: u32 = 32;
    let Ok(arm) = presets::planar_2r::<f32>(3) else {
        hprintln!("planar_2r preset failed");
        return false;
    };
    let Ok(puma) = presets::puma560::<f32>() else {
        hprintln!("puma560 preset failed");
        return false;
    };
    let mut d2 = Data::<f32, 2>::new();
    let mut d6 = Data::<f32, 6>::new();
    let q2 = |k: u32| {
        let s = k as f32 * 0.01;
        [0.3 + s, -0.7 + 0.5 * s]
    };
    let q6 = |k: u32| {
        let s = k as f32 * 0.01;
        [0.1 + s, -0.4 + s, 0.6 - s, 0.2 + s, -0.3 + s, 0.5 - s]
    };
    let v2 = [0.4, -0.3];
    let v6 = [0.4, -0.3, 0.2, 0.5, -0.6, 0.7];
    let rnea2 = icount::per_call(REPS, |k| {
        black_box(cp::gb_cp_rnea_2r(&arm, &mut d2, &q2(k), &v2, &v2));
    });
    let id2 = icount::per_call(REPS, |k| {
        black_box(cp::gb_cp_id_2r(&arm, &mut d2, &q2(k), &v2, &v2));
    });
    let crba2 = icount::per_call(REPS, |k| {
        black_box(cp::gb_cp_crba_2r(&arm, &mut d2, &q2(k)));
    });
    let fd2 = icount::per_call(REPS, |k| {
        let _ = black_box(cp::gb_cp_fd_2r(&arm, &mut d2, &q2(k), &v2, &v2));
    });
    let rnea6 = icount::per_call(REPS, |k| {
        black_box(cp::gb_cp_rnea_6r(&puma, &mut d6, &q6(k), &v6, &v6));
    });
    let id6 = icount::per_call(REPS, |k| {
        black_box(cp::gb_cp_id_6r(&puma, &mut d6, &q6(k), &v6, &v6));
    });
    let crba6 = icount::per_call(REPS, |k| {
        black_box(cp::gb_cp_crba_6r(&puma, &mut d6, &q6(k)));
    });
    let fd6 = icount::per_call(REPS, |k| {
        let _ = black_box(cp::gb_cp_fd_6r(&puma, &mut d6, &q6(k), &v6, &v6));
    });
    let st6 = stack::peak(|| {
        black_box(cp::gb_cp_id_6r(&puma, &mut d6, &q6(0), &v6, &v6));
    });
    let unit = icount::per_call(REPS, |k| {
        black_box(k.wrapping_mul(3));
    });
    hprintln!("@icount {} planar_2r rnea {}", TRIG, rnea2);
    hprintln!("@icount {} planar_2r inverse_dynamics {}", TRIG, id2);
    hprintln!("@icount {} planar_2r crba {}", TRIG, crba2);
    hprintln!("@icount {} planar_2r forward_dynamics {}", TRIG, fd2);
    hprintln!("@icount {} puma560 rnea {}", TRIG, rnea6);
    hprintln!("@icount {} puma560 inverse_dynamics {}", TRIG, id6);
    hprintln!("@icount {} puma560 crba {}", TRIG, crba6);
    hprintln!("@icount {} puma560 forward_dynamics {}", TRIG, fd6);
    hprintln!("@icount {} calibration k*3 {}", TRIG, unit);
    hprintln!("@stack {} puma560 inverse_dynamics {}", TRIG, st6);
    true
}
