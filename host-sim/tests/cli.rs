//! The command line, run through the library entry point.

mod common;
use common::{cli, temp_dir};
use gearbot_core::algorithm::gravity_torques;
use gearbot_core::{Data, Model};
use host_sim::robot_file::{load_robot, AnySpec};

#[test]
fn presets_write_every_file_and_each_checks() {
    let dir = temp_dir("presets");
    cli(&["presets", "--write", dir.to_str().unwrap()]).unwrap();
    for name in host_sim::presets::PRESET_NAMES {
        let p = dir.join(format!("{name}.toml"));
        assert_eq!(
            load_robot(&p).unwrap(),
            host_sim::presets::preset_spec(name).unwrap(),
            "{name}"
        );
        cli(&["check", p.to_str().unwrap()]).unwrap();
    }
}

#[test]
fn run_writes_log_plots_summary_and_resolved_scenario() {
    let dir = temp_dir("run");
    let resolved = dir.join("resolved.toml");
    cli(&[
        "run",
        "--out",
        dir.to_str().unwrap(),
        "--write-resolved",
        resolved.to_str().unwrap(),
        "--seed",
        "7",
    ])
    .unwrap();
    for f in [
        "log.csv",
        "summary.txt",
        "scenario.resolved.toml",
        "joint_angles.svg",
        "tracking_error.svg",
        "torques.svg",
        "kinetic_energy.svg",
    ] {
        let p = dir.join(f);
        assert!(p.metadata().unwrap().len() > 100, "{f}");
    }
    let svg = std::fs::read_to_string(dir.join("torques.svg")).unwrap();
    assert!(
        svg.starts_with("<svg") && svg.contains("<text") && svg.contains("Joint torque, joint 1")
    );
    let log = std::fs::read_to_string(dir.join("log.csv")).unwrap();
    let header = log.lines().next().unwrap();
    assert!(header.starts_with("t,state,faults,q1,q2,q_meas1"));
    assert_eq!(log.lines().count(), 1501);
    let r = std::fs::read_to_string(&resolved).unwrap();
    assert!(r.contains("seed = 7") && r.contains("[robot.inline]"));
    // Running the resolved file reproduces the log.
    let dir2 = temp_dir("run-again");
    cli(&[
        "run",
        resolved.to_str().unwrap(),
        "--out",
        dir2.to_str().unwrap(),
        "--no-plots",
    ])
    .unwrap();
    assert_eq!(std::fs::read_to_string(dir2.join("log.csv")).unwrap(), log);
}

#[test]
fn compare_planets_tabulates_and_plots() {
    let dir = temp_dir("planets");
    cli(&["compare-planets", "--out", dir.to_str().unwrap()]).unwrap();
    let csv = std::fs::read_to_string(dir.join("compare-planets.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 8, "3..=6 planets x 2 elbows");
    for f in [
        "compare-planets.svg",
        "compare-planets-series.svg",
        "compare-planets.txt",
    ] {
        assert!(dir.join(f).exists(), "{f}");
    }
    let cases = host_sim::tools::compare_planets().unwrap();
    // More planets: more inertia on the sun side, so more torque and energy.
    let down: Vec<_> = cases
        .iter()
        .filter(|c| c.elbow == host_sim::traj::ElbowKind::Down)
        .collect();
    for w in down.windows(2) {
        assert!(w[1].peak_energy > w[0].peak_energy);
        assert!(w[1].rms_torque[0] > w[0].rms_torque[0]);
    }
}

#[test]
fn energy_along_the_planar_move() {
    let dir = temp_dir("energy");
    let out = dir.join("energy.csv");
    cli(&[
        "energy",
        "--preset",
        "planar_2r",
        "--out",
        out.to_str().unwrap(),
    ])
    .unwrap();
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.starts_with("t,T_link1,T_link2,T_base,T_total,V"));
    assert_eq!(text.lines().count(), 1 + 1001);
    assert!(dir.join("energy.svg").exists());
    // Rest at both ends, per-link energies sum to the total.
    let rows: Vec<Vec<f64>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    assert!(rows[0][4].abs() < 1e-12 && rows[1000][4].abs() < 1e-9);
    for r in &rows {
        assert!((r[1] + r[2] + r[3] - r[4]).abs() < 1e-9);
    }
}

/// The shipped example: a planar arm with a fixed tool flange.
const URDF: &str = include_str!("../robots/planar_arm.urdf");
/// Its drive data.
const SIDE: &str = include_str!("../robots/planar_arm.side.toml");

#[test]
fn urdf_import_with_side_file() {
    let dir = temp_dir("urdf");
    let (urdf, side, out) = (
        dir.join("arm.urdf"),
        dir.join("arm.side.toml"),
        dir.join("arm.toml"),
    );
    std::fs::write(&urdf, URDF).unwrap();
    std::fs::write(&side, SIDE).unwrap();
    cli(&[
        "import-urdf",
        urdf.to_str().unwrap(),
        "--actuators",
        side.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ])
    .unwrap();
    let AnySpec::J2(spec) = load_robot(&out).unwrap() else {
        panic!("two moving joints")
    };
    assert_eq!(spec.actuators[0].gear_ratio, 40.0);
    assert_eq!(spec.actuators[1].efficiency, 0.9);
    assert_eq!(spec.joints[0].friction.viscous, 0.2);
    assert!(spec.joints[1].limits.position.is_none(), "continuous");
    // Gravity torques against the hand formula, with the fixed tool welded
    // onto the forearm at 0.3 m.
    let model = Model::new(&spec).unwrap();
    let mut data = Data::new();
    let q = [0.3, -0.7];
    let g = *gravity_torques(&model, &mut data, &q);
    let (c1, c12) = (q[0].cos(), (q[0] + q[1]).cos());
    let fore = 2.0 * 0.15 + 0.5 * 0.3; // first moment of forearm + tool about the elbow
    let t2 = 9.81 * fore * c12;
    let t1 = 9.81 * (3.0 * 0.2 * c1 + 2.5 * 0.4 * c1) + t2;
    assert!(
        (g[0] - t1).abs() < 1e-9 && (g[1] - t2).abs() < 1e-9,
        "{g:?} vs [{t1}, {t2}]"
    );
}

#[test]
fn urdf_errors_name_line_and_what_is_wrong() {
    let dir = temp_dir("urdf-bad");
    let (urdf, side, out) = (
        dir.join("arm.urdf"),
        dir.join("side.toml"),
        dir.join("arm.toml"),
    );
    let run = |u: &str, s: Option<&str>| -> String {
        std::fs::write(&urdf, u).unwrap();
        let mut args = vec![
            "import-urdf",
            urdf.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ];
        if let Some(s) = s {
            std::fs::write(&side, s).unwrap();
            args.extend(["--actuators", side.to_str().unwrap()]);
        }
        let e = cli(&args).unwrap_err().to_string();
        assert!(!out.exists(), "nothing written: {e}");
        e
    };
    let e = run(&URDF.replace("</robot>", ""), None);
    assert!(e.contains("arm.urdf:") && e.contains("XML"), "{e}");
    let bad = URDF.replace("<mass value=\"2.0\"/>", "<mass value=\"two\"/>");
    let line = bad.lines().position(|l| l.contains("two")).unwrap();
    let e = run(&bad, None);
    // The bad <mass> element is named, with its line.
    assert!(
        e.contains("`value` = \"two\": expected a finite number"),
        "{e}"
    );
    assert!(e.contains(&format!("arm.urdf:{}:", line + 1)), "{e}");
    let e = run(
        &URDF.replace("type=\"continuous\"", "type=\"floating\""),
        None,
    );
    assert!(
        e.contains("joint `elbow` of type `floating` is on the chain"),
        "{e}"
    );
    let e = run(
        &URDF.replace(
            "<axis xyz=\"0 0 1\"/>\n    <limit",
            "<axis xyz=\"0 0\"/>\n    <limit",
        ),
        None,
    );
    assert!(e.contains("expected three finite numbers"), "{e}");
    let e = run(URDF, Some("[actuators.wrist]\ngear_ratio = 3.0\n"));
    assert!(
        e.contains("side.toml:1:")
            && e.contains("no moving joint `wrist`")
            && e.contains("shoulder, elbow"),
        "{e}"
    );
    let e = run(URDF, Some("[actuators.elbow]\ngear_ratio = 0.0\n"));
    assert!(
        e.contains("actuator of joint 1: gear ratio is zero") && e.contains("\"elbow\""),
        "{e}"
    );
}

#[test]
fn bad_scenarios_are_rejected_with_their_line() {
    let dir = temp_dir("scenario-bad");
    let p = dir.join("s.toml");
    let base = host_sim::scenario::DEFAULT_SCENARIO;
    let run = |text: &str| -> String {
        std::fs::write(&p, text).unwrap();
        cli(&[
            "run",
            p.to_str().unwrap(),
            "--out",
            dir.join("out").to_str().unwrap(),
        ])
        .unwrap_err()
        .to_string()
    };
    let bad = base.replace("rate_hz = 1000.0", "rate_hz = \"fast\"");
    let line = bad.lines().position(|l| l.contains("fast")).unwrap() + 1;
    let e = run(&bad);
    assert!(
        e.contains(&format!("s.toml:{line}:")) && e.contains("expected f64"),
        "{e}"
    );
    let e = run(&base.replace(
        "omega = 30.0",
        "omega = 30.0\nkp = [1.0, 2.0, 3.0]\nkd = 1.0",
    ));
    assert!(e.contains("`control.kp` has 3 values"), "{e}");
    let e = run(&base.replace("preset = \"planar_2r\"", "preset = \"planar_3r\""));
    assert!(
        e.contains("unknown preset `planar_3r`") && e.contains("puma560"),
        "{e}"
    );
    let e = run(&base.replace("tip = [0.4499, 0.5864]", "tip = [2.0, 0.0]"));
    assert!(e.contains("out of the arm's reach"), "{e}");
    let e = run(&format!("{base}\n[[events]]\nat = 0.5\n"));
    let line = format!("{base}\n[[events]]").lines().count();
    assert!(
        e.contains(&format!("s.toml:{line}:")) && e.contains("exactly one of `payload`"),
        "{e}"
    );
    let e = run(&format!(
        "{base}\n[[events]]\nat = 0.5\nfault = {{ kind = \"setpoint_stop\" }}\n"
    ));
    assert!(e.contains("needs `[trajectory] stream = true`"), "{e}");
    let e = run(&format!(
        "{base}\n[[events]]\nat = 0.5\nfault = {{ kind = \"encoder_melt\" }}\n"
    ));
    assert!(
        e.contains("unknown variant `encoder_melt`") && e.contains("`encoder_freeze`"),
        "{e}"
    );
    let e = run(&base.replace("rate_hz = 10000.0", "rate_hz = 2500.0"));
    assert!(e.contains("integer multiple"), "{e}");
    assert!(
        !dir.join("out").exists(),
        "nothing written for a refused scenario"
    );
}

/// `[control.online]` runs with the in-process firmware only: `--pil`
/// refuses it before building an image, naming the section; a bad field
/// is refused with its name.
#[test]
fn online_estimator_is_in_process_only_and_checked() {
    let file = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/online_payload.toml");
    let e = cli(&["run", file, "--pil"]).unwrap_err().to_string();
    assert!(
        e.contains("[control.online]") && e.contains("in-process"),
        "{e}"
    );
    let text = std::fs::read_to_string(file)
        .unwrap()
        .replace("max_coulomb = 10.0", "max_coulomb = 10.0\nforgetting = 1.5");
    let dir = temp_dir("online_bad");
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, text).unwrap();
    let e = cli(&["run", bad.to_str().unwrap()])
        .unwrap_err()
        .to_string();
    assert!(e.contains("forgetting"), "{e}");
}
