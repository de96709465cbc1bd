//! Cost before work: the size of every stage of a run, from the task and
//! the hand alone (no contact point sampled, no palm pose built), the
//! memory the certain stages need, and an expected time from rates
//! calibrated on the development machine.
//!
//! - [`plan_task`] loads only the hand and computes the [`Plan`];
//!   [`planar_setup`](crate::setup::planar_setup) and
//!   [`spatial_setup`](crate::spatial_setup::spatial_setup) call it and
//!   refuse a task whose certain stages cannot fit in memory
//!   ([`Plan::too_big`]) before allocating them.
//! - [`Plan::large`] says why a run is large (long, or memory-hungry); the
//!   command line refuses those unless the user accepts them
//!   (`[limits] accept_large = true` or `--accept-large`).
//!
//! Stage sizes (worst cases where pruning decides):
//! - palm poses B, object poses P (B_r included), contact points N;
//! - per finger, B x N (palm pose, contact point) targets, each with
//!   `branches` IK solutions at most (planar: the 2 closed-form branches;
//!   spatial: `generation.ik_seeds` seeds), tracked at every pose;
//! - worst-case candidates: B x the product over fingers of (N x branches)
//!   (with `contacts.tips_distinct`, N, N-1, ... points);
//! - vertex pairs per pose |A_R| x |W_R|; Subproblem 1 of one candidate
//!   solves at most P x |A_R| x |W_R| Subproblem 2 programs.

use crate::setup::{load_task_hand, SetupError};
use model::Hand;
use std::fmt;
use task::size::{human_bytes, human_seconds, memory_budget_bytes, TaskCounts};
use task::{Task, TaskMode};

/// Calibrated rates (seconds per unit of work, one thread), measured on the
/// development machine (2 cores, shared) from `graspsynth solve` timings of
/// the shipped tasks; estimates are good to a factor of about 3.
pub mod rates {
    /// Planar: one finger option (closed-form IK, limits, finger/object) at one pose
    /// (paper case I: 441 us per base for 800 option-poses and 6 240 combinations).
    pub const PLANAR_OPTION_POSE_S: f64 = 0.4e-6;
    /// Planar: one combination's checks (palm, finger/finger) at all poses.
    pub const PLANAR_COMBINATION_S: f64 = 0.02e-6;
    /// Spatial: one (palm pose, contact point) target with 6 IK seeds, per
    /// pose it is tracked at, plus a fixed part (tri_finger box: 32 s for
    /// 25 200 targets at 13 poses; Allegro mug: 0.73 ms per target).
    pub const SPATIAL_TARGET_FIXED_S: f64 = 0.3e-3;
    /// Spatial: per tracked pose of a target.
    pub const SPATIAL_TARGET_POSE_S: f64 = 0.05e-3;
    /// Spatial: one combination's finger/finger checks at one pose.
    pub const SPATIAL_COMBINATION_POSE_S: f64 = 20e-6;
    /// One Subproblem 2 solve (reduced solver; clarabel is about 20x slower).
    pub const SUB2_SOLVE_S: f64 = 2.5e-6;
    /// A run whose expected time exceeds this is large (s).
    pub const LARGE_TIME_S: f64 = 600.0;
}

/// One finger's stage sizes.
#[derive(Debug, Clone, PartialEq)]
pub struct FingerPlan {
    /// Finger name.
    pub name: String,
    /// Moving joints of the finger.
    pub joints: usize,
    /// (palm pose, contact point) targets: B x N.
    pub targets: u64,
    /// Options at most: targets x branches.
    pub options_max: f64,
}

/// The memory of one stage.
#[derive(Debug, Clone, PartialEq)]
pub struct StageMemory {
    /// Stage.
    pub stage: &'static str,
    /// Bytes.
    pub bytes: f64,
    /// Task keys that set its size.
    pub keys: String,
}

/// The cost of a run, computed before any work.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// Task file.
    pub path: std::path::PathBuf,
    /// Planar or spatial.
    pub mode: TaskMode,
    /// The task's set sizes.
    pub counts: TaskCounts,
    /// IK solutions per target at most (planar 2, spatial `generation.ik_seeds`).
    pub branches: u64,
    /// Per finger.
    pub fingers: Vec<FingerPlan>,
    /// Vertex pairs |A_R| x |W_R| per pose.
    pub vertex_pairs_per_pose: u64,
    /// Subproblem 2 programs of one candidate's Subproblem 1 at most (P x pairs).
    pub triples_per_candidate: u64,
    /// Worst-case candidates (every option of every finger survives).
    pub worst_candidates: f64,
    /// Memory of the stages whose size is certain (set by the task alone).
    pub memory: Vec<StageMemory>,
    /// Memory of the worst-case candidate set.
    pub worst_candidate_bytes: f64,
    /// Expected generation time (s, on `threads` workers): every target is
    /// tried; planar combinations counted at their worst case.
    pub generation_s: f64,
    /// Worst-case search time (s, on `threads` workers): every worst-case
    /// candidate's Subproblem 1 solved to the end.
    pub worst_search_s: f64,
    /// Workers the times assume.
    pub threads: usize,
    /// The memory budget (bytes): this machine's physical memory.
    pub budget_bytes: f64,
}

/// Workers a run uses: `threads` (0 = every core), capped at the cores.
pub fn effective_threads(threads: usize) -> usize {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    if threads == 0 {
        cores
    } else {
        threads.min(cores)
    }
}

impl Plan {
    /// The plan of `task` with its (loaded) `hand`, for `threads` workers
    /// (0 = every core).
    pub fn new(task: &Task, hand: &Hand, threads: usize) -> Plan {
        let f = &task.file;
        let counts = TaskCounts::of(f);
        let b = counts.palm_poses.n as f64;
        let p = counts.object_poses.n as f64;
        let n = counts.contact_points.n as f64;
        let planar = f.mode == TaskMode::Planar;
        let branches: u64 = if planar {
            2
        } else {
            f.generation.ik_seeds as u64
        };
        let br = branches as f64;
        let fingers: Vec<FingerPlan> = hand
            .fingers
            .iter()
            .map(|fi| FingerPlan {
                name: fi.name.clone(),
                joints: fi
                    .joints
                    .iter()
                    .filter(|&&j| hand.joints[j].is_moving())
                    .count(),
                targets: counts.palm_poses.n.saturating_mul(counts.contact_points.n),
                options_max: b * n * br,
            })
            .collect();
        let nf = fingers.len();
        let mut per_base = 1.0;
        for k in 0..nf {
            let pts = if f.contacts.tips_distinct {
                (n - k as f64).max(0.0)
            } else {
                n
            };
            per_base *= pts * br;
        }
        let worst_candidates = b * per_base;
        let vertex_pairs_per_pose = counts.ras_vertices.n.saturating_mul(counts.refs_vertices.n);
        let triples_per_candidate = vertex_pairs_per_pose.saturating_mul(counts.object_poses.n);
        let nq = hand.nq() as f64;
        let workers = effective_threads(threads);
        let option_bytes = p * (nq * 8.0 + if planar { 96.0 } else { 160.0 });
        let memory = vec![
            StageMemory {
                stage: "palm poses",
                bytes: b * if planar { 24.0 } else { 128.0 },
                keys: counts.palm_poses.keys.clone(),
            },
            StageMemory {
                stage: "contact points",
                bytes: n * if planar { 48.0 } else { 3.0 * 64.0 },
                keys: counts.contact_points.keys.clone(),
            },
            StageMemory {
                stage: "vertex sets (RAS per pose, REFS)",
                bytes: (counts.ras_vertices.n as f64 * p + counts.refs_vertices.n as f64)
                    * task::size::VERTEX_BYTES,
                keys: format!(
                    "{}, {}, {}",
                    counts.ras_vertices.keys, counts.object_poses.keys, counts.refs_vertices.keys
                ),
            },
            StageMemory {
                stage: "finger options of the palm poses in work (per worker)",
                bytes: workers as f64 * nf as f64 * n * br * option_bytes,
                keys: format!(
                    "contacts.count, {}, {}",
                    if planar {
                        "2 IK branches"
                    } else {
                        "generation.ik_seeds"
                    },
                    counts.object_poses.keys
                ),
            },
        ];
        let worst_candidate_bytes = worst_candidates * (p * (nq * 8.0 + nf as f64 * 96.0) + 128.0);
        let w = workers as f64;
        let targets = b * n * nf as f64;
        let generation_s = if planar {
            (targets * br * p * rates::PLANAR_OPTION_POSE_S
                + worst_candidates * rates::PLANAR_COMBINATION_S)
                / w
        } else {
            targets
                * (br / 6.0)
                * (rates::SPATIAL_TARGET_FIXED_S + p * rates::SPATIAL_TARGET_POSE_S)
                / w
        };
        let worst_search_s =
            worst_candidates * triples_per_candidate as f64 * rates::SUB2_SOLVE_S / w;
        Plan {
            path: task.path.clone(),
            mode: f.mode,
            counts,
            branches,
            fingers,
            vertex_pairs_per_pose,
            triples_per_candidate,
            worst_candidates,
            memory,
            worst_candidate_bytes,
            generation_s,
            worst_search_s,
            threads: workers,
            budget_bytes: memory_budget_bytes() as f64,
        }
    }

    /// Memory of the certain stages (bytes).
    pub fn certain_bytes(&self) -> f64 {
        self.memory.iter().map(|m| m.bytes).sum()
    }

    /// Why the certain stages cannot fit in memory (`None` when they can):
    /// names the largest stage, its keys and the estimate.
    pub fn too_big(&self) -> Option<String> {
        let total = self.certain_bytes();
        if total <= self.budget_bytes {
            return None;
        }
        let m = self
            .memory
            .iter()
            .max_by(|a, b| a.bytes.total_cmp(&b.bytes))?;
        Some(format!(
            "the run would need about {} of memory before its first candidate ({}: {}, set by {}), more than this machine has ({}); make the set smaller",
            human_bytes(total),
            m.stage,
            human_bytes(m.bytes),
            m.keys,
            human_bytes(self.budget_bytes)
        ))
    }

    /// Why the run is large (`None` when it is not): an expected generation
    /// time above [`rates::LARGE_TIME_S`] or certain stages above a quarter
    /// of the memory.
    pub fn large(&self) -> Option<String> {
        if self.generation_s > rates::LARGE_TIME_S {
            let keys = if self.mode == TaskMode::Planar {
                format!(
                    "{}, contacts.count, the hand's {} fingers",
                    self.counts.palm_poses.keys,
                    self.fingers.len()
                )
            } else {
                format!(
                    "{}, contacts.count, generation.ik_seeds, {}",
                    self.counts.palm_poses.keys, self.counts.object_poses.keys
                )
            };
            return Some(format!(
                "expected candidate generation time {} on {} thread(s) (set by {})",
                human_seconds(self.generation_s),
                self.threads,
                keys
            ));
        }
        if self.certain_bytes() > self.budget_bytes / 4.0 {
            return Some(format!(
                "about {} of memory before the first candidate, more than a quarter of this machine's {}",
                human_bytes(self.certain_bytes()),
                human_bytes(self.budget_bytes)
            ));
        }
        None
    }

    /// The checked error of [`Plan::too_big`].
    pub fn check_memory(&self) -> Result<(), SetupError> {
        match self.too_big() {
            Some(m) => Err(SetupError::TooBig {
                path: self.path.clone(),
                message: m,
            }),
            None => Ok(()),
        }
    }
}

fn num(x: f64) -> String {
    if x < 1e7 {
        format!("{x:.0}")
    } else {
        format!("{x:.3e}")
    }
}

impl fmt::Display for Plan {
    fn fmt(&self, o: &mut fmt::Formatter<'_>) -> fmt::Result {
        let c = &self.counts;
        writeln!(o, "plan of {} ({:?}):", self.path.display(), self.mode)?;
        writeln!(
            o,
            "  palm poses B            {:>12}   ({})",
            c.palm_poses.n, c.palm_poses.keys
        )?;
        writeln!(
            o,
            "  object poses P          {:>12}   ({})",
            c.object_poses.n, c.object_poses.keys
        )?;
        writeln!(
            o,
            "  contact points N        {:>12}   ({})",
            c.contact_points.n, c.contact_points.keys
        )?;
        writeln!(
            o,
            "  vertex pairs per pose   {:>12}   ({} RAS x {} REFS; {}, {})",
            self.vertex_pairs_per_pose,
            c.ras_vertices.n,
            c.refs_vertices.n,
            c.ras_vertices.keys,
            c.refs_vertices.keys
        )?;
        for f in &self.fingers {
            writeln!(
                o,
                "  finger {:<16} {:>12} targets (B x N), at most {} options ({} joints, {} IK solutions per target)",
                f.name,
                f.targets,
                num(f.options_max),
                f.joints,
                self.branches
            )?;
        }
        writeln!(
            o,
            "  worst-case candidates   {:>12}   (every option of every finger kept), {} of memory",
            num(self.worst_candidates),
            human_bytes(self.worst_candidate_bytes)
        )?;
        writeln!(
            o,
            "  Subproblem 2 programs   {:>12}   per candidate at most (P x pairs)",
            self.triples_per_candidate
        )?;
        writeln!(o, "  memory of the certain stages:")?;
        for m in &self.memory {
            writeln!(o, "    {:<54} {:>10}", m.stage, human_bytes(m.bytes))?;
        }
        writeln!(
            o,
            "    {:<54} {:>10}   (machine: {})",
            "total",
            human_bytes(self.certain_bytes()),
            human_bytes(self.budget_bytes)
        )?;
        writeln!(
            o,
            "  expected time on {} thread(s): candidate generation {}; search: at most {} (every worst-case candidate solved to the end; branch and bound needs far fewer)",
            self.threads,
            human_seconds(self.generation_s),
            human_seconds(self.worst_search_s)
        )?;
        match (self.too_big(), self.large()) {
            (Some(m), _) => writeln!(o, "  REFUSED: {m}")?,
            (None, Some(m)) => writeln!(
                o,
                "  LARGE: {m}; accept it with [limits] accept_large = true or --accept-large"
            )?,
            (None, None) => writeln!(o, "  size: ok")?,
        }
        Ok(())
    }
}

/// Load the task's hand and compute its [`Plan`] for `threads` workers.
pub fn plan_task(task: &Task, threads: usize) -> Result<Plan, SetupError> {
    let hand = load_task_hand(&task.file.hand)?;
    Ok(Plan::new(task, &hand, threads))
}
