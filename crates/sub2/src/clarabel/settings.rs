//! The clarabel settings of this crate (SPEC §7).
//!
//! - [`tuned_settings`], the kept solvers: `verbose(false)`,
//!   `presolve_enable(false)`, `direct_solve_method("qdldl")`,
//!   `iterative_refinement_enable(false)`, default tolerances (1e-8), plus
//!   `equilibrate_enable(false)` (this crate equilibrates itself, see
//!   [`crate::clarabel`]) and `input_sparse_dropzeros(false)` (the explicit
//!   zeros of the fixed sparsity pattern must stay);
//! - [`reference_settings`], the deterministic fallback and the
//!   cross-checks: clarabel's defaults, output off;
//! - [`tight_settings`]: the defaults with 1e-12 gap and feasibility
//!   tolerances, the high-accuracy reference of the differential tests.

use clarabel::solver::DefaultSettings;

/// The tuned clarabel settings of the kept solvers (see the module docs).
pub fn tuned_settings() -> DefaultSettings<f64> {
    DefaultSettings {
        verbose: false,
        presolve_enable: false,
        direct_solve_method: "qdldl".to_string(),
        iterative_refinement_enable: false,
        equilibrate_enable: false,
        input_sparse_dropzeros: false,
        ..DefaultSettings::default()
    }
}

/// Clarabel's default settings with output switched off (reference path).
pub fn reference_settings() -> DefaultSettings<f64> {
    DefaultSettings {
        verbose: false,
        ..DefaultSettings::default()
    }
}

/// Clarabel's defaults with 1e-12 tolerances (absolute and relative gap,
/// feasibility) and up to 500 iterations, output off.
pub fn tight_settings() -> DefaultSettings<f64> {
    DefaultSettings {
        tol_gap_abs: 1e-12,
        tol_gap_rel: 1e-12,
        tol_feas: 1e-12,
        max_iter: 500,
        ..reference_settings()
    }
}
