//! The real hands and objects of ../shared/data (SPEC §6). These tests FAIL
//! when the data is absent; set GRASPSYNTH_SKIP_SHARED_DATA=1 to skip them,
//! GRASPSYNTH_SHARED_DATA=<dir> to point elsewhere.

use geometry::mesh::P3;
use geometry::*;
use model::math::Iso3;
use std::path::PathBuf;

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
    let mug = load_object_urdf(
        &dir.join("objects/ycb/mug.urdf"),
        &UrdfObjectOptions::default(),
    )
    .unwrap();
    for urdf in [
        "hands/allegro_right/allegro_hand_right.urdf",
        "hands/barrett/bhand_model.urdf",
        "hands/robotiq_3f/robotiq_3f_gripper_visualization/cfg/robotiq-3f-gripper_articulated.urdf",
    ] {
        let hand = model::load_hand(&dir.join(urdf), &model::LoadOptions::default())
            .unwrap_or_else(|e| panic!("{e}"));
        let shapes = HandShapes::new(&hand).unwrap_or_else(|e| panic!("{urdf}: {e}"));
        assert!(!shapes.shapes.is_empty());
        let mut data = model::HandData::new(&hand);
        let mut scratch = CheckScratch::new(&shapes);
        let q = hand.q_mid();
        model::forward_kinematics(&hand, &mut data, &q);
        let tips = vec![None; hand.fingers.len()];
        let tol = CheckTolerances::default();
        // Mug 1 m away: nothing.
        let far = Iso3::translation(1.0, 0.0, 0.0);
        let r = shapes.check(
            &hand,
            &data,
            &Iso3::identity(),
            &mug,
            &far,
            &tips,
            &tol,
            &mut scratch,
        );
        assert_eq!(r.map(|c| c.len()), Ok(0), "{urdf}");
        // Mug on the palm origin: the palm intersects it (or a finger does).
        let on = Iso3::identity();
        let r = shapes.check(
            &hand,
            &data,
            &Iso3::identity(),
            &mug,
            &on,
            &tips,
            &tol,
            &mut scratch,
        );
        assert!(r.is_err(), "{urdf}: mug at the palm origin not detected");
    }
}
