//! Slices of 3D data: the SPH interpolant `A(x) = sum_j w_j W(|x - x_j|, h_j)` at the pixel
//! centres of the plane `x[axis] = z` (w = m gives the density; w = m A / rho any field).

use super::strips::{deposit, push_copies, Rows, Splat};
use super::{check_particles, image_axes, plane_period, Grid};
use crate::error::{Result, SphError};
use crate::kernel::{Kernel, KernelKind};
use crate::space::check_finite;
use crate::with_kernel;

/// The SPH sum of weights `w` on the plane `x[axis] = z` (`plane = (axis, z)`) at the centres of
/// `grid`, row-major `[iy * nx + ix]`. With `boxsize` the image axes and the distance to the plane
/// wrap.
pub fn slice(
    kind: KernelKind,
    pos: &[[f64; 3]],
    h: &[f64],
    w: &[f64],
    (axis, z): (usize, f64),
    grid: &Grid,
    boxsize: Option<[f64; 3]>,
) -> Result<Vec<f64>> {
    let axes = image_axes(3, axis)?;
    check_finite(pos, "pos")?;
    check_particles(pos.len(), h, w, "weights")?;
    if !z.is_finite() {
        return Err(SphError::invalid("z", format!("must be finite, got {z}")));
    }
    let period = plane_period(boxsize, axes)?;
    let support = kind.support();
    let mut splats = Vec::with_capacity(pos.len());
    for (i, p) in pos.iter().enumerate() {
        let mut dz = p[axis] - z;
        if let Some(b) = boxsize {
            // nearest image of the particle along the line of sight
            dz -= b[axis] * (dz / b[axis]).round();
        }
        let reach2 = (support * h[i]).powi(2) - dz * dz;
        if reach2 <= 0.0 {
            continue;
        }
        let s = Splat { x: p[axes.0], y: p[axes.1], h: h[i], reach: reach2.sqrt(), w: w[i], dz };
        push_copies(&mut splats, s, grid, period);
    }
    let image = with_kernel!(kind, K => deposit(grid, &splats, |s, out, _| {
        sample::<K>(s, grid, out)
    }));
    Ok(image)
}

/// Pixels within the splat's reach get `w W(r, h)`, `r^2 = dx^2 + dy^2 + dz^2`.
#[inline(always)]
fn sample<K: Kernel>(s: &Splat, grid: &Grid, out: &mut Rows) {
    let inv_h = 1.0 / s.h;
    let norm = s.w * K::sigma(3) * inv_h * inv_h * inv_h;
    let q2max = K::SUPPORT * K::SUPPORT;
    let tz = s.dz * inv_h;
    for j in out.lo..out.hi {
        let t = (grid.y0 + (j as f64 + 0.5) * grid.dy - s.y) * inv_h;
        let qyz = t * t + tz * tz;
        if qyz >= q2max {
            continue;
        }
        let half = (q2max - qyz).sqrt() * s.h;
        let lo = ((s.x - half - grid.x0) / grid.dx - 0.5).ceil().max(0.0) as usize;
        let hi = (((s.x + half - grid.x0) / grid.dx - 0.5).floor() + 1.0).min(grid.nx as f64);
        let row = out.row(j);
        for i in lo..hi.max(0.0) as usize {
            let u = (grid.x0 + (i as f64 + 0.5) * grid.dx - s.x) * inv_h;
            let q2 = qyz + u * u;
            if q2 < q2max {
                row[i] += norm * K::f(q2.sqrt(), 3);
            }
        }
    }
}
