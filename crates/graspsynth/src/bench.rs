//! `bench`: how fast the planar pipeline is, against what, and how it scales
//! (issue #6). Runs each task with branch and bound, exhaustively with early
//! exit and (unless skipped) fully exhaustively, on one thread and on all
//! threads, and reports the median wall time per phase, the Subproblem 2
//! solves, solves per second, the ratios of solves and the thread speed-up;
//! then the rate of one refilled `Sub2Solver` on the first task's instances.
//!
//! Every figure is measured here except the analytic full-exhaustive solve
//! count (searched candidates x poses x acceleration vertices x force
//! vertices), which is labelled as a count.

use crate::run::load_setup;
use crate::BenchArgs;
use anyhow::{ensure, Result};
use candidates::setup::PlanarSetup;
use search::bnb::SearchStats;
use search::solve::{planar_evaluator, run_planar, Progress, RunOptions, RunOutput};
use search::sub1::PoseData;
use serde_json::{json, Value};
use std::fmt::Write;
use std::time::Instant;
use sub2::{program_size, Sub2Backend, Sub2Solver, Sub2Value};
use task::Method;

/// One measured configuration (medians over the repeats).
#[derive(Debug, Clone)]
struct Measured {
    method: &'static str,
    threads: usize,
    runs: usize,
    /// Median wall time per stage.
    t: Stages,
    total_min: f64,
    solves: usize,
    candidates: usize,
    searched: usize,
    best: Option<(usize, f64)>,
    table_key: Vec<(usize, u64)>,
}

/// Wall times of the stages of a run (s): loading the task, candidate
/// generation, the kinematic test, the search (of it, `probe`: the parallel
/// probe sweeps, branch and bound only), building the table, all of it.
#[derive(Debug, Clone, Copy)]
struct Stages {
    load: f64,
    generate: f64,
    kinematic: f64,
    search: f64,
    probe: f64,
    table: f64,
    total: f64,
}

impl Stages {
    /// The stages of one run: `load` and `total` measured around it (s),
    /// the others from its timings `tm` and search counters `st`.
    fn of_run(load: f64, tm: &search::solve::Timings, st: &SearchStats, total: f64) -> Self {
        Self {
            load,
            generate: tm.generate.as_secs_f64(),
            kinematic: tm.kinematic.as_secs_f64(),
            search: tm.search.as_secs_f64(),
            probe: st.time_probe.as_secs_f64(),
            table: tm.table.as_secs_f64(),
            total,
        }
    }

    /// The median of each stage over `runs`.
    fn median(runs: &[Stages]) -> Self {
        let m = |f: fn(&Stages) -> f64| median(runs.iter().map(f).collect());
        Self {
            load: m(|r| r.load),
            generate: m(|r| r.generate),
            kinematic: m(|r| r.kinematic),
            search: m(|r| r.search),
            probe: m(|r| r.probe),
            table: m(|r| r.table),
            total: m(|r| r.total),
        }
    }

    /// The column titles of [`Self::cells`].
    fn header() -> String {
        format!(
            "{:>7} {:>8} {:>9} {:>8} {:>7} {:>7} {:>8}",
            "load", "generate", "kinematic", "search", "(probe)", "table", "total"
        )
    }

    /// The times as report columns (s).
    fn cells(&self) -> String {
        format!(
            "{:>7.3} {:>8.3} {:>9.3} {:>8.3} {:>7.3} {:>7.3} {:>8.3}",
            self.load,
            self.generate,
            self.kinematic,
            self.search,
            self.probe,
            self.table,
            self.total
        )
    }

    /// The times as the JSON `seconds` object.
    fn to_json(self) -> Value {
        json!({
            "load": self.load,
            "generate": self.generate,
            "kinematic": self.kinematic,
            "search": self.search,
            "search_probe_sweeps": self.probe,
            "table": self.table,
            "total": self.total,
        })
    }
}

impl Measured {
    fn rate(&self) -> f64 {
        self.solves as f64 / self.t.search.max(1e-12)
    }

    fn to_json(&self) -> Value {
        let mut seconds = self.t.to_json();
        seconds["total_min"] = json!(self.total_min);
        json!({
            "method": self.method,
            "threads": self.threads,
            "runs": self.runs,
            "seconds": seconds,
            "sub2_solves": self.solves,
            "sub2_solves_per_s": self.rate(),
            "candidates_kept_geometric": self.candidates,
            "candidates_searched": self.searched,
            "best": self.best.map(|(c, r)| json!({"candidate": c, "rho": r})),
        })
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// The machine's load averages (1, 5, 15 min), from /proc/loadavg.
pub fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .ok()
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|| "unknown".into())
}

/// CPU model and clock from /proc/cpuinfo, and the core count.
pub fn machine() -> (String, String, usize) {
    let info = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let field = |k: &str| {
        info.lines()
            .find(|l| l.starts_with(k))
            .and_then(|l| l.split(':').nth(1))
            .map(|s| s.trim().to_string())
            .unwrap_or_else(|| "unknown".into())
    };
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    (field("model name"), field("cpu MHz"), cores)
}

fn run_once(path: &std::path::Path, opts: &RunOptions) -> Result<(f64, RunOutput, PlanarSetup)> {
    let t = Instant::now();
    let s = load_setup(path)?;
    let load = t.elapsed().as_secs_f64();
    let out = run_planar(&s, opts, &Progress::default())?;
    Ok((load, out, s))
}

fn measure(
    path: &std::path::Path,
    method: &'static str,
    opts: &RunOptions,
    runs: usize,
) -> Result<(Measured, RunOutput, PlanarSetup)> {
    let mut times = Vec::new();
    let mut last = None;
    let mut solves = None;
    for r in 0..runs.max(1) {
        let t = Instant::now();
        let (load, out, s) = run_once(path, opts)?;
        let total = t.elapsed().as_secs_f64();
        let st = out.search.clone().unwrap_or_default();
        // Counters are deterministic: every run must agree.
        if let Some(n) = solves {
            ensure!(n == st.sub2_total(), "solve count changed between runs");
        }
        solves = Some(st.sub2_total());
        times.push(Stages::of_run(load, &out.timings, &st, total));
        eprintln!(
            "  {} {method:<22} {} thread(s) run {}/{}: {:.3} s, {} solves",
            s.task.name,
            opts.threads,
            r + 1,
            runs.max(1),
            total,
            st.sub2_total()
        );
        last = Some((out, s));
    }
    let (out, s) = last.expect("at least one run");
    let total_min = times.iter().map(|r| r.total).fold(f64::INFINITY, f64::min);
    let m = Measured {
        method,
        threads: opts.threads,
        runs: runs.max(1),
        t: Stages::median(&times),
        total_min,
        solves: solves.unwrap_or(0),
        candidates: out.candidates.len(),
        searched: out.searched.len(),
        best: out.table.first().map(|r| (r.candidate, r.rho)),
        table_key: out
            .table
            .iter()
            .map(|r| (r.candidate, r.rho.to_bits()))
            .collect(),
    };
    Ok((m, out, s))
}

/// Per-core rate of one refilled solver on a set of instances of one layout.
#[derive(Debug, Clone)]
struct SolverRate {
    layout: String,
    size: (usize, usize),
    grasps: usize,
    solves: usize,
    infeasible: usize,
    builds: u64,
    /// Median seconds per pose-data assembly (eval.rs `compute`).
    t_pose_data: f64,
    /// Median seconds per `set_grasp` (refill).
    t_set_grasp: f64,
    /// Median seconds per solve (update_b + solve).
    t_solve: f64,
    /// The same, over the feasible solves only.
    t_feasible: f64,
    /// The same, over the infeasible solves only.
    t_infeasible: f64,
}

impl SolverRate {
    fn to_json(&self) -> Value {
        json!({
            "layout_contacts_per_finger": self.layout,
            "variables": self.size.0,
            "rows": self.size.1,
            "grasp_poses": self.grasps,
            "solves_per_repeat": self.solves,
            "infeasible_per_repeat": self.infeasible,
            "solver_builds": self.builds,
            "us_per_pose_data": self.t_pose_data * 1e6,
            "us_per_set_grasp": self.t_set_grasp * 1e6,
            "us_per_solve": self.t_solve * 1e6,
            "us_per_feasible_solve": self.t_feasible * 1e6,
            "us_per_infeasible_solve": self.t_infeasible * 1e6,
            "solves_per_s_solve_only": 1.0 / self.t_solve,
            "solves_per_s_sub1_path": self.sub1_rate(),
            "solves_per_s_probe_path": 1.0 / (self.t_pose_data + self.t_set_grasp + self.t_solve),
        })
    }

    /// Subproblem 1's path: one pose-data assembly and one refill per pose,
    /// then every vertex pair of the pose.
    fn sub1_rate(&self) -> f64 {
        let per_pose = self.solves as f64 / self.grasps.max(1) as f64;
        per_pose / (self.t_pose_data + self.t_set_grasp + per_pose * self.t_solve)
    }
}

/// Rate of a single refilled `Sub2Solver` (this thread only) on the searched
/// candidates of a run, grouped by contact layout, at most `per_layout`
/// candidates per layout (evenly spaced), every pose and vertex pair.
fn solver_rates(
    s: &PlanarSetup,
    out: &RunOutput,
    per_layout: usize,
    repeat: usize,
    backend: &Sub2Backend,
) -> Result<Vec<SolverRate>> {
    let kept: Vec<_> = out
        .searched
        .iter()
        .map(|&k| out.candidates[k].clone())
        .collect();
    let eval = planar_evaluator(s, &kept);
    let nf = s.hand.fingers.len();
    let mut layouts: Vec<(Vec<usize>, Vec<usize>)> = Vec::new();
    for (k, c) in kept.iter().enumerate() {
        let l = c.contacts_per_finger(nf);
        match layouts.iter_mut().find(|(x, _)| *x == l) {
            Some((_, v)) => v.push(k),
            None => layouts.push((l, vec![k])),
        }
    }
    layouts.sort();
    let tv = eval.vertices.clone();
    let np = tv.n_poses();
    let mut res = Vec::new();
    for (layout, ks) in layouts {
        let step = ks.len().div_ceil(per_layout.max(1)).max(1);
        let sample: Vec<usize> = ks.iter().copied().step_by(step).collect();
        let mut t_pd = Vec::new();
        let mut t_set = Vec::new();
        let mut t_solve = Vec::new();
        let mut t_feas = Vec::new();
        let mut t_inf = Vec::new();
        let mut solves = 0;
        let mut infeasible = 0;
        let mut builds = 0;
        let mut size = (0, 0);
        for _ in 0..repeat.max(1) {
            // Pose data (timed on its own).
            let t = Instant::now();
            let pds: Vec<PoseData> = sample
                .iter()
                .flat_map(|&k| (0..np).map(move |p| (k, p)))
                .map(|(k, p)| eval.compute(k, p))
                .collect();
            t_pd.push(t.elapsed().as_secs_f64() / pds.len() as f64);
            size = program_size(&pds[0].inst);
            let mut ws = Sub2Solver::with_backend(backend.clone());
            ws.set_grasp(&pds[0].inst)?;
            let mut set = 0.0;
            let mut sol = 0.0;
            let mut sol_inf = 0.0;
            solves = 0;
            infeasible = 0;
            for (i, pd) in pds.iter().enumerate() {
                let pose = i % np;
                let t = Instant::now();
                ws.set_grasp(&pd.inst)?;
                set += t.elapsed().as_secs_f64();
                for a in &tv.acc[pose] {
                    for (xi, w) in tv.force[pose].iter().enumerate() {
                        let g_r = pd.g_r_for(xi)?;
                        let t = Instant::now();
                        let v = ws.solve_value(a, w, g_r)?;
                        let dt = t.elapsed().as_secs_f64();
                        sol += dt;
                        if let Sub2Value::Infeasible = v {
                            infeasible += 1;
                            sol_inf += dt;
                        }
                        solves += 1;
                    }
                }
            }
            builds = ws.counters().builds;
            t_set.push(set / pds.len() as f64);
            t_solve.push(sol / solves as f64);
            t_feas.push((sol - sol_inf) / (solves - infeasible).max(1) as f64);
            t_inf.push(sol_inf / infeasible.max(1) as f64);
        }
        res.push(SolverRate {
            layout: format!("{layout:?}"),
            size,
            grasps: sample.len() * np,
            solves,
            infeasible,
            builds,
            t_pose_data: median(t_pd),
            t_set_grasp: median(t_set),
            t_solve: median(t_solve),
            t_feasible: median(t_feas),
            t_infeasible: median(t_inf),
        });
    }
    Ok(res)
}

/// Run the benchmark; returns the printed report and the figures as JSON.
pub fn run_bench(o: &BenchArgs) -> Result<(String, Value)> {
    ensure!(!o.tasks.is_empty(), "no task given");
    let mut planar_tasks = Vec::new();
    let mut spatial_tasks = Vec::new();
    for p in &o.tasks {
        match task::Task::from_file(p)?.file.mode {
            task::TaskMode::Spatial => spatial_tasks.push(p.clone()),
            task::TaskMode::Planar => planar_tasks.push(p.clone()),
        }
    }
    let o = &BenchArgs {
        tasks: planar_tasks,
        ..o.clone()
    };
    let (cpu, mhz, cores) = machine();
    let all = if o.threads == 0 { cores } else { o.threads };
    let mut thread_counts = vec![1];
    if all != 1 {
        thread_counts.push(all);
    }
    let load_before = load_average();
    let t_all = Instant::now();
    let mut rep = String::new();
    let mut cases_json = Vec::new();
    let mut first: Option<(PlanarSetup, RunOutput)> = None;
    let mut tables: Vec<(String, Vec<(usize, u64)>)> = Vec::new();
    let _ = writeln!(
        rep,
        "machine: {cpu}, {mhz} MHz, {cores} logical CPUs; load average before: {load_before}"
    );
    let _ = writeln!(
        rep,
        "medians of {} runs (full exhaustive: {} run(s)); times in seconds, wall clock",
        o.repeat.max(1),
        o.full_repeat.max(1)
    );
    for (path, solver) in o
        .tasks
        .iter()
        .flat_map(|p| o.solvers.iter().map(move |k| (p, *k)))
    {
        let base = RunOptions {
            method: Method::BranchAndBound,
            top_k: 1,
            threads: 1,
            record_pruned: false,
            early_exit: true,
            shard: None,
            seed: None,
            solver: search::solve::backend(solver),
            distinct: Default::default(),
            objective: Default::default(),
            effort_limits: true,
        };
        let top_k = match o.top {
            Some(k) => k,
            None => load_setup(path)?.task.file.search.top_k,
        };
        ensure!(top_k >= 1, "--top must be >= 1");
        let base = RunOptions { top_k, ..base };
        let mut rows: Vec<Measured> = Vec::new();
        let mut name = String::new();
        let mut triples = 0;
        let mut searched = 0;
        let mut shape = (0, 0, 0);
        for &th in &thread_counts {
            let bb = RunOptions {
                threads: th,
                ..base.clone()
            };
            let (m, out, s) = measure(path, "branch_and_bound", &bb, o.repeat)?;
            name = s.task.name.clone();
            triples = out.vertices.n_triples();
            searched = out.searched.len();
            shape = (
                out.vertices.n_poses(),
                out.vertices.acc.first().map_or(0, |v| v.len()),
                out.vertices.force.first().map_or(0, |v| v.len()),
            );
            rows.push(m);
            if first.is_none() {
                first = Some((s, out));
            }
            let ee = RunOptions {
                method: Method::Exhaustive,
                ..bb.clone()
            };
            rows.push(measure(path, "exhaustive_early_exit", &ee, o.repeat)?.0);
        }
        if !o.skip_full {
            for &th in &thread_counts {
                if th == 1 && all != 1 && !o.full_single_thread {
                    continue;
                }
                let full = RunOptions {
                    method: Method::Exhaustive,
                    early_exit: false,
                    threads: th,
                    ..base.clone()
                };
                rows.push(measure(path, "exhaustive_full", &full, o.full_repeat)?.0);
            }
        }
        let full_count = searched * triples;
        let key0 = rows[0].table_key.clone();
        let identical = rows.iter().all(|r| r.table_key == key0);
        let bb_solves = rows[0].solves;
        let get = |m: &str, th: usize| rows.iter().find(|r| r.method == m && r.threads == th);

        let _ = writeln!(
            rep,
            "\n== {name} ({}), Subproblem 2 solver {}: {} candidates kept by the geometric checks, {searched} searched; {} poses x {} acceleration x {} force vertices = {triples} triples; top {top_k}",
            path.display(),
            solver.name(),
            rows[0].candidates,
            shape.0,
            shape.1,
            shape.2
        );
        let _ = writeln!(
            rep,
            "{:<22} {:>3} {} {:>8} {:>11} {:>10} {:>10}",
            "method",
            "thr",
            Stages::header(),
            "min tot",
            "sub2 solves",
            "solves/s",
            "vs B&B"
        );
        for r in &rows {
            let _ = writeln!(
                rep,
                "{:<22} {:>3} {} {:>8.3} {:>11} {:>10.0} {:>9.1}x",
                r.method,
                r.threads,
                r.t.cells(),
                r.total_min,
                r.solves,
                r.rate(),
                r.solves as f64 / bb_solves.max(1) as f64
            );
        }
        let _ = writeln!(
            rep,
            "{:<22} {:>3} {:>7} {:>8} {:>9} {:>8} {:>7} {:>7} {:>8} {:>8} {:>11} {:>10} {:>9.1}x   <- COUNT, not a measurement: {searched} searched x {} x {} x {}",
            "full exhaustive count",
            "-",
            "-",
            "-",
            "-",
            "-",
            "-",
            "-",
            "-",
            "-",
            full_count,
            "-",
            full_count as f64 / bb_solves.max(1) as f64,
            shape.0,
            shape.1,
            shape.2
        );
        let _ = writeln!(
            rep,
            "(the table phase re-solves every triple of the {top_k} table rows for the per-joint worst torques: {} solves, not counted above; a measured full exhaustive run stops a candidate at its first infeasible triple, hence <= the count)",
            top_k.min(searched) * triples
        );
        let _ = writeln!(
            rep,
            "(probe): the part of the search spent in branch and bound's parallel probe sweeps; the rest of the search (first candidate, Subproblem 1 of the picked candidates; all of exhaustive with early exit) is sequential"
        );
        let floor = searched.saturating_sub(top_k) + top_k.min(searched) * triples;
        let _ = writeln!(
            rep,
            "floor of any exact search that solves >= 1 Subproblem 2 per candidate and every triple of the {top_k} table rows: {floor} solves (B&B is {:.2}x the floor)",
            bb_solves as f64 / floor.max(1) as f64
        );
        let _ = writeln!(
            rep,
            "tables identical across methods and thread counts (candidate, rho bit for bit): {}",
            if identical { "yes" } else { "NO" }
        );
        let mut speedups = Vec::new();
        if all != 1 {
            for m in [
                "branch_and_bound",
                "exhaustive_early_exit",
                "exhaustive_full",
            ] {
                if let (Some(a), Some(b)) = (get(m, 1), get(m, all)) {
                    let _ = writeln!(
                        rep,
                        "thread speed-up {m}, 1 -> {all} threads: total {:.2}x (of the fastest runs {:.2}x), search {:.2}x, generate {:.2}x",
                        a.t.total / b.t.total,
                        a.total_min / b.total_min,
                        a.t.search / b.t.search,
                        a.t.generate / b.t.generate
                    );
                    speedups.push(json!({
                        "method": m,
                        "threads": all,
                        "total": a.t.total / b.t.total,
                        "total_min": a.total_min / b.total_min,
                        "search": a.t.search / b.t.search,
                        "generate": a.t.generate / b.t.generate,
                    }));
                }
            }
        }
        if let Some((_, k0)) = tables.iter().find(|(n, _)| *n == name) {
            let same_cand = k0.len() == key0.len() && k0.iter().zip(&key0).all(|(a, b)| a.0 == b.0);
            let drho = k0
                .iter()
                .zip(&key0)
                .map(|(a, b)| (f64::from_bits(a.1) - f64::from_bits(b.1)).abs())
                .fold(0.0, f64::max);
            let _ = writeln!(
                rep,
                "vs the first solver's table: same candidates in the same order: {}; largest |delta rho| {drho:.2e} N m",
                if same_cand { "yes" } else { "NO" }
            );
        } else {
            tables.push((name.clone(), key0.clone()));
        }
        cases_json.push(json!({
            "task": name,
            "solver": solver.name(),
            "path": path.display().to_string(),
            "top_k": top_k,
            "candidates_searched": searched,
            "poses": shape.0,
            "acc_vertices": shape.1,
            "force_vertices": shape.2,
            "triples": triples,
            "runs": rows.iter().map(Measured::to_json).collect::<Vec<_>>(),
            "full_exhaustive_solve_count_analytic": full_count,
            "ratio_full_count_over_bnb": full_count as f64 / bb_solves.max(1) as f64,
            "ratio_exhaustive_early_exit_over_bnb": get("exhaustive_early_exit", 1)
                .map(|r| r.solves as f64 / bb_solves.max(1) as f64),
            "tables_identical": identical,
            "floor_solves": floor,
            "thread_speedup": speedups,
        }));
    }
    // One refilled solver, this thread only, on the first task's instances.
    let mut solver_json = Vec::new();
    for (solver, (s, out)) in o
        .solvers
        .iter()
        .filter_map(|k| first.as_ref().map(|f| (k, f)))
    {
        eprintln!(
            "  single refilled Sub2Solver ({}) on {} instances",
            solver.name(),
            s.task.name
        );
        let rates = solver_rates(
            s,
            out,
            200,
            o.solver_repeat,
            &search::solve::backend(*solver),
        )?;
        let _ = writeln!(
            rep,
            "\n== one refilled Sub2Solver ({}), one thread, {} searched candidates (<= 200 per layout, every pose and vertex pair); medians of {} repeats",
            solver.name(),
            s.task.name,
            o.solver_repeat.max(1)
        );
        let _ = writeln!(
            rep,
            "{:<10} {:>9} {:>11} {:>8} {:>8} {:>10} {:>10} {:>8} {:>8} {:>8} {:>12} {:>12} {:>12}",
            "layout",
            "size",
            "grasp-poses",
            "solves",
            "infeas",
            "pose_data",
            "set_grasp",
            "solve",
            "feas.",
            "infeas.",
            "solves/s",
            "solves/s",
            "solves/s"
        );
        let _ = writeln!(
            rep,
            "{:<10} {:>9} {:>11} {:>8} {:>8} {:>10} {:>10} {:>8} {:>12} {:>12} {:>12}",
            "",
            "vars x rows",
            "",
            "",
            "",
            "us",
            "us",
            "us",
            "solve only",
            "Sub1 path",
            "probe path"
        );
        for r in &rates {
            let _ = writeln!(
                rep,
                "{:<10} {:>9} {:>11} {:>8} {:>8} {:>10.2} {:>10.2} {:>8.2} {:>8.2} {:>8.2} {:>12.0} {:>12.0} {:>12.0}",
                r.layout,
                format!("{}x{}", r.size.0, r.size.1),
                r.grasps,
                r.solves,
                r.infeasible,
                r.t_pose_data * 1e6,
                r.t_set_grasp * 1e6,
                r.t_solve * 1e6,
                r.t_feasible * 1e6,
                r.t_infeasible * 1e6,
                1.0 / r.t_solve,
                r.sub1_rate(),
                1.0 / (r.t_pose_data + r.t_set_grasp + r.t_solve)
            );
            let mut j = r.to_json();
            j["solver"] = json!(solver.name());
            solver_json.push(j);
        }
        let _ = writeln!(
            rep,
            "(solve only: update_b + solve on the loaded grasp; Sub1 path: + one pose_data and one set_grasp per pose, amortised over its vertex pairs; probe path: pose_data + set_grasp + one solve)"
        );
    }
    let mut spatial_json = Vec::new();
    for path in &spatial_tasks {
        let (text, js) = spatial_bench(path, o, all)?;
        rep.push_str(&text);
        spatial_json.push(js);
    }
    let load_after = load_average();
    let _ = writeln!(
        rep,
        "\nload average after: {load_after}; benchmark wall time {:.1} s",
        t_all.elapsed().as_secs_f64()
    );
    let js = json!({
        "format": "graspsynth.bench/1",
        "machine": {"cpu": cpu, "mhz": mhz, "logical_cpus": cores},
        "load_average_before": load_before,
        "load_average_after": load_after,
        "repeat": o.repeat.max(1),
        "full_repeat": o.full_repeat.max(1),
        "skip_full": o.skip_full,
        "cases": cases_json,
        "single_solver": solver_json,
        "spatial": spatial_json,
    });
    Ok((rep, js))
}

/// Peak resident set size of this process since the last
/// [`reset_peak_rss`] (VmHWM, bytes), if /proc tells.
pub fn peak_rss() -> Option<u64> {
    let st = std::fs::read_to_string("/proc/self/status").ok()?;
    let l = st.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = l.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Reset the peak RSS counter (Linux >= 4.0: `5` to /proc/self/clear_refs).
/// Returns whether it could.
pub fn reset_peak_rss() -> bool {
    std::fs::write("/proc/self/clear_refs", "5").is_ok()
}

/// One spatial task, branch and bound on `threads` threads (the task's
/// table size unless `--top`), `o.repeat` runs: median wall time per stage,
/// IK runs, interference checks and finger-pair queries of the generation,
/// Subproblem 2 solves and solves per second of the search, peak RSS.
fn spatial_bench(path: &std::path::Path, o: &BenchArgs, threads: usize) -> Result<(String, Value)> {
    let mut rep = String::new();
    let mut times = Vec::new();
    let mut rss: Vec<u64> = Vec::new();
    let mut last = None;
    let mut rss_reset = true;
    let mut effort_shortcuts = 0u64;
    for r in 0..o.repeat.max(1) {
        rss_reset &= reset_peak_rss();
        let t = Instant::now();
        let s = crate::run::load_spatial_setup(path)?;
        let load = t.elapsed().as_secs_f64();
        let sp = &s.task.file.search;
        let opts = RunOptions {
            method: Method::BranchAndBound,
            top_k: o.top.unwrap_or(sp.top_k),
            threads,
            record_pruned: false,
            early_exit: true,
            solver: search::solve::backend(sp.solver),
            distinct: search::solve::DistinctMode::of(sp.distinct, s.gen.link_contact_drift),
            objective: sp.objective,
            effort_limits: sp.effort_limits,
            shard: None,
            seed: None,
        };
        ensure!(opts.top_k >= 1, "--top must be >= 1");
        let progress = Progress::default();
        let out = search::solve::run_spatial(&s, &opts, &progress)?;
        let total = t.elapsed().as_secs_f64();
        effort_shortcuts = progress
            .effort_shortcuts
            .load(std::sync::atomic::Ordering::Relaxed);
        rss.push(peak_rss().unwrap_or(0));
        let st = out.run.search.clone().unwrap_or_default();
        times.push(Stages::of_run(load, &out.run.timings, &st, total));
        eprintln!(
            "  {} branch_and_bound {threads} thread(s) run {}/{}: {:.3} s, {} solves",
            s.task.name,
            r + 1,
            o.repeat.max(1),
            total,
            st.sub2_total()
        );
        last = Some((s, out, opts.top_k));
    }
    let (s, out, top_k) = last.expect("at least one run");
    let t = Stages::median(&times);
    let st = out.run.search.clone().unwrap_or_default();
    let w = out.work;
    let solves = st.sub2_total();
    let peak = rss.iter().copied().max().unwrap_or(0);
    let _ = writeln!(
        rep,
        "\n== {} ({}), spatial, branch and bound, {threads} thread(s), top {top_k}: {} palm poses, {} contact points, {} fingers, {} object poses; {} candidates kept by the geometric checks, {} searched",
        s.task.name,
        path.display(),
        s.bases.len(),
        s.points.len(),
        s.hand.fingers.len(),
        s.poses.len(),
        out.run.candidates.len(),
        out.run.searched.len()
    );
    let _ = writeln!(
        rep,
        "{} {:>10} {:>12} {:>11} {:>11} {:>10} {:>9}",
        Stages::header(),
        "IK runs",
        "interference",
        "pair query",
        "sub2 solves",
        "solves/s",
        "peak RSS"
    );
    let _ = writeln!(
        rep,
        "{} {:>10} {:>12} {:>11} {:>11} {:>10.0} {:>8.0}M",
        t.cells(),
        w.ik_solves,
        w.interference_checks,
        w.pair_queries,
        solves,
        solves as f64 / t.search.max(1e-12),
        peak as f64 / (1024.0 * 1024.0)
    );
    let _ = writeln!(
        rep,
        "search work: {} probe sweeps; Subproblem 2 solves: first {}, probe {}, Subproblem 1 {}; {} effort-limit tests without a solve",
        st.probe_sweeps,
        st.sub2_first,
        st.sub2_probe,
        st.sub2_sub1,
        effort_shortcuts
    );
    let _ = writeln!(
        rep,
        "(IK runs: damped least squares from one seed at B_r or from the previous pose, {} targets' remaining seeds skipped by a proof of unreachability ({} boxes); interference: HandShapes::check calls, {} of them whole-hand checks reusing the per-finger and palm checks; pair query: finger/finger shape pairs given to parry; peak RSS: VmHWM of this process{})",
        w.ik_culled,
        w.reach_boxes,
        w.reused_checks,
        if rss_reset { ", reset before each run" } else { ", NOT reset between runs (cumulative)" }
    );
    let js = json!({
        "task": s.task.name,
        "path": path.display().to_string(),
        "method": "branch_and_bound",
        "threads": threads,
        "runs": o.repeat.max(1),
        "top_k": top_k,
        "palm_poses": s.bases.len(),
        "contact_points": s.points.len(),
        "fingers": s.hand.fingers.len(),
        "object_poses": s.poses.len(),
        "candidates_kept_geometric": out.run.candidates.len(),
        "candidates_searched": out.run.searched.len(),
        "seconds": t.to_json(),
        "ik_runs": w.ik_solves,
        "interference_checks": w.interference_checks,
        "finger_pair_queries": w.pair_queries,
        "whole_hand_checks_reusing": w.reused_checks,
        "ik_targets_proved_unreachable": w.ik_culled,
        "reach_proof_boxes": w.reach_boxes,
        "sub2_solves": solves,
        "sub2_solves_per_s": solves as f64 / t.search.max(1e-12),
        "probe_sweeps": st.probe_sweeps,
        "sub2_first": st.sub2_first,
        "sub2_probe": st.sub2_probe,
        "sub2_sub1": st.sub2_sub1,
        "effort_tests_without_solve": effort_shortcuts,
        "peak_rss_bytes": peak,
        "peak_rss_reset_per_run": rss_reset,
        "best": out.run.table.first().map(|r| json!({"candidate": r.candidate, "rho": r.rho})),
    });
    Ok((rep, js))
}
