//! The bridge from candidates (hand configurations and contacts) to the
//! matrices of Subproblem 2: an [`Evaluator`] computing, for candidate k at
//! pose I, M_r, g_r (per gravity vertex), J, G, M_B, normals and friction.

use crate::math::{DMat, DVec};
use crate::sub1::{Evaluator, PoseData, TaskVertices};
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

impl GraspEvaluator<'_> {
    /// The Subproblem 2 data of candidate `k` at pose `pose`.
    pub fn compute(&self, k: usize, pose: usize) -> PoseData {
        let hand = self.hand;
        let cand = &self.candidates[k];
        let pg = &cand.poses[pose];
        let mut data = HandData::new(hand);
        let mut dd = DynData::new(hand);
        forward_kinematics(hand, &mut data, &pg.q);
        let nq = hand.nq();
        let mut m_r = DMat::zeros(nq, nq);
        mass_matrix(hand, &data, &mut dd, &mut m_r);
        let mut y = DMat::zeros(nq, 3);
        gravity_map(hand, &data, &mut dd, &mut y);
        let r_pw = cand.X_WP.rotation.inverse();
        let g_r: Vec<DVec> = self
            .gravity
            .iter()
            .map(|g| {
                let gp = r_pw * g;
                &y * DVec::from_column_slice(gp.as_slice())
            })
            .collect();
        let contacts: Vec<ContactPoint> = pg
            .contacts
            .iter()
            .map(|c| ContactPoint {
                link: c.link,
                p_L: c.p_L,
            })
            .collect();
        let mut j = DMat::zeros(0, 0);
        contact_jacobian(
            hand,
            &data,
            &mut dd,
            &contacts,
            self.mode,
            &cand.X_WP.rotation,
            &mut j,
        );
        let com_w = pg.X_WO.transform_point(&self.object.com_o.into()).coords;
        let p_w: Vec<Vec3> = pg.contacts.iter().map(|c| c.p_W).collect();
        let mut g = DMat::zeros(0, 0);
        grasp_matrix(&p_w, &com_w, self.mode, &mut g);
        let mut m_b = DMat::zeros(0, 0);
        object_mass_matrix(
            self.object.mass,
            &self.object.inertia_o,
            &pg.X_WO.rotation,
            self.mode,
            &mut m_b,
        );
        let d = self.mode.force_dim();
        let normals = pg
            .contacts
            .iter()
            .map(|c| DVec::from_column_slice(&c.n_W.as_slice()[..d]))
            .collect();
        let fingers = Some(FingerStructure {
            joints: hand.fingers.iter().map(|f| f.q_range.len()).collect(),
            contact_finger: pg.contacts.iter().map(|c| c.finger).collect(),
        });
        let mut g_r = g_r;
        if let Some(w) = &self.joint_weights {
            for (i, &wi) in w.iter().enumerate() {
                m_r.row_mut(i).scale_mut(wi);
                m_r.column_mut(i).scale_mut(wi);
                j.column_mut(i).scale_mut(wi);
                for g in g_r.iter_mut() {
                    g[i] *= wi;
                }
            }
        }
        PoseData {
            inst: Sub2Instance {
                m_r,
                j,
                g,
                m_b,
                normals,
                mu: vec![self.mu; pg.contacts.len()],
                cone: self.cone,
                fingers,
            },
            g_r,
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
}
