//! Householder QR of a row-major `rows x n` matrix (`rows >= n`), in place:
//! the reflectors `v_j` below and on the diagonal, `R` strictly above it and
//! `R`'s diagonal in a separate array; and the application of `Q^T` to a
//! vector. Used by the IPM's Newton system (`W^-1 G`, `2 M + 3 L` rows,
//! `k + 1` columns).
//!
//! Reflector `j` is `H_j = I - beta_j v_j v_j^T`, `v_j = a_j - alpha_j e_j`
//! with `alpha_j = -sign(a_jj) |a_j|` (no cancellation), so
//! `Q^T = H_{n-1} ... H_0` and `R_jj = alpha_j`.

/// Factors `a` in place; `rdiag` and `hbeta` (length `n`) receive `R`'s
/// diagonal and the reflector factors. `false` if a column is (numerically)
/// zero or non-finite.
pub(crate) fn householder_qr(
    rows: usize,
    n: usize,
    a: &mut [f64],
    rdiag: &mut [f64],
    hbeta: &mut [f64],
) -> bool {
    let a = &mut a[..rows * n];
    let scale = a.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    for j in 0..n {
        // Rows j.. of the working matrix (each row-major, length n): the
        // sums below run over them in increasing i, as the textbook loops.
        let nrm = a[j * n..]
            .chunks_exact(n)
            .map(|r| r[j] * r[j])
            .sum::<f64>()
            .sqrt();
        let ajj = a[j * n + j];
        let alpha = if ajj > 0.0 { -nrm } else { nrm };
        if nrm.is_nan() || nrm <= 1e-300 * scale.max(1.0) || !nrm.is_finite() {
            return false;
        }
        a[j * n + j] = ajj - alpha;
        let vn2: f64 = a[j * n..].chunks_exact(n).map(|r| r[j].powi(2)).sum();
        let beta = if vn2 > 0.0 { 2.0 / vn2 } else { 0.0 };
        for p in j + 1..n {
            let d: f64 = a[j * n..].chunks_exact(n).map(|r| r[j] * r[p]).sum();
            let f = beta * d;
            for r in a[j * n..].chunks_exact_mut(n) {
                r[p] -= f * r[j];
            }
        }
        rdiag[j] = alpha;
        hbeta[j] = beta;
    }
    true
}

/// `x = Q^T x` in place (`x`: length `rows`), with the factor of
/// [`householder_qr`].
pub(crate) fn apply_qt(rows: usize, n: usize, qr: &[f64], hbeta: &[f64], x: &mut [f64]) {
    let qr = &qr[..rows * n];
    for j in 0..n {
        let rows_j = qr[j * n..].chunks_exact(n);
        let d: f64 = rows_j.clone().zip(&x[j..]).map(|(r, xi)| r[j] * xi).sum();
        let f = hbeta[j] * d;
        for (r, xi) in rows_j.zip(&mut x[j..]) {
            *xi -= f * r[j];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::triangular::{solve, Diag, Tri};
    use super::*;

    #[test]
    fn least_squares_through_qr_matches_normal_equations() {
        // 4 x 2: minimise |A x - b|; the normal equations A^T A x = A^T b
        // are solved by hand (2 x 2, Cramer).
        let a0 = [1.0, 2.0, -1.0, 0.5, 3.0, 1.0, 0.0, -2.0];
        let b = [1.0, -1.0, 2.0, 0.5];
        let (rows, n) = (4, 2);
        let (mut ata, mut atb) = ([0.0; 4], [0.0; 2]);
        for i in 0..rows {
            for j in 0..n {
                atb[j] += a0[i * n + j] * b[i];
                for p in 0..n {
                    ata[j * n + p] += a0[i * n + j] * a0[i * n + p];
                }
            }
        }
        let det = ata[0] * ata[3] - ata[1] * ata[2];
        let x_ne = [
            (ata[3] * atb[0] - ata[1] * atb[1]) / det,
            (ata[0] * atb[1] - ata[2] * atb[0]) / det,
        ];
        let mut a = a0;
        let (mut rd, mut hb) = ([0.0; 2], [0.0; 2]);
        assert!(householder_qr(rows, n, &mut a, &mut rd, &mut hb));
        let mut qtb = b;
        apply_qt(rows, n, &a, &hb, &mut qtb);
        let mut x = [qtb[0], qtb[1]];
        solve(n, &a, Tri::Upper, Diag::Given(&rd), &mut x);
        for j in 0..n {
            assert!((x[j] - x_ne[j]).abs() < 1e-13, "{x:?} vs {x_ne:?}");
        }
        // |R| on the diagonal = the column norms of the orthogonalised A.
        assert!((rd[0].abs() - (1.0f64 + 1.0 + 9.0 + 0.0).sqrt()).abs() < 1e-14);
        // A zero column is refused.
        let mut z = [1.0, 0.0, 2.0, 0.0, 3.0, 0.0, 4.0, 0.0];
        assert!(!householder_qr(rows, n, &mut z, &mut rd, &mut hb));
    }
}
