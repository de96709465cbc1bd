//! Test support shared by the geometry integration tests.

use geometry::mesh::{MeshReport, TriMeshData};
use geometry::{MassSpec, ObjectModel};
use std::path::Path;

/// The object `name` (its path shown as `<name>`) from `mesh`, repaired,
/// with mass properties from the mesh (default density).
pub fn object_named(name: &str, mesh: TriMeshData) -> ObjectModel {
    let mut rep = MeshReport::default();
    let mesh = mesh.repaired(&mut rep);
    let path = format!("<{name}>");
    ObjectModel::from_mesh(
        name,
        Path::new(&path),
        mesh,
        rep,
        None,
        &MassSpec::default(),
        None,
    )
    .unwrap()
}
