//! Checks of the Lagrangian reference itself, so that agreement with RNEA
//! means something: its body Jacobians against finite differences of its own
//! forward kinematics (`≤ 1e-7` relative; 4-point differences, h = 1e-4),
//! its numerical gravity against the analytic `−Σ m J_vᵀ g0` (`≤ 1e-8`
//! relative), and its mass matrix symmetric positive definite.

use gearbot_core::model::JointKind;
use gearbot_core::presets;
use gearbot_tests::lagrange::{rot_axis, Lagrange};
use gearbot_tests::random::{kinds, random_robot, random_state, Options};
use gearbot_tests::rng::Rng;
use nalgebra::{Matrix3, Vector3};

fn check<const N: usize>(name: &str, lag: &Lagrange<N>, kinds: &[JointKind; N], rng: &mut Rng) {
    let h = 1e-4;
    for _ in 0..5 {
        let (q, _, _) = random_state(rng, kinds);
        let states = lag.body_states(&q);
        for k in 0..N {
            let at = |s: f64| {
                let mut x = q;
                x[k] += s * h;
                lag.body_states(&x)
            };
            let (m2, m1, p1, p2) = (at(-2.0), at(-1.0), at(1.0), at(2.0));
            for (b, st) in states.iter().enumerate() {
                let d = |f: &dyn Fn(&gearbot_tests::lagrange::BodyState<N>) -> Vector3<f64>| {
                    (f(&m2[b]) - f(&p2[b]) + (f(&p1[b]) - f(&m1[b])) * 8.0) / (12.0 * h)
                };
                let v = d(&|s| s.com);
                let scale = 1.0 + st.jv.amax();
                assert!(
                    (v - st.jv.column(k)).amax() <= 1e-7 * scale,
                    "{name}: body {b} J_v column {k}: {v} vs {}",
                    st.jv.column(k)
                );
                // Angular velocity from the rotation of the inertia's frame:
                // dI/dt = [w]× I − I [w]×, tested through the derivative of
                // the inertia, which every body has (positive definite or not).
                let di = (m2[b].inertia - p2[b].inertia + (p1[b].inertia - m1[b].inertia) * 8.0)
                    / (12.0 * h);
                let w: Vector3<f64> = st.jw.column(k).into();
                let wx = Matrix3::new(0.0, -w.z, w.y, w.z, 0.0, -w.x, -w.y, w.x, 0.0);
                let pred = wx * st.inertia - st.inertia * wx;
                assert!(
                    (di - pred).amax() <= 1e-7 * (1.0 + st.inertia.amax() * (1.0 + w.amax())),
                    "{name}: body {b} J_w column {k}"
                );
            }
        }
        let g = lag.gravity(&q);
        let ga = lag.gravity_analytic(&q);
        assert!(
            (g - ga).amax() <= 1e-8 * (1.0 + ga.amax()),
            "{name}: gravity {g} vs {ga}"
        );
        let m = lag.mass_matrix(&q);
        assert!((m - m.transpose()).amax() <= 1e-12 * m.amax());
        assert!(m.cholesky().is_some(), "{name}: M not positive definite");
    }
}

#[test]
fn reference_is_self_consistent() {
    let mut rng = Rng::new(55);
    let spec = presets::puma560_spec::<f64>();
    check(
        "puma560",
        &Lagrange::from_spec(&spec),
        &kinds(&spec),
        &mut rng,
    );
    let spec = presets::gantry_spec::<f64>();
    check(
        "gantry",
        &Lagrange::from_spec(&spec),
        &kinds(&spec),
        &mut rng,
    );
    for k in 0..20 {
        let opt = Options {
            gearbox: 0.7,
            ..Options::default()
        };
        let robot = random_robot::<4>(&mut rng, opt);
        let mut lag = Lagrange::from_spec(&robot.spec);
        for (j, gb) in &robot.gearboxes {
            lag.use_gearbox(*j, gb);
        }
        check(&format!("random #{k}"), &lag, &kinds(&robot.spec), &mut rng);
    }
}

/// Rodrigues' formula against nalgebra's own rotation.
#[test]
fn rotation_helper() {
    let mut rng = Rng::new(56);
    for _ in 0..100 {
        let k = Vector3::from(rng.unit_vector());
        let a = rng.range(-7.0, 7.0);
        let ours = rot_axis(&k, a);
        let theirs = nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(k), a);
        assert!((ours - theirs.matrix()).amax() < 1e-14);
    }
}
