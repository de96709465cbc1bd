//! Error type of the Subproblem 2 crate.

/// Errors of Subproblem 2.
///
/// Infeasibility of a Subproblem 2 is **not** an error: it is the value
/// [`crate::Sub2Result::Infeasible`]. Errors are malformed input, and
/// solver failures that are neither a solution nor an infeasibility
/// certificate (iteration limit, numerical breakdown), after the fallback
/// re-solve described in [`crate::clarabel`].
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A matrix or vector has the wrong shape, or sizes disagree.
    #[error("dimension mismatch: {0}")]
    Dimension(String),
    /// Input data is malformed (non-finite entries, non-positive friction
    /// coefficient, zero normal, entries outside the declared finger
    /// structure, ...).
    #[error("invalid Subproblem 2 instance: {0}")]
    InvalidInstance(String),
    /// The solver was used out of order (e.g. solved before a grasp was
    /// loaded).
    #[error("invalid options: {0}")]
    InvalidOptions(String),
    /// Clarabel refused to set up the problem.
    #[error("clarabel setup failed: {0}")]
    Setup(String),
    /// Clarabel ended without a solution or an infeasibility certificate,
    /// even after the fallback re-solve with clarabel's default settings.
    #[error("clarabel failed: status {status}")]
    Solver {
        /// The clarabel status, formatted with `{:?}`.
        status: String,
    },
}

impl Error {
    /// A solve without a successfully loaded grasp.
    pub(crate) fn no_grasp() -> Error {
        Error::InvalidOptions("Sub2Solver::solve called without a successfully loaded grasp".into())
    }
}

/// Result alias of the Subproblem 2 crate.
pub type Result<T> = std::result::Result<T, Error>;
