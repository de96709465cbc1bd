//! Planar candidate generation (SPEC §4-§5): base grid x tip assignment x
//! IK branch, checked at every object pose with the R1 link rules.
//!
//! Check order, which decides the "first failing reason" of a pruned
//! candidate: poses in task order (B_r first); within a pose, palm/object,
//! then finger by finger unreachable, joint limit, finger/object, contact set
//! changed (vs. B_r), then finger/finger.

use crate::candidate::{
    Candidate, ContactKind, GenStats, GraspContact, PoseGrasp, PruneReason, PruneRecord,
};
use geometry::planar::{
    classify_link, polygon_intersects_rect, segments_cross, LinkClass, LinkRole, PlanarRules, V2,
};
use geometry::{PlanarCandidate, PlanarOutline};
use model::ik::{IkOutcome, Planar2R};
use model::kinematics::forward_kinematics_finger;
use model::math::{Iso3, Rot3, Vec3};
use model::{forward_kinematics, GeometryDesc, Hand, HandData};
use rayon::prelude::*;

/// A planar pose (x, y, theta) in W (m, m, rad).
pub type Pose2 = [f64; 3];

/// The 3D isometry of a planar pose.
pub fn iso_of(p: &Pose2) -> Iso3 {
    Iso3::from_parts(
        nalgebra::Translation3::new(p[0], p[1], 0.0),
        Rot3::from_axis_angle(&Vec3::z_axis(), p[2]),
    )
}

/// Everything the planar generator needs.
#[allow(non_snake_case)]
#[derive(Debug, Clone)]
pub struct PlanarProblem {
    /// Object outline in the object frame (CCW).
    pub outline: PlanarOutline,
    /// Contact candidates on the outline (object frame, inward normals).
    pub points: Vec<PlanarCandidate>,
    /// Centre used for vertex-contact normals (object frame): the centroid.
    pub centre_O: V2,
    /// Candidate palm poses in W.
    pub bases: Vec<Pose2>,
    /// Object poses in W, S_B in order.
    pub poses: Vec<Pose2>,
    /// R1 rules.
    pub rules: PlanarRules,
    /// Tips may not share a candidate point.
    pub tips_distinct: bool,
}

/// Why a hand cannot be used by the planar generator.
#[derive(Debug, Clone, thiserror::Error)]
#[error("{0}")]
pub struct PlanarHandError(pub String);

/// Per-hand data the generator precomputes.
struct HandGeo {
    ik: Vec<Planar2R>,
    /// Per link, collision segments in the link frame.
    segs: Vec<Vec<(Vec3, Vec3)>>,
    /// Palm-group rectangles: (link, centre in link frame, angle in link frame, half extents).
    rects: Vec<(usize, Vec3, f64, V2)>,
    /// Per finger: every link of the finger is its tip link or an ancestor
    /// of it, so the finger's FK ([`forward_kinematics_finger`]) gives
    /// every pose the checks read, bit for bit as a full FK.
    on_tip_path: Vec<bool>,
}

fn hand_geo(hand: &Hand) -> Result<HandGeo, PlanarHandError> {
    if !hand.is_planar() {
        return Err(PlanarHandError(format!(
            "hand '{}' is not planar (every moving joint axis must be parallel to the palm z axis)",
            hand.name
        )));
    }
    let ik = (0..hand.fingers.len())
        .map(|f| Planar2R::new(hand, f).map_err(|e| PlanarHandError(e.0)))
        .collect::<Result<Vec<_>, _>>()?;
    let mut segs = vec![Vec::new(); hand.links.len()];
    let mut rects = Vec::new();
    for (i, l) in hand.links.iter().enumerate() {
        for c in &l.collisions {
            match &c.geometry {
                GeometryDesc::Capsule { length, .. } | GeometryDesc::Cylinder { length, .. } => {
                    let a = c.X_LG.transform_point(&nalgebra::Point3::new(0.0, 0.0, -length / 2.0));
                    let b = c.X_LG.transform_point(&nalgebra::Point3::new(0.0, 0.0, length / 2.0));
                    segs[i].push((a.coords, b.coords));
                }
                GeometryDesc::Box { size } if l.finger.is_none() => {
                    let (_, _, yaw) = c.X_LG.rotation.euler_angles();
                    rects.push((i, c.X_LG.translation.vector, yaw, V2::new(size.x / 2.0, size.y / 2.0)));
                }
                other => {
                    return Err(PlanarHandError(format!(
                        "link '{}': planar mode needs segment links (capsule or cylinder) and box palms, got {other:?}",
                        l.name
                    )))
                }
            }
        }
    }
    let on_tip_path = hand
        .fingers
        .iter()
        .map(|f| {
            let mut path = vec![f.tip_link];
            let mut k = f.tip_link;
            while let Some(p) = hand.links[k].parent {
                path.push(p);
                k = p;
            }
            f.links.iter().all(|l| path.contains(l))
        })
        .collect();
    Ok(HandGeo {
        ik,
        segs,
        rects,
        on_tip_path,
    })
}

/// One finger's option (tip point x branch) over the poses. Its buffers
/// are refilled in place for every base ([`finger_option`]), so a worker
/// allocates them once.
#[derive(Debug, Clone, Default)]
struct FingerOption {
    tip: usize,
    branch: u8,
    /// First failure (its detail is built only for a record, [`OptFail::failure`]).
    fail: Option<OptFail>,
    /// Finger coordinates of every pose whose IK succeeded (up to and
    /// including the failing pose when the failure is not IK).
    q: Vec<[f64; 2]>,
    /// Vertex contacts (link, vertex, normal in W, the link's pose `X_WL`)
    /// of every pose until the failing pose (exclusive): pose i's are
    /// `vertex[vstart[i]..vstart[i + 1]]`.
    vertex: Vec<(usize, usize, V2, Iso3)>,
    /// The tip link's pose `X_WL` at every pose whose link checks ran.
    tip_pose: Vec<Iso3>,
    vstart: Vec<usize>,
    /// Link segments in W with their link, of every pose up to and
    /// including the failing pose when the failure is not IK: pose i's are
    /// `segs[sstart[i]..sstart[i + 1]]`.
    segs: Vec<(V2, V2, usize)>,
    sstart: Vec<usize>,
}

impl FingerOption {
    /// Empties the buffers for a new (tip, branch).
    fn reset(&mut self, tip: usize, branch: u8) {
        self.tip = tip;
        self.branch = branch;
        self.fail = None;
        self.q.clear();
        self.vertex.clear();
        self.tip_pose.clear();
        self.vstart.clear();
        self.vstart.push(0);
        self.segs.clear();
        self.sstart.clear();
        self.sstart.push(0);
    }

    /// Link segments at pose `i`, if computed.
    fn segs_at(&self, i: usize) -> Option<&[(V2, V2, usize)]> {
        (i + 1 < self.sstart.len()).then(|| &self.segs[self.sstart[i]..self.sstart[i + 1]])
    }

    /// Vertex contacts at pose `i`, if computed.
    fn vertex_at(&self, i: usize) -> Option<&[(usize, usize, V2, Iso3)]> {
        (i + 1 < self.vstart.len()).then(|| &self.vertex[self.vstart[i]..self.vstart[i + 1]])
    }
}

/// A failing check of a finger option: where, and what for the detail.
#[derive(Debug, Clone, Copy)]
struct OptFail {
    pose: usize,
    /// Order within the pose.
    order: u8,
    reason: PruneReason,
    /// Finger/object: the first interfering link and its depth (m).
    object: Option<(usize, f64)>,
}

impl OptFail {
    /// The failure of finger `f`'s option, with its detail and links.
    fn failure(&self, hand: &Hand, f: usize) -> Failure {
        let finger = &hand.fingers[f];
        let (detail, links) = match (self.reason, self.object) {
            (_, Some((l, depth))) => (
                format!("{} (depth {:.2e} m)", hand.links[l].name, depth),
                vec![l],
            ),
            (PruneReason::ContactSetChanged, None) => (finger.name.clone(), finger.links.clone()),
            _ => (finger.name.clone(), vec![]),
        };
        (self.pose, self.order, self.reason, detail, links)
    }
}

/// A failing check: (pose, order within the pose, reason, detail, links).
type Failure = (usize, u8, PruneReason, String, Vec<usize>);

fn v2(v: &Vec3) -> V2 {
    V2::new(v.x, v.y)
}

/// Output of [`generate`].
#[derive(Debug, Clone, Default)]
pub struct Generated {
    /// Surviving candidates, in deterministic order (base, then tips, then branches).
    pub candidates: Vec<Candidate>,
    /// Counts.
    pub stats: GenStats,
    /// Every pruned candidate (only when asked for).
    pub pruned: Vec<PruneRecord>,
}

/// Generate the planar candidates of `p` for `hand` (SPEC §4-§5). Bases are
/// processed in parallel (rayon); the result does not depend on the thread
/// count. `record_pruned` keeps a record of every pruned candidate.
pub fn generate(
    hand: &Hand,
    p: &PlanarProblem,
    record_pruned: bool,
) -> Result<Generated, PlanarHandError> {
    let geo = hand_geo(hand)?;
    if hand.fingers.is_empty() {
        return Err(PlanarHandError("hand has no fingers".into()));
    }
    let per_base: Vec<Generated> = p
        .bases
        .par_iter()
        .enumerate()
        .map_init(
            || BaseWork {
                data: HandData::new(hand),
                options: Vec::new(),
            },
            |work, (bi, base)| generate_base(hand, &geo, p, bi, base, work, record_pruned),
        )
        .collect();
    let mut out = Generated::default();
    out.stats.pruned = vec![[0; PruneReason::COUNT]; p.poses.len()];
    for g in per_base {
        out.stats.merge(&g.stats);
        out.candidates.extend(g.candidates);
        out.pruned.extend(g.pruned);
    }
    Ok(out)
}

/// A worker's scratch for [`generate_base`]: the FK data and the finger
/// options' buffers, reused from base to base.
struct BaseWork {
    data: HandData,
    /// Per finger, the option buffers (the first `n` are the base's options).
    options: Vec<Vec<FingerOption>>,
}

/// Object geometry in W at every pose.
struct PoseGeo {
    x_wo: Vec<Iso3>,
    verts: Vec<Vec<V2>>,
    centre: Vec<V2>,
}

fn pose_geo(p: &PlanarProblem) -> PoseGeo {
    let x_wo: Vec<Iso3> = p.poses.iter().map(iso_of).collect();
    let verts = x_wo
        .iter()
        .map(|x| {
            p.outline
                .vertices
                .iter()
                .map(|v| {
                    v2(&x
                        .transform_point(&nalgebra::Point3::new(v.x, v.y, 0.0))
                        .coords)
                })
                .collect()
        })
        .collect();
    let centre = x_wo
        .iter()
        .map(|x| {
            v2(&x
                .transform_point(&nalgebra::Point3::new(p.centre_O.x, p.centre_O.y, 0.0))
                .coords)
        })
        .collect();
    PoseGeo {
        x_wo,
        verts,
        centre,
    }
}

/// First pose where a palm-group box intersects the object: (pose, link).
fn palm_failure(
    hand: &Hand,
    geo: &HandGeo,
    p: &PlanarProblem,
    x_wp: &Iso3,
    pg: &PoseGeo,
) -> Option<(usize, usize)> {
    for (i, vi) in pg.verts.iter().enumerate() {
        for (link, c, ang, half) in &geo.rects {
            // Palm-group links do not move with q.
            let x = x_wp * data_link_pose_static(hand, *link);
            let cw = x.transform_point(&(*c).into()).coords;
            let (_, _, yaw) = x.rotation.euler_angles();
            if polygon_intersects_rect(vi, v2(&cw), yaw + ang, *half, p.rules.touch_tol) {
                return Some((i, *link));
            }
        }
    }
    None
}

/// The option of finger `f` with tip point `ci` and branch `br` over every
/// pose, into `o`; `false` when branch 1 coincides with branch 0
/// (stretched finger).
#[allow(clippy::too_many_arguments)]
fn finger_option(
    hand: &Hand,
    geo: &HandGeo,
    p: &PlanarProblem,
    x_wp: &Iso3,
    pg: &PoseGeo,
    f: usize,
    ci: usize,
    br: u8,
    data: &mut HandData,
    q: &mut [f64],
    o: &mut FingerOption,
) -> bool {
    let finger = &hand.fingers[f];
    let np = p.poses.len();
    let x_pw = x_wp.inverse();
    let cand = &p.points[ci];
    o.reset(ci, br);
    let fail_at = |pose, order, reason, object| {
        Some(OptFail {
            pose,
            order,
            reason,
            object,
        })
    };
    for i in 0..np {
        let pw = pg.x_wo[i]
            .transform_point(&nalgebra::Point3::new(cand.p_O.x, cand.p_O.y, 0.0))
            .coords;
        let nw = pg.x_wo[i].rotation * Vec3::new(cand.n_O.x, cand.n_O.y, 0.0);
        let target = x_pw
            .transform_point(&(pw - finger.tip_radius * nw).into())
            .coords;
        let sol = match geo.ik[f].solve(&target, br as usize) {
            IkOutcome::Solved(s) => s,
            IkOutcome::Unreachable => {
                o.fail = fail_at(i, 1, PruneReason::Unreachable, None);
                break;
            }
            IkOutcome::JointLimit(_) => {
                o.fail = fail_at(i, 2, PruneReason::JointLimit, None);
                break;
            }
        };
        if i == 0 && br == 1 {
            if let IkOutcome::Solved(s0) = geo.ik[f].solve(&target, 0) {
                if (s0[0] - sol[0]).abs() < 1e-12 && (s0[1] - sol[1]).abs() < 1e-12 {
                    return false;
                }
            }
        }
        let q0 = geo.ik[f].q0;
        q[q0] = sol[0];
        q[q0 + 1] = sol[1];
        if geo.on_tip_path[f] {
            forward_kinematics_finger(hand, data, q, f);
        } else {
            forward_kinematics(hand, data, q);
        }
        o.q.push(sol);
        let v0 = o.vertex.len();
        let mut fail: Option<(usize, f64)> = None;
        let x_tip = x_wp * data.X_PL[finger.tip_link];
        o.tip_pose.push(x_tip);
        for &l in &finger.links {
            let x = if l == finger.tip_link {
                x_tip
            } else {
                x_wp * data.X_PL[l]
            };
            for (a, b) in &geo.segs[l] {
                let aw = v2(&x.transform_point(&(*a).into()).coords);
                let bw = v2(&x.transform_point(&(*b).into()).coords);
                o.segs.push((aw, bw, l));
                let role = if l == finger.tip_link {
                    LinkRole::Tip
                } else {
                    LinkRole::Proximal
                };
                match classify_link(aw, bw, &pg.verts[i], pg.centre[i], role, &p.rules) {
                    LinkClass::Free => {}
                    LinkClass::VertexContact { vertex, normal, .. } => {
                        if !o.vertex[v0..].iter().any(|(ll, ..)| *ll == l) {
                            o.vertex.push((l, vertex, normal, x));
                        }
                    }
                    LinkClass::Interference { depth } => {
                        if fail.is_none() {
                            fail = Some((l, depth));
                        }
                    }
                }
            }
        }
        o.sstart.push(o.segs.len());
        if let Some(lf) = fail {
            o.vertex.truncate(v0);
            o.fail = fail_at(i, 3, PruneReason::FingerObject, Some(lf));
            break;
        }
        if i > 0 {
            let (first, cur) = (&o.vertex[..o.vstart[1]], &o.vertex[v0..]);
            let same = cur.len() == first.len()
                && cur.iter().zip(first).all(|(a, b)| a.0 == b.0 && a.1 == b.1);
            if !same {
                o.vertex.truncate(v0);
                o.fail = fail_at(i, 4, PruneReason::ContactSetChanged, None);
                break;
            }
        }
        o.vstart.push(o.vertex.len());
    }
    true
}

/// Where the first failure of a combination comes from (no allocation:
/// [`FailAt::failure`] builds the detail when a record is wanted).
#[derive(Debug, Clone, Copy)]
enum FailSrc {
    /// A palm-group link intersects the object.
    Palm(usize),
    /// The option of finger `f` (its own `fail`).
    Finger(usize),
    /// Link segments of two fingers cross: (link of the first, link of the second).
    Cross(usize, usize),
}

/// The first failure of a combination: (pose, order within the pose, reason) and its source.
#[derive(Debug, Clone, Copy)]
struct FailAt {
    pose: usize,
    order: u8,
    reason: PruneReason,
    src: FailSrc,
}

impl FailAt {
    /// The full failure (detail and offending links), exactly as recorded.
    fn failure(&self, hand: &Hand, combo: &[&FingerOption]) -> Failure {
        match self.src {
            FailSrc::Palm(l) => (
                self.pose,
                self.order,
                self.reason,
                hand.links[l].name.clone(),
                vec![l],
            ),
            FailSrc::Finger(f) => combo[f].fail.expect("failing option").failure(hand, f),
            FailSrc::Cross(a, b) => (
                self.pose,
                self.order,
                self.reason,
                format!("{} x {}", hand.links[a].name, hand.links[b].name),
                vec![a, b],
            ),
        }
    }
}

/// The earliest (pose, order) of the palm's failure and the options' own
/// (ties: the palm, then the lower finger), without finger/finger checks.
fn own_failure(palm: &Option<(usize, usize)>, combo: &[&FingerOption]) -> Option<FailAt> {
    let mut first: Option<FailAt> = palm.map(|(i, l)| FailAt {
        pose: i,
        order: 0,
        reason: PruneReason::PalmObject,
        src: FailSrc::Palm(l),
    });
    for (f, o) in combo.iter().enumerate() {
        if let Some(fl) = &o.fail {
            if first
                .as_ref()
                .is_none_or(|b| (fl.pose, fl.order) < (b.pose, b.order))
            {
                first = Some(FailAt {
                    pose: fl.pose,
                    order: fl.order,
                    reason: fl.reason,
                    src: FailSrc::Finger(f),
                });
            }
        }
    }
    first
}

/// The first failure of a combination of finger options: its
/// [`own_failure`], or the first finger/finger crossing at an earlier pose.
/// (A crossing at the failing pose itself cannot come first: its order, 5,
/// is above every other check's, 0-4, so those poses are not tested.)
fn combo_failure(
    np: usize,
    palm: &Option<(usize, usize)>,
    combo: &[&FingerOption],
) -> Option<FailAt> {
    let nf = combo.len();
    let first = own_failure(palm, combo);
    let limit = first.as_ref().map_or(np, |f| f.pose);
    for i in 0..limit {
        for a in 0..nf {
            for b in a + 1..nf {
                let (Some(sa), Some(sb)) = (combo[a].segs_at(i), combo[b].segs_at(i)) else {
                    continue;
                };
                for s in sa {
                    for t in sb {
                        if segments_cross(s.0, s.1, t.0, t.1) {
                            return Some(FailAt {
                                pose: i,
                                order: 5,
                                reason: PruneReason::FingerFinger,
                                src: FailSrc::Cross(s.2, t.2),
                            });
                        }
                    }
                }
            }
        }
    }
    first
}

/// The last finger's options sorted by their failure at pose 0, for
/// counting the combinations they end without forming them: bucket
/// `order` (1-4) holds the options whose first failure is at pose 0 with
/// that order, bucket 0 the others (`late`, by index).
struct EarlyCounts {
    /// Options per bucket.
    total: [u64; 5],
    /// Options per bucket and tip point.
    by_tip: Vec<[u64; 5]>,
    /// The reason of each failing bucket.
    reason: [PruneReason; 5],
    /// Indices of the bucket-0 options, in order.
    late: Vec<usize>,
}

impl EarlyCounts {
    fn of(opts: &[FingerOption], n_points: usize) -> Self {
        let mut e = EarlyCounts {
            total: [0; 5],
            by_tip: vec![[0; 5]; n_points],
            reason: [PruneReason::Unreachable; 5],
            late: Vec::new(),
        };
        for (k, o) in opts.iter().enumerate() {
            let b = match o.fail {
                Some(f) if f.pose == 0 => {
                    e.reason[f.order as usize] = f.reason;
                    f.order as usize
                }
                _ => {
                    e.late.push(k);
                    0
                }
            };
            e.total[b] += 1;
            e.by_tip[o.tip][b] += 1;
        }
        e
    }
}

/// Whether the tips of `combo` are pairwise distinct.
fn tips_distinct(combo: &[&FingerOption]) -> bool {
    combo
        .iter()
        .enumerate()
        .all(|(a, o)| combo[a + 1..].iter().all(|p| p.tip != o.tip))
}

#[allow(clippy::too_many_arguments)]
fn generate_base(
    hand: &Hand,
    geo: &HandGeo,
    p: &PlanarProblem,
    bi: usize,
    base: &Pose2,
    work: &mut BaseWork,
    record: bool,
) -> Generated {
    let x_wp = iso_of(base);
    let np = p.poses.len();
    let pg = pose_geo(p);
    let palm = palm_failure(hand, geo, p, &x_wp, &pg);
    let nf = hand.fingers.len();
    let mut q = hand.q_mid();
    let BaseWork { data, options } = work;
    options.resize_with(nf, Vec::new);
    let mut counts = Vec::with_capacity(nf);
    for (f, opts) in options.iter_mut().enumerate() {
        let mut n = 0;
        for ci in 0..p.points.len() {
            for br in 0..2u8 {
                if opts.len() == n {
                    opts.push(FingerOption::default());
                }
                if finger_option(
                    hand,
                    geo,
                    p,
                    &x_wp,
                    &pg,
                    f,
                    ci,
                    br,
                    data,
                    &mut q,
                    &mut opts[n],
                ) {
                    n += 1;
                }
            }
        }
        counts.push(n);
    }
    let options: Vec<&[FingerOption]> =
        options.iter().zip(&counts).map(|(o, &n)| &o[..n]).collect();
    let mut out = Generated::default();
    out.stats.bases = 1;
    out.stats.pruned = vec![[0; PruneReason::COUNT]; np];
    if options.iter().any(|o| o.is_empty()) {
        return out;
    }
    // The combinations in order (the last finger fastest). Without records,
    // a combination whose first failure is at pose 0 is only counted:
    // there, no finger/finger check runs ([`combo_failure`]) and its failure
    // is the earlier (ties: the outer fingers') of the outer fingers' own
    // failure and the last finger option's ([`own_failure`]), so it is
    // counted per bucket of [`EarlyCounts`], less the options whose tip an
    // outer finger takes (not considered with `tips_distinct`). Kept
    // candidates come only from the options formed, in the same order.
    let last = nf - 1;
    let early = (!record).then(|| EarlyCounts::of(options[last], p.points.len()));
    let all: Vec<usize> = (0..options[last].len()).collect();
    let mut idx = vec![0usize; last];
    let mut combo: Vec<&FingerOption> = Vec::with_capacity(nf);
    loop {
        combo.clear();
        combo.extend((0..last).map(|f| &options[f][idx[f]]));
        let mut inner: &[usize] = &all;
        if let Some(e) = &early {
            if !p.tips_distinct || tips_distinct(&combo) {
                let mut cnt = e.total;
                if p.tips_distinct {
                    for o in &combo {
                        for (c, t) in cnt.iter_mut().zip(&e.by_tip[o.tip]) {
                            *c -= t;
                        }
                    }
                }
                let outer = own_failure(&palm, &combo).filter(|f| f.pose == 0);
                out.stats.considered += cnt[1..].iter().sum::<u64>();
                for (b, (&n, &r)) in cnt.iter().zip(&e.reason).enumerate().skip(1) {
                    match &outer {
                        Some(f) if f.order <= b as u8 => out.stats.add(0, f.reason, n),
                        _ => out.stats.add(0, r, n),
                    }
                }
                inner = &e.late;
                if let Some(f) = &outer {
                    out.stats.considered += cnt[0];
                    out.stats.add(0, f.reason, cnt[0]);
                    inner = &[];
                }
            } else {
                inner = &[];
            }
        }
        for &k in inner {
            combo.truncate(last);
            combo.push(&options[last][k]);
            let distinct = !p.tips_distinct || tips_distinct(&combo);
            if distinct {
                out.stats.considered += 1;
                match combo_failure(np, &palm, &combo) {
                    Some(fa) => {
                        out.stats.add(fa.pose, fa.reason, 1);
                        if record {
                            let (i, _, r, detail, _) = fa.failure(hand, &combo);
                            out.pruned.push(PruneRecord {
                                base_index: bi,
                                tips: combo.iter().map(|o| o.tip).collect(),
                                branches: combo.iter().map(|o| o.branch).collect(),
                                reason: r,
                                pose: i,
                                detail,
                            });
                        }
                    }
                    None => {
                        out.stats.kept += 1;
                        out.candidates.push(build_candidate(
                            hand, geo, p, bi, &x_wp, &pg.x_wo, &combo, data,
                        ));
                    }
                }
            }
        }
        // Advance the outer fingers.
        let mut f = last;
        loop {
            if f == 0 {
                return out;
            }
            f -= 1;
            idx[f] += 1;
            if idx[f] < options[f].len() {
                break;
            }
            idx[f] = 0;
        }
    }
}

/// One candidate re-derived for inspection (e.g. drawing a pruned one).
#[derive(Debug, Clone)]
pub struct Explained {
    /// First failing check: (pose, reason, detail), `None` if it passes every geometric check.
    pub failure: Option<(usize, PruneReason, String)>,
    /// Offending link indices (the link or link pair at fault).
    pub offending: Vec<usize>,
    /// Full q at each pose where every finger's IK succeeded (None after that).
    pub q: Vec<Option<Vec<f64>>>,
    /// Vertex contacts per pose (link, vertex), where known.
    pub vertex_contacts: Vec<Vec<(usize, usize)>>,
}

/// Re-derive candidate (base `bi`, `tips`, `branches`) exactly as
/// [`generate`] checks it.
pub fn explain(
    hand: &Hand,
    p: &PlanarProblem,
    bi: usize,
    tips: &[usize],
    branches: &[u8],
) -> Result<Explained, PlanarHandError> {
    let geo = hand_geo(hand)?;
    let nf = hand.fingers.len();
    if tips.len() != nf
        || branches.len() != nf
        || bi >= p.bases.len()
        || tips.iter().any(|&t| t >= p.points.len())
        || branches.iter().any(|&b| b > 1)
    {
        return Err(PlanarHandError(format!(
            "no such candidate: base {bi} (of {}), tips {tips:?} (of {} points), branches {branches:?} (0 or 1), for {nf} fingers",
            p.bases.len(),
            p.points.len()
        )));
    }
    let x_wp = iso_of(&p.bases[bi]);
    let pg = pose_geo(p);
    let palm = palm_failure(hand, &geo, p, &x_wp, &pg);
    let mut data = HandData::new(hand);
    let mut q = hand.q_mid();
    let mut opts = Vec::new();
    for f in 0..nf {
        let mut o = FingerOption::default();
        let o = finger_option(hand, &geo, p, &x_wp, &pg, f, tips[f], branches[f], &mut data, &mut q, &mut o)
            .then_some(o)
            .ok_or_else(|| PlanarHandError(format!("branch 1 of finger {f} coincides with branch 0 (stretched finger): not a separate candidate")))?;
        opts.push(o);
    }
    let combo: Vec<&FingerOption> = opts.iter().collect();
    let fail = combo_failure(p.poses.len(), &palm, &combo).map(|f| f.failure(hand, &combo));
    let np = p.poses.len();
    let mut qs = Vec::with_capacity(np);
    let mut vcs = Vec::with_capacity(np);
    for i in 0..np {
        if opts.iter().all(|o| o.q.len() > i) {
            let mut qq = hand.q_mid();
            for (f, o) in opts.iter().enumerate() {
                let q0 = hand.fingers[f].q_range.start;
                qq[q0] = o.q[i][0];
                qq[q0 + 1] = o.q[i][1];
            }
            qs.push(Some(qq));
        } else {
            qs.push(None);
        }
        vcs.push(
            opts.iter()
                .flat_map(|o| o.vertex_at(i).into_iter().flatten().map(|v| (v.0, v.1)))
                .collect(),
        );
    }
    Ok(Explained {
        offending: fail.as_ref().map(|f| f.4.clone()).unwrap_or_default(),
        failure: fail.map(|f| (f.0, f.2, f.3)),
        q: qs,
        vertex_contacts: vcs,
    })
}

/// Pose of a palm-group link in P (independent of q for links off the fingers).
fn data_link_pose_static(hand: &Hand, link: usize) -> Iso3 {
    let mut x = Iso3::identity();
    let mut k = link;
    while let Some(ji) = hand.links[k].joint {
        let j = &hand.joints[ji];
        let v = j.position(&[]);
        let motion = match j.kind {
            model::JointKind::Prismatic => {
                Iso3::from_parts(nalgebra::Translation3::from(j.axis * v), Rot3::identity())
            }
            model::JointKind::Fixed => Iso3::identity(),
            _ => Iso3::from_parts(
                nalgebra::Translation3::identity(),
                Rot3::from_scaled_axis(j.axis * v),
            ),
        };
        x = j.X_PJ * motion * x;
        k = j.parent;
    }
    x
}

/// The kept candidate of `combo`. Link poses come from the options
/// (`tip_pose`, `vertex`: the poses the checks read), which are a full FK's
/// bit for bit when every finger's links are on its tip path (see
/// [`HandGeo::on_tip_path`]); otherwise a full FK of the combined `q` gives
/// them, per pose.
#[allow(clippy::too_many_arguments)]
fn build_candidate(
    hand: &Hand,
    geo: &HandGeo,
    p: &PlanarProblem,
    bi: usize,
    x_wp: &Iso3,
    x_wo: &[Iso3],
    combo: &[&FingerOption],
    data: &mut HandData,
) -> Candidate {
    let full_fk = !geo.on_tip_path.iter().all(|&t| t);
    let mut poses = Vec::with_capacity(x_wo.len());
    for (i, xo) in x_wo.iter().enumerate() {
        let mut q = hand.q_mid();
        for (f, o) in combo.iter().enumerate() {
            let q0 = hand.fingers[f].q_range.start;
            q[q0] = o.q[i][0];
            q[q0 + 1] = o.q[i][1];
        }
        if full_fk {
            forward_kinematics(hand, data, &q);
        }
        let link_pose = |l: usize, from_checks: &Iso3| {
            if full_fk {
                x_wp * data.X_PL[l]
            } else {
                *from_checks
            }
        };
        // Exactly the contacts pushed below: one tip per finger and its
        // link-vertex contacts (no regrowth of the vector).
        let n_contacts = combo
            .iter()
            .map(|o| 1 + o.vertex_at(i).map_or(0, |v| v.len()))
            .sum();
        let mut contacts = Vec::with_capacity(n_contacts);
        for (f, o) in combo.iter().enumerate() {
            let finger = &hand.fingers[f];
            let cand = &p.points[o.tip];
            let p_o = Vec3::new(cand.p_O.x, cand.p_O.y, 0.0);
            let pw = xo.transform_point(&p_o.into()).coords;
            let nw = xo.rotation * Vec3::new(cand.n_O.x, cand.n_O.y, 0.0);
            let x_wl = link_pose(finger.tip_link, &o.tip_pose[i]);
            contacts.push(GraspContact {
                finger: f,
                link: finger.tip_link,
                kind: ContactKind::Tip { point: o.tip },
                p_L: x_wl.inverse_transform_point(&pw.into()).coords,
                p_W: pw,
                n_W: nw,
                p_O: p_o,
            });
            for (l, v, n, x_check) in o.vertex_at(i).expect("every pose passed") {
                let (l, v) = (*l, *v);
                let vo = p.outline.vertices[v];
                let p_o = Vec3::new(vo.x, vo.y, 0.0);
                let pw = xo.transform_point(&p_o.into()).coords;
                let x_wl = link_pose(l, x_check);
                contacts.push(GraspContact {
                    finger: f,
                    link: l,
                    kind: ContactKind::Vertex { vertex: v },
                    p_L: x_wl.inverse_transform_point(&pw.into()).coords,
                    p_W: pw,
                    n_W: Vec3::new(n.x, n.y, 0.0),
                    p_O: p_o,
                });
            }
        }
        poses.push(PoseGrasp {
            q,
            contacts,
            X_WO: *xo,
        });
    }
    Candidate {
        base_index: bi,
        X_WP: *x_wp,
        tips: combo.iter().map(|o| o.tip).collect(),
        branches: combo.iter().map(|o| o.branch).collect(),
        poses,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every third base of a shipped planar task's grid (all of them would
    /// take seconds in a test).
    fn problem(task: &str) -> (Hand, PlanarProblem) {
        let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../../tasks")
            .join(task);
        let t = task::Task::from_file(&path).expect("shipped task");
        let s = crate::setup::planar_setup(&t).expect("planar setup");
        let mut p = s.problem;
        p.bases = p.bases.iter().step_by(3).copied().collect();
        (s.hand, p)
    }

    /// Counting the combinations that fail at pose 0 without forming them
    /// (no records) gives the counts of forming every one (with records,
    /// each combination checked by [`combo_failure`]): the same
    /// considered, kept and per-(pose, reason) pruned counts, the pruned
    /// counts equal to the records', and the same candidates in the same
    /// order. Case I (tips distinct) and Case II; most of their
    /// combinations fail at pose 0, so both paths are exercised.
    #[test]
    fn counted_combinations_equal_formed_ones() {
        for task in ["paper_case1.toml", "paper_case2.toml"] {
            let (hand, p) = problem(task);
            let counted = generate(&hand, &p, false).unwrap();
            let formed = generate(&hand, &p, true).unwrap();
            let (c, f) = (&counted.stats, &formed.stats);
            assert_eq!(
                (c.bases, c.considered, c.kept),
                (f.bases, f.considered, f.kept),
                "{task}"
            );
            assert_eq!(c.pruned, f.pruned, "{task}");
            let mut from_records = vec![[0u64; PruneReason::COUNT]; p.poses.len()];
            for r in &formed.pruned {
                let i = PruneReason::ALL
                    .iter()
                    .position(|x| *x == r.reason)
                    .unwrap();
                from_records[r.pose][i] += 1;
            }
            assert_eq!(from_records, f.pruned, "{task}");
            assert!(formed.pruned.iter().filter(|r| r.pose == 0).count() * 2 > formed.pruned.len());
            assert!(c.kept > 0 && c.considered > 10 * c.kept, "{task}: {c:?}");
            assert_eq!(counted.candidates.len(), formed.candidates.len(), "{task}");
            for (a, b) in counted.candidates.iter().zip(&formed.candidates) {
                assert_eq!(
                    (a.base_index, &a.tips, &a.branches),
                    (b.base_index, &b.tips, &b.branches)
                );
                for (x, y) in a.poses.iter().zip(&b.poses) {
                    let bits = |v: &[f64]| v.iter().map(|t| t.to_bits()).collect::<Vec<_>>();
                    assert_eq!(bits(&x.q), bits(&y.q));
                    assert_eq!(x.contacts.len(), y.contacts.len());
                }
            }
        }
    }
}
