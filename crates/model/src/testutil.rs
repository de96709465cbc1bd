//! Helpers for tests across the workspace (hidden from the docs).

use std::path::PathBuf;

/// The workspace root (two levels above this crate).
pub fn workspace_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The third-party data folder (`../shared/data` next to the workspace, or
/// `GRASPSYNTH_SHARED_DATA`). Returns `None` when the tests that need it are
/// turned off with `GRASPSYNTH_SKIP_SHARED_DATA=1`; PANICS with a clear
/// message when it is missing otherwise, so CI cannot pass silently.
pub fn shared_data() -> Option<PathBuf> {
    if std::env::var("GRASPSYNTH_SKIP_SHARED_DATA").as_deref() == Ok("1") {
        eprintln!("GRASPSYNTH_SKIP_SHARED_DATA=1: skipping a test that needs ../shared/data");
        return None;
    }
    let dir = std::env::var_os("GRASPSYNTH_SHARED_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| workspace_root().join("../shared/data"));
    assert!(
        dir.join("hands").is_dir(),
        "third-party test data not found at {} (set GRASPSYNTH_SHARED_DATA to its location, \
         or GRASPSYNTH_SKIP_SHARED_DATA=1 to skip these tests)",
        dir.display()
    );
    Some(dir)
}

/// A 3D test hand exercising every joint type: two fingers, one with a
/// prismatic joint and a mimic joint, fixed joints with rotations, a locked
/// joint off the fingers, and off-axis inertials.
pub const TEST_HAND_URDF: &str = r#"<?xml version="1.0"?>
<robot name="test_hand">
  <link name="palm">
    <inertial><origin xyz="0 0 0.01"/><mass value="0.3"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
    <collision><geometry><box size="0.08 0.08 0.02"/></geometry></collision>
  </link>
  <link name="mount"/>
  <link name="a1">
    <inertial><origin xyz="0.02 0.001 0" rpy="0.1 0.2 0.3"/><mass value="0.05"/>
      <inertia ixx="2e-6" ixy="1e-7" ixz="0" iyy="8e-6" iyz="0" izz="9e-6"/></inertial>
    <collision><origin xyz="0.02 0 0" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.008" length="0.04"/></geometry></collision>
  </link>
  <link name="a2">
    <inertial><origin xyz="0.015 0 0"/><mass value="0.04"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="5e-6" iyz="0" izz="5e-6"/></inertial>
    <collision><geometry><sphere radius="0.01"/></geometry></collision>
  </link>
  <link name="a3">
    <inertial><origin xyz="0.01 0 0.002"/><mass value="0.03"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="3e-6" iyz="0" izz="3e-6"/></inertial>
  </link>
  <link name="a_tip"/>
  <link name="b1">
    <inertial><origin xyz="0 0 0.01"/><mass value="0.02"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial>
  </link>
  <link name="b2">
    <inertial><origin xyz="0.02 0 0"/><mass value="0.05"/>
      <inertia ixx="2e-6" ixy="0" ixz="1e-7" iyy="7e-6" iyz="0" izz="7e-6"/></inertial>
    <collision><origin xyz="0.02 0 0" rpy="0 1.5707963 0"/><geometry><capsule radius="0.007" length="0.03"/></geometry></collision>
  </link>
  <link name="b3">
    <inertial><origin xyz="0.012 0 0"/><mass value="0.03"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="4e-6" iyz="0" izz="4e-6"/></inertial>
  </link>
  <link name="wrist_cam">
    <inertial><origin xyz="0 0 0"/><mass value="0.01"/>
      <inertia ixx="1e-7" ixy="0" ixz="0" iyy="1e-7" iyz="0" izz="1e-7"/></inertial>
  </link>
  <joint name="palm_mount" type="fixed">
    <parent link="palm"/><child link="mount"/>
    <origin xyz="0.03 0.01 0.01" rpy="0.2 -0.1 0.4"/>
  </joint>
  <joint name="a_j1" type="revolute">
    <parent link="mount"/><child link="a1"/>
    <origin xyz="0 0 0.01" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/>
  </joint>
  <joint name="a_j2" type="revolute">
    <parent link="a1"/><child link="a2"/>
    <origin xyz="0.04 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-0.5" upper="1.5" effort="1" velocity="1"/>
  </joint>
  <joint name="a_j3" type="revolute">
    <parent link="a2"/><child link="a3"/>
    <origin xyz="0.03 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-0.5" upper="1.5" effort="1" velocity="1"/>
    <mimic joint="a_j2" multiplier="0.7" offset="0.1"/>
  </joint>
  <joint name="a_tipj" type="fixed">
    <parent link="a3"/><child link="a_tip"/>
    <origin xyz="0.02 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="b_slide" type="prismatic">
    <parent link="palm"/><child link="b1"/>
    <origin xyz="-0.03 0 0.01" rpy="0 0 0"/><axis xyz="0 0.6 0.8"/>
    <limit lower="0" upper="0.02" effort="10" velocity="1"/>
  </joint>
  <joint name="b_j2" type="continuous">
    <parent link="b1"/><child link="b2"/>
    <origin xyz="0 0 0.02" rpy="0 0 3.14159"/><axis xyz="1 1 0"/>
  </joint>
  <joint name="b_j3" type="revolute">
    <parent link="b2"/><child link="b3"/>
    <origin xyz="0.04 0 0" rpy="0.3 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" effort="1" velocity="1"/>
  </joint>
  <joint name="cam_tilt" type="revolute">
    <parent link="palm"/><child link="wrist_cam"/>
    <origin xyz="0 -0.03 0.02"/><axis xyz="1 0 0"/>
    <limit lower="0.2" upper="0.5" effort="1" velocity="1"/>
  </joint>
</robot>
"#;

/// Hand description for [`TEST_HAND_URDF`].
pub const TEST_HAND_TOML: &str = r#"
palm = "palm"
[[finger]]
name = "a"
tip_link = "a_tip"
tip_radius = 0.005
[[finger]]
name = "b"
tip_link = "b3"
tip_point = [0.025, 0.0, 0.0]
"#;

/// Load [`TEST_HAND_URDF`] with its description.
pub fn test_hand() -> crate::Hand {
    let p = std::path::Path::new("test_hand.urdf");
    let d = crate::HandDesc::from_toml_str(TEST_HAND_TOML, std::path::Path::new("test_hand.toml"))
        .expect("test description parses");
    crate::hand_from_urdf_str(TEST_HAND_URDF, p, &d, &crate::PackagePaths::default())
        .expect("test hand loads")
}

/// Load the shipped R1 hand (robots/planar_two_finger.urdf).
pub fn r1_hand() -> crate::Hand {
    crate::load_hand(
        &workspace_root().join("robots/planar_two_finger.urdf"),
        &crate::LoadOptions::default(),
    )
    .expect("R1 hand loads")
}

/// `n` deterministic configurations spread inside the joint limits (clipped
/// to +-3 rad for unlimited joints): coordinate `i` of configuration `k` is
/// at the fraction `frac((k * step[0] + i * step[1] + step[2]) * ratio)` of
/// its range. Tests of different invariants use different `step`/`ratio` so
/// they do not all see the same configurations.
pub fn spread_configs(hand: &crate::Hand, n: usize, step: [usize; 3], ratio: f64) -> Vec<Vec<f64>> {
    (0..n)
        .map(|k| {
            (0..hand.nq())
                .map(|i| {
                    let (lo, hi) = (hand.q_lower[i].max(-3.0), hand.q_upper[i].min(3.0));
                    let s = ((k * step[0] + i * step[1] + step[2]) as f64 * ratio).fract();
                    lo + s * (hi - lo)
                })
                .collect()
        })
        .collect()
}
