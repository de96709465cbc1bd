//! Linear-algebra type aliases of the Subproblem 2 crate.

/// Dense, heap-allocated `f64` matrix (column-major, nalgebra).
pub type DMat = nalgebra::DMatrix<f64>;

/// Dense, heap-allocated `f64` column vector (nalgebra).
pub type DVec = nalgebra::DVector<f64>;
