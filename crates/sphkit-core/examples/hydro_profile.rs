//! The 3D Sedov blast on an n^3 lattice with individual time steps and total-energy kicks,
//! timed: a target for `perf` and for A/B comparisons of the loops (a checksum of the final
//! state shows whether a change kept the results bit for bit).
//!
//! `cargo run --profile profiling -p sphkit-core --example hydro_profile -- [n] [t_end] [global|ind] [from]`
//!
//! `global`: the core's default scheme (global steps); anything else: individual steps with
//! total-energy kicks. With `from`, the run goes to t = `from` first and only the rest to
//! `t_end` is timed and counted (late sub-steps, whose active particles are the shell's).
//!
//! Set-up as `sphkit.problems.sedov(dim=3, n)`: rho = 1 in the periodic unit box, E = 1 with
//! cubic-spline weights over 2.5 lattice spacings about the centre, P = 1e-6 elsewhere.
//! `RAYON_NUM_THREADS` picks the threads.

use sphkit_core::hydro::HydroOptions;
use sphkit_core::integrate::{InitialState, Simulation};
use sphkit_core::kernel::{CubicSpline, Kernel, KernelKind};
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).map_or(32, |s| s.parse().unwrap());
    let t_end: f64 = args.get(2).map_or(0.1, |s| s.parse().unwrap());
    let global = args.get(3).is_some_and(|s| s == "global");
    let dx = 1.0 / n as f64;
    let pos: Vec<[f64; 3]> = (0..n * n * n)
        .map(|k| [k % n, (k / n) % n, k / (n * n)].map(|i| (i as f64 + 0.5) * dx))
        .collect();
    // the energy's weights: the cubic spline over 2.5 lattice spacings about the centre
    let w: Vec<f64> = pos
        .iter()
        .map(|p| {
            let r2: f64 = p.iter().map(|x| (x - 0.5) * (x - 0.5)).sum();
            CubicSpline::w::<3>(r2.sqrt(), 2.5 * dx)
        })
        .collect();
    let (gamma, mass) = (5.0 / 3.0, dx * dx * dx);
    let total: f64 = w.iter().sum();
    let u: Vec<f64> = w.iter().map(|wi| 1e-6 / (gamma - 1.0) + wi / (total * mass)).collect();
    let vel = vec![[0.0; 3]; pos.len()];
    let masses = vec![mass; pos.len()];
    let init = InitialState {
        pos: &pos,
        vel: &vel,
        mass: &masses,
        u: &u,
        h: None,
        boxsize: Some([1.0; 3]),
    };
    let opts = if global {
        HydroOptions::default()
    } else {
        HydroOptions {
            individual: true,
            total_energy: true,
            energy_factor: 0.0,
            ..HydroOptions::default()
        }
    };
    let mut sim = Simulation::new(init, KernelKind::CubicSpline, opts).unwrap();
    let from: f64 = args.get(4).map_or(0.0, |s| s.parse().unwrap());
    if from > 0.0 {
        sim.advance_to(from, u64::MAX).unwrap();
        sim.timing = Default::default();
        sim.updates = 0;
        sim.steps = 0;
    }
    let t0 = Instant::now();
    sim.advance_to(t_end, u64::MAX).unwrap();
    let wall = t0.elapsed().as_secs_f64();
    let d = sim.diagnostics();
    let mut hash = 0u64;
    for (x, u) in sim.pos.iter().zip(&sim.u) {
        for v in x.iter().chain(std::iter::once(u)) {
            hash = hash.rotate_left(5) ^ v.to_bits();
        }
    }
    println!(
        "n={n} t={t_end} steps {} updates {} wall {wall:.2} s  {:.2} us/update (wall x threads {})  \
         energy {:.6e}  hash {hash:016x}  timing {:?}",
        sim.steps,
        sim.updates,
        wall * rayon::current_num_threads() as f64 / sim.updates as f64 * 1e6,
        rayon::current_num_threads(),
        d.kinetic + d.internal,
        sim.timing,
    );
}
