//! The sizes of a task's sets, counted from the file alone, without
//! building them (no allocation proportional to the counts), so that a task
//! whose sets cannot fit in memory is refused before any work, and so that
//! `graspsynth check --plan` can print what a run will cost.
//!
//! Counts are `u64` computed with saturating arithmetic: a count that does
//! not fit in 64 bits is `u64::MAX`, which is larger than any budget.

use crate::schema::{
    BaseSpec, Directions, PoseSetSpec, RasSpec, TaskFile, TaskMode, WrenchSetSpec,
};

/// The number of vertices a REFS part gives (before the W_g x W_o sums).
pub fn wrench_count(s: &WrenchSetSpec) -> u64 {
    match s {
        WrenchSetSpec::Vertices { vertices } => vertices.len() as u64,
        WrenchSetSpec::Arc { count, .. } => *count as u64,
        WrenchSetSpec::Cone {
            half_angle, count, ..
        } => {
            if *half_angle == 0.0 {
                1
            } else {
                (*count as u64).saturating_add(1)
            }
        }
    }
}

/// A count and the task keys it comes from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Count {
    /// The count.
    pub n: u64,
    /// The keys that set it, e.g. `base.x, base.y`.
    pub keys: String,
}

impl Count {
    fn new(n: u64, keys: &str) -> Self {
        Count {
            n,
            keys: keys.to_string(),
        }
    }
}

/// The sizes of a task's sets (hand-independent).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TaskCounts {
    /// Candidate palm (hand base) poses.
    pub palm_poses: Count,
    /// Object poses of S_B (B_r included).
    pub object_poses: Count,
    /// Contact candidate points requested (`contacts.count`; a spatial
    /// sampler may return fewer).
    pub contact_points: Count,
    /// RAS vertices per object pose.
    pub ras_vertices: Count,
    /// REFS vertices (every sum w_g + w_o).
    pub refs_vertices: Count,
}

impl TaskCounts {
    /// Count the sets of a parsed task file (values need not be validated:
    /// counts only read lengths and numbers).
    pub fn of(f: &TaskFile) -> TaskCounts {
        let palm_poses = match &f.base {
            BaseSpec::Grid { x, y, .. } => {
                let n = |r: &crate::schema::RangeSpec| -> u64 {
                    let v = (r.to - r.from) / r.step + 1e-9;
                    if v.is_finite() && v >= 0.0 {
                        (v.floor() as u64).saturating_add(1)
                    } else if v.is_nan() || v < 0.0 {
                        0
                    } else {
                        u64::MAX
                    }
                };
                Count::new(n(x).saturating_mul(n(y)), "base.x, base.y")
            }
            BaseSpec::List { poses } => Count::new(poses.len() as u64, "base.poses"),
            BaseSpec::Approach {
                directions,
                standoff,
                rolls,
                ..
            } => {
                let nd = match directions {
                    Directions::Count(n) => *n as u64,
                    Directions::List(l) => l.len() as u64,
                };
                let nr = rolls.as_ref().map_or(1, |r| r.len() as u64);
                Count::new(
                    nd.saturating_mul(standoff.len() as u64).saturating_mul(nr),
                    "base.directions, base.standoff, base.rolls",
                )
            }
        };
        let object_poses = match &f.poses {
            PoseSetSpec::Reference => Count::new(1, "poses.kind"),
            PoseSetSpec::Rotations { angles, .. } => {
                Count::new(angles.len() as u64, "poses.angles")
            }
            PoseSetSpec::Translations { x, y, z } => {
                let n = |v: &Vec<f64>| (v.len() as u64).max(1);
                Count::new(
                    n(x).saturating_mul(n(y)).saturating_mul(n(z)),
                    "poses.x, poses.y, poses.z",
                )
            }
            PoseSetSpec::List { poses } => Count::new(poses.len() as u64, "poses.poses"),
            PoseSetSpec::Perturbations {
                translation,
                rotation,
            } => Count::new(
                1 + 6 * u64::from(*translation > 0.0) + 6 * u64::from(*rotation > 0.0),
                "poses.translation, poses.rotation",
            ),
        };
        let ras_vertices = match &f.ras {
            RasSpec::Vertices { vertices } => Count::new(vertices.len() as u64, "ras.vertices"),
            RasSpec::AngularAboutPoint { .. } => Count::new(2, "ras.kind"),
            RasSpec::LinearBox { .. } => {
                Count::new(if f.mode == TaskMode::Planar { 4 } else { 8 }, "ras.half")
            }
        };
        let ng = f.refs.gravitational.as_ref().map_or(1, wrench_count);
        let no = f.refs.other.as_ref().map_or(1, wrench_count);
        let refs_vertices = Count::new(ng.saturating_mul(no), &refs_keys(f));
        TaskCounts {
            palm_poses,
            object_poses,
            contact_points: Count::new(f.contacts.count as u64, "contacts.count"),
            ras_vertices,
            refs_vertices,
        }
    }
}

fn refs_keys(f: &TaskFile) -> String {
    let key = |s: &WrenchSetSpec, part: &str| match s {
        WrenchSetSpec::Vertices { .. } => format!("refs.{part}.vertices"),
        _ => format!("refs.{part}.count"),
    };
    let mut k = Vec::new();
    if let Some(g) = &f.refs.gravitational {
        k.push(key(g, "gravitational"));
    }
    if let Some(o) = &f.refs.other {
        k.push(key(o, "other"));
    }
    if k.is_empty() {
        k.push("refs".into());
    }
    k.join(", ")
}

/// The memory a run may use (bytes): this machine's physical memory
/// (`MemTotal` of /proc/meminfo), or 8 GiB where that cannot be read.
pub fn memory_budget_bytes() -> u64 {
    std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("MemTotal:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|v| v.parse::<u64>().ok())
        })
        .map_or(8 << 30, |kb| kb.saturating_mul(1024))
}

/// Bytes in a human unit (`1.5 GB`, decimal units).
pub fn human_bytes(b: f64) -> String {
    let units = ["B", "kB", "MB", "GB", "TB", "PB", "EB"];
    let mut v = b;
    let mut u = 0;
    while v >= 1000.0 && u + 1 < units.len() {
        v /= 1000.0;
        u += 1;
    }
    if !v.is_finite() || v >= 1000.0 {
        return format!("{b:.3e} B");
    }
    if u == 0 {
        format!("{v:.0} B")
    } else {
        format!("{v:.1} {}", units[u])
    }
}

/// Seconds in a human unit (`42 s`, `3.2 min`, `5.1 h`, `2.3 days`).
pub fn human_seconds(s: f64) -> String {
    if !s.is_finite() {
        return "forever".into();
    }
    if s < 1.0 {
        format!("{s:.2} s")
    } else if s < 120.0 {
        format!("{s:.0} s")
    } else if s < 7200.0 {
        format!("{:.1} min", s / 60.0)
    } else if s < 2.0 * 86400.0 {
        format!("{:.1} h", s / 3600.0)
    } else if s < 3.0e9 {
        format!("{:.1} days", s / 86400.0)
    } else {
        format!("{:.1e} years", s / 3.156e7)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn human_units() {
        assert_eq!(human_bytes(56.0e9), "56.0 GB");
        assert_eq!(human_bytes(512.0), "512 B");
        assert_eq!(human_seconds(90.0), "90 s");
        assert_eq!(human_seconds(3.0 * 3600.0), "3.0 h");
    }
}

/// Bytes one REFS or RAS vertex takes at the peak of building it (its
/// `w_d` vector on the heap, the finger gravity, and the W_g / W_o lists it
/// is summed from): measured 200 MB of peak RSS for 10^6 spatial REFS
/// vertices (`graspsynth check --plan`, cone of count 10^6 on spatial_mug).
pub const VERTEX_BYTES: f64 = 200.0;

thread_local! {
    /// Whether large task-fixed sets (more than a quarter of the memory,
    /// see [`crate::schema::Task::from_file`]) are accepted by loads on this
    /// thread, besides a task's own `[limits] accept_large` (the CLI's
    /// `--accept-large`). Per thread, so that concurrent runs in one process
    /// (tests, bindings) do not see each other's choice.
    static ACCEPT_LARGE: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Accept (or not) large task-fixed sets in every task this thread loads
/// from now on (what a run with `--accept-large` sets before it loads).
pub fn set_accept_large(accept: bool) {
    ACCEPT_LARGE.with(|c| c.set(accept));
}

/// See [`set_accept_large`].
pub fn accept_large() -> bool {
    ACCEPT_LARGE.with(|c| c.get())
}
