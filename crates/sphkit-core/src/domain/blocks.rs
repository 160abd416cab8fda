//! The parts of individual time steps that a domain of a decomposed run computes for its own
//! particles (the scheduler itself, on integers, is `sphkit.mpi.blocks`): the drift of the
//! predictions, kicks of the particles whose step begins or ends, and the limiter's walk at a
//! segment's start. Each is the serial scheduler's own function ([`crate::integrate::blocks`]),
//! so a particle gets the same bits on any number of ranks.

use super::{invert, put_back, take, tree_of, Domain};
use crate::error::Result;
use crate::hydro::force::BinLimiter;
use crate::hydro::HydroOptions;
use crate::integrate::blocks::{drift_predicted, limiter_walk, DriftRates, Predicted, SPREAD};
use crate::integrate::leapfrog::kick_block_particle;
use crate::kernel::KernelKind;
use crate::space::Periodic;
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicU8, Ordering};

/// Drift a domain's particles by `dt`: positions, the predicted v and u, and rho, h from div v
/// (the serial [`drift_predicted`]).
pub fn drift<const D: usize>(
    pos: &mut [[f64; D]],
    predicted: Predicted<'_, D>,
    rates: DriftRates<'_, D>,
    dt: f64,
    boxsize: Option<[f64; D]>,
) -> Result<()> {
    let periodic = boxsize.map(Periodic::new).transpose()?;
    drift_predicted(pos, predicted, rates, dt, periodic.as_ref());
    Ok(())
}

/// Kick the particles `which` by their own `dt[i]` (v, u and alpha, as the serial scheduler's
/// kick of one particle); the others are left alone.
#[allow(clippy::too_many_arguments)]
pub fn kick_each<const D: usize>(
    opts: &HydroOptions,
    vel: &mut [[f64; D]],
    u: &mut [f64],
    alpha: &mut [f64],
    (acc, dudt, dalpha): (&[[f64; D]], &[f64], &[f64]),
    dt: &[f64],
    which: &[bool],
) {
    vel.par_iter_mut()
        .zip(u.par_iter_mut())
        .zip(alpha.par_iter_mut())
        .enumerate()
        .filter(|(i, _)| which[*i])
        .for_each(|(i, ((v, u), a))| {
            kick_block_particle(opts, v, u, a, (&acc[i], dudt[i], dalpha[i]), dt[i]);
        });
}

/// What the limiter's walk finds, in the domain's order.
pub struct LimitPass {
    /// Each owned particle's deepest neighbour bin (zero for the halo copies).
    pub deepest: Vec<u8>,
    /// The bins the owned particles ask each particle for (halo copies' requests go to their
    /// owners, who take the largest).
    pub need: Vec<u8>,
    /// With `hot`: the particles that are not hot but have a hot neighbour (else empty).
    pub adjacent: Vec<bool>,
}

/// The limiter's walk at a segment's start (the serial `limit_bins`): each owned particle's
/// deepest neighbour bin within its own support and the bins it asks its neighbours for; with
/// `hot` (the hot bin's particles), the flags of their other neighbours.
pub fn limit_pass<const D: usize>(
    kernel: KernelKind,
    d: &Domain<'_, D>,
    h: &[f64],
    bins: &[u8],
    hot: Option<&[bool]>,
) -> Result<LimitPass> {
    let (tree, perm) = tree_of(d)?;
    let n = perm.len();
    let (h_t, bins_t, owned_t) = (take(h, &perm), take(bins, &perm), take(d.owned, &perm));
    let hot_t = hot.map(|h| take(h, &perm));
    let need: Vec<AtomicU8> = (0..n).map(|_| AtomicU8::new(0)).collect();
    let flags: Vec<AtomicBool> = match hot {
        Some(_) => (0..n).map(|_| AtomicBool::new(false)).collect(),
        None => Vec::new(),
    };
    let limiter = BinLimiter {
        bins: &bins_t,
        need: &need,
        spread: SPREAD,
        hot: hot_t.as_deref(),
        adjacent: hot.map(|_| &flags[..]),
    };
    let deepest_t = limiter_walk(&tree, &h_t, kernel.support(), &limiter, Some(&owned_t));
    let inverse = invert(&perm);
    let deepest = put_back(&inverse, |t| deepest_t[t]);
    let asked = put_back(&inverse, |t| need[t].load(Ordering::Relaxed));
    let adjacent = match hot {
        Some(_) => put_back(&inverse, |t| flags[t].load(Ordering::Relaxed)),
        None => Vec::new(),
    };
    Ok(LimitPass { deepest, need: asked, adjacent })
}
