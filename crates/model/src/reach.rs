//! Conservative reachability of a fingertip point over the joint-limit box.
//!
//! [`TipReach::unreachable`] proves, by branch and bound over the box of a
//! finger's coordinates, that no configuration within the limits puts the
//! finger's tip point within a distance `tol` of a target. A proof is
//! certain (bounds, never samples), so a damped-least-squares IK of that
//! target, which only visits configurations inside the limits and
//! converges only where its tip error is below `tol`
//! ([`crate::ik::dls_tip_ik`]), cannot converge from any seed
//! ([`crate::ik::dls_solutions_or_unreachable`] then skips the seeds left).
//!
//! The bounds. Along the finger's path (palm to tip link) every joint is
//! revolute (or continuous with finite coordinate limits) or fixed, so each
//! joint origin sits at a fixed distance from the next one (the length of
//! the next joint's `X_PJ` translation) and the tip point at `|p_LT|` from
//! the tip link's origin. Let `D(m, P)` be the sum of those lengths from
//! joint m's origin to a point P downstream of it: a bound on `|P - o_m|`,
//! hence on P's distance to joint m's axis. For a box with centre `c` and
//! half-widths `h_k` (coordinate k drives the joints m with coefficient
//! `c_m`, mimic joints included), at every configuration of the box:
//!
//! - zeroth order: rotating joint m by `a` moves P by at most
//!   `|a| D(m, P)`, so P stays within `sum_k h_k L_k(P)` of its position at
//!   the centre, `L_k(P) = sum_(m driven by k) |c_m| D(m, P)`;
//! - joint spheres: the tip is within `D(j, tip)` of joint j's origin,
//!   which is within `sum_k h_k L_k(o_j)` of its centre position;
//! - second order: `d2 tip / d theta_m d theta_n = a_m x (a_n x (tip -
//!   o_n))` for m upstream of (or equal to) n, of norm at most `D(n, tip)`;
//!   with `M_kl = sum |c_m c_n| D(max(m, n), tip)` and Taylor's remainder,
//!   `|tip(q) - t| >= u . (tip(q) - t) >= e - sum_k |u . J_k| h_k - 1/2
//!   sum_kl M_kl h_k h_l`, where `e = |tip(c) - t|`, `u` its direction and
//!   `J` the tip Jacobian at the centre. Per box, `D(n, tip)` may be
//!   replaced by `|tip(c) - o_n(c)| + sum_(m > n) |c_m| h D(m, tip)` (the
//!   joints up to n move the tip and `o_n` rigidly together), the smaller
//!   of the two sums kept.
//!
//! A box whose best bound exceeds `tol` (plus 1e-9 m, and every constant
//! inflated by a relative 1e-9: far above the rounding of the centre's
//! forward kinematics, ~1e-16 m on a 0.2 m finger) holds no solution;
//! otherwise it is halved along the coordinate where the second-order bound
//! loses most, smallest bound first. The search stops without a proof when
//! a box centre puts the tip within `give_up` of the target (the target is
//! probably reachable) or after `max_boxes` boxes.
//!
//! Joints driven by coordinates of other fingers (or locked) are held at
//! the configuration given to [`TipReach::new`].
//!
//! [`ReachCells`] applies the same proofs to cubic cells of the palm frame
//! (tolerance grown by the cell's circumradius), coarsest first, so that
//! one proof answers every target in a cell: a table built once per
//! finger from the targets it will be asked about, then a hash look-up
//! per target.

use crate::hand::{Hand, JointCoord, JointKind};
use crate::math::{Mat3, Vec3};

/// Most coordinates of a finger with a bound.
const MAX_DIM: usize = 8;
/// Most joints on a finger's path with a bound.
const MAX_PATH: usize = 32;
/// Most driven joints whose sine and cosine a box hands to its children.
const MAX_DRIVEN: usize = 8;
const REL: f64 = 1e-9;

/// `sin_cos` of the rotation argument of each driven joint (its slot: its
/// position in `TipReach::driven`, the first [`MAX_DRIVEN`]) at a box
/// centre.
type SinCos = [[f64; 2]; MAX_DRIVEN];
const ABS: f64 = 1e-9;

/// How a joint rotates about its axis.
#[derive(Debug, Clone, Copy, PartialEq)]
enum AxisKind {
    /// About +-(a unit coordinate axis k) of the joint frame: sign, k.
    Coord(f64, usize),
    /// Any other unit axis (Rodrigues' formula).
    General,
}

/// One joint of the path from the palm to the tip link.
#[derive(Debug, Clone)]
struct PathJoint {
    /// Rotation of the joint frame in the parent link frame; `None`: identity.
    r_pj: Option<Mat3>,
    /// Origin of the joint frame in the parent link frame (m).
    t_pj: Vec3,
    /// Unit axis (joint frame), its outer product and cross matrix.
    axis: Vec3,
    aat: Mat3,
    ax: Mat3,
    kind: AxisKind,
    /// Revolute (or continuous); `false`: fixed.
    revolute: bool,
    /// `(box coordinate, multiplier, offset)` when driven by one of the
    /// finger's coordinates; otherwise the joint is held at `held`.
    drive: Option<(usize, f64, f64)>,
    /// Position of a joint not driven by the finger (rad).
    held: f64,
    /// Per box coordinate: `L_k(o_j)`, bound on the origin's speed (m/rad).
    lip_origin: [f64; MAX_DIM],
    /// `D(j, tip)`: bound on the distance from the origin to the tip (m).
    to_tip: f64,
}

/// Reachability bound of one finger's tip point (see the module docs).
#[derive(Debug, Clone)]
pub struct TipReach {
    joints: Vec<PathJoint>,
    p_lt: Vec3,
    n: usize,
    lo: [f64; MAX_DIM],
    hi: [f64; MAX_DIM],
    /// `L_k(tip)` (m/rad).
    lip_tip: [f64; MAX_DIM],
    /// `M_kl` at `[k * MAX_DIM + l]` (m/rad^2).
    hess: [f64; MAX_DIM * MAX_DIM],
    /// Path indices of the revolute joints driven by the box, palm first.
    driven: Vec<usize>,
}

/// Work of [`TipReach::unreachable`] (for statistics).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ReachWork {
    /// Boxes evaluated (one forward kinematics of the path each).
    pub boxes: u64,
}

impl TipReach {
    /// The bound of finger `finger`, with the joints its coordinates do not
    /// drive held at configuration `q` (full length). `None` when the path
    /// holds a prismatic joint, a finger coordinate has an infinite limit
    /// (no finite box), or the finger has more than 8 coordinates or its
    /// path more than 32 joints.
    pub fn new(hand: &Hand, finger: usize, q: &[f64]) -> Option<Self> {
        let f = &hand.fingers[finger];
        let range = f.q_range.clone();
        let n = range.len();
        if n == 0 || n > MAX_DIM {
            return None;
        }
        let mut lo = [0.0; MAX_DIM];
        let mut hi = [0.0; MAX_DIM];
        for (k, i) in range.clone().enumerate() {
            let (a, b) = (hand.q_lower[i], hand.q_upper[i]);
            if !a.is_finite() || !b.is_finite() || a > b {
                return None;
            }
            lo[k] = a;
            hi[k] = b;
        }
        let mut path = Vec::new();
        let mut k = f.tip_link;
        while let Some(ji) = hand.links[k].joint {
            path.push(ji);
            k = hand.joints[ji].parent;
        }
        path.reverse();
        if path.len() > MAX_PATH {
            return None;
        }
        let mut joints = Vec::with_capacity(path.len());
        for &ji in &path {
            let j = &hand.joints[ji];
            let revolute = match j.kind {
                JointKind::Revolute | JointKind::Continuous => true,
                JointKind::Fixed => false,
                JointKind::Prismatic => return None,
            };
            let drive = match j.coord {
                JointCoord::Independent { index } if range.contains(&index) => {
                    Some((index - range.start, 1.0, 0.0))
                }
                JointCoord::Mimic {
                    index,
                    multiplier,
                    offset,
                } if range.contains(&index) => Some((index - range.start, multiplier, offset)),
                _ => None,
            };
            let axis = j.axis.normalize();
            // Exactly +-e_c only (a component of 1e-8 would rotate the
            // finger by more than the margins if it were ignored).
            let kind = (0..3)
                .find(|&c| {
                    axis[c].abs() == 1.0 && axis[(c + 1) % 3] == 0.0 && axis[(c + 2) % 3] == 0.0
                })
                .map_or(AxisKind::General, |c| AxisKind::Coord(axis[c], c));
            let r = j.X_PJ.rotation.to_rotation_matrix().into_inner();
            joints.push(PathJoint {
                r_pj: (r != Mat3::identity()).then_some(r),
                t_pj: j.X_PJ.translation.vector,
                axis,
                aat: axis * axis.transpose(),
                ax: crate::math::skew(&axis),
                kind,
                revolute,
                drive,
                held: j.position(q),
                lip_origin: [0.0; MAX_DIM],
                to_tip: 0.0,
            });
        }
        let up = 1.0 + REL;
        // seg[i]: distance from the parent link's origin (the previous
        // joint's origin) to joint i's origin.
        let seg: Vec<f64> = joints.iter().map(|j| j.t_pj.norm()).collect();
        let m = joints.len();
        let tip_len = f.p_LT.norm();
        for i in 0..m {
            joints[i].to_tip = (seg[i + 1..].iter().sum::<f64>() + tip_len) * up;
        }
        let mut lip_tip = [0.0; MAX_DIM];
        let mut hess = [0.0; MAX_DIM * MAX_DIM];
        for a in 0..m {
            let Some((k, ca, _)) = joints[a].drive.filter(|_| joints[a].revolute) else {
                continue;
            };
            for j in a + 1..m {
                let d: f64 = seg[a + 1..=j].iter().sum();
                joints[j].lip_origin[k] += ca.abs() * d * up;
            }
            lip_tip[k] += ca.abs() * joints[a].to_tip * up;
            for b in 0..m {
                let Some((l, cb, _)) = joints[b].drive.filter(|_| joints[b].revolute) else {
                    continue;
                };
                hess[k * MAX_DIM + l] += (ca * cb).abs() * joints[a.max(b)].to_tip * up;
            }
        }
        let driven = (0..m)
            .filter(|&i| joints[i].revolute && joints[i].drive.is_some())
            .collect();
        Some(Self {
            driven,
            joints,
            p_lt: f.p_LT,
            n,
            lo,
            hi,
            lip_tip,
            hess,
        })
    }

    /// Lower bound of `|tip(q) - target|` over the box `[lo, hi]`, the tip
    /// error at the box's centre, and the coordinate to split. `sc` holds
    /// the driven joints' `sin_cos` at the centre: with `fresh = Some(k)`
    /// it is the parent box's, which differs from this box only in
    /// coordinate k (the same centre bits elsewhere, hence the same
    /// values), and only the joints k drives are recomputed; with `None`
    /// all are. On return it holds this box's.
    #[allow(clippy::needless_range_loop)] // parallel arrays of length n
    fn bound(
        &self,
        lo: &[f64; MAX_DIM],
        hi: &[f64; MAX_DIM],
        target: &Vec3,
        sc: &mut SinCos,
        fresh: Option<usize>,
    ) -> (f64, f64, usize) {
        let n = self.n;
        let mut c = [0.0f64; MAX_DIM];
        let mut h = [0.0f64; MAX_DIM];
        for k in 0..n {
            c[k] = 0.5 * (lo[k] + hi[k]);
            h[k] = 0.5 * (hi[k] - lo[k]);
        }
        // Forward kinematics at the centre with rotation matrices (its
        // rounding is far below the margins): joint origins and axes in P.
        let mut org = [Vec3::zeros(); MAX_PATH];
        let mut axs = [Vec3::zeros(); MAX_PATH];
        let mut rot = Mat3::identity();
        let mut pos = Vec3::zeros();
        let mut lb = f64::NEG_INFINITY;
        let mut slot = 0;
        for (i, j) in self.joints.iter().enumerate() {
            pos += rot * j.t_pj;
            if let Some(r) = &j.r_pj {
                rot *= r;
            }
            let mut r = 0.0;
            for k in 0..n {
                r += h[k] * j.lip_origin[k];
            }
            lb = lb.max((pos - target).norm() - r - j.to_tip);
            if !j.revolute {
                continue;
            }
            // sin_cos of the rotation argument (`sign v` about +-e_a, `v`
            // about a general axis), or the parent box's.
            let arg = |v: f64| match j.kind {
                AxisKind::Coord(sign, _) => sign * v,
                AxisKind::General => v,
            };
            let (s, co) = match j.drive {
                Some((k, mult, off)) => {
                    slot += 1;
                    if slot > MAX_DRIVEN {
                        arg(mult * c[k] + off).sin_cos()
                    } else {
                        let e = &mut sc[slot - 1];
                        if fresh.is_none_or(|f| f == k) {
                            let (s, co) = arg(mult * c[k] + off).sin_cos();
                            *e = [s, co];
                        }
                        (e[0], e[1])
                    }
                }
                None => arg(j.held).sin_cos(),
            };
            org[i] = pos;
            match j.kind {
                AxisKind::Coord(sign, a) => {
                    axs[i] = rot.column(a) * sign;
                    // Rotation about +-e_a mixes the two other columns.
                    let (b, d) = ((a + 1) % 3, (a + 2) % 3);
                    let cb = rot.column(b).into_owned();
                    let cd = rot.column(d).into_owned();
                    rot.set_column(b, &(cb * co + cd * s));
                    rot.set_column(d, &(cd * co - cb * s));
                }
                AxisKind::General => {
                    axs[i] = rot * j.axis;
                    // Rodrigues: cos I + sin [a]x + (1 - cos) a a^T.
                    rot *= Mat3::identity() * co + j.ax * s + j.aat * (1.0 - co);
                }
            }
        }
        let tip = pos + rot * self.p_lt;
        let ev = tip - target;
        let e = ev.norm();
        let mut r = 0.0;
        for k in 0..n {
            r += h[k] * self.lip_tip[k];
        }
        lb = lb.max(e - r);
        let mut g = [0.0f64; MAX_DIM];
        if e > 0.0 {
            let u = ev / e;
            for (i, j) in self.joints.iter().enumerate() {
                if let (true, Some((k, mult, _))) = (j.revolute, j.drive) {
                    g[k] += mult * u.dot(&axs[i].cross(&(tip - org[i])));
                }
            }
            let mut first = 0.0;
            let mut second = 0.0;
            for k in 0..n {
                first += g[k].abs() * h[k];
                for l in 0..n {
                    second += self.hess[k * MAX_DIM + l] * h[k] * h[l];
                }
            }
            // Tighter second-order term for this box: joints up to n move
            // the tip and o_n rigidly together, so over the box
            // |tip - o_n| <= |tip(c) - o_n(c)| + sum_(m > n) |c_m| h D(m, tip).
            let mut bn = [0.0f64; MAX_PATH];
            let mut suffix = 0.0;
            for &i in self.driven.iter().rev() {
                let j = &self.joints[i];
                let Some((k, mult, _)) = j.drive else {
                    continue;
                };
                bn[i] = (((tip - org[i]).norm() + suffix) * (1.0 + REL)).min(j.to_tip);
                suffix += mult.abs() * h[k] * j.to_tip;
            }
            let mut second2 = 0.0;
            for (x, &a) in self.driven.iter().enumerate() {
                let (ka, ca, _) = self.joints[a].drive.expect("driven");
                for &b in &self.driven[x..] {
                    let (kb, cb, _) = self.joints[b].drive.expect("driven");
                    // (a, b) and (b, a): b is downstream of a.
                    let t = (ca * cb).abs() * h[ka] * h[kb] * bn[b];
                    second2 += if a == b { t } else { 2.0 * t };
                }
            }
            let second = second.min(second2 * (1.0 + REL));
            let slack = 1e-12 * (1.0 + first + second);
            lb = lb.max(e - first - 0.5 * second - slack);
        }
        // Split where the second-order bound loses most.
        let mut best = 0;
        let mut wbest = -1.0;
        for k in 0..n {
            let mut hk = 0.0;
            for l in 0..n {
                hk += self.hess[k * MAX_DIM + l] * h[l];
            }
            let w = h[k] * (g[k].abs() + hk + 1e-3 * self.lip_tip[k]);
            if w > wbest {
                wbest = w;
                best = k;
            }
        }
        (lb, e, best)
    }

    /// Whether no configuration in the limit box puts the tip within `tol`
    /// of `target` (palm frame, m): `true` is a proof. Evaluates at most
    /// `max_boxes` boxes, and gives up (`false`) as soon as a box centre
    /// puts the tip within `give_up` of the target.
    pub fn unreachable(
        &self,
        target: &Vec3,
        tol: f64,
        max_boxes: u64,
        give_up: f64,
        work: &mut ReachWork,
    ) -> bool {
        let thresh = tol + ABS;
        let mut used = 0u64;
        let proved = (|| {
            // Smallest lower bound first: a reachable target's boxes come
            // first, so the give-up test fires early.
            let mut queue = BoxQueue::default();
            used += 1;
            let mut sc: SinCos = [[0.0; 2]; MAX_DRIVEN];
            let (lb, e, k) = self.bound(&self.lo, &self.hi, target, &mut sc, None);
            if e <= give_up {
                return false;
            }
            if lb <= thresh {
                let b = Boxed {
                    lo: self.lo,
                    hi: self.hi,
                    split: k,
                    sc,
                };
                queue.push(b, lb);
            }
            while let Some(b) = queue.pop() {
                let k = b.split;
                if b.hi[k] - b.lo[k] <= 0.0 {
                    return false;
                }
                let mid = 0.5 * (b.lo[k] + b.hi[k]);
                let (mut lo2, mut hi1) = (b.lo, b.hi);
                hi1[k] = mid;
                lo2[k] = mid;
                for (lo, hi) in [(b.lo, hi1), (lo2, b.hi)] {
                    if used >= max_boxes {
                        return false;
                    }
                    used += 1;
                    let mut sc = b.sc;
                    let (lb, e, split) = self.bound(&lo, &hi, target, &mut sc, Some(k));
                    if e <= give_up {
                        return false;
                    }
                    if lb <= thresh {
                        queue.push(Boxed { lo, hi, split, sc }, lb);
                    }
                }
            }
            true
        })();
        work.boxes += used;
        proved
    }
}

/// Cubic cells of the palm frame proved out of a finger's reach: an
/// octree over a cube, filled from the targets it is to answer for
/// ([`ReachCells::build`]), so most out-of-reach targets are answered by a
/// hash look-up before any IK.
///
/// A cell of level `l` has side `s_l = 2 half / 2^l` and centre `c`; with
/// `r_l` (m) a little above its circumradius `sqrt(3) s_l / 2`, the cell is
/// proved when [`TipReach::unreachable`] proves that no configuration puts
/// the tip within `tol + r_l` of `c`. Then every target `t` with
/// `|t - c| <= r_l` is at more than `tol` from every reachable tip point
/// (triangle inequality), the same certainty as a proof of `t` itself, and
/// [`ReachCells::contains`] checks `|t - c| <= r_l` for the target it is
/// asked about (rounding of the cell index cannot make it unsound).
#[derive(Debug, Clone)]
pub struct ReachCells {
    /// Corner of the cube with the smallest coordinates (palm frame, m).
    corner: Vec3,
    /// Side of the cube (m).
    side: f64,
    /// Finest level (the cube is level 0).
    levels: u32,
    /// Tolerance the proofs hold for (m).
    tol: f64,
    /// Keys ([`ReachCells::key`]) of the proved cells.
    proved: std::collections::HashSet<u64>,
}

/// What [`ReachCells::build`] did (for statistics).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CellWork {
    /// Cells a proof was tried for.
    pub cells: u64,
    /// Cells proved out of reach.
    pub proved: u64,
    /// Boxes the proofs evaluated.
    pub boxes: u64,
}

/// How hard [`ReachCells::build`] tries per cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CellBudget {
    /// Finest level (at most 20): its cells have side `2 half / 2^levels`.
    pub levels: u32,
    /// Most boxes one cell's proof may evaluate.
    pub max_boxes: u64,
    /// A cell's proof also gives up when a box centre puts the tip within
    /// `tol + r_l + give_up` of the cell's centre (m; within `tol + r_l`
    /// the proof is impossible anyway).
    pub give_up: f64,
}

/// A function mapping each cell key to its proof's outcome and boxes; the
/// caller of [`ReachCells::build`] decides how to run it (e.g. in parallel).
pub type CellProver<'a> = dyn Fn(u64) -> (bool, u64) + Sync + 'a;

impl ReachCells {
    /// The cells of the cube `centre +- half` (palm frame, m) that hold at
    /// least one of `targets` and are proved out of `reach`'s reach to
    /// within `tol` (m), coarsest first: the cells of level `l` holding a
    /// target not in a proved cell of a coarser level are tried, down to
    /// `budget.levels`. `run` maps the prover over one level's cells (in
    /// their sorted order) and returns the outcomes in that order, e.g.
    /// `|keys, p| keys.iter().map(|&k| p(k)).collect()`, or a parallel map;
    /// the table does not depend on how it runs.
    pub fn build(
        reach: &TipReach,
        centre: &Vec3,
        half: f64,
        tol: f64,
        targets: &[Vec3],
        budget: &CellBudget,
        run: impl Fn(&[u64], &CellProver) -> Vec<(bool, u64)>,
    ) -> (Self, CellWork) {
        let mut cells = Self {
            corner: centre - Vec3::repeat(half),
            side: 2.0 * half,
            levels: budget.levels.min(20),
            tol,
            proved: Default::default(),
        };
        let mut work = CellWork::default();
        let mut alive: Vec<usize> = (0..targets.len())
            .filter(|&i| cells.key(0, &targets[i]).is_some())
            .collect();
        for level in 0..=cells.levels {
            let mut keys: Vec<u64> = alive
                .iter()
                .filter_map(|&i| cells.key(level, &targets[i]))
                .collect();
            keys.sort_unstable();
            keys.dedup();
            let prove = |key: u64| {
                let (c, r) = cells.cell(key);
                let mut w = ReachWork::default();
                let give_up = tol + r + budget.give_up;
                let ok = reach.unreachable(&c, tol + r, budget.max_boxes, give_up, &mut w);
                (ok, w.boxes)
            };
            let out = run(&keys, &prove);
            assert_eq!(out.len(), keys.len(), "one outcome per cell");
            for (&key, &(ok, boxes)) in keys.iter().zip(&out) {
                work.cells += 1;
                work.boxes += boxes;
                if ok {
                    work.proved += 1;
                    cells.proved.insert(key);
                }
            }
            alive.retain(|&i| {
                cells
                    .key(level, &targets[i])
                    .is_some_and(|k| !cells.proved.contains(&k))
            });
        }
        (cells, work)
    }

    /// Whether `target` (palm frame, m) lies in a proved cell: then no
    /// configuration within the limits puts the tip within the table's
    /// `tol` of it (a proof, as [`TipReach::unreachable`]'s).
    pub fn contains(&self, target: &Vec3) -> bool {
        !self.proved.is_empty()
            && (0..=self.levels).any(|l| {
                self.key(l, target).is_some_and(|k| {
                    self.proved.contains(&k) && {
                        let (c, r) = self.cell(k);
                        (target - c).norm() <= r
                    }
                })
            })
    }

    /// The tolerance the table was proved for (m).
    pub fn tol(&self) -> f64 {
        self.tol
    }

    /// Key of the level-`level` cell holding `t`: the level in the top 4
    /// bits, then 20 bits per index (x, y, z); `None` outside the cube.
    fn key(&self, level: u32, t: &Vec3) -> Option<u64> {
        let n = 1u64 << level;
        let s = self.side / n as f64;
        let mut key = u64::from(level) << 60;
        for a in 0..3 {
            let u = ((t[a] - self.corner[a]) / s).floor();
            if !(u >= 0.0 && u < n as f64) {
                return None;
            }
            key |= (u as u64) << (40 - 20 * a);
        }
        Some(key)
    }

    /// Centre (palm frame, m) and proof radius `r_l` (m) of cell `key`.
    fn cell(&self, key: u64) -> (Vec3, f64) {
        let level = (key >> 60) as u32;
        let s = self.side / (1u64 << level) as f64;
        let idx = |a: usize| ((key >> (40 - 20 * a)) & 0xF_FFFF) as f64;
        let c = Vec3::new(
            self.corner.x + (idx(0) + 0.5) * s,
            self.corner.y + (idx(1) + 0.5) * s,
            self.corner.z + (idx(2) + 0.5) * s,
        );
        (c, 0.5 * s * 3f64.sqrt() * (1.0 + REL) + ABS)
    }
}

/// A box of the search: its limits, the coordinate to split, and the
/// `sin_cos` of its centre for its children.
#[derive(Clone)]
struct Boxed {
    lo: [f64; MAX_DIM],
    hi: [f64; MAX_DIM],
    split: usize,
    sc: SinCos,
}

/// The boxes of a search, smallest lower bound first: a binary heap of
/// (bound, slot) only, the boxes in `boxes`, a popped box's slot reused
/// by the next push.
#[derive(Default)]
struct BoxQueue {
    heap: std::collections::BinaryHeap<Queued>,
    boxes: Vec<Boxed>,
    free: Option<u32>,
}

impl BoxQueue {
    fn push(&mut self, b: Boxed, lb: f64) {
        let slot = match self.free.take() {
            Some(i) => {
                self.boxes[i as usize] = b;
                i
            }
            None => {
                self.boxes.push(b);
                (self.boxes.len() - 1) as u32
            }
        };
        self.heap.push(Queued { lb, slot });
    }

    fn pop(&mut self) -> Option<Boxed> {
        let q = self.heap.pop()?;
        self.free = Some(q.slot);
        Some(self.boxes[q.slot as usize].clone())
    }
}

/// A box's lower bound and its slot, ordered for a min-heap on the bound
/// (equal bounds compare equal: the heap's order depends only on the
/// bounds).
struct Queued {
    lb: f64,
    slot: u32,
}

impl PartialEq for Queued {
    fn eq(&self, o: &Self) -> bool {
        self.lb.total_cmp(&o.lb).is_eq()
    }
}
impl Eq for Queued {}
impl PartialOrd for Queued {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Queued {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        o.lb.total_cmp(&self.lb)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ik::{dls_seeds, DlsOptions};
    use crate::kinematics::{forward_kinematics, tip_position, HandData};
    use crate::testutil::ik_solutions;

    use crate::testutil::Lcg;

    fn hands() -> Vec<Hand> {
        let mut v = vec![crate::testutil::test_hand(), crate::testutil::r1_hand()];
        if let Some(dir) = crate::testutil::shared_data() {
            v.push(crate::testutil::allegro_right(&dir, true));
        }
        v
    }

    /// Every finger of [`hands`] that has a bound (mid-range palm group):
    /// its hand, index and bound.
    fn bounded_fingers() -> Vec<(Hand, usize, TipReach)> {
        let mut v = Vec::new();
        for hand in hands() {
            let q_mid = hand.q_mid();
            for f in 0..hand.fingers.len() {
                if let Some(tr) = TipReach::new(&hand, f, &q_mid) {
                    v.push((hand.clone(), f, tr));
                }
            }
        }
        v
    }

    #[test]
    fn reachable_targets_are_never_proved_unreachable() {
        // Tips of configurations in the box (inside, on faces and at
        // corners, where the reachable set's border is), moved by less than
        // the tolerance: reachable within `tol`, so no proof may exist.
        let tol = 1e-7;
        let mut g = Lcg(7);
        let mut tried = 0;
        for (hand, f, tr) in bounded_fingers() {
            for t in reachable_targets(&hand, f, 120, tol, &mut g) {
                let mut w = ReachWork::default();
                assert!(
                    !tr.unreachable(&t, tol, 4000, 0.0, &mut w),
                    "{}: finger {f}: reaches {t:?}",
                    hand.name
                );
                tried += 1;
            }
        }
        assert!(tried >= 3 * 120, "{tried}");
    }

    #[test]
    fn proofs_hold_where_every_seed_fails() {
        // Targets around each finger (its mid tip +- twice its size): the
        // proofs found are checked against 40 IK seeds (none may converge;
        // a consequence of the proof, not the proof), and some targets
        // inside the reach sphere about the first joint are proved (the
        // cull does more than the sphere).
        let opts = DlsOptions::default();
        let mut g = Lcg(11);
        let (mut proved, mut inside) = (0, 0);
        for (hand, f, tr) in bounded_fingers() {
            let mut d = HandData::new(&hand);
            let q_mid = hand.q_mid();
            forward_kinematics(&hand, &mut d, &q_mid);
            let seeds = dls_seeds(&hand, f, 40);
            let base = tip_position(&hand, &d, f);
            let o0 = d.p_PJ[hand.fingers[f].joints[0]];
            let size = tr.joints[0].to_tip;
            for _ in 0..150 {
                let dir = Vec3::new(g.next() - 0.5, g.next() - 0.5, g.next() - 0.5);
                let t = base + dir * (4.0 * size);
                let mut w = ReachWork::default();
                if tr.unreachable(&t, opts.tol, 3000, 1e-3, &mut w) {
                    proved += 1;
                    if (t - o0).norm() < size {
                        inside += 1;
                    }
                    let sols = ik_solutions(&hand, f, &t, &seeds);
                    assert!(sols.is_empty(), "{}: finger {f}: {t:?}", hand.name);
                }
            }
        }
        assert!(
            proved > 100 && inside > 5,
            "{proved} proved, {inside} inside"
        );
    }

    #[test]
    fn centre_kinematics_equals_the_model_on_both_axis_paths() {
        // The bound's own FK (coordinate-axis shortcut, and Rodrigues for
        // any axis) puts the tip where the model's FK does, to rounding.
        let mut g = Lcg(5);
        let mut compared = 0;
        for (hand, f, tr) in bounded_fingers() {
            let mut d = HandData::new(&hand);
            let q_mid = hand.q_mid();
            let mut general = tr.clone();
            for j in &mut general.joints {
                j.kind = AxisKind::General;
            }
            let range = hand.fingers[f].q_range.clone();
            for _ in 0..50 {
                let mut q = q_mid.clone();
                let mut b = [0.0; MAX_DIM];
                for (k, i) in range.clone().enumerate() {
                    q[i] = hand.q_lower[i] + g.next() * (hand.q_upper[i] - hand.q_lower[i]);
                    b[k] = q[i];
                }
                forward_kinematics(&hand, &mut d, &q);
                let t = tip_position(&hand, &d, f);
                for r in [&tr, &general] {
                    let (_, e, _) = r.bound(&b, &b, &t, &mut [[0.0; 2]; MAX_DRIVEN], None);
                    assert!(e < 1e-14, "{}: finger {f}: {e}", hand.name);
                    compared += 1;
                }
            }
        }
        assert!(compared >= 2 * 50 * 3, "{compared}");
    }

    #[test]
    fn children_reusing_the_parents_sin_cos_equal_fresh_bounds_bit_for_bit() {
        // Random boxes of every bounded finger, each child (halved along
        // each coordinate) bounded from the parent's sin_cos and afresh:
        // the same bound, centre error and split, bit for bit, and the
        // same sin_cos handed on.
        let mut g = Lcg(11);
        let mut compared = 0;
        for (hand, f, tr) in bounded_fingers() {
            let n = tr.n;
            let mut d = HandData::new(&hand);
            for _ in 0..40 {
                let (mut lo, mut hi) = (tr.lo, tr.hi);
                for k in 0..n {
                    let (a, b) = (g.next(), g.next());
                    let w = tr.hi[k] - tr.lo[k];
                    lo[k] = tr.lo[k] + a.min(b) * w;
                    hi[k] = tr.lo[k] + a.max(b) * w;
                }
                let mut q = hand.q_mid();
                for (k, i) in hand.fingers[f].q_range.clone().enumerate() {
                    q[i] = tr.lo[k] + g.next() * (tr.hi[k] - tr.lo[k]);
                }
                forward_kinematics(&hand, &mut d, &q);
                let t = tip_position(&hand, &d, f) + Vec3::new(0.01, -0.02, 0.015) * g.next();
                let mut parent = [[f64::NAN; 2]; MAX_DRIVEN];
                tr.bound(&lo, &hi, &t, &mut parent, None);
                for k in 0..n {
                    let mid = 0.5 * (lo[k] + hi[k]);
                    let (mut lo2, mut hi1) = (lo, hi);
                    hi1[k] = mid;
                    lo2[k] = mid;
                    for (a, b) in [(lo, hi1), (lo2, hi)] {
                        let mut reused = parent;
                        let mut fresh = [[f64::NAN; 2]; MAX_DRIVEN];
                        let x = tr.bound(&a, &b, &t, &mut reused, Some(k));
                        let y = tr.bound(&a, &b, &t, &mut fresh, None);
                        assert_eq!(
                            (x.0.to_bits(), x.1.to_bits(), x.2),
                            (y.0.to_bits(), y.1.to_bits(), y.2),
                            "{}: finger {f} coordinate {k}",
                            hand.name
                        );
                        let slots = tr.driven.len().min(MAX_DRIVEN);
                        for s in 0..slots {
                            assert_eq!(reused[s].map(f64::to_bits), fresh[s].map(f64::to_bits));
                        }
                        compared += 1;
                    }
                }
            }
        }
        assert!(compared > 500, "{compared}");
    }

    /// Finger `f`'s tips at `n` configurations of its box (inside, on
    /// faces and at corners), each moved by less than `tol`: targets
    /// reachable to within `tol`.
    fn reachable_targets(hand: &Hand, f: usize, n: usize, tol: f64, g: &mut Lcg) -> Vec<Vec3> {
        let mut d = HandData::new(hand);
        let range = hand.fingers[f].q_range.clone();
        (0..n)
            .map(|k| {
                let mut q = hand.q_mid();
                for i in range.clone() {
                    let u = match k % 3 {
                        0 => g.next(),
                        1 => (g.next() < 0.5) as u8 as f64,
                        _ => [0.0, g.next(), 1.0][(g.next() * 3.0) as usize % 3],
                    };
                    q[i] = hand.q_lower[i] + u * (hand.q_upper[i] - hand.q_lower[i]);
                }
                forward_kinematics(hand, &mut d, &q);
                let dir = Vec3::new(g.next() - 0.5, g.next() - 0.5, g.next() - 0.5);
                tip_position(hand, &d, f) + dir.normalize() * (0.9 * tol)
            })
            .collect()
    }

    #[test]
    fn cells_never_hold_a_reachable_target_and_prove_far_ones() {
        // A table filled from reachable targets (tips of configurations in
        // the box, moved by less than the tolerance) and from random
        // targets about the finger: no reachable target may lie in a
        // proved cell (each one's cell held a reachable target when it was
        // tried); the proved random targets fail from 40 IK seeds (a
        // consequence of the proof, not the proof); targets outside the
        // cube are not answered; the table does not depend on the order in
        // which a level's cells are proved.
        let tol = 1e-7;
        let mut g = Lcg(23);
        let budget = CellBudget {
            levels: 4,
            max_boxes: 2000,
            give_up: 0.0,
        };
        let (mut proved, mut fingers) = (0, 0);
        for (hand, f, tr) in bounded_fingers() {
            let mut d = HandData::new(&hand);
            let q_mid = hand.q_mid();
            forward_kinematics(&hand, &mut d, &q_mid);
            let o0 = d.p_PJ[hand.fingers[f].joints[0]];
            let size = tr.joints[0].to_tip;
            let reachable = reachable_targets(&hand, f, 300, tol, &mut g);
            let random: Vec<Vec3> = (0..300)
                .map(|_| {
                    o0 + Vec3::new(g.next() - 0.5, g.next() - 0.5, g.next() - 0.5) * 2.0 * size
                })
                .collect();
            let all: Vec<Vec3> = reachable.iter().chain(&random).copied().collect();
            let seq = |keys: &[u64], p: &CellProver| keys.iter().map(|&k| p(k)).collect();
            let rev = |keys: &[u64], p: &CellProver| {
                let mut v: Vec<(bool, u64)> = keys.iter().rev().map(|&k| p(k)).collect();
                v.reverse();
                v
            };
            let (cells, work) = ReachCells::build(&tr, &o0, size, tol, &all, &budget, seq);
            let (cells2, work2) = ReachCells::build(&tr, &o0, size, tol, &all, &budget, rev);
            assert_eq!(work, work2);
            assert_eq!(cells.proved, cells2.proved);
            assert!(work.proved <= work.cells && work.cells > 0);
            for t in &reachable {
                assert!(!cells.contains(t), "{}: finger {f}: {t:?}", hand.name);
            }
            let seeds = dls_seeds(&hand, f, 40);
            for t in random.iter().filter(|t| cells.contains(t)) {
                proved += 1;
                let sols = ik_solutions(&hand, f, t, &seeds);
                assert!(sols.is_empty(), "{}: finger {f}: {t:?}", hand.name);
            }
            assert!(!cells.contains(&(o0 + Vec3::repeat(1.01 * size))));
            fingers += 1;
        }
        assert!(
            fingers >= 3 && proved > 100,
            "{fingers} fingers, {proved} proved"
        );
    }

    #[test]
    fn fingers_with_prismatic_joints_or_unlimited_coordinates_have_no_bound() {
        let hand = crate::testutil::test_hand();
        let q = hand.q_mid();
        // Finger b of the test hand slides (prismatic) and has a continuous joint.
        let b = hand.finger_index("b").expect("finger b");
        assert!(TipReach::new(&hand, b, &q).is_none());
        let a = hand.finger_index("a").expect("finger a");
        assert!(TipReach::new(&hand, a, &q).is_some());
    }
}
