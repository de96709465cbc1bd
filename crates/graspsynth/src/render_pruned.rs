//! Drawing one candidate of a planar task as the generator checks it —
//! typically a pruned one, with the offending link or link pair highlighted.

use crate::render::SvgFrame;
use anyhow::{Context, Result};
use candidates::planar_gen::{explain, iso_of};
use candidates::setup::PlanarSetup;
use model::math::Vec3;
use model::{forward_kinematics, GeometryDesc, HandData};
use std::fmt::Write;

/// Parse `BASE:TIP,TIP:BRANCH,BRANCH` (as in pruned.csv: base_index, tips, branches).
pub fn parse_candidate(text: &str) -> Result<(usize, Vec<usize>, Vec<u8>)> {
    let parts: Vec<&str> = text.split(':').collect();
    anyhow::ensure!(
        parts.len() == 3,
        "--candidate expects BASE:TIPS:BRANCHES, e.g. 210:31,13:0,1 (got '{text}')"
    );
    let base = parts[0]
        .trim()
        .parse()
        .with_context(|| format!("base index '{}'", parts[0]))?;
    let list = |s: &str| -> Result<Vec<usize>> {
        s.split([',', ' '])
            .filter(|t| !t.is_empty())
            .map(|t| {
                t.parse::<usize>()
                    .with_context(|| format!("'{t}' is not an index"))
            })
            .collect()
    };
    let tips = list(parts[1])?;
    let branches = list(parts[2])?.into_iter().map(|b| b as u8).collect();
    Ok((base, tips, branches))
}

/// SVG of candidate (`base`, `tips`, `branches`) of a planar setup at the pose
/// where it fails (or at B_r if it passes), offending links in magenta.
pub fn render_candidate_svg(
    s: &PlanarSetup,
    base: usize,
    tips: &[usize],
    branches: &[u8],
) -> Result<String> {
    let hand = &s.hand;
    let p = &s.problem;
    let ex = explain(hand, p, base, tips, branches)?;
    let pose = ex.failure.as_ref().map(|f| f.0).unwrap_or(0);
    // The configuration drawn: at the failing pose if the IK succeeded there, else the last one that did.
    let qpose = (0..=pose).rev().find(|&i| ex.q[i].is_some());
    let x_wp = iso_of(&p.bases[base]);
    let x_wo = iso_of(&p.poses[pose]);
    let to2 = |v: Vec3| [v.x, v.y];
    let outline = |x: &model::math::Iso3| -> Vec<[f64; 2]> {
        p.outline
            .vertices
            .iter()
            .map(|v| {
                to2(x
                    .transform_point(&nalgebra::Point3::new(v.x, v.y, 0.0))
                    .coords)
            })
            .collect()
    };
    let obj = outline(&x_wo);
    let obj_r = outline(&iso_of(&p.poses[0]));
    let mut links: Vec<(usize, [f64; 2], [f64; 2])> = Vec::new();
    if let Some(qi) = qpose {
        let mut data = HandData::new(hand);
        forward_kinematics(hand, &mut data, ex.q[qi].as_ref().expect("known"));
        for l in hand.fingers.iter().flat_map(|f| f.links.iter()) {
            for c in &hand.links[*l].collisions {
                if let GeometryDesc::Capsule { length, .. }
                | GeometryDesc::Cylinder { length, .. } = &c.geometry
                {
                    let x = x_wp * data.X_PL[*l] * c.X_LG;
                    let a = to2(x
                        .transform_point(&nalgebra::Point3::new(0.0, 0.0, -length / 2.0))
                        .coords);
                    let b = to2(x
                        .transform_point(&nalgebra::Point3::new(0.0, 0.0, length / 2.0))
                        .coords);
                    links.push((*l, a, b));
                }
            }
        }
    }
    let mut palm: Vec<[f64; 2]> = Vec::new();
    for l in hand.links.iter().filter(|l| l.finger.is_none()) {
        for c in &l.collisions {
            if let GeometryDesc::Box { size } = &c.geometry {
                let (hx, hy) = (size.x / 2.0, size.y / 2.0);
                for q in [[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]] {
                    palm.push(to2((x_wp * c.X_LG)
                        .transform_point(&nalgebra::Point3::new(q[0], q[1], 0.0))
                        .coords));
                }
            }
        }
    }
    let targets: Vec<[f64; 2]> = tips
        .iter()
        .map(|&t| {
            let c = &p.points[t];
            to2(x_wo
                .transform_point(&nalgebra::Point3::new(c.p_O.x, c.p_O.y, 0.0))
                .coords)
        })
        .collect();
    let frame = SvgFrame::around(
        obj.iter()
            .chain(&obj_r)
            .chain(&palm)
            .chain(links.iter().flat_map(|l| [&l.1, &l.2])),
        60.0,
    );
    let tx = |q: [f64; 2]| frame.tx(q);
    let pts = |v: &[[f64; 2]]| frame.points(v);
    let (wp, hp) = ((frame.w * frame.px).max(480.0), frame.h * frame.px + 70.0);
    let mut o = String::new();
    let _ = writeln!(
        o,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{wp:.0}" height="{hp:.0}" viewBox="0 0 {wp:.1} {hp:.1}" font-family="sans-serif">"#
    );
    let _ = writeln!(o, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let title = match &ex.failure {
        Some((i, r, d)) => format!("pruned at pose {i}: {} ({d})", r.name()),
        None => "passes every geometric check".to_string(),
    };
    let _ = writeln!(
        o,
        r#"<text x="10" y="20" font-size="14">{} — candidate base {base}, tips {tips:?}, branches {branches:?}</text>"#,
        s.task.name
    );
    let _ = writeln!(o, r#"<text x="10" y="40" font-size="13">{title}</text>"#);
    if pose != 0 {
        let _ = writeln!(
            o,
            r##"<polygon points="{}" fill="none" stroke="#888" stroke-dasharray="4 3"><title>object at B_r</title></polygon>"##,
            pts(&obj_r)
        );
    }
    let _ = writeln!(
        o,
        r##"<polygon points="{}" fill="#dde8f5" stroke="#1f4e8c" stroke-width="2"><title>object at pose {pose}</title></polygon>"##,
        pts(&obj)
    );
    if !palm.is_empty() {
        let bad = ex
            .failure
            .as_ref()
            .is_some_and(|f| f.1 == candidates::candidate::PruneReason::PalmObject);
        let _ = writeln!(
            o,
            r##"<polygon points="{}" fill="{}" stroke="#333"><title>palm</title></polygon>"##,
            pts(&palm),
            if bad { "#e040fb" } else { "#999" }
        );
    }
    for (l, a, b) in &links {
        let bad = ex.offending.contains(l);
        let (x0, y0) = tx(*a);
        let (x1, y1) = tx(*b);
        let _ = writeln!(
            o,
            r#"<line x1="{x0:.2}" y1="{y0:.2}" x2="{x1:.2}" y2="{y1:.2}" stroke="{}" stroke-width="{}"><title>{}</title></line>"#,
            if bad { "#e040fb" } else { "#444" },
            if bad { 6 } else { 3 },
            hand.links[*l].name
        );
    }
    for t in &targets {
        let (x, y) = tx(*t);
        let _ = writeln!(
            o,
            r##"<circle cx="{x:.2}" cy="{y:.2}" r="4" fill="#c0392b"><title>tip target</title></circle>"##
        );
    }
    if qpose != Some(pose) {
        let _ = writeln!(
            o,
            r#"<text x="10" y="{:.0}" font-size="12">fingers drawn at the last pose where every IK succeeded ({})</text>"#,
            hp - 8.0,
            qpose
                .map(|q| q.to_string())
                .unwrap_or_else(|| "none".into())
        );
    }
    let _ = writeln!(o, "</svg>");
    Ok(o)
}
