//! Cholesky factorisation `A = L L^T` of a row-major symmetric positive
//! definite `n x n` matrix, in place (the lower triangle becomes `L`), and
//! the solve with `A` through [`super::triangular`]. Used by the IPM's
//! infeasibility certificate (projection onto `S^T y = 0`).
//!
//! A pivot `<= 1e-15` times the largest diagonal entry (or NaN) reports
//! `false`: the matrix is not clearly positive definite.

use super::triangular::{solve, Diag, Tri};

/// In-place Cholesky of the row-major SPD `n x n` matrix (lower factor);
/// `false` if a pivot is not clearly positive.
pub(crate) fn cholesky(n: usize, a: &mut [f64]) -> bool {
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

/// Solves `L L^T x = b` in place (`x` holds `b`), `L` from [`cholesky`].
pub(crate) fn chol_solve(n: usize, l: &[f64], x: &mut [f64]) {
    solve(n, l, Tri::Lower, Diag::Stored, &mut x[..n]);
    solve(n, l, Tri::LowerT, Diag::Stored, &mut x[..n]);
}
