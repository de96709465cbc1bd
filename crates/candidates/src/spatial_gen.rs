//! Spatial candidate generation (SPEC §4, §6): palm poses x per-finger
//! options x combinations, checked at every object pose of S_B.
//!
//! Stages (each counted in [`SpatialGenReport`]):
//! 1. **Palm** (per base): the palm group (palm and links on no finger,
//!    e.g. locked fingers) against the object at every pose, with
//!    [`HandShapes::check`] on the palm shapes only. A failing base is dropped.
//! 2. **Finger options** (per base, finger, contact point): a reach-sphere
//!    test, then damped-least-squares IK of the tip-ball centre
//!    (`p + r n`, n outward) from `generation.ik_seeds` seeds with joint
//!    limits; distinct solutions (`generation.ik_distinct`) are separate
//!    options. Before any IK, a target inside a cell of the finger's
//!    table of cells proved out of reach ([`model::reach::ReachCells`],
//!    built once per run from every palm pose's targets) is `no_ik` at
//!    once; otherwise, when the first seed fails, a branch and bound over
//!    the finger's joint-limit box ([`model::reach::TipReach`], a bounded
//!    effort) may prove that no configuration within the limits reaches
//!    the target; then the other seeds, which could not converge, are
//!    skipped (same `no_ik` outcome either way: no seed could converge;
//!    counted in [`GenWork::ik_culled`]). An option must have its distal direction within
//!    `generation.approach_angle` of the inward normal, and pass the
//!    finger's own interference check (the finger's shapes only: finger /
//!    object beyond the tip and link contacts) which also finds its link
//!    contacts. Then at every other pose, in order: IK again from the
//!    previous pose's solution (same branch), joint limits, the finger's
//!    check, and the same contact set (same links; each link contact's
//!    object point within `generation.link_contact_drift` of B_r's).
//!    `generation.max_options_per_finger` thins the options evenly.
//! 3. **Combinations**: one option per finger (tips on distinct points when
//!    `contacts.tips_distinct`); every pair of fingers is checked for
//!    finger/finger interference at every pose (the same parry test and
//!    tolerance as [`HandShapes::check`]).
//! 4. **Thinning**: `generation.max_candidates` keeps evenly spaced
//!    survivors in their deterministic order.
//! 5. **Full check**: every kept candidate is checked once more with the
//!    whole hand by [`HandShapes::check`] at every pose (it must agree with
//!    stages 1-3; disagreements are pruned and counted).
//!
//! Bases run in parallel (rayon); the output does not depend on the thread
//! count.

use crate::candidate::{
    Candidate, ContactKind, GenStats, GraspContact, PoseGrasp, PruneReason, PruneRecord,
};
use crate::progress::WorkCounter;
use crate::spatial_setup::SpatialSetup;
use geometry::interference::CheckScratch;
use geometry::{HandShapes, LinkContact, PruneReason as GeoPrune, TipContact};
use model::ik::{dls_seeds, dls_solutions_or_unreachable, dls_tip_ik, DlsOptions, DlsOutcome};
use model::kinematics::{
    forward_kinematics_finger, forward_kinematics_links, point_jacobian, with_ancestors,
};
use model::math::{DMat, Iso3, Vec3};
use model::reach::{CellBudget, CellProver, ReachCells, ReachWork, TipReach};
use model::{forward_kinematics, tip_position, Hand, HandData};
use parry3d_f64::bounding_volume::{Aabb, BoundingVolume};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use task::{ContactGeneration, GenerationSpec};

/// Stage counts of one finger (summed over bases).
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct FingerStage {
    /// The finger's name (from the hand description or URDF).
    pub finger: String,
    /// (base, contact point) pairs tried.
    pub targets: u64,
    /// Rejected by the reach sphere before IK.
    pub out_of_reach: u64,
    /// No IK solution inside the joint limits from any seed.
    pub no_ik: u64,
    /// Distinct IK solutions found at B_r.
    pub solutions: u64,
    /// Solutions rejected: distal direction too far from the inward normal.
    pub approach: u64,
    /// Rejected at B_r by the finger's interference check (finger / object).
    pub finger_object: u64,
    /// Rejected at a later pose: IK failed (unreachable within limits).
    pub later_unreachable: u64,
    /// Rejected at a later pose: finger / object interference.
    pub later_finger_object: u64,
    /// Rejected at a later pose: contact set changed.
    pub later_contact_set: u64,
    /// Dropped by `generation.max_options_per_finger`.
    pub thinned: u64,
    /// Options kept.
    pub kept: u64,
    /// Kept options with at least one link contact (enveloping fingers).
    pub with_link_contacts: u64,
    /// How the finger's tip contacts were generated: `"sweep"` (joint-space
    /// sweep); absent for IK.
    #[serde(skip_serializing_if = "is_ik", default)]
    pub generation: std::borrow::Cow<'static, str>,
    /// Sweep: grid cells scanned (one scan of the swept coordinate each).
    #[serde(skip_serializing_if = "is_zero", default)]
    pub sweep_cells: u64,
    /// Sweep: touching configurations found (tip ball on the surface,
    /// refined by bisection), before the approach and interference checks.
    #[serde(skip_serializing_if = "is_zero", default)]
    pub sweep_touching: u64,
}

#[allow(clippy::ptr_arg)] // serde's skip_serializing_if passes the field by reference
fn is_ik(s: &std::borrow::Cow<'static, str>) -> bool {
    s.is_empty()
}

fn is_zero(v: &u64) -> bool {
    *v == 0
}

impl FingerStage {
    fn merge(&mut self, o: &FingerStage) {
        self.targets += o.targets;
        self.out_of_reach += o.out_of_reach;
        self.no_ik += o.no_ik;
        self.solutions += o.solutions;
        self.approach += o.approach;
        self.finger_object += o.finger_object;
        self.later_unreachable += o.later_unreachable;
        self.later_finger_object += o.later_finger_object;
        self.later_contact_set += o.later_contact_set;
        self.thinned += o.thinned;
        self.kept += o.kept;
        self.with_link_contacts += o.with_link_contacts;
        self.sweep_cells += o.sweep_cells;
        self.sweep_touching += o.sweep_touching;
        if self.generation.is_empty() {
            self.generation.clone_from(&o.generation);
        }
    }
}

/// A per-finger (or palm) rejection of the spatial generator: which finger
/// at which palm pose could not use which contact point, and why. Recorded
/// only when asked for (`check`); `pruned.csv` lists them.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct FingerPruneRecord {
    /// Palm pose index.
    pub base_index: usize,
    /// Finger index; `None`: the palm group (the whole palm pose was dropped).
    pub finger: Option<usize>,
    /// Contact candidate; `None` for a palm rejection.
    pub point: Option<usize>,
    /// IK branch (the index of the distinct solution) when one was found.
    pub branch: Option<u8>,
    /// The stage that rejected it, named as the [`FingerStage`] counter:
    /// `palm_object`, `out_of_reach`, `no_ik`, `approach`, `finger_object`,
    /// `later_unreachable`, `later_finger_object`, `later_contact_set`,
    /// `thinned`.
    pub reason: &'static str,
    /// Object pose index where it failed (0 = B_r).
    pub pose: usize,
}

/// What each stage of the spatial generator kept (see the module docs).
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SpatialGenReport {
    /// Palm poses.
    pub bases: u64,
    /// Palm poses dropped by palm / object interference.
    pub bases_palm_object: u64,
    /// Contact candidates on the object.
    pub points: u64,
    /// Per finger.
    pub fingers: Vec<FingerStage>,
    /// Combinations formed (one option per finger, tips distinct).
    pub combinations: u64,
    /// Combinations rejected by finger / finger interference.
    pub finger_finger: u64,
    /// Combinations passing stages 1-3.
    pub survivors: u64,
    /// Dropped by `generation.max_candidates`.
    pub thinned: u64,
    /// Rejected by the final whole-hand check (should be 0).
    pub full_check_rejected: u64,
    /// Candidates produced.
    pub kept: u64,
}

/// Work done by the spatial generator (for benchmarks; not part of tables).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct GenWork {
    /// Damped-least-squares IK runs (one per seed at B_r, one per later pose).
    pub ik_solves: u64,
    /// Interference checks of a configuration against the object
    /// ([`HandShapes::check`] calls: palm, per finger option and pose, whole hand).
    pub interference_checks: u64,
    /// Finger/finger shape-pair contact queries (parry) of the combination stage.
    pub pair_queries: u64,
    /// Whole-hand checks (counted in `interference_checks`) that reused the
    /// per-finger and palm checks ([`HandShapes::check_reusing`]).
    pub reused_checks: u64,
    /// (Palm pose, finger, point) targets whose (remaining) IK seeds were
    /// skipped: they lie in a cell of the finger's [`ReachCells`], or,
    /// after the first seed failed, [`TipReach::unreachable`] proved that
    /// no configuration within the limits reaches them (they count as
    /// `no_ik`, as running the seeds would have found).
    pub ik_culled: u64,
    /// Boxes the reachability proofs evaluated (one path FK each), the
    /// cell table's included.
    pub reach_boxes: u64,
    /// Of `ik_culled`: targets in a cell of the finger's table of cells
    /// proved out of reach ([`ReachCells`]), answered before any IK run.
    pub ik_culled_by_cells: u64,
    /// Cells of the tables a proof was tried for.
    pub reach_cells: u64,
    /// Cells of the tables proved out of reach.
    pub reach_cells_proved: u64,
}

impl GenWork {
    fn merge(&mut self, o: &GenWork) {
        self.ik_solves += o.ik_solves;
        self.interference_checks += o.interference_checks;
        self.pair_queries += o.pair_queries;
        self.reused_checks += o.reused_checks;
        self.ik_culled += o.ik_culled;
        self.reach_boxes += o.reach_boxes;
        self.ik_culled_by_cells += o.ik_culled_by_cells;
        self.reach_cells += o.reach_cells;
        self.reach_cells_proved += o.reach_cells_proved;
    }
}

/// Output of [`generate_spatial`].
#[derive(Debug, Clone, Default)]
pub struct SpatialGenerated {
    /// Candidates in deterministic order (base, then options finger by finger).
    pub candidates: Vec<Candidate>,
    /// Counts in the common form (combinations as "considered").
    pub stats: GenStats,
    /// Stage counts.
    pub report: SpatialGenReport,
    /// Pruned combinations (only when asked for).
    pub pruned: Vec<PruneRecord>,
    /// Work counts.
    pub work: GenWork,
    /// Per-finger and palm rejections (only when asked for), by base.
    pub finger_pruned: Vec<FingerPruneRecord>,
}

/// One finger's option: a contact point and an IK branch (or a swept
/// touching configuration), held at every pose.
#[allow(non_snake_case)]
#[derive(Debug, Clone)]
struct FingerOpt {
    /// Contact candidate (IK) or sweep sample number (swept).
    point: usize,
    branch: u8,
    /// Found by the joint-space sweep (the tip point comes from the geometry).
    swept: bool,
    /// Tip contact (object point, outward normal; W) per pose.
    tip: Vec<TipContact>,
    /// Tip contact's object point in O per pose.
    p_O: Vec<Vec3>,
    /// Finger coordinates per pose.
    q: Vec<Vec<f64>>,
    /// Link contacts per pose.
    links: Vec<Vec<LinkContact>>,
    /// Shapes of the finger in the palm frame per pose: (shape index, X_PS, AABB in P).
    shapes: Vec<Vec<(usize, Iso3, Aabb)>>,
    /// Poses in P of the links of the finger's own check (`Prep::finger_links`) per pose,
    /// as that check saw them (see [`build_candidate`]).
    x_pl: Vec<Vec<Iso3>>,
}

impl FingerOpt {
    /// An option with no pose yet (room for `np` poses).
    fn new(point: usize, branch: u8, swept: bool, np: usize) -> Self {
        Self {
            point,
            branch,
            swept,
            tip: Vec::with_capacity(np),
            p_O: Vec::with_capacity(np),
            q: Vec::with_capacity(np),
            links: Vec::with_capacity(np),
            shapes: Vec::with_capacity(np),
            x_pl: Vec::with_capacity(np),
        }
    }
}

/// Per-base, per-thread scratch.
struct Scratch {
    data: HandData,
    q: Vec<f64>,
    finger_scratch: Vec<CheckScratch>,
    palm_scratch: CheckScratch,
    full_scratch: CheckScratch,
}

/// Shapes of one finger (or of the palm group when `finger` is `None`) only.
fn subset(shapes: &HandShapes, finger: Option<usize>) -> HandShapes {
    let mut out = shapes.clone();
    out.shapes = shapes
        .shapes
        .iter()
        .filter(|s| shapes.finger[s.link] == finger)
        .cloned()
        .collect();
    let mut start = 0;
    out.link_range = (0..shapes.link_range.len())
        .map(|l| {
            let n = out.shapes.iter().filter(|s| s.link == l).count();
            let r = start..start + n;
            start += n;
            r
        })
        .collect();
    out.finger_pairs.clear();
    out.warnings.clear();
    out
}

/// Upper bound of the distance from finger f's first moving joint to its tip point (m).
pub(crate) fn reach(hand: &Hand, f: usize) -> (usize, f64) {
    let mut d = HandData::new(hand);
    let q = hand.q_mid();
    forward_kinematics(hand, &mut d, &q);
    let fi = &hand.fingers[f];
    let moving: Vec<usize> = fi
        .joints
        .iter()
        .copied()
        .filter(|&j| hand.joints[j].is_moving())
        .collect();
    let mut r = 0.0;
    for w in moving.windows(2) {
        r += (d.p_PJ[w[1]] - d.p_PJ[w[0]]).norm();
    }
    let last = *moving.last().expect("a finger has a moving joint");
    r += (tip_position(hand, &d, f) - d.p_PJ[last]).norm();
    for &j in &moving {
        if hand.joints[j].kind == model::JointKind::Prismatic {
            if let Some((qi, c)) = hand.joints[j].coupling() {
                r += c.abs() * hand.q_lower[qi].abs().max(hand.q_upper[qi].abs());
            }
        }
    }
    (moving[0], r * (1.0 + 1e-9) + 1e-9)
}

/// Everything precomputed once per run.
struct Prep {
    finger_shapes: Vec<HandShapes>,
    palm_shapes: HandShapes,
    reach: Vec<(usize, f64)>,
    /// Centre of each finger's reach sphere in P (its first moving joint; fixed in P).
    reach_centre: Vec<Vec3>,
    last_joint: Vec<usize>,
    seeds: Vec<Vec<Vec<f64>>>,
    ik: DlsOptions,
    cos_approach: f64,
    /// Per finger: `Some` when its tip contacts come from the sweep.
    sweep: Vec<Option<SweepPlan>>,
    /// Per finger: the links whose poses its own check reads (its links and its tip link).
    finger_links: Vec<Vec<usize>>,
    /// Per finger: its `finger_links`, the child link of its last moving
    /// joint and their ancestors ([`with_ancestors`]): the links whose
    /// poses and joints [`add_pose`] reads, all its forward kinematics updates.
    option_links: Vec<Vec<usize>>,
    /// Palm-group links and their poses in P at `q_mid` (the palm check's configuration).
    palm_links: Vec<(usize, Iso3)>,
    /// The whole-hand check may reuse the per-finger and palm checks (see
    /// [`build_candidate`]): asked for by the caller, and
    /// [`HandShapes::finger_bodies_disjoint`] of the whole hand.
    reuse: bool,
    /// Per finger: its reachability bound (other fingers at `q_mid`, as in
    /// the IK at B_r), when the caller asks for the cull and the finger has
    /// one (see [`TipReach::new`]).
    tip_reach: Vec<Option<TipReach>>,
    /// Per finger with a bound and IK targets: its table of cells proved
    /// out of reach, built from every (palm pose, point) target inside its
    /// reach sphere (see [`reach_cells`]).
    cells: Vec<Option<ReachCells>>,
}

/// Most boxes one reachability proof may evaluate before the IK's other
/// seeds run anyway (a budget: the outcome does not depend on it).
const CULL_BOXES: u64 = 1000;
/// A proof gives up as soon as a box centre puts the tip this close to the
/// target (m): the target is then probably reachable (speed only).
const CULL_GIVE_UP: f64 = 3e-3;
/// How hard the cell tables try (speed only: a cell not proved leaves its
/// targets to the IK and the per-target proof).
const CELL_BUDGET: CellBudget = CellBudget {
    levels: 5,
    max_boxes: 3000,
    give_up: 0.0,
};

/// Generate the spatial candidates of `s` (see the module docs).
pub fn generate_spatial(s: &SpatialSetup, record_pruned: bool) -> SpatialGenerated {
    generate_spatial_with(s, record_pruned, &WorkCounter::default())
}

/// [`generate_spatial`], reporting progress to `work`: stage
/// "generation: palm poses x fingers" (one item per palm pose and finger,
/// plus one per palm pose for its combinations), then "generation:
/// whole-hand check" (one item per kept combination).
pub fn generate_spatial_with(
    s: &SpatialSetup,
    record_pruned: bool,
    work: &WorkCounter,
) -> SpatialGenerated {
    generate_spatial_impl(s, record_pruned, work, true, true)
}

/// [`generate_spatial`] with every IK seed run at B_r (no reachability
/// proof skips a target's remaining seeds) and every whole-hand check run
/// in full: the reference of both shortcuts (candidates, counts, pruned
/// records; only [`GenWork`] differs). For tests and benchmarks.
pub fn generate_spatial_reference(s: &SpatialSetup, record_pruned: bool) -> SpatialGenerated {
    generate_spatial_impl(s, record_pruned, &WorkCounter::default(), false, false)
}

fn generate_spatial_impl(
    s: &SpatialSetup,
    record_pruned: bool,
    work: &WorkCounter,
    reuse: bool,
    cull: bool,
) -> SpatialGenerated {
    let hand = &s.hand;
    let nf = hand.fingers.len();
    let reach_sph: Vec<(usize, f64)> = (0..nf).map(|f| reach(hand, f)).collect();
    let mut d_mid = HandData::new(hand);
    forward_kinematics(hand, &mut d_mid, &hand.q_mid());
    let reach_centre = reach_sph.iter().map(|&(j0, _)| d_mid.p_PJ[j0]).collect();
    let last_joint: Vec<usize> = (0..nf)
        .map(|f| {
            *hand.fingers[f]
                .joints
                .iter()
                .rfind(|&&j| hand.joints[j].is_moving())
                .expect("a finger has a moving joint")
        })
        .collect();
    let finger_links: Vec<Vec<usize>> = (0..nf)
        .map(|f| {
            let mut l: Vec<usize> = (0..hand.links.len())
                .filter(|&l| s.shapes.finger[l] == Some(f))
                .collect();
            l.push(hand.fingers[f].tip_link);
            l.sort_unstable();
            l.dedup();
            l
        })
        .collect();
    let palm_links: Vec<(usize, Iso3)> = (0..hand.links.len())
        .filter(|&l| s.shapes.finger[l].is_none())
        .map(|l| (l, d_mid.X_PL[l]))
        .collect();
    let option_links: Vec<Vec<usize>> = (0..nf)
        .map(|f| {
            let mut l = finger_links[f].clone();
            l.push(hand.joints[last_joint[f]].child);
            with_ancestors(hand, &l)
        })
        .collect();
    let prep = Prep {
        finger_shapes: (0..nf).map(|f| subset(&s.shapes, Some(f))).collect(),
        palm_shapes: subset(&s.shapes, None),
        reach: reach_sph,
        reach_centre,
        last_joint,
        seeds: (0..nf)
            .map(|f| dls_seeds(hand, f, s.gen.ik_seeds))
            .collect(),
        ik: DlsOptions {
            tol: s.gen.ik_tolerance,
            ..DlsOptions::default()
        },
        cos_approach: s.gen.approach_angle.cos(),
        sweep: (0..nf)
            .map(|f| {
                (finger_generation(hand, f, &s.gen) == ContactGeneration::Sweep)
                    .then(|| SweepPlan::new(hand, f, &s.gen))
            })
            .collect(),
        finger_links,
        option_links,
        palm_links,
        reuse: reuse && s.shapes.finger_bodies_disjoint(),
        tip_reach: (0..nf)
            .map(|f| {
                if cull {
                    TipReach::new(hand, f, &hand.q_mid())
                } else {
                    None
                }
            })
            .collect(),
        cells: Vec::new(),
    };
    let (cells, cell_work) = reach_cells(s, &prep);
    let prep = Prep { cells, ..prep };
    work.start(
        "generation: palm poses x fingers",
        (s.bases.len() * (nf + 1)) as u64,
    );
    let per_base: Vec<BaseOut> = s
        .bases
        .par_iter()
        .enumerate()
        .map_init(
            || Scratch {
                data: HandData::new(hand),
                q: hand.q_mid(),
                finger_scratch: prep.finger_shapes.iter().map(CheckScratch::new).collect(),
                palm_scratch: CheckScratch::new(&prep.palm_shapes),
                full_scratch: CheckScratch::new(&s.shapes),
            },
            |sc, (bi, x_wp)| {
                let b = generate_base(s, &prep, bi, x_wp, sc, record_pruned, work);
                // Items skipped by an early return (palm / object, a finger
                // without options) count as done.
                work.add(b.units_left);
                b
            },
        )
        .collect();
    // Merge, then thin, then build candidates with the final check.
    let np = s.poses.len();
    let mut report = SpatialGenReport {
        bases: s.bases.len() as u64,
        points: s.points.len() as u64,
        fingers: hand
            .fingers
            .iter()
            .map(|f| FingerStage {
                finger: f.name.clone(),
                ..FingerStage::default()
            })
            .collect(),
        ..Default::default()
    };
    let mut stats = GenStats {
        bases: s.bases.len(),
        pruned: vec![[0; PruneReason::COUNT]; np],
        ..Default::default()
    };
    let mut pruned = Vec::new();
    let mut work_done = cell_work;
    let mut survivors: Vec<(usize, usize)> = Vec::new(); // (base, index in base's list)
    for (bi, b) in per_base.iter().enumerate() {
        work_done.merge(&b.work);
        if b.palm_fail {
            report.bases_palm_object += 1;
        }
        for (f, st) in b.fingers.iter().enumerate() {
            report.fingers[f].merge(st);
        }
        report.combinations += b.combinations;
        report.finger_finger += b.ff_pruned.iter().sum::<u64>();
        stats.considered += b.combinations;
        for (i, &n) in b.ff_pruned.iter().enumerate() {
            stats.add(i, PruneReason::FingerFinger, n);
        }
        survivors.extend((0..b.combos.len()).map(|k| (bi, k)));
    }
    let mut per_base = per_base;
    let mut finger_pruned = Vec::new();
    for b in per_base.iter_mut() {
        pruned.append(&mut b.pruned);
        finger_pruned.append(&mut b.finger_pruned);
    }
    report.survivors = survivors.len() as u64;
    let max = s.gen.max_candidates;
    if max > 0 && survivors.len() > max {
        let n = survivors.len();
        survivors = (0..max).map(|i| survivors[i * n / max]).collect();
    }
    report.thinned = report.survivors - survivors.len() as u64;
    work.start("generation: whole-hand check", survivors.len() as u64);
    let built: Vec<(Built, u64)> = survivors
        .par_iter()
        .map_init(
            || Scratch {
                data: HandData::new(hand),
                q: hand.q_mid(),
                finger_scratch: vec![],
                palm_scratch: CheckScratch::new(&prep.palm_shapes),
                full_scratch: CheckScratch::new(&s.shapes),
            },
            |sc, &(bi, k)| {
                let mut reused = 0;
                let c = build_candidate(s, &prep, &per_base[bi], bi, k, sc, &mut reused);
                work.add(1);
                (c, reused)
            },
        )
        .collect();
    let mut candidates = Vec::with_capacity(built.len());
    for (b, reused) in built {
        work_done.reused_checks += reused;
        match b {
            Ok(c) => candidates.push(c),
            Err((rec, pose)) => {
                report.full_check_rejected += 1;
                stats.add(pose, rec.reason, 1);
                if record_pruned {
                    pruned.push(rec);
                }
            }
        }
    }
    report.kept = candidates.len() as u64;
    stats.kept = candidates.len() as u64;
    // One whole-hand check per pose of every built candidate (fewer for a
    // rejected one; they are counted in full).
    work_done.interference_checks += (survivors.len() * np) as u64;
    SpatialGenerated {
        candidates,
        stats,
        report,
        pruned,
        work: work_done,
        finger_pruned,
    }
}

/// What one base produced.
struct BaseOut {
    palm_fail: bool,
    /// The palm group's check passed (`Ok`) at every pose.
    palm_ok: bool,
    fingers: Vec<FingerStage>,
    options: Vec<Vec<FingerOpt>>,
    combinations: u64,
    /// Finger/finger prunes by the first pose where they collide.
    ff_pruned: Vec<u64>,
    /// Surviving combinations: option index per finger.
    combos: Vec<Vec<usize>>,
    pruned: Vec<PruneRecord>,
    /// Progress items of this base not reported yet (see [`generate_spatial_with`]).
    units_left: u64,
    /// Work counts.
    work: GenWork,
    finger_pruned: Vec<FingerPruneRecord>,
}

/// Contact candidate `point` at object pose `x_wo`: point and outward normal in W.
fn tip_target(s: &SpatialSetup, x_wo: &Iso3, point: usize) -> TipContact {
    let c = &s.points[point];
    TipContact {
        p_W: x_wo.transform_point(&c.p_O.into()).coords,
        n_W: x_wo.rotation * c.n_O,
    }
}

/// The IK target of a tip contact: the tip ball's centre in the palm frame
/// (`x_pw`: W to P; `radius`: the finger's tip radius, m).
fn palm_target(x_pw: &Iso3, tip: &TipContact, radius: f64) -> Vec3 {
    let c = geometry::tip_center(&tip.p_W, &tip.n_W, radius);
    x_pw.transform_point(&c.into()).coords
}

/// Per finger with a reachability bound and IK targets, its table of
/// cells proved out of reach ([`ReachCells`]): the cube about the reach
/// sphere, filled from the B_r targets of every palm pose and point inside
/// that sphere (the targets [`generate_base`] gives the IK), each level's
/// proofs in parallel. Deterministic (the table does not depend on the
/// thread count); the cells' work is returned as a [`GenWork`].
fn reach_cells(s: &SpatialSetup, prep: &Prep) -> (Vec<Option<ReachCells>>, GenWork) {
    let hand = &s.hand;
    let mut work = GenWork::default();
    let x_pws: Vec<Iso3> = s.bases.iter().map(|x| x.inverse()).collect();
    let cells = (0..hand.fingers.len())
        .map(|f| {
            let tr = prep.tip_reach[f].as_ref()?;
            if prep.sweep[f].is_some() || s.points.is_empty() {
                return None;
            }
            let (_, r_max) = prep.reach[f];
            let centre = prep.reach_centre[f];
            let radius = hand.fingers[f].tip_radius;
            let targets: Vec<Vec3> = x_pws
                .par_iter()
                .flat_map_iter(|x_pw| {
                    (0..s.points.len())
                        .map(|p| palm_target(x_pw, &tip_target(s, &s.poses[0], p), radius))
                        .filter(|t| (t - centre).norm() <= r_max)
                        .collect::<Vec<_>>()
                })
                .collect();
            let run = |keys: &[u64], prove: &CellProver| -> Vec<(bool, u64)> {
                keys.par_iter().map(|&k| prove(k)).collect()
            };
            let (c, w) =
                ReachCells::build(tr, &centre, r_max, prep.ik.tol, &targets, &CELL_BUDGET, run);
            work.reach_boxes += w.boxes;
            work.reach_cells += w.cells;
            work.reach_cells_proved += w.proved;
            Some(c)
        })
        .collect();
    (cells, work)
}

#[allow(clippy::too_many_arguments)]
fn generate_base(
    s: &SpatialSetup,
    prep: &Prep,
    bi: usize,
    x_wp: &Iso3,
    sc: &mut Scratch,
    record: bool,
    work: &WorkCounter,
) -> BaseOut {
    let hand = &s.hand;
    let nf = hand.fingers.len();
    let np = s.poses.len();
    let x_pw = x_wp.inverse();
    let mut out = BaseOut {
        palm_fail: false,
        palm_ok: true,
        fingers: vec![FingerStage::default(); nf],
        options: vec![Vec::new(); nf],
        combinations: 0,
        ff_pruned: vec![0; np],
        combos: Vec::new(),
        pruned: Vec::new(),
        units_left: nf as u64 + 1,
        work: GenWork::default(),
        finger_pruned: Vec::new(),
    };
    let reject = |out: &mut BaseOut,
                  finger: Option<usize>,
                  point: Option<usize>,
                  branch: Option<u8>,
                  reason: &'static str,
                  pose: usize| {
        if record {
            out.finger_pruned.push(FingerPruneRecord {
                base_index: bi,
                finger,
                point,
                branch,
                reason,
                pose,
            });
        }
    };
    // 1. Palm group against the object at every pose.
    let q_mid = hand.q_mid();
    forward_kinematics(hand, &mut sc.data, &q_mid);
    let none: Vec<Option<TipContact>> = vec![None; nf];
    for (pi, x_wo) in s.poses.iter().enumerate() {
        out.work.interference_checks += 1;
        match prep.palm_shapes.check(
            hand,
            &sc.data,
            x_wp,
            &s.object,
            x_wo,
            &none,
            &s.tol,
            &mut sc.palm_scratch,
        ) {
            Err(GeoPrune::PalmObject { .. }) => {
                out.palm_fail = true;
                reject(&mut out, None, None, None, "palm_object", pi);
                return out;
            }
            Err(_) => out.palm_ok = false,
            Ok(_) => {}
        }
    }
    // 2. Finger options.
    for f in 0..nf {
        let fi = &hand.fingers[f];
        let range = fi.q_range.clone();
        let (_, r_max) = prep.reach[f];
        let centre = prep.reach_centre[f];
        let mut stage = std::mem::take(&mut out.fingers[f]);
        let st = &mut stage;
        let mut opts: Vec<FingerOpt> = Vec::new();
        if let Some(plan) = &prep.sweep[f] {
            st.generation = "sweep".into();
            let mut rejected = Vec::new();
            opts = sweep_options(s, prep, plan, f, x_wp, sc, st, &mut out.work, &mut rejected);
            for (reason, sample, pose) in rejected {
                reject(&mut out, Some(f), Some(sample), None, reason, pose);
            }
        }
        let ik_points = if prep.sweep[f].is_some() {
            0
        } else {
            s.points.len()
        };
        for point in 0..ik_points {
            st.targets += 1;
            let target = palm_target(&x_pw, &tip_target(s, &s.poses[0], point), fi.tip_radius);
            // Reach sphere about the first moving joint (fixed in P).
            sc.q.copy_from_slice(&q_mid);
            if (target - centre).norm() > r_max {
                st.out_of_reach += 1;
                reject(&mut out, Some(f), Some(point), None, "out_of_reach", 0);
                continue;
            }
            // In a cell proved out of reach: no seed could converge.
            if prep.cells[f].as_ref().is_some_and(|c| c.contains(&target)) {
                out.work.ik_culled += 1;
                out.work.ik_culled_by_cells += 1;
                st.no_ik += 1;
                reject(&mut out, Some(f), Some(point), None, "no_ik", 0);
                continue;
            }
            let mut rw = ReachWork::default();
            let res = dls_solutions_or_unreachable(
                hand,
                &mut sc.data,
                f,
                &target,
                &mut sc.q,
                &prep.seeds[f],
                s.gen.ik_distinct,
                &prep.ik,
                || {
                    prep.tip_reach[f].as_ref().is_some_and(|tr| {
                        tr.unreachable(&target, prep.ik.tol, CULL_BOXES, CULL_GIVE_UP, &mut rw)
                    })
                },
            );
            out.work.ik_solves += res.runs as u64;
            out.work.ik_culled += res.proved_unreachable as u64;
            out.work.reach_boxes += rw.boxes;
            let sols = res.solutions;
            if sols.is_empty() {
                st.no_ik += 1;
                reject(&mut out, Some(f), Some(point), None, "no_ik", 0);
                continue;
            }
            st.solutions += sols.len() as u64;
            'sol: for (branch, sol) in sols.into_iter().enumerate() {
                let b8 = branch.min(255) as u8;
                let mut o = FingerOpt::new(point, b8, false, np);
                for (pi, x_wo) in s.poses.iter().enumerate() {
                    let tip = tip_target(s, x_wo, point);
                    sc.q.copy_from_slice(&q_mid);
                    // From the previous pose's solution (the same branch).
                    sc.q[range.clone()].copy_from_slice(o.q.last().unwrap_or(&sol));
                    if pi > 0 {
                        out.work.ik_solves += 1;
                        let t = palm_target(&x_pw, &tip, fi.tip_radius);
                        match dls_tip_ik(hand, &mut sc.data, f, &t, &mut sc.q, &prep.ik) {
                            DlsOutcome::Converged { .. } => {}
                            DlsOutcome::Failed { .. } => {
                                st.later_unreachable += 1;
                                reject(
                                    &mut out,
                                    Some(f),
                                    Some(point),
                                    Some(b8),
                                    "later_unreachable",
                                    pi,
                                );
                                continue 'sol;
                            }
                        }
                    }
                    let p_o = s.points[point].p_O;
                    let at = PoseRef { pi, x_wp, x_wo };
                    if let Err(stage) =
                        add_pose(s, prep, f, &at, tip, p_o, &mut o, sc, st, &mut out.work)
                    {
                        reject(&mut out, Some(f), Some(point), Some(b8), stage, pi);
                        continue 'sol;
                    }
                }
                opts.push(o);
            }
        }
        let max = s.gen.max_options_per_finger;
        if max > 0 && opts.len() > max {
            let n = opts.len();
            let keep_idx: Vec<usize> = (0..max).map(|i| i * n / max).collect();
            for (i, o) in opts.iter().enumerate() {
                if keep_idx.binary_search(&i).is_err() {
                    reject(
                        &mut out,
                        Some(f),
                        Some(o.point),
                        Some(o.branch),
                        "thinned",
                        0,
                    );
                }
            }
            let keep: Vec<FingerOpt> = keep_idx.iter().map(|&i| opts[i].clone()).collect();
            st.thinned += (n - max) as u64;
            opts = keep;
        }
        st.kept += opts.len() as u64;
        st.with_link_contacts += opts.iter().filter(|o| !o.links[0].is_empty()).count() as u64;
        out.fingers[f] = stage;
        out.options[f] = opts;
        work.add(1);
        out.units_left -= 1;
    }
    if out.options.iter().any(|o| o.is_empty()) {
        return out;
    }
    // 3. Pairwise finger/finger compatibility: first colliding pose or None.
    let mut pair: Vec<Vec<Vec<Option<usize>>>> = vec![Vec::new(); nf * nf];
    let mut pq = 0u64;
    for f in 0..nf {
        for g in f + 1..nf {
            let m: Vec<Vec<Option<usize>>> = out.options[f]
                .iter()
                .map(|a| {
                    out.options[g]
                        .iter()
                        .map(|b| first_collision(s, a, b, &mut pq))
                        .collect()
                })
                .collect();
            pair[f * nf + g] = m;
        }
    }
    out.work.pair_queries += pq;
    // Enumerate combinations (odometer over fingers).
    let sizes: Vec<usize> = out.options.iter().map(|o| o.len()).collect();
    let mut idx = vec![0usize; nf];
    'outer: loop {
        let tips_ok = !s.task.file.contacts.tips_distinct || {
            let mut ok = true;
            'a: for f in 0..nf {
                for g in f + 1..nf {
                    let (a, b) = (&out.options[f][idx[f]], &out.options[g][idx[g]]);
                    if !a.swept && !b.swept && a.point == b.point {
                        ok = false;
                        break 'a;
                    }
                }
            }
            ok
        };
        if tips_ok {
            out.combinations += 1;
            let mut fail: Option<(usize, usize, usize)> = None;
            for f in 0..nf {
                for g in f + 1..nf {
                    if let Some(p) = pair[f * nf + g][idx[f]][idx[g]] {
                        if fail.is_none_or(|(fp, _, _)| p < fp) {
                            fail = Some((p, f, g));
                        }
                    }
                }
            }
            match fail {
                None => out.combos.push(idx.clone()),
                Some((p, f, g)) => {
                    out.ff_pruned[p] += 1;
                    if record {
                        out.pruned.push(PruneRecord {
                            base_index: bi,
                            tips: (0..nf).map(|k| out.options[k][idx[k]].point).collect(),
                            branches: (0..nf).map(|k| out.options[k][idx[k]].branch).collect(),
                            reason: PruneReason::FingerFinger,
                            pose: p,
                            detail: format!("{} / {}", hand.fingers[f].name, hand.fingers[g].name),
                        });
                    }
                }
            }
        }
        for k in (0..nf).rev() {
            idx[k] += 1;
            if idx[k] < sizes[k] {
                continue 'outer;
            }
            idx[k] = 0;
        }
        break;
    }
    work.add(1);
    out.units_left -= 1;
    out
}

/// Finger shapes in P at one pose: (shape index, X_PS, AABB in P).
type FingerShapesP = Vec<(usize, Iso3, Aabb)>;

/// Object pose `pi` (`x_wo`) of S_B with the palm at `x_wp`.
struct PoseRef<'a> {
    pi: usize,
    x_wp: &'a Iso3,
    x_wo: &'a Iso3,
}

/// Pose `at.pi` of finger option `o`, at the configuration `sc.q`, with
/// tip contact `tip` (object point `p_o` in O): the FK of the links the
/// checks read (`Prep::option_links`, bit for bit a full FK's), then the
/// option's checks ([`option_checks`]); when they pass, the pose's
/// coordinates, link contacts, shapes and link poses are appended to `o`.
/// Counts a rejection in `st` and names its stage.
#[allow(clippy::too_many_arguments)]
fn add_pose(
    s: &SpatialSetup,
    prep: &Prep,
    f: usize,
    at: &PoseRef,
    tip: TipContact,
    p_o: Vec3,
    o: &mut FingerOpt,
    sc: &mut Scratch,
    st: &mut FingerStage,
    work: &mut GenWork,
) -> Result<(), &'static str> {
    forward_kinematics_links(&s.hand, &mut sc.data, &sc.q, &prep.option_links[f]);
    let (links, sh) = option_checks(s, prep, f, at, &tip, o.links.first(), sc, st, work)?;
    o.q.push(sc.q[s.hand.fingers[f].q_range.clone()].to_vec());
    o.links.push(links);
    o.shapes.push(sh);
    o.x_pl.push(
        prep.finger_links[f]
            .iter()
            .map(|&l| sc.data.X_PL[l])
            .collect(),
    );
    o.tip.push(tip);
    o.p_O.push(p_o);
    Ok(())
}

/// The checks of a finger option at object pose `at.pi`, its
/// configuration in `sc.data` (FK of `Prep::option_links` done), tip contact `tip`: at B_r the
/// approach angle (distal direction against the inward normal), then the
/// finger's interference check (its shapes only), then at later poses the
/// same link contacts as at B_r (`first`). Counts a rejection in `st` and
/// names its stage; on success the link contacts and the finger's shapes in P.
#[allow(clippy::too_many_arguments)]
fn option_checks(
    s: &SpatialSetup,
    prep: &Prep,
    f: usize,
    at: &PoseRef,
    tip: &TipContact,
    first: Option<&Vec<LinkContact>>,
    sc: &mut Scratch,
    st: &mut FingerStage,
    work: &mut GenWork,
) -> Result<(Vec<LinkContact>, FingerShapesP), &'static str> {
    let hand = &s.hand;
    let (pi, x_wp, x_wo) = (at.pi, at.x_wp, at.x_wo);
    if pi == 0 {
        let dist = tip_position(hand, &sc.data, f) - sc.data.p_PJ[prep.last_joint[f]];
        let dw = x_wp.rotation * dist;
        let c = -dw.dot(&tip.n_W) / dw.norm().max(1e-300);
        if c < prep.cos_approach {
            st.approach += 1;
            return Err("approach");
        }
    }
    let mut tips: Vec<Option<TipContact>> = vec![None; hand.fingers.len()];
    tips[f] = Some(*tip);
    work.interference_checks += 1;
    let res = prep.finger_shapes[f].check(
        hand,
        &sc.data,
        x_wp,
        &s.object,
        x_wo,
        &tips,
        &s.tol,
        &mut sc.finger_scratch[f],
    );
    let links: Vec<LinkContact> = match res {
        Ok(l) => l.to_vec(),
        Err(_) if pi > 0 => {
            st.later_finger_object += 1;
            return Err("later_finger_object");
        }
        Err(_) => {
            st.finger_object += 1;
            return Err("finger_object");
        }
    };
    if let (true, Some(l0)) = (pi > 0, first) {
        if !same_contacts(l0, &s.poses[0], &links, x_wo, s) {
            st.later_contact_set += 1;
            return Err("later_contact_set");
        }
    }
    let sh: FingerShapesP = s
        .shapes
        .shapes
        .iter()
        .enumerate()
        .filter(|(_, ls)| s.shapes.finger[ls.link] == Some(f))
        .map(|(k, ls)| {
            let x = sc.data.X_PL[ls.link] * ls.X_LS;
            (k, x, ls.local_aabb.transform_by(&x))
        })
        .collect();
    Ok((links, sh))
}

/// Same link-contact set: same links, object points within the drift tolerance.
fn same_contacts(
    a: &[LinkContact],
    x_wo_a: &Iso3,
    b: &[LinkContact],
    x_wo_b: &Iso3,
    s: &SpatialSetup,
) -> bool {
    a.len() == b.len()
        && a.iter().zip(b).all(|(ca, cb)| {
            ca.link == cb.link && {
                let pa = x_wo_a.inverse_transform_point(&ca.p_W.into());
                let pb = x_wo_b.inverse_transform_point(&cb.p_W.into());
                (pa - pb).norm() <= s.gen.link_contact_drift
            }
        })
}

/// First pose at which options `a` and `b` (of two fingers) interpenetrate
/// deeper than the contact tolerance (the test of `HandShapes::check`).
fn first_collision(
    s: &SpatialSetup,
    a: &FingerOpt,
    b: &FingerOpt,
    queries: &mut u64,
) -> Option<usize> {
    for (pi, (sa, sb)) in a.shapes.iter().zip(&b.shapes).enumerate() {
        for (ka, xa, ba) in sa {
            for (kb, xb, bb) in sb {
                if !ba.intersects(bb) {
                    continue;
                }
                *queries += 1;
                if let Ok(Some(c)) = s.shapes.shape_contact(*ka, xa, *kb, xb, 0.0) {
                    if c.dist < -s.tol.contact {
                        return Some(pi);
                    }
                }
            }
        }
    }
    None
}

/// A built candidate, or why the whole-hand check rejected it (and at which pose).
type Built = Result<Candidate, (PruneRecord, usize)>;

/// Bitwise equality of two poses.
fn same_bits(a: &Iso3, b: &Iso3) -> bool {
    let (qa, qb) = (a.rotation.coords, b.rotation.coords);
    let (ta, tb) = (a.translation.vector, b.translation.vector);
    qa.iter()
        .zip(qb.iter())
        .all(|(x, y)| x.to_bits() == y.to_bits())
        && ta
            .iter()
            .zip(tb.iter())
            .all(|(x, y)| x.to_bits() == y.to_bits())
}

/// Build candidate `k` of base `bi`, re-checking it with the whole hand at every pose.
///
/// With `prep.reuse` and the base's palm check `Ok` at every pose, a pose
/// whose finger-link poses are bit for bit those each finger's own check saw
/// (`FingerOpt::x_pl`) and whose palm-link poses are those of the palm check
/// (`Prep::palm_links`) is checked by
/// [`HandShapes::check_reusing`]: the finger/object, tip-ball and
/// palm/object steps would redo those checks' computations exactly, so
/// only the joint limits and finger/finger step run; the outcome is the
/// full check's. Any other pose gets the full check. `reused` counts the
/// reusing checks.
fn build_candidate(
    s: &SpatialSetup,
    prep: &Prep,
    b: &BaseOut,
    bi: usize,
    k: usize,
    sc: &mut Scratch,
    reused: &mut u64,
) -> Built {
    let hand = &s.hand;
    let nf = hand.fingers.len();
    let x_wp = s.bases[bi];
    let combo = &b.combos[k];
    let opts: Vec<&FingerOpt> = (0..nf).map(|f| &b.options[f][combo[f]]).collect();
    let tips: Vec<usize> = opts.iter().map(|o| o.point).collect();
    let branches: Vec<u8> = opts.iter().map(|o| o.branch).collect();
    let mut poses = Vec::with_capacity(s.poses.len());
    for (pi, x_wo) in s.poses.iter().enumerate() {
        let mut q = hand.q_mid();
        for f in 0..nf {
            q[hand.fingers[f].q_range.clone()].copy_from_slice(&opts[f].q[pi]);
        }
        forward_kinematics(hand, &mut sc.data, &q);
        let tc: Vec<Option<TipContact>> = (0..nf).map(|f| Some(opts[f].tip[pi])).collect();
        let reusable = prep.reuse
            && b.palm_ok
            && prep
                .palm_links
                .iter()
                .all(|(l, x)| same_bits(&sc.data.X_PL[*l], x))
            && (0..nf).all(|f| {
                let x = &opts[f].x_pl[pi];
                x.len() == prep.finger_links[f].len()
                    && prep.finger_links[f]
                        .iter()
                        .zip(x)
                        .all(|(&l, x)| same_bits(&sc.data.X_PL[l], x))
            });
        let res = if reusable {
            *reused += 1;
            let known: Vec<&[LinkContact]> =
                (0..nf).map(|f| opts[f].links[pi].as_slice()).collect();
            s.shapes.check_reusing(
                hand,
                &sc.data,
                &x_wp,
                x_wo,
                &known,
                &s.tol,
                &mut sc.full_scratch,
            )
        } else {
            s.shapes.check(
                hand,
                &sc.data,
                &x_wp,
                &s.object,
                x_wo,
                &tc,
                &s.tol,
                &mut sc.full_scratch,
            )
        };
        let fail = |reason: PruneReason, detail: String| {
            (
                PruneRecord {
                    base_index: bi,
                    tips: tips.clone(),
                    branches: branches.clone(),
                    reason,
                    pose: pi,
                    detail,
                },
                pi,
            )
        };
        let links = match res {
            Ok(l) => l.to_vec(),
            Err(e) => {
                let r = match e {
                    GeoPrune::JointLimit { .. } => PruneReason::JointLimit,
                    GeoPrune::FingerObject { .. } => PruneReason::FingerObject,
                    GeoPrune::FingerFinger { .. } => PruneReason::FingerFinger,
                    GeoPrune::PalmObject { .. } => PruneReason::PalmObject,
                };
                return Err(fail(r, format!("whole-hand check: {e:?}")));
            }
        };
        let expect: usize = opts.iter().map(|o| o.links[pi].len()).sum();
        if links.len() != expect {
            return Err(fail(
                PruneReason::ContactSetChanged,
                "whole-hand check found other link contacts".into(),
            ));
        }
        let mut contacts = Vec::new();
        for f in 0..nf {
            let t = tc[f].expect("tip");
            let fi = &hand.fingers[f];
            let x_wl = x_wp * sc.data.X_PL[fi.tip_link];
            contacts.push(GraspContact {
                finger: f,
                link: fi.tip_link,
                kind: if opts[f].swept {
                    ContactKind::SweptTip { sample: tips[f] }
                } else {
                    ContactKind::Tip { point: tips[f] }
                },
                p_L: x_wl.inverse_transform_point(&t.p_W.into()).coords,
                p_W: t.p_W,
                n_W: -t.n_W,
                p_O: opts[f].p_O[pi],
            });
            for lc in links.iter().filter(|l| l.finger == f) {
                contacts.push(GraspContact {
                    finger: f,
                    link: lc.link,
                    kind: ContactKind::Surface,
                    p_L: lc.p_L,
                    p_W: lc.p_W,
                    n_W: -lc.n_W,
                    p_O: x_wo.inverse_transform_point(&lc.p_W.into()).coords,
                });
            }
        }
        poses.push(PoseGrasp {
            q,
            contacts,
            X_WO: *x_wo,
        });
    }
    Ok(Candidate {
        base_index: bi,
        X_WP: x_wp,
        tips,
        branches,
        poses,
    })
}

/// Number of independent directions in which finger `f`'s tip point can
/// move (the rank of its 3 x n position Jacobian, largest over the
/// mid-range configuration and 15 Halton points inside the limits;
/// singular values below 1e-9 of the largest count as zero). A planar
/// chain gives 2, a dexterous finger 3.
pub fn tip_mobility(hand: &Hand, f: usize) -> usize {
    let fi = &hand.fingers[f];
    let mut d = HandData::new(hand);
    let mut jac = DMat::zeros(3, hand.nq());
    let mut q = hand.q_mid();
    let mut best = 0;
    for seed in dls_seeds(hand, f, 16) {
        q[fi.q_range.clone()].copy_from_slice(&seed);
        forward_kinematics(hand, &mut d, &q);
        point_jacobian(hand, &d, fi.tip_link, &fi.p_LT, &mut jac);
        let jf = jac.columns(fi.q_range.start, fi.q_range.len()).into_owned();
        let sv = jf.singular_values();
        let max = sv.iter().copied().fold(0.0, f64::max);
        let rank = sv.iter().filter(|&&v| v > 1e-9 * max && max > 0.0).count();
        best = best.max(rank);
    }
    best
}

/// How finger `f`'s tip contacts are generated under `gen`
/// (`generation.fingers` by name, else `generation.mode`), with `auto`
/// resolved: sweep when [`tip_mobility`] < 3 and the finger has a tip ball
/// (radius > 0; the sweep touches with the ball), IK otherwise. Never
/// returns `Auto`.
pub fn finger_generation(hand: &Hand, f: usize, gen: &GenerationSpec) -> ContactGeneration {
    let m = gen
        .fingers
        .get(&hand.fingers[f].name)
        .copied()
        .unwrap_or(gen.mode);
    match m {
        ContactGeneration::Auto
            if hand.fingers[f].tip_radius > 0.0 && tip_mobility(hand, f) < 3 =>
        {
            ContactGeneration::Sweep
        }
        ContactGeneration::Auto => ContactGeneration::Ik,
        m => m,
    }
}

/// The joint-space sweep of one finger: which coordinate is swept, the
/// grid of the others, the samples of the swept one.
#[derive(Debug, Clone)]
struct SweepPlan {
    /// Index in q of the swept coordinate.
    swept: usize,
    /// Its limits (rad or m).
    lo: f64,
    hi: f64,
    /// Its samples, `lo` to `hi` inclusive.
    samples: Vec<f64>,
    /// The other coordinates of the finger: (index in q, grid values).
    grid: Vec<(usize, Vec<f64>)>,
    /// Number of grid cells (product of the grid sizes).
    cells: usize,
}

impl SweepPlan {
    /// The plan of finger `f`: the swept coordinate is the one moving the
    /// tip point fastest at mid-range (the largest column of the tip
    /// Jacobian: the proximal flexion of a finger, its closing motion);
    /// every other coordinate takes `gen.sweep_steps` values at the centres
    /// of equal slices of its range; the swept one `gen.sweep_samples`
    /// values from its lower to its upper limit. Infinite limits are
    /// taken as [-pi, pi]. Mimic joints are not coordinates: they follow
    /// their masters through the kinematics.
    fn new(hand: &Hand, f: usize, gen: &GenerationSpec) -> Self {
        let fi = &hand.fingers[f];
        let mut d = HandData::new(hand);
        let q = hand.q_mid();
        forward_kinematics(hand, &mut d, &q);
        let mut jac = DMat::zeros(3, hand.nq());
        point_jacobian(hand, &d, fi.tip_link, &fi.p_LT, &mut jac);
        let limits = |i: usize| {
            let lo = if hand.q_lower[i].is_finite() {
                hand.q_lower[i]
            } else {
                -std::f64::consts::PI
            };
            let hi = if hand.q_upper[i].is_finite() {
                hand.q_upper[i]
            } else {
                std::f64::consts::PI
            };
            (lo, hi)
        };
        let mut swept = fi.q_range.start;
        let mut best = -1.0;
        for i in fi.q_range.clone() {
            let n = jac.column(i).norm();
            if n > best * (1.0 + 1e-9) {
                best = n;
                swept = i;
            }
        }
        let (lo, hi) = limits(swept);
        let m = gen.sweep_samples.max(2);
        let samples = (0..m)
            .map(|j| lo + (hi - lo) * j as f64 / (m - 1) as f64)
            .collect();
        let k = gen.sweep_steps.max(1);
        let grid: Vec<(usize, Vec<f64>)> = fi
            .q_range
            .clone()
            .filter(|&i| i != swept)
            .map(|i| {
                let (a, b) = limits(i);
                (
                    i,
                    (0..k)
                        .map(|j| a + (b - a) * (j as f64 + 0.5) / k as f64)
                        .collect(),
                )
            })
            .collect();
        let cells = grid.iter().map(|(_, v)| v.len()).product();
        SweepPlan {
            swept,
            lo,
            hi,
            samples,
            grid,
            cells,
        }
    }

    /// Set the grid coordinates of cell `cell` (mixed radix, the finger's
    /// first gridded coordinate slowest) in `q`.
    fn set_cell(&self, cell: usize, q: &mut [f64]) {
        let mut c = cell;
        for (i, vals) in self.grid.iter().rev() {
            q[*i] = vals[c % vals.len()];
            c /= vals.len();
        }
    }
}

/// Distance beyond which the sweep does not need the exact gap (m): the
/// sign is all that matters there.
const SWEEP_FAR: f64 = 0.01;

/// Tip-ball gap of finger `f` at hand coordinates `q` (m): signed distance
/// of its tip-ball centre to the object surface minus the radius (negative:
/// the ball penetrates), with the surface query when the centre is within
/// [`SWEEP_FAR`] of the ball's touching distance. `x_op` is X_OP (palm in
/// the object frame). Only the finger's chain is updated in `data`.
fn tip_gap(
    s: &SpatialSetup,
    f: usize,
    x_op: &Iso3,
    q: &[f64],
    data: &mut HandData,
) -> (f64, Option<geometry::SurfaceDistance>) {
    let hand = &s.hand;
    let r = hand.fingers[f].tip_radius;
    forward_kinematics_finger(hand, data, q, f);
    let c_o = x_op
        .transform_point(&tip_position(hand, data, f).into())
        .coords;
    match s.object.signed_distance(&c_o, r + SWEEP_FAR) {
        Some(d) => (d.distance - r, Some(d)),
        None => (SWEEP_FAR, None),
    }
}

/// Bisection of the gap along coordinate `k` of `q` between `a` (gap `ga`)
/// and `b` (gap of the other sign) to |gap| <= `tol`; `q[k]` holds the
/// root on success. At most 80 halvings; `None` when the gap jumps (a
/// discontinuity of the surface query) instead of crossing zero.
#[allow(clippy::too_many_arguments)]
fn bisect_gap(
    s: &SpatialSetup,
    f: usize,
    x_op: &Iso3,
    q: &mut [f64],
    k: usize,
    mut a: f64,
    ga: f64,
    mut b: f64,
    tol: f64,
    data: &mut HandData,
) -> Option<geometry::SurfaceDistance> {
    let pos = ga > 0.0;
    for _ in 0..80 {
        let m = 0.5 * (a + b);
        q[k] = m;
        let (g, d) = tip_gap(s, f, x_op, q, data);
        if g.abs() <= tol {
            return d;
        }
        if (g > 0.0) == pos {
            a = m;
        } else {
            b = m;
        }
        if (b - a).abs() <= 1e-15 * (1.0 + a.abs()) {
            break;
        }
    }
    None
}

/// Root of the gap along the swept coordinate nearest `start` (within two
/// sample spacings, searched outward in quarter spacings alternately up
/// and down), with the grid coordinates of `q` held: how a closing finger
/// follows the object from one pose to the next.
fn track_gap(
    s: &SpatialSetup,
    f: usize,
    plan: &SweepPlan,
    x_op: &Iso3,
    q: &mut [f64],
    tol: f64,
    data: &mut HandData,
) -> Option<geometry::SurfaceDistance> {
    let k = plan.swept;
    let start = q[k];
    let (g0, d0) = tip_gap(s, f, x_op, q, data);
    if g0.abs() <= tol {
        return d0;
    }
    let h = (plan.hi - plan.lo) / (plan.samples.len() - 1) as f64 / 4.0;
    let mut last = [(start, g0); 2];
    for step in 1..=8 {
        for (side, dir) in [1.0, -1.0].into_iter().enumerate() {
            let x = (start + dir * step as f64 * h).clamp(plan.lo, plan.hi);
            let (xa, ga) = last[side];
            if x == xa {
                continue;
            }
            q[k] = x;
            let (g, _) = tip_gap(s, f, x_op, q, data);
            if (g > 0.0) != (ga > 0.0) {
                return bisect_gap(s, f, x_op, q, k, xa, ga, x, tol, data);
            }
            last[side] = (x, g);
        }
    }
    q[k] = start;
    None
}

/// Finger `f`'s options at palm pose `x_wp` by the joint-space sweep: for
/// every grid cell, the swept coordinate scanned over its samples; every
/// sign change of the tip-ball gap refined by bisection to a touching
/// configuration (|gap| <= `generation.ik_tolerance`), whose contact point
/// and outward normal come from the surface query. Each must pass the
/// approach test and the finger's interference check at B_r; then at every
/// later pose the swept coordinate follows the object ([`track_gap`]), the
/// contact's object point may move by at most `generation.link_contact_drift`
/// (it slides/rolls with the closing motion), and the finger's check and
/// contact set must hold as for IK options. Rejections go to `rejected`
/// as (stage, sample, pose).
#[allow(clippy::too_many_arguments)]
fn sweep_options(
    s: &SpatialSetup,
    prep: &Prep,
    plan: &SweepPlan,
    f: usize,
    x_wp: &Iso3,
    sc: &mut Scratch,
    st: &mut FingerStage,
    work: &mut GenWork,
    rejected: &mut Vec<(&'static str, usize, usize)>,
) -> Vec<FingerOpt> {
    let hand = &s.hand;
    let np = s.poses.len();
    let tol = s.gen.ik_tolerance;
    let x_ops: Vec<Iso3> = s.poses.iter().map(|x_wo| x_wo.inv_mul(x_wp)).collect();
    let q_mid = hand.q_mid();
    let mut opts = Vec::new();
    let mut sample = 0usize;
    let mut roots: Vec<(Vec<f64>, geometry::SurfaceDistance)> = Vec::new();
    for cell in 0..plan.cells {
        st.sweep_cells += 1;
        sc.q.copy_from_slice(&q_mid);
        plan.set_cell(cell, &mut sc.q);
        roots.clear();
        let mut prev: Option<(f64, f64)> = None;
        for &x in &plan.samples {
            sc.q[plan.swept] = x;
            let (g, _) = tip_gap(s, f, &x_ops[0], &sc.q, &mut sc.data);
            if let Some((xa, ga)) = prev {
                if (ga > 0.0) != (g > 0.0) {
                    let mut q = sc.q.clone();
                    if let Some(d) = bisect_gap(
                        s,
                        f,
                        &x_ops[0],
                        &mut q,
                        plan.swept,
                        xa,
                        ga,
                        x,
                        tol,
                        &mut sc.data,
                    ) {
                        roots.push((q, d));
                    }
                }
            }
            prev = Some((x, g));
        }
        'root: for (q0, d0) in roots.drain(..) {
            st.sweep_touching += 1;
            let this = sample;
            sample += 1;
            let mut o = FingerOpt::new(this, 0, true, np);
            sc.q.copy_from_slice(&q0);
            let mut d = d0;
            for (pi, x_wo) in s.poses.iter().enumerate() {
                if pi > 0 {
                    match track_gap(s, f, plan, &x_ops[pi], &mut sc.q, tol, &mut sc.data) {
                        Some(dd) => d = dd,
                        None => {
                            st.later_unreachable += 1;
                            rejected.push(("later_unreachable", this, pi));
                            continue 'root;
                        }
                    }
                    if (d.p_O - o.p_O[0]).norm() > s.gen.link_contact_drift {
                        st.later_contact_set += 1;
                        rejected.push(("later_contact_set", this, pi));
                        continue 'root;
                    }
                }
                let tip = TipContact {
                    p_W: x_wo.transform_point(&d.p_O.into()).coords,
                    n_W: x_wo.rotation * d.n_O,
                };
                let at = PoseRef { pi, x_wp, x_wo };
                if let Err(stage) = add_pose(s, prep, f, &at, tip, d.p_O, &mut o, sc, st, work) {
                    rejected.push((stage, this, pi));
                    continue 'root;
                }
            }
            opts.push(o);
        }
    }
    opts
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spatial_setup::spatial_setup;
    use std::path::PathBuf;

    const L1: f64 = 0.05;
    const L2: f64 = 0.04;
    const R: f64 = 0.008;
    /// The box's face toward the finger: y = FACE (box on y > FACE).
    const FACE: f64 = 0.06;

    /// A planar 2R finger (joints about z at the palm origin and at (L1,0,0),
    /// tip ball of radius R at (L2,0,0) on link 2) and a box, written to a
    /// fresh directory; returns the task path.
    fn planar_sweep_task(tag: &str, extra: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("gs_sweep_{tag}_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let inertial = r#"<inertial><mass value="0.02"/><inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial>"#;
        let urdf = format!(
            r#"<?xml version="1.0"?>
<robot name="planar2">
  <link name="palm">{inertial}<collision><origin xyz="0 -0.05 0"/><geometry><box size="0.02 0.02 0.02"/></geometry></collision></link>
  <link name="l1">{inertial}</link>
  <link name="l2">{inertial}</link>
  <joint name="j1" type="revolute"><parent link="palm"/><child link="l1"/><origin xyz="0 0 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="2" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="{L1} 0 0"/><axis xyz="0 0 1"/><limit lower="0" upper="1.5" effort="1" velocity="1"/></joint>
</robot>"#
        );
        std::fs::write(dir.join("planar2.urdf"), urdf).unwrap();
        std::fs::write(
            dir.join("planar2.toml"),
            format!("palm = \"palm\"\n[[finger]]\nname = \"f\"\ntip_link = \"l2\"\ntip_point = [{L2}, 0.0, 0.0]\ntip_radius = {R}\n"),
        )
        .unwrap();
        // Box x in [-0.1, 0.1], y in [FACE, FACE + 0.1], z in [-0.05, 0.05].
        let (x0, x1, y0, y1, z0, z1) = (-0.1, 0.1, FACE, FACE + 0.1, -0.05, 0.05);
        let v = [
            [x0, y0, z0],
            [x1, y0, z0],
            [x1, y1, z0],
            [x0, y1, z0],
            [x0, y0, z1],
            [x1, y0, z1],
            [x1, y1, z1],
            [x0, y1, z1],
        ];
        let quads = [
            [0, 3, 2, 1],
            [4, 5, 6, 7],
            [0, 1, 5, 4],
            [2, 3, 7, 6],
            [1, 2, 6, 5],
            [0, 4, 7, 3],
        ];
        let mut stl = String::from("solid box\n");
        for q in quads {
            for t in [[q[0], q[1], q[2]], [q[0], q[2], q[3]]] {
                stl.push_str("facet normal 0 0 0\nouter loop\n");
                for k in t {
                    stl.push_str(&format!("vertex {} {} {}\n", v[k][0], v[k][1], v[k][2]));
                }
                stl.push_str("endloop\nendfacet\n");
            }
        }
        stl.push_str("endsolid box\n");
        std::fs::write(dir.join("box.stl"), stl).unwrap();
        let task = format!(
            r#"name = "planar_sweep"
mode = "spatial"
[hand]
urdf = "planar2.urdf"
description = "planar2.toml"
[object]
mesh = "box.stl"
mass = 0.1
[contacts]
rule = "surface"
count = 10
seed = 1
mu = 0.5
[link_contacts]
rule = "geometric"
tolerance = 0.001
[base]
kind = "list"
poses = [[0.0, 0.0, 0.0, 0.0, 0.0, 0.0]]
[poses]
kind = "translations"
y = [0.0, 0.001]
[ras]
kind = "linear_box"
half = [0.1, 0.1, 0.1]
[refs.gravitational]
kind = "cone"
magnitude = 0.981
half_angle = 0.5
count = 3
[generation]
approach_angle = 3.141592653589793
ik_tolerance = 1e-10
sweep_steps = 3
{extra}
"#
        );
        let p = dir.join("task.toml");
        std::fs::write(&p, task).unwrap();
        p
    }

    /// Closed form: joint-1 angles in [-1, 2] where the tip-ball centre of the
    /// 2R finger with joint 2 at `t2` reaches height `c`:
    /// L1 sin t1 + L2 sin(t1 + t2) = R_ sin(t1 + phi) = c.
    fn analytic_roots(t2: f64, c: f64) -> Vec<f64> {
        let (a, b) = (L1 + L2 * t2.cos(), L2 * t2.sin());
        let (rr, phi) = ((a * a + b * b).sqrt(), b.atan2(a));
        let s = (c / rr).asin();
        let mut v: Vec<f64> = [s - phi, std::f64::consts::PI - s - phi]
            .into_iter()
            .filter(|t| (-1.0..=2.0).contains(t))
            .collect();
        v.sort_by(f64::total_cmp);
        v
    }

    #[test]
    fn planar_finger_is_swept_and_its_touching_configurations_are_the_closed_form_ones() {
        let path = planar_sweep_task("auto", "");
        let t = task::Task::from_file(&path).unwrap();
        let s = spatial_setup(&t).unwrap();
        assert_eq!(
            tip_mobility(&s.hand, 0),
            2,
            "a planar chain has 2 tip directions"
        );
        assert_eq!(
            finger_generation(&s.hand, 0, &s.gen),
            ContactGeneration::Sweep
        );
        let g = generate_spatial(&s, false);
        // Expected, independently: per grid value of joint 2 (centres of 3
        // equal slices of [0, 1.5]), the closed-form roots at B_r (face at
        // FACE) that are also roots at the +1 mm pose.
        let mut expect = Vec::new();
        for k in 0..3 {
            let t2 = 1.5 * (k as f64 + 0.5) / 3.0;
            let r0 = analytic_roots(t2, FACE - R);
            let r1 = analytic_roots(t2, FACE + 0.001 - R);
            assert_eq!(r0.len(), r1.len());
            for (a, b) in r0.into_iter().zip(r1) {
                expect.push((t2, a, b));
            }
        }
        assert_eq!(expect.len(), 4, "the set-up has 1 + 1 + 2 roots");
        assert_eq!(g.candidates.len(), expect.len(), "{:?}", g.report);
        let st = &g.report.fingers[0];
        assert_eq!(st.generation, "sweep");
        assert_eq!(st.sweep_cells, 3);
        assert_eq!(st.sweep_touching, 4);
        for (c, (t2, a, b)) in g.candidates.iter().zip(&expect) {
            for (pose, want, face) in [(0, *a, FACE), (1, *b, FACE + 0.001)] {
                let p = &c.poses[pose];
                assert!(
                    (p.q[1] - t2).abs() < 1e-12,
                    "joint 2 held on its grid value"
                );
                assert!(
                    (p.q[0] - want).abs() < 1e-6,
                    "pose {pose}: joint 1 {} vs closed form {want}",
                    p.q[0]
                );
                let tip = &p.contacts[0];
                assert!(matches!(tip.kind, ContactKind::SweptTip { .. }));
                // Contact on the face, below the ball centre; force into the box (+y).
                let cx = L1 * want.cos() + L2 * (want + t2).cos();
                assert!((tip.p_W - Vec3::new(cx, face, 0.0)).norm() < 1e-6);
                assert!((tip.n_W - Vec3::y()).norm() < 1e-9);
                assert!((tip.p_O - Vec3::new(cx, FACE, 0.0)).norm() < 1e-6);
            }
        }
        // Forcing IK on the same finger: a 2-DOF chain reaches the sampled
        // points' ball centres only by accident.
        let path = planar_sweep_task("ik", "mode = \"ik\"");
        let s = spatial_setup(&task::Task::from_file(&path).unwrap()).unwrap();
        assert_eq!(finger_generation(&s.hand, 0, &s.gen), ContactGeneration::Ik);
        let g = generate_spatial(&s, false);
        assert_eq!(g.report.fingers[0].generation, "");
        assert_eq!(g.report.fingers[0].sweep_cells, 0);
    }

    #[test]
    fn sweep_is_deterministic_and_unknown_finger_names_are_refused() {
        let path = planar_sweep_task("det", "sweep_samples = 17");
        let s = spatial_setup(&task::Task::from_file(&path).unwrap()).unwrap();
        let a = generate_spatial(&s, true);
        let b = generate_spatial(&s, true);
        assert_eq!(a.candidates, b.candidates);
        assert_eq!(a.report, b.report);
        let path = planar_sweep_task("bad", "fingers = { thumb = \"sweep\" }");
        let e = spatial_setup(&task::Task::from_file(&path).unwrap()).unwrap_err();
        let m = e.to_string();
        assert!(
            m.contains("generation.fingers.thumb") && m.contains("no finger named"),
            "{m}"
        );
    }
}
