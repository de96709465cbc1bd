//! Differential tests of the reduced-space backend against clarabel
//! (random planar, pyramid and second-order-cone grasps; feasible and
//! infeasible), and its determinism.

use super::*;
use crate::check::{tight_tol, CheckReport};
use crate::instance::{ConeKind, PyramidPlacement, Sub2Instance};
use crate::synth::{
    random_planar_grasp, random_spatial_instance, random_spatial_vertex, SplitMix64,
};
use crate::{solve_tight_value, Sub2Backend, Sub2Solver, Sub2Value};
use std::f64::consts::PI;

type Case = (Sub2Instance, Vec<(DVec, DVec, DVec)>);

/// A random grasp with `nv` random vertices: planar (one or two contacts
/// per finger, random friction, occasionally a stretched or nearly
/// stretched finger, occasionally a single contact) or spatial pyramid.
fn random_case(rng: &mut SplitMix64, nv: usize) -> Case {
    let kind = rng.uniform();
    if kind < 0.15 {
        let placement = if rng.uniform() < 0.5 {
            PyramidPlacement::Inscribed
        } else {
            PyramidPlacement::Circumscribed
        };
        let edges = 3 + (rng.next_u64() % 8) as usize;
        let cone = ConeKind::Pyramid { edges, placement };
        return random_spatial_case(rng, nv, cone, 0.2, 1.5, 0.03);
    }
    let cpf = if rng.uniform() < 0.7 { 1 } else { 2 };
    let mut g = random_planar_grasp(rng, cpf);
    g.mu = rng.range(0.1, 0.9);
    let sing = rng.uniform();
    if sing < 0.03 {
        g.q[0][1] = 0.0; // stretched: J rank-deficient
    } else if sing < 0.05 {
        g.q[0][1] = 1e-9; // nearly stretched: ill-conditioned
    } else if sing < 0.07 {
        g.q[1][1] = PI; // folded back
    }
    let mut inst = g.instance();
    if cpf == 1 && rng.uniform() < 0.05 {
        // Tip of finger 1 only (G of rank 2: wrench residual path).
        inst.j = inst.j.rows(2, 2).into_owned();
        inst.j.columns_mut(0, 2).fill(0.0);
        inst.g = inst.g.columns(2, 2).into_owned();
        inst.normals.remove(0);
        inst.mu.remove(0);
        if let Some(fs) = &mut inst.fingers {
            fs.contact_finger.remove(0);
        }
    }
    let verts = (0..nv)
        .map(|_| {
            let mut r_dd = DVec::from_fn(3, |_, _| rng.range(-0.5, 0.5));
            if cpf == 2 && rng.uniform() < 0.8 {
                r_dd.fill(0.0);
            }
            if rng.uniform() < 0.1 {
                r_dd.fill(0.0);
            }
            let a = rng.range(0.0, 2.0 * PI);
            let mag = rng.range(0.0, 8.0);
            let w_d = DVec::from_vec(vec![mag * a.cos(), mag * a.sin(), rng.range(-0.1, 0.1)]);
            let gd = rng.range(0.0, 2.0 * PI);
            let g_r = g.gravity_torque([9.81 * gd.cos(), 9.81 * gd.sin()]);
            (r_dd, w_d, g_r)
        })
        .collect();
    (inst, verts)
}

/// A random spatial grasp with exact second-order friction cones and
/// `nv` random vertices (random friction; feasible and infeasible).
fn random_soc_case(rng: &mut SplitMix64, nv: usize) -> Case {
    random_spatial_case(rng, nv, ConeKind::Exact, 0.1, 2.0, 0.04)
}

/// A random spatial grasp with cone `cone`, friction uniform in
/// `[mu_lo, 1]` and `nv` vertices of [`random_spatial_vertex`] with force
/// and moment ranges `force` (N), `moment` (N m).
fn random_spatial_case(
    rng: &mut SplitMix64,
    nv: usize,
    cone: ConeKind,
    mu_lo: f64,
    force: f64,
    moment: f64,
) -> Case {
    let (mut inst, ..) = random_spatial_instance(rng, cone);
    inst.mu.iter_mut().for_each(|m| *m = rng.range(mu_lo, 1.0));
    let m = inst.n_joints();
    let verts = (0..nv)
        .map(|_| random_spatial_vertex(rng, m, force, moment))
        .collect();
    (inst, verts)
}

/// Outcome of a differential run.
#[derive(Debug, Default)]
struct Diff {
    /// Reduced vs tuned clarabel, on the solves within `agree_tol` or
    /// agreeing on feasibility.
    rep: CheckReport,
    /// Solves outside `agree_tol` of the tuned clarabel but within
    /// `max(1e-9 |rho|, 1e-9)` of a 1e-12-tolerance clarabel solve.
    tight_ok: u64,
    /// Largest `|diff| / agree_tol` against tuned clarabel among those.
    tight_ok_worst_ratio: f64,
    /// Real disagreements (also outside the tight tolerance).
    disagreements: Vec<String>,
    /// Solves where clarabel failed (no comparison possible).
    clarabel_failures: u64,
    counters: crate::Sub2Counters,
}

/// Runs `n_grasps` random grasps (4 vertices each) through both solvers.
fn differential(seed: u64, n_grasps: usize) -> Diff {
    differential_with(seed, n_grasps, random_case)
}

/// Like [`differential`] with another case generator.
fn differential_with(seed: u64, n_grasps: usize, gen: fn(&mut SplitMix64, usize) -> Case) -> Diff {
    let mut rng = SplitMix64::new(seed);
    let mut clar = Sub2Solver::new();
    let mut red = Sub2Solver::with_backend(Sub2Backend::Reduced);
    let mut out = Diff::default();
    for _ in 0..n_grasps {
        let (inst, verts) = gen(&mut rng, 4);
        clar.set_grasp(&inst).unwrap();
        red.set_grasp(&inst).unwrap();
        for (r, w, g) in &verts {
            // Clarabel fails (InsufficientProgress) on a few nearly
            // stretched fingers, which the reduced solver declines too.
            let (Ok(v), Ok(c)) = (red.solve_value(r, w, g), clar.solve_value(r, w, g)) else {
                out.clarabel_failures += 1;
                continue;
            };
            let rv = match v {
                Sub2Value::Optimal { rho, .. } => ReducedValue::Optimal(rho),
                Sub2Value::Infeasible => ReducedValue::Infeasible,
            };
            let mut one = CheckReport::default();
            one.record(rv, c.rho());
            if one.agrees() {
                out.rep.record(rv, c.rho());
                continue;
            }
            // Outside the tolerance of the tuned (1e-8) clarabel: judge
            // against a 1e-12 clarabel solve instead.
            let t = solve_tight_value(&inst, r, w, g).unwrap();
            let ok = match (v.rho(), t) {
                (Some(a), Some(b)) => (a - b).abs() <= tight_tol(b),
                (None, None) => true,
                _ => false,
            };
            if ok {
                out.tight_ok += 1;
                out.tight_ok_worst_ratio = out.tight_ok_worst_ratio.max(one.max_tol_ratio);
            } else {
                out.disagreements.push(format!(
                    "{inst:?}\n{r} {w} {g}\nreduced {v:?} clarabel {c:?} tight {t:?}"
                ));
            }
        }
    }
    out.counters = red.counters();
    out
}

fn check_diff(d: &Diff, n: u64) {
    eprintln!("{d:#?}");
    assert!(d.disagreements.is_empty(), "{:#?}", d.disagreements);
    assert!(d.rep.agrees(), "{:?}", d.rep);
    assert_eq!(d.rep.compared + d.tight_ok + d.clarabel_failures, n);
    assert!(d.clarabel_failures * 1000 < n, "{d:?}");
    assert!(
        d.rep.both_feasible > n / 2 && d.rep.both_infeasible > n / 20,
        "{:?}",
        d.rep
    );
    let c = d.counters;
    assert!(
        c.reduced_declined > 0 && c.reduced_solves > n * 9 / 10,
        "{c:?}"
    );
}

/// 100,000 solves (25,000 grasps x 4 vertices): planar one and two
/// contacts per finger, stretched, folded and nearly stretched fingers,
/// single contacts, spatial pyramids (3-10 facets, inscribed and
/// circumscribed); feasible and infeasible. ~8 s in the dev profile,
/// ~5 s with `cargo test --release -p graspsynth-search --lib
/// differential_100k -- --nocapture` (which prints the statistics).
#[test]
fn differential_100k_solves() {
    check_diff(&differential(7, 25_000), 100_000);
}

/// 20,000 spatial solves with exact second-order cones (5,000 grasps x
/// 4 vertices, random friction 0.1-1, feasible and infeasible) against
/// clarabel: the interior-point path with its polish and certificates.
/// ~2 s in the dev profile.
#[test]
fn differential_soc_20k_solves() {
    let d = differential_with(11, 5_000, random_soc_case);
    eprintln!("{d:#?}");
    let n = 20_000;
    assert!(d.disagreements.is_empty(), "{:#?}", d.disagreements);
    assert!(d.rep.agrees(), "{:?}", d.rep);
    assert_eq!(d.rep.compared + d.tight_ok + d.clarabel_failures, n);
    assert_eq!(d.clarabel_failures, 0);
    assert!(
        d.rep.both_feasible > n / 2 && d.rep.both_infeasible > n / 20,
        "{:?}",
        d.rep
    );
    let c = d.counters;
    assert_eq!(c.reduced_grasps, 5_000, "{c:?}");
    assert!(c.reduced_solves > n * 99 / 100, "{c:?}");
}

/// [`random_soc_case`] with redundant fingers (4 joints each, like the
/// Allegro's): each finger's Jacobian block gains a random fourth column
/// and its mass matrix a fourth row and column, so `J` (9 x 12) has a
/// 3-dimensional null space and the friction rows' columns `S` of the
/// reduced program are rank-deficient (the free joint accelerations move
/// torques only).
fn redundant_soc_case(rng: &mut SplitMix64, nv: usize) -> Case {
    let (mut inst, _) = random_soc_case(rng, 0);
    let (nf, nj) = (3, 4);
    let m = nf * nj;
    let mut j = DMat::zeros(9, m);
    let mut m_r = DMat::zeros(m, m);
    for f in 0..nf {
        let old = inst.j.view((3 * f, 3 * f), (3, 3)).into_owned();
        j.view_mut((3 * f, nj * f), (3, 3)).copy_from(&old);
        for a in 0..3 {
            j[(3 * f + a, nj * f + 3)] = rng.range(-0.03, 0.03);
        }
        let b = DMat::from_fn(nj, nj, |_, _| rng.range(-1.0, 1.0));
        let mf = (&b * b.transpose()) * 1e-4 + DMat::identity(nj, nj) * 2e-5;
        m_r.view_mut((nj * f, nj * f), (nj, nj)).copy_from(&mf);
    }
    inst.j = j;
    inst.m_r = m_r;
    inst.fingers = Some(crate::instance::FingerStructure {
        joints: vec![nj; nf],
        contact_finger: (0..nf).collect(),
    });
    let verts = (0..nv)
        .map(|_| random_spatial_vertex(rng, m, 2.0, 0.04))
        .collect();
    (inst, verts)
}

/// 4,000 spatial solves with redundant fingers (1,000 grasps x 4
/// vertices) against a 1e-12-tolerance clarabel solve. Infeasible vertices
/// must be certified by the reduced solver itself: before the certificate
/// projected through the range of `S` (issue 12, session 4) it solved `S^T
/// S e = S^T y`, singular here, so no such vertex was ever certified and
/// every one ran `IPM_MAX_ITER` iterations before clarabel decided.
///
/// Feasibility must agree with clarabel's. Optimal values are checked as
/// what they are: the reduced solution, mapped back to `(q_dd, f, tau)`,
/// must satisfy the full program (equalities and cones to rounding) with
/// peak torque `rho`, and `rho` must not exceed clarabel's optimum (here
/// clarabel is sometimes the less accurate one: a few of its "tight"
/// optima lie up to ~3e-6 relative above a feasible point of the reduced
/// solver).
#[test]
fn soc_redundant_fingers_certified_infeasibility() {
    let mut rng = SplitMix64::new(13);
    let mut red = Sub2Solver::with_backend(Sub2Backend::Reduced);
    let (mut feasible, mut infeasible) = (0u32, 0u32);
    for _ in 0..1_000 {
        let (inst, verts) = redundant_soc_case(&mut rng, 4);
        red.set_grasp(&inst).unwrap();
        for (r, w, g) in &verts {
            let v = red.solve(r, w, g).unwrap();
            let t = solve_tight_value(&inst, r, w, g).unwrap();
            match (v, t) {
                (crate::Sub2Result::Infeasible, None) => infeasible += 1,
                (
                    crate::Sub2Result::Optimal {
                        rho, tau, f, q_dd, ..
                    },
                    Some(t),
                ) => {
                    feasible += 1;
                    assert!(rho <= t + tight_tol(t), "{rho} above clarabel's {t}");
                    let scale = 1.0 + w.amax() + r.amax();
                    let kin = &inst.j * &q_dd - inst.g.transpose() * r;
                    let wr = &inst.g * &f - (&inst.m_b * r + w);
                    let tau2 = &inst.m_r * &q_dd + g + inst.j.transpose() * &f;
                    assert!(kin.amax() <= 1e-11 * scale, "J q_dd - G^T r_dd = {kin}");
                    assert!(wr.amax() <= 1e-11 * scale, "G f - w = {wr}");
                    assert!((&tau2 - &tau).amax() <= 1e-12 * scale);
                    assert!((tau2.amax() - rho).abs() <= 1e-12 * scale);
                    for c in 0..3 {
                        let fc = f.rows(3 * c, 3).into_owned();
                        let fnn = fc.dot(&inst.normals[c]);
                        let ft = (&fc - &inst.normals[c] * fnn).norm();
                        assert!(ft <= inst.mu[c] * fnn + 1e-11 * scale, "contact {c}");
                    }
                }
                (v, t) => panic!("{inst:?} {r} {w} {g}: reduced {v:?}, clarabel {t:?}"),
            }
        }
    }
    assert_eq!(feasible + infeasible, 4_000);
    assert!(
        feasible > 1_000 && infeasible > 200,
        "{feasible} / {infeasible}"
    );
    let c = red.counters();
    assert_eq!(c.reduced_grasps, 1_000, "{c:?}");
    // Nearly every infeasible vertex is answered without clarabel (24 of
    // the 335 fall back; before the fix, all 335 did).
    assert!(
        c.reduced_fallbacks * 10 < infeasible as u64,
        "{c:?}, {infeasible} infeasible"
    );
}

/// Accuracy against a 1e-12 clarabel solve: the reduced value is at
/// least as close as the tuned clarabel's on the vast majority of
/// feasible spatial SOC solves.
#[test]
fn soc_at_least_as_accurate_as_clarabel() {
    let mut rng = SplitMix64::new(23);
    let mut clar = Sub2Solver::new();
    let (mut n, mut closer, mut red_err, mut clar_err) = (0u32, 0u32, 0.0f64, 0.0f64);
    for _ in 0..400 {
        let (inst, verts) = random_soc_case(&mut rng, 4);
        let mut red = Reduced::new(&inst).unwrap();
        clar.set_grasp(&inst).unwrap();
        // Determinism: the same vertex gives bit-identical answers
        // whatever was solved before (and on a fresh reduction).
        let (r0, w0, g0) = &verts[0];
        let first = red.solve(r0.as_slice(), w0.as_slice(), g0.as_slice());
        for (r, w, g) in verts.iter().rev() {
            red.solve(r.as_slice(), w.as_slice(), g.as_slice());
        }
        let again = red.solve(r0.as_slice(), w0.as_slice(), g0.as_slice());
        let fresh = Reduced::new(&inst)
            .unwrap()
            .solve(r0.as_slice(), w0.as_slice(), g0.as_slice());
        assert_eq!(format!("{first:?}"), format!("{again:?}"));
        assert_eq!(format!("{first:?}"), format!("{fresh:?}"));
        if let (ReducedValue::Optimal(a), ReducedValue::Optimal(b)) = (first, again) {
            assert_eq!(a.to_bits(), b.to_bits());
        }
        for (r, w, g) in &verts {
            let ReducedValue::Optimal(a) = red.solve(r.as_slice(), w.as_slice(), g.as_slice())
            else {
                continue;
            };
            let Some(c) = clar.solve_value(r, w, g).unwrap().rho() else {
                continue;
            };
            let t = solve_tight_value(&inst, r, w, g).unwrap().unwrap();
            let (er, ec) = ((a - t).abs(), (c - t).abs());
            n += 1;
            closer += (er <= ec.max(1e-12 * t.abs())) as u32;
            red_err = red_err.max(er / t.abs().max(1e-9));
            clar_err = clar_err.max(ec / t.abs().max(1e-9));
        }
    }
    eprintln!(
        "{n} feasible: reduced at least as close to tight as clarabel in {closer}; largest relative error vs tight: reduced {red_err:e}, clarabel {clar_err:e}"
    );
    assert!(n > 1000);
    assert!(closer as f64 >= 0.95 * n as f64, "{closer} of {n}");
}

/// A random spatial grasp (exact cones) whose third finger is planar: its
/// Jacobian block projected on the plane with normal `(1, tilt, -tilt)`
/// (normalised), so `J` has one fewer rank than rows (the Barrett's finger
/// 3 and the Robotiq's middle finger, issue 11). `tilt = 0` makes the
/// block's `x` row exactly zero (the Robotiq palm-down case); `3.7e-6` is
/// the Barrett URDF's rounding of pi/2. Returns the instance, the plane
/// normal and the lift `0.5 m/s^2 (e_z - (n . e_z) n)` in the plane.
fn planar_finger_case(rng: &mut SplitMix64, tilt: f64) -> (Sub2Instance, DVec, DVec) {
    let (mut inst, ..) = random_spatial_instance(rng, ConeKind::Exact);
    let n = DVec::from_vec(vec![1.0, tilt, -tilt]).normalize();
    let p = DMat::identity(3, 3) - &n * n.transpose();
    let jb = &p * inst.j.view((6, 6), (3, 3));
    inst.j.view_mut((6, 6), (3, 3)).copy_from(&jb);
    let lift = (DVec::from_vec(vec![0.0, 0.0, 1.0]) - &n * n[2]) * 0.5;
    (inst, n, lift)
}

/// The object acceleration (translation only) `a` as a spatial `r_dd`.
fn translation(a: &DVec) -> DVec {
    DVec::from_vec(vec![a[0], a[1], a[2], 0.0, 0.0, 0.0])
}

/// Issue 11: a planar finger (rank-deficient `J`) with `r_dd` in the range
/// of `J` up to rounding — exactly axis-aligned (zero rows of `J` and of
/// `G^T r_dd`) or tilted by 1e-6-ish (rows of `G^T r_dd` of 1e-6 and
/// 1e-12 relative size). The reduced solver used to call every such
/// vertex kinematically infeasible (the rounding noise of its residual map
/// on a row whose right-hand side is ~0 is ~100 % of that row's scale);
/// it must answer itself, with clarabel's value. A misalignment of 1e-5
/// (relative) must stay infeasible for both; one of 1e-10 (inside the
/// kinematic test's 1e-8) must not be called infeasible.
#[test]
fn planar_finger_in_plane_acceleration_agrees_with_clarabel() {
    let mut rng = SplitMix64::new(97);
    let mut clar = Sub2Solver::new();
    let mut red_backend = Sub2Solver::with_backend(Sub2Backend::Reduced);
    let (mut optimal, mut infeasible) = (0, 0);
    for &tilt in &[0.0, 3.7e-6, 1e-6, 1e-3, 0.3] {
        for _ in 0..20 {
            let (inst, n, lift) = planar_finger_case(&mut rng, tilt);
            let mut red = Reduced::new(&inst).expect("exactly rank-deficient J is reduced");
            assert!(red.has_kin_res, "J must be row-rank deficient");
            clar.set_grasp(&inst).unwrap();
            red_backend.set_grasp(&inst).unwrap();
            for sign in [1.0, -1.0] {
                let (_, w, g) = random_spatial_vertex(&mut rng, inst.n_joints(), 0.5, 0.01);
                let r = translation(&(&lift * sign));
                let c = clar.solve_value(&r, &w, &g).unwrap().rho();
                let v = red.solve(r.as_slice(), w.as_slice(), g.as_slice());
                match (v, c) {
                    (ReducedValue::Optimal(a), Some(b)) => {
                        optimal += 1;
                        if (a - b).abs() > crate::agree_tol(b) {
                            let t = solve_tight_value(&inst, &r, &w, &g).unwrap().unwrap();
                            assert!(
                                (a - t).abs() <= tight_tol(t),
                                "tilt {tilt}: reduced {a} clarabel {b} tight {t}"
                            );
                        }
                    }
                    (ReducedValue::Infeasible, None) => infeasible += 1,
                    _ => panic!("tilt {tilt}: reduced {v:?} vs clarabel {c:?}\n{inst:?}\n{r}"),
                }
                // Off the plane by 1e-5 of the lift: infeasible for both.
                let off = translation(&(&lift * sign + &n * (0.5e-5 * sign)));
                let v = red.solve(off.as_slice(), w.as_slice(), g.as_slice());
                assert_eq!(v, ReducedValue::Infeasible, "tilt {tilt}: 1e-5 off");
                let c_off = clar.solve_value(&off, &w, &g).unwrap();
                assert_eq!(
                    c_off,
                    Sub2Value::Infeasible,
                    "tilt {tilt}: clarabel 1e-5 off"
                );
                // Off by 1e-10: within the model's equality tolerance (the
                // kinematic test's 1e-8): never infeasible, and the reduced
                // backend (clarabel where it declines) stays within 1e-6 of
                // the in-plane value, as clarabel does.
                let near = translation(&(&lift * sign + &n * (0.5e-10 * sign)));
                let v = red.solve(near.as_slice(), w.as_slice(), g.as_slice());
                assert_ne!(v, ReducedValue::Infeasible, "tilt {tilt}: 1e-10 off");
                let a = red_backend.solve_value(&near, &w, &g).unwrap().rho();
                match (a, c) {
                    (Some(a), Some(c)) => {
                        assert!(
                            (a - c).abs() <= 1e-6 * c,
                            "tilt {tilt}: 1e-10 off: {a} vs {c}"
                        );
                    }
                    (None, None) => {}
                    _ => panic!("tilt {tilt}: 1e-10 off: {a:?} (in plane {c:?})"),
                }
            }
        }
    }
    eprintln!("planar finger: {optimal} optimal, {infeasible} infeasible (friction)");
    assert!(optimal >= 150, "{optimal} optimal of 200");
}

/// The bits of every map, dimension and starting basis of a reduction.
fn reduction_bits(r: &Reduced) -> Vec<u64> {
    let mut out = vec![r.m, r.ld, r.dd, r.nr, r.k, r.n, r.rows]
        .into_iter()
        .map(|x| x as u64)
        .collect::<Vec<_>>();
    out.push(r.has_kin_res as u64);
    out.push(r.has_wr_res as u64);
    out.push(r.soc as u64);
    let mut maps: Vec<&[f64]> = vec![
        &r.tau_r,
        &r.tau_w,
        &r.tau_r_abs,
        &r.tau_w_abs,
        &r.s_r,
        &r.s_w,
        &r.s_r_abs,
        &r.s_w_abs,
        &r.m_b,
        &r.a,
    ];
    if r.has_kin_res {
        maps.push(&r.kin_res);
        maps.push(&r.kin_gt_abs);
    }
    if r.has_wr_res {
        maps.push(&r.wr_res);
    }
    for mat in [&r.q_r, &r.f_r, &r.f_w, &r.zq, &r.zf, &r.t_mat] {
        out.push(mat.nrows() as u64);
        out.push(mat.ncols() as u64);
        maps.push(mat.as_slice());
    }
    for map in maps {
        out.push(map.len() as u64);
        out.extend(map.iter().map(|x| x.to_bits()));
    }
    out.push(r.basis0.len() as u64);
    out.extend(r.basis0.iter().map(|&b| b as u64));
    out
}

/// The bits of one solve: outcome, `rho` and the full solution.
fn solve_bits(r: &mut Reduced, v: &(DVec, DVec, DVec)) -> Vec<u64> {
    let (r_dd, w_d, g_r) = v;
    let value = r.solve(r_dd.as_slice(), w_d.as_slice(), g_r.as_slice());
    let mut out = vec![r.last_iterations as u64];
    match value {
        ReducedValue::Optimal(rho) => {
            let s = r.solution(r_dd, w_d, g_r);
            out.push(rho.to_bits());
            out.push(s.rho.to_bits());
            for x in s.tau.iter().chain(s.f.iter()).chain(s.q_dd.iter()) {
                out.push(x.to_bits());
            }
        }
        ReducedValue::Infeasible => out.push(1),
        ReducedValue::Fallback(f) => out.push(100 + f as u64),
    }
    out
}

/// Rebuilds `red` in place (`scratch`) for grasp `i`'s `inst` and checks it
/// against `Reduced::new(inst)` in fresh storage: the same reduction bits and
/// the same bits of every solve of `verts` (`Some(solves compared)`), or the
/// same decline reason (`None`).
fn rebuild_matches_fresh(
    red: &mut Reduced,
    scratch: &mut ReducedScratch,
    inst: &Sub2Instance,
    verts: &[(DVec, DVec, DVec)],
    i: usize,
) -> Option<usize> {
    match (Reduced::new(inst), red.rebuild(inst, scratch)) {
        (Ok(mut fresh), Ok(())) => {
            assert_eq!(reduction_bits(&fresh), reduction_bits(red), "grasp {i}");
            for v in verts {
                assert_eq!(solve_bits(&mut fresh, v), solve_bits(red, v), "grasp {i}");
            }
            Some(verts.len())
        }
        (Err(a), Err(b)) => {
            assert_eq!(a, b, "grasp {i}");
            None
        }
        (a, b) => panic!("grasp {i}: fresh {:?} vs in place {b:?}", a.map(|_| ())),
    }
}

/// Issue 12: a reduction rebuilt in place in dirty storage (one `Reduced`
/// and one scratch over a sequence of grasps of changing shapes: planar
/// with one and two contacts per finger, single contact, singular and
/// ill-conditioned fingers, pyramids, exact cones) is bit for bit the
/// reduction built in fresh storage (`Reduced::new`, every buffer newly
/// allocated), and so is every solve of it; declined grasps decline with the
/// same reason. (When the in-place rebuild was written, the reference was a
/// verbatim copy of the former allocating code; every shipped table stayed
/// identical, and the copy was then dropped.)
#[test]
fn rebuild_in_place_is_bit_identical_to_fresh_reduction() {
    let mut rng = SplitMix64::new(1212);
    let mut red = Reduced::empty();
    let mut scratch = ReducedScratch::default();
    let (mut kinds, mut solved, mut declined) = (std::collections::HashSet::new(), 0, 0);
    for i in 0..600 {
        let (inst, verts) = if i % 5 == 4 {
            random_soc_case(&mut rng, 3)
        } else {
            random_case(&mut rng, 3)
        };
        match rebuild_matches_fresh(&mut red, &mut scratch, &inst, &verts, i) {
            Some(n) => {
                kinds.insert((red.m, red.ld, red.dd, red.nr, red.k, red.soc));
                solved += n;
            }
            None => declined += 1,
        }
    }
    // The sequence really changes shapes (buffers reused dirty) and
    // exercises declines.
    assert!(kinds.len() >= 6, "{kinds:?}");
    assert!(solved >= 1500 && declined >= 1, "{solved} {declined}");
}

/// Issue 12: a reduction whose grasp matrix `G` was seen before takes its
/// factor from the kept cache; the reduction and every solve are bit for
/// bit those of a fresh reduction. Grasps share `G` (and the normals,
/// friction and object inertia) but have their own `J` and `M_r`, as
/// candidates touching the object at the same points from different palm
/// poses do; exact and pyramid cones.
#[test]
fn factor_cache_hits_are_bit_identical_to_fresh_reduction() {
    let mut rng = SplitMix64::new(2718);
    let gs: Vec<Case> = (0..12).map(|_| redundant_soc_case(&mut rng, 0)).collect();
    let mut red = Reduced::empty();
    let mut scratch = ReducedScratch::default();
    let mut compared = 0;
    for i in 0..360 {
        let (mut inst, verts) = redundant_soc_case(&mut rng, 3);
        let src = &gs[(i * 7) % gs.len()].0;
        inst.g.copy_from(&src.g);
        inst.m_b.copy_from(&src.m_b);
        inst.normals.clone_from(&src.normals);
        inst.mu.clone_from(&src.mu);
        if i % 3 == 2 {
            inst.cone = ConeKind::Pyramid {
                edges: 8,
                placement: PyramidPlacement::Inscribed,
            };
        }
        compared += rebuild_matches_fresh(&mut red, &mut scratch, &inst, &verts, i).unwrap_or(0);
    }
    // Every grasp after the first twelve reuses a kept factor.
    assert!(
        scratch.factor_cache_hits() >= 340,
        "{}",
        scratch.factor_cache_hits()
    );
    assert!(compared >= 900, "{compared}");
}

/// Issue 12: the interior-point method kept across grasps of one shape
/// (`Ipm::reset_grasp`) answers bit for bit like a new one per grasp, on
/// grasps whose infeasible vertices are certified through the range basis
/// of the friction rows (`cq_rank`, a function of the grasp that the reset
/// must forget: a basis kept from the previous grasp certifies wrongly or
/// not at all). Checked on the reduction (`Reduced::rebuild` in one storage
/// against `Reduced::new`) and on the solver (`Sub2Solver` kept against a
/// new one per grasp).
#[test]
fn ipm_kept_across_grasps_is_bit_identical_to_new_ipm() {
    let mut rng = SplitMix64::new(4242);
    let mut red = Reduced::empty();
    let mut scratch = ReducedScratch::default();
    let mut kept = Sub2Solver::with_backend(Sub2Backend::Reduced);
    let (mut certified, mut grasps_certified, mut optimal) = (0, 0, 0);
    for i in 0..300 {
        let (inst, verts) = redundant_soc_case(&mut rng, 4);
        let mut fresh = Reduced::new(&inst).unwrap();
        red.rebuild(&inst, &mut scratch).unwrap();
        let mut new = Sub2Solver::with_backend(Sub2Backend::Reduced);
        kept.set_grasp(&inst).unwrap();
        new.set_grasp(&inst).unwrap();
        let before = certified;
        for v in &verts {
            let want = solve_bits(&mut fresh, v);
            assert_eq!(want, solve_bits(&mut red, v), "grasp {i}");
            let (r, w, g) = v;
            let (a, b) = (kept.solve(r, w, g).unwrap(), new.solve(r, w, g).unwrap());
            assert_eq!(format!("{a:?}"), format!("{b:?}"), "grasp {i}");
            // [iterations, 1]: infeasible; [iterations, 100 + reason]:
            // fallback; longer: optimal with its solution.
            match want[1..] {
                [1] => certified += 1,
                [_] => {}
                _ => optimal += 1,
            }
        }
        grasps_certified += usize::from(certified > before);
    }
    // Many consecutive grasps certify (the basis is rebuilt for each).
    eprintln!("{grasps_certified} grasps with certified vertices ({certified}), {optimal} optimal");
    assert!(
        grasps_certified >= 30 && optimal >= 300,
        "{grasps_certified} {optimal}"
    );
    assert_eq!(kept.counters().reduced_grasps, 300);
}

/// Issue 12: the interior-point method keeps the vertex-independent part
/// of its initial point (the identity-scaled factor of the grasp's matrix,
/// the least-norm dual point) from a grasp's first solve for the next ones.
/// Every vertex solved after others of its grasp, in two orders, is bit for
/// bit the vertex solved first on a new reduction (which computes the start
/// itself); exact cones, with redundant fingers (certified infeasible
/// vertices) and without.
#[test]
fn ipm_start_kept_within_a_grasp_is_bit_identical_to_a_fresh_start() {
    let mut rng = SplitMix64::new(9090);
    let (mut red, mut rev) = (Reduced::empty(), Reduced::empty());
    let mut scratch = ReducedScratch::default();
    let (mut optimal, mut infeasible) = (0, 0);
    for i in 0..200 {
        let (inst, verts) = if i % 2 == 0 {
            redundant_soc_case(&mut rng, 5)
        } else {
            random_soc_case(&mut rng, 5)
        };
        let Ok(()) = red.rebuild(&inst, &mut scratch) else {
            continue;
        };
        rev.rebuild(&inst, &mut scratch).unwrap();
        let kept: Vec<_> = verts.iter().map(|v| solve_bits(&mut red, v)).collect();
        let mut back: Vec<_> = verts
            .iter()
            .rev()
            .map(|v| solve_bits(&mut rev, v))
            .collect();
        back.reverse();
        for (j, v) in verts.iter().enumerate() {
            let want = solve_bits(&mut Reduced::new(&inst).unwrap(), v);
            assert_eq!(want, kept[j], "grasp {i} vertex {j}");
            assert_eq!(want, back[j], "grasp {i} vertex {j} (reversed)");
            match want[1..] {
                [1] => infeasible += 1,
                [_] => {}
                _ => optimal += 1,
            }
        }
    }
    assert!(optimal >= 300 && infeasible >= 20, "{optimal} {infeasible}");
}

/// Issue 12 at the solver: one `Sub2Solver` loading a sequence of grasps
/// (reduced backend, storage reused) answers bit for bit like a new solver
/// per grasp.
#[test]
fn kept_solver_is_bit_identical_to_new_solver_per_grasp() {
    let mut rng = SplitMix64::new(77);
    let mut kept = Sub2Solver::with_backend(Sub2Backend::Reduced);
    for i in 0..300 {
        let (inst, verts) = if i % 4 == 3 {
            random_soc_case(&mut rng, 2)
        } else {
            random_case(&mut rng, 2)
        };
        let mut new = Sub2Solver::with_backend(Sub2Backend::Reduced);
        kept.set_grasp(&inst).unwrap();
        new.set_grasp(&inst).unwrap();
        for (r, w, g) in &verts {
            let (a, b) = (kept.solve_value(r, w, g), new.solve_value(r, w, g));
            match (a.unwrap(), b.unwrap()) {
                (
                    Sub2Value::Optimal {
                        rho: x,
                        reduced_accuracy: p,
                    },
                    Sub2Value::Optimal {
                        rho: y,
                        reduced_accuracy: q,
                    },
                ) => assert_eq!((x.to_bits(), p), (y.to_bits(), q), "grasp {i}"),
                (x, y) => assert_eq!(x, y, "grasp {i}"),
            }
            let (a, b) = (kept.solve(r, w, g).unwrap(), new.solve(r, w, g).unwrap());
            assert_eq!(format!("{a:?}"), format!("{b:?}"), "grasp {i}");
        }
    }
    let c = kept.counters();
    assert!(c.reduced_grasps > 200 && c.reduced_declined > 0, "{c:?}");
}

/// Heap allocations of the current thread (for the issue 12 measurements).
mod alloc_count {
    use std::alloc::{GlobalAlloc, Layout, System};
    use std::cell::Cell;

    thread_local! {
        static ALLOCS: Cell<u64> = const { Cell::new(0) };
    }

    /// The system allocator, counting allocations and reallocations.
    struct Counting;

    fn bump() {
        let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
    }

    // SAFETY: forwards to the system allocator unchanged.
    unsafe impl GlobalAlloc for Counting {
        unsafe fn alloc(&self, l: Layout) -> *mut u8 {
            bump();
            unsafe { System.alloc(l) }
        }
        unsafe fn alloc_zeroed(&self, l: Layout) -> *mut u8 {
            bump();
            unsafe { System.alloc_zeroed(l) }
        }
        unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
            bump();
            unsafe { System.realloc(p, l, n) }
        }
        unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
            unsafe { System.dealloc(p, l) }
        }
    }

    #[global_allocator]
    static COUNTING: Counting = Counting;

    /// Allocations of this thread so far.
    pub(super) fn count() -> u64 {
        ALLOCS.with(|c| c.get())
    }
}

/// Sets of 16 reducible grasps of one shape each: planar (1 and 2 contacts
/// per finger), spatial pyramid-8 and exact cones.
fn same_shape_sets() -> Vec<(&'static str, Vec<Sub2Instance>)> {
    let mut rng = SplitMix64::new(4242);
    let mut sets = Vec::new();
    let pyr = ConeKind::Pyramid {
        edges: 8,
        placement: PyramidPlacement::Inscribed,
    };
    for (name, kind) in [
        ("planar 1/finger", 0),
        ("planar 2/finger", 1),
        ("pyramid-8", 2),
        ("soc", 3),
    ] {
        let mut v: Vec<Sub2Instance> = Vec::new();
        while v.len() < 16 {
            let inst = match kind {
                0 | 1 => random_planar_grasp(&mut rng, kind + 1).instance(),
                2 => random_spatial_instance(&mut rng, pyr).0,
                _ => random_spatial_instance(&mut rng, ConeKind::Exact).0,
            };
            let same = v.first().is_none_or(|f| {
                (f.j.shape(), f.g.shape(), f.n_contacts())
                    == (inst.j.shape(), inst.g.shape(), inst.n_contacts())
            });
            if same && Reduced::new(&inst).is_ok() {
                v.push(inst);
            }
        }
        sets.push((name, v));
    }
    sets
}

/// Issue 12: loading a planar grasp of a shape seen before allocates
/// nothing but the grasp-matrix cache's entry for a new `G` (its key and
/// factor, at most 8 allocations), and nothing at all for a `G` seen
/// before (the three Jacobi SVDs write into kept storage since session 5;
/// before, they allocated `W`, `V` and the singular values each); every
/// shape allocates far less than a reduction in fresh storage
/// (`Reduced::new`) with the instance's derived `clone_from`, which is what
/// `set_grasp` did before issue 12.
#[test]
fn set_grasp_of_a_seen_shape_allocates_little() {
    for (name, insts) in same_shape_sets() {
        let mut kept = insts[0].clone();
        let a0 = alloc_count::count();
        for inst in &insts[1..] {
            inst.validate().unwrap();
            let r = Reduced::new(inst).unwrap();
            kept.clone_from(inst);
            std::hint::black_box(&r);
        }
        let old = (alloc_count::count() - a0) as f64 / 15.0;
        let mut ws = Sub2Solver::with_backend(Sub2Backend::Reduced);
        ws.set_grasp(&insts[0]).unwrap();
        let mut per_pass = || {
            let a0 = alloc_count::count();
            for inst in &insts[1..] {
                ws.set_grasp(inst).unwrap();
            }
            (alloc_count::count() - a0) as f64 / 15.0
        };
        let (new_g, seen_g) = (per_pass(), per_pass());
        eprintln!(
            "{name}: allocations per set_grasp: before {old:.1}, after {new_g:.1} (new G), {seen_g:.1} (G seen)"
        );
        assert_eq!(ws.counters().reduced_grasps, 31);
        // Planar: the cache entry only, and nothing for a G seen before.
        if name.starts_with("planar") {
            assert!(new_g <= 8.0, "{name}: {new_g}");
            assert_eq!(seen_g, 0.0, "{name}");
        }
        // Spatial: matrixmultiply's packing buffers only (nalgebra's
        // product of matrices with every dimension above 5; the exact
        // cones' interior-point method is kept across grasps since
        // session 5).
        assert!(
            new_g * 4.0 < old && seen_g < new_g,
            "{name}: {new_g} {seen_g} vs {old}"
        );
    }
}

/// Timing of the set-up, fresh storage (the pre-issue-12 path) vs in place, interleaved
/// (`cargo test --release -p graspsynth-sub2 --lib -- --ignored
/// set_grasp_timing --nocapture`).
#[test]
#[ignore]
fn set_grasp_timing() {
    use std::time::Instant;
    for (name, insts) in same_shape_sets() {
        let mut kept = insts[0].clone();
        let mut ws = Sub2Solver::with_backend(Sub2Backend::Reduced);
        let (mut t_old, mut t_new) = (Vec::new(), Vec::new());
        for _round in 0..11 {
            let t = Instant::now();
            for _ in 0..200 {
                for inst in &insts {
                    inst.validate().unwrap();
                    let r = Reduced::new(inst).unwrap();
                    kept.clone_from(inst);
                    std::hint::black_box(&r);
                }
            }
            t_old.push(t.elapsed().as_nanos() as f64 / 3200.0);
            let t = Instant::now();
            for _ in 0..200 {
                for inst in &insts {
                    ws.set_grasp(inst).unwrap();
                }
            }
            t_new.push(t.elapsed().as_nanos() as f64 / 3200.0);
        }
        t_old.sort_by(f64::total_cmp);
        t_new.sort_by(f64::total_cmp);
        eprintln!(
            "{name}: ns per set-up, median of 11 rounds: before {:.0}, after {:.0} ({:.2}x)",
            t_old[5],
            t_new[5],
            t_new[5] / t_old[5]
        );
    }
}
