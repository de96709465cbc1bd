//! Per-candidate interference check: Allegro right hand vs the YCB mug.
//!
//! Three placements of the mug (palm at the world origin, q = mid-range):
//! `far` (broad phase only), `near` (the mug inside the hand's bounding box,
//! candidate survives: the full narrow phase runs) and `pruned` (first
//! failing check returns early).
//!
//! Needs ../shared/data (or GRASPSYNTH_SHARED_DATA); panics clearly without it.

use criterion::{criterion_group, criterion_main, Criterion};
use model::math::Iso3;
use nalgebra::Vector3;
use std::hint::black_box;
use std::path::PathBuf;

#[path = "../tests/common/mod.rs"]
mod common;
use common::{ycb, MidHand};

fn data_dir() -> PathBuf {
    let dir = std::env::var_os("GRASPSYNTH_SHARED_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data"))
        });
    assert!(
        dir.join("objects/ycb/mug.urdf").is_file(),
        "shared data not found at {} (set GRASPSYNTH_SHARED_DATA)",
        dir.display()
    );
    dir
}

fn bench(c: &mut Criterion) {
    let dir = data_dir();
    let hand = model::testutil::allegro_right(&dir, false);
    let mug = ycb(&dir, "mug");
    let MidHand {
        shapes,
        mut data,
        mut scratch,
        q,
        tips,
        tol,
    } = MidHand::new(&hand).unwrap();
    let x_wp = Iso3::identity();
    // Centroid of the fingertips; walk the mug from there outward along the
    // palm-to-tips direction until the check passes.
    let mut c_p = Vector3::zeros();
    for f in 0..hand.fingers.len() {
        c_p += model::tip_position(&hand, &data, f);
    }
    c_p /= hand.fingers.len() as f64;
    let dir_p = c_p.normalize();
    let mut near = None;
    let mut pruned = None;
    for i in 0..400 {
        let p = c_p + dir_p * (i as f64 * 0.0005);
        let x = Iso3::translation(p.x, p.y, p.z);
        let r = shapes
            .check(&hand, &data, &x_wp, &mug, &x, &tips, &tol, &mut scratch)
            .map(|c| c.len());
        match r {
            Err(_) if pruned.is_none() => pruned = Some(x),
            Ok(n) if near.is_none() => {
                eprintln!(
                    "near placement: {:.1} mm beyond the tip centroid, {n} link contacts",
                    i as f64 * 0.5
                );
                near = Some(x);
                break;
            }
            _ => {}
        }
    }
    let near = near.expect("no passing placement found");
    let far = Iso3::translation(1.0, 0.0, 0.0);
    let mut g = c.benchmark_group("allegro_vs_mug");
    for (name, x_wo) in [("far", Some(far)), ("near", Some(near)), ("pruned", pruned)] {
        let Some(x_wo) = x_wo else { continue };
        g.bench_function(name, |b| {
            b.iter(|| {
                let r = shapes.check(
                    &hand,
                    &data,
                    &x_wp,
                    &mug,
                    black_box(&x_wo),
                    &tips,
                    &tol,
                    &mut scratch,
                );
                black_box(r.map(|c| c.len()).ok());
            })
        });
    }
    // FK + check, as the search does per candidate and pose.
    g.bench_function("fk_plus_near_check", |b| {
        b.iter(|| {
            model::forward_kinematics(&hand, &mut data, black_box(&q));
            let r = shapes.check(&hand, &data, &x_wp, &mug, &near, &tips, &tol, &mut scratch);
            black_box(r.map(|c| c.len()).ok());
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
