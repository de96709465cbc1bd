//! The task of Watanabe & Yoshikawa's grasp synthesis, as a TOML file: the
//! hand and the object, the object poses S_B (B_r first), the required
//! acceleration set A_R and equilibrium-force set W_R (with its
//! gravitational part W_g), the candidate palm poses and contact points of
//! step 1, and the search options.
//!
//! This crate is the schema and its validation only: [`Task::from_file`]
//! reads a file, checks every value and resolves paths relative to the task
//! file, and every error names the file and the dotted key
//! ([`TaskError`]). It may not load hands, meshes or solve anything (it
//! depends only on serde, toml and sha2; [`fingerprint`] hashes the input
//! files); turning a task into a problem is the
//! `candidates` crate's job. The format is documented key by key in
//! `docs/tasks.md`.

#![warn(missing_docs)]

pub mod fingerprint;
mod schema;
pub mod size;

pub use fingerprint::{fingerprint, InputFile};

pub use schema::*;
