//! Host instruction counts of the PUMA 560 algorithms, for
//! `valgrind --tool=callgrind`: each algorithm runs `REPS` times inside its
//! own non-inlined function, so `callgrind_annotate --inclusive=yes` gives
//! instructions per call (÷ `REPS`) regardless of the machine's load.
//!
//! ```text
//! cargo build --release -p gearbot-bench --example host_icount
//! valgrind --tool=callgrind --callgrind-out-file=cg.out \
//!     target/release/examples/host_icount
//! callgrind_annotate --inclusive=yes cg.out | grep host_icount::
//! ```

use gearbot_bench::{build, state};
use gearbot_core::algorithm::{crba, forward_dynamics, inverse_dynamics};
use gearbot_core::{presets, CoulombModel, Data, Model, Real};
use std::hint::black_box;

/// Calls per algorithm.
const REPS: usize = 1000;

/// One non-inlined function per algorithm and scalar type, so that each
/// has its own name in the profile.
macro_rules! counted {
    ($ty:ty, $mass:ident, $inverse:ident, $forward:ident, $run:ident) => {
        #[inline(never)]
        fn $mass(model: &Model<$ty, 6>, data: &mut Data<$ty, 6>, q: &[$ty; 6]) -> $ty {
            let mut sink = 0.0;
            for _ in 0..REPS {
                sink += crba(model, data, black_box(q))[0][0];
            }
            sink
        }

        #[inline(never)]
        fn $inverse(model: &Model<$ty, 6>, data: &mut Data<$ty, 6>, s: &State<$ty>) -> $ty {
            let mut sink = 0.0;
            for _ in 0..REPS {
                let (q, qd, qdd) = black_box(s);
                sink += inverse_dynamics(model, data, q, qd, qdd, CoulombModel::Exact)[0];
            }
            sink
        }

        #[inline(never)]
        fn $forward(model: &Model<$ty, 6>, data: &mut Data<$ty, 6>, s: &State<$ty>) -> $ty {
            let mut sink = 0.0;
            for _ in 0..REPS {
                let (q, qd, tau) = black_box(s);
                if let Ok(qdd) = forward_dynamics(model, data, q, qd, tau, smooth()) {
                    sink += qdd[0];
                }
            }
            sink
        }

        fn $run() -> f64 {
            let model: Model<$ty, 6> = build(&presets::puma560_spec());
            let mut data = Data::new();
            let (q, qd, qdd) = state::<$ty, 6>();
            let tau = *inverse_dynamics(&model, &mut data, &q, &qd, &qdd, smooth());
            let a = $mass(&model, &mut data, &q);
            let b = $inverse(&model, &mut data, &(q, qd, qdd));
            let c = $forward(&model, &mut data, &(q, qd, tau));
            f64::from(a + b + c)
        }
    };
}

type State<T> = ([T; 6], [T; 6], [T; 6]);

fn smooth<T: Real>() -> CoulombModel<T> {
    CoulombModel::Smooth {
        velocity_scale: T::from_f64(0.01),
    }
}

counted!(
    f32,
    mass_matrix_f32,
    inverse_dynamics_f32,
    forward_dynamics_f32,
    run_f32
);
counted!(
    f64,
    mass_matrix_f64,
    inverse_dynamics_f64,
    forward_dynamics_f64,
    run_f64
);

fn main() {
    println!("{} calls each; sink {}", REPS, run_f32() + run_f64());
}
