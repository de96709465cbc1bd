//! End-to-end: `graspsynth inspect` on the shipped R1 hand, checked against
//! trigonometry and the closed-form planar 2-link dynamics.

use common::root;
use graspsynth::{run_inspect, InspectArgs};

mod common;

fn args(q: &str) -> InspectArgs {
    InspectArgs {
        urdf: root().join("robots/planar_two_finger.urdf"),
        hand: None,
        q: Some(q.into()),
        gravity: "0,-9.81,0".into(),
        package_path: vec![],
        json: true,
    }
}

#[test]
fn inspect_json_matches_closed_forms() {
    let (q1, q2, q3, q4): (f64, f64, f64, f64) = (2.1, -0.7, 0.5, 1.9);
    let out = run_inspect(&args(&format!(
        "f1_joint1={q1},f1_joint2={q2},f2_joint1={q3},f2_joint2={q4}"
    )))
    .unwrap();
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["format"], "graspsynth.inspect/1");
    assert_eq!(
        v["joints"],
        serde_json::json!(["f1_joint1", "f1_joint2", "f2_joint1", "f2_joint2"])
    );
    assert_eq!(v["planar"], true);
    let num = |x: &serde_json::Value| x.as_f64().unwrap();
    let (l, m, g) = (0.05, 0.025, 9.81);
    let (lc, i) = (l / 2.0, m * l * l / 12.0);
    // Finger 2 tip by trigonometry.
    let tip = &v["fingers"][1]["tip_position"];
    assert!((num(&tip[0]) - (0.005 + l * q3.cos() + l * (q3 + q4).cos())).abs() < 1e-12);
    assert!((num(&tip[1]) - (0.005 + l * q3.sin() + l * (q3 + q4).sin())).abs() < 1e-12);
    // Tip Jacobian of finger 2: d tip_x / d q4 = -l sin(q3 + q4).
    let jac = &v["fingers"][1]["tip_jacobian"];
    assert!((num(&jac[0][3]) + l * (q3 + q4).sin()).abs() < 1e-12);
    assert!((num(&jac[1][2]) - (l * q3.cos() + l * (q3 + q4).cos())).abs() < 1e-12);
    assert_eq!(num(&jac[0][0]), 0.0);
    // M_r of finger 1 and g_r.
    let mm = &v["mass_matrix"];
    let m11 = 2.0 * i + m * lc * lc + m * (l * l + lc * lc + 2.0 * l * lc * q2.cos());
    assert!((num(&mm[0][0]) - m11).abs() < 1e-15);
    let gr = &v["gravity_torque"];
    let g2 = m * lc * g * (q1 + q2).cos();
    assert!((num(&gr[1]) - g2).abs() < 1e-14);
}

#[test]
fn inspect_rejects_unknown_joint_and_bad_gravity() {
    let e = run_inspect(&args("f1_joint9=1")).unwrap_err().to_string();
    assert!(e.contains("f1_joint9") && e.contains("f1_joint1"), "{e}");
    let mut a = args("f1_joint1=2");
    a.gravity = "0,x,0".into();
    let e = format!("{:#}", run_inspect(&a).unwrap_err());
    assert!(e.contains("--gravity") && e.contains("'x'"), "{e}");
}
