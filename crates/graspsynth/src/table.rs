//! The grasp table files: `table.json` (format `graspsynth.table/2`, see
//! docs/table.md) and `table.csv`, written atomically.

use anyhow::{Context, Result};
use candidates::candidate::{ContactKind, PruneReason};
use candidates::setup::PlanarSetup;
use search::solve::RunOutput;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// Format tag of table.json. `/2` added the provenance (tool, absolute
/// task path, input files with SHA-256, fingerprint), `warnings`, the
/// object's mass properties, `mu`, the vertex lists, the conventions and
/// the optional per-grasp `sub2_values` to `/1`.
pub const TABLE_FORMAT: &str = "graspsynth.table/2";

/// Formats `render` and `view` read (`/1` tables name the task relative to
/// the directory `solve` ran in).
pub const TABLE_FORMATS_READ: [&str; 2] = ["graspsynth.table/1", TABLE_FORMAT];

/// The roll/pitch/yaw convention of every spatial pose in a table (and of
/// `base`/`object`/`poses` values in task files).
pub const RPY_CONVENTION: &str = "[x, y, z, roll, pitch, yaw] (m, rad): R = Rz(yaw) Ry(pitch) Rx(roll), rotations about the fixed axes x, then y, then z (the URDF convention); the pose maps the body frame into W";

/// The program that wrote a table.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, Default)]
pub struct ToolOut {
    /// `graspsynth`.
    pub name: String,
    /// Its version (Cargo package version).
    pub version: String,
}

impl ToolOut {
    /// This program.
    pub fn this() -> Self {
        Self {
            name: "graspsynth".into(),
            version: env!("CARGO_PKG_VERSION").into(),
        }
    }
}

/// The object's mass properties as the search used them.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, Default)]
pub struct ObjectOut {
    /// Object name (URDF robot name, file stem or task name).
    pub name: String,
    /// Mass (kg).
    pub mass: f64,
    /// Where the mass came from.
    pub mass_source: String,
    /// Centre of mass C in the object frame O (m): planar [x, y], spatial [x, y, z].
    pub com: Vec<f64>,
    /// Where the centre of mass came from.
    pub com_source: String,
    /// Rotational inertia about C (kg m^2): spatial the 3x3 matrix expressed
    /// in O (rows), planar `[[izz]]`.
    pub inertia: Vec<Vec<f64>>,
    /// Where the inertia came from and how pieces are combined.
    pub inertia_source: String,
    /// The convention of `inertia`.
    pub inertia_convention: String,
    /// Number of collision pieces (spatial; planar 1).
    pub pieces: usize,
}

/// The vertex sets of the search.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, Default)]
pub struct VerticesOut {
    /// `acc[I][j]`: RAS vertex r_dd at pose I (D values, m/s^2 and rad/s^2, W).
    pub acc: Vec<Vec<Vec<f64>>>,
    /// `force[I][xi]`: REFS vertex w_d at pose I (D values, N and N m, W).
    pub force: Vec<Vec<Vec<f64>>>,
    /// `finger_gravity[xi]`: the gravity acting on the fingers with force
    /// vertex xi (m/s^2, W): `-w_g / m` of its gravitational part, or the
    /// task's `gravity`.
    pub finger_gravity: Vec<[f64; 3]>,
}

/// Conventions of a table's numbers.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, Default)]
pub struct ConventionsOut {
    /// Spatial poses (`base`, `poses[].object`).
    pub rpy: String,
    /// Planar poses.
    pub planar_pose: String,
    /// Frames and units.
    pub frames: String,
}

impl ConventionsOut {
    /// The conventions of this program.
    pub fn this() -> Self {
        Self {
            rpy: RPY_CONVENTION.into(),
            planar_pose: "[x, y, theta] (m, rad): theta about z, counter-clockwise".into(),
            frames: "W world (S_B, RAS, REFS and gravity are given in it), P palm (base), O object; SI units (m, kg, s, N, N m, rad)".into(),
        }
    }
}

/// A contact in the table.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct ContactOut {
    /// Finger name.
    pub finger: String,
    /// Link name.
    pub link: String,
    /// `tip`, `vertex` or `surface`.
    pub kind: String,
    /// Contact candidate index (tip) or outline vertex index (vertex).
    pub index: Option<usize>,
    /// Contact point in W (m).
    pub p_w: [f64; 3],
    /// Unit normal into the object, W.
    pub n_w: [f64; 3],
    /// Contact point on the object, object frame (m).
    pub p_o: [f64; 3],
    /// Contact point on the link, link frame (m).
    pub p_l: [f64; 3],
}

/// The grasp at one pose.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct PoseOut {
    /// Pose index in S_B (0 = B_r).
    pub pose: usize,
    /// Object pose in W: planar [x, y, theta].
    pub object: Vec<f64>,
    /// Joint coordinates (rad / m), in the order of `joints`.
    pub q: Vec<f64>,
    /// Contacts.
    pub contacts: Vec<ContactOut>,
}

/// The binding vertex of a grasp.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct BindingOut {
    /// Pose index.
    pub pose: usize,
    /// Acceleration vertex index.
    pub acc: usize,
    /// Force vertex index.
    pub force: usize,
    /// The acceleration vertex r_dd (m/s^2, rad/s^2).
    pub r_dd: Vec<f64>,
    /// The force vertex w_d (N, N m).
    pub w_d: Vec<f64>,
}

/// One grasp of the table.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct GraspOut {
    /// Rank, 1 = best.
    pub rank: usize,
    /// Worst-case peak joint torque (N m).
    pub rho: f64,
    /// Base pose index and pose in W (planar [x, y, theta]).
    pub base_index: usize,
    /// Palm pose in W.
    pub base: Vec<f64>,
    /// Tip contact candidate per finger.
    pub tips: Vec<usize>,
    /// IK branch per finger.
    pub branches: Vec<u8>,
    /// Contacts per finger at B_r.
    pub contacts_per_finger: Vec<usize>,
    /// Some finger has more than one contact.
    pub enveloping: bool,
    /// Binding vertex.
    pub binding: BindingOut,
    /// Largest |tau_k| per joint over all poses and vertices (N m).
    pub worst_torque: Vec<f64>,
    /// Searched candidates that are this same grasp (same base and contacts,
    /// other IK branches or redundancy; `search.distinct = "contacts"`); the
    /// row shows the best of them. 1 when rows are candidates.
    #[serde(default = "one")]
    pub same_grasp: usize,
    /// The grasp at every pose.
    pub poses: Vec<PoseOut>,
    /// Spatial approach poses: how the palm pose was made.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub approach: Option<candidates::spatial_setup::BaseInfo>,
    /// `solve --detail`: the Subproblem 2 value (N m) at every vertex
    /// triple, `sub2_values[I][j][xi]` (pose, acceleration vertex, force
    /// vertex); `null` where Subproblem 2 is infeasible. Its maximum is rho.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sub2_values: Option<Vec<Vec<Vec<Option<f64>>>>>,
}

/// table.json.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct TableFile {
    /// [`TABLE_FORMAT`].
    pub format: String,
    /// The program and version that wrote the table.
    #[serde(default)]
    pub tool: ToolOut,
    /// Task file path as given on the command line (relative to the
    /// directory `solve` ran in).
    pub task: String,
    /// Absolute path of the task file (what `render` and `view` re-load).
    #[serde(default)]
    pub task_path: String,
    /// Fingerprint of the task and its input files ([`task::fingerprint()`]).
    #[serde(default)]
    pub fingerprint: String,
    /// Every file the run read, with its SHA-256 (the task first).
    #[serde(default)]
    pub inputs: Vec<task::InputFile>,
    /// Everything the run warned about (also printed on stderr).
    #[serde(default)]
    pub warnings: Vec<String>,
    /// Task name.
    pub task_name: String,
    /// `planar` or `spatial`.
    pub mode: String,
    /// Method used.
    pub method: String,
    /// K.
    pub top_k: usize,
    /// Coordinate names.
    pub joints: Vec<String>,
    /// Finger names.
    pub fingers: Vec<String>,
    /// Counts: candidates considered, kept by the geometric checks, searched.
    pub counts: BTreeMap<String, u64>,
    /// Pruned per reason (all poses).
    pub pruned: BTreeMap<String, u64>,
    /// Search counters (Subproblem 2 solves by phase, prunes).
    pub search: BTreeMap<String, u64>,
    /// Wall times per phase (s). Not deterministic.
    pub timings_s: BTreeMap<String, f64>,
    /// The grasps, best first.
    pub grasps: Vec<GraspOut>,
    /// Spatial: what each candidate-generation stage kept
    /// (`candidates::spatial_gen::SpatialGenReport`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub generation: Option<serde_json::Value>,
    /// The object's mass properties.
    #[serde(default)]
    pub object: ObjectOut,
    /// Friction coefficient of every contact.
    #[serde(default)]
    pub mu: f64,
    /// The RAS and REFS vertices per pose and the finger gravity per force vertex.
    #[serde(default)]
    pub vertices: VerticesOut,
    /// Conventions of the poses and frames.
    #[serde(default)]
    pub conventions: ConventionsOut,
    /// The bound seed of `solve --bound` and whether the table is certified
    /// exact with it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bound: Option<BoundOut>,
    /// The shard this table is of (`solve --shard`); absent otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shard: Option<ShardOut>,
    /// A merged table (`merge`): how many shards it was merged from.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub merged: Option<MergedOut>,
}

impl TableFile {
    /// The task file to re-load: the absolute path if the table has one
    /// (format 2), else the path as given.
    pub fn task_file(&self) -> std::path::PathBuf {
        if self.task_path.is_empty() {
            std::path::PathBuf::from(&self.task)
        } else {
            std::path::PathBuf::from(&self.task_path)
        }
    }
}

/// The inputs, fingerprint and absolute task path of a run, and the
/// warnings of its hand and object loaders.
pub fn set_provenance(t: &mut TableFile, task: &task::Task, hand: &model::Hand) -> Result<()> {
    let inputs = candidates::setup::input_files(task, hand)?;
    t.fingerprint = task::fingerprint(&inputs);
    t.task_path = inputs[0].path.display().to_string();
    t.inputs = inputs;
    Ok(())
}

/// The vertex lists of a run.
fn vertices_out(v: &search::sub1::TaskVertices, refs: &[task::RefsVertex]) -> VerticesOut {
    let l = |x: &Vec<Vec<nalgebra::DVector<f64>>>| {
        x.iter()
            .map(|p| p.iter().map(|a| a.iter().copied().collect()).collect())
            .collect()
    };
    VerticesOut {
        acc: l(&v.acc),
        force: l(&v.force),
        finger_gravity: refs.iter().map(|r| r.gravity).collect(),
    }
}

/// Where a task's mass came from.
fn mass_source(task: &task::Task) -> String {
    let o = &task.file.object;
    if o.mass.is_some() {
        "object.mass (task)".into()
    } else if o.weight.is_some() {
        "object.weight (task) divided by |gravity|".into()
    } else {
        "the object URDF's <inertial> mass".into()
    }
}

fn one() -> usize {
    1
}

/// The shard of a table (`solve --shard I/N`).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct ShardOut {
    /// 0-based shard index, `< count`.
    pub index: usize,
    /// Number of shards.
    pub count: usize,
    /// Candidates this shard searched (of `counts.searched`).
    pub searched: usize,
    /// Per grasp (same order): its index in the task's candidate list (the
    /// tie-break of equal rho, shared by every shard; used by `merge`).
    pub candidates: Vec<usize>,
    /// Per grasp: its grasp group among all searched candidates (distinct
    /// grasps, `search.distinct = "contacts"`; `merge` keeps the best
    /// candidate of each group), absent with `distinct = "candidates"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub groups: Option<Vec<u32>>,
}

/// How a merged table was made.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct MergedOut {
    /// Number of shards merged.
    pub shards: usize,
}

/// A bound seed (`solve --bound RHO`).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct BoundOut {
    /// The seed (N m).
    pub seed: f64,
    /// Whether the table is certified exact: nothing was eliminated while
    /// the seed was the bound, or the table is full and its K-th best rho
    /// is <= the seed. `false`: the seed was too low (fewer than K grasps
    /// at or below it); rerun without `--bound` or with a higher seed.
    pub exact: bool,
}

fn a3(v: &model::math::Vec3) -> [f64; 3] {
    [v.x, v.y, v.z]
}

/// Maps of a table: counts, pruned, search, timings.
pub type Maps = (
    BTreeMap<String, u64>,
    BTreeMap<String, u64>,
    BTreeMap<String, u64>,
    BTreeMap<String, f64>,
);

/// The `counts`, `pruned`, `search` and `timings_s` maps of a run.
pub fn run_maps(out: &RunOutput, total: f64) -> Maps {
    let mut counts = BTreeMap::new();
    counts.insert("bases".into(), out.gen.bases as u64);
    counts.insert("considered".into(), out.gen.considered);
    counts.insert("kept_geometric".into(), out.candidates.len() as u64);
    counts.insert("searched".into(), out.searched.len() as u64);
    let mut pruned = BTreeMap::new();
    for r in PruneReason::ALL {
        pruned.insert(r.name().to_string(), out.gen.total(r));
    }
    let mut search = BTreeMap::new();
    if let Some(st) = &out.search {
        for (k, v) in [
            ("sub2_first", st.sub2_first),
            ("sub2_probe", st.sub2_probe),
            ("sub2_sub1", st.sub2_sub1),
            ("sub2_total", st.sub2_total()),
            ("probe_sweeps", st.probe_sweeps),
            ("probes_skipped", st.probes_skipped),
            ("evaluated", st.evaluated),
            ("pruned_probe_infeasible", st.pruned_probe_infeasible),
            ("pruned_probe_bound", st.pruned_probe_bound),
            ("pruned_sub1_infeasible", st.pruned_sub1_infeasible),
            ("pruned_early_exit", st.pruned_early_exit),
            ("pruned_by_seed", st.pruned_by_seed),
        ] {
            search.insert(k.to_string(), v as u64);
        }
    }
    let t = &out.timings;
    let mut timings = BTreeMap::new();
    timings.insert("generate".into(), t.generate.as_secs_f64());
    timings.insert("kinematic".into(), t.kinematic.as_secs_f64());
    timings.insert("search".into(), t.search.as_secs_f64());
    timings.insert("table".into(), t.table.as_secs_f64());
    timings.insert("total".into(), total);
    (counts, pruned, search, timings)
}

/// Build the table of a planar run.
pub fn planar_table(
    s: &PlanarSetup,
    out: &RunOutput,
    method: &str,
    top_k: usize,
    total: f64,
) -> TableFile {
    let o = &s.task.file.object;
    TableFile {
        warnings: s.warnings(),
        mode: "planar".into(),
        object: ObjectOut {
            name: s.task.name.clone(),
            mass: s.mass.mass,
            mass_source: mass_source(&s.task),
            com: vec![s.mass.com.x, s.mass.com.y],
            com_source: if o.com.is_some() {
                "object.com (task)".into()
            } else {
                "the outline's area centroid".into()
            },
            inertia: vec![vec![s.mass.izz]],
            inertia_source: if o.inertia_zz.is_some() {
                "object.inertia_zz (task)".into()
            } else {
                "the outline at uniform density, about the centre of mass".into()
            },
            inertia_convention: "izz about the centre of mass, axis z of W (kg m^2)".into(),
            pieces: 1,
        },
        ..run_table(
            RunSide {
                task: &s.task,
                hand: &s.hand,
                run: out,
                method,
                top_k,
                total,
            },
            pose3,
            |_| None,
            s.mu,
            &s.refs,
        )
    }
}

/// A planar pose as 3 values `[x, y, theta]` (m, rad; theta about z).
fn pose3(x: &model::math::Iso3) -> Vec<f64> {
    let (_, _, yaw) = x.rotation.euler_angles();
    vec![x.translation.x, x.translation.y, yaw]
}

/// What a table takes from its run, in either mode: the task and hand, the
/// run's output, the method's name, the table size and the run's wall time
/// (s).
struct RunSide<'a> {
    /// The task.
    task: &'a task::Task,
    /// The hand.
    hand: &'a model::Hand,
    /// The run's candidates, table and counters.
    run: &'a RunOutput,
    /// The method's name.
    method: &'a str,
    /// K.
    top_k: usize,
    /// Wall time of the run (s).
    total: f64,
}

/// The table of a run with what both modes fill alike: the counts, the
/// grasps (base and object poses written by `pose`, `approach` of a base
/// index), `mu` and the vertex lists of `refs`; the caller gives `mode`,
/// `warnings`, `object` and `generation` (here empty).
fn run_table(
    r: RunSide<'_>,
    pose: fn(&model::math::Iso3) -> Vec<f64>,
    approach: impl Fn(usize) -> Option<candidates::spatial_setup::BaseInfo>,
    mu: f64,
    refs: &[task::RefsVertex],
) -> TableFile {
    let (hand, run) = (r.hand, r.run);
    let (counts, pruned, search, timings) = run_maps(run, r.total);
    let grasps = run
        .table
        .iter()
        .map(|row| {
            let c = &run.candidates[row.candidate];
            let cpf = c.contacts_per_finger(hand.fingers.len());
            GraspOut {
                rank: row.rank,
                rho: row.rho,
                base_index: c.base_index,
                base: pose(&c.X_WP),
                tips: c.tips.clone(),
                branches: c.branches.clone(),
                enveloping: cpf.iter().any(|&n| n > 1),
                contacts_per_finger: cpf,
                binding: BindingOut {
                    pose: row.binding.pose,
                    acc: row.binding.acc,
                    force: row.binding.force,
                    r_dd: run.vertices.acc[row.binding.pose][row.binding.acc]
                        .iter()
                        .copied()
                        .collect(),
                    w_d: run.vertices.force[row.binding.pose][row.binding.force]
                        .iter()
                        .copied()
                        .collect(),
                },
                worst_torque: row.worst_torque.clone(),
                same_grasp: row.same_grasp,
                approach: approach(c.base_index),
                sub2_values: None,
                poses: c
                    .poses
                    .iter()
                    .enumerate()
                    .map(|(i, p)| PoseOut {
                        pose: i,
                        object: pose(&p.X_WO),
                        q: p.q.clone(),
                        contacts: p.contacts.iter().map(|k| contact_out(hand, k)).collect(),
                    })
                    .collect(),
            }
        })
        .collect();
    TableFile {
        format: TABLE_FORMAT.into(),
        tool: ToolOut::this(),
        task: r.task.path.display().to_string(),
        task_path: String::new(),
        fingerprint: String::new(),
        inputs: Vec::new(),
        warnings: Vec::new(),
        task_name: r.task.name.clone(),
        mode: String::new(),
        method: r.method.into(),
        top_k: r.top_k,
        joints: hand.q_names.clone(),
        fingers: hand.fingers.iter().map(|f| f.name.clone()).collect(),
        counts,
        pruned,
        search,
        timings_s: timings,
        grasps,
        generation: None,
        object: ObjectOut::default(),
        mu,
        vertices: vertices_out(&run.vertices, refs),
        conventions: ConventionsOut::this(),
        bound: None,
        shard: None,
        merged: None,
    }
}

fn contact_out(hand: &model::Hand, k: &candidates::candidate::GraspContact) -> ContactOut {
    let (kind, index) = match k.kind {
        ContactKind::Tip { point } => ("tip", Some(point)),
        ContactKind::Vertex { vertex } => ("vertex", Some(vertex)),
        ContactKind::Surface => ("surface", None),
        ContactKind::SweptTip { sample } => ("swept_tip", Some(sample)),
    };
    ContactOut {
        finger: hand.fingers[k.finger].name.clone(),
        link: hand.links[k.link].name.clone(),
        kind: kind.into(),
        index,
        p_w: a3(&k.p_W),
        n_w: a3(&k.n_W),
        p_o: a3(&k.p_O),
        p_l: a3(&k.p_L),
    }
}

/// A spatial pose as 6 values `[x, y, z, roll, pitch, yaw]` (m, rad; URDF rpy).
pub fn pose6(x: &model::math::Iso3) -> Vec<f64> {
    let (r, p, y) = x.rotation.euler_angles();
    let t = x.translation.vector;
    vec![t.x, t.y, t.z, r, p, y]
}

/// One line per stage of a spatial generation report (the JSON of
/// `candidates::spatial_gen::SpatialGenReport`).
pub fn generation_summary(g: &serde_json::Value) -> String {
    let n = |v: &serde_json::Value, k: &str| v[k].as_u64().unwrap_or(0);
    let mut s = format!(
        "generation: {} palm poses ({} dropped by palm/object), {} contact points",
        n(g, "bases"),
        n(g, "bases_palm_object"),
        n(g, "points")
    );
    if let Some(fs) = g["fingers"].as_array() {
        for (i, f) in fs.iter().enumerate() {
            let name = f["finger"]
                .as_str()
                .map(|n| format!("'{n}'"))
                .unwrap_or_else(|| i.to_string());
            let head = if f["generation"].as_str() == Some("sweep") {
                format!(
                    "\n  finger {name} (joint-space sweep): {} grid cells swept, {} touching configurations,",
                    n(f, "sweep_cells"),
                    n(f, "sweep_touching")
                )
            } else {
                format!(
                    "\n  finger {name}: {} targets, {} out of reach, {} no IK, {} IK solutions,",
                    n(f, "targets"),
                    n(f, "out_of_reach"),
                    n(f, "no_ik"),
                    n(f, "solutions"),
                )
            };
            s += &head;
            s += &format!(
                " {} bad approach, {} finger/object at B_r, later poses: {} unreachable {} finger/object {} contact set; {} thinned, {} kept ({} with link contacts)",
                n(f, "approach"),
                n(f, "finger_object"),
                n(f, "later_unreachable"),
                n(f, "later_finger_object"),
                n(f, "later_contact_set"),
                n(f, "thinned"),
                n(f, "kept"),
                n(f, "with_link_contacts")
            );
        }
    }
    s += &format!(
        "\n  combinations: {} formed, {} finger/finger, {} survive, {} thinned, {} rejected by the whole-hand check, {} candidates",
        n(g, "combinations"),
        n(g, "finger_finger"),
        n(g, "survivors"),
        n(g, "thinned"),
        n(g, "full_check_rejected"),
        n(g, "kept")
    );
    s
}

/// Build the table of a spatial run (mode `spatial`: base and object poses
/// as `[x, y, z, roll, pitch, yaw]`).
pub fn spatial_table(
    s: &candidates::spatial_setup::SpatialSetup,
    out: &search::solve::SpatialRunOutput,
    method: &str,
    top_k: usize,
    total: f64,
) -> TableFile {
    let o = &s.task.file.object;
    let i = &s.inertia.inertia_o;
    TableFile {
        warnings: s.warnings(),
        mode: "spatial".into(),
        generation: serde_json::to_value(&out.report).ok(),
        object: ObjectOut {
            name: s.object.name.clone(),
            mass: s.inertia.mass,
            mass_source: mass_source(&s.task),
            com: a3(&s.inertia.com_o).to_vec(),
            com_source: if o.com.is_some() {
                "object.com (task)".into()
            } else {
                "the collision pieces at uniform density".into()
            },
            inertia: (0..3).map(|r| (0..3).map(|c| i[(r, c)]).collect()).collect(),
            inertia_source: if o.inertia.is_some() {
                "object.inertia (task)".into()
            } else {
                "the collision pieces at uniform density, scaled to the mass and shifted to the centre of mass (parallel axes); several pieces are summed, so the volume where pieces overlap counts twice".into()
            },
            inertia_convention: "3x3 inertia about the centre of mass, expressed in the object frame O (kg m^2), rows of the matrix".into(),
            pieces: s.object.pieces.len(),
        },
        ..run_table(
            RunSide {
                task: &s.task,
                hand: &s.hand,
                run: &out.run,
                method,
                top_k,
                total,
            },
            pose6,
            |b| s.base_info.get(b).copied(),
            s.mu,
            &s.refs,
        )
    }
}

/// The flat CSV of a table (one row per grasp; joint angles at B_r).
pub fn table_csv(t: &TableFile) -> String {
    let spatial = t.mode == "spatial";
    let mut s = if spatial {
        String::from(
            "rank,rho_Nm,base_index,base_x,base_y,base_z,base_roll,base_pitch,base_yaw,enveloping",
        )
    } else {
        String::from("rank,rho_Nm,base_index,base_x,base_y,base_theta,enveloping")
    };
    for f in &t.fingers {
        s += &format!(",tip_{f},branch_{f},contacts_{f}");
    }
    s += ",binding_pose,binding_acc,binding_force";
    for j in &t.joints {
        s += &format!(",q_{j}");
    }
    for j in &t.joints {
        s += &format!(",worst_tau_{j}");
    }
    s += "\n";
    for g in &t.grasps {
        if spatial {
            s += &format!("{},{:.9},{}", g.rank, g.rho, g.base_index);
            for v in &g.base {
                s += &format!(",{v}");
            }
            s += &format!(",{}", g.enveloping);
        } else {
            s += &format!(
                "{},{:.9},{},{},{},{},{}",
                g.rank, g.rho, g.base_index, g.base[0], g.base[1], g.base[2], g.enveloping
            );
        }
        for f in 0..t.fingers.len() {
            s += &format!(
                ",{},{},{}",
                g.tips[f], g.branches[f], g.contacts_per_finger[f]
            );
        }
        s += &format!(",{},{},{}", g.binding.pose, g.binding.acc, g.binding.force);
        for q in &g.poses[0].q {
            s += &format!(",{q:.9}");
        }
        for w in &g.worst_torque {
            s += &format!(",{w:.9}");
        }
        s += "\n";
    }
    s
}

/// Write `bytes` to `path` atomically (temporary file in the same directory, then rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    search::io::write_atomic(path, bytes)
        .with_context(|| format!("cannot write {}", path.display()))
}

/// Rebuild a spatial candidate from a grasp of a table alone (joint angles,
/// contacts, palm and object poses), resolving finger and link names in
/// `s.hand`: what an independent re-check or a renderer needs.
pub fn candidate_from_grasp(
    s: &candidates::spatial_setup::SpatialSetup,
    g: &GraspOut,
) -> Result<candidates::candidate::Candidate> {
    use candidates::candidate::{Candidate, GraspContact, PoseGrasp};
    let hand = &s.hand;
    let iso = |v: &[f64], what: &str| -> Result<model::math::Iso3> {
        anyhow::ensure!(v.len() == 6, "{what}: expected 6 values, got {}", v.len());
        Ok(model::math::iso_from_xyz_rpy(
            [v[0], v[1], v[2]],
            [v[3], v[4], v[5]],
        ))
    };
    let v3 = |a: &[f64; 3]| model::math::Vec3::new(a[0], a[1], a[2]);
    let mut poses = Vec::with_capacity(g.poses.len());
    for p in &g.poses {
        anyhow::ensure!(
            p.q.len() == hand.nq(),
            "pose {}: {} joint values for a hand with {}",
            p.pose,
            p.q.len(),
            hand.nq()
        );
        let mut contacts = Vec::with_capacity(p.contacts.len());
        for c in &p.contacts {
            let finger = hand
                .finger_index(&c.finger)
                .with_context(|| format!("pose {}: no finger '{}'", p.pose, c.finger))?;
            let link = hand
                .link_index(&c.link)
                .with_context(|| format!("pose {}: no link '{}'", p.pose, c.link))?;
            let kind = match (c.kind.as_str(), c.index) {
                ("tip", Some(point)) => ContactKind::Tip { point },
                ("vertex", Some(vertex)) => ContactKind::Vertex { vertex },
                ("surface", _) => ContactKind::Surface,
                ("swept_tip", Some(sample)) => ContactKind::SweptTip { sample },
                (k, _) => anyhow::bail!("pose {}: contact kind '{k}' without index", p.pose),
            };
            contacts.push(GraspContact {
                finger,
                link,
                kind,
                p_L: v3(&c.p_l),
                p_W: v3(&c.p_w),
                n_W: v3(&c.n_w),
                p_O: v3(&c.p_o),
            });
        }
        poses.push(PoseGrasp {
            q: p.q.clone(),
            contacts,
            X_WO: iso(&p.object, &format!("pose {} object", p.pose))?,
        });
    }
    Ok(Candidate {
        base_index: g.base_index,
        X_WP: iso(&g.base, "base")?,
        tips: g.tips.clone(),
        branches: g.branches.clone(),
        poses,
    })
}
