//! Inverse kinematics of fingertips.
//!
//! - [`Planar2R`]: closed form for planar fingers with two revolute joints
//!   (axes parallel to the palm z axis), both elbow branches.
//! - [`dls_tip_ik`]: damped least squares for any finger (spatial), with
//!   joint limits enforced by projection; [`dls_seeds`] gives deterministic
//!   starting points and [`dls_solutions_or_unreachable`] keeps the
//!   distinct solutions.

use crate::hand::{Hand, JointKind};
use crate::kinematics::{forward_kinematics, tip_position, HandData};
use crate::math::Vec3;
use std::f64::consts::PI;

/// Outcome of a fingertip IK for one branch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum IkOutcome {
    /// A solution inside the joint limits: the finger's two coordinates (rad).
    Solved([f64; 2]),
    /// The target is out of reach.
    Unreachable,
    /// The branch's solution violates a joint limit (angles are wrapped by
    /// 2 pi into the limits when possible).
    JointLimit([f64; 2]),
}

/// Closed-form IK of a planar two-revolute finger, precomputed from the
/// model at q = 0 (works for any link lengths, joint offsets, tip point and
/// axis signs). Branch `b` in {0, 1} is the sign of the elbow angle.
#[derive(Debug, Clone)]
pub struct Planar2R {
    /// Finger index.
    pub finger: usize,
    /// Index of the first coordinate of the finger in q.
    pub q0: usize,
    /// Joint 1 position in the palm frame (m), xy.
    p1: [f64; 2],
    /// Link-1 vector (joint 1 to joint 2) at q = 0, in P.
    u1: [f64; 2],
    /// Link-2 vector (joint 2 to tip) at q = 0, in P.
    u2: [f64; 2],
    /// Axis signs (+1 for +z, -1 for -z).
    s: [f64; 2],
    /// Limits (rad).
    lo: [f64; 2],
    hi: [f64; 2],
}

/// Why a finger has no [`Planar2R`] IK.
#[derive(Debug, Clone, PartialEq)]
pub struct NotPlanar2R(pub String);

impl Planar2R {
    /// Build the IK of finger `finger`; fails if the finger does not have
    /// exactly two independent revolute coordinates with axes along +-z in P
    /// (and no mimic joints).
    pub fn new(hand: &Hand, finger: usize) -> Result<Self, NotPlanar2R> {
        let f = &hand.fingers[finger];
        if f.q_range.len() != 2 {
            return Err(NotPlanar2R(format!(
                "finger '{}' has {} coordinates (closed-form planar IK needs 2)",
                f.name,
                f.q_range.len()
            )));
        }
        let mut data = HandData::new(hand);
        let q = vec![0.0; hand.nq()];
        forward_kinematics(hand, &mut data, &q);
        let mut ps = Vec::new();
        let mut s = [0.0; 2];
        for (k, &ji) in f
            .joints
            .iter()
            .filter(|&&ji| hand.joints[ji].is_moving())
            .enumerate()
        {
            let j = &hand.joints[ji];
            if !matches!(j.kind, JointKind::Revolute | JointKind::Continuous)
                || !matches!(j.coord, crate::JointCoord::Independent { .. })
            {
                return Err(NotPlanar2R(format!(
                    "finger '{}': joint '{}' is not an independent revolute joint",
                    f.name, j.name
                )));
            }
            let a = data.a_P[ji];
            if a.x.abs() > 1e-9 || a.y.abs() > 1e-9 {
                return Err(NotPlanar2R(format!(
                    "finger '{}': joint '{}' axis is not along z",
                    f.name, j.name
                )));
            }
            if k < 2 {
                s[k] = a.z.signum();
            }
            ps.push(data.p_PJ[ji]);
        }
        if ps.len() != 2 {
            return Err(NotPlanar2R(format!(
                "finger '{}' needs two moving joints",
                f.name
            )));
        }
        let t = tip_position(hand, &data, finger);
        let (p1, p2) = (ps[0], ps[1]);
        if (p1.z - t.z).abs() > 1e-9 || (p2.z - t.z).abs() > 1e-9 {
            // Out-of-plane offsets along z are harmless for xy IK; keep going.
        }
        let qi = f.q_range.start;
        Ok(Self {
            finger,
            q0: qi,
            p1: [p1.x, p1.y],
            u1: [p2.x - p1.x, p2.y - p1.y],
            u2: [t.x - p2.x, t.y - p2.y],
            s,
            lo: [hand.q_lower[qi], hand.q_lower[qi + 1]],
            hi: [hand.q_upper[qi], hand.q_upper[qi + 1]],
        })
    }

    /// Solve for the tip at `target` (palm frame, m; z ignored), branch `b`
    /// (0: elbow angle >= 0, 1: elbow angle < 0). No allocation.
    pub fn solve(&self, target: &Vec3, b: usize) -> IkOutcome {
        let d = [target.x - self.p1[0], target.y - self.p1[1]];
        let l1 = (self.u1[0].powi(2) + self.u1[1].powi(2)).sqrt();
        let l2 = (self.u2[0].powi(2) + self.u2[1].powi(2)).sqrt();
        let r2 = d[0] * d[0] + d[1] * d[1];
        let c = (r2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2);
        const EPS: f64 = 1e-12;
        if !(-1.0 - EPS..=1.0 + EPS).contains(&c) {
            return IkOutcome::Unreachable;
        }
        let g = c.clamp(-1.0, 1.0).acos();
        let gamma = if b == 0 { g } else { -g };
        // gamma = angle from link-1 direction to link-2 direction.
        let phi1 = self.u1[1].atan2(self.u1[0]);
        let phi2 = self.u2[1].atan2(self.u2[0]);
        let th2 = gamma - (phi2 - phi1); // = s2 * q2
        let beta = (l2 * gamma.sin()).atan2(l1 + l2 * gamma.cos());
        let th1 = d[1].atan2(d[0]) - beta - phi1; // = s1 * q1
        let raw = [th1 * self.s[0], th2 * self.s[1]];
        let mut q = [0.0; 2];
        let mut ok = true;
        for k in 0..2 {
            match wrap_into(raw[k], self.lo[k], self.hi[k]) {
                Some(v) => q[k] = v,
                None => {
                    ok = false;
                    q[k] = wrap_pi(raw[k]);
                }
            }
        }
        if ok {
            IkOutcome::Solved(q)
        } else {
            IkOutcome::JointLimit(q)
        }
    }
}

fn wrap_pi(a: f64) -> f64 {
    let mut v = (a + PI).rem_euclid(2.0 * PI) - PI;
    if v <= -PI {
        v += 2.0 * PI;
    }
    v
}

/// `a + 2 pi k` inside `[lo, hi]` (1e-9 tolerance, then clamped), if any.
fn wrap_into(a: f64, lo: f64, hi: f64) -> Option<f64> {
    const TOL: f64 = 1e-9;
    if !lo.is_finite() || !hi.is_finite() {
        return Some(if lo.is_finite() || hi.is_finite() {
            a
        } else {
            wrap_pi(a)
        });
    }
    let k = ((lo - TOL - a) / (2.0 * PI)).ceil();
    let v = a + k * 2.0 * PI;
    if v <= hi + TOL {
        Some(v.clamp(lo, hi))
    } else {
        None
    }
}

/// Options of the damped-least-squares fingertip IK.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DlsOptions {
    /// Iteration limit per solve.
    pub max_iter: usize,
    /// Damping lambda (m): the step solves `(J J^T + lambda^2 I) y = e`.
    pub damping: f64,
    /// Convergence: tip position error below this (m).
    pub tol: f64,
    /// Largest change of one coordinate per iteration (rad or m).
    pub max_step: f64,
    /// Skip the iterations left once the coordinates repeat bit for bit
    /// (see [`dls_tip_ik`]; the outcome is the same either way).
    pub skip_cycles: bool,
}

impl Default for DlsOptions {
    /// 200 iterations, damping 5e-3 m, tolerance 1e-7 m, step 0.3 rad,
    /// cycle skip on.
    fn default() -> Self {
        Self {
            max_iter: 200,
            damping: 5e-3,
            tol: 1e-7,
            max_step: 0.3,
            skip_cycles: true,
        }
    }
}

/// Outcome of [`dls_tip_ik`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DlsOutcome {
    /// Converged inside the joint limits after `iters` iterations; residual `error` (m).
    Converged {
        /// Iterations used.
        iters: usize,
        /// Final tip position error (m).
        error: f64,
    },
    /// Did not converge (target out of reach within the limits, or a
    /// singular start); `error` is the final residual (m).
    Failed {
        /// Final tip position error (m).
        error: f64,
        /// Iterations the cycle skip left out (0 unless the coordinates
        /// came back bit for bit; [`DlsOptions::skip_cycles`]).
        skipped: usize,
    },
}

/// Damped-least-squares IK of finger `finger`'s tip point to `target` (palm
/// frame, m). Only the finger's own coordinates `q[finger.q_range]` change
/// (rad or m); each step is clamped to `max_step` and projected into the
/// joint limits, so a converged solution is always within them. `data` is
/// left at the FK of the final `q` on the finger's path only
/// ([`crate::kinematics::forward_kinematics_finger`]; run
/// [`forward_kinematics`] for the other links). No allocation.
///
/// One iteration is a function of the finger's coordinates alone (the
/// other coordinates and the target are fixed during a solve), so when they
/// repeat bit for bit (Brent's cycle detection) the solve can never
/// converge: the iterations that are left are skipped by whole periods and
/// the outcome, the final `q` and `data` are exactly those of running them.
pub fn dls_tip_ik(
    hand: &Hand,
    data: &mut HandData,
    finger: usize,
    target: &Vec3,
    q: &mut [f64],
    opts: &DlsOptions,
) -> DlsOutcome {
    let f = &hand.fingers[finger];
    let range = f.q_range.clone();
    let lam2 = opts.damping * opts.damping;
    for (i, v) in q.iter_mut().enumerate().take(range.end).skip(range.start) {
        *v = v.clamp(hand.q_lower[i], hand.q_upper[i]);
    }
    let n = range.len().min(MAX_COORDS);
    // Brent's cycle detection over the finger's coordinates (bits).
    let mut tortoise = [0u64; MAX_COORDS];
    store_bits(&mut tortoise, &q[range.clone()]);
    let (mut power, mut lam) = (1usize, 0usize);
    let mut detect = opts.skip_cycles && range.len() <= MAX_COORDS;
    let mut skipped = 0usize;
    let mut jac = [[0.0f64; 3]; MAX_COORDS];
    let mut err;
    let mut it = 0usize;
    loop {
        // Only the finger's path: the tip position and Jacobian are exactly
        // those of a full FK (see `forward_kinematics_finger`).
        crate::kinematics::forward_kinematics_finger(hand, data, q, finger);
        let e = target - tip_position(hand, data, finger);
        err = e.norm();
        if err < opts.tol {
            return DlsOutcome::Converged {
                iters: it,
                error: err,
            };
        }
        if it == opts.max_iter {
            break;
        }
        crate::kinematics::point_jacobian_columns(
            hand,
            data,
            f.tip_link,
            &f.p_LT,
            range.start,
            &mut jac[..n],
        );
        // A = J J^T + lambda^2 I over the finger's free columns; a
        // coordinate at a limit whose step pushes outward is frozen and the
        // step solved again without it (one active-set pass per frozen set).
        let mut frozen: u64 = 0;
        let mut dqs = [0.0f64; MAX_COORDS];
        for _pass in 0..=n {
            // (The entries of `lam2 I` and the sums are never -0, so adding
            // the products gives the bits of nalgebra's `identity() * lam2`
            // plus `col * col.transpose()`, whatever the sign of a zero
            // product.)
            let mut a = [[0.0f64; 3]; 3];
            for (r, row) in a.iter_mut().enumerate() {
                for (c, v) in row.iter_mut().enumerate() {
                    *v = if r == c { lam2 } else { 0.0 * lam2 };
                }
            }
            for (k, col) in jac.iter().enumerate().take(n) {
                if frozen & (1 << k) != 0 {
                    continue;
                }
                for (r, row) in a.iter_mut().enumerate() {
                    for (c, v) in row.iter_mut().enumerate() {
                        *v += col[r] * col[c];
                    }
                }
            }
            let Some(y) = lu3_solve(&a, &[e.x, e.y, e.z]) else {
                return DlsOutcome::Failed {
                    error: err,
                    skipped,
                };
            };
            let mut newly = false;
            for (k, c) in range.clone().enumerate().take(n) {
                if frozen & (1 << k) != 0 {
                    dqs[k] = 0.0;
                    continue;
                }
                let col = &jac[k];
                let dq = col[0] * y[0] + col[1] * y[1] + col[2] * y[2];
                dqs[k] = dq;
                let at_lo = q[c] <= hand.q_lower[c] && dq < 0.0;
                let at_hi = q[c] >= hand.q_upper[c] && dq > 0.0;
                if at_lo || at_hi {
                    frozen |= 1 << k;
                    newly = true;
                }
            }
            if !newly {
                break;
            }
        }
        let mut scale: f64 = 1.0;
        for &dq in dqs.iter().take(n) {
            if dq.abs() * scale > opts.max_step {
                scale = opts.max_step / dq.abs();
            }
        }
        let mut moved = 0.0f64;
        for (k, c) in range.clone().enumerate().take(n) {
            let nv = (q[c] + scale * dqs[k]).clamp(hand.q_lower[c], hand.q_upper[c]);
            moved = moved.max((nv - q[c]).abs());
            q[c] = nv;
        }
        if moved < 1e-12 {
            // Stuck against the limits (or at a singularity).
            break;
        }
        it += 1;
        if detect {
            lam += 1;
            if same_bits(&tortoise, &q[range.clone()]) {
                // q_it == q_(it - lam): periodic from here on, and every
                // state of the period failed. Skip whole periods.
                let next = opts.max_iter - (opts.max_iter - it) % lam;
                skipped = next - it;
                it = next;
                detect = false;
            } else if lam == power {
                store_bits(&mut tortoise, &q[range.clone()]);
                power *= 2;
                lam = 0;
            }
        }
    }
    DlsOutcome::Failed {
        error: err,
        skipped,
    }
}

/// Most finger coordinates [`dls_tip_ik`] handles (frozen-set bit mask).
const MAX_COORDS: usize = 64;

fn store_bits(out: &mut [u64; MAX_COORDS], v: &[f64]) {
    for (o, x) in out.iter_mut().zip(v) {
        *o = x.to_bits();
    }
}

fn same_bits(a: &[u64; MAX_COORDS], v: &[f64]) -> bool {
    a.iter().zip(v).all(|(&b, x)| b == x.to_bits())
}

/// `A x = b` for a 3 x 3 `a` (row-major `a[row][col]`) by LU with partial
/// pivoting, the same floating-point operations in the same order as
/// nalgebra's `Matrix3::lu().solve(&b)` (0.34: `LU::new` with `icamax`
/// pivots, `gauss_step(_swap)` scaling by the reciprocal of the pivot,
/// then the row permutations, the unit lower solve and the upper solve
/// dividing by the diagonal), so the result is bit for bit nalgebra's;
/// `None` when nalgebra returns `None` (a zero pivot).
pub fn lu3_solve(a: &[[f64; 3]; 3], b: &[f64; 3]) -> Option<[f64; 3]> {
    let mut m = *a;
    let mut perm = [(0usize, 0usize); 3];
    let mut np = 0;
    for i in 0..3 {
        // icamax over rows i.. of column i: the first largest |value|.
        let mut piv = i;
        let mut best = m[i][i].abs();
        for (r, row) in m.iter().enumerate().skip(i + 1) {
            let v = row[i].abs();
            if v > best {
                best = v;
                piv = r;
            }
        }
        let diag = m[piv][i];
        if diag == 0.0 {
            continue;
        }
        if piv != i {
            perm[np] = (i, piv);
            np += 1;
            m.swap(i, piv);
        }
        let inv = 1.0 / diag;
        for row in m.iter_mut().skip(i + 1) {
            row[i] *= inv;
        }
        let pivot_row = m[i];
        for row in m.iter_mut().skip(i + 1) {
            for k in i + 1..3 {
                row[k] += -pivot_row[k] * row[i];
            }
        }
    }
    let mut x = *b;
    for &(i, p) in &perm[..np] {
        x.swap(i, p);
    }
    // Unit lower triangle (nalgebra divides by the unit diagonal: exact).
    for i in 0..2 {
        let coeff = x[i];
        for j in i + 1..3 {
            x[j] += -coeff * m[j][i];
        }
    }
    for i in (0..3).rev() {
        let d = m[i][i];
        if d == 0.0 {
            return None;
        }
        let coeff = x[i] / d;
        x[i] = coeff;
        for j in 0..i {
            x[j] += -coeff * m[j][i];
        }
    }
    Some(x)
}

/// `n` deterministic seeds for finger `finger` (its coordinates only, rad or
/// m): the middle of the limits first, then a Halton sequence (bases 2, 3,
/// 5, ...) over the limit box shrunk by 10% at each end. Infinite limits are
/// treated as `[-pi, pi]`.
pub fn dls_seeds(hand: &Hand, finger: usize, n: usize) -> Vec<Vec<f64>> {
    const PRIMES: [u32; 8] = [2, 3, 5, 7, 11, 13, 17, 19];
    let r = hand.fingers[finger].q_range.clone();
    let bounds: Vec<(f64, f64)> = r
        .clone()
        .map(|i| {
            let lo = if hand.q_lower[i].is_finite() {
                hand.q_lower[i]
            } else {
                -PI
            };
            let hi = if hand.q_upper[i].is_finite() {
                hand.q_upper[i]
            } else {
                PI
            };
            (lo, hi)
        })
        .collect();
    (0..n)
        .map(|k| {
            bounds
                .iter()
                .enumerate()
                .map(|(d, &(lo, hi))| {
                    let u = if k == 0 {
                        0.5
                    } else {
                        0.1 + 0.8 * halton(k as u32, PRIMES[d % PRIMES.len()])
                    };
                    lo + u * (hi - lo)
                })
                .collect()
        })
        .collect()
}

fn halton(mut i: u32, b: u32) -> f64 {
    let (mut f, mut r) = (1.0, 0.0);
    while i > 0 {
        f /= b as f64;
        r += f * (i % b) as f64;
        i /= b;
    }
    r
}

/// What [`dls_solutions_or_unreachable`] did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DlsSolutions {
    /// The distinct converged solutions, in seed order (the first seed
    /// reaching a solution wins), each as the finger's coordinates.
    pub solutions: Vec<Vec<f64>>,
    /// IK runs made (seeds tried).
    pub runs: usize,
    /// The remaining seeds were skipped because `unreachable` proved that
    /// none can converge (then `solutions` is empty, as running them would
    /// have left it).
    pub proved_unreachable: bool,
}

/// The distinct converged DLS solutions of finger `finger` for `target`
/// (palm frame, m) from `seeds` (finger coordinates): two solutions are the
/// same when every coordinate differs by less than `distinct` (rad or m).
/// `q` is the full configuration used for the other fingers (left
/// unchanged on return). `unreachable()` is asked once, after the first
/// seed fails with no solution found yet, whether the target is out of reach of
/// every configuration within the limits (to within `opts.tol`). It must
/// answer `true` only with a proof (e.g. [`crate::reach::TipReach`]); then
/// no later seed can converge (a converged solve ends inside the limits
/// with a tip error below `opts.tol`), so skipping them leaves the same,
/// empty, result. A first seed that converges shows the target reachable
/// and `unreachable` is not asked.
#[allow(clippy::too_many_arguments)]
pub fn dls_solutions_or_unreachable(
    hand: &Hand,
    data: &mut HandData,
    finger: usize,
    target: &Vec3,
    q: &mut [f64],
    seeds: &[Vec<f64>],
    distinct: f64,
    opts: &DlsOptions,
    mut unreachable: impl FnMut() -> bool,
) -> DlsSolutions {
    let r = hand.fingers[finger].q_range.clone();
    let saved: Vec<f64> = q[r.clone()].to_vec();
    let mut out = DlsSolutions::default();
    let mut asked = false;
    for s in seeds {
        q[r.clone()].copy_from_slice(s);
        out.runs += 1;
        if let DlsOutcome::Converged { .. } = dls_tip_ik(hand, data, finger, target, q, opts) {
            let sol = q[r.clone()].to_vec();
            let dup = out
                .solutions
                .iter()
                .any(|o| o.iter().zip(&sol).all(|(a, b)| (a - b).abs() < distinct));
            if !dup {
                out.solutions.push(sol);
            }
        } else if !asked && out.solutions.is_empty() && out.runs < seeds.len() {
            asked = true;
            if unreachable() {
                out.proved_unreachable = true;
                break;
            }
        }
    }
    q[r].copy_from_slice(&saved);
    out
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)]
mod tests {
    use super::*;
    use crate::testutil::r1_hand;

    #[test]
    fn dls_ik_round_trips_against_fk() {
        // The 3D test hand (finger a: revolute z, revolute y, mimic; finger b:
        // prismatic, continuous, revolute) and the R1 hand.
        for hand in [crate::testutil::test_hand(), r1_hand()] {
            let mut d = HandData::new(&hand);
            let opts = DlsOptions::default();
            for f in 0..hand.fingers.len() {
                let seeds = dls_seeds(&hand, f, 8);
                let mut hits = 0;
                for k in 1..41 {
                    let mut q = hand.q_mid();
                    for (n, i) in hand.fingers[f].q_range.clone().enumerate() {
                        let (lo, hi) = (hand.q_lower[i].max(-3.0), hand.q_upper[i].min(3.0));
                        let s = ((k * 7 + n * 13) as f64 * 0.618034).fract();
                        q[i] = lo + (0.05 + 0.9 * s) * (hi - lo);
                    }
                    forward_kinematics(&hand, &mut d, &q);
                    let target = tip_position(&hand, &d, f);
                    let mut q2 = hand.q_mid();
                    let sols = dls_solutions_or_unreachable(
                        &hand,
                        &mut d,
                        f,
                        &target,
                        &mut q2,
                        &seeds,
                        1e-3,
                        &opts,
                        || false,
                    )
                    .solutions;
                    assert_eq!(q2, hand.q_mid(), "other coordinates untouched");
                    for s in &sols {
                        let mut q3 = hand.q_mid();
                        q3[hand.fingers[f].q_range.clone()].copy_from_slice(s);
                        assert!(hand.within_limits(&q3, 1e-12));
                        forward_kinematics(&hand, &mut d, &q3);
                        assert!((tip_position(&hand, &d, f) - target).norm() < 1e-6);
                    }
                    if !sols.is_empty() {
                        hits += 1;
                    }
                }
                assert!(hits >= 36, "{}: finger {f} solved {hits}/40", hand.name);
            }
            // Out of reach: fails, no solution.
            let far = Vec3::new(5.0, 5.0, 5.0);
            let seeds = dls_seeds(&hand, 0, 3);
            assert!(crate::testutil::ik_solutions(&hand, 0, &far, &seeds).is_empty());
        }
    }

    use crate::testutil::Lcg;

    fn nalgebra_lu_solve(a: &[[f64; 3]; 3], b: &[f64; 3]) -> Option<[f64; 3]> {
        let m = crate::math::Mat3::from_fn(|r, c| a[r][c]);
        m.lu()
            .solve(&Vec3::new(b[0], b[1], b[2]))
            .map(|x| [x.x, x.y, x.z])
    }

    fn assert_lu_equal(a: &[[f64; 3]; 3], b: &[f64; 3]) -> bool {
        let mine = lu3_solve(a, b);
        let theirs = nalgebra_lu_solve(a, b);
        match (mine, theirs) {
            (None, None) => false,
            (Some(x), Some(y)) => {
                for k in 0..3 {
                    assert_eq!(
                        x[k].to_bits(),
                        y[k].to_bits(),
                        "{a:?} {b:?}: {x:?} vs {y:?}"
                    );
                }
                true
            }
            _ => panic!("{a:?} {b:?}: {mine:?} vs {theirs:?}"),
        }
    }

    #[test]
    fn lu3_equals_nalgebra_lu_bit_for_bit() {
        let mut g = Lcg(12345);
        let (mut solved, mut none) = (0, 0);
        for case in 0..20000 {
            let mut a = [[0.0; 3]; 3];
            let b = [g.next() - 0.5, g.next() - 0.5, g.next() * 1e-3];
            for row in a.iter_mut() {
                for v in row.iter_mut() {
                    *v = (g.next() - 0.5) * 10f64.powi((case % 7) as i32 - 3);
                }
            }
            match case % 6 {
                // Near-singular: row 2 = row 0 + row 1 up to a tiny change.
                1 => {
                    for c in 0..3 {
                        a[2][c] = a[0][c] + a[1][c] + (g.next() - 0.5) * 1e-14;
                    }
                }
                // Exactly singular: a zero column, or equal rows.
                2 => {
                    let c = case % 3;
                    for row in a.iter_mut() {
                        row[c] = 0.0;
                    }
                }
                3 => a[1] = a[0],
                // Pivot ties (equal magnitudes, both signs) and signed zeros.
                4 => {
                    a[1][0] = -a[0][0];
                    a[2][0] = a[0][0];
                    a[0][1] = -0.0;
                    a[2][2] = 0.0;
                }
                // The IK's matrices: J J^T + lambda^2 I with tiny columns.
                5 => {
                    let lam2 = 2.5e-5;
                    let mut m = [[0.0; 3]; 3];
                    for (r, row) in m.iter_mut().enumerate() {
                        row[r] = lam2;
                    }
                    for _ in 0..4 {
                        let col = [g.next() * 0.1, g.next() * 0.1 - 0.05, g.next() * 1e-9];
                        for r in 0..3 {
                            for c in 0..3 {
                                m[r][c] += col[r] * col[c];
                            }
                        }
                    }
                    a = m;
                }
                _ => {}
            }
            if assert_lu_equal(&a, &b) {
                solved += 1;
            } else {
                none += 1;
            }
        }
        assert!(
            solved > 10000 && none > 3000,
            "{solved} solved, {none} singular"
        );
        // All-zero, identity, and a zero in the last pivot only.
        assert!(!assert_lu_equal(&[[0.0; 3]; 3], &[1.0, 2.0, 3.0]));
        assert!(assert_lu_equal(
            &[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            &[1.0, -2.0, 3.0]
        ));
        assert!(!assert_lu_equal(
            &[[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.0, 1.0, 5.0]],
            &[1.0, 1.0, 1.0]
        ));
    }

    fn allegro() -> Option<Hand> {
        let dir = crate::testutil::shared_data()?;
        Some(crate::testutil::allegro_right(&dir, true))
    }

    #[test]
    fn dls_ik_cycle_skip_changes_nothing() {
        // Outcome (iterations, error bits), final q and the FK left in
        // `data` of the IK with the cycle skip equal, bit for bit, those of
        // running every iteration (the same code with the skip off), from
        // every seed, on targets around the fingers' reach (inside, at the
        // border, outside), on three hands (mimic, prismatic and continuous
        // joints in the test hand). The hand-written LU and Jacobian
        // columns have their own bit-for-bit tests against nalgebra's LU
        // (`lu3_equals_nalgebra_lu_bit_for_bit`) and `point_jacobian`
        // (`kinematics::jacobian_columns_equal_point_jacobian_bits`).
        let mut hands = vec![crate::testutil::test_hand(), r1_hand()];
        hands.extend(allegro());
        let opts = DlsOptions::default();
        let every = DlsOptions {
            skip_cycles: false,
            ..opts
        };
        let mut g = Lcg(99);
        let (mut converged, mut failed, mut cycling) = (0, 0, 0);
        for hand in &hands {
            let mut da = HandData::new(hand);
            let q_mid = hand.q_mid();
            forward_kinematics(hand, &mut da, &q_mid);
            let mut db = da.clone();
            for f in 0..hand.fingers.len() {
                let seeds = dls_seeds(hand, f, 6);
                let base = tip_position(hand, &da, f);
                let range = hand.fingers[f].q_range.clone();
                for k in 0..60 {
                    // Radius from 0 to ~2x the finger's size about its
                    // mid-configuration tip.
                    let scale = 0.2 * (k as f64 / 60.0);
                    let t =
                        base + Vec3::new(g.next() - 0.5, g.next() - 0.5, g.next() - 0.5) * scale;
                    for s in &seeds {
                        let mut qa = q_mid.clone();
                        qa[range.clone()].copy_from_slice(s);
                        let mut qb = qa.clone();
                        let ra = dls_tip_ik(hand, &mut da, f, &t, &mut qa, &every);
                        let rb = dls_tip_ik(hand, &mut db, f, &t, &mut qb, &opts);
                        match (ra, rb) {
                            (
                                DlsOutcome::Converged {
                                    iters: i1,
                                    error: e1,
                                },
                                DlsOutcome::Converged {
                                    iters: i2,
                                    error: e2,
                                },
                            ) => {
                                assert_eq!((i1, e1.to_bits()), (i2, e2.to_bits()));
                                converged += 1;
                            }
                            (
                                DlsOutcome::Failed {
                                    error: e1,
                                    skipped: 0,
                                },
                                DlsOutcome::Failed { error: e2, skipped },
                            ) => {
                                assert_eq!(e1.to_bits(), e2.to_bits());
                                failed += 1;
                                cycling += (skipped > 0) as usize;
                            }
                            other => panic!("{}: finger {f}: {other:?}", hand.name),
                        }
                        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                        assert_eq!(bits(&qa), bits(&qb), "{}: finger {f}: q", hand.name);
                        assert_eq!(da.X_PL, db.X_PL);
                        assert_eq!(da.p_PJ, db.p_PJ);
                        assert_eq!(da.a_P, db.a_P);
                    }
                }
            }
        }
        // Both outcomes and the cycle skip are exercised.
        assert!(
            converged > 200 && failed > 200,
            "{converged} converged, {failed} failed"
        );
        assert!(cycling > 10, "{cycling} failed solves skip a cycle");
    }

    #[test]
    fn planar_2r_ik_round_trips_both_branches() {
        let hand = r1_hand();
        let mut d = HandData::new(&hand);
        for f in 0..2 {
            let ik = Planar2R::new(&hand, f).unwrap();
            let mut solved = 0;
            for k in 1..201 {
                let s = (k as f64 * 0.618034).fract();
                let t = (k as f64 * 0.414214).fract();
                let qa = hand.q_lower[2 * f] + s * (hand.q_upper[2 * f] - hand.q_lower[2 * f]);
                let qb = hand.q_lower[2 * f + 1]
                    + t * (hand.q_upper[2 * f + 1] - hand.q_lower[2 * f + 1]);
                let mut q = vec![0.0; 4];
                q[2 * f] = qa;
                q[2 * f + 1] = qb;
                forward_kinematics(&hand, &mut d, &q);
                let target = tip_position(&hand, &d, f);
                let mut found = false;
                for b in 0..2 {
                    if let IkOutcome::Solved(sol) = ik.solve(&target, b) {
                        let mut q2 = vec![0.0; 4];
                        q2[2 * f] = sol[0];
                        q2[2 * f + 1] = sol[1];
                        forward_kinematics(&hand, &mut d, &q2);
                        assert!((tip_position(&hand, &d, f) - target).norm() < 1e-12);
                        if (sol[0] - qa).abs() < 1e-9 && (sol[1] - qb).abs() < 1e-9 {
                            found = true;
                        }
                    }
                }
                assert!(found, "finger {f}: q = ({qa}, {qb}) not recovered");
                solved += 1;
            }
            assert_eq!(solved, 200);
            // Out of reach.
            assert_eq!(
                ik.solve(&Vec3::new(0.0, 0.2, 0.0), 0),
                IkOutcome::Unreachable
            );
        }
    }

    #[test]
    fn wrapping_into_limits() {
        assert!((wrap_into(-3.0, 0.0, 2.0 * PI).unwrap() - (2.0 * PI - 3.0)).abs() < 1e-12);
        assert_eq!(wrap_into(1.0, 2.0, 3.0), None);
    }
}
