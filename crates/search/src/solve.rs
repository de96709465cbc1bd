//! The whole pipeline of a planar task: candidates, kinematic test, branch
//! and bound (or exhaustive), and the grasp table.

use crate::bnb::{branch_and_bound, exhaustive, SearchOptions, SearchResult, SearchStats};
use crate::eval::GraspEvaluator;
use crate::math::{DMat, DVec};
use crate::sub1::{Evaluator, TaskVertices, VertexIdx};
use candidates::candidate::ObjectInertia;
use candidates::candidate::{Candidate, GenStats, PruneReason, PruneRecord};
use candidates::planar_gen::{generate, PlanarHandError};
use candidates::setup::PlanarSetup;
use dynamics::Mode;
use model::math::{Mat3, Vec3};
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};
use sub2::{ConeKind, Sub2Result, Sub2Solver};
use task::Method;

/// Error of the pipeline.
#[derive(Debug, thiserror::Error)]
pub enum SolveError {
    /// The hand does not fit the planar generator.
    #[error(transparent)]
    Hand(#[from] PlanarHandError),
    /// A numerical failure in Subproblem 2.
    #[error(transparent)]
    Search(#[from] crate::Error),
    /// Thread pool.
    #[error("cannot start the thread pool: {0}")]
    Pool(String),
    /// `search.objective = "effort_ratio"` on a hand with a finger joint
    /// without an effort limit.
    #[error("{0}")]
    Effort(String),
}

/// Per-coordinate weights `1 / effort` (1 / N m or 1 / N) of a hand's
/// coordinates; a joint with no effort limit (URDF `effort` 0 or missing)
/// gets weight 0 (it never binds), or an error when `strict`
/// (the `effort_ratio` objective needs every limit).
pub fn effort_weights(hand: &model::Hand, strict: bool) -> Result<Vec<f64>, SolveError> {
    hand.q_joint
        .iter()
        .zip(&hand.q_names)
        .map(|(&j, name)| {
            let e = hand.joints[j].effort;
            if e.is_finite() && e > 0.0 {
                Ok(1.0 / e)
            } else if strict {
                Err(SolveError::Effort(format!(
                    "{}: joint '{name}' has no effort limit (effort = {e}); search.objective = \"effort_ratio\" needs one on every finger joint",
                    hand.source.display()
                )))
            } else {
                Ok(0.0)
            }
        })
        .collect()
}

/// Options of a run (the task's `[search]`, possibly overridden).
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Method.
    pub method: Method,
    /// Size of the table.
    pub top_k: usize,
    /// Threads (0 = all).
    pub threads: usize,
    /// Keep a record of every pruned candidate (for `check`).
    pub record_pruned: bool,
    /// Early exit of Subproblem 1 (exhaustive mode: against the K-th best so far).
    pub early_exit: bool,
    /// Subproblem 2 solver of the search (the table's per-joint worst
    /// torques always use clarabel, see [`worst_torques`]).
    pub solver: sub2::Sub2Backend,
    /// What a table row is (`search.distinct`).
    pub distinct: DistinctMode,
    /// What rho measures (`search.objective`).
    pub objective: task::Objective,
    /// Prune grasps exceeding a joint's URDF effort (`search.effort_limits`).
    pub effort_limits: bool,
    /// Search only this part of the candidates (see [`Shard`]); `None`: all.
    pub shard: Option<Shard>,
    /// Seed of the branch and bound's bound (N m, [`SearchOptions::seed`]).
    pub seed: Option<f64>,
}

/// What a table row is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DistinctMode {
    /// One row per distinct grasp: same base and contacts (surface contacts'
    /// object points within `tol`, m) = one grasp, shown by its best
    /// candidate ([`candidates::candidate::grasp_groups`]).
    Contacts {
        /// Object-point tolerance of surface (link) contacts (m).
        tol: f64,
    },
    /// One row per candidate.
    Candidates,
}

impl DistinctMode {
    /// The mode of a task's `search.distinct`, with the object-point
    /// tolerance `tol` (m) of surface contacts.
    pub fn of(d: task::Distinct, tol: f64) -> Self {
        match d {
            task::Distinct::Contacts => DistinctMode::Contacts { tol },
            task::Distinct::Candidates => DistinctMode::Candidates,
        }
    }
}

impl Default for DistinctMode {
    /// Distinct grasps with a 5 mm tolerance (the default
    /// `generation.link_contact_drift`).
    fn default() -> Self {
        DistinctMode::Contacts { tol: 0.005 }
    }
}

/// One of `count` disjoint parts of a task's candidate set: the candidates
/// that pass the geometric checks and the kinematic test, taken in order,
/// every `count`-th from the `index`-th (0-based). Every shard generates
/// and tests the whole set (generation is deterministic), so shards need no
/// other shard's data, their sizes differ by at most one, and the union of
/// their top-K tables holds the global top K (ranked by rho, then candidate
/// index, the same order as an unsharded run's).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// 0-based index, `< count`.
    pub index: usize,
    /// Number of shards, `>= 1`.
    pub count: usize,
}

impl Shard {
    /// A shard, checked: `count >= 1`, `index < count`.
    pub fn new(index: usize, count: usize) -> Result<Shard, String> {
        if count == 0 {
            return Err("the shard count must be >= 1".into());
        }
        if index >= count {
            return Err(format!(
                "shard index {index} out of range 0..{count} (indices are 0-based)"
            ));
        }
        Ok(Shard { index, count })
    }

    /// Whether the `position`-th searchable candidate belongs to this shard.
    pub fn owns(&self, position: usize) -> bool {
        position % self.count == self.index
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// The Subproblem 2 backend of a task's solver choice (`[search] solver`,
/// `--solver`).
pub fn backend(kind: task::SolverKind) -> sub2::Sub2Backend {
    match kind {
        task::SolverKind::Reduced => sub2::Sub2Backend::Reduced,
        task::SolverKind::Clarabel => sub2::Sub2Backend::Clarabel,
    }
}

/// Progress counters, readable from another thread while a run goes on, and
/// where to checkpoint finished results.
#[derive(Debug, Default)]
pub struct Progress {
    /// When set, every change of the search's table is written there
    /// atomically (JSON, format `graspsynth.partial/1`: rank, rho, base,
    /// tips, branches, binding of each grasp found so far), so an interrupted
    /// run keeps its finished results.
    pub checkpoint: Option<std::path::PathBuf>,
    /// Current phase (0 generate, 1 kinematic test, 2 search, 3 table, 4 done).
    pub phase: AtomicU64,
    /// The current stage's label, total and done count (generation per palm
    /// pose and finger, kinematic test per candidate, probe sweeps, candidates
    /// decided by the search, table rows), for a progress bar.
    pub work: std::sync::Arc<candidates::progress::WorkCounter>,
    /// Subproblem 2 data assemblies so far (one per candidate and pose visited).
    pub pose_loads: AtomicU64,
    /// Effort-limit tests (`search.effort_limits`) decided without a solve:
    /// `rho * max_i (1 / effort_i)` clearly below 1 (see `EffortCheck`).
    pub effort_shortcuts: AtomicU64,
}

/// One grasp of the table.
#[derive(Debug, Clone)]
pub struct TableRow {
    /// Rank (1 = best).
    pub rank: usize,
    /// Candidate index in the run's candidate list.
    pub candidate: usize,
    /// rho (N m): worst-case peak joint torque.
    pub rho: f64,
    /// Binding (pose, acceleration vertex, force vertex).
    pub binding: VertexIdx,
    /// Per joint: the largest |tau_k| over every pose and vertex pair, at the
    /// Subproblem 2 optima (N m).
    pub worst_torque: Vec<f64>,
    /// Searched candidates that are this same grasp (IK branches or
    /// redundancy; 1 with `DistinctMode::Candidates`).
    pub same_grasp: usize,
    /// Its grasp group among all searched candidates (distinct grasps; `None`
    /// with `DistinctMode::Candidates`); shards share the numbering.
    pub group: Option<u32>,
}

/// Timings of a run.
#[derive(Debug, Clone, Default)]
pub struct Timings {
    /// Candidate generation.
    pub generate: Duration,
    /// Kinematic feasibility test.
    pub kinematic: Duration,
    /// Branch and bound / exhaustive.
    pub search: Duration,
    /// Table (worst torques per joint).
    pub table: Duration,
}

/// Everything a run produced.
#[derive(Debug, Clone)]
pub struct RunOutput {
    /// Candidates surviving the geometric checks (before the kinematic test).
    pub candidates: Vec<Candidate>,
    /// Indices (into `candidates`) that pass the kinematic test (all
    /// shards: every shard tests every candidate).
    pub searched: Vec<usize>,
    /// Indices (into `candidates`) this run searched: `searched`, or the
    /// shard's part of it.
    pub part: Vec<usize>,
    /// Generation counts (the kinematic test adds to them).
    pub gen: GenStats,
    /// Pruned records (when asked for).
    pub pruned: Vec<PruneRecord>,
    /// The search result (indices into `searched`).
    pub search: Option<SearchStats>,
    /// The table.
    pub table: Vec<TableRow>,
    /// Vertex sets.
    pub vertices: TaskVertices,
    /// Timings.
    pub timings: Timings,
}

/// The vertex sets: RAS vertices per pose, the REFS vertices at every pose.
fn task_vertices<A: AsRef<[f64]>>(ras: &[Vec<A>], refs: &[task::RefsVertex]) -> TaskVertices {
    TaskVertices {
        acc: ras
            .iter()
            .map(|v| {
                v.iter()
                    .map(|a| DVec::from_column_slice(a.as_ref()))
                    .collect()
            })
            .collect(),
        force: ras
            .iter()
            .map(|_| {
                refs.iter()
                    .map(|r| DVec::from_column_slice(&r.w_d))
                    .collect()
            })
            .collect(),
    }
}

/// Build the evaluator of a planar setup over `candidates`.
pub fn planar_evaluator<'a>(s: &'a PlanarSetup, candidates: &'a [Candidate]) -> GraspEvaluator<'a> {
    let vertices = task_vertices(&s.ras, &s.refs);
    let gravity = s.refs.iter().map(|r| Vec3::from(r.gravity)).collect();
    let mut inertia = Mat3::zeros();
    inertia[(2, 2)] = s.mass.izz;
    GraspEvaluator {
        hand: &s.hand,
        candidates,
        vertices,
        gravity,
        object: ObjectInertia {
            mass: s.mass.mass,
            com_o: Vec3::new(s.mass.com.x, s.mass.com.y, 0.0),
            inertia_o: inertia,
        },
        mu: s.mu,
        mode: Mode::Planar,
        cone: ConeKind::Exact,
        joint_weights: None,
    }
}

/// Kinematic feasibility (SPEC §3): every required acceleration must be
/// generable with no-slip contacts, G^T a in the range of J. Returns the
/// first (pose, acceleration vertex) where it fails. Relative tolerance 1e-8
/// on the least-squares residual (the equality tolerance of Subproblem 2).
///
/// The range of J comes from the one-sided Jacobi SVD of `J^T`
/// ([`sub2::reduced::jacobi_svd_in`]: `J^T V = W`, `V` orthogonal `(L d) x
/// (L d)`, singular values the column norms of `W`), so `J = V W^T` and the
/// range of J is spanned by the columns `v_i` of V whose singular value is
/// above the rank cut `1e-10 s_max`. The least-squares residual of `J x = b`
/// is then the part of b off that span: the root sum of `(v_i . b)^2` over
/// the other columns (none when J has full row rank: the residual is 0).
/// Jacobi's singular values and V are accurate to a few ulps; nalgebra
/// 0.34's bidiagonal SVD, used here before, is not when two singular values
/// nearly coincide (a backward error of 2e-10 on a 3x4 block with singular
/// values 0.06410 and 0.06398, and a least-squares residual above the 1e-8
/// cut on a well-conditioned full-rank 12x16 J: a feasible grasp called
/// kinematically infeasible).
pub fn kinematic_failure<E: Evaluator + ?Sized>(
    eval: &E,
    k: usize,
) -> crate::Result<Option<(usize, usize)>> {
    let tv = eval.vertices();
    let mut kw = KinWork::default();
    for pose in 0..tv.n_poses() {
        let pd = eval.pose_data(k, pose)?;
        if let Some(ai) = kinematic_failure_at(&pd.inst.j, &pd.inst.g, &tv.acc[pose], &mut kw)? {
            return Ok(Some((pose, ai)));
        }
    }
    Ok(None)
}

/// Work buffers of the kinematic test (one per worker).
#[derive(Default)]
struct KinWork {
    gt: DMat,
    b: DVec,
    /// `J^T` and its Jacobi SVD.
    jt: DMat,
    svd: sub2::reduced::SvdWork,
    /// Columns of V off the range of J (singular value at or below the cut).
    off: Vec<usize>,
}

/// The kinematic test at one pose: the first acceleration vertex `a` of
/// `acc` with `G^T a` not in the range of `j` (see [`kinematic_failure`]).
fn kinematic_failure_at(
    j: &DMat,
    g: &DMat,
    acc: &[DVec],
    kw: &mut KinWork,
) -> crate::Result<Option<usize>> {
    if kw.jt.shape() != (j.ncols(), j.nrows()) {
        kw.jt = DMat::zeros(j.ncols(), j.nrows());
    }
    j.transpose_to(&mut kw.jt);
    sub2::reduced::jacobi_svd_in(&kw.jt, &mut kw.svd);
    let smax = kw.svd.sv.iter().copied().fold(0.0f64, f64::max);
    let tol = 1e-10 * smax.max(1e-300);
    kw.off.clear();
    kw.off
        .extend((0..kw.svd.sv.len()).filter(|&i| kw.svd.sv[i] <= tol || kw.svd.sv[i].is_nan()));
    if kw.gt.shape() != (g.ncols(), g.nrows()) {
        kw.gt = DMat::zeros(g.ncols(), g.nrows());
    }
    g.transpose_to(&mut kw.gt);
    if kw.b.len() != g.ncols() {
        kw.b = DVec::zeros(g.ncols());
    }
    if kw.b.len() != j.nrows() {
        return Err(crate::Error::Dimension(format!(
            "kinematic test: G^T a has {} rows, J {}",
            kw.b.len(),
            j.nrows()
        )));
    }
    for (ai, a) in acc.iter().enumerate() {
        kw.gt.mul_to(a, &mut kw.b);
        let r2: f64 = kw
            .off
            .iter()
            .map(|&i| kw.svd.v.column(i).dot(&kw.b).powi(2))
            .sum();
        let r = r2.sqrt();
        if r > 1e-8 * kw.b.norm().max(1e-12) && r > 1e-12 {
            return Ok(Some(ai));
        }
    }
    Ok(None)
}

/// [`kinematic_failure`] of a [`GraspEvaluator`] candidate, computing only
/// `J` and `G` (by the same code as its full pose data) into per-worker
/// buffers.
fn kinematic_failure_grasp(
    eval: &GraspEvaluator<'_>,
    k: usize,
    s: &mut crate::eval::EvalScratch,
    kw: &mut KinWork,
    jg: &mut (DMat, DMat),
) -> crate::Result<Option<(usize, usize)>> {
    let tv = &eval.vertices;
    for pose in 0..tv.n_poses() {
        eval.kinematic_matrices_into(k, pose, s, &mut jg.0, &mut jg.1);
        if let Some(ai) = kinematic_failure_at(&jg.0, &jg.1, &tv.acc[pose], kw)? {
            return Ok(Some((pose, ai)));
        }
    }
    Ok(None)
}

/// Run `f` in a rayon pool of `threads` workers (0 = all cores).
fn in_pool<T: Send>(
    threads: usize,
    f: impl FnOnce() -> Result<T, SolveError> + Send,
) -> Result<T, SolveError> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| SolveError::Pool(e.to_string()))?
        .install(f)
}

/// Run a planar task.
pub fn run_planar(
    s: &PlanarSetup,
    opts: &RunOptions,
    progress: &Progress,
) -> Result<RunOutput, SolveError> {
    in_pool(opts.threads, || run_planar_in_pool(s, opts, progress))
}

fn run_planar_in_pool(
    s: &PlanarSetup,
    opts: &RunOptions,
    progress: &Progress,
) -> Result<RunOutput, SolveError> {
    let mut timings = Timings::default();
    let t = Instant::now();
    progress.phase.store(0, Ordering::Relaxed);
    progress.work.start("generation (planar)", 0);
    let g = generate(&s.hand, &s.problem, opts.record_pruned)?;
    timings.generate = t.elapsed();
    let template = planar_evaluator(s, &[]);
    let generated = (g.candidates, g.stats, g.pruned);
    search_generated(generated, &template, opts, progress, timings)
}

/// The observer writing `progress.checkpoint` (if any) on every table change.
fn checkpoint_observer(progress: &Progress, kept: &[Candidate]) -> crate::bnb::TableObserver {
    let Some(path) = progress.checkpoint.clone() else {
        return crate::bnb::TableObserver::default();
    };
    // (base index, base pose [x y z roll pitch yaw], tips, branches)
    type Summary = (usize, Vec<f64>, Vec<usize>, Vec<u8>);
    let summary: Vec<Summary> = kept
        .iter()
        .map(|c| {
            let t = c.X_WP.translation.vector;
            let (r, p, y) = c.X_WP.rotation.euler_angles();
            (
                c.base_index,
                vec![t.x, t.y, t.z, r, p, y],
                c.tips.clone(),
                c.branches.clone(),
            )
        })
        .collect();
    let warned = std::sync::atomic::AtomicBool::new(false);
    crate::bnb::TableObserver(Some(std::sync::Arc::new(
        move |table: &[crate::bnb::Ranked]| {
            let grasps: Vec<serde_json::Value> = table
            .iter()
            .enumerate()
            .map(|(i, r)| {
                let (b, pose, tips, br) = &summary[r.candidate];
                serde_json::json!({
                    "rank": i + 1, "rho": r.rho, "base_index": b, "base_pose": pose,
                    "tips": tips, "branches": br,
                    "binding": {"pose": r.argmax.pose, "acc": r.argmax.acc, "force": r.argmax.force},
                })
            })
            .collect();
            let doc = serde_json::json!({
                "format": "graspsynth.partial/1",
                "complete": false,
                "note": "best grasps found so far by a run that has not finished; table.json replaces this file when it does",
                "grasps": grasps,
            });
            // A failed checkpoint must not stop the search (the final table is
            // written, and its errors reported, by the caller), but it is
            // reported, once per run, on stderr.
            if let Err(e) = crate::io::write_atomic(&path, format!("{doc:#}\n").as_bytes()) {
                if !warned.swap(true, Ordering::Relaxed) {
                    eprintln!(
                        "warning: cannot write the checkpoint {}: {e} (the run goes on; \
                         an interruption would lose its results)",
                        path.display()
                    );
                }
            }
        },
    )))
}

/// Largest |tau_k| per joint over every triple of candidate `k`.
///
/// Always solved with clarabel: when a Subproblem 2 optimum is degenerate
/// the individual `tau_k` are not unique (clarabel returns an interior
/// point of the optimal face, the reduced simplex a vertex), and this keeps
/// the table identical whichever solver ran the search.
pub fn worst_torques<E: Evaluator + ?Sized>(eval: &E, k: usize) -> crate::Result<Vec<f64>> {
    let mut ws = Sub2Solver::new();
    let mut worst: Vec<f64> = Vec::new();
    for pose in 0..eval.vertices().n_poses() {
        let w = worst_torques_at(eval, k, pose, &mut ws)?;
        merge_worst(&mut worst, &w);
    }
    Ok(worst)
}

/// [`worst_torques`] over the triples of one pose, with a clarabel
/// workspace `ws` (a kept solver returns bit for bit what a fresh one does,
/// so any worker's may be used).
fn worst_torques_at<E: Evaluator + ?Sized>(
    eval: &E,
    k: usize,
    pose: usize,
    ws: &mut Sub2Solver,
) -> crate::Result<Vec<f64>> {
    let tv = eval.vertices();
    let mut buf = crate::sub1::BufGuard::take();
    let pd = eval.pose_data_buf(k, pose, buf.get())?;
    ws.set_grasp(&pd.inst)?;
    let mut worst = vec![0.0f64; pd.inst.n_joints()];
    for a in &tv.acc[pose] {
        for (xi, w) in tv.force[pose].iter().enumerate() {
            if let Sub2Result::Optimal { tau, .. } = ws.solve(a, w, pd.g_r_for(xi)?)? {
                for (wk, t) in worst.iter_mut().zip(tau.iter()) {
                    *wk = wk.max(t.abs());
                }
            }
        }
    }
    Ok(worst)
}

/// `worst = max(worst, w)` entrywise (`worst` empty: `w`). Every entry is a
/// maximum of `0` and values `|tau_k|` (`f64::max` skips NaN), so merging
/// per-pose maxima in any grouping gives the sequential fold's value bit for
/// bit.
fn merge_worst(worst: &mut Vec<f64>, w: &[f64]) {
    if worst.is_empty() {
        worst.extend_from_slice(w);
    } else {
        for (a, &b) in worst.iter_mut().zip(w) {
            *a = a.max(b);
        }
    }
}

/// [`worst_torques`] of every candidate of `cands` (one table row each),
/// in parallel: one job per (row, pose), so that short tables keep every
/// worker busy, merged into each row's maxima exactly ([`merge_worst`]).
/// Jobs with bit-identical inputs are solved once ([`distinct_jobs`]);
/// `work` counts the finished rows.
fn table_worst_torques<E: Evaluator + ?Sized>(
    eval: &E,
    cands: &[usize],
    work: &candidates::progress::WorkCounter,
) -> crate::Result<Vec<Vec<f64>>> {
    let np = eval.vertices().n_poses();
    let jobs: Vec<(usize, usize)> = (0..cands.len())
        .flat_map(|r| (0..np).map(move |p| (r, p)))
        .collect();
    let (rep, members) = distinct_jobs(eval, cands, &jobs)?;
    let left: Vec<std::sync::atomic::AtomicUsize> = (0..cands.len())
        .map(|_| std::sync::atomic::AtomicUsize::new(np))
        .collect();
    let unique: Vec<usize> = (0..jobs.len()).filter(|&i| rep[i] == i).collect();
    let worst_unique: Vec<Vec<f64>> = unique
        .par_iter()
        .map_init(Sub2Solver::new, |ws, &i| {
            let (r, pose) = jobs[i];
            let w = worst_torques_at(eval, cands[r], pose, ws);
            for &j in &members[i] {
                if left[jobs[j].0].fetch_sub(1, Ordering::Relaxed) == 1 {
                    work.add(1);
                }
            }
            w
        })
        .collect::<crate::Result<_>>()?;
    let mut slot = vec![usize::MAX; jobs.len()];
    for (u, &i) in unique.iter().enumerate() {
        slot[i] = u;
    }
    Ok((0..cands.len())
        .map(|r| {
            let mut worst = Vec::new();
            for i in r * np..(r + 1) * np {
                merge_worst(&mut worst, &worst_unique[slot[rep[i]]]);
            }
            worst
        })
        .collect())
}

/// Every input of one table job (`worst_torques_at` of a candidate at a
/// pose), bit for bit: the pose data (`M_r`, `J`, `G`, `M_B`, normals,
/// friction coefficients, cone, finger structure, `g_r` of every force
/// vertex) and the pose's acceleration and force vertices. Each array is
/// written as its length (matrices: shape) followed by the `f64::to_bits`
/// of its entries, so equal keys mean equal inputs.
#[derive(Debug, Default, PartialEq, Eq, Hash)]
struct JobKey {
    bits: Vec<u64>,
    cone: ConeKind,
    fingers: Option<sub2::FingerStructure>,
}

impl JobKey {
    /// Refills the key with candidate `k`'s job at `pose` (`buf`: the pose
    /// data buffer).
    fn fill<E: Evaluator + ?Sized>(
        &mut self,
        eval: &E,
        k: usize,
        pose: usize,
        buf: &mut crate::sub1::PoseBuf,
    ) -> crate::Result<()> {
        let pd = eval.pose_data_buf(k, pose, buf)?;
        let tv = eval.vertices();
        let inst = &pd.inst;
        let b = &mut self.bits;
        b.clear();
        for m in [&inst.m_r, &inst.j, &inst.g, &inst.m_b] {
            b.extend([m.nrows() as u64, m.ncols() as u64]);
            b.extend(m.iter().map(|x| x.to_bits()));
        }
        for vs in [&inst.normals, &pd.g_r, &tv.acc[pose], &tv.force[pose]] {
            b.push(vs.len() as u64);
            for v in vs {
                b.push(v.len() as u64);
                b.extend(v.iter().map(|x| x.to_bits()));
            }
        }
        b.push(inst.mu.len() as u64);
        b.extend(inst.mu.iter().map(|x| x.to_bits()));
        self.cone = inst.cone;
        self.fingers.clone_from(&inst.fingers);
        Ok(())
    }

    /// A fixed 64-bit hash of the key.
    fn hash64(&self) -> u64 {
        use std::hash::{Hash, Hasher};
        let mut h = std::collections::hash_map::DefaultHasher::new();
        self.hash(&mut h);
        h.finish()
    }
}

/// The table jobs `jobs` ((row, pose), row `r` = candidate `cands[r]`)
/// grouped by identical inputs ([`JobKey`]): `rep[i]` is the first job
/// with job `i`'s inputs, and `members[i]` (for `rep[i] == i`) lists every
/// job with them (itself included). `worst_torques_at` is a deterministic function of its
/// job's key (pose data must be a pure function of candidate and pose,
/// [`Evaluator::pose_data`]; a kept clarabel solver returns bit for bit
/// what a fresh one does, whichever grasps it held before), so a
/// representative's worst torques are every member's, bit for bit.
///
/// Memory stays at one hash per job: keys are hashed in parallel, and only
/// jobs whose hash repeats have their keys (and the earlier jobs' of the
/// same hash) rebuilt and compared in full, so a hash collision never merges
/// two jobs.
fn distinct_jobs<E: Evaluator + ?Sized>(
    eval: &E,
    cands: &[usize],
    jobs: &[(usize, usize)],
) -> crate::Result<(Vec<usize>, Vec<Vec<usize>>)> {
    let hashes: Vec<u64> = jobs
        .par_iter()
        .map_init(
            || (crate::sub1::PoseBuf::default(), JobKey::default()),
            |(buf, key), &(r, pose)| {
                key.fill(eval, cands[r], pose, buf)?;
                Ok(key.hash64())
            },
        )
        .collect::<crate::Result<_>>()?;
    let mut by_hash: std::collections::HashMap<u64, Vec<usize>> = Default::default();
    let mut rep: Vec<usize> = (0..jobs.len()).collect();
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); jobs.len()];
    let mut buf = crate::sub1::PoseBuf::default();
    let (mut ka, mut kb) = (JobKey::default(), JobKey::default());
    for (i, &h) in hashes.iter().enumerate() {
        let earlier = by_hash.entry(h).or_default();
        if !earlier.is_empty() {
            let (r, pose) = jobs[i];
            ka.fill(eval, cands[r], pose, &mut buf)?;
            for &e in earlier.iter() {
                let (re, pe) = jobs[e];
                kb.fill(eval, cands[re], pe, &mut buf)?;
                if ka == kb {
                    rep[i] = e;
                    break;
                }
            }
        }
        if rep[i] == i {
            earlier.push(i);
        }
        members[rep[i]].push(i);
    }
    Ok((rep, members))
}

/// The effort-limit test of the search (`search.effort_limits`).
struct EffortCheck<'a> {
    /// Evaluator with `1 / effort` joint weights, or `None` when the
    /// search's own objective is the effort ratio (then `rho <= 1` is the test).
    scaled: Option<GraspEvaluator<'a>>,
    /// Subproblem 2 backend of the extra solves.
    backend: sub2::Sub2Backend,
    /// (candidate, pose, ratio) of the candidates not admitted.
    failed: std::sync::Mutex<Vec<(usize, usize, f64)>>,
    /// Tests decided without a solve ([`EFFORT_SURE`]).
    shortcuts: &'a AtomicU64,
}

/// Slack of the effort test: a ratio up to `1 + EFFORT_SLACK` is within the limits.
const EFFORT_SLACK: f64 = 1e-9;

/// A candidate with `rho * max_i w_i <= EFFORT_SURE` (`w_i = 1 / effort_i`)
/// is within every limit without a solve: at each triple the search's own
/// optimum `tau*` (`max_i |tau*_i| <= rho`) is feasible for the weighted
/// program, so the weighted optimum is `<= max_i w_i |tau*_i| <= rho max_i
/// w_i`. The margin below 1 covers the rounding of the solvers' values
/// (~1e-8 relative at worst, clarabel) many times over.
const EFFORT_SURE: f64 = 1.0 - 1e-6;

impl EffortCheck<'_> {
    /// `None` if candidate k is within every joint's effort at every pose and
    /// vertex pair, else the first (pose, ratio) found above it.
    fn exceeds(
        &self,
        k: usize,
        rho: f64,
        argmax: VertexIdx,
    ) -> crate::Result<Option<(usize, f64)>> {
        let Some(eval) = &self.scaled else {
            return Ok((rho > 1.0 + EFFORT_SLACK).then_some((argmax.pose, rho)));
        };
        let w_max = eval
            .joint_weights
            .as_ref()
            .map_or(1.0, |w| w.iter().fold(0.0f64, |m, &x| m.max(x)));
        if rho * w_max <= EFFORT_SURE {
            self.shortcuts.fetch_add(1, Ordering::Relaxed);
            return Ok(None);
        }
        let mut ws = Sub2Solver::with_backend(self.backend.clone());
        let o = crate::sub1::Sub1Options {
            bound: Some(1.0 + EFFORT_SLACK),
            ..Default::default()
        };
        Ok(match crate::sub1::sub1(&mut ws, eval, k, &o)?.result {
            crate::sub1::Sub1Result::Feasible { .. } => None,
            crate::sub1::Sub1Result::Exceeded { at, value } => Some((at.pose, value)),
            crate::sub1::Sub1Result::Infeasible { at } => Some((at.pose, f64::INFINITY)),
        })
    }
}

/// The Subproblem 2 value (N m) of candidate `k` at every vertex triple,
/// `values[I][j][xi]` (pose, acceleration vertex, force vertex); `None`
/// where Subproblem 2 is infeasible. Solved with `backend` (the run's
/// solver, so the maximum is the table's rho). For `solve --detail`.
pub fn sub2_values<E: Evaluator + ?Sized>(
    eval: &E,
    k: usize,
    backend: sub2::Sub2Backend,
) -> crate::Result<Vec<Vec<Vec<Option<f64>>>>> {
    let tv = eval.vertices();
    let mut ws = Sub2Solver::with_backend(backend);
    let mut out = Vec::with_capacity(tv.n_poses());
    let mut buf = crate::sub1::BufGuard::take();
    for pose in 0..tv.n_poses() {
        let pd = eval.pose_data_buf(k, pose, buf.get())?;
        ws.set_grasp(&pd.inst)?;
        let mut per_acc = Vec::with_capacity(tv.acc[pose].len());
        for a in &tv.acc[pose] {
            let mut row = Vec::with_capacity(tv.force[pose].len());
            for (xi, w) in tv.force[pose].iter().enumerate() {
                row.push(match ws.solve_value(a, w, pd.g_r_for(xi)?)? {
                    sub2::Sub2Value::Optimal { rho, .. } => Some(rho),
                    _ => None,
                });
            }
            per_acc.push(row);
        }
        out.push(per_acc);
    }
    Ok(out)
}

/// An evaluator that counts pose loads for progress display and applies the
/// effort limits.
struct CountingEval<'a> {
    inner: GraspEvaluator<'a>,
    progress: &'a Progress,
    effort: Option<EffortCheck<'a>>,
}

impl Evaluator for CountingEval<'_> {
    fn n_candidates(&self) -> usize {
        self.inner.n_candidates()
    }
    fn vertices(&self) -> &TaskVertices {
        self.inner.vertices()
    }
    fn pose_data(
        &self,
        candidate: usize,
        pose: usize,
    ) -> crate::Result<std::borrow::Cow<'_, crate::sub1::PoseData>> {
        self.progress.pose_loads.fetch_add(1, Ordering::Relaxed);
        self.inner.pose_data(candidate, pose)
    }
    fn pose_data_buf<'s>(
        &'s self,
        candidate: usize,
        pose: usize,
        buf: &'s mut crate::sub1::PoseBuf,
    ) -> crate::Result<&'s crate::sub1::PoseData> {
        self.progress.pose_loads.fetch_add(1, Ordering::Relaxed);
        self.inner.pose_data_buf(candidate, pose, buf)
    }
    fn admit(&self, candidate: usize, rho: f64, argmax: VertexIdx) -> crate::Result<bool> {
        let Some(e) = &self.effort else {
            return Ok(true);
        };
        match e.exceeds(candidate, rho, argmax)? {
            None => Ok(true),
            Some((pose, ratio)) => {
                e.failed
                    .lock()
                    .unwrap_or_else(|p| p.into_inner())
                    .push((candidate, pose, ratio));
                Ok(false)
            }
        }
    }
}

/// Everything a spatial run produced: the common output and the stage
/// counts of the spatial generator.
#[derive(Debug, Clone)]
pub struct SpatialRunOutput {
    /// Candidates, search, table (as for planar runs).
    pub run: RunOutput,
    /// What each generation stage kept.
    pub report: candidates::spatial_gen::SpatialGenReport,
    /// IK runs and interference queries of the generation.
    pub work: candidates::spatial_gen::GenWork,
    /// Per-finger and palm rejections (when `record_pruned`).
    pub finger_pruned: Vec<candidates::spatial_gen::FingerPruneRecord>,
}

/// Build the evaluator of a spatial setup over `candidates` (Mode::Spatial,
/// exact second-order friction cones).
pub fn spatial_evaluator<'a>(
    s: &'a candidates::spatial_setup::SpatialSetup,
    candidates: &'a [Candidate],
) -> GraspEvaluator<'a> {
    let vertices = task_vertices(&s.ras, &s.refs);
    GraspEvaluator {
        hand: &s.hand,
        candidates,
        vertices,
        gravity: s.refs.iter().map(|r| Vec3::from(r.gravity)).collect(),
        object: s.inertia,
        mu: s.mu,
        mode: Mode::Spatial,
        cone: ConeKind::Exact,
        joint_weights: None,
    }
}

/// Run a spatial task: spatial candidate generation, kinematic test,
/// branch and bound (or exhaustive), table. Deterministic for any thread count.
pub fn run_spatial(
    s: &candidates::spatial_setup::SpatialSetup,
    opts: &RunOptions,
    progress: &Progress,
) -> Result<SpatialRunOutput, SolveError> {
    run_spatial_with(s, opts, progress, |work| {
        candidates::spatial_gen::generate_spatial_with(s, opts.record_pruned, work)
    })
}

/// [`run_spatial`] with the candidate set made by `generate` (called once,
/// inside the run's thread pool, with the progress counter): it must return
/// what [`candidates::spatial_gen::generate_spatial_with`] would for `s`
/// and `opts.record_pruned`, e.g. a stored copy of an earlier generation of
/// the same inputs (the CLI's candidate cache). The `generate` stage time
/// is `generate`'s.
pub fn run_spatial_with(
    s: &candidates::spatial_setup::SpatialSetup,
    opts: &RunOptions,
    progress: &Progress,
    generate: impl FnOnce(&candidates::progress::WorkCounter) -> candidates::spatial_gen::SpatialGenerated
        + Send,
) -> Result<SpatialRunOutput, SolveError> {
    in_pool(opts.threads, || {
        let mut timings = Timings::default();
        let t = Instant::now();
        progress.phase.store(0, Ordering::Relaxed);
        let g = generate(&progress.work);
        timings.generate = t.elapsed();
        let template = spatial_evaluator(s, &[]);
        let generated = (g.candidates, g.stats, g.pruned);
        let run = search_generated(generated, &template, opts, progress, timings)?;
        Ok(SpatialRunOutput {
            run,
            report: g.report,
            work: g.work,
            finger_pruned: g.finger_pruned,
        })
    })
}

/// An empty candidate (no allocation), left in a candidate's place while it
/// is moved out.
fn placeholder() -> Candidate {
    Candidate {
        base_index: 0,
        X_WP: model::math::Iso3::identity(),
        tips: Vec::new(),
        branches: Vec::new(),
        poses: Vec::new(),
    }
}

/// A copy of `t` over other candidates.
fn with_candidates<'a>(t: &GraspEvaluator<'a>, candidates: &'a [Candidate]) -> GraspEvaluator<'a> {
    GraspEvaluator {
        hand: t.hand,
        candidates,
        vertices: t.vertices.clone(),
        gravity: t.gravity.clone(),
        object: t.object,
        mu: t.mu,
        mode: t.mode,
        cone: t.cone,
        joint_weights: t.joint_weights.clone(),
    }
}

/// Kinematic test, search and table over generated candidates (the part of
/// a run after generation, common to every generator).
fn search_generated(
    (mut candidates, mut gen, mut pruned): (Vec<Candidate>, GenStats, Vec<PruneRecord>),
    template: &GraspEvaluator<'_>,
    opts: &RunOptions,
    progress: &Progress,
    mut timings: Timings,
) -> Result<RunOutput, SolveError> {
    let make_eval = |c| GraspEvaluator {
        joint_weights: None,
        ..with_candidates(template, c)
    };
    let ratio = opts.objective == task::Objective::EffortRatio;
    let weights = if ratio || opts.effort_limits {
        let w = effort_weights(template.hand, ratio)?;
        // Joints without a limit get a weight far below every limited one
        // (the change of variables needs W invertible); no limit at all: no test.
        let min = w
            .iter()
            .copied()
            .filter(|&x| x > 0.0)
            .fold(f64::INFINITY, f64::min);
        min.is_finite().then(|| {
            w.iter()
                .map(|&x| if x > 0.0 { x } else { 1e-6 * min })
                .collect::<Vec<f64>>()
        })
    } else {
        None
    };
    let search_eval = |c| GraspEvaluator {
        joint_weights: if ratio { weights.clone() } else { None },
        ..with_candidates(template, c)
    };
    progress.phase.store(1, Ordering::Relaxed);
    let t = Instant::now();
    progress
        .work
        .start("kinematic test: candidates", candidates.len() as u64);
    let kin: Vec<Option<(usize, usize)>> = {
        let eval = make_eval(&candidates);
        (0..candidates.len())
            .into_par_iter()
            .map_init(
                || {
                    (
                        crate::eval::EvalScratch::new(eval.hand),
                        KinWork::default(),
                        (DMat::zeros(0, 0), DMat::zeros(0, 0)),
                    )
                },
                |(s, kw, jg), k| {
                    let r = kinematic_failure_grasp(&eval, k, s, kw, jg);
                    progress.work.add(1);
                    r
                },
            )
            .collect::<crate::Result<_>>()?
    };
    let mut searched = Vec::new();
    for (k, f) in kin.iter().enumerate() {
        match f {
            None => searched.push(k),
            Some((pose, _)) => {
                gen.add(*pose, PruneReason::KinematicallyInfeasible, 1);
                gen.kept -= 1;
                if opts.record_pruned {
                    pruned.push(PruneRecord::of(
                        &candidates[k],
                        PruneReason::KinematicallyInfeasible,
                        *pose,
                        "G^T a not in the range of J".into(),
                    ));
                }
            }
        }
    }
    timings.kinematic = t.elapsed();
    // Positions (in `searched`) of this run's part.
    let part_pos: Vec<usize> = (0..searched.len())
        .filter(|&i| opts.shard.is_none_or(|sh| sh.owns(i)))
        .collect();
    let part: Vec<usize> = part_pos.iter().map(|&i| searched[i]).collect();
    // The searched candidates, moved out of `candidates` (and back at the
    // end: `restore`) rather than copied; a shard copies them (its grasp
    // groups need the whole searched list below).
    let moved = opts.shard.is_none();
    let kept: Vec<Candidate> = part
        .iter()
        .map(|&k| {
            if moved {
                std::mem::replace(&mut candidates[k], placeholder())
            } else {
                candidates[k].clone()
            }
        })
        .collect();
    let restore = |candidates: &mut Vec<Candidate>, kept: Vec<Candidate>| {
        if moved {
            for (&k, c) in part.iter().zip(kept) {
                candidates[k] = c;
            }
        }
    };
    let effort = (opts.effort_limits && weights.is_some()).then(|| EffortCheck {
        scaled: (!ratio).then(|| GraspEvaluator {
            joint_weights: weights.clone(),
            ..with_candidates(template, &kept)
        }),
        backend: opts.solver.clone(),
        failed: Default::default(),
        shortcuts: &progress.effort_shortcuts,
    });
    let eval = CountingEval {
        inner: search_eval(&kept),
        progress,
        effort,
    };
    let vertices = eval.inner.vertices.clone();
    if opts.top_k == 0 || kept.is_empty() {
        drop(eval);
        restore(&mut candidates, kept);
        return Ok(RunOutput {
            candidates,
            searched,
            part,
            gen,
            pruned,
            search: None,
            table: vec![],
            vertices,
            timings,
        });
    }
    progress.phase.store(2, Ordering::Relaxed);
    let t = Instant::now();
    // Grasp groups of every searched candidate (a shard groups the whole
    // list, so its group ids and sizes are the unsharded run's), then of
    // this run's part.
    // (Both serial passes over the candidates; run side by side.)
    let (groups_all, on_table) = rayon::join(
        || match opts.distinct {
            DistinctMode::Contacts { tol } if opts.shard.is_none() => {
                Some(candidates::candidate::grasp_groups(&kept, tol))
            }
            DistinctMode::Contacts { tol } => {
                let all: Vec<Candidate> = searched.iter().map(|&k| candidates[k].clone()).collect();
                Some(candidates::candidate::grasp_groups(&all, tol))
            }
            DistinctMode::Candidates => None,
        },
        || checkpoint_observer(progress, &kept),
    );
    let groups = groups_all
        .as_ref()
        .map(|g| std::sync::Arc::new(part_pos.iter().map(|&i| g[i]).collect::<Vec<u32>>()));
    let so = SearchOptions {
        top_k: opts.top_k.max(1),
        early_exit: opts.early_exit,
        solver: opts.solver.clone(),
        on_table,
        groups: groups.clone(),
        progress: crate::bnb::ProgressSink(Some(progress.work.clone())),
        seed: opts.seed,
        ..SearchOptions::default()
    };
    let res: SearchResult = match opts.method {
        Method::BranchAndBound => branch_and_bound(&eval, &so)?,
        Method::Exhaustive => exhaustive(&eval, &so)?,
    };
    timings.search = t.elapsed();
    if let Some(e) = &eval.effort {
        let mut failed = std::mem::take(&mut *e.failed.lock().unwrap_or_else(|p| p.into_inner()));
        failed.sort_by_key(|f| f.0);
        for (k, pose, r) in failed {
            gen.add(pose, PruneReason::EffortLimit, 1);
            if opts.record_pruned {
                pruned.push(PruneRecord::of(
                    &kept[k],
                    PruneReason::EffortLimit,
                    pose,
                    format!("max |tau_i| / effort_i >= {r:.6} > 1"),
                ));
            }
        }
    }
    progress.phase.store(3, Ordering::Relaxed);
    progress
        .work
        .start("table: worst torques per row", res.table.len() as u64);
    let t = Instant::now();
    let cands: Vec<usize> = res.table.iter().map(|e| e.candidate).collect();
    let mut worst_rows = table_worst_torques(&eval, &cands, &progress.work)?;
    let table = res
        .table
        .iter()
        .enumerate()
        .map(|(r, e)| {
            let mut worst = std::mem::take(&mut worst_rows[r]);
            if let (true, Some(w)) = (ratio, &weights) {
                // Back to N m from the weighted torques.
                for (t, wi) in worst.iter_mut().zip(w) {
                    *t /= wi;
                }
            }
            Ok(TableRow {
                rank: r + 1,
                candidate: part[e.candidate],
                rho: e.rho,
                binding: e.argmax,
                worst_torque: worst,
                same_grasp: groups_all.as_ref().map_or(1, |g| {
                    let id = g[part_pos[e.candidate]];
                    g.iter().filter(|&&x| x == id).count()
                }),
                group: groups_all.as_ref().map(|g| g[part_pos[e.candidate]]),
            })
        })
        .collect::<crate::Result<Vec<_>>>()?;
    timings.table = t.elapsed();
    progress.phase.store(4, Ordering::Relaxed);
    drop(eval);
    restore(&mut candidates, kept);
    Ok(RunOutput {
        candidates,
        searched,
        part,
        gen,
        pruned,
        search: Some(res.stats),
        table,
        vertices,
        timings,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sets::planar_candidate_set;
    use crate::sub1::CandidateSet;

    /// 4 random planar candidates, 3 poses x 2 accelerations x 3 forces
    /// (the same vertices at every pose), where candidate 2 at pose 1 is a
    /// copy of candidate 0 at pose 2, and candidate 3 at pose 0 is a copy of
    /// candidate 1 at pose 0 but for one ulp of one `g_r` entry.
    fn set_with_copies() -> CandidateSet {
        let mut set = planar_candidate_set(31, 4, 3, 2, 3);
        set.candidates[2].poses[1] = set.candidates[0].poses[2].clone();
        let mut near = set.candidates[1].poses[0].clone();
        let x = &mut near.g_r[1][0];
        *x = f64::from_bits(x.to_bits() + 1);
        set.candidates[3].poses[0] = near;
        set
    }

    /// The kinematic test on a 12x16 J of four 3x4 finger blocks (the
    /// four-finger Allegro shape; random entries, condition number 18.95;
    /// found by h1's probe of nalgebra's SVD) and a random b. Every block has
    /// full row rank, so J x = b is solvable for every b: the test must pass.
    /// nalgebra's SVD solve of this J leaves a residual above the 1e-8 cut
    /// (asserted, so the case keeps its point). Then a rank-deficient J with
    /// a known range (a zero row, a row the sum of two others, a zero
    /// column): b inside passes, b off either deficiency fails, at the
    /// right vertex.
    #[test]
    fn kinematic_test_passes_a_full_rank_j_that_nalgebras_svd_fails() {
        const BLOCKS: [[f64; 4]; 12] = [
            [
                -0.00540719201360439,
                -0.004245530335318682,
                0.01964183034627992,
                -0.03485737352527448,
            ],
            [
                0.028836955707445912,
                0.03842211702834483,
                -0.024350326866650254,
                0.047821863946574165,
            ],
            [
                -0.020709677868359557,
                0.041150738041501135,
                0.014628597588772309,
                0.0406771191958985,
            ],
            [
                0.04898716651037819,
                -0.022334264859596678,
                -0.006684907893032344,
                -0.04629700977472036,
            ],
            [
                0.019907840101681475,
                0.04279308279516201,
                0.03031567567859539,
                -0.021920007010400623,
            ],
            [
                0.04446795949069611,
                0.041445102233419455,
                0.029486939338115217,
                -0.025823522466556604,
            ],
            [
                0.002505375500799112,
                -0.0010745354021055697,
                -0.002595430847637548,
                -0.008491848881775522,
            ],
            [
                -0.01820877337409227,
                -0.032740966698178865,
                0.03430261994634517,
                0.038325009267728596,
            ],
            [
                -0.03945836729820375,
                -0.035275191941797235,
                -0.0219946574613638,
                -0.02845266125656396,
            ],
            [
                0.04737060772956267,
                -0.04763145716587326,
                0.04982673218126227,
                -0.034762524146308336,
            ],
            [
                -0.021297029475421315,
                0.010210126690179545,
                0.04308426780180389,
                -0.0030483823345305084,
            ],
            [
                -0.01634664023487754,
                0.012460563384004631,
                0.03203363711203538,
                0.007120954242978705,
            ],
        ];
        const B: [f64; 12] = [
            0.1424352585397165,
            -0.31744577546337094,
            0.35039645994247326,
            0.28019906340322254,
            -0.0030985158138447932,
            0.3366948071600102,
            0.47634517797314957,
            -0.2654781814369932,
            0.21434876068674436,
            0.34569317122172694,
            0.2908297560446583,
            0.2139824952206386,
        ];
        let mut j = DMat::zeros(12, 16);
        for (r, row) in BLOCKS.iter().enumerate() {
            for (c, &v) in row.iter().enumerate() {
                j[(r, 4 * (r / 3) + c)] = v;
            }
        }
        let b = DVec::from_row_slice(&B);
        let svd = j.clone().svd(true, true);
        let x = svd.solve(&b, 1e-10 * svd.singular_values.max()).unwrap();
        let nalgebra = (&j * &x - &b).norm() / b.norm();
        assert!(nalgebra > 1e-8, "nalgebra's residual {nalgebra:e}");
        let g = DMat::identity(12, 12); // G^T a = a
        let mut kw = KinWork::default();
        assert_eq!(
            kinematic_failure_at(&j, &g, std::slice::from_ref(&b), &mut kw).unwrap(),
            None
        );
        assert!(kw.off.is_empty(), "full row rank: nothing off the range");
        let mut j2 = j.clone();
        for c in 4..8 {
            j2[(5, c)] = j2[(3, c)] + j2[(4, c)];
        }
        for c in 0..16 {
            j2[(0, c)] = 0.0;
        }
        for r in 0..12 {
            j2[(r, 13)] = 0.0;
        }
        // The range of j2: zero in row 0, and b5 = b3 + b4.
        let mut inside = b.clone();
        inside[0] = 0.0;
        inside[5] = inside[3] + inside[4];
        assert_eq!(
            kinematic_failure_at(&j2, &g, std::slice::from_ref(&inside), &mut kw).unwrap(),
            None
        );
        assert_eq!(kw.off.len(), 2, "rank 10 of 12");
        let mut off_rank = inside.clone();
        off_rank[5] += 1e-3;
        let mut off_zero = inside.clone();
        off_zero[0] = 1e-3;
        let acc = [inside, off_rank, off_zero];
        assert_eq!(
            kinematic_failure_at(&j2, &g, &acc, &mut kw).unwrap(),
            Some(1)
        );
        assert_eq!(
            kinematic_failure_at(&j2, &g, &acc[2..], &mut kw).unwrap(),
            Some(0)
        );
        // A tall J (more contact rows than joints, planar enveloping): the
        // range of [1 0; 0 1; 1 1] is b3 = b1 + b2.
        let tall = DMat::from_row_slice(3, 2, &[1.0, 0.0, 0.0, 1.0, 1.0, 1.0]);
        let g3 = DMat::identity(3, 3);
        let ok = DVec::from_row_slice(&[0.3, -0.2, 0.1]);
        let bad = DVec::from_row_slice(&[0.3, -0.2, 0.2]);
        assert_eq!(
            kinematic_failure_at(&tall, &g3, &[ok.clone(), bad], &mut kw).unwrap(),
            Some(1)
        );
        assert_eq!(
            kinematic_failure_at(&tall, &g3, &[ok], &mut kw).unwrap(),
            None
        );
    }

    /// Jobs (row r, pose p) are numbered r * 3 + p: only the exact copy is
    /// grouped with its original (job 7 = (2, 1) with job 2 = (0, 2)); the
    /// one-ulp copy and every other job stand alone, and a row repeating a
    /// candidate shares all of its jobs.
    #[test]
    fn only_bit_identical_jobs_are_grouped() {
        let set = set_with_copies();
        let jobs: Vec<(usize, usize)> = (0..4).flat_map(|r| (0..3).map(move |p| (r, p))).collect();
        let (rep, members) = distinct_jobs(&set, &[0, 1, 2, 3], &jobs).unwrap();
        for (i, &r) in rep.iter().enumerate() {
            assert_eq!(r, if i == 7 { 2 } else { i }, "job {i}");
        }
        assert_eq!(members[2], vec![2, 7]);
        assert!(members[7].is_empty());
        assert_eq!(members[9], vec![9]);
        // Rows 0 and 2 both candidate 1: row 2's jobs are row 0's.
        let jobs: Vec<(usize, usize)> = (0..3).flat_map(|r| (0..3).map(move |p| (r, p))).collect();
        let (rep, _) = distinct_jobs(&set, &[1, 0, 1], &jobs).unwrap();
        assert_eq!(rep, vec![0, 1, 2, 3, 4, 5, 0, 1, 2]);
    }

    /// The table's worst torques (grouped jobs, two threads) are, bit for
    /// bit, those of [`worst_torques`] run candidate by candidate with one
    /// sequential solver (no grouping), and every row is counted done.
    #[test]
    fn table_worst_torques_equal_the_sequential_ones_bit_for_bit() {
        let set = set_with_copies();
        let cands = [2, 0, 3, 1, 0];
        let work = candidates::progress::WorkCounter::default();
        work.start("table", cands.len() as u64);
        let rows = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap()
            .install(|| table_worst_torques(&set, &cands, &work))
            .unwrap();
        assert_eq!(work.snapshot().done, cands.len() as u64);
        for (r, &k) in cands.iter().enumerate() {
            let direct = worst_torques(&set, k).unwrap();
            assert_eq!(direct.len(), 4);
            assert!(direct.iter().all(|&t| t > 0.0), "candidate {k}: {direct:?}");
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&rows[r]), bits(&direct), "row {r} (candidate {k})");
        }
    }
}
