//! Subproblem 2 (SPEC §3): one grasp, one object pose, one vertex pair.
//!
//! Variables `x = (q_dd [M], f [L d], t)`; the program is
//!
//! ```text
//! minimise t
//! subject to  -t <= (M_r q_dd + g_r + J^T f)_k <= t   for every joint k   (2M nonnegative rows)
//!             J q_dd = G^T r_dd                        (L d zero rows)
//!             G f    = M_B r_dd + w_d                  (D zero rows)
//!             f_c in the friction cone of contact c    (see below)
//! ```
//!
//! `f_c` is the force the finger applies **to the object** at contact `c`;
//! `n_c` is the unit contact normal pointing **into the object**, so the
//! normal force is `f_n = n_c . f_c >= 0` and the tangential part is
//! `f_t = f_c - f_n n_c`. Friction cones (Coulomb, `||f_t|| <= mu f_n`):
//!
//! - planar (`d = 2`): exact, two linear rows `mu f_n + f_t >= 0`,
//!   `mu f_n - f_t >= 0` with `f_t = t . f_c`, `t = (-n_y, n_x)`;
//! - spatial (`d = 3`), [`ConeKind::Exact`] (default): the second-order cone
//!   `(mu f_n, f_t1, f_t2) in SOC(3)` with the tangent basis of
//!   [`tangent_basis`];
//! - spatial, [`ConeKind::Pyramid`] (option, never the default): a `k`-facet
//!   pyramid, inscribed (edges on the true cone, as Kerr & Roth; conservative,
//!   rho >= exact) or circumscribed (facets tangent to the true cone; rho <=
//!   exact).
//!
//! The friction coefficients must be finite and `> 0` (a frictionless contact
//! cannot be written with the fixed row pattern used here: two rows cannot
//! describe the ray `f_t = 0, f_n >= 0`).
//!
//! # Kept solver, sparsity pattern and equilibration
//!
//! [`Sub2Solver`] keeps **one** clarabel solver per sparsity pattern (up to
//! [`MAX_KEPT_PATTERNS`]; e.g. one- and two-contact fingers alternating in a
//! sweep). A constraint matrix uses a fixed sparsity pattern with explicit
//! zeros, which depends only on `(M, L, d, D)`, the cone kind and the
//! optional [`FingerStructure`]: without
//! a structure the `M_r`, `J`, `J^T` and `G` blocks are stored dense; with one
//! only the per-finger blocks are stored (entries outside them must be exactly
//! zero). [`Sub2Solver::set_grasp`] refills the values in place
//! (`update_A`/`update_q`) when the pattern matches and rebuilds otherwise;
//! [`Sub2Solver::solve_value`] / [`Sub2Solver::solve`] refill `b`
//! (`update_b`) from preallocated buffers and solve — no allocation per solve
//! in steady state on the value path.
//!
//! Clarabel's own (Ruiz) equilibration is computed once at construction and
//! *reused* by `update_A`, which would make a refilled solver's answer depend
//! on the grasp that built it (and hence, in a parallel sweep, on thread
//! scheduling). This module therefore disables clarabel's equilibration and
//! applies the same algorithm itself (10 Ruiz inf-norm passes on `A`, scalings
//! clipped to `[1e-4, 1e4]`, SOC blocks rectified to their mean, exactly as
//! clarabel does when `P = 0`), recomputed at every `set_grasp`. The answer is
//! then a pure function of (grasp, vertex): a refilled solver returns
//! bit-for-bit what a fresh one returns (tested), which is what makes the
//! search deterministic for any thread count.
//!
//! Tuned clarabel settings (SPEC §7): `verbose(false)`,
//! `presolve_enable(false)`, `direct_solve_method("qdldl")`,
//! `iterative_refinement_enable(false)`, default tolerances (1e-8), plus
//! `equilibrate_enable(false)` as explained above.
//!
//! # Status handling
//!
//! - `Solved` → [`Sub2Value::Optimal`] with `reduced_accuracy = false`;
//!   `PrimalInfeasible` → [`Sub2Value::Infeasible`].
//! - Anything else triggers one deterministic fallback: a fresh clarabel
//!   solver with clarabel's *default* settings on the unscaled problem
//!   ([`solve_reference`]). Its `Solved` / `AlmostSolved` (reduced accuracy) /
//!   `(Almost)PrimalInfeasible` is taken; if it also fails, a tuned
//!   `AlmostSolved` is returned with `reduced_accuracy = true` and a tuned
//!   `AlmostPrimalInfeasible` as infeasible; otherwise
//!   [`Error::Solver`] is returned.

// Index loops mirror the block layout of the program; iterator forms would
// obscure the row/column bookkeeping.
#![allow(clippy::needless_range_loop)]

use crate::error::{Error, Result};
use crate::math::{DMat, DVec};
use crate::reduced::{Reduced, ReducedValue, SolverCheck};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use std::sync::Arc;

/// Where the facets of a polyhedral friction pyramid sit relative to the
/// exact (circular) cone.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum PyramidPlacement {
    /// Edges on the exact cone (Kerr & Roth, the paper): the pyramid is inside
    /// the cone, so the optimal value is `>=` the exact one.
    Inscribed,
    /// Facets tangent to the exact cone: the pyramid contains the cone, so the
    /// optimal value is `<=` the exact one.
    Circumscribed,
}

/// Friction cone model of the spatial contacts (`d = 3`). Planar contacts
/// (`d = 2`) always use the exact 2-edge cone and ignore this setting.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum ConeKind {
    /// Exact cone: second-order cone spatially, 2 edges planar (default).
    #[default]
    Exact,
    /// Polyhedral pyramid with `edges >= 3` facets (option, never default).
    /// Facet `i` has outward tangent direction at angle
    /// `(2 i + 1) pi / edges` in the [`tangent_basis`] plane.
    Pyramid {
        /// Number of facets (= number of edges), `>= 3`.
        edges: usize,
        /// Inscribed or circumscribed.
        placement: PyramidPlacement,
    },
}

/// Optional per-finger block structure of a grasp, used to keep the sparsity
/// pattern small: joints are numbered finger by finger, `M_r` is block
/// diagonal by finger, and the rows of `J` of contact `c` are non-zero only in
/// the columns of the joints of finger `contact_finger[c]`.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct FingerStructure {
    /// Number of joints of each finger, in joint order (sum = M).
    pub joints: Vec<usize>,
    /// Finger index of each contact (length L).
    pub contact_finger: Vec<usize>,
}

/// The matrices of one grasp at one object pose (everything of Subproblem 2
/// that does not change with the vertex pair).
///
/// Sizes: `M` joints, `L` contacts, contact force dimension `d` (2 planar, 3
/// spatial), object wrench dimension `D` (3 planar: `fx, fy, mz`; 6 spatial:
/// force then moment).
#[derive(Clone, Debug, PartialEq)]
pub struct Sub2Instance {
    /// Finger inertia matrix `M_r`, `M x M` (kg m^2).
    pub m_r: DMat,
    /// Contact Jacobian `J`, `(L d) x M` (m/rad): rows of contact `c` are
    /// `c d .. c d + d`, giving the contact point velocity in W.
    pub j: DMat,
    /// Grasp matrix `G`, `D x (L d)`: `G f` is the wrench the fingers apply
    /// to the object (N, N m).
    pub g: DMat,
    /// Object inertia `M_B`, `D x D` (kg, kg m^2).
    pub m_b: DMat,
    /// Contact normals (length `d` each, pointing into the object; normalised
    /// internally).
    pub normals: Vec<DVec>,
    /// Coulomb friction coefficient of each contact (finite, `> 0`).
    pub mu: Vec<f64>,
    /// Friction cone model.
    pub cone: ConeKind,
    /// Optional per-finger block structure (sparser pattern); `None` = dense.
    pub fingers: Option<FingerStructure>,
}

impl Sub2Instance {
    /// Number of joints `M`.
    pub fn n_joints(&self) -> usize {
        self.m_r.nrows()
    }

    /// Number of contacts `L`.
    pub fn n_contacts(&self) -> usize {
        self.normals.len()
    }

    /// Contact force dimension `d` (2 or 3), taken from the normals.
    pub fn contact_dim(&self) -> usize {
        self.normals.first().map_or(0, |n| n.len())
    }

    /// Object wrench dimension `D`.
    pub fn wrench_dim(&self) -> usize {
        self.m_b.nrows()
    }

    /// The cone kind as it is actually used (planar contacts always use the
    /// exact 2-edge cone).
    pub fn effective_cone(&self) -> ConeKind {
        if self.contact_dim() == 2 {
            ConeKind::Exact
        } else {
            self.cone
        }
    }

    /// Checks shapes, finiteness, friction coefficients, normals, and the
    /// finger structure (entries outside the declared blocks must be exactly
    /// zero).
    pub fn validate(&self) -> Result<()> {
        let m = self.n_joints();
        let l = self.n_contacts();
        let d = self.contact_dim();
        let dd = self.wrench_dim();
        let dim = |s: String| Err(Error::Dimension(s));
        if m == 0 {
            return dim("M_r must have at least one joint".into());
        }
        if l == 0 {
            return dim("at least one contact is required".into());
        }
        if d != 2 && d != 3 {
            return dim(format!("contact dimension must be 2 or 3, got {d}"));
        }
        if dd == 0 {
            return dim("M_B must be non-empty".into());
        }
        if self.m_r.ncols() != m {
            return dim(format!("M_r is {}x{}, must be square", m, self.m_r.ncols()));
        }
        if self.j.shape() != (l * d, m) {
            return dim(format!(
                "J is {:?}, expected ({}, {m})",
                self.j.shape(),
                l * d
            ));
        }
        if self.g.shape() != (dd, l * d) {
            return dim(format!(
                "G is {:?}, expected ({dd}, {})",
                self.g.shape(),
                l * d
            ));
        }
        if self.m_b.ncols() != dd {
            return dim(format!(
                "M_B is {}x{}, must be square",
                dd,
                self.m_b.ncols()
            ));
        }
        if self.mu.len() != l {
            return dim(format!(
                "{} friction coefficients for {l} contacts",
                self.mu.len()
            ));
        }
        let bad = |s: String| Err(Error::InvalidInstance(s));
        for (name, mat) in [
            ("M_r", &self.m_r),
            ("J", &self.j),
            ("G", &self.g),
            ("M_B", &self.m_b),
        ] {
            if mat.iter().any(|x| !x.is_finite()) {
                return bad(format!("{name} has a non-finite entry"));
            }
        }
        for (c, n) in self.normals.iter().enumerate() {
            if n.len() != d {
                return dim(format!("normal {c} has length {}, expected {d}", n.len()));
            }
            let norm = n.norm();
            if !norm.is_finite() || norm < 1e-12 {
                return bad(format!("normal {c} is zero or non-finite"));
            }
        }
        for (c, &mu) in self.mu.iter().enumerate() {
            if !mu.is_finite() || mu <= 0.0 {
                return bad(format!(
                    "friction coefficient of contact {c} is {mu}; it must be finite and > 0"
                ));
            }
        }
        if let ConeKind::Pyramid { edges, .. } = self.effective_cone() {
            if edges < 3 {
                return bad(format!("a friction pyramid needs >= 3 edges, got {edges}"));
            }
        }
        if let Some(fs) = &self.fingers {
            if fs.joints.iter().sum::<usize>() != m {
                return dim(format!(
                    "finger joint counts {:?} do not sum to M = {m}",
                    fs.joints
                ));
            }
            if fs.contact_finger.len() != l {
                return dim(format!(
                    "contact_finger has {} entries for {l} contacts",
                    fs.contact_finger.len()
                ));
            }
            let nf = fs.joints.len();
            if let Some(&f) = fs.contact_finger.iter().find(|&&f| f >= nf) {
                return dim(format!(
                    "contact finger index {f} >= number of fingers {nf}"
                ));
            }
            // Allocation-free (set_grasp validates every grasp).
            let jf = |k: usize| finger_of_joint(fs, k);
            for i in 0..m {
                for k in 0..m {
                    if jf(i) != jf(k) && self.m_r[(i, k)] != 0.0 {
                        return bad(format!(
                            "M_r[({i}, {k})] couples joints of different fingers"
                        ));
                    }
                }
            }
            for c in 0..l {
                for a in 0..d {
                    for k in 0..m {
                        if jf(k) != fs.contact_finger[c] && self.j[(c * d + a, k)] != 0.0 {
                            return bad(format!(
                                "J[({}, {k})] is non-zero but joint {k} is not on the finger of contact {c}",
                                c * d + a
                            ));
                        }
                    }
                }
            }
        }
        Ok(())
    }
}

/// Finger index of joint `k` of a structure.
fn finger_of_joint(fs: &FingerStructure, k: usize) -> usize {
    let mut end = 0;
    for (f, &n) in fs.joints.iter().enumerate() {
        end += n;
        if k < end {
            return f;
        }
    }
    fs.joints.len()
}

/// Finger index of every joint of a structure.
fn joint_fingers(fs: &FingerStructure) -> Vec<usize> {
    fs.joints
        .iter()
        .enumerate()
        .flat_map(|(f, &n)| std::iter::repeat_n(f, n))
        .collect()
}

/// Value-only outcome of one Subproblem 2 solve (no allocation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Sub2Value {
    /// Optimal value `rho = min max_k |tau_k|` (N m).
    Optimal {
        /// Optimal peak joint torque (N m).
        rho: f64,
        /// `true` if clarabel only reached its reduced tolerances
        /// (`AlmostSolved`).
        reduced_accuracy: bool,
    },
    /// No torques satisfy the constraints (the grasp cannot serve this
    /// vertex pair).
    Infeasible,
}

impl Sub2Value {
    /// The optimal value, `None` if infeasible.
    pub fn rho(&self) -> Option<f64> {
        match *self {
            Sub2Value::Optimal { rho, .. } => Some(rho),
            Sub2Value::Infeasible => None,
        }
    }
}

/// Full outcome of one Subproblem 2 solve, with an optimal solution.
#[derive(Clone, Debug, PartialEq)]
pub enum Sub2Result {
    /// Optimal solution.
    Optimal {
        /// Optimal peak joint torque `t` (N m).
        rho: f64,
        /// Joint torques `tau = M_r q_dd + g_r + J^T f` (N m), length M.
        tau: DVec,
        /// Contact forces applied to the object (N), length L d.
        f: DVec,
        /// Joint accelerations (rad/s^2), length M.
        q_dd: DVec,
        /// `true` if only clarabel's reduced tolerances were met.
        reduced_accuracy: bool,
    },
    /// Infeasible.
    Infeasible,
}

impl Sub2Result {
    /// The optimal value, `None` if infeasible.
    pub fn rho(&self) -> Option<f64> {
        match self {
            Sub2Result::Optimal { rho, .. } => Some(*rho),
            Sub2Result::Infeasible => None,
        }
    }
}

/// Counters of a [`Sub2Solver`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Sub2Counters {
    /// Subproblem 2 solves.
    pub solves: u64,
    /// Clarabel solvers built (new pattern, or refill refused).
    pub builds: u64,
    /// Grasps loaded by refilling the kept solver in place.
    pub refills: u64,
    /// Solves that needed the default-settings fallback.
    pub fallbacks: u64,
    /// Solves returned with reduced accuracy.
    pub reduced_accuracy: u64,
    /// Grasps reduced by the reduced-space solver ([`Sub2Backend::Reduced`]).
    pub reduced_grasps: u64,
    /// Grasps the reduced-space solver declined (ill-conditioned `J`/`G`,
    /// second-order cone when `reduced::SOC_SUPPORTED` is off): solved by clarabel.
    pub reduced_declined: u64,
    /// Solves answered by the reduced-space solver.
    pub reduced_solves: u64,
    /// Solves the reduced-space solver handed to clarabel (ambiguous
    /// residual or infeasibility, singular basis, iteration limit).
    pub reduced_fallbacks: u64,
}

/// What a [`Sub2Solver`] runs.
#[derive(Clone, Debug, Default)]
pub enum Sub2Backend {
    /// Clarabel on the full program.
    Clarabel,
    /// The reduced-space solver, clarabel where it declines (default).
    #[default]
    Reduced,
    /// Both on every solve: clarabel's answer is returned, the reduced one is
    /// compared with it and recorded in the shared [`SolverCheck`].
    Check(Arc<SolverCheck>),
}

impl PartialEq for Sub2Backend {
    fn eq(&self, other: &Self) -> bool {
        match (self, other) {
            (Sub2Backend::Clarabel, Sub2Backend::Clarabel) => true,
            (Sub2Backend::Reduced, Sub2Backend::Reduced) => true,
            (Sub2Backend::Check(a), Sub2Backend::Check(b)) => Arc::ptr_eq(a, b),
            _ => false,
        }
    }
}

/// The tuned clarabel settings of this crate (see the module docs).
pub fn tuned_settings() -> DefaultSettings<f64> {
    DefaultSettings {
        verbose: false,
        presolve_enable: false,
        direct_solve_method: "qdldl".to_string(),
        iterative_refinement_enable: false,
        equilibrate_enable: false,
        input_sparse_dropzeros: false,
        ..DefaultSettings::default()
    }
}

/// Clarabel's default settings with output switched off (reference path).
pub fn reference_settings() -> DefaultSettings<f64> {
    DefaultSettings {
        verbose: false,
        ..DefaultSettings::default()
    }
}

/// A deterministic orthonormal tangent basis `(t1, t2)` of a spatial normal
/// `n` (normalised internally): `t1 = normalise(n x e)` with `e` the
/// coordinate axis least aligned with `n`, `t2 = n x t1`.
pub fn tangent_basis(n: [f64; 3]) -> ([f64; 3], [f64; 3]) {
    let nn = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
    let n = [n[0] / nn, n[1] / nn, n[2] / nn];
    let (ax, ay, az) = (n[0].abs(), n[1].abs(), n[2].abs());
    let e = if ax <= ay && ax <= az {
        [1.0, 0.0, 0.0]
    } else if ay <= az {
        [0.0, 1.0, 0.0]
    } else {
        [0.0, 0.0, 1.0]
    };
    let c = cross(n, e);
    let cn = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
    let t1 = [c[0] / cn, c[1] / cn, c[2] / cn];
    let t2 = cross(n, t1);
    (t1, t2)
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Planar grasp matrix `G` (3 x 2L; rows `fx, fy, mz`) of contact points
/// `points` (m, in W) for an object with centre of mass `com` (m):
/// `G_c = [1 0; 0 1; -(p_y - o_y)  (p_x - o_x)]`.
pub fn grasp_matrix_planar(points: &[[f64; 2]], com: [f64; 2]) -> DMat {
    let mut g = DMat::zeros(3, 2 * points.len());
    for (c, p) in points.iter().enumerate() {
        g[(0, 2 * c)] = 1.0;
        g[(1, 2 * c + 1)] = 1.0;
        g[(2, 2 * c)] = -(p[1] - com[1]);
        g[(2, 2 * c + 1)] = p[0] - com[0];
    }
    g
}

/// Spatial grasp matrix `G` (6 x 3L; force rows then moment rows) of contact
/// points `points` (m, in W) for an object with centre of mass `com` (m):
/// `G_c = [I_3; [p_c - com]x]`.
pub fn grasp_matrix_spatial(points: &[[f64; 3]], com: [f64; 3]) -> DMat {
    let mut g = DMat::zeros(6, 3 * points.len());
    for (c, p) in points.iter().enumerate() {
        let r = [p[0] - com[0], p[1] - com[1], p[2] - com[2]];
        for a in 0..3 {
            g[(a, 3 * c + a)] = 1.0;
        }
        // [r]x
        g[(3, 3 * c + 1)] = -r[2];
        g[(3, 3 * c + 2)] = r[1];
        g[(4, 3 * c)] = r[2];
        g[(4, 3 * c + 2)] = -r[0];
        g[(5, 3 * c)] = -r[1];
        g[(5, 3 * c + 1)] = r[0];
    }
    g
}

/// Planar object inertia `M_B = diag(m, m, I_zz)` (kg, kg m^2).
pub fn object_inertia_planar(mass: f64, izz: f64) -> DMat {
    DMat::from_diagonal(&DVec::from_vec(vec![mass, mass, izz]))
}

// ---------------------------------------------------------------------------
// Pattern and layout
// ---------------------------------------------------------------------------

/// Where a stored non-zero of `A` takes its value from.
#[derive(Clone, Copy, Debug)]
enum Src {
    /// `J[(r, c)]`.
    J { r: usize, c: usize },
    /// `±M_r[(i, k)]`.
    Mr { i: usize, k: usize, neg: bool },
    /// `±J[(r, c)]` (an entry of `J^T`).
    Jt { r: usize, c: usize, neg: bool },
    /// `G[(r, c)]`.
    G { r: usize, c: usize },
    /// `-coef[idx]` (friction row coefficient).
    Fric { idx: usize },
    /// The `-1` of `t` in the torque rows.
    MinusOne,
}

/// Identity of a sparsity pattern.
#[derive(Clone, Debug, PartialEq)]
struct PatternKey {
    m: usize,
    l: usize,
    d: usize,
    dd: usize,
    cone: ConeKind,
    fingers: Option<FingerStructure>,
}

impl PatternKey {
    fn of(inst: &Sub2Instance) -> Self {
        PatternKey {
            m: inst.n_joints(),
            l: inst.n_contacts(),
            d: inst.contact_dim(),
            dd: inst.wrench_dim(),
            cone: inst.effective_cone(),
            fingers: inst.fingers.clone(),
        }
    }

    /// Allocation-free comparison with an instance.
    fn matches(&self, inst: &Sub2Instance) -> bool {
        self.m == inst.n_joints()
            && self.l == inst.n_contacts()
            && self.d == inst.contact_dim()
            && self.dd == inst.wrench_dim()
            && self.cone == inst.effective_cone()
            && self.fingers == inst.fingers
    }

    /// Friction rows per contact and whether they are SOC rows.
    fn fric_rows(&self) -> (usize, bool) {
        match (self.d, self.cone) {
            (2, _) => (2, false),
            (_, ConeKind::Exact) => (3, true),
            (_, ConeKind::Pyramid { edges, .. }) => (edges, false),
        }
    }
}

/// The fixed CSC structure of `A` for one pattern.
#[derive(Clone, Debug)]
struct Layout {
    n: usize,
    rows: usize,
    colptr: Vec<usize>,
    rowval: Vec<usize>,
    srcs: Vec<Src>,
    cones: Vec<SupportedConeT<f64>>,
    /// First row of the SOC blocks (3 rows per contact), if any.
    soc_start: Option<usize>,
    /// Rows per contact of the friction block.
    fr: usize,
}

impl Layout {
    fn new(key: &PatternKey) -> Self {
        let (m, l, d, dd) = (key.m, key.l, key.d, key.dd);
        let ld = l * d;
        let n = m + ld + 1;
        let (fr, soc) = key.fric_rows();
        let row_g = ld;
        let row_up = ld + dd;
        let row_lo = row_up + m;
        let row_fr = row_lo + m;
        let rows = row_fr + l * fr;
        let (joint_finger, contact_finger) = match &key.fingers {
            Some(fs) => (joint_fingers(fs), fs.contact_finger.clone()),
            None => (vec![0; m], vec![0; l]),
        };
        let mut colptr = Vec::with_capacity(n + 1);
        let mut rowval = Vec::new();
        let mut srcs = Vec::new();
        colptr.push(0);
        // q_dd columns
        for k in 0..m {
            let fk = joint_finger[k];
            for c in (0..l).filter(|&c| contact_finger[c] == fk) {
                for a in 0..d {
                    rowval.push(c * d + a);
                    srcs.push(Src::J { r: c * d + a, c: k });
                }
            }
            for (base, neg) in [(row_up, false), (row_lo, true)] {
                for i in (0..m).filter(|&i| joint_finger[i] == fk) {
                    rowval.push(base + i);
                    srcs.push(Src::Mr { i, k, neg });
                }
            }
            colptr.push(rowval.len());
        }
        // f columns
        for c in 0..l {
            let fc = contact_finger[c];
            for a in 0..d {
                let col = c * d + a;
                for r in 0..dd {
                    rowval.push(row_g + r);
                    srcs.push(Src::G { r, c: col });
                }
                for (base, neg) in [(row_up, false), (row_lo, true)] {
                    for i in (0..m).filter(|&i| joint_finger[i] == fc) {
                        rowval.push(base + i);
                        srcs.push(Src::Jt { r: col, c: i, neg });
                    }
                }
                for q in 0..fr {
                    rowval.push(row_fr + c * fr + q);
                    srcs.push(Src::Fric {
                        idx: (c * fr + q) * d + a,
                    });
                }
                colptr.push(rowval.len());
            }
        }
        // t column
        for base in [row_up, row_lo] {
            for i in 0..m {
                rowval.push(base + i);
                srcs.push(Src::MinusOne);
            }
        }
        colptr.push(rowval.len());

        let mut cones = vec![
            SupportedConeT::ZeroConeT(ld + dd),
            SupportedConeT::NonnegativeConeT(2 * m + if soc { 0 } else { l * fr }),
        ];
        if soc {
            cones.extend((0..l).map(|_| SupportedConeT::SecondOrderConeT(3)));
        }
        Layout {
            n,
            rows,
            colptr,
            rowval,
            srcs,
            cones,
            soc_start: soc.then_some(row_fr),
            fr,
        }
    }

    fn nnz(&self) -> usize {
        self.rowval.len()
    }
}

/// Writes the friction row coefficients of `inst` into `coef`
/// (`[contact][row][component]`, row `s = coef . f_c` must lie in the cone).
pub(crate) fn friction_coefs(inst: &Sub2Instance, fr: usize, coef: &mut [f64]) {
    let d = inst.contact_dim();
    for (c, (n, &mu)) in inst.normals.iter().zip(&inst.mu).enumerate() {
        let nn = n.norm();
        let base = c * fr * d;
        if d == 2 {
            let (nx, ny) = (n[0] / nn, n[1] / nn);
            let (tx, ty) = (-ny, nx);
            coef[base] = mu * nx + tx;
            coef[base + 1] = mu * ny + ty;
            coef[base + 2] = mu * nx - tx;
            coef[base + 3] = mu * ny - ty;
            continue;
        }
        let nu = [n[0] / nn, n[1] / nn, n[2] / nn];
        let (t1, t2) = tangent_basis(nu);
        match inst.effective_cone() {
            ConeKind::Exact => {
                for a in 0..3 {
                    coef[base + a] = mu * nu[a];
                    coef[base + 3 + a] = t1[a];
                    coef[base + 6 + a] = t2[a];
                }
            }
            ConeKind::Pyramid { edges, placement } => {
                let half = std::f64::consts::PI / edges as f64;
                let s = match placement {
                    PyramidPlacement::Inscribed => mu * half.cos(),
                    PyramidPlacement::Circumscribed => mu,
                };
                for q in 0..edges {
                    let phi = (2 * q + 1) as f64 * half;
                    let (sn, cs) = phi.sin_cos();
                    for a in 0..3 {
                        coef[base + q * 3 + a] = s * nu[a] - (cs * t1[a] + sn * t2[a]);
                    }
                }
            }
        }
    }
}

/// Ruiz equilibration of `A` (as clarabel does it with `P = 0`): row scaling
/// `e`, column scaling `dcol`, written into `nz` = `E A D`.
#[allow(clippy::too_many_arguments)]
fn equilibrate(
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

/// The current grasp and all buffers of one pattern.
struct GraspData {
    key: PatternKey,
    lay: Layout,
    m_r: DMat,
    j: DMat,
    g: DMat,
    m_b: DMat,
    coef: Vec<f64>,
    raw: Vec<f64>,
    nz: Vec<f64>,
    e: Vec<f64>,
    dcol: Vec<f64>,
    ework: Vec<f64>,
    dwork: Vec<f64>,
    q: Vec<f64>,
    b_raw: Vec<f64>,
    b: Vec<f64>,
}

/// A pattern's data plus its kept clarabel solver.
struct Workspace {
    data: GraspData,
    solver: DefaultSolver<f64>,
}

impl GraspData {
    /// Copies the grasp into the buffers and recomputes `A` (raw and scaled)
    /// and `q`. Shapes must match the pattern.
    fn load(&mut self, inst: &Sub2Instance) {
        self.m_r.copy_from(&inst.m_r);
        self.j.copy_from(&inst.j);
        self.g.copy_from(&inst.g);
        self.m_b.copy_from(&inst.m_b);
        friction_coefs(inst, self.lay.fr, &mut self.coef);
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

    fn new(inst: &Sub2Instance) -> Self {
        let key = PatternKey::of(inst);
        let lay = Layout::new(&key);
        let (m, l, d, dd) = (key.m, key.l, key.d, key.dd);
        let nnz = lay.nnz();
        let (fr, _) = key.fric_rows();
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

    fn scaled_matrix(&self) -> CscMatrix<f64> {
        CscMatrix::new(
            self.lay.rows,
            self.lay.n,
            self.lay.colptr.clone(),
            self.lay.rowval.clone(),
            self.nz.clone(),
        )
    }

    fn fresh_solver(&self, settings: &DefaultSettings<f64>) -> Result<DefaultSolver<f64>> {
        new_solver(
            &self.scaled_matrix(),
            &self.q,
            &self.b,
            &self.lay.cones,
            settings,
        )
    }

    /// Fills `b_raw` and `b` for one vertex pair.
    fn fill_b(&mut self, r_dd: &DVec, w_d: &DVec, g_r: &DVec) {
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

fn sign(neg: bool) -> f64 {
    if neg {
        -1.0
    } else {
        1.0
    }
}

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
    fn check_vertex(&self, r_dd: &DVec, w_d: &DVec, g_r: &DVec) -> Result<()> {
        check_vertex_dims(self.key.m, self.key.dd, r_dd, w_d, g_r)
    }

    /// Solves the unscaled problem (data of the last `fill_b`) with a fresh
    /// solver and clarabel's default settings. Returns (status, x).
    fn solve_reference(&self) -> Result<(SolverStatus, Vec<f64>)> {
        let a = CscMatrix::new(
            self.lay.rows,
            self.lay.n,
            self.lay.colptr.clone(),
            self.lay.rowval.clone(),
            self.raw.clone(),
        );
        let mut q = vec![0.0; self.lay.n];
        q[self.lay.n - 1] = 1.0;
        let mut sol = new_solver(&a, &q, &self.b_raw, &self.lay.cones, &reference_settings())?;
        sol.solve();
        Ok((sol.solution.status, std::mem::take(&mut sol.solution.x)))
    }

    /// Splits an unscaled primal solution into a [`Sub2Result::Optimal`].
    fn full_result(&self, x: &[f64], g_r: &DVec, rho: f64, reduced_accuracy: bool) -> Sub2Result {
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

/// Which solver produced an answer.
enum Origin {
    /// The reduced-space solver (solution in `Sub2Solver::red`).
    Reduced,
    /// The kept solver (scaled solution in `solver.solution.x`).
    Kept,
    /// The fallback solver: unscaled primal solution.
    Fallback(Vec<f64>),
}

/// Number of sparsity patterns a [`Sub2Solver`] keeps a solver for; beyond
/// it the oldest pattern's solver is dropped.
pub const MAX_KEPT_PATTERNS: usize = 8;

/// A reusable Subproblem 2 workspace holding one kept clarabel solver per
/// sparsity pattern (up to [`MAX_KEPT_PATTERNS`]; see the module docs). Use
/// one per worker thread; it is `Send`.
pub struct Sub2Solver {
    settings: DefaultSettings<f64>,
    kept: Vec<Workspace>,
    /// Index into `kept` of the loaded grasp; `None` before the first
    /// successful `set_grasp` and after a failed one.
    current: Option<usize>,
    counters: Sub2Counters,
    backend: Sub2Backend,
    /// Reduction of the loaded grasp (reduced and check backends).
    red: Option<Reduced>,
    /// The loaded grasp, for a lazy clarabel load on a reduced fallback.
    red_inst: Option<Sub2Instance>,
}

impl Default for Sub2Solver {
    fn default() -> Self {
        Self::new()
    }
}

impl std::fmt::Debug for Sub2Solver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Sub2Solver")
            .field(
                "patterns",
                &self.kept.iter().map(|w| &w.data.key).collect::<Vec<_>>(),
            )
            .field("current", &self.current)
            .field("counters", &self.counters)
            .field("backend", &self.backend)
            .finish()
    }
}

impl Sub2Solver {
    /// An empty workspace with the tuned settings (no clarabel solver until
    /// the first [`Sub2Solver::set_grasp`]).
    ///
    /// This is the clarabel backend; see [`Sub2Solver::with_backend`].
    pub fn new() -> Self {
        Sub2Solver::with_backend(Sub2Backend::Clarabel)
    }

    /// An empty workspace running `backend`.
    pub fn with_backend(backend: Sub2Backend) -> Self {
        Sub2Solver {
            settings: tuned_settings(),
            kept: Vec::new(),
            current: None,
            counters: Sub2Counters::default(),
            backend,
            red: None,
            red_inst: None,
        }
    }

    /// The backend.
    pub fn backend(&self) -> &Sub2Backend {
        &self.backend
    }

    /// Counters since creation.
    pub fn counters(&self) -> Sub2Counters {
        self.counters
    }

    /// Loads a grasp: validates it, then refills the solver kept for its
    /// sparsity pattern in place (`update_A`/`update_q`, no allocation), or
    /// builds one for a new pattern (also when clarabel refuses the update).
    ///
    /// With [`Sub2Backend::Reduced`] the grasp is reduced instead (no
    /// clarabel work unless a solve falls back); with
    /// [`Sub2Backend::Check`] both are loaded.
    pub fn set_grasp(&mut self, inst: &Sub2Instance) -> Result<()> {
        self.current = None;
        self.red = None;
        inst.validate()?;
        match self.backend {
            Sub2Backend::Clarabel => self.load_clarabel(inst),
            Sub2Backend::Reduced => match Reduced::new(inst) {
                Ok(r) => {
                    self.red = Some(r);
                    match &mut self.red_inst {
                        Some(k) => k.clone_from(inst),
                        None => self.red_inst = Some(inst.clone()),
                    }
                    self.counters.reduced_grasps += 1;
                    Ok(())
                }
                Err(_) => {
                    self.counters.reduced_declined += 1;
                    self.load_clarabel(inst)
                }
            },
            Sub2Backend::Check(_) => {
                self.load_clarabel(inst)?;
                match Reduced::new(inst) {
                    Ok(r) => {
                        self.red = Some(r);
                        self.red_inst = Some(inst.clone());
                        self.counters.reduced_grasps += 1;
                    }
                    Err(_) => self.counters.reduced_declined += 1,
                }
                Ok(())
            }
        }
    }

    /// Loads a validated grasp into the kept clarabel solver of its pattern.
    fn load_clarabel(&mut self, inst: &Sub2Instance) -> Result<()> {
        self.current = None;
        if let Some(i) = self.kept.iter().position(|w| w.data.key.matches(inst)) {
            let ws = &mut self.kept[i];
            ws.data.load(inst);
            let ok =
                ws.solver.update_A(&ws.data.nz).is_ok() && ws.solver.update_q(&ws.data.q).is_ok();
            if ok {
                self.counters.refills += 1;
            } else {
                ws.solver = ws.data.fresh_solver(&self.settings)?;
                self.counters.builds += 1;
            }
            self.current = Some(i);
            return Ok(());
        }
        let data = GraspData::new(inst);
        let solver = data.fresh_solver(&self.settings)?;
        if self.kept.len() >= MAX_KEPT_PATTERNS {
            self.kept.remove(0);
        }
        self.kept.push(Workspace { data, solver });
        self.counters.builds += 1;
        self.current = Some(self.kept.len() - 1);
        Ok(())
    }

    fn loaded(&self) -> Result<&Workspace> {
        self.current
            .and_then(|i| self.kept.get(i))
            .ok_or_else(no_grasp)
    }

    /// Solves the loaded grasp for one vertex pair and returns the value only
    /// (no allocation in steady state).
    ///
    /// `r_dd`: required object acceleration (D; m/s^2 and rad/s^2), `w_d`:
    /// required equilibrium wrench (D; N and N m), `g_r`: finger gravity
    /// torque (M; N m).
    pub fn solve_value(&mut self, r_dd: &DVec, w_d: &DVec, g_r: &DVec) -> Result<Sub2Value> {
        self.run(r_dd, w_d, g_r, false).map(|(v, _)| v)
    }

    /// Like [`Sub2Solver::solve_value`], with the optimal torques, forces and
    /// accelerations.
    pub fn solve(&mut self, r_dd: &DVec, w_d: &DVec, g_r: &DVec) -> Result<Sub2Result> {
        let (value, origin) = self.run(r_dd, w_d, g_r, true)?;
        let Sub2Value::Optimal {
            rho,
            reduced_accuracy,
        } = value
        else {
            return Ok(Sub2Result::Infeasible);
        };
        if let (Origin::Reduced, Some(red)) = (&origin, &self.red) {
            let s = red.solution(r_dd, w_d, g_r);
            return Ok(Sub2Result::Optimal {
                rho,
                tau: s.tau,
                f: s.f,
                q_dd: s.q_dd,
                reduced_accuracy: false,
            });
        }
        let ws = self.loaded()?;
        let x: Vec<f64> = match origin {
            Origin::Reduced => return Err(no_grasp()),
            Origin::Kept => ws
                .solver
                .solution
                .x
                .iter()
                .zip(&ws.data.dcol)
                .map(|(x, d)| x * d)
                .collect(),
            Origin::Fallback(x) => x,
        };
        Ok(ws.data.full_result(&x, g_r, rho, reduced_accuracy))
    }

    fn run(
        &mut self,
        r_dd: &DVec,
        w_d: &DVec,
        g_r: &DVec,
        keep_fallback_x: bool,
    ) -> Result<(Sub2Value, Origin)> {
        if self.backend == Sub2Backend::Reduced {
            if let Some(red) = self.red.as_mut() {
                check_vertex_dims(red.n_joints(), red.wrench_dim(), r_dd, w_d, g_r)?;
                self.counters.solves += 1;
                match red.solve(r_dd.as_slice(), w_d.as_slice(), g_r.as_slice()) {
                    ReducedValue::Optimal(rho) => {
                        self.counters.reduced_solves += 1;
                        let v = Sub2Value::Optimal {
                            rho,
                            reduced_accuracy: false,
                        };
                        return Ok((v, Origin::Reduced));
                    }
                    ReducedValue::Infeasible => {
                        self.counters.reduced_solves += 1;
                        return Ok((Sub2Value::Infeasible, Origin::Reduced));
                    }
                    ReducedValue::Fallback(_) => {
                        self.counters.reduced_fallbacks += 1;
                        self.counters.solves -= 1;
                        if self.current.is_none() {
                            let inst = self.red_inst.take().ok_or_else(no_grasp)?;
                            let r = self.load_clarabel(&inst);
                            self.red_inst = Some(inst);
                            r?;
                        }
                    }
                }
            }
        }
        let out = self.run_clarabel(r_dd, w_d, g_r, keep_fallback_x)?;
        if let (Sub2Backend::Check(chk), Some(red)) = (&self.backend, self.red.as_mut()) {
            let rv = red.solve(r_dd.as_slice(), w_d.as_slice(), g_r.as_slice());
            let inst = self.red_inst.as_ref();
            chk.record(rv, out.0.rho(), || {
                inst.and_then(|i| solve_tight_value(i, r_dd, w_d, g_r).ok())
            });
        }
        Ok(out)
    }

    fn run_clarabel(
        &mut self,
        r_dd: &DVec,
        w_d: &DVec,
        g_r: &DVec,
        keep_fallback_x: bool,
    ) -> Result<(Sub2Value, Origin)> {
        let ws = self
            .current
            .and_then(|i| self.kept.get_mut(i))
            .ok_or_else(no_grasp)?;
        ws.data.check_vertex(r_dd, w_d, g_r)?;
        ws.data.fill_b(r_dd, w_d, g_r);
        ws.solver
            .update_b(&ws.data.b)
            .map_err(|e| Error::Setup(e.to_string()))?;
        ws.solver.solve();
        self.counters.solves += 1;
        let nt = ws.data.lay.n - 1;
        let status = ws.solver.solution.status;
        let t = ws.solver.solution.x[nt] * ws.data.dcol[nt];
        match status {
            SolverStatus::Solved if t.is_finite() => {
                let v = Sub2Value::Optimal {
                    rho: t,
                    reduced_accuracy: false,
                };
                return Ok((v, Origin::Kept));
            }
            SolverStatus::PrimalInfeasible => return Ok((Sub2Value::Infeasible, Origin::Kept)),
            _ => {}
        }
        // Deterministic fallback: clarabel defaults on the unscaled problem.
        self.counters.fallbacks += 1;
        let (fstatus, fx) = ws.data.solve_reference()?;
        let ft = fx[nt];
        match fstatus {
            SolverStatus::Solved | SolverStatus::AlmostSolved if ft.is_finite() => {
                let reduced = fstatus == SolverStatus::AlmostSolved;
                if reduced {
                    self.counters.reduced_accuracy += 1;
                }
                let v = Sub2Value::Optimal {
                    rho: ft,
                    reduced_accuracy: reduced,
                };
                let x = if keep_fallback_x { fx } else { Vec::new() };
                return Ok((v, Origin::Fallback(x)));
            }
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                return Ok((Sub2Value::Infeasible, Origin::Kept));
            }
            _ => {}
        }
        match status {
            SolverStatus::AlmostSolved if t.is_finite() => {
                self.counters.reduced_accuracy += 1;
                let v = Sub2Value::Optimal {
                    rho: t,
                    reduced_accuracy: true,
                };
                Ok((v, Origin::Kept))
            }
            SolverStatus::AlmostPrimalInfeasible => Ok((Sub2Value::Infeasible, Origin::Kept)),
            s => Err(Error::Solver {
                status: format!("{s:?} (fallback: {fstatus:?})"),
            }),
        }
    }
}

/// Sizes (D, D, M) and finiteness of one vertex's data.
fn check_vertex_dims(m: usize, dd: usize, r_dd: &DVec, w_d: &DVec, g_r: &DVec) -> Result<()> {
    if r_dd.len() != dd || w_d.len() != dd || g_r.len() != m {
        return Err(Error::Dimension(format!(
            "vertex sizes r_dd {}, w_d {}, g_r {}; expected D = {dd}, D = {dd}, M = {m}",
            r_dd.len(),
            w_d.len(),
            g_r.len(),
        )));
    }
    if r_dd
        .iter()
        .chain(w_d.iter())
        .chain(g_r.iter())
        .any(|x| !x.is_finite())
    {
        return Err(Error::InvalidInstance("non-finite vertex data".into()));
    }
    Ok(())
}

fn no_grasp() -> Error {
    Error::InvalidOptions("Sub2Solver::solve called without a successfully loaded grasp".into())
}

/// Solves one Subproblem 2 with a freshly built solver (tuned settings, own
/// equilibration): the reference for "refilled == fresh" and benchmarks.
pub fn solve_fresh(inst: &Sub2Instance, r_dd: &DVec, w_d: &DVec, g_r: &DVec) -> Result<Sub2Result> {
    let mut s = Sub2Solver::new();
    s.set_grasp(inst)?;
    s.solve(r_dd, w_d, g_r)
}

/// Solves one Subproblem 2 with clarabel's **default** settings on the
/// unscaled problem (clarabel's equilibration, presolve and iterative
/// refinement on; this crate's equilibration off): an independent
/// cross-check of the tuned path. Reduced-accuracy answers are flagged.
pub fn solve_reference(
    inst: &Sub2Instance,
    r_dd: &DVec,
    w_d: &DVec,
    g_r: &DVec,
) -> Result<Sub2Result> {
    inst.validate()?;
    let mut data = GraspData::new(inst);
    data.check_vertex(r_dd, w_d, g_r)?;
    data.fill_b(r_dd, w_d, g_r);
    let (status, x) = data.solve_reference()?;
    let nt = data.lay.n - 1;
    match status {
        SolverStatus::Solved | SolverStatus::AlmostSolved if x[nt].is_finite() => {
            Ok(data.full_result(&x, g_r, x[nt], status == SolverStatus::AlmostSolved))
        }
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
            Ok(Sub2Result::Infeasible)
        }
        s => Err(Error::Solver {
            status: format!("{s:?}"),
        }),
    }
}

/// Optimal value with clarabel's default settings and 1e-12 tolerances
/// (gap and feasibility) on the unscaled full program, `None` if
/// (almost) infeasible: a high-accuracy reference for differential tests of
/// the reduced solver.
pub fn solve_tight_value(
    inst: &Sub2Instance,
    r_dd: &DVec,
    w_d: &DVec,
    g_r: &DVec,
) -> Result<Option<f64>> {
    inst.validate()?;
    let mut data = GraspData::new(inst);
    data.check_vertex(r_dd, w_d, g_r)?;
    data.fill_b(r_dd, w_d, g_r);
    let a = CscMatrix::new(
        data.lay.rows,
        data.lay.n,
        data.lay.colptr.clone(),
        data.lay.rowval.clone(),
        data.raw.clone(),
    );
    let mut q = vec![0.0; data.lay.n];
    q[data.lay.n - 1] = 1.0;
    let st = DefaultSettings {
        tol_gap_abs: 1e-12,
        tol_gap_rel: 1e-12,
        tol_feas: 1e-12,
        max_iter: 500,
        ..reference_settings()
    };
    let mut sol = new_solver(&a, &q, &data.b_raw, &data.lay.cones, &st)?;
    sol.solve();
    match sol.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {
            Ok(Some(sol.solution.x[data.lay.n - 1]))
        }
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => Ok(None),
        s => Err(Error::Solver {
            status: format!("{s:?}"),
        }),
    }
}

/// Sizes of the conic program of an instance: `(variables, rows)`.
pub fn program_size(inst: &Sub2Instance) -> (usize, usize) {
    let lay = Layout::new(&PatternKey::of(inst));
    (lay.n, lay.rows)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::{random_planar_grasp, random_spatial_instance, SplitMix64};
    use approx::assert_relative_eq;

    const L: f64 = 0.05;
    const MF: f64 = 0.025;

    fn v(x: &[f64]) -> DVec {
        DVec::from_column_slice(x)
    }

    /// Inertia of the R1 finger at q2 = -pi/2 (cos q2 = 0), by hand.
    fn m_r_bent() -> DMat {
        let (lc, i) = (L / 2.0, MF * L * L / 12.0);
        let m11 = 2.0 * i + MF * lc * lc + MF * (L * L + lc * lc);
        let m12 = i + MF * lc * lc;
        DMat::from_row_slice(2, 2, &[m11, m12, m12, m12])
    }

    /// One 2-link finger with its joint at the origin, q = (pi/2, -pi/2):
    /// link 1 along +y, link 2 along +x, tip at (L, L). The tip pushes up
    /// (normal (0, 1)) on an object whose COM is h = 0.03 above the tip.
    fn single_finger() -> (Sub2Instance, f64) {
        let h = 0.03;
        let m = 4.0 / 9.81;
        let izz = m * (0.05f64.powi(2) + 0.1f64.powi(2)) / 12.0;
        let j = DMat::from_row_slice(2, 2, &[-L, 0.0, L, L]);
        let g = grasp_matrix_planar(&[[L, L]], [L, L + h]);
        (
            Sub2Instance {
                m_r: m_r_bent(),
                j,
                g,
                m_b: object_inertia_planar(m, izz),
                normals: vec![v(&[0.0, 1.0])],
                mu: vec![0.5],
                cone: ConeKind::Exact,
                fingers: None,
            },
            h,
        )
    }

    #[test]
    fn hand_derived_single_finger_push() {
        let (inst, _h) = single_finger();
        let m = 4.0 / 9.81;
        // Lift with a_y = 0.5 against W = 4 N: f = (0, m a + W) is forced by
        // the force rows (the moment row gives f_x = 0); q_dd = J^-1 (0, a)
        // = (0, a / L).
        let a = 0.5;
        let fy = m * a + 4.0;
        let qdd2 = a / L;
        let mr = m_r_bent();
        let tau0 = mr[(0, 1)] * qdd2 + L * fy;
        let tau1 = mr[(1, 1)] * qdd2 + L * fy;
        let r = solve_fresh(
            &inst,
            &v(&[0.0, a, 0.0]),
            &v(&[0.0, 4.0, 0.0]),
            &v(&[0.0, 0.0]),
        )
        .unwrap();
        let Sub2Result::Optimal {
            rho,
            tau,
            f,
            q_dd,
            reduced_accuracy,
        } = r
        else {
            panic!("infeasible")
        };
        assert!(!reduced_accuracy);
        assert_relative_eq!(rho, tau0.abs().max(tau1.abs()), max_relative = 1e-7);
        assert_relative_eq!(rho, 0.2104020, epsilon = 1e-6);
        assert_relative_eq!(tau, v(&[tau0, tau1]), epsilon = 1e-7);
        assert_relative_eq!(f, v(&[0.0, fy]), epsilon = 1e-7);
        assert_relative_eq!(q_dd, v(&[0.0, qdd2]), epsilon = 1e-6);

        // With finger gravity g = (0, -9.81): link 1 is vertical (no torque),
        // link 2's COM Jacobian is [[-L, 0], [L/2, L/2]], so
        // g_r = -m2 J^T g = (m2 L/2 9.81, m2 L/2 9.81).
        let gr = MF * L / 2.0 * 9.81;
        let r = solve_fresh(
            &inst,
            &v(&[0.0, a, 0.0]),
            &v(&[0.0, 4.0, 0.0]),
            &v(&[gr, gr]),
        )
        .unwrap();
        assert_relative_eq!(r.rho().unwrap(), tau0.max(tau1) + gr, max_relative = 1e-7);
        assert_relative_eq!(r.rho().unwrap(), 0.2165333, epsilon = 1e-6);
    }

    #[test]
    fn hand_derived_tangential_load_and_friction_limit() {
        let (inst, h) = single_finger();
        // Static (r_dd = 0) load w = (wx, 4, h wx): the force rows give
        // f = (wx, 4), the moment row h f_x = w_mz is then consistent.
        // tau = J^T f = (-L wx + 4 L, 4 L).
        let wx = 1.5;
        let r = solve_fresh(
            &inst,
            &v(&[0.0; 3]),
            &v(&[wx, 4.0, h * wx]),
            &v(&[0.0, 0.0]),
        )
        .unwrap();
        assert_relative_eq!(
            r.rho().unwrap(),
            (4.0 * L - L * wx).max(4.0 * L),
            epsilon = 1e-8
        );
        // |f_t| / f_n = 3 / 4 > mu = 0.5: no grasp can hold it.
        let r = solve_fresh(
            &inst,
            &v(&[0.0; 3]),
            &v(&[3.0, 4.0, h * 3.0]),
            &v(&[0.0, 0.0]),
        )
        .unwrap();
        assert_eq!(r, Sub2Result::Infeasible);
        // Exactly on the cone edge (|f_t| = mu f_n) is still feasible.
        let r = solve_fresh(
            &inst,
            &v(&[0.0; 3]),
            &v(&[2.0, 4.0, h * 2.0]),
            &v(&[0.0, 0.0]),
        )
        .unwrap();
        assert_relative_eq!(r.rho().unwrap(), 4.0 * L, epsilon = 1e-7);
    }

    #[test]
    fn singular_finger_kinematic_infeasibility_and_free_axial_load() {
        // Stretched finger q = (pi/2, 0): tip (0, 2L), J = [[-2L, -L], [0, 0]].
        let m = 4.0 / 9.81;
        let inst = Sub2Instance {
            m_r: DMat::identity(2, 2) * 1e-4,
            j: DMat::from_row_slice(2, 2, &[-2.0 * L, -L, 0.0, 0.0]),
            g: grasp_matrix_planar(&[[0.0, 2.0 * L]], [0.0, 2.0 * L + 0.03]),
            m_b: object_inertia_planar(m, 1e-4),
            normals: vec![v(&[0.0, 1.0])],
            mu: vec![0.5],
            cone: ConeKind::Exact,
            fingers: None,
        };
        // The tip cannot accelerate along the finger.
        let r = solve_fresh(
            &inst,
            &v(&[0.0, 0.5, 0.0]),
            &v(&[0.0, 4.0, 0.0]),
            &v(&[0.0, 0.0]),
        )
        .unwrap();
        assert_eq!(r, Sub2Result::Infeasible);
        // An axial load costs no torque: J^T (0, f_y) = 0.
        let r = solve_fresh(&inst, &v(&[0.0; 3]), &v(&[0.0, 4.0, 0.0]), &v(&[0.0, 0.0])).unwrap();
        assert!(r.rho().unwrap().abs() < 1e-8, "{r:?}");
    }

    /// Two contacts on one finger: link 1 at s = 0.03 and the tip.
    fn enveloping(q: [f64; 2], tip_only: bool, w_d_from: Option<[f64; 2]>) -> (Sub2Instance, DVec) {
        let s = 0.03;
        let (c1, s1) = (q[0].cos(), q[0].sin());
        let (c12, s12) = ((q[0] + q[1]).cos(), (q[0] + q[1]).sin());
        let j1 = DMat::from_row_slice(2, 2, &[-s * s1, 0.0, s * c1, 0.0]);
        let j2 = DMat::from_row_slice(
            2,
            2,
            &[-L * s1 - L * s12, -L * s12, L * c1 + L * c12, L * c12],
        );
        let p1 = [s * c1, s * s1];
        let p2 = [L * c1 + L * c12, L * s1 + L * s12];
        let com = [0.02, 0.04];
        // Null space of J^T = [J1^T | J2^T]: f2 = -(J2^T)^-1 J1^T f1.
        let f1 = v(&w_d_from.unwrap_or([0.3, 1.0]));
        let f2 = -(j2.transpose().try_inverse().unwrap()) * (j1.transpose() * &f1);
        let mut j = DMat::zeros(4, 2);
        j.view_mut((0, 0), (2, 2)).copy_from(&j1);
        j.view_mut((2, 0), (2, 2)).copy_from(&j2);
        let g = grasp_matrix_planar(&[p1, p2], com);
        let f = DVec::from_iterator(4, f1.iter().chain(f2.iter()).copied());
        assert!((j.transpose() * &f).norm() < 1e-14);
        let w_d = &g * &f;
        let m = 4.0 / 9.81;
        let mut inst = Sub2Instance {
            m_r: m_r_bent(),
            j,
            g,
            m_b: object_inertia_planar(m, 1e-4),
            normals: vec![f1.normalize(), f2.normalize()],
            mu: vec![0.5, 0.5],
            cone: ConeKind::Exact,
            fingers: None,
        };
        if tip_only {
            inst.j = j2;
            inst.g = grasp_matrix_planar(&[p2], com);
            inst.normals = vec![f2.normalize()];
            inst.mu = vec![0.5];
        }
        (inst, w_d)
    }

    #[test]
    fn enveloping_internal_forces_cost_no_torque() {
        for q in [[1.2, -1.9], [0.7, -2.3], [2.0, -1.2]] {
            let (env, w_d) = enveloping(q, false, None);
            let zero3 = v(&[0.0; 3]);
            let r = solve_fresh(&env, &zero3, &w_d, &v(&[0.0, 0.0])).unwrap();
            // The load is carried by forces in null(J^T): rho = 0 exactly.
            assert!(r.rho().unwrap().abs() < 1e-8, "q = {q:?}: {r:?}");
            // The tip alone cannot produce that wrench (3 equations, 2
            // unknowns, w_d not in range(G_tip)).
            let (tip, _) = enveloping(q, true, None);
            let rt = solve_fresh(&tip, &zero3, &w_d, &v(&[0.0, 0.0])).unwrap();
            assert_eq!(rt, Sub2Result::Infeasible, "q = {q:?}");
            // For any load the tip alone can hold, the extra contact can only
            // help: rho(env) <= rho(tip).
            let w_tip = &tip.g * v(&[0.2, 1.5]);
            let rt = solve_fresh(&tip, &zero3, &w_tip, &v(&[0.01, -0.02])).unwrap();
            let mut env2 = env.clone();
            env2.normals[1] = tip.normals[0].clone();
            let re = solve_fresh(&env2, &zero3, &w_tip, &v(&[0.01, -0.02])).unwrap();
            if let (Some(a), Some(b)) = (re.rho(), rt.rho()) {
                assert!(a <= b + 1e-9, "q = {q:?}: env {a} > tip {b}");
            }
        }
    }

    #[test]
    fn spatial_soc_sandwiched_by_pyramids() {
        let mut rng = SplitMix64::new(7);
        for _ in 0..6 {
            let (mut inst, r_dd, w_d, g_r) = random_spatial_instance(&mut rng, ConeKind::Exact);
            let mut rho = |cone| {
                inst.cone = cone;
                solve_fresh(&inst, &r_dd, &w_d, &g_r)
                    .unwrap()
                    .rho()
                    .unwrap()
            };
            let ins = |edges| ConeKind::Pyramid {
                edges,
                placement: PyramidPlacement::Inscribed,
            };
            let soc = rho(ConeKind::Exact);
            let i8 = rho(ins(8));
            let i16 = rho(ins(16));
            let i64 = rho(ins(64));
            let c64 = rho(ConeKind::Pyramid {
                edges: 64,
                placement: PyramidPlacement::Circumscribed,
            });
            let tol = 1e-7;
            // Nested inscribed pyramids (8 | 16 | 64 share vertices) inside the
            // exact cone inside the circumscribed pyramid.
            assert!(
                i8 + tol >= i16 && i16 + tol >= i64 && i64 + tol >= soc && soc + tol >= c64,
                "{i8} {i16} {i64} {soc} {c64}"
            );
            assert!((i64 - c64) <= 5e-3 * soc, "{i64} {c64} {soc}");
            assert!((i64 - soc).abs() <= 5e-3 * soc);
        }
    }

    fn random_instances() -> Vec<(Sub2Instance, DVec, DVec, DVec)> {
        let mut rng = SplitMix64::new(42);
        let mut out = Vec::new();
        for i in 0..12 {
            let g = random_planar_grasp(&mut rng, 1 + i % 2);
            let mut r_dd = v(&[
                rng.range(-0.5, 0.5),
                rng.range(-0.5, 0.5),
                rng.range(-0.5, 0.5),
            ]);
            if i % 2 == 1 {
                // A finger with two contacts moves rigidly with the object:
                // only r_dd = 0 is kinematically possible here.
                r_dd.fill(0.0);
            }
            let a = rng.range(0.0, std::f64::consts::PI);
            let w_d = v(&[4.0 * a.cos(), 4.0 * a.sin(), 0.0]);
            let g_r = g.gravity_torque([0.0, -9.81]);
            out.push((g.instance(), r_dd, w_d, g_r));
        }
        for i in 0..6 {
            let cone = if i % 3 == 2 {
                ConeKind::Pyramid {
                    edges: 8,
                    placement: PyramidPlacement::Inscribed,
                }
            } else {
                ConeKind::Exact
            };
            out.push(random_spatial_instance(&mut rng, cone));
        }
        out
    }

    #[test]
    fn refilled_equals_fresh_bit_for_bit() {
        let cases = random_instances();
        let mut ws = Sub2Solver::new();
        let mut feasible = 0;
        // Interleave patterns and revisit instances so that the kept solver
        // was built by a different grasp.
        for round in 0..2 {
            for (k, (inst, r_dd, w_d, g_r)) in cases.iter().enumerate() {
                let idx = if round == 0 { k } else { cases.len() - 1 - k };
                let (inst, r_dd, w_d, g_r) = if round == 0 {
                    (inst, r_dd, w_d, g_r)
                } else {
                    let c = &cases[idx];
                    (&c.0, &c.1, &c.2, &c.3)
                };
                ws.set_grasp(inst).unwrap();
                let kept = ws.solve(r_dd, w_d, g_r).unwrap();
                let fresh = solve_fresh(inst, r_dd, w_d, g_r).unwrap();
                match (&kept, &fresh) {
                    (Sub2Result::Optimal { rho: a, .. }, Sub2Result::Optimal { rho: b, .. }) => {
                        feasible += 1;
                        assert!((a - b).abs() <= 1e-7);
                        assert_eq!(a.to_bits(), b.to_bits(), "case {idx}: {a} vs {b}");
                    }
                    _ => assert_eq!(kept, fresh),
                }
                assert_eq!(kept, fresh, "case {idx}");
            }
        }
        assert!(feasible >= 20, "too few feasible cases: {feasible}");
        let c = ws.counters();
        // Four patterns (planar 1 and 2 contacts per finger, spatial SOC and
        // pyramid), each built once and then refilled.
        assert_eq!(c.builds, 4, "{c:?}");
        assert_eq!(c.refills, 2 * cases.len() as u64 - 4, "{c:?}");
        assert_eq!(c.solves, 2 * cases.len() as u64);
    }

    /// Optimal value with clarabel's defaults and 1e-12 tolerances
    /// (`None` if infeasible or unsolved).
    fn tight_rho(inst: &Sub2Instance, r_dd: &DVec, w_d: &DVec, g_r: &DVec) -> Option<f64> {
        solve_tight_value(inst, r_dd, w_d, g_r).ok().flatten()
    }

    #[test]
    fn tuned_settings_vs_clarabel_defaults() {
        // Measured on these instances: iterative refinement moves rho by
        // < 1e-12; own vs clarabel's equilibration (a different interior-point
        // path stopping inside the same 1e-8 tolerances) by up to ~2e-8, and
        // both are within ~4e-8 of a 1e-12-tolerance solve.
        let (mut w_ir, mut w_def, mut w_tight_tuned, mut w_tight_def): (f64, f64, f64, f64) =
            (0.0, 0.0, 0.0, 0.0);
        for (inst, r_dd, w_d, g_r) in random_instances() {
            let a = solve_fresh(&inst, &r_dd, &w_d, &g_r).unwrap();
            let b = solve_reference(&inst, &r_dd, &w_d, &g_r).unwrap();
            let mut s = Sub2Solver::new();
            s.settings.iterative_refinement_enable = true;
            s.set_grasp(&inst).unwrap();
            let c = s.solve(&r_dd, &w_d, &g_r).unwrap();
            let t = tight_rho(&inst, &r_dd, &w_d, &g_r);
            match (a.rho(), b.rho(), c.rho(), t) {
                (Some(x), Some(y), Some(z), Some(t)) => {
                    w_ir = w_ir.max((x - z).abs());
                    w_def = w_def.max((x - y).abs());
                    w_tight_tuned = w_tight_tuned.max((x - t).abs());
                    w_tight_def = w_tight_def.max((y - t).abs());
                }
                (None, None, None, None) => {}
                _ => panic!("feasibility differs: {a:?} vs {b:?} vs {c:?} vs {t:?}"),
            }
        }
        assert!(w_ir < 1e-9, "iterative refinement moved rho by {w_ir:e}");
        assert!(w_def < 5e-8, "tuned vs default settings: {w_def:e}");
        assert!(
            w_tight_tuned < 5e-8,
            "tuned vs 1e-12 solve: {w_tight_tuned:e}"
        );
        assert!(
            w_tight_def < 5e-8,
            "defaults vs 1e-12 solve: {w_tight_def:e}"
        );
    }

    #[test]
    fn solution_satisfies_constraints() {
        let mut enveloping_feasible = 0;
        for (inst, r_dd, w_d, g_r) in random_instances() {
            let Sub2Result::Optimal {
                rho, tau, f, q_dd, ..
            } = solve_fresh(&inst, &r_dd, &w_d, &g_r).unwrap()
            else {
                continue;
            };
            if inst.n_contacts() == 4 {
                enveloping_feasible += 1;
            }
            assert!((tau.amax() - rho).abs() < 1e-7, "{} vs {rho}", tau.amax());
            assert!((&inst.j * &q_dd - inst.g.transpose() * &r_dd).amax() < 1e-7);
            assert!((&inst.g * &f - &inst.m_b * &r_dd - &w_d).amax() < 1e-7);
            let d = inst.contact_dim();
            for c in 0..inst.n_contacts() {
                let fc = f.rows(c * d, d);
                let n = inst.normals[c].normalize();
                let fnorm = n.dot(&fc);
                let ft = (fc - &n * fnorm).norm();
                assert!(
                    ft <= inst.mu[c] * fnorm + 1e-7,
                    "contact {c}: {ft} > mu {fnorm}"
                );
            }
        }
        assert!(
            enveloping_feasible >= 1,
            "no feasible two-contact-per-finger case"
        );
    }

    #[test]
    fn dense_and_structured_patterns_agree() {
        let mut ws = Sub2Solver::new();
        for (inst, r_dd, w_d, g_r) in random_instances() {
            let mut dense = inst.clone();
            dense.fingers = None;
            let a = solve_fresh(&inst, &r_dd, &w_d, &g_r).unwrap();
            ws.set_grasp(&dense).unwrap();
            let b = ws.solve(&r_dd, &w_d, &g_r).unwrap();
            match (a.rho(), b.rho()) {
                (Some(x), Some(y)) => assert!((x - y).abs() < 1e-8, "{x} vs {y}"),
                (None, None) => {}
                _ => panic!("{a:?} vs {b:?}"),
            }
        }
        let mut rng = SplitMix64::new(1);
        let g = random_planar_grasp(&mut rng, 1).instance();
        let mut d = g.clone();
        d.fingers = None;
        assert!(program_size(&g) == (9, 19) && program_size(&d) == (9, 19));
        let g2 = random_planar_grasp(&mut rng, 2).instance();
        assert_eq!(program_size(&g2), (13, 27));
        let (s, ..) = random_spatial_instance(&mut rng, ConeKind::Exact);
        assert_eq!(program_size(&s), (19, 42));
    }

    #[test]
    fn validation_errors() {
        let mut rng = SplitMix64::new(3);
        let base = random_planar_grasp(&mut rng, 1).instance();
        let mut ws = Sub2Solver::new();
        assert!(matches!(
            ws.solve_value(&v(&[0.0; 3]), &v(&[0.0; 3]), &v(&[0.0; 4])),
            Err(Error::InvalidOptions(_))
        ));
        ws.set_grasp(&base).unwrap();
        let mut bad = base.clone();
        bad.mu[0] = 0.0;
        assert!(matches!(ws.set_grasp(&bad), Err(Error::InvalidInstance(_))));
        // A failed load leaves no stale grasp behind.
        assert!(matches!(
            ws.solve_value(&v(&[0.0; 3]), &v(&[0.0; 3]), &v(&[0.0; 4])),
            Err(Error::InvalidOptions(_))
        ));
        let mut bad = base.clone();
        bad.j[(0, 3)] = 1e-3; // contact 0 is on finger 0, joint 3 on finger 1
        assert!(matches!(ws.set_grasp(&bad), Err(Error::InvalidInstance(_))));
        let mut bad = base.clone();
        bad.g = DMat::zeros(3, 3);
        assert!(matches!(ws.set_grasp(&bad), Err(Error::Dimension(_))));
        let mut bad = base.clone();
        bad.normals[1] = v(&[0.0, 0.0]);
        assert!(matches!(ws.set_grasp(&bad), Err(Error::InvalidInstance(_))));
        ws.set_grasp(&base).unwrap();
        assert!(matches!(
            ws.solve_value(&v(&[0.0; 3]), &v(&[0.0; 3]), &v(&[0.0; 3])),
            Err(Error::Dimension(_))
        ));
        assert!(matches!(
            ws.solve_value(&v(&[f64::NAN, 0.0, 0.0]), &v(&[0.0; 3]), &v(&[0.0; 4])),
            Err(Error::InvalidInstance(_))
        ));
    }

    #[test]
    fn grasp_matrices_give_force_and_moment() {
        let (p, o, f) = ([0.3, -0.2, 0.5], [0.1, 0.1, -0.1], [1.0, 2.0, -0.5]);
        let w = grasp_matrix_spatial(&[p], o) * v(&f);
        let r = v(&[p[0] - o[0], p[1] - o[1], p[2] - o[2]]);
        assert_relative_eq!(w.rows(0, 3).into_owned(), v(&f), epsilon = 1e-15);
        assert_relative_eq!(w.rows(3, 3).into_owned(), r.cross(&v(&f)), epsilon = 1e-15);
        let w = grasp_matrix_planar(&[[0.3, -0.2]], [0.1, 0.1]) * v(&[1.0, 2.0]);
        // mz = r_x f_y - r_y f_x = 0.2 * 2 - (-0.3) * 1
        assert_relative_eq!(w, v(&[1.0, 2.0, 0.7]), epsilon = 1e-15);
    }

    #[test]
    fn tangent_basis_is_orthonormal() {
        for n in [[0.0, 0.0, 1.0], [1.0, 2.0, -3.0], [-0.3, 0.0, 0.0]] {
            let (t1, t2) = tangent_basis(n);
            let nn = v(&n).normalize();
            let (t1, t2) = (v(&t1), v(&t2));
            assert!(
                t1.dot(&nn).abs() < 1e-15 && t2.dot(&nn).abs() < 1e-15 && t1.dot(&t2).abs() < 1e-15
            );
            assert!((t1.norm() - 1.0).abs() < 1e-15 && (t2.norm() - 1.0).abs() < 1e-15);
        }
    }
}
