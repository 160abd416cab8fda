//! The deposit engine shared by projections and slices: periodic copies of the particles whose
//! footprints reach the image, sorted into strips of rows, each strip filled by one task.

use super::Grid;
use rayon::prelude::*;

/// Rows per strip: the unit of parallel work (fixed, so results do not depend on the threads).
const STRIP: usize = 8;

/// One particle (or one periodic image of it) as the image sees it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Splat {
    /// Position in the image plane.
    pub x: f64,
    /// Position in the image plane.
    pub y: f64,
    /// Support radius h.
    pub h: f64,
    /// Radius of the footprint in the plane (`S h` for projections, less for slices).
    pub reach: f64,
    /// Weight (mass, or any per-particle quantity).
    pub w: f64,
    /// Offset from the slice plane along the line of sight (slices only).
    pub dz: f64,
}

/// Add `s` and its periodic images (lengths `period` along the image axes) that reach the grid.
pub(crate) fn push_copies(out: &mut Vec<Splat>, s: Splat, grid: &Grid, period: Option<[f64; 2]>) {
    let (x1, y1) = (grid.x1(), grid.y1());
    let reaches = |c: f64, lo: f64, hi: f64| c + s.reach > lo && c - s.reach < hi;
    match period {
        None => {
            if reaches(s.x, grid.x0, x1) && reaches(s.y, grid.y0, y1) {
                out.push(s);
            }
        }
        Some([lx, ly]) => {
            let kx = ((grid.x0 - s.reach - s.x) / lx).floor() as i64
                ..=((x1 + s.reach - s.x) / lx).ceil() as i64;
            let ky = ((grid.y0 - s.reach - s.y) / ly).floor() as i64
                ..=((y1 + s.reach - s.y) / ly).ceil() as i64;
            for jy in ky {
                let y = s.y + jy as f64 * ly;
                if !reaches(y, grid.y0, y1) {
                    continue;
                }
                for jx in kx.clone() {
                    let x = s.x + jx as f64 * lx;
                    if reaches(x, grid.x0, x1) {
                        out.push(Splat { x, y, ..s });
                    }
                }
            }
        }
    }
}

/// Pixel index range `[lo, hi)` of cells `[c0 + k d, c0 + (k + 1) d)` overlapping `(c - r, c + r)`.
#[inline(always)]
pub(crate) fn cells(c: f64, r: f64, c0: f64, d: f64, n: usize) -> (usize, usize) {
    let lo = ((c - r - c0) / d).floor().max(0.0);
    let hi = (((c + r - c0) / d).floor() + 1.0).min(n as f64);
    if hi <= lo {
        return (0, 0);
    }
    (lo as usize, hi as usize)
}

/// Indices `[lo, hi)` (unbounded) of the pixel centres `c0 + (k + 0.5) d` inside `[c - r, c + r]`.
#[inline(always)]
pub(crate) fn centres(c: f64, r: f64, c0: f64, d: f64) -> (i64, i64) {
    let lo = ((c - r - c0) / d - 0.5).ceil() as i64;
    let hi = ((c + r - c0) / d - 0.5).floor() as i64 + 1;
    (lo, hi)
}

/// The image rows `[lo, hi)` that one splat reaches in one strip, and the strip itself.
pub(crate) struct Rows<'a> {
    /// First image row to fill.
    pub lo: usize,
    /// One past the last image row to fill.
    pub hi: usize,
    /// The image row that `data` starts with.
    first: usize,
    nx: usize,
    data: &'a mut [f64],
}

impl<'a> Rows<'a> {
    /// Rows `[lo, hi)` of `data`, which holds whole image rows of `nx` pixels from `first` on.
    pub(crate) fn new(lo: usize, hi: usize, first: usize, nx: usize, data: &'a mut [f64]) -> Self {
        Rows { lo, hi, first, nx, data }
    }

    /// Image row `j`, all `nx` pixels.
    #[inline(always)]
    pub(crate) fn row(&mut self, j: usize) -> &mut [f64] {
        let at = (j - self.first) * self.nx;
        &mut self.data[at..at + self.nx]
    }
}

/// Fill an image: `f(splat, rows, scratch)` adds one splat to the rows it reaches of one strip.
/// Splats are taken in the order given, strip by strip in parallel.
pub(crate) fn deposit<F>(grid: &Grid, splats: &[Splat], f: F) -> Vec<f64>
where
    F: Fn(&Splat, &mut Rows, &mut Vec<f64>) + Sync,
{
    let n_strips = grid.ny.div_ceil(STRIP);
    let rows: Vec<(usize, usize)> =
        splats.par_iter().map(|s| cells(s.y, s.reach, grid.y0, grid.dy, grid.ny)).collect();
    // splats in order of their first row (ties keep the caller's order), so that each strip
    // reads a contiguous run of them rather than jumping through memory
    let mut order: Vec<(u32, u32)> =
        rows.par_iter().enumerate().map(|(k, &(lo, _))| (lo as u32, k as u32)).collect();
    order.par_sort_unstable();
    let splats: Vec<Splat> = order.par_iter().map(|&(_, k)| splats[k as usize]).collect();
    let rows: Vec<(usize, usize)> = order.par_iter().map(|&(_, k)| rows[k as usize]).collect();
    // compressed lists of splats per strip, in splat order
    let mut offsets = vec![0usize; n_strips + 1];
    for &(lo, hi) in &rows {
        if hi > lo {
            for s in lo / STRIP..hi.div_ceil(STRIP) {
                offsets[s + 1] += 1;
            }
        }
    }
    for s in 0..n_strips {
        offsets[s + 1] += offsets[s];
    }
    let mut fill = offsets.clone();
    let mut members = vec![0u32; offsets[n_strips]];
    for (k, &(lo, hi)) in rows.iter().enumerate() {
        if hi > lo {
            for s in lo / STRIP..hi.div_ceil(STRIP) {
                members[fill[s]] = k as u32;
                fill[s] += 1;
            }
        }
    }
    let mut image = vec![0.0f64; grid.nx * grid.ny];
    image.par_chunks_mut(STRIP * grid.nx).enumerate().for_each(|(s, strip)| {
        let first = s * STRIP;
        let last = first + strip.len() / grid.nx;
        let mut scratch = Vec::new();
        for &k in &members[offsets[s]..offsets[s + 1]] {
            let (lo, hi) = rows[k as usize];
            let mut out = Rows::new(lo.max(first), hi.min(last), first, grid.nx, strip);
            f(&splats[k as usize], &mut out, &mut scratch);
        }
    });
    image
}
