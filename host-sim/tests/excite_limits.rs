//! `host-sim excite` with a start off the middle of asymmetric position
//! limits: every sample of the written trajectory stays inside the limits,
//! and the excursion uses the design's margin (95 % of the distance to the
//! nearer limit) — no more, which would take the farther limit's distance
//! and leave the range, and not much less, which would waste the range.
//! At the midpoint both distances are equal, so only an off-centre start
//! tells the nearer limit from the farther.

mod common;

use common::{cli, temp_dir};

/// A planar two-link arm (joint axes along gravity: no gravity torque, so
/// only the position limits bind), no torque limits, no drive data.
const ROBOT: &str = r#"
name = "asymmetric limits"
gravity = [0.0, 0.0, -9.81]

[[joints]]
name = "shoulder"
kind = "revolute"
geometry.dh = { a = 0.3, alpha = 0.0 }
limits = { position = [-0.5, 2.0], velocity = 100.0, torque = 50.0 }
link = { mass = 2.0, com = [-0.15, 0.0, 0.0], inertia = [0.001, 0.02, 0.02] }

[[joints]]
name = "elbow"
kind = "revolute"
geometry.origin = { xyz = [0.3, 0.0, 0.0], rpy = [0.0, 0.0, 0.0], axis = [0.0, 0.0, 1.0] }
limits = { position = [-2.5, 0.3], velocity = 100.0, torque = 50.0 }
link = { mass = 1.0, com = [0.1, 0.0, 0.0], inertia = [0.0005, 0.01, 0.01] }
"#;

/// Position limits of ROBOT's joints.
const LIMITS: [[f64; 2]; 2] = [[-0.5, 2.0], [-2.5, 0.3]];
/// The design keeps this fraction of the distance to the nearer limit.
const MARGIN: f64 = 0.95;

/// Runs `excite` from `center`; returns `q` per joint per CSV row.
fn excite(name: &str, center: [f64; 2], seed: u64) -> Vec<[f64; 2]> {
    excite_periods(name, center, seed, 1)
}

/// [`excite`] over `periods` periods of the trajectory.
fn excite_periods(name: &str, center: [f64; 2], seed: u64, periods: u32) -> Vec<[f64; 2]> {
    let dir = temp_dir(name);
    let robot = dir.join("robot.toml");
    std::fs::write(&robot, ROBOT).unwrap();
    let csv = dir.join("excite.csv");
    // `=`: a value that starts with `-` is not an option.
    let center = format!("--center={},{}", center[0], center[1]);
    let seed = seed.to_string();
    let periods = periods.to_string();
    cli(&[
        "excite",
        "--robot",
        robot.to_str().unwrap(),
        "--out",
        csv.to_str().unwrap(),
        &center,
        "--seed",
        &seed,
        "--iterations",
        "30",
        "--periods",
        &periods,
        "--rate",
        "500",
        // Speed and acceleration far from binding: the position limit sets
        // the scale.
        "--velocity",
        "100",
        "--acceleration",
        "2000",
    ])
    .unwrap_or_else(|e| panic!("excite: {e:#}"));
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let (q1, q2) = (col("q1"), col("q2"));
    let rows: Vec<[f64; 2]> = lines
        .map(|l| {
            let c: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            [c[q1], c[q2]]
        })
        .collect();
    assert!(rows.len() > 1000, "{} rows", rows.len());
    let _ = std::fs::remove_dir_all(&dir);
    rows
}

/// Checks every sample of every joint against its limits and the margin.
fn check(center: [f64; 2], rows: &[[f64; 2]]) {
    for j in 0..2 {
        let [lo, hi] = LIMITS[j];
        let near = (hi - center[j]).min(center[j] - lo);
        let mut widest = 0.0f64;
        for (k, r) in rows.iter().enumerate() {
            let q = r[j];
            assert!(
                (lo..=hi).contains(&q),
                "joint {}: row {k}: q = {q} outside [{lo}, {hi}] (start {})",
                j + 1,
                center[j]
            );
            widest = widest.max((q - center[j]).abs());
        }
        // The design scales on 400 samples a period, the CSV has 2 000: the
        // true peak lies a little past the sampled one, never 1 % of the
        // distance.
        let used = widest / near;
        assert!(
            (MARGIN - 0.01..=MARGIN + 0.01).contains(&used),
            "joint {}: widest excursion {widest:.4} is {:.2} % of the {near} to the nearer \
             limit (the design's margin is {} %)",
            j + 1,
            100.0 * used,
            100.0 * MARGIN
        );
    }
}

#[test]
fn start_near_the_upper_and_lower_limits_stays_inside_with_the_margin() {
    // Near the upper limits: joint 1 starts 0.6 below its upper limit and
    // 1.9 above its lower one, joint 2 0.7 below and 2.1 above. Near the
    // lower limits: 0.3 above and 2.2 below, 0.5 above and 2.3 below.
    for (name, center) in [("near-upper", [1.4, -0.4]), ("near-lower", [-0.2, -2.0])] {
        for seed in [1, 7] {
            let rows = excite(&format!("{name}-{seed}"), center, seed);
            check(center, &rows);
        }
    }
}

#[test]
fn the_middle_of_the_range_uses_the_same_margin() {
    // Paired case: at the midpoint both limits are equally near.
    let center = [0.75, -1.1];
    let rows = excite("middle", center, 3);
    check(center, &rows);
}

/// The log covers every period asked for: two periods are twice the rows
/// of one (the one shared end sample aside), the second a copy of the first.
#[test]
fn two_periods_are_twice_the_log_of_one() {
    let center = [0.75, -1.1];
    let one = excite_periods("one-period", center, 3, 1);
    let two = excite_periods("two-periods", center, 3, 2);
    assert_eq!(
        two.len() - 1,
        2 * (one.len() - 1),
        "{} vs {}",
        two.len(),
        one.len()
    );
    let n = one.len() - 1;
    for (k, (a, b)) in two.iter().zip(&two[n..]).enumerate() {
        for (x, y) in a.iter().zip(b) {
            assert!((x - y).abs() < 1e-9, "row {k}");
        }
    }
}
