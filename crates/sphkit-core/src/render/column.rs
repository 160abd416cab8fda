//! Tabulated kernel footprints for images: the line-of-sight integral of a 3D kernel (or the 2D
//! kernel itself) and its cumulative integral over the plane, for exact pixel integrals.
//!
//! In units of the support radius (h = 1) the footprint is
//! `Sigma(R) = int W_3(sqrt(R^2 + z^2)) dz` (3D data, a column) or `W_2(R)` (2D data), with
//! `int Sigma dA = 1`. It is tabulated on a uniform grid in `s = R^2` (no square root per pixel)
//! and interpolated linearly; [`Footprint::cumulative`] is
//! `F(a, b) = int_{-S}^{a} int_{-S}^{b} Sigma dx dy` on a grid over `[-S, S]^2`, so that the mass
//! a pixel `[a0, a1] x [b0, b1]` receives is `F(a1,b1) - F(a0,b1) - F(a1,b0) + F(a0,b0)`: the
//! pixels of one particle then sum to exactly `F(S, S) = 1` (the sum telescopes).

use super::poly::{Poly, MAX_ERROR};
use crate::kernel::{Kernel, KernelKind};
use crate::with_kernel;
use std::f64::consts::PI;
use std::sync::{Arc, OnceLock};

/// Intervals of the `s = R^2` table of `Sigma` (value and slope interleaved: 32 KiB, in L1).
pub const N_S: usize = 2048;
/// Cells per axis of the cumulative table over `[-S, S]^2`.
const N_F: usize = 512;
/// Panels of the composite Gauss-Legendre rule along the line of sight.
const PANELS: usize = 96;

// 5-point Gauss-Legendre nodes and weights on [-1, 1] (Abramowitz & Stegun 25.4.30)
const GL_X: [f64; 5] = [
    0.0,
    -0.538_469_310_105_683,
    0.538_469_310_105_683,
    -0.906_179_845_938_664,
    0.906_179_845_938_664,
];
const GL_W: [f64; 5] = [
    0.568_888_888_888_889,
    0.478_628_670_499_366,
    0.478_628_670_499_366,
    0.236_926_885_056_189,
    0.236_926_885_056_189,
];

/// One kernel's footprint tables for 2D or 3D data (h = 1).
#[derive(Debug)]
pub struct Footprint {
    /// Support radius in units of h.
    pub support: f64,
    /// `(Sigma(s_k), Sigma(s_k+1) - Sigma(s_k))` at `s_k = k ds`, `k = 0..=N_S`; the last entry
    /// (the support's edge) is zero, so that lookups beyond it give zero without a branch.
    table: Box<[[f64; 2]; N_S + 1]>,
    inv_ds: f64,
    /// `F` at the grid nodes, row-major `[ib * (N_F + 1) + ia]`, normalised to `F(S, S) = 1`.
    cumul: Vec<f64>,
    inv_df: f64,
    /// The same footprint as polynomials, where they fit it to [`super::poly::MAX_ERROR`].
    pub poly: Option<Poly>,
}

impl Footprint {
    /// The tables of `kind` for `dim`-dimensional data (2 or 3), built once per process.
    pub fn get(kind: KernelKind, dim: usize) -> Arc<Footprint> {
        static CACHE: [[OnceLock<Arc<Footprint>>; 2]; 7] =
            [const { [const { OnceLock::new() }; 2] }; 7];
        let k = KernelKind::ALL.iter().position(|&x| x == kind).unwrap_or(0);
        let d = usize::from(dim == 3);
        CACHE[k][d]
            .get_or_init(|| Arc::new(with_kernel!(kind, K => Footprint::build::<K>(dim))))
            .clone()
    }

    fn build<K: Kernel>(dim: usize) -> Footprint {
        let support = K::SUPPORT;
        let ds = support * support / N_S as f64;
        let mut sigma: Vec<f64> =
            (0..N_S).map(|k| footprint::<K>((k as f64 * ds).sqrt(), dim)).collect();
        sigma.push(0.0);
        // normalise the interpolated table itself: pi int Sigma ds (trapezoid, exact for the
        // piecewise-linear interpolant) = int Sigma dA = 1
        let area = PI * ds * (0..N_S).map(|k| 0.5 * (sigma[k] + sigma[k + 1])).sum::<f64>();
        let mut table = Box::new([[0.0f64; 2]; N_S + 1]);
        for k in 0..N_S {
            table[k] = [sigma[k] / area, (sigma[k + 1] - sigma[k]) / area];
        }
        // kernels whose edge jumps (top-hat, truncated Gaussian) keep the table, whose last
        // interval ramps to zero, for samples as for rescaling
        let edged = K::f(support * (1.0 - 1e-9), dim) > 1e-6 * K::f(0.0, dim);
        let poly = (!edged)
            .then(|| Poly::fit(|r| footprint::<K>(r, dim), support))
            .filter(|p| p.max_error < MAX_ERROR);
        let mut fp =
            Footprint { support, table, inv_ds: 1.0 / ds, cumul: Vec::new(), inv_df: 0.0, poly };
        fp.build_cumulative();
        fp
    }

    /// `Sigma(sqrt(s))` by linear interpolation in `s`; zero outside the support (no branch).
    #[inline(always)]
    pub fn at_s2(&self, s: f64) -> f64 {
        let t = (s * self.inv_ds).min(N_S as f64);
        // SAFETY: s >= 0 is finite (a sum of squares), so 0 <= t <= N_S fits an i64
        let k = unsafe { t.to_int_unchecked::<i64>() } as usize;
        let k = k.min(N_S);
        let [v, d] = self.table[k];
        v + (t - k as f64) * d
    }

    /// The `(value, slope)` table and `1 / ds`, for vectorised lookups.
    pub(crate) fn raw(&self) -> (&[[f64; 2]; N_S + 1], f64) {
        (&self.table, self.inv_ds)
    }

    /// `F(a, b)` by bilinear interpolation; arguments are clamped to `[-S, S]`.
    #[inline(always)]
    pub fn cumulative(&self, a: f64, b: f64) -> f64 {
        let (ia, fa) = self.cell(a);
        let (ib, fb) = self.cell(b);
        let row = N_F + 1;
        let c = &self.cumul[ib * row + ia..];
        let lo = c[0] + fa * (c[1] - c[0]);
        let hi = c[row] + fa * (c[row + 1] - c[row]);
        lo + fb * (hi - lo)
    }

    /// Cell index and fraction of coordinate `a` on the cumulative grid (clamped).
    #[inline(always)]
    fn cell(&self, a: f64) -> (usize, f64) {
        let t = ((a + self.support) * self.inv_df).clamp(0.0, N_F as f64);
        let k = (t as usize).min(N_F - 1);
        (k, t - k as f64)
    }

    /// `F` at the nodes: each cell's integral by a 5x5 Gauss rule on the `Sigma` table, then
    /// running sums along both axes, normalised by the total.
    fn build_cumulative(&mut self) {
        let s = self.support;
        let dc = 2.0 * s / N_F as f64;
        let row = N_F + 1;
        let mut cumul = vec![0.0f64; row * row];
        for ib in 0..N_F {
            for ia in 0..N_F {
                let (xa, yb) = (-s + (ia as f64 + 0.5) * dc, -s + (ib as f64 + 0.5) * dc);
                let mut cell = 0.0;
                for (gx, wx) in GL_X.iter().zip(GL_W) {
                    for (gy, wy) in GL_X.iter().zip(GL_W) {
                        let (x, y) = (xa + 0.5 * dc * gx, yb + 0.5 * dc * gy);
                        cell += wx * wy * self.at_s2(x * x + y * y);
                    }
                }
                // node (ia+1, ib+1) = cell + left + below - diagonal
                let at = (ib + 1) * row + ia + 1;
                cumul[at] =
                    0.25 * dc * dc * cell + cumul[at - 1] + cumul[at - row] - cumul[at - row - 1];
            }
        }
        let total = cumul[row * row - 1];
        cumul.iter_mut().for_each(|c| *c /= total);
        self.cumul = cumul;
        self.inv_df = 1.0 / dc;
    }
}

/// `Sigma(R)` for h = 1: `2 int_0^Z W_3(sqrt(R^2 + z^2)) dz` with `Z = sqrt(S^2 - R^2)` by a
/// composite Gauss-Legendre rule (3D data), or `W_2(R)` (2D data).
fn footprint<K: Kernel>(r: f64, dim: usize) -> f64 {
    let s = K::SUPPORT;
    if dim == 2 {
        return K::sigma(2) * K::f(r, 2);
    }
    let z_max = (s * s - r * r).max(0.0).sqrt();
    let dz = z_max / PANELS as f64;
    let mut sum = 0.0;
    for p in 0..PANELS {
        let mid = (p as f64 + 0.5) * dz;
        for (g, w) in GL_X.iter().zip(GL_W) {
            let z = mid + 0.5 * dz * g;
            sum += w * K::f((r * r + z * z).sqrt(), 3);
        }
    }
    K::sigma(3) * sum * dz
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn central_column_of_the_cubic_spline_is_6_over_pi() {
        // int_{-1}^{1} (8/pi) f(|z|) dz = 6/pi for the M4 spline with support 1
        let fp = Footprint::get(KernelKind::CubicSpline, 3);
        let err = (fp.at_s2(0.0) / (6.0 / PI) - 1.0).abs();
        println!("cubic spline Sigma(0) relative error {err:.2e}");
        assert!(err < 2e-6);
    }

    #[test]
    fn table_matches_the_quadrature_between_nodes() {
        // midway between nodes (the worst place for linear interpolation), relative to Sigma(0)
        for kind in KernelKind::ALL {
            let fp = Footprint::get(kind, 3);
            let ds = fp.support * fp.support / N_S as f64;
            let worst = (0..N_S - 1)
                .map(|k| {
                    let s = (k as f64 + 0.5) * ds;
                    let exact = with_kernel!(kind, K => footprint::<K>(s.sqrt(), 3));
                    (fp.at_s2(s) - exact).abs() / fp.at_s2(0.0)
                })
                .fold(0.0, f64::max);
            println!("{}: worst table error / Sigma(0) = {worst:.1e}", kind.name());
            let tol = if kind == KernelKind::TopHat { 3e-2 } else { 1e-5 };
            assert!(worst < tol, "{}", kind.name());
        }
    }

    #[test]
    fn top_hat_column_is_the_chord_length() {
        // the top-hat's column: (3 / (4 pi)) * 2 sqrt(1 - R^2)
        let fp = Footprint::get(KernelKind::TopHat, 3);
        for r in [0.0, 0.3, 0.7, 0.95] {
            let exact = 3.0 / (4.0 * PI) * 2.0 * (1.0f64 - r * r).sqrt();
            let err = (fp.at_s2(r * r) - exact).abs() / exact;
            assert!(err < 2e-4, "R = {r}: relative error {err:.2e}");
        }
    }

    #[test]
    fn footprints_integrate_to_one() {
        for kind in KernelKind::ALL {
            for dim in [2, 3] {
                let fp = Footprint::get(kind, dim);
                // int 2 pi R Sigma dR by the midpoint rule in R
                let n = 200_000;
                let dr = fp.support / n as f64;
                let total: f64 = (0..n)
                    .map(|k| {
                        let r = (k as f64 + 0.5) * dr;
                        2.0 * PI * r * fp.at_s2(r * r) * dr
                    })
                    .sum();
                println!("{} {dim}D: int Sigma dA - 1 = {:.2e}", kind.name(), total - 1.0);
                assert!((total - 1.0).abs() < 2e-4, "{} {dim}D: {total}", kind.name());
                assert!((fp.cumulative(10.0, 10.0) - 1.0).abs() < 1e-15);
                assert_eq!(fp.cumulative(-10.0, 0.3), 0.0);
                let half = fp.cumulative(0.0, 10.0);
                assert!((half - 0.5).abs() < 1e-9, "{} {dim}D: F(0, S) = {half}", kind.name());
            }
        }
    }
}
