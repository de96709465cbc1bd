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
        let (n, nl) = (self.n, self.nl);
        for i in 0..nl {
            let w = 1.0 / self.w[i];
            for j in 0..n {
                self.gs[i * n + j] = g[i * n + j] * w;
            }
        }
        for c in 0..self.nc {
            let o = nl + 3 * c;
            for a in 0..3 {
                for j in 0..n {
                    let mut v = 0.0;
                    for b in 0..3 {
                        v += self.wi[9 * c + 3 * a + b] * g[(o + b) * n + j];
                    }
                    self.gs[(o + a) * n + j] = v;
                }
            }
        }
        self.qr.copy_from_slice(&self.gs);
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
        for i in 0..rows {
            let mut v = t1[i];
            for j in 0..n {
                v += self.gs[i * n + j] * self.dx[j];
            }
            self.dzt[i] = v;
            self.dst[i] = self.q[i] - v;
        }
        self.t1 = t1;
        let (mut ds, mut dz) = (std::mem::take(&mut self.ds), std::mem::take(&mut self.dz));
        self.apply_w(&self.dst, &mut ds, false);
        self.apply_w(&self.dzt, &mut dz, true);
        self.ds = ds;
        self.dz = dz;
    }
}
