//! Error type of the search crate.

/// Errors of Subproblem 1 and the search.
///
/// Infeasibility is **not** an error: a Subproblem 2 that is infeasible is
/// the value [`sub2::Sub2Result::Infeasible`], a candidate infeasible
/// somewhere is [`crate::sub1::Sub1Result::Infeasible`]. Errors are
/// malformed input, inconsistent options and solver failures (see
/// [`sub2::Error`]).
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A Subproblem 2 failure (malformed instance, solver breakdown after
    /// its fallback).
    #[error(transparent)]
    Sub2(#[from] sub2::Error),
    /// A matrix or vector has the wrong shape, or sizes disagree (candidate
    /// data against the task's vertex sets).
    #[error("dimension mismatch: {0}")]
    Dimension(String),
    /// Search options are inconsistent.
    #[error("invalid options: {0}")]
    InvalidOptions(String),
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
