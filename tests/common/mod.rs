//! Helpers shared by the end-to-end tests (each test file uses some of them).
#![allow(dead_code)]

use search::solve::RunOptions;
use std::path::{Path, PathBuf};
use task::Method;

/// The workspace root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A fresh temporary directory for one test.
pub fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("graspsynth_e2e_{}_{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `solve` of `task` into `out` on two threads with a table of `top`
/// grasps: the table and the directory it was written to.
pub fn solve_top(task: &Path, top: usize, out: &Path) -> (graspsynth::table::TableFile, PathBuf) {
    graspsynth::run::run_solve(&graspsynth::run::RunArgs {
        task: task.to_path_buf(),
        top: Some(top),
        out: Some(out.to_path_buf()),
        threads: Some(2),
        ..Default::default()
    })
    .unwrap()
}

/// `check` of `task` into `out` on two threads: the report and the path of
/// pruned.csv.
pub fn check_two(task: &Path, out: &Path) -> (String, PathBuf) {
    graspsynth::run::run_check(&graspsynth::run::RunArgs {
        task: task.to_path_buf(),
        out: Some(out.to_path_buf()),
        threads: Some(2),
        ..Default::default()
    })
    .unwrap()
}

/// The coarser base grid of the reduced paper cases (36 of the 441 bases).
pub const COARSE: [(&str, &str); 2] = [
    (
        "x = { from = -0.05, to = 0.05, step = 0.005 }",
        "x = { from = -0.03, to = 0.03, step = 0.01 }",
    ),
    (
        "y = { from = -0.155, to = -0.055, step = 0.005 }",
        "y = { from = -0.09, to = -0.06, step = 0.01 }",
    ),
];

/// A copy of a shipped task with text edits (each must apply), written next
/// to the shipped one so its relative paths still resolve (tasks/.test_* is
/// git-ignored).
pub fn variant(task: &str, edits: &[(&str, &str)], name: &str) -> PathBuf {
    let src = root().join("tasks").join(task);
    let mut text = std::fs::read_to_string(&src).unwrap();
    for (a, b) in edits {
        assert!(text.contains(a), "{a} not in {task}");
        text = text.replace(a, b);
    }
    let p = root()
        .join("tasks")
        .join(format!(".test_{}_{name}.toml", std::process::id()));
    std::fs::write(&p, text).unwrap();
    p
}

/// The text of a shipped task with its relative paths made absolute (the
/// third-party data folder `data`, the workspace's robots/), so a test may
/// write an edited copy anywhere.
pub fn shipped_task_text(task: &str, data: &std::path::Path) -> String {
    std::fs::read_to_string(root().join("tasks").join(task))
        .unwrap()
        .replace(
            "../../shared/data",
            &data.canonicalize().unwrap().display().to_string(),
        )
        .replace("\"../robots/", &format!("\"{}/robots/", root().display()))
}

/// Run options with early exit, the default solver and no pruned records.
pub fn run_options(method: Method, top_k: usize, threads: usize) -> RunOptions {
    RunOptions {
        method,
        top_k,
        threads,
        record_pruned: false,
        early_exit: true,
        shard: None,
        seed: None,
        solver: Default::default(),
        distinct: Default::default(),
        objective: Default::default(),
        effort_limits: true,
    }
}

/// A small variant of tasks/spatial_sphere.toml (fewer palm poses and object
/// poses): tasks/small_sphere.toml.
pub const SMALL_SPHERE: &str = include_str!("../../tasks/small_sphere.toml");

/// [`SMALL_SPHERE`] as a task file next to the shipped tasks (git-ignored
/// tasks/.test_*), so its relative paths resolve.
pub fn small_sphere_file(name: &str) -> PathBuf {
    let p = root()
        .join("tasks")
        .join(format!(".test_{}_{name}.toml", std::process::id()));
    std::fs::write(&p, SMALL_SPHERE).unwrap();
    p
}
