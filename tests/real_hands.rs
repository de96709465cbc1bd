//! The shipped real-hand tasks (issue 11), reduced: Barrett and Robotiq
//! (joint-space sweep contacts) on the YCB soup can, Rubik's cube, mug
//! (Barrett) and cracker box (Robotiq), and the whole Allegro (IK) on the
//! soup can, the mug, the Rubik's cube and the banana. Each reduced task must give a non-empty table, the branch and
//! bound must equal the exhaustive search, every row's q must lie within
//! the joint limits with every worst torque within the URDF effort limit
//! (where the URDF gives one), and every swept tip contact must be the tip
//! ball touching its contact point (checked from the forward kinematics,
//! not from the generator) with the whole hand passing the interference
//! check at every pose. The Barrett and Robotiq tasks (planar fingers: `J`
//! rank-deficient, the lift exactly in the plane) must give the same table
//! with the reduced Subproblem 2 solver and with clarabel (issue 11: the
//! reduced solver used to call every such grasp statically infeasible).

use candidates::candidate::ContactKind;
use candidates::spatial_setup::{spatial_setup, SpatialSetup};
use common::{root, run_options};
use geometry::{CheckScratch, TipContact};
use model::{forward_kinematics, tip_position, HandData};
use search::solve::{run_spatial, Progress, RunOptions, SpatialRunOutput};
use task::{Method, Task};

mod common;

/// Shipped task `name` with text replacements (each must apply), or `None`
/// when the third-party data is turned off.
fn reduced(name: &str, edits: &[(&str, &str)]) -> Option<SpatialSetup> {
    model::testutil::shared_data()?;
    let path = root().join("tasks").join(format!("{name}.toml"));
    let mut text = std::fs::read_to_string(&path).unwrap();
    for (a, b) in edits {
        assert!(text.contains(a), "{name}: '{a}' not in the shipped task");
        text = text.replacen(a, b, 1);
    }
    Some(spatial_setup(&Task::from_toml_str(&text, &path).unwrap()).unwrap())
}

fn options(s: &SpatialSetup, method: Method) -> RunOptions {
    RunOptions {
        early_exit: method != Method::Exhaustive,
        solver: search::solve::backend(s.task.file.search.solver),
        ..run_options(method, 3, 2)
    }
}

/// Branch and bound vs exhaustive (no early exit): same ranks, same rho.
fn bnb_equals_exhaustive(s: &SpatialSetup) -> SpatialRunOutput {
    let p = Progress::default();
    let bnb = run_spatial(s, &options(s, Method::BranchAndBound), &p).unwrap();
    let exh = run_spatial(s, &options(s, Method::Exhaustive), &p).unwrap();
    assert!(!bnb.run.table.is_empty(), "{}: empty table", s.task.name);
    assert_eq!(bnb.run.table.len(), exh.run.table.len());
    for (a, b) in bnb.run.table.iter().zip(&exh.run.table) {
        assert!(
            (a.rho - b.rho).abs() <= 1e-9 * b.rho.max(1.0),
            "{} rank {}: bnb {} vs exhaustive {}",
            s.task.name,
            a.rank,
            a.rho,
            b.rho
        );
        assert_eq!(a.candidate, b.candidate, "{} rank {}", s.task.name, a.rank);
    }
    assert_eq!(bnb.run.candidates, exh.run.candidates);
    bnb
}

/// Every row: q within the joint limits at every pose, and every joint's
/// worst torque within its URDF effort limit (Robotiq: 100 N m; the Barrett
/// URDF gives none, effort 0 = no limit).
fn within_limits(s: &SpatialSetup, out: &SpatialRunOutput) {
    let hand = &s.hand;
    for row in &out.run.table {
        let c = &out.run.candidates[row.candidate];
        for (pi, pg) in c.poses.iter().enumerate() {
            for (k, &q) in pg.q.iter().enumerate() {
                assert!(
                    hand.q_lower[k] - 1e-9 <= q && q <= hand.q_upper[k] + 1e-9,
                    "{} rank {} pose {pi}: {} = {q} outside [{}, {}]",
                    s.task.name,
                    row.rank,
                    hand.q_names[k],
                    hand.q_lower[k],
                    hand.q_upper[k]
                );
            }
        }
        assert_eq!(row.worst_torque.len(), hand.nq());
        for (k, &tau) in row.worst_torque.iter().enumerate() {
            let effort = hand.joints[hand.q_joint[k]].effort;
            assert!(
                effort <= 0.0 || tau <= effort,
                "{} rank {}: {} needs {tau} N m > effort {effort}",
                s.task.name,
                row.rank,
                hand.q_names[k]
            );
        }
    }
}

/// Every tip contact of every table row: the tip ball (centre from the
/// forward kinematics of the row's q) touches its contact point from
/// outside along the normal, |c - p| = r and (c - p) / r = -n (n into the
/// object), and the whole hand passes the interference check. Returns the
/// number of swept tip contacts seen.
fn tips_touch(s: &SpatialSetup, out: &SpatialRunOutput) -> usize {
    let hand = &s.hand;
    let mut data = HandData::new(hand);
    let mut scratch = CheckScratch::new(&s.shapes);
    let mut swept = 0;
    for row in &out.run.table {
        let c = &out.run.candidates[row.candidate];
        for (pi, pg) in c.poses.iter().enumerate() {
            forward_kinematics(hand, &mut data, &pg.q);
            let mut tips: Vec<Option<TipContact>> = vec![None; hand.fingers.len()];
            for k in pg.contacts.iter().filter(|k| k.kind.is_tip()) {
                let r = hand.fingers[k.finger].tip_radius;
                let c_w = c
                    .X_WP
                    .transform_point(&tip_position(hand, &data, k.finger).into())
                    .coords;
                let d = c_w - k.p_W;
                assert!(
                    (d.norm() - r).abs() < 1e-6,
                    "{} rank {} pose {pi}: ball centre {} m from its contact (radius {r})",
                    s.task.name,
                    row.rank,
                    d.norm()
                );
                assert!((d / r + k.n_W).norm() < 1e-4, "normal off");
                if matches!(k.kind, ContactKind::SweptTip { .. }) {
                    swept += 1;
                }
                tips[k.finger] = Some(TipContact {
                    p_W: k.p_W,
                    n_W: -k.n_W,
                });
            }
            s.shapes
                .check(
                    hand,
                    &data,
                    &c.X_WP,
                    &s.object,
                    &pg.X_WO,
                    &tips,
                    &s.tol,
                    &mut scratch,
                )
                .unwrap_or_else(|e| panic!("{} rank {} pose {pi}: {e:?}", s.task.name, row.rank));
        }
    }
    swept
}

/// The table of `out` (the task's solver) equals the other Subproblem 2
/// backend's (reduced vs clarabel): same grasps rank by rank (same grasp
/// group, palm pose and contact points; the representative IK branch may
/// differ where the branches' rho tie to rounding) and rho within
/// clarabel's accuracy, `max(1e-7 rho, 1e-9)`.
fn same_table_with_both_solvers(s: &SpatialSetup, out: &SpatialRunOutput) {
    let name = &s.task.name;
    let (other, label) = match s.task.file.search.solver {
        task::SolverKind::Reduced => (sub2::Sub2Backend::Clarabel, "clarabel"),
        task::SolverKind::Clarabel => (sub2::Sub2Backend::Reduced, "reduced"),
    };
    let opts = RunOptions {
        solver: other,
        ..options(s, Method::BranchAndBound)
    };
    let oth = run_spatial(s, &opts, &Progress::default()).unwrap();
    let (a, b) = (&out.run.table, &oth.run.table);
    assert_eq!(a.len(), b.len(), "{name}: {label}'s table");
    for (x, y) in a.iter().zip(b) {
        let (cx, cy) = (
            &out.run.candidates[x.candidate],
            &oth.run.candidates[y.candidate],
        );
        let what = format!(
            "{name} rank {}: task's solver {} vs {label} {}",
            x.rank, x.rho, y.rho
        );
        assert!(
            (x.rho - y.rho).abs() <= sub2::agree_tol(x.rho.min(y.rho)),
            "{what}"
        );
        assert_eq!(x.group, y.group, "{what}");
        assert_eq!(
            (cx.base_index, &cx.tips),
            (cy.base_index, &cy.tips),
            "{what}"
        );
    }
}

/// A reduced Barrett task: every finger swept (`mode = "sweep"`), a
/// non-empty table equal to the exhaustive search and to the other
/// solver's, limits, every tip swept and touching.
fn barrett_reduced(name: &str, edits: &[(&str, &str)]) {
    let Some(s) = reduced(name, edits) else {
        return;
    };
    let out = bnb_equals_exhaustive(&s);
    same_table_with_both_solvers(&s, &out);
    for f in &out.report.fingers {
        assert_eq!(f.generation, "sweep", "{name} {}", f.finger);
        assert!(f.sweep_touching > 0 && f.kept > 0, "{name} {f:?}");
    }
    within_limits(&s, &out);
    let n = tips_touch(&s, &out);
    assert_eq!(
        n,
        out.run.table.len() * 3 * s.poses.len(),
        "{name}: every tip is swept"
    );
}

/// A reduced Robotiq task: `auto` sweeps only the planar middle finger, a
/// non-empty table equal to the exhaustive search and to the other
/// solver's, limits, one swept tip per pose, every tip touching.
fn robotiq_reduced(name: &str, edits: &[(&str, &str)]) {
    let Some(s) = reduced(name, edits) else {
        return;
    };
    let gens: Vec<&str> = s
        .hand
        .fingers
        .iter()
        .enumerate()
        .map(
            |(f, _)| match candidates::spatial_gen::finger_generation(&s.hand, f, &s.gen) {
                task::ContactGeneration::Sweep => "sweep",
                _ => "ik",
            },
        )
        .collect();
    assert_eq!(
        gens,
        ["ik", "ik", "sweep"],
        "{name}: auto: only the planar middle finger"
    );
    let out = bnb_equals_exhaustive(&s);
    same_table_with_both_solvers(&s, &out);
    within_limits(&s, &out);
    let n = tips_touch(&s, &out);
    assert_eq!(
        n,
        out.run.table.len() * s.poses.len(),
        "{name}: one swept tip per pose"
    );
}

#[test]
fn barrett_soup_can_reduced_sweeps_every_finger_and_bnb_equals_exhaustive() {
    barrett_reduced(
        "barrett_soup_can",
        &[
            ("standoff = [0.1, 0.11]", "standoff = [0.1]"),
            ("max_options_per_finger = 8", "max_options_per_finger = 4"),
        ],
    );
}

#[test]
fn barrett_rubiks_cube_reduced_sweeps_every_finger_and_bnb_equals_exhaustive() {
    barrett_reduced(
        "barrett_rubiks_cube",
        &[
            ("standoff = [0.07, 0.08]", "standoff = [0.07]"),
            ("max_options_per_finger = 8", "max_options_per_finger = 4"),
        ],
    );
}

#[test]
fn barrett_mug_reduced_sweeps_every_finger_and_bnb_equals_exhaustive() {
    barrett_reduced(
        "barrett_mug",
        &[
            ("standoff = [0.08, 0.09]", "standoff = [0.09]"),
            ("max_options_per_finger = 8", "max_options_per_finger = 4"),
        ],
    );
}

#[test]
fn robotiq_soup_can_reduced_sweeps_the_middle_finger_and_bnb_equals_exhaustive() {
    robotiq_reduced(
        "robotiq_soup_can",
        &[(
            "standoff = [0.08, 0.085, 0.09, 0.095]",
            "standoff = [0.085, 0.09]",
        )],
    );
}

#[test]
fn robotiq_rubiks_cube_reduced_sweeps_the_middle_finger_and_bnb_equals_exhaustive() {
    robotiq_reduced(
        "robotiq_rubiks_cube",
        &[
            ("standoff = [0.05, 0.055, 0.06, 0.065]", "standoff = [0.05]"),
            ("count = 120", "count = 60"),
        ],
    );
}

#[test]
fn robotiq_cracker_box_reduced_sweeps_the_middle_finger_and_bnb_equals_exhaustive() {
    robotiq_reduced(
        "robotiq_cracker_box",
        &[(
            "standoff = [0.135, 0.14, 0.145, 0.15]",
            "standoff = [0.135]",
        )],
    );
}

#[test]
fn allegro_four_fingers_soup_can_reduced_bnb_equals_exhaustive() {
    allegro_reduced(
        "allegro_soup_can",
        &[
            ("standoff = [0.075, 0.09]", "standoff = [0.09]"),
            (
                "rolls = [0.0, 1.5707963267948966]",
                "rolls = [1.5707963267948966]",
            ),
            ("max_options_per_finger = 5", "max_options_per_finger = 3"),
        ],
    );
}

/// A reduced whole-Allegro task (IK on every finger): four fingers, a
/// non-empty table equal to the exhaustive search, limits, every tip ball
/// touching its contact and the whole hand clear at every pose.
fn allegro_reduced(name: &str, edits: &[(&str, &str)]) {
    let Some(s) = reduced(name, edits) else {
        return;
    };
    assert_eq!(s.hand.fingers.len(), 4, "{name}: the whole hand");
    let out = bnb_equals_exhaustive(&s);
    assert!(
        out.report.fingers.iter().all(|f| f.generation.is_empty()),
        "{name}: IK on every finger"
    );
    within_limits(&s, &out);
    assert_eq!(tips_touch(&s, &out), 0, "{name}: no swept tip");
    for row in &out.run.table {
        let c = &out.run.candidates[row.candidate];
        let fingers: std::collections::BTreeSet<usize> =
            c.poses[0].contacts.iter().map(|k| k.finger).collect();
        assert_eq!(
            fingers.len(),
            4,
            "{name} rank {}: every finger holds",
            row.rank
        );
    }
}

#[test]
fn allegro_four_fingers_mug_reduced_bnb_equals_exhaustive() {
    allegro_reduced(
        "allegro_mug_4f",
        &[
            ("standoff = [0.06, 0.075]", "standoff = [0.075]"),
            (
                "rolls = [0.0, 1.5707963267948966]",
                "rolls = [1.5707963267948966]",
            ),
            ("max_options_per_finger = 5", "max_options_per_finger = 3"),
        ],
    );
}

#[test]
fn allegro_four_fingers_rubiks_cube_reduced_bnb_equals_exhaustive() {
    allegro_reduced(
        "allegro_rubiks_cube",
        &[
            ("standoff = [0.06, 0.075]", "standoff = [0.06]"),
            (
                "rolls = [0.0, 1.5707963267948966]",
                "rolls = [1.5707963267948966]",
            ),
            ("max_options_per_finger = 5", "max_options_per_finger = 3"),
        ],
    );
}

#[test]
fn allegro_four_fingers_banana_reduced_bnb_equals_exhaustive() {
    allegro_reduced(
        "allegro_banana",
        &[
            ("standoff = [0.05, 0.06]", "standoff = [0.05]"),
            (
                "rolls = [3.141592653589793, 1.5707963267948966]",
                "rolls = [3.141592653589793]",
            ),
            ("max_options_per_finger = 5", "max_options_per_finger = 3"),
        ],
    );
}
