//! Smoothing lengths (k = 32) of N uniform or Plummer points, timed: a target for `perf`.
//!
//! `cargo run --profile profiling -p sphkit-core --example knn_profile -- [uniform|plummer] [N] [reps]`
//!
//! Each repetition builds a tree, computes h, then runs `sph::density` (build + h + rho).
//! Environment: `LEAFSIZE` (default 16), `ONLY_H=1` (skip the density), `BUILD_REPS=r` (time
//! only `r` tree builds). `RAYON_NUM_THREADS` picks the threads.

#[path = "common/rng.rs"]
mod rng;

use sphkit_core::tree::DEFAULT_LEAFSIZE;
use sphkit_core::KdTree;
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let dist = args.get(1).map_or("uniform", |s| s.as_str()).to_string();
    let n: usize = args.get(2).map_or(1_000_000, |s| s.parse::<f64>().unwrap() as usize);
    let reps: usize = args.get(3).map_or(3, |s| s.parse().unwrap());
    let mut next = rng::uniform(42);
    let pts: Vec<[f64; 3]> = (0..n)
        .map(|_| {
            if dist == "plummer" {
                // r = 1 / sqrt(m^(-2/3) - 1), isotropic direction
                let m = next().max(1e-12) * 0.9963;
                let r = 1.0 / (m.powf(-2.0 / 3.0) - 1.0).sqrt();
                let (c, phi) = (2.0 * next() - 1.0, 2.0 * std::f64::consts::PI * next());
                let st = (1.0 - c * c).sqrt();
                [r * st * phi.cos(), r * st * phi.sin(), r * c]
            } else {
                [next(), next(), next()]
            }
        })
        .collect();
    if let Ok(r) = std::env::var("BUILD_REPS") {
        let t0 = Instant::now();
        let r: usize = r.parse().unwrap();
        for _ in 0..r {
            std::hint::black_box(KdTree::new(&pts, None, DEFAULT_LEAFSIZE).unwrap());
        }
        println!("build {:.3} ms", t0.elapsed().as_secs_f64() * 1e3 / r as f64);
        return;
    }
    for _ in 0..reps {
        let t0 = Instant::now();
        let leafsize = std::env::var("LEAFSIZE").map_or(DEFAULT_LEAFSIZE, |v| v.parse().unwrap());
        let tree = KdTree::new(&pts, None, leafsize).unwrap();
        let t1 = Instant::now();
        let h = sphkit_core::smoothing::knn_smoothing_length(&tree, 32).unwrap();
        let t2 = Instant::now();
        let mean = h.iter().sum::<f64>() / n as f64;
        println!(
            "{dist} n={n} build {:.3} s  h {:.3} s  (mean h {mean:.5})",
            (t1 - t0).as_secs_f64(),
            (t2 - t1).as_secs_f64()
        );
        if std::env::var("ONLY_H").is_ok() {
            continue;
        }
        let t3 = Instant::now();
        let mass = vec![1.0 / n as f64; n];
        let pos = sphkit_core::sph::density(
            &pts,
            sphkit_core::particles::Mass::Equal(1.0 / n as f64),
            sphkit_core::sph::Smoothing::Nearest(32),
            sphkit_core::KernelKind::CubicSpline,
            None,
        )
        .unwrap();
        let t4 = Instant::now();
        let given = sphkit_core::sph::density(
            &pts,
            sphkit_core::particles::Mass::Equal(1.0 / n as f64),
            sphkit_core::sph::Smoothing::Given(&pos.h),
            sphkit_core::KernelKind::CubicSpline,
            None,
        )
        .unwrap();
        let t5 = Instant::now();
        drop((mass, pos, given));
        println!(
            "  sph::density (build + h + rho + caller order) {:.3} s, with h given {:.3} s",
            (t4 - t3).as_secs_f64(),
            (t5 - t4).as_secs_f64()
        );
    }
}
