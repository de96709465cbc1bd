//! LU factorisation with partial pivoting of a row-major `n x n` matrix,
//! in place (`P A = L U`, unit lower `L` below the diagonal, `U` on and
//! above it), and the solves with `A` and `A^T` through
//! [`super::triangular`]. Used for the dual simplex basis (`n = k + 1`) and
//! the polish's KKT system.
//!
//! A pivot `<= 1e-14` times the largest entry of `A` counts as zero: the
//! factorisation then reports `false` (a numerically singular basis, which
//! the callers hand to clarabel) instead of returning a useless factor.

use super::triangular::{solve, Diag, Tri};

/// In-place LU with partial pivoting of the row-major `n x n` matrix `a`
/// (`P A = L U`, unit lower `L`); `piv[r]` = original row now at `r`.
/// Returns `false` if a pivot is (numerically) zero.
pub(crate) fn lu_factor(n: usize, a: &mut [f64], piv: &mut [usize]) -> bool {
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

/// Solves `A x = b` in place (`x` holds `b` on entry; `tmp`: `n` of work).
pub(crate) fn lu_solve(n: usize, lu: &[f64], piv: &[usize], x: &mut [f64], tmp: &mut [f64]) {
    for r in 0..n {
        tmp[r] = x[piv[r]];
    }
    solve(n, lu, Tri::Lower, Diag::Unit, &mut tmp[..n]);
    solve(n, lu, Tri::Upper, Diag::Stored, &mut tmp[..n]);
    x[..n].copy_from_slice(&tmp[..n]);
}

/// Solves `A^T x = c` in place (`x` holds `c` on entry; `tmp`: `n` of
/// work): `A^T = U^T L^T P`, so `U^T v = c`, `L^T w = v`, `x = P^T w`.
pub(crate) fn lu_solve_t(n: usize, lu: &[f64], piv: &[usize], x: &mut [f64], tmp: &mut [f64]) {
    tmp[..n].copy_from_slice(&x[..n]);
    solve(n, lu, Tri::UpperT, Diag::Stored, &mut tmp[..n]);
    solve(n, lu, Tri::LowerT, Diag::Unit, &mut tmp[..n]);
    for r in 0..n {
        x[piv[r]] = tmp[r];
    }
}
