//! The `graspsynth` command line: subcommands as library functions so the
//! end-to-end tests can call them.

pub mod batch;
pub mod bench;
pub mod cache;
pub mod describe;
pub mod gltf;
/// Print to stdout; a closed pipe (`graspsynth ... | head`) ends the
/// program quietly instead of panicking.
macro_rules! out {
    ($($t:tt)*) => {
        $crate::emit(&format!($($t)*))
    };
}

/// [`out!`] with a newline.
macro_rules! outln {
    ($($t:tt)*) => {
        $crate::emit(&(format!($($t)*) + "\n"))
    };
}

pub mod inspect;
pub mod merge;
pub mod render;
pub mod render_pruned;
pub mod run;
pub mod table;
pub mod view;
pub mod why;

/// A requested exit status without an error message (e.g. `solve
/// --fail-empty` on an empty table: 3). The binary exits with it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("exit status {0}")]
pub struct ExitStatus(pub i32);

/// Exit status of `solve --fail-empty` / `check --fail-empty` when nothing
/// survived (an empty table; no candidate passing every check).
pub const EXIT_EMPTY: i32 = 3;

pub use inspect::{inspect, InspectReport};

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use std::path::PathBuf;

/// Grasp synthesis by required acceleration and equilibrium-force sets.
#[derive(Debug, Parser)]
#[command(name = "graspsynth", version, about)]
pub struct Cli {
    /// Subcommand.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Print a hand's joints, fingertip positions and Jacobians, M_r and g_r.
    Inspect(InspectArgs),
    /// Solve a task: candidates, branch and bound, grasp table (table.json, table.csv).
    Solve(SolveArgs),
    /// Generate and prune the candidates of a task without solving; counts per reason, pruned.csv.
    Check(CheckArgs),
    /// Draw a grasp of a table (planar: SVG; spatial: an OBJ+MTL scene).
    Render(RenderArgs),
    /// Write a self-contained HTML page of a table's top grasps (3D scenes with three.js, pose slider, numbers; no network needed).
    View(ViewArgs),
    /// Print a starting hand description (TOML) estimated from a URDF.
    Describe(DescribeArgs),
    /// Solve a task template for every (hand, object) pair of a manifest; index.json / index.csv.
    Batch(BatchArgs),
    /// Merge the tables of `solve --shard I/N` (all N shards of one task) into the global table.
    Merge(MergeArgs),
    /// Benchmark tasks: planar ones with branch and bound vs exhaustive, 1 thread vs all; spatial ones per stage (IK runs, interference queries, solves, peak RSS) (BENCHMARKS.md).
    Bench(BenchArgs),
}

/// Arguments of `bench` (and the options of [`bench::run_bench`], which
/// needs `tasks` non-empty; `json` is the caller's to write).
#[derive(Debug, Clone, clap::Args)]
pub struct BenchArgs {
    /// Task files, planar or spatial (default: tasks/paper_case1.toml tasks/paper_case2.toml).
    pub tasks: Vec<PathBuf>,
    /// Runs per measurement (the median is reported).
    #[arg(long, default_value_t = 3)]
    pub repeat: usize,
    /// Do not run the full exhaustive evaluation (its solve count is still given, analytically).
    #[arg(long)]
    pub skip_full: bool,
    /// Also run the full exhaustive evaluation on one thread (slow).
    #[arg(long)]
    pub full_single_thread: bool,
    /// Runs of the full exhaustive evaluation.
    #[arg(long, default_value_t = 1)]
    pub full_repeat: usize,
    /// The "all threads" count (0 = every core).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Size of the grasp table (default: each task's search.top_k).
    #[arg(long)]
    pub top: Option<usize>,
    /// Repeats of the single-solver measurement.
    #[arg(long, default_value_t = 5)]
    pub solver_repeat: usize,
    /// Also write the figures as JSON (format graspsynth.bench/1).
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Subproblem 2 solvers to benchmark, comma-separated (reduced, clarabel).
    #[arg(long, value_delimiter = ',', default_value = "clarabel,reduced")]
    pub solvers: Vec<task::SolverKind>,
}

/// Arguments of `solve`.
#[derive(Debug, clap::Args)]
pub struct SolveArgs {
    /// Task file (TOML, docs/tasks.md).
    pub task: PathBuf,
    /// Size of the grasp table (default: the task's search.top_k).
    #[arg(long)]
    pub top: Option<usize>,
    /// Output directory (default out/<task name>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Worker threads (default: the task's search.threads; 0 = all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Evaluate every candidate (with early exit against the K-th best unless --no-early-exit).
    #[arg(long)]
    pub exhaustive: bool,
    /// Evaluate every Subproblem 1 to the end (reference for benchmarks).
    #[arg(long)]
    pub no_early_exit: bool,
    /// No progress line.
    #[arg(long)]
    pub quiet: bool,
    /// Subproblem 2 solver: reduced or clarabel (default: the task's
    /// search.solver, itself reduced by default).
    #[arg(long)]
    pub solver: Option<task::SolverKind>,
    /// Run both Subproblem 2 solvers on every solve (clarabel drives the
    /// search) and report the largest disagreement.
    #[arg(long)]
    pub check_solver: bool,
    /// Exit with status 3 when the table is empty (the reason is printed
    /// on stderr either way).
    #[arg(long)]
    pub fail_empty: bool,
    /// Store, per grasp, the Subproblem 2 value at every (pose, vertex
    /// pair) in table.json (`sub2_values`).
    #[arg(long)]
    pub detail: bool,
    /// Search one shard of the candidates: `I/N` (0-based I < N) or `auto/N`
    /// (I from SLURM_ARRAY_TASK_ID or JOB_COMPLETION_INDEX); `merge` the N tables.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,
    /// Seed the branch and bound with this bound (N m), e.g. the K-th best rho
    /// of a coarse run; the table is exact whenever RHO >= the true K-th best
    /// and says whether it is certified (`bound.exact`).
    #[arg(long, value_name = "RHO", allow_hyphen_values = true)]
    pub bound: Option<f64>,
    /// Run even when the plan estimates a large run (as `[limits]
    /// accept_large = true`); runs that cannot fit in memory are refused anyway.
    #[arg(long)]
    pub accept_large: bool,
    /// Also write pruned.csv next to the table: every pruned candidate with
    /// its reason, as `check` writes it, plus the candidates the search
    /// eliminated for exceeding a joint's URDF effort (`effort_limit`).
    #[arg(long)]
    pub pruned: bool,
    /// Spatial tasks: neither read nor write the candidate cache
    /// (`<out>/candidates.cache`): generate the candidates again even when
    /// an earlier `check` or `solve` of the same inputs stored them.
    #[arg(long)]
    pub no_cache: bool,
}

/// Arguments of `batch` (and the options of [`batch::run_batch`]).
#[derive(Debug, Clone, Default, clap::Args)]
pub struct BatchArgs {
    /// The manifest (TOML, docs/batch.md).
    pub manifest: PathBuf,
    /// Output directory (default: the manifest's `out`, else out/<batch name>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Worker threads per pair (0 = all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Solve every pair again, even those with a finished table.
    #[arg(long)]
    pub force: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// Arguments of `merge`.
#[derive(Debug, clap::Args)]
pub struct MergeArgs {
    /// The shards' table.json files (all N shards of one task, any order).
    #[arg(required = true)]
    pub tables: Vec<PathBuf>,
    /// Output directory of the merged table.json and table.csv.
    #[arg(long)]
    pub out: PathBuf,
}

/// Arguments of `check`.
#[derive(Debug, clap::Args)]
pub struct CheckArgs {
    /// Task file.
    pub task: PathBuf,
    /// Output directory for pruned.csv (default out/<task name>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Worker threads (0 = all).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Exit with status 3 when no candidate passes every check.
    #[arg(long)]
    pub fail_empty: bool,
    /// Print the plan only (stage sizes, memory, expected time), without
    /// generating anything.
    #[arg(long)]
    pub plan: bool,
    /// Run even when the plan estimates a large run.
    #[arg(long)]
    pub accept_large: bool,
    /// Spatial tasks: do not write the candidate cache
    /// (`<out>/candidates.cache`, which a later `solve` of the same inputs
    /// reads instead of generating again).
    #[arg(long)]
    pub no_cache: bool,
}

/// Arguments of `render`.
#[derive(Debug, clap::Args)]
#[command(group(clap::ArgGroup::new("output").required(true).args(["svg", "scene"])))]
pub struct RenderArgs {
    /// A table.json written by `solve` (with --candidate: the task file; a
    /// `.urdf`: the bare hand, see --hand and --q).
    pub table: PathBuf,
    /// Bare hand (`render HAND.urdf --scene OUT.obj`): its hand description
    /// (default: `<urdf stem>.toml` next to it, else every leaf chain).
    #[arg(long)]
    pub hand: Option<PathBuf>,
    /// Bare hand: joint values `name=value,...` (rad or m; others 0 clamped
    /// into their limits).
    #[arg(long)]
    pub q: Option<String>,
    /// Draw one candidate of a planar task as the generator checks it, at the
    /// pose where it fails, offending link(s) highlighted:
    /// `BASE:TIPS:BRANCHES` as in pruned.csv, e.g. `25:1,0:1,0`.
    #[arg(long)]
    pub candidate: Option<String>,
    /// Rank of the grasp to draw.
    #[arg(long, default_value_t = 1)]
    pub rank: usize,
    /// Write an SVG picture (planar tables).
    #[arg(long)]
    pub svg: Option<PathBuf>,
    /// Write a 3D scene (spatial tables), by extension: `.glb` binary glTF
    /// 2.0 (one scene per object pose, or only --pose; hand links, object,
    /// contacts, force arrows at the binding vertex, friction cones), else an
    /// OBJ file and its MTL next to it (same name, .mtl; one pose).
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// Object pose of the scene (index into S_B; 0 = B_r). OBJ default 0;
    /// glb default: every pose.
    #[arg(long)]
    pub pose: Option<usize>,
}

/// Arguments of `view`.
#[derive(Debug, clap::Args)]
pub struct ViewArgs {
    /// A table.json written by `solve` (or `merge`).
    pub table: PathBuf,
    /// Output directory: index.html, view.min.js, view-three-LICENSE.txt
    /// (default: `view/` next to the table).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Show only the best N grasps (default: every grasp of the table).
    #[arg(long)]
    pub top: Option<usize>,
}

/// Arguments of `inspect`.
/// `describe HAND.urdf`.
#[derive(Debug, clap::Args)]
pub struct DescribeArgs {
    /// The hand's URDF.
    pub urdf: PathBuf,
    /// Extra directories searched for `package://` URIs.
    #[arg(long = "package-path")]
    pub package_path: Vec<PathBuf>,
}

#[derive(Debug, clap::Args)]
pub struct InspectArgs {
    /// Hand URDF.
    pub urdf: PathBuf,
    /// Hand description (TOML); default: `<urdf stem>.toml` next to the URDF
    /// if present, else every leaf chain with a moving joint is a finger.
    #[arg(long)]
    pub hand: Option<PathBuf>,
    /// Joint values `name=value,...` (rad or m); others are 0 clamped into their limits.
    #[arg(long)]
    pub q: Option<String>,
    /// Gravity vector in the palm frame, m/s^2.
    #[arg(long, default_value = "0,0,-9.81", allow_hyphen_values = true)]
    pub gravity: String,
    /// Directories searched for ROS packages (`package://`), besides
    /// upward from the URDF and ROS_PACKAGE_PATH. Repeatable.
    #[arg(long = "package-path")]
    pub package_path: Vec<PathBuf>,
    /// Print JSON (format `graspsynth.inspect/1`, see docs/inspect.md).
    #[arg(long)]
    pub json: bool,
}

/// Load a hand with the command-line conventions.
pub fn load_hand_cli(
    urdf: &std::path::Path,
    hand: Option<&std::path::Path>,
    package_path: &[PathBuf],
) -> Result<model::Hand> {
    let description = match hand {
        Some(p) => Some(model::HandDesc::from_file(p)?),
        None => None,
    };
    let opts = model::LoadOptions {
        description,
        packages: model::PackagePaths::from_env().with_dirs(package_path),
        no_auto_description: false,
    };
    Ok(model::load_hand(urdf, &opts)?)
}

/// The `inspect` report of a hand (loaded as [`load_hand_cli`]) at `q`:
/// `name=value,...` assignments (rad or m) over [`inspect::default_q`],
/// gravity `g` in the palm frame (m/s^2). The CLI's and the Python
/// bindings' `inspect`.
pub fn inspect_hand(
    urdf: &std::path::Path,
    hand: Option<&std::path::Path>,
    package_path: &[PathBuf],
    q: Option<&str>,
    g: model::math::Vec3,
) -> Result<inspect::InspectReport> {
    let hand = load_hand_cli(urdf, hand, package_path)?;
    let base = inspect::default_q(&hand);
    let q = match q {
        Some(t) => model::parse_q_assignments(&hand, t, &base)?,
        None => base,
    };
    inspect::inspect(&hand, &q, g)
}

/// Run `inspect`, returning what it prints.
pub fn run_inspect(a: &InspectArgs) -> Result<String> {
    let g = inspect::parse_vec3(&a.gravity).context("--gravity")?;
    let r = inspect_hand(
        &a.urdf,
        a.hand.as_deref(),
        &a.package_path,
        a.q.as_deref(),
        g,
    )?;
    Ok(if a.json {
        serde_json::to_string_pretty(&r)? + "\n"
    } else {
        // Text mode: warnings go to stderr, the numbers to stdout.
        for w in &r.warnings {
            eprintln!("warning: {w}");
        }
        inspect::to_text(&r)
    })
}

/// Warn on stderr when a table's bound seed was too low.
fn warn_bound(t: &table::TableFile) {
    if let Some(b) = &t.bound {
        if !b.exact {
            eprintln!(
                "warning: the bound seed {} N m was too low: fewer than {} grasps at or below it, the table may miss grasps above it; rerun without --bound or with a higher seed",
                b.seed, t.top_k
            );
        }
    }
}

/// Write `text` to stdout; exit quietly (status 0) when the reader has gone.
pub fn emit(text: &str) {
    use std::io::Write;
    let mut o = std::io::stdout().lock();
    if let Err(e) = o.write_all(text.as_bytes()).and_then(|_| o.flush()) {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(0);
        }
        eprintln!("error: cannot write to stdout: {e}");
        std::process::exit(1);
    }
}

/// Entry point of the binary.
pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Inspect(a) => {
            let out = run_inspect(&a)?;
            out!("{out}");
        }
        Command::Solve(a) => {
            let args = run::RunArgs {
                task: a.task,
                top: a.top,
                threads: a.threads,
                exhaustive: a.exhaustive,
                no_early_exit: a.no_early_exit,
                out: a.out,
                progress: !a.quiet,
                solver: a.solver,
                check_solver: a.check_solver,
                detail: a.detail,
                shard: a
                    .shard
                    .as_deref()
                    .map(|t| run::parse_shard(t, |v| std::env::var(v).ok()))
                    .transpose()?,
                bound: a.bound,
                accept_large: a.accept_large,
                pruned: a.pruned,
                cache: !a.no_cache,
            };
            let (t, dir) = run::run_solve(&args)?;
            out!("{}", run::summary(&t));
            if a.pruned {
                outln!(
                    "wrote {}/table.json, table.csv and pruned.csv",
                    dir.display()
                );
            } else {
                outln!("wrote {}/table.json and table.csv", dir.display());
                let effort = t.pruned.get("effort_limit").copied().unwrap_or(0);
                if effort > 0 {
                    eprintln!(
                        "note: {effort} candidates exceeded a joint's URDF effort (effort_limit); `solve --pruned` lists them in pruned.csv"
                    );
                }
            }
            if let Some(why) = run::why_table(&t) {
                eprint!("{why}");
            }
            if a.fail_empty && t.grasps.is_empty() {
                return Err(ExitStatus(EXIT_EMPTY).into());
            }
            warn_bound(&t);
        }
        Command::Batch(a) => {
            let (ix, dir) = batch::run_batch(&a)?;
            out!("{}", batch::summary(&ix));
            outln!("wrote {}/index.json and index.csv", dir.display());
        }
        Command::Merge(a) => {
            let (t, dir) = merge::run_merge(&a.tables, &a.out)?;
            out!("{}", run::summary(&t));
            outln!(
                "merged {} shards into {}/table.json and table.csv",
                a.tables.len(),
                dir.display()
            );
            warn_bound(&t);
        }
        Command::Check(a) => {
            let args = run::RunArgs {
                task: a.task,
                threads: a.threads,
                out: a.out,
                progress: true,
                accept_large: a.accept_large,
                cache: !a.no_cache,
                ..Default::default()
            };
            if a.plan {
                out!("{}", run::run_plan(&args)?);
                return Ok(());
            }
            let c = run::run_check_full(&args)?;
            out!("{}", c.report);
            outln!("wrote {}", c.path.display());
            if let Some(why) = &c.why {
                eprint!("{why}");
            }
            if a.fail_empty && c.passing == 0 {
                return Err(ExitStatus(EXIT_EMPTY).into());
            }
        }
        Command::Describe(a) => {
            out!("{}", describe::describe(&a.urdf, &a.package_path)?);
        }
        Command::Render(a) => {
            if a.table.extension().is_some_and(|e| e == "urdf") {
                let path = a
                    .scene
                    .as_ref()
                    .context("render HAND.urdf draws a 3D scene: give --scene OUT.obj")?;
                let hand = load_hand_cli(&a.table, a.hand.as_deref(), &[])?;
                let base = inspect::default_q(&hand);
                let q = match &a.q {
                    Some(t) => model::parse_q_assignments(&hand, t, &base)?,
                    None => base,
                };
                for w in inspect::q_warnings(&hand, &q) {
                    eprintln!("warning: {w}");
                }
                let mtl = path.with_extension("mtl");
                let mtl_name = mtl
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_else(|| "scene.mtl".into());
                let (obj, mtl_text) = render::render_hand_scene(&hand, &q, &mtl_name)?;
                table::write_atomic(path, obj.as_bytes())?;
                table::write_atomic(&mtl, mtl_text.as_bytes())?;
                outln!("wrote {} and {}", path.display(), mtl.display());
                return Ok(());
            }
            if let Some(c) = &a.candidate {
                let path = a
                    .svg
                    .as_ref()
                    .context("--candidate draws an SVG: give --svg OUT.svg")?;
                let (base, tips, branches) = render_pruned::parse_candidate(c)?;
                let setup = run::load_setup(&a.table)?;
                let svg = render_pruned::render_candidate_svg(&setup, base, &tips, &branches)?;
                table::write_atomic(path, svg.as_bytes())?;
                outln!("wrote {}", path.display());
                return Ok(());
            }
            let t = render::read_table(&a.table)?;
            if let Some(path) = &a.svg {
                let svg = render::render_svg(&t, a.rank)?;
                table::write_atomic(path, svg.as_bytes())?;
                outln!("wrote {}", path.display());
            }
            if let Some(path) = a
                .scene
                .as_ref()
                .filter(|p| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("glb")))
            {
                let bytes = render::render_glb(&t, a.rank, a.pose)?;
                table::write_atomic(path, &bytes)?;
                outln!("wrote {}", path.display());
            } else if let Some(path) = &a.scene {
                let mtl = path.with_extension("mtl");
                let mtl_name = mtl
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_else(|| "scene.mtl".into());
                let (obj, mtl_text) =
                    render::render_scene(&t, a.rank, a.pose.unwrap_or(0), &mtl_name)?;
                table::write_atomic(path, obj.as_bytes())?;
                table::write_atomic(&mtl, mtl_text.as_bytes())?;
                outln!("wrote {} and {}", path.display(), mtl.display());
            }
        }
        Command::View(a) => {
            let out = match a.out {
                Some(o) => o,
                None => a
                    .table
                    .parent()
                    .map(|p| p.join("view"))
                    .unwrap_or_else(|| PathBuf::from("view")),
            };
            let w = view::write_view(&a.table, &out, a.top)?;
            outln!(
                "wrote {} ({} grasps, {:.1} MB) with {} and {}; open it in a browser (no network needed)",
                w.page.display(),
                w.grasps,
                w.bytes as f64 / 1e6,
                out.join(view::VIEWER_FILES[0]).display(),
                out.join(view::VIEWER_FILES[1]).display()
            );
        }
        Command::Bench(mut o) => {
            if o.tasks.is_empty() {
                o.tasks = vec![
                    PathBuf::from("tasks/paper_case1.toml"),
                    PathBuf::from("tasks/paper_case2.toml"),
                ];
            }
            let (report, js) = bench::run_bench(&o)?;
            out!("{report}");
            if let Some(p) = o.json {
                table::write_atomic(&p, (serde_json::to_string_pretty(&js)? + "\n").as_bytes())?;
                outln!("wrote {}", p.display());
            }
        }
    }
    Ok(())
}
