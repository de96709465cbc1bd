//! `graspsynth describe` (issue 11): the printed description loads as it is
//! for the project's hand and every third-party hand, its tip estimate
//! matches geometry known in closed form, `render HAND.urdf` draws the tip
//! balls, and `inspect` warns about implausible data.

use common::root;
use model::{HandDesc, LoadOptions, PackagePaths};
use std::path::Path;

mod common;

/// Describe `urdf`, parse the text back and load the hand with it.
fn describe_and_load(urdf: &Path) -> (String, model::Hand) {
    let text = graspsynth::describe::describe(urdf, &[]).unwrap();
    let desc = HandDesc::from_toml_str(&text, Path::new("<describe output>"))
        .unwrap_or_else(|e| panic!("{}: {e}\n{text}", urdf.display()));
    let hand = model::load_hand(
        urdf,
        &LoadOptions {
            description: Some(desc),
            packages: PackagePaths::default(),
            no_auto_description: true,
        },
    )
    .unwrap_or_else(|e| panic!("{}: {e}\n{text}", urdf.display()));
    (text, hand)
}

#[test]
fn describe_tri_finger_finds_the_tip_spheres() {
    let (text, hand) = describe_and_load(&root().join("robots/tri_finger.urdf"));
    assert_eq!(hand.fingers.len(), 3, "{text}");
    assert_eq!(hand.links[0].name, "palm");
    for f in &hand.fingers {
        // The tip body is the distal capsule and the 0.01 m tip sphere at the
        // tip link origin (robots/tri_finger.py): the distal extreme is the
        // sphere's, one radius back is its centre.
        assert!(
            f.p_LT.norm() < 1e-4,
            "{}: tip point {:?}\n{text}",
            f.name,
            f.p_LT
        );
        assert!(
            (f.tip_radius - 0.01).abs() < 1e-4,
            "{}: radius {}",
            f.name,
            f.tip_radius
        );
        assert_eq!(f.q_range.len(), 3);
    }
    assert!(text.contains("# Fixed joints"), "{text}");
    assert!(text.contains("axis = ["), "{text}");
    // The bare hand scene: collision shapes and one tip ball per finger.
    let (obj, mtl) = graspsynth::render::render_hand_scene(&hand, &hand.q_mid(), "h.mtl").unwrap();
    for f in &hand.fingers {
        assert!(obj.contains(&format!("o tip_{}", f.name)), "{}", f.name);
    }
    assert!(obj.contains("o palm_palm_0") && mtl.contains("newmtl tip"));
}

#[test]
fn describe_output_loads_for_every_third_party_hand() {
    let Some(data) = model::testutil::shared_data() else {
        return;
    };
    for (urdf, fingers) in [
        ("hands/allegro_right/allegro_hand_right.urdf", 4),
        ("hands/barrett/bhand_model.urdf", 3),
        (
            "hands/robotiq_3f/robotiq_3f_gripper_visualization/cfg/robotiq-3f-gripper_articulated.urdf",
            3,
        ),
    ] {
        let (text, hand) = describe_and_load(&data.join(urdf));
        assert_eq!(hand.fingers.len(), fingers, "{urdf}\n{text}");
        for f in &hand.fingers {
            assert!(
                f.tip_radius > 0.0 && f.tip_radius < 0.05,
                "{urdf} {}: radius {}",
                f.name,
                f.tip_radius
            );
        }
        if urdf.contains("allegro") {
            // robots/allegro_right_three_finger.toml, written by hand from
            // the 0.012 m hemisphere of meshes/collision/link_tip.obj.
            for f in &hand.fingers {
                assert!(
                    (f.p_LT - model::math::Vec3::new(0.0, 0.0, -0.012)).norm() < 2e-4,
                    "{}: {:?}",
                    f.name,
                    f.p_LT
                );
                assert!((f.tip_radius - 0.012).abs() < 2e-4, "{}", f.tip_radius);
            }
        }
        eprintln!("{urdf}:\n{text}");
    }
}

#[test]
fn inspect_warns_about_placeholder_limits_far_com_and_q_outside_limits() {
    let urdf = r#"<robot name="w">
  <link name="palm"><collision><geometry><box size="0.02 0.02 0.02"/></geometry></collision></link>
  <link name="a"><inertial><origin xyz="0 0 0.5"/><mass value="0.1"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
    <collision><origin xyz="0 0 0.02"/><geometry><box size="0.01 0.01 0.04"/></geometry></collision></link>
  <link name="b"><inertial><origin xyz="0 0 0.01"/><mass value="0.1"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
    <collision><origin xyz="0 0 0.01"/><geometry><box size="0.01 0.01 0.02"/></geometry></collision></link>
  <joint name="j1" type="revolute"><parent link="palm"/><child link="a"/><axis xyz="0 1 0"/><limit lower="0" upper="3.14159" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="a"/><child link="b"/><origin xyz="0 0 0.04"/><axis xyz="0 1 0"/><limit lower="0" upper="3.14159" effort="1" velocity="1"/></joint>
</robot>"#;
    let hand = model::hand_from_urdf_str(
        urdf,
        Path::new("<w.urdf>"),
        &HandDesc::default(),
        &PackagePaths::default(),
    )
    .unwrap();
    let w = graspsynth::inspect::data_warnings(&hand);
    assert_eq!(w.len(), 2, "{w:?}");
    assert!(
        w[0].contains("link 'a'") && w[0].contains("outside"),
        "{w:?}"
    );
    assert!(w[1].contains("(0..pi)"), "{w:?}");
    let q = graspsynth::inspect::q_warnings(&hand, &[0.5, 3.5]);
    assert_eq!(q.len(), 1);
    assert!(q[0].contains("'j2' = 3.5"), "{q:?}");
    let r = graspsynth::inspect(&hand, &[-0.1, 0.2], model::math::Vec3::zeros()).unwrap();
    assert!(
        r.warnings.iter().any(|w| w.contains("'j1' = -0.1")),
        "{:?}",
        r.warnings
    );
    // The project's hands have none of these.
    let tri = model::load_hand(
        &root().join("robots/tri_finger.urdf"),
        &LoadOptions::default(),
    )
    .unwrap();
    assert!(graspsynth::inspect::data_warnings(&tri).is_empty());
}
