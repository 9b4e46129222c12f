//! `host-sim codegen`: writes gearbot-robot's module for a robot file, and
//! refuses a bad file with the error `host-sim check` gives.

mod common;
use common::{cli, temp_dir};

#[test]
fn codegen_writes_the_module_of_the_file() {
    let dir = temp_dir("codegen");
    let robot = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/two_link.toml");
    let out = dir.join("robot.rs");
    cli(&["codegen", robot, "--out", out.to_str().unwrap()]).unwrap();
    let text = std::fs::read_to_string(&out).unwrap();
    let (mark, code) = text.split_once('\n').unwrap();
    assert!(
        mark.starts_with("// written by host-sim, checksum "),
        "{mark}"
    );
    let want = gearbot_robot::codegen::generate_file(robot.as_ref()).unwrap();
    assert_eq!(code, want);
    assert!(code.contains("pub const N: usize = 2;"), "{code}");
    assert!(code.contains("// joints[1] \"elbow\" (revolute)"), "{code}");
    assert!(
        code.contains("pub const SPEC_F32: RobotSpec<f32, N>"),
        "{code}"
    );
    assert!(
        code.contains("pub static MODEL: gearbot_core::Model<f32, N> = MODEL_F32;"),
        "{code}"
    );
}

/// `--out` is safe like host-sim's other outputs: its own unedited module
/// is regenerated, any other existing file is kept unless `--force`.
#[test]
fn codegen_does_not_overwrite_a_file_it_did_not_write() {
    let dir = temp_dir("codegen-force");
    let robot = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/two_link.toml");
    let out = dir.join("robot.rs");
    let args = ["codegen", robot, "--out", out.to_str().unwrap()];
    cli(&args).unwrap();
    cli(&args).expect("rewriting its own unedited module");
    let edited = std::fs::read_to_string(&out).unwrap() + "// my change\n";
    std::fs::write(&out, &edited).unwrap();
    let err = cli(&args).unwrap_err().to_string();
    assert!(err.contains("--force"), "{err}");
    assert_eq!(
        std::fs::read_to_string(&out).unwrap(),
        edited,
        "file changed"
    );
    let mine = dir.join("mine.rs");
    std::fs::write(&mine, "fn main() {}\n").unwrap();
    let err = cli(&["codegen", robot, "--out", mine.to_str().unwrap()])
        .unwrap_err()
        .to_string();
    assert!(err.contains("not overwriting"), "{err}");
    assert_eq!(std::fs::read_to_string(&mine).unwrap(), "fn main() {}\n");
    cli(&["codegen", robot, "--out", mine.to_str().unwrap(), "--force"]).unwrap();
    let code = std::fs::read_to_string(&mine).unwrap();
    assert!(code.contains("pub const N: usize = 2;"), "{code}");
}

#[test]
fn codegen_refuses_a_bad_file_like_check() {
    let dir = temp_dir("codegen-bad");
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/robots/two_link.toml"))
            .unwrap()
            .replace("mass = 2.0", "mass = -2.0");
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, text).unwrap();
    let out = dir.join("robot.rs");
    let gen = cli(&[
        "codegen",
        bad.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ])
    .unwrap_err()
    .to_string();
    let check = cli(&["check", bad.to_str().unwrap()])
        .unwrap_err()
        .to_string();
    assert_eq!(gen, check);
    assert!(gen.contains("bad.toml:"), "{gen}");
    assert!(!out.exists(), "a module was written for a bad file");
}
