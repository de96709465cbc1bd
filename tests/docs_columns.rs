//! docs/table.md against real output: the documented CSV columns (table.csv
//! and pruned.csv, planar and spatial) equal the headers `solve` and
//! `check` write, and every top-level key of table.json is documented.
//! Also: table.json's provenance (absolute paths, hashes, fingerprint) and
//! `--detail` values, independently recomputed.

mod common;

use common::{check_two, root, solve_top, tmpdir, variant, COARSE};
use graspsynth::run::{run_solve, RunArgs};
use std::collections::BTreeMap;

/// `# <file> (<mode>)` followed by the column template, from docs/table.md.
fn documented() -> BTreeMap<String, String> {
    let text = std::fs::read_to_string(root().join("docs/table.md")).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let mut out = BTreeMap::new();
    for w in lines.windows(2) {
        if let Some(k) = w[0].strip_prefix("# ") {
            if k.ends_with(".csv (planar)") || k.ends_with(".csv (spatial)") {
                out.insert(k.to_string(), w[1].to_string());
            }
        }
    }
    out
}

/// Expand `[...<f>...]` over the fingers and `[...<joint>...]` over the joints.
fn expand(template: &str, fingers: &[String], joints: &[String]) -> String {
    let mut out = String::new();
    let mut rest = template;
    while let Some(i) = rest.find('[') {
        out += &rest[..i];
        let j = rest[i..].find(']').expect("closing ]") + i;
        let group = &rest[i + 1..j];
        let (key, names) = if group.contains("<f>") {
            ("<f>", fingers)
        } else {
            ("<joint>", joints)
        };
        let parts: Vec<String> = names.iter().map(|n| group.replace(key, n)).collect();
        out += &parts.join(",");
        rest = &rest[j + 1..];
    }
    out + rest
}

fn header(path: &std::path::Path) -> String {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .next()
        .unwrap()
        .to_string()
}

/// Keys of the documented table.json key table (first column of the
/// table under "## `table.json`"), each with whether it is conditional
/// (its description starts with "only", e.g. "only with `solve --bound`").
fn documented_keys() -> Vec<(String, bool)> {
    let text = std::fs::read_to_string(root().join("docs/table.md")).unwrap();
    let start = text.find("## `table.json`").unwrap();
    let end = text[start..].find("Each grasp:").unwrap() + start;
    let mut keys = Vec::new();
    for l in text[start..end].lines() {
        if let Some(cell) = l.strip_prefix("| `") {
            let mut cells = cell.split(" |");
            let first = cells.next().unwrap();
            let conditional = cells.next().is_some_and(|d| d.trim().starts_with("only"));
            for k in first.split(", ") {
                keys.push((k.trim_matches('`').to_string(), conditional));
            }
        }
    }
    keys
}

#[test]
fn documented_columns_match_real_headers_planar_and_spatial() {
    let docs = documented();
    assert_eq!(docs.len(), 4, "{docs:?}");
    let doc_keys = documented_keys();
    for (task, mode, edits) in [
        ("paper_case1.toml", "planar", &COARSE[..]),
        ("spatial_sphere.toml", "spatial", &[][..]),
    ] {
        let t = variant(task, edits, &format!("docs_{mode}"));
        let out = tmpdir(&format!("docs_{mode}"));
        let (table, dir) = solve_top(&t, 2, &out);
        let expect = expand(
            &docs[&format!("table.csv ({mode})")],
            &table.fingers,
            &table.joints,
        );
        assert_eq!(header(&dir.join("table.csv")), expect, "{mode} table.csv");
        let (_, csv) = check_two(&t, &out);
        assert_eq!(
            header(&csv),
            docs[&format!("pruned.csv ({mode})")],
            "{mode} pruned.csv"
        );
        // Every top-level key of table.json is documented, and the other way.
        let js: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("table.json")).unwrap())
                .unwrap();
        let keys: Vec<String> = js.as_object().unwrap().keys().cloned().collect();
        for k in &keys {
            assert!(
                doc_keys.iter().any(|(d, _)| d == k),
                "{mode}: key `{k}` not in docs/table.md"
            );
        }
        for (k, conditional) in &doc_keys {
            if !(*conditional || (k == "generation" && mode == "planar")) {
                assert!(keys.contains(k), "{mode}: documented key `{k}` not written");
            }
        }
        std::fs::remove_file(&t).ok();
        std::fs::remove_dir_all(&out).ok();
    }
}

/// SHA-256 of a file by an independent implementation when one is on the
/// machine (`sha256sum`), else skipped with a message.
fn sha256sum(path: &str) -> Option<String> {
    let o = std::process::Command::new("sha256sum")
        .arg(path)
        .output()
        .ok()?;
    Some(
        String::from_utf8(o.stdout)
            .ok()?
            .split_whitespace()
            .next()?
            .to_string(),
    )
}

#[test]
fn table_provenance_detail_and_rendering_from_elsewhere() {
    let t = variant("paper_case1.toml", &COARSE, "prov");
    let out = tmpdir("prov");
    let (table, dir) = run_solve(&RunArgs {
        task: t.clone(),
        top: Some(2),
        out: Some(out.clone()),
        threads: Some(2),
        detail: true,
        ..Default::default()
    })
    .unwrap();
    assert_eq!(table.format, "graspsynth.table/2");
    assert_eq!(table.tool.version, env!("CARGO_PKG_VERSION"));
    assert!(std::path::Path::new(&table.task_path).is_absolute());
    assert_eq!(table.inputs[0].role, "task");
    assert!(table.inputs.iter().any(|i| i.role == "hand.urdf"));
    for i in &table.inputs {
        assert!(i.path.is_absolute(), "{i:?}");
        let bytes = std::fs::read(&i.path).unwrap();
        assert_eq!(i.sha256, task::fingerprint::sha256_hex(&bytes));
        match sha256sum(&i.path.display().to_string()) {
            Some(h) => assert_eq!(h, i.sha256, "{}", i.path.display()),
            None => eprintln!("sha256sum not available: hashes checked by sha2 only"),
        }
    }
    // The fingerprint is the documented recipe over the hashes.
    let mut text = String::from("graspsynth.fingerprint/1\n");
    for i in &table.inputs {
        text += &format!("{} {}\n", i.role, i.sha256);
    }
    assert_eq!(
        table.fingerprint,
        task::fingerprint::sha256_hex(text.as_bytes())
    );
    // Vertex lists: as many as the search indexed; the binding vertex is there.
    for g in &table.grasps {
        let b = &g.binding;
        assert_eq!(table.vertices.acc[b.pose][b.acc], b.r_dd);
        assert_eq!(table.vertices.force[b.pose][b.force], b.w_d);
        // --detail: the maximum over every triple is rho, at the binding vertex.
        let v = g.sub2_values.as_ref().unwrap();
        assert_eq!(v.len(), table.vertices.acc.len());
        let mut max = f64::NEG_INFINITY;
        for (p, per) in v.iter().enumerate() {
            assert_eq!(per.len(), table.vertices.acc[p].len());
            for row in per {
                assert_eq!(row.len(), table.vertices.force[p].len());
                for x in row.iter().flatten() {
                    max = max.max(*x);
                }
            }
        }
        assert!(
            (max - g.rho).abs() <= 1e-9 * g.rho.max(1.0),
            "{max} vs {}",
            g.rho
        );
        let at = v[b.pose][b.acc][b.force].unwrap();
        assert!((at - g.rho).abs() <= 1e-9 * g.rho.max(1.0));
    }
    // render re-loads the task by its absolute path: any current directory
    // works (the table names the task relative to where solve ran).
    let rel = graspsynth::render::read_table(&dir.join("table.json")).unwrap();
    let mut moved = rel.clone();
    moved.task = "no/such/relative/task.toml".into();
    assert!(graspsynth::render::render_svg(&moved, 1).is_ok());
    std::fs::remove_file(&t).ok();
    std::fs::remove_dir_all(&out).ok();
}
