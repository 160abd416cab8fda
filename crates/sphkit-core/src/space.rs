//! Space: open or periodic boxes and the (minimum-image) distances in them.
//!
//! A periodic box follows scipy's `boxsize` semantics: per-axis lengths `L_a`, points must lie in
//! `[0, L_a)`, and distances use the minimum image, `|dx| -> min(|dx|, L_a - |dx|)`.

use crate::error::{Result, SphError};

/// How distances are measured: [`Open`] or [`Periodic`]. Generic so that each compiles tight.
///
/// Everything is built from two per-axis primitives, so that a distance computed one point at a
/// time and one computed for a block of points (vectorised) round identically.
pub trait Metric<const D: usize>: Copy + Send + Sync {
    /// Separation `x_a - y_a` along axis `a` (minimum image when periodic).
    fn sep(&self, a: usize, xa: f64, ya: f64) -> f64;

    /// Distance along axis `a` from `xa` to the interval `[lo, hi]` (zero inside).
    fn gap(&self, a: usize, xa: f64, lo: f64, hi: f64) -> f64;

    /// Squared distance between the boxes `a` and `b` (zero where they overlap).
    fn box_box_dist2(&self, a: (&[f64; D], &[f64; D]), b: (&[f64; D], &[f64; D])) -> f64;

    /// The shift `s` with `sep(a, x, y) = (x - y) + s` for every pair whose raw difference
    /// `x - y` (rounded) lies in `[least, most]`, where one shift serves them all (their
    /// distances then need no branch), else None.
    #[inline(always)]
    fn shift(&self, _a: usize, _least: f64, _most: f64) -> Option<f64> {
        Some(0.0)
    }

    /// Separation vector `x - y` (minimum image when periodic).
    #[inline(always)]
    fn separation(&self, x: &[f64; D], y: &[f64; D]) -> [f64; D] {
        std::array::from_fn(|a| self.sep(a, x[a], y[a]))
    }

    /// Squared distance from `x` to `y`.
    #[inline(always)]
    fn dist2(&self, x: &[f64; D], y: &[f64; D]) -> f64 {
        let mut s = 0.0;
        for a in 0..D {
            let d = self.sep(a, x[a], y[a]);
            s += d * d;
        }
        s
    }

    /// Squared distance from `x` to the axis-aligned box `[lo, hi]` (zero inside).
    #[inline(always)]
    fn box_dist2(&self, x: &[f64; D], lo: &[f64; D], hi: &[f64; D]) -> f64 {
        let mut s = 0.0;
        for a in 0..D {
            let d = self.gap(a, x[a], lo[a], hi[a]);
            s += d * d;
        }
        s
    }
}

/// `max(a, b)` for numbers that are not NaN (one instruction, unlike `f64::max`).
#[inline(always)]
pub fn fmax(a: f64, b: f64) -> f64 {
    if a > b {
        a
    } else {
        b
    }
}

/// `min(a, b)` for numbers that are not NaN.
#[inline(always)]
pub fn fmin(a: f64, b: f64) -> f64 {
    if a < b {
        a
    } else {
        b
    }
}

/// An open (non-periodic) space.
#[derive(Debug, Clone, Copy, Default)]
pub struct Open;

/// A periodic box `[0, L_0) x ... x [0, L_{D-1})`.
#[derive(Debug, Clone, Copy)]
pub struct Periodic<const D: usize> {
    /// Box lengths.
    pub length: [f64; D],
    half: [f64; D],
}

impl<const D: usize> Periodic<D> {
    /// A periodic box with the given positive, finite lengths.
    pub fn new(length: [f64; D]) -> Result<Self> {
        if let Some(a) = length.iter().position(|l| !(l.is_finite() && *l > 0.0)) {
            return Err(SphError::invalid(
                "boxsize",
                format!("box lengths must be finite and > 0, got boxsize[{a}] = {}", length[a]),
            ));
        }
        Ok(Periodic { length, half: length.map(|l| 0.5 * l) })
    }

    /// Check that every point lies in `[0, L)`; the error names the first that does not.
    pub fn check_inside(&self, points: &[[f64; D]], name: &str) -> Result<()> {
        for (i, p) in points.iter().enumerate() {
            for a in 0..D {
                if !(p[a] >= 0.0 && p[a] < self.length[a]) {
                    return Err(SphError::invalid(
                        name,
                        format!(
                            "point {i} lies outside the periodic box: coordinate {a} = {} is not \
                             in [0, {})",
                            p[a], self.length[a]
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Wrap a coordinate vector back into the box.
    #[inline]
    pub fn wrap(&self, x: &mut [f64; D]) {
        for a in 0..D {
            let l = self.length[a];
            x[a] -= l * (x[a] / l).floor();
            if x[a] >= l {
                x[a] -= l;
            }
        }
    }
}

impl<const D: usize> Metric<D> for Open {
    #[inline(always)]
    fn sep(&self, _a: usize, xa: f64, ya: f64) -> f64 {
        xa - ya
    }

    #[inline(always)]
    fn gap(&self, _a: usize, xa: f64, lo: f64, hi: f64) -> f64 {
        fmax(fmax(lo - xa, xa - hi), 0.0)
    }

    #[inline(always)]
    fn box_box_dist2(&self, a: (&[f64; D], &[f64; D]), b: (&[f64; D], &[f64; D])) -> f64 {
        let mut s = 0.0;
        for k in 0..D {
            let d = fmax(fmax(b.0[k] - a.1[k], a.0[k] - b.1[k]), 0.0);
            s += d * d;
        }
        s
    }
}

impl<const D: usize> Metric<D> for Periodic<D> {
    // minimum image: dx -> dx - L round(dx / L), for |dx| < L
    #[inline(always)]
    fn sep(&self, a: usize, xa: f64, ya: f64) -> f64 {
        let dx = xa - ya;
        if dx > self.half[a] {
            dx - self.length[a]
        } else if dx < -self.half[a] {
            dx + self.length[a]
        } else {
            dx
        }
    }

    // the branch `sep` takes depends only on x - y, which is monotone in x and y (rounded
    // too): where both ends of the range take the same branch, every pair does
    #[inline(always)]
    fn shift(&self, a: usize, least: f64, most: f64) -> Option<f64> {
        let half = self.half[a];
        if least > half {
            Some(-self.length[a])
        } else if most < -half {
            Some(self.length[a])
        } else if least >= -half && most <= half {
            Some(0.0)
        } else {
            None
        }
    }

    // distance to [lo, hi] or to its image shifted by one box length, whichever is nearer;
    // each is rounded exactly as `sep` rounds it for the nearest corner, so the box distance
    // never exceeds the distance to any point inside the box
    #[inline(always)]
    fn gap(&self, a: usize, xa: f64, lo: f64, hi: f64) -> f64 {
        let l = self.length[a];
        if xa < lo {
            fmin(lo - xa, (xa - hi) + l)
        } else if xa > hi {
            fmin(xa - hi, -((xa - lo) - l))
        } else {
            0.0
        }
    }

    // the gap between the intervals, directly or with b shifted by +L or -L
    #[inline(always)]
    fn box_box_dist2(&self, a: (&[f64; D], &[f64; D]), b: (&[f64; D], &[f64; D])) -> f64 {
        let mut s = 0.0;
        for k in 0..D {
            let l = self.length[k];
            let direct = fmax(fmax(b.0[k] - a.1[k], a.0[k] - b.1[k]), 0.0);
            let plus = fmax(b.0[k] + l - a.1[k], 0.0);
            let minus = fmax(a.0[k] + l - b.1[k], 0.0);
            let d = fmin(fmin(direct, plus), minus);
            s += d * d;
        }
        s
    }
}

/// Check that every coordinate is finite; the error names the array and the first bad entry.
pub fn check_finite<const D: usize>(points: &[[f64; D]], name: &str) -> Result<()> {
    for (i, p) in points.iter().enumerate() {
        if let Some(a) = p.iter().position(|v| !v.is_finite()) {
            return Err(SphError::invalid(
                name,
                format!("must be finite, got {name}[{i}, {a}] = {}", p[a]),
            ));
        }
    }
    Ok(())
}

/// View a flat row-major `[n * D]` slice as `n` points.
pub fn as_points<const D: usize>(flat: &[f64]) -> Result<&[[f64; D]]> {
    if flat.len() % D != 0 {
        return Err(SphError::invalid(
            "points",
            format!("length {} is not a multiple of {D}", flat.len()),
        ));
    }
    // SAFETY: [f64; D] has the size and alignment of D consecutive f64 and no padding.
    Ok(unsafe { std::slice::from_raw_parts(flat.as_ptr() as *const [f64; D], flat.len() / D) })
}

/// Mutable view of a flat row-major slice as points.
pub fn as_points_mut<const D: usize>(flat: &mut [f64]) -> Result<&mut [[f64; D]]> {
    if flat.len() % D != 0 {
        return Err(SphError::invalid(
            "points",
            format!("length {} is not a multiple of {D}", flat.len()),
        ));
    }
    // SAFETY: as in `as_points`; the borrow is unique.
    Ok(unsafe {
        std::slice::from_raw_parts_mut(flat.as_mut_ptr() as *mut [f64; D], flat.len() / D)
    })
}
