//! The reduction of a grasp as it was before the in-place rebuild (issue
//! 12), kept verbatim as the reference of the bit-identity tests: every
//! temporary freshly allocated by nalgebra.

use super::dense::jacobi_svd::jacobi_svd;
use super::ipm::Ipm;
use super::simplex::initial_basis;
use super::{Fallback, Reduced, RANK_FULL, RANK_ZERO, SOC_SUPPORTED, Z_RANK};
use crate::friction::{friction_coefs, FrictionModel};
use crate::instance::Sub2Instance;
use crate::math::{DMat, DVec};

/// The entries of `m`, row by row.
fn to_rowmajor(m: &DMat) -> Vec<f64> {
    let mut v = Vec::with_capacity(m.len());
    for i in 0..m.nrows() {
        for j in 0..m.ncols() {
            v.push(m[(i, j)]);
        }
    }
    v
}

/// Range basis, pseudo-inverse pieces and null space of `a` (`r x c`).
struct Factor {
    /// Orthonormal basis of the range (r x rank).
    range: DMat,
    /// Pseudo-inverse (c x r).
    pinv: DMat,
    /// Orthonormal basis of the null space (c x (c - rank)).
    null: DMat,
}

/// Rank-revealing SVD with the `RANK_ZERO` / `RANK_FULL` classification.
fn factor(a: &DMat) -> Option<Factor> {
    let (r, c) = a.shape();
    let (sv, w, v) = jacobi_svd(a);
    let smax = sv.iter().fold(0.0f64, |m, &x| m.max(x));
    let mut regular = Vec::new();
    let mut zero = Vec::new();
    for (i, &x) in sv.iter().enumerate() {
        if smax > 0.0 && x >= RANK_FULL * smax {
            regular.push(i);
        } else if x <= RANK_ZERO * smax || smax == 0.0 {
            zero.push(i);
        } else {
            return None;
        }
    }
    let mut range = DMat::zeros(r, regular.len());
    let mut pinv = DMat::zeros(c, r);
    for (q, &i) in regular.iter().enumerate() {
        let inv = 1.0 / sv[i];
        for row in 0..r {
            range[(row, q)] = w[(row, i)] * inv;
        }
        for col in 0..c {
            for row in 0..r {
                pinv[(col, row)] += v[(col, i)] * inv * range[(row, q)];
            }
        }
    }
    let mut null = DMat::zeros(c, zero.len());
    for (q, &i) in zero.iter().enumerate() {
        for col in 0..c {
            null[(col, q)] = v[(col, i)];
        }
    }
    Some(Factor { range, pinv, null })
}

/// Entrywise absolute value.
fn abs_mat(m: &DMat) -> DMat {
    m.map(f64::abs)
}

/// The reduction of a (validated) instance, allocating every temporary.
pub(super) fn new_reference(inst: &Sub2Instance) -> Result<Reduced, Fallback> {
    {
        let (m, l, d, dd) = (
            inst.n_joints(),
            inst.n_contacts(),
            inst.contact_dim(),
            inst.wrench_dim(),
        );
        let ld = l * d;
        let friction = FrictionModel::of_instance(inst);
        let (fr, soc) = (friction.rows_per_contact(), friction.is_soc());
        if soc && !SOC_SUPPORTED {
            return Err(Fallback::SecondOrderCone);
        }
        let nr = l * fr;
        let mut coef = vec![0.0; nr * d];
        friction_coefs(inst, &mut coef);
        // C: nr x ld, block diagonal by contact.
        let mut cmat = DMat::zeros(nr, ld);
        for c in 0..l {
            for q in 0..fr {
                for a in 0..d {
                    cmat[(c * fr + q, c * d + a)] = coef[(c * fr + q) * d + a];
                }
            }
        }
        let fj = factor(&inst.j).ok_or(Fallback::IllConditionedJ)?;
        let fg = factor(&inst.g).ok_or(Fallback::IllConditionedG)?;
        let gt = inst.g.transpose();
        let jt = inst.j.transpose();
        let q_r = &fj.pinv * &gt; // M x D
        let f_w = fg.pinv.clone(); // Ld x D
        let f_r = &fg.pinv * &inst.m_b; // Ld x D
        let tau_r = &inst.m_r * &q_r + &jt * &f_r;
        let tau_w = &jt * &f_w;
        let tau_r_abs = abs_mat(&inst.m_r) * abs_mat(&q_r) + abs_mat(&jt) * abs_mat(&f_r);
        let tau_w_abs = abs_mat(&jt) * abs_mat(&f_w);
        let s_r = &cmat * &f_r;
        let s_w = &cmat * &f_w;
        let s_r_abs = abs_mat(&cmat) * abs_mat(&f_r);
        let s_w_abs = abs_mat(&cmat) * abs_mat(&f_w);
        let kin_res = (fj.range.ncols() < ld).then(|| {
            let p = DMat::identity(ld, ld) - &fj.range * fj.range.transpose();
            (to_rowmajor(&(&p * &gt)), to_rowmajor(&abs_mat(&gt)))
        });
        let wr_res = (fg.range.ncols() < dd).then(|| {
            let p = DMat::identity(dd, dd) - &fg.range * fg.range.transpose();
            to_rowmajor(&p)
        });
        // z = (z_q, z_f); T0 = [M_r N_q, J^T N_f], S0 = [0, C N_f].
        let (kq, kf) = (fj.null.ncols(), fg.null.ncols());
        let k0 = kq + kf;
        let mut t0 = DMat::zeros(m, k0);
        let mut s0 = DMat::zeros(nr, k0);
        if kq > 0 {
            t0.view_mut((0, 0), (m, kq))
                .copy_from(&(&inst.m_r * &fj.null));
        }
        if kf > 0 {
            t0.view_mut((0, kq), (m, kf)).copy_from(&(&jt * &fg.null));
            s0.view_mut((0, kq), (nr, kf))
                .copy_from(&(&cmat * &fg.null));
        }
        // Remove directions that change nothing (column-normalised SVD).
        let mut kmat = DMat::zeros(m + nr, k0);
        kmat.view_mut((0, 0), (m, k0)).copy_from(&t0);
        kmat.view_mut((m, 0), (nr, k0)).copy_from(&s0);
        let mut dcol = DVec::zeros(k0);
        for j in 0..k0 {
            let nrm = kmat.column(j).norm();
            dcol[j] = if nrm > 0.0 { 1.0 / nrm } else { 0.0 };
            let mut col = kmat.column_mut(j);
            col *= dcol[j];
        }
        let mut basis_z = DMat::zeros(k0, 0);
        if k0 > 0 {
            let (sv, _, vz) = jacobi_svd(&kmat);
            let smax = sv.iter().fold(0.0f64, |m, &x| m.max(x));
            let keep: Vec<usize> = (0..k0)
                .filter(|&i| smax > 0.0 && sv[i] > Z_RANK * smax)
                .collect();
            basis_z = DMat::zeros(k0, keep.len());
            for (q, &i) in keep.iter().enumerate() {
                for j in 0..k0 {
                    basis_z[(j, q)] = dcol[j] * vz[(j, i)];
                }
            }
        }
        let k = basis_z.ncols();
        let n = k + 1;
        let t_mat = &t0 * &basis_z; // M x k
        let s_mat = &s0 * &basis_z; // nr x k
        let zq = &fj.null * basis_z.rows(0, kq);
        let zf = &fg.null * basis_z.rows(kq, kf);
        let rows = 2 * m + nr;
        let mut a = vec![0.0; rows * n];
        for i in 0..m {
            for j in 0..k {
                a[i * n + j] = t_mat[(i, j)];
                a[(m + i) * n + j] = -t_mat[(i, j)];
            }
            a[i * n + k] = -1.0;
            a[(m + i) * n + k] = -1.0;
        }
        for r in 0..nr {
            for j in 0..k {
                a[(2 * m + r) * n + j] = -s_mat[(r, j)];
            }
        }
        let (basis0, ipm) = if soc {
            (Vec::new(), Some(Ipm::new(2 * m, l, n)))
        } else {
            (
                initial_basis(&a, rows, n, m).ok_or(Fallback::NoBasis)?,
                None,
            )
        };
        Ok(Reduced {
            m,
            ld,
            dd,
            nr,
            k,
            n,
            rows,
            tau_r: to_rowmajor(&tau_r),
            tau_w: to_rowmajor(&tau_w),
            tau_r_abs: to_rowmajor(&tau_r_abs),
            tau_w_abs: to_rowmajor(&tau_w_abs),
            s_r: to_rowmajor(&s_r),
            s_w: to_rowmajor(&s_w),
            s_r_abs: to_rowmajor(&s_r_abs),
            s_w_abs: to_rowmajor(&s_w_abs),
            has_kin_res: kin_res.is_some(),
            kin_gt_abs: kin_res.clone().map_or(Vec::new(), |k| k.1),
            kin_res: kin_res.map_or(Vec::new(), |k| k.0),
            has_wr_res: wr_res.is_some(),
            wr_res: wr_res.unwrap_or_default(),
            m_b: to_rowmajor(&inst.m_b),
            a,
            basis0,
            soc: ipm.is_some(),
            ipm,
            q_r,
            f_r,
            f_w,
            zq,
            zf,
            t_mat,
            b: vec![0.0; rows],
            mag: vec![0.0; rows],
            tau_p: vec![0.0; m],
            tau_mag: vec![0.0; m],
            wtot: vec![0.0; dd],
            wmag: vec![0.0; dd],
            res: vec![0.0; ld.max(dd)],
            resmag: vec![0.0; ld.max(dd)],
            u: vec![0.0; n],
            y: vec![0.0; n],
            lam: vec![0.0; n],
            lu: vec![0.0; n * n],
            piv: vec![0; n],
            tmp: vec![0.0; n],
            basis: Vec::with_capacity(n),
            in_basis: vec![false; rows],
            last_iterations: 0,
        })
    }
}
