//! Infeasibility certificates of the interior-point method: the friction
//! part `y` of a dual iterate with `h . z < 0` is projected exactly onto
//! `S^T y = 0` (least squares through a Cholesky factorisation,
//! `dense/cholesky.rs`) and into the cones, and accepted as a Farkas
//! certificate (`y in K`, `S^T y = 0`, `s_p . y < 0`) only if the violation
//! is clear ([`crate::reduced::LP_INFEAS`]) and the residual at rounding
//! level ([`super::IPM_CERT_RES`]).

use super::{Ipm, IPM_CERT_RES};
use crate::reduced::dense::cholesky::{chol_solve, cholesky};
use crate::reduced::LP_INFEAS;

impl Ipm {
    /// Tries the SOC part of `z` as a Farkas certificate of primal
    /// infeasibility (`y in K`, `S^T y = 0`, `h . y < 0`), after projecting
    /// it onto `S^T y = 0` and into the cones.
    pub(super) fn certify(&mut self, g: &[f64], h: &[f64]) -> bool {
        let (n, nl, nc) = (self.n, self.nl, self.nc);
        let k = n - 1;
        let soc = |i: usize| nl + i;
        for i in 0..3 * nc {
            self.y[i] = self.z[soc(i)];
        }
        for _pass in 0..2 {
            // e = G_soc^T y (z columns), kk = G_soc^T G_soc.
            for j in 0..k {
                self.e[j] = (0..3 * nc).map(|i| g[soc(i) * n + j] * self.y[i]).sum();
                for p in 0..k {
                    self.kk[j * k + p] = (0..3 * nc)
                        .map(|i| g[soc(i) * n + j] * g[soc(i) * n + p])
                        .sum();
                }
            }
            if k > 0 {
                if !cholesky(k, &mut self.kk[..k * k]) {
                    return false;
                }
                chol_solve(k, &self.kk[..k * k], &mut self.e[..k]);
            }
            for i in 0..3 * nc {
                let corr: f64 = (0..k).map(|j| g[soc(i) * n + j] * self.e[j]).sum();
                self.y[i] -= corr;
            }
            for c in 0..nc {
                let r = self.y[3 * c + 1].hypot(self.y[3 * c + 2]);
                if self.y[3 * c] < r {
                    self.y[3 * c] = r;
                }
            }
        }
        let val: f64 = (0..3 * nc).map(|i| h[soc(i)] * self.y[i]).sum();
        let mag: f64 = (0..3 * nc).map(|i| (h[soc(i)] * self.y[i]).abs()).sum();
        if val.is_nan() || val >= -LP_INFEAS * mag {
            return false;
        }
        let hmax = (0..3 * nc).fold(f64::MIN_POSITIVE, |m, i| m.max(h[soc(i)].abs()));
        for j in 0..k {
            let e: f64 = (0..3 * nc).map(|i| g[soc(i) * n + j] * self.y[i]).sum();
            let cn = (0..3 * nc).fold(0.0f64, |m, i| m.max(g[soc(i) * n + j].abs()));
            if e.abs() > IPM_CERT_RES * val.abs() * cn / hmax {
                return false;
            }
        }
        true
    }
}
