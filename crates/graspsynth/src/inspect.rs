//! `graspsynth inspect`: the hand model as numbers, to check against another
//! dynamics library. The JSON format is documented in `docs/inspect.md`.

use anyhow::{Context, Result};
use dynamics::{gravity_torque, mass_matrix, DynData};
use model::math::{DMat, DVec, Vec3};
use model::{forward_kinematics, point_jacobian, tip_position, Hand, HandData};
use serde::Serialize;

/// Version tag of the JSON written by `inspect --json`.
pub const INSPECT_FORMAT: &str = "graspsynth.inspect/1";

/// Largest coordinate count M for which `inspect` reports the dense M x M
/// mass matrix and full-width Jacobians; above it the output stays linear
/// in the size of the hand (see docs/inspect.md).
pub const DENSE_MAX_NQ: usize = 300;

/// One finger in the inspect report.
#[derive(Debug, Serialize)]
pub struct FingerReport {
    /// Finger name.
    pub name: String,
    /// Tip link name.
    pub tip_link: String,
    /// Tip point in the tip link frame (m).
    pub tip_point: [f64; 3],
    /// Tip radius (m).
    pub tip_radius: f64,
    /// Indices into q of this finger's coordinates.
    pub q_indices: Vec<usize>,
    /// Tip point in the palm frame (m).
    pub tip_position: [f64; 3],
    /// Positional Jacobian of the tip point in the palm frame, 3 rows x M
    /// columns (m/rad or m/m).
    pub tip_jacobian: Vec<Vec<f64>>,
}

/// The inspect report (`--json` prints it).
#[derive(Debug, Serialize)]
pub struct InspectReport {
    /// Format tag, [`INSPECT_FORMAT`].
    pub format: &'static str,
    /// Robot name.
    pub hand: String,
    /// URDF path.
    pub urdf: String,
    /// Palm link name.
    pub palm: String,
    /// Coordinate (joint) names, in the order of q.
    pub joints: Vec<String>,
    /// Lower limits (rad or m; null when unbounded).
    pub q_lower: Vec<Option<f64>>,
    /// Upper limits (rad or m; null when unbounded).
    pub q_upper: Vec<Option<f64>>,
    /// The configuration used (rad or m).
    pub q: Vec<f64>,
    /// Gravity vector in the palm frame (m/s^2).
    pub gravity: [f64; 3],
    /// Whether the hand can be used in planar mode.
    pub planar: bool,
    /// Fingers.
    pub fingers: Vec<FingerReport>,
    /// M_r, M x M, row-major (kg m^2, kg for prismatic rows/columns).
    pub mass_matrix: Vec<Vec<f64>>,
    /// g_r (N m or N): the torque holding the fingers against gravity.
    pub gravity_torque: Vec<f64>,
    /// Load-time warnings.
    pub warnings: Vec<String>,
}

fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

fn rows(m: &DMat) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|r| (0..m.ncols()).map(|c| m[(r, c)]).collect())
        .collect()
}

/// The default configuration of `inspect`: 0 clamped into each joint's limits.
pub fn default_q(hand: &Hand) -> Vec<f64> {
    hand.q_lower
        .iter()
        .zip(&hand.q_upper)
        .map(|(&lo, &hi)| 0.0f64.clamp(lo, hi))
        .collect()
}

/// Compute the inspect report of `hand` at `q` with gravity `g` (palm frame).
pub fn inspect(hand: &Hand, q: &[f64], g: Vec3) -> Result<InspectReport> {
    anyhow::ensure!(
        q.len() == hand.nq(),
        "q has {} values, the hand has {} coordinates",
        q.len(),
        hand.nq()
    );
    let mut warnings: Vec<String> = hand
        .warnings
        .iter()
        .cloned()
        .chain(data_warnings(hand))
        .chain(q_warnings(hand, q))
        .collect();
    let nq = hand.nq();
    let dense = nq <= DENSE_MAX_NQ;
    let mut data = HandData::new(hand);
    let mut dd = DynData::new(hand);
    forward_kinematics(hand, &mut data, q);
    let mut m = DMat::zeros(if dense { nq } else { 0 }, if dense { nq } else { 0 });
    if dense {
        mass_matrix(hand, &data, &mut dd, &mut m);
    } else {
        warnings.push(format!(
            "M = {nq} coordinates: mass_matrix (M x M) omitted and each tip_jacobian given over its finger's q_indices only (more than {DENSE_MAX_NQ} coordinates)"
        ));
    }
    let mut gr = DVec::zeros(hand.nq());
    gravity_torque(hand, &data, &mut dd, &g, &mut gr);
    let mut j = DMat::zeros(3, hand.nq());
    let fingers = hand
        .fingers
        .iter()
        .enumerate()
        .map(|(fi, f)| {
            point_jacobian(hand, &data, f.tip_link, &f.p_LT, &mut j);
            let p = tip_position(hand, &data, fi);
            FingerReport {
                name: f.name.clone(),
                tip_link: hand.links[f.tip_link].name.clone(),
                tip_point: [f.p_LT.x, f.p_LT.y, f.p_LT.z],
                tip_radius: f.tip_radius,
                q_indices: f.q_range.clone().collect(),
                tip_position: [p.x, p.y, p.z],
                tip_jacobian: if dense {
                    rows(&j)
                } else {
                    (0..3)
                        .map(|r| f.q_range.clone().map(|c| j[(r, c)]).collect())
                        .collect()
                },
            }
        })
        .collect();
    Ok(InspectReport {
        format: INSPECT_FORMAT,
        hand: hand.name.clone(),
        urdf: hand.source.display().to_string(),
        palm: hand.links[0].name.clone(),
        joints: hand.q_names.clone(),
        q_lower: hand.q_lower.iter().map(|&v| finite(v)).collect(),
        q_upper: hand.q_upper.iter().map(|&v| finite(v)).collect(),
        q: q.to_vec(),
        gravity: [g.x, g.y, g.z],
        planar: hand.is_planar(),
        fingers,
        mass_matrix: rows(&m),
        gravity_torque: gr.iter().copied().collect(),
        warnings,
    })
}

/// Values of `q` outside their joint's limits, one message each.
pub fn q_warnings(hand: &Hand, q: &[f64]) -> Vec<String> {
    q.iter()
        .enumerate()
        .filter(|&(i, &v)| !(v >= hand.q_lower[i] - 1e-12 && v <= hand.q_upper[i] + 1e-12))
        .map(|(i, &v)| {
            format!(
                "q '{}' = {v} is outside its limits [{}, {}]",
                hand.q_names[i], hand.q_lower[i], hand.q_upper[i]
            )
        })
        .collect()
}

/// Implausible data visible in the model: a centre of mass far outside its
/// link's collision geometry (farther than 5 mm and half the geometry's
/// bounding-box diagonal from that box), and placeholder joint limits (every
/// coordinate with the same limits, e.g. 0..pi).
pub fn data_warnings(hand: &Hand) -> Vec<String> {
    let mut out = Vec::new();
    use parry3d_f64::bounding_volume::BoundingVolume;
    use parry3d_f64::query::PointQuery;
    match geometry::HandShapes::new(hand) {
        Ok(shapes) => {
            for (l, link) in hand.links.iter().enumerate() {
                if !link.has_inertial || link.inertial.mass <= 0.0 {
                    continue;
                }
                let mut bb = parry3d_f64::bounding_volume::Aabb::new_invalid();
                for s in &shapes.shapes[shapes.link_range[l].clone()] {
                    bb.merge(&s.local_aabb.transform_by(&s.X_LS));
                }
                if shapes.link_range[l].is_empty() {
                    continue;
                }
                let c = nalgebra::Point3::from(link.inertial.p_LC);
                let d = bb.distance_to_local_point(&c, true);
                let diag = (bb.maxs - bb.mins).norm();
                if d > 0.005 && d > 0.5 * diag {
                    out.push(format!(
                        "link '{}': centre of mass ({:.4}, {:.4}, {:.4}) m is {:.4} m outside the bounding box of its collision geometry (diagonal {:.4} m)",
                        link.name, c.x, c.y, c.z, d, diag
                    ));
                }
            }
        }
        Err(e) => out.push(format!("collision geometry not checked: {e}")),
    }
    let n = hand.nq();
    if n >= 2 {
        let (lo, hi) = (hand.q_lower[0], hand.q_upper[0]);
        if hand.q_lower.iter().all(|&v| v == lo) && hand.q_upper.iter().all(|&v| v == hi) {
            out.push(format!(
                "all {n} coordinates have the same limits [{lo}, {hi}]{}: placeholder values? The search trusts them",
                if lo == 0.0 && (hi - std::f64::consts::PI).abs() < 1e-3 {
                    " (0..pi)"
                } else {
                    ""
                }
            ));
        }
    }
    out
}

/// Human-readable rendering of a report.
pub fn to_text(r: &InspectReport) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "hand '{}' from {} (palm '{}'){}",
        r.hand,
        r.urdf,
        r.palm,
        if r.planar { ", planar" } else { "" }
    );
    let _ = writeln!(s, "coordinates (M = {}):", r.joints.len());
    for (i, n) in r.joints.iter().enumerate() {
        let f = |v: Option<f64>| v.map(|x| format!("{x:.4}")).unwrap_or_else(|| "inf".into());
        let _ = writeln!(
            s,
            "  q[{i:2}] {n:<28} = {:>9.5}   [{}, {}]",
            r.q[i],
            f(r.q_lower[i]),
            f(r.q_upper[i])
        );
    }
    for f in &r.fingers {
        let _ =
            writeln!(
            s,
            "finger '{}' (tip link '{}', q {:?}): tip at ({:.6}, {:.6}, {:.6}) m in the palm frame",
            f.name, f.tip_link, f.q_indices, f.tip_position[0], f.tip_position[1], f.tip_position[2]
        );
    }
    let _ = writeln!(s, "gravity (palm frame) = {:?} m/s^2", r.gravity);
    let _ = writeln!(
        s,
        "g_r = {:?}",
        r.gravity_torque
            .iter()
            .map(|v| format!("{v:.6e}"))
            .collect::<Vec<_>>()
    );
    let _ = writeln!(s, "M_r =");
    for row in &r.mass_matrix {
        let _ = writeln!(
            s,
            "  {}",
            row.iter()
                .map(|v| format!("{v:>12.4e}"))
                .collect::<Vec<_>>()
                .join(" ")
        );
    }
    s
}

/// Parse `x,y,z`.
pub fn parse_vec3(text: &str) -> Result<Vec3> {
    let v: Vec<f64> = text
        .split(',')
        .map(|t| {
            t.trim()
                .parse::<f64>()
                .with_context(|| format!("'{t}' is not a number"))
        })
        .collect::<Result<_>>()?;
    anyhow::ensure!(
        v.len() == 3 && v.iter().all(|x| x.is_finite()),
        "expected three finite numbers x,y,z, got '{text}'"
    );
    Ok(Vec3::new(v[0], v[1], v[2]))
}
