//! `batch`: one task template applied to every (hand, object) pair of a
//! manifest; one table directory per pair and an index (index.json,
//! index.csv). A pair that fails records its error and the batch goes on; a
//! rerun reuses the pairs whose table is there with the same task
//! fingerprint. The format is in docs/batch.md.

use crate::run::RunArgs;
use crate::table::write_atomic;
use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Format tag of index.json.
pub const INDEX_FORMAT: &str = "graspsynth.batch/1";

/// A manifest as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// Batch name (default: the manifest's file stem).
    #[serde(default)]
    pub name: Option<String>,
    /// The task template (a task file; relative to the manifest).
    pub template: PathBuf,
    /// Output directory (relative to the manifest; default `out/<name>`
    /// relative to the current directory).
    #[serde(default)]
    pub out: Option<PathBuf>,
    /// Override of the template's `search.top_k`.
    #[serde(default)]
    pub top: Option<usize>,
    /// The hands: each replaces the template's `[hand]`.
    pub hands: Vec<Entry>,
    /// The objects: each replaces the template's `[object]` (its
    /// `reference` pose is kept unless the entry gives one).
    pub objects: Vec<Entry>,
}

/// A hand or an object of the manifest: a name and the keys of the task's
/// `[hand]` / `[object]` table (paths relative to the manifest), plus
/// `set`: other task keys to override for this hand or object, as dotted
/// keys (e.g. `"base.standoff" = [0.08]`).
#[derive(Debug, Clone, Deserialize)]
pub struct Entry {
    /// Name used in the pair's name `<hand>__<object>` (letters, digits, `_`, `-`).
    pub name: String,
    /// Dotted task keys to override.
    #[serde(default)]
    pub set: toml::Table,
    /// The `[hand]` / `[object]` keys.
    #[serde(flatten)]
    pub keys: toml::Table,
}

/// One row of the index.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct IndexRow {
    /// `<hand>__<object>`.
    pub pair: String,
    /// Hand name.
    pub hand: String,
    /// Object name.
    pub object: String,
    /// `solved` (this run), `reused` (a finished table of the same task
    /// fingerprint was there), `failed`.
    pub status: String,
    /// Best rho (N m), if any grasp was found.
    pub best_rho: Option<f64>,
    /// Grasps in the table.
    pub grasps: usize,
    /// Candidates considered.
    pub considered: Option<u64>,
    /// Candidates kept by the geometric checks.
    pub kept_geometric: Option<u64>,
    /// Candidates searched.
    pub searched: Option<u64>,
    /// Subproblem 2 solves.
    pub sub2_total: Option<u64>,
    /// Wall time of the pair's run (s; of the original run when reused).
    pub time_s: f64,
    /// The pair's table.json (relative to the batch directory).
    pub table: Option<String>,
    /// The error of a failed pair (the CLI's message).
    pub error: Option<String>,
}

/// index.json.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Index {
    /// `graspsynth.batch/1`.
    pub format: String,
    /// Batch name.
    pub name: String,
    /// The manifest.
    pub manifest: String,
    /// Whether every pair has been visited (false while the batch runs).
    pub complete: bool,
    /// One row per pair, hands outer, objects inner.
    pub pairs: Vec<IndexRow>,
}

fn valid_name(n: &str) -> bool {
    !n.is_empty()
        && n.chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
}

/// Read and check a manifest.
pub fn read_manifest(path: &Path) -> Result<Manifest> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("{}: cannot read", path.display()))?;
    let m: Manifest =
        toml::from_str(&text).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    if m.hands.is_empty() || m.objects.is_empty() {
        bail!(
            "{}: give at least one [[hands]] and one [[objects]]",
            path.display()
        );
    }
    for (what, list) in [("hands", &m.hands), ("objects", &m.objects)] {
        let mut seen = std::collections::BTreeSet::new();
        for e in list.iter() {
            if !valid_name(&e.name) {
                bail!(
                    "{}: {what}: name '{}' must be letters, digits, '_' or '-'",
                    path.display(),
                    e.name
                );
            }
            if !seen.insert(&e.name) {
                bail!("{}: {what}: name '{}' given twice", path.display(), e.name);
            }
        }
    }
    if m.top == Some(0) {
        bail!("{}: key `top`: must be >= 1", path.display());
    }
    Ok(m)
}

/// Make a path value absolute against `dir`.
fn abs(v: &toml::Value, dir: &Path) -> toml::Value {
    match v {
        toml::Value::String(s) if !Path::new(s).is_absolute() => {
            toml::Value::String(dir.join(s).display().to_string())
        }
        toml::Value::Array(a) => toml::Value::Array(a.iter().map(|x| abs(x, dir)).collect()),
        x => x.clone(),
    }
}

/// The path-valued keys of `[hand]` / `[object]`.
const PATH_KEYS: [&str; 4] = ["urdf", "description", "package_path", "mesh"];

/// Make the path keys of a `[hand]` / `[object]` table absolute against `dir`.
pub fn absolute_paths(t: &mut toml::Table, dir: &Path) {
    for k in PATH_KEYS {
        if let Some(v) = t.get(k) {
            let a = abs(v, dir);
            t.insert(k.to_string(), a);
        }
    }
}

/// Set a dotted key in a TOML table.
fn set_dotted(root: &mut toml::Table, key: &str, value: toml::Value) -> Result<()> {
    let mut parts: Vec<&str> = key.split('.').collect();
    let last = parts.pop().filter(|s| !s.is_empty()).context("empty key")?;
    let mut t = root;
    for p in parts {
        t = t
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            .as_table_mut()
            .with_context(|| format!("`{p}` in `{key}` is not a table"))?;
    }
    t.insert(last.to_string(), value);
    Ok(())
}

/// The task text of one pair: the template with the hand's `[hand]`, the
/// object's `[object]`, their `set` keys and `name = "<pair>"`, every path
/// absolute (template paths against the template's directory, manifest paths
/// against the manifest's).
pub fn pair_task_text(
    template: &toml::Table,
    template_dir: &Path,
    manifest_dir: &Path,
    hand: &Entry,
    object: &Entry,
) -> Result<String> {
    let mut t = template.clone();
    for k in ["hand", "object"] {
        if let Some(toml::Value::Table(x)) = t.get_mut(k) {
            absolute_paths(x, template_dir);
        }
    }
    let mut h = hand.keys.clone();
    absolute_paths(&mut h, manifest_dir);
    t.insert("hand".into(), toml::Value::Table(h));
    let mut o = object.keys.clone();
    absolute_paths(&mut o, manifest_dir);
    if !o.contains_key("reference") {
        if let Some(r) = t
            .get("object")
            .and_then(|v| v.as_table())
            .and_then(|x| x.get("reference"))
        {
            o.insert("reference".into(), r.clone());
        }
    }
    t.insert("object".into(), toml::Value::Table(o));
    for (e, what) in [(hand, "hands"), (object, "objects")] {
        for (k, v) in &e.set {
            set_dotted(&mut t, k, v.clone())
                .with_context(|| format!("{what} '{}': set `{k}`", e.name))?;
        }
    }
    t.insert(
        "name".into(),
        toml::Value::String(format!("{}__{}", hand.name, object.name)),
    );
    Ok(toml::to_string(&t)?)
}

/// The CLI's one-line message of an error (the cause chain, each cause once).
pub fn error_message(e: &anyhow::Error) -> String {
    let mut msg = e.to_string();
    for cause in e.chain().skip(1) {
        let c = cause.to_string();
        if !msg.contains(&c) {
            msg = format!("{msg}: {c}");
        }
    }
    msg
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\"").replace('\n', " "))
    } else {
        s.to_string()
    }
}

/// index.csv of an index.
pub fn index_csv(ix: &Index) -> String {
    let mut s = String::from(
        "pair,hand,object,status,best_rho,grasps,considered,kept_geometric,searched,sub2_total,time_s,table,error\n",
    );
    let o = |v: Option<u64>| v.map(|x| x.to_string()).unwrap_or_default();
    for r in &ix.pairs {
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{:.3},{},{}\n",
            r.pair,
            r.hand,
            r.object,
            r.status,
            r.best_rho.map(|x| format!("{x}")).unwrap_or_default(),
            r.grasps,
            o(r.considered),
            o(r.kept_geometric),
            o(r.searched),
            o(r.sub2_total),
            r.time_s,
            csv_field(r.table.as_deref().unwrap_or("")),
            csv_field(r.error.as_deref().unwrap_or(""))
        ));
    }
    s
}

/// Write index.json and index.csv atomically.
pub fn write_index(dir: &Path, ix: &Index) -> Result<()> {
    write_atomic(
        &dir.join("index.json"),
        (serde_json::to_string_pretty(ix)? + "\n").as_bytes(),
    )?;
    write_atomic(&dir.join("index.csv"), index_csv(ix).as_bytes())
}

/// The index row of a finished table.
fn row_of(
    pair: &str,
    h: &str,
    o: &str,
    status: &str,
    t: &crate::table::TableFile,
    table: String,
    time_s: f64,
) -> IndexRow {
    IndexRow {
        pair: pair.into(),
        hand: h.into(),
        object: o.into(),
        status: status.into(),
        best_rho: t.grasps.first().map(|g| g.rho),
        grasps: t.grasps.len(),
        considered: t.counts.get("considered").copied(),
        kept_geometric: t.counts.get("kept_geometric").copied(),
        searched: t.counts.get("searched").copied(),
        sub2_total: t.search.get("sub2_total").copied(),
        time_s,
        table: Some(table),
        error: None,
    }
}

/// Whether the pair's finished table is of this task text, `top` and
/// unchanged input files: task.toml holds `text`, and re-hashing the
/// table's `inputs` gives its fingerprint.
fn unchanged(task_path: &Path, text: &str, table_path: &Path, top: Option<usize>) -> bool {
    let Ok(t) = crate::render::read_table(table_path) else {
        return false;
    };
    if std::fs::read_to_string(task_path).ok().as_deref() != Some(text)
        || t.shard.is_some()
        || top.is_some_and(|k| k != t.top_k)
        || t.fingerprint.is_empty()
    {
        return false;
    }
    let now: Option<Vec<task::InputFile>> = t
        .inputs
        .iter()
        .map(|f| task::InputFile::read(&f.role, &f.given, &f.path).ok())
        .collect();
    now.is_some_and(|n| task::fingerprint(&n) == t.fingerprint)
}

/// One pair: write its task, reuse its table if finished, else solve.
fn run_pair(
    plan: &BatchPlan,
    p: &PlannedPair,
    threads: Option<usize>,
    force: bool,
) -> Result<(String, crate::table::TableFile, f64)> {
    let text = p.text.clone().map_err(|e| anyhow::anyhow!(e))?;
    let pdir = plan.dir.join(&p.pair);
    let task_path = pdir.join("task.toml");
    let table_path = pdir.join("table.json");
    task::Task::from_toml_str(&text, &task_path)?;
    let top = plan.manifest.top;
    if !force && table_path.exists() && unchanged(&task_path, &text, &table_path, top) {
        if let Ok(t) = crate::render::read_table(&table_path) {
            let time = t.timings_s.get("total").copied().unwrap_or(0.0);
            return Ok(("reused".into(), t, time));
        }
    }
    write_atomic(&task_path, text.as_bytes())?;
    let t0 = Instant::now();
    let (t, _) = crate::run::run_solve(&RunArgs {
        task: task_path,
        top,
        threads,
        out: Some(pdir),
        progress: false,
        ..Default::default()
    })?;
    Ok(("solved".into(), t, t0.elapsed().as_secs_f64()))
}

/// A pair of a planned batch.
#[derive(Debug, Clone)]
pub struct PlannedPair {
    /// `<hand>__<object>`.
    pub pair: String,
    /// Hand name.
    pub hand: String,
    /// Object name.
    pub object: String,
    /// The pair's task text, or why it cannot be made.
    pub text: std::result::Result<String, String>,
}

/// A batch ready to run: its manifest, directory and pairs.
#[derive(Debug, Clone)]
pub struct BatchPlan {
    /// The manifest.
    pub manifest: Manifest,
    /// Its path as given.
    pub manifest_path: PathBuf,
    /// Batch name.
    pub name: String,
    /// Output directory.
    pub dir: PathBuf,
    /// Pairs, hands outer, objects inner.
    pub pairs: Vec<PlannedPair>,
}

/// Read the manifest and the template and make every pair's task text.
pub fn plan(manifest_path: &Path, out: Option<&Path>) -> Result<BatchPlan> {
    let m = read_manifest(manifest_path)?;
    let manifest = std::path::absolute(manifest_path)
        .with_context(|| format!("{}: cannot resolve", manifest_path.display()))?;
    let mdir = manifest.parent().unwrap_or(Path::new("/")).to_path_buf();
    let name = m.name.clone().unwrap_or_else(|| {
        manifest_path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "batch".into())
    });
    let dir = match (out, &m.out) {
        (Some(o), _) => o.to_path_buf(),
        (None, Some(o)) => mdir.join(o),
        (None, None) => PathBuf::from("out").join(&name),
    };
    let template_path = mdir.join(&m.template);
    let template_text = std::fs::read_to_string(&template_path).with_context(|| {
        format!(
            "{}: template {}: cannot read",
            manifest_path.display(),
            template_path.display()
        )
    })?;
    let template: toml::Table = toml::from_str(&template_text)
        .map_err(|e| anyhow::anyhow!("{}: {e}", template_path.display()))?;
    let tdir = template_path
        .parent()
        .unwrap_or(Path::new("."))
        .to_path_buf();
    let mut pairs = Vec::new();
    for h in &m.hands {
        for o in &m.objects {
            pairs.push(PlannedPair {
                pair: format!("{}__{}", h.name, o.name),
                hand: h.name.clone(),
                object: o.name.clone(),
                text: pair_task_text(&template, &tdir, &mdir, h, o).map_err(|e| error_message(&e)),
            });
        }
    }
    Ok(BatchPlan {
        manifest: m,
        manifest_path: manifest_path.to_path_buf(),
        name,
        dir,
        pairs,
    })
}

/// Run pair `i` of a plan (reusing a finished table unless `force`); never
/// fails: a failure is the row's `error`.
pub fn run_planned(plan: &BatchPlan, i: usize, threads: Option<usize>, force: bool) -> IndexRow {
    let p = &plan.pairs[i];
    let t0 = Instant::now();
    match run_pair(plan, p, threads, force) {
        Ok((status, t, time)) => row_of(
            &p.pair,
            &p.hand,
            &p.object,
            &status,
            &t,
            format!("{}/table.json", p.pair),
            time,
        ),
        Err(e) => IndexRow {
            pair: p.pair.clone(),
            hand: p.hand.clone(),
            object: p.object.clone(),
            status: "failed".into(),
            best_rho: None,
            grasps: 0,
            considered: None,
            kept_geometric: None,
            searched: None,
            sub2_total: None,
            time_s: t0.elapsed().as_secs_f64(),
            table: None,
            error: Some(error_message(&e)),
        },
    }
}

/// The index of a plan with these rows.
pub fn index_of(plan: &BatchPlan, pairs: Vec<IndexRow>, complete: bool) -> Index {
    Index {
        format: INDEX_FORMAT.into(),
        name: plan.name.clone(),
        manifest: plan.manifest_path.display().to_string(),
        complete,
        pairs,
    }
}

/// Run `batch`: every pair, the index written after each. Returns the index
/// and the batch directory.
pub fn run_batch(a: &crate::BatchArgs) -> Result<(Index, PathBuf)> {
    let plan = plan(&a.manifest, a.out.as_deref())?;
    let dir = plan.dir.clone();
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let n = plan.pairs.len();
    let bar = if !a.quiet {
        indicatif::ProgressBar::new(n as u64)
    } else {
        indicatif::ProgressBar::hidden()
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "[{elapsed_precise}] {bar:30} {pos}/{len} pairs, eta {eta}: {msg}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let mut rows = Vec::with_capacity(n);
    for i in 0..n {
        bar.set_message(plan.pairs[i].pair.clone());
        let row = run_planned(&plan, i, a.threads, a.force);
        if let Some(e) = &row.error {
            bar.println(format!("{}: failed: {e}", row.pair));
        }
        rows.push(row);
        write_index(&dir, &index_of(&plan, rows.clone(), false))?;
        bar.inc(1);
    }
    bar.finish_and_clear();
    let ix = index_of(&plan, rows, true);
    write_index(&dir, &ix)?;
    Ok((ix, dir))
}

/// Human summary of an index.
pub fn summary(ix: &Index) -> String {
    let mut s = String::new();
    let count = |st: &str| ix.pairs.iter().filter(|r| r.status == st).count();
    s.push_str(&format!(
        "batch '{}': {} pairs, {} solved, {} reused, {} failed\n",
        ix.name,
        ix.pairs.len(),
        count("solved"),
        count("reused"),
        count("failed")
    ));
    for r in &ix.pairs {
        let what = match (&r.error, r.best_rho) {
            (Some(e), _) => format!("error: {e}"),
            (None, Some(rho)) => format!("best rho {rho:.6} N m, {} grasps", r.grasps),
            (None, None) => "no feasible grasp".into(),
        };
        s.push_str(&format!(
            "{:<40} {:<7} {:>8.2} s  {what}\n",
            r.pair, r.status, r.time_s
        ));
    }
    s
}
