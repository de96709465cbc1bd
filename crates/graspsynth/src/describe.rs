//! `graspsynth describe HAND.urdf`: a starting hand description (the TOML of
//! `docs/hand.md`) estimated from the URDF, printed so that it loads as it is.
//!
//! - palm = the URDF root link;
//! - fingers = the leaf chains with at least one moving joint (the default
//!   of `model::load_hand` without a description), named after their leaf;
//! - tip point and radius from the tip body's collision geometry (the leaf
//!   and links fixed to it, or the nearest ancestor with geometry), at the
//!   mid-range configuration: the point farthest from the finger's last
//!   moving joint gives the distal direction `u`; a least-squares sphere
//!   through the geometry's vertices within one radius of the distal extreme
//!   along `u` (iterated to a fixed point) gives the tip centre and radius;
//! - the palm's facing axis and centre (for a task's `[base] axis, center`)
//!   from the fingers' workspace: the mean tip point over 64 deterministic
//!   random configurations per finger, and the unit vector from the palm
//!   origin to it;
//! - mimic, fixed and unlimited joints explained in comments.

use crate::render::shape_points;
use anyhow::{Context, Result};
use geometry::sample::SplitMix64;
use geometry::HandShapes;
use model::math::Vec3;
use model::{forward_kinematics, Hand, HandData, JointCoord, JointKind};
use std::fmt::Write;
use std::path::Path;

/// A tip estimate: point in the tip link frame (m), radius (m) and how it was found.
struct TipEstimate {
    p_lt: Vec3,
    radius: f64,
    note: String,
}

/// Collision-geometry points (palm frame, at the last FK) of the rigid body
/// of `link` (links joined to it by fixed joints), or of its nearest ancestor
/// body on the finger that has geometry.
fn body_points(hand: &Hand, shapes: &HandShapes, data: &HandData, link: usize) -> Vec<Vec3> {
    let mut l = link;
    loop {
        let body = shapes.body[l];
        let pts: Vec<Vec3> = shapes
            .shapes
            .iter()
            .filter(|s| shapes.body[s.link] == body)
            .flat_map(|s| {
                let x = data.X_PL[s.link] * s.X_LS;
                shape_points(&s.shape)
                    .into_iter()
                    .map(move |p| (x * p).coords)
            })
            .collect();
        if !pts.is_empty() {
            return pts;
        }
        match hand.links[body].parent {
            Some(p) if hand.links[p].finger.is_some() => l = p,
            _ => return pts,
        }
    }
}

fn estimate_tip(hand: &Hand, shapes: &HandShapes, data: &HandData, f: usize) -> TipEstimate {
    let fi = &hand.fingers[f];
    let tip = fi.tip_link;
    let origin = TipEstimate {
        p_lt: Vec3::zeros(),
        radius: 0.0,
        note: "no collision geometry on the tip body: tip point at the tip link origin, radius 0"
            .into(),
    };
    let pts = body_points(hand, shapes, data, tip);
    let Some(&last) = fi.joints.iter().rfind(|&&j| hand.joints[j].is_moving()) else {
        return origin;
    };
    if pts.is_empty() {
        return origin;
    }
    let p_j = data.p_PJ[last];
    let far = pts
        .iter()
        .copied()
        .max_by(|a, b| (a - p_j).norm().total_cmp(&(b - p_j).norm()))
        .expect("points");
    let d = far - p_j;
    if d.norm() < 1e-9 {
        return origin;
    }
    let u = d / d.norm();
    let smax = pts
        .iter()
        .map(|p| (p - p_j).dot(&u))
        .fold(f64::MIN, f64::max);
    // Sphere through the geometry within one radius of the distal extreme
    // (least squares: |p|^2 = 2 c.p + k, r^2 = k + |c|^2), to a fixed point.
    let mut r = 0.01;
    let mut c_p = p_j + u * (smax - r);
    for _ in 0..20 {
        let band: Vec<&Vec3> = pts
            .iter()
            .filter(|p| (*p - p_j).dot(&u) >= smax - r)
            .collect();
        let Some((c, rr)) = fit_sphere(&band) else {
            break;
        };
        let done = (rr - r).abs() < 1e-7;
        r = rr;
        c_p = c;
        if done {
            break;
        }
    }
    let p_lt = data.X_PL[tip].inverse_transform_point(&c_p.into()).coords;
    TipEstimate {
        p_lt,
        radius: r,
        note: format!(
            "estimated from the collision geometry of '{}' (distal extreme {:.4} m from the last moving joint)",
            hand.links[shapes.body[tip]].name, smax
        ),
    }
}

/// Least-squares sphere through `pts` (centre, radius), if well posed.
fn fit_sphere(pts: &[&Vec3]) -> Option<(Vec3, f64)> {
    if pts.len() < 4 {
        return None;
    }
    let mut a = nalgebra::Matrix4::<f64>::zeros();
    let mut b = nalgebra::Vector4::<f64>::zeros();
    for p in pts {
        let row = nalgebra::Vector4::new(2.0 * p.x, 2.0 * p.y, 2.0 * p.z, 1.0);
        a += row * row.transpose();
        b += row * p.norm_squared();
    }
    let x = a.lu().solve(&b)?;
    let c = Vec3::new(x[0], x[1], x[2]);
    let r2 = x[3] + c.norm_squared();
    (r2 > 0.0 && r2.is_finite()).then(|| (c, r2.sqrt()))
}

fn f3(v: &Vec3) -> String {
    let c = |x: f64| {
        let x = if x.abs() < 5e-7 { 0.0 } else { x };
        format!("{x:.6}")
    };
    format!("[{}, {}, {}]", c(v.x), c(v.y), c(v.z))
}

/// TOML string literal.
fn q(s: &str) -> String {
    format!("{s:?}")
}

/// A comment line naming `joints` (comma-separated, between `before` and
/// `after`), when there are any.
fn joint_note<'a>(
    o: &mut String,
    joints: impl Iterator<Item = &'a model::Joint>,
    before: &str,
    after: &str,
) {
    let names: Vec<&str> = joints.map(|j| j.name.as_str()).collect();
    if !names.is_empty() {
        let _ = writeln!(o, "{before}{}{after}", names.join(", "));
    }
}

/// The description text for the hand in `urdf` (see the module docs).
pub fn describe(urdf: &Path, package_path: &[std::path::PathBuf]) -> Result<String> {
    let opts = model::LoadOptions {
        description: None,
        packages: model::PackagePaths::from_env().with_dirs(package_path),
        no_auto_description: true,
    };
    let hand = model::load_hand(urdf, &opts)?;
    anyhow::ensure!(
        !hand.fingers.is_empty(),
        "{}: no leaf chain with a moving joint: no finger to describe",
        urdf.display()
    );
    let shapes = HandShapes::new(&hand)
        .with_context(|| format!("{}: collision geometry", urdf.display()))?;
    let mut data = HandData::new(&hand);
    let q_mid = hand.q_mid();
    forward_kinematics(&hand, &mut data, &q_mid);
    let tips: Vec<TipEstimate> = (0..hand.fingers.len())
        .map(|f| estimate_tip(&hand, &shapes, &data, f))
        .collect();
    // Workspace: 64 configurations per finger inside the limits.
    let mut rng = SplitMix64::new(11);
    let mut sum = Vec3::zeros();
    let mut n = 0usize;
    let mut qs = q_mid.clone();
    for (f, fi) in hand.fingers.iter().enumerate() {
        for _ in 0..64 {
            for i in fi.q_range.clone() {
                let (lo, hi) = (hand.q_lower[i], hand.q_upper[i]);
                let (lo, hi) = if lo.is_finite() && hi.is_finite() {
                    (lo, hi)
                } else {
                    (-std::f64::consts::PI, std::f64::consts::PI)
                };
                qs[i] = rng.range(lo, hi);
            }
            forward_kinematics(&hand, &mut data, &qs);
            sum += (data.X_PL[fi.tip_link] * nalgebra::Point3::from(tips[f].p_lt)).coords;
            n += 1;
        }
        qs[fi.q_range.clone()].copy_from_slice(&q_mid[fi.q_range.clone()]);
    }
    let centre = sum / n as f64;
    let axis = if centre.norm() > 1e-9 {
        centre / centre.norm()
    } else {
        Vec3::z()
    };
    let palm = &hand.links[0].name;
    let mut o = String::new();
    let _ = writeln!(
        o,
        "# Hand description for {} (robot '{}'), written by `graspsynth describe`:",
        urdf.display(),
        hand.name
    );
    let _ = writeln!(
        o,
        "# a starting point estimated from the URDF; check it with\n#   graspsynth render {} --hand THIS.toml --q ... --scene hand.obj\n# Format: docs/hand.md.",
        urdf.display()
    );
    let _ = writeln!(
        o,
        "#\n# For a task's [base] (approach poses), the fingers' workspace in the palm frame:"
    );
    let _ = writeln!(
        o,
        "#   axis = {}     # palm origin -> mean tip point\n#   center = {}   # m, mean tip point over 64 configurations per finger",
        f3(&axis),
        f3(&centre)
    );
    let mimic: Vec<String> = hand
        .joints
        .iter()
        .filter_map(|j| match j.coord {
            JointCoord::Mimic {
                index,
                multiplier,
                offset,
            } => Some(format!(
                "#   '{}' = {multiplier} * '{}' + {offset}",
                j.name, hand.q_names[index]
            )),
            _ => None,
        })
        .collect();
    if !mimic.is_empty() {
        let _ = writeln!(
            o,
            "#\n# Mimic joints (URDF <mimic>): not coordinates of their own; they move with\n# their master, and the search keeps them coupled (the master's torque is the\n# sum over the joints it drives):"
        );
        for m in mimic {
            let _ = writeln!(o, "{m}");
        }
    }
    joint_note(
        &mut o,
        hand.joints.iter().filter(|j| j.kind == JointKind::Fixed),
        "#\n# Fixed joints (links joined by them are one rigid body, making at most one\n# contact): ",
        "",
    );
    joint_note(
        &mut o,
        hand.q_joint
            .iter()
            .map(|&j| &hand.joints[j])
            .filter(|j| j.effort.is_nan() || j.effort <= 0.0),
        "#\n# No URDF effort limit (effort 0 or missing): ",
        "; search.effort_limits\n# cannot bound these joints and search.objective = \"effort_ratio\" is refused.",
    );
    let _ = writeln!(o, "\npalm = {}", q(palm));
    for (f, fi) in hand.fingers.iter().enumerate() {
        let joints: Vec<String> = fi
            .joints
            .iter()
            .filter(|&&j| hand.joints[j].is_moving())
            .map(|&j| hand.joints[j].name.clone())
            .collect();
        let _ = writeln!(
            o,
            "\n# {} moving joint(s): {}\n# tip: {}",
            joints.len(),
            joints.join(", "),
            tips[f].note
        );
        let _ = writeln!(o, "[[finger]]");
        let _ = writeln!(o, "name = {}", q(&fi.name));
        let _ = writeln!(o, "tip_link = {}", q(&hand.links[fi.tip_link].name));
        let _ = writeln!(o, "tip_point = {}", f3(&tips[f].p_lt));
        let _ = writeln!(o, "tip_radius = {:.6}", tips[f].radius);
    }
    Ok(o)
}
