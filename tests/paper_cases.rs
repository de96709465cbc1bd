//! End-to-end: the paper's planar cases on R1 (SPEC §5) through the CLI's
//! library functions, and the task-file error messages.

use common::{check_two, root, run_options, tmpdir, variant, COARSE};
use graspsynth::run::{run_solve, RunArgs};
use graspsynth::table::TableFile;
use std::path::Path;

mod common;

fn solve(task: &Path, exhaustive: bool, threads: usize, top: usize, out: &Path) -> TableFile {
    run_solve(&RunArgs {
        task: task.to_path_buf(),
        top: Some(top),
        threads: Some(threads),
        exhaustive,
        no_early_exit: false,
        out: Some(out.to_path_buf()),
        progress: false,
        ..Default::default()
    })
    .unwrap_or_else(|e| panic!("{e:#}"))
    .0
}

fn same_grasps(a: &TableFile, b: &TableFile) {
    assert_eq!(a.grasps.len(), b.grasps.len());
    for (x, y) in a.grasps.iter().zip(&b.grasps) {
        assert_eq!(x.rho, y.rho, "rank {}", x.rank);
        assert_eq!(
            (x.base_index, &x.tips, &x.branches),
            (y.base_index, &y.tips, &y.branches)
        );
        assert_eq!(x.binding, y.binding);
    }
}

#[test]
fn branch_and_bound_equals_exhaustive_on_coarse_paper_cases() {
    for case in ["paper_case1.toml", "paper_case2.toml"] {
        let t = variant(case, &COARSE, "bnb");
        let out = tmpdir(&format!("bnb_{case}"));
        let bnb = solve(&t, false, 2, 5, &out);
        let exh = solve(&t, true, 2, 5, &out);
        std::fs::remove_file(&t).ok();
        assert!(
            !bnb.grasps.is_empty(),
            "{case}: no feasible grasp on the coarse grid"
        );
        same_grasps(&bnb, &exh);
        assert_eq!(exh.method, "exhaustive");
        // Branch and bound solves fewer Subproblem 2 than the exhaustive pass.
        assert!(
            bnb.search["sub2_total"] < exh.search["sub2_total"],
            "{case}: {:?} vs {:?}",
            bnb.search,
            exh.search
        );
        // The table files exist and the CSV has one row per grasp.
        let csv = std::fs::read_to_string(out.join("table.csv")).unwrap();
        assert_eq!(csv.lines().count(), exh.grasps.len() + 1);
    }
}

#[test]
fn table_is_identical_with_one_and_two_threads() {
    let t = variant("paper_case1.toml", &COARSE, "threads");
    let out = tmpdir("threads");
    let one = solve(&t, false, 1, 5, &out.join("1"));
    let two = solve(&t, false, 2, 5, &out.join("2"));
    std::fs::remove_file(&t).ok();
    assert_eq!(one.grasps, two.grasps);
    assert_eq!(one.search, two.search);
    assert_eq!(one.counts, two.counts);
}

#[test]
fn paper_case_2_optimum_has_one_contact_per_finger() {
    let out = tmpdir("case2");
    let t = solve(&root().join("tasks/paper_case2.toml"), false, 0, 3, &out);
    let best = &t.grasps[0];
    assert_eq!(best.contacts_per_finger, vec![1, 1], "{best:?}");
    // Of the paper's order (0.393 N m on its own geometry).
    assert!(best.rho > 0.2 && best.rho < 0.8, "rho = {}", best.rho);
    // rho is the worst peak torque: it equals the largest per-joint worst torque.
    let peak = best.worst_torque.iter().cloned().fold(0.0, f64::max);
    assert!((peak - best.rho).abs() < 1e-6, "{peak} vs {}", best.rho);
}

#[test]
fn paper_case_1_enveloping_grasp_wins() {
    let out = tmpdir("case1");
    let t = solve(&root().join("tasks/paper_case1.toml"), false, 0, 10, &out);
    let best = &t.grasps[0];
    assert!(best.enveloping, "{best:?}");
    // The enveloping finger's first joint sits on X = (-0.005, -0.065): with the
    // mounts at +-0.005 from the base centre, the palm is at (0, -0.07).
    assert!(
        (best.base[0] - 0.0).abs() < 1e-12 && (best.base[1] + 0.07).abs() < 1e-12,
        "{:?}",
        best.base
    );
    let single = t
        .grasps
        .iter()
        .find(|g| !g.enveloping)
        .expect("a single-contact grasp in the top 10");
    assert!(single.rho > best.rho);
    assert!(
        best.rho > 0.1 && best.rho < 0.6 && single.rho < 0.8,
        "{} {}",
        best.rho,
        single.rho
    );
}

#[test]
fn check_counts_add_up_and_pruned_csv_lists_every_pruned_candidate() {
    let t = variant("paper_case2.toml", &COARSE, "check");
    let out = tmpdir("check");
    let (report, csv) = check_two(&t, &out);
    std::fs::remove_file(&t).ok();
    // "N candidates considered ..., K pass every check"
    let words: Vec<&str> = report.split_whitespace().collect();
    let num = |after: &str| -> u64 {
        let i = words.iter().position(|w| *w == after).unwrap();
        words[i - 1].replace(',', "").parse().unwrap()
    };
    let considered = num("candidates");
    let passed = num("pass");
    let rows = std::fs::read_to_string(&csv).unwrap().lines().count() as u64 - 1;
    assert_eq!(considered, passed + rows, "{report}");
    let total_line = report.lines().find(|l| l.starts_with("total")).unwrap();
    let sum: u64 = total_line
        .split_whitespace()
        .skip(1)
        .map(|v| v.parse::<u64>().unwrap())
        .sum();
    assert_eq!(sum, rows);
    assert!(report.contains("joint_limit") && report.contains("finger_object"));
}

#[test]
fn render_draws_the_grasp() {
    let t = variant("paper_case1.toml", &COARSE, "render");
    let out = tmpdir("render");
    let table = solve(&t, false, 2, 2, &out);
    let svg = graspsynth::render::render_svg(
        &graspsynth::render::read_table(&out.join("table.json")).unwrap(),
        1,
    )
    .unwrap();
    std::fs::remove_file(&t).ok();
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    // Object at B_r plus 4 ghosts, palm, two fingers at 5 poses, the X mark.
    assert_eq!(svg.matches("<polygon").count(), 5 + 1);
    assert_eq!(svg.matches("<polyline").count(), 2 * 5);
    let n_contacts: usize = table.grasps[0].contacts_per_finger.iter().sum();
    assert_eq!(svg.matches("contact on").count(), n_contacts);
    assert!(svg.contains("centre of the required rotation"));
}

fn task_error(edits: &[(&str, &str)]) -> String {
    let t = variant("paper_case1.toml", edits, "err");
    let e = graspsynth::run::load_setup(&t).map(|_| ()).unwrap_err();
    std::fs::remove_file(&t).ok();
    format!("{e:#}")
}

#[test]
fn task_errors_name_the_key() {
    let e = task_error(&[("mu = 0.5", "mu = -0.5")]);
    assert!(
        e.contains("contacts.mu") && e.contains("must be > 0"),
        "{e}"
    );
    let e = task_error(&[("mu = 0.5", "mu = 0.5\nfriction = 2")]);
    assert!(e.contains("friction"), "{e}");
    let e = task_error(&[("step = 0.005 }", "step = -1.0 }")]);
    assert!(e.contains("base.x") && e.contains("step"), "{e}");
    let e = task_error(&[("count = 40", "count = 0")]);
    assert!(e.contains("contacts.count"), "{e}");
    let e = task_error(&[("kind = \"rotations\"", "kind = \"spin\"")]);
    assert!(e.contains("spin"), "{e}");
    let e = task_error(&[(
        "urdf = \"../robots/planar_two_finger.urdf\"",
        "urdf = \"../robots/nothere.urdf\"",
    )]);
    assert!(e.contains("nothere.urdf"), "{e}");
}

#[test]
fn render_candidate_highlights_the_offending_link() {
    let s = graspsynth::run::load_setup(&root().join("tasks/paper_case1.toml")).unwrap();
    // Base 24 = (-0.035, -0.15): finger 2's tip on point 39 (left edge, near
    // the lower-left corner) with finger 1 on point 0: finger 2's link 2
    // enters the object's bottom edge (the generator's first failure).
    let svg = graspsynth::render_pruned::render_candidate_svg(&s, 24, &[0, 39], &[1, 0]).unwrap();
    assert!(
        svg.contains("finger_object") && svg.contains("f2_link2"),
        "{svg}"
    );
    let magenta: Vec<&str> = svg.lines().filter(|l| l.contains("#e040fb")).collect();
    assert_eq!(magenta.len(), 1, "{svg}");
    assert!(magenta[0].contains("<title>f2_link2</title>"));
    // A candidate that passes draws nothing in magenta.
    let ok = graspsynth::render_pruned::render_candidate_svg(&s, 0, &[0, 1], &[0, 0]).unwrap();
    assert!(ok.contains("pruned") || ok.contains("passes"));
    assert!(graspsynth::render_pruned::parse_candidate("24:0,39").is_err());
}

#[test]
fn render_candidate_rejects_a_candidate_that_does_not_exist() {
    let s = graspsynth::run::load_setup(&root().join("tasks/paper_case1.toml")).unwrap();
    let e = graspsynth::render_pruned::render_candidate_svg(&s, 24, &[0, 39], &[1]).unwrap_err();
    assert!(format!("{e:#}").contains("no such candidate"), "{e:#}");
}

#[test]
fn search_checkpoints_its_table_and_solve_replaces_the_checkpoint() {
    use search::solve::{run_planar, Progress};
    let t = variant("paper_case1.toml", &COARSE, "ckpt");
    let s = graspsynth::run::load_setup(&t).unwrap();
    let out = tmpdir("ckpt");
    let partial = out.join("partial.json");
    let progress = Progress {
        checkpoint: Some(partial.clone()),
        ..Progress::default()
    };
    let opts = run_options(task::Method::BranchAndBound, 3, 2);
    let run = run_planar(&s, &opts, &progress).unwrap();
    // The checkpoint holds the last table the search saw: the final one.
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&partial).unwrap()).unwrap();
    assert_eq!(v["format"], "graspsynth.partial/1");
    assert_eq!(v["complete"], false);
    let g = v["grasps"].as_array().unwrap();
    assert_eq!(g.len(), run.table.len());
    for (c, r) in g.iter().zip(&run.table) {
        assert_eq!(c["rho"].as_f64().unwrap(), r.rho);
        let cand = &run.candidates[r.candidate];
        assert_eq!(c["base_index"].as_u64().unwrap() as usize, cand.base_index);
    }
    // solve writes the table and removes its checkpoint.
    let table = solve(&t, false, 2, 3, &out);
    std::fs::remove_file(&t).ok();
    assert!(!partial.exists());
    assert!(out.join("table.json").exists());
    assert_eq!(table.grasps[0].rho, run.table[0].rho);
}
