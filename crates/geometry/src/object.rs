//! Objects to grasp: a surface for sampling contact candidates, collision
//! pieces for interference, and mass properties. All in the object frame O
//! (m, kg, kg m^2).
//!
//! A mesh is split into its edge-connected components (the YCB
//! `textured_vhacd.stl` files are several convex hulls fused into one file);
//! each component becomes a [`Piece`]: a parry `ConvexPolyhedron` when the
//! component is closed and convex (see [`TriMeshData::is_convex`]), a parry
//! `TriMesh` otherwise.

use crate::error::GeometryError;
use crate::mesh::{load_mesh, mem_path, MeshReport, TriMeshData, P3, V3};
use crate::support::HullSupport;
use model::math::{iso_from_xyz_rpy, Iso3, Mat3};
use nalgebra::Vector2;
use parry3d_f64::bounding_volume::Aabb;
use parry3d_f64::mass_properties::MassProperties;
use parry3d_f64::query::PointQuery;
use parry3d_f64::shape::{ConvexPolyhedron, SharedShape, TriMesh, TriMeshFlags};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// One collision piece of an object, in the object frame O.
#[derive(Clone)]
pub struct Piece {
    /// The parry shape (vertices in O, so its pose is the identity in O).
    pub shape: SharedShape,
    /// Whether `shape` is a convex polyhedron (else a triangle mesh).
    pub convex: bool,
    /// Whether the component's surface is closed (watertight).
    pub closed: bool,
    /// Bounding box in O (m).
    pub aabb: Aabb,
    /// `shape`'s support function, faster and bit for bit parry's, when
    /// `shape` is a convex polyhedron (see [`crate::support`]).
    pub support: Option<Arc<HullSupport>>,
    /// The component's triangles (oriented outward), in O.
    pub mesh: Arc<TriMeshData>,
}

impl std::fmt::Debug for Piece {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Piece")
            .field("convex", &self.convex)
            .field("closed", &self.closed)
            .field("triangles", &self.mesh.triangles.len())
            .field("aabb", &self.aabb)
            .finish()
    }
}

/// Mass properties of an object.
#[allow(non_snake_case)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MassProps {
    /// Mass (kg), > 0.
    pub mass: f64,
    /// Centre of mass C in O (m).
    pub p_OC: V3,
    /// Rotational inertia about C, expressed in O (kg m^2).
    pub I_C: Mat3,
}

/// How to obtain mass properties. Anything left `None` is computed from the
/// collision pieces at uniform density (which needs closed pieces).
#[allow(non_snake_case)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MassSpec {
    /// Mass (kg). `None`: `density * volume` (or the URDF mass for URDF objects).
    pub mass: Option<f64>,
    /// Density (kg/m^3) used when no mass is given. Default 1000.
    pub density: f64,
    /// Centre of mass in O (m). `None`: from the mesh.
    pub p_OC: Option<V3>,
    /// Inertia about the centre of mass, in O (kg m^2). `None`: from the mesh,
    /// scaled to the mass.
    pub I_C: Option<Mat3>,
}

impl Default for MassSpec {
    fn default() -> Self {
        Self {
            mass: None,
            density: 1000.0,
            p_OC: None,
            I_C: None,
        }
    }
}

impl MassSpec {
    /// Given mass (kg), the rest from the mesh.
    pub fn with_mass(mass: f64) -> Self {
        Self {
            mass: Some(mass),
            ..Default::default()
        }
    }
}

/// The sampling surface of an object, in O.
#[derive(Debug, Clone)]
pub struct Surface {
    /// Triangles, consistently oriented outward where possible.
    pub mesh: TriMeshData,
    /// Outward unit normal of each triangle.
    pub normals: Vec<V3>,
    /// Area of each triangle (m^2).
    pub areas: Vec<f64>,
    /// Index of the piece each triangle belongs to (`u32::MAX` when the
    /// surface is not made of the collision pieces).
    pub piece: Vec<u32>,
    /// Whether the surface is the union of the pieces' surfaces (then
    /// samples inside another piece are internal faces and are rejected).
    pub from_pieces: bool,
}

impl Surface {
    fn new(mesh: TriMeshData, piece: Vec<u32>, from_pieces: bool) -> Self {
        let mut normals = Vec::with_capacity(mesh.triangles.len());
        let mut areas = Vec::with_capacity(mesh.triangles.len());
        for t in 0..mesh.triangles.len() {
            let c = mesh.cross(t);
            let n = c.norm();
            areas.push(0.5 * n);
            normals.push(if n > 0.0 { c / n } else { V3::zeros() });
        }
        Self {
            mesh,
            normals,
            areas,
            piece,
            from_pieces,
        }
    }

    /// Total area (m^2).
    pub fn area(&self) -> f64 {
        self.areas.iter().sum()
    }
}

/// An object: immutable, `Send + Sync`, built once and shared.
#[allow(non_snake_case)]
#[derive(Debug, Clone)]
pub struct ObjectModel {
    /// Name (URDF robot name or file stem).
    pub name: String,
    /// File it was loaded from.
    pub source: PathBuf,
    /// Surface for sampling contact candidates.
    pub surface: Arc<Surface>,
    /// Collision pieces.
    pub pieces: Vec<Piece>,
    /// Mass properties.
    pub mass: MassProps,
    /// Bounding box of all pieces in O (m).
    pub aabb: Aabb,
    /// What the mesh repairs did.
    pub report: MeshReport,
    /// Things worth telling the user once (open pieces, mass from overlapping pieces...).
    pub warnings: Vec<String>,
}

/// Which mesh of a URDF object is sampled for contact candidates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SurfaceSource {
    /// The collision pieces (default): samples lie exactly on the geometry
    /// used for interference; faces inside other pieces are rejected.
    #[default]
    Collision,
    /// The visual mesh (finer, but only approximately on the collision pieces).
    Visual,
}

/// Options for [`load_object_urdf`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct UrdfObjectOptions {
    /// Surface to sample.
    pub surface: SurfaceSource,
    /// Overrides (mass defaults to the URDF mass).
    pub mass: MassSpec,
    /// Take the centre of mass and inertia from the URDF `<inertial>` instead
    /// of the mesh (off by default: the YCB inertias are placeholders).
    pub use_urdf_inertia: bool,
}

/// Load an object from a mesh file (STL or OBJ), coordinates multiplied by
/// `scale` (per axis; use `V3::repeat(0.001)` for a mesh in mm). The object
/// frame is the mesh frame.
pub fn load_object_mesh(
    path: &Path,
    scale: V3,
    mass: MassSpec,
) -> Result<ObjectModel, GeometryError> {
    let (mesh, report) = load_mesh(path, scale)?;
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    ObjectModel::from_mesh(&name, path, mesh, report, None, &mass, None)
}

fn urdf_err(path: &Path, element: impl Into<String>, message: impl Into<String>) -> GeometryError {
    GeometryError::Urdf {
        path: path.to_path_buf(),
        element: element.into(),
        message: message.into(),
    }
}

fn urdf_geometry_mesh(
    path: &Path,
    element: &str,
    origin: &urdf_rs::Pose,
    geometry: &urdf_rs::Geometry,
    report: &mut MeshReport,
) -> Result<TriMeshData, GeometryError> {
    let dir = path.parent().unwrap_or(Path::new("."));
    let x = iso_from_xyz_rpy(origin.xyz.0, origin.rpy.0);
    if !(origin
        .xyz
        .0
        .iter()
        .chain(origin.rpy.0.iter())
        .all(|v| v.is_finite()))
    {
        return Err(urdf_err(path, element, "origin is not finite"));
    }
    let mut m = match geometry {
        urdf_rs::Geometry::Mesh { filename, scale } => {
            let file = model::resolve::resolve_uri(filename, dir, &model::PackagePaths::default())
                .map_err(|e| urdf_err(path, element, e))?;
            let s = scale.as_ref().map(|s| s.0).unwrap_or([1.0; 3]);
            let (m, r) = load_mesh(&file, V3::new(s[0], s[1], s[2]))?;
            report.vertices_read += r.vertices_read;
            report.triangles_read += r.triangles_read;
            report.vertices_merged += r.vertices_merged;
            report.degenerate_removed += r.degenerate_removed;
            report.duplicates_removed += r.duplicates_removed;
            report.triangles_flipped += r.triangles_flipped;
            m
        }
        urdf_rs::Geometry::Box { size } => {
            if !size.0.iter().all(|v| v.is_finite() && *v > 0.0) {
                return Err(urdf_err(
                    path,
                    element,
                    "box size must be finite and positive",
                ));
            }
            TriMeshData::cuboid(V3::new(size.0[0], size.0[1], size.0[2]))
        }
        urdf_rs::Geometry::Sphere { radius } => {
            if !(radius.is_finite() && *radius > 0.0) {
                return Err(urdf_err(
                    path,
                    element,
                    "sphere radius must be finite and positive",
                ));
            }
            TriMeshData::uv_sphere(*radius, 24, 48)
        }
        other => {
            return Err(urdf_err(
                path,
                element,
                format!("unsupported object geometry {other:?} (use a mesh, box or sphere)"),
            ))
        }
    };
    m.transform(&x);
    Ok(m)
}

/// Reads and parses the URDF file `path`.
fn read_urdf(path: &Path) -> Result<urdf_rs::Robot, GeometryError> {
    let text = std::fs::read_to_string(path).map_err(|source| GeometryError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let robot = urdf_rs::read_from_string(&text).map_err(|e| GeometryError::Parse {
        path: path.to_path_buf(),
        format: "URDF",
        message: e.to_string(),
    })?;
    Ok(robot)
}

/// The mesh files an object URDF names (collision and visual elements, in
/// that order, each once): the URI as written and the resolved path. What a
/// table records as the object's input files (with their hashes).
pub fn object_urdf_files(path: &Path) -> Result<Vec<(String, PathBuf)>, GeometryError> {
    let robot = read_urdf(path)?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut out: Vec<(String, PathBuf)> = Vec::new();
    for link in &robot.links {
        let geoms = link
            .collision
            .iter()
            .map(|c| &c.geometry)
            .chain(link.visual.iter().map(|v| &v.geometry));
        for g in geoms {
            if let urdf_rs::Geometry::Mesh { filename, .. } = g {
                let file =
                    model::resolve::resolve_uri(filename, dir, &model::PackagePaths::default())
                        .map_err(|e| urdf_err(path, format!("link '{}'", link.name), e))?;
                if !out.iter().any(|(_, p)| *p == file) {
                    out.push((filename.clone(), file));
                }
            }
        }
    }
    Ok(out)
}

/// Load an object from a URDF with exactly one link (as the YCB files):
/// collision elements (meshes with origin offset and scale, boxes, spheres)
/// become the pieces, the `<inertial>` mass is the mass (overridable). The
/// object frame O is the link frame.
pub fn load_object_urdf(
    path: &Path,
    opts: &UrdfObjectOptions,
) -> Result<ObjectModel, GeometryError> {
    let robot = read_urdf(path)?;
    if robot.links.len() != 1 {
        return Err(urdf_err(
            path,
            "robot",
            format!(
                "an object URDF must hold exactly one link, found {}",
                robot.links.len()
            ),
        ));
    }
    let link = &robot.links[0];
    if link.collision.is_empty() {
        return Err(urdf_err(
            path,
            format!("link '{}'", link.name),
            "has no <collision>",
        ));
    }
    let mut report = MeshReport::default();
    let mut coll = TriMeshData {
        vertices: vec![],
        triangles: vec![],
    };
    for (i, c) in link.collision.iter().enumerate() {
        let el = format!("link '{}' collision {i}", link.name);
        let m = urdf_geometry_mesh(path, &el, &c.origin, &c.geometry, &mut report)?;
        coll.append(&m);
    }
    let visual = if opts.surface == SurfaceSource::Visual {
        if link.visual.is_empty() {
            return Err(urdf_err(
                path,
                format!("link '{}'", link.name),
                "has no <visual> to sample",
            ));
        }
        let mut v = TriMeshData {
            vertices: vec![],
            triangles: vec![],
        };
        for (i, vis) in link.visual.iter().enumerate() {
            let el = format!("link '{}' visual {i}", link.name);
            let mut r = MeshReport::default();
            v.append(&urdf_geometry_mesh(
                path,
                &el,
                &vis.origin,
                &vis.geometry,
                &mut r,
            )?);
        }
        Some(v)
    } else {
        None
    };
    let inertial = &link.inertial;
    let urdf_mass = inertial.mass.value;
    let mut spec = opts.mass;
    if spec.mass.is_none() {
        if !(urdf_mass.is_finite() && urdf_mass > 0.0) {
            return Err(urdf_err(
                path,
                format!("link '{}' inertial", link.name),
                format!("mass must be positive (got {urdf_mass}); give one in the mass spec"),
            ));
        }
        spec.mass = Some(urdf_mass);
    }
    if opts.use_urdf_inertia {
        let x = iso_from_xyz_rpy(inertial.origin.xyz.0, inertial.origin.rpy.0);
        let i = &inertial.inertia;
        let i_c = Mat3::new(
            i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
        );
        let r = x.rotation.to_rotation_matrix();
        spec.p_OC.get_or_insert(x.translation.vector);
        spec.I_C.get_or_insert(r * i_c * r.transpose());
    }
    // The collision mesh needs the repairs applied to it as one mesh.
    let coll = coll.repaired(&mut report);
    let visual = visual.map(|v| v.repaired(&mut MeshReport::default()));
    ObjectModel::from_mesh(&robot.name, path, coll, report, visual, &spec, None)
}

fn aabb_of(points: &[P3]) -> Aabb {
    Aabb::from_points(points.iter().copied())
}

impl ObjectModel {
    /// Build an object from a repaired mesh in O (see [`crate::mesh`]). The
    /// pieces are its edge-connected components; the surface is `surface` if
    /// given, else the mesh itself. `name`/`source` are for messages.
    /// `X_OM` (optional) is applied to the mesh first.
    #[allow(non_snake_case)]
    pub fn from_mesh(
        name: &str,
        source: &Path,
        mut mesh: TriMeshData,
        report: MeshReport,
        surface: Option<TriMeshData>,
        mass: &MassSpec,
        X_OM: Option<&Iso3>,
    ) -> Result<Self, GeometryError> {
        if let Some(x) = X_OM {
            mesh.transform(x);
        }
        if mesh.triangles.is_empty() {
            return Err(GeometryError::EmptyMesh {
                path: source.to_path_buf(),
                detail: String::new(),
            });
        }
        let mut warnings = Vec::new();
        let comps = mesh.components();
        let mut pieces = Vec::with_capacity(comps.len());
        let mut tri_piece = vec![0u32; mesh.triangles.len()];
        let mut surf = TriMeshData {
            vertices: vec![],
            triangles: vec![],
        };
        let mut surf_piece = Vec::new();
        for (ci, comp) in comps.iter().enumerate() {
            let sub = mesh.submesh(comp);
            for &t in comp {
                tri_piece[t as usize] = ci as u32;
            }
            let mut closed = sub.is_closed();
            let mut on_hull = sub.lies_on_hull();
            let element = format!("component {ci}");
            if !closed && on_hull {
                // Only small holes are closed by the hull (>= 90 % of the hull
                // area present); a largely open convex sheet stays open.
                let (hv, ht) = parry3d_f64::transformation::convex_hull(&sub.vertices);
                let hull = TriMeshData {
                    vertices: hv,
                    triangles: ht,
                };
                on_hull = sub.area() >= 0.9 * hull.area();
            }
            if !closed && on_hull {
                // An open fragment of a convex surface (fused convex pieces
                // whose pairing failed): its convex hull closes it.
                warnings.push(format!(
                    "{}: {element} is open ({} open edges) but convex: closed by its convex hull",
                    source.display(),
                    sub.open_edges()
                ));
            }
            let convex = on_hull;
            let shape = if convex {
                ConvexPolyhedron::from_convex_hull(&sub.vertices).map(SharedShape::new)
            } else {
                None
            };
            let (shape, convex) = match shape {
                Some(s) => {
                    closed = true;
                    (s, true)
                }
                None => {
                    let flags = if closed {
                        TriMeshFlags::ORIENTED
                    } else {
                        TriMeshFlags::empty()
                    };
                    let tm =
                        TriMesh::with_flags(sub.vertices.clone(), sub.triangles.clone(), flags)
                            .or_else(|_| TriMesh::new(sub.vertices.clone(), sub.triangles.clone()))
                            .map_err(|e| GeometryError::Shape {
                                path: source.to_path_buf(),
                                element: element.clone(),
                                message: format!("{e:?}"),
                            })?;
                    (SharedShape::new(tm), false)
                }
            };
            if !closed {
                warnings.push(format!(
                    "{}: {element} is not closed ({} open edges): used as a surface-only triangle mesh",
                    source.display(),
                    sub.open_edges()
                ));
            }
            surf_piece.extend(std::iter::repeat_n(ci as u32, sub.triangles.len()));
            surf.append(&sub);
            let support = HullSupport::of_shape(&shape);
            pieces.push(Piece {
                support,
                shape,
                convex,
                closed,
                aabb: aabb_of(&sub.vertices),
                mesh: Arc::new(sub),
            });
        }
        let aabb = aabb_of(&mesh.vertices);
        let surface = match surface {
            Some(mut s) => {
                if let Some(x) = X_OM {
                    s.transform(x);
                }
                let n = s.triangles.len();
                Surface::new(s, vec![u32::MAX; n], false)
            }
            None => Surface::new(surf, surf_piece, true),
        };
        if surface.mesh.triangles.is_empty() {
            return Err(GeometryError::EmptyMesh {
                path: source.to_path_buf(),
                detail: " (sampling surface)".into(),
            });
        }
        let mass = compute_mass(source, &pieces, mass, &mut warnings)?;
        Ok(Self {
            name: name.to_string(),
            source: source.to_path_buf(),
            surface: Arc::new(surface),
            pieces,
            mass,
            aabb,
            report,
            warnings,
        })
    }

    /// Number of convex pieces.
    pub fn convex_pieces(&self) -> usize {
        self.pieces.iter().filter(|p| p.convex).count()
    }

    /// Signed distance (m) from point `p_O` (object frame) to the object's
    /// surface — negative inside a closed piece — with the nearest surface
    /// point and the outward unit normal there (from `p_O` away from the
    /// object when outside, toward the surface point when inside). The
    /// object is the union of its pieces: inside any closed piece is
    /// inside (the deepest such piece gives the point); outside all, the
    /// nearest piece does. Open pieces have no inside. Pieces whose box is
    /// farther than `max` (m) are skipped; `None` when all are, i.e. the
    /// distance exceeds `max`. No allocation.
    #[allow(non_snake_case)]
    pub fn signed_distance(&self, p_O: &V3, max: f64) -> Option<SurfaceDistance> {
        let p = P3::from(*p_O);
        let mut best: Option<SurfaceDistance> = None;
        for piece in &self.pieces {
            if piece.aabb.distance_to_local_point(&p, true) > max {
                continue;
            }
            let proj = piece.shape.project_local_point(&p, false);
            let d = proj.point - p;
            let dn = d.norm();
            let inside = proj.is_inside && piece.closed;
            let dist = if inside { -dn } else { dn };
            if best.as_ref().is_some_and(|b| b.distance <= dist) {
                continue;
            }
            let n_O = if dn > 0.0 {
                if inside {
                    d / dn
                } else {
                    -d / dn
                }
            } else {
                V3::zeros()
            };
            best = Some(SurfaceDistance {
                distance: dist,
                p_O: proj.point.coords,
                n_O,
            });
        }
        best
    }
}

/// Result of [`ObjectModel::signed_distance`].
#[allow(non_snake_case)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceDistance {
    /// Signed distance (m), negative inside the object.
    pub distance: f64,
    /// Nearest point of the surface, in O (m).
    pub p_O: V3,
    /// Outward unit normal of the surface at `p_O` as seen from the query
    /// point, in O (zero when the query point is on the surface).
    pub n_O: V3,
}

#[allow(non_snake_case)]
fn compute_mass(
    source: &Path,
    pieces: &[Piece],
    spec: &MassSpec,
    warnings: &mut Vec<String>,
) -> Result<MassProps, GeometryError> {
    let bad = |element: &str, message: String| GeometryError::BadValue {
        path: source.to_path_buf(),
        element: element.to_string(),
        message,
    };
    if let Some(m) = spec.mass {
        if !(m.is_finite() && m > 0.0) {
            return Err(bad("mass", format!("must be finite and positive, got {m}")));
        }
    }
    if !(spec.density.is_finite() && spec.density > 0.0) {
        return Err(bad(
            "density",
            format!("must be finite and positive, got {}", spec.density),
        ));
    }
    if let Some(c) = spec.p_OC {
        if !c.iter().all(|v| v.is_finite()) {
            return Err(bad("centre of mass", "must be finite".into()));
        }
    }
    if let Some(i) = spec.I_C {
        let sym = (i - i.transpose()).abs().max();
        let ev = i.symmetric_eigenvalues();
        let scale = i.abs().max().max(1e-300);
        if !i.iter().all(|v| v.is_finite()) || sym > 1e-9 * scale || ev.min() < -1e-9 * scale {
            return Err(bad(
                "inertia",
                "must be finite, symmetric and positive semi-definite".into(),
            ));
        }
    }
    let need_mesh = spec.mass.is_none() || spec.p_OC.is_none() || spec.I_C.is_none();
    let mut mesh_mp: Option<MassProperties> = None;
    if need_mesh {
        let open: Vec<usize> = (0..pieces.len()).filter(|&i| !pieces[i].closed).collect();
        if !open.is_empty() {
            let p = &pieces[open[0]];
            return Err(GeometryError::NotClosed {
                path: source.to_path_buf(),
                element: format!("component {}", open[0]),
                open_edges: p.mesh.open_edges(),
                needed: "mass properties from the mesh need closed pieces (give mass, centre of mass and inertia instead)".into(),
            });
        }
        let mut total = MassProperties::default();
        for p in pieces {
            let mp = if p.convex {
                p.shape.mass_properties(1.0)
            } else {
                MassProperties::from_trimesh(1.0, &p.mesh.vertices, &p.mesh.triangles)
            };
            total += mp;
        }
        if total.mass().is_nan() || total.mass() <= 0.0 {
            return Err(bad(
                "mesh",
                "encloses no volume: cannot compute mass properties".into(),
            ));
        }
        if pieces.len() > 1 {
            warnings.push(format!(
                "{}: mass properties summed over {} pieces (overlaps between pieces are counted twice)",
                source.display(),
                pieces.len()
            ));
        }
        mesh_mp = Some(total);
    }
    let volume = mesh_mp.map(|m| m.mass()).unwrap_or(0.0);
    let mass = spec.mass.unwrap_or(spec.density * volume);
    let p_OC = spec
        .p_OC
        .unwrap_or_else(|| mesh_mp.expect("mesh mass").local_com.coords);
    let I_C = match spec.I_C {
        Some(i) => i,
        None => {
            let mp = mesh_mp.expect("mesh mass");
            // Unit density inertia scaled to the mass, shifted to the chosen COM.
            let i_unit = mp.reconstruct_inertia_matrix() * (mass / mp.mass());
            let d = mp.local_com.coords - p_OC;
            i_unit + mass * (d.norm_squared() * Mat3::identity() - d * d.transpose())
        }
    };
    Ok(MassProps { mass, p_OC, I_C })
}

/// 2D vector (m).
pub type V2 = Vector2<f64>;

/// A planar object outline: a simple polygon, counter-clockwise, in the
/// object's frame (m). Vertex 0 is where arc length starts
/// ([`crate::sample::planar_perimeter`]).
#[derive(Debug, Clone, PartialEq)]
pub struct PlanarOutline {
    /// Name, for messages.
    pub name: String,
    /// Vertices, counter-clockwise (m).
    pub vertices: Vec<V2>,
}

impl PlanarOutline {
    /// Build an outline from vertices in order (either orientation: a
    /// clockwise list is reversed keeping vertex 0 first). Errors on fewer
    /// than 3 vertices, non-finite or repeated consecutive vertices, zero
    /// area, or self-intersection.
    pub fn new(name: &str, vertices: Vec<V2>) -> Result<Self, GeometryError> {
        let bad = |m: String| GeometryError::BadOutline {
            name: name.to_string(),
            message: m,
        };
        let n = vertices.len();
        if n < 3 {
            return Err(bad(format!("needs at least 3 vertices, got {n}")));
        }
        if let Some(i) = vertices
            .iter()
            .position(|v| !v.iter().all(|c| c.is_finite()))
        {
            return Err(bad(format!("vertex {i} is not finite")));
        }
        for i in 0..n {
            if vertices[i] == vertices[(i + 1) % n] {
                return Err(bad(format!("vertices {i} and {} coincide", (i + 1) % n)));
            }
        }
        let mut o = Self {
            name: name.into(),
            vertices,
        };
        let a = o.signed_area();
        let scale = o.perimeter();
        if a.abs() <= 1e-12 * scale * scale {
            return Err(bad("has zero area".into()));
        }
        for i in 0..n {
            for j in i + 1..n {
                if j == i + 1 || (i == 0 && j == n - 1) {
                    continue;
                }
                let (p, q) = (o.vertices[i], o.vertices[(i + 1) % n]);
                let (r, s) = (o.vertices[j], o.vertices[(j + 1) % n]);
                if crate::planar::segments_intersect(p, q, r, s) {
                    return Err(bad(format!(
                        "edges {i} and {j} intersect (not a simple polygon)"
                    )));
                }
            }
        }
        if a < 0.0 {
            o.vertices[1..].reverse();
        }
        Ok(o)
    }

    /// Axis-aligned rectangle `width` x `height` (m) centred at the origin,
    /// vertex 0 at the lower-left corner.
    pub fn rectangle(name: &str, width: f64, height: f64) -> Result<Self, GeometryError> {
        let (w, h) = (width / 2.0, height / 2.0);
        Self::new(
            name,
            vec![
                V2::new(-w, -h),
                V2::new(w, -h),
                V2::new(w, h),
                V2::new(-w, h),
            ],
        )
    }

    /// Signed area (m^2), positive when counter-clockwise.
    pub fn signed_area(&self) -> f64 {
        let n = self.vertices.len();
        (0..n)
            .map(|i| {
                let (a, b) = (self.vertices[i], self.vertices[(i + 1) % n]);
                a.x * b.y - a.y * b.x
            })
            .sum::<f64>()
            / 2.0
    }

    /// Area (m^2).
    pub fn area(&self) -> f64 {
        self.signed_area().abs()
    }

    /// Perimeter (m).
    pub fn perimeter(&self) -> f64 {
        let n = self.vertices.len();
        (0..n)
            .map(|i| (self.vertices[(i + 1) % n] - self.vertices[i]).norm())
            .sum()
    }

    /// Area centroid (m).
    pub fn centroid(&self) -> V2 {
        let n = self.vertices.len();
        let mut c = V2::zeros();
        for i in 0..n {
            let (a, b) = (self.vertices[i], self.vertices[(i + 1) % n]);
            c += (a + b) * (a.x * b.y - a.y * b.x);
        }
        c / (6.0 * self.signed_area())
    }

    /// Polar moment of inertia about the centroid of a uniform lamina of
    /// `mass` (kg m^2).
    pub fn uniform_izz(&self, mass: f64) -> f64 {
        let n = self.vertices.len();
        let c = self.centroid();
        let mut j = 0.0;
        for i in 0..n {
            let (a, b) = (self.vertices[i] - c, self.vertices[(i + 1) % n] - c);
            let cr = a.x * b.y - a.y * b.x;
            j += cr * (a.dot(&a) + a.dot(&b) + b.dot(&b));
        }
        mass * (j / 12.0) / self.signed_area()
    }

    /// Whether the polygon is convex (no reflex vertex; collinear allowed).
    pub fn is_convex(&self) -> bool {
        let n = self.vertices.len();
        let s = self.perimeter();
        (0..n).all(|i| {
            let (a, b, c) = (
                self.vertices[i],
                self.vertices[(i + 1) % n],
                self.vertices[(i + 2) % n],
            );
            crate::planar::cross2(b - a, c - b) >= -1e-12 * s * s
        })
    }

    /// Source path used in messages.
    pub fn source(&self) -> PathBuf {
        mem_path(&self.name)
    }
}
