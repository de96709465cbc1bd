//! Test support shared by the geometry integration tests (and the
//! interference benchmark); each uses some of it.
#![allow(dead_code)]

use geometry::mesh::{MeshReport, TriMeshData};
use geometry::{
    load_object_urdf, CheckScratch, CheckTolerances, GeometryError, HandShapes, MassSpec,
    ObjectModel, PruneReason, TipContact, UrdfObjectOptions,
};
use model::math::Iso3;
use model::{Hand, HandData};
use std::path::Path;

/// The YCB object `objects/ycb/<name>.urdf` of the shared data folder `dir`,
/// with the default options.
pub fn ycb(dir: &Path, name: &str) -> ObjectModel {
    let path = dir.join(format!("objects/ycb/{name}.urdf"));
    load_object_urdf(&path, &UrdfObjectOptions::default()).unwrap_or_else(|e| panic!("{e}"))
}

/// A hand at mid-range joint values (`q`, rad or m), ready for
/// [`HandShapes::check`]: its collision shapes, its kinematic data (forward
/// kinematics done at `q`), the check's scratch, no tip contacts and the
/// default tolerances.
pub struct MidHand {
    /// The hand's collision shapes.
    pub shapes: HandShapes,
    /// Forward kinematics at `q`.
    pub data: HandData,
    /// Scratch of the check.
    pub scratch: CheckScratch,
    /// The mid-range joint values.
    pub q: Vec<f64>,
    /// No tip contact on any finger.
    pub tips: Vec<Option<TipContact>>,
    /// The default tolerances.
    pub tol: CheckTolerances,
}

impl MidHand {
    /// The hand's shapes and its kinematics at mid-range.
    pub fn new(hand: &Hand) -> Result<Self, GeometryError> {
        let shapes = HandShapes::new(hand)?;
        let mut data = HandData::new(hand);
        let scratch = CheckScratch::new(&shapes);
        let q = hand.q_mid();
        model::forward_kinematics(hand, &mut data, &q);
        Ok(Self {
            shapes,
            data,
            scratch,
            q,
            tips: vec![None; hand.fingers.len()],
            tol: CheckTolerances::default(),
        })
    }

    /// The check of `object` at `X_WO` (m) with the palm at the origin of W:
    /// the number of link contacts, or why it is pruned.
    #[allow(non_snake_case)]
    pub fn check(
        &mut self,
        hand: &Hand,
        object: &ObjectModel,
        X_WO: &Iso3,
    ) -> Result<usize, PruneReason> {
        let c = self.shapes.check(
            hand,
            &self.data,
            &Iso3::identity(),
            object,
            X_WO,
            &self.tips,
            &self.tol,
            &mut self.scratch,
        );
        c.map(|c| c.len())
    }
}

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
