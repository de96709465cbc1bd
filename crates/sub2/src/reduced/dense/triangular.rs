//! Forward and back substitution on row-major `n x n` triangular matrices,
//! in place on the right-hand side, with or without transposition. The
//! diagonal is unit, stored, or given separately ([`Diag`]), which covers
//! the factors of LU (unit `L`, stored `U`), Cholesky (stored `L`) and
//! Householder QR (`R` with its diagonal kept apart from the reflectors).
//!
//! Only the triangle that is solved with is read; the other may hold
//! anything (the factorisations keep both factors in one array).

/// Where the diagonal of a triangular factor is.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Diag<'a> {
    /// Unit diagonal (not stored, not divided by).
    Unit,
    /// The matrix's own diagonal `a[i n + i]`.
    Stored,
    /// A separate diagonal.
    Given(&'a [f64]),
}

impl Diag<'_> {
    #[inline]
    fn apply(self, a: &[f64], n: usize, i: usize, v: f64) -> f64 {
        match self {
            Diag::Unit => v,
            Diag::Stored => v / a[i * n + i],
            Diag::Given(d) => v / d[i],
        }
    }
}

/// Solves `L x = b` in place (`x` holds `b`), `L` = the lower triangle of
/// `a`.
#[inline]
pub(crate) fn solve_lower(n: usize, a: &[f64], diag: Diag, x: &mut [f64]) {
    for i in 0..n {
        let mut v = x[i];
        for p in 0..i {
            v -= a[i * n + p] * x[p];
        }
        x[i] = diag.apply(a, n, i, v);
    }
}

/// Solves `L^T x = b` in place, `L` = the lower triangle of `a`.
#[inline]
pub(crate) fn solve_lower_t(n: usize, a: &[f64], diag: Diag, x: &mut [f64]) {
    for i in (0..n).rev() {
        let mut v = x[i];
        for p in i + 1..n {
            v -= a[p * n + i] * x[p];
        }
        x[i] = diag.apply(a, n, i, v);
    }
}

/// Solves `U x = b` in place, `U` = the upper triangle of `a`.
#[inline]
pub(crate) fn solve_upper(n: usize, a: &[f64], diag: Diag, x: &mut [f64]) {
    for i in (0..n).rev() {
        let mut v = x[i];
        for p in i + 1..n {
            v -= a[i * n + p] * x[p];
        }
        x[i] = diag.apply(a, n, i, v);
    }
}

/// Solves `U^T x = b` in place, `U` = the upper triangle of `a`.
#[inline]
pub(crate) fn solve_upper_t(n: usize, a: &[f64], diag: Diag, x: &mut [f64]) {
    for i in 0..n {
        let mut v = x[i];
        for p in 0..i {
            v -= a[p * n + i] * x[p];
        }
        x[i] = diag.apply(a, n, i, v);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn substitutions_invert_their_products() {
        // a = [[2, 1, 3], [4, 5, 6], [7, 8, 9]] row-major; L / U are its
        // lower / upper triangles, with the stored or a unit diagonal.
        let a = [2.0, 1.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0];
        let n = 3;
        let tri = |lower: bool, unit: bool, i: usize, j: usize| -> f64 {
            if i == j {
                if unit {
                    1.0
                } else {
                    a[i * n + i]
                }
            } else if (lower && j < i) || (!lower && j > i) {
                a[i * n + j]
            } else {
                0.0
            }
        };
        let x0 = [0.5, -1.25, 2.0];
        for lower in [true, false] {
            for unit in [true, false] {
                for trans in [false, true] {
                    // b = T x0 (or T^T x0), then solve back.
                    let mut b = [0.0; 3];
                    for i in 0..n {
                        for j in 0..n {
                            let t = if trans {
                                tri(lower, unit, j, i)
                            } else {
                                tri(lower, unit, i, j)
                            };
                            b[i] += t * x0[j];
                        }
                    }
                    let d = if unit { Diag::Unit } else { Diag::Stored };
                    match (lower, trans) {
                        (true, false) => solve_lower(n, &a, d, &mut b),
                        (true, true) => solve_lower_t(n, &a, d, &mut b),
                        (false, false) => solve_upper(n, &a, d, &mut b),
                        (false, true) => solve_upper_t(n, &a, d, &mut b),
                    }
                    for i in 0..n {
                        assert!(
                            (b[i] - x0[i]).abs() < 1e-14,
                            "{lower} {unit} {trans}: {b:?}"
                        );
                    }
                }
            }
        }
        // A separate diagonal: diag(4, 2, 8) with the strict upper of a.
        let dg = [4.0, 2.0, 8.0];
        let mut b = [
            4.0 * x0[0] + x0[1] + 3.0 * x0[2],
            2.0 * x0[1] + 6.0 * x0[2],
            8.0 * x0[2],
        ];
        solve_upper(n, &a, Diag::Given(&dg), &mut b);
        for i in 0..n {
            assert!((b[i] - x0[i]).abs() < 1e-14, "{b:?}");
        }
    }
}
