//! graspsynth search crate: the numerical core of Watanabe & Yoshikawa's
//! grasp synthesis.
//!
//! - [`sub2`]: Subproblem 2 (one grasp, one pose, one vertex pair) as a
//!   second-order-cone / linear program solved with clarabel, with a kept
//!   solver workspace that refills data in place.
//! - [`sub1`]: Subproblem 1 (one candidate: the worst case over poses and
//!   vertex pairs), with early exit against a bound.
//! - [`bnb`]: the paper's branch and bound (steps 1-7), top-K tables,
//!   exhaustive reference modes, statistics.
//! - [`synth`]: seeded synthetic instances for tests and benchmarks.
//!
//! Units are SI throughout (N, m, N m, rad, kg, s).

#![warn(missing_docs)]

pub mod bnb;
pub mod candidate;
pub mod error;
pub mod eval;
pub mod io;
pub mod math;
pub mod planar_gen;
pub mod reduced;
pub mod setup;
pub mod solve;
pub mod spatial_gen;
pub mod spatial_setup;
pub mod sub1;
pub mod sub2;
pub mod synth;
pub mod task;

pub use error::{Error, Result};
