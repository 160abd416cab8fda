//! The force loop: momentum and energy equations of grad-h SPH (density-energy, or
//! pressure-energy with [`ForceInput::smoothed`]) with artificial viscosity and conductivity, over all pairs with `r < max(h_i, h_j)`, found by one tree walk per leaf.
//!
//! Each pair's contributions to i and to j are computed from the same numbers in opposite
//! order, so they are exactly opposite and linear momentum is conserved to round-off.

use super::exchange::{pair_energy_rate, Entry, Exchange, Ledger};
use super::pressure_energy::{PairFactor, Smoothed};
use super::viscosity::{conduction_limit, conduction_speed, viscous_pi};
use super::HydroOptions;
use crate::kernel::{GradScale, Kernel};
use crate::parallel::with_avx2;
use crate::space::Metric;
use crate::tree::{with_metric, KdTree, NearScan};
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicU8, Ordering};

/// Per-particle inputs of the force loop (tree order).
pub struct ForceInput<'a, const D: usize> {
    /// Masses.
    pub mass: &'a [f64],
    /// Velocities (predicted to the force time).
    pub vel: &'a [[f64; D]],
    /// Specific internal energies (predicted).
    pub u: &'a [f64],
    /// Smoothing lengths (support radii).
    pub h: &'a [f64],
    /// Densities.
    pub rho: &'a [f64],
    /// Grad-h terms.
    pub omega: &'a [f64],
    /// Pressures (pressure-energy SPH: the smoothed pressures).
    pub pressure: &'a [f64],
    /// Pressure-energy SPH's smoothed energy densities; None for density-energy SPH.
    pub smoothed: Option<&'a [Smoothed]>,
    /// Sound speeds.
    pub sound: &'a [f64],
    /// Viscosity parameters times the Balsara factor.
    pub alpha: &'a [f64],
}

/// What the force loop finds for one particle.
#[derive(Debug, Clone, Copy)]
pub struct ForceOut<const D: usize> {
    /// Acceleration.
    pub acc: [f64; D],
    /// du/dt.
    pub dudt: f64,
    /// Largest signal velocity with any neighbour (for the Courant condition).
    pub v_sig: f64,
    /// The deepest time bin among the neighbours (with a [`BinLimiter`]; else 0).
    pub deepest: u8,
    /// Energy per unit mass from the pairwise exchange (with an [`Exchange`]; else 0).
    pub exchange: f64,
}

impl<const D: usize> Default for ForceOut<D> {
    fn default() -> Self {
        ForceOut { acc: [0.0; D], dudt: 0.0, v_sig: 0.0, deepest: 0, exchange: 0.0 }
    }
}

/// The time-step limiter's neighbour information, gathered by the force loop over the same
/// pairs that exchange forces (`r < max(h_i, h_j)`), so that it needs no tree walk of its own
/// and no particle that feels a force sleeps through it: each active particle finds the
/// deepest bin among its neighbours (Saitoh & Makino 2009) and asks each neighbour for a bin
/// no shallower than its own minus `spread` (Durier & Dalla Vecchia 2012). The `hot`
/// particles share one bin, so a pair of two hot particles is left to the scheduler.
pub struct BinLimiter<'a> {
    /// Every particle's current time bin.
    pub bins: &'a [u8],
    /// The bin each particle is asked for (raised with `fetch_max`, so the order of the
    /// requests does not matter).
    pub need: &'a [AtomicU8],
    /// Bins between neighbours at most (2: steps at most 4 times apart).
    pub spread: u8,
    /// The particles that share one bin (None: none).
    pub hot: Option<&'a [bool]>,
    /// Set for the particles that are not hot but have a hot neighbour (with `hot`).
    pub adjacent: Option<&'a [AtomicBool]>,
}

impl BinLimiter<'_> {
    /// Pair (i, j) of active particle i: j's bin into i's deepest, i's request to j. A request
    /// below j's bin cannot change j's next bin (which is at least one less than its current
    /// one), so only the others are written.
    #[inline(always)]
    pub fn visit(&self, i: usize, j: usize, deepest: &mut u8) {
        self.visit_bins(i, j, self.bins[i], self.bins[j], deepest);
    }

    /// [`Self::visit`] with the two bins given (the force loop reads them from its records).
    #[inline(always)]
    pub fn visit_bins(&self, i: usize, j: usize, bin_i: u8, bin_j: u8, deepest: &mut u8) {
        let (hot_i, hot_j) = self.hot.map_or((false, false), |h| (h[i], h[j]));
        if hot_i && hot_j {
            return;
        }
        if hot_i != hot_j {
            if let Some(adjacent) = self.adjacent {
                adjacent[if hot_i { j } else { i }].store(true, Ordering::Relaxed);
            }
        }
        *deepest = (*deepest).max(bin_j);
        let ask = bin_i.saturating_sub(self.spread);
        if ask >= bin_j && self.need[j].load(Ordering::Relaxed) < ask {
            self.need[j].fetch_max(ask, Ordering::Relaxed);
        }
    }
}

/// One particle's inputs to the pair terms in one record, so that a neighbour's data is two
/// cache lines instead of one line in each of a dozen arrays.
#[derive(Debug, Clone, Copy)]
struct Record<const D: usize> {
    vel: [f64; D],
    mass: f64,
    u: f64,
    rho: f64,
    pressure: f64,
    sound: f64,
    alpha: f64,
    /// Its kernel gradient's factors.
    grad: GradScale,
    /// `P / (Omega rho^2)` (density-energy SPH), or [`PairFactor::scale`] (pressure-energy SPH).
    p_term: f64,
    /// [`PairFactor::correction`] (pressure-energy SPH; else unused).
    correction: f64,
    /// The start of its current step ([`Exchange::last`]; 0 without an exchange).
    last: f64,
    /// Its time bin ([`BinLimiter::bins`]; 0 without a limiter).
    bin: u8,
    /// Whether it is not evaluated now anywhere ([`Exchange::evaluated`]): the exchange books
    /// its share of a pair in the ledger.
    sleeps: bool,
}

impl<const D: usize> ForceInput<'_, D> {
    /// Every particle's record (tree order).
    fn records<K: Kernel>(
        &self,
        gamma: f64,
        active: Option<&[bool]>,
        limiter: Option<&BinLimiter<'_>>,
        exchange: Option<&Exchange<'_>>,
    ) -> Vec<Record<D>> {
        (0..self.mass.len())
            .into_par_iter()
            .map(|i| Record {
                vel: self.vel[i],
                mass: self.mass[i],
                u: self.u[i],
                rho: self.rho[i],
                pressure: self.pressure[i],
                sound: self.sound[i],
                alpha: self.alpha[i],
                grad: GradScale::of::<K, D>(self.h[i]),
                p_term: match self.smoothed {
                    None => self.pressure[i] / (self.omega[i] * self.rho[i] * self.rho[i]),
                    Some(s) => PairFactor::of(gamma, self.u[i], s[i]).scale,
                },
                correction: self.smoothed.map_or(0.0, |s| s[i].correction),
                last: exchange.map_or(0.0, |e| e.last[i]),
                bin: limiter.map_or(0, |l| l.bins[i]),
                sleeps: exchange.is_some_and(|e| !e.evaluated.or(active).map_or(true, |a| a[i])),
            })
            .collect()
    }
}

/// What particle j (record `b`) adds to particle i (record `a`); returns its terms
/// `(du_ij/dt, f_ij)`, `a_ij = -f_ij rhat`, and `1 / r`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn pair<K: Kernel, const D: usize>(
    a: &Record<D>,
    b: &Record<D>,
    pressure_energy: bool,
    o: &HydroOptions,
    dx: &[f64; D],
    r: f64,
    out: &mut ForceOut<D>,
) -> (f64, f64, f64) {
    // F = dW/dr, zero outside each particle's own support
    let (fi, fj) = (a.grad.dw::<K, D>(r), b.grad.dw::<K, D>(r));
    let rinv = 1.0 / r;
    let mut w = 0.0;
    for k in 0..D {
        w += (a.vel[k] - b.vel[k]) * dx[k];
    }
    w *= rinv; // w_ij = v_ij . rhat
    let (pi_term, pj_term) = if pressure_energy {
        // pressure-energy SPH: the same equations with these terms   (Hopkins 2013, eqs. 16-18)
        let factor = |x: &Record<D>| PairFactor { scale: x.p_term, correction: x.correction };
        (factor(a).term(b.u), factor(b).term(a.u))
    } else {
        // P_i / (Omega_i rho_i^2), per particle
        (a.p_term, b.p_term)
    };
    // dv_i/dt = -sum_j m_j [P_i/(Omega_i rho_i^2) F_i + P_j/(Omega_j rho_j^2) F_j] rhat   (P12 eq. 64)
    let mut scalar = pi_term * fi + pj_term * fj;
    // du_i/dt = P_i/(Omega_i rho_i^2) sum_j m_j w_ij F_i                                   (P12 eq. 65)
    let mut dudt = pi_term * w * fi;
    let inv_rho_bar = 2.0 / (a.rho + b.rho); // 1 / rho_bar, rho_bar = (rho_i + rho_j) / 2
    let f_bar = 0.5 * (fi + fj);
    // viscosity: dv_i/dt -= m_j Pi_ij F_bar rhat; du_i/dt += 1/2 m_j Pi_ij w F_bar        (P12 eqs. 101-104)
    let alpha = 0.5 * (a.alpha + b.alpha);
    let visc = viscous_pi(alpha, o.beta, a.sound, b.sound, w, inv_rho_bar);
    scalar += visc * f_bar;
    dudt += 0.5 * visc * w * f_bar;
    // conductivity: du_i/dt += m_j alpha_u v_sig^u (u_i - u_j) F_bar / rho_bar              (Price 2008, eq. 28)
    if o.alpha_u > 0.0 {
        let vu = conduction_speed(o, a.pressure, b.pressure, inv_rho_bar, w);
        let a_u = o.alpha_u * conduction_limit(o, alpha);
        dudt += a_u * vu * (a.u - b.u) * f_bar * inv_rho_bar;
    }
    let m_j = b.mass;
    for k in 0..D {
        out.acc[k] -= m_j * scalar * dx[k] * rinv;
    }
    out.dudt += m_j * dudt;
    // signal velocity for the time step: (c_i + c_j)/2 - beta min(w, 0)   (Monaghan 1997)
    let v_sig = 0.5 * (a.sound + b.sound) - o.beta * w.min(0.0);
    out.v_sig = out.v_sig.max(v_sig);
    (m_j * dudt, m_j * scalar, rinv)
}

/// Accelerations, du/dt and signal velocities of every particle (tree order).
/// `node_reach` is the tree's per-node largest support radius ([`KdTree::node_max`]). With
/// `active`, only the particles marked true are computed (from all their neighbours, active or
/// not); the others' entries stay zero. With `limiter`, the neighbour bins of the time-step
/// limiter are gathered too. With `order` (a unique key per particle), each particle sums its
/// pairs in the order of its neighbours' keys, so the results do not depend on the tree (see
/// [`super::density::density_loop`]). With an `exchange` (individual steps with total-energy
/// kicks), each computed particle's [`ForceOut::exchange`] and the ledger of what the others
/// receive, in leaf order (else empty).
#[allow(clippy::too_many_arguments)]
pub fn force_loop<K: Kernel, const D: usize>(
    tree: &KdTree<D>,
    input: &ForceInput<'_, D>,
    opts: &HydroOptions,
    node_reach: &[f64],
    active: Option<&[bool]>,
    limiter: Option<&BinLimiter<'_>>,
    order: Option<&[u32]>,
    exchange: Option<&Exchange<'_>>,
) -> (Vec<ForceOut<D>>, Vec<Ledger>) {
    let mut out = vec![ForceOut::default(); tree.len()];
    let slices = tree.leaf_slices(&mut out);
    let pts = tree.points();
    let h = input.h;
    let rec = input.records::<K>(opts.gamma, active, limiter, exchange);
    let pressure_energy = input.smoothed.is_some();
    // (the flags themselves: a scan of every leaf touches one byte per particle, not a record)
    let is_active = |i: usize| active.map_or(true, |a| a[i]);
    let ledger = with_metric!(tree, metric => {
        slices.into_par_iter().enumerate().map_init(
            || (NearScan::default(), Vec::<u64>::new()),
            |(near, pairs), (li, outs)| with_avx2(#[inline(always)] || {
                let mut ledger = Ledger::new();
                let leaf = tree.first_leaf() + li;
                let nd = tree.nodes()[leaf];
                let range = nd.start as usize..nd.end as usize;
                if !range.clone().any(is_active) {
                    return ledger;
                }
                // the leaves near the active particles, within their largest support
                let computed = range.clone().filter(|&i| is_active(i));
                let reach = computed.clone().map(|i| K::SUPPORT * h[i]).fold(0.0, f64::max);
                tree.near_scan_collect(metric, leaf, computed, reach, Some(node_reach), near);
                for (o, i) in outs.iter_mut().zip(range) {
                    if !is_active(i) {
                        continue;
                    }
                    let x = &pts[i];
                    let hi = K::SUPPORT * h[i];
                    o.v_sig = input.sound[i];
                    let mut visit = pair_fn(#[inline(always)] |j: usize, r2: f64| {
                        let dx = metric.separation(x, &pts[j]);
                        let r = r2.sqrt();
                        let (a, b) = (&rec[i], &rec[j]);
                        let (dudt, f, rinv) = pair::<K, D>(a, b, pressure_energy, opts, &dx, r, o);
                        if let Some(l) = limiter {
                            l.visit_bins(i, j, a.bin, b.bin, &mut o.deepest);
                        }
                        if let Some(ex) = exchange {
                            // the energy of the pair's interval: to i, and from j if j sleeps
                            let de = pair_energy_rate(dudt, f, &a.vel, &dx, rinv)
                                * ex.interval(a.last, b.last);
                            o.exchange += de;
                            if b.sleeps {
                                let de = -a.mass / b.mass * de;
                                ledger.push(Entry { j: j as u32, i: i as u32, de });
                            }
                        }
                    });
                    let inside = pair_test(#[inline(always)] |j: usize, r2: f64| {
                        let hij = hi.max(K::SUPPORT * h[j]);
                        r2 < hij * hij && j != i && r2 > 0.0
                    });
                    match order {
                        None => tree.near_pairs(metric, x, hi, node_reach, near, #[inline(always)] |j, r2| {
                            if inside(j, r2) {
                                visit(j, r2);
                            }
                        }),
                        Some(keys) => {
                            // (key, tree position) packed in one integer: sorting those is
                            // cheaper than sorting records; r^2 is recomputed (the same bits)
                            pairs.clear();
                            tree.near_pairs(metric, x, hi, node_reach, near, |j, r2| {
                                if inside(j, r2) {
                                    pairs.push((keys[j] as u64) << 32 | j as u64);
                                }
                            });
                            pairs.sort_unstable();
                            for &p in pairs.iter() {
                                let j = (p & 0xffff_ffff) as usize;
                                visit(j, metric.dist2(x, &pts[j]));
                            }
                        }
                    }
                }
                ledger
            }),
        ).collect::<Vec<Ledger>>()
    });
    (out, ledger)
}

/// A pair visit, as a closure that its attribute can inline into the caller (attributes on
/// closures are allowed only in argument position).
#[inline(always)]
fn pair_fn<F: FnMut(usize, f64)>(f: F) -> F {
    f
}

/// A pair test, likewise.
#[inline(always)]
fn pair_test<F: Fn(usize, f64) -> bool>(f: F) -> F {
    f
}
