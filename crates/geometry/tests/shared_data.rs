//! The real hands and objects of ../shared/data (SPEC §6). These tests FAIL
//! when the data is absent; set GRASPSYNTH_SKIP_SHARED_DATA=1 to skip them,
//! GRASPSYNTH_SHARED_DATA=<dir> to point elsewhere.

use geometry::mesh::{P3, V3};
use geometry::*;
use model::math::Iso3;
use std::path::PathBuf;

mod common;
use common::{ycb, MidHand};

fn shared_data() -> Option<PathBuf> {
    if std::env::var("GRASPSYNTH_SKIP_SHARED_DATA").as_deref() == Ok("1") {
        eprintln!("GRASPSYNTH_SKIP_SHARED_DATA=1: skipping shared-data test");
        return None;
    }
    let dir = std::env::var_os("GRASPSYNTH_SHARED_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data"))
        });
    assert!(
        dir.join("objects/ycb").is_dir() && dir.join("hands/allegro_right").is_dir(),
        "shared test data not found at {} (set GRASPSYNTH_SHARED_DATA to its location, \
         or GRASPSYNTH_SKIP_SHARED_DATA=1 to skip these tests)",
        dir.display()
    );
    Some(dir)
}

const YCB: [(&str, f64); 6] = [
    ("cracker_box", 0.411),
    ("tomato_soup_can", 0.349),
    ("banana", 0.066),
    ("mug", 0.118),
    ("bowl", 0.147),
    ("rubiks_cube", 0.094),
];

#[test]
fn ycb_objects_load_split_weigh_and_sample() {
    let Some(dir) = shared_data() else { return };
    for (name, mass) in YCB {
        let path = dir.join(format!("objects/ycb/{name}.urdf"));
        let o = load_object_urdf(&path, &UrdfObjectOptions::default())
            .unwrap_or_else(|e| panic!("{e}"));
        assert!(o.pieces.len() > 1, "{name}: {} pieces", o.pieces.len());
        assert!(
            o.convex_pieces() * 10 >= o.pieces.len() * 8,
            "{name}: {} of {} convex",
            o.convex_pieces(),
            o.pieces.len()
        );
        assert!(o.pieces.iter().all(|p| p.closed), "{name}: open piece");
        assert_eq!(o.mass.mass, mass);
        // The URDF origin offset centres the meshes: COM within 1 cm of O.
        assert!(o.mass.p_OC.norm() < 0.01, "{name}: com {:?}", o.mass.p_OC);
        let ev = o.mass.I_C.symmetric_eigenvalues();
        assert!(
            ev.min() > 0.0 && ev.max() < 0.01,
            "{name}: inertia eigenvalues {ev:?}"
        );
        let s = spatial_samples(&o, 100, 1, &SampleOptions::default());
        assert_eq!(s.len(), 100, "{name}");
        // Outward: just inside along -n is inside a piece, just outside along +n is not.
        let eps = 1e-5;
        let mut good = 0;
        let (mut thin, mut covered) = (0, 0);
        for c in &s {
            let inside = |p: P3| {
                o.pieces
                    .iter()
                    .any(|pc| pc.shape.contains_point(&Iso3::identity(), &p))
            };
            let a = inside(P3::from(c.p_O - c.n_O * eps));
            let b = !inside(P3::from(c.p_O + c.n_O * eps));
            thin += !a as usize;
            covered += !b as usize;
            if a && b {
                good += 1;
            }
        }
        eprintln!("{name}: {good} good, {thin} not inside behind, {covered} covered in front");
        assert!(
            good >= 95,
            "{name}: only {good}/100 samples have outward normals"
        );
        // The visual surface (16k triangles) can be sampled too.
        let v = load_object_urdf(
            &path,
            &UrdfObjectOptions {
                surface: SurfaceSource::Visual,
                ..Default::default()
            },
        )
        .unwrap();
        assert!(v.surface.mesh.triangles.len() > 16_000);
        assert_eq!(
            spatial_samples(&v, 50, 2, &SampleOptions::default()).len(),
            50
        );
    }
}

#[test]
fn hands_build_shapes_and_check_against_the_mug() {
    let Some(dir) = shared_data() else { return };
    let mug = ycb(&dir, "mug");
    for urdf in [
        "hands/allegro_right/allegro_hand_right.urdf",
        "hands/barrett/bhand_model.urdf",
        "hands/robotiq_3f/robotiq_3f_gripper_visualization/cfg/robotiq-3f-gripper_articulated.urdf",
    ] {
        let hand = model::load_hand(&dir.join(urdf), &model::LoadOptions::default())
            .unwrap_or_else(|e| panic!("{e}"));
        let mut m = MidHand::new(&hand).unwrap_or_else(|e| panic!("{urdf}: {e}"));
        assert!(!m.shapes.shapes.is_empty());
        // Mug 1 m away: nothing.
        let far = Iso3::translation(1.0, 0.0, 0.0);
        assert_eq!(m.check(&hand, &mug, &far), Ok(0), "{urdf}");
        // Mug on the palm origin: the palm intersects it (or a finger does).
        let r = m.check(&hand, &mug, &Iso3::identity());
        assert!(r.is_err(), "{urdf}: mug at the palm origin not detected");
    }
}

/// Points on the surface of a link collision shape, in its shape frame: a
/// 12 x 12 barycentric grid on each face of a box, a 3 x 3 grid on each
/// triangle of a convex hull (the Allegro tip hull has 701 vertices).
fn shape_surface_points(s: &parry3d_f64::shape::SharedShape) -> Vec<P3> {
    use parry3d_f64::shape::TypedShape;
    let ((verts, tris), k) = match s.as_typed_shape() {
        TypedShape::Cuboid(c) => (c.to_trimesh(), 12),
        TypedShape::ConvexPolyhedron(c) => (c.to_trimesh(), 3),
        _ => panic!("unexpected shape {:?}", s.shape_type()),
    };
    let mut out = Vec::new();
    for t in &tris {
        let [a, b, c] = t.map(|i| verts[i as usize].coords);
        for i in 0..=k {
            for j in 0..=k - i {
                let (u, v) = (i as f64 / k as f64, j as f64 / k as f64);
                out.push(P3::from(a + (b - a) * u + (c - a) * v));
            }
        }
    }
    out
}

/// Issue 11's banana report: "the Allegro middle distal link enters 1.3 mm
/// with no link contact reported". Reconstructed on the YCB banana: the
/// middle finger's tip ball touches a sampled banana point (the banana is
/// placed so, over contact directions on the ball and turns about the
/// normal), and the banana enters the finger's distal phalanx (link_7.0's
/// box and link_7.0_tip's mesh, one rigid body: a fixed joint) by
/// 1.2-1.45 mm at a point outside the tip ball grown by the tolerance but
/// within the 5 mm tip zone of the rule before issue 11 (which let it
/// through). The depth is measured here independently of the check: points
/// on the body's collision shapes against the banana's signed distance
/// (point projection on each piece); parry's contact query (the check's
/// measure) must agree with it to 0.1 mm. Every other link is farther than
/// the tolerance from the banana (no link contact anywhere). The check must prune it
/// (finger/object on the middle finger's tip body) and accept the same
/// finger and contact point with the banana turned about the ball centre
/// until the link no longer overlaps.
#[test]
#[allow(non_snake_case)]
fn banana_middle_distal_link_entering_beside_the_tip_ball_is_interference() {
    use model::math::Rot3;
    use nalgebra::{Translation3, Unit};
    let Some(dir) = shared_data() else { return };
    let hand = model::testutil::allegro_right(&dir, true);
    let banana = ycb(&dir, "banana");
    let shapes = HandShapes::new(&hand).unwrap();
    let tol = CheckTolerances::default(); // contact 1 mm
    let f = hand
        .fingers
        .iter()
        .position(|f| f.name == "middle")
        .unwrap();
    let finger = &hand.fingers[f];
    let r = finger.tip_radius;
    let distal = hand
        .links
        .iter()
        .position(|l| l.name == "link_7.0")
        .unwrap();
    let tip_body = shapes.body[finger.tip_link];
    assert_eq!(
        shapes.body[distal], tip_body,
        "link_7.0 is fixed to the tip link"
    );
    let in_tip_body = |k: usize| shapes.body[shapes.shapes[k].link] == tip_body;
    let tip_points: Vec<(usize, Vec<P3>)> = (0..shapes.shapes.len())
        .filter(|&k| in_tip_body(k))
        .map(|k| (k, shape_surface_points(&shapes.shapes[k].shape)))
        .collect();
    // The hand: middle finger nearly straight, the others mid-range; palm at W.
    let mut q = hand.q_mid();
    for (name, v) in [
        ("joint_4.0", 0.0),
        ("joint_5.0", 0.1),
        ("joint_6.0", 0.1),
        ("joint_7.0", 0.1),
    ] {
        q[hand.q_index(name).unwrap()] = v;
    }
    let mut data = model::HandData::new(&hand);
    model::forward_kinematics(&hand, &mut data, &q);
    let X_WP = Iso3::identity();
    let X_WT = data.X_PL[finger.tip_link];
    let c = X_WT * P3::from(finger.p_LT);
    // Deepest sampled point of the tip body outside the tip ball:
    // (depth m, link, distance from the ball centre m).
    let tip_overlap = |X_WO: &Iso3| {
        let mut best = (f64::NEG_INFINITY, usize::MAX, 0.0);
        for (k, pts) in &tip_points {
            let s = &shapes.shapes[*k];
            let X_WS = data.X_PL[s.link] * s.X_LS;
            for p in pts {
                let x = X_WS * p;
                let dc = (x - c).norm();
                if dc <= r {
                    continue;
                }
                if let Some(sd) =
                    banana.signed_distance(&X_WO.inverse_transform_point(&x).coords, 0.01)
                {
                    if -sd.distance > best.0 {
                        best = (-sd.distance, s.link, dc);
                    }
                }
            }
        }
        best
    };
    // The tip ball touches (no part of the banana deeper than 0.05 mm in it).
    let ball_touches = |X_WO: &Iso3| {
        let sd = banana
            .signed_distance(&X_WO.inverse_transform_point(&c).coords, 1.0)
            .unwrap();
        sd.distance >= r - 5e-5
    };
    // Every shape off the tip body farther than the tolerance from the banana.
    let others_clear = |X_WO: &Iso3| {
        (0..shapes.shapes.len())
            .filter(|&k| !in_tip_body(k))
            .all(|k| {
                let s = &shapes.shapes[k];
                let X_OS = X_WO.inv_mul(&(X_WP * data.X_PL[s.link] * s.X_LS));
                banana.pieces.iter().all(|pc| {
                    parry3d_f64::query::distance(&X_OS, &*s.shape, &Iso3::identity(), &*pc.shape)
                        .unwrap()
                        > tol.contact
                })
            })
    };
    let mut scratch = CheckScratch::new(&shapes);
    let mut check = |X_WO: &Iso3, p_W: V3, n_W: V3| {
        let mut tips = vec![None; hand.fingers.len()];
        tips[f] = Some(TipContact { p_W, n_W });
        shapes
            .check(
                &hand,
                &data,
                &X_WP,
                &banana,
                X_WO,
                &tips,
                &tol,
                &mut scratch,
            )
            .map(|c| c.to_vec())
    };
    // Search: sampled banana points, contact directions 100 deg from the
    // finger axis (the pad side, where the distal link is near the surface),
    // eight azimuths, eight turns about the normal.
    let samples = spatial_samples(&banana, 40, 7, &SampleOptions::default());
    let alpha = 100f64.to_radians();
    let mut found = None;
    'search: for s in &samples {
        for bi in 0..8 {
            let beta = (45.0 * bi as f64).to_radians();
            let d_W = X_WT.rotation
                * V3::new(
                    alpha.sin() * beta.cos(),
                    alpha.sin() * beta.sin(),
                    alpha.cos(),
                );
            // The banana's outward normal at the contact is -d_W.
            let r0 = Rot3::rotation_between(&s.n_O, &-d_W).unwrap();
            for pi in 0..8 {
                let phi = (45.0 * pi as f64).to_radians();
                let rot = Rot3::from_axis_angle(&Unit::new_normalize(-d_W), phi) * r0;
                let p_W = c.coords + d_W * r;
                let X_WO = Iso3::from_parts(Translation3::from(p_W - rot * s.p_O), rot);
                if !ball_touches(&X_WO) {
                    continue;
                }
                let (depth, link, dc) = tip_overlap(&X_WO);
                if shapes.body[link] == tip_body
                    && (0.0012..=0.00145).contains(&depth)
                    && dc > r + tol.contact
                    && dc < r + 0.005
                    && others_clear(&X_WO)
                {
                    found = Some((X_WO, p_W, d_W, depth, dc, link));
                    break 'search;
                }
            }
        }
    }
    let (X_WO, p_W, d_W, depth, dc, link) = found.expect("a configuration of the issue's kind");
    // parry's depth of that link's shapes (the check's own measure), for comparison.
    let parry_depth = shapes.link_range[link]
        .clone()
        .flat_map(|k| {
            let s = &shapes.shapes[k];
            let X_OS = X_WO.inv_mul(&(X_WP * data.X_PL[s.link] * s.X_LS));
            banana.pieces.iter().filter_map(move |pc| {
                parry3d_f64::query::contact(&X_OS, &*s.shape, &Iso3::identity(), &*pc.shape, 0.0)
                    .unwrap()
                    .map(|c| -c.dist)
            })
        })
        .fold(0.0f64, f64::max);
    eprintln!(
        "{} enters the banana {:.3} mm (parry {:.3} mm) at {:.2} mm from the ball centre",
        hand.links[link].name,
        depth * 1e3,
        parry_depth * 1e3,
        dc * 1e3
    );
    assert!(
        (parry_depth - depth).abs() < 1e-4,
        "parry {parry_depth} m vs sampled {depth} m"
    );
    match check(&X_WO, p_W, -d_W) {
        Err(PruneReason::FingerObject { finger, link }) => {
            assert_eq!(finger, f);
            assert_eq!(shapes.body[link], tip_body, "{}", hand.links[link].name);
        }
        other => panic!("the distal link {depth} m deep was not pruned: {other:?}"),
    }
    // Back off: turn the banana about the ball centre (the ball keeps
    // touching the same banana point) until the tip body no longer
    // overlaps it at all.
    let t1 = Unit::new_normalize(d_W.cross(&(X_WT.rotation * V3::z())));
    let t2 = Unit::new_normalize(d_W.cross(&t1));
    let mut backed = None;
    'back: for step in 1..=15 {
        for axis in [t1, -t1, t2, -t2] {
            let turn = Rot3::from_axis_angle(&axis, (2.0 * step as f64).to_radians());
            let about_c = Iso3::from_parts(Translation3::from(c.coords - turn * c.coords), turn);
            let X_WO2 = about_c * X_WO;
            if ball_touches(&X_WO2) && tip_overlap(&X_WO2).0 < 0.0 && others_clear(&X_WO2) {
                backed = Some((X_WO2, about_c * P3::from(p_W), turn * d_W));
                break 'back;
            }
        }
    }
    let (X_WO2, p2, d2) = backed.expect("a non-penetrating touch within 30 deg");
    let contacts =
        check(&X_WO2, p2.coords, -d2).expect("the backed-off finger is a clean tip contact");
    assert!(contacts.iter().all(|k| k.finger != f), "{contacts:?}");
}
