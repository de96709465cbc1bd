//! Candidate grasps as the search sees them: a base pose, a finger
//! configuration and contact set at every object pose, and why others were
//! pruned.

use model::math::{Iso3, Mat3, Vec3};
use serde::{Deserialize, Serialize};

/// What a contact is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ContactKind {
    /// The fingertip on candidate point `point` of the object.
    Tip {
        /// Index of the contact candidate on the object.
        point: usize,
    },
    /// A non-tip link holding object vertex `vertex` (planar R1 rule).
    Vertex {
        /// Outline vertex index.
        vertex: usize,
    },
    /// A non-tip link touching the object surface (spatial, geometric).
    Surface,
    /// The fingertip ball touching the object where a joint-space sweep
    /// found it (`generation.mode = "sweep"`): the object point comes from
    /// the geometry, not from the sampled candidates. `sample` numbers the
    /// touching configurations of that finger at that palm pose, in sweep order.
    SweptTip {
        /// Number of the sweep's touching configuration (per palm pose and finger).
        sample: usize,
    },
}

impl ContactKind {
    /// Whether this is a fingertip (tip ball) contact, sampled or swept.
    pub fn is_tip(self) -> bool {
        matches!(self, ContactKind::Tip { .. } | ContactKind::SweptTip { .. })
    }
}

/// One contact of a grasp at one object pose.
#[allow(non_snake_case)]
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GraspContact {
    /// Finger index.
    pub finger: usize,
    /// Link index in the hand.
    pub link: usize,
    /// Kind.
    pub kind: ContactKind,
    /// The contact point fixed on the link, in the link frame (m).
    pub p_L: Vec3,
    /// The contact point in W (m).
    pub p_W: Vec3,
    /// Unit contact normal in W, pointing INTO the object (the direction of
    /// the normal force the finger applies to the object).
    pub n_W: Vec3,
    /// The contact point in the object frame (m).
    pub p_O: Vec3,
}

/// A grasp at one object pose.
#[allow(non_snake_case)]
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PoseGrasp {
    /// Joint coordinates (rad or m), length M.
    pub q: Vec<f64>,
    /// Contacts, finger by finger, tip first then links palm to tip.
    pub contacts: Vec<GraspContact>,
    /// Pose of the object frame in W.
    pub X_WO: Iso3,
}

/// A candidate grasp C_r with its configuration C_kI at every pose B_I of S_B.
#[allow(non_snake_case)]
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Candidate {
    /// Index of the base pose in the task's list.
    pub base_index: usize,
    /// Pose of the palm in W.
    pub X_WP: Iso3,
    /// Tip contact candidate per finger.
    pub tips: Vec<usize>,
    /// IK branch per finger.
    pub branches: Vec<u8>,
    /// The grasp at every pose of S_B (same order as the task's poses).
    pub poses: Vec<PoseGrasp>,
}

impl Candidate {
    /// Number of contacts per finger at the reference pose (pose 0).
    pub fn contacts_per_finger(&self, n_fingers: usize) -> Vec<usize> {
        let mut n = vec![0; n_fingers];
        if let Some(p) = self.poses.first() {
            for c in &p.contacts {
                n[c.finger] += 1;
            }
        }
        n
    }
}

/// Group candidates that are one grasp (issue 11, `search.distinct =
/// "contacts"`): same base pose and the same contacts at the reference pose
/// (pose 0) — same fingers and links in the same order, same tip candidate
/// points and vertices, and each surface or swept-tip contact's object point within
/// `tol` (m) of the group's first member's. Returns a group id per
/// candidate; ids are numbered in order of first appearance, so the result
/// is deterministic. Candidates without poses are each their own group.
pub fn grasp_groups(cands: &[Candidate], tol: f64) -> Vec<u32> {
    use std::collections::HashMap;
    type Key = (usize, Vec<(usize, usize, u8, usize)>);
    // Per discrete key: (group id, surface object points of its first member).
    let mut seen: HashMap<Key, Vec<(u32, Vec<Vec3>)>> = HashMap::new();
    let mut next = 0u32;
    let mut out = Vec::with_capacity(cands.len());
    for c in cands {
        let Some(p) = c.poses.first() else {
            out.push(next);
            next += 1;
            continue;
        };
        let mut key = Vec::with_capacity(p.contacts.len());
        let mut surf = Vec::new();
        for k in &p.contacts {
            let (kind, idx) = match k.kind {
                ContactKind::Tip { point } => (0, point),
                ContactKind::Vertex { vertex } => (1, vertex),
                ContactKind::Surface => {
                    surf.push(k.p_O);
                    (2, 0)
                }
                // A swept tip's point comes from the geometry: the same
                // grasp when it lies within `tol`, like a link contact.
                ContactKind::SweptTip { .. } => {
                    surf.push(k.p_O);
                    (3, 0)
                }
            };
            key.push((k.finger, k.link, kind, idx));
        }
        let list = seen.entry((c.base_index, key)).or_default();
        let hit = list
            .iter()
            .find(|(_, ps)| ps.iter().zip(&surf).all(|(a, b)| (a - b).norm() <= tol));
        match hit {
            Some((g, _)) => out.push(*g),
            None => {
                list.push((next, surf));
                out.push(next);
                next += 1;
            }
        }
    }
    out
}

/// Why a candidate was pruned before Subproblem 2 (or by its kinematic test).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PruneReason {
    /// The palm intersects the object.
    PalmObject,
    /// A fingertip cannot reach its contact point.
    Unreachable,
    /// The IK solution of the branch violates a joint limit.
    JointLimit,
    /// A finger link penetrates the object beyond its contacts.
    FingerObject,
    /// The contact set at this pose differs from the one at B_r.
    ContactSetChanged,
    /// Links of different fingers cross.
    FingerFinger,
    /// The required acceleration cannot be generated (G^T a not in the range of J).
    KinematicallyInfeasible,
    /// Subproblem 2 infeasible for some vertex (forces cannot be balanced within friction).
    StaticallyInfeasible,
    /// Some pose and vertex pair needs more than a joint's URDF effort
    /// limit, even with the best force distribution (`search.effort_limits`).
    EffortLimit,
}

impl PruneReason {
    /// Number of reasons.
    pub const COUNT: usize = 9;

    /// All reasons, in report order.
    pub const ALL: [PruneReason; PruneReason::COUNT] = [
        PruneReason::PalmObject,
        PruneReason::Unreachable,
        PruneReason::JointLimit,
        PruneReason::FingerObject,
        PruneReason::ContactSetChanged,
        PruneReason::FingerFinger,
        PruneReason::KinematicallyInfeasible,
        PruneReason::StaticallyInfeasible,
        PruneReason::EffortLimit,
    ];

    /// snake_case name (as in reports and CSV).
    pub fn name(self) -> &'static str {
        match self {
            PruneReason::PalmObject => "palm_object",
            PruneReason::Unreachable => "unreachable",
            PruneReason::JointLimit => "joint_limit",
            PruneReason::FingerObject => "finger_object",
            PruneReason::ContactSetChanged => "contact_set_changed",
            PruneReason::FingerFinger => "finger_finger",
            PruneReason::KinematicallyInfeasible => "kinematically_infeasible",
            PruneReason::StaticallyInfeasible => "statically_infeasible",
            PruneReason::EffortLimit => "effort_limit",
        }
    }
}

/// A pruned candidate: which one, first failing check, where.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PruneRecord {
    /// Base pose index.
    pub base_index: usize,
    /// Tip contact candidate per finger.
    pub tips: Vec<usize>,
    /// IK branch per finger.
    pub branches: Vec<u8>,
    /// First failing check.
    pub reason: PruneReason,
    /// Pose index (into the task's poses) where it failed.
    pub pose: usize,
    /// Offending link(s) or finger, by name.
    pub detail: String,
}

impl PruneRecord {
    /// The record of candidate `c` pruned for `reason` at pose `pose`.
    pub fn of(c: &Candidate, reason: PruneReason, pose: usize, detail: String) -> Self {
        PruneRecord {
            base_index: c.base_index,
            tips: c.tips.clone(),
            branches: c.branches.clone(),
            reason,
            pose,
            detail,
        }
    }
}

/// Counts of a candidate generation.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct GenStats {
    /// Base poses considered.
    pub bases: usize,
    /// Candidates considered (base x tip assignment x IK branch).
    pub considered: u64,
    /// Candidates kept.
    pub kept: u64,
    /// Pruned count per reason per pose stage: `pruned[pose][reason]` with
    /// reasons in [`PruneReason::ALL`] order.
    pub pruned: Vec<[u64; PruneReason::COUNT]>,
}

impl GenStats {
    /// Total pruned for a reason over all poses.
    pub fn total(&self, r: PruneReason) -> u64 {
        let i = PruneReason::ALL
            .iter()
            .position(|x| *x == r)
            .expect("reason");
        self.pruned.iter().map(|p| p[i]).sum()
    }

    /// Record a pruned candidate.
    pub fn add(&mut self, pose: usize, r: PruneReason, n: u64) {
        let i = PruneReason::ALL
            .iter()
            .position(|x| *x == r)
            .expect("reason");
        if self.pruned.len() <= pose {
            self.pruned.resize(pose + 1, [0; PruneReason::COUNT]);
        }
        self.pruned[pose][i] += n;
    }

    /// Merge another generation's counts.
    pub fn merge(&mut self, o: &GenStats) {
        self.bases += o.bases;
        self.considered += o.considered;
        self.kept += o.kept;
        if self.pruned.len() < o.pruned.len() {
            self.pruned.resize(o.pruned.len(), [0; PruneReason::COUNT]);
        }
        for (a, b) in self.pruned.iter_mut().zip(&o.pruned) {
            for k in 0..PruneReason::COUNT {
                a[k] += b[k];
            }
        }
    }
}

/// Object inertial data for M_B.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObjectInertia {
    /// Mass (kg).
    pub mass: f64,
    /// Centre of mass in the object frame (m).
    pub com_o: Vec3,
    /// Inertia about the centre of mass, object frame (kg m^2).
    pub inertia_o: Mat3,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cand(base: usize, tips: &[usize], surf: &[(usize, f64)], branch: u8) -> Candidate {
        let mut contacts: Vec<GraspContact> = tips
            .iter()
            .enumerate()
            .map(|(f, &p)| GraspContact {
                finger: f,
                link: 10 + f,
                kind: ContactKind::Tip { point: p },
                p_L: Vec3::zeros(),
                p_W: Vec3::zeros(),
                n_W: Vec3::z(),
                p_O: Vec3::new(p as f64, 0.0, 0.0),
            })
            .collect();
        for &(link, x) in surf {
            contacts.push(GraspContact {
                finger: 0,
                link,
                kind: ContactKind::Surface,
                p_L: Vec3::zeros(),
                p_W: Vec3::zeros(),
                n_W: Vec3::z(),
                p_O: Vec3::new(x, 0.0, 0.0),
            });
        }
        Candidate {
            base_index: base,
            X_WP: Iso3::identity(),
            tips: tips.to_vec(),
            branches: vec![branch; tips.len()],
            poses: vec![PoseGrasp {
                q: vec![],
                contacts,
                X_WO: Iso3::identity(),
            }],
        }
    }

    #[test]
    fn groups_join_branches_with_the_same_contacts_only() {
        let cs = vec![
            cand(0, &[1, 2], &[], 0),           // 0: group 0
            cand(0, &[1, 2], &[], 1),           // other branch: group 0
            cand(1, &[1, 2], &[], 0),           // other base: group 1
            cand(0, &[2, 1], &[], 0),           // tips swapped: group 2
            cand(0, &[1, 2], &[(3, 0.010)], 0), // with a link contact: group 3
            cand(0, &[1, 2], &[(3, 0.013)], 1), // same link, 3 mm away: group 3
            cand(0, &[1, 2], &[(3, 0.017)], 2), // 7 mm from group 3's: group 4
            cand(0, &[1, 2], &[(4, 0.010)], 3), // other link: group 5
        ];
        assert_eq!(grasp_groups(&cs, 0.005), vec![0, 0, 1, 2, 3, 3, 4, 5]);
        assert_eq!(grasp_groups(&cs, 0.0), vec![0, 0, 1, 2, 3, 4, 5, 6]);
    }
}
