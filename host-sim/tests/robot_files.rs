//! Robot files: every preset round-trips; bad files are refused with the
//! line, the field and what was expected.

use host_sim::presets::{preset_file, preset_spec, PRESET_NAMES};
use host_sim::robot_file::{parse_robot, AnySpec, RobotFile};
use std::path::Path;

fn parse(text: &str) -> Result<AnySpec, String> {
    parse_robot(Path::new("robot.toml"), text).map_err(|e| e.to_string())
}

#[test]
fn presets_round_trip() {
    for name in PRESET_NAMES.iter().copied().chain(["planar_2r_3"]) {
        let spec = preset_spec(name).unwrap();
        // The preset's own file (gearbox by teeth for the planar arm).
        let text = preset_file(name).unwrap().to_toml();
        let back = parse(&text).unwrap_or_else(|e| panic!("{name}: {e}\n{text}"));
        assert_eq!(back, spec, "{name}: preset file\n{text}");
        // The explicit form written from the spec itself.
        let text = host_sim::with_spec!(&spec, s => RobotFile::from_spec(s)).to_toml();
        let back = parse(&text).unwrap_or_else(|e| panic!("{name}: {e}\n{text}"));
        assert_eq!(back, spec, "{name}: explicit file\n{text}");
    }
}

/// The shipped hand-written robot file, the base of the bad-file cases.
const GOOD: &str = include_str!("../robots/two_link.toml");

fn line_of(text: &str, needle: &str) -> usize {
    text.lines()
        .position(|l| l.contains(needle))
        .unwrap_or_else(|| panic!("`{needle}` not in the text"))
        + 1
}

/// `text` with the first line containing `from` replaced by `to`.
fn edit(from: &str, to: &str) -> String {
    let mut done = false;
    GOOD.lines()
        .map(|l| {
            if !done && l.contains(from) {
                done = true;
                to.to_string()
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

#[track_caller]
fn rejected(text: &str, line: Option<usize>, parts: &[&str]) {
    let err = parse(text).expect_err("the file must be refused");
    if let Some(l) = line {
        assert!(
            err.starts_with(&format!("robot.toml:{l}:")),
            "expected line {l} in:\n{err}"
        );
    }
    for p in parts {
        assert!(err.contains(p), "expected `{p}` in:\n{err}");
    }
}

#[test]
fn the_good_file_is_good() {
    let spec = parse(GOOD).unwrap();
    assert_eq!(spec.joints(), 2);
    // Every geometry kind and both actuator forms round-trip too.
    let text = host_sim::with_spec!(&spec, s => RobotFile::from_spec(s)).to_toml();
    assert_eq!(parse(&text).unwrap(), spec);
}

#[test]
fn syntax_error_names_the_line() {
    let bad = edit("name = \"elbow\"", "name = \"elbow");
    rejected(&bad, Some(line_of(&bad, "name = \"elbow")), &["string"]);
}

#[test]
fn wrong_type_names_field_and_expectation() {
    let bad = edit("gear_ratio = 50.0", "gear_ratio = \"fifty\"");
    rejected(
        &bad,
        Some(line_of(&bad, "gear_ratio")),
        &[
            "invalid type: string \"fifty\", expected f64",
            "gear_ratio = \"fifty\"",
        ],
    );
}

#[test]
fn unknown_field_lists_the_known_ones() {
    let bad = edit("efficiency = 0.9", "eficiency = 0.9");
    rejected(
        &bad,
        Some(line_of(&bad, "eficiency")),
        &["unknown field `eficiency`", "`efficiency`"],
    );
}

#[test]
fn missing_field_is_named() {
    let bad = edit(
        "link = { mass = 1.0,",
        "link = { mass = 1.0, com = [0.1, 0.0, 0.0] }",
    );
    rejected(
        &bad,
        Some(line_of(&bad, "link = { mass = 1.0")),
        &["missing field `inertia`"],
    );
}

#[test]
fn unknown_joint_kind() {
    let bad = edit("kind = \"revolute\"", "kind = \"rotary\"");
    rejected(
        &bad,
        Some(line_of(&bad, "rotary")),
        &["unknown variant `rotary`", "`revolute`", "`prismatic`"],
    );
}

#[test]
fn unknown_geometry_kind() {
    let bad = edit("geometry.dh", "geometry.denavit = { a = 0.3 }");
    rejected(
        &bad,
        Some(line_of(&bad, "denavit")),
        &["unknown variant `denavit`", "`modified_dh`"],
    );
}

#[test]
fn wrong_array_length() {
    let bad = edit(
        "inertia = [0.0005",
        "link = { mass = 1.0, com = [0.1, 0.0], inertia = [0.0005, 0.01, 0.01] }",
    );
    rejected(&bad, Some(line_of(&bad, "com = [0.1, 0.0]")), &["3"]);
}

#[test]
fn bad_carrier() {
    let bad = edit("carrier = \"inboard\"", "carrier = \"link x\"");
    rejected(
        &bad,
        Some(line_of(&bad, "link x")),
        &["invalid carrier `link x`", "\"link N\""],
    );
}

#[test]
fn negative_mass_is_a_model_error_at_its_joint() {
    let bad = edit(
        "link = { mass = 1.0",
        "link = { mass = -1.0, com = [0.1, 0.0, 0.0], inertia = [0.0005, 0.01, 0.01] }",
    );
    rejected(
        &bad,
        Some(line_of(GOOD, "name = \"elbow\"") - 1),
        &["link 1: mass must be positive", "joints[1] \"elbow\""],
    );
}

#[test]
fn non_unit_axis() {
    let bad = edit(
        "geometry.origin",
        "geometry.origin = { xyz = [0.3, 0.0, 0.0], axis = [0.0, 0.0, 2.0] }",
    );
    rejected(
        &bad,
        None,
        &["joint 1: axis must be a unit vector", "elbow"],
    );
}

#[test]
fn inconsistent_teeth_point_at_the_stage() {
    let bad = edit("planets = 3", "planets = 3\nring_teeth = 61");
    rejected(
        &bad,
        Some(line_of(&bad, "[[joints.actuator.gearbox.stages]]")),
        &["planetary stage 0 of joint 1", "ring = sun + 2 x planet"],
    );
}

#[test]
fn zero_planets() {
    let bad = edit("planets = 3", "planets = 0");
    rejected(
        &bad,
        None,
        &["planetary stage 0 of joint 1", "at least one planet"],
    );
}

#[test]
fn inverted_limits() {
    let bad = edit("limits = ", "limits = { position = [2.0, -2.0] }");
    rejected(
        &bad,
        Some(line_of(GOOD, "[[joints]]")),
        &["joint 0: limits must be", "min <= max"],
    );
}

#[test]
fn impossible_inertia() {
    let bad = edit(
        "inertia = [0.001",
        "link = { mass = 2.0, inertia = [0.001, 0.02, 0.5] }",
    );
    rejected(&bad, None, &["link 0", "triangle inequality"]);
}

#[test]
fn gear_ratio_required_without_gearbox() {
    let bad = edit("gear_ratio = 50.0", "");
    rejected(
        &bad,
        None,
        &[
            "joints[0] \"shoulder\": actuator",
            "missing field `gear_ratio`",
        ],
    );
}

#[test]
fn gear_ratio_conflicts_with_gearbox() {
    let bad = edit(
        "[joints.actuator.gearbox]",
        "[joints.actuator]\ngear_ratio = 3.0\n[joints.actuator.gearbox]",
    );
    rejected(&bad, None, &["`gear_ratio` is derived from the gearbox"]);
}

#[test]
fn coulomb_given_twice() {
    let bad = edit(
        "friction = ",
        "friction = { coulomb = 0.5, coulomb_positive = 0.4 }",
    );
    rejected(&bad, None, &["either `coulomb` or `coulomb_positive`"]);
}

#[test]
fn efficiency_out_of_range() {
    let bad = edit("efficiency = 0.9", "efficiency = 1.5");
    rejected(
        &bad,
        None,
        &["actuator of joint 0: efficiency must be in (0, 1]"],
    );
}

#[test]
fn no_joints() {
    rejected(
        "name = \"empty\"\njoints = []\n",
        None,
        &["at least one `[[joints]]`"],
    );
}

#[test]
fn too_many_joints() {
    let joint = "[[joints]]\nkind = \"prismatic\"\ngeometry.dh = {}\nlink = { mass = 1.0, inertia = [0.1, 0.1, 0.1] }\n";
    let text = joint.repeat(9);
    let ninth = text.match_indices("[[joints]]").nth(8).unwrap().0;
    let line = text[..ninth].lines().count() + 1;
    rejected(&text, Some(line), &["9 joints: at most 8"]);
}

#[test]
fn payload_with_negative_radius() {
    let bad = format!("{GOOD}\n[payload]\nmass = 1.0\nradius = -0.1\n");
    // `[payload]` after the joints tables is a top-level table.
    rejected(&bad, None, &["payload: radius must be >= 0"]);
}
