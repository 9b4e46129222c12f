//! Batch inverse dynamics through the command line equals gearbot-core
//! called directly, in f64 and in f32.

mod common;
use common::{cli, temp_dir};
use gearbot_core::algorithm::inverse_dynamics;
use gearbot_core::{CoulombModel, Data, Model};

/// A deterministic spread of states for `n` joints.
fn states(n: usize, rows: usize) -> Vec<Vec<f64>> {
    (0..rows)
        .map(|r| {
            (0..3 * n)
                .map(|c| ((r * 31 + c * 17) as f64 * 0.37).sin() * (1.0 + c as f64 / n as f64))
                .collect()
        })
        .collect()
}

fn write_states(path: &std::path::Path, n: usize, rows: &[Vec<f64>]) {
    let mut s = String::new();
    let mut h: Vec<String> = Vec::new();
    for p in ["q", "qd", "qdd"] {
        h.extend((1..=n).map(|j| format!("{p}{j}")));
    }
    s.push_str(&h.join(","));
    s.push('\n');
    for r in rows {
        s.push_str(
            &r.iter()
                .map(|x| format!("{x:e}"))
                .collect::<Vec<_>>()
                .join(","),
        );
        s.push('\n');
    }
    std::fs::write(path, s).unwrap();
}

fn read_tau(path: &std::path::Path, n: usize) -> Vec<Vec<f64>> {
    let mut r = csv::Reader::from_path(path).unwrap();
    let h = r.headers().unwrap().clone();
    assert_eq!(
        h.iter().collect::<Vec<_>>(),
        (1..=n).map(|j| format!("tau{j}")).collect::<Vec<_>>()
    );
    r.records()
        .map(|rec| rec.unwrap().iter().map(|x| x.parse().unwrap()).collect())
        .collect()
}

#[test]
fn batch_matches_core_f64_and_f32_puma() {
    let dir = temp_dir("id-puma");
    let rows = states(6, 50);
    let input = dir.join("states.csv");
    write_states(&input, 6, &rows);
    let spec = gearbot_core::presets::puma560_spec::<f64>();
    let m64 = Model::new(&spec).unwrap();
    let m32 = gearbot_core::presets::puma560::<f32>().unwrap();
    for (prec, tol) in [("f64", 0.0), ("f32", 0.0)] {
        let out = dir.join(format!("tau-{prec}.csv"));
        cli(&[
            "inverse-dynamics",
            "--preset",
            "puma560",
            "--states",
            input.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--precision",
            prec,
        ])
        .unwrap();
        let tau = read_tau(&out, 6);
        assert_eq!(tau.len(), rows.len());
        let mut d64 = Data::new();
        let mut d32 = Data::new();
        for (r, t) in rows.iter().zip(&tau) {
            let a = |o: usize| -> [f64; 6] { core::array::from_fn(|j| r[o + j]) };
            let expect: Vec<f64> = if prec == "f64" {
                inverse_dynamics(&m64, &mut d64, &a(0), &a(6), &a(12), CoulombModel::Exact).to_vec()
            } else {
                let b = |o: usize| a(o).map(|x| x as f32);
                inverse_dynamics(&m32, &mut d32, &b(0), &b(6), &b(12), CoulombModel::Exact)
                    .iter()
                    .map(|&x| f64::from(x))
                    .collect()
            };
            for j in 0..6 {
                // The CSV carries the shortest round-trip text of each value: exact.
                assert!(
                    (t[j] - expect[j]).abs() <= tol,
                    "{prec} joint {j}: {} vs {}",
                    t[j],
                    expect[j]
                );
            }
        }
    }
}

#[test]
fn batch_from_a_robot_file_matches_the_preset() {
    let dir = temp_dir("id-file");
    cli(&["presets", "--write", dir.to_str().unwrap()]).unwrap();
    let rows = states(2, 20);
    let input = dir.join("states.csv");
    write_states(&input, 2, &rows);
    let out_file = dir.join("tau-file.csv");
    let out_preset = dir.join("tau-preset.csv");
    let robot = dir.join("planar_2r.toml");
    cli(&[
        "inverse-dynamics",
        "--robot",
        robot.to_str().unwrap(),
        "--states",
        input.to_str().unwrap(),
        "--out",
        out_file.to_str().unwrap(),
    ])
    .unwrap();
    cli(&[
        "inverse-dynamics",
        "--preset",
        "planar_2r",
        "--states",
        input.to_str().unwrap(),
        "--out",
        out_preset.to_str().unwrap(),
    ])
    .unwrap();
    assert_eq!(read_tau(&out_file, 2), read_tau(&out_preset, 2));
}

#[test]
fn bad_states_are_rejected_and_nothing_is_written() {
    let dir = temp_dir("id-bad");
    let input = dir.join("states.csv");
    let out = dir.join("tau.csv");
    let run = || {
        cli(&[
            "inverse-dynamics",
            "--preset",
            "planar_2r",
            "--states",
            input.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .unwrap_err()
        .to_string()
    };
    std::fs::write(&input, "q1,q2,qd1,qd2,qdd1\n0,0,0,0,0\n").unwrap();
    let e = run();
    assert!(
        e.contains("missing column `qdd2`") && e.contains("2 joints"),
        "{e}"
    );
    std::fs::write(
        &input,
        "q1,q2,qd1,qd2,qdd1,qdd2\n0,0,0,0,0,0\n0,0,x,0,0,0\n",
    )
    .unwrap();
    let e = run();
    assert!(
        e.contains("states.csv:3:") && e.contains("column `qd1`: \"x\" is not a number"),
        "{e}"
    );
    std::fs::write(&input, "q1,q2,qd1,qd2,qdd1,qdd2\n0,0,0,0,0,0\n0,0,0\n").unwrap();
    let e = run();
    assert!(
        e.contains("states.csv:3:") && e.contains("malformed CSV row"),
        "{e}"
    );
    assert!(!out.exists(), "no output may be written for a bad input");
    // No temporary file is left behind either.
    let left: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left, vec![std::ffi::OsString::from("states.csv")]);
}
