//! The friction rows of Subproblem 2, shared by both backends: for every
//! contact `c`, rows `s = C_c f_c` that must lie in a cone (the linear rows
//! `s >= 0`, or one `SOC(3)`). One file per cone kind writes its rows:
//!
//! - [`planar`]: the exact planar cone, 2 edges (`d = 2`);
//! - [`soc`]: the exact spatial cone, `(mu f_n, f_t1, f_t2) in SOC(3)`;
//! - [`pyramid`]: the inscribed or circumscribed `k`-facet pyramid.
//!
//! The coefficients are written into a flat buffer
//! `coef[(c * fr + q) * d + a]` (contact `c`, row `q`, force component `a`),
//! so the clarabel layout ([`crate::clarabel`]) and the reduction
//! ([`crate::reduced`]) read identical rows. The rows are a pure function of
//! the normal, `mu` and the cone model (deterministic tangent basis
//! [`crate::tangent_basis`]); normals are normalised here.
//!
//! This module lives beside the backends, not inside [`crate::clarabel`],
//! because both backends write these rows: inside one of them it would make
//! the other depend on it.

pub(crate) mod planar;
pub(crate) mod pyramid;
pub(crate) mod soc;

use crate::instance::{tangent_basis, ConeKind, PyramidPlacement, Sub2Instance};

/// The friction cone model as it is written into rows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum FrictionModel {
    /// Planar contact (`d = 2`): 2 linear rows.
    Planar,
    /// Spatial exact cone: 3 rows forming one `SOC(3)`.
    Soc,
    /// Spatial pyramid: `edges` linear rows.
    Pyramid {
        /// Number of facets.
        edges: usize,
        /// Inscribed or circumscribed.
        placement: PyramidPlacement,
    },
}

impl FrictionModel {
    /// The model of contact dimension `d` with cone kind `cone` (planar
    /// contacts always use the exact 2-edge cone).
    pub(crate) fn of(d: usize, cone: ConeKind) -> Self {
        match (d, cone) {
            (2, _) => FrictionModel::Planar,
            (_, ConeKind::Exact) => FrictionModel::Soc,
            (_, ConeKind::Pyramid { edges, placement }) => {
                FrictionModel::Pyramid { edges, placement }
            }
        }
    }

    /// The model of an instance.
    pub(crate) fn of_instance(inst: &Sub2Instance) -> Self {
        Self::of(inst.contact_dim(), inst.effective_cone())
    }

    /// Rows per contact.
    pub(crate) fn rows_per_contact(self) -> usize {
        match self {
            FrictionModel::Planar => planar::ROWS,
            FrictionModel::Soc => soc::ROWS,
            FrictionModel::Pyramid { edges, .. } => edges,
        }
    }

    /// `true` if each contact's rows form one second-order cone (else they
    /// are nonnegative rows).
    pub(crate) fn is_soc(self) -> bool {
        self == FrictionModel::Soc
    }
}

/// Writes the friction row coefficients of `inst` into `coef`
/// (`[contact][row][component]`, length `L * rows_per_contact * d`; row
/// `s = coef . f_c` must lie in the cone).
pub(crate) fn friction_coefs(inst: &Sub2Instance, coef: &mut [f64]) {
    let d = inst.contact_dim();
    let model = FrictionModel::of_instance(inst);
    let fr = model.rows_per_contact();
    for (c, (n, &mu)) in inst.normals.iter().zip(&inst.mu).enumerate() {
        let nn = n.norm();
        let out = &mut coef[c * fr * d..(c + 1) * fr * d];
        if d == 2 {
            planar::write_rows(mu, [n[0] / nn, n[1] / nn], out);
            continue;
        }
        let nu = [n[0] / nn, n[1] / nn, n[2] / nn];
        let (t1, t2) = tangent_basis(nu);
        match model {
            FrictionModel::Pyramid { edges, placement } => {
                pyramid::write_rows(mu, nu, (t1, t2), edges, placement, out)
            }
            _ => soc::write_rows(mu, nu, (t1, t2), out),
        }
    }
}
