//! Planar geometry for the R1 rules (SPEC §5) on plain 2D points (m).
//!
//! Links are line segments (zero thickness); the object is a simple polygon
//! given counter-clockwise (convex or not). The search computes the segments
//! from forward kinematics and calls these functions.
//!
//! - [`segment_depth`]: exact penetration depth of a segment into a polygon
//!   (largest distance from the boundary of a segment point inside).
//! - [`classify_link`]: the R1 link rules (vertex contact with `delta`, tip
//!   link touching only at the tip, otherwise interference).
//! - [`segments_cross`]: proper crossing (finger/finger).
//! - [`polygon_intersects_rect`]: palm/object (interiors overlap by more than
//!   a tolerance; touching is allowed).

use nalgebra::Vector2;

/// 2D point or vector (m).
pub type V2 = Vector2<f64>;

/// z component of the cross product `a x b` (m^2).
pub fn cross2(a: V2, b: V2) -> f64 {
    a.x * b.y - a.y * b.x
}

fn orient(a: V2, b: V2, c: V2) -> f64 {
    cross2(b - a, c - a)
}

/// Whether segments `ab` and `cd` properly cross: they intersect at a single
/// point interior to both (touching at an endpoint, or collinear overlap, is
/// not a proper crossing). Exact sign tests on the inputs.
pub fn segments_cross(a: V2, b: V2, c: V2, d: V2) -> bool {
    let o1 = orient(a, b, c);
    let o2 = orient(a, b, d);
    let o3 = orient(c, d, a);
    let o4 = orient(c, d, b);
    ((o1 > 0.0 && o2 < 0.0) || (o1 < 0.0 && o2 > 0.0))
        && ((o3 > 0.0 && o4 < 0.0) || (o3 < 0.0 && o4 > 0.0))
}

/// Whether closed segments `ab` and `cd` share any point (including touching
/// and collinear overlap).
pub fn segments_intersect(a: V2, b: V2, c: V2, d: V2) -> bool {
    if segments_cross(a, b, c, d) {
        return true;
    }
    let on = |p: V2, q: V2, r: V2| {
        orient(p, q, r) == 0.0
            && r.x >= p.x.min(q.x)
            && r.x <= p.x.max(q.x)
            && r.y >= p.y.min(q.y)
            && r.y <= p.y.max(q.y)
    };
    on(a, b, c) || on(a, b, d) || on(c, d, a) || on(c, d, b)
}

/// Distance (m) from point `p` to segment `ab`, and the parameter `t` in
/// [0, 1] of the closest point `a + t (b - a)`.
pub fn point_segment_distance(p: V2, a: V2, b: V2) -> (f64, f64) {
    let d = b - a;
    let l2 = d.norm_squared();
    let t = if l2 > 0.0 {
        ((p - a).dot(&d) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    ((a + d * t - p).norm(), t)
}

/// Whether `p` is strictly inside the polygon (even-odd rule; points on the
/// boundary may go either way, which does not matter where this is used:
/// their depth is 0).
pub fn point_in_polygon(p: V2, poly: &[V2]) -> bool {
    let n = poly.len();
    let mut inside = false;
    let mut j = n - 1;
    for i in 0..n {
        let (a, b) = (poly[i], poly[j]);
        if (a.y > p.y) != (b.y > p.y) {
            let x = a.x + (p.y - a.y) * (b.x - a.x) / (b.y - a.y);
            if p.x < x {
                inside = !inside;
            }
        }
        j = i;
    }
    inside
}

/// Depth (m) of point `p`: its distance to the polygon boundary if inside, 0 otherwise.
pub fn point_depth(p: V2, poly: &[V2]) -> f64 {
    if !point_in_polygon(p, poly) {
        return 0.0;
    }
    let n = poly.len();
    (0..n)
        .map(|i| point_segment_distance(p, poly[i], poly[(i + 1) % n]).0)
        .fold(f64::INFINITY, f64::min)
}

/// The squared distance from `a + t (b - a)` to edge `pq`, as a quadratic in
/// t valid on a t-interval where the closest feature of `pq` does not
/// change: `(c0, c1, c2)` with value `c0 + c1 t + c2 t^2`.
fn sq_dist_quadratic(a: V2, d: V2, p: V2, q: V2, tmid: f64) -> [f64; 3] {
    let e = q - p;
    let l2 = e.norm_squared();
    let x = a + d * tmid;
    let s = if l2 > 0.0 { (x - p).dot(&e) / l2 } else { 0.0 };
    if s <= 0.0 || s >= 1.0 || l2 == 0.0 {
        // Distance to an endpoint c: |a - c + t d|^2.
        let c = if s >= 1.0 && l2 > 0.0 { q } else { p };
        let w = a - c;
        [w.norm_squared(), 2.0 * w.dot(&d), d.norm_squared()]
    } else {
        // Distance to the line: (cross(e, a - p + t d) / |e|)^2.
        let u = cross2(e, a - p) / l2.sqrt();
        let v = cross2(e, d) / l2.sqrt();
        [u * u, 2.0 * u * v, v * v]
    }
}

/// Exact penetration depth (m) of segment `ab` into the polygon `poly`: the
/// largest distance from the polygon boundary of any point of the segment
/// inside the polygon (0 if the segment does not enter).
///
/// Along the segment the depth is `min_j g_j(t)` on the inside intervals, with
/// `g_j` the distance to edge j, which is convex in t. Its maximum is
/// therefore at an interval end or where two `g_j` are equal; those points
/// are found exactly by solving `g_i^2 = g_j^2` (quadratics) on each interval
/// where every `g_j` has a fixed closest feature. Works for convex and
/// non-convex polygons; returns the depth and the parameter t where it is
/// attained.
pub fn segment_depth(a: V2, b: V2, poly: &[V2]) -> (f64, f64) {
    let n = poly.len();
    let d = b - a;
    let mut ts: Vec<f64> = vec![0.0, 1.0];
    let l2 = d.norm_squared();
    if l2 == 0.0 {
        return (point_depth(a, poly), 0.0);
    }
    for i in 0..n {
        let (p, q) = (poly[i], poly[(i + 1) % n]);
        // Crossings with the edge (boundary crossings split inside/outside).
        let e = q - p;
        let den = cross2(d, e);
        if den != 0.0 {
            let t = cross2(p - a, e) / den;
            let s = cross2(p - a, d) / den;
            if (0.0..=1.0).contains(&t) && (0.0..=1.0).contains(&s) {
                ts.push(t);
            }
        }
        // Changes of closest feature of the edge: projection parameter 0 or 1,
        // i.e. (a + t d - p).e = 0 and (a + t d - q).e = 0.
        let de = d.dot(&e);
        if de != 0.0 {
            for c in [p, q] {
                let t = (c - a).dot(&e) / de;
                if t > 0.0 && t < 1.0 {
                    ts.push(t);
                }
            }
        }
    }
    ts.sort_by(|x, y| x.total_cmp(y));
    ts.dedup();
    let mut cand: Vec<f64> = ts.clone();
    let mut qs: Vec<[f64; 3]> = Vec::with_capacity(n);
    for w in ts.windows(2) {
        let (t0, t1) = (w[0], w[1]);
        if t1 - t0 <= 0.0 {
            continue;
        }
        let tm = 0.5 * (t0 + t1);
        if !point_in_polygon(a + d * tm, poly) {
            continue;
        }
        qs.clear();
        for i in 0..n {
            qs.push(sq_dist_quadratic(a, d, poly[i], poly[(i + 1) % n], tm));
        }
        for i in 0..n {
            for j in i + 1..n {
                let c0 = qs[i][0] - qs[j][0];
                let c1 = qs[i][1] - qs[j][1];
                let c2 = qs[i][2] - qs[j][2];
                for &r in quadratic_roots(c0, c1, c2).as_slice() {
                    if r > t0 && r < t1 {
                        cand.push(r);
                    }
                }
            }
        }
    }
    let mut best = (0.0, 0.0);
    for &t in &cand {
        let dep = point_depth(a + d * t, poly);
        if dep > best.0 {
            best = (dep, t);
        }
    }
    best
}

/// Real roots of `c0 + c1 t + c2 t^2 = 0` (a linear or constant equation
/// when `c2` vanishes relative to the others; a zero polynomial has no
/// isolated roots).
fn quadratic_roots(c0: f64, c1: f64, c2: f64) -> Roots {
    let mut r = Roots::default();
    let scale = c0.abs().max(c1.abs()).max(c2.abs());
    if scale == 0.0 {
        return r;
    }
    if c2.abs() <= 1e-14 * scale {
        if c1.abs() <= 1e-14 * scale {
            return r;
        }
        r.push(-c0 / c1);
        return r;
    }
    let disc = c1 * c1 - 4.0 * c2 * c0;
    if disc < 0.0 {
        return r;
    }
    let sq = disc.sqrt();
    // Numerically stable form.
    let q = -0.5 * (c1 + c1.signum() * sq);
    if q != 0.0 {
        r.push(c0 / q);
    }
    r.push(q / c2);
    r
}

/// At most two roots, in the order found (no allocation).
#[derive(Debug, Default, Clone, Copy, PartialEq)]
struct Roots {
    t: [f64; 2],
    n: usize,
}

impl Roots {
    fn push(&mut self, t: f64) {
        self.t[self.n] = t;
        self.n += 1;
    }

    fn as_slice(&self) -> &[f64] {
        &self.t[..self.n]
    }
}

/// Parameters of the R1 link rules (task-file values, SPEC §5).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanarRules {
    /// `delta` (m): a non-tip link touches an object vertex if the vertex is
    /// within `delta` of the link and the link enters no deeper than `delta`.
    pub delta: f64,
    /// Largest depth (m) counted as touching rather than entering: the tip
    /// link may enter no deeper (SPEC: 1e-6), and a non-tip link entering at
    /// most this deep near no vertex is free.
    pub touch_tol: f64,
}

/// Role of a link in [`classify_link`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LinkRole {
    /// A link before the tip link (R1 link 1): may make a vertex contact.
    Proximal,
    /// The tip link (R1 link 2): may touch the object only at its tip.
    Tip,
}

/// Outcome of the R1 rules for one link.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LinkClass {
    /// No contact, no interference (a tip link passes here when it touches
    /// only at its tip).
    Free,
    /// A proximal link in contact with object vertex `vertex`.
    VertexContact {
        /// Index of the polygon vertex.
        vertex: usize,
        /// Unit normal of the link pointing from the vertex toward the
        /// object's centre (the direction of the contact force on the object).
        normal: V2,
        /// Parameter in [0, 1] along the link of the point closest to the vertex.
        t: f64,
        /// Distance from the vertex to the link (m).
        distance: f64,
        /// Penetration depth of the link (m).
        depth: f64,
    },
    /// Interference: the link enters too deep or away from any vertex.
    Interference {
        /// Penetration depth (m).
        depth: f64,
    },
}

/// Apply the R1 rules (SPEC §5) to the link segment `a -> b` against the
/// object polygon `poly` (CCW), whose centre (for the contact normal) is
/// `centre`.
///
/// - Tip link: `depth <= touch_tol` is [`LinkClass::Free`], else interference.
/// - Proximal link: if `depth > delta`, interference. Else, if some vertex is
///   within `delta` of the segment, a vertex contact at the nearest such
///   vertex (lowest index on ties; at most one contact per link). Else if
///   `depth > touch_tol`, interference (entering near no vertex); else free.
///
/// A segment whose bounding box is apart from the polygon's by more than
/// `delta` (proximal) or 0 (tip) plus a rounding margin ([`boxes_apart`])
/// is classified from depth 0 and no vertex in reach without computing
/// either: the full computation gives exactly that there.
pub fn classify_link(
    a: V2,
    b: V2,
    poly: &[V2],
    centre: V2,
    role: LinkRole,
    rules: &PlanarRules,
) -> LinkClass {
    let reach = match role {
        LinkRole::Tip => 0.0,
        LinkRole::Proximal => rules.delta,
    };
    let near = !boxes_apart(a, b, poly, reach);
    let depth = if near {
        segment_depth(a, b, poly).0
    } else {
        0.0
    };
    match role {
        LinkRole::Tip => {
            if depth <= rules.touch_tol {
                LinkClass::Free
            } else {
                LinkClass::Interference { depth }
            }
        }
        LinkRole::Proximal => {
            if depth > rules.delta {
                return LinkClass::Interference { depth };
            }
            let mut best: Option<(usize, f64, f64)> = None;
            for (i, &v) in poly.iter().enumerate().filter(|_| near) {
                let (dist, t) = point_segment_distance(v, a, b);
                if dist <= rules.delta && best.is_none_or(|(_, bd, _)| dist < bd) {
                    best = Some((i, dist, t));
                }
            }
            match best {
                Some((vertex, distance, t)) => {
                    let dir = (b - a).normalize();
                    let mut normal = V2::new(-dir.y, dir.x);
                    if normal.dot(&(centre - poly[vertex])) < 0.0 {
                        normal = -normal;
                    }
                    LinkClass::VertexContact {
                        vertex,
                        normal,
                        t,
                        distance,
                        depth,
                    }
                }
                None if depth > rules.touch_tol => LinkClass::Interference { depth },
                None => LinkClass::Free,
            }
        }
    }
}

/// Whether the bounding boxes of segment `ab` and of `poly` are apart, along
/// x or along y, by more than `gap` (m) plus `1e-9 (1 + M)` (m), `M` the
/// largest coordinate magnitude of either box; `false` for non-finite
/// input or an empty polygon.
///
/// Then every point [`segment_depth`] evaluates, `a + (b - a) t` for `t` in
/// [0, 1] (each coordinate within `3 eps M` of the segment's box), is
/// outside the polygon's box by more than `1e-9`, so [`point_in_polygon`]
/// says outside: beyond the top or bottom no edge spans its `y`; beyond the
/// right no edge's crossing `x` (an interpolation between the edge's ends,
/// within `5 eps M` of its box) is to its right; beyond the left every edge
/// spanning its `y` is counted, and a closed polygon has an even number of
/// them (sign changes of `v.y > p.y` around the cycle). So the depth is 0
/// at every point and [`segment_depth`] returns `(0, 0)`. Likewise every
/// vertex is farther than `gap` from every point of the segment (the
/// computed distance is at least one coordinate difference, less
/// `3 eps M`), so none is within `gap`. The margin exceeds those rounding
/// terms by over 10^6 for any coordinates.
fn boxes_apart(a: V2, b: V2, poly: &[V2], gap: f64) -> bool {
    let (mut lo, mut hi) = (V2::repeat(f64::INFINITY), V2::repeat(f64::NEG_INFINITY));
    for p in poly {
        if !(p.x.is_finite() && p.y.is_finite()) {
            return false;
        }
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    if poly.is_empty()
        || !(a.x.is_finite() && a.y.is_finite() && b.x.is_finite() && b.y.is_finite())
    {
        return false;
    }
    let (slo, shi) = (a.inf(&b), a.sup(&b));
    let m = [lo, hi, slo, shi]
        .iter()
        .fold(0.0f64, |m, v| m.max(v.x.abs()).max(v.y.abs()));
    let g = gap.max(0.0) + 1e-9 * (1.0 + m);
    shi.x + g < lo.x || hi.x + g < slo.x || shi.y + g < lo.y || hi.y + g < slo.y
}

/// Whether the object polygon `poly` (CCW, any simple polygon) and the palm
/// rectangle (centre `centre`, rotation `angle` rad, half extents `half`, m)
/// overlap by more than `tol` (m): the polygon is clipped against the
/// rectangle shrunk by `tol` on every side and any area left counts as
/// intersection. So a palm touching the object along its boundary (or
/// entering at most `tol`) does not intersect it — SPEC §5's base grid has
/// the palm just touching the object at its top row.
pub fn polygon_intersects_rect(poly: &[V2], centre: V2, angle: f64, half: V2, tol: f64) -> bool {
    let hx = half.x - tol;
    let hy = half.y - tol;
    if hx <= 0.0 || hy <= 0.0 {
        return false;
    }
    let (s, c) = angle.sin_cos();
    // Polygon in the rectangle frame.
    let mut cur: Vec<V2> = poly
        .iter()
        .map(|p| {
            let d = p - centre;
            V2::new(c * d.x + s * d.y, -s * d.x + c * d.y)
        })
        .collect();
    // Quick reject on bounding boxes.
    let (mut lo, mut hi) = (V2::repeat(f64::INFINITY), V2::repeat(f64::NEG_INFINITY));
    for p in &cur {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    if lo.x >= hx || hi.x <= -hx || lo.y >= hy || hi.y <= -hy {
        return false;
    }
    // Sutherland-Hodgman against the four half-planes n.p <= h.
    let planes = [
        (V2::new(1.0, 0.0), hx),
        (V2::new(-1.0, 0.0), hx),
        (V2::new(0.0, 1.0), hy),
        (V2::new(0.0, -1.0), hy),
    ];
    let mut next = Vec::with_capacity(cur.len() + 4);
    for (nrm, h) in planes {
        next.clear();
        let m = cur.len();
        for i in 0..m {
            let p = cur[i];
            let q = cur[(i + 1) % m];
            let dp = nrm.dot(&p) - h;
            let dq = nrm.dot(&q) - h;
            if dp <= 0.0 {
                next.push(p);
            }
            if (dp < 0.0 && dq > 0.0) || (dp > 0.0 && dq < 0.0) {
                next.push(p + (q - p) * (dp / (dp - dq)));
            }
        }
        std::mem::swap(&mut cur, &mut next);
        if cur.len() < 3 {
            return false;
        }
    }
    let m = cur.len();
    let area: f64 = (0..m)
        .map(|i| cross2(cur[i], cur[(i + 1) % m]))
        .sum::<f64>()
        / 2.0;
    area.abs() > 1e-12 * (4.0 * half.x * half.y)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The roots of `(t - 1/4)(t - 1/2)` (in the order the stable form finds
    /// them), `2 t - 1`, a constant, zero, `t^2 + 1` and `t^2` (its double
    /// root once: the stable form's `q` is 0).
    #[test]
    fn quadratic_roots_of_known_polynomials() {
        assert_eq!(quadratic_roots(0.125, -0.75, 1.0).as_slice(), &[0.25, 0.5]);
        assert_eq!(quadratic_roots(-1.0, 2.0, 0.0).as_slice(), &[0.5]);
        assert!(quadratic_roots(3.0, 0.0, 0.0).as_slice().is_empty());
        assert!(quadratic_roots(0.0, 0.0, 0.0).as_slice().is_empty());
        assert!(quadratic_roots(1.0, 0.0, 1.0).as_slice().is_empty());
        assert_eq!(quadratic_roots(0.0, 0.0, 1.0).as_slice(), &[0.0]);
    }

    /// Where [`boxes_apart`] holds, the full computation gives what
    /// [`classify_link`] then takes without running it: [`segment_depth`]
    /// `(0, 0)` bit for bit and no vertex within the reach (`delta` for a
    /// proximal link, 0 for a tip). Random segments at every distance from a
    /// rectangle and from a non-convex L, with `delta` 2 mm; both outcomes
    /// of the test occur often, and near segments that enter are found.
    #[test]
    fn apart_segments_have_depth_zero_and_no_vertex_in_reach() {
        let rect = vec![
            V2::new(-0.025, -0.05),
            V2::new(0.025, -0.05),
            V2::new(0.025, 0.05),
            V2::new(-0.025, 0.05),
        ];
        let l = vec![
            V2::new(0.0, 0.0),
            V2::new(0.06, 0.0),
            V2::new(0.06, 0.02),
            V2::new(0.02, 0.02),
            V2::new(0.02, 0.07),
            V2::new(0.0, 0.07),
        ];
        let rules = PlanarRules {
            delta: 0.002,
            touch_tol: 1e-6,
        };
        let mut r = 0x9e3779b97f4a7c15u64;
        let mut next = move || {
            r ^= r << 13;
            r ^= r >> 7;
            r ^= r << 17;
            (r >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let (mut apart, mut near, mut entering) = (0, 0, 0);
        for poly in [&rect, &l] {
            let centre = poly.iter().sum::<V2>() / poly.len() as f64;
            for k in 0..4000 {
                // Spread from touching to well clear (0.2 m box), short and long links.
                let s = [0.03, 0.1, 0.2][k % 3];
                let a = centre + V2::new(next(), next()) * s;
                let b = a + V2::new(next(), next()) * 0.08;
                for reach in [0.0, rules.delta] {
                    if boxes_apart(a, b, poly, reach) {
                        apart += 1;
                        let (d, t) = segment_depth(a, b, poly);
                        assert_eq!((d.to_bits(), t.to_bits()), (0, 0), "{a:?} {b:?}");
                        for &v in poly.iter() {
                            assert!(point_segment_distance(v, a, b).0 > reach);
                        }
                        let role = [LinkRole::Tip, LinkRole::Proximal][(reach > 0.0) as usize];
                        let c = classify_link(a, b, poly, centre, role, &rules);
                        assert_eq!(c, LinkClass::Free);
                    } else {
                        near += 1;
                        entering += (segment_depth(a, b, poly).0 > 0.0) as usize;
                    }
                }
            }
        }
        assert!(apart > 3000 && near > 3000, "{apart} apart, {near} near");
        assert!(entering > 500, "{entering} entering");
        // Touching boxes are not apart; non-finite input never is.
        let (a, b) = (V2::new(0.025, 0.0), V2::new(0.05, 0.0));
        assert!(!boxes_apart(a, b, &rect, 0.0));
        assert!(!boxes_apart(V2::new(f64::NAN, 1.0), b, &rect, 0.0));
        assert!(boxes_apart(V2::new(0.03, 0.0), b, &rect, 0.0));
        assert!(!boxes_apart(V2::new(0.03, 0.0), b, &rect, 0.005));
    }
}
