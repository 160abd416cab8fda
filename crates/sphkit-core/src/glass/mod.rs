//! Glass initial conditions: equal-mass particles in a periodic box moved until their SPH
//! density is uniform, by displacements down the SPH density gradient (the relaxation of
//! Diehl et al. 2015, PASA 32, e048, Sec. 3, with a fixed smoothing length); then, optionally,
//! [`settle`]d into the force equilibrium of the simulation's own loops. Uniform glasses
//! only: an uneven target needs h from the target density and the target re-evaluated where
//! the particles move, which this does not do.
//!
//! One iteration: `rho_i = sum_j m W(r_ij, h)` and `grad rho_i = sum_j m F(r_ij, h) rhat_ij`
//! over the neighbours in the periodic box (h the support radius, the same for all, from the
//! mean spacing), then the displacement of [`relax`], wrapped into the box.
//! Each particle's sums run over its neighbours in tree order, so the result does not depend
//! on the number of threads.

mod settle;

pub use settle::{settle, settle_with, Settling};

use crate::error::{Result, SphError};
use crate::kernel::{with_kernel, Kernel, KernelKind};
use crate::space::Periodic;
use crate::tree::{KdTree, DEFAULT_LEAFSIZE};
use rayon::prelude::*;

/// How to relax.
#[derive(Debug, Clone, Copy)]
pub struct GlassOptions {
    /// Support radius in units of the mean spacing `(V / N)^(1/d)`.
    pub eta: f64,
    /// Most iterations.
    pub max_iter: usize,
    /// Step size: a displacement of `step * h * (relative density excess)` per iteration.
    pub step: f64,
    /// Stop when the rms relative deviation of the density from its mean is below this.
    pub tol: f64,
    /// Share of the last displacement carried into the next (heavy-ball momentum, Polyak 1964:
    /// long-wavelength errors then decay as damped waves instead of diffusing away).
    pub damping: f64,
    /// Background pressure (relative to the mean) at the first iteration.
    pub p_start: f64,
    /// Background pressure at the last iteration.
    pub p_end: f64,
}

impl Default for GlassOptions {
    fn default() -> Self {
        GlassOptions {
            eta: 2.4,
            max_iter: 300,
            step: 0.2,
            tol: 0.0,
            damping: 0.9,
            p_start: 0.1,
            p_end: 0.003,
        }
    }
}

/// The outcome of a relaxation.
#[derive(Debug, Clone)]
pub struct Glass<const D: usize> {
    /// Positions in `[0, boxsize)`.
    pub pos: Vec<[f64; D]>,
    /// Per iteration (and after the last): the rms relative density deviation ([`relax`]) or
    /// the rms force residual ([`settle`]).
    pub history: Vec<f64>,
}

/// Relax `pos` (in `[0, boxsize)`, equal masses) towards a uniform density.
pub fn relax<K: Kernel, const D: usize>(
    pos: &[[f64; D]],
    boxsize: [f64; D],
    opts: &GlassOptions,
) -> Result<Glass<D>> {
    let n = pos.len();
    if n < 2 {
        return Err(SphError::invalid("n", "a glass needs at least 2 particles"));
    }
    if !(opts.eta > 0.0
        && opts.step > 0.0
        && opts.tol >= 0.0
        && opts.p_start > 0.0
        && opts.p_end > 0.0)
    {
        return Err(SphError::invalid(
            "options",
            "eta, step, p_start and p_end must be > 0, tol >= 0",
        ));
    }
    let periodic = Periodic::new(boxsize)?;
    let volume: f64 = boxsize.iter().product();
    let spacing = (volume / n as f64).powf(1.0 / D as f64);
    let h = opts.eta * spacing;
    if boxsize.iter().any(|&l| K::SUPPORT * h > 0.5 * l) {
        return Err(SphError::invalid(
            "n",
            format!(
                "too few particles for a glass: the kernel support {h:.3} exceeds half the box"
            ),
        ));
    }
    let mass = 1.0 / n as f64; // mean density 1 / volume
    let rho_mean = 1.0 / volume;
    let mut pos = pos.to_vec();
    let mut history = Vec::new();
    let mut velocity = vec![[0.0; D]; n];
    for it in 0..=opts.max_iter {
        let tree = KdTree::new(&pos, Some(boxsize), DEFAULT_LEAFSIZE)?;
        let perm = tree.permutation();
        velocity = perm.iter().map(|&p| velocity[p as usize]).collect();
        // rho_i = sum_j m W(r_ij, h)
        let rho: Vec<f64> = (0..n)
            .into_par_iter()
            .map_init(Vec::new, |stack, i| {
                let mut rho = 0.0;
                tree.for_each_pair(i, K::SUPPORT * h, stack, |p| rho += mass * K::w::<D>(p.r, h));
                rho
            })
            .collect();
        // the relative excess delta_i = rho_i / s - 1 about the mean s of the rho_i (an SPH sum
        // over a uniform glass is a little off the mean density: only the scatter can go)
        let s = rho.iter().sum::<f64>() / n as f64;
        let delta: Vec<f64> = rho.iter().map(|r| r / s - 1.0).collect();
        let rms = (delta.iter().map(|d| d * d).sum::<f64>() / n as f64).sqrt();
        history.push(rms);
        pos = tree.points().to_vec();
        if rms <= opts.tol || it == opts.max_iter {
            break;
        }
        // x_i -= step h^2 sum_j m (2 p0 + delta_i + delta_j) grad_i W_ij / rho_mean: the SPH
        // pressure force (P12 eq. 64) with P / rho^2 ~ (p0 + delta) / rho_mean, as a displacement
        // a background pressure keeps particles apart where the density is already even (no
        // pairing); it falls geometrically from `p_start` to `p_end` over the iterations
        let frac = it as f64 / opts.max_iter.max(1) as f64;
        let p0 = opts.p_start * (opts.p_end / opts.p_start).powf(frac);
        let moves: Vec<[f64; D]> = (0..n)
            .into_par_iter()
            .map_init(Vec::new, |stack, i| {
                let mut g = [0.0; D];
                tree.for_each_pair(i, K::SUPPORT * h, stack, |p| {
                    if p.r > 0.0 {
                        let f =
                            mass * (2.0 * p0 + delta[i] + delta[p.j]) * K::dw::<D>(p.r, h) / p.r;
                        for a in 0..D {
                            g[a] += f * p.dx[a];
                        }
                    }
                });
                let scale = -opts.step * h * h / rho_mean;
                std::array::from_fn(|a| scale * g[a])
            })
            .collect();
        let damping = opts.damping;
        pos.par_iter_mut().zip(velocity.par_iter_mut().zip(moves.par_iter())).for_each(
            |(x, (v, m))| {
                for a in 0..D {
                    v[a] = damping * v[a] + m[a];
                    x[a] += v[a];
                }
                periodic.wrap(x);
            },
        );
    }
    Ok(Glass { pos, history })
}

/// [`relax`] with the kernel chosen at run time.
pub fn relax_with<const D: usize>(
    kernel: KernelKind,
    pos: &[[f64; D]],
    boxsize: [f64; D],
    opts: &GlassOptions,
) -> Result<Glass<D>> {
    with_kernel!(kernel, K => relax::<K, D>(pos, boxsize, opts))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::CubicSpline;

    fn jittered(n: usize, seed: u64) -> Vec<[f64; 2]> {
        // a small deterministic generator: one particle at a random place in each cell
        let mut state = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        let mut next = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut pos = Vec::new();
        for i in 0..n {
            for j in 0..n {
                pos.push([(i as f64 + next()) / n as f64, (j as f64 + next()) / n as f64]);
            }
        }
        pos
    }

    #[test]
    fn relaxation_makes_the_density_uniform() {
        let start = jittered(24, 3);
        let opts = GlassOptions { max_iter: 200, ..GlassOptions::default() };
        let g = relax::<CubicSpline, 2>(&start, [1.0, 1.0], &opts).unwrap();
        let (first, last) = (g.history[0], *g.history.last().unwrap());
        assert!(first > 0.02, "a jittered start is far from uniform: {first}");
        assert!(last < 1e-3, "rms density deviation {first} -> {last}");
        assert!(g.pos.iter().all(|x| x.iter().all(|&c| (0.0..1.0).contains(&c))));
    }

    #[test]
    fn thread_count_does_not_change_the_glass() {
        let start = jittered(16, 1);
        let opts = GlassOptions { max_iter: 20, tol: 0.0, ..GlassOptions::default() };
        let run = |threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| relax::<CubicSpline, 2>(&start, [1.0, 1.0], &opts).unwrap())
        };
        let (a, b) = (run(1), run(2));
        assert_eq!(a.pos, b.pos);
        assert_eq!(a.history, b.history);
    }

    fn settling(iterations: usize, damping: f64) -> Settling {
        Settling {
            eta: 2.4,
            iterations,
            step: 0.03,
            damping,
            formulation: crate::hydro::Formulation::DensityEnergy,
        }
    }

    #[test]
    fn settling_removes_the_forces_of_a_uniform_pressure() {
        let start = jittered(24, 5);
        let uniform =
            relax::<CubicSpline, 2>(&start, [1.0, 1.0], &GlassOptions::default()).unwrap();
        let g =
            settle::<CubicSpline, 2>(&uniform.pos, [1.0, 1.0], None, &settling(300, 0.95)).unwrap();
        let (first, last) = (g.history[0], *g.history.last().unwrap());
        assert!(first > 0.01, "a uniform-density glass is not force-free: {first}");
        assert!(last < 0.1 * first, "force residual {first} -> {last}");
        assert!(g.pos.iter().all(|x| x.iter().all(|&c| (0.0..1.0).contains(&c))));
        assert!(
            settle::<CubicSpline, 2>(&uniform.pos, [1.0, 1.0], None, &settling(1, 1.0)).is_err()
        );
    }

    #[test]
    fn bad_options_are_refused() {
        let start = jittered(4, 1);
        assert!(relax::<CubicSpline, 2>(&start, [1.0, 1.0], &GlassOptions::default()).is_err());
        let start = jittered(16, 1);
        let bad = GlassOptions { step: 0.0, ..GlassOptions::default() };
        assert!(relax::<CubicSpline, 2>(&start, [1.0, 1.0], &bad).is_err());
    }
}
