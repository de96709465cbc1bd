//! The data of one grasp in the clarabel program: the grasp's matrices, the
//! raw and equilibrated values of `A` in the pattern's order, `q`, and the
//! right-hand side `b` of a vertex pair (raw and scaled), in preallocated
//! buffers (no allocation per grasp or per vertex once built).

use super::equilibrate::equilibrate;
use super::layout::{Layout, PatternKey, Src};
use crate::error::{Error, Result};
use crate::friction::friction_coefs;
use crate::instance::{check_vertex_dims, Sub2Instance, Sub2Result};
use crate::math::{DMat, DVec};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};

/// The current grasp and all buffers of one pattern.
pub(super) struct GraspData {
    /// The pattern.
    pub(super) key: PatternKey,
    /// Its layout.
    pub(super) lay: Layout,
    m_r: DMat,
    j: DMat,
    g: DMat,
    m_b: DMat,
    /// Friction row coefficients (`src/friction/`).
    coef: Vec<f64>,
    /// Unscaled values of `A` (layout order).
    raw: Vec<f64>,
    /// Equilibrated values `E A D`.
    pub(super) nz: Vec<f64>,
    /// Row scaling `E`.
    e: Vec<f64>,
    /// Column scaling `D` (the solution is `D x_scaled`).
    pub(super) dcol: Vec<f64>,
    ework: Vec<f64>,
    dwork: Vec<f64>,
    /// Scaled cost (`D e_t`).
    pub(super) q: Vec<f64>,
    /// Unscaled right-hand side of the last vertex.
    b_raw: Vec<f64>,
    /// Scaled right-hand side `E b_raw`.
    pub(super) b: Vec<f64>,
}

impl GraspData {
    /// Copies the grasp into the buffers and recomputes `A` (raw and scaled)
    /// and `q`. Shapes must match the pattern.
    pub(super) fn load(&mut self, inst: &Sub2Instance) {
        self.m_r.copy_from(&inst.m_r);
        self.j.copy_from(&inst.j);
        self.g.copy_from(&inst.g);
        self.m_b.copy_from(&inst.m_b);
        friction_coefs(inst, &mut self.coef);
        for (p, src) in self.lay.srcs.iter().enumerate() {
            self.raw[p] = match *src {
                Src::J { r, c } => self.j[(r, c)],
                Src::Mr { i, k, neg } => sign(neg) * self.m_r[(i, k)],
                Src::Jt { r, c, neg } => sign(neg) * self.j[(r, c)],
                Src::G { r, c } => self.g[(r, c)],
                Src::Fric { idx } => -self.coef[idx],
                Src::MinusOne => -1.0,
            };
        }
        equilibrate(
            &self.lay,
            &self.raw,
            &mut self.nz,
            &mut self.e,
            &mut self.dcol,
            &mut self.ework,
            &mut self.dwork,
        );
        self.q.fill(0.0);
        let nt = self.lay.n - 1;
        self.q[nt] = self.dcol[nt];
    }

    /// Builds the pattern of `inst` and loads it.
    pub(super) fn new(inst: &Sub2Instance) -> Self {
        let key = PatternKey::of(inst);
        let lay = Layout::new(&key);
        let (m, l, d, dd) = (key.m, key.l, key.d, key.dd);
        let nnz = lay.nnz();
        let fr = key.friction.rows_per_contact();
        let mut data = GraspData {
            m_r: DMat::zeros(m, m),
            j: DMat::zeros(l * d, m),
            g: DMat::zeros(dd, l * d),
            m_b: DMat::zeros(dd, dd),
            coef: vec![0.0; l * fr * d],
            raw: vec![0.0; nnz],
            nz: vec![0.0; nnz],
            e: vec![1.0; lay.rows],
            dcol: vec![1.0; lay.n],
            ework: vec![0.0; lay.rows],
            dwork: vec![0.0; lay.n],
            q: vec![0.0; lay.n],
            b_raw: vec![0.0; lay.rows],
            b: vec![0.0; lay.rows],
            key,
            lay,
        };
        data.load(inst);
        data
    }

    /// The equilibrated `A` as a clarabel matrix.
    fn scaled_matrix(&self) -> CscMatrix<f64> {
        CscMatrix::new(
            self.lay.rows,
            self.lay.n,
            self.lay.colptr.clone(),
            self.lay.rowval.clone(),
            self.nz.clone(),
        )
    }

    /// A new clarabel solver on the equilibrated program.
    pub(super) fn fresh_solver(
        &self,
        settings: &DefaultSettings<f64>,
    ) -> Result<DefaultSolver<f64>> {
        new_solver(
            &self.scaled_matrix(),
            &self.q,
            &self.b,
            &self.lay.cones,
            settings,
        )
    }

    /// Fills `b_raw` and `b` for one vertex pair.
    pub(super) fn fill_b(&mut self, r_dd: &DVec, w_d: &DVec, g_r: &DVec) {
        let (m, l, d, dd) = (self.key.m, self.key.l, self.key.d, self.key.dd);
        let ld = l * d;
        for col in 0..ld {
            let mut s = 0.0;
            for r in 0..dd {
                s += self.g[(r, col)] * r_dd[r];
            }
            self.b_raw[col] = s;
        }
        for r in 0..dd {
            let mut s = w_d[r];
            for k in 0..dd {
                s += self.m_b[(r, k)] * r_dd[k];
            }
            self.b_raw[ld + r] = s;
        }
        let up = ld + dd;
        for i in 0..m {
            self.b_raw[up + i] = -g_r[i];
            self.b_raw[up + m + i] = g_r[i];
        }
        self.b_raw[up + 2 * m..].fill(0.0);
        for ((b, &raw), &e) in self.b.iter_mut().zip(&self.b_raw).zip(&self.e) {
            *b = raw * e;
        }
    }
}

/// `-1` if `neg`, else `1`.
fn sign(neg: bool) -> f64 {
    if neg {
        -1.0
    } else {
        1.0
    }
}

/// A clarabel solver of `min q.x, A x + s = b, s in cones` (`P = 0`).
fn new_solver(
    a: &CscMatrix<f64>,
    q: &[f64],
    b: &[f64],
    cones: &[SupportedConeT<f64>],
    settings: &DefaultSettings<f64>,
) -> Result<DefaultSolver<f64>> {
    let p = CscMatrix::zeros((a.n, a.n));
    DefaultSolver::new(&p, q, a, b, cones, settings.clone())
        .map_err(|e| Error::Setup(e.to_string()))
}

impl GraspData {
    /// Sizes and finiteness of a vertex pair.
    pub(super) fn check_vertex(&self, r_dd: &DVec, w_d: &DVec, g_r: &DVec) -> Result<()> {
        check_vertex_dims(self.key.m, self.key.dd, r_dd, w_d, g_r)
    }

    /// Solves the unscaled problem (data of the last `fill_b`) with a fresh
    /// solver and `settings`. Returns (status, x).
    pub(super) fn solve_unscaled(
        &self,
        settings: &DefaultSettings<f64>,
    ) -> Result<(SolverStatus, Vec<f64>)> {
        let a = CscMatrix::new(
            self.lay.rows,
            self.lay.n,
            self.lay.colptr.clone(),
            self.lay.rowval.clone(),
            self.raw.clone(),
        );
        let mut q = vec![0.0; self.lay.n];
        q[self.lay.n - 1] = 1.0;
        let mut sol = new_solver(&a, &q, &self.b_raw, &self.lay.cones, settings)?;
        sol.solve();
        Ok((sol.solution.status, std::mem::take(&mut sol.solution.x)))
    }

    /// Splits an unscaled primal solution into a [`Sub2Result::Optimal`].
    pub(super) fn full_result(
        &self,
        x: &[f64],
        g_r: &DVec,
        rho: f64,
        reduced_accuracy: bool,
    ) -> Sub2Result {
        let (m, ld) = (self.key.m, self.key.l * self.key.d);
        let q_dd = DVec::from_column_slice(&x[..m]);
        let f = DVec::from_column_slice(&x[m..m + ld]);
        let tau = &self.m_r * &q_dd + self.j.tr_mul(&f) + g_r;
        Sub2Result::Optimal {
            rho,
            tau,
            f,
            q_dd,
            reduced_accuracy,
        }
    }
}
