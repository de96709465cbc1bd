//! Candidate grasps as the search sees them: a base pose, a finger
//! configuration and contact set at every object pose, and why others were
//! pruned.

use model::math::{Iso3, Mat3, Vec3};
use serde::Serialize;

/// What a contact is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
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
}

/// One contact of a grasp at one object pose.
#[allow(non_snake_case)]
#[derive(Debug, Clone, PartialEq)]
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
#[derive(Debug, Clone, PartialEq)]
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
#[derive(Debug, Clone, PartialEq)]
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
}

impl PruneReason {
    /// All reasons, in report order.
    pub const ALL: [PruneReason; 8] = [
        PruneReason::PalmObject,
        PruneReason::Unreachable,
        PruneReason::JointLimit,
        PruneReason::FingerObject,
        PruneReason::ContactSetChanged,
        PruneReason::FingerFinger,
        PruneReason::KinematicallyInfeasible,
        PruneReason::StaticallyInfeasible,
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

/// Counts of a candidate generation.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct GenStats {
    /// Base poses considered.
    pub bases: usize,
    /// Candidates considered (base x tip assignment x IK branch).
    pub considered: u64,
    /// Candidates kept.
    pub kept: u64,
    /// Pruned count per reason per pose stage: `pruned[pose][reason]` with
    /// reasons in [`PruneReason::ALL`] order.
    pub pruned: Vec<[u64; 8]>,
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
            self.pruned.resize(pose + 1, [0; 8]);
        }
        self.pruned[pose][i] += n;
    }

    /// Merge another generation's counts.
    pub fn merge(&mut self, o: &GenStats) {
        self.bases += o.bases;
        self.considered += o.considered;
        self.kept += o.kept;
        if self.pruned.len() < o.pruned.len() {
            self.pruned.resize(o.pruned.len(), [0; 8]);
        }
        for (a, b) in self.pruned.iter_mut().zip(&o.pruned) {
            for k in 0..8 {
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
