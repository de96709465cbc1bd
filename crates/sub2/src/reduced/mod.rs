//! The reduced-space backend of Subproblem 2 (issue #7): the equalities
//! are eliminated once per (grasp, pose), and each vertex pair is a small
//! program in the internal-force / redundancy variables, solved exactly by
//! a dense dual simplex (linear cones) or a dense cone interior-point method
//! with a verified active-set polish (second-order cones).
//!
//! # Reduction (per grasp and pose, [`Reduced::new`])
//!
//! Subproblem 2 ([`crate::instance`]) in `x = (q_dd [M], f [L d], t)`:
//!
//! ```text
//! minimise t  s.t.  |M_r q_dd + g_r + J^T f|_inf <= t,
//!                   J q_dd = G^T r_dd,  G f = M_B r_dd + w_d,  f in the cones.
//! ```
//!
//! The two equalities are decoupled. With SVDs `J = U_J S_J V_J^T` and
//! `G = U_G S_G V_G^T` (nalgebra, zero-padded to square so the full right
//! factor is available):
//!
//! - `q_dd = P_q r_dd + N_q z_q`, `P_q = J^+ G^T`, `N_q` = right singular
//!   vectors of `J` with zero singular value (free joint accelerations of
//!   redundant or singular fingers; they enter `tau` through `M_r`);
//! - `f = G^+ (M_B r_dd + w_d) + N_f z_f`, `N_f` = null space of `G`
//!   (internal forces).
//!
//! Kinematic feasibility (`G^T r_dd` in the range of `J`) and wrench
//! feasibility (`M_B r_dd + w_d` in the range of `G`) are the residuals
//! `(I - U U^T) b` of the range projectors, checked per vertex.
//!
//! With `z = (z_q, z_f)`: `tau = tau_p(r_dd, w_d) + T z`,
//! `T = [M_r N_q, J^T N_f]`, and the friction rows are
//! `s = s_p(r_dd, w_d) + S z`, `S = [0, C N_f]` (`C` = the planar 2-edge rows
//! or the pyramid facet rows of `src/friction/`). Directions of `z` that
//! change neither `tau` nor `s` are removed (SVD of the column-normalised
//! `[T; S]`), leaving `k` variables (`k = 1` for the paper's planar
//! one-contact-per-finger grasps, 5 for two contacts per finger).
//!
//! Rank decisions use the singular values relative to the largest one:
//! `sigma <= RANK_ZERO * sigma_max` is an exact null direction,
//! `sigma >= RANK_FULL * sigma_max` a regular one; anything in between
//! (ill-conditioned `J` or `G`, e.g. a finger close to a singular
//! configuration) makes [`Reduced::new`] refuse with a [`Fallback`] and the
//! caller uses clarabel (counted in [`crate::Sub2Counters`]).
//!
//! # Linear program (per vertex, [`Reduced::solve`])
//!
//! In `u = (z, t)` (`n = k + 1`), rows `a_i . u <= b_i`:
//! `(T_i, -1) u <= -tau_p,i`, `(-T_i, -1) u <= tau_p,i` (joints `i`), and
//! `(-S_r, 0) u <= s_p,r` (friction rows). Its dual
//! `min b.y, A^T y = -e_t, y >= 0` is always feasible (no primal direction
//! lowers `t` indefinitely), and **dual feasibility of a basis does not
//! depend on `b`**: a dual-feasible basis is computed once per grasp, and
//! every vertex runs the dual simplex (phase 2 only) from that same basis.
//! Entering rule: most violated row (violation relative to its rounding
//! scale), ties by index; after [`BLAND_AFTER`] iterations Bland's rule
//! (smallest violated index), which cannot cycle. Leaving rule: minimum
//! ratio, ties by index. Each iteration refactors the `n x n` basis (LU with
//! partial pivoting); the returned `rho` is `t` of the final basis, solved
//! with the basis rows in ascending order. No state is carried from one
//! vertex to the next, so the answer is a pure function of (grasp, vertex)
//! and bit-identical whichever thread or vertex order computes it.
//!
//! # Tolerances
//!
//! Every row `i` has a rounding scale `mag_i` = sum of the absolute values of
//! the terms that make `b_i` and `a_i . u` (computed alongside). A row is
//! satisfied if `b_i - a_i . u >= -LP_TOL * mag_i`; an infeasibility
//! certificate (a violated row the basis cannot absorb) is accepted only if
//! the violation exceeds `LP_INFEAS * mag_i`, otherwise the vertex falls back
//! to clarabel. Equality residuals are judged as vectors: feasible if
//! `||res||_2 <= EQ_FEAS ||mag||_2` (`mag` = the rows' rounding scales,
//! `>= |rhs|`), infeasible above `EQ_INFEAS`, and a clarabel fallback in
//! between; so a residual within the kinematic test's `1e-8 ||G^T r_dd||`
//! is never infeasible (row by row, the projector's rounding noise on a
//! row whose right-hand side is ~0 — a planar finger's out-of-plane row —
//! would be ~100 % of that row's scale: issue 11). The optimal value is
//! exact up to rounding (a relative error of ~1e-12 on the test instances);
//! clarabel's own answer is only ~1e-8 accurate, which is why the
//! differential tests compare with `max(1e-7 |rho|, 1e-9)`.
//!
//! # Cones
//!
//! Linear cones (planar, spatial pyramids) go to the dual simplex above
//! (`simplex.rs`). The exact spatial second-order cone ([`SOC_SUPPORTED`])
//! is solved by a dense primal-dual interior-point method on the same
//! reduced program (`ipm/`: the iteration in `ipm/mod.rs`, the cone algebra
//! and Nesterov-Todd scaling in `ipm/cone.rs`, the Newton systems in
//! `ipm/newton.rs`, the active-set polish in `ipm/polish.rs`, the
//! infeasibility certificates in `ipm/certificate.rs`).
//!
//! # Where to look
//!
//! - `mod.rs` (this file): the tolerances, the per-vertex right-hand sides
//!   and rounding scales ([`Reduced::solve`]), the full solution;
//! - `reduce.rs`: the reduction of a grasp ([`Reduced::new`]);
//! - `residual.rs`: rounding-scale arithmetic and the equality residual
//!   classification;
//! - `simplex.rs`: the dual simplex and its starting basis;
//! - `ipm/`: the second-order-cone interior-point method;
//! - `dense/`: the small dense kernels (Jacobi SVD, LU,
//!   Householder QR, triangular solves), row-major on slices, no allocation.
//!
//! # Verification
//!
//! Differential tests (`tests.rs`): 100,000 random linear-cone solves and
//! 20,000 spatial second-order-cone solves against clarabel (feasibility
//! identical; `rho` within [`crate::agree_tol`] of the tuned clarabel,
//! or, where the tuned clarabel itself is off, within [`crate::tight_tol`]
//! of a 1e-12-tolerance clarabel solve). `graspsynth solve --check-solver`
//! does the same on every Subproblem 2 of a real task ([`crate::check`]).

// Index loops mirror the row/column bookkeeping of the small dense kernels.
#![allow(clippy::needless_range_loop)]

mod dense;
mod ipm;
mod reduce;
mod residual;
mod simplex;
#[cfg(test)]
mod tests;

pub use ipm::{
    IPM_CERT_RES, IPM_CERT_TRY, IPM_MAX_ITER, IPM_POLISH_AT, IPM_POLISH_STALL, IPM_TOL,
    POLISH_APEX, POLISH_DUAL, POLISH_FEAS, POLISH_STAT,
};

use crate::math::{DMat, DVec};
pub use dense::jacobi_svd::{jacobi_svd_in, SvdWork};
use ipm::Ipm;
pub use reduce::ReducedScratch;
use residual::{abs_acc, classify, matvec_acc};

/// Singular values `<= RANK_ZERO * sigma_max` are exact null directions.
pub const RANK_ZERO: f64 = 1e-12;
/// Singular values `>= RANK_FULL * sigma_max` are regular; in between the
/// reduction refuses (ill-conditioned, clarabel fallback).
pub const RANK_FULL: f64 = 1e-6;
/// Directions of `z` with singular value of the column-normalised `[T; S]`
/// `<= Z_RANK * sigma_max` change nothing and are removed.
pub const Z_RANK: f64 = 1e-10;
/// Equality residual (2-norm, relative to the 2-norm of its rounding
/// scales) below which a vertex is kinematically / statically feasible.
pub const EQ_FEAS: f64 = 1e-9;
/// Equality residual above which a vertex is infeasible (between: fallback).
pub const EQ_INFEAS: f64 = 1e-6;
/// A row is satisfied if its violation is `<= LP_TOL * mag_i`.
pub const LP_TOL: f64 = 1e-10;
/// An infeasibility certificate needs a violation `> LP_INFEAS * mag_i`.
pub const LP_INFEAS: f64 = 1e-7;
/// Ratio-test pivots must exceed this fraction of the largest entry.
pub const PIVOT_REL: f64 = 1e-11;
/// Dantzig (most violated) entering rule for this many iterations, then
/// Bland's rule.
pub const BLAND_AFTER: usize = 50;
/// Iteration limit of the dual simplex (then: fallback).
pub const MAX_ITER: usize = 1000;
/// Largest ratio of the solution's terms (sum_j |a_ij u_j| of any row) to the
/// largest right-hand side scale before the reduced solver declines.
pub const HUGE_SOLUTION: f64 = 1e6;
/// Whether the spatial second-order cone is solved in reduced space.
pub const SOC_SUPPORTED: bool = true;

/// Why the reduced solver declined and clarabel must answer.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Fallback {
    /// `J` has a singular value between `RANK_ZERO` and `RANK_FULL` times the
    /// largest (finger near a singular configuration).
    IllConditionedJ,
    /// `G` is ill-conditioned in the same sense.
    IllConditionedG,
    /// The spatial second-order cone, when [`SOC_SUPPORTED`] is `false`.
    SecondOrderCone,
    /// No well-conditioned dual-feasible starting basis.
    NoBasis,
    /// An equality residual between `EQ_FEAS` and `EQ_INFEAS`.
    AmbiguousEquality,
    /// An infeasibility certificate with a violation below `LP_INFEAS`.
    AmbiguousInfeasibility,
    /// A numerically singular basis during the simplex.
    SingularBasis,
    /// `MAX_ITER` reached.
    IterationLimit,
    /// The optimum has terms `HUGE_SOLUTION` times larger than the data
    /// (near-degenerate cones: feasibility decided by rounding).
    HugeSolution,
}

/// Outcome of one reduced solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ReducedValue {
    /// Optimal value (N m).
    Optimal(f64),
    /// Infeasible (equality residual or friction).
    Infeasible,
    /// Declined: ask clarabel.
    Fallback(Fallback),
}

/// Optimal primal solution of the last [`Reduced::solve`].
#[derive(Clone, Debug, PartialEq)]
pub struct ReducedSolution {
    /// Peak torque `t` (N m).
    pub rho: f64,
    /// Joint torques (N m).
    pub tau: DVec,
    /// Contact forces (N).
    pub f: DVec,
    /// Joint accelerations (rad/s^2).
    pub q_dd: DVec,
}

/// The reduced program of one grasp at one pose, with its work buffers.
#[derive(Clone, Debug)]
pub struct Reduced {
    m: usize,
    ld: usize,
    dd: usize,
    /// Friction rows.
    nr: usize,
    /// Reduced variables `k` and `n = k + 1`.
    k: usize,
    n: usize,
    /// LP rows `2 M + nr`.
    rows: usize,
    // Per-vertex affine maps, row-major (rows x D).
    tau_r: Vec<f64>,
    tau_w: Vec<f64>,
    tau_r_abs: Vec<f64>,
    tau_w_abs: Vec<f64>,
    s_r: Vec<f64>,
    s_w: Vec<f64>,
    s_r_abs: Vec<f64>,
    s_w_abs: Vec<f64>,
    /// Whether `J` is not of full row rank: then `kin_res` is the kinematic
    /// residual map `(I - U U^T) G^T` (L d x D) and `kin_gt_abs` its
    /// rounding-scale map `|G^T|` (else both are stale storage).
    has_kin_res: bool,
    kin_res: Vec<f64>,
    kin_gt_abs: Vec<f64>,
    /// Whether `G` is not of full row rank: then `wr_res` is the wrench
    /// residual map `I - U U^T` (D x D).
    has_wr_res: bool,
    wr_res: Vec<f64>,
    m_b: Vec<f64>,
    /// LP matrix (rows x n), row-major.
    a: Vec<f64>,
    basis0: Vec<usize>,
    /// Exact spatial cones: solved by `ipm` (else the dual simplex).
    soc: bool,
    /// Interior-point method of the exact spatial cones (built per grasp).
    ipm: Option<Ipm>,
    // Full-solution maps.
    q_r: DMat,
    f_r: DMat,
    f_w: DMat,
    zq: DMat,
    zf: DMat,
    t_mat: DMat,
    // Work.
    b: Vec<f64>,
    mag: Vec<f64>,
    tau_p: Vec<f64>,
    tau_mag: Vec<f64>,
    wtot: Vec<f64>,
    wmag: Vec<f64>,
    res: Vec<f64>,
    resmag: Vec<f64>,
    u: Vec<f64>,
    y: Vec<f64>,
    lam: Vec<f64>,
    lu: Vec<f64>,
    piv: Vec<usize>,
    tmp: Vec<f64>,
    basis: Vec<usize>,
    in_basis: Vec<bool>,
    /// Dual simplex iterations of the last solve.
    pub last_iterations: usize,
}

impl Reduced {
    /// Number of joints `M`.
    pub fn n_joints(&self) -> usize {
        self.m
    }

    /// Object wrench dimension `D`.
    pub fn wrench_dim(&self) -> usize {
        self.dd
    }

    /// Number of friction rows.
    pub fn n_friction_rows(&self) -> usize {
        self.nr
    }

    /// Number of reduced variables `k` (without `t`).
    pub fn n_free(&self) -> usize {
        self.k
    }

    /// Number of LP rows (`2 M` torque rows plus the friction rows).
    pub fn n_rows(&self) -> usize {
        self.rows
    }

    /// Solves one vertex pair (`r_dd`, `w_d`: D; `g_r`: M; sizes and
    /// finiteness checked by the caller). No allocation.
    pub fn solve(&mut self, r_dd: &[f64], w_d: &[f64], g_r: &[f64]) -> ReducedValue {
        let (m, dd, ld) = (self.m, self.dd, self.ld);
        // Kinematic residual.
        if self.has_kin_res {
            let (res_map, gt_abs) = (&self.kin_res, &self.kin_gt_abs);
            let (res, mag) = (&mut self.res[..ld], &mut self.resmag[..ld]);
            res.fill(0.0);
            mag.fill(0.0);
            matvec_acc(res_map, dd, r_dd, res, mag);
            abs_acc(gt_abs, dd, r_dd, mag);
            if let Some(v) = classify(res, mag) {
                return v;
            }
        }
        // Wrench residual on w = M_B r_dd + w_d.
        if self.has_wr_res {
            let res_map = &self.wr_res;
            self.wtot.copy_from_slice(w_d);
            for (x, w) in self.wmag.iter_mut().zip(w_d) {
                *x = w.abs();
            }
            matvec_acc(&self.m_b, dd, r_dd, &mut self.wtot, &mut self.wmag);
            let (res, mag) = (&mut self.res[..dd], &mut self.resmag[..dd]);
            for i in 0..dd {
                let mut s = 0.0;
                let mut g = self.wmag[i];
                for j in 0..dd {
                    s += res_map[i * dd + j] * self.wtot[j];
                    g += res_map[i * dd + j].abs() * self.wmag[j];
                }
                res[i] = s;
                mag[i] = g;
            }
            if let Some(v) = classify(res, mag) {
                return v;
            }
        }
        // tau_p and s_p, with their rounding scales.
        for i in 0..m {
            self.tau_p[i] = g_r[i];
            self.tau_mag[i] = g_r[i].abs();
        }
        matvec_acc(&self.tau_r, dd, r_dd, &mut self.tau_p, &mut self.tau_mag);
        matvec_acc(&self.tau_w, dd, w_d, &mut self.tau_p, &mut self.tau_mag);
        abs_acc(&self.tau_r_abs, dd, r_dd, &mut self.tau_mag);
        abs_acc(&self.tau_w_abs, dd, w_d, &mut self.tau_mag);
        for i in 0..m {
            self.b[i] = -self.tau_p[i];
            self.b[m + i] = self.tau_p[i];
            self.mag[i] = self.tau_mag[i];
            self.mag[m + i] = self.tau_mag[i];
        }
        {
            let (b, mag) = (&mut self.b[2 * m..], &mut self.mag[2 * m..]);
            b.fill(0.0);
            mag.fill(0.0);
            matvec_acc(&self.s_r, dd, r_dd, b, mag);
            matvec_acc(&self.s_w, dd, w_d, b, mag);
            abs_acc(&self.s_r_abs, dd, r_dd, mag);
            abs_acc(&self.s_w_abs, dd, w_d, mag);
        }
        if let (true, Some(ipm)) = (self.soc, self.ipm.as_mut()) {
            let (v, it) = ipm.solve(&self.a, &self.b, &self.mag);
            self.last_iterations = it;
            if matches!(v, ReducedValue::Optimal(_)) {
                self.u[..self.k].copy_from_slice(&ipm.x()[..self.k]);
                if let ReducedValue::Optimal(t) = v {
                    self.u[self.k] = t;
                }
            }
            return v;
        }
        self.dual_simplex()
    }

    /// The optimal solution of the last successful [`Reduced::solve`]
    /// (`g_r` must be the same vertex's).
    pub fn solution(&self, r_dd: &DVec, w_d: &DVec, g_r: &DVec) -> ReducedSolution {
        let z = DVec::from_column_slice(&self.u[..self.k]);
        let q_dd = &self.q_r * r_dd + &self.zq * &z;
        let f = &self.f_r * r_dd + &self.f_w * w_d + &self.zf * &z;
        let tp = DVec::from_column_slice(&self.tau_p);
        let tau = tp + &self.t_mat * &z;
        let _ = g_r;
        let rho = self.u[self.k];
        ReducedSolution {
            rho: if rho > 0.0 { rho } else { 0.0 },
            tau,
            f,
            q_dd,
        }
    }
}
