//! Host cost of one whole `gearbot_fw::Controller::step` (sensing through the
//! `JointSensor` trait, reference, computed torque with the full model and
//! friction compensation, supervisor, commands through `JointActuator`,
//! telemetry), for the planar 2R, the PUMA 560 and the 7-joint arm.
//! The arm follows one period of a sine about the shared bench pose, a
//! table of `PERIOD_STEPS` states the loop walks through: the sensors report
//! the state the reference streams, so every check sees a consistent moving
//! arm and the controller stays running at every iteration. (A fixed
//! position with a fixed non-zero speed is not a motion: the speed observer
//! and the tracking error drift apart, the law saturates and the supervisor
//! stops the arm after some thousand iterations.)

use criterion::{criterion_group, criterion_main, Criterion};
use gearbot_bench::{arm7_spec, build, state};
use gearbot_core::{presets, Model};
use gearbot_fw::hal::{Applied, JointActuator, JointSensor, JointState, Saturation};
use gearbot_fw::trajectory::Reference;
use gearbot_fw::{Controller, ControllerConfig, SafetyState};
use std::hint::black_box;

/// Control period, s.
const T: f32 = 1e-3;
/// States in the motion's period (1 s at 1 kHz).
const PERIOD_STEPS: usize = 1000;
/// Amplitude of the motion, rad, where the joint's speed limit allows it.
const AMPLITUDE: f32 = 0.1;

struct TableSensor(JointState);
impl JointSensor for TableSensor {
    type Error = gearbot_fw::hal::SensorErrorKind;
    fn read(&mut self) -> Result<JointState, Self::Error> {
        Ok(black_box(self.0))
    }
}

struct IdealDrive(f32);
impl JointActuator for IdealDrive {
    type Error = gearbot_fw::hal::ActuatorErrorKind;
    fn set_torque(&mut self, tau: f32, _qd: f32) -> Result<Applied, Self::Error> {
        self.0 = tau;
        Ok(Applied {
            torque: tau,
            saturation: Saturation::default(),
        })
    }
    fn disable(&mut self) -> Result<(), Self::Error> {
        Ok(())
    }
}

/// One period of `q0 + a sin(ωt)` per joint, `a` at most [`AMPLITUDE`] and
/// small enough that the peak speed `a ω` is half the joint's limit.
fn motion<const N: usize>(model: &Model<f32, N>, q0: [f32; N]) -> Vec<Reference<N>> {
    let w = core::f32::consts::TAU / (PERIOD_STEPS as f32 * T);
    let a: [f32; N] = core::array::from_fn(|j| {
        let v = model.limits()[j].velocity.unwrap_or(f32::INFINITY);
        AMPLITUDE.min(0.5 * v / w)
    });
    (0..PERIOD_STEPS)
        .map(|k| {
            let (s, c) = (w * k as f32 * T).sin_cos();
            Reference {
                q: core::array::from_fn(|j| q0[j] + a[j] * s),
                qd: core::array::from_fn(|j| a[j] * w * c),
                qdd: core::array::from_fn(|j| -a[j] * w * w * s),
            }
        })
        .collect()
}

fn step<const N: usize>(c: &mut Criterion, robot: &str, model: Model<f32, N>) {
    let (q0, _, _) = state::<f32, N>();
    let table = motion(&model, q0);
    let config = ControllerConfig::computed_torque(model, T, 30.0);
    let mut ctl: Controller<N> = Controller::new(config).expect("valid config");
    for j in 0..N {
        // The bench measures the step, not commissioning.
        ctl.set_commissioned(gearbot_fw::control::Commissioned::asserted_without_check(
            j as u8,
        ));
    }
    // Arming needs a good reading of a still arm (the no-restart rule
    // refuses a moving joint): one disarmed step at rest where the motion
    // turns (a quarter period in: speed 0), then the motion from there.
    let mut k = PERIOD_STEPS / 4;
    let mut sensors: [TableSensor; N] = core::array::from_fn(|i| {
        TableSensor(JointState {
            position: table[k].q[i],
            velocity: 0.0,
        })
    });
    let mut drives: [IdealDrive; N] = core::array::from_fn(|_| IdealDrive(0.0));
    ctl.step(&mut sensors, &mut drives, 0);
    ctl.arm().expect("arms");
    // The iteration, also run here twice through the whole motion before
    // it is timed: `cargo bench -- --test` (a step of the test command)
    // times one iteration only, and must still fail when the fixture stops
    // the controller after some hundred.
    let mut iteration = |k: &mut usize, sensors: &mut [TableSensor; N]| {
        let r = &table[*k];
        *k = (*k + 1) % PERIOD_STEPS;
        for (j, s) in sensors.iter_mut().enumerate() {
            s.0 = JointState {
                position: r.q[j],
                velocity: r.qd[j],
            };
        }
        ctl.stream_setpoint(*r)
            .expect("set-point within the limits");
        black_box(ctl.step(sensors, &mut drives, 0))
    };
    for _ in 0..2 * PERIOD_STEPS {
        let status = iteration(&mut k, &mut sensors);
        assert!(
            status.state == SafetyState::Running && status.faults.is_empty(),
            "{robot}: the bench motion must keep the controller running: {status:?}"
        );
    }
    c.bench_function(&format!("control_step/{robot}/f32"), |b| {
        b.iter(|| iteration(&mut k, &mut sensors))
    });
    assert_eq!(
        ctl.state(),
        SafetyState::Running,
        "the benchmark must measure a running controller"
    );
}

/// [`arm7_spec`] with the velocity and torque limits a controller needs
/// (it refuses a joint without them): the LBR iiwa 14 R820's published
/// axis data, whose kinematics the preset has (85, 85, 100, 75, 130, 135,
/// 135 °/s; 320, 320, 176, 176, 110, 40, 40 N·m).
fn arm7_with_limits() -> gearbot_core::RobotSpec<f32, 7> {
    const DEG_PER_S: [f32; 7] = [85.0, 85.0, 100.0, 75.0, 130.0, 135.0, 135.0];
    const TORQUE: [f32; 7] = [320.0, 320.0, 176.0, 176.0, 110.0, 40.0, 40.0];
    let mut spec = arm7_spec::<f32>();
    for (j, joint) in spec.joints.iter_mut().enumerate() {
        joint.limits.velocity = Some(DEG_PER_S[j].to_radians());
        joint.limits.torque = Some(TORQUE[j]);
    }
    spec
}

fn control_steps(c: &mut Criterion) {
    step(
        c,
        "planar_2r",
        build(&presets::planar_2r_spec::<f32>(3).expect("preset")),
    );
    step(c, "puma560", build(&presets::puma560_spec::<f32>()));
    step(c, "arm7", build(&arm7_with_limits()));
}

criterion_group!(benches, control_steps);
criterion_main!(benches);
