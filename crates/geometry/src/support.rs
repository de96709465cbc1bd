//! A faster support function for convex polyhedra (the link hulls and the
//! object pieces), with parry's result bit for bit.
//!
//! parry's `ConvexPolyhedron::local_support_point` scans the vertices in
//! order and keeps the first one whose `p.coords.dot(dir)` is largest
//! (strictly greater than every earlier one). [`HullSupport`] splits the
//! directions into the cells of a cube map (each face of the cube about
//! the origin cut into `CELLS x CELLS` squares; a direction belongs to the
//! square its ray crosses). For each cell, with `a` the unit direction of
//! its centre and `delta` a bound on `|d / |d| - a|` over its directions
//! (the largest at its corners, the cell grown a little for the rounding
//! of the look-up), a vertex `v` is left out when the vertex `u` furthest
//! along `a` beats it everywhere in the cell:
//! `(u - v) . a - |u - v| delta > margin`, since then
//! `(u - v) . d / |d| > margin` for every direction `d` of the cell. The
//! margin (1e-9 of the largest `|p|`) is far above the rounding of the dot
//! products (a few 1e-16 of `|p| |d|`), so a left-out vertex's computed dot
//! product is below `u`'s and it is never the first largest. The support
//! function looks up the cell of `dir` and scans the cell's vertices in
//! index order with parry's strict `>`: the first vertex of the largest
//! dot product (`(x dx + y dy) + z dz`, nalgebra's order) among all
//! vertices, the vertex of parry's sequential scan, so parry's GJK / EPA
//! (`contact_support_map_support_map`) run the same operations.
//! Directions that are zero, not finite, or of a norm outside
//! `[1e-100, 1e100]`, and clouds of fewer than 200 vertices, use parry's
//! scan itself.

use crate::mesh::{P3, V3};
use parry3d_f64::shape::SupportMap;

/// Fewest vertices with a cube map; smaller clouds are scanned in full.
const MIN_GROUPED: usize = 200;

/// Squares per cube-face edge (`6 CELLS^2` cells).
const CELLS: usize = 16;

/// The vertices of a convex polyhedron with a cube map of the ones that
/// can be the support point in each cell, and parry's support function.
#[derive(Debug, Clone)]
pub struct HullSupport {
    /// The vertices in parry's order (m).
    points: Vec<P3>,
    /// Cell `c`'s candidates are `cand[start[c]..start[c + 1]]` (empty
    /// `start`: no cube map, parry's scan).
    start: Vec<u32>,
    /// Candidate vertex indices, increasing within a cell.
    cand: Vec<u32>,
    /// Their coordinates (m), in `cand`'s order.
    cand_xyz: Vec<[f64; 3]>,
}

/// The cube-map cell of a direction with `big = |dir[axis]|`, the largest
/// component's magnitude (> 0): face `2 axis + (dir[axis] < 0)`, then the
/// square of the two other components (in the cyclic order after `axis`)
/// divided by `big`.
fn cell_of(dir: &V3, axis: usize, big: f64) -> usize {
    let face = 2 * axis + usize::from(dir[axis] < 0.0);
    let sq = |x: f64| {
        // In [0, CELLS): `as` saturates negatives (and NaN) to 0.
        (((x / big + 1.0) * (0.5 * CELLS as f64)) as usize).min(CELLS - 1)
    };
    let (iu, iv) = (sq(dir[(axis + 1) % 3]), sq(dir[(axis + 2) % 3]));
    (face * CELLS + iu) * CELLS + iv
}

/// The point of face `face`'s plane (distance 1 from the origin) at square
/// coordinates `(u, v)` in [-1, 1].
fn face_point(face: usize, u: f64, v: f64) -> V3 {
    let axis = face / 2;
    let mut p = V3::zeros();
    p[axis] = if face % 2 == 0 { 1.0 } else { -1.0 };
    p[(axis + 1) % 3] = u;
    p[(axis + 2) % 3] = v;
    p
}

impl HullSupport {
    /// The support function of `shape` when it is a convex polyhedron
    /// ([`HullSupport::new`] of its points), shared; `None` for other shapes.
    pub fn of_shape(shape: &parry3d_f64::shape::SharedShape) -> Option<std::sync::Arc<Self>> {
        shape
            .as_convex_polyhedron()
            .and_then(|c| Self::new(c.points()))
            .map(std::sync::Arc::new)
    }

    /// The support function of `points`, in the order
    /// `ConvexPolyhedron::points` gives them; `None` when empty or not
    /// finite.
    pub fn new(points: &[P3]) -> Option<Self> {
        if points.is_empty()
            || points
                .iter()
                .any(|p| !p.coords.iter().all(|v| v.is_finite()))
        {
            return None;
        }
        let mut out = Self {
            points: points.to_vec(),
            start: Vec::new(),
            cand: Vec::new(),
            cand_xyz: Vec::new(),
        };
        if points.len() < MIN_GROUPED {
            return Some(out);
        }
        let scale = points.iter().map(|p| p.coords.norm()).fold(0.0, f64::max);
        let margin = 1e-9 * scale + 1e-300;
        let step = 2.0 / CELLS as f64;
        // Cells grown by this much (square units) on every side.
        let grow = 1e-6;
        out.start.push(0);
        for face in 0..6 {
            for iu in 0..CELLS {
                for iv in 0..CELLS {
                    let (u0, v0) = (-1.0 + step * iu as f64, -1.0 + step * iv as f64);
                    let a = face_point(face, u0 + 0.5 * step, v0 + 0.5 * step).normalize();
                    let mut delta = 0.0f64;
                    for (cu, cv) in [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)] {
                        let c = face_point(
                            face,
                            u0 - grow + cu * (step + 2.0 * grow),
                            v0 - grow + cv * (step + 2.0 * grow),
                        );
                        delta = delta.max((c.normalize() - a).norm());
                    }
                    let delta = delta * (1.0 + 1e-6) + 1e-12;
                    let top = points
                        .iter()
                        .enumerate()
                        .fold((0, f64::NEG_INFINITY), |(bi, bd), (i, p)| {
                            let d = p.coords.dot(&a);
                            if d > bd {
                                (i, d)
                            } else {
                                (bi, bd)
                            }
                        })
                        .0;
                    let u = points[top].coords;
                    for (i, p) in points.iter().enumerate() {
                        let w = u - p.coords;
                        if w.dot(&a) - w.norm() * delta > margin {
                            continue;
                        }
                        out.cand.push(i as u32);
                        out.cand_xyz.push([p.x, p.y, p.z]);
                    }
                    out.start.push(out.cand.len() as u32);
                }
            }
        }
        Some(out)
    }

    /// Index of the first vertex with the largest `dot(p, dir)`, as
    /// parry's `point_cloud_support_point_id` (0 when no value compares
    /// greater than the first one, e.g. a NaN direction).
    pub fn support_id(&self, dir: &V3) -> usize {
        let (ax, ay, az) = (dir.x.abs(), dir.y.abs(), dir.z.abs());
        let (axis, big) = if ax >= ay && ax >= az {
            (0, ax)
        } else if ay >= az {
            (1, ay)
        } else {
            (2, az)
        };
        // NaN fails both comparisons.
        if self.start.is_empty() || !(1e-100..=1e100).contains(&big) {
            return parry3d_f64::utils::point_cloud_support_point_id(dir, &self.points);
        }
        let c = cell_of(dir, axis, big);
        let (s, e) = (self.start[c] as usize, self.start[c + 1] as usize);
        let (dx, dy, dz) = (dir.x, dir.y, dir.z);
        let dot = |p: &[f64; 3]| p[0] * dx + p[1] * dy + p[2] * dz;
        let mut best = dot(&self.cand_xyz[s]);
        let mut bi = self.cand[s];
        for t in s + 1..e {
            let d = dot(&self.cand_xyz[t]);
            if d > best {
                best = d;
                bi = self.cand[t];
            }
        }
        bi as usize
    }
}

impl SupportMap for HullSupport {
    #[inline]
    fn local_support_point(&self, dir: &V3) -> P3 {
        self.points[self.support_id(dir)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use parry3d_f64::shape::ConvexPolyhedron;

    /// A deterministic generator in [0, 1).
    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    #[test]
    fn support_equals_parrys_scan_with_ties() {
        // Random hulls and clouds with repeated and mirrored points (ties
        // in the dot product), directions along the axes and diagonals (more
        // ties), random ones, zero and NaN: the same vertex index as parry's
        // sequential scan, and the same point as the polyhedron's support.
        let mut g = Lcg(3);
        let mut ties = 0;
        for case in 0..300 {
            let n = if case % 10 == 9 { 400 } else { 1 + case % 70 };
            let mut pts: Vec<P3> = (0..n)
                .map(|_| P3::new(g.next() - 0.5, g.next() - 0.5, g.next() - 0.5))
                .collect();
            if case % 5 == 4 {
                // On a sphere: every point on the hull.
                for p in &mut pts {
                    *p = P3::from(p.coords.normalize() * 0.02);
                }
            }
            if case % 3 == 0 {
                // Lattice points: many equal dot products.
                for p in &mut pts {
                    *p = P3::new(
                        (p.x * 4.0).round(),
                        (p.y * 4.0).round(),
                        (p.z * 4.0).round(),
                    );
                }
            }
            let h = HullSupport::new(&pts).unwrap();
            let mut dirs = vec![V3::zeros(), V3::repeat(f64::NAN), V3::new(1.0, 1.0, 0.0)];
            for a in 0..3 {
                let mut e = V3::zeros();
                e[a] = 1.0;
                dirs.push(e);
                dirs.push(-e);
            }
            for _ in 0..20 {
                dirs.push(V3::new(g.next() - 0.5, g.next() - 0.5, g.next() - 0.5));
            }
            if n >= MIN_GROUPED {
                // On and next to the cells' edges and corners (a look-up
                // may round into the neighbouring cell), scaled, and tiny,
                // huge and infinite ones.
                for face in 0..6 {
                    for iu in 0..=CELLS {
                        for iv in (0..=CELLS).step_by(3) {
                            let u = -1.0 + 2.0 * iu as f64 / CELLS as f64;
                            let v = -1.0 + 2.0 * iv as f64 / CELLS as f64;
                            let d = face_point(face, u, v) * (0.1 + 3.0 * g.next());
                            dirs.push(d);
                            let ulp = V3::new(1.0, -1.0, 1.0) * (f64::EPSILON * d.norm());
                            dirs.push(d + ulp);
                            dirs.push(d - ulp);
                        }
                    }
                }
                dirs.push(V3::new(1e-101, -3e-101, 2e-101));
                dirs.push(V3::new(1e-99, -3e-99, 2e-99));
                dirs.push(V3::new(1e99, -3e99, 2e99));
                dirs.push(V3::new(1.0, f64::INFINITY, 0.0));
                // Without the lattice's repeated points, the map leaves
                // most vertices out of each cell.
                if case % 3 != 0 {
                    let h = HullSupport::new(&pts).unwrap();
                    assert!(h.cand.len() < h.start.len() * n / 10, "case {case}");
                }
            }
            for d in &dirs {
                let want = parry3d_f64::utils::point_cloud_support_point_id(d, &pts);
                assert_eq!(h.support_id(d), want, "case {case}: {d:?}");
                let best = pts[want].coords.dot(d);
                ties += pts
                    .iter()
                    .filter(|p| p.coords.dot(d) == best)
                    .count()
                    .saturating_sub(1)
                    .min(1);
            }
            if let Some(cp) = ConvexPolyhedron::from_convex_hull(&pts) {
                let hh = HullSupport::new(cp.points()).unwrap();
                for d in &dirs {
                    let a = hh.local_support_point(d);
                    let b = cp.local_support_point(d);
                    assert_eq!(
                        [a.x.to_bits(), a.y.to_bits(), a.z.to_bits()],
                        [b.x.to_bits(), b.y.to_bits(), b.z.to_bits()]
                    );
                }
            }
        }
        assert!(ties > 100, "{ties} directions with tied vertices");
    }
}
