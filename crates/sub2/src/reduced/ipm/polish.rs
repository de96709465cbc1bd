//! The active-set polish of the interior-point method and the value of a
//! converged iterate.
//!
//! An interior-point method alone is limited to ~1e-8 here (a contact
//! sliding on its cone edge loses `s_0 - |s_1|` ~ gap^2 to cancellation).
//! The polish guesses the active set from the iterate, solves its KKT
//! conditions by regularised Newton steps (LU, `dense/lu.rs`) and accepts
//! the point only if it verifies: primal feasible, multipliers in their
//! dual cones, stationarity at rounding level. The convex program's KKT
//! conditions then certify the optimum, which is why the answer is exact to
//! rounding rather than to an iteration tolerance.

use super::{Ipm, POLISH_APEX, POLISH_DUAL, POLISH_FEAS, POLISH_ITER, POLISH_REG, POLISH_STAT};
use crate::reduced::dense::lu::{lu_factor, lu_solve};
use crate::reduced::{Fallback, ReducedValue, HUGE_SOLUTION};

impl Ipm {
    /// Active-set polish: from the interior-point iterate, guesses the
    /// active torque rows, the cones at their apex (`s_c = 0`) and on their
    /// boundary (`s_c0 = |s_c1| > 0`), then solves the KKT conditions of
    /// that structure by Newton's method in full precision, and accepts the
    /// point only if it is verifiably optimal (primal feasible, multipliers
    /// dual feasible, stationarity at rounding level). `None` otherwise.
    pub(super) fn polish(&mut self, g: &[f64], h: &[f64], mag: &[f64]) -> Option<f64> {
        let (n, nl, nc) = (self.n, self.nl, self.nc);
        let sscale = mag.iter().fold(f64::MIN_POSITIVE, |a, x| a.max(*x));
        let zscale = self.z.iter().fold(f64::MIN_POSITIVE, |a, x| a.max(x.abs()));
        self.eq.clear();
        self.bnd.clear();
        for i in 0..nl {
            if self.s[i] / sscale < self.z[i] / zscale {
                self.eq.push(i);
            }
        }
        for c in 0..nc {
            let o = nl + 3 * c;
            // s ~ 0: apex; z ~ 0: inactive; else both on the boundary.
            if self.s[o] <= POLISH_APEX * sscale {
                self.eq.extend([o, o + 1, o + 2]);
            } else if self.z[o] > POLISH_APEX * zscale {
                self.bnd.push(c);
            }
        }
        let (ne, nb) = (self.eq.len(), self.bnd.len());
        let nk = n + ne + nb;
        if nk > self.kkt_cap {
            return None;
        }
        self.pu[..n].copy_from_slice(&self.x);
        for (q, &r) in self.eq.iter().enumerate() {
            self.pm[q] = self.z[r];
        }
        for (q, &c) in self.bnd.iter().enumerate() {
            self.pm[ne + q] = self.z[nl + 3 * c];
        }
        let mut fnorm_prev = f64::INFINITY;
        for _it in 0..POLISH_ITER {
            // Residual F and Jacobian K.
            self.kkt[..nk * nk].fill(0.0);
            self.pf[..nk].fill(0.0);
            self.pf[n - 1] = 1.0;
            for (q, &r) in self.eq.iter().enumerate() {
                let y = self.pm[q];
                let mut v = -h[r];
                for j in 0..n {
                    let gj = g[r * n + j];
                    v += gj * self.pu[j];
                    self.pf[j] += y * gj;
                    self.kkt[j * nk + n + q] = gj;
                    self.kkt[(n + q) * nk + j] = gj;
                }
                self.pf[n + q] = v;
            }
            for (q, &c) in self.bnd.iter().enumerate() {
                let o = nl + 3 * c;
                let mut sv = [0.0; 3];
                for a in 0..3 {
                    sv[a] = h[o + a] - (0..n).map(|j| g[(o + a) * n + j] * self.pu[j]).sum::<f64>();
                }
                let r = sv[1].hypot(sv[2]);
                if r.is_nan() || r <= 0.0 || sv[0] <= 0.0 {
                    return None;
                }
                let nn = [sv[1] / r, sv[2] / r];
                let gam = self.pm[ne + q];
                self.pf[n + ne + q] = r - sv[0];
                // grad phi = G_c^T (1, -n); Hessian G1^T (I - n n^T) G1 / r.
                for j in 0..n {
                    let gr = g[o * n + j] - nn[0] * g[(o + 1) * n + j] - nn[1] * g[(o + 2) * n + j];
                    self.pf[j] += gam * gr;
                    self.kkt[j * nk + n + ne + q] = gr;
                    self.kkt[(n + ne + q) * nk + j] = gr;
                }
                // (I - n n^T) = t t^T with t = (-n1, n0).
                for j in 0..n {
                    let tj = (-nn[1] * g[(o + 1) * n + j] + nn[0] * g[(o + 2) * n + j]) / r;
                    for p in 0..n {
                        let tp = -nn[1] * g[(o + 1) * n + p] + nn[0] * g[(o + 2) * n + p];
                        self.kkt[j * nk + p] += gam * tj * tp;
                    }
                }
            }
            let fnorm = self.pf[..nk].iter().fold(0.0f64, |a, x| a.max(x.abs()));
            if !fnorm.is_finite() {
                return None;
            }
            if fnorm >= fnorm_prev * 0.5 && fnorm <= 1e-13 * (1.0 + sscale) {
                break;
            }
            fnorm_prev = fnorm;
            // Static regularisation (quasi-definite; fixed points are
            // still exactly the KKT points): the optimal z of a min-max
            // program is often not unique (flat directions).
            let kmax = self.kkt[..nk * nk]
                .iter()
                .fold(0.0f64, |a, x| a.max(x.abs()));
            for i in 0..nk {
                self.kkt[i * nk + i] += if i < n { POLISH_REG } else { -POLISH_REG } * kmax;
            }
            if !lu_factor(nk, &mut self.kkt[..nk * nk], &mut self.ppiv[..nk]) {
                return None;
            }
            for i in 0..nk {
                self.pd[i] = -self.pf[i];
            }
            lu_solve(
                nk,
                &self.kkt[..nk * nk],
                &self.ppiv[..nk],
                &mut self.pd[..nk],
                &mut self.ptmp[..nk],
            );
            for j in 0..n {
                self.pu[j] += self.pd[j];
            }
            for q in 0..ne + nb {
                self.pm[q] += self.pd[n + q];
            }
        }
        self.polish_verify(g, h, mag)
    }

    /// Checks the polished point: KKT conditions at rounding level.
    pub(super) fn polish_verify(&self, g: &[f64], h: &[f64], mag: &[f64]) -> Option<f64> {
        let (n, nl, nc) = (self.n, self.nl, self.nc);
        let (ne, nb) = (self.eq.len(), self.bnd.len());
        let u = &self.pu[..n];
        let data = mag.iter().fold(f64::MIN_POSITIVE, |a, x| a.max(*x));
        // Primal: every row / cone, with the solution's own rounding scale.
        let mut terms = 0.0f64;
        for i in 0..self.rows {
            let t: f64 = (0..n).map(|j| (g[i * n + j] * u[j]).abs()).sum();
            terms = terms.max(t);
        }
        if !terms.is_finite() || terms > HUGE_SOLUTION * data {
            return None;
        }
        let row = |i: usize| {
            let mut v = h[i];
            let mut sc = mag[i];
            for j in 0..n {
                let p = g[i * n + j] * u[j];
                v -= p;
                sc += p.abs();
            }
            (v, sc)
        };
        for i in 0..nl {
            let (v, sc) = row(i);
            if v < -POLISH_FEAS * sc {
                return None;
            }
        }
        for c in 0..nc {
            let o = nl + 3 * c;
            let ((s0, m0), (s1, m1), (s2, m2)) = (row(o), row(o + 1), row(o + 2));
            if s0 - s1.hypot(s2) < -POLISH_FEAS * (m0 + m1 + m2) {
                return None;
            }
        }
        // Dual: multipliers in their cones; stationarity.
        let ymax = self.pm[..ne + nb]
            .iter()
            .fold(f64::MIN_POSITIVE, |a, x| a.max(x.abs()));
        let mut q = 0;
        while q < ne {
            let r = self.eq[q];
            if r < nl {
                if self.pm[q] < -POLISH_DUAL * ymax {
                    return None;
                }
                q += 1;
            } else {
                let (y0, y1, y2) = (self.pm[q], self.pm[q + 1], self.pm[q + 2]);
                if y0 - y1.hypot(y2) < -POLISH_DUAL * ymax {
                    return None;
                }
                q += 3;
            }
        }
        for q in 0..nb {
            if self.pm[ne + q] < -POLISH_DUAL * ymax {
                return None;
            }
        }
        // Stationarity residual (recomputed) against its scale.
        let mut st = [0.0f64; 16];
        let mut sc = [0.0f64; 16];
        if n > 16 {
            return None;
        }
        st[n - 1] = 1.0;
        sc[n - 1] = 1.0;
        for (q, &r) in self.eq.iter().enumerate() {
            for j in 0..n {
                let p = self.pm[q] * g[r * n + j];
                st[j] += p;
                sc[j] += p.abs();
            }
        }
        for (q, &c) in self.bnd.iter().enumerate() {
            let o = nl + 3 * c;
            let (s1, s2) = (row(o + 1).0, row(o + 2).0);
            let r = s1.hypot(s2);
            let (n0, n1) = (s1 / r, s2 / r);
            for j in 0..n {
                let gr = g[o * n + j] - n0 * g[(o + 1) * n + j] - n1 * g[(o + 2) * n + j];
                let p = self.pm[ne + q] * gr;
                st[j] += p;
                sc[j] += p.abs();
            }
        }
        for j in 0..n {
            if st[j].abs() > POLISH_STAT * sc[j] {
                return None;
            }
        }
        // Boundary cones on their boundary; equalities met.
        for &c in &self.bnd {
            let o = nl + 3 * c;
            let ((s0, m0), (s1, m1), (s2, m2)) = (row(o), row(o + 1), row(o + 2));
            if (s0 - s1.hypot(s2)).abs() > POLISH_FEAS * (m0 + m1 + m2) {
                return None;
            }
        }
        for &r in &self.eq {
            let (v, sc) = row(r);
            if v.abs() > POLISH_FEAS * sc {
                return None;
            }
        }
        let mut t = 0.0f64;
        for i in 0..nl {
            let v: f64 = -h[i] + (0..n - 1).map(|j| g[i * n + j] * u[j]).sum::<f64>();
            t = t.max(v.abs());
        }
        Some(t)
    }

    /// The converged primal point's value: `t` recomputed from `z` as the
    /// largest torque row (declines solutions "at infinity").
    pub(super) fn optimal(&self, g: &[f64], h: &[f64], mag: &[f64]) -> ReducedValue {
        let n = self.n;
        let data = mag.iter().fold(f64::MIN_POSITIVE, |a, x| a.max(*x));
        let mut terms = 0.0f64;
        for i in 0..self.rows {
            let t: f64 = (0..n).map(|j| (g[i * n + j] * self.x[j]).abs()).sum();
            terms = terms.max(t);
        }
        if !terms.is_finite() || self.x.iter().any(|x| !x.is_finite()) {
            return ReducedValue::Fallback(Fallback::SingularBasis);
        }
        if terms > HUGE_SOLUTION * data {
            return ReducedValue::Fallback(Fallback::HugeSolution);
        }
        // Torque rows i: (T_i, -1) u <= -tau_p,i, i.e. tau_i = -h_i + T_i z.
        let mut t = 0.0f64;
        for i in 0..self.nl {
            let v: f64 = -h[i] + (0..n - 1).map(|j| g[i * n + j] * self.x[j]).sum::<f64>();
            t = t.max(v.abs());
        }
        ReducedValue::Optimal(t)
    }
}
