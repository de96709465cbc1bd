//! The bridge from candidates (hand configurations and contacts) to the
//! matrices of Subproblem 2: an [`Evaluator`] computing, for candidate k at
//! pose I, M_r, g_r (per gravity vertex), J, G, M_B, normals and friction.

use crate::math::{DMat, DVec};
use crate::sub1::{Evaluator, PoseBuf, PoseData, TaskVertices};
use candidates::candidate::{Candidate, ObjectInertia};
use dynamics::{
    contact_jacobian, grasp_matrix, gravity_map, mass_matrix, object_mass_matrix, ContactPoint,
    DynData, Mode,
};
use model::math::Vec3;
use model::{forward_kinematics, Hand, HandData};
use std::borrow::Cow;
use sub2::{ConeKind, FingerStructure, Sub2Instance};

/// Evaluator over a list of candidates of one task.
#[derive(Debug)]
pub struct GraspEvaluator<'a> {
    /// The hand.
    pub hand: &'a Hand,
    /// Candidates.
    pub candidates: &'a [Candidate],
    /// Vertex sets per pose.
    pub vertices: TaskVertices,
    /// Gravity on the fingers per force vertex (m/s^2, W); one entry = fixed gravity.
    pub gravity: Vec<Vec3>,
    /// Object inertial data.
    pub object: ObjectInertia,
    /// Friction coefficient.
    pub mu: f64,
    /// Spatial or planar.
    pub mode: Mode,
    /// Spatial friction cone model.
    pub cone: ConeKind,
    /// Per-coordinate torque weights `w_i` (1 / N m), e.g. `1 / effort_i`:
    /// the program's torques become `w_i tau_i` (objective
    /// `max_i |tau_i| / effort_i`). Applied exactly by a change of variables
    /// `q_dd = W q'_dd`: `M_r -> W M_r W`, `J -> J W`, `g_r -> W g_r`
    /// (W = diag(w)), so Subproblem 2 itself is unchanged. `None`: N m.
    pub joint_weights: Option<Vec<f64>>,
}

/// Per-thread scratch of [`GraspEvaluator::compute_into`]: the kinematic
/// and dynamic work data of one hand and the small vectors of a pose, so a
/// worker allocates them once.
#[derive(Debug, Clone)]
pub struct EvalScratch {
    data: HandData,
    dd: DynData,
    /// Gravity map Y (M x 3).
    y: DMat,
    /// Gravity in P (3).
    gp: DVec,
    contacts: Vec<ContactPoint>,
    p_w: Vec<Vec3>,
}

impl EvalScratch {
    /// Scratch for `hand`.
    pub fn new(hand: &Hand) -> Self {
        EvalScratch {
            data: HandData::new(hand),
            dd: DynData::new(hand),
            y: DMat::zeros(hand.nq(), 3),
            gp: DVec::zeros(3),
            contacts: Vec::new(),
            p_w: Vec::new(),
        }
    }

    /// Whether the scratch is sized for `hand` (every value the functions
    /// read is written first by the forward kinematics and the dynamics
    /// functions, so sizes are all that matter).
    fn fits(&self, hand: &Hand) -> bool {
        self.data.X_PL.len() == hand.links.len()
            && self.data.a_P.len() == hand.joints.len()
            && self.data.q.len() == hand.nq()
    }
}

/// An empty [`PoseData`] to fill.
pub(crate) fn empty_pose_data() -> PoseData {
    PoseData {
        inst: Sub2Instance {
            m_r: DMat::zeros(0, 0),
            j: DMat::zeros(0, 0),
            g: DMat::zeros(0, 0),
            m_b: DMat::zeros(0, 0),
            normals: Vec::new(),
            mu: Vec::new(),
            cone: ConeKind::Exact,
            fingers: None,
        },
        g_r: Vec::new(),
    }
}

impl GraspEvaluator<'_> {
    /// The Subproblem 2 data of candidate `k` at pose `pose`.
    pub fn compute(&self, k: usize, pose: usize) -> PoseData {
        let mut out = empty_pose_data();
        self.compute_into(k, pose, &mut EvalScratch::new(self.hand), &mut out);
        out
    }

    /// The contact Jacobian `j` (unweighted, as the kinematic test needs
    /// it) and the grasp matrix `g` of candidate `k` at `pose`, after its
    /// forward kinematics into `s.data` (`s` remade first if it does not fit
    /// the hand): the kinematic part of [`GraspEvaluator::compute_into`],
    /// shared with the kinematic test so both see the same `J` and `G` bit
    /// for bit.
    pub fn kinematic_matrices_into(
        &self,
        k: usize,
        pose: usize,
        s: &mut EvalScratch,
        j: &mut DMat,
        g: &mut DMat,
    ) {
        let hand = self.hand;
        if !s.fits(hand) {
            *s = EvalScratch::new(hand);
        }
        let cand = &self.candidates[k];
        let pg = &cand.poses[pose];
        forward_kinematics(hand, &mut s.data, &pg.q);
        s.contacts.clear();
        s.contacts.extend(pg.contacts.iter().map(|c| ContactPoint {
            link: c.link,
            p_L: c.p_L,
        }));
        contact_jacobian(
            hand,
            &s.data,
            &mut s.dd,
            &s.contacts,
            self.mode,
            &cand.X_WP.rotation,
            j,
        );
        let com_w = pg.X_WO.transform_point(&self.object.com_o.into()).coords;
        s.p_w.clear();
        s.p_w.extend(pg.contacts.iter().map(|c| c.p_W));
        grasp_matrix(&s.p_w, &com_w, self.mode, g);
    }

    /// [`GraspEvaluator::compute`] into `out`, reusing its buffers and the
    /// scratch `s` (no allocation once their shapes fit): the same
    /// operations on the same inputs, so the same values bit for bit.
    pub fn compute_into(&self, k: usize, pose: usize, s: &mut EvalScratch, out: &mut PoseData) {
        let hand = self.hand;
        let cand = &self.candidates[k];
        let pg = &cand.poses[pose];
        let inst = &mut out.inst;
        // (Also fits `s` to the hand, which the rest relies on.)
        self.kinematic_matrices_into(k, pose, s, &mut inst.j, &mut inst.g);
        let nq = hand.nq();
        mass_matrix(hand, &s.data, &mut s.dd, &mut inst.m_r);
        gravity_map(hand, &s.data, &mut s.dd, &mut s.y);
        let r_pw = cand.X_WP.rotation.inverse();
        out.g_r.truncate(self.gravity.len());
        while out.g_r.len() < self.gravity.len() {
            out.g_r.push(DVec::zeros(nq));
        }
        for (g, gr) in self.gravity.iter().zip(out.g_r.iter_mut()) {
            let gp = r_pw * g;
            s.gp.copy_from_slice(gp.as_slice());
            if gr.len() != nq {
                *gr = DVec::zeros(nq);
            }
            s.y.mul_to(&s.gp, gr);
        }
        object_mass_matrix(
            self.object.mass,
            &self.object.inertia_o,
            &pg.X_WO.rotation,
            self.mode,
            &mut inst.m_b,
        );
        let d = self.mode.force_dim();
        let nc = pg.contacts.len();
        inst.normals.truncate(nc);
        for (i, c) in pg.contacts.iter().enumerate() {
            let n = &c.n_W.as_slice()[..d];
            match inst.normals.get_mut(i) {
                Some(v) if v.len() == d => v.copy_from_slice(n),
                Some(v) => *v = DVec::from_column_slice(n),
                None => inst.normals.push(DVec::from_column_slice(n)),
            }
        }
        inst.mu.clear();
        inst.mu.resize(nc, self.mu);
        inst.cone = self.cone;
        let fs = inst.fingers.get_or_insert_with(|| FingerStructure {
            joints: Vec::new(),
            contact_finger: Vec::new(),
        });
        fs.joints.clear();
        fs.joints
            .extend(hand.fingers.iter().map(|f| f.q_range.len()));
        fs.contact_finger.clear();
        fs.contact_finger
            .extend(pg.contacts.iter().map(|c| c.finger));
        if let Some(w) = &self.joint_weights {
            for (i, &wi) in w.iter().enumerate() {
                inst.m_r.row_mut(i).scale_mut(wi);
                inst.m_r.column_mut(i).scale_mut(wi);
                inst.j.column_mut(i).scale_mut(wi);
                for g in out.g_r.iter_mut() {
                    g[i] *= wi;
                }
            }
        }
    }
}

impl Evaluator for GraspEvaluator<'_> {
    fn n_candidates(&self) -> usize {
        self.candidates.len()
    }

    fn vertices(&self) -> &TaskVertices {
        &self.vertices
    }

    fn pose_data(&self, candidate: usize, pose: usize) -> crate::Result<Cow<'_, PoseData>> {
        Ok(Cow::Owned(self.compute(candidate, pose)))
    }

    fn pose_data_buf<'s>(
        &'s self,
        candidate: usize,
        pose: usize,
        buf: &'s mut PoseBuf,
    ) -> crate::Result<&'s PoseData> {
        let (pd, scratch) = buf.parts(self.hand);
        self.compute_into(candidate, pose, scratch, pd);
        Ok(pd)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solve::planar_evaluator;
    use candidates::planar_gen::generate;

    /// Bit-exact comparison (`Debug` prints the shortest round-trip form of
    /// every float, so distinct values, -0.0 included, print differently).
    fn same_bits(a: &PoseData, b: &PoseData) -> bool {
        format!("{a:?}") == format!("{b:?}")
    }

    /// The paper's Case I on a few base positions: candidates with and
    /// without link-1 vertex contacts (2 to 3 contacts), five poses.
    fn case1_cut() -> (candidates::setup::PlanarSetup, Vec<Candidate>) {
        let path = model::testutil::workspace_root().join("tasks/paper_case1.toml");
        let t = task::Task::from_file(&path).unwrap();
        let mut s = candidates::setup::planar_setup(&t).unwrap();
        // Bases near the optimum (0.0, -0.07) and its neighbours.
        s.problem
            .bases
            .retain(|b| b[0].abs() < 0.011 && (b[1] + 0.07).abs() < 0.011);
        let g = generate(&s.hand, &s.problem, false).unwrap();
        (s, g.candidates)
    }

    #[test]
    fn compute_into_reused_buffers_equals_fresh_compute_bit_for_bit() {
        let (s, cands) = case1_cut();
        assert!(cands.len() >= 20, "{} candidates", cands.len());
        assert!(cands.iter().any(|c| c.poses[0].contacts.len() > 2));
        assert!(cands.iter().any(|c| c.poses[0].contacts.len() == 2));
        let plain = planar_evaluator(&s, &cands);
        let weighted = GraspEvaluator {
            joint_weights: Some(vec![0.5, 2.0, 1.5, 0.25]),
            ..planar_evaluator(&s, &cands)
        };
        // One scratch and one output buffer for everything, visited in an
        // order that changes the number of contacts from call to call.
        let mut scratch = EvalScratch::new(&s.hand);
        let mut out = empty_pose_data();
        let (mut j, mut g) = (DMat::zeros(0, 0), DMat::zeros(0, 0));
        let mut checked = 0;
        for k in (0..cands.len()).rev().chain(0..cands.len()) {
            for pose in [4, 0, 2, 1, 3] {
                for eval in [&plain, &weighted] {
                    let fresh = eval.compute(k, pose);
                    eval.compute_into(k, pose, &mut scratch, &mut out);
                    assert!(same_bits(&fresh, &out), "candidate {k} pose {pose}");
                    checked += 1;
                }
                // The kinematic test's J and G are the unweighted ones.
                plain.kinematic_matrices_into(k, pose, &mut scratch, &mut j, &mut g);
                let fresh = plain.compute(k, pose);
                assert_eq!(format!("{j:?}"), format!("{:?}", fresh.inst.j));
                assert_eq!(format!("{g:?}"), format!("{:?}", fresh.inst.g));
            }
        }
        assert!(checked >= 200);
        // Weighted data differ from plain ones (the weights are applied).
        assert_ne!(plain.compute(0, 0), weighted.compute(0, 0));
    }
}
