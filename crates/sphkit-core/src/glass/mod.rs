//! Glass initial conditions: equal-mass particles in a periodic box moved until their SPH
//! density is uniform, by displacements down the SPH density gradient (the relaxation of
//! Diehl et al. 2015, PASA 32, e048, Sec. 3, with a fixed smoothing length); then, optionally,
//! [`settle`]d into the force equilibrium of the simulation's own loops.
//!
//! One iteration: `rho_i = sum_j m W(r_ij, h)` and `grad rho_i = sum_j m F(r_ij, h) rhat_ij`
//! over the neighbours in the periodic box (h the support radius, the same for all, from the
//! mean spacing), then the displacement of [`relax`], wrapped into the box.
//! Each particle's sums run over its neighbours in tree order, so the result does not depend
//! on the number of threads.
//!
//! Towards an uneven target density rho_t ([`relax_towards`]): each particle's h from its
//! target, `h_i = eta (m / rho_t,i)^(1/d)`, the excess `rho_i / rho_t,i` (about its mean), and
//! the displacement of a gas whose pressure is uniform where the density meets the target.
//! Within a call each particle's target follows it to first order (its value and gradient
//! where it started); the caller evaluates them afresh where the particles have gone and calls
//! again (`sphkit.ics.glass(..., density=f)`).

mod settle;
mod target;

pub use settle::{settle, settle_with, Settling};

use crate::error::{Result, SphError};
use crate::kernel::{with_kernel, Kernel, KernelKind};
use crate::space::Periodic;
use crate::tree::{KdTree, DEFAULT_LEAFSIZE};
use rayon::prelude::*;
use target::Target;

/// The longest move towards a target in one iteration, in units of the particle's spacing.
const MAX_MOVE: f64 = 0.05;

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
    relax_towards::<K, D>(pos, boxsize, None, opts)
}

/// Relax `pos` (in `[0, boxsize)`, equal masses) towards a target density, given by its
/// values and gradients at the particles (in the order of `pos`, any scale: normalised to the
/// box's mass), or towards a uniform density (`None`: [`relax`], whose bits this keeps).
/// Returns the positions in tree order; the history holds the rms of `rho_i / rho_t,i` about
/// its mean.
pub fn relax_towards<K: Kernel, const D: usize>(
    pos: &[[f64; D]],
    boxsize: [f64; D],
    target: Option<(&[f64], &[[f64; D]])>,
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
    let mut target = target.map(|(v, g)| Target::new(v, g)).transpose()?;
    if target.as_ref().is_some_and(|t| t.len() != n) {
        return Err(SphError::invalid("target", format!("needs one value per particle ({n})")));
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
    // h_i = eta (m / rho_t,i)^(1/d): the uniform glass's h where rho_t = rho_mean
    let h_of = |rho_t: f64| opts.eta * (mass / rho_t).powf(1.0 / D as f64);
    if let Some(t) = &target {
        let h_max = t.densities(mass, volume).iter().map(|&v| h_of(v)).fold(0.0, f64::max);
        if boxsize.iter().any(|&l| K::SUPPORT * h_max > 0.5 * l) {
            return Err(SphError::invalid(
                "target",
                format!("too uneven for this glass: the support {h_max:.3} exceeds half the box"),
            ));
        }
    }
    // where |dW/dr| peaks (q = 1/3 for the cubic spline), found on a grid of q
    let q_steep = (1..1000)
        .map(|k| k as f64 / 1000.0 * K::SUPPORT)
        .max_by(|&a, &b| K::dw::<D>(a, 1.0).abs().total_cmp(&K::dw::<D>(b, 1.0).abs()))
        .unwrap_or(0.0);
    let mut pos = pos.to_vec();
    let mut history = Vec::new();
    let mut velocity = vec![[0.0; D]; n];
    for it in 0..=opts.max_iter {
        let tree = KdTree::new(&pos, Some(boxsize), DEFAULT_LEAFSIZE)?;
        let perm = tree.permutation();
        velocity = perm.iter().map(|&p| velocity[p as usize]).collect();
        if let Some(t) = target.as_mut() {
            t.permute(perm);
        }
        let rho_t = target.as_ref().map(|t| t.densities(mass, volume));
        let rho_t = rho_t.as_deref();
        let hs: Vec<f64> = rho_t.map_or_else(Vec::new, |t| t.iter().map(|&v| h_of(v)).collect());
        let h_i = |i: usize| if hs.is_empty() { h } else { hs[i] };
        let reach = K::SUPPORT * hs.iter().copied().fold(h, f64::max);
        // rho_i = sum_j m W(r_ij, h_i)
        let rho: Vec<f64> = (0..n)
            .into_par_iter()
            .map_init(Vec::new, |stack, i| {
                let (mut rho, hi) = (0.0, h_i(i));
                tree.for_each_pair(i, K::SUPPORT * hi, stack, |p| rho += mass * K::w::<D>(p.r, hi));
                rho
            })
            .collect();
        // the relative excess delta_i = x_i / s - 1 of x_i = rho_i / rho_t,i (rho_i where
        // uniform) about the mean s of the x_i (an SPH sum over a uniform glass is a little off
        // the mean density: only the scatter can go)
        let x: Vec<f64> = match rho_t {
            None => rho,
            Some(t) => rho.iter().zip(t).map(|(r, t)| r / t).collect(),
        };
        let s = x.iter().sum::<f64>() / n as f64;
        let delta: Vec<f64> = x.iter().map(|r| r / s - 1.0).collect();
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
        // the kernel's gradient held at its steepest inside that radius (Thomas & Couchman
        // 1992, MNRAS 257, 11): a repulsive core, so that no two particles pair up on the long
        // moves towards a target
        let core = |r: f64, h: f64| K::dw::<D>(r.max(q_steep * h), h);
        // towards rho_t: x_i -= step h_i^2 rho_t,i sum_j m (A_i + A_j) grad_i W_ij with
        // A = (p0 + delta) / rho_t^2 and the mean of the two kernels' gradients (Monaghan 1992,
        // eq. 3.6 with P / rho^2 = A): to first order the force of P = p0 + (1 + 2 p0) delta,
        // none from p0 alone (a uniform background pressure pushes nobody down the target's
        // gradient); the uniform case above where rho_t = rho_mean. A deficit counts only down
        // to -p0 / 2: a negative pressure pulled pairs together (the tensile instability)
        let a: Vec<f64> = rho_t.map_or_else(Vec::new, |t| {
            (0..n).map(|i| (p0 + delta[i].max(-0.5 * p0)) / (t[i] * t[i])).collect()
        });
        let moves: Vec<[f64; D]> = (0..n)
            .into_par_iter()
            .map_init(Vec::new, |stack, i| {
                let mut g = [0.0; D];
                let hi = h_i(i);
                tree.for_each_pair(i, reach, stack, |p| {
                    let hj = h_i(p.j);
                    if p.r <= 0.0 || p.r >= K::SUPPORT * hi.max(hj) {
                        return;
                    }
                    let f = if hs.is_empty() {
                        mass * (2.0 * p0 + delta[i] + delta[p.j]) * K::dw::<D>(p.r, h) / p.r
                    } else {
                        let dw = 0.5 * (core(p.r, hi) + core(p.r, hj));
                        mass * (a[i] + a[p.j]) * dw / p.r
                    };
                    for a in 0..D {
                        g[a] += f * p.dx[a];
                    }
                });
                let scale = match rho_t {
                    None => -opts.step * h * h / rho_mean,
                    Some(t) => -opts.step * hi * hi * t[i],
                };
                std::array::from_fn(|a| scale * g[a])
            })
            .collect();
        let damping = opts.damping;
        // towards a target no particle moves more than MAX_MOVE of its spacing h_i / eta in an
        // iteration (128^2 particles blew up on their first long moves without it)
        let cap =
            |i: usize| if hs.is_empty() { f64::INFINITY } else { MAX_MOVE * hs[i] / opts.eta };
        pos.par_iter_mut().zip(velocity.par_iter_mut().zip(moves.par_iter())).enumerate().for_each(
            |(i, (x, (v, m)))| {
                for a in 0..D {
                    v[a] = damping * v[a] + m[a];
                }
                let (v2, c) = (v.iter().map(|w| w * w).sum::<f64>(), cap(i));
                if v2 > c * c {
                    let f = c / v2.sqrt();
                    v.iter_mut().for_each(|w| *w *= f);
                }
                for a in 0..D {
                    x[a] += v[a];
                }
                periodic.wrap(x);
            },
        );
        if let Some(t) = target.as_mut() {
            t.advance(&velocity);
        }
    }
    Ok(Glass { pos, history })
}

/// [`relax_towards`] with the kernel chosen at run time.
pub fn relax_with<const D: usize>(
    kernel: KernelKind,
    pos: &[[f64; D]],
    boxsize: [f64; D],
    target: Option<(&[f64], &[[f64; D]])>,
    opts: &GlassOptions,
) -> Result<Glass<D>> {
    with_kernel!(kernel, K => relax_towards::<K, D>(pos, boxsize, target, opts))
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
    fn relaxation_towards_a_target_follows_it() {
        let target = |x: &[f64; 2]| 1.0 + 0.5 * (2.0 * std::f64::consts::PI * x[0]).sin();
        let uniform =
            relax::<CubicSpline, 2>(&jittered(24, 3), [1.0, 1.0], &GlassOptions::default());
        let mut pos = uniform.unwrap().pos;
        let mut history = Vec::new();
        for round in 0..12 {
            // the targets where the particles are now, as `sphkit.ics.glass` evaluates them,
            // and its falling background pressure
            let p0 = 0.3 * (0.01f64).powf(round as f64 / 11.0);
            let opts = GlassOptions {
                max_iter: 40,
                step: 0.15,
                p_start: p0,
                p_end: p0,
                ..GlassOptions::default()
            };
            let t: Vec<f64> = pos.iter().map(target).collect();
            let k = 2.0 * std::f64::consts::PI;
            let grad: Vec<[f64; 2]> =
                pos.iter().map(|x| [0.5 * k * (k * x[0]).cos(), 0.0]).collect();
            let g = relax_towards::<CubicSpline, 2>(&pos, [1.0, 1.0], Some((&t, &grad)), &opts)
                .unwrap();
            history.push((g.history[0], *g.history.last().unwrap()));
            pos = g.pos;
        }
        // the uniform glass is 0.39 off the target (rms about the mean); measured after the
        // rounds: 3.6e-4
        let (first, last) = (history[0].0, history.last().unwrap().1);
        eprintln!("glass 24^2 towards 1 + 0.5 sin(2 pi x): rms {first:.2e} -> {last:.2e}");
        assert!(first > 0.3 && last < 1e-3, "rms of rho / rho_t about its mean: {history:?}");
        let opts = GlassOptions::default();
        let bad =
            relax_towards::<CubicSpline, 2>(&pos, [1.0, 1.0], Some((&[1.0], &[[0.0; 2]])), &opts);
        assert!(bad.is_err());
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
