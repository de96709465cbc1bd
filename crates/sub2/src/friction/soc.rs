//! The exact spatial friction cone (`d = 3`, [`crate::ConeKind::Exact`]):
//! the rows `(mu n . f, t1 . f, t2 . f)` form one second-order cone
//! `SOC(3)`, i.e. `||f_t|| <= mu f_n` exactly.

/// Rows per contact (one `SOC(3)`).
pub(crate) const ROWS: usize = 3;

/// Writes the 3 x 3 row coefficients (`out[q * 3 + a]`) of a contact with
/// unit normal `nu`, tangent basis `(t1, t2)` and friction coefficient `mu`.
pub(crate) fn write_rows(mu: f64, nu: [f64; 3], t: ([f64; 3], [f64; 3]), out: &mut [f64]) {
    let (t1, t2) = t;
    for a in 0..3 {
        out[a] = mu * nu[a];
        out[3 + a] = t1[a];
        out[6 + a] = t2[a];
    }
}
