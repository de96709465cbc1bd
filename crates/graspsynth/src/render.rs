//! `render --svg`: the picture of a planar grasp (the paper's Figs. 3-4):
//! object at B_r and ghosted at the other poses, palm, fingers, contacts,
//! friction cones, and the X mark of a rotation task.

use crate::run::load_setup;
use crate::table::{GraspOut, TableFile};
use anyhow::{Context, Result};
use model::math::Vec3;
use model::{forward_kinematics, tip_position, GeometryDesc, HandData};
use std::fmt::Write;
use std::path::Path;
use task::RasSpec;

/// Read a table.json.
pub fn read_table(path: &Path) -> Result<TableFile> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    parse_table(&text, &path.display().to_string())
}

/// Parse table.json's text (`name` names it in errors), checking its format.
pub fn parse_table(text: &str, name: &str) -> Result<TableFile> {
    let t: TableFile =
        serde_json::from_str(text).with_context(|| format!("{name}: not a graspsynth table"))?;
    anyhow::ensure!(
        crate::table::TABLE_FORMATS_READ.contains(&t.format.as_str()),
        "{name}: format '{}' is not one of {}",
        t.format,
        crate::table::TABLE_FORMATS_READ.join(", ")
    );
    Ok(t)
}

fn rot(v: [f64; 2], th: f64) -> [f64; 2] {
    let (s, c) = th.sin_cos();
    [c * v[0] - s * v[1], s * v[0] + c * v[1]]
}

/// The grasp of rank `rank` (1 = best).
fn grasp_of_rank(table: &TableFile, rank: usize) -> Result<&GraspOut> {
    table
        .grasps
        .iter()
        .find(|g| g.rank == rank)
        .with_context(|| {
            format!(
                "the table has no grasp of rank {rank} (it has {})",
                table.grasps.len()
            )
        })
}

/// Check a grasp of a (possibly hand-edited) table against the hand and
/// the task it is drawn with, before drawing: every array the drawing
/// indexes has the length the hand and the task give it, and every number
/// is finite. `n_poses` is |S_B| of the task.
pub fn validate_grasp(
    table: &TableFile,
    g: &GraspOut,
    hand: &model::Hand,
    n_poses: usize,
) -> Result<()> {
    let planar = table.mode == "planar";
    let at = |what: String| format!("{}: grasp of rank {}: {what}", table.task, g.rank);
    let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
    let (nb, no) = if planar { (3, 3) } else { (6, 6) };
    // A pose vector `what` of `kind` (palm / object) needs `n` finite numbers.
    let pose_vec = |what: &str, v: &[f64], n: usize, kind: &str| -> Result<()> {
        anyhow::ensure!(
            v.len() == n && finite(v),
            at(format!(
                "{what} has {} values, a {} {kind} pose needs {n} finite numbers",
                v.len(),
                table.mode
            ))
        );
        Ok(())
    };
    pose_vec("`base`", &g.base, nb, "palm")?;
    anyhow::ensure!(
        !g.poses.is_empty(),
        at("`poses` is empty (a grasp has one entry per object pose, B_r first)".into())
    );
    anyhow::ensure!(
        g.poses.len() == n_poses,
        at(format!(
            "`poses` has {} entries, the task has {n_poses} object poses",
            g.poses.len()
        ))
    );
    let nf = hand.fingers.len();
    anyhow::ensure!(
        g.tips.len() == nf && g.branches.len() == nf,
        at(format!(
            "`tips`/`branches` have {}/{} entries for a hand with {nf} fingers",
            g.tips.len(),
            g.branches.len()
        ))
    );
    for (i, p) in g.poses.iter().enumerate() {
        anyhow::ensure!(
            p.q.len() == hand.nq() && finite(&p.q),
            at(format!(
                "poses[{i}].q has {} values, the hand has {} coordinates (finite numbers, rad or m)",
                p.q.len(),
                hand.nq()
            ))
        );
        pose_vec(&format!("poses[{i}].object"), &p.object, no, "object")?;
        for (k, c) in p.contacts.iter().enumerate() {
            anyhow::ensure!(
                finite(&c.p_w) && finite(&c.n_w) && finite(&c.p_o) && finite(&c.p_l),
                at(format!(
                    "poses[{i}].contacts[{k}]: a coordinate is not finite"
                ))
            );
        }
    }
    Ok(())
}

/// Margin of a planar SVG drawing around what it shows (m).
const SVG_MARGIN: f64 = 0.015;

/// The frame of a planar SVG drawing: the bounding box of the drawn points
/// (m, in W) grown by [`SVG_MARGIN`], scaled to 600 px on its longer side,
/// y up, `top` px below the picture's top edge (room for the title lines).
pub(crate) struct SvgFrame {
    /// Lower corner of the bounding box (m).
    lo: [f64; 2],
    /// Upper corner of the bounding box (m).
    hi: [f64; 2],
    /// Offset of the drawing below the picture's top edge (px).
    top: f64,
    /// Width of the framed box, margins included (m).
    pub w: f64,
    /// Height of the framed box, margins included (m).
    pub h: f64,
    /// Scale (px per m).
    pub px: f64,
}

impl SvgFrame {
    /// The frame of `points` (m), drawn `top` px below the top edge.
    pub(crate) fn around<'a>(points: impl IntoIterator<Item = &'a [f64; 2]>, top: f64) -> Self {
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for p in points {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let m = SVG_MARGIN;
        let (w, h) = (hi[0] - lo[0] + 2.0 * m, hi[1] - lo[1] + 2.0 * m);
        let px = 600.0 / w.max(h);
        Self {
            lo,
            hi,
            top,
            w,
            h,
            px,
        }
    }

    /// Picture coordinates (px) of the point `p` (m, in W).
    pub(crate) fn tx(&self, p: [f64; 2]) -> (f64, f64) {
        let m = SVG_MARGIN;
        (
            (p[0] - self.lo[0] + m) * self.px,
            (self.hi[1] + m - p[1]) * self.px + self.top,
        )
    }

    /// The `points` attribute of an SVG polygon or polyline through `v`.
    pub(crate) fn points(&self, v: &[[f64; 2]]) -> String {
        v.iter()
            .map(|&p| {
                let (x, y) = self.tx(p);
                format!("{x:.2},{y:.2}")
            })
            .collect::<Vec<_>>()
            .join(" ")
    }
}

/// Render grasp `rank` of `table` as SVG text.
pub fn render_svg(table: &TableFile, rank: usize) -> Result<String> {
    let g = grasp_of_rank(table, rank)?;
    anyhow::ensure!(
        table.mode == "planar",
        "--svg draws planar grasps; this table is {}",
        table.mode
    );
    let s = load_setup(&table.task_file())
        .with_context(|| format!("re-loading the task {}", table.task_file().display()))?;
    let hand = &s.hand;
    validate_grasp(table, g, hand, s.problem.poses.len())?;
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
    let frame = SvgFrame::around(
        objects
            .iter()
            .flatten()
            .chain(palms.iter().flatten())
            .chain(fingers_at.iter().flatten().flatten()),
        65.0,
    );
    let (wp, hp) = (frame.w * frame.px, frame.h * frame.px + 75.0);
    let tx = |p: [f64; 2]| frame.tx(p);
    let pts = |v: &[[f64; 2]]| frame.points(v);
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
        r#"<text x="10" y="38" font-size="11">base ({:.3}, {:.3}) m; binding pose {} (acc {}, force {})</text>"#,
        g.base[0], g.base[1], g.binding.pose, g.binding.acc, g.binding.force
    );
    let _ = writeln!(
        o,
        r#"<text x="10" y="52" font-size="11">object and fingers at B_r solid, other poses ghosted; orange: friction cone edges</text>"#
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

/// An OBJ writer accumulating named, coloured groups (1-based indices).
struct ObjWriter {
    obj: String,
    nv: usize,
}

impl ObjWriter {
    fn group(&mut self, name: &str, material: &str) {
        let _ = writeln!(self.obj, "o {name}\nusemtl {material}");
    }
    fn mesh(&mut self, vertices: &[Vec3], triangles: &[[u32; 3]]) {
        for v in vertices {
            let _ = writeln!(self.obj, "v {:.6} {:.6} {:.6}", v.x, v.y, v.z);
        }
        for t in triangles {
            let _ = writeln!(
                self.obj,
                "f {} {} {}",
                self.nv + t[0] as usize + 1,
                self.nv + t[1] as usize + 1,
                self.nv + t[2] as usize + 1
            );
        }
        self.nv += vertices.len();
    }
}

/// Vertices and triangles of a mesh.
type TriList = (Vec<nalgebra::Point3<f64>>, Vec<[u32; 3]>);

/// Triangles of a parry shape in its own frame (None for shapes without one).
fn shape_trimesh(shape: &parry3d_f64::shape::SharedShape) -> Option<TriList> {
    use parry3d_f64::shape::TypedShape;
    match shape.as_typed_shape() {
        TypedShape::Cuboid(c) => Some(c.to_trimesh()),
        TypedShape::Ball(b) => Some(b.to_trimesh(10, 16)),
        TypedShape::Cylinder(c) => Some(c.to_trimesh(16)),
        TypedShape::Capsule(c) => Some(c.to_trimesh(10, 16)),
        TypedShape::ConvexPolyhedron(c) => Some(c.to_trimesh()),
        TypedShape::Segment(s) => {
            // A thin box along the segment, 1 mm wide.
            let a = s.a.coords;
            let b = s.b.coords;
            let d = b - a;
            let (_, _, e1, e2) = frame_along(&d, 5e-4);
            let mut v = Vec::new();
            for p in [a, b] {
                for (s1, s2) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                    v.push(nalgebra::Point3::from(p + e1 * s1 + e2 * s2));
                }
            }
            Some((v, box_tris()))
        }
        _ => None,
    }
}

/// Vertices of a parry shape's triangulation in its own frame (empty for
/// shapes without one), e.g. to estimate a tip from a link's geometry.
pub(crate) fn shape_points(shape: &parry3d_f64::shape::SharedShape) -> Vec<nalgebra::Point3<f64>> {
    shape_trimesh(shape).map(|(v, _)| v).unwrap_or_default()
}

fn box_tris() -> Vec<[u32; 3]> {
    vec![
        [0, 2, 1],
        [0, 3, 2],
        [4, 5, 6],
        [4, 6, 7],
        [0, 1, 5],
        [0, 5, 4],
        [1, 2, 6],
        [1, 6, 5],
        [2, 3, 7],
        [2, 7, 6],
        [3, 0, 4],
        [3, 4, 7],
    ]
}

/// A frame along `d`: its length (m, at least 1e-9), unit direction `u` and
/// two vectors of length `width` (m) orthogonal to `u` and to each other.
fn frame_along(d: &Vec3, width: f64) -> (f64, Vec3, Vec3, Vec3) {
    let len = d.norm().max(1e-9);
    let u = d / len;
    let t = if u.x.abs() < 0.9 {
        Vec3::x()
    } else {
        Vec3::y()
    };
    let e1 = (t - u * t.dot(&u)).normalize() * width;
    let e2 = u.cross(&e1);
    (len, u, e1, e2)
}

/// An arrow from `p` along `d` (m): a thin square shaft and a pyramid head.
fn arrow(p: &Vec3, d: &Vec3, width: f64) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let (len, u, e1, e2) = frame_along(d, width);
    let shaft_end = p + u * (0.75 * len);
    let mut v = Vec::new();
    for q in [*p, shaft_end] {
        for (s1, s2) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            v.push(q + e1 * s1 + e2 * s2);
        }
    }
    let mut tris = box_tris();
    let base = v.len() as u32;
    for (s1, s2) in [(-3.0, -3.0), (3.0, -3.0), (3.0, 3.0), (-3.0, 3.0)] {
        v.push(shaft_end + e1 * s1 + e2 * s2);
    }
    v.push(p + u * len);
    let apex = base + 4;
    for k in 0..4u32 {
        tris.push([base + k, base + (k + 1) % 4, apex]);
    }
    tris.push([base, base + 2, base + 1]);
    tris.push([base, base + 3, base + 2]);
    (v, tris)
}

/// One coloured mesh of a scene, in W (m).
#[derive(Debug, Clone)]
pub struct SceneMesh {
    /// Node name: `palm_<link>_<k>`, `<finger>_<link>_<k>`, `object`,
    /// `contact_<i>_<finger>_<kind>`, `force_<i>`, `cone_<i>`.
    pub name: String,
    /// Material (see [`MATERIALS`]).
    pub material: &'static str,
    /// Vertices in W (m).
    pub vertices: Vec<Vec3>,
    /// Triangles (counter-clockwise seen from outside).
    pub triangles: Vec<[u32; 3]>,
}

/// The materials of a scene: name, colour (linear RGB) and opacity.
pub const MATERIALS: [(&str, [f64; 3], f64); 11] = [
    ("palm", [0.55, 0.55, 0.55], 1.0),
    ("finger0", [0.75, 0.22, 0.17], 1.0),
    ("finger1", [0.15, 0.68, 0.38], 1.0),
    ("finger2", [0.56, 0.27, 0.68], 1.0),
    ("finger3", [0.83, 0.33, 0.0], 1.0),
    ("finger4", [0.16, 0.5, 0.73], 1.0),
    ("object", [0.45, 0.62, 0.85], 0.6),
    ("contact", [0.05, 0.05, 0.05], 1.0),
    ("force", [0.9, 0.49, 0.13], 1.0),
    ("tip", [0.95, 0.85, 0.1], 0.5),
    ("cone", [0.95, 0.85, 0.2], 0.35),
];

/// The material of finger `f` of a hand is `FINGER_MATERIALS[f % 5]`.
pub const FINGER_MATERIALS: [&str; 5] = ["finger0", "finger1", "finger2", "finger3", "finger4"];

/// A friction cone at `p` around the unit normal `n` (the finger's force
/// direction), half angle atan(mu), `height` m long: apex at the contact.
fn cone_mesh(p: &Vec3, n: &Vec3, mu: f64, height: f64) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let k = 16u32;
    let u = n.normalize();
    let t = if u.x.abs() < 0.9 {
        Vec3::x()
    } else {
        Vec3::y()
    };
    let e1 = (t - u * t.dot(&u)).normalize();
    let e2 = u.cross(&e1);
    let r = height * mu;
    let mut v = vec![*p];
    for i in 0..k {
        let b = 2.0 * std::f64::consts::PI * i as f64 / k as f64;
        v.push(p + u * height + (e1 * b.cos() + e2 * b.sin()) * r);
    }
    let centre = v.len() as u32;
    v.push(p + u * height);
    let mut tris = Vec::new();
    for i in 0..k {
        let a = 1 + i;
        let b = 1 + (i + 1) % k;
        tris.push([0, b, a]);
        tris.push([centre, a, b]);
    }
    (v, tris)
}

/// The meshes of grasp `rank` of a spatial table at object pose `pose`:
/// the hand's collision shapes at the grasp, the object, a small cube at
/// each contact, an arrow along each contact force (0.02 m per N) — the
/// Subproblem 2 optimum at the binding vertex when `pose` is the binding
/// pose, else along the contact normal — and each contact's friction cone.
pub fn scene_meshes(table: &TableFile, rank: usize, pose: usize) -> Result<Vec<SceneMesh>> {
    anyhow::ensure!(
        table.mode == "spatial",
        "--scene draws spatial grasps; this table is {} (use --svg)",
        table.mode
    );
    let g = grasp_of_rank(table, rank)?;
    let p = g
        .poses
        .get(pose)
        .with_context(|| format!("the grasp has no pose {pose} (it has {})", g.poses.len()))?;
    let s = crate::run::load_spatial_setup(&table.task_file())
        .with_context(|| format!("re-loading the task {}", table.task_file().display()))?;
    let hand = &s.hand;
    validate_grasp(table, g, hand, s.poses.len())?;
    let cand = crate::table::candidate_from_grasp(&s, g)?;
    let x_wp = cand.X_WP;
    let x_wo = cand.poses[pose].X_WO;
    let mut data = HandData::new(hand);
    forward_kinematics(hand, &mut data, &p.q);
    let mut out = hand_meshes(hand, &s.shapes, &data, &x_wp);
    let surf = &s.object.surface.mesh;
    out.push(SceneMesh {
        name: "object".into(),
        material: "object",
        vertices: surf.vertices.iter().map(|q| (x_wo * q).coords).collect(),
        triangles: surf.triangles.clone(),
    });
    // Forces at the binding vertex (if this is the binding pose).
    let forces: Option<Vec<Vec3>> = if pose == g.binding.pose {
        let eval = search::solve::spatial_evaluator(&s, std::slice::from_ref(&cand));
        use search::sub1::Evaluator;
        let pd = eval.pose_data(0, pose)?;
        let tv = eval.vertices();
        match sub2::solve_fresh(
            &pd.inst,
            &tv.acc[pose][g.binding.acc],
            &tv.force[pose][g.binding.force],
            pd.g_r_for(g.binding.force)?,
        )? {
            sub2::Sub2Result::Optimal { f, .. } => Some(
                (0..p.contacts.len())
                    .map(|c| Vec3::new(f[3 * c], f[3 * c + 1], f[3 * c + 2]))
                    .collect(),
            ),
            sub2::Sub2Result::Infeasible => None,
        }
    } else {
        None
    };
    for (i, c) in p.contacts.iter().enumerate() {
        let pw = Vec3::from(c.p_w);
        let h = 0.002;
        let mut v = Vec::new();
        for z in [-h, h] {
            for (x, y) in [(-h, -h), (h, -h), (h, h), (-h, h)] {
                v.push(pw + Vec3::new(x, y, z));
            }
        }
        out.push(SceneMesh {
            name: format!("contact_{i}_{}_{}", c.finger, c.kind),
            material: "contact",
            vertices: v,
            triangles: box_tris(),
        });
        let d = match &forces {
            Some(f) => f[i] * 0.02,
            None => Vec3::from(c.n_w) * 0.02,
        };
        if d.norm() > 1e-6 {
            let (v, t) = arrow(&pw, &d, 4e-4);
            out.push(SceneMesh {
                name: format!("force_{i}"),
                material: "force",
                vertices: v,
                triangles: t,
            });
        }
        let (v, t) = cone_mesh(&pw, &Vec3::from(c.n_w), s.mu, 0.01);
        out.push(SceneMesh {
            name: format!("cone_{i}"),
            material: "cone",
            vertices: v,
            triangles: t,
        });
    }
    Ok(out)
}

/// Render grasp `rank` of a spatial `table` at object pose `pose` as an OBJ
/// scene (returns the OBJ text, which refers to `mtl_name`, and the MTL
/// text): the meshes of [`scene_meshes`], one group each (friction cones
/// left out: OBJ viewers draw them opaque).
pub fn render_scene(
    table: &TableFile,
    rank: usize,
    pose: usize,
    mtl_name: &str,
) -> Result<(String, String)> {
    let g = grasp_of_rank(table, rank)?;
    let meshes = scene_meshes(table, rank, pose)?;
    let mut w = ObjWriter {
        obj: format!(
            "# graspsynth scene: task '{}', rank {}, rho = {:.6} N m, pose {}\nmtllib {}\n",
            table.task_name, g.rank, g.rho, pose, mtl_name
        ),
        nv: 0,
    };
    for m in meshes.iter().filter(|m| m.material != "cone") {
        w.group(&m.name, m.material);
        w.mesh(&m.vertices, &m.triangles);
    }
    Ok((w.obj, materials()))
}

/// The MTL text of every scene.
fn materials() -> String {
    let mut mtl = String::from("# graspsynth scene materials\n");
    for (name, kd, alpha) in MATERIALS.iter().filter(|m| m.0 != "cone") {
        let _ = writeln!(
            mtl,
            "newmtl {name}\nKd {} {} {}\nKa 0.1 0.1 0.1\nd {alpha}\nillum 1\n",
            kd[0], kd[1], kd[2]
        );
    }
    mtl
}

/// Append the hand's collision shapes at the last forward kinematics in
/// `data` (palm at `x_wp`) to `w`: groups `palm_<link>_<k>` and
/// `<finger>_<link>_<k>`.
fn hand_groups(
    w: &mut ObjWriter,
    hand: &model::Hand,
    shapes: &geometry::HandShapes,
    data: &HandData,
    x_wp: &model::math::Iso3,
) {
    for m in hand_meshes(hand, shapes, data, x_wp) {
        w.group(&m.name, m.material);
        w.mesh(&m.vertices, &m.triangles);
    }
}

/// The hand's collision shapes at the last forward kinematics in `data`
/// (palm at `x_wp`), in W: `palm_<link>_<k>` and `<finger>_<link>_<k>`.
fn hand_meshes(
    hand: &model::Hand,
    shapes: &geometry::HandShapes,
    data: &HandData,
    x_wp: &model::math::Iso3,
) -> Vec<SceneMesh> {
    let mut out = Vec::new();
    for (k, ls) in shapes.shapes.iter().enumerate() {
        let Some((v, t)) = shape_trimesh(&ls.shape) else {
            continue;
        };
        let x = x_wp * data.X_PL[ls.link] * ls.X_LS;
        let link = &hand.links[ls.link];
        let (name, material) = match shapes.finger[ls.link] {
            Some(f) => (
                format!("{}_{}_{k}", hand.fingers[f].name, link.name),
                FINGER_MATERIALS[f % 5],
            ),
            None => (format!("palm_{}_{k}", link.name), "palm"),
        };
        out.push(SceneMesh {
            name,
            material,
            vertices: v.iter().map(|q| (x * q).coords).collect(),
            triangles: t,
        });
    }
    out
}

/// The bare hand at configuration `q` (palm frame = W) as an OBJ scene: its
/// collision shapes and each finger's tip ball (group `tip_<finger>`, a
/// translucent sphere of the description's tip radius at the tip point; a
/// 1 mm marker for radius 0). Returns the OBJ text (referring to
/// `mtl_name`) and the MTL text.
pub fn render_hand_scene(
    hand: &model::Hand,
    q: &[f64],
    mtl_name: &str,
) -> Result<(String, String)> {
    let shapes = geometry::HandShapes::new(hand)?;
    let mut data = HandData::new(hand);
    forward_kinematics(hand, &mut data, q);
    let mut w = ObjWriter {
        obj: format!(
            "# graspsynth hand scene: '{}' at q = {:?} (palm frame)\nmtllib {}\n",
            hand.name, q, mtl_name
        ),
        nv: 0,
    };
    hand_groups(&mut w, hand, &shapes, &data, &model::math::Iso3::identity());
    for (f, fi) in hand.fingers.iter().enumerate() {
        let c = model::tip_position(hand, &data, f);
        let ball = parry3d_f64::shape::Ball::new(fi.tip_radius.max(1e-3));
        let (v, t) = ball.to_trimesh(10, 16);
        let vw: Vec<Vec3> = v.iter().map(|p| p.coords + c).collect();
        w.group(&format!("tip_{}", fi.name), "tip");
        w.mesh(&vw, &t);
    }
    Ok((w.obj, materials()))
}

/// Render grasp `rank` of a spatial table as binary glTF 2.0 (.glb): one
/// glTF scene per object pose (`pose_<I>`, the binding pose's scene the
/// default) or only `pose`; every mesh of [`scene_meshes`] a named node
/// (hand links, object, contacts, force arrows at the binding vertex,
/// friction cones), materials as [`MATERIALS`] (alpha-blended where
/// translucent). Coordinates are W in metres (glTF's unit), z up as in W.
pub fn render_glb(table: &TableFile, rank: usize, pose: Option<usize>) -> Result<Vec<u8>> {
    let g = grasp_of_rank(table, rank)?;
    let poses: Vec<usize> = match pose {
        Some(p) => vec![p],
        None => (0..g.poses.len()).collect(),
    };
    let mut scenes = Vec::new();
    for &p in &poses {
        scenes.push((format!("pose_{p}"), scene_meshes(table, rank, p)?));
    }
    let default = poses.iter().position(|&p| p == g.binding.pose).unwrap_or(0);
    Ok(crate::gltf::glb(
        &scenes,
        default,
        &format!(
            "graspsynth: task '{}', rank {}, rho = {:.6} N m",
            table.task_name, g.rank, g.rho
        ),
    ))
}
