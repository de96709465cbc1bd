//! End-to-end: `batch` over a manifest — one table per pair, the index, a
//! failing pair recorded while the batch goes on, reruns reuse finished pairs.

use common::{root, solve_top, tmpdir};
use graspsynth::batch::{run_batch, Index};
use graspsynth::BatchArgs;

mod common;

#[test]
fn batch_solves_every_pair_records_failures_and_resumes() {
    let dir = tmpdir("batch");
    let r = root();
    let manifest = dir.join("m.toml");
    std::fs::write(
        &manifest,
        format!(
            r#"
template = "{t}"
top = 3
[[hands]]
name = "tri"
urdf = "{r}/robots/tri_finger.urdf"
description = "{r}/robots/tri_finger.toml"
[[objects]]
name = "sphere"
mesh = "{r}/objects/sphere.stl"
mass = 0.1
[[objects]]
name = "ghost"
mesh = "no_such_mesh.stl"
mass = 0.1
"#,
            t = r.join("tasks/small_sphere.toml").display(),
            r = r.display()
        ),
    )
    .unwrap();
    let args = BatchArgs {
        manifest: manifest.clone(),
        out: Some(dir.join("out")),
        threads: Some(2),
        force: false,
        quiet: true,
    };
    let (ix, out) = run_batch(&args).unwrap_or_else(|e| panic!("{e:#}"));
    assert!(ix.complete);
    let names: Vec<&str> = ix.pairs.iter().map(|p| p.pair.as_str()).collect();
    assert_eq!(names, ["tri__sphere", "tri__ghost"]);
    let (ok, bad) = (&ix.pairs[0], &ix.pairs[1]);
    assert_eq!(ok.status, "solved");
    assert_eq!(bad.status, "failed");
    let e = bad.error.as_deref().unwrap();
    assert!(e.contains("no_such_mesh.stl"), "{e}");
    // The pair's table is the template's own run (same hand and object):
    // the same grasps, by an independent solve of the shipped file.
    let direct = solve_top(&r.join("tasks/small_sphere.toml"), 3, &dir.join("direct")).0;
    let pair = graspsynth::render::read_table(&out.join("tri__sphere/table.json")).unwrap();
    assert_eq!(pair.task_name, "tri__sphere");
    assert!(!direct.grasps.is_empty());
    assert_eq!(pair.grasps.len(), direct.grasps.len());
    for (a, b) in pair.grasps.iter().zip(&direct.grasps) {
        assert_eq!(
            (a.rho, &a.tips, a.base_index),
            (b.rho, &b.tips, b.base_index)
        );
    }
    assert_eq!(ok.best_rho, Some(direct.grasps[0].rho));
    assert_eq!(ok.searched, Some(direct.counts["searched"]));
    // index.json on disk = the returned index; index.csv has a row per pair.
    let on_disk: Index =
        serde_json::from_str(&std::fs::read_to_string(out.join("index.json")).unwrap()).unwrap();
    assert_eq!(on_disk, ix);
    let csv = std::fs::read_to_string(out.join("index.csv")).unwrap();
    assert_eq!(csv.lines().count(), 3);
    assert!(csv
        .lines()
        .nth(2)
        .unwrap()
        .starts_with("tri__ghost,tri,ghost,failed,"));
    // Rerun: the finished pair is reused, the failed one tried again.
    let (ix2, _) = run_batch(&args).unwrap();
    assert_eq!(ix2.pairs[0].status, "reused");
    assert_eq!(ix2.pairs[0].best_rho, ok.best_rho);
    assert_eq!(ix2.pairs[1].status, "failed");
    // A changed input (the pair's task differs: another top) is solved again.
    let text = std::fs::read_to_string(&manifest).unwrap();
    std::fs::write(&manifest, text.replace("top = 3", "top = 2")).unwrap();
    let (ix3, _) = run_batch(&args).unwrap();
    assert_eq!(ix3.pairs[0].status, "solved");
    assert_eq!(ix3.pairs[0].grasps, 2);
    // Bad manifests are errors naming the file.
    std::fs::write(
        &manifest,
        "template = \"x.toml\"\nhands = []\nobjects = []\n",
    )
    .unwrap();
    let e = format!("{:#}", run_batch(&args).unwrap_err());
    assert!(e.contains("m.toml") && e.contains("at least one"), "{e}");
}

#[test]
fn shipped_batch_example_manifest_parses() {
    let m = graspsynth::batch::read_manifest(&root().join("tasks/batch_example.toml")).unwrap();
    assert_eq!((m.hands.len(), m.objects.len()), (1, 2));
}
