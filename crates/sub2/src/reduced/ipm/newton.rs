//! The Newton systems of the interior-point method: `W^-1 G` and its
//! Householder QR (once per iteration), and the solve of the scaled
//! Newton system for a right-hand side (twice per iteration: predictor and
//! corrector; also the least-squares initial point). No normal equations:
//! their squared conditioning fails near the optimum.

use super::Ipm;
use crate::reduced::dense::qr::{apply_qt, householder_qr};
use crate::reduced::dense::triangular::{solve, Diag, Tri};

impl Ipm {
    /// `gs = W^-1 G` and its QR factorisation; `false` if singular.
    pub(super) fn factor(&mut self, g: &[f64]) -> bool {
        let (n, nl, rows) = (self.n, self.nl, self.rows);
        // The same products as entry-by-entry loops, over rows (no bounds
        // checks in the inner loops), into gs and its QR copy at once.
        let (gs, qr) = (&mut self.gs[..rows * n], &mut self.qr[..rows * n]);
        let g = &g[..rows * n];
        let (g_lin, g_soc) = g.split_at(nl * n);
        let (gs_lin, gs_soc) = gs.split_at_mut(nl * n);
        let (qr_lin, qr_soc) = qr.split_at_mut(nl * n);
        for (((gr, sr), qr), &wi) in g_lin
            .chunks_exact(n)
            .zip(gs_lin.chunks_exact_mut(n))
            .zip(qr_lin.chunks_exact_mut(n))
            .zip(&self.w[..nl])
        {
            let w = 1.0 / wi;
            for ((x, s), q) in gr.iter().zip(sr.iter_mut()).zip(qr.iter_mut()) {
                *s = x * w;
                *q = *s;
            }
        }
        for (((gc, sc), qc), wi) in g_soc
            .chunks_exact(3 * n)
            .zip(gs_soc.chunks_exact_mut(3 * n))
            .zip(qr_soc.chunks_exact_mut(3 * n))
            .zip(self.wi.chunks_exact(9))
        {
            let (g0, rest) = gc.split_at(n);
            let (g1, g2) = rest.split_at(n);
            for a in 0..3 {
                let (wa, sa, qa) = (
                    &wi[3 * a..3 * a + 3],
                    &mut sc[a * n..(a + 1) * n],
                    &mut qc[a * n..(a + 1) * n],
                );
                for j in 0..n {
                    let mut v = 0.0;
                    v += wa[0] * g0[j];
                    v += wa[1] * g1[j];
                    v += wa[2] * g2[j];
                    sa[j] = v;
                    qa[j] = v;
                }
            }
        }
        householder_qr(self.rows, n, &mut self.qr, &mut self.rdiag, &mut self.hbeta)
    }

    /// Solves the scaled Newton system for right-hand sides `bx`, `bz` and
    /// `q = lambda^-1 <> bs` (already in `self.q`): `dx`, and `dst =
    /// W^-1 ds`, `dzt = W dz`, `ds`, `dz`.
    pub(super) fn newton(&mut self) {
        let (n, rows) = (self.n, self.rows);
        // t1 = q - W^-1 bz.
        let mut t1 = std::mem::take(&mut self.t1);
        self.apply_w(&self.bz, &mut t1, true);
        for i in 0..rows {
            t1[i] = self.q[i] - t1[i];
        }
        // R dx = R^-T bx - (Q^T t1)[..n].
        self.qt.copy_from_slice(&t1);
        apply_qt(rows, n, &self.qr, &self.hbeta, &mut self.qt);
        self.dx.copy_from_slice(&self.bx);
        let (r, rd) = (&self.qr, Diag::Given(&self.rdiag));
        solve(n, r, Tri::UpperT, rd, &mut self.dx);
        for j in 0..n {
            self.dx[j] -= self.qt[j];
        }
        solve(n, r, Tri::Upper, rd, &mut self.dx);
        let dx = &self.dx[..n];
        for ((((row, &t), dzt), dst), &q) in self.gs[..rows * n]
            .chunks_exact(n)
            .zip(&t1[..rows])
            .zip(&mut self.dzt[..rows])
            .zip(&mut self.dst[..rows])
            .zip(&self.q[..rows])
        {
            let mut v = t;
            for (gij, dj) in row.iter().zip(dx) {
                v += gij * dj;
            }
            *dzt = v;
            *dst = q - v;
        }
        self.t1 = t1;
        let (mut ds, mut dz) = (std::mem::take(&mut self.ds), std::mem::take(&mut self.dz));
        self.apply_w(&self.dst, &mut ds, false);
        self.apply_w(&self.dzt, &mut dz, true);
        self.ds = ds;
        self.dz = dz;
    }
}
