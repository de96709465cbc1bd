//! graspsynth `dynamics`: the matrices of Subproblem 2 (SPEC §2-§3).
//!
//! - [`mass_matrix`]: the finger inertia matrix M_r (M x M, kg m^2 / kg) by
//!   the composite rigid body algorithm;
//! - [`gravity_torque`] / [`gravity_map`]: g_r = -sum_l m_l J_com,l^T g_vec
//!   (N m), the torque that holds the fingers against gravity;
//! - [`contact_jacobian`]: the stacked contact Jacobian J (L d x M) in W;
//! - [`grasp_matrix`]: G (D x L d), so that G f is the wrench the fingers
//!   apply to the object about its centre of mass;
//! - [`object_mass_matrix`]: M_B (D x D).
//!
//! Spatial mode: D = 6, d = 3. Planar mode: D = 3 (x, y, theta_z), d = 2;
//! the hand must be planar (`Hand::is_planar`) and its palm z axis parallel
//! to W's z axis.
//!
//! All functions work over `(&Hand, &HandData, &mut DynData)` on the
//! configuration of the last `model::forward_kinematics` call and write into
//! caller-owned outputs; none allocates once the outputs have their shape.

pub mod math;

use math::{skew, DMat, DVec, Mat3, Mat6, Rot3, Vec3, Vec6};
use model::{Hand, HandData, JointKind};

/// Spatial (3D) or planar (x, y, theta_z) mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// D = 6 object coordinates, d = 3 force components per contact.
    Spatial,
    /// D = 3 object coordinates (x, y, theta_z), d = 2 force components.
    Planar,
}

impl Mode {
    /// Object coordinates D.
    pub fn dof(self) -> usize {
        match self {
            Mode::Spatial => 6,
            Mode::Planar => 3,
        }
    }

    /// Force components per contact d.
    pub fn force_dim(self) -> usize {
        match self {
            Mode::Spatial => 3,
            Mode::Planar => 2,
        }
    }
}

/// A contact point fixed on a hand link.
#[allow(non_snake_case)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactPoint {
    /// Link index in the hand.
    pub link: usize,
    /// Contact point in the link frame (m).
    pub p_L: Vec3,
}

/// Per-thread scratch of the dynamics functions, preallocated for one hand.
#[derive(Debug, Clone)]
pub struct DynData {
    /// Composite spatial inertia of each link's subtree about the palm origin, in P.
    composite: Vec<Mat6>,
    /// Mass of each link's subtree (kg).
    sub_mass: Vec<f64>,
    /// First mass moment sum m_l c_l of each subtree, in P (kg m).
    sub_moment: Vec<Vec3>,
    /// 3 x M scratch Jacobian.
    jac: DMat,
    /// M x 3 gravity map scratch.
    ymap: DMat,
}

impl DynData {
    /// Scratch sized for `hand`.
    pub fn new(hand: &Hand) -> Self {
        let n = hand.links.len();
        Self {
            composite: vec![Mat6::zeros(); n],
            sub_mass: vec![0.0; n],
            sub_moment: vec![Vec3::zeros(); n],
            jac: DMat::zeros(3, hand.nq()),
            ymap: DMat::zeros(hand.nq(), 3),
        }
    }
}

fn ensure(m: &mut DMat, r: usize, c: usize) {
    if m.nrows() != r || m.ncols() != c {
        *m = DMat::zeros(r, c);
    }
}

/// Spatial inertia about the palm origin, in P, ordering (angular, linear).
fn spatial_inertia(m: f64, c: &Vec3, i_c: &Mat3) -> Mat6 {
    let cx = skew(c);
    let mut s = Mat6::zeros();
    s.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&(i_c + m * cx * cx.transpose()));
    s.fixed_view_mut::<3, 3>(0, 3).copy_from(&(m * cx));
    s.fixed_view_mut::<3, 3>(3, 0)
        .copy_from(&(m * cx.transpose()));
    s.fixed_view_mut::<3, 3>(3, 3)
        .copy_from(&(m * Mat3::identity()));
    s
}

/// Motion subspace of joint `ji` in P, ordering (angular, linear at P's origin).
fn motion_subspace(hand: &Hand, data: &HandData, ji: usize) -> Vec6 {
    let a = data.a_P[ji];
    match hand.joints[ji].kind {
        JointKind::Prismatic => Vec6::new(0.0, 0.0, 0.0, a.x, a.y, a.z),
        _ => {
            let v = data.p_PJ[ji].cross(&a);
            Vec6::new(a.x, a.y, a.z, v.x, v.y, v.z)
        }
    }
}

/// The finger inertia matrix M_r (M x M) by the composite rigid body
/// algorithm, at the configuration of the last FK, into `out`.
/// Mimic joints contribute through their multipliers (M_r = C^T H C).
pub fn mass_matrix(hand: &Hand, data: &HandData, dd: &mut DynData, out: &mut DMat) {
    let nq = hand.nq();
    ensure(out, nq, nq);
    out.fill(0.0);
    for (i, link) in hand.links.iter().enumerate() {
        let r = data.X_PL[i].rotation.to_rotation_matrix();
        let c = data.X_PL[i]
            .transform_point(&link.inertial.p_LC.into())
            .coords;
        let i_c = r.matrix() * link.inertial.I_C * r.matrix().transpose();
        dd.composite[i] = spatial_inertia(link.inertial.mass, &c, &i_c);
    }
    for i in (1..hand.links.len()).rev() {
        let p = hand.links[i].parent.expect("non-palm link has a parent");
        let ci = dd.composite[i];
        dd.composite[p] += ci;
    }
    for (ia, link_a) in hand.links.iter().enumerate().skip(1) {
        let ja = link_a.joint.expect("joint");
        let Some((qa, ca)) = hand.joints[ja].coupling() else {
            continue;
        };
        let f = dd.composite[ia] * motion_subspace(hand, data, ja);
        // Walk from link a up to the palm: joints b that are ancestors-or-self.
        let mut k = ia;
        while let Some(jb) = hand.links[k].joint {
            if let Some((qb, cb)) = hand.joints[jb].coupling() {
                let h = motion_subspace(hand, data, jb).dot(&f) * ca * cb;
                out[(qa, qb)] += h;
                if jb != ja {
                    out[(qb, qa)] += h;
                }
            }
            k = hand.joints[jb].parent;
        }
    }
}

/// The gravity map Y (M x 3) with g_r = Y g_P for a gravity vector g_P
/// (m/s^2) expressed in the palm frame, at the last FK, into `out`.
pub fn gravity_map(hand: &Hand, data: &HandData, dd: &mut DynData, out: &mut DMat) {
    let nq = hand.nq();
    ensure(out, nq, 3);
    out.fill(0.0);
    for (i, link) in hand.links.iter().enumerate() {
        let m = link.inertial.mass;
        dd.sub_mass[i] = m;
        dd.sub_moment[i] = m * data.X_PL[i]
            .transform_point(&link.inertial.p_LC.into())
            .coords;
    }
    for i in (1..hand.links.len()).rev() {
        let p = hand.links[i].parent.expect("parent");
        let (m, mc) = (dd.sub_mass[i], dd.sub_moment[i]);
        dd.sub_mass[p] += m;
        dd.sub_moment[p] += mc;
    }
    for (i, link) in hand.links.iter().enumerate().skip(1) {
        let ji = link.joint.expect("joint");
        let Some((qi, c)) = hand.joints[ji].coupling() else {
            continue;
        };
        let a = data.a_P[ji];
        // g_r,k = -c * sum m (d p_com / d theta) . g
        let row = match hand.joints[ji].kind {
            JointKind::Prismatic => -c * dd.sub_mass[i] * a,
            _ => {
                let x = dd.sub_moment[i] - dd.sub_mass[i] * data.p_PJ[ji];
                -c * a.cross(&x)
            }
        };
        for r in 0..3 {
            out[(qi, r)] += row[r];
        }
    }
}

/// g_r = -sum_l m_l J_com,l^T g_P (N m or N), gravity `g_P` (m/s^2) in the
/// palm frame, at the last FK, into `out` (length M).
#[allow(non_snake_case)]
pub fn gravity_torque(hand: &Hand, data: &HandData, dd: &mut DynData, g_P: &Vec3, out: &mut DVec) {
    let mut y = std::mem::take(&mut dd.ymap);
    gravity_map(hand, data, dd, &mut y);
    if out.len() != hand.nq() {
        *out = DVec::zeros(hand.nq());
    }
    out.gemv(1.0, &y, &DVec::from_column_slice(g_P.as_slice()), 0.0);
    dd.ymap = y;
}

/// Stacked contact Jacobian J (L d x M) in W: rows `c*d..(c+1)*d` map q_dot
/// to the velocity (m/s) of contact point c, expressed in W, for a palm
/// orientation `r_wp` (rotation of P in W). Planar: rows x and y of the
/// world velocity. Uses the last FK.
pub fn contact_jacobian(
    hand: &Hand,
    data: &HandData,
    dd: &mut DynData,
    contacts: &[ContactPoint],
    mode: Mode,
    r_wp: &Rot3,
    out: &mut DMat,
) {
    let d = mode.force_dim();
    let nq = hand.nq();
    ensure(out, contacts.len() * d, nq);
    let r = r_wp.to_rotation_matrix();
    for (ci, c) in contacts.iter().enumerate() {
        model::point_jacobian(hand, data, c.link, &c.p_L, &mut dd.jac);
        for col in 0..nq {
            let v = r * Vec3::new(dd.jac[(0, col)], dd.jac[(1, col)], dd.jac[(2, col)]);
            for row in 0..d {
                out[(ci * d + row, col)] = v[row];
            }
        }
    }
}

/// Grasp matrix G (D x L d): contact c at `p_wc[c]` (m, in W), object centre
/// of mass `p_wo` (m, in W). Spatial block `[I; [p_c - p_o]x]`; planar block
/// rows (fx, fy, z-moment). G f is the wrench (N, N m) on the object.
pub fn grasp_matrix(p_wc: &[Vec3], p_wo: &Vec3, mode: Mode, out: &mut DMat) {
    let d = mode.force_dim();
    ensure(out, mode.dof(), p_wc.len() * d);
    out.fill(0.0);
    for (ci, p) in p_wc.iter().enumerate() {
        let r = p - p_wo;
        let c0 = ci * d;
        match mode {
            Mode::Spatial => {
                let rx = skew(&r);
                for k in 0..3 {
                    out[(k, c0 + k)] = 1.0;
                    for m in 0..3 {
                        out[(3 + k, c0 + m)] = rx[(k, m)];
                    }
                }
            }
            Mode::Planar => {
                out[(0, c0)] = 1.0;
                out[(1, c0 + 1)] = 1.0;
                out[(2, c0)] = -r.y;
                out[(2, c0 + 1)] = r.x;
            }
        }
    }
}

/// Object inertia M_B (D x D): `diag(m I3, R I_com R^T)` spatial, `diag(m, m,
/// I_zz)` planar; mass `m` (kg), inertia about the centre of mass in the
/// object frame `i_com_o` (kg m^2), object orientation in W `r_wo`.
pub fn object_mass_matrix(m: f64, i_com_o: &Mat3, r_wo: &Rot3, mode: Mode, out: &mut DMat) {
    ensure(out, mode.dof(), mode.dof());
    out.fill(0.0);
    let r = r_wo.to_rotation_matrix();
    let i_w = r.matrix() * i_com_o * r.matrix().transpose();
    match mode {
        Mode::Spatial => {
            for k in 0..3 {
                out[(k, k)] = m;
                for l in 0..3 {
                    out[(3 + k, 3 + l)] = i_w[(k, l)];
                }
            }
        }
        Mode::Planar => {
            out[(0, 0)] = m;
            out[(1, 1)] = m;
            out[(2, 2)] = i_w[(2, 2)];
        }
    }
}

#[cfg(test)]
mod tests;
