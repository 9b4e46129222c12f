//! The bridge supply (bus) voltage on ADC1: a resistor divider on PA1
//! (ADC123_IN1), one regular conversion per control step.
//!
//! Timing: each step reads the conversion the previous step started and
//! starts the next, so the 23 µs conversion (480 sampling + 12 conversion
//! cycles at the 21 MHz ADC clock) is long done when the next step (1 ms
//! later) reads it. The read waits at most [`MAX_POLLS`] polls of the
//! end-of-conversion flag (a few µs), never longer.
//!
//! A missing conversion (not finished, overrun) is `None`: the step then
//! feeds no supply value, which the supervisor counts as undervoltage
//! (`supply_voltage` is set in the controller's configuration), so it trips
//! `Undervoltage` after `limit_samples` (3) steps in a row; until then the
//! drives keep the last good value for their duty. A reading is never
//! made up.

use stm32f4xx_hal::pac::{self, ADC1};
use stm32f4xx_hal::rcc::{Enable, Rcc, Reset};

/// ADC1 channel of PA1.
const CHANNEL: u8 = 1;
/// The divider's top and bottom resistors, Ω: 100 kΩ / 5.1 kΩ, so 48 V
/// reads as 2.33 V and the 3.3 V full scale is 68 V.
const R_TOP: f32 = 100_000.0;
const R_BOTTOM: f32 = 5_100.0;
/// ADC reference (VDDA = VREF+ on the Discovery), V.
const VREF: f32 = 3.3;
/// Full scale of the 12-bit result.
const FULL_SCALE: f32 = 4095.0;
/// Volts of supply per ADC count.
pub const VOLTS_PER_COUNT: f32 = VREF / FULL_SCALE * (R_TOP + R_BOTTOM) / R_BOTTOM;
/// Longest wait on the end-of-conversion flag, polls (the conversion
/// started a period ago; this only covers a step that runs early).
pub const MAX_POLLS: u32 = 200;

/// ADC1 converting PA1, software-started once per step.
pub struct SupplyAdc {
    adc: ADC1,
}

impl SupplyAdc {
    /// Clocks and resets ADC1, sets it up for PA1 (12-bit, single
    /// conversion, 480-cycle sampling: the divider's 4.9 kΩ source needs
    /// it), turns it on and starts the first conversion. PA1 must be in
    /// analog mode.
    pub fn new(adc: ADC1, common: &pac::ADC_COMMON, rcc: &mut Rcc) -> Self {
        ADC1::enable(rcc);
        ADC1::reset(rcc);
        // ADCPRE = /4: 84 MHz APB2 to 21 MHz (the ADC allows 36 MHz).
        common.ccr().modify(|_, w| w.adcpre().div4());
        adc.cr1()
            .modify(|_, w| w.res().twelve_bit().scan().clear_bit());
        adc.cr2()
            .modify(|_, w| w.cont().clear_bit().align().right());
        // SAFETY: a valid sample-time code (0b111: 480 cycles) and channel.
        adc.smpr2().modify(|_, w| unsafe { w.smp1().bits(0b111) });
        adc.sqr1().modify(|_, w| w.l().set(0));
        adc.sqr3().modify(|_, w| unsafe { w.sq1().bits(CHANNEL) });
        adc.cr2().modify(|_, w| w.adon().set_bit());
        let s = Self { adc };
        s.start();
        s
    }

    fn start(&self) {
        self.adc.sr().modify(|_, w| w.ovr().clear_bit());
        self.adc.cr2().modify(|_, w| w.swstart().set_bit());
    }

    /// The supply voltage the previous step's conversion measured, V, and
    /// the next conversion started; `None` if it did not finish within
    /// [`MAX_POLLS`] polls or overran.
    pub fn read(&mut self) -> Option<f32> {
        let done = (0..MAX_POLLS).any(|_| self.adc.sr().read().eoc().bit_is_set());
        let overrun = self.adc.sr().read().ovr().bit_is_set();
        // Reading DR clears EOC.
        let counts = self.adc.dr().read().data().bits();
        self.start();
        (done && !overrun).then(|| f32::from(counts & 0x0FFF) * VOLTS_PER_COUNT)
    }
}
