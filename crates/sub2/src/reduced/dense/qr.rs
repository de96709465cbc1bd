//! Householder QR of a row-major `rows x n` matrix (`rows >= n`), in place:
//! the reflectors `v_j` below and on the diagonal, `R` strictly above it and
//! `R`'s diagonal in a separate array; and the application of `Q^T` to a
//! vector. Used by the IPM's Newton system (`W^-1 G`, `2 M + 3 L` rows,
//! `k + 1` columns).
//!
//! Reflector `j` is `H_j = I - beta_j v_j v_j^T`, `v_j = a_j - alpha_j e_j`
//! with `alpha_j = -sign(a_jj) |a_j|` (no cancellation), so
//! `Q^T = H_{n-1} ... H_0` and `R_jj = alpha_j`.

/// Most columns of the IPM's `W^-1 G` (`k + 1`; 7 for three 4-joint
/// fingers); wider matrices take the column-by-column path.
const MAX_N: usize = 16;

/// Factors `a` in place; `rdiag` and `hbeta` (length `n`) receive `R`'s
/// diagonal and the reflector factors. `false` if a column is (numerically)
/// zero or non-finite.
///
/// The dot products of reflector `j` with the columns to its right are
/// accumulated side by side in one pass over the rows (each still summed
/// over the rows in increasing order from `-0.0`, as `Iterator::sum`
/// does), and the columns updated row by row: the same floating-point
/// operations in the same order per entry as the textbook column-by-column
/// loops (kept in the tests as the reference, bit for bit), with
/// independent accumulators the processor can overlap.
pub(crate) fn householder_qr(
    rows: usize,
    n: usize,
    a: &mut [f64],
    rdiag: &mut [f64],
    hbeta: &mut [f64],
) -> bool {
    let a = &mut a[..rows * n];
    let scale = a.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let mut d = [0.0f64; MAX_N];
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
        if n <= MAX_N {
            let d = &mut d[j + 1..n];
            d.fill(-0.0);
            for r in a[j * n..].chunks_exact(n) {
                let x = r[j];
                for (dp, &y) in d.iter_mut().zip(&r[j + 1..]) {
                    *dp += x * y;
                }
            }
            for dp in d.iter_mut() {
                *dp *= beta;
            }
            for r in a[j * n..].chunks_exact_mut(n) {
                let x = r[j];
                for (y, &f) in r[j + 1..].iter_mut().zip(d.iter()) {
                    *y -= f * x;
                }
            }
        } else {
            for p in j + 1..n {
                let dp: f64 = a[j * n..].chunks_exact(n).map(|r| r[j] * r[p]).sum();
                let f = beta * dp;
                for r in a[j * n..].chunks_exact_mut(n) {
                    r[p] -= f * r[j];
                }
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

    /// The column-by-column loops `householder_qr` was written as (before
    /// issue 12, session 4): the reference of its bits.
    fn householder_qr_reference(
        rows: usize,
        n: usize,
        a: &mut [f64],
        rdiag: &mut [f64],
        hbeta: &mut [f64],
    ) -> bool {
        let a = &mut a[..rows * n];
        let scale = a.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        for j in 0..n {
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

    #[test]
    fn factor_is_bit_identical_to_the_column_by_column_loops() {
        // Random matrices of the IPM's shapes and others (entries spread
        // over many magnitudes, exact zeros and negative zeros among them),
        // and the wide path (n > MAX_N).
        let mut s = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            s >> 11
        };
        let mut checked = 0;
        for (rows, n) in [
            (27, 4),
            (33, 7),
            (24, 3),
            (9, 9),
            (40, 12),
            (20, 17),
            (5, 1),
        ] {
            for _ in 0..200 {
                let a0: Vec<f64> = (0..rows * n)
                    .map(|_| match next() % 10 {
                        0 => 0.0,
                        1 => -0.0,
                        k => {
                            let u = (next() as f64 / (1u64 << 53) as f64) * 2.0 - 1.0;
                            u * 10f64.powi(k as i32 - 6)
                        }
                    })
                    .collect();
                let (mut a, mut b) = (a0.clone(), a0.clone());
                let (mut rd, mut hb) = (vec![0.0; n], vec![0.0; n]);
                let (mut rd2, mut hb2) = (vec![0.0; n], vec![0.0; n]);
                let ok = householder_qr(rows, n, &mut a, &mut rd, &mut hb);
                let ok2 = householder_qr_reference(rows, n, &mut b, &mut rd2, &mut hb2);
                assert_eq!(ok, ok2);
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&a), bits(&b), "{rows} x {n}");
                assert_eq!(bits(&rd), bits(&rd2));
                assert_eq!(bits(&hb), bits(&hb2));
                checked += usize::from(ok);
            }
        }
        assert!(checked > 1000, "{checked}");
    }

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
