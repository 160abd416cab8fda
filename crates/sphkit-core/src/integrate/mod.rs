//! The simulation: particle state between steps and the kick-drift-kick leapfrog, one concern
//! per file:
//!
//! - `mod.rs` (here): the [`Simulation`] and its particle arrays, set-up, the caller's order;
//! - [`timestep`]: how a particle chooses its step (Courant, force and energy criteria);
//! - [`leapfrog`]: the kick-drift-kick scheduler (`step`, `advance_to`), kicks and the corrector;
//! - [`evaluate`]: tree rebuilds (and the reordering of every array), density and force loops;
//! - [`diagnostics`]: conserved quantities and the time split of the steps;
//! - [`state`]: the whole state as plain data, for restart files.
//!
//! Memory layout: one array per field, every array in the current tree order (rebuilt after
//! each drift); `id[i]` is particle i's index in the caller's order.

use crate::error::{Result, SphError};
use crate::hydro::pressure_energy::Smoothed;
use crate::hydro::{HydroOptions, Switch};
use crate::kernel::KernelKind;
use crate::particles::check_field;
use crate::smoothing::initial_guess;
use crate::space::{check_finite, Periodic};
use crate::tree::{KdTree, DEFAULT_LEAFSIZE};
use rayon::prelude::*;

pub mod blocks;
pub mod diagnostics;
mod evaluate;
pub mod leapfrog;
mod state;
#[cfg(test)]
mod testing;
pub mod timestep;

pub use diagnostics::{Diagnostics, Timing};
pub use state::State;

/// Initial particle state, caller's order.
pub struct InitialState<'a, const D: usize> {
    /// Positions.
    pub pos: &'a [[f64; D]],
    /// Velocities.
    pub vel: &'a [[f64; D]],
    /// Masses.
    pub mass: &'a [f64],
    /// Specific internal energies.
    pub u: &'a [f64],
    /// Optional first guess of h (support radii).
    pub h: Option<&'a [f64]>,
    /// Periodic box lengths, or None for open boundaries.
    pub boxsize: Option<[f64; D]>,
}

/// An SPH simulation in `D` dimensions.
pub struct Simulation<const D: usize> {
    kernel: KernelKind,
    opts: HydroOptions,
    periodic: Option<Periodic<D>>,
    tree: KdTree<D>,
    /// Caller's index of each particle.
    pub id: Vec<u32>,
    /// Positions.
    pub pos: Vec<[f64; D]>,
    /// Velocities.
    pub vel: Vec<[f64; D]>,
    /// Masses.
    pub mass: Vec<f64>,
    /// Specific internal energies.
    pub u: Vec<f64>,
    /// Smoothing lengths (support radii).
    pub h: Vec<f64>,
    /// Viscosity parameters.
    pub alpha: Vec<f64>,
    /// Densities.
    pub rho: Vec<f64>,
    /// Grad-h terms.
    pub omega: Vec<f64>,
    /// Pressures.
    pub pressure: Vec<f64>,
    /// Smoothed energy densities (pressure-energy SPH; else zero).
    pub smoothed: Vec<Smoothed>,
    /// Sound speeds.
    pub sound: Vec<f64>,
    /// Velocity divergences.
    pub div_v: Vec<f64>,
    /// Magnitudes of the velocity curl.
    pub curl_v: Vec<f64>,
    /// Neighbour counts.
    pub neighbours: Vec<u32>,
    /// Accelerations.
    pub acc: Vec<[f64; D]>,
    /// du/dt.
    pub dudt: Vec<f64>,
    /// Total energy rate `de/dt = du/dt + v . a`, v the velocity the forces were evaluated with.
    pub dedt: Vec<f64>,
    dalpha: Vec<f64>,
    v_sig: Vec<f64>,
    /// Individual time steps: bins, step ends, predicted v and u.
    pub blocks: blocks::Blocks<D>,
    /// Current time.
    pub time: f64,
    /// Time step the next step will take.
    pub dt: f64,
    /// Steps taken.
    pub steps: u64,
    /// Particle updates so far (particles times steps).
    pub updates: u64,
    /// Conserved quantities, one entry per step (and the initial state).
    pub log: Vec<Diagnostics>,
    /// Time split of the steps.
    pub timing: Timing,
}

impl<const D: usize> Simulation<D> {
    /// Set up a simulation: check the state, compute densities, forces and the first step.
    pub fn new(init: InitialState<'_, D>, kernel: KernelKind, opts: HydroOptions) -> Result<Self> {
        opts.check()?;
        if !kernel.has_gradient() {
            return Err(SphError::invalid(
                "kernel",
                format!(
                    "{} cannot be used for forces: its gradient vanishes inside the support, so no \
                     pressure force acts; choose e.g. cubic_spline or wendland_c2",
                    kernel.name()
                ),
            ));
        }
        let n = init.pos.len();
        if n < 2 {
            return Err(SphError::invalid("pos", "a simulation needs at least 2 particles"));
        }
        check_finite(init.pos, "pos")?;
        check_finite(init.vel, "vel")?;
        if init.vel.len() != n {
            return Err(SphError::invalid(
                "vel",
                format!("has {} rows but pos has {n}", init.vel.len()),
            ));
        }
        check_field(init.mass, n, "mass", true)?;
        check_field(init.u, n, "u", false)?;
        if let Some(i) = init.u.iter().position(|&v| v < 0.0) {
            return Err(SphError::invalid(
                "u",
                format!("must be >= 0, got u[{i}] = {}", init.u[i]),
            ));
        }
        if let Some(h) = init.h {
            check_field(h, n, "h", true)?;
        }
        let periodic = init.boxsize.map(Periodic::new).transpose()?;
        if let Some(p) = &periodic {
            p.check_inside(init.pos, "pos")?;
        }
        let tree = KdTree::new(init.pos, init.boxsize, DEFAULT_LEAFSIZE)?;
        let perm: Vec<usize> = tree.permutation().iter().map(|&p| p as usize).collect();
        let take = |v: &[f64]| perm.iter().map(|&p| v[p]).collect::<Vec<f64>>();
        let h = match init.h {
            Some(h) => take(h),
            None => initial_guess(&tree, opts.eta, kernel.support())?,
        };
        let mut sim = Simulation {
            kernel,
            opts,
            periodic,
            id: perm.iter().map(|&p| p as u32).collect(),
            pos: tree.points().to_vec(),
            vel: perm.iter().map(|&p| init.vel[p]).collect(),
            mass: take(init.mass),
            u: take(init.u),
            h,
            alpha: vec![
                if opts.switch == Switch::Constant {
                    opts.alpha_max
                } else {
                    opts.alpha_min
                };
                n
            ],
            rho: vec![0.0; n],
            omega: vec![1.0; n],
            pressure: vec![0.0; n],
            smoothed: vec![Smoothed::default(); n],
            sound: vec![0.0; n],
            div_v: vec![0.0; n],
            curl_v: vec![0.0; n],
            neighbours: vec![0; n],
            acc: vec![[0.0; D]; n],
            dudt: vec![0.0; n],
            dedt: vec![0.0; n],
            dalpha: vec![0.0; n],
            v_sig: vec![0.0; n],
            blocks: blocks::Blocks::default(),
            tree,
            time: 0.0,
            dt: 0.0,
            steps: 0,
            updates: 0,
            log: Vec::new(),
            timing: Timing::default(),
        };
        let (vel, u) = (sim.vel.clone(), sim.u.clone());
        sim.evaluate(&vel, &u, 0.0)?;
        sim.dt = sim.timestep()?;
        sim.log.push(sim.diagnostics());
        Ok(sim)
    }

    /// The kernel.
    pub fn kernel(&self) -> KernelKind {
        self.kernel
    }

    /// The scheme options.
    pub fn options(&self) -> &HydroOptions {
        &self.opts
    }

    /// Periodic box lengths, if any.
    pub fn boxsize(&self) -> Option<[f64; D]> {
        self.periodic.map(|p| p.length)
    }

    /// A per-particle field in the caller's order.
    pub fn caller_order<T: Copy + Send + Sync>(&self, v: &[T]) -> Vec<T> {
        gather(&self.caller_slots(), v)
    }

    /// For each particle in the caller's order, its index in the core's order (the inverse of
    /// `id`), to put many fields in the caller's order with [`gather`].
    pub fn caller_slots(&self) -> Vec<u32> {
        let mut slots = vec![0u32; self.id.len()];
        for (i, &id) in self.id.iter().enumerate() {
            slots[id as usize] = i as u32;
        }
        slots
    }
}

/// `v[slots[k]]` for every k, in parallel.
pub fn gather<T: Copy + Send + Sync>(slots: &[u32], v: &[T]) -> Vec<T> {
    slots.par_iter().map(|&i| v[i as usize]).collect()
}
