//! The closed-loop runs: the planar 2R and the PUMA 560 under gearbot-fw's
//! controller, their I/O through the real drivers on the mock peripherals
//! (qemu_demo::rig) wired to the simulated plant; and the per-step meter.

use super::*;
use gearbot_fw::control::{ModelStorage, WithDynamics};
use qemu_demo::DemoControllerWith;

/// Which dynamics a demo run's controller computes with: the generic
/// algorithms (the demo's own runs, whose output `ci/expected` holds) or
/// the presets' generated ones (the same runs, quiet, for the counts).
pub(crate) trait Flavor {
    type M2: ModelStorage<2>;
    type M6: ModelStorage<6>;
    fn storage2(m: &'static Model<f32, 2>) -> Self::M2;
    fn storage6(m: &'static Model<f32, 6>) -> Self::M6;
    fn step2(
        ctl: &mut DemoControllerWith<2, Self::M2>,
        sensors: &mut [MixedSensor<'_>; 2],
        motors: &mut [rig::Motor<'_>; 2],
        elapsed_ticks: u32,
    ) -> gearbot_fw::StepStatus<2>;
    fn step6(
        ctl: &mut DemoControllerWith<6, Self::M6>,
        sensors: &mut [rig::AbsSensor<'_>; 6],
        motors: &mut [rig::Motor<'_>; 6],
        elapsed_ticks: u32,
    ) -> gearbot_fw::StepStatus<6>;
}

/// The generic algorithms (`gb_cp_step_*`).
pub(crate) struct GenericDynamics;
/// The generated dynamics (`gb_cp_step_gen_*`).
pub(crate) struct Generated;

impl Flavor for GenericDynamics {
    type M2 = &'static Model<f32, 2>;
    type M6 = &'static Model<f32, 6>;
    fn storage2(m: &'static Model<f32, 2>) -> Self::M2 {
        m
    }
    fn storage6(m: &'static Model<f32, 6>) -> Self::M6 {
        m
    }
    fn step2(
        ctl: &mut DemoControllerWith<2, Self::M2>,
        sensors: &mut [MixedSensor<'_>; 2],
        motors: &mut [rig::Motor<'_>; 2],
        elapsed_ticks: u32,
    ) -> gearbot_fw::StepStatus<2> {
        cp::gb_cp_step_2r(ctl, sensors, motors, elapsed_ticks)
    }
    fn step6(
        ctl: &mut DemoControllerWith<6, Self::M6>,
        sensors: &mut [rig::AbsSensor<'_>; 6],
        motors: &mut [rig::Motor<'_>; 6],
        elapsed_ticks: u32,
    ) -> gearbot_fw::StepStatus<6> {
        cp::gb_cp_step_6r(ctl, sensors, motors, elapsed_ticks)
    }
}

impl Flavor for Generated {
    type M2 = WithDynamics<&'static Model<f32, 2>, cp::Gen2>;
    type M6 = WithDynamics<&'static Model<f32, 6>, cp::Gen6>;
    fn storage2(m: &'static Model<f32, 2>) -> Self::M2 {
        WithDynamics::new(m, cp::Gen2 {})
    }
    fn storage6(m: &'static Model<f32, 6>) -> Self::M6 {
        WithDynamics::new(m, cp::Gen6 {})
    }
    fn step2(
        ctl: &mut DemoControllerWith<2, Self::M2>,
        sensors: &mut [MixedSensor<'_>; 2],
        motors: &mut [rig::Motor<'_>; 2],
        elapsed_ticks: u32,
    ) -> gearbot_fw::StepStatus<2> {
        cp::gb_cp_step_gen_2r(ctl, sensors, motors, elapsed_ticks)
    }
    fn step6(
        ctl: &mut DemoControllerWith<6, Self::M6>,
        sensors: &mut [rig::AbsSensor<'_>; 6],
        motors: &mut [rig::Motor<'_>; 6],
        elapsed_ticks: u32,
    ) -> gearbot_fw::StepStatus<6> {
        cp::gb_cp_step_gen_6r(ctl, sensors, motors, elapsed_ticks)
    }
}

/// Instructions of an empty SysTick window (two reads), subtracted from
/// every per-step measurement.
pub(crate) fn window_overhead() -> u64 {
    let mut total = 0u64;
    for _ in 0..64 {
        total += u64::from(icount::window(1, |_| {}));
    }
    total * icount::INSTRUCTIONS_PER_TICK / 64
}

/// Accumulates per-step instruction counts.
pub(crate) struct StepMeter {
    overhead: u64,
    total: u64,
    max: u64,
    steps: u64,
}

impl StepMeter {
    fn new() -> Self {
        Self {
            overhead: window_overhead(),
            total: 0,
            max: 0,
            steps: 0,
        }
    }
    fn add(&mut self, ticks: u32) -> u32 {
        let instr =
            (u64::from(ticks) * icount::INSTRUCTIONS_PER_TICK).saturating_sub(self.overhead);
        self.total += instr;
        self.max = self.max.max(instr);
        self.steps += 1;
        instr as u32
    }
    fn mean(&self) -> u32 {
        (self.total / self.steps.max(1)) as u32
    }
}

pub(crate) fn ticks_between(start: u32, end: u32) -> u32 {
    start.wrapping_sub(end) & 0x00FF_FFFF
}

pub(crate) fn motor_configs<const N: usize>(
    model: &Model<f32, N>,
    electrical: MotorElectrical,
) -> Option<[MotorConfig; N]> {
    Some(MotorConfig::all_from_model(model, &[electrical; N]))
}

pub(crate) fn print_faults<const N: usize, M: ModelStorage<N>>(
    loud: bool,
    name: &str,
    ctl: &DemoControllerWith<N, M>,
) {
    if !loud {
        return;
    }
    let f = ctl.supervisor().faults();
    if f.is_empty() {
        hprintln!("{}: state {:?}, faults none", name, ctl.state());
    } else {
        hprintln!(
            "{}: state {:?}, faults {:#06x}, first {:?}",
            name,
            ctl.state(),
            f.0,
            ctl.supervisor().first_fault()
        );
    }
}

pub(crate) fn planar_2r_demo<F: Flavor>(
    loud: bool,
    mut probe: Option<&mut StageMeter>,
) -> Option<Run> {
    const NAME: &str = "planar_2r";
    let model: &'static Model<f32, 2> = &presets_in_flash::PLANAR_2R;
    let mv = presets::PLANAR_2R_MOVE;
    let l = presets::PLANAR_2R_LINK_LENGTH as f32;
    let f = |x: f64| x as f32;
    let (Ok(q0), Ok(q1)) = (
        ik::planar_2r(f(mv.start[0]), f(mv.start[1]), l, l, Elbow::Down),
        ik::planar_2r(f(mv.end[0]), f(mv.end[1]), l, l, Elbow::Down),
    ) else {
        say!(loud, "{}: inverse kinematics failed", NAME);
        return None;
    };
    say!(
        loud,
        "{}: PLANAR_2R_MOVE tip ({:.4}, {:.4}) -> ({:.4}, {:.4}) m in {:.1} s, zero jerk, elbow down",
        NAME,
        mv.start[0],
        mv.start[1],
        mv.end[0],
        mv.end[1],
        mv.duration
    );
    say!(
        loud,
        "{}: joints [{:.3}, {:.3}] -> [{:.3}, {:.3}] rad; 1 kHz computed torque, omega {:.0} rad/s",
        NAME,
        q0[0],
        q0[1],
        q1[0],
        q1[1],
        OMEGA
    );
    // A large servo motor per joint (the arm's links are 29 kg).
    let electrical = MotorElectrical {
        torque_constant: 1.5,
        back_emf_constant: 1.5,
        resistance: 0.1,
        supply_voltage: 48.0,
        current_limit: 300.0,
    };
    let configs = motor_configs(&model, electrical)?;
    let ratios = *model.gear_ratios();
    let wires = Wires::<2>::new();
    let motors = Motors { config: configs };
    let mut plant = Plant::new(model.clone(), q0);
    motors.set_shafts(&wires, &plant.q);
    let mut sensors = [
        MixedSensor::Absolute(rig::abs_sensor(&wires, 0, ratios[0], q0[0], PERIOD)?),
        MixedSensor::Quadrature(rig::quad_sensor(&wires, 1, ratios[1], q0[1], PERIOD)?),
    ];
    let mut drivers = [
        rig::bounded_motor(&wires, 0, configs[0], &model, PERIOD)?,
        rig::bounded_motor(&wires, 1, configs[1], &model, PERIOD)?,
    ];
    let tool = Vec3::zero();
    let target = Vec3::from_array([f(mv.end[0]), f(mv.end[1]), 0.0]);

    // Friction compensation sized from the sensors' speed noise.
    let noise = [
        (0usize, gearbot_fw::drivers::as5047p::COUNTS_PER_REV),
        (1, 4 * rig::QUADRATURE_LINES),
    ]
    .map(|(j, cpr)| {
        JointEncoderConfig::from_model(&model, j, cpr, rig::observer(PERIOD))
            .map_or(f32::NAN, |c| c.speed_noise())
    });
    let config = ControllerConfig::computed_torque(F::storage2(model), PERIOD, OMEGA)
        .with_speed_noise(&noise);
    let friction = config.friction;
    let Ok(mut ctl) = DemoControllerWith::<2, F::M2>::new(config) else {
        say!(loud, "{}: controller configuration refused", NAME);
        return None;
    };
    // Power-up as on a board: each joint's polarity check (the plant
    // moves under the test torques), then the first arm.
    let Some(_) = rig::power_up(
        &mut ctl,
        &mut sensors,
        &mut drivers,
        &mut plant,
        &motors,
        &wires,
        PERIOD,
        SUBSTEPS,
    ) else {
        say!(loud, "{}: arm refused", NAME);
        return None;
    };
    let move_steps = libm::roundf(f(mv.duration) / PERIOD) as u32;
    let steps = 1 + move_steps + SETTLE_STEPS;
    let mut meter = StepMeter::new();
    let mut elapsed = 0u32;
    let (mut max_err, mut end_err) = (0.0f32, 0.0f32);
    let mut peak_tau = [0.0f32; 2];
    for k in 0..steps {
        if k == 1 {
            let m = JointMove {
                target: q1,
                duration: f(mv.duration),
                profile: Profile::ZeroJerk,
            };
            if ctl.push_move(m).is_err() {
                say!(loud, "{}: move refused", NAME);
                return None;
            }
        }
        let t0 = SYST::get_current();
        let st = match probe.as_deref_mut() {
            None => F::step2(&mut ctl, &mut sensors, &mut drivers, elapsed),
            Some(p) => {
                p.begin();
                probed_step_2r(&mut ctl, &mut sensors, &mut drivers, elapsed, p)
            }
        };
        elapsed = ticks_between(t0, SYST::get_current());
        meter.add(elapsed);
        let err = st.error[0].abs().max(st.error[1].abs());
        max_err = max_err.max(err);
        if k == move_steps + 1 {
            end_err = err;
        }
        for (p, t) in peak_tau.iter_mut().zip(st.tau.iter()) {
            *p = p.max(t.abs());
        }
        for _ in 0..SUBSTEPS {
            let tau = motors.joint_torques(&wires, &plant.qd);
            plant.advance(&tau, PERIOD / SUBSTEPS as f32, 1);
        }
        motors.set_shafts(&wires, &plant.q);
    }
    let mut data = Data::new();
    let tip = tip_position(&model, &mut data, &plant.q, tool);
    let tip_err = libm::sqrtf((tip - target).dot(tip - target));
    let final_err = (q1[0] - plant.q[0]).abs().max((q1[1] - plant.q[1]).abs());
    say!(
        loud,
        "{}: steps {}, max tracking error {:.1} mrad, at end of move {:.1} mrad, after {} ms {:.1} mrad",
        NAME,
        steps,
        max_err * 1e3,
        end_err * 1e3,
        SETTLE_STEPS,
        final_err * 1e3
    );
    say!(
        loud,
        "{}: final tip ({:.3}, {:.3}) m, error {:.1} mm; peak torque [{:.0}, {:.0}] N*m",
        NAME,
        tip.x,
        tip.y,
        tip_err * 1e3,
        peak_tau[0],
        peak_tau[1]
    );
    print_faults(loud, NAME, &ctl);
    let ok = ctl.state() == SafetyState::Running
        && ctl.supervisor().faults().is_empty()
        && !plant.failed
        && max_err < 5e-3
        && final_err < 1e-3
        && tip_err < TIP_TOLERANCE;
    say!(
        loud,
        "{}: {}",
        NAME,
        if ok { "ok" } else { "FAILED its limits" }
    );
    let step_stack = stack::peak(|| {
        black_box(F::step2(&mut ctl, &mut sensors, &mut drivers, 0));
    });
    // After the run: the estimator adapts the model, so it gets the same
    // controller with the model copied into RAM.
    let mut ctl = ctl.into_owned_model();
    let online_update = (
        online_update_count::<2, 5>(&mut ctl, cp::gb_cp_online_update_2r, true),
        online_update_count::<2, 5>(&mut ctl, cp::gb_cp_online_update_2r, false),
    );
    Some(Run {
        ok,
        step_mean: meter.mean(),
        step_max: meter.max as u32,
        step_stack,
        online_update,
        friction,
    })
}

pub(crate) fn puma560_demo<F: Flavor>(
    loud: bool,
    mut probe: Option<&mut StageMeter>,
) -> Option<Run> {
    const NAME: &str = "puma560";
    let model: &'static Model<f32, 6> = &presets_in_flash::PUMA560;
    let q0 = [0.0, -0.5, 0.5, 0.0, 0.3, 0.0];
    let q1 = [0.5, -0.2, 0.1, 0.6, -0.2, 0.8];
    say!(
        loud,
        "{}: joint move [0, -0.5, 0.5, 0, 0.3, 0] -> [0.5, -0.2, 0.1, 0.6, -0.2, 0.8] rad in 1.0 s, zero jerk",
        NAME
    );
    let electrical = MotorElectrical {
        torque_constant: 0.2,
        back_emf_constant: 0.2,
        resistance: 0.5,
        supply_voltage: 48.0,
        current_limit: 20.0,
    };
    let configs = motor_configs(&model, electrical)?;
    let ratios = *model.gear_ratios();
    let wires = Wires::<6>::new();
    let motors = Motors { config: configs };
    let mut plant = Plant::new(model.clone(), q0);
    motors.set_shafts(&wires, &plant.q);
    let mut sensors = [
        rig::abs_sensor(&wires, 0, ratios[0], q0[0], PERIOD)?,
        rig::abs_sensor(&wires, 1, ratios[1], q0[1], PERIOD)?,
        rig::abs_sensor(&wires, 2, ratios[2], q0[2], PERIOD)?,
        rig::abs_sensor(&wires, 3, ratios[3], q0[3], PERIOD)?,
        rig::abs_sensor(&wires, 4, ratios[4], q0[4], PERIOD)?,
        rig::abs_sensor(&wires, 5, ratios[5], q0[5], PERIOD)?,
    ];
    let mut drivers = [
        rig::bounded_motor(&wires, 0, configs[0], &model, PERIOD)?,
        rig::bounded_motor(&wires, 1, configs[1], &model, PERIOD)?,
        rig::bounded_motor(&wires, 2, configs[2], &model, PERIOD)?,
        rig::bounded_motor(&wires, 3, configs[3], &model, PERIOD)?,
        rig::bounded_motor(&wires, 4, configs[4], &model, PERIOD)?,
        rig::bounded_motor(&wires, 5, configs[5], &model, PERIOD)?,
    ];
    let noise: [f32; 6] = core::array::from_fn(|j| {
        JointEncoderConfig::from_model(
            &model,
            j,
            gearbot_fw::drivers::as5047p::COUNTS_PER_REV,
            rig::observer(PERIOD),
        )
        .map_or(f32::NAN, |c| c.speed_noise())
    });
    let config = ControllerConfig::computed_torque(F::storage6(model), PERIOD, OMEGA)
        .with_speed_noise(&noise);
    let friction = config.friction;
    let Ok(mut ctl) = DemoControllerWith::<6, F::M6>::new(config) else {
        say!(loud, "{}: controller configuration refused", NAME);
        return None;
    };
    // Arming needs a good reading: one disarmed step first. The command
    // handlers run through their checked roots (`scripts/target.sh check`);
    // here they change nothing: the model in flash refuses a payload, there
    // is no fault to reset, and a set-point while disarmed is refused.
    F::step6(&mut ctl, &mut sensors, &mut drivers, 0);
    let idle = ctl.set_payload(None) == Err(ModelChangeError::Fixed)
        && ctl.reset().is_ok()
        && ctl
            .stream_setpoint(gearbot_fw::trajectory::Reference::hold(q0))
            .is_err();
    // Power-up as on a board: each joint's polarity check (the plant
    // moves under the test torques), then the first arm.
    let armed = idle
        && rig::power_up(
            &mut ctl,
            &mut sensors,
            &mut drivers,
            &mut plant,
            &motors,
            &wires,
            PERIOD,
            SUBSTEPS,
        )
        .is_some();
    if !armed {
        say!(loud, "{}: arm refused", NAME);
        return None;
    }
    let move_steps = 1000u32;
    let steps = 1 + move_steps + SETTLE_STEPS;
    let mut meter = StepMeter::new();
    let mut elapsed = 0u32;
    let mut max_err = 0.0f32;
    let mut peak_tau = [0.0f32; 6];
    for k in 0..steps {
        if k == 1
            && ctl
                .push_move(JointMove {
                    target: q1,
                    duration: 1.0,
                    profile: Profile::ZeroJerk,
                })
                .is_err()
        {
            say!(loud, "{}: move refused", NAME);
            return None;
        }
        let t0 = SYST::get_current();
        let st = match probe.as_deref_mut() {
            None => F::step6(&mut ctl, &mut sensors, &mut drivers, elapsed),
            Some(p) => {
                p.begin();
                probed_step_6r(&mut ctl, &mut sensors, &mut drivers, elapsed, p)
            }
        };
        elapsed = ticks_between(t0, SYST::get_current());
        meter.add(elapsed);
        for e in st.error.iter() {
            max_err = max_err.max(e.abs());
        }
        for (p, t) in peak_tau.iter_mut().zip(st.tau.iter()) {
            *p = p.max(t.abs());
        }
        for _ in 0..SUBSTEPS {
            let tau = motors.joint_torques(&wires, &plant.qd);
            plant.advance(&tau, PERIOD / SUBSTEPS as f32, 1);
        }
        motors.set_shafts(&wires, &plant.q);
    }
    let mut final_err = 0.0f32;
    for (a, b) in q1.iter().zip(plant.q.iter()) {
        final_err = final_err.max((a - b).abs());
    }
    say!(
        loud,
        "{}: steps {}, max tracking error {:.1} mrad, after {} ms {:.1} mrad",
        NAME,
        steps,
        max_err * 1e3,
        SETTLE_STEPS,
        final_err * 1e3
    );
    say!(
        loud,
        "{}: peak torque [{:.0}, {:.0}, {:.0}, {:.1}, {:.1}, {:.1}] N*m",
        NAME,
        peak_tau[0],
        peak_tau[1],
        peak_tau[2],
        peak_tau[3],
        peak_tau[4],
        peak_tau[5]
    );
    print_faults(loud, NAME, &ctl);
    let ok = ctl.state() == SafetyState::Running
        && ctl.supervisor().faults().is_empty()
        && !plant.failed
        && max_err < 10e-3;
    say!(
        loud,
        "{}: {}",
        NAME,
        if ok { "ok" } else { "FAILED its limits" }
    );
    let step_stack = stack::peak(|| {
        black_box(F::step6(&mut ctl, &mut sensors, &mut drivers, 0));
    });
    // After the run: the estimator adapts the model, so it gets the same
    // controller with the model copied into RAM.
    let mut ctl = ctl.into_owned_model();
    let online_update = (
        online_update_count::<6, 13>(&mut ctl, cp::gb_cp_online_update_6r, true),
        online_update_count::<6, 13>(&mut ctl, cp::gb_cp_online_update_6r, false),
    );
    Some(Run {
        ok,
        step_mean: meter.mean(),
        step_max: meter.max as u32,
        step_stack,
        online_update,
        friction,
    })
}

/// One probed control period of the planar 2R controller (the stage split
/// of `gb_cp_step_2r`).
#[inline(never)]
pub(crate) fn probed_step_2r<M: ModelStorage<2>>(
    ctl: &mut DemoControllerWith<2, M>,
    sensors: &mut [MixedSensor<'_>; 2],
    motors: &mut [rig::Motor<'_>; 2],
    elapsed_ticks: u32,
    probe: &mut StageMeter,
) -> gearbot_fw::StepStatus<2> {
    ctl.step_with_probe(sensors, motors, elapsed_ticks, probe)
}

/// One probed control period of the 6-joint controller.
#[inline(never)]
pub(crate) fn probed_step_6r<M: ModelStorage<6>>(
    ctl: &mut DemoControllerWith<6, M>,
    sensors: &mut [rig::AbsSensor<'_>; 6],
    motors: &mut [rig::Motor<'_>; 6],
    elapsed_ticks: u32,
    probe: &mut StageMeter,
) -> gearbot_fw::StepStatus<6> {
    ctl.step_with_probe(sensors, motors, elapsed_ticks, probe)
}
