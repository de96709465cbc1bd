//! Subproblem 2 of Watanabe & Yoshikawa's grasp synthesis (SPEC §3; the
//! paper's inner problem, "Subproblem 2": one grasp, one object pose, one
//! pair of vertices of the required acceleration set and the required
//! equilibrium-force set): for a required acceleration `r_dd` and a
//! required equilibrium force `w_d`, the least peak joint torque
//!
//! ```text
//! minimise t  s.t.  -t <= (M_r q_dd + g_r + J^T f)_k <= t,  J q_dd = G^T r_dd,
//!                   G f = M_B r_dd + w_d,  f_c in the friction cone of c.
//! ```
//!
//! Matrices in, a value out: this crate knows nothing of hands, tasks,
//! candidates or the search (it depends only on nalgebra, clarabel and
//! thiserror), and nothing above it may reach into its modules except
//! through the items re-exported here. Where to look:
//!
//! - [`instance`] (`src/instance.rs`): the program's data ([`Sub2Instance`]:
//!   `M_r`, `J`, `G`, `M_B`, normals, friction, cone model), its answers
//!   ([`Sub2Value`], [`Sub2Result`]), counters, grasp-matrix and tangent
//!   helpers;
//! - `src/friction/`: the friction rows, one file per cone kind (planar
//!   2-edge, spatial second-order cone, pyramid), shared by both backends;
//! - [`clarabel`] (`src/clarabel/`): the clarabel backend — **the program
//!   handed to clarabel is laid out in `src/clarabel/layout.rs`** (columns,
//!   rows, cones, fixed sparsity pattern); its values per grasp in
//!   `program.rs`, the equilibration in `equilibrate.rs`, the kept solvers
//!   and status handling in `kept.rs`, the settings in `settings.rs`,
//!   one-shot reference solves in `reference.rs`;
//! - [`reduced`] (`src/reduced/`): the reduced-space backend — the
//!   reduction (`reduce.rs`), the dual simplex (`simplex.rs`), the
//!   second-order-cone interior-point method (`ipm/`), the small dense
//!   kernels (`dense/`);
//! - [`solver`] (`src/solver.rs`): [`Sub2Solver`], the kept per-worker
//!   solver dispatching between the backends ([`Sub2Backend`]);
//! - [`check`] (`src/check.rs`): the cross-check of the two backends
//!   ([`SolverCheck`], [`CheckReport`], [`agree_tol`], [`tight_tol`]).
//!
//! Module dependencies run one way: `instance` <- `friction` <- `clarabel`,
//! `reduced` <- `check` <- `solver`; the two backends never name each other.
//!
//! Units are SI throughout (N, m, N m, rad, kg, s). Infeasible is a result
//! ([`Sub2Result::Infeasible`]), not an error.

#![warn(missing_docs)]

// The test support (testsupport/synth.rs) names this crate `sub2`, as the
// crates that include it do.
extern crate self as sub2;

pub mod check;
pub mod clarabel;
pub mod error;
mod friction;
pub mod instance;
pub mod math;
pub mod reduced;
pub mod solver;

pub use check::{agree_tol, tight_tol, CheckReport, SolverCheck};
pub use clarabel::{
    program_size, reference_settings, solve_fresh, solve_reference, solve_tight_value,
    tight_settings, tuned_settings, MAX_KEPT_PATTERNS,
};
pub use error::{Error, Result};
pub use instance::{
    grasp_matrix_planar, grasp_matrix_spatial, object_inertia_planar, tangent_basis, ConeKind,
    FingerStructure, PyramidPlacement, Sub2Counters, Sub2Instance, Sub2Result, Sub2Value,
};
pub use reduced::Fallback;
pub use solver::{Sub2Backend, Sub2Solver};

#[cfg(test)]
#[path = "../testsupport/synth.rs"]
mod synth;
