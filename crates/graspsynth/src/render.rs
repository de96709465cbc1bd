//! `render --svg`: the picture of a planar grasp (the paper's Figs. 3-4):
//! object at B_r and ghosted at the other poses, palm, fingers, contacts,
//! friction cones, and the X mark of a rotation task.

use crate::run::load_setup;
use crate::table::{GraspOut, TableFile};
use anyhow::{Context, Result};
use model::math::Vec3;
use model::{forward_kinematics, tip_position, GeometryDesc, HandData};
use search::task::RasSpec;
use std::fmt::Write;
use std::path::Path;

/// Read a table.json.
pub fn read_table(path: &Path) -> Result<TableFile> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let t: TableFile = serde_json::from_str(&text)
        .with_context(|| format!("{}: not a graspsynth table", path.display()))?;
    anyhow::ensure!(
        t.format == crate::table::TABLE_FORMAT,
        "{}: format '{}' is not {}",
        path.display(),
        t.format,
        crate::table::TABLE_FORMAT
    );
    Ok(t)
}

fn rot(v: [f64; 2], th: f64) -> [f64; 2] {
    let (s, c) = th.sin_cos();
    [c * v[0] - s * v[1], s * v[0] + c * v[1]]
}

/// Render grasp `rank` of `table` as SVG text.
pub fn render_svg(table: &TableFile, rank: usize) -> Result<String> {
    let g: &GraspOut = table
        .grasps
        .iter()
        .find(|g| g.rank == rank)
        .with_context(|| {
            format!(
                "the table has no grasp of rank {rank} (it has {})",
                table.grasps.len()
            )
        })?;
    anyhow::ensure!(
        table.mode == "planar",
        "--svg draws planar grasps; this table is {}",
        table.mode
    );
    let s = load_setup(Path::new(&table.task))
        .with_context(|| format!("re-loading the task {}", table.task))?;
    let hand = &s.hand;
    let mut data = HandData::new(hand);
    let base = [g.base[0], g.base[1], g.base[2]];
    let to_w = |p: &Vec3| {
        let r = rot([p.x, p.y], base[2]);
        [r[0] + base[0], r[1] + base[1]]
    };
    // Finger polylines per pose: moving joint origins, then the tip.
    let mut fingers_at: Vec<Vec<Vec<[f64; 2]>>> = Vec::new();
    for p in &g.poses {
        forward_kinematics(hand, &mut data, &p.q);
        let mut per = Vec::new();
        for (fi, f) in hand.fingers.iter().enumerate() {
            let mut pts: Vec<[f64; 2]> = f
                .joints
                .iter()
                .filter(|&&j| hand.joints[j].is_moving())
                .map(|&j| to_w(&data.p_PJ[j]))
                .collect();
            pts.push(to_w(&tip_position(hand, &data, fi)));
            per.push(pts);
        }
        fingers_at.push(per);
    }
    let objects: Vec<Vec<[f64; 2]>> = g
        .poses
        .iter()
        .map(|p| {
            s.problem
                .outline
                .vertices
                .iter()
                .map(|v| {
                    let r = rot([v.x, v.y], p.object[2]);
                    [r[0] + p.object[0], r[1] + p.object[1]]
                })
                .collect()
        })
        .collect();
    // Palm rectangles.
    let mut palms: Vec<Vec<[f64; 2]>> = Vec::new();
    for l in hand.links.iter().filter(|l| l.finger.is_none()) {
        for c in &l.collisions {
            if let GeometryDesc::Box { size } = &c.geometry {
                let (hx, hy) = (size.x / 2.0, size.y / 2.0);
                let pts = [[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]]
                    .iter()
                    .map(|p| {
                        to_w(
                            &c.X_LG
                                .transform_point(&nalgebra::Point3::new(p[0], p[1], 0.0))
                                .coords,
                        )
                    })
                    .collect();
                palms.push(pts);
            }
        }
    }
    // Bounds.
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for p in objects
        .iter()
        .flatten()
        .chain(palms.iter().flatten())
        .chain(fingers_at.iter().flatten().flatten())
    {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let margin = 0.015;
    let (w, h) = (hi[0] - lo[0] + 2.0 * margin, hi[1] - lo[1] + 2.0 * margin);
    let px = 600.0 / w.max(h);
    let (wp, hp) = (w * px, h * px + 60.0);
    let tx = |p: [f64; 2]| {
        (
            (p[0] - lo[0] + margin) * px,
            (hi[1] + margin - p[1]) * px + 50.0,
        )
    };
    let pts = |v: &[[f64; 2]]| {
        v.iter()
            .map(|&p| {
                let (x, y) = tx(p);
                format!("{x:.2},{y:.2}")
            })
            .collect::<Vec<_>>()
            .join(" ")
    };
    let mut o = String::new();
    let _ = writeln!(
        o,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{wp:.0}" height="{hp:.0}" viewBox="0 0 {wp:.1} {hp:.1}" font-family="sans-serif">"#
    );
    let _ = writeln!(o, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ = writeln!(
        o,
        r#"<text x="10" y="20" font-size="15">{} — rank {} — rho = {:.4} N m{}</text>"#,
        table.task_name,
        g.rank,
        g.rho,
        if g.enveloping { " (enveloping)" } else { "" }
    );
    let _ = writeln!(
        o,
        r#"<text x="10" y="40" font-size="11">base ({:.3}, {:.3}) m; object and fingers at B_r solid, other poses ghosted; binding pose {} (acc {}, force {})</text>"#,
        g.base[0], g.base[1], g.binding.pose, g.binding.acc, g.binding.force
    );
    for (i, ob) in objects.iter().enumerate().skip(1) {
        let _ = writeln!(
            o,
            r##"<polygon points="{}" fill="none" stroke="#888" stroke-dasharray="4 3" stroke-width="1"><title>object at pose {i}</title></polygon>"##,
            pts(ob)
        );
    }
    let _ = writeln!(
        o,
        r##"<polygon points="{}" fill="#dde8f5" stroke="#1f4e8c" stroke-width="2"><title>object at B_r</title></polygon>"##,
        pts(&objects[0])
    );
    for pa in &palms {
        let _ = writeln!(
            o,
            r##"<polygon points="{}" fill="#999" stroke="#333" stroke-width="1"><title>palm</title></polygon>"##,
            pts(pa)
        );
    }
    let colors = ["#c0392b", "#27ae60", "#8e44ad", "#d35400", "#2980b9"];
    for (i, per) in fingers_at.iter().enumerate().skip(1) {
        for (fi, f) in per.iter().enumerate() {
            let _ = writeln!(
                o,
                r#"<polyline points="{}" fill="none" stroke="{}" stroke-opacity="0.25" stroke-width="2"><title>{} at pose {i}</title></polyline>"#,
                pts(f),
                colors[fi % colors.len()],
                hand.fingers[fi].name
            );
        }
    }
    for (fi, f) in fingers_at[0].iter().enumerate() {
        let _ = writeln!(
            o,
            r#"<polyline points="{}" fill="none" stroke="{}" stroke-width="4" stroke-linejoin="round"><title>{}</title></polyline>"#,
            pts(f),
            colors[fi % colors.len()],
            hand.fingers[fi].name
        );
        for p in &f[..f.len() - 1] {
            let (x, y) = tx(*p);
            let _ = writeln!(
                o,
                r#"<circle cx="{x:.2}" cy="{y:.2}" r="4" fill="white" stroke="black"/>"#
            );
        }
    }
    // Contacts and friction cones at B_r (edges of the cone of forces applied to the object).
    let mu = s.mu;
    let half = mu.atan();
    let len = 0.012;
    for c in &g.poses[0].contacts {
        let p = [c.p_w[0], c.p_w[1]];
        let n = [c.n_w[0], c.n_w[1]];
        for sgn in [-1.0, 1.0] {
            let e = rot(n, sgn * half);
            let q = [p[0] + len * e[0], p[1] + len * e[1]];
            let (x0, y0) = tx(p);
            let (x1, y1) = tx(q);
            let _ = writeln!(
                o,
                r##"<line x1="{x0:.2}" y1="{y0:.2}" x2="{x1:.2}" y2="{y1:.2}" stroke="#e67e22" stroke-width="1.5"/>"##
            );
        }
        let (x, y) = tx(p);
        let _ = writeln!(
            o,
            r#"<circle cx="{x:.2}" cy="{y:.2}" r="4" fill="black"><title>{} {} contact on {}</title></circle>"#,
            c.finger, c.kind, c.link
        );
    }
    if let RasSpec::AngularAboutPoint { point, .. } = &s.task.file.ras {
        let (x, y) = tx([point[0], point[1]]);
        let _ = writeln!(
            o,
            r##"<path d="M {:.2} {:.2} L {:.2} {:.2} M {:.2} {:.2} L {:.2} {:.2}" stroke="#000" stroke-width="2"><title>X: centre of the required rotation</title></path>"##,
            x - 6.0,
            y - 6.0,
            x + 6.0,
            y + 6.0,
            x - 6.0,
            y + 6.0,
            x + 6.0,
            y - 6.0
        );
    }
    let _ = writeln!(o, "</svg>");
    Ok(o)
}
