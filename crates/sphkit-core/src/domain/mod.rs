//! One domain of a decomposed run: the particles a rank owns plus the halo copies of other
//! ranks' particles it needs, as plain arrays. The passes here compute the owned particles only
//! (the halo copies are neighbours), with every sum over a particle's neighbours in the order of
//! their global ids, so a particle gets the same bits whichever domain computes it and whatever
//! else that domain holds. No MPI here: the caller (`sphkit.mpi`, mpi4py) moves the arrays.
//!
//! A step of the kick-drift-kick leapfrog with a global time step, per domain: [`kick`],
//! [`drift`], the halo of positions and predicted v, u; [`density_pass`]; the halo of the
//! densities; [`force_pass`]; [`kick`]; [`timesteps`] (the global step is their minimum).
//! Individual time steps use the same passes on the active particles, with the parts in
//! [`blocks`] (the drift of the predictions, kicks of chosen particles, the limiter's walk).

pub mod blocks;
pub mod select;

use crate::error::{Result, SphError};
use crate::hydro::density::{density_loop, DensityOut};
use crate::hydro::derived;
use crate::hydro::exchange::Exchange;
use crate::hydro::force::{force_loop, BinLimiter, ForceInput};
use crate::hydro::pressure_energy::Smoothed;
use crate::hydro::viscosity::switch_rate;
use crate::hydro::{Formulation, HydroOptions, Switch};
use crate::integrate::leapfrog::{kick_all, KickRates};
use crate::integrate::timestep::{particle_timestep, StepInput};
use crate::kernel::{with_kernel, KernelKind};

use crate::smoothing::HRhoOptions;
use crate::space::Periodic;
use crate::tree::{KdTree, DEFAULT_LEAFSIZE};
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicU8};

/// A domain's particles (owned first or not: `owned` says which), in any order.
pub struct Domain<'a, const D: usize> {
    /// Positions (halo copies carry their owners' exact coordinates).
    pub pos: &'a [[f64; D]],
    /// Masses.
    pub mass: &'a [f64],
    /// Global ids: unique over the whole run; the order of every neighbour sum.
    pub id: &'a [u32],
    /// Which particles this domain computes.
    pub owned: &'a [bool],
    /// Periodic box lengths (positions in `[0, L)`), or None.
    pub boxsize: Option<[f64; D]>,
}

/// The density pass's results, in the domain's order (the halo copies' entries are zero).
#[derive(Debug, Clone, Default)]
pub struct DensityPass {
    /// Smoothing lengths.
    pub h: Vec<f64>,
    /// Densities.
    pub rho: Vec<f64>,
    /// Grad-h terms.
    pub omega: Vec<f64>,
    /// Velocity divergences.
    pub div_v: Vec<f64>,
    /// Magnitudes of the velocity curl.
    pub curl_v: Vec<f64>,
    /// Neighbour counts.
    pub neighbours: Vec<u32>,
    /// Pressure-energy SPH's smoothed energy densities.
    pub smoothed: Vec<Smoothed>,
    /// Viscosity parameters after the Cullen & Dehnen switch (else unchanged).
    pub alpha: Vec<f64>,
    /// The largest radius each particle searched: its domain's halo must hold every particle
    /// within it.
    pub searched: Vec<f64>,
}

/// The force pass's results, in the domain's order (the halo copies' entries are zero).
#[derive(Debug, Clone, Default)]
pub struct ForcePass<const D: usize> {
    /// Accelerations.
    pub acc: Vec<[f64; D]>,
    /// du/dt.
    pub dudt: Vec<f64>,
    /// de/dt = du/dt + v . a (total-energy kicks of the global step).
    pub dedt: Vec<f64>,
    /// Largest signal velocities.
    pub v_sig: Vec<f64>,
    /// d alpha / dt of the Morris & Monaghan switch (else zero).
    pub dalpha: Vec<f64>,
    /// Pressures the forces used.
    pub pressure: Vec<f64>,
    /// Sound speeds the forces used.
    pub sound: Vec<f64>,
    /// Individual time steps: the deepest bin among each owned particle's neighbours (else
    /// empty).
    pub deepest: Vec<u8>,
    /// ... the bin each particle is asked for by the owned ones (halo copies' requests go to
    /// their owners; else empty).
    pub need: Vec<u8>,
    /// ... with total-energy kicks, each owned particle's energy from the pairwise exchange
    /// (else empty).
    pub exchange: Vec<f64>,
    /// ... and the energies given to the sleeping neighbours: `(domain index of j, id of the
    /// giver i, energy per unit mass of j)`, in no particular order (the receiver sorts them).
    pub ledger: Vec<(u32, u32, f64)>,
    /// ... with hot particles ([`BinFields::hot`]): the particles that are not hot but have a
    /// hot neighbour (halo copies' flags for their owners; else empty).
    pub adjacent: Vec<bool>,
}

/// The time-bin state the force pass of individual time steps needs of every particle (owned
/// and halo), in the domain's order.
pub struct BinFields<'a> {
    /// Time bins.
    pub bins: &'a [u8],
    /// Which particles are evaluated now (on any rank).
    pub evaluated: &'a [bool],
    /// With total-energy kicks: the start of each one's current step (else None).
    pub last: Option<&'a [f64]>,
    /// The time of this evaluation.
    pub now: f64,
    /// The particles that share one bin (internal-energy block steps' hot bin; else None).
    pub hot: Option<&'a [bool]>,
}

/// What the force pass needs of every particle (owned and halo), in the domain's order.
pub struct ForceFields<'a, const D: usize> {
    /// Velocities predicted to the force time.
    pub vel: &'a [[f64; D]],
    /// Internal energies predicted.
    pub u: &'a [f64],
    /// Smoothing lengths.
    pub h: &'a [f64],
    /// Densities.
    pub rho: &'a [f64],
    /// Grad-h terms.
    pub omega: &'a [f64],
    /// Smoothed energy densities (pressure-energy SPH; else ignored).
    pub smoothed: &'a [Smoothed],
    /// Viscosity parameters.
    pub alpha: &'a [f64],
    /// Velocity divergences.
    pub div_v: &'a [f64],
    /// Magnitudes of the velocity curl.
    pub curl_v: &'a [f64],
}

/// The tree of a domain and its permutation (tree position -> domain index).
fn tree_of<const D: usize>(d: &Domain<'_, D>) -> Result<(KdTree<D>, Vec<usize>)> {
    let n = d.pos.len();
    for (name, len) in [("mass", d.mass.len()), ("id", d.id.len()), ("owned", d.owned.len())] {
        if len != n {
            return Err(SphError::invalid(name, format!("has {len} entries for {n} particles")));
        }
    }
    let tree = KdTree::new(d.pos, d.boxsize, DEFAULT_LEAFSIZE)?;
    let perm = tree.permutation().iter().map(|&p| p as usize).collect();
    Ok((tree, perm))
}

fn take<T: Copy + Send + Sync>(v: &[T], perm: &[usize]) -> Vec<T> {
    perm.par_iter().map(|&p| v[p]).collect()
}

/// The inverse of a permutation: `inverse[perm[t]] = t`.
fn invert(perm: &[usize]) -> Vec<usize> {
    let mut inverse = vec![0usize; perm.len()];
    for (t, &p) in perm.iter().enumerate() {
        inverse[p] = t;
    }
    inverse
}

/// `out[k] = f(inverse[k])`: tree order back to the domain's order.
fn put_back<T: Copy + Send>(inverse: &[usize], f: impl Fn(usize) -> T + Sync) -> Vec<T> {
    inverse.par_iter().map(|&t| f(t)).collect()
}

/// The density loop of the owned particles: the h-rho iteration from `h_prev`, div v, curl v
/// (of `vel`), the smoothed energy of `u` (pressure-energy SPH) and the Cullen & Dehnen switch
/// from `alpha` and the last `div_v`, `since[i]` ago (as the serial step does). With
/// individual time steps, "owned" is the owned particles that are active now.
#[allow(clippy::too_many_arguments)]
pub fn density_pass<const D: usize>(
    kernel: KernelKind,
    opts: &HydroOptions,
    d: &Domain<'_, D>,
    vel: &[[f64; D]],
    u: &[f64],
    h_prev: &[f64],
    alpha: &[f64],
    old_div_v: &[f64],
    since: &[f64],
) -> Result<DensityPass> {
    let (tree, perm) = tree_of(d)?;
    let hopts = HRhoOptions { eta: opts.eta, tol: opts.h_tol, max_iter: 100 };
    let (mass, id, owned) = (take(d.mass, &perm), take(d.id, &perm), take(d.owned, &perm));
    let (vel_t, u_t, h_t) = (take(vel, &perm), take(u, &perm), take(h_prev, &perm));
    let pe = opts.formulation == Formulation::PressureEnergy;
    let dens: Vec<DensityOut> = with_kernel!(kernel, K => density_loop::<K, D>(
        &tree, &mass, &vel_t, pe.then_some(&u_t[..]), &h_t, &hopts, Some(&owned), Some(&id)
    ));
    let failed: Vec<usize> =
        (0..dens.len()).filter(|&t| !dens[t].converged).map(|t| id[t] as usize).collect();
    if !failed.is_empty() {
        return Err(SphError::NotConverged {
            count: failed.len(),
            indices: failed.into_iter().take(10).collect(),
        });
    }
    // the minimum image needs every support below half the box (as the serial step checks)
    let h_new: Vec<f64> = dens.iter().map(|o| o.h).collect();
    with_kernel!(kernel, K => crate::particles::check_support_in_box(&tree, &h_new, K::SUPPORT))?;
    let alpha_t = take(alpha, &perm);
    let old_t = take(old_div_v, &perm);
    let since_t = take(since, &perm);
    let switched: Vec<f64> = (0..dens.len())
        .into_par_iter()
        .map(|t| {
            if owned[t] && opts.switch == Switch::CullenDehnen {
                derived::switched_alpha(opts, &dens[t], old_t[t], alpha_t[t], u_t[t], since_t[t])
            } else {
                alpha_t[t]
            }
        })
        .collect();
    let perm = invert(&perm);
    Ok(DensityPass {
        h: put_back(&perm, |t| dens[t].h),
        rho: put_back(&perm, |t| dens[t].rho),
        omega: put_back(&perm, |t| dens[t].omega),
        div_v: put_back(&perm, |t| dens[t].div_v),
        curl_v: put_back(&perm, |t| dens[t].curl_v),
        neighbours: put_back(&perm, |t| dens[t].neighbours),
        smoothed: put_back(&perm, |t| dens[t].smoothed),
        alpha: put_back(&perm, |t| if owned[t] { switched[t] } else { 0.0 }),
        searched: put_back(&perm, |t| dens[t].searched),
    })
}

/// The force loop of the owned particles over pairs with `r < max(h_i, h_j)`: every particle's
/// pressure and sound speed from its fields, then accelerations, du/dt, signal velocities and
/// the Morris & Monaghan switch's rate. With `bins` (individual time steps), the limiter's
/// neighbour bins and requests and, with total-energy kicks, the pairwise energy exchange.
pub fn force_pass<const D: usize>(
    kernel: KernelKind,
    opts: &HydroOptions,
    d: &Domain<'_, D>,
    f: &ForceFields<'_, D>,
    bins: Option<&BinFields<'_>>,
) -> Result<ForcePass<D>> {
    let (tree, perm) = tree_of(d)?;
    let (mass, id, owned) = (take(d.mass, &perm), take(d.id, &perm), take(d.owned, &perm));
    let (vel, u, h) = (take(f.vel, &perm), take(f.u, &perm), take(f.h, &perm));
    let (rho, omega, smoothed) =
        (take(f.rho, &perm), take(f.omega, &perm), take(f.smoothed, &perm));
    let (alpha, div_v, curl_v) =
        (take(f.alpha, &perm), take(f.div_v, &perm), take(f.curl_v, &perm));
    let n = perm.len();
    let (mut pressure, mut sound) = (vec![0.0; n], vec![0.0; n]);
    derived::pressures(opts, &rho, &u, &smoothed, &mut pressure, &mut sound);
    let alpha_eff = derived::effective_alpha(opts, &alpha, &div_v, &curl_v, &sound, &h);
    let pe = opts.formulation == Formulation::PressureEnergy;
    let out = with_kernel!(kernel, K => {
        let support_h: Vec<f64> = h.par_iter().map(|h| K::SUPPORT * h).collect();
        let node_reach = tree.node_max(&support_h);
        let input = ForceInput {
            mass: &mass,
            vel: &vel,
            u: &u,
            h: &h,
            rho: &rho,
            omega: &omega,
            pressure: &pressure,
            smoothed: pe.then_some(&smoothed[..]),
            sound: &sound,
            alpha: &alpha_eff,
        };
        let bin_t = bins.map(|b| take(b.bins, &perm));
        let need: Vec<AtomicU8> = match bins {
            Some(_) => (0..n).map(|_| AtomicU8::new(0)).collect(),
            None => Vec::new(),
        };
        let hot_t = bins.and_then(|b| b.hot).map(|h| take(h, &perm));
        let adjacent: Vec<AtomicBool> = match hot_t {
            Some(_) => (0..n).map(|_| AtomicBool::new(false)).collect(),
            None => Vec::new(),
        };
        let limiter = bin_t.as_ref().map(|b| BinLimiter {
            bins: b,
            need: &need,
            spread: crate::integrate::blocks::SPREAD,
            hot: hot_t.as_deref(),
            adjacent: hot_t.as_ref().map(|_| &adjacent[..]),
        });
        let evaluated = bins.map(|b| take(b.evaluated, &perm));
        let last = bins.and_then(|b| b.last.map(|l| (take(l, &perm), b.now)));
        let exchange = last.as_ref().map(|(last, now)| Exchange {
            last,
            now: *now,
            evaluated: evaluated.as_deref(),
        });
        let (out, ledger) = force_loop::<K, D>(
            &tree, &input, opts, &node_reach, Some(&owned), limiter.as_ref(), Some(&id),
            exchange.as_ref(),
        );
        let need: Vec<u8> = need.into_iter().map(AtomicU8::into_inner).collect();
        let adjacent: Vec<bool> = adjacent.into_iter().map(AtomicBool::into_inner).collect();
        (out, ledger, need, adjacent)
    });
    let (out, ledger, need, adjacent) = out;
    // tree positions to the domain's order; the giver by its id
    let ledger = ledger
        .into_iter()
        .flatten()
        .map(|e| (perm[e.j as usize] as u32, id[e.i as usize], e.de))
        .collect();
    let perm = invert(&perm);
    let blocks = bins.is_some();
    let with_exchange = bins.is_some_and(|b| b.last.is_some());
    Ok(ForcePass {
        acc: put_back(&perm, |t| out[t].acc),
        dudt: put_back(&perm, |t| out[t].dudt),
        // (as the serial force evaluation)
        dedt: put_back(&perm, |t| {
            out[t].dudt + (0..D).map(|a| vel[t][a] * out[t].acc[a]).sum::<f64>()
        }),
        v_sig: put_back(&perm, |t| out[t].v_sig),
        dalpha: put_back(&perm, |t| {
            if owned[t] {
                switch_rate(opts, alpha[t], div_v[t], sound[t], h[t])
            } else {
                0.0
            }
        }),
        pressure: put_back(&perm, |t| pressure[t]),
        sound: put_back(&perm, |t| sound[t]),
        deepest: if blocks { put_back(&perm, |t| out[t].deepest) } else { Vec::new() },
        need: if blocks { put_back(&perm, |t| need[t]) } else { Vec::new() },
        exchange: if with_exchange { put_back(&perm, |t| out[t].exchange) } else { Vec::new() },
        ledger,
        adjacent: if adjacent.is_empty() { adjacent } else { put_back(&perm, |t| adjacent[t]) },
    })
}

/// Pressures and sound speeds from the densities and energies (the force pass's, for the
/// particles it is not given).
pub fn eos(
    opts: &HydroOptions,
    rho: &[f64],
    u: &[f64],
    smoothed: &[Smoothed],
) -> (Vec<f64>, Vec<f64>) {
    let n = rho.len();
    let (mut pressure, mut sound) = (vec![0.0; n], vec![0.0; n]);
    derived::pressures(opts, rho, u, smoothed, &mut pressure, &mut sound);
    (pressure, sound)
}

/// Half a kick (the serial leapfrog's `kick`): `v += dt a`, `u += dt du/dt` (or with
/// total-energy kicks `e = u + v^2/2 += dt de/dt`), alpha of the Morris & Monaghan switch.
pub fn kick<const D: usize>(
    opts: &HydroOptions,
    vel: &mut [[f64; D]],
    u: &mut [f64],
    alpha: &mut [f64],
    rates: KickRates<'_, D>,
    dt: f64,
) {
    kick_all(opts, vel, u, alpha, rates, dt);
}

/// The drift `x += dt v`, wrapped into a periodic box.
pub fn drift<const D: usize>(
    pos: &mut [[f64; D]],
    vel: &[[f64; D]],
    dt: f64,
    boxsize: Option<[f64; D]>,
) -> Result<()> {
    let periodic = boxsize.map(Periodic::new).transpose()?;
    pos.par_iter_mut().zip(vel.par_iter()).for_each(|(x, v)| {
        for a in 0..D {
            x[a] += dt * v[a];
        }
        if let Some(p) = &periodic {
            p.wrap(x);
        }
    });
    Ok(())
}

/// Each particle's own time step (the serial code's criteria), with the energy criterion's
/// floor `u_floor`.
pub fn timesteps<const D: usize>(
    opts: &HydroOptions,
    h: &[f64],
    v_sig: &[f64],
    acc: &[[f64; D]],
    u: &[f64],
    dudt: &[f64],
    u_floor: f64,
) -> Vec<f64> {
    (0..h.len())
        .into_par_iter()
        .map(|i| {
            let p = StepInput { h: h[i], v_sig: v_sig[i], acc: acc[i], u: u[i], dudt: dudt[i] };
            particle_timestep(opts, &p, u_floor)
        })
        .collect()
}

#[cfg(test)]
mod tests;
