//! The cone algebra of the interior-point method: the nonnegative rows and
//! the 3-dimensional second-order cones `SOC(3) = {x : x_0 >= |(x_1, x_2)|}`
//! of `K`, the Nesterov-Todd scaling `W` (with `W z = W^-1 s = lambda`),
//! the inverse Jordan product, step lengths to the boundary and the shift
//! of the initial point into the interior.

use super::Ipm;

#[inline]
pub(super) fn soc_sdet(x: &[f64]) -> f64 {
    let r = x[1].hypot(x[2]);
    let p = (x[0] - r) * (x[0] + r);
    if x[0] > r && p > 0.0 {
        p.sqrt()
    } else {
        0.0
    }
}

/// Largest `a >= 0` with `x + a d` in the 3-dimensional second-order cone
/// (`x` interior); `f64::INFINITY` if unbounded.
pub(super) fn soc_max_step(x: &[f64], d: &[f64]) -> f64 {
    let a = d[0] * d[0] - d[1] * d[1] - d[2] * d[2];
    let b = 2.0 * (x[0] * d[0] - x[1] * d[1] - x[2] * d[2]);
    let c = x[0] * x[0] - x[1] * x[1] - x[2] * x[2];
    let scale = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).max(f64::MIN_POSITIVE);
    if a.abs() <= 1e-14 * scale {
        // Nearly linear: c + b a = 0 (and the x0 + a d0 >= 0 branch).
        let mut best = f64::INFINITY;
        if b < 0.0 {
            best = -c / b;
        }
        if d[0] < 0.0 {
            best = best.min(-x[0] / d[0]);
        }
        return best;
    }
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        // f(a) > 0 everywhere (a > 0): the ray stays inside (d0 >= 0) or
        // cannot (d0 < 0 with a > 0 is impossible then).
        return if d[0] < 0.0 {
            -x[0] / d[0]
        } else {
            f64::INFINITY
        };
    }
    let sq = disc.sqrt();
    let qq = -0.5 * (b + b.signum() * sq);
    let (r1, r2) = if qq != 0.0 {
        (qq / a, c / qq)
    } else {
        (f64::INFINITY, f64::INFINITY)
    };
    let mut best = f64::INFINITY;
    for r in [r1, r2] {
        if r > 0.0 && r < best {
            best = r;
        }
    }
    if d[0] < 0.0 {
        best = best.min(-x[0] / d[0]);
    }
    best
}

impl Ipm {
    /// Identity scaling (initial point).
    pub(super) fn identity_scaling(&mut self) {
        self.w.fill(1.0);
        for c in 0..self.nc {
            let (wm, wi) = (
                &mut self.wm[9 * c..9 * c + 9],
                &mut self.wi[9 * c..9 * c + 9],
            );
            wm.fill(0.0);
            wi.fill(0.0);
            for a in 0..3 {
                wm[4 * a] = 1.0;
                wi[4 * a] = 1.0;
            }
        }
    }

    /// Nesterov-Todd scaling of the current `(s, z)` and `lambda = W z`;
    /// `false` if a point left the interior.
    pub(super) fn nt_scaling(&mut self) -> bool {
        // The linear rows: every row checked first, then the square roots
        // in a loop without exits (the compiler pairs its divisions and
        // square roots in vector instructions: correctly rounded, so the
        // same bits). On a point outside the interior nothing is written;
        // the caller then reads neither `w` nor `lam`.
        let nl = self.nl;
        let (s, z) = (&self.s[..nl], &self.z[..nl]);
        if !s.iter().zip(z).all(|(&s, &z)| s > 0.0 && z > 0.0) {
            return false;
        }
        for (((w, lam), &s), &z) in self.w[..nl]
            .iter_mut()
            .zip(&mut self.lam[..nl])
            .zip(s)
            .zip(z)
        {
            *w = (s / z).sqrt();
            *lam = (s * z).sqrt();
        }
        for c in 0..self.nc {
            let o = self.nl + 3 * c;
            let s = [self.s[o], self.s[o + 1], self.s[o + 2]];
            let z = [self.z[o], self.z[o + 1], self.z[o + 2]];
            let (sd, zd) = (soc_sdet(&s), soc_sdet(&z));
            if !(sd > 0.0 && zd > 0.0) {
                return false;
            }
            let beta = (sd / zd).sqrt();
            let sb = [s[0] / sd, s[1] / sd, s[2] / sd];
            let zb = [z[0] / zd, z[1] / zd, z[2] / zd];
            let gamma = ((1.0 + sb[0] * zb[0] + sb[1] * zb[1] + sb[2] * zb[2]) * 0.5).sqrt();
            let wb = [
                (sb[0] + zb[0]) / (2.0 * gamma),
                (sb[1] - zb[1]) / (2.0 * gamma),
                (sb[2] - zb[2]) / (2.0 * gamma),
            ];
            let f = 1.0 / (1.0 + wb[0]);
            let wm = &mut self.wm[9 * c..9 * c + 9];
            let blk = [
                wb[0],
                wb[1],
                wb[2],
                wb[1],
                1.0 + wb[1] * wb[1] * f,
                wb[1] * wb[2] * f,
                wb[2],
                wb[1] * wb[2] * f,
                1.0 + wb[2] * wb[2] * f,
            ];
            for (o2, b) in wm.iter_mut().zip(&blk) {
                *o2 = beta * b;
            }
            let wi = &mut self.wi[9 * c..9 * c + 9];
            for (idx, (o2, b)) in wi.iter_mut().zip(&blk).enumerate() {
                let sign = if idx == 1 || idx == 2 || idx == 3 || idx == 6 {
                    -1.0
                } else {
                    1.0
                };
                *o2 = sign * b / beta;
            }
            for a in 0..3 {
                self.lam[o + a] = (0..3).map(|b| self.wm[9 * c + 3 * a + b] * z[b]).sum();
            }
        }
        true
    }

    /// `out = W^-1 v` (`inv`) or `W v`, blockwise.
    pub(super) fn apply_w(&self, v: &[f64], out: &mut [f64], inv: bool) {
        let nl = self.nl;
        let rows = out[..nl].iter_mut().zip(&v[..nl]).zip(&self.w[..nl]);
        if inv {
            rows.for_each(|((o, &v), &w)| *o = v / w);
        } else {
            rows.for_each(|((o, &v), &w)| *o = v * w);
        }
        let m = if inv { &self.wi } else { &self.wm };
        for c in 0..self.nc {
            let o = self.nl + 3 * c;
            for a in 0..3 {
                out[o + a] = (0..3).map(|b| m[9 * c + 3 * a + b] * v[o + b]).sum();
            }
        }
    }
    /// `q = lambda^-1 <> bs` (inverse Jordan product).
    pub(super) fn lam_div(&mut self) {
        for i in 0..self.nl {
            self.q[i] = self.bs[i] / self.lam[i];
        }
        for c in 0..self.nc {
            let o = self.nl + 3 * c;
            let l = [self.lam[o], self.lam[o + 1], self.lam[o + 2]];
            let b = [self.bs[o], self.bs[o + 1], self.bs[o + 2]];
            let det = (l[0] - l[1].hypot(l[2])) * (l[0] + l[1].hypot(l[2]));
            let q0 = (l[0] * b[0] - l[1] * b[1] - l[2] * b[2]) / det;
            self.q[o] = q0;
            self.q[o + 1] = (b[1] - q0 * l[1]) / l[0];
            self.q[o + 2] = (b[2] - q0 * l[2]) / l[0];
        }
    }

    /// Largest step keeping `v + a dv` in the cone (`v` interior).
    pub(super) fn max_step(&self, v: &[f64], dv: &[f64]) -> f64 {
        let mut a = f64::INFINITY;
        for i in 0..self.nl {
            if dv[i] < 0.0 {
                a = a.min(-v[i] / dv[i]);
            }
        }
        for c in 0..self.nc {
            let o = self.nl + 3 * c;
            a = a.min(soc_max_step(&v[o..o + 3], &dv[o..o + 3]));
        }
        a
    }

    /// Shifts `v` into the interior: `v += (1 + a) e` if `a = min{a : v + a e
    /// in K} >= 0`.
    pub(super) fn shift_interior(&self, v: &mut [f64]) {
        let mut a = f64::NEG_INFINITY;
        for i in 0..self.nl {
            a = a.max(-v[i]);
        }
        for c in 0..self.nc {
            let o = self.nl + 3 * c;
            a = a.max(v[o + 1].hypot(v[o + 2]) - v[o]);
        }
        if a >= -1e-8 {
            let sh = 1.0 + a.max(0.0);
            for i in 0..self.nl {
                v[i] += sh;
            }
            for c in 0..self.nc {
                v[self.nl + 3 * c] += sh;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_scaling_is_the_row_loop_bit_for_bit() {
        // The loops nt_scaling and apply_w replaced, on the linear rows:
        // w_i = sqrt(s_i / z_i), lam_i = sqrt(s_i z_i), stopping at the
        // first row outside the interior; W^-1 v and W v row by row.
        let mut rng = crate::synth::SplitMix64::new(59);
        let (nl, nc) = (24, 3);
        let mut ipm = Ipm::new(nl, nc, 4);
        let (mut ok, mut refused) = (0, 0);
        for t in 0..2000 {
            let val = |rng: &mut crate::synth::SplitMix64| {
                rng.range(0.0, 1.0) * 10f64.powi(rng.range(-8.0, 8.0) as i32)
            };
            for i in 0..nl + 3 * nc {
                ipm.s[i] = val(&mut rng);
                ipm.z[i] = val(&mut rng);
            }
            for c in 0..nc {
                // Keep the cones interior.
                ipm.s[nl + 3 * c] += 1e9;
                ipm.z[nl + 3 * c] += 1e9;
            }
            if t % 5 == 0 {
                let i = t % nl;
                ipm.s[i] = [0.0, -0.0, -1.0, f64::NAN][t % 4];
            }
            let (mut w0, mut l0, mut want) = (vec![0.0; nl], vec![0.0; nl], true);
            for i in 0..nl {
                let (s, z) = (ipm.s[i], ipm.z[i]);
                if !(s > 0.0 && z > 0.0) {
                    want = false;
                    break;
                }
                w0[i] = (s / z).sqrt();
                l0[i] = (s * z).sqrt();
            }
            let got = ipm.nt_scaling();
            assert_eq!(want, got, "case {t}");
            if !got {
                refused += 1;
                continue;
            }
            ok += 1;
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&w0), bits(&ipm.w[..nl]), "case {t}");
            assert_eq!(bits(&l0), bits(&ipm.lam[..nl]), "case {t}");
            let v: Vec<f64> = (0..nl + 3 * nc).map(|_| rng.range(-1.0, 1.0)).collect();
            let mut out = vec![0.0; nl + 3 * nc];
            for inv in [true, false] {
                ipm.apply_w(&v, &mut out, inv);
                for i in 0..nl {
                    let w = if inv { v[i] / w0[i] } else { v[i] * w0[i] };
                    assert_eq!(w.to_bits(), out[i].to_bits(), "case {t} row {i}");
                }
            }
        }
        assert!(ok > 1000 && refused > 300, "{ok} {refused}");
    }

    #[test]
    fn nt_scaling_is_consistent() {
        let mut ipm = Ipm::new(1, 2, 2);
        ipm.s.copy_from_slice(&[0.5, 2.0, 0.3, -1.1, 1.5, 1.4, 0.2]);
        ipm.z
            .copy_from_slice(&[3.0, 1.0, -0.9, 0.2, 0.7, -0.1, 0.65]);
        assert!(ipm.nt_scaling());
        let (mut a, mut b) = (vec![0.0; 7], vec![0.0; 7]);
        ipm.apply_w(&ipm.z, &mut a, false);
        ipm.apply_w(&ipm.s, &mut b, true);
        for i in 0..7 {
            assert!((a[i] - b[i]).abs() < 1e-14, "{a:?} {b:?}");
            assert!((a[i] - ipm.lam[i]).abs() < 1e-14);
        }
        let mut c = vec![0.0; 7];
        ipm.apply_w(&a, &mut c, true);
        for i in 0..7 {
            assert!((c[i] - ipm.z[i]).abs() < 1e-14);
        }
    }
}
