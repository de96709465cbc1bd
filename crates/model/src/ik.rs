//! Inverse kinematics of fingertips.
//!
//! - [`Planar2R`]: closed form for planar fingers with two revolute joints
//!   (axes parallel to the palm z axis), both elbow branches.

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::r1_hand;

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
