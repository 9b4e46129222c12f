//! URDF import: what is welded, held and refused, with the exact messages.
//! (The dynamics of every fixture are held against Pinocchio by
//! `tests/python/urdf_pinocchio.py`, run by `scripts/test-all.sh`.)
// Angles next to π/2 (not equal to it) are the point of these tests.
#![allow(clippy::approx_constant)]

use gearbot_core::spatial::{Mat3, Transform, Vec3};
use gearbot_robot::robot_file::{GeometryFile, RobotFile};
use gearbot_robot::urdf::{import, ImportOptions, Imported};
use gearbot_robot::FileError;
use std::path::Path;

const UR: &str = include_str!("urdf/ur_like.urdf");
const PANDA: &str = include_str!("urdf/panda_like.urdf");
const GIMBAL: &str = include_str!("urdf/gimbal.urdf");
const HUMANOID: &str = include_str!("urdf/humanoid_upper.urdf");
const GRIPPER: &str = include_str!("urdf/gripper_tree.urdf");

fn opts(tip: Option<&str>, locks: &[(&str, f64)]) -> ImportOptions {
    ImportOptions {
        tip: tip.map(str::to_owned),
        locks: locks.iter().map(|(n, v)| ((*n).to_owned(), *v)).collect(),
    }
}

fn ok(text: &str, o: &ImportOptions) -> Imported {
    import(Path::new("arm.urdf"), text, None, o).unwrap_or_else(|e| panic!("{e}"))
}

fn err(text: &str, o: &ImportOptions) -> FileError {
    match import(Path::new("arm.urdf"), text, None, o) {
        Ok(i) => panic!("accepted: {:?}", i.chain),
        Err(e) => e,
    }
}

/// 1-based line of the first line containing `needle`.
fn line_of(text: &str, needle: &str) -> usize {
    1 + text
        .lines()
        .position(|l| l.contains(needle))
        .unwrap_or_else(|| panic!("no `{needle}`"))
}

fn link(name: &str) -> String {
    format!(
        "<link name=\"{name}\"><inertial><mass value=\"1\"/>\
         <inertia ixx=\"0.01\" ixy=\"0\" ixz=\"0\" iyy=\"0.01\" iyz=\"0\" izz=\"0.01\"/></inertial></link>\n"
    )
}

fn joint(name: &str, kind: &str, parent: &str, child: &str) -> String {
    format!(
        "<joint name=\"{name}\" type=\"{kind}\"><parent link=\"{parent}\"/><child link=\"{child}\"/>\
         <origin xyz=\"0.1 0 0\"/><axis xyz=\"0 0 1\"/></joint>\n"
    )
}

fn robot(parts: &[String]) -> String {
    format!("<robot name=\"t\">\n{}</robot>\n", parts.concat())
}

fn origin_matrix(j: &RobotFile, k: usize) -> (Mat3<f64>, [f64; 3]) {
    match &j.joints[k].get_ref().geometry {
        GeometryFile::Origin(o) => (Mat3::from_rpy(o.rpy[0], o.rpy[1], o.rpy[2]), o.xyz),
        other => panic!("{other:?}"),
    }
}

fn max_diff(a: &Mat3<f64>, b: &Mat3<f64>) -> f64 {
    (0..3)
        .flat_map(|r| (0..3).map(move |c| (r, c)))
        .map(|(r, c)| (a.m[r][c] - b.m[r][c]).abs())
        .fold(0.0, f64::max)
}

#[test]
fn rpy_near_the_gimbal_poles_survives_exactly() {
    for rpy in [
        [0.5, 1.570796, 0.3],
        [0.5, std::f64::consts::FRAC_PI_2, 0.3],
        [-2.0, -std::f64::consts::FRAC_PI_2, 1.0],
        [0.1, 1.5707963267, -3.0],
        [3.0, -1.5707963, 2.5],
    ] {
        let text = robot(&[
            link("a"),
            link("b"),
            format!(
                "<joint name=\"j\" type=\"revolute\"><parent link=\"a\"/><child link=\"b\"/>\
                 <origin rpy=\"{} {} {}\"/><axis xyz=\"0 1 0\"/></joint>\n",
                rpy[0], rpy[1], rpy[2]
            ),
        ]);
        let i = ok(&text, &ImportOptions::default());
        let (got, _) = origin_matrix(&i.robot, 0);
        let want = Mat3::from_rpy(rpy[0], rpy[1], rpy[2]);
        let d = max_diff(&got, &want);
        // The old importer lost 1.6e-7 rad at pitch 1.570796.
        assert!(d < 1e-15, "rpy {rpy:?}: matrix differs by {d:e}");
    }
}

/// A fixed joint with a pole rpy inside the chain composes exactly into the
/// next moving joint's origin.
#[test]
fn fixed_frames_compose_into_the_next_joint() {
    let i = ok(GIMBAL, &ImportOptions::default());
    let rpy = |r: [f64; 3]| Mat3::from_rpy(r[0], r[1], r[2]);
    let h = std::f64::consts::FRAC_PI_2;
    let fixed = Transform {
        rot: rpy([h, h, 0.0]),
        pos: Vec3::from_array([0.25, 0.01, 0.0]),
    };
    let j3 = Transform {
        rot: rpy([0.0, -1.5707964, 0.0]),
        pos: Vec3::from_array([0.0, 0.0, 0.04]),
    };
    let want = fixed.compose(&j3);
    let (got, xyz) = origin_matrix(&i.robot, 2);
    assert!(max_diff(&got, &want.rot) < 1e-15);
    let dp = (Vec3::from_array(xyz) - want.pos).norm();
    assert!(dp < 1e-16, "{dp:e}");
    // Axes are normalized, not rounded.
    let GeometryFile::Origin(o) = &i.robot.joints[0].get_ref().geometry else {
        panic!()
    };
    let n = (0.3f64 * 0.3 + 0.5 * 0.5 + 0.8 * 0.8).sqrt();
    assert_eq!(o.axis, [0.3 / n, -0.5 / n, 0.8 / n]);
}

#[test]
fn what_urdf_allows_is_accepted() {
    let i = ok(GIMBAL, &ImportOptions::default());
    let j = |k: usize| i.robot.joints[k].get_ref();
    // `<limit upper>` only: URDF's lower defaults to 0.
    assert_eq!(j(2).limits.position, Some([0.0, 0.2]));
    // Continuous: no position limits even with a <limit>.
    assert_eq!(j(1).limits.position, None);
    assert_eq!(j(1).limits.torque, Some(30.0));
    // <dynamics damping friction>.
    assert_eq!(j(2).friction.viscous, 5.0);
    assert_eq!(j(2).friction.coulomb, Some(2.0));
    // The slider link has no <inertial>: its fixed child's mass is welded in.
    assert_eq!(j(2).link.mass, 0.9);
    assert_eq!(i.chain, ["j1", "j2", "j3", "j4", "j5"]);
    assert_eq!(i.tip, "l5");
    assert_eq!(i.tip_frames, ["tip"]);
    assert!(i.robot.tool.is_none());
}

#[test]
fn fixed_branches_at_base_and_tip_are_welded() {
    let i = ok(UR, &opts(Some("tool0"), &[]));
    assert_eq!(i.chain.len(), 6);
    assert!(i.held.is_empty());
    // wrist_3 carries the camera bracket (fixed to tool0) as rigid mass.
    let last = &i.robot.joints[5].get_ref().link;
    assert!((last.mass - (0.365 + 0.25)).abs() < 1e-15, "{}", last.mass);
    // tool0 is the tool frame: flange then tool0, in wrist_3's frame.
    let t = i.robot.tool.as_ref().expect("a tool frame");
    assert_eq!(t.name.as_deref(), Some("tool0"));
    let h = std::f64::consts::FRAC_PI_2;
    let want = Mat3::from_rpy(0.0, -h, -h) * Mat3::from_rpy(h, 0.0, h);
    assert!(max_diff(&Mat3::from_rpy(t.rpy[0], t.rpy[1], t.rpy[2]), &want) < 1e-15);
    assert_eq!(t.xyz, [0.0; 3]);
    // The file reads back as the same robot, with its tool.
    let text = i.robot.to_toml();
    let back = RobotFile::parse(Path::new("ur.toml"), &text).unwrap();
    assert_eq!(back.tool, i.robot.tool);
    assert_eq!(back, i.robot);
}

#[test]
fn side_branches_are_held_and_mimics_follow() {
    let i = ok(
        PANDA,
        &opts(Some("panda_hand_tcp"), &[("panda_finger_joint1", 0.03)]),
    );
    assert_eq!(i.chain.len(), 7);
    assert_eq!(
        i.held,
        [
            ("panda_finger_joint1".to_owned(), 0.03),
            ("panda_finger_joint2".to_owned(), 0.03)
        ]
    );
    let i = ok(
        GRIPPER,
        &opts(Some("gripper_tcp"), &[("finger_joint", 0.4)]),
    );
    let held: Vec<(&str, f64)> = i.held.iter().map(|(n, v)| (n.as_str(), *v)).collect();
    assert_eq!(
        held,
        [
            ("finger_joint", 0.4),
            ("left_inner_knuckle_joint", 0.4),
            ("left_inner_finger_joint", -0.4),
            ("right_outer_knuckle_joint", 0.4),
            ("right_inner_knuckle_joint", 0.4),
            ("right_inner_finger_joint", -0.4 + 0.05),
        ]
    );
    // Default hold: 0, or the limit nearest 0 (neck_pitch in [0.2, 0.9]).
    let i = ok(HUMANOID, &opts(Some("r_tool"), &[]));
    let v = |n: &str| i.held.iter().find(|h| h.0 == n).unwrap().1;
    assert_eq!(
        (v("neck_yaw"), v("neck_pitch"), v("l_wrist_yaw")),
        (0.0, 0.2, 0.1)
    );
    // A joint on the path can be held too.
    let i = ok(HUMANOID, &opts(Some("r_tool"), &[("torso_yaw", 0.3)]));
    assert_eq!(i.chain.len(), 7);
    assert!(i.robot.description.unwrap().contains("torso_yaw = 0.3"));
}

#[test]
fn a_tree_without_tip_lists_the_candidates() {
    let e = err(PANDA, &ImportOptions::default());
    assert_eq!(
        e.to_string(),
        "arm.urdf: the URDF has moving joints on more than one branch: choose the chain with \
         --tip LINK (moving joints off it are held at 0 or at --lock JOINT=VALUE, and their \
         links welded to the chain). Candidate tips (leaf links and branch points):\n  \
         --tip panda_leftfinger_contact: 8 moving joints, holds panda_finger_joint2\n  \
         --tip panda_rightfinger_contact: 8 moving joints, holds panda_finger_joint1\n  \
         --tip panda_hand: 7 moving joints, holds panda_finger_joint1, panda_finger_joint2\n  \
         --tip panda_hand_tcp: 7 moving joints, holds panda_finger_joint1, panda_finger_joint2"
    );
    let e = err(PANDA, &opts(Some("panda_joint3"), &[]));
    assert_eq!(
        e.message,
        "--tip panda_joint3: `panda_joint3` is a joint; give a link, e.g. its child `panda_link3`"
    );
    let e = err(PANDA, &opts(Some("hand"), &[]));
    assert!(
        e.message
            .starts_with("--tip hand: no link `hand` in the URDF. Candidate tips"),
        "{e}"
    );
}

#[test]
fn mimic_joints_are_refused_on_the_chain_with_the_fix() {
    let e = err(GRIPPER, &opts(Some("left_pad"), &[]));
    assert_eq!(
        e.message,
        "joint `left_inner_finger_joint` on the chain to tip `left_pad` mimics `finger_joint`: \
         coupled joints are not supported; hold it with --lock left_inner_finger_joint=VALUE, \
         or choose a --tip whose chain avoids it"
    );
    assert_eq!(
        e.location.unwrap().line,
        line_of(GRIPPER, "name=\"left_inner_finger_joint\"")
    );
    let e = err(PANDA, &opts(Some("panda_leftfinger"), &[]));
    assert_eq!(
        e.message,
        "joint `panda_finger_joint2` is off the chain but mimics chain joint \
         `panda_finger_joint1`: it would move with it, which gearbot cannot model; hold it with \
         --lock panda_finger_joint2=VALUE, or choose a --tip whose chain includes neither"
    );
    // As the message says: held explicitly, the import works.
    let i = ok(
        PANDA,
        &opts(Some("panda_leftfinger"), &[("panda_finger_joint2", 0.01)]),
    );
    assert_eq!(i.chain.len(), 8);
}

#[test]
fn lock_options_are_checked() {
    let e = err(PANDA, &opts(Some("panda_hand_tcp"), &[("finger", 0.0)]));
    assert!(
        e.message.starts_with(
            "--lock finger=0: no joint `finger` in the URDF; its moving joints are: panda_joint1, "
        ),
        "{e}"
    );
    let e = err(
        PANDA,
        &opts(Some("panda_hand_tcp"), &[("panda_finger_joint1", 0.05)]),
    );
    assert_eq!(
        e.message,
        "--lock panda_finger_joint1=0.05: outside the joint's limits [0, 0.04] (rad or m)"
    );
    let e = err(
        PANDA,
        &opts(Some("panda_hand_tcp"), &[("panda_joint8", 0.0)]),
    );
    assert_eq!(
        e.message,
        "--lock panda_joint8=0: joint `panda_joint8` is fixed: nothing to hold"
    );
    let e = err(
        UR,
        &opts(None, &[("elbow_joint", 0.1), ("elbow_joint", 0.2)]),
    );
    assert_eq!(
        e.message,
        "--lock elbow_joint=0.2: the joint is given twice"
    );
    // A held joint leaves the chain: the humanoid's left arm without its
    // torso joint has seven.
    let i = ok(HUMANOID, &opts(Some("l_tool"), &[("torso_yaw", -0.2)]));
    assert_eq!(
        i.chain.first().map(String::as_str),
        Some("l_shoulder_pitch")
    );
    assert_eq!(i.chain.len(), 7);
}

#[test]
fn graph_errors_come_before_any_walk() {
    let base = || vec![link("a"), link("b"), link("c")];
    // Two parents: used to loop forever.
    let mut p = base();
    p.push(joint("ja", "revolute", "a", "b"));
    p.push(joint("jb", "revolute", "c", "b"));
    let text = robot(&p);
    let e = err(&text, &ImportOptions::default());
    assert_eq!(
        e.message,
        "link `b` has two parent joints, `ja` (line 5) and `jb`: a URDF is a tree, each link but \
         the root is the child of exactly one joint"
    );
    assert_eq!(e.location.unwrap().line, 6);
    // A loop beside a root.
    let mut p = base();
    p.push(link("d"));
    p.push(joint("j1", "revolute", "a", "b"));
    p.push(joint("j2", "revolute", "c", "d"));
    p.push(joint("j3", "revolute", "d", "c"));
    let e = err(&robot(&p), &ImportOptions::default());
    assert_eq!(
        e.message,
        "links `c`, `d` are not reachable from the root link `a`: their joints form a loop"
    );
    // A loop through every link.
    let mut p = base();
    p.push(joint("j1", "revolute", "a", "b"));
    p.push(joint("j2", "revolute", "b", "c"));
    p.push(joint("j3", "revolute", "c", "a"));
    let e = err(&robot(&p), &ImportOptions::default());
    assert!(
        e.message.starts_with("every link is the child of a joint"),
        "{e}"
    );
    // A missing parent link: used to drop the subtree silently.
    let mut p = base();
    p.push(joint("j1", "revolute", "a", "b"));
    p.push(joint("j2", "revolute", "ghost", "c"));
    let text = robot(&p);
    let e = err(&text, &ImportOptions::default());
    assert_eq!(
        e.message,
        "joint `j2`: parent link `ghost` is not defined (no <link name=\"ghost\">)"
    );
    assert_eq!(e.location.unwrap().line, line_of(&text, "ghost"));
    // Duplicates.
    let mut p = base();
    p.push(link("b"));
    p.push(joint("j1", "revolute", "a", "b"));
    let e = err(&robot(&p), &ImportOptions::default());
    assert_eq!(
        e.message,
        "link `b` is defined twice (first on line 3): link names must be unique"
    );
    let mut p = base();
    p.push(joint("j1", "revolute", "a", "b"));
    p.push(joint("j1", "revolute", "b", "c"));
    let e = err(&robot(&p), &ImportOptions::default());
    assert_eq!(
        e.message,
        "joint `j1` is defined twice (first on line 5): joint names must be unique"
    );
    // Two trees.
    let mut p = base();
    p.push(joint("j1", "revolute", "a", "b"));
    let e = err(&robot(&p), &ImportOptions::default());
    assert_eq!(
        e.message,
        "several root links (`a`, `c`): a URDF is one tree, every link but one needs a parent joint"
    );
}

#[test]
fn model_errors_point_at_the_urdf_link() {
    // A moving link without mass: refused at its <link>, with the fix.
    let text = robot(&[
        link("a"),
        "<link name=\"b\"/>\n".into(),
        joint("j1", "revolute", "a", "b"),
    ]);
    let e = err(&text, &ImportOptions::default());
    assert_eq!(
        e.to_string().lines().next().unwrap(),
        "arm.urdf:3:1: link `b` (moved by joint `j1`): mass must be positive; a moving link \
         needs a positive mass and inertia: give it (or a link fixed to it) an <inertial>, or \
         hold `j1` with --lock j1=VALUE"
    );
    // Impossible principal moments, after welding a fixed child.
    let text = robot(&[
        link("a"),
        "<link name=\"b\"><inertial><mass value=\"1\"/>\
         <inertia ixx=\"0.001\" ixy=\"0\" ixz=\"0\" iyy=\"0.001\" iyz=\"0\" izz=\"0.5\"/></inertial></link>\n"
            .into(),
        "<link name=\"c\"/>\n".into(),
        joint("j1", "revolute", "a", "b"),
        joint("f", "fixed", "b", "c"),
    ]);
    let e = err(&text, &ImportOptions::default());
    assert!(
        e.message.starts_with(
            "link `b` (moved by joint `j1`, with `c` welded to it): principal moments violate"
        ),
        "{e}"
    );
    assert_eq!(e.location.unwrap().line, 3);
}

#[test]
fn unsupported_structures_are_refused_clearly() {
    let mut p = vec![link("a"), link("b")];
    p.push(joint("free", "floating", "a", "b"));
    let e = err(&robot(&p), &ImportOptions::default());
    assert_eq!(
        e.message,
        "joint `free` of type `floating` is on the chain to tip `b`: only revolute, continuous \
         and prismatic joints can move; hold it with --lock free=0 (a fixed base at its origin) \
         or choose another --tip"
    );
    // Held as the message says, at its origin, it is a fixed base; held
    // anywhere else, it is refused (a floating joint has no one axis a
    // value could be along).
    let mut p = vec![link("a"), link("b"), link("c")];
    p.push(joint("free", "floating", "a", "b"));
    p.push(joint("j1", "revolute", "b", "c"));
    let i = ok(&robot(&p), &opts(None, &[("free", 0.0)]));
    assert_eq!(i.chain.len(), 1);
    let e = err(&robot(&p), &opts(None, &[("free", 0.5)]));
    assert_eq!(
        e.message,
        "--lock free=0.5: joint `free` is floating: it can only be held at its origin (0)"
    );
    // Nine moving joints.
    let mut p: Vec<String> = (0..10).map(|k| link(&format!("l{k}"))).collect();
    for k in 0..9 {
        p.push(joint(
            &format!("j{k}"),
            "revolute",
            &format!("l{k}"),
            &format!("l{}", k + 1),
        ));
    }
    let e = err(&robot(&p), &ImportOptions::default());
    assert_eq!(
        e.message,
        "9 moving joints between `l0` and `l9` (j0, j1, j2, j3, j4, j5, j6, j7, j8): at most 8 are \
         supported; hold some with --lock JOINT=VALUE"
    );
    let text = robot(&p);
    let i = ok(&text, &opts(None, &[("j4", 0.2)]));
    assert_eq!(i.chain.len(), 8);
    // Bad numbers and axes, at their element.
    let text = robot(&[
        link("a"),
        link("b"),
        "<joint name=\"j\" type=\"revolute\"><parent link=\"a\"/><child link=\"b\"/>\
         <axis xyz=\"0 0 0\"/></joint>\n"
            .into(),
    ]);
    assert_eq!(
        err(&text, &ImportOptions::default()).message,
        "joint `j`: the axis is zero"
    );
    let text = robot(&[
        link("a"),
        link("b"),
        "<joint name=\"j\" type=\"revolute\"><parent link=\"a\"/><child link=\"b\"/>\
         <origin xyz=\"0 nan 0\"/></joint>\n"
            .into(),
    ]);
    assert_eq!(
        err(&text, &ImportOptions::default()).message,
        "joint `j`: <origin> attribute `xyz` = \"0 nan 0\": expected three finite numbers \
         separated by spaces"
    );
    let e = err(
        "<robot name=\"x\" xmlns:xacro=\"http://www.ros.org/wiki/xacro\">\
         <xacro:macro name=\"arm\"/></robot>",
        &ImportOptions::default(),
    );
    assert!(e.message.contains("expand it first"), "{e}");
}

#[test]
fn side_file_errors_point_at_the_side_file() {
    let side = "[actuators.elbow_joint]\ngear_ratio = 0.0\n";
    let e = import(
        Path::new("arm.urdf"),
        UR,
        Some((Path::new("side.toml"), side)),
        &ImportOptions::default(),
    )
    .unwrap_err();
    assert_eq!(e.path, Path::new("side.toml"));
    assert_eq!(e.location.unwrap().line, 1);
    assert!(e.message.contains("gear ratio is zero"), "{e}");
}
