//! Smoothing lengths: the lecture notes' rule (h = distance to the k-th nearest particle, the
//! particle itself counted) and the h-rho iteration of modern codes,
//! `h_i = eta (m_i / rho_i)^(1/d)` with h the kernel's support radius (Price 2012, JCP 231, 759,
//! eq. 10 in this support convention), solved per particle by Newton-Raphson with bisection as the
//! fallback.
//!
//! Neighbour number implied by `eta`: the support sphere of radius `h` holds
//! `N = V_d eta^d` particles of a uniform medium (`V_d` = 2, pi, 4 pi / 3), e.g. eta = 2.4 gives
//! 4.8, 18.1, 57.9 neighbours in 1, 2, 3D (Phantom's hfact = 1.2 with support 2h).

use crate::error::{Result, SphError};
use crate::kernel::Kernel;
use crate::parallel::by_lanes;
use crate::tree::KdTree;
use rayon::prelude::*;

/// Options of the h-rho iteration.
#[derive(Debug, Clone, Copy)]
pub struct HRhoOptions {
    /// `h = eta (m / rho)^(1/d)`, h the support radius.
    pub eta: f64,
    /// Relative tolerance on h.
    pub tol: f64,
    /// Iterations per particle before giving up.
    pub max_iter: usize,
}

impl Default for HRhoOptions {
    fn default() -> Self {
        HRhoOptions { eta: 2.4, tol: 1e-10, max_iter: 100 }
    }
}

impl HRhoOptions {
    /// Check the options; errors name the argument.
    pub fn check(&self) -> Result<()> {
        if !(self.eta.is_finite() && self.eta > 0.0) {
            return Err(SphError::invalid(
                "eta",
                format!("must be finite and > 0, got {}", self.eta),
            ));
        }
        if !(self.tol > 0.0 && self.tol < 0.1) {
            return Err(SphError::invalid("tol", format!("must be in (0, 0.1), got {}", self.tol)));
        }
        if self.max_iter == 0 {
            return Err(SphError::invalid("max_iter", "must be >= 1"));
        }
        Ok(())
    }
}

/// Expected neighbour number for `eta` in `dim` dimensions: `V_d eta^d`.
pub fn neighbour_number(eta: f64, dim: usize) -> f64 {
    let unit_volume = [2.0, std::f64::consts::PI, 4.0 / 3.0 * std::f64::consts::PI][dim - 1];
    unit_volume * eta.powi(dim as i32)
}

/// One particle's solution of the h-rho iteration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HRho {
    /// Smoothing length (support radius).
    pub h: f64,
    /// Density at that h.
    pub rho: f64,
    /// Grad-h term `Omega = 1 + h / (d rho) drho/dh`.
    pub omega: f64,
    /// Neighbours inside the support, the particle itself included.
    pub neighbours: u32,
    /// Whether the iteration met the tolerance.
    pub converged: bool,
}

/// Reusable per-thread buffers of the solver.
#[derive(Default)]
pub struct Scratch {
    /// Candidate neighbours `(r, m_j)`.
    pub cache: Vec<(f64, f64)>,
    /// Tree walk stack.
    pub stack: Vec<usize>,
}

/// `h_i` = distance to the k-th nearest particle (i itself counted), in tree order.
pub fn knn_smoothing_length<const D: usize>(tree: &KdTree<D>, k: usize) -> Result<Vec<f64>> {
    tree.check_k(k)?;
    let mut h = vec![0.0; tree.len()];
    let ptr = crate::parallel::SharedMut(h.as_mut_ptr());
    tree.knn_each_own_unsorted(k, |i, row| {
        // SAFETY: each tree position i is visited exactly once.
        unsafe { *ptr.get().add(i) = row[k - 1].0.sqrt() };
    });
    check_positive_h(tree, &h)?;
    Ok(h)
}

/// `(h, rho)` in tree order with h from the k-th neighbour and `rho_i = sum_j m_j W(r_ij, h_i)`
/// over those same neighbours (all that a kernel of support h can see). Compact kernels only.
pub fn knn_density<K: Kernel, const D: usize>(
    tree: &KdTree<D>,
    k: usize,
    mass: &[f64],
) -> Result<(Vec<f64>, Vec<f64>)> {
    debug_assert!(K::SUPPORT == 1.0);
    tree.check_k(k)?;
    let n = tree.len();
    let (mut h, mut rho) = (vec![0.0; n], vec![0.0; n]);
    let (hp, rp) =
        (crate::parallel::SharedMut(h.as_mut_ptr()), crate::parallel::SharedMut(rho.as_mut_ptr()));
    tree.knn_each_own_unsorted(k, |i, row| {
        let hi = row[k - 1].0.sqrt();
        // rho_i = sum_j m_j W(r_ij, h_i)   (lecture notes; Monaghan 1992 eq. 2.7)
        let sum: f64 = row.iter().map(|&(d2, j)| mass[j as usize] * K::w::<D>(d2.sqrt(), hi)).sum();
        // SAFETY: each tree position i is visited exactly once.
        unsafe {
            *hp.get().add(i) = hi;
            *rp.get().add(i) = sum;
        }
    });
    check_positive_h(tree, &h)?;
    Ok((h, rho))
}

/// Refuse zero smoothing lengths (more than k particles at one position).
fn check_positive_h<const D: usize>(tree: &KdTree<D>, h: &[f64]) -> Result<()> {
    if let Some(i) = h.iter().position(|&v| v <= 0.0) {
        return Err(SphError::invalid(
            "pos",
            format!(
                "particle {} has k or more particles at its exact position, so h = 0; \
                 remove duplicates or raise k",
                tree.permutation()[i]
            ),
        ));
    }
    Ok(())
}

/// Newton-Raphson with bisection fallback for `rho(h) = m_i (eta / h)^d` over the cached
/// neighbours `(r_j, m_j)`, which hold every particle within `radius` of particle i.
///
/// Returns the solution at the last h evaluated, or `Err(h)` as soon as an iterate's support
/// leaves `radius`.
#[inline(always)]
pub fn iterate_cached<K: Kernel, const D: usize>(
    cache: &[(f64, f64)],
    radius: f64,
    m_i: f64,
    h_guess: f64,
    opts: &HRhoOptions,
) -> std::result::Result<HRho, f64> {
    let d = D as f64;
    let eta_d = opts.eta.powi(D as i32);
    // rho_target(h) = m_i (eta / h)^d
    let target = |h: f64| m_i * eta_d / h.powi(D as i32);
    let (mut lo, mut hi) = (0.0f64, f64::INFINITY);
    let mut h = h_guess;
    for _ in 0..opts.max_iter {
        if K::SUPPORT * h > radius {
            return Err(h);
        }
        let sums = sums::<K, D>(cache, h);
        // f(h) = rho(h) - m (eta/h)^d;  f'(h) = drho/dh + d m eta^d / h^(d+1)
        let f = sums.rho - target(h);
        let fp = sums.drho_dh + d * target(h) / h;
        if f < 0.0 {
            lo = lo.max(h);
        } else {
            hi = hi.min(h);
        }
        let newton = h - f / fp;
        let h_new = if fp > 0.0 && newton > lo && newton < hi && newton.is_finite() {
            newton
        } else if hi.is_finite() {
            0.5 * (lo + hi)
        } else {
            2.0 * h
        };
        if (h_new - h).abs() <= opts.tol * h {
            return Ok(sums.at(h, true));
        }
        h = h_new;
    }
    let h = h.min(radius / K::SUPPORT);
    Ok(sums::<K, D>(cache, h).at(h, false))
}

/// Density, grad-h term and neighbour count at `h` from cached `(r_j, m_j)`.
#[inline]
pub fn finish_h<K: Kernel, const D: usize>(cache: &[(f64, f64)], h: f64, converged: bool) -> HRho {
    sums::<K, D>(cache, h).at(h, converged)
}

/// Solve the h-rho relation for tree particle `i`, starting from `h_guess`.
#[inline]
pub fn solve_h<K: Kernel, const D: usize>(
    tree: &KdTree<D>,
    i: usize,
    mass: &[f64],
    h_guess: f64,
    opts: &HRhoOptions,
    scratch: &mut Scratch,
) -> HRho {
    let mut h = h_guess;
    for _ in 0..64 {
        let radius = 1.25 * K::SUPPORT * h;
        scratch.cache.clear();
        let cache = &mut scratch.cache;
        tree.for_each_pair(i, radius, &mut scratch.stack, |p| cache.push((p.r, mass[p.j])));
        match iterate_cached::<K, D>(&scratch.cache, radius, mass[i], h, opts) {
            Ok(solution) => return solution,
            Err(h_out) => h = h_out,
        }
    }
    // h kept growing (too few particles to reach the target density): give up
    let mut out = finish_h::<K, D>(&scratch.cache, h, false);
    out.converged = false;
    out
}

/// Kernel sums over the cached neighbours at one h.
#[derive(Debug, Clone, Copy)]
struct Sums<const D: usize> {
    rho: f64,
    drho_dh: f64,
    neighbours: u32,
}

impl<const D: usize> Sums<D> {
    /// The particle's state at `h` from these sums.
    #[inline(always)]
    fn at(self, h: f64, converged: bool) -> HRho {
        // Omega_i = 1 + h_i / (d rho_i) drho_i/dh_i   (Springel & Hernquist 2002, eq. 8; P12 eq. 29)
        let omega = 1.0 + h / (D as f64 * self.rho) * self.drho_dh;
        HRho { h, rho: self.rho, omega, neighbours: self.neighbours, converged }
    }
}

// rho = sigma h^-d sum_j m_j f(q_j);  drho/dh = -sigma h^-(d+1) sum_j m_j (d f(q_j) + q_j f'(q_j))
/// `rho`, `drho/dh` and the neighbour count over cached `(r_j, m_j)`, one kernel evaluation each.
#[inline(always)]
fn sums<K: Kernel, const D: usize>(cache: &[(f64, f64)], h: f64) -> Sums<D> {
    // four partial sums, one per lane, so that the loop vectorises: the order of the terms
    // depends only on the cache's order
    const L: usize = 4;
    let d = D as f64;
    let (mut w, mut dw, mut count) = ([0.0f64; L], [0.0f64; L], [0u32; L]);
    by_lanes::<_, L>(cache, |t, (r, m)| {
        let q = r / h;
        let inside = q < K::SUPPORT;
        let m = if inside { m } else { 0.0 };
        let f = K::f(q, D);
        w[t] += m * f;
        dw[t] += m * (d * f + q * K::df(q, D));
        count[t] += inside as u32;
    });
    let s = K::sigma(D) / h.powi(D as i32);
    let total = |v: [f64; L]| (v[0] + v[1]) + (v[2] + v[3]);
    Sums { rho: s * total(w), drho_dh: -s / h * total(dw), neighbours: count.iter().sum() }
}

/// The h-rho iteration for every particle (tree order), from the guesses `h0` (tree order).
pub fn iterate_h<K: Kernel, const D: usize>(
    tree: &KdTree<D>,
    mass: &[f64],
    h0: &[f64],
    opts: &HRhoOptions,
) -> Result<Vec<HRho>> {
    opts.check()?;
    Ok((0..tree.len())
        .into_par_iter()
        .with_min_len(64)
        .map_init(Scratch::default, |s, i| solve_h::<K, D>(tree, i, mass, h0[i], opts, s))
        .collect())
}

/// A first guess of h for the iteration: the distance to the `round(N_ngb)`-th neighbour.
pub fn initial_guess<const D: usize>(tree: &KdTree<D>, eta: f64, support: f64) -> Result<Vec<f64>> {
    let k = (neighbour_number(eta, D).round() as usize).clamp(1, tree.len());
    let mut h =
        knn_smoothing_length(tree, k).or_else(|_| knn_smoothing_length(tree, tree.len()))?;
    h.iter_mut().for_each(|v| *v /= support);
    Ok(h)
}
