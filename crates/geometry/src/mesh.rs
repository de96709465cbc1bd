//! Triangle meshes: loading (STL binary/ASCII via `stl_io`, OBJ via `tobj`),
//! repair, connected components, consistent orientation, convexity.
//!
//! Repairs applied by [`load_mesh`] / [`TriMeshData::repaired`] (and counted in
//! [`MeshReport`]):
//! - exactly coincident vertices are merged (STL stores each triangle's
//!   corners separately; OBJ texture seams duplicate positions);
//! - triangles with a repeated vertex or an area below
//!   `1e-12 * diag^2` (diag = bounding-box diagonal) are removed;
//! - a duplicate triangle (same three vertices) with no paired neighbour is
//!   removed; duplicates that pair with neighbours are kept (convex pieces
//!   fused along a shared face);
//! - triangles are re-wound consistently within each edge-connected patch and
//!   each patch is turned to face outward (see [`TriMeshData::orient`]).
//!
//! Errors, never repairs: non-finite coordinates, out-of-range indices, a
//! file without triangles (or with only degenerate ones).

use crate::error::GeometryError;
use nalgebra::{Point3, Vector3};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// A point in 3D (m).
pub type P3 = Point3<f64>;
/// A vector in 3D (m or unit).
pub type V3 = Vector3<f64>;

/// What the repairs did to a mesh (counts).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct MeshReport {
    /// Vertices read from the file.
    pub vertices_read: usize,
    /// Triangles read (after triangulating polygons).
    pub triangles_read: usize,
    /// Vertices merged into an identical one.
    pub vertices_merged: usize,
    /// Zero-area (or repeated-vertex) triangles removed.
    pub degenerate_removed: usize,
    /// Duplicate triangles removed.
    pub duplicates_removed: usize,
    /// Triangles whose winding was flipped to make orientation consistent and outward.
    pub triangles_flipped: usize,
}

/// An indexed triangle mesh (vertices in m, in the mesh's own frame).
#[derive(Debug, Clone, PartialEq)]
pub struct TriMeshData {
    /// Vertex positions (m).
    pub vertices: Vec<P3>,
    /// Triangles as vertex index triples.
    pub triangles: Vec<[u32; 3]>,
}

/// Largest vertex coordinate a mesh may have after scaling (m).
pub const MAX_COORDINATE_M: f64 = 1.0e3;

/// Read a mesh file (`.stl` binary or ASCII, `.obj` with groups, polygons,
/// `v x y z r g b` colour lines), multiply coordinates by `scale` (per axis),
/// and repair it (see the module docs). OBJ groups/objects are merged into one
/// mesh. Coordinates beyond [`MAX_COORDINATE_M`] are refused.
pub fn load_mesh(path: &Path, scale: V3) -> Result<(TriMeshData, MeshReport), GeometryError> {
    if !scale.iter().all(|s| s.is_finite() && *s != 0.0) {
        return Err(GeometryError::BadValue {
            path: path.to_path_buf(),
            element: "scale".into(),
            message: format!("must be finite and non-zero, got {scale:?}"),
        });
    }
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let (raw_v, raw_t) = match ext.as_str() {
        "stl" => read_stl(path)?,
        "obj" => read_obj(path)?,
        _ => {
            return Err(GeometryError::UnsupportedFormat {
                path: path.to_path_buf(),
                extension: ext,
            })
        }
    };
    let mut report = MeshReport {
        vertices_read: raw_v.len(),
        triangles_read: raw_t.len(),
        ..Default::default()
    };
    for (i, v) in raw_v.iter().enumerate() {
        if !v.iter().all(|c| c.is_finite()) {
            return Err(GeometryError::NonFiniteVertex {
                path: path.to_path_buf(),
                vertex: i,
                x: v[0],
                y: v[1],
                z: v[2],
            });
        }
    }
    for (ti, t) in raw_t.iter().enumerate() {
        for &k in t {
            if k as usize >= raw_v.len() {
                return Err(GeometryError::BadIndex {
                    path: path.to_path_buf(),
                    triangle: ti,
                    vertex: k as usize,
                    count: raw_v.len(),
                });
            }
        }
    }
    if raw_t.is_empty() {
        return Err(GeometryError::EmptyMesh {
            path: path.to_path_buf(),
            detail: String::new(),
        });
    }
    let vertices: Vec<P3> = raw_v
        .iter()
        .map(|v| P3::new(v[0] * scale.x, v[1] * scale.y, v[2] * scale.z))
        .collect();
    // A grasped object is not kilometres large: such coordinates are a unit
    // or export error, and would make every tolerance meaningless.
    if let Some((i, v)) = vertices
        .iter()
        .enumerate()
        .find(|(_, v)| v.coords.amax() > MAX_COORDINATE_M)
    {
        return Err(GeometryError::BadValue {
            path: path.to_path_buf(),
            element: format!("vertex {i}"),
            message: format!(
                "coordinate {:.3e} m (after scale) is beyond {MAX_COORDINATE_M:e} m: wrong units or a broken file? (a mesh in mm needs scale 0.001)",
                v.coords.amax()
            ),
        });
    }
    let mut triangles = raw_t;
    // A negative determinant mirrors the mesh: keep outward faces outward.
    if scale.x * scale.y * scale.z < 0.0 {
        for t in &mut triangles {
            t.swap(1, 2);
        }
    }
    let mesh = TriMeshData {
        vertices,
        triangles,
    };
    let mesh = mesh.repaired(&mut report);
    if mesh.triangles.is_empty() {
        return Err(GeometryError::EmptyMesh {
            path: path.to_path_buf(),
            detail: format!(
                " left after removing {} degenerate and {} duplicate triangles",
                report.degenerate_removed, report.duplicates_removed
            ),
        });
    }
    Ok((mesh, report))
}

/// A binary STL's size must match its header's triangle count (84 + 50 n
/// bytes): a mismatch is reported as such (not as the reader's "failed to
/// fill whole buffer"), before the reader allocates for the header's count.
/// ASCII files (`solid` ... `facet`) are left to the reader.
fn check_binary_stl_size(
    f: &mut std::fs::File,
    len: u64,
    path: &Path,
) -> Result<(), GeometryError> {
    use std::io::{Read, Seek, SeekFrom};
    let io = |source| GeometryError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut head = vec![0u8; len.min(1024) as usize];
    f.read_exact(&mut head).map_err(io)?;
    f.seek(SeekFrom::Start(0)).map_err(io)?;
    let ascii = head.starts_with(b"solid")
        && head.iter().all(|b| b.is_ascii())
        && String::from_utf8_lossy(&head).contains("facet");
    if ascii || (head.starts_with(b"solid") && len < 84) {
        return Ok(());
    }
    let bad = |message: String| GeometryError::Parse {
        path: path.to_path_buf(),
        format: "STL",
        message,
    };
    if len < 84 {
        return Err(bad(format!(
            "{len} bytes: shorter than a binary STL header (84 bytes) and not ASCII STL"
        )));
    }
    let n = u32::from_le_bytes([head[80], head[81], head[82], head[83]]) as u64;
    let need = 84 + 50 * n;
    // Trailing bytes after the last triangle are tolerated (some exporters
    // pad); fewer bytes than the header's count are not.
    if len < need {
        return Err(bad(format!(
            "binary STL header says {n} triangles ({need} bytes), the file has {len} bytes ({} whole triangles): truncated or not an STL file",
            (len - 84) / 50
        )));
    }
    Ok(())
}

/// Raw vertices and triangles as read from a file.
type RawMesh = (Vec<[f64; 3]>, Vec<[u32; 3]>);

fn read_stl(path: &Path) -> Result<RawMesh, GeometryError> {
    let mut f = std::fs::File::open(path).map_err(|source| GeometryError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let len = f.metadata().map(|m| m.len()).unwrap_or(0);
    if len == 0 {
        return Err(GeometryError::EmptyMesh {
            path: path.to_path_buf(),
            detail: " (empty file)".into(),
        });
    }
    check_binary_stl_size(&mut f, len, path)?;
    let m = stl_io::read_stl(&mut f).map_err(|e| GeometryError::Parse {
        path: path.to_path_buf(),
        format: "STL",
        message: e.to_string(),
    })?;
    let v = m
        .vertices
        .iter()
        .map(|p| [p.0[0] as f64, p.0[1] as f64, p.0[2] as f64])
        .collect();
    let t = m
        .faces
        .iter()
        .map(|f| {
            [
                f.vertices[0] as u32,
                f.vertices[1] as u32,
                f.vertices[2] as u32,
            ]
        })
        .collect();
    Ok((v, t))
}

fn read_obj(path: &Path) -> Result<RawMesh, GeometryError> {
    // tobj reports a missing file as a generic error; give the I/O error instead.
    if let Err(source) = std::fs::metadata(path) {
        return Err(GeometryError::Io {
            path: path.to_path_buf(),
            source,
        });
    }
    let opts = tobj::LoadOptions {
        triangulate: true,
        single_index: false,
        ignore_points: true,
        ignore_lines: true,
    };
    // Materials are irrelevant (and often missing): ignore their result.
    let (models, _materials) = tobj::load_obj(path, &opts).map_err(|e| GeometryError::Parse {
        path: path.to_path_buf(),
        format: "OBJ",
        message: e.to_string(),
    })?;
    let mut v = Vec::new();
    let mut t = Vec::new();
    for m in &models {
        let base = v.len() as u32;
        let pos = &m.mesh.positions;
        for c in pos.chunks_exact(3) {
            v.push([c[0] as f64, c[1] as f64, c[2] as f64]);
        }
        for tri in m.mesh.indices.chunks_exact(3) {
            t.push([tri[0] + base, tri[1] + base, tri[2] + base]);
        }
    }
    Ok((v, t))
}

/// Undirected edge key.
fn ekey(a: u32, b: u32) -> (u32, u32) {
    if a < b {
        (a, b)
    } else {
        (b, a)
    }
}

impl TriMeshData {
    /// Bounding box `(min, max)` of the vertices (m).
    pub fn bounds(&self) -> (P3, P3) {
        let mut lo = P3::new(f64::INFINITY, f64::INFINITY, f64::INFINITY);
        let mut hi = P3::new(f64::NEG_INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY);
        for p in &self.vertices {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        (lo, hi)
    }

    /// Bounding-box diagonal (m), 0 for an empty mesh.
    pub fn diag(&self) -> f64 {
        if self.vertices.is_empty() {
            return 0.0;
        }
        let (lo, hi) = self.bounds();
        (hi - lo).norm()
    }

    /// The three corners of triangle `t`.
    pub fn corners(&self, t: usize) -> [P3; 3] {
        let [a, b, c] = self.triangles[t];
        [
            self.vertices[a as usize],
            self.vertices[b as usize],
            self.vertices[c as usize],
        ]
    }

    /// Unnormalised normal (b - a) x (c - a) of triangle `t` (m^2, twice the area).
    pub fn cross(&self, t: usize) -> V3 {
        let [a, b, c] = self.corners(t);
        (b - a).cross(&(c - a))
    }

    /// Merge identical vertices, drop degenerate and duplicate triangles,
    /// drop unreferenced vertices, orient consistently and outward; counts
    /// go to `report`.
    pub fn repaired(&self, report: &mut MeshReport) -> TriMeshData {
        // 1. Weld exactly coincident vertices.
        let mut map: HashMap<[u64; 3], u32> = HashMap::with_capacity(self.vertices.len());
        let mut remap = Vec::with_capacity(self.vertices.len());
        let mut verts: Vec<P3> = Vec::new();
        for p in &self.vertices {
            let key = [p.x, p.y, p.z].map(|c| if c == 0.0 { 0u64 } else { c.to_bits() });
            let id = *map.entry(key).or_insert_with(|| {
                verts.push(*p);
                (verts.len() - 1) as u32
            });
            remap.push(id);
        }
        report.vertices_merged += self.vertices.len() - verts.len();
        let tmp = TriMeshData {
            vertices: verts,
            triangles: Vec::new(),
        };
        let diag = tmp.diag();
        let area_eps = 1e-12 * diag * diag;
        // 2. Degenerate triangles.
        let mut tris = Vec::with_capacity(self.triangles.len());
        for t in &self.triangles {
            let t = t.map(|k| remap[k as usize]);
            if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
                report.degenerate_removed += 1;
                continue;
            }
            let [a, b, c] = t.map(|k| tmp.vertices[k as usize]);
            if 0.5 * (b - a).cross(&(c - a)).norm() <= area_eps {
                report.degenerate_removed += 1;
                continue;
            }
            tris.push(t);
        }
        // Duplicates (same three vertices) are kept when they pair with
        // neighbours (convex pieces fused along a shared face); a duplicate
        // left with no neighbour at all is a stray copy and is removed.
        let mut by_set: HashMap<[u32; 3], u32> = HashMap::with_capacity(tris.len());
        let mut dup = vec![false; tris.len()];
        for (i, t) in tris.iter().enumerate() {
            let mut s = *t;
            s.sort_unstable();
            if let Some(&j) = by_set.get(&s) {
                dup[i] = true;
                dup[j as usize] = true;
            } else {
                by_set.insert(s, i as u32);
            }
        }
        if dup.iter().any(|&d| d) {
            let probe = TriMeshData {
                vertices: tmp.vertices.clone(),
                triangles: tris.clone(),
            };
            let nb = probe.neighbors();
            let mut kept = Vec::with_capacity(tris.len());
            let mut seen_stray: HashMap<[u32; 3], ()> = HashMap::new();
            for (i, t) in tris.iter().enumerate() {
                if dup[i] && nb[i].iter().all(|&u| u == u32::MAX) {
                    let mut s = *t;
                    s.sort_unstable();
                    // Keep one copy if every copy is stray.
                    if seen_stray.insert(s, ()).is_some()
                        || by_set.get(&s).is_some_and(|&j| j as usize != i)
                    {
                        report.duplicates_removed += 1;
                        continue;
                    }
                }
                kept.push(*t);
            }
            tris = kept;
        }
        // 3. Drop unreferenced vertices (keep order of first use).
        let mut used = vec![u32::MAX; tmp.vertices.len()];
        let mut vout = Vec::new();
        for t in &mut tris {
            for k in t.iter_mut() {
                if used[*k as usize] == u32::MAX {
                    used[*k as usize] = vout.len() as u32;
                    vout.push(tmp.vertices[*k as usize]);
                }
                *k = used[*k as usize];
            }
        }
        let mut m = TriMeshData {
            vertices: vout,
            triangles: tris,
        };
        report.triangles_flipped += m.orient();
        m
    }

    /// Map undirected edge -> triangles using it.
    fn edge_map(&self) -> HashMap<(u32, u32), Vec<u32>> {
        let mut e: HashMap<(u32, u32), Vec<u32>> = HashMap::with_capacity(self.triangles.len() * 2);
        for (ti, t) in self.triangles.iter().enumerate() {
            for k in 0..3 {
                e.entry(ekey(t[k], t[(k + 1) % 3]))
                    .or_default()
                    .push(ti as u32);
            }
        }
        e
    }

    /// For each triangle and each of its edges `k` (from corner k to k+1), the
    /// neighbouring triangle across that edge (`u32::MAX` if none). An edge
    /// shared by two triangles pairs them. An edge shared by more (pieces
    /// fused along an edge or a face) pairs each triangle with its angular
    /// neighbour around the edge on the side its winding says is solid, when
    /// that neighbour traverses the edge the other way and agrees; triangles
    /// left unpaired are boundary there.
    pub fn neighbors(&self) -> Vec<[u32; 3]> {
        let mut nb = vec![[u32::MAX; 3]; self.triangles.len()];
        let slot = |t: &[u32; 3], a: u32, b: u32| {
            (0..3)
                .find(|&k| ekey(t[k], t[(k + 1) % 3]) == ekey(a, b))
                .unwrap_or(0)
        };
        let mut emap: Vec<((u32, u32), Vec<u32>)> = self.edge_map().into_iter().collect();
        emap.sort_unstable();
        // 1. Manifold edges pair their two triangles; union-find over them.
        let mut parent: Vec<u32> = (0..self.triangles.len() as u32).collect();
        fn find(p: &mut [u32], mut x: u32) -> u32 {
            while p[x as usize] != x {
                p[x as usize] = p[p[x as usize] as usize];
                x = p[x as usize];
            }
            x
        }
        for ((a, b), tris) in &emap {
            if tris.len() == 2 {
                let (t0, t1) = (tris[0] as usize, tris[1] as usize);
                nb[t0][slot(&self.triangles[t0], *a, *b)] = t1 as u32;
                nb[t1][slot(&self.triangles[t1], *a, *b)] = t0 as u32;
                let (r0, r1) = (find(&mut parent, t0 as u32), find(&mut parent, t1 as u32));
                parent[r0.max(r1) as usize] = r0.min(r1);
            }
        }
        let fwd = |t: u32, a: u32, b: u32| {
            let tri = self.triangles[t as usize];
            (0..3).any(|k| tri[k] == a && tri[(k + 1) % 3] == b)
        };
        let multi: Vec<((u32, u32), Vec<u32>)> =
            emap.into_iter().filter(|(_, t)| t.len() > 2).collect();
        let unpaired = |nb: &[[u32; 3]], a: u32, b: u32, tris: &[u32]| -> Vec<u32> {
            tris.iter()
                .copied()
                .filter(|&t| nb[t as usize][slot(&self.triangles[t as usize], a, b)] == u32::MAX)
                .collect()
        };
        let link = |nb: &mut [[u32; 3]], parent: &mut [u32], t: u32, u: u32, a: u32, b: u32| {
            nb[t as usize][slot(&self.triangles[t as usize], a, b)] = u;
            nb[u as usize][slot(&self.triangles[u as usize], a, b)] = t;
            let (r0, r1) = (find(parent, t), find(parent, u));
            parent[r0.max(r1) as usize] = r0.min(r1);
        };
        for round in 0..2 {
            // 2. Repeat: two unpaired triangles of one patch with opposite
            // directions pair; so do the last two unpaired at an edge.
            loop {
                let mut progress = false;
                for ((a, b), tris) in &multi {
                    let (a, b) = (*a, *b);
                    let left = unpaired(&nb, a, b, tris);
                    if left.len() < 2 {
                        continue;
                    }
                    let roots: Vec<u32> = left.iter().map(|&t| find(&mut parent, t)).collect();
                    let mut done = vec![false; left.len()];
                    for i in 0..left.len() {
                        let same: Vec<usize> = (0..left.len())
                            .filter(|&j| roots[j] == roots[i] && !done[j])
                            .collect();
                        if same.len() == 2 && same[0] == i {
                            let (t, u) = (left[same[0]], left[same[1]]);
                            if fwd(t, a, b) != fwd(u, a, b) {
                                link(&mut nb, &mut parent, t, u, a, b);
                                done[same[0]] = true;
                                done[same[1]] = true;
                                progress = true;
                            }
                        }
                    }
                    let rest: Vec<u32> = (0..left.len())
                        .filter(|&i| !done[i])
                        .map(|i| left[i])
                        .collect();
                    if rest.len() == 2 && fwd(rest[0], a, b) != fwd(rest[1], a, b) {
                        link(&mut nb, &mut parent, rest[0], rest[1], a, b);
                        progress = true;
                    }
                }
                if !progress {
                    break;
                }
            }
            if round == 1 {
                break;
            }
            // 3. The rest: angular neighbour on the solid side, if mutual.
            for ((a, b), tris) in &multi {
                let (a, b) = (*a, *b);
                let left = unpaired(&nb, a, b, tris);
                if left.len() < 2 {
                    continue;
                }
                let pa = self.vertices[a as usize];
                let u = self.vertices[b as usize] - pa;
                let un = u.norm();
                if un == 0.0 {
                    continue;
                }
                let u = u / un;
                let e1 = if u.x.abs() < 0.9 { V3::x() } else { V3::y() };
                let e1 = (e1 - u * u.dot(&e1)).normalize();
                let e2 = u.cross(&e1);
                // (angle, solid toward +angle, forward a->b, triangle)
                let mut items: Vec<(f64, bool, bool, u32)> = Vec::with_capacity(left.len());
                for &t in &left {
                    let tri = self.triangles[t as usize];
                    let c = tri.iter().copied().find(|&k| k != a && k != b).unwrap_or(a);
                    let w = self.vertices[c as usize] - pa;
                    let w = w - u * u.dot(&w);
                    let th = w.dot(&e2).atan2(w.dot(&e1));
                    let n = self.cross(t as usize);
                    let plus = (-n).dot(&u.cross(&w)) > 0.0;
                    items.push((th, plus, fwd(t, a, b), t));
                }
                items.sort_by(|x, y| {
                    if (x.0 - y.0).abs() < 1e-9 {
                        x.1.cmp(&y.1)
                    } else {
                        x.0.total_cmp(&y.0)
                    }
                });
                let m = items.len();
                let partner = |i: usize| {
                    if items[i].1 {
                        (i + 1) % m
                    } else {
                        (i + m - 1) % m
                    }
                };
                for i in 0..m {
                    let j = partner(i);
                    if i < j && partner(j) == i && items[i].2 != items[j].2 {
                        link(&mut nb, &mut parent, items[i].3, items[j].3, a, b);
                    }
                }
            }
        }
        nb
    }

    /// Connected components across paired edges (see [`Self::neighbors`]),
    /// as lists of triangle indices, ordered by their first triangle.
    pub fn components(&self) -> Vec<Vec<u32>> {
        self.components_with(&self.neighbors())
    }

    fn components_with(&self, nb: &[[u32; 3]]) -> Vec<Vec<u32>> {
        let mut out = flood(nb, |_, _, _| {});
        for c in &mut out {
            c.sort_unstable();
        }
        out
    }

    /// A new mesh made of the given triangles (vertices re-indexed).
    pub fn submesh(&self, tris: &[u32]) -> TriMeshData {
        let mut used: HashMap<u32, u32> = HashMap::new();
        let mut v = Vec::new();
        let mut t = Vec::with_capacity(tris.len());
        for &ti in tris {
            let tri = self.triangles[ti as usize].map(|k| {
                *used.entry(k).or_insert_with(|| {
                    v.push(self.vertices[k as usize]);
                    (v.len() - 1) as u32
                })
            });
            t.push(tri);
        }
        TriMeshData {
            vertices: v,
            triangles: t,
        }
    }

    /// Number of triangle edges without a paired neighbour (0 = closed).
    pub fn open_edges(&self) -> usize {
        self.neighbors()
            .iter()
            .map(|n| n.iter().filter(|&&u| u == u32::MAX).count())
            .sum()
    }

    /// Whether every triangle edge is paired with a neighbour (watertight).
    pub fn is_closed(&self) -> bool {
        self.open_edges() == 0
    }

    /// Make the winding consistent and outward. Within each patch (triangles
    /// reachable across paired edges, see [`Self::neighbors`]) winding is propagated so neighbours
    /// traverse their shared edge in opposite directions; then each patch is
    /// flipped if `sum(area * (centroid_t - c) . n_t) < 0`, with `c` the
    /// area-weighted centroid of the patch's edge-connected component. For a
    /// closed patch this is the sign of its enclosed volume (exact); for an
    /// open one it means "facing away from the component's centre". Returns
    /// the number of triangles flipped.
    pub fn orient(&mut self) -> usize {
        let n = self.triangles.len();
        let before = self.triangles.clone();
        let nb = self.neighbors();
        let tris = &mut self.triangles;
        let patches = flood(&nb, |t, k, u| {
            // The shared edge, as an unordered pair from the original winding.
            let ot = before[t as usize];
            let (x, y) = (ot[k], ot[(k + 1) % 3]);
            let dir = |tri: [u32; 3]| (0..3).any(|j| tri[j] == x && tri[(j + 1) % 3] == y);
            // Same direction in both means inconsistent winding.
            if dir(tris[t as usize]) == dir(tris[u as usize]) {
                tris[u as usize].swap(1, 2);
            }
        });
        // Outward: per patch, against its component centroid.
        let comps = self.components_with(&nb);
        let mut comp_of = vec![0usize; n];
        let mut centroid = Vec::with_capacity(comps.len());
        for (ci, c) in comps.iter().enumerate() {
            let mut s = V3::zeros();
            let mut a = 0.0;
            for &t in c {
                comp_of[t as usize] = ci;
                let [p, q, r] = self.corners(t as usize);
                let ar = 0.5 * (q - p).cross(&(r - p)).norm();
                s += ar * (p.coords + q.coords + r.coords) / 3.0;
                a += ar;
            }
            centroid.push(if a > 0.0 { s / a } else { V3::zeros() });
        }
        for p in &patches {
            let c = centroid[comp_of[p[0] as usize]];
            let mut vol = 0.0;
            for &t in p {
                let [a, b, cc] = self.corners(t as usize);
                vol += (a.coords - c).dot(&(b - a).cross(&(cc - a)));
            }
            if vol < 0.0 {
                for &t in p {
                    self.triangles[t as usize].swap(1, 2);
                }
            }
        }
        before
            .iter()
            .zip(&self.triangles)
            .filter(|(a, b)| a != b)
            .count()
    }

    /// Signed enclosed volume (m^3); positive for a closed outward mesh.
    pub fn signed_volume(&self) -> f64 {
        (0..self.triangles.len())
            .map(|t| {
                let [a, b, c] = self.corners(t);
                a.coords.dot(&b.coords.cross(&c.coords)) / 6.0
            })
            .sum()
    }

    /// Whether this (single-component) mesh bounds a convex solid: it is
    /// closed and every triangle's plane has all vertices of the convex hull
    /// on one side, within `1e-5 * diag`.
    pub fn is_convex(&self) -> bool {
        self.is_closed() && self.lies_on_hull()
    }

    /// Whether every triangle's plane supports the convex hull of the
    /// vertices (all hull vertices on one side within `1e-5 * diag`): the
    /// triangles are part of the boundary of a convex solid (closed or not).
    pub fn lies_on_hull(&self) -> bool {
        if self.triangles.len() < 2 {
            return false;
        }
        let tol = 1e-5 * self.diag();
        let (hull_pts, _) = parry3d_f64::transformation::convex_hull(&self.vertices);
        if hull_pts.len() < 4 {
            return false;
        }
        for t in 0..self.triangles.len() {
            let n = self.cross(t);
            let nn = n.norm();
            if nn == 0.0 {
                return false;
            }
            let n = n / nn;
            let a = self.vertices[self.triangles[t][0] as usize];
            let (mut lo, mut hi) = (0.0f64, 0.0f64);
            for p in &hull_pts {
                let d = n.dot(&(p - a));
                lo = lo.min(d);
                hi = hi.max(d);
                if lo < -tol && hi > tol {
                    return false;
                }
            }
        }
        true
    }

    /// Total surface area (m^2).
    pub fn area(&self) -> f64 {
        (0..self.triangles.len())
            .map(|t| 0.5 * self.cross(t).norm())
            .sum()
    }

    /// Apply a rigid transform to every vertex.
    pub fn transform(&mut self, x: &nalgebra::Isometry3<f64>) {
        for p in &mut self.vertices {
            *p = x.transform_point(p);
        }
    }

    /// Append another mesh.
    pub fn append(&mut self, other: &TriMeshData) {
        let base = self.vertices.len() as u32;
        self.vertices.extend_from_slice(&other.vertices);
        self.triangles
            .extend(other.triangles.iter().map(|t| t.map(|k| k + base)));
    }

    /// Triangulated box of full edge lengths `size` (m), centred, outward.
    pub fn cuboid(size: V3) -> TriMeshData {
        let h = size / 2.0;
        let mut v = Vec::with_capacity(8);
        for i in 0..8 {
            v.push(P3::new(
                if i & 1 == 0 { -h.x } else { h.x },
                if i & 2 == 0 { -h.y } else { h.y },
                if i & 4 == 0 { -h.z } else { h.z },
            ));
        }
        let t = vec![
            [0, 2, 1],
            [1, 2, 3],
            [4, 5, 6],
            [5, 7, 6],
            [0, 1, 4],
            [1, 5, 4],
            [2, 6, 3],
            [3, 6, 7],
            [0, 4, 2],
            [2, 4, 6],
            [1, 3, 5],
            [3, 7, 5],
        ];
        TriMeshData {
            vertices: v,
            triangles: t,
        }
    }

    /// Geodesic-ish UV sphere of `radius` (m) with `n_lat` x `n_lon` cells, outward.
    pub fn uv_sphere(radius: f64, n_lat: usize, n_lon: usize) -> TriMeshData {
        let n_lat = n_lat.max(2);
        let n_lon = n_lon.max(3);
        let mut v = vec![P3::new(0.0, 0.0, radius)];
        for i in 1..n_lat {
            let th = std::f64::consts::PI * i as f64 / n_lat as f64;
            for j in 0..n_lon {
                let ph = 2.0 * std::f64::consts::PI * j as f64 / n_lon as f64;
                v.push(P3::new(
                    radius * th.sin() * ph.cos(),
                    radius * th.sin() * ph.sin(),
                    radius * th.cos(),
                ));
            }
        }
        v.push(P3::new(0.0, 0.0, -radius));
        let south = (v.len() - 1) as u32;
        let ring = |i: usize, j: usize| (1 + (i - 1) * n_lon + (j % n_lon)) as u32;
        let mut t = Vec::new();
        for j in 0..n_lon {
            t.push([0, ring(1, j), ring(1, j + 1)]);
        }
        for i in 1..n_lat - 1 {
            for j in 0..n_lon {
                let (a, b, c, d) = (
                    ring(i, j),
                    ring(i, j + 1),
                    ring(i + 1, j),
                    ring(i + 1, j + 1),
                );
                t.push([a, c, d]);
                t.push([a, d, b]);
            }
        }
        for j in 0..n_lon {
            t.push([south, ring(n_lat - 1, j + 1), ring(n_lat - 1, j)]);
        }
        TriMeshData {
            vertices: v,
            triangles: t,
        }
    }
}

/// Path helper: a `PathBuf` for messages about in-memory data.
pub(crate) fn mem_path(name: &str) -> PathBuf {
    PathBuf::from(format!("<{name}>"))
}
/// Flood fill of triangles across paired edges (`nb`, see
/// [`TriMeshData::neighbors`]): from each triangle not yet reached, in index
/// order, a depth-first walk (a stack) over the unreached neighbours;
/// `cross(t, k, u)` runs as the walk crosses edge `k` of `t` into `u`,
/// before `u` is walked from. Returns the groups (connected components), as
/// triangle indices in the order they were reached.
fn flood(nb: &[[u32; 3]], mut cross: impl FnMut(u32, usize, u32)) -> Vec<Vec<u32>> {
    let mut group = vec![u32::MAX; nb.len()];
    let mut groups: Vec<Vec<u32>> = Vec::new();
    let mut stack = Vec::new();
    for seed in 0..nb.len() {
        if group[seed] != u32::MAX {
            continue;
        }
        let g = groups.len() as u32;
        groups.push(vec![seed as u32]);
        group[seed] = g;
        stack.push(seed as u32);
        while let Some(t) = stack.pop() {
            for (k, &u) in nb[t as usize].iter().enumerate() {
                if u == u32::MAX || group[u as usize] != u32::MAX {
                    continue;
                }
                cross(t, k, u);
                group[u as usize] = g;
                groups[g as usize].push(u);
                stack.push(u);
            }
        }
    }
    groups
}
