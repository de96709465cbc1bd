//! Step 1 of Watanabe & Yoshikawa's method: the candidate grasps, by
//! geometric filtering alone (no dynamics, no solver).
//!
//! A candidate is a palm pose, a finger configuration per object pose and a
//! contact set; it survives only if at every pose of S_B the same contacts
//! can be held with the same IK branch inside the joint limits and without
//! interference (finger/object beyond the contacts, finger/finger,
//! palm/object). Every rejection is counted by its first failing reason.
//!
//! - [`setup`] / [`spatial_setup`]: a validated [`task::Task`] turned into a
//!   problem (hand loaded, object loaded and sampled, pose sets, vertex sets).
//! - [`planar_gen`]: the planar R1 rules (SPEC §5): base grid x ordered tip
//!   assignments x closed-form 2R IK branches, segment links against the
//!   outline.
//! - [`spatial_gen`]: approach poses, damped-least-squares IK with several
//!   seeds, finger/object and finger/finger interference and link contacts
//!   by parry (through `geometry::interference`).
//! - [`plan`]: the cost of a run before any work (stage sizes, memory,
//!   expected time).
//! - [`candidate`]: the candidate set type, pruning reasons and counts.
//! - [`progress`]: the work counter long phases update for a progress display.
//!
//! It may not name Subproblem 2, dynamics or the search: the `search` crate
//! evaluates the candidates this crate produces. Units are SI.

#![warn(missing_docs)]

pub mod candidate;
pub mod plan;
pub mod planar_gen;
pub mod progress;
pub mod setup;
pub mod spatial_gen;
pub mod spatial_setup;
