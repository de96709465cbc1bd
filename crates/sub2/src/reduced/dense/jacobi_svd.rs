//! One-sided (Hestenes) Jacobi SVD, used once per grasp by the reduction
//! to classify the singular values of `J`, `G` and the column-normalised
//! `[T; S]`.
//!
//! Cyclic sweeps over column pairs `(p, q)`, `p < q`, rotate `W = A V`
//! until every pair is orthogonal to `sqrt(r) eps` relative (the rounding
//! level of their dot product; at most 60 sweeps);
//! the singular values are the column norms of `W`. Accuracy is a few ulps
//! relative to the largest singular value, and the fixed sweep order makes
//! the result deterministic.
//!
//! A pair with a *negligible* column (squared norm at most `NEGLIGIBLE^2`
//! times `||A||_F^2`) is not rotated: such a column stays negligible under
//! every rotation (a rotation changes it by at most its own size times the
//! angle), its singular value is classified as zero by any caller
//! (`NEGLIGIBLE` is far below the reduction's `RANK_ZERO`), and `A v = w`
//! holds for its `V` column to that size. Without this rule a wide matrix
//! (every grasp matrix `G`, `3 x 4` to `6 x 12`) never passes the
//! orthogonality test: its `c - r` surplus columns shrink to rounding noise,
//! whose mutual cosines are random, and the sweep ran all 60 rounds.

use nalgebra::DMatrix;

/// The result of [`jacobi_svd_in`] (singular values `sv`, `W`, `V`) and its
/// work storage, kept by the caller across calls so that a matrix of a
/// shape seen before allocates nothing.
#[derive(Clone, Debug)]
pub struct SvdWork {
    /// Singular values (column norms of `W`, unsorted).
    pub sv: Vec<f64>,
    /// `W = A V` (`r x c`).
    pub w: DMatrix<f64>,
    /// Orthogonal `V` (`c x c`).
    pub v: DMatrix<f64>,
    /// Row supports of the columns of `W` (see [`jacobi_svd_impl`]).
    support: Vec<u64>,
}

impl Default for SvdWork {
    fn default() -> Self {
        SvdWork {
            sv: Vec::new(),
            w: DMatrix::zeros(0, 0),
            v: DMatrix::zeros(0, 0),
            support: Vec::new(),
        }
    }
}

/// One-sided Jacobi SVD of `a` (`r x c`) into `out`: the singular values
/// (column norms of `W = A V`, one per column, unsorted), `W` and the
/// orthogonal `V` (`c x c`); no allocation for a shape seen before.
/// Accurate to a few ulps relative to the largest singular value
/// (nalgebra's bidiagonal SVD was measured at ~1e-11 on grasp matrices with
/// two nearly equal singular values, too coarse here), and deterministic
/// (fixed cyclic sweep order).
pub fn jacobi_svd_in(a: &DMatrix<f64>, out: &mut SvdWork) {
    jacobi_svd_impl(a, true, out);
}

/// A column whose norm is at most this times `||A||_F` is negligible (see
/// the module docs).
const NEGLIGIBLE: f64 = 1e-15;

/// [`jacobi_svd_in`] into fresh storage, also returning the number of
/// sweeps that rotated.
#[cfg(test)]
fn jacobi_svd_counted(a: &DMatrix<f64>) -> (Vec<f64>, DMatrix<f64>, DMatrix<f64>, usize) {
    let mut out = SvdWork::default();
    let sweeps = jacobi_svd_impl(a, true, &mut out);
    (out.sv, out.w, out.v, sweeps)
}

/// Gives `m` the shape `r x c` in its own storage (reallocating only when
/// it grows); the entries are unspecified.
fn reshape(m: &mut DMatrix<f64>, r: usize, c: usize) {
    if m.shape() != (r, c) {
        let old = std::mem::replace(m, DMatrix::zeros(0, 0));
        let mut v: Vec<f64> = old.data.into();
        v.resize(r * c, 0.0);
        *m = DMatrix::from_vec(r, c, v);
    }
}

/// The SVD into `out`, returning the number of sweeps that rotated;
/// `skip_disjoint = false` computes every pair's sums over every row (the
/// loop before issue 12, session 4; the tests' reference).
///
/// With `skip_disjoint` (and every entry finite, at most 64 rows), each
/// column's row support is kept as a bit mask: a pair with disjoint
/// supports is skipped (every product is `+-0`, so `gamma = 0`, and the
/// pair was skipped anyway), and a pair's three sums run over the rows from
/// the lowest to the highest of its supports' union only. The rows left out
/// hold exact zeros in both columns: their products are `+-0`, and adding
/// `+-0` changes none of the sums (each starts at `+0`; `alpha`, `beta` add
/// squares and never hold `-0`, and a sum of nonzero terms that cancels is
/// `+0` in round-to-nearest, so `gamma` never holds `-0` either), so the
/// sums are bit for bit those over every row. The rotations still run over
/// every row.
fn jacobi_svd_impl(a: &DMatrix<f64>, skip_disjoint: bool, out: &mut SvdWork) -> usize {
    let (r, c) = a.shape();
    let SvdWork { sv, w, v, support } = out;
    reshape(w, r, c);
    w.copy_from(a);
    reshape(v, c, c);
    v.fill_with_identity();
    let tiny = NEGLIGIBLE * NEGLIGIBLE * a.norm_squared();
    let mut sweeps = 0;
    // Orthogonality test at the rounding level of an r-term dot product
    // (LAPACK's dgesvj uses sqrt(m) eps): a tighter test can fail forever on
    // rows >= 9 (a 9 x 12 Jacobian ran all 60 sweeps at 1e-16).
    let orth = f64::EPSILON * (r as f64).sqrt();
    // Rows where each column may be nonzero (bit i: row i). A rotation
    // gives both columns the union.
    support.clear();
    if skip_disjoint && r <= 64 && w.iter().all(|x| x.is_finite()) {
        support.extend((0..c).map(|j| {
            w.column(j)
                .iter()
                .enumerate()
                .fold(0u64, |m, (i, &x)| if x != 0.0 { m | (1 << i) } else { m })
        }));
    }
    for _sweep in 0..60 {
        let mut rotated = false;
        for p in 0..c {
            for q in p + 1..c {
                // Rows lo..hi hold every nonzero entry of the pair.
                let (lo, hi) = if support.is_empty() {
                    (0, r)
                } else {
                    let u = support[p] | support[q];
                    if support[p] & support[q] == 0 {
                        continue;
                    }
                    (u.trailing_zeros() as usize, 64 - u.leading_zeros() as usize)
                };
                // Columns p < q of the column-major W (contiguous): the
                // sums and rotations run over their rows in increasing i.
                let (wp, wq) = column_pair(w.as_mut_slice(), r, p, q);
                let (mut al, mut be, mut ga) = (0.0, 0.0, 0.0);
                for (x, y) in wp[lo..hi].iter().zip(wq[lo..hi].iter()) {
                    al += x * x;
                    be += y * y;
                    ga += x * y;
                }
                if ga == 0.0 || ga.abs() <= orth * (al * be).sqrt() || al.min(be) <= tiny {
                    continue;
                }
                rotated = true;
                let zeta = (be - al) / (2.0 * ga);
                let t = zeta.signum() / (zeta.abs() + (1.0 + zeta * zeta).sqrt());
                let t = if zeta == 0.0 { 1.0 } else { t };
                let cs = 1.0 / (1.0 + t * t).sqrt();
                let sn = cs * t;
                rotate(wp, wq, cs, sn);
                let (vp, vq) = column_pair(v.as_mut_slice(), c, p, q);
                rotate(vp, vq, cs, sn);
                if !support.is_empty() {
                    let u = support[p] | support[q];
                    support[p] = u;
                    support[q] = u;
                }
            }
        }
        if !rotated {
            break;
        }
        sweeps += 1;
    }
    sv.clear();
    sv.extend((0..c).map(|j| w.column(j).norm()));
    sweeps
}

/// Columns `p < q` (length `len`) of a column-major matrix's storage.
#[inline(always)]
fn column_pair(s: &mut [f64], len: usize, p: usize, q: usize) -> (&mut [f64], &mut [f64]) {
    let (lo, hi) = s.split_at_mut(q * len);
    (&mut lo[p * len..(p + 1) * len], &mut hi[..len])
}

/// The plane rotation `(x, y) <- (cs x - sn y, sn x + cs y)` of two columns.
#[inline(always)]
fn rotate(xs: &mut [f64], ys: &mut [f64], cs: f64, sn: f64) {
    for (x, y) in xs.iter_mut().zip(ys.iter_mut()) {
        let (a, b) = (*x, *y);
        *x = cs * a - sn * b;
        *y = sn * a + cs * b;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Deterministic pseudo-random entries in [-1, 1).
    fn matrix(r: usize, c: usize, seed: u64) -> DMatrix<f64> {
        let mut s = seed;
        DMatrix::from_fn(r, c, |_, _| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        })
    }

    /// Checks `A V = W`, `V` orthogonal, the non-negligible columns of `W`
    /// mutually orthogonal, and the sorted singular values against
    /// nalgebra's bidiagonal SVD (an independent method).
    fn check(a: &DMatrix<f64>) -> usize {
        let (sv, w, v, sweeps) = jacobi_svd_counted(a);
        let (r, c) = a.shape();
        let scale = a.norm();
        assert!((a * &v - &w).norm() <= 1e-13 * scale);
        assert!((v.transpose() * &v - DMatrix::identity(c, c)).norm() <= 1e-13);
        let mut ours = sv.clone();
        ours.sort_by(|x, y| y.total_cmp(x));
        let mut theirs: Vec<f64> = a
            .clone()
            .svd(false, false)
            .singular_values
            .iter()
            .copied()
            .collect();
        theirs.sort_by(|x, y| y.total_cmp(x));
        for (k, x) in ours.iter().enumerate() {
            let t = theirs.get(k).copied().unwrap_or(0.0);
            assert!((x - t).abs() <= 1e-12 * scale, "{r}x{c} sv {k}: {x} vs {t}");
        }
        for p in 0..c {
            for q in p + 1..c {
                if sv[p] > 1e-10 * scale && sv[q] > 1e-10 * scale {
                    let cos = w.column(p).dot(&w.column(q)) / (sv[p] * sv[q]);
                    assert!(cos.abs() <= 1e-13, "{r}x{c} columns {p},{q}: cos {cos}");
                }
            }
        }
        sweeps
    }

    #[test]
    fn skipping_disjoint_pairs_is_bit_identical() {
        // Block-diagonal matrices (a J of 3 or 4 fingers with 3-4 joints,
        // exact zeros off the blocks, some inside), dense ones and G-like
        // sparse ones: the SVD with the support rule equals the one
        // computing every pair's sums, bit for bit.
        let bits = |m: &DMatrix<f64>| m.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        let mut seed = 100;
        for (blocks, br, bc) in [(3, 3, 4), (3, 3, 3), (4, 3, 4), (2, 2, 3), (1, 6, 9)] {
            for t in 0..30 {
                seed += 1;
                let (r, c) = (blocks * br, blocks * bc);
                let mut a = DMatrix::zeros(r, c);
                let m = matrix(r, c, seed);
                for b in 0..blocks {
                    for i in 0..br {
                        for j in 0..bc {
                            if (i + j + t) % 5 != 0 {
                                a[(b * br + i, b * bc + j)] = m[(b * br + i, b * bc + j)];
                            }
                        }
                    }
                }
                let (mut o1, mut o2) = (SvdWork::default(), SvdWork::default());
                let n1 = jacobi_svd_impl(&a, true, &mut o1);
                let n2 = jacobi_svd_impl(&a, false, &mut o2);
                assert_eq!(n1, n2);
                assert_eq!(
                    o1.sv.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                    o2.sv.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
                );
                assert_eq!(bits(&o1.w), bits(&o2.w));
                assert_eq!(bits(&o1.v), bits(&o2.v));
            }
        }
    }

    #[test]
    fn every_shape_converges_in_a_few_sweeps() {
        // Wide: the shapes of grasp matrices G and of 4-joint finger
        // Jacobians (60 sweeps before the negligible-column rule); square and
        // tall: J of 3-joint fingers and the column-normalised [T; S].
        let shapes = [
            (3, 4),
            (3, 8),
            (6, 9),
            (6, 12),
            (9, 12),
            (4, 4),
            (8, 4),
            (18, 3),
            (21, 6),
            (9, 9),
        ];
        for (k, &(r, c)) in shapes.iter().enumerate() {
            let sweeps = check(&matrix(r, c, 11 + k as u64));
            assert!(sweeps <= 12, "{r}x{c}: {sweeps} sweeps");
        }
        // Rank 2 in 5 x 6: four zero singular values.
        let b = matrix(5, 2, 7) * matrix(2, 6, 8);
        check(&b);
        let (sv, _, _, _) = jacobi_svd_counted(&b);
        assert_eq!(sv.iter().filter(|&&x| x <= 1e-12 * b.norm()).count(), 4);
    }
}
