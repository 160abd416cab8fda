//! Caller-order front end of the SPH estimates: each function builds a kd-tree (or reuses the
//! previous call's, on the same points: [`crate::tree::reuse`]), puts the inputs
//! in tree order, runs the sums of [`crate::density`] / [`crate::smoothing`], and returns the
//! results in the caller's order.

use crate::density::{self, GradientForm};
use crate::error::{Result, SphError};
use crate::kernel::{with_kernel, KernelKind};
use crate::particles::{
    check_field, check_support_in_box, masses_in_tree_order, to_caller_order, to_tree_order, Mass,
};
use crate::smoothing::{self, HRhoOptions};
use crate::tree::reuse::shared_tree;
use crate::tree::{KdTree, DEFAULT_LEAFSIZE};
use std::sync::Arc;

/// Where smoothing lengths come from.
#[derive(Debug, Clone, Copy)]
pub enum Smoothing<'a> {
    /// Given per particle (support radii, caller's order).
    Given(&'a [f64]),
    /// The notes' rule: distance to the k-th nearest particle (itself counted).
    Nearest(usize),
}

/// Particles in a tree with masses and smoothing lengths in tree order.
struct Prepared<const D: usize> {
    tree: Arc<KdTree<D>>,
    mass: Vec<f64>,
    h: Vec<f64>,
}

fn prepare<const D: usize>(
    pos: &[[f64; D]],
    mass: Mass<'_>,
    smoothing: Smoothing<'_>,
    boxsize: Option<[f64; D]>,
) -> Result<Prepared<D>> {
    let tree = tree_of(pos, boxsize)?;
    let mass = masses_in_tree_order(&tree, mass)?;
    let h = match smoothing {
        Smoothing::Given(h) => {
            check_field(h, tree.len(), "h", true)?;
            to_tree_order(&tree, h, 1)
        }
        Smoothing::Nearest(k) => smoothing::knn_smoothing_length(&tree, k)?,
    };
    Ok(Prepared { tree, mass, h })
}

/// The tree of `pos`: the one the previous call built where it holds exactly these points
/// ([`crate::tree::reuse`]), else a new one.
fn tree_of<const D: usize>(pos: &[[f64; D]], boxsize: Option<[f64; D]>) -> Result<Arc<KdTree<D>>> {
    shared_tree(pos, boxsize, DEFAULT_LEAFSIZE).map_err(rename_points)
}

/// Errors about the tree's points are about the user's `pos`.
fn rename_points(e: SphError) -> SphError {
    match e {
        SphError::InvalidArgument { name, reason } if name == "points" => {
            SphError::InvalidArgument {
                name: "pos".into(),
                reason: reason.replace("points[", "pos["),
            }
        }
        other => other,
    }
}

/// Densities and the smoothing lengths used, caller's order.
#[derive(Debug, Clone, PartialEq)]
pub struct DensityResult {
    /// `rho_i = sum_j m_j W(r_ij, h_i)`.
    pub rho: Vec<f64>,
    /// The smoothing lengths (support radii).
    pub h: Vec<f64>,
}

/// `rho_i = sum_j m_j W(r_ij, h_i)`, i included, with h given or from the k-th neighbour.
pub fn density<const D: usize>(
    pos: &[[f64; D]],
    mass: Mass<'_>,
    smoothing: Smoothing<'_>,
    kernel: KernelKind,
    boxsize: Option<[f64; D]>,
) -> Result<DensityResult> {
    with_kernel!(kernel, K => {
        // fast path: with the kNN rule and a compact kernel the k neighbours are all there is
        if let (Smoothing::Nearest(k), 1.0) = (smoothing, K::SUPPORT) {
            let tree = tree_of(pos, boxsize)?;
            let mass = masses_in_tree_order(&tree, mass)?;
            let (h, rho) = smoothing::knn_density::<K, D>(&tree, k, &mass)?;
            check_support_in_box(&tree, &h, K::SUPPORT)?;
            return Ok(DensityResult { rho: to_caller_order(&tree, &rho, 1), h: to_caller_order(&tree, &h, 1) });
        }
        let p = prepare(pos, mass, smoothing, boxsize)?;
        check_support_in_box(&p.tree, &p.h, K::SUPPORT)?;
        let rho = density::density_sum::<K, D>(&p.tree, &p.mass, &p.h);
        Ok(DensityResult { rho: to_caller_order(&p.tree, &rho, 1), h: to_caller_order(&p.tree, &p.h, 1) })
    })
}

/// `h_i` = distance to the k-th nearest particle, i itself counted (the lecture notes' rule).
pub fn smoothing_length_knn<const D: usize>(
    pos: &[[f64; D]],
    k: usize,
    boxsize: Option<[f64; D]>,
) -> Result<Vec<f64>> {
    let tree = tree_of(pos, boxsize)?;
    let h = smoothing::knn_smoothing_length(&tree, k)?;
    Ok(to_caller_order(&tree, &h, 1))
}

/// Result of the h-rho iteration, caller's order.
#[derive(Debug, Clone, PartialEq)]
pub struct HRhoResult {
    /// Smoothing lengths (support radii).
    pub h: Vec<f64>,
    /// Densities at those h.
    pub rho: Vec<f64>,
    /// Grad-h terms Omega.
    pub omega: Vec<f64>,
    /// Neighbours inside each support, the particle itself included.
    pub neighbours: Vec<u32>,
    /// Caller indices of the particles that did not converge, ascending.
    pub failed: Vec<usize>,
}

/// Solve `h_i = eta (m_i / rho_i)^(1/d)` for every particle, from `h0` or a kNN guess.
pub fn smoothing_length_iterate<const D: usize>(
    pos: &[[f64; D]],
    mass: Mass<'_>,
    kernel: KernelKind,
    opts: HRhoOptions,
    h0: Option<&[f64]>,
    boxsize: Option<[f64; D]>,
) -> Result<HRhoResult> {
    opts.check()?;
    let tree = tree_of(pos, boxsize)?;
    let mass = masses_in_tree_order(&tree, mass)?;
    let h0 = match h0 {
        Some(h) => {
            check_field(h, tree.len(), "h0", true)?;
            to_tree_order(&tree, h, 1)
        }
        None => smoothing::initial_guess(&tree, opts.eta, kernel.support())?,
    };
    let sol = with_kernel!(kernel, K => smoothing::iterate_h::<K, D>(&tree, &mass, &h0, &opts))?;
    let h_t: Vec<f64> = sol.iter().map(|s| s.h).collect();
    check_support_in_box(&tree, &h_t, kernel.support())?;
    let pick = |f: fn(&smoothing::HRho) -> f64| {
        to_caller_order(&tree, &sol.iter().map(f).collect::<Vec<_>>(), 1)
    };
    let neighbours_t: Vec<f64> = sol.iter().map(|s| s.neighbours as f64).collect();
    let mut failed: Vec<usize> = sol
        .iter()
        .enumerate()
        .filter(|(_, s)| !s.converged)
        .map(|(t, _)| tree.permutation()[t] as usize)
        .collect();
    failed.sort_unstable();
    Ok(HRhoResult {
        h: pick(|s| s.h),
        rho: pick(|s| s.rho),
        omega: pick(|s| s.omega),
        neighbours: to_caller_order(&tree, &neighbours_t, 1).iter().map(|&v| v as u32).collect(),
        failed,
    })
}

/// What to estimate from a field.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Estimate {
    /// `A_i = sum_j m_j / rho_j A_j W_ij`.
    Interpolate,
    /// The gradient in the given form; `c * D` values per particle (`d A_a / d x_b` at a*D+b).
    Gradient(GradientForm),
}

/// Interpolate a field of `c` components (`field` is `n * c`, caller's order), or its gradient.
/// `rho` is computed with the same h when not given.
#[allow(clippy::too_many_arguments)]
pub fn estimate<const D: usize>(
    pos: &[[f64; D]],
    mass: Mass<'_>,
    field: &[f64],
    c: usize,
    smoothing: Smoothing<'_>,
    rho: Option<&[f64]>,
    kernel: KernelKind,
    what: Estimate,
    boxsize: Option<[f64; D]>,
) -> Result<Vec<f64>> {
    if let Estimate::Gradient(_) = what {
        if !kernel.has_gradient() {
            return Err(SphError::invalid(
                "kernel",
                format!(
                    "{} has a zero gradient everywhere and cannot estimate gradients",
                    kernel.name()
                ),
            ));
        }
    }
    if c == 0 || field.len() != pos.len() * c {
        return Err(SphError::invalid(
            "field",
            format!("must have one row per particle ({}), got {} values", pos.len(), field.len()),
        ));
    }
    check_field(field, field.len(), "field", false)?;
    let p = prepare(pos, mass, smoothing, boxsize)?;
    check_support_in_box(&p.tree, &p.h, kernel.support())?;
    let field_t = to_tree_order(&p.tree, field, c);
    with_kernel!(kernel, K => {
        let rho_t = match rho {
            Some(r) => {
                check_field(r, p.tree.len(), "rho", true)?;
                to_tree_order(&p.tree, r, 1)
            }
            None => density::density_sum::<K, D>(&p.tree, &p.mass, &p.h),
        };
        let (out, width) = match what {
            Estimate::Interpolate => {
                (density::interpolate_sum::<K, D>(&p.tree, &p.mass, &rho_t, &p.h, &field_t, c), c)
            }
            Estimate::Gradient(form) => (
                density::gradient_sum::<K, D>(&p.tree, &p.mass, &rho_t, &p.h, &field_t, c, form),
                c * D,
            ),
        };
        Ok(to_caller_order(&p.tree, &out, width))
    })
}
