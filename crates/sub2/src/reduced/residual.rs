//! Rounding-scale arithmetic of the per-vertex data: every value `b_i`
//! computed from the vertex carries its scale `mag_i` = the sum of the
//! absolute values of the terms that make it, so that tolerances are
//! relative to what rounding can do to that value; and the classification
//! of an equality residual against its scale ([`classify`]).

use super::{Fallback, ReducedValue, EQ_FEAS, EQ_INFEAS};

/// Row-major `rows x c` matrix times `x`, with rounding scales:
/// `out[i] += sum_j a[i c + j] x[j]`, `mag[i] += sum_j |a[i c + j] x[j]|`.
#[inline]
pub(super) fn matvec_acc(a: &[f64], c: usize, x: &[f64], out: &mut [f64], mag: &mut [f64]) {
    for (i, (o, g)) in out.iter_mut().zip(mag.iter_mut()).enumerate() {
        let row = &a[i * c..i * c + c];
        let mut s = 0.0;
        let mut m = 0.0;
        for (aij, xj) in row.iter().zip(x) {
            let p = aij * xj;
            s += p;
            m += p.abs();
        }
        *o += s;
        *g += m;
    }
}

/// `mag[i] += sum_j a_abs[i, j] |x_j|`.
#[inline]
pub(super) fn abs_acc(a_abs: &[f64], c: usize, x: &[f64], mag: &mut [f64]) {
    for (i, g) in mag.iter_mut().enumerate() {
        let row = &a_abs[i * c..i * c + c];
        let mut s = 0.0;
        for (aij, xj) in row.iter().zip(x) {
            s += aij * xj.abs();
        }
        *g += s;
    }
}

/// Equality residual classification: `None` = feasible.
///
/// The residual vector is judged as a whole: its Euclidean norm against the
/// norm of its rounding scales (`||res||_2` vs `EQ_FEAS` / `EQ_INFEAS` times
/// `||mag||_2`, where `mag_i >= |b_i|`), like the kinematic test of the
/// search (`||J x - b|| <= 1e-8 ||b||`). A residual within the model's
/// tolerance is therefore never infeasible here. Row by row it would be
/// wrong: the residual map `(I - U U^T) G^T` is a projector, so its rounding
/// error (~1e-16 of the largest rows) lands in every row, and a row whose
/// right-hand side is ~0 (a planar finger's out-of-plane row: exactly 0 when
/// the plane is axis-aligned, 1e-12 of the largest when it is tilted by
/// 1e-6) sees noise of ~100 % of its own scale (issue 11).
pub(super) fn classify(res: &[f64], mag: &[f64]) -> Option<ReducedValue> {
    let scale = res.iter().chain(mag).fold(0.0f64, |m, x| m.max(x.abs()));
    if scale == 0.0 {
        return None;
    }
    let sq = |v: &[f64]| v.iter().map(|x| (x / scale) * (x / scale)).sum::<f64>();
    let (r, g) = (sq(res).sqrt(), sq(mag).sqrt());
    if r > EQ_INFEAS * g {
        Some(ReducedValue::Infeasible)
    } else if r > EQ_FEAS * g {
        Some(ReducedValue::Fallback(Fallback::AmbiguousEquality))
    } else {
        None
    }
}
