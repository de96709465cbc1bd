//! Malformed and oversized inputs (issue 14): every one is a clear error
//! (or a warning, where the input is legal but unlikely) naming the file,
//! the key or element and the cause; none panics, none starts work that
//! cannot finish. Inputs are generated here, small; nothing here runs a
//! search except one coarse paper case for the render checks.

mod common;

use common::{root, tmpdir, variant, COARSE};
use graspsynth::run::{run_check, run_plan, run_solve, RunArgs};
use std::path::{Path, PathBuf};

fn args(task: &Path, out: &Path) -> RunArgs {
    RunArgs {
        task: task.to_path_buf(),
        out: Some(out.to_path_buf()),
        ..Default::default()
    }
}

/// The error of `solve` on a variant of a shipped task (the variant file is removed).
fn solve_err(task: &str, edits: &[(&str, &str)], name: &str, f: impl Fn(&mut RunArgs)) -> String {
    let t = variant(task, edits, name);
    let out = tmpdir(&format!("malformed_{name}"));
    let mut a = args(&t, &out);
    f(&mut a);
    let r = run_solve(&a);
    std::fs::remove_file(&t).ok();
    std::fs::remove_dir_all(&out).ok();
    match r {
        Ok(_) => panic!("{name}: solve succeeded"),
        Err(e) => format!("{e:#}"),
    }
}

/// [`solve_err`] of a task with text edits, and the parts its message must name.
fn refused_by(task: &str, edits: &[(&str, &str)], name: &str, parts: &[&str]) {
    has(&solve_err(task, edits, name, |_| {}), parts);
}

/// [`refused_by`] with one text edit.
fn refused(task: &str, edit: (&str, &str), name: &str, parts: &[&str]) {
    refused_by(task, &[edit], name, parts);
}

fn has(e: &str, parts: &[&str]) {
    for p in parts {
        assert!(e.contains(p), "expected '{p}' in: {e}");
    }
}

// ---- Cost before work -------------------------------------------------

#[test]
fn huge_sets_are_refused_before_allocating_naming_the_key() {
    refused(
        "paper_case1.toml",
        ("count = 40", "count = 1000000000"),
        "pc",
        &["contacts.count", "memory", ".toml"],
    );
    refused(
        "spatial_box.toml",
        ("count = 150", "count = 1000000000"),
        "sc",
        &["contacts.count", "memory"],
    );
    // REFS arc (planar) and cone (spatial) with a huge count.
    refused(
        "paper_case1.toml",
        ("count = 33", "count = 1000000000"),
        "arc",
        &["refs.gravitational.count", "REFS vertices", "memory"],
    );
    refused(
        "spatial_box.toml",
        ("count = 4\n", "count = 2000000000\n"),
        "cone",
        &["refs.gravitational.count", "memory"],
    );
    // A base grid of ~1e11 points.
    refused(
        "paper_case1.toml",
        ("step = 0.005 }", "step = 0.0000003 }"),
        "grid",
        &["base.x, base.y", "palm poses", "memory"],
    );
}

#[test]
fn large_runs_need_acceptance_and_plan_prints_the_estimate() {
    let edits = [("directions = 14 ", "directions = 100000 ")];
    refused_by(
        "spatial_box.toml",
        &edits,
        "dirs",
        &["large run", "base.directions", "accept_large", "--plan"],
    );
    let t = variant("spatial_box.toml", &edits, "dirs_plan");
    let plan = run_plan(&RunArgs {
        task: t.clone(),
        ..Default::default()
    })
    .unwrap();
    std::fs::remove_file(&t).ok();
    // 100000 directions x 2 standoffs x 2 rolls palm poses, 150 points.
    has(
        &plan,
        &[
            "palm poses B",
            "400000",
            "LARGE",
            "expected time",
            "worst-case candidates",
        ],
    );
    let targets = format!("{} targets", 400_000u64 * 150);
    has(&plan, &[&targets]);
}

#[test]
fn a_large_refs_set_is_refused_before_it_is_built() {
    // Between a quarter and a half of this machine's memory at
    // task::size::VERTEX_BYTES per vertex: not "cannot fit", but large; the
    // loader must refuse it before building it (it used to build 10^8
    // vertices, 20 GB and 6 minutes, before the plan said LARGE).
    let budget = task::size::memory_budget_bytes() as f64;
    let n = (budget * 0.375 / task::size::VERTEX_BYTES) as u64;
    let edit = format!("count = {n}\n");
    let edits = [("count = 4\n", edit.as_str())];
    refused_by(
        "spatial_box.toml",
        &edits,
        "large_refs",
        &[
            "refs.gravitational.count",
            "a large set",
            "accept_large",
            "--accept-large",
        ],
    );
    let t = variant("spatial_box.toml", &edits, "large_refs_plan");
    let plan = run_plan(&RunArgs {
        task: t.clone(),
        ..Default::default()
    });
    std::fs::remove_file(&t).ok();
    has(
        &format!("{:#}", plan.unwrap_err()),
        &["refs.gravitational.count", "a large set"],
    );
}

#[test]
fn top_and_threads_are_bounded() {
    let e = solve_err("paper_case1.toml", &[], "top", |a| {
        a.top = Some(1_000_000_000)
    });
    // 441 bases x 40 x 39 tip assignments x 2 x 2 branches.
    has(&e, &["--top 1000000000", &format!("{}", 441 * 40 * 39 * 4)]);
    let e = solve_err("paper_case1.toml", &[], "thr", |a| {
        a.threads = Some(100_000)
    });
    has(&e, &["--threads", "at most"]);
    refused(
        "paper_case1.toml",
        ("threads = 0", "threads = 100000"),
        "thr_key",
        &["search.threads", "at most"],
    );
}

// ---- Task keys --------------------------------------------------------

#[test]
fn task_values_are_named_by_the_key_the_user_wrote() {
    refused(
        "paper_case1.toml",
        ("mu = 0.5", "mu = 0.0"),
        "mu",
        &["contacts.mu", "must be > 0", ".toml"],
    );
    refused(
        "spatial_box.toml",
        ("mass = 0.1 ", "weight = -1.0 "),
        "w",
        &["object.weight", "> 0"],
    );
    refused_by(
        "spatial_box.toml",
        &[
            ("mass = 0.1 ", "weight = 1.0 "),
            (
                "mode = \"spatial\"",
                "mode = \"spatial\"\ngravity = [0.0, 0.0, 0.0]",
            ),
            ("[refs.gravitational]", "[refs.other]"),
        ],
        "g0",
        &["gravity", "zero", "object.mass"],
    );
    refused(
        "paper_case2.toml",
        (
            "x = [-0.01, -0.005, 0.0, 0.005, 0.01]\ny = [-0.01, -0.005, 0.0, 0.005, 0.01]",
            "x = []\ny = []",
        ),
        "tr",
        &["poses", "translations", "empty"],
    );
    // A degenerate outline names the file and the key.
    refused(
        "paper_case1.toml",
        (
            "outline = [[-0.025, -0.05], [0.025, -0.05], [0.025, 0.05], [-0.025, 0.05]]",
            "outline = [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]",
        ),
        "ol",
        &["object.outline", "zero area", ".toml"],
    );
}

// ---- Output directory -------------------------------------------------

#[test]
fn out_is_checked_before_the_work() {
    let d = tmpdir("malformed_out");
    let file = d.join("a_file");
    std::fs::write(&file, "x").unwrap();
    let t = root().join("tasks/paper_case1.toml");
    let e = format!("{:#}", run_solve(&args(&t, &file)).unwrap_err());
    has(&e, &["--out", "existing file"]);
    let e = format!("{:#}", run_solve(&args(&t, &file.join("sub"))).unwrap_err());
    has(&e, &["--out", "cannot create"]);
    let e = format!("{:#}", run_check(&args(&t, &file)).unwrap_err());
    has(&e, &["--out", "existing file"]);
    std::fs::remove_dir_all(&d).ok();
}

// ---- Hands ------------------------------------------------------------

fn load(urdf: &Path, desc: Option<&Path>) -> Result<model::Hand, String> {
    graspsynth::load_hand_cli(urdf, desc, &[]).map_err(|e| format!("{e:#}"))
}

fn chain_urdf(n: usize, mesh: Option<&str>) -> String {
    let mut s = String::from("<robot name=\"chain\">\n<link name=\"l0\"/>\n");
    for i in 1..=n {
        match mesh {
            Some(m) if i == n => s += &format!(
                "<link name=\"l{i}\"><collision><geometry><mesh filename=\"{m}\"/></geometry></collision></link>\n"
            ),
            _ => s += &format!("<link name=\"l{i}\"/>\n"),
        }
        s += &format!(
            "<joint name=\"j{i}\" type=\"revolute\"><parent link=\"l{}\"/><child link=\"l{i}\"/><origin xyz=\"0.01 0 0\"/><axis xyz=\"0 0 1\"/><limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/></joint>\n",
            i - 1
        );
    }
    s + "</robot>\n"
}

#[test]
fn hand_errors_name_the_element() {
    let d = tmpdir("malformed_hand");
    // Two fingers naming the same tip link.
    let urdf = root().join("robots/planar_two_finger.urdf");
    let desc = d.join("dup.toml");
    std::fs::write(
        &desc,
        "[[finger]]\nname = \"a\"\ntip_link = \"f1_link2\"\n[[finger]]\nname = \"b\"\ntip_link = \"f1_link2\"\n",
    )
    .unwrap();
    let e = load(&urdf, Some(&desc)).unwrap_err();
    has(
        &e,
        &[
            "dup.toml",
            "finger 'b'.tip_link",
            "already the tip of finger 'a'",
        ],
    );
    // An empty collision mesh file.
    std::fs::write(d.join("empty.stl"), b"").unwrap();
    let u = d.join("emptymesh.urdf");
    std::fs::write(&u, chain_urdf(2, Some("empty.stl"))).unwrap();
    let e = load(&u, None).unwrap_err();
    has(&e, &["emptymesh.urdf", "l2", "empty.stl", "empty file"]);
    // Truncated XML: where it ends.
    let text = chain_urdf(3, None);
    let u = d.join("trunc.urdf");
    std::fs::write(&u, &text[..text.len() / 2]).unwrap();
    let e = load(&u, None).unwrap_err();
    has(&e, &["trunc.urdf", "line", "truncated"]);
    // A task file next to the URDF is not taken as its description.
    let u = d.join("hand.urdf");
    std::fs::write(&u, chain_urdf(2, None)).unwrap();
    std::fs::write(
        d.join("hand.toml"),
        "mode = \"planar\"\n[hand]\nurdf = \"hand.urdf\"\n",
    )
    .unwrap();
    let h = load(&u, None).unwrap();
    assert!(
        h.warnings
            .iter()
            .any(|w| w.contains("hand.toml") && w.contains("task file")),
        "{:?}",
        h.warnings
    );
    let e = load(&u, Some(&d.join("hand.toml"))).unwrap_err();
    has(&e, &["hand.toml", "task file", "not a hand description"]);
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn a_long_chain_loads_and_inspect_output_stays_linear() {
    let d = tmpdir("malformed_chain");
    let u = d.join("chain.urdf");
    let n = 2000;
    std::fs::write(&u, chain_urdf(n, None)).unwrap();
    let h = load(&u, None).unwrap();
    assert_eq!(h.nq(), n);
    let a = graspsynth::InspectArgs {
        urdf: u.clone(),
        hand: None,
        q: Some("j1=5.0".into()),
        gravity: "0,0,-9.81".into(),
        package_path: vec![],
        json: true,
    };
    let out = graspsynth::run_inspect(&a).unwrap();
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["mass_matrix"].as_array().unwrap().len(), 0);
    // One finger over every coordinate: 3 x n Jacobian entries.
    assert_eq!(
        v["fingers"][0]["tip_jacobian"][0].as_array().unwrap().len(),
        n
    );
    // --q beyond a limit: a warning naming the joint.
    let w = v["warnings"].as_array().unwrap();
    assert!(
        w.iter().any(|w| {
            let w = w.as_str().unwrap();
            w.contains("j1") && w.contains("outside its limits")
        }),
        "{w:?}"
    );
    // Output size ~ linear: well under n^2 numbers.
    assert!(out.len() < 200 * n, "{} bytes", out.len());
    std::fs::remove_dir_all(&d).ok();
}

// ---- Meshes -----------------------------------------------------------

fn mesh_err(name: &str, bytes: &[u8]) -> String {
    let d = tmpdir("malformed_mesh");
    let p = d.join(name);
    std::fs::write(&p, bytes).unwrap();
    let r = geometry::load_mesh(&p, nalgebra::Vector3::repeat(1.0));
    std::fs::remove_file(&p).ok();
    match r {
        Ok(_) => panic!("{name}: the malformed mesh loads"),
        Err(e) => e.to_string(),
    }
}

fn binary_stl(n_header: u32, tris: &[[[f32; 3]; 3]]) -> Vec<u8> {
    let mut b = vec![0u8; 80];
    b.extend_from_slice(&n_header.to_le_bytes());
    for t in tris {
        b.extend_from_slice(&[0u8; 12]);
        for v in t {
            for c in v {
                b.extend_from_slice(&c.to_le_bytes());
            }
        }
        b.extend_from_slice(&[0u8; 2]);
    }
    b
}

#[test]
fn mesh_errors_say_what_is_wrong() {
    let tri = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
    let e = mesh_err("short.stl", &binary_stl(1000, &[tri]));
    has(
        &e,
        &[
            "short.stl",
            "header says 1000 triangles",
            "1 whole triangles",
        ],
    );
    let big = [[0.0, 0.0, 0.0], [1e30, 0.0, 0.0], [0.0, 1e30, 0.0]];
    let e = mesh_err("huge.stl", &binary_stl(1, &[big]));
    has(&e, &["huge.stl", "vertex 1", "e30 m", "units"]);
    let e = mesh_err("huge.obj", b"v 0 0 0\nv 1e30 0 0\nv 0 1 0\nf 1 2 3\n");
    has(&e, &["huge.obj", "vertex 1"]);
}

#[test]
fn object_warnings_reach_the_setup() {
    // An open box (one face missing) with a given inertia: legal, warned.
    let d = tmpdir("malformed_openbox");
    let m = d.join("open.obj");
    std::fs::write(
        &m,
        "v 0 0 0\nv 0.05 0 0\nv 0.05 0.05 0\nv 0 0.05 0\nv 0 0 0.05\nv 0.05 0 0.05\nv 0.05 0.05 0.05\nv 0 0.05 0.05\n\
         f 1 3 2\nf 1 4 3\nf 1 2 6\nf 1 6 5\nf 2 3 7\nf 2 7 6\nf 3 4 8\nf 3 8 7\nf 4 1 5\nf 4 5 8\n",
    )
    .unwrap();
    let t = variant(
        "spatial_box.toml",
        &[(
            "mesh = \"../objects/box.stl\"",
            &format!(
                "mesh = \"{}\"\ncom = [0.025, 0.025, 0.025]\ninertia = [[1e-5, 0.0, 0.0], [0.0, 1e-5, 0.0], [0.0, 0.0, 1e-5]]",
                m.display()
            ),
        )],
        "openbox",
    );
    let s = graspsynth::run::load_spatial_setup(&t);
    std::fs::remove_file(&t).ok();
    let s = s.unwrap();
    assert!(
        s.object
            .warnings
            .iter()
            .any(|w| w.contains("open.obj") && w.contains("open")),
        "{:?}",
        s.object.warnings
    );
    std::fs::remove_dir_all(&d).ok();
}

// ---- Tables -----------------------------------------------------------

fn solved_table() -> (PathBuf, serde_json::Value) {
    let t = variant("paper_case1.toml", &COARSE, "render_src");
    let out = tmpdir("malformed_render_src");
    let mut a = args(&t, &out);
    a.top = Some(1);
    run_solve(&a).unwrap();
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("table.json")).unwrap()).unwrap();
    (t, v)
}

#[test]
fn render_validates_the_table_before_drawing() {
    let (task, table) = solved_table();
    let d = tmpdir("malformed_render");
    let render = |edit: &dyn Fn(&mut serde_json::Value)| -> String {
        let mut v = table.clone();
        edit(&mut v);
        let p = d.join("table.json");
        std::fs::write(&p, serde_json::to_string(&v).unwrap()).unwrap();
        let t = graspsynth::render::read_table(&p).unwrap();
        format!("{:#}", graspsynth::render::render_svg(&t, 1).unwrap_err())
    };
    let g = |v: &mut serde_json::Value| v["grasps"][0].clone();
    let e = render(&|v| {
        let mut q = g(v)["poses"][0]["q"].clone();
        q.as_array_mut().unwrap().pop();
        v["grasps"][0]["poses"][0]["q"] = q;
    });
    has(&e, &["poses[0].q", "coordinates"]);
    let e = render(&|v| {
        v["grasps"][0]["poses"][0]["q"]
            .as_array_mut()
            .unwrap()
            .push(serde_json::json!(0.0));
    });
    has(&e, &["poses[0].q"]);
    let e = render(&|v| v["grasps"][0]["poses"] = serde_json::json!([]));
    has(&e, &["`poses` is empty"]);
    let e = render(&|v| v["grasps"][0]["poses"][0]["object"] = serde_json::json!([0.0]));
    has(&e, &["poses[0].object"]);
    let e = render(&|v| v["grasps"][0]["base"] = serde_json::json!([0.0]));
    has(&e, &["`base`"]);
    std::fs::remove_file(&task).ok();
    std::fs::remove_dir_all(&d).ok();
}
