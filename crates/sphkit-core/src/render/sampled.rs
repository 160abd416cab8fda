//! Sampled pixels of a projection: `w h^-2 Sigma(R / h)` at each pixel centre, for particles much
//! larger than a pixel, row by row.
//!
//! Where the kernel's footprint has a [`Poly`] (every kernel whose edge does not jump, but the
//! 2D Wendland C2), eight pixels at a time
//! get the polynomials in single precision (AVX2 and FMA where the CPU has them, else the same
//! operations one lane at a time, bit for bit); elsewhere the `(value, slope)` table of
//! [`Footprint`], four pixels at a time with AVX2 gathers.

use super::column::{Footprint, N_S};
use super::poly::{estrin, Poly, DEG, V0};
use super::strips::{centres, Rows, Splat};
use super::Grid;

/// One row of a particle's footprint: pixels `[lo, hi)` (unbounded), `t2 = (y / h)^2`.
#[derive(Debug, Clone, Copy)]
struct Span {
    lo: i64,
    hi: i64,
    t2: f64,
}

/// The particle's place in pixel units: `pc` its x minus half a pixel, `h_px` its h in pixels.
#[derive(Debug, Clone, Copy)]
struct Across {
    pc: f64,
    h_px: f64,
    inv_h: f64,
    s2max: f64,
    /// `x / h` per pixel.
    du: f64,
}

impl Across {
    fn new(fp: &Footprint, s: &Splat, grid: &Grid) -> Across {
        Across {
            pc: (s.x - grid.x0) / grid.dx - 0.5,
            h_px: s.h / grid.dx,
            inv_h: 1.0 / s.h,
            s2max: fp.support * fp.support,
            du: grid.dx / s.h,
        }
    }

    /// The pixel centres of row `j` inside the support, if any.
    #[inline(always)]
    fn span(&self, s: &Splat, grid: &Grid, j: i64) -> Option<Span> {
        let t = (grid.y0 + (j as f64 + 0.5) * grid.dy - s.y) * self.inv_h;
        let t2 = t * t;
        if t2 >= self.s2max {
            return None;
        }
        let half = (self.s2max - t2).sqrt() * self.h_px;
        let lo = (self.pc - half).ceil() as i64;
        let hi = (self.pc + half).floor() as i64 + 1;
        (lo < hi).then_some(Span { lo, hi, t2 })
    }

    /// `u = x / h` at the centre of pixel `i`, and its step per pixel.
    #[inline(always)]
    fn u(&self, i: i64) -> (f64, f64) {
        ((i as f64 - self.pc) * self.du, self.du)
    }
}

/// `v = V0 + (1 - V0) R^2 / S^2` of [`Poly`] along a row: `v = u'^2 + sy'`, `u' = u0' + k du'`.
#[inline(always)]
fn poly_row(poly: &Poly, t2: f64, u0: f64, du: f64) -> (f32, f32, f32) {
    ((poly.scale * t2 + V0) as f32, (u0 * poly.root) as f32, (du * poly.root) as f32)
}

/// Whether the CPU runs the polynomial rows' AVX2 and FMA code.
#[cfg(target_arch = "x86_64")]
fn avx2_fma() -> bool {
    is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma")
}

/// Add the sampled footprint of `s` to `out`.
pub(crate) fn sampled(fp: &Footprint, s: &Splat, grid: &Grid, out: &mut Rows) {
    #[cfg(target_arch = "x86_64")]
    if fp.poly.is_some() && avx2_fma() {
        // SAFETY: the CPU supports AVX2 and FMA
        unsafe { sampled_avx2(fp, s, grid, out) };
        return;
    }
    sampled_rows(fp, s, grid, out);
}

/// [`sampled`] with AVX2 and FMA: the spans of four rows at a time (the same operations as
/// [`Across::span`], each exactly rounded, so the same pixels), then the rows eight pixels at a
/// time.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn sampled_avx2(fp: &Footprint, s: &Splat, grid: &Grid, out: &mut Rows) {
    let (jl, jh) = (out.lo, out.hi);
    use std::arch::x86_64::*;
    let Some(poly) = &fp.poly else { return };
    let across = Across::new(fp, s, grid);
    let wn = s.w * across.inv_h * across.inv_h;
    let set = _mm256_set1_pd;
    let (y0, dy, sy, inv_h) = (set(grid.y0), set(grid.dy), set(s.y), set(across.inv_h));
    let (s2max, h_px, pc) = (set(across.s2max), set(across.h_px), set(across.pc));
    let (zero, one, half_px, nx) = (set(0.0), set(1.0), set(0.5), set(grid.nx as f64));
    let (mut t2s, mut los, mut his) = ([0.0f64; 4], [0.0f64; 4], [0.0f64; 4]);
    for j0 in (jl..jh).step_by(4) {
        let j = _mm256_add_pd(_mm256_set1_pd(j0 as f64), _mm256_setr_pd(0.0, 1.0, 2.0, 3.0));
        // t = (y0 + (j + 1/2) dy - y) / h, as in Across::span
        let t = _mm256_mul_pd(
            _mm256_sub_pd(_mm256_add_pd(y0, _mm256_mul_pd(_mm256_add_pd(j, half_px), dy)), sy),
            inv_h,
        );
        let t2 = _mm256_mul_pd(t, t);
        let chord = _mm256_sqrt_pd(_mm256_max_pd(_mm256_sub_pd(s2max, t2), zero));
        let half = _mm256_mul_pd(chord, h_px);
        let lo = _mm256_max_pd(_mm256_ceil_pd(_mm256_sub_pd(pc, half)), zero);
        let hi = _mm256_min_pd(_mm256_add_pd(_mm256_floor_pd(_mm256_add_pd(pc, half)), one), nx);
        _mm256_storeu_pd(t2s.as_mut_ptr(), t2);
        _mm256_storeu_pd(los.as_mut_ptr(), lo);
        _mm256_storeu_pd(his.as_mut_ptr(), hi);
        for k in 0..(jh - j0).min(4) {
            if t2s[k] >= across.s2max || los[k] >= his[k] {
                continue;
            }
            let (lo, hi) = (los[k] as usize, his[k] as usize);
            let (u0, du) = across.u(lo as i64);
            let (sy, u0, du) = poly_row(poly, t2s[k], u0, du);
            poly_row_avx2(poly, &mut out.row(j0 + k)[lo..hi], sy, u0, du, wn);
        }
    }
}

/// [`sampled`] without AVX2, one row after another.
fn sampled_rows(fp: &Footprint, s: &Splat, grid: &Grid, out: &mut Rows) {
    let across = Across::new(fp, s, grid);
    let wn = s.w * across.inv_h * across.inv_h;
    for j in out.lo..out.hi {
        let Some(span) = across.span(s, grid, j as i64) else { continue };
        let (lo, hi) = (span.lo.max(0) as usize, span.hi.min(grid.nx as i64).max(0) as usize);
        if lo >= hi {
            continue;
        }
        let (u0, du) = across.u(lo as i64);
        fill_row(fp, &mut out.row(j)[lo..hi], span.t2, u0, du, wn);
    }
}

/// One row as [`sampled`] fills it, whatever the CPU.
fn fill_row_any(fp: &Footprint, row: &mut [f64], t2: f64, u0: f64, du: f64, wn: f64) {
    #[cfg(target_arch = "x86_64")]
    if let Some(poly) = &fp.poly {
        if avx2_fma() {
            let (sy, u0, du) = poly_row(poly, t2, u0, du);
            // SAFETY: the CPU supports AVX2 and FMA
            unsafe { poly_row_avx2(poly, row, sy, u0, du, wn) };
            return;
        }
    }
    fill_row(fp, row, t2, u0, du, wn);
}

/// One row without AVX2: the polynomials one lane at a time, or the table.
fn fill_row(fp: &Footprint, row: &mut [f64], t2: f64, u0: f64, du: f64, wn: f64) {
    match &fp.poly {
        Some(poly) => {
            let (sy, u0, du) = poly_row(poly, t2, u0, du);
            poly_row_scalar(poly, row, sy, u0, du, wn);
        }
        None => sample_row(fp, row, t2, u0, du, wn),
    }
}

/// `row[k] += wn Sigma(v_k)`, `v_k = u_k^2 + sy`, `u_k = u0 + k du` in single precision.
#[inline(always)]
fn poly_row_scalar(poly: &Poly, row: &mut [f64], sy: f32, u0: f32, du: f32, wn: f64) {
    for (k, px) in row.iter_mut().enumerate() {
        let u = (k as f32).mul_add(du, u0);
        *px += wn * poly.eval(u.mul_add(u, sy)) as f64;
    }
}

/// [`poly_row_scalar`] eight pixels at a time (the last block masked): the same operations in
/// the same order, so the same bits.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn poly_row_avx2(poly: &Poly, row: &mut [f64], sy: f32, u0: f32, du: f32, wn: f64) {
    use std::arch::x86_64::*;
    let c: [__m256; DEG + 1] = std::array::from_fn(|d| _mm256_loadu_ps(poly.coef[d].as_ptr()));
    let (vsy, vu0, vdu, vwn) =
        (_mm256_set1_ps(sy), _mm256_set1_ps(u0), _mm256_set1_ps(du), _mm256_set1_pd(wn));
    let (mantissa, one) = (_mm256_set1_epi32(0x007f_ffff), _mm256_set1_epi32(0x3f80_0000));
    let (two, three, eight) = (_mm256_set1_ps(2.0), _mm256_set1_ps(3.0), _mm256_set1_ps(8.0));
    let mut k = _mm256_setr_ps(0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0);
    let n = row.len();
    let mut i = 0;
    while i < n {
        let u = _mm256_fmadd_ps(k, vdu, vu0);
        let v = _mm256_fmadd_ps(u, u, vsy);
        let bits = _mm256_castps_si256(v);
        // the slot: the biased exponent, whose low three bits the permutes read
        let lane = _mm256_srli_epi32::<23>(bits);
        let m = _mm256_castsi256_ps(_mm256_or_si256(_mm256_and_si256(bits, mantissa), one));
        let x = _mm256_fmsub_ps(m, two, three);
        let coef = |d: usize| _mm256_permutevar8x32_ps(c[d], lane);
        // SAFETY (closures): the CPU supports AVX2 and FMA (this function's features)
        let acc = estrin(x, coef, |a, b, c| _mm256_fmadd_ps(a, b, c), |a, b| _mm256_mul_ps(a, b));
        // zero where v >= 1 (positive floats order as their bits)
        let inside = _mm256_castsi256_ps(_mm256_cmpgt_epi32(one, bits));
        let val = _mm256_and_ps(acc, inside);
        let lo = _mm256_mul_pd(vwn, _mm256_cvtps_pd(_mm256_castps256_ps128(val)));
        let hi = _mm256_mul_pd(vwn, _mm256_cvtps_pd(_mm256_extractf128_ps::<1>(val)));
        // SAFETY: lanes at or past n are masked off below
        let p = row.as_mut_ptr().add(i);
        if i + 8 <= n {
            _mm256_storeu_pd(p, _mm256_add_pd(_mm256_loadu_pd(p), lo));
            _mm256_storeu_pd(p.add(4), _mm256_add_pd(_mm256_loadu_pd(p.add(4)), hi));
        } else {
            let left = (n - i) as i64;
            let m0 = _mm256_cmpgt_epi64(_mm256_set1_epi64x(left), _mm256_setr_epi64x(0, 1, 2, 3));
            let m1 = _mm256_cmpgt_epi64(_mm256_set1_epi64x(left), _mm256_setr_epi64x(4, 5, 6, 7));
            _mm256_maskstore_pd(p, m0, _mm256_add_pd(_mm256_maskload_pd(p, m0), lo));
            let p4 = p.add(4);
            _mm256_maskstore_pd(p4, m1, _mm256_add_pd(_mm256_maskload_pd(p4, m1), hi));
        }
        i += 8;
        k = _mm256_add_ps(k, eight);
    }
}

/// `row[k] += wn Sigma(sy + u_k^2)` from the table, `u_k = u0 + k du`: four pixels at a time with
/// AVX2 where the CPU has it (the same operations in the same order, so the results are bit for
/// bit the scalar loop's).
#[inline(always)]
fn sample_row(fp: &Footprint, row: &mut [f64], sy: f64, u0: f64, du: f64, wn: f64) {
    let mut done = 0;
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2
        done = unsafe { sample_row_avx2(fp, row, sy, u0, du, wn) };
    }
    for (k, px) in row.iter_mut().enumerate().skip(done) {
        let u = u0 + k as f64 * du;
        *px += wn * fp.at_s2(sy + u * u);
    }
}

/// The whole blocks of four pixels of [`sample_row`]; returns how many pixels it did.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn sample_row_avx2(
    fp: &Footprint,
    row: &mut [f64],
    sy: f64,
    u0: f64,
    du: f64,
    wn: f64,
) -> usize {
    use std::arch::x86_64::*;
    let (table, inv_ds) = fp.raw();
    let base = table.as_ptr() as *const f64;
    let (vsy, vinv, vu0, vdu, vwn) = (
        _mm256_set1_pd(sy),
        _mm256_set1_pd(inv_ds),
        _mm256_set1_pd(u0),
        _mm256_set1_pd(du),
        _mm256_set1_pd(wn),
    );
    let vmax = _mm256_set1_pd(N_S as f64);
    let blocks = row.len() / 4;
    for b in 0..blocks {
        let k0 = (4 * b) as f64;
        let k = _mm256_set_pd(k0 + 3.0, k0 + 2.0, k0 + 1.0, k0);
        let u = _mm256_add_pd(vu0, _mm256_mul_pd(k, vdu));
        let s = _mm256_add_pd(vsy, _mm256_mul_pd(u, u));
        // t = min(s / ds, N_S) >= 0, its integer part indexes the (value, slope) pairs
        let t = _mm256_min_pd(_mm256_mul_pd(s, vinv), vmax);
        let ki = _mm256_cvttpd_epi32(t);
        let at = _mm_slli_epi32::<1>(ki);
        // SAFETY: 0 <= ki <= N_S indexes the table of N_S + 1 pairs
        let v = _mm256_i32gather_pd::<8>(base, at);
        let d = _mm256_i32gather_pd::<8>(base.add(1), at);
        let val = _mm256_add_pd(v, _mm256_mul_pd(_mm256_sub_pd(t, _mm256_cvtepi32_pd(ki)), d));
        // SAFETY: 4 b + 3 < row.len()
        let p = row.as_mut_ptr().add(4 * b);
        _mm256_storeu_pd(p, _mm256_add_pd(_mm256_loadu_pd(p), _mm256_mul_pd(vwn, val)));
    }
    4 * blocks
}

/// `sum over all pixel centres (inside the image or not) of h^-2 Sigma_K(r / h) dx dy`, each
/// pixel as [`sampled`] gives it: the fraction of a sampled particle's weight its pixels would
/// receive (1 up to sampling error).
pub(crate) fn midpoint_sum(fp: &Footprint, s: &Splat, grid: &Grid) -> f64 {
    let across = Across::new(fp, s, grid);
    let (jl, jh) = centres(s.y, s.reach, grid.y0, grid.dy);
    let mut row = Vec::new();
    let mut sum = 0.0;
    for j in jl..jh {
        let Some(span) = across.span(s, grid, j) else { continue };
        row.clear();
        row.resize((span.hi - span.lo) as usize, 0.0);
        let (u0, du) = across.u(span.lo);
        fill_row_any(fp, &mut row, span.t2, u0, du, 1.0);
        sum += row.iter().sum::<f64>();
    }
    let total = sum * grid.dx * grid.dy * across.inv_h * across.inv_h;
    if total > 0.0 {
        total
    } else {
        1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::KernelKind;

    #[test]
    fn vectorised_rows_equal_the_scalar_loop_bit_for_bit() {
        let fp = Footprint::get(KernelKind::WendlandC4, 3);
        for (sy, u0, du, len) in
            [(0.1, -0.93, 0.061, 31), (0.0, -1.0, 0.0201, 100), (0.7, -0.5, 0.25, 5)]
        {
            let mut fast = vec![0.5f64; len];
            sample_row(&fp, &mut fast, sy, u0, du, 1.7);
            let slow: Vec<f64> = (0..len)
                .map(|k| {
                    let u = u0 + k as f64 * du;
                    0.5 + 1.7 * fp.at_s2(sy + u * u)
                })
                .collect();
            assert!(fast.iter().zip(&slow).all(|(a, b)| a.to_bits() == b.to_bits()));
        }
    }

    #[test]
    fn vectorised_polynomial_rows_equal_one_lane_at_a_time_bit_for_bit() {
        #[cfg(target_arch = "x86_64")]
        if avx2_fma() {
            for kind in [KernelKind::CubicSpline, KernelKind::Quintic, KernelKind::WendlandC2] {
                let fp = Footprint::get(kind, 3);
                let poly = fp.poly.as_ref().expect("smooth kernels fit");
                for (t2, u0, du, len) in [
                    (0.1, -0.93, 0.061, 31),
                    (0.0, -1.0, 0.0201, 100),
                    (0.7, -0.5, 0.25, 5),
                    (0.0, -0.99, 0.0125, 159),
                ] {
                    let (sy, u0, du) = poly_row(poly, t2, u0, du);
                    let mut fast = vec![0.5f64; len + 3];
                    let mut slow = fast.clone();
                    // SAFETY: the CPU supports AVX2 and FMA
                    unsafe { poly_row_avx2(poly, &mut fast[..len], sy, u0, du, 1.7) };
                    poly_row_scalar(poly, &mut slow[..len], sy, u0, du, 1.7);
                    assert!(fast.iter().zip(&slow).all(|(a, b)| a.to_bits() == b.to_bits()));
                    assert!(fast[len..].iter().all(|&x| x == 0.5), "wrote past the row");
                }
            }
        }
    }

    #[test]
    fn vectorised_particles_equal_one_lane_at_a_time_bit_for_bit() {
        #[cfg(target_arch = "x86_64")]
        if avx2_fma() {
            let fp = Footprint::get(KernelKind::CubicSpline, 3);
            let grid = Grid::new([0.0, 1.0, 0.0, 0.5], 100, 50).unwrap();
            // inside, across the left and right edges, beyond the top row, smaller than a row
            for (x, y, h) in [
                (0.5, 0.25, 0.2),
                (0.03, 0.1, 0.31),
                (0.98, 0.4, 0.17),
                (0.6, 0.49, 0.25),
                (0.4, 0.2, 0.004),
            ] {
                let sp = Splat { x, y, h, reach: h, w: 1.3, dz: 0.0 };
                let mut fast = vec![0.25f64; 100 * 50];
                let mut slow = fast.clone();
                // SAFETY: the CPU supports AVX2 and FMA
                unsafe { sampled_avx2(&fp, &sp, &grid, &mut Rows::new(0, 50, 0, 100, &mut fast)) };
                sampled_rows(&fp, &sp, &grid, &mut Rows::new(0, 50, 0, 100, &mut slow));
                assert!(
                    fast.iter().zip(&slow).all(|(a, b)| a.to_bits() == b.to_bits()),
                    "{x} {y} {h}"
                );
                assert!(fast.iter().any(|&v| v != 0.25) || h < 0.01);
            }
        }
    }
}
