//! Polynomial moves, the segment queue and inverse kinematics.

use gearbot_core::algorithm::tip_position;
use gearbot_core::presets::{planar_2r, PLANAR_2R_LINK_LENGTH, PLANAR_2R_MOVE};
use gearbot_core::spatial::Vec3;
use gearbot_core::Data;
use gearbot_fw::ik::{damped_least_squares, planar_2r as ik_2r, DlsConfig, Elbow, IkError};
use gearbot_fw::trajectory::{JointMove, Profile, PushError, SegmentQueue};

#[test]
fn blends_have_the_stated_boundary_conditions() {
    for p in [Profile::Quintic, Profile::ZeroJerk] {
        for tau in [0.0, 1.0] {
            let b = p.blend(tau);
            assert!((b.s - tau).abs() < 1e-6);
            assert!(b.ds.abs() < 1e-5 && b.dds.abs() < 1e-4, "{p:?} {tau} {b:?}");
        }
        // Against the expanded polynomials, evaluated in f64.
        for k in 0..=20 {
            let t = k as f64 / 20.0;
            let (s, ds, dds, j) = match p {
                Profile::Quintic => (
                    10.0 * t.powi(3) - 15.0 * t.powi(4) + 6.0 * t.powi(5),
                    30.0 * t.powi(2) - 60.0 * t.powi(3) + 30.0 * t.powi(4),
                    60.0 * t - 180.0 * t.powi(2) + 120.0 * t.powi(3),
                    60.0 - 360.0 * t + 360.0 * t.powi(2),
                ),
                Profile::ZeroJerk => (
                    35.0 * t.powi(4) - 84.0 * t.powi(5) + 70.0 * t.powi(6) - 20.0 * t.powi(7),
                    140.0 * t.powi(3) - 420.0 * t.powi(4) + 420.0 * t.powi(5) - 140.0 * t.powi(6),
                    420.0 * t.powi(2) - 1680.0 * t.powi(3) + 2100.0 * t.powi(4) - 840.0 * t.powi(5),
                    840.0 * t - 5040.0 * t.powi(2) + 8400.0 * t.powi(3) - 4200.0 * t.powi(4),
                ),
            };
            let b = p.blend(t as f32);
            assert!((f64::from(b.s) - s).abs() < 1e-5);
            assert!((f64::from(b.ds) - ds).abs() < 1e-4);
            assert!((f64::from(b.dds) - dds).abs() < 1e-3);
            assert!((f64::from(p.jerk(t as f32)) - j).abs() < 1e-2);
        }
        // And the derivatives are those of s (central differences in f64
        // of the f64 polynomials are covered above; here, a coarse check of
        // the f32 values).
        let h = 1e-2;
        let t = 0.3;
        let d = (p.blend(t + h).s - p.blend(t - h).s) / (2.0 * h);
        assert!((d - p.blend(t).ds).abs() < 1e-2);
    }
    // Zero jerk at the ends only for the seventh-order blend.
    assert!(Profile::ZeroJerk.jerk(0.0).abs() < 1e-6 && Profile::ZeroJerk.jerk(1.0).abs() < 1e-3);
    assert!(Profile::Quintic.jerk(0.0) > 1.0);
    // Documented peaks.
    let peak = |f: &dyn Fn(f32) -> f32| {
        (0..=10_000)
            .map(|k| f(k as f32 / 1e4).abs())
            .fold(0.0, f32::max)
    };
    assert!((peak(&|t| Profile::ZeroJerk.blend(t).ds) - 2.1875).abs() < 1e-3);
    assert!((peak(&|t| Profile::ZeroJerk.blend(t).dds) - 7.513).abs() < 2e-3);
    assert!((peak(&|t| Profile::Quintic.blend(t).ds) - 1.875).abs() < 1e-3);
    assert!((peak(&|t| Profile::Quintic.blend(t).dds) - 5.774).abs() < 2e-3);
}

#[test]
fn queue_plays_moves_back_to_back_and_refuses_when_full() {
    let mut q: SegmentQueue<2, 2> = SegmentQueue::new([0.0, 1.0]);
    let m = |target: [f32; 2], duration: f32| JointMove {
        target,
        duration,
        profile: Profile::ZeroJerk,
    };
    q.push(m([1.0, 1.0], 0.1)).unwrap();
    q.push(m([1.0, -1.0], 0.05)).unwrap();
    let third = m([0.0, 0.0], 0.1);
    assert_eq!(q.push(third), Err(PushError::Full(third)));
    let bad = m([f32::NAN, 0.0], 0.1);
    assert!(matches!(q.push(bad), Err(PushError::Invalid(_))));
    assert!(matches!(
        q.push(m([0.0; 2], 0.0)),
        Err(PushError::Invalid(_))
    ));

    let dt = 1e-3;
    let mut samples = Vec::new();
    for _ in 0..200 {
        samples.push(q.next_sample(dt));
    }
    // First sample is the start; 100 samples for move 1, 50 for move 2, then hold.
    assert_eq!(samples[0].q, [0.0, 1.0]);
    assert!((samples[100].q[0] - 1.0).abs() < 1e-6 && (samples[100].q[1] - 1.0).abs() < 1e-6);
    assert!((samples[150].q[1] + 1.0).abs() < 1e-6);
    assert_eq!(samples[199].q, [1.0, -1.0]);
    assert!(!q.is_busy());
    // Continuity: no jump larger than the peak speed allows.
    for w in samples.windows(2) {
        for j in 0..2 {
            let step = (w[1].q[j] - w[0].q[j]).abs();
            assert!(step <= 2.0 * 2.1875 / 0.05 * dt * 1.01, "{step}");
            assert!((w[1].qd[j] - w[0].qd[j]).abs() <= 2.0 * 7.52 / (0.05 * 0.05) * dt);
        }
    }
    // The queue takes moves again now.
    q.push(third).unwrap();
}

#[test]
fn planar_ik_of_the_reference_move() {
    let l = PLANAR_2R_LINK_LENGTH;
    let [x0, y0] = PLANAR_2R_MOVE.start;
    let [x1, y1] = PLANAR_2R_MOVE.end;
    let q0 = ik_2r(x0, y0, l, l, Elbow::Down).unwrap();
    assert!(q0[0].abs() < 1e-6 && q0[1].abs() < 1e-3, "{q0:?}");
    let model = planar_2r::<f64>(3).unwrap();
    let mut data = Data::new();
    for elbow in [Elbow::Down, Elbow::Up] {
        let q = ik_2r(x1, y1, l, l, elbow).unwrap();
        let p = tip_position(&model, &mut data, &q, Vec3::zero());
        assert!((p.x - x1).abs() < 1e-12 && (p.y - y1).abs() < 1e-12);
        assert_eq!(q[1] > 0.0, elbow == Elbow::Down);
    }
    // f32 agrees.
    let q32 = ik_2r(x1 as f32, y1 as f32, 0.4, 0.4, Elbow::Down).unwrap();
    let q64 = ik_2r(x1, y1, l, l, Elbow::Down).unwrap();
    assert!((q32[0] as f64 - q64[0]).abs() < 1e-5 && (q32[1] as f64 - q64[1]).abs() < 1e-5);
    assert_eq!(
        ik_2r(0.9, 0.0, l, l, Elbow::Down),
        Err(IkError::Unreachable)
    );
    assert_eq!(
        ik_2r(f64::NAN, 0.0, l, l, Elbow::Down),
        Err(IkError::InvalidInput)
    );
    assert_eq!(
        ik_2r(0.5, 0.0, 0.0, l, Elbow::Down),
        Err(IkError::InvalidInput)
    );
}

#[test]
fn dls_agrees_with_closed_form_and_reports_failure() {
    let model = planar_2r::<f64>(3).unwrap();
    let mut data = Data::new();
    let [x1, y1] = PLANAR_2R_MOVE.end;
    let target = Vec3::new(x1, y1, 0.0);
    let closed = ik_2r(x1, y1, 0.4, 0.4, Elbow::Down).unwrap();
    // Started near the elbow-down branch, DLS lands on it.
    let q = damped_least_squares(
        &model,
        &mut data,
        &[0.0, 0.5],
        target,
        Vec3::zero(),
        &DlsConfig::default(),
    )
    .unwrap();
    assert!(
        (q[0] - closed[0]).abs() < 1e-4 && (q[1] - closed[1]).abs() < 1e-4,
        "{q:?} {closed:?}"
    );
    // Out of reach: bounded iterations, an error with the residual.
    let far = Vec3::new(2.0, 0.0, 0.0);
    match damped_least_squares(
        &model,
        &mut data,
        &[0.1, 0.1],
        far,
        Vec3::zero(),
        &DlsConfig::default(),
    ) {
        Err(IkError::NotConverged { residual }) => assert!((residual - 1.2).abs() < 1e-3),
        other => panic!("{other:?}"),
    }
    let bad = DlsConfig {
        damping: f64::NAN,
        ..DlsConfig::default()
    };
    assert_eq!(
        damped_least_squares(&model, &mut data, &[0.0; 2], target, Vec3::zero(), &bad),
        Err(IkError::InvalidInput)
    );
    // The 6-joint PUMA: reach a point 5 cm from its home tip.
    let puma = gearbot_core::presets::puma560::<f64>().unwrap();
    let mut pdata = Data::new();
    let q0 = [0.0, 0.8, -0.5, 0.0, 0.3, 0.0];
    let p0 = tip_position(&puma, &mut pdata, &q0, Vec3::zero());
    let goal = Vec3::new(p0.x + 0.03, p0.y - 0.04, p0.z + 0.02);
    let q = damped_least_squares(
        &puma,
        &mut pdata,
        &q0,
        goal,
        Vec3::zero(),
        &DlsConfig::default(),
    )
    .unwrap();
    let p = tip_position(&puma, &mut pdata, &q, Vec3::zero());
    assert!(
        (p.x - goal.x).abs() < 1e-5 && (p.y - goal.y).abs() < 1e-5 && (p.z - goal.z).abs() < 1e-5
    );
}
