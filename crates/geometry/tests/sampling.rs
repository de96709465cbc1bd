//! Contact candidates: planar perimeter rule, spatial sampling density,
//! spread, normals, determinism, edge exclusion.

mod common;

use approx::assert_relative_eq;
use geometry::mesh::{TriMeshData, V3};
use geometry::sample::{area_weighted_points, SampleOptions};
use geometry::*;

fn object(mesh: TriMeshData) -> ObjectModel {
    common::object_named("test", mesh)
}

#[test]
fn r1_perimeter_rule() {
    let r = PlanarOutline::rectangle("r1", 0.05, 0.1).unwrap();
    let c = planar_perimeter(&r, 40, 0.00375, None).unwrap();
    assert_eq!(c.len(), 40);
    assert_relative_eq!(
        c[0].p_O,
        nalgebra::Vector2::new(-0.02125, -0.05),
        epsilon = 1e-15
    );
    assert_eq!(c[0].n_O, nalgebra::Vector2::new(0.0, 1.0)); // inward on the bottom edge
    for w in c.windows(2) {
        assert_relative_eq!(w[1].arc - w[0].arc, 0.0075, epsilon = 1e-12);
    }
    // Every point on the boundary, normal inward (toward the centre side).
    for k in &c {
        assert!(k.n_O.dot(&(-k.p_O)) > 0.0);
        let on_x = (k.p_O.x.abs() - 0.025).abs() < 1e-12;
        let on_y = (k.p_O.y.abs() - 0.05).abs() < 1e-12;
        assert!(on_x ^ on_y, "{k:?} on exactly one edge");
    }
    // Right edge point: normal -x. Top: -y. Left: +x.
    assert!(c
        .iter()
        .any(|k| k.edge == 1 && k.n_O == nalgebra::Vector2::new(-1.0, 0.0)));
    assert!(c
        .iter()
        .any(|k| k.edge == 3 && k.n_O == nalgebra::Vector2::new(1.0, 0.0)));
    // Starting on a corner: corner points are excluded.
    let c0 = planar_perimeter(&r, 6, 0.0, Some(0.05)).unwrap();
    assert_eq!(c0.iter().map(|k| k.index).collect::<Vec<_>>(), vec![2, 5]);
    assert!(planar_perimeter(&r, 41, 0.0, Some(0.0075)).is_err());
}

#[test]
fn area_weighted_density_on_box_faces_is_proportional_to_area() {
    let o = object(TriMeshData::cuboid(V3::new(1.0, 2.0, 3.0)));
    let n = 60_000;
    let pts = area_weighted_points(&o, n, 7, &SampleOptions::default());
    assert_eq!(pts.len(), n);
    // Faces by outward normal axis: areas yz = 6 (x2), xz = 3 (x2), xy = 2 (x2); total 22.
    let mut counts = [0usize; 3];
    for p in &pts {
        let a = p.n_O.iamax();
        counts[a] += 1;
        // The point is on the face its normal says.
        let h = [0.5, 1.0, 1.5][a];
        assert_relative_eq!(p.p_O[a] * p.n_O[a].signum(), h, epsilon = 1e-12);
    }
    for (a, area) in [12.0, 6.0, 4.0].into_iter().enumerate() {
        let pr = area / 22.0;
        let mean = n as f64 * pr;
        let sd = (n as f64 * pr * (1.0 - pr)).sqrt();
        assert!(
            (counts[a] as f64 - mean).abs() < 5.0 * sd,
            "axis {a}: {} vs {mean}",
            counts[a]
        );
    }
}

#[test]
fn density_on_unit_sphere_is_uniform_and_normals_outward() {
    let o = object(TriMeshData::uv_sphere(1.0, 48, 96));
    let n = 40_000;
    let pts = area_weighted_points(&o, n, 3, &SampleOptions::default());
    let mut oct = [0usize; 8];
    let mut bands = [0usize; 4]; // equal-area bands in z (Archimedes)
    for p in &pts {
        assert!(p.n_O.dot(&p.p_O) > 0.9, "outward normal");
        let i = (p.p_O.x > 0.0) as usize
            | ((p.p_O.y > 0.0) as usize) << 1
            | ((p.p_O.z > 0.0) as usize) << 2;
        oct[i] += 1;
        bands[(((p.p_O.z + 1.0) / 0.5).floor() as usize).min(3)] += 1;
    }
    for (counts, k) in [(&oct[..], 8.0), (&bands[..], 4.0)] {
        let pr = 1.0 / k;
        let mean = n as f64 * pr;
        let sd = (n as f64 * pr * (1.0 - pr)).sqrt();
        for &c in counts {
            assert!((c as f64 - mean).abs() < 5.0 * sd, "{counts:?}");
        }
    }
}

#[test]
fn spatial_samples_are_spread_deterministic_and_outward() {
    let o = object(TriMeshData::uv_sphere(0.05, 24, 48));
    let a = spatial_samples(&o, 100, 42, &SampleOptions::default());
    let b = spatial_samples(&o, 100, 42, &SampleOptions::default());
    let c = spatial_samples(&o, 100, 43, &SampleOptions::default());
    assert_eq!(a.len(), 100);
    assert_eq!(a, b);
    assert_ne!(a, c);
    for s in &a {
        assert!(s.n_O.dot(&s.p_O) > 0.0);
    }
    // Farthest-point selection: the closest pair is far apart compared with
    // random points (for 100 points on a sphere of r = 0.05, an even spread
    // has spacing ~ 0.05 * sqrt(4 pi / 100) ~ 0.018).
    let min_d = |v: &[geometry::SurfaceCandidate]| {
        let mut m = f64::INFINITY;
        for i in 0..v.len() {
            for j in i + 1..v.len() {
                m = m.min((v[i].p_O - v[j].p_O).norm());
            }
        }
        m
    };
    let random = area_weighted_points(&o, 100, 42, &SampleOptions::default());
    assert!(min_d(&a) > 0.01, "{}", min_d(&a));
    assert!(min_d(&a) > 3.0 * min_d(&random));
}

#[test]
fn inconsistent_winding_still_gives_outward_normals() {
    let mut m = TriMeshData::uv_sphere(1.0, 12, 24);
    for (i, t) in m.triangles.iter_mut().enumerate() {
        if i % 3 == 0 {
            t.swap(0, 1);
        }
    }
    let o = object(m);
    for s in spatial_samples(&o, 200, 1, &SampleOptions::default()) {
        assert!(s.n_O.dot(&s.p_O) > 0.9);
    }
}

#[test]
fn edge_exclusion_on_a_box() {
    let o = object(TriMeshData::cuboid(V3::new(0.1, 0.1, 0.1)));
    let opts = SampleOptions {
        exclude_edges: Some(EdgeExclusion {
            distance: 0.01,
            angle: 0.3,
        }),
        ..Default::default()
    };
    let s = spatial_samples(&o, 300, 5, &opts);
    assert_eq!(s.len(), 300);
    for c in &s {
        // Distance to the nearest box edge: second-largest |coordinate| gap.
        let mut g: Vec<f64> = c.p_O.iter().map(|v| 0.05 - v.abs()).collect();
        g.sort_by(|a, b| a.total_cmp(b));
        assert!(g[0] < 1e-12); // on a face
        assert!(g[1] >= 0.01 - 1e-12, "{:?} too close to an edge", c.p_O);
    }
    // The diagonal of a face is not sharp (coplanar triangles): points near it survive.
    let near_diag = s
        .iter()
        .filter(|c| (c.p_O.x.abs() - c.p_O.y.abs()).abs() < 0.005)
        .count();
    assert!(near_diag > 0);
}

#[test]
fn multi_piece_surface_rejects_internal_faces() {
    // Two overlapping cubes: faces of one inside the other are not surface.
    let mut m = TriMeshData::cuboid(V3::repeat(0.1));
    let mut b = TriMeshData::cuboid(V3::repeat(0.1));
    for p in &mut b.vertices {
        p.x += 0.05;
    }
    m.append(&b);
    let o = object(m);
    assert_eq!(o.pieces.len(), 2);
    for s in spatial_samples(&o, 200, 9, &SampleOptions::default()) {
        let inside_a = s.p_O.iter().all(|v| v.abs() < 0.05 - 1e-9);
        let q = s.p_O - V3::new(0.05, 0.0, 0.0);
        let inside_b = q.iter().all(|v| v.abs() < 0.05 - 1e-9);
        assert!(!inside_a && !inside_b, "{:?} is internal", s.p_O);
    }
}
