//! The footprint `Sigma` as eight polynomials in single precision, for sampled pixels: no table
//! lookups, so eight pixels at a time cost a few fused multiply-adds and register permutes.
//!
//! The variable is `v = V0 + (1 - V0) R^2 / S^2` in `[V0, 1]` (R the distance from the particle in
//! units of h, S the support). Slot `k = 0..8` holds `v` in `[2^(k-8), 2^(k-7))`: halving
//! intervals toward the centre, where `Sigma` has `R^n log R` terms that polynomials on uniform
//! intervals fit poorly, and the offset `V0 = 2^-8` keeps the innermost slot finite. A slot is
//! read from the bits of `v` alone: its biased exponent modulo 8 picks the coefficients and the
//! mantissa `m` in `[1, 2)` gives the local variable `x = 2 m - 3` in `[-1, 1)`.
//!
//! Each slot's polynomial interpolates `Sigma` at the Chebyshev points of degree [`DEG`]
//! (Trefethen 2013, Approximation Theory and Approximation Practice, ch. 4). The fit is measured
//! against the quadrature at build time; a kernel whose fit is off by more than [`MAX_ERROR`] of
//! `Sigma(0)` (the 2D Wendland C2), or whose edge jumps (top-hat, truncated Gaussian), keeps the
//! table ([`super::column::Footprint`]).

use std::f64::consts::PI;

/// Degree of each slot's polynomial (seven: [`estrin`] is written for eight coefficients).
pub const DEG: usize = 7;
/// Offset of the variable `v`: the centre of a particle sits at `v = V0`.
pub const V0: f64 = 1.0 / 256.0;
/// Largest fitting error, relative to `Sigma(0)`, for which the polynomials replace the table.
pub const MAX_ERROR: f64 = 2e-6;
/// Points per slot at which the fit is measured.
const CHECKS: usize = 96;

/// Coefficients `c_d` of every slot, `x^d` in `[-1, 1)`: `coef[d][lane]`, where `lane` is the
/// slot's biased exponent modulo 8 (slot `k` has exponent `k + 119`, so `lane = (k + 7) % 8`).
#[derive(Debug, Clone)]
pub struct Poly {
    /// Monomial coefficients, normalised so that the polynomials integrate to one over the plane.
    pub coef: [[f32; 8]; DEG + 1],
    /// Largest difference from the quadrature at the check points, relative to `Sigma(0)`.
    pub max_error: f64,
    /// `v - V0` per `(R / h)^2`: `(1 - V0) / S^2`.
    pub scale: f64,
    /// `sqrt(scale)`.
    pub root: f64,
}

impl Poly {
    /// Fit `sigma(R)` (h = 1, support `support`) slot by slot.
    pub fn fit(sigma: impl Fn(f64) -> f64, support: f64) -> Poly {
        let at_v = |v: f64| sigma(support * ((v - V0) / (1.0 - V0)).max(0.0).sqrt());
        let slots: Vec<[f64; DEG + 1]> = (0..8).map(|k| slot_monomials(&at_v, k)).collect();
        // int Sigma dA = pi S^2 int_0^1 Sigma dv(R^2/S^2) = pi S^2 / (1 - V0) sum_k (b - a)/2 int P_k dx
        let mut area = 0.0;
        for (k, c) in slots.iter().enumerate() {
            let half = 0.5 * slot_start(k); // a slot is as wide as its start
            let int: f64 =
                c.iter().enumerate().step_by(2).map(|(d, c)| 2.0 * c / (d + 1) as f64).sum();
            area += half * int;
        }
        area *= PI * support * support / (1.0 - V0);
        let mut coef = [[0.0f32; 8]; DEG + 1];
        for (k, c) in slots.iter().enumerate() {
            for d in 0..=DEG {
                coef[d][(k + 7) % 8] = (c[d] / area) as f32;
            }
        }
        let scale = (1.0 - V0) / (support * support);
        let mut poly = Poly { coef, max_error: 0.0, scale, root: scale.sqrt() };
        let peak = at_v(V0) / area;
        let mut worst = 0.0f64;
        for k in 0..8 {
            let a = slot_start(k);
            for i in 0..=CHECKS {
                let v = a * (1.0 + i as f64 / CHECKS as f64);
                let v = v.min(1.0 - 1e-7) as f32;
                let exact = at_v(v as f64) / area;
                worst = worst.max((poly.eval(v) as f64 - exact).abs());
            }
        }
        poly.max_error = worst / peak;
        poly
    }

    /// `Sigma` at `v` (zero for `v >= 1`): the operations of the vectorised rows, one lane.
    #[inline(always)]
    pub fn eval(&self, v: f32) -> f32 {
        let bits = v.to_bits();
        let lane = ((bits >> 23) & 7) as usize;
        let x = f32::from_bits((bits & 0x007f_ffff) | 0x3f80_0000).mul_add(2.0, -3.0);
        let c = |d: usize| self.coef[d][lane];
        let acc = estrin(x, c, f32::mul_add, |a, b| a * b);
        if bits < 0x3f80_0000 {
            acc
        } else {
            0.0
        }
    }
}

/// `sum_d c(d) x^d` by Estrin's scheme (Knuth, TAOCP vol. 2, 4.6.4): pairs `c0 + c1 x`, then
/// pairs of pairs with `x^2`, then `x^4`; a chain of three fused multiply-adds instead of
/// Horner's seven, so that rows of a few blocks overlap. `fma(a, b, c) = a b + c`.
#[inline(always)]
pub fn estrin<T: Copy>(
    x: T,
    c: impl Fn(usize) -> T,
    fma: impl Fn(T, T, T) -> T,
    mul: impl Fn(T, T) -> T,
) -> T {
    let x2 = mul(x, x);
    let x4 = mul(x2, x2);
    let p01 = fma(c(1), x, c(0));
    let p23 = fma(c(3), x, c(2));
    let p45 = fma(c(5), x, c(4));
    let p67 = fma(c(7), x, c(6));
    let p03 = fma(p23, x2, p01);
    let p47 = fma(p67, x2, p45);
    fma(p47, x4, p03)
}

/// Start of slot `k` in `v`.
fn slot_start(k: usize) -> f64 {
    (2.0f64).powi(k as i32 - 8)
}

/// Monomial coefficients in `x` of the degree-[`DEG`] interpolant of `f(v)` at the Chebyshev
/// points of slot `k` (`v = a (1.5 + x / 2)`, `a` the slot's start).
fn slot_monomials(f: &impl Fn(f64) -> f64, k: usize) -> [f64; DEG + 1] {
    let n = DEG + 1;
    let a = slot_start(k);
    let nodes: Vec<f64> = (0..n).map(|j| (PI * (j as f64 + 0.5) / n as f64).cos()).collect();
    let values: Vec<f64> = nodes.iter().map(|&x| f(a * (1.5 + 0.5 * x))).collect();
    // Chebyshev coefficients c_m = (2 / n) sum_j f_j T_m(x_j), c_0 halved
    let mut cheb = [0.0f64; DEG + 1];
    for (m, c) in cheb.iter_mut().enumerate() {
        let sum: f64 =
            nodes.iter().zip(&values).map(|(&x, &f)| f * (m as f64 * x.acos()).cos()).sum();
        *c = 2.0 * sum / n as f64;
    }
    cheb[0] *= 0.5;
    // sum_m c_m T_m(x) in powers of x: T_0 = 1, T_1 = x, T_(m+1) = 2 x T_m - T_(m-1)
    let mut out = [0.0f64; DEG + 1];
    let (mut prev, mut cur) = ([0.0f64; DEG + 1], [0.0f64; DEG + 1]);
    prev[0] = 1.0;
    cur[1] = 1.0;
    out[0] += cheb[0];
    for d in 0..=DEG {
        out[d] += cheb[1] * cur[d];
    }
    for c in cheb.iter().skip(2) {
        let mut next = [0.0f64; DEG + 1];
        for d in 0..=DEG {
            next[d] = -prev[d] + if d > 0 { 2.0 * cur[d - 1] } else { 0.0 };
        }
        for d in 0..=DEG {
            out[d] += c * next[d];
        }
        prev = cur;
        cur = next;
    }
    out
}

#[cfg(test)]
mod tests {
    use crate::kernel::KernelKind;
    use crate::render::column::Footprint;

    #[test]
    fn every_kernel_without_an_edge_fits_its_polynomials_in_3d() {
        for kind in KernelKind::ALL {
            for dim in [2, 3] {
                let fp = Footprint::get(kind, dim);
                let fit = fp.poly.as_ref().map(|p| format!("{:.1e}", p.max_error));
                println!("{} {dim}D: polynomial fit error / Sigma(0) {fit:?}", kind.name());
                // the top-hat's and the truncated Gaussian's edges jump: they keep the table
                let smooth = !matches!(kind, KernelKind::TopHat | KernelKind::Gaussian);
                if dim == 3 && smooth {
                    assert!(fp.poly.is_some(), "{} 3D does not fit", kind.name());
                }
                if !smooth {
                    assert!(fp.poly.is_none(), "{} {dim}D has an edge", kind.name());
                }
            }
        }
    }

    #[test]
    fn polynomials_match_the_table_between_its_nodes() {
        // the table and the polynomials are two approximations of the same quadrature
        for kind in KernelKind::ALL {
            let fp = Footprint::get(kind, 3);
            let Some(poly) = &fp.poly else { continue };
            let s2 = fp.support * fp.support;
            let worst = (0..4000)
                .map(|i| {
                    let s = (i as f64 + 0.37) / 4000.0 * s2;
                    let v = (super::V0 + (1.0 - super::V0) * s / s2) as f32;
                    (poly.eval(v) as f64 - fp.at_s2(s)).abs()
                })
                .fold(0.0, f64::max)
                / fp.at_s2(0.0);
            println!("{}: |poly - table| / Sigma(0) <= {worst:.1e}", kind.name());
            assert!(worst < 1e-5, "{}", kind.name());
        }
    }
}
