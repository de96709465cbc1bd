//! Subproblem 2 timings: kept solver (update_b only; update_A + update_b for
//! a new grasp of the same pattern) vs a fresh solver per solve.

use criterion::{criterion_group, criterion_main, Criterion};
use sub2::math::DVec;
use sub2::{
    program_size, solve_fresh, ConeKind, PyramidPlacement, Sub2Backend, Sub2Instance, Sub2Solver,
};
#[path = "../testsupport/synth.rs"]
mod synth;
use std::hint::black_box;
use std::time::Instant;
use synth::{random_planar_grasp, random_spatial_instance, SplitMix64};

type Case = (Sub2Instance, DVec, DVec, DVec);

fn feasible(c: &Case) -> bool {
    solve_fresh(&c.0, &c.1, &c.2, &c.3)
        .map(|r| r.rho().is_some())
        .unwrap_or(false)
}

/// `n` feasible planar cases with `cpf` contacts per finger.
fn planar_cases(n: usize, cpf: usize) -> Vec<Case> {
    let mut rng = SplitMix64::new(1000 + cpf as u64);
    let mut out = Vec::new();
    while out.len() < n {
        let g = random_planar_grasp(&mut rng, cpf);
        let r_dd = if cpf == 1 {
            DVec::from_vec(vec![rng.range(-0.5, 0.5), rng.range(-0.5, 0.5), 0.0])
        } else {
            DVec::zeros(3)
        };
        let a = rng.range(0.0, std::f64::consts::PI);
        let w_d = DVec::from_vec(vec![4.0 * a.cos(), 4.0 * a.sin(), 0.0]);
        let g_r = g.gravity_torque([0.0, -9.81]);
        let c = (g.instance(), r_dd, w_d, g_r);
        if feasible(&c) {
            out.push(c);
        }
    }
    out
}

fn spatial_cases(n: usize, cone: ConeKind) -> Vec<Case> {
    let mut rng = SplitMix64::new(77);
    let mut out = Vec::new();
    while out.len() < n {
        let c = random_spatial_instance(&mut rng, cone);
        if feasible(&c) {
            out.push(c);
        }
    }
    out
}

/// Benchmarks `f` on the cases in turn (one case per iteration).
fn cycling(
    group: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    name: &str,
    cases: &[Case],
    mut f: impl FnMut(&Case),
) {
    let mut i = 0;
    group.bench_function(name, |b| {
        b.iter(|| {
            f(&cases[i % cases.len()]);
            i += 1;
        })
    });
}

fn bench_cases(c: &mut Criterion, name: &str, cases: &[Case]) {
    let (nv, nr) = program_size(&cases[0].0);
    let mut group = c.benchmark_group(format!("{name} ({nv} vars x {nr} rows)"));
    let mut ws = Sub2Solver::new();
    if ws.set_grasp(&cases[0].0).is_err() {
        return;
    }
    // Kept clarabel and the reduced-space solver on the same instances:
    // same grasp, changing vertex (update_b + solve); new grasp of the same
    // pattern each solve (update_A + update_b + solve).
    let mut red = Sub2Solver::with_backend(Sub2Backend::Reduced);
    let reduced_ok = red.set_grasp(&cases[0].0).is_ok();
    let mut runs = vec![(&mut ws, "kept, update_b", "kept, update_A + update_b")];
    if reduced_ok {
        runs.push((
            &mut red,
            "reduced, solve only",
            "reduced, set_grasp + solve",
        ));
    }
    for (s, same, new) in runs {
        cycling(&mut group, same, cases, |cs| {
            black_box(s.solve_value(&cs.1, &cs.2, &cs.3).ok());
        });
        cycling(&mut group, new, cases, |cs| {
            let _ = s.set_grasp(&cs.0);
            black_box(s.solve_value(&cs.1, &cs.2, &cs.3).ok());
        });
    }
    cycling(&mut group, "kept, update_A only (no solve)", cases, |cs| {
        black_box(ws.set_grasp(&cs.0).is_ok());
    });
    cycling(&mut group, "fresh solver", cases, |cs| {
        black_box(solve_fresh(&cs.0, &cs.1, &cs.2, &cs.3).ok());
    });
    group.finish();
}

/// Solves per second of `f` over about `secs` seconds.
fn rate(secs: f64, mut f: impl FnMut(usize)) -> f64 {
    let t = Instant::now();
    let mut n = 0;
    while t.elapsed().as_secs_f64() < secs {
        for _ in 0..64 {
            f(n);
            n += 1;
        }
    }
    n as f64 / t.elapsed().as_secs_f64()
}

/// One-core throughput summary, reduced vs kept clarabel, same instances:
/// "same grasp" = vertices change only (the per-pose sweep of Subproblem 1),
/// "new grasp" = set_grasp before every solve (the probe sweeps).
fn summary(name: &str, cases: &[Case]) {
    let mut clar = Sub2Solver::new();
    let mut red = Sub2Solver::with_backend(Sub2Backend::Reduced);
    let _ = clar.set_grasp(&cases[0].0);
    let _ = red.set_grasp(&cases[0].0);
    let n = cases.len();
    let same = |s: &mut Sub2Solver| {
        rate(0.5, |i| {
            let cs = &cases[i % n];
            black_box(s.solve_value(&cs.1, &cs.2, &cs.3).ok());
        })
    };
    let (c_same, r_same) = (same(&mut clar), same(&mut red));
    let new = |s: &mut Sub2Solver| {
        rate(0.5, |i| {
            let cs = &cases[i % n];
            let _ = s.set_grasp(&cs.0);
            black_box(s.solve_value(&cs.1, &cs.2, &cs.3).ok());
        })
    };
    let (c_new, r_new) = (new(&mut clar), new(&mut red));
    let c = red.counters();
    println!(
        "SUMMARY {name}: same grasp: clarabel {c_same:.0}/s, reduced {r_same:.0}/s, ratio {:.1}x; new grasp each solve: clarabel {c_new:.0}/s, reduced {r_new:.0}/s, ratio {:.1}x (reduced grasps {}, declined {}, vertex fallbacks {})",
        r_same / c_same,
        r_new / c_new,
        c.reduced_grasps,
        c.reduced_declined,
        c.reduced_fallbacks
    );
}

fn sub2(c: &mut Criterion) {
    let sets = [
        ("planar 1 contact/finger", planar_cases(16, 1)),
        ("planar 2 contacts/finger", planar_cases(16, 2)),
        ("spatial 3x3 SOC", spatial_cases(16, ConeKind::Exact)),
        (
            "spatial 3x3 pyramid-8",
            spatial_cases(
                16,
                ConeKind::Pyramid {
                    edges: 8,
                    placement: PyramidPlacement::Inscribed,
                },
            ),
        ),
    ];
    let summary_only = std::env::var_os("SUB2_SUMMARY_ONLY").is_some();
    for (name, cases) in &sets {
        if summary_only {
            summary(name, cases);
        } else {
            bench_cases(c, name, cases);
        }
    }
}

criterion_group!(benches, sub2);
criterion_main!(benches);
