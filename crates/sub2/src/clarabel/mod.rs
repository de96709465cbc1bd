//! The clarabel backend of Subproblem 2: the full conic program of
//! [`crate::instance`] handed to clarabel, with kept solvers.
//!
//! Where to look:
//!
//! - `layout.rs`: **the program** — its columns, rows, cones and fixed
//!   sparsity pattern ([`program_size`]);
//! - `program.rs`: one grasp's values of `A`, `q` and a vertex's `b`, in
//!   preallocated buffers;
//! - `equilibrate.rs`: the Ruiz equilibration, recomputed at every grasp;
//! - `kept.rs`: one kept solver per sparsity pattern
//!   ([`MAX_KEPT_PATTERNS`]), status handling and the deterministic
//!   fallback;
//! - `settings.rs`: [`tuned_settings`], [`reference_settings`],
//!   [`tight_settings`];
//! - `reference.rs`: one-shot solves ([`solve_fresh`], [`solve_reference`],
//!   [`solve_tight_value`]).
//!
//! The friction rows (one file per cone kind) are written in
//! `src/friction/`, shared with the reduced backend.
//!
//! # Procedure
//!
//! A kept solver is built once per sparsity pattern, which depends only on
//! `(M, L, d, D)`, the cone kind and the optional
//! [`crate::FingerStructure`]. Each grasp refills the values of `A` and `q`
//! in place (`update_A`/`update_q`) after this crate's equilibration; each
//! vertex pair refills `b` (`update_b`) and solves: no allocation per solve
//! in steady state on the value path.
//!
//! # Why it is exact
//!
//! This is the program of SPEC §3 as written (no reformulation): clarabel
//! returns it to its tolerances (1e-8), flagged `reduced_accuracy` when only
//! its reduced tolerances were met. Statuses that are neither a solution
//! nor an infeasibility certificate get one re-solve with clarabel's
//! defaults before they become an [`crate::Error::Solver`].
//!
//! # What is deterministic
//!
//! Clarabel's own equilibration is switched off because `update_A` reuses
//! the one computed at construction (the answer would depend on which grasp
//! built the solver, hence on thread scheduling); `equilibrate.rs` does the
//! same algorithm per grasp. A refilled solver therefore returns bit for
//! bit what a fresh one returns (tested), which is what makes the search
//! deterministic for any thread count.
//!
//! ```
//! use sub2::{solve_fresh, grasp_matrix_planar, object_inertia_planar, ConeKind, Sub2Instance};
//! use sub2::math::{DMat, DVec};
//! // A finger whose tip (Jacobian = identity) pushes straight up on a
//! // 4 N object: the tip force is (0, 4) N, the torques J^T f = (0, 4).
//! let inst = Sub2Instance {
//!     m_r: DMat::identity(2, 2) * 1e-3,
//!     j: DMat::identity(2, 2),
//!     g: grasp_matrix_planar(&[[0.0, 0.0]], [0.0, 0.03]),
//!     m_b: object_inertia_planar(4.0 / 9.81, 1e-4),
//!     normals: vec![DVec::from_column_slice(&[0.0, 1.0])],
//!     mu: vec![0.5],
//!     cone: ConeKind::Exact,
//!     fingers: None,
//! };
//! let (r_dd, w_d) = (DVec::zeros(3), DVec::from_column_slice(&[0.0, 4.0, 0.0]));
//! let rho = solve_fresh(&inst, &r_dd, &w_d, &DVec::zeros(2)).unwrap().rho().unwrap();
//! assert!((rho - 4.0).abs() < 1e-6);
//! ```

// Index loops mirror the block layout of the program; iterator forms would
// obscure the row/column bookkeeping.
#![allow(clippy::needless_range_loop)]

mod equilibrate;
mod kept;
mod layout;
mod program;
mod reference;
mod settings;

pub use kept::MAX_KEPT_PATTERNS;
pub(crate) use kept::{KeptSolvers, Origin};
pub use layout::program_size;
pub use reference::{solve_fresh, solve_reference, solve_tight_value};
pub use settings::{reference_settings, tight_settings, tuned_settings};

#[cfg(test)]
mod tests;
