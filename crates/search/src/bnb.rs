//! The paper's branch and bound (Watanabe & Yoshikawa, §4.1, steps 1-7),
//! exact, with top-K tables, early exit, parallel probe sweeps and exhaustive
//! reference modes.
//!
//! # Procedure ([`branch_and_bound`])
//!
//! 1. LIST = all candidates given by the [`Evaluator`] (step 1's geometric
//!    filtering is the caller's job).
//! 2. Full Subproblem 1 on the live candidate with the lowest index; if it is
//!    infeasible, eliminate it and repeat.
//! 3. Its rho enters the table; its binding triple `(I, j, xi)` becomes the
//!    probe.
//! 4. Probe sweep (parallel, rayon, one [`Sub2Solver`] per worker): Subproblem
//!    2 at the probe triple on every live unevaluated candidate; infeasible →
//!    eliminated; the value raises the candidate's lower bound; candidates
//!    whose lower bound exceeds the bound (see below) are eliminated. A probe
//!    triple already swept is not swept again (the values would be
//!    identical); pruning against the current bound is still applied.
//! 5. Pick the live unevaluated candidate with the least value at the latest
//!    swept probe (ties: lower candidate index).
//! 6. Full Subproblem 1 on it, with early exit against the bound (option),
//!    reusing its probe values. Infeasible or exceeded → eliminated. Feasible
//!    → it enters the table if it ranks within the top K; if it does, its
//!    binding triple becomes the next probe (for K = 1: the new incumbent's,
//!    exactly as in the paper).
//! 7. If a new probe is pending go to 4, else to 5; stop when no live
//!    unevaluated candidate remains.
//!
//! # Ranking, bound and exactness
//!
//! Candidates are ranked by `(rho, index)` (lexicographic, exact float
//! comparison): equal rho → lower index first. The table holds the K best
//! evaluated candidates; the bound is the K-th best rho once the table is
//! full (+inf before). A candidate is eliminated only when a lower bound of
//! its rho is **strictly** greater than `threshold(bound) = bound + tol_abs +
//! tol_rel |bound|` (defaults `tol_abs = 1e-12`, `tol_rel = 1e-9`); the same
//! threshold is Subproblem 1's early-exit bound. Since every Subproblem 2
//! value is a pure function of (candidate, triple) (see [`crate::sub2`]), the
//! lower bounds are exact maxima of a subset of the candidate's values, so an
//! eliminated candidate has `rho > bound >= final K-th best` and can never be
//! in the final table, not even on a tie. The table is therefore identical
//! (same candidates, same rho bit for bit, same binding triples) to the
//! exhaustive one, for any tolerance `>= 0`; the tolerance only keeps
//! near-ties fully evaluated, as a safety margin.
//!
//! # Determinism
//!
//! The sequence of decisions depends only on Subproblem 2 values, which do not
//! depend on which worker's solver computed them; sweeps are collected in
//! candidate order. Table and counters are identical for any number of
//! threads (wall times are not). The search runs in the current rayon pool
//! (use `ThreadPool::install` to choose the thread count).
//!
//! # Example
//!
//! ```
//! use search::bnb::{branch_and_bound, exhaustive, SearchOptions};
//! use search::math::{DMat, DVec};
//! use search::sub1::{CandidateData, CandidateSet, PoseData, TaskVertices};
//! use sub2::{grasp_matrix_planar, object_inertia_planar, ConeKind, Sub2Instance};
//!
//! // Two planar "point fingers" (two prismatic joints each, J = I) squeeze a
//! // 0.4 kg object from both sides; candidate k holds it k mm above its
//! // centre of mass with friction 0.3 + 0.05 k. One pose, two accelerations,
//! // two loads; no finger gravity.
//! let candidate = |k: usize| {
//!     let y = 0.001 * k as f64;
//!     let inst = Sub2Instance {
//!         m_r: DMat::identity(4, 4) * 0.05,
//!         j: DMat::identity(4, 4),
//!         g: grasp_matrix_planar(&[[-0.02, y], [0.02, y]], [0.0, 0.0]),
//!         m_b: object_inertia_planar(0.4, 1e-4),
//!         normals: vec![DVec::from_vec(vec![1.0, 0.0]), DVec::from_vec(vec![-1.0, 0.0])],
//!         mu: vec![0.3 + 0.05 * k as f64; 2],
//!         cone: ConeKind::Exact,
//!         fingers: None,
//!     };
//!     CandidateData { poses: vec![PoseData { inst, g_r: vec![DVec::zeros(4)] }] }
//! };
//! let set = CandidateSet {
//!     vertices: TaskVertices {
//!         acc: vec![vec![DVec::from_vec(vec![0.5, 0.5, 0.0]), DVec::from_vec(vec![-0.5, 0.5, 0.0])]],
//!         force: vec![vec![DVec::from_vec(vec![0.0, 3.9, 0.0]), DVec::from_vec(vec![0.5, 3.9, 0.0])]],
//!     },
//!     candidates: (0..8).map(candidate).collect(),
//! };
//! let opts = SearchOptions { top_k: 3, ..SearchOptions::default() };
//! let bb = branch_and_bound(&set, &opts)?;
//! let ex = exhaustive(&set, &SearchOptions { early_exit: false, ..opts.clone() })?;
//! assert_eq!(bb.table, ex.table);
//! assert!(!bb.table.is_empty());
//! # Ok::<(), search::Error>(())
//! ```

use crate::error::{Error, Result};
use crate::sub1::{
    pose_order, run_pose, sub1, sub1_start, sub2_at, Evaluator, PoseRun, Sub1Options, Sub1Outcome,
    Sub1Result, VertexIdx,
};
use rayon::prelude::*;
use std::sync::Mutex;
use std::time::{Duration, Instant};
use sub2::{Sub2Backend, Sub2Solver, Sub2Value};

/// A callback told the table (best first) every time it changes, e.g. to
/// checkpoint finished results of a long run. It must not influence the
/// search (it sees a snapshot).
#[derive(Clone, Default)]
pub struct TableObserver(pub Option<std::sync::Arc<TableCallback>>);

/// The callback type of a [`TableObserver`].
pub type TableCallback = dyn Fn(&[Ranked]) + Send + Sync;

impl std::fmt::Debug for TableObserver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(if self.0.is_some() {
            "TableObserver(set)"
        } else {
            "TableObserver(none)"
        })
    }
}

impl PartialEq for TableObserver {
    /// Observers never change results; all compare equal.
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

/// Where a search reports its progress (stages "branch and bound: probe
/// sweep" with one item per live candidate, "branch and bound: candidates
/// decided" with one per candidate, "exhaustive: candidates"); default none.
/// Never influences the search.
#[derive(Clone, Debug, Default)]
pub struct ProgressSink(pub Option<std::sync::Arc<candidates::progress::WorkCounter>>);

impl PartialEq for ProgressSink {
    /// Progress never changes results; all compare equal.
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl ProgressSink {
    fn start(&self, label: &'static str, total: usize) {
        if let Some(w) = &self.0 {
            w.start(label, total as u64);
        }
    }
    fn add(&self, n: usize) {
        if let Some(w) = &self.0 {
            w.add(n as u64);
        }
    }
    fn set_done(&self, n: usize) {
        if let Some(w) = &self.0 {
            w.set_done(n as u64);
        }
    }
}

/// Options of the search.
#[derive(Clone, Debug, PartialEq)]
pub struct SearchOptions {
    /// Size K of the table (>= 1).
    pub top_k: usize,
    /// Relative pruning tolerance (>= 0).
    pub tol_rel: f64,
    /// Absolute pruning tolerance (N m, >= 0).
    pub tol_abs: f64,
    /// Early exit of Subproblem 1 against the bound.
    pub early_exit: bool,
    /// Subproblem 2 solver (default: the reduced-space solver, clarabel
    /// where it declines).
    pub solver: Sub2Backend,
    /// Told the table whenever it changes (checkpoints); default none.
    pub on_table: TableObserver,
    /// Distinct grasps: `groups[k]` is candidate k's grasp (see
    /// `candidates::candidate::grasp_groups`). The table then holds the K
    /// best groups, each shown by its best candidate by `(rho, index)`; the
    /// bound is the K-th best group's rho, so the search stays exact for
    /// the distinct table. `None`: every candidate is its own group.
    pub groups: Option<std::sync::Arc<Vec<u32>>>,
    /// Progress display; default none.
    pub progress: ProgressSink,
    /// A seed of the bound (N m), e.g. the K-th best rho of a quick coarse
    /// run: until the table is full, and while it is lower than the table's
    /// K-th best, it is the bound of pruning and early exit. The table stays
    /// exact whenever `seed >=` the true K-th best; [`seed_exact`] tells
    /// from the result whether it is (see [`SearchStats::pruned_by_seed`]).
    pub seed: Option<f64>,
}

impl Default for SearchOptions {
    fn default() -> Self {
        SearchOptions {
            top_k: 1,
            tol_rel: 1e-9,
            tol_abs: 1e-12,
            early_exit: true,
            solver: Sub2Backend::default(),
            on_table: TableObserver::default(),
            groups: None,
            progress: ProgressSink::default(),
            seed: None,
        }
    }
}

impl SearchOptions {
    /// Pruning / early-exit threshold for a bound (N m).
    pub fn threshold(&self, bound: f64) -> f64 {
        bound + self.tol_abs + self.tol_rel * bound.abs()
    }

    /// Checks the options against a search over `n` candidates.
    fn validate_for(&self, n: usize) -> Result<()> {
        self.validate()?;
        match &self.groups {
            Some(g) if g.len() != n => Err(Error::InvalidOptions(format!(
                "{} group ids for {n} candidates",
                g.len()
            ))),
            _ => Ok(()),
        }
    }

    /// Checks the options.
    pub fn validate(&self) -> Result<()> {
        if self.top_k == 0 {
            return Err(Error::InvalidOptions("top_k must be >= 1".into()));
        }
        if let Some(s) = self.seed {
            if s.is_nan() {
                return Err(Error::InvalidOptions("the bound seed is NaN".into()));
            }
        }
        if !(self.tol_rel >= 0.0
            && self.tol_abs >= 0.0
            && self.tol_rel.is_finite()
            && self.tol_abs.is_finite())
        {
            return Err(Error::InvalidOptions(
                "tolerances must be finite and >= 0".into(),
            ));
        }
        Ok(())
    }
}

/// One entry of the result table.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ranked {
    /// Candidate index.
    pub candidate: usize,
    /// Its Subproblem 1 value (worst-case peak joint torque, N m).
    pub rho: f64,
    /// Its binding triple.
    pub argmax: VertexIdx,
}

/// What happened to a candidate.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Fate {
    /// Never evaluated nor pruned (only while the search runs).
    Live,
    /// Full Subproblem 1 completed (feasible); it may or may not be in the
    /// table.
    Evaluated,
    /// Eliminated: a probe Subproblem 2 was infeasible.
    ProbeInfeasible,
    /// Eliminated: its probe lower bound exceeded the bound.
    ProbeBound,
    /// Eliminated: Subproblem 1 found an infeasible triple.
    Sub1Infeasible,
    /// Eliminated: Subproblem 1 exited early above the bound.
    Sub1Exceeded,
    /// Eliminated: feasible, but not admitted by [`Evaluator::admit`] (e.g.
    /// joint effort limits).
    Inadmissible,
}

/// Counters and timings of a search. Counters are deterministic; times are
/// wall-clock.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SearchStats {
    /// Number of candidates.
    pub candidates: usize,
    /// Subproblem 2 solves in steps 2-3 (first candidate(s)).
    pub sub2_first: usize,
    /// Subproblem 2 solves in probe sweeps (step 4).
    pub sub2_probe: usize,
    /// Subproblem 2 solves in step 6 (and in the exhaustive modes).
    pub sub2_sub1: usize,
    /// Probe sweeps run.
    pub probe_sweeps: usize,
    /// Probe triples not swept because they had been swept before.
    pub probes_skipped: usize,
    /// Candidates with a completed, feasible Subproblem 1.
    pub evaluated: usize,
    /// Eliminated by an infeasible probe.
    pub pruned_probe_infeasible: usize,
    /// Eliminated by a probe lower bound above the bound.
    pub pruned_probe_bound: usize,
    /// Eliminated by an infeasible Subproblem 1.
    pub pruned_sub1_infeasible: usize,
    /// Eliminated by Subproblem 1's early exit.
    pub pruned_early_exit: usize,
    /// Feasible but not admitted by [`Evaluator::admit`] (effort limits).
    pub pruned_inadmissible: usize,
    /// Of the eliminations above the bound (probe bound, early exit), those
    /// made while the bound was the seed ([`SearchOptions::seed`]) rather than
    /// the table's K-th best.
    pub pruned_by_seed: usize,
    /// Wall time of steps 2-3.
    pub time_first: Duration,
    /// Wall time of the probe sweeps.
    pub time_probe: Duration,
    /// Wall time of step 6 (and of the exhaustive modes).
    pub time_sub1: Duration,
    /// Total wall time.
    pub time_total: Duration,
}

impl SearchStats {
    /// Total Subproblem 2 solves.
    pub fn sub2_total(&self) -> usize {
        self.sub2_first + self.sub2_probe + self.sub2_sub1
    }

    /// The counters only (times zeroed), for determinism comparisons.
    pub fn counters(&self) -> SearchStats {
        SearchStats {
            time_first: Duration::ZERO,
            time_probe: Duration::ZERO,
            time_sub1: Duration::ZERO,
            time_total: Duration::ZERO,
            ..self.clone()
        }
    }
}

/// Result of a search.
#[derive(Clone, Debug, PartialEq)]
pub struct SearchResult {
    /// The K best candidates, best first, ranked by `(rho, index)`. Fewer than
    /// K entries if fewer candidates are feasible.
    pub table: Vec<Ranked>,
    /// Fate of every candidate.
    pub fates: Vec<Fate>,
    /// Counters and timings.
    pub stats: SearchStats,
}

impl SearchResult {
    /// The best candidate, if any is feasible.
    pub fn best(&self) -> Option<&Ranked> {
        self.table.first()
    }
}

/// The top-K table (of distinct groups when `groups` is set).
struct Table {
    k: usize,
    entries: Vec<Ranked>,
    observer: TableObserver,
    groups: Option<std::sync::Arc<Vec<u32>>>,
}

impl Table {
    fn new(opts: &SearchOptions) -> Self {
        Table {
            k: opts.top_k,
            // Not `top_k`: a huge `--top` must not allocate; the table
            // grows with the grasps it holds.
            entries: Vec::new(),
            observer: opts.on_table.clone(),
            groups: opts.groups.clone(),
        }
    }

    fn key_less(a: &Ranked, b: &Ranked) -> bool {
        a.rho < b.rho || (a.rho == b.rho && a.candidate < b.candidate)
    }

    /// Inserts if it ranks within the top K (and, with groups, beats the
    /// entry of its own group, which it replaces); returns whether it did.
    fn insert(&mut self, r: Ranked) -> bool {
        if let Some(g) = &self.groups {
            let gr = g.get(r.candidate).copied();
            if let Some(pos) = self
                .entries
                .iter()
                .position(|e| g.get(e.candidate).copied() == gr)
            {
                if !Self::key_less(&r, &self.entries[pos]) {
                    return false;
                }
                self.entries.remove(pos);
            }
        }
        if self.entries.len() == self.k {
            match self.entries.last() {
                Some(last) if Self::key_less(&r, last) => {}
                _ => return false,
            }
        }
        let pos = self.entries.partition_point(|e| Self::key_less(e, &r));
        self.entries.insert(pos, r);
        self.entries.truncate(self.k);
        if let Some(f) = &self.observer.0 {
            f(&self.entries);
        }
        true
    }

    /// The K-th best rho once the table is full.
    fn bound(&self) -> Option<f64> {
        (self.entries.len() == self.k).then(|| self.entries[self.k - 1].rho)
    }

    /// The bound of pruning and early exit: the K-th best, or the seed while
    /// it is lower (or the table not full). Second: whether the seed is it.
    fn bound_with(&self, seed: Option<f64>) -> (Option<f64>, bool) {
        match (self.bound(), seed) {
            (Some(b), Some(s)) if s < b => (Some(s), true),
            (None, Some(s)) => (Some(s), true),
            (b, _) => (b, false),
        }
    }
}

/// Whether a table found with a bound seed is exact: nothing was eliminated
/// while the seed was the bound, or the table is full (`kth` = its K-th best
/// rho) with `kth <= seed` (then every candidate eliminated had rho above a
/// bound >= the final K-th best, as without a seed). `false` means the seed
/// was too low: fewer than K grasps were found at or below it, and grasps
/// above it may be missing.
pub fn seed_exact(kth: Option<f64>, seed: f64, pruned_by_seed: usize) -> bool {
    pruned_by_seed == 0 || kth.is_some_and(|k| k <= seed)
}

/// Shared stock of solvers for parallel sweeps.
#[derive(Default)]
struct SolverPool {
    free: Mutex<Vec<Sub2Solver>>,
    backend: Sub2Backend,
}

/// A solver taken from the pool, returned on drop.
struct Pooled<'a> {
    pool: &'a SolverPool,
    ws: Option<Sub2Solver>,
}

impl SolverPool {
    fn take(&self) -> Pooled<'_> {
        let ws = self
            .free
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .pop()
            .unwrap_or_else(|| Sub2Solver::with_backend(self.backend.clone()));
        Pooled {
            pool: self,
            ws: Some(ws),
        }
    }
}

impl Pooled<'_> {
    fn get(&mut self) -> &mut Sub2Solver {
        let backend = &self.pool.backend;
        self.ws
            .get_or_insert_with(|| Sub2Solver::with_backend(backend.clone()))
    }
}

impl Drop for Pooled<'_> {
    fn drop(&mut self) {
        if let Some(ws) = self.ws.take() {
            self.pool
                .free
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .push(ws);
        }
    }
}

/// [`sub1`] with the poses after the first evaluated in parallel (current
/// rayon pool, solvers from `pool`): the same outcome and solve count as
/// [`sub1`]. The first pose (where most eliminations end) runs on this
/// thread with `ws`; each later pose runs in sub1's order within the pose
/// and stops at its own end, and a pose after one that ended stops early
/// (its values cannot matter). The outcome is then replayed in sub1's pose
/// order: every value is a pure function of (candidate, triple), and the
/// tie rule picks the largest value, then the smallest triple, in any
/// grouping (a NaN value, for which it would not, makes the whole
/// evaluation sequential).
fn sub1_par<E: Evaluator + ?Sized>(
    ws: &mut Sub2Solver,
    pool: &SolverPool,
    eval: &E,
    k: usize,
    opts: &Sub1Options<'_>,
) -> Result<Sub1Outcome> {
    use std::sync::atomic::{AtomicUsize, Ordering};
    let mut st = match sub1_start(eval, opts)? {
        Ok(st) => st,
        Err(done) => return Ok(done),
    };
    let hint = st.hint;
    let poses = pose_order(eval.vertices().n_poses(), hint);
    if let Some(done) = st.step(ws, eval, k, poses[0], opts)? {
        return Ok(done);
    }
    let stop = AtomicUsize::new(usize::MAX);
    let runs: Vec<Result<Option<PoseRun>>> = poses[1..]
        .par_iter()
        .enumerate()
        .map_init(
            || pool.take(),
            |p, (i, &pose)| {
                let r = run_pose(p.get(), eval, k, pose, hint, opts, None, &|| {
                    stop.load(Ordering::Relaxed) < i
                });
                if !matches!(&r, Ok(Some(run)) if run.end.is_none()) {
                    stop.fetch_min(i, Ordering::Relaxed);
                }
                r
            },
        )
        .collect();
    if runs.iter().any(|r| matches!(r, Ok(Some(run)) if run.nan)) {
        return sub1(ws, eval, k, opts);
    }
    for r in runs {
        // A pose told to stop comes after one that ended: never reached.
        let run = r?.ok_or_else(|| Error::Dimension("pose evaluation aborted".into()))?;
        if let Some(done) = st.merge(run) {
            return Ok(done);
        }
    }
    st.finish()
}

/// Records the Subproblem 1 outcome `res` of candidate `k`: its fate, the
/// counters of `st` (an early exit counts as the seed's when `by_seed`), and,
/// when feasible and admissible, its table entry. Returns the binding vertex
/// of an evaluated candidate and whether the table changed.
fn record<E: Evaluator + ?Sized>(
    eval: &E,
    k: usize,
    res: Sub1Result,
    by_seed: bool,
    fate: &mut Fate,
    st: &mut SearchStats,
    table: &mut Table,
) -> Result<Option<(VertexIdx, bool)>> {
    match res {
        Sub1Result::Feasible { rho, argmax } if !eval.admit(k, rho, argmax)? => {
            *fate = Fate::Inadmissible;
            st.pruned_inadmissible += 1;
        }
        Sub1Result::Feasible { rho, argmax } => {
            *fate = Fate::Evaluated;
            st.evaluated += 1;
            let changed = table.insert(Ranked {
                candidate: k,
                rho,
                argmax,
            });
            return Ok(Some((argmax, changed)));
        }
        Sub1Result::Infeasible { .. } => {
            *fate = Fate::Sub1Infeasible;
            st.pruned_sub1_infeasible += 1;
        }
        Sub1Result::Exceeded { .. } => {
            *fate = Fate::Sub1Exceeded;
            st.pruned_early_exit += 1;
            st.pruned_by_seed += usize::from(by_seed);
        }
    }
    Ok(None)
}

/// The state every search starts from: validated inputs, its start time,
/// counters with the candidate count, every candidate live, an empty table.
fn start<E: Evaluator + ?Sized>(
    eval: &E,
    opts: &SearchOptions,
) -> Result<(Instant, SearchStats, Vec<Fate>, Table)> {
    let n = eval.n_candidates();
    opts.validate_for(n)?;
    eval.vertices().validate()?;
    let st = SearchStats {
        candidates: n,
        ..SearchStats::default()
    };
    Ok((Instant::now(), st, vec![Fate::Live; n], Table::new(opts)))
}

/// The paper's branch and bound (see the module docs). Returns the same table
/// as [`exhaustive`].
pub fn branch_and_bound<E: Evaluator + ?Sized>(
    eval: &E,
    opts: &SearchOptions,
) -> Result<SearchResult> {
    let (t_total, mut st, mut fate, mut table) = start(eval, opts)?;
    let n = fate.len();
    let mut lb = vec![f64::NEG_INFINITY; n];
    let mut last_probe = vec![f64::INFINITY; n];
    let mut known: Vec<Vec<(VertexIdx, f64)>> = vec![Vec::new(); n];
    let mut swept: Vec<VertexIdx> = Vec::new();
    let pool = SolverPool {
        backend: opts.solver.clone(),
        ..SolverPool::default()
    };
    let mut ws = Sub2Solver::with_backend(opts.solver.clone());

    // Steps 2-3.
    opts.progress
        .start("branch and bound: candidates decided", n);
    let t = Instant::now();
    let mut pending = None;
    for (k, fk) in fate.iter_mut().enumerate() {
        let first = Sub1Options {
            bound: opts
                .seed
                .filter(|_| opts.early_exit)
                .map(|s| opts.threshold(s)),
            ..Sub1Options::default()
        };
        let out = sub1_par(&mut ws, &pool, eval, k, &first)?;
        st.sub2_first += out.solves;
        // Only the seed bounds this first evaluation.
        if let Some((argmax, _)) = record(eval, k, out.result, true, fk, &mut st, &mut table)? {
            pending = Some(argmax);
            break;
        }
    }
    st.time_first = t.elapsed();

    loop {
        // Step 4: probe sweep.
        if let Some(v) = pending.take() {
            if swept.contains(&v) {
                st.probes_skipped += 1;
            } else {
                swept.push(v);
                let t = Instant::now();
                let live: Vec<usize> = (0..n).filter(|&k| fate[k] == Fate::Live).collect();
                opts.progress
                    .start("branch and bound: probe sweep", live.len());
                let values: Vec<Result<Sub2Value>> = live
                    .par_iter()
                    .map_init(
                        || pool.take(),
                        |p, &k| {
                            let r = sub2_at(p.get(), eval, k, v);
                            opts.progress.add(1);
                            r
                        },
                    )
                    .collect();
                opts.progress
                    .start("branch and bound: candidates decided", n);
                st.probe_sweeps += 1;
                st.sub2_probe += live.len();
                for (&k, value) in live.iter().zip(values) {
                    match value? {
                        Sub2Value::Infeasible => {
                            fate[k] = Fate::ProbeInfeasible;
                            st.pruned_probe_infeasible += 1;
                        }
                        Sub2Value::Optimal { rho, .. } => {
                            last_probe[k] = rho;
                            lb[k] = lb[k].max(rho);
                            known[k].push((v, rho));
                        }
                    }
                }
                st.time_probe += t.elapsed();
            }
        }
        // Step 4 (cont.): eliminate against the bound.
        let (bound, by_seed) = table.bound_with(opts.seed);
        if let Some(b) = bound {
            let thr = opts.threshold(b);
            for k in 0..n {
                if fate[k] == Fate::Live && lb[k] > thr {
                    fate[k] = Fate::ProbeBound;
                    st.pruned_probe_bound += 1;
                    st.pruned_by_seed += usize::from(by_seed);
                }
            }
        }
        // Step 5.
        if opts.progress.0.is_some() {
            opts.progress
                .set_done(fate.iter().filter(|&&f| f != Fate::Live).count());
        }
        let pick = (0..n)
            .filter(|&k| fate[k] == Fate::Live)
            .min_by(|&a, &b| last_probe[a].total_cmp(&last_probe[b]).then(a.cmp(&b)));
        let Some(k) = pick else {
            break;
        };
        // Step 6.
        let t = Instant::now();
        let (bound, by_seed) = table.bound_with(opts.seed);
        let bound = if opts.early_exit {
            bound.map(|b| opts.threshold(b))
        } else {
            None
        };
        let sopts = Sub1Options {
            bound,
            hint: known[k].last().map(|&(v, _)| v),
            known: &known[k],
        };
        let out = sub1_par(&mut ws, &pool, eval, k, &sopts)?;
        st.sub2_sub1 += out.solves;
        let rec = record(
            eval,
            k,
            out.result,
            by_seed,
            &mut fate[k],
            &mut st,
            &mut table,
        )?;
        if let Some((argmax, true)) = rec {
            pending = Some(argmax);
        }
        st.time_sub1 += t.elapsed();
        // Step 7: loop.
    }
    st.time_total = t_total.elapsed();
    Ok(SearchResult {
        table: table.entries,
        fates: fate,
        stats: st,
    })
}

/// Exhaustive reference: Subproblem 1 on every candidate.
///
/// With `opts.early_exit == false`, every candidate is fully evaluated, in
/// parallel (current rayon pool). With `opts.early_exit == true`, candidates
/// are evaluated sequentially in index order with early exit against the
/// current top-K bound (`opts.threshold`), for comparisons with
/// [`branch_and_bound`]. Both return the same table.
pub fn exhaustive<E: Evaluator + ?Sized>(eval: &E, opts: &SearchOptions) -> Result<SearchResult> {
    let (t_total, mut st, mut fate, mut table) = start(eval, opts)?;
    let n = fate.len();
    let t = Instant::now();
    opts.progress.start("exhaustive: candidates", n);
    if opts.early_exit {
        let mut ws = Sub2Solver::with_backend(opts.solver.clone());
        for (k, fk) in fate.iter_mut().enumerate() {
            opts.progress.set_done(k);
            let (bound, by_seed) = table.bound_with(opts.seed);
            let sopts = Sub1Options {
                bound: bound.map(|b| opts.threshold(b)),
                ..Sub1Options::default()
            };
            let out = sub1(&mut ws, eval, k, &sopts)?;
            st.sub2_sub1 += out.solves;
            record(eval, k, out.result, by_seed, fk, &mut st, &mut table)?;
        }
    } else {
        let pool = SolverPool {
            backend: opts.solver.clone(),
            ..SolverPool::default()
        };
        // In chunks, inserting each chunk's results into the table before
        // the next starts: the table (and its checkpoint) grows as the run
        // goes, so an interrupted run keeps what it finished. A chunk is a
        // few candidates per worker; the order of insertion is the index
        // order, so the table does not depend on the chunk size.
        let chunk = (rayon::current_num_threads() * 16).max(1);
        let mut lo = 0;
        while lo < n {
            let end = (lo + chunk).min(n);
            let outs: Vec<_> = (lo..end)
                .into_par_iter()
                .map_init(
                    || pool.take(),
                    |p, k| {
                        let r = sub1(p.get(), eval, k, &Sub1Options::default());
                        opts.progress.add(1);
                        r
                    },
                )
                .collect();
            for (i, out) in outs.into_iter().enumerate() {
                let out = out?;
                st.sub2_sub1 += out.solves;
                let k = lo + i;
                record(
                    eval,
                    k,
                    out.result,
                    false,
                    &mut fate[k],
                    &mut st,
                    &mut table,
                )?;
            }
            lo = end;
        }
    }
    st.time_sub1 = t.elapsed();
    st.time_total = t_total.elapsed();
    Ok(SearchResult {
        table: table.entries,
        fates: fate,
        stats: st,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sets::planar_candidate_set;
    use crate::sub1::CandidateSet;
    use std::sync::OnceLock;

    fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(f)
    }

    /// 200 random planar candidates, 3 poses x 2 accelerations x 5 forces.
    fn set200() -> &'static CandidateSet {
        static SET: OnceLock<CandidateSet> = OnceLock::new();
        SET.get_or_init(|| planar_candidate_set(2024, 200, 3, 2, 5))
    }

    fn opts(top_k: usize) -> SearchOptions {
        SearchOptions {
            top_k,
            ..SearchOptions::default()
        }
    }

    /// [`opts`] without early exit (every candidate evaluated in full).
    fn no_early_exit(top_k: usize) -> SearchOptions {
        SearchOptions {
            early_exit: false,
            ..opts(top_k)
        }
    }

    /// The parallel Subproblem 1 of the search returns what the sequential
    /// one returns (result, binding triple and value bit for bit, solve
    /// count), with and without a bound, hint and known values, on 1 and 2
    /// threads (at least one infeasible, one above-bound and one feasible
    /// outcome ending at a pose after the first).
    #[test]
    fn parallel_sub1_equals_sequential_sub1() {
        let set = planar_candidate_set(77, 60, 6, 2, 4);
        let tv = set.vertices.clone();
        let mut seen = [0usize; 3];
        for threads in [1, 2] {
            in_pool(threads, || {
                let pool = SolverPool::default();
                let mut ws = Sub2Solver::with_backend(Sub2Backend::default());
                let mut wp = Sub2Solver::with_backend(Sub2Backend::default());
                for k in 0..set.n_candidates() {
                    let full = sub1(&mut ws, &set, k, &Sub1Options::default()).unwrap();
                    let rho = match full.result {
                        Sub1Result::Feasible { rho, .. } => rho,
                        _ => 0.3,
                    };
                    let hint = VertexIdx {
                        pose: k % tv.n_poses(),
                        acc: k % 2,
                        force: k % 4,
                    };
                    let known_v = VertexIdx {
                        pose: (k + 2) % tv.n_poses(),
                        acc: 1,
                        force: 0,
                    };
                    let kv = match sub2_at(&mut ws, &set, k, known_v).unwrap().rho() {
                        Some(v) => vec![(known_v, v)],
                        None => vec![],
                    };
                    for bound in [None, Some(rho * 0.97), Some(rho * 1.01)] {
                        for (hint, known) in [(None, &[][..]), (Some(hint), &kv[..])] {
                            let o = Sub1Options { bound, hint, known };
                            let a = sub1(&mut ws, &set, k, &o).unwrap();
                            let b = sub1_par(&mut wp, &pool, &set, k, &o).unwrap();
                            assert_eq!(format!("{a:?}"), format!("{b:?}"), "candidate {k} {o:?}");
                            let at_pose = |v: &VertexIdx| v.pose != hint.map_or(0, |h| h.pose);
                            match a.result {
                                Sub1Result::Infeasible { at } if at_pose(&at) => seen[0] += 1,
                                Sub1Result::Exceeded { at, .. } if at_pose(&at) => seen[1] += 1,
                                Sub1Result::Feasible { .. } => seen[2] += 1,
                                _ => {}
                            }
                        }
                    }
                }
            });
        }
        assert!(seen.iter().all(|&n| n > 0), "{seen:?}");
    }

    /// An evaluator that counts its pose data loads.
    struct Counting<'a> {
        inner: &'a CandidateSet,
        loads: std::sync::atomic::AtomicUsize,
    }

    impl Evaluator for Counting<'_> {
        fn n_candidates(&self) -> usize {
            self.inner.n_candidates()
        }
        fn vertices(&self) -> &crate::sub1::TaskVertices {
            self.inner.vertices()
        }
        fn pose_data(
            &self,
            candidate: usize,
            pose: usize,
        ) -> Result<std::borrow::Cow<'_, crate::sub1::PoseData>> {
            self.loads
                .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            self.inner.pose_data(candidate, pose)
        }
    }

    #[test]
    fn full_exhaustive_fills_the_table_as_it_goes() {
        // Without early exit the candidates are evaluated in chunks and the
        // table (so the checkpoint) changes after each chunk, not only at
        // the end: the first change sees a fraction of the final work.
        let seen = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
        let s2 = seen.clone();
        let eval_ref: &'static Counting<'static> = Box::leak(Box::new(Counting {
            inner: set200(),
            loads: Default::default(),
        }));
        let o = SearchOptions {
            early_exit: false,
            on_table: TableObserver(Some(std::sync::Arc::new(move |_t: &[Ranked]| {
                s2.lock()
                    .unwrap()
                    .push(eval_ref.loads.load(std::sync::atomic::Ordering::Relaxed));
            }))),
            ..opts(5)
        };
        let res = in_pool(2, || exhaustive(eval_ref, &o)).unwrap();
        let total = eval_ref.loads.load(std::sync::atomic::Ordering::Relaxed);
        let seen = seen.lock().unwrap();
        assert!(!seen.is_empty());
        assert!(
            seen[0] * 2 < total,
            "first table change after {} of {total} pose loads",
            seen[0]
        );
        // Same table as the reference run.
        let reference = exhaustive(set200(), &opts(5)).unwrap();
        assert_eq!(res.table, reference.table);
    }

    #[test]
    fn bnb_equals_exhaustive_top1_and_top5() {
        let set = set200();
        for k in [1, 5] {
            let ex = in_pool(2, || exhaustive(set, &no_early_exit(k))).unwrap();
            let ex_ee = exhaustive(set, &opts(k)).unwrap();
            let bb = in_pool(2, || branch_and_bound(set, &opts(k))).unwrap();
            let bb0 = in_pool(2, || {
                branch_and_bound(
                    set,
                    &SearchOptions {
                        tol_rel: 0.0,
                        tol_abs: 0.0,
                        ..opts(k)
                    },
                )
            })
            .unwrap();
            let bb_noee = in_pool(2, || branch_and_bound(set, &no_early_exit(k))).unwrap();
            assert_eq!(ex.table.len(), k);
            assert_eq!(ex.table, ex_ee.table, "exhaustive with early exit, K = {k}");
            assert_eq!(ex.table, bb.table, "branch and bound, K = {k}");
            assert_eq!(ex.table, bb0.table, "branch and bound, tol 0, K = {k}");
            assert_eq!(
                ex.table, bb_noee.table,
                "branch and bound w/o early exit, K = {k}"
            );
            // The full exhaustive table is sorted by (rho, index).
            for w in ex.table.windows(2) {
                assert!(
                    w[0].rho < w[1].rho
                        || (w[0].rho == w[1].rho && w[0].candidate < w[1].candidate)
                );
            }
            // Every feasible candidate's rho is >= the K-th best (independent
            // check of the table from the exhaustive fates).
            let st = &bb.stats;
            assert_eq!(
                st.evaluated
                    + st.pruned_probe_bound
                    + st.pruned_probe_infeasible
                    + st.pruned_sub1_infeasible
                    + st.pruned_early_exit,
                set.candidates.len()
            );
            assert!(bb.fates.iter().all(|f| *f != Fate::Live));
            assert!(
                st.sub2_total() < ex.stats.sub2_total(),
                "{} vs {}",
                st.sub2_total(),
                ex.stats.sub2_total()
            );
            let feasible = ex.fates.iter().filter(|f| **f == Fate::Evaluated).count();
            assert!((20..200).contains(&feasible), "feasible {feasible}");
            eprintln!(
                "K={k}: exhaustive {} solves, early-exit exhaustive {}, B&B {} (first {}, probe {} in {} sweeps, sub1 {}), feasible {feasible}, B&B evaluated {}, pruned: probe-inf {}, probe-bound {}, sub1-inf {}, early-exit {}",
                ex.stats.sub2_total(), ex_ee.stats.sub2_total(), st.sub2_total(), st.sub2_first, st.sub2_probe, st.probe_sweeps, st.sub2_sub1,
                st.evaluated, st.pruned_probe_infeasible, st.pruned_probe_bound, st.pruned_sub1_infeasible, st.pruned_early_exit
            );
        }
    }

    #[test]
    fn distinct_table_equals_the_distinct_top_k_of_the_full_exhaustive_list() {
        // Groups of 1-4 candidates (interleaved, as IK branches of one grasp
        // would be after thinning). Reference, computed independently of the
        // search's table: every candidate fully evaluated (K = all), sorted
        // by (rho, index), the first candidate of each group kept.
        let set = set200();
        let n = set.candidates.len();
        let all = exhaustive(set, &no_early_exit(n)).unwrap();
        let mut groups: Vec<u32> = (0..n).map(|k| ((k * 7919) % 61) as u32).collect();
        // The plain ranks 1 and 2 are one grasp.
        groups[all.table[1].candidate] = groups[all.table[0].candidate];
        let mut want: Vec<Ranked> = Vec::new();
        for r in &all.table {
            if !want
                .iter()
                .any(|w| groups[w.candidate] == groups[r.candidate])
            {
                want.push(*r);
            }
        }
        assert!(want.len() > 10, "{} feasible groups", want.len());
        let g = Some(std::sync::Arc::new(groups.clone()));
        for k in [1, 3, 8] {
            let o = SearchOptions {
                groups: g.clone(),
                ..opts(k)
            };
            let bb = in_pool(2, || branch_and_bound(set, &o)).unwrap();
            let ex = exhaustive(set, &o).unwrap();
            assert_eq!(bb.table, want[..k], "branch and bound, K = {k}");
            assert_eq!(ex.table, want[..k], "exhaustive, K = {k}");
            assert_eq!(bb.table[0], all.table[0]);
            if k > 1 {
                assert_ne!(bb.table[1].candidate, all.table[1].candidate);
            }
        }
        let bad = SearchOptions {
            groups: Some(std::sync::Arc::new(vec![0; 3])),
            ..opts(1)
        };
        assert!(matches!(
            branch_and_bound(set, &bad),
            Err(Error::InvalidOptions(_))
        ));
    }

    #[test]
    fn results_do_not_depend_on_thread_count() {
        let set = set200();
        for k in [1, 3] {
            let a = in_pool(1, || branch_and_bound(set, &opts(k))).unwrap();
            let b = in_pool(2, || branch_and_bound(set, &opts(k))).unwrap();
            let c = in_pool(3, || branch_and_bound(set, &opts(k))).unwrap();
            assert_eq!(a.table, b.table);
            assert_eq!(a.table, c.table);
            assert_eq!(a.fates, b.fates);
            assert_eq!(a.fates, c.fates);
            assert_eq!(a.stats.counters(), b.stats.counters());
            assert_eq!(a.stats.counters(), c.stats.counters());
            let e1 = in_pool(1, || exhaustive(set, &no_early_exit(k))).unwrap();
            let e2 = in_pool(2, || exhaustive(set, &no_early_exit(k))).unwrap();
            assert_eq!(e1.table, e2.table);
            assert_eq!(e1.fates, e2.fates);
            assert_eq!(e1.stats.counters(), e2.stats.counters());
        }
    }

    #[test]
    fn exact_ties_go_to_the_lower_index() {
        // Copies of the best candidate at a lower and a higher index: all
        // three have bit-identical rho; the lowest index must win and the
        // top-3 must hold all copies in index order.
        let base = planar_candidate_set(77, 40, 2, 2, 3);
        let best = exhaustive(&base, &opts(1)).unwrap().table[0];
        let mut set = base.clone();
        let c = base.candidates[best.candidate].clone();
        set.candidates.insert(3, c.clone());
        set.candidates.push(c);
        let orig = best.candidate + usize::from(best.candidate >= 3);
        let last = set.candidates.len() - 1;
        for tol in [0.0, 1e-9] {
            let o = |k| SearchOptions {
                top_k: k,
                tol_rel: tol,
                tol_abs: 0.0,
                early_exit: true,
                ..SearchOptions::default()
            };
            let r1 = branch_and_bound(&set, &o(1)).unwrap();
            assert_eq!(r1.table[0].candidate, 3.min(orig));
            assert_eq!(r1.table[0].rho.to_bits(), best.rho.to_bits());
            let r3 = branch_and_bound(&set, &o(3)).unwrap();
            let idx: Vec<usize> = r3.table.iter().map(|r| r.candidate).collect();
            let mut want = vec![3, orig, last];
            want.sort_unstable();
            assert_eq!(idx, want);
            assert!(r3
                .table
                .iter()
                .all(|r| r.rho.to_bits() == best.rho.to_bits()));
            assert_eq!(
                r3.table,
                exhaustive(
                    &set,
                    &SearchOptions {
                        early_exit: false,
                        ..o(3)
                    }
                )
                .unwrap()
                .table
            );
        }
    }

    #[test]
    fn infeasible_everything_gives_an_empty_table() {
        // All contacts push downwards: no upward load can be held.
        let mut set = planar_candidate_set(9, 10, 2, 2, 3);
        for c in &mut set.candidates {
            for p in &mut c.poses {
                for n in &mut p.inst.normals {
                    *n = crate::math::DVec::from_vec(vec![0.0, -1.0]);
                }
            }
        }
        let ex = exhaustive(&set, &no_early_exit(2)).unwrap();
        let bb = branch_and_bound(&set, &opts(2)).unwrap();
        assert!(ex.table.is_empty() && bb.table.is_empty());
        assert!(bb.fates.iter().all(|f| *f == Fate::Sub1Infeasible));
        let empty = CandidateSet {
            vertices: set.vertices.clone(),
            candidates: vec![],
        };
        let r = branch_and_bound(&empty, &opts(1)).unwrap();
        assert!(r.table.is_empty() && r.best().is_none());
        assert!(matches!(
            branch_and_bound(&set, &opts(0)),
            Err(Error::InvalidOptions(_))
        ));
    }
}
