//! From a validated [`Task`] to the inputs of the search: the hand, the
//! object, the contact candidates, base poses, the pose set S_B, and the RAS
//! and REFS vertices at every pose.

use crate::planar_gen::{PlanarProblem, Pose2};
use geometry::planar::{PlanarRules, V2};
use geometry::{planar_perimeter, PlanarOutline};
use model::Hand;
use std::path::PathBuf;
use task::{BaseSpec, PoseSetSpec, RasSpec, RefsVertex, Task, TaskError, TaskMode};

/// Error while setting a task up (loading its files).
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    /// The task file itself.
    #[error(transparent)]
    Task(#[from] TaskError),
    /// The hand.
    #[error(transparent)]
    Model(#[from] model::ModelError),
    /// The object.
    #[error(transparent)]
    Geometry(#[from] geometry::GeometryError),
    /// An input file cannot be read for hashing.
    #[error(transparent)]
    Hash(#[from] task::fingerprint::HashError),
    /// The run cannot fit in memory (see [`crate::plan::Plan::too_big`]).
    #[error("{path}: {message}")]
    TooBig {
        /// The task file.
        path: PathBuf,
        /// The estimate and the keys that make it big.
        message: String,
    },
    /// The hand does not fit the planar generator.
    #[error("{path}: {message}")]
    Unsupported {
        /// The task file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

/// Object mass properties in the object frame (planar: in-plane).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanarMass {
    /// Mass (kg).
    pub mass: f64,
    /// Centre of mass in the object frame (m).
    pub com: V2,
    /// Moment of inertia about the centre of mass (kg m^2).
    pub izz: f64,
}

/// A planar task ready to search.
#[derive(Debug, Clone)]
pub struct PlanarSetup {
    /// The task.
    pub task: Task,
    /// The hand.
    pub hand: Hand,
    /// The generator's problem (outline, points, bases, poses, rules).
    pub problem: PlanarProblem,
    /// Object mass properties.
    pub mass: PlanarMass,
    /// RAS vertices per pose (D = 3 each).
    pub ras: Vec<Vec<[f64; 3]>>,
    /// REFS vertices (same at every pose).
    pub refs: Vec<RefsVertex>,
    /// Friction coefficient.
    pub mu: f64,
}

/// Every file a run of `task` reads, hashed, the task file first: the task,
/// the files it names (`hand.urdf`, `hand.description` or the description
/// found beside the URDF, `object.mesh` / `object.urdf`), the hand's
/// collision meshes (`hand.mesh`, each once) and an object URDF's meshes
/// (`object.urdf.mesh`). Roles are those dotted names; `given` is the value
/// as written (task key, URDF URI, or the task path as given). What
/// [`task::fingerprint()`] hashes.
pub fn input_files(task: &Task, hand: &Hand) -> Result<Vec<task::InputFile>, SetupError> {
    use task::InputFile;
    let mut out = vec![InputFile::read(
        "task",
        &task.path.display().to_string(),
        &task.path,
    )?];
    let push = |out: &mut Vec<InputFile>, f: InputFile| {
        if !out.iter().any(|o| o.path == f.path) {
            out.push(f);
        }
    };
    for g in &task.paths {
        push(&mut out, InputFile::read(&g.key, &g.given, &g.resolved)?);
        if g.key == "hand.urdf" && task.file.hand.description.is_none() {
            let side = g.resolved.with_extension("toml");
            if side.is_file() {
                let given = std::path::Path::new(&g.given).with_extension("toml");
                push(
                    &mut out,
                    InputFile::read("hand.description", &given.display().to_string(), &side)?,
                );
            }
        }
        if g.key == "object.urdf" {
            for (uri, file) in geometry::object_urdf_files(&g.resolved)? {
                push(&mut out, InputFile::read("object.urdf.mesh", &uri, &file)?);
            }
        }
    }
    for l in &hand.links {
        for c in &l.collisions {
            if let model::GeometryDesc::Mesh { path, uri, .. } = &c.geometry {
                push(&mut out, InputFile::read("hand.mesh", uri, path)?);
            }
        }
    }
    Ok(out)
}

impl PlanarSetup {
    /// Everything worth warning about, once each: the hand loader's
    /// warnings and the task's REFS checks ([`Task::refs_warnings`]).
    pub fn warnings(&self) -> Vec<String> {
        let mut w = self.hand.warnings.clone();
        w.extend(self.task.refs_warnings());
        w
    }
}

/// Load the hand of a task's `[hand]` (description, package path).
pub fn load_task_hand(h: &task::HandSpec) -> Result<Hand, SetupError> {
    let description = match &h.description {
        Some(p) => Some(model::HandDesc::from_file(p)?),
        None => None,
    };
    let opts = model::LoadOptions {
        description,
        packages: model::PackagePaths::from_env().with_dirs(&h.package_path),
        no_auto_description: false,
    };
    Ok(model::load_hand(&h.urdf, &opts)?)
}

/// Load and prepare a planar task.
pub fn planar_setup(task: &Task) -> Result<PlanarSetup, SetupError> {
    let f = &task.file;
    let unsupported = |m: String| SetupError::Unsupported {
        path: task.path.clone(),
        message: m,
    };
    if f.mode != TaskMode::Planar {
        return Err(unsupported("not a planar task".into()));
    }
    let hand = load_task_hand(&f.hand)?;
    if !hand.is_planar() {
        return Err(unsupported(format!(
            "hand {} is not planar (moving joint axes must be parallel to the palm z axis)",
            f.hand.urdf.display()
        )));
    }
    crate::plan::Plan::new(task, &hand, f.search.threads).check_memory()?;
    let ol = f
        .object
        .outline
        .as_ref()
        .expect("validated: planar task has an outline");
    let outline = PlanarOutline::new(&task.name, ol.iter().map(|v| V2::new(v[0], v[1])).collect())
        .map_err(|e| {
            // Name the task file and the key, not the task's name.
            let what = match &e {
                geometry::GeometryError::BadOutline { message, .. } => message.clone(),
                other => other.to_string(),
            };
            SetupError::Task(TaskError::Key {
                path: task.path.clone(),
                key: "object.outline".into(),
                what,
            })
        })?;
    let mass = task.object_mass;
    let com = match &f.object.com {
        Some(c) => V2::new(c[0], c[1]),
        None => outline.centroid(),
    };
    let izz = match f.object.inertia_zz {
        Some(i) => i,
        None => {
            // Uniform density about the centroid, moved to the given COM.
            let c = outline.centroid();
            outline.uniform_izz(mass) + mass * (com - c).norm_squared()
        }
    };
    let points = planar_perimeter(
        &outline,
        f.contacts.count,
        f.contacts.start_offset,
        f.contacts.spacing,
    )?;
    let reference: Pose2 = match &f.object.reference {
        Some(r) => [r[0], r[1], r[2]],
        None => [0.0, 0.0, 0.0],
    };
    let bases: Vec<Pose2> = match &f.base {
        BaseSpec::Grid { x, y, theta } => {
            let xs = x.values("base.x")?;
            let ys = y.values("base.y")?;
            let mut b = Vec::with_capacity(xs.len() * ys.len());
            for &yv in &ys {
                for &xv in &xs {
                    b.push([xv, yv, *theta]);
                }
            }
            b
        }
        BaseSpec::List { poses } => poses.iter().map(|p| [p[0], p[1], p[2]]).collect(),
        // Rejected for planar tasks by the task validation.
        BaseSpec::Approach { .. } => {
            return Err(unsupported("base.kind = approach is spatial".into()))
        }
    };
    // The object frame's pose; rotations move the COM about the centre.
    let com_w = |p: &Pose2| {
        let (s, c) = p[2].sin_cos();
        V2::new(p[0] + c * com.x - s * com.y, p[1] + s * com.x + c * com.y)
    };
    let poses: Vec<Pose2> = match &f.poses {
        PoseSetSpec::Reference => vec![reference],
        PoseSetSpec::Rotations { center, angles, .. } => angles
            .iter()
            .map(|&a| {
                let (s, c) = a.sin_cos();
                let d = V2::new(reference[0] - center[0], reference[1] - center[1]);
                [
                    center[0] + c * d.x - s * d.y,
                    center[1] + s * d.x + c * d.y,
                    reference[2] + a,
                ]
            })
            .collect(),
        PoseSetSpec::Translations { x, y, .. } => {
            let xs = if x.is_empty() { vec![0.0] } else { x.clone() };
            let ys = if y.is_empty() { vec![0.0] } else { y.clone() };
            let mut v = Vec::new();
            for &dy in &ys {
                for &dx in &xs {
                    v.push([reference[0] + dx, reference[1] + dy, reference[2]]);
                }
            }
            v
        }
        PoseSetSpec::List { poses } => poses
            .iter()
            .map(|p| {
                [
                    reference[0] + p[0],
                    reference[1] + p[1],
                    reference[2] + p[2],
                ]
            })
            .collect(),
        // Rejected for planar tasks by the task validation.
        PoseSetSpec::Perturbations { .. } => {
            return Err(unsupported("poses.kind = perturbations is spatial".into()))
        }
    };
    // B_r first: reorder so the reference pose (if present) is pose 0.
    let mut poses = poses;
    if let Some(k) = poses.iter().position(|p| {
        (p[0] - reference[0]).abs() < 1e-12
            && (p[1] - reference[1]).abs() < 1e-12
            && (p[2] - reference[2]).abs() < 1e-12
    }) {
        let r = poses.remove(k);
        poses.insert(0, r);
    } else {
        return Err(SetupError::Task(TaskError::Key {
            path: task.path.clone(),
            key: "poses".into(),
            what: "the pose set must contain the reference pose B_r (offset 0)".into(),
        }));
    }
    let ras: Vec<Vec<[f64; 3]>> = poses
        .iter()
        .map(|p| match &f.ras {
            RasSpec::Vertices { vertices } => vertices.iter().map(|v| [v[0], v[1], v[2]]).collect(),
            RasSpec::AngularAboutPoint { point, alpha, .. } => {
                let o = com_w(p);
                [*alpha, -*alpha]
                    .iter()
                    .map(|&a| [-a * (o.y - point[1]), a * (o.x - point[0]), a])
                    .collect()
            }
            RasSpec::LinearBox { half } => {
                let mut v = Vec::new();
                for sx in [1.0, -1.0] {
                    for sy in [1.0, -1.0] {
                        v.push([sx * half[0], sy * half[1], 0.0]);
                    }
                }
                v.dedup();
                v
            }
        })
        .collect();
    let rules = PlanarRules {
        delta: f.link_contacts.delta.unwrap_or(0.0),
        touch_tol: f.link_contacts.tolerance.unwrap_or(1e-6),
    };
    let centre_o = outline.centroid();
    Ok(PlanarSetup {
        task: task.clone(),
        hand,
        problem: PlanarProblem {
            outline,
            points,
            centre_O: centre_o,
            bases,
            poses,
            rules,
            tips_distinct: f.contacts.tips_distinct,
        },
        mass: PlanarMass { mass, com, izz },
        ras,
        refs: task.refs.clone(),
        mu: f.contacts.mu,
    })
}
