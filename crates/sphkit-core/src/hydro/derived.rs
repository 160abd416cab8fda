//! Per-particle quantities between the density and the force loop, shared by the serial
//! integrator and the domains of a decomposed run: the equation of state (or pressure-energy
//! SPH's smoothed pressure), the viscosity parameter the force loop sees (switch times Balsara
//! factor) and the Cullen & Dehnen switch.

use super::density::DensityOut;
use super::pressure_energy::{self, Smoothed};
use super::viscosity::{balsara, cullen_dehnen_target, cullen_dehnen_update};
use super::{Formulation, HydroOptions};
use crate::eos::IdealGas;
use rayon::prelude::*;

/// Pressures and sound speeds from rho and u (density-energy) or from the smoothed energy
/// densities (pressure-energy), written into `pressure` and `sound`.
pub fn pressures(
    opts: &HydroOptions,
    rho: &[f64],
    u: &[f64],
    smoothed: &[Smoothed],
    pressure: &mut [f64],
    sound: &mut [f64],
) {
    let eos = IdealGas { gamma: opts.gamma };
    if opts.formulation == Formulation::PressureEnergy {
        let g = eos.gamma;
        pressure.par_iter_mut().enumerate().for_each(|(i, p)| {
            *p = pressure_energy::pressure(g, smoothed[i]);
        });
        sound.par_iter_mut().enumerate().for_each(|(i, c)| {
            *c = pressure_energy::sound_speed(g, smoothed[i], rho[i]);
        });
    } else {
        pressure.par_iter_mut().enumerate().for_each(|(i, p)| *p = eos.pressure(rho[i], u[i]));
        sound.par_iter_mut().zip(u.par_iter()).for_each(|(c, &u)| *c = eos.sound_speed(u));
    }
}

/// The viscosity parameter of each particle in the force loop: alpha times the Balsara (1995)
/// factor where that limiter is on.
pub fn effective_alpha(
    opts: &HydroOptions,
    alpha: &[f64],
    div_v: &[f64],
    curl_v: &[f64],
    sound: &[f64],
    h: &[f64],
) -> Vec<f64> {
    (0..alpha.len())
        .into_par_iter()
        .map(|i| {
            let f = if opts.balsara { balsara(div_v[i], curl_v[i], sound[i], h[i]) } else { 1.0 };
            alpha[i] * f
        })
        .collect()
}

/// A particle's Cullen & Dehnen (2010) viscosity parameter after a density evaluation `d`,
/// from the change of div v since its last one (`old_div_v`, `dt` ago; none at the start), with
/// `u` its (predicted) internal energy.
#[inline]
pub fn switched_alpha(
    opts: &HydroOptions,
    d: &DensityOut,
    old_div_v: f64,
    alpha: f64,
    u: f64,
    dt: f64,
) -> f64 {
    let eos = IdealGas { gamma: opts.gamma };
    // d(div v)/dt over the last step
    let rate = if dt > 0.0 { (d.div_v - old_div_v) / dt } else { 0.0 };
    let c = match opts.formulation {
        Formulation::DensityEnergy => eos.sound_speed(u),
        Formulation::PressureEnergy => pressure_energy::sound_speed(eos.gamma, d.smoothed, d.rho),
    };
    let target = cullen_dehnen_target(opts, d.div_v, d.curl_v, rate, c, d.h);
    cullen_dehnen_update(opts, alpha, target, c, d.h, dt)
}
