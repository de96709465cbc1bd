//! Errors of the model crate. Every variant names the file and the URDF or
//! hand-description element at fault.

use std::path::PathBuf;

/// Error while loading or querying a hand model.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// A file could not be read.
    #[error("{path}: cannot read: {source}")]
    Io {
        /// File that failed.
        path: PathBuf,
        /// Underlying I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The URDF is not well-formed XML or does not follow the URDF schema.
    #[error("{path}: malformed URDF: {message}")]
    Urdf {
        /// URDF file.
        path: PathBuf,
        /// Parser message (from urdf-rs).
        message: String,
    },
    /// A joint names a parent or child link that does not exist.
    #[error("{path}: joint '{joint}' names {role} link '{link}', which is not defined")]
    MissingLink {
        /// URDF file.
        path: PathBuf,
        /// Joint at fault.
        joint: String,
        /// "parent" or "child".
        role: &'static str,
        /// The missing link name.
        link: String,
    },
    /// The links and joints do not form a tree.
    #[error("{path}: kinematic loop: {detail}")]
    KinematicLoop {
        /// URDF file.
        path: PathBuf,
        /// What was found (e.g. link with two parent joints).
        detail: String,
    },
    /// A link's inertial is invalid (NaN, negative mass, inertia not PSD).
    #[error("{path}: link '{link}': bad inertial: {what}")]
    BadInertial {
        /// URDF file.
        path: PathBuf,
        /// Link at fault.
        link: String,
        /// What is wrong.
        what: String,
    },
    /// A joint is invalid (zero axis, NaN origin, lower > upper, unsupported type).
    #[error("{path}: joint '{joint}': {what}")]
    BadJoint {
        /// URDF file.
        path: PathBuf,
        /// Joint at fault.
        joint: String,
        /// What is wrong.
        what: String,
    },
    /// A collision geometry is invalid (non-positive size, NaN).
    #[error("{path}: link '{link}': bad collision geometry: {what}")]
    BadGeometry {
        /// URDF file.
        path: PathBuf,
        /// Link at fault.
        link: String,
        /// What is wrong.
        what: String,
    },
    /// A collision mesh could not be found.
    #[error("{path}: link '{link}': collision mesh '{uri}' not found (tried: {tried})")]
    MeshNotFound {
        /// URDF file.
        path: PathBuf,
        /// Link owning the mesh.
        link: String,
        /// URI as written in the URDF.
        uri: String,
        /// Candidate paths or package search that failed.
        tried: String,
    },
    /// The hand description (TOML) cannot be parsed.
    #[error("{path}: {message}")]
    DescriptionParse {
        /// Description file.
        path: PathBuf,
        /// Parser message (names the key and line).
        message: String,
    },
    /// The hand description is inconsistent with the URDF.
    #[error("{path}: {element}: {what}")]
    Description {
        /// Description file (or the URDF when the default description failed).
        path: PathBuf,
        /// Element at fault (e.g. `finger 'index'.tip_link`).
        element: String,
        /// What is wrong.
        what: String,
    },
    /// A joint-value assignment names an unknown joint or is malformed.
    #[error("joint assignment '{assignment}': {what}")]
    BadAssignment {
        /// The assignment text.
        assignment: String,
        /// What is wrong.
        what: String,
    },
}
