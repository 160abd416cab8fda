//! Column density: `Sigma(x, y) = sum_j w_j h_j^-2 Sigma_K(|(x, y) - (x_j, y_j)| / h_j)`, with
//! `Sigma_K` the kernel's line-of-sight integral (3D data) or the 2D kernel (2D data, where the
//! "projection" is the SPH surface density), from the tables of [`super::column`] (centre
//! samples of large particles from its polynomials, [`super::poly`], in [`super::sampled`]).
//!
//! Pixels receive the integral of the footprint over their area, divided by the area, wherever a
//! particle's support spans fewer than [`EXACT_BELOW`] pixels: a particle's pixels then sum to its
//! weight to round-off, however small h is. Up to [`GAUSS_BELOW`] pixels they get the mean of
//! 2 x 2 Gauss-Legendre samples, beyond it the column at their centre (measured against the pixel
//! mean in `pixel_averages_against_fine_sampling`). Sampled particles below [`RESCALE_BELOW`]
//! pixels (and always for the top-hat and the truncated Gaussian, whose edges are discontinuous)
//! are rescaled so that their pixels, those outside the image counted, sum to the weight; beyond
//! it the samples themselves sum to the weight within 1e-6 (every smooth kernel,
//! `midpoint_sums_of_large_particles`).

use super::column::Footprint;
use super::sampled::{midpoint_sum, sampled};
use super::strips::{cells, centres, deposit, push_copies, Rows, Splat};
use super::{check_particles, image_axes, plane_period, Grid};
use crate::error::Result;
use crate::kernel::KernelKind;
use crate::space::check_finite;
use rayon::prelude::*;

/// Support radius (in pixels) below which pixels get exact area integrals.
pub const EXACT_BELOW: f64 = 4.0;
/// Support radius (in pixels) below which pixels get a 2x2 Gauss-Legendre mean of the column
/// (above [`EXACT_BELOW`]), and above which they get the column at their centre.
pub const GAUSS_BELOW: f64 = 16.0;
/// Support radius (in pixels) below which sampled particles are rescaled to their weight.
pub const RESCALE_BELOW: f64 = 16.0;

/// The projection of weights `w` (mass for the column density) along `axis` onto `grid`:
/// weight per unit area, row-major `[iy * nx + ix]`. `boxsize` makes the image axes periodic.
pub fn projection<const D: usize>(
    kind: KernelKind,
    pos: &[[f64; D]],
    h: &[f64],
    w: &[f64],
    axis: usize,
    grid: &Grid,
    boxsize: Option<[f64; D]>,
) -> Result<Vec<f64>> {
    let axes = image_axes(D, axis)?;
    check_finite(pos, "pos")?;
    check_particles(pos.len(), h, w, "weights")?;
    let period = plane_period(boxsize, axes)?;
    let fp = Footprint::get(kind, D);
    let pixel = grid.dx.max(grid.dy);
    let mut splats = Vec::with_capacity(pos.len());
    for (i, p) in pos.iter().enumerate() {
        let reach = fp.support * h[i];
        let s = Splat { x: p[axes.0], y: p[axes.1], h: h[i], reach, w: w[i], dz: 0.0 };
        push_copies(&mut splats, s, grid, period);
    }
    // sampled particles: rescale to their weight (the midpoint sum over their whole footprint)
    let edged = matches!(kind, KernelKind::TopHat | KernelKind::Gaussian);
    let rescale = |r: f64| r >= EXACT_BELOW * pixel && (edged || r < RESCALE_BELOW * pixel);
    splats.par_iter_mut().filter(|s| rescale(s.reach)).for_each(|s| {
        s.w /= if s.reach < GAUSS_BELOW * pixel {
            gauss_sum(&fp, s, grid)
        } else {
            midpoint_sum(&fp, s, grid)
        };
    });
    let image = deposit(grid, &splats, |s, out, scratch| {
        if s.reach < EXACT_BELOW * pixel {
            exact(&fp, s, grid, out, scratch);
        } else if s.reach < GAUSS_BELOW * pixel {
            gauss(&fp, s, grid, out);
        } else {
            sampled(&fp, s, grid, out);
        }
    });
    Ok(image)
}

/// Pixels `[a0, a1] x [b0, b1]` (in units of h about the particle) get
/// `w / (dx dy) (F(a1, b1) - F(a0, b1) - F(a1, b0) + F(a0, b0))`.
fn exact(fp: &Footprint, s: &Splat, grid: &Grid, out: &mut Rows, scratch: &mut Vec<f64>) {
    let (jl, jh) = (out.lo, out.hi);
    let (il, ih) = cells(s.x, s.reach, grid.x0, grid.dx, grid.nx);
    if il >= ih || jl >= jh {
        return;
    }
    let inv_h = 1.0 / s.h;
    let wa = s.w / (grid.dx * grid.dy);
    let na = ih - il + 1;
    scratch.clear();
    scratch.extend((il..=ih).map(|i| (grid.x0 + i as f64 * grid.dx - s.x) * inv_h));
    scratch.resize(3 * na, 0.0);
    let (a, f) = scratch.split_at_mut(na);
    let (mut below, mut above) = f.split_at_mut(na);
    let edge = |j: usize| (grid.y0 + j as f64 * grid.dy - s.y) * inv_h;
    let b0 = edge(jl);
    below.iter_mut().zip(a.iter()).for_each(|(f, &a)| *f = fp.cumulative(a, b0));
    for j in jl..jh {
        let b1 = edge(j + 1);
        above.iter_mut().zip(a.iter()).for_each(|(f, &a)| *f = fp.cumulative(a, b1));
        let row = &mut out.row(j)[il..ih];
        for (k, px) in row.iter_mut().enumerate() {
            *px += wa * ((above[k + 1] - above[k]) - (below[k + 1] - below[k]));
        }
        std::mem::swap(&mut below, &mut above);
    }
}

/// 2-point Gauss-Legendre nodes on a pixel, in units of the pixel size from its centre, and the
/// weight of each of the 2 x 2 samples: +-1 / (2 sqrt 3), 1/4.
const GAUSS_NODE: f64 = 0.288_675_134_594_812_9;

/// Pixels get the mean of `w h^-2 Sigma_K(r / h)` over 2 x 2 Gauss-Legendre points.
fn gauss(fp: &Footprint, s: &Splat, grid: &Grid, out: &mut Rows) {
    let (il, ih) = cells(s.x, s.reach, grid.x0, grid.dx, grid.nx);
    let wn = 0.25 * s.w / (s.h * s.h);
    for j in out.lo..out.hi {
        let row = out.row(j);
        for i in il..ih {
            row[i] += wn * gauss_pixel(fp, s, grid, i as i64, j as i64);
        }
    }
}

/// The sum of `Sigma_K(r / h)` over the 2 x 2 Gauss-Legendre points of pixel `(i, j)`.
#[inline(always)]
fn gauss_pixel(fp: &Footprint, s: &Splat, grid: &Grid, i: i64, j: i64) -> f64 {
    let inv_h = 1.0 / s.h;
    let centre = grid.x0 + (i as f64 + 0.5) * grid.dx - s.x;
    let u0 = (centre - GAUSS_NODE * grid.dx) * inv_h;
    let u1 = (centre + GAUSS_NODE * grid.dx) * inv_h;
    let mut sum = 0.0;
    for b in [-GAUSS_NODE, GAUSS_NODE] {
        let t = (grid.y0 + (j as f64 + 0.5 + b) * grid.dy - s.y) * inv_h;
        sum += fp.at_s2(t * t + u0 * u0) + fp.at_s2(t * t + u1 * u1);
    }
    sum
}

/// What [`gauss`] would give the whole footprint, over the unbounded grid (1 up to sampling).
pub(crate) fn gauss_sum(fp: &Footprint, s: &Splat, grid: &Grid) -> f64 {
    let (jl, jh) = centres(s.y, s.reach + grid.dy, grid.y0, grid.dy);
    let (il, ih) = centres(s.x, s.reach + grid.dx, grid.x0, grid.dx);
    let sum: f64 = (jl..jh)
        .flat_map(|j| (il..ih).map(move |i| (i, j)))
        .map(|(i, j)| gauss_pixel(fp, s, grid, i, j))
        .sum();
    let total = 0.25 * sum * grid.dx * grid.dy / (s.h * s.h);
    if total > 0.0 {
        total
    } else {
        1.0
    }
}
