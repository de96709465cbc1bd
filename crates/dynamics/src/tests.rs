//! Invariants and closed forms for the dynamics (Pinocchio-style checks).

use super::*;
use model::testutil::{r1_hand, shared_data, spread_configs, test_hand};
use model::{angular_jacobian, com_position, forward_kinematics, point_jacobian};

fn configs(hand: &Hand, n: usize) -> Vec<Vec<f64>> {
    spread_configs(hand, n, [5, 11, 3], 0.7548776662)
}

/// M_r from its definition: sum_l m J_v^T J_v + J_w^T I_P J_w.
fn mass_matrix_by_energy(hand: &Hand, data: &HandData) -> DMat {
    let nq = hand.nq();
    let mut m = DMat::zeros(nq, nq);
    let mut jv = DMat::zeros(3, nq);
    let mut jw = DMat::zeros(3, nq);
    for (i, l) in hand.links.iter().enumerate() {
        point_jacobian(hand, data, i, &l.inertial.p_LC, &mut jv);
        angular_jacobian(hand, data, i, &mut jw);
        let r = data.X_PL[i].rotation.to_rotation_matrix();
        let ip = r.matrix() * l.inertial.I_C * r.matrix().transpose();
        let ipd = DMat::from_column_slice(3, 3, ip.as_slice());
        m += l.inertial.mass * jv.transpose() * &jv + jw.transpose() * ipd * &jw;
    }
    m
}

fn potential(hand: &Hand, data: &HandData, g: &Vec3) -> f64 {
    (0..hand.links.len())
        .map(|i| -hand.links[i].inertial.mass * g.dot(&com_position(hand, data, i)))
        .sum()
}

fn hands() -> Vec<Hand> {
    let mut v = vec![test_hand(), r1_hand()];
    if let Some(d) = shared_data() {
        let opts = model::LoadOptions::default();
        v.push(model::testutil::allegro_right(&d, false));
        v.push(model::load_hand(&d.join("hands/barrett/bhand_model.urdf"), &opts).unwrap());
    }
    v
}

#[test]
fn crba_equals_energy_definition_and_is_spd() {
    for hand in hands() {
        let mut d = HandData::new(&hand);
        let mut dd = DynData::new(&hand);
        let mut m = DMat::zeros(0, 0);
        for q in configs(&hand, 6) {
            forward_kinematics(&hand, &mut d, &q);
            mass_matrix(&hand, &d, &mut dd, &mut m);
            let e = mass_matrix_by_energy(&hand, &d);
            let scale = e.amax();
            assert!(
                (&m - &e).amax() < 1e-12 * scale.max(1e-9),
                "{}: {m} vs {e}",
                hand.name
            );
            assert!((&m - m.transpose()).amax() < 1e-15 * scale.max(1e-9));
            let eig = m.clone().symmetric_eigen().eigenvalues;
            assert!(
                eig.min() > 0.0,
                "{}: M_r not positive definite: {eig}",
                hand.name
            );
        }
    }
}

#[test]
fn gravity_torque_is_potential_gradient() {
    let g = Vec3::new(0.3, -9.81, -1.2);
    for hand in hands() {
        let mut d = HandData::new(&hand);
        let mut dd = DynData::new(&hand);
        let mut gr = DVec::zeros(0);
        let h = 1e-6;
        for q in configs(&hand, 4) {
            forward_kinematics(&hand, &mut d, &q);
            gravity_torque(&hand, &d, &mut dd, &g, &mut gr);
            for k in 0..hand.nq() {
                let mut qp = q.clone();
                qp[k] += h;
                forward_kinematics(&hand, &mut d, &qp);
                let vp = potential(&hand, &d, &g);
                let mut qm = q.clone();
                qm[k] -= h;
                forward_kinematics(&hand, &mut d, &qm);
                let vm = potential(&hand, &d, &g);
                let fd = (vp - vm) / (2.0 * h);
                assert!(
                    (gr[k] - fd).abs() < 1e-7,
                    "{} q{k}: {} vs {fd}",
                    hand.name,
                    gr[k]
                );
            }
        }
    }
}

#[test]
fn planar_two_link_closed_forms() {
    // R1 finger 1: l = 0.05, m = 0.025, rod: lc = l/2, I = m l^2 / 12.
    let hand = r1_hand();
    let mut d = HandData::new(&hand);
    let mut dd = DynData::new(&hand);
    let (l, m) = (0.05, 0.025);
    let (lc, i) = (l / 2.0, m * l * l / 12.0);
    let g = 9.81;
    let mut mm = DMat::zeros(0, 0);
    let mut gr = DVec::zeros(0);
    for (q1, q2) in [(2.0, -0.5), (1.7, -2.9), (3.0, -0.1)] {
        let q = [q1, q2, 0.3, 1.1];
        forward_kinematics(&hand, &mut d, &q);
        mass_matrix(&hand, &d, &mut dd, &mut mm);
        let m11 = 2.0 * i + m * lc * lc + m * (l * l + lc * lc + 2.0 * l * lc * q2.cos());
        let m12 = i + m * (lc * lc + l * lc * q2.cos());
        let m22 = i + m * lc * lc;
        assert!((mm[(0, 0)] - m11).abs() < 1e-15);
        assert!((mm[(0, 1)] - m12).abs() < 1e-15);
        assert!((mm[(1, 0)] - m12).abs() < 1e-15);
        assert!((mm[(1, 1)] - m22).abs() < 1e-15);
        // The fingers are decoupled.
        assert_eq!(mm[(0, 2)], 0.0);
        assert_eq!(mm[(1, 3)], 0.0);
        gravity_torque(&hand, &d, &mut dd, &Vec3::new(0.0, -g, 0.0), &mut gr);
        let g1 = (m * lc + m * l) * g * q1.cos() + m * lc * g * (q1 + q2).cos();
        let g2 = m * lc * g * (q1 + q2).cos();
        assert!((gr[0] - g1).abs() < 1e-14, "{} vs {g1}", gr[0]);
        assert!((gr[1] - g2).abs() < 1e-14);
    }
}

#[test]
fn jt_f_is_virtual_work_torque() {
    let hand = test_hand();
    let mut d = HandData::new(&hand);
    let mut dd = DynData::new(&hand);
    let r_wp = Rot3::from_euler_angles(0.4, -0.3, 1.2);
    let contacts = [
        ContactPoint {
            link: hand.fingers[0].tip_link,
            p_L: Vec3::new(0.0, 0.0, 0.005),
        },
        ContactPoint {
            link: hand.link_index("a2").unwrap(),
            p_L: Vec3::new(0.01, 0.0, 0.008),
        },
        ContactPoint {
            link: hand.fingers[1].tip_link,
            p_L: hand.fingers[1].p_LT,
        },
    ];
    let f = DVec::from_vec(vec![0.5, -1.0, 2.0, 0.1, 0.2, -0.3, -1.5, 0.7, 0.9]);
    let mut j = DMat::zeros(0, 0);
    let h = 1e-6;
    for q in configs(&hand, 4) {
        forward_kinematics(&hand, &mut d, &q);
        contact_jacobian(&hand, &d, &mut dd, &contacts, Mode::Spatial, &r_wp, &mut j);
        let tau = j.transpose() * &f;
        for k in 0..hand.nq() {
            // Virtual work of the forces for a small change of q_k.
            let pos = |d: &HandData| -> Vec<Vec3> {
                contacts
                    .iter()
                    .map(|c| r_wp * model::point_position(d, c.link, &c.p_L))
                    .collect()
            };
            let mut qp = q.clone();
            qp[k] += h;
            forward_kinematics(&hand, &mut d, &qp);
            let pp = pos(&d);
            let mut qm = q.clone();
            qm[k] -= h;
            forward_kinematics(&hand, &mut d, &qm);
            let pm = pos(&d);
            let work: f64 = (0..3)
                .map(|c| {
                    Vec3::new(f[3 * c], f[3 * c + 1], f[3 * c + 2]).dot(&(pp[c] - pm[c]))
                        / (2.0 * h)
                })
                .sum();
            assert!((tau[k] - work).abs() < 1e-8, "q{k}: {} vs {work}", tau[k]);
        }
    }
}

#[test]
fn grasp_matrix_gives_force_and_moment() {
    let p = [Vec3::new(0.1, 0.0, 0.02), Vec3::new(-0.03, 0.05, -0.01)];
    let o = Vec3::new(0.01, 0.01, 0.0);
    let f = [Vec3::new(1.0, 2.0, -0.5), Vec3::new(-0.3, 0.4, 1.1)];
    let mut g = DMat::zeros(0, 0);
    grasp_matrix(&p, &o, Mode::Spatial, &mut g);
    let fv = DVec::from_iterator(6, f.iter().flat_map(|v| v.iter().copied()));
    let w = &g * fv;
    let force = f[0] + f[1];
    let moment = (p[0] - o).cross(&f[0]) + (p[1] - o).cross(&f[1]);
    for k in 0..3 {
        assert!((w[k] - force[k]).abs() < 1e-15);
        assert!((w[3 + k] - moment[k]).abs() < 1e-15);
    }
    // Planar: the rows fx, fy, mz of the spatial one for in-plane forces.
    let mut gp = DMat::zeros(0, 0);
    grasp_matrix(&p, &o, Mode::Planar, &mut gp);
    let fp = DVec::from_vec(vec![f[0].x, f[0].y, f[1].x, f[1].y]);
    let wp = &gp * fp;
    let mz = (p[0] - o).x * f[0].y - (p[0] - o).y * f[0].x + (p[1] - o).x * f[1].y
        - (p[1] - o).y * f[1].x;
    assert!((wp[0] - force.x).abs() < 1e-15 && (wp[1] - force.y).abs() < 1e-15);
    assert!((wp[2] - mz).abs() < 1e-15);
}

#[test]
fn object_mass_matrix_rotates_inertia() {
    let i = Mat3::new(2.0, 0.1, 0.0, 0.1, 3.0, 0.2, 0.0, 0.2, 4.0);
    let r = Rot3::from_euler_angles(0.3, 0.2, -0.7);
    let mut mb = DMat::zeros(0, 0);
    object_mass_matrix(1.5, &i, &r, Mode::Spatial, &mut mb);
    // Angular momentum of a body spinning at w_O (object frame) is R I w_O.
    let w_o = Vec3::new(0.2, -0.4, 0.9);
    let w_w = r * w_o;
    let l_expect = r * (i * w_o);
    let l = mb.fixed_view::<3, 3>(3, 3) * w_w;
    assert!((l - l_expect).norm() < 1e-14);
    assert_eq!(mb[(0, 0)], 1.5);
    assert_eq!(mb[(0, 3)], 0.0);
    let rz = Rot3::from_euler_angles(0.0, 0.0, 0.8);
    object_mass_matrix(1.5, &i, &rz, Mode::Planar, &mut mb);
    assert_eq!(mb.shape(), (3, 3));
    assert!((mb[(2, 2)] - 4.0).abs() < 1e-15);
}
