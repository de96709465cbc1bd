//! Tests of the clarabel program: hand-derived values, the cone models
//! against each other, the settings, and the constraints of the solution.

use super::kept::KeptSolvers;
use super::{solve_fresh, solve_reference, solve_tight_value, tuned_settings};
use crate::instance::*;
use crate::math::{DMat, DVec};
use crate::synth::{random_instances, random_spatial_instance, SplitMix64};
use approx::assert_relative_eq;

const L: f64 = 0.05;
const MF: f64 = 0.025;

fn v(x: &[f64]) -> DVec {
    DVec::from_column_slice(x)
}

/// Inertia of the R1 finger at q2 = -pi/2 (cos q2 = 0), by hand.
fn m_r_bent() -> DMat {
    let (lc, i) = (L / 2.0, MF * L * L / 12.0);
    let m11 = 2.0 * i + MF * lc * lc + MF * (L * L + lc * lc);
    let m12 = i + MF * lc * lc;
    DMat::from_row_slice(2, 2, &[m11, m12, m12, m12])
}

/// One 2-link finger with its joint at the origin, q = (pi/2, -pi/2):
/// link 1 along +y, link 2 along +x, tip at (L, L). The tip pushes up
/// (normal (0, 1)) on an object whose COM is h = 0.03 above the tip.
fn single_finger() -> (Sub2Instance, f64) {
    let h = 0.03;
    let m = 4.0 / 9.81;
    let izz = m * (0.05f64.powi(2) + 0.1f64.powi(2)) / 12.0;
    let j = DMat::from_row_slice(2, 2, &[-L, 0.0, L, L]);
    let g = grasp_matrix_planar(&[[L, L]], [L, L + h]);
    (
        Sub2Instance {
            m_r: m_r_bent(),
            j,
            g,
            m_b: object_inertia_planar(m, izz),
            normals: vec![v(&[0.0, 1.0])],
            mu: vec![0.5],
            cone: ConeKind::Exact,
            fingers: None,
        },
        h,
    )
}

#[test]
fn hand_derived_single_finger_push() {
    let (inst, _h) = single_finger();
    let m = 4.0 / 9.81;
    // Lift with a_y = 0.5 against W = 4 N: f = (0, m a + W) is forced by
    // the force rows (the moment row gives f_x = 0); q_dd = J^-1 (0, a)
    // = (0, a / L).
    let a = 0.5;
    let fy = m * a + 4.0;
    let qdd2 = a / L;
    let mr = m_r_bent();
    let tau0 = mr[(0, 1)] * qdd2 + L * fy;
    let tau1 = mr[(1, 1)] * qdd2 + L * fy;
    let r = solve_fresh(
        &inst,
        &v(&[0.0, a, 0.0]),
        &v(&[0.0, 4.0, 0.0]),
        &v(&[0.0, 0.0]),
    )
    .unwrap();
    let Sub2Result::Optimal {
        rho,
        tau,
        f,
        q_dd,
        reduced_accuracy,
    } = r
    else {
        panic!("infeasible")
    };
    assert!(!reduced_accuracy);
    assert_relative_eq!(rho, tau0.abs().max(tau1.abs()), max_relative = 1e-7);
    assert_relative_eq!(rho, 0.2104020, epsilon = 1e-6);
    assert_relative_eq!(tau, v(&[tau0, tau1]), epsilon = 1e-7);
    assert_relative_eq!(f, v(&[0.0, fy]), epsilon = 1e-7);
    assert_relative_eq!(q_dd, v(&[0.0, qdd2]), epsilon = 1e-6);

    // With finger gravity g = (0, -9.81): link 1 is vertical (no torque),
    // link 2's COM Jacobian is [[-L, 0], [L/2, L/2]], so
    // g_r = -m2 J^T g = (m2 L/2 9.81, m2 L/2 9.81).
    let gr = MF * L / 2.0 * 9.81;
    let r = solve_fresh(
        &inst,
        &v(&[0.0, a, 0.0]),
        &v(&[0.0, 4.0, 0.0]),
        &v(&[gr, gr]),
    )
    .unwrap();
    assert_relative_eq!(r.rho().unwrap(), tau0.max(tau1) + gr, max_relative = 1e-7);
    assert_relative_eq!(r.rho().unwrap(), 0.2165333, epsilon = 1e-6);
}

#[test]
fn hand_derived_tangential_load_and_friction_limit() {
    let (inst, h) = single_finger();
    // Static (r_dd = 0) load w = (wx, 4, h wx): the force rows give
    // f = (wx, 4), the moment row h f_x = w_mz is then consistent.
    // tau = J^T f = (-L wx + 4 L, 4 L).
    let static_load = |wx: f64| {
        let w_d = v(&[wx, 4.0, h * wx]);
        solve_fresh(&inst, &v(&[0.0; 3]), &w_d, &v(&[0.0, 0.0])).unwrap()
    };
    let wx = 1.5;
    assert_relative_eq!(
        static_load(wx).rho().unwrap(),
        (4.0 * L - L * wx).max(4.0 * L),
        epsilon = 1e-8
    );
    // |f_t| / f_n = 3 / 4 > mu = 0.5: no grasp can hold it.
    assert_eq!(static_load(3.0), Sub2Result::Infeasible);
    // Exactly on the cone edge (|f_t| = mu f_n) is still feasible.
    assert_relative_eq!(static_load(2.0).rho().unwrap(), 4.0 * L, epsilon = 1e-7);
}

#[test]
fn singular_finger_kinematic_infeasibility_and_free_axial_load() {
    // Stretched finger q = (pi/2, 0): tip (0, 2L), J = [[-2L, -L], [0, 0]].
    let m = 4.0 / 9.81;
    let inst = Sub2Instance {
        m_r: DMat::identity(2, 2) * 1e-4,
        j: DMat::from_row_slice(2, 2, &[-2.0 * L, -L, 0.0, 0.0]),
        g: grasp_matrix_planar(&[[0.0, 2.0 * L]], [0.0, 2.0 * L + 0.03]),
        m_b: object_inertia_planar(m, 1e-4),
        normals: vec![v(&[0.0, 1.0])],
        mu: vec![0.5],
        cone: ConeKind::Exact,
        fingers: None,
    };
    // The tip cannot accelerate along the finger.
    let r = solve_fresh(
        &inst,
        &v(&[0.0, 0.5, 0.0]),
        &v(&[0.0, 4.0, 0.0]),
        &v(&[0.0, 0.0]),
    )
    .unwrap();
    assert_eq!(r, Sub2Result::Infeasible);
    // An axial load costs no torque: J^T (0, f_y) = 0.
    let r = solve_fresh(&inst, &v(&[0.0; 3]), &v(&[0.0, 4.0, 0.0]), &v(&[0.0, 0.0])).unwrap();
    assert!(r.rho().unwrap().abs() < 1e-8, "{r:?}");
}

/// Two contacts on one finger: link 1 at s = 0.03 and the tip.
fn enveloping(q: [f64; 2], tip_only: bool, w_d_from: Option<[f64; 2]>) -> (Sub2Instance, DVec) {
    let s = 0.03;
    let (c1, s1) = (q[0].cos(), q[0].sin());
    let (c12, s12) = ((q[0] + q[1]).cos(), (q[0] + q[1]).sin());
    let j1 = DMat::from_row_slice(2, 2, &[-s * s1, 0.0, s * c1, 0.0]);
    let j2 = DMat::from_row_slice(
        2,
        2,
        &[-L * s1 - L * s12, -L * s12, L * c1 + L * c12, L * c12],
    );
    let p1 = [s * c1, s * s1];
    let p2 = [L * c1 + L * c12, L * s1 + L * s12];
    let com = [0.02, 0.04];
    // Null space of J^T = [J1^T | J2^T]: f2 = -(J2^T)^-1 J1^T f1.
    let f1 = v(&w_d_from.unwrap_or([0.3, 1.0]));
    let f2 = -(j2.transpose().try_inverse().unwrap()) * (j1.transpose() * &f1);
    let mut j = DMat::zeros(4, 2);
    j.view_mut((0, 0), (2, 2)).copy_from(&j1);
    j.view_mut((2, 0), (2, 2)).copy_from(&j2);
    let g = grasp_matrix_planar(&[p1, p2], com);
    let f = DVec::from_iterator(4, f1.iter().chain(f2.iter()).copied());
    assert!((j.transpose() * &f).norm() < 1e-14);
    let w_d = &g * &f;
    let m = 4.0 / 9.81;
    let mut inst = Sub2Instance {
        m_r: m_r_bent(),
        j,
        g,
        m_b: object_inertia_planar(m, 1e-4),
        normals: vec![f1.normalize(), f2.normalize()],
        mu: vec![0.5, 0.5],
        cone: ConeKind::Exact,
        fingers: None,
    };
    if tip_only {
        inst.j = j2;
        inst.g = grasp_matrix_planar(&[p2], com);
        inst.normals = vec![f2.normalize()];
        inst.mu = vec![0.5];
    }
    (inst, w_d)
}

#[test]
fn enveloping_internal_forces_cost_no_torque() {
    for q in [[1.2, -1.9], [0.7, -2.3], [2.0, -1.2]] {
        let (env, w_d) = enveloping(q, false, None);
        let zero3 = v(&[0.0; 3]);
        let r = solve_fresh(&env, &zero3, &w_d, &v(&[0.0, 0.0])).unwrap();
        // The load is carried by forces in null(J^T): rho = 0 exactly.
        assert!(r.rho().unwrap().abs() < 1e-8, "q = {q:?}: {r:?}");
        // The tip alone cannot produce that wrench (3 equations, 2
        // unknowns, w_d not in range(G_tip)).
        let (tip, _) = enveloping(q, true, None);
        let rt = solve_fresh(&tip, &zero3, &w_d, &v(&[0.0, 0.0])).unwrap();
        assert_eq!(rt, Sub2Result::Infeasible, "q = {q:?}");
        // For any load the tip alone can hold, the extra contact can only
        // help: rho(env) <= rho(tip).
        let w_tip = &tip.g * v(&[0.2, 1.5]);
        let rt = solve_fresh(&tip, &zero3, &w_tip, &v(&[0.01, -0.02])).unwrap();
        let mut env2 = env.clone();
        env2.normals[1] = tip.normals[0].clone();
        let re = solve_fresh(&env2, &zero3, &w_tip, &v(&[0.01, -0.02])).unwrap();
        if let (Some(a), Some(b)) = (re.rho(), rt.rho()) {
            assert!(a <= b + 1e-9, "q = {q:?}: env {a} > tip {b}");
        }
    }
}

#[test]
fn spatial_soc_sandwiched_by_pyramids() {
    let mut rng = SplitMix64::new(7);
    for _ in 0..6 {
        let (mut inst, r_dd, w_d, g_r) = random_spatial_instance(&mut rng, ConeKind::Exact);
        let mut rho = |cone| {
            inst.cone = cone;
            solve_fresh(&inst, &r_dd, &w_d, &g_r)
                .unwrap()
                .rho()
                .unwrap()
        };
        let ins = |edges| ConeKind::Pyramid {
            edges,
            placement: PyramidPlacement::Inscribed,
        };
        let soc = rho(ConeKind::Exact);
        let i8 = rho(ins(8));
        let i16 = rho(ins(16));
        let i64 = rho(ins(64));
        let c64 = rho(ConeKind::Pyramid {
            edges: 64,
            placement: PyramidPlacement::Circumscribed,
        });
        let tol = 1e-7;
        // Nested inscribed pyramids (8 | 16 | 64 share vertices) inside the
        // exact cone inside the circumscribed pyramid.
        assert!(
            i8 + tol >= i16 && i16 + tol >= i64 && i64 + tol >= soc && soc + tol >= c64,
            "{i8} {i16} {i64} {soc} {c64}"
        );
        assert!((i64 - c64) <= 5e-3 * soc, "{i64} {c64} {soc}");
        assert!((i64 - soc).abs() <= 5e-3 * soc);
    }
}

/// Optimal value with clarabel's defaults and 1e-12 tolerances
/// (`None` if infeasible or unsolved).
fn tight_rho(inst: &Sub2Instance, r_dd: &DVec, w_d: &DVec, g_r: &DVec) -> Option<f64> {
    solve_tight_value(inst, r_dd, w_d, g_r).ok().flatten()
}

#[test]
fn tuned_settings_vs_clarabel_defaults() {
    // Measured on these instances: iterative refinement moves rho by
    // < 1e-12; own vs clarabel's equilibration (a different interior-point
    // path stopping inside the same 1e-8 tolerances) by up to ~2e-8, and
    // both are within ~4e-8 of a 1e-12-tolerance solve.
    let (mut w_ir, mut w_def, mut w_tight_tuned, mut w_tight_def): (f64, f64, f64, f64) =
        (0.0, 0.0, 0.0, 0.0);
    for (inst, r_dd, w_d, g_r) in random_instances() {
        let a = solve_fresh(&inst, &r_dd, &w_d, &g_r).unwrap();
        let b = solve_reference(&inst, &r_dd, &w_d, &g_r).unwrap();
        let mut settings = tuned_settings();
        settings.iterative_refinement_enable = true;
        let mut s = KeptSolvers::new(settings);
        let mut counters = Sub2Counters::default();
        s.load(&inst, &mut counters).unwrap();
        let (value, origin) = s.solve(&r_dd, &w_d, &g_r, true, &mut counters).unwrap();
        let c = s.full_result(value, origin, &g_r).unwrap();
        let t = tight_rho(&inst, &r_dd, &w_d, &g_r);
        match (a.rho(), b.rho(), c.rho(), t) {
            (Some(x), Some(y), Some(z), Some(t)) => {
                w_ir = w_ir.max((x - z).abs());
                w_def = w_def.max((x - y).abs());
                w_tight_tuned = w_tight_tuned.max((x - t).abs());
                w_tight_def = w_tight_def.max((y - t).abs());
            }
            (None, None, None, None) => {}
            _ => panic!("feasibility differs: {a:?} vs {b:?} vs {c:?} vs {t:?}"),
        }
    }
    assert!(w_ir < 1e-9, "iterative refinement moved rho by {w_ir:e}");
    assert!(w_def < 5e-8, "tuned vs default settings: {w_def:e}");
    assert!(
        w_tight_tuned < 5e-8,
        "tuned vs 1e-12 solve: {w_tight_tuned:e}"
    );
    assert!(
        w_tight_def < 5e-8,
        "defaults vs 1e-12 solve: {w_tight_def:e}"
    );
}

#[test]
fn solution_satisfies_constraints() {
    let mut enveloping_feasible = 0;
    for (inst, r_dd, w_d, g_r) in random_instances() {
        let Sub2Result::Optimal {
            rho, tau, f, q_dd, ..
        } = solve_fresh(&inst, &r_dd, &w_d, &g_r).unwrap()
        else {
            continue;
        };
        if inst.n_contacts() == 4 {
            enveloping_feasible += 1;
        }
        assert!((tau.amax() - rho).abs() < 1e-7, "{} vs {rho}", tau.amax());
        assert!((&inst.j * &q_dd - inst.g.transpose() * &r_dd).amax() < 1e-7);
        assert!((&inst.g * &f - &inst.m_b * &r_dd - &w_d).amax() < 1e-7);
        let d = inst.contact_dim();
        for c in 0..inst.n_contacts() {
            let fc = f.rows(c * d, d);
            let n = inst.normals[c].normalize();
            let fnorm = n.dot(&fc);
            let ft = (fc - &n * fnorm).norm();
            assert!(
                ft <= inst.mu[c] * fnorm + 1e-7,
                "contact {c}: {ft} > mu {fnorm}"
            );
        }
    }
    assert!(
        enveloping_feasible >= 1,
        "no feasible two-contact-per-finger case"
    );
}
