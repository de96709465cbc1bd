//! graspsynth `geometry`: objects, contact candidates, interference and
//! link-contact detection (SPEC §4, §5, §6), with parry.
//!
//! - [`mesh`]: STL/OBJ loading, repairs, components, orientation, convexity.
//! - [`object`]: [`ObjectModel`] (sampling surface + collision pieces + mass
//!   properties) from a mesh or a one-link URDF; [`PlanarOutline`].
//! - [`sample`]: contact candidates (planar perimeter rule; spatial
//!   farthest-point samples with outward normals).
//! - [`interference`]: [`HandShapes`] and the per-candidate check.
//! - [`planar`]: the R1 rules on 2D segments and polygons.
//!
//! Frames are named in variables: W world, P palm, L link, O object
//! (`X_WO` = pose of O in W, `p_W` = point in W). Units: SI (m, kg, rad).
//! Built models are immutable and `Send + Sync`; queries take per-thread
//! scratch.

#![warn(missing_docs)]

pub mod error;
pub mod interference;
pub mod mesh;
pub mod object;
pub mod planar;
pub mod sample;
pub mod support;

pub use error::GeometryError;
pub use interference::{
    tip_center, tip_error, CheckOutcome, CheckScratch, CheckTolerances, HandShapes, LinkContact,
    LinkShape, PruneKind, PruneReason, TipContact,
};
pub use mesh::{load_mesh, MeshReport, TriMeshData};
pub use object::{
    load_object_mesh, load_object_urdf, object_urdf_files, MassProps, MassSpec, ObjectModel, Piece,
    PlanarOutline, Surface, SurfaceDistance, SurfaceSource, UrdfObjectOptions,
};
pub use planar::{
    classify_link, polygon_intersects_rect, segment_depth, segments_cross, LinkClass, LinkRole,
    PlanarRules,
};
pub use sample::{
    planar_perimeter, spatial_samples, EdgeExclusion, PlanarCandidate, SampleOptions,
    SurfaceCandidate,
};

#[cfg(test)]
mod send_sync {
    fn is_send_sync<T: Send + Sync>() {}
    #[test]
    fn models_are_send_sync() {
        is_send_sync::<crate::ObjectModel>();
        is_send_sync::<crate::HandShapes>();
        is_send_sync::<crate::CheckScratch>();
    }
}
