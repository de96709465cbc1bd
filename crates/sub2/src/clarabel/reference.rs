//! One-shot clarabel solves: a fresh tuned solver ([`solve_fresh`], the
//! reference of "refilled == fresh"), clarabel's defaults on the unscaled
//! program ([`solve_reference`], an independent cross-check of the tuned
//! path) and a 1e-12-tolerance solve ([`solve_tight_value`], the
//! high-accuracy reference of the differential tests).

use super::kept::KeptSolvers;
use super::program::GraspData;
use super::settings::{reference_settings, tight_settings, tuned_settings};
use crate::error::{Error, Result};
use crate::instance::{Sub2Counters, Sub2Instance, Sub2Result};
use crate::math::DVec;
use clarabel::solver::{DefaultSettings, SolverStatus};

/// Solves one Subproblem 2 with a freshly built solver (tuned settings, own
/// equilibration): the reference for "refilled == fresh" and benchmarks.
///
/// `r_dd`: required object acceleration (D; m/s^2 and rad/s^2), `w_d`:
/// required equilibrium wrench (D; N and N m), `g_r`: finger gravity
/// torque (M; N m).
pub fn solve_fresh(inst: &Sub2Instance, r_dd: &DVec, w_d: &DVec, g_r: &DVec) -> Result<Sub2Result> {
    inst.validate()?;
    let mut kept = KeptSolvers::new(tuned_settings());
    let mut counters = Sub2Counters::default();
    kept.load(inst, &mut counters)?;
    let (value, origin) = kept.solve(r_dd, w_d, g_r, true, &mut counters)?;
    kept.full_result(value, origin, g_r)
}

/// Solves the unscaled program of one vertex with a fresh solver and
/// `settings`: `(status, x, data)`.
fn solve_unscaled(
    inst: &Sub2Instance,
    r_dd: &DVec,
    w_d: &DVec,
    g_r: &DVec,
    settings: &DefaultSettings<f64>,
) -> Result<(SolverStatus, Vec<f64>, GraspData)> {
    inst.validate()?;
    let mut data = GraspData::new(inst);
    data.check_vertex(r_dd, w_d, g_r)?;
    data.fill_b(r_dd, w_d, g_r);
    let (status, x) = data.solve_unscaled(settings)?;
    Ok((status, x, data))
}

/// Solves one Subproblem 2 with clarabel's **default** settings on the
/// unscaled problem (clarabel's equilibration, presolve and iterative
/// refinement on; this crate's equilibration off): an independent
/// cross-check of the tuned path. Reduced-accuracy answers are flagged.
pub fn solve_reference(
    inst: &Sub2Instance,
    r_dd: &DVec,
    w_d: &DVec,
    g_r: &DVec,
) -> Result<Sub2Result> {
    let (status, x, data) = solve_unscaled(inst, r_dd, w_d, g_r, &reference_settings())?;
    let nt = data.lay.n - 1;
    match status {
        SolverStatus::Solved | SolverStatus::AlmostSolved if x[nt].is_finite() => {
            Ok(data.full_result(&x, g_r, x[nt], status == SolverStatus::AlmostSolved))
        }
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
            Ok(Sub2Result::Infeasible)
        }
        s => Err(Error::Solver {
            status: format!("{s:?}"),
        }),
    }
}

/// Optimal value (N m) with clarabel's default settings and 1e-12
/// tolerances (gap and feasibility, [`super::tight_settings`]) on the
/// unscaled full program, `None` if (almost) infeasible: a high-accuracy
/// reference for differential tests of the reduced solver.
pub fn solve_tight_value(
    inst: &Sub2Instance,
    r_dd: &DVec,
    w_d: &DVec,
    g_r: &DVec,
) -> Result<Option<f64>> {
    let (status, x, data) = solve_unscaled(inst, r_dd, w_d, g_r, &tight_settings())?;
    match status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => Ok(Some(x[data.lay.n - 1])),
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => Ok(None),
        s => Err(Error::Solver {
            status: format!("{s:?}"),
        }),
    }
}
