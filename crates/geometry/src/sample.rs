//! Contact candidates: points on the object with normals, in the object frame O.
//!
//! Normal conventions (SPEC §2, §5):
//! - planar candidates carry the INWARD edge normal (the direction of the
//!   finger's normal force on the object), as in SPEC §5;
//! - spatial candidates carry the OUTWARD surface normal; the finger pushes
//!   along `-n_O`, and a fingertip ball of radius r touching at `p_O` has its
//!   centre at `p_O + r n_O`.

use crate::error::GeometryError;
use crate::mesh::{P3, V3};
use crate::object::{ObjectModel, PlanarOutline, V2};
use std::collections::HashMap;

/// A contact candidate on a planar outline.
#[allow(non_snake_case)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanarCandidate {
    /// Position k in the sequence (0-based; skipped corner points keep their k free).
    pub index: usize,
    /// Point on the boundary, in O (m).
    pub p_O: V2,
    /// Inward unit edge normal, in O.
    pub n_O: V2,
    /// Edge index (edge i runs from vertex i to vertex i+1).
    pub edge: usize,
    /// Arc length from vertex 0, counter-clockwise (m).
    pub arc: f64,
}

/// Candidates at equal arc length around a planar outline (SPEC §5): point k
/// at arc length `start_offset + k * spacing` from vertex 0, counter-
/// clockwise, k = 0..n; `spacing` defaults to `perimeter / n`. Points within
/// `1e-9 * perimeter` of a corner (normal undefined) are skipped, so fewer
/// than `n` may be returned. Errors when `n * spacing` exceeds the perimeter
/// (points would repeat) or the arguments are not finite/positive.
pub fn planar_perimeter(
    outline: &PlanarOutline,
    n: usize,
    start_offset: f64,
    spacing: Option<f64>,
) -> Result<Vec<PlanarCandidate>, GeometryError> {
    let per = outline.perimeter();
    let bad = |m: String| GeometryError::BadOutline {
        name: outline.name.clone(),
        message: m,
    };
    if n == 0 {
        return Ok(vec![]);
    }
    let h = spacing.unwrap_or(per / n as f64);
    if !(h.is_finite() && h > 0.0 && start_offset.is_finite()) {
        return Err(bad(format!(
            "spacing ({h}) must be positive and start offset ({start_offset}) finite"
        )));
    }
    if n as f64 * h > per * (1.0 + 1e-9) {
        return Err(bad(format!(
            "{n} points spaced {h} m do not fit on a perimeter of {per} m"
        )));
    }
    let nv = outline.vertices.len();
    // Cumulative arc length at each vertex.
    let mut cum = Vec::with_capacity(nv + 1);
    cum.push(0.0);
    for i in 0..nv {
        let l = (outline.vertices[(i + 1) % nv] - outline.vertices[i]).norm();
        cum.push(cum[i] + l);
    }
    let corner_tol = 1e-9 * per;
    let mut out = Vec::with_capacity(n);
    for k in 0..n {
        let s = (start_offset + k as f64 * h).rem_euclid(per);
        // Edge containing s.
        let e = match cum[1..].iter().position(|&c| s < c) {
            Some(e) => e,
            None => nv - 1,
        };
        let (s0, s1) = (cum[e], cum[e + 1]);
        let near_corner = (s - s0).abs() <= corner_tol
            || (s1 - s).abs() <= corner_tol
            || (per - s).abs() <= corner_tol;
        if near_corner {
            continue;
        }
        let (a, b) = (outline.vertices[e], outline.vertices[(e + 1) % nv]);
        let p = a + (b - a) * ((s - s0) / (s1 - s0));
        let u = (b - a).normalize();
        // CCW: interior on the left of the edge direction.
        let n_in = V2::new(-u.y, u.x);
        out.push(PlanarCandidate {
            index: k,
            p_O: p,
            n_O: n_in,
            edge: e,
            arc: s,
        });
    }
    Ok(out)
}

/// A contact candidate on a spatial object.
#[allow(non_snake_case)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceCandidate {
    /// Point on the surface, in O (m).
    pub p_O: V3,
    /// OUTWARD unit surface normal, in O (the finger pushes along `-n_O`).
    pub n_O: V3,
    /// Index of the surface triangle it lies on.
    pub triangle: u32,
}

/// Exclusion of points near edges and corners, where the normal is undefined.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EdgeExclusion {
    /// Points closer than this to a sharp edge are dropped (m).
    pub distance: f64,
    /// An edge is sharp when the angle between its two triangles' normals
    /// exceeds this (rad); boundary and non-manifold edges are always sharp.
    pub angle: f64,
}

/// Options for [`spatial_samples`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampleOptions {
    /// Random points drawn per requested point before farthest-point
    /// selection (default 30). Larger = more even.
    pub oversample: usize,
    /// Optional exclusion of edges and corners.
    pub exclude_edges: Option<EdgeExclusion>,
    /// A point of one piece is an internal face, and rejected, when the point
    /// this far (m) outside it along its normal is inside another piece (only
    /// for surfaces made of several collision pieces; this also rejects faces
    /// shared by two pieces). Default `None` = `1e-4 * bounding-box diagonal`.
    pub internal_tol: Option<f64>,
}

impl Default for SampleOptions {
    fn default() -> Self {
        Self {
            oversample: 30,
            exclude_edges: None,
            internal_tol: None,
        }
    }
}

/// SplitMix64: a small, fast, deterministic generator (no dependency).
#[derive(Debug, Clone)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// Generator from a seed.
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }
    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
    /// Uniform in `[0, 1)` (same as [`Self::next_f64`]).
    pub fn uniform(&mut self) -> f64 {
        self.next_f64()
    }
    /// Uniform in `[lo, hi)`.
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next_f64()
    }
}

/// Draw `m` points uniformly by area on the object's surface (deterministic
/// for `seed`), with their triangles. Internal faces of multi-piece surfaces
/// and (optionally) points near sharp edges are rejected, so fewer may come back.
pub fn area_weighted_points(
    object: &ObjectModel,
    m: usize,
    seed: u64,
    opts: &SampleOptions,
) -> Vec<SurfaceCandidate> {
    let surf = &object.surface;
    let mut cum = Vec::with_capacity(surf.areas.len());
    let mut acc = 0.0;
    for &a in &surf.areas {
        acc += a;
        cum.push(acc);
    }
    let total = acc;
    let mut rng = SplitMix64::new(seed ^ 0x005E_ED0F_6EA5_9517);
    let diag = (object.aabb.maxs - object.aabb.mins).norm();
    let internal_tol = opts.internal_tol.unwrap_or(1e-4 * diag);
    let check_internal = surf.from_pieces && object.pieces.len() > 1;
    let sharp = opts.exclude_edges.map(|ex| SharpEdges::new(object, ex));
    let mut out = Vec::with_capacity(m);
    if total <= 0.0 {
        return out;
    }
    for _ in 0..m {
        let u = rng.next_f64() * total;
        let t = cum.partition_point(|&c| c <= u).min(cum.len() - 1);
        let [a, b, c] = surf.mesh.corners(t);
        let (r1, r2) = (rng.next_f64(), rng.next_f64());
        let s = r1.sqrt();
        let p = a.coords * (1.0 - s) + b.coords * (s * (1.0 - r2)) + c.coords * (s * r2);
        let n_t = surf.normals[t];
        if check_internal {
            // Internal face: just outside along the normal is still inside
            // another piece (faces inside other pieces, and faces shared by
            // two pieces).
            let own = surf.piece[t];
            let probe = P3::from(p + n_t * internal_tol);
            let inside = object.pieces.iter().enumerate().any(|(i, pc)| {
                i as u32 != own
                    && pc.closed
                    && pc.aabb.contains_local_point(&probe)
                    && pc.shape.contains_local_point(&probe)
            });
            if inside {
                continue;
            }
        }
        if let Some(sh) = &sharp {
            if sh.near(&p) {
                continue;
            }
        }
        out.push(SurfaceCandidate {
            p_O: p,
            n_O: n_t,
            triangle: t as u32,
        });
    }
    out
}

/// `n` contact candidates spread evenly on the object's surface, outward
/// normals, deterministic for `seed`: `n * oversample` area-weighted random
/// points (see [`area_weighted_points`]), then farthest-point selection
/// (Euclidean; the first point is the first random one; ties go to the lower
/// index). Normals are the outward normals of the (re-oriented) triangles, so
/// they are consistent even when the file's winding is not. Returns fewer
/// than `n` points only if fewer survive the rejections.
pub fn spatial_samples(
    object: &ObjectModel,
    n: usize,
    seed: u64,
    opts: &SampleOptions,
) -> Vec<SurfaceCandidate> {
    if n == 0 {
        return vec![];
    }
    let m = n.saturating_mul(opts.oversample.max(1)).max(n);
    let pool = area_weighted_points(object, m, seed, opts);
    farthest_point_select(&pool, n)
}

/// Farthest-point selection of `n` points from `pool` (first pick: index 0).
pub fn farthest_point_select(pool: &[SurfaceCandidate], n: usize) -> Vec<SurfaceCandidate> {
    if pool.len() <= n {
        return pool.to_vec();
    }
    let mut d2 = vec![f64::INFINITY; pool.len()];
    let mut out = Vec::with_capacity(n);
    let mut cur = 0usize;
    for _ in 0..n {
        out.push(pool[cur]);
        let pc = pool[cur].p_O;
        let mut best = (f64::NEG_INFINITY, 0usize);
        for (i, c) in pool.iter().enumerate() {
            let d = (c.p_O - pc).norm_squared();
            if d < d2[i] {
                d2[i] = d;
            }
            if d2[i] > best.0 {
                best = (d2[i], i);
            }
        }
        cur = best.1;
    }
    out
}

/// Sharp edges of the surface in a uniform hash grid.
struct SharpEdges {
    segs: Vec<(V3, V3)>,
    cell: f64,
    grid: HashMap<[i64; 3], Vec<u32>>,
    dist: f64,
}

impl SharpEdges {
    fn new(object: &ObjectModel, ex: EdgeExclusion) -> Self {
        let surf = &object.surface;
        let mut edges: HashMap<(u32, u32), Vec<u32>> = HashMap::new();
        for (ti, t) in surf.mesh.triangles.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                edges
                    .entry((a.min(b), a.max(b)))
                    .or_default()
                    .push(ti as u32);
            }
        }
        let cos_max = ex.angle.cos();
        let mut segs = Vec::new();
        let mut keys: Vec<_> = edges.into_iter().collect();
        keys.sort_unstable();
        for ((a, b), tris) in keys {
            let sharp = tris.len() != 2
                || surf.normals[tris[0] as usize].dot(&surf.normals[tris[1] as usize]) < cos_max;
            if sharp {
                segs.push((
                    surf.mesh.vertices[a as usize].coords,
                    surf.mesh.vertices[b as usize].coords,
                ));
            }
        }
        let diag = (object.aabb.maxs - object.aabb.mins).norm();
        let cell = ex.distance.max(diag / 64.0).max(1e-12);
        let mut grid: HashMap<[i64; 3], Vec<u32>> = HashMap::new();
        for (i, (a, b)) in segs.iter().enumerate() {
            let lo = a.inf(b).add_scalar(-ex.distance);
            let hi = a.sup(b).add_scalar(ex.distance);
            let (l, h) = (Self::key(&lo, cell), Self::key(&hi, cell));
            for x in l[0]..=h[0] {
                for y in l[1]..=h[1] {
                    for z in l[2]..=h[2] {
                        grid.entry([x, y, z]).or_default().push(i as u32);
                    }
                }
            }
        }
        Self {
            segs,
            cell,
            grid,
            dist: ex.distance,
        }
    }

    fn key(p: &V3, cell: f64) -> [i64; 3] {
        [
            (p.x / cell).floor() as i64,
            (p.y / cell).floor() as i64,
            (p.z / cell).floor() as i64,
        ]
    }

    fn near(&self, p: &V3) -> bool {
        let Some(list) = self.grid.get(&Self::key(p, self.cell)) else {
            return false;
        };
        list.iter().any(|&i| {
            let (a, b) = self.segs[i as usize];
            let d = b - a;
            let t = ((p - a).dot(&d) / d.norm_squared().max(1e-300)).clamp(0.0, 1.0);
            (a + d * t - p).norm() < self.dist
        })
    }
}
