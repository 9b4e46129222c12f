//! `FaultInput`: the gate driver's fault pin around a drive. It reports a
//! fault when the pin is at its active level or the wrapped drive reports
//! one, and only then: a wrapper that always said "fault" would keep every
//! arm from arming, one that never did would hide a tripped gate driver.

use core::cell::Cell;
use core::convert::Infallible;
use gearbot_fw::drivers::{FaultInput, Level};
use gearbot_fw::hal::{ActuatorErrorKind, Applied, JointActuator, Saturation};

/// A fault pin whose level the test sets.
struct Pin<'a>(&'a Cell<bool>);
impl embedded_hal::digital::ErrorType for Pin<'_> {
    type Error = Infallible;
}
impl embedded_hal::digital::InputPin for Pin<'_> {
    fn is_high(&mut self) -> Result<bool, Infallible> {
        Ok(self.0.get())
    }
    fn is_low(&mut self) -> Result<bool, Infallible> {
        Ok(!self.0.get())
    }
}

/// A drive whose own fault report the test sets.
struct Drive<'a>(&'a Cell<bool>);
impl JointActuator for Drive<'_> {
    type Error = ActuatorErrorKind;
    fn set_torque(&mut self, tau: f32, _qd: f32) -> Result<Applied, Self::Error> {
        Ok(Applied {
            torque: tau,
            saturation: Saturation::default(),
        })
    }
    fn disable(&mut self) -> Result<(), Self::Error> {
        Ok(())
    }
    fn driver_fault(&mut self) -> Result<bool, Self::Error> {
        Ok(self.0.get())
    }
}

#[test]
fn a_fault_is_the_pin_at_its_active_level_or_the_drives_own_report() {
    for active in [Level::Low, Level::High] {
        let (pin_high, inner) = (Cell::new(false), Cell::new(false));
        let mut f = FaultInput::new(Drive(&inner), Pin(&pin_high), active);
        for (high, inner_fault) in [(false, false), (true, false), (false, true), (true, true)] {
            pin_high.set(high);
            inner.set(inner_fault);
            let pin_active = match active {
                Level::High => high,
                Level::Low => !high,
            };
            assert_eq!(
                f.driver_fault().unwrap(),
                pin_active || inner_fault,
                "{active:?}, pin high {high}, drive's own fault {inner_fault}"
            );
        }
    }
}
