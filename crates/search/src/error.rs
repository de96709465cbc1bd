//! Error type of the search crate.

/// Errors of Subproblem 2 / Subproblem 1 / the search.
///
/// Infeasibility of a Subproblem 2 is **not** an error: it is the value
/// [`crate::sub2::Sub2Result::Infeasible`]. Errors are malformed input, and
/// solver failures that are neither a solution nor an infeasibility
/// certificate (iteration limit, numerical breakdown), after the fallback
/// re-solve described in [`crate::sub2`].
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
    /// Search or solver options are inconsistent.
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
    /// The candidate data provider failed for candidate `candidate` at pose
    /// `pose`.
    #[error("candidate {candidate}, pose {pose}: {source}")]
    Candidate {
        /// Candidate index.
        candidate: usize,
        /// Pose index I.
        pose: usize,
        /// The provider's error.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
}

/// Result alias of the search crate.
pub type Result<T> = std::result::Result<T, Error>;
