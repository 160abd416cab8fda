//! Settling a particle set into the static equilibrium of the simulation's own density and
//! force loops (a uniform density is not force-free on a disordered set).

use super::Glass;
use crate::error::{Result, SphError};
use crate::hydro::density::density_loop;
use crate::hydro::force::{force_loop, ForceInput};
use crate::hydro::{Formulation, HydroOptions};
use crate::kernel::{with_kernel, Kernel, KernelKind};
use crate::smoothing::HRhoOptions;
use crate::space::Periodic;
use crate::tree::{KdTree, DEFAULT_LEAFSIZE};
use rayon::prelude::*;

/// How [`settle`] iterates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settling {
    /// `h = eta (m / rho)^(1/d)` of the density loop.
    pub eta: f64,
    /// Iterations.
    pub iterations: usize,
    /// Displacement per iteration, `step h^2 a / c^2`.
    pub step: f64,
    /// Share of the last displacement kept, in [0, 1).
    pub damping: f64,
    /// The simulation's formulation, whose equilibrium is sought (pressure-energy SPH smooths
    /// `c2` into the pressure; the same as density-energy for a uniform glass).
    pub formulation: Formulation,
}

/// Settle a glass into the static equilibrium of the simulation's own pressure forces: a
/// uniform density is not enough, since the SPH force of a uniform pressure (grad-h form, each
/// particle's own h from the h-rho iteration) does not vanish on a disordered set, and a glass
/// that only has an even density starts to move (by 2 % of the sound speed within a sound
/// crossing of a few smoothing lengths in 2D). Each iteration: h, rho, Omega of every particle
/// (the simulation's density loop, `eta`), the accelerations of a gas `P_i = c_i^2 rho_i` with
/// each particle's own isothermal sound speed (`c2`, in the order of `pos`; all 1 if None: a
/// uniform glass; with pressure-energy SPH, `P_i = sum_j m_j c2_j W_ij`) from the simulation's
/// force loop (no viscosity or conductivity), then the
/// displacement `v <- damping v + step h^2 a / c^2`, `x <- x + v`. The positions come back in
/// the order of `pos`; `history` holds the rms of `|a| h / c^2`.
pub fn settle<K: Kernel, const D: usize>(
    pos: &[[f64; D]],
    boxsize: [f64; D],
    c2: Option<&[f64]>,
    o: &Settling,
) -> Result<Glass<D>> {
    let Settling { eta, iterations, step, damping, formulation } = *o;
    let n = pos.len();
    if n < 2 || !(eta > 0.0 && step > 0.0 && (0.0..1.0).contains(&damping)) {
        return Err(SphError::invalid(
            "options",
            "settling needs 2 particles or more, eta > 0, step > 0 and 0 <= damping < 1",
        ));
    }
    let mut c2 = match c2 {
        Some(c) if c.len() != n => {
            return Err(SphError::invalid("c2", format!("needs {n} values, got {}", c.len())))
        }
        Some(c) if !c.iter().all(|&v| v.is_finite() && v > 0.0) => {
            return Err(SphError::invalid("c2", "must be finite and > 0"))
        }
        Some(c) => c.to_vec(),
        None => vec![1.0; n],
    };
    let periodic = Periodic::new(boxsize)?;
    let volume: f64 = boxsize.iter().product();
    let spacing = (volume / n as f64).powf(1.0 / D as f64);
    let mass = vec![1.0 / n as f64; n];
    let still = vec![[0.0; D]; n];
    let (unit, no_alpha) = (vec![1.0; n], vec![0.0; n]);
    let hopts = HRhoOptions { eta, tol: 1e-6, max_iter: 100 };
    // gamma = 2 makes u = c2 the isothermal gas P = c2 rho of both formulations
    let fopts = HydroOptions { alpha_u: 0.0, gamma: 2.0, formulation, ..HydroOptions::default() };
    let pressure_energy = formulation == Formulation::PressureEnergy;
    let mut pos = pos.to_vec();
    let mut h = vec![eta * spacing; n];
    let mut velocity = vec![[0.0; D]; n];
    let mut index: Vec<usize> = (0..n).collect();
    let mut history = Vec::new();
    for it in 0..=iterations {
        let tree = KdTree::new(&pos, Some(boxsize), DEFAULT_LEAFSIZE)?;
        let perm = tree.permutation();
        velocity = perm.iter().map(|&p| velocity[p as usize]).collect();
        h = perm.iter().map(|&p| h[p as usize]).collect();
        c2 = perm.iter().map(|&p| c2[p as usize]).collect();
        index = perm.iter().map(|&p| index[p as usize]).collect();
        pos = tree.points().to_vec();
        let u_smoothed = pressure_energy.then_some(&c2[..]);
        let dens = density_loop::<K, D>(&tree, &mass, &still, u_smoothed, &h, &hopts, None, None);
        h = dens.iter().map(|d| d.h).collect();
        let rho: Vec<f64> = dens.iter().map(|d| d.rho).collect();
        let omega: Vec<f64> = dens.iter().map(|d| d.omega).collect();
        let support: Vec<f64> = h.iter().map(|&h| K::SUPPORT * h).collect();
        let reach = tree.node_max(&support);
        let smoothed: Vec<_> = dens.iter().map(|d| d.smoothed).collect();
        // P_i = c_i^2 rho_i, or sum_j m_j c2_j W_ij
        let pressure: Vec<f64> = if pressure_energy {
            smoothed.iter().map(|s| s.energy).collect()
        } else {
            rho.iter().zip(&c2).map(|(r, c)| r * c).collect()
        };
        let input = ForceInput {
            mass: &mass,
            vel: &still,
            u: &c2,
            h: &h,
            rho: &rho,
            omega: &omega,
            pressure: &pressure,
            smoothed: pressure_energy.then_some(&smoothed[..]),
            sound: &unit,
            alpha: &no_alpha,
        };
        let acc = force_loop::<K, D>(&tree, &input, &fopts, &reach, None, None, None, None).0;
        let residual = (0..n)
            .map(|i| acc[i].acc.iter().map(|a| a * a).sum::<f64>() * (h[i] / c2[i]).powi(2))
            .sum::<f64>();
        history.push((residual / n as f64).sqrt());
        if it == iterations {
            break;
        }
        pos.par_iter_mut()
            .zip(velocity.par_iter_mut())
            .zip(acc.par_iter().zip(h.par_iter().zip(c2.par_iter())))
            .for_each(|((x, v), (f, (&h, &c2)))| {
                for a in 0..D {
                    v[a] = damping * v[a] + step * h * h * f.acc[a] / c2;
                    x[a] += v[a];
                }
                periodic.wrap(x);
            });
    }
    // back in the caller's order
    let mut out = vec![[0.0; D]; n];
    for (slot, &i) in index.iter().enumerate() {
        out[i] = pos[slot];
    }
    Ok(Glass { pos: out, history })
}

/// [`settle`] with the kernel chosen at run time.
pub fn settle_with<const D: usize>(
    kernel: KernelKind,
    pos: &[[f64; D]],
    boxsize: [f64; D],
    c2: Option<&[f64]>,
    o: &Settling,
) -> Result<Glass<D>> {
    with_kernel!(kernel, K => settle::<K, D>(pos, boxsize, c2, o))
}
