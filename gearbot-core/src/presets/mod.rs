//! Ready-made robots, each documented with its sources and assumptions.
//!
//! Each preset comes as a [`RobotSpec`](crate::RobotSpec) (`*_spec`, to
//! edit or write out) and as a built [`Model`](crate::Model).

mod gantry;
mod planar;
mod puma;
mod synthetic;

pub use gantry::{gantry, gantry_spec};
pub use planar::{planar_2r, planar_2r_spec, PLANAR_2R_LINK_LENGTH, PLANAR_2R_MOVE};
pub use puma::{puma560, puma560_spec};
pub use synthetic::{arm7, arm7_spec, chain_spec};
