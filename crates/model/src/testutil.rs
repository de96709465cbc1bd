//! Helpers for tests across the workspace (hidden from the docs).

use std::path::{Path, PathBuf};

/// The distinct solutions of the damped-least-squares IK of finger `f`'s
/// tip to `target` (palm frame, m) from every seed of `seeds`, the other
/// fingers at mid-range, default options, solutions distinct by 1e-3 rad
/// (no reachability proof skips a seed).
pub fn ik_solutions(
    hand: &crate::Hand,
    f: usize,
    target: &crate::math::Vec3,
    seeds: &[Vec<f64>],
) -> Vec<Vec<f64>> {
    let mut d = crate::HandData::new(hand);
    let mut q = hand.q_mid();
    crate::forward_kinematics(hand, &mut d, &q);
    let opts = crate::ik::DlsOptions::default();
    crate::ik::dls_solutions_or_unreachable(
        hand,
        &mut d,
        f,
        target,
        &mut q,
        seeds,
        1e-3,
        &opts,
        || false,
    )
    .solutions
}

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
pub const TEST_HAND_URDF: &str = include_str!("testdata/test_hand.urdf");

/// Hand description for [`TEST_HAND_URDF`].
pub const TEST_HAND_TOML: &str = include_str!("testdata/test_hand.toml");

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

/// The third-party Allegro right hand in the data folder `dir` (see
/// [`shared_data`]): with the project's description `robots/allegro_right.toml`
/// (finger names, tips, palm group) when `described`, else with the loader's
/// defaults. Panics with the loader's error (a test helper).
pub fn allegro_right(dir: &Path, described: bool) -> crate::Hand {
    let description = described.then(|| {
        crate::HandDesc::from_file(&workspace_root().join("robots/allegro_right.toml")).unwrap()
    });
    crate::load_hand(
        &dir.join("hands/allegro_right/allegro_hand_right.urdf"),
        &crate::LoadOptions {
            description,
            ..Default::default()
        },
    )
    .unwrap()
}

/// Deterministic pseudo-random numbers in [0, 1) for tests (a 64-bit LCG,
/// Knuth's MMIX constants; the top 53 bits of the state).
pub struct Lcg(pub u64);

impl Lcg {
    /// The next number in [0, 1).
    #[allow(clippy::should_implement_trait)]
    pub fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}
