//! The kick-drift-kick leapfrog with a global time step (Monaghan 1992, ARA&A 30, 543, Sec. 10;
//! P12 Sec. 2.5; Price et al. 2018, PASA 35, e031, Sec. 2.3): half kick, drift, forces at the
//! new positions with v and u predicted, half kick, optional corrector.

use super::Simulation;
use crate::error::{Result, SphError};
use crate::hydro::viscosity::kicked_alpha;
use rayon::prelude::*;
use std::time::Instant;

impl<const D: usize> Simulation<D> {
    /// One kick-drift-kick step of length `min(dt, dt_max)`, on one of the pool's threads
    /// ([`crate::parallel::on_worker`]).
    pub fn step(&mut self, dt_max: f64) -> Result<()> {
        crate::parallel::on_worker(|| self.step_here(dt_max))
    }

    /// [`Self::step`] on the calling thread.
    fn step_here(&mut self, dt_max: f64) -> Result<()> {
        if self.opts.individual {
            // one sub-step; a new segment reaches at most dt_max (or the longest own step)
            let reach = if self.blocks.running {
                self.blocks.t1
            } else if dt_max.min(self.opts.dt_max).is_finite() {
                self.time + dt_max.min(self.opts.dt_max)
            } else {
                self.time + self.particle_timesteps().into_iter().fold(0.0, f64::max)
            };
            return self.advance_blocks(reach, 1).map(|_| ());
        }
        let dt = self.dt.min(dt_max);
        if dt.is_nan() || dt <= 0.0 || dt.is_infinite() {
            return Err(SphError::TimestepTooSmall { dt, time: self.time });
        }
        let t0 = Instant::now();
        let half = 0.5 * dt;
        // kick: v^{n+1/2} = v^n + dt/2 a^n, same for u and alpha
        self.kick(half);
        // drift: x^{n+1} = x^n + dt v^{n+1/2}
        let periodic = self.periodic;
        self.pos.par_iter_mut().zip(self.vel.par_iter()).for_each(|(x, v)| {
            for a in 0..D {
                x[a] += dt * v[a];
            }
            if let Some(p) = &periodic {
                p.wrap(x);
            }
        });
        self.timing.integrate += t0.elapsed().as_secs_f64();
        self.rebuild()?;
        // predict v and u to the end of the step for the force evaluation
        let t1 = Instant::now();
        let mut vel_pred: Vec<[f64; D]> = self
            .vel
            .par_iter()
            .zip(self.acc.par_iter())
            .map(|(v, a)| std::array::from_fn(|k| v[k] + half * a[k]))
            .collect();
        let mut u_pred: Vec<f64> =
            self.u.par_iter().zip(self.dudt.par_iter()).map(|(u, du)| u + half * du).collect();
        self.timing.integrate += t1.elapsed().as_secs_f64();
        self.evaluate(&vel_pred, &u_pred, dt)?;
        let t2 = Instant::now();
        let (v_half, u_half, alpha_half) = (self.vel.clone(), self.u.clone(), self.alpha.clone());
        // kick: v^{n+1} = v^{n+1/2} + dt/2 a^{n+1}
        self.kick(half);
        self.timing.integrate += t2.elapsed().as_secs_f64();
        // corrector: the forces depend on v and u (viscosity, conductivity, energy equation), so
        // re-evaluate them with the corrected v, u while the prediction was off by more than
        // corrector_tol (relative to the largest signal speed and to u) (Price et al. 2018, Sec. 2.3.4)
        for _ in 0..self.opts.corrector_iterations {
            if self.prediction_error(&vel_pred, &u_pred) <= self.opts.corrector_tol {
                break;
            }
            let (vp, up) = (self.vel.clone(), self.u.clone());
            self.vel.clone_from(&v_half);
            self.u.clone_from(&u_half);
            self.alpha.clone_from(&alpha_half);
            self.forces(&vp, &up)?;
            self.kick(half);
            vel_pred = vp;
            u_pred = up;
        }
        let t2 = Instant::now();
        self.time += dt;
        self.steps += 1;
        self.updates += self.pos.len() as u64;
        self.dt = self.timestep()?;
        self.log.push(self.diagnostics());
        self.timing.integrate += t2.elapsed().as_secs_f64();
        Ok(())
    }

    /// Advance to `t_end` (the last step is shortened to land on it), at most `max_steps` steps;
    /// returns the steps taken. The run goes on one of the pool's threads
    /// ([`crate::parallel::on_worker`]).
    pub fn advance_to(&mut self, t_end: f64, max_steps: u64) -> Result<u64> {
        crate::parallel::on_worker(|| self.advance_here(t_end, max_steps))
    }

    /// [`Self::advance_to`] on the calling thread.
    fn advance_here(&mut self, t_end: f64, max_steps: u64) -> Result<u64> {
        if self.opts.individual {
            if self.blocks.running && self.blocks.t1 > t_end {
                return Err(SphError::invalid(
                    "t_end",
                    format!(
                        "individual time steps are synchronised at t = {} next, not before",
                        self.blocks.t1
                    ),
                ));
            }
            return self.advance_blocks(t_end, max_steps);
        }
        let mut taken = 0;
        while self.time < t_end && taken < max_steps {
            let remaining = t_end - self.time;
            // avoid a sliver of a last step
            let dt_max = if remaining < 1.5 * self.dt && remaining > self.dt {
                0.5 * remaining
            } else {
                remaining
            };
            self.step_here(dt_max)?;
            if t_end - self.time < 1e-12 * t_end.abs().max(1.0) {
                self.time = t_end;
            }
            taken += 1;
        }
        Ok(taken)
    }

    fn kick(&mut self, half: f64) {
        let rates =
            KickRates { acc: &self.acc, dudt: &self.dudt, dedt: &self.dedt, dalpha: &self.dalpha };
        kick_all(&self.opts, &mut self.vel, &mut self.u, &mut self.alpha, rates, half);
    }

    /// One kick of particle i's v, u and alpha by `dt` (individual time steps). With
    /// total-energy kicks, e = u + v^2/2 changes only through the pairwise exchange (in the
    /// force loop, see [`crate::hydro::exchange`]), so the kick moves u by the change of v^2/2.
    pub(super) fn kick_one(&mut self, i: usize, dt: f64) {
        let (acc, dudt, dalpha) = (&self.acc[i], self.dudt[i], self.dalpha[i]);
        let (v, u, alpha) = (&mut self.vel[i], &mut self.u[i], &mut self.alpha[i]);
        kick_block_particle(&self.opts, v, u, alpha, (acc, dudt, dalpha), dt);
    }

    /// Largest mismatch between the predicted and the corrected state: `|v - v_pred| / v_sig,max`
    /// and `|u - u_pred| / u`.
    fn prediction_error(&self, vel_pred: &[[f64; D]], u_pred: &[f64]) -> f64 {
        let vmax = self.v_sig.iter().fold(0.0f64, |m, &v| m.max(v)).max(1e-300);
        (0..self.pos.len())
            .into_par_iter()
            .map(|i| {
                let dv2: f64 = (0..D).map(|a| (self.vel[i][a] - vel_pred[i][a]).powi(2)).sum();
                let du = (self.u[i] - u_pred[i]).abs() / self.u[i].abs().max(1e-300);
                (dv2.sqrt() / vmax).max(du)
            })
            .reduce(|| 0.0, f64::max)
    }
}

/// Every particle's rates for a kick of the global step.
#[derive(Clone, Copy)]
pub struct KickRates<'a, const D: usize> {
    /// Accelerations.
    pub acc: &'a [[f64; D]],
    /// du/dt.
    pub dudt: &'a [f64],
    /// de/dt (total-energy kicks).
    pub dedt: &'a [f64],
    /// d alpha/dt of the Morris & Monaghan switch.
    pub dalpha: &'a [f64],
}

/// The global step's kick of every particle by `dt`: v, u (or with total-energy kicks e = u +
/// v^2/2) and alpha; the serial leapfrog and a decomposed run's domains share it.
pub fn kick_all<const D: usize>(
    opts: &crate::hydro::HydroOptions,
    vel: &mut [[f64; D]],
    u: &mut [f64],
    alpha: &mut [f64],
    r: KickRates<'_, D>,
    dt: f64,
) {
    let total = opts.total_energy;
    vel.par_iter_mut().zip(u.par_iter_mut()).enumerate().for_each(|(i, (v, u))| {
        let rates = Rates { acc: &r.acc[i], dudt: r.dudt[i], dedt: r.dedt[i] };
        kick_particle(v, u, rates, dt, total);
    });
    alpha
        .par_iter_mut()
        .zip(r.dalpha.par_iter())
        .for_each(|(a, &da)| *a = kicked_alpha(opts, *a, da, dt));
}

/// One kick by `dt` of a particle's v, u and alpha with its rates `(a, du/dt, d alpha/dt)`, as
/// individual time steps kick (the total-energy kick with the exchange booked elsewhere); the
/// serial [`Simulation::kick_one`] and a decomposed run's domains share it.
#[inline]
pub fn kick_block_particle<const D: usize>(
    opts: &crate::hydro::HydroOptions,
    v: &mut [f64; D],
    u: &mut f64,
    alpha: &mut f64,
    (acc, dudt, dalpha): (&[f64; D], f64, f64),
    dt: f64,
) {
    let r = Rates { acc, dudt, dedt: 0.0 };
    kick_particle(v, u, r, dt, opts.total_energy);
    *alpha = kicked_alpha(opts, *alpha, dalpha, dt);
}

/// A particle's rates for a kick: acceleration, du/dt and de/dt.
struct Rates<'a, const D: usize> {
    pub acc: &'a [f64; D],
    pub dudt: f64,
    pub dedt: f64,
}

// v += dt a; u += dt du/dt, or with total_energy: e = u + v^2/2 += dt de/dt   (Monaghan 1997)
/// One kick of a particle's v and u by `dt`.
#[inline]
fn kick_particle<const D: usize>(
    v: &mut [f64; D],
    u: &mut f64,
    r: Rates<'_, D>,
    dt: f64,
    total_energy: bool,
) {
    let v2_old: f64 = v.iter().map(|x| x * x).sum();
    for k in 0..D {
        v[k] += dt * r.acc[k];
    }
    if total_energy {
        let v2: f64 = v.iter().map(|x| x * x).sum();
        *u += dt * r.dedt - 0.5 * (v2 - v2_old);
    } else {
        *u += dt * r.dudt;
    }
}

#[cfg(test)]
mod tests {
    use crate::hydro::HydroOptions;
    use crate::integrate::testing::lattice_2d;

    /// Largest relative change of the total energy over 30 global steps of a 2D blast (the
    /// energy criterion off, so the steps are long for the shock).
    fn energy_drift(total_energy: bool) -> f64 {
        let u = |_, p: [f64; 2]| {
            let r2 = (p[0] - 0.5).powi(2) + (p[1] - 0.5).powi(2);
            1e-4 + 100.0 * (-r2 / 0.002).exp()
        };
        let opts = HydroOptions { energy_factor: 0.0, total_energy, ..HydroOptions::default() };
        let mut sim = lattice_2d(16, u, opts);
        for _ in 0..30 {
            sim.step(f64::INFINITY).unwrap();
        }
        let e = |d: &crate::integrate::Diagnostics| d.kinetic + d.internal;
        let e0 = e(&sim.log[0]);
        sim.log.iter().map(|d| (e(d) - e0).abs() / e0).fold(0.0, f64::max)
    }

    #[test]
    fn total_energy_kicks_conserve_energy_to_round_off() {
        let (total, internal) = (energy_drift(true), energy_drift(false));
        assert!(total < 1e-12, "total-energy kicks: drift {total:.3e}");
        eprintln!("energy drift: total-energy kicks {total:.3e}, internal {internal:.3e}");
        // the internal-energy kicks of the same run lose energy in the shock
        assert!(internal > 1e-6, "internal-energy kicks: drift {internal:.3e}");
    }
}
