//! End-to-end tests of the spatial pipeline (issue #5): the project's
//! three-finger hand on project-made objects, and three fingers of the
//! third-party Allegro hand on the YCB mug from ../shared/data.

use candidates::spatial_setup::{spatial_setup, SpatialSetup};
use common::{root, run_options, tmpdir};
use geometry::{tip_error, CheckScratch, TipContact};
use graspsynth::run::{load_spatial_setup, run_solve, RunArgs};
use graspsynth::table::{candidate_from_grasp, TableFile};
use model::{forward_kinematics, HandData};
use search::solve::{run_spatial, spatial_evaluator, Progress, RunOptions};
use search::sub1::{sub1, Sub1Options, Sub1Result};
use std::path::Path;
use sub2::Sub2Solver;
use task::{Method, Task};

mod common;

fn small_setup() -> SpatialSetup {
    let t = Task::from_toml_str(
        common::SMALL_SPHERE,
        &root().join("tasks/small_sphere.toml"),
    )
    .unwrap();
    spatial_setup(&t).unwrap()
}

#[test]
fn branch_and_bound_equals_exhaustive_spatial() {
    let s = small_setup();
    let p = Progress::default();
    let bnb = run_spatial(&s, &run_options(Method::BranchAndBound, 4, 2), &p).unwrap();
    let exh = run_spatial(
        &s,
        &RunOptions {
            early_exit: false,
            ..run_options(Method::Exhaustive, 4, 1)
        },
        &p,
    )
    .unwrap();
    assert!(
        bnb.run.searched.len() >= 4,
        "too few candidates: {}",
        bnb.run.searched.len()
    );
    assert!(!bnb.run.table.is_empty());
    assert_eq!(bnb.run.table.len(), exh.run.table.len());
    for (a, b) in bnb.run.table.iter().zip(&exh.run.table) {
        assert!(
            (a.rho - b.rho).abs() <= 1e-9 * b.rho.max(1.0),
            "rank {}: bnb {} vs exhaustive {}",
            a.rank,
            a.rho,
            b.rho
        );
    }
    assert_eq!(bnb.run.table[0].candidate, exh.run.table[0].candidate);
    // Determinism across thread counts: the same candidates and report.
    assert_eq!(bnb.report, exh.report);
    assert_eq!(bnb.run.candidates, exh.run.candidates);
}

/// Each pose of a table row's candidate, re-checked from the row alone:
/// forward kinematics from its joint angles, its tip contacts (the table's
/// outward normals turned inward), and today's whole-hand interference check.
/// `each(pose, grasp at the pose, hand data, tips, check)` returns false to
/// stop.
fn each_pose_check(
    s: &SpatialSetup,
    cand: &candidates::candidate::Candidate,
    mut each: impl FnMut(
        usize,
        &candidates::candidate::PoseGrasp,
        &HandData,
        &[Option<TipContact>],
        geometry::CheckOutcome<'_>,
    ) -> bool,
) {
    let mut data = HandData::new(&s.hand);
    let mut scratch = CheckScratch::new(&s.shapes);
    for (pi, pg) in cand.poses.iter().enumerate() {
        forward_kinematics(&s.hand, &mut data, &pg.q);
        let mut tips: Vec<Option<TipContact>> = vec![None; s.hand.fingers.len()];
        for c in pg.contacts.iter().filter(|c| c.kind.is_tip()) {
            tips[c.finger] = Some(TipContact {
                p_W: c.p_W,
                n_W: -c.n_W,
            });
        }
        let check = s.shapes.check(
            &s.hand,
            &data,
            &cand.X_WP,
            &s.object,
            &pg.X_WO,
            &tips,
            &s.tol,
            &mut scratch,
        );
        if !each(pi, pg, &data, &tips, check) {
            return;
        }
    }
}

/// Re-check every grasp of a table from the table alone: within limits,
/// tips on their contact points, the whole-hand interference check finding
/// exactly the table's link contacts, and Subproblem 1 giving the table's
/// rho.
fn recheck(table: &TableFile) {
    let s = load_spatial_setup(Path::new(&table.task)).unwrap();
    let hand = &s.hand;
    assert!(!table.grasps.is_empty(), "empty table");
    for g in &table.grasps {
        let cand = candidate_from_grasp(&s, g).unwrap();
        each_pose_check(&s, &cand, |pi, pg, data, tips, check| {
            assert!(
                hand.within_limits(&pg.q, 1e-9),
                "rank {} pose {pi}: limits",
                g.rank
            );
            for c in pg.contacts.iter().filter(|c| c.kind.is_tip()) {
                let t = tips[c.finger].as_ref().unwrap();
                let e = tip_error(hand, data, &cand.X_WP, c.finger, t);
                assert!(e < 1e-6, "rank {} pose {pi}: tip off by {e} m", g.rank);
            }
            assert!(
                tips.iter().all(|t| t.is_some()),
                "a finger without a tip contact"
            );
            let links =
                check.unwrap_or_else(|e| panic!("rank {} pose {pi}: interference {e:?}", g.rank));
            let table_links: Vec<_> = pg
                .contacts
                .iter()
                .filter(|c| c.kind == candidates::candidate::ContactKind::Surface)
                .collect();
            assert_eq!(links.len(), table_links.len(), "rank {} pose {pi}", g.rank);
            for (a, b) in links.iter().zip(&table_links) {
                assert_eq!(a.link, b.link);
                assert!((a.p_W - b.p_W).norm() < 1e-9);
            }
            true
        });
        let cs = [cand];
        let eval = spatial_evaluator(&s, &cs);
        let mut ws = Sub2Solver::new();
        match sub1(&mut ws, &eval, 0, &Sub1Options::default())
            .unwrap()
            .result
        {
            Sub1Result::Feasible { rho, .. } => assert!(
                (rho - g.rho).abs() <= 1e-6 * g.rho.max(1e-3),
                "rank {}: re-check rho {rho} vs table {}",
                g.rank,
                g.rho
            ),
            r => panic!("rank {}: re-check gives {r:?}", g.rank),
        }
    }
}

#[test]
fn shipped_spatial_task_table_passes_independent_recheck_and_renders() {
    let dir = std::env::temp_dir().join(format!("graspsynth_spatial_{}", std::process::id()));
    let (table, out) = run_solve(&RunArgs {
        task: root().join("tasks/spatial_box.toml"),
        top: Some(3),
        out: Some(dir.clone()),
        ..Default::default()
    })
    .unwrap();
    assert_eq!(table.mode, "spatial");
    assert!(table.generation.is_some());
    assert_eq!(table.grasps[0].base.len(), 6);
    // The written file round-trips and re-checks.
    let t2 = graspsynth::render::read_table(&out.join("table.json")).unwrap();
    assert_eq!(t2, table);
    recheck(&t2);
    let csv = std::fs::read_to_string(out.join("table.csv")).unwrap();
    assert!(csv.starts_with("rank,rho_Nm,base_index,base_x,base_y,base_z,base_roll"));
    // Scene export.
    let (obj, mtl) = graspsynth::render::render_scene(&t2, 1, 0, "scene.mtl").unwrap();
    assert!(obj.contains("mtllib scene.mtl") && obj.contains("o object"));
    assert!(obj.contains("o contact_0") && obj.contains("o force_0"));
    assert!(mtl.contains("newmtl object"));
    assert!(graspsynth::render::render_svg(&t2, 1).is_err());
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn approach_keys_are_validated_by_name() {
    let bad = |from: &str, to: &str| {
        let text = common::SMALL_SPHERE.replace(from, to);
        Task::from_toml_str(&text, &root().join("tasks/x.toml"))
            .unwrap_err()
            .to_string()
    };
    assert!(bad("standoff = [0.085]", "standoff = [-1.0]").contains("base.standoff[0]"));
    assert!(bad("directions = 4", "directions = 0").contains("base.directions"));
    assert!(bad("directions = 4", "directions = [[0.0, 0.0, 0.0]]").contains("base.directions[0]"));
    assert!(bad("half_angle = 0.5", "half_angle = 2.0").contains("refs.gravitational.half_angle"));
    assert!(bad("[search]", "[generation]\nik_seeds = 0\n[search]").contains("generation.ik_seeds"));
}

#[test]
fn allegro_three_fingers_on_the_ycb_mug() {
    let Some(data) = model::testutil::shared_data() else {
        return;
    };
    assert!(
        data.join("hands/allegro_right/allegro_hand_right.urdf")
            .is_file()
            && data.join("objects/ycb/mug.urdf").is_file(),
        "Allegro hand or YCB mug missing under {}",
        data.display()
    );
    // tasks/allegro_mug.toml, made smaller for the dev profile; the shared
    // data folder may be elsewhere (GRASPSYNTH_SHARED_DATA).
    let text = common::shipped_task_text("allegro_mug.toml", &data)
        .replace(
            "directions = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]",
            "directions = [[0.0, -1.0, 0.0]]",
        )
        .replace("standoff = [0.06, 0.075]", "standoff = [0.075]")
        .replace(
            "kind = \"perturbations\"\ntranslation = 0.003",
            "kind = \"translations\"\nz = [0.0, 0.003]",
        );
    let dir = std::env::temp_dir().join(format!("graspsynth_allegro_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let task = root().join("tasks/allegro_mug_test.toml");
    let tmp_task = dir.join("allegro_mug_test.toml");
    // Relative paths resolve against the task file: keep it in tasks/ terms.
    let text = text.replace("\"../robots/", &format!("\"{}/robots/", root().display()));
    std::fs::write(&tmp_task, &text).unwrap();
    let _ = task;
    let (table, _) = run_solve(&RunArgs {
        task: tmp_task,
        top: Some(2),
        out: Some(dir.join("out")),
        ..Default::default()
    })
    .unwrap();
    let g = table.generation.as_ref().unwrap();
    eprintln!("{}", graspsynth::table::generation_summary(g));
    assert!(!table.grasps.is_empty(), "no feasible grasp");
    assert!(table.grasps[0].rho > 0.0 && table.grasps[0].rho < 1.0);
    assert_eq!(table.fingers, ["index", "middle", "thumb"]);
    recheck(&table);
    let _ = std::fs::remove_dir_all(dir);
}

/// Re-check a grasp of a fixture (a table row written before issue 11) with
/// today's interference rules: returns the first (pose, prune reason).
fn first_interference(fixture: &str, task: &Path) -> Option<(usize, geometry::PruneReason)> {
    let text = std::fs::read_to_string(root().join("tests/data").join(fixture)).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let g: graspsynth::table::GraspOut = serde_json::from_value(v["grasp"].clone()).unwrap();
    let s = load_spatial_setup(task).unwrap();
    let cand = candidate_from_grasp(&s, &g).unwrap();
    let mut first = None;
    each_pose_check(&s, &cand, |pi, _, _, _, check| match check {
        Ok(_) => true,
        Err(e) => {
            first = Some((pi, e));
            false
        }
    });
    first
}

#[test]
fn issue11_penetrating_grasps_of_the_old_rules_are_pruned() {
    // tasks/spatial_mug.toml's old rank 1: finger f2's tip ball touches its
    // contact but overlaps a second handle piece by 3.7 mm at every pose.
    let (pose, e) = first_interference(
        "issue11_spatial_mug_rank1.json",
        &root().join("tasks/spatial_mug.toml"),
    )
    .expect("the old rank 1 of spatial_mug must be interference now");
    let hand = load_spatial_setup(&root().join("tasks/spatial_mug.toml"))
        .unwrap()
        .hand;
    assert_eq!(pose, 0, "{e:?}");
    assert_eq!(
        e,
        geometry::PruneReason::FingerObject {
            finger: 1,
            link: hand.link_index("f2_tip").unwrap()
        }
    );
    // tasks/allegro_mug.toml's old rank 1: the thumb's tip link enters the
    // mug 1.21 mm (outside its tip ball) at a z-perturbed pose (the 3 mm
    // move of the mug along -z relative to the palm).
    let Some(data) = model::testutil::shared_data() else {
        return;
    };
    let text = common::shipped_task_text("allegro_mug.toml", &data);
    let dir = std::env::temp_dir().join(format!("graspsynth_issue11_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let task = dir.join("allegro_mug.toml");
    std::fs::write(&task, text).unwrap();
    let (pose, e) = first_interference("issue11_allegro_mug_rank1.json", &task)
        .expect("the old rank 1 of allegro_mug must be interference now");
    let s = load_spatial_setup(&task).unwrap();
    let z = s.poses[pose].translation.vector - s.poses[0].translation.vector;
    assert!(
        z.z.abs() > 0.0 && z.x.abs() < 1e-12 && z.y.abs() < 1e-12,
        "pose {pose}: {z:?}, {e:?}"
    );
    match e {
        geometry::PruneReason::FingerObject { finger, .. } => {
            assert_eq!(s.hand.fingers[finger].name, "thumb")
        }
        e => panic!("{e:?}"),
    }
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn effort_limits_prune_exactly_the_grasps_above_the_limit_and_the_ratio_objective_scales() {
    use candidates::candidate::PruneReason;
    use search::solve::DistinctMode;
    use std::sync::atomic::Ordering;
    let all_with = |p: &Progress, s: &SpatialSetup, effort_limits: bool, objective, method| {
        run_spatial(
            s,
            &RunOptions {
                early_exit: false,
                distinct: DistinctMode::Candidates,
                effort_limits,
                objective,
                ..run_options(method, 100_000, 2)
            },
            p,
        )
        .unwrap()
        .run
    };
    let p = Progress::default();
    let all = |s: &SpatialSetup, effort_limits: bool, objective, method| {
        all_with(&p, s, effort_limits, objective, method)
    };
    let mut s = small_setup();
    s.gen.max_candidates = 48; // keep the four full evaluations short
    let free = all(&s, false, task::Objective::Torque, Method::Exhaustive);
    let rhos: Vec<f64> = free.table.iter().map(|r| r.rho).collect();
    assert!(rhos.len() >= 6, "{} feasible", rhos.len());
    // Every joint's effort at the median rho: exactly the grasps above it
    // need more than some joint's limit (all limits equal, so the effort
    // ratio is rho / effort).
    let e = rhos[rhos.len() / 2];
    for j in s.hand.joints.iter_mut() {
        j.effort = e;
    }
    let above = rhos.iter().filter(|&&r| r > e * (1.0 + 1e-9)).count();
    assert!(above > 0);
    for method in [Method::Exhaustive, Method::BranchAndBound] {
        let pm = Progress::default();
        let lim = all_with(&pm, &s, true, task::Objective::Torque, method);
        let kept: Vec<f64> = lim.table.iter().map(|r| r.rho).collect();
        assert_eq!(kept, rhos[..rhos.len() - above], "{method:?}");
        if method == Method::Exhaustive {
            assert_eq!(lim.gen.total(PruneReason::EffortLimit), above as u64);
            // Every feasible candidate is tested; those with rho / effort
            // clearly below 1 without a solve (the weighted optimum is at
            // most rho / effort), the others by the weighted Subproblem 1.
            let sure = rhos
                .iter()
                .filter(|&&r| r * (1.0 / e) <= 1.0 - 1e-6)
                .count();
            assert!(sure > 0 && sure < rhos.len() - above);
            assert_eq!(pm.effort_shortcuts.load(Ordering::Relaxed), sure as u64);
        }
    }
    // The effort-ratio objective: rho / effort for every candidate, same order.
    let ratio = all(&s, false, task::Objective::EffortRatio, Method::Exhaustive);
    assert_eq!(ratio.table.len(), free.table.len());
    for (a, b) in ratio.table.iter().zip(&free.table) {
        assert_eq!(a.candidate, b.candidate);
        assert!(
            (a.rho - b.rho / e).abs() <= 1e-7 * a.rho,
            "{} vs {}",
            a.rho,
            b.rho / e
        );
        // Worst torques are reported in N m.
        let wa = a.worst_torque.iter().cloned().fold(0.0, f64::max);
        assert!(
            (wa - b.rho).abs() <= 1e-6 * b.rho.max(1e-3),
            "{wa} vs {}",
            b.rho
        );
    }
}

/// Issue 11 (5): `solve --pruned` lists the effort-limit eliminations in
/// pruned.csv. Small sphere cut to 32 candidates; every joint's URDF effort
/// (a copy of the hand URDF) set between two neighbouring values of the
/// unlimited exhaustive rho list. The exhaustive run without early exit
/// tests every feasible candidate, so its `effort_limit` rows must be
/// exactly the candidates whose unlimited rho exceeds the limit (all limits
/// equal: the effort ratio is rho / effort); so must a branch and bound
/// run whose table cannot fill. Each file has as many such rows as its table's
/// `pruned.effort_limit`, and its other rows are `check`'s pruned.csv, line
/// for line; `--pruned` leaves the table as it is.
#[test]
fn solve_pruned_csv_lists_exactly_the_effort_limit_eliminations() {
    use graspsynth::run::run_check;
    let dir = tmpdir("effort_pruned_csv");
    let abs = |p: &str| root().join(p).display().to_string();
    let task_for = |urdf: &str, name: &str| {
        let text = common::SMALL_SPHERE
            .replace("\"../robots/tri_finger.urdf\"", &format!("{urdf:?}"))
            .replace(
                "\"../robots/tri_finger.toml\"",
                &format!("{:?}", abs("robots/tri_finger.toml")),
            )
            .replace(
                "\"../objects/sphere.stl\"",
                &format!("{:?}", abs("objects/sphere.stl")),
            )
            .replace("top_k = 4", "top_k = 4\ndistinct = \"candidates\"")
            + "[generation]\nmax_candidates = 32\n";
        assert!(text.contains(&format!("{urdf:?}")) && text.contains("distinct"));
        let p = dir.join(format!("{name}.toml"));
        std::fs::write(&p, text).unwrap();
        p
    };
    let solve = |task: &Path, out: &str, exhaustive: bool, pruned: bool| {
        run_solve(&RunArgs {
            task: task.to_path_buf(),
            top: exhaustive.then_some(100_000),
            exhaustive,
            no_early_exit: exhaustive,
            threads: Some(2),
            out: Some(dir.join(out)),
            pruned,
            ..Default::default()
        })
        .unwrap()
        .0
    };
    let key = |b: usize, tips: &[usize], br: &[u8]| {
        let j = |v: Vec<String>| v.join(" ");
        (
            b,
            j(tips.iter().map(|t| t.to_string()).collect()),
            j(br.iter().map(|t| t.to_string()).collect()),
        )
    };
    // The unlimited list (URDF efforts 2 N m, far above every rho).
    let free = solve(
        &task_for(&abs("robots/tri_finger.urdf"), "free"),
        "free",
        true,
        false,
    );
    assert_eq!(free.pruned["effort_limit"], 0);
    let mut rhos: Vec<f64> = free.grasps.iter().map(|g| g.rho).collect();
    assert!(rhos.len() >= 6, "{} feasible", rhos.len());
    rhos.sort_by(f64::total_cmp);
    let urdf = std::fs::read_to_string(root().join("robots/tri_finger.urdf")).unwrap();
    assert!(urdf.contains("effort=\"2\""));
    // Every effort between the i-th and (i+1)-th smallest rho (0-based):
    // the task, the limit and the candidates above it.
    let limited = |i: usize| {
        assert!(rhos[i + 1] > rhos[i] * (1.0 + 1e-6), "a gap after rho #{i}");
        let e = 0.5 * (rhos[i] + rhos[i + 1]);
        let above: std::collections::BTreeSet<_> = free
            .grasps
            .iter()
            .filter(|g| g.rho > e)
            .map(|g| key(g.base_index, &g.tips, &g.branches))
            .collect();
        assert_eq!(above.len(), rhos.len() - i - 1);
        let u = dir.join(format!("tri_finger_limited_{i}.urdf"));
        std::fs::write(&u, urdf.replace("effort=\"2\"", &format!("effort=\"{e}\""))).unwrap();
        (
            task_for(&u.display().to_string(), &format!("limited_{i}")),
            e,
            above,
        )
    };
    let m = rhos.len() / 2;
    let (task, e, above) = limited(m);
    let (_, check_csv) = run_check(&RunArgs {
        task: task.clone(),
        out: Some(dir.join("check")),
        ..Default::default()
    })
    .unwrap();
    let check_csv = std::fs::read_to_string(check_csv).unwrap();
    // The effort rows of a solve's pruned.csv (and its other lines).
    let rows = |out: &str| {
        let text = std::fs::read_to_string(dir.join(out).join("pruned.csv")).unwrap();
        let (mut effort, mut other) = (std::collections::BTreeSet::new(), String::new());
        for line in text.lines() {
            let c: Vec<&str> = line.splitn(16, ',').collect();
            if c[13] == "effort_limit" {
                assert_eq!(c[0], "candidate", "{line}");
                let parse = |s: &str| {
                    s.split(' ')
                        .map(|v| v.parse::<usize>().unwrap())
                        .collect::<Vec<_>>()
                };
                let br: Vec<u8> = parse(c[12]).iter().map(|&b| b as u8).collect();
                assert!(
                    effort.insert(key(c[1].parse().unwrap(), &parse(c[11]), &br)),
                    "{line}"
                );
            } else {
                other += line;
                other.push('\n');
            }
        }
        (effort, other)
    };
    let exh = solve(&task, "exh", true, true);
    let (effort, other) = rows("exh");
    assert_eq!(
        effort, above,
        "exhaustive: every candidate above the limit, no other"
    );
    assert_eq!(exh.pruned["effort_limit"], effort.len() as u64);
    assert_eq!(other, check_csv);
    eprintln!(
        "limit {e} N m: {} of {} feasible candidates above it",
        above.len(),
        rhos.len()
    );
    // Branch and bound with two grasps within the limits, fewer than K = 4:
    // the table never fills, so no bound eliminates anything and every
    // feasible candidate is evaluated to the end and tested: its rows are
    // again exactly the candidates above the limit.
    let (task, e, above) = limited(1);
    let bnb = solve(&task, "bnb", false, true);
    assert_eq!(bnb.grasps.len(), 2);
    let (effort, other) = rows("bnb");
    assert_eq!(effort, above, "branch and bound, limit {e}");
    eprintln!(
        "branch and bound, limit {e} N m: {} effort_limit rows",
        effort.len()
    );
    assert_eq!(bnb.pruned["effort_limit"], effort.len() as u64);
    assert_eq!(other, check_csv);
    let plain = solve(&task, "plain", false, false);
    assert!(!dir.join("plain/pruned.csv").exists());
    let rows_of = |t: &TableFile| {
        t.grasps
            .iter()
            .map(|g| (g.rho.to_bits(), key(g.base_index, &g.tips, &g.branches)))
            .collect::<Vec<_>>()
    };
    assert_eq!(rows_of(&plain), rows_of(&bnb));
    assert_eq!(plain.pruned, bnb.pruned);
    let _ = std::fs::remove_dir_all(dir);
}

/// tasks/allegro_mug_dense.toml cut to 16 palm poses (8 Fibonacci approach
/// directions x 1 stand-off x 2 rolls), 60 contact points, at most 3 options
/// per finger and 40 candidates, written to a fresh directory `name`:
/// (directory, task path).
fn dense_cut(data: &Path, name: &str) -> (std::path::PathBuf, std::path::PathBuf) {
    let mut text = common::shipped_task_text("allegro_mug_dense.toml", data);
    for (from, to) in [
        ("directions = 60", "directions = 8"),
        ("standoff = [0.06, 0.0675, 0.075]", "standoff = [0.0675]"),
        (
            "rolls = [0.0, 1.0471975511965976, 2.0943951023931953, 3.141592653589793, -2.0943951023931953, -1.0471975511965976]",
            "rolls = [0.0, 3.141592653589793]",
        ),
        ("count = 200", "count = 60"),
        ("max_options_per_finger = 6", "max_options_per_finger = 3"),
        ("max_candidates = 20000", "max_candidates = 40"),
    ] {
        assert!(text.contains(from), "edit did not apply: {from}");
        text = text.replace(from, to);
    }
    let dir = tmpdir(name);
    let path = dir.join("allegro_mug_dense_reduced.toml");
    std::fs::write(&path, &text).unwrap();
    (dir, path)
}

/// The dense four-finger yardstick (tasks/allegro_mug_dense.toml) cut down
/// to 16 palm poses (8 Fibonacci approach directions x 1 stand-off x 2
/// rolls), 60 contact points, at most 3 options per finger and 40
/// candidates (all four fingers, every object pose, acceleration and
/// gravity vertex kept): branch and bound gives the exhaustive table (same
/// candidates, same rho bit for bit, same binding triples, rank by rank)
/// with fewer Subproblem 2 solves, and generation progress is reported to
/// the end. (A cut to 2 palm poses keeps no candidate through the checks
/// since issue 11's tip-ball rule; this one keeps 40 of 270.)
#[test]
fn dense_allegro_reduced_bnb_equals_exhaustive() {
    let Some(data) = model::testutil::shared_data() else {
        return;
    };
    let (dir, path) = dense_cut(&data, "dense_reduced");
    let t = Task::from_file(&path).unwrap();
    let s = spatial_setup(&t).unwrap();
    assert_eq!(s.hand.fingers.len(), 4);
    let p = Progress::default();
    let bnb = run_spatial(&s, &run_options(Method::BranchAndBound, 5, 2), &p).unwrap();
    let w = p.work.snapshot();
    assert_eq!(w.label, "table: worst torques per row");
    assert_eq!(w.done, w.total);
    let exh = run_spatial(
        &s,
        &RunOptions {
            early_exit: false,
            ..run_options(Method::Exhaustive, 5, 2)
        },
        &Progress::default(),
    )
    .unwrap();
    assert!(
        bnb.run.searched.len() >= 5,
        "too few candidates: {}",
        bnb.run.searched.len()
    );
    let key = |r: &search::solve::TableRow| (r.candidate, r.rho.to_bits(), r.binding);
    let a: Vec<_> = bnb.run.table.iter().map(key).collect();
    let b: Vec<_> = exh.run.table.iter().map(key).collect();
    assert_eq!(a.len(), 5, "table of the top 5");
    assert_eq!(b.len(), 5, "exhaustive table of the top 5");
    for (rank, (x, y)) in a.iter().zip(&b).enumerate() {
        assert_eq!(x, y, "rank {}: branch and bound vs exhaustive", rank + 1);
    }
    let st = bnb.run.search.as_ref().unwrap();
    let ex = exh.run.search.as_ref().unwrap();
    assert!(
        st.sub2_total() < ex.sub2_total(),
        "{} vs {}",
        st.sub2_total(),
        ex.sub2_total()
    );
    let _ = std::fs::remove_dir_all(dir);
}

/// The generation's whole-hand check reusing the per-finger and palm checks
/// (`HandShapes::check_reusing`, issue 12) and its reachability cull (a
/// target's remaining IK seeds skipped when `TipReach` proves it out of
/// reach) give what the generation with every whole-hand check run in full
/// and every seed run gives: the same candidates (compared by their `Debug`
/// text, which prints every float's shortest round-trip digits), stage
/// counts, generation counts and pruned records, on four Allegro fingers
/// (the dense cut), the Barrett and the Robotiq hands (mimic joints), and
/// the reuse and the cull do happen.
#[test]
fn whole_hand_check_reuse_equals_full_checks() {
    let Some(data) = model::testutil::shared_data() else {
        return;
    };
    let (dir, dense) = dense_cut(&data, "reuse_full");
    let mut paths = vec![dense];
    for name in ["barrett_soup_can.toml", "robotiq_soup_can.toml"] {
        let p = dir.join(name);
        std::fs::write(&p, common::shipped_task_text(name, &data)).unwrap();
        paths.push(p);
    }
    for (pi, p) in paths.iter().enumerate() {
        let s = spatial_setup(&Task::from_file(p).unwrap()).unwrap();
        let a = candidates::spatial_gen::generate_spatial(&s, true);
        let b = candidates::spatial_gen::generate_spatial_reference(&s, true);
        let what = p.display();
        assert!(!a.candidates.is_empty(), "{what}: no candidate");
        assert!(a.work.reused_checks > 0, "{what}: no reuse");
        assert_eq!(b.work.reused_checks, 0, "{what}");
        assert_eq!(b.work.ik_culled, 0, "{what}");
        // The Allegro fingers have reachability bounds (revolute joints,
        // finite limits): targets are culled there, with fewer IK runs.
        if pi == 0 {
            assert!(a.work.ik_culled > 0, "{what}: no target culled");
            assert!(a.work.ik_solves < b.work.ik_solves, "{what}");
        }
        assert_eq!(a.candidates.len(), b.candidates.len(), "{what}");
        for (i, (x, y)) in a.candidates.iter().zip(&b.candidates).enumerate() {
            assert_eq!(format!("{x:?}"), format!("{y:?}"), "{what}: candidate {i}");
        }
        assert_eq!(a.report, b.report, "{what}");
        assert_eq!(a.stats, b.stats, "{what}");
        assert_eq!(a.pruned, b.pruned, "{what}");
        assert_eq!(a.finger_pruned, b.finger_pruned, "{what}");
        assert_eq!(
            a.work.interference_checks, b.work.interference_checks,
            "{what}"
        );
    }
    let _ = std::fs::remove_dir_all(dir);
}

/// `check` then `solve` with the candidate cache on (issue 12): `solve`
/// reads the generation `check` stored (the file is left as it was, not
/// regenerated and rewritten) and its table is the table of a `solve`
/// without the cache, every field but the timings.
#[test]
fn solve_after_check_reads_the_candidate_cache_and_gives_the_same_table() {
    let t = common::small_sphere_file("cache");
    let dir = tmpdir("cache");
    let args = |out: &Path, cache: bool| RunArgs {
        task: t.clone(),
        out: Some(out.to_path_buf()),
        threads: Some(2),
        top: Some(4),
        cache,
        ..Default::default()
    };
    let (cached, plain) = (dir.join("cached"), dir.join("plain"));
    graspsynth::run::run_check(&args(&cached, true)).unwrap();
    let file = cached.join(graspsynth::cache::CACHE_FILE);
    let state = || {
        (
            std::fs::read(&file).unwrap(),
            std::fs::metadata(&file).unwrap().modified().unwrap(),
        )
    };
    let written = state();
    let (a, _) = run_solve(&args(&cached, true)).unwrap();
    assert!(
        written == state(),
        "solve rewrote the cache instead of reading it"
    );
    let (b, _) = run_solve(&args(&plain, false)).unwrap();
    assert!(!plain.join(graspsynth::cache::CACHE_FILE).exists());
    assert!(!a.grasps.is_empty());
    let compared = |t: &TableFile| {
        let mut v = serde_json::to_value(t).unwrap();
        v.as_object_mut().unwrap().remove("timings_s");
        v
    };
    assert_eq!(compared(&a), compared(&b));
    std::fs::remove_file(&t).ok();
    std::fs::remove_dir_all(&dir).ok();
}
