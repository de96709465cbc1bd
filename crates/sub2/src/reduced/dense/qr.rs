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
///
/// The operations are those of the textbook loops kept as
/// `tests::householder_qr_ref` (every sum over the rows in increasing `i`,
/// starting from the empty sum), bit for bit; only their grouping differs:
/// at step `j`, per block of up to [`BLOCK`] columns, one pass over the
/// rows accumulates the block's `v_j . a_p` side by side (independent sums
/// in registers instead of one latency-bound sum after another; the first
/// block's first is `|v_j|^2`), a second applies the reflector to the
/// block's columns `p > j`, summing the next column's squared norm as it
/// goes.
pub(crate) fn householder_qr(
    rows: usize,
    n: usize,
    a: &mut [f64],
    rdiag: &mut [f64],
    hbeta: &mut [f64],
) -> bool {
    let a = &mut a[..rows * n];
    let scale = max_abs(a);
    let zero = empty_sum();
    // Squared norm of column j over rows j.. (column 0 here, then each
    // step's second pass computes the next).
    let mut nrm2 = zero;
    for r in a.chunks_exact(n) {
        nrm2 += r[0] * r[0];
    }
    for j in 0..n {
        let Some(alpha) = reflect_pivot(a, n, j, nrm2.sqrt(), scale) else {
            return false;
        };
        let tail = &mut a[j * n..];
        let mut beta = 0.0;
        let mut p = j;
        while p < n {
            let w = (n - p).min(BLOCK);
            let args = (&mut *tail, n, j, p, zero, &mut beta, &mut nrm2);
            match w {
                1 => block::<1>(args),
                2 => block::<2>(args),
                3 => block::<3>(args),
                4 => block::<4>(args),
                5 => block::<5>(args),
                6 => block::<6>(args),
                7 => block::<7>(args),
                _ => block::<8>(args),
            }
            p += w;
        }
        rdiag[j] = alpha;
        hbeta[j] = beta;
    }
    true
}

/// The largest `|a_ij|`.
fn max_abs(a: &[f64]) -> f64 {
    a.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

/// Step `j`'s pivot from the norm `nrm` of column `j` (rows `j..`):
/// `alpha = -sign(a_jj) nrm`, with `a_jj -= alpha` (the reflector's first
/// entry); `None` if the column is (numerically) zero or non-finite.
fn reflect_pivot(a: &mut [f64], n: usize, j: usize, nrm: f64, scale: f64) -> Option<f64> {
    let ajj = a[j * n + j];
    let alpha = if ajj > 0.0 { -nrm } else { nrm };
    if nrm.is_nan() || nrm <= 1e-300 * scale.max(1.0) || !nrm.is_finite() {
        return None;
    }
    a[j * n + j] = ajj - alpha;
    Some(alpha)
}

/// Columns per block of side-by-side sums in [`householder_qr`].
const BLOCK: usize = 8;

/// The value of an empty `f64` sum (`Iterator::sum`'s starting value), so
/// that the sums here start where the reference's `.sum()` starts.
fn empty_sum() -> f64 {
    std::iter::empty::<f64>().sum()
}

/// The arguments of [`block`]: the rows `j..` of the matrix (row major, `n`
/// columns), `n`, `j`, the block's first column `p0`, the empty sum, `beta`
/// and the squared norm of the next column.
type BlockArgs<'a> = (
    &'a mut [f64],
    usize,
    usize,
    usize,
    f64,
    &'a mut f64,
    &'a mut f64,
);

/// Step `j` on the columns `p0..p0 + W`: `d = v_j . a_p` side by side over
/// the rows in increasing order (in the first block, `p0 = j`, `d[0] =
/// |v_j|^2` gives `beta`), then `a_p -= beta d v_j` for the block's columns
/// `p > j`; the first block also sums the next column's squared norm (rows
/// `j + 1..`, updated) into `nrm2`.
#[inline(always)]
fn block<const W: usize>(args: BlockArgs<'_>) {
    if args.3 == args.2 {
        block_of::<W, true>(args)
    } else {
        block_of::<W, false>(args)
    }
}

/// [`block`], `FIRST` telling whether `p0 = j`.
#[inline(always)]
fn block_of<const W: usize, const FIRST: bool>((tail, n, j, p0, zero, beta, nrm2): BlockArgs<'_>) {
    let mut d = [zero; W];
    for r in tail.chunks_exact(n) {
        let v = r[j];
        let c: &[f64; W] = r[p0..p0 + W].try_into().unwrap();
        for w in 0..W {
            d[w] += v * c[w];
        }
    }
    if FIRST {
        let vn2 = d[0];
        *beta = if vn2 > 0.0 { 2.0 / vn2 } else { 0.0 };
    }
    let mut f = [0.0f64; W];
    for w in 0..W {
        f[w] = *beta * d[w];
    }
    // The first block's column j is the reflector itself.
    let from = usize::from(FIRST);
    // Updates one row; returns its entry of the next column (column j + 1,
    // the block's second, in the first block).
    let update = |r: &mut [f64]| -> f64 {
        let v = r[j];
        let c: &mut [f64; W] = (&mut r[p0..p0 + W]).try_into().unwrap();
        for w in from..W {
            c[w] -= f[w] * v;
        }
        c[1.min(W - 1)]
    };
    let mut rows = tail.chunks_exact_mut(n);
    if FIRST && W > 1 {
        if let Some(r) = rows.next() {
            update(r);
        }
        let mut next = zero;
        for r in rows {
            let x = update(r);
            next += x * x;
        }
        *nrm2 = next;
    } else {
        for r in rows {
            update(r);
        }
    }
}

/// `x = Q^T x` in place (`x`: length `rows`), with the factor of
/// [`householder_qr`]: for each `j`, `d = v_j . x` (rows `j..`, increasing)
/// and `x -= beta_j d v_j`, the textbook loops (`tests::apply_qt_ref`) bit
/// for bit, with each reflector's update and the next reflector's sum in
/// one pass over the rows.
pub(crate) fn apply_qt(rows: usize, n: usize, qr: &[f64], hbeta: &[f64], x: &mut [f64]) {
    let (qr, x) = (&qr[..rows * n], &mut x[..rows]);
    let zero = empty_sum();
    let mut d = zero;
    for (r, xi) in qr.chunks_exact(n).zip(x.iter()) {
        d += r[0] * xi;
    }
    for j in 0..n {
        let f = hbeta[j] * d;
        let mut rows_j = qr[j * n..].chunks_exact(n).zip(x[j..].iter_mut());
        if let Some((r, xi)) = rows_j.next() {
            *xi -= f * r[j];
        }
        let mut next = zero;
        if j + 1 < n {
            for (r, xi) in rows_j {
                *xi -= f * r[j];
                next += r[j + 1] * *xi;
            }
        } else {
            for (r, xi) in rows_j {
                *xi -= f * r[j];
            }
        }
        d = next;
    }
}

#[cfg(test)]
mod tests {
    use super::super::triangular::{solve, Diag, Tri};
    use super::*;

    /// The loops [`householder_qr`] had before its passes were fused (one
    /// sum at a time): the reference of the bit-identity test.
    fn householder_qr_ref(rows: usize, n: usize, a: &mut [f64]) -> Option<(Vec<f64>, Vec<f64>)> {
        let a = &mut a[..rows * n];
        let scale = max_abs(a);
        let (mut rdiag, mut hbeta) = (vec![0.0; n], vec![0.0; n]);
        for j in 0..n {
            let nrm: f64 = a[j * n..].chunks_exact(n).map(|r| r[j] * r[j]).sum();
            let alpha = reflect_pivot(a, n, j, nrm.sqrt(), scale)?;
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
        Some((rdiag, hbeta))
    }

    /// The loop [`apply_qt`] had before its passes were fused.
    fn apply_qt_ref(rows: usize, n: usize, qr: &[f64], hbeta: &[f64], x: &mut [f64]) {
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

    #[test]
    fn fused_qr_and_qt_are_the_reference_loops_bit_for_bit() {
        // Shapes of the IPM (27 x 4, 33 x 7, 45 x 10) and odd ones (every
        // block width, n = 1, 17 > BLOCK), dense and with exact zeros (signed
        // zeros, empty columns below the diagonal, zero columns refused by
        // both), magnitudes over 16 decades.
        let mut rng = crate::synth::SplitMix64::new(0x9e37_79b9);
        let mut next = || rng.range(-1.0, 1.0);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        let mut refused = 0;
        for (rows, n) in [
            (27, 4),
            (33, 7),
            (45, 10),
            (9, 9),
            (20, 1),
            (40, 17),
            (12, 3),
        ] {
            for t in 0..200 {
                let a0: Vec<f64> = (0..rows * n)
                    .map(|i| match (i * 7 + t) % 11 {
                        0 if t % 3 == 0 => 0.0,
                        1 if t % 3 == 0 => -0.0,
                        _ if t % 17 == 5 && i % n == 1 => 0.0,
                        _ => next() * 10f64.powi((t % 17) as i32 - 8),
                    })
                    .collect();
                let (mut a1, mut a2) = (a0.clone(), a0.clone());
                let (mut r1, mut b1) = (vec![0.0; n], vec![0.0; n]);
                let ok1 = householder_qr(rows, n, &mut a1, &mut r1, &mut b1);
                let want = householder_qr_ref(rows, n, &mut a2);
                assert_eq!(ok1, want.is_some(), "{rows}x{n} case {t}");
                let Some((r2, b2)) = want else {
                    refused += 1;
                    continue;
                };
                assert_eq!(bits(&a1), bits(&a2), "{rows}x{n} case {t}");
                assert_eq!(bits(&r1), bits(&r2), "{rows}x{n} case {t}");
                assert_eq!(bits(&b1), bits(&b2), "{rows}x{n} case {t}");
                // Q^T of a vector with exact zeros.
                let x0: Vec<f64> = (0..rows)
                    .map(|i| if (i + t) % 5 == 0 { 0.0 } else { next() })
                    .collect();
                let (mut x1, mut x2) = (x0.clone(), x0);
                apply_qt(rows, n, &a1, &b1, &mut x1);
                apply_qt_ref(rows, n, &a1, &b1, &mut x2);
                assert_eq!(bits(&x1), bits(&x2), "Q^T: {rows}x{n} case {t}");
            }
        }
        assert!(refused > 0, "no zero column was met");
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
