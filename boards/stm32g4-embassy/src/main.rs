//! gearbot-fw on an STM32G474 (e.g. NUCLEO-G474RE plus six H-bridges)
//! under embassy: the PUMA 560's computed-torque controller (robot.toml,
//! built into the image by build.rs) in a task that a 1 kHz `Ticker` wakes.
//!
//! Wiring (change the pins in `setup` for another board):
//!
//! | signal | pins | peripheral |
//! |---|---|---|
//! | joint 1-3 PWM | PA8 / PA9 / PA10 | TIM1 CH1-3, 20 kHz |
//! | joint 4-6 PWM | PC6 / PC7 / PC8 | TIM8 CH1-3, 20 kHz |
//! | joint 1-6 direction | PB0 PB1 PB2 PB10 PB11 PB12 | GPIO |
//! | joint 1-6 enable | PB13 PB14 PB15 PC9 PC10 PC11 | GPIO (pull-down on the board) |
//! | joint 1-6 brake (spring-applied, low = engaged) | PB4 PB5 PB6 PB7 PB9 PC12 | GPIO (pull-down) |
//! | six AS5047P: SCK / MISO / MOSI | PA5 / PA6 / PA7 | SPI1, mode 1, 1 MHz, 16-bit, one bus |
//! | their chip selects | PC0 ... PC5 | GPIO, one per encoder |
//! | control tick | — | embassy-time `Ticker`, 1 kHz (time driver: any free timer) |
//!
//! Ownership: everything the control loop touches (controller, encoders,
//! drives, watchdog) lives in one [`Rig`] in a `StaticCell`; the task gets
//! `&'static mut Rig`, so its future holds a pointer, not the controller.
//! The six encoders share SPI1 through embassy-embedded-hal's
//! `SpiDevice` on a `Mutex<CriticalSectionRawMutex, RefCell<Spi>>` (`Sync`,
//! so the devices, and `Rig`, are `Send`: checked below; over a
//! `NoopRawMutex` or a bare `RefCell` they would not be).
//!
//! Safety: the IWDG (5 ms) is fed only after a step that met its deadline;
//! a panic or fault turns TIM1/TIM8's outputs off and waits for it. The
//! step's fault handling (torque off, brakes engaged) is the library's.
//! Start-up: the arm rests at its joint zero; every encoder is homed there,
//! the controller arms on the first good reading and moves to [`TARGET`].
#![no_std]
#![no_main]

mod robot;

use core::cell::RefCell;
use core::convert::Infallible;
use embassy_embedded_hal::shared_bus::blocking::spi::SpiDevice;
use embassy_executor::Spawner;
use embassy_stm32::gpio::{AnyPin, Level, Output, OutputType, Speed};
use embassy_stm32::mode::Blocking;
use embassy_stm32::peripherals::{IWDG, TIM1, TIM8};
use embassy_stm32::spi::{self, mode::Master, Spi};
use embassy_stm32::time::khz;
use embassy_stm32::timer::low_level::CountingMode;
use embassy_stm32::timer::simple_pwm::{PwmPin, SimplePwm, SimplePwmChannel};
use embassy_stm32::wdg::IndependentWatchdog;
use embassy_stm32::Peri;
use embassy_sync::blocking_mutex::raw::CriticalSectionRawMutex;
use embassy_sync::blocking_mutex::Mutex;
use embassy_time::{Delay, Duration, Instant, Ticker, TICK_HZ};
use embedded_hal::pwm::{ErrorType, SetDutyCycle};
use gearbot_fw::drivers::as5047p::COUNTS_PER_REV;
use gearbot_fw::drivers::DEFAULT_EFFICIENCY_SPEED_SCALE;
use gearbot_fw::drivers::{As5047p, Braked, Level as Active, MotorConfig, MotorDriver};
use gearbot_fw::hal::{JointSensor, JointState, SensorError, SensorErrorKind};
use gearbot_fw::sensing::{JointEncoder, JointEncoderConfig, ObserverConfig, SpeedOutput};
use gearbot_fw::trajectory::{JointMove, Profile};
use gearbot_fw::{Controller, ControllerConfig, SafetyState};
use static_cell::StaticCell;

/// Joints.
const N: usize = robot::N;
/// Control period, µs (the ticker's) and s (the controller's).
const PERIOD_US: u64 = 1000;
const PERIOD: f32 = PERIOD_US as f32 * 1e-6;
/// A step (sense, compute, actuate) must finish within 60 % of the period,
/// embassy-time ticks.
const DEADLINE_TICKS: u32 = (TICK_HZ * PERIOD_US * 6 / 10 / 1_000_000) as u32;
/// Joint target of the demo move, rad.
const TARGET: [f32; N] = [0.3, -0.3, 0.3, 0.0, 0.3, 0.0];

type Pin = Output<'static>;
type Bus = Spi<'static, Blocking, Master>;
/// One AS5047P on the shared bus, its own chip select.
type Encoder = JointEncoder<As5047p<SpiDevice<'static, CriticalSectionRawMutex, Bus, Pin>, Delay>>;
type Drive = Braked<MotorDriver<Pwm, Pin, Pin>, Pin>;

// lines: glue
/// A channel of TIM1 or TIM8 (embassy's channel type names its timer), so
/// the six drives are one type. Removed once gearbot-fw takes mixed
/// drivers (tuple / `Either` joints, issue 16).
pub enum Pwm {
    /// Joints 1-3.
    Tim1(SimplePwmChannel<'static, TIM1>),
    /// Joints 4-6.
    Tim8(SimplePwmChannel<'static, TIM8>),
}

impl ErrorType for Pwm {
    type Error = Infallible;
}

impl SetDutyCycle for Pwm {
    // `SetDutyCycle::` paths: embassy's inherent methods of the same names
    // take and return u32.
    fn max_duty_cycle(&self) -> u16 {
        match self {
            Pwm::Tim1(c) => SetDutyCycle::max_duty_cycle(c),
            Pwm::Tim8(c) => SetDutyCycle::max_duty_cycle(c),
        }
    }
    fn set_duty_cycle(&mut self, duty: u16) -> Result<(), Infallible> {
        match self {
            Pwm::Tim1(c) => SetDutyCycle::set_duty_cycle(c, duty),
            Pwm::Tim8(c) => SetDutyCycle::set_duty_cycle(c, duty),
        }
    }
}

/// One joint's reading, taken before the step (the sense phase, which can
/// then `.await` an async driver) and handed to `Controller::step` as its
/// sensor. Removed once gearbot-fw splits the step into sense / compute /
/// actuate (issue 16).
#[derive(Clone, Copy)]
struct Sensed {
    reading: Result<JointState, SensorErrorKind>,
    homed: bool,
    resolution: Option<f32>,
}

impl JointSensor for Sensed {
    type Error = SensorErrorKind;
    fn read(&mut self) -> Result<JointState, SensorErrorKind> {
        self.reading
    }
    fn homed(&self) -> bool {
        self.homed
    }
    fn resolution(&self) -> Option<f32> {
        self.resolution
    }
}

/// Reads every encoder once (12 SPI frames, blocking: the async AS5047P
/// driver makes this an `async fn`).
fn sense(encoders: &mut [Encoder; N]) -> [Sensed; N] {
    encoders.each_mut().map(|e| Sensed {
        reading: e.read().map_err(|err| err.kind()),
        homed: e.homed(),
        resolution: e.resolution(),
    })
}

// lines: setup
/// Everything the control task owns.
pub struct Rig {
    controller: Controller<N>,
    encoders: [Encoder; N],
    drives: [Drive; N],
    watchdog: IndependentWatchdog<'static, IWDG>,
    /// Arm at the next good reading (start-up).
    arm_pending: bool,
}

// `Rig` is `Send`, so the task could also be spawned on another executor
// (an interrupt executor, a `SendSpawner`); checked here at compile time.
const _: () = {
    const fn send<T: Send>() {}
    send::<Rig>()
};

static RIG: StaticCell<Rig> = StaticCell::new();
static BUS: StaticCell<Mutex<CriticalSectionRawMutex, RefCell<Bus>>> = StaticCell::new();

// lines: control
#[embassy_executor::task]
async fn control(rig: &'static mut Rig) {
    let mut ticker = Ticker::every(Duration::from_micros(PERIOD_US));
    let mut last_ticks = 0;
    loop {
        ticker.next().await;
        let start = Instant::now().as_ticks();
        let mut sensed = sense(&mut rig.encoders);
        let status = rig
            .controller
            .step(&mut sensed, &mut rig.drives, last_ticks);
        if status.state == SafetyState::Disarmed && rig.arm_pending && rig.controller.arm().is_ok()
        {
            rig.arm_pending = false;
            let m = JointMove {
                target: TARGET,
                duration: 2.0,
                profile: Profile::ZeroJerk,
            };
            let _ = rig.controller.push_move(m);
        }
        // Wrapping: `Instant::elapsed` would add a panic path.
        last_ticks = Instant::now().as_ticks().wrapping_sub(start) as u32;
        if last_ticks <= DEADLINE_TICKS {
            rig.watchdog.pet();
        }
    }
}

// lines: setup
#[embassy_executor::main]
async fn main(spawner: Spawner) {
    match setup().map(control) {
        Some(Ok(task)) => spawner.spawn(task),
        _ => safe_halt(),
    }
}

/// 170 MHz from the HSI (16 MHz / 4 · 85 / 2), boost mode.
fn clocks() -> embassy_stm32::Config {
    use embassy_stm32::rcc::{Pll, PllMul, PllPreDiv, PllRDiv, PllSource, Sysclk};
    let mut config = embassy_stm32::Config::default();
    config.rcc.pll = Some(Pll {
        source: PllSource::HSI,
        prediv: PllPreDiv::DIV4,
        mul: PllMul::MUL85,
        divp: None,
        divq: None,
        divr: Some(PllRDiv::DIV2),
    });
    config.rcc.sys = Sysclk::PLL1_R;
    config.rcc.boost = true;
    config
}

// lines: joint
/// Motor constants of the drives (example values; measure yours).
fn electrical() -> MotorConfig {
    MotorConfig {
        // Placeholders that `MotorConfig::from_model` overwrites; removed
        // once MotorConfig splits electrical from model data (issue 16).
        gear_ratio: 1.0,
        efficiency: 1.0,
        torque_constant: 0.26,
        back_emf_constant: 0.26,
        resistance: 1.6,
        supply_voltage: 40.0,
        current_limit: 6.0,
        invert: false,
        efficiency_speed_scale: DEFAULT_EFFICIENCY_SPEED_SCALE,
    }
}

fn observer() -> ObserverConfig {
    // `period` repeats the controller's (issue 16: taken from it later).
    ObserverConfig {
        bandwidth: 300.0,
        damping: 1.0,
        period: PERIOD,
        output: SpeedOutput::Rate,
    }
}

// lines: setup
/// `[p.PB0.into(), ...]`: pins of different types as one array of `AnyPin`.
macro_rules! any_pins {
    ($p:ident, $($pin:ident),+) => { [$($p.$pin.into()),+] };
}

/// Output pins, low at start (drive disabled, brake engaged).
fn outputs(pins: [Peri<'static, AnyPin>; N]) -> [Pin; N] {
    pins.map(|p| Output::new(p, Level::Low, Speed::Low))
}

/// Builds the peripherals, the six joints and the controller; `None` if a
/// configuration is refused.
fn setup() -> Option<&'static mut Rig> {
    let p = embassy_stm32::init(clocks());
    // Built from robot.toml at build time (src/robot.rs): read from flash.
    let model = robot::MODEL.clone();

    // Drives: TIM1 and TIM8, three channels each.
    let pwm1 = SimplePwm::new(
        p.TIM1,
        Some(PwmPin::new(p.PA8, OutputType::PushPull)),
        Some(PwmPin::new(p.PA9, OutputType::PushPull)),
        Some(PwmPin::new(p.PA10, OutputType::PushPull)),
        None,
        khz(20),
        CountingMode::EdgeAlignedUp,
    )
    .split();
    let pwm8 = SimplePwm::new(
        p.TIM8,
        Some(PwmPin::new(p.PC6, OutputType::PushPull)),
        Some(PwmPin::new(p.PC7, OutputType::PushPull)),
        Some(PwmPin::new(p.PC8, OutputType::PushPull)),
        None,
        khz(20),
        CountingMode::EdgeAlignedUp,
    )
    .split();
    let mut pwm = [
        Pwm::Tim1(pwm1.ch1),
        Pwm::Tim1(pwm1.ch2),
        Pwm::Tim1(pwm1.ch3),
        Pwm::Tim8(pwm8.ch1),
        Pwm::Tim8(pwm8.ch2),
        Pwm::Tim8(pwm8.ch3),
    ];
    // MotorDriver sets the duty only: the channel's output is enabled here.
    for ch in &mut pwm {
        match ch {
            Pwm::Tim1(c) => c.enable(),
            Pwm::Tim8(c) => c.enable(),
        }
    }
    let dir = outputs(any_pins!(p, PB0, PB1, PB2, PB10, PB11, PB12));
    let en = outputs(any_pins!(p, PB13, PB14, PB15, PC9, PC10, PC11));
    let brake = outputs(any_pins!(p, PB4, PB5, PB6, PB7, PB9, PC12));

    // Encoders: six AS5047P on SPI1 (mode 1, 16-bit frames), one chip
    // select each, high (idle) at start.
    let mut spi_config = spi::Config::default();
    spi_config.mode = spi::MODE_1;
    let bus = Spi::new_blocking(p.SPI1, p.PA5, p.PA7, p.PA6, spi_config);
    let bus = &*BUS.init(Mutex::new(RefCell::new(bus)));
    let cs = any_pins!(p, PC0, PC1, PC2, PC3, PC4, PC5);
    let cs = cs.map(|p: Peri<'static, AnyPin>| Output::new(p, Level::High, Speed::VeryHigh));

    // lines: joint
    let mut drives = heapless::Vec::<Drive, N>::new();
    for (j, (((pwm, dir), en), brake)) in pwm.into_iter().zip(dir).zip(en).zip(brake).enumerate() {
        let config = MotorConfig::from_model(&model, j, electrical())?;
        let motor = MotorDriver::new(pwm, dir, en, config).ok()?;
        drives.push(Braked::new(motor, brake, Active::Low)).ok()?;
    }
    let mut encoders = heapless::Vec::<Encoder, N>::new();
    let mut noise = [0.0; N];
    for (j, cs) in cs.into_iter().enumerate() {
        let mut as5047p = As5047p::new(SpiDevice::new(bus, cs), Delay);
        as5047p.wait_power_up();
        let config = JointEncoderConfig::from_model(&model, j, COUNTS_PER_REV, observer()).ok()?;
        *noise.get_mut(j)? = config.speed_noise();
        let mut encoder = JointEncoder::new(as5047p, config).ok()?;
        encoder.home_here().ok()?;
        encoders.push(encoder).ok()?;
    }

    // lines: setup
    let mut config =
        ControllerConfig::computed_torque(model, PERIOD, 30.0).with_speed_noise(&noise);
    config.supervisor.deadline_ticks = Some(DEADLINE_TICKS);
    let controller = Controller::new(config).ok()?;
    let mut watchdog = IndependentWatchdog::new(p.IWDG, 5_000);
    watchdog.unleash();
    Some(RIG.init(Rig {
        controller,
        encoders: encoders.into_array().ok()?,
        drives: drives.into_array().ok()?,
        watchdog,
        arm_pending: true,
    }))
}

/// Turns TIM1's and TIM8's outputs off (main output enable cleared: the
/// pins go to their idle level) and waits for the watchdog; at reset the
/// enables and brakes fall to their pull-downs (drives off, brakes on).
fn safe_halt() -> ! {
    use embassy_stm32::pac;
    pac::TIM1.bdtr().modify(|w| w.set_moe(false));
    pac::TIM8.bdtr().modify(|w| w.set_moe(false));
    loop {
        cortex_m::asm::nop();
    }
}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    cortex_m::interrupt::disable();
    safe_halt()
}

#[cortex_m_rt::exception]
unsafe fn HardFault(_frame: &cortex_m_rt::ExceptionFrame) -> ! {
    safe_halt()
}
