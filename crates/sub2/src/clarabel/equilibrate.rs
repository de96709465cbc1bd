//! Ruiz equilibration of the clarabel program, recomputed at every grasp.
//!
//! Clarabel's own equilibration is computed once at construction and
//! *reused* by `update_A`, which would make a refilled solver's answer
//! depend on the grasp that built it (and hence, in a parallel sweep, on
//! thread scheduling). The kept solvers therefore switch it off
//! ([`crate::tuned_settings`]) and [`equilibrate`] applies the same
//! algorithm at every grasp: 10 Ruiz inf-norm passes on `A`, scalings
//! clipped to `[1e-4, 1e4]`, SOC blocks rectified to their mean, exactly as
//! clarabel does when `P = 0`. The scaled problem is then a pure function
//! of the grasp.

use super::layout::Layout;

/// Ruiz equilibration of `A` (as clarabel does it with `P = 0`): row scaling
/// `e`, column scaling `dcol`, written into `nz` = `E A D`.
#[allow(clippy::too_many_arguments)]
pub(super) fn equilibrate(
    lay: &Layout,
    raw: &[f64],
    nz: &mut [f64],
    e: &mut [f64],
    dcol: &mut [f64],
    ework: &mut [f64],
    dwork: &mut [f64],
) {
    const MIN_S: f64 = 1e-4;
    const MAX_S: f64 = 1e4;
    e.fill(1.0);
    dcol.fill(1.0);
    for _ in 0..10 {
        dwork.fill(0.0);
        ework.fill(0.0);
        for col in 0..lay.n {
            for p in lay.colptr[col]..lay.colptr[col + 1] {
                let r = lay.rowval[p];
                let v = (e[r] * raw[p] * dcol[col]).abs();
                dwork[col] = dwork[col].max(v);
                ework[r] = ework[r].max(v);
            }
        }
        for (w, s) in dwork.iter_mut().zip(dcol.iter_mut()) {
            let x = if *w == 0.0 { 1.0 } else { 1.0 / w.sqrt() };
            let x = x.clamp(MIN_S / *s, MAX_S / *s);
            *s *= x;
        }
        for (w, s) in ework.iter_mut().zip(e.iter_mut()) {
            let x = if *w == 0.0 { 1.0 } else { 1.0 / w.sqrt() };
            let x = x.clamp(MIN_S / *s, MAX_S / *s);
            *s *= x;
        }
    }
    if let Some(start) = lay.soc_start {
        let nsoc = (lay.rows - start) / 3;
        for c in 0..nsoc {
            let blk = &mut e[start + 3 * c..start + 3 * c + 3];
            let mean = (blk[0] + blk[1] + blk[2]) / 3.0;
            blk.fill(mean);
        }
    }
    for col in 0..lay.n {
        for p in lay.colptr[col]..lay.colptr[col + 1] {
            nz[p] = e[lay.rowval[p]] * raw[p] * dcol[col];
        }
    }
}
