//! The dual simplex of the linear-cone reduced program (planar contacts and
//! spatial pyramids), in `u = (z, t)` with rows `a_i . u <= b_i`.
//!
//! # Procedure
//!
//! The dual `min b.y, A^T y = -e_t, y >= 0` is always feasible and dual
//! feasibility of a basis does not depend on `b`, so one dual-feasible
//! basis is computed per grasp ([`initial_basis_in`]) and every vertex runs
//! phase 2 only from it. Entering row: most violated (relative to its
//! rounding scale), ties by index; after [`BLAND_AFTER`] iterations Bland's
//! rule (smallest violated index), which cannot cycle. Leaving row: minimum
//! ratio, ties by index. Each iteration refactors the `n x n` basis (LU with
//! partial pivoting, `dense/lu.rs`).
//!
//! # Why it is exact
//!
//! A basis that is both primal and dual feasible is optimal; the returned
//! `rho` is `t` of that basis, solved once more with the basis rows in
//! ascending order. A dual ray is an infeasibility certificate, accepted
//! only if the violation is clear ([`LP_INFEAS`]); ambiguous cases, a
//! singular basis, the iteration limit and solutions "at infinity"
//! ([`HUGE_SOLUTION`]) hand the vertex to clarabel.
//!
//! # What is deterministic
//!
//! No state is carried from one vertex to the next (every solve starts
//! from the grasp's starting basis), and the final basis is solved in a
//! canonical order: the answer is a pure function of (grasp, vertex),
//! bit-identical whichever thread or vertex order computes it.

use super::dense::lu::{lu_factor, lu_solve, lu_solve_t};
use super::{
    Fallback, Reduced, ReducedValue, BLAND_AFTER, HUGE_SOLUTION, LP_INFEAS, LP_TOL, MAX_ITER,
    PIVOT_REL,
};

impl Reduced {
    /// Factor the current basis into `lu`/`piv`; `false` if singular.
    fn factor_basis(&mut self) -> bool {
        let n = self.n;
        for (r, &row) in self.basis.iter().enumerate() {
            self.lu[r * n..r * n + n].copy_from_slice(&self.a[row * n..row * n + n]);
        }
        lu_factor(n, &mut self.lu, &mut self.piv)
    }

    pub(super) fn dual_simplex(&mut self) -> ReducedValue {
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

/// Gram-Schmidt step of [`initial_basis_in`]: orthonormalises `v` against
/// the `q.len() / v.len()` rows of `q` (in `w`), appends it to `q`, and
/// returns the relative norm left (`0` for a zero `v`).
fn push_orth(v: &[f64], q: &mut Vec<f64>, w: &mut Vec<f64>) -> f64 {
    let n = v.len();
    w.clear();
    w.extend_from_slice(v);
    for qq in q.chunks_exact(n) {
        let d: f64 = w.iter().zip(qq).map(|(x, y)| x * y).sum();
        for (x, y) in w.iter_mut().zip(qq) {
            *x -= d * y;
        }
    }
    let nw = w.iter().map(|x| x * x).sum::<f64>().sqrt();
    let nv = v.iter().map(|x| x * x).sum::<f64>().sqrt();
    if nw > 0.0 {
        for x in w.iter_mut() {
            *x /= nw;
        }
    }
    q.extend_from_slice(w);
    if nv > 0.0 {
        nw / nv
    } else {
        0.0
    }
}

/// A dual-feasible starting basis (`A_B^T y = -e_t`, `y >= 0`, `A_B`
/// well-conditioned), depending on `A` only: the torque pair `(i+, i-)` of
/// the joint with the largest row of `T` (`y = 1/2` each; or `i+` alone with
/// `y = 1` if `T = 0`), completed greedily (pivoted Gram-Schmidt, ties by
/// index) with rows of `y = 0`. Into `basis` (`false`: none), with `q`, `w`
/// as work storage (no allocation once the buffers have grown).
pub(super) fn initial_basis_in(
    a: &[f64],
    rows: usize,
    n: usize,
    m: usize,
    basis: &mut Vec<usize>,
    q: &mut Vec<f64>,
    w: &mut Vec<f64>,
) -> bool {
    let k = n - 1;
    let tnorm = |i: usize| (0..k).map(|j| a[i * n + j].powi(2)).sum::<f64>().sqrt();
    let mut best = 0;
    for i in 1..m {
        if tnorm(i) > tnorm(best) {
            best = i;
        }
    }
    let tmax = (0..rows).map(&tnorm).fold(0.0f64, f64::max);
    basis.clear();
    basis.push(best);
    if k > 0 && tnorm(best) > 1e-9 * tmax.max(f64::MIN_POSITIVE) {
        basis.push(m + best);
    }
    // Orthonormal basis of the chosen rows (row-major, n per row).
    q.clear();
    for b in 0..basis.len() {
        let i = basis[b];
        if push_orth(&a[i * n..i * n + n], q, w) < 1e-9 {
            return false;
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
            w.clear();
            w.extend_from_slice(v);
            for qq in q.chunks_exact(n) {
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
        let Some(i) = pick else {
            return false;
        };
        if pick_val < 1e-6 {
            return false;
        }
        push_orth(&a[i * n..i * n + n], q, w);
        basis.push(i);
    }
    true
}
