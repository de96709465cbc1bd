//! Linear-algebra type aliases of the search crate (those of Subproblem 2).

pub use sub2::math::{DMat, DVec};
