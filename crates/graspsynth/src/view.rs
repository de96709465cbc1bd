//! `view TABLE --out DIR`: a self-contained HTML page of a table's top
//! grasps, for a browser without network. The page (`index.html`) embeds
//! the table's numbers and, per grasp, the scene of `render`: for a
//! spatial table the binary glTF of [`crate::render::render_glb`] (one glTF
//! scene per object pose, base64), for a planar one the SVG of
//! [`crate::render::render_svg`]. Next to it go the viewer script
//! (`view.min.js`: tools/view/src/viewer.js bundled with three.js, built by
//! tools/view/build.sh and embedded in this binary) and three.js's licence.
//! The viewer draws the selected grasp (three.js, orbit with the mouse), a
//! pose slider switches the object pose, and a side panel lists rho, the
//! binding joint and vertex, the palm pose, worst torques and the contacts.

use crate::render::{FINGER_MATERIALS, MATERIALS};
use crate::table::{write_atomic, TableFile};
use anyhow::{Context, Result};
use base64::Engine;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

/// Format tag of the JSON embedded in the page (`<script
/// id="graspsynth-data">`).
pub const VIEW_FORMAT: &str = "graspsynth.view/1";

/// The viewer script (tools/view/src/viewer.js + three.js, minified).
pub const VIEWER_JS: &str = include_str!("../vendor/view.min.js");

/// three.js's licence (MIT), written next to the page.
pub const THREE_LICENSE: &str = include_str!("../vendor/view-three-LICENSE.txt");

/// File names of the viewer script and of three.js's licence in the output
/// directory.
pub const VIEWER_FILES: [&str; 2] = ["view.min.js", "view-three-LICENSE.txt"];

/// What [`write_view`] wrote.
#[derive(Debug, Clone)]
pub struct ViewWritten {
    /// The page (`DIR/index.html`).
    pub page: PathBuf,
    /// Grasps on the page.
    pub grasps: usize,
    /// Bytes of the page (the embedded scenes are most of it).
    pub bytes: usize,
}

/// `#rrggbb` of a linear-RGB colour, as the browser shows it (sRGB
/// transfer function, IEC 61966-2-1).
pub fn srgb_hex(c: [f64; 3]) -> String {
    let enc = |x: f64| {
        let x = x.clamp(0.0, 1.0);
        let s = if x <= 0.003_130_8 {
            12.92 * x
        } else {
            1.055 * x.powf(1.0 / 2.4) - 0.055
        };
        (s * 255.0).round() as u8
    };
    format!("#{:02x}{:02x}{:02x}", enc(c[0]), enc(c[1]), enc(c[2]))
}

fn material_hex(name: &str) -> String {
    MATERIALS
        .iter()
        .find(|m| m.0 == name)
        .map(|m| srgb_hex(m.1))
        .unwrap_or_else(|| "#000000".into())
}

/// The binding joints: those whose worst |tau| (`worst_torque`, N m) is
/// rho, the largest, within a relative 1e-6 (ties are common: several
/// joints of a chain can saturate together). Empty for an empty or
/// non-finite list.
pub fn binding_joints(worst_torque: &[f64]) -> Vec<usize> {
    if worst_torque.iter().any(|t| !t.is_finite()) {
        return Vec::new();
    }
    let mx = worst_torque
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    (0..worst_torque.len())
        .filter(|&k| worst_torque[k] >= mx - 1e-6 * mx.abs())
        .collect()
}

/// The page of the first `top` grasps (all when `None`) of `table`;
/// `source` names the table file on the page. Re-loads the table's task
/// (as `render` does) to build each grasp's scene.
pub fn view_page(table: &TableFile, source: &str, top: Option<usize>) -> Result<String> {
    let n = top.unwrap_or(table.grasps.len()).min(table.grasps.len());
    let spatial = match table.mode.as_str() {
        "spatial" => true,
        "planar" => false,
        m => anyhow::bail!("{source}: mode '{m}' is neither planar nor spatial"),
    };
    let mut grasps = Vec::with_capacity(n);
    // Progress on a terminal (stderr; hidden otherwise): each grasp's scene
    // re-loads the task and poses the hand at every object pose.
    let bar = indicatif::ProgressBar::new(n as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "[{elapsed_precise}] {bar:30} {pos}/{len} grasps: {msg}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    for g in &table.grasps[..n] {
        bar.set_message(format!("the scene of grasp #{}", g.rank));
        let scene = if spatial {
            let glb = crate::render::render_glb(table, g.rank, None)
                .with_context(|| format!("{source}: the scene of grasp #{}", g.rank))?;
            json!({"glb": base64::engine::general_purpose::STANDARD.encode(glb)})
        } else {
            let svg = crate::render::render_svg(table, g.rank)
                .with_context(|| format!("{source}: the picture of grasp #{}", g.rank))?;
            json!({"svg": svg})
        };
        let mut v = scene;
        v["binding_joints"] = json!(binding_joints(&g.worst_torque));
        grasps.push(v);
        bar.inc(1);
    }
    bar.finish_and_clear();
    let mut legend: Vec<Value> = Vec::new();
    if spatial {
        legend.push(json!({"label": "object", "color": material_hex("object")}));
        legend.push(json!({"label": "palm", "color": material_hex("palm")}));
        for (f, name) in table.fingers.iter().enumerate() {
            legend.push(json!({"label": format!("finger '{name}'"), "color": material_hex(FINGER_MATERIALS[f % 5])}));
        }
        legend.push(json!({"label": "contact", "color": material_hex("contact")}));
        legend.push(json!({"label": "force at the binding vertex (0.02 m/N)", "color": material_hex("force")}));
        legend.push(json!({"label": "friction cone", "color": material_hex("cone")}));
    }
    let shown = table.grasps[..n]
        .iter()
        .map(|g| {
            let mut v = serde_json::to_value(g)?;
            if let Some(o) = v.as_object_mut() {
                o.remove("sub2_values");
            }
            Ok(v)
        })
        .collect::<Result<Vec<Value>>>()?;
    let data = json!({
        "format": VIEW_FORMAT,
        "source": source,
        "legend": legend,
        "table": {
            "task_name": table.task_name,
            "mode": table.mode,
            "method": table.method,
            "mu": table.mu,
            "top_k": table.top_k,
            "joints": table.joints,
            "fingers": table.fingers,
            "warnings": table.warnings,
            "tool": format!("{} {} (table format {})", table.tool.name, table.tool.version, table.format),
            "grasps": shown,
        },
        "grasps": grasps,
    });
    // JSON inside <script>: no '<' may appear (it could close the element).
    let data = serde_json::to_string(&data)?.replace('<', "\\u003c");
    Ok(PAGE
        .replace(
            "{{TITLE}}",
            &html_escape(&format!("graspsynth view: {}", table.task_name)),
        )
        .replace("{{DATA}}", &data))
}

fn html_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// `graspsynth view TABLE --out DIR`: write `DIR/index.html`, the viewer
/// script and three.js's licence (created atomically, DIR made if missing).
pub fn write_view(table_path: &Path, out: &Path, top: Option<usize>) -> Result<ViewWritten> {
    let table = crate::render::read_table(table_path)?;
    let page = view_page(&table, &table_path.display().to_string(), top)?;
    std::fs::create_dir_all(out)
        .with_context(|| format!("cannot create the directory {}", out.display()))?;
    write_atomic(&out.join(VIEWER_FILES[0]), VIEWER_JS.as_bytes())?;
    write_atomic(&out.join(VIEWER_FILES[1]), THREE_LICENSE.as_bytes())?;
    let path = out.join("index.html");
    write_atomic(&path, page.as_bytes())?;
    Ok(ViewWritten {
        page: path,
        grasps: top.unwrap_or(table.grasps.len()).min(table.grasps.len()),
        bytes: page.len(),
    })
}

/// The page; `{{TITLE}}` and `{{DATA}}` are filled in.
const PAGE: &str = r#"<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>{{TITLE}}</title>
<meta name="viewport" content="width=device-width, initial-scale=1">
<style>
  html, body { margin: 0; height: 100%; font: 13px/1.35 system-ui, sans-serif; color: #222; }
  body { display: flex; }
  #side { width: 420px; min-width: 420px; overflow-y: auto; padding: 10px 12px; box-sizing: border-box; border-right: 1px solid #ccc; background: #fff; }
  #main { flex: 1; display: flex; flex-direction: column; min-width: 0; }
  #bar { padding: 6px 10px; border-bottom: 1px solid #ddd; display: flex; gap: 10px; align-items: center; }
  #bar input { flex: 1; max-width: 420px; }
  #stage { flex: 1; position: relative; min-height: 0; background: #f2f2f2; }
  #canvas { position: absolute; inset: 0; width: 100%; height: 100%; display: block; }
  #svg { position: absolute; inset: 0; overflow: auto; background: #fff; }
  #svg svg { width: 100%; height: 100%; }
  body.planar #canvas, body.spatial #svg { display: none; }
  h1 { font-size: 16px; margin: 0 0 4px; }
  h3 { font-size: 13px; margin: 10px 0 3px; }
  #meta { color: #555; margin-bottom: 6px; }
  .warn { color: #a15c00; }
  #grasps { display: flex; flex-wrap: wrap; gap: 4px; margin: 6px 0; }
  #grasps button { font: inherit; padding: 2px 6px; border: 1px solid #bbb; background: #f7f7f7; border-radius: 3px; cursor: pointer; }
  #grasps button.on { background: #2a6fb0; color: #fff; border-color: #2a6fb0; }
  table { border-collapse: collapse; }
  table.kv th { text-align: left; padding-right: 8px; vertical-align: top; white-space: nowrap; }
  table.grid td, table.grid th { border: 1px solid #ddd; padding: 1px 4px; font-variant-numeric: tabular-nums; }
  tr.bind td { background: #ffe9a8; font-weight: 600; }
  .q { font-variant-numeric: tabular-nums; }
  #legend .sw { white-space: nowrap; margin-right: 6px; }
  #legend i { display: inline-block; width: 10px; height: 10px; margin-right: 3px; border: 1px solid #888; vertical-align: -1px; }
  #status { position: absolute; left: 10px; top: 8px; color: #555; }
  #status.error { color: #b00020; font-weight: 600; }
</style>
</head>
<body>
<div id="side">
  <h1 id="title"></h1>
  <div id="meta"></div>
  <div id="legend"></div>
  <h3>grasps (best first)</h3>
  <div id="grasps"></div>
  <div id="numbers"></div>
  <div id="pose-numbers"></div>
</div>
<div id="main">
  <div id="bar"><label for="pose">object pose</label><input id="pose" type="range" min="0" max="0" step="1" value="0"><span id="pose-label"></span></div>
  <div id="stage"><canvas id="canvas"></canvas><div id="svg"></div><div id="status">loading ...</div></div>
</div>
<script id="graspsynth-data" type="application/json">{{DATA}}</script>
<noscript>This page needs JavaScript (and WebGL for spatial tables).</noscript>
<script src="view.min.js"></script>
</body>
</html>
"#;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_of_known_values() {
        // sRGB transfer: 0 -> 0, 1 -> 255, linear 0.5 -> 0.7354 (188), 0.0031308 -> 0.04045 (10).
        assert_eq!(srgb_hex([0.0, 1.0, 0.5]), "#00ffbc");
        assert_eq!(srgb_hex([0.003_130_8, 0.0, 0.0]), "#0a0000");
    }

    #[test]
    fn binding_joints_are_the_maxima() {
        assert_eq!(binding_joints(&[0.1, 0.3, 0.2, 0.3 - 1e-9]), vec![1, 3]);
        assert_eq!(binding_joints(&[0.1, 0.3, 0.2, 0.29]), vec![1]);
        assert!(binding_joints(&[]).is_empty());
        assert!(binding_joints(&[0.1, f64::NAN]).is_empty());
    }
}
