//! From a validated spatial [`Task`] to the inputs of the spatial search:
//! the hand and its collision shapes, the object (mesh or one-link URDF),
//! contact candidates sampled on its surface, palm poses (approach sampling
//! or a list), the object pose set S_B, and the RAS/REFS vertices at every
//! pose (SPEC §2, §6).
//!
//! Frames: W world (B_r is given in it), P palm, O object. Units SI.

use crate::candidate::ObjectInertia;
use crate::setup::{load_task_hand, SetupError};
use geometry::{
    load_object_mesh, load_object_urdf, spatial_samples, CheckTolerances, HandShapes, MassSpec,
    ObjectModel, SampleOptions, SurfaceCandidate, UrdfObjectOptions,
};
use model::math::{iso_from_xyz_rpy, Iso3, Mat3, Rot3, Vec3};
use model::Hand;
use serde::Serialize;
use task::{
    BaseSpec, Directions, GenerationSpec, PoseSetSpec, RasSpec, RefsVertex, Task, TaskError,
    TaskMode,
};

/// How a palm pose was made (for the table and the report).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct BaseInfo {
    /// Approach direction in W (unit; the hand moves along it toward the
    /// object), `None` for listed poses.
    pub direction: Option<[f64; 3]>,
    /// Stand-off from the centre of mass (m), for approach poses.
    pub standoff: Option<f64>,
    /// Roll about the approach direction (rad), for approach poses.
    pub roll: Option<f64>,
}

/// A spatial task ready to search.
#[derive(Debug, Clone)]
pub struct SpatialSetup {
    /// The task (object mass filled in from the object file if needed).
    pub task: Task,
    /// The hand.
    pub hand: Hand,
    /// Its collision shapes.
    pub shapes: HandShapes,
    /// The object.
    pub object: ObjectModel,
    /// Contact candidates, object frame, OUTWARD normals.
    pub points: Vec<SurfaceCandidate>,
    /// Candidate palm poses X_WP.
    pub bases: Vec<Iso3>,
    /// How each palm pose was made.
    pub base_info: Vec<BaseInfo>,
    /// Object poses X_WO of S_B, B_r first.
    pub poses: Vec<Iso3>,
    /// RAS vertices per pose (6 values: linear m/s^2 of the COM, angular rad/s^2; W).
    pub ras: Vec<Vec<[f64; 6]>>,
    /// REFS vertices (same at every pose).
    pub refs: Vec<RefsVertex>,
    /// Friction coefficient.
    pub mu: f64,
    /// Object inertial data for M_B.
    pub inertia: ObjectInertia,
    /// Interference / link-contact tolerances.
    pub tol: CheckTolerances,
    /// Generator knobs.
    pub gen: GenerationSpec,
}

/// A length is suspicious when it exceeds this many times the scale it is
/// compared with (hand reach, object size): likely millimetres given as metres.
pub const UNIT_FACTOR: f64 = 100.0;

impl SpatialSetup {
    /// The hand's reach (m): the largest distance from the palm origin to a
    /// point a finger can touch, bounded by the distance to the finger's
    /// first moving joint plus the lengths of its links (at mid-range).
    pub fn hand_reach(&self) -> f64 {
        let hand = &self.hand;
        let mut d = model::HandData::new(hand);
        model::forward_kinematics(hand, &mut d, &hand.q_mid());
        (0..hand.fingers.len())
            .map(|f| {
                let (j0, r) = crate::spatial_gen::reach(hand, f);
                d.p_PJ[j0].norm() + r
            })
            .fold(0.0, f64::max)
    }

    /// Everything worth warning about, once each: the hand and object
    /// loaders' warnings, the task's REFS checks ([`Task::refs_warnings`]),
    /// and lengths that cannot be metres for this hand and object (more
    /// than [`UNIT_FACTOR`] times the hand's reach or the object's size),
    /// each naming its key.
    pub fn warnings(&self) -> Vec<String> {
        let mut w = self.hand.warnings.clone();
        w.extend(self.object.warnings.iter().cloned());
        w.extend(self.task.refs_warnings());
        let reach = self.hand_reach();
        let size = (self.object.aabb.maxs - self.object.aabb.mins).norm();
        let scale = reach + size;
        let path = self.task.path.display();
        let mut big = |key: &str, v: f64, what: &str, against: f64| {
            if v > UNIT_FACTOR * against {
                w.push(format!(
                    "{path}: `{key}` = {v} m is more than {UNIT_FACTOR:.0} x {what} ({against:.4} m): is it in millimetres? task lengths are metres"
                ));
            }
        };
        match &self.task.file.base {
            task::BaseSpec::Approach {
                standoff, center, ..
            } => {
                for (i, s) in standoff.iter().enumerate() {
                    big(
                        &format!("base.standoff[{i}]"),
                        *s,
                        "the hand's reach plus the object's size",
                        scale,
                    );
                }
                if let Some(c) = center {
                    big(
                        "base.center",
                        Vec3::from(*c).norm(),
                        "the hand's reach",
                        reach,
                    );
                }
            }
            task::BaseSpec::List { poses } => {
                let o = self.poses[0].translation.vector;
                for (i, p) in poses.iter().enumerate() {
                    if p.len() >= 3 {
                        big(
                            &format!("base.poses[{i}]"),
                            (Vec3::new(p[0], p[1], p[2]) - o).norm(),
                            "the hand's reach plus the object's size (distance to the object)",
                            scale,
                        );
                    }
                }
            }
            task::BaseSpec::Grid { .. } => {}
        }
        if let task::PoseSetSpec::Perturbations { translation, .. } = &self.task.file.poses {
            big("poses.translation", *translation, "the object's size", size);
        }
        if let Some(t) = self.task.file.link_contacts.tolerance {
            big("link_contacts.tolerance", t, "the object's size", size);
        }
        w
    }
}

fn key_err(task: &Task, key: &str, what: String) -> SetupError {
    SetupError::Task(TaskError::Key {
        path: task.path.clone(),
        key: key.into(),
        what,
    })
}

/// `n` unit directions spread evenly on the sphere (Fibonacci lattice),
/// deterministic: `z_i = 1 - (2 i + 1) / n`, azimuth `i` times the golden angle.
pub fn fibonacci_directions(n: usize) -> Vec<Vec3> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|i| {
            let z = 1.0 - (2.0 * i as f64 + 1.0) / n as f64;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let (s, c) = (golden * i as f64).sin_cos();
            Vec3::new(r * c, r * s, z)
        })
        .collect()
}

/// Rotation taking palm axis `a_p` onto `u` (both unit), then rolled by
/// `roll` (rad) about `u`. Roll 0 is fixed deterministically: a palm
/// vector perpendicular to `a_p` is sent to the projection of W's z axis
/// (or x when `u` is nearly vertical) on the plane normal to `u`.
pub fn approach_rotation(a_p: &Vec3, u: &Vec3, roll: f64) -> Rot3 {
    let perp = |v: &Vec3| {
        let t = if v.x.abs() < 0.9 {
            Vec3::x()
        } else {
            Vec3::y()
        };
        (t - v * t.dot(v)).normalize()
    };
    let b_p = perp(a_p);
    let w = if u.z.abs() < 0.99 {
        Vec3::z()
    } else {
        Vec3::x()
    };
    let b_w = (w - u * w.dot(u)).normalize();
    let mp = Mat3::from_columns(&[*a_p, b_p, a_p.cross(&b_p)]);
    let mw = Mat3::from_columns(&[*u, b_w, u.cross(&b_w)]);
    let r0 = Rot3::from_matrix(&(mw * mp.transpose()));
    Rot3::from_axis_angle(&nalgebra::Unit::new_normalize(*u), roll) * r0
}

/// Rotation about axis `axis` (W) by `angle` through point `c` (W), applied to `x`.
fn rotate_about(x: &Iso3, axis: &Vec3, angle: f64, c: &Vec3) -> Iso3 {
    let r = Rot3::from_axis_angle(&nalgebra::Unit::new_normalize(*axis), angle);
    let t = nalgebra::Translation3::from(c - r * c);
    Iso3::from_parts(t, r) * x
}

/// Load and prepare a spatial task.
pub fn spatial_setup(task: &Task) -> Result<SpatialSetup, SetupError> {
    let mut task = task.clone();
    let unsupported = |m: String| SetupError::Unsupported {
        path: task.path.clone(),
        message: m,
    };
    if task.file.mode != TaskMode::Spatial {
        return Err(unsupported("not a spatial task".into()));
    }
    let f = task.file.clone();
    // Hand.
    let hand = load_task_hand(&f.hand)?;
    if hand.fingers.is_empty() {
        return Err(unsupported(format!(
            "hand {} has no fingers",
            f.hand.urdf.display()
        )));
    }
    for name in f.generation.fingers.keys() {
        if hand.finger_index(name).is_none() {
            let names: Vec<&str> = hand.fingers.iter().map(|x| x.name.as_str()).collect();
            return Err(key_err(
                &task,
                &format!("generation.fingers.{name}"),
                format!("no finger named '{name}' (fingers: {})", names.join(", ")),
            ));
        }
    }
    for (i, fi) in hand.fingers.iter().enumerate() {
        let g = crate::spatial_gen::finger_generation(&hand, i, &f.generation);
        if g == task::ContactGeneration::Sweep && fi.tip_radius <= 0.0 {
            return Err(key_err(
                &task,
                &format!("generation.fingers.{}", fi.name),
                format!(
                    "finger '{}' uses the joint-space sweep, which needs a tip ball: give its tip_radius (> 0) in the hand description, or generation.fingers.{} = \"ik\"",
                    fi.name, fi.name
                ),
            ));
        }
    }
    crate::plan::Plan::new(&task, &hand, f.search.threads).check_memory()?;
    let shapes = HandShapes::new(&hand)?;
    // Object.
    let o = &f.object;
    let com = o.com.as_ref().map(|c| Vec3::new(c[0], c[1], c[2]));
    let inertia = o.inertia.map(|i| {
        Mat3::new(
            i[0][0], i[0][1], i[0][2], i[1][0], i[1][1], i[1][2], i[2][0], i[2][1], i[2][2],
        )
    });
    if let Some(i) = &inertia {
        let sym = (i - i.transpose()).norm() <= 1e-12 * i.norm().max(1e-300);
        let pd = sym && i.symmetric_eigenvalues().iter().all(|&e| e > 0.0);
        if !pd {
            return Err(key_err(
                &task,
                "object.inertia",
                "must be symmetric positive definite (kg m^2)".into(),
            ));
        }
    }
    let mass = if task.object_mass.is_finite() {
        Some(task.object_mass)
    } else {
        None
    };
    let spec = MassSpec {
        mass,
        density: 1000.0,
        p_OC: com,
        I_C: inertia,
    };
    let object = if let Some(m) = &o.mesh {
        if mass.is_none() {
            return Err(key_err(
                &task,
                "object.mass",
                "give the mass or weight of a mesh object".into(),
            ));
        }
        load_object_mesh(m, Vec3::repeat(o.scale.unwrap_or(1.0)), spec)?
    } else if let Some(u) = &o.urdf {
        if o.scale.is_some() {
            return Err(key_err(
                &task,
                "object.scale",
                "not used with object.urdf (the URDF gives the mesh scale)".into(),
            ));
        }
        load_object_urdf(
            u,
            &UrdfObjectOptions {
                mass: spec,
                ..Default::default()
            },
        )?
    } else {
        return Err(key_err(
            &task,
            "object.outline",
            "a spatial task needs object.mesh or object.urdf".into(),
        ));
    };
    if !task.object_mass.is_finite() {
        task.set_mass(object.mass.mass);
    }
    let c = &f.contacts;
    let points = spatial_samples(&object, c.count, c.seed, &SampleOptions::default());
    if points.is_empty() {
        return Err(key_err(
            &task,
            "contacts.count",
            "no contact candidate could be sampled on the object".into(),
        ));
    }
    if c.mu.is_nan() || c.mu <= 0.0 {
        return Err(key_err(
            &task,
            "contacts.mu",
            "must be > 0 for a spatial task".into(),
        ));
    }
    // Reference pose and centre of mass in W.
    let x_wr = match &o.reference {
        Some(r) => iso_from_xyz_rpy([r[0], r[1], r[2]], [r[3], r[4], r[5]]),
        None => Iso3::identity(),
    };
    let p_oc = object.mass.p_OC;
    let com_w = |x: &Iso3| x.transform_point(&p_oc.into()).coords;
    let com_r = com_w(&x_wr);
    // Bases.
    let (bases, base_info): (Vec<Iso3>, Vec<BaseInfo>) = match &f.base {
        BaseSpec::List { poses } => poses
            .iter()
            .map(|p| {
                (
                    iso_from_xyz_rpy([p[0], p[1], p[2]], [p[3], p[4], p[5]]),
                    BaseInfo {
                        direction: None,
                        standoff: None,
                        roll: None,
                    },
                )
            })
            .unzip(),
        BaseSpec::Approach {
            directions,
            standoff,
            rolls,
            axis,
            center,
        } => {
            let dirs: Vec<Vec3> = match directions {
                Directions::Count(n) => fibonacci_directions(*n),
                Directions::List(l) => l.iter().map(|v| Vec3::from(*v).normalize()).collect(),
            };
            let a_p = Vec3::from(axis.unwrap_or([0.0, 0.0, 1.0])).normalize();
            let c_p = Vec3::from(center.unwrap_or([0.0; 3]));
            let rolls = rolls.clone().unwrap_or_else(|| vec![0.0]);
            let mut b = Vec::new();
            let mut info = Vec::new();
            for u in &dirs {
                for &s in standoff {
                    for &r in &rolls {
                        let rot = approach_rotation(&a_p, u, r);
                        let p = com_r - u * s - rot * c_p;
                        b.push(Iso3::from_parts(nalgebra::Translation3::from(p), rot));
                        info.push(BaseInfo {
                            direction: Some([u.x, u.y, u.z]),
                            standoff: Some(s),
                            roll: Some(r),
                        });
                    }
                }
            }
            (b, info)
        }
        BaseSpec::Grid { .. } => {
            return Err(key_err(
                &task,
                "base.kind",
                "grid is planar; use approach or list".into(),
            ))
        }
    };
    // Object poses.
    let v3 = |v: &[f64]| Vec3::new(v[0], v[1], v[2]);
    let mut poses: Vec<Iso3> = match &f.poses {
        PoseSetSpec::Reference => vec![x_wr],
        PoseSetSpec::Rotations {
            center,
            angles,
            axis,
        } => {
            let ax = Vec3::from(axis.unwrap_or([0.0, 0.0, 1.0]));
            if ax.norm() < 1e-12 {
                return Err(key_err(&task, "poses.axis", "must be non-zero".into()));
            }
            angles
                .iter()
                .map(|&a| rotate_about(&x_wr, &ax, a, &v3(center)))
                .collect()
        }
        PoseSetSpec::Translations { x, y, z } => {
            let or0 = |v: &Vec<f64>| if v.is_empty() { vec![0.0] } else { v.clone() };
            let (xs, ys, zs) = (or0(x), or0(y), or0(z));
            let mut v = Vec::new();
            for &dz in &zs {
                for &dy in &ys {
                    for &dx in &xs {
                        v.push(
                            Iso3::from_parts(
                                nalgebra::Translation3::new(dx, dy, dz),
                                Rot3::identity(),
                            ) * x_wr,
                        );
                    }
                }
            }
            v
        }
        PoseSetSpec::List { poses } => poses
            .iter()
            .map(|p| {
                // Translation in W, then the rotation (rpy in W) about the COM.
                let r = Rot3::from_euler_angles(p[3], p[4], p[5]);
                let c = com_r;
                let t = nalgebra::Translation3::from(c + v3(p) - r * c);
                Iso3::from_parts(t, r) * x_wr
            })
            .collect(),
        PoseSetSpec::Perturbations {
            translation,
            rotation,
        } => {
            let mut v = vec![x_wr];
            if *translation > 0.0 {
                for k in 0..3 {
                    for s in [1.0, -1.0] {
                        let mut d = Vec3::zeros();
                        d[k] = s * translation;
                        v.push(
                            Iso3::from_parts(nalgebra::Translation3::from(d), Rot3::identity())
                                * x_wr,
                        );
                    }
                }
            }
            if *rotation > 0.0 {
                for k in 0..3 {
                    for s in [1.0, -1.0] {
                        let mut ax = Vec3::zeros();
                        ax[k] = 1.0;
                        v.push(rotate_about(&x_wr, &ax, s * rotation, &com_r));
                    }
                }
            }
            v
        }
    };
    let same = |a: &Iso3, b: &Iso3| {
        (a.translation.vector - b.translation.vector).norm() < 1e-12
            && a.rotation.angle_to(&b.rotation) < 1e-12
    };
    match poses.iter().position(|p| same(p, &x_wr)) {
        Some(k) => {
            let r = poses.remove(k);
            poses.insert(0, r);
        }
        None => {
            return Err(key_err(
                &task,
                "poses",
                "the pose set must contain the reference pose B_r (offset 0)".into(),
            ))
        }
    }
    // RAS per pose.
    let ras: Vec<Vec<[f64; 6]>> = poses
        .iter()
        .map(|x| match &f.ras {
            RasSpec::Vertices { vertices } => vertices
                .iter()
                .map(|v| [v[0], v[1], v[2], v[3], v[4], v[5]])
                .collect(),
            RasSpec::AngularAboutPoint { point, alpha, axis } => {
                let ax = Vec3::from(axis.unwrap_or([0.0, 0.0, 1.0])).normalize();
                let o = com_w(x);
                [*alpha, -*alpha]
                    .iter()
                    .map(|&a| {
                        let w = ax * a;
                        let lin = w.cross(&(o - v3(point)));
                        [lin.x, lin.y, lin.z, w.x, w.y, w.z]
                    })
                    .collect()
            }
            RasSpec::LinearBox { half } => {
                let mut v: Vec<[f64; 6]> = Vec::new();
                for sx in [1.0, -1.0] {
                    for sy in [1.0, -1.0] {
                        for sz in [1.0, -1.0] {
                            let a = [sx * half[0], sy * half[1], sz * half[2], 0.0, 0.0, 0.0];
                            if !v.contains(&a) {
                                v.push(a);
                            }
                        }
                    }
                }
                v
            }
        })
        .collect();
    if let Some(a) = match &f.ras {
        RasSpec::AngularAboutPoint { axis: Some(a), .. } => Some(a),
        _ => None,
    } {
        if Vec3::from(*a).norm() < 1e-12 {
            return Err(key_err(&task, "ras.axis", "must be non-zero".into()));
        }
    }
    let tol = CheckTolerances {
        contact: f.link_contacts.tolerance.unwrap_or(1e-3),
        ..CheckTolerances::default()
    };
    if f.link_contacts.rule != "geometric" {
        return Err(key_err(
            &task,
            "link_contacts.rule",
            "a spatial task uses the geometric rule".into(),
        ));
    }
    let inertia = ObjectInertia {
        mass: object.mass.mass,
        com_o: object.mass.p_OC,
        inertia_o: object.mass.I_C,
    };
    Ok(SpatialSetup {
        refs: task.refs.clone(),
        mu: c.mu,
        gen: f.generation.clone(),
        task,
        hand,
        shapes,
        object,
        points,
        bases,
        base_info,
        poses,
        ras,
        inertia,
        tol,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn approach_rotation_maps_axis_and_rolls() {
        let a = Vec3::new(0.0, 0.0, 1.0);
        for u in fibonacci_directions(17) {
            assert!((u.norm() - 1.0).abs() < 1e-12);
            for roll in [0.0, 0.7, -2.0] {
                let r = approach_rotation(&a, &u, roll);
                assert!((r * a - u).norm() < 1e-12);
            }
            let r0 = approach_rotation(&a, &u, 0.0);
            let r1 = approach_rotation(&a, &u, 0.5);
            assert!(((r0.inverse() * r1).angle() - 0.5).abs() < 1e-9);
        }
        // Antipodal axis and direction: still exact.
        let r = approach_rotation(&a, &Vec3::new(0.0, 0.0, -1.0), 0.0);
        assert!((r * a - Vec3::new(0.0, 0.0, -1.0)).norm() < 1e-12);
    }
}
