//! One-sided (Hestenes) Jacobi SVD, used once per grasp by the reduction
//! to classify the singular values of `J`, `G` and the column-normalised
//! `[T; S]`.
//!
//! Cyclic sweeps over column pairs `(p, q)`, `p < q`, rotate `W = A V`
//! until every pair is orthogonal to `1e-16` relative (at most 60 sweeps);
//! the singular values are the column norms of `W`. Accuracy is a few ulps
//! relative to the largest singular value, and the fixed sweep order makes
//! the result deterministic.

use nalgebra::DMatrix;

/// One-sided Jacobi SVD of `a` (`r x c`): returns the singular values
/// (column norms of `W = A V`, one per column, unsorted), `W` and the
/// orthogonal `V` (`c x c`). Accurate to a few ulps relative to the largest
/// singular value (nalgebra's bidiagonal SVD was measured at ~1e-11 on grasp
/// matrices with two nearly equal singular values, too coarse here), and
/// deterministic (fixed cyclic sweep order).
pub(crate) fn jacobi_svd(a: &DMatrix<f64>) -> (Vec<f64>, DMatrix<f64>, DMatrix<f64>) {
    let (r, c) = a.shape();
    let mut w = a.clone();
    let mut v = DMatrix::identity(c, c);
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
