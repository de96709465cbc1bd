//! `merge`: the global table of a task from the tables of its N shards
//! (`solve --shard I/N`).
//!
//! Each shard's table is the exact top K of its part of the candidates,
//! ranked by `(rho, candidate index)` with the candidate index shared by
//! every shard (every shard generates the whole candidate set). The global
//! top K is therefore the top K of the union of the shards' tables in the
//! same order, and its grasps are the unsharded run's bit for bit. The
//! merge checks first that the tables are the N shards of one task, each
//! once: same fingerprint (task text and input files), same settings, same
//! candidate set.

use crate::table::{MergedOut, TableFile};
use anyhow::{bail, Context, Result};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Merge shard tables (each with its path, for the messages). The merged
/// table's `timings_s` are the shards' sums plus `merge` (this merge's wall
/// time, s).
pub fn merge_tables(tables: &[(PathBuf, TableFile)]) -> Result<TableFile> {
    let clock = std::time::Instant::now();
    let Some((p0, t0)) = tables.first() else {
        bail!("merge: no tables given");
    };
    let shard_of = |p: &Path, t: &TableFile| {
        t.shard.clone().with_context(|| {
            format!(
                "{}: not a shard's table (no `shard`; `solve --shard I/N` writes one)",
                p.display()
            )
        })
    };
    let s0 = shard_of(p0, t0)?;
    let fp_of = |p: &Path, t: &TableFile| -> Result<String> {
        anyhow::ensure!(
            !t.fingerprint.is_empty(),
            "{}: no task fingerprint (a table of an older graspsynth)",
            p.display()
        );
        Ok(t.fingerprint.clone())
    };
    let fp0 = fp_of(p0, t0)?;
    let mut seen: BTreeMap<usize, &Path> = BTreeMap::new();
    for (p, t) in tables {
        let s = shard_of(p, t)?;
        let fp = fp_of(p, t)?;
        if fp != fp0 {
            bail!(
                "different task or inputs: {} (task '{}', {}) has fingerprint {fp}, {} (task '{}', {}) has {fp0}",
                p.display(),
                t.task_name,
                t.task,
                p0.display(),
                t0.task_name,
                t0.task
            );
        }
        if s.count != s0.count {
            bail!(
                "{} is shard {}/{} but {} is of {} shards",
                p.display(),
                s.index,
                s.count,
                p0.display(),
                s0.count
            );
        }
        let setting = |what: &str, same: bool| -> Result<()> {
            if same {
                Ok(())
            } else {
                bail!(
                    "{} and {}: different {what} (shards of one run must be solved with the same options)",
                    p0.display(),
                    p.display()
                )
            }
        };
        setting("method", t.method == t0.method)?;
        setting("--top", t.top_k == t0.top_k)?;
        setting(
            "--bound",
            t.bound.as_ref().map(|b| b.seed.to_bits())
                == t0.bound.as_ref().map(|b| b.seed.to_bits()),
        )?;
        setting("mode", t.mode == t0.mode)?;
        setting(
            "candidate sets (counts, pruned, generation: different graspsynth versions?)",
            t.counts == t0.counts
                && t.pruned == t0.pruned
                && t.generation == t0.generation
                && t.joints == t0.joints
                && t.fingers == t0.fingers,
        )?;
        if s.candidates.len() != t.grasps.len()
            || s.groups.as_ref().is_some_and(|g| g.len() != t.grasps.len())
            || s.groups.is_some() != s0.groups.is_some() && !t.grasps.is_empty()
        {
            bail!(
                "{}: shard.candidates / shard.groups do not match its {} grasps (or the shards disagree on distinct grasps)",
                p.display(),
                t.grasps.len()
            );
        }
        if let Some(prev) = seen.insert(s.index, p) {
            bail!(
                "shard {}/{} given twice: {} and {}",
                s.index,
                s.count,
                prev.display(),
                p.display()
            );
        }
    }
    let missing: Vec<String> = (0..s0.count)
        .filter(|i| !seen.contains_key(i))
        .map(|i| i.to_string())
        .collect();
    if !missing.is_empty() {
        bail!(
            "missing shard{} {} of {} (given: {})",
            if missing.len() > 1 { "s" } else { "" },
            missing.join(", "),
            s0.count,
            seen.keys()
                .map(|i| i.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    // The union, ranked as the unsharded search ranks: rho, then index;
    // with distinct grasps, the first (best) candidate of each group.
    let mut all: Vec<(f64, usize, Option<u32>, &crate::table::GraspOut)> = Vec::new();
    for (_, t) in tables {
        let s = t.shard.as_ref().expect("checked above");
        for (i, (g, &c)) in t.grasps.iter().zip(&s.candidates).enumerate() {
            all.push((g.rho, c, s.groups.as_ref().map(|x| x[i]), g));
        }
    }
    all.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let mut seen_groups = std::collections::BTreeSet::new();
    all.retain(|e| e.2.is_none_or(|g| seen_groups.insert(g)));
    all.truncate(t0.top_k);
    let grasps = all
        .iter()
        .enumerate()
        .map(|(i, (_, _, _, g))| {
            let mut g = (*g).clone();
            g.rank = i + 1;
            g
        })
        .collect();
    // Counters and times: sums over the shards.
    let mut search: BTreeMap<String, u64> = BTreeMap::new();
    let mut timings: BTreeMap<String, f64> = BTreeMap::new();
    for (_, t) in tables {
        for (k, v) in &t.search {
            *search.entry(k.clone()).or_default() += v;
        }
        for (k, v) in &t.timings_s {
            *timings.entry(k.clone()).or_default() += v;
        }
    }
    // Shard 0's identity fields (the paths as shard 0 saw them).
    let first = tables
        .iter()
        .map(|(_, t)| t)
        .find(|t| t.shard.as_ref().is_some_and(|s| s.index == 0))
        .expect("shard 0 is present");
    let mut out = TableFile {
        grasps,
        search,
        timings_s: timings,
        shard: None,
        merged: Some(MergedOut { shards: s0.count }),
        ..first.clone()
    };
    let by_seed = out.search.get("pruned_by_seed").copied().unwrap_or(0) as usize;
    let kth = crate::run::kth(&out);
    if let Some(b) = &mut out.bound {
        b.exact = search::bnb::seed_exact(kth, b.seed, by_seed);
    }
    out.timings_s
        .insert("merge".into(), clock.elapsed().as_secs_f64());
    Ok(out)
}

/// Run `merge`: read the shards' tables, merge, write `out/table.json` and
/// `table.csv`.
pub fn run_merge(paths: &[PathBuf], out: &Path) -> Result<(TableFile, PathBuf)> {
    let tables = paths
        .iter()
        .map(|p| Ok((p.clone(), crate::render::read_table(p)?)))
        .collect::<Result<Vec<_>>>()?;
    let merged = merge_tables(&tables)?;
    crate::run::write_table(out, &merged)?;
    Ok((merged, out.to_path_buf()))
}
