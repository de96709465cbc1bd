//! "Why nothing survived": when a table is empty or shorter than K, the
//! stage that emptied it, the dominant reasons (per finger, by name, with
//! counts) and a suggestion drawn from them, in plain words for stderr.
//!
//! Works from the counts a table (or `check`) already carries: the spatial
//! generator's stage report (`generation`), the pruning counts per reason
//! (`pruned`), the candidate counts (`counts`) and the search counters
//! (`search`).

use serde_json::Value;
use std::collections::BTreeMap;
use std::fmt::Write;

/// What [`explain`] reads.
#[derive(Debug, Clone, Copy)]
pub struct WhyInput<'a> {
    /// `planar` or `spatial`.
    pub mode: &'a str,
    /// Spatial stage report (the table's `generation`).
    pub generation: Option<&'a Value>,
    /// `counts` of the table.
    pub counts: &'a BTreeMap<String, u64>,
    /// `pruned` of the table.
    pub pruned: &'a BTreeMap<String, u64>,
    /// `search` of the table (empty for `check`, which does not search).
    pub search: &'a BTreeMap<String, u64>,
    /// Rows in the table (`None` for `check`).
    pub rows: Option<usize>,
    /// K.
    pub top_k: usize,
    /// Friction coefficient.
    pub mu: f64,
}

fn pct(n: u64, of: u64) -> String {
    if of == 0 {
        String::new()
    } else {
        format!(" ({:.0}%)", 100.0 * n as f64 / of as f64)
    }
}

/// What a finger-stage counter means, and what to try when it dominates.
fn finger_reason(key: &str) -> (&'static str, &'static str) {
    match key {
        "out_of_reach" => (
            "were out of reach (farther than the finger's length from its first joint)",
            "the contact points lie beyond the finger's reach from these palm poses: use a smaller base.standoff (m; check it is not in mm) or a base.center nearer the fingers",
        ),
        "no_ik" => (
            "had no IK solution within the joint limits",
            "its joints cannot reach those points within their limits: try other base.directions and base.rolls, a smaller base.standoff, or more generation.ik_seeds",
        ),
        "approach" => (
            "met the surface at too steep an angle (generation.approach_angle)",
            "the fingertip meets the surface too obliquely: raise generation.approach_angle (rad) or add base.rolls so the finger faces the surface",
        ),
        "finger_object" => (
            "put a link of the finger into the object at B_r",
            "its links pass through the object before the tip touches: a larger base.standoff or other base.directions",
        ),
        "later_unreachable" => (
            "could not follow the object to a later pose of S_B (IK failed)",
            "the finger cannot follow the object through S_B: smaller [poses] amplitudes",
        ),
        "later_finger_object" => (
            "put a link into the object at a later pose of S_B",
            "the finger hits the object when it moves through S_B: smaller [poses] amplitudes",
        ),
        "later_contact_set" => (
            "changed their contact set at a later pose of S_B",
            "link contacts appear or vanish through S_B: smaller [poses] amplitudes or a larger generation.link_contact_drift",
        ),
        "thinned" => (
            "were dropped by generation.max_options_per_finger",
            "raise generation.max_options_per_finger",
        ),
        _ => ("", ""),
    }
}

/// A finger's rejections of IK solutions (or touching configurations),
/// after its targets were reached: the order they are reported in.
const LATER_REASONS: [&str; 6] = [
    "approach",
    "finger_object",
    "later_unreachable",
    "later_finger_object",
    "later_contact_set",
    "thinned",
];

/// The per-finger stage line and the dominant reason key of one finger.
fn finger_line(f: &Value, i: usize) -> (String, Option<&'static str>, u64) {
    let n = |k: &str| f[k].as_u64().unwrap_or(0);
    let name = f["finger"]
        .as_str()
        .filter(|s| !s.is_empty())
        .map(|s| s.to_string())
        .unwrap_or_else(|| i.to_string());
    // A swept finger (generation = "sweep") has touching configurations
    // where an IK finger has targets and solutions.
    let swept = f["generation"].as_str() == Some("sweep");
    let (targets, sols) = if swept {
        (n("sweep_touching"), n("sweep_touching"))
    } else {
        (n("targets"), n("solutions"))
    };
    // Each nonzero reason among `keys`: its count, share of `of` and words.
    let lines = |keys: &[&'static str], of: u64, lead: &str| -> Vec<String> {
        keys.iter()
            .filter(|&&k| n(k) > 0)
            .map(|&k| format!("{}{lead}{} {}", n(k), pct(n(k), of), finger_reason(k).0))
            .collect()
    };
    let parts = lines(
        &["no_ik", "out_of_reach"],
        targets,
        &format!(" of {targets} targets"),
    );
    let later = lines(&LATER_REASONS, sols, "");
    let mut s = format!("finger '{name}': ");
    if swept && n("sweep_cells") == 0 {
        s += "nothing swept (no palm pose survived the palm check)";
    } else if swept && targets == 0 {
        let _ = write!(
            s,
            "the sweep of {} grid cells found no configuration where the tip ball touches the object: bring the palm nearer (base.standoff) or sweep finer (generation.sweep_steps, sweep_samples)",
            n("sweep_cells")
        );
    } else if targets == 0 {
        s += "no targets (no palm pose survived the palm check)";
    } else {
        s += &parts.join(", ");
        if !later.is_empty() {
            if !parts.is_empty() {
                s += "; ";
            }
            let what = if swept {
                "touching configurations"
            } else {
                "IK solutions"
            };
            let _ = write!(s, "of {sols} {what} {}", later.join(", "));
        }
        let _ = write!(s, "; {} options kept", n("kept"));
    }
    // Dominant reason: the largest count among all rejections.
    // (On a tie the later key of this order wins, as max_by_key does.)
    let dom = ["out_of_reach", "no_ik"]
        .iter()
        .chain(&LATER_REASONS)
        .copied()
        .max_by_key(|k| n(k))
        .filter(|k| n(k) > 0);
    (s, dom, n("kept"))
}

/// Planar pruning reasons: what they mean and what to try.
fn planar_reason(key: &str) -> &'static str {
    match key {
        "palm_object" => "the palm intersects the object: move the base grid away from the object",
        "unreachable" => "fingertips cannot reach the contact points: bring the base grid nearer the object or check the units (m)",
        "joint_limit" => "the IK solutions violate joint limits: other base positions or contact points",
        "finger_object" => "finger links penetrate the object: other base positions",
        "contact_set_changed" => "the contact set changes through S_B: smaller pose amplitudes",
        "finger_finger" => "fingers cross each other: other base positions or tips_distinct",
        "kinematically_infeasible" => "the required accelerations cannot be generated through the contacts (G^T a not in the range of J): a smaller A_R or grasps with more contacts",
        _ => "",
    }
}

/// The explanation, or `None` when the table holds K grasps (for `check`:
/// when some candidate passes every check).
pub fn explain(w: &WhyInput<'_>) -> Option<String> {
    let c = |k: &str| w.counts.get(k).copied().unwrap_or(0);
    let srch = |k: &str| w.search.get(k).copied().unwrap_or(0);
    let searched = c("searched");
    match w.rows {
        Some(r) if r >= w.top_k => return None,
        None if searched > 0 => return None,
        _ => {}
    }
    let head = match w.rows {
        Some(0) => "the table is empty".to_string(),
        None => "no candidate passes every check".to_string(),
        Some(r) => format!("the table has {r} of {} grasps", w.top_k),
    };
    let mut s = String::new();
    let mut suggestion: Option<String> = None;
    let mut stage: Option<String> = None;
    if let (Some(g), "spatial") = (w.generation, w.mode) {
        let n = |k: &str| g[k].as_u64().unwrap_or(0);
        let bases = n("bases");
        let palm = n("bases_palm_object");
        if bases > 0 && palm == bases {
            stage = Some(format!(
                "palm poses: all {bases} palm poses put the palm (or a locked finger) into the object at some pose of S_B"
            ));
            suggestion = Some("move the palm away from the object: a larger base.standoff (m), other base.directions, or a base.axis / base.center that faces the palm toward the object".into());
        }
        let mut lines = Vec::new();
        let mut empty_fingers = Vec::new();
        let mut best_dom: Option<(&'static str, String)> = None;
        if let Some(fs) = g["fingers"].as_array() {
            for (i, f) in fs.iter().enumerate() {
                let (line, dom, kept) = finger_line(f, i);
                let name = f["finger"].as_str().unwrap_or("").to_string();
                let tried =
                    f["targets"].as_u64().unwrap_or(0) + f["sweep_cells"].as_u64().unwrap_or(0);
                if kept == 0 && tried > 0 {
                    empty_fingers.push(name.clone());
                    if best_dom.is_none() {
                        best_dom = dom.map(|d| (d, name.clone()));
                    }
                }
                lines.push(line);
            }
        }
        if stage.is_none() {
            if !empty_fingers.is_empty() {
                stage = Some(format!(
                    "finger options: no option survived for finger{} {} at any palm pose",
                    if empty_fingers.len() > 1 { "s" } else { "" },
                    empty_fingers
                        .iter()
                        .map(|f| format!("'{f}'"))
                        .collect::<Vec<_>>()
                        .join(", ")
                ));
                if let Some((d, f)) = best_dom {
                    suggestion = Some(format!("finger '{f}': {}", finger_reason(d).1));
                }
            } else if n("combinations") == 0 {
                stage = Some("combinations: every finger has options, but never all fingers at the same palm pose (or only on the same contact point, with contacts.tips_distinct)".into());
                suggestion = Some("more palm poses (base.directions, base.rolls, base.standoff) so that every finger reaches the object from the same pose; the per-finger counts below say which finger has the fewest options".into());
            } else if n("finger_finger") == n("combinations") {
                stage = Some(format!(
                    "finger/finger: all {} combinations have two fingers crossing",
                    n("combinations")
                ));
                suggestion = Some("other palm rolls (base.rolls) or more contact points, so the fingers reach distinct sides".into());
            } else if n("kept") == 0 {
                stage = Some(format!(
                    "candidate set: {} combinations survive, {} thinned, {} rejected by the whole-hand check",
                    n("survivors"),
                    n("thinned"),
                    n("full_check_rejected")
                ));
            }
        }
        for l in lines {
            let _ = writeln!(s, "  {l}");
        }
        let _ = writeln!(
            s,
            "  combinations: {} formed at {} palm poses ({} dropped by palm/object), {} finger/finger, {} candidates",
            n("combinations"),
            bases,
            palm,
            n("finger_finger"),
            n("kept")
        );
    } else if w.mode == "planar" && c("kept_geometric") == 0 {
        let dom = w
            .pruned
            .iter()
            .filter(|(k, _)| k.as_str() != "kinematically_infeasible")
            .max_by_key(|(_, v)| **v)
            .filter(|(_, v)| **v > 0);
        let considered = c("considered");
        let mut reasons: Vec<(&String, &u64)> = w.pruned.iter().filter(|(_, v)| **v > 0).collect();
        reasons.sort_by(|a, b| b.1.cmp(a.1));
        let _ = writeln!(
            s,
            "  {considered} candidates considered: {}",
            reasons
                .iter()
                .map(|(k, v)| format!("{v}{} {k}", pct(**v, considered)))
                .collect::<Vec<_>>()
                .join(", ")
        );
        if let Some((k, v)) = dom {
            stage = Some(format!(
                "geometric checks: every candidate failed one; most ({v} of {considered}) by {k}"
            ));
            suggestion = Some(planar_reason(k).to_string());
        }
    }
    if stage.is_none() && c("kept_geometric") > 0 && searched == 0 {
        stage = Some(format!(
            "kinematic test: all {} candidates are kinematically infeasible (G^T a is not in the range of J at some pose: the fingers cannot impose the required accelerations)",
            c("kept_geometric")
        ));
        suggestion = Some(planar_reason("kinematically_infeasible").into());
    }
    if stage.is_none() && searched > 0 && w.rows.is_some() {
        let inf = srch("pruned_probe_infeasible") + srch("pruned_sub1_infeasible");
        let evaluated = srch("evaluated");
        stage = Some(format!(
            "search: {searched} candidates searched, {inf} statically infeasible (Subproblem 2 has no solution at some vertex: the contacts cannot balance a required force within the friction cones, mu = {}), {} pruned by the bound or early exit, {evaluated} feasible",
            w.mu,
            srch("pruned_probe_bound") + srch("pruned_early_exit")
        ));
        if inf > 0 {
            suggestion = Some(format!(
                "the grasps found cannot resist the required force set: check refs.gravitational's magnitude against the object's weight, a smaller refs cone half_angle or refs.other, a larger contacts.mu (now {}), or more candidates (the generation counts show few options per finger)",
                w.mu
            ));
        } else {
            suggestion = Some(
                "more candidates: more palm poses or contact points (the table is as long as the feasible candidates)"
                    .into(),
            );
        }
    }
    let mut out = match stage {
        Some(st) => format!("why {head}: stage {st}\n"),
        None => format!("why {head}:\n"),
    };
    out += &s;
    if let Some(sg) = suggestion {
        let _ = writeln!(out, "  suggestion: {sg}");
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn maps(kv: &[(&str, u64)]) -> BTreeMap<String, u64> {
        kv.iter().map(|(k, v)| (k.to_string(), *v)).collect()
    }

    /// [`explain`] for a spatial run with generation report `g` whose
    /// candidates never reached the search, `rows` table rows of `top_k`.
    fn explain_unsearched(g: &Value, rows: usize, top_k: usize) -> Option<String> {
        let counts = maps(&[("searched", 0), ("kept_geometric", 0)]);
        let e = maps(&[]);
        explain(&WhyInput {
            mode: "spatial",
            generation: Some(g),
            counts: &counts,
            pruned: &e,
            search: &e,
            rows: Some(rows),
            top_k,
            mu: 0.5,
        })
    }

    #[test]
    fn names_the_finger_and_its_dominant_reason() {
        let g: Value = serde_json::json!({
            "bases": 10, "bases_palm_object": 0, "points": 448,
            "fingers": [
                {"finger": "f1", "targets": 4480, "out_of_reach": 0, "no_ik": 100,
                 "solutions": 5000, "approach": 10, "finger_object": 0, "kept": 40},
                {"finger": "f3", "targets": 4480, "out_of_reach": 1252, "no_ik": 3228,
                 "solutions": 0, "kept": 0}
            ],
            "combinations": 0, "finger_finger": 0, "kept": 0
        });
        let t = explain_unsearched(&g, 0, 3).expect("empty table");
        assert!(t.contains("finger options"), "{t}");
        assert!(
            t.contains("finger 'f3': 3228 of 4480 targets (72%) had no IK solution"),
            "{t}"
        );
        assert!(
            t.contains("suggestion: finger 'f3': its joints cannot reach"),
            "{t}"
        );
        // A full table needs no explanation.
        assert!(explain_unsearched(&g, 3, 3).is_none());
    }

    #[test]
    fn palm_poses_and_search_stages() {
        let g: Value = serde_json::json!({"bases": 12, "bases_palm_object": 12, "fingers": [
            {"finger": "a", "targets": 0, "kept": 0}], "combinations": 0, "kept": 0});
        let t = explain_unsearched(&g, 0, 1).unwrap();
        assert!(t.contains("all 12 palm poses put the palm"), "{t}");
        assert!(t.contains("base.standoff"), "{t}");
        let counts = maps(&[("searched", 6), ("kept_geometric", 6)]);
        let search = maps(&[("pruned_sub1_infeasible", 6), ("evaluated", 0)]);
        let g: Value = serde_json::json!({"bases": 12, "bases_palm_object": 0, "fingers": [
            {"finger": "a", "targets": 10, "kept": 3}], "combinations": 6, "kept": 6});
        let e = maps(&[]);
        let w = WhyInput {
            mode: "spatial",
            generation: Some(&g),
            counts: &counts,
            pruned: &e,
            search: &search,
            rows: Some(0),
            top_k: 1,
            mu: 0.5,
        };
        let t = explain(&w).unwrap();
        assert!(t.contains("6 statically infeasible"), "{t}");
        assert!(t.contains("contacts.mu"), "{t}");
    }
}
