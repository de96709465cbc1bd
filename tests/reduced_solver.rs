//! End-to-end: the reduced-space Subproblem 2 solver (issue #7) gives the
//! same grasp tables as clarabel on coarse copies of both paper cases, and
//! the `--check-solver` mode finds no disagreement.

use common::{root, run_options, variant, COARSE};
use graspsynth::run::{run_solve, RunArgs};
use graspsynth::table::TableFile;
use std::path::{Path, PathBuf};
use sub2::math::DVec;
use task::SolverKind;

mod common;

/// A coarse-grid copy of a shipped paper task.
fn coarse(task: &str) -> PathBuf {
    variant(
        task,
        &COARSE,
        &format!("reduced_{}", task.trim_end_matches(".toml")),
    )
}

fn solve(task: &Path, solver: Option<SolverKind>, check: bool, out: &Path) -> TableFile {
    run_solve(&RunArgs {
        task: task.to_path_buf(),
        top: Some(5),
        threads: Some(2),
        out: Some(out.to_path_buf()),
        solver,
        check_solver: check,
        ..Default::default()
    })
    .unwrap_or_else(|e| panic!("{e:#}"))
    .0
}

/// Clarabel's table `c` and the reduced solver's `r`: the same grasps (base,
/// tips, branches, binding) in the same order, rho within max(1e-7 rho, 1e-9).
fn assert_same_grasps(c: &TableFile, r: &TableFile, label: &str) {
    assert_eq!(c.grasps.len(), r.grasps.len(), "{label}");
    for (x, y) in c.grasps.iter().zip(&r.grasps) {
        assert!(
            (x.rho - y.rho).abs() <= (1e-7 * x.rho.abs()).max(1e-9),
            "{label} rank {}: clarabel {} reduced {}",
            x.rank,
            x.rho,
            y.rho
        );
        assert_eq!(
            (x.base_index, &x.tips, &x.branches, &x.binding),
            (y.base_index, &y.tips, &y.branches, &y.binding),
            "{label} rank {}",
            x.rank
        );
    }
}

/// One Subproblem 2 solved by both solvers.
struct Triple<'a> {
    candidate: usize,
    pose: usize,
    data: &'a search::sub1::PoseData,
    r_dd: &'a DVec,
    w_d: &'a DVec,
    g_r: &'a DVec,
    reduced: Option<f64>,
    clarabel: Option<f64>,
}

/// Solve every Subproblem 2 (all poses and vertex pairs) of the candidates
/// `picks` with the reduced solver and clarabel, handing each to `judge`.
/// Returns (triples, infeasible for the reduced solver, its counters).
fn both_solvers_on_every_triple(
    eval: &search::eval::GraspEvaluator<'_>,
    picks: impl IntoIterator<Item = usize>,
    mut judge: impl FnMut(&Triple<'_>),
) -> (usize, usize, sub2::Sub2Counters) {
    use sub2::{Sub2Backend, Sub2Solver};
    let tv = &eval.vertices;
    let mut wr = Sub2Solver::with_backend(Sub2Backend::Reduced);
    let mut wc = Sub2Solver::with_backend(Sub2Backend::Clarabel);
    let (mut n, mut infeasible) = (0, 0);
    for k in picks {
        for p in 0..tv.n_poses() {
            let pd = eval.compute(k, p);
            wr.set_grasp(&pd.inst).unwrap();
            wc.set_grasp(&pd.inst).unwrap();
            for a in &tv.acc[p] {
                for (xi, w) in tv.force[p].iter().enumerate() {
                    let g = pd.g_r_for(xi).unwrap();
                    let reduced = wr.solve_value(a, w, g).unwrap().rho();
                    let clarabel = wc.solve_value(a, w, g).unwrap().rho();
                    judge(&Triple {
                        candidate: k,
                        pose: p,
                        data: &pd,
                        r_dd: a,
                        w_d: w,
                        g_r: g,
                        reduced,
                        clarabel,
                    });
                    n += 1;
                    infeasible += reduced.is_none() as usize;
                }
            }
        }
    }
    (n, infeasible, wr.counters())
}

#[test]
fn reduced_and_clarabel_give_the_same_tables_on_coarse_paper_cases() {
    for case in ["paper_case1.toml", "paper_case2.toml"] {
        let task = coarse(case);
        let dir =
            std::env::temp_dir().join(format!("graspsynth_reduced_{}_{case}", std::process::id()));
        let c = solve(&task, Some(SolverKind::Clarabel), false, &dir.join("c"));
        let r = solve(&task, Some(SolverKind::Reduced), false, &dir.join("r"));
        let d = solve(&task, None, false, &dir.join("d"));
        let k = solve(&task, None, true, &dir.join("k"));
        let _ = std::fs::remove_file(&task);
        assert!(!c.grasps.is_empty(), "{case}: no grasp");
        // Default = reduced, bit for bit; check mode = clarabel's answers.
        for (x, y) in r.grasps.iter().zip(&d.grasps) {
            assert_eq!(x.rho.to_bits(), y.rho.to_bits());
        }
        for (x, y) in c.grasps.iter().zip(&k.grasps) {
            assert_eq!(x.rho.to_bits(), y.rho.to_bits());
        }
        assert_same_grasps(&c, &r, case);
        for (x, y) in c.grasps.iter().zip(&r.grasps) {
            // Worst torques are computed with clarabel in both runs.
            assert_eq!(x.worst_torque, y.worst_torque);
        }
    }
}

/// Regression: on real Case I grasps, every Subproblem 2 triple (not only
/// those a search visits) gets the same feasibility from both solvers. An
/// infeasible program used to look feasible to the reduced solver "at
/// infinity" (rho ~ 1e13) when the friction rows were nearly parallel to the
/// internal-force direction; such solutions now go to clarabel.
#[test]
fn same_feasibility_on_every_triple_of_real_grasps() {
    use search::solve::{planar_evaluator, run_planar, Progress};
    let s = graspsynth::run::load_setup(&root().join("tasks/paper_case1.toml")).unwrap();
    let opts = run_options(task::Method::BranchAndBound, 0, 2);
    let out = run_planar(&s, &opts, &Progress::default()).unwrap();
    let kept: Vec<_> = out
        .searched
        .iter()
        .map(|&k| out.candidates[k].clone())
        .collect();
    let eval = planar_evaluator(&s, &kept);
    // Every 100th candidate, and 4720 (the one that exposed the bug).
    let picks = (0..kept.len())
        .step_by(100)
        .chain([4720.min(kept.len() - 1)]);
    let (n, infeasible, _) = both_solvers_on_every_triple(&eval, picks, |t| {
        let (k, p, r, c) = (t.candidate, t.pose, t.reduced, t.clarabel);
        assert_eq!(
            r.is_some(),
            c.is_some(),
            "candidate {k} pose {p}: reduced {r:?} vs clarabel {c:?}"
        );
        if let (Some(r), Some(c)) = (r, c) {
            assert!(
                (r - c).abs() <= 2e-7 * c.abs().max(1e-2),
                "candidate {k} pose {p}: {r} vs {c}"
            );
        }
    });
    assert!(
        n > 30_000 && infeasible > 1000,
        "{n} triples, {infeasible} infeasible"
    );
}

/// `graspsynth solve tasks/spatial_box.toml` (exact second-order friction
/// cones, solved by the reduced solver's interior-point path) gives the same
/// table with `--solver reduced` and `--solver clarabel`, and
/// `--check-solver` drives the search with clarabel (bit for bit; it used
/// to be ignored by spatial tasks, which then ran the task's solver).
#[test]
fn spatial_box_same_table_with_reduced_and_clarabel() {
    let task = root().join("tasks/spatial_box.toml");
    let dir =
        std::env::temp_dir().join(format!("graspsynth_reduced_spatial_{}", std::process::id()));
    let c = solve(&task, Some(SolverKind::Clarabel), false, &dir.join("c"));
    let r = solve(&task, Some(SolverKind::Reduced), false, &dir.join("r"));
    let k = solve(&task, Some(SolverKind::Reduced), true, &dir.join("k"));
    let _ = std::fs::remove_dir_all(&dir);
    assert!(!c.grasps.is_empty(), "no grasp");
    assert_same_grasps(&c, &r, "spatial_box");
    assert_eq!(c.grasps.len(), k.grasps.len());
    for (x, y) in c.grasps.iter().zip(&k.grasps) {
        assert_eq!(x.rho.to_bits(), y.rho.to_bits(), "rank {}", x.rank);
    }
}

/// Every Subproblem 2 of every other candidate of the spatial box task (exact
/// cones; all poses, acceleration and force vertices): the reduced solver
/// and clarabel agree on feasibility and rho (a 1e-12 clarabel solve judges
/// where they differ by more than `max(1e-7 |rho|, 1e-9)`).
#[test]
fn spatial_soc_same_answers_on_every_triple_of_real_grasps() {
    use search::solve::{run_spatial, spatial_evaluator, Progress};
    use sub2::solve_tight_value;
    use sub2::{agree_tol, tight_tol};
    let s = graspsynth::run::load_spatial_setup(&root().join("tasks/spatial_box.toml")).unwrap();
    let opts = run_options(task::Method::BranchAndBound, 0, 2);
    let out = run_spatial(&s, &opts, &Progress::default()).unwrap().run;
    let eval = spatial_evaluator(&s, &out.candidates);
    let mut judged = 0;
    let picks = (0..out.candidates.len()).step_by(2);
    let (n, infeasible, cr) = both_solvers_on_every_triple(&eval, picks, |t| {
        let (k, p, r, c) = (t.candidate, t.pose, t.reduced, t.clarabel);
        let ok = match (r, c) {
            (Some(r), Some(c)) => (r - c).abs() <= agree_tol(c),
            (None, None) => true,
            _ => false,
        };
        if !ok {
            judged += 1;
            let tight = solve_tight_value(&t.data.inst, t.r_dd, t.w_d, t.g_r).unwrap();
            let ok = match (r, tight) {
                (Some(r), Some(x)) => (r - x).abs() <= tight_tol(x),
                (None, None) => true,
                _ => false,
            };
            assert!(
                ok,
                "candidate {k} pose {p}: reduced {r:?} clarabel {c:?} tight {tight:?}"
            );
        }
    });
    eprintln!("{n} triples, {infeasible} infeasible, {judged} judged by a tight solve; {cr:?}");
    // (17,920 triples since issue 11's stricter tip rule and the corrected
    // tri_finger geometry; 23,000+ before.)
    assert!(
        n > 15_000 && infeasible > 100,
        "{n} triples, {infeasible} infeasible"
    );
    // The interior-point path answers nearly all of them itself.
    assert!(cr.reduced_solves * 100 > n as u64 * 99, "{cr:?}");
}
