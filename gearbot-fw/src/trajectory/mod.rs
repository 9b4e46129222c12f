//! Joint trajectories: polynomial point-to-point moves and their queue.
//! Cartesian end points go through [`crate::ik`] first.

mod poly;
mod queue;

pub use poly::{all_finite, Blend, JointMove, Profile, Reference};
pub use queue::{PushError, SegmentQueue};
