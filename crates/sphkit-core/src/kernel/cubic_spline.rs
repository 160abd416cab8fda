//! Monaghan & Lattanzio (1985, A&A 149, 135) M4 cubic spline, written with support radius h as in
//! the lecture notes: sigma = 4/3, 40/(7 pi), 8/pi in 1, 2, 3D (the notes' 2D value 4/pi is wrong).

use super::Kernel;
use std::f64::consts::PI;

/// The M4 cubic spline with compact support `q < 1`.
#[derive(Debug, Clone, Copy, Default)]
pub struct CubicSpline;

impl Kernel for CubicSpline {
    const NAME: &'static str = "cubic_spline";

    // Normalisation with support radius h: int W dV = 1 (Price 2012, JCP 231, 759, eq. 6 rescaled).
    #[inline(always)]
    fn sigma(dim: usize) -> f64 {
        match dim {
            1 => 4.0 / 3.0,
            2 => 40.0 / (7.0 * PI),
            _ => 8.0 / PI,
        }
    }

    // f(q) = 1 - 6 q^2 + 6 q^3 (q < 1/2); 2 (1 - q)^3 (1/2 <= q < 1)   (lecture notes)
    #[inline(always)]
    fn f(q: f64, _dim: usize) -> f64 {
        // both pieces, then a choice (no branch, so that loops over q vectorise)
        let inner = 1.0 - 6.0 * q * q + 6.0 * q * q * q;
        let t = (1.0 - q).max(0.0);
        let outer = 2.0 * t * t * t;
        if q < 0.5 {
            inner
        } else {
            outer
        }
    }

    // f'(q) = 6 (3 q^2 - 2 q) (q < 1/2); -6 (1 - q)^2 (1/2 <= q < 1)   (lecture notes)
    #[inline(always)]
    fn df(q: f64, _dim: usize) -> f64 {
        let inner = 6.0 * q * (3.0 * q - 2.0);
        let t = (1.0 - q).max(0.0);
        let outer = -6.0 * t * t;
        if q < 0.5 {
            inner
        } else {
            outer
        }
    }
}
