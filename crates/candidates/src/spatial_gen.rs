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
//!    options. An option must have its distal direction within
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
use model::ik::{dls_seeds, dls_solutions, dls_tip_ik, DlsOptions, DlsOutcome};
use model::math::{DMat, Iso3, Vec3};
use model::{forward_kinematics, tip_position, Hand, HandData};
use parry3d_f64::bounding_volume::{Aabb, BoundingVolume};
use rayon::prelude::*;
use serde::Serialize;

/// Stage counts of one finger (summed over bases).
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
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
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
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
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct GenWork {
    /// Damped-least-squares IK runs (one per seed at B_r, one per later pose).
    pub ik_solves: u64,
    /// Interference checks of a configuration against the object
    /// ([`HandShapes::check`] calls: palm, per finger option and pose, whole hand).
    pub interference_checks: u64,
    /// Finger/finger shape-pair contact queries (parry) of the combination stage.
    pub pair_queries: u64,
}

impl GenWork {
    fn merge(&mut self, o: &GenWork) {
        self.ik_solves += o.ik_solves;
        self.interference_checks += o.interference_checks;
        self.pair_queries += o.pair_queries;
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

/// One finger's option: a contact point and an IK branch, held at every pose.
#[derive(Debug, Clone)]
struct FingerOpt {
    point: usize,
    branch: u8,
    /// Finger coordinates per pose.
    q: Vec<Vec<f64>>,
    /// Link contacts per pose.
    links: Vec<Vec<LinkContact>>,
    /// Shapes of the finger in the palm frame per pose: (shape index, X_PS, AABB in P).
    shapes: Vec<Vec<(usize, Iso3, Aabb)>>,
}

/// Per-base, per-thread scratch.
struct Scratch {
    data: HandData,
    jac: DMat,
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
}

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
    let hand = &s.hand;
    let nf = hand.fingers.len();
    let reach_sph: Vec<(usize, f64)> = (0..nf).map(|f| reach(hand, f)).collect();
    let reach_centre = {
        let mut d = HandData::new(hand);
        forward_kinematics(hand, &mut d, &hand.q_mid());
        reach_sph.iter().map(|&(j0, _)| d.p_PJ[j0]).collect()
    };
    let prep = Prep {
        finger_shapes: (0..nf).map(|f| subset(&s.shapes, Some(f))).collect(),
        palm_shapes: subset(&s.shapes, None),
        reach: reach_sph,
        reach_centre,
        last_joint: (0..nf)
            .map(|f| {
                *hand.fingers[f]
                    .joints
                    .iter()
                    .rfind(|&&j| hand.joints[j].is_moving())
                    .expect("a finger has a moving joint")
            })
            .collect(),
        seeds: (0..nf)
            .map(|f| dls_seeds(hand, f, s.gen.ik_seeds))
            .collect(),
        ik: DlsOptions {
            tol: s.gen.ik_tolerance,
            ..DlsOptions::default()
        },
        cos_approach: s.gen.approach_angle.cos(),
    };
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
                jac: DMat::zeros(3, hand.nq()),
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
    let mut work_done = GenWork::default();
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
    let built: Vec<Result<Candidate, (PruneRecord, usize)>> = survivors
        .par_iter()
        .map_init(
            || Scratch {
                data: HandData::new(hand),
                jac: DMat::zeros(3, hand.nq()),
                q: hand.q_mid(),
                finger_scratch: vec![],
                palm_scratch: CheckScratch::new(&prep.palm_shapes),
                full_scratch: CheckScratch::new(&s.shapes),
            },
            |sc, &(bi, k)| {
                let c = build_candidate(s, &per_base[bi], bi, k, sc);
                work.add(1);
                c
            },
        )
        .collect();
    let mut candidates = Vec::with_capacity(built.len());
    for b in built {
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
        if let Err(GeoPrune::PalmObject { .. }) = prep.palm_shapes.check(
            hand,
            &sc.data,
            x_wp,
            &s.object,
            x_wo,
            &none,
            &s.tol,
            &mut sc.palm_scratch,
        ) {
            out.palm_fail = true;
            reject(&mut out, None, None, None, "palm_object", pi);
            return out;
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
        for point in 0..s.points.len() {
            st.targets += 1;
            let tip0 = tip_target(s, &s.poses[0], point);
            let centre_w = geometry::tip_center(&tip0.p_W, &tip0.n_W, fi.tip_radius);
            let target = x_pw.transform_point(&centre_w.into()).coords;
            // Reach sphere about the first moving joint (fixed in P).
            sc.q.copy_from_slice(&q_mid);
            if (target - centre).norm() > r_max {
                st.out_of_reach += 1;
                reject(&mut out, Some(f), Some(point), None, "out_of_reach", 0);
                continue;
            }
            out.work.ik_solves += prep.seeds[f].len() as u64;
            let sols = dls_solutions(
                hand,
                &mut sc.data,
                f,
                &target,
                &mut sc.q,
                &prep.seeds[f],
                s.gen.ik_distinct,
                &prep.ik,
                &mut sc.jac,
            );
            if sols.is_empty() {
                st.no_ik += 1;
                reject(&mut out, Some(f), Some(point), None, "no_ik", 0);
                continue;
            }
            st.solutions += sols.len() as u64;
            'sol: for (branch, sol) in sols.into_iter().enumerate() {
                let b8 = branch.min(255) as u8;
                let mut o = FingerOpt {
                    point,
                    branch: b8,
                    q: Vec::with_capacity(np),
                    links: Vec::with_capacity(np),
                    shapes: Vec::with_capacity(np),
                };
                let mut prev = sol;
                for (pi, x_wo) in s.poses.iter().enumerate() {
                    let tip = tip_target(s, x_wo, point);
                    sc.q.copy_from_slice(&q_mid);
                    sc.q[range.clone()].copy_from_slice(&prev);
                    if pi > 0 {
                        out.work.ik_solves += 1;
                        let c = geometry::tip_center(&tip.p_W, &tip.n_W, fi.tip_radius);
                        let t = x_pw.transform_point(&c.into()).coords;
                        match dls_tip_ik(
                            hand,
                            &mut sc.data,
                            f,
                            &t,
                            &mut sc.q,
                            &prep.ik,
                            &mut sc.jac,
                        ) {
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
                    forward_kinematics(hand, &mut sc.data, &sc.q);
                    if pi == 0 {
                        // Approach: distal direction against the inward normal.
                        let dist =
                            tip_position(hand, &sc.data, f) - sc.data.p_PJ[prep.last_joint[f]];
                        let dw = x_wp.rotation * dist;
                        let c = -dw.dot(&tip.n_W) / dw.norm().max(1e-300);
                        if c < prep.cos_approach {
                            st.approach += 1;
                            reject(&mut out, Some(f), Some(point), Some(b8), "approach", 0);
                            continue 'sol;
                        }
                    }
                    let mut tips: Vec<Option<TipContact>> = vec![None; nf];
                    tips[f] = Some(tip);
                    out.work.interference_checks += 1;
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
                            reject(
                                &mut out,
                                Some(f),
                                Some(point),
                                Some(b8),
                                "later_finger_object",
                                pi,
                            );
                            continue 'sol;
                        }
                        Err(_) => {
                            st.finger_object += 1;
                            reject(&mut out, Some(f), Some(point), Some(b8), "finger_object", 0);
                            continue 'sol;
                        }
                    };
                    if pi > 0 && !same_contacts(&o.links[0], &s.poses[0], &links, x_wo, s) {
                        st.later_contact_set += 1;
                        reject(
                            &mut out,
                            Some(f),
                            Some(point),
                            Some(b8),
                            "later_contact_set",
                            pi,
                        );
                        continue 'sol;
                    }
                    // Finger shapes in P at this pose.
                    let sh: Vec<(usize, Iso3, Aabb)> = s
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
                    prev = sc.q[range.clone()].to_vec();
                    o.q.push(prev.clone());
                    o.links.push(links);
                    o.shapes.push(sh);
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
                    if out.options[f][idx[f]].point == out.options[g][idx[g]].point {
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
                let (sha, shb) = (&s.shapes.shapes[*ka].shape, &s.shapes.shapes[*kb].shape);
                if let Ok(Some(c)) = parry3d_f64::query::contact(xa, &**sha, xb, &**shb, 0.0) {
                    if c.dist < -s.tol.contact {
                        return Some(pi);
                    }
                }
            }
        }
    }
    None
}

/// Build candidate `k` of base `bi`, re-checking it with the whole hand at every pose.
fn build_candidate(
    s: &SpatialSetup,
    b: &BaseOut,
    bi: usize,
    k: usize,
    sc: &mut Scratch,
) -> Result<Candidate, (PruneRecord, usize)> {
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
        let tc: Vec<Option<TipContact>> = (0..nf)
            .map(|f| Some(tip_target(s, x_wo, tips[f])))
            .collect();
        let res = s.shapes.check(
            hand,
            &sc.data,
            &x_wp,
            &s.object,
            x_wo,
            &tc,
            &s.tol,
            &mut sc.full_scratch,
        );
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
                kind: ContactKind::Tip { point: tips[f] },
                p_L: x_wl.inverse_transform_point(&t.p_W.into()).coords,
                p_W: t.p_W,
                n_W: -t.n_W,
                p_O: s.points[tips[f]].p_O,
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
