//! Seeded synthetic candidate sets (Subproblem 1 / branch-and-bound level)
//! for the tests and benches of the `search` crate, over the instance
//! generators of `crates/sub2/testsupport/synth.rs` (test support, not
//! public API: included with `#[path]`).

#![allow(dead_code)]

use super::synth::{random_planar_grasp, SplitMix64};
use search::math::DVec;
use search::sub1::{CandidateData, CandidateSet, PoseData, TaskVertices};
use std::f64::consts::PI;

/// R1-style task vertices for `n_poses` poses: accelerations
/// `(+-0.5, +-0.5, 0)` (first `n_acc` of the four) and `n_force` gravitational
/// wrenches `4 (cos(i pi/(n_force-1)), sin(..), 0)` (the upper half circle).
pub fn planar_task_vertices(n_poses: usize, n_acc: usize, n_force: usize) -> TaskVertices {
    let accs = [[0.5, -0.5], [-0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]];
    let acc: Vec<DVec> = (0..n_acc.min(4))
        .map(|j| DVec::from_vec(vec![accs[j][0], accs[j][1], 0.0]))
        .collect();
    let force: Vec<DVec> = (0..n_force)
        .map(|i| planar_force_vertex(i, n_force))
        .collect();
    TaskVertices {
        acc: vec![acc; n_poses],
        force: vec![force; n_poses],
    }
}

fn planar_force_vertex(i: usize, n: usize) -> DVec {
    let a = if n > 1 {
        i as f64 * PI / (n - 1) as f64
    } else {
        PI / 2.0
    };
    DVec::from_vec(vec![4.0 * a.cos(), 4.0 * a.sin(), 0.0])
}

/// A random set of `n_candidates` two-finger planar candidates (one tip
/// contact per finger, friction coefficient uniform in [0.1, 0.8] per
/// candidate) with `n_poses` poses each (joint angles perturbed by up to
/// 0.05 rad per pose) and [`planar_task_vertices`]; the finger gravity
/// follows each force vertex (`g = -w / m_object`).
pub fn planar_candidate_set(
    seed: u64,
    n_candidates: usize,
    n_poses: usize,
    n_acc: usize,
    n_force: usize,
) -> CandidateSet {
    let mut rng = SplitMix64::new(seed);
    let vertices = planar_task_vertices(n_poses, n_acc, n_force);
    let candidates = (0..n_candidates)
        .map(|_| {
            let mut base = random_planar_grasp(&mut rng, 1);
            base.mu = rng.range(0.1, 0.8);
            let poses = (0..n_poses)
                .map(|_| {
                    let mut g = base.clone();
                    for q in &mut g.q {
                        q[0] += rng.range(-0.05, 0.05);
                        q[1] += rng.range(-0.05, 0.05);
                    }
                    let g_r = (0..n_force)
                        .map(|i| {
                            let w = planar_force_vertex(i, n_force);
                            g.gravity_torque([-w[0] / g.mass, -w[1] / g.mass])
                        })
                        .collect();
                    PoseData {
                        inst: g.instance(),
                        g_r,
                    }
                })
                .collect();
            CandidateData { poses }
        })
        .collect();
    CandidateSet {
        vertices,
        candidates,
    }
}
