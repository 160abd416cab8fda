//! How a particle chooses its time step: the Courant condition on its signal velocity, the force
//! criterion and the internal-energy criterion (Monaghan 1992, Sec. 10; P12 Sec. 2.5; Price et
//! al. 2018, eqs. 72-74). The global step is the smallest over the particles; [`time_bin`] puts a
//! particle's own step on the power-of-two ladder `dt_max / 2^k` of block time steps.

use super::Simulation;
use crate::error::{Result, SphError};
use crate::hydro::HydroOptions;
use rayon::prelude::*;

/// The deepest time bin: steps down to `dt_max / 2^MAX_BIN`.
pub const MAX_BIN: u8 = 56;

/// What a particle's step depends on.
#[derive(Debug, Clone, Copy)]
pub struct StepInput<const D: usize> {
    /// Smoothing length (support radius).
    pub h: f64,
    /// Largest signal velocity with a neighbour.
    pub v_sig: f64,
    /// Acceleration.
    pub acc: [f64; D],
    /// Specific internal energy.
    pub u: f64,
    /// du/dt.
    pub dudt: f64,
}

// dt_i = min(C_cour h_M,i / v_sig,i, C_force sqrt(h_M,i / |a_i|), C_u (u_i + eps u_mean) / |du_i/dt|),
// h_M = h / 2
/// A particle's own time step. The energy criterion keeps the change of u in a step below a
/// fraction `C_u` of the particle's own u or, for gas much colder than the mean (a shock running
/// into cold gas), of `u_floor = energy_floor * u_mean`.
#[inline]
pub fn particle_timestep<const D: usize>(o: &HydroOptions, p: &StepInput<D>, u_floor: f64) -> f64 {
    let hm = 0.5 * p.h;
    let a2: f64 = p.acc.iter().map(|a| a * a).sum();
    let courant = if p.v_sig > 0.0 { o.courant * hm / p.v_sig } else { f64::INFINITY };
    let force = if a2 > 0.0 { o.force_factor * (hm / a2.sqrt()).sqrt() } else { f64::INFINITY };
    let du = p.dudt.abs();
    let energy = if o.energy_factor > 0.0 && du > 0.0 {
        o.energy_factor * (p.u + u_floor) / du
    } else {
        f64::INFINITY
    };
    courant.min(force).min(energy)
}

/// Fixed-point bits below the largest value's leading bit in [`exact_sum`].
pub const SUM_BITS: i32 = 52;

// sum_i floor(x_i 2^(B - e)) 2^(e - B), e the binary exponent of max |x_i| (frexp)
/// A sum that does not depend on the order of its terms nor on how they are split: each term
/// rounded down to a multiple of `2^(e - SUM_BITS)` and the integers added exactly; the same
/// bits as `sphkit.mpi.reduce.exact_sum` over any number of ranks.
pub fn exact_sum(x: &[f64]) -> f64 {
    let top = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if top == 0.0 || !top.is_finite() {
        return x.iter().sum();
    }
    let e = frexp_exponent(top);
    let scale = pow2(SUM_BITS - e);
    let total: i128 = x.iter().map(|&v| (v * scale).floor() as i64 as i128).sum();
    total as f64 * pow2(e - SUM_BITS)
}

/// The exponent e of `x = m 2^e`, `0.5 <= |m| < 1` (C's frexp), for finite nonzero x.
fn frexp_exponent(x: f64) -> i32 {
    let bits = x.abs().to_bits();
    let biased = ((bits >> 52) & 0x7ff) as i32;
    if biased == 0 {
        // subnormal: scale into the normal range first
        return frexp_exponent(x * pow2(64)) - 64;
    }
    biased - 1022
}

/// 2^k, exactly, for the exponents of normal numbers.
fn pow2(k: i32) -> f64 {
    if k > 1023 {
        return pow2(1023) * pow2(k - 1023);
    }
    if k < -1022 {
        return pow2(-1022) * pow2(k + 1022);
    }
    f64::from_bits(((k + 1023) as u64) << 52)
}

/// The time bin of a step `dt` on the ladder `dt_max / 2^k`: the smallest k with
/// `dt_max / 2^k <= dt` (at most [`MAX_BIN`]).
#[inline]
pub fn time_bin(dt: f64, dt_max: f64) -> u8 {
    let mut k = 0u8;
    let mut step = dt_max;
    while step > dt && k < MAX_BIN {
        step *= 0.5;
        k += 1;
    }
    k
}

impl<const D: usize> Simulation<D> {
    /// Each particle's own time step (tree order).
    pub fn particle_timesteps(&self) -> Vec<f64> {
        let u_floor = self.energy_floor();
        (0..self.pos.len()).into_par_iter().map(|i| self.own_timestep(i, u_floor)).collect()
    }

    /// Particle i's own time step, with the energy criterion's floor `u_floor`.
    pub(super) fn own_timestep(&self, i: usize, u_floor: f64) -> f64 {
        let p = StepInput {
            h: self.h[i],
            v_sig: self.v_sig[i],
            acc: self.acc[i],
            u: self.u[i],
            dudt: self.dudt[i],
        };
        particle_timestep(&self.opts, &p, u_floor)
    }

    /// The energy criterion's floor: `energy_floor` times the mass-weighted mean u.
    pub(super) fn energy_floor(&self) -> f64 {
        self.opts.energy_floor * self.mean_u()
    }

    /// The mass-weighted mean u (an exact sum with `ordered_sums`).
    pub(super) fn mean_u(&self) -> f64 {
        if self.opts.ordered_sums {
            let mu: Vec<f64> = self.mass.iter().zip(&self.u).map(|(m, u)| m * u).collect();
            return exact_sum(&mu) / exact_sum(&self.mass);
        }
        let mass: f64 = self.mass.iter().sum();
        self.mass.iter().zip(&self.u).map(|(m, u)| m * u).sum::<f64>() / mass
    }

    /// Particles per time bin if each took its own step on the ladder below the largest step
    /// (bin 0 = the largest particle step, rounded down to the ladder of the global step
    /// `dt * 2^k`); the sum over bins of `count * 2^bin / 2^deepest` is the share of updates
    /// block time steps would need relative to this global step.
    pub fn bin_histogram(&self) -> Vec<u64> {
        let dts = self.particle_timesteps();
        let dt_min = dts.iter().copied().fold(f64::INFINITY, f64::min);
        let dt_max_own = dts.iter().copied().fold(0.0, f64::max);
        // the ladder: dt_min * 2^m >= dt_max_own, bins counted from the top
        let levels = time_bin(dt_min, dt_max_own.max(dt_min));
        let top = dt_min * 2f64.powi(levels as i32);
        let mut hist = vec![0u64; levels as usize + 1];
        for dt in dts {
            hist[time_bin(dt, top).min(levels) as usize] += 1;
        }
        hist
    }

    /// The next global time step: the smallest particle step.
    pub(super) fn timestep(&self) -> Result<f64> {
        let dt = self.particle_timesteps().into_iter().fold(f64::INFINITY, f64::min);
        if !dt.is_finite() || dt <= 1e-300 {
            return Err(SphError::TimestepTooSmall { dt, time: self.time });
        }
        Ok(dt)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bins_are_the_power_of_two_ladder() {
        assert_eq!(time_bin(1.0, 1.0), 0);
        assert_eq!(time_bin(0.99, 1.0), 1);
        assert_eq!(time_bin(0.5, 1.0), 1);
        assert_eq!(time_bin(0.26, 1.0), 2);
        assert_eq!(time_bin(2.0, 1.0), 0);
        assert_eq!(time_bin(0.0, 1.0), MAX_BIN);
        for k in 0..20u8 {
            let dt = 0.37f64 / 2f64.powi(k as i32);
            let b = time_bin(dt, 1.0);
            let step = 1.0 / 2f64.powi(b as i32);
            assert!(step <= dt && 2.0 * step > dt, "k = {k}: bin {b}");
        }
    }

    #[test]
    fn exact_sums_do_not_depend_on_the_order() {
        let x: Vec<f64> = (0..1000).map(|i| ((i * 7919) % 1000) as f64 * 1.37e-3 + 1e-9).collect();
        let mut y = x.clone();
        y.reverse();
        y.rotate_left(333);
        assert_eq!(exact_sum(&x).to_bits(), exact_sum(&y).to_bits());
        let plain: f64 = x.iter().sum();
        assert!((exact_sum(&x) - plain).abs() < 1e-12 * plain);
        assert_eq!(frexp_exponent(1.0), 1);
        assert_eq!(frexp_exponent(0.75), 0);
        assert_eq!(frexp_exponent(1e-310), -1029);
        assert_eq!(exact_sum(&[0.0, 0.0]), 0.0);
    }

    #[test]
    fn each_criterion_limits_the_step() {
        let o = HydroOptions::default();
        let p = StepInput::<1> { h: 1.0, v_sig: 2.0, acc: [0.0], u: 1.0, dudt: 0.0 };
        assert_eq!(particle_timestep(&o, &p, 0.0), o.courant * 0.5 / 2.0);
        let p = StepInput::<1> { h: 1.0, v_sig: 0.0, acc: [8.0], u: 1.0, dudt: 0.0 };
        assert_eq!(particle_timestep(&o, &p, 0.0), o.force_factor * (0.5f64 / 8.0).sqrt());
        let p = StepInput::<1> { h: 1.0, v_sig: 0.0, acc: [0.0], u: 1.0, dudt: -4.0 };
        assert_eq!(particle_timestep(&o, &p, 1.0), o.energy_factor * 2.0 / 4.0);
    }
}
