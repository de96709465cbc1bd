//! `render --scene OUT.glb`: binary glTF 2.0 checked by the Khronos glTF
//! validator (npm `gltf-validator`, installed by .ci/run into
//! tools/gltf/node_modules), and its content against the table.

mod common;

use common::{root, solve_top, tmpdir};

#[test]
fn glb_scene_is_valid_gltf_and_holds_the_grasp() {
    let out = tmpdir("glb");
    let (table, _) = solve_top(&root().join("tasks/spatial_box.toml"), 1, &out);
    let bytes = graspsynth::render::render_glb(&table, 1, None).unwrap();
    let (js, bin) = graspsynth::gltf::parse_glb(&bytes).expect("a GLB container");
    let g = &table.grasps[0];
    // One glTF scene per object pose, the binding pose's the default.
    assert_eq!(js["scenes"].as_array().unwrap().len(), g.poses.len());
    assert_eq!(js["scene"].as_u64().unwrap() as usize, g.binding.pose);
    let names: Vec<&str> = js["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n["name"].as_str().unwrap())
        .collect();
    let per_pose = |prefix: &str| names.iter().filter(|n| n.starts_with(prefix)).count();
    let contacts: usize = g.poses.iter().map(|p| p.contacts.len()).sum();
    assert_eq!(per_pose("contact_"), contacts);
    assert_eq!(per_pose("cone_"), contacts);
    assert_eq!(per_pose("object"), g.poses.len());
    assert!(per_pose("force_") >= g.poses[g.binding.pose].contacts.len());
    assert_eq!(
        js["buffers"][0]["byteLength"].as_u64().unwrap() as usize,
        bin.len()
    );
    let path = out.join("scene.glb");
    std::fs::write(&path, &bytes).unwrap();
    if std::env::var("GRASPSYNTH_SKIP_NODE").is_ok_and(|v| v == "1") {
        eprintln!("GRASPSYNTH_SKIP_NODE=1: the Khronos glTF validator is not run");
        return;
    }
    let script = root().join("tools/gltf/validate.js");
    if !root()
        .join("tools/gltf/node_modules/gltf-validator")
        .is_dir()
    {
        // A fresh clone: install the pinned validator (tools/gltf/package-lock.json)
        // from the npm registry, as .ci/run does, so the README's test command
        // needs no extra step.
        let st = std::process::Command::new("npm")
            .args(["ci", "--no-audit", "--no-fund", "--prefix"])
            .arg(root().join("tools/gltf"))
            .status()
            .expect("npm (Node.js) must be on PATH to install the glTF validator; or set GRASPSYNTH_SKIP_NODE=1");
        assert!(
            st.success(),
            "`npm ci --prefix tools/gltf` failed; or set GRASPSYNTH_SKIP_NODE=1"
        );
    }
    let o = std::process::Command::new("node")
        .arg(&script)
        .arg(&path)
        .output()
        .expect("node (Node.js) must be on PATH; or set GRASPSYNTH_SKIP_NODE=1");
    let report = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "glTF validator: {report} {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let r: serde_json::Value = serde_json::from_str(report.trim()).unwrap();
    assert_eq!(r["numErrors"], 0, "{report}");
    std::fs::remove_dir_all(&out).ok();
}
