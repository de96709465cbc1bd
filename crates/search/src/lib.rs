//! Steps 2-7 of Watanabe & Yoshikawa's method: Subproblem 1 (one candidate,
//! the worst case over poses and vertex pairs) and the branch and bound over
//! the candidate set, the grasp table, checkpoints, and the pipeline from a
//! task to a table.
//!
//! - [`eval`]: the bridge from candidates to Subproblem 2 data (M_r, g_r, J,
//!   G, M_B per candidate and pose, by the `dynamics` crate).
//! - [`sub1`]: Subproblem 1 with early exit against a bound.
//! - [`bnb`]: the paper's branch and bound (steps 1-7), top-K tables,
//!   exhaustive reference modes, statistics.
//! - [`solve`]: a task's whole run: candidates (`candidates` crate),
//!   kinematic test, search, table rows.
//! - [`io`]: atomic writes (checkpoints and tables).
//!
//! It may not parse task files (the `task` crate), generate candidates (the
//! `candidates` crate) or formulate Subproblem 2 (the `sub2` crate); it may
//! not print or draw (the CLI). Units are SI throughout (N, m, N m, rad, kg,
//! s).

#![warn(missing_docs)]

// The test support (testsupport/) names this crate `search`, as the benches
// that include it do.
extern crate self as search;

pub mod bnb;
pub mod error;
pub mod eval;
pub mod io;
pub mod math;
pub mod solve;
pub mod sub1;

pub use error::{Error, Result};

#[cfg(test)]
#[path = "../../sub2/testsupport/synth.rs"]
mod synth;

#[cfg(test)]
#[path = "../testsupport/sets.rs"]
mod sets;
