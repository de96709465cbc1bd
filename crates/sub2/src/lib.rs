//! Subproblem 2 of Watanabe & Yoshikawa's grasp synthesis (SPEC §3): for one
//! grasp at one object pose and one pair of vertices (a required
//! acceleration `r_dd`, a required equilibrium force `w_d`), the least peak
//! joint torque
//!
//! ```text
//! minimise t  s.t.  -t <= (M_r q_dd + g_r + J^T f)_k <= t,  J q_dd = G^T r_dd,
//!                   G f = M_B r_dd + w_d,  f_c in the friction cone of c.
//! ```
//!
//! Matrices in, a value out: this crate knows nothing of hands, tasks or
//! candidates (it depends only on nalgebra and clarabel). Where to look:
//!
//! - [`solver`]: the program's data ([`Sub2Instance`]: `M_r`, `J`, `G`,
//!   `M_B`, normals, friction, cone model), its results, the clarabel
//!   program (fixed sparsity pattern, own equilibration) and [`Sub2Solver`],
//!   the kept per-worker solver that dispatches between the backends.
//! - [`reduced`]: the reduced-space backend (exact dual simplex for linear
//!   cones, a dense cone IPM for second-order cones) and the cross-check.
//!
//! Units are SI throughout (N, m, N m, rad, kg, s). Infeasible is a result
//! ([`Sub2Result::Infeasible`]), not an error.

#![warn(missing_docs)]

// The test support (testsupport/synth.rs) names this crate `sub2`, as the
// crates that include it do.
extern crate self as sub2;

pub mod error;
pub mod math;
pub mod reduced;
pub mod solver;

pub use error::{Error, Result};
pub use reduced::{agree_tol, tight_tol, CheckReport, Fallback, SolverCheck};
pub use solver::*;

#[cfg(test)]
#[path = "../testsupport/synth.rs"]
mod synth;
