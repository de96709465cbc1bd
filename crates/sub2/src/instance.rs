//! The instance of Subproblem 2 (SPEC §3) and its answers: the matrices of
//! one grasp at one object pose ([`Sub2Instance`]), the value and solution
//! types ([`Sub2Value`], [`Sub2Result`]), the counters of a solver
//! ([`Sub2Counters`]), and the small geometric helpers that build an
//! instance (grasp matrices, object inertia, the tangent basis of a contact).
//!
//! Both backends ([`crate::clarabel`] and [`crate::reduced`]) read this
//! module and nothing of each other. Variables `x = (q_dd [M], f [L d], t)`;
//! the program is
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
//! `f_t = f_c - f_n n_c`. Friction cones (Coulomb, `||f_t|| <= mu f_n`; the
//! rows are written in `src/friction/`):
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
//! ```
//! use sub2::{grasp_matrix_planar, object_inertia_planar, ConeKind, Sub2Instance};
//! use sub2::math::{DMat, DVec};
//! // One 2-joint finger touching a 0.4 kg object from below at (0.05, 0.05).
//! let inst = Sub2Instance {
//!     m_r: DMat::identity(2, 2) * 1e-4,
//!     j: DMat::from_row_slice(2, 2, &[-0.05, 0.0, 0.05, 0.05]),
//!     g: grasp_matrix_planar(&[[0.05, 0.05]], [0.05, 0.08]),
//!     m_b: object_inertia_planar(0.4, 1e-4),
//!     normals: vec![DVec::from_column_slice(&[0.0, 1.0])],
//!     mu: vec![0.5],
//!     cone: ConeKind::Exact,
//!     fingers: None,
//! };
//! inst.validate().unwrap();
//! assert_eq!((inst.n_joints(), inst.n_contacts(), inst.wrench_dim()), (2, 1, 3));
//! ```

// Index loops mirror the block layout of the program.
#![allow(clippy::needless_range_loop)]

use crate::error::{Error, Result};
use crate::math::{DMat, DVec};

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
pub(crate) fn joint_fingers(fs: &FingerStructure) -> Vec<usize> {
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
    /// Grasps reduced by the reduced-space solver
    /// ([`crate::Sub2Backend::Reduced`]).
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

/// Checks the sizes (`r_dd`, `w_d`: D; `g_r`: M) and finiteness of one
/// vertex's data.
pub(crate) fn check_vertex_dims(
    m: usize,
    dd: usize,
    r_dd: &DVec,
    w_d: &DVec,
    g_r: &DVec,
) -> Result<()> {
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

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn v(x: &[f64]) -> DVec {
        DVec::from_column_slice(x)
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
