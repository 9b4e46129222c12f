//! The benchmark states of `benches/downstream.rs`: named sets of PUMA 560
//! joint states, from a typical move down to creeping near rest, where f32
//! values are smallest and a denormal would show.

use gearbot_core::Real;

/// One joint state `(q, qd, qdd)`, rad, rad/s, rad/s².
pub type State<T> = ([T; 6], [T; 6], [T; 6]);

/// Scale of velocities and accelerations of a state set.
#[derive(Clone, Copy, Debug)]
pub struct StateSet {
    /// Name in the benchmark id.
    pub name: &'static str,
    /// Peak joint speed, rad/s.
    pub speed: f64,
    /// Peak joint acceleration, rad/s².
    pub acceleration: f64,
}

/// The sets benchmarked: a move, a slow move, creeping, and exactly at rest
/// (each with angles all over the range), besides [`benchmark_state`].
pub const STATE_SETS: [StateSet; 4] = [
    StateSet {
        name: "moving",
        speed: 2.0,
        acceleration: 4.0,
    },
    StateSet {
        name: "slow",
        speed: 1e-2,
        acceleration: 1e-2,
    },
    StateSet {
        name: "creeping",
        speed: 1e-6,
        acceleration: 1e-6,
    },
    StateSet {
        name: "rest",
        speed: 0.0,
        acceleration: 0.0,
    },
];

/// The workspace benchmarks' state (`gearbot_bench::state`, where the f32
/// slowdown was first measured): `q_i = sin(0.3 + 0.17 i)`,
/// `qd_i = 2 sin(0.3 + 0.17 (i + 3))`, `qdd_i = 4 sin(0.3 + 0.17 (i + 7))`.
pub fn benchmark_state<T: Real>() -> State<T> {
    let f = |i: usize, s: f64| T::from_f64(s * (0.3 + 0.17 * i as f64).sin());
    (
        core::array::from_fn(|i| f(i, 1.0)),
        core::array::from_fn(|i| f(i + 3, 2.0)),
        core::array::from_fn(|i| f(i + 7, 4.0)),
    )
}

/// `count` deterministic states of `set`: angles over ±π, speeds and
/// accelerations up to the set's peaks, signs mixed (an xorshift sequence).
pub fn states<T: Real>(set: StateSet, count: usize) -> Vec<State<T>> {
    let mut seed = 0x9E37_79B9_7F4A_7C15u64;
    let mut unit = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    (0..count)
        .map(|_| {
            let q = core::array::from_fn(|_| T::from_f64(3.1 * unit()));
            let qd = core::array::from_fn(|_| T::from_f64(set.speed * unit()));
            let qdd = core::array::from_fn(|_| T::from_f64(set.acceleration * unit()));
            (q, qd, qdd)
        })
        .collect()
}
