//! The cross-check of the two backends ([`crate::Sub2Backend::Check`],
//! `graspsynth solve --check-solver`): every Subproblem 2 is solved by
//! clarabel and by the reduced-space backend, and the two answers are
//! compared.
//!
//! Feasibility must agree and the values must lie within [`agree_tol`]
//! (clarabel is only ~1e-8 accurate). A disagreement is judged by a third,
//! high-accuracy solve ([`crate::solve_tight_value`], 1e-12 tolerances):
//! if it sides with the reduced backend to [`tight_tol`], the tuned
//! clarabel was the inaccurate one ([`CheckReport::resolved_by_tight`]).
//! [`SolverCheck`] accumulates the reports of all workers (a mutex; the
//! summary is independent of the order of the solves except for which of
//! equally bad cases is shown as `worst`).

use crate::reduced::ReducedValue;

/// Agreement tolerance of the reduced solver with clarabel on `rho`:
/// `max(1e-7 |rho|, 1e-9)` N m (clarabel itself is ~1e-8 accurate).
pub fn agree_tol(rho: f64) -> f64 {
    (1e-7 * rho.abs()).max(1e-9)
}

/// Agreement tolerance with a 1e-12-tolerance clarabel solve:
/// `max(1e-9 |rho|, 1e-9)` N m (such a solve still leaves ~3e-10 N m on
/// problems whose optimum is exactly 0).
pub fn tight_tol(rho: f64) -> f64 {
    (1e-9 * rho.abs()).max(1e-9)
}

/// Summary of a solver cross-check ([`crate::Sub2Backend::Check`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CheckReport {
    /// Subproblem 2 solves compared (both solvers answered).
    pub compared: u64,
    /// Both optimal.
    pub both_feasible: u64,
    /// Both infeasible.
    pub both_infeasible: u64,
    /// One feasible, the other not.
    pub feasibility_mismatch: u64,
    /// Solves where the reduced solver declined (fallback, not compared).
    pub reduced_declined: u64,
    /// Largest `|rho_reduced - rho_clarabel|` (N m).
    pub max_abs_diff: f64,
    /// Largest `|rho_reduced - rho_clarabel| / max(|rho_clarabel|, 1e-12)`.
    pub max_rel_diff: f64,
    /// Largest `|diff| / agree_tol(rho_clarabel)` (<= 1: within tolerance).
    pub max_tol_ratio: f64,
    /// Solves with `|diff| > agree_tol`.
    pub over_tolerance: u64,
    /// `(rho_reduced, rho_clarabel)` of the largest `max_tol_ratio`.
    pub worst: Option<(f64, f64)>,
    /// Of the solves over tolerance or with a feasibility mismatch, those
    /// where a 1e-12-tolerance clarabel solve agrees with the reduced solver
    /// (to `max(1e-9 |rho|, 1e-9)`, or on infeasibility): the tuned
    /// clarabel was the inaccurate one.
    pub resolved_by_tight: u64,
}

impl CheckReport {
    /// Adds one comparison: `reduced` against clarabel's optimal value
    /// (`None` = infeasible).
    pub fn record(&mut self, reduced: ReducedValue, clarabel: Option<f64>) {
        let r = match reduced {
            ReducedValue::Fallback(_) => {
                self.reduced_declined += 1;
                return;
            }
            ReducedValue::Optimal(r) => Some(r),
            ReducedValue::Infeasible => None,
        };
        self.compared += 1;
        match (r, clarabel) {
            (Some(a), Some(b)) => {
                self.both_feasible += 1;
                let d = (a - b).abs();
                self.max_abs_diff = self.max_abs_diff.max(d);
                self.max_rel_diff = self.max_rel_diff.max(d / b.abs().max(1e-12));
                let q = d / agree_tol(b);
                if q > 1.0 {
                    self.over_tolerance += 1;
                }
                if q > self.max_tol_ratio || self.worst.is_none() {
                    self.max_tol_ratio = self.max_tol_ratio.max(q);
                    self.worst = Some((a, b));
                }
            }
            (None, None) => self.both_infeasible += 1,
            _ => self.feasibility_mismatch += 1,
        }
    }

    /// `true` if feasibility always agreed and every value is within
    /// [`agree_tol`], except where a tight clarabel solve sided with the
    /// reduced solver ([`CheckReport::resolved_by_tight`]).
    pub fn agrees(&self) -> bool {
        self.feasibility_mismatch + self.over_tolerance == self.resolved_by_tight
    }

    /// Like [`CheckReport::record`]; a disagreement is then judged against
    /// `tight()` (a high-accuracy clarabel value, `None` = infeasible), called
    /// only on disagreement.
    pub fn record_judged(
        &mut self,
        reduced: ReducedValue,
        clarabel: Option<f64>,
        tight: impl FnOnce() -> Option<Option<f64>>,
    ) {
        let before = *self;
        self.record(reduced, clarabel);
        let disagreed = self.feasibility_mismatch + self.over_tolerance
            > before.feasibility_mismatch + before.over_tolerance;
        if !disagreed {
            return;
        }
        let r = match reduced {
            ReducedValue::Optimal(r) => Some(r),
            _ => None,
        };
        let ok = match (r, tight()) {
            (Some(a), Some(Some(b))) => (a - b).abs() <= tight_tol(b),
            (None, Some(None)) => true,
            _ => false,
        };
        if ok {
            self.resolved_by_tight += 1;
        }
    }
}

/// Shared, thread-safe accumulator of a solver cross-check.
#[derive(Debug, Default)]
pub struct SolverCheck {
    inner: std::sync::Mutex<CheckReport>,
}

impl SolverCheck {
    /// Adds one comparison (see [`CheckReport::record_judged`]).
    pub fn record(
        &self,
        reduced: ReducedValue,
        clarabel: Option<f64>,
        tight: impl FnOnce() -> Option<Option<f64>>,
    ) {
        let mut one = CheckReport::default();
        one.record_judged(reduced, clarabel, tight);
        let mut g = self.inner.lock().unwrap_or_else(|e| e.into_inner());
        let worst = if one.max_tol_ratio > g.max_tol_ratio || g.worst.is_none() {
            one.worst
        } else {
            g.worst
        };
        g.compared += one.compared;
        g.both_feasible += one.both_feasible;
        g.both_infeasible += one.both_infeasible;
        g.feasibility_mismatch += one.feasibility_mismatch;
        g.reduced_declined += one.reduced_declined;
        g.max_abs_diff = g.max_abs_diff.max(one.max_abs_diff);
        g.max_rel_diff = g.max_rel_diff.max(one.max_rel_diff);
        g.max_tol_ratio = g.max_tol_ratio.max(one.max_tol_ratio);
        g.over_tolerance += one.over_tolerance;
        g.resolved_by_tight += one.resolved_by_tight;
        g.worst = worst;
    }

    /// The summary so far.
    pub fn report(&self) -> CheckReport {
        *self.inner.lock().unwrap_or_else(|e| e.into_inner())
    }
}

impl std::fmt::Display for CheckReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "solver check (reduced vs clarabel): {} Subproblem 2 solves compared ({} both feasible, {} both infeasible), {} feasibility mismatches, {} declined by the reduced solver; largest |diff| {:.3e} N m, largest relative {:.3e}, largest diff / max(1e-7 |rho|, 1e-9) = {:.3} ({} over tolerance, {} of them and of the mismatches confirmed for the reduced solver by a 1e-12-tolerance clarabel solve){}",
            self.compared,
            self.both_feasible,
            self.both_infeasible,
            self.feasibility_mismatch,
            self.reduced_declined,
            self.max_abs_diff,
            self.max_rel_diff,
            self.max_tol_ratio,
            self.over_tolerance,
            self.resolved_by_tight,
            match self.worst {
                Some((a, b)) => format!(", at reduced {a:.12} vs clarabel {b:.12}"),
                None => String::new(),
            }
        )
    }
}
