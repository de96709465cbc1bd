//! `solve` and `check`.

use crate::cache::CandidateCache;
use crate::table::{
    planar_table, set_provenance, spatial_table, table_csv, write_atomic, TableFile,
};
use anyhow::{bail, Context, Result};
use candidates::candidate::PruneReason;
use candidates::setup::{planar_setup, PlanarSetup};
use candidates::spatial_setup::{spatial_setup, SpatialSetup};
use search::solve::{
    run_planar, DistinctMode, Progress, RunOptions, RunOutput, Shard, SpatialRunOutput,
};
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use std::time::Instant;
use task::{Method, Task, TaskMode};

/// Options of `solve` / `check` from the command line.
#[derive(Debug, Clone, Default)]
pub struct RunArgs {
    /// Task file.
    pub task: PathBuf,
    /// Override of `search.top_k`.
    pub top: Option<usize>,
    /// Override of `search.threads`.
    pub threads: Option<usize>,
    /// Force the exhaustive method.
    pub exhaustive: bool,
    /// Disable early exit (exhaustive: evaluate every Subproblem 1 to the end).
    pub no_early_exit: bool,
    /// Output directory (default `out/<task name>`).
    pub out: Option<PathBuf>,
    /// Show a progress line on stderr.
    pub progress: bool,
    /// Override of `search.solver` (Subproblem 2 solver).
    pub solver: Option<task::SolverKind>,
    /// Run clarabel and the reduced solver on every Subproblem 2 (clarabel's
    /// answers drive the search) and print the largest disagreement.
    pub check_solver: bool,
    /// Store every Subproblem 2 value of each grasp (`sub2_values`).
    pub detail: bool,
    /// Search only this shard of the candidates.
    pub shard: Option<Shard>,
    /// Seed of the bound (N m).
    pub bound: Option<f64>,
    /// Run even when the plan estimates a large run.
    pub accept_large: bool,
    /// `solve`: also write pruned.csv (every prune recorded, the search's
    /// effort-limit eliminations included).
    pub pruned: bool,
    /// Spatial tasks: keep the generated candidates in
    /// `<out>/candidates.cache` and let `solve` read them back when the
    /// inputs and the build are the same ([`crate::cache`]). Off by default
    /// (library, Python); the CLI turns it on unless `--no-cache`.
    pub cache: bool,
}

/// Environment variables `--shard auto/N` reads the 0-based index from, in
/// order: Slurm job arrays, Kubernetes Indexed Jobs.
pub const SHARD_INDEX_VARS: [&str; 2] = ["SLURM_ARRAY_TASK_ID", "JOB_COMPLETION_INDEX"];

/// Parse `--shard I/N` (0-based I) or `auto/N` (I from the first of
/// [`SHARD_INDEX_VARS`] set in `env`).
pub fn parse_shard(text: &str, env: impl Fn(&str) -> Option<String>) -> Result<Shard> {
    let (i, n) = text
        .split_once('/')
        .with_context(|| format!("--shard {text}: expected I/N (0-based I) or auto/N"))?;
    let n: usize = n
        .trim()
        .parse()
        .with_context(|| format!("--shard {text}: the shard count '{n}' is not a whole number"))?;
    let i: usize = if i.trim() == "auto" {
        let (var, val) = SHARD_INDEX_VARS
            .iter()
            .find_map(|v| env(v).map(|x| (*v, x)))
            .with_context(|| {
                format!(
                    "--shard {text}: none of {} is set (run as a Slurm array task or a Kubernetes Indexed Job, or give I/N)",
                    SHARD_INDEX_VARS.join(", ")
                )
            })?;
        val.trim()
            .parse()
            .with_context(|| format!("--shard {text}: {var}='{val}' is not a whole number"))?
    } else {
        i.trim().parse().with_context(|| {
            format!("--shard {text}: the shard index '{i}' is not a whole number")
        })?
    };
    Shard::new(i, n).map_err(|e| anyhow::anyhow!("--shard {text}: {e}"))
}

/// Load the task file `a.task`, accepting large task-fixed sets when
/// `a.accept_large` says so (see [`task::size::set_accept_large`]).
fn load_task(a: &RunArgs) -> Result<Task> {
    task::size::set_accept_large(a.accept_large);
    Ok(Task::from_file(&a.task)?)
}

/// Most worker threads per core a run may ask for.
pub const THREADS_PER_CORE: usize = 4;

/// The plan of a run (`check --plan`): stage sizes, memory, expected time.
pub fn run_plan(a: &RunArgs) -> Result<String> {
    let t = load_task(a)?;
    let threads = check_threads(a.threads, &t)?;
    let plan = candidates::plan::plan_task(&t, threads)?;
    Ok(plan.to_string())
}

/// Bound `--threads` / `search.threads` by what the machine can use.
fn check_threads(cli: Option<usize>, t: &Task) -> Result<usize> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let max = cores * THREADS_PER_CORE;
    let (n, what) = match cli {
        Some(n) => (n, "--threads".to_string()),
        None => (
            t.file.search.threads,
            format!("{}: key `search.threads`", t.path.display()),
        ),
    };
    if n > max {
        bail!(
            "{what} = {n}: at most {max} ({THREADS_PER_CORE} per core on this machine's {cores} cores; 0 = every core)"
        );
    }
    Ok(n)
}

/// Check a run before any work: threads and top bounded, the plan not
/// too big (or large and not accepted), the output directory writable.
/// Prints the plan on stderr for an accepted large run.
fn preflight(a: &RunArgs, t: &Task, top: Option<usize>) -> Result<PathBuf> {
    let dir = out_dir(a, &t.name);
    let threads = check_threads(a.threads, t)?;
    let plan = candidates::plan::plan_task(t, threads)?;
    plan.check_memory()?;
    if let Some(why) = plan.large() {
        if a.accept_large || t.file.limits.accept_large {
            eprintln!("note: a large run ({why}), accepted:\n{plan}");
        } else {
            bail!(
                "{}: a large run: {why}. Run `graspsynth check {} --plan` for the estimate; accept it with `[limits] accept_large = true` in the task or --accept-large",
                t.path.display(),
                t.path.display()
            );
        }
    }
    if let Some(k) = top {
        if k as f64 > plan.worst_candidates {
            bail!(
                "--top {k}: this task has at most {:.0} candidates (worst case: every option of every finger kept), so a table of {k} cannot fill; give --top <= {:.0}",
                plan.worst_candidates,
                plan.worst_candidates
            );
        }
    }
    check_out_dir(&dir)?;
    Ok(dir)
}

/// The output directory exists (or is created) and a file can be written
/// in it; checked before the work starts.
pub fn check_out_dir(dir: &Path) -> Result<()> {
    if dir.exists() && !dir.is_dir() {
        bail!(
            "--out {}: is an existing file, not a directory (the output directory receives table.json, table.csv, partial.json)",
            dir.display()
        );
    }
    std::fs::create_dir_all(dir).with_context(|| {
        format!(
            "--out {}: cannot create the output directory",
            dir.display()
        )
    })?;
    let probe = dir.join(format!(".graspsynth-write-test.{}", std::process::id()));
    std::fs::write(&probe, b"").with_context(|| {
        format!(
            "--out {}: the output directory is not writable",
            dir.display()
        )
    })?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

/// Load the planar setup of a task file.
pub fn load_setup(task: &Path) -> Result<PlanarSetup> {
    setup_of(&Task::from_file(task)?)
}

/// Load the spatial setup of a task file.
pub fn load_spatial_setup(task: &Path) -> Result<SpatialSetup> {
    spatial_setup_of(&Task::from_file(task)?)
}

/// An error naming the task file unless the loaded task is of `mode`.
fn require_mode(t: &Task, mode: TaskMode) -> Result<()> {
    if t.file.mode != mode {
        let (is, needed) = match mode {
            TaskMode::Planar => ("spatial", "planar"),
            TaskMode::Spatial => ("planar", "spatial"),
        };
        bail!(
            "{}: a {is} task (mode = \"{is}\") where a {needed} one is needed",
            t.path.display()
        );
    }
    Ok(())
}

/// The planar setup of a loaded task (an error for a spatial one).
fn setup_of(t: &Task) -> Result<PlanarSetup> {
    require_mode(t, TaskMode::Planar)?;
    Ok(planar_setup(t)?)
}

/// The spatial setup of a loaded task (an error for a planar one).
fn spatial_setup_of(t: &Task) -> Result<SpatialSetup> {
    require_mode(t, TaskMode::Spatial)?;
    Ok(spatial_setup(t)?)
}

/// Seconds between two progress lines when stderr is not a terminal.
const LOG_EVERY_S: f64 = 5.0;

/// `h:mm:ss` or `m:ss` of `s` seconds.
fn clock(s: f64) -> String {
    if !s.is_finite() {
        return "?".into();
    }
    let t = s.round() as u64;
    if t >= 3600 {
        format!("{}:{:02}:{:02}", t / 3600, t / 60 % 60, t % 60)
    } else {
        format!("{}:{:02}", t / 60, t % 60)
    }
}

/// Seconds of a stage before its rate and ETA are shown.
const MIN_RATE_S: f64 = 0.5;

/// One progress line (non-terminal output): stage, done / total, rate and
/// ETA from the stage's own start.
fn progress_line(run_s: f64, w: &candidates::progress::WorkSnapshot, stage_s: f64) -> String {
    if w.total == 0 {
        return format!("[{}] {}", clock(run_s), w.label);
    }
    // A rate over less than MIN_RATE_S of the stage says nothing (a stage
    // whose first items were counted within microseconds of its start
    // printed rates of 10^9/s): "?" until then.
    let (rate, eta) = if w.done == 0 || stage_s < MIN_RATE_S {
        ("?".to_string(), f64::NAN)
    } else {
        let r = w.done as f64 / stage_s;
        (format!("{r:.1}"), (w.total - w.done) as f64 / r)
    };
    format!(
        "[{}] {}: {}/{} ({:.1} %), {rate}/s, ETA {}",
        clock(run_s),
        w.label,
        w.done,
        w.total,
        100.0 * w.done as f64 / w.total as f64,
        clock(eta)
    )
}

/// Run `f` with a progress display of `progress.work` on stderr: a bar
/// (total, rate, ETA per stage) on a terminal, else one line every
/// [`LOG_EVERY_S`] seconds (and one per new stage) for batch logs.
fn with_progress<T>(show: bool, progress: &Progress, f: impl FnOnce() -> T) -> T {
    use std::io::IsTerminal;
    if !show {
        return f();
    }
    let tty = std::io::stderr().is_terminal();
    let bar_style = indicatif::ProgressStyle::with_template(
        "[{prefix}] {msg} [{wide_bar}] {human_pos}/{human_len} {per_sec} ETA {eta}",
    )
    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
    let spin_style = indicatif::ProgressStyle::with_template("{spinner} [{prefix}] {msg}")
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_spinner());
    let done = std::sync::atomic::AtomicBool::new(false);
    let t0 = Instant::now();
    std::thread::scope(|sc| {
        sc.spawn(|| {
            let bar = tty.then(indicatif::ProgressBar::new_spinner);
            let mut epoch = u64::MAX;
            let mut stage_t = Instant::now();
            let mut last_line = Instant::now();
            while !done.load(Ordering::Relaxed) {
                let w = progress.work.snapshot();
                let new_stage = w.epoch != epoch;
                if new_stage {
                    epoch = w.epoch;
                    stage_t = Instant::now();
                }
                match &bar {
                    Some(b) => {
                        if new_stage {
                            b.reset();
                            b.set_style(if w.total > 0 {
                                bar_style.clone()
                            } else {
                                spin_style.clone()
                            });
                            b.set_length(w.total);
                            b.set_message(w.label);
                        }
                        b.set_prefix(clock(t0.elapsed().as_secs_f64()));
                        b.set_position(w.done);
                        if w.total == 0 {
                            b.tick();
                        }
                    }
                    None => {
                        if (new_stage && w.epoch > 0)
                            || last_line.elapsed().as_secs_f64() >= LOG_EVERY_S
                        {
                            eprintln!(
                                "{}",
                                progress_line(
                                    t0.elapsed().as_secs_f64(),
                                    &w,
                                    stage_t.elapsed().as_secs_f64()
                                )
                            );
                            last_line = Instant::now();
                        }
                    }
                }
                std::thread::sleep(std::time::Duration::from_millis(100));
            }
            if let Some(b) = bar {
                b.finish_and_clear();
            }
        });
        let r = f();
        done.store(true, Ordering::Relaxed);
        r
    })
}

/// Run `solve` on the task file `a.task`: returns the table and where it
/// was written.
pub fn run_solve(a: &RunArgs) -> Result<(TableFile, PathBuf)> {
    run_solve_task(&load_task(a)?, a)
}

/// Run `solve` on a loaded task (`a.task` is not read: `t.path` names the
/// task in messages and in the table, and its file is hashed into the
/// fingerprint). Writes table.json / table.csv into the output directory
/// and returns the table and that directory. One path for the CLI and the
/// Python bindings.
pub fn run_solve_task(t: &Task, a: &RunArgs) -> Result<(TableFile, PathBuf)> {
    match t.file.mode {
        TaskMode::Planar => solve_mode(t, a, setup_of),
        TaskMode::Spatial => solve_mode(t, a, spatial_setup_of),
    }
}

/// What `solve` and `check` do differently per task mode: the setup (this
/// type), the search and its output, the table and pruned.csv.
trait ModeSetup {
    /// The search's output.
    type Out: Send + 'static;
    /// The task.
    fn task(&self) -> &Task;
    /// The hand.
    fn hand(&self) -> &model::Hand;
    /// Everything the setup warns about.
    fn warnings(&self) -> Vec<String>;
    /// Largest contact drift (m) under which two candidates are the same
    /// grasp (`search.distinct = "contacts"`).
    fn drift(&self) -> f64;
    /// Generate (or read the candidate cache `cache`, spatial tasks), prune
    /// and search.
    fn search(
        &self,
        opts: &RunOptions,
        progress: &Progress,
        cache: &CandidateCache,
    ) -> Result<Self::Out>;
    /// The run's output of the candidates and the search.
    fn run(out: &Self::Out) -> &RunOutput;
    /// The table of a run (`method`, table size `top_k`, `total` seconds).
    fn table(&self, out: &Self::Out, method: &str, top_k: usize, total: f64) -> TableFile;
    /// The evaluator of the run's candidates (`--detail`).
    fn evaluator<'e>(&'e self, out: &'e Self::Out) -> search::eval::GraspEvaluator<'e>;
    /// pruned.csv of a run that recorded its prunes.
    fn pruned_csv(&self, out: &Self::Out) -> String;
}

/// The methods of [`ModeSetup`] that every mode's setup implements alike:
/// its `task` and `hand` fields and its own `warnings`.
macro_rules! setup_fields {
    () => {
        fn task(&self) -> &Task {
            &self.task
        }
        fn hand(&self) -> &model::Hand {
            &self.hand
        }
        fn warnings(&self) -> Vec<String> {
            Self::warnings(self)
        }
    };
}

impl ModeSetup for PlanarSetup {
    type Out = RunOutput;
    setup_fields!();
    fn drift(&self) -> f64 {
        0.005
    }
    fn search(
        &self,
        opts: &RunOptions,
        progress: &Progress,
        _: &CandidateCache,
    ) -> Result<RunOutput> {
        Ok(run_planar(self, opts, progress)?)
    }
    fn run(out: &RunOutput) -> &RunOutput {
        out
    }
    fn table(&self, out: &RunOutput, method: &str, top_k: usize, total: f64) -> TableFile {
        planar_table(self, out, method, top_k, total)
    }
    fn evaluator<'e>(&'e self, out: &'e RunOutput) -> search::eval::GraspEvaluator<'e> {
        search::solve::planar_evaluator(self, &out.candidates)
    }
    fn pruned_csv(&self, out: &RunOutput) -> String {
        planar_pruned_csv(self, out)
    }
}

impl ModeSetup for SpatialSetup {
    type Out = SpatialRunOutput;
    setup_fields!();
    fn drift(&self) -> f64 {
        self.gen.link_contact_drift
    }
    fn search(
        &self,
        opts: &RunOptions,
        progress: &Progress,
        cache: &CandidateCache,
    ) -> Result<SpatialRunOutput> {
        Ok(search::solve::run_spatial_with(
            self,
            opts,
            progress,
            |work| cache.generate(self, opts.record_pruned, work).0,
        )?)
    }
    fn run(out: &SpatialRunOutput) -> &RunOutput {
        &out.run
    }
    fn table(&self, out: &SpatialRunOutput, method: &str, top_k: usize, total: f64) -> TableFile {
        spatial_table(self, out, method, top_k, total)
    }
    fn evaluator<'e>(&'e self, out: &'e SpatialRunOutput) -> search::eval::GraspEvaluator<'e> {
        search::solve::spatial_evaluator(self, &out.run.candidates)
    }
    fn pruned_csv(&self, out: &SpatialRunOutput) -> String {
        spatial_pruned_csv(self, out, PRUNED_FINGER_ROWS_CAP).0
    }
}

/// `solve` of a task whose setup `setup` makes.
fn solve_mode<S: ModeSetup>(
    t: &Task,
    a: &RunArgs,
    setup: fn(&Task) -> Result<S>,
) -> Result<(TableFile, PathBuf)> {
    let t0 = Instant::now();
    let dir = preflight(a, t, a.top)?;
    let s = setup(t)?;
    print_warnings(&s.warnings());
    let (opts, check) = solve_options(a, &s.task().file.search, s.drift())?;
    let cache = candidate_cache(a, s.task(), s.hand(), &dir, !opts.record_pruned)?;
    let progress = checkpointing(&dir);
    let out = with_progress(a.progress, &progress, || s.search(&opts, &progress, &cache))?;
    report_check(&check);
    let total = t0.elapsed().as_secs_f64();
    let table = s.table(&out, method_name(opts.method), opts.top_k, total);
    let finish = Finish {
        a,
        dir,
        task: s.task(),
        hand: s.hand(),
        opts: &opts,
        out: S::run(&out),
    };
    let r = finish.write(table, || s.evaluator(&out), || s.pruned_csv(&out));
    drop_aside(out);
    r
}

/// The part of `check` common to both modes: the output directory, the
/// setup (made by `setup`) and the run of the generator and the geometric
/// checks.
fn check_mode<S: ModeSetup>(
    t: &Task,
    a: &RunArgs,
    setup: fn(&Task) -> Result<S>,
) -> Result<(PathBuf, S, S::Out)> {
    let dir = preflight(a, t, None)?;
    let s = setup(t)?;
    print_warnings(&s.warnings());
    let opts = check_options(a, &s.task().file.search);
    let cache = candidate_cache(a, s.task(), s.hand(), &dir, false)?;
    let progress = Progress::default();
    let out = with_progress(a.progress, &progress, || s.search(&opts, &progress, &cache))?;
    Ok((dir, s, out))
}

/// The candidate cache of a run ([`crate::cache`]): `dir/candidates.cache`
/// for a spatial task when `a.cache` is set (else off); `read`: the run may
/// use a stored generation.
fn candidate_cache(
    a: &RunArgs,
    t: &Task,
    hand: &model::Hand,
    dir: &Path,
    read: bool,
) -> Result<CandidateCache> {
    if !a.cache || t.file.mode != TaskMode::Spatial {
        return Ok(CandidateCache::off());
    }
    let fingerprint = task::fingerprint(&candidates::setup::input_files(t, hand)?);
    Ok(CandidateCache::at(dir, &fingerprint, read, a.progress))
}

/// Frees a run's output (every candidate's poses and contacts: tens of
/// thousands of small allocations) on another thread, so the caller does
/// not wait for it (about 10 ms of Case I's 0.3 s); nothing reads it again.
fn drop_aside<T: Send + 'static>(x: T) {
    // If no thread can be started, `x` is dropped here with the closure.
    let _ = std::thread::Builder::new()
        .name("drop".into())
        .spawn(move || drop(x));
}

/// The common end of `solve` in both modes, once the table is made.
struct Finish<'r> {
    a: &'r RunArgs,
    dir: PathBuf,
    task: &'r Task,
    hand: &'r model::Hand,
    opts: &'r RunOptions,
    out: &'r RunOutput,
}

impl Finish<'_> {
    /// Provenance, distinct-grasp identities, `--detail` (Subproblem 2 at
    /// every triple, by the evaluator `eval` gives), table.json / table.csv,
    /// and `--pruned`'s pruned.csv (text from `pruned`), written atomically.
    fn write<'e>(
        self,
        mut table: TableFile,
        eval: impl FnOnce() -> search::eval::GraspEvaluator<'e>,
        pruned: impl FnOnce() -> String,
    ) -> Result<(TableFile, PathBuf)> {
        set_provenance(&mut table, self.task, self.hand)?;
        identify(&mut table, self.opts, self.out);
        if self.a.detail {
            add_detail(&mut table, self.out, &eval(), &self.opts.solver)?;
        }
        write_table(&self.dir, &table)?;
        if self.a.pruned {
            write_atomic(&self.dir.join("pruned.csv"), pruned().as_bytes())
                .context("pruned.csv")?;
        }
        Ok((table, self.dir))
    }
}

/// `--detail`: the Subproblem 2 value at every vertex triple of each grasp.
fn add_detail(
    table: &mut TableFile,
    out: &RunOutput,
    eval: &search::eval::GraspEvaluator<'_>,
    solver: &sub2::Sub2Backend,
) -> Result<()> {
    for (g, row) in table.grasps.iter_mut().zip(&out.table) {
        g.sub2_values = Some(search::solve::sub2_values(
            eval,
            row.candidate,
            solver.clone(),
        )?);
    }
    Ok(())
}

/// The shard's identity and the bound seed's certificate of a run's table.
fn identify(table: &mut TableFile, opts: &RunOptions, out: &RunOutput) {
    if let Some(sh) = opts.shard {
        table.shard = Some(crate::table::ShardOut {
            index: sh.index,
            count: sh.count,
            searched: out.part.len(),
            candidates: out.table.iter().map(|r| r.candidate).collect(),
            groups: out.table.iter().map(|r| r.group).collect(),
        });
    }
    if let Some(seed) = opts.seed {
        let by_seed = out.search.as_ref().map_or(0, |s| s.pruned_by_seed);
        table.bound = Some(crate::table::BoundOut {
            seed,
            exact: search::bnb::seed_exact(kth(table), seed, by_seed),
        });
    }
}

/// The K-th best rho of a full table.
pub(crate) fn kth(t: &TableFile) -> Option<f64> {
    (t.grasps.len() == t.top_k && t.top_k > 0).then(|| t.grasps[t.top_k - 1].rho)
}

/// The output directory of a run: `--out` or `out/<task name>`.
fn out_dir(a: &RunArgs, name: &str) -> PathBuf {
    a.out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(name))
}

/// Progress that checkpoints the search's table to `dir/partial.json`.
fn checkpointing(dir: &Path) -> Progress {
    Progress {
        checkpoint: Some(dir.join("partial.json")),
        ..Progress::default()
    }
}

fn method_name(m: Method) -> &'static str {
    match m {
        Method::BranchAndBound => "branch_and_bound",
        Method::Exhaustive => "exhaustive",
    }
}

/// Write table.json and table.csv atomically; the finished table replaces
/// the run's checkpoint (partial.json).
pub fn write_table(dir: &Path, table: &TableFile) -> Result<()> {
    write_atomic(
        &dir.join("table.json"),
        (serde_json::to_string_pretty(table)? + "\n").as_bytes(),
    )?;
    write_atomic(&dir.join("table.csv"), table_csv(table).as_bytes())?;
    let partial = dir.join("partial.json");
    if partial.exists() {
        std::fs::remove_file(&partial)
            .with_context(|| format!("cannot remove {}", partial.display()))?;
    }
    Ok(())
}

/// The Subproblem 2 backend of a `solve`: `--check-solver` (both solvers,
/// clarabel drives, the comparison accumulated in the returned
/// [`sub2::SolverCheck`]), else `--solver`, else the task's `search.solver`.
fn solver_of(
    a: &RunArgs,
    sp: &task::SearchSpec,
) -> (sub2::Sub2Backend, Option<std::sync::Arc<sub2::SolverCheck>>) {
    if a.check_solver {
        let c = std::sync::Arc::new(sub2::SolverCheck::default());
        (sub2::Sub2Backend::Check(c.clone()), Some(c))
    } else {
        (search::solve::backend(a.solver.unwrap_or(sp.solver)), None)
    }
}

/// The run options of `solve` (both modes): the task's `[search]` with the
/// command line's overrides, the distinct-grasp drift `drift` (m), and the
/// solver cross-check to report when `--check-solver` is given (it is
/// honoured in both modes; issue 11 found it ignored on spatial tasks).
fn solve_options(
    a: &RunArgs,
    sp: &task::SearchSpec,
    drift: f64,
) -> Result<(RunOptions, Option<std::sync::Arc<sub2::SolverCheck>>)> {
    let (solver, check) = solver_of(a, sp);
    let opts = RunOptions {
        method: if a.exhaustive {
            Method::Exhaustive
        } else {
            sp.method
        },
        top_k: a.top.unwrap_or(sp.top_k),
        threads: a.threads.unwrap_or(sp.threads),
        record_pruned: a.pruned,
        early_exit: !a.no_early_exit,
        solver,
        distinct: DistinctMode::of(sp.distinct, drift),
        objective: sp.objective,
        effort_limits: sp.effort_limits,
        shard: a.shard,
        seed: a.bound,
    };
    anyhow::ensure!(opts.top_k >= 1, "--top must be >= 1");
    Ok((opts, check))
}

/// Print the `--check-solver` comparison, if one ran.
fn report_check(check: &Option<std::sync::Arc<sub2::SolverCheck>>) {
    if let Some(c) = check {
        crate::emit(&format!("{}\n", c.report()));
    }
}

/// The "why" explanation of a table shorter than K (None when full).
pub fn why_table(t: &TableFile) -> Option<String> {
    crate::why::explain(&crate::why::WhyInput {
        mode: &t.mode,
        generation: t.generation.as_ref(),
        counts: &t.counts,
        pruned: &t.pruned,
        search: &t.search,
        rows: Some(t.grasps.len()),
        top_k: t.top_k,
        mu: t.mu,
    })
}

/// Print the warnings of a run on stderr, once each.
fn print_warnings(w: &[String]) {
    for x in w {
        eprintln!("warning: {x}");
    }
}

/// Human summary of a table.
pub fn summary(t: &TableFile) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "task '{}' ({}), method {}",
        t.task_name, t.mode, t.method
    );
    let _ = writeln!(
        s,
        "candidates: {} considered, {} kept by the geometric checks, {} searched",
        t.counts["considered"], t.counts["kept_geometric"], t.counts["searched"]
    );
    if let Some(g) = &t.generation {
        let _ = writeln!(s, "{}", crate::table::generation_summary(g));
    }
    let pr: Vec<String> = t
        .pruned
        .iter()
        .filter(|(_, v)| **v > 0)
        .map(|(k, v)| format!("{k} {v}"))
        .collect();
    let _ = writeln!(s, "pruned: {}", pr.join(", "));
    if let Some(n) = t.search.get("sub2_total") {
        let _ = writeln!(
            s,
            "Subproblem 2 solves: {n} (first {}, probe {}, Subproblem 1 {}), {} probe sweeps",
            t.search["sub2_first"],
            t.search["sub2_probe"],
            t.search["sub2_sub1"],
            t.search["probe_sweeps"]
        );
    }
    let ts = &t.timings_s;
    let _ = writeln!(
        s,
        "wall time: {:.3} s (generate {:.3}, kinematic {:.3}, search {:.3}, table {:.3})",
        ts["total"], ts["generate"], ts["kinematic"], ts["search"], ts["table"]
    );
    for g in &t.grasps {
        let base = if t.mode == "spatial" {
            format!(
                "base #{} ({:.3}, {:.3}, {:.3})",
                g.base_index, g.base[0], g.base[1], g.base[2]
            )
        } else {
            format!("base ({:.3}, {:.3})", g.base[0], g.base[1])
        };
        let _ = writeln!(
            s,
            "#{:<3} rho = {:.6} N m  {}  tips {:?}  contacts/finger {:?}{}{}  binding pose {} acc {} force {}",
            g.rank,
            g.rho,
            base,
            g.tips,
            g.contacts_per_finger,
            if g.enveloping { " (enveloping)" } else { "" },
            if g.same_grasp > 1 {
                format!(" ({} candidates)", g.same_grasp)
            } else {
                String::new()
            },
            g.binding.pose,
            g.binding.acc,
            g.binding.force
        );
    }
    s
}

/// Run options of `check`: generate and prune only (no search), records kept.
fn check_options(a: &RunArgs, sp: &task::SearchSpec) -> RunOptions {
    RunOptions {
        method: Method::BranchAndBound,
        top_k: 0,
        threads: a.threads.unwrap_or(sp.threads),
        record_pruned: true,
        early_exit: true,
        solver: search::solve::backend(sp.solver),
        distinct: DistinctMode::of(sp.distinct, 0.005),
        objective: sp.objective,
        effort_limits: sp.effort_limits,
        shard: None,
        seed: None,
    }
}

/// What `check` found.
#[derive(Debug, Clone)]
pub struct CheckOutput {
    /// The printed report (stdout).
    pub report: String,
    /// Where pruned.csv went.
    pub path: PathBuf,
    /// Candidates passing every check (the kinematic test included).
    pub passing: usize,
    /// Why none pass (stderr), when none does.
    pub why: Option<String>,
}

/// Run `check`: counts per reason per pose and pruned.csv. Returns the
/// printed report and the path of pruned.csv.
pub fn run_check(a: &RunArgs) -> Result<(String, PathBuf)> {
    let c = run_check_full(a)?;
    Ok((c.report, c.path))
}

/// The "why" of a check that leaves no candidate.
fn why_check(
    mode: &str,
    generation: Option<&serde_json::Value>,
    out: &RunOutput,
    mu: f64,
) -> Option<String> {
    let (counts, pruned, search, _) = crate::table::run_maps(out, 0.0);
    crate::why::explain(&crate::why::WhyInput {
        mode,
        generation,
        counts: &counts,
        pruned: &pruned,
        search: &search,
        rows: None,
        top_k: 1,
        mu,
    })
}

/// Run `check` on the task file `a.task` (see [`CheckOutput`]).
pub fn run_check_full(a: &RunArgs) -> Result<CheckOutput> {
    run_check_task(&load_task(a)?, a)
}

/// Run `check` on a loaded task (as [`run_solve_task`]: `a.task` is not
/// read). Writes pruned.csv into the output directory.
pub fn run_check_task(t: &Task, a: &RunArgs) -> Result<CheckOutput> {
    if t.file.mode == TaskMode::Spatial {
        return run_check_spatial(t, a);
    }
    let (dir, s, out) = check_mode(t, a, setup_of)?;
    use std::fmt::Write;
    let mut r = String::new();
    let _ = writeln!(
        r,
        "task '{}': {} base poses, {} candidates considered (base x tip assignment x IK branch), {} pass every check",
        s.task.name,
        out.gen.bases,
        out.gen.considered,
        out.searched.len()
    );
    let _ = write!(r, "{:<10}", "pose");
    for reason in PruneReason::ALL.iter().take(7) {
        let _ = write!(r, " {:>24}", reason.name());
    }
    let _ = writeln!(r);
    for (i, row) in out.gen.pruned.iter().enumerate() {
        let _ = write!(
            r,
            "{:<10}",
            if i == 0 {
                "0 (B_r)".to_string()
            } else {
                i.to_string()
            }
        );
        for v in row.iter().take(7) {
            let _ = write!(r, " {v:>24}");
        }
        let _ = writeln!(r);
    }
    let _ = write!(r, "{:<10}", "total");
    for reason in PruneReason::ALL.iter().take(7) {
        let _ = write!(r, " {:>24}", out.gen.total(*reason));
    }
    let _ = writeln!(r);
    r += &effort_note(&s.task.file.search, &s.hand);
    let path = dir.join("pruned.csv");
    write_atomic(&path, planar_pruned_csv(&s, &out).as_bytes()).context("pruned.csv")?;
    Ok(CheckOutput {
        report: r,
        path,
        passing: out.searched.len(),
        why: why_check("planar", None, &out, s.mu),
    })
}

/// The planar pruned.csv (docs/table.md): one row per pruned candidate
/// recorded by the run, sorted by base, tips and branches.
fn planar_pruned_csv(s: &PlanarSetup, out: &RunOutput) -> String {
    use std::fmt::Write;
    let mut csv =
        String::from("base_index,base_x,base_y,base_theta,tips,branches,reason,pose,detail\n");
    let mut recs = out.pruned.clone();
    recs.sort_by(|a, b| {
        (a.base_index, &a.tips, &a.branches).cmp(&(b.base_index, &b.tips, &b.branches))
    });
    for p in &recs {
        let b = s.problem.bases[p.base_index];
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{},\"{}\"",
            p.base_index,
            b[0],
            b[1],
            b[2],
            p.tips
                .iter()
                .map(|t| t.to_string())
                .collect::<Vec<_>>()
                .join(" "),
            p.branches
                .iter()
                .map(|t| t.to_string())
                .collect::<Vec<_>>()
                .join(" "),
            p.reason.name(),
            p.pose,
            p.detail.replace('"', "'")
        );
    }
    csv
}

/// `check`'s line on effort limits (empty when the task has none): they
/// need Subproblem 1, which `check` does not solve; `solve --pruned` lists
/// the candidates they eliminate.
fn effort_note(sp: &task::SearchSpec, hand: &model::Hand) -> String {
    // A coordinate has a limit where its weight 1 / effort is positive (the
    // search's own test; the non-strict weights never fail).
    let limited =
        search::solve::effort_weights(hand, false).is_ok_and(|w| w.iter().any(|&x| x > 0.0));
    if sp.effort_limits && limited {
        "effort limits (search.effort_limits): not tested by check (they need Subproblem 1); `solve --pruned` lists the candidates they eliminate (reason effort_limit) in pruned.csv\n".into()
    } else {
        String::new()
    }
}

/// Rows of pruned.csv listed at most for per-finger rejections (the rest
/// are counted in a last `omitted` row).
pub const PRUNED_FINGER_ROWS_CAP: usize = 20_000;

/// `check` of a spatial task: the generator's stage counts, the kinematic
/// test, and pruned.csv (combinations pruned by finger/finger, the final
/// check or the kinematic test).
fn run_check_spatial(t: &Task, a: &RunArgs) -> Result<CheckOutput> {
    let (dir, s, out) = check_mode(t, a, spatial_setup_of)?;
    use std::fmt::Write;
    let mut r = String::new();
    let g = serde_json::to_value(&out.report)?;
    let _ = writeln!(
        r,
        "task '{}': {} palm poses, {} contact candidates, {} object poses",
        s.task.name,
        s.bases.len(),
        s.points.len(),
        s.poses.len()
    );
    let _ = writeln!(r, "{}", crate::table::generation_summary(&g));
    let _ = writeln!(
        r,
        "kinematic test: {} of {} candidates pass (G^T a in the range of J at every pose)",
        out.run.searched.len(),
        out.run.candidates.len()
    );
    r += &effort_note(&s.task.file.search, &s.hand);
    let (csv, listed, total) = spatial_pruned_csv(&s, &out, PRUNED_FINGER_ROWS_CAP);
    if listed < total {
        let _ = writeln!(
            r,
            "pruned.csv: {listed} of {total} per-finger rejections listed (cap {PRUNED_FINGER_ROWS_CAP}; the last row counts the rest)"
        );
    }
    let path = dir.join("pruned.csv");
    write_atomic(&path, csv.as_bytes()).context("pruned.csv")?;
    Ok(CheckOutput {
        report: r,
        path,
        passing: out.run.searched.len(),
        why: why_check("spatial", Some(&g), &out.run, s.mu),
    })
}

/// The header of a spatial pruned.csv (docs/table.md).
pub const SPATIAL_PRUNED_HEADER: &str = "level,base_index,base_x,base_y,base_z,base_roll,base_pitch,base_yaw,finger,point,branch,tips,branches,reason,pose,detail";

/// The spatial pruned.csv: palm rejections (`palm`), per-finger rejections
/// (`finger`, at most `cap` rows, then one `omitted` row counting the rest)
/// and pruned combinations (`candidate`), each sorted by palm pose. Returns
/// the text, the per-finger rows listed and the per-finger rejections in all.
pub fn spatial_pruned_csv(
    s: &SpatialSetup,
    out: &search::solve::SpatialRunOutput,
    cap: usize,
) -> (String, usize, usize) {
    use std::fmt::Write;
    let mut csv = String::from(SPATIAL_PRUNED_HEADER);
    csv.push('\n');
    let join = |v: &[usize]| {
        v.iter()
            .map(|t| t.to_string())
            .collect::<Vec<_>>()
            .join(" ")
    };
    let base = |bi: usize| {
        crate::table::pose6(&s.bases[bi])
            .iter()
            .map(|v| v.to_string())
            .collect::<Vec<_>>()
            .join(",")
    };
    let opt = |v: Option<usize>| v.map(|x| x.to_string()).unwrap_or_default();
    let mut fr = out.finger_pruned.clone();
    fr.sort_by_key(|p| (p.base_index, p.finger, p.point, p.branch, p.pose));
    let mut listed = 0usize;
    let mut total = 0usize;
    for p in &fr {
        let level = if p.finger.is_none() { "palm" } else { "finger" };
        if level == "finger" {
            total += 1;
            if listed >= cap {
                continue;
            }
            listed += 1;
        }
        let _ = writeln!(
            csv,
            "{level},{},{},{},{},{},,,{},{},",
            p.base_index,
            base(p.base_index),
            p.finger
                .map(|f| s.hand.fingers[f].name.as_str())
                .unwrap_or(""),
            opt(p.point),
            opt(p.branch.map(|b| b as usize)),
            p.reason,
            p.pose
        );
    }
    if listed < total {
        let _ = writeln!(
            csv,
            "omitted,,,,,,,,,,,,,omitted,,\"{} more per-finger rejections not listed (cap {cap})\"",
            total - listed
        );
    }
    let mut recs = out.run.pruned.clone();
    recs.sort_by(|a, b| {
        (a.base_index, &a.tips, &a.branches).cmp(&(b.base_index, &b.tips, &b.branches))
    });
    for p in &recs {
        let br: Vec<usize> = p.branches.iter().map(|&b| b as usize).collect();
        let _ = writeln!(
            csv,
            "candidate,{},{},,,,{},{},{},{},\"{}\"",
            p.base_index,
            base(p.base_index),
            join(&p.tips),
            join(&br),
            p.reason.name(),
            p.pose,
            p.detail.replace('"', "'")
        );
    }
    (csv, listed, total)
}

#[cfg(test)]
mod tests {
    use super::*;
    use candidates::progress::WorkSnapshot;

    #[test]
    fn progress_line_rate_and_eta() {
        let w = WorkSnapshot {
            label: "generation: palm poses x fingers",
            epoch: 1,
            total: 400,
            done: 100,
        };
        // 100 items in 20 s: 5/s; 300 left: 60 s.
        assert_eq!(
            progress_line(75.0, &w, 20.0),
            "[1:15] generation: palm poses x fingers: 100/400 (25.0 %), 5.0/s, ETA 1:00"
        );
        let w0 = WorkSnapshot { done: 0, ..w };
        assert!(progress_line(1.0, &w0, 1.0).ends_with("ETA ?"));
        // 342 items 3 us into the stage: no rate yet (was 114000000.0/s).
        let early = WorkSnapshot { done: 342, ..w };
        assert_eq!(
            progress_line(75.0, &early, 3e-6),
            "[1:15] generation: palm poses x fingers: 342/400 (85.5 %), ?/s, ETA ?"
        );
        let spin = WorkSnapshot { total: 0, ..w };
        assert_eq!(
            progress_line(3661.0, &spin, 1.0),
            "[1:01:01] generation: palm poses x fingers"
        );
    }
}
