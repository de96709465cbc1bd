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
pub(super) fn classify(res: &[f64], mag: &[f64]) -> Option<ReducedValue> {
    let mut amb = false;
    for (r, g) in res.iter().zip(mag) {
        let r = r.abs();
        if r > EQ_INFEAS * g && r > 0.0 {
            return Some(ReducedValue::Infeasible);
        }
        if r > EQ_FEAS * g {
            amb = true;
        }
    }
    amb.then_some(ReducedValue::Fallback(Fallback::AmbiguousEquality))
}
