//! The polyhedral friction pyramid (`d = 3`, [`crate::ConeKind::Pyramid`]):
//! `k` linear rows `s mu n . f - u_q . f >= 0`, where `u_q` is the unit
//! tangent at angle `phi_q = (2 q + 1) pi / k` in the
//! [`crate::tangent_basis`] plane and `s = cos(pi / k)` for the inscribed
//! pyramid (edges on the exact cone, rho >= exact) or `s = 1` for the
//! circumscribed one (facets tangent to it, rho <= exact).

use crate::instance::PyramidPlacement;

/// Writes the `edges x 3` row coefficients (`out[q * 3 + a]`) of a contact
/// with unit normal `nu`, tangent basis `(t1, t2)` and friction coefficient
/// `mu`.
pub(crate) fn write_rows(
    mu: f64,
    nu: [f64; 3],
    t: ([f64; 3], [f64; 3]),
    edges: usize,
    placement: PyramidPlacement,
    out: &mut [f64],
) {
    let (t1, t2) = t;
    let half = std::f64::consts::PI / edges as f64;
    let s = match placement {
        PyramidPlacement::Inscribed => mu * half.cos(),
        PyramidPlacement::Circumscribed => mu,
    };
    for q in 0..edges {
        let phi = (2 * q + 1) as f64 * half;
        let (sn, cs) = phi.sin_cos();
        for a in 0..3 {
            out[q * 3 + a] = s * nu[a] - (cs * t1[a] + sn * t2[a]);
        }
    }
}
