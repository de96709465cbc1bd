//! The dense primal-dual interior-point method of the reduced program with
//! exact spatial friction cones.
//!
//! The exact spatial second-order cone ([`SOC_SUPPORTED`]) is solved by a
//! dense primal-dual interior-point method on the same reduced program,
//! `min t` over `u = (z, t)` s.t. `G u + s = h`, `s in K`, where `G`, `h` are
//! the LP rows above: the `2 M` torque rows are the nonnegative part of `K`,
//! and each contact's three friction rows `(mu f_n, f_t1, f_t2)` one
//! second-order cone `SOC(3)`.
//!
//! - Initial point: least-squares `x`, least-norm `z` (`G^T z = -e_t`), both
//!   shifted into the cone as in CVXOPT. Always the same, so the answer is a
//!   pure function of (grasp, vertex). The vertex-independent part (the
//!   identity-scaled QR of `G` and the shifted `z`) is computed at a grasp's
//!   first solve and kept for its other vertices ([`StartCache`]).
//! - Iteration: infeasible-start Mehrotra predictor-corrector with
//!   Nesterov-Todd scaling; the Newton system `G^T W^-2 G dx = r` is solved
//!   through a Householder QR of `W^-1 G` (`(2 M + 3 L) x (k + 1)`, no normal
//!   equations: their squared conditioning fails near the optimum); step
//!   0.99 of the way to the boundary; at most [`IPM_MAX_ITER`] iterations.
//!   No allocation (buffers in [`Reduced`]).
//! - Polish: an interior-point method alone is limited to ~1e-8 here (a
//!   contact sliding on its cone edge has `s` and `z` both converging to the
//!   boundary, and `s_0 - |s_1|` ~ gap^2 is lost to cancellation, as in
//!   clarabel). Once the residuals are below [`IPM_POLISH_AT`], the active
//!   set is guessed (torque rows with `s_i < z_i` relative to their scales;
//!   cones at their apex, on their boundary, or inactive) and its KKT
//!   conditions (stationarity `e_t + sum y_i g_i + sum gamma_c grad phi_c =
//!   0` with `phi_c = |s_c1| - s_c0`, active rows and cones met) solved by
//!   Newton's method with a relative `POLISH_REG` static regularisation
//!   (the optimal `z` of a min-max program is often not unique; the fixed
//!   points are still exactly the KKT points). The result is accepted only
//!   if verified: every row and cone primal feasible (`POLISH_FEAS` of the
//!   rounding scale), multipliers in their dual cones (`POLISH_DUAL`),
//!   stationarity at rounding level (`POLISH_STAT`), no solution "at
//!   infinity" (`HUGE_SOLUTION`). The convex program's KKT conditions then
//!   certify the optimum; `rho` = the largest torque of the polished `z`.
//!   If no polish verifies, only a fully converged iterate (residuals below
//!   [`IPM_TOL`] = 1e-12) is accepted.
//! - Infeasibility: when `h . z < 0` and `|G^T z| <= IPM_CERT_TRY |h . z|`
//!   (or the iteration stalls), the friction part `y` of `z` is tried as a
//!   Farkas certificate (`y in K`, `S^T y = 0`, `s_p . y < 0`): projected
//!   exactly onto `S^T y = 0` (least squares) and into the cones, it must
//!   keep `s_p . y < -LP_INFEAS sum |s_p,i y_i|` with a residual
//!   `|S^T y|_j <= IPM_CERT_RES |s_p . y| max_i |S_ij| / max_i |s_p,i|` (a
//!   feasible `z` would need terms ~1e12 times the data).
//! - Anything else (iteration limit, a point leaving the cone interior in
//!   rounding without a verified polish or certificate) returns a
//!   [`Fallback`] and clarabel decides.
//!
//! # Verification
//!
//! Differential tests (this module): 100,000 random linear-cone solves and
//! 20,000 spatial second-order-cone solves against clarabel (feasibility
//!
//! # What is deterministic
//!
//! The initial point is a function of the data, the only state carried from
//! one vertex to the next is a function of the grasp (the start and the
//! certificates' range basis, both forgotten by [`Ipm::reset_grasp`]) and
//! every loop has a fixed order: the answer is a pure function of (grasp,
//! vertex), bit-identical on every thread.
//!
//! Files: the iteration (this file), the cone algebra and scaling
//! (`cone.rs`), the Newton systems (`newton.rs`), the polish (`polish.rs`),
//! the infeasibility certificates (`certificate.rs`).

mod certificate;
mod cone;
mod newton;
mod polish;

use super::{Fallback, ReducedValue};

/// Iteration cap of the second-order-cone interior-point method.
pub const IPM_MAX_ITER: usize = 60;
/// Convergence of the interior-point method: primal and dual residuals and
/// the duality gap, each relative to its rounding scale.
pub const IPM_TOL: f64 = 1e-12;
/// The active-set polish is tried once the interior-point residuals are
/// below this level (and when the iteration stalls below `IPM_POLISH_STALL`).
pub const IPM_POLISH_AT: f64 = 1e-6;
/// See [`IPM_POLISH_AT`].
pub const IPM_POLISH_STALL: f64 = 1e-4;
/// Cones with `s_c0 <= POLISH_APEX * scale` are guessed at their apex, with
/// `z_c0 <= POLISH_APEX * scale` inactive, else on their boundary.
pub const POLISH_APEX: f64 = 1e-6;
/// Static regularisation of the polish's KKT matrix (relative).
const POLISH_REG: f64 = 1e-9;
/// Newton iterations of the polish.
const POLISH_ITER: usize = 8;
/// Polished primal rows / cones: violation `<= POLISH_FEAS` times the
/// rounding scale.
pub const POLISH_FEAS: f64 = 1e-11;
/// Polished multipliers: `>= -POLISH_DUAL` times the largest.
pub const POLISH_DUAL: f64 = 1e-9;
/// Polished stationarity: residual `<= POLISH_STAT` times its scale.
pub const POLISH_STAT: f64 = 1e-11;
/// A dual iterate is tried as an infeasibility certificate once
/// `||G^T y||_inf <= IPM_CERT_TRY * |h . y|`.
pub const IPM_CERT_TRY: f64 = 1e-3;
/// A verified certificate leaves a residual `|S^T y|_j <= IPM_CERT_RES *
/// |h . y| * max_i |S_ij| / max_i |h_i|` (a feasible point would need terms
/// `1 / IPM_CERT_RES` times the data).
pub const IPM_CERT_RES: f64 = 1e-12;
/// Fraction of the step to the boundary taken.
const IPM_STEP: f64 = 0.99;

/// Dense primal-dual interior-point method for the reduced second-order
/// cone program `min t, G u + s = h, s in K` (`K` = `nl` nonnegative rows,
/// then `nc` second-order cones of dimension 3), with its work buffers.
#[derive(Clone, Debug)]
pub(super) struct Ipm {
    nl: usize,
    nc: usize,
    rows: usize,
    n: usize,
    x: Vec<f64>,
    dx: Vec<f64>,
    rx: Vec<f64>,
    /// Rounding scales of `rx` (work).
    rxs: Vec<f64>,
    bx: Vec<f64>,
    s: Vec<f64>,
    z: Vec<f64>,
    lam: Vec<f64>,
    ds: Vec<f64>,
    dz: Vec<f64>,
    dst: Vec<f64>,
    dzt: Vec<f64>,
    dsa: Vec<f64>,
    dza: Vec<f64>,
    rz: Vec<f64>,
    bz: Vec<f64>,
    bs: Vec<f64>,
    q: Vec<f64>,
    t1: Vec<f64>,
    /// Linear rows: `w_i = sqrt(s_i / z_i)`.
    w: Vec<f64>,
    /// Cones: `W` and `W^-1` (3 x 3 row-major each).
    wm: Vec<f64>,
    wi: Vec<f64>,
    /// `W^-1 G` (rows x n).
    gs: Vec<f64>,
    /// Householder QR of `gs` (reflectors and R), R's diagonal, reflector
    /// factors, and `Q^T` work.
    qr: Vec<f64>,
    rdiag: Vec<f64>,
    hbeta: Vec<f64>,
    qt: Vec<f64>,
    /// Certificate work (3 nc).
    y: Vec<f64>,
    /// Orthonormal basis of the range of the friction rows `S` (up to `k`
    /// vectors of length 3 nc, one after the other) and its size; `None`
    /// until the first certificate of the grasp needs it (a function of `G`
    /// only, so computing it once per grasp changes no answer).
    cq: Vec<f64>,
    cq_rank: Option<usize>,
    /// Polish: equality rows, boundary cones, KKT system and its work.
    eq: Vec<usize>,
    bnd: Vec<usize>,
    kkt_cap: usize,
    kkt: Vec<f64>,
    ppiv: Vec<usize>,
    ptmp: Vec<f64>,
    pu: Vec<f64>,
    pm: Vec<f64>,
    pf: Vec<f64>,
    pd: Vec<f64>,
    /// Largest of the relative residuals and gap of the current iterate.
    rel: f64,
    /// The part of the initial point that does not depend on the vertex,
    /// kept for the loaded grasp ([`StartCache`]).
    start: StartCache,
}

/// What every solve of one grasp starts from, whatever the vertex: the
/// factor of `G` under the identity scaling (`gs`, `qr`, `rdiag`, `hbeta`
/// as [`Ipm::factor`] leaves them) and the least-norm dual point `z`
/// (`G^T z = -e_t`, shifted into the cone). Both are functions of the
/// grasp's matrix only (the identity scaling and a zero right-hand side
/// `q`, `bz`), so keeping them from the grasp's first solve gives every
/// later solve the same bits as computing them again; [`Ipm::reset_grasp`]
/// forgets them.
#[derive(Clone, Debug, Default)]
struct StartCache {
    /// `None`: not computed for this grasp; `Some(false)`: the factor is
    /// singular (every solve declines).
    state: Option<bool>,
    gs: Vec<f64>,
    qr: Vec<f64>,
    rdiag: Vec<f64>,
    hbeta: Vec<f64>,
    z: Vec<f64>,
}

impl Ipm {
    pub(in crate::reduced) fn new(nl: usize, nc: usize, n: usize) -> Self {
        let rows = nl + 3 * nc;
        let v = |len: usize| vec![0.0; len];
        Ipm {
            nl,
            nc,
            rows,
            n,
            x: v(n),
            dx: v(n),
            rx: v(n),
            rxs: v(n),
            bx: v(n),
            s: v(rows),
            z: v(rows),
            lam: v(rows),
            ds: v(rows),
            dz: v(rows),
            dst: v(rows),
            dzt: v(rows),
            dsa: v(rows),
            dza: v(rows),
            rz: v(rows),
            bz: v(rows),
            bs: v(rows),
            q: v(rows),
            t1: v(rows),
            w: v(nl),
            wm: v(9 * nc),
            wi: v(9 * nc),
            gs: v(rows * n),
            qr: v(rows * n),
            rdiag: v(n),
            hbeta: v(n),
            qt: v(rows),
            y: v(3 * nc),
            cq: v(3 * nc * n),
            cq_rank: None,
            rel: f64::INFINITY,
            eq: Vec::with_capacity(rows),
            bnd: Vec::with_capacity(nc),
            kkt_cap: n + rows,
            kkt: v((n + rows) * (n + rows)),
            ppiv: vec![0; n + rows],
            ptmp: v(n + rows),
            pu: v(n),
            pm: v(rows),
            pf: v(n + rows),
            pd: v(n + rows),
            start: StartCache::default(),
        }
    }

    /// Makes this method ready for a new grasp with `nl` linear rows, `nc`
    /// cones and `n` variables: the same as [`Ipm::new`] for the solves
    /// that follow. Of the state, only the certificates' range basis
    /// (`cq_rank`) and the start ([`StartCache`]) are functions of the
    /// grasp, and they are forgotten; every other buffer is written by each
    /// solve before it is read. Keeps the buffers when the shape is the
    /// same (no allocation), else builds anew.
    pub(in crate::reduced) fn reset_grasp(&mut self, nl: usize, nc: usize, n: usize) {
        if (self.nl, self.nc, self.n) == (nl, nc, n) {
            self.cq_rank = None;
            self.start.state = None;
            self.start.z.clear();
            self.rel = f64::INFINITY;
        } else {
            *self = Ipm::new(nl, nc, n);
        }
    }

    /// [`Ipm::factor`] of `g` under the identity scaling (set by the
    /// caller), from the grasp's [`StartCache`] after its first solve.
    fn start_factor(&mut self, g: &[f64]) -> bool {
        let len = self.rows * self.n;
        let c = &mut self.start;
        match c.state {
            Some(true) => {
                self.gs[..len].copy_from_slice(&c.gs);
                self.qr[..len].copy_from_slice(&c.qr);
                self.rdiag.copy_from_slice(&c.rdiag);
                self.hbeta.copy_from_slice(&c.hbeta);
                true
            }
            Some(false) => false,
            None => {
                let ok = self.factor(g);
                let c = &mut self.start;
                c.state = Some(ok);
                if ok {
                    for (dst, src) in [
                        (&mut c.gs, &self.gs[..len]),
                        (&mut c.qr, &self.qr[..len]),
                        (&mut c.rdiag, &self.rdiag[..]),
                        (&mut c.hbeta, &self.hbeta[..]),
                    ] {
                        dst.clear();
                        dst.extend_from_slice(src);
                    }
                }
                ok
            }
        }
    }

    /// The initial dual point: the least-norm `z` with `G^T z = -e_t`
    /// (Newton system under the identity scaling, with `q = 0` set by the
    /// caller), shifted into the cone; from the grasp's [`StartCache`] once
    /// computed. Leaves `bx`, `bz` and the Newton outputs unspecified
    /// (each iteration writes them before reading).
    fn start_z(&mut self) {
        if !self.start.z.is_empty() {
            self.z.copy_from_slice(&self.start.z);
            return;
        }
        self.bx.fill(0.0);
        self.bx[self.n - 1] = -1.0;
        self.bz.fill(0.0);
        self.newton(); // G^T dz = -c, dz least norm
        self.z.copy_from_slice(&self.dz);
        let mut z = std::mem::take(&mut self.z);
        self.shift_interior(&mut z);
        self.z = z;
        self.start.z.clear();
        self.start.z.extend_from_slice(&self.z);
    }

    /// The primal point `u = (z, t)` of the last optimal solve.
    pub(in crate::reduced) fn x(&self) -> &[f64] {
        &self.x
    }

    /// Solves `min x[n-1]` s.t. `g x + s = h`, `s in K` (`g` row-major rows x
    /// n, `mag` = rounding scales of `h`). The answer is a function of the
    /// data only (fixed initial point, no state carried over).
    pub(in crate::reduced) fn solve(
        &mut self,
        g: &[f64],
        h: &[f64],
        mag: &[f64],
    ) -> (ReducedValue, usize) {
        let (n, rows, nl, nc) = (self.n, self.rows, self.nl, self.nc);
        let deg = (nl + nc) as f64;
        // Initial point (identity scaling): least squares x, least-norm z.
        self.identity_scaling();
        if !self.start_factor(g) {
            return (ReducedValue::Fallback(Fallback::SingularBasis), 0);
        }
        self.bx.fill(0.0);
        self.bz.copy_from_slice(h);
        self.q.fill(0.0);
        self.newton(); // dx = argmin |G dx - h|, dzt = G dx - h
        self.x.copy_from_slice(&self.dx);
        for i in 0..rows {
            self.s[i] = -self.dzt[i];
        }
        self.start_z();
        let mut s = std::mem::take(&mut self.s);
        self.shift_interior(&mut s);
        self.s = s;
        let hmag = mag.iter().fold(f64::MIN_POSITIVE, |m, x| m.max(*x));
        let mut polish_at = IPM_POLISH_AT;
        for it in 0..IPM_MAX_ITER {
            // Residuals and their scales.
            let (s, x, z) = (&self.s, &self.x, &self.z);
            // Primal rz = G x + s - h; dual rx = G^T z + e_t.
            let (pres, pscale) = primal_residuals(&mut self.rz, hmag, g, x, s, h, rows, n);
            let (dres, dscale) = dual_residuals(&mut self.rx, &mut self.rxs, g, z, rows, n);
            let gap: f64 = self.s.iter().zip(&self.z).map(|(a, b)| a * b).sum();
            let pcost = self.x[n - 1];
            let dcost: f64 = -h.iter().zip(&self.z).map(|(a, b)| a * b).sum::<f64>();
            self.rel = (pres / pscale)
                .max(dres / dscale)
                .max(gap / pcost.abs().max(dcost.abs()).max(hmag));
            if !self.rel.is_finite()
                || self
                    .x
                    .iter()
                    .chain(&self.s)
                    .chain(&self.z)
                    .any(|v| !v.is_finite())
            {
                self.rel = f64::INFINITY;
                return (ReducedValue::Fallback(Fallback::SingularBasis), it);
            }
            if self.rel <= polish_at {
                if let Some(t) = self.polish(g, h, mag) {
                    self.x.copy_from_slice(&self.pu[..n]);
                    return (ReducedValue::Optimal(t), it);
                }
                // Next attempt after two more digits.
                polish_at = self.rel * 1e-2;
            }
            if self.rel <= IPM_TOL {
                return (self.optimal(g, h, mag), it);
            }
            if dcost > 0.0 {
                // h . z < 0: a candidate certificate.
                let hz = -dcost;
                let cres = gtz_max_abs(&self.rx, g, &self.z, rows, n);
                if cres <= IPM_CERT_TRY * hz.abs() && self.certify(g, h) {
                    return (ReducedValue::Infeasible, it);
                }
            }
            if !self.nt_scaling() || !self.factor(g) {
                return (self.stalled(g, h, mag, Fallback::SingularBasis), it);
            }
            let mu = gap / deg;
            // Affine (predictor) direction.
            for j in 0..n {
                self.bx[j] = -self.rx[j];
            }
            for i in 0..rows {
                self.bz[i] = -self.rz[i];
                self.q[i] = -self.lam[i];
            }
            self.newton();
            self.dsa.copy_from_slice(&self.dst);
            self.dza.copy_from_slice(&self.dzt);
            let a_aff = self
                .max_step(&self.s, &self.ds)
                .min(self.max_step(&self.z, &self.dz))
                .min(1.0);
            let mut gap_aff = 0.0;
            for i in 0..rows {
                gap_aff += (self.s[i] + a_aff * self.ds[i]) * (self.z[i] + a_aff * self.dz[i]);
            }
            let sigma = (gap_aff / gap).clamp(0.0, 1.0).powi(3);
            // Combined direction: bs = -lam o lam - dsa o dza + sigma mu e.
            for i in 0..nl {
                self.bs[i] = -self.lam[i] * self.lam[i] - self.dsa[i] * self.dza[i] + sigma * mu;
            }
            for c in 0..nc {
                let o = nl + 3 * c;
                let (l, a, b) = (
                    &self.lam[o..o + 3],
                    &self.dsa[o..o + 3],
                    &self.dza[o..o + 3],
                );
                let ll0 = l[0] * l[0] + l[1] * l[1] + l[2] * l[2];
                let ab0 = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
                let v = [
                    -ll0 - ab0 + sigma * mu,
                    -2.0 * l[0] * l[1] - (a[0] * b[1] + b[0] * a[1]),
                    -2.0 * l[0] * l[2] - (a[0] * b[2] + b[0] * a[2]),
                ];
                self.bs[o..o + 3].copy_from_slice(&v);
            }
            self.lam_div();
            self.newton();
            let a = (IPM_STEP
                * self
                    .max_step(&self.s, &self.ds)
                    .min(self.max_step(&self.z, &self.dz)))
            .min(1.0);
            for j in 0..n {
                self.x[j] += a * self.dx[j];
            }
            for i in 0..rows {
                self.s[i] += a * self.ds[i];
                self.z[i] += a * self.dz[i];
            }
        }
        (
            self.stalled(g, h, mag, Fallback::AmbiguousInfeasibility),
            IPM_MAX_ITER,
        )
    }

    /// No convergence: infeasible if the dual iterate is a verified
    /// certificate, else `why` (clarabel decides).
    fn stalled(&mut self, g: &[f64], h: &[f64], mag: &[f64], why: Fallback) -> ReducedValue {
        if self.rel <= IPM_POLISH_STALL && self.rel > IPM_POLISH_AT {
            if let Some(t) = self.polish(g, h, mag) {
                self.x.copy_from_slice(&self.pu[..self.n]);
                return ReducedValue::Optimal(t);
            }
        }
        let hz: f64 = h.iter().zip(&self.z).map(|(a, b)| a * b).sum();
        if hz < 0.0 && self.certify(g, h) {
            ReducedValue::Infeasible
        } else {
            ReducedValue::Fallback(why)
        }
    }
}

/// Fills `out[i] = v0_i + sum_t p_it` (terms in order) and returns
/// `(max_i |out[i]|, max(scale0, max_i (sc0_i + sum_t |p_it|)))`, where
/// `init(i) = (v0_i, sc0_i)` and `terms(i)` yields the `p_it`: the
/// residual loop that [`primal_residuals`] and [`dual_residuals`] replaced
/// in the solver, kept as their tests' reference.
#[cfg(test)]
fn residuals<I: Iterator<Item = f64>>(
    out: &mut [f64],
    scale0: f64,
    init: impl Fn(usize) -> (f64, f64),
    terms: impl Fn(usize) -> I,
) -> (f64, f64) {
    let (mut res, mut scale) = (0.0f64, scale0);
    for (i, o) in out.iter_mut().enumerate() {
        let (mut v, mut sc) = init(i);
        for p in terms(i) {
            v += p;
            sc += p.abs();
        }
        *o = v;
        res = res.max(v.abs());
        scale = scale.max(sc);
    }
    (res, scale)
}

/// The dual residual `rx = G^T z + e_t` with its rounding scales `sc`:
/// what `residuals` (the tests' reference) computes with `init(j) = (e_j, e_j)` (`e` = the last
/// unit vector) and `terms(j) = (g_ij z_i for i in 0..rows)`, bit for bit
/// (every `rx_j` and `sc_j` sums its terms in increasing `i`), with the
/// `n` sums accumulated side by side in one pass over the rows of `g`
/// (row-major) instead of `n` strided passes.
fn dual_residuals(
    rx: &mut [f64],
    sc: &mut [f64],
    g: &[f64],
    z: &[f64],
    rows: usize,
    n: usize,
) -> (f64, f64) {
    let (rx, sc) = (&mut rx[..n], &mut sc[..n]);
    rx.fill(0.0);
    sc.fill(0.0);
    rx[n - 1] = 1.0;
    sc[n - 1] = 1.0;
    for (row, &zi) in g[..rows * n].chunks_exact(n).zip(&z[..rows]) {
        for ((v, s), &gij) in rx.iter_mut().zip(sc.iter_mut()).zip(row) {
            let p = gij * zi;
            *v += p;
            *s += p.abs();
        }
    }
    let (mut res, mut scale) = (0.0f64, 1.0f64);
    for (v, s) in rx.iter().zip(sc.iter()) {
        res = res.max(v.abs());
        scale = scale.max(*s);
    }
    (res, scale)
}

/// The primal residual `rz = G x + s - h` with its rounding scales: what
/// `residuals` (tests) computes with `init(i) = (s_i - h_i, |h_i| + |s_i|)`
/// and `terms(i) = (g_ij x_j for j in 0..n)`, bit for bit (each row sums
/// its terms in increasing `j`, the maxima run over the rows in increasing
/// `i`), as plain loops over the rows of `g` (no closures, no bounds
/// checks in the inner loop).
#[allow(clippy::too_many_arguments)]
fn primal_residuals(
    rz: &mut [f64],
    scale0: f64,
    g: &[f64],
    x: &[f64],
    s: &[f64],
    h: &[f64],
    rows: usize,
    n: usize,
) -> (f64, f64) {
    let (mut res, mut scale) = (0.0f64, scale0);
    let x = &x[..n];
    for (((row, o), &si), &hi) in g[..rows * n]
        .chunks_exact(n)
        .zip(&mut rz[..rows])
        .zip(&s[..rows])
        .zip(&h[..rows])
    {
        let (mut v, mut sc) = (si - hi, hi.abs() + si.abs());
        for (gij, xj) in row.iter().zip(x) {
            let p = gij * xj;
            v += p;
            sc += p.abs();
        }
        *o = v;
        res = res.max(v.abs());
        scale = scale.max(sc);
    }
    (res, scale)
}

/// `max_j |(G^T z)_j|` given `rx = G^T z + e_t` from [`dual_residuals`]
/// (same `z`): for `j < n - 1`, `rx_j` is the sum `sum_i g_ij z_i` (in
/// increasing `i`, from `+0`), whose absolute value is that of the same
/// sum started from `-0` (`Iterator::sum`'s start: the two running sums
/// are equal or both zeros); only the last column's sum is computed here.
/// Bit for bit the strided loop over every column (`tests`).
fn gtz_max_abs(rx: &[f64], g: &[f64], z: &[f64], rows: usize, n: usize) -> f64 {
    let last: f64 = (0..rows).map(|i| g[i * n + n - 1] * z[i]).sum();
    rx[..n - 1]
        .iter()
        .chain(std::iter::once(&last))
        .fold(0.0f64, |m, v| m.max(v.abs()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gtz_max_abs_is_the_strided_loop_bit_for_bit() {
        // Signed zeros in g and z (columns summing to -0 or +0), NaN and
        // infinite entries, the IPM's shapes.
        let mut rng = crate::synth::SplitMix64::new(31);
        let mut zero_sums = 0;
        for (rows, n) in [(33, 7), (27, 4), (21, 1), (12, 3)] {
            for t in 0..300 {
                let g: Vec<f64> = (0..rows * n)
                    .map(|i| match (i + t) % 13 {
                        0 => -0.0,
                        1 | 2 if t % 4 == 0 => 0.0,
                        3 if t == 77 => f64::NAN,
                        4 if t == 91 => f64::INFINITY,
                        _ if t % 4 == 1 && i % n == 0 => -0.0,
                        _ => rng.range(-1.0, 1.0) * 10f64.powi((t % 7) as i32 - 3),
                    })
                    .collect();
                let z: Vec<f64> = (0..rows)
                    .map(|i| {
                        if (i + t) % 9 == 0 {
                            -0.0
                        } else {
                            rng.range(0.0, 2.0)
                        }
                    })
                    .collect();
                let mut want = 0.0f64;
                for j in 0..n {
                    let v: f64 = (0..rows).map(|i| g[i * n + j] * z[i]).sum();
                    zero_sums += usize::from(v == 0.0);
                    want = want.max(v.abs());
                }
                let (mut rx, mut sc) = (vec![0.0; n], vec![0.0; n]);
                dual_residuals(&mut rx, &mut sc, &g, &z, rows, n);
                let got = gtz_max_abs(&rx, &g, &z, rows, n);
                assert_eq!(got.to_bits(), want.to_bits(), "{rows}x{n} case {t}");
            }
        }
        assert!(zero_sums > 0);
    }

    #[test]
    fn primal_residuals_are_the_generic_residuals_bit_for_bit() {
        // Against `residuals` (the loop it replaced): every output and both
        // maxima; signed zeros, NaN and infinite entries.
        let mut rng = crate::synth::SplitMix64::new(57);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        for (rows, n) in [(33, 7), (27, 4), (21, 1), (50, 12), (3, 2)] {
            for t in 0..300 {
                let val = |rng: &mut crate::synth::SplitMix64, i: usize| match (i + t) % 17 {
                    0 => -0.0,
                    1 => 0.0,
                    2 if t == 41 => f64::NAN,
                    3 if t == 53 => f64::NEG_INFINITY,
                    4 if t == 29 => f64::INFINITY,
                    _ => rng.range(-1.0, 1.0) * 10f64.powi((t % 9) as i32 - 4),
                };
                let g: Vec<f64> = (0..rows * n).map(|i| val(&mut rng, i)).collect();
                let x: Vec<f64> = (0..n).map(|i| val(&mut rng, i + 5)).collect();
                let s: Vec<f64> = (0..rows).map(|i| val(&mut rng, i + 7)).collect();
                let h: Vec<f64> = (0..rows).map(|i| val(&mut rng, i + 11)).collect();
                let mut want = vec![0.0; rows];
                let (gr, xr) = (&g, &x);
                let (r0, s0) = residuals(
                    &mut want,
                    0.5,
                    |i| (s[i] - h[i], h[i].abs() + s[i].abs()),
                    |i| (0..n).map(move |j| gr[i * n + j] * xr[j]),
                );
                let mut got = vec![0.0; rows];
                let (r1, s1) = primal_residuals(&mut got, 0.5, &g, &x, &s, &h, rows, n);
                assert_eq!(
                    (r0.to_bits(), s0.to_bits()),
                    (r1.to_bits(), s1.to_bits()),
                    "{rows}x{n} case {t}"
                );
                assert_eq!(bits(&want), bits(&got), "{rows}x{n} case {t}");
            }
        }
    }

    #[test]
    fn dual_residuals_are_the_strided_residuals_bit_for_bit() {
        let mut s = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        for (rows, n) in [(33, 7), (27, 4), (21, 1), (50, 12)] {
            for t in 0..100 {
                let g: Vec<f64> = (0..rows * n)
                    .map(|i| {
                        if (i + t) % 7 == 0 {
                            0.0
                        } else {
                            next() * 10f64.powi((t % 9) as i32 - 4)
                        }
                    })
                    .collect();
                let z: Vec<f64> = (0..rows).map(|_| next().abs() * 1e3).collect();
                let mut want = vec![0.0; n];
                let (gr, zr) = (&g, &z);
                let (r0, s0) = residuals(
                    &mut want,
                    1.0,
                    |j| {
                        let e = if j == n - 1 { 1.0 } else { 0.0 };
                        (e, e)
                    },
                    |j| (0..rows).map(move |i| gr[i * n + j] * zr[i]),
                );
                let (mut got, mut sc) = (vec![0.0; n], vec![0.0; n]);
                let (r1, s1) = dual_residuals(&mut got, &mut sc, &g, &z, rows, n);
                assert_eq!((r0.to_bits(), s0.to_bits()), (r1.to_bits(), s1.to_bits()));
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&want), bits(&got));
            }
        }
    }
}
