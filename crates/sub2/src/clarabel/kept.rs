//! The kept clarabel solvers: one per sparsity pattern (up to
//! [`MAX_KEPT_PATTERNS`]), refilled in place for every grasp of that
//! pattern, with the status handling and the deterministic fallback.
//!
//! [`KeptSolvers::load`] refills the solver of the grasp's pattern
//! (`update_A`/`update_q`, no allocation) or builds one (new pattern, or
//! clarabel refused the update); [`KeptSolvers::solve`] refills `b`
//! (`update_b`) and solves. Status handling:
//!
//! - `Solved` → optimal, `reduced_accuracy = false`; `PrimalInfeasible` →
//!   infeasible.
//! - Anything else triggers one deterministic fallback: a fresh solver with
//!   clarabel's *default* settings on the unscaled problem. Its `Solved` /
//!   `AlmostSolved` (reduced accuracy) / `(Almost)PrimalInfeasible` is
//!   taken; if it also fails, a tuned `AlmostSolved` is returned with
//!   `reduced_accuracy = true` and a tuned `AlmostPrimalInfeasible` as
//!   infeasible; otherwise [`Error::Solver`].

use super::program::GraspData;
use super::settings::reference_settings;
use crate::error::{Error, Result};
use crate::instance::{Sub2Counters, Sub2Instance, Sub2Result, Sub2Value};
use crate::math::DVec;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus};

/// Number of sparsity patterns a [`crate::Sub2Solver`] keeps a solver for;
/// beyond it the oldest pattern's solver is dropped.
pub const MAX_KEPT_PATTERNS: usize = 8;

/// A pattern's data plus its kept clarabel solver.
struct Workspace {
    data: GraspData,
    solver: DefaultSolver<f64>,
}

/// Which clarabel solve produced an answer.
pub(crate) enum Origin {
    /// The kept solver (scaled solution in its `solution.x`).
    Kept,
    /// The fallback solver: unscaled primal solution (empty unless asked
    /// for).
    Fallback(Vec<f64>),
}

/// The kept solvers of one worker and the loaded grasp.
pub(crate) struct KeptSolvers {
    /// Settings of the kept solvers ([`crate::tuned_settings`]).
    pub(crate) settings: DefaultSettings<f64>,
    kept: Vec<Workspace>,
    /// Index into `kept` of the loaded grasp; `None` before the first
    /// successful `load` and after a failed one.
    current: Option<usize>,
}

impl std::fmt::Debug for KeptSolvers {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("KeptSolvers")
            .field(
                "patterns",
                &self.kept.iter().map(|w| &w.data.key).collect::<Vec<_>>(),
            )
            .field("current", &self.current)
            .finish()
    }
}

impl KeptSolvers {
    /// No solver yet.
    pub(crate) fn new(settings: DefaultSettings<f64>) -> Self {
        KeptSolvers {
            settings,
            kept: Vec::new(),
            current: None,
        }
    }

    /// `true` if a grasp is loaded.
    pub(crate) fn is_loaded(&self) -> bool {
        self.current.is_some()
    }

    /// Forgets the loaded grasp (the solvers stay).
    pub(crate) fn unload(&mut self) {
        self.current = None;
    }

    /// Loads a validated grasp into the kept solver of its pattern.
    pub(crate) fn load(&mut self, inst: &Sub2Instance, counters: &mut Sub2Counters) -> Result<()> {
        self.current = None;
        if let Some(i) = self.kept.iter().position(|w| w.data.key.matches(inst)) {
            let ws = &mut self.kept[i];
            ws.data.load(inst);
            let ok =
                ws.solver.update_A(&ws.data.nz).is_ok() && ws.solver.update_q(&ws.data.q).is_ok();
            if ok {
                counters.refills += 1;
            } else {
                ws.solver = ws.data.fresh_solver(&self.settings)?;
                counters.builds += 1;
            }
            self.current = Some(i);
            return Ok(());
        }
        let data = GraspData::new(inst);
        let solver = data.fresh_solver(&self.settings)?;
        if self.kept.len() >= MAX_KEPT_PATTERNS {
            self.kept.remove(0);
        }
        self.kept.push(Workspace { data, solver });
        counters.builds += 1;
        self.current = Some(self.kept.len() - 1);
        Ok(())
    }

    fn loaded(&self) -> Result<&Workspace> {
        self.current
            .and_then(|i| self.kept.get(i))
            .ok_or_else(Error::no_grasp)
    }

    /// Solves the loaded grasp for one vertex pair (`r_dd`, `w_d`: D;
    /// `g_r`: M), with the status handling of the module docs. The
    /// fallback's primal solution is kept only if `keep_fallback_x`.
    pub(crate) fn solve(
        &mut self,
        r_dd: &DVec,
        w_d: &DVec,
        g_r: &DVec,
        keep_fallback_x: bool,
        counters: &mut Sub2Counters,
    ) -> Result<(Sub2Value, Origin)> {
        let ws = self
            .current
            .and_then(|i| self.kept.get_mut(i))
            .ok_or_else(Error::no_grasp)?;
        ws.data.check_vertex(r_dd, w_d, g_r)?;
        ws.data.fill_b(r_dd, w_d, g_r);
        ws.solver
            .update_b(&ws.data.b)
            .map_err(|e| Error::Setup(e.to_string()))?;
        ws.solver.solve();
        counters.solves += 1;
        let nt = ws.data.lay.n - 1;
        let status = ws.solver.solution.status;
        let t = ws.solver.solution.x[nt] * ws.data.dcol[nt];
        match status {
            SolverStatus::Solved if t.is_finite() => {
                let v = Sub2Value::Optimal {
                    rho: t,
                    reduced_accuracy: false,
                };
                return Ok((v, Origin::Kept));
            }
            SolverStatus::PrimalInfeasible => return Ok((Sub2Value::Infeasible, Origin::Kept)),
            _ => {}
        }
        // Deterministic fallback: clarabel defaults on the unscaled problem.
        counters.fallbacks += 1;
        let (fstatus, fx) = ws.data.solve_unscaled(&reference_settings())?;
        let ft = fx[nt];
        match fstatus {
            SolverStatus::Solved | SolverStatus::AlmostSolved if ft.is_finite() => {
                let reduced = fstatus == SolverStatus::AlmostSolved;
                if reduced {
                    counters.reduced_accuracy += 1;
                }
                let v = Sub2Value::Optimal {
                    rho: ft,
                    reduced_accuracy: reduced,
                };
                let x = if keep_fallback_x { fx } else { Vec::new() };
                return Ok((v, Origin::Fallback(x)));
            }
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                return Ok((Sub2Value::Infeasible, Origin::Kept));
            }
            _ => {}
        }
        match status {
            SolverStatus::AlmostSolved if t.is_finite() => {
                counters.reduced_accuracy += 1;
                let v = Sub2Value::Optimal {
                    rho: t,
                    reduced_accuracy: true,
                };
                Ok((v, Origin::Kept))
            }
            SolverStatus::AlmostPrimalInfeasible => Ok((Sub2Value::Infeasible, Origin::Kept)),
            s => Err(Error::Solver {
                status: format!("{s:?} (fallback: {fstatus:?})"),
            }),
        }
    }

    /// The full result of the last [`KeptSolvers::solve`] of value
    /// `value` from `origin` (`g_r`: the same vertex's).
    pub(crate) fn full_result(
        &self,
        value: Sub2Value,
        origin: Origin,
        g_r: &DVec,
    ) -> Result<Sub2Result> {
        let Sub2Value::Optimal {
            rho,
            reduced_accuracy,
        } = value
        else {
            return Ok(Sub2Result::Infeasible);
        };
        let ws = self.loaded()?;
        let x: Vec<f64> = match origin {
            Origin::Kept => ws
                .solver
                .solution
                .x
                .iter()
                .zip(&ws.data.dcol)
                .map(|(x, d)| x * d)
                .collect(),
            Origin::Fallback(x) => x,
        };
        Ok(ws.data.full_result(&x, g_r, rho, reduced_accuracy))
    }
}
