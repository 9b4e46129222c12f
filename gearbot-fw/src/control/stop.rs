//! The reference of a controlled stop.

use crate::trajectory::Reference;

/// Brings each joint's reference speed to zero at a bounded deceleration,
/// then holds for a number of steps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct StopRamp<const N: usize> {
    q: [f32; N],
    qd: [f32; N],
    decel: [f32; N],
    hold_steps: u32,
}

impl<const N: usize> StopRamp<N> {
    /// Starts from the reference `from` (its position and speed).
    pub(crate) fn new(from: &Reference<N>, decel: [f32; N], hold_steps: u32) -> Self {
        let finite = |x: f32| if x.is_finite() { x } else { 0.0 };
        Self {
            q: from.q,
            qd: from.qd.map(finite),
            decel,
            hold_steps,
        }
    }

    /// The next reference, and whether the stop is complete (at rest and
    /// held long enough).
    pub(crate) fn next(&mut self, period: f32) -> (Reference<N>, bool) {
        let mut r = Reference::hold(self.q);
        let mut moving = false;
        for ((((q, v), a), rq), (rv, ra)) in self
            .q
            .iter_mut()
            .zip(self.qd.iter_mut())
            .zip(self.decel.iter())
            .zip(r.q.iter_mut())
            .zip(r.qd.iter_mut().zip(r.qdd.iter_mut()))
        {
            let dv = a * period;
            let v_new = if *v > dv {
                *v - dv
            } else if *v < -dv {
                *v + dv
            } else {
                0.0
            };
            *ra = (v_new - *v) / period;
            *q += 0.5 * (*v + v_new) * period;
            *v = v_new;
            *rq = *q;
            *rv = v_new;
            moving |= v_new != 0.0;
        }
        if moving {
            return (r, false);
        }
        if self.hold_steps > 0 {
            self.hold_steps -= 1;
        }
        (r, self.hold_steps == 0)
    }
}
