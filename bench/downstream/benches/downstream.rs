//! PUMA 560 inverse dynamics (full rotor terms, exact Coulomb friction) in
//! f32 and f64, per state set, built the way a downstream crate builds
//! gearbot-core: default profiles, no rustflags (LLVM's SLP vectorizer on).
//! Each iteration runs one call per state of a set of 16 (`benchmark`: the
//! workspace benchmarks' state 16 times); the time reported is for all 16. Run by scripts/bench.sh; alone:
//! `RUSTFLAGS= cargo bench --manifest-path bench/downstream/Cargo.toml`.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use gearbot_core::algorithm::inverse_dynamics;
use gearbot_core::{presets, CoulombModel, Data, Model, Real};
use gearbot_downstream_bench::{benchmark_state, states, STATE_SETS};
use std::hint::black_box;

/// States per set: each iteration runs them all.
const STATES: usize = 16;

fn sets<T: Real>(c: &mut Criterion) {
    let ty = core::any::type_name::<T>();
    let model: Model<T, 6> = match Model::new(&presets::puma560_spec()) {
        Ok(m) => m,
        Err(e) => panic!("PUMA preset is invalid: {e}"),
    };
    let mut data = Data::new();
    let mut g = c.benchmark_group(format!("downstream/puma560/{ty}/inverse_dynamics"));
    g.throughput(Throughput::Elements(STATES as u64));
    let sets = STATE_SETS.map(|set| (set.name, states::<T>(set, STATES)));
    let one = [("benchmark", vec![benchmark_state::<T>(); STATES])];
    for (name, xs) in one.into_iter().chain(sets) {
        g.bench_function(name, |b| {
            b.iter(|| {
                let mut sink = T::ZERO;
                for (q, qd, qdd) in black_box(&xs) {
                    sink += inverse_dynamics(&model, &mut data, q, qd, qdd, CoulombModel::Exact)[0];
                }
                sink
            })
        });
    }
    g.finish();
}

fn all(c: &mut Criterion) {
    sets::<f32>(c);
    sets::<f64>(c);
}

criterion_group!(benches, all);
criterion_main!(benches);
