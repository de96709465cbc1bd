//! Errors of the geometry crate. Every variant names the file (or the
//! in-memory element) and the element at fault.

use std::path::PathBuf;

/// Error while loading geometry or building shapes.
#[derive(Debug, thiserror::Error)]
pub enum GeometryError {
    /// A file could not be read.
    #[error("{path}: cannot read: {source}")]
    Io {
        /// File that failed.
        path: PathBuf,
        /// Underlying I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The file is not a valid mesh / URDF of its format.
    #[error("{path}: cannot parse {format}: {message}")]
    Parse {
        /// File at fault.
        path: PathBuf,
        /// "STL", "OBJ", "URDF".
        format: &'static str,
        /// Parser message.
        message: String,
    },
    /// The file extension is not a supported mesh format.
    #[error("{path}: unsupported mesh format '{extension}' (supported: .stl, .obj)")]
    UnsupportedFormat {
        /// File at fault.
        path: PathBuf,
        /// Its extension.
        extension: String,
    },
    /// The mesh holds no usable triangle.
    #[error("{path}: mesh has no triangles{detail}")]
    EmptyMesh {
        /// File at fault.
        path: PathBuf,
        /// Extra detail (e.g. how many degenerate triangles were removed).
        detail: String,
    },
    /// A vertex coordinate is NaN or infinite.
    #[error("{path}: vertex {vertex} has a non-finite coordinate ({x}, {y}, {z})")]
    NonFiniteVertex {
        /// File at fault.
        path: PathBuf,
        /// Vertex index (0-based, in file order).
        vertex: usize,
        /// Coordinates as read.
        x: f64,
        /// Coordinates as read.
        y: f64,
        /// Coordinates as read.
        z: f64,
    },
    /// A face refers to a vertex that does not exist.
    #[error("{path}: triangle {triangle} refers to vertex {vertex}, but there are only {count}")]
    BadIndex {
        /// File at fault.
        path: PathBuf,
        /// Triangle index.
        triangle: usize,
        /// The bad vertex index.
        vertex: usize,
        /// Number of vertices.
        count: usize,
    },
    /// A scale, mass, density, size... is not acceptable.
    #[error("{path}: {element}: {message}")]
    BadValue {
        /// File (or in-memory source name) at fault.
        path: PathBuf,
        /// Element at fault (e.g. "scale", "link 'base_link' inertial").
        element: String,
        /// What is wrong.
        message: String,
    },
    /// An operation needs a closed (watertight) surface and the mesh is not.
    #[error("{path}: {element}: surface is not closed ({open_edges} edges not shared by exactly two triangles); {needed}")]
    NotClosed {
        /// File at fault.
        path: PathBuf,
        /// Element (e.g. "component 2").
        element: String,
        /// Number of boundary or non-manifold edges.
        open_edges: usize,
        /// What needed a closed surface.
        needed: String,
    },
    /// A URDF element is missing or unsupported.
    #[error("{path}: {element}: {message}")]
    Urdf {
        /// URDF file.
        path: PathBuf,
        /// Element at fault (link, collision index...).
        element: String,
        /// What is wrong.
        message: String,
    },
    /// A planar outline is not a simple polygon with positive area.
    #[error("planar outline '{name}': {message}")]
    BadOutline {
        /// Outline name.
        name: String,
        /// What is wrong.
        message: String,
    },
    /// A shape could not be built (parry refused it).
    #[error("{path}: {element}: cannot build collision shape: {message}")]
    Shape {
        /// File (or source) at fault.
        path: PathBuf,
        /// Element (link and collision index, component...).
        element: String,
        /// What went wrong.
        message: String,
    },
}
