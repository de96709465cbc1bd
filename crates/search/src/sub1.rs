//! Subproblem 1 (SPEC §3): one candidate grasp, the worst case over object
//! poses `B_I`, acceleration vertices `a_j` and force vertices `w_xi`.
//!
//! `rho(C_r) = max_(I, j, xi) rho_2(C_kI, a_j, w_xi)`; infeasible at any
//! vertex means the candidate is out. The vertex sets are task data, common to
//! all candidates ([`TaskVertices`]); the grasp matrices at each pose are
//! candidate data, provided lazily by an [`Evaluator`] (real candidates
//! compute them on the fly).
//!
//! Evaluation order (deterministic): values already known (`known`, e.g.
//! probes of the branch and bound) first, then the `hint` vertex, then the
//! hint's pose, then the other poses in ascending order; within a pose
//! `(j, xi)` in lexicographic order. The pose-major order keeps the number of
//! grasp reloads (`update_A`) at one per pose. The reported `argmax` does not
//! depend on the order: among exactly equal maxima the lexicographically
//! smallest `(I, j, xi)` is reported.

use crate::error::{Error, Result};
use crate::math::DVec;
use std::borrow::Cow;
use sub2::{Sub2Instance, Sub2Solver, Sub2Value};

/// Index of one Subproblem 2 of a candidate: pose `I`, acceleration vertex
/// `j`, force vertex `xi`. Ordered lexicographically (pose, acc, force).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct VertexIdx {
    /// Object pose index `I`.
    pub pose: usize,
    /// Acceleration vertex index `j`.
    pub acc: usize,
    /// Force vertex index `xi`.
    pub force: usize,
}

/// The task's vertex sets per pose (common to all candidates).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TaskVertices {
    /// `acc[I][j]`: required object acceleration `r_dd` (D; m/s^2, rad/s^2).
    pub acc: Vec<Vec<DVec>>,
    /// `force[I][xi]`: required equilibrium wrench `w_d` (D; N, N m).
    pub force: Vec<Vec<DVec>>,
}

impl TaskVertices {
    /// Number of poses `n_b`.
    pub fn n_poses(&self) -> usize {
        self.acc.len()
    }

    /// Total number of vertex triples `(I, j, xi)`.
    pub fn n_triples(&self) -> usize {
        self.acc
            .iter()
            .zip(&self.force)
            .map(|(a, f)| a.len() * f.len())
            .sum()
    }

    /// `true` if `v` indexes an existing triple.
    pub fn contains(&self, v: VertexIdx) -> bool {
        v.pose < self.n_poses()
            && v.acc < self.acc[v.pose].len()
            && v.force < self.force[v.pose].len()
    }

    /// Checks that there is at least one pose, every pose has at least one
    /// vertex of each kind, and all vectors have the same dimension.
    pub fn validate(&self) -> Result<()> {
        if self.acc.is_empty() || self.acc.len() != self.force.len() {
            return Err(Error::Dimension(format!(
                "task vertices: {} acceleration pose lists, {} force pose lists (need equal, >= 1)",
                self.acc.len(),
                self.force.len()
            )));
        }
        let dd = self.acc[0].first().map_or(0, |v| v.len());
        for (i, (a, f)) in self.acc.iter().zip(&self.force).enumerate() {
            if a.is_empty() || f.is_empty() {
                return Err(Error::Dimension(format!(
                    "pose {i} has no acceleration or no force vertex"
                )));
            }
            if a.iter().chain(f.iter()).any(|v| v.len() != dd) {
                return Err(Error::Dimension(format!(
                    "pose {i}: vertex dimensions differ from {dd}"
                )));
            }
        }
        Ok(())
    }
}

/// A candidate's data at one pose: the Subproblem 2 matrices and the finger
/// gravity torque.
#[derive(Clone, Debug, PartialEq)]
pub struct PoseData {
    /// Grasp matrices at this pose.
    pub inst: Sub2Instance,
    /// Finger gravity torque `g_r` (M; N m): either one vector (gravity fixed)
    /// or one per force vertex `xi` of this pose (gravity following the
    /// gravitational part of `w_xi`, SPEC §2).
    pub g_r: Vec<DVec>,
}

impl PoseData {
    /// The gravity torque for force vertex `force`.
    pub fn g_r_for(&self, force: usize) -> Result<&DVec> {
        match self.g_r.len() {
            1 => Ok(&self.g_r[0]),
            n if force < n => Ok(&self.g_r[force]),
            n => Err(Error::Dimension(format!(
                "g_r has {n} vectors, force vertex {force} requested (need 1 or one per force vertex)"
            ))),
        }
    }
}

/// A caller's reusable buffer for [`Evaluator::pose_data_buf`]: room for
/// one pose's data and the evaluator's work data, so that evaluators that
/// compute the data on the fly allocate nothing in steady state. Keep one
/// per worker.
#[derive(Debug, Default)]
pub struct PoseBuf {
    pd: Option<PoseData>,
    scratch: Option<Box<crate::eval::EvalScratch>>,
}

impl PoseBuf {
    /// The data buffer and a [`crate::eval::EvalScratch`] (made for `hand`
    /// on first use).
    pub(crate) fn parts(
        &mut self,
        hand: &model::Hand,
    ) -> (&mut PoseData, &mut crate::eval::EvalScratch) {
        let pd = self.pd.get_or_insert_with(crate::eval::empty_pose_data);
        let s = self
            .scratch
            .get_or_insert_with(|| Box::new(crate::eval::EvalScratch::new(hand)));
        (pd, s)
    }

    /// Keeps `pd` and returns it.
    fn store(&mut self, pd: PoseData) -> &PoseData {
        self.pd.insert(pd)
    }
}

thread_local! {
    /// The [`PoseBuf`] of the searches running on this thread ([`BufGuard`]).
    static POSE_BUF: std::cell::RefCell<Option<PoseBuf>> = const { std::cell::RefCell::new(None) };
}

/// This thread's [`PoseBuf`], taken for the guard's lifetime and given back
/// on drop (a nested user gets a fresh one).
pub(crate) struct BufGuard(Option<PoseBuf>);

impl BufGuard {
    pub(crate) fn take() -> Self {
        let b = POSE_BUF.with(|c| c.borrow_mut().take());
        BufGuard(Some(b.unwrap_or_default()))
    }

    pub(crate) fn get(&mut self) -> &mut PoseBuf {
        self.0.get_or_insert_with(PoseBuf::default)
    }
}

impl Drop for BufGuard {
    fn drop(&mut self) {
        if let Some(b) = self.0.take() {
            let _ = POSE_BUF.try_with(|c| *c.borrow_mut() = Some(b));
        }
    }
}

/// Provider of candidate data, possibly computed lazily. Must be `Sync`: the
/// branch and bound calls it from several threads.
pub trait Evaluator: Sync {
    /// Number of candidates `n_c`.
    fn n_candidates(&self) -> usize;

    /// The task's vertex sets (common to all candidates).
    fn vertices(&self) -> &TaskVertices;

    /// Candidate `candidate`'s data at pose `pose`. Must be a pure function of
    /// its arguments (the search's determinism relies on it).
    fn pose_data(&self, candidate: usize, pose: usize) -> Result<Cow<'_, PoseData>>;

    /// Exactly [`Evaluator::pose_data`], borrowed from the evaluator or
    /// written into the caller's reusable `buf` (evaluators computing on the
    /// fly refill its buffers instead of allocating). Default: `pose_data`,
    /// an owned result moved into `buf`.
    fn pose_data_buf<'s>(
        &'s self,
        candidate: usize,
        pose: usize,
        buf: &'s mut PoseBuf,
    ) -> Result<&'s PoseData> {
        Ok(match self.pose_data(candidate, pose)? {
            Cow::Borrowed(p) => p,
            Cow::Owned(p) => buf.store(p),
        })
    }

    /// Whether a candidate whose Subproblem 1 is feasible (value `rho`,
    /// binding triple `argmax`) may enter the table — e.g. the hand's joint
    /// effort limits. A candidate not admitted is eliminated and never sets
    /// the bound, so the branch and bound stays exact over the admitted
    /// candidates. Must be a pure function of the candidate. Default: all.
    fn admit(&self, candidate: usize, rho: f64, argmax: VertexIdx) -> Result<bool> {
        let _ = (candidate, rho, argmax);
        Ok(true)
    }
}

/// One candidate's precomputed data, all poses.
#[derive(Clone, Debug, PartialEq)]
pub struct CandidateData {
    /// Data per pose `I`.
    pub poses: Vec<PoseData>,
}

/// An in-memory candidate set (precomputed matrices), implementing
/// [`Evaluator`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CandidateSet {
    /// Task vertex sets.
    pub vertices: TaskVertices,
    /// Candidates.
    pub candidates: Vec<CandidateData>,
}

impl Evaluator for CandidateSet {
    fn n_candidates(&self) -> usize {
        self.candidates.len()
    }

    fn vertices(&self) -> &TaskVertices {
        &self.vertices
    }

    fn pose_data(&self, candidate: usize, pose: usize) -> Result<Cow<'_, PoseData>> {
        self.candidates
            .get(candidate)
            .and_then(|c| c.poses.get(pose))
            .map(Cow::Borrowed)
            .ok_or_else(|| {
                Error::Dimension(format!("no data for candidate {candidate}, pose {pose}"))
            })
    }
}

/// Outcome of Subproblem 1.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Sub1Result {
    /// Every Subproblem 2 is feasible; `rho` is the maximum (N m), attained
    /// at `argmax` (lexicographically smallest among exact ties).
    Feasible {
        /// Worst-case peak joint torque (N m).
        rho: f64,
        /// Binding vertex triple.
        argmax: VertexIdx,
    },
    /// Subproblem 2 is infeasible at `at` (the first found in evaluation
    /// order).
    Infeasible {
        /// The infeasible triple.
        at: VertexIdx,
    },
    /// Early exit: `value > bound` at `at` (first found in evaluation order),
    /// so `rho(C_r) >= value > bound`.
    Exceeded {
        /// The triple that exceeded the bound.
        at: VertexIdx,
        /// Its value (N m), a lower bound of the candidate's rho.
        value: f64,
    },
}

/// Options of [`sub1`].
#[derive(Clone, Copy, Debug, Default)]
pub struct Sub1Options<'a> {
    /// Early-exit threshold (N m): stop as soon as a value is strictly
    /// greater. `None`: evaluate everything.
    pub bound: Option<f64>,
    /// Triple to evaluate first (e.g. the incumbent's binding vertex).
    pub hint: Option<VertexIdx>,
    /// Already known feasible values of this candidate (not re-solved). They
    /// must be exactly what Subproblem 2 returns at those triples.
    pub known: &'a [(VertexIdx, f64)],
}

/// Result of [`sub1`] with its cost.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sub1Outcome {
    /// The outcome.
    pub result: Sub1Result,
    /// Number of Subproblem 2 solves performed.
    pub solves: usize,
}

/// Solves Subproblem 2 of candidate `candidate` at one triple.
pub fn sub2_at<E: Evaluator + ?Sized>(
    ws: &mut Sub2Solver,
    eval: &E,
    candidate: usize,
    v: VertexIdx,
) -> Result<Sub2Value> {
    let tv = eval.vertices();
    if !tv.contains(v) {
        return Err(Error::Dimension(format!("vertex {v:?} is not in the task")));
    }
    let mut buf = BufGuard::take();
    let pd = eval.pose_data_buf(candidate, v.pose, buf.get())?;
    ws.set_grasp(&pd.inst)?;
    Ok(ws.solve_value(
        &tv.acc[v.pose][v.acc],
        &tv.force[v.pose][v.force],
        pd.g_r_for(v.force)?,
    )?)
}

/// Folds the value `val` at vertex `v` into the running maximum `best`
/// (lexicographic tie rule); `Some` ends the evaluation because `val`
/// exceeds the caller's bound.
fn fold(
    val: f64,
    v: VertexIdx,
    best: &mut Option<(f64, VertexIdx)>,
    bound: Option<f64>,
) -> Option<Sub1Result> {
    if bound.is_some_and(|b| val > b) {
        return Some(Sub1Result::Exceeded { at: v, value: val });
    }
    let better = match *best {
        None => true,
        Some((b, bv)) => val > b || (val == b && v < bv),
    };
    if better {
        *best = Some((val, v));
    }
    None
}

/// One pose's part of [`sub1`], in its evaluation order.
pub(crate) struct PoseRun {
    /// Solves performed.
    pub(crate) solves: usize,
    /// Best value of the pose (tie rule of [`fold`]), if any was evaluated.
    pub(crate) best: Option<(f64, VertexIdx)>,
    /// The end of the evaluation (infeasible, or above the bound) if it
    /// came at this pose.
    pub(crate) end: Option<Sub1Result>,
    /// A NaN value was met (the tie rule then depends on the order:
    /// [`Sub1State::merge`] is not exact).
    pub(crate) nan: bool,
}

/// [`sub1`] part way: the running best (tie rule of [`fold`]), the solves
/// so far and the hint to evaluate first (not known, in the task).
pub(crate) struct Sub1State {
    best: Option<(f64, VertexIdx)>,
    solves: usize,
    /// The hint, if it is to be evaluated.
    pub(crate) hint: Option<VertexIdx>,
}

/// [`sub1`] after the known values: its state, or (`Err`) its outcome when
/// a known value ended it.
pub(crate) fn sub1_start<E: Evaluator + ?Sized>(
    eval: &E,
    opts: &Sub1Options<'_>,
) -> Result<std::result::Result<Sub1State, Sub1Outcome>> {
    let tv = eval.vertices();
    tv.validate()?;
    let mut best: Option<(f64, VertexIdx)> = None;
    for &(v, val) in opts.known {
        if !tv.contains(v) {
            return Err(Error::Dimension(format!(
                "known value at {v:?}, not a vertex of the task"
            )));
        }
        if let Some(result) = fold(val, v, &mut best, opts.bound) {
            return Ok(Err(Sub1Outcome { result, solves: 0 }));
        }
    }
    let hint = opts
        .hint
        .filter(|&h| tv.contains(h) && !opts.known.iter().any(|&(kv, _)| kv == h));
    Ok(Ok(Sub1State {
        best,
        solves: 0,
        hint,
    }))
}

/// The poses in [`sub1`]'s order: the hint's first, then the others ascending.
pub(crate) fn pose_order(n_poses: usize, hint: Option<VertexIdx>) -> Vec<usize> {
    let first_pose = hint.map_or(0, |h| h.pose);
    std::iter::once(first_pose)
        .chain((0..n_poses).filter(|&p| p != first_pose))
        .collect()
}

/// Evaluates pose `pose` of `candidate` in [`sub1`]'s order (the hint
/// first if it is at this pose, then `(j, xi)` lexicographically, known
/// triples skipped), stopping at the first infeasible triple or value above
/// the bound, its best folded from `best` (the running best of a
/// sequential evaluation, or `None`). `abort` is asked before each solve;
/// `Ok(None)` if it said to stop.
#[allow(clippy::too_many_arguments)]
pub(crate) fn run_pose<E: Evaluator + ?Sized>(
    ws: &mut Sub2Solver,
    eval: &E,
    candidate: usize,
    pose: usize,
    hint: Option<VertexIdx>,
    opts: &Sub1Options<'_>,
    best: Option<(f64, VertexIdx)>,
    abort: &dyn Fn() -> bool,
) -> Result<Option<PoseRun>> {
    let tv = eval.vertices();
    let is_known = |v: VertexIdx| opts.known.iter().any(|&(kv, _)| kv == v);
    let (na, nf) = (tv.acc[pose].len(), tv.force[pose].len());
    let order = hint
        .filter(|h| h.pose == pose)
        .into_iter()
        .chain((0..na).flat_map(|acc| (0..nf).map(move |force| VertexIdx { pose, acc, force })))
        .filter(|&v| !is_known(v));
    let mut run = PoseRun {
        solves: 0,
        best,
        end: None,
        nan: false,
    };
    let mut buf = BufGuard::take();
    let mut loaded: Option<&PoseData> = None;
    for (n, v) in order.enumerate() {
        if n > 0 && Some(v) == hint {
            continue; // already evaluated first
        }
        if abort() {
            return Ok(None);
        }
        if loaded.is_none() {
            let pd = eval.pose_data_buf(candidate, pose, buf.get())?;
            ws.set_grasp(&pd.inst)?;
            loaded = Some(pd);
        }
        let Some(pd) = loaded else {
            continue;
        };
        let value = ws.solve_value(
            &tv.acc[pose][v.acc],
            &tv.force[pose][v.force],
            pd.g_r_for(v.force)?,
        )?;
        run.solves += 1;
        let Some(val) = value.rho() else {
            run.end = Some(Sub1Result::Infeasible { at: v });
            return Ok(Some(run));
        };
        run.nan |= val.is_nan();
        if let Some(result) = fold(val, v, &mut run.best, opts.bound) {
            run.end = Some(result);
            return Ok(Some(run));
        }
    }
    Ok(Some(run))
}

impl Sub1State {
    /// Evaluates `pose` continuing from the running best (the sequential
    /// order); the outcome if Subproblem 1 ends there.
    pub(crate) fn step<E: Evaluator + ?Sized>(
        &mut self,
        ws: &mut Sub2Solver,
        eval: &E,
        candidate: usize,
        pose: usize,
        opts: &Sub1Options<'_>,
    ) -> Result<Option<Sub1Outcome>> {
        let run = run_pose(
            ws,
            eval,
            candidate,
            pose,
            self.hint,
            opts,
            self.best,
            &|| false,
        )?
        .ok_or_else(|| Error::Dimension("pose evaluation aborted".into()))?;
        self.best = None;
        Ok(self.merge(run))
    }

    /// Folds a pose's run into the state: adds its solves, merges its best
    /// (a run evaluated from no best: without NaN, the tie rule of [`fold`]
    /// picks the largest value, then the smallest triple, whatever the
    /// grouping; a run continued from the running best replaces it) and
    /// returns the outcome if the evaluation ended at that pose.
    pub(crate) fn merge(&mut self, run: PoseRun) -> Option<Sub1Outcome> {
        self.solves += run.solves;
        if let Some((val, v)) = run.best {
            fold(val, v, &mut self.best, None);
        }
        run.end.map(|result| Sub1Outcome {
            result,
            solves: self.solves,
        })
    }

    /// The outcome of a completed Subproblem 1 (no end on the way).
    pub(crate) fn finish(self) -> Result<Sub1Outcome> {
        match self.best {
            Some((rho, argmax)) => Ok(Sub1Outcome {
                result: Sub1Result::Feasible { rho, argmax },
                solves: self.solves,
            }),
            None => Err(Error::Dimension("the task has no vertex triple".into())),
        }
    }
}

/// Subproblem 1 of candidate `candidate` (see the module docs for the
/// evaluation order and the tie rule).
pub fn sub1<E: Evaluator + ?Sized>(
    ws: &mut Sub2Solver,
    eval: &E,
    candidate: usize,
    opts: &Sub1Options<'_>,
) -> Result<Sub1Outcome> {
    let mut st = match sub1_start(eval, opts)? {
        Ok(st) => st,
        Err(done) => return Ok(done),
    };
    for pose in pose_order(eval.vertices().n_poses(), st.hint) {
        if let Some(done) = st.step(ws, eval, candidate, pose, opts)? {
            return Ok(done);
        }
    }
    st.finish()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sets::planar_candidate_set;
    use sub2::{solve_fresh, Sub2Result};

    fn all_triples(tv: &TaskVertices) -> Vec<VertexIdx> {
        let mut out = Vec::new();
        for pose in 0..tv.n_poses() {
            for acc in 0..tv.acc[pose].len() {
                for force in 0..tv.force[pose].len() {
                    out.push(VertexIdx { pose, acc, force });
                }
            }
        }
        out
    }

    /// [`sub1`] of candidate `k` with a bound, a hint and known values,
    /// unwrapped.
    fn run(
        ws: &mut Sub2Solver,
        set: &CandidateSet,
        k: usize,
        (bound, hint, known): (Option<f64>, Option<VertexIdx>, &[(VertexIdx, f64)]),
    ) -> Sub1Outcome {
        sub1(ws, set, k, &Sub1Options { bound, hint, known }).unwrap()
    }

    /// A vertex triple.
    fn vx(pose: usize, acc: usize, force: usize) -> VertexIdx {
        VertexIdx { pose, acc, force }
    }

    #[test]
    fn sub1_is_the_max_over_fresh_sub2_solves() {
        let set = planar_candidate_set(11, 12, 2, 2, 4);
        let mut ws = Sub2Solver::new();
        let mut feasible = 0;
        for k in 0..set.n_candidates() {
            // Independent: fresh solver per triple, plain loop.
            let mut best: Option<(f64, VertexIdx)> = None;
            let mut infeasible = None;
            for v in all_triples(&set.vertices) {
                let pd = &set.candidates[k].poses[v.pose];
                let r = solve_fresh(
                    &pd.inst,
                    &set.vertices.acc[v.pose][v.acc],
                    &set.vertices.force[v.pose][v.force],
                    &pd.g_r[v.force],
                )
                .unwrap();
                match r {
                    Sub2Result::Infeasible => {
                        infeasible.get_or_insert(v);
                    }
                    Sub2Result::Optimal { rho, .. } => {
                        if best.is_none_or(|(b, _)| rho > b) {
                            best = Some((rho, v));
                        }
                    }
                }
            }
            let out = sub1(&mut ws, &set, k, &Sub1Options::default()).unwrap();
            if infeasible.is_none() {
                assert_eq!(out.solves, 16);
            }
            match (out.result, infeasible, best) {
                (Sub1Result::Infeasible { at }, Some(first), _) => assert_eq!(at, first),
                (Sub1Result::Feasible { rho, argmax }, None, Some((b, bv))) => {
                    feasible += 1;
                    assert_eq!(rho.to_bits(), b.to_bits());
                    assert_eq!(argmax, bv);
                }
                other => panic!("candidate {k}: {other:?}"),
            }
        }
        assert!(feasible >= 3, "only {feasible} feasible candidates");
    }

    #[test]
    fn early_exit_hint_and_known_are_consistent_with_full_sub1() {
        let set = planar_candidate_set(5, 30, 3, 2, 5);
        let tv = &set.vertices;
        let mut ws = Sub2Solver::new();
        let mut checked = 0;
        for k in 0..set.n_candidates() {
            let full = sub1(&mut ws, &set, k, &Sub1Options::default()).unwrap();
            match full.result {
                Sub1Result::Feasible { rho, argmax } => {
                    checked += 1;
                    assert_eq!(full.solves, tv.n_triples());
                    // A bound that is not exceeded changes nothing.
                    let same = run(&mut ws, &set, k, (Some(rho), None, &[]));
                    assert_eq!(same.result, full.result);
                    // Hints and known values change the order, not the result.
                    let hint = vx(2, 1, 3);
                    let kv = sub2_at(&mut ws, &set, k, vx(1, 0, 2)).unwrap();
                    let known = [(vx(1, 0, 2), kv.rho().unwrap())];
                    let h = run(&mut ws, &set, k, (None, Some(hint), &known));
                    assert_eq!(h.result, full.result);
                    assert_eq!(h.solves, tv.n_triples() - 1);
                    // Just below rho: early exit at a value in (bound, rho].
                    let bound = rho - 1e-6;
                    let ex = run(&mut ws, &set, k, (Some(bound), Some(hint), &[]));
                    let Sub1Result::Exceeded { at, value } = ex.result else {
                        panic!("no early exit: {ex:?}")
                    };
                    assert!(value > bound && value <= rho, "{value} {bound} {rho}");
                    assert_eq!(sub2_at(&mut ws, &set, k, at).unwrap().rho(), Some(value));
                    assert!(ex.solves <= full.solves);
                    // Starting at the binding vertex exits after one solve.
                    let ex1 = run(&mut ws, &set, k, (Some(bound), Some(argmax), &[]));
                    assert_eq!(ex1.solves, 1);
                    assert_eq!(
                        ex1.result,
                        Sub1Result::Exceeded {
                            at: argmax,
                            value: rho
                        }
                    );
                }
                Sub1Result::Infeasible { at } => {
                    assert_eq!(
                        sub2_at(&mut ws, &set, k, at).unwrap(),
                        sub2::Sub2Value::Infeasible
                    );
                    // With a bound, the candidate is still eliminated.
                    let b = run(&mut ws, &set, k, (Some(0.0), None, &[]));
                    assert!(!matches!(b.result, Sub1Result::Feasible { .. }));
                }
                Sub1Result::Exceeded { .. } => panic!("no bound given"),
            }
        }
        assert!(checked >= 5, "only {checked} feasible candidates");
    }

    #[test]
    fn argmax_tie_rule_is_lexicographic() {
        // Two poses with identical data: every value appears twice, the
        // reported argmax must be in pose 0 whatever the hint.
        let mut set = planar_candidate_set(2, 20, 1, 2, 3);
        for c in &mut set.candidates {
            let p = c.poses[0].clone();
            c.poses.push(p);
        }
        set.vertices.acc.push(set.vertices.acc[0].clone());
        set.vertices.force.push(set.vertices.force[0].clone());
        let mut ws = Sub2Solver::new();
        let mut seen = 0;
        for k in 0..set.n_candidates() {
            let a = sub1(&mut ws, &set, k, &Sub1Options::default()).unwrap();
            let hint = vx(1, 1, 2);
            let b = run(&mut ws, &set, k, (None, Some(hint), &[]));
            if let Sub1Result::Feasible { argmax, .. } = a.result {
                seen += 1;
                assert_eq!(argmax.pose, 0);
                assert_eq!(a.result, b.result);
            }
        }
        assert!(seen > 0);
    }
}
