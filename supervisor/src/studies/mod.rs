//! The study code: what the simulator finds out about the paper's method beyond single runs.
//!
//! - [`linear`]: the linear analysis of the sampled closed loop (the Jacobian of the whole
//!   string's one-step map, its spectral radius, the transfer of an error along the string);
//! - [`mesh`]: mesh stability measured from runs (how an error made at one vehicle travels
//!   along the string, and what a run's mesh ratio is made of).
//!
//! Both are public as `platoon::linear` and `platoon::mesh`.

pub mod linear;
pub mod mesh;
