//! End-to-end: `solve --shard I/N` + `merge` give the unsharded table bit for
//! bit (N = 1, 2, 3, 7; coarse paper cases and a small spatial task); the
//! merge's checks; `--bound` seeds.
//!
//! What "bit for bit" compares: the whole table.json except `timings_s`
//! (wall times), `search` (Subproblem 2 counters: shards cannot share the
//! bound, so the merged counters are the shards' sums) and the provenance
//! blocks `shard` / `merged`. Everything else — task identity and
//! fingerprint, counts, pruned, generation report, every grasp with every
//! float — must serialise to the same text.

use common::{small_sphere_file, tmpdir, variant, COARSE};
use graspsynth::merge::run_merge;
use graspsynth::run::{parse_shard, run_solve, RunArgs};
use graspsynth::table::TableFile;
use search::solve::Shard;
use std::path::{Path, PathBuf};

mod common;

fn solve(
    task: &Path,
    top: usize,
    shard: Option<Shard>,
    bound: Option<f64>,
    out: &Path,
) -> TableFile {
    run_solve(&RunArgs {
        task: task.to_path_buf(),
        top: Some(top),
        threads: Some(2),
        out: Some(out.to_path_buf()),
        progress: false,
        shard,
        bound,
        ..Default::default()
    })
    .unwrap_or_else(|e| panic!("{e:#}"))
    .0
}

/// table.json without the fields that are not compared (see the module docs).
fn compared(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let o = v.as_object_mut().unwrap();
    for k in ["timings_s", "search", "shard", "merged"] {
        o.remove(k);
    }
    serde_json::to_string_pretty(&v).unwrap()
}

/// Equal texts, else a panic showing the first differing line.
fn same_text(got: &str, want: &str, what: &str) {
    if got == want {
        return;
    }
    let (i, (g, w)) = got
        .lines()
        .zip(want.lines())
        .enumerate()
        .find(|(_, (g, w))| g != w)
        .unwrap_or((0, ("(length)", "(length)")));
    panic!("{what}: line {} differs: got `{g}`, want `{w}`", i + 1);
}

/// [`same_text`] of the [`compared`] table at `path` without its `bound`
/// block (a seeded run's) and `want`.
fn same_but_bound(path: &Path, want: &str, what: &str) {
    let mut got: serde_json::Value = serde_json::from_str(&compared(path)).unwrap();
    got.as_object_mut().unwrap().remove("bound");
    same_text(&serde_json::to_string_pretty(&got).unwrap(), want, what);
}

/// Solve every shard of `n`, merge, return the merged table's directory and
/// the shards' table paths.
fn shard_and_merge(
    task: &Path,
    top: usize,
    n: usize,
    bound: Option<f64>,
    dir: &Path,
) -> (TableFile, Vec<PathBuf>) {
    let mut paths = Vec::new();
    let mut searched = 0;
    let mut total = None;
    for i in 0..n {
        let out = dir.join(format!("n{n}_{i}"));
        let t = solve(task, top, Some(Shard::new(i, n).unwrap()), bound, &out);
        let s = t.shard.as_ref().unwrap();
        assert_eq!((s.index, s.count), (i, n));
        assert!(t.grasps.len() <= top);
        searched += s.searched;
        total = Some(t.counts["searched"]);
        paths.push(out.join("table.json"));
    }
    // The parts are a partition of the searched candidates, balanced.
    assert_eq!(Some(searched as u64), total);
    // Shards given in any order.
    let mut given = paths.clone();
    given.reverse();
    let (m, _) =
        run_merge(&given, &dir.join(format!("merged{n}"))).unwrap_or_else(|e| panic!("{e:#}"));
    (m, paths)
}

fn check_task(task: &Path, top: usize, dir: &Path) {
    let full = solve(task, top, None, None, &dir.join("full"));
    assert!(!full.grasps.is_empty(), "{}: no grasp", task.display());
    assert!(full.shard.is_none() && full.fingerprint.len() == 64);
    let want = compared(&dir.join("full/table.json"));
    let mut solves = vec![];
    for n in [1, 2, 3, 7] {
        let (m, _) = shard_and_merge(task, top, n, None, dir);
        assert_eq!(m.merged.as_ref().unwrap().shards, n);
        let got = compared(&dir.join(format!("merged{n}/table.json")));
        same_text(&got, &want, &format!("{}: N = {n}", task.display()));
        solves.push((n, m.search["sub2_total"]));
    }
    eprintln!(
        "{}: Subproblem 2 solves unsharded {}, sharded (N, total) {solves:?}",
        task.display(),
        full.search["sub2_total"]
    );
}

#[test]
fn merged_shards_equal_the_unsharded_paper_cases() {
    for case in ["paper_case1.toml", "paper_case2.toml"] {
        let t = variant(case, &COARSE, "shards");
        let dir = tmpdir(&format!("shards_{case}"));
        check_task(&t, 5, &dir);
        std::fs::remove_file(&t).ok();
    }
}

#[test]
fn merged_shards_equal_the_unsharded_spatial_task() {
    let t = small_sphere_file("shards_sphere");
    let dir = tmpdir("shards_spatial");
    check_task(&t, 4, &dir);
    std::fs::remove_file(&t).ok();
}

#[test]
fn merge_rejects_missing_duplicate_and_foreign_shards() {
    let t1 = variant("paper_case1.toml", &COARSE, "merge_err1");
    let t2 = variant("paper_case2.toml", &COARSE, "merge_err2");
    let dir = tmpdir("merge_errors");
    let (_, p) = shard_and_merge(&t1, 3, 3, None, &dir);
    let err = |paths: &[PathBuf]| format!("{:#}", run_merge(paths, &dir.join("bad")).unwrap_err());
    let e = err(&p[..2]);
    assert!(e.contains("missing shard 2 of 3"), "{e}");
    let e = err(&[p[0].clone(), p[1].clone(), p[1].clone()]);
    assert!(e.contains("shard 1/3 given twice"), "{e}");
    // Shard I/N of `task` solved into `dir/name`: the table and its path.
    let shard = |task: &Path, top, i, n, name: &str| {
        let out = dir.join(name);
        let table = solve(task, top, Some(Shard::new(i, n).unwrap()), None, &out);
        (table, out.join("table.json"))
    };
    // Shard 2 of another task.
    let (other, q) = shard(&t2, 3, 2, 3, "other");
    assert_ne!(other.fingerprint, "");
    let e = err(&[p[0].clone(), p[1].clone(), q]);
    assert!(e.contains("different task or inputs"), "{e}");
    // The same task file edited (a comment) is another fingerprint.
    let text = std::fs::read_to_string(&t1).unwrap();
    std::fs::write(&t1, text.clone() + "\n# edited\n").unwrap();
    let (_, q) = shard(&t1, 3, 2, 3, "edited");
    let e = err(&[p[0].clone(), p[1].clone(), q]);
    assert!(e.contains("different task or inputs"), "{e}");
    std::fs::write(&t1, &text).unwrap();
    // Another shard count, another --top, an unsharded table.
    let (_, q) = shard(&t1, 3, 0, 2, "two");
    let e = err(&[p[1].clone(), p[2].clone(), q]);
    assert!(
        e.contains("of 3 shards") || e.contains("is shard 0/2"),
        "{e}"
    );
    let (_, q) = shard(&t1, 4, 2, 3, "top4");
    let e = err(&[p[0].clone(), p[1].clone(), q]);
    assert!(e.contains("different --top"), "{e}");
    solve(&t1, 3, None, None, &dir.join("plain"));
    let e = err(&[dir.join("plain/table.json")]);
    assert!(e.contains("not a shard's table"), "{e}");
    std::fs::remove_file(&t1).ok();
    std::fs::remove_file(&t2).ok();
}

#[test]
fn shard_argument_and_environment() {
    let none = |_: &str| None;
    assert_eq!(parse_shard("2/7", none).unwrap(), Shard::new(2, 7).unwrap());
    let e = format!("{:#}", parse_shard("7/7", none).unwrap_err());
    assert!(e.contains("out of range") && e.contains("0-based"), "{e}");
    assert!(parse_shard("1/0", none).is_err());
    assert!(parse_shard("x/3", none).is_err());
    let e = format!("{:#}", parse_shard("auto/4", none).unwrap_err());
    assert!(
        e.contains("SLURM_ARRAY_TASK_ID") && e.contains("JOB_COMPLETION_INDEX"),
        "{e}"
    );
    let slurm = |v: &str| (v == "SLURM_ARRAY_TASK_ID").then(|| "3".to_string());
    assert_eq!(
        parse_shard("auto/4", slurm).unwrap(),
        Shard::new(3, 4).unwrap()
    );
    let k8s = |v: &str| (v == "JOB_COMPLETION_INDEX").then(|| "1".to_string());
    assert_eq!(
        parse_shard("auto/4", k8s).unwrap(),
        Shard::new(1, 4).unwrap()
    );
    let bad = |v: &str| (v == "JOB_COMPLETION_INDEX").then(|| "one".to_string());
    let e = format!("{:#}", parse_shard("auto/4", bad).unwrap_err());
    assert!(e.contains("JOB_COMPLETION_INDEX='one'"), "{e}");
}

#[test]
fn bound_seed_is_exact_above_the_kth_best_and_detected_below() {
    let t = variant("paper_case1.toml", &COARSE, "seed");
    let dir = tmpdir("seed");
    let k = 5;
    let full = solve(&t, k, None, None, &dir.join("full"));
    assert_eq!(full.grasps.len(), k);
    assert!(full.bound.is_none());
    let kth = full.grasps[k - 1].rho;
    let want = compared(&dir.join("full/table.json"));
    // Seeds at and above the true K-th best: the same table, certified, and
    // no more Subproblem 2 solves than without the seed.
    for (i, seed) in [kth, kth * 1.5].into_iter().enumerate() {
        let out = dir.join(format!("seed{i}"));
        let s = solve(&t, k, None, Some(seed), &out);
        let b = s.bound.as_ref().unwrap();
        assert!(b.exact && b.seed == seed);
        same_but_bound(&out.join("table.json"), &want, &format!("seed {seed}"));
        assert!(
            s.search["sub2_total"] <= full.search["sub2_total"],
            "seed {seed}"
        );
    }
    // Sharded with a good seed: the merge is exact and the same table.
    let (m, _) = shard_and_merge(&t, k, 3, Some(kth), &dir);
    assert!(m.bound.as_ref().unwrap().exact);
    same_but_bound(&dir.join("merged3/table.json"), &want, "3 shards, seeded");
    // A seed between the best and the K-th best: fewer than K grasps, and
    // the table says the seed was too low; those it has are the true best.
    let seed = 0.5 * (full.grasps[0].rho + full.grasps[1].rho);
    let s = solve(&t, k, None, Some(seed), &dir.join("low"));
    assert!(!s.bound.as_ref().unwrap().exact);
    assert!(s.search["pruned_by_seed"] > 0);
    assert!(s.grasps.len() < k);
    assert_eq!(s.grasps[0].rho, full.grasps[0].rho);
    // Below the best: nothing found, not exact.
    let s = solve(
        &t,
        k,
        None,
        Some(0.5 * full.grasps[0].rho),
        &dir.join("lower"),
    );
    assert!(s.grasps.is_empty() && !s.bound.as_ref().unwrap().exact);
    std::fs::remove_file(&t).ok();
}
