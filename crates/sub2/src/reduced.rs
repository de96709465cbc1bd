//! Reduced-space Subproblem 2 (issue #7): the equalities are eliminated once
//! per (grasp, pose), and each vertex pair is a small linear program in the
//! internal-force / redundancy variables, solved exactly by a dense dual
//! simplex.
//!
//! # Reduction (per grasp and pose, [`Reduced::new`])
//!
//! Subproblem 2 ([`crate::solver`]) in `x = (q_dd [M], f [L d], t)`:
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
//! or the pyramid facet rows of [`crate::solver`]). Directions of `z` that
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
//! to clarabel. Equality residuals: feasible below `EQ_FEAS` times the
//! rounding scale of the right-hand side, infeasible above `EQ_INFEAS`, and a
//! clarabel fallback in between. The optimal value is exact up to rounding
//! (a relative error of ~1e-12 on the test instances); clarabel's own answer
//! is only ~1e-8 accurate, which is why the differential tests compare with
//! `max(1e-7 |rho|, 1e-9)`.
//!
//! # Cones
//!
//! Linear cones (planar, spatial pyramids) go to the dual simplex above.
//! The exact spatial second-order cone ([`SOC_SUPPORTED`]) is solved by a
//! dense primal-dual interior-point method on the same reduced program,
//! `min t` over `u = (z, t)` s.t. `G u + s = h`, `s in K`, where `G`, `h` are
//! the LP rows above: the `2 M` torque rows are the nonnegative part of `K`,
//! and each contact's three friction rows `(mu f_n, f_t1, f_t2)` one
//! second-order cone `SOC(3)`.
//!
//! - Initial point: least-squares `x`, least-norm `z` (`G^T z = -e_t`), both
//!   shifted into the cone as in CVXOPT. Always the same, so the answer is a
//!   pure function of (grasp, vertex).
//! - Iteration: infeasible-start Mehrotra predictor-corrector with
//!   Nesterov-Todd scaling; the Newton system `G^T W^-2 G dx = r` is solved
//!   through a Householder QR of `W^-1 G` (`(2 M + 3 L) x (k + 1)`, no normal
//!   equations: their squared conditioning fails near the optimum); step
//!   0.99 of the way to the boundary; at most [`IPM_MAX_ITER`] iterations.
//!   No allocation (buffers in [`Reduced`]).
//! - Polish: an interior-point method alone is limited to ~1e-8 here (a
//!   contact sliding on its cone edge has `s` and `z` both converging to the
//!   boundary, and `s_0 - |s_1|` ~ gap^2 is lost to cancellation, as in
//!   clarabel). Once the residuals are below [`IPM_POLISH_AT`], the active
//!   set is guessed (torque rows with `s_i < z_i` relative to their scales;
//!   cones at their apex, on their boundary, or inactive) and its KKT
//!   conditions (stationarity `e_t + sum y_i g_i + sum gamma_c grad phi_c =
//!   0` with `phi_c = |s_c1| - s_c0`, active rows and cones met) solved by
//!   Newton's method with a relative `POLISH_REG` static regularisation
//!   (the optimal `z` of a min-max program is often not unique; the fixed
//!   points are still exactly the KKT points). The result is accepted only
//!   if verified: every row and cone primal feasible (`POLISH_FEAS` of the
//!   rounding scale), multipliers in their dual cones (`POLISH_DUAL`),
//!   stationarity at rounding level (`POLISH_STAT`), no solution "at
//!   infinity" (`HUGE_SOLUTION`). The convex program's KKT conditions then
//!   certify the optimum; `rho` = the largest torque of the polished `z`.
//!   If no polish verifies, only a fully converged iterate (residuals below
//!   [`IPM_TOL`] = 1e-12) is accepted.
//! - Infeasibility: when `h . z < 0` and `|G^T z| <= IPM_CERT_TRY |h . z|`
//!   (or the iteration stalls), the friction part `y` of `z` is tried as a
//!   Farkas certificate (`y in K`, `S^T y = 0`, `s_p . y < 0`): projected
//!   exactly onto `S^T y = 0` (least squares) and into the cones, it must
//!   keep `s_p . y < -LP_INFEAS sum |s_p,i y_i|` with a residual
//!   `|S^T y|_j <= IPM_CERT_RES |s_p . y| max_i |S_ij| / max_i |s_p,i|` (a
//!   feasible `z` would need terms ~1e12 times the data).
//! - Anything else (iteration limit, a point leaving the cone interior in
//!   rounding without a verified polish or certificate) returns a
//!   [`Fallback`] and clarabel decides.
//!
//! # Verification
//!
//! Differential tests (this module): 100,000 random linear-cone solves and
//! 20,000 spatial second-order-cone solves against clarabel (feasibility
//! identical; `rho` within [`agree_tol`] of the tuned clarabel,
//! or, where the tuned clarabel itself is off, within [`tight_tol`] of a
//! 1e-12-tolerance clarabel solve). `graspsynth solve --check-solver` does
//! the same on every Subproblem 2 of a real task.

// Index loops mirror the row/column bookkeeping of the small dense kernels.
#![allow(clippy::needless_range_loop)]

use crate::math::{DMat, DVec};
use crate::{friction_coefs, ConeKind, Sub2Instance};

/// Singular values `<= RANK_ZERO * sigma_max` are exact null directions.
pub const RANK_ZERO: f64 = 1e-12;
/// Singular values `>= RANK_FULL * sigma_max` are regular; in between the
/// reduction refuses (ill-conditioned, clarabel fallback).
pub const RANK_FULL: f64 = 1e-6;
/// Directions of `z` with singular value of the column-normalised `[T; S]`
/// `<= Z_RANK * sigma_max` change nothing and are removed.
pub const Z_RANK: f64 = 1e-10;
/// Equality residual (relative to its rounding scale) below which a vertex
/// is kinematically / statically feasible.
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

/// Row-major dense matrix helper: `out[i] = sum_j a[i * c + j] x[j]`.
#[inline]
fn matvec_acc(a: &[f64], c: usize, x: &[f64], out: &mut [f64], mag: &mut [f64]) {
    for (i, (o, g)) in out.iter_mut().zip(mag.iter_mut()).enumerate() {
        let row = &a[i * c..i * c + c];
        let mut s = 0.0;
        let mut m = 0.0;
        for (aij, xj) in row.iter().zip(x) {
            let p = aij * xj;
            s += p;
            m += p.abs();
        }
        *o += s;
        *g += m;
    }
}

fn to_rowmajor(m: &DMat) -> Vec<f64> {
    let mut v = Vec::with_capacity(m.len());
    for i in 0..m.nrows() {
        for j in 0..m.ncols() {
            v.push(m[(i, j)]);
        }
    }
    v
}

/// Range basis, pseudo-inverse pieces and null space of `a` (`r x c`).
struct Factor {
    /// Orthonormal basis of the range (r x rank).
    range: DMat,
    /// Pseudo-inverse (c x r).
    pinv: DMat,
    /// Orthonormal basis of the null space (c x (c - rank)).
    null: DMat,
}

/// One-sided Jacobi SVD of `a` (`r x c`): returns the singular values
/// (column norms of `W = A V`, one per column, unsorted), `W` and the
/// orthogonal `V` (`c x c`). Accurate to a few ulps relative to the largest
/// singular value (nalgebra's bidiagonal SVD was measured at ~1e-11 on grasp
/// matrices with two nearly equal singular values, too coarse here), and
/// deterministic (fixed cyclic sweep order).
fn jacobi_svd(a: &DMat) -> (Vec<f64>, DMat, DMat) {
    let (r, c) = a.shape();
    let mut w = a.clone();
    let mut v = DMat::identity(c, c);
    for _sweep in 0..60 {
        let mut rotated = false;
        for p in 0..c {
            for q in p + 1..c {
                let (mut al, mut be, mut ga) = (0.0, 0.0, 0.0);
                for i in 0..r {
                    let (x, y) = (w[(i, p)], w[(i, q)]);
                    al += x * x;
                    be += y * y;
                    ga += x * y;
                }
                if ga == 0.0 || ga.abs() <= 1e-16 * (al * be).sqrt() {
                    continue;
                }
                rotated = true;
                let zeta = (be - al) / (2.0 * ga);
                let t = zeta.signum() / (zeta.abs() + (1.0 + zeta * zeta).sqrt());
                let t = if zeta == 0.0 { 1.0 } else { t };
                let cs = 1.0 / (1.0 + t * t).sqrt();
                let sn = cs * t;
                for i in 0..r {
                    let (x, y) = (w[(i, p)], w[(i, q)]);
                    w[(i, p)] = cs * x - sn * y;
                    w[(i, q)] = sn * x + cs * y;
                }
                for i in 0..c {
                    let (x, y) = (v[(i, p)], v[(i, q)]);
                    v[(i, p)] = cs * x - sn * y;
                    v[(i, q)] = sn * x + cs * y;
                }
            }
        }
        if !rotated {
            break;
        }
    }
    let sv = (0..c).map(|j| w.column(j).norm()).collect();
    (sv, w, v)
}

/// Rank-revealing SVD with the `RANK_ZERO` / `RANK_FULL` classification.
fn factor(a: &DMat) -> Option<Factor> {
    let (r, c) = a.shape();
    let (sv, w, v) = jacobi_svd(a);
    let smax = sv.iter().fold(0.0f64, |m, &x| m.max(x));
    let mut regular = Vec::new();
    let mut zero = Vec::new();
    for (i, &x) in sv.iter().enumerate() {
        if smax > 0.0 && x >= RANK_FULL * smax {
            regular.push(i);
        } else if x <= RANK_ZERO * smax || smax == 0.0 {
            zero.push(i);
        } else {
            return None;
        }
    }
    let mut range = DMat::zeros(r, regular.len());
    let mut pinv = DMat::zeros(c, r);
    for (q, &i) in regular.iter().enumerate() {
        let inv = 1.0 / sv[i];
        for row in 0..r {
            range[(row, q)] = w[(row, i)] * inv;
        }
        for col in 0..c {
            for row in 0..r {
                pinv[(col, row)] += v[(col, i)] * inv * range[(row, q)];
            }
        }
    }
    let mut null = DMat::zeros(c, zero.len());
    for (q, &i) in zero.iter().enumerate() {
        for col in 0..c {
            null[(col, q)] = v[(col, i)];
        }
    }
    Some(Factor { range, pinv, null })
}

fn abs_mat(m: &DMat) -> DMat {
    m.map(f64::abs)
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
    /// Kinematic residual map `(I - U U^T) G^T` (L d x D), if `J` is not of
    /// full row rank; with its rounding-scale map.
    kin_res: Option<(Vec<f64>, Vec<f64>)>,
    /// Wrench residual map `I - U U^T` (D x D), if `G` is not of full row
    /// rank.
    wr_res: Option<Vec<f64>>,
    m_b: Vec<f64>,
    /// LP matrix (rows x n), row-major.
    a: Vec<f64>,
    basis0: Vec<usize>,
    /// Interior-point method of the exact spatial cones (`None`: linear).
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
    /// Reduces a (validated) instance. `Err` means clarabel must be used for
    /// this grasp.
    pub fn new(inst: &Sub2Instance) -> Result<Self, Fallback> {
        let (m, l, d, dd) = (
            inst.n_joints(),
            inst.n_contacts(),
            inst.contact_dim(),
            inst.wrench_dim(),
        );
        let ld = l * d;
        let (fr, soc) = match (d, inst.effective_cone()) {
            (2, _) => (2, false),
            (_, ConeKind::Exact) if SOC_SUPPORTED => (3, true),
            (_, ConeKind::Exact) => return Err(Fallback::SecondOrderCone),
            (_, ConeKind::Pyramid { edges, .. }) => (edges, false),
        };
        let nr = l * fr;
        let mut coef = vec![0.0; nr * d];
        friction_coefs(inst, fr, &mut coef);
        // C: nr x ld, block diagonal by contact.
        let mut cmat = DMat::zeros(nr, ld);
        for c in 0..l {
            for q in 0..fr {
                for a in 0..d {
                    cmat[(c * fr + q, c * d + a)] = coef[(c * fr + q) * d + a];
                }
            }
        }
        let fj = factor(&inst.j).ok_or(Fallback::IllConditionedJ)?;
        let fg = factor(&inst.g).ok_or(Fallback::IllConditionedG)?;
        let gt = inst.g.transpose();
        let jt = inst.j.transpose();
        let q_r = &fj.pinv * &gt; // M x D
        let f_w = fg.pinv.clone(); // Ld x D
        let f_r = &fg.pinv * &inst.m_b; // Ld x D
        let tau_r = &inst.m_r * &q_r + &jt * &f_r;
        let tau_w = &jt * &f_w;
        let tau_r_abs = abs_mat(&inst.m_r) * abs_mat(&q_r) + abs_mat(&jt) * abs_mat(&f_r);
        let tau_w_abs = abs_mat(&jt) * abs_mat(&f_w);
        let s_r = &cmat * &f_r;
        let s_w = &cmat * &f_w;
        let s_r_abs = abs_mat(&cmat) * abs_mat(&f_r);
        let s_w_abs = abs_mat(&cmat) * abs_mat(&f_w);
        let kin_res = (fj.range.ncols() < ld).then(|| {
            let p = DMat::identity(ld, ld) - &fj.range * fj.range.transpose();
            (to_rowmajor(&(&p * &gt)), to_rowmajor(&abs_mat(&gt)))
        });
        let wr_res = (fg.range.ncols() < dd).then(|| {
            let p = DMat::identity(dd, dd) - &fg.range * fg.range.transpose();
            to_rowmajor(&p)
        });
        // z = (z_q, z_f); T0 = [M_r N_q, J^T N_f], S0 = [0, C N_f].
        let (kq, kf) = (fj.null.ncols(), fg.null.ncols());
        let k0 = kq + kf;
        let mut t0 = DMat::zeros(m, k0);
        let mut s0 = DMat::zeros(nr, k0);
        if kq > 0 {
            t0.view_mut((0, 0), (m, kq))
                .copy_from(&(&inst.m_r * &fj.null));
        }
        if kf > 0 {
            t0.view_mut((0, kq), (m, kf)).copy_from(&(&jt * &fg.null));
            s0.view_mut((0, kq), (nr, kf))
                .copy_from(&(&cmat * &fg.null));
        }
        // Remove directions that change nothing (column-normalised SVD).
        let mut kmat = DMat::zeros(m + nr, k0);
        kmat.view_mut((0, 0), (m, k0)).copy_from(&t0);
        kmat.view_mut((m, 0), (nr, k0)).copy_from(&s0);
        let mut dcol = DVec::zeros(k0);
        for j in 0..k0 {
            let nrm = kmat.column(j).norm();
            dcol[j] = if nrm > 0.0 { 1.0 / nrm } else { 0.0 };
            let mut col = kmat.column_mut(j);
            col *= dcol[j];
        }
        let mut basis_z = DMat::zeros(k0, 0);
        if k0 > 0 {
            let (sv, _, vz) = jacobi_svd(&kmat);
            let smax = sv.iter().fold(0.0f64, |m, &x| m.max(x));
            let keep: Vec<usize> = (0..k0)
                .filter(|&i| smax > 0.0 && sv[i] > Z_RANK * smax)
                .collect();
            basis_z = DMat::zeros(k0, keep.len());
            for (q, &i) in keep.iter().enumerate() {
                for j in 0..k0 {
                    basis_z[(j, q)] = dcol[j] * vz[(j, i)];
                }
            }
        }
        let k = basis_z.ncols();
        let n = k + 1;
        let t_mat = &t0 * &basis_z; // M x k
        let s_mat = &s0 * &basis_z; // nr x k
        let zq = &fj.null * basis_z.rows(0, kq);
        let zf = &fg.null * basis_z.rows(kq, kf);
        let rows = 2 * m + nr;
        let mut a = vec![0.0; rows * n];
        for i in 0..m {
            for j in 0..k {
                a[i * n + j] = t_mat[(i, j)];
                a[(m + i) * n + j] = -t_mat[(i, j)];
            }
            a[i * n + k] = -1.0;
            a[(m + i) * n + k] = -1.0;
        }
        for r in 0..nr {
            for j in 0..k {
                a[(2 * m + r) * n + j] = -s_mat[(r, j)];
            }
        }
        let (basis0, ipm) = if soc {
            (Vec::new(), Some(Ipm::new(2 * m, l, n)))
        } else {
            (
                initial_basis(&a, rows, n, m).ok_or(Fallback::NoBasis)?,
                None,
            )
        };
        Ok(Reduced {
            m,
            ld,
            dd,
            nr,
            k,
            n,
            rows,
            tau_r: to_rowmajor(&tau_r),
            tau_w: to_rowmajor(&tau_w),
            tau_r_abs: to_rowmajor(&tau_r_abs),
            tau_w_abs: to_rowmajor(&tau_w_abs),
            s_r: to_rowmajor(&s_r),
            s_w: to_rowmajor(&s_w),
            s_r_abs: to_rowmajor(&s_r_abs),
            s_w_abs: to_rowmajor(&s_w_abs),
            kin_res,
            wr_res,
            m_b: to_rowmajor(&inst.m_b),
            a,
            basis0,
            ipm,
            q_r,
            f_r,
            f_w,
            zq,
            zf,
            t_mat,
            b: vec![0.0; rows],
            mag: vec![0.0; rows],
            tau_p: vec![0.0; m],
            tau_mag: vec![0.0; m],
            wtot: vec![0.0; dd],
            wmag: vec![0.0; dd],
            res: vec![0.0; ld.max(dd)],
            resmag: vec![0.0; ld.max(dd)],
            u: vec![0.0; n],
            y: vec![0.0; n],
            lam: vec![0.0; n],
            lu: vec![0.0; n * n],
            piv: vec![0; n],
            tmp: vec![0.0; n],
            basis: Vec::with_capacity(n),
            in_basis: vec![false; rows],
            last_iterations: 0,
        })
    }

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
        if let Some((res_map, gt_abs)) = &self.kin_res {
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
        if let Some(res_map) = &self.wr_res {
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
        if let Some(ipm) = self.ipm.as_mut() {
            let (v, it) = ipm.solve(&self.a, &self.b, &self.mag);
            self.last_iterations = it;
            if matches!(v, ReducedValue::Optimal(_)) {
                self.u[..self.k].copy_from_slice(&ipm.x[..self.k]);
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

    /// Factor the current basis into `lu`/`piv`; `false` if singular.
    fn factor_basis(&mut self) -> bool {
        let n = self.n;
        for (r, &row) in self.basis.iter().enumerate() {
            self.lu[r * n..r * n + n].copy_from_slice(&self.a[row * n..row * n + n]);
        }
        lu_factor(n, &mut self.lu, &mut self.piv)
    }

    fn dual_simplex(&mut self) -> ReducedValue {
        let (n, rows, k) = (self.n, self.rows, self.k);
        self.basis.clear();
        self.basis.extend_from_slice(&self.basis0);
        self.in_basis.fill(false);
        for &i in &self.basis0 {
            self.in_basis[i] = true;
        }
        let mut iter = 0;
        loop {
            if !self.factor_basis() {
                return ReducedValue::Fallback(Fallback::SingularBasis);
            }
            // u = A_B^-1 b_B.
            for (j, &row) in self.basis.iter().enumerate() {
                self.u[j] = self.b[row];
            }
            lu_solve(n, &self.lu, &self.piv, &mut self.u, &mut self.tmp);
            // Entering row: a violated row.
            let mut enter = None;
            let mut worst = 0.0;
            let mut enter_viol = 0.0;
            let mut enter_mag = 0.0;
            for i in 0..rows {
                if self.in_basis[i] {
                    continue;
                }
                let row = &self.a[i * n..i * n + n];
                let mut s = 0.0;
                let mut g = 0.0;
                for (aij, uj) in row.iter().zip(&self.u) {
                    let p = aij * uj;
                    s += p;
                    g += p.abs();
                }
                let viol = s - self.b[i];
                let mag = self.mag[i] + g + f64::MIN_POSITIVE;
                if viol > LP_TOL * mag {
                    let rel = viol / mag;
                    if iter >= BLAND_AFTER {
                        enter = Some(i);
                        enter_viol = viol;
                        enter_mag = mag;
                        break;
                    }
                    if rel > worst {
                        worst = rel;
                        enter = Some(i);
                        enter_viol = viol;
                        enter_mag = mag;
                    }
                }
            }
            let Some(ent) = enter else {
                break;
            };
            if iter >= MAX_ITER {
                return ReducedValue::Fallback(Fallback::IterationLimit);
            }
            iter += 1;
            // y_B: A_B^T y = -e_t; lambda: A_B^T lambda = a_ent.
            self.y.fill(0.0);
            self.y[k] = -1.0;
            lu_solve_t(n, &self.lu, &self.piv, &mut self.y, &mut self.tmp);
            self.lam.copy_from_slice(&self.a[ent * n..ent * n + n]);
            lu_solve_t(n, &self.lu, &self.piv, &mut self.lam, &mut self.tmp);
            let lmax = self.lam.iter().fold(0.0f64, |a, x| a.max(x.abs()));
            let mut leave = None;
            let mut best = f64::INFINITY;
            for j in 0..n {
                let lj = self.lam[j];
                if lj > PIVOT_REL * lmax {
                    let th = self.y[j].max(0.0) / lj;
                    let better = match leave {
                        None => true,
                        Some(p) => th < best || (th == best && self.basis[j] < self.basis[p]),
                    };
                    if better {
                        best = th;
                        leave = Some(j);
                    }
                }
            }
            let Some(lv) = leave else {
                // Dual ray: the primal is infeasible, if clearly so.
                return if enter_viol > LP_INFEAS * enter_mag {
                    ReducedValue::Infeasible
                } else {
                    ReducedValue::Fallback(Fallback::AmbiguousInfeasibility)
                };
            };
            self.in_basis[self.basis[lv]] = false;
            self.in_basis[ent] = true;
            self.basis[lv] = ent;
        }
        self.last_iterations = iter;
        // Canonical final solve: basis rows in ascending order.
        self.basis.sort_unstable();
        if !self.factor_basis() {
            return ReducedValue::Fallback(Fallback::SingularBasis);
        }
        for (j, &row) in self.basis.iter().enumerate() {
            self.u[j] = self.b[row];
        }
        lu_solve(n, &self.lu, &self.piv, &mut self.u, &mut self.tmp);
        // A solution whose terms dwarf the data (huge internal forces whose
        // contributions cancel) is decided by rounding: the row tolerances
        // above scale with those terms, so an infeasible program can look
        // feasible "at infinity". Let clarabel decide.
        let data = self.mag[..rows]
            .iter()
            .fold(f64::MIN_POSITIVE, |a, x| a.max(*x));
        let terms = (0..rows)
            .map(|i| {
                self.a[i * n..i * n + n]
                    .iter()
                    .zip(&self.u)
                    .map(|(aij, uj)| (aij * uj).abs())
                    .sum::<f64>()
            })
            .fold(0.0f64, f64::max);
        if terms > HUGE_SOLUTION * data {
            return ReducedValue::Fallback(Fallback::HugeSolution);
        }
        // rho >= 0 always; a rounding-level negative (or -0.0) becomes 0.
        let rho = self.u[k];
        ReducedValue::Optimal(if rho > 0.0 { rho } else { 0.0 })
    }
}

/// Iteration cap of the second-order-cone interior-point method.
pub const IPM_MAX_ITER: usize = 60;
/// Convergence of the interior-point method: primal and dual residuals and
/// the duality gap, each relative to its rounding scale.
pub const IPM_TOL: f64 = 1e-12;
/// The active-set polish is tried once the interior-point residuals are
/// below this level (and when the iteration stalls below `IPM_POLISH_STALL`).
pub const IPM_POLISH_AT: f64 = 1e-6;
/// See [`IPM_POLISH_AT`].
pub const IPM_POLISH_STALL: f64 = 1e-4;
/// Cones with `s_c0 <= POLISH_APEX * scale` are guessed at their apex, with
/// `z_c0 <= POLISH_APEX * scale` inactive, else on their boundary.
pub const POLISH_APEX: f64 = 1e-6;
/// Static regularisation of the polish's KKT matrix (relative).
const POLISH_REG: f64 = 1e-9;
/// Newton iterations of the polish.
const POLISH_ITER: usize = 8;
/// Polished primal rows / cones: violation `<= POLISH_FEAS` times the
/// rounding scale.
pub const POLISH_FEAS: f64 = 1e-11;
/// Polished multipliers: `>= -POLISH_DUAL` times the largest.
pub const POLISH_DUAL: f64 = 1e-9;
/// Polished stationarity: residual `<= POLISH_STAT` times its scale.
pub const POLISH_STAT: f64 = 1e-11;
/// A dual iterate is tried as an infeasibility certificate once
/// `||G^T y||_inf <= IPM_CERT_TRY * |h . y|`.
pub const IPM_CERT_TRY: f64 = 1e-3;
/// A verified certificate leaves a residual `|S^T y|_j <= IPM_CERT_RES *
/// |h . y| * max_i |S_ij| / max_i |h_i|` (a feasible point would need terms
/// `1 / IPM_CERT_RES` times the data).
pub const IPM_CERT_RES: f64 = 1e-12;
/// Fraction of the step to the boundary taken.
const IPM_STEP: f64 = 0.99;

/// Dense primal-dual interior-point method for the reduced second-order
/// cone program `min t, G u + s = h, s in K` (`K` = `nl` nonnegative rows,
/// then `nc` second-order cones of dimension 3), with its work buffers.
#[derive(Clone, Debug)]
struct Ipm {
    nl: usize,
    nc: usize,
    rows: usize,
    n: usize,
    x: Vec<f64>,
    dx: Vec<f64>,
    rx: Vec<f64>,
    bx: Vec<f64>,
    s: Vec<f64>,
    z: Vec<f64>,
    lam: Vec<f64>,
    ds: Vec<f64>,
    dz: Vec<f64>,
    dst: Vec<f64>,
    dzt: Vec<f64>,
    dsa: Vec<f64>,
    dza: Vec<f64>,
    rz: Vec<f64>,
    bz: Vec<f64>,
    bs: Vec<f64>,
    q: Vec<f64>,
    t1: Vec<f64>,
    /// Linear rows: `w_i = sqrt(s_i / z_i)`.
    w: Vec<f64>,
    /// Cones: `W` and `W^-1` (3 x 3 row-major each).
    wm: Vec<f64>,
    wi: Vec<f64>,
    /// `W^-1 G` (rows x n) and the Cholesky factor of `G^T W^-2 G`.
    gs: Vec<f64>,
    /// Householder QR of `gs` (reflectors and R), R's diagonal, reflector
    /// factors, and `Q^T` work.
    qr: Vec<f64>,
    rdiag: Vec<f64>,
    hbeta: Vec<f64>,
    qt: Vec<f64>,
    /// Certificate work (3 nc and k).
    y: Vec<f64>,
    e: Vec<f64>,
    kk: Vec<f64>,
    /// Polish: equality rows, boundary cones, KKT system and its work.
    eq: Vec<usize>,
    bnd: Vec<usize>,
    kkt_cap: usize,
    kkt: Vec<f64>,
    ppiv: Vec<usize>,
    ptmp: Vec<f64>,
    pu: Vec<f64>,
    pm: Vec<f64>,
    pf: Vec<f64>,
    pd: Vec<f64>,
    /// Largest of the relative residuals and gap of the current iterate.
    rel: f64,
}

#[inline]
fn soc_sdet(x: &[f64]) -> f64 {
    let r = x[1].hypot(x[2]);
    let p = (x[0] - r) * (x[0] + r);
    if x[0] > r && p > 0.0 {
        p.sqrt()
    } else {
        0.0
    }
}

/// Largest `a >= 0` with `x + a d` in the 3-dimensional second-order cone
/// (`x` interior); `f64::INFINITY` if unbounded.
fn soc_max_step(x: &[f64], d: &[f64]) -> f64 {
    let a = d[0] * d[0] - d[1] * d[1] - d[2] * d[2];
    let b = 2.0 * (x[0] * d[0] - x[1] * d[1] - x[2] * d[2]);
    let c = x[0] * x[0] - x[1] * x[1] - x[2] * x[2];
    let scale = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).max(f64::MIN_POSITIVE);
    if a.abs() <= 1e-14 * scale {
        // Nearly linear: c + b a = 0 (and the x0 + a d0 >= 0 branch).
        let mut best = f64::INFINITY;
        if b < 0.0 {
            best = -c / b;
        }
        if d[0] < 0.0 {
            best = best.min(-x[0] / d[0]);
        }
        return best;
    }
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        // f(a) > 0 everywhere (a > 0): the ray stays inside (d0 >= 0) or
        // cannot (d0 < 0 with a > 0 is impossible then).
        return if d[0] < 0.0 {
            -x[0] / d[0]
        } else {
            f64::INFINITY
        };
    }
    let sq = disc.sqrt();
    let qq = -0.5 * (b + b.signum() * sq);
    let (r1, r2) = if qq != 0.0 {
        (qq / a, c / qq)
    } else {
        (f64::INFINITY, f64::INFINITY)
    };
    let mut best = f64::INFINITY;
    for r in [r1, r2] {
        if r > 0.0 && r < best {
            best = r;
        }
    }
    if d[0] < 0.0 {
        best = best.min(-x[0] / d[0]);
    }
    best
}

/// In-place Cholesky of the row-major SPD `n x n` matrix (lower factor);
/// `false` if a pivot is not clearly positive.
fn cholesky(n: usize, a: &mut [f64]) -> bool {
    let scale = (0..n).fold(0.0f64, |m, i| m.max(a[i * n + i]));
    for j in 0..n {
        let mut d = a[j * n + j];
        for p in 0..j {
            d -= a[j * n + p] * a[j * n + p];
        }
        if d.is_nan() || d <= 1e-15 * scale {
            return false;
        }
        let d = d.sqrt();
        a[j * n + j] = d;
        for i in j + 1..n {
            let mut v = a[i * n + j];
            for p in 0..j {
                v -= a[i * n + p] * a[j * n + p];
            }
            a[i * n + j] = v / d;
        }
    }
    true
}

fn chol_solve(n: usize, l: &[f64], x: &mut [f64]) {
    for i in 0..n {
        let mut v = x[i];
        for p in 0..i {
            v -= l[i * n + p] * x[p];
        }
        x[i] = v / l[i * n + i];
    }
    for i in (0..n).rev() {
        let mut v = x[i];
        for p in i + 1..n {
            v -= l[p * n + i] * x[p];
        }
        x[i] = v / l[i * n + i];
    }
}

impl Ipm {
    fn new(nl: usize, nc: usize, n: usize) -> Self {
        let rows = nl + 3 * nc;
        let v = |len: usize| vec![0.0; len];
        Ipm {
            nl,
            nc,
            rows,
            n,
            x: v(n),
            dx: v(n),
            rx: v(n),
            bx: v(n),
            s: v(rows),
            z: v(rows),
            lam: v(rows),
            ds: v(rows),
            dz: v(rows),
            dst: v(rows),
            dzt: v(rows),
            dsa: v(rows),
            dza: v(rows),
            rz: v(rows),
            bz: v(rows),
            bs: v(rows),
            q: v(rows),
            t1: v(rows),
            w: v(nl),
            wm: v(9 * nc),
            wi: v(9 * nc),
            gs: v(rows * n),
            qr: v(rows * n),
            rdiag: v(n),
            hbeta: v(n),
            qt: v(rows),
            y: v(3 * nc),
            e: v(n),
            kk: v(n * n),
            rel: f64::INFINITY,
            eq: Vec::with_capacity(rows),
            bnd: Vec::with_capacity(nc),
            kkt_cap: n + rows,
            kkt: v((n + rows) * (n + rows)),
            ppiv: vec![0; n + rows],
            ptmp: v(n + rows),
            pu: v(n),
            pm: v(rows),
            pf: v(n + rows),
            pd: v(n + rows),
        }
    }

    /// Identity scaling (initial point).
    fn identity_scaling(&mut self) {
        self.w.fill(1.0);
        for c in 0..self.nc {
            let (wm, wi) = (
                &mut self.wm[9 * c..9 * c + 9],
                &mut self.wi[9 * c..9 * c + 9],
            );
            wm.fill(0.0);
            wi.fill(0.0);
            for a in 0..3 {
                wm[4 * a] = 1.0;
                wi[4 * a] = 1.0;
            }
        }
    }

    /// Nesterov-Todd scaling of the current `(s, z)` and `lambda = W z`;
    /// `false` if a point left the interior.
    fn nt_scaling(&mut self) -> bool {
        for i in 0..self.nl {
            let (s, z) = (self.s[i], self.z[i]);
            if !(s > 0.0 && z > 0.0) {
                return false;
            }
            self.w[i] = (s / z).sqrt();
            self.lam[i] = (s * z).sqrt();
        }
        for c in 0..self.nc {
            let o = self.nl + 3 * c;
            let s = [self.s[o], self.s[o + 1], self.s[o + 2]];
            let z = [self.z[o], self.z[o + 1], self.z[o + 2]];
            let (sd, zd) = (soc_sdet(&s), soc_sdet(&z));
            if !(sd > 0.0 && zd > 0.0) {
                return false;
            }
            let beta = (sd / zd).sqrt();
            let sb = [s[0] / sd, s[1] / sd, s[2] / sd];
            let zb = [z[0] / zd, z[1] / zd, z[2] / zd];
            let gamma = ((1.0 + sb[0] * zb[0] + sb[1] * zb[1] + sb[2] * zb[2]) * 0.5).sqrt();
            let wb = [
                (sb[0] + zb[0]) / (2.0 * gamma),
                (sb[1] - zb[1]) / (2.0 * gamma),
                (sb[2] - zb[2]) / (2.0 * gamma),
            ];
            let f = 1.0 / (1.0 + wb[0]);
            let wm = &mut self.wm[9 * c..9 * c + 9];
            let blk = [
                wb[0],
                wb[1],
                wb[2],
                wb[1],
                1.0 + wb[1] * wb[1] * f,
                wb[1] * wb[2] * f,
                wb[2],
                wb[1] * wb[2] * f,
                1.0 + wb[2] * wb[2] * f,
            ];
            for (o2, b) in wm.iter_mut().zip(&blk) {
                *o2 = beta * b;
            }
            let wi = &mut self.wi[9 * c..9 * c + 9];
            for (idx, (o2, b)) in wi.iter_mut().zip(&blk).enumerate() {
                let sign = if idx == 1 || idx == 2 || idx == 3 || idx == 6 {
                    -1.0
                } else {
                    1.0
                };
                *o2 = sign * b / beta;
            }
            for a in 0..3 {
                self.lam[o + a] = (0..3).map(|b| self.wm[9 * c + 3 * a + b] * z[b]).sum();
            }
        }
        true
    }

    /// `out = W^-1 v` (`inv`) or `W v`, blockwise.
    fn apply_w(&self, v: &[f64], out: &mut [f64], inv: bool) {
        for i in 0..self.nl {
            out[i] = if inv {
                v[i] / self.w[i]
            } else {
                v[i] * self.w[i]
            };
        }
        let m = if inv { &self.wi } else { &self.wm };
        for c in 0..self.nc {
            let o = self.nl + 3 * c;
            for a in 0..3 {
                out[o + a] = (0..3).map(|b| m[9 * c + 3 * a + b] * v[o + b]).sum();
            }
        }
    }

    /// `gs = W^-1 G` and its QR factorisation; `false` if singular.
    fn factor(&mut self, g: &[f64]) -> bool {
        let (n, nl) = (self.n, self.nl);
        for i in 0..nl {
            let w = 1.0 / self.w[i];
            for j in 0..n {
                self.gs[i * n + j] = g[i * n + j] * w;
            }
        }
        for c in 0..self.nc {
            let o = nl + 3 * c;
            for a in 0..3 {
                for j in 0..n {
                    let mut v = 0.0;
                    for b in 0..3 {
                        v += self.wi[9 * c + 3 * a + b] * g[(o + b) * n + j];
                    }
                    self.gs[(o + a) * n + j] = v;
                }
            }
        }
        self.qr.copy_from_slice(&self.gs);
        // Householder QR of gs (in place: reflectors below the diagonal,
        // R above, diagonal of R in rdiag).
        let rows = self.rows;
        let scale = self.qr.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        for j in 0..n {
            let nrm = (j..rows)
                .map(|i| self.qr[i * n + j] * self.qr[i * n + j])
                .sum::<f64>()
                .sqrt();
            let ajj = self.qr[j * n + j];
            let alpha = if ajj > 0.0 { -nrm } else { nrm };
            if nrm.is_nan() || nrm <= 1e-300 * scale.max(1.0) || !nrm.is_finite() {
                return false;
            }
            self.qr[j * n + j] = ajj - alpha;
            let vn2: f64 = (j..rows).map(|i| self.qr[i * n + j].powi(2)).sum();
            let beta = if vn2 > 0.0 { 2.0 / vn2 } else { 0.0 };
            for p in j + 1..n {
                let d: f64 = (j..rows)
                    .map(|i| self.qr[i * n + j] * self.qr[i * n + p])
                    .sum();
                let f = beta * d;
                for i in j..rows {
                    self.qr[i * n + p] -= f * self.qr[i * n + j];
                }
            }
            self.rdiag[j] = alpha;
            self.hbeta[j] = beta;
        }
        true
    }

    /// Solves the scaled Newton system for right-hand sides `bx`, `bz` and
    /// `q = lambda^-1 <> bs` (already in `self.q`): `dx`, and `dst =
    /// W^-1 ds`, `dzt = W dz`, `ds`, `dz`.
    fn newton(&mut self) {
        let (n, rows) = (self.n, self.rows);
        // t1 = q - W^-1 bz.
        let mut t1 = std::mem::take(&mut self.t1);
        self.apply_w(&self.bz, &mut t1, true);
        for i in 0..rows {
            t1[i] = self.q[i] - t1[i];
        }
        // R dx = R^-T bx - (Q^T t1)[..n].
        self.qt.copy_from_slice(&t1);
        for j in 0..n {
            let d: f64 = (j..rows).map(|i| self.qr[i * n + j] * self.qt[i]).sum();
            let f = self.hbeta[j] * d;
            for i in j..rows {
                self.qt[i] -= f * self.qr[i * n + j];
            }
        }
        for j in 0..n {
            let mut v = self.bx[j];
            for p in 0..j {
                v -= self.qr[p * n + j] * self.dx[p];
            }
            self.dx[j] = v / self.rdiag[j];
        }
        for j in 0..n {
            self.dx[j] -= self.qt[j];
        }
        for j in (0..n).rev() {
            let mut v = self.dx[j];
            for p in j + 1..n {
                v -= self.qr[j * n + p] * self.dx[p];
            }
            self.dx[j] = v / self.rdiag[j];
        }
        for i in 0..rows {
            let mut v = t1[i];
            for j in 0..n {
                v += self.gs[i * n + j] * self.dx[j];
            }
            self.dzt[i] = v;
            self.dst[i] = self.q[i] - v;
        }
        self.t1 = t1;
        let (mut ds, mut dz) = (std::mem::take(&mut self.ds), std::mem::take(&mut self.dz));
        self.apply_w(&self.dst, &mut ds, false);
        self.apply_w(&self.dzt, &mut dz, true);
        self.ds = ds;
        self.dz = dz;
    }

    /// `q = lambda^-1 <> bs` (inverse Jordan product).
    fn lam_div(&mut self) {
        for i in 0..self.nl {
            self.q[i] = self.bs[i] / self.lam[i];
        }
        for c in 0..self.nc {
            let o = self.nl + 3 * c;
            let l = [self.lam[o], self.lam[o + 1], self.lam[o + 2]];
            let b = [self.bs[o], self.bs[o + 1], self.bs[o + 2]];
            let det = (l[0] - l[1].hypot(l[2])) * (l[0] + l[1].hypot(l[2]));
            let q0 = (l[0] * b[0] - l[1] * b[1] - l[2] * b[2]) / det;
            self.q[o] = q0;
            self.q[o + 1] = (b[1] - q0 * l[1]) / l[0];
            self.q[o + 2] = (b[2] - q0 * l[2]) / l[0];
        }
    }

    /// Largest step keeping `v + a dv` in the cone (`v` interior).
    fn max_step(&self, v: &[f64], dv: &[f64]) -> f64 {
        let mut a = f64::INFINITY;
        for i in 0..self.nl {
            if dv[i] < 0.0 {
                a = a.min(-v[i] / dv[i]);
            }
        }
        for c in 0..self.nc {
            let o = self.nl + 3 * c;
            a = a.min(soc_max_step(&v[o..o + 3], &dv[o..o + 3]));
        }
        a
    }

    /// Shifts `v` into the interior: `v += (1 + a) e` if `a = min{a : v + a e
    /// in K} >= 0`.
    fn shift_interior(&self, v: &mut [f64]) {
        let mut a = f64::NEG_INFINITY;
        for i in 0..self.nl {
            a = a.max(-v[i]);
        }
        for c in 0..self.nc {
            let o = self.nl + 3 * c;
            a = a.max(v[o + 1].hypot(v[o + 2]) - v[o]);
        }
        if a >= -1e-8 {
            let sh = 1.0 + a.max(0.0);
            for i in 0..self.nl {
                v[i] += sh;
            }
            for c in 0..self.nc {
                v[self.nl + 3 * c] += sh;
            }
        }
    }

    /// Tries the SOC part of `z` as a Farkas certificate of primal
    /// infeasibility (`y in K`, `S^T y = 0`, `h . y < 0`), after projecting
    /// it onto `S^T y = 0` and into the cones.
    fn certify(&mut self, g: &[f64], h: &[f64]) -> bool {
        let (n, nl, nc) = (self.n, self.nl, self.nc);
        let k = n - 1;
        let soc = |i: usize| nl + i;
        for i in 0..3 * nc {
            self.y[i] = self.z[soc(i)];
        }
        for _pass in 0..2 {
            // e = G_soc^T y (z columns), kk = G_soc^T G_soc.
            for j in 0..k {
                self.e[j] = (0..3 * nc).map(|i| g[soc(i) * n + j] * self.y[i]).sum();
                for p in 0..k {
                    self.kk[j * k + p] = (0..3 * nc)
                        .map(|i| g[soc(i) * n + j] * g[soc(i) * n + p])
                        .sum();
                }
            }
            if k > 0 {
                if !cholesky(k, &mut self.kk[..k * k]) {
                    return false;
                }
                chol_solve(k, &self.kk[..k * k], &mut self.e[..k]);
            }
            for i in 0..3 * nc {
                let corr: f64 = (0..k).map(|j| g[soc(i) * n + j] * self.e[j]).sum();
                self.y[i] -= corr;
            }
            for c in 0..nc {
                let r = self.y[3 * c + 1].hypot(self.y[3 * c + 2]);
                if self.y[3 * c] < r {
                    self.y[3 * c] = r;
                }
            }
        }
        let val: f64 = (0..3 * nc).map(|i| h[soc(i)] * self.y[i]).sum();
        let mag: f64 = (0..3 * nc).map(|i| (h[soc(i)] * self.y[i]).abs()).sum();
        if val.is_nan() || val >= -LP_INFEAS * mag {
            return false;
        }
        let hmax = (0..3 * nc).fold(f64::MIN_POSITIVE, |m, i| m.max(h[soc(i)].abs()));
        for j in 0..k {
            let e: f64 = (0..3 * nc).map(|i| g[soc(i) * n + j] * self.y[i]).sum();
            let cn = (0..3 * nc).fold(0.0f64, |m, i| m.max(g[soc(i) * n + j].abs()));
            if e.abs() > IPM_CERT_RES * val.abs() * cn / hmax {
                return false;
            }
        }
        true
    }

    /// Solves `min x[n-1]` s.t. `g x + s = h`, `s in K` (`g` row-major rows x
    /// n, `mag` = rounding scales of `h`). The answer is a function of the
    /// data only (fixed initial point, no state carried over).
    fn solve(&mut self, g: &[f64], h: &[f64], mag: &[f64]) -> (ReducedValue, usize) {
        let (n, rows, nl, nc) = (self.n, self.rows, self.nl, self.nc);
        let deg = (nl + nc) as f64;
        // Initial point (identity scaling): least squares x, least-norm z.
        self.identity_scaling();
        if !self.factor(g) {
            return (ReducedValue::Fallback(Fallback::SingularBasis), 0);
        }
        self.bx.fill(0.0);
        self.bz.copy_from_slice(h);
        self.q.fill(0.0);
        self.newton(); // dx = argmin |G dx - h|, dzt = G dx - h
        self.x.copy_from_slice(&self.dx);
        for i in 0..rows {
            self.s[i] = -self.dzt[i];
        }
        self.bx.fill(0.0);
        self.bx[n - 1] = -1.0;
        self.bz.fill(0.0);
        self.newton(); // G^T dz = -c, dz least norm
        self.z.copy_from_slice(&self.dz);
        let mut s = std::mem::take(&mut self.s);
        self.shift_interior(&mut s);
        self.s = s;
        let mut z = std::mem::take(&mut self.z);
        self.shift_interior(&mut z);
        self.z = z;
        let hmag = mag.iter().fold(f64::MIN_POSITIVE, |m, x| m.max(*x));
        let mut polish_at = IPM_POLISH_AT;
        for it in 0..IPM_MAX_ITER {
            // Residuals and their scales.
            let mut pres = 0.0f64;
            let mut pscale = hmag;
            for i in 0..rows {
                let mut v = self.s[i] - h[i];
                let mut sc = h[i].abs() + self.s[i].abs();
                for j in 0..n {
                    let p = g[i * n + j] * self.x[j];
                    v += p;
                    sc += p.abs();
                }
                self.rz[i] = v;
                pres = pres.max(v.abs());
                pscale = pscale.max(sc);
            }
            let mut dres = 0.0f64;
            let mut dscale = 1.0f64;
            for j in 0..n {
                let mut v = if j == n - 1 { 1.0 } else { 0.0 };
                let mut sc = v;
                for i in 0..rows {
                    let p = g[i * n + j] * self.z[i];
                    v += p;
                    sc += p.abs();
                }
                self.rx[j] = v;
                dres = dres.max(v.abs());
                dscale = dscale.max(sc);
            }
            let gap: f64 = self.s.iter().zip(&self.z).map(|(a, b)| a * b).sum();
            let pcost = self.x[n - 1];
            let dcost: f64 = -h.iter().zip(&self.z).map(|(a, b)| a * b).sum::<f64>();
            self.rel = (pres / pscale)
                .max(dres / dscale)
                .max(gap / pcost.abs().max(dcost.abs()).max(hmag));
            if !self.rel.is_finite()
                || self
                    .x
                    .iter()
                    .chain(&self.s)
                    .chain(&self.z)
                    .any(|v| !v.is_finite())
            {
                self.rel = f64::INFINITY;
                return (ReducedValue::Fallback(Fallback::SingularBasis), it);
            }
            if self.rel <= polish_at {
                if let Some(t) = self.polish(g, h, mag) {
                    self.x.copy_from_slice(&self.pu[..n]);
                    return (ReducedValue::Optimal(t), it);
                }
                // Next attempt after two more digits.
                polish_at = self.rel * 1e-2;
            }
            if self.rel <= IPM_TOL {
                return (self.optimal(g, h, mag), it);
            }
            if dcost > 0.0 {
                // h . z < 0: a candidate certificate.
                let hz = -dcost;
                let mut cres = 0.0f64;
                for j in 0..n {
                    let v: f64 = (0..rows).map(|i| g[i * n + j] * self.z[i]).sum();
                    cres = cres.max(v.abs());
                }
                if cres <= IPM_CERT_TRY * hz.abs() && self.certify(g, h) {
                    return (ReducedValue::Infeasible, it);
                }
            }
            if !self.nt_scaling() || !self.factor(g) {
                return (self.stalled(g, h, mag, Fallback::SingularBasis), it);
            }
            let mu = gap / deg;
            // Affine (predictor) direction.
            for j in 0..n {
                self.bx[j] = -self.rx[j];
            }
            for i in 0..rows {
                self.bz[i] = -self.rz[i];
                self.q[i] = -self.lam[i];
            }
            self.newton();
            self.dsa.copy_from_slice(&self.dst);
            self.dza.copy_from_slice(&self.dzt);
            let a_aff = self
                .max_step(&self.s, &self.ds)
                .min(self.max_step(&self.z, &self.dz))
                .min(1.0);
            let mut gap_aff = 0.0;
            for i in 0..rows {
                gap_aff += (self.s[i] + a_aff * self.ds[i]) * (self.z[i] + a_aff * self.dz[i]);
            }
            let sigma = (gap_aff / gap).clamp(0.0, 1.0).powi(3);
            // Combined direction: bs = -lam o lam - dsa o dza + sigma mu e.
            for i in 0..nl {
                self.bs[i] = -self.lam[i] * self.lam[i] - self.dsa[i] * self.dza[i] + sigma * mu;
            }
            for c in 0..nc {
                let o = nl + 3 * c;
                let (l, a, b) = (
                    &self.lam[o..o + 3],
                    &self.dsa[o..o + 3],
                    &self.dza[o..o + 3],
                );
                let ll0 = l[0] * l[0] + l[1] * l[1] + l[2] * l[2];
                let ab0 = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
                let v = [
                    -ll0 - ab0 + sigma * mu,
                    -2.0 * l[0] * l[1] - (a[0] * b[1] + b[0] * a[1]),
                    -2.0 * l[0] * l[2] - (a[0] * b[2] + b[0] * a[2]),
                ];
                self.bs[o..o + 3].copy_from_slice(&v);
            }
            self.lam_div();
            self.newton();
            let a = (IPM_STEP
                * self
                    .max_step(&self.s, &self.ds)
                    .min(self.max_step(&self.z, &self.dz)))
            .min(1.0);
            for j in 0..n {
                self.x[j] += a * self.dx[j];
            }
            for i in 0..rows {
                self.s[i] += a * self.ds[i];
                self.z[i] += a * self.dz[i];
            }
        }
        (
            self.stalled(g, h, mag, Fallback::AmbiguousInfeasibility),
            IPM_MAX_ITER,
        )
    }

    /// Active-set polish: from the interior-point iterate, guesses the
    /// active torque rows, the cones at their apex (`s_c = 0`) and on their
    /// boundary (`s_c0 = |s_c1| > 0`), then solves the KKT conditions of
    /// that structure by Newton's method in full precision, and accepts the
    /// point only if it is verifiably optimal (primal feasible, multipliers
    /// dual feasible, stationarity at rounding level). `None` otherwise.
    fn polish(&mut self, g: &[f64], h: &[f64], mag: &[f64]) -> Option<f64> {
        let (n, nl, nc) = (self.n, self.nl, self.nc);
        let sscale = mag.iter().fold(f64::MIN_POSITIVE, |a, x| a.max(*x));
        let zscale = self.z.iter().fold(f64::MIN_POSITIVE, |a, x| a.max(x.abs()));
        self.eq.clear();
        self.bnd.clear();
        for i in 0..nl {
            if self.s[i] / sscale < self.z[i] / zscale {
                self.eq.push(i);
            }
        }
        for c in 0..nc {
            let o = nl + 3 * c;
            // s ~ 0: apex; z ~ 0: inactive; else both on the boundary.
            if self.s[o] <= POLISH_APEX * sscale {
                self.eq.extend([o, o + 1, o + 2]);
            } else if self.z[o] > POLISH_APEX * zscale {
                self.bnd.push(c);
            }
        }
        let (ne, nb) = (self.eq.len(), self.bnd.len());
        let nk = n + ne + nb;
        if nk > self.kkt_cap {
            return None;
        }
        self.pu[..n].copy_from_slice(&self.x);
        for (q, &r) in self.eq.iter().enumerate() {
            self.pm[q] = self.z[r];
        }
        for (q, &c) in self.bnd.iter().enumerate() {
            self.pm[ne + q] = self.z[nl + 3 * c];
        }
        let mut fnorm_prev = f64::INFINITY;
        for _it in 0..POLISH_ITER {
            // Residual F and Jacobian K.
            self.kkt[..nk * nk].fill(0.0);
            self.pf[..nk].fill(0.0);
            self.pf[n - 1] = 1.0;
            for (q, &r) in self.eq.iter().enumerate() {
                let y = self.pm[q];
                let mut v = -h[r];
                for j in 0..n {
                    let gj = g[r * n + j];
                    v += gj * self.pu[j];
                    self.pf[j] += y * gj;
                    self.kkt[j * nk + n + q] = gj;
                    self.kkt[(n + q) * nk + j] = gj;
                }
                self.pf[n + q] = v;
            }
            for (q, &c) in self.bnd.iter().enumerate() {
                let o = nl + 3 * c;
                let mut sv = [0.0; 3];
                for a in 0..3 {
                    sv[a] = h[o + a] - (0..n).map(|j| g[(o + a) * n + j] * self.pu[j]).sum::<f64>();
                }
                let r = sv[1].hypot(sv[2]);
                if r.is_nan() || r <= 0.0 || sv[0] <= 0.0 {
                    return None;
                }
                let nn = [sv[1] / r, sv[2] / r];
                let gam = self.pm[ne + q];
                self.pf[n + ne + q] = r - sv[0];
                // grad phi = G_c^T (1, -n); Hessian G1^T (I - n n^T) G1 / r.
                for j in 0..n {
                    let gr = g[o * n + j] - nn[0] * g[(o + 1) * n + j] - nn[1] * g[(o + 2) * n + j];
                    self.pf[j] += gam * gr;
                    self.kkt[j * nk + n + ne + q] = gr;
                    self.kkt[(n + ne + q) * nk + j] = gr;
                }
                // (I - n n^T) = t t^T with t = (-n1, n0).
                for j in 0..n {
                    let tj = (-nn[1] * g[(o + 1) * n + j] + nn[0] * g[(o + 2) * n + j]) / r;
                    for p in 0..n {
                        let tp = -nn[1] * g[(o + 1) * n + p] + nn[0] * g[(o + 2) * n + p];
                        self.kkt[j * nk + p] += gam * tj * tp;
                    }
                }
            }
            let fnorm = self.pf[..nk].iter().fold(0.0f64, |a, x| a.max(x.abs()));
            if !fnorm.is_finite() {
                return None;
            }
            if fnorm >= fnorm_prev * 0.5 && fnorm <= 1e-13 * (1.0 + sscale) {
                break;
            }
            fnorm_prev = fnorm;
            // Static regularisation (quasi-definite; fixed points are
            // still exactly the KKT points): the optimal z of a min-max
            // program is often not unique (flat directions).
            let kmax = self.kkt[..nk * nk]
                .iter()
                .fold(0.0f64, |a, x| a.max(x.abs()));
            for i in 0..nk {
                self.kkt[i * nk + i] += if i < n { POLISH_REG } else { -POLISH_REG } * kmax;
            }
            if !lu_factor(nk, &mut self.kkt[..nk * nk], &mut self.ppiv[..nk]) {
                return None;
            }
            for i in 0..nk {
                self.pd[i] = -self.pf[i];
            }
            lu_solve(
                nk,
                &self.kkt[..nk * nk],
                &self.ppiv[..nk],
                &mut self.pd[..nk],
                &mut self.ptmp[..nk],
            );
            for j in 0..n {
                self.pu[j] += self.pd[j];
            }
            for q in 0..ne + nb {
                self.pm[q] += self.pd[n + q];
            }
        }
        self.polish_verify(g, h, mag)
    }

    /// Checks the polished point: KKT conditions at rounding level.
    fn polish_verify(&self, g: &[f64], h: &[f64], mag: &[f64]) -> Option<f64> {
        let (n, nl, nc) = (self.n, self.nl, self.nc);
        let (ne, nb) = (self.eq.len(), self.bnd.len());
        let u = &self.pu[..n];
        let data = mag.iter().fold(f64::MIN_POSITIVE, |a, x| a.max(*x));
        // Primal: every row / cone, with the solution's own rounding scale.
        let mut terms = 0.0f64;
        for i in 0..self.rows {
            let t: f64 = (0..n).map(|j| (g[i * n + j] * u[j]).abs()).sum();
            terms = terms.max(t);
        }
        if !terms.is_finite() || terms > HUGE_SOLUTION * data {
            return None;
        }
        let row = |i: usize| {
            let mut v = h[i];
            let mut sc = mag[i];
            for j in 0..n {
                let p = g[i * n + j] * u[j];
                v -= p;
                sc += p.abs();
            }
            (v, sc)
        };
        for i in 0..nl {
            let (v, sc) = row(i);
            if v < -POLISH_FEAS * sc {
                return None;
            }
        }
        for c in 0..nc {
            let o = nl + 3 * c;
            let ((s0, m0), (s1, m1), (s2, m2)) = (row(o), row(o + 1), row(o + 2));
            if s0 - s1.hypot(s2) < -POLISH_FEAS * (m0 + m1 + m2) {
                return None;
            }
        }
        // Dual: multipliers in their cones; stationarity.
        let ymax = self.pm[..ne + nb]
            .iter()
            .fold(f64::MIN_POSITIVE, |a, x| a.max(x.abs()));
        let mut q = 0;
        while q < ne {
            let r = self.eq[q];
            if r < nl {
                if self.pm[q] < -POLISH_DUAL * ymax {
                    return None;
                }
                q += 1;
            } else {
                let (y0, y1, y2) = (self.pm[q], self.pm[q + 1], self.pm[q + 2]);
                if y0 - y1.hypot(y2) < -POLISH_DUAL * ymax {
                    return None;
                }
                q += 3;
            }
        }
        for q in 0..nb {
            if self.pm[ne + q] < -POLISH_DUAL * ymax {
                return None;
            }
        }
        // Stationarity residual (recomputed) against its scale.
        let mut st = [0.0f64; 16];
        let mut sc = [0.0f64; 16];
        if n > 16 {
            return None;
        }
        st[n - 1] = 1.0;
        sc[n - 1] = 1.0;
        for (q, &r) in self.eq.iter().enumerate() {
            for j in 0..n {
                let p = self.pm[q] * g[r * n + j];
                st[j] += p;
                sc[j] += p.abs();
            }
        }
        for (q, &c) in self.bnd.iter().enumerate() {
            let o = nl + 3 * c;
            let (s1, s2) = (row(o + 1).0, row(o + 2).0);
            let r = s1.hypot(s2);
            let (n0, n1) = (s1 / r, s2 / r);
            for j in 0..n {
                let gr = g[o * n + j] - n0 * g[(o + 1) * n + j] - n1 * g[(o + 2) * n + j];
                let p = self.pm[ne + q] * gr;
                st[j] += p;
                sc[j] += p.abs();
            }
        }
        for j in 0..n {
            if st[j].abs() > POLISH_STAT * sc[j] {
                return None;
            }
        }
        // Boundary cones on their boundary; equalities met.
        for &c in &self.bnd {
            let o = nl + 3 * c;
            let ((s0, m0), (s1, m1), (s2, m2)) = (row(o), row(o + 1), row(o + 2));
            if (s0 - s1.hypot(s2)).abs() > POLISH_FEAS * (m0 + m1 + m2) {
                return None;
            }
        }
        for &r in &self.eq {
            let (v, sc) = row(r);
            if v.abs() > POLISH_FEAS * sc {
                return None;
            }
        }
        let mut t = 0.0f64;
        for i in 0..nl {
            let v: f64 = -h[i] + (0..n - 1).map(|j| g[i * n + j] * u[j]).sum::<f64>();
            t = t.max(v.abs());
        }
        Some(t)
    }

    /// No convergence: infeasible if the dual iterate is a verified
    /// certificate, else `why` (clarabel decides).
    fn stalled(&mut self, g: &[f64], h: &[f64], mag: &[f64], why: Fallback) -> ReducedValue {
        if self.rel <= IPM_POLISH_STALL && self.rel > IPM_POLISH_AT {
            if let Some(t) = self.polish(g, h, mag) {
                self.x.copy_from_slice(&self.pu[..self.n]);
                return ReducedValue::Optimal(t);
            }
        }
        let hz: f64 = h.iter().zip(&self.z).map(|(a, b)| a * b).sum();
        if hz < 0.0 && self.certify(g, h) {
            ReducedValue::Infeasible
        } else {
            ReducedValue::Fallback(why)
        }
    }

    /// The converged primal point's value: `t` recomputed from `z` as the
    /// largest torque row (declines solutions "at infinity").
    fn optimal(&self, g: &[f64], h: &[f64], mag: &[f64]) -> ReducedValue {
        let n = self.n;
        let data = mag.iter().fold(f64::MIN_POSITIVE, |a, x| a.max(*x));
        let mut terms = 0.0f64;
        for i in 0..self.rows {
            let t: f64 = (0..n).map(|j| (g[i * n + j] * self.x[j]).abs()).sum();
            terms = terms.max(t);
        }
        if !terms.is_finite() || self.x.iter().any(|x| !x.is_finite()) {
            return ReducedValue::Fallback(Fallback::SingularBasis);
        }
        if terms > HUGE_SOLUTION * data {
            return ReducedValue::Fallback(Fallback::HugeSolution);
        }
        // Torque rows i: (T_i, -1) u <= -tau_p,i, i.e. tau_i = -h_i + T_i z.
        let mut t = 0.0f64;
        for i in 0..self.nl {
            let v: f64 = -h[i] + (0..n - 1).map(|j| g[i * n + j] * self.x[j]).sum::<f64>();
            t = t.max(v.abs());
        }
        ReducedValue::Optimal(t)
    }
}

/// `mag[i] += sum_j a_abs[i, j] |x_j|`.
#[inline]
fn abs_acc(a_abs: &[f64], c: usize, x: &[f64], mag: &mut [f64]) {
    for (i, g) in mag.iter_mut().enumerate() {
        let row = &a_abs[i * c..i * c + c];
        let mut s = 0.0;
        for (aij, xj) in row.iter().zip(x) {
            s += aij * xj.abs();
        }
        *g += s;
    }
}

/// Equality residual classification: `None` = feasible.
fn classify(res: &[f64], mag: &[f64]) -> Option<ReducedValue> {
    let mut amb = false;
    for (r, g) in res.iter().zip(mag) {
        let r = r.abs();
        if r > EQ_INFEAS * g && r > 0.0 {
            return Some(ReducedValue::Infeasible);
        }
        if r > EQ_FEAS * g {
            amb = true;
        }
    }
    amb.then_some(ReducedValue::Fallback(Fallback::AmbiguousEquality))
}

/// A dual-feasible starting basis (`A_B^T y = -e_t`, `y >= 0`, `A_B`
/// well-conditioned), depending on `A` only: the torque pair `(i+, i-)` of
/// the joint with the largest row of `T` (`y = 1/2` each; or `i+` alone with
/// `y = 1` if `T = 0`), completed greedily (pivoted Gram-Schmidt, ties by
/// index) with rows of `y = 0`.
fn initial_basis(a: &[f64], rows: usize, n: usize, m: usize) -> Option<Vec<usize>> {
    let k = n - 1;
    let tnorm = |i: usize| (0..k).map(|j| a[i * n + j].powi(2)).sum::<f64>().sqrt();
    let mut best = 0;
    for i in 1..m {
        if tnorm(i) > tnorm(best) {
            best = i;
        }
    }
    let tmax = (0..rows).map(&tnorm).fold(0.0f64, f64::max);
    let mut basis = vec![best];
    if k > 0 && tnorm(best) > 1e-9 * tmax.max(f64::MIN_POSITIVE) {
        basis.push(m + best);
    }
    // Orthonormal basis of the chosen rows.
    let mut q: Vec<Vec<f64>> = Vec::new();
    let push = |v: &[f64], q: &mut Vec<Vec<f64>>| -> f64 {
        let mut w = v.to_vec();
        for qq in q.iter() {
            let d: f64 = w.iter().zip(qq).map(|(x, y)| x * y).sum();
            for (x, y) in w.iter_mut().zip(qq) {
                *x -= d * y;
            }
        }
        let nw = w.iter().map(|x| x * x).sum::<f64>().sqrt();
        let nv = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        if nw > 0.0 {
            for x in &mut w {
                *x /= nw;
            }
        }
        q.push(w);
        if nv > 0.0 {
            nw / nv
        } else {
            0.0
        }
    };
    for &i in &basis.clone() {
        if push(&a[i * n..i * n + n], &mut q) < 1e-9 {
            return None;
        }
    }
    while basis.len() < n {
        let mut pick = None;
        let mut pick_val = 0.0;
        for i in 0..rows {
            if basis.contains(&i) {
                continue;
            }
            let v = &a[i * n..i * n + n];
            let nv = v.iter().map(|x| x * x).sum::<f64>().sqrt();
            if nv == 0.0 {
                continue;
            }
            let mut w = v.to_vec();
            for qq in &q {
                let d: f64 = w.iter().zip(qq).map(|(x, y)| x * y).sum();
                for (x, y) in w.iter_mut().zip(qq) {
                    *x -= d * y;
                }
            }
            let rel = w.iter().map(|x| x * x).sum::<f64>().sqrt() / nv;
            if rel > pick_val {
                pick_val = rel;
                pick = Some(i);
            }
        }
        let i = pick?;
        if pick_val < 1e-6 {
            return None;
        }
        push(&a[i * n..i * n + n], &mut q);
        basis.push(i);
    }
    Some(basis)
}

/// In-place LU with partial pivoting of the row-major `n x n` matrix `a`
/// (`P A = L U`, unit lower `L`); `piv[r]` = original row now at `r`.
/// Returns `false` if a pivot is (numerically) zero.
fn lu_factor(n: usize, a: &mut [f64], piv: &mut [usize]) -> bool {
    for (r, p) in piv.iter_mut().enumerate() {
        *p = r;
    }
    let scale = a.iter().fold(0.0f64, |s, x| s.max(x.abs()));
    for c in 0..n {
        let mut p = c;
        let mut pv = a[c * n + c].abs();
        for r in c + 1..n {
            let v = a[r * n + c].abs();
            if v > pv {
                pv = v;
                p = r;
            }
        }
        if pv <= 1e-14 * scale || pv == 0.0 {
            return false;
        }
        if p != c {
            for j in 0..n {
                a.swap(c * n + j, p * n + j);
            }
            piv.swap(c, p);
        }
        let d = a[c * n + c];
        for r in c + 1..n {
            let f = a[r * n + c] / d;
            a[r * n + c] = f;
            if f != 0.0 {
                for j in c + 1..n {
                    a[r * n + j] -= f * a[c * n + j];
                }
            }
        }
    }
    true
}

/// Solves `A x = b` in place (`x` holds `b` on entry).
fn lu_solve(n: usize, lu: &[f64], piv: &[usize], x: &mut [f64], tmp: &mut [f64]) {
    for r in 0..n {
        tmp[r] = x[piv[r]];
    }
    for r in 0..n {
        let mut s = tmp[r];
        for j in 0..r {
            s -= lu[r * n + j] * tmp[j];
        }
        tmp[r] = s;
    }
    for r in (0..n).rev() {
        let mut s = tmp[r];
        for j in r + 1..n {
            s -= lu[r * n + j] * tmp[j];
        }
        tmp[r] = s / lu[r * n + r];
    }
    x[..n].copy_from_slice(&tmp[..n]);
}

/// Solves `A^T x = c` in place (`x` holds `c` on entry).
fn lu_solve_t(n: usize, lu: &[f64], piv: &[usize], x: &mut [f64], tmp: &mut [f64]) {
    // A^T = U^T L^T P: U^T v = c, L^T w = v, x = P^T w.
    for r in 0..n {
        let mut s = x[r];
        for j in 0..r {
            s -= lu[j * n + r] * tmp[j];
        }
        tmp[r] = s / lu[r * n + r];
    }
    for r in (0..n).rev() {
        let mut s = tmp[r];
        for j in r + 1..n {
            s -= lu[j * n + r] * tmp[j];
        }
        tmp[r] = s;
    }
    for r in 0..n {
        x[piv[r]] = tmp[r];
    }
}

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::{random_planar_grasp, random_spatial_instance, SplitMix64};
    use crate::{solve_tight_value, PyramidPlacement, Sub2Backend, Sub2Solver, Sub2Value};
    use std::f64::consts::PI;

    type Case = (Sub2Instance, Vec<(DVec, DVec, DVec)>);

    /// A random grasp with `nv` random vertices: planar (one or two contacts
    /// per finger, random friction, occasionally a stretched or nearly
    /// stretched finger, occasionally a single contact) or spatial pyramid.
    fn random_case(rng: &mut SplitMix64, nv: usize) -> Case {
        let kind = rng.uniform();
        if kind < 0.15 {
            let placement = if rng.uniform() < 0.5 {
                PyramidPlacement::Inscribed
            } else {
                PyramidPlacement::Circumscribed
            };
            let edges = 3 + (rng.next_u64() % 8) as usize;
            let (mut inst, ..) =
                random_spatial_instance(rng, ConeKind::Pyramid { edges, placement });
            inst.mu.iter_mut().for_each(|m| *m = rng.range(0.2, 1.0));
            let verts = (0..nv)
                .map(|_| {
                    let r_dd = DVec::from_fn(6, |_, _| rng.range(-0.5, 0.5));
                    let mut w_d = DVec::from_fn(6, |i, _| {
                        if i < 3 {
                            rng.range(-1.5, 1.5)
                        } else {
                            rng.range(-0.03, 0.03)
                        }
                    });
                    w_d[2] += 4.0;
                    let g_r = DVec::from_fn(inst.n_joints(), |_, _| rng.range(-0.02, 0.02));
                    (r_dd, w_d, g_r)
                })
                .collect();
            return (inst, verts);
        }
        let cpf = if rng.uniform() < 0.7 { 1 } else { 2 };
        let mut g = random_planar_grasp(rng, cpf);
        g.mu = rng.range(0.1, 0.9);
        let sing = rng.uniform();
        if sing < 0.03 {
            g.q[0][1] = 0.0; // stretched: J rank-deficient
        } else if sing < 0.05 {
            g.q[0][1] = 1e-9; // nearly stretched: ill-conditioned
        } else if sing < 0.07 {
            g.q[1][1] = PI; // folded back
        }
        let mut inst = g.instance();
        if cpf == 1 && rng.uniform() < 0.05 {
            // Tip of finger 1 only (G of rank 2: wrench residual path).
            inst.j = inst.j.rows(2, 2).into_owned();
            inst.j.columns_mut(0, 2).fill(0.0);
            inst.g = inst.g.columns(2, 2).into_owned();
            inst.normals.remove(0);
            inst.mu.remove(0);
            if let Some(fs) = &mut inst.fingers {
                fs.contact_finger.remove(0);
            }
        }
        let verts = (0..nv)
            .map(|_| {
                let mut r_dd = DVec::from_fn(3, |_, _| rng.range(-0.5, 0.5));
                if cpf == 2 && rng.uniform() < 0.8 {
                    r_dd.fill(0.0);
                }
                if rng.uniform() < 0.1 {
                    r_dd.fill(0.0);
                }
                let a = rng.range(0.0, 2.0 * PI);
                let mag = rng.range(0.0, 8.0);
                let w_d = DVec::from_vec(vec![mag * a.cos(), mag * a.sin(), rng.range(-0.1, 0.1)]);
                let gd = rng.range(0.0, 2.0 * PI);
                let g_r = g.gravity_torque([9.81 * gd.cos(), 9.81 * gd.sin()]);
                (r_dd, w_d, g_r)
            })
            .collect();
        (inst, verts)
    }

    /// A random spatial grasp with exact second-order friction cones and
    /// `nv` random vertices (random friction; feasible and infeasible).
    fn random_soc_case(rng: &mut SplitMix64, nv: usize) -> Case {
        let (mut inst, ..) = random_spatial_instance(rng, ConeKind::Exact);
        inst.mu.iter_mut().for_each(|m| *m = rng.range(0.1, 1.0));
        let verts = (0..nv)
            .map(|_| {
                let r_dd = DVec::from_fn(6, |_, _| rng.range(-0.5, 0.5));
                let mut w_d = DVec::from_fn(6, |i, _| {
                    if i < 3 {
                        rng.range(-2.0, 2.0)
                    } else {
                        rng.range(-0.04, 0.04)
                    }
                });
                w_d[2] += 4.0;
                let g_r = DVec::from_fn(inst.n_joints(), |_, _| rng.range(-0.02, 0.02));
                (r_dd, w_d, g_r)
            })
            .collect();
        (inst, verts)
    }

    /// Outcome of a differential run.
    #[derive(Debug, Default)]
    struct Diff {
        /// Reduced vs tuned clarabel, on the solves within `agree_tol` or
        /// agreeing on feasibility.
        rep: CheckReport,
        /// Solves outside `agree_tol` of the tuned clarabel but within
        /// `max(1e-9 |rho|, 1e-9)` of a 1e-12-tolerance clarabel solve.
        tight_ok: u64,
        /// Largest `|diff| / agree_tol` against tuned clarabel among those.
        tight_ok_worst_ratio: f64,
        /// Real disagreements (also outside the tight tolerance).
        disagreements: Vec<String>,
        /// Solves where clarabel failed (no comparison possible).
        clarabel_failures: u64,
        counters: crate::Sub2Counters,
    }

    /// Runs `n_grasps` random grasps (4 vertices each) through both solvers.
    fn differential(seed: u64, n_grasps: usize) -> Diff {
        differential_with(seed, n_grasps, random_case)
    }

    /// Like [`differential`] with another case generator.
    fn differential_with(
        seed: u64,
        n_grasps: usize,
        gen: fn(&mut SplitMix64, usize) -> Case,
    ) -> Diff {
        let mut rng = SplitMix64::new(seed);
        let mut clar = Sub2Solver::new();
        let mut red = Sub2Solver::with_backend(Sub2Backend::Reduced);
        let mut out = Diff::default();
        for _ in 0..n_grasps {
            let (inst, verts) = gen(&mut rng, 4);
            clar.set_grasp(&inst).unwrap();
            red.set_grasp(&inst).unwrap();
            for (r, w, g) in &verts {
                // Clarabel fails (InsufficientProgress) on a few nearly
                // stretched fingers, which the reduced solver declines too.
                let (Ok(v), Ok(c)) = (red.solve_value(r, w, g), clar.solve_value(r, w, g)) else {
                    out.clarabel_failures += 1;
                    continue;
                };
                let rv = match v {
                    Sub2Value::Optimal { rho, .. } => ReducedValue::Optimal(rho),
                    Sub2Value::Infeasible => ReducedValue::Infeasible,
                };
                let mut one = CheckReport::default();
                one.record(rv, c.rho());
                if one.agrees() {
                    out.rep.record(rv, c.rho());
                    continue;
                }
                // Outside the tolerance of the tuned (1e-8) clarabel: judge
                // against a 1e-12 clarabel solve instead.
                let t = solve_tight_value(&inst, r, w, g).unwrap();
                let ok = match (v.rho(), t) {
                    (Some(a), Some(b)) => (a - b).abs() <= tight_tol(b),
                    (None, None) => true,
                    _ => false,
                };
                if ok {
                    out.tight_ok += 1;
                    out.tight_ok_worst_ratio = out.tight_ok_worst_ratio.max(one.max_tol_ratio);
                } else {
                    out.disagreements.push(format!(
                        "{inst:?}\n{r} {w} {g}\nreduced {v:?} clarabel {c:?} tight {t:?}"
                    ));
                }
            }
        }
        out.counters = red.counters();
        out
    }

    fn check_diff(d: &Diff, n: u64) {
        eprintln!("{d:#?}");
        assert!(d.disagreements.is_empty(), "{:#?}", d.disagreements);
        assert!(d.rep.agrees(), "{:?}", d.rep);
        assert_eq!(d.rep.compared + d.tight_ok + d.clarabel_failures, n);
        assert!(d.clarabel_failures * 1000 < n, "{d:?}");
        assert!(
            d.rep.both_feasible > n / 2 && d.rep.both_infeasible > n / 20,
            "{:?}",
            d.rep
        );
        let c = d.counters;
        assert!(
            c.reduced_declined > 0 && c.reduced_solves > n * 9 / 10,
            "{c:?}"
        );
    }

    /// 100,000 solves (25,000 grasps x 4 vertices): planar one and two
    /// contacts per finger, stretched, folded and nearly stretched fingers,
    /// single contacts, spatial pyramids (3-10 facets, inscribed and
    /// circumscribed); feasible and infeasible. ~8 s in the dev profile,
    /// ~5 s with `cargo test --release -p graspsynth-search --lib
    /// differential_100k -- --nocapture` (which prints the statistics).
    #[test]
    fn differential_100k_solves() {
        check_diff(&differential(7, 25_000), 100_000);
    }

    /// 20,000 spatial solves with exact second-order cones (5,000 grasps x
    /// 4 vertices, random friction 0.1-1, feasible and infeasible) against
    /// clarabel: the interior-point path with its polish and certificates.
    /// ~2 s in the dev profile.
    #[test]
    fn differential_soc_20k_solves() {
        let d = differential_with(11, 5_000, random_soc_case);
        eprintln!("{d:#?}");
        let n = 20_000;
        assert!(d.disagreements.is_empty(), "{:#?}", d.disagreements);
        assert!(d.rep.agrees(), "{:?}", d.rep);
        assert_eq!(d.rep.compared + d.tight_ok + d.clarabel_failures, n);
        assert_eq!(d.clarabel_failures, 0);
        assert!(
            d.rep.both_feasible > n / 2 && d.rep.both_infeasible > n / 20,
            "{:?}",
            d.rep
        );
        let c = d.counters;
        assert_eq!(c.reduced_grasps, 5_000, "{c:?}");
        assert!(c.reduced_solves > n * 99 / 100, "{c:?}");
    }

    /// Accuracy against a 1e-12 clarabel solve: the reduced value is at
    /// least as close as the tuned clarabel's on the vast majority of
    /// feasible spatial SOC solves.
    #[test]
    fn soc_at_least_as_accurate_as_clarabel() {
        let mut rng = SplitMix64::new(23);
        let mut clar = Sub2Solver::new();
        let (mut n, mut closer, mut red_err, mut clar_err) = (0u32, 0u32, 0.0f64, 0.0f64);
        for _ in 0..400 {
            let (inst, verts) = random_soc_case(&mut rng, 4);
            let mut red = Reduced::new(&inst).unwrap();
            clar.set_grasp(&inst).unwrap();
            // Determinism: the same vertex gives bit-identical answers
            // whatever was solved before (and on a fresh reduction).
            let (r0, w0, g0) = &verts[0];
            let first = red.solve(r0.as_slice(), w0.as_slice(), g0.as_slice());
            for (r, w, g) in verts.iter().rev() {
                red.solve(r.as_slice(), w.as_slice(), g.as_slice());
            }
            let again = red.solve(r0.as_slice(), w0.as_slice(), g0.as_slice());
            let fresh =
                Reduced::new(&inst)
                    .unwrap()
                    .solve(r0.as_slice(), w0.as_slice(), g0.as_slice());
            assert_eq!(format!("{first:?}"), format!("{again:?}"));
            assert_eq!(format!("{first:?}"), format!("{fresh:?}"));
            if let (ReducedValue::Optimal(a), ReducedValue::Optimal(b)) = (first, again) {
                assert_eq!(a.to_bits(), b.to_bits());
            }
            for (r, w, g) in &verts {
                let ReducedValue::Optimal(a) = red.solve(r.as_slice(), w.as_slice(), g.as_slice())
                else {
                    continue;
                };
                let Some(c) = clar.solve_value(r, w, g).unwrap().rho() else {
                    continue;
                };
                let t = solve_tight_value(&inst, r, w, g).unwrap().unwrap();
                let (er, ec) = ((a - t).abs(), (c - t).abs());
                n += 1;
                closer += (er <= ec.max(1e-12 * t.abs())) as u32;
                red_err = red_err.max(er / t.abs().max(1e-9));
                clar_err = clar_err.max(ec / t.abs().max(1e-9));
            }
        }
        eprintln!(
            "{n} feasible: reduced at least as close to tight as clarabel in {closer}; largest relative error vs tight: reduced {red_err:e}, clarabel {clar_err:e}"
        );
        assert!(n > 1000);
        assert!(closer as f64 >= 0.95 * n as f64, "{closer} of {n}");
    }

    #[test]
    fn nt_scaling_is_consistent() {
        let mut ipm = Ipm::new(1, 2, 2);
        ipm.s.copy_from_slice(&[0.5, 2.0, 0.3, -1.1, 1.5, 1.4, 0.2]);
        ipm.z
            .copy_from_slice(&[3.0, 1.0, -0.9, 0.2, 0.7, -0.1, 0.65]);
        assert!(ipm.nt_scaling());
        let (mut a, mut b) = (vec![0.0; 7], vec![0.0; 7]);
        ipm.apply_w(&ipm.z, &mut a, false);
        ipm.apply_w(&ipm.s, &mut b, true);
        for i in 0..7 {
            assert!((a[i] - b[i]).abs() < 1e-14, "{a:?} {b:?}");
            assert!((a[i] - ipm.lam[i]).abs() < 1e-14);
        }
        let mut c = vec![0.0; 7];
        ipm.apply_w(&a, &mut c, true);
        for i in 0..7 {
            assert!((c[i] - ipm.z[i]).abs() < 1e-14);
        }
    }
}

#[cfg(test)]
mod factor_tests {
    use super::*;
    use crate::synth::{random_planar_grasp, random_spatial_instance, SplitMix64};

    #[test]
    fn jacobi_factor_is_accurate() {
        let mut rng = SplitMix64::new(5);
        for i in 0..50 {
            let a = if i % 2 == 0 {
                random_planar_grasp(&mut rng, 1 + i % 3 / 2).instance().g
            } else {
                random_spatial_instance(&mut rng, ConeKind::Exact).0.g
            };
            let f = factor(&a).unwrap();
            let r = a.nrows();
            assert!((&a * &f.pinv - DMat::identity(r, r)).amax() < 1e-13);
            assert!((&a * &f.null).amax() < 1e-14);
            assert_eq!(f.range.ncols() + f.null.ncols(), a.ncols());
            let v = f.null.transpose() * &f.null;
            assert!((v - DMat::identity(f.null.ncols(), f.null.ncols())).amax() < 1e-13);
        }
        // Exactly singular: a stretched finger's Jacobian.
        let j = DMat::from_row_slice(2, 2, &[-0.1, -0.05, 0.0, 0.0]);
        let f = factor(&j).unwrap();
        assert_eq!((f.range.ncols(), f.null.ncols()), (1, 1));
        // Ill-conditioned: refused.
        let j = DMat::from_row_slice(2, 2, &[-0.1, -0.05, 0.0, 1e-9]);
        assert!(factor(&j).is_none());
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
