//! Prints RNEA torques of gearbot's PUMA 560 with every motor rotor moved to
//! the base (where its spin couples to nothing: exactly Pinocchio's
//! diagonal `armature = Jm G²` model) at the benchmark state, for
//! scripts/bench.sh to hold against the Pinocchio harness's `rnea_tau` line.

use gearbot_bench::{build, state};
use gearbot_core::algorithm::rnea;
use gearbot_core::{presets, Carrier, Data};

fn main() {
    let mut spec = presets::puma560_spec::<f64>();
    for a in spec.actuators.iter_mut() {
        for r in a.rotors.iter_mut() {
            r.carrier = Carrier::Base;
        }
    }
    let model = build(&spec);
    let (q, qd, qdd) = state::<f64, 6>();
    let mut data = Data::new();
    let tau = rnea(&model, &mut data, &q, &qd, &qdd);
    print!("rnea_tau");
    for t in tau {
        print!(" {t:.12e}");
    }
    println!();
}
