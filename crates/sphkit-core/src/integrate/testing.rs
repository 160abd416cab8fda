//! Set-ups shared by the integrator's unit tests.

use super::{InitialState, Simulation};
use crate::hydro::HydroOptions;
use crate::kernel::KernelKind;

/// An `n x n` lattice at rest in the periodic unit square, equal masses, cubic spline, particle
/// k at `x` with internal energy `u(k, x)`.
pub fn lattice_2d(
    n: usize,
    u: impl Fn(usize, [f64; 2]) -> f64,
    opts: HydroOptions,
) -> Simulation<2> {
    let pos: Vec<[f64; 2]> = (0..n * n)
        .map(|k| [((k % n) as f64 + 0.5) / n as f64, ((k / n) as f64 + 0.5) / n as f64])
        .collect();
    let vel = vec![[0.0; 2]; pos.len()];
    let mass = vec![1.0 / (n * n) as f64; pos.len()];
    let u: Vec<f64> = pos.iter().enumerate().map(|(k, &x)| u(k, x)).collect();
    let init =
        InitialState { pos: &pos, vel: &vel, mass: &mass, u: &u, h: None, boxsize: Some([1.0; 2]) };
    Simulation::new(init, KernelKind::CubicSpline, opts).unwrap()
}
