//! The R1 rules (SPEC §5) on hand-made configurations.

use approx::assert_relative_eq;
use geometry::planar::*;
use nalgebra::Vector2;
use LinkRole::{Proximal, Tip};

fn v(x: f64, y: f64) -> Vector2<f64> {
    Vector2::new(x, y)
}

/// The R1 object: 0.05 x 0.1 rectangle centred at the origin, CCW.
fn r1() -> Vec<Vector2<f64>> {
    vec![
        v(-0.025, -0.05),
        v(0.025, -0.05),
        v(0.025, 0.05),
        v(-0.025, 0.05),
    ]
}

/// `classify_link` of the segment `[ax, ay, bx, by]` with the R1 rules of
/// this file.
fn classify(
    seg: [f64; 4],
    poly: &[Vector2<f64>],
    centre: Vector2<f64>,
    role: LinkRole,
) -> LinkClass {
    classify_link(
        v(seg[0], seg[1]),
        v(seg[2], seg[3]),
        poly,
        centre,
        role,
        &RULES,
    )
}

const RULES: PlanarRules = PlanarRules {
    delta: 0.002,
    touch_tol: 1e-6,
};

#[test]
fn exact_depth_of_segments() {
    let p = r1();
    // Outside: 0.
    assert_eq!(segment_depth(v(-0.1, -0.06), v(0.1, -0.06), &p).0, 0.0);
    // Along the boundary: 0.
    assert!(segment_depth(v(-0.1, -0.05), v(0.1, -0.05), &p).0 < 1e-15);
    // Horizontal line 0.003 above the bottom, across the whole width: depth 0.003.
    assert_relative_eq!(
        segment_depth(v(-0.1, -0.047), v(0.1, -0.047), &p).0,
        0.003,
        epsilon = 1e-15
    );
    // Through the centre horizontally: depth = half width 0.025.
    assert_relative_eq!(
        segment_depth(v(-0.1, 0.0), v(0.1, 0.0), &p).0,
        0.025,
        epsilon = 1e-15
    );
    // Diagonal 45-degree cut of the lower-left corner: x + y = -0.075 + k;
    // deepest point on the bisector, depth k / 2.
    for k in [0.001, 0.002, 0.006] {
        let c = -0.075 + k;
        let (d, _) = segment_depth(v(-0.06, c + 0.06), v(c + 0.06, -0.06), &p);
        assert_relative_eq!(d, k / 2.0, epsilon = 1e-15);
    }
    // Endpoint inside: depth at the endpoint.
    assert_relative_eq!(
        segment_depth(v(0.0, -0.1), v(0.0, -0.04), &p).0,
        0.01,
        epsilon = 1e-15
    );
    // A non-convex polygon (U shape): a segment through both arms.
    let u = u_shape();
    let (d, _) = segment_depth(v(-1.0, 2.0), v(4.0, 2.0), &u);
    assert_relative_eq!(d, 0.5, epsilon = 1e-12);
    // Along the bottom bar at y = 0.5, the deepest point is 0.5 from the boundary.
    let (d, _) = segment_depth(v(-1.0, 0.5), v(4.0, 0.5), &u);
    assert_relative_eq!(d, 0.5, epsilon = 1e-12);
    // Toward the reflex corner (1, 1) along the diagonal: depth min(s, sqrt2 (1 - s))
    // (medial axis crossing), largest at s = sqrt2 / (1 + sqrt2).
    let (d, _) = segment_depth(v(0.5, 0.5), v(0.9, 0.9), &u);
    let s2 = std::f64::consts::SQRT_2;
    assert_relative_eq!(d, s2 / (1.0 + s2), epsilon = 1e-12);
}

/// A non-convex U-shaped polygon, 3 x 3 with a 1 x 2 notch from the top.
fn u_shape() -> Vec<Vector2<f64>> {
    vec![
        v(0.0, 0.0),
        v(3.0, 0.0),
        v(3.0, 3.0),
        v(2.0, 3.0),
        v(2.0, 1.0),
        v(1.0, 1.0),
        v(1.0, 3.0),
        v(0.0, 3.0),
    ]
}

#[test]
fn depth_matches_dense_sampling() {
    let p = vec![
        v(0.0, 0.0),
        v(2.0, 0.0),
        v(2.5, 1.5),
        v(1.0, 2.5),
        v(-0.5, 1.0),
    ];
    let u = u_shape();
    let mut seed = 1u64;
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 4.0 - 0.5
    };
    for poly in [&p, &u] {
        for _ in 0..200 {
            let (a, b) = (v(rnd(), rnd()), v(rnd(), rnd()));
            let (d, _) = segment_depth(a, b, poly);
            let mut best: f64 = 0.0;
            for i in 0..=4000 {
                best = best.max(point_depth(a + (b - a) * (i as f64 / 4000.0), poly));
            }
            assert!(d >= best - 1e-12, "exact {d} < sampled {best}");
            assert!(d <= best + 2e-3, "exact {d} >> sampled {best}");
        }
    }
}

/// A vertex contact's (vertex, normal, distance m, depth m); any other
/// class fails the test.
fn vertex_contact(cls: LinkClass) -> (usize, Vector2<f64>, f64, f64) {
    match cls {
        LinkClass::VertexContact {
            vertex,
            normal,
            distance,
            depth,
            ..
        } => (vertex, normal, distance, depth),
        other => panic!("expected a vertex contact, got {other:?}"),
    }
}

#[test]
fn link_cutting_a_corner_by_1mm_is_a_vertex_contact() {
    let p = r1();
    let c = v(0.0, 0.0);
    // Horizontal link 1 mm above the bottom, cutting the lower-left corner by 1 mm.
    let (vertex, normal, distance, depth) =
        vertex_contact(classify([-0.07, -0.049, -0.02, -0.049], &p, c, Proximal));
    assert_eq!(vertex, 0);
    assert_relative_eq!(distance, 0.001, epsilon = 1e-15);
    assert_relative_eq!(depth, 0.001, epsilon = 1e-15);
    assert_relative_eq!(normal, v(0.0, 1.0), epsilon = 1e-15); // toward the centre
                                                               // Diagonal cut, depth 1 mm (vertex 1.41 mm from the link).
    let k = 0.002;
    let cc = -0.075 + k;
    let (vertex, normal, _, depth) = vertex_contact(classify(
        [-0.06, cc + 0.06, cc + 0.06, -0.06],
        &p,
        c,
        Proximal,
    ));
    assert_eq!(vertex, 0);
    assert_relative_eq!(depth, 0.001, epsilon = 1e-15);
    let s = std::f64::consts::FRAC_1_SQRT_2;
    assert_relative_eq!(normal, v(s, s), epsilon = 1e-12);
    // Passing 1 mm outside the corner (not entering) is also a contact (within delta).
    let cls = classify([-0.07, -0.051, -0.02, -0.051], &p, c, Proximal);
    assert!(
        matches!(cls, LinkClass::VertexContact { vertex: 0, depth, .. } if depth == 0.0),
        "{cls:?}"
    );
    // Normal toward the centre even when the link runs the other way.
    let cls = classify([-0.02, -0.049, -0.07, -0.049], &p, c, Proximal);
    assert!(
        matches!(cls, LinkClass::VertexContact { normal, .. } if normal.y > 0.99),
        "{cls:?}"
    );
}

#[test]
fn link_cutting_a_corner_by_3mm_is_interference() {
    let p = r1();
    let cls = classify([-0.07, -0.047, -0.02, -0.047], &p, v(0.0, 0.0), Proximal);
    assert!(
        matches!(cls, LinkClass::Interference { depth } if (depth - 0.003).abs() < 1e-15),
        "{cls:?}"
    );
    let k = 0.006;
    let cc = -0.075 + k;
    let cls = classify(
        [-0.06, cc + 0.06, cc + 0.06, -0.06],
        &p,
        v(0.0, 0.0),
        Proximal,
    );
    assert!(
        matches!(cls, LinkClass::Interference { depth } if (depth - 0.003).abs() < 1e-15),
        "{cls:?}"
    );
}

#[test]
fn link_crossing_an_edge_away_from_corners_is_interference() {
    let p = r1();
    // Enters the bottom edge at x = 0, 1 mm deep: no vertex within delta.
    let cls = classify([-0.01, -0.06, 0.0, -0.049], &p, v(0.0, 0.0), Proximal);
    assert!(matches!(cls, LinkClass::Interference { .. }), "{cls:?}");
    // Lying flat on the bottom edge: touching, not entering: free.
    let cls = classify([-0.01, -0.05, 0.01, -0.05], &p, v(0.0, 0.0), Proximal);
    assert_eq!(cls, LinkClass::Free);
    // Far away: free.
    let cls = classify([-0.1, -0.1, -0.05, -0.1], &p, v(0.0, 0.0), Proximal);
    assert_eq!(cls, LinkClass::Free);
}

#[test]
fn tip_link_touches_only_at_the_tip() {
    let p = r1();
    // Tip exactly on the bottom edge (a sampled point), link coming from below.
    let cls = classify([-0.03, -0.09, -0.01, -0.05], &p, v(0.0, 0.0), Tip);
    assert_eq!(cls, LinkClass::Free);
    // Tip 0.5 um inside: still within 1e-6.
    let cls = classify([-0.03, -0.09, -0.01, -0.0499995], &p, v(0.0, 0.0), Tip);
    assert_eq!(cls, LinkClass::Free);
    // Cutting the corner by 1 mm is a contact for link 1 but interference for link 2.
    let cls = classify([-0.07, -0.049, -0.02, -0.049], &p, v(0.0, 0.0), Tip);
    assert!(matches!(cls, LinkClass::Interference { .. }), "{cls:?}");
}

#[test]
fn finger_segments_cross_only_properly() {
    // (segment a-b, segment c-d, a proper crossing)
    let cases = [
        ([(0.0, 0.0), (1.0, 1.0), (0.0, 1.0), (1.0, 0.0)], true),
        // Touching at an endpoint / shared joint: not a crossing.
        ([(0.0, 0.0), (1.0, 1.0), (1.0, 1.0), (2.0, 0.0)], false),
        ([(0.0, 0.0), (1.0, 1.0), (0.5, 0.5), (2.0, 0.0)], false),
        // Collinear overlap: not proper.
        ([(0.0, 0.0), (2.0, 0.0), (1.0, 0.0), (3.0, 0.0)], false),
        // Disjoint.
        ([(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)], false),
    ];
    for (ends, want) in cases {
        let [a, b, c, d] = ends.map(|(x, y)| v(x, y));
        assert_eq!(segments_cross(a, b, c, d), want, "{ends:?}");
    }
}

#[test]
fn palm_rectangle_against_object() {
    let p = r1();
    let half = v(0.015, 0.005);
    // The palm rectangle (centre, angle rad, half extents) against r1.
    let hits = |c, angle, half| polygon_intersects_rect(&p, c, angle, half, 1e-9);
    // SPEC §5: palm at y = -0.055 just touches the object (top face at -0.05): allowed.
    assert!(!hits(v(0.0, -0.055), 0.0, half));
    // 1 mm higher: intersects.
    assert!(hits(v(0.0, -0.054), 0.0, half));
    // Far below: no.
    assert!(!hits(v(0.0, -0.155), 0.0, half));
    // Rotated palm touching the corner region.
    assert!(hits(v(-0.03, -0.055), 0.5, half));
    // Side by side touching along x: allowed.
    assert!(!hits(v(0.04, 0.0), 0.0, half));
    // Palm entirely inside the object: intersects.
    assert!(hits(v(0.0, 0.0), 0.0, v(0.001, 0.001)));
}
