//! Column density of N uniform random points in the periodic unit cube onto RES^2 pixels, timed:
//! a target for `perf` (the set-up of `benches/render.py`).
//!
//! `cargo run --profile profiling -p sphkit-core --example render_profile -- [N] [RES] [reps] [kernel]`
//!
//! h is the distance to the 32nd neighbour (support radius). `RAYON_NUM_THREADS` picks the threads.

#[path = "common/rng.rs"]
mod rng;

use sphkit_core::render::{projection, Grid};
use sphkit_core::KernelKind;
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).map_or(1_000_000, |s| s.parse::<f64>().unwrap() as usize);
    let res: usize = args.get(2).map_or(1024, |s| s.parse().unwrap());
    let reps: usize = args.get(3).map_or(3, |s| s.parse().unwrap());
    let kind = args.get(4).map_or(KernelKind::CubicSpline, |s| KernelKind::from_name(s).unwrap());
    let mut next = rng::uniform(42);
    let pos: Vec<[f64; 3]> = (0..n).map(|_| [next(), next(), next()]).collect();
    let boxsize = Some([1.0; 3]);
    let h = sphkit_core::sph::smoothing_length_knn(&pos, 32, boxsize).unwrap();
    let m = vec![1.0 / n as f64; n];
    let grid = Grid::new([0.0, 1.0, 0.0, 1.0], res, res).unwrap();
    for _ in 0..reps {
        let t0 = Instant::now();
        let img = projection(kind, &pos, &h, &m, 2, &grid, boxsize).unwrap();
        let t = t0.elapsed().as_secs_f64();
        let mass = img.iter().sum::<f64>() * grid.dx * grid.dy;
        let hash = img.iter().fold(0u64, |a, v| a.rotate_left(5) ^ v.to_bits());
        println!(
            "{} n={n} res={res}: {t:.3} s, mass - 1 = {:.2e}, hash {hash:016x}",
            kind.name(),
            mass - 1.0
        );
    }
}
