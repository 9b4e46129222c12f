//! Processor-in-the-loop: the Cortex-M4F image on QEMU against the plant,
//! held against the in-process run of the same scenario.
//!
//! These need QEMU and the thumbv7em toolchain (`bash scripts/target.sh
//! install`), and build the images through `scripts/target.sh pil-image`,
//! so they are `#[ignore]`d in the plain host test run; the test command
//! (`scripts/test-all.sh`) runs them after the Cortex-M part with
//! `cargo test --release -p host-sim --test pil -- --ignored` (in
//! parallel: each run is its own QEMU process on its own stdio serial
//! line, and `target.sh pil-image` builds one image at a time).
//!
//! Why the two runs can differ at all: the firmware is the same `f32` code
//! compiled for two targets (x86-64 SSE and Cortex-M4F VFP), both IEEE 754
//! single precision with no fused multiply-add and gearbot's own f32 trig,
//! so they agree to the bit unless a compiler contracts or reorders
//! operations differently; the bound below is what the issue allows
//! (1e-3 rad), and the runs measured so far agree exactly.

mod common;

use common::scenario_file as file;
use host_sim::pil;
use host_sim::scenario;
use std::path::Path;

const BOUND: f64 = 1e-3;

/// Runs `name` on the emulated MCU and in process; checks they agree.
fn agrees(name: &str) -> host_sim::sim::RunOutput {
    let r = scenario::load(Some(&file(name))).unwrap_or_else(|e| panic!("{name}: {e}"));
    // The tests run from the crate folder; the image build needs the root.
    std::env::set_current_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join("..")).unwrap();
    let (out, cmp) = pil::run(&r, false, None, true).unwrap_or_else(|e| panic!("{name}: {e:#}"));
    let cmp = cmp.unwrap();
    assert!(
        cmp.max_position <= BOUND && cmp.state_mismatches == 0,
        "{name}: {cmp}"
    );
    let instr = out.log.column("instructions").expect("instruction column");
    assert!(
        instr.iter().all(|&i| i > 0.0),
        "{name}: a step with no counted instructions"
    );
    out
}

#[test]
#[ignore = "needs QEMU and the thumbv7em toolchain; run by scripts/test-all.sh"]
fn default_scenario_agrees_and_is_deterministic() {
    let a = agrees("default");
    let r = scenario::load(Some(&file("default"))).unwrap();
    let (b, _) = pil::run(&r, false, None, false).unwrap();
    assert_eq!(a.log.header, b.log.header);
    // Byte-identical logs run after run: compare every value's bits.
    for (x, y) in a.log.rows.iter().zip(&b.log.rows) {
        assert!(
            x.iter().zip(y).all(|(p, q)| p.to_bits() == q.to_bits()),
            "rows differ at t = {}",
            x[0]
        );
    }
    // The 2R control step, counted on the image: the same order as the
    // QEMU demo's figure (ci/expected/qemu-icount.txt), far below the
    // 1 ms period at 168 MHz (168 000).
    let instr = a.log.column("instructions").unwrap();
    let mean = instr.iter().sum::<f64>() / instr.len() as f64;
    assert!(mean > 500.0 && mean < 20_000.0, "mean step {mean}");
}

#[test]
#[ignore = "needs QEMU and the thumbv7em toolchain; run by scripts/test-all.sh"]
fn puma_agrees() {
    agrees("puma560_move");
}

/// Issue 23 item 5 on the image: its drive carries the motor's `I²t`
/// model from the setup (wire version 5), derates under the held load and
/// trips on the saturation at the same step as in process.
#[test]
#[ignore = "needs QEMU and the thumbv7em toolchain; run by scripts/test-all.sh"]
fn the_i2t_stall_agrees() {
    let out = agrees("stall_i2t");
    let (t, first) = out.summary.first_fault.expect("a fault");
    assert!(first.starts_with("TorqueSaturation (joint 1)"), "{first}");
    assert!((1.3..2.0).contains(&t), "{t}");
}

/// Each scenario agrees, and each but `quadrature` (no fault) trips.
fn wire_scenarios_agree(names: &[&str]) {
    for &name in names {
        let out = agrees(name);
        assert!(
            !out.summary.faults.is_empty() || name == "quadrature",
            "{name}: no fault"
        );
    }
}

// The wire faults in two tests of about equal length, so the parallel test
// threads finish together.
#[test]
#[ignore = "needs QEMU and the thumbv7em toolchain; run by scripts/test-all.sh"]
fn wire_faults_agree_spi_parity_jump() {
    wire_scenarios_agree(&[
        "fault_spi_failure",
        "fault_encoder_parity",
        "fault_encoder_jump",
    ]);
}

#[test]
#[ignore = "needs QEMU and the thumbv7em toolchain; run by scripts/test-all.sh"]
fn wire_faults_agree_freeze_flag_and_quadrature() {
    wire_scenarios_agree(&[
        "fault_encoder_freeze",
        "fault_encoder_error_flag",
        "quadrature",
    ]);
}

#[test]
#[ignore = "needs QEMU and the thumbv7em toolchain; run by scripts/test-all.sh"]
fn deadline_overrun_is_decided_by_the_images_own_count() {
    let out = agrees("fault_deadline_overrun");
    assert!(out.summary.faults.iter().any(|f| f == "DeadlineOverrun"));
    // Before the injected stall the steps fit the deadline; during it, the
    // counted instructions exceed it.
    let t = out.log.column("t").unwrap();
    let instr = out.log.column("instructions").unwrap();
    let before = instr[t.iter().position(|&t| t >= 0.2).unwrap()];
    let during = instr[t.iter().position(|&t| t >= 0.3005).unwrap()];
    assert!(
        before < 168_000.0 && during > 168_000.0,
        "{before} {during}"
    );
}

#[test]
#[ignore = "needs QEMU and the thumbv7em toolchain; run by scripts/test-all.sh"]
fn an_image_for_another_robot_is_refused() {
    std::env::set_current_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join("..")).unwrap();
    let puma = pil::image::build(&gearbot_core::presets::puma560_spec::<f64>()).unwrap();
    let r = scenario::load(Some(&file("default"))).unwrap();
    let err = pil::run(&r, false, Some(&puma), false).unwrap_err();
    let msg = format!("{err:#}");
    assert!(msg.contains("built for another robot (6 joints"), "{msg}");
}

/// A move the image refuses (its target outside a position limit, planted
/// after `resolve`, whose own check would refuse it first) stops the run
/// with the same words as in process: the scenario's move, the joint from
/// 1 and the limit (the wire carries the reason; it was a bare flag).
#[test]
#[ignore = "needs QEMU and the thumbv7em toolchain; run by scripts/test-all.sh"]
fn a_move_the_image_refuses_is_named_as_in_process() {
    let mut r = scenario::load(Some(&file("default"))).unwrap();
    let traj = r.scenario.trajectory.as_mut().unwrap();
    traj.moves[0].target = Some(vec![0.5, 3.5]);
    let here = format!("{:#}", host_sim::sim::run(&r, false).unwrap_err());
    assert!(
        here.contains("[[trajectory.moves]] 0: refused by the firmware: its target is outside joint 2's position limits [-3, 3]"),
        "{here}"
    );
    std::env::set_current_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join("..")).unwrap();
    let there = format!("{:#}", pil::run(&r, false, None, false).unwrap_err());
    assert!(
        there.contains("[[trajectory.moves]] 0: refused by the firmware: its target is outside joint 2's position limits [-3, 3]"),
        "{there}"
    );
}

/// Issue 27's arm with rotated frames and a limit at 0 (examples/rotated-arm,
/// imported as the README says) on the emulated MCU: it arms at its home
/// pose with motors sized from its file and agrees with the in-process run.
#[test]
#[ignore = "needs QEMU and the thumbv7em toolchain; run by scripts/test-all.sh"]
fn the_rotated_arm_agrees() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let dir = std::env::temp_dir().join(format!("host-sim-pil-rotated-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let arm = dir.join("arm.toml");
    host_sim::cli::main_with([
        "host-sim",
        "import-urdf",
        root.join("examples/rotated-arm/arm.urdf").to_str().unwrap(),
        "--actuators",
        root.join("examples/rotated-arm/arm.side.toml")
            .to_str()
            .unwrap(),
        "--lock",
        "finger=0",
        "--out",
        arm.to_str().unwrap(),
    ])
    .unwrap();
    let s = dir.join("move.toml");
    std::fs::write(
        &s,
        "name = \"rotated\"\n[robot]\nfile = \"arm.toml\"\n[trajectory]\n\
         [[trajectory.moves]]\ntarget = [0.3, 0.5, -0.5, 0.2, 0.3, 0.2]\nduration = 1.5\n",
    )
    .unwrap();
    let r = scenario::load(Some(&s)).unwrap();
    std::env::set_current_dir(&root).unwrap();
    let (out, cmp) = pil::run(&r, false, None, true).unwrap_or_else(|e| panic!("{e:#}"));
    let cmp = cmp.unwrap();
    assert!(
        cmp.max_position <= BOUND && cmp.state_mismatches == 0,
        "{cmp}"
    );
    assert!(out.summary.first_fault.is_none(), "{}", out.summary.text());
    assert!(
        out.summary.commissioning.starts_with("passed"),
        "{}",
        out.summary.text()
    );
}
