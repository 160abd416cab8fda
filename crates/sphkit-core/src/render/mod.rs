//! Images of SPH data: column densities ([`projection`]), slices ([`slice`]) and the SPH
//! interpolant at arbitrary points ([`points::interpolate_at`]).
//!
//! Conventions: `h` is the kernel's support radius; an image is `nx x ny` pixels over
//! `[x0, x0 + nx dx) x [y0, y0 + ny dy)`, stored row-major `[iy * nx + ix]` with pixel centres at
//! `x0 + (i + 0.5) dx`. The image axes are the two axes other than the line of sight `axis`, in
//! increasing order (axis 2: x, y; axis 1: x, z; axis 0: y, z).
//!
//! Results do not depend on the number of threads: the image is cut into strips of rows, each
//! strip is filled by one task from its particles in particle order (no shared accumulators).

pub mod column;
pub mod points;
pub mod poly;
pub(crate) mod projection;
mod sampled;
mod slice;
pub(crate) mod strips;

pub use projection::projection;
pub use slice::slice;

use crate::error::{Result, SphError};

/// The pixel grid of an image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    /// Lower left corner.
    pub x0: f64,
    /// Lower left corner.
    pub y0: f64,
    /// Pixel width.
    pub dx: f64,
    /// Pixel height.
    pub dy: f64,
    /// Pixels per row.
    pub nx: usize,
    /// Rows.
    pub ny: usize,
}

impl Grid {
    /// `nx x ny` pixels over `region = [x0, x1, y0, y1]`.
    pub fn new(region: [f64; 4], nx: usize, ny: usize) -> Result<Grid> {
        let [x0, x1, y0, y1] = region;
        if !(region.iter().all(|v| v.is_finite()) && x1 > x0 && y1 > y0) {
            return Err(SphError::invalid(
                "region",
                format!("needs finite x0 < x1 and y0 < y1, got {region:?}"),
            ));
        }
        if nx == 0 || ny == 0 || nx.saturating_mul(ny) > 1 << 30 {
            return Err(SphError::invalid(
                "resolution",
                format!("needs 1 to 2^30 pixels, got {nx} x {ny}"),
            ));
        }
        Ok(Grid { x0, y0, dx: (x1 - x0) / nx as f64, dy: (y1 - y0) / ny as f64, nx, ny })
    }

    /// Upper right corner.
    pub fn x1(&self) -> f64 {
        self.x0 + self.nx as f64 * self.dx
    }

    /// Upper right corner.
    pub fn y1(&self) -> f64 {
        self.y0 + self.ny as f64 * self.dy
    }
}

/// The image axes `(ix, iy)` and the line-of-sight axis for `dim`-dimensional data.
pub fn image_axes(dim: usize, axis: usize) -> Result<(usize, usize)> {
    match (dim, axis) {
        (2, 2) => Ok((0, 1)),
        (3, 0) => Ok((1, 2)),
        (3, 1) => Ok((0, 2)),
        (3, 2) => Ok((0, 1)),
        (2, _) => Err(SphError::invalid("axis", "2D data are imaged in their own plane (axis 2)")),
        (3, _) => Err(SphError::invalid("axis", format!("must be 0, 1 or 2, got {axis}"))),
        _ => Err(SphError::invalid("pos", format!("images need 2D or 3D data, got {dim}D"))),
    }
}

/// Check the per-particle inputs: `h` finite and > 0, weights finite, lengths equal.
pub(crate) fn check_particles(n: usize, h: &[f64], w: &[f64], wname: &str) -> Result<()> {
    check_h(n, h)?;
    if w.len() != n {
        return Err(SphError::invalid(wname, format!("needs {n} values, got {}", w.len())));
    }
    if let Some(i) = w.iter().position(|x| !x.is_finite()) {
        return Err(SphError::invalid(
            wname,
            format!("must be finite, got {wname}[{i}] = {}", w[i]),
        ));
    }
    Ok(())
}

/// Check that `h` holds `n` finite values > 0.
pub(crate) fn check_h(n: usize, h: &[f64]) -> Result<()> {
    if h.len() != n {
        return Err(SphError::invalid("h", format!("needs {n} values, got {}", h.len())));
    }
    if let Some(i) = h.iter().position(|x| !(x.is_finite() && *x > 0.0)) {
        return Err(SphError::invalid(
            "h",
            format!("must be finite and > 0, got h[{i}] = {}", h[i]),
        ));
    }
    Ok(())
}

/// Periodic lengths of the two image axes, when the box is periodic.
pub(crate) fn plane_period<const D: usize>(
    boxsize: Option<[f64; D]>,
    (ix, iy): (usize, usize),
) -> Result<Option<[f64; 2]>> {
    match boxsize {
        None => Ok(None),
        Some(b) => {
            if !b.iter().all(|l| l.is_finite() && *l > 0.0) {
                return Err(SphError::invalid(
                    "boxsize",
                    format!("must be finite and > 0, got {b:?}"),
                ));
            }
            Ok(Some([b[ix], b[iy]]))
        }
    }
}

#[cfg(test)]
mod tests;
