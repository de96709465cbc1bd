//! Loading real third-party hands and rejecting bad input.

use model::testutil::{shared_data, TEST_HAND_URDF};
use model::{hand_from_urdf_str, load_hand, GeometryDesc, HandDesc, LoadOptions, PackagePaths};
use std::path::{Path, PathBuf};

fn load(p: &Path) -> model::Hand {
    load_hand(p, &LoadOptions::default()).unwrap_or_else(|e| panic!("{e}"))
}

/// The hand `urdf` of the shared data folder (and that folder), checked to
/// have `fingers` fingers and `nq` coordinates; None without the data.
fn shared_hand(urdf: &str, fingers: usize, nq: usize) -> Option<(PathBuf, model::Hand)> {
    let data = shared_data()?;
    let hand = load(&data.join(urdf));
    assert_eq!(hand.fingers.len(), fingers, "{urdf}");
    assert_eq!(hand.nq(), nq, "{urdf}");
    Some((data, hand))
}

/// The Robotiq 3-finger gripper's URDF in the shared data folder.
const ROBOTIQ: &str =
    "hands/robotiq_3f/robotiq_3f_gripper_visualization/cfg/robotiq-3f-gripper_articulated.urdf";

#[test]
fn allegro_loads_four_fingers_sixteen_joints() {
    let Some((_, hand)) = shared_hand("hands/allegro_right/allegro_hand_right.urdf", 4, 16) else {
        return;
    };
    let mut tips: Vec<&str> = hand
        .fingers
        .iter()
        .map(|f| hand.links[f.tip_link].name.as_str())
        .collect();
    tips.sort();
    assert_eq!(
        tips,
        [
            "link_11.0_tip",
            "link_15.0_tip",
            "link_3.0_tip",
            "link_7.0_tip"
        ]
    );
    for f in &hand.fingers {
        assert_eq!(f.q_range.len(), 4);
    }
    // Fingertip collision OBJ resolved to an existing file.
    let meshes: Vec<&PathBuf> = hand
        .links
        .iter()
        .flat_map(|l| &l.collisions)
        .filter_map(|c| match &c.geometry {
            GeometryDesc::Mesh { path, .. } => Some(path),
            _ => None,
        })
        .collect();
    assert!(!meshes.is_empty());
    assert!(meshes.iter().all(|p| p.is_file()));
}

#[test]
fn barrett_loads_three_fingers_eight_joints() {
    let Some((_, hand)) = shared_hand("hands/barrett/bhand_model.urdf", 3, 8) else {
        return;
    };
    let mut sizes: Vec<usize> = hand.fingers.iter().map(|f| f.q_range.len()).collect();
    sizes.sort();
    assert_eq!(sizes, [2, 3, 3]);
}

#[test]
fn robotiq_loads_with_package_uris_and_missing_visuals() {
    let Some((data, hand)) = shared_hand(ROBOTIQ, 3, 11) else {
        return;
    };
    assert!(hand
        .warnings
        .iter()
        .any(|w| w.contains("visual meshes not found")));
    // The palm has no inertial (massless; irrelevant for the fixed base, so not warned about).
    assert!(!hand.links[0].has_inertial);
    let pkg_root = data.join("hands/robotiq_3f/robotiq_3f_gripper_visualization");
    for l in &hand.links {
        for c in &l.collisions {
            if let GeometryDesc::Mesh { path, uri, .. } = &c.geometry {
                assert!(uri.starts_with("package://"));
                assert!(path.starts_with(&pkg_root), "{}", path.display());
                assert!(path.is_file());
            }
        }
    }
}

#[test]
fn package_path_option_finds_packages_elsewhere() {
    let Some(data) = shared_data() else { return };
    let src = data.join(ROBOTIQ);
    let text = std::fs::read_to_string(&src).unwrap();
    let dir = std::env::temp_dir().join(format!("gs_pkgpath_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let moved = dir.join("robotiq.urdf");
    std::fs::write(&moved, &text).unwrap();
    // Without the package path: an error naming the file, a link and the URI.
    let err = load_hand(&moved, &LoadOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("robotiq.urdf") && err.contains("package://robotiq_3f_gripper_visualization"),
        "{err}"
    );
    let opts = LoadOptions {
        packages: PackagePaths::default().with_dirs(&[data.join("hands")]),
        ..Default::default()
    };
    let hand = load_hand(&moved, &opts).unwrap();
    assert_eq!(hand.nq(), 11);
    std::fs::remove_dir_all(&dir).ok();
}

fn err_of(urdf: &str) -> String {
    hand_from_urdf_str(
        urdf,
        Path::new("bad_hand.urdf"),
        &HandDesc::default(),
        &PackagePaths::default(),
    )
    .unwrap_err()
    .to_string()
}

#[test]
fn malformed_xml_is_an_error_naming_the_file() {
    let e = err_of("<robot name='x'><link name='a'></robot>");
    assert!(
        e.contains("bad_hand.urdf") && e.contains("malformed"),
        "{e}"
    );
}

#[test]
fn joint_naming_missing_link() {
    let e = err_of(
        r#"<robot name="x"><link name="a"/><link name="b"/>
        <joint name="j" type="revolute"><parent link="a"/><child link="c"/><axis xyz="0 0 1"/>
        <limit lower="0" upper="1" effort="1" velocity="1"/></joint></robot>"#,
    );
    assert!(
        e.contains("bad_hand.urdf") && e.contains("'j'") && e.contains("child link 'c'"),
        "{e}"
    );
}

#[test]
fn kinematic_loops_are_errors() {
    // A link with two parents.
    let e = err_of(
        r#"<robot name="x"><link name="a"/><link name="b"/><link name="c"/>
        <joint name="j1" type="fixed"><parent link="a"/><child link="b"/></joint>
        <joint name="j2" type="fixed"><parent link="a"/><child link="c"/></joint>
        <joint name="j3" type="fixed"><parent link="b"/><child link="c"/></joint></robot>"#,
    );
    assert!(
        e.contains("kinematic loop") && e.contains("'c'") && e.contains("j3"),
        "{e}"
    );
    // A cycle.
    let e = err_of(
        r#"<robot name="x"><link name="r"/><link name="a"/><link name="b"/>
        <joint name="j1" type="fixed"><parent link="a"/><child link="b"/></joint>
        <joint name="j2" type="fixed"><parent link="b"/><child link="a"/></joint></robot>"#,
    );
    assert!(e.contains("kinematic loop") && e.contains("cycle"), "{e}");
}

fn with_mass(mass: &str) -> String {
    TEST_HAND_URDF.replacen(
        r#"<mass value="0.05"/>"#,
        &format!(r#"<mass value="{mass}"/>"#),
        1,
    )
}

#[test]
fn nan_and_negative_masses_are_errors() {
    for m in ["NaN", "-0.1"] {
        let e = err_of(&with_mass(m));
        assert!(
            e.contains("bad_hand.urdf") && e.contains("link 'a1'") && e.contains("mass"),
            "{m}: {e}"
        );
    }
}

#[test]
fn non_psd_inertia_is_an_error() {
    let u = TEST_HAND_URDF.replacen(r#"ixx="2e-6" ixy="1e-7""#, r#"ixx="-2e-6" ixy="1e-7""#, 1);
    let e = err_of(&u);
    assert!(e.contains("link 'a1'") && e.contains("inertia"), "{e}");
}

#[test]
fn missing_collision_mesh_is_an_error_missing_visual_a_warning() {
    let u = r#"<robot name="x"><link name="palm"/>
      <link name="l1"><collision><geometry><mesh filename="meshes/nothere.stl"/></geometry></collision></link>
      <joint name="j" type="revolute"><parent link="palm"/><child link="l1"/><axis xyz="0 0 1"/>
      <limit lower="0" upper="1" effort="1" velocity="1"/></joint></robot>"#;
    let e = err_of(u);
    assert!(
        e.contains("bad_hand.urdf") && e.contains("link 'l1'") && e.contains("meshes/nothere.stl"),
        "{e}"
    );
    let v = u.replace("collision>", "visual>");
    let hand = hand_from_urdf_str(
        &v,
        Path::new("ok.urdf"),
        &HandDesc::default(),
        &PackagePaths::default(),
    )
    .unwrap();
    assert!(hand.warnings.iter().any(|w| w.contains("nothere.stl")));
}

#[test]
fn description_errors_name_the_element() {
    let d = HandDesc::from_toml_str(
        "[[finger]]\nname='a'\ntip_link='nope'\n",
        Path::new("hand.toml"),
    )
    .unwrap();
    let e = hand_from_urdf_str(
        TEST_HAND_URDF,
        Path::new("h.urdf"),
        &d,
        &PackagePaths::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("hand.toml") && e.contains("finger 'a'.tip_link") && e.contains("nope"),
        "{e}"
    );
    let e = HandDesc::from_toml_str(
        "[[finger]]\nname='a'\ntip_lnk='x'\n",
        Path::new("hand.toml"),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("hand.toml") && e.contains("tip_lnk"), "{e}");
}

#[test]
fn default_fingers_are_leaf_chains_with_moving_joints() {
    let hand = hand_from_urdf_str(
        TEST_HAND_URDF,
        Path::new("h.urdf"),
        &HandDesc::default(),
        &PackagePaths::default(),
    )
    .unwrap();
    let names: Vec<&str> = hand.fingers.iter().map(|f| f.name.as_str()).collect();
    // Leaves: a_tip, b3, wrist_cam (the camera tilt is a moving joint too).
    assert_eq!(names, ["a_tip", "b3", "wrist_cam"]);
}
