//! The exact planar friction cone (`d = 2`): two edges,
//! `mu f_n + f_t >= 0` and `mu f_n - f_t >= 0`, with `f_n = n . f`,
//! `f_t = t . f`, `t = (-n_y, n_x)` (the normal rotated by +90 degrees).

/// Rows per contact.
pub(crate) const ROWS: usize = 2;

/// Writes the 2 x 2 row coefficients (`out[q * 2 + a]`) of a contact with
/// unit normal `n` (into the object) and friction coefficient `mu`.
pub(crate) fn write_rows(mu: f64, n: [f64; 2], out: &mut [f64]) {
    let (nx, ny) = (n[0], n[1]);
    let (tx, ty) = (-ny, nx);
    out[0] = mu * nx + tx;
    out[1] = mu * ny + ty;
    out[2] = mu * nx - tx;
    out[3] = mu * ny - ty;
}
