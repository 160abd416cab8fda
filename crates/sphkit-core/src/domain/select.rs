//! The particles a pass over a few computed ones can touch: with individual time steps most
//! particles sleep, and a pass that built its tree over every particle of the domain would
//! cost O(N) per sub-step for O(active) work. The passes' sums run in the order of global ids
//! over each particle's own neighbours, so handing them a superset of the particles within
//! reach of the computed ones gives the same bits as handing them everything.
//!
//! A uniform grid of cells half as wide as the median reach of the computed particles:
//! particle j is kept where its cell comes within `gather[i]` of a computed particle i, or
//! where a computed particle's cell comes within `scatter` of j's cell (`scatter` the longest
//! reach of the particles in j's cell). Distances are to whole cells, so a cell is kept if
//! any point of it is in reach: the test can keep too much, never too little. Reaches of a
//! few cells are tested cell by cell; longer ones over the box of cells around them (a
//! difference array for the gather, a summed-area table for the scatter).
//!
//! [`near_box`] is the halo's test: the points within reach of another rank's box.

use crate::error::{Result, SphError};
use crate::tree::point_bounds;

/// Most cells per axis, and in all.
const MAX_PER_AXIS: usize = 1024;
const MAX_CELLS: usize = 1 << 22;
/// Reaches are taken this much longer: a point rounded into a neighbouring cell at its
/// face is still found.
const SLACK: f64 = 1.0 + 1e-9;
/// Reaches of up to this many cells are tested cell by cell, longer ones as boxes.
const SHORT: usize = 3;

/// The grid: cells per axis, their widths, the lower corner, whether the axes wrap.
struct Grid<const D: usize> {
    cells: [usize; D],
    width: [f64; D],
    lo: [f64; D],
    periodic: bool,
}

impl<const D: usize> Grid<D> {
    /// Cells of about `size` over the extent of `pos` (open) or the box (periodic).
    fn new(pos: &[[f64; D]], size: f64, boxsize: Option<[f64; D]>) -> Self {
        // no more cells than two per particle
        let most = MAX_CELLS.min(2 * pos.len()).max(64);
        let (lo, extent) = match boxsize {
            Some(l) => ([0.0; D], l),
            None => {
                let (lo, hi) = point_bounds(pos.iter());
                (lo, std::array::from_fn(|a| (hi[a] - lo[a]).max(0.0)))
            }
        };
        let per_axis_cap = ((most as f64).powf(1.0 / D as f64) as usize).min(MAX_PER_AXIS);
        let cells: [usize; D] = std::array::from_fn(|a| {
            let c = if size > 0.0 { (extent[a] / size).floor() } else { f64::INFINITY };
            (c.min(per_axis_cap as f64) as usize).max(1)
        });
        let width =
            std::array::from_fn(
                |a| {
                    if extent[a] > 0.0 {
                        extent[a] / cells[a] as f64
                    } else {
                        1.0
                    }
                },
            );
        Grid { cells, width, lo, periodic: boxsize.is_some() }
    }

    /// The cell coordinates of a point (clamped into the grid).
    fn coords(&self, x: &[f64; D]) -> [usize; D] {
        std::array::from_fn(|a| {
            // (`as` truncates toward zero and saturates: negatives and NaN give cell 0)
            let c = (x[a] - self.lo[a]) / self.width[a];
            (c as usize).min(self.cells[a] - 1)
        })
    }

    fn index(&self, c: &[usize; D]) -> usize {
        (0..D).fold(0, |acc, a| acc * self.cells[a] + c[a])
    }

    fn len(&self) -> usize {
        self.cells.iter().product()
    }

    /// Whole cells that cover a distance `r` along each axis (one more than fit: the points
    /// may sit anywhere in their cells).
    fn span(&self, r: f64) -> [usize; D] {
        std::array::from_fn(|a| {
            // (r >= 0: truncation is the floor; an infinite ratio saturates)
            ((r / self.width[a]) as usize).saturating_add(1).min(self.cells[a])
        })
    }

    /// Index distance between neighbouring cells along each axis.
    fn strides(&self) -> [usize; D] {
        std::array::from_fn(|a| self.cells[a + 1..].iter().product())
    }

    /// The cells within `k` of `c` along axis `a` as up to two inclusive ranges (wrapped, or
    /// clipped at the edges).
    fn intervals(&self, a: usize, c: usize, k: usize) -> ([(usize, usize); 2], usize) {
        let n = self.cells[a];
        if !self.periodic {
            return ([(c.saturating_sub(k), (c + k).min(n - 1)), (0, 0)], 1);
        }
        if 2 * k + 1 >= n {
            return ([(0, n - 1), (0, 0)], 1);
        }
        let (first, last) = ((c + n - k) % n, (c + k) % n);
        if first <= last {
            ([(first, last), (0, 0)], 1)
        } else {
            ([(first, n - 1), (0, last)], 2)
        }
    }

    /// Call `f(lo, hi)` for the boxes of cells (inclusive corners) that cover the cells within
    /// `span` of `c` (one box, or more where it wraps).
    fn for_boxes(
        &self,
        c: &[usize; D],
        span: &[usize; D],
        f: &mut impl FnMut(&[usize; D], &[usize; D]),
    ) {
        let parts: [([(usize, usize); 2], usize); D] =
            std::array::from_fn(|a| self.intervals(a, c[a], span[a]));
        let count: usize = parts.iter().map(|p| p.1).product();
        for mut pick in 0..count {
            let (mut lo, mut hi) = ([0; D], [0; D]);
            for a in 0..D {
                let (ranges, m) = parts[a];
                (lo[a], hi[a]) = ranges[pick % m];
                pick /= m;
            }
            f(&lo, &hi);
        }
    }

    /// Inclusive prefix sums along every axis, in place: a difference array becomes the
    /// counts it encodes, counts become a summed-area table.
    fn prefix_sums(&self, v: &mut [i32]) {
        let strides = self.strides();
        for a in 0..D {
            let (n, stride) = (self.cells[a], strides[a]);
            for block in v.chunks_exact_mut(n * stride) {
                for i in stride..n * stride {
                    block[i] += block[i - stride];
                }
            }
        }
    }

    /// Add one over the box `[lo, hi]` of a difference array (its 2^D corners).
    fn box_add(&self, diff: &mut [i32], lo: &[usize; D], hi: &[usize; D]) {
        'corners: for corner in 0..1usize << D {
            let mut at = [0usize; D];
            for a in 0..D {
                at[a] = if corner >> a & 1 == 1 { hi[a] + 1 } else { lo[a] };
                if at[a] == self.cells[a] {
                    continue 'corners;
                }
            }
            diff[self.index(&at)] += if corner.count_ones() % 2 == 0 { 1 } else { -1 };
        }
    }

    /// The sum over the box `[lo, hi]` of a summed-area table.
    fn box_sum(&self, table: &[i32], lo: &[usize; D], hi: &[usize; D]) -> i32 {
        let mut total = 0;
        'corners: for corner in 0..1usize << D {
            let mut at = [0usize; D];
            for a in 0..D {
                if corner >> a & 1 == 1 {
                    if lo[a] == 0 {
                        continue 'corners;
                    }
                    at[a] = lo[a] - 1;
                } else {
                    at[a] = hi[a];
                }
            }
            total += if corner.count_ones() % 2 == 0 {
                table[self.index(&at)]
            } else {
                -table[self.index(&at)]
            };
        }
        total
    }

    /// Squared gap along axis `a` between the coordinate `x` and cell `i` (the nearest image
    /// where periodic).
    fn point_gap2(&self, a: usize, x: f64, i: usize) -> f64 {
        let w = self.width[a];
        let mut d = (x - (self.lo[a] + (i as f64 + 0.5) * w)).abs();
        if self.periodic {
            let length = w * self.cells[a] as f64;
            d = d.min((length - d).abs());
        }
        let g = (d - 0.5 * w).max(0.0);
        g * g
    }

    /// The cell offsets within [`SHORT`] cells along every axis and the squared gaps between
    /// cells that far apart, nearest first.
    fn offsets_by_gap(&self) -> Vec<([isize; D], f64)> {
        let side = 2 * SHORT + 1;
        let mut out: Vec<([isize; D], f64)> = (0..side.pow(D as u32))
            .map(|mut t| {
                let d: [isize; D] = std::array::from_fn(|_| {
                    let v = (t % side) as isize - SHORT as isize;
                    t /= side;
                    v
                });
                let g2 = (0..D)
                    .map(|a| {
                        let g = d[a].unsigned_abs().saturating_sub(1) as f64 * self.width[a];
                        g * g
                    })
                    .sum();
                (d, g2)
            })
            .collect();
        out.sort_by(|a, b| a.1.total_cmp(&b.1));
        out
    }

    /// Whether `f(index)` holds for a cell nearer than `r2` (squared) to cell `c`, trying the
    /// cells of `offsets` ([`Grid::offsets_by_gap`]) nearest first. Only for reaches of at most
    /// [`SHORT`] cells along every axis.
    fn any_by_gap(
        &self,
        c: &[usize; D],
        offsets: &[([isize; D], f64)],
        r2: f64,
        mut f: impl FnMut(usize) -> bool,
    ) -> bool {
        'offsets: for (d, g2) in offsets {
            if *g2 >= r2 {
                return false;
            }
            let mut index = 0;
            for a in 0..D {
                let n = self.cells[a] as isize;
                let mut i = c[a] as isize + d[a];
                if self.periodic {
                    i = i.rem_euclid(n);
                } else if i < 0 || i >= n {
                    continue 'offsets;
                }
                index = index * self.cells[a] + i as usize;
            }
            if f(index) {
                return true;
            }
        }
        false
    }

    /// Call `f(index)` for every cell within `span` (at most [`SHORT`]) cells of cell `c`
    /// whose squared distance, the sum over the axes of `gap(axis, cell)`, is below `r2`,
    /// until `f` returns true.
    fn any_within(
        &self,
        c: &[usize; D],
        span: &[usize; D],
        gap: impl Fn(usize, usize) -> f64,
        r2: f64,
        mut f: impl FnMut(usize) -> bool,
    ) -> bool {
        const MOST: usize = 2 * SHORT + 1;
        let strides = self.strides();
        // per axis: the cells in reach (each once), their index offsets and squared gaps
        let mut lists = [[(0usize, 0.0f64); MOST]; D];
        let mut len = [0usize; D];
        for a in 0..D {
            let (ranges, m) = self.intervals(a, c[a], span[a]);
            for &(lo, hi) in &ranges[..m] {
                for i in lo..=hi {
                    let g = gap(a, i);
                    if g < r2 {
                        lists[a][len[a]] = (i * strides[a], g);
                        len[a] += 1;
                    }
                }
            }
            if len[a] == 0 {
                return false;
            }
        }
        // an odometer over the axes, the last one fastest
        let mut at = [0usize; D];
        loop {
            let (mut cell, mut g2) = (0, 0.0);
            for a in 0..D {
                let (offset, g) = lists[a][at[a]];
                cell += offset;
                g2 += g;
            }
            if g2 < r2 && f(cell) {
                return true;
            }
            let mut a = D;
            loop {
                if a == 0 {
                    return false;
                }
                a -= 1;
                at[a] += 1;
                if at[a] < len[a] {
                    break;
                }
                at[a] = 0;
            }
        }
    }
}

/// The indices (ascending) of the particles a pass over the `computed` ones can touch: each
/// computed particle, every particle within `gather[i]` of a computed particle i, and every
/// particle j with a computed particle within `scatter[j]` of it (None: no such reach).
pub fn involved<const D: usize>(
    pos: &[[f64; D]],
    computed: &[bool],
    gather: &[f64],
    scatter: Option<&[f64]>,
    boxsize: Option<[f64; D]>,
) -> Result<Vec<u32>> {
    let n = pos.len();
    for (name, len) in [
        ("computed", computed.len()),
        ("gather", gather.len()),
        ("scatter", scatter.map_or(n, <[f64]>::len)),
    ] {
        if len != n {
            return Err(SphError::invalid(name, format!("has {len} entries for {n} particles")));
        }
    }
    let bad = |v: &[f64]| v.iter().any(|r| !r.is_finite() || *r < 0.0);
    if bad(gather) || scatter.is_some_and(bad) {
        return Err(SphError::invalid("gather", "reaches must be finite and >= 0"));
    }
    let active: Vec<usize> = (0..n).filter(|&i| computed[i]).collect();
    if active.is_empty() {
        return Ok(Vec::new());
    }
    // cells half as wide as the median reach of the computed particles: the cells that touch
    // a ball then hold about 2.5 times its volume (Steiner's formula; 5 times with cells as
    // wide as the reach)
    let mut reaches: Vec<f64> = active.iter().map(|&i| gather[i]).collect();
    let mid = reaches.len() / 2;
    let size = 0.5 * *reaches.select_nth_unstable_by(mid, f64::total_cmp).1;
    let grid = Grid::new(pos, size, boxsize);
    let cell: Vec<usize> = pos.iter().map(|x| grid.index(&grid.coords(x))).collect();
    let coords = |i: usize| grid.coords(&pos[i]);
    // every cell within reach of a computed particle: cell by cell for a short reach, the
    // box around it for a long one (a difference array, one update per corner)
    let mut computed_count = vec![0i32; grid.len()];
    let mut keep_cell = vec![false; grid.len()];
    let mut covered = vec![0i32; grid.len()];
    for &i in &active {
        computed_count[cell[i]] += 1;
        let reach = SLACK * gather[i];
        let span = grid.span(reach);
        if span.iter().all(|&k| k <= SHORT) {
            let x = &pos[i];
            let gap = |a, j| grid.point_gap2(a, x[a], j);
            grid.any_within(&coords(i), &span, gap, reach * reach, |c| {
                keep_cell[c] = true;
                false
            });
        } else {
            grid.for_boxes(&coords(i), &span, &mut |lo, hi| grid.box_add(&mut covered, lo, hi));
        }
    }
    grid.prefix_sums(&mut covered);
    keep_cell.iter_mut().zip(&covered).for_each(|(k, &c)| *k |= c > 0);
    // the reach of each cell's particles back to the computed ones: any computed particle in
    // the box around the cell (a summed-area table), then cell by cell for a short reach
    if let Some(s) = scatter {
        let mut cell_reach = vec![0.0f64; grid.len()];
        let mut member = vec![usize::MAX; grid.len()];
        let mut occupied = Vec::new();
        for j in 0..n {
            cell_reach[cell[j]] = cell_reach[cell[j]].max(SLACK * s[j]);
            if member[cell[j]] == usize::MAX {
                member[cell[j]] = j;
                occupied.push(cell[j]);
            }
        }
        let mut table = computed_count.clone();
        grid.prefix_sums(&mut table);
        let nearest = grid.offsets_by_gap();
        for c in occupied {
            if keep_cell[c] {
                continue;
            }
            let (here, span) = (coords(member[c]), grid.span(cell_reach[c]));
            let mut any = false;
            grid.for_boxes(&here, &span, &mut |lo, hi| any |= grid.box_sum(&table, lo, hi) > 0);
            if any && span.iter().all(|&k| k <= SHORT) {
                let r2 = cell_reach[c] * cell_reach[c];
                any = grid.any_by_gap(&here, &nearest, r2, |k| computed_count[k] > 0);
            }
            keep_cell[c] = any;
        }
    }
    Ok((0..n).filter(|&j| computed[j] || keep_cell[cell[j]]).map(|j| j as u32).collect())
}

/// The bounding box `(lo, hi)` of points (None for none).
pub fn bounds<const D: usize>(pos: &[[f64; D]]) -> Option<([f64; D], [f64; D])> {
    (!pos.is_empty()).then(|| point_bounds(pos.iter()))
}

/// The indices (ascending) of the points within `reach`, or within their own `own_reach[i]`
/// where that is longer, of the box `[lo, hi]` (the nearest images where periodic): the halo
/// a rank sends to one whose computed particles lie in that box.
pub fn near_box<const D: usize>(
    pos: &[[f64; D]],
    lo: [f64; D],
    hi: [f64; D],
    reach: f64,
    own_reach: Option<&[f64]>,
    boxsize: Option<[f64; D]>,
) -> Result<Vec<u32>> {
    if let Some(r) = own_reach {
        if r.len() != pos.len() {
            let reason = format!("has {} entries for {} particles", r.len(), pos.len());
            return Err(SphError::invalid("own_reach", reason));
        }
    }
    let gap = |a: usize, x: f64| (lo[a] - x).max(x - hi[a]).max(0.0);
    let gap2 = |x: &[f64; D]| -> f64 {
        (0..D)
            .map(|a| {
                let mut g = gap(a, x[a]);
                if let Some(l) = boxsize {
                    g = g.min(gap(a, x[a] + l[a])).min(gap(a, x[a] - l[a]));
                }
                g * g
            })
            .sum()
    };
    Ok((0..pos.len())
        .filter(|&i| {
            let r = own_reach.map_or(reach, |o| reach.max(o[i]));
            gap2(&pos[i]) < r * r
        })
        .map(|i| i as u32)
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::space::{Metric, Open, Periodic};

    fn points<const D: usize>(n: usize, seed: u64) -> Vec<[f64; D]> {
        let mut s = seed;
        let mut next = move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        (0..n).map(|_| std::array::from_fn(|_| next())).collect()
    }

    /// Brute force: every particle a computed one reaches, or reaching a computed one.
    fn brute<M: Metric<D>, const D: usize>(
        m: M,
        pos: &[[f64; D]],
        computed: &[bool],
        gather: &[f64],
        scatter: &[f64],
    ) -> Vec<bool> {
        (0..pos.len())
            .map(|j| {
                computed[j]
                    || (0..pos.len()).any(|i| {
                        let r = m.dist2(&pos[i], &pos[j]).sqrt();
                        computed[i] && (r < gather[i] || r < scatter[j])
                    })
            })
            .collect()
    }

    /// 3000 points, every 37th computed; reaches about the spacing times `scale`, varying,
    /// a few long enough for the boxes of cells, gather and scatter.
    fn superset_of_the_reached<const D: usize>(scale: f64) {
        let pos: Vec<[f64; D]> = points(3000, 7);
        let computed: Vec<bool> = (0..pos.len()).map(|i| i % 37 == 0).collect();
        let gather: Vec<f64> = (0..pos.len())
            .map(|i| scale * if i % 185 == 0 { 10.0 } else { 1.0 + 0.1 * (i % 10) as f64 })
            .collect();
        let scatter: Vec<f64> =
            (0..pos.len()).map(|i| scale * if i % 101 == 0 { 12.0 } else { 1.5 }).collect();
        for boxsize in [None, Some([1.0; D])] {
            let want = match boxsize {
                None => brute(Open, &pos, &computed, &gather, &scatter),
                Some(l) => brute(Periodic::new(l).unwrap(), &pos, &computed, &gather, &scatter),
            };
            let got = involved(&pos, &computed, &gather, Some(&scatter), boxsize).unwrap();
            let mut kept = vec![false; pos.len()];
            got.iter().for_each(|&j| kept[j as usize] = true);
            assert!(got.windows(2).all(|w| w[0] < w[1]));
            let missed = (0..pos.len()).filter(|&j| want[j] && !kept[j]).count();
            let needed = want.iter().filter(|&&w| w).count();
            println!("{D}D {boxsize:?}: kept {} for {needed} needed, missed {missed}", got.len());
            assert_eq!(missed, 0);
            // and selective: not much more than needed
            assert!(got.len() < 3 * needed, "kept {} for {needed}", got.len());
        }
    }

    #[test]
    fn a_superset_of_the_reached_particles_open_and_periodic() {
        superset_of_the_reached::<1>(1.0 / 3000.0);
        superset_of_the_reached::<2>(1.0 / 3000f64.sqrt());
        superset_of_the_reached::<3>(0.02);
    }

    #[test]
    fn near_box_is_the_points_within_reach_of_the_box() {
        let pos: Vec<[f64; 3]> = points(2000, 3);
        let (lo, hi) = ([0.1, 0.2, 0.3], [0.3, 0.25, 0.9]);
        let own: Vec<f64> = (0..pos.len()).map(|i| if i % 7 == 0 { 0.3 } else { 0.0 }).collect();
        for boxsize in [None, Some([1.0; 3])] {
            let got = near_box(&pos, lo, hi, 0.05, Some(&own), boxsize).unwrap();
            // brute force over the images of each point
            let images: &[f64] = if boxsize.is_some() { &[-1.0, 0.0, 1.0] } else { &[0.0] };
            let want: Vec<u32> = (0..pos.len())
                .filter(|&i| {
                    let d2 = (0..3)
                        .map(|a| {
                            let g = images
                                .iter()
                                .map(|s| {
                                    let x = pos[i][a] + s;
                                    (lo[a] - x).max(x - hi[a]).max(0.0)
                                })
                                .fold(f64::INFINITY, f64::min);
                            g * g
                        })
                        .sum::<f64>();
                    d2 < 0.05f64.max(own[i]).powi(2)
                })
                .map(|i| i as u32)
                .collect();
            assert_eq!(got, want);
            assert!(!got.is_empty() && got.len() < pos.len());
        }
        let (lo, hi) = bounds(&pos).unwrap();
        assert!(pos.iter().all(|x| (0..3).all(|a| lo[a] <= x[a] && x[a] <= hi[a])));
        assert!(bounds::<3>(&[]).is_none());
    }

    #[test]
    fn nothing_computed_nothing_kept_and_bad_lengths_rejected() {
        let pos: Vec<[f64; 3]> = points(10, 1);
        assert!(involved(&pos, &[false; 10], &[0.1; 10], None, None).unwrap().is_empty());
        assert!(involved(&pos, &[true; 9], &[0.1; 10], None, None).is_err());
        let all = involved(&pos, &[true; 10], &[0.0; 10], None, None).unwrap();
        assert_eq!(all.len(), 10);
    }
}
