//! The simulated board: one encoder (AS5047P on SPI or a quadrature
//! counter) and one H-bridge (PWM, direction, enable) per joint, at the
//! embedded-hal boundary. Whichever firmware runs — in process or on the
//! emulated MCU — talks to these same devices.

use crate::hw::AS5047P_COUNTS;
use crate::hw::{
    As5047pState, CounterState, EncoderFault, SimAs5047p, SimCounter, SimDelay, SimInput, SimPin,
    SimPwm,
};
use crate::scenario::{Scenario, SensorKind, SensorSide};
use gearbot_core::RobotSpec;
use gearbot_fw::hal::CounterErrorKind;
use std::cell::{Cell, RefCell};
use std::f64::consts::TAU;
use std::rc::Rc;

impl gearbot_fw::Counter for SimCounter {
    type Error = CounterErrorKind;
    const BITS: u32 = 16;
    fn count(&mut self) -> Result<u32, Self::Error> {
        self.read().ok_or(CounterErrorKind::NotRunning)
    }
}

/// The simulator's hold on one joint's encoder state.
pub enum Handle {
    /// An AS5047P.
    Spi(Rc<RefCell<As5047pState>>),
    /// A quadrature counter.
    Quadrature(Rc<RefCell<CounterState>>),
}

impl Handle {
    fn set_angle(&self, a: f64) {
        match self {
            Handle::Spi(h) => h.borrow_mut().angle = a,
            Handle::Quadrature(h) => h.borrow_mut().angle = a,
        }
    }
    /// Injects (or clears, with [`EncoderFault::None`]) a fault.
    pub fn set_fault(&self, f: EncoderFault) {
        match self {
            Handle::Spi(h) => h.borrow_mut().fault = f,
            Handle::Quadrature(h) => h.borrow_mut().fault = f,
        }
    }
    /// Adds a persistent offset to the reading (an encoder jump), counts.
    pub fn add_offset(&self, c: i64) {
        match self {
            // Wrapping: the readings are taken modulo 2^14 or 2^16 (hw.rs).
            Handle::Spi(h) => {
                let mut s = h.borrow_mut();
                s.offset_counts = s.offset_counts.wrapping_add(c);
            }
            Handle::Quadrature(h) => {
                let mut s = h.borrow_mut();
                s.offset_counts = s.offset_counts.wrapping_add(c);
            }
        }
    }
}

/// The simulator's view of one H-bridge: what the driver wrote.
pub struct Bridge {
    duty: Rc<Cell<u16>>,
    forward: Rc<Cell<bool>>,
    enable: Rc<Cell<bool>>,
    /// The motor leads are swapped (`[drive] reversed_leads`).
    reversed: bool,
}

impl Bridge {
    /// The signed duty fraction the bridge outputs now (0 when disabled).
    fn duty_fraction(&self, max: u16) -> f64 {
        if !self.enable.get() {
            return 0.0;
        }
        let d = f64::from(self.duty.get()) / f64::from(max.max(1));
        if self.forward.get() != self.reversed {
            d
        } else {
            -d
        }
    }
}

/// One joint's peripherals, as a firmware's drivers take them.
pub struct JointPeripherals {
    /// The AS5047P on SPI with the delay it sees chip select high for
    /// (AS5047P boards).
    pub spi: Option<(SimAs5047p, SimDelay)>,
    /// The quadrature counter (quadrature boards).
    pub counter: Option<SimCounter>,
    /// The drive's pins: PWM, direction, enable, brake, gate-driver fault.
    pub drive: gearbot_pil::firmware::DrivePins<SimPwm, SimPin, SimPin, SimPin, SimInput>,
}

/// The board: the simulator's handles on every device.
pub struct Board<const N: usize> {
    handles: Vec<Handle>,
    bridges: Vec<Bridge>,
    /// Holding-brake pin levels (low: engaged).
    brakes: Vec<Rc<Cell<bool>>>,
    /// Gate-driver nFAULT levels (low: fault), set by fault events.
    fault_pins: Vec<Rc<Cell<bool>>>,
    max_duty: u16,
    /// Encoder turns per joint unit: the gear ratio on the motor side, 1 on
    /// the joint side.
    ratio: [f64; N],
    /// Magnet mounting angle per encoder, rad.
    mount: [f64; N],
}

/// A board and the peripherals its firmware takes.
pub struct Wired<const N: usize> {
    /// The simulator's side.
    pub board: Board<N>,
    /// The firmware's side, per joint.
    pub peripherals: Vec<JointPeripherals>,
}

impl<const N: usize> Board<N> {
    /// Wires a board for `spec` at `q0`: encoders of the scenario's kind
    /// with magnets at `mount`, bridges with the scenario's PWM resolution.
    pub fn wire(
        sc: &Scenario,
        spec: &RobotSpec<f64, N>,
        q0: &[f64; N],
        mount: [f64; N],
    ) -> Wired<N> {
        let ratio: [f64; N] = core::array::from_fn(|j| match sc.sensor.side {
            SensorSide::Motor => spec.actuators[j].gear_ratio,
            SensorSide::Joint => 1.0,
        });
        let max_duty = sc.drive.pwm_max_duty;
        let mut board = Board {
            handles: Vec::new(),
            bridges: Vec::new(),
            brakes: Vec::new(),
            fault_pins: Vec::new(),
            max_duty,
            ratio,
            mount,
        };
        let mut peripherals = Vec::new();
        for j in 0..N {
            let (pwm, duty) = SimPwm::new(max_duty);
            let (dir, forward) = SimPin::new();
            let (en, enable) = SimPin::new();
            let (brake, brake_level) = SimPin::new();
            let (fault, fault_level) = SimInput::new(true);
            board.bridges.push(Bridge {
                duty,
                forward,
                enable,
                reversed: sc.drive.reversed_leads.contains(&j),
            });
            board.brakes.push(brake_level);
            board.fault_pins.push(fault_level);
            let angle0 = board.encoder_angle(q0, j);
            let (spi, counter) = match sc.sensor.kind {
                SensorKind::As5047p => {
                    let seed = sc.seed.wrapping_add(j as u64 + 1);
                    let (dev, h) = SimAs5047p::new(angle0, sc.sensor.noise_lsb, seed);
                    board.handles.push(Handle::Spi(h));
                    let delay = dev.delay();
                    (Some((dev, delay)), None)
                }
                SensorKind::Quadrature => {
                    let (dev, h) = SimCounter::new(angle0, sc.sensor.quadrature_counts_per_rev);
                    board.handles.push(Handle::Quadrature(h));
                    (None, Some(dev))
                }
            };
            peripherals.push(JointPeripherals {
                spi,
                counter,
                drive: gearbot_pil::firmware::DrivePins {
                    pwm,
                    dir,
                    en,
                    brake,
                    fault,
                },
            });
        }
        Wired { board, peripherals }
    }

    fn encoder_angle(&self, q: &[f64; N], j: usize) -> f64 {
        self.ratio[j] * q[j] + self.mount[j]
    }

    /// Encoder turns per joint unit, per joint.
    pub fn encoder_ratio(&self) -> &[f64; N] {
        &self.ratio
    }

    /// The encoder count that is joint zero, for an encoder of `cpr` counts
    /// per turn read at `q0` — what a homing routine would find.
    pub fn zero_offset(&self, sc: &Scenario, q0: &[f64; N], j: usize) -> i64 {
        let (cpr, raw_range) = match sc.sensor.kind {
            SensorKind::As5047p => (AS5047P_COUNTS, f64::from(AS5047P_COUNTS)),
            SensorKind::Quadrature => (sc.sensor.quadrature_counts_per_rev, 65_536.0),
        };
        let counts0 = self.encoder_angle(q0, j) / TAU * f64::from(cpr);
        let raw0 = counts0.floor().rem_euclid(raw_range);
        (raw0 - self.ratio[j] * q0[j] / TAU * f64::from(cpr)).round() as i64
    }

    /// Samples the plant's joint positions into the encoders (held until the
    /// next sample).
    pub fn sample(&self, q: &[f64; N]) {
        for (j, h) in self.handles.iter().enumerate() {
            h.set_angle(self.encoder_angle(q, j));
        }
    }

    /// One joint's encoder, for fault injection.
    pub fn encoder(&self, joint: usize) -> Option<&Handle> {
        self.handles.get(joint)
    }

    /// Which holding brakes are engaged now (pin low).
    pub fn brakes_engaged(&self) -> [bool; N] {
        core::array::from_fn(|j| !self.brakes[j].get())
    }

    /// Asserts (`true`) or releases joint `joint`'s gate-driver fault pin.
    pub fn set_driver_fault(&self, joint: usize, fault: bool) {
        if let Some(p) = self.fault_pins.get(joint) {
            p.set(!fault);
        }
    }

    /// The gate-driver fault pins that are asserted, bit `j` for joint `j`.
    pub fn driver_faults(&self) -> u32 {
        self.fault_pins
            .iter()
            .enumerate()
            .filter(|(_, p)| !p.get())
            .fold(0, |m, (j, _)| m | (1u32 << j.min(31)))
    }

    /// What the bridges output now: signed duty fraction and enable, per joint.
    pub fn outputs(&self) -> [(f64, bool); N] {
        core::array::from_fn(|j| {
            let b = &self.bridges[j];
            (b.duty_fraction(self.max_duty), b.enable.get())
        })
    }
}
