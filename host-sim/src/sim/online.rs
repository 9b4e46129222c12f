//! gearbot-fw's [`OnlineEstimator`] behind a joint-count-only interface:
//! its parameter count `P = 1 + 2 N` cannot be named in code generic over
//! `N`, so [`estimator`] picks it by matching on `N`.

use anyhow::{anyhow, bail, Result};
use gearbot_fw::control::{OnlineConfig, OnlineEstimate, OnlineEstimator};
use gearbot_fw::Controller;

/// An [`OnlineEstimator`] of any parameter count.
pub trait Online<const N: usize> {
    /// [`OnlineEstimator::update`].
    fn update(&mut self, controller: &mut Controller<N>, applied_torque: &[f32; N]);
    /// [`OnlineEstimator::estimate`].
    fn estimate(&self) -> OnlineEstimate<N>;
}

impl<const N: usize, const P: usize> Online<N> for OnlineEstimator<N, P> {
    fn update(&mut self, controller: &mut Controller<N>, applied_torque: &[f32; N]) {
        OnlineEstimator::update(self, controller, applied_torque);
    }
    fn estimate(&self) -> OnlineEstimate<N> {
        OnlineEstimator::estimate(self)
    }
}

/// The estimator of `config` for `controller` (1 to 8 joints).
///
/// # Errors
/// The estimator refuses `config`; more than 8 joints.
pub fn estimator<const N: usize>(
    config: OnlineConfig,
    controller: &Controller<N>,
) -> Result<Box<dyn Online<N>>> {
    fn boxed<const N: usize, const P: usize>(
        config: OnlineConfig,
        controller: &Controller<N>,
    ) -> Result<Box<dyn Online<N>>> {
        let e = OnlineEstimator::<N, P>::new(config, controller)
            .map_err(|e| anyhow!("[control.online]: {e}"))?;
        Ok(Box::new(e))
    }
    match N {
        1 => boxed::<N, 3>(config, controller),
        2 => boxed::<N, 5>(config, controller),
        3 => boxed::<N, 7>(config, controller),
        4 => boxed::<N, 9>(config, controller),
        5 => boxed::<N, 11>(config, controller),
        6 => boxed::<N, 13>(config, controller),
        7 => boxed::<N, 15>(config, controller),
        8 => boxed::<N, 17>(config, controller),
        _ => bail!("[control.online]: at most 8 joints"),
    }
}
