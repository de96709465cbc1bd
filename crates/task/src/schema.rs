//! Task files (TOML): what to grasp, with which hand, for which motion and
//! forces, and how to search. The format is documented key by key in
//! `docs/tasks.md`; [`TaskFile`] mirrors it and [`Task::from_file`]
//! validates it and resolves paths relative to the task file.

use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Error in a task file; names the file and the key.
#[derive(Debug, thiserror::Error)]
pub enum TaskError {
    /// The file cannot be read.
    #[error("{path}: cannot read: {source}")]
    Io {
        /// Task file.
        path: PathBuf,
        /// Underlying error.
        #[source]
        source: std::io::Error,
    },
    /// TOML syntax error, unknown key or wrong type (the message names the key and line).
    #[error("{path}: {message}")]
    Parse {
        /// Task file.
        path: PathBuf,
        /// Parser message.
        message: String,
    },
    /// A value out of range or inconsistent.
    #[error("{path}: key `{key}`: {what}")]
    Key {
        /// Task file.
        path: PathBuf,
        /// Dotted key, e.g. `contacts.mu`.
        key: String,
        /// What is wrong.
        what: String,
    },
}

impl TaskError {
    fn key(key: &str, what: String) -> Self {
        TaskError::Key {
            path: PathBuf::new(),
            key: key.to_string(),
            what,
        }
    }

    fn in_file(self, p: &Path) -> Self {
        match self {
            TaskError::Key { key, what, .. } => TaskError::Key {
                path: p.to_path_buf(),
                key,
                what,
            },
            e => e,
        }
    }
}

/// Planar or spatial.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TaskMode {
    /// x, y, theta_z; d = 2 force components per contact.
    Planar,
    /// 6 DoF; d = 3.
    Spatial,
}

/// `[hand]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HandSpec {
    /// Hand URDF (relative to the task file).
    pub urdf: PathBuf,
    /// Hand description TOML (default: `<urdf stem>.toml` next to the URDF).
    #[serde(default)]
    pub description: Option<PathBuf>,
    /// Extra directories searched for `package://` URIs.
    #[serde(default)]
    pub package_path: Vec<PathBuf>,
}

/// `[object]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectSpec {
    /// Planar outline: polygon vertices in the object frame (m), counter-clockwise.
    #[serde(default)]
    pub outline: Option<Vec<[f64; 2]>>,
    /// Mesh file (STL/OBJ) for spatial tasks.
    #[serde(default)]
    pub mesh: Option<PathBuf>,
    /// One-link object URDF (mesh + mass), e.g. the YCB files.
    #[serde(default)]
    pub urdf: Option<PathBuf>,
    /// Uniform scale applied to a mesh (dimensionless), default 1.
    #[serde(default)]
    pub scale: Option<f64>,
    /// Mass (kg). Give `mass` or `weight`.
    #[serde(default)]
    pub mass: Option<f64>,
    /// Weight (N): mass = weight / |gravity|.
    #[serde(default)]
    pub weight: Option<f64>,
    /// Centre of mass in the object frame (m); default from the geometry at uniform density.
    #[serde(default)]
    pub com: Option<Vec<f64>>,
    /// Planar: moment of inertia about the centre of mass (kg m^2); default uniform density.
    #[serde(default)]
    pub inertia_zz: Option<f64>,
    /// Spatial: inertia tensor about the centre of mass, object frame (kg m^2, 3x3 rows).
    #[serde(default)]
    pub inertia: Option<[[f64; 3]; 3]>,
    /// The reference pose B_r in W: planar `[x, y, theta]`, spatial `[x, y, z, roll, pitch, yaw]` (m, rad).
    #[serde(default)]
    pub reference: Option<Vec<f64>>,
}

/// An inclusive range `{ from, to, step }`.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RangeSpec {
    /// First value.
    pub from: f64,
    /// Last value (included when on the grid).
    pub to: f64,
    /// Step (> 0).
    pub step: f64,
}

impl RangeSpec {
    /// The values `from, from + step, ..., <= to` (to within 1e-9 step).
    pub fn values(&self, key: &str) -> Result<Vec<f64>, TaskError> {
        if !(self.step.is_finite() && self.step > 0.0) {
            return Err(TaskError::key(
                key,
                format!("step must be > 0 (got {})", self.step),
            ));
        }
        if !(self.from.is_finite() && self.to.is_finite()) || self.to < self.from {
            return Err(TaskError::key(
                key,
                format!("need finite from <= to (got {} .. {})", self.from, self.to),
            ));
        }
        // Saturating: a step of 1e-34 m gives usize::MAX, refused below (a
        // plain `+ 1` overflowed to 0 values in release builds).
        let n = (((self.to - self.from) / self.step + 1e-9).floor() as usize).saturating_add(1);
        if n > 1_000_000 {
            return Err(TaskError::key(key, format!("{n} values is too many")));
        }
        Ok((0..n).map(|i| self.from + i as f64 * self.step).collect())
    }
}

/// `[contacts]`: contact candidates on the object and friction.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactSpec {
    /// `"perimeter"` (planar, SPEC §5) or `"surface"` (spatial sampling).
    pub rule: String,
    /// Number of candidate points.
    pub count: usize,
    /// Perimeter rule: arc length from the first outline vertex to the first point (m).
    #[serde(default)]
    pub start_offset: f64,
    /// Perimeter rule: spacing (m); default perimeter / count.
    #[serde(default)]
    pub spacing: Option<f64>,
    /// Surface rule: seed of the deterministic sampler.
    #[serde(default)]
    pub seed: u64,
    /// Coulomb friction coefficient at every contact (>= 0).
    pub mu: f64,
    /// Two fingertips may not share a candidate point (default true).
    #[serde(default = "yes")]
    pub tips_distinct: bool,
}

fn yes() -> bool {
    true
}

/// `[link_contacts]`: how non-tip links touching the object are treated.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkContactSpec {
    /// `"r1_vertex"`: SPEC §5 (link 1 may hold an object vertex within
    /// `delta`; other links touch only at the tip). `"geometric"`: parry
    /// contact detection within `tolerance` (spatial).
    pub rule: String,
    /// R1: vertex distance and penetration allowance (m).
    #[serde(default)]
    pub delta: Option<f64>,
    /// Largest penetration still counted as touching (m); default 1e-6.
    #[serde(default)]
    pub tolerance: Option<f64>,
}

/// `[base]`: candidate hand base (palm) poses.
#[derive(Debug, Clone, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum BaseSpec {
    /// Planar grid of palm positions with a fixed palm angle.
    Grid {
        /// x values (m).
        x: RangeSpec,
        /// y values (m).
        y: RangeSpec,
        /// Palm angle (rad), default 0.
        #[serde(default)]
        theta: f64,
    },
    /// Explicit poses: planar `[x, y, theta]`, spatial `[x, y, z, roll, pitch, yaw]`.
    List {
        /// The poses.
        poses: Vec<Vec<f64>>,
    },
    /// Spatial approach poses around the object's centre of mass at B_r:
    /// for every approach direction u (the direction the hand moves toward
    /// the object), stand-off s and roll r, the palm axis `axis` is turned
    /// onto u, then rolled by r about u, and the palm point `center` is put
    /// at `com - s u`.
    Approach {
        /// Number of directions spread evenly on the sphere (Fibonacci
        /// lattice), or an explicit list of directions in W (normalised).
        directions: Directions,
        /// Stand-off distances from the centre of mass to the palm point (m, > 0).
        standoff: Vec<f64>,
        /// Roll angles about the approach direction (rad); default `[0]`.
        #[serde(default)]
        rolls: Option<Vec<f64>>,
        /// Approach axis in the palm frame (the palm's facing direction),
        /// default `[0, 0, 1]`.
        #[serde(default)]
        axis: Option<[f64; 3]>,
        /// Palm point placed at the stand-off (palm frame, m), default the origin.
        #[serde(default)]
        center: Option<[f64; 3]>,
    },
}

/// `base.directions` of an approach: a count or a list.
#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
pub enum Directions {
    /// Directions spread evenly on the unit sphere.
    Count(usize),
    /// Explicit directions in W (normalised when used).
    List(Vec<[f64; 3]>),
}

/// `[poses]`: the object pose set S_B, relative to B_r.
#[derive(Debug, Clone, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum PoseSetSpec {
    /// Only B_r.
    Reference,
    /// Rotations of the object about a point fixed in W (planar: about z).
    Rotations {
        /// Centre of rotation in W (m).
        center: Vec<f64>,
        /// Angles (rad); include 0 for B_r itself.
        angles: Vec<f64>,
        /// Spatial: rotation axis in W (default z).
        #[serde(default)]
        axis: Option<[f64; 3]>,
    },
    /// Translations of the object: every combination of the listed offsets (m, in W).
    Translations {
        /// Offsets along x.
        #[serde(default)]
        x: Vec<f64>,
        /// Offsets along y.
        #[serde(default)]
        y: Vec<f64>,
        /// Offsets along z (spatial).
        #[serde(default)]
        z: Vec<f64>,
    },
    /// Explicit poses (planar `[dx, dy, dtheta]` about the COM; spatial
    /// `[dx, dy, dz, roll, pitch, yaw]`), each composed with B_r.
    List {
        /// The poses.
        poses: Vec<Vec<f64>>,
    },
    /// Spatial: B_r, B_r translated by `+-translation` along each W axis,
    /// and B_r rotated by `+-rotation` about each W axis through the centre
    /// of mass (up to 13 poses; a zero amplitude adds none).
    Perturbations {
        /// Translation amplitude (m, >= 0).
        #[serde(default)]
        translation: f64,
        /// Rotation amplitude (rad, >= 0).
        #[serde(default)]
        rotation: f64,
    },
}

/// `[ras]`: the required acceleration set A_R.
#[derive(Debug, Clone, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum RasSpec {
    /// Explicit vertices r_dd (D values each: planar `[ax, ay, alpha_z]`,
    /// spatial `[ax, ay, az, alpha_x, alpha_y, alpha_z]`; m/s^2, rad/s^2), in W.
    Vertices {
        /// The vertices.
        vertices: Vec<Vec<f64>>,
    },
    /// Angular accelerations +-`alpha` about an axis through `point` (fixed
    /// in W), re-expressed at every pose: r_dd = (alpha x (o - point), alpha)
    /// for the centre of mass o at that pose.
    AngularAboutPoint {
        /// Point in W (m).
        point: Vec<f64>,
        /// Magnitude (rad/s^2); the vertices are +alpha and -alpha.
        alpha: f64,
        /// Spatial: axis in W (default z).
        #[serde(default)]
        axis: Option<[f64; 3]>,
    },
    /// The vertices of a box of linear accelerations `+-half` (m/s^2) with no
    /// angular acceleration.
    LinearBox {
        /// Half widths per axis (planar 2, spatial 3 values).
        half: Vec<f64>,
    },
}

/// One part of the REFS.
#[derive(Debug, Clone, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum WrenchSetSpec {
    /// Explicit vertices (D values each, N and N m, in W).
    Vertices {
        /// The vertices.
        vertices: Vec<Vec<f64>>,
    },
    /// Planar forces `radius (cos a, sin a)` for `count` angles evenly from
    /// `from` to `to` (rad), no moment (the paper's half circle).
    Arc {
        /// Radius (N). In `refs.gravitational` it defaults to the object's
        /// weight, mass x |gravity|.
        #[serde(default)]
        radius: Option<f64>,
        /// First angle (rad).
        from: f64,
        /// Last angle (rad).
        to: f64,
        /// Number of vertices (>= 2).
        count: usize,
    },
    /// Spatial forces of magnitude `magnitude` within `half_angle` of
    /// `axis`: the axis force itself plus `count` forces evenly around the
    /// cone's rim, no moment. As W_g: gravity from any direction within the
    /// cone (`axis` = the direction of the supporting force, `[0, 0, 1]` for
    /// gravity straight down). The polytope is the hull of these vertices
    /// (inscribed in the spherical cap).
    Cone {
        /// Force magnitude (N, >= 0). In `refs.gravitational` it defaults
        /// to the object's weight, mass x |gravity| (the mass from
        /// `object.mass` / `object.weight` or the object URDF).
        #[serde(default)]
        magnitude: Option<f64>,
        /// Cone axis in W (normalised), default `[0, 0, 1]`.
        #[serde(default)]
        axis: Option<[f64; 3]>,
        /// Half angle (rad, in [0, pi/2]).
        half_angle: f64,
        /// Number of rim vertices (>= 3; ignored when `half_angle` is 0).
        count: usize,
    },
}

/// `[refs]`: the required equilibrium-force set W_R = W_g + W_o (SPEC §2).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RefsSpec {
    /// W_g: each vertex w_g also sets the gravity on the fingers, g = -w_g / m.
    #[serde(default)]
    pub gravitational: Option<WrenchSetSpec>,
    /// W_o: other required forces.
    #[serde(default)]
    pub other: Option<WrenchSetSpec>,
}

/// Branch and bound or exhaustive.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// The paper's branch and bound with early exit.
    BranchAndBound,
    /// Every candidate's Subproblem 1 (with early exit against the K-th best).
    Exhaustive,
}

/// `[search]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SearchSpec {
    /// Method, default branch_and_bound.
    #[serde(default = "default_method")]
    pub method: Method,
    /// Size of the grasp table (>= 1), default 1.
    #[serde(default = "one")]
    pub top_k: usize,
    /// Worker threads (0 = all cores), default 0.
    #[serde(default)]
    pub threads: usize,
    /// Subproblem 2 solver, `"reduced"` (default) or `"clarabel"`.
    #[serde(default)]
    pub solver: SolverKind,
    /// What a table row is: `"contacts"` (default, one row per distinct
    /// grasp) or `"candidates"` (one row per candidate, IK branches apart).
    #[serde(default)]
    pub distinct: Distinct,
    /// What rho measures: `"torque"` (default, the paper's worst-case peak
    /// joint torque, N m) or `"effort_ratio"` (max_i |tau_i| / effort_i,
    /// dimensionless; every finger coordinate needs a URDF effort > 0).
    #[serde(default)]
    pub objective: Objective,
    /// Grasps needing more than a joint's URDF `effort` at some pose and
    /// vertex pair (under the best force distribution) are infeasible for
    /// the hand (default true; joints with effort 0 have no limit).
    #[serde(default = "yes")]
    pub effort_limits: bool,
}

/// `search.objective`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Objective {
    /// The paper's worst-case peak joint torque (N m).
    #[default]
    Torque,
    /// The worst-case peak of |tau_i| / effort_i (dimensionless).
    EffortRatio,
}

/// `search.distinct`: what makes two table rows different grasps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Distinct {
    /// Candidates with the same palm pose and the same contacts (object
    /// points and links) are one grasp, shown by its best candidate.
    #[default]
    Contacts,
    /// Every candidate is its own row (IK branches and redundancy apart).
    Candidates,
}

fn default_method() -> Method {
    Method::BranchAndBound
}
fn one() -> usize {
    1
}

impl Default for SearchSpec {
    fn default() -> Self {
        Self {
            method: Method::BranchAndBound,
            top_k: 1,
            threads: 0,
            solver: SolverKind::default(),
            distinct: Distinct::default(),
            objective: Objective::default(),
            effort_limits: true,
        }
    }
}

/// `[generation]`: knobs of the spatial candidate generator (all optional).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GenerationSpec {
    /// DLS IK seeds per finger and contact point (>= 1), default 6.
    #[serde(default = "default_seeds")]
    pub ik_seeds: usize,
    /// Two IK solutions are one when every coordinate differs by less than
    /// this (rad or m), default 0.05.
    #[serde(default = "default_distinct")]
    pub ik_distinct: f64,
    /// IK convergence tolerance on the tip position (m), default 1e-7.
    #[serde(default = "default_ik_tol")]
    pub ik_tolerance: f64,
    /// Largest angle between the finger's distal direction (last moving
    /// joint to tip point) and the inward surface normal (rad), default 1.5
    /// (the tip must not point away from the surface).
    #[serde(default = "default_approach")]
    pub approach_angle: f64,
    /// Largest drift of a link contact's object point between B_r and any
    /// pose (m), default 0.005; beyond it the contact set has changed.
    #[serde(default = "default_drift")]
    pub link_contact_drift: f64,
    /// Finger options kept per finger and base (0 = all); when more pass,
    /// evenly spaced ones are kept in their deterministic order.
    #[serde(default)]
    pub max_options_per_finger: usize,
    /// Candidates kept in total (0 = all); when more pass, evenly spaced
    /// ones are kept in their deterministic order.
    #[serde(default)]
    pub max_candidates: usize,
    /// How every finger not named in `fingers` makes its tip contact,
    /// default [`ContactGeneration::Auto`].
    #[serde(default)]
    pub mode: ContactGeneration,
    /// Per-finger override of `mode`, by finger name.
    #[serde(default)]
    pub fingers: std::collections::BTreeMap<String, ContactGeneration>,
    /// Joint-space sweep: values per gridded coordinate (every finger
    /// coordinate but the swept one), in 1..=64, default 7.
    #[serde(default = "default_sweep_steps")]
    pub sweep_steps: usize,
    /// Joint-space sweep: samples of the swept coordinate over its range
    /// (between which touching is found by bisection), in 2..=10000, default 48.
    #[serde(default = "default_sweep_samples")]
    pub sweep_samples: usize,
}

/// How a finger's tip contact is generated (`generation.mode`,
/// `generation.fingers`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ContactGeneration {
    /// Tip ball centre on `p + r n` of each sampled contact point by IK
    /// (fingers that reach arbitrary points: dexterous fingers).
    Ik,
    /// Joint-space sweep: the finger's coordinates on a grid, the swept
    /// one scanned over its range and refined by bisection to where the tip
    /// ball touches the object; the contact point comes from the geometry.
    Sweep,
    /// `sweep` for a finger whose tip position has fewer than 3
    /// independent directions of motion (planar chains, 2-joint fingers),
    /// `ik` otherwise.
    #[default]
    Auto,
}

fn default_sweep_steps() -> usize {
    7
}
fn default_sweep_samples() -> usize {
    48
}

fn default_seeds() -> usize {
    6
}
fn default_distinct() -> f64 {
    0.05
}
fn default_ik_tol() -> f64 {
    1e-7
}
fn default_approach() -> f64 {
    1.5
}
fn default_drift() -> f64 {
    0.005
}

impl Default for GenerationSpec {
    fn default() -> Self {
        Self {
            ik_seeds: default_seeds(),
            ik_distinct: default_distinct(),
            ik_tolerance: default_ik_tol(),
            approach_angle: default_approach(),
            link_contact_drift: default_drift(),
            max_options_per_finger: 0,
            max_candidates: 0,
            mode: ContactGeneration::default(),
            fingers: Default::default(),
            sweep_steps: default_sweep_steps(),
            sweep_samples: default_sweep_samples(),
        }
    }
}

/// `[limits]`: how large a run may be.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LimitsSpec {
    /// Run even when the plan estimates a large run (long or memory-hungry,
    /// see `graspsynth check --plan`); default false, the run is refused
    /// with the estimate. Sets that cannot fit in memory are refused anyway.
    #[serde(default)]
    pub accept_large: bool,
}

/// A task file as written (see `docs/tasks.md`).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskFile {
    /// Task name (default: file stem).
    #[serde(default)]
    pub name: Option<String>,
    /// `"planar"` or `"spatial"`.
    pub mode: TaskMode,
    /// Gravity in W when there is no gravitational REFS part (m/s^2),
    /// default `[0, 0, -9.81]` (planar: the first two are used).
    #[serde(default)]
    pub gravity: Option<[f64; 3]>,
    /// The hand.
    pub hand: HandSpec,
    /// The object.
    pub object: ObjectSpec,
    /// Contact candidates and friction.
    pub contacts: ContactSpec,
    /// Link contacts.
    pub link_contacts: LinkContactSpec,
    /// Base poses.
    pub base: BaseSpec,
    /// Object pose set.
    pub poses: PoseSetSpec,
    /// Required accelerations.
    pub ras: RasSpec,
    /// Required equilibrium forces.
    pub refs: RefsSpec,
    /// Search settings.
    #[serde(default)]
    pub search: SearchSpec,
    /// Spatial candidate generation knobs.
    #[serde(default)]
    pub generation: GenerationSpec,
    /// Size limits.
    #[serde(default)]
    pub limits: LimitsSpec,
}

/// A REFS vertex: the required wrench and the gravity the fingers feel.
#[derive(Debug, Clone, PartialEq)]
pub struct RefsVertex {
    /// w_d (D values, N / N m, in W).
    pub w_d: Vec<f64>,
    /// Gravity vector acting on the fingers (m/s^2, in W).
    pub gravity: [f64; 3],
}

/// A validated task with paths resolved.
#[derive(Debug, Clone)]
pub struct Task {
    /// Task name.
    pub name: String,
    /// The file it was read from.
    pub path: PathBuf,
    /// The parsed file (paths made absolute / relative to the cwd).
    pub file: TaskFile,
    /// Object mass (kg).
    pub object_mass: f64,
    /// REFS vertices (all sums w_g,i + w_o,j).
    pub refs: Vec<RefsVertex>,
    /// Every file path the task names (`hand.urdf`, `hand.description`,
    /// `object.mesh`, `object.urdf`): the key, the value as written and the
    /// path it resolves to (relative to the task file's directory).
    pub paths: Vec<GivenPath>,
}

/// A file path named in a task.
#[derive(Debug, Clone, PartialEq)]
pub struct GivenPath {
    /// Dotted key, e.g. `hand.urdf`.
    pub key: String,
    /// The value as written in the task.
    pub given: String,
    /// Resolved against the task file's directory (absolute if the task
    /// path is).
    pub resolved: PathBuf,
}

fn check_len(key: &str, v: &[f64], n: usize) -> Result<(), TaskError> {
    if v.len() != n {
        return Err(TaskError::key(
            key,
            format!("expected {n} numbers, got {}", v.len()),
        ));
    }
    if v.iter().any(|x| !x.is_finite()) {
        return Err(TaskError::key(key, "values must be finite".to_string()));
    }
    Ok(())
}

/// `v`, the value of key `key`, is finite and > 0.
fn check_positive(key: &str, v: f64) -> Result<(), TaskError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(TaskError::key(key, format!("must be > 0 (got {v})")))
    }
}

/// The list of key `key` has a row (else the error `empty`), and each row
/// `key[i]` has `n` finite numbers.
fn check_rows(key: &str, rows: &[Vec<f64>], n: usize, empty: &str) -> Result<(), TaskError> {
    if rows.is_empty() {
        return Err(TaskError::key(key, empty.into()));
    }
    for (i, r) in rows.iter().enumerate() {
        check_len(&format!("{key}[{i}]"), r, n)?;
    }
    Ok(())
}

impl Task {
    /// Read and validate a task file.
    pub fn from_file(path: &Path) -> Result<Task, TaskError> {
        let text = std::fs::read_to_string(path).map_err(|source| TaskError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml_str(&text, path)
    }

    /// Parse and validate task text; `path` locates relative files and names errors.
    pub fn from_toml_str(text: &str, path: &Path) -> Result<Task, TaskError> {
        let mut file: TaskFile = toml::from_str(text).map_err(|e| TaskError::Parse {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        let wrap = |e: TaskError| e.in_file(path);
        // The error of key `key` of this file: `what` is wrong with it.
        let bad = |key: &str, what: &str| wrap(TaskError::key(key, what.into()));
        let dir = path.parent().unwrap_or(Path::new("."));
        let rel = |p: &Path| {
            if p.is_absolute() {
                p.to_path_buf()
            } else {
                dir.join(p)
            }
        };
        let mut paths = Vec::new();
        let mut note = |key: &str, p: &Path| {
            paths.push(GivenPath {
                key: key.into(),
                given: p.display().to_string(),
                resolved: rel(p),
            })
        };
        note("hand.urdf", &file.hand.urdf);
        if let Some(p) = &file.hand.description {
            note("hand.description", p);
        }
        if let Some(p) = &file.object.mesh {
            note("object.mesh", p);
        }
        if let Some(p) = &file.object.urdf {
            note("object.urdf", p);
        }
        file.hand.urdf = rel(&file.hand.urdf);
        file.hand.description = file.hand.description.as_deref().map(rel);
        file.hand.package_path = file.hand.package_path.iter().map(|p| rel(p)).collect();
        file.object.mesh = file.object.mesh.as_deref().map(rel);
        file.object.urdf = file.object.urdf.as_deref().map(rel);
        let d = match file.mode {
            TaskMode::Planar => 3,
            TaskMode::Spatial => 6,
        };
        let name = file.name.clone().unwrap_or_else(|| {
            path.file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default()
        });
        // Gravity and mass.
        let gravity = file.gravity.unwrap_or(DEFAULT_GRAVITY);
        check_len("gravity", &gravity, 3).map_err(wrap)?;
        let o = &file.object;
        let n_geo = [o.outline.is_some(), o.mesh.is_some(), o.urdf.is_some()]
            .iter()
            .filter(|b| **b)
            .count();
        if n_geo != 1 {
            return Err(bad("object", "give exactly one of outline, mesh, urdf"));
        }
        if file.mode == TaskMode::Planar && o.outline.is_none() {
            return Err(bad("object.outline", "a planar task needs an outline"));
        }
        if let Some(ol) = &o.outline {
            if ol.len() < 3 || ol.iter().flatten().any(|v| !v.is_finite()) {
                return Err(bad("object.outline", "need >= 3 finite vertices"));
            }
        }
        // Mass: from mass, weight, or (urdf) the file.
        let g_norm = match &file.refs.gravitational {
            Some(_) => None,
            None => Some((gravity[0].powi(2) + gravity[1].powi(2) + gravity[2].powi(2)).sqrt()),
        };
        let object_mass = match (o.mass, o.weight) {
            (Some(_), Some(_)) => {
                return Err(bad("object.weight", "give mass or weight, not both"))
            }
            (Some(m), None) => m,
            (None, Some(w)) => {
                if !(w.is_finite() && w > 0.0) {
                    return Err(wrap(TaskError::key(
                        "object.weight",
                        format!("must be > 0 N (got {w})"),
                    )));
                }
                if let Some(g) = g_norm {
                    if !(g.is_finite() && g > 0.0) {
                        return Err(wrap(TaskError::key(
                            "gravity",
                            format!(
                                "is zero, so object.weight = {w} N gives no mass: give object.mass (kg) instead, or a non-zero gravity"
                            ),
                        )));
                    }
                }
                // The weight is measured in the gravity the task states;
                // with a gravitational REFS part, use the standard 9.81.
                w / g_norm.unwrap_or(9.81)
            }
            (None, None) if o.urdf.is_some() => f64::NAN, // filled from the URDF by the loader
            (None, None) => {
                return Err(bad(
                    "object.mass",
                    "give the object's mass (kg) or weight (N)",
                ))
            }
        };
        if !(object_mass.is_nan() || (object_mass.is_finite() && object_mass > 0.0)) {
            return Err(wrap(TaskError::key(
                if o.mass.is_none() && o.weight.is_some() {
                    "object.weight"
                } else {
                    "object.mass"
                },
                format!("must be > 0 (got {object_mass})"),
            )));
        }
        if let Some(c) = &o.com {
            check_len("object.com", c, if d == 3 { 2 } else { 3 }).map_err(wrap)?;
        }
        if let Some(i) = o.inertia_zz {
            check_positive("object.inertia_zz", i).map_err(wrap)?;
        }
        if let Some(r) = &o.reference {
            check_len("object.reference", r, d).map_err(wrap)?;
        }
        if let Some(s) = o.scale {
            check_positive("object.scale", s).map_err(wrap)?;
        }
        // Contacts.
        let c = &file.contacts;
        match (c.rule.as_str(), file.mode) {
            ("perimeter", TaskMode::Planar) | ("surface", TaskMode::Spatial) => {}
            (r, m) => {
                return Err(wrap(TaskError::key(
                    "contacts.rule",
                    format!("'{r}' is not a contact rule for a {m:?} task (planar: perimeter; spatial: surface)"),
                )))
            }
        }
        if c.count == 0 {
            return Err(bad("contacts.count", "must be >= 1"));
        }
        if !(c.mu.is_finite() && c.mu > 0.0) {
            return Err(wrap(TaskError::key(
                "contacts.mu",
                format!(
                    "must be > 0 (got {}): without friction a point contact pushes only along the normal and no grasp of this method can hold the object",
                    c.mu
                ),
            )));
        }
        if !(c.start_offset.is_finite() && c.start_offset >= 0.0) {
            return Err(bad("contacts.start_offset", "must be >= 0"));
        }
        if let Some(s) = c.spacing {
            check_positive("contacts.spacing", s).map_err(wrap)?;
        }
        let lc = &file.link_contacts;
        match lc.rule.as_str() {
            "r1_vertex" => {
                if file.mode != TaskMode::Planar {
                    return Err(bad("link_contacts.rule", "r1_vertex is a planar rule"));
                }
                match lc.delta {
                    Some(dl) if dl.is_finite() && dl >= 0.0 => {}
                    _ => return Err(bad("link_contacts.delta", "r1_vertex needs delta >= 0 (m)")),
                }
            }
            "geometric" => {}
            r => {
                return Err(wrap(TaskError::key(
                    "link_contacts.rule",
                    format!("unknown rule '{r}' (r1_vertex, geometric)"),
                )))
            }
        }
        if let Some(t) = lc.tolerance {
            if !(t.is_finite() && t >= 0.0) {
                return Err(bad("link_contacts.tolerance", "must be >= 0"));
            }
        }
        // Base.
        match &file.base {
            BaseSpec::Grid { x, y, theta } => {
                x.values("base.x").map_err(wrap)?;
                y.values("base.y").map_err(wrap)?;
                if !theta.is_finite() {
                    return Err(bad("base.theta", "must be finite"));
                }
                if file.mode != TaskMode::Planar {
                    return Err(bad("base.kind", "grid is planar; use list for spatial"));
                }
            }
            BaseSpec::List { poses } => {
                check_rows("base.poses", poses, d, "empty").map_err(wrap)?
            }
            BaseSpec::Approach {
                directions,
                standoff,
                rolls,
                axis,
                center,
            } => validate_approach(file.mode, directions, standoff, rolls, axis, center)
                .map_err(wrap)?,
        }
        // Poses.
        let pdim = if d == 3 { 2 } else { 3 };
        match &file.poses {
            PoseSetSpec::Reference => {}
            PoseSetSpec::Rotations {
                center,
                angles,
                axis,
            } => {
                check_len("poses.center", center, pdim).map_err(wrap)?;
                if angles.is_empty() || angles.iter().any(|a| !a.is_finite()) {
                    return Err(bad("poses.angles", "need >= 1 finite angle"));
                }
                if let Some(a) = axis {
                    check_len("poses.axis", a, 3).map_err(wrap)?;
                }
            }
            PoseSetSpec::Translations { x, y, z } => {
                if x.iter().chain(y).chain(z).any(|v| !v.is_finite()) {
                    return Err(bad("poses", "offsets must be finite"));
                }
                if d == 3 && !z.is_empty() {
                    return Err(bad("poses.z", "a planar task has no z"));
                }
                if x.is_empty() && y.is_empty() && z.is_empty() {
                    return Err(bad("poses", "kind = \"translations\" with every list (x, y, z) empty: give the offsets, including 0 for B_r, or use kind = \"reference\""));
                }
            }
            PoseSetSpec::List { poses } => {
                check_rows("poses.poses", poses, d, "empty").map_err(wrap)?
            }
            PoseSetSpec::Perturbations {
                translation,
                rotation,
            } => {
                if file.mode != TaskMode::Spatial {
                    return Err(bad("poses.kind", "perturbations is spatial"));
                }
                for (k, v) in [
                    ("poses.translation", translation),
                    ("poses.rotation", rotation),
                ] {
                    if !(v.is_finite() && *v >= 0.0) {
                        return Err(wrap(TaskError::key(k, format!("must be >= 0 (got {v})"))));
                    }
                }
            }
        }
        validate_generation(&file.generation).map_err(wrap)?;
        // RAS.
        match &file.ras {
            RasSpec::Vertices { vertices } => check_rows(
                "ras.vertices",
                vertices,
                d,
                "empty (use [[0,0,0]] for a static task)",
            )
            .map_err(wrap)?,
            RasSpec::AngularAboutPoint { point, alpha, axis } => {
                check_len("ras.point", point, pdim).map_err(wrap)?;
                if !(alpha.is_finite() && *alpha >= 0.0) {
                    return Err(bad("ras.alpha", "must be >= 0"));
                }
                if let Some(a) = axis {
                    check_len("ras.axis", a, 3).map_err(wrap)?;
                }
            }
            RasSpec::LinearBox { half } => {
                check_len("ras.half", half, if d == 3 { 2 } else { 3 }).map_err(wrap)?;
                if half.iter().any(|h| *h < 0.0) {
                    return Err(bad("ras.half", "must be >= 0"));
                }
            }
        }
        // Sizes: refuse sets that cannot fit in memory before building any.
        check_set_sizes(&file, d).map_err(wrap)?;
        // REFS.
        let refs = build_refs(&file, object_mass, gravity, d).map_err(wrap)?;
        let s = &file.search;
        if s.top_k == 0 {
            return Err(bad("search.top_k", "must be >= 1"));
        }
        Ok(Task {
            name,
            path: path.to_path_buf(),
            file,
            object_mass,
            refs,
            paths,
        })
    }

    /// Set the object mass when it comes from the object file (URDF), and
    /// recompute the REFS vertices (the finger gravity -w_g/m, and w_g
    /// itself where its magnitude defaults to the weight).
    pub fn set_mass(&mut self, mass: f64) {
        self.object_mass = mass;
        let gravity = self.file.gravity.unwrap_or(DEFAULT_GRAVITY);
        self.refs = build_refs(&self.file, mass, gravity, self.dof()).expect("validated");
    }

    /// The object's weight m |g| (N) with the task's `gravity` (default
    /// 9.81 m/s^2): the default magnitude of `refs.gravitational`.
    pub fn weight(&self) -> f64 {
        weight_of(
            self.object_mass,
            self.file.gravity.unwrap_or(DEFAULT_GRAVITY),
        )
    }

    /// Warnings about the REFS: a gravitational part whose force magnitude
    /// differs from the object's weight by more than
    /// [`WEIGHT_TOLERANCE`] (relative), naming the key and both values.
    pub fn refs_warnings(&self) -> Vec<String> {
        let mut out = Vec::new();
        let Some(spec) = &self.file.refs.gravitational else {
            return out;
        };
        let w = self.weight();
        if !(w.is_finite() && w > 0.0) {
            return out;
        }
        let d = self.dof();
        let Ok(wg) = wrench_vertices(spec, d, "refs.gravitational", Some(w)) else {
            return out;
        };
        let nf = if d == 3 { 2 } else { 3 };
        let (lo, hi) = wg.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), v| {
            let n = v[..nf].iter().map(|x| x * x).sum::<f64>().sqrt();
            (lo.min(n), hi.max(n))
        });
        let key = match spec {
            WrenchSetSpec::Cone { .. } => "refs.gravitational.magnitude",
            WrenchSetSpec::Arc { .. } => "refs.gravitational.radius",
            WrenchSetSpec::Vertices { .. } => "refs.gravitational.vertices",
        };
        let bad = |n: f64| (n - w).abs() > WEIGHT_TOLERANCE * w;
        if bad(lo) || bad(hi) {
            let given = if (hi - lo).abs() <= 1e-12 * hi.max(1.0) {
                format!("{hi:.6} N")
            } else {
                format!("{lo:.6} to {hi:.6} N")
            };
            out.push(format!(
                "{}: `{key}`: the gravitational force is {given}, but the object's weight is {w:.6} N (mass {:.6} kg x |g| {:.4} m/s^2; differs by more than {:.0}%): the fingers then feel a gravity of |w_g|/m instead of |g|; leave the magnitude out to use the weight",
                self.path.display(),
                self.object_mass,
                w / self.object_mass,
                100.0 * WEIGHT_TOLERANCE
            ));
        }
        out
    }

    /// D: 3 planar, 6 spatial.
    pub fn dof(&self) -> usize {
        match self.file.mode {
            TaskMode::Planar => 3,
            TaskMode::Spatial => 6,
        }
    }
}

fn validate_approach(
    mode: TaskMode,
    directions: &Directions,
    standoff: &[f64],
    rolls: &Option<Vec<f64>>,
    axis: &Option<[f64; 3]>,
    center: &Option<[f64; 3]>,
) -> Result<(), TaskError> {
    if mode != TaskMode::Spatial {
        return Err(TaskError::key(
            "base.kind",
            "approach is spatial; use grid or list for planar".into(),
        ));
    }
    match directions {
        Directions::Count(0) => {
            return Err(TaskError::key("base.directions", "must be >= 1".into()))
        }
        Directions::Count(n) if *n > 100_000 => {
            return Err(TaskError::key(
                "base.directions",
                format!("{n} directions is too many"),
            ))
        }
        Directions::Count(_) => {}
        Directions::List(l) => {
            if l.is_empty() {
                return Err(TaskError::key("base.directions", "empty list".into()));
            }
            for (i, v) in l.iter().enumerate() {
                let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
                if !(n.is_finite() && n > 1e-12) {
                    return Err(TaskError::key(
                        &format!("base.directions[{i}]"),
                        "must be a finite non-zero vector".into(),
                    ));
                }
            }
        }
    }
    if standoff.is_empty() {
        return Err(TaskError::key(
            "base.standoff",
            "need >= 1 distance (m)".into(),
        ));
    }
    for (i, s) in standoff.iter().enumerate() {
        check_positive(&format!("base.standoff[{i}]"), *s)?;
    }
    if let Some(r) = rolls {
        if r.is_empty() || r.iter().any(|v| !v.is_finite()) {
            return Err(TaskError::key(
                "base.rolls",
                "need >= 1 finite angle (rad)".into(),
            ));
        }
    }
    if let Some(a) = axis {
        let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
        if !(n.is_finite() && n > 1e-12) {
            return Err(TaskError::key(
                "base.axis",
                "must be a finite non-zero vector".into(),
            ));
        }
    }
    if let Some(c) = center {
        check_len("base.center", c, 3)?;
    }
    Ok(())
}

fn validate_generation(g: &GenerationSpec) -> Result<(), TaskError> {
    if g.ik_seeds == 0 || g.ik_seeds > 10_000 {
        return Err(TaskError::key(
            "generation.ik_seeds",
            format!("must be in 1..=10000 (got {})", g.ik_seeds),
        ));
    }
    for (k, v) in [
        ("generation.ik_distinct", g.ik_distinct),
        ("generation.ik_tolerance", g.ik_tolerance),
        ("generation.link_contact_drift", g.link_contact_drift),
    ] {
        check_positive(k, v)?;
    }
    if !(1..=64).contains(&g.sweep_steps) {
        return Err(TaskError::key(
            "generation.sweep_steps",
            format!("must be in 1..=64 (got {})", g.sweep_steps),
        ));
    }
    if !(2..=10_000).contains(&g.sweep_samples) {
        return Err(TaskError::key(
            "generation.sweep_samples",
            format!("must be in 2..=10000 (got {})", g.sweep_samples),
        ));
    }
    if !(g.approach_angle.is_finite() && (0.0..=std::f64::consts::PI).contains(&g.approach_angle)) {
        return Err(TaskError::key(
            "generation.approach_angle",
            format!("must be in [0, pi] rad (got {})", g.approach_angle),
        ));
    }
    Ok(())
}

/// Refuse a task whose sets (palm poses, object poses, contact points,
/// RAS and REFS vertices) would not fit in this machine's memory, naming
/// the keys and the estimate. Nothing is allocated before this check.
fn check_set_sizes(f: &TaskFile, d: usize) -> Result<(), TaskError> {
    use crate::size::{accept_large, human_bytes, memory_budget_bytes, TaskCounts, VERTEX_BYTES};
    let c = TaskCounts::of(f);
    let budget = memory_budget_bytes() as f64;
    // Bytes per element as stored by the setup (pose, point, vertex), with
    // the generator's per-element working data.
    let (b_palm, b_pose, b_point) = if d == 3 {
        (24.0, 24.0, 48.0)
    } else {
        (128.0, 64.0, 64.0)
    };
    let b_vertex = VERTEX_BYTES;
    let poses = c.object_poses.n as f64;
    for (count, per, what) in [
        (&c.palm_poses, b_palm, "palm poses"),
        (&c.object_poses, b_pose, "object poses"),
        (&c.contact_points, b_point, "contact points"),
        (&c.ras_vertices, b_vertex * poses, "RAS vertices"),
        (&c.refs_vertices, b_vertex, "REFS vertices"),
    ] {
        let bytes = count.n as f64 * per;
        if bytes > budget {
            return Err(TaskError::key(
                &count.keys,
                format!(
                    "{} {what} would need about {} of memory, more than this machine has ({}); make the set smaller",
                    count.n,
                    human_bytes(bytes),
                    human_bytes(budget)
                ),
            ));
        }
    }
    // Only the REFS are built at task load; a large set is refused before
    // it is built (the plan's own large-run rule comes too late).
    let refs = &c.refs_vertices;
    let bytes = refs.n as f64 * b_vertex;
    if bytes > budget / 4.0 && !(f.limits.accept_large || accept_large()) {
        return Err(TaskError::key(
            &refs.keys,
            format!(
                "{} REFS vertices would need about {} of memory, more than a quarter of this machine's {}: a large set; accept it with [limits] accept_large = true or --accept-large, or make the set smaller",
                refs.n,
                human_bytes(bytes),
                human_bytes(budget)
            ),
        ));
    }
    Ok(())
}

/// g = -w_g,force / m, in W.
/// The task's gravity when the `gravity` key is absent (m/s^2, W).
pub const DEFAULT_GRAVITY: [f64; 3] = [0.0, 0.0, -9.81];

/// Relative difference between the gravitational REFS magnitude and the
/// object's weight above which [`Task::refs_warnings`] warns (3%).
pub const WEIGHT_TOLERANCE: f64 = 0.03;

fn weight_of(mass: f64, gravity: [f64; 3]) -> f64 {
    mass * (gravity[0].powi(2) + gravity[1].powi(2) + gravity[2].powi(2)).sqrt()
}

/// The REFS vertices: every sum w_g,i + w_o,j with the finger gravity of
/// w_g,i (`-w_g/m`), or W_o alone with the task's gravity. A missing
/// gravitational magnitude is the weight m |gravity| (0 while the mass is
/// still unknown, i.e. NaN: [`Task::set_mass`] rebuilds them).
fn build_refs(
    file: &TaskFile,
    object_mass: f64,
    gravity: [f64; 3],
    d: usize,
) -> Result<Vec<RefsVertex>, TaskError> {
    let weight = if object_mass.is_nan() {
        0.0
    } else {
        weight_of(object_mass, gravity)
    };
    let wg = match &file.refs.gravitational {
        Some(s) => Some(wrench_vertices(s, d, "refs.gravitational", Some(weight))?),
        None => None,
    };
    let wo = match &file.refs.other {
        Some(s) => wrench_vertices(s, d, "refs.other", None)?,
        None => vec![vec![0.0; d]],
    };
    let mut refs = Vec::new();
    match wg {
        Some(wg) => {
            for g in &wg {
                for o in &wo {
                    let w: Vec<f64> = g.iter().zip(o).map(|(a, b)| a + b).collect();
                    refs.push(RefsVertex {
                        w_d: w,
                        gravity: gravity_of(g, object_mass, d),
                    });
                }
            }
        }
        None => {
            for o in &wo {
                refs.push(RefsVertex {
                    w_d: o.clone(),
                    gravity,
                });
            }
        }
    }
    Ok(refs)
}

fn gravity_of(w_g: &[f64], m: f64, d: usize) -> [f64; 3] {
    if d == 3 {
        [-w_g[0] / m, -w_g[1] / m, 0.0]
    } else {
        [-w_g[0] / m, -w_g[1] / m, -w_g[2] / m]
    }
}

/// The vertices of a wrench set; `default_mag` replaces a missing cone
/// magnitude / arc radius (the object's weight for `refs.gravitational`;
/// `None` elsewhere: then the value is required).
fn wrench_vertices(
    s: &WrenchSetSpec,
    d: usize,
    key: &str,
    default_mag: Option<f64>,
) -> Result<Vec<Vec<f64>>, TaskError> {
    let need = |v: &Option<f64>, name: &str| -> Result<f64, TaskError> {
        match (v, default_mag) {
            (Some(x), _) => Ok(*x),
            (None, Some(x)) => Ok(x),
            (None, None) => Err(TaskError::key(
                &format!("{key}.{name}"),
                "missing (N): only refs.gravitational defaults it to the object's weight".into(),
            )),
        }
    };
    match s {
        WrenchSetSpec::Vertices { vertices } => {
            check_rows(&format!("{key}.vertices"), vertices, d, "empty")?;
            Ok(vertices.clone())
        }
        WrenchSetSpec::Arc {
            radius,
            from,
            to,
            count,
        } => {
            if d != 3 {
                return Err(TaskError::key(
                    &format!("{key}.kind"),
                    "arc is planar".into(),
                ));
            }
            if *count < 2 {
                return Err(TaskError::key(
                    &format!("{key}.count"),
                    "must be >= 2".into(),
                ));
            }
            let radius = &need(radius, "radius")?;
            if !(radius.is_finite() && *radius >= 0.0 && from.is_finite() && to.is_finite()) {
                return Err(TaskError::key(
                    key,
                    "radius >= 0 and finite angles needed".into(),
                ));
            }
            Ok((0..*count)
                .map(|i| {
                    let a = from + (to - from) * i as f64 / (*count - 1) as f64;
                    vec![radius * a.cos(), radius * a.sin(), 0.0]
                })
                .collect())
        }
        WrenchSetSpec::Cone {
            magnitude,
            axis,
            half_angle,
            count,
        } => {
            if d != 6 {
                return Err(TaskError::key(
                    &format!("{key}.kind"),
                    "cone is spatial".into(),
                ));
            }
            let magnitude = &need(magnitude, "magnitude")?;
            if !(magnitude.is_finite() && *magnitude >= 0.0) {
                return Err(TaskError::key(
                    &format!("{key}.magnitude"),
                    format!("must be >= 0 N (got {magnitude})"),
                ));
            }
            if !(half_angle.is_finite() && (0.0..=std::f64::consts::FRAC_PI_2).contains(half_angle))
            {
                return Err(TaskError::key(
                    &format!("{key}.half_angle"),
                    format!("must be in [0, pi/2] rad (got {half_angle})"),
                ));
            }
            if *half_angle > 0.0 && *count < 3 {
                return Err(TaskError::key(
                    &format!("{key}.count"),
                    "must be >= 3".into(),
                ));
            }
            let a = axis.unwrap_or([0.0, 0.0, 1.0]);
            let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
            if !(n.is_finite() && n > 1e-12) {
                return Err(TaskError::key(
                    &format!("{key}.axis"),
                    "must be a finite non-zero vector".into(),
                ));
            }
            let u = [a[0] / n, a[1] / n, a[2] / n];
            // Two unit vectors perpendicular to u.
            let t = if u[0].abs() < 0.9 {
                [1.0, 0.0, 0.0]
            } else {
                [0.0, 1.0, 0.0]
            };
            let dot = t[0] * u[0] + t[1] * u[1] + t[2] * u[2];
            let e1 = [t[0] - dot * u[0], t[1] - dot * u[1], t[2] - dot * u[2]];
            let n1 = (e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2]).sqrt();
            let e1 = [e1[0] / n1, e1[1] / n1, e1[2] / n1];
            let e2 = [
                u[1] * e1[2] - u[2] * e1[1],
                u[2] * e1[0] - u[0] * e1[2],
                u[0] * e1[1] - u[1] * e1[0],
            ];
            let m = *magnitude;
            let mut out = vec![vec![m * u[0], m * u[1], m * u[2], 0.0, 0.0, 0.0]];
            if *half_angle > 0.0 {
                let (sh, ch) = half_angle.sin_cos();
                for i in 0..*count {
                    let b = 2.0 * std::f64::consts::PI * i as f64 / *count as f64;
                    let (sb, cb) = b.sin_cos();
                    let v: Vec<f64> = (0..3)
                        .map(|k| m * (ch * u[k] + sh * (cb * e1[k] + sb * e2[k])))
                        .collect();
                    out.push(vec![v[0], v[1], v[2], 0.0, 0.0, 0.0]);
                }
            }
            Ok(out)
        }
    }
}

/// Subproblem 2 solver choice (task `[search] solver`, `--solver`).
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, Hash, Default, serde::Deserialize, serde::Serialize,
)]
#[serde(rename_all = "snake_case")]
pub enum SolverKind {
    /// Reduced-space dual simplex (`sub2::reduced`) where it applies
    /// (linear cones, well-conditioned `J` and `G`), clarabel otherwise
    /// (default: the fastest).
    #[default]
    Reduced,
    /// Clarabel on the full program always.
    Clarabel,
}

impl SolverKind {
    /// The name used in task files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            SolverKind::Reduced => "reduced",
            SolverKind::Clarabel => "clarabel",
        }
    }
}

impl std::str::FromStr for SolverKind {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "reduced" => Ok(SolverKind::Reduced),
            "clarabel" => Ok(SolverKind::Clarabel),
            _ => Err(format!(
                "unknown solver '{s}' (expected reduced or clarabel)"
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn range_values_count_and_refuse_too_many() {
        let r = RangeSpec {
            from: -0.05,
            to: 0.05,
            step: 0.025,
        };
        assert_eq!(r.values("base.x").unwrap().len(), 5);
        // A step so small that the count does not fit in usize (fuzzer
        // finding: `+ 1` overflowed, giving 0 values in release builds).
        let tiny = RangeSpec { step: 3e-34, ..r };
        let e = tiny.values("base.x").unwrap_err().to_string();
        assert!(e.contains("base.x") && e.contains("too many"), "{e}");
    }
}
