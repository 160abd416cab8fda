//! The simulation: particle state between steps, and the kick-drift-kick leapfrog with a global
//! time step from the Courant condition on the signal velocity and a force criterion
//! (Monaghan 1992, ARA&A 30, 543, Sec. 10; P12 Sec. 2.5; Price et al. 2018, PASA 35, e031, eq. 72-74).
//!
//! Memory layout: one array per field, every array in the current tree order (rebuilt after
//! each drift); `id[i]` is particle i's index in the caller's order.

use crate::eos::IdealGas;
use crate::error::{Result, SphError};
use crate::hydro::density::density_loop;
use crate::hydro::force::{force_loop, ForceInput};
use crate::hydro::viscosity::{balsara, switch_rate};
use crate::hydro::HydroOptions;
use crate::kernel::{with_kernel, Kernel, KernelKind};
use crate::particles::check_field;
use crate::smoothing::{initial_guess, HRhoOptions};
use crate::space::{check_finite, Periodic};
use crate::tree::{KdTree, DEFAULT_LEAFSIZE};
use rayon::prelude::*;
use std::time::Instant;

mod state;
pub use state::State;

/// Conserved quantities at one time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Diagnostics {
    /// Time.
    pub time: f64,
    /// Total mass.
    pub mass: f64,
    /// Total linear momentum (x, y, z; unused axes 0).
    pub momentum: [f64; 3],
    /// Kinetic energy.
    pub kinetic: f64,
    /// Internal energy.
    pub internal: f64,
}

/// Wall-clock seconds spent in each part of the steps so far.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Timing {
    /// Tree builds and reordering.
    pub tree: f64,
    /// Density loops (h-rho iteration, div v, curl v).
    pub density: f64,
    /// Force loops.
    pub force: f64,
    /// Kicks, drifts, equation of state, time steps, diagnostics.
    pub integrate: f64,
}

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
    eos: IdealGas,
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
    dalpha: Vec<f64>,
    v_sig: Vec<f64>,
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
            eos: IdealGas { gamma: opts.gamma },
            periodic,
            id: perm.iter().map(|&p| p as u32).collect(),
            pos: tree.points().to_vec(),
            vel: perm.iter().map(|&p| init.vel[p]).collect(),
            mass: take(init.mass),
            u: take(init.u),
            h,
            alpha: vec![if opts.switch { opts.alpha_min } else { opts.alpha_max }; n],
            rho: vec![0.0; n],
            omega: vec![1.0; n],
            pressure: vec![0.0; n],
            sound: vec![0.0; n],
            div_v: vec![0.0; n],
            curl_v: vec![0.0; n],
            neighbours: vec![0; n],
            acc: vec![[0.0; D]; n],
            dudt: vec![0.0; n],
            dalpha: vec![0.0; n],
            v_sig: vec![0.0; n],
            tree,
            time: 0.0,
            dt: 0.0,
            steps: 0,
            updates: 0,
            log: Vec::new(),
            timing: Timing::default(),
        };
        let (vel, u) = (sim.vel.clone(), sim.u.clone());
        sim.evaluate(&vel, &u)?;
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

    /// One kick-drift-kick step of length `min(dt, dt_max)`.
    pub fn step(&mut self, dt_max: f64) -> Result<()> {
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
        self.evaluate(&vel_pred, &u_pred)?;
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
    /// returns the steps taken.
    pub fn advance_to(&mut self, t_end: f64, max_steps: u64) -> Result<u64> {
        let mut taken = 0;
        while self.time < t_end && taken < max_steps {
            let remaining = t_end - self.time;
            // avoid a sliver of a last step
            let dt_max = if remaining < 1.5 * self.dt && remaining > self.dt {
                0.5 * remaining
            } else {
                remaining
            };
            self.step(dt_max)?;
            if t_end - self.time < 1e-12 * t_end.abs().max(1.0) {
                self.time = t_end;
            }
            taken += 1;
        }
        Ok(taken)
    }

    fn kick(&mut self, half: f64) {
        let (amin, amax) = (self.opts.alpha_min, self.opts.alpha_max);
        self.vel.par_iter_mut().zip(self.acc.par_iter()).for_each(|(v, a)| {
            for k in 0..D {
                v[k] += half * a[k];
            }
        });
        self.u.par_iter_mut().zip(self.dudt.par_iter()).for_each(|(u, du)| *u += half * du);
        if self.opts.switch {
            self.alpha
                .par_iter_mut()
                .zip(self.dalpha.par_iter())
                .for_each(|(a, da)| *a = (*a + half * da).clamp(amin, amax));
        }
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

    /// Rebuild the tree on the current positions and put every array in its order.
    fn rebuild(&mut self) -> Result<()> {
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
        reorder(&mut self.dalpha, &perm);
        self.tree = tree;
        self.timing.tree += t.elapsed().as_secs_f64();
        Ok(())
    }

    /// Densities, pressures and forces at the current positions with velocities `vel` and
    /// energies `u` (predicted to the current time).
    fn evaluate(&mut self, vel: &[[f64; D]], u: &[f64]) -> Result<()> {
        with_kernel!(self.kernel, K => {
            self.density_with::<K>(vel)?;
            self.forces_with::<K>(vel, u)
        })
    }

    /// Forces only (densities unchanged), for the corrector iterations.
    fn forces(&mut self, vel: &[[f64; D]], u: &[f64]) -> Result<()> {
        with_kernel!(self.kernel, K => self.forces_with::<K>(vel, u))
    }

    fn density_with<K: Kernel>(&mut self, vel: &[[f64; D]]) -> Result<()> {
        let t = Instant::now();
        let hopts = HRhoOptions { eta: self.opts.eta, tol: self.opts.h_tol, max_iter: 100 };
        let dens = density_loop::<K, D>(&self.tree, &self.mass, vel, &self.h, &hopts);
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
        for (i, d) in dens.iter().enumerate() {
            self.h[i] = d.h;
            self.rho[i] = d.rho;
            self.omega[i] = d.omega;
            self.div_v[i] = d.div_v;
            self.curl_v[i] = d.curl_v;
            self.neighbours[i] = d.neighbours;
        }
        self.timing.density += t.elapsed().as_secs_f64();
        Ok(())
    }

    fn forces_with<K: Kernel>(&mut self, vel: &[[f64; D]], u: &[f64]) -> Result<()> {
        let t = Instant::now();
        let eos = self.eos;
        for i in 0..self.pos.len() {
            self.pressure[i] = eos.pressure(self.rho[i], u[i]);
            self.sound[i] = eos.sound_speed(u[i]);
        }
        let alpha_eff: Vec<f64> = (0..self.pos.len())
            .map(|i| {
                let f = if self.opts.balsara {
                    balsara(self.div_v[i], self.curl_v[i], self.sound[i], self.h[i])
                } else {
                    1.0
                };
                self.alpha[i] * f
            })
            .collect();
        let support_h: Vec<f64> = self.h.iter().map(|h| K::SUPPORT * h).collect();
        let node_reach = self.tree.node_max(&support_h);
        self.timing.integrate += t.elapsed().as_secs_f64();
        let t = Instant::now();
        let input = ForceInput {
            mass: &self.mass,
            vel,
            u,
            h: &self.h,
            rho: &self.rho,
            omega: &self.omega,
            pressure: &self.pressure,
            sound: &self.sound,
            alpha: &alpha_eff,
        };
        let forces = force_loop::<K, D>(&self.tree, &input, &self.opts, &node_reach);
        for (i, f) in forces.iter().enumerate() {
            self.acc[i] = f.acc;
            self.dudt[i] = f.dudt;
            self.v_sig[i] = f.v_sig;
            self.dalpha[i] =
                switch_rate(&self.opts, self.alpha[i], self.div_v[i], self.sound[i], self.h[i]);
        }
        self.timing.force += t.elapsed().as_secs_f64();
        Ok(())
    }

    // dt = min_i min(C_cour h_M,i / v_sig,i, C_force sqrt(h_M,i / |a_i|),
    //                C_u (u_i + eps u_mean) / |du_i/dt|),  h_M = h / 2
    /// The next global time step. The energy criterion keeps the change of u in a step below a
    /// fraction `C_u` of the particle's own u or, for gas much colder than the mean (a shock
    /// running into cold gas), of `eps = energy_floor` times the mass-weighted mean u.
    fn timestep(&self) -> Result<f64> {
        let (cc, cf, cu) = (self.opts.courant, self.opts.force_factor, self.opts.energy_factor);
        let mass: f64 = self.mass.iter().sum();
        let u_mean = self.mass.iter().zip(&self.u).map(|(m, u)| m * u).sum::<f64>() / mass;
        let u_floor = self.opts.energy_floor * u_mean;
        let dt = (0..self.pos.len())
            .into_par_iter()
            .map(|i| {
                let hm = 0.5 * self.h[i];
                let a2: f64 = self.acc[i].iter().map(|a| a * a).sum();
                let courant =
                    if self.v_sig[i] > 0.0 { cc * hm / self.v_sig[i] } else { f64::INFINITY };
                let force = if a2 > 0.0 { cf * (hm / a2.sqrt()).sqrt() } else { f64::INFINITY };
                let du = self.dudt[i].abs();
                let energy = if cu > 0.0 && du > 0.0 {
                    cu * (self.u[i] + u_floor) / du
                } else {
                    f64::INFINITY
                };
                courant.min(force).min(energy)
            })
            .reduce(|| f64::INFINITY, f64::min);
        if !dt.is_finite() || dt <= 1e-300 {
            return Err(SphError::TimestepTooSmall { dt, time: self.time });
        }
        Ok(dt)
    }

    /// Mass, momentum and energies now.
    pub fn diagnostics(&self) -> Diagnostics {
        let mut momentum = [0.0; 3];
        let (mut mass, mut kinetic, mut internal) = (0.0, 0.0, 0.0);
        for i in 0..self.pos.len() {
            let m = self.mass[i];
            mass += m;
            let mut v2 = 0.0;
            for a in 0..D {
                momentum[a] += m * self.vel[i][a];
                v2 += self.vel[i][a] * self.vel[i][a];
            }
            kinetic += 0.5 * m * v2;
            internal += m * self.u[i];
        }
        Diagnostics { time: self.time, mass, momentum, kinetic, internal }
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
