//! `domain::select::involved` on N uniform points with a thin shell of computed ones (as the
//! active particles of a blast wave), timed: a target for `perf`.
//!
//! `cargo run --profile quick -p sphkit-core --example select_profile -- [N] [reps]`

#[path = "common/rng.rs"]
mod rng;

use sphkit_core::domain::select::involved;
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).map_or(110_592, |s| s.parse::<f64>().unwrap() as usize);
    let reps: usize = args.get(2).map_or(20, |s| s.parse().unwrap());
    let mut next = rng::uniform(42);
    let pos: Vec<[f64; 3]> = (0..n).map(|_| [next(), next(), next()]).collect();
    let spacing = (1.0 / n as f64).cbrt();
    // supports of about 2.4 spacings, larger inside the shell's radius
    let r = |x: &[f64; 3]| ((0..3).map(|a| (x[a] - 0.5) * (x[a] - 0.5)).sum::<f64>()).sqrt();
    let h: Vec<f64> =
        pos.iter().map(|x| 2.4 * spacing * if r(x) < 0.3 { 1.6 } else { 1.0 }).collect();
    let computed: Vec<bool> = pos.iter().map(|x| (r(x) - 0.3).abs() < 0.004).collect();
    let count = computed.iter().filter(|&&c| c).count();
    let reach: Vec<f64> = h.iter().map(|h| 1.3 * h).collect();
    for (name, scatter) in [("density", None), ("force", Some(&h[..]))] {
        let gather = if scatter.is_some() { &h } else { &reach };
        let t0 = Instant::now();
        let mut kept = 0;
        for _ in 0..reps {
            kept = involved(&pos, &computed, gather, scatter, Some([1.0; 3])).unwrap().len();
        }
        let ms = t0.elapsed().as_secs_f64() * 1e3 / reps as f64;
        println!("{name}: n={n} computed {count} kept {kept}: {ms:.3} ms");
    }
}
