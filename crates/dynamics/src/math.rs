//! Type aliases of the dynamics crate (re-exported from `model::math`).

pub use model::math::{skew, DMat, DVec, Iso3, Mat3, Rot3, Vec3};

/// 6x6 matrix (spatial inertia, ordering (angular, linear)).
pub type Mat6 = nalgebra::Matrix6<f64>;
/// 6-vector (spatial motion or force, ordering (angular, linear)).
pub type Vec6 = nalgebra::Vector6<f64>;
