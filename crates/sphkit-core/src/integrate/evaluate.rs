//! Evaluating the right-hand sides: the tree rebuilt on the drifted positions (every array put
//! in its order), the density loop (h-rho iteration, div v, curl v), the equation of state and
//! the force loop.

use super::Simulation;
use crate::error::{Result, SphError};
use crate::hydro::density::density_loop;
use crate::hydro::density::DensityOut;
use crate::hydro::exchange::{apply_ledger, apply_ledger_ordered, Exchange};
use crate::hydro::force::{force_loop, BinLimiter, ForceInput};
use crate::hydro::viscosity::switch_rate;
use crate::hydro::{derived, Formulation, Switch};
use crate::kernel::{with_kernel, Kernel};
use crate::smoothing::HRhoOptions;
use crate::tree::{KdTree, DEFAULT_LEAFSIZE};
use rayon::prelude::*;
use std::time::Instant;

impl<const D: usize> Simulation<D> {
    /// Rebuild the tree on the current positions and put every array in its order.
    pub(super) fn rebuild(&mut self) -> Result<()> {
        let t = Instant::now();
        let tree =
            KdTree::new(&self.pos, self.boxsize(), DEFAULT_LEAFSIZE).map_err(|e| match e {
                SphError::InvalidArgument { reason, .. } => SphError::invalid(
                    "pos",
                    format!("particle positions became invalid at t = {}: {reason}", self.time),
                ),
                other => other,
            })?;
        let perm: Vec<usize> = tree.permutation().iter().map(|&p| p as usize).collect();
        fn reorder<T: Copy + Send + Sync>(v: &mut Vec<T>, perm: &[usize]) {
            *v = perm.par_iter().map(|&p| v[p]).collect();
        }
        reorder(&mut self.id, &perm);
        self.pos = tree.points().to_vec();
        reorder(&mut self.vel, &perm);
        reorder(&mut self.mass, &perm);
        reorder(&mut self.u, &perm);
        reorder(&mut self.h, &perm);
        reorder(&mut self.alpha, &perm);
        reorder(&mut self.acc, &perm);
        reorder(&mut self.dudt, &perm);
        reorder(&mut self.dedt, &perm);
        reorder(&mut self.dalpha, &perm);
        // the Cullen & Dehnen switch differences div v over a step
        reorder(&mut self.div_v, &perm);
        if self.blocks.running {
            // individual steps keep the inactive particles' densities, ... and their bins
            for v in [
                &mut self.rho,
                &mut self.omega,
                &mut self.pressure,
                &mut self.sound,
                &mut self.curl_v,
                &mut self.v_sig,
                &mut self.blocks.u_pred,
            ] {
                reorder(v, &perm);
            }
            reorder(&mut self.neighbours, &perm);
            reorder(&mut self.smoothed, &perm);
            reorder(&mut self.blocks.vel_pred, &perm);
            reorder(&mut self.blocks.ti_begin, &perm);
            reorder(&mut self.blocks.ti_end, &perm);
            reorder(&mut self.blocks.bin, &perm);
        }
        self.tree = tree;
        self.timing.tree += t.elapsed().as_secs_f64();
        Ok(())
    }

    /// Densities, pressures and forces at the current positions with velocities `vel` and
    /// energies `u` (predicted to the current time), `dt` after the last evaluation.
    pub(super) fn evaluate(&mut self, vel: &[[f64; D]], u: &[f64], dt: f64) -> Result<()> {
        with_kernel!(self.kernel, K => {
            self.density_with::<K>(vel, u, dt)?;
            self.forces_with::<K>(vel, u)
        })
    }

    /// Forces only (densities unchanged), for the corrector iterations.
    pub(super) fn forces(&mut self, vel: &[[f64; D]], u: &[f64]) -> Result<()> {
        with_kernel!(self.kernel, K => self.forces_with::<K>(vel, u))
    }

    fn density_with<K: Kernel>(&mut self, vel: &[[f64; D]], u: &[f64], dt: f64) -> Result<()> {
        self.density_with_mask::<K>(vel, u, None, Span::All(dt))
    }

    fn forces_with<K: Kernel>(&mut self, vel: &[[f64; D]], u: &[f64]) -> Result<()> {
        self.forces_with_mask::<K>(vel, u, None, None, None).map(|_| ())
    }

    /// The density loop of the `active` particles (all: None); the others keep their values.
    /// `since` is the time since each particle's last evaluation (for the viscosity switch),
    /// `u` the energies at this time.
    pub(super) fn density_with_mask<K: Kernel>(
        &mut self,
        vel: &[[f64; D]],
        u: &[f64],
        active: Option<&[bool]>,
        since: Span<'_>,
    ) -> Result<()> {
        let t = Instant::now();
        let hopts = HRhoOptions { eta: self.opts.eta, tol: self.opts.h_tol, max_iter: 100 };
        let pressure_energy = self.opts.formulation == Formulation::PressureEnergy;
        let u_smoothed = pressure_energy.then_some(u);
        // neighbour sums in id order where asked (the bits of a decomposed run)
        let order = self.opts.ordered_sums.then_some(&self.id[..]);
        let dens = density_loop::<K, D>(
            &self.tree, &self.mass, vel, u_smoothed, &self.h, &hopts, active, order,
        );
        let count = dens.iter().filter(|d| !d.converged).count();
        if count > 0 {
            let indices: Vec<usize> = dens
                .iter()
                .zip(&self.id)
                .filter(|(d, _)| !d.converged)
                .map(|(_, &id)| id as usize)
                .take(10)
                .collect();
            return Err(SphError::NotConverged { count, indices });
        }
        let h_new: Vec<f64> = dens.iter().map(|d| d.h).collect();
        crate::particles::check_support_in_box(&self.tree, &h_new, K::SUPPORT)?;
        if self.opts.switch == Switch::CullenDehnen {
            self.cullen_dehnen(&dens, u, active, since);
        }
        set_computed(&mut self.h, active, |i| dens[i].h);
        set_computed(&mut self.rho, active, |i| dens[i].rho);
        set_computed(&mut self.omega, active, |i| dens[i].omega);
        set_computed(&mut self.div_v, active, |i| dens[i].div_v);
        set_computed(&mut self.curl_v, active, |i| dens[i].curl_v);
        set_computed(&mut self.neighbours, active, |i| dens[i].neighbours);
        if pressure_energy {
            set_computed(&mut self.smoothed, active, |i| dens[i].smoothed);
        }
        self.timing.density += t.elapsed().as_secs_f64();
        Ok(())
    }

    /// The force loop of the `active` particles (all: None) with every particle's pressure and
    /// sound speed from its (predicted) rho and `u`; the others keep their forces. With an
    /// `exchange`, the pairs' energies are added to `self.u` of both sides. Returns each
    /// particle's deepest neighbour bin (with a `limiter`; else zeros).
    pub(super) fn forces_with_mask<K: Kernel>(
        &mut self,
        vel: &[[f64; D]],
        u: &[f64],
        active: Option<&[bool]>,
        limiter: Option<&BinLimiter<'_>>,
        exchange: Option<&Exchange<'_>>,
    ) -> Result<Vec<u8>> {
        let t = Instant::now();
        let pressure_energy = self.opts.formulation == Formulation::PressureEnergy;
        derived::pressures(
            &self.opts,
            &self.rho,
            u,
            &self.smoothed,
            &mut self.pressure,
            &mut self.sound,
        );
        let alpha_eff = derived::effective_alpha(
            &self.opts,
            &self.alpha,
            &self.div_v,
            &self.curl_v,
            &self.sound,
            &self.h,
        );
        let support_h: Vec<f64> = self.h.par_iter().map(|h| K::SUPPORT * h).collect();
        let node_reach = self.tree.node_max(&support_h);
        self.timing.integrate += t.elapsed().as_secs_f64();
        let t = Instant::now();
        let order = self.opts.ordered_sums.then_some(&self.id[..]);
        let input = ForceInput {
            mass: &self.mass,
            vel,
            u,
            h: &self.h,
            rho: &self.rho,
            omega: &self.omega,
            pressure: &self.pressure,
            smoothed: pressure_energy.then_some(&self.smoothed[..]),
            sound: &self.sound,
            alpha: &alpha_eff,
        };
        let (forces, ledger) = force_loop::<K, D>(
            &self.tree,
            &input,
            &self.opts,
            &node_reach,
            active,
            limiter,
            order,
            exchange,
        );
        if exchange.is_some() {
            // (zero for the particles not computed)
            self.u.par_iter_mut().zip(&forces).for_each(|(u, f)| *u += f.exchange);
            match order {
                // the order of a decomposed run's entries (by the receivers' and givers' ids)
                Some(keys) => apply_ledger_ordered(&mut self.u, &ledger, keys),
                None => apply_ledger(&mut self.u, &ledger),
            }
        }
        set_computed(&mut self.acc, active, |i| forces[i].acc);
        set_computed(&mut self.dudt, active, |i| forces[i].dudt);
        set_computed(&mut self.dedt, active, |i| {
            forces[i].dudt + (0..D).map(|a| vel[i][a] * forces[i].acc[a]).sum::<f64>()
        });
        set_computed(&mut self.v_sig, active, |i| forces[i].v_sig);
        let (opts, alpha, div_v, sound, h) =
            (&self.opts, &self.alpha, &self.div_v, &self.sound, &self.h);
        set_computed(&mut self.dalpha, active, |i| {
            switch_rate(opts, alpha[i], div_v[i], sound[i], h[i])
        });
        self.timing.force += t.elapsed().as_secs_f64();
        Ok(forces.iter().map(|f| f.deepest).collect())
    }
}

/// The time since each particle's last evaluation.
#[derive(Debug, Clone, Copy)]
pub(super) enum Span<'a> {
    /// The same for all (global steps).
    All(f64),
    /// Per particle (individual steps).
    Each(&'a [f64]),
}

impl Span<'_> {
    fn of(&self, i: usize) -> f64 {
        match self {
            Span::All(dt) => *dt,
            Span::Each(dts) => dts[i],
        }
    }
}

impl<const D: usize> Simulation<D> {
    /// The Cullen & Dehnen switch of the computed particles, from the change of div v since
    /// their last evaluation (`self.div_v` still holds the old values).
    fn cullen_dehnen(
        &mut self,
        dens: &[DensityOut],
        u: &[f64],
        active: Option<&[bool]>,
        since: Span<'_>,
    ) {
        let (opts, old_div) = (&self.opts, &self.div_v);
        self.alpha.par_iter_mut().enumerate().for_each(|(i, alpha)| {
            if active.map_or(true, |a| a[i]) {
                *alpha =
                    derived::switched_alpha(opts, &dens[i], old_div[i], *alpha, u[i], since.of(i));
            }
        });
    }
}

/// `field[i] = value(i)` for the computed particles (`active`, or all), in parallel.
fn set_computed<T: Send>(
    field: &mut [T],
    active: Option<&[bool]>,
    value: impl Fn(usize) -> T + Sync + Send,
) {
    field.par_iter_mut().enumerate().for_each(|(i, v)| {
        if active.map_or(true, |a| a[i]) {
            *v = value(i);
        }
    });
}
