//! Fuzz entry points: each takes arbitrary bytes, feeds them to one of
//! graspsynth's input readers exactly as the command line does, and then
//! runs what the command line runs next on an accepted input. An `Err` is
//! the expected outcome for bad input; a panic, an abort or a hang is a bug.
//!
//! Compiled by the cargo-afl targets (fuzz/src/bin/*.rs) and by the test
//! suite (tests/fuzz_regressions.rs), which replays every kept input.

#![allow(dead_code)]

use std::path::{Path, PathBuf};

/// The repository root (this file is fuzz/src/entry.rs).
fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .ancestors()
        .find(|p| p.join("tasks").is_dir() && p.join("robots").is_dir())
        .expect("repository root")
        .to_path_buf()
}

/// A per-process scratch file with extension `ext`, holding `data`
/// (the mesh readers take paths).
fn scratch(ext: &str, data: &[u8]) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("graspsynth-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("scratch dir");
    let p = dir.join(format!("input.{ext}"));
    std::fs::write(&p, data).expect("scratch file");
    p
}

/// Inputs larger than this are skipped (the readers are linear; large
/// inputs only slow the fuzzer down).
const MAX_INPUT: usize = 64 * 1024;

/// URDF text -> hand (no description, no packages) -> the `inspect` report
/// at the default configuration.
pub fn urdf(data: &[u8]) {
    if data.len() > MAX_INPUT {
        return;
    }
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let path = Path::new("/nonexistent/fuzz.urdf");
    let Ok(hand) = model::hand_from_urdf_str(
        text,
        path,
        &model::HandDesc::default(),
        &model::PackagePaths::default(),
    ) else {
        return;
    };
    if hand.nq() > 64 {
        return; // M_r is nq x nq: keep executions fast
    }
    let q = graspsynth::inspect::default_q(&hand);
    let _ = graspsynth::inspect(&hand, &q, nalgebra::Vector3::new(0.0, 0.0, -9.81));
}

fn mesh(ext: &str, data: &[u8]) {
    if data.len() > MAX_INPUT {
        return;
    }
    let p = scratch(ext, data);
    // As a task's object.mesh: mass given, the rest from the geometry.
    let spec = geometry::MassSpec::with_mass(1.0);
    let Ok(obj) = geometry::load_object_mesh(&p, nalgebra::Vector3::repeat(1.0), spec) else {
        return;
    };
    let _ = geometry::spatial_samples(&obj, 16, 1, &geometry::SampleOptions::default());
}

/// Binary or ASCII STL -> mesh -> object -> contact samples.
pub fn stl(data: &[u8]) {
    mesh("stl", data)
}

/// OBJ -> mesh -> object -> contact samples.
pub fn obj(data: &[u8]) {
    mesh("obj", data)
}

/// Task TOML -> validated task (paths resolved next to the shipped tasks)
/// -> its set counts.
pub fn task(data: &[u8]) {
    if data.len() > MAX_INPUT {
        return;
    }
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let path = root().join("tasks/fuzz.toml");
    if let Ok(t) = task::Task::from_toml_str(text, &path) {
        let _ = task::size::TaskCounts::of(&t.file);
    }
}

/// table.json -> table -> `render --svg` of every rank against the
/// shipped planar task (paper case I), which validates the table against
/// the hand and the task before drawing.
pub fn table(data: &[u8]) {
    if data.len() > MAX_INPUT {
        return;
    }
    let p = scratch("json", data);
    let Ok(mut t) = graspsynth::render::read_table(&p) else {
        return;
    };
    t.task = root()
        .join("tasks/paper_case1.toml")
        .to_string_lossy()
        .into_owned();
    for g in t.grasps.iter().take(4) {
        let _ = graspsynth::render::render_svg(&t, g.rank);
    }
}
