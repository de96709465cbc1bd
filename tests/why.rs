//! "Why nothing survived" and the likely-mistake warnings on real tasks
//! (third-party hands and objects from ../shared/data).

mod common;

use clap::Parser;
use common::{root, tmpdir, variant};
use graspsynth::run::{load_spatial_setup, run_check_full, CheckOutput, RunArgs};
use std::path::Path;

fn have_shared_data() -> bool {
    if std::env::var("GRASPSYNTH_SKIP_SHARED_DATA").is_ok_and(|v| v == "1") {
        eprintln!("GRASPSYNTH_SKIP_SHARED_DATA=1: skipped");
        return false;
    }
    assert!(
        root()
            .join("../shared/data/hands/barrett/bhand_model.urdf")
            .is_file(),
        "../shared/data is missing (set GRASPSYNTH_SKIP_SHARED_DATA=1 to skip)"
    );
    true
}

/// `check` of `task` into `out`, on two threads.
fn check_in(task: &Path, out: &Path) -> CheckOutput {
    run_check_full(&RunArgs {
        task: task.to_path_buf(),
        out: Some(out.to_path_buf()),
        threads: Some(2),
        ..Default::default()
    })
    .unwrap()
}

/// The setup of a [`variant`] of a shipped task (the variant's file removed).
fn variant_setup(
    task: &str,
    edits: &[(&str, &str)],
    name: &str,
) -> candidates::spatial_setup::SpatialSetup {
    let t = variant(task, edits, name);
    let s = load_spatial_setup(&t).unwrap();
    std::fs::remove_file(&t).ok();
    s
}

#[test]
fn barrett_check_says_the_palm_poses_emptied_it_and_fail_empty_exits_3() {
    if !have_shared_data() {
        return;
    }
    let out = tmpdir("why_barrett");
    let task = root().join("tasks/why_empty_barrett_mug.toml");
    let c = check_in(&task, &out);
    assert_eq!(c.passing, 0);
    let why = c.why.expect("an explanation");
    assert!(why.contains("palm poses"), "{why}");
    assert!(why.contains("base.standoff"), "{why}");
    // pruned.csv lists the palm rejections, one per palm pose.
    let csv = std::fs::read_to_string(&c.path).unwrap();
    let palm_rows = csv.lines().filter(|l| l.starts_with("palm,")).count();
    let s = load_spatial_setup(&task).unwrap();
    assert_eq!(palm_rows, s.bases.len(), "{csv}");
    // --fail-empty: status 3 (ExitStatus), not an error message.
    let cli = graspsynth::Cli::parse_from([
        "graspsynth",
        "check",
        task.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--fail-empty",
    ]);
    let e = graspsynth::run(cli).unwrap_err();
    assert_eq!(
        e.downcast_ref::<graspsynth::ExitStatus>(),
        Some(&graspsynth::ExitStatus(graspsynth::EXIT_EMPTY))
    );
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn cracker_box_names_fingers_and_lists_per_finger_rejections() {
    if !have_shared_data() {
        return;
    }
    // Fewer contact points than the shipped example, to stay quick.
    let t = variant(
        "why_empty_allegro_cracker_box.toml",
        &[("count = 80", "count = 30")],
        "why_cb",
    );
    let out = tmpdir("why_cb");
    let c = check_in(&t, &out);
    let s = load_spatial_setup(&t).unwrap();
    std::fs::remove_file(&t).ok();
    // Finger names (not indices) in the generation lines.
    for f in &s.hand.fingers {
        assert!(
            c.report.contains(&format!("finger '{}'", f.name)),
            "{}",
            c.report
        );
    }
    // Per-finger rows: one per rejected (finger, palm pose, point[, branch]);
    // their count per reason equals the stage counts of the report.
    let csv = std::fs::read_to_string(&c.path).unwrap();
    let rows: Vec<Vec<&str>> = csv
        .lines()
        .skip(1)
        .filter(|l| l.starts_with("finger,"))
        .map(|l| l.split(',').collect())
        .collect();
    assert!(!rows.is_empty());
    let reason_col = 13;
    let n = |finger: &str, reason: &str| {
        rows.iter()
            .filter(|r| r[8] == finger && r[reason_col] == reason)
            .count() as u64
    };
    for f in &s.hand.fingers {
        // "finger 'x': T targets, R out of reach, N no IK, ..."
        let line = c
            .report
            .lines()
            .find(|l| l.contains(&format!("finger '{}':", f.name)))
            .unwrap();
        let num = |after: &str| -> u64 {
            let w: Vec<&str> = line.split_whitespace().collect();
            let i = w.iter().position(|x| x.starts_with(after)).unwrap();
            w[i - 1].parse().unwrap()
        };
        assert_eq!(n(&f.name, "out_of_reach"), num("out"), "{line}");
        assert_eq!(n(&f.name, "no_ik"), num("no"), "{line}");
        assert_eq!(n(&f.name, "approach"), num("bad"), "{line}");
    }
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn likely_mistakes_warn_and_the_weight_is_the_default_magnitude() {
    if !have_shared_data() {
        return;
    }
    // The shipped task (0.06 m) does not warn about lengths.
    let s = load_spatial_setup(&root().join("tasks/allegro_mug.toml")).unwrap();
    assert!(!s.warnings().iter().any(|x| x.contains("base.standoff")));
    assert!(!s.warnings().iter().any(|x| x.contains("magnitude")));
    let warned = |edit, name| variant_setup("allegro_mug.toml", &[edit], name).warnings();
    // Millimetres as metres.
    let w = warned(
        ("standoff = [0.06, 0.075]", "standoff = [60, 75]"),
        "why_mm",
    );
    assert!(w.iter().any(|x| x.contains("base.standoff[0]")), "{w:?}");
    assert!(w.iter().any(|x| x.contains("base.standoff[1]")), "{w:?}");
    // A cone magnitude 10x the weight warns, naming the key.
    let w = warned(("magnitude = 1.15758", "magnitude = 11.5758"), "why_mag");
    assert!(
        w.iter()
            .any(|x| x.contains("refs.gravitational.magnitude") && x.contains("1.157580 N")),
        "{w:?}"
    );
    // Left out: the magnitude is the URDF mass x 9.81, and the fingers'
    // gravity is |g| = 9.81.
    let s = variant_setup(
        "allegro_mug.toml",
        &[("magnitude = 1.15758", "")],
        "why_default",
    );
    let m = s.task.object_mass;
    assert!((m - 0.118).abs() < 1e-12);
    for r in &s.refs {
        let f = (r.w_d[0].powi(2) + r.w_d[1].powi(2) + r.w_d[2].powi(2)).sqrt();
        assert!((f - m * 9.81).abs() < 1e-9, "{f}");
        let g = (r.gravity[0].powi(2) + r.gravity[1].powi(2) + r.gravity[2].powi(2)).sqrt();
        assert!((g - 9.81).abs() < 1e-9, "{g}");
    }
    assert!(!s.warnings().iter().any(|x| x.contains("magnitude")));
}
