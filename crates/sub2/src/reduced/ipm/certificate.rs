//! Infeasibility certificates of the interior-point method: the friction
//! part `y` of a dual iterate with `h . z < 0` is projected exactly onto
//! `S^T y = 0` (through an orthonormal basis of the range of `S`, built
//! once per grasp by modified Gram-Schmidt) and into the cones, and
//! accepted as a Farkas certificate (`y in K`, `S^T y = 0`, `s_p . y < 0`)
//! only if the violation is clear ([`crate::reduced::LP_INFEAS`]) and the
//! residual at rounding level ([`super::IPM_CERT_RES`]).
//!
//! `S` (the friction rows' `z` columns) is rank-deficient whenever a
//! finger is redundant: the free joint accelerations `z_q` move torques,
//! not forces. The basis keeps only the independent directions
//! ([`CERT_RANK`]), so the projection is the least-squares one whatever
//! the rank. (Before issue 12, session 4, the projection solved the normal
//! equations `S^T S e = S^T y` by Cholesky, which refused every such grasp:
//! no spatial infeasibility of the redundant Allegro fingers was ever
//! certified, and each took the full `IPM_MAX_ITER` iterations and then a
//! clarabel solve.)

use super::{Ipm, IPM_CERT_RES};
use crate::reduced::LP_INFEAS;

/// A column of `S` whose part orthogonal to the previous ones is `<=
/// CERT_RANK` times the largest column norm is dependent (not a basis
/// vector). Only the projection's accuracy depends on it: the certificate
/// is verified afterwards.
const CERT_RANK: f64 = 1e-9;

/// Alternating projections (onto `S^T y = 0`, then into the cones) per
/// certificate attempt.
const CERT_PASSES: usize = 2;

impl Ipm {
    /// Orthonormal basis of the range of `S` = rows `nl..` and columns
    /// `0..k` of `g` (modified Gram-Schmidt, each column orthogonalised
    /// twice); its size.
    fn cert_basis(&mut self, g: &[f64]) -> usize {
        if let Some(r) = self.cq_rank {
            return r;
        }
        let (n, nl, nc) = (self.n, self.nl, self.nc);
        let (k, len) = (n - 1, 3 * nc);
        let col_norm = |j: usize| {
            (0..len)
                .map(|i| g[(nl + i) * n + j].powi(2))
                .sum::<f64>()
                .sqrt()
        };
        let cmax = (0..k).fold(0.0f64, |m, j| m.max(col_norm(j)));
        let mut r = 0;
        for j in 0..k {
            let (done, rest) = self.cq.split_at_mut(r * len);
            let v = &mut rest[..len];
            for (i, x) in v.iter_mut().enumerate() {
                *x = g[(nl + i) * n + j];
            }
            for _ in 0..2 {
                for q in done.chunks_exact(len) {
                    let d: f64 = q.iter().zip(v.iter()).map(|(a, b)| a * b).sum();
                    for (x, a) in v.iter_mut().zip(q) {
                        *x -= d * a;
                    }
                }
            }
            let nrm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
            if cmax > 0.0 && nrm > CERT_RANK * cmax && nrm.is_finite() {
                for x in v.iter_mut() {
                    *x /= nrm;
                }
                r += 1;
            }
        }
        self.cq_rank = Some(r);
        r
    }

    /// Tries the SOC part of `z` as a Farkas certificate of primal
    /// infeasibility (`y in K`, `S^T y = 0`, `h . y < 0`), after projecting
    /// it onto `S^T y = 0` and into the cones.
    pub(super) fn certify(&mut self, g: &[f64], h: &[f64]) -> bool {
        let (n, nl, nc) = (self.n, self.nl, self.nc);
        let k = n - 1;
        let len = 3 * nc;
        let soc = |i: usize| nl + i;
        let rank = self.cert_basis(g);
        for i in 0..len {
            self.y[i] = self.z[soc(i)];
        }
        for _pass in 0..CERT_PASSES {
            // y -= Q Q^T y (Q: the orthonormal basis of the range of S).
            for q in self.cq[..rank * len].chunks_exact(len) {
                let d: f64 = q.iter().zip(&self.y).map(|(a, b)| a * b).sum();
                for (x, a) in self.y.iter_mut().zip(q) {
                    *x -= d * a;
                }
            }
            for c in 0..nc {
                let r = self.y[3 * c + 1].hypot(self.y[3 * c + 2]);
                if self.y[3 * c] < r {
                    self.y[3 * c] = r;
                }
            }
        }
        let val: f64 = (0..len).map(|i| h[soc(i)] * self.y[i]).sum();
        let mag: f64 = (0..len).map(|i| (h[soc(i)] * self.y[i]).abs()).sum();
        if val.is_nan() || val >= -LP_INFEAS * mag {
            return false;
        }
        let hmax = (0..len).fold(f64::MIN_POSITIVE, |m, i| m.max(h[soc(i)].abs()));
        for j in 0..k {
            let e: f64 = (0..len).map(|i| g[soc(i) * n + j] * self.y[i]).sum();
            let cn = (0..len).fold(0.0f64, |m, i| m.max(g[soc(i) * n + j].abs()));
            if e.abs() > IPM_CERT_RES * val.abs() * cn / hmax {
                return false;
            }
        }
        true
    }
}
