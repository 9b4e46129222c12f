//! The independent Lagrangian route (`gearbot_tests::lagrange`) against
//! RNEA and CRBA of gearbot-core, on every preset and on random physically
//! valid robots.
//!
//! Tolerance: `‖τ_rnea − τ_lagrange‖∞ ≤ 1e-8 · S`, `S = max(‖τ‖∞, ‖g‖∞,
//! ‖M qdd‖∞, ‖C qd‖∞)`; the Lagrangian route differentiates `M(q)` and `V(q)`
//! numerically (4-point stencil, h = 1e-3: truncation ~1e-13, rounding
//! ~1e-13 relative), so 1e-8 leaves a wide margin yet catches any missing or
//! wrong physical term (which shows at 1e-3 or above). Mass matrices:
//! `‖M_crba − M_lagrange‖∞ ≤ 1e-10 · ‖M‖∞` (no differentiation involved).
//! Joint reaction forces and moments: `≤ 1e-7` of their largest norm,
//! against Newton–Euler for each subtree.

// Joint-indexed loops over several arrays at once read as the equations do.
#![allow(clippy::needless_range_loop)]

use gearbot_core::algorithm::{crba, kinetic_energy, link_pose, potential_energy, rnea};
use gearbot_core::model::RobotSpec;
use gearbot_core::{presets, Data, Model};
use gearbot_tests::lagrange::Lagrange;
use gearbot_tests::random::{kinds, random_robot, random_state, Options};
use gearbot_tests::rng::Rng;
use gearbot_tests::{max_abs, max_abs_diff, scaled};

const TAU_TOL: f64 = 1e-8;
const M_TOL: f64 = 1e-10;

fn compare<const N: usize>(
    name: &str,
    spec: &RobotSpec<f64, N>,
    lag: &Lagrange<N>,
    rng: &mut Rng,
    states: usize,
) {
    let model = Model::new(spec).unwrap_or_else(|e| panic!("{name}: {e}"));
    let mut data = Data::new();
    let kinds = kinds(spec);
    for s in 0..states {
        let (q, qd, qdd) = random_state(rng, &kinds);
        let terms = lag.terms(&q, &qd, &qdd);
        let expect = terms.tau();
        let tau = *rnea(&model, &mut data, &q, &qd, &qdd);
        let scale = terms.scale();
        let err = max_abs_diff(&tau, expect.as_slice());
        if std::env::var_os("GEARBOT_REPORT").is_some() {
            eprintln!("{name}: tau err/S = {:e}", err / scale);
        }
        assert!(
            err <= TAU_TOL * scale,
            "{name} state {s}: rnea {tau:?} vs lagrange {:?} (err {err:e}, S {scale:e})\nq {q:?} qd {qd:?} qdd {qdd:?}",
            expect.as_slice()
        );

        // The joint reactions (force, and moment about the joint-frame
        // origin; the load-dependent friction's input) against Newton–Euler
        // for each subtree: `≤ 1e-7 · max ‖F‖` and `≤ 1e-7 · max ‖n‖ + …`
        // (4-point differences of momenta). The planar RNEA path fills only
        // the in-plane force and the axial moment, so only those are compared
        // there.
        let frames: Vec<_> = (0..N)
            .map(|i| {
                link_pose(&model, &mut Data::new(), &q, i).compose(&model.joint_x_link(i).inverse())
            })
            .collect();
        let about: [nalgebra::Vector3<f64>; N] =
            core::array::from_fn(|i| nalgebra::Vector3::from(frames[i].pos.to_array()));
        let (f_ref, _) = lag.reaction_forces(&q, &qd, &qdd);
        let n_ref = lag.reaction_moments(&q, &qd, &qdd, &about);
        let f_scale = f_ref.iter().map(|f| f.norm()).fold(1e-9, f64::max);
        let n_scale = n_ref.iter().map(|n| n.norm()).fold(1e-9, f64::max) + f_scale;
        let planar = model.is_planar();
        for i in 0..N {
            let r = &frames[i].rot;
            // Into joint frame i.
            let to_joint = |v: &nalgebra::Vector3<f64>| {
                r.tr_mul_vec(gearbot_core::spatial::Vec3::new(v.x, v.y, v.z))
            };
            let (fr, nr) = (to_joint(&f_ref[i]), to_joint(&n_ref[i]));
            let (f, n) = (data.joint_force[i], data.joint_moment[i]);
            let (df, dn) = if planar {
                (
                    (f.x - fr.x).abs().max((f.y - fr.y).abs()),
                    (n.z - nr.z).abs(),
                )
            } else {
                ((f - fr).max_abs(), (n - nr).max_abs())
            };
            assert!(
                df <= 1e-7 * f_scale && dn <= 1e-7 * n_scale,
                "{name} state {s}: reaction at joint {i}: F {f:?} vs {fr:?}, n {n:?} vs {nr:?}"
            );
        }

        let m_ref = lag.mass_matrix(&q);
        let m = *crba(&model, &mut data, &q);
        let flat: Vec<f64> = m.iter().flatten().copied().collect();
        let flat_ref: Vec<f64> = (0..N)
            .flat_map(|i| (0..N).map(move |j| (i, j)))
            .map(|(i, j)| m_ref[(i, j)])
            .collect();
        let err = max_abs_diff(&flat, &flat_ref);
        assert!(
            err <= M_TOL * max_abs(&flat_ref),
            "{name} state {s}: crba {m:?} vs lagrange {m_ref} (err {err:e})"
        );

        // Per-link kinetic energies of the same bodies (same tolerance as M).
        let e = kinetic_energy(&model, &mut data, &q, &qd);
        let e_ref = lag.kinetic_energy(&q, &qd);
        let tol = M_TOL * e_ref.total.abs().max(1e-9) * 10.0;
        assert!((e.total - e_ref.total).abs() <= tol, "{name}: total energy");
        assert!((e.base - e_ref.base).abs() <= tol, "{name}: base energy");
        for i in 0..N {
            assert!(
                (e.links[i] - e_ref.links[i]).abs() <= tol,
                "{name} state {s}: link {i} energy {} vs {}",
                e.links[i],
                e_ref.links[i]
            );
        }
        // Potential energy: same definition (zero at the base origin).
        let (v, v_ref) = (potential_energy(&model, &mut data, &q), lag.potential(&q));
        assert!(
            (v - v_ref).abs() <= 1e-10 * (1.0 + v_ref.abs()),
            "{name}: potential {v} vs {v_ref}"
        );
    }
}

#[test]
fn presets_agree_with_lagrange() {
    let mut rng = Rng::new(1);
    for planets in 3..=6 {
        let spec = presets::planar_2r_spec::<f64>(planets).unwrap();
        let lag = Lagrange::from_spec(&spec);
        compare(&format!("planar_2r({planets})"), &spec, &lag, &mut rng, 40);
    }
    let spec = presets::puma560_spec::<f64>();
    compare("puma560", &spec, &Lagrange::from_spec(&spec), &mut rng, 60);
    let spec = presets::gantry_spec::<f64>();
    compare("gantry", &spec, &Lagrange::from_spec(&spec), &mut rng, 40);
    let spec = presets::arm7_spec::<f64>();
    compare("arm7", &spec, &Lagrange::from_spec(&spec), &mut rng, 30);
    let spec = presets::chain_spec::<f64, 12>();
    compare("chain12", &spec, &Lagrange::from_spec(&spec), &mut rng, 10);
}

/// The planar arm's gearboxes modelled member by member (each planet on its
/// own) instead of through the builder's rotor elements.
#[test]
fn planar_gearboxes_member_by_member() {
    let mut rng = Rng::new(2);
    for planets in 3..=6 {
        let spec = presets::planar_2r_spec::<f64>(planets).unwrap();
        let mut lag = Lagrange::from_spec(&spec);
        // Rebuild the preset's gearbox description (the preset documents it).
        for j in 0..2 {
            lag.use_gearbox(j, &planar_gearbox(planets));
        }
        compare(
            &format!("planar_2r({planets}) members"),
            &spec,
            &lag,
            &mut rng,
            20,
        );
    }
}

fn planar_gearbox(planets: u8) -> gearbot_core::actuator::Gearbox<f64> {
    use gearbot_core::actuator::{FixedMember, GearBody, Gearbox, PlanetaryStage};
    let mut stages = heapless::Vec::new();
    let _ = stages.push(PlanetaryStage {
        sun_teeth: 20,
        planet_teeth: 10,
        ring_teeth: 40,
        planets,
        fixed: FixedMember::Carrier,
        orbit_radius: 0.0,
        sun: GearBody {
            mass: 0.0,
            axial_inertia: 0.01574,
            transverse_inertia: 0.01574,
        },
        planet: GearBody {
            mass: 0.0,
            axial_inertia: 0.00314,
            transverse_inertia: 0.00314,
        },
        ring: GearBody::default(),
        carrier: GearBody::default(),
    });
    Gearbox {
        motor: GearBody::default(),
        stages,
        inboard_axis: [0.0, 0.0, 1.0],
        inboard_position: [0.0; 3],
        outboard_axis: [0.0, 0.0, 1.0],
        outboard_position: [-0.4, 0.0, 0.0],
        efficiency: 1.0,
    }
}

/// What the random robots contained, to show the test covers it.
#[derive(Default)]
struct Coverage {
    prismatic: usize,
    carriers: std::collections::HashSet<String>,
    non_parallel_rotors: usize,
    gearboxes: usize,
    payloads: usize,
}

fn random_models<const N: usize>(seed: u64, models: usize, states: usize, cov: &mut Coverage) {
    use gearbot_core::actuator::Carrier;
    use gearbot_core::model::JointKind;
    let mut rng = Rng::new(seed);
    for k in 0..scaled(models) {
        let robot = random_robot::<N>(&mut rng, Options::default());
        let spec = &robot.spec;
        cov.prismatic += spec
            .joints
            .iter()
            .filter(|j| j.kind == JointKind::Prismatic)
            .count();
        for a in &spec.actuators {
            for r in &a.rotors {
                cov.carriers.insert(match r.carrier {
                    Carrier::Link(_) => "Link".to_string(),
                    c => format!("{c:?}"),
                });
                cov.non_parallel_rotors += usize::from(r.axis[2].abs() < 0.99);
            }
        }
        cov.gearboxes += robot.gearboxes.len();
        cov.payloads += usize::from(spec.payload.is_some());
        let lag = Lagrange::from_spec(&robot.spec);
        compare(
            &format!("random N={N} #{k}"),
            &robot.spec,
            &lag,
            &mut rng,
            states,
        );
    }
}

/// Random DH / modified DH / URDF robots, revolute and prismatic joints,
/// random valid inertias, rotors on the base, inboard, outboard and any
/// link with random (non-parallel) axes, rigid parts, gearboxes, payloads.
#[test]
fn random_models_agree_with_lagrange() {
    let mut cov = Coverage::default();
    random_models::<1>(10, 40, 5, &mut cov);
    random_models::<2>(11, 40, 5, &mut cov);
    random_models::<3>(12, 40, 4, &mut cov);
    random_models::<5>(13, 25, 3, &mut cov);
    random_models::<7>(14, 10, 3, &mut cov);
    for c in ["Base", "Inboard", "Outboard", "Link"] {
        assert!(cov.carriers.contains(c), "no rotor carried by {c}");
    }
    assert!(cov.prismatic >= 20 && cov.non_parallel_rotors >= 50);
    assert!(cov.gearboxes >= 10 && cov.payloads >= 20);
}

/// Gearbox-driven joints, with the gearboxes modelled member by member from
/// their teeth counts (carrier-, ring- and sun-fixed, one and two stages,
/// each planet on its orbit): checks the planetary builder's speeds and
/// folded masses, not only the rotor algebra.
#[test]
fn random_gearboxes_member_by_member() {
    let mut rng = Rng::new(20);
    let opt = Options {
        gearbox: 0.8,
        ..Options::default()
    };
    let mut seen = std::collections::HashSet::new();
    for k in 0..scaled(60) {
        let robot = random_robot::<3>(&mut rng, opt);
        let mut lag = Lagrange::from_spec(&robot.spec);
        for (j, gb) in &robot.gearboxes {
            lag.use_gearbox(*j, gb);
            seen.insert((
                gb.stages.len(),
                gb.stages
                    .iter()
                    .map(|s| format!("{:?}", s.fixed))
                    .collect::<Vec<_>>(),
            ));
        }
        compare(
            &format!("gearbox robot #{k}"),
            &robot.spec,
            &lag,
            &mut rng,
            3,
        );
    }
    for fixed in ["Carrier", "Ring", "Sun"] {
        assert!(
            seen.iter().any(|(n, f)| *n == 1 && f[0] == fixed),
            "no single {fixed}-fixed stage tried"
        );
    }
    assert!(
        seen.iter().any(|(n, _)| *n == 2),
        "no 2-stage gearbox tried"
    );
}

/// Random *planar* robots (every joint revolute, all axes parallel, so RNEA
/// takes its planar path), but with everything else three-dimensional:
/// offsets along the axes, centres off the plane, full inertias, rotors with
/// tilted axes on any carrier, gravity with a component along the axes.
#[test]
fn random_planar_models_agree_with_lagrange() {
    use gearbot_core::model::{Geometry, JointKind};
    fn planar<const N: usize>(rng: &mut Rng) -> gearbot_core::model::RobotSpec<f64, N> {
        let pi = std::f64::consts::PI;
        let mut spec = random_robot::<N>(
            rng,
            Options {
                prismatic: 0.0,
                gearbox: 0.0,
                ..Options::default()
            },
        )
        .spec;
        for j in spec.joints.iter_mut() {
            j.kind = JointKind::Revolute;
            j.geometry = match rng.int(0, 2) {
                0 => Geometry::Dh {
                    a: rng.range(-0.5, 0.5),
                    alpha: 0.0,
                    d: rng.range(-0.3, 0.3),
                    theta: rng.range(-pi, pi),
                },
                1 => Geometry::ModifiedDh {
                    a: rng.range(-0.5, 0.5),
                    alpha: 0.0,
                    d: rng.range(-0.3, 0.3),
                    theta: rng.range(-pi, pi),
                },
                _ => Geometry::Origin {
                    xyz: rng.array(-0.4, 0.4),
                    rpy: [0.0, 0.0, rng.range(-pi, pi)],
                    axis: [0.0, 0.0, 1.0],
                },
            };
        }
        spec
    }
    let mut rng = Rng::new(15);
    let mut planar_models = 0;
    for k in 0..scaled(30) {
        let spec = planar::<3>(&mut rng);
        let Ok(model) = Model::new(&spec) else {
            continue;
        };
        planar_models += usize::from(model.is_planar());
        let lag = Lagrange::from_spec(&spec);
        compare(&format!("planar3 #{k}"), &spec, &lag, &mut rng, 4);
        let spec = planar::<2>(&mut rng);
        if Model::new(&spec).is_ok() {
            compare(
                &format!("planar2 #{k}"),
                &spec,
                &Lagrange::from_spec(&spec),
                &mut rng,
                4,
            );
        }
    }
    assert!(
        planar_models >= 20,
        "only {planar_models} models took the planar path"
    );
}
