//! Issue 27's walkthrough: a URDF with rotated frames, limits at 0 and a
//! gripper (examples/rotated-arm) through import, check and run; the exit
//! status and first summary line of a run that never armed.

mod common;
use common::{cli, temp_dir};
use std::path::{Path, PathBuf};
use std::process::Command;

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(p)
}

fn import(dir: &Path, side: &str, locks: &[&str]) -> (String, host_sim::urdf::Imported) {
    let urdf = repo("examples/rotated-arm/arm.urdf");
    let text = std::fs::read_to_string(&urdf).unwrap();
    let side_path = dir.join("side.toml");
    std::fs::write(&side_path, side).unwrap();
    let options = host_sim::urdf::ImportOptions {
        tip: None,
        locks: locks
            .iter()
            .map(|l| {
                let (n, v) = l.split_once('=').unwrap();
                (n.to_string(), v.parse().unwrap())
            })
            .collect(),
    };
    let i = host_sim::urdf::import(&urdf, &text, Some((&side_path, side)), &options).unwrap();
    (i.warnings.join("\n"), i)
}

fn side() -> String {
    std::fs::read_to_string(repo("examples/rotated-arm/arm.side.toml")).unwrap()
}

#[test]
fn the_gripper_without_drive_data_is_named_with_the_lock_that_removes_it() {
    let dir = temp_dir("walk-gripper");
    let (w, i) = import(&dir, &side(), &[]);
    assert_eq!(i.chain.len(), 7);
    assert!(
        w.contains("joint 7 `finger` has no actuator data") && w.contains("`--lock finger=0`"),
        "{w}"
    );
    // Locked as the warning says: 6 joints, no warning at all (every
    // rotor axis of the example is along its joint).
    let (w, i) = import(&dir, &side(), &["finger=0"]);
    assert_eq!(i.chain.len(), 6);
    assert!(w.is_empty(), "{w}");
}

#[test]
fn gearbox_axes_come_from_the_frames_and_a_rotor_off_the_axis_is_reported() {
    let dir = temp_dir("walk-axes");
    let (_, i) = import(&dir, &side(), &["finger=0"]);
    let shoulder = i.robot.joints[1].get_ref();
    let g = shoulder
        .actuator
        .as_ref()
        .unwrap()
        .gearbox
        .as_ref()
        .unwrap();
    // rpy = (1.5708, 0, 0) turns z to -y in the turret's frame.
    let want = [0.0, -1.0, 0.0];
    for (got, want) in g.inboard_axis.iter().zip(want) {
        assert!((got - want).abs() < 1e-5, "{:?}", g.inboard_axis);
    }
    assert_eq!(g.outboard_axis, [0.0, 0.0, 1.0]);
    // The wrist_roll rotor given as z (the unrotated guess) instead of
    // R(rpy)·z = x: reported with the right axis.
    let wrong = side().replacen(
        "ratio = 30.0\naxis = [1.0, 0.0, 0.0]\naxial_inertia = 3e-6",
        "ratio = 30.0\naxis = [0.0, 0.0, 1.0]\naxial_inertia = 3e-6",
        1,
    );
    assert_ne!(wrong, side());
    let (w, _) = import(&dir, &wrong, &["finger=0"]);
    assert!(
        w.contains("joint 4 `wrist_roll`: actuators.wrist_roll.rotors[0].axis = [0.0, 0.0, 1.0] is not along the joint axis"),
        "{w}"
    );
    // A gearbox axis given off the joint axis: reported too.
    let given = side().replacen(
        "gearbox.motor = { axial_inertia = 2e-5 }",
        "gearbox.motor = { axial_inertia = 2e-5 }\ngearbox.inboard_axis = [0.0, 0.0, 1.0]",
        1,
    );
    let (w, _) = import(&dir, &given, &["finger=0"]);
    assert!(
        w.contains("actuators.shoulder.gearbox.inboard_axis = [0.0, 0.0, 1.0] is not along"),
        "{w}"
    );
}

#[test]
fn check_prints_the_per_joint_table_at_the_home_pose() {
    let dir = temp_dir("walk-check");
    let (_, i) = import(&dir, &side(), &["finger=0"]);
    let robot = dir.join("arm.toml");
    std::fs::write(&robot, i.robot.to_toml()).unwrap();
    let spec = host_sim::robot_file::load_robot(&robot).unwrap();
    let t = host_sim::check_report::table(&robot, &spec).unwrap();
    let rows: Vec<&str> = t.lines().collect();
    assert_eq!(rows.len(), 8, "{t}");
    // The shoulder: 25:1 from the teeth, limits from 0, home 0.1.
    assert!(
        rows[2].contains("shoulder") && rows[2].contains("   25 "),
        "{t}"
    );
    assert!(rows[2].contains("[0.000, 2.600]"), "{t}");
    assert!(
        t.contains("home pose [0.0, 0.1, -0.1, 0.0, 0.0, 0.0]"),
        "{t}"
    );
    cli(&["check", robot.to_str().unwrap()]).unwrap();
}

/// The worst-gravity column searches the poses inside the limits: one
/// link of 1 kg, 0.3 m from a joint whose axis is across gravity, holds
/// `1 × 9.81 × 0.3 = 2.943` N·m at `q = 0`, the middle of its limits, and
/// less everywhere else (`|cos q|`; 1.59 N·m at either limit). The search
/// covers the 3 grid poses of the joint and 512 more.
#[test]
fn check_finds_the_worst_gravity_torque_inside_the_limits() {
    let dir = temp_dir("walk-worst-g");
    let robot = dir.join("r.toml");
    std::fs::write(
        &robot,
        "gravity = [0.0, -9.81, 0.0]\n[[joints]]\nkind = \"revolute\"\ngeometry.dh = { a = 0.3 }\n\
         limits = { position = [-1.0, 1.0], torque = 10.0 }\n\
         link = { mass = 1.0, inertia = [0.001, 0.001, 0.001] }\n",
    )
    .unwrap();
    let spec = host_sim::robot_file::load_robot(&robot).unwrap();
    let t = host_sim::check_report::table(&robot, &spec).unwrap();
    let row = t.lines().nth(1).unwrap();
    assert!(row.contains("2.943  7.06 (71 %)"), "{t}");
    assert!(t.contains("over 515 poses inside the limits"), "{t}");
}

#[test]
fn a_home_on_a_limit_is_refused_and_one_inside_is_not() {
    let dir = temp_dir("walk-home");
    let file = |home: &str| {
        let p = dir.join("r.toml");
        std::fs::write(
            &p,
            format!(
                "[[joints]]\nkind = \"revolute\"\nhome = {home}\ngeometry.dh = {{ a = 0.3 }}\n\
                 limits = {{ position = [0.0, 2.0] }}\nlink = {{ mass = 1.0, inertia = [0.01, 0.01, 0.01] }}\n"
            ),
        )
        .unwrap();
        p
    };
    let e = cli(&["check", file("0.0").to_str().unwrap()]).unwrap_err();
    assert!(
        format!("{e:#}").contains("home = 0 must lie strictly inside limits.position"),
        "{e:#}"
    );
    cli(&["check", file("0.5").to_str().unwrap()]).unwrap();
}

fn run_status(scenario: &Path, out: &Path) -> (i32, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_host-sim"))
        .args([
            "run",
            scenario.to_str().unwrap(),
            "--no-plots",
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into(),
    )
}

#[test]
fn a_run_that_never_armed_exits_3_and_says_so_first_and_one_that_ran_exits_0() {
    let dir = temp_dir("walk-exit");
    let (code, out) = run_status(
        &repo("host-sim/scenarios/fault_reversed_lead.toml"),
        &dir.join("rev"),
    );
    assert_eq!(code, host_sim::sim::EXIT_NOT_ARMED, "{out}");
    let first = out.lines().next().unwrap();
    assert!(first.contains("FAILED, the firmware never armed"), "{out}");
    assert!(
        !out.contains("rms err"),
        "a table printed as if it ran:\n{out}"
    );
    assert!(
        out.contains("failed its polarity check (Reversed): refused to arm")
            && out.contains("(Reversed: the joint moved the negative way"),
        "{out}"
    );
    let (code, out) = run_status(&repo("host-sim/scenarios/default.toml"), &dir.join("ok"));
    assert_eq!(code, 0, "{out}");
    assert!(
        out.lines()
            .next()
            .unwrap()
            .contains(": ok, the firmware armed"),
        "{out}"
    );
    assert!(out.contains("rms err"), "{out}");
}
