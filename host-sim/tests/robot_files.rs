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
