//! The hand-written dense kernels of the reduced-space backend
//! (`src/reduced/dense/`) side by side with nalgebra's equivalents, on the
//! sizes that occur and the same inputs (issue 10).
//!
//! Sizes: the reduction's SVDs of `J` (planar 4x4 and 8x4, spatial 9x9 and
//! 9x12), `G` (3x4, 3x8, 6x9) and the column-normalised `[T; S]` (12x5,
//! 18x3, 21x6); the dual simplex basis `n = k + 1` (2 planar one contact per
//! finger, 6 two contacts, 4-7 spatial pyramids) and the polish's KKT
//! system (~12-20); the IPM's
//! Householder QR of `W^-1 G` (`2 M + 3 L` x `k + 1`: 27x4 for 3 fingers x
//! 3 joints, 33x7 for 3 x 4).
//!
//! The hand-written kernels work in place on row-major slices; nalgebra's
//! on column-major `DMatrix` buffers holding the same matrices (prepared
//! outside the timed loop). Where nalgebra's decomposition consumes its
//! matrix, the copy it needs is timed (the kernels' callers refill their
//! buffers every call, so both sides pay one copy).
//!
//! `KERNELS_SUMMARY=1 cargo bench -p graspsynth-sub2 --features bench --bench kernels`
//! prints instead, per pair, the fastest of 300 interleaved blocks of
//! ~20 us for each side (robust on a loaded machine: a block that was not
//! preempted shows the kernel's own cost) and the ratio.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use nalgebra::{DMatrix, DVector, LU, QR, SVD};
use std::hint::black_box;
use std::time::Instant;

#[allow(dead_code, unused_imports)]
#[path = "../src/reduced/dense/mod.rs"]
mod dense;
#[path = "../testsupport/synth.rs"]
mod synth;

use dense::triangular::{Diag, Tri};
use synth::SplitMix64;

/// A random `r x c` matrix, entries in `[-1, 1]`.
fn random(rng: &mut SplitMix64, r: usize, c: usize) -> DMatrix<f64> {
    DMatrix::from_fn(r, c, |_, _| rng.range(-1.0, 1.0))
}

/// A random well-conditioned square matrix (diagonally weighted).
fn random_square(rng: &mut SplitMix64, n: usize) -> DMatrix<f64> {
    random(rng, n, n) + DMatrix::identity(n, n) * (n as f64)
}

fn row_major(m: &DMatrix<f64>) -> Vec<f64> {
    let mut v = Vec::with_capacity(m.len());
    for i in 0..m.nrows() {
        for j in 0..m.ncols() {
            v.push(m[(i, j)]);
        }
    }
    v
}

/// One kernel and its nalgebra equivalent on the same input.
struct Pair {
    group: &'static str,
    id: String,
    hand: Box<dyn FnMut()>,
    nalgebra: Box<dyn FnMut()>,
}

fn pair(
    group: &'static str,
    id: impl ToString,
    hand: impl FnMut() + 'static,
    nalgebra: impl FnMut() + 'static,
) -> Pair {
    Pair {
        group,
        id: id.to_string(),
        hand: Box::new(hand),
        nalgebra: Box::new(nalgebra),
    }
}

/// Jacobi against nalgebra's SVD (`U` and `V` wanted: the reduction needs
/// the range and the null space) on `a`; the Jacobi SVD writes into kept
/// storage, as in the reduction.
fn svd_pair(group: &'static str, what: &str, a: DMatrix<f64>) -> Pair {
    let b = a.clone();
    let mut work = dense::jacobi_svd::SvdWork::default();
    pair(
        group,
        format!("{}x{} {what}", a.nrows(), a.ncols()),
        move || {
            dense::jacobi_svd::jacobi_svd_in(&a, &mut work);
            black_box(&work.sv);
        },
        move || {
            black_box(SVD::new(b.clone(), true, true));
        },
    )
}

fn svd_pairs(out: &mut Vec<Pair>) {
    let mut rng = SplitMix64::new(1);
    for (r, cc, what) in [
        (4, 4, "J planar"),
        (8, 4, "J planar 2cpf"),
        (3, 4, "G planar"),
        (3, 8, "G planar 2cpf"),
        (12, 5, "[T;S] planar 2cpf"),
        (9, 9, "J spatial 3x3"),
        (9, 12, "J spatial 3x4"),
        (6, 9, "G spatial"),
        (18, 3, "[T;S] spatial 3x3"),
        (21, 6, "[T;S] spatial 3x4"),
    ] {
        let a = random(&mut rng, r, cc);
        out.push(svd_pair("svd (once per grasp)", what, a));
    }
}

/// The same SVD pair on the real matrices of the seeded test grasps (the
/// random matrices above are denser than real grasp matrices).
fn svd_real_pairs(out: &mut Vec<Pair>) {
    let mut rng = SplitMix64::new(6);
    let p1 = synth::random_planar_grasp(&mut rng, 1).instance();
    let p2 = synth::random_planar_grasp(&mut rng, 2).instance();
    let (s, ..) = synth::random_spatial_instance(&mut rng, sub2::ConeKind::Exact);
    for (a, what) in [
        (p1.j, "J planar"),
        (p1.g, "G planar"),
        (p2.j, "J planar 2cpf"),
        (p2.g, "G planar 2cpf"),
        (s.j, "J spatial 3x3"),
        (s.g, "G spatial 3x3"),
    ] {
        out.push(svd_pair(
            "svd, seeded test grasps (once per grasp)",
            what,
            a,
        ));
    }
}

fn lu_pairs(out: &mut Vec<Pair>) {
    let mut rng = SplitMix64::new(2);
    for n in [2, 4, 6, 7, 12, 20] {
        let a = random_square(&mut rng, n);
        let ar = row_major(&a);
        let rhs = DVector::from_fn(n, |i, _| (i as f64 * 0.37).sin());
        let (mut buf, mut piv, mut x, mut tmp) =
            (ar.clone(), vec![0; n], vec![0.0; n], vec![0.0; n]);
        let hand_rhs = rhs.clone();
        let mut xn = rhs.clone();
        // One simplex iteration: factor, one solve with A, two with A^T.
        // nalgebra's LU has no transposed solve: A^T is factored as well.
        out.push(pair(
            "lu: factor + solve A + 2 solves A^T (a simplex iteration)",
            n,
            move || {
                buf.copy_from_slice(&ar);
                assert!(dense::lu::lu_factor(n, &mut buf, &mut piv));
                for t in 0..3 {
                    x.copy_from_slice(hand_rhs.as_slice());
                    if t == 0 {
                        dense::lu::lu_solve(n, &buf, &piv, &mut x, &mut tmp);
                    } else {
                        dense::lu::lu_solve_t(n, &buf, &piv, &mut x, &mut tmp);
                    }
                }
                black_box(x[0]);
            },
            move || {
                let f = LU::new(a.clone());
                xn.copy_from(&rhs);
                assert!(f.solve_mut(&mut xn));
                let ft = LU::new(a.transpose());
                for _ in 0..2 {
                    xn.copy_from(&rhs);
                    assert!(ft.solve_mut(&mut xn));
                }
                black_box(xn[0]);
            },
        ));
    }
}

fn triangular_pairs(out: &mut Vec<Pair>) {
    let mut rng = SplitMix64::new(4);
    for n in [2, 4, 6, 7, 12] {
        for (tri, what) in [(Tri::Upper, "U x = b"), (Tri::UpperT, "U^T x = b")] {
            let a = random_square(&mut rng, n);
            let u = a.upper_triangle();
            let ar = row_major(&a);
            let rhs = DVector::from_fn(n, |i, _| 1.0 + i as f64);
            let (mut x, hand_rhs, mut xn) = (vec![0.0; n], rhs.clone(), rhs.clone());
            out.push(pair(
                "triangular solve",
                format!("{what} {n}"),
                move || {
                    x.copy_from_slice(hand_rhs.as_slice());
                    dense::triangular::solve(n, &ar, tri, Diag::Stored, &mut x);
                    black_box(x[0]);
                },
                move || {
                    xn.copy_from(&rhs);
                    let ok = if tri == Tri::Upper {
                        u.solve_upper_triangular_mut(&mut xn)
                    } else {
                        u.tr_solve_upper_triangular_mut(&mut xn)
                    };
                    assert!(ok);
                    black_box(xn[0]);
                },
            ));
        }
    }
}

fn qr_pairs(out: &mut Vec<Pair>) {
    let mut rng = SplitMix64::new(5);
    for (rows, n) in [(27, 4), (33, 7)] {
        let a = random(&mut rng, rows, n);
        let ar = row_major(&a);
        let rhs = DVector::from_fn(rows, |i, _| (i as f64 * 0.21).sin());
        let (mut buf, mut rd, mut hb, mut x) =
            (ar.clone(), vec![0.0; n], vec![0.0; n], vec![0.0; rows]);
        let (hand_rhs, mut xn) = (rhs.clone(), rhs.clone());
        out.push(pair(
            "householder qr: factor + Q^T b + R solve (IPM Newton)",
            format!("{rows}x{n}"),
            move || {
                buf.copy_from_slice(&ar);
                assert!(dense::qr::householder_qr(
                    rows, n, &mut buf, &mut rd, &mut hb
                ));
                x.copy_from_slice(hand_rhs.as_slice());
                dense::qr::apply_qt(rows, n, &buf, &hb, &mut x);
                dense::triangular::solve(n, &buf, Tri::Upper, Diag::Given(&rd), &mut x[..n]);
                black_box(x[0]);
            },
            move || {
                let f = QR::new(a.clone());
                xn.copy_from(&rhs);
                f.q_tr_mul(&mut xn);
                let r = f.unpack_r();
                let mut top = xn.rows_mut(0, n);
                assert!(r.columns(0, n).solve_upper_triangular_mut(&mut top));
                black_box(xn[0]);
            },
        ));
    }
}

fn all_pairs() -> Vec<Pair> {
    let mut out = Vec::new();
    svd_pairs(&mut out);
    svd_real_pairs(&mut out);
    lu_pairs(&mut out);
    triangular_pairs(&mut out);
    qr_pairs(&mut out);
    out
}

/// Fastest time per call (ns) of `f` over blocks of `k` calls.
fn block_ns(f: &mut dyn FnMut(), k: usize) -> f64 {
    let t = Instant::now();
    for _ in 0..k {
        f();
    }
    t.elapsed().as_nanos() as f64 / k as f64
}

/// The interleaved min-of-blocks summary (see the module docs).
fn summary(pairs: &mut [Pair]) {
    for p in pairs.iter_mut() {
        let once = block_ns(&mut p.hand, 1).max(block_ns(&mut p.nalgebra, 1));
        let k = ((20_000.0 / once.max(1.0)) as usize).clamp(1, 10_000);
        let (mut h, mut n) = (f64::INFINITY, f64::INFINITY);
        for _ in 0..300 {
            h = h.min(block_ns(&mut p.hand, k));
            n = n.min(block_ns(&mut p.nalgebra, k));
        }
        println!(
            "KERNEL {} | {} | hand {:.0} ns | nalgebra {:.0} ns | nalgebra/hand {:.2}",
            p.group,
            p.id,
            h,
            n,
            n / h
        );
    }
}

fn kernels(c: &mut Criterion) {
    let mut pairs = all_pairs();
    if std::env::var_os("KERNELS_SUMMARY").is_some() {
        summary(&mut pairs);
        return;
    }
    for p in pairs.iter_mut() {
        let mut g = c.benchmark_group(p.group);
        g.bench_function(BenchmarkId::new("hand", &p.id), |b| b.iter(&mut p.hand));
        g.bench_function(BenchmarkId::new("nalgebra", &p.id), |b| {
            b.iter(&mut p.nalgebra)
        });
        g.finish();
    }
}

criterion_group!(benches, kernels);
criterion_main!(benches);
