//! A faster support function for convex polyhedra (the link hulls and the
//! object pieces), with parry's result bit for bit.
//!
//! parry's `ConvexPolyhedron::local_support_point` scans the vertices in
//! order and keeps the first one whose `p.coords.dot(dir)` is largest
//! (strictly greater than every earlier one). [`HullSupport`] groups the
//! vertices by the direction they face from the centroid (98 directions),
//! with each group's centre `c` and radius `r`: no vertex of a group has a
//! dot product above `c . dir + r |dir|`. It scans the group with the
//! largest bound first, then only the groups whose bound (plus a margin far
//! above the rounding of the dot products) is not below the best value
//! found, and among equal values keeps the smallest index. The dot products
//! are nalgebra's (`(x dx + y dy) + z dz`), so the result is the vertex of
//! the sequential scan, and parry's GJK / EPA
//! (`contact_support_map_support_map`) run the same operations.

use crate::mesh::{P3, V3};
use parry3d_f64::shape::SupportMap;

/// Fewest vertices grouped; smaller clouds are scanned in full.
const MIN_GROUPED: usize = 200;

/// Most groups (one per grouping direction).
const MAX_GROUPS: usize = 98;

/// One group of vertices facing one direction.
#[derive(Debug, Clone)]
struct Group {
    /// Centre (m).
    c: V3,
    /// Radius about `c`, inflated (m).
    r: f64,
    /// Rounding margin per unit of `|dir|` (m).
    margin: f64,
    /// Range in the group-ordered arrays.
    start: usize,
    end: usize,
}

/// Vertices of a convex polyhedron in groups, with parry's support function.
#[derive(Debug, Clone)]
pub struct HullSupport {
    /// The vertices in parry's order (m).
    points: Vec<P3>,
    /// Coordinates (m) and original index, ordered by group.
    xyz: Vec<[f64; 3]>,
    index: Vec<usize>,
    groups: Vec<Group>,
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
        let centroid = points.iter().fold(V3::zeros(), |a, p| a + p.coords) / points.len() as f64;
        // The 98 directions of the surface points of a 5 x 5 x 5 grid.
        let dirs: Vec<V3> = (0..125)
            .map(|k| {
                V3::new(
                    (k % 5) as f64 - 2.0,
                    ((k / 5) % 5) as f64 - 2.0,
                    (k / 25) as f64 - 2.0,
                )
            })
            .filter(|v| v.amax() == 2.0)
            .map(|v| v.normalize())
            .collect();
        let mut members: Vec<Vec<usize>> = vec![Vec::new(); dirs.len()];
        // Small clouds: parry's scan (the groups would cost more).
        let grouped = if points.len() >= MIN_GROUPED {
            points.len()
        } else {
            0
        };
        for (i, p) in points.iter().enumerate().take(grouped) {
            let v = p.coords - centroid;
            let mut best = 0;
            for (g, d) in dirs.iter().enumerate() {
                if v.dot(d) > v.dot(&dirs[best]) {
                    best = g;
                }
            }
            members[best].push(i);
        }
        let (mut xyz, mut index, mut groups) = (Vec::new(), Vec::new(), Vec::new());
        for m in members.into_iter().filter(|m| !m.is_empty()) {
            let c = m.iter().fold(V3::zeros(), |a, &i| a + points[i].coords) / m.len() as f64;
            let r = m
                .iter()
                .map(|&i| (points[i].coords - c).norm())
                .fold(0.0, f64::max);
            let start = xyz.len();
            for &i in &m {
                xyz.push([points[i].x, points[i].y, points[i].z]);
                index.push(i);
            }
            groups.push(Group {
                c,
                r: r * (1.0 + 1e-9),
                margin: 1e-9 * (c.norm() + r) + 1e-300,
                start,
                end: xyz.len(),
            });
        }
        Some(Self {
            points: points.to_vec(),
            xyz,
            index,
            groups,
        })
    }

    /// Index of the first vertex with the largest `dot(p, dir)`, as
    /// parry's `point_cloud_support_point_id` (0 when no value compares
    /// greater than the first one, e.g. a NaN direction).
    pub fn support_id(&self, dir: &V3) -> usize {
        let (dx, dy, dz) = (dir.x, dir.y, dir.z);
        let dot = |p: &[f64; 3]| p[0] * dx + p[1] * dy + p[2] * dz;
        let p0 = &self.points[0];
        let first = dot(&[p0.x, p0.y, p0.z]);
        let norm = dir.norm();
        if self.groups.is_empty() || first.is_nan() || !norm.is_finite() {
            return parry3d_f64::utils::point_cloud_support_point_id(dir, &self.points);
        }
        let (mut best, mut bi) = (first, 0usize);
        let scan = |g: &Group, best: &mut f64, bi: &mut usize| {
            for (p, &i) in self.xyz[g.start..g.end]
                .iter()
                .zip(&self.index[g.start..g.end])
            {
                let d = dot(p);
                if d > *best || (d == *best && i < *bi) {
                    *best = d;
                    *bi = i;
                }
            }
        };
        // Each group's bound plus its margin; the largest first.
        let mut ub = [0.0f64; MAX_GROUPS];
        let mut top = 0;
        for (k, g) in self.groups.iter().enumerate() {
            ub[k] = g.c.dot(dir) + g.r * norm + g.margin * norm;
            if ub[k] > ub[top] {
                top = k;
            }
        }
        scan(&self.groups[top], &mut best, &mut bi);
        for (k, g) in self.groups.iter().enumerate() {
            // Not below the best (a NaN bound is scanned too).
            if k != top && ub[k].partial_cmp(&best) != Some(std::cmp::Ordering::Less) {
                scan(g, &mut best, &mut bi);
            }
        }
        bi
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
