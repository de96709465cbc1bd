//! Candidate generation per base pose on the shipped R1 task
//! (`tasks/paper_case1.toml`, 40 contact points x 40 x 4 IK branches, 5 object
//! poses): one base near the optimum (0, -0.070), where many candidates survive
//! every check, one base far below the object (0, -0.155), where most are
//! unreachable, and the full 441-base grid for the per-base average.

use candidates::planar_gen::{generate, PlanarProblem};
use candidates::setup::planar_setup;
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use std::path::PathBuf;
use std::time::Duration;
use task::Task;

fn task_path() -> PathBuf {
    PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../tasks/paper_case1.toml"
    ))
}

fn one_base(p: &PlanarProblem, x: f64, y: f64) -> PlanarProblem {
    PlanarProblem {
        bases: vec![[x, y, 0.0]],
        ..p.clone()
    }
}

fn bench(c: &mut Criterion) {
    let task = Task::from_file(&task_path()).expect("tasks/paper_case1.toml");
    let s = planar_setup(&task).expect("setup of paper_case1");
    let mut g = c.benchmark_group("generate (paper_case1, R1)");
    for (name, x, y) in [
        ("1 base (0, -0.070), near the optimum", 0.0, -0.070),
        ("1 base (0, -0.155), mostly unreachable", 0.0, -0.155),
    ] {
        let p = one_base(&s.problem, x, y);
        let n = generate(&s.hand, &p, false).unwrap().candidates.len();
        eprintln!("{name}: {n} candidates survive");
        g.bench_function(name, |b| {
            b.iter(|| black_box(generate(&s.hand, &p, false).unwrap().candidates.len()))
        });
    }
    g.sample_size(10).measurement_time(Duration::from_secs(5));
    let n_bases = s.problem.bases.len();
    // The whole grid, on one thread (divide by the base count for the mean per base).
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    g.bench_function(format!("full grid, {n_bases} bases, 1 thread"), |b| {
        b.iter(|| {
            pool.install(|| {
                black_box(
                    generate(&s.hand, &s.problem, false)
                        .unwrap()
                        .candidates
                        .len(),
                )
            })
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
