//! End-to-end: the reduced-space Subproblem 2 solver (issue #7) gives the
//! same grasp tables as clarabel on coarse copies of both paper cases, and
//! the `--check-solver` mode finds no disagreement.

use graspsynth::run::{run_solve, RunArgs};
use graspsynth::table::TableFile;
use search::sub2::SolverKind;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A coarse-grid copy of a shipped task, next to it (relative paths resolve).
fn coarse(task: &str) -> PathBuf {
    let src = root().join("tasks").join(task);
    let mut text = std::fs::read_to_string(&src).unwrap();
    for (a, b) in [
        (
            "x = { from = -0.05, to = 0.05, step = 0.005 }",
            "x = { from = -0.03, to = 0.03, step = 0.01 }",
        ),
        (
            "y = { from = -0.155, to = -0.055, step = 0.005 }",
            "y = { from = -0.09, to = -0.06, step = 0.01 }",
        ),
    ] {
        assert!(text.contains(a), "{a} not in {task}");
        text = text.replace(a, b);
    }
    let p = root()
        .join("tasks")
        .join(format!(".test_reduced_{}_{task}", std::process::id()));
    std::fs::write(&p, text).unwrap();
    p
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
        assert_eq!(c.grasps.len(), r.grasps.len(), "{case}");
        for (x, y) in c.grasps.iter().zip(&r.grasps) {
            assert!(
                (x.rho - y.rho).abs() <= (1e-7 * x.rho.abs()).max(1e-9),
                "{case} rank {}: clarabel {} reduced {}",
                x.rank,
                x.rho,
                y.rho
            );
            assert_eq!(
                (x.base_index, &x.tips, &x.branches, &x.binding),
                (y.base_index, &y.tips, &y.branches, &y.binding),
                "{case} rank {}",
                x.rank
            );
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
    use search::solve::{planar_evaluator, run_planar, Progress, RunOptions};
    use search::sub2::{Sub2Backend, Sub2Solver};
    let s = graspsynth::run::load_setup(
        &PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tasks/paper_case1.toml"),
    )
    .unwrap();
    let opts = RunOptions {
        method: search::task::Method::BranchAndBound,
        top_k: 0,
        threads: 2,
        record_pruned: false,
        early_exit: true,
        solver: Default::default(),
    };
    let out = run_planar(&s, &opts, &Progress::default()).unwrap();
    let kept: Vec<_> = out
        .searched
        .iter()
        .map(|&k| out.candidates[k].clone())
        .collect();
    let eval = planar_evaluator(&s, &kept);
    let tv = eval.vertices.clone();
    let mut wr = Sub2Solver::with_backend(Sub2Backend::Reduced);
    let mut wc = Sub2Solver::with_backend(Sub2Backend::Clarabel);
    let (mut n, mut infeasible) = (0, 0);
    // Every 100th candidate, and 4720 (the one that exposed the bug).
    let picks: Vec<usize> = (0..kept.len())
        .step_by(100)
        .chain([4720.min(kept.len() - 1)])
        .collect();
    for k in picks {
        for p in 0..tv.n_poses() {
            let pd = eval.compute(k, p);
            wr.set_grasp(&pd.inst).unwrap();
            wc.set_grasp(&pd.inst).unwrap();
            for a in &tv.acc[p] {
                for (xi, w) in tv.force[p].iter().enumerate() {
                    let g = pd.g_r_for(xi).unwrap();
                    let r = wr.solve_value(a, w, g).unwrap().rho();
                    let c = wc.solve_value(a, w, g).unwrap().rho();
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
                    n += 1;
                    infeasible += r.is_none() as usize;
                }
            }
        }
    }
    assert!(
        n > 30_000 && infeasible > 1000,
        "{n} triples, {infeasible} infeasible"
    );
}

/// `graspsynth solve tasks/spatial_box.toml` (exact second-order friction
/// cones, solved by the reduced solver's interior-point path) gives the same
/// table with `--solver reduced` and `--solver clarabel`.
#[test]
fn spatial_box_same_table_with_reduced_and_clarabel() {
    let task = root().join("tasks/spatial_box.toml");
    let dir =
        std::env::temp_dir().join(format!("graspsynth_reduced_spatial_{}", std::process::id()));
    let c = solve(&task, Some(SolverKind::Clarabel), false, &dir.join("c"));
    let r = solve(&task, Some(SolverKind::Reduced), false, &dir.join("r"));
    let _ = std::fs::remove_dir_all(&dir);
    assert!(!c.grasps.is_empty(), "no grasp");
    assert_eq!(c.grasps.len(), r.grasps.len());
    for (x, y) in c.grasps.iter().zip(&r.grasps) {
        assert!(
            (x.rho - y.rho).abs() <= (1e-7 * x.rho.abs()).max(1e-9),
            "rank {}: clarabel {} reduced {}",
            x.rank,
            x.rho,
            y.rho
        );
        assert_eq!(
            (x.base_index, &x.tips, &x.branches, &x.binding),
            (y.base_index, &y.tips, &y.branches, &y.binding),
            "rank {}",
            x.rank
        );
    }
}

/// Every Subproblem 2 of every other candidate of the spatial box task (exact
/// cones; all poses, acceleration and force vertices): the reduced solver
/// and clarabel agree on feasibility and rho (a 1e-12 clarabel solve judges
/// where they differ by more than `max(1e-7 |rho|, 1e-9)`).
#[test]
fn spatial_soc_same_answers_on_every_triple_of_real_grasps() {
    use search::reduced::{agree_tol, tight_tol};
    use search::solve::{run_spatial, spatial_evaluator, Progress, RunOptions};
    use search::sub2::{solve_tight_value, Sub2Backend, Sub2Solver};
    let s = graspsynth::run::load_spatial_setup(&root().join("tasks/spatial_box.toml")).unwrap();
    let opts = RunOptions {
        method: search::task::Method::BranchAndBound,
        top_k: 0,
        threads: 2,
        record_pruned: false,
        early_exit: true,
        solver: Default::default(),
    };
    let out = run_spatial(&s, &opts, &Progress::default()).unwrap().run;
    let eval = spatial_evaluator(&s, &out.candidates);
    let tv = eval.vertices.clone();
    let mut wr = Sub2Solver::with_backend(Sub2Backend::Reduced);
    let mut wc = Sub2Solver::with_backend(Sub2Backend::Clarabel);
    let (mut n, mut infeasible, mut judged) = (0, 0, 0);
    for k in (0..out.candidates.len()).step_by(2) {
        for p in 0..tv.n_poses() {
            let pd = eval.compute(k, p);
            wr.set_grasp(&pd.inst).unwrap();
            wc.set_grasp(&pd.inst).unwrap();
            for a in &tv.acc[p] {
                for (xi, w) in tv.force[p].iter().enumerate() {
                    let g = pd.g_r_for(xi).unwrap();
                    let r = wr.solve_value(a, w, g).unwrap().rho();
                    let c = wc.solve_value(a, w, g).unwrap().rho();
                    let ok = match (r, c) {
                        (Some(r), Some(c)) => (r - c).abs() <= agree_tol(c),
                        (None, None) => true,
                        _ => false,
                    };
                    if !ok {
                        judged += 1;
                        let t = solve_tight_value(&pd.inst, a, w, g).unwrap();
                        let ok = match (r, t) {
                            (Some(r), Some(t)) => (r - t).abs() <= tight_tol(t),
                            (None, None) => true,
                            _ => false,
                        };
                        assert!(
                            ok,
                            "candidate {k} pose {p}: reduced {r:?} clarabel {c:?} tight {t:?}"
                        );
                    }
                    n += 1;
                    infeasible += r.is_none() as usize;
                }
            }
        }
    }
    let cr = wr.counters();
    eprintln!("{n} triples, {infeasible} infeasible, {judged} judged by a tight solve; {cr:?}");
    assert!(
        n > 20_000 && infeasible > 100,
        "{n} triples, {infeasible} infeasible"
    );
    // The interior-point path answers nearly all of them itself.
    assert!(cr.reduced_solves * 100 > n as u64 * 99, "{cr:?}");
}
