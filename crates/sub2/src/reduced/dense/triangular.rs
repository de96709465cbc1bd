//! Forward and back substitution on row-major `n x n` triangular matrices,
//! in place on the right-hand side, with or without transposition. The
//! diagonal is unit, stored, or given separately ([`Diag`]), which covers
//! the factors of LU (unit `L`, stored `U`) and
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

/// Entry `(i, p)` of `a` (`TRANS = false`) or of `a^T` (row-major `n x n`).
#[inline(always)]
fn at<const TRANS: bool>(a: &[f64], n: usize, i: usize, p: usize) -> f64 {
    if TRANS {
        a[p * n + i]
    } else {
        a[i * n + p]
    }
}

/// Forward substitution with the lower triangle of `a` (or of `a^T`), in
/// place.
#[inline]
fn forward<const TRANS: bool>(n: usize, a: &[f64], diag: Diag, x: &mut [f64]) {
    for i in 0..n {
        let mut v = x[i];
        for p in 0..i {
            v -= at::<TRANS>(a, n, i, p) * x[p];
        }
        x[i] = diag.apply(a, n, i, v);
    }
}

/// Back substitution with the upper triangle of `a` (or of `a^T`), in
/// place.
#[inline]
fn backward<const TRANS: bool>(n: usize, a: &[f64], diag: Diag, x: &mut [f64]) {
    for i in (0..n).rev() {
        let mut v = x[i];
        for p in i + 1..n {
            v -= at::<TRANS>(a, n, i, p) * x[p];
        }
        x[i] = diag.apply(a, n, i, v);
    }
}

/// Which triangle of `a` is solved with, and whether transposed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Tri {
    /// `L x = b`, `L` = the lower triangle of `a`.
    Lower,
    /// `L^T x = b`.
    LowerT,
    /// `U x = b`, `U` = the upper triangle of `a`.
    Upper,
    /// `U^T x = b`.
    UpperT,
}

/// Solves `T x = b` in place (`x` holds `b`), `T` the triangle `tri` of
/// the row-major `n x n` matrix `a` with diagonal `diag`.
#[inline]
pub(crate) fn solve(n: usize, a: &[f64], tri: Tri, diag: Diag, x: &mut [f64]) {
    match tri {
        Tri::Lower => forward::<false>(n, a, diag, x),
        Tri::LowerT => backward::<true>(n, a, diag, x),
        Tri::Upper => backward::<false>(n, a, diag, x),
        Tri::UpperT => forward::<true>(n, a, diag, x),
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
                    let tri = match (lower, trans) {
                        (true, false) => Tri::Lower,
                        (true, true) => Tri::LowerT,
                        (false, false) => Tri::Upper,
                        (false, true) => Tri::UpperT,
                    };
                    solve(n, &a, tri, d, &mut b);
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
        solve(n, &a, Tri::Upper, Diag::Given(&dg), &mut b);
        for i in 0..n {
            assert!((b[i] - x0[i]).abs() < 1e-14, "{b:?}");
        }
    }
}
