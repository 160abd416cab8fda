//! Individual (block, power-of-two) time steps: each particle sits in a time bin `k`, its step
//! `Delta / 2^k` of the segment `Delta` between two synchronisation times (the output times);
//! only the particles whose step ends get densities, forces and kicks (Gadget-2: Springel 2005,
//! MNRAS 364, 1105, Sec. 5; SWIFT: Schaller et al. 2024, MNRAS 530, 2378, Sec. 5.2).
//!
//! A segment is an integer time line of [`TICKS`] ticks. Each sub-step: drift every particle to
//! the next step end (positions with their half-step velocity; v, u predicted; rho and h
//! predicted from div v), density and forces of the active particles, their second half kick,
//! new bins (a longer step only where the longer bin is synchronised, one level at a time), the
//! Saitoh & Makino (2009, ApJ 697, L99) limiter (no neighbour's step more than 4 times a
//! particle's own: `k_i >= max_j k_j - 2`) and the Durier & Dalla Vecchia (2012, MNRAS 419, 465)
//! wake-up of inactive neighbours whose step is too long (their step is cut short and the first
//! half kick corrected for the shorter step), then the first half kick of the new step.
//!
//! Hot particles (`u > hot_bin_factor * u_mean`, the mean at the segment's start) share one
//! bin, the deepest that any of them needs; the limiter holds their other neighbours as usual.
//! Where two neighbours take steps of different lengths, each side integrates their exchange
//! of energy with its own step, and the two halves no longer cancel: on the 3D Sedov blast the
//! few hot particles, which hold most of the energy, lost 5e-4 to 1.4e-3 of the total that way.
//! In one bin their exchanges cancel as with global steps, at little cost, because hot gas is
//! thin (few particles hold much of the energy).
//!
//! With total-energy kicks (`total_energy`) the kicks leave e = u + v^2/2 alone and the force
//! loop books each pair's energy exchange once for both sides ([`crate::hydro::exchange`]), so
//! the total energy is conserved to round-off whatever the bins, without the hot bin: 3D Sedov
//! 64^3 to t = 0.1 in 8.0 M particle updates (14.7 M with the hot bin), energy error 4.7e-12.

use super::evaluate::Span;
use super::timestep::time_bin;
use super::Simulation;
use crate::error::{Result, SphError};
use crate::hydro::exchange::Exchange;
use crate::hydro::force::BinLimiter;
use crate::kernel::with_kernel;
use crate::space::Periodic;
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicU8, Ordering};

/// Ticks of a segment: bins 0 ..= [`MAX_DEPTH`].
pub const TICKS: u64 = 1 << MAX_DEPTH;
/// The deepest bin of a segment.
pub const MAX_DEPTH: u8 = 40;
/// Neighbours' bins differ by at most this much: steps at most 2^2 = 4 times apart (Saitoh &
/// Makino 2009).
pub const SPREAD: u8 = 2;

/// The block time-step state (tree order, reordered with the particles).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Blocks<const D: usize> {
    /// Tick at which each particle's current step began.
    pub ti_begin: Vec<u64>,
    /// Tick at which it ends.
    pub ti_end: Vec<u64>,
    /// Time bin of the current step.
    pub bin: Vec<u8>,
    /// Velocity predicted to the current time (inactive particles' neighbours see it).
    pub vel_pred: Vec<[f64; D]>,
    /// Internal energy predicted to the current time.
    pub u_pred: Vec<f64>,
    /// The segment: start and end time.
    pub t0: f64,
    /// End time of the segment.
    pub t1: f64,
    /// Current tick (0 ..= TICKS).
    pub ti_now: u64,
    /// Whether a segment is in progress (false: every particle is synchronised).
    pub running: bool,
    /// `energy_floor` times the mean u at the segment's start (the energy criterion's floor).
    pub u_floor: f64,
    /// `hot_bin_factor` times the mean u at the segment's start: hotter particles share one
    /// bin (infinite: none).
    pub u_hot: f64,
    /// Leaf volume of the tree at its last rebuild (refits are used while it stays below twice).
    pub tree_volume: f64,
}

impl<const D: usize> Blocks<D> {
    fn time_of(&self, ti: u64) -> f64 {
        if ti == TICKS {
            return self.t1;
        }
        self.t0 + (self.t1 - self.t0) * (ti as f64 / TICKS as f64)
    }

    fn step_length(&self, i: usize) -> f64 {
        self.time_of(self.ti_end[i]) - self.time_of(self.ti_begin[i])
    }
}

/// `n` flags, all false.
fn no_flags(n: usize) -> Vec<AtomicBool> {
    (0..n).map(|_| AtomicBool::new(false)).collect()
}

/// The particles that share the hot bin: the hot ones and their neighbours.
fn with_adjacent(hot: Vec<bool>, adjacent: &[AtomicBool]) -> Vec<bool> {
    hot.into_iter().zip(adjacent).map(|(h, a)| h || a.load(Ordering::Relaxed)).collect()
}

fn ticks_of(bin: u8) -> u64 {
    TICKS >> bin
}

impl<const D: usize> Simulation<D> {
    /// Advance with individual time steps to `t_end` (a synchronisation point) in at most
    /// `max_steps` sub-steps; returns the sub-steps taken.
    pub(super) fn advance_blocks(&mut self, t_end: f64, max_steps: u64) -> Result<u64> {
        let mut taken = 0;
        while taken < max_steps && (self.blocks.running || self.time < t_end) {
            if !self.blocks.running {
                self.start_segment(t_end)?;
            }
            self.block_substep()?;
            taken += 1;
        }
        Ok(taken)
    }

    /// Particles per time bin of the current (or last) segment of individual time steps, bin k
    /// holding the steps of `segment / 2^k`, up to the deepest bin in use; empty before the
    /// first segment.
    pub fn bin_counts(&self) -> Vec<u64> {
        let bins = &self.blocks.bin;
        if bins.len() != self.pos.len() {
            return Vec::new();
        }
        let deepest = bins.iter().copied().max().unwrap_or(0) as usize;
        let mut counts = vec![0u64; deepest + 1];
        for &k in bins {
            counts[k as usize] += 1;
        }
        counts
    }

    /// Start a segment from the current (synchronised) time to `t_end`: bins from each
    /// particle's own step, the first half kicks.
    fn start_segment(&mut self, t_end: f64) -> Result<()> {
        let length = t_end - self.time;
        if !(length > 0.0 && length.is_finite()) {
            return Err(SphError::TimestepTooSmall { dt: length, time: self.time });
        }
        let n = self.pos.len();
        let b = &mut self.blocks;
        b.t0 = self.time;
        b.t1 = t_end;
        b.ti_now = 0;
        b.running = true;
        b.ti_begin = vec![0; n];
        b.ti_end = vec![0; n];
        b.bin = vec![0; n];
        b.vel_pred = self.vel.clone();
        b.u_pred = self.u.clone();
        let top = self.top_bin(length);
        let dts = self.particle_timesteps();
        self.blocks.u_floor = self.energy_floor();
        let hot_factor = self.opts.hot_bin_factor;
        // the total-energy kicks' pairwise exchange conserves the energy without it
        let shared = hot_factor > 0.0 && !self.opts.total_energy;
        self.blocks.u_hot = if shared { hot_factor * self.mean_u() } else { f64::INFINITY };
        self.blocks.tree_volume = self.tree.leaf_volume();
        let mut bins: Vec<u8> = dts.iter().map(|&dt| time_bin(dt, length).max(top)).collect();
        self.limit_bins(&mut bins)?;
        self.begin_steps(&vec![true; n], &bins)
    }

    /// The shallowest bin allowed: the segment step `length / 2^k` no longer than `dt_max`.
    fn top_bin(&self, length: f64) -> u8 {
        if self.opts.dt_max.is_finite() {
            time_bin(self.opts.dt_max, length)
        } else {
            0
        }
    }

    /// New bins of all particles at a segment's start, limited over every pair within
    /// `max(h_i, h_j)` (Saitoh & Makino 2009, Sec. 2) by a tree walk of its own (in the
    /// sub-steps the force loop gathers the same, see [`BinLimiter`]).
    fn limit_bins(&mut self, bins: &mut [u8]) -> Result<()> {
        let n = self.pos.len();
        let need: Vec<AtomicU8> = (0..n).map(|_| AtomicU8::new(0)).collect();
        let support = self.kernel.support();
        let tree = &self.tree;
        let (h, fresh) = (&self.h, &*bins);
        let hot = self.hot_particles();
        let adjacent = hot.as_ref().map(|_| no_flags(n));
        let limiter = BinLimiter {
            bins: fresh,
            need: &need,
            spread: SPREAD,
            hot: hot.as_deref(),
            adjacent: adjacent.as_deref(),
        };
        let deepest = limiter_walk(tree, h, support, &limiter, None);
        let shared = hot.zip(adjacent).map(|(hot, adjacent)| with_adjacent(hot, &adjacent));
        self.apply_limits(&vec![true; n], bins, &deepest, &need, shared.as_deref())
    }

    /// The particles that share one bin: `u > u_hot`, with u predicted to now (None: none).
    fn hot_particles(&self) -> Option<Vec<bool>> {
        let u_hot = self.blocks.u_hot;
        if !u_hot.is_finite() {
            return None;
        }
        Some(self.blocks.u_pred.par_iter().map(|&u| u > u_hot).collect())
    }

    /// The limiter on the new bins of the active particles: `k_i >= max_j k_j - 2` over their
    /// neighbours (`deepest`) and `k_i >= need_i`, the bins their neighbours ask for (Saitoh &
    /// Makino 2009, Sec. 2), and no shallower than the bins synchronised now; then all `hot`
    /// particles in the deepest bin of any of them (the sleeping ones woken through `need`).
    fn apply_limits(
        &self,
        active: &[bool],
        bins: &mut [u8],
        deepest: &[u8],
        need: &[AtomicU8],
        hot: Option<&[bool]>,
    ) -> Result<()> {
        for i in 0..self.pos.len() {
            if !active[i] {
                continue;
            }
            let k =
                bins[i].max(deepest[i].saturating_sub(SPREAD)).max(need[i].load(Ordering::Relaxed));
            bins[i] = self.synchronised_bin(k)?;
        }
        let Some(hot) = hot else { return Ok(()) };
        let k_hot = (0..self.pos.len())
            .filter(|&i| hot[i])
            .map(|i| {
                // a sleeping one: its bin, or the one a neighbour wakes it to
                if active[i] {
                    bins[i]
                } else {
                    self.blocks.bin[i].max(need[i].load(Ordering::Relaxed))
                }
            })
            .max();
        let Some(k_hot) = k_hot else { return Ok(()) };
        let k_hot = self.synchronised_bin(k_hot)?;
        for i in (0..self.pos.len()).filter(|&i| hot[i]) {
            if active[i] {
                bins[i] = k_hot;
            } else {
                need[i].fetch_max(k_hot, Ordering::Relaxed);
            }
        }
        Ok(())
    }

    /// The shallowest bin from `k` down whose steps begin now (now a multiple of its length).
    fn synchronised_bin(&self, mut k: u8) -> Result<u8> {
        while k < MAX_DEPTH && self.blocks.ti_now % ticks_of(k) != 0 {
            k += 1;
        }
        if k > MAX_DEPTH {
            let dt = (self.blocks.t1 - self.blocks.t0) / 2f64.powi(k as i32);
            return Err(SphError::TimestepTooSmall { dt, time: self.time });
        }
        Ok(k)
    }

    /// Cut short the steps of the sleeping particles that an active neighbour asks for a
    /// shorter step than theirs (Durier & Dalla Vecchia 2012, Sec. 3): the step ends at the
    /// next end of a step of the bin asked for, and the first half kick is corrected for the
    /// shorter step.
    fn wake_up(&mut self, active: &[bool], need: &[AtomicU8]) {
        let ti_now = self.blocks.ti_now;
        for j in 0..self.pos.len() {
            let k = need[j].load(Ordering::Relaxed).min(MAX_DEPTH);
            if active[j] || k <= self.blocks.bin[j] {
                continue;
            }
            let step = ticks_of(k);
            let end = (ti_now / step + 1) * step;
            if end >= self.blocks.ti_end[j] {
                continue;
            }
            let old = self.blocks.step_length(j);
            self.blocks.ti_end[j] = end;
            self.blocks.bin[j] = k;
            let new = self.blocks.step_length(j);
            // v^{n+1/2} = v^n + a^n dt_new / 2: take back what the longer step kicked more
            let back = 0.5 * (old - new);
            self.kick_one(j, -back);
        }
    }

    /// First half kicks of the active particles into steps of the given bins.
    fn begin_steps(&mut self, active: &[bool], bins: &[u8]) -> Result<()> {
        let ti_now = self.blocks.ti_now;
        for i in 0..self.pos.len() {
            if !active[i] {
                continue;
            }
            let b = &mut self.blocks;
            b.bin[i] = bins[i];
            b.ti_begin[i] = ti_now;
            b.ti_end[i] = ti_now + ticks_of(bins[i]);
            let half = 0.5 * b.step_length(i);
            b.vel_pred[i] = self.vel[i];
            b.u_pred[i] = self.u[i];
            self.kick_one(i, half);
        }
        self.dt = self.next_substep_length();
        Ok(())
    }

    fn next_substep_length(&self) -> f64 {
        let b = &self.blocks;
        let next = b.ti_end.par_iter().copied().min().unwrap_or(TICKS);
        b.time_of(next) - b.time_of(b.ti_now)
    }

    /// One sub-step: drift all to the next step end, evaluate and kick the active particles,
    /// new bins for them.
    fn block_substep(&mut self) -> Result<()> {
        let ti_next = self.blocks.ti_end.par_iter().copied().min().unwrap_or(TICKS);
        let t_next = self.blocks.time_of(ti_next);
        let dt = t_next - self.time;
        self.drift_all(dt);
        let active: Vec<bool> = self.blocks.ti_end.par_iter().map(|&e| e == ti_next).collect();
        self.update_tree(&active)?;
        let active: Vec<bool> = self.blocks.ti_end.par_iter().map(|&e| e == ti_next).collect();
        let need: Vec<AtomicU8> = (0..self.pos.len()).map(|_| AtomicU8::new(0)).collect();
        let bins_now = self.blocks.bin.clone();
        let hot = self.hot_particles();
        let adjacent = hot.as_ref().map(|_| no_flags(self.pos.len()));
        let limiter = BinLimiter {
            bins: &bins_now,
            need: &need,
            spread: SPREAD,
            hot: hot.as_deref(),
            adjacent: adjacent.as_deref(),
        };
        // the predictions are read, not changed, by the loops: lend them out of the state
        let vel_pred = std::mem::take(&mut self.blocks.vel_pred);
        let u_pred = std::mem::take(&mut self.blocks.u_pred);
        let evaluated = self.evaluate_active(&vel_pred, &u_pred, &active, &limiter, ti_next);
        self.blocks.vel_pred = vel_pred;
        self.blocks.u_pred = u_pred;
        let deepest = evaluated?;
        // second half kicks
        let mut count = 0u64;
        for i in 0..self.pos.len() {
            if !active[i] {
                continue;
            }
            count += 1;
            let half = 0.5 * self.blocks.step_length(i);
            self.kick_one(i, half);
            self.blocks.vel_pred[i] = self.vel[i];
            self.blocks.u_pred[i] = self.u[i];
        }
        self.blocks.ti_now = ti_next;
        self.time = t_next;
        self.steps += 1;
        self.updates += count;
        self.log.push(self.predicted_diagnostics());
        if ti_next == TICKS {
            self.blocks.running = false;
            self.time = self.blocks.t1;
            self.dt = self.timestep()?;
            return Ok(());
        }
        let length = self.blocks.t1 - self.blocks.t0;
        let top = self.top_bin(length);
        let u_floor = self.blocks.u_floor;
        let mut bins: Vec<u8> = (0..self.pos.len())
            .into_par_iter()
            .map(|i| {
                if !active[i] {
                    return self.blocks.bin[i];
                }
                let want = time_bin(self.own_timestep(i, u_floor), length).max(top);
                let old = self.blocks.bin[i];
                // longer only one level at a time (and only where synchronised, see apply_limits)
                want.max(old.saturating_sub(1))
            })
            .collect();
        let shared = hot.zip(adjacent).map(|(hot, adjacent)| with_adjacent(hot, &adjacent));
        self.apply_limits(&active, &mut bins, &deepest, &need, shared.as_deref())?;
        self.wake_up(&active, &need);
        self.begin_steps(&active, &bins)
    }

    /// Densities of the active particles (and the limiter's neighbour bins), then their
    /// forces; returns their deepest neighbour bins.
    fn evaluate_active(
        &mut self,
        vel_pred: &[[f64; D]],
        u_pred: &[f64],
        active: &[bool],
        limiter: &BinLimiter<'_>,
        ti_next: u64,
    ) -> Result<Vec<u8>> {
        let b = &self.blocks;
        let since: Vec<f64> =
            (0..self.pos.len()).into_par_iter().map(|i| b.step_length(i)).collect();
        // with total-energy kicks, the energy exchange since each particle's last evaluation
        let last: Vec<f64> = if self.opts.total_energy {
            b.ti_begin.par_iter().map(|&ti| b.time_of(ti)).collect()
        } else {
            Vec::new()
        };
        let exchange = Exchange { last: &last, now: b.time_of(ti_next), evaluated: None };
        let exchange = self.opts.total_energy.then_some(&exchange);
        with_kernel!(self.kernel, K => {
            self.density_with_mask::<K>(vel_pred, u_pred, Some(active), Span::Each(&since))?;
            self.forces_with_mask::<K>(vel_pred, u_pred, Some(active), Some(limiter), exchange)
        })
    }

    /// The tree after a drift: refitted while fewer than half the particles are active and
    /// its leaves have not spread to twice their volume at the last rebuild, else rebuilt
    /// (which puts every array in the new tree order).
    fn update_tree(&mut self, active: &[bool]) -> Result<()> {
        let t = std::time::Instant::now();
        let n_active = active.iter().filter(|&&a| a).count();
        // half: on 3D Sedov 32^3 a rebuild whenever 1 in 8 is active took 0.53 s of tree work
        // against 0.24 s, and the loops on the rebuilt trees were no faster
        if 2 * n_active < self.pos.len() {
            self.tree.refit(&self.pos)?;
            if self.tree.leaf_volume() <= 2.0 * self.blocks.tree_volume {
                self.timing.tree += t.elapsed().as_secs_f64();
                return Ok(());
            }
        }
        self.rebuild()?;
        self.blocks.tree_volume = self.tree.leaf_volume();
        Ok(())
    }

    /// Drift every particle by `dt` ([`drift_predicted`]).
    fn drift_all(&mut self, dt: f64) {
        let b = &mut self.blocks;
        let predicted = Predicted {
            vel_pred: &mut b.vel_pred,
            u_pred: &mut b.u_pred,
            rho: &mut self.rho,
            h: &mut self.h,
        };
        let rates =
            DriftRates { vel: &self.vel, acc: &self.acc, dudt: &self.dudt, div_v: &self.div_v };
        drift_predicted(&mut self.pos, predicted, rates, dt, self.periodic.as_ref());
    }

    /// Mass, momentum and energies now, from the predicted velocities and energies. With
    /// total-energy kicks, the internal energy is each particle's e = u + v^2/2 (the energy it
    /// holds, with the exchanges booked so far) less its predicted kinetic energy: the energy
    /// of the pairs that neither side has evaluated since is booked when one of them is.
    fn predicted_diagnostics(&self) -> super::Diagnostics {
        let mut momentum = [0.0; 3];
        let (mut mass, mut kinetic, mut internal) = (0.0, 0.0, 0.0);
        let b = &self.blocks;
        for i in 0..self.pos.len() {
            let m = self.mass[i];
            mass += m;
            let v = &b.vel_pred[i];
            let mut v2 = 0.0;
            for a in 0..D {
                momentum[a] += m * v[a];
                v2 += v[a] * v[a];
            }
            kinetic += 0.5 * m * v2;
            internal += m * if self.opts.total_energy {
                let w2: f64 = self.vel[i].iter().map(|x| x * x).sum();
                self.u[i] + 0.5 * (w2 - v2)
            } else {
                b.u_pred[i]
            };
        }
        super::Diagnostics { time: self.time, mass, momentum, kinetic, internal }
    }
}

/// The limiter's own walk (a segment's start): every particle `i` (or those `walkers` marks)
/// visits each neighbour within its own support `support * h[i]`, so a pair within
/// `max(h_i, h_j)` is seen from at least one side; returns each walker's deepest neighbour bin
/// (zero for the others), the requests in `limiter.need`. The serial scheduler and a decomposed
/// run's domains share it.
pub fn limiter_walk<const D: usize>(
    tree: &crate::tree::KdTree<D>,
    h: &[f64],
    support: f64,
    limiter: &BinLimiter<'_>,
    walkers: Option<&[bool]>,
) -> Vec<u8> {
    (0..h.len())
        .into_par_iter()
        .map_init(Vec::new, |stack, i| {
            let mut deepest = 0u8;
            if walkers.map_or(true, |w| w[i]) {
                tree.for_each_pair(i, support * h[i], stack, |p| {
                    limiter.visit(i, p.j, &mut deepest);
                });
            }
            deepest
        })
        .collect()
}

/// What a drift predicts besides the positions (see [`drift_predicted`]).
pub struct Predicted<'a, const D: usize> {
    /// Velocities predicted to the current time.
    pub vel_pred: &'a mut [[f64; D]],
    /// Internal energies predicted.
    pub u_pred: &'a mut [f64],
    /// Densities (predicted for the particles not recomputed).
    pub rho: &'a mut [f64],
    /// Smoothing lengths (predicted likewise).
    pub h: &'a mut [f64],
}

/// The rates a drift integrates (see [`drift_predicted`]).
#[derive(Clone, Copy)]
pub struct DriftRates<'a, const D: usize> {
    /// Half-step velocities (of the positions).
    pub vel: &'a [[f64; D]],
    /// Accelerations (of the predicted velocities).
    pub acc: &'a [[f64; D]],
    /// du/dt (of the predicted energies).
    pub dudt: &'a [f64],
    /// Velocity divergences (of the predicted rho and h).
    pub div_v: &'a [f64],
}

/// Drift particles by `dt`: positions with their half-step velocities (wrapped into a periodic
/// box), the predicted v and u with their rates, and rho, h from div v for the particles that
/// are not recomputed this step. The serial scheduler and a decomposed run's domains share it.
pub fn drift_predicted<const D: usize>(
    pos: &mut [[f64; D]],
    p: Predicted<'_, D>,
    DriftRates { vel, acc, dudt, div_v }: DriftRates<'_, D>,
    dt: f64,
    periodic: Option<&Periodic<D>>,
) {
    let d = D as f64;
    pos.par_iter_mut().zip(vel.par_iter()).for_each(|(x, v)| {
        for a in 0..D {
            x[a] += dt * v[a];
        }
        if let Some(p) = periodic {
            p.wrap(x);
        }
    });
    p.vel_pred.par_iter_mut().zip(acc.par_iter()).for_each(|(v, a)| {
        for k in 0..D {
            v[k] += dt * a[k];
        }
    });
    p.u_pred.par_iter_mut().zip(dudt.par_iter()).for_each(|(u, du)| {
        *u = (*u + dt * du).max(0.0);
    });
    // rho(t + dt) = rho exp(-div v dt), h(t + dt) = h exp(div v dt / d)   (SWIFT, hydro_predict_extra)
    // (exp(0) = 1: a particle with div v = 0, most of a medium at rest, keeps its bits)
    p.rho.par_iter_mut().zip(p.h.par_iter_mut()).zip(div_v.par_iter()).for_each(|((r, h), &dv)| {
        if dv != 0.0 {
            *r *= (-dv * dt).exp();
            *h *= (dv * dt / d).exp();
        }
    });
}

#[cfg(test)]
mod tests {
    use crate::hydro::HydroOptions;
    use crate::integrate::testing::lattice_2d;
    use crate::integrate::Simulation;

    /// A 2D blast: hot particles of different u around the centre of a cold lattice.
    fn blast(hot_bin_factor: f64) -> Simulation<2> {
        blast_with(HydroOptions { individual: true, hot_bin_factor, ..HydroOptions::default() })
    }

    fn blast_with(opts: HydroOptions) -> Simulation<2> {
        let u = |_, p: [f64; 2]| {
            let r2 = (p[0] - 0.5).powi(2) + (p[1] - 0.5).powi(2);
            if r2 < 0.02 {
                100.0 / (1.0 + 1e3 * r2)
            } else {
                1e-4
            }
        };
        lattice_2d(16, u, opts)
    }

    /// Largest relative change of the total energy over the sub-steps of the blast to t = 0.01
    /// with individual steps and no hot bin, and the sub-steps' share of the global steps'
    /// updates.
    fn block_energy_drift(total_energy: bool) -> (f64, f64) {
        let opts = HydroOptions {
            individual: true,
            hot_bin_factor: 0.0,
            total_energy,
            energy_factor: 0.0,
            ..HydroOptions::default()
        };
        let mut sim = blast_with(opts);
        sim.advance_blocks(0.01, u64::MAX).unwrap();
        let e = |d: &crate::integrate::Diagnostics| d.kinetic + d.internal;
        let e0 = e(&sim.log[0]);
        let drift = sim.log.iter().map(|d| (e(d) - e0).abs() / e0).fold(0.0, f64::max);
        (drift, sim.updates as f64 / (sim.steps as f64 * sim.pos.len() as f64))
    }

    #[test]
    fn pairwise_exchange_conserves_energy_across_bins() {
        let (total, share) = block_energy_drift(true);
        let (internal, _) = block_energy_drift(false);
        eprintln!("block steps: total-energy exchange {total:.3e}, internal {internal:.3e}");
        assert!(share < 0.5, "the particles must sit in different bins (share {share:.2})");
        assert!(total < 1e-12, "pairwise exchange: drift {total:.3e}");
        // internal-energy kicks of neighbours in different bins do not cancel
        assert!(internal > 1e-6, "internal-energy kicks: drift {internal:.3e}");
    }

    /// The bins of the hot particles (`u > u_hot`) that begin a step, after each of the first
    /// `substeps` sub-steps to t = 0.01 (a sleeping hot one woken keeps its bin until its step,
    /// cut short, ends with the others').
    fn hot_bins(sim: &mut Simulation<2>, u_hot: f64, substeps: usize) -> Vec<Vec<u8>> {
        (0..substeps)
            .map(|_| {
                sim.advance_blocks(0.01, 1).unwrap();
                let b = &sim.blocks;
                (0..sim.pos.len())
                    .filter(|&i| b.u_pred[i] > u_hot && b.ti_begin[i] == b.ti_now)
                    .map(|i| b.bin[i])
                    .collect()
            })
            .collect()
    }

    /// After each of the first `substeps` sub-steps: (bin of a hot particle that begins a step,
    /// bin of a cold one that begins a step within `max(h_i, h_j)` of it).
    fn adjacent_bins(sim: &mut Simulation<2>, u_hot: f64, substeps: usize) -> Vec<(u8, u8)> {
        let mut pairs = Vec::new();
        for _ in 0..substeps {
            sim.advance_blocks(0.01, 1).unwrap();
            let b = &sim.blocks;
            let starts = |i: usize| b.ti_begin[i] == b.ti_now;
            let n = sim.pos.len();
            for i in (0..n).filter(|&i| b.u_pred[i] > u_hot && starts(i)) {
                for j in (0..n).filter(|&j| b.u_pred[j] <= u_hot && starts(j)) {
                    let d2: f64 = (0..2)
                        .map(|a| {
                            let d = (sim.pos[i][a] - sim.pos[j][a]).abs();
                            d.min(1.0 - d).powi(2)
                        })
                        .sum();
                    if d2.sqrt() < sim.h[i].max(sim.h[j]) {
                        pairs.push((b.bin[i], b.bin[j]));
                    }
                }
            }
        }
        pairs
    }

    #[test]
    fn neighbours_of_hot_particles_share_their_bin() {
        let mut sim = blast(0.3);
        let u_hot = 0.3 * sim.mean_u();
        let pairs = adjacent_bins(&mut sim, u_hot, 20);
        assert!(pairs.len() > 20, "only {} hot-cold neighbour pairs", pairs.len());
        let apart: Vec<_> = pairs.iter().filter(|(a, b)| a != b).collect();
        assert!(apart.is_empty(), "hot and cold neighbours in different bins: {apart:?}");
    }

    #[test]
    fn hot_particles_share_one_bin() {
        let mut sim = blast(0.3);
        let u_hot = 0.3 * sim.mean_u();
        let mut shared = 0;
        for bins in hot_bins(&mut sim, u_hot, 40) {
            assert!(bins.iter().all(|&k| k == bins[0]), "hot bins {bins:?}");
            shared += (bins.len() > 10) as usize;
        }
        assert!(shared > 5, "{shared} sub-steps with more than 10 hot particles");
        // without the shared bin the same particles sit in different bins
        let mut free = blast(0.0);
        let differ = hot_bins(&mut free, u_hot, 40).iter().any(|b| b.iter().any(|&k| k != b[0]));
        assert!(differ, "the test needs hot particles in different bins without the option");
    }
}
