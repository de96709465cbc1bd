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

/// One test per fuzz target, `<target>_inputs`, replaying its kept inputs.
macro_rules! replay_tests {
    ($($target:ident => $test:ident),* $(,)?) => {$(
        #[test]
        fn $test() {
            replay(stringify!($target), entry::$target);
        }
    )*};
}

replay_tests! {
    urdf => urdf_inputs,
    stl => stl_inputs,
    obj => obj_inputs,
    task => task_inputs,
    table => table_inputs,
}
