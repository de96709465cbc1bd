//! The fixed sparsity pattern of Subproblem 2's clarabel program.
//!
//! Columns `x = (q_dd [M], f [L d], t)`; rows, in order: the `L d`
//! kinematic equalities `J q_dd = G^T r_dd`, the `D` wrench equalities
//! `G f = M_B r_dd + w_d` (one clarabel zero cone), the `M` upper and `M`
//! lower torque rows `±(M_r q_dd + J^T f) - t <= ∓g_r`, then the friction
//! rows of each contact (written in `src/friction/`; nonnegative rows, or
//! one `SOC(3)` per contact). clarabel's `A x + s = b, s in K` form: every
//! stored entry of `A` records where its value comes from ([`Src`]), so a
//! new grasp of the same pattern refills the values without touching the
//! structure.
//!
//! A pattern depends only on `(M, L, d, D)`, the cone kind and the optional
//! [`FingerStructure`] ([`PatternKey`]): without a structure the `M_r`, `J`,
//! `J^T` and `G` blocks are stored dense (explicit zeros); with one, only
//! the per-finger blocks.

use crate::friction::FrictionModel;
use crate::instance::{joint_fingers, FingerStructure, Sub2Instance};
use clarabel::solver::SupportedConeT;

/// Where a stored non-zero of `A` takes its value from.
#[derive(Clone, Copy, Debug)]
pub(super) enum Src {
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
pub(super) struct PatternKey {
    pub(super) m: usize,
    pub(super) l: usize,
    pub(super) d: usize,
    pub(super) dd: usize,
    pub(super) friction: FrictionModel,
    fingers: Option<FingerStructure>,
}

impl PatternKey {
    pub(super) fn of(inst: &Sub2Instance) -> Self {
        PatternKey {
            m: inst.n_joints(),
            l: inst.n_contacts(),
            d: inst.contact_dim(),
            dd: inst.wrench_dim(),
            friction: FrictionModel::of_instance(inst),
            fingers: inst.fingers.clone(),
        }
    }

    /// Allocation-free comparison with an instance.
    pub(super) fn matches(&self, inst: &Sub2Instance) -> bool {
        self.m == inst.n_joints()
            && self.l == inst.n_contacts()
            && self.d == inst.contact_dim()
            && self.dd == inst.wrench_dim()
            && self.friction == FrictionModel::of_instance(inst)
            && self.fingers == inst.fingers
    }
}

/// The fixed CSC structure of `A` for one pattern.
#[derive(Clone, Debug)]
pub(super) struct Layout {
    /// Variables `M + L d + 1`.
    pub(super) n: usize,
    /// Rows.
    pub(super) rows: usize,
    /// CSC column pointers (`n + 1`).
    pub(super) colptr: Vec<usize>,
    /// CSC row index of each stored entry.
    pub(super) rowval: Vec<usize>,
    /// Value source of each stored entry.
    pub(super) srcs: Vec<Src>,
    /// Cones of the rows, in order.
    pub(super) cones: Vec<SupportedConeT<f64>>,
    /// First row of the SOC blocks (3 rows per contact), if any.
    pub(super) soc_start: Option<usize>,
}

impl Layout {
    pub(super) fn new(key: &PatternKey) -> Self {
        let (m, l, d, dd) = (key.m, key.l, key.d, key.dd);
        let ld = l * d;
        let n = m + ld + 1;
        let (fr, soc) = (key.friction.rows_per_contact(), key.friction.is_soc());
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
        }
    }

    /// Stored entries of `A`.
    pub(super) fn nnz(&self) -> usize {
        self.rowval.len()
    }
}

/// Sizes of the conic program of an instance: `(variables, rows)`.
///
/// ```
/// # use sub2::{program_size, grasp_matrix_planar, object_inertia_planar, ConeKind, Sub2Instance};
/// # use sub2::math::{DMat, DVec};
/// // One 2-joint finger, one planar contact: 2 + 2 + 1 variables;
/// // 2 + 3 equalities, 2 x 2 torque rows, 2 friction rows.
/// let inst = Sub2Instance {
///     m_r: DMat::identity(2, 2),
///     j: DMat::identity(2, 2),
///     g: grasp_matrix_planar(&[[0.0, 0.0]], [0.0, 0.03]),
///     m_b: object_inertia_planar(0.4, 1e-4),
///     normals: vec![DVec::from_column_slice(&[0.0, 1.0])],
///     mu: vec![0.5],
///     cone: ConeKind::Exact,
///     fingers: None,
/// };
/// assert_eq!(program_size(&inst), (5, 11));
/// ```
pub fn program_size(inst: &Sub2Instance) -> (usize, usize) {
    let lay = Layout::new(&PatternKey::of(inst));
    (lay.n, lay.rows)
}
