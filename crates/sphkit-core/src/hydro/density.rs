//! The density loop of a hydro step: per particle the h-rho iteration (grad-h SPH, P12 Sec. 2.8)
//! on neighbours gathered by one tree walk per leaf, then the velocity divergence and curl (and,
//! for pressure-energy SPH, the smoothed energy density).

use super::pressure_energy::{smoothed_energy, Smoothed};
use crate::kernel::{GradScale, Kernel};
use crate::parallel::with_avx2;
use crate::smoothing::{iterate_cached, solve_h, HRho, HRhoOptions, Scratch};
use crate::space::Metric;
use crate::tree::{with_metric, KdTree, NearScan};
use rayon::prelude::*;

/// Cache radius, in units of the previous support radius (the predicted h). A particle whose h
/// grows past it gets a search of its own; none did on the 3D Sedov blast (32^3 to t = 0.1)
/// with individual or global steps even at 1.03, and the cache's distances are a large part of
/// the loop's cost (1.06 instead of 1.12: 72 instead of 81 entries per particle, 57 inside h).
const CACHE_GROWTH: f64 = 1.06;

/// What the density loop finds for one particle.
#[derive(Debug, Clone, Copy, Default)]
pub struct DensityOut {
    /// Smoothing length (support radius).
    pub h: f64,
    /// Density.
    pub rho: f64,
    /// Grad-h term Omega.
    pub omega: f64,
    /// Velocity divergence.
    pub div_v: f64,
    /// Magnitude of the velocity curl.
    pub curl_v: f64,
    /// Smoothed energy density and its grad-h correction (pressure-energy SPH; else zero).
    pub smoothed: Smoothed,
    /// Neighbours inside the support (self included).
    pub neighbours: u32,
    /// Whether the h-rho iteration converged.
    pub converged: bool,
    /// The largest radius searched for neighbours (a domain's halo must be complete within it).
    pub searched: f64,
}

/// Per-thread buffers.
#[derive(Default)]
struct Buffers<const D: usize> {
    stack: Vec<usize>,
    near: NearScan<D>,
    cache: Vec<(f64, f64)>,
    js: Vec<u32>,
    scratch: Scratch,
    ordered: Vec<u64>,
}

/// Density, smoothing length, Omega, div v and |curl v| of every particle (tree order), the
/// h-rho iteration starting from `h_prev`; `vel` is the velocity to differentiate. With `u`,
/// the smoothed energy density of pressure-energy SPH too. With
/// `active`, only the particles marked true are computed (leaves without one are skipped); the
/// others' entries are left at their default (and `converged`). With `order` (a unique key per
/// particle, e.g. its global id), every sum runs over the neighbours in the order of their keys,
/// so that the results do not depend on the tree (nor on which other particles it holds: a
/// domain of a decomposed run gets the same bits as the whole set).
#[allow(clippy::too_many_arguments)]
pub fn density_loop<K: Kernel, const D: usize>(
    tree: &KdTree<D>,
    mass: &[f64],
    vel: &[[f64; D]],
    u: Option<&[f64]>,
    h_prev: &[f64],
    opts: &HRhoOptions,
    active: Option<&[bool]>,
    order: Option<&[u32]>,
) -> Vec<DensityOut> {
    let skipped = DensityOut { converged: true, ..DensityOut::default() };
    let mut out = vec![skipped; tree.len()];
    let slices = tree.leaf_slices(&mut out);
    let pts = tree.points();
    let is_active = |i: usize| match active {
        None => true,
        Some(a) => a[i],
    };
    with_metric!(tree, metric => {
        slices.into_par_iter().enumerate().for_each_init(Buffers::default, |b, (li, outs)| with_avx2(#[inline(always)] || {
            let leaf = tree.first_leaf() + li;
            let nd = tree.nodes()[leaf];
            let range = nd.start as usize..nd.end as usize;
            if !range.clone().any(is_active) {
                return;
            }
            let reach = range
                .clone()
                .filter(|&i| is_active(i))
                .map(|i| CACHE_GROWTH * K::SUPPORT * h_prev[i])
                .fold(0.0, f64::max);
            let computed = range.clone().filter(|&i| is_active(i));
            tree.near_scan_collect(metric, leaf, computed, reach, None, &mut b.near);
            for (o, i) in outs.iter_mut().zip(range) {
                if !is_active(i) {
                    continue;
                }
                let x = &pts[i];
                let radius = CACHE_GROWTH * K::SUPPORT * h_prev[i];
                b.cache.clear();
                b.js.clear();
                let near = tree.near_scan(metric, x, radius * radius, &mut b.near);
                let mut searched = radius;
                if let Some(keys) = order {
                    b.ordered.clear();
                    b.ordered.extend(near.iter().map(|&(_, j)| pack(keys, j as usize)));
                    let r = |j: usize| metric.dist2(x, &pts[j]).sqrt();
                    sorted_into(&mut b.ordered, r, mass, &mut b.cache, &mut b.js);
                } else {
                    for &(d2, j) in near {
                        b.cache.push((d2.sqrt(), mass[j as usize]));
                        b.js.push(j);
                    }
                }
                let hr = match iterate_cached::<K, D>(&b.cache, radius, mass[i], h_prev[i], opts) {
                    Ok(solution) => solution,
                    Err(h_out) if order.is_some() => {
                        let keys = order.unwrap_or_default();
                        let (s, r) = solve_h_ordered::<K, D, _>(metric, tree, i, mass, keys, h_out, opts, b);
                        searched = r;
                        s
                    }
                    Err(h_out) => {
                        // h grew past the cache: a search of its own for this particle
                        let s = solve_h::<K, D>(tree, i, mass, h_out, opts, &mut b.scratch);
                        b.js.clear();
                        b.cache.clear();
                        let (js, cache) = (&mut b.js, &mut b.cache);
                        tree.for_each_pair(i, K::SUPPORT * s.h, &mut b.stack, |p| {
                            js.push(p.j as u32);
                            cache.push((p.r, mass[p.j]));
                        });
                        s
                    }
                };
                // (b.cache holds the distances of b.js, in their order, on every path above)
                let (div_v, curl_v) = velocity_derivatives::<K, D, _>(metric, tree, i, (&b.js, &b.cache), vel, &hr);
                let smoothed = u.map_or(Smoothed::default(), |u| {
                    smoothed_energy::<K, D>(&b.js, &b.cache, u, (hr.h, hr.rho, hr.omega))
                });
                *o = DensityOut {
                    h: hr.h,
                    rho: hr.rho,
                    omega: hr.omega,
                    div_v,
                    curl_v,
                    smoothed,
                    neighbours: hr.neighbours,
                    converged: hr.converged,
                    searched,
                };
            }
        }))
    });
    out
}

/// Neighbour j as one integer that sorts by its key: `key << 32 | j`.
#[inline(always)]
fn pack(keys: &[u32], j: usize) -> u64 {
    (keys[j] as u64) << 32 | j as u64
}

/// The packed neighbours sorted by key into the cache `(r_j, m_j)` (distances `r(j)`) and the
/// neighbour list.
#[inline(always)]
fn sorted_into(
    ordered: &mut [u64],
    r: impl Fn(usize) -> f64,
    mass: &[f64],
    cache: &mut Vec<(f64, f64)>,
    js: &mut Vec<u32>,
) {
    ordered.sort_unstable();
    cache.clear();
    js.clear();
    for &p in ordered.iter() {
        let j = (p & 0xffff_ffff) as usize;
        cache.push((r(j), mass[j]));
        js.push(j as u32);
    }
}

/// The h-rho iteration of particle i past its cache, with the neighbours in key order: searches
/// of growing radius (1.25 supports of the last iterate) until h converges inside one; returns
/// the solution (its neighbours left in `b.js`) and the last radius searched.
#[allow(clippy::too_many_arguments)]
fn solve_h_ordered<K: Kernel, const D: usize, M: Metric<D>>(
    metric: M,
    tree: &KdTree<D>,
    i: usize,
    mass: &[f64],
    keys: &[u32],
    h_out: f64,
    opts: &HRhoOptions,
    b: &mut Buffers<D>,
) -> (HRho, f64) {
    let mut h = h_out;
    let mut radius = 1.25 * K::SUPPORT * h;
    for _ in 0..64 {
        radius = 1.25 * K::SUPPORT * h;
        b.ordered.clear();
        let ordered = &mut b.ordered;
        tree.for_each_pair(i, radius, &mut b.stack, |p| ordered.push(pack(keys, p.j)));
        let pts = tree.points();
        let r = |j: usize| metric.dist2(&pts[i], &pts[j]).sqrt();
        sorted_into(&mut b.ordered, r, mass, &mut b.cache, &mut b.js);
        match iterate_cached::<K, D>(&b.cache, radius, mass[i], h, opts) {
            Ok(solution) => return (solution, radius),
            Err(next) => h = next,
        }
    }
    let mut out = crate::smoothing::finish_h::<K, D>(&b.cache, h, false);
    out.converged = false;
    (out, radius)
}

// div v_i = -1/(Omega_i rho_i) sum_j m_j v_ij . grad_i W_ij(h_i)        (P12 eq. 36)
// curl v_i = 1/(Omega_i rho_i) sum_j m_j v_ij x grad_i W_ij(h_i)         (P12 eq. 37)
/// `(div v, |curl v|)` of particle i over the candidate neighbours `js` at the distances and
/// with the masses of `cache` (`(r_j, m_j)` of each, in the same order).
#[inline(always)]
fn velocity_derivatives<K: Kernel, const D: usize, M: Metric<D>>(
    metric: M,
    tree: &KdTree<D>,
    i: usize,
    (js, cache): (&[u32], &[(f64, f64)]),
    vel: &[[f64; D]],
    hr: &HRho,
) -> (f64, f64) {
    let pts = tree.points();
    let grad = GradScale::of::<K, D>(hr.h);
    let (mut div, mut curl) = (0.0, [0.0; 3]);
    for (&j, &(r, m_j)) in js.iter().zip(cache) {
        let j = j as usize;
        let dx = metric.separation(&pts[i], &pts[j]);
        // zero outside the support and for i itself, chosen rather than branched on (a fifth
        // of the candidates lie outside, unpredictably); a zero term leaves the sums alone
        let f = m_j * grad.dw::<K, D>(r) / r;
        let f = if r > 0.0 { f } else { 0.0 };
        let mut vij = [0.0; 3];
        let mut g = [0.0; 3];
        for a in 0..D {
            vij[a] = vel[i][a] - vel[j][a];
            g[a] = f * dx[a];
            div += vij[a] * g[a];
        }
        curl[0] += vij[1] * g[2] - vij[2] * g[1];
        curl[1] += vij[2] * g[0] - vij[0] * g[2];
        curl[2] += vij[0] * g[1] - vij[1] * g[0];
    }
    let norm = 1.0 / (hr.omega * hr.rho);
    let curl_mag = (curl[0] * curl[0] + curl[1] * curl[1] + curl[2] * curl[2]).sqrt();
    (-div * norm, curl_mag * norm)
}
