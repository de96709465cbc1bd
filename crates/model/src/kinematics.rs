//! Forward kinematics and Jacobians, as functions over (model, data).
//!
//! Everything is expressed in the palm frame P. Positional Jacobians map
//! q_dot to the velocity of a point in P (m/s per rad/s or m/s per m/s);
//! angular Jacobians map q_dot to the link's angular velocity in P.

use crate::hand::{Hand, JointKind};
use crate::math::{DMat, Iso3, Rot3, Vec3};

/// Per-thread scratch of a hand: link poses and joint axes for the last
/// configuration given to [`forward_kinematics`]. Preallocated by
/// [`HandData::new`]; no call allocates afterwards.
#[allow(non_snake_case)]
#[derive(Debug, Clone)]
pub struct HandData {
    /// Pose of every link frame L in the palm frame P.
    pub X_PL: Vec<Iso3>,
    /// Unit axis of every joint, in P (zero for fixed/locked joints is NOT
    /// used: check the joint's coordinate).
    pub a_P: Vec<Vec3>,
    /// Origin of every joint frame in P (m).
    pub p_PJ: Vec<Vec3>,
    /// Position of every joint (rad or m).
    pub joint_pos: Vec<f64>,
    /// The configuration (q) the data was computed for.
    pub q: Vec<f64>,
}

impl HandData {
    /// Scratch sized for `hand`, at q = 0 (call [`forward_kinematics`]).
    pub fn new(hand: &Hand) -> Self {
        let mut d = Self {
            X_PL: vec![Iso3::identity(); hand.links.len()],
            a_P: vec![Vec3::zeros(); hand.joints.len()],
            p_PJ: vec![Vec3::zeros(); hand.joints.len()],
            joint_pos: vec![0.0; hand.joints.len()],
            q: vec![0.0; hand.nq()],
        };
        let q = vec![0.0; hand.nq()];
        forward_kinematics(hand, &mut d, &q);
        d
    }
}

/// Compute the pose of every link for configuration `q` (length M).
pub fn forward_kinematics(hand: &Hand, data: &mut HandData, q: &[f64]) {
    update_links(hand, data, q, 1..hand.links.len());
}

/// The FK recursion over `links` (each after its parent): `data.q = q`, the
/// palm's pose, then [`update_link`] of each link in order.
#[inline]
fn update_links(
    hand: &Hand,
    data: &mut HandData,
    q: &[f64],
    links: impl IntoIterator<Item = usize>,
) {
    assert_eq!(q.len(), hand.nq(), "q has the wrong length");
    data.q.copy_from_slice(q);
    data.X_PL[0] = Iso3::identity();
    for i in links {
        update_link(hand, data, q, i);
    }
}

/// [`forward_kinematics`] restricted to the links on the path from the palm
/// to finger `finger`'s tip link (the tip link and its ancestors): their
/// poses, joint axes, origins and positions are exactly (bit for bit) those
/// of a full FK at `q`; other links keep what the previous FK left. Enough
/// for the finger's tip position and tip Jacobians ([`point_jacobian`] of
/// the tip link walks the same path); a finger's IK uses it to skip the
/// other fingers. `data.q` is set to `q`. No allocation.
pub fn forward_kinematics_finger(hand: &Hand, data: &mut HandData, q: &[f64], finger: usize) {
    // The path tip -> palm (exclusive), on the stack; chains are short.
    const MAX_DEPTH: usize = 64;
    let mut path = [0usize; MAX_DEPTH];
    let mut n = 0;
    let mut k = hand.fingers[finger].tip_link;
    while k != 0 {
        if n == MAX_DEPTH {
            // Deeper than any real hand: fall back to the full FK.
            forward_kinematics(hand, data, q);
            return;
        }
        path[n] = k;
        n += 1;
        k = hand.links[k].parent.expect("non-palm link has a parent");
    }
    update_links(hand, data, q, path[..n].iter().rev().copied());
}

/// `links` and all their ancestors (the palm, link 0, excluded), sorted
/// and without repeats: parents come before children (link indices
/// increase down the tree), the order [`forward_kinematics_links`] needs.
pub fn with_ancestors(hand: &Hand, links: &[usize]) -> Vec<usize> {
    let mut out = Vec::new();
    for &l in links {
        let mut k = l;
        while k != 0 {
            out.push(k);
            k = hand.links[k].parent.expect("non-palm link has a parent");
        }
    }
    out.sort_unstable();
    out.dedup();
    out
}

/// [`forward_kinematics`] restricted to `links`, a list from
/// [`with_ancestors`]: their poses, and the axes, origins and positions of
/// their joints, are exactly (bit for bit) those of a full FK at `q`
/// (each link's update reads only its parent's pose); other links keep
/// what the previous FK left. `data.q` is set to `q`. No allocation.
pub fn forward_kinematics_links(hand: &Hand, data: &mut HandData, q: &[f64], links: &[usize]) {
    update_links(hand, data, q, links.iter().copied());
}

/// One link of the FK recursion (its parent already updated).
#[inline]
fn update_link(hand: &Hand, data: &mut HandData, q: &[f64], i: usize) {
    let ji = hand.links[i].joint.expect("non-palm link has a joint");
    let j = &hand.joints[ji];
    let x_pj = data.X_PL[j.parent] * j.X_PJ;
    let v = j.position(q);
    data.joint_pos[ji] = v;
    data.p_PJ[ji] = x_pj.translation.vector;
    data.a_P[ji] = x_pj.rotation * j.axis;
    let motion = match j.kind {
        JointKind::Revolute | JointKind::Continuous => Iso3::from_parts(
            nalgebra::Translation3::identity(),
            Rot3::from_scaled_axis(j.axis * v),
        ),
        JointKind::Prismatic => {
            Iso3::from_parts(nalgebra::Translation3::from(j.axis * v), Rot3::identity())
        }
        JointKind::Fixed => Iso3::identity(),
    };
    data.X_PL[i] = x_pj * motion;
}

/// Position in P of point `p_L` fixed on `link` (m), from the last FK.
#[allow(non_snake_case)]
pub fn point_position(data: &HandData, link: usize, p_L: &Vec3) -> Vec3 {
    data.X_PL[link].transform_point(&(*p_L).into()).coords
}

/// Calls `f(joint, coordinate, coefficient)` for every moving joint from
/// `link` up to the palm, with the coordinate that drives it and its
/// coupling coefficient (mimic joints: the multiplier).
fn for_each_driving_joint(hand: &Hand, link: usize, mut f: impl FnMut(usize, usize, f64)) {
    let mut k = link;
    while let Some(ji) = hand.links[k].joint {
        let j = &hand.joints[ji];
        if let Some((qi, c)) = j.coupling() {
            f(ji, qi, c);
        }
        k = j.parent;
    }
}

/// Positional Jacobian (3 x M) of point `p_L` fixed on `link`, written into
/// `out` (resized only if its shape is wrong). Uses the last FK.
#[allow(non_snake_case)]
pub fn point_jacobian(hand: &Hand, data: &HandData, link: usize, p_L: &Vec3, out: &mut DMat) {
    let p = point_position(data, link, p_L);
    ensure_shape(out, 3, hand.nq());
    out.fill(0.0);
    for_each_driving_joint(hand, link, |ji, qi, c| {
        let a = data.a_P[ji];
        let col = match hand.joints[ji].kind {
            JointKind::Prismatic => a,
            _ => a.cross(&(p - data.p_PJ[ji])),
        };
        for r in 0..3 {
            out[(r, qi)] += c * col[r];
        }
    });
}

/// Columns `start..start + out.len()` of [`point_jacobian`], bit for bit
/// (the same sums in the same order), one `[x, y, z]` per column: what a
/// finger's IK reads, without zeroing and indexing a 3 x M matrix. Uses the
/// last FK.
#[allow(non_snake_case)]
pub fn point_jacobian_columns(
    hand: &Hand,
    data: &HandData,
    link: usize,
    p_L: &Vec3,
    start: usize,
    out: &mut [[f64; 3]],
) {
    let p = point_position(data, link, p_L);
    for c in out.iter_mut() {
        *c = [0.0; 3];
    }
    let end = start + out.len();
    for_each_driving_joint(hand, link, |ji, qi, c| {
        if qi < start || qi >= end {
            return;
        }
        let a = data.a_P[ji];
        let col = match hand.joints[ji].kind {
            JointKind::Prismatic => a,
            _ => a.cross(&(p - data.p_PJ[ji])),
        };
        let o = &mut out[qi - start];
        for r in 0..3 {
            o[r] += c * col[r];
        }
    });
}

/// Angular Jacobian (3 x M) of `link`, written into `out`. Uses the last FK.
pub fn angular_jacobian(hand: &Hand, data: &HandData, link: usize, out: &mut DMat) {
    ensure_shape(out, 3, hand.nq());
    out.fill(0.0);
    for_each_driving_joint(hand, link, |ji, qi, c| {
        if hand.joints[ji].kind != JointKind::Prismatic {
            let a = data.a_P[ji];
            for r in 0..3 {
                out[(r, qi)] += c * a[r];
            }
        }
    });
}

/// Centre of mass of `link` in P (m), from the last FK.
pub fn com_position(hand: &Hand, data: &HandData, link: usize) -> Vec3 {
    point_position(data, link, &hand.links[link].inertial.p_LC)
}

/// Jacobian (3 x M) of the centre of mass of `link`, into `out`.
pub fn com_jacobian(hand: &Hand, data: &HandData, link: usize, out: &mut DMat) {
    let c = hand.links[link].inertial.p_LC;
    point_jacobian(hand, data, link, &c, out)
}

/// Position in P of a finger's tip point (m), from the last FK.
pub fn tip_position(hand: &Hand, data: &HandData, finger: usize) -> Vec3 {
    let f = &hand.fingers[finger];
    point_position(data, f.tip_link, &f.p_LT)
}

fn ensure_shape(m: &mut DMat, r: usize, c: usize) {
    if m.nrows() != r || m.ncols() != c {
        *m = DMat::zeros(r, c);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::{r1_hand, spread_configs, test_hand};

    fn configs(hand: &Hand, n: usize) -> Vec<Vec<f64>> {
        spread_configs(hand, n, [7, 13, 0], 0.61803)
    }

    #[test]
    fn finger_fk_matches_full_fk_on_the_path() {
        for hand in [test_hand(), r1_hand()] {
            let mut full = HandData::new(&hand);
            let mut part = HandData::new(&hand);
            let mut ja = DMat::zeros(0, 0);
            let mut jb = DMat::zeros(0, 0);
            for q in configs(&hand, 12) {
                forward_kinematics(&hand, &mut full, &q);
                for (f, fi) in hand.fingers.iter().enumerate() {
                    forward_kinematics_finger(&hand, &mut part, &q, f);
                    let mut k = fi.tip_link;
                    while k != 0 {
                        assert_eq!(part.X_PL[k], full.X_PL[k], "link {k}");
                        let j = hand.links[k].joint.unwrap();
                        assert_eq!(part.p_PJ[j], full.p_PJ[j]);
                        assert_eq!(part.a_P[j], full.a_P[j]);
                        k = hand.links[k].parent.unwrap();
                    }
                    point_jacobian(&hand, &full, fi.tip_link, &fi.p_LT, &mut ja);
                    point_jacobian(&hand, &part, fi.tip_link, &fi.p_LT, &mut jb);
                    assert_eq!(ja, jb, "finger {f}: tip Jacobian");
                    assert_eq!(part.q, q);
                }
            }
        }
    }

    #[test]
    fn link_fk_matches_full_fk_on_the_closure() {
        // Every single link and a few link sets: the closure holds each
        // link's ancestors (and nothing else), and the restricted FK gives
        // the full FK's poses, axes, origins and positions bit for bit
        // there, starting from stale data (another configuration).
        for hand in [test_hand(), r1_hand()] {
            let n = hand.links.len();
            let mut sets: Vec<Vec<usize>> = (0..n).map(|l| vec![l]).collect();
            sets.push((0..n).rev().collect());
            sets.push(vec![n - 1, 1, n - 1]);
            let mut full = HandData::new(&hand);
            let mut part = HandData::new(&hand);
            let qs = configs(&hand, 6);
            let mut compared = 0;
            for set in &sets {
                let links = with_ancestors(&hand, set);
                assert!(links.windows(2).all(|w| w[0] < w[1]));
                for (l, link) in hand.links.iter().enumerate().skip(1) {
                    let needed = set.iter().any(|&s| {
                        let mut k = s;
                        while k != 0 && k != l {
                            k = hand.links[k].parent.unwrap();
                        }
                        k == l
                    });
                    assert_eq!(links.contains(&l), needed, "link {l} ({})", link.name);
                }
                for (i, q) in qs.iter().enumerate() {
                    forward_kinematics(&hand, &mut part, &qs[(i + 1) % qs.len()]);
                    forward_kinematics(&hand, &mut full, q);
                    forward_kinematics_links(&hand, &mut part, q, &links);
                    assert_eq!(part.q, *q);
                    for &l in &links {
                        assert_eq!(part.X_PL[l], full.X_PL[l], "link {l}");
                        let j = hand.links[l].joint.unwrap();
                        assert_eq!(part.p_PJ[j], full.p_PJ[j]);
                        assert_eq!(part.a_P[j], full.a_P[j]);
                        assert_eq!(part.joint_pos[j].to_bits(), full.joint_pos[j].to_bits());
                        compared += 1;
                    }
                }
            }
            assert!(compared > 50);
        }
    }

    #[test]
    fn jacobian_columns_equal_point_jacobian_bits() {
        // Every link, several points, every column window (the fingers'
        // ranges, the whole q, an empty one), against the 3 x M matrix.
        for hand in [test_hand(), r1_hand()] {
            let mut d = HandData::new(&hand);
            let mut jm = DMat::zeros(0, 0);
            let nq = hand.nq();
            let mut windows: Vec<(usize, usize)> = hand
                .fingers
                .iter()
                .map(|f| (f.q_range.start, f.q_range.len()))
                .collect();
            windows.extend([(0, nq), (1, nq - 1), (nq, 0)]);
            let mut compared = 0;
            for q in spread_configs(&hand, 9, [5, 11, 3], 0.7548) {
                forward_kinematics(&hand, &mut d, &q);
                for link in 0..hand.links.len() {
                    for p_l in [
                        Vec3::zeros(),
                        Vec3::new(0.011, -0.007, 0.013),
                        Vec3::new(-0.03, 0.0, 0.02),
                    ] {
                        point_jacobian(&hand, &d, link, &p_l, &mut jm);
                        for &(start, len) in &windows {
                            let mut cols = vec![[f64::NAN; 3]; len];
                            point_jacobian_columns(&hand, &d, link, &p_l, start, &mut cols);
                            for (k, col) in cols.iter().enumerate() {
                                for r in 0..3 {
                                    assert_eq!(
                                        col[r].to_bits(),
                                        jm[(r, start + k)].to_bits(),
                                        "link {link} column {} row {r}",
                                        start + k
                                    );
                                    compared += 1;
                                }
                            }
                        }
                    }
                }
            }
            assert!(compared > 100);
        }
    }

    fn check_jacobians(hand: &Hand) {
        let mut d = HandData::new(hand);
        let mut jp = DMat::zeros(3, hand.nq());
        let mut jw = DMat::zeros(3, hand.nq());
        let h = 1e-6;
        for q in configs(hand, 5) {
            for link in 0..hand.links.len() {
                let p_l = Vec3::new(0.011, -0.007, 0.013);
                forward_kinematics(hand, &mut d, &q);
                point_jacobian(hand, &d, link, &p_l, &mut jp);
                angular_jacobian(hand, &d, link, &mut jw);
                for c in 0..hand.nq() {
                    let mut qp = q.clone();
                    qp[c] += h;
                    forward_kinematics(hand, &mut d, &qp);
                    let (pp, rp) = (point_position(&d, link, &p_l), d.X_PL[link].rotation);
                    let mut qm = q.clone();
                    qm[c] -= h;
                    forward_kinematics(hand, &mut d, &qm);
                    let (pm, rm) = (point_position(&d, link, &p_l), d.X_PL[link].rotation);
                    let v_fd = (pp - pm) / (2.0 * h);
                    let w_fd = (rp * rm.inverse()).scaled_axis() / (2.0 * h);
                    for r in 0..3 {
                        assert!(
                            (jp[(r, c)] - v_fd[r]).abs() < 1e-7,
                            "link {link} col {c}: J {} vs fd {}",
                            jp[(r, c)],
                            v_fd[r]
                        );
                        assert!((jw[(r, c)] - w_fd[r]).abs() < 1e-7);
                    }
                }
            }
        }
    }

    #[test]
    fn jacobians_match_finite_differences_test_hand() {
        check_jacobians(&test_hand());
    }

    #[test]
    fn jacobians_match_finite_differences_r1() {
        check_jacobians(&r1_hand());
    }

    #[test]
    fn r1_tip_position_is_trigonometry() {
        let hand = r1_hand();
        assert_eq!(
            hand.q_names,
            ["f1_joint1", "f1_joint2", "f2_joint1", "f2_joint2"]
        );
        let mut d = HandData::new(&hand);
        let q = [2.2, -0.9, 0.4, 1.3];
        forward_kinematics(&hand, &mut d, &q);
        let l = 0.05;
        let t1 = tip_position(&hand, &d, 0);
        let e1 = Vec3::new(
            -0.005 + l * q[0].cos() + l * (q[0] + q[1]).cos(),
            0.005 + l * q[0].sin() + l * (q[0] + q[1]).sin(),
            0.0,
        );
        assert!((t1 - e1).norm() < 1e-12, "{t1} vs {e1}");
        let t2 = tip_position(&hand, &d, 1);
        let e2 = Vec3::new(
            0.005 + l * q[2].cos() + l * (q[2] + q[3]).cos(),
            0.005 + l * q[2].sin() + l * (q[2] + q[3]).sin(),
            0.0,
        );
        assert!((t2 - e2).norm() < 1e-12);
        assert!(hand.is_planar());
        assert!(!test_hand().is_planar());
    }

    #[test]
    fn mimic_adds_no_coordinate_and_couples() {
        let hand = test_hand();
        // a_j1, a_j2 (a_j3 mimics a_j2), b_slide, b_j2, b_j3; cam_tilt locked.
        assert_eq!(hand.q_names, ["a_j1", "a_j2", "b_slide", "b_j2", "b_j3"]);
        assert_eq!(hand.fingers[0].q_range, 0..2);
        assert_eq!(hand.fingers[1].q_range, 2..5);
        let j3 = hand.joints.iter().find(|j| j.name == "a_j3").unwrap();
        assert!((j3.position(&[0.0, 0.5, 0.0, 0.0, 0.0]) - (0.7 * 0.5 + 0.1)).abs() < 1e-15);
        let cam = hand.joints.iter().find(|j| j.name == "cam_tilt").unwrap();
        // Locked at 0 clamped into [0.2, 0.5].
        assert_eq!(cam.coord, crate::JointCoord::Locked { value: 0.2 });
        assert!(hand.warnings.iter().any(|w| w.contains("cam_tilt")));
        assert!(hand
            .warnings
            .iter()
            .any(|w| w.contains("massless") && w.contains("mount")));
    }

    #[test]
    fn parents_precede_children() {
        for hand in [test_hand(), r1_hand()] {
            for (i, p) in hand.parents().iter().enumerate() {
                match p {
                    None => assert_eq!(i, 0),
                    Some(p) => assert!(*p < i),
                }
            }
        }
    }
}
