//! Replays every kept fuzzer input (tests/fuzz_regressions/<target>/*)
//! through the fuzz targets' own entry points (fuzz/src/entry.rs): each must
//! return (an error is fine), never panic. scripts/fuzz.sh finds new ones.

#[path = "../fuzz/src/entry.rs"]
mod entry;

fn replay(target: &str, f: fn(&[u8])) {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fuzz_regressions")
        .join(target);
    let mut n = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        if p.file_name()
            .is_some_and(|n| n.to_string_lossy().starts_with('.'))
        {
            continue;
        }
        let data = std::fs::read(&p).unwrap();
        let r = std::panic::catch_unwind(|| f(&data));
        assert!(r.is_ok(), "{target}: {} panics", p.display());
        n += 1;
    }
    assert!(n > 0, "{target}: no kept inputs in {}", dir.display());
}

#[test]
fn urdf_inputs() {
    replay("urdf", entry::urdf);
}

#[test]
fn stl_inputs() {
    replay("stl", entry::stl);
}

#[test]
fn obj_inputs() {
    replay("obj", entry::obj);
}

#[test]
fn task_inputs() {
    replay("task", entry::task);
}

#[test]
fn table_inputs() {
    replay("table", entry::table);
}
