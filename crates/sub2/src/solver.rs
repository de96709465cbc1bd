//! The per-worker Subproblem 2 solver: [`Sub2Solver`] dispatches every
//! solve to the backend chosen by [`Sub2Backend`].
//!
//! - [`Sub2Backend::Reduced`] (default of the search): the reduced-space
//!   backend ([`crate::reduced`]) answers where it can; a grasp it declines
//!   (ill-conditioned `J` or `G`) or a vertex it cannot decide is solved by
//!   the kept clarabel solver ([`crate::clarabel`]), loaded lazily on the
//!   first fallback of a grasp.
//! - [`Sub2Backend::Clarabel`]: clarabel on the full program only.
//! - [`Sub2Backend::Check`]: both on every solve; clarabel's answer is
//!   returned, the reduced one recorded in a shared
//!   [`crate::SolverCheck`] ([`crate::check`]).
//!
//! Which backend answered is counted in [`Sub2Counters`]. Every backend's
//! answer is a pure function of (grasp, vertex), so a worker's answers do
//! not depend on what it solved before: the search is deterministic for any
//! thread count.

use crate::check::SolverCheck;
use crate::clarabel::{solve_tight_value, tuned_settings, KeptSolvers, Origin as ClarabelOrigin};
use crate::error::{Error, Result};
use crate::instance::{check_vertex_dims, Sub2Counters, Sub2Instance, Sub2Result, Sub2Value};
use crate::math::{DMat, DVec};
use crate::reduced::{Reduced, ReducedScratch, ReducedValue};
use std::sync::Arc;

/// What a [`Sub2Solver`] runs.
#[derive(Clone, Debug, Default)]
pub enum Sub2Backend {
    /// Clarabel on the full program.
    Clarabel,
    /// The reduced-space solver, clarabel where it declines (default).
    #[default]
    Reduced,
    /// Both on every solve: clarabel's answer is returned, the reduced one is
    /// compared with it and recorded in the shared [`SolverCheck`].
    Check(Arc<SolverCheck>),
}

impl PartialEq for Sub2Backend {
    fn eq(&self, other: &Self) -> bool {
        match (self, other) {
            (Sub2Backend::Clarabel, Sub2Backend::Clarabel) => true,
            (Sub2Backend::Reduced, Sub2Backend::Reduced) => true,
            (Sub2Backend::Check(a), Sub2Backend::Check(b)) => Arc::ptr_eq(a, b),
            _ => false,
        }
    }
}

/// Which solver produced an answer.
enum Origin {
    /// The reduced-space solver (solution in `Sub2Solver::red`).
    Reduced,
    /// A clarabel solve of the kept solvers.
    Clarabel(ClarabelOrigin),
}

/// A reusable Subproblem 2 workspace: the reduction of the loaded grasp
/// and one kept clarabel solver per sparsity pattern (up to
/// [`crate::MAX_KEPT_PATTERNS`]; see [`crate::clarabel`]). Use one per
/// worker thread; it is `Send`.
pub struct Sub2Solver {
    clarabel: KeptSolvers,
    counters: Sub2Counters,
    backend: Sub2Backend,
    /// Reduction of the loaded grasp (reduced and check backends).
    red: Option<Reduced>,
    /// The loaded grasp, for a lazy clarabel load on a reduced fallback.
    red_inst: Option<Sub2Instance>,
    /// Storage of a reduction not in use (the last declined grasp's), for
    /// the next [`Reduced::rebuild`].
    red_spare: Option<Reduced>,
    /// Work buffers of [`Reduced::rebuild`].
    red_scratch: ReducedScratch,
}

impl Default for Sub2Solver {
    fn default() -> Self {
        Self::new()
    }
}

impl std::fmt::Debug for Sub2Solver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Sub2Solver")
            .field("clarabel", &self.clarabel)
            .field("counters", &self.counters)
            .field("backend", &self.backend)
            .finish()
    }
}

impl Sub2Solver {
    /// An empty workspace with the tuned settings (no clarabel solver until
    /// the first [`Sub2Solver::set_grasp`]).
    ///
    /// This is the clarabel backend; see [`Sub2Solver::with_backend`].
    pub fn new() -> Self {
        Sub2Solver::with_backend(Sub2Backend::Clarabel)
    }

    /// An empty workspace running `backend`.
    pub fn with_backend(backend: Sub2Backend) -> Self {
        Sub2Solver {
            clarabel: KeptSolvers::new(tuned_settings()),
            counters: Sub2Counters::default(),
            backend,
            red: None,
            red_inst: None,
            red_spare: None,
            red_scratch: ReducedScratch::default(),
        }
    }

    /// The backend.
    pub fn backend(&self) -> &Sub2Backend {
        &self.backend
    }

    /// Counters since creation.
    pub fn counters(&self) -> Sub2Counters {
        self.counters
    }

    /// Loads a grasp: validates it, then refills the solver kept for its
    /// sparsity pattern in place (`update_A`/`update_q`, no allocation), or
    /// builds one for a new pattern (also when clarabel refuses the update).
    ///
    /// With [`Sub2Backend::Reduced`] the grasp is reduced instead (no
    /// clarabel work unless a solve falls back); with
    /// [`Sub2Backend::Check`] both are loaded.
    pub fn set_grasp(&mut self, inst: &Sub2Instance) -> Result<()> {
        self.clarabel.unload();
        if let Some(r) = self.red.take() {
            self.red_spare = Some(r);
        }
        inst.validate()?;
        match self.backend {
            Sub2Backend::Clarabel => self.load_clarabel(inst),
            Sub2Backend::Reduced => {
                // Rebuilt in the storage of the previous reduction: no
                // allocation for a grasp of a shape seen before.
                let mut r = self.red_spare.take().unwrap_or_else(Reduced::empty);
                match r.rebuild(inst, &mut self.red_scratch) {
                    Ok(()) => {
                        self.red = Some(r);
                        match &mut self.red_inst {
                            Some(k) => copy_instance(k, inst),
                            None => self.red_inst = Some(inst.clone()),
                        }
                        self.counters.reduced_grasps += 1;
                        Ok(())
                    }
                    Err(_) => {
                        self.red_spare = Some(r);
                        self.counters.reduced_declined += 1;
                        self.load_clarabel(inst)
                    }
                }
            }
            Sub2Backend::Check(_) => {
                self.load_clarabel(inst)?;
                match Reduced::new(inst) {
                    Ok(r) => {
                        self.red = Some(r);
                        self.red_inst = Some(inst.clone());
                        self.counters.reduced_grasps += 1;
                    }
                    Err(_) => self.counters.reduced_declined += 1,
                }
                Ok(())
            }
        }
    }

    /// Loads a validated grasp into the kept clarabel solver of its pattern.
    fn load_clarabel(&mut self, inst: &Sub2Instance) -> Result<()> {
        self.clarabel.load(inst, &mut self.counters)
    }

    /// Solves the loaded grasp for one vertex pair and returns the value only
    /// (no allocation in steady state).
    ///
    /// `r_dd`: required object acceleration (D; m/s^2 and rad/s^2), `w_d`:
    /// required equilibrium wrench (D; N and N m), `g_r`: finger gravity
    /// torque (M; N m).
    pub fn solve_value(&mut self, r_dd: &DVec, w_d: &DVec, g_r: &DVec) -> Result<Sub2Value> {
        self.run(r_dd, w_d, g_r, false).map(|(v, _)| v)
    }

    /// Like [`Sub2Solver::solve_value`], with the optimal torques, forces and
    /// accelerations.
    pub fn solve(&mut self, r_dd: &DVec, w_d: &DVec, g_r: &DVec) -> Result<Sub2Result> {
        let (value, origin) = self.run(r_dd, w_d, g_r, true)?;
        match (origin, value, &self.red) {
            (Origin::Clarabel(o), ..) => self.clarabel.full_result(value, o, g_r),
            (Origin::Reduced, Sub2Value::Infeasible, _) => Ok(Sub2Result::Infeasible),
            (Origin::Reduced, Sub2Value::Optimal { rho, .. }, Some(red)) => {
                let s = red.solution(r_dd, w_d, g_r);
                Ok(Sub2Result::Optimal {
                    rho,
                    tau: s.tau,
                    f: s.f,
                    q_dd: s.q_dd,
                    reduced_accuracy: false,
                })
            }
            (Origin::Reduced, _, None) => Err(Error::no_grasp()),
        }
    }

    fn run(
        &mut self,
        r_dd: &DVec,
        w_d: &DVec,
        g_r: &DVec,
        keep_fallback_x: bool,
    ) -> Result<(Sub2Value, Origin)> {
        if self.backend == Sub2Backend::Reduced {
            if let Some(red) = self.red.as_mut() {
                check_vertex_dims(red.n_joints(), red.wrench_dim(), r_dd, w_d, g_r)?;
                self.counters.solves += 1;
                match red.solve(r_dd.as_slice(), w_d.as_slice(), g_r.as_slice()) {
                    ReducedValue::Optimal(rho) => {
                        self.counters.reduced_solves += 1;
                        let v = Sub2Value::Optimal {
                            rho,
                            reduced_accuracy: false,
                        };
                        return Ok((v, Origin::Reduced));
                    }
                    ReducedValue::Infeasible => {
                        self.counters.reduced_solves += 1;
                        return Ok((Sub2Value::Infeasible, Origin::Reduced));
                    }
                    ReducedValue::Fallback(_) => {
                        self.counters.reduced_fallbacks += 1;
                        self.counters.solves -= 1;
                        if !self.clarabel.is_loaded() {
                            let inst = self.red_inst.take().ok_or_else(Error::no_grasp)?;
                            let r = self.load_clarabel(&inst);
                            self.red_inst = Some(inst);
                            r?;
                        }
                    }
                }
            }
        }
        let (v, o) = self
            .clarabel
            .solve(r_dd, w_d, g_r, keep_fallback_x, &mut self.counters)?;
        let out = (v, Origin::Clarabel(o));
        if let (Sub2Backend::Check(chk), Some(red)) = (&self.backend, self.red.as_mut()) {
            let rv = red.solve(r_dd.as_slice(), w_d.as_slice(), g_r.as_slice());
            let inst = self.red_inst.as_ref();
            chk.record(rv, out.0.rho(), || {
                inst.and_then(|i| solve_tight_value(i, r_dd, w_d, g_r).ok())
            });
        }
        Ok(out)
    }
}

/// `dst = src` in `dst`'s storage where the shapes match (nalgebra's
/// derived `clone_from` reallocates).
fn copy_mat(dst: &mut DMat, src: &DMat) {
    if dst.shape() == src.shape() {
        dst.copy_from(src);
    } else {
        *dst = src.clone();
    }
}

/// `dst = src.clone()`, without allocation when the shapes match.
fn copy_instance(dst: &mut Sub2Instance, src: &Sub2Instance) {
    // Exhaustive: a new field must be copied here too.
    let Sub2Instance {
        m_r,
        j,
        g,
        m_b,
        normals,
        mu,
        cone,
        fingers,
    } = src;
    copy_mat(&mut dst.m_r, m_r);
    copy_mat(&mut dst.j, j);
    copy_mat(&mut dst.g, g);
    copy_mat(&mut dst.m_b, m_b);
    if dst.normals.len() == normals.len()
        && dst
            .normals
            .iter()
            .zip(normals)
            .all(|(a, b)| a.len() == b.len())
    {
        for (a, b) in dst.normals.iter_mut().zip(normals) {
            a.copy_from(b);
        }
    } else {
        dst.normals = normals.clone();
    }
    dst.mu.clone_from(mu);
    dst.cone = *cone;
    match (&mut dst.fingers, fingers) {
        (Some(a), Some(b)) => {
            a.joints.clone_from(&b.joints);
            a.contact_finger.clone_from(&b.contact_finger);
        }
        (a, b) => a.clone_from(b),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::clarabel::{program_size, solve_fresh};
    use crate::instance::ConeKind;
    use crate::math::DMat;
    use crate::synth::{
        random_instances, random_planar_grasp, random_spatial_instance, SplitMix64,
    };

    fn v(x: &[f64]) -> DVec {
        DVec::from_column_slice(x)
    }

    #[test]
    fn refilled_equals_fresh_bit_for_bit() {
        let cases = random_instances();
        let mut ws = Sub2Solver::new();
        let mut feasible = 0;
        // Interleave patterns and revisit instances so that the kept solver
        // was built by a different grasp.
        for round in 0..2 {
            for (k, (inst, r_dd, w_d, g_r)) in cases.iter().enumerate() {
                let idx = if round == 0 { k } else { cases.len() - 1 - k };
                let (inst, r_dd, w_d, g_r) = if round == 0 {
                    (inst, r_dd, w_d, g_r)
                } else {
                    let c = &cases[idx];
                    (&c.0, &c.1, &c.2, &c.3)
                };
                ws.set_grasp(inst).unwrap();
                let kept = ws.solve(r_dd, w_d, g_r).unwrap();
                let fresh = solve_fresh(inst, r_dd, w_d, g_r).unwrap();
                match (&kept, &fresh) {
                    (Sub2Result::Optimal { rho: a, .. }, Sub2Result::Optimal { rho: b, .. }) => {
                        feasible += 1;
                        assert!((a - b).abs() <= 1e-7);
                        assert_eq!(a.to_bits(), b.to_bits(), "case {idx}: {a} vs {b}");
                    }
                    _ => assert_eq!(kept, fresh),
                }
                assert_eq!(kept, fresh, "case {idx}");
            }
        }
        assert!(feasible >= 20, "too few feasible cases: {feasible}");
        let c = ws.counters();
        // Four patterns (planar 1 and 2 contacts per finger, spatial SOC and
        // pyramid), each built once and then refilled.
        assert_eq!(c.builds, 4, "{c:?}");
        assert_eq!(c.refills, 2 * cases.len() as u64 - 4, "{c:?}");
        assert_eq!(c.solves, 2 * cases.len() as u64);
    }

    #[test]
    fn dense_and_structured_patterns_agree() {
        let mut ws = Sub2Solver::new();
        for (inst, r_dd, w_d, g_r) in random_instances() {
            let mut dense = inst.clone();
            dense.fingers = None;
            let a = solve_fresh(&inst, &r_dd, &w_d, &g_r).unwrap();
            ws.set_grasp(&dense).unwrap();
            let b = ws.solve(&r_dd, &w_d, &g_r).unwrap();
            match (a.rho(), b.rho()) {
                (Some(x), Some(y)) => assert!((x - y).abs() < 1e-8, "{x} vs {y}"),
                (None, None) => {}
                _ => panic!("{a:?} vs {b:?}"),
            }
        }
        let mut rng = SplitMix64::new(1);
        let g = random_planar_grasp(&mut rng, 1).instance();
        let mut d = g.clone();
        d.fingers = None;
        assert!(program_size(&g) == (9, 19) && program_size(&d) == (9, 19));
        let g2 = random_planar_grasp(&mut rng, 2).instance();
        assert_eq!(program_size(&g2), (13, 27));
        let (s, ..) = random_spatial_instance(&mut rng, ConeKind::Exact);
        assert_eq!(program_size(&s), (19, 42));
    }

    #[test]
    fn validation_errors() {
        let mut rng = SplitMix64::new(3);
        let base = random_planar_grasp(&mut rng, 1).instance();
        let mut ws = Sub2Solver::new();
        assert!(matches!(
            ws.solve_value(&v(&[0.0; 3]), &v(&[0.0; 3]), &v(&[0.0; 4])),
            Err(Error::InvalidOptions(_))
        ));
        ws.set_grasp(&base).unwrap();
        let mut bad = base.clone();
        bad.mu[0] = 0.0;
        assert!(matches!(ws.set_grasp(&bad), Err(Error::InvalidInstance(_))));
        // A failed load leaves no stale grasp behind.
        assert!(matches!(
            ws.solve_value(&v(&[0.0; 3]), &v(&[0.0; 3]), &v(&[0.0; 4])),
            Err(Error::InvalidOptions(_))
        ));
        let mut bad = base.clone();
        bad.j[(0, 3)] = 1e-3; // contact 0 is on finger 0, joint 3 on finger 1
        assert!(matches!(ws.set_grasp(&bad), Err(Error::InvalidInstance(_))));
        let mut bad = base.clone();
        bad.g = DMat::zeros(3, 3);
        assert!(matches!(ws.set_grasp(&bad), Err(Error::Dimension(_))));
        let mut bad = base.clone();
        bad.normals[1] = v(&[0.0, 0.0]);
        assert!(matches!(ws.set_grasp(&bad), Err(Error::InvalidInstance(_))));
        ws.set_grasp(&base).unwrap();
        assert!(matches!(
            ws.solve_value(&v(&[0.0; 3]), &v(&[0.0; 3]), &v(&[0.0; 3])),
            Err(Error::Dimension(_))
        ));
        assert!(matches!(
            ws.solve_value(&v(&[f64::NAN, 0.0, 0.0]), &v(&[0.0; 3]), &v(&[0.0; 4])),
            Err(Error::InvalidInstance(_))
        ));
    }
}
